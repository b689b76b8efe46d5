//! Running the draws (in parallel, sharded), merging shards and checking
//! them against their plan: which candidate draws are feasible, which form
//! the prior ledger, which the calibration accepts, and which runs each
//! needs.
//!
//! ```text
//! candidates      C = pool × N per paper (pool: the paper's [calibration]; N: --samples)
//! feasible        every feasibility rule of the study's rig holds (the rig loads)
//! prior set P_s   the first N feasible candidates of study s (rejection: the count of
//!                 the infeasible ones before them is kept)
//! prior runs      P_s: every variant
//! stages          a candidate feasible for every target study runs the target variants
//!                 (the baseline) one target study at a time, in the order the targets
//!                 list them, and stops as soon as a target misses (d > tolerance)
//! accepted        the targets' distance ≤ tolerance (abc.rs): every variant of each
//!                 judged study it is feasible for
//! ```
//!
//! An infeasible candidate is never simulated; a candidate whose baseline
//! misses the calibration runs nothing more.

use std::collections::{BTreeMap, BTreeSet};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::abc::{self, TargetOutcome};
use super::defs::{fnv1a64, CalibrationDef, Definitions, PaperDefs};
use super::plan::{plan_study, StudyPlan, Unknown};
use neuroctl_sim::system::Bound;

/// Everything that defines a ledger run (shards must agree on it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LedgerSpec {
    /// `a`, `b` or `all`.
    pub paper: String,
    /// Feasible draws per study in the prior ledger.
    pub samples: usize,
    /// The ledger seed.
    pub seed: u64,
    /// Shortened scenarios: a smoke test.
    pub quick: bool,
    /// Digest of every definitions file.
    pub definitions: BTreeMap<String, String>,
    /// neuroctl's version.
    pub version: String,
    /// Only these claims (`--claims`); empty: all.
    #[serde(default)]
    pub only: Vec<String>,
    /// The identified plant the studies ran on (`--plant`), its provenance
    /// and priors ([`crate::identified`]); none: the papers' priors.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plant: Option<serde_json::Value>,
}

/// One run of one variant in one draw.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// "ok", "fault", or "invalid" (the drawn values failed validation).
    pub status: String,
    /// The fault or validation message.
    pub reason: Option<String>,
    /// `sim.seed` as the run's scenario held it (none when invalid).
    pub seed: Option<u64>,
    /// The unknowns' values as the run's scenario held them (the pairing check).
    pub values: Vec<Option<f64>>,
    /// The observables (`null` when absent).
    pub observables: BTreeMap<String, Option<f64>>,
    /// FNV-1a of the record (with its study, draw and variant): a merge
    /// refuses a record edited after its run.
    pub digest: String,
}

/// One feasibility rule on one rig.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RuleRecord {
    /// Its id.
    pub rule: String,
    /// The value it tests (`null`: not computable).
    pub value: Option<f64>,
    /// The limit.
    pub limit: Option<f64>,
    /// How they compare.
    pub bound: Bound,
    /// The rule holds.
    pub ok: bool,
}

/// One candidate draw of a study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DrawRecord {
    /// Index among the candidates.
    pub index: usize,
    /// The runs' `sim.seed`.
    pub seed: u64,
    /// The unknowns' values (a choice: its index).
    pub values: Vec<f64>,
    /// Why the rig does not load (its drawn values fail a check): infeasible.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub invalid: Option<String>,
    /// The feasibility rules on the rig.
    pub rules: Vec<RuleRecord>,
    /// Variant id → its run (none for an infeasible draw).
    pub runs: BTreeMap<String, RunRecord>,
}

impl DrawRecord {
    /// The rig loads and every rule holds.
    pub fn feasible(&self) -> bool {
        self.invalid.is_none() && self.rules.iter().all(|r| r.ok)
    }
}

/// A feasibility rule's text, once per study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RuleText {
    /// Its id.
    pub rule: String,
    /// The rule in words.
    pub text: String,
}

