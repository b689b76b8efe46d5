//! Paper B's levitation loop: the RBF-NN self-tuning incremental PID
//! (`rbf-pid`), the same loop with fixed gains (`pid`), and an open-loop
//! `constant` DAC voltage — SPEC §3.2, §3.3; paper B eqs. (16)–(42).
//!
//! One sample k, with ỹ the filtered gap (mm) and ũ the filtered PID output:
//!
//! ```text
//! y_raw(k) = poly(V_adc(k))                                   (eq. 42)
//! ỹ(k)     = LPF_300Hz(y_raw)                                 (eq. 41)
//! e(k)     = r(k) − ỹ(k)
//! identifier: X = [ũ(k−1), ỹ(k−1)] → predicts ỹ(k), eq. (21)  (rbf-pid only)
//! J(k)     = ∂y_rbf/∂X₁ = Σ w_j ψ_j (c_j1 − X₁)/η_j²          (eq. 32)
//! ΔK_p = η_P e J x_p,  ΔK_i = η_I e J x_i,  ΔK_d = η_D e J x_d, gains ≥ 0
//! u(k)     = u(k−1) + K_p x_p + K_i x_i + K_d x_d             (eq. 26)
//! ũ(k)     = LPF_200Hz(u)                                     (eq. 41)
//! U(k)     = clamp(U₀ − ũ(k), 0, 10 V)                        (polarity, eq. 10)
//! ```
//!
//! The gain law minimizes the tracking cost ½e² (SPEC §3.2): the paper's
//! eqs. (27)–(35) use the identifier's cost and the opposite sign. The
//! Jacobian is eq. (32) with the ψ_j(k), w_j(k), c_j(k), η_j(k) of the
//! identification pass at X(k), before that pass's update — as the paper
//! writes it — so one forward pass serves both.
//!
//! Polarity: more current lifts the ball (∂Y/∂I < 0) and the PID has positive
//! gains on e = r − y, so the actuator is inverted, `U = U₀ − ũ`, with the
//! bias `U₀ = I₀(Y_nom)/σ` at the nominal 4 mm. Anti-windup: the incremental
//! PID's stored u(k) is clamped to the range that maps into the DAC span
//! `[U₀ − U_max, U₀ − U_min]`.
//!
//! A non-finite measurement is rejected for that sample: the previous command
//! is held, no state changes, and the rejection is counted.

use super::pid::{IncrementalPid, PidGains};
use super::Controller;
use crate::filter::{check_range, LowPass, LowPassParams, ParamError};
use crate::nn::rbf::{Rbf, RbfIdentifier, RbfIdentifierParams};
use crate::plants::maglev::gap_mm_from_volts;
use crate::Real;

/// The RBF 2-3-1 network of paper B Table 1.
pub type MaglevRbf<R> = Rbf<R, 2, 3>;

/// The gain-adaptation rates of the self-tuning PID (SPEC §3.2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GainTuning<R> {
    /// η_P, rate of K_p (the paper reuses ζ for all three).
    pub eta_p: R,
    /// η_I, rate of K_i.
    pub eta_i: R,
    /// η_D, rate of K_d.
    pub eta_d: R,
}

/// Parameters of the maglev PID loop (both `rbf-pid` and `pid`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MaglevPidParams<R> {
    /// T, the sample period (s). SPEC §3.1: 1 ms.
    pub dt_s: R,
    /// Initial (rbf-pid) or fixed (pid) discrete gains, V/mm. Designed at
    /// 4 mm by pole placement (SPEC §3.3); see `neuroctl_sim::design`.
    pub gains: PidGains<R>,
    /// `Some` for the RBF self-tuning PID, `None` for fixed gains.
    pub tuning: Option<GainTuning<R>>,
    /// The RBF identifier (μ, ρ, η_min, initial network).
    pub identifier: RbfIdentifierParams<R, 2, 3>,
    /// Low-pass on the PID output (ũ), eq. (41). *(est.)* 200 Hz.
    pub output_filter_hz: R,
    /// Low-pass on the measured gap (ỹ), eq. (41). *(est.)* 300 Hz.
    pub measurement_filter_hz: R,
    /// Pre-warp both filters (the paper does not).
    pub prewarp: bool,
    /// U₀, the DAC bias (V), eq. (10): I₀(4 mm)/σ.
    pub bias_v: R,
    /// When `Some(s)`, the bias is scheduled on the setpoint,
    /// `U₀(r) = s · r` with s = sqrt(mg/k)/σ in V/mm (I₀ ∝ Y₀, eq. 11).
    /// Off by default.
    pub bias_slope_v_per_mm: Option<R>,
    /// Lowest DAC voltage (V). PCI-1727U: 0 V.
    pub dac_min_v: R,
    /// Highest DAC voltage (V). PCI-1727U: 10 V.
    pub dac_max_v: R,
}

