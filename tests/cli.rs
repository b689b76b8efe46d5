//! CLI integration tests: `list`, `show` → `run FILE` round trip, the files
//! `run` writes, and every class of bad input rejected with exit code 2, a
//! message naming what and why, and no output written.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use neuroctl_core::plants::maglev::{gap_slope_mm_per_volt, volts_from_gap_mm};

fn neuroctl(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_neuroctl")).args(args).output().expect("runs")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("neuroctl-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn read_json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// Shortens a sine run so the debug-build tests stay fast.
const SHORT_SINE: [&str; 4] = ["--set", "sim.duration_s=4.0", "--set", "metrics.settle_s=1.0"];

#[test]
fn list_names_every_builtin_scenario_and_controller() {
    let o = neuroctl(&["list"]);
    assert!(o.status.success());
    let text = stdout(&o);
    for name in [
        "maglev-positioning",
        "maglev-sine-1hz",
        "maglev-sine-10hz",
        "xy-circle",
        "xy-window",
        "xy-window-heavy",
        "xy-window-light",
        "xy-window-load",
        "rbf-pid",
        "pid",
        "constant",
        "rrnn-smc",
        "rnn",
        "smc-pid",
    ] {
        assert!(text.contains(name), "list lacks {name}:\n{text}");
    }
}

#[test]
fn show_output_runs_as_a_file_with_the_same_result() {
    let dir = tmp("roundtrip");
    let o = neuroctl(&["show", "maglev-sine-10hz"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let file = dir.join("scenario.toml");
    std::fs::write(&file, stdout(&o)).unwrap();
    // Showing the file gives back the same text: every default was explicit.
    let again = neuroctl(&["show", file.to_str().unwrap()]);
    assert_eq!(stdout(&again), stdout(&o));

    let a = dir.join("a");
    let b = dir.join("b");
    let mut args = vec!["run", "maglev-sine-10hz", "--controller", "pid", "--out", a.to_str().unwrap()];
    args.extend(SHORT_SINE);
    assert!(neuroctl(&args).status.success());
    let mut args = vec!["run", file.to_str().unwrap(), "--controller", "pid", "--out", b.to_str().unwrap()];
    args.extend(SHORT_SINE);
    assert!(neuroctl(&args).status.success());
    assert_eq!(read_json(&a.join("result.json")), read_json(&b.join("result.json")));
    assert_eq!(std::fs::read(a.join("trace.csv")).unwrap(), std::fs::read(b.join("trace.csv")).unwrap());
}

#[test]
fn run_writes_result_json_and_trace_csv_as_documented() {
    let dir = tmp("files");
    let out = dir.join("out");
    let mut args =
        vec!["run", "maglev-sine-1hz", "--controller", "rbf-pid", "--seed", "7", "--out", out.to_str().unwrap()];
    args.extend(SHORT_SINE);
    let o = neuroctl(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("mm²"), "summary table: {}", stdout(&o));

    let r = read_json(&out.join("result.json"));
    let keys: Vec<&str> = r.as_object().unwrap().keys().map(String::as_str).collect();
    let mut sorted = keys.clone();
    sorted.sort_unstable();
    assert_eq!(sorted, ["controller", "fault", "metrics", "scenario", "seed", "status"]);
    assert_eq!(r["scenario"], "maglev-sine-1hz");
    assert_eq!(r["controller"], "rbf-pid");
    assert_eq!(r["seed"], 7);
    assert_eq!(r["status"], "ok");
    assert!(r["fault"].is_null());
    assert_eq!(r["metrics"]["freq_hz"], 1.0);
    assert!(r["metrics"]["ss_max_sq_err_mm2"].as_f64().unwrap() > 0.0);

    let csv = std::fs::read_to_string(out.join("trace.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert_eq!(
        header,
        "t_s,ref_gap_mm,gap_mm,gap_measured_mm,gap_filtered_mm,current_a,dac_v,kp,ki,kd,jacobian,identifier_error_mm,sensitivity_true_mm_per_v"
    );
    // 4 s at 1 kHz, plus the header.
    assert_eq!(csv.lines().count(), 4001);
    // No temporary files left behind.
    let names: Vec<String> =
        std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
    assert_eq!(names.len(), 2, "{names:?}");
}

#[test]
fn trace_none_writes_the_same_result_and_no_trace() {
    let dir = tmp("trace-none");
    let (with, without) = (dir.join("csv"), dir.join("none"));
    let base = ["run", "maglev-sine-1hz", "--controller", "pid", "--seed", "3"];
    for (out, mode) in [(&with, "csv"), (&without, "none")] {
        let mut args = base.to_vec();
        args.extend(["--trace", mode, "--out", out.to_str().unwrap()]);
        args.extend(SHORT_SINE);
        let o = neuroctl(&args);
        assert!(o.status.success(), "{mode}: {}", stderr(&o));
    }
    // The metrics come from the in-memory trace either way: the same bytes.
    assert_eq!(std::fs::read(with.join("result.json")).unwrap(), std::fs::read(without.join("result.json")).unwrap());
    assert!(with.join("trace.csv").exists());
    let names: Vec<String> =
        std::fs::read_dir(&without).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
    assert_eq!(names, ["result.json"]);
    rejects(&["run", "maglev-sine-1hz", "--trace", "json"], "--trace");
}

#[test]
fn positioning_reports_every_level_with_status_and_null_for_failures() {
    let dir = tmp("levels");
    let out = dir.join("out");
    let o = neuroctl(&["run", "maglev-positioning", "--controller", "pid", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r = read_json(&out.join("result.json"));
    let levels = r["metrics"]["levels"].as_array().unwrap();
    let gaps: Vec<f64> = levels.iter().map(|l| l["gap_mm"].as_f64().unwrap()).collect();
    assert_eq!(gaps, [7.0, 6.0, 5.0, 4.0, 3.0, 2.0, 1.0]);
    // What "held" implies (crates/maglev/src/metrics.rs, "Held"), from
    // the scenario's own bounds and sensor chain.
    let s = neuroctl_systems::load_maglev("maglev-positioning").unwrap();
    let (bound, pp_bound) = (s.metrics.fail_bound_mm, s.metrics.limit_cycle_pp_mm);
    // The measured gap is eq. (42) of the ADC voltage V(y) + noise: it is at
    // most slope_max · (NOISE_SIGMAS σ_v + half an ADC step) from the true one,
    // slope_max the sensor's largest |dY/dV| over 0–8 mm.
    let se = &s.sensor;
    let (v_lo, v_hi) = (volts_from_gap_mm(0.0), volts_from_gap_mm(s.plant.floor_mm));
    let slope_max =
        (0..=1000).map(|i| gap_slope_mm_per_volt(v_lo + (v_hi - v_lo) * i as f64 / 1000.0).abs()).fold(0.0, f64::max);
    let adc_step = (se.adc_max_v - se.adc_min_v) / ((1u64 << se.adc_bits) - 1) as f64;
    let noise_mm = slope_max * (NOISE_SIGMAS * se.noise_v_rms + 0.5 * adc_step);
    for l in levels {
        match l["status"].as_str().unwrap() {
            "ok" => {
                let f = |k: &str| l[k].as_f64().unwrap_or_else(|| panic!("{k}: {l}"));
                let (measured, true_gap, pp) =
                    (f("ss_max_sq_err_mm2"), f("ss_max_sq_err_true_mm2"), f("peak_to_peak_mm"));
                // Held: |r − y| ≤ fail_bound on the true gap, and its peak to
                // peak within the limit-cycle bound; max |y − r| is at least
                // half the peak to peak of y − r.
                assert!(true_gap <= bound * bound, "{l}");
                assert!(pp <= pp_bound, "{l}");
                assert!(true_gap >= 0.25 * pp * pp * (1.0 - 1e-12), "{l}");
                // The measured maximum differs from the true one by at most the
                // sensor chain's error (max |r − y_m| vs max |r − y|).
                assert!((measured.sqrt() - true_gap.sqrt()).abs() <= noise_mm, "{l}: allowance {noise_mm} mm");
                assert!(measured.sqrt() <= bound + noise_mm, "{l}");
                assert!(l["reason"].is_null());
            }
            "failed" => {
                assert!(l["ss_max_sq_err_mm2"].is_null());
                assert!(!l["reason"].as_str().unwrap().is_empty());
            }
            s => panic!("status {s}"),
        }
    }
    // The baseline is designed at 4 mm: it must hold its own design point.
    assert_eq!(levels[3]["status"], "ok");
}

/// How many noise standard deviations the measured gap may stray from the
/// true one in a held level's window (P(|z| > 6) = 2·10⁻⁹ a sample; the
/// seven windows hold 14 000 samples).
const NOISE_SIGMAS: f64 = 6.0;

/// Asserts a bad-input run exits 2, names `needle`, and writes nothing.
fn rejects(args: &[&str], needle: &str) {
    let dir = tmp(&format!("bad-{}", needle.replace(|c: char| !c.is_alphanumeric(), "")));
    let out = dir.join("out");
    let mut full: Vec<&str> = args.to_vec();
    full.extend(["--out", out.to_str().unwrap()]);
    let o = neuroctl(&full);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "args {args:?}: {err}");
    assert!(err.contains(needle), "args {args:?}: message lacks `{needle}`: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(!out.exists(), "output written for bad input {args:?}");
}

#[test]
fn unknown_scenario_is_rejected() {
    rejects(&["run", "no-such-scenario"], "no-such-scenario");
}

#[test]
fn unknown_controller_is_rejected_with_the_available_ones() {
    rejects(&["run", "maglev-sine-1hz", "--controller", "lqr"], "lqr");
    rejects(&["run", "maglev-sine-1hz", "--controller", "lqr"], "rbf-pid");
}

#[test]
fn bad_set_keys_and_values_are_rejected() {
    rejects(&["run", "maglev-sine-1hz", "--set", "plant.mass=1"], "mass");
    rejects(&["run", "maglev-sine-1hz", "--set", "plant.mass_kg=heavy"], "plant.mass_kg");
    rejects(&["run", "maglev-sine-1hz", "--set", "plant.mass_kg=nan"], "plant.mass_kg");
    rejects(&["run", "maglev-sine-1hz", "--set", "plant.mass_kg=-0.75"], "plant.mass_kg");
    rejects(&["run", "maglev-sine-1hz", "--set", "sim.dt_s=0"], "sim.dt_s");
    rejects(&["run", "maglev-sine-1hz", "--set", "sim.duration_s=0.0001"], "sim.duration_s");
    rejects(&["run", "maglev-sine-1hz", "--set", "reference.sine.offset_mm=9"], "reference.sine.offset_mm");
    rejects(&["run", "maglev-sine-1hz", "--set", "controller.output_filter_hz=600"], "controller.output_filter_hz");
    rejects(&["run", "maglev-sine-1hz", "--set", "novalue"], "KEY=VALUE");
}

#[test]
fn invalid_files_are_rejected_with_the_file_and_the_key() {
    let dir = tmp("files-bad");
    let cases: [(&str, &[u8], &str); 5] = [
        (
            "unknown.toml",
            b"[meta]\nname='x'\nsystem='maglev'\ncontroller='pid'\n[sim]\nfoo = 1\n[reference.sine]\n",
            "foo",
        ),
        (
            "wrongtype.toml",
            b"[meta]\nname='x'\nsystem='maglev'\ncontroller='pid'\n[sim]\nn_sub = 'four'\n[reference.sine]\n",
            "n_sub",
        ),
        ("truncated.toml", b"[meta]\nname='x'\nsystem='maglev'\ncontroller='pid'\n[sim\n", "line"),
        ("empty.toml", b"", "meta"),
        ("binary.toml", b"\xff\xfe\x00garbage", "UTF-8"),
    ];
    for (name, bytes, needle) in cases {
        let f = dir.join(name);
        std::fs::write(&f, bytes).unwrap();
        rejects(&["run", f.to_str().unwrap()], needle);
        rejects(&["run", f.to_str().unwrap()], name);
    }
}

#[test]
fn show_rejects_bad_input_too() {
    let o = neuroctl(&["show", "maglev-sine-1hz", "--set", "sensor.adc_bits=0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("sensor.adc_bits"));
}

#[test]
fn xy_scenarios_run_with_every_paper_a_controller() {
    let dir = tmp("xy");
    for scenario in ["xy-circle", "xy-window", "xy-window-heavy", "xy-window-light", "xy-window-load"] {
        for controller in ["rrnn-smc", "rnn", "smc-pid"] {
            let out = dir.join(format!("{scenario}-{controller}"));
            // One second, with the reference cut to end inside it (a run
            // must cover its reference).
            let cut = if scenario == "xy-circle" {
                "reference.circle.turns=0.07"
            } else {
                "reference.window.segment_time_s=0.1"
            };
            let o = neuroctl(&[
                "run",
                scenario,
                "--controller",
                controller,
                "--set",
                "sim.duration_s=1.0",
                "--set",
                cut,
                "--out",
                out.to_str().unwrap(),
            ]);
            assert!(o.status.success(), "{scenario}/{controller}: {}", stderr(&o));
            let r = read_json(&out.join("result.json"));
            assert_eq!(r["status"], "ok");
            for key in [
                "mean_um",
                "std_um",
                "max_um",
                "max_start_um",
                "rms_x_um",
                "rms_y_um",
                "saturated_frac_x",
                "saturated_frac_y",
                "phi_norm_end_x",
                "phi_norm_end_y",
                "h_hat_range_x",
                "h_hat_range_y",
            ] {
                assert!(r["metrics"][key].as_f64().unwrap() >= 0.0, "{scenario}/{controller}: {key}");
            }
            // Inequalities between them that a wrong statistic breaks: the
            // mean, std and per-axis RMS of T are at most its largest value,
            // mean T ≤ RMS of T = sqrt(rms_x² + rms_y²) (T the Euclidean
            // norm), and a saturated fraction is at most 1.
            let v = |key: &str| r["metrics"][key].as_f64().unwrap();
            let max = v("max_um").max(v("max_start_um"));
            for key in ["mean_um", "std_um", "rms_x_um", "rms_y_um"] {
                assert!(v(key) <= max * (1.0 + 1e-12), "{scenario}/{controller}: {key} {} > max {max}", v(key));
            }
            let rms = v("rms_x_um").hypot(v("rms_y_um"));
            assert!(v("mean_um") <= rms * (1.0 + 1e-12), "{scenario}/{controller}: mean {} > rms {rms}", v("mean_um"));
            for key in ["saturated_frac_x", "saturated_frac_y"] {
                assert!(v(key) <= 1.0, "{scenario}/{controller}: {key}");
            }
            // smc-pid has no network, so no learning rates.
            let rates = if controller == "smc-pid" { "none" } else { "paper" };
            assert_eq!(r["metrics"]["rate_set"], rates);
            let summary = stdout(&o);
            assert_eq!(summary.contains("network rates"), controller != "smc-pid", "{summary}");
        }
    }
    let csv = std::fs::read_to_string(dir.join("xy-circle-rrnn-smc/trace.csv")).unwrap();
    assert_eq!(
        csv.lines().next().unwrap(),
        "t_s,x_ref_um,x_um,x_enc_um,y_ref_um,y_um,y_enc_um,contour_err_um,x_u_a,y_u_a,x_s_rad_s,y_s_rad_s,x_h_hat_a,y_h_hat_a,x_phi_norm_a,y_phi_norm_a"
    );
}

#[test]
fn axis_inertia_is_a_scenario_key_and_contours_must_fit_the_travel() {
    let o = neuroctl(&["show", "xy-window", "--set", "plant.x.inertia_kg_m2=0.0087"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(text.contains("inertia_kg_m2 = 0.0087"), "{text}");
    // y keeps its own defaults when only x is given.
    assert!(text.contains("inertia_kg_m2 = 0.00279"), "{text}");
    rejects(&["run", "xy-circle", "--set", "reference.circle.radius_mm=80"], "travel");
    rejects(&["run", "xy-circle", "--controller", "pid"], "rrnn-smc");
}

#[test]
fn bench_json_has_the_documented_shape_and_stable_names() {
    let o = neuroctl(&["bench", "--json", "--filter", "controller/pid/"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let names: Vec<&str> = v["benches"].as_array().unwrap().iter().map(|b| b["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["controller/pid/f64", "controller/pid/f32"]);
    for b in v["benches"].as_array().unwrap() {
        assert_eq!(b["unit"], "ns");
        let (min, med, max) = (b["min"].as_f64().unwrap(), b["median"].as_f64().unwrap(), b["max"].as_f64().unwrap());
        assert!(min > 0.0 && min <= med && med <= max);
        assert!(b["iterations"].as_u64().unwrap() > 0);
    }
    assert_eq!(neuroctl(&["bench", "--filter", "nothing-matches"]).status.code(), Some(2));
}

#[test]
fn a_missing_file_is_reported_as_not_found() {
    let o = neuroctl(&["run", "nofile.toml"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("scenario file not found: nofile.toml"), "{}", stderr(&o));
}

#[test]
fn typos_of_scenarios_and_controllers_get_a_did_you_mean() {
    let o = neuroctl(&["run", "maglev-sine10hz"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("did you mean `maglev-sine-10hz`"), "{}", stderr(&o));
    let o = neuroctl(&["run", "maglev-sine-10hz", "--controller", "rbf-pi"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("did you mean `rbf-pid`"), "{}", stderr(&o));
    // A controller of the other system says so.
    let o = neuroctl(&["run", "maglev-sine-10hz", "--controller", "rrnn-smc"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("a controller of the xy-table system"), "{}", stderr(&o));
}

#[test]
fn a_faulted_run_reports_the_time_it_actually_simulated() {
    let dir = tmp("faulted-summary");
    let mut args = vec!["run", "maglev-sine-1hz", "--set", "faults.sensor_nan_at_s=3", "--out"];
    args.push(dir.to_str().unwrap());
    args.extend(SHORT_SINE);
    let o = neuroctl(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(text.contains("3.0 s simulated"), "{text}");
    assert!(!text.contains("4.0 s simulated"), "{text}");
}

#[test]
fn a_minimal_file_with_only_the_system_and_its_changes_runs() {
    let dir = tmp("minimal");
    let file = dir.join("tiny-circle.toml");
    std::fs::write(&file, "[meta]\nsystem = \"xy-table\"\n[reference.circle]\nturns = 0.05\n[sim]\nduration_s = 0.7\n")
        .unwrap();
    let out = dir.join("out");
    let o = neuroctl(&["run", file.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r = read_json(&out.join("result.json"));
    assert_eq!(r["scenario"], "tiny-circle");
    assert_eq!(r["controller"], "rrnn-smc");
}

#[test]
fn outputs_of_an_earlier_run_are_cleared_and_foreign_files_kept() {
    let dir = tmp("stale");
    std::fs::create_dir_all(dir.join("figures")).unwrap();
    std::fs::write(dir.join("figures").join("old.png"), b"old").unwrap();
    std::fs::write(dir.join("notes.txt"), b"mine").unwrap();
    let mut args = vec!["run", "maglev-sine-1hz", "--out", dir.to_str().unwrap()];
    args.extend(SHORT_SINE);
    let o = neuroctl(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("cleared"), "{}", stderr(&o));
    assert!(!dir.join("figures").join("old.png").exists());
    assert!(dir.join("notes.txt").exists());
    assert!(dir.join("result.json").exists());

    // A sweep into a used folder drops the old samples (an earlier
    // version's samples/ folder too).
    let sweep = tmp("stale-sweep");
    std::fs::create_dir_all(sweep.join("samples")).unwrap();
    std::fs::write(sweep.join("samples").join("000099.json"), b"{}").unwrap();
    std::fs::write(sweep.join("samples.jsonl"), b"{\"index\":99}\n").unwrap();
    let o = neuroctl(&[
        "sweep",
        "maglev-sine-1hz",
        "--controller",
        "pid",
        "--samples",
        "2",
        "--vary",
        "plant.mass_kg=scale:0.95:1.05",
        "--set",
        "sim.duration_s=4.0",
        "--set",
        "metrics.settle_s=1.0",
        "--out",
        sweep.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!sweep.join("samples").exists(), "an earlier version's samples/ was left");
    let log = std::fs::read_to_string(sweep.join("samples.jsonl")).unwrap();
    let lines: Vec<serde_json::Value> = log.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), 3, "a header and the two samples: {log}");
    assert!(lines[0].get("spec").is_some(), "{log}");
    let mut index: Vec<u64> = lines[1..].iter().map(|l| l["index"].as_u64().unwrap()).collect();
    index.sort();
    assert_eq!(index, [0, 1], "{log}");
}

#[test]
fn design_json_prints_both_axes_of_the_nominal_xy_scenarios_stable_with_margin() {
    for scenario in ["xy-circle", "xy-window"] {
        let o = neuroctl(&["design", scenario, "--json"]);
        assert!(o.status.success(), "{}", stderr(&o));
        let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
        let axes = v["axes"].as_array().unwrap();
        assert_eq!(axes.iter().map(|a| a["axis"].as_str().unwrap()).collect::<Vec<_>>(), ["x", "y"]);
        for a in axes {
            assert!(a["spectral_radius"].as_f64().unwrap() < 1.0, "{scenario}: {a}");
            assert!(a["gain_margin_db"].as_f64().unwrap() >= 3.0, "{scenario}: {a}");
            for key in ["phase_margin_deg", "crossover_hz", "mode_hz"] {
                assert!(a[key].as_f64().is_some(), "{scenario}: {key} in {a}");
            }
            assert!(!a["closed_loop_poles"].as_array().unwrap().is_empty());
        }
    }
    // The text form names its verdict.
    let o = neuroctl(&["design", "xy-window"]);
    assert!(stdout(&o).contains("stable with margin"), "{}", stdout(&o));
}

#[test]
fn design_compares_the_methods_and_its_json_has_the_margins_at_every_gap() {
    let o = neuroctl(&["design", "maglev-positioning", "--set", "controller.design.method=robust-range"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    for m in ["fastest-at-nominal", "pole-ratio-1.0", "pole-ratio-1.5", "*robust-range"] {
        assert!(text.contains(m), "{m}: {text}");
    }
    let o = neuroctl(&["design", "maglev-positioning", "--set", "controller.design.method=robust-range", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["design"]["method"], "robust-range");
    let gaps = v["gaps"].as_array().unwrap();
    assert_eq!(gaps.len(), 7);
    for g in gaps {
        // robust-range: stable at every positioning gap.
        assert!(g["spectral_radius"].as_f64().unwrap() < 1.0, "{g}");
        for k in ["gain_margin_db", "phase_margin_deg", "crossover_hz", "delay_margin_s", "sensitivity_peak"] {
            assert!(g[k].as_f64().is_some_and(f64::is_finite), "{k}: {g}");
        }
        let poles = g["closed_loop_poles"].as_array().unwrap();
        assert!(!poles.is_empty() && poles.iter().all(|p| p["z"].is_array() && p["s_per_s"].is_array()));
    }
    assert_eq!(v["continuous_gains"]["K_I"]["unit"], "V/(mm·s)");
    assert_eq!(v["continuous_gains"]["K_D"]["unit"], "V·s/mm");
    assert_eq!(v["methods"].as_array().unwrap().len(), 4);
}

#[test]
fn an_edited_shown_file_re_derives_its_computed_values_as_set_does() {
    let dir = tmp("show-derived");
    let shown = stdout(&neuroctl(&["show", "maglev-sine-1hz"]));
    // The derived values are comments, the rest explicit.
    assert!(shown.lines().any(|l| l.starts_with("# initial_current_a = ") && l.ends_with("# derived")), "{shown}");
    assert!(shown.lines().any(|l| l.starts_with("# kp = ") && l.ends_with("# derived")), "{shown}");
    assert!(shown.lines().any(|l| l.starts_with("mass_kg = 0.75")), "{shown}");
    let edited = shown.replacen("mass_kg = 0.75", "mass_kg = 0.9", 1);
    let file = dir.join("heavier.toml");
    std::fs::write(&file, edited).unwrap();
    let via_file = stdout(&neuroctl(&["show", file.to_str().unwrap()]));
    let via_set = stdout(&neuroctl(&["show", "maglev-sine-1hz", "--set", "plant.mass_kg=0.9"]));
    // The same resolved document (the equilibrium current re-derived for the
    // heavier ball), whichever way the mass was changed.
    let body = |t: &str| t.lines().skip_while(|l| !l.starts_with("[meta]")).skip(2).collect::<Vec<_>>().join("\n");
    assert_eq!(body(&via_file), body(&via_set));
    assert!(via_set.contains("# initial_current_a = 3.96"), "{via_set}");
}

#[test]
fn run_says_how_many_levels_held_and_a_lost_level_has_no_step_metrics() {
    // pid holds 7 mm and loses 1 mm (its sampled loop is unstable there:
    // `neuroctl design maglev-positioning`).
    let dir = tmp("levels-held");
    let o = neuroctl(&[
        "run",
        "maglev-positioning",
        "--controller",
        "pid",
        "--out",
        dir.to_str().unwrap(),
        "--set",
        "reference.positioning.levels_mm=[7.0, 1.0]",
        "--set",
        "reference.positioning.hold_s=1.5",
        "--set",
        "reference.positioning.ramp_s=0.3",
        "--set",
        "reference.positioning.descent_s=0.5",
        "--set",
        "metrics.settle_window_s=0.5",
        "--set",
        "sim.duration_s=5.0",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r = read_json(&dir.join("result.json"));
    assert_eq!(r["status"], "ok", "the run itself did not fault: {r}");
    let levels = r["metrics"]["levels"].as_array().unwrap();
    let held = levels.iter().filter(|l| l["status"] == "ok").count();
    assert!(held > 0 && held < levels.len(), "one level held, one lost: {r}");
    let text = stdout(&o);
    let first = text.lines().next().unwrap();
    assert!(first.contains(&format!("{held} of {} levels held", levels.len())), "{first}");
    assert!(first.contains("lost: 1.0 mm") && !first.contains("7.0"), "{first}");
    for l in levels {
        let lost = l["status"] != "ok";
        for k in ["overshoot_pct", "rise_time_s", "settling_time_s", "iae", "ise"] {
            assert_eq!(l[k].is_null(), lost, "{k}: {l}");
        }
    }
    // The lost level's row prints no step metrics.
    let row = text.lines().find(|l| l.trim_start().starts_with("1.0 ")).unwrap();
    assert_eq!(row.matches("N/A").count(), 6, "{row}");
}

#[test]
fn an_installed_neuroctl_packages_an_fmu_without_a_library_beside_it() {
    // The binary alone in a folder, as `cargo install` leaves it (a hard
    // link: no libneuroctl_fmu.so next to it, unlike target/*/).
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("fmu-installed-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let exe = dir.join("neuroctl");
    if std::fs::hard_link(env!("CARGO_BIN_EXE_neuroctl"), &exe).is_err() {
        std::fs::copy(env!("CARGO_BIN_EXE_neuroctl"), &exe).unwrap();
    }
    let fmu = dir.join("pid.fmu");
    let o = Command::new(&exe)
        .args(["fmu", "pid", "--out", fmu.to_str().unwrap()])
        .env_remove("NEUROCTL_FMU_LIB")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("library embedded in neuroctl"), "{}", stdout(&o));
    let bytes = std::fs::read(&fmu).unwrap();
    assert!(bytes.starts_with(b"PK\x03\x04") && bytes.len() > 100_000, "{} bytes", bytes.len());
    let _ = std::fs::remove_dir_all(&dir);
}