/// One study's candidate draws.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyRecord {
    /// `a` or `b`.
    pub paper: String,
    /// The study id.
    pub id: String,
    /// Its scenario.
    pub scenario: String,
    /// Its unknowns, in the order of `values`.
    pub unknowns: Vec<Unknown>,
    /// Its rig's feasibility rules.
    pub rules: Vec<RuleText>,
    /// Candidates of the whole ledger (a shard holds a slice).
    pub candidates: usize,
    /// The draws, by index.
    pub draws: Vec<DrawRecord>,
}

/// `draws.json`: the raw material of a ledger (or of one shard of it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Draws {
    /// What defines the run.
    pub spec: LedgerSpec,
    /// `"I/N"` for a shard.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub shard: Option<String>,
    /// Per study.
    pub studies: Vec<StudyRecord>,
}

/// The candidates of a paper: `pool × samples` (pool 1 without a
/// calibration, unless the paper's `pool` says otherwise).
pub fn candidates(p: &PaperDefs, samples: usize) -> usize {
    p.claims.calibration.as_ref().map_or(p.pool.unwrap_or(1), |c| c.pool) * samples
}

/// One paper's planned studies.
#[derive(Debug, Clone)]
pub struct PaperPlan {
    /// The paper's definitions.
    pub defs: PaperDefs,
    /// Candidates per study.
    pub candidates: usize,
    /// Its studies, in file order.
    pub studies: Vec<StudyPlan>,
}

impl PaperPlan {
    /// The calibration, if the paper has one.
    pub fn calibration(&self) -> Option<&CalibrationDef> {
        self.defs.claims.calibration.as_ref()
    }

    /// The index of study `id`.
    pub fn study(&self, id: &str) -> Option<usize> {
        self.studies.iter().position(|s| s.def.id == id)
    }

    /// The target studies of the calibration and, per study, the target
    /// variants (the baseline runs the distance needs).
    pub fn target_variants(&self) -> BTreeMap<usize, BTreeSet<String>> {
        self.stages().into_iter().collect()
    }

    /// The calibration's stages: its target studies in the order their
    /// first target is listed, each with its target variants. A candidate
    /// runs a stage only while the targets of the stages before it are
    /// within the tolerance (the distance is a maximum: once one target
    /// misses, the candidate is rejected whatever the others give).
    pub fn stages(&self) -> Vec<(usize, BTreeSet<String>)> {
        let mut out: Vec<(usize, BTreeSet<String>)> = Vec::new();
        for t in self.calibration().iter().flat_map(|c| &c.targets) {
            if let Some((st, r)) = t.split() {
                if let (Some(s), Some((v, _))) = (self.study(st), r.split_once(':')) {
                    match out.iter_mut().find(|(x, _)| *x == s) {
                        Some((_, vs)) => {
                            vs.insert(v.to_string());
                        }
                        None => out.push((s, [v.to_string()].into_iter().collect())),
                    }
                }
            }
        }
        out
    }
}

/// The distance of a candidate over the targets of the studies `done`
/// only (a lower bound of its distance: the distance is their maximum).
pub fn partial_distance(
    plan: &PaperPlan,
    cal: &CalibrationDef,
    done: &BTreeSet<usize>,
    runs: &dyn Fn(usize, &str) -> Option<f64>,
) -> f64 {
    cal.targets
        .iter()
        .filter(|t| t.split().and_then(|(st, _)| plan.study(st)).is_some_and(|s| done.contains(&s)))
        .map(|t| abc::target_distance(t, target_value(plan, runs, &t.reference), cal.band))
        .fold(0.0, f64::max)
}