impl<R: Real> MaglevPidParams<R> {
    /// The same parameters in another float type (e.g. designed in f64,
    /// deployed in f32).
    pub fn cast<S: Real>(&self) -> MaglevPidParams<S> {
        let c = |v: R| S::from_f64(v.to_f64());
        let id = &self.identifier;
        MaglevPidParams {
            dt_s: c(self.dt_s),
            gains: PidGains { kp: c(self.gains.kp), ki: c(self.gains.ki), kd: c(self.gains.kd) },
            tuning: self.tuning.map(|t| GainTuning { eta_p: c(t.eta_p), eta_i: c(t.eta_i), eta_d: c(t.eta_d) }),
            identifier: RbfIdentifierParams {
                learning_rate: c(id.learning_rate),
                momentum: c(id.momentum),
                min_width: c(id.min_width),
                initial: Rbf {
                    centres: id.initial.centres.map(|r| r.map(c)),
                    widths: id.initial.widths.map(c),
                    weights: id.initial.weights.map(c),
                },
            },
            output_filter_hz: c(self.output_filter_hz),
            measurement_filter_hz: c(self.measurement_filter_hz),
            prewarp: self.prewarp,
            bias_v: c(self.bias_v),
            bias_slope_v_per_mm: self.bias_slope_v_per_mm.map(c),
            dac_min_v: c(self.dac_min_v),
            dac_max_v: c(self.dac_max_v),
        }
    }

    /// The default RBF identifier of SPEC §3.2: centres c_·1 ∈ {0, 3.5, 7} V,
    /// c_·2 ∈ {1, 4, 7} mm, widths 3, weights 0.1; μ = 0.8, ρ = 0.5 (paper
    /// Table 1); η_min = 0.05 *(est.)*.
    pub fn default_identifier() -> RbfIdentifierParams<R, 2, 3> {
        let f = R::from_f64;
        RbfIdentifierParams {
            learning_rate: f(0.8),
            momentum: f(0.5),
            min_width: f(0.05),
            initial: Rbf {
                centres: [[f(0.0), f(1.0)], [f(3.5), f(4.0)], [f(7.0), f(7.0)]],
                widths: [f(3.0); 3],
                weights: [f(0.1); 3],
            },
        }
    }

    /// Checks every parameter.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_range("dt_s", self.dt_s, R::from_f64(1e-6), R::ONE)?;
        let big = R::from_f64(1e6);
        check_range("gains.kp", self.gains.kp, R::ZERO, big)?;
        check_range("gains.ki", self.gains.ki, R::ZERO, big)?;
        check_range("gains.kd", self.gains.kd, R::ZERO, big)?;
        if let Some(t) = self.tuning {
            check_range("tuning.eta_p", t.eta_p, R::ZERO, big)?;
            check_range("tuning.eta_i", t.eta_i, R::ZERO, big)?;
            check_range("tuning.eta_d", t.eta_d, R::ZERO, big)?;
        }
        self.identifier.validate()?;
        for (name, hz) in
            [("output_filter_hz", self.output_filter_hz), ("measurement_filter_hz", self.measurement_filter_hz)]
        {
            LowPassParams { cutoff_hz: hz, dt_s: self.dt_s, prewarp: self.prewarp }
                .validate()
                .map_err(|_| ParamError::OutOfRange(name))?;
        }
        check_range("dac_min_v", self.dac_min_v, -big, big)?;
        check_range("dac_max_v", self.dac_max_v, self.dac_min_v, big)?;
        check_range("bias_v", self.bias_v, self.dac_min_v, self.dac_max_v)?;
        if let Some(s) = self.bias_slope_v_per_mm {
            check_range("bias_slope_v_per_mm", s, R::ZERO, big)?;
        }
        Ok(())
    }
}

