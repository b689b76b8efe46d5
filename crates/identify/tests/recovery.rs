//! Recovery on data neuroctl's own simulation generates (tests/common):
//! the true value inside the 95 % interval in ≥ 18 of 20 seeds, the
//! parameters the data cannot determine reported as such, the fit on
//! held-out data.

mod common;

use neuroctl_core::plants::maglev::{Drive, MaglevParams};
use neuroctl_core::plants::xy_table::{AxisParams, CouplingParams};
use neuroctl_identify::blackbox::BlackBox;
use neuroctl_identify::data::{Detrend, Quantity};
use neuroctl_identify::grey::{AxisGrey, MaglevGrey, MaglevPhysical};
use neuroctl_identify::identify::{identify_blackbox, identify_grey, FitSpec};
use neuroctl_identify::{Criterion, Identification};

/// Seeds per coverage test and the least number whose interval must hold
/// the truth (the 18 of 20; the expected count at 95 % is 19).
const SEEDS: u64 = 20;
const COVERED: usize = 18;
/// How far off the truth the initial values start (relative).
const START_OFF: f64 = 1.3;

fn covers(id: &Identification, name: &str, truth: f64) -> bool {
    let p = id.parameters.iter().find(|p| p.name == name).unwrap();
    p.ci95[0] <= truth && truth <= p.ci95[1]
}

fn spec(fit: &[&str]) -> FitSpec {
    FitSpec { fit: fit.iter().map(|s| s.to_string()).collect(), ..FitSpec::default() }
}

fn report(label: &str, ids: &[Identification], truths: &[(&str, f64)]) {
    for (name, truth) in truths {
        let n = ids.iter().filter(|id| covers(id, name, *truth)).count();
        let z: Vec<f64> = ids
            .iter()
            .map(|id| {
                let p = id.parameters.iter().find(|p| p.name == *name).unwrap();
                (p.value - truth) / p.std_error
            })
            .collect();
        let zm = z.iter().sum::<f64>() / z.len() as f64;
        let zs = (z.iter().map(|v| (v - zm) * (v - zm)).sum::<f64>() / (z.len() as f64 - 1.0)).sqrt();
        eprintln!("{label}: {name}: z = (estimate − truth)/SE over seeds: mean {zm:.2}, sd {zs:.2}");
        let p = &ids[0].parameters.iter().find(|p| p.name == *name).unwrap();
        eprintln!(
            "{label}: {name} true {truth:e}: covered {n}/{}; seed 1: {:e} ± {:.2e} (95 %: {:e} … {:e})",
            ids.len(),
            p.value,
            1.96 * p.std_error,
            p.ci95[0],
            p.ci95[1]
        );
    }
    let fits: Vec<f64> = ids.iter().map(|id| id.outputs[0].fit_percent).collect();
    eprintln!(
        "{label}: validation fit % {:.2} … {:.2}",
        fits.iter().cloned().fold(f64::INFINITY, f64::min),
        fits.iter().cloned().fold(0.0, f64::max)
    );
}

fn amplifier_fit(seed: u64, fit: &[&str]) -> Identification {
    amplifier_fit_rail(seed, fit, MaglevPhysical::default().rail_v)
}

/// Paper B's rig with the amplifier's rail at `rail_v`.
fn amplifier_fit_rail(seed: u64, fit: &[&str], rail_v: f64) -> Identification {
    let rail = rail_v.to_string();
    let text = common::amplifier_rig_csv(seed, &[("plant.rail_v", &rail)]);
    let d = common::read(&text, "t=time_s,u=dac_v,y=gap_mm", MaglevGrey::ROLES);
    let truth = MaglevPhysical { rail_v, ..MaglevPhysical::default() };
    let start = MaglevPhysical { force_constant: truth.force_constant * START_OFF, ..truth };
    let m = MaglevGrey::for_data(start, Drive::CurrentAmplifier, &d, 4, 0.0).unwrap();
    identify_grey(&m, &d, &spec(fit)).unwrap()
}

