//! Evaluating the ledger: per claim, on the prior ledger's draws and on the
//! calibration's accepted ones, the statistic per draw, its interval, the
//! verdict, the effect, the counts and what decides it
//! (docs/ledger.md#verdicts).
//!
//! ```text
//! per draw      ratio: ln Π num − ln Π den; a lost or faulted side is +∞ (num) / −∞ (den);
//!               both sides lost or faulted: excluded and counted (`both_lost`), never a tie
//!               worst_factor, geomean_ratio: per pair as ratio, a pair lost on both sides
//!               skipped; no pair left, or (geomean) +∞ and −∞ pairs: excluded as both lost
//!               holds, max, value: always judged (a lost level is the outcome)
//! untestable    no feasible draw, or both_lost > half of the feasible draws
//! no-difference the 90 % interval [p05, p95] inside the claim's equivalence band
//! holds / fails the interval on the paper's / the other side of the threshold
//! depends       it straddles the threshold and a significant unknown (PRCC) has ranges
//!               of its values where the claim holds and where it fails
//! untestable    it straddles the threshold and no unknown decides it (undecided)
//! effect        paper value inside [p05, p95]: consistent; above: smaller; below: larger
//! ```

use std::collections::{BTreeMap, BTreeSet};

use serde_json::{json, Value};

use super::abc::{self, TargetOutcome};
use super::defs::{CalibrationDef, ClaimDef, Definitions, Kind};
use super::ledger::{candidate_distance, observable, plan_all, DrawRecord, Draws, LedgerSpec, RuleText, StudyRecord};
use super::plan::Unknown;
use super::stats::{self, Effect, Interval, Test, Verdict};

/// One unknown's effect on a claim.
#[derive(Debug, Clone, PartialEq)]
pub struct Sensitivity {
    /// The unknown's id.
    pub unknown: String,
    /// Its keys.
    pub keys: Vec<String>,
    /// PRCC of the statistic with it (`None`: no spread or too few draws).
    pub prcc: Option<f64>,
    /// Significant at |z| > 1.96.
    pub significant: bool,
}

/// An unknown that decides a `depends` verdict.
#[derive(Debug, Clone, PartialEq)]
pub struct Deciding {
    /// The unknown's id.
    pub unknown: String,
    /// Its first key (the one whose values the ranges are in).
    pub key: String,
    /// Its PRCC with the statistic.
    pub effect: f64,
    /// For a choice: the values (the ranges are indices into them).
    pub choices: Option<Vec<String>>,
    /// Where (in the unknown's values) the claim's verdict holds.
    pub holds_for: Vec<(f64, f64)>,
    /// Where it fails.
    pub fails_for: Vec<(f64, f64)>,
    /// The bins behind the ranges.
    pub bins: Vec<stats::Bin>,
}

/// The counts behind a verdict.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Counts {
    /// Candidate draws examined.
    pub draws: usize,
    /// Infeasible draws per rule (`invalid`: the rig does not load); a draw
    /// may break several rules.
    pub infeasible: BTreeMap<String, usize>,
    /// Infeasible draws.
    pub infeasible_total: usize,
    /// Feasible draws judged.
    pub feasible: usize,
    /// Accepted by the calibration (calibrated ledgers only).
    pub accepted: Option<usize>,
    /// Per variant the claim reads: the fraction of the judged draws in
    /// which its run faulted or was invalid.
    pub faulted: BTreeMap<String, f64>,
    /// Judged draws excluded because both sides lost or faulted.
    pub both_lost: usize,
    /// Draws whose statistic entered the interval.
    pub compared: usize,
}

/// A claim judged on one set of draws.
#[derive(Debug, Clone, PartialEq)]
pub struct Judgement {
    /// The candidates judged.
    pub draws: Vec<usize>,
    /// The statistic per judged draw (NaN: excluded as both lost).
    pub values: Vec<f64>,
    /// Our interval over the compared draws (`None` without any).
    pub ours: Option<Interval>,
    /// The verdict.
    pub verdict: Verdict,
    /// Why, in words.
    pub reason: String,
    /// The paper's value against our interval.
    pub effect: Effect,
    /// Compared draws whose statistic passes the test, as a fraction.
    pub pass_fraction: f64,
    /// The counts.
    pub counts: Counts,
    /// Every unknown's effect.
    pub sensitivity: Vec<Sensitivity>,
    /// What decides an interval that straddles the threshold
    /// (significant unknowns, by |PRCC|, at most [`MAX_DECIDING`]).
    pub deciding: Vec<Deciding>,
}

/// One evaluated claim.
#[derive(Debug, Clone, PartialEq)]
pub struct ClaimResult {
    /// Its definition.
    pub def: ClaimDef,
    /// `a` or `b`.
    pub paper: String,
    /// The parsed test.
    pub test: Test,
    /// The equivalence band.
    pub band: Option<(f64, f64)>,
    /// On the prior's feasible draws.
    pub prior: Judgement,
    /// On the calibration's accepted draws (when its study is calibrated).
    pub calibrated: Option<Judgement>,
    /// Every reference of the claim is a calibration target: its
    /// calibrated verdict is not an independent test.
    pub calibration_target: bool,
}

/// One unknown before and after the calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct Posterior {
    /// The unknown.
    pub unknown: Unknown,
    /// Over every candidate.
    pub prior: Option<Interval>,
    /// Over the candidates feasible for the calibration.
    pub feasible: Option<Interval>,
    /// Over the accepted ones.
    pub posterior: Option<Interval>,
    /// KS D of the accepted against the feasible values.
    pub ks: f64,
    /// Its 5 % critical value.
    pub ks_critical: f64,
    /// D above its critical value.
    pub moved: bool,
    /// The feasible candidates' values (for the figure).
    pub feasible_values: Vec<f64>,
    /// The accepted ones'.
    pub accepted_values: Vec<f64>,
    /// For a choice: per value, how many feasible and how many accepted
    /// candidates hold it.
    pub choice_counts: Option<Vec<(String, usize, usize)>>,
}

/// One of the candidates nearest to the paper's baseline.
#[derive(Debug, Clone, PartialEq)]
pub struct Closest {
    /// Its index.
    pub index: usize,
    /// Its distance.
    pub distance: f64,
    /// Its targets.
    pub targets: Vec<TargetOutcome>,
}