/// Plans every study of the selected papers.
pub fn plan_all(defs: &Definitions, spec: &LedgerSpec) -> Result<Vec<PaperPlan>, String> {
    let mut plans = Vec::new();
    for p in defs.select(&spec.paper) {
        let c = candidates(p, spec.samples);
        let studies = p
            .claims
            .studies
            .iter()
            .map(|s| plan_study(p, s, c, spec.seed, spec.quick))
            .collect::<Result<Vec<_>, _>>()?;
        plans.push(PaperPlan { defs: p.clone(), candidates: c, studies });
    }
    Ok(plans)
}

/// A number for a rule record: finite or none.
fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// One rig's feasibility: its rules, and why it does not load (if it does not).
pub type RigCheck = (Vec<RuleRecord>, Option<String>);

/// The feasibility of every candidate of every study of `plan`:
/// `[study][candidate]`.
pub fn feasibility(plan: &PaperPlan) -> Vec<Vec<RigCheck>> {
    let cells: Vec<(usize, usize)> =
        (0..plan.studies.len()).flat_map(|s| (0..plan.candidates).map(move |i| (s, i))).collect();
    let out: Vec<RigCheck> = cells
        .par_iter()
        .map(|&(s, i)| {
            let st = &plan.studies[s];
            match st.feasibility(&st.draws[i]) {
                Ok(rules) => (
                    rules
                        .iter()
                        .map(|f| RuleRecord {
                            rule: f.rule.clone(),
                            value: finite(f.value),
                            limit: finite(f.limit),
                            bound: f.bound,
                            ok: f.ok(),
                        })
                        .collect(),
                    None,
                ),
                Err(e) => (Vec::new(), Some(e)),
            }
        })
        .collect();
    let mut it = out.into_iter();
    (0..plan.studies.len()).map(|_| it.by_ref().take(plan.candidates).collect()).collect()
}

/// The rule texts of a study: from the first candidate whose rig loads.
fn rule_texts(st: &StudyPlan) -> Vec<RuleText> {
    st.draws
        .iter()
        .find_map(|d| st.feasibility(d).ok())
        .map(|r| r.into_iter().map(|f| RuleText { rule: f.rule, text: f.text }).collect())
        .unwrap_or_default()
}

/// The size of each study's prior set: the ledger's `samples`, or the
/// study's `draws` when smaller.
pub fn study_sizes(plan: &PaperPlan, samples: usize) -> Vec<usize> {
    plan.studies.iter().map(|st| st.def.draws.map_or(samples, |d| d.min(samples))).collect()
}

/// The prior set of each study: the first `n[s]` feasible candidates, and
/// the number of candidates examined to find them (all when fewer are
/// feasible).
pub fn prior_sets(feasible: &[Vec<bool>], sizes: &[usize]) -> Vec<(BTreeSet<usize>, usize)> {
    feasible
        .iter()
        .zip(sizes)
        .map(|(f, &n)| {
            let mut set = BTreeSet::new();
            let mut examined = f.len();
            for (i, ok) in f.iter().enumerate() {
                if set.len() == n {
                    examined = i;
                    break;
                }
                if *ok {
                    set.insert(i);
                }
            }
            (set, examined)
        })
        .collect()
}

/// A target's value in candidate `i`: the observable of the target
/// study's run, `None` when lost, faulted or not run.
pub fn target_value(plan: &PaperPlan, runs: &dyn Fn(usize, &str) -> Option<f64>, reference: &str) -> Option<f64> {
    let (st, r) = reference.split_once('/')?;
    runs(plan.study(st)?, r)
}

