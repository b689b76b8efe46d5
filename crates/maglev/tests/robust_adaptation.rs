//! `[controller.robust]` of paper B's scenarios (docs/robust-adaptation.md):
//! off by default, every setting reaching the core, the rules' values from
//! the rig (sensor, ADC, designed loop), the checks, and what the
//! recommended set does at lift-off from the robust-range design.

use neuroctl_core::control::robust::{normalized_step_bound, Bound, SaturationRule};
use neuroctl_core::plants::maglev::sensor::{gap_slope_mm_per_volt, volts_from_gap_mm};
use neuroctl_maglev::scenario::{MaglevScenario, ADAPTATION_TIME_SCALE_RATIO};

fn load(name: &str, set: &[(&str, &str)]) -> Result<MaglevScenario, String> {
    let ov: Vec<(String, String)> = set.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
    neuroctl_maglev::OWN
        .load(name, &ov)
        .map(|s| s.downcast::<MaglevScenario>().unwrap().clone())
        .map_err(|e| e.to_string())
}

const RULE_TOLERANCE: f64 = 1e-12;

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= RULE_TOLERANCE * b.abs().max(1e-300)
}

#[test]
fn every_paper_scenario_runs_the_papers_gain_law_with_every_modification_off() {
    for name in ["maglev-positioning", "maglev-sine-1hz", "maglev-sine-10hz", "maglev-hold-long"] {
        let s = load(name, &[]).unwrap();
        assert!(s.controller_params(true).robust.is_off(), "{name}");
    }
}

#[test]
fn each_robust_key_reaches_the_controller_through_set() {
    let s = load(
        "maglev-positioning",
        &[
            ("controller.robust.sigma", "2"),
            ("controller.robust.e_sigma", "0.5"),
            ("controller.robust.dead_zone", "1.5"),
            ("controller.robust.normalization", "4"),
            ("controller.robust.saturation", "freeze"),
            ("controller.robust.gain_bound", "project"),
            ("controller.robust.gain_max_ratio", "3"),
            ("controller.robust.projection_band", "0.2"),
        ],
    )
    .unwrap();
    let r = s.controller_params(true).robust;
    assert_eq!(
        (r.saturation, r.gain_bound, r.gain_max_ratio, r.projection_band),
        (SaturationRule::Freeze, Bound::Project, 3.0, 0.2)
    );
    assert!(close(r.leakage.sigma_per_s, 2.0 * s.sigma_rule_per_s()));
    assert!(close(r.leakage.e_sigma, 0.5 * s.e_sigma_rule_per_mm_s()));
    assert!(close(r.dead_zone, 1.5 * s.dead_zone_rule_mm()));
    assert!(close(r.normalization, 4.0 * s.normalization_rule()));
    // A value given overrides its rule.
    let s = load(
        "maglev-positioning",
        &[("controller.robust.dead_zone", "1"), ("controller.robust.dead_zone_mm", "0.002")],
    )
    .unwrap();
    assert_eq!(s.controller_params(true).robust.dead_zone, 0.002);
}

#[test]
fn the_dead_zone_rule_is_the_adc_code_and_three_noise_rms_in_mm_at_the_smallest_reference_gap() {
    let s = load("maglev-positioning", &[]).unwrap();
    let slope = gap_slope_mm_per_volt(volts_from_gap_mm(1.0));
    let lp = neuroctl_core::filter::LowPassParams { cutoff_hz: 300.0, dt_s: 1e-3, prewarp: false };
    let g = lp.impulse_norms();
    let want = g.l1 * (5.0 / 65536.0) * slope / 2.0 + 3.0 * g.l2 * s.sensor.noise_v_rms * slope;
    assert!(close(s.dead_zone_rule_mm(), want), "{} vs {want}", s.dead_zone_rule_mm());
    // The sine at 4 mm ± 0.05 mm: the slope at 3.95 mm, a smaller zone.
    let sine = load("maglev-sine-1hz", &[]).unwrap();
    assert!(sine.dead_zone_rule_mm() < 0.6 * want);
    // Twice the noise, nearly twice the zone; no noise, the ADC code alone.
    let loud =
        load("maglev-positioning", &[("sensor.noise_v_rms", &format!("{}", 2.0 * s.sensor.noise_v_rms))]).unwrap();
    assert!(loud.dead_zone_rule_mm() > 1.9 * want && loud.dead_zone_rule_mm() < 2.0 * want);
    let quiet = load("maglev-positioning", &[("sensor.noise_v_rms", "0")]).unwrap();
    assert!(close(quiet.dead_zone_rule_mm(), g.l1 * (5.0 / 65536.0) * slope / 2.0));
}