/// A paper's calibration, evaluated.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationResult {
    /// `a` or `b`.
    pub paper: String,
    /// Its definition.
    pub def: CalibrationDef,
    /// Candidates.
    pub candidates: usize,
    /// Candidates feasible for every target study (simulated).
    pub simulated: usize,
    /// The accepted candidates.
    pub accepted: Vec<usize>,
    /// accepted / simulated.
    pub acceptance_rate: f64,
    /// Effective sample size of the accepted weights.
    pub ess: f64,
    /// Fewer than `min_accepted` accepted: the calibrated verdicts are `untestable`.
    pub untestable: bool,
    /// Every simulated candidate's distance.
    pub distances: Vec<(usize, f64)>,
    /// The [`CLOSEST`] candidates nearest the paper's baseline.
    pub closest: Vec<Closest>,
    /// Each unknown, prior and posterior.
    pub posterior: Vec<Posterior>,
}

/// A study's draws in numbers.
#[derive(Debug, Clone, PartialEq)]
pub struct StudySummary {
    /// `a` or `b`.
    pub paper: String,
    /// The study.
    pub id: String,
    /// Its scenario.
    pub scenario: String,
    /// Its rules.
    pub rules: Vec<RuleText>,
    /// Candidates.
    pub candidates: usize,
    /// The prior ledger's counts.
    pub prior: Counts,
    /// Over every candidate: infeasible per rule, feasible.
    pub pool: Counts,
}

/// The evaluated ledger.
#[derive(Debug, Clone, PartialEq)]
pub struct Ledger {
    /// The run's spec.
    pub spec: LedgerSpec,
    /// The claims, in file order (paper A, then B).
    pub claims: Vec<ClaimResult>,
    /// Per paper: its citation reference.
    pub references: BTreeMap<String, String>,
    /// The unknowns drawn, per study (`paper/study` → unknowns).
    pub unknowns: BTreeMap<String, Vec<Unknown>>,
    /// Priors not drawn: `(paper, id, keys, "pending"|"fixed", why)`.
    pub not_drawn: Vec<(String, String, Vec<String>, String, String)>,
    /// Per study: its draws, feasibility counts and rules.
    pub studies: Vec<StudySummary>,
    /// Per calibrated paper.
    pub calibrations: Vec<CalibrationResult>,
}

/// The most unknowns listed as deciding a claim.
pub const MAX_DECIDING: usize = 3;
/// Candidates listed as nearest the paper's baseline.
pub const CLOSEST: usize = 5;

/// ln of a product of positive observables over another, with the ∞ rules:
/// `Some(+∞)` when only the numerator has an infinity (or a zero below),
/// `Some(−∞)` for the reverse, `None` when both sides do (both lost: not a
/// tie, excluded).
pub fn log_ratio(num: &[f64], den: &[f64]) -> Option<f64> {
    let (mut up, mut down, mut sum) = (false, false, 0.0);
    for &x in num {
        if x == f64::INFINITY {
            up = true;
        } else if x <= 0.0 {
            down = true;
        } else {
            sum += x.ln();
        }
    }
    for &x in den {
        if x == f64::INFINITY {
            down = true;
        } else if x <= 0.0 {
            up = true;
        } else {
            sum -= x.ln();
        }
    }
    match (up, down) {
        (true, true) => None,
        (true, false) => Some(f64::INFINITY),
        (false, true) => Some(f64::NEG_INFINITY),
        _ => Some(sum),
    }
}

/// The value of a reference in a draw; an absent error observable is +∞.
fn obs(d: &DrawRecord, r: &str) -> f64 {
    observable(d, r).unwrap_or(f64::INFINITY)
}

/// The statistic of claim `c` in draw `d`; `None` when both sides lost
/// (module docs).
pub fn statistic(c: &ClaimDef, d: &DrawRecord) -> Option<f64> {
    let vals = |refs: &[String]| refs.iter().map(|r| obs(d, r)).collect::<Vec<f64>>();
    let pairs = || -> Vec<f64> {
        c.num.iter().zip(&c.den).filter_map(|(a, b)| log_ratio(&[obs(d, a)], &[obs(d, b)])).collect()
    };
    match c.statistic {
        Kind::Ratio => log_ratio(&vals(&c.num), &vals(&c.den)).map(f64::exp),
        Kind::Holds => Some(if c.refs.iter().all(|r| obs(d, r).is_finite()) { 1.0 } else { 0.0 }),
        Kind::WorstFactor => {
            let logs = pairs();
            (!logs.is_empty()).then(|| logs.iter().map(|l| l.abs().exp()).fold(1.0, f64::max))
        }
        Kind::GeomeanRatio => {
            let logs = pairs();
            let mixed = logs.contains(&f64::INFINITY) && logs.contains(&f64::NEG_INFINITY);
            (!logs.is_empty() && !mixed).then(|| (logs.iter().sum::<f64>() / logs.len() as f64).exp())
        }
        Kind::Max => Some(c.refs.iter().map(|r| obs(d, r)).fold(f64::NEG_INFINITY, f64::max)),
        Kind::Value => Some(obs(d, &c.refs[0])),
    }
}

/// The verdict rule, as written into `claims.json`.
pub const VERDICT_RULE: &str = "Over the feasible draws, the statistic's 90 % interval [p05, p95] (linear interpolation between order statistics) of the draws it compares; a draw in which both sides lost or faulted is excluded and counted (never a tie). untestable: both sides lost or faulted in more than half of the feasible draws (or there is none). no-difference: the interval lies inside the claim's equivalence band. holds: the interval lies on the paper's side of the threshold (> t: p05 > t; < t: p95 < t; a band: inside it). fails: on the other side, the threshold included (> t: p95 ≤ t; < t: p05 ≥ t; a band: outside it). depends: the interval straddles the threshold and at least one significant unknown has ranges of its values where the claim holds and where it fails. Otherwise (it straddles and no unknown decides it): untestable, undecided at this number of draws.";

/// The effect rule, as written into `claims.json`.
pub const EFFECT_RULE: &str = "For a claim with a paper value: consistent when the paper's value lies inside our 90 % interval of the compared draws, smaller when our interval lies below it, larger when above it; none without a paper value or when the verdict is untestable.";

