//! The RBF-NN self-tuning incremental PID of paper B, for any SISO plant —
//! paper B eqs. (16)–(41), corrected as derived in `docs/paper-b-maglev.md`.
//!
//! Reference `r` and measurement `y` come in the plant's own units; the
//! command goes out in the actuator's units. One sample k:
//!
//! ```text
//! ỹ(k)  = LPF_y(y(k))                                   (eq. 41, optional)
//! e(k)  = r(k) − ỹ(k)
//! identifier: X = [X₁(k−1), ỹ(k−1)] → predicts ỹ(k)     (eqs. 16–21)
//!             X₁ = U (the command, default) or ũ          (IdentifierInput)
//!             e_m = ỹ(k) − y_rbf
//! J(k)  = s · ∂y_rbf/∂X₁ = s Σ w_j ψ_j (c_j1 − X₁)/η_j²  (eq. 32)
//!             s = ∂X₁/∂ũ: ±1 for X₁ = U (+ direct, − reverse), 1 for X₁ = ũ
//! x_p = e(k) − e(k−1),  x_i = e(k),  x_d = e(k) − 2e(k−1) + e(k−2)
//! K_X  += η_X e J x_X,  X ∈ {p, i, d},  K_X ≥ 0          (eqs. 27–35, corrected)
//! u(k)  = u(k−1) + K_p x_p + K_i x_i + K_d x_d          (eq. 26)
//! ũ(k)  = LPF_u(u(k))                                   (eq. 41, optional)
//! U(k)  = clamp(U₀ ± ũ(k), U_min, U_max)                 (+ direct, − reverse acting)
//! ```
//!
//! The gain law descends the tracking cost ½e² (the paper writes the
//! identifier's cost and the opposite sign): ∂(½e²)/∂K_X = −e ∂ỹ/∂ũ · ∂u/∂K_X
//! with ∂u/∂K_X = x_X and ∂ỹ/∂ũ ≈ J. The Jacobian is eq. (32) with the ψ_j(k),
//! w_j(k), c_j(k), η_j(k) of the identification pass at X(k), before that
//! pass's update, as the paper writes it — one forward pass serves both.
//!
//! **Identifier input.** Eq. (16) names ũ, the filtered PID output, as X₁.
//! The network's centres must sit where X₁ lives: on a rig whose PID output
//! is the command up to a bias and the action's sign, the centres are
//! naturally placed in command units (paper B's 0, 3.5, 7 V *(est.)* are DAC
//! volts). [`IdentifierInput::Command`] (the default) feeds the identifier
//! the command U(k−1) actually written and converts its Jacobian to
//! ∂ỹ/∂ũ = (∂U/∂ũ)·∂y_rbf/∂U with ∂U/∂ũ = −1 (reverse) or +1 (direct);
//! [`IdentifierInput::FilteredOutput`] is the literal reading X₁ = ũ(k−1).
//! The two are the same network up to a shift and a reflection of X₁:
//! with centres c′ = U₀ ∓ c they give the same J (tested).
//!
//! **Action.** A *reverse-acting* loop (more command lowers the measurement,
//! as for the maglev: more current lifts the ball, lowering the gap) writes
//! `U = U₀ − ũ`; a direct-acting one `U = U₀ + ũ`. Either way the PID sees
//! positive gains on `e = r − ỹ` and a positive plant sensitivity ∂ỹ/∂ũ.
//! **Anti-windup**: the incremental PID's stored u(k) is clamped to the range
//! that maps into `[U_min, U_max]`.
//!
//! **Bias** U₀ is fixed (eq. 10: the equilibrium command at the nominal
//! operating point) or, with `bias_per_reference`, scheduled on the
//! reference: `U₀(r) = s · r`.
//!
//! **Robust modifications** ([`GainRobust`], [`super::robust`],
//! docs/robust-adaptation.md), all off by default so the default is the
//! paper's law on its own code path. With them the gain step is
//!
//! ```text
//! m²  = 1 + γ_n J² (x_p² + x_i² + x_d²)                   normalized gradient
//! ρ   = 1/(1 + T (σ + σ_e |e|))                           σ- and e-modification
//! K_X⁺ = bound(K_X(0) + (K_X − K_X(0)) ρ,  ρ η_X f(e; d₀) J x_X / m²)
//! ```
//!
//! towards the designed (initial) gains K_X(0), with the dead zone f on e
//! and K_X kept in [0, K_max,X] (K_max,X = `gain_max_ratio` · K_X(0), no upper
//! end when the ratio is 0) by a clamp (the default; K ≥ 0 alone is the
//! code's historical clamp), the smooth projection or nothing. The regressor
//! of the gain law is ∂ỹ/∂K_X = J x_X, so m² is I&S's normalization
//! 1 + γ_n ‖φ‖² and each step is at most η_X |e| / (2√γ_n) whatever J and x.
//! Under the saturation rule, while the last command U(k−1) was at an end
//! of the span the step is held (`Freeze`), or held while it pushes U
//! further into that end (`Conditional`; the step moves the next increment
//! by Σ ΔK_X x_X, and U by that times ±1 for the action). The incremental
//! PID's stored u(k) is already clamped to the span (its integral cannot
//! wind up); the identifier keeps learning (U(k−1) is what was applied).
//!
//! **Non-finite input.** A non-finite reference or measurement is rejected
//! for that sample: the previous command is returned, no state changes, and
//! the rejection is counted. An adaptation step that would make a gain or
//! the network non-finite is dropped whole.
//!
//! # Example: a self-tuning PID on a first-order plant
//!
//! ```
//! use neuroctl_core::control::self_tuning_pid::{SelfTuningPid, SelfTuningPidParams, Action};
//! use neuroctl_core::control::pid::PidGains;
//! use neuroctl_core::control::Controller;
//!
//! // Plant: y(k+1) = 0.9 y(k) + 0.1 U(k) (a sampled first-order lag, unit DC gain).
//! let mut p = SelfTuningPidParams::<f64>::default();
//! p.gains = PidGains { kp: 0.5, ki: 0.2, kd: 0.0 };
//! p.action = Action::Direct;
//! p.bias = 0.0;
//! p.output_min = -10.0;
//! p.output_max = 10.0;
//! p.measurement_filter_hz = None;
//! p.output_filter_hz = None;
//! p.validate().unwrap();
//! let mut pid = SelfTuningPid::new(p);
//! let mut y = 0.0;
//! for _ in 0..400 {
//!     let (u, _) = pid.update(&1.0, &y);
//!     y = 0.9 * y + 0.1 * u;
//! }
//! // Integral action: no steady-state error on a step.
//! assert!((y - 1.0).abs() < 1e-6);
//! ```

use super::pid::{IncrementalPid, PidGains, PidTerms};
use super::robust::{bounded, dead_zone, hold, leak, normalization, Bound, Leakage, SaturationRule};
use super::Controller;
use crate::filter::{LowPass, LowPassParams};
use crate::nn::rbf::{Rbf, RbfIdentifier, RbfIdentifierParams};
use crate::params::{check_range, ParamError};
use crate::Real;

/// The RBF 2-3-1 identifier network of paper B (Table 1).
pub type IdentifierNet<R> = Rbf<R, 2, 3>;

/// Which way the command acts on the measurement.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    /// More command raises the measurement: `U = U₀ + ũ`.
    Direct,
    /// More command lowers the measurement: `U = U₀ − ũ` (the maglev gap).
    Reverse,
}

/// What the identifier's first input X₁ is (module docs, "Identifier input").
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IdentifierInput {
    /// X₁ = U(k−1), the command written at the previous sample (after the
    /// bias, the action and the clamp); J = (∂U/∂ũ) ∂y_rbf/∂X₁.
    Command,
    /// X₁ = ũ(k−1), the filtered PID output before the bias (eq. 16 as
    /// printed); J = ∂y_rbf/∂X₁.
    FilteredOutput,
}

/// The gain-adaptation rates η_P, η_I, η_D (the paper reuses one symbol ζ).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GainTuning<R> {
    /// η_P, rate of K_p.
    pub eta_p: R,
    /// η_I, rate of K_i.
    pub eta_i: R,
    /// η_D, rate of K_d.
    pub eta_d: R,
}

