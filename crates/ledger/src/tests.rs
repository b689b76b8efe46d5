//! Tests of the ledger's data and machinery (the statistics have theirs in
//! `stats.rs`, the per-draw statistics in `ledger.rs`).

use std::sync::atomic::AtomicBool;

use super::defs::{Definitions, FILES};
use super::ledger::{self, Draws};
use super::plan::plan_study;
use super::Verdict;

/// At least this many claims in all (the issue's floor).
const MIN_CLAIMS: usize = 12;

#[test]
fn the_definitions_parse_and_every_key_is_a_scenario_key_or_pending() {
    let d = Definitions::builtin().expect("the built-in claims and priors parse");
    assert_eq!(d.papers.iter().map(|p| p.paper.as_str()).collect::<Vec<_>>(), ["a", "b"]);
    let n: usize = d.papers.iter().map(|p| p.claims.claims.len()).sum();
    assert!(n >= MIN_CLAIMS, "{n} claims");
    // Every key of every non-pending prior and every variant override exists
    // in the scenario it applies to (as `neuroctl show` resolves it).
    d.check_keys().expect("every key exists");
    for p in &d.papers {
        assert!(p.claims.citation.reference.len() > 40, "paper {}: the full reference", p.paper);
        for q in p.priors.priors.iter().chain(p.claims.studies.iter().flat_map(|s| &s.priors)) {
            assert!(!q.source.trim().is_empty(), "prior {} has a source", q.id);
        }
        for c in &p.claims.claims {
            c.parsed_test().unwrap();
        }
    }
    for (name, _) in FILES {
        assert!(d.digests.contains_key(*name));
    }
}

#[test]
fn a_key_that_is_not_in_the_scenario_is_rejected_with_the_file_and_prior() {
    let bad: Vec<(String, String)> = FILES
        .iter()
        .map(|(n, t)| {
            let t = if *n == "priors-b.toml" {
                t.replacen("keys = [\"plant.coil_resistance_ohm\"]", "keys = [\"plant.coil_resistance\"]", 1)
            } else {
                t.to_string()
            };
            (n.to_string(), t)
        })
        .collect();
    let files: Vec<(&str, &str)> = bad.iter().map(|(a, b)| (a.as_str(), b.as_str())).collect();
    let d = Definitions::from_texts(&files).unwrap();
    let e = d.check_keys().unwrap_err().to_string();
    assert!(e.contains("coil-resistance") && e.contains("plant.coil_resistance"), "{e}");
    // A misspelt field is a parse error naming the file.
    let typo: Vec<(&str, String)> = FILES
        .iter()
        .map(|(n, t)| {
            (*n, if *n == "paper-b.toml" { t.replacen("paper_value", "paper_valu", 1) } else { t.to_string() })
        })
        .collect();
    let files: Vec<(&str, &str)> = typo.iter().map(|(a, b)| (*a, b.as_str())).collect();
    let e = Definitions::from_texts(&files).unwrap_err().to_string();
    assert!(e.contains("paper-b.toml"), "{e}");
}

