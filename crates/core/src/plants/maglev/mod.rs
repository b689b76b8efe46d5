//! Magnetic-levitation ball — paper B §2, docs/paper-b-maglev.md#plant.
//!
//! State `x = [Y, Ẏ, I]`: gap from the coil face to the ball (m, positive
//! downward), its rate (m/s) and the coil current (A). Input `u`: with the
//! default [`Drive::CurrentAmplifier`] the current command `I_cmd` (A) of the
//! current-mode amplifier (paper B's rig); with [`Drive::Voltage`] the coil
//! voltage `v` (A volts, from a voltage amplifier).
//!
//! ```text
//! m Ÿ = m g − F(I, Y)                       (eq. 2)
//! F   = k I² / max(Y, Y_min)²               (inverse-square, default)
//! F   = −½ I² dL/dY,  L(Y) = L∞ + L₀/(1 + Y/a)   (inductance option, eq. 3–4)
//! L(Y) dI/dt = v − R I − I L′(Y) Ẏ          (coil, eq. 5; L′ = 0 for the default)
//! v   = clamp(K_amp (I_cmd − I) + R I_cmd, ±V_rail)   (drive = current amplifier)
//! v   = clamp(u, ±V_rail)                             (drive = voltage)
//! ```
//!
//! The amplifier is modelled as a proportional current loop with resistive
//! feed-forward: zero steady-state error and a first-order current bandwidth
//! `(K_amp + R)/L` (≈ 1 kHz with the defaults), while the ±25 V rail limits
//! the current slew, which is what limits fast tracking (docs/paper-b-maglev.md#plant).
//! A voltage-driven coil has no current loop: the current follows the
//! voltage with the coil's own time constant `L/R` (15 ms with the
//! defaults), and the equilibrium input is `v₀ = R I₀`.
//!
//! Linearized at `(Y₀, I₀ = Y₀ sqrt(mg/k))` with the current held:
//! `Δÿ = (2g/Y₀) ΔY − (2/Y₀) sqrt(kg/m) ΔI`; the open-loop pole
//! `+sqrt(2g/Y₀)` is 140 rad/s at 1 mm and 70 rad/s at 4 mm. With the
//! voltage drive the linearization from `v` has the poles `±sqrt(2g/Y₀)`
//! and the coil's `−R/L`:
//! `det(sI − A) = (s + R/L)(s² − 2g/Y₀)`.
//!
//! Contacts are physical, inelastic stops: the ball rests on the floor at
//! 8 mm and sticks to the magnet at 0 mm (docs/conventions.md).
//!
//! The gap sensor (IAS-10A24-IL, eq. 42) is in [`sensor`]; the rig's
//! controller wrapper (sensor volts in, DAC volts out) in [`rig`].
//!
//! ```
//! use neuroctl_core::plants::maglev::{Maglev, MaglevParams, GAP};
//! use neuroctl_core::rk4::Rk4;
//!
//! // Open loop at the 4 mm equilibrium current, 1 µm below it: the ball
//! // leaves as cosh(a t) with the unstable pole a = sqrt(2g/Y₀).
//! let plant = Maglev::new(MaglevParams::<f64>::default());
//! let i0 = plant.equilibrium_current(4e-3);
//! let mut x = [4e-3 + 1e-6, 0.0, i0];
//! let mut rk = Rk4::new();
//! for k in 0..10 {
//!     rk.advance(&plant, k as f64 * 1e-3, &mut x, &i0, 1e-3, 16);
//! }
//! let a = (2.0 * 9.81 / 4e-3_f64).sqrt();
//! let predicted = 1e-6 * (a * 0.01).cosh();
//! assert!(((x[GAP] - 4e-3) / predicted - 1.0).abs() < 0.01);
//! ```

use crate::params::{check_range, ParamError};
use crate::plant::Plant;
use crate::signal::Signal;
use crate::Real;

pub mod rig;
pub mod sensor;

pub use sensor::{
    gap_mm_from_volts, gap_slope_mm_per_volt, volts_from_gap_mm, SENSOR_POLY, SENSOR_V_AT_0MM, SENSOR_V_AT_8MM,
};