/// The sensitivity measure, as written into `claims.json`.
pub const SENSITIVITY_MEASURE: &str = "PRCC: the partial rank correlation coefficient of the statistic with each unknown over the compared draws (average ranks; each rank vector residualized by least squares on the other unknowns' ranks, then Pearson-correlated). Significant when |atanh(PRCC)|·sqrt(n − k − 3) > 1.96. 'deciding' lists the significant unknowns by |PRCC| (at most 3), with the ranges of the unknown (draws binned by its quantiles, at least 8 draws per bin, at most 5 bins; one bin per value for a choice) where the bin's interval holds or fails.";

/// The feasibility rule, as written into `claims.json`.
pub const FEASIBILITY_RULE: &str = "Every candidate draw's rig (the drawn values that apply to every variant) is checked against the system's feasibility rules before it is simulated (the rules and their texts per study under 'studies'); an infeasible rig is never simulated. The prior ledger of a study takes its first N feasible candidates (a costly study with `draws` = n < N: its first n; rejection; the infeasible ones before them are counted by rule).";

/// The calibration rule, as written into `claims.json`.
pub const CALIBRATION_RULE: &str = "Approximate Bayesian computation by rejection on the paper's baseline numbers only. Target distance: |ln(ours / paper)| / ln(band) for a value (ours lost: ∞); 0 when the paper reports a level lost and ours is lost, ∞ when ours holds it. A candidate's distance is the largest of its targets'; it is accepted when the distance is at most the tolerance (uniform kernel: ESS = the accepted count). Every candidate feasible for the target studies runs the baseline; only accepted ones run the other variants. The calibrated verdicts are judged on the accepted candidates feasible for each study; fewer accepted than min_accepted: untestable, with the closest candidates listed. An unknown 'moved' when the two-sample Kolmogorov–Smirnov D of its accepted against its feasible values exceeds 1.358·sqrt((n + m)/(n m)) (5 %).";

fn infeasible_counts(draws: &[&DrawRecord]) -> (BTreeMap<String, usize>, usize) {
    let mut by = BTreeMap::new();
    let mut total = 0;
    for d in draws.iter().filter(|d| !d.feasible()) {
        total += 1;
        if d.invalid.is_some() {
            *by.entry("invalid".to_string()).or_insert(0) += 1;
        }
        for r in d.rules.iter().filter(|r| !r.ok) {
            *by.entry(r.rule.clone()).or_insert(0) += 1;
        }
    }
    (by, total)
}

/// Judges claim `c` on the draws `judged` (feasible, run) of study `s`;
/// `examined` are the candidates looked at to find them (for the counts).
fn judge(
    c: &ClaimDef,
    test: &Test,
    band: Option<(f64, f64)>,
    s: &StudyRecord,
    judged: &[usize],
    examined: &[usize],
) -> Judgement {
    // The records are indexed by candidate (checked in `evaluate`).
    let rec = |i: usize| &s.draws[i];
    let exam: Vec<&DrawRecord> = examined.iter().filter_map(|&i| s.draws.get(i)).collect();
    let (infeasible, infeasible_total) = infeasible_counts(&exam);
    let values: Vec<f64> = judged.iter().map(|&i| statistic(c, rec(i)).unwrap_or(f64::NAN)).collect();
    let compared: Vec<usize> = (0..values.len()).filter(|&k| !values[k].is_nan()).collect();
    let both_lost = values.len() - compared.len();
    let mut variants: BTreeSet<&str> = BTreeSet::new();
    for r in c.references() {
        if let Some((v, _)) = r.split_once(':') {
            variants.insert(v);
        }
    }
    let faulted = variants
        .iter()
        .map(|v| {
            let bad = judged.iter().filter(|&&i| rec(i).runs.get(*v).is_none_or(|r| r.status != "ok")).count();
            (v.to_string(), if judged.is_empty() { 0.0 } else { bad as f64 / judged.len() as f64 })
        })
        .collect();
    let counts = Counts {
        draws: examined.len(),
        infeasible,
        infeasible_total,
        feasible: judged.len(),
        accepted: None,
        faulted,
        both_lost,
        compared: compared.len(),
    };
    let y: Vec<f64> = compared.iter().map(|&k| values[k]).collect();
    let ours = stats::interval(&y);
    let pass_fraction =
        if y.is_empty() { 0.0 } else { y.iter().filter(|v| test.passes(**v)).count() as f64 / y.len() as f64 };
    let cols: Vec<Vec<f64>> =
        (0..s.unknowns.len()).map(|u| compared.iter().map(|&k| rec(judged[k]).values[u]).collect()).collect();
    let r = stats::prcc(&cols, &y);
    let n = y.len();
    let kk = s.unknowns.len().saturating_sub(1);
    let sensitivity: Vec<Sensitivity> = s
        .unknowns
        .iter()
        .zip(&r)
        .map(|(u, r)| Sensitivity {
            unknown: u.id.clone(),
            keys: u.keys.clone(),
            prcc: *r,
            significant: r.is_some_and(|r| stats::significant(r, n, kk)),
        })
        .collect();
    let mut deciding = Vec::new();
    let basic = ours.map(|i| test.verdict(i.p05, i.p95));
    if basic == Some(Verdict::Depends) {
        let mut order: Vec<usize> = (0..sensitivity.len()).filter(|&j| sensitivity[j].significant).collect();
        order.sort_by(|&a, &b| {
            let (x, z) = (sensitivity[a].prcc.unwrap_or(0.0).abs(), sensitivity[b].prcc.unwrap_or(0.0).abs());
            z.total_cmp(&x).then(a.cmp(&b))
        });
        for j in order.into_iter().take(MAX_DECIDING) {
            let b = stats::bins(&cols[j], &y, test);
            deciding.push(Deciding {
                unknown: s.unknowns[j].id.clone(),
                key: s.unknowns[j].keys[0].clone(),
                effect: sensitivity[j].prcc.unwrap_or(0.0),
                choices: s.unknowns[j].choices.clone(),
                holds_for: stats::ranges(&b, Verdict::Holds),
                fails_for: stats::ranges(&b, Verdict::Fails),
                bins: b,
            });
        }
    }
    let (verdict, reason) = decide(test, band, ours, &counts, &deciding);
    let effect = match (verdict, ours) {
        (Verdict::Untestable, _) | (_, None) => Effect::None,
        (_, Some(i)) => Effect::of(c.paper_value, i.p05, i.p95),
    };
    Judgement {
        draws: judged.to_vec(),
        values,
        ours,
        verdict,
        reason,
        effect,
        pass_fraction,
        counts,
        sensitivity,
        deciding,
    }
}