/// The calibration outcome of one candidate: its targets and distance. A
/// target whose run was not made (the candidate stopped at an earlier
/// stage) has a NaN distance and does not count: the distance is then
/// that of the stages run, already above the tolerance.
pub fn candidate_distance(
    plan: &PaperPlan,
    cal: &CalibrationDef,
    runs: &dyn Fn(usize, &str) -> Option<f64>,
    ran: &dyn Fn(usize, &str) -> bool,
) -> (f64, Vec<TargetOutcome>) {
    let outcomes: Vec<TargetOutcome> = cal
        .targets
        .iter()
        .map(|t| {
            let made = t
                .split()
                .and_then(|(st, r)| Some((plan.study(st)?, r.split_once(':')?.0)))
                .is_some_and(|(s, v)| ran(s, v));
            let ours = target_value(plan, runs, &t.reference);
            TargetOutcome {
                reference: t.reference.clone(),
                paper: t.value,
                ours,
                distance: if made { abc::target_distance(t, ours, cal.band) } else { f64::NAN },
            }
        })
        .collect();
    (abc::distance(&outcomes), outcomes)
}

/// The value of `VARIANT:OBSERVABLE` in a draw record (`None`: absent).
pub fn observable(d: &DrawRecord, r: &str) -> Option<f64> {
    let (v, m) = r.split_once(':')?;
    d.runs.get(v)?.observables.get(m).copied().flatten()
}

/// What a paper's candidates need, given their feasibility and (for phase
/// 2) the phase-1 runs: per study and candidate the variants to run.
#[derive(Debug, Clone, PartialEq)]
pub struct Selection {
    /// `[study]`: the prior set and the candidates examined for it.
    pub prior: Vec<(BTreeSet<usize>, usize)>,
    /// `[study][candidate]`: feasible.
    pub feasible: Vec<Vec<bool>>,
    /// Candidates feasible for every target study (the calibration's pool).
    pub calibrated_pool: BTreeSet<usize>,
}

impl Selection {
    /// The selection of `plan` from its feasibility.
    pub fn new(plan: &PaperPlan, feasible: Vec<Vec<bool>>, samples: usize) -> Self {
        let prior = prior_sets(&feasible, &study_sizes(plan, samples));
        let targets = plan.target_variants();
        let calibrated_pool = if plan.calibration().is_some() {
            (0..plan.candidates).filter(|&i| targets.keys().all(|&s| feasible[s][i])).collect()
        } else {
            BTreeSet::new()
        };
        Self { prior, feasible, calibrated_pool }
    }

    /// The variants of study `s` the prior ledger runs in candidate `i`.
    pub fn prior_runs(&self, plan: &PaperPlan, s: usize, i: usize) -> BTreeSet<String> {
        if self.prior[s].0.contains(&i) {
            plan.studies[s].def.variants.iter().map(|v| v.id.clone()).collect()
        } else {
            BTreeSet::new()
        }
    }

    /// Every run candidate `i` needs, per study, given the runs made so
    /// far (`runs`: an observable of a study's run, `None` when absent):
    /// the prior ledger's; then the calibration's stages while its targets
    /// stay within the tolerance; then, accepted, every variant of each
    /// judged study the candidate is feasible for. Returns the runs and
    /// whether the candidate is accepted; a stage whose runs are missing
    /// from `runs` ends the walk (its decision is not known yet).
    pub fn expected(
        &self,
        plan: &PaperPlan,
        i: usize,
        runs: &dyn Fn(usize, &str) -> Option<f64>,
        ran: &dyn Fn(usize, &str) -> bool,
    ) -> (Vec<BTreeSet<String>>, Option<bool>) {
        let mut want: Vec<BTreeSet<String>> = (0..plan.studies.len()).map(|s| self.prior_runs(plan, s, i)).collect();
        let Some(cal) = plan.calibration() else { return (want, Some(false)) };
        if !self.calibrated_pool.contains(&i) {
            return (want, Some(false));
        }
        let mut done = BTreeSet::new();
        for (s, vars) in plan.stages() {
            want[s].extend(vars.iter().cloned());
            if !vars.iter().all(|v| ran(s, v)) {
                return (want, None);
            }
            done.insert(s);
            if partial_distance(plan, cal, &done, runs) > cal.tolerance {
                return (want, Some(false));
            }
        }
        for (s, w) in want.iter_mut().enumerate() {
            if cal.judges(&plan.studies[s].def.id) && self.feasible[s][i] {
                w.extend(plan.studies[s].def.variants.iter().map(|v| v.id.clone()));
            }
        }
        (want, Some(true))
    }
}

