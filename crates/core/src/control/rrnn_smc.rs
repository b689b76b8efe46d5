//! Robust recurrent-neural-network sliding-mode control, one axis — paper A
//! eqs. (11)–(44), docs/paper-a-xy-table.md#controllers (signs corrected).
//!
//! ```text
//! e  = θ_m − θ_r,   ė = θ̇_m − θ̂̇_r,   ∫e += e T
//! S  = ė + 2λ e + λ² ∫e                                   (11)
//! x  = [e / e_scale, ė / ė_scale]
//! Ŵ_RNN = Σ_k Φ_k Θ_k(x; δ, v, r, Θ(N−1))                 (31)–(32)
//! U  = Ŵ_RNN + U_r + K_s S,   U_r = Ĥ                     (29), (30), (34), (43)
//! dΦ_k/dt  = α1 S Θ_k                                     (39)
//! dδ_ik/dt = α2 S Φ_k ∂Θ_k/∂δ_ik                          (40)
//! dv_ik/dt = α3 S Φ_k ∂Θ_k/∂v_ik                          (41)
//! dr_k/dt  = α4 S Φ_k ∂Θ_k/∂r_k                           (42)
//! dĤ/dt    = α5 S                                         (44)
//! ```
//!
//! With the computed-torque structure `B_n⁻¹Ṡ = B_n⁻¹A_n S + W − U`, the
//! ideal law `U = W + K_s S` gives `B_n⁻¹Ṡ = (B_n⁻¹A_n − K_s) S` and
//! `V₁ = ½ B_n⁻¹ S²` (positive: the paper prints it negative). The network
//! and Ĥ learn W online; the Lyapunov function
//! `V = ½ B_n⁻¹ S² + Σ Φ̃²/(2α1) + … + H̃²/(2α5)` is non-increasing under the
//! laws above.
//!
//! **Variants** ([`Law`]): `rrnn-smc` (the paper's), `rnn` (no robust
//! compensator Ĥ, the paper's baseline), `smc-pid` (K_s S alone, i.e. a PID
//! with K_p = 2λK_s, K_i = λ²K_s, K_d = K_s). [`AxisControllerParams::
//! model_feedforward`] adds the ideal W computed from the nominal model
//! (A_n, B_n) and the reference acceleration — the paper's eq. (19)
//! computed-torque law — used by the Lyapunov tests.
//!
//! **Discretization.** Every T: read the encoder → e, ė, ∫e, S → forward
//! pass → U → saturate → parameter updates `p += g·α·(…)` with the
//! pre-update Φ → store Θ(N). Whether the paper's rates include T is not
//! known: by default (`PerSample = false`) the continuous laws are integrated
//! by forward Euler (g = T); the other reading uses g = 1.
//!
//! **Velocity.** ė uses the reference velocity minus a filtered backward
//! difference of the encoder angle (eq. 41 low-pass, cutoff
//! `velocity_filter_hz`): one encoder count (1 µm, 1.57 mrad) per 1 ms
//! sample is a 1.57 rad/s step. At the first sample the estimate starts at
//! the reference rate (the axis starts on its trajectory).
//!
//! **Projection** keeps δ ≥ δ_min, |r_k| ≤ r_max, |Φ_k| ≤ U_max and
//! |Ĥ| ≤ U_max; projection onto a convex set keeps the Lyapunov argument.
//! These four clamps are the code's, not the paper's: [`AxisRobust`] makes
//! each one a clamp (the default), the smooth projection operator or nothing.
//!
//! **Robust modifications** ([`AxisRobust`], [`super::robust`],
//! docs/robust-adaptation.md), all off by default so the default is the
//! paper's law on its own code path. With them, every adapted parameter θ
//! (Φ_k, δ_ik, v_ik, r_k, Ĥ) with its initial value θ* takes the step
//!
//! ```text
//! ρ  = 1/(1 + T (σ + σ_e |S|))                       σ- and e-modification
//! θ⁺ = bound(θ* + (θ − θ*) ρ,  ρ g α f(S; d₀) ψ_θ)   dead zone on S; clamp, projection or none
//! ```
//!
//! (ψ_θ the regressor of θ's law above: Θ_k, Φ_k ∂Θ_k/∂δ_ik, …, 1 for Ĥ).
//! Under the saturation rule, while |U| ≥ U_max (before the clamp) the
//! parameters are held (`Freeze`), or held while S pushes U further into its
//! limit (`Conditional`; every law's step moves U with the sign of S to
//! first order, since ∂U/∂Φ_k = Θ_k ≥ 0, ∂U/∂Ĥ = 1 and the other steps are
//! Φ_k times a descent direction of Θ_k), and ∫e likewise with the sign of
//! e (K_s λ² > 0). Θ(N−1), the network's state, is always updated.
//!
//! # Example: `smc-pid` on a user-defined axis
//!
//! ```
//! use neuroctl_core::control::rrnn_smc::{AxisControllerParams, AxisMeasurement, AxisReference, Law, RrnnSmc};
//! use neuroctl_core::control::Controller;
//!
//! // A frictionless axis J θ̈ = K_t U, J = 5e-3, K_t = 1, held at θ = 0
//! // from a 10 mrad error; exact Euler steps of 1 ms.
//! let mut p = AxisControllerParams::<f64>::paper_a_x();
//! p.law = Law::SmcPid;
//! let mut c = RrnnSmc::<f64, 10>::new(p);
//! let (mut theta, mut omega) = (0.01, 0.0);
//! for _ in 0..2000 {
//!     let m = AxisMeasurement { angle_rad: theta, rate_rad_s: Some(omega) };
//!     let (u, _) = c.update(&AxisReference::default(), &m);
//!     omega += 1e-3 * u / 5e-3;
//!     theta += 1e-3 * omega;
//! }
//! assert!(theta.abs() < 1e-5, "settled: {theta}");
//! ```

use super::robust::{bounded, dead_zone, hold, leak, Bound, ErrorGains, Leakage, SaturationRule};
use super::Controller;
use crate::filter::{LowPass, LowPassParams};
use crate::nn::recurrent::RecurrentGaussian;
use crate::nn::recurrent::RecurrentPass;
use crate::params::{check_range, ParamError};
use crate::Real;

/// Network inputs m = 2 ([e, ė]).
pub const INPUTS: usize = 2;

/// The longest impulse response [`AxisControllerParams::s_error_gains`]
/// sums (samples).
pub const ERROR_GAINS_MAX_SAMPLES: usize = 1_000_000;

/// The three controllers of docs/paper-a-xy-table.md#variants.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Law {
    /// U = Ŵ_RNN + U_r + K_s S.
    RrnnSmc,
    /// U = Ŵ_RNN + K_s S.
    Rnn,
    /// U = K_s S.
    SmcPid,
}

/// Parameters of one axis' controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisControllerParams<R> {
    /// T (s). Paper A: 1 ms.
    pub dt_s: R,
    /// Which controller.
    pub law: Law,
    /// λ (1/s): 60 (x), 90 (y).
    pub lambda_per_s: R,
    /// K_s (A per rad/s): 0.55 (x), 0.75 (y).
    pub ks: R,
    /// α1 … α5: (0.9, 0.007, 0.001, 0.01, 0.02) x, (0.75, 0.005, 0.001,
    /// 0.001, 0.21) y.
    pub alpha: [R; 5],
    /// Read the rates as per-sample increments (g = 1) instead of
    /// continuous-time rates integrated by Euler (g = T, the default).
    pub per_sample_rates: bool,
    /// e_scale (rad) *(est.)*: paper A's default is U_max/(2λK_s), the
    /// linear range of K_s S (docs/estimates.md#a23).
    pub e_scale_rad: R,
    /// ė_scale (rad/s) *(est.)*: paper A's default is U_max/K_s
    /// (docs/estimates.md#a24).
    pub edot_scale_rad_s: R,
    /// U_max (A): the drive's current limit, 3.96 A (3.8 N·m).
    pub u_max_a: R,
    /// δ_min, the smallest width (projection) *(est.)* 0.05.
    pub delta_min: R,
    /// r_max, the largest |r_k| (projection) *(est.)* 1.
    pub r_max: R,
    /// Cutoff of the encoder-velocity filter (Hz) *(est.)*: paper A's
    /// default is 234.3 Hz (docs/estimates.md#a22).
    pub velocity_filter_hz: R,
    /// Add the ideal computed-torque W from the nominal model (eq. 19).
    pub model_feedforward: bool,
    /// A_n = −B/J (1/s), nominal, for the feedforward and V.
    pub a_n: R,
    /// B_n = K_t/J (rad/s² per A), nominal.
    pub b_n: R,
    /// The robust modifications (module docs): [`AxisRobust::OFF`] by
    /// default, the paper's laws.
    pub robust: AxisRobust<R>,
}

/// The robust modifications of one axis' adaptation (module docs,
/// docs/robust-adaptation.md). [`AxisRobust::OFF`] is the paper's law with
/// the code's four clamps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisRobust<R> {
    /// σ- and e-modification on every adapted parameter, towards its
    /// initial value: ℓ = σ + σ_e |S| (σ_e per rad/s of S).
    pub leakage: Leakage<R>,
    /// d₀, the dead zone on S (rad/s); 0: off. By rule from the encoder
    /// ([`AxisControllerParams::s_error_gains`], [`super::robust::dead_zone_width`]).
    pub dead_zone_rad_s: R,
    /// What the adaptation and ∫e do while |U| ≥ U_max.
    pub saturation: SaturationRule,
    /// How each |Φ_k| ≤ U_max is kept.
    pub phi_bound: Bound,
    /// How |Ĥ| ≤ U_max is kept.
    pub h_bound: Bound,
    /// How each |r_k| ≤ r_max is kept.
    pub r_bound: Bound,
    /// How each δ_ik ≥ δ_min is kept.
    pub delta_bound: Bound,
    /// The projection's band as a fraction of each set's scale (U_max for
    /// Φ and Ĥ, r_max, δ_min), in (0, 0.5]: the band is ε U_max wide, etc.
    pub projection_band: R,
}

impl<R: Real> AxisRobust<R> {
    /// Everything off: the paper's laws, the four clamps.
    pub const OFF: Self = Self {
        leakage: Leakage::OFF,
        dead_zone_rad_s: R::ZERO,
        saturation: SaturationRule::Ignore,
        phi_bound: Bound::Clamp,
        h_bound: Bound::Clamp,
        r_bound: Bound::Clamp,
        delta_bound: Bound::Clamp,
        projection_band: R::ZERO,
    };

    /// True when the update is the paper's law (the band matters only to a
    /// projection).
    pub fn is_off(&self) -> bool {
        self.leakage.is_off()
            && self.dead_zone_rad_s == R::ZERO
            && self.saturation == SaturationRule::Ignore
            && [self.phi_bound, self.h_bound, self.r_bound, self.delta_bound] == [Bound::Clamp; 4]
    }

    /// The same settings in another float type.
    pub fn cast<S: Real>(&self) -> AxisRobust<S> {
        AxisRobust {
            leakage: self.leakage.cast(),
            dead_zone_rad_s: S::from_f64(self.dead_zone_rad_s.to_f64()),
            saturation: self.saturation,
            phi_bound: self.phi_bound,
            h_bound: self.h_bound,
            r_bound: self.r_bound,
            delta_bound: self.delta_bound,
            projection_band: S::from_f64(self.projection_band.to_f64()),
        }
    }

    /// Rates ≥ 0, the dead zone ≥ 0, a band in (0, 0.5] when a bound
    /// projects.
    pub fn validate(&self) -> Result<(), ParamError> {
        self.leakage.validate("robust.sigma_per_s", "robust.e_sigma")?;
        check_range("robust.dead_zone_rad_s", self.dead_zone_rad_s, R::ZERO, R::from_f64(1e9))?;
        let projects = [self.phi_bound, self.h_bound, self.r_bound, self.delta_bound].contains(&Bound::Project);
        if projects {
            check_range("robust.projection_band", self.projection_band, R::from_f64(1e-6), R::HALF)?;
        } else {
            check_range("robust.projection_band", self.projection_band, R::ZERO, R::HALF)?;
        }
        Ok(())
    }
}

impl<R: Real> Default for AxisRobust<R> {
    /// [`AxisRobust::OFF`].
    fn default() -> Self {
        Self::OFF
    }
}