/// The paired design: in a draw, every variant of a study gets the same
/// drawn values (except where a prior is limited to some variants) and the
/// same `sim.seed`; different draws get different values and seeds.
#[test]
fn both_controllers_of_a_draw_get_the_same_parameters_and_seed() {
    let d = Definitions::builtin().unwrap();
    for p in &d.papers {
        for s in &p.claims.studies {
            let plan = plan_study(p, s, 3, 7, false).unwrap();
            assert!(!plan.unknowns.is_empty());
            for draw in &plan.draws {
                let per: Vec<Vec<(String, String)>> =
                    s.variants.iter().map(|v| plan.overrides(draw, v).unwrap()).collect();
                for (v, ov) in s.variants.iter().zip(&per) {
                    assert_eq!(ov.last().unwrap(), &("sim.seed".to_string(), draw.seed.to_string()), "{}", v.id);
                    // The last drawn value that applies to this variant is
                    // the one it runs with (a later prior on the same key,
                    // e.g. a robustness study's, overrides an earlier one).
                    let applies = |u: usize| plan.unknowns[u].variants.as_ref().is_none_or(|vs| vs.contains(&v.id));
                    for (_, k, _) in &draw.params {
                        if v.set.contains_key(k) || v.scale.contains_key(k) {
                            continue;
                        }
                        let want = draw.params.iter().rev().find(|(u, kk, _)| kk == k && applies(*u)).map(|p| &p.2);
                        let got = ov.iter().rev().find(|(kk, _)| kk == k).map(|p| &p.1);
                        if let Some(want) = want {
                            assert_eq!(got, Some(want), "study {} variant {} key {k}", s.id, v.id);
                        }
                    }
                    // Two variants without limited priors and without their own
                    // settings of a key run with the same value of it.
                    if let [a, b, ..] = &per[..] {
                        for (k, x) in a.iter().filter(|(k, _)| k != "sim.seed") {
                            let own = |vv: &super::defs::VariantDef| vv.set.contains_key(k) || vv.scale.contains_key(k);
                            let limited =
                                draw.params.iter().any(|(u, kk, _)| kk == k && plan.unknowns[*u].variants.is_some());
                            if !own(&s.variants[0]) && !own(&s.variants[1]) && !limited {
                                let xb = b.iter().rev().find(|(kk, _)| kk == k).map(|p| &p.1);
                                let xa = a.iter().rev().find(|(kk, _)| kk == k).map(|p| &p.1);
                                assert_eq!(
                                    xa, xb,
                                    "study {}: {k} = {x} differs between {} and {}",
                                    s.id, s.variants[0].id, s.variants[1].id
                                );
                            }
                        }
                    }
                }
            }
            assert_ne!(plan.draws[0].seed, plan.draws[1].seed);
            assert_ne!(plan.draws[0].values, plan.draws[1].values);
            // The plan does not depend on the number of draws asked for.
            let more = plan_study(p, s, 5, 7, false).unwrap();
            assert_eq!(more.draws[..3], plan.draws[..]);
        }
    }
}

/// Draw i of a paper is one rig: every study of the paper draws the
/// paper's priors to the same values in draw i, with the same seed (a
/// study's own priors and the scenario-limited ones aside).
#[test]
fn every_study_of_a_paper_sees_the_same_rig_in_a_draw() {
    let d = Definitions::builtin().unwrap();
    for p in &d.papers {
        let plans: Vec<_> = p.claims.studies.iter().map(|s| plan_study(p, s, 4, 11, false).unwrap()).collect();
        let (first, rest) = plans.split_first().unwrap();
        for other in rest {
            for (i, (a, b)) in first.draws.iter().zip(&other.draws).enumerate() {
                assert_eq!(a.seed, b.seed, "paper {} draw {i}", p.paper);
                for (u, unk) in first.unknowns.iter().enumerate().filter(|(_, u)| u.scope == "paper") {
                    if let Some(v) = other.unknowns.iter().position(|x| x.id == unk.id) {
                        assert_eq!(a.values[u], b.values[v], "paper {} draw {i} prior {}", p.paper, unk.id);
                    }
                }
            }
        }
    }
}