/// The digest of a run record (module docs of [`RunRecord::digest`]).
pub fn run_digest(study: &str, index: usize, variant: &str, r: &RunRecord) -> String {
    let obs = serde_json::to_string(&r.observables).unwrap_or_default();
    let text = format!(
        "{study}/{index}/{variant}/{:?}/{}/{:?}/{:?}/{obs}",
        r.seed,
        r.status,
        r.reason,
        r.values.iter().map(|v| v.map(f64::to_bits)).collect::<Vec<_>>()
    );
    format!("{:016x}", fnv1a64(text.as_bytes()))
}

/// Runs variant `variant` of study plan `st` in its draw `d`.
pub fn run_one(st: &StudyPlan, d: usize, variant: &str) -> RunRecord {
    let draw = &st.draws[d];
    let rec = |status: &str, reason: Option<String>, seed, values, observables| {
        let mut r = RunRecord { status: status.into(), reason, seed, values, observables, digest: String::new() };
        r.digest = run_digest(&st.def.id, draw.index, variant, &r);
        r
    };
    let Some(v) = st.def.variants.iter().find(|v| v.id == variant) else {
        return rec("invalid", Some(format!("no variant `{variant}`")), None, Vec::new(), BTreeMap::new());
    };
    let invalid = |reason: String| (reason, None::<u64>);
    let scenario = st
        .drawn_overrides(draw, v)
        .map_err(invalid)
        .and_then(|ov| st.template.as_ref().map_err(|e| invalid(e.clone())).map(|t| (t, ov)))
        .and_then(|(t, ov)| t.instantiate(&ov).map_err(|e| invalid(super::plan::short_reason(&e.to_string()))));
    let s = match scenario {
        Ok(s) => s,
        Err((reason, _)) => return rec("invalid", Some(reason), None, Vec::new(), BTreeMap::new()),
    };
    let table = s.resolved_table();
    let seed = s.sim().seed;
    let values = st.read_back(&table);
    match neuroctl_sim::run(&s, Some(&v.controller)) {
        Ok((r, trace)) => {
            let obs = super::observe::observe(&s, &trace, &r.metrics);
            rec(r.status, r.fault.clone(), Some(seed), values, obs)
        }
        Err(e) => rec("invalid", Some(e.to_string()), Some(seed), values, BTreeMap::new()),
    }
}

/// Runs the draws of `shard` (all when `None`) of every study on `threads`
/// threads (0: all cores). `on_done(done, total)` is called as runs finish;
/// `cancel` stops before unstarted runs (the result is then partial).
pub fn run_draws<F>(
    defs: &Definitions,
    spec: &LedgerSpec,
    shard: Option<(usize, usize)>,
    threads: usize,
    cancel: &AtomicBool,
    on_done: F,
) -> Result<Draws, String>
where
    F: Fn(usize, usize) + Sync,
{
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().map_err(|e| e.to_string())?;
    pool.install(|| run_draws_in_pool(defs, spec, shard, cancel, &on_done))
}

type Work = (usize, usize, usize, String); // (paper, study, candidate, variant)

