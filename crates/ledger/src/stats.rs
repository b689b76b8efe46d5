//! The ledger's statistics: intervals over draws, the verdict rule, and the
//! partial rank correlation coefficient (PRCC) that names what decides a
//! claim.
//!
//! ```text
//! interval:  [p05, p95] of the statistic over the draws (type-7 quantiles)
//! verdict:   holds   the interval lies on the paper's side of the threshold
//!            fails   it lies on the other side (the threshold included)
//!            depends otherwise (the ledger refines this rule: ledger.rs)
//! PRCC_j:    corr( R(y) − R̂(y | R(x_¬j)),  R(x_j) − R̂(x_j | R(x_¬j)) )
//! ```
//!
//! R(·) are average ranks (ties share their mean rank); R̂(· | ·) is the
//! least-squares fit on an intercept and the other inputs' ranks
//! (modified Gram–Schmidt). The significance of an effect: Fisher's
//! z = atanh(PRCC) · sqrt(n − k − 3) with k the other inputs, |z| > 1.96.

use serde::{Deserialize, Serialize};

/// The z beyond which an effect is significant (two-sided 5 %).
pub const SIGNIFICANCE_Z: f64 = 1.96;

/// A claim's test: the region of the statistic that is the paper's side.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Test {
    /// statistic > t.
    Greater(f64),
    /// statistic < t.
    Less(f64),
    /// lo ≤ statistic ≤ hi.
    Between(f64, f64),
}

/// The verdict of a claim (docs/ledger.md#verdicts).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Verdict {
    /// The interval lies on the paper's side.
    Holds,
    /// The interval lies on the other side.
    Fails,
    /// The interval lies inside the claim's equivalence band.
    NoDifference,
    /// Nothing to judge: both sides lost or faulted in more than half of
    /// the feasible draws, no draw, or an interval that straddles the
    /// threshold with no unknown that decides it.
    Untestable,
    /// The interval straddles the threshold and a named unknown decides it
    /// (ranges where the claim holds and where it fails).
    Depends,
}

impl Verdict {
    /// `holds`, `fails`, `no-difference`, `untestable`, `depends`.
    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::Holds => "holds",
            Verdict::Fails => "fails",
            Verdict::NoDifference => "no-difference",
            Verdict::Untestable => "untestable",
            Verdict::Depends => "depends",
        }
    }

    /// Every verdict, in this order.
    pub const ALL: [Verdict; 5] =
        [Verdict::Holds, Verdict::Fails, Verdict::NoDifference, Verdict::Untestable, Verdict::Depends];
}

/// How the paper's value compares with our interval.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Effect {
    /// The paper's value lies inside our 90 % interval.
    Consistent,
    /// Our interval lies below the paper's value.
    Smaller,
    /// Our interval lies above the paper's value.
    Larger,
    /// No paper value, or nothing judged.
    None,
}

impl Effect {
    /// `consistent`, `smaller`, `larger`, `none`.
    pub fn as_str(self) -> &'static str {
        match self {
            Effect::Consistent => "consistent",
            Effect::Smaller => "smaller",
            Effect::Larger => "larger",
            Effect::None => "none",
        }
    }

    /// The effect of paper value `paper` against the interval [p05, p95].
    pub fn of(paper: Option<f64>, p05: f64, p95: f64) -> Self {
        match paper {
            Some(v) if v < p05 => Effect::Larger,
            Some(v) if v > p95 => Effect::Smaller,
            Some(v) if v.is_finite() => Effect::Consistent,
            _ => Effect::None,
        }
    }
}

impl Test {
    /// The verdict rule on the interval [p05, p95] (see the module docs).
    pub fn verdict(&self, p05: f64, p95: f64) -> Verdict {
        match *self {
            Test::Greater(t) if p05 > t => Verdict::Holds,
            Test::Greater(t) if p95 <= t => Verdict::Fails,
            Test::Less(t) if p95 < t => Verdict::Holds,
            Test::Less(t) if p05 >= t => Verdict::Fails,
            Test::Between(lo, hi) if lo <= p05 && p95 <= hi => Verdict::Holds,
            Test::Between(lo, hi) if p95 < lo || p05 > hi => Verdict::Fails,
            _ => Verdict::Depends,
        }
    }

    /// True when the value is on the paper's side.
    pub fn passes(&self, x: f64) -> bool {
        match *self {
            Test::Greater(t) => x > t,
            Test::Less(t) => x < t,
            Test::Between(lo, hi) => lo <= x && x <= hi,
        }
    }