/// Parameters of [`SelfTuningPid`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SelfTuningPidParams<R> {
    /// T, the sample period (s). Paper B: 1 ms.
    pub dt_s: R,
    /// Initial (self-tuning) or fixed (`tuning = None`) discrete gains, in
    /// command units per measurement unit (K_i per sample = K_I T, K_d per
    /// sample = K_D / T).
    pub gains: PidGains<R>,
    /// `Some` for the RBF self-tuning law, `None` for fixed gains.
    pub tuning: Option<GainTuning<R>>,
    /// The RBF identifier (μ, ρ, η_min, initial network); inputs
    /// `[X₁ (command units), ỹ (measurement units)]`.
    pub identifier: RbfIdentifierParams<R, 2, 3>,
    /// What X₁ is. Paper B's rig: [`IdentifierInput::Command`] (the DAC
    /// volts, where the initial centres lie).
    pub identifier_input: IdentifierInput,
    /// Cutoff of the eq. (41) low-pass on the measurement (Hz), `None` for
    /// no filter. Paper B *(est.)*: 300 Hz.
    pub measurement_filter_hz: Option<R>,
    /// Cutoff of the eq. (41) low-pass on the PID output (Hz), `None` for no
    /// filter. Paper B *(est.)*: 200 Hz.
    pub output_filter_hz: Option<R>,
    /// Pre-warp both filters (the paper does not).
    pub prewarp: bool,
    /// Direct or reverse acting.
    pub action: Action,
    /// U₀, the command bias (command units), eq. (10).
    pub bias: R,
    /// When `Some(s)`, the bias is scheduled on the reference, `U₀ = s · r`
    /// (command units per measurement unit). Off by default.
    pub bias_per_reference: Option<R>,
    /// Lowest command (e.g. the DAC's 0 V).
    pub output_min: R,
    /// Highest command (e.g. the DAC's 10 V).
    pub output_max: R,
    /// The robust modifications of the gain law (module docs):
    /// [`GainRobust::OFF`] by default, the paper's law.
    pub robust: GainRobust<R>,
}

/// The robust modifications of the self-tuning gain law (module docs,
/// docs/robust-adaptation.md). [`GainRobust::OFF`] is the paper's law with
/// the code's clamp K ≥ 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GainRobust<R> {
    /// σ- and e-modification of each gain towards its designed (initial)
    /// value: ℓ = σ + σ_e |e| (σ_e per measurement unit of |e|).
    pub leakage: Leakage<R>,
    /// d₀, the dead zone on e (measurement units); 0: off. By rule from the
    /// sensor ([`super::robust::dead_zone_width`]).
    pub dead_zone: R,
    /// What the gain law does while the last command was at an end of the
    /// span.
    pub saturation: SaturationRule,
    /// γ_n of the normalized step (1/(measurement² per command unit)²);
    /// 0: off.
    pub normalization: R,
    /// How K_X ∈ [0, K_max,X] is kept.
    pub gain_bound: Bound,
    /// K_max,X / K_X(0); 0: no upper end.
    pub gain_max_ratio: R,
    /// The projection's band as a fraction of K_X(0), in (0, 0.5]
    /// (a gain whose K_X(0) is 0 is clamped).
    pub projection_band: R,
}

impl<R: Real> GainRobust<R> {
    /// Everything off: the paper's law, K ≥ 0.
    pub const OFF: Self = Self {
        leakage: Leakage::OFF,
        dead_zone: R::ZERO,
        saturation: SaturationRule::Ignore,
        normalization: R::ZERO,
        gain_bound: Bound::Clamp,
        gain_max_ratio: R::ZERO,
        projection_band: R::ZERO,
    };

    /// True when the gain law is the paper's (the band matters only to a
    /// projection).
    pub fn is_off(&self) -> bool {
        self.leakage.is_off()
            && self.dead_zone == R::ZERO
            && self.saturation == SaturationRule::Ignore
            && self.normalization == R::ZERO
            && self.gain_bound == Bound::Clamp
            && self.gain_max_ratio == R::ZERO
    }

    /// The same settings in another float type.
    pub fn cast<S: Real>(&self) -> GainRobust<S> {
        let c = |v: R| S::from_f64(v.to_f64());
        GainRobust {
            leakage: self.leakage.cast(),
            dead_zone: c(self.dead_zone),
            saturation: self.saturation,
            normalization: c(self.normalization),
            gain_bound: self.gain_bound,
            gain_max_ratio: c(self.gain_max_ratio),
            projection_band: c(self.projection_band),
        }
    }

    /// Rates, the dead zone and γ_n ≥ 0; the ratio 0 or ≥ 1 (the designed
    /// gains inside the set); a band in (0, 0.5] when the bound projects.
    pub fn validate(&self) -> Result<(), ParamError> {
        let big = R::from_f64(1e9);
        self.leakage.validate("robust.sigma_per_s", "robust.e_sigma")?;
        check_range("robust.dead_zone", self.dead_zone, R::ZERO, big)?;
        check_range("robust.normalization", self.normalization, R::ZERO, big)?;
        check_range("robust.gain_max_ratio", self.gain_max_ratio, R::ZERO, big)?;
        if self.gain_max_ratio != R::ZERO && self.gain_max_ratio < R::ONE {
            return Err(ParamError::OutOfRange("robust.gain_max_ratio"));
        }
        let lo = if self.gain_bound == Bound::Project { R::from_f64(1e-6) } else { R::ZERO };
        check_range("robust.projection_band", self.projection_band, lo, R::HALF)
    }
}

impl<R: Real> Default for GainRobust<R> {
    /// [`GainRobust::OFF`].
    fn default() -> Self {
        Self::OFF
    }
}

/// Paper B's designed baseline gains at 4 mm (V/mm, per sample): the
/// output of the documented pole-placement design (`neuroctl design
/// maglev-positioning`; a test in `neuroctl-maglev` checks these constants
/// against the design), rounded to 6 significant digits.
pub const PAPER_B_GAINS: PidGains<f64> = PidGains { kp: 8.90044, ki: 0.341355, kd: 63.7282 };

/// Paper B's DAC bias U₀ = I₀(4 mm)/σ = 4 mm · sqrt(m g / k) / 1.1 A/V (V).
pub const PAPER_B_BIAS_V: f64 = 3.287_844;

impl<R: Real> SelfTuningPidParams<R> {
    /// Paper B's rig: 1 ms, the designed gains at 4 mm ([`PAPER_B_GAINS`]),
    /// η_X = K_X(0), the 2-3-1 identifier with μ = 0.8, ρ = 0.5, centres
    /// {0, 3.5, 7} V × {1, 4, 7} mm, widths 3, weights 0.1, η_min = 0.05
    /// *(est.)*, fed the DAC command; filters 300 Hz (measurement) and 200 Hz (output) *(est.)*;
    /// reverse acting with U₀ = 3.288 V ([`PAPER_B_BIAS_V`]) on the 0–10 V DAC.
    pub fn paper_b() -> Self {
        let f = R::from_f64;
        let g = PAPER_B_GAINS;
        Self {
            dt_s: f(1e-3),
            gains: PidGains { kp: f(g.kp), ki: f(g.ki), kd: f(g.kd) },
            tuning: Some(GainTuning { eta_p: f(g.kp), eta_i: f(g.ki), eta_d: f(g.kd) }),
            identifier: Self::paper_b_identifier(),
            identifier_input: IdentifierInput::Command,
            measurement_filter_hz: Some(f(300.0)),
            output_filter_hz: Some(f(200.0)),
            prewarp: false,
            action: Action::Reverse,
            bias: f(PAPER_B_BIAS_V),
            bias_per_reference: None,
            output_min: R::ZERO,
            output_max: f(10.0),
            robust: GainRobust::OFF,
        }
    }