/// A small ledger with known verdicts for the machinery tests: one cheap
/// study (the 1 Hz sine, shortened), the fixed PID three times — as is, as
/// itself again, and with four times the drawn sensor noise — and a
/// calibration on the PID's error.
fn small_defs() -> Definitions {
    let claims = r#"
[citation]
paper = "b"
reference = "a test paper whose reference is long enough to count as a full one"
docs = "docs/references.md#paper-b"
priors = "priors-b.toml"

[calibration]
id = "test"
text = "the PID's error on the sine"
source = "test"
pool = 2
band = 2.0
band_source = "test"
tolerance = 1.0
min_accepted = 1
  [[calibration.target]]
  ref = "sine/pid:ss_max_sq_err_mm2"
  value = 0.002

[[study]]
id = "sine"
scenario = "maglev-sine-1hz"
quick_set = { "sim.duration_s" = 2.5, "metrics.settle_s" = 0.5 }
  [[study.variant]]
  id = "pid"
  controller = "pid"
  [[study.variant]]
  id = "pid-again"
  controller = "pid"
  [[study.variant]]
  id = "pid-noisy"
  controller = "pid"
  scale = { "sensor.noise_v_rms" = 4.0 }

[[claim]]
id = "T1"
text = "the same controller twice"
source = "test"
study = "sine"
statistic = "ratio"
num = ["pid-again:ss_max_sq_err_mm2"]
den = ["pid:ss_max_sq_err_mm2"]
describe = "PID / PID"
test = { op = ">", value = 1.0, meaning = "better" }
equivalence = [0.95, 1.05]
equivalence_source = "test"

[[claim]]
id = "T2"
text = "four times the noise is worse"
source = "test"
study = "sine"
statistic = "ratio"
num = ["pid-noisy:ss_max_sq_err_mm2"]
den = ["pid:ss_max_sq_err_mm2"]
describe = "noisy PID / PID"
test = { op = ">", value = 1.0, meaning = "noise hurts" }
equivalence = [0.95, 1.05]
equivalence_source = "test"
"#;
    let priors = r#"
[citation]
paper = "b"
estimates = "docs/estimates.md"

[[prior]]
id = "noise"
keys = ["sensor.noise_v_rms"]
dist = "loguniform:0.0005:0.003"
source = "test"

[[prior]]
id = "mass"
keys = ["plant.mass_kg"]
dist = "scale:0.95:1.05"
source = "test"
"#;
    Definitions::from_texts(&[("paper-b.toml", claims), ("priors-b.toml", priors)]).unwrap()
}

/// The small ledger's verdicts are the known ones: the same controller
/// twice on the same draw is bit-identical (a ratio of exactly 1: no
/// difference, never "fails"); four times the sensor noise raises the
/// measured error in every draw (holds). The calibration accepts exactly
/// the candidates whose PID error lies within a factor 2 of 0.002 mm².
#[test]
fn a_small_fixed_study_gets_its_known_verdicts() {
    let defs = small_defs();
    let n = 6;
    let draws = run(&defs, n, None, 2);
    let l = super::evaluate(&defs, &draws).unwrap();
    let (t1, t2) = (&l.claims[0], &l.claims[1]);
    assert_eq!(t1.prior.verdict, Verdict::NoDifference, "{:?}", t1.prior);
    assert_eq!(t1.prior.ours.unwrap().p05, 1.0);
    assert_eq!(t1.prior.ours.unwrap().p95, 1.0);
    assert_eq!(t2.prior.verdict, Verdict::Holds, "{:?}", t2.prior);
    assert!(t2.prior.ours.unwrap().p05 > 2.0, "{:?}", t2.prior.ours);
    assert_eq!(t2.prior.counts.feasible, n);
    let cal = &l.calibrations[0];
    assert_eq!(cal.candidates, 2 * n);
    let s = &draws.studies[0];
    for d in s.draws.iter().filter(|d| d.feasible()) {
        let e = ledger::observable(d, "pid:ss_max_sq_err_mm2").unwrap();
        let inside = (0.001..=0.004).contains(&e);
        assert_eq!(cal.accepted.contains(&d.index), inside, "draw {}: {e}", d.index);
        // An accepted candidate runs every variant; a rejected one outside
        // the prior set only the baseline.
        let prior = t1.prior.draws.contains(&d.index);
        let runs = d.runs.len();
        assert_eq!(runs, if inside || prior { 3 } else { 1 }, "draw {}", d.index);
    }
    let calibrated = t2.calibrated.as_ref().unwrap();
    assert_eq!(calibrated.draws, cal.accepted);
}

fn run(defs: &Definitions, samples: usize, shard: Option<(usize, usize)>, threads: usize) -> Draws {
    let spec = ledger::spec(defs, "b", samples, 3, true);
    super::run_draws(defs, &spec, shard, threads, &AtomicBool::new(false), |_, _| {}).unwrap()
}