/// The force law of the electromagnet.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ForceModel<R> {
    /// `F = k I² / Y²` (paper eq. 2), the default.
    InverseSquare,
    /// `L(Y) = L∞ + L₀ / (1 + Y/a)`, `F = −½ I² dL/dY` (paper eqs. 3–4,
    /// corrected). The coil inductance then varies with the gap and the
    /// motional EMF `I L′(Y) Ẏ` appears in the coil equation.
    Inductance {
        /// L∞, the inductance with the ball far away (H).
        l_inf_h: R,
        /// L₀, the inductance increment at zero gap (H).
        l0_h: R,
        /// a, the characteristic length of the inductance curve (m).
        a_m: R,
    },
}

impl<R: Real> ForceModel<R> {
    /// An inductance model matched to the inverse-square law at `gap_m`
    /// (same force at the same current) with `a = gap_m` and the same coil
    /// inductance there. Engineering estimate *(est.)*: the paper's Fig. 2
    /// data are not given.
    pub fn inductance_matched(k: R, coil_l_h: R, gap_m: R) -> Self {
        // ½ L₀ a / (a + Y)² = k / Y² with a = Y  ⇒  L₀ = 8 k / Y.
        let a = gap_m;
        let l0 = R::from_f64(8.0) * k / gap_m;
        ForceModel::Inductance { l_inf_h: coil_l_h - l0 * R::HALF, l0_h: l0, a_m: a }
    }
}

/// What drives the coil: the plant's input (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Drive {
    /// A current-mode amplifier (paper B's rig, the default): the input is
    /// the current command I_cmd (A), the amplifier's loop
    /// `v = clamp(K_amp (I_cmd − I) + R I_cmd, ±V_rail)` drives the coil.
    #[default]
    CurrentAmplifier,
    /// A voltage amplifier: the input is the coil voltage (V),
    /// `v = clamp(u, ±V_rail)`, and `L dI/dt = v − R I` (`K_amp` unused).
    Voltage,
}

/// Parameters of the maglev plant (docs/paper-b-maglev.md#plant-parameters).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MaglevParams<R> {
    /// m, ball mass (kg). Paper: 0.75 kg, a Ø57 mm steel ball.
    pub mass_kg: R,
    /// k, force constant of eq. (2) (N·m²/A²). From "over 7 A lifts the
    /// ball from 8 mm": 9.0e-6 (7.23 A).
    pub force_constant: R,
    /// g (m/s²).
    pub gravity_m_s2: R,
    /// R, coil resistance (Ω) *(est.)*.
    pub coil_resistance_ohm: R,
    /// L, coil inductance (H) *(est.)*; with [`ForceModel::Inductance`]
    /// the inductance comes from the model instead.
    pub coil_inductance_h: R,
    /// K_amp, proportional gain of the amplifier's current loop (V/A);
    /// default `2π · 1 kHz · L − R` for ≈ 1 kHz bandwidth *(est.)*.
    pub amp_gain_v_per_a: R,
    /// Amplifier supply rail (V): the coil voltage is limited to ±this.
    pub rail_v: R,
    /// Floor position (m): the ball rests here. 8 mm.
    pub floor_m: R,
    /// Smallest gap used in the force law, to avoid the 1/Y² singularity
    /// (m). docs/paper-b-maglev.md#plant-parameters: 0.2 mm.
    pub y_min_m: R,
    /// The force law.
    pub force_model: ForceModel<R>,
    /// What drives the coil (the input's meaning); default the current
    /// amplifier.
    pub drive: Drive,
}

impl<R: Real> Default for MaglevParams<R> {
    fn default() -> Self {
        let l = R::from_f64(0.030);
        let r = R::from_f64(2.0);
        Self {
            mass_kg: R::from_f64(0.75),
            force_constant: R::from_f64(9.0e-6),
            gravity_m_s2: R::from_f64(9.81),
            coil_resistance_ohm: r,
            coil_inductance_h: l,
            amp_gain_v_per_a: R::TWO * R::PI * R::from_f64(1000.0) * l - r,
            rail_v: R::from_f64(25.0),
            floor_m: R::from_f64(0.008),
            y_min_m: R::from_f64(0.0002),
            force_model: ForceModel::InverseSquare,
            drive: Drive::CurrentAmplifier,
        }
    }
}

