//! Robust modifications of adaptive laws — Ioannou & Sun, *Robust Adaptive
//! Control* (1996), ch. 8 (§8.4: leakage, parameter projection, dead zone)
//! and ch. 4 (normalized gradient laws); Lavretsky & Wise,
//! *Robust and Adaptive Control* (2013), ch. 11 (the projection operator);
//! docs/robust-adaptation.md.
//!
//! One adapted parameter θ with a prior θ* (its initial or designed value),
//! driven by an error ε (paper A: the sliding variable S; paper B: the
//! tracking error e) through the law's own step Δ(ε) = g γ ε φ (φ the law's
//! regressor, g = T for a continuous law integrated by Euler). With every
//! modification on, one sample is
//!
//! ```text
//! ε_d = f(ε; d₀)                                      dead zone
//! Δ   = g γ ε_d φ / m²,  m² = 1 + γ_n ‖φ‖²             normalized step (m² = 1 off)
//! ρ   = 1 / (1 + T ℓ),   ℓ = σ + σ_e |ε|              leakage
//! θ_ℓ = θ* + (θ − θ*) ρ
//! θ⁺  = clip(θ_ℓ + Proj(θ_ℓ, ρ Δ))                     projection (or clamp, or nothing)
//! θ⁺  = θ                  while the command is saturated (saturation rule)
//! ```
//!
//! Without a bound θ⁺ = θ* + (θ + Δ − θ*) ρ, the semi-implicit step of
//! θ̇ = γ ε_d φ − ℓ (θ − θ*); the bound is applied last, so the set is kept
//! whatever the prior.
//!
//! **Leakage** (I&S §8.4). θ̇ = γ ε φ − ℓ (θ − θ*): fixed
//! σ-modification ℓ = σ (Ioannou & Kokotović 1983), e-modification
//! ℓ = σ_e |ε| (Narendra & Annaswamy 1987; I&S's "ε-modification"); both may
//! be combined. I&S write the leak as γ w θ, i.e. σ here is their γσ: the
//! rate at which a parameter returns to its prior under zero error is σ
//! itself (1/s), whatever γ. The leak is discretized semi-implicitly
//! (backward Euler on the leak, forward on the gradient), so that one sample
//! multiplies θ − θ* by `1/(1 + Tℓ)` ∈ (0, 1] for any ℓ ≥ 0 and T: stable
//! however large the leak (forward Euler would overshoot the prior for
//! Tℓ > 1 and diverge for Tℓ > 2). Under zero error θ − θ* decays as
//! (1 + σT)^−k, the continuous rate σ to O(σT). Leakage bounds θ under any
//! bounded disturbance at the price of a bias ∝ σ ‖θ* − θ_ideal‖.
//!
//! **Dead zone** (I&S §8.4, the continuous one: Peterson & Narendra 1982):
//!
//! ```text
//! f(ε; d₀) = ε − d₀   (ε > d₀),   0   (|ε| ≤ d₀),   ε + d₀   (ε < −d₀)
//! ```
//!
//! replaces ε in the gradient term: no adaptation while the error is within
//! what the measurement alone can make it. The width d₀ is set by
//! [`dead_zone_width`] from the measurement's resolution: d₀ = ‖h‖₁ q/2 +
//! 3 ‖h‖₂ σ_n, where h is the impulse response from the measurement's error
//! to ε (the controller's own filters and differences), q the quantum (one
//! encoder count, one ADC code) and σ_n the rms of its white noise. The
//! first term is the ℓ∞ bound on what a quantization error of at most q/2
//! can make of ε (Young's inequality ‖h ∗ n‖∞ ≤ ‖h‖₁‖n‖∞); the second
//! covers a Gaussian noise but for 0.27 % of the samples ([`NOISE_SIGMAS`]).
//! The leak keeps acting inside the zone (it is its own term).
//!
//! **Projection** (L&W ch. 11, the projection operator; Pomet & Praly 1992). For a
//! convex f with Ω₀ = {f ≤ 0} ⊂ Ω₁ = {f ≤ 1},
//!
//! ```text
//! Proj(θ, y) = y − f(θ) ∇f ∇fᵀ y / ‖∇f‖²   if f(θ) > 0 and yᵀ∇f > 0,   y otherwise
//! ```
//!
//! equals y in Ω₀, removes the outward part of y progressively across the
//! band Ω₁ \ Ω₀ (continuous in θ, unlike a clamp), and keeps θ in Ω₁ in
//! continuous time; with θ* ∈ Ω₁ it keeps the Lyapunov argument of the
//! unprojected law ((θ − θ_ideal)ᵀ(Proj(θ, y) − y) ≤ 0 for θ_ideal ∈ Ω₀).
//! Here every set is an interval per component (the same sets as the clamps
//! it replaces), θ ∈ [lo, hi] with a band of width w inside each end:
//!
//! ```text
//! f(θ) = max((θ − (hi − w))/w, ((lo + w) − θ)/w),   Proj(θ, y) = y (1 − f(θ))  when y points out
//! ```
//!
//! (lo = −∞ or hi = +∞ for a one-sided set). A sampled Euler step can still
//! cross hi when it is wider than what is left of the band, so
//! [`project`] clips θ + Proj(θ, Δ) into [lo, hi]: the set is never left,
//! and the clip is inactive when every step is smaller than the band.
//!
//! **Saturation** ([`SaturationRule`]). While the command is at its limit
//! the loop is open and the error no longer says which way the parameters
//! should move (the classical windup of integrators and adaptive laws:
//! Åström & Hägglund, *Advanced PID Control* (2006), integrator windup
//! and conditional integration; Kárason & Annaswamy, IEEE TAC 39(11), 1994, for adaptive
//! laws). `Freeze` holds every parameter (and an integral) while saturated;
//! `Conditional` holds only a step that would push the command further into
//! the limit it is at, so that the law can still bring it out.
//!
//! **Normalized gradient** (I&S ch. 4, the normalized gradient law): the step divided by
//! m² = 1 + γ_n ‖φ‖². Since t/(1 + γ_n t²) ≤ 1/(2√γ_n),
//! |γ_i ε φ_i| / m² ≤ γ_i |ε| / (2√γ_n) for every φ
//! ([`normalized_step_bound`]): one rate is safe for any regressor size.
//!
//! Everything here is `no_std`, allocation-free and branch-light; with every
//! modification off the controllers keep the papers' laws on their own code
//! path (the defaults).