    /// Paper B's identifier: μ = 0.8, ρ = 0.5 (Table 1); initial centres
    /// c_·1 ∈ {0, 3.5, 7} V, c_·2 ∈ {1, 4, 7} mm, widths 3, weights 0.1 and
    /// η_min = 0.05 *(est.)*.
    pub fn paper_b_identifier() -> RbfIdentifierParams<R, 2, 3> {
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

    /// The same parameters in another float type (e.g. designed in f64,
    /// deployed in f32).
    pub fn cast<S: Real>(&self) -> SelfTuningPidParams<S> {
        let c = |v: R| S::from_f64(v.to_f64());
        let id = &self.identifier;
        SelfTuningPidParams {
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
            identifier_input: self.identifier_input,
            measurement_filter_hz: self.measurement_filter_hz.map(c),
            output_filter_hz: self.output_filter_hz.map(c),
            prewarp: self.prewarp,
            action: self.action,
            bias: c(self.bias),
            bias_per_reference: self.bias_per_reference.map(c),
            output_min: c(self.output_min),
            output_max: c(self.output_max),
            robust: self.robust.cast(),
        }
    }

    /// Checks every parameter: finite, gains and rates ≥ 0, filter cutoffs
    /// below Nyquist, `output_min < output_max`, the bias inside the output
    /// span, and the identifier's own checks.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_range("dt_s", self.dt_s, R::from_f64(1e-6), R::ONE)?;
        let big = R::from_f64(1e6);
        check_range("gains.kp", self.gains.kp, R::ZERO, big)?;
        check_range("gains.ki", self.gains.ki, R::ZERO, big)?;
        check_range("gains.kd", self.gains.kd, R::ZERO, big)?;
        if let Some(t) = self.tuning {
            let fast = R::from_f64(1e9);
            check_range("tuning.eta_p", t.eta_p, R::ZERO, fast)?;
            check_range("tuning.eta_i", t.eta_i, R::ZERO, fast)?;
            check_range("tuning.eta_d", t.eta_d, R::ZERO, fast)?;
        }
        self.identifier.validate()?;
        for (name, hz) in
            [("measurement_filter_hz", self.measurement_filter_hz), ("output_filter_hz", self.output_filter_hz)]
        {
            if let Some(hz) = hz {
                self.low_pass(hz).validate().map_err(|_| ParamError::OutOfRange(name))?;
            }
        }
        check_range("output_min", self.output_min, -big, big)?;
        check_range("output_max", self.output_max, -big, big)?;
        if self.output_max <= self.output_min {
            return Err(ParamError::OutOfRange("output_max"));
        }
        check_range("bias", self.bias, self.output_min, self.output_max)?;
        if let Some(s) = self.bias_per_reference {
            check_range("bias_per_reference", s, -big, big)?;
        }
        self.robust.validate()
    }

    fn low_pass(&self, cutoff_hz: R) -> LowPassParams<R> {
        LowPassParams { cutoff_hz, dt_s: self.dt_s, prewarp: self.prewarp }
    }
}

impl<R: Real> Default for SelfTuningPidParams<R> {
    /// [`SelfTuningPidParams::paper_b`]: paper B's rig. For another plant,
    /// set at least the gains, the action, the bias and the output span, and
    /// put the identifier's centres where the plant's command and measurement
    /// live.
    fn default() -> Self {
        Self::paper_b()
    }
}

/// What one sample of [`SelfTuningPid`] did.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SelfTuningPidDiagnostics<R> {
    /// The measurement y received (unfiltered).
    pub measurement: R,
    /// The filtered measurement ỹ.
    pub measurement_filtered: R,
    /// The tracking error e = r − ỹ.
    pub error: R,
    /// The PID output u (command units, before the bias and the action).
    pub u: R,
    /// The filtered PID output ũ.
    pub u_filtered: R,
    /// The proportional increment K_p x_p of this sample.
    pub p: R,
    /// The integral increment K_i x_i.
    pub i: R,
    /// The derivative increment K_d x_d.
    pub d: R,
    /// The gains used this sample (after this sample's adaptation).
    pub gains: PidGains<R>,
    /// The identified Jacobian J = ∂ỹ/∂ũ (measurement per command unit),
    /// converted from the network's ∂y_rbf/∂X₁ ([`IdentifierInput`]); 0 with
    /// fixed gains.
    pub jacobian: R,
    /// The identifier's error e_m; 0 with fixed gains.
    pub identifier_error: R,
    /// Count of rejected (non-finite) samples so far.
    pub rejected: u32,
}

/// The self-tuning incremental PID (module docs).
#[derive(Debug, Clone)]
pub struct SelfTuningPid<R: Real> {
    params: SelfTuningPidParams<R>,
    pid: IncrementalPid<R>,
    gains: PidGains<R>,
    identifier: RbfIdentifier<R, 2, 3>,
    y_filter: Option<LowPass<R>>,
    u_filter: Option<LowPass<R>>,
    y_prev: R,
    uf_prev: R,
    last_output: R,
    started: bool,
    rejected: u32,
    last: SelfTuningPidDiagnostics<R>,
    /// The robust modifications are all off: the paper's law's own path.
    paper: bool,
}

impl<R: Real> SelfTuningPid<R> {
    /// A controller at its initial state; `params` must pass `validate()`.
    pub fn new(params: SelfTuningPidParams<R>) -> Self {
        Self {
            params,
            pid: IncrementalPid::new(),
            gains: params.gains,
            identifier: RbfIdentifier::new(params.identifier),
            y_filter: params.measurement_filter_hz.map(|hz| LowPass::new(&params.low_pass(hz))),
            u_filter: params.output_filter_hz.map(|hz| LowPass::new(&params.low_pass(hz))),
            y_prev: R::ZERO,
            uf_prev: R::ZERO,
            last_output: params.bias,
            started: false,
            rejected: 0,
            last: SelfTuningPidDiagnostics { gains: params.gains, ..Default::default() },
            paper: params.robust.is_off(),
        }
    }

    /// The parameters.
    pub fn params(&self) -> &SelfTuningPidParams<R> {
        &self.params
    }

    /// The current gains.
    pub fn gains(&self) -> PidGains<R> {
        self.gains
    }

    /// The current identifier network.
    pub fn network(&self) -> &IdentifierNet<R> {
        &self.identifier.net
    }

    fn bias(&self, r: R) -> R {
        match self.params.bias_per_reference {
            Some(s) => (s * r).clamp(self.params.output_min, self.params.output_max),
            None => self.params.bias,
        }
    }

