//! First-order low-pass filter by the bilinear (Tustin) transform — paper B
//! eqs. (36)–(41), docs/paper-b-maglev.md#controller.
//!
//! ```text
//! L(s) = p / (s + p)                                        (36)
//! s ≈ (2/T)(z − 1)/(z + 1)                                  (38)
//! R(k) = [pT (S(k) + S(k−1)) − (pT − 2) R(k−1)] / (pT + 2)  (41)
//! ```
//!
//! with `pT = 2π f_c T` as in the paper. The bilinear transform warps
//! frequency (eq. 39: the analog ω maps to the digital `(2/T) tan(ωT/2)`), so
//! the paper's filter has its −3 dB point slightly below `f_c`. With
//! `prewarp = true`, `pT = 2 tan(π f_c T)` and the digital gain at `f_c` is
//! exactly 1/√2.
//!
//! The DC gain is exactly 1 either way: at z = 1, `2pT / (2pT) = 1`.
//!
//! ```
//! use neuroctl_core::filter::{LowPass, LowPassParams};
//!
//! // A 10 Hz low-pass at 1 kHz: its step response reaches 1 − e^{−1} after
//! // about one time constant 1/(2π·10 Hz) ≈ 15.9 ms.
//! let p = LowPassParams { cutoff_hz: 10.0, dt_s: 1e-3, prewarp: true };
//! p.validate().unwrap();
//! let mut lp = LowPass::new(&p);
//! let mut y = 0.0;
//! for _ in 0..16 {
//!     y = lp.update(1.0);
//! }
//! assert!((y - (1.0 - (-1.0f64).exp())).abs() < 0.02);
//! ```

use crate::params::{check_range, ParamError};
use crate::Real;

/// Parameters of [`LowPass`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LowPassParams<R> {
    /// Cutoff frequency f_c (Hz), eq. (41). Must be in (0, Nyquist).
    pub cutoff_hz: R,
    /// Sample period T (s).
    pub dt_s: R,
    /// Pre-warp the cutoff so the digital −3 dB point is exactly `cutoff_hz`.
    /// The paper does not (false).
    pub prewarp: bool,
}

impl<R: Real> Default for LowPassParams<R> {
    /// Paper B's output filter: 200 Hz *(est.)* at T = 1 ms, not pre-warped.
    fn default() -> Self {
        Self { cutoff_hz: R::from_f64(200.0), dt_s: R::from_f64(1e-3), prewarp: false }
    }
}

impl<R: Real> LowPassParams<R> {
    /// Checks `0 < f_c < 1/(2T)` and `T > 0`.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_range("dt_s", self.dt_s, R::EPSILON, R::from_f64(1e3))?;
        let nyquist = R::HALF / self.dt_s;
        check_range("cutoff_hz", self.cutoff_hz, R::EPSILON, nyquist)?;
        if self.cutoff_hz >= nyquist {
            return Err(ParamError::OutOfRange("cutoff_hz"));
        }
        Ok(())
    }

    /// The product pT of eq. (41), pre-warped if asked.
    pub fn pt(&self) -> R {
        let x = R::PI * self.cutoff_hz * self.dt_s;
        if self.prewarp {
            R::TWO * x.tan()
        } else {
            R::TWO * x
        }
    }
}

/// The longest impulse response [`LowPassParams::impulse_norms`] sums (samples).
pub const IMPULSE_NORMS_MAX_SAMPLES: usize = 1_000_000;

