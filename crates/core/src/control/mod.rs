//! Controllers.
//!
//! Every controller implements [`Controller`]: `update` takes the reference
//! and the measurement of one sample explicitly and returns the actuator
//! command plus a small diagnostics struct for logging; `reset` returns the
//! controller to its initial state. Parameters live in a `Params` struct with
//! the paper's values as `Default` and a `validate()`.
//!
//! - [`pid`]: positional and incremental PID (paper B eqs. 22–26).
//! - [`maglev`]: paper B's loop — the RBF-NN self-tuning incremental PID
//!   (`rbf-pid`), its fixed-gain baseline (`pid`), and the open-loop
//!   `constant` (SPEC §3.2–3.3).
//! - [`rrnn_smc`]: paper A's per-axis RRNN sliding-mode controller and its
//!   baselines `rnn` and `smc-pid` (SPEC §2.2–2.3).
pub mod maglev;
pub mod pid;
pub mod rrnn_smc;

use crate::Real;

/// A discrete-time controller, sampled every T.
pub trait Controller<R: Real> {
    /// What the controller is asked to track.
    type Reference;
    /// What it reads from the sensor chain.
    type Measurement;
    /// What it writes to the actuator chain.
    type Output;
    /// Internal signals for logging (terms, gains, Jacobian, …).
    type Diagnostics;

    /// One sample: reference and measurement in, command and diagnostics out.
    fn update(
        &mut self,
        reference: &Self::Reference,
        measurement: &Self::Measurement,
    ) -> (Self::Output, Self::Diagnostics);

    /// Back to the initial state.
    fn reset(&mut self);
}