impl<R: Real> MaglevParams<R> {
    /// Checks every parameter is finite and physically meaningful.
    pub fn validate(&self) -> Result<(), ParamError> {
        let big = R::from_f64(1e9);
        let tiny = R::from_f64(1e-12);
        check_range("mass_kg", self.mass_kg, tiny, big)?;
        check_range("force_constant", self.force_constant, tiny, big)?;
        check_range("gravity_m_s2", self.gravity_m_s2, tiny, big)?;
        check_range("coil_resistance_ohm", self.coil_resistance_ohm, R::ZERO, big)?;
        check_range("coil_inductance_h", self.coil_inductance_h, tiny, big)?;
        check_range("amp_gain_v_per_a", self.amp_gain_v_per_a, R::ZERO, big)?;
        check_range("rail_v", self.rail_v, tiny, big)?;
        check_range("floor_m", self.floor_m, tiny, R::ONE)?;
        check_range("y_min_m", self.y_min_m, tiny, self.floor_m)?;
        if let ForceModel::Inductance { l_inf_h, l0_h, a_m } = self.force_model {
            check_range("inductance.l_inf_h", l_inf_h, R::ZERO, big)?;
            check_range("inductance.l0_h", l0_h, tiny, big)?;
            check_range("inductance.a_m", a_m, tiny, big)?;
            if l_inf_h + l0_h <= R::ZERO {
                return Err(ParamError::OutOfRange("inductance.l_inf_h"));
            }
        }
        Ok(())
    }
}

/// The maglev plant: ball, coil and current amplifier.
#[derive(Debug, Clone, Copy)]
pub struct Maglev<R> {
    /// Its parameters.
    pub params: MaglevParams<R>,
}

/// Index of the gap Y (m) in the state.
pub const GAP: usize = 0;
/// Index of the gap rate Ẏ (m/s) in the state.
pub const VELOCITY: usize = 1;
/// Index of the coil current I (A) in the state.
pub const CURRENT: usize = 2;

impl<R: Real> Maglev<R> {
    /// A plant with the given parameters (validate them first).
    pub fn new(params: MaglevParams<R>) -> Self {
        Self { params }
    }

    /// Magnetic force (N, upward) at gap `y_m` and current `i_a`.
    #[inline]
    pub fn force(&self, y_m: R, i_a: R) -> R {
        let p = &self.params;
        let y = y_m.max(p.y_min_m);
        match p.force_model {
            ForceModel::InverseSquare => p.force_constant * i_a * i_a / (y * y),
            ForceModel::Inductance { l0_h, a_m, .. } => {
                let q = R::ONE + y / a_m;
                R::HALF * i_a * i_a * l0_h / (a_m * q * q)
            }
        }
    }

    /// Coil inductance L(Y) (H) and its gap derivative L′(Y) (H/m).
    #[inline]
    pub fn inductance(&self, y_m: R) -> (R, R) {
        let p = &self.params;
        match p.force_model {
            ForceModel::InverseSquare => (p.coil_inductance_h, R::ZERO),
            ForceModel::Inductance { l_inf_h, l0_h, a_m } => {
                let y = y_m.max(R::ZERO);
                let q = R::ONE + y / a_m;
                (l_inf_h + l0_h / q, -l0_h / (a_m * q * q))
            }
        }
    }

    /// The current that holds the ball still at `y_m`: F(I₀, Y₀) = m g.
    /// For the inverse-square law, `I₀ = Y₀ sqrt(m g / k)` (eq. 11).
    pub fn equilibrium_current(&self, y_m: R) -> R {
        let p = &self.params;
        // F is ∝ I² for both models: I₀ = sqrt(m g / F(Y, 1 A)).
        (p.mass_kg * p.gravity_m_s2 / self.force(y_m, R::ONE)).sqrt()
    }

    /// The coil voltage the amplifier applies for command `i_cmd` at current
    /// `i` (V), rail-limited.
    #[inline]
    pub fn amplifier_voltage(&self, i_cmd: R, i: R) -> R {
        let p = &self.params;
        (p.amp_gain_v_per_a * (i_cmd - i) + p.coil_resistance_ohm * i_cmd).clamp(-p.rail_v, p.rail_v)
    }

    /// The coil voltage for input `u` at current `i` (V): the amplifier's
    /// ([`Self::amplifier_voltage`]) or, voltage-driven, `u` rail-limited.
    #[inline]
    pub fn coil_voltage(&self, u: R, i: R) -> R {
        match self.params.drive {
            Drive::CurrentAmplifier => self.amplifier_voltage(u, i),
            Drive::Voltage => u.clamp(-self.params.rail_v, self.params.rail_v),
        }
    }