use crate::params::{check_range, ParamError};
use crate::Real;

/// How many noise rms the dead-zone rule covers: a Gaussian exceeds 3σ in
/// 0.27 % of the samples.
pub const NOISE_SIGMAS: f64 = 3.0;

/// Leakage rates: ℓ = σ + σ_e |ε| (module docs). Both 0: off.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Leakage<R> {
    /// σ, the fixed σ-modification (1/s): the rate at which a parameter
    /// returns to its prior under zero error.
    pub sigma_per_s: R,
    /// σ_e, the e-modification (1/s per unit of |ε|): the leak is σ_e |ε|.
    pub e_sigma: R,
}

impl<R: Real> Leakage<R> {
    /// No leakage.
    pub const OFF: Self = Self { sigma_per_s: R::ZERO, e_sigma: R::ZERO };

    /// True when neither term is on.
    #[inline]
    pub fn is_off(&self) -> bool {
        self.sigma_per_s == R::ZERO && self.e_sigma == R::ZERO
    }

    /// The leak rate ℓ = σ + σ_e |ε| (1/s).
    #[inline]
    pub fn rate(&self, eps: R) -> R {
        self.sigma_per_s + self.e_sigma * eps.abs()
    }

    /// The factor one sample of length `dt_s` multiplies θ − θ* by:
    /// 1/(1 + T ℓ), in (0, 1].
    #[inline]
    pub fn factor(&self, dt_s: R, eps: R) -> R {
        R::ONE / (R::ONE + dt_s * self.rate(eps))
    }

    /// Both rates finite and ≥ 0 (`sigma`, `e_sigma` name the fields).
    pub fn validate(&self, sigma: &'static str, e_sigma: &'static str) -> Result<(), ParamError> {
        let big = R::from_f64(1e9);
        check_range(sigma, self.sigma_per_s, R::ZERO, big)?;
        check_range(e_sigma, self.e_sigma, R::ZERO, big)
    }

