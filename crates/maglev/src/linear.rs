//! The maglev loop's linear models at a gap — `neuroctl linearize
//! maglev-… --at gap_mm=Y` ([`crate::linear`]); docs/paper-b-maglev.md#pid-baseline-design
//! for the loop.
//!
//! On the scenario's own plant and actuator ([`MaglevScenario::loop_model`])
//! with the scenario's fixed gains (`controller.gains`, the `pid` loop):
//!
//! - `plant`: ẋ = A x + B ũ, x = [Y (m), Ẏ (m/s), I (A)], ũ the DAC voltage
//!   (V) through the amplifier I_cmd = σ(U₀ − ũ), output the gap (mm) — the
//!   central-difference linearisation of [`super::design::linearize`] at the
//!   equilibrium (Y, I₀(Y)). Poles ±√(2g/Y) and −(K_amp + R)/L.
//! - `plant_discrete`: [`LoopModel::plant_at`], the ZOH plant with the
//!   computation delay (one more state, ũ(k−1)).
//! - `open_loop`: L = LPF_u · PID · LPF_y · G ([`LoopModel::open_loop`]),
//!   broken at the plant input ũ.
//! - `closed_loop`: from the reference r (mm) to the gap (mm): ũ =
//!   LPF_u(PID(r − LPF_y(y))), the controller's own error path.

use super::design::{low_pass, pid_model, LoopModel};
use super::scenario::MaglevScenario;
use neuroctl_analysis::linear::{close_loop, single_key, LinearModels, LinearizeError};
use neuroctl_analysis::{Matrix, SignalName, StateSpace};
use neuroctl_core::control::pid::PidGains;

const ALLOWED: &str = "gap_mm=VALUE (mm)";

/// The operating points `neuroctl design --plots` draws: each gap of
/// `controller.design.gaps_mm`.
pub fn operating_points(s: &MaglevScenario) -> Vec<Vec<(String, String)>> {
    s.controller.design.spec().gaps_mm.iter().map(|y| vec![("gap_mm".to_string(), format!("{y}"))]).collect()
}

fn names(v: &[(&str, &str)]) -> Vec<SignalName> {
    v.iter().map(|(n, u)| SignalName::new(n, u)).collect()
}

/// The linear models at `at` (`gap_mm=Y`; default `controller.design.gap_mm`).
pub fn linearize(s: &MaglevScenario, at: &[(String, String)]) -> Result<LinearModels, LinearizeError> {
    let spec = s.controller.design.spec();
    let (lo, hi) = (s.plant.y_min_mm, s.plant.floor_mm);
    let gap_mm = match single_key(at, "gap_mm", "maglev", ALLOWED)? {
        None => spec.gap_mm,
        Some(v) => {
            let bad = |reason: String| LinearizeError::BadValue { key: "gap_mm".into(), value: v.into(), reason };
            let y: f64 = v.trim().parse().map_err(|_| bad("not a number".into()))?;
            if !(y.is_finite() && y > lo && y < hi) {
                return Err(bad(format!(
                    "the gap must be between plant.y_min_mm = {lo} and plant.floor_mm = {hi} (exclusive)"
                )));
            }
            y
        }
    };
    let lm = s.loop_model();
    let c = &s.controller.gains;
    let gains = PidGains { kp: c.kp, ki: c.ki, kd: c.kd };
    Ok(LinearModels {
        at: vec![("gap_mm".into(), format!("{gap_mm}"))],
        label: format!("gap {gap_mm} mm"),
        slug: format!("gap-{gap_mm}mm"),
        models: models(&lm, &gains, gap_mm)?,
    })
}