/// The verdict (module docs) and its reason.
pub fn decide(
    test: &Test,
    band: Option<(f64, f64)>,
    ours: Option<Interval>,
    counts: &Counts,
    deciding: &[Deciding],
) -> (Verdict, String) {
    if counts.feasible == 0 {
        return (Verdict::Untestable, "no feasible draw".into());
    }
    if 2 * counts.both_lost > counts.feasible {
        return (
            Verdict::Untestable,
            format!(
                "both sides lost or faulted in {} of {} feasible draws (more than half)",
                counts.both_lost, counts.feasible
            ),
        );
    }
    let Some(i) = ours else { return (Verdict::Untestable, "no draw compared".into()) };
    if let Some((lo, hi)) = band {
        if lo <= i.p05 && i.p95 <= hi {
            return (Verdict::NoDifference, format!("the 90 % interval lies inside the equivalence band [{lo}, {hi}]"));
        }
    }
    match test.verdict(i.p05, i.p95) {
        Verdict::Holds => {
            (Verdict::Holds, format!("the 90 % interval lies on the paper's side of {}", test.describe()))
        }
        Verdict::Fails => (Verdict::Fails, format!("the 90 % interval lies on the other side of {}", test.describe())),
        _ => {
            let named: Vec<&Deciding> =
                deciding.iter().filter(|d| !d.holds_for.is_empty() && !d.fails_for.is_empty()).collect();
            if named.is_empty() {
                (
                    Verdict::Untestable,
                    format!(
                        "undecided: the 90 % interval straddles {} and no unknown has ranges where it holds and where it fails ({} significant)",
                        test.describe(),
                        deciding.len()
                    ),
                )
            } else {
                (
                    Verdict::Depends,
                    format!(
                        "the interval straddles {}; decided by {}",
                        test.describe(),
                        named.iter().map(|d| d.unknown.as_str()).collect::<Vec<_>>().join(", ")
                    ),
                )
            }
        }
    }
}

/// The calibration of one paper, evaluated on its studies' records.
fn calibrate(
    plan: &super::ledger::PaperPlan,
    cal: &CalibrationDef,
    recs: &[&StudyRecord],
    feasible: &[Vec<bool>],
) -> CalibrationResult {
    let targets = plan.target_variants();
    let n = plan.candidates;
    let pool: Vec<usize> = (0..n).filter(|&i| targets.keys().all(|&s| feasible[s][i])).collect();
    let mut distances = Vec::new();
    let mut all = Vec::new();
    for &i in &pool {
        let obs = |s: usize, r: &str| observable(&recs[s].draws[i], r);
        let ran = |s: usize, v: &str| recs[s].draws[i].runs.contains_key(v);
        let (d, t) = candidate_distance(plan, cal, &obs, &ran);
        distances.push((i, d));
        all.push(Closest { index: i, distance: d, targets: t });
    }
    let accepted: Vec<usize> = abc::rejection(&distances.iter().map(|x| x.1).collect::<Vec<_>>(), cal.tolerance)
        .into_iter()
        .map(|k| distances[k].0)
        .collect();
    // Nearest first: the candidates whose every target ran (a stopped
    // candidate's distance is only a lower bound), then the fewest targets
    // outside the band, the distance, the largest finite target distance.
    let key = |c: &Closest| {
        let stopped = c.targets.iter().any(|t| t.distance.is_nan());
        // Targets not run (NaN) count neither as outside nor inside.
        let outside = c.targets.iter().filter(|t| t.distance > cal.tolerance).count();
        let finite = c.targets.iter().map(|t| t.distance).filter(|d| d.is_finite()).fold(0.0, f64::max);
        (stopped, outside, c.distance, finite)
    };
    all.sort_by(|a, b| {
        let (x, y) = (key(a), key(b));
        x.0.cmp(&y.0)
            .then(x.1.cmp(&y.1))
            .then(x.2.total_cmp(&y.2))
            .then(x.3.total_cmp(&y.3))
            .then(a.index.cmp(&b.index))
    });
    all.truncate(CLOSEST);
    // Every unknown of the target studies, once (by id).
    let mut seen = BTreeSet::new();
    let mut posterior = Vec::new();
    for &s in targets.keys() {
        for (u, unk) in recs[s].unknowns.iter().enumerate() {
            if !seen.insert(unk.id.clone()) {
                continue;
            }
            let val = |i: usize| recs[s].draws[i].values[u];
            let every: Vec<f64> = (0..n).map(val).collect();
            let feas: Vec<f64> = pool.iter().map(|&i| val(i)).collect();
            let acc: Vec<f64> = accepted.iter().map(|&i| val(i)).collect();
            let ks = abc::ks_statistic(&acc, &feas);
            let crit = abc::ks_critical(acc.len(), feas.len());
            let choice_counts = unk.choices.as_ref().map(|c| {
                c.iter()
                    .enumerate()
                    .map(|(k, v)| {
                        let n = |xs: &[f64]| xs.iter().filter(|x| **x == k as f64).count();
                        (v.clone(), n(&feas), n(&acc))
                    })
                    .collect()
            });
            posterior.push(Posterior {
                choice_counts,
                unknown: unk.clone(),
                prior: abc::summary(&every),
                feasible: abc::summary(&feas),
                posterior: abc::summary(&acc),
                ks,
                ks_critical: crit,
                moved: ks > crit,
                feasible_values: feas,
                accepted_values: acc,
            });
        }
    }
    let weights = vec![1.0; accepted.len()];
    CalibrationResult {
        paper: plan.defs.paper.clone(),
        def: cal.clone(),
        candidates: n,
        simulated: pool.len(),
        acceptance_rate: if pool.is_empty() { 0.0 } else { accepted.len() as f64 / pool.len() as f64 },
        ess: abc::ess(&weights),
        untestable: accepted.len() < cal.min_accepted,
        accepted,
        distances,
        closest: all,
        posterior,
    }
}

