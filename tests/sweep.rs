//! `neuroctl sweep` and `sweep-merge`: reproducible for any thread count,
//! sharded-then-merged equals unsharded, and bad `--vary` is rejected.

use std::path::PathBuf;
use std::process::{Command, Output};

fn neuroctl(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_neuroctl")).args(args).output().expect("runs")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("neuroctl-sweep-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

const BASE: [&str; 10] = [
    "sweep",
    "maglev-sine-10hz",
    "--controller",
    "pid",
    "--vary",
    "plant.mass_kg=scale:0.8:1.2",
    "--vary",
    "plant.force_constant=uniform:7.2e-6:1.08e-5",
    "--set",
    "sim.duration_s=3.5",
];

fn sweep(extra: &[&str], out: &std::path::Path) -> Output {
    let mut args: Vec<&str> = BASE.to_vec();
    args.extend(["--set", "metrics.settle_s=0.5", "--samples", "24", "--seed", "9"]);
    args.extend(extra);
    args.extend(["--out", out.to_str().unwrap()]);
    neuroctl(&args)
}

#[test]
fn sweep_is_identical_for_one_and_two_threads_and_reports_every_sample() {
    let (a, b) = (tmp("j1"), tmp("j2"));
    let oa = sweep(&["--jobs", "1"], &a);
    assert!(oa.status.success(), "{}", String::from_utf8_lossy(&oa.stderr));
    assert!(sweep(&["--jobs", "2"], &b).status.success());
    let ja = std::fs::read(a.join("sweep.json")).unwrap();
    assert!(ja == std::fs::read(b.join("sweep.json")).unwrap(), "sweep.json differs between --jobs 1 and 2");
    let v: serde_json::Value = serde_json::from_slice(&ja).unwrap();
    for key in ["scenario", "controller", "seed", "samples", "summary"] {
        assert!(v.get(key).is_some(), "sweep.json lacks {key}");
    }
    let samples = v["samples"].as_array().unwrap();
    assert_eq!(samples.len(), 24);
    for (i, s) in samples.iter().enumerate() {
        assert_eq!(s["index"], i);
        let m = s["params"]["plant.mass_kg"].as_f64().unwrap();
        assert!((0.6..=0.9).contains(&m), "{m}");
        assert!(s["status"].is_string());
    }
    let st = &v["summary"]["metrics"]["ss_max_sq_err_mm2"];
    assert!(st["min"].as_f64().unwrap() <= st["median"].as_f64().unwrap());
    assert!(st["median"].as_f64().unwrap() <= st["p95"].as_f64().unwrap());
    assert!(st["p95"].as_f64().unwrap() <= st["max"].as_f64().unwrap());
    let csv = std::fs::read_to_string(a.join("sweep.csv")).unwrap();
    assert_eq!(csv.lines().count(), 25);
    assert!(csv.lines().next().unwrap().starts_with("index,plant.force_constant,plant.mass_kg,status"));
    assert!(a.join("figures/sweep-ss_max_sq_err_mm2.png").exists());
}

#[test]
fn sharded_then_merged_equals_unsharded() {
    let whole = tmp("whole");
    assert!(sweep(&[], &whole).status.success());
    let shards: Vec<PathBuf> = (0..3).map(|i| tmp(&format!("shard{i}"))).collect();
    for (i, d) in shards.iter().enumerate() {
        let label = format!("{i}/3");
        let o = sweep(&["--shard", &label], d);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let merged = tmp("merged");
    let mut args = vec!["sweep-merge"];
    let names: Vec<String> = shards.iter().map(|d| d.to_str().unwrap().to_string()).collect();
    args.extend(names.iter().map(String::as_str));
    args.extend(["--out", merged.to_str().unwrap()]);
    let o = neuroctl(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let read = |p: PathBuf| std::fs::read_to_string(p).unwrap();
    assert!(read(whole.join("sweep.json")) == read(merged.join("sweep.json")), "merged sweep.json differs");
    assert!(read(whole.join("sweep.csv")) == read(merged.join("sweep.csv")), "merged sweep.csv differs");
}

#[test]
fn grid_sweeps_cover_the_product_and_vary_axis_inertia() {
    let out = tmp("grid");
    let o = neuroctl(&[
        "sweep",
        "xy-window",
        "--controller",
        "smc-pid",
        "--vary",
        "plant.x.inertia_kg_m2=list:0.0029,0.0058",
        "--vary",
        "plant.y.static_nm+plant.x.static_nm=list:0.1,0.2,0.3",
        "--grid",
        "--set",
        "sim.duration_s=0.5",
        "--set",
        "reference.window.segment_time_s=0.05",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("sweep.json")).unwrap()).unwrap();
    let s = v["samples"].as_array().unwrap();
    assert_eq!(s.len(), 6);
    assert_eq!(s[0]["params"]["plant.x.inertia_kg_m2"], 0.0029);
    assert_eq!(s[5]["params"]["plant.x.inertia_kg_m2"], 0.0058);
    // One draw for linked keys.
    assert_eq!(s[4]["params"]["plant.x.static_nm"], s[4]["params"]["plant.y.static_nm"]);
}

#[test]
fn bad_vary_keys_and_distributions_are_rejected_clearly() {
    for (vary, needle) in [
        ("plant.mass=scale:0.8:1.2", "no such numeric key"),
        ("plant.mass_kg=gamma:1:2", "unknown distribution `gamma`"),
        ("plant.mass_kg=uniform:1", "2 finite numbers"),
        ("plant.mass_kg=uniform:2:1", "LO must not exceed HI"),
        ("plant.mass_kg", "expected KEY=DIST"),
        ("meta.name=list:1,2", "no such numeric key"),
    ] {
        let out = tmp("bad");
        let o =
            neuroctl(&["sweep", "maglev-sine-10hz", "--vary", vary, "--samples", "2", "--out", out.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{vary}: {err}");
        assert!(err.contains(needle), "{vary}: {err}");
        assert!(!out.join("sweep.json").exists());
    }
    let out = tmp("grid-bad");
    let o = neuroctl(&[
        "sweep",
        "maglev-sine-10hz",
        "--vary",
        "plant.mass_kg=scale:0.8:1.2",
        "--grid",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--grid needs list"));
    let o = neuroctl(&[
        "sweep",
        "maglev-sine-10hz",
        "--vary",
        "plant.mass_kg=scale:0.8:1.2",
        "--shard",
        "3/3",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
}

/// A command still running after this long is a hang (not a timing
/// assertion).
const HANG: std::time::Duration = std::time::Duration::from_secs(120);

/// The complete lines of `dir/samples.jsonl` (0 when it is not there yet).
fn complete_lines(dir: &std::path::Path) -> usize {
    std::fs::read(dir.join("samples.jsonl")).map_or(0, |b| b.iter().filter(|&&c| c == b'\n').count())
}

/// Starts a sweep of six samples of a few seconds each into `out`, waits
/// until the first sample is in `samples.jsonl`, sends `signal` and
/// returns the process's exit code.
fn interrupted_sweep(args: &[String], signal: &str) -> Option<i32> {
    let out = std::path::PathBuf::from(args.last().unwrap());
    let mut child = Command::new(env!("CARGO_BIN_EXE_neuroctl"))
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("runs");
    let start = std::time::Instant::now();
    while complete_lines(&out) < 2 {
        assert!(child.try_wait().unwrap().is_none(), "the sweep ended before its first sample was caught");
        assert!(start.elapsed() < HANG, "no sample after {HANG:?}");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let sent = Command::new("kill").args([signal, &child.id().to_string()]).status().unwrap();
    assert!(sent.success(), "kill {signal}");
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > HANG {
            let _ = child.kill();
            panic!("the sweep still runs {HANG:?} after {signal}");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.wait().unwrap().code()
}

#[test]
fn an_interrupted_sweep_keeps_whole_samples_and_a_resume_finishes_it_as_one_run_would() {
    let args = |out: &std::path::Path, extra: &[&str]| -> Vec<String> {
        let mut a: Vec<String> = [
            "sweep",
            "maglev-sine-1hz",
            "--controller",
            "pid",
            "--set",
            "sim.duration_s=150",
            "--vary",
            "plant.mass_kg=scale:0.9:1.1",
            "--samples",
            "6",
            "--seed",
            "5",
            "--jobs",
            "1",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        a.extend(extra.iter().map(|s| s.to_string()));
        a.extend(["--out".to_string(), out.to_str().unwrap().to_string()]);
        a
    };
    let run = |a: Vec<String>| Command::new(env!("CARGO_BIN_EXE_neuroctl")).args(a).output().expect("runs");
    let whole = tmp("resume-whole");
    let o = run(args(&whole, &[]));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(complete_lines(&whole), 7, "a header and six samples");

    // SIGINT: the sample under way finishes; every line is whole.
    let cut = tmp("resume-sigint");
    assert_eq!(interrupted_sweep(&args(&cut, &[]), "-INT"), Some(130));
    assert!(!cut.join("sweep.json").exists(), "an interrupted sweep wrote sweep.json");
    let text = std::fs::read_to_string(cut.join("samples.jsonl")).unwrap();
    assert!(text.ends_with('\n'), "a cut record after SIGINT");
    let kept = text.lines().count() - 1;
    assert!((1..6).contains(&kept), "{kept} samples kept");
    for l in text.lines() {
        serde_json::from_str::<serde_json::Value>(l).expect("a whole JSON record");
    }
    // A record cut by a kill -9 is dropped, and said so.
    let mut f = std::fs::OpenOptions::new().append(true).open(cut.join("samples.jsonl")).unwrap();
    std::io::Write::write_all(&mut f, b"{\"index\":5,\"par").unwrap();
    drop(f);
    // Another sweep's arguments are refused.
    let o = run(args(&cut, &["--set", "sensor.noise_v_rms=0.002", "--resume"]));
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("another sweep"));
    let o = run(args(&cut, &["--resume"]));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("ignored an incomplete last record"), "{err}");
    assert!(err.contains(&format!("resuming: {kept} of 6 samples kept")), "{err}");
    for f in ["sweep.json", "sweep.csv"] {
        assert!(std::fs::read(cut.join(f)).unwrap() == std::fs::read(whole.join(f)).unwrap(), "{f} differs");
    }
    assert_eq!(complete_lines(&cut), 7);

    // kill -9 at any moment (here of one shard): what is there is whole
    // records and maybe a cut last one; a resume finishes the shard, and
    // sweep-merge joins it with the other into the sweep run whole.
    let killed = tmp("resume-kill");
    assert_eq!(interrupted_sweep(&args(&killed, &["--shard", "1/2"]), "-KILL"), None);
    let o = run(args(&killed, &["--shard", "1/2", "--resume"]));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let other = tmp("resume-other");
    assert!(run(args(&other, &["--shard", "0/2"])).status.success());
    let merged = tmp("resume-merged");
    let o = neuroctl(&[
        "sweep-merge",
        other.to_str().unwrap(),
        killed.to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["sweep.json", "sweep.csv"] {
        assert!(std::fs::read(merged.join(f)).unwrap() == std::fs::read(whole.join(f)).unwrap(), "merged {f} differs");
    }
    for d in [whole, cut, killed, other, merged] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn sweep_merge_refuses_a_shard_whose_sample_values_were_edited() {
    let shards: Vec<PathBuf> = (0..2).map(|i| tmp(&format!("edited{i}"))).collect();
    for (i, d) in shards.iter().enumerate() {
        let o = sweep(&["--shard", &format!("{i}/2")], d);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let merge = |out: &std::path::Path| {
        let mut args = vec!["sweep-merge"];
        let names: Vec<String> = shards.iter().map(|d| d.to_str().unwrap().to_string()).collect();
        args.extend(names.iter().map(String::as_str));
        args.extend(["--out", out.to_str().unwrap()]);
        neuroctl(&args)
    };
    assert!(merge(&tmp("edited-ok")).status.success(), "the shards as written merge");
    // Edit one sample's drawn mass in shard 1, as --resume would see it.
    let path = shards[1].join("sweep.json");
    let mut doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let sample = &mut doc["samples"][0];
    let index = sample["index"].as_u64().unwrap();
    let mass = sample["params"]["plant.mass_kg"].as_f64().unwrap();
    sample["params"]["plant.mass_kg"] = serde_json::json!(mass * 1.5);
    std::fs::write(&path, serde_json::to_string_pretty(&doc).unwrap()).unwrap();
    let out = tmp("edited-merged");
    let o = merge(&out);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains(&format!("sample {index} has other parameter values than the sweep's plan")), "{err}");
    assert!(!out.join("sweep.json").exists(), "nothing merged");
}

#[test]
fn sweep_metrics_are_only_numbers_and_sweep_csv_says_what_json_says() {
    // pid on the short 10 Hz sine holds it at k_p = 9, loses it without a
    // fault at 16 (|r − y| beyond the bound) and faults at 30; the sine's
    // `failure` is text, its `mechanism` null for fixed gains.
    let out = tmp("numeric");
    let o = neuroctl(&[
        "sweep",
        "maglev-sine-10hz",
        "--controller",
        "pid",
        "--vary",
        "controller.gains.kp=list:9,16,30",
        "--grid",
        "--set",
        "sim.duration_s=3.5",
        "--set",
        "metrics.settle_s=0.5",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("sweep.json")).unwrap()).unwrap();
    let metrics: Vec<&String> = doc["summary"]["metrics"].as_object().unwrap().keys().collect();
    assert!(!metrics.is_empty());
    let samples = doc["samples"].as_array().unwrap();
    for m in &metrics {
        // A metric is a number (or null) in every sample and a number in one.
        assert!(
            samples.iter().all(|s| s["metrics"][m.as_str()].is_number() || s["metrics"][m.as_str()].is_null()),
            "{m}"
        );
        assert!(samples.iter().any(|s| s["metrics"][m.as_str()].is_number()), "{m}");
        assert!(out.join(format!("figures/sweep-{m}.png")).exists(), "{m}");
    }
    for text_field in ["failure", "mechanism", "reason", "status"] {
        assert!(!metrics.iter().any(|m| m.as_str() == text_field), "{text_field} is not a metric");
        assert!(!out.join(format!("figures/sweep-{text_field}.png")).exists(), "{text_field}");
    }
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(!stdout.lines().any(|l| l.split_whitespace().nth(1) == Some("N/A")), "{stdout}");
    // sweep.csv: each row's failure column is the sample's sweep.json failure.
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let mut rows = csv.lines();
    let header: Vec<&str> = rows.next().unwrap().split(',').collect();
    let (status, failure) =
        (header.iter().position(|h| *h == "status").unwrap(), header.iter().position(|h| *h == "failure").unwrap());
    let (mut lost, mut lost_without_fault) = (0, 0);
    for (row, s) in rows.zip(samples) {
        let cells: Vec<&str> = row.split(',').collect();
        assert_eq!(cells[status], s["status"].as_str().unwrap());
        let want = s["metrics"]["failure"].as_str().unwrap_or("");
        assert_eq!(cells[failure], want, "{row}");
        lost += usize::from(!want.is_empty());
        lost_without_fault += usize::from(!want.is_empty() && cells[status] == "ok");
    }
    assert!(lost > 0 && lost < samples.len(), "some samples held and some lost: {csv}");
    assert!(lost_without_fault > 0, "a sample with status ok that lost the sine: {csv}");
}