fn run_draws_in_pool(
    defs: &Definitions,
    spec: &LedgerSpec,
    shard: Option<(usize, usize)>,
    cancel: &AtomicBool,
    on_done: &(dyn Fn(usize, usize) + Sync),
) -> Result<Draws, String> {
    let plans = plan_all(defs, spec)?;
    let feas: Vec<Vec<Vec<RigCheck>>> = plans.iter().map(feasibility).collect();
    let selections: Vec<Selection> = plans
        .iter()
        .zip(&feas)
        .map(|(p, f)| {
            let ok = f
                .iter()
                .map(|st| st.iter().map(|(r, inv)| inv.is_none() && r.iter().all(|x| x.ok)).collect())
                .collect();
            Selection::new(p, ok, spec.samples)
        })
        .collect();
    let ranges: Vec<std::ops::Range<usize>> = plans
        .iter()
        .map(|p| shard.map(|s| neuroctl_sim::sweep::shard_range(p.candidates, s)).unwrap_or(0..p.candidates))
        .collect();
    let done = AtomicUsize::new(0);
    let total = AtomicUsize::new(0);
    let mut results: BTreeMap<(usize, usize, usize), BTreeMap<String, RunRecord>> = BTreeMap::new();
    let run = |work: &[Work], results: &mut BTreeMap<(usize, usize, usize), BTreeMap<String, RunRecord>>| {
        total.fetch_add(work.len(), Ordering::SeqCst);
        let out: Vec<Option<RunRecord>> = work
            .par_iter()
            .map(|(p, s, i, v)| {
                if cancel.load(Ordering::SeqCst) {
                    return None;
                }
                let r = run_one(&plans[*p].studies[*s], *i, v);
                on_done(done.fetch_add(1, Ordering::SeqCst) + 1, total.load(Ordering::SeqCst));
                Some(r)
            })
            .collect();
        for ((p, s, i, v), r) in work.iter().zip(out) {
            if let Some(r) = r {
                results.entry((*p, *s, *i)).or_default().insert(v.clone(), r);
            }
        }
    };
    // Rounds: every candidate's next runs, as far as its decisions are
    // known (the prior ledger's first; then a calibration stage at a time,
    // a candidate dropping out as soon as a target misses; then the
    // accepted candidates' remaining runs), until no candidate needs more.
    loop {
        let mut work: Vec<Work> = Vec::new();
        for (p, plan) in plans.iter().enumerate() {
            for i in ranges[p].clone() {
                let obs = |s: usize, r: &str| {
                    let (v, m) = r.split_once(':')?;
                    results.get(&(p, s, i))?.get(v)?.observables.get(m).copied().flatten()
                };
                let ran = |s: usize, v: &str| results.get(&(p, s, i)).is_some_and(|m| m.contains_key(v));
                let (want, _) = selections[p].expected(plan, i, &obs, &ran);
                for (s, vars) in want.iter().enumerate() {
                    for v in vars {
                        if !ran(s, v) {
                            work.push((p, s, i, v.clone()));
                        }
                    }
                }
            }
        }
        if work.is_empty() || cancel.load(Ordering::SeqCst) {
            break;
        }
        run(&work, &mut results);
    }
    let mut studies = Vec::new();
    for (p, plan) in plans.iter().enumerate() {
        for (s, st) in plan.studies.iter().enumerate() {
            let draws = ranges[p]
                .clone()
                .map(|i| {
                    let d = &st.draws[i];
                    let (rules, invalid) = feas[p][s][i].clone();
                    DrawRecord {
                        index: d.index,
                        seed: d.seed,
                        values: d.values.clone(),
                        invalid,
                        rules,
                        runs: results.remove(&(p, s, i)).unwrap_or_default(),
                    }
                })
                .collect();
            studies.push(StudyRecord {
                paper: plan.defs.paper.clone(),
                id: st.def.id.clone(),
                scenario: st.def.scenario.clone(),
                unknowns: st.unknowns.clone(),
                rules: rule_texts(st),
                candidates: plan.candidates,
                draws,
            });
        }
    }
    let shard = shard.map(|(i, n)| format!("{i}/{n}"));
    Ok(Draws { spec: spec.clone(), shard, studies })
}

