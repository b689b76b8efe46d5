//! Reliability: every class of bad input is rejected with exit code 2, a
//! message naming the key, and no output; detected faults end runs with the
//! right reason, in time, keeping a partial trace; runs are bit-identical
//! across repeats and thread counts; an interrupted reproduce leaves no
//! partial files.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn neuroctl(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_neuroctl")).args(args).output().expect("runs")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("neuroctl-rel-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

const HEADER: &str = "[meta]\nname = \"t\"\nsystem = \"maglev\"\ncontroller = \"pid\"\n";

/// Runs a scenario file with `body` after the header; asserts exit 2, that
/// the message names `needle` (and the file), and that nothing is written.
fn rejects_file(case: &str, body: &[u8], needle: &str) {
    let dir = tmp(case);
    let file = dir.join(format!("{case}.toml"));
    std::fs::write(&file, body).unwrap();
    let out = dir.join("out");
    let o = neuroctl(&["run", file.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{case}: {err}");
    assert!(err.contains(needle), "{case}: message lacks `{needle}`: {err}");
    assert!(err.contains(&format!("{case}.toml")), "{case}: message lacks the file: {err}");
    assert!(!err.contains("panicked"), "{case}: {err}");
    assert!(!out.exists(), "{case}: output written");
}

fn with_header(rest: &str) -> Vec<u8> {
    format!("{HEADER}{rest}").into_bytes()
}

#[test]
fn unknown_key_is_rejected_with_its_line() {
    rejects_file("unknown", &with_header("[sim]\ndt_ms = 1\n[reference.sine]\n"), "dt_ms");
    rejects_file("unknown-line", &with_header("[sim]\ndt_ms = 1\n[reference.sine]\n"), "line 6");
}

#[test]
fn wrong_type_is_rejected() {
    rejects_file("wrongtype", &with_header("[plant]\nmass_kg = \"heavy\"\n[reference.sine]\n"), "mass_kg");
}

#[test]
fn nan_and_infinities_are_rejected_with_the_key_value_and_line() {
    rejects_file(
        "nan",
        &with_header("[plant]\nmass_kg = nan\n[reference.sine]\n"),
        "`plant.mass_kg` = NaN must be finite",
    );
    rejects_file(
        "posinf",
        &with_header("[plant]\nforce_constant = inf\n[reference.sine]\n"),
        "`plant.force_constant` = inf",
    );
    rejects_file("neginf", &with_header("[sensor]\nadc_min_v = -inf\n[reference.sine]\n"), "`sensor.adc_min_v` = -inf");
    rejects_file("nan-line", &with_header("[plant]\nmass_kg = nan\n[reference.sine]\n"), "line 6");
}

#[test]
fn zero_negative_and_too_long_periods_are_rejected() {
    rejects_file("zero-period", &with_header("[sim]\ndt_s = 0.0\n[reference.sine]\n"), "`sim.dt_s` = 0 must be > 0");
    rejects_file("neg-period", &with_header("[sim]\ndt_s = -0.001\n[reference.sine]\n"), "sim.dt_s");
    rejects_file(
        "period-ge-duration",
        &with_header("[sim]\ndt_s = 0.01\nduration_s = 0.01\n[reference.sine]\n"),
        "`sim.duration_s` = 0.01 must be longer than sim.dt_s",
    );
    rejects_file("zero-substeps", &with_header("[sim]\nn_sub = 0\n[reference.sine]\n"), "sim.n_sub");
}

#[test]
fn out_of_range_gaps_and_cutoffs_are_rejected() {
    rejects_file("gap", &with_header("[plant]\ninitial_gap_mm = 9.5\n[reference.sine]\n"), "plant.initial_gap_mm");
    rejects_file(
        "level",
        &with_header("[sim]\nduration_s = 40\n[reference.positioning]\nlevels_mm = [7.0, -1.0]\n"),
        "reference.positioning.levels_mm",
    );
    rejects_file(
        "nyquist",
        &with_header("[controller]\nmeasurement_filter_hz = 500.0\n[reference.sine]\n"),
        "controller.measurement_filter_hz",
    );
    let xy =
        "[meta]\nname = \"t\"\nsystem = \"xy-table\"\ncontroller = \"rrnn-smc\"\n[reference.circle]\nradius_mm = 70\n";
    rejects_file("travel", xy.as_bytes(), "travel");
}

#[test]
fn truncated_empty_and_binary_files_are_rejected() {
    rejects_file("truncated", &with_header("[sim\ndt_s = 0.001\n"), "line 5");
    rejects_file("empty", b"", "meta");
    rejects_file("binary", b"\x00\xff\xfe\x80 not toml", "not UTF-8");
}

#[test]
fn unknown_scenario_controller_and_bad_set_are_rejected_without_output() {
    let dir = tmp("cli");
    for (args, needle) in [
        (vec!["run", "no-such"], "no-such"),
        (vec!["run", "maglev-sine-1hz", "--controller", "lqr"], "lqr"),
        (vec!["run", "maglev-sine-1hz", "--set", "plant.mass_g=1"], "mass_g"),
        (vec!["run", "maglev-sine-1hz", "--set", "plant.mass_kg=inf"], "plant.mass_kg"),
        (vec!["run", "maglev-sine-1hz", "--set", "sim.dt_s=-1"], "sim.dt_s"),
        (vec!["run", "maglev-sine-1hz", "--set", "=3"], "KEY=VALUE"),
        (vec!["run", "maglev-sine-1hz", "--seed", "minus-one"], "--seed"),
        (vec!["reproduce", "--paper", "c"], "--paper"),
    ] {
        let out = dir.join("out");
        let mut full = args.clone();
        full.extend(["--out", out.to_str().unwrap()]);
        let o = neuroctl(&full);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{args:?}: {}", stderr(&o));
        assert!(!out.exists(), "{args:?} wrote output");
    }
}

/// Runs and returns (exit code, result.json, trace rows).
fn run_fault(args: &[&str], name: &str) -> (Option<i32>, serde_json::Value, usize) {
    let out = tmp(name).join("out");
    let mut full: Vec<&str> = args.to_vec();
    full.extend(["--out", out.to_str().unwrap()]);
    let o = neuroctl(&full);
    let r = json(&out.join("result.json"));
    let rows = std::fs::read_to_string(out.join("trace.csv")).unwrap().lines().count() - 1;
    (o.status.code(), r, rows)
}

#[test]
fn an_unstable_gain_set_ends_in_a_contact_fault_with_a_partial_trace() {
    // Without derivative action the levitation loop is unstable.
    let (code, r, rows) =
        run_fault(&["run", "maglev-sine-1hz", "--controller", "pid", "--set", "controller.gains.kd=0"], "unstable");
    assert_eq!(code, Some(0));
    assert_eq!(r["status"], "fault");
    let fault = r["fault"].as_str().unwrap();
    assert!(fault.contains("ball stuck to the magnet") || fault.contains("ball dropped to the floor"), "{fault}");
    assert!(r["metrics"]["ss_max_sq_err_mm2"].is_null());
    assert!(rows > 0 && rows < 8000, "{rows} rows");
    // And --fail-on-fault makes it exit 3.
    let (code, _, _) = run_fault(
        &["run", "maglev-sine-1hz", "--controller", "pid", "--set", "controller.gains.kd=0", "--fail-on-fault"],
        "unstable3",
    );
    assert_eq!(code, Some(3));
}

#[test]
fn a_sensor_returning_nan_ends_the_run_at_once() {
    let (_, r, rows) = run_fault(&["run", "maglev-sine-10hz", "--set", "faults.sensor_nan_at_s=0.5"], "nan");
    assert_eq!(r["status"], "fault");
    let fault = r["fault"].as_str().unwrap();
    assert!(fault.contains("non-finite measurement") && fault.contains("sample 500"), "{fault}");
    assert_eq!(rows, 500);
    let (_, r, rows) = run_fault(&["run", "xy-window", "--set", "faults.sensor_nan_at_s=0.25"], "nan-xy");
    assert!(r["fault"].as_str().unwrap().contains("non-finite measurement on x"));
    assert_eq!(rows, 250);
    assert!(r["metrics"]["mean_um"].is_null());
}

#[test]
fn a_load_that_drives_an_axis_into_its_travel_end_is_a_fault() {
    let (_, r, rows) = run_fault(
        &[
            "run",
            "xy-window",
            "--controller",
            "smc-pid",
            "--set",
            "plant.loads=[{axis = \"x\", t_s = 0.2, torque_nm = 8.0}]",
            // The built-in scenario's held-saturation fault would end the run first.
            "--set",
            "faults.max_saturation_s=0",
        ],
        "travel",
    );
    assert_eq!(r["status"], "fault");
    let fault = r["fault"].as_str().unwrap();
    assert!(fault.contains("x axis at its travel end"), "{fault}");
    assert!(rows > 200 && rows < 20_000, "{rows}");
}

#[test]
fn held_saturation_is_a_fault_when_the_scenario_sets_a_limit() {
    let (_, r, _) = run_fault(
        &[
            "run",
            "xy-window",
            "--controller",
            "smc-pid",
            "--set",
            "faults.max_saturation_s=0.05",
            "--set",
            "faults.travel_end_is_fault=false",
            "--set",
            "plant.loads=[{axis = \"y\", t_s = 0.1, torque_nm = 8.0}]",
        ],
        "sat",
    );
    assert!(r["fault"].as_str().unwrap().contains("y actuator saturated for longer than 0.05 s"), "{}", r["fault"]);
}

fn read_dir_sorted(p: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(p)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (e.file_name().to_string_lossy().into_owned(), std::fs::read(e.path()).unwrap())
        })
        .collect();
    v.sort();
    v
}