/// What one sample of the maglev loop did, for logging.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MaglevDiagnostics<R> {
    /// Gap from the polynomial, unfiltered (mm).
    pub gap_raw_mm: R,
    /// Filtered gap ỹ (mm).
    pub gap_filtered_mm: R,
    /// Tracking error e = r − ỹ (mm).
    pub error_mm: R,
    /// PID output u (V, before the bias).
    pub u: R,
    /// Filtered PID output ũ (V).
    pub u_filtered: R,
    /// The gains used this sample.
    pub gains: PidGains<R>,
    /// The identified Jacobian ∂ỹ/∂ũ (mm/V); 0 without tuning.
    pub jacobian: R,
    /// Identifier error e_m (mm); 0 without tuning.
    pub identifier_error: R,
    /// Total count of rejected (non-finite) measurements so far.
    pub rejected: u32,
}

/// The maglev PID loop: `rbf-pid` with tuning, `pid` without.
#[derive(Debug, Clone)]
pub struct MaglevPid<R: Real> {
    params: MaglevPidParams<R>,
    pid: IncrementalPid<R>,
    gains: PidGains<R>,
    identifier: RbfIdentifier<R, 2, 3>,
    y_filter: LowPass<R>,
    u_filter: LowPass<R>,
    y_prev: R,
    uf_prev: R,
    last_output: R,
    started: bool,
    rejected: u32,
    last: MaglevDiagnostics<R>,
}

impl<R: Real> MaglevPid<R> {
    /// A controller at its initial state. `params` must validate.
    pub fn new(params: MaglevPidParams<R>) -> Self {
        let lp = |hz| LowPassParams { cutoff_hz: hz, dt_s: params.dt_s, prewarp: params.prewarp };
        Self {
            params,
            pid: IncrementalPid::new(),
            gains: params.gains,
            identifier: RbfIdentifier::new(params.identifier),
            y_filter: LowPass::new(&lp(params.measurement_filter_hz)),
            u_filter: LowPass::new(&lp(params.output_filter_hz)),
            y_prev: R::ZERO,
            uf_prev: R::ZERO,
            last_output: params.bias_v,
            started: false,
            rejected: 0,
            last: MaglevDiagnostics { gains: params.gains, ..Default::default() },
        }
    }

    /// The parameters.
    pub fn params(&self) -> &MaglevPidParams<R> {
        &self.params
    }

    /// The current gains.
    pub fn gains(&self) -> PidGains<R> {
        self.gains
    }

    /// The current identifier network.
    pub fn network(&self) -> &MaglevRbf<R> {
        &self.identifier.net
    }

    fn bias(&self, r_mm: R) -> R {
        match self.params.bias_slope_v_per_mm {
            Some(s) => (s * r_mm).clamp(self.params.dac_min_v, self.params.dac_max_v),
            None => self.params.bias_v,
        }
    }

    fn adapt_gains(&mut self, e: R, y: R) -> (R, R) {
        let Some(t) = self.params.tuning else {
            return (R::ZERO, R::ZERO);
        };
        let step = self.identifier.train_with_jacobian(&[self.uf_prev, self.y_prev], y, Some(0));
        let jac = step.jacobian;
        if !step.accepted {
            return (R::ZERO, step.error);
        }
        let x = self.pid.terms(e);
        let g = PidGains {
            kp: (self.gains.kp + t.eta_p * e * jac * x.xp).max(R::ZERO),
            ki: (self.gains.ki + t.eta_i * e * jac * x.xi).max(R::ZERO),
            kd: (self.gains.kd + t.eta_d * e * jac * x.xd).max(R::ZERO),
        };
        if g.kp.is_finite() && g.ki.is_finite() && g.kd.is_finite() {
            self.gains = g;
        }
        (jac, step.error)
    }
}

