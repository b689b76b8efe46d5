//! Controllers.
//!
//! Every controller implements [`Controller`]: `update` takes the reference
//! and the measurement of one sample explicitly and returns the command and a
//! reference to the diagnostics of that sample; `reset` returns the controller
//! to its initial state. Parameters live in a `Params` struct with documented
//! `Default` values and a `validate()`.
//!
//! - [`pid`]: positional and incremental PID (paper B eqs. 22–26).
//! - [`self_tuning_pid`]: paper B's RBF-NN self-tuning incremental PID for
//!   any SISO plant (`rbf-pid`, and `pid` with the tuning off).
//! - [`rrnn_smc`]: paper A's per-axis RRNN sliding-mode controller and its
//!   baselines `rnn` and `smc-pid`, for any second-order axis.
//! - [`robust`]: the robust modifications of adaptive laws both controllers
//!   offer (leakage, dead zone, projection, saturation rules, normalized
//!   gradient), off by default.
//!
//! Paper B's rig around the controller (sensor polynomial, DAC) is in
//! [`crate::plants::maglev::rig`].
pub mod pid;
pub mod robust;
pub mod rrnn_smc;
pub mod self_tuning_pid;

use crate::Real;

/// A discrete-time controller, sampled every T.
///
/// Contract of every implementation: `update` does not allocate; its output
/// is finite; a non-finite reference or measurement is rejected for that
/// sample (the previous command is returned and no state changes), so no
/// non-finite value ever enters the controller's state.
pub trait Controller<R: Real> {
    /// What the controller is asked to track.
    type Reference;
    /// What it reads from the sensor chain.
    type Measurement;
    /// What it writes to the actuator chain.
    type Output;
    /// Internal signals of one sample, for logging (terms, gains, …).
    type Diagnostics;

    /// One sample: reference and measurement in; the command and the
    /// diagnostics of this sample out.
    fn update(
        &mut self,
        reference: &Self::Reference,
        measurement: &Self::Measurement,
    ) -> (Self::Output, &Self::Diagnostics);

    /// Back to the initial state.
    fn reset(&mut self);
}

impl<R: Real, C: Controller<R> + ?Sized> Controller<R> for &mut C {
    type Reference = C::Reference;
    type Measurement = C::Measurement;
    type Output = C::Output;
    type Diagnostics = C::Diagnostics;

    #[inline]
    fn update(
        &mut self,
        reference: &Self::Reference,
        measurement: &Self::Measurement,
    ) -> (Self::Output, &Self::Diagnostics) {
        (**self).update(reference, measurement)
    }

    fn reset(&mut self) {
        (**self).reset()
    }
}

#[cfg(test)]
mod tests {
    use super::pid::PidGains;
    use super::self_tuning_pid::{SelfTuningPid, SelfTuningPidParams};
    use super::Controller;

    /// Drives a controller through the trait, as generic code does.
    fn drive<C: Controller<f64, Reference = f64, Measurement = f64, Output = f64>>(mut c: C) -> (f64, f64) {
        let first = c.update(&4.0, &4.4).0;
        for k in 0..20 {
            c.update(&4.0, &(4.0 + 0.01 * k as f64));
        }
        c.reset();
        (first, c.update(&4.0, &4.4).0)
    }

    #[test]
    fn a_mutable_reference_is_the_controller_it_points_to_update_and_reset_included() {
        let p = SelfTuningPidParams {
            gains: PidGains { kp: 1.0, ki: 0.1, kd: 2.0 },
            ..SelfTuningPidParams::<f64>::paper_b()
        };
        let mut c = SelfTuningPid::new(p);
        let (first, after_reset) = drive(&mut c);
        assert_eq!(first, after_reset, "reset through &mut must reach the controller");
        // The outputs went to the same controller: it has run one sample
        // since the reset, like a fresh one after the same sample.
        let mut fresh = SelfTuningPid::new(p);
        fresh.update(&4.0, &4.4);
        assert_eq!(c.update(&4.0, &4.3).0, fresh.update(&4.0, &4.3).0);
    }
}