#[test]
fn same_seed_gives_identical_bits_and_another_seed_changes_the_noise() {
    let a = tmp("det-a");
    let b = tmp("det-b");
    let c = tmp("det-c");
    for (dir, seed) in [(&a, "5"), (&b, "5"), (&c, "6")] {
        let o = neuroctl(&["run", "maglev-sine-10hz", "--seed", seed, "--out", dir.to_str().unwrap()]);
        assert!(o.status.success());
    }
    assert_eq!(read_dir_sorted(&a), read_dir_sorted(&b));
    assert_ne!(std::fs::read(a.join("trace.csv")).unwrap(), std::fs::read(c.join("trace.csv")).unwrap());
}

#[test]
fn reproduce_is_identical_with_one_or_two_threads() {
    let one = tmp("jobs1");
    let two = tmp("jobs2");
    for (dir, jobs) in [(&one, "1"), (&two, "2")] {
        let o = neuroctl(&["reproduce", "--quick", "--paper", "b", "--jobs", jobs, "--out", dir.to_str().unwrap()]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    // results.json: identical but for the provenance's command line, thread
    // count and wall time (which say how the job ran, not what it computed).
    let results = |dir: &std::path::Path| {
        let mut v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("results.json")).unwrap()).unwrap();
        let p = v["provenance"].as_object_mut().expect("results.json has its provenance");
        for k in ["command", "threads", "wall_s"] {
            assert!(p.remove(k).is_some(), "provenance lacks {k}");
        }
        v
    };
    assert_eq!(results(&one), results(&two));
    assert_eq!(read_dir_sorted(&one.join("tables")), read_dir_sorted(&two.join("tables")));
    assert_eq!(
        std::fs::read(one.join("claims").join("claims.json")).unwrap(),
        std::fs::read(two.join("claims").join("claims.json")).unwrap()
    );
    assert_eq!(read_dir_sorted(&one.join("traces")), read_dir_sorted(&two.join("traces")));
    assert_eq!(read_dir_sorted(&one.join("results")), read_dir_sorted(&two.join("results")));
}

