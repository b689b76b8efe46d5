//! The README's worked example (a recording → an identified plant → a
//! design → a run → both controllers over the identified interval) is run
//! as printed: the ```` ```sh ```` block after `<!-- ci: readme-example -->`,
//! by bash with this build's `neuroctl` first on PATH, in a fresh
//! directory, under a time limit (its process group killed past it). Then
//! what the prose says of it is checked on its outputs: identify.json, the
//! figure and identified.toml (provenance, intervals as comments) written,
//! the scenario's own force constant inside the identified 95 % interval,
//! the validation fit, the identified scenario shown and designed on (its
//! gains are not the base's) and run without a fault, the sweeps complete.
//! (This is tests/identify.rs's end-to-end flow; that file keeps the bad
//! data, the refused criterion and the voltage-driven rig.)

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_neuroctl");
const MARKER: &str = "<!-- ci: readme-example -->";
/// The block's runs take seconds in release, tens of seconds in a debug
/// build on a loaded machine; a hang is killed well before CI's limit.
const DEADLINE: Duration = Duration::from_secs(300);
/// The scenario's force constant (maglev-sine-1hz), the truth of the recording.
const TRUE_FORCE_CONSTANT: f64 = 9.0e-6;
/// The held-out fit the README's prose states a lower bound for (issue 27: ≥ 90 %).
const MIN_FIT_PERCENT: f64 = 90.0;