/// Evaluates every claim of the selected papers on `draws` (merged or
/// unsharded: every candidate recorded).
pub fn evaluate(defs: &Definitions, draws: &Draws) -> Result<Ledger, String> {
    let plans = plan_all(defs, &draws.spec)?;
    let mut claims = Vec::new();
    let mut references = BTreeMap::new();
    let mut unknowns = BTreeMap::new();
    let mut not_drawn = Vec::new();
    let mut studies = Vec::new();
    let mut calibrations = Vec::new();
    for plan in &plans {
        let p = &plan.defs;
        let recs: Vec<&StudyRecord> = plan
            .studies
            .iter()
            .map(|st| {
                draws
                    .studies
                    .iter()
                    .find(|s| s.paper == p.paper && s.id == st.def.id)
                    .ok_or_else(|| format!("no draws of study `{}`", st.def.id))
            })
            .collect::<Result<_, _>>()?;
        for r in &recs {
            if r.draws.len() != plan.candidates || r.draws.iter().enumerate().any(|(i, d)| d.index != i) {
                return Err(format!("study `{}`: the draws are not the {} candidates", r.id, plan.candidates));
            }
            unknowns.insert(format!("{}/{}", r.paper, r.id), r.unknowns.clone());
        }
        references.insert(p.paper.clone(), p.claims.citation.reference.clone());
        for q in p.priors.priors.iter().chain(p.claims.studies.iter().flat_map(|s| &s.priors)) {
            let why = match (&q.pending, &q.fixed) {
                (Some(w), _) => Some(("pending", w)),
                (_, Some(w)) => Some(("fixed", w)),
                _ => None,
            };
            if let Some((kind, w)) = why {
                not_drawn.push((p.paper.clone(), q.id.clone(), q.keys.clone(), kind.to_string(), w.clone()));
            }
        }
        let feasible: Vec<Vec<bool>> =
            recs.iter().map(|r| r.draws.iter().map(DrawRecord::feasible).collect()).collect();
        let prior = super::ledger::prior_sets(&feasible, &super::ledger::study_sizes(plan, draws.spec.samples));
        for (s, r) in recs.iter().enumerate() {
            let all: Vec<&DrawRecord> = r.draws.iter().collect();
            let (pool_inf, pool_total) = infeasible_counts(&all);
            let exam: Vec<&DrawRecord> = r.draws[..prior[s].1].iter().collect();
            let (inf, total) = infeasible_counts(&exam);
            studies.push(StudySummary {
                paper: r.paper.clone(),
                id: r.id.clone(),
                scenario: r.scenario.clone(),
                rules: r.rules.clone(),
                candidates: plan.candidates,
                prior: Counts {
                    draws: prior[s].1,
                    infeasible: inf,
                    infeasible_total: total,
                    feasible: prior[s].0.len(),
                    ..Counts::default()
                },
                pool: Counts {
                    draws: plan.candidates,
                    infeasible: pool_inf,
                    infeasible_total: pool_total,
                    feasible: plan.candidates - pool_total,
                    ..Counts::default()
                },
            });
        }
        let cal = plan.calibration().map(|c| calibrate(plan, c, &recs, &feasible));
        let target_refs: BTreeSet<&str> =
            plan.calibration().iter().flat_map(|c| &c.targets).map(|t| t.reference.as_str()).collect();
        for c in &p.claims.claims {
            let s = plan.study(&c.study).ok_or_else(|| format!("claim {}: no study `{}`", c.id, c.study))?;
            let test = c.parsed_test()?;
            let band = c.band()?;
            let judged: Vec<usize> = prior[s].0.iter().copied().collect();
            let examined: Vec<usize> = (0..prior[s].1).collect();
            let prior_j = judge(c, &test, band, recs[s], &judged, &examined);
            let calibrated = match (&cal, plan.calibration()) {
                (Some(res), Some(def)) if def.judges(&c.study) => {
                    let acc: Vec<usize> = res.accepted.iter().copied().filter(|&i| feasible[s][i]).collect();
                    let everything: Vec<usize> = (0..plan.candidates).collect();
                    let mut j = judge(c, &test, band, recs[s], &acc, &everything);
                    j.counts.accepted = Some(res.accepted.len());
                    if res.untestable {
                        j.verdict = Verdict::Untestable;
                        j.effect = Effect::None;
                        j.reason = format!(
                            "the calibration accepted {} of {} simulated candidates, fewer than its minimum {}; the closest distance is {}",
                            res.accepted.len(),
                            res.simulated,
                            def.min_accepted,
                            res.closest.first().map_or("none".into(), |c| format!("{:.3}", c.distance))
                        );
                    }
                    Some(j)
                }
                _ => None,
            };
            let calibration_target = c.references().all(|r| target_refs.contains(format!("{}/{r}", c.study).as_str()));
            claims.push(ClaimResult {
                def: c.clone(),
                paper: p.paper.clone(),
                test,
                band,
                prior: prior_j,
                calibrated,
                calibration_target,
            });
        }
        calibrations.extend(cal);
    }
    Ok(Ledger { spec: draws.spec.clone(), claims, references, unknowns, not_drawn, studies, calibrations })
}

/// A number for JSON: finite as is, ±∞ as the strings "inf" / "-inf",
/// NaN as null.
pub fn num(x: f64) -> Value {
    if x.is_finite() {
        json!(x)
    } else if x.is_nan() {
        Value::Null
    } else if x > 0.0 {
        json!("inf")
    } else {
        json!("-inf")
    }
}

fn interval_json(i: Option<Interval>) -> Value {
    match i {
        Some(i) => json!({"median": num(i.median), "p05": num(i.p05), "p95": num(i.p95), "n": i.n}),
        None => json!({"median": null, "p05": null, "p95": null, "n": 0}),
    }
}

fn counts_json(c: &Counts) -> Value {
    let mut v = json!({
        "draws": c.draws,
        "infeasible": c.infeasible,
        "infeasible_total": c.infeasible_total,
        "feasible": c.feasible,
        "faulted": c.faulted.iter().map(|(k, f)| (k.clone(), num(*f))).collect::<serde_json::Map<_, _>>(),
        "both_lost": c.both_lost,
        "compared": c.compared,
    });
    if let Some(a) = c.accepted {
        v["accepted"] = json!(a);
    }
    v
}

