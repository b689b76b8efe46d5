//! Regression tests of issue 18 (hardening): each test is named after a
//! defect an attack with generated inputs found, and runs the input that
//! showed it. Every rejection must be exit code 2 with one line on stderr
//! naming the key or option, never a panic, an abort or a hang.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// A command still running after this long is a hang (not a timing
/// assertion: every command here is rejected before any computation).
const HANG: Duration = Duration::from_secs(60);

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("neuroctl-hard-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn spawn(args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_neuroctl"))
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("runs")
}

/// Waits for `child`, killing it and failing the test if it hangs.
fn finish(mut child: Child, what: &str) -> Output {
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > HANG {
            let _ = child.kill();
            panic!("{what}: still running after {HANG:?} (a hang)");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

fn neuroctl(args: &[&str]) -> Output {
    finish(spawn(args), &format!("{args:?}"))
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Exit 2, exactly one line on stderr, containing every needle, no panic.
fn rejects(args: &[&str], needles: &[&str]) -> String {
    let o = neuroctl(args);
    let err = stderr(&o);
    let shown: String = err.chars().take(400).collect();
    assert_eq!(o.status.code(), Some(2), "{args:?}: {shown}");
    assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: not one line: {shown}");
    assert!(!err.contains("panicked"), "{args:?}: {shown}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: the message lacks `{n}`: {shown}");
    }
    err
}

fn out_arg(dir: &Path) -> String {
    dir.join("out").to_str().unwrap().to_string()
}

#[test]
fn a_huge_dt_s_is_rejected_before_the_pid_design_runs_instead_of_hanging() {
    let dir = tmp("dt");
    let out = out_arg(&dir);
    for cmd in ["show", "design"] {
        rejects(&[cmd, "maglev-sine-10hz", "--set", "sim.dt_s=1e308"], &["sim.dt_s"]);
    }
    rejects(&["run", "maglev-sine-10hz", "--set", "sim.dt_s=1e305", "--out", &out], &["sim.dt_s"]);
    rejects(
        &[
            "sweep",
            "maglev-sine-10hz",
            "--set",
            "sim.dt_s=1e308",
            "--vary",
            "plant.mass_kg=scale:0.9:1.1",
            "--out",
            &out,
        ],
        &["sim.dt_s"],
    );
    assert!(!Path::new(&out).exists(), "nothing written");
}

#[test]
fn sweep_samples_beyond_the_limit_are_rejected_instead_of_overflowing_or_aborting() {
    let out = out_arg(&tmp("samples"));
    for n in ["18446744073709551615", "100000000000", "100001"] {
        rejects(
            &["sweep", "maglev-sine-10hz", "--vary", "plant.mass_kg=scale:0.9:1.1", "--samples", n, "--out", &out],
            &["--samples", "100000"],
        );
    }
}

#[test]
fn a_1000_cubed_grid_is_rejected_instead_of_allocating_32_gb() {
    let out = out_arg(&tmp("grid"));
    let list: Vec<String> = (1..=1000).map(|i| format!("{}", 0.5 + i as f64 * 1e-4)).collect();
    let v = |k: &str| format!("{k}=list:{}", list.join(","));
    let (a, b, c) = (v("plant.mass_kg"), v("sensor.adc_max_v"), v("actuator.amp_gain_a_per_v"));
    rejects(
        &["sweep", "maglev-sine-10hz", "--grid", "--vary", &a, "--vary", &b, "--vary", &c, "--out", &out],
        &["--grid", "100000"],
    );
}

#[test]
fn jobs_100000_is_rejected_instead_of_spawning_thousands_of_threads() {
    let out = out_arg(&tmp("jobs"));
    rejects(
        &["sweep", "maglev-sine-10hz", "--vary", "plant.mass_kg=scale:0.9:1.1", "--jobs", "100000", "--out", &out],
        &["--jobs 100000", "cores"],
    );
    rejects(&["reproduce", "--jobs", "0", "--out", &out], &["--jobs"]);
}

#[test]
fn a_run_of_1e11_samples_is_rejected_instead_of_allocating_800_gb() {
    let out = out_arg(&tmp("long"));
    rejects(
        &["run", "maglev-sine-10hz", "--set", "sim.duration_s=100000", "--set", "sim.dt_s=0.000001", "--out", &out],
        &["sim.duration_s", "samples"],
    );
}

#[test]
fn a_scenario_file_without_end_is_read_with_a_limit() {
    let out = out_arg(&tmp("devzero"));
    rejects(&["run", "/dev/zero", "--out", &out], &["/dev/zero", "limit"]);
}

#[test]
fn fixed_length_arrays_with_extra_or_missing_entries_are_rejected_not_truncated() {
    let out = out_arg(&tmp("arrays"));
    rejects(
        &["run", "xy-window", "--set", "controller.x.alpha=[1,1,1,1,1,1]", "--out", &out],
        &["controller.x.alpha", "5"],
    );
    rejects(
        &["show", "xy-window", "--set", "reference.window.origin_mm=[10,60,3]"],
        &["reference.window.origin_mm", "2"],
    );
    rejects(&["show", "xy-window", "--set", "reference.window.origin_mm=[10]"], &["reference.window.origin_mm"]);
    // 20 000 widths: the message stays one short line.
    let widths = format!("controller.identifier.widths=[{}]", vec!["3.0"; 20_000].join(","));
    let err = rejects(&["show", "maglev-sine-10hz", "--set", &widths], &["controller.identifier.widths", "characters"]);
    assert!(err.len() < 1000, "the value is echoed whole: {} bytes", err.len());
}

#[test]
fn an_x_y_duration_shorter_than_the_reference_is_rejected() {
    let out = out_arg(&tmp("xyshort"));
    rejects(&["run", "xy-window", "--set", "sim.duration_s=1", "--out", &out], &["sim.duration_s", "reference"]);
    rejects(&["show", "xy-circle", "--set", "sim.duration_s=1"], &["sim.duration_s", "reference"]);
}

#[test]
fn huge_and_tiny_physical_quantities_are_rejected_with_their_range() {
    for (scenario, set) in [
        ("xy-window", "reference.window.segment_time_s=1e308"),
        ("xy-window", "reference.window.cycles=1e308"),
        ("xy-window", "plant.x.encoder_um=1e-308"),
        ("xy-window", "plant.x.torque_lag_ms=1e308"),
        ("maglev-sine-10hz", "sensor.adc_max_v=1e308"),
        ("maglev-sine-10hz", "actuator.amp_gain_a_per_v=1e308"),
        ("maglev-sine-10hz", "actuator.current_max_a=1e308"),
    ] {
        let key = set.split_once('=').unwrap().0;
        rejects(&["show", scenario, "--set", set], &[&format!("`{key}`"), "must be"]);
    }
}

#[test]
fn a_zero_torque_lag_is_rejected_naming_the_axis_that_has_it() {
    // The lag's 1 µs mode needs far more sub-steps than the default: the
    // message names the axis whose lag it is (y here), not x.
    let err =
        rejects(&["show", "xy-window", "--set", "plant.y.torque_lag_ms=0"], &["plant.y.torque_lag_ms", "sim.n_sub"]);
    assert!(!err.contains("plant.x."), "{err}");
    rejects(&["show", "xy-window", "--set", "plant.x.torque_lag_ms=0"], &["plant.x.torque_lag_ms"]);
}

#[test]
fn a_set_with_a_newline_is_rejected_instead_of_dropping_the_second_line() {
    rejects(&["show", "maglev-sine-10hz", "--set", "plant.mass_kg=0.75\nbogus = 1"], &["--set", "control character"]);
    rejects(&["show", "maglev-sine-10hz", "--set", "plant.mass_kg=0.75 bogus = 1"], &["plant.mass_kg"]);
}

#[test]
fn the_full_u64_seed_is_taken_by_set_and_by_files_as_by_seed() {
    let o = neuroctl(&["show", "maglev-sine-10hz", "--set", "sim.seed=18446744073709551615"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("18446744073709551615"));
    let dir = tmp("seed");
    let f = dir.join("seed.toml");
    std::fs::write(&f, "[meta]\nsystem = \"maglev\"\n[sim]\nseed = \"18446744073709551615\"\n[reference.sine]\n")
        .unwrap();
    let o = neuroctl(&["show", f.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    rejects(&["show", "maglev-sine-10hz", "--set", "sim.seed=-1"], &["sim.seed"]);
    rejects(&["show", "maglev-sine-10hz", "--set", "sim.seed=18446744073709551616"], &["sim.seed"]);
}

#[test]
fn an_internal_name_never_appears_in_a_message_only_the_users_key() {
    let err = rejects(
        &["show", "maglev-sine-10hz", "--set", "plant.current_bandwidth_hz=1e308"],
        &["plant.current_bandwidth_hz"],
    );
    assert!(!err.contains("amp_gain_v_per_a"), "{err}");
}

#[test]
fn control_characters_from_the_input_are_escaped_not_echoed() {
    let err = rejects(&["show", "maglev-sine-10hz", "--set", "plant.mass_g\u{1b}[31m=1"], &["--set"]);
    assert!(!err.contains('\u{1b}'), "raw ESC on the terminal: {err:?}");
    let dir = tmp("esc");
    let f = dir.join("esc.toml");
    std::fs::write(&f, "[meta]\nsystem = \"maglev\"\n[plant]\n\"mass\u{1b}[2J\" = 1\n[reference.sine]\n").unwrap();
    let err = rejects(&["show", f.to_str().unwrap()], &["line 4"]);
    assert!(!err.contains('\u{1b}'), "raw ESC on the terminal: {err:?}");
}

#[test]
fn toml_parse_errors_are_one_line_with_the_position_and_the_full_key() {
    let dir = tmp("toml");
    for (name, body, needles) in [
        ("header", "[meta]\nsystem = \"maglev\"\n[plant\n", &["line 3"][..]),
        (
            "unknown",
            "[meta]\nsystem = \"maglev\"\n[plant]\nmas_kg = 1\n[reference.sine]\n",
            &["line 4", "plant.mas_kg", "plant.mass_kg"],
        ),
        (
            "type",
            "[meta]\nsystem = \"maglev\"\n[plant]\nmass_kg = \"heavy\"\n[reference.sine]\n",
            &["line 4", "plant.mass_kg"],
        ),
        (
            "kind",
            "[meta]\nsystem = \"maglev\"\n[plant]\nforce_law = \"inv\"\n[reference.sine]\n",
            &["plant.force_law", "inverse-square"],
        ),
    ] {
        let f = dir.join(format!("{name}.toml"));
        std::fs::write(&f, body).unwrap();
        let mut n = needles.to_vec();
        n.push(f.file_name().unwrap().to_str().unwrap());
        rejects(&["show", f.to_str().unwrap()], &n);
    }
}

#[test]
fn n_sub_below_the_rk4_stability_limit_is_rejected_with_the_smallest_stable() {
    for n in ["1", "2"] {
        rejects(
            &["show", "maglev-sine-10hz", "--set", &format!("sim.n_sub={n}")],
            &["sim.n_sub", "plant.current_bandwidth_hz", "smallest stable sim.n_sub is 3"],
        );
    }
    let o = neuroctl(&["show", "maglev-sine-10hz", "--set", "sim.n_sub=3"]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn varying_sim_seed_is_rejected_instead_of_being_overridden_by_the_sample_seed() {
    let out = out_arg(&tmp("varyseed"));
    rejects(&["sweep", "maglev-sine-10hz", "--vary", "sim.seed=list:1,2", "--out", &out], &["sim.seed", "--seed"]);
}

#[test]
fn two_vary_on_one_key_are_rejected_instead_of_the_last_winning() {
    let out = out_arg(&tmp("varytwice"));
    rejects(
        &[
            "sweep",
            "maglev-sine-10hz",
            "--vary",
            "plant.mass_kg=list:1,2",
            "--vary",
            "plant.mass_kg=list:3,4",
            "--out",
            &out,
        ],
        &["plant.mass_kg"],
    );
    rejects(
        &[
            "sweep",
            "maglev-sine-10hz",
            "--vary",
            "plant.mass_kg=list:1,2",
            "--vary",
            "plant.mass_kg+sensor.adc_max_v=list:3,4",
            "--out",
            &out,
        ],
        &["plant.mass_kg"],
    );
}

#[test]
fn an_integer_key_takes_integer_draws_instead_of_marking_every_sample_invalid() {
    let dir = tmp("intkey");
    let out = dir.join("grid");
    let o = neuroctl(&[
        "sweep",
        "maglev-sine-10hz",
        "--controller",
        "pid",
        "--vary",
        "sensor.adc_bits=list:12,14,16",
        "--grid",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("sweep.json")).unwrap()).unwrap();
    let s = v["samples"].as_array().unwrap();
    assert_eq!(s.len(), 3);
    for (x, want) in s.iter().zip([12.0, 14.0, 16.0]) {
        assert_eq!(x["status"], "ok", "{x}");
        assert_eq!(x["params"]["sensor.adc_bits"].as_f64(), Some(want));
    }
    // uniform draws integers of [⌈LO⌉, ⌊HI⌋]; a real list or a factor is refused.
    let out = dir.join("uniform");
    let o = neuroctl(&[
        "sweep",
        "maglev-sine-10hz",
        "--controller",
        "pid",
        "--vary",
        "sensor.adc_bits=uniform:11.5:13.5",
        "--samples",
        "6",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("sweep.json")).unwrap()).unwrap();
    for x in v["samples"].as_array().unwrap() {
        let b = x["params"]["sensor.adc_bits"].as_f64().unwrap();
        assert!(b == 12.0 || b == 13.0, "{b}");
        assert_eq!(x["status"], "ok", "{x}");
    }
    let o = out.to_str().unwrap();
    rejects(&["sweep", "maglev-sine-10hz", "--vary", "sensor.adc_bits=list:12.5", "--out", o], &["sensor.adc_bits"]);
    rejects(
        &["sweep", "maglev-sine-10hz", "--vary", "sensor.adc_bits=scale:0.9:1.1", "--out", o],
        &["sensor.adc_bits"],
    );
}

#[test]
fn sweep_merge_refuses_a_missing_a_repeated_or_a_foreign_shard() {
    let dir = tmp("merge");
    let shard = |i: usize, seed: &str| {
        let out = dir.join(format!("s{i}-{seed}"));
        let o = neuroctl(&[
            "sweep",
            "maglev-sine-10hz",
            "--controller",
            "pid",
            "--vary",
            "plant.mass_kg=scale:0.9:1.1",
            "--samples",
            "3",
            "--seed",
            seed,
            "--shard",
            &format!("{i}/3"),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        out.to_str().unwrap().to_string()
    };
    let (s0, s1, s2, f1) = (shard(0, "1"), shard(1, "1"), shard(2, "1"), shard(1, "5"));
    let merged = dir.join("merged");
    let m = merged.to_str().unwrap();
    rejects(&["sweep-merge", &s0, &s2, "--out", m], &["1/3", "missing"]);
    rejects(&["sweep-merge", &s0, &s0, &s2, "--out", m], &["0/3"]);
    rejects(&["sweep-merge", &s0, &f1, &s2, "--out", m], &["different sweeps"]);
    assert!(!merged.exists(), "a refused merge wrote output");
    let o = neuroctl(&["sweep-merge", &s0, &s1, &s2, "--out", m]);
    assert!(o.status.success(), "{}", stderr(&o));
}

fn signal(child: &Child, sig: &str) {
    let ok = Command::new("kill").args([sig, &child.id().to_string()]).status().unwrap().success();
    assert!(ok, "kill {sig}");
}

fn temporaries(dir: &Path) -> Vec<String> {
    let mut found = Vec::new();
    for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.contains(".tmp-") {
            found.push(name);
        }
        if e.path().is_dir() {
            found.extend(temporaries(&e.path()));
        }
    }
    found
}

#[test]
fn a_sigterm_during_the_trace_write_exits_130_and_leaves_no_temporary_files() {
    let dir = tmp("sigterm");
    let out = dir.join("out");
    // 400 000 samples: the trace write takes long enough to be caught.
    let child = spawn(&["run", "maglev-sine-1hz", "--set", "sim.duration_s=400", "--out", out.to_str().unwrap()]);
    let start = Instant::now();
    let mut caught = false;
    while start.elapsed() < HANG {
        if !temporaries(&out).is_empty() {
            caught = true;
            break;
        }
        if out.join("trace.csv").exists() {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    signal(&child, "-TERM");
    let o = finish(child, "run under SIGTERM");
    if caught {
        assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
    } else {
        println!("NOTE: the run ended before its trace write was caught; the clean-up is checked the same way");
    }
    assert_eq!(temporaries(&out), Vec::<String>::new(), "temporary files left");
}

#[test]
fn a_second_sigint_stops_a_sweep_at_once_with_130_and_no_temporary_files() {
    let dir = tmp("sigint");
    let out = dir.join("out");
    // Samples of several seconds each: the first SIGINT lets them finish,
    // the second must end the process at once.
    let child = spawn(&[
        "sweep",
        "maglev-sine-1hz",
        "--controller",
        "pid",
        "--set",
        "sim.duration_s=1500",
        "--vary",
        "plant.mass_kg=scale:0.99:1.01",
        "--samples",
        "8",
        "--jobs",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    std::thread::sleep(Duration::from_millis(700));
    signal(&child, "-INT");
    std::thread::sleep(Duration::from_millis(300));
    signal(&child, "-INT");
    let o = finish(child, "sweep under two SIGINTs");
    assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
    assert_eq!(temporaries(&out), Vec::<String>::new(), "temporary files left");
}

#[test]
fn a_line_that_is_only_an_equals_sign_and_a_value_is_rejected_not_a_panic() {
    // Found by the `scenario` fuzz target (an overflow locating the key).
    let dir = tmp("equals");
    let f = dir.join("equals.toml");
    std::fs::write(&f, b"=t4\xff").unwrap();
    rejects(&["show", f.to_str().unwrap()], &["equals.toml"]);
}

#[test]
fn a_huge_rt_duration_is_named_as_the_number_given_not_324_digits() {
    let out = out_arg(&tmp("rtdur"));
    let err =
        rejects(&["rt", "maglev-sine-1hz", "--rig", "sim", "--duration", "1e308", "--out", &out], &["sim.duration_s"]);
    assert!(err.contains("1e308") && !err.contains("characters"), "{err}");
}

#[test]
fn a_bad_argument_is_one_line_not_a_usage_dump() {
    for args in [
        &["run", "--bogus"][..],
        &["rt", "maglev-sine-1hz", "--duration", "-1"],
        &["sweep"],
        &["run", "x", "--jobs", "z"],
    ] {
        rejects(args, &["error"]);
    }
}

/// A short run folder (result.json and trace.csv) to attack `plot` with.
fn run_folder(name: &str) -> PathBuf {
    let dir = tmp(name);
    let out = dir.join("run");
    let o = neuroctl(&[
        "run",
        "maglev-sine-10hz",
        "--controller",
        "pid",
        "--set",
        "sim.duration_s=2.0",
        "--set",
        "metrics.settle_s=0.5",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    out
}

#[test]
fn plot_refuses_a_3_gib_trace_by_its_size_instead_of_reading_it_into_memory() {
    let out = run_folder("plot-huge");
    // Sparse: 3 GiB on no disk; before the fix plot read it whole (8.7 GB).
    std::fs::OpenOptions::new().write(true).open(out.join("trace.csv")).unwrap().set_len(3 << 30).unwrap();
    let err = rejects(&["plot", out.to_str().unwrap()], &["trace.csv", "3 GiB", "1 GiB limit"]);
    assert!(!out.join("figures").exists(), "{err}");
}

#[test]
fn plot_draws_a_trace_with_a_1e308_row_instead_of_spinning() {
    let out = run_folder("plot-1e308");
    let path = out.join("trace.csv");
    let text = std::fs::read_to_string(&path).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let (r, g) =
        (header.iter().position(|h| *h == "ref_gap_mm").unwrap(), header.iter().position(|h| *h == "gap_mm").unwrap());
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let mid = lines.len() / 2;
    let mut cells: Vec<String> = lines[mid].split(',').map(str::to_string).collect();
    (cells[r], cells[g]) = ("1e308".into(), "-1e308".into());
    lines[mid] = cells.join(",");
    std::fs::write(&path, lines.join("\n") + "\n").unwrap();
    // `finish` fails the test if plot is still running after HANG.
    let o = neuroctl(&["plot", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.join("figures/run-response.png").exists());
}

#[test]
fn resume_refuses_an_oversized_samples_file_by_its_size_before_reading_it() {
    let dir = tmp("resume-huge");
    let out = dir.join("sweep");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::File::create(out.join("samples.jsonl")).unwrap().set_len(3 << 30).unwrap();
    let args = [
        "sweep",
        "maglev-sine-1hz",
        "--vary",
        "plant.mass_kg=scale:0.9:1.1",
        "--samples",
        "2",
        "--resume",
        "--out",
        out.to_str().unwrap(),
    ];
    rejects(&args, &["--resume", "samples.jsonl", "3 GiB", "1 GiB limit"]);
}

#[test]
fn tiny_and_huge_values_in_messages_are_short_and_name_the_key_given() {
    // A saturation limit of 1e-308 s: the fault reads `1e-308 s`, not 308 zeros
    // (the short staircase holds the DAC at its limit for a sample).
    let out = out_arg(&tmp("sat-tiny"));
    let mut args = vec!["run", "maglev-positioning", "--set", "faults.max_saturation_s=1e-308", "--out", &out];
    args.extend([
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
    let o = neuroctl(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(Path::new(&out).join("result.json")).unwrap()).unwrap();
    let f = r["fault"].as_str().unwrap_or_else(|| panic!("no saturation fault: {r}"));
    assert!(f.contains("longer than 1e-308 s") && f.len() < 120, "{f}");
    assert!(String::from_utf8_lossy(&o.stdout).len() < 2000, "a short summary");
    // K_s = 1e-308 derives an infinite input scale: the message names K_s.
    let err = rejects(
        &["run", "xy-circle", "--set", "controller.x.ks=1e-308", "--out", &out_arg(&tmp("ks-tiny"))],
        &["`controller.x.ks` = 1e-308", "controller.x.e_scale_um"],
    );
    assert!(!err.contains("K_s λ = 0") && !err.contains(": `controller.x.e_scale_um` ="), "{err}");
}

#[test]
fn a_gain_that_leaves_a_derived_input_scale_out_of_range_is_named_as_given() {
    // λ = 1e-300 derives e_scale = 1.7e303 µm; K_s = 0 derives none.
    for (set, key) in [
        ("controller.y.lambda_per_s=1e-300", "`controller.y.lambda_per_s` = 1e-300"),
        ("controller.x.ks=0", "`controller.x.ks` = 0"),
    ] {
        let err = rejects(&["run", "xy-circle", "--set", set, "--out", &out_arg(&tmp("scale-key"))], &[key]);
        assert!(
            !err.contains(": `controller.x.e_scale_um` =") && !err.contains(": `controller.y.e_scale_um` ="),
            "{err}"
        );
    }
    // A scale given outright is checked as given.
    rejects(
        &["run", "xy-circle", "--set", "controller.x.e_scale_um=0", "--out", &out_arg(&tmp("scale-given"))],
        &["`controller.x.e_scale_um` = 0 must be > 0"],
    );
}