    /// The same rates in another float type.
    pub fn cast<S: Real>(&self) -> Leakage<S> {
        Leakage { sigma_per_s: S::from_f64(self.sigma_per_s.to_f64()), e_sigma: S::from_f64(self.e_sigma.to_f64()) }
    }
}

impl<R: Real> Default for Leakage<R> {
    /// [`Leakage::OFF`].
    fn default() -> Self {
        Self::OFF
    }
}

/// θ* + (θ − θ*)·factor: one sample of leakage towards the prior θ*.
#[inline]
pub fn leak<R: Real>(theta: R, prior: R, factor: R) -> R {
    prior + (theta - prior) * factor
}

/// The continuous dead zone f(ε; d₀) (module docs): 0 inside |ε| ≤ d₀, the
/// excess over d₀ outside; `width` ≥ 0 (0: f(ε) = ε).
#[inline]
pub fn dead_zone<R: Real>(eps: R, width: R) -> R {
    if eps > width {
        eps - width
    } else if eps < -width {
        eps + width
    } else {
        R::ZERO
    }
}

/// A measurement's resolution: the inputs of the dead-zone rule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Resolution<R> {
    /// q, one quantum (an encoder count, an ADC code), in the measurement's
    /// units; 0 for an unquantized measurement.
    pub quantum: R,
    /// σ_n, the rms of its white noise, in the same units.
    pub noise_rms: R,
}

/// The norms of the impulse response h from a measurement's error to the
/// adapted error ε: ‖h‖₁ = Σ|h_k| and ‖h‖₂ = (Σ h_k²)^½.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorGains<R> {
    /// ‖h‖₁ (units of ε per unit of the measurement).
    pub l1: R,
    /// ‖h‖₂.
    pub l2: R,
}

/// The dead-zone rule (module docs): d₀ = ‖h‖₁ q/2 + [`NOISE_SIGMAS`] ‖h‖₂ σ_n,
/// the largest |ε| the measurement's quantization alone can make plus three
/// rms of what its noise makes.
#[inline]
pub fn dead_zone_width<R: Real>(res: &Resolution<R>, gains: &ErrorGains<R>) -> R {
    gains.l1 * res.quantum * R::HALF + R::from_f64(NOISE_SIGMAS) * gains.l2 * res.noise_rms
}

/// How a parameter is kept in its set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Bound {
    /// Clamp θ + Δ into the set (the default: the code's historical
    /// behaviour).
    #[default]
    Clamp,
    /// The smooth projection operator into the same set ([`project`]).
    Project,
    /// No bound: the unmodified law.
    Off,
}

/// θ + Proj(θ, Δ) for the interval [lo, hi] with a band of width `band`
/// inside each end, clipped into [lo, hi] (module docs). `lo` may be −∞ and
/// `hi` +∞; needs `band` > 0 and finite, and 2·band ≤ hi − lo.
#[inline]
pub fn project<R: Real>(theta: R, step: R, lo: R, hi: R, band: R) -> R {
    let up = (theta - (hi - band)) / band;
    let down = ((lo + band) - theta) / band;
    let y = if step > R::ZERO && up > R::ZERO {
        step * (R::ONE - up)
    } else if step < R::ZERO && down > R::ZERO {
        step * (R::ONE - down)
    } else {
        step
    };
    (theta + y).clamp(lo, hi)
}

/// θ + Δ kept in [lo, hi] by `bound`.
#[inline]
pub fn bounded<R: Real>(bound: Bound, theta: R, step: R, lo: R, hi: R, band: R) -> R {
    match bound {
        Bound::Clamp => (theta + step).clamp(lo, hi),
        Bound::Project => project(theta, step, lo, hi, band),
        Bound::Off => theta + step,
    }
}

/// What the adaptation does while the command is at its limit (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SaturationRule {
    /// Adapt as if unsaturated (the papers' laws).
    #[default]
    Ignore,
    /// Hold every parameter (and the integral) while saturated.
    Freeze,
    /// Hold a step only while it pushes the command further into the limit
    /// it is at (conditional integration).
    Conditional,
}