/// Joins shards' draws into the whole: they must share the spec and be
/// exactly the shards 0 … N−1 of it (each labelled `I/N` with the same N,
/// every I once, each study holding exactly the draws of its slice).
pub fn merge(parts: Vec<Draws>) -> Result<Draws, String> {
    let first = parts.first().ok_or("claims-merge needs at least one shard")?;
    let spec = first.spec.clone();
    let mut count = None;
    let mut seen = BTreeSet::new();
    for p in &parts {
        let label = p.shard.as_deref().ok_or("a part is not a shard (it was run without --shard I/N)")?;
        let (i, n) =
            neuroctl_sim::sweep::parse_shard(label).map_err(|_| format!("shard label `{label}` is not I/N"))?;
        if *count.get_or_insert(n) != n {
            return Err(format!("shard {i}/{n} is of another split than {}", first.shard.as_deref().unwrap_or("")));
        }
        if !seen.insert(i) {
            return Err(format!("shard {i}/{n} is given twice"));
        }
        if p.spec == spec {
            for s in &p.studies {
                let want = neuroctl_sim::sweep::shard_range(s.candidates, (i, n));
                if !s.draws.iter().map(|d| d.index).eq(want.clone()) {
                    return Err(format!(
                        "shard {i}/{n}, study `{}`, holds {} draws, not exactly the {} of its slice {}..{}: it is incomplete or altered",
                        s.id,
                        s.draws.len(),
                        want.len(),
                        want.start,
                        want.end
                    ));
                }
            }
        }
    }
    let n = count.unwrap_or(1);
    let missing: Vec<String> = (0..n).filter(|i| !seen.contains(i)).map(|i| format!("{i}/{n}")).collect();
    if !missing.is_empty() {
        return Err(format!("shard(s) {} missing: a merge needs all {n} shards", missing.join(", ")));
    }
    let mut studies: Vec<StudyRecord> =
        first.studies.iter().map(|s| StudyRecord { draws: Vec::new(), ..s.clone() }).collect();
    let mut by: Vec<BTreeMap<usize, DrawRecord>> = vec![BTreeMap::new(); studies.len()];
    for p in &parts {
        if p.spec != spec {
            return Err(
                "shards come from different ledgers (paper, samples, seed, --quick, version or definitions differ)"
                    .into(),
            );
        }
        if p.studies.len() != studies.len()
            || p.studies
                .iter()
                .zip(&studies)
                .any(|(a, b)| a.id != b.id || a.unknowns != b.unknowns || a.rules != b.rules)
        {
            return Err("shards list different studies".into());
        }
        for (i, s) in p.studies.iter().enumerate() {
            for d in &s.draws {
                by[i].insert(d.index, d.clone());
            }
        }
    }
    for (s, m) in studies.iter_mut().zip(by) {
        s.draws = m.into_values().collect();
    }
    Ok(Draws { spec, shard: None, studies })
}