    /// The identification step and the gain law; returns (J, e_m).
    #[inline]
    fn adapt_gains(&mut self, e: R, y: R) -> (R, R) {
        let Some(t) = self.params.tuning else {
            return (R::ZERO, R::ZERO);
        };
        let (x1, dx1_du) = match (self.params.identifier_input, self.params.action) {
            (IdentifierInput::Command, Action::Reverse) => (self.last_output, -R::ONE),
            (IdentifierInput::Command, Action::Direct) => (self.last_output, R::ONE),
            (IdentifierInput::FilteredOutput, _) => (self.uf_prev, R::ONE),
        };
        let step = self.identifier.train_with_jacobian(&[x1, self.y_prev], y, Some(0));
        let jac = dx1_du * step.jacobian;
        if !step.accepted {
            return (R::ZERO, step.error);
        }
        let x = self.pid.terms(e);
        if !self.paper {
            self.robust_gain_step(t, e, jac, x);
            return (jac, step.error);
        }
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

impl<R: Real> SelfTuningPid<R> {
    /// The gain step with the robust modifications (module docs).
    #[inline(never)]
    fn robust_gain_step(&mut self, t: GainTuning<R>, e: R, jac: R, x: PidTerms<R>) {
        let p = &self.params;
        let rb = p.robust;
        let m = normalization(rb.normalization, jac.sq() * (x.xp.sq() + x.xi.sq() + x.xd.sq()));
        let rho = rb.leakage.factor(p.dt_s, e);
        // The paper's step η f(e; d₀) J x in its order of operations, times
        // 1/m² and ρ: with everything neutral the path is the paper's law
        // bit for bit.
        let ed = dead_zone(e, rb.dead_zone);
        let c = m * rho;
        let steps = [t.eta_p * ed * jac * x.xp * c, t.eta_i * ed * jac * x.xi * c, t.eta_d * ed * jac * x.xd * c];
        let action = match p.action {
            Action::Direct => R::ONE,
            Action::Reverse => -R::ONE,
        };
        let push = action * (steps[0] * x.xp + steps[1] * x.xi + steps[2] * x.xd);
        let (lo, hi) = (p.output_min, p.output_max);
        if hold(rb.saturation, self.last_output >= hi, self.last_output <= lo, push) {
            return;
        }
        let k0 = [p.gains.kp, p.gains.ki, p.gains.kd];
        let k = [self.gains.kp, self.gains.ki, self.gains.kd];
        let next: [R; 3] = core::array::from_fn(|j| {
            let top = if rb.gain_max_ratio > R::ZERO { rb.gain_max_ratio * k0[j] } else { R::from_f64(f64::INFINITY) };
            let band = rb.projection_band * k0[j];
            let bound = if rb.gain_bound == Bound::Project && band <= R::ZERO { Bound::Clamp } else { rb.gain_bound };
            let kl = if rb.leakage.is_off() { k[j] } else { leak(k[j], k0[j], rho) };
            bounded(bound, kl, steps[j], R::ZERO, top, band)
        });
        if next.iter().all(|v| v.is_finite()) {
            self.gains = PidGains { kp: next[0], ki: next[1], kd: next[2] };
        }
    }
}

impl<R: Real> Controller<R> for SelfTuningPid<R> {
    /// The reference r (measurement units).
    type Reference = R;
    /// The measurement y (measurement units).
    type Measurement = R;
    /// The command U (command units), within `[output_min, output_max]`.
    type Output = R;
    type Diagnostics = SelfTuningPidDiagnostics<R>;

    #[inline]
    fn update(&mut self, r: &R, y: &R) -> (R, &SelfTuningPidDiagnostics<R>) {
        let (r, y_raw) = (*r, *y);
        if !(y_raw.is_finite() && r.is_finite()) {
            self.rejected = self.rejected.saturating_add(1);
            self.last.rejected = self.rejected;
            return (self.last_output, &self.last);
        }
        if !self.started {
            self.started = true;
            if let Some(f) = &mut self.y_filter {
                f.reset(y_raw);
            }
            self.y_prev = y_raw;
            self.pid.preset(r - y_raw, R::ZERO);
        }
        let y = match &mut self.y_filter {
            Some(f) => f.update(y_raw),
            None => y_raw,
        };
        let e = r - y;
        let (jacobian, identifier_error) = self.adapt_gains(e, y);
        let bias = self.bias(r);
        let (lo, hi) = (self.params.output_min, self.params.output_max);
        let x = self.pid.terms(e);
        let g = self.gains;
        // The stored u(k) is clamped to the range that maps into [lo, hi].
        let (u_lo, u_hi) = match self.params.action {
            Action::Reverse => (bias - hi, bias - lo),
            Action::Direct => (lo - bias, hi - bias),
        };
        let u = self.pid.update(e, &g, u_lo, u_hi);
        let uf = match &mut self.u_filter {
            Some(f) => f.update(u),
            None => u,
        };
        let out = match self.params.action {
            Action::Reverse => (bias - uf).clamp(lo, hi),
            Action::Direct => (bias + uf).clamp(lo, hi),
        };
        self.y_prev = y;
        self.uf_prev = uf;
        self.last_output = out;
        self.last = SelfTuningPidDiagnostics {
            measurement: y_raw,
            measurement_filtered: y,
            error: e,
            u,
            u_filtered: uf,
            p: g.kp * x.xp,
            i: g.ki * x.xi,
            d: g.kd * x.xd,
            gains: g,
            jacobian,
            identifier_error,
            rejected: self.rejected,
        };
        (out, &self.last)
    }

    fn reset(&mut self) {
        *self = Self::new(self.params);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::robust::normalized_step_bound;

    /// y(k+1) = a y(k) + b U(k): a sampled first-order plant.
    fn first_order(p: SelfTuningPidParams<f64>, a: f64, b: f64, r: f64, n: usize) -> (f64, SelfTuningPid<f64>) {
        let mut c = SelfTuningPid::new(p);
        let mut y = 0.0;
        for _ in 0..n {
            let (u, _) = c.update(&r, &y);
            y = a * y + b * u;
        }
        (y, c)
    }

    fn plain(action: Action) -> SelfTuningPidParams<f64> {
        SelfTuningPidParams {
            gains: PidGains { kp: 0.5, ki: 0.2, kd: 0.0 },
            tuning: None,
            action,
            bias: 0.0,
            output_min: -10.0,
            output_max: 10.0,
            measurement_filter_hz: None,
            output_filter_hz: None,
            ..SelfTuningPidParams::paper_b()
        }
    }

    const STEADY_STATE_TOLERANCE: f64 = 1e-6;

    #[test]
    fn direct_and_reverse_action_both_reach_the_setpoint_of_plants_of_their_sign() {
        let (y, _) = first_order(plain(Action::Direct), 0.9, 0.1, 1.0, 400);
        assert!((y - 1.0).abs() < STEADY_STATE_TOLERANCE, "direct: {y}");
        // A plant whose output falls with the command needs reverse action.
        let (y, _) = first_order(plain(Action::Reverse), 0.9, -0.1, 1.0, 400);
        assert!((y - 1.0).abs() < STEADY_STATE_TOLERANCE, "reverse: {y}");
        // The wrong action on that plant runs away to a limit instead.
        let (y, _) = first_order(plain(Action::Direct), 0.9, -0.1, 1.0, 400);
        assert!((y - 1.0).abs() > 0.5, "wrong action should not converge: {y}");
    }

    #[test]
    fn at_the_setpoint_the_command_is_the_bias() {
        for tuning in [None, SelfTuningPidParams::<f64>::paper_b().tuning] {
            let p = SelfTuningPidParams { tuning, ..SelfTuningPidParams::paper_b() };
            let mut c = SelfTuningPid::new(p);
            for _ in 0..100 {
                let (out, d) = c.update(&4.0, &4.0);
                assert!((out - PAPER_B_BIAS_V).abs() < 1e-12, "{out}");
                assert!(d.error.abs() < 1e-12);
            }
        }
    }

    #[test]
    fn reverse_acting_command_rises_when_the_measurement_is_above_the_reference() {
        // Gap larger than the setpoint (ball too low): e < 0, u < 0, U > U₀.
        let p = SelfTuningPidParams { tuning: None, ..SelfTuningPidParams::paper_b() };
        let mut c = SelfTuningPid::new(p);
        c.update(&4.0, &4.0);
        let (out, _) = c.update(&4.0, &4.5);
        assert!(out > PAPER_B_BIAS_V);
    }

    #[test]
    fn the_pid_terms_add_up_to_the_increment_of_u() {
        let p = SelfTuningPidParams { tuning: None, ..plain(Action::Direct) };
        let p = SelfTuningPidParams { gains: PidGains { kp: 0.7, ki: 0.1, kd: 2.0 }, ..p };
        let mut c = SelfTuningPid::new(p);
        let mut u_prev = 0.0;
        for k in 0..50 {
            let y = 0.01 * k as f64;
            let (_, d) = c.update(&1.0, &y);
            if k > 0 {
                assert!((d.u - u_prev - (d.p + d.i + d.d)).abs() < 1e-12);
            }
            u_prev = d.u;
        }
    }

    #[test]
    fn non_finite_input_is_rejected_counted_and_leaves_the_state() {
        let mut c = SelfTuningPid::new(SelfTuningPidParams::<f64>::paper_b());
        let mut twin = c.clone();
        let (held, _) = c.update(&4.0, &4.2);
        twin.update(&4.0, &4.2);
        let gains = c.gains();
        let (out, d) = c.update(&4.0, &f64::NAN);
        assert_eq!((out, d.rejected), (held, 1));
        assert_eq!(c.gains(), gains);
        let (_, d) = c.update(&f64::INFINITY, &4.2);
        assert_eq!(d.rejected, 2);
        // The next good sample is the twin's, which never saw the bad ones.
        assert_eq!(c.update(&4.0, &4.3).0, twin.update(&4.0, &4.3).0);
        assert_eq!(c.gains(), twin.gains());
    }

    #[test]
    fn output_stays_inside_its_span_and_gains_stay_non_negative() {
        let mut c = SelfTuningPid::new(SelfTuningPidParams::<f64>::paper_b());
        for k in 0..2000 {
            let y = if (k / 50) % 2 == 0 { 0.0 } else { 8.0 };
            let (out, d) = c.update(&4.0, &y);
            assert!((0.0..=10.0).contains(&out));
            assert!(d.gains.kp >= 0.0 && d.gains.ki >= 0.0 && d.gains.kd >= 0.0);
        }
    }

    #[test]
    fn fixed_gains_never_change_and_reset_restores_the_start() {
        let p = SelfTuningPidParams { tuning: None, ..SelfTuningPidParams::paper_b() };
        let mut c = SelfTuningPid::new(p);
        let first = c.update(&4.0, &4.3).0;
        for k in 0..300 {
            c.update(&4.0, &(4.0 + 0.2 * (k as f64 * 0.05).sin()));
        }
        assert_eq!(c.gains(), p.gains);
        c.reset();
        assert_eq!(c.update(&4.0, &4.3).0, first);
    }

    #[test]
    fn validation_rejects_an_empty_span_a_bias_outside_it_and_a_filter_above_nyquist() {
        let ok = SelfTuningPidParams::<f64>::paper_b();
        assert!(ok.validate().is_ok());
        assert!(SelfTuningPidParams { output_max: 0.0, ..ok }.validate().is_err());
        assert!(SelfTuningPidParams { bias: 11.0, ..ok }.validate().is_err());
        assert!(SelfTuningPidParams { output_filter_hz: Some(600.0), ..ok }.validate().is_err());
        assert!(SelfTuningPidParams { dt_s: f64::NAN, ..ok }.validate().is_err());
    }

    /// Runs `p` on a reverse-acting first-order plant around 4 mm:
    /// y(k+1) = 0.95 y + 0.05 (4 + 0.5 (U₀ − U)); returns (U, J) per sample.
    fn reverse_plant_run(p: SelfTuningPidParams<f64>) -> [(f64, f64); RUN] {
        let mut c = SelfTuningPid::new(p);
        let mut y = 4.0;
        let mut out = [(0.0, 0.0); RUN];
        for (k, o) in out.iter_mut().enumerate() {
            let r = if k < RUN / 2 { 4.2 } else { 3.9 };
            let (u, d) = c.update(&r, &y);
            y = 0.95 * y + 0.05 * (4.0 + 0.5 * (p.bias - u));
            *o = (u, d.jacobian);
        }
        out
    }

    const RUN: usize = 3000;

    /// Agreement of the two identifier readings (rounding of U₀ − x only).
    const READING_TOLERANCE: f64 = 1e-9;

    #[test]
    fn the_command_and_pid_output_readings_are_the_same_network_reflected() {
        // X₁ = U = U₀ − ũ (reverse action): centres c₁ in U are centres
        // U₀ − c₁ in ũ, and ∂/∂ũ = −∂/∂U, so J and the whole run agree.
        let cmd = SelfTuningPidParams::<f64>::paper_b();
        assert_eq!(cmd.identifier_input, IdentifierInput::Command);
        let mut lit = cmd;
        lit.identifier_input = IdentifierInput::FilteredOutput;
        for c in &mut lit.identifier.initial.centres {
            c[0] = cmd.bias - c[0];
        }
        let (a, b) = (reverse_plant_run(cmd), reverse_plant_run(lit));
        let mut moved = 0.0f64;
        for ((ua, ja), (ub, jb)) in a.iter().zip(&b) {
            assert!((0.0..10.0).contains(ua), "the comparison needs an unclamped command: {ua}");
            assert!((ua - ub).abs() < READING_TOLERANCE, "{ua} vs {ub}");
            assert!((ja - jb).abs() < READING_TOLERANCE * ja.abs().max(1e-3), "{ja} vs {jb}");
            moved = moved.max(ja.abs());
        }
        assert!(moved > 1e-6, "the identifier never produced a Jacobian");
        // Without the reflection the readings differ: the conversion matters.
        let mut unreflected = cmd;
        unreflected.identifier_input = IdentifierInput::FilteredOutput;
        let c = reverse_plant_run(unreflected);
        assert!(a.iter().zip(&c).any(|((_, ja), (_, jc))| (ja - jc).abs() > 1e-6));
    }

    #[test]
    fn runs_in_f32() {
        // The same loop in f32 and f64 gives the same commands to f32
        // precision (the output is clamped, so finiteness alone proves nothing).
        let p = SelfTuningPidParams::<f64>::paper_b();
        let pf = p.cast::<f32>();
        pf.validate().unwrap();
        let (mut c, mut cf) = (SelfTuningPid::new(p), SelfTuningPid::new(pf));
        let mut moved = 0.0f64;
        for k in 0..100 {
            let y = 4.0 + 0.3 * (k as f64 * 0.1).sin();
            let (u, _) = c.update(&4.0, &y);
            let (uf, _) = cf.update(&4.0f32, &(y as f32));
            assert!((u - uf as f64).abs() < F32_AGREEMENT_V, "k={k}: {u} vs {uf}");
            moved = moved.max((u - PAPER_B_BIAS_V).abs());
        }
        assert!(moved > 100.0 * F32_AGREEMENT_V, "the command must move: {moved}");
    }

    /// Agreement of the f32 and f64 commands (V): f32 rounding of a few
    /// hundred operations on values of order 10, with margin.
    const F32_AGREEMENT_V: f64 = 1e-3;

    // ---- The gain law pinned from first principles (issue 21) ----

    /// Central-difference step for the gradient checks (command units and
    /// gain units alike; the loop below keeps both of order 1).
    const LAW_FD_STEP: f64 = 1e-6;
    /// Relative tolerance of a finite-difference gradient against the law.
    const LAW_FD_TOLERANCE: f64 = 1e-6;

    fn rel_close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * (1e-12 + a.abs().max(b.abs()))
    }

    /// ∂(½e²)/∂K_X from first principles, by finite differences of the
    /// loop's own pieces: the identifier's model ỹ = y_rbf(ũ, ỹ₋₁) (its
    /// *pre-update* network, perturbed in ũ, the command input) and the
    /// incremental PID's output u(K) (perturbed in K_X). Returns
    /// (∂(½e²)/∂K_p, ∂(½e²)/∂K_i, ∂(½e²)/∂K_d, ∂ỹ/∂ũ).
    fn cost_gradient_fd(
        net: &IdentifierNet<f64>,
        x: [f64; 2],
        pid: &IncrementalPid<f64>,
        gains: PidGains<f64>,
        e: f64,
    ) -> ([f64; 3], f64) {
        let h = LAW_FD_STEP;
        let dy_du = (net.output(&[x[0] + h, x[1]]) - net.output(&[x[0] - h, x[1]])) / (2.0 * h);
        let du_dk = |bump: fn(&mut PidGains<f64>, f64)| {
            let (mut up, mut dn) = (gains, gains);
            bump(&mut up, h);
            bump(&mut dn, -h);
            let (mut a, mut b) = (*pid, *pid);
            (a.update(e, &up, f64::NEG_INFINITY, f64::INFINITY) - b.update(e, &dn, f64::NEG_INFINITY, f64::INFINITY))
                / (2.0 * h)
        };
        let d = [du_dk(|g, h| g.kp += h), du_dk(|g, h| g.ki += h), du_dk(|g, h| g.kd += h)];
        // e = r − ỹ(ũ):  ∂(½e²)/∂K = e · ∂e/∂K = −e · ∂ỹ/∂ũ · ∂u/∂K.
        (d.map(|du| -e * dy_du * du), dy_du)
    }

    /// A direct-acting self-tuning loop on the linear plant
    /// y(k+1) = a y(k) + b U(k) (no filters, so ỹ = y and ũ = u), with an
    /// identifier whose centres cover the loop's command and output.
    fn tuned_linear(eta: GainTuning<f64>) -> SelfTuningPidParams<f64> {
        let mut p = SelfTuningPidParams { tuning: Some(eta), ..plain(Action::Direct) };
        p.gains = PidGains { kp: 0.5, ki: 0.2, kd: 0.3 };
        p.identifier.learning_rate = 0.2;
        p.identifier.initial =
            Rbf { centres: [[-1.0, 0.0], [0.5, 0.5], [2.0, 1.0]], widths: [1.5, 1.2, 1.8], weights: [0.4, 0.9, -0.3] };
        p.validate().unwrap();
        p
    }

    #[test]
    fn each_gain_step_is_minus_eta_times_the_gradient_of_half_e_squared_over_the_command_input() {
        let eta = GainTuning { eta_p: 0.3, eta_i: 0.05, eta_d: 0.7 };
        let p = tuned_linear(eta);
        let (a, b) = (0.9, 0.1);
        let mut c = SelfTuningPid::new(p);
        // A shadow of the identifier and of the PID, fed what the controller
        // reports: their pre-update states are what the law must use.
        let mut shadow = RbfIdentifier::new(p.identifier);
        let mut pid = IncrementalPid::<f64>::new();
        let mut gains = p.gains;
        let (mut u_prev, mut y_prev) = (0.0, 0.0);
        let mut y = 0.0;
        let mut checked = [0usize; 3];
        for k in 0..60 {
            let r = if (k / 20) % 2 == 0 { 1.0 } else { 0.4 };
            if k == 0 {
                // The first sample starts the PID's history at e(0) and the
                // identifier's input at ỹ(0).
                pid.preset(r - y, 0.0);
                y_prev = y;
            }
            let e = r - y;
            let x = [u_prev, y_prev];
            let (grad, dy_du) = cost_gradient_fd(&shadow.net, x, &pid, gains, e);
            let (u, d) = c.update(&r, &y);
            let d = *d;
            assert!(rel_close(d.jacobian, dy_du, LAW_FD_TOLERANCE), "k={k}: J {} vs ∂ỹ/∂ũ {dy_du}", d.jacobian);
            let etas = [eta.eta_p, eta.eta_i, eta.eta_d];
            let old = [gains.kp, gains.ki, gains.kd];
            let new = [d.gains.kp, d.gains.ki, d.gains.kd];
            for j in 0..3 {
                let expected = old[j] - etas[j] * grad[j];
                if expected > 0.0 {
                    let step = new[j] - old[j];
                    let want = -etas[j] * grad[j];
                    assert!(
                        (step - want).abs() <= LAW_FD_TOLERANCE * (want.abs() + 1e-3 * old[j]),
                        "k={k} gain {j}: ΔK {step} vs −η ∂(½e²)/∂K {want}"
                    );
                    if want.abs() > 1e-9 {
                        checked[j] += 1;
                    }
                } else {
                    assert_eq!(new[j], 0.0, "k={k} gain {j}: projected onto K ≥ 0");
                }
            }
            shadow.train(&x, y);
            pid.update(e, &d.gains, f64::NEG_INFINITY, f64::INFINITY);
            gains = d.gains;
            (u_prev, y_prev) = (d.u_filtered, y);
            y = a * y + b * u;
        }
        assert!(checked.iter().all(|&n| n >= 30), "too few informative samples: {checked:?}");
    }

    #[test]
    fn scheduled_bias_is_s_times_r_clamped_to_the_span() {
        // At e = 0 with fixed gains the command is the bias alone: U₀ = s·r.
        for (r, want) in [(4.0, 2.0), (1.0, 0.5), (30.0, 10.0), (-3.0, 0.0)] {
            let p =
                SelfTuningPidParams { tuning: None, bias_per_reference: Some(0.5), ..SelfTuningPidParams::paper_b() };
            p.validate().unwrap();
            let mut c = SelfTuningPid::new(p);
            for _ in 0..3 {
                let (out, _) = c.update(&r, &r);
                assert!((out - want).abs() < 1e-12, "r {r}: U {out} vs {want}");
            }
        }
    }

    #[test]
    fn stored_output_is_clamped_to_what_maps_into_the_span_for_either_action() {
        // Held far from the setpoint, the command sits at an end of the span
        // and the stored u(k) exactly where that end maps back to: reverse
        // U = U₀ − u ⇒ u ∈ [U₀ − U_max, U₀ − U_min]; direct U = U₀ + u ⇒
        // u ∈ [U_min − U₀, U_max − U₀].
        let bias = 3.0;
        for (action, y, want_u, want_out) in [
            (Action::Reverse, 9.0, bias - 10.0, 10.0),
            (Action::Reverse, -9.0, bias - 0.0, 0.0),
            (Action::Direct, -9.0, 10.0 - bias, 10.0),
            (Action::Direct, 9.0, 0.0 - bias, 0.0),
        ] {
            let p = SelfTuningPidParams { bias, output_min: 0.0, output_max: 10.0, ..plain(action) };
            let mut c = SelfTuningPid::new(p);
            let mut last = (0.0, 0.0);
            for _ in 0..200 {
                let (out, d) = c.update(&0.0, &y);
                last = (out, d.u);
            }
            assert_eq!(last, (want_out, want_u), "{action:?} at y = {y}");
            // No wind-up: the first sample of opposite error leaves the end.
            let (out, _) = c.update(&0.0, &-y);
            assert!(out != want_out, "{action:?}: still at the end after the error reversed");
        }
    }

    #[test]
    fn a_gain_step_that_overflows_one_gain_is_dropped_whole() {
        // Finite inputs, but e·J·x_p overflows K_p while K_i, K_d (rate 0)
        // stay finite: no gain may change, none may become non-finite.
        let eta = GainTuning { eta_p: 1e9, eta_i: 0.0, eta_d: 0.0 };
        let p = tuned_linear(eta);
        let mut c = SelfTuningPid::new(p);
        c.update(&1.0, &0.0);
        let (_, d) = c.update(&1.0, &0.2);
        assert!(d.jacobian != 0.0);
        let before = c.gains();
        let (_, d) = c.update(&0.0, &-1e200);
        assert_eq!(d.rejected, 0);
        assert_eq!(c.gains(), before, "one overflowing gain drops the whole step");
        assert!(c.gains().kp.is_finite());
    }

    #[test]
    fn cast_keeps_every_parameter() {
        let mut p = tuned_linear(GainTuning { eta_p: 0.3, eta_i: 0.05, eta_d: 0.7 });
        p.measurement_filter_hz = Some(120.0);
        p.output_filter_hz = Some(90.0);
        p.prewarp = true;
        p.bias = 0.25;
        p.bias_per_reference = Some(0.5);
        p.identifier.momentum = 0.3;
        p.identifier.min_width = 0.07;
        assert_eq!(p.cast::<f64>(), p);
        let q = p.cast::<f32>().cast::<f64>();
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-6 * a.abs().max(b.abs());
        assert!(close(q.gains.kd, 0.3) && close(q.tuning.unwrap().eta_d, 0.7) && close(q.identifier.min_width, 0.07));
        assert!(close(q.identifier.initial.widths[2], 1.8) && close(q.identifier.initial.centres[0][0], -1.0));
        assert!(close(q.measurement_filter_hz.unwrap(), 120.0) && close(q.bias_per_reference.unwrap(), 0.5));
        assert_eq!((q.prewarp, q.action), (true, Action::Direct));
    }

    #[test]
    fn validation_rejects_each_parameter_out_of_its_range_and_accepts_the_edges() {
        let ok = SelfTuningPidParams { bias_per_reference: Some(0.5), ..SelfTuningPidParams::<f64>::paper_b() };
        ok.validate().unwrap();
        // Negative spans are fine when ordered.
        SelfTuningPidParams { output_min: -10.0, output_max: -1.0, bias: -5.0, ..ok }.validate().unwrap();
        let bad: [fn(&mut SelfTuningPidParams<f64>); 10] = [
            |p| p.gains.kp = -1.0,
            |p| p.gains.ki = f64::NAN,
            |p| p.gains.kd = -0.1,
            |p| p.tuning.as_mut().unwrap().eta_p = -1.0,
            |p| p.tuning.as_mut().unwrap().eta_i = f64::INFINITY,
            |p| p.tuning.as_mut().unwrap().eta_d = -1.0,
            |p| p.identifier.momentum = 1.0,
            |p| p.measurement_filter_hz = Some(0.0),
            |p| p.output_min = -2e6,
            |p| p.bias_per_reference = Some(f64::NAN),
        ];
        for (k, f) in bad.iter().enumerate() {
            let mut p = ok;
            f(&mut p);
            assert!(p.validate().is_err(), "case {k} must be rejected");
        }
    }

    // ---- The robust modifications (issue 26, docs/robust-adaptation.md) ----

    /// Runs `p` (direct action) on y(k+1) = 0.9 y + 0.1 U with the reference
    /// `r(k)`; calls `each(k, gains before, diagnostics, controller)`.
    fn linear_run(
        p: SelfTuningPidParams<f64>,
        n: usize,
        r: impl Fn(usize, f64) -> f64,
        mut each: impl FnMut(usize, PidGains<f64>, &SelfTuningPidDiagnostics<f64>, &SelfTuningPid<f64>),
    ) {
        let mut c = SelfTuningPid::new(p);
        let mut y = 0.0;
        for k in 0..n {
            let before = c.gains();
            let (u, d) = c.update(&r(k, y), &y);
            let d = *d;
            each(k, before, &d, &c);
            y = 0.9 * y + 0.1 * u;
        }
    }

    fn square(k: usize, _y: f64) -> f64 {
        if (k / 20) & 1 == 0 {
            1.0
        } else {
            0.4
        }
    }

    fn with(p: SelfTuningPidParams<f64>, rb: GainRobust<f64>) -> SelfTuningPidParams<f64> {
        let q = SelfTuningPidParams { robust: rb, ..p };
        q.validate().unwrap();
        q
    }

    fn gains_of(g: PidGains<f64>) -> [f64; 3] {
        [g.kp, g.ki, g.kd]
    }

    const ETA: GainTuning<f64> = GainTuning { eta_p: 0.3, eta_i: 0.05, eta_d: 0.7 };

    #[test]
    fn the_default_gain_law_is_the_papers_with_every_modification_off() {
        let p = SelfTuningPidParams::<f64>::paper_b();
        assert_eq!(p.robust, GainRobust::OFF);
        assert!(p.robust.is_off() && SelfTuningPid::new(p).paper);
        let on: [fn(&mut GainRobust<f64>); 7] = [
            |r| r.leakage.sigma_per_s = 0.1,
            |r| r.leakage.e_sigma = 0.1,
            |r| r.dead_zone = 0.1,
            |r| r.saturation = SaturationRule::Conditional,
            |r| r.normalization = 1.0,
            |r| r.gain_bound = Bound::Off,
            |r| r.gain_max_ratio = 2.0,
        ];
        for (k, f) in on.iter().enumerate() {
            let mut rb = GainRobust::OFF;
            f(&mut rb);
            assert!(!rb.is_off(), "setting {k}");
        }
    }

    #[test]
    fn with_every_modification_neutral_the_robust_gain_step_is_the_papers_bit_for_bit() {
        let p = tuned_linear(ETA);
        let neutral = [
            GainRobust { saturation: SaturationRule::Freeze, ..GainRobust::OFF },
            GainRobust { gain_bound: Bound::Project, projection_band: 0.1, ..GainRobust::OFF },
        ];
        for rb in neutral {
            let q = with(p, rb);
            let mut paper = [[0u64; 3]; 300];
            linear_run(p, 300, square, |k, _, d, _| paper[k] = gains_of(d.gains).map(f64::to_bits));
            let mut moved = false;
            linear_run(q, 300, square, |k, _, d, c| {
                assert!(!c.paper);
                assert!(d.output_in_span(-10.0, 10.0), "the comparison needs an unsaturated run");
                let g = gains_of(d.gains);
                // Inside the projection's inner set (f ≤ 0): the operator is the identity.
                assert!(g.iter().zip(gains_of(p.gains)).all(|(k, k0)| *k >= 0.1 * k0), "k={k}: {g:?}");
                assert_eq!(g.map(f64::to_bits), paper[k], "{rb:?} k={k}");
                moved |= g != gains_of(p.gains);
            });
            assert!(moved, "the law must move the gains");
        }
    }

    impl SelfTuningPidDiagnostics<f64> {
        /// The command, rebuilt from u (direct action, no filters, bias 0),
        /// strictly inside the span.
        fn output_in_span(&self, lo: f64, hi: f64) -> bool {
            self.u_filtered > lo && self.u_filtered < hi
        }
    }

    /// How close the sampled leak's rate comes to σ (module robust: σT/2).
    const LEAK_RATE_TOLERANCE: f64 = 1e-2;

    #[test]
    fn sigma_modification_returns_each_gain_to_its_designed_value_at_the_rate_sigma() {
        let sigma = 3.0;
        let p = tuned_linear(ETA);
        let q = with(p, GainRobust { leakage: Leakage { sigma_per_s: sigma, e_sigma: 0.0 }, ..GainRobust::OFF });
        let (k0, n, moving) = (gains_of(p.gains), 400, 200);
        let (mut at_switch, mut end) = ([0.0; 3], [0.0; 3]);
        // 200 samples of the square wave move the gains; then r = y: e = 0
        // exactly, no gradient, only the leak.
        linear_run(
            q,
            moving + n,
            |k, y| if k < moving { square(k, y) } else { y },
            |k, _, d, _| {
                if k == moving - 1 {
                    at_switch = gains_of(d.gains);
                }
                if k >= moving {
                    assert_eq!(d.error, 0.0);
                }
                end = gains_of(d.gains);
            },
        );
        let want = (1.0 + sigma * q.dt_s).powi(-(n as i32));
        for j in 0..3 {
            let d0 = at_switch[j] - k0[j];
            assert!(d0.abs() > 1e-4, "gain {j} did not move");
            let ratio = (end[j] - k0[j]) / d0;
            assert!((ratio - want).abs() < 1e-9, "gain {j}: {ratio} vs {want}");
            let rate = -ratio.ln() / (n as f64 * q.dt_s);
            assert!((rate / sigma - 1.0).abs() < LEAK_RATE_TOLERANCE, "gain {j}: rate {rate}");
        }
    }

    #[test]
    fn e_modification_scales_the_first_step_by_one_over_one_plus_t_sigma_e_e_and_never_leaks_at_zero_error() {
        let e_sigma = 200.0;
        let p = tuned_linear(ETA);
        let q = with(p, GainRobust { leakage: Leakage { sigma_per_s: 0.0, e_sigma }, ..GainRobust::OFF });
        let k0 = gains_of(p.gains);
        // The first sample whose step is not zero: the same history in both.
        let mut paper = None;
        linear_run(p, 50, square, |k, _, d, _| {
            if paper.is_none() && gains_of(d.gains) != k0 {
                paper = Some((k, gains_of(d.gains), d.error));
            }
        });
        let (k1, g_paper, e) = paper.expect("the law moves the gains");
        let mut emod = [0.0; 3];
        linear_run(q, k1 + 1, square, |k, _, d, _| {
            if k == k1 {
                emod = gains_of(d.gains);
            }
        });
        let rho = 1.0 / (1.0 + q.dt_s * e_sigma * f64::abs(e));
        for j in 0..3 {
            let step = g_paper[j] - k0[j];
            if step.abs() > 1e-9 {
                assert!(((emod[j] - k0[j]) / step - rho).abs() < 1e-9, "gain {j}");
            }
        }
        // At e = 0, nothing leaks.
        let mut held = None;
        linear_run(
            q,
            300,
            |k, y| if k < 100 { square(k, y) } else { y },
            |k, _, d, _| {
                if k == 100 {
                    held = Some(d.gains);
                }
                if k > 100 {
                    assert_eq!(Some(d.gains), held, "k={k}");
                }
            },
        );
        assert_ne!(held.map(gains_of), Some(k0));
    }

    #[test]
    fn nothing_moves_inside_the_dead_zone_and_outside_it_only_the_excess_drives() {
        let p = tuned_linear(ETA);
        let q = with(p, GainRobust { dead_zone: 2.0, ..GainRobust::OFF });
        let mut paper_moved = false;
        linear_run(p, 300, square, |_, _, d, _| paper_moved |= d.gains != p.gains);
        assert!(paper_moved);
        linear_run(q, 300, square, |k, _, d, _| {
            assert!(d.error.abs() < 2.0, "the run must stay in the zone");
            assert_eq!(d.gains, p.gains, "k={k}: a gain moved inside the dead zone");
        });
        // Outside: the first step is the paper's times (|e| − d₀)/|e|.
        let d0 = 0.2;
        let q = with(p, GainRobust { dead_zone: d0, ..GainRobust::OFF });
        let k0 = gains_of(p.gains);
        let mut first = None;
        linear_run(p, 50, square, |k, _, d, _| {
            if first.is_none() && d.gains != p.gains {
                first = Some((k, gains_of(d.gains), d.error));
            }
        });
        let (k1, g_paper, e) = first.unwrap();
        assert!(e.abs() > d0);
        linear_run(q, k1 + 1, square, |k, _, d, _| {
            if k == k1 {
                for j in 0..3 {
                    let step = g_paper[j] - k0[j];
                    if step.abs() > 1e-9 {
                        let ratio = (d.gains_array()[j] - k0[j]) / step;
                        assert!((ratio - (e.abs() - d0) / e.abs()).abs() < 1e-9, "gain {j}: {ratio}");
                    }
                }
            }
        });
    }

    impl SelfTuningPidDiagnostics<f64> {
        fn gains_array(&self) -> [f64; 3] {
            gains_of(self.gains)
        }
    }

    #[test]
    fn nothing_adapts_while_saturated_under_freeze_and_conditional_holds_only_steps_that_push_further() {
        // A span of ±1.2 for the square wave 1 ↔ 0.4 on a unit-gain plant:
        // the command saturates at the wave's edges, with steps of either
        // sign (the identified J changes sign while it learns).
        let p = SelfTuningPidParams { output_min: -1.2, output_max: 1.2, ..tuned_linear(ETA) };
        let r = square;
        for rule in [SaturationRule::Ignore, SaturationRule::Freeze, SaturationRule::Conditional] {
            let q = with(p, GainRobust { saturation: rule, ..GainRobust::OFF });
            let (mut last_out, mut seen) = (0.0, [0usize; 3]);
            let mut c = SelfTuningPid::new(q);
            let mut y = 0.0;
            for k in 0..1000 {
                let before = c.gains();
                let (u, d) = c.update(&r(k, y), &y);
                let d = *d;
                let saturated = last_out >= 1.2 || last_out <= -1.2;
                // The step's push on U (direct action) has the sign of e J.
                let pushes_further =
                    (last_out >= 1.2 && d.error * d.jacobian > 0.0) || (last_out <= -1.2 && d.error * d.jacobian < 0.0);
                let held = match rule {
                    SaturationRule::Ignore => false,
                    SaturationRule::Freeze => saturated,
                    SaturationRule::Conditional => pushes_further,
                };
                if held {
                    assert_eq!(d.gains, before, "{rule:?} k={k}: moved while saturated");
                    seen[0] += 1;
                } else if saturated && d.error * d.jacobian != 0.0 {
                    assert_ne!(d.gains, before, "{rule:?} k={k}: must adapt");
                    seen[1 + pushes_further as usize] += 1;
                }
                last_out = u;
                y = 0.9 * y + 0.1 * u;
            }
            // Each case happened: saturated samples that adapt (Ignore), that
            // are held (Freeze), and both kinds under Conditional.
            match rule {
                SaturationRule::Ignore => assert!(seen[0] == 0 && seen[1] + seen[2] > 0, "{seen:?}"),
                SaturationRule::Freeze => assert!(seen[0] > 0 && seen[1] + seen[2] == 0, "{seen:?}"),
                SaturationRule::Conditional => assert!(seen[0] > 0 && seen[1] > 0 && seen[2] == 0, "{seen:?}"),
            }
        }
    }

    #[test]
    fn the_normalized_step_is_bounded_by_eta_e_over_two_root_gamma_for_any_jacobian_and_terms() {
        // Errors and terms of order 10 (a square wave of 10 ↔ 4): the
        // paper's step is η e J x with |J x| up to order 1.
        let p = SelfTuningPidParams { output_min: -100.0, output_max: 100.0, ..tuned_linear(ETA) };
        let gamma_n = 1e4;
        let q = with(p, GainRobust { normalization: gamma_n, ..GainRobust::OFF });
        let etas = [ETA.eta_p, ETA.eta_i, ETA.eta_d];
        let big_r = |k: usize, y: f64| 10.0 * square(k, y);
        let mut checked = 0;
        linear_run(q, 400, big_r, |k, before, d, _| {
            for (j, eta) in etas.iter().enumerate() {
                let step = (d.gains_array()[j] - gains_of(before)[j]).abs();
                let bound = normalized_step_bound(*eta, d.error, gamma_n);
                assert!(step <= bound * (1.0 + 1e-12), "k={k} gain {j}: {step} > {bound}");
                checked += (step > 0.0) as usize;
            }
        });
        assert!(checked > 100);
        // Unnormalized, the same run steps far beyond it.
        let mut beyond = false;
        linear_run(p, 400, big_r, |_, before, d, _| {
            for (j, eta) in etas.iter().enumerate() {
                let step = (d.gains_array()[j] - gains_of(before)[j]).abs();
                beyond |= step > 10.0 * normalized_step_bound(*eta, d.error, gamma_n);
            }
        });
        assert!(beyond, "the test needs steps the normalization bounds");
    }

    #[test]
    fn projected_gains_never_leave_zero_to_the_ratio_times_their_design_and_the_clamp_reaches_its_end() {
        let p = SelfTuningPidParams { output_min: -100.0, output_max: 100.0, ..tuned_linear(ETA) };
        let k0 = gains_of(p.gains);
        for bound in [Bound::Project, Bound::Clamp] {
            let q =
                with(p, GainRobust { gain_bound: bound, gain_max_ratio: 2.0, projection_band: 0.1, ..GainRobust::OFF });
            let mut in_band = false;
            let mut at_top = false;
            linear_run(
                q,
                400,
                |k, y| 10.0 * square(k, y),
                |k, _, d, _| {
                    for (j, g) in d.gains_array().iter().enumerate() {
                        assert!((0.0..=2.0 * k0[j]).contains(g), "{bound:?} k={k} gain {j}: {g}");
                        in_band |= *g > 1.8 * k0[j] || *g < 0.2 * k0[j];
                        at_top |= *g == 2.0 * k0[j];
                    }
                },
            );
            assert!(in_band, "{bound:?}: the bound must be reached");
            if bound == Bound::Clamp {
                assert!(at_top, "the clamp holds a gain at its end");
            }
        }
    }

    #[test]
    fn robust_gain_validation_rejects_each_setting_out_of_its_range() {
        let ok = SelfTuningPidParams::<f64>::paper_b();
        let bad: [fn(&mut GainRobust<f64>); 7] = [
            |r| r.leakage.sigma_per_s = -1.0,
            |r| r.leakage.e_sigma = f64::INFINITY,
            |r| r.dead_zone = -0.1,
            |r| r.normalization = f64::NAN,
            |r| r.gain_max_ratio = 0.5,
            |r| r.projection_band = 0.7,
            |r| (r.gain_bound, r.projection_band) = (Bound::Project, 0.0),
        ];
        for (k, f) in bad.iter().enumerate() {
            let mut p = ok;
            f(&mut p.robust);
            assert!(p.validate().is_err(), "case {k} must be rejected");
        }
        let mut p = ok;
        p.robust =
            GainRobust { gain_max_ratio: 1.0, gain_bound: Bound::Project, projection_band: 0.5, ..GainRobust::OFF };
        p.validate().unwrap();
    }

    #[test]
    fn the_robust_gain_step_runs_in_f32_and_casts_keep_its_settings() {
        let rb = GainRobust {
            leakage: Leakage { sigma_per_s: 0.5, e_sigma: 0.25 },
            dead_zone: 0.0078125,
            saturation: SaturationRule::Freeze,
            normalization: 2.0,
            gain_bound: Bound::Project,
            gain_max_ratio: 3.0,
            projection_band: 0.125,
        };
        let p = with(SelfTuningPidParams::paper_b(), rb);
        assert_eq!(p.cast::<f32>().cast::<f64>().robust, rb);
        let mut c = SelfTuningPid::new(p.cast::<f32>());
        for k in 0..200 {
            let y = 4.0 + 0.3 * (k as f32 * 0.1).sin();
            let (u, d) = c.update(&4.0, &y);
            assert!(u.is_finite() && d.gains.kp.is_finite() && d.gains.kp >= 0.0);
        }
    }
}