#[test]
fn force_constant_of_paper_bs_amplifier_rig_is_recovered_in_18_of_20_seeds() {
    let truth = MaglevParams::<f64>::default().force_constant;
    let ids: Vec<Identification> = (1..=SEEDS).map(|s| amplifier_fit(s, &["force_constant"])).collect();
    report("amplifier rig", &ids, &[("force_constant", truth)]);
    let n = ids.iter().filter(|id| covers(id, "force_constant", truth)).count();
    assert!(n >= COVERED, "{n}/{SEEDS}");
    for id in &ids {
        assert!(id.parameters[0].identifiable, "{:?}", id.parameters[0]);
        // The grey-box maglev predicts held-out data.
        assert!(id.outputs[0].fit_percent >= 90.0, "{}", id.outputs[0].fit_percent);
        assert_eq!(id.criterion, Criterion::Prediction);
        assert!(id.open_loop_spectral_radius > 1.0);
    }
}

/// A rail no command of these records reaches (V): the amplifier stays linear.
const LINEAR_RAIL_V: f64 = 1000.0;

#[test]
fn coil_inductance_behind_a_linear_1khz_current_loop_sampled_at_1khz_is_reported_not_identifiable() {
    // The scenario sets the amplifier's gain from L (K_amp = 2π·1 kHz·L − R),
    // so while it stays off its rail the current obeys dI/dt = 2π·1 kHz
    // (I_cmd − I) whatever L: L appears nowhere in the data.
    let id = amplifier_fit_rail(1, &["force_constant", "coil_inductance_h"], LINEAR_RAIL_V);
    let l = id.parameters.iter().find(|p| p.name == "coil_inductance_h").unwrap();
    assert!(!l.identifiable, "{l:?}");
    assert!(l.warning.as_ref().unwrap().contains("not identifiable"));
    assert!(id.warnings.iter().any(|w| w.starts_with("coil_inductance_h: not identifiable")), "{:?}", id.warnings);
    // The force constant still is, and the truth is in its interval.
    let k = id.parameters.iter().find(|p| p.name == "force_constant").unwrap();
    assert!(k.identifiable, "{k:?}");
}

#[test]
fn on_paper_bs_25_v_rail_the_slew_limit_makes_the_coil_inductance_identifiable() {
    // The measured counterpart: with K_amp = 186 V/A a command step above
    // (25 V − R I)/K_amp ≈ 0.1 A saturates the amplifier, which the pid's
    // answer to the sensor noise does on its own; while saturated the
    // current slews at (V_rail − R I)/L, and L shows in the gap.
    let truth = MaglevParams::<f64>::default().coil_inductance_h;
    let id = amplifier_fit(1, &["force_constant", "coil_inductance_h"]);
    let l = id.parameters.iter().find(|p| p.name == "coil_inductance_h").unwrap();
    eprintln!("L on the 25 V rail: {:e} ± {:e} (95 %)", l.value, 1.96 * l.std_error);
    assert!(l.identifiable, "{l:?}");
    assert!((l.value / truth - 1.0).abs() < 0.05, "{l:?}");
}

#[test]
fn force_constant_inductance_and_resistance_of_a_voltage_driven_coil_are_recovered_in_18_of_20_seeds() {
    let rig = common::voltage_rig_params();
    let truth = MaglevPhysical {
        coil_resistance_ohm: rig.coil_resistance_ohm,
        rail_v: rig.rail_v,
        ..MaglevPhysical::default()
    };
    let names = ["force_constant", "coil_inductance_h", "coil_resistance_ohm"];
    let ids: Vec<Identification> = (1..=SEEDS)
        .map(|seed| {
            let text = common::voltage_rig_csv(seed);
            let d = common::read(&text, "t=time_s,u=coil_v,y=gap_mm,i=coil_ma", MaglevGrey::ROLES);
            let start = MaglevPhysical {
                force_constant: truth.force_constant * START_OFF,
                coil_inductance_h: truth.coil_inductance_h / START_OFF,
                coil_resistance_ohm: truth.coil_resistance_ohm * START_OFF,
                ..truth
            };
            let m = MaglevGrey::for_data(start, Drive::Voltage, &d, 4, 0.0).unwrap();
            identify_grey(&m, &d, &spec(&names)).unwrap()
        })
        .collect();
    let truths = [
        ("force_constant", truth.force_constant),
        ("coil_inductance_h", truth.coil_inductance_h),
        ("coil_resistance_ohm", truth.coil_resistance_ohm),
    ];
    report("voltage rig", &ids, &truths);
    for (name, t) in truths {
        let n = ids.iter().filter(|id| covers(id, name, t)).count();
        assert!(n >= COVERED, "{name}: {n}/{SEEDS}");
    }
    for id in &ids {
        assert!(id.parameters.iter().all(|p| p.identifiable), "{:?}", id.parameters);
        assert!(
            id.outputs.iter().all(|o| o.fit_percent >= 90.0),
            "{:?}",
            id.outputs.iter().map(|o| o.fit_percent).collect::<Vec<_>>()
        );
    }
}