impl<R: Real> Controller<R> for MaglevPid<R> {
    /// Gap setpoint r (mm).
    type Reference = R;
    /// Sensor voltage after the ADC (V).
    type Measurement = R;
    /// DAC voltage U (V).
    type Output = R;
    type Diagnostics = MaglevDiagnostics<R>;

    fn update(&mut self, r_mm: &R, volts: &R) -> (R, MaglevDiagnostics<R>) {
        let y_raw = gap_mm_from_volts(*volts);
        if !(y_raw.is_finite() && r_mm.is_finite()) {
            self.rejected = self.rejected.saturating_add(1);
            self.last.rejected = self.rejected;
            return (self.last_output, self.last);
        }
        if !self.started {
            self.started = true;
            self.y_filter.reset(y_raw);
            self.y_prev = y_raw;
            self.pid.preset(*r_mm - y_raw, R::ZERO);
        }
        let y = self.y_filter.update(y_raw);
        let e = *r_mm - y;
        let (jacobian, identifier_error) = self.adapt_gains(e, y);
        let bias = self.bias(*r_mm);
        let (dac_min, dac_max) = (self.params.dac_min_v, self.params.dac_max_v);
        let u = self.pid.update(e, &self.gains, bias - dac_max, bias - dac_min);
        let uf = self.u_filter.update(u);
        let out = (bias - uf).clamp(dac_min, dac_max);
        self.y_prev = y;
        self.uf_prev = uf;
        self.last_output = out;
        self.last = MaglevDiagnostics {
            gap_raw_mm: y_raw,
            gap_filtered_mm: y,
            error_mm: e,
            u,
            u_filtered: uf,
            gains: self.gains,
            jacobian,
            identifier_error,
            rejected: self.rejected,
        };
        (out, self.last)
    }

    fn reset(&mut self) {
        *self = Self::new(self.params);
    }
}

/// Parameters of the open-loop `constant` controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConstantParams<R> {
    /// The DAC voltage to hold (V).
    pub dac_v: R,
}

impl<R: Real> ConstantParams<R> {
    /// Checks the voltage is finite.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_range("dac_v", self.dac_v, R::from_f64(-1e6), R::from_f64(1e6))
    }
}

/// Holds a fixed DAC voltage (open loop), for validating the plant.
#[derive(Debug, Clone, Copy)]
pub struct Constant<R> {
    params: ConstantParams<R>,
}

impl<R: Real> Constant<R> {
    /// A constant-output controller.
    pub fn new(params: ConstantParams<R>) -> Self {
        Self { params }
    }
}

impl<R: Real> Controller<R> for Constant<R> {
    type Reference = R;
    type Measurement = R;
    type Output = R;
    type Diagnostics = MaglevDiagnostics<R>;

    fn update(&mut self, r_mm: &R, volts: &R) -> (R, MaglevDiagnostics<R>) {
        let y = gap_mm_from_volts(*volts);
        let diag = MaglevDiagnostics { gap_raw_mm: y, gap_filtered_mm: y, error_mm: *r_mm - y, ..Default::default() };
        (self.params.dac_v, diag)
    }

    fn reset(&mut self) {}
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plants::maglev::volts_from_gap_mm;

    fn params(tuning: Option<GainTuning<f64>>) -> MaglevPidParams<f64> {
        MaglevPidParams {
            dt_s: 1e-3,
            gains: PidGains { kp: 8.0, ki: 0.3, kd: 60.0 },
            tuning,
            identifier: MaglevPidParams::default_identifier(),
            output_filter_hz: 200.0,
            measurement_filter_hz: 300.0,
            prewarp: false,
            bias_v: 3.29,
            bias_slope_v_per_mm: None,
            dac_min_v: 0.0,
            dac_max_v: 10.0,
        }
    }

    const TUNING: GainTuning<f64> = GainTuning { eta_p: 50.0, eta_i: 5.0, eta_d: 500.0 };