/// Checks draws (merged or not) against their plan, as `--resume` checks a
/// sweep's samples: every candidate's values, seed and feasibility are the
/// plan's; every run the selection asks for is there and no other; every
/// run ran with its draw's seed and values and its record has its digest.
pub fn verify(defs: &Definitions, draws: &Draws) -> Result<(), String> {
    let spec = &draws.spec;
    let plans = plan_all(defs, spec)?;
    let mut it = draws.studies.iter();
    for plan in &plans {
        let recs: Vec<&StudyRecord> = it.by_ref().take(plan.studies.len()).collect();
        if recs.len() != plan.studies.len() || recs.iter().zip(&plan.studies).any(|(r, s)| r.id != s.def.id) {
            return Err(format!("paper {}: the studies are not the plan's", plan.defs.paper));
        }
        let feas = feasibility(plan);
        for (s, (r, st)) in recs.iter().zip(&plan.studies).enumerate() {
            if r.candidates != plan.candidates || r.draws.len() != plan.candidates || r.unknowns != st.unknowns {
                return Err(format!("study `{}`: not the plan's {} candidates", r.id, plan.candidates));
            }
            for (d, pd) in r.draws.iter().zip(&st.draws) {
                let (rules, invalid) = &feas[s][pd.index];
                if d.index != pd.index || d.seed != pd.seed || d.values != pd.values {
                    return Err(format!(
                        "study `{}`, draw {}: its values or seed differ from the plan's",
                        r.id, d.index
                    ));
                }
                if &d.rules != rules || d.invalid.is_some() != invalid.is_some() {
                    return Err(format!("study `{}`, draw {}: its feasibility differs from the plan's", r.id, d.index));
                }
            }
        }
        let ok = recs.iter().map(|r| r.draws.iter().map(DrawRecord::feasible).collect()).collect();
        let sel = Selection::new(plan, ok, spec.samples);
        for i in 0..plan.candidates {
            let obs = |s: usize, r: &str| observable(&recs[s].draws[i], r);
            let ran = |s: usize, v: &str| recs[s].draws[i].runs.contains_key(v);
            let (wants, _) = sel.expected(plan, i, &obs, &ran);
            for (s, (r, st)) in recs.iter().zip(&plan.studies).enumerate() {
                let d = &r.draws[i];
                let want = &wants[s];
                let have: BTreeSet<String> = d.runs.keys().cloned().collect();
                if &have != want {
                    return Err(format!(
                        "study `{}`, draw {i}: runs {:?}, the plan asks for {:?}",
                        r.id,
                        have.iter().collect::<Vec<_>>(),
                        want.iter().collect::<Vec<_>>()
                    ));
                }
                for (v, run) in &d.runs {
                    if run.digest != run_digest(&r.id, i, v, run) {
                        return Err(format!("study `{}`, draw {i}, {v}: the record was edited after its run", r.id));
                    }
                    if run.status == "invalid" {
                        continue;
                    }
                    if run.seed != Some(d.seed) {
                        return Err(format!("study `{}`, draw {i}, {v}: ran with another seed", r.id));
                    }
                    let variant = st.def.variants.iter().find(|x| x.id == *v).expect("a planned variant");
                    for (u, unk) in st.unknowns.iter().enumerate() {
                        if st.holds_drawn(u, variant) && run.values.get(u).copied().flatten() != Some(d.values[u]) {
                            return Err(format!(
                                "study `{}`, draw {i}, {v}: ran with {} = {:?}, the draw's is {}",
                                r.id,
                                unk.id,
                                run.values.get(u).copied().flatten(),
                                d.values[u]
                            ));
                        }
                    }
                }
            }
        }
    }
    Ok(())
}

/// Re-runs the first run of `draws` (in study order) and compares it with
/// its record bit for bit: a forged record that kept its digest is caught
/// when it is this one. Returns the run checked (`study/index/variant`).
pub fn rerun_first(defs: &Definitions, draws: &Draws) -> Result<Option<String>, String> {
    let plans = plan_all(defs, &draws.spec)?;
    for plan in &plans {
        for st in &plan.studies {
            let Some(r) = draws.studies.iter().find(|r| r.paper == plan.defs.paper && r.id == st.def.id) else {
                continue;
            };
            for d in &r.draws {
                if let Some((v, run)) = d.runs.iter().next() {
                    let again = run_one(st, d.index, v);
                    if &again != run {
                        return Err(format!(
                            "study `{}`, draw {}, {v}: re-running it gives other observables than its record",
                            r.id, d.index
                        ));
                    }
                    return Ok(Some(format!("{}/{}/{}", r.id, d.index, v)));
                }
            }
        }
    }
    Ok(None)
}

/// The spec of a ledger run of this build (`only`: set it after `restrict`).
pub fn spec(defs: &Definitions, paper: &str, samples: usize, seed: u64, quick: bool) -> LedgerSpec {
    LedgerSpec {
        only: Vec::new(),
        plant: None,
        paper: paper.into(),
        samples,
        seed,
        quick,
        definitions: defs.digests.clone(),
        version: env!("CARGO_PKG_VERSION").into(),
    }
}