    /// As text, e.g. `> 1`.
    pub fn describe(&self) -> String {
        match self {
            Test::Greater(t) => format!("> {t}"),
            Test::Less(t) => format!("< {t}"),
            Test::Between(lo, hi) => format!("in [{lo}, {hi}]"),
        }
    }
}

/// Quantile q of sorted values (type 7, linear interpolation), with ±∞
/// allowed: an interpolation towards an infinite neighbour is that infinity
/// unless the weight on it is zero.
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    let h = (sorted.len() - 1) as f64 * q;
    let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
    let (a, b) = (sorted[lo], sorted[hi]);
    let w = h - lo as f64;
    if w == 0.0 || a == b {
        a
    } else if !a.is_finite() || !b.is_finite() {
        if w == 1.0 || b == f64::INFINITY {
            b
        } else {
            a
        }
    } else {
        a + w * (b - a)
    }
}

/// The statistic's median and 90 % interval over `n` draws.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    /// Median.
    pub median: f64,
    /// 5th percentile.
    pub p05: f64,
    /// 95th percentile.
    pub p95: f64,
    /// Draws.
    pub n: usize,
}

/// The interval of the values that are not NaN; `None` when there are none.
pub fn interval(values: &[f64]) -> Option<Interval> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| !x.is_nan()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    Some(Interval { median: quantile(&v, 0.5), p05: quantile(&v, 0.05), p95: quantile(&v, 0.95), n: v.len() })
}

/// Average ranks, 1-based (ties get the mean of their ranks).
pub fn ranks(v: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..v.len()).collect();
    idx.sort_by(|&a, &b| v[a].total_cmp(&v[b]).then(a.cmp(&b)));
    let mut r = vec![0.0; v.len()];
    let mut i = 0;
    while i < idx.len() {
        let mut j = i;
        while j + 1 < idx.len() && v[idx[j + 1]] == v[idx[i]] {
            j += 1;
        }
        let mean = (i + j) as f64 / 2.0 + 1.0;
        for &k in &idx[i..=j] {
            r[k] = mean;
        }
        i = j + 1;
    }
    r
}

/// Relative norm below which a column counts as linearly dependent.
const DEPENDENT_COLUMN: f64 = 1e-10;

/// `y` minus its least-squares fit on an intercept and `cols` (modified
/// Gram–Schmidt with one re-orthogonalization; dependent columns dropped).
pub fn residualize(y: &[f64], cols: &[&[f64]]) -> Vec<f64> {
    let n = y.len();
    let mut basis: Vec<Vec<f64>> = Vec::new();
    let one = vec![1.0 / (n as f64).sqrt(); n];
    basis.push(one);
    for c in cols {
        let mut v = c.to_vec();
        let norm0 = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        for _ in 0..2 {
            for b in &basis {
                let d: f64 = v.iter().zip(b).map(|(a, b)| a * b).sum();
                v.iter_mut().zip(b).for_each(|(a, b)| *a -= d * b);
            }
        }
        let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        if norm > DEPENDENT_COLUMN * norm0.max(1.0) {
            v.iter_mut().for_each(|a| *a /= norm);
            basis.push(v);
        }
    }
    let mut r = y.to_vec();
    for _ in 0..2 {
        for b in &basis {
            let d: f64 = r.iter().zip(b).map(|(a, b)| a * b).sum();
            r.iter_mut().zip(b).for_each(|(a, b)| *a -= d * b);
        }
    }
    r
}

/// Pearson correlation; `None` when either side has no spread.
pub fn pearson(a: &[f64], b: &[f64]) -> Option<f64> {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma) * (x - ma);
        sbb += (y - mb) * (y - mb);
    }
    let scale = (saa * sbb).sqrt();
    if scale <= f64::EPSILON * n * n || !scale.is_finite() {
        return None;
    }
    Some((sab / scale).clamp(-1.0, 1.0))
}

/// The PRCC of `output` with each of `inputs` (columns over the same
/// draws); `None` for an input without spread or when there are too few draws.
pub fn prcc(inputs: &[Vec<f64>], output: &[f64]) -> Vec<Option<f64>> {
    let n = output.len();
    let k = inputs.len();
    if n < 3 {
        return vec![None; k];
    }
    let rx: Vec<Vec<f64>> = inputs.iter().map(|c| ranks(c)).collect();
    let ry = ranks(output);
    (0..k)
        .map(|j| {
            let others: Vec<&[f64]> = (0..k).filter(|&i| i != j).map(|i| rx[i].as_slice()).collect();
            let ex = residualize(&rx[j], &others);
            let ey = residualize(&ry, &others);
            pearson(&ex, &ey)
        })
        .collect()
}