impl<R: Real> LowPassParams<R> {
    /// ‖h‖₁ and ‖h‖₂ of the filter's impulse response (the inputs of the
    /// dead-zone rule, [`crate::control::robust::dead_zone_width`]), by
    /// running the filter on an impulse until the tail is below 10⁻¹² of
    /// the first sample (at most [`IMPULSE_NORMS_MAX_SAMPLES`]). For eq.
    /// (41), h_0 = b, h_k = b (1 − a)(−a)^(k−1): ‖h‖₁ = 1 when the pole −a
    /// is ≥ 0 (pT ≤ 2: f_c ≤ 1/(πT) unwarped, 318 Hz at 1 kHz) and
    /// ‖h‖₂² = 2b²/(1 + a). Needs `validate()` to pass.
    pub fn impulse_norms(&self) -> crate::control::robust::ErrorGains<R> {
        let mut f = LowPass::new(self);
        let (mut l1, mut l2_sq, mut first) = (R::ZERO, R::ZERO, R::ZERO);
        let tiny = R::from_f64(1e-12);
        for k in 0..IMPULSE_NORMS_MAX_SAMPLES {
            let h = f.update(if k == 0 { R::ONE } else { R::ZERO });
            if k == 0 {
                first = h.abs();
            } else if h.abs() <= tiny * first {
                break;
            }
            l1 += h.abs();
            l2_sq += h.sq();
        }
        crate::control::robust::ErrorGains { l1, l2: l2_sq.sqrt() }
    }
}

/// The discrete low-pass filter of eq. (41).
#[derive(Debug, Clone, Copy)]
pub struct LowPass<R> {
    b: R,
    a: R,
    s_prev: R,
    r_prev: R,
}

impl<R: Real> LowPass<R> {
    /// A filter at rest at 0. Call `validate` on the parameters first.
    pub fn new(p: &LowPassParams<R>) -> Self {
        let pt = p.pt();
        Self { b: pt / (pt + R::TWO), a: (pt - R::TWO) / (pt + R::TWO), s_prev: R::ZERO, r_prev: R::ZERO }
    }

    /// Resets to the steady state at input = output = `value`.
    pub fn reset(&mut self, value: R) {
        self.s_prev = value;
        self.r_prev = value;
    }

    /// The last output R(k−1).
    pub fn output(&self) -> R {
        self.r_prev
    }