fn judgement_json(j: &Judgement) -> Value {
    let deciding: Vec<Value> = j
        .deciding
        .iter()
        .map(|d| {
            let rng = |v: &[(f64, f64)]| v.iter().map(|(a, b)| json!([num(*a), num(*b)])).collect::<Vec<_>>();
            json!({
                "key": d.key,
                "unknown": d.unknown,
                "effect": num(d.effect),
                "measure": "PRCC",
                "choices": d.choices,
                "holds_for": rng(&d.holds_for),
                "fails_for": rng(&d.fails_for),
                "bins": d.bins.iter().map(|b| json!({
                    "lo": num(b.lo), "hi": num(b.hi), "n": b.interval.n,
                    "median": num(b.interval.median), "p05": num(b.interval.p05), "p95": num(b.interval.p95),
                    "verdict": b.verdict.as_str(),
                })).collect::<Vec<_>>(),
            })
        })
        .collect();
    json!({
        "verdict": j.verdict.as_str(),
        "reason": j.reason,
        "effect": j.effect.as_str(),
        "ours": interval_json(j.ours),
        "counts": counts_json(&j.counts),
        "pass_fraction": num(j.pass_fraction),
        "deciding": deciding,
        "sensitivity": j.sensitivity.iter().map(|s| json!({
            "unknown": s.unknown, "keys": s.keys, "prcc": s.prcc.map(num), "significant": s.significant,
        })).collect::<Vec<_>>(),
        "draws": j.draws,
        "values": j.values.iter().map(|v| num(*v)).collect::<Vec<_>>(),
    })
}

fn posterior_json(p: &Posterior) -> Value {
    json!({
        "unknown": p.unknown.id,
        "key": p.unknown.keys[0],
        "dist": p.unknown.dist,
        "choices": p.unknown.choices,
        "prior": interval_json(p.prior),
        "feasible": interval_json(p.feasible),
        "posterior": interval_json(p.posterior),
        "ks": num(p.ks),
        "ks_critical": num(p.ks_critical),
        "moved": p.moved,
        "choices_counted": p.choice_counts.as_ref().map(|c| c.iter().map(|(v, f, a)| json!({"value": v, "feasible": f, "accepted": a})).collect::<Vec<_>>()),
    })
}