#[test]
fn the_normalization_rule_caps_every_step_at_a_tenth_of_the_loops_slowest_mode_at_the_fail_bound() {
    // (pole-ratio 1.0 stands for a slower design: the robust-range search
    // costs tens of seconds unoptimized, and only the lift-off test runs it.)
    for method in ["fastest-at-nominal", "pole-ratio"] {
        let s = load("maglev-positioning", &[("controller.design.method", method)]).unwrap();
        let rho = s.loop_radius();
        assert!(rho > 0.0 && rho < 1.0, "{method}: the designed loop is stable at the design gap");
        let r = s.max_relative_step();
        assert!(close(r, -rho.ln() / ADAPTATION_TIME_SCALE_RATIO));
        let gamma = s.normalization_rule();
        let (g, t) = (&s.controller.gains, &s.controller.tuning);
        // The relative bound at e_max is r for the fastest gain, ≤ r for the others.
        let rel = [(t.eta_p, g.kp), (t.eta_i, g.ki), (t.eta_d, g.kd)]
            .map(|(eta, k)| normalized_step_bound(eta, s.metrics.fail_bound_mm, gamma) / k);
        let top = rel.iter().cloned().fold(0.0, f64::max);
        assert!(close(top, r), "{method}: {rel:?} vs {r}");
        // σ a decade below the fastest relative rate.
        assert!(close(s.sigma_rule_per_s(), r / s.sim.dt_s / ADAPTATION_TIME_SCALE_RATIO));
        assert!(close(s.e_sigma_rule_per_mm_s(), s.sigma_rule_per_s() / s.dead_zone_rule_mm()));
    }
    // A slower loop (poles at the open-loop pole) gets a smaller cap.
    let fast = load("maglev-positioning", &[]).unwrap();
    let slow = load("maglev-positioning", &[("controller.design.method", "pole-ratio")]).unwrap();
    assert!(slow.max_relative_step() < fast.max_relative_step());
}

#[test]
fn bad_robust_settings_are_refused_with_their_key() {
    for (key, value) in [
        ("controller.robust.sigma", "-1"),
        ("controller.robust.e_sigma", "inf"),
        ("controller.robust.dead_zone", "-0.5"),
        ("controller.robust.normalization", "-1"),
        ("controller.robust.saturation", "sometimes"),
        ("controller.robust.gain_bound", "wall"),
        ("controller.robust.gain_max_ratio", "0.5"),
        ("controller.robust.projection_band", "0"),
        ("controller.robust.dead_zone_mm", "-0.1"),
        ("controller.robust.no_such_key", "1"),
    ] {
        let e = load("maglev-positioning", &[(key, value)]).unwrap_err();
        let last = key.rsplit('.').next().unwrap();
        assert!(e.contains(last), "{key} = {value}: {e}");
    }
}

#[test]
fn show_prints_the_robust_table_and_the_rules_values() {
    let text = neuroctl_maglev::OWN.load("maglev-hold-long-robust", &[]).unwrap().to_toml();
    for needle in [
        "[controller.robust]",
        "normalization = 1.0",
        "# normalization_v2_mm4 = ",
        "# dead_zone_mm = ",
        "saturation = \"conditional\"",
    ] {
        assert!(text.contains(needle), "{needle} not in\n{text}");
    }
}

/// Lift-off and the first level (7 mm) of the staircase, 4 s.
const LIFT_OFF: [(&str, &str); 4] = [
    ("reference.positioning.levels_mm", "[7.0]"),
    ("reference.positioning.hold_s", "2.5"),
    ("reference.positioning.descent_s", "0.5"),
    ("sim.duration_s", "4.0"),
];

fn first_level_holds(name: &str, set: &[(&str, &str)]) -> (bool, f64) {
    let ov: Vec<(String, String)> = set.iter().chain(&LIFT_OFF).map(|(k, v)| (k.to_string(), v.to_string())).collect();
    let s = neuroctl_maglev::OWN.load(name, &ov).unwrap();
    let (result, trace) = neuroctl_sim::run(&s, Some("rbf-pid")).unwrap();
    let ok = result.metrics["levels"][0]["status"] == "ok";
    let ki = trace.get("ki").unwrap().iter().cloned().fold(0.0, f64::max);
    (ok, ki)
}

#[test]
fn from_the_robust_range_design_the_papers_law_loses_the_first_level_and_the_normalized_set_holds_it() {
    let paper = first_level_holds("maglev-positioning", &[("controller.design.method", "robust-range")]);
    let robust = first_level_holds("maglev-positioning-robust", &[]);
    let ki0 = load("maglev-positioning-robust", &[]).unwrap().controller.gains.ki;
    assert!(!paper.0 && paper.1 > 10.0 * ki0, "the paper's law: {paper:?}");
    assert!(robust.0 && robust.1 < 2.0 * ki0, "the robust set: {robust:?} (k_i(0) = {ki0})");
}