    /// Filters one sample: returns R(k). A non-finite input is rejected: the
    /// state is left unchanged and the previous output is returned.
    #[inline]
    pub fn update(&mut self, s: R) -> R {
        let r = self.b * (s + self.s_prev) - self.a * self.r_prev;
        if !(s.is_finite() && r.is_finite()) {
            return self.r_prev;
        }
        self.s_prev = s;
        self.r_prev = r;
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GAIN_TOLERANCE: f64 = 2e-3;

    /// Measures the steady-state amplitude gain of the filter at `f_hz`: runs
    /// a sine through it and projects the output of the last whole periods
    /// onto sin and cos (a least-squares fit, exact for a sinusoid).
    fn measured_gain(p: &LowPassParams<f64>, f_hz: f64) -> f64 {
        let mut lp = LowPass::new(p);
        let per_period = 1.0 / (f_hz * p.dt_s);
        let periods = 400.0;
        let n = (periods * per_period).round() as usize;
        let w = 2.0 * core::f64::consts::PI * f_hz;
        let (mut s, mut c, mut m) = (0.0, 0.0, 0usize);
        for k in 0..n {
            let t = k as f64 * p.dt_s;
            let y = lp.update((w * t).sin());
            if k >= n / 2 {
                s += y * (w * t).sin();
                c += y * (w * t).cos();
                m += 1;
            }
        }
        2.0 * (s * s + c * c).sqrt() / m as f64
    }

    fn params(prewarp: bool) -> LowPassParams<f64> {
        LowPassParams { cutoff_hz: 200.0, dt_s: 1e-4, prewarp }
    }

    #[test]
    fn low_pass_has_unit_dc_gain() {
        for prewarp in [false, true] {
            let mut lp = LowPass::new(&params(prewarp));
            let mut y = 0.0;
            for _ in 0..10_000 {
                y = lp.update(3.25);
            }
            approx::assert_relative_eq!(y, 3.25, max_relative = 1e-12);
        }
    }

    #[test]
    fn prewarped_low_pass_is_minus_3db_at_the_cutoff() {
        let g = measured_gain(&params(true), 200.0);
        assert!((g - core::f64::consts::FRAC_1_SQRT_2).abs() < GAIN_TOLERANCE, "gain {g}");
    }

    #[test]
    fn paper_low_pass_gain_at_cutoff_follows_the_bilinear_warping() {
        // Eq. (39): the digital frequency ω appears to the analog prototype as
        // (2/T) tan(ωT/2), so |L| = pT / sqrt(pT² + (2 tan(ωT/2))²).
        let p = LowPassParams { cutoff_hz: 200.0, dt_s: 1e-3, prewarp: false };
        // pT = 2π f_c T (eq. 41), from the parameters, not from `p.pt()`.
        let pt = 2.0 * core::f64::consts::PI * p.cutoff_hz * p.dt_s;
        let w = 2.0 * core::f64::consts::PI * 200.0;
        let tw = 2.0 * (w * p.dt_s / 2.0).tan();
        let predicted = pt / (pt * pt + tw * tw).sqrt();
        let g = measured_gain(&p, 200.0);
        assert!((g - predicted).abs() < GAIN_TOLERANCE, "{g} vs {predicted}");
        assert!(predicted < core::f64::consts::FRAC_1_SQRT_2);
    }

    #[test]
    fn low_pass_rejects_non_finite_input_without_corrupting_state() {
        let mut lp = LowPass::new(&params(false));
        lp.reset(1.0);
        assert_eq!(lp.update(f64::NAN), 1.0);
        assert_eq!(lp.update(f64::INFINITY), 1.0);
        approx::assert_relative_eq!(lp.update(1.0), 1.0);
    }

    #[test]
    fn low_pass_validation_rejects_cutoff_at_or_above_nyquist() {
        let mut p = params(false);
        p.cutoff_hz = 5000.0;
        assert!(p.validate().is_err());
        p.cutoff_hz = f64::NAN;
        assert!(p.validate().is_err());
        p.cutoff_hz = 100.0;
        assert!(p.validate().is_ok());
    }

    /// Steady-state amplitude gain at `f_hz` by a least-squares fit of
    /// a·sin + b·cos to the second half of the response: exact for a
    /// sinusoid whatever the number of samples per period.
    fn fitted_gain(p: &LowPassParams<f64>, f_hz: f64, n: usize) -> f64 {
        let mut lp = LowPass::new(p);
        let w = 2.0 * core::f64::consts::PI * f_hz;
        let (mut ss, mut sc, mut cc, mut ys, mut yc) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for k in 0..n {
            let t = k as f64 * p.dt_s;
            let (sn, cs) = ((w * t).sin(), (w * t).cos());
            let y = lp.update(sn);
            if k >= n / 2 {
                ss += sn * sn;
                sc += sn * cs;
                cc += cs * cs;
                ys += y * sn;
                yc += y * cs;
            }
        }
        let det = ss * cc - sc * sc;
        let a = (ys * cc - yc * sc) / det;
        let b = (yc * ss - ys * sc) / det;
        (a * a + b * b).sqrt()
    }

    /// |H(e^{jωT})| of the bilinear image of p/(s + p), from first
    /// principles: s → (2/T)(z − 1)/(z + 1) maps z = e^{jωT} to
    /// s = j(2/T) tan(ωT/2), so |H| = p / |p + j(2/T) tan(ωT/2)|.
    fn bilinear_gain(p_rad_s: f64, dt_s: f64, f_hz: f64) -> f64 {
        let w_analog = 2.0 / dt_s * (core::f64::consts::PI * f_hz * dt_s).tan();
        p_rad_s / (p_rad_s * p_rad_s + w_analog * w_analog).sqrt()
    }

    /// Length of the sine runs (samples).
    const SINE_RUN: usize = 20_000;

    #[test]
    fn paper_filter_is_minus_3db_where_the_bilinear_map_puts_its_analog_pole() {
        // Not pre-warped: the analog pole p = 2π f_c lands at the digital
        // frequency where (2/T) tan(ωT/2) = p, i.e.
        // f_−3dB = atan(π f_c T) / (π T), below f_c.
        for (fc, dt) in [(200.0, 1e-3), (300.0, 1e-3), (100.0, 1e-3), (200.0, 1e-4)] {
            let p = LowPassParams { cutoff_hz: fc, dt_s: dt, prewarp: false };
            let pole = 2.0 * core::f64::consts::PI * fc;
            let f3 = (core::f64::consts::PI * fc * dt).atan() / (core::f64::consts::PI * dt);
            assert!(f3 < fc);
            let g3 = fitted_gain(&p, f3, SINE_RUN);
            assert!(
                (g3 - core::f64::consts::FRAC_1_SQRT_2).abs() < GAIN_TOLERANCE,
                "{fc} Hz at {dt} s: |H(f_3dB)| {g3}"
            );
            // And the whole curve follows the bilinear image of p/(s + p).
            for f in [0.1 * fc, 0.5 * fc, fc, 1.5 * fc.min(0.3 / dt)] {
                let g = fitted_gain(&p, f, SINE_RUN);
                let want = bilinear_gain(pole, dt, f);
                assert!((g - want).abs() < GAIN_TOLERANCE, "{fc} Hz at {dt} s, {f} Hz: {g} vs {want}");
            }
        }
    }

    #[test]
    fn prewarped_filter_places_the_analog_pole_at_the_warped_cutoff() {
        // Pre-warped: the analog pole is p = (2/T) tan(π f_c T), so the
        // digital −3 dB point is f_c itself and the curve is that pole's image.
        let (fc, dt) = (300.0, 1e-3);
        let p = LowPassParams { cutoff_hz: fc, dt_s: dt, prewarp: true };
        let pole = 2.0 / dt * (core::f64::consts::PI * fc * dt).tan();
        for f in [30.0, 150.0, 300.0, 420.0] {
            let g = fitted_gain(&p, f, SINE_RUN);
            assert!((g - bilinear_gain(pole, dt, f)).abs() < GAIN_TOLERANCE, "{f} Hz: {g}");
        }
    }

    #[test]
    fn output_is_the_last_accepted_sample_and_overflow_is_rejected() {
        let mut lp = LowPass::new(&params(false));
        assert_eq!(lp.output(), 0.0);
        let y = lp.update(2.0);
        assert_eq!(lp.output(), y);
        lp.reset(-1.5);
        assert_eq!(lp.output(), -1.5);
        // A finite input whose output overflows is rejected like a NaN.
        let mut lp = LowPass::new(&params(false));
        let y = lp.update(f64::MAX);
        assert!(y.is_finite());
        assert_eq!(lp.update(f64::MAX), y, "S(k) + S(k−1) overflows: rejected");
        assert_eq!(lp.output(), y);
    }

    #[test]
    fn impulse_norms_are_the_closed_forms_of_eq_41() {
        // h_0 = b, h_k = b(1 − a)(−a)^(k−1): ‖h‖₁ = DC gain = 1 for a pole
        // ≥ 0, ‖h‖₂² = 2b²/(1 + a); above pT = 2 (318 Hz at 1 kHz) the pole
        // is negative, h alternates and ‖h‖₁ > 1.
        for (hz, prewarp) in [(300.0, false), (200.0, true), (10.0, false)] {
            let p = LowPassParams { cutoff_hz: hz, dt_s: 1e-3, prewarp };
            let pt = p.pt();
            let (b, a) = (pt / (pt + 2.0), (pt - 2.0) / (pt + 2.0));
            let g = p.impulse_norms();
            assert!((g.l1 - 1.0).abs() < 1e-9, "{hz} Hz: ‖h‖₁ {}", g.l1);
            assert!((g.l2 - (2.0 * b * b / (1.0 + a)).sqrt()).abs() < 1e-9, "{hz} Hz: ‖h‖₂ {}", g.l2);
        }
        let fast = LowPassParams { cutoff_hz: 400.0, dt_s: 1e-3, prewarp: false };
        assert!(fast.impulse_norms().l1 > 1.0 + 1e-3);
    }
}