impl<R: Real> AxisControllerParams<R> {
    /// Paper A's x axis (experiment section): α = (0.9, 0.007, 0.001, 0.01,
    /// 0.02), K_s = 0.55, λ = 60 1/s, T = 1 ms, the nominal model of eq. (5)
    /// (J = 2.9e-3, B = 0.1003, K_t = 0.96), a 4 mm/rev screw for the input
    /// scales, U_max = 3.8 N·m / K_t, and the *(est.)* values of
    /// `docs/estimates.md`.
    pub fn paper_a_x() -> Self {
        Self::paper_a(&crate::plants::xy_table::AxisParams::paper_x(), [0.9, 0.007, 0.001, 0.01, 0.02], 0.55, 60.0)
    }

    /// Paper A's y axis: α = (0.75, 0.005, 0.001, 0.001, 0.21), K_s = 0.75,
    /// λ = 90 1/s and the nominal model of eq. (6) (J = 2.79e-3,
    /// B = 0.1015); otherwise as [`Self::paper_a_x`].
    pub fn paper_a_y() -> Self {
        Self::paper_a(&crate::plants::xy_table::AxisParams::paper_y(), [0.75, 0.005, 0.001, 0.001, 0.21], 0.75, 90.0)
    }

    fn paper_a(axis: &crate::plants::xy_table::AxisParams<R>, alpha: [f64; 5], ks: f64, lambda: f64) -> Self {
        let f = R::from_f64;
        let u_max = f(3.8) / axis.kt_nm_per_a;
        // The ė filter at five times the faster axis' sliding-surface
        // bandwidth |A_n − B_n K_s| (y: 294.4 1/s): docs/estimates.md#a22.
        let y = crate::plants::xy_table::AxisParams::<f64>::paper_y();
        let bandwidth = (y.a_n() - y.b_n() * 0.75).abs() / (2.0 * core::f64::consts::PI);
        Self {
            dt_s: f(1e-3),
            law: Law::RrnnSmc,
            lambda_per_s: f(lambda),
            ks: f(ks),
            alpha: alpha.map(f),
            per_sample_rates: false,
            // The linear range of K_s S: docs/estimates.md#a23, #a24.
            e_scale_rad: u_max / f(2.0 * lambda * ks),
            edot_scale_rad_s: u_max / f(ks),
            u_max_a: u_max,
            delta_min: f(0.05),
            r_max: R::ONE,
            velocity_filter_hz: f(5.0 * bandwidth),
            model_feedforward: false,
            a_n: axis.a_n(),
            b_n: axis.b_n(),
            robust: AxisRobust::OFF,
        }
    }

    /// The same parameters in another float type.
    pub fn cast<S: Real>(&self) -> AxisControllerParams<S> {
        let c = |v: R| S::from_f64(v.to_f64());
        AxisControllerParams {
            dt_s: c(self.dt_s),
            law: self.law,
            lambda_per_s: c(self.lambda_per_s),
            ks: c(self.ks),
            alpha: self.alpha.map(c),
            per_sample_rates: self.per_sample_rates,
            e_scale_rad: c(self.e_scale_rad),
            edot_scale_rad_s: c(self.edot_scale_rad_s),
            u_max_a: c(self.u_max_a),
            delta_min: c(self.delta_min),
            r_max: c(self.r_max),
            velocity_filter_hz: c(self.velocity_filter_hz),
            model_feedforward: self.model_feedforward,
            a_n: c(self.a_n),
            b_n: c(self.b_n),
            robust: self.robust.cast(),
        }
    }

    /// ω_a, the rate (1/s) at which the network's output learns a constant
    /// W at the centre of its input range (x = 0), the time scale the
    /// σ-modification rule is set against (docs/robust-adaptation.md#leakage).
    /// With the S loop fast against the learning (its pole A_n − B_n K_s,
    /// 217–294 1/s on paper A's axes), S follows W̃ = W − Ŵ quasi-statically,
    /// S = W̃ / K_eff with K_eff = K_s − A_n/B_n (eq. 24's computed torque:
    /// B_n⁻¹Ṡ = (B_n⁻¹A_n − K_s) S + W̃), and Φ̇_k = α1 S Θ_k gives
    /// dŴ/dt = α1 ΣΘ_k² S, so W̃ decays at ω_a = (g/T) α1 ΣΘ_k²(0) / K_eff
    /// (g = 1 or T as the rates are read). Ĥ's own α5/K_eff is left out (the
    /// rule is the same for rrnn-smc and rnn). 0 without a network.
    pub fn network_learning_rate_per_s<const K: usize>(&self, net: &RecurrentGaussian<R, INPUTS, K>) -> R {
        if self.law == Law::SmcPid {
            return R::ZERO;
        }
        let at_rest = RecurrentGaussian { theta_prev: [R::ZERO; K], ..*net };
        let pass = at_rest.forward(&[R::ZERO; INPUTS]);
        let sum_sq = pass.theta.iter().fold(R::ZERO, |a, t| a + t.sq());
        let k_eff = self.ks - self.a_n / self.b_n;
        let g_per_t = if self.per_sample_rates { R::ONE / self.dt_s } else { R::ONE };
        if k_eff <= R::ZERO {
            return R::ZERO;
        }
        g_per_t * self.alpha[0] * sum_sq / k_eff
    }

    /// The norms of the map from the encoder's angle error to S
    /// ([`super::robust::ErrorGains`], the input of the dead-zone rule): an
    /// angle error n_k enters e = θ_m − θ_r as −n_k and ė as minus its
    /// backward difference (n_k − n_(k−1))/T through the velocity filter,
    /// so S's impulse response is h_k = −(2λ δ_k + LPF[(δ_k − δ_(k−1))/T]).
    /// The integral term λ² ∫e is left out: a bounded error's integral
    /// grows only over the closed loop's own time, which corrects it.
    /// Computed by running the controller's own filter on the impulse
    /// until the tail is below 10⁻¹² of the first sample (the filter's pole
    /// is inside the unit circle for any valid cutoff), at most
    /// [`ERROR_GAINS_MAX_SAMPLES`] samples. Needs `validate()` to pass.
    pub fn s_error_gains(&self) -> ErrorGains<R> {
        let t = self.dt_s;
        let mut filter = LowPass::new(&LowPassParams { cutoff_hz: self.velocity_filter_hz, dt_s: t, prewarp: false });
        let two_lambda = R::TWO * self.lambda_per_s;
        let (mut l1, mut l2_sq, mut prev) = (R::ZERO, R::ZERO, R::ZERO);
        let tiny = R::from_f64(1e-12);
        let mut first = R::ZERO;
        for k in 0..ERROR_GAINS_MAX_SAMPLES {
            let n = if k == 0 { R::ONE } else { R::ZERO };
            let h = two_lambda * n + filter.update((n - prev) / t);
            prev = n;
            if k == 0 {
                first = h.abs();
            } else if h.abs() <= tiny * first {
                break;
            }
            l1 += h.abs();
            l2_sq += h.sq();
        }
        ErrorGains { l1, l2: l2_sq.sqrt() }
    }

    /// Checks every parameter.
    pub fn validate(&self) -> Result<(), ParamError> {
        let big = R::from_f64(1e9);
        check_range("dt_s", self.dt_s, R::from_f64(1e-6), R::ONE)?;
        check_range("lambda_per_s", self.lambda_per_s, R::ZERO, big)?;
        check_range("ks", self.ks, R::ZERO, big)?;
        for a in self.alpha {
            check_range("alpha", a, R::ZERO, big)?;
        }
        check_range("e_scale_rad", self.e_scale_rad, R::from_f64(1e-12), big)?;
        check_range("edot_scale_rad_s", self.edot_scale_rad_s, R::from_f64(1e-12), big)?;
        check_range("u_max_a", self.u_max_a, R::from_f64(1e-9), big)?;
        check_range("delta_min", self.delta_min, R::from_f64(1e-9), big)?;
        check_range("r_max", self.r_max, R::ZERO, big)?;
        check_range("a_n", self.a_n, -big, big)?;
        check_range("b_n", self.b_n, R::from_f64(1e-12), big)?;
        self.robust.validate()?;
        LowPassParams { cutoff_hz: self.velocity_filter_hz, dt_s: self.dt_s, prewarp: false }
            .validate()
            .map_err(|_| ParamError::OutOfRange("velocity_filter_hz"))
    }
}

impl<R: Real> Default for AxisControllerParams<R> {
    /// [`AxisControllerParams::paper_a_x`].
    fn default() -> Self {
        Self::paper_a_x()
    }
}

/// The reference of one axis at a sample.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AxisReference<R> {
    /// θ_m (rad).
    pub angle_rad: R,
    /// θ̇_m (rad/s).
    pub rate_rad_s: R,
    /// θ̈_m (rad/s²), used only by the model feedforward.
    pub accel_rad_s2: R,
}

/// The measurement of one axis at a sample.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AxisMeasurement<R> {
    /// θ_r from the encoder (rad).
    pub angle_rad: R,
    /// An exact rate θ̇_r if the caller has one (tests); `None` uses the
    /// filtered encoder difference.
    pub rate_rad_s: Option<R>,
}

/// What one sample did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AxisDiagnostics<R> {
    /// The command U after saturation (A).
    pub u: R,
    /// The sliding variable S (rad/s).
    pub s: R,
    /// e (rad).
    pub e: R,
    /// ė (rad/s).
    pub edot: R,
    /// Ŵ_RNN (A).
    pub w_rnn: R,
    /// Ĥ (A).
    pub h_hat: R,
    /// ‖Φ‖ (A).
    pub phi_norm: R,
    /// Total rejected (non-finite) samples so far.
    pub rejected: u32,
}

/// The signals of one sample before anything is committed.
struct Sample<R: Real, const K: usize> {
    filter: LowPass<R>,
    e: R,
    edot: R,
    integral: R,
    s: R,
    pass: Option<RecurrentPass<R, INPUTS, K>>,
    w_rnn: R,
    u_raw: R,
    u: R,
}

/// One axis' controller with `K` hidden neurons (paper: 10).
#[derive(Debug, Clone)]
pub struct RrnnSmc<R: Real, const K: usize> {
    params: AxisControllerParams<R>,
    net: RecurrentGaussian<R, INPUTS, K>,
    /// ‖Φ‖ of `net` (recomputed when the network changes).
    phi_norm: R,
    initial: RecurrentGaussian<R, INPUTS, K>,
    h_hat: R,
    integral: R,
    prev_angle: R,
    rate_filter: LowPass<R>,
    started: bool,
    last: AxisDiagnostics<R>,
    rejected: u32,
    /// The robust modifications are all off: the paper's law's own path.
    paper: bool,
}

impl<R: Real, const K: usize> RrnnSmc<R, K> {
    /// A controller with the docs/paper-a-xy-table.md#controllers initial network.
    pub fn new(params: AxisControllerParams<R>) -> Self {
        Self::with_network(params, RecurrentGaussian::initial())
    }

    /// A controller with a given initial network.
    pub fn with_network(params: AxisControllerParams<R>, net: RecurrentGaussian<R, INPUTS, K>) -> Self {
        Self {
            params,
            net,
            phi_norm: net.weights_norm_sq().sqrt(),
            initial: net,
            h_hat: R::ZERO,
            integral: R::ZERO,
            prev_angle: R::ZERO,
            rate_filter: LowPass::new(&LowPassParams {
                cutoff_hz: params.velocity_filter_hz,
                dt_s: params.dt_s,
                prewarp: false,
            }),
            started: false,
            last: AxisDiagnostics::default(),
            rejected: 0,
            paper: params.robust.is_off(),
        }
    }

    /// The network.
    pub fn network(&self) -> &RecurrentGaussian<R, INPUTS, K> {
        &self.net
    }

    /// Ĥ.
    pub fn h_hat(&self) -> R {
        self.h_hat
    }

    /// The parameters.
    pub fn params(&self) -> &AxisControllerParams<R> {
        &self.params
    }

    /// Preloads the integral state so that, with e = ė = 0 and the network
    /// and Ĥ at their initial values, the law's first command is `u_a`
    /// (the steady current of a start on the trajectory):
    /// K_s λ² ∫e = u_a. Does nothing if K_s λ² = 0 or `u_a` is not finite.
    /// [`Controller::reset`] clears it.
    pub fn preload_command(&mut self, u_a: R) {
        let g = self.params.ks * self.params.lambda_per_s * self.params.lambda_per_s;
        if g > R::ZERO && u_a.is_finite() {
            self.integral = u_a / g;
        }
    }

