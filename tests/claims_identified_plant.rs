//! `neuroctl claims --plant DIR/identified.toml`: the files are checked
//! before any run, each refusal one line (the ledger's draws on an
//! identified plant: crates/ledger/src/identified.rs and
//! tests/readme_example.rs).

use std::path::PathBuf;
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_neuroctl");

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("neuroctl-claims-plant-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn files(d: &std::path::Path, toml_k: f64, json_k: f64) -> PathBuf {
    std::fs::write(d.join("identified.toml"), format!("[plant]\nforce_constant = {toml_k:?}\n")).unwrap();
    std::fs::write(
        d.join("identify.json"),
        format!(
            r#"{{"model":"maglev","parameters":[{{"name":"force_constant","initial":9e-6,"value":{json_k:?},"std_error":1e-9,"identifiable":true}}],"fixed":[]}}"#
        ),
    )
    .unwrap();
    d.join("identified.toml")
}

fn refused(args: &[&str], says: &str) {
    let o = Command::new(BIN).args(args).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(err.contains(says), "{args:?}: {err}");
    assert!(o.stdout.is_empty(), "nothing ran: {}", String::from_utf8_lossy(&o.stdout));
}

#[test]
fn a_bad_or_mismatched_identified_plant_is_refused_in_one_line_before_any_run() {
    let d = dir("bad");
    let out = d.join("out");
    let o = out.to_str().unwrap();
    let p = files(&d, 9.1e-6, 9.0e-6);
    refused(&["claims", "--plant", p.to_str().unwrap(), "--out", o], "not of one identification");
    let missing = d.join("nowhere/identified.toml");
    refused(&["claims", "--plant", missing.to_str().unwrap(), "--out", o], "cannot read");
    let p = files(&d, 9.0e-6, 9.0e-6);
    let ps = p.to_str().unwrap();
    refused(&["claims", "--plant", ps, "--paper", "a", "--out", o], "--paper a has none");
    refused(&["claims", "--plant", ps, "--claims", "A1", "--out", o], "paper A's claim");
    refused(&["claims", "--plant", ps, "--shard", "0/2", "--out", o], "--shard");
    assert!(!out.exists(), "no output written");
    let _ = std::fs::remove_dir_all(&d);
}
