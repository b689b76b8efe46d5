//! Validation on held-out data: the fit %, residual whiteness and the
//! input–residual cross-correlation.
//!
//! ```text
//! fit %   = 100 (1 − ‖y − ŷ‖ / ‖y − mean(y)‖)           (MATLAB compare's NRMSE fit)
//! r_ε(τ)  = Σ_k ε(k) ε(k+τ) / Σ_k ε(k)²,   τ = 1 … M
//! r_uε(τ) = Σ_k ε(k) u(k−τ) / sqrt(Σ ε² Σ u²)  (u, ε minus their means), τ = −M … M
//! 99 % band: ±2.576 / sqrt(N)                         (white ε, independent of u)
//! ```
//!
//! **Under feedback** the input depends on past residuals, so r_uε(τ) at
//! τ ≤ 0 (the residual *before* the input) is expected outside the band in
//! closed-loop data and is reported but not tested; the test is on τ ≥ 1
//! (the residual after the input: a correct model leaves nothing of past
//! inputs in it, with or without feedback).

use serde::{Deserialize, Serialize};

/// The two-sided 99 % normal quantile.
pub const Z99: f64 = 2.575_829_303_548_901;
/// Lags of the correlation tests.
pub const MAX_LAG: usize = 25;

/// NRMSE fit (%) of `yhat` to `y` (100 is perfect, 0 is the mean, may be negative).
pub fn fit_percent(y: &[f64], yhat: &[f64]) -> f64 {
    let n = y.len().min(yhat.len());
    if n == 0 {
        return f64::NAN;
    }
    let mean = y[..n].iter().sum::<f64>() / n as f64;
    let err: f64 = y.iter().zip(yhat).map(|(a, b)| (a - b) * (a - b)).sum::<f64>().sqrt();
    let spread: f64 = y[..n].iter().map(|a| (a - mean) * (a - mean)).sum::<f64>().sqrt();
    100.0 * (1.0 - err / spread)
}

/// A correlation test: the values at each lag and the band.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CorrelationTest {
    /// The lags.
    pub lags: Vec<i64>,
    /// The normalized correlation at each lag.
    pub values: Vec<f64>,
    /// The 99 % band half-width.
    pub band: f64,
    /// Lags tested (whiteness: all; cross-correlation: τ ≥ 1).
    pub tested_from_lag: i64,
    /// How many tested lags fall outside the band.
    pub outside: usize,
    /// How many lags were tested.
    pub tested: usize,
    /// At most 1 % of the tested lags outside, rounded up (the band's own
    /// false-alarm rate): the test passes.
    pub pass: bool,
}

fn verdict(lags: &[i64], values: &[f64], band: f64, from: i64) -> (usize, usize, bool) {
    let tested: Vec<f64> = lags.iter().zip(values).filter(|(l, _)| **l >= from).map(|(_, v)| *v).collect();
    let outside = tested.iter().filter(|v| v.abs() > band || !v.is_finite()).count();
    let allowed = (tested.len() as f64 * 0.01).ceil() as usize;
    (outside, tested.len(), outside <= allowed)
}

fn centred(x: &[f64]) -> Vec<f64> {
    let m = x.iter().sum::<f64>() / x.len().max(1) as f64;
    x.iter().map(|v| v - m).collect()
}

/// The residual autocorrelation test (lags 1 … `max_lag`).
pub fn whiteness(e: &[f64], max_lag: usize) -> CorrelationTest {
    let e = centred(e);
    let n = e.len();
    let r0: f64 = e.iter().map(|v| v * v).sum();
    let m = max_lag.min(n.saturating_sub(1));
    let lags: Vec<i64> = (1..=m as i64).collect();
    let values: Vec<f64> =
        lags.iter().map(|&t| (0..n - t as usize).map(|k| e[k] * e[k + t as usize]).sum::<f64>() / r0).collect();
    let band = Z99 / (n as f64).sqrt();
    let (outside, tested, pass) = verdict(&lags, &values, band, 1);
    CorrelationTest { lags, values, band, tested_from_lag: 1, outside, tested, pass }
}