#[test]
fn sharded_then_merged_is_the_unsharded_ledger_byte_for_byte_for_any_thread_count() {
    let defs = small_defs();
    let n = 5;
    let whole = run(&defs, n, None, 2);
    assert_eq!(whole.studies[0].draws.len(), 2 * n);
    let parts: Vec<Draws> = (0..3).map(|i| run(&defs, n, Some((i, 3)), 1)).collect();
    assert_eq!(parts.iter().map(|p| p.studies[0].draws.len()).sum::<usize>(), 2 * n);
    // Issue 18: a missing, repeated or truncated shard is refused, never
    // merged into a smaller ledger.
    let missing = super::merge(vec![parts[0].clone(), parts[2].clone()]).unwrap_err();
    assert!(missing.contains("1/3") && missing.contains("missing"), "{missing}");
    assert!(super::merge(vec![parts[0].clone(), parts[0].clone(), parts[2].clone()]).is_err());
    let mut cut = parts[1].clone();
    cut.studies[0].draws.pop();
    assert!(super::merge(vec![parts[0].clone(), cut, parts[2].clone()]).is_err());
    let merged = super::merge(parts).unwrap();
    assert_eq!(merged, whole);
    let a = super::evaluate(&defs, &whole).unwrap().to_json_string();
    let b = super::evaluate(&defs, &merged).unwrap().to_json_string();
    assert!(a == b, "claims.json differs between sharded and unsharded");
    let one = run(&defs, n, None, 1);
    assert!(super::evaluate(&defs, &one).unwrap().to_json_string() == a, "claims.json depends on the thread count");
    // The ledger reads what it should: one claim, n draws, a verdict.
    let l = super::evaluate(&defs, &whole).unwrap();
    assert_eq!(l.claims.len(), 2);
    assert_eq!(l.claims[0].prior.counts.feasible, n);
    assert_eq!(l.claims[0].prior.values.len(), n);
    super::verify(&defs, &merged).unwrap();
    // Shards of different ledgers do not merge.
    let other = ledger::spec(&defs, "b", n, 4, true);
    let mut wrong = run(&defs, n, Some((0, 2)), 1);
    wrong.spec = other;
    assert!(super::merge(vec![run(&defs, n, Some((1, 2)), 1), wrong]).is_err());
}

/// The window study reads Table 1's window from the first cycle of a
/// three-cycle run: that cycle must be the one-cycle run, sample for sample.
#[test]
fn the_first_cycle_of_a_three_cycle_window_is_the_one_cycle_run() {
    // A segment time whose contour is not a whole number of samples (as the
    // segment-time prior draws them): 10 t = 15.1237 s. (Much faster
    // windows saturate the drives at the printed corners and fault.)
    let short = [("reference.window.segment_time_s".to_string(), "1.51237".to_string())];
    let mut one = short.to_vec();
    one.push(("sim.duration_s".into(), "15.1237".into()));
    let mut three = short.to_vec();
    three.extend([
        ("sim.duration_s".into(), format!("{:?}", 3.0 * 15.1237)),
        ("reference.window.cycles".into(), "3.0".into()),
    ]);
    let s1 = neuroctl_systems::load("xy-window", &one).unwrap();
    let s3 = neuroctl_systems::load("xy-window", &three).unwrap();
    let (r1, _) = neuroctl_sim::run(&s1, Some("rrnn-smc")).unwrap();
    let (r3, t3) = neuroctl_sim::run(&s3, Some("rrnn-smc")).unwrap();
    let o = super::observe::observe(&s3, &t3, &r3.metrics);
    assert_eq!(o["cycle_mean_um@1"], r1.metrics["mean_um"].as_f64());
    assert_eq!(o["cycle_std_um@1"], r1.metrics["std_um"].as_f64());
    assert!(o["cycle_mean_um@3"].is_some());
    assert!(!o.contains_key("cycle_mean_um@4"));
}