fn readme() -> String {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md");
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The marked block, as printed.
fn block(text: &str) -> String {
    let lines: Vec<&str> = text.lines().collect();
    let at = lines.iter().position(|l| *l == MARKER).expect("README.md marks its worked example");
    assert_eq!(lines.get(at + 1).copied(), Some("```sh"), "the marker must precede a ```sh block");
    let body: Vec<&str> = lines[at + 2..].iter().take_while(|l| **l != "```").copied().collect();
    assert!(at + 2 + body.len() < lines.len(), "the block is not closed");
    body.join("\n") + "\n"
}

fn tmp() -> PathBuf {
    let d = std::env::temp_dir().join(format!("neuroctl-readme-example-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Sends SIGKILL to the process group `pgid` this test created for the
/// block (never to any other: not 0, 1, or this test's own group).
fn kill_group(pgid: u32) {
    let pgid = libc::pid_t::try_from(pgid).expect("a pid");
    // SAFETY: getpgrp takes no arguments.
    let own = unsafe { libc::getpgrp() };
    assert!(pgid > 1 && pgid != own, "refusing to signal process group {pgid}");
    // SAFETY: killpg takes a process group id (checked above) and a signal.
    unsafe { libc::killpg(pgid, libc::SIGKILL) };
}

fn run_block(block: &str, dir: &Path) -> String {
    use std::os::unix::process::CommandExt;
    let bin_dir = Path::new(BIN).parent().unwrap();
    let path = format!("{}:{}", bin_dir.display(), std::env::var("PATH").unwrap_or_default());
    let log = dir.join("output.txt");
    let mut child = Command::new("bash")
        .args(["-e", "-c", block])
        .current_dir(dir)
        .env("PATH", path)
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(&log).unwrap())
        .stderr(std::fs::File::create(dir.join("stderr.txt")).unwrap())
        .process_group(0)
        .spawn()
        .expect("bash runs");
    let group = child.id();
    let t0 = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if t0.elapsed() > DEADLINE {
            kill_group(group);
            let _ = child.wait();
            panic!("the README's example ran longer than {DEADLINE:?}: killed");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let out = std::fs::read_to_string(&log).unwrap_or_default()
        + &std::fs::read_to_string(dir.join("stderr.txt")).unwrap_or_default();
    assert!(status.success(), "the README's example failed ({status}):\n{block}\n{out}");
    out
}

fn json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

/// The `# kp = …  # derived` value `neuroctl show` prints for a scenario.
fn derived_kp(scenario: &str, dir: &Path) -> f64 {
    let o = Command::new(BIN).args(["show", scenario]).current_dir(dir).output().unwrap();
    assert!(o.status.success());
    let text = String::from_utf8(o.stdout).unwrap();
    let line = text.lines().find(|l| l.starts_with("# kp = ")).expect("a derived kp");
    line["# kp = ".len()..].split_whitespace().next().unwrap().parse().unwrap()
}

#[test]
fn the_readme_worked_example_runs_as_printed_and_says_what_happened() {
    let b = block(&readme());
    for step in ["neuroctl run ", "neuroctl identify ", "neuroctl design id/identified.toml", "neuroctl sweep "] {
        assert!(b.contains(step), "the example shows `{step}`");
    }
    let dir = tmp();
    let out = run_block(&b, &dir);

    for f in ["identify.json", "identified.toml", "identify.svg", "identify.png"] {
        assert!(dir.join("id").join(f).is_file(), "{f}");
    }
    let id = json(&dir.join("id/identify.json"));
    assert_eq!(id["criterion"], "prediction");
    assert_eq!(id["provenance"]["data_fnv1a64"].as_str().unwrap().len(), 16);
    let toml = std::fs::read_to_string(dir.join("id/identified.toml")).unwrap();
    assert!(toml.starts_with("# Identified by `neuroctl identify`"));
    assert!(toml.contains("# force_constant = ") && toml.contains("(95 %: "));
    assert!(toml.contains("plant = \"scenario\""));
    let k = &id["parameters"][0];
    assert_eq!(k["name"], "force_constant");
    assert_eq!(k["identifiable"], true);
    let (lo, hi) = (k["ci95"][0].as_f64().unwrap(), k["ci95"][1].as_f64().unwrap());
    assert!(lo < TRUE_FORCE_CONSTANT && TRUE_FORCE_CONSTANT < hi, "{lo} … {hi}");
    assert!(id["outputs"][0]["fit_percent"].as_f64().unwrap() >= MIN_FIT_PERCENT);
    // `design` printed the identified plant's gains, not the base's.
    let kp = derived_kp("id/identified.toml", &dir);
    assert_ne!(kp, derived_kp("maglev-sine-1hz", &dir));
    assert!(out.contains(&format!("{kp:.4}")), "design printed kp = {kp:.4}:\n{out}");
    let run = json(&dir.join("run/result.json"));
    assert_eq!(run["status"], "ok");
    assert_eq!(run["scenario"], "maglev-sine-1hz-identified");
    for sweep in ["sweep-pid", "sweep-rbf"] {
        let s = json(&dir.join(sweep).join("sweep.json"));
        let samples = s["samples"].as_array().unwrap();
        assert_eq!(samples.len(), 20);
        assert!(samples.iter().all(|x| x["status"] == "ok"), "{sweep}");
    }
    // The ledger on the identified plant: paper B only, no calibration, the
    // force constant drawn from the identified interval.
    assert!(out.contains("verdicts on the identified plant id/identified.toml"), "{out}");
    assert!(out.contains("paper A's studies skipped"), "{out}");
    let c = json(&dir.join("ledger/claims.json"));
    assert_eq!(c["paper"], "b");
    assert_eq!(c["calibrations"].as_array().unwrap().len(), 0);
    assert_eq!(c["plant"]["fnv1a64"].as_str().unwrap().len(), 16);
    let se = k["std_error"].as_f64().unwrap();
    let value = k["value"].as_f64().unwrap();
    let d = json(&dir.join("ledger/draws.json"));
    for s in d["studies"].as_array().unwrap() {
        assert!(s["id"].as_str().is_some() && s["scenario"].as_str().unwrap().starts_with("maglev"));
        let u = s["unknowns"].as_array().unwrap().iter().position(|u| u["keys"][0] == "plant.force_constant").unwrap();
        for x in s["draws"].as_array().unwrap() {
            let v = x["values"][u].as_f64().unwrap();
            assert!((v - value).abs() < DRAW_TOL_SE * se, "{v} vs {value} ± {se}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A draw of a normal(value, SE) prior lies within this many SE (8 draws).
const DRAW_TOL_SE: f64 = 5.0;