/// The input–residual cross-correlation test (lags −`max_lag` … `max_lag`,
/// tested from lag 1: module docs).
pub fn cross_correlation(u: &[f64], e: &[f64], max_lag: usize) -> CorrelationTest {
    let (u, e) = (centred(u), centred(e));
    let n = e.len().min(u.len());
    let norm = (e.iter().map(|v| v * v).sum::<f64>() * u.iter().map(|v| v * v).sum::<f64>()).sqrt();
    let m = max_lag.min(n.saturating_sub(1)) as i64;
    let lags: Vec<i64> = (-m..=m).collect();
    let values: Vec<f64> = lags
        .iter()
        .map(|&t| {
            let mut acc = 0.0;
            for k in 0..n as i64 {
                let j = k - t;
                if j >= 0 && j < n as i64 {
                    acc += e[k as usize] * u[j as usize];
                }
            }
            if norm > 0.0 {
                acc / norm
            } else {
                0.0
            }
        })
        .collect();
    let band = Z99 / (n as f64).sqrt();
    let (outside, tested, pass) = verdict(&lags, &values, band, 1);
    CorrelationTest { lags, values, band, tested_from_lag: 1, outside, tested, pass }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg_noise(n: usize, seed: u64) -> Vec<f64> {
        // Sum of 12 uniforms − 6 from splitmix64: near-Gaussian white noise,
        // deterministic, independent streams per seed.
        let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0xD1B5_4A32_D192_ED03;
        let mut next = move || {
            s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = s;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        };
        (0..n).map(|_| (0..12).map(|_| next()).sum::<f64>() - 6.0).collect()
    }

    #[test]
    fn fit_percent_is_100_for_a_perfect_model_and_0_for_the_mean() {
        let y: Vec<f64> = (0..100).map(|k| (k as f64 * 0.1).sin()).collect();
        assert!((fit_percent(&y, &y) - 100.0).abs() < 1e-12);
        let mean = y.iter().sum::<f64>() / 100.0;
        assert!(fit_percent(&y, &vec![mean; 100]).abs() < 1e-12);
        // Half the spread as error: 50 %.
        let yh: Vec<f64> = y.iter().map(|v| mean + 0.5 * (v - mean)).collect();
        assert!((fit_percent(&y, &yh) - 50.0).abs() < 1e-9);
    }

    #[test]
    fn white_noise_passes_the_whiteness_test_and_a_filtered_one_fails() {
        let e = lcg_noise(4000, 3);
        let w = whiteness(&e, MAX_LAG);
        assert!(w.pass, "{w:?}");
        let mut f = e.clone();
        for k in 1..f.len() {
            f[k] += 0.6 * f[k - 1];
        }
        let w = whiteness(&f, MAX_LAG);
        assert!(!w.pass && (w.values[0] - 0.6).abs() < 0.05, "{:?}", &w.values[..3]);
    }

    #[test]
    fn a_residual_that_follows_past_input_fails_and_one_before_it_is_not_tested() {
        let u = lcg_noise(4000, 5);
        let noise = lcg_noise(4000, 9);
        // ε(k) = 0.3 u(k−2) + noise: correlated at lag +2.
        let e: Vec<f64> = (0..4000).map(|k| noise[k] + if k >= 2 { 0.3 * u[k - 2] } else { 0.0 }).collect();
        let c = cross_correlation(&u, &e, MAX_LAG);
        assert!(!c.pass);
        let at2 = c.values[c.lags.iter().position(|l| *l == 2).unwrap()];
        assert!(at2 > 0.2, "{at2}");
        // ε(k) = 0.3 u(k+2) + noise (feedback: the input follows the residual): not tested.
        let e: Vec<f64> = (0..4000).map(|k| noise[k] + if k + 2 < 4000 { 0.3 * u[k + 2] } else { 0.0 }).collect();
        let c = cross_correlation(&u, &e, MAX_LAG);
        let tested_max =
            c.values.iter().zip(&c.lags).filter(|(_, l)| **l >= 1).map(|(v, _)| v.abs()).fold(0.0, f64::max);
        assert!(tested_max < 1.5 * c.band, "{c:?}");
        let at_m2 = c.values[c.lags.iter().position(|l| *l == -2).unwrap()];
        assert!(at_m2 > 0.2 && at_m2 > c.band);
    }
}