/// gain_drift on a real run: zero for the fixed-gain PID at every held
/// level; strictly positive for the RBF-PID, whose law ΔK_X = η_X e J x_X
/// moves every gain at every sample where e J x_X ≠ 0 (the sensor noise
/// keeps e off zero, η_X > 0): a drift of 0 would be a law that does not
/// run, a gain column that is not the tuned gain, or an empty window; absent
/// for a lost level. Its size is the paper's claim B6 (< 5 %), which the
/// ledger judges over the priors' draws: it is not a property of the code,
/// so the run asserts only what the law implies; the definition itself is
/// pinned on a synthetic trace (the next test).
#[test]
fn gain_drift_is_zero_for_fixed_gains_and_absent_for_lost_levels() {
    let ov: Vec<(String, String)> = neuroctl_systems::batch::quick_overrides("maglev-positioning");
    let s = neuroctl_systems::load("maglev-positioning", &ov).unwrap();
    for c in ["pid", "rbf-pid"] {
        let (r, t) = neuroctl_sim::run(&s, Some(c)).unwrap();
        let o = super::observe::observe(&s, &t, &r.metrics);
        for l in r.metrics["levels"].as_array().unwrap() {
            let key = format!("gain_drift@{}mm", l["gap_mm"].as_f64().unwrap());
            match (l["status"].as_str().unwrap(), o[&key]) {
                ("ok", Some(d)) if c == "pid" => assert_eq!(d, 0.0, "{key}"),
                ("ok", Some(d)) => assert!(d.is_finite() && d > 0.0, "{key}: {d}"),
                ("failed", None) => {}
                (st, v) => panic!("{c} {key}: status {st}, drift {v:?}"),
            }
        }
    }
}

