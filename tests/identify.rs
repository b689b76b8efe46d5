//! `neuroctl identify`: bad data rejected with one line naming the row and
//! the column; the simulation criterion refused on the unstable ball; a
//! voltage-driven maglev scenario designed and run with pid and rbf-pid.
//! The end-to-end flow (a recording to identify.json, a figure and an
//! identified.toml that `show`, `design` and `run` accept) is the README's
//! worked example, run as printed by tests/readme_example.rs.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn neuroctl(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_neuroctl")).args(args).output().expect("runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("neuroctl-identify-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn ok(o: &Output) {
    assert!(o.status.success(), "{}\n{}", String::from_utf8_lossy(&o.stdout), stderr(o));
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A recording of paper B's rig under the pid (a 0.5 mm sine), made by `neuroctl run`.
fn recording(dir: &Path) -> PathBuf {
    let rec = dir.join("rec");
    ok(&neuroctl(&[
        "run",
        "maglev-sine-1hz",
        "--controller",
        "pid",
        "--set",
        "reference.sine.amplitude_mm=0.5",
        "--set",
        "sim.duration_s=4.0",
        "--set",
        "metrics.settle_s=1.0",
        "--out",
        s(&rec),
    ]));
    rec.join("trace.csv")
}

#[test]
fn the_simulation_criterion_on_the_unstable_ball_is_refused_with_one_line() {
    let d = tmp("sim");
    let data = recording(&d);
    let o = neuroctl(&[
        "identify",
        "maglev",
        "--data",
        s(&data),
        "--columns",
        "t=t_s,u=dac_v,y=gap_measured_mm",
        "--criterion",
        "simulation",
        "--out",
        s(&d.join("id")),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert_eq!(e.lines().count(), 1, "{e}");
    assert!(e.contains("open-loop unstable") && e.contains("--criterion prediction"), "{e}");
    assert!(!d.join("id").exists());
}

#[test]
fn each_bad_recording_fails_with_one_line_naming_its_row_and_column() {
    let d = tmp("bad");
    let ok_rows: String =
        (0..50).map(|k| format!("{},{},{}\n", k as f64 * 1e-3, 3.0 + 0.1 * (k % 3) as f64, 4.0)).collect();
    let cases: Vec<(&str, String, &str)> = vec![
        (
            "time",
            format!("t_s,dac_v,gap_mm\n0,3,4\n0.002,3.1,4\n0.001,3.2,4\n{ok_rows}"),
            "row 4, column `t_s`: time is not increasing",
        ),
        ("nan", "t_s,dac_v,gap_mm\n0,3,4\n0.001,NaN,4\n0.002,3.2,4\n".to_string(), "row 3, column `dac_v`"),
        ("missing", "t_s,dac_v\n0,3\n0.001,3.1\n".to_string(), "column `gap_mm`: missing column"),
        ("short", "t_s,dac_v,gap_mm\n0,3,4\n0.001,3.1,4\n".to_string(), "fewer than"),
        (
            "constant",
            (0..50).fold("t_s,dac_v,gap_mm\n".to_string(), |a, k| a + &format!("{},3,4\n", k as f64 * 1e-3)),
            "column `dac_v`: the input is constant",
        ),
    ];
    for (name, text, want) in cases {
        let f = d.join(format!("{name}.csv"));
        std::fs::write(&f, text).unwrap();
        let out = d.join(format!("out-{name}"));
        let o =
            neuroctl(&["identify", "maglev", "--data", s(&f), "--columns", "t=t_s,u=dac_v,y=gap_mm", "--out", s(&out)]);
        assert_eq!(o.status.code(), Some(2), "{name}: {}", stderr(&o));
        let e = stderr(&o);
        assert_eq!(e.lines().count(), 1, "{name}: {e}");
        assert!(e.contains(want), "{name}: {e:?} should contain {want:?}");
        assert!(!out.exists(), "{name}: nothing written");
    }
}

/// A voltage-driven rig: paper B's ball with a 10 Ω coil on a 60 V
/// amplifier (L/R = 3 ms), designed on its own plant.
const VOLTAGE_RIG: &str = r#"
[meta]
name = "maglev-voltage"
title = "A voltage-driven rig"
system = "maglev"
controller = "pid"
[sim]
duration_s = 4.0
[plant]
drive = "voltage"
coil_resistance_ohm = 10.0
rail_v = 60.0
initial_gap_mm = 4.0
[actuator]
voltage_gain_v_per_v = 6.0
[reference.sine]
amplitude_mm = 0.3
freq_hz = 1.0
lead_s = 1.0
[controller.design]
plant = "scenario"
[metrics]
settle_s = 1.0
"#;

#[test]
fn a_voltage_driven_maglev_is_designed_on_and_runs_with_pid_and_rbf_pid() {
    let d = tmp("voltage");
    let f = d.join("voltage.toml");
    std::fs::write(&f, VOLTAGE_RIG).unwrap();
    let o = neuroctl(&["design", s(&f), "--json"]);
    ok(&o);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let text = v.to_string();
    assert!(text.contains("spectral_radius"), "{text}");
    for c in ["pid", "rbf-pid"] {
        let out = d.join(c);
        ok(&neuroctl(&["run", s(&f), "--controller", c, "--out", s(&out)]));
        let r: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("result.json")).unwrap()).unwrap();
        assert_eq!(r["status"], "ok", "{c}: {r}");
        assert!(r["metrics"]["ss_max_sq_err_mm2"].as_f64().unwrap() < 0.05, "{c}: {r}");
    }
    // The bias follows the voltage drive: U₀ = R I₀(4 mm) / G_v.
    let o = neuroctl(&["show", s(&f)]);
    ok(&o);
    let shown = String::from_utf8_lossy(&o.stdout).into_owned();
    let bias: f64 = shown.lines().find_map(|l| l.trim().strip_prefix("bias_v = ")).unwrap().parse().unwrap();
    let i0 = 4e-3 * (0.75 * 9.81 / 9e-6_f64).sqrt();
    assert!((bias - 10.0 * i0 / 6.0).abs() < 1e-6, "{bias}");
}