/// True when a PRCC `r` over `n` draws with `k` other inputs is significant.
pub fn significant(r: f64, n: usize, k: usize) -> bool {
    let dof = n as f64 - k as f64 - 3.0;
    if dof <= 0.0 || !r.is_finite() {
        return false;
    }
    let z = r.clamp(-0.999_999, 0.999_999).atanh() * dof.sqrt();
    z.abs() > SIGNIFICANCE_Z
}

/// One bin of draws by an unknown's value.
#[derive(Debug, Clone, PartialEq)]
pub struct Bin {
    /// The unknown's smallest value in the bin.
    pub lo: f64,
    /// Its largest value in the bin.
    pub hi: f64,
    /// The statistic over the bin's draws.
    pub interval: Interval,
    /// The verdict rule on the bin's interval.
    pub verdict: Verdict,
}

/// Draws per bin at least.
pub const MIN_PER_BIN: usize = 8;
/// At most this many bins.
pub const MAX_BINS: usize = 5;

/// The draws binned by `u` (equal-count quantile bins, or one bin per value
/// when `u` takes at most [`MAX_BINS`] values), with the verdict rule applied
/// to each bin's interval of `stat`.
pub fn bins(u: &[f64], stat: &[f64], test: &Test) -> Vec<Bin> {
    let mut idx: Vec<usize> = (0..u.len()).filter(|&i| !stat[i].is_nan()).collect();
    idx.sort_by(|&a, &b| u[a].total_cmp(&u[b]).then(a.cmp(&b)));
    let mut distinct: Vec<f64> = idx.iter().map(|&i| u[i]).collect();
    distinct.dedup();
    let groups: Vec<Vec<usize>> = if distinct.len() <= MAX_BINS {
        distinct.iter().map(|d| idx.iter().copied().filter(|&i| u[i] == *d).collect()).collect()
    } else {
        let nb = (idx.len() / MIN_PER_BIN).min(MAX_BINS);
        if nb < 2 {
            return Vec::new();
        }
        (0..nb).map(|b| idx[b * idx.len() / nb..(b + 1) * idx.len() / nb].to_vec()).collect()
    };
    groups
        .into_iter()
        .filter(|g| !g.is_empty())
        .filter_map(|g| {
            let vals: Vec<f64> = g.iter().map(|&i| stat[i]).collect();
            let iv = interval(&vals)?;
            Some(Bin {
                lo: u[g[0]],
                hi: u[*g.last().expect("non-empty")],
                verdict: test.verdict(iv.p05, iv.p95),
                interval: iv,
            })
        })
        .collect()
}