/// gain_drift@N on a synthetic trace, against its definition
/// (claims/paper-b.toml, `claims::observe`): the largest over k_p, k_i, k_d
/// of (max − min) over the last `metrics.settle_window_s` of level N's hold,
/// divided by the gain's value at t = 0; absent when the level was lost.
/// The window of hold i is the samples with end_i − w ≤ t_k < end_i,
/// end_i = initial_hold + (i + 1)(ramp + hold) (the sample at end_i is the
/// next ramp's first); a spike one sample outside either edge would move
/// the values below by far more than `DRIFT_TOLERANCE`.
#[test]
fn gain_drift_is_the_largest_range_of_a_gain_over_the_settled_window_relative_to_its_initial_value() {
    use neuroctl_sim::overrides::get_number;
    /// The rounding of a difference of gains of order 1.
    const DRIFT_TOLERANCE: f64 = 1e-12;
    let s = neuroctl_systems::load("maglev-positioning", &[]).unwrap();
    let table = s.resolved_table();
    let n = |k: &str| get_number(&table, k).unwrap();
    let (t0, ramp, hold) = (
        n("reference.positioning.initial_hold_s"),
        n("reference.positioning.ramp_s"),
        n("reference.positioning.hold_s"),
    );
    let (w, dt) = (n("metrics.settle_window_s"), n("sim.dt_s"));
    let levels = [7.0, 6.0, 5.0, 4.0, 3.0, 2.0, 1.0];
    let listed: Vec<f64> = table["reference"]["positioning"]["levels_mm"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_float().unwrap())
        .collect();
    assert_eq!(listed, levels);
    assert!(w > 10.0 * dt && hold > w + 10.0 * dt, "the window and the gaps around it span samples");
    let end = |i: usize| t0 + (i + 1) as f64 * (ramp + hold);
    let first = |i: usize| ((end(i) - w) / dt).round() as usize;
    let last = |i: usize| (end(i) / dt).round() as usize - 1;
    let len = last(levels.len() - 1) + 10;
    // K(0): the values at t = 0, by which each range is divided.
    let k0 = [2.0, 5.0, 0.1];
    let mut g: Vec<Vec<f64>> = k0.iter().map(|&k| vec![k; len]).collect();
    let (p, i, d) = (0, 1, 2);
    // 7 mm, the edges: k_p 10 % up on the window's first sample and 10 %
    // down on its last (range 0.2 K_p(0)); k_i 100 % up one sample outside
    // each edge (range 1 if either were inside).
    g[p][first(0)] = 2.2;
    g[p][last(0)] = 1.8;
    g[i][first(0) - 1] = 10.0;
    g[i][last(0) + 1] = 10.0;
    // 6 mm, relative to K(0), not to the window's values: k_d at 0.2 over
    // the hold and 0.25 on the window's last sample: 0.05 / 0.1 = 0.5 (0.25
    // relative to the window's first value).
    for v in &mut g[d][last(0) + 1..=last(1)] {
        *v = 0.2;
    }
    g[d][last(1)] = 0.25;
    // 5 mm, the largest of the three, a fall as much as a rise: k_p +10 %,
    // k_i −30 %, k_d +20 % on three middle samples: 0.3.
    let mid = (first(2) + last(2)) / 2;
    g[p][mid] = 2.2;
    g[i][mid + 1] = 3.5;
    g[d][mid + 2] = 0.12;
    // 4 mm lost and 2 mm not reported, though their gains move: absent.
    g[p][(first(3) + last(3)) / 2] = 3.0;
    g[p][(first(5) + last(5)) / 2] = 3.0;
    // 3 mm: held and still: exactly 0.
    // 1 mm: a large move early in the hold (0.1 s before the window) is not
    // counted, a 1 % move inside is.
    g[i][first(6) - 100] = 50.0;
    g[p][last(6) - 3] = 2.02;
    let mut trace = neuroctl_sim::trace::Trace::new(&[("kp", ""), ("ki", ""), ("kd", "")]);
    for (k, ((kp, ki), kd)) in g[p].iter().zip(&g[i]).zip(&g[d]).enumerate() {
        trace.push(k as f64 * dt, &[*kp, *ki, *kd]);
    }
    let status = |l: f64| if l == 4.0 { "failed" } else { "ok" };
    let reported: Vec<serde_json::Value> = levels
        .iter()
        .filter(|&&l| l != 2.0)
        .map(|&l| serde_json::json!({ "gap_mm": l, "status": status(l) }))
        .collect();
    let metrics = serde_json::json!({ "levels": reported });
    let o = super::observe::observe(&s, &trace, &metrics);
    for (level, want) in [
        (7.0, Some(0.2)),
        (6.0, Some(0.5)),
        (5.0, Some(0.3)),
        (4.0, None),
        (3.0, Some(0.0)),
        (2.0, None),
        (1.0, Some(0.01)),
    ] {
        let key = format!("gain_drift@{level}mm");
        let got = o[&key];
        match (got, want) {
            (Some(g), Some(w)) => assert!((g - w).abs() < DRIFT_TOLERANCE, "{key}: {g} vs {w}"),
            (None, None) => {}
            _ => panic!("{key}: {got:?} vs {want:?}"),
        }
    }
    assert_eq!(o["gain_drift@3mm"], Some(0.0));
    // A gain that starts at 0 has no relative change: it is not counted (0,
    // not ∞), the others still are.
    let mut trace = neuroctl_sim::trace::Trace::new(&[("kp", ""), ("ki", ""), ("kd", "")]);
    for k in 0..len {
        let kp = if k == first(0) { 2.2 } else { 2.0 };
        let kd = if k == last(0) { 0.3 } else { 0.0 };
        trace.push(k as f64 * dt, &[kp, 5.0, kd]);
    }
    let o = super::observe::observe(&s, &trace, &metrics);
    let got = o["gain_drift@7mm"].unwrap();
    assert!((got - 0.1).abs() < DRIFT_TOLERANCE, "{got}");
    // A trace without the three gains (a controller that has none): absent.
    let mut two = neuroctl_sim::trace::Trace::new(&[("kp", ""), ("ki", "")]);
    for k in 0..len {
        two.push(k as f64 * dt, &[2.0, 5.0]);
    }
    let o = super::observe::observe(&s, &two, &metrics);
    assert_eq!(o["gain_drift@7mm"], None);
}

