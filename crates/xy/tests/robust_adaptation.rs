//! `[controller.robust]` of paper A's scenarios (docs/robust-adaptation.md):
//! off by default, every setting reaching the core, the rules' values from
//! the rig, the checks, and what the recommended set does on the heavy
//! window where the paper's laws fault.

use neuroctl_core::control::robust::{Bound, SaturationRule};
use neuroctl_core::control::rrnn_smc::{AxisRobust, Law};
use neuroctl_xy::scenario::XyScenario;

fn load(name: &str, set: &[(&str, &str)]) -> Result<XyScenario, String> {
    let ov: Vec<(String, String)> = set.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
    neuroctl_xy::OWN.load(name, &ov).map(|s| s.downcast::<XyScenario>().unwrap().clone()).map_err(|e| e.to_string())
}

#[test]
fn every_paper_scenario_runs_the_papers_laws_with_every_modification_off() {
    for name in ["xy-circle", "xy-window", "xy-window-heavy", "xy-window-light", "xy-window-load", "xy-circle-long"] {
        let s = load(name, &[]).unwrap();
        for axis in 0..2 {
            for law in [Law::RrnnSmc, Law::Rnn, Law::SmcPid] {
                let r = s.axis_controller(axis, law).robust;
                assert!(r.is_off(), "{name} axis {axis} {law:?}: {r:?}");
                assert_eq!(AxisRobust { projection_band: 0.0, ..r }, AxisRobust::OFF);
            }
        }
    }
}

#[test]
fn each_robust_key_reaches_the_axis_controllers_through_set() {
    let s = load(
        "xy-circle",
        &[
            ("controller.robust.sigma", "2"),
            ("controller.robust.e_sigma", "0.5"),
            ("controller.robust.dead_zone", "1.5"),
            ("controller.robust.saturation", "conditional"),
            ("controller.robust.phi_bound", "project"),
            ("controller.robust.h_bound", "off"),
            ("controller.robust.r_bound", "project"),
            ("controller.robust.delta_bound", "off"),
            ("controller.robust.projection_band", "0.2"),
        ],
    )
    .unwrap();
    for axis in 0..2 {
        let r = s.axis_controller(axis, Law::RrnnSmc).robust;
        assert_eq!(r.saturation, SaturationRule::Conditional);
        assert_eq!(
            (r.phi_bound, r.h_bound, r.r_bound, r.delta_bound),
            (Bound::Project, Bound::Off, Bound::Project, Bound::Off)
        );
        assert_eq!(r.projection_band, 0.2);
        // The factors multiply the rules.
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs();
        assert!(close(r.leakage.sigma_per_s, 2.0 * s.sigma_rule_per_s(axis)), "axis {axis}");
        assert!(close(r.leakage.e_sigma, 0.5 * s.e_sigma_rule_per_rad(axis)), "axis {axis}");
        assert!(close(r.dead_zone_rad_s, 1.5 * s.dead_zone_rule_rad_s(axis)), "axis {axis}");
    }
    // An axis' own value overrides its rule, the other axis keeps it.
    let s =
        load("xy-circle", &[("controller.robust.dead_zone", "1"), ("controller.x.dead_zone_rad_s", "0.25")]).unwrap();
    assert_eq!(s.axis_controller(0, Law::RrnnSmc).robust.dead_zone_rad_s, 0.25);
    assert_eq!(s.axis_controller(1, Law::RrnnSmc).robust.dead_zone_rad_s, s.dead_zone_rule_rad_s(1));
}