/// Whether a step whose effect on the command has the sign of `push` is
/// held under `rule`, with the command at its upper limit (`at_high`) or its
/// lower one (`at_low`).
#[inline]
pub fn hold<R: Real>(rule: SaturationRule, at_high: bool, at_low: bool, push: R) -> bool {
    match rule {
        SaturationRule::Ignore => false,
        SaturationRule::Freeze => at_high || at_low,
        SaturationRule::Conditional => (at_high && push > R::ZERO) || (at_low && push < R::ZERO),
    }
}

/// 1/m², m² = 1 + γ_n ‖φ‖² (`regressor_norm_sq` = ‖φ‖²), the normalization of
/// the gradient step; 1 with γ_n = 0.
#[inline]
pub fn normalization<R: Real>(gamma_n: R, regressor_norm_sq: R) -> R {
    R::ONE / (R::ONE + gamma_n * regressor_norm_sq)
}

/// The bound γ |ε| / (2√γ_n) on a normalized step |γ ε φ_i| / m² for any φ
/// (module docs); +∞ with γ_n = 0.
pub fn normalized_step_bound<R: Real>(rate: R, eps: R, gamma_n: R) -> R {
    rate * eps.abs() / (R::TWO * gamma_n.sqrt())
}

/// The projection band's fraction of each set's scale (L&W's ε, which they
/// leave to the designer): 0.1, a code choice (docs/estimates.md#r3); the
/// set's inner part Ω₀ is then 90 % of it.
pub const DEFAULT_PROJECTION_BAND: f64 = 0.1;

#[cfg(test)]
mod tests {
    use super::*;

    /// Time step of the leakage tests (s).
    const DT: f64 = 1e-3;
    /// How close the sampled decay comes to e^{−σt}: the semi-implicit step's
    /// ln(1 + σT)/T = σ − σ²T/2 + …, a relative rate error of σT/2.
    fn rate_tolerance(sigma: f64) -> f64 {
        sigma * DT
    }

    #[test]
    fn sigma_modification_decays_a_parameter_under_zero_error_at_the_rate_sigma() {
        for sigma in [0.05, 0.5, 3.0] {
            let l = Leakage { sigma_per_s: sigma, e_sigma: 0.0 };
            let (prior, mut theta) = (0.7, 2.2);
            let n = (1.0 / (sigma * DT)) as usize; // one time constant
            for _ in 0..n {
                // Zero error: the gradient step is 0; only the leak acts.
                theta = leak(theta, prior, l.factor(DT, 0.0));
            }
            let t = n as f64 * DT;
            let rate = -((theta - prior) / (2.2 - prior)).ln() / t;
            assert!((rate - sigma).abs() <= rate_tolerance(sigma) * sigma, "σ {sigma}: decay rate {rate}");
            // Towards the prior, from either side, never past it.
            let below = leak(0.1, prior, l.factor(DT, 0.0));
            assert!(below > 0.1 && below < prior);
        }
    }

    #[test]
    fn e_modification_leaks_in_proportion_to_the_error_and_not_at_zero_error() {
        let l = Leakage { sigma_per_s: 0.0, e_sigma: 2.0 };
        assert_eq!(l.factor(DT, 0.0), 1.0, "no error, no leak");
        for eps in [0.5, -0.5, 3.0] {
            assert!((l.rate(eps) - 2.0 * f64::abs(eps)).abs() < 1e-15);
            let f = l.factor(DT, eps);
            assert!((f - 1.0 / (1.0 + DT * 2.0 * f64::abs(eps))).abs() < 1e-15);
        }
        // Larger error, stronger leak.
        assert!(l.factor(DT, 3.0) < l.factor(DT, 0.5));
        // And σ adds to it.
        let both = Leakage { sigma_per_s: 1.0, e_sigma: 2.0 };
        assert!((both.rate(0.5) - 2.0).abs() < 1e-15);
    }

    #[test]
    fn the_leak_factor_stays_in_zero_one_for_any_rate_and_step() {
        for (dt, eps) in [(1e-3, 0.0), (1.0, 1e6), (1e-6, 1e-3), (10.0, 1e9)] {
            let f = Leakage { sigma_per_s: 1e3, e_sigma: 1e3 }.factor(dt, eps);
            assert!(f > 0.0 && f <= 1.0, "{f}");
        }
        assert_eq!(Leakage::<f64>::OFF.factor(1.0, 1e9), 1.0);
        assert!(Leakage::<f64>::OFF.is_off() && !Leakage { sigma_per_s: 0.0, e_sigma: 1e-9 }.is_off());
    }

