//! Calibration of a paper's unknowns on what the paper reports for its
//! *baseline*: approximate Bayesian computation by rejection
//! (docs/ledger.md#calibration).
//!
//! ```text
//! target t, value x_p    d_t = |ln(x / x_p)| / ln(band)   (x lost: ∞)
//! target t, lost (N/A)   d_t = 0 when ours is lost too, ∞ when ours holds
//! candidate distance     d = max_t d_t
//! accepted               d ≤ tolerance (a uniform kernel: every accepted weight is 1)
//! ESS                    (Σ w)² / Σ w²   (= the accepted count for the uniform kernel)
//! moved                  the two-sample Kolmogorov–Smirnov D of an unknown's accepted
//!                        values against the feasible candidates' exceeds
//!                        c(α) sqrt((n + m)/(n m)), c(0.05) = 1.358
//! ```
//!
//! **Why rejection, not sequential Monte Carlo.** Every candidate is a
//! paired draw of the prior the ledger makes anyway (the first ones are the
//! prior ledger's): rejection turns the same draws into independent samples
//! of the approximate posterior, each decided alone — a candidate's runs
//! stop as soon as its baseline misses a target — so the draws shard over a
//! cluster exactly as the prior ledger's do and a merge equals the unsharded
//! run. SMC would move a population through a sequence of shrinking
//! tolerances with perturbation kernels: every generation depends on the
//! previous one (no independent shards), and its importance weights make
//! the treatment claims weighted statistics. With acceptance rates of a few
//! per cent and a tolerance fixed by the paper's own resolution (the band),
//! rejection is affordable and exact for that tolerance.

use super::defs::TargetDef;
use super::stats::{interval, Interval};

/// The Kolmogorov–Smirnov coefficient c(α) at α = 0.05.
pub const KS_C_05: f64 = 1.358;

/// One target of one candidate.
#[derive(Debug, Clone, PartialEq)]
pub struct TargetOutcome {
    /// `STUDY/VARIANT:OBSERVABLE`.
    pub reference: String,
    /// The paper's value (`None`: the paper reports the level lost).
    pub paper: Option<f64>,
    /// Ours (`None`: lost, faulted, or not run).
    pub ours: Option<f64>,
    /// d_t (module docs).
    pub distance: f64,
}

/// d_t of target `t` for our value `ours` (module docs).
pub fn target_distance(t: &TargetDef, ours: Option<f64>, band: f64) -> f64 {
    match (t.lost, t.value, ours) {
        (true, _, None) => 0.0,
        (true, _, Some(_)) => f64::INFINITY,
        (false, Some(p), Some(x)) if x > 0.0 && x.is_finite() => (x / p).ln().abs() / band.ln(),
        _ => f64::INFINITY,
    }
}

/// The candidate's distance: the largest of its targets' (a NaN, a target
/// not run, does not count).
pub fn distance(outcomes: &[TargetOutcome]) -> f64 {
    outcomes.iter().map(|o| o.distance).fold(0.0, f64::max)
}

/// The accepted candidates: those whose distance is at most `tolerance`.
pub fn rejection(distances: &[f64], tolerance: f64) -> Vec<usize> {
    (0..distances.len()).filter(|&i| distances[i] <= tolerance).collect()
}

/// Kish's effective sample size of weights, (Σ w)² / Σ w².
pub fn ess(weights: &[f64]) -> f64 {
    let (s, s2) = weights.iter().fold((0.0, 0.0), |(a, b), w| (a + w, b + w * w));
    if s2 > 0.0 {
        s * s / s2
    } else {
        0.0
    }
}

/// The median and 90 % interval of `values` (none without values).
pub fn summary(values: &[f64]) -> Option<Interval> {
    interval(values)
}

/// The two-sample Kolmogorov–Smirnov statistic sup |F_a − F_b|.
pub fn ks_statistic(a: &[f64], b: &[f64]) -> f64 {
    if a.is_empty() || b.is_empty() {
        return 0.0;
    }
    let mut a: Vec<f64> = a.to_vec();
    let mut b: Vec<f64> = b.to_vec();
    a.sort_by(f64::total_cmp);
    b.sort_by(f64::total_cmp);
    let (mut i, mut j, mut d) = (0usize, 0usize, 0.0f64);
    while i < a.len() && j < b.len() {
        let x = a[i].min(b[j]);
        while i < a.len() && a[i] <= x {
            i += 1;
        }
        while j < b.len() && b[j] <= x {
            j += 1;
        }
        d = d.max((i as f64 / a.len() as f64 - j as f64 / b.len() as f64).abs());
    }
    d
}