fn models(
    lm: &LoopModel,
    gains: &PidGains<f64>,
    gap_mm: f64,
) -> Result<Vec<(&'static str, String, StateSpace)>, LinearizeError> {
    let plant_states = names(&[("gap", "m"), ("velocity", "m/s"), ("current", "A")]);
    let (dac, gap) = (names(&[("dac", "V")]), names(&[("gap", "mm")]));
    // Continuous: B scaled by ∂I_cmd/∂ũ = −σ, C by 1000 mm/m.
    let (a, b) = super::design::linearize(&lm.plant, gap_mm * 1e-3);
    let sigma = -lm.input_gain();
    let plant = StateSpace::siso(Matrix::from_rows(&a)?, &b.map(|v| v * sigma), &[1000.0, 0.0, 0.0], 0.0, None)?
        .with_names(plant_states.clone(), dac.clone(), gap.clone())?;
    let mut sampled_states = plant_states;
    let pd = lm.plant_at(gap_mm)?;
    if pd.n_states() == 4 {
        sampled_states.push(SignalName::new("dac_previous", "V"));
    }
    let plant_discrete = pd.with_names(sampled_states, dac.clone(), gap.clone())?;
    let controller_states = names(&[
        ("measurement_filter_state", "mm"),
        ("filtered_gap_previous", "mm"),
        ("filtered_gap_previous_2", "mm"),
        ("pid_output_previous", "V"),
        ("output_filter_state", "V"),
    ]);
    let mut loop_states = plant_discrete.states.clone();
    loop_states.extend(controller_states.iter().cloned());
    let open_loop = lm.open_loop(gains, gap_mm)?.with_names(loop_states, dac.clone(), names(&[("dac_return", "V")]))?;
    // The controller with inputs [y, r] and output −ũ = LPF_u(PID(LPF_y(y) − r)).
    let lpf_y = low_pass(lm, lm.measurement_filter_hz)?;
    let with_ref = StateSpace::new(
        lpf_y.a.clone(),
        Matrix::from_rows(&[[lpf_y.b[(0, 0)], 0.0]])?,
        lpf_y.c.clone(),
        Matrix::from_rows(&[[lpf_y.d[(0, 0)], -1.0]])?,
        lpf_y.dt_s,
    )?;
    let k = with_ref.series(&pid_model(gains, lm.dt_s)?)?.series(&low_pass(lm, lm.output_filter_hz)?)?;
    let k =
        k.with_names(controller_states, names(&[("gap", "mm"), ("ref_gap", "mm")]), names(&[("minus_dac", "V")]))?;
    let closed_loop = close_loop(&plant_discrete, &k, names(&[("ref_gap", "mm")]))?;
    Ok(vec![
        (
            "plant",
            format!(
                "continuous plant at the {gap_mm} mm equilibrium: DAC voltage ũ (V) through the amplifier to the gap \
                 (mm); poles ±sqrt(2g/Y0) and −(K_amp + R)/L"
            ),
            plant,
        ),
        (
            "plant_discrete",
            format!(
                "the plant sampled every {} s with the input held (ZOH) and a computation delay of {} s",
                lm.dt_s, lm.delay_s
            ),
            plant_discrete,
        ),
        (
            "open_loop",
            "the design's loop L = LPF_u·PID·LPF_y·G broken at the plant input ũ; unity negative feedback closes it \
             (crates/analysis)"
                .into(),
            open_loop,
        ),
        (
            "closed_loop",
            "from the reference r (mm) to the gap (mm): ũ = LPF_u(PID(r − LPF_y(y))), the scenario's fixed gains"
                .into(),
            closed_loop,
        ),
    ])
}

#[cfg(test)]
mod tests {
    use super::*;
    use neuroctl_analysis::Complex;

    fn scenario(set: &[(&str, &str)]) -> MaglevScenario {
        let ov: Vec<(String, String)> = set.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
        crate::OWN.load("maglev-positioning", &ov).unwrap().downcast::<MaglevScenario>().unwrap().clone()
    }

    fn at(v: &str) -> Vec<(String, String)> {
        vec![("gap_mm".into(), v.into())]
    }

    fn sorted(mut v: Vec<Complex>) -> Vec<Complex> {
        v.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
        v
    }

    /// The central-difference linearisation against the analytic poles.
    const POLE_TOLERANCE: f64 = 1e-6;
    /// Eigenvalues of the same loop computed from two state orderings.
    const SAME_POLES: f64 = 1e-9;