#[test]
fn the_dead_zone_rule_is_half_an_encoder_count_through_the_controllers_filters() {
    let s = load("xy-circle", &[]).unwrap();
    for axis in 0..2 {
        let p = s.axis_controller(axis, Law::RrnnSmc);
        let count_rad = 2.0 * std::f64::consts::PI * 1e-6 / 4e-3;
        let want = p.s_error_gains().l1 * count_rad / 2.0;
        assert!((s.dead_zone_rule_rad_s(axis) / want - 1.0).abs() < 1e-12, "axis {axis}");
    }
    // Proportional to the count, 0 for an unquantized encoder.
    let coarse = load("xy-circle", &[("plant.x.encoder_um", "2.0")]).unwrap();
    assert!((coarse.dead_zone_rule_rad_s(0) / s.dead_zone_rule_rad_s(0) - 2.0).abs() < 1e-12);
    assert_eq!(coarse.dead_zone_rule_rad_s(1), s.dead_zone_rule_rad_s(1));
    assert_eq!(load("xy-circle", &[("plant.x.encoder_um", "0")]).unwrap().dead_zone_rule_rad_s(0), 0.0);
}

#[test]
fn the_leakage_rule_is_a_decade_below_the_networks_learning_rate() {
    let s = load("xy-circle", &[]).unwrap();
    let net = neuroctl_core::nn::recurrent::RecurrentGaussian::<f64, 2, 10>::initial();
    for axis in 0..2 {
        let w = s.axis_controller(axis, Law::RrnnSmc).network_learning_rate_per_s(&net);
        assert!((s.sigma_rule_per_s(axis) - w / neuroctl_xy::scenario::LEAK_TIME_SCALE_RATIO).abs() < 1e-12);
        assert!((s.e_sigma_rule_per_rad(axis) - s.sigma_rule_per_s(axis) / s.dead_zone_rule_rad_s(axis)).abs() < 1e-12);
    }
    // Faster learning (α1 × 2), a faster leak; the rule follows the rates.
    let fast = load("xy-circle", &[("controller.y.alpha", "[1.5, 0.005, 0.001, 0.001, 0.21]")]).unwrap();
    assert!((fast.sigma_rule_per_s(1) / s.sigma_rule_per_s(1) - 2.0).abs() < 1e-12);
}

#[test]
fn bad_robust_settings_are_refused_with_their_key() {
    for (key, value) in [
        ("controller.robust.sigma", "-1"),
        ("controller.robust.e_sigma", "nan"),
        ("controller.robust.dead_zone", "1e9"),
        ("controller.robust.saturation", "sometimes"),
        ("controller.robust.phi_bound", "wall"),
        ("controller.robust.projection_band", "0.9"),
        ("controller.x.dead_zone_rad_s", "-0.1"),
        ("controller.y.sigma_per_s", "-2"),
        ("controller.robust.no_such_key", "1"),
    ] {
        let e = load("xy-circle", &[(key, value)]).unwrap_err();
        let last = key.rsplit('.').next().unwrap();
        assert!(e.contains(last), "{key} = {value}: {e}");
    }
}

#[test]
fn show_prints_the_robust_table_and_the_rules_values() {
    let s = neuroctl_xy::OWN.load("xy-circle-long-robust", &[]).unwrap();
    let text = s.to_toml();
    for needle in [
        "[controller.robust]",
        "saturation = \"conditional\"",
        "phi_bound = \"project\"",
        "# dead_zone_rad_s = ",
        "# sigma_per_s = ",
    ] {
        assert!(text.contains(needle), "{needle} not in\n{text}");
    }
}

fn faults_within(name: &str, law: &str, set: &[(&str, &str)]) -> Option<String> {
    let ov: Vec<(String, String)> = set.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
    let s = neuroctl_xy::OWN.load(name, &ov).unwrap();
    let (result, _) = neuroctl_sim::run(&s, Some(law)).unwrap();
    result.fault
}

#[test]
fn on_the_heavy_window_the_papers_laws_wind_up_and_fault_and_the_robust_set_completes() {
    // The first six seconds of the window (the saturated corner at 2–4 s),
    // a contour that ends there.
    let cut = [("sim.duration_s", "6.0"), ("reference.window.cycles", "0.3")];
    for law in ["rrnn-smc", "smc-pid"] {
        let paper = faults_within("xy-window-heavy", law, &cut);
        assert!(paper.as_deref().is_some_and(|r| r.contains("saturated")), "{law}: {paper:?}");
        assert_eq!(faults_within("xy-window-heavy-robust", law, &cut), None, "{law}");
    }
}