    /// The input that holds the ball still at `y_m`: the equilibrium current
    /// I₀ for the current amplifier, the voltage `R I₀` for a voltage drive.
    pub fn equilibrium_input(&self, y_m: R) -> R {
        let i0 = self.equilibrium_current(y_m);
        match self.params.drive {
            Drive::CurrentAmplifier => i0,
            Drive::Voltage => self.params.coil_resistance_ohm * i0,
        }
    }
}

impl<R: Real> Plant<R, 3> for Maglev<R> {
    /// The current command I_cmd (A), or the coil voltage (V) with
    /// [`Drive::Voltage`].
    type Input = R;
    const STATES: [Signal; 3] = [Signal::new("gap", "m"), Signal::new("velocity", "m/s"), Signal::new("current", "A")];

    #[inline]
    fn derivative(&self, _t: R, x: &[R; 3], u: &R, dx: &mut [R; 3]) {
        let p = &self.params;
        let (y, v, i) = (x[GAP], x[VELOCITY], x[CURRENT]);
        let mut acc = p.gravity_m_s2 - self.force(y, i) / p.mass_kg;
        // Normal forces: the floor pushes up, the magnet face pushes down.
        let mut vel = v;
        if (y >= p.floor_m && acc > R::ZERO) || (y <= R::ZERO && acc < R::ZERO) {
            acc = R::ZERO;
            vel = R::ZERO;
        }
        let (l, dl) = self.inductance(y);
        let volts = self.coil_voltage(*u, i);
        dx[GAP] = vel;
        dx[VELOCITY] = acc;
        dx[CURRENT] = (volts - p.coil_resistance_ohm * i - i * dl * vel) / l;
    }