/// The 5 % critical value of the two-sample KS statistic for sizes n, m.
pub fn ks_critical(n: usize, m: usize) -> f64 {
    if n == 0 || m == 0 {
        return f64::INFINITY;
    }
    let (n, m) = (n as f64, m as f64);
    KS_C_05 * ((n + m) / (n * m)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use neuroctl_sim::rng::Rng;

    fn target(value: Option<f64>, lost: bool) -> TargetDef {
        TargetDef { reference: "s/v:m".into(), value, lost }
    }

    #[test]
    fn a_value_target_is_the_log_distance_in_bands_and_a_lost_one_matches_only_a_loss() {
        let t = target(Some(0.01), false);
        assert_eq!(target_distance(&t, Some(0.01), 2.0), 0.0);
        assert!((target_distance(&t, Some(0.02), 2.0) - 1.0).abs() < 1e-12);
        assert!((target_distance(&t, Some(0.005), 2.0) - 1.0).abs() < 1e-12);
        assert!((target_distance(&t, Some(0.04), 2.0) - 2.0).abs() < 1e-12);
        assert_eq!(target_distance(&t, None, 2.0), f64::INFINITY);
        let lost = target(None, true);
        assert_eq!(target_distance(&lost, None, 2.0), 0.0);
        assert_eq!(target_distance(&lost, Some(0.001), 2.0), f64::INFINITY);
        let d = distance(&[
            TargetOutcome { reference: String::new(), paper: None, ours: None, distance: 0.3 },
            TargetOutcome { reference: String::new(), paper: None, ours: None, distance: 0.9 },
        ]);
        assert_eq!(d, 0.9);
        assert_eq!(rejection(&[0.2, 1.0, 1.0000001, f64::INFINITY, 0.0], 1.0), vec![0, 1, 4]);
        assert_eq!(ess(&[1.0; 7]), 7.0);
        assert!((ess(&[1.0, 0.0, 0.0, 1.0]) - 2.0).abs() < 1e-12);
    }

    /// ABC on a toy model with a known posterior. θ ~ N(0, 1); the
    /// observation is x = exp(θ + ε), ε ~ N(0, 1), and the paper reports
    /// x_p = e. In log space y = ln x ~ N(θ, 1) with y_p = 1, so the exact
    /// posterior is θ | y_p ~ N(1/2, 1/√2): median 0.5, 90 % interval
    /// 0.5 ∓ 1.645/√2 = [−0.663, 1.663]. Rejection with the ledger's target
    /// distance at a tolerance of 0.05 band (|y − 1| ≤ 0.035) must recover
    /// it: the exact median inside the ABC 90 % interval and each quantile
    /// within `TOY_TOLERANCE` (about four standard errors at ~600 accepted).
    #[test]
    fn rejection_abc_recovers_a_known_posterior() {
        const TOY_TOLERANCE: f64 = 0.15;
        let n = 40_000;
        let mut rng = Rng::new(5);
        let t = target(Some(std::f64::consts::E), false);
        let mut theta = Vec::with_capacity(n);
        let mut d = Vec::with_capacity(n);
        for _ in 0..n {
            let th = rng.normal();
            let x = (th + rng.normal()).exp();
            theta.push(th);
            d.push(target_distance(&t, Some(x), 2.0));
        }
        let accepted = rejection(&d, 0.05);
        assert!(accepted.len() > 300, "{}", accepted.len());
        let post: Vec<f64> = accepted.iter().map(|&i| theta[i]).collect();
        let s = summary(&post).unwrap();
        let half = 1.645 / 2f64.sqrt();
        assert!(s.p05 < 0.5 && 0.5 < s.p95, "{s:?}");
        for (got, want) in [(s.median, 0.5), (s.p05, 0.5 - half), (s.p95, 0.5 + half)] {
            assert!((got - want).abs() < TOY_TOLERANCE, "{s:?}");
        }
        // The prior is not the posterior: its median 0 lies 0.5 away, and
        // KS separates the accepted values from all the draws.
        let all = summary(&theta).unwrap();
        assert!(all.median.abs() < 0.05);
        assert!(ks_statistic(&post, &theta) > ks_critical(post.len(), theta.len()));
        // Accepting the far draws instead (the rule reversed) gives another
        // distribution: its median is far from 0.5.
        let far: Vec<f64> = (0..n).filter(|&i| d[i] > 0.05).map(|i| theta[i]).collect();
        assert!((summary(&far).unwrap().median - 0.5).abs() > 0.4);
    }

    #[test]
    fn ks_is_zero_for_one_sample_and_one_for_disjoint_ones() {
        let a = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(ks_statistic(&a, &a), 0.0);
        assert_eq!(ks_statistic(&a, &[10.0, 11.0]), 1.0);
        // F_a − F_b at x = 2: 2/4 − 0/2 … at 2.5: 0.5 − 0.5.
        assert!((ks_statistic(&a, &[2.5, 4.5]) - 0.5).abs() < 1e-12);
        assert!((ks_critical(100, 100) - 1.358 * 0.02f64.sqrt()).abs() < 1e-12);
        assert_eq!(ks_critical(0, 3), f64::INFINITY);
    }
}