/// docs/estimates.md, whose rows the priors must cover.
const ESTIMATES: &str = include_str!("../../../docs/estimates.md");

/// Every estimate row of docs/estimates.md is drawn or listed as fixed with
/// its reason by some prior, and the "In the claims ledger" list of
/// docs/estimates.md says exactly which (status and prior ids): the two
/// lists cannot drift apart.
#[test]
fn every_estimate_is_drawn_or_fixed_and_the_docs_list_says_which() {
    use std::collections::{BTreeMap, BTreeSet};
    let d = Definitions::builtin().unwrap();
    let mut rows: Vec<String> = Vec::new();
    let mut rest = ESTIMATES;
    while let Some(i) = rest.find("<a id=\"") {
        rest = &rest[i + 7..];
        let id = &rest[..rest.find('"').unwrap()];
        rows.push(id.to_uppercase());
    }
    assert!(rows.len() > 60, "{} rows", rows.len());
    // From the priors: id → (statuses, prior ids).
    let mut from_priors: BTreeMap<String, (BTreeSet<String>, BTreeSet<String>)> = BTreeMap::new();
    for p in &d.papers {
        for q in p.priors.priors.iter().chain(p.claims.studies.iter().flat_map(|s| &s.priors)) {
            let status = match (&q.dist, &q.fixed, &q.pending) {
                (_, Some(why), _) => {
                    assert!(why.len() > 20, "prior {}: a fixed estimate says why", q.id);
                    "fixed"
                }
                (_, _, Some(_)) => "pending",
                (Some(_), None, None) => {
                    assert!(q.source.len() > 20, "prior {}: a drawn estimate has a source", q.id);
                    "drawn"
                }
                _ => unreachable!("checked by the parser"),
            };
            for e in q.estimate.iter().flat_map(|e| e.split(',')).map(|e| e.trim().to_uppercase()) {
                let entry = from_priors.entry(e).or_default();
                entry.0.insert(status.to_string());
                entry.1.insert(q.id.clone());
            }
        }
    }
    let missing: Vec<&String> = rows.iter().filter(|r| !from_priors.contains_key(*r)).collect();
    assert!(missing.is_empty(), "estimates neither drawn nor fixed: {missing:?}");
    let unknown: Vec<&String> = from_priors.keys().filter(|k| !rows.contains(k)).collect();
    assert!(unknown.is_empty(), "priors name estimates docs/estimates.md does not have: {unknown:?}");
    assert!(!from_priors.values().any(|(s, _)| s.contains("pending")), "an estimate is still pending");
    // The docs' list.
    let section = &ESTIMATES[ESTIMATES.find("## In the claims ledger").expect("the section")..];
    let section = &section[..section[3..].find("\n## ").map_or(section.len(), |i| i + 3)];
    let mut listed = BTreeMap::new();
    for line in section.lines().filter(|l| l.starts_with("| ") && !l.starts_with("| id")) {
        let cells: Vec<&str> = line.trim_matches('|').split('|').map(str::trim).collect();
        let statuses: BTreeSet<String> = cells[1].split(", ").map(str::to_string).collect();
        let ids: BTreeSet<String> =
            cells[2].split('`').enumerate().filter(|(i, _)| i % 2 == 1).map(|(_, s)| s.to_string()).collect();
        // A study's own prior is listed with its study: only prior ids count.
        let ids: BTreeSet<String> = ids
            .into_iter()
            .filter(|s| !d.papers.iter().any(|p| p.claims.studies.iter().any(|st| st.id == *s)))
            .collect();
        listed.insert(cells[0].to_string(), (statuses, ids));
    }
    assert_eq!(listed, from_priors, "docs/estimates.md#in-the-claims-ledger differs from the priors");
}