    #[inline]
    fn constrain(&self, x: &mut [R; 3]) {
        let floor = self.params.floor_m;
        if x[GAP] >= floor {
            x[GAP] = floor;
            x[VELOCITY] = x[VELOCITY].min(R::ZERO);
        } else if x[GAP] <= R::ZERO {
            x[GAP] = R::ZERO;
            x[VELOCITY] = x[VELOCITY].max(R::ZERO);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rk4::Rk4;

    const FORCE_TOLERANCE: f64 = 1e-12;
    const RATE_TOLERANCE: f64 = 1e-3;

    fn plant() -> Maglev<f64> {
        Maglev::new(MaglevParams::default())
    }

    #[test]
    fn equilibrium_current_balances_gravity_from_1_to_7_mm() {
        let p = plant();
        let mg = p.params.mass_kg * p.params.gravity_m_s2;
        for mm in 1..=7 {
            let y = mm as f64 * 1e-3;
            let i0 = p.equilibrium_current(y);
            // Eq. (11): I₀ = Y₀ sqrt(m g / k).
            let analytic = y * (mg / p.params.force_constant).sqrt();
            approx::assert_relative_eq!(i0, analytic, max_relative = FORCE_TOLERANCE);
            let mut dx = [0.0; 3];
            p.derivative(0.0, &[y, 0.0, i0], &i0, &mut dx);
            assert!(dx[VELOCITY].abs() < FORCE_TOLERANCE, "accel {}", dx[VELOCITY]);
            assert!(dx[CURRENT].abs() < 1e-9, "dI/dt {}", dx[CURRENT]);
        }
    }

    #[test]
    fn inductance_model_is_matched_and_in_balance_too() {
        let base = MaglevParams::<f64>::default();
        let mut params = base;
        params.force_model = ForceModel::inductance_matched(base.force_constant, base.coil_inductance_h, 0.004);
        params.validate().unwrap();
        let p = Maglev::new(params);
        let q = plant();
        approx::assert_relative_eq!(p.force(0.004, 3.0), q.force(0.004, 3.0), max_relative = 1e-12);
        approx::assert_relative_eq!(p.inductance(0.004).0, base.coil_inductance_h, max_relative = 1e-12);
        // dL/dY by finite differences, and F = −½ I² dL/dY.
        let h = 1e-7;
        let fd = (p.inductance(0.003 + h).0 - p.inductance(0.003 - h).0) / (2.0 * h);
        approx::assert_relative_eq!(fd, p.inductance(0.003).1, max_relative = 1e-6);
        approx::assert_relative_eq!(p.force(0.003, 2.0), -0.5 * 4.0 * fd, max_relative = 1e-6);
        for mm in 1..=7 {
            let y = mm as f64 * 1e-3;
            let i0 = p.equilibrium_current(y);
            let mut dx = [0.0; 3];
            p.derivative(0.0, &[y, 0.0, i0], &i0, &mut dx);
            assert!(dx[VELOCITY].abs() < 1e-9);
        }
    }

    #[test]
    fn open_loop_divergence_rate_matches_sqrt_2g_over_y0() {
        // Hold the current at I₀ (no amplifier dynamics: the current state is
        // fixed) and measure the growth rate of a small gap perturbation.
        let p = plant();
        let g = p.params.gravity_m_s2;
        for mm in [1.0, 4.0, 7.0] {
            let y0 = mm * 1e-3;
            let i0 = p.equilibrium_current(y0);
            // Numerical ∂ÿ/∂Y at the equilibrium, current held.
            let h = 1e-9;
            let mut a = [0.0; 3];
            let mut b = [0.0; 3];
            p.derivative(0.0, &[y0 + h, 0.0, i0], &i0, &mut a);
            p.derivative(0.0, &[y0 - h, 0.0, i0], &i0, &mut b);
            let a2 = (a[VELOCITY] - b[VELOCITY]) / (2.0 * h);
            let rate = a2.sqrt();
            let predicted = (2.0 * g / y0).sqrt();
            approx::assert_relative_eq!(rate, predicted, max_relative = RATE_TOLERANCE);

            // And by simulation: a 10 nm perturbation grows as cosh(λt).
            struct Held(Maglev<f64>, f64);
            impl Plant<f64, 3> for Held {
                type Input = f64;
                const STATES: [crate::signal::Signal; 3] = [
                    crate::signal::Signal::new("x0", ""),
                    crate::signal::Signal::new("x1", ""),
                    crate::signal::Signal::new("x2", ""),
                ];
                fn derivative(&self, t: f64, x: &[f64; 3], u: &f64, dx: &mut [f64; 3]) {
                    self.0.derivative(t, x, u, dx);
                    dx[CURRENT] = 0.0;
                    let _ = self.1;
                }
            }
            let held = Held(p, i0);
            let mut x = [y0 + 1e-8, 0.0, i0];
            let mut rk = Rk4::<f64, 3>::new();
            let t_end = 3.0 / predicted;
            rk.advance(&held, 0.0, &mut x, &i0, t_end, 3000);
            let grown = (x[GAP] - y0) / 1e-8;
            let expected = (predicted * t_end).cosh();
            approx::assert_relative_eq!(grown, expected, max_relative = 5e-3);
        }
    }

    #[test]
    fn current_loop_has_zero_steady_state_error_and_about_1khz_bandwidth() {
        let p = plant();
        let mut rk = Rk4::<f64, 3>::new();
        let mut x = [0.008, 0.0, 0.0];
        let tau = p.params.coil_inductance_h / (p.params.amp_gain_v_per_a + p.params.coil_resistance_ohm);
        // A small step stays off the rail: first-order response.
        let step = 0.1;
        assert!((p.params.amp_gain_v_per_a + p.params.coil_resistance_ohm) * step < p.params.rail_v);
        rk.advance(&p, 0.0, &mut x, &step, tau, 200);
        approx::assert_relative_eq!(x[CURRENT], step * (1.0 - (-1.0f64).exp()), max_relative = 1e-6);
        rk.advance(&p, tau, &mut x, &step, 40.0 * tau, 4000);
        approx::assert_relative_eq!(x[CURRENT], step, max_relative = 1e-9);
        approx::assert_relative_eq!(1.0 / (2.0 * core::f64::consts::PI * tau), 1000.0, max_relative = 1e-9);
    }

    #[test]
    fn rail_limits_the_current_slew() {
        let p = plant();
        let mut rk = Rk4::<f64, 3>::new();
        let mut x = [0.008, 0.0, 0.0];
        // 10 A step: the amplifier saturates at +25 V, dI/dt ≤ 25 V / 30 mH.
        let dt = 1e-4;
        rk.advance(&p, 0.0, &mut x, &10.0, dt, 20);
        let max_slew = p.params.rail_v / p.params.coil_inductance_h;
        assert!(x[CURRENT] <= max_slew * dt * (1.0 + 1e-9));
        assert!(x[CURRENT] > 0.9 * max_slew * dt * (1.0 - dt * 2.0 / 0.03));
    }

    #[test]
    fn ball_rests_on_the_floor_below_lift_off_current_and_rises_above_it() {
        let p = plant();
        let lift = p.equilibrium_current(0.008);
        let mut rk = Rk4::<f64, 3>::new();
        let mut x = [0.008, 0.0, 0.95 * lift];
        rk.advance(&p, 0.0, &mut x, &(0.95 * lift), 0.2, 2000);
        assert_eq!(x[GAP], 0.008);
        assert_eq!(x[VELOCITY], 0.0);
        let mut x = [0.008, 0.0, 1.05 * lift];
        rk.advance(&p, 0.0, &mut x, &(1.05 * lift), 0.2, 2000);
        assert!(x[GAP] < 0.008);
        // And it ends stuck on the magnet, not beyond it.
        rk.advance(&p, 0.2, &mut x, &(1.05 * lift), 1.0, 10000);
        assert_eq!(x[GAP], 0.0);
        assert!(x[VELOCITY] >= 0.0);
    }

    #[test]
    fn maglev_plant_works_in_f32() {
        let p = Maglev::<f32>::new(MaglevParams::default());
        let i0 = p.equilibrium_current(0.004);
        assert!((i0 - 3.6166).abs() < 1e-3);
        let v = volts_from_gap_mm(4.0f32);
        assert!((gap_mm_from_volts(v) - 4.0).abs() < 1e-3);
    }

    #[test]
    fn validation_rejects_each_unphysical_parameter_and_accepts_a_pure_gap_inductance() {
        let ok = MaglevParams::<f64>::default();
        ok.validate().unwrap();
        let bad: [fn(&mut MaglevParams<f64>); 12] = [
            |p| p.mass_kg = 0.0,
            |p| p.force_constant = -1.0,
            |p| p.gravity_m_s2 = f64::NAN,
            |p| p.coil_resistance_ohm = -0.1,
            |p| p.coil_inductance_h = 0.0,
            |p| p.amp_gain_v_per_a = -1.0,
            |p| p.rail_v = 0.0,
            |p| p.floor_m = 1.5,
            |p| p.y_min_m = 0.01,
            |p| p.force_model = ForceModel::Inductance { l_inf_h: -0.01, l0_h: 0.02, a_m: 0.004 },
            |p| p.force_model = ForceModel::Inductance { l_inf_h: 0.01, l0_h: 0.0, a_m: 0.004 },
            |p| p.force_model = ForceModel::Inductance { l_inf_h: 0.01, l0_h: 0.02, a_m: 0.0 },
        ];
        for (k, f) in bad.iter().enumerate() {
            let mut p = ok;
            f(&mut p);
            assert!(p.validate().is_err(), "case {k} must be rejected");
        }
        // L∞ = 0 (all the inductance from the gap) and L∞ < L₀ are physical.
        for l_inf_h in [0.0, 0.005] {
            let p = MaglevParams { force_model: ForceModel::Inductance { l_inf_h, l0_h: 0.02, a_m: 0.004 }, ..ok };
            p.validate().unwrap();
        }
    }

    /// A unit rig where the contact forces balance exactly: m = g = k = 1,
    /// floor at 1 m, Y_min = 0.5 m. At the floor F(1 A) = 1 N = m g; at the
    /// magnet face F(0.5 A) = k 0.25 / 0.25 = 1 N.
    fn unit_rig() -> Maglev<f64> {
        let p = MaglevParams {
            mass_kg: 1.0,
            force_constant: 1.0,
            gravity_m_s2: 1.0,
            floor_m: 1.0,
            y_min_m: 0.5,
            ..MaglevParams::default()
        };
        p.validate().unwrap();
        Maglev::new(p)
    }

    #[test]
    fn stops_push_only_into_the_ball_and_release_it_when_the_net_force_points_away() {
        let p = unit_rig();
        let d = |y: f64, v: f64, i: f64| {
            let mut dx = [0.0; 3];
            p.derivative(0.0, &[y, v, i], &i, &mut dx);
            dx
        };
        // On the floor, pulled down (F < m g): held, no motion.
        let dx = d(1.0, 0.3, 0.5);
        assert_eq!((dx[GAP], dx[VELOCITY]), (0.0, 0.0));
        // On the floor, pulled up (F > m g): it lifts off at once.
        let dx = d(1.0, 0.0, 2.0);
        assert_eq!(dx[VELOCITY], 1.0 - 4.0);
        // On the magnet, pulled up (F > m g): held.
        let dx = d(0.0, -0.3, 1.0);
        assert_eq!((dx[GAP], dx[VELOCITY]), (0.0, 0.0));
        // On the magnet, F < m g: it falls away.
        let dx = d(0.0, 0.0, 0.25);
        assert_eq!(dx[VELOCITY], 1.0 - 0.25);
        // In between, no contact force, whatever the force's sign.
        assert_eq!(d(0.6, 0.2, 2.0)[GAP], 0.2);
        assert_eq!(d(0.6, -0.2, 0.1)[GAP], -0.2);
        // At exactly zero net force a stop exerts nothing: a ball moving off
        // it keeps its velocity.
        let dx = d(1.0, -0.1, 1.0);
        assert_eq!((dx[GAP], dx[VELOCITY]), (-0.1, 0.0));
        let dx = d(0.0, 0.1, 0.5);
        assert_eq!((dx[GAP], dx[VELOCITY]), (0.1, 0.0));
    }

    #[test]
    fn constrain_touches_only_states_beyond_a_stop() {
        let p = plant();
        let mut x = [0.004, -0.2, 3.0];
        p.constrain(&mut x);
        assert_eq!(x, [0.004, -0.2, 3.0]);
        let mut x = [0.009, 0.5, 3.0];
        p.constrain(&mut x);
        assert_eq!(x, [0.008, 0.0, 3.0]);
        let mut x = [0.009, -0.5, 3.0];
        p.constrain(&mut x);
        assert_eq!(x, [0.008, -0.5, 3.0]);
        let mut x = [-1e-4, -0.5, 3.0];
        p.constrain(&mut x);
        assert_eq!(x, [0.0, 0.0, 3.0]);
        let mut x = [-1e-4, 0.5, 3.0];
        p.constrain(&mut x);
        assert_eq!(x, [0.0, 0.5, 3.0]);
    }

    #[test]
    fn coil_obeys_faradays_law_with_the_motional_emf() {
        // dλ/dt = v − R I with the flux linkage λ = L(Y) I:
        // L dI/dt + I L′(Y) Ẏ = v − R I, L′ by finite differences of L(Y).
        let base = MaglevParams::<f64>::default();
        let params = MaglevParams {
            force_model: ForceModel::inductance_matched(base.force_constant, base.coil_inductance_h, 0.004),
            ..base
        };
        let p = Maglev::new(params);
        let h = 1e-8;
        for (y, v, i, i_cmd) in [(0.004, 0.05, 3.0, 3.2), (0.002, -0.1, 2.0, 1.0), (0.006, 0.2, 4.0, 4.0)] {
            let mut dx = [0.0; 3];
            p.derivative(0.0, &[y, v, i], &i_cmd, &mut dx);
            let l = p.inductance(y).0;
            let dl_dy = (p.inductance(y + h).0 - p.inductance(y - h).0) / (2.0 * h);
            let flux_rate = l * dx[CURRENT] + i * dl_dy * dx[GAP];
            let want = p.amplifier_voltage(i_cmd, i) - params.coil_resistance_ohm * i;
            approx::assert_relative_eq!(flux_rate, want, max_relative = 1e-6, epsilon = 1e-9);
            assert!(dl_dy < 0.0 && dx[GAP] == v);
        }
    }

    fn voltage_driven(force_model: ForceModel<f64>) -> Maglev<f64> {
        let p = MaglevParams { drive: Drive::Voltage, force_model, ..MaglevParams::default() };
        p.validate().unwrap();
        Maglev::new(p)
    }

    /// Tolerance of the linearized poles against the analytic ones (central
    /// differences of a smooth field).
    const POLE_TOLERANCE: f64 = 1e-5;

    #[test]
    fn voltage_drive_is_in_balance_at_the_equilibrium_voltage_r_i0() {
        let base = MaglevParams::<f64>::default();
        for fm in [
            ForceModel::InverseSquare,
            ForceModel::inductance_matched(base.force_constant, base.coil_inductance_h, 0.004),
        ] {
            let p = voltage_driven(fm);
            for mm in 1..=7 {
                let y = mm as f64 * 1e-3;
                let i0 = p.equilibrium_current(y);
                let v0 = p.equilibrium_input(y);
                approx::assert_relative_eq!(v0, base.coil_resistance_ohm * i0, max_relative = FORCE_TOLERANCE);
                let mut dx = [0.0; 3];
                p.derivative(0.0, &[y, 0.0, i0], &v0, &mut dx);
                assert!(dx[VELOCITY].abs() < 1e-9 && dx[CURRENT].abs() < 1e-9, "{mm} mm: {dx:?}");
                // The amplifier's equilibrium input (I₀) is not one for the coil.
                p.derivative(0.0, &[y, 0.0, i0], &i0, &mut dx);
                assert!(dx[CURRENT] < -1.0, "{mm} mm: {dx:?}");
            }
        }
        // The default stays the current amplifier, whose equilibrium input is I₀.
        let q = plant();
        assert_eq!(q.params.drive, Drive::CurrentAmplifier);
        assert_eq!(q.equilibrium_input(0.004), q.equilibrium_current(0.004));
    }

    #[test]
    fn voltage_drive_linearization_has_poles_plus_minus_a_and_minus_r_over_l() {
        // det(sI − A) = (s + R/L)(s² − a²) = s³ + (R/L) s² − a² s − a² R/L.
        let p = voltage_driven(ForceModel::InverseSquare);
        let (r, l, g) = (p.params.coil_resistance_ohm, p.params.coil_inductance_h, p.params.gravity_m_s2);
        for mm in [1.0, 4.0, 7.0] {
            let y0 = mm * 1e-3;
            let x0 = [y0, 0.0, p.equilibrium_current(y0)];
            let u0 = p.equilibrium_input(y0);
            let steps = [1e-9, 1e-7, 1e-6];
            let mut a = [[0.0; 3]; 3];
            for j in 0..3 {
                let (mut xp, mut xm) = (x0, x0);
                xp[j] += steps[j];
                xm[j] -= steps[j];
                let (mut fp, mut fm) = ([0.0; 3], [0.0; 3]);
                p.derivative(0.0, &xp, &u0, &mut fp);
                p.derivative(0.0, &xm, &u0, &mut fm);
                for i in 0..3 {
                    a[i][j] = (fp[i] - fm[i]) / (2.0 * steps[j]);
                }
            }
            let trace = a[0][0] + a[1][1] + a[2][2];
            let minors = a[0][0] * a[1][1] - a[0][1] * a[1][0] + a[0][0] * a[2][2] - a[0][2] * a[2][0]
                + a[1][1] * a[2][2]
                - a[1][2] * a[2][1];
            let det = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
                - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
                + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
            let a2 = 2.0 * g / y0;
            approx::assert_relative_eq!(-trace, r / l, max_relative = POLE_TOLERANCE);
            approx::assert_relative_eq!(minors, -a2, max_relative = POLE_TOLERANCE);
            approx::assert_relative_eq!(-det, -a2 * r / l, max_relative = POLE_TOLERANCE);
            // The input enters the coil only, with gain 1/L.
            let (mut fp, mut fm) = ([0.0; 3], [0.0; 3]);
            p.derivative(0.0, &x0, &(u0 + 1e-3), &mut fp);
            p.derivative(0.0, &x0, &(u0 - 1e-3), &mut fm);
            approx::assert_relative_eq!((fp[CURRENT] - fm[CURRENT]) / 2e-3, 1.0 / l, max_relative = POLE_TOLERANCE);
            assert_eq!(fp[VELOCITY], fm[VELOCITY]);
        }
    }

    #[test]
    fn voltage_driven_coil_charges_with_time_constant_l_over_r_and_is_rail_limited() {
        // The ball on the floor, a voltage step: I(t) = V/R (1 − e^{−tR/L}).
        let p = voltage_driven(ForceModel::InverseSquare);
        let (r, l) = (p.params.coil_resistance_ohm, p.params.coil_inductance_h);
        let v = 4.0; // 2 A: below the 8 mm lift-off current
        assert!(v / r < p.equilibrium_current(0.008));
        let mut rk = Rk4::<f64, 3>::new();
        let mut x = [0.008, 0.0, 0.0];
        let tau = l / r;
        rk.advance(&p, 0.0, &mut x, &v, tau, 400);
        approx::assert_relative_eq!(x[CURRENT], v / r * (1.0 - (-1.0f64).exp()), max_relative = 1e-8);
        assert_eq!(x[GAP], 0.008);
        // Beyond the rail the voltage is clamped: 100 V acts as 25 V.
        let (mut a, mut b) = ([0.008, 0.0, 0.0], [0.008, 0.0, 0.0]);
        rk.advance(&p, 0.0, &mut a, &100.0, 1e-3, 10);
        rk.advance(&p, 0.0, &mut b, &p.params.rail_v, 1e-3, 10);
        assert_eq!(a, b);
        assert_eq!(p.coil_voltage(-100.0, 1.0), -p.params.rail_v);
    }
}