    #[test]
    fn nothing_moves_inside_the_dead_zone_and_outside_it_the_excess_drives() {
        let d0 = 0.3;
        for eps in [0.0, 0.1, -0.29, 0.3, -0.3] {
            assert_eq!(dead_zone(eps, d0), 0.0, "ε {eps}");
        }
        for (eps, want) in [(0.5, 0.2), (-1.3, -1.0), (0.300001, 0.000001)] {
            assert!((dead_zone(eps, d0) - want).abs() < 1e-12, "ε {eps}");
        }
        // Continuous at the edge, monotone, and the identity with d₀ = 0.
        assert!(dead_zone(d0 + 1e-12, d0).abs() < 1e-11);
        assert!(dead_zone(0.8, d0) > dead_zone(0.7, d0));
        assert_eq!(dead_zone(-0.7, 0.0), -0.7);
    }

    #[test]
    fn the_dead_zone_rule_is_half_a_quantum_through_l1_plus_three_noise_rms_through_l2() {
        let g = ErrorGains { l1: 4.0, l2: 1.5 };
        let q = dead_zone_width(&Resolution { quantum: 0.2, noise_rms: 0.0 }, &g);
        assert!((q - 0.4).abs() < 1e-15);
        let n = dead_zone_width(&Resolution { quantum: 0.0, noise_rms: 0.1 }, &g);
        assert!((n - 0.45).abs() < 1e-15);
        let both = dead_zone_width(&Resolution { quantum: 0.2, noise_rms: 0.1 }, &g);
        assert!((both - 0.85).abs() < 1e-15);
        // The bound holds: a worst-case quantization error (±q/2 with the
        // signs of h) through h reaches exactly ‖h‖₁ q/2.
        let h = [1.0, -2.0, 0.5, 0.5];
        let l1: f64 = h.iter().map(|v: &f64| v.abs()).sum();
        let worst: f64 = h.iter().map(|v| v.signum() * 0.1).zip(&h).map(|(n, v)| n * v).sum();
        let d = dead_zone_width(&Resolution { quantum: 0.2, noise_rms: 0.0 }, &ErrorGains { l1, l2: 0.0 });
        assert!((worst - d).abs() < 1e-12);
    }

    #[test]
    fn projection_never_leaves_its_set() {
        let (lo, hi, band) = (-2.0, 3.0, 0.5);
        // Any start in the set, any step, repeated: always in [lo, hi].
        let mut theta = 0.0;
        for k in 0..2000 {
            let step = 1.7 * ((k as f64) * 0.37).sin() + if k < 1000 { 0.4 } else { -0.4 };
            theta = project(theta, step, lo, hi, band);
            assert!((lo..=hi).contains(&theta), "k {k}: {theta}");
        }
        for start in [lo, hi, lo + 0.1, hi - 0.1, 0.5] {
            for step in [-1e9, -1.0, -1e-3, 0.0, 1e-3, 1.0, 1e9] {
                let t = project(start, step, lo, hi, band);
                assert!((lo..=hi).contains(&t), "{start} + {step} -> {t}");
            }
        }
        // One-sided: θ ≥ 0.05 only.
        let mut d = 1.0;
        for _ in 0..1000 {
            d = project(d, -0.01, 0.05, f64::INFINITY, 0.005);
            assert!(d >= 0.05);
        }
        assert!(project(d, 5.0, 0.05, f64::INFINITY, 0.005) == d + 5.0, "no upper end");
    }