/// The long hold's windows on a real 72 s hold at 4 mm: the fixed PID
/// (stationary by construction) has an rms error in its last 10 s within
/// 10 % of its first 10 s; both windows are absent for a level not held.
#[test]
fn a_long_hold_reports_its_first_and_last_windows() {
    let ov: Vec<(String, String)> = [
        ("reference.positioning.levels_mm", "[4.0]"),
        ("reference.positioning.hold_s", "72.0"),
        ("sim.duration_s", "75.0"),
    ]
    .iter()
    .map(|(k, v)| (k.to_string(), v.to_string()))
    .collect();
    let s = neuroctl_systems::load("maglev-positioning", &ov).unwrap();
    let (r, t) = neuroctl_sim::run(&s, Some("pid")).unwrap();
    let o = super::observe::observe(&s, &t, &r.metrics);
    let (first, last) = (o["hold_rms_first_um@4mm"], o["hold_rms_last_um@4mm"]);
    let (first, last) = (first.expect("held: a first window"), last.expect("held: a last window"));
    assert!(first > 0.0 && (last / first - 1.0).abs() < 0.1, "{first} {last}");
}

/// A run that faults in a later cycle keeps the cycles it completed: on a
/// synthetic three-cycle window trace (error 1 µm in cycle 1, 2 µm in
/// cycle 2) that stops at a fault half way through cycle 3, cycles 1 and 2
/// are measured and cycle 3 is absent.
#[test]
fn a_fault_in_a_later_cycle_keeps_the_cycles_before_it() {
    let ov: Vec<(String, String)> = [("reference.window.cycles", "3.0"), ("sim.duration_s", "60.0")]
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    let s = neuroctl_systems::load("xy-window", &ov).unwrap();
    let table = s.resolved_table();
    let dt = neuroctl_sim::overrides::get_number(&table, "sim.dt_s").unwrap();
    let cycle = 10.0 * neuroctl_sim::overrides::get_number(&table, "reference.window.segment_time_s").unwrap();
    let mut trace = neuroctl_sim::trace::Trace::new(&[("x_ref", "um"), ("x", "um"), ("y_ref", "um"), ("y", "um")]);
    let n = (2.5 * cycle / dt).round() as usize;
    for k in 0..n {
        let t = k as f64 * dt;
        let e = if t < cycle - 0.5 * dt { 1.0 } else { 2.0 };
        trace.push(t, &[100.0 + e, 100.0, 50.0, 50.0]);
    }
    trace.status = neuroctl_sim::trace::Status::Fault { reason: "test".into(), t_s: n as f64 * dt, sample: n };
    let o = super::observe::observe(&s, &trace, &serde_json::json!({}));
    assert_eq!(o["cycle_mean_um@1"], Some(1.0));
    assert_eq!(o["cycle_mean_um@2"], Some(2.0));
    assert_eq!(o["cycle_std_um@2"], Some(0.0));
    assert_eq!(o["cycle_mean_um@3"], None);
}

/// A study's `draws` caps its prior set: it takes the first `draws` feasible
/// candidates (the same draws as the uncapped studies' first ones, so the
/// pairing across studies holds), and the ledger's N when larger.
#[test]
fn a_capped_study_takes_the_first_feasible_candidates_up_to_its_draws() {
    let feasible =
        vec![vec![true, false, true, true, true, false, true], vec![true, false, true, true, true, false, true]];
    let sets = ledger::prior_sets(&feasible, &[4, 2]);
    assert_eq!(sets[0].0.iter().copied().collect::<Vec<_>>(), vec![0, 2, 3, 4]);
    assert_eq!(sets[0].1, 5, "examined up to the fourth feasible one");
    assert_eq!(sets[1].0.iter().copied().collect::<Vec<_>>(), vec![0, 2]);
    assert_eq!(sets[1].1, 3);
    // Every capped set is the start of the uncapped one.
    assert!(sets[1].0.is_subset(&sets[0].0));
    // The built-in capped studies are capped below the default N.
    let d = Definitions::builtin().unwrap();
    let capped: Vec<usize> = d.papers.iter().flat_map(|p| &p.claims.studies).filter_map(|s| s.draws).collect();
    assert!(!capped.is_empty() && capped.iter().all(|&n| n > 0 && n < 64), "{capped:?}");
}