    #[test]
    fn at_the_setpoint_the_loop_outputs_its_bias() {
        for tuning in [None, Some(TUNING)] {
            let mut c = MaglevPid::new(params(tuning));
            let v = volts_from_gap_mm(4.0);
            for _ in 0..100 {
                let (out, d) = c.update(&4.0, &v);
                assert!((out - 3.29).abs() < 1e-9, "{out}");
                assert!(d.error_mm.abs() < 1e-9);
            }
        }
    }

    #[test]
    fn ball_too_low_raises_the_dac_voltage() {
        // Gap larger than the setpoint (ball below it): e < 0, u < 0, U > U₀.
        let mut c = MaglevPid::new(params(None));
        c.update(&4.0, &volts_from_gap_mm(4.0));
        let (out, _) = c.update(&4.0, &volts_from_gap_mm(4.5));
        assert!(out > 3.29);
    }

    #[test]
    fn non_finite_measurement_is_rejected_and_counted() {
        let mut c = MaglevPid::new(params(Some(TUNING)));
        let v = volts_from_gap_mm(4.2);
        let (held, _) = c.update(&4.0, &v);
        let gains = c.gains();
        let (out, d) = c.update(&4.0, &f64::NAN);
        assert_eq!(out, held);
        assert_eq!(d.rejected, 1);
        assert_eq!(c.gains(), gains);
        let (_, d) = c.update(&4.0, &f64::INFINITY);
        assert_eq!(d.rejected, 2);
        let (out, _) = c.update(&4.0, &v);
        assert!(out.is_finite());
    }

    #[test]
    fn output_stays_inside_the_dac_span_for_any_error() {
        let mut c = MaglevPid::new(params(Some(TUNING)));
        for k in 0..2000 {
            let gap = if (k / 50) % 2 == 0 { 0.0 } else { 8.0 };
            let (out, d) = c.update(&4.0, &volts_from_gap_mm(gap));
            assert!((0.0..=10.0).contains(&out));
            assert!(d.gains.kp >= 0.0 && d.gains.ki >= 0.0 && d.gains.kd >= 0.0);
        }
    }

    #[test]
    fn tuning_changes_the_gains_and_fixed_pid_does_not() {
        let mut a = MaglevPid::new(params(Some(TUNING)));
        let mut b = MaglevPid::new(params(None));
        for k in 0..500 {
            let gap = 4.0 + 0.2 * (k as f64 * 0.05).sin();
            a.update(&4.0, &volts_from_gap_mm(gap));
            b.update(&4.0, &volts_from_gap_mm(gap));
        }
        assert_ne!(a.gains(), params(None).gains);
        assert_eq!(b.gains(), params(None).gains);
    }

    #[test]
    fn reset_restores_the_initial_state() {
        let mut c = MaglevPid::new(params(Some(TUNING)));
        let first = c.update(&4.0, &volts_from_gap_mm(4.3)).0;
        for _ in 0..100 {
            c.update(&4.0, &volts_from_gap_mm(4.3));
        }
        c.reset();
        assert_eq!(c.update(&4.0, &volts_from_gap_mm(4.3)).0, first);
    }

    #[test]
    fn maglev_pid_runs_in_f32() {
        let p = MaglevPidParams::<f32> {
            dt_s: 1e-3,
            gains: PidGains { kp: 8.0, ki: 0.3, kd: 60.0 },
            tuning: Some(GainTuning { eta_p: 50.0, eta_i: 5.0, eta_d: 500.0 }),
            identifier: MaglevPidParams::default_identifier(),
            output_filter_hz: 200.0,
            measurement_filter_hz: 300.0,
            prewarp: false,
            bias_v: 3.29,
            bias_slope_v_per_mm: None,
            dac_min_v: 0.0,
            dac_max_v: 10.0,
        };
        p.validate().unwrap();
        let mut c = MaglevPid::new(p);
        let (out, _) = c.update(&4.0f32, &volts_from_gap_mm(4.1f32));
        assert!(out.is_finite());
    }
}