fn calibration_json(c: &CalibrationResult) -> Value {
    json!({
        "paper": c.paper,
        "id": c.def.id,
        "text": c.def.text,
        "source": c.def.source,
        "band": num(c.def.band),
        "band_source": c.def.band_source,
        "tolerance": num(c.def.tolerance),
        "min_accepted": c.def.min_accepted,
        "targets": c.def.targets.iter().map(|t| json!({"ref": t.reference, "value": t.value.map(num), "lost": t.lost})).collect::<Vec<_>>(),
        "candidates": c.candidates,
        "simulated": c.simulated,
        "accepted": c.accepted.len(),
        "accepted_draws": c.accepted,
        "acceptance_rate": num(c.acceptance_rate),
        "ess": num(c.ess),
        "untestable": c.untestable,
        "closest": c.closest.iter().map(|k| json!({
            "index": k.index,
            "distance": num(k.distance),
            "targets": k.targets.iter().map(|t| json!({"ref": t.reference, "paper": t.paper.map(num), "ours": t.ours.map(num), "distance": num(t.distance), "run": !t.distance.is_nan()})).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
        "posterior": c.posterior.iter().map(posterior_json).collect::<Vec<_>>(),
    })
}

impl Ledger {
    /// The calibration of `paper`, if it has one.
    pub fn calibration(&self, paper: &str) -> Option<&CalibrationResult> {
        self.calibrations.iter().find(|c| c.paper == paper)
    }

    /// `claims.json` (no wall time, no command line: the same draws give the
    /// same bytes, sharded or not).
    pub fn to_json(&self) -> Value {
        let claims: Vec<Value> = self
            .claims
            .iter()
            .map(|c| {
                let mut v = json!({
                    "id": c.def.id,
                    "paper": c.paper,
                    "text": c.def.text,
                    "source": c.def.source,
                    "study": c.def.study,
                    "statistic": c.def.describe,
                    "kind": c.def.statistic,
                    "num": c.def.num,
                    "den": c.def.den,
                    "refs": c.def.refs,
                    "paper_value": c.def.paper_value.map(num),
                    "test": {"rule": c.test.describe(), "meaning": c.def.test.meaning},
                    "equivalence": c.band.map(|(lo, hi)| json!({"band": [num(lo), num(hi)], "source": c.def.equivalence_source})),
                    "calibration_target": c.calibration_target,
                });
                let prior = judgement_json(&c.prior);
                for (k, x) in prior.as_object().expect("an object") {
                    v[k] = x.clone();
                }
                v["calibrated"] = match (&c.calibrated, self.calibration(&c.paper)) {
                    (Some(j), Some(cal)) => {
                        let mut x = judgement_json(j);
                        x["calibration"] = json!(cal.def.id);
                        x["acceptance_rate"] = num(cal.acceptance_rate);
                        x["ess"] = num(cal.ess);
                        let ids: BTreeSet<&str> = self
                            .unknowns
                            .get(&format!("{}/{}", c.paper, c.def.study))
                            .map(|u| u.iter().map(|x| x.id.as_str()).collect())
                            .unwrap_or_default();
                        x["posterior"] = json!(cal
                            .posterior
                            .iter()
                            .filter(|p| ids.contains(p.unknown.id.as_str()))
                            .map(posterior_json)
                            .collect::<Vec<_>>());
                        x
                    }
                    _ => Value::Null,
                };
                v
            })
            .collect();
        let mut out = json!({
            "claims": claims,
            "generator": "neuroctl claims",
            "version": self.spec.version,
            "paper": self.spec.paper,
            "samples": self.spec.samples,
            "seed": self.spec.seed,
            "quick": self.spec.quick,
            "smoke": self.spec.quick,
            "only": self.spec.only,
            "definitions": self.spec.definitions,
            "references": self.references,
            "verdict_rule": VERDICT_RULE,
            "effect_rule": EFFECT_RULE,
            "sensitivity_measure": SENSITIVITY_MEASURE,
            "feasibility_rule": FEASIBILITY_RULE,
            "calibration_rule": CALIBRATION_RULE,
            "studies": self.studies.iter().map(|s| json!({
                "paper": s.paper,
                "id": s.id,
                "scenario": s.scenario,
                "candidates": s.candidates,
                "draws": s.prior.draws,
                "feasible": s.prior.feasible,
                "infeasible": s.prior.infeasible,
                "infeasible_total": s.prior.infeasible_total,
                "pool": {"draws": s.pool.draws, "feasible": s.pool.feasible, "infeasible": s.pool.infeasible, "infeasible_total": s.pool.infeasible_total},
                "rules": s.rules.iter().map(|r| json!({"rule": r.rule, "text": r.text})).collect::<Vec<_>>(),
            })).collect::<Vec<_>>(),
            "calibrations": self.calibrations.iter().map(calibration_json).collect::<Vec<_>>(),
            "unknowns": self.unknowns,
            "not_drawn": self.not_drawn.iter().map(|(p, id, keys, kind, why)| json!({
                "paper": p, "id": id, "keys": keys, "status": kind, "why": why,
            })).collect::<Vec<_>>(),
        });
        if let Some(plant) = &self.spec.plant {
            out["plant"] = plant.clone();
        }
        out
    }

    /// The `claims.json` text.
    pub fn to_json_string(&self) -> String {
        let mut s = serde_json::to_string_pretty(&self.to_json()).expect("a JSON value serializes");
        s.push('\n');
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::defs::TestDef;
    use crate::ledger::RunRecord;
    use neuroctl_sim::rng::Rng;

    fn run_with(e: Option<f64>) -> RunRecord {
        RunRecord {
            status: if e.is_some() { "ok" } else { "fault" }.into(),
            reason: None,
            seed: Some(1),
            values: vec![],
            observables: [("e".to_string(), e)].into_iter().collect(),
            digest: String::new(),
        }
    }

    /// A synthetic study: per draw the unknown `u` and the error `e` of
    /// variants `a` and `b` (`None`: lost / faulted).
    fn study(draws: &[(f64, Option<f64>, Option<f64>)]) -> StudyRecord {
        StudyRecord {
            paper: "t".into(),
            id: "s".into(),
            scenario: "x".into(),
            unknowns: vec![Unknown {
                id: "u".into(),
                keys: vec!["k.u".into()],
                dist: "uniform:0:1".into(),
                estimate: None,
                source: "test".into(),
                variants: None,
                choices: None,
                scope: "paper".into(),
                truncate: None,
            }],
            rules: vec![],
            candidates: draws.len(),
            draws: draws
                .iter()
                .enumerate()
                .map(|(i, (u, a, b))| DrawRecord {
                    index: i,
                    seed: i as u64,
                    values: vec![*u],
                    invalid: None,
                    rules: vec![],
                    runs: [("a".to_string(), run_with(*a)), ("b".to_string(), run_with(*b))].into_iter().collect(),
                })
                .collect(),
        }
    }

    /// "b's error over a's > 1" with an equivalence band [0.95, 1.05].
    fn claim(paper_value: Option<f64>) -> ClaimDef {
        ClaimDef {
            id: "T".into(),
            text: String::new(),
            source: String::new(),
            study: "s".into(),
            statistic: Kind::Ratio,
            num: vec!["b:e".into()],
            den: vec!["a:e".into()],
            refs: vec![],
            describe: String::new(),
            paper_value,
            test: TestDef { op: ">".into(), value: Some(1.0), lo: None, hi: None, meaning: String::new() },
            equivalence: Some(vec![0.95, 1.05]),
            equivalence_source: Some("test".into()),
        }
    }

    fn verdict_of(c: &ClaimDef, s: &StudyRecord) -> Judgement {
        let all: Vec<usize> = (0..s.draws.len()).collect();
        judge(c, &c.parsed_test().unwrap(), c.band().unwrap(), s, &all, &all)
    }

    /// 64 draws of a noisy error: u uniform, e_a = e^{0.3 z}.
    fn draws(n: usize, seed: u64, f: impl Fn(f64, f64) -> (Option<f64>, Option<f64>)) -> StudyRecord {
        let mut rng = Rng::new(seed);
        let rows: Vec<(f64, Option<f64>, Option<f64>)> = (0..n)
            .map(|_| {
                let u = rng.uniform();
                let ea = (0.3 * rng.normal()).exp();
                let (a, b) = f(u, ea);
                (u, a, b)
            })
            .collect();
        study(&rows)
    }

    #[test]
    fn identical_controllers_are_no_difference() {
        let s = draws(64, 1, |_, e| (Some(e), Some(e)));
        let j = verdict_of(&claim(Some(2.0)), &s);
        assert_eq!(j.verdict, Verdict::NoDifference, "{}", j.reason);
        assert_eq!((j.counts.compared, j.counts.both_lost), (64, 0));
        // The paper's 2 lies above our [1, 1].
        assert_eq!(j.effect, Effect::Smaller);
    }

    #[test]
    fn when_both_always_lose_the_claim_is_untestable_never_fails() {
        let s = draws(64, 2, |_, _| (None, None));
        let j = verdict_of(&claim(None), &s);
        assert_eq!(j.verdict, Verdict::Untestable, "{}", j.reason);
        assert_eq!((j.counts.both_lost, j.counts.compared), (64, 0));
        assert_eq!(j.counts.faulted["a"], 1.0);
        assert_eq!(j.counts.faulted["b"], 1.0);
        // Both lost in 33 of 64 draws, b worse in the rest (the rest alone
        // would fail the claim): untestable, not fails.
        let s = draws(64, 3, |u, e| if u < 0.0 { (None, None) } else { (Some(e), Some(0.5 * e)) });
        assert_eq!(verdict_of(&claim(None), &s).verdict, Verdict::Fails);
        let rows: Vec<(f64, Option<f64>, Option<f64>)> =
            (0..64).map(|i| if i < 33 { (0.1, None, None) } else { (0.2, Some(1.0), Some(0.5)) }).collect();
        let j = verdict_of(&claim(None), &study(&rows));
        assert_eq!(j.verdict, Verdict::Untestable, "{}", j.reason);
        // Both lost in a minority: excluded, the rest decides (holds here).
        let rows: Vec<(f64, Option<f64>, Option<f64>)> =
            (0..64).map(|i| if i < 20 { (0.1, None, None) } else { (0.2, Some(1.0), Some(3.0)) }).collect();
        let j = verdict_of(&claim(None), &study(&rows));
        assert_eq!(j.verdict, Verdict::Holds, "{}", j.reason);
        assert_eq!((j.counts.both_lost, j.counts.compared), (20, 44));
        // The ratio of two losses is no number (never 1).
        assert_eq!(log_ratio(&[f64::INFINITY], &[f64::INFINITY]), None);
        assert_eq!(log_ratio(&[f64::INFINITY], &[2.0]), Some(f64::INFINITY));
        assert_eq!(log_ratio(&[2.0], &[f64::INFINITY]), Some(f64::NEG_INFINITY));
    }

    #[test]
    fn a_noisy_double_error_holds_consistent_with_2_and_smaller_than_4() {
        // b's error is 2 × a's × e^{0.1 z}: the ratio's 90 % interval is
        // about 2 · e^{±0.16} = [1.7, 2.35].
        let mut rng = Rng::new(9);
        let noise: Vec<f64> = (0..64).map(|_| (0.1 * rng.normal()).exp()).collect();
        let k = std::cell::Cell::new(0usize);
        let s = draws(64, 4, |_, e| {
            let i = k.get();
            k.set(i + 1);
            (Some(e), Some(2.0 * e * noise[i]))
        });
        let j = verdict_of(&claim(Some(2.0)), &s);
        assert_eq!(j.verdict, Verdict::Holds, "{}", j.reason);
        assert_eq!(j.effect, Effect::Consistent);
        let iv = j.ours.unwrap();
        assert!(iv.p05 > 1.5 && iv.p95 < 2.6, "{iv:?}");
        assert_eq!(verdict_of(&claim(Some(4.0)), &s).effect, Effect::Smaller);
        assert_eq!(verdict_of(&claim(Some(1.2)), &s).effect, Effect::Larger);
    }

    #[test]
    fn depends_names_the_unknown_that_decides_and_an_undecided_interval_is_untestable() {
        // b better than a exactly when u > 0.5.
        let s = draws(96, 5, |u, e| (Some(e), Some(if u > 0.5 { 2.0 * e } else { 0.5 * e })));
        let j = verdict_of(&claim(None), &s);
        assert_eq!(j.verdict, Verdict::Depends, "{}", j.reason);
        let d = &j.deciding[0];
        assert_eq!(d.unknown, "u");
        assert!(d.holds_for.iter().all(|r| r.0 > 0.5), "{:?}", d.holds_for);
        assert!(d.fails_for.iter().all(|r| r.1 <= 0.5), "{:?}", d.fails_for);
        // The same spread with no unknown behind it (the seed's noise):
        // nothing decides it, so it is not "depends".
        let s = draws(96, 6, |_, e| (Some(e), Some(e * (1.5 * (e - 1.0)).exp())));
        let j = verdict_of(&claim(None), &s);
        let iv = j.ours.unwrap();
        assert!(iv.p05 < 1.0 && iv.p95 > 1.0, "{iv:?}");
        assert_eq!(j.verdict, Verdict::Untestable, "{}", j.reason);
        assert!(j.reason.starts_with("undecided"), "{}", j.reason);
    }

    #[test]
    fn statistics_follow_the_infinity_rules() {
        let mk = |a: &[(&str, Option<f64>)], b: &[(&str, Option<f64>)]| {
            let run = |o: &[(&str, Option<f64>)]| RunRecord {
                status: "ok".into(),
                reason: None,
                seed: None,
                values: vec![],
                observables: o.iter().map(|(k, v)| (k.to_string(), *v)).collect(),
                digest: String::new(),
            };
            DrawRecord {
                index: 0,
                seed: 1,
                values: vec![],
                invalid: None,
                rules: vec![],
                runs: [("a".to_string(), run(a)), ("b".to_string(), run(b))].into_iter().collect(),
            }
        };
        let d = mk(
            &[("e@1", Some(4.0)), ("e@2", None), ("e@3", Some(1.0))],
            &[("e@1", Some(2.0)), ("e@2", None), ("e@3", None)],
        );
        let c = |kind, num: &[&str], den: &[&str], refs: &[&str]| {
            let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
            ClaimDef { statistic: kind, num: s(num), den: s(den), refs: s(refs), ..claim(None) }
        };
        assert!((statistic(&c(Kind::Ratio, &["a:e@1"], &["b:e@1"], &[]), &d).unwrap() - 2.0).abs() < 1e-12);
        assert_eq!(statistic(&c(Kind::Ratio, &["b:e@3"], &["a:e@3"], &[]), &d), Some(f64::INFINITY));
        assert_eq!(statistic(&c(Kind::Ratio, &["a:e@3"], &["b:e@3"], &[]), &d), Some(0.0));
        assert_eq!(statistic(&c(Kind::Ratio, &["a:e@2"], &["b:e@2"], &[]), &d), None);
        assert_eq!(statistic(&c(Kind::Ratio, &["zz:e@1"], &["a:e@1"], &[]), &d), Some(f64::INFINITY));
        assert_eq!(statistic(&c(Kind::Holds, &[], &[], &["a:e@1", "a:e@3"]), &d), Some(1.0));
        assert_eq!(statistic(&c(Kind::Holds, &[], &[], &["a:e@1", "a:e@2"]), &d), Some(0.0));
        // worst factor: the pair lost on both sides is skipped.
        let wf = c(Kind::WorstFactor, &["a:e@1", "a:e@2"], &["b:e@1", "b:e@2"], &[]);
        assert!((statistic(&wf, &d).unwrap() - 2.0).abs() < 1e-12);
        assert_eq!(statistic(&c(Kind::WorstFactor, &["a:e@2"], &["b:e@2"], &[]), &d), None);
        let gm = c(Kind::GeomeanRatio, &["a:e@1", "b:e@1"], &["b:e@1", "b:e@1"], &[]);
        assert!((statistic(&gm, &d).unwrap() - 2f64.sqrt()).abs() < 1e-12);
        // +∞ and −∞ pairs: each lost what the other held: excluded.
        let mixed = c(Kind::GeomeanRatio, &["b:e@3", "a:e@3"], &["a:e@3", "b:e@3"], &[]);
        assert_eq!(statistic(&mixed, &d), None);
        assert_eq!(statistic(&c(Kind::Max, &[], &[], &["a:e@1", "a:e@3"]), &d), Some(4.0));
        assert_eq!(statistic(&c(Kind::Value, &[], &[], &["a:e@2"]), &d), Some(f64::INFINITY));
        assert_eq!(statistic(&c(Kind::Value, &[], &[], &["b:e@1"]), &d), Some(2.0));
        assert_eq!(num(f64::INFINITY), json!("inf"));
        assert_eq!(num(f64::NAN), Value::Null);
    }
}