    /// The Lyapunov function `½ B_n⁻¹ S² + ΣΦ²/(2α1) + Ĥ²/(2α5)` at the
    /// last sample (the parameter terms with the optimum at 0; a term whose
    /// rate is 0 is left out).
    pub fn lyapunov(&self) -> R {
        let p = &self.params;
        let mut v = R::HALF * self.last.s.sq() / p.b_n;
        if p.law != Law::SmcPid && p.alpha[0] > R::ZERO {
            v += self.net.weights_norm_sq() / (R::TWO * p.alpha[0]);
        }
        if p.law == Law::RrnnSmc && p.alpha[4] > R::ZERO {
            v += self.h_hat.sq() / (R::TWO * p.alpha[4]);
        }
        v
    }
}

impl<R: Real, const K: usize> RrnnSmc<R, K> {
    /// The signals of one sample from a finite reference and measurement:
    /// ė, e, S with the candidate ∫e, the forward pass and U (nothing is
    /// committed). Shared by the paper's path and the robust one.
    #[inline(always)]
    fn sample(&self, r: &AxisReference<R>, m: &AxisMeasurement<R>) -> Sample<R, K> {
        let p = self.params;
        // Velocity estimate (the filter state is committed below).
        let mut filter = self.rate_filter;
        let rate = match m.rate_rad_s {
            Some(v) => v,
            // First sample: no difference yet; the axis is taken to start on
            // its trajectory, so the estimate starts at the reference rate.
            None if !self.started => {
                filter.reset(r.rate_rad_s);
                r.rate_rad_s
            }
            None => filter.update((m.angle_rad - self.prev_angle) / p.dt_s),
        };
        let e = r.angle_rad - m.angle_rad;
        let edot = r.rate_rad_s - rate;
        let integral = self.integral + e * p.dt_s;
        let lam = p.lambda_per_s;
        let s = edot + R::TWO * lam * e + lam * lam * integral;

        let use_net = p.law != Law::SmcPid;
        let x = [e / p.e_scale_rad, edot / p.edot_scale_rad_s];
        // smc-pid needs no forward pass (its Θ(N−1) is never used).
        let pass = if use_net { Some(self.net.forward(&x)) } else { None };
        let w_rnn = pass.as_ref().map_or(R::ZERO, |p| p.output);
        let h = if p.law == Law::RrnnSmc { self.h_hat } else { R::ZERO };
        let mut u = w_rnn + h + p.ks * s;
        if p.model_feedforward {
            // Eq. (19): W = B_n⁻¹[θ̈_m − A_n θ̇_r + 2λė + λ²e] − B_n⁻¹A_n S.
            let w = (r.accel_rad_s2 - p.a_n * rate + R::TWO * lam * edot + lam * lam * e - p.a_n * s) / p.b_n;
            u += w;
        }
        Sample { filter, e, edot, integral, s, pass, w_rnn, u_raw: u, u: u.clamp(-p.u_max_a, p.u_max_a) }
    }

    /// One sample with the robust modifications (module docs), from a
    /// finite reference and measurement.
    #[inline(never)]
    fn update_robust(&mut self, r: &AxisReference<R>, m: &AxisMeasurement<R>) -> (R, &AxisDiagnostics<R>) {
        let Sample { filter, e, edot, integral, s, pass, w_rnn, u_raw, u } = self.sample(r, m);
        let p = self.params;
        let rb = p.robust;
        let g = if p.per_sample_rates { R::ONE } else { p.dt_s };
        let (at_high, at_low) = (u_raw >= p.u_max_a, u_raw <= -p.u_max_a);
        // Every law's step moves U with the sign of S; ∫e with that of e.
        let frozen = hold(rb.saturation, at_high, at_low, s);
        let integral = if hold(rb.saturation, at_high, at_low, e) { self.integral } else { integral };
        let rho = rb.leakage.factor(p.dt_s, s);
        // Each step is the paper's, g α f(S; d₀) ψ, times ρ, in the paper's
        // order of operations: with everything neutral (ρ = 1, d₀ = 0,
        // clamps) the path is the paper's law bit for bit. While held,
        // nothing moves (no step, no leak, no bound).
        let sd = dead_zone(s, rb.dead_zone_rad_s);
        let leaking = !rb.leakage.is_off();
        let lk = |theta: R, prior: R| if leaking { leak(theta, prior, rho) } else { theta };
        let (u_max, band) = (p.u_max_a, rb.projection_band);
        let mut h_next = self.h_hat;
        if p.law == Law::RrnnSmc && !frozen {
            let step = g * p.alpha[4] * sd * rho;
            h_next = bounded(rb.h_bound, lk(self.h_hat, R::ZERO), step, -u_max, u_max, band * u_max);
        }
        let scalars_finite = u.is_finite() && s.is_finite() && integral.is_finite() && h_next.is_finite();
        if let Some(pass) = &pass {
            let (net, init) = (&self.net, &self.initial);
            let next = if frozen {
                RecurrentGaussian { theta_prev: pass.theta, ..*net }
            } else {
                RecurrentGaussian {
                    weights: core::array::from_fn(|k| {
                        let step = g * p.alpha[0] * sd * pass.theta[k] * rho;
                        bounded(rb.phi_bound, lk(net.weights[k], init.weights[k]), step, -u_max, u_max, band * u_max)
                    }),
                    widths: core::array::from_fn(|k| {
                        core::array::from_fn(|i| {
                            let dd = net.d_theta_d_width(pass, i, k);
                            let step = g * p.alpha[1] * sd * net.weights[k] * dd * rho;
                            let theta = lk(net.widths[k][i], init.widths[k][i]);
                            let top = R::from_f64(f64::INFINITY);
                            bounded(rb.delta_bound, theta, step, p.delta_min, top, band * p.delta_min)
                        })
                    }),
                    centres: core::array::from_fn(|k| {
                        core::array::from_fn(|i| {
                            let dv = net.d_theta_d_centre(pass, i, k);
                            let step = g * p.alpha[2] * sd * net.weights[k] * dv * rho;
                            lk(net.centres[k][i], init.centres[k][i]) + step
                        })
                    }),
                    recurrence: core::array::from_fn(|k| {
                        let dr = net.d_theta_d_recurrence(pass, k);
                        let step = g * p.alpha[3] * sd * net.weights[k] * dr * rho;
                        let theta = lk(net.recurrence[k], init.recurrence[k]);
                        bounded(rb.r_bound, theta, step, -p.r_max, p.r_max, band * p.r_max)
                    }),
                    theta_prev: pass.theta,
                }
            };
            if !(scalars_finite && next.is_finite()) {
                return self.reject();
            }
            self.net = next;
            self.phi_norm = self.net.weights_norm_sq().sqrt();
        } else if !scalars_finite {
            return self.reject();
        }
        self.commit(m, filter, h_next, integral, (u, s, e, edot, w_rnn))
    }

    /// Rejects a sample whose update would put a non-finite value into the
    /// state: counts it and returns the last command and diagnostics.
    #[inline(always)]
    fn reject(&mut self) -> (R, &AxisDiagnostics<R>) {
        self.rejected = self.rejected.saturating_add(1);
        self.last.rejected = self.rejected;
        (self.last.u, &self.last)
    }

    /// Commits a sample's state and diagnostics.
    #[inline(always)]
    fn commit(
        &mut self,
        m: &AxisMeasurement<R>,
        filter: LowPass<R>,
        h_next: R,
        integral: R,
        (u, s, e, edot, w_rnn): (R, R, R, R, R),
    ) -> (R, &AxisDiagnostics<R>) {
        self.h_hat = h_next;
        self.integral = integral;
        self.prev_angle = m.angle_rad;
        self.rate_filter = filter;
        self.started = true;
        self.last = AxisDiagnostics {
            u,
            s,
            e,
            edot,
            w_rnn,
            h_hat: self.h_hat,
            phi_norm: self.phi_norm,
            rejected: self.rejected,
        };
        (u, &self.last)
    }
}

impl<R: Real, const K: usize> Controller<R> for RrnnSmc<R, K> {
    type Reference = AxisReference<R>;
    type Measurement = AxisMeasurement<R>;
    /// The current command U (A), within ±U_max.
    type Output = R;
    type Diagnostics = AxisDiagnostics<R>;

    #[inline]
    fn update(&mut self, r: &AxisReference<R>, m: &AxisMeasurement<R>) -> (R, &AxisDiagnostics<R>) {
        let p = self.params;
        let finite_in = r.angle_rad.is_finite()
            && r.rate_rad_s.is_finite()
            && r.accel_rad_s2.is_finite()
            && m.angle_rad.is_finite()
            && m.rate_rad_s.is_none_or(|v| v.is_finite());
        if !finite_in {
            return self.reject();
        }
        if !self.paper {
            return self.update_robust(r, m);
        }
        let Sample { filter, e, edot, integral, s, pass, w_rnn, u, .. } = self.sample(r, m);

        // Adaptation, with the pre-update Φ.
        let g = if p.per_sample_rates { R::ONE } else { p.dt_s };
        let mut h_next = self.h_hat;
        if p.law == Law::RrnnSmc {
            h_next = (self.h_hat + g * p.alpha[4] * s).clamp(-p.u_max_a, p.u_max_a);
        }
        let scalars_finite = u.is_finite() && s.is_finite() && integral.is_finite() && h_next.is_finite();
        if let Some(pass) = &pass {
            // Every field of the adapted network built from the old one (no
            // copy in, no zeroing), then every value checked, branch-free.
            let net = &self.net;
            let next = RecurrentGaussian {
                weights: core::array::from_fn(|k| {
                    (net.weights[k] + g * p.alpha[0] * s * pass.theta[k]).clamp(-p.u_max_a, p.u_max_a)
                }),
                widths: core::array::from_fn(|k| {
                    core::array::from_fn(|i| {
                        let dd = net.d_theta_d_width(pass, i, k);
                        (net.widths[k][i] + g * p.alpha[1] * s * net.weights[k] * dd).max(p.delta_min)
                    })
                }),
                centres: core::array::from_fn(|k| {
                    core::array::from_fn(|i| {
                        let dv = net.d_theta_d_centre(pass, i, k);
                        net.centres[k][i] + g * p.alpha[2] * s * net.weights[k] * dv
                    })
                }),
                recurrence: core::array::from_fn(|k| {
                    let dr = net.d_theta_d_recurrence(pass, k);
                    (net.recurrence[k] + g * p.alpha[3] * s * net.weights[k] * dr).clamp(-p.r_max, p.r_max)
                }),
                theta_prev: pass.theta,
            };
            if !(scalars_finite && next.is_finite()) {
                return self.reject();
            }
            self.net = next;
            self.phi_norm = self.net.weights_norm_sq().sqrt();
        } else if !scalars_finite {
            return self.reject();
        }
        // Commit (the network above).
        self.commit(m, filter, h_next, integral, (u, s, e, edot, w_rnn))
    }

