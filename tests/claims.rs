//! `neuroctl claims` and `claims-merge`: sharded-then-merged equals
//! unsharded byte for byte; the draws behind every verdict are feasible
//! (recounted from draws.json by the documented rules) and paired (both
//! controllers of a draw ran on the same rig and seed); a merge refuses
//! edited shards; `--quick` says "smoke" everywhere; bad arguments exit 2.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use neuroctl_ledger::ledger::{DrawRecord, Draws};
use neuroctl_ledger::Definitions;
use serde_json::Value;

fn neuroctl(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_neuroctl")).args(args).output().expect("runs")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("neuroctl-claims-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// A small ledger: two cheap claims (and the calibration's target studies
/// they need), --quick, 4 draws.
const SMALL: [&str; 6] = ["claims", "--quick", "--claims", "B4,B7", "--samples", "4"];

fn claims(extra: &[&str], out: &Path) -> Output {
    let mut args: Vec<&str> = SMALL.to_vec();
    args.extend(extra);
    args.extend(["--out", out.to_str().unwrap()]);
    let o = neuroctl(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    o
}

fn read_draws(dir: &Path) -> Draws {
    serde_json::from_slice(&std::fs::read(dir.join("draws.json")).unwrap()).unwrap()
}

fn write_draws(dir: &Path, d: &Draws) {
    std::fs::write(dir.join("draws.json"), serde_json::to_vec(d).unwrap()).unwrap();
}

/// The pairing check on draws.json: every run of a draw ran with the
/// draw's seed, and with the draw's value of every unknown that applies to
/// its variant (not limited to other variants, not set by the variant
/// itself), as the run's own scenario held it. Returns the violations.
fn pairing_violations(defs: &Definitions, draws: &Draws) -> Vec<String> {
    let mut out = Vec::new();
    for s in &draws.studies {
        let p = defs.papers.iter().find(|p| p.paper == s.paper).unwrap();
        let def = p.claims.studies.iter().find(|x| x.id == s.id).unwrap();
        for d in &s.draws {
            for (v, run) in &d.runs {
                if run.status == "invalid" {
                    continue;
                }
                if run.seed != Some(d.seed) {
                    out.push(format!("{}/{}/{v}: seed {:?} ≠ {}", s.id, d.index, run.seed, d.seed));
                }
                let variant = def.variants.iter().find(|x| x.id == *v).unwrap();
                let applies = |u: usize| s.unknowns[u].variants.as_ref().is_none_or(|vs| vs.contains(v));
                for (u, unk) in s.unknowns.iter().enumerate() {
                    let key = &unk.keys[0];
                    let own = neuroctl_ledger::plan::owns(variant, key);
                    // A later prior on the same key (a study's own) wins.
                    let later = (u + 1..s.unknowns.len()).any(|w| applies(w) && s.unknowns[w].keys.contains(key));
                    if applies(u) && !own && !later && run.values[u] != Some(d.values[u]) {
                        out.push(format!(
                            "{}/{}/{v}: {} = {:?}, the draw's is {}",
                            s.id, d.index, unk.id, run.values[u], d.values[u]
                        ));
                    }
                }
            }
        }
    }
    out
}

#[test]
fn sharded_then_merged_claims_json_is_the_unsharded_one_byte_for_byte() {
    let (whole, s0, s1, merged) = (tmp("whole"), tmp("s0"), tmp("s1"), tmp("merged"));
    claims(&["--jobs", "2"], &whole);
    claims(&["--shard", "0/2", "--jobs", "1"], &s0);
    claims(&["--shard", "1/2", "--jobs", "1"], &s1);
    let o = neuroctl(&["claims-merge", s0.to_str().unwrap(), s1.to_str().unwrap(), "--out", merged.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let a = std::fs::read(whole.join("claims.json")).unwrap();
    assert!(
        a == std::fs::read(merged.join("claims.json")).unwrap(),
        "merged claims.json differs from the unsharded one"
    );

    let v: Value = serde_json::from_slice(&a).unwrap();
    let list = v["claims"].as_array().unwrap();
    assert_eq!(list.iter().map(|c| c["id"].as_str().unwrap()).collect::<Vec<_>>(), ["B4", "B7"]);
    let verdicts = ["holds", "fails", "no-difference", "untestable", "depends"];
    let effects = ["consistent", "smaller", "larger", "none"];
    for c in list {
        for k in ["id", "paper", "text", "statistic", "paper_value", "ours", "verdict", "effect", "counts", "deciding"]
        {
            assert!(c.get(k).is_some(), "claim lacks {k}: {c}");
        }
        for j in [c, &c["calibrated"]] {
            assert!(verdicts.contains(&j["verdict"].as_str().unwrap()), "{}", j["verdict"]);
            assert!(effects.contains(&j["effect"].as_str().unwrap()), "{}", j["effect"]);
            for k in ["draws", "infeasible", "feasible", "faulted", "both_lost", "compared"] {
                assert!(j["counts"].get(k).is_some(), "counts lack {k}: {}", j["counts"]);
            }
            let n = &j["counts"];
            assert_eq!(
                n["compared"].as_u64().unwrap() + n["both_lost"].as_u64().unwrap(),
                n["feasible"].as_u64().unwrap()
            );
            assert_eq!(j["ours"]["n"], n["compared"]);
            // A claim that depends names what decides it.
            if j["verdict"] == "depends" {
                assert!(!j["deciding"].as_array().unwrap().is_empty(), "{j}");
            }
        }
        for k in ["acceptance_rate", "ess", "posterior"] {
            assert!(c["calibrated"].get(k).is_some(), "calibrated lacks {k}");
        }
    }
    assert_eq!(v["smoke"], true);
    for k in [
        "verdict_rule",
        "feasibility_rule",
        "calibration_rule",
        "definitions",
        "seed",
        "samples",
        "not_drawn",
        "studies",
        "calibrations",
    ] {
        assert!(v.get(k).is_some(), "claims.json lacks {k}");
    }
    // Figures: one per claim and one per calibration, SVG and PNG.
    for id in ["claim-B4", "claim-B7", "calibration-b-pid-rows"] {
        assert!(whole.join(format!("figures/{id}.svg")).exists(), "{id}");
        assert!(merged.join(format!("figures/{id}.png")).exists(), "{id}");
    }
    for d in [whole, s0, s1, merged] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// No verdict is computed on an infeasible draw: recounted from draws.json
/// by the documented rules (value against limit; paper B's lift rule from
/// the drawn values themselves), the infeasible draws of each study's prior
/// ledger are claims.json's, and none of them has a run.
#[test]
fn infeasible_draws_are_recounted_from_draws_json_and_never_run() {
    let dir = tmp("feasible");
    claims(&[], &dir);
    let draws = read_draws(&dir);
    let v: Value = serde_json::from_slice(&std::fs::read(dir.join("claims.json")).unwrap()).unwrap();
    let by_id: BTreeMap<&str, &Value> =
        v["studies"].as_array().unwrap().iter().map(|s| (s["id"].as_str().unwrap(), s)).collect();
    /// The lift margin the rule states (docs/ledger.md#feasible-rigs).
    const LIFT_MARGIN: f64 = 1.1;
    /// The rounding of I₀ between the test's arithmetic and the plant's.
    const LIFT_TOLERANCE: f64 = 1e-9;
    for s in &draws.studies {
        let value = |d: &DrawRecord, id: &str| d.values[s.unknowns.iter().position(|u| u.id == id).unwrap()];
        let mut infeasible = 0;
        let mut by_rule: BTreeMap<String, u64> = BTreeMap::new();
        let want = &by_id[s.id.as_str()];
        let examined = want["draws"].as_u64().unwrap() as usize;
        for d in &s.draws {
            // Each rule's verdict from its value and limit.
            for r in &d.rules {
                let ok = match (r.value, r.limit, r.bound) {
                    (Some(x), Some(l), neuroctl_sim::system::Bound::AtLeast) => x >= l,
                    (Some(x), Some(l), neuroctl_sim::system::Bound::Below) => x < l,
                    _ => false,
                };
                assert_eq!(ok, r.ok, "{} draw {}: {r:?}", s.id, d.index);
            }
            // Paper B's lift rule from the drawn values: min(σ · 10 V,
            // I_max, 25 V / R) ≥ 1.1 · 8 mm · sqrt(m g / k).
            if s.paper == "b" && d.invalid.is_none() {
                let i0 = 8e-3 * (value(d, "ball-mass") * value(d, "gravity") / value(d, "force-constant")).sqrt();
                let avail = (10.0 * value(d, "amplifier-gain"))
                    .min(value(d, "current-max"))
                    .min(25.0 / value(d, "coil-resistance"));
                let lift = d.rules.iter().find(|r| r.rule == "lift").unwrap();
                assert!((lift.limit.unwrap() - LIFT_MARGIN * i0).abs() < LIFT_TOLERANCE * i0, "{lift:?}");
                assert_eq!(lift.ok, avail >= LIFT_MARGIN * i0, "{} draw {}", s.id, d.index);
            }
            let feasible = d.invalid.is_none() && d.rules.iter().all(|r| r.ok);
            if !feasible {
                assert!(d.runs.is_empty(), "{} draw {}: an infeasible rig was simulated", s.id, d.index);
                if d.index < examined {
                    infeasible += 1;
                    if d.invalid.is_some() {
                        *by_rule.entry("invalid".into()).or_default() += 1;
                    }
                    for r in d.rules.iter().filter(|r| !r.ok) {
                        *by_rule.entry(r.rule.clone()).or_default() += 1;
                    }
                }
            }
        }
        assert_eq!(want["infeasible_total"].as_u64().unwrap(), infeasible, "{}", s.id);
        let listed: BTreeMap<String, u64> = serde_json::from_value(want["infeasible"].clone()).unwrap();
        assert_eq!(listed, by_rule, "{}", s.id);
        assert_eq!(want["feasible"].as_u64().unwrap() + infeasible, examined as u64, "{}", s.id);
    }
    let _ = std::fs::remove_dir_all(dir);
}

/// The run-level pairing: from draws.json, every variant of every draw ran
/// with the draw's seed and the draw's rig (as each run's own scenario held
/// it). A run moved to another draw (as `draws[(d + v) % n]` in run_draws
/// would do) is caught.
#[test]
fn both_controllers_of_every_draw_ran_on_the_same_rig_and_seed() {
    let dir = tmp("pairing");
    // With a robustness study of each paper: a study's own prior on a key
    // of the paper's (the mass variation), priors limited to the disturbed
    // variants (J, the load step) and a variant's own keys (ten cycles).
    let o = neuroctl(&[
        "claims",
        "--quick",
        "--claims",
        "B4,B7,B9-positioning,A4-vs-rnn,A5",
        "--samples",
        "4",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let defs = Definitions::builtin().unwrap();
    let mut draws = read_draws(&dir);
    let v = pairing_violations(&defs, &draws);
    assert!(v.is_empty(), "{v:?}");
    let runs: usize = draws.studies.iter().flat_map(|s| &s.draws).map(|d| d.runs.len()).sum();
    assert!(runs > 20, "{runs} runs checked");
    // One variant's run taken from the next draw that ran it.
    let s = draws.studies.iter_mut().find(|s| s.id == "sine-1hz").unwrap();
    let with: Vec<usize> = (0..s.draws.len()).filter(|&i| s.draws[i].runs.contains_key("rbf-pid")).collect();
    let moved = s.draws[with[1]].runs["rbf-pid"].clone();
    s.draws[with[0]].runs.insert("rbf-pid".into(), moved);
    let v = pairing_violations(&defs, &draws);
    assert!(v.iter().any(|x| x.contains("seed")) && v.iter().any(|x| x.contains("the draw's is")), "{v:?}");
    let _ = std::fs::remove_dir_all(dir);
}

/// claims-merge checks the shards against their plan, as `sweep --resume`
/// does: an edited draw value, seed or observable is refused (the last
/// also when its digest is recomputed: the merge re-runs one run of each
/// shard).
#[test]
fn claims_merge_refuses_edited_shards() {
    let (s0, s1, out) = (tmp("e0"), tmp("e1"), tmp("eout"));
    claims(&["--shard", "0/2"], &s0);
    claims(&["--shard", "1/2"], &s1);
    let original = read_draws(&s1);
    let merge =
        || neuroctl(&["claims-merge", s0.to_str().unwrap(), s1.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(merge().status.success());
    // The shard's first run: the first draw with runs of its first study with any.
    let (si, di) = original
        .studies
        .iter()
        .enumerate()
        .find_map(|(i, s)| s.draws.iter().position(|d| !d.runs.is_empty()).map(|j| (i, j)))
        .unwrap();
    let halve = |d: &mut DrawRecord| {
        let r = d.runs.values_mut().next().unwrap();
        let k = r.observables.keys().find(|k| r.observables[*k].is_some()).unwrap().clone();
        r.observables.insert(k.clone(), r.observables[&k].map(|x| x + 1.0));
    };
    for what in ["value", "seed", "observable", "observable with its digest"] {
        let mut d = original.clone();
        let study = d.studies[si].id.clone();
        let rec = &mut d.studies[si].draws[di];
        match what {
            "value" => rec.values[0] *= 1.01,
            "seed" => rec.seed += 1,
            _ => halve(rec),
        }
        if what == "observable with its digest" {
            let index = rec.index;
            let (v, r) = rec.runs.iter_mut().next().unwrap();
            r.digest = neuroctl_ledger::ledger::run_digest(&study, index, v, r);
        }
        write_draws(&s1, &d);
        let o = merge();
        assert_eq!(o.status.code(), Some(2), "an edited {what} was merged");
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(err.trim().lines().count(), 1, "{what}: {err}");
    }
    write_draws(&s1, &original);
    assert!(merge().status.success());
    for d in [s0, s1, out] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// `--quick` is a smoke test: every line `claims` prints (stdout and the
/// progress on stderr) says so, and claims.json carries `"smoke": true`.
#[test]
fn quick_is_a_smoke_test_on_every_line() {
    let dir = tmp("smoke");
    let o = claims(&[], &dir);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.lines().count() > 3, "{text}");
    let err = String::from_utf8_lossy(&o.stderr);
    for line in text.lines().chain(err.lines()) {
        assert!(line.contains("smoke"), "a --quick line without 'smoke': {line}");
    }
    let v: Value = serde_json::from_slice(&std::fs::read(dir.join("claims.json")).unwrap()).unwrap();
    assert_eq!(v["smoke"], true);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn bad_claims_arguments_exit_2_with_one_line() {
    let out = tmp("bad");
    for args in [
        vec!["claims", "--claims", "Z9", "--quick"],
        vec!["claims", "--shard", "2/2", "--quick"],
        vec!["claims", "--samples", "0"],
        vec!["claims", "--jobs", "0"],
        vec!["claims", "--show-run", "b/nosuch/pid/0"],
    ] {
        let mut a = args.clone();
        a.extend(["--out", out.to_str().unwrap()]);
        let o = neuroctl(&a);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
    }
    let o = neuroctl(&["claims-merge", out.join("none").to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    // --show-run prints a command that `neuroctl run` accepts.
    let o = neuroctl(&["claims", "--quick", "--show-run", "b/sine-1hz/pid/1"]);
    assert!(o.status.success());
    let cmd = String::from_utf8_lossy(&o.stdout);
    assert!(cmd.starts_with("neuroctl run maglev-sine-1hz --controller pid") && cmd.contains("sim.seed="), "{cmd}");
    let _ = std::fs::remove_dir_all(out);
}