    #[test]
    fn the_plant_has_the_analytic_poles_at_every_gap() {
        let s = scenario(&[]);
        let p = s.plant.params();
        for y in ["1", "4", "6.5"] {
            let lin = linearize(&s, &at(y)).unwrap();
            let y0 = y.parse::<f64>().unwrap() * 1e-3;
            let a = (2.0 * p.gravity_m_s2 / y0).sqrt();
            let current = -(p.amp_gain_v_per_a + p.coil_resistance_ohm) / p.coil_inductance_h;
            let want = sorted(vec![Complex::new(current, 0.0), Complex::new(-a, 0.0), Complex::new(a, 0.0)]);
            let got = sorted(lin.get("plant").unwrap().poles().unwrap());
            for (g, w) in got.iter().zip(&want) {
                assert!((*g - *w).norm() <= POLE_TOLERANCE * w.norm(), "{y} mm: {g:?} vs {w:?}");
            }
        }
    }

    #[test]
    fn the_sampled_plant_is_the_continuous_one_held_over_a_sample_without_a_delay() {
        let s = scenario(&[("sim.computation_delay_s", "0")]);
        let lin = linearize(&s, &at("4")).unwrap();
        let d = lin.get("plant").unwrap().c2d_zoh(s.sim.dt_s).unwrap();
        let pd = lin.get("plant_discrete").unwrap();
        for (x, y) in [(&d.a, &pd.a), (&d.b, &pd.b), (&d.c, &pd.c)] {
            for (u, v) in x.to_rows().concat().iter().zip(y.to_rows().concat()) {
                assert!((u - v).abs() <= 1e-9 * (1.0 + v.abs()), "{u} vs {v}");
            }
        }
    }

    #[test]
    fn the_closed_loop_has_the_designs_poles_and_unit_dc_gain() {
        for delay in ["0", "0.0003"] {
            let s = scenario(&[("sim.computation_delay_s", delay)]);
            let lin = linearize(&s, &[]).unwrap();
            assert_eq!(lin.at, at("4"), "the default is the design gap");
            let cl = lin.get("closed_loop").unwrap();
            let design = lin.open_loop().unwrap().feedback().unwrap().poles().unwrap();
            for (a, b) in sorted(cl.poles().unwrap()).iter().zip(&sorted(design)) {
                assert!((*a - *b).norm() < SAME_POLES, "τ = {delay}: {a:?} vs {b:?}");
            }
            // The integral action: r → y has unit DC gain.
            let dc = cl.evaluate(Complex::ONE).unwrap();
            assert!((dc.re - 1.0).abs() < 1e-9 && dc.im.abs() < 1e-9, "{dc:?}");
            // Every model is named and in the loop's units.
            assert_eq!(cl.inputs[0], SignalName::new("ref_gap", "mm"));
            assert!(lin.models.iter().all(|(_, _, m)| m.states.iter().all(|n| !n.unit.is_empty())));
        }
    }

    #[test]
    fn the_export_reads_back_and_names_its_operating_point() {
        let s = scenario(&[]);
        let lin = linearize(&s, &at("3")).unwrap();
        let doc = lin.to_json("maglev-positioning", "maglev");
        assert_eq!(doc["operating_point"]["gap_mm"], 3.0);
        for name in ["plant", "plant_discrete", "open_loop", "closed_loop"] {
            let back = StateSpace::from_json(&doc[name].to_string()).unwrap();
            assert_eq!(&back, lin.get(name).unwrap(), "{name}");
        }
        assert_eq!(doc["plant"]["dt"], 0.0);
        assert_eq!(doc["plant_discrete"]["dt"], s.sim.dt_s);
    }

    #[test]
    fn bad_operating_points_are_one_line_errors() {
        let s = scenario(&[]);
        for (k, v) in [("gap_mm", "abc"), ("gap_mm", "0"), ("gap_mm", "9"), ("gap_mm", "NaN"), ("axis", "x")] {
            let e = linearize(&s, &[(k.into(), v.into())]).unwrap_err().to_string();
            assert!(!e.contains('\n') && (e.contains("gap_mm")), "{k}={v}: {e}");
        }
    }
}