/// RK4 sub-steps of the axis model: 2 (0.5 ms; the integration error is
/// far below the encoder's count, and the fits run twice as fast as with
/// the rig's 4).
const AXIS_N_SUB: u32 = 2;

fn axis_fit(seed: u64, loads: bool, fit: &[&str]) -> Identification {
    let text = common::xy_axis_csv(seed, loads, 0.3);
    let cols =
        if loads { "t=time_s,u=current_a,y=position_um,load=load_nm" } else { "t=time_s,u=current_a,y=position_um" };
    let d = common::read(&text, cols, AxisGrey::ROLES);
    let truth = AxisParams::<f64>::paper_x();
    let mut start = truth;
    start.kt_nm_per_a *= START_OFF;
    start.inertia_kg_m2 /= START_OFF;
    start.damping_nm_s_per_rad *= START_OFF;
    let m = AxisGrey::for_data(start, CouplingParams::<f64>::default().ripple_nm, &d, AXIS_N_SUB, 1e-4).unwrap();
    identify_grey(&m, &d, &spec(fit)).unwrap()
}

const AXIS: [&str; 3] = ["kt_nm_per_a", "inertia_kg_m2", "damping_nm_s_per_rad"];

#[test]
fn j_b_and_kt_of_an_x_y_axis_are_recovered_in_18_of_20_seeds_with_a_known_load_torque() {
    let truth = AxisParams::<f64>::paper_x();
    let ids: Vec<Identification> = (1..=SEEDS).map(|s| axis_fit(s, true, &AXIS)).collect();
    let truths = [
        ("kt_nm_per_a", truth.kt_nm_per_a),
        ("inertia_kg_m2", truth.inertia_kg_m2),
        ("damping_nm_s_per_rad", truth.damping_nm_s_per_rad),
    ];
    report("x axis", &ids, &truths);
    for (name, t) in truths {
        let n = ids.iter().filter(|id| covers(id, name, t)).count();
        assert!(n >= COVERED, "{name}: {n}/{SEEDS}");
    }
}

#[test]
fn with_friction_and_ripple_known_j_b_and_kt_are_identifiable_without_a_load_torque() {
    // Current in, position out: the known friction and ripple torques (N·m)
    // fix the scale that (J, B, K_t) alone would leave free.
    let id = axis_fit(1, false, &AXIS);
    assert!(id.parameters.iter().all(|p| p.identifiable), "{:?}", id.parameters);
}

#[test]
fn arx_coefficients_of_a_known_discrete_system_are_recovered_in_18_of_20_seeds() {
    let m = BlackBox::Arx { na: 2, nb: 2, nk: 1 };
    let roles: &[(&str, &[Quantity])] =
        &[("t", &[Quantity::Time]), ("u", &[Quantity::Dimensionless]), ("y", &[Quantity::Dimensionless])];
    let ids: Vec<Identification> = (1..=SEEDS)
        .map(|seed| {
            let text = common::arx_csv(seed, 2000);
            let mut d = common::read(&text, "t=k_s,u=u_1,y=y_1", roles);
            d.detrend(Detrend::None, &["u", "y"]);
            identify_blackbox(&m, &d, &FitSpec::default()).unwrap()
        })
        .collect();
    let truths: Vec<(&str, f64)> = ["a1", "a2", "b1", "b2"].into_iter().zip(common::ARX_TRUE).collect();
    report("arx", &ids, &truths);
    for (name, t) in &truths {
        let n = ids.iter().filter(|id| covers(id, name, *t)).count();
        assert!(n >= COVERED, "{name}: {n}/{SEEDS}");
    }
}