    #[test]
    fn projection_equals_the_unprojected_law_in_the_interior_and_inward() {
        let (lo, hi, band) = (-2.0, 3.0, 0.5);
        for theta in [-1.5, -1.0, 0.0, 2.0, 2.5] {
            for step in [-0.3, -1e-4, 0.0, 1e-4, 0.3] {
                if theta + step >= lo + band && theta + step <= hi - band {
                    assert_eq!(project(theta, step, lo, hi, band), theta + step, "{theta} + {step}");
                }
            }
        }
        // In the band, a step pointing inwards is untouched; outwards it is
        // scaled by 1 − f(θ): f = ½ halfway through the band.
        assert_eq!(project(2.75, -0.01, lo, hi, band), 2.74);
        assert!((project(2.75, 0.01, lo, hi, band) - (2.75 + 0.005)).abs() < 1e-15);
        assert!((project(-1.75, -0.01, lo, hi, band) - (-1.75 - 0.005)).abs() < 1e-15);
        // At the end itself, the outward step is removed whole.
        assert_eq!(project(hi, 0.2, lo, hi, band), hi);
    }

    #[test]
    fn projection_is_continuous_in_theta_where_the_clamp_is_not() {
        // The outward step shrinks smoothly to 0 across the band.
        let (lo, hi, band) = (-1.0, 1.0, 0.2);
        let step = 0.01;
        let mut last = f64::INFINITY;
        for k in 0..=100 {
            let theta = 0.8 + 0.2 * k as f64 / 100.0;
            let moved = project(theta, step, lo, hi, band) - theta;
            assert!(moved <= last + 1e-15 && moved >= 0.0, "θ {theta}: {moved}");
            last = moved;
        }
        assert_eq!(last, 0.0);
    }

    #[test]
    fn bounded_is_the_clamp_the_projection_or_nothing() {
        assert_eq!(bounded(Bound::Clamp, 0.9, 0.5, -1.0, 1.0, 0.1), 1.0);
        assert_eq!(bounded(Bound::Off, 0.9, 0.5, -1.0, 1.0, 0.1), 1.4);
        assert_eq!(bounded(Bound::Project, 0.9, 0.5, -1.0, 1.0, 0.1), project(0.9, 0.5, -1.0, 1.0, 0.1));
        assert_eq!(Bound::default(), Bound::Clamp);
    }

    #[test]
    fn saturation_rules_hold_what_they_say() {
        use SaturationRule::*;
        for (at_high, at_low) in [(false, false), (true, false), (false, true)] {
            for push in [-1.0, 0.0, 1.0] {
                assert!(!hold(Ignore, at_high, at_low, push));
                assert_eq!(hold(Freeze, at_high, at_low, push), at_high || at_low);
                let further = (at_high && push > 0.0) || (at_low && push < 0.0);
                assert_eq!(hold(Conditional, at_high, at_low, push), further);
            }
        }
        assert_eq!(SaturationRule::default(), Ignore);
    }

    #[test]
    fn the_normalized_step_is_bounded_for_any_regressor() {
        let (rate, eps, gamma_n) = (3.0, 0.7, 0.25);
        let bound = normalized_step_bound(rate, eps, gamma_n);
        let mut largest = 0.0f64;
        for k in 0..4000 {
            // Regressor sizes from 1e-6 to 1e6, the component at any share.
            let size = 10f64.powf(-6.0 + 12.0 * k as f64 / 4000.0);
            for share in [1.0, 0.5, 0.01] {
                let phi_i = size * share;
                let step = rate * eps * phi_i * normalization(gamma_n, size * size);
                assert!(step.abs() <= bound * (1.0 + 1e-12), "‖φ‖ {size}: {step} > {bound}");
                largest = largest.max(step.abs());
            }
        }
        // The bound is reached (at ‖φ‖ = 1/√γ_n): it is the supremum.
        assert!(largest > 0.999 * bound);
        // Unnormalized, the same steps grow without bound.
        assert!(rate * eps * 1e6 > 1e3 * bound);
        assert_eq!(normalization(0.0, 1e12), 1.0);
    }

    #[test]
    fn the_laws_run_in_f32() {
        let l = Leakage { sigma_per_s: 0.5f32, e_sigma: 0.0 };
        assert!(l.factor(1e-3, 0.0) < 1.0);
        assert_eq!(dead_zone(0.1f32, 0.2), 0.0);
        assert!(project(0.99f32, 1.0, -1.0, 1.0, 0.1) <= 1.0);
        assert_eq!(l.cast::<f64>().sigma_per_s, 0.5);
    }
}