/// The ranges `[lo, hi]` of consecutive bins with verdict `v`.
pub fn ranges(bins: &[Bin], v: Verdict) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::new();
    let mut prev = false;
    for b in bins {
        let this = b.verdict == v;
        match (this, prev, out.last_mut()) {
            (true, true, Some(last)) => last.1 = b.hi,
            (true, _, _) => out.push((b.lo, b.hi)),
            _ => {}
        }
        prev = this;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use neuroctl_sim::rng::Rng;

    /// |PRCC| above which an effect counts as strong (the two dominant
    /// monotone inputs below explain most of the output's rank variance).
    const STRONG: f64 = 0.8;
    /// |PRCC| of an input with no effect, at 600 draws (≈ 4 standard errors).
    const NULL_BOUND: f64 = 0.16;

    #[test]
    fn the_verdict_rule_on_constructed_intervals() {
        let gt = Test::Greater(1.0);
        assert_eq!(gt.verdict(1.2, 3.0), Verdict::Holds);
        assert_eq!(gt.verdict(0.5, 0.9), Verdict::Fails);
        assert_eq!(gt.verdict(0.8, 1.5), Verdict::Depends);
        // The threshold belongs to "not the claim": [1, 1] fails a "> 1" claim
        // (both controllers lose the level: neither is better) …
        assert_eq!(gt.verdict(1.0, 1.0), Verdict::Fails);
        // … and an interval touching it from the paper's side depends.
        assert_eq!(gt.verdict(1.0, 2.0), Verdict::Depends);
        assert_eq!(gt.verdict(1.5, f64::INFINITY), Verdict::Holds);
        let lt = Test::Less(1.0);
        assert_eq!(lt.verdict(0.2, 0.9), Verdict::Holds);
        assert_eq!(lt.verdict(1.0, 4.0), Verdict::Fails);
        assert_eq!(lt.verdict(0.9, 1.1), Verdict::Depends);
        let band = Test::Between(0.5, 2.0);
        assert_eq!(band.verdict(0.6, 1.9), Verdict::Holds);
        assert_eq!(band.verdict(2.1, 5.0), Verdict::Fails);
        assert_eq!(band.verdict(0.1, 0.4), Verdict::Fails);
        assert_eq!(band.verdict(0.1, 5.0), Verdict::Depends);
        assert!(gt.passes(1.01) && !gt.passes(1.0) && band.passes(2.0));
    }

    #[test]
    fn the_threshold_is_the_other_side_for_one_sided_tests_and_inside_a_band() {
        // "< 1": an interval reaching 1 from below depends, [1, 1] fails.
        let lt = Test::Less(1.0);
        assert_eq!(lt.verdict(0.5, 1.0), Verdict::Depends);
        assert_eq!(lt.verdict(1.0, 1.0), Verdict::Fails);
        assert!(lt.passes(0.99) && !lt.passes(1.0));
        // "in [0.5, 2]": the ends are inside; an interval from an end outwards depends.
        let band = Test::Between(0.5, 2.0);
        assert_eq!(band.verdict(0.5, 2.0), Verdict::Holds);
        assert_eq!(band.verdict(2.0, 3.0), Verdict::Depends);
        assert_eq!(band.verdict(0.1, 0.5), Verdict::Depends);
        assert!(band.passes(0.5) && !band.passes(0.49) && !band.passes(2.01));
    }

    #[test]
    fn significance_is_fishers_z_beyond_1_96_with_n_minus_k_minus_3_degrees() {
        // |atanh r|·sqrt(n − k − 3) > 1.96 ⇔ |r| > tanh(1.96 / sqrt(n − k − 3)),
        // computed here: at n = 50 draws and k = 2 other inputs, 45 degrees.
        let edge = (SIGNIFICANCE_Z / 45f64.sqrt()).tanh();
        assert!((edge - 0.2841).abs() < 1e-4, "{edge}");
        for r in [edge + 1e-3, -(edge + 1e-3), 0.99, -1.0] {
            assert!(significant(r, 50, 2), "{r}");
        }
        for r in [edge - 1e-3, -(edge - 1e-3), 0.0] {
            assert!(!significant(r, 50, 2), "{r}");
        }
        // One degree left: |r| > tanh(1.96) = 0.961; none left: never.
        assert!(significant(0.97, 6, 2) && !significant(0.95, 6, 2));
        assert!(!significant(0.999, 5, 2) && !significant(-1.0, 4, 2));
        // A non-finite r is never significant.
        assert!(!significant(f64::INFINITY, 50, 2) && !significant(f64::NAN, 50, 2));
    }

    #[test]
    fn prcc_needs_three_draws() {
        // Three draws are enough for a rank correlation of ±1; two are not.
        let x = vec![vec![1.0, 2.0, 3.0]];
        let r = prcc(&x, &[10.0, 20.0, 30.0]);
        assert!(r.len() == 1 && (r[0].unwrap() - 1.0).abs() < 1e-12, "{r:?}");
        let r = prcc(&x, &[30.0, 20.0, 10.0]);
        assert!((r[0].unwrap() + 1.0).abs() < 1e-12, "{r:?}");
        assert_eq!(prcc(&[vec![1.0, 2.0]], &[1.0, 2.0]), vec![None]);
    }

    #[test]
    fn quantiles_with_infinities_and_the_interval() {
        let v = [1.0, 2.0, 3.0, f64::INFINITY];
        assert_eq!(quantile(&v, 0.0), 1.0);
        assert_eq!(quantile(&v, 1.0), f64::INFINITY);
        assert!((quantile(&v, 0.5) - 2.5).abs() < 1e-12);
        assert_eq!(quantile(&v, 0.9), f64::INFINITY);
        let all: Vec<f64> = (1..=100).map(f64::from).collect();
        let iv = interval(&all).unwrap();
        // numpy.percentile(range(1, 101), [5, 50, 95]) = 5.95, 50.5, 95.05
        assert!((iv.p05 - 5.95).abs() < 1e-12 && (iv.median - 50.5).abs() < 1e-12 && (iv.p95 - 95.05).abs() < 1e-12);
        assert!(interval(&[f64::NAN]).is_none());
    }

    #[test]
    fn ranks_average_ties() {
        assert_eq!(ranks(&[10.0, 30.0, 20.0, 30.0]), vec![1.0, 3.5, 2.0, 3.5]);
        assert_eq!(ranks(&[f64::INFINITY, 0.0]), vec![2.0, 1.0]);
    }

    #[test]
    fn residualization_removes_the_linear_part() {
        let x: Vec<f64> = (0..50).map(f64::from).collect();
        let z: Vec<f64> = x.iter().map(|v| (v * 0.37).sin()).collect();
        let y: Vec<f64> = x.iter().zip(&z).map(|(a, b)| 3.0 + 2.0 * a - 5.0 * b).collect();
        let r = residualize(&y, &[&x, &z]);
        assert!(r.iter().all(|e| e.abs() < 1e-9), "{r:?}");
        // A dependent column (2x) is dropped, not a division by zero.
        let x2: Vec<f64> = x.iter().map(|v| 2.0 * v).collect();
        let r = residualize(&y, &[&x, &x2, &z]);
        assert!(r.iter().all(|e| e.abs() < 1e-9));
    }

    /// PRCC on a synthetic function with known monotone and null inputs:
    /// y = exp(3 x₁) − x₂³ + 0.5 x₃ + small noise, x₄ unused. The nonlinear
    /// monotone inputs have PRCC near ±1, the weaker x₃ a clear positive
    /// one, the unused x₄ one near 0.
    #[test]
    fn prcc_finds_monotone_and_null_inputs() {
        let n = 600;
        let mut rng = Rng::new(11);
        let cols: Vec<Vec<f64>> = (0..4).map(|_| (0..n).map(|_| rng.uniform()).collect()).collect();
        let y: Vec<f64> = (0..n)
            .map(|i| (3.0 * cols[0][i]).exp() - cols[1][i].powi(3) * 20.0 + 2.0 * cols[2][i] + 0.2 * rng.normal())
            .collect();
        let r = prcc(&cols, &y);
        let r: Vec<f64> = r.into_iter().map(|x| x.unwrap()).collect();
        assert!(r[0] > STRONG, "{r:?}");
        assert!(r[1] < -STRONG, "{r:?}");
        assert!(r[2] > NULL_BOUND, "{r:?}");
        assert!(r[3].abs() < NULL_BOUND, "{r:?}");
        assert!(significant(r[0], n, 3) && significant(r[2], n, 3));
        // A constant input has no PRCC; too few draws give none.
        let flat = vec![vec![1.0; n], cols[0].clone()];
        assert_eq!(prcc(&flat, &y)[0], None);
        assert!(prcc(&[vec![1.0, 2.0]], &[1.0, 2.0])[0].is_none());
    }

    #[test]
    fn bins_and_ranges_locate_where_a_claim_holds() {
        // The statistic passes "> 1" exactly when u > 0.5.
        let u: Vec<f64> = (0..100).map(|i| i as f64 / 100.0).collect();
        let s: Vec<f64> = u.iter().map(|x| if *x > 0.5 { 2.0 } else { 0.5 }).collect();
        let b = bins(&u, &s, &Test::Greater(1.0));
        assert_eq!(b.len(), MAX_BINS);
        let holds = ranges(&b, Verdict::Holds);
        let fails = ranges(&b, Verdict::Fails);
        assert_eq!(holds, vec![(0.6, 0.99)]);
        assert_eq!(fails, vec![(0.0, 0.39)]);
        // A discrete unknown gets one bin per value.
        let c: Vec<f64> = (0..40).map(|i| (i % 2) as f64).collect();
        let s: Vec<f64> = c.iter().map(|x| 1.0 + x).collect();
        let b = bins(&c, &s, &Test::Greater(1.5));
        assert_eq!(b.len(), 2);
        assert_eq!((b[0].verdict, b[1].verdict), (Verdict::Fails, Verdict::Holds));
    }

    #[test]
    fn verdicts_and_tests_read_as_their_names() {
        let names = Verdict::ALL.map(Verdict::as_str);
        assert_eq!(names, ["holds", "fails", "no-difference", "untestable", "depends"]);
        for v in Verdict::ALL {
            assert_eq!(serde_json::to_value(v).unwrap(), serde_json::json!(v.as_str()));
        }
        assert_eq!(Effect::of(Some(2.0), 1.5, 2.5), Effect::Consistent);
        assert_eq!(Effect::of(Some(4.0), 1.5, 2.5), Effect::Smaller);
        assert_eq!(Effect::of(Some(1.0), 1.5, 2.5), Effect::Larger);
        assert_eq!(Effect::of(None, 1.5, 2.5), Effect::None);
        assert_eq!(Effect::of(Some(1.5), 1.5, f64::INFINITY), Effect::Consistent);
        assert_eq!(Test::Greater(1.0).describe(), "> 1");
        assert_eq!(Test::Less(0.05).describe(), "< 0.05");
        assert_eq!(Test::Between(0.5, 2.0).describe(), "in [0.5, 2]");
    }

    #[test]
    fn a_quantile_interpolates_between_its_neighbours_and_takes_an_infinite_one_unless_its_weight_is_zero() {
        // Type 7: h = (n − 1) q, between sorted[⌊h⌋] and sorted[⌈h⌉] with
        // weight h − ⌊h⌋ on the upper one.
        let v = [-3.0, 1.0, 2.0, 10.0, 11.0];
        for (q, want) in [(0.0, -3.0), (0.1, -1.4), (0.25, 1.0), (0.3, 1.2), (0.6, 5.2), (0.95, 10.8), (1.0, 11.0)] {
            assert!((quantile(&v, q) - want).abs() < 1e-12, "q = {q}: {} vs {want}", quantile(&v, q));
        }
        // Towards −∞ or +∞ with a non-zero weight: that infinity, either side.
        let lo = [f64::NEG_INFINITY, 1.0, 2.0];
        assert_eq!(quantile(&lo, 0.0), f64::NEG_INFINITY);
        assert_eq!(quantile(&lo, 0.25), f64::NEG_INFINITY);
        assert_eq!(quantile(&lo, 0.5), 1.0);
        assert!((quantile(&lo, 0.75) - 1.5).abs() < 1e-12);
        let hi = [1.0, 2.0, f64::INFINITY];
        assert!((quantile(&hi, 0.25) - 1.5).abs() < 1e-12);
        assert_eq!(quantile(&hi, 0.5), 2.0);
        assert_eq!(quantile(&hi, 0.75), f64::INFINITY);
        // Between two equal infinities, that infinity; a single value is itself.
        assert_eq!(quantile(&[f64::INFINITY, f64::INFINITY], 0.5), f64::INFINITY);
        assert_eq!(quantile(&[f64::NEG_INFINITY, f64::NEG_INFINITY], 0.5), f64::NEG_INFINITY);
        assert_eq!(quantile(&[4.0], 0.3), 4.0);
        // Between two equal values, that value to the bit (−0 stays −0;
        // an interpolation −0 + w·0 would give +0).
        assert!(quantile(&[-0.0, -0.0, 1.0], 0.25).is_sign_negative());
        // The interval skips NaN draws (and counts only the others).
        let iv = interval(&[3.0, f64::NAN, 1.0, 2.0, f64::NAN]).unwrap();
        assert_eq!((iv.median, iv.n), (2.0, 3));
        assert!((iv.p05 - 1.1).abs() < 1e-12 && (iv.p95 - 2.9).abs() < 1e-12, "{iv:?}");
    }

    #[test]
    fn ranks_are_one_based_averages_over_every_run_of_ties_in_any_order() {
        assert_eq!(ranks(&[]), Vec::<f64>::new());
        assert_eq!(ranks(&[7.0]), vec![1.0]);
        assert_eq!(ranks(&[5.0, 5.0, 5.0]), vec![2.0; 3]);
        // Runs of ties at the start, in the middle and at the end.
        let v = [2.0, 9.0, 2.0, 4.0, 9.0, 4.0, 4.0, 0.0, 9.0];
        // sorted: 0 | 2 2 | 4 4 4 | 9 9 9 → ranks 1 | 2.5 | 5 | 8
        assert_eq!(ranks(&v), vec![2.5, 8.0, 2.5, 5.0, 8.0, 5.0, 5.0, 1.0, 8.0]);
        // The ranks sum to n(n + 1)/2 whatever the ties.
        let s: f64 = ranks(&v).iter().sum();
        assert_eq!(s, 45.0);
        assert_eq!(ranks(&[3.0, 1.0, 2.0, f64::NEG_INFINITY]), vec![4.0, 2.0, 3.0, 1.0]);
    }

    #[test]
    fn a_column_is_dropped_as_dependent_exactly_when_its_own_part_is_below_1e_10_of_its_norm() {
        // c = S x + ε w⊥ with w⊥ orthogonal to 1 and x: its part outside
        // span{1, x} is ε|w⊥|, relative to |c| ≈ S|x|. Kept, c removes w⊥
        // from y = w⊥; dropped, y keeps it.
        let n = 40;
        let x: Vec<f64> = (0..n).map(|i| i as f64).collect();
        let w: Vec<f64> = (0..n).map(|i| (i as f64 * 1.3).sin()).collect();
        let w = residualize(&w, &[&x]);
        let norm = |v: &[f64]| v.iter().map(|a| a * a).sum::<f64>().sqrt();
        let s = 1e6;
        let base = s * norm(&x);
        for (rel, kept) in [(0.5e-10, false), (4e-10, true)] {
            let eps = rel * base / norm(&w);
            let c: Vec<f64> = x.iter().zip(&w).map(|(a, b)| s * a + eps * b).collect();
            let r = residualize(&w, &[&x, &c]);
            let left = norm(&r) / norm(&w);
            if kept {
                assert!(left < 1e-4, "relative part {rel}: kept, {left}");
            } else {
                assert!((left - 1.0).abs() < 1e-9, "relative part {rel}: dropped, {left}");
            }
        }
        // The intercept alone: y minus its mean.
        let y = [1.0, 4.0, -2.0, 9.0];
        let r = residualize(&y, &[]);
        for (a, b) in r.iter().zip([-2.0, 1.0, -5.0, 6.0]) {
            assert!((a - b).abs() < 1e-12, "{r:?}");
        }
        // A column orthogonal to y and the intercept removes nothing; a
        // column equal to y removes everything.
        let z = [1.0, -1.0, -1.0, 1.0];
        let y2 = [1.0, 1.0, -1.0, -1.0];
        assert!(residualize(&y2, &[&z]).iter().zip(y2).all(|(a, b)| (a - b).abs() < 1e-12));
        assert!(residualize(&y2, &[&y2]).iter().all(|a| a.abs() < 1e-12));
    }

    /// Pearson's r of offset data against the same data without the offset:
    /// the rounding of a few sums of four terms.
    const OFFSET_TOLERANCE: f64 = 1e-12;

    #[test]
    fn pearson_is_the_normalized_covariance_and_none_without_spread() {
        // Deviations (−1.5, −0.5, 0.5, 1.5)·s and (−0.5, −1.5, 1.5, 0.5)·s':
        // Σab = 3 s s', Σa² = Σb²/s'² · s² = 5 s²: r = 0.6 whatever the
        // offsets and scales (small here, well below n = 4).
        let a = [10.01, 10.02, 10.03, 10.04];
        let b = [-7.0 - 0.5e-2, -7.0 - 1.5e-2, -7.0 + 1.5e-2, -7.0 + 0.5e-2];
        let r = pearson(&a, &b).unwrap();
        assert!((r - 0.6).abs() < 1e-9, "{r}");
        let neg: Vec<f64> = b.iter().map(|v| -3.0 * v).collect();
        assert!((pearson(&a, &neg).unwrap() + 0.6).abs() < 1e-9);
        assert!((pearson(&b, &a).unwrap() - 0.6).abs() < 1e-9);
        // Perfectly linear: ±1.
        let lin: Vec<f64> = a.iter().map(|v| 2.0 * v - 1.0).collect();
        assert!((pearson(&a, &lin).unwrap() - 1.0).abs() < 1e-12);
        // No spread: a constant, or a spread of one ulp (rounding, not data).
        assert_eq!(pearson(&[2.0; 4], &a), None);
        assert_eq!(pearson(&a, &[2.0; 4]), None);
        let ulp = [1.0, 1.0 + f64::EPSILON, 1.0, 1.0 + f64::EPSILON];
        assert_eq!(pearson(&ulp, &[1.0, 2.0, 3.0, 4.0]), None);
        // Far from zero: the deviations are taken before they are multiplied
        // (two passes), so an offset of 10⁶ or 10⁸ on data spread over 0.3
        // changes r by rounding only; the one-pass Σ(y + m)(y − m) = Σy² − n m²
        // loses 6e-10 at 10⁶ and goes negative at 10⁸.
        let (a, centred) = ([0.1, 0.2, 0.3, 0.4], [-0.05, -0.15, 0.15, 0.05]);
        for offset in [1e6, 1e8] {
            let far: Vec<f64> = centred.iter().map(|v| offset + v).collect();
            // Exact (Sterbenz): the stored values' own deviations.
            let back: Vec<f64> = far.iter().map(|v| v - offset).collect();
            let (r_far, r) = (pearson(&a, &far).unwrap(), pearson(&a, &back).unwrap());
            assert!((r_far - r).abs() < OFFSET_TOLERANCE, "offset {offset}: {r_far} vs {r}");
            let (r_far, r) = (pearson(&far, &a).unwrap(), pearson(&back, &a).unwrap());
            assert!((r_far - r).abs() < OFFSET_TOLERANCE, "offset {offset}: {r_far} vs {r}");
        }
        // Overflowing sums: no correlation rather than NaN.
        assert_eq!(pearson(&[1e200, -1e200, 2e200], &[1.0, 2.0, 3.0]), None);
    }

    #[test]
    fn bins_split_the_draws_into_equal_counts_by_the_unknown_skipping_nan_statistics() {
        let fails = Test::Greater(100.0);
        // 16 draws of distinct u: 16 / 8 = 2 bins of 8; 15 draws: fewer than
        // two bins of 8, none.
        let u: Vec<f64> = (0..16).map(|i| (15 - i) as f64).collect();
        let s: Vec<f64> = u.iter().map(|x| x * 10.0).collect();
        let b = bins(&u, &s, &fails);
        assert_eq!(b.len(), 2, "{b:?}");
        assert_eq!((b[0].lo, b[0].hi, b[0].interval.n), (0.0, 7.0, 8));
        assert_eq!((b[1].lo, b[1].hi, b[1].interval.n), (8.0, 15.0, 8));
        assert_eq!((b[0].interval.median, b[1].interval.median), (35.0, 115.0));
        assert_eq!((b[0].verdict, b[1].verdict), (Verdict::Fails, Verdict::Depends));
        assert!(bins(&u[..15], &s[..15], &fails).is_empty());
        // 23 draws, 2 bins: 11 and 12 (the edges at ⌊b·n/nb⌋).
        let u: Vec<f64> = (0..23).map(f64::from).collect();
        let b = bins(&u, &u, &fails);
        assert_eq!(
            b.iter().map(|x| (x.lo, x.hi, x.interval.n)).collect::<Vec<_>>(),
            [(0.0, 10.0, 11), (11.0, 22.0, 12)]
        );
        // 41 draws: 5 bins (at most), 8 or 9 each, every draw in one.
        let u: Vec<f64> = (0..41).map(f64::from).collect();
        let b = bins(&u, &u, &fails);
        let counts: Vec<usize> = b.iter().map(|x| x.interval.n).collect();
        assert_eq!(counts, [8, 8, 8, 8, 9]);
        for w in b.windows(2) {
            assert_eq!(w[1].lo, w[0].hi + 1.0);
        }
        // A NaN statistic drops its draw: its u is neither a bin's nor a value.
        let u = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 1.0, 2.0];
        let s = [1.0, 2.0, 3.0, 4.0, 5.0, f64::NAN, 1.0, 2.0];
        let b = bins(&u, &s, &fails);
        // Five values left (6 is gone): one bin per value.
        assert_eq!(
            b.iter().map(|x| (x.lo, x.interval.n)).collect::<Vec<_>>(),
            [(1.0, 2), (2.0, 2), (3.0, 1), (4.0, 1), (5.0, 1)]
        );
        // Six distinct values and too few draws for two bins of 8: none.
        let u = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 1.0, 2.0];
        assert!(bins(&u, &u, &fails).is_empty());
    }

    #[test]
    fn ranges_join_only_consecutive_bins_of_the_verdict() {
        let iv = Interval { median: 0.0, p05: 0.0, p95: 0.0, n: 1 };
        let bin = |lo: f64, verdict| Bin { lo, hi: lo + 0.5, interval: iv, verdict };
        let (h, f, d) = (Verdict::Holds, Verdict::Fails, Verdict::Depends);
        let b =
            [bin(0.0, h), bin(1.0, h), bin(2.0, d), bin(3.0, h), bin(4.0, f), bin(5.0, h), bin(6.0, h), bin(7.0, h)];
        assert_eq!(ranges(&b, h), vec![(0.0, 1.5), (3.0, 3.5), (5.0, 7.5)]);
        assert_eq!(ranges(&b, f), vec![(4.0, 4.5)]);
        assert_eq!(ranges(&b, d), vec![(2.0, 2.5)]);
        assert_eq!(ranges(&b[..2], f), vec![]);
        assert_eq!(ranges(&[], h), vec![]);
    }
}