#[test]
fn an_interrupted_reproduce_leaves_no_partial_files() {
    let out = tmp("interrupt");
    let mut child = Command::new(env!("CARGO_BIN_EXE_neuroctl"))
        .args(["reproduce", "--jobs", "1", "--out", out.to_str().unwrap()])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Wait for the first finished trace, then interrupt.
    let traces = out.join("traces");
    let start = std::time::Instant::now();
    while std::fs::read_dir(&traces).map(|d| d.count()).unwrap_or(0) == 0 {
        assert!(start.elapsed().as_secs() < 120, "no trace appeared");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let status = Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(status.success());
    let code = child.wait().unwrap().code();
    assert_eq!(code, Some(130), "interrupted reproduce exits 130");
    // No report, no results.json, no temporary files; every kept trace and
    // result is complete.
    assert!(!out.join("report.html").exists() && !out.join("report.md").exists());
    assert!(!out.join("results.json").exists());
    for sub in ["traces", "results"] {
        for (name, bytes) in read_dir_sorted(&out.join(sub)) {
            assert!(!name.starts_with('.'), "temporary file {name}");
            if sub == "traces" {
                let text = String::from_utf8(bytes).unwrap();
                let width = text.lines().next().unwrap().split(',').count();
                assert!(text.ends_with('\n'));
                assert!(text.lines().all(|l| l.split(',').count() == width), "{name} is not complete");
            } else {
                let v: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
                assert!(v["status"].is_string());
            }
        }
    }
}

#[test]
fn a_rerun_removes_the_temporaries_of_a_killed_run_but_never_a_running_ones() {
    let out = tmp("sigkill");
    let dir = out.to_str().unwrap();
    // A long run (its trace is streamed into `.trace.csv.tmp-PID`), killed
    // with SIGKILL once the temporary is there: nothing can clean up.
    let mut child = Command::new(env!("CARGO_BIN_EXE_neuroctl"))
        .args(["run", "maglev-positioning", "--controller", "pid", "--set", "sim.duration_s=1900", "--out", dir])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let killed = out.join(format!(".trace.csv.tmp-{}", child.id()));
    let start = std::time::Instant::now();
    while std::fs::metadata(&killed).map(|m| m.len()).unwrap_or(0) == 0 {
        assert!(start.elapsed().as_secs() < 120, "no temporary trace appeared");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(killed.exists(), "SIGKILL leaves the temporary");
    assert!(!out.join("trace.csv").exists());
    // A temporary of a process that runs (this test) is another run's, still writing.
    let live = out.join(format!(".trace.csv.tmp-{}", std::process::id()));
    std::fs::write(&live, b"t_s\n").unwrap();
    // A file that only looks like one is not ours.
    let foreign = out.join(".notes.tmp-1");
    std::fs::write(&foreign, b"mine").unwrap();
    let o = neuroctl(&[
        "run",
        "maglev-sine-1hz",
        "--controller",
        "pid",
        "--set",
        "sim.duration_s=4.0",
        "--set",
        "metrics.settle_s=1.0",
        "--out",
        dir,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!killed.exists(), "the killed run's temporary is removed");
    assert!(stderr(&o).contains("removed 1 temporary file"), "{}", stderr(&o));
    assert!(live.exists() && foreign.exists(), "a running process' temporary and a foreign file are kept");
    assert!(out.join("trace.csv").exists() && out.join("result.json").exists());
}