    fn reset(&mut self) {
        *self = Self::with_network(self.params, self.initial);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::Plant;
    use crate::rk4::Rk4;

    /// θ̈ = A_n θ̇ + B_n U: the nominal model (no friction, disturbance, lag).
    struct Nominal {
        a_n: f64,
        b_n: f64,
    }

    impl Plant<f64, 2> for Nominal {
        type Input = f64;
        const STATES: [crate::signal::Signal; 2] =
            [crate::signal::Signal::new("x0", ""), crate::signal::Signal::new("x1", "")];
        fn derivative(&self, _t: f64, x: &[f64; 2], u: &f64, dx: &mut [f64; 2]) {
            dx[0] = x[1];
            dx[1] = self.a_n * x[1] + self.b_n * u;
        }
    }

    fn params(law: Law, feedforward: bool, dt: f64) -> AxisControllerParams<f64> {
        let (j, b, kt) = (2.9e-3, 0.1003, 0.96);
        AxisControllerParams {
            dt_s: dt,
            law,
            lambda_per_s: 60.0,
            ks: 0.55,
            alpha: [0.9, 0.007, 0.001, 0.01, 0.02],
            per_sample_rates: false,
            e_scale_rad: 2.0 * core::f64::consts::PI * 10e-6 / 4e-3,
            edot_scale_rad_s: 2.0 * core::f64::consts::PI * 1e-3 / 4e-3,
            u_max_a: 1e3,
            delta_min: 0.05,
            r_max: 1.0,
            velocity_filter_hz: 100.0,
            model_feedforward: feedforward,
            a_n: -b / j,
            b_n: kt / j,
            robust: AxisRobust::OFF,
        }
    }

    /// Runs the nominal plant with a zero reference from an initial angle
    /// error, exact measurement, for `n` samples; calls `each(k, S, c)`.
    fn run_nominal(p: AxisControllerParams<f64>, n: usize, mut each: impl FnMut(usize, f64, &RrnnSmc<f64, 10>)) {
        let plant = Nominal { a_n: p.a_n, b_n: p.b_n };
        let mut c = RrnnSmc::<f64, 10>::new(p);
        let mut x = [-0.01, 0.0];
        let mut rk = Rk4::<f64, 2>::new();
        let r = AxisReference::default();
        for k in 0..n {
            let (u, d) = c.update(&r, &AxisMeasurement { angle_rad: x[0], rate_rad_s: Some(x[1]) });
            each(k, d.s, &c);
            rk.advance(&plant, k as f64 * p.dt_s, &mut x, &u, p.dt_s, 2);
        }
    }

    #[test]
    fn without_the_network_s_decays_at_the_computed_torque_closed_loop_rate() {
        // B_n⁻¹Ṡ = (B_n⁻¹A_n − K_s) S  ⇒  S(t) = S(0) e^{(A_n − B_n K_s) t}.
        let dt = 1e-5;
        let p = params(Law::SmcPid, true, dt);
        let rate = p.a_n - p.b_n * p.ks;
        let n = 2000;
        let (mut s0, mut s1) = (0.0, 0.0);
        run_nominal(p, n, |k, s, _| {
            if k == 0 {
                s0 = s;
            }
            if k == n / 2 {
                s1 = s;
            }
        });
        let t1 = (n / 2) as f64 * dt;
        let predicted = s0 * (rate * t1).exp();
        // Discretization: ZOH over T and the one-sample-old S give O(|rate| T).
        let tolerance = 5.0 * (rate * dt).abs();
        assert!(((s1 - predicted) / predicted).abs() < tolerance, "{s1} vs {predicted}");
    }

    #[test]
    fn with_the_network_the_lyapunov_function_does_not_grow() {
        // With all four laws and Ĥ adapting, V = ½B_n⁻¹S² + |Φ|²/(2α1) +
        // Ĥ²/(2α5) is non-increasing in continuous time; sampled, it may grow
        // only by the discretization error. Rates are raised so the network
        // actually moves.
        let dt = 1e-5;
        let mut p = params(Law::RrnnSmc, true, dt);
        for a in &mut p.alpha {
            *a *= 1000.0;
        }
        let mut v_prev = f64::INFINITY;
        let mut v0 = 0.0;
        let mut moved = 0.0f64;
        run_nominal(p, 4000, |k, _, c| {
            let v = c.lyapunov();
            if k == 0 {
                v0 = v;
            }
            // Per-step growth bounded by O(T) relative.
            assert!(v <= v_prev * (1.0 + 50.0 * dt) + 1e-15, "k={k}: V {v} > {v_prev}");
            v_prev = v;
            moved = moved.max(c.network().weights_norm_sq().sqrt());
        });
        assert!(v_prev < v0, "V must decrease overall: {v0} -> {v_prev}");
        assert!(moved > 1e-6, "the network did not adapt");
    }

    #[test]
    fn smc_pid_equals_a_pid_with_2_lambda_ks_lambda2_ks_and_ks() {
        let p = params(Law::SmcPid, false, 1e-3);
        let mut c = RrnnSmc::<f64, 10>::new(p);
        let (kp, ki, kd) = (2.0 * p.lambda_per_s * p.ks, p.lambda_per_s.powi(2) * p.ks, p.ks);
        let mut integral = 0.0;
        for k in 0..200 {
            let t = k as f64 * 1e-3;
            let r = AxisReference { angle_rad: (3.0 * t).sin(), rate_rad_s: 3.0 * (3.0 * t).cos(), accel_rad_s2: 0.0 };
            let m = AxisMeasurement { angle_rad: 0.2 * t, rate_rad_s: Some(0.2) };
            let (u, _) = c.update(&r, &m);
            let e = r.angle_rad - m.angle_rad;
            integral += e * 1e-3;
            let pid = kp * e + ki * integral + kd * (r.rate_rad_s - 0.2);
            assert!((u - pid).abs() < 1e-9 * (1.0 + pid.abs()));
        }
    }

    #[test]
    fn output_is_saturated_and_state_stays_finite_on_bad_input() {
        let mut p = params(Law::RrnnSmc, false, 1e-3);
        p.u_max_a = 3.96;
        let mut c = RrnnSmc::<f64, 10>::new(p);
        let r = AxisReference { angle_rad: 100.0, rate_rad_s: 0.0, accel_rad_s2: 0.0 };
        let (u, _) = c.update(&r, &AxisMeasurement { angle_rad: 0.0, rate_rad_s: None });
        assert_eq!(u, 3.96);
        let (u2, d) = c.update(&r, &AxisMeasurement { angle_rad: f64::NAN, rate_rad_s: None });
        assert_eq!(u2, u);
        assert_eq!(d.rejected, 1);
        assert!(c.network().is_finite() && c.h_hat().is_finite());
        let (u3, d) = c.update(&AxisReference { angle_rad: f64::INFINITY, ..r }, &AxisMeasurement::default());
        assert_eq!((u3, d.rejected), (u, 2));
    }

    #[test]
    fn rnn_has_no_robust_term_and_rrnn_learns_h() {
        for (law, expect_h) in [(Law::Rnn, false), (Law::RrnnSmc, true)] {
            let mut c = RrnnSmc::<f64, 10>::new(params(law, false, 1e-3));
            let r = AxisReference { angle_rad: 0.01, ..Default::default() };
            for _ in 0..10 {
                c.update(&r, &AxisMeasurement { angle_rad: 0.0, rate_rad_s: Some(0.0) });
            }
            assert_eq!(c.h_hat() != 0.0, expect_h, "{law:?}");
            assert!(c.network().weights_norm_sq() > 0.0);
        }
    }

    #[test]
    fn a_preloaded_controller_starts_with_the_steady_command() {
        for law in [Law::SmcPid, Law::Rnn, Law::RrnnSmc] {
            let mut c = RrnnSmc::<f64, 10>::new(params(law, false, 1e-3));
            c.preload_command(0.37);
            let r = AxisReference { angle_rad: 1.0, rate_rad_s: 2.0, accel_rad_s2: 0.0 };
            let (u, _) = c.update(&r, &AxisMeasurement { angle_rad: 1.0, rate_rad_s: Some(2.0) });
            assert!((u - 0.37).abs() < 1e-12, "{law:?}: {u}");
            c.reset();
            let (u, _) = c.update(&r, &AxisMeasurement { angle_rad: 1.0, rate_rad_s: Some(2.0) });
            assert_eq!(u, 0.0, "reset clears the preload");
        }
    }

    #[test]
    fn the_paper_defaults_follow_their_rules_and_match_the_scenario_values() {
        let (x, y) = (AxisControllerParams::<f64>::paper_a_x(), AxisControllerParams::<f64>::paper_a_y());
        let um_per_rad = 4e3 / (2.0 * core::f64::consts::PI);
        // U_max/(2λK_s) and U_max/K_s as table travel: 38.2 / 18.7 µm, 4.58 / 3.36 mm/s.
        for (p, e_um, edot_mm_s) in [(x, 38.18, 4.582), (y, 18.67, 3.360)] {
            assert!((p.e_scale_rad * p.ks * 2.0 * p.lambda_per_s - p.u_max_a).abs() < 1e-12);
            assert!((p.edot_scale_rad_s * p.ks - p.u_max_a).abs() < 1e-12);
            assert!((p.e_scale_rad * um_per_rad - e_um).abs() < 0.01, "{}", p.e_scale_rad * um_per_rad);
            assert!((p.edot_scale_rad_s * um_per_rad * 1e-3 - edot_mm_s).abs() < 0.001);
        }
        // Five times y's sliding-surface bandwidth, 294.4 1/s.
        assert!((x.velocity_filter_hz - 5.0 * 294.44 / (2.0 * core::f64::consts::PI)).abs() < 0.01);
        assert_eq!(x.velocity_filter_hz, y.velocity_filter_hz);
    }

    #[test]
    fn controller_runs_in_f32() {
        let p = params(Law::RrnnSmc, false, 1e-3);
        let pf = AxisControllerParams::<f32> {
            dt_s: 1e-3,
            law: Law::RrnnSmc,
            lambda_per_s: 60.0,
            ks: 0.55,
            alpha: [0.9, 0.007, 0.001, 0.01, 0.02],
            per_sample_rates: false,
            e_scale_rad: p.e_scale_rad as f32,
            edot_scale_rad_s: p.edot_scale_rad_s as f32,
            u_max_a: 3.96,
            delta_min: 0.05,
            r_max: 1.0,
            velocity_filter_hz: 100.0,
            model_feedforward: false,
            a_n: p.a_n as f32,
            b_n: p.b_n as f32,
            robust: AxisRobust::OFF,
        };
        pf.validate().unwrap();
        // The same samples in f32 and f64 give the same commands to f32
        // precision (U is clamped, so finiteness alone proves nothing).
        let mut c = RrnnSmc::<f32, 10>::new(pf);
        let mut c64 = RrnnSmc::<f64, 10>::new(AxisControllerParams { u_max_a: 3.96, ..p });
        let mut moved = 0.0f64;
        for k in 0..50 {
            let e = 0.002 * (k as f64 * 0.2).cos();
            let (u, _) =
                c.update(&AxisReference { angle_rad: e as f32, ..Default::default() }, &AxisMeasurement::default());
            let (u64_, _) =
                c64.update(&AxisReference { angle_rad: e, ..Default::default() }, &AxisMeasurement::default());
            assert!((u as f64 - u64_).abs() < 1e-4 * (1.0 + u64_.abs()), "k={k}: {u} vs {u64_}");
            moved = moved.max(u64_.abs());
        }
        assert!(moved > 0.1 && moved < 3.96, "{moved}");
    }

    // ---- Every adaptation law pinned by finite differences (issue 21) ----

    /// Central-difference step on a network parameter.
    const LAW_FD_STEP: f64 = 1e-6;
    /// Relative tolerance of a law step against g·α·S·∂Ŵ/∂p by finite
    /// differences (the difference quotient is good to ~1e-9 here).
    const LAW_FD_TOLERANCE: f64 = 1e-6;
    /// Absolute error of a central difference of Ŵ with [`LAW_FD_STEP`], per
    /// unit of 1 + Σ|Φ_k| (which bounds |Ŵ|, since Θ ≤ 1): rounding
    /// ε|Ŵ|/h ≈ 2e-10, with margin.
    const FD_ABS_ERROR: f64 = 1e-9;
    /// Smallest |step| counted as an informative check.
    const INFORMATIVE_STEP: f64 = 1e-12;

    /// A network away from every projection bound, with non-zero Φ and r so
    /// that every law moves.
    fn lively_network() -> RecurrentGaussian<f64, INPUTS, 10> {
        let mut n = RecurrentGaussian::<f64, INPUTS, 10>::initial();
        for k in 0..10 {
            let s = if k % 2 == 0 { 1.0 } else { -1.0 };
            n.weights[k] = s * (0.2 + 0.05 * k as f64);
            n.recurrence[k] = -s * (0.1 + 0.03 * k as f64);
            n.widths[k] = [0.7 + 0.04 * k as f64, 1.3 - 0.05 * k as f64];
            n.theta_prev[k] = 0.1 + 0.07 * k as f64;
        }
        n
    }

    /// Ŵ of `net` at `x` with one parameter bumped by `h`.
    fn w_bumped(
        net: &RecurrentGaussian<f64, INPUTS, 10>,
        x: &[f64; 2],
        bump: &dyn Fn(&mut RecurrentGaussian<f64, INPUTS, 10>, f64),
        h: f64,
    ) -> f64 {
        let mut n = *net;
        bump(&mut n, h);
        n.forward(x).output
    }

    /// ∂Ŵ/∂p at `x` by central differences.
    fn dw_fd(
        net: &RecurrentGaussian<f64, INPUTS, 10>,
        x: &[f64; 2],
        bump: &dyn Fn(&mut RecurrentGaussian<f64, INPUTS, 10>, f64),
    ) -> f64 {
        (w_bumped(net, x, bump, LAW_FD_STEP) - w_bumped(net, x, bump, -LAW_FD_STEP)) / (2.0 * LAW_FD_STEP)
    }

    /// Checks one step `after − before` against `rate · dŴ` (rate = g·α·S,
    /// dŴ = ∂Ŵ/∂p by finite differences, good to [`FD_ABS_ERROR`] ×
    /// `fd_scale`), or, when that step would leave `[lo, hi]`, that the
    /// projection put the parameter on the bound. Counts informative steps
    /// and projections.
    #[allow(clippy::too_many_arguments)]
    fn assert_law(
        name: &str,
        k: usize,
        (before, after): (f64, f64),
        (lo, hi): (f64, f64),
        rate: f64,
        dw: f64,
        fd_scale: f64,
        counts: &mut [usize; 2],
    ) {
        let (step, want) = (after - before, rate * dw);
        let slack = LAW_FD_TOLERANCE * want.abs()
            + rate.abs() * FD_ABS_ERROR * fd_scale
            + 4.0 * f64::EPSILON * before.abs().max(after.abs());
        let free = before + want;
        if free < lo - slack || free > hi + slack {
            let bound = if free < lo { lo } else { hi };
            assert_eq!(after, bound, "sample {k}, {name}: {before} + {want} must be projected onto {bound}");
            counts[1] += 1;
            return;
        }
        assert!((step - want).abs() <= slack, "sample {k}, {name}: step {step} vs g·α·S·∂Ŵ/∂p {want}");
        if want.abs() > INFORMATIVE_STEP {
            counts[0] += 1;
        }
    }

    /// Runs `n` samples of a tracking error (reference a sine, the axis on a
    /// slower sine, exact rates) and checks every parameter step of every
    /// sample: Δp = g·α_i·S·∂Ŵ/∂p (∂Ŵ/∂Φ_k = Θ_k, ∂Ŵ/∂δ = Φ ∂Θ/∂δ, …) and
    /// ΔĤ = g·α5·S, with the pre-update network, by finite differences of Ŵ.
    fn check_every_law(per_sample_rates: bool) -> [[usize; 2]; 5] {
        let mut p = params(Law::RrnnSmc, false, 1e-3);
        p.per_sample_rates = per_sample_rates;
        let g = if per_sample_rates { 1.0 } else { p.dt_s };
        let mut c = RrnnSmc::<f64, 10>::with_network(p, lively_network());
        let mut informative = [[0usize; 2]; 5];
        let free = (f64::NEG_INFINITY, f64::INFINITY);
        let (phi_box, r_box, delta_box) = ((-p.u_max_a, p.u_max_a), (-p.r_max, p.r_max), (p.delta_min, f64::INFINITY));
        for k in 0..40 {
            let t = k as f64 * p.dt_s;
            let r = AxisReference {
                angle_rad: 0.02 * (40.0 * t).sin(),
                rate_rad_s: 0.8 * (40.0 * t).cos(),
                accel_rad_s2: 0.0,
            };
            let m = AxisMeasurement { angle_rad: 0.01 * (15.0 * t).sin(), rate_rad_s: Some(0.15 * (15.0 * t).cos()) };
            let pre = *c.network();
            let h_pre = c.h_hat();
            let (u, d) = c.update(&r, &m);
            let d = *d;
            let post = *c.network();
            assert_eq!(d.rejected, 0);
            let x = [d.e / p.e_scale_rad, d.edot / p.edot_scale_rad_s];
            let pass = pre.forward(&x);
            // U = Ŵ_RNN + Ĥ + K_s S with the pre-update Ŵ and Ĥ (eq. 29).
            assert!((d.w_rnn - pass.output).abs() < 1e-12);
            let u_law = pass.output + h_pre + p.ks * d.s;
            assert!(u_law.abs() < p.u_max_a);
            assert!((u - u_law).abs() <= 1e-12 * (1.0 + u_law.abs()), "sample {k}: U {u} vs {u_law}");
            let s = d.s;
            let rate = p.alpha.map(|a| g * a * s);
            let sc = 1.0 + pre.weights.iter().map(|w| w.abs()).sum::<f64>();
            for j in 0..10 {
                let dw = dw_fd(&pre, &x, &|n, h| n.weights[j] += h);
                assert_law("Φ", k, (pre.weights[j], post.weights[j]), phi_box, rate[0], dw, sc, &mut informative[0]);
                for i in 0..INPUTS {
                    let dw = dw_fd(&pre, &x, &|n, h| n.widths[j][i] += h);
                    assert_law(
                        "δ",
                        k,
                        (pre.widths[j][i], post.widths[j][i]),
                        delta_box,
                        rate[1],
                        dw,
                        sc,
                        &mut informative[1],
                    );
                    let dw = dw_fd(&pre, &x, &|n, h| n.centres[j][i] += h);
                    assert_law(
                        "v",
                        k,
                        (pre.centres[j][i], post.centres[j][i]),
                        free,
                        rate[2],
                        dw,
                        sc,
                        &mut informative[2],
                    );
                }
                let dw = dw_fd(&pre, &x, &|n, h| n.recurrence[j] += h);
                assert_law(
                    "r",
                    k,
                    (pre.recurrence[j], post.recurrence[j]),
                    r_box,
                    rate[3],
                    dw,
                    sc,
                    &mut informative[3],
                );
            }
            // dĤ/dt = α5 S: ∂(Ŵ + Ĥ)/∂Ĥ = 1.
            assert_law("Ĥ", k, (h_pre, c.h_hat()), phi_box, rate[4], 1.0, 0.0, &mut informative[4]);
            // The recurrent state is this sample's Θ(N).
            assert_eq!(post.theta_prev, pass.theta);
        }
        informative
    }

    #[test]
    fn every_parameter_step_is_g_alpha_s_times_the_gradient_of_w_rnn_by_finite_differences() {
        for per_sample_rates in [false, true] {
            let n = check_every_law(per_sample_rates);
            // Φ, δ and v: 10 neurons (× 2 inputs) × 40 samples; r from the
            // second sample on (Θ(N−1) drives it); Ĥ every sample.
            let free: [usize; 5] = n.map(|c| c[0]);
            assert!(
                free[0] >= 300 && free[1] >= 500 && free[2] >= 600 && free[3] >= 300 && free[4] >= 39,
                "{per_sample_rates}: {n:?}"
            );
        }
    }

    /// θ̈ = A_n θ̇ + B_n (U − D): the nominal axis with a constant load D (A).
    struct Loaded {
        a_n: f64,
        b_n: f64,
        load_a: f64,
    }

    impl Plant<f64, 2> for Loaded {
        type Input = f64;
        const STATES: [crate::signal::Signal; 2] =
            [crate::signal::Signal::new("x0", ""), crate::signal::Signal::new("x1", "")];
        fn derivative(&self, _t: f64, x: &[f64; 2], u: &f64, dx: &mut [f64; 2]) {
            dx[0] = x[1];
            dx[1] = self.a_n * x[1] + self.b_n * (u - self.load_a);
        }
    }

    /// The relative distance from D that Ĥ must reach.
    const H_CONVERGENCE_TOLERANCE: f64 = 0.02;

    #[test]
    fn h_hat_converges_to_a_constant_load_from_its_own_side() {
        // With the network frozen (α1…α4 = 0, Φ = 0), U = Ĥ + K_s S; at rest
        // S = 0, so Ĥ must carry the whole load D. A load D > 0 drags the axis
        // back (e > 0, S > 0), and the law dĤ/dt = α5 S raises Ĥ towards D;
        // the reverse sign would drive it away.
        for load_a in [0.4, -0.4] {
            let mut p = params(Law::RrnnSmc, false, 1e-3);
            p.alpha = [0.0, 0.0, 0.0, 0.0, 20.0];
            let plant = Loaded { a_n: p.a_n, b_n: p.b_n, load_a };
            let mut c = RrnnSmc::<f64, 10>::new(p);
            let (mut x, mut rk) = ([0.0, 0.0], Rk4::<f64, 2>::new());
            let r = AxisReference::default();
            let mut h_prev = 0.0;
            let n = 3000;
            for k in 0..n {
                let (u, _) = c.update(&r, &AxisMeasurement { angle_rad: x[0], rate_rad_s: Some(x[1]) });
                let h = c.h_hat();
                if k < 50 {
                    // The first response moves Ĥ towards the load.
                    assert!((h - h_prev) * load_a >= 0.0, "k={k}: Ĥ {h_prev} -> {h} against D {load_a}");
                }
                h_prev = h;
                rk.advance(&plant, k as f64 * p.dt_s, &mut x, &u, p.dt_s, 4);
            }
            assert!(((h_prev - load_a) / load_a).abs() < H_CONVERGENCE_TOLERANCE, "Ĥ {h_prev} vs D {load_a}");
            assert!(c.network().weights_norm_sq() == 0.0);
        }
    }

    #[test]
    fn lyapunov_function_is_its_formula_for_each_law() {
        // V = ½ S²/B_n + ΣΦ²/(2α1) [network laws] + Ĥ²/(2α5) [rrnn-smc],
        // a term left out when its rate is 0.
        for law in [Law::RrnnSmc, Law::Rnn, Law::SmcPid] {
            for zero_rates in [false, true] {
                let mut p = params(law, false, 1e-3);
                if zero_rates {
                    p.alpha[0] = 0.0;
                    p.alpha[4] = 0.0;
                }
                let mut net = lively_network();
                net.theta_prev = [0.0; 10];
                let mut c = RrnnSmc::<f64, 10>::with_network(p, net);
                let r = AxisReference { angle_rad: 0.004, rate_rad_s: 0.3, accel_rad_s2: 0.0 };
                for _ in 0..5 {
                    c.update(&r, &AxisMeasurement { angle_rad: 0.0, rate_rad_s: Some(0.0) });
                }
                // Ĥ moved away from 0 under rrnn-smc with α5 > 0.
                let (s_last, h) = (c.last.s, c.h_hat());
                assert!(s_last != 0.0 && (law != Law::RrnnSmc || zero_rates || h != 0.0));
                let phi2: f64 = c.network().weights.iter().map(|w| w * w).sum();
                let mut want = 0.5 * s_last * s_last / p.b_n;
                if law != Law::SmcPid && !zero_rates {
                    want += phi2 / (2.0 * p.alpha[0]);
                }
                if law == Law::RrnnSmc && !zero_rates {
                    want += h * h / (2.0 * p.alpha[4]);
                }
                let v = c.lyapunov();
                assert!((v - want).abs() <= 1e-12 * want, "{law:?}, zero rates {zero_rates}: V {v} vs {want}");
            }
        }
    }

    #[test]
    fn paper_axes_carry_the_papers_gains_and_the_documented_estimates() {
        use crate::plants::xy_table::AxisParams;
        for (p, axis, alpha, ks, lambda) in [
            (
                AxisControllerParams::<f64>::paper_a_x(),
                AxisParams::<f64>::paper_x(),
                [0.9, 0.007, 0.001, 0.01, 0.02],
                0.55,
                60.0,
            ),
            (
                AxisControllerParams::<f64>::paper_a_y(),
                AxisParams::<f64>::paper_y(),
                [0.75, 0.005, 0.001, 0.001, 0.21],
                0.75,
                90.0,
            ),
        ] {
            p.validate().unwrap();
            assert_eq!((p.alpha, p.ks, p.lambda_per_s, p.law, p.dt_s), (alpha, ks, lambda, Law::RrnnSmc, 1e-3));
            // The input scales are the linear range of K_s S: the error at
            // which 2λK_s e alone reaches U_max, the rate at which K_s ė does
            // (docs/estimates.md#a23, #a24); U_max = 3.8 N·m of torque; the
            // nominal model is the axis'.
            approx::assert_relative_eq!(p.u_max_a * axis.kt_nm_per_a, 3.8, max_relative = 1e-12);
            approx::assert_relative_eq!(2.0 * lambda * ks * p.e_scale_rad, p.u_max_a, max_relative = 1e-12);
            approx::assert_relative_eq!(ks * p.edot_scale_rad_s, p.u_max_a, max_relative = 1e-12);
            assert_eq!((p.a_n, p.b_n), (axis.a_n(), axis.b_n()));
            assert!(!p.per_sample_rates && !p.model_feedforward);
        }
        assert_eq!(AxisControllerParams::<f64>::default(), AxisControllerParams::paper_a_x());
    }

    #[test]
    fn cast_keeps_every_parameter() {
        let mut p = params(Law::Rnn, true, 2e-3);
        p.per_sample_rates = true;
        p.r_max = 0.7;
        p.velocity_filter_hz = 80.0;
        assert_eq!(p.cast::<f64>(), p);
        let q = p.cast::<f32>().cast::<f64>();
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-6 * a.abs().max(b.abs());
        assert!(close(q.a_n, p.a_n) && close(q.b_n, p.b_n) && close(q.e_scale_rad, p.e_scale_rad));
        assert!(close(q.velocity_filter_hz, 80.0) && close(q.r_max, 0.7));
        assert_eq!((q.law, q.per_sample_rates, q.model_feedforward), (Law::Rnn, true, true));
    }

    #[test]
    fn validation_rejects_each_parameter_out_of_its_range() {
        let ok = params(Law::RrnnSmc, false, 1e-3);
        ok.validate().unwrap();
        let bad: [fn(&mut AxisControllerParams<f64>); 14] = [
            |p| p.dt_s = 0.0,
            |p| p.lambda_per_s = -1.0,
            |p| p.ks = f64::NAN,
            |p| p.alpha[2] = -0.1,
            |p| p.e_scale_rad = 0.0,
            |p| p.edot_scale_rad_s = -1.0,
            |p| p.u_max_a = 0.0,
            |p| p.delta_min = 0.0,
            |p| p.r_max = -0.5,
            |p| p.a_n = f64::INFINITY,
            |p| p.a_n = -2e9,
            |p| p.b_n = 0.0,
            |p| p.velocity_filter_hz = 500.0,
            |p| p.velocity_filter_hz = 0.0,
        ];
        for (k, f) in bad.iter().enumerate() {
            let mut p = ok;
            f(&mut p);
            assert!(p.validate().is_err(), "case {k} must be rejected");
        }
    }

    #[test]
    fn each_non_finite_input_is_rejected_alone() {
        let p = params(Law::RrnnSmc, false, 1e-3);
        let r = AxisReference { angle_rad: 0.01, rate_rad_s: 0.1, accel_rad_s2: 2.0 };
        let m = AxisMeasurement { angle_rad: 0.0, rate_rad_s: Some(0.0) };
        let bad: [(AxisReference<f64>, AxisMeasurement<f64>); 5] = [
            (AxisReference { angle_rad: f64::NAN, ..r }, m),
            (AxisReference { rate_rad_s: f64::INFINITY, ..r }, m),
            (AxisReference { accel_rad_s2: f64::NAN, ..r }, m),
            (r, AxisMeasurement { angle_rad: f64::NEG_INFINITY, ..m }),
            (r, AxisMeasurement { rate_rad_s: Some(f64::NAN), ..m }),
        ];
        for (k, (rb, mb)) in bad.iter().enumerate() {
            let mut c = RrnnSmc::<f64, 10>::with_network(p, lively_network());
            let mut twin = c.clone();
            let (u0, _) = c.update(&r, &m);
            twin.update(&r, &m);
            let (u, d) = c.update(rb, mb);
            assert_eq!((u, d.rejected), (u0, 1), "case {k}");
            // Nothing changed: the next good sample is the twin's.
            assert_eq!(c.update(&r, &m).0, twin.update(&r, &m).0, "case {k}");
            assert_eq!((c.network(), c.h_hat()), (twin.network(), twin.h_hat()), "case {k}");
        }
    }

    #[test]
    fn finite_inputs_whose_sliding_variable_overflows_are_rejected() {
        // ė = θ̇_m − θ̇_r overflows to ∞ from two finite rates: S = ∞ while U
        // saturates to a finite ±U_max. The sample must be rejected whole
        // (for smc-pid nothing else is non-finite to catch it).
        for law in [Law::SmcPid, Law::Rnn, Law::RrnnSmc] {
            let p = params(law, false, 1e-3);
            let mut c = RrnnSmc::<f64, 10>::new(p);
            let mut twin = c.clone();
            let good = (
                AxisReference { angle_rad: 0.01, ..Default::default() },
                AxisMeasurement { angle_rad: 0.0, rate_rad_s: Some(0.0) },
            );
            let (u0, _) = c.update(&good.0, &good.1);
            twin.update(&good.0, &good.1);
            let r = AxisReference { rate_rad_s: f64::MAX, ..good.0 };
            let m = AxisMeasurement { angle_rad: 0.0, rate_rad_s: Some(-f64::MAX) };
            let (u, d) = c.update(&r, &m);
            assert_eq!((u, d.rejected), (u0, 1), "{law:?}");
            assert_eq!(c.update(&good.0, &good.1).0, twin.update(&good.0, &good.1).0, "{law:?}");
            // An angle error that overflows likewise (∫e would hold ∞).
            let r = AxisReference { angle_rad: f64::MAX, ..good.0 };
            let m = AxisMeasurement { angle_rad: -f64::MAX, rate_rad_s: Some(0.0) };
            assert_eq!(c.update(&r, &m).1.rejected, 2, "{law:?}");
            assert_eq!(c.update(&good.0, &good.1).0, twin.update(&good.0, &good.1).0, "{law:?}");
        }
    }

    #[test]
    fn preloading_does_nothing_without_an_integral_gain_or_with_a_non_finite_command() {
        // K_s λ² = 0 (K_s = 0): dividing by it would put ±∞ in ∫e and every
        // later sample would be rejected; a non-finite u_a likewise. Either
        // way the controller must act as if never preloaded.
        let on_track = (AxisReference::default(), AxisMeasurement { angle_rad: 0.0, rate_rad_s: Some(0.0) });
        for law in [Law::SmcPid, Law::Rnn, Law::RrnnSmc] {
            let cases = [
                (AxisControllerParams { ks: 0.0, ..params(law, false, 1e-3) }, 1.5),
                (params(law, false, 1e-3), f64::NAN),
                (params(law, false, 1e-3), f64::INFINITY),
            ];
            for (k, (p, u_a)) in cases.into_iter().enumerate() {
                let mut preloaded = RrnnSmc::<f64, 10>::new(p);
                let mut plain = RrnnSmc::<f64, 10>::new(p);
                preloaded.preload_command(u_a);
                for _ in 0..3 {
                    let (u, d) = preloaded.update(&on_track.0, &on_track.1);
                    assert_eq!(d.rejected, 0, "{law:?} case {k}");
                    assert_eq!(u, plain.update(&on_track.0, &on_track.1).0, "{law:?} case {k}");
                }
            }
        }
    }

    #[test]
    fn a_network_step_that_is_not_finite_is_rejected_whole() {
        // δ_00 = 1e160 at z_00 = 0: Θ_0 = 1 but ∂Θ_0/∂v_00 = 2 δ² z Θ and
        // ∂Θ_0/∂r_0 are ∞ · 0 = NaN, so only neuron 0's centre and recurrence
        // steps are not finite (U, S, ∫e and Ĥ are): the sample is rejected
        // and the network kept.
        for law in [Law::Rnn, Law::RrnnSmc] {
            let mut net = lively_network();
            net.centres[0] = [0.0, 0.0];
            net.recurrence[0] = 0.0;
            net.widths[0][0] = 1e160;
            let mut c = RrnnSmc::<f64, 10>::with_network(params(law, false, 1e-3), net);
            let on_track = (AxisReference::default(), AxisMeasurement { angle_rad: 0.0, rate_rad_s: Some(0.0) });
            let (u, d) = c.update(&on_track.0, &on_track.1);
            assert!(u.is_finite(), "{law:?}");
            assert_eq!(d.rejected, 1, "{law:?}");
            assert_eq!(*c.network(), net, "{law:?}");
        }
    }

    /// How close the filtered encoder rate comes to the true rate of a ramp.
    const RATE_ESTIMATE_TOLERANCE: f64 = 1e-9;

    #[test]
    fn encoder_rate_starts_at_the_reference_rate_and_converges_to_the_backward_difference() {
        // The axis on a ramp θ = ω t, the reference the same ramp: the first
        // sample takes the reference rate (ė = 0); then the filtered backward
        // difference (θ(k) − θ(k−1))/T = ω, so ė stays 0 to rounding.
        let p = params(Law::SmcPid, false, 1e-3);
        let omega = 2.5;
        let mut c = RrnnSmc::<f64, 10>::new(p);
        for k in 0..200 {
            let t = k as f64 * p.dt_s;
            let r = AxisReference { angle_rad: omega * t, rate_rad_s: omega, accel_rad_s2: 0.0 };
            let (_, d) = c.update(&r, &AxisMeasurement { angle_rad: omega * t, rate_rad_s: None });
            assert!(d.edot.abs() < RATE_ESTIMATE_TOLERANCE * omega, "k={k}: ė {}", d.edot);
        }
        // A reference at rest while the axis ramps: after the filter has
        // settled (10 time constants of 100 Hz), ė = −ω, the rate of the ramp.
        let mut c = RrnnSmc::<f64, 10>::new(p);
        let mut edot = [0.0; 200];
        for (k, e) in edot.iter_mut().enumerate() {
            let t = k as f64 * p.dt_s;
            *e =
                c.update(&AxisReference::default(), &AxisMeasurement { angle_rad: omega * t, rate_rad_s: None }).1.edot;
        }
        assert_eq!(edot[0], 0.0, "the first estimate is the reference rate");
        assert!(edot[1] < 0.0 && edot[1] > -omega, "the filter lags: {}", edot[1]);
        assert!((edot[199] + omega).abs() < 1e-6 * omega, "ė {} vs −ω", edot[199]);
    }

    #[test]
    fn projection_keeps_each_parameter_in_its_set_and_is_reached() {
        // Large rates and a persistent error drive every parameter to its
        // bound: δ ≥ δ_min, |r| ≤ r_max, |Φ| ≤ U_max, |Ĥ| ≤ U_max.
        let mut p = params(Law::RrnnSmc, false, 1e-3);
        p.u_max_a = 0.5;
        p.per_sample_rates = true;
        p.alpha = [5.0, 5.0, 1.0, 50.0, 5.0];
        let mut c = RrnnSmc::<f64, 10>::with_network(p, lively_network());
        let (mut at_delta, mut at_r, mut at_phi, mut at_h) = (false, false, false, false);
        for k in 0..400 {
            let t = k as f64 * p.dt_s;
            let r = AxisReference {
                angle_rad: 0.005 * (30.0 * t).sin(),
                rate_rad_s: 0.15 * (30.0 * t).cos(),
                accel_rad_s2: 0.0,
            };
            c.update(&r, &AxisMeasurement { angle_rad: 0.0, rate_rad_s: Some(0.0) });
            let n = c.network();
            for j in 0..10 {
                assert!(n.widths[j].iter().all(|d| *d >= p.delta_min));
                assert!(n.recurrence[j].abs() <= p.r_max && n.weights[j].abs() <= p.u_max_a);
                at_delta |= n.widths[j].contains(&p.delta_min);
                at_r |= n.recurrence[j].abs() == p.r_max;
                at_phi |= n.weights[j].abs() == p.u_max_a;
            }
            assert!(c.h_hat().abs() <= p.u_max_a);
            at_h |= c.h_hat().abs() == p.u_max_a;
        }
        assert!(at_delta && at_r && at_phi && at_h, "bounds reached: δ {at_delta}, r {at_r}, Φ {at_phi}, Ĥ {at_h}");
    }

    #[test]
    fn reset_returns_to_the_given_initial_network() {
        let p = params(Law::RrnnSmc, false, 1e-3);
        let mut c = RrnnSmc::<f64, 10>::with_network(p, lively_network());
        let r = AxisReference { angle_rad: 0.01, rate_rad_s: 0.2, accel_rad_s2: 0.0 };
        let m = AxisMeasurement { angle_rad: 0.0, rate_rad_s: None };
        let first = c.update(&r, &m).0;
        for _ in 0..30 {
            c.update(&r, &m);
        }
        assert_ne!(*c.network(), lively_network());
        c.reset();
        assert_eq!((*c.network(), c.h_hat()), (lively_network(), 0.0));
        assert_eq!(c.update(&r, &m).0, first);
        assert_eq!(c.params(), &p);
    }

    // ---- The robust modifications (issue 26, docs/robust-adaptation.md) ----

    /// Every adapted parameter in one array: Φ (10), δ (20), v (20), r (10), Ĥ.
    fn flat(net: &RecurrentGaussian<f64, INPUTS, 10>, h: f64) -> [f64; 61] {
        let mut v = [0.0; 61];
        v[..10].copy_from_slice(&net.weights);
        v[10..30].copy_from_slice(net.widths.as_flattened());
        v[30..50].copy_from_slice(net.centres.as_flattened());
        v[50..60].copy_from_slice(&net.recurrence);
        v[60] = h;
        v
    }

    fn state(c: &RrnnSmc<f64, 10>) -> [f64; 61] {
        flat(c.network(), c.h_hat())
    }

    /// A reference off the axis at rest: a 30 rad/s sine of 5 mrad.
    fn sine_sample(k: usize, dt: f64) -> (AxisReference<f64>, AxisMeasurement<f64>) {
        let t = k as f64 * dt;
        let r = AxisReference {
            angle_rad: 0.005 * (30.0 * t).sin(),
            rate_rad_s: 0.15 * (30.0 * t).cos(),
            accel_rad_s2: 0.0,
        };
        (r, AxisMeasurement { angle_rad: 0.001 * (7.0 * t).sin(), rate_rad_s: None })
    }

    /// A sample with S = ė exactly (λ = 0): the reference rate `rate`, the
    /// axis at rest at 0.
    fn rate_sample(rate: f64) -> (AxisReference<f64>, AxisMeasurement<f64>) {
        (
            AxisReference { angle_rad: 0.0, rate_rad_s: rate, accel_rad_s2: 0.0 },
            AxisMeasurement { angle_rad: 0.0, rate_rad_s: Some(0.0) },
        )
    }

    fn robust(p: AxisControllerParams<f64>, rb: AxisRobust<f64>) -> AxisControllerParams<f64> {
        let q = AxisControllerParams { robust: rb, ..p };
        q.validate().unwrap();
        q
    }

    #[test]
    fn the_defaults_are_the_papers_laws_with_every_modification_off() {
        for p in [
            AxisControllerParams::<f64>::paper_a_x(),
            AxisControllerParams::paper_a_y(),
            AxisControllerParams::default(),
        ] {
            assert_eq!(p.robust, AxisRobust::OFF);
            assert!(p.robust.is_off() && RrnnSmc::<f64, 10>::new(p).paper);
        }
        // Each setting alone leaves the paper's path.
        let on: [fn(&mut AxisRobust<f64>); 8] = [
            |r| r.leakage.sigma_per_s = 0.1,
            |r| r.leakage.e_sigma = 0.1,
            |r| r.dead_zone_rad_s = 0.1,
            |r| r.saturation = SaturationRule::Freeze,
            |r| r.phi_bound = Bound::Project,
            |r| r.h_bound = Bound::Off,
            |r| r.r_bound = Bound::Project,
            |r| r.delta_bound = Bound::Off,
        ];
        for (k, f) in on.iter().enumerate() {
            let mut rb = AxisRobust { projection_band: 0.1, ..AxisRobust::OFF };
            f(&mut rb);
            assert!(!rb.is_off(), "setting {k}");
        }
    }

    #[test]
    fn with_every_modification_neutral_the_robust_path_is_the_papers_law_bit_for_bit() {
        // Freeze on a loop that never saturates (U_max = 1000 A), and the
        // projection on every bound while every parameter stays inside its
        // inner set: the robust path must compute exactly the paper's law.
        for law in [Law::RrnnSmc, Law::Rnn, Law::SmcPid] {
            let p = params(law, false, 1e-3);
            let neutral = [
                AxisRobust { saturation: SaturationRule::Freeze, ..AxisRobust::OFF },
                AxisRobust {
                    phi_bound: Bound::Project,
                    h_bound: Bound::Project,
                    r_bound: Bound::Project,
                    delta_bound: Bound::Project,
                    projection_band: 0.1,
                    ..AxisRobust::OFF
                },
            ];
            for rb in neutral {
                let mut paper = RrnnSmc::<f64, 10>::with_network(p, lively_network());
                let mut other = RrnnSmc::<f64, 10>::with_network(robust(p, rb), lively_network());
                assert!(paper.paper && !other.paper);
                for k in 0..300 {
                    let (r, m) = sine_sample(k, p.dt_s);
                    let (a, b) = (paper.update(&r, &m).0, other.update(&r, &m).0);
                    assert_eq!(a.to_bits(), b.to_bits(), "{law:?} {rb:?} k={k}");
                    assert_eq!(state(&paper).map(f64::to_bits), state(&other).map(f64::to_bits), "{law:?} k={k}");
                    assert_eq!(paper.integral.to_bits(), other.integral.to_bits());
                }
                if law != Law::SmcPid {
                    assert_ne!(state(&paper), flat(&lively_network(), 0.0), "{law:?}: the law must have moved");
                }
            }
        }
    }

    /// How close the sampled leak's rate comes to its continuous rate: the
    /// semi-implicit step gives ln(1 + ℓT)/T = ℓ(1 − ℓT/2 + …).
    const LEAK_RATE_TOLERANCE: f64 = 1e-2;

    #[test]
    fn sigma_modification_returns_every_parameter_to_its_initial_value_at_the_rate_sigma() {
        // λ = 0, so S = ė: 40 samples with ė = 0.2 rad/s move every
        // parameter, then S = 0 exactly: no gradient, only the leak, which
        // must take each θ − θ* down by (1 + σT)^−n, the rate σ.
        let sigma = 2.0;
        let mut p = params(Law::RrnnSmc, false, 1e-3);
        p.lambda_per_s = 0.0;
        p.alpha = [5.0, 1.0, 1.0, 5.0, 20.0];
        let p = robust(p, AxisRobust { leakage: Leakage { sigma_per_s: sigma, e_sigma: 0.0 }, ..AxisRobust::OFF });
        let start = lively_network();
        let mut c = RrnnSmc::<f64, 10>::with_network(p, start);
        let moving = rate_sample(0.2);
        for _ in 0..40 {
            c.update(&moving.0, &moving.1);
        }
        let (before, prior) = (state(&c), flat(&start, 0.0));
        let n = 500;
        let still = rate_sample(0.0);
        for _ in 0..n {
            assert_eq!(c.update(&still.0, &still.1).1.s, 0.0);
        }
        let after = state(&c);
        let want = (1.0 + sigma * p.dt_s).powi(-n);
        let mut checked = 0;
        for j in 0..61 {
            let (d0, d1) = (before[j] - prior[j], after[j] - prior[j]);
            if d0.abs() < 1e-9 {
                continue;
            }
            let ratio = d1 / d0;
            assert!((ratio - want).abs() <= 1e-9, "parameter {j}: {ratio} vs {want}");
            let rate = -ratio.ln() / (n as f64 * p.dt_s);
            assert!((rate / sigma - 1.0).abs() < LEAK_RATE_TOLERANCE, "parameter {j}: rate {rate}");
            checked += 1;
        }
        // Φ, δ, v, r and Ĥ had all moved away from the prior.
        assert!(checked >= 50, "only {checked} parameters moved");
        assert!((before[60] - prior[60]).abs() > 1e-3, "Ĥ moved");
    }

    #[test]
    fn e_modification_leaks_at_sigma_e_times_s_and_not_at_all_when_s_is_zero() {
        // From the prior itself, one sample: θ⁺ − θ* = ρ Δ with Δ the
        // paper's step, ρ = 1/(1 + T σ_e |S|): against the paper's law from
        // the same start, every parameter's step is scaled by ρ, more for a
        // larger |S|.
        let e_sigma = 30.0;
        let mut p = params(Law::RrnnSmc, false, 1e-3);
        p.lambda_per_s = 0.0;
        let pe = robust(p, AxisRobust { leakage: Leakage { sigma_per_s: 0.0, e_sigma }, ..AxisRobust::OFF });
        let prior = flat(&lively_network(), 0.0);
        for s in [0.5, -2.0] {
            let mut paper = RrnnSmc::<f64, 10>::with_network(p, lively_network());
            let mut emod = RrnnSmc::<f64, 10>::with_network(pe, lively_network());
            let (r, m) = rate_sample(s);
            paper.update(&r, &m);
            emod.update(&r, &m);
            let rho = 1.0 / (1.0 + p.dt_s * e_sigma * f64::abs(s));
            let (a, b) = (state(&paper), state(&emod));
            let mut moved = 0;
            for j in 0..61 {
                let step = a[j] - prior[j];
                // (Steps above 10⁻⁸: the ratio of smaller ones is rounding.)
                if step.abs() > 1e-8 {
                    assert!(((b[j] - prior[j]) / step - rho).abs() < 1e-6, "S {s}, parameter {j}");
                    moved += 1;
                }
            }
            assert!(moved > 20, "S {s}: only {moved} parameters moved");
        }
        // Away from the prior, S = 0 exactly: no leak (σ-modification would).
        let mut c = RrnnSmc::<f64, 10>::with_network(pe, lively_network());
        let moving = rate_sample(0.2);
        for _ in 0..40 {
            c.update(&moving.0, &moving.1);
        }
        let moved = state(&c);
        assert_ne!(moved, prior);
        let still = rate_sample(0.0);
        for _ in 0..100 {
            c.update(&still.0, &still.1);
        }
        assert_eq!(state(&c), moved, "S = 0: e-modification does not leak");
    }

    #[test]
    fn nothing_moves_inside_the_dead_zone_and_outside_it_only_the_excess_drives() {
        let d0 = 50.0;
        let p = params(Law::RrnnSmc, false, 1e-3);
        let pz = robust(p, AxisRobust { dead_zone_rad_s: d0, ..AxisRobust::OFF });
        let (mut paper, mut zoned) = (
            RrnnSmc::<f64, 10>::with_network(p, lively_network()),
            RrnnSmc::<f64, 10>::with_network(pz, lively_network()),
        );
        for k in 0..300 {
            let (r, m) = sine_sample(k, p.dt_s);
            paper.update(&r, &m);
            let d = *zoned.update(&r, &m).1;
            assert!(d.s.abs() < d0, "the run must stay inside the zone: S = {}", d.s);
            assert_eq!(state(&zoned), flat(&lively_network(), 0.0), "k={k}: a parameter moved inside the dead zone");
        }
        assert_ne!(state(&paper), flat(&lively_network(), 0.0), "without the zone the same samples adapt");
        // Outside: Ĥ's step is g α5 (S − d₀).
        let mut q = params(Law::RrnnSmc, false, 1e-3);
        q.lambda_per_s = 0.0;
        let q = robust(q, AxisRobust { dead_zone_rad_s: 0.3, ..AxisRobust::OFF });
        let mut c = RrnnSmc::<f64, 10>::new(q);
        let (r, m) = rate_sample(1.3);
        c.update(&r, &m);
        assert!((c.h_hat() - q.dt_s * q.alpha[4] * 1.0).abs() < 1e-15, "Ĥ {}", c.h_hat());
        let (r, m) = rate_sample(-1.3);
        c.update(&r, &m);
        assert!(c.h_hat().abs() < 1e-15, "Ĥ {}", c.h_hat());
    }

    /// A network whose output near x = 0 is about +1.5 A.
    fn pushing_network() -> RecurrentGaussian<f64, INPUTS, 10> {
        let mut n = lively_network();
        n.weights = [0.5; 10];
        n
    }

    #[test]
    fn nothing_adapts_while_saturated_under_freeze_and_conditional_lets_the_law_pull_out() {
        // U_max = 0.05 A below Ŵ ≈ 1.5 A: every sample saturates high. λ = 0
        // so S = ė, of either sign at will.
        let mut p = params(Law::RrnnSmc, false, 1e-3);
        p.lambda_per_s = 0.0;
        p.u_max_a = 0.05;
        for (rule, s, held) in [
            (SaturationRule::Ignore, 0.01, false),
            (SaturationRule::Ignore, -0.01, false),
            (SaturationRule::Freeze, 0.01, true),
            (SaturationRule::Freeze, -0.01, true),
            (SaturationRule::Conditional, 0.01, true),
            (SaturationRule::Conditional, -0.01, false),
        ] {
            let q = robust(p, AxisRobust { saturation: rule, ..AxisRobust::OFF });
            let mut c = RrnnSmc::<f64, 10>::with_network(q, pushing_network());
            // e of the sign of S, so that ∫e is held or not like the rest.
            let r = AxisReference { angle_rad: s, rate_rad_s: s, accel_rad_s2: 0.0 };
            let m = AxisMeasurement { angle_rad: 0.0, rate_rad_s: Some(0.0) };
            for k in 0..50 {
                let before = (state(&c), c.integral);
                let (u, d) = c.update(&r, &m);
                let (u, s_k) = (u, d.s);
                assert_eq!((u, s_k), (q.u_max_a, s), "{rule:?}: saturated high with S = {s}");
                let after = (state(&c), c.integral);
                if held {
                    assert_eq!(after, before, "{rule:?} S = {s} k={k}: moved while saturated");
                } else {
                    assert_ne!(after.0, before.0, "{rule:?} S = {s} k={k}: must adapt");
                    assert_ne!(after.1, before.1, "{rule:?} S = {s} k={k}: ∫e must integrate");
                }
            }
        }
    }

    #[test]
    fn projection_never_leaves_its_sets_and_removing_a_bound_removes_it() {
        let mut p = params(Law::RrnnSmc, false, 1e-3);
        p.u_max_a = 0.5;
        p.per_sample_rates = true;
        p.alpha = [5.0, 5.0, 1.0, 50.0, 5.0];
        let all = |b: Bound| AxisRobust {
            phi_bound: b,
            h_bound: b,
            r_bound: b,
            delta_bound: b,
            projection_band: 0.1,
            ..AxisRobust::OFF
        };
        let run = |rb: AxisRobust<f64>, each: &mut dyn FnMut(&RrnnSmc<f64, 10>)| {
            let q = robust(p, rb);
            let mut c = RrnnSmc::<f64, 10>::with_network(q, lively_network());
            for k in 0..400 {
                let (r, _) = sine_sample(k, p.dt_s);
                c.update(&r, &AxisMeasurement { angle_rad: 0.0, rate_rad_s: Some(0.0) });
                each(&c);
            }
        };
        let mut in_band = [false; 4];
        run(all(Bound::Project), &mut |c| {
            let n = c.network();
            for j in 0..10 {
                assert!(n.widths[j].iter().all(|d| *d >= p.delta_min));
                assert!(n.recurrence[j].abs() <= p.r_max && n.weights[j].abs() <= p.u_max_a);
                in_band[0] |= n.weights[j].abs() > 0.9 * p.u_max_a;
                in_band[1] |= n.recurrence[j].abs() > 0.9 * p.r_max;
                in_band[2] |= n.widths[j].iter().any(|d| *d < 1.1 * p.delta_min);
            }
            assert!(c.h_hat().abs() <= p.u_max_a);
            in_band[3] |= c.h_hat().abs() > 0.9 * p.u_max_a;
        });
        assert_eq!(in_band, [true; 4], "each projection must have acted in its band (Φ, r, δ, Ĥ)");
        // Off: the same run leaves every set.
        let mut out = [false; 4];
        run(all(Bound::Off), &mut |c| {
            let n = c.network();
            out[0] |= n.weights.iter().any(|w| w.abs() > p.u_max_a);
            out[1] |= n.recurrence.iter().any(|r| r.abs() > p.r_max);
            out[2] |= n.widths.as_flattened().iter().any(|d| *d < p.delta_min);
            out[3] |= c.h_hat().abs() > p.u_max_a;
        });
        assert_eq!(out, [true; 4], "without the bounds the run leaves each set (Φ, r, δ, Ĥ)");
    }

    /// A deterministic uniform draw in [−½, ½) (a 64-bit LCG).
    fn uniform(state: &mut u64) -> f64 {
        *state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (*state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }

    /// Relative agreement of a sampled rms with its ‖h‖₂ prediction over
    /// 200 000 samples (the sampling error of a variance is about √(2/N)).
    const RMS_TOLERANCE: f64 = 0.02;

    #[test]
    fn the_error_gains_bound_what_an_encoder_quantum_can_make_of_s() {
        // The controller itself, reference at rest, fed a quantization-like
        // error n_k ∈ [−q/2, q/2): S − λ²∫e = ė + 2λe is h ∗ n. Its largest
        // value never exceeds ‖h‖₁ q/2, the worst sequence (n_k = q/2 with
        // the sign of h at the lag) reaches it, and its rms is ‖h‖₂ q/√12.
        for p in [AxisControllerParams::<f64>::paper_a_x(), AxisControllerParams::paper_a_y()] {
            let g = p.s_error_gains();
            let q = 2.0 * core::f64::consts::PI * 1e-6 / 4e-3;
            let part = |d: &AxisDiagnostics<f64>| d.edot + 2.0 * p.lambda_per_s * d.e;
            let mut c = RrnnSmc::<f64, 10>::new(AxisControllerParams { law: Law::SmcPid, ..p });
            let r = AxisReference::default();
            c.update(&r, &AxisMeasurement { angle_rad: 0.0, rate_rad_s: None });
            let (mut seed, mut sum_sq, mut largest) = (7u64, 0.0, 0.0f64);
            let n = 200_000;
            for _ in 0..n {
                let d = *c.update(&r, &AxisMeasurement { angle_rad: q * uniform(&mut seed), rate_rad_s: None }).1;
                let v = part(&d);
                sum_sq += v * v;
                largest = largest.max(v.abs());
            }
            assert!(largest <= g.l1 * q / 2.0, "{largest} > ‖h‖₁ q/2 = {}", g.l1 * q / 2.0);
            let rms = (sum_sq / n as f64).sqrt();
            let want = g.l2 * q / 12f64.sqrt();
            assert!((rms / want - 1.0).abs() < RMS_TOLERANCE, "rms {rms} vs ‖h‖₂ q/√12 = {want}");
            // The worst sequence: h from an impulse, then n_j = (q/2) sign(h_(K−j))
            // makes |h ∗ n|(K) = Σ|h| q/2 (the tail beyond K = 60 is below
            // 10⁻⁴⁰ of h_0).
            const K: usize = 60;
            let mut h = [0.0; K + 1];
            let mut c = RrnnSmc::<f64, 10>::new(AxisControllerParams { law: Law::SmcPid, ..p });
            c.update(&r, &AxisMeasurement { angle_rad: 0.0, rate_rad_s: None });
            for (k, hk) in h.iter_mut().enumerate() {
                let n = if k == 0 { 1.0 } else { 0.0 };
                *hk = part(c.update(&r, &AxisMeasurement { angle_rad: n, rate_rad_s: None }).1);
            }
            let mut c = RrnnSmc::<f64, 10>::new(AxisControllerParams { law: Law::SmcPid, ..p });
            c.update(&r, &AxisMeasurement { angle_rad: 0.0, rate_rad_s: None });
            let mut d = AxisDiagnostics::default();
            for j in 0..=K {
                let n = q / 2.0 * h[K - j].signum();
                d = *c.update(&r, &AxisMeasurement { angle_rad: n, rate_rad_s: None }).1;
            }
            assert!((part(&d).abs() / (g.l1 * q / 2.0) - 1.0).abs() < 1e-6, "{} vs {}", part(&d), g.l1 * q / 2.0);
        }
    }

    #[test]
    fn robust_validation_rejects_each_setting_out_of_its_range() {
        let ok = params(Law::RrnnSmc, false, 1e-3);
        let bad: [fn(&mut AxisRobust<f64>); 6] = [
            |r| r.leakage.sigma_per_s = -0.1,
            |r| r.leakage.e_sigma = f64::NAN,
            |r| r.dead_zone_rad_s = -1.0,
            |r| r.projection_band = 0.6,
            |r| (r.phi_bound, r.projection_band) = (Bound::Project, 0.0),
            |r| (r.delta_bound, r.projection_band) = (Bound::Project, f64::INFINITY),
        ];
        for (k, f) in bad.iter().enumerate() {
            let mut p = ok;
            f(&mut p.robust);
            assert!(p.validate().is_err(), "case {k} must be rejected");
        }
        let mut p = ok;
        p.robust = AxisRobust { phi_bound: Bound::Project, projection_band: 0.5, ..AxisRobust::OFF };
        p.validate().unwrap();
    }

    #[test]
    fn the_robust_path_runs_in_f32_and_casts_keep_its_settings() {
        let rb = AxisRobust {
            leakage: Leakage { sigma_per_s: 0.5, e_sigma: 0.25 },
            dead_zone_rad_s: 0.75,
            saturation: SaturationRule::Conditional,
            phi_bound: Bound::Project,
            h_bound: Bound::Off,
            r_bound: Bound::Project,
            delta_bound: Bound::Clamp,
            projection_band: 0.125,
        };
        let p = robust(params(Law::RrnnSmc, false, 1e-3), rb);
        assert_eq!(p.cast::<f32>().cast::<f64>().robust, rb);
        let pf = p.cast::<f32>();
        pf.validate().unwrap();
        let (mut c, mut cf) = (RrnnSmc::<f64, 10>::with_network(p, lively_network()), RrnnSmc::<f32, 10>::new(pf));
        for k in 0..100 {
            let (r, m) = sine_sample(k, p.dt_s);
            let rf =
                AxisReference { angle_rad: r.angle_rad as f32, rate_rad_s: r.rate_rad_s as f32, accel_rad_s2: 0.0 };
            let (u, _) = cf.update(&rf, &AxisMeasurement { angle_rad: m.angle_rad as f32, rate_rad_s: None });
            assert!(u.is_finite() && cf.network().is_finite());
            c.update(&r, &m);
        }
    }

    #[test]
    fn the_network_learning_rate_is_the_decay_rate_of_a_constant_disturbance_it_learns() {
        // The nominal axis with a constant load W (A) on its input and a
        // zero reference: with S following W̃/K_eff, Ŵ closes on W at ω_a.
        // Measured: the rate of the error Ŵ − W between 1 and 3 time
        // constants, against the formula.
        let mut p = params(Law::Rnn, false, 1e-4);
        p.alpha = [2.0, 0.0, 0.0, 0.0, 0.0];
        let wa = p.network_learning_rate_per_s(&RecurrentGaussian::<f64, INPUTS, 10>::initial());
        let sum_sq: f64 = (0..10).map(|k| (-4.0 * (-1.0 + 2.0 * k as f64 / 9.0f64).powi(2)).exp()).sum();
        assert!((wa - 2.0 * sum_sq / (p.ks - p.a_n / p.b_n)).abs() < 1e-12, "{wa}");
        struct Loaded {
            a_n: f64,
            b_n: f64,
            load_a: f64,
        }
        impl Plant<f64, 2> for Loaded {
            type Input = f64;
            const STATES: [crate::signal::Signal; 2] =
                [crate::signal::Signal::new("x0", ""), crate::signal::Signal::new("x1", "")];
            fn derivative(&self, _t: f64, x: &[f64; 2], u: &f64, dx: &mut [f64; 2]) {
                dx[0] = x[1];
                dx[1] = self.a_n * x[1] + self.b_n * (u - self.load_a);
            }
        }
        // λ = 0 keeps S = ė (no integral to take the load first); wide input
        // scales keep x at 0, where ΣΘ² is taken.
        p.lambda_per_s = 0.0;
        p.e_scale_rad = 1e3;
        p.edot_scale_rad_s = 1e3;
        let load_a = 0.05;
        let plant = Loaded { a_n: p.a_n, b_n: p.b_n, load_a };
        let mut c = RrnnSmc::<f64, 10>::new(p);
        let (mut x, mut rk) = ([0.0, 0.0], Rk4::<f64, 2>::new());
        let (t1, t3) = (1.0 / wa, 3.0 / wa);
        let (mut e1, mut e3) = (0.0, 0.0);
        let n = (t3 / p.dt_s) as usize + 1;
        for k in 0..n {
            let (u, d) =
                c.update(&AxisReference::default(), &AxisMeasurement { angle_rad: x[0], rate_rad_s: Some(x[1]) });
            let t = k as f64 * p.dt_s;
            if (t - t1).abs() < 0.5 * p.dt_s {
                e1 = d.w_rnn - load_a;
            }
            e3 = d.w_rnn - load_a;
            rk.advance(&plant, t, &mut x, &u, p.dt_s, 1);
        }
        let measured = (e1 / e3).ln() / (t3 - t1);
        // With the S loop's pole p_s = B_n K_s − A_n kept, the learning mode
        // is the slow root of s² − p_s s + p_s ω_a = 0, ω_a (1 + ω_a/p_s + …).
        let ps = p.b_n * p.ks - p.a_n;
        let slow = (ps - (ps * ps - 4.0 * ps * wa).sqrt()) / 2.0;
        assert!((measured / slow - 1.0).abs() < LEARNING_RATE_TOLERANCE, "measured {measured} vs {slow} (ω_a {wa})");
        assert!((slow / wa - 1.0).abs() < 2.0 * wa / ps, "ω_a is the first-order rate");
        assert_eq!(
            AxisControllerParams { law: Law::SmcPid, ..p }.network_learning_rate_per_s(&RecurrentGaussian::<
                f64,
                INPUTS,
                10,
            >::initial()),
            0.0
        );
    }

    /// Agreement of the measured learning rate with the two-pole
    /// prediction: the sampling (T = 0.1 ms against 1/p_s = 4.6 ms).
    const LEARNING_RATE_TOLERANCE: f64 = 0.01;
}
