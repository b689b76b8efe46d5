//! One X-Y axis' linear models — `neuroctl linearize xy-… --at axis=x|y`
//! ([`crate::linear`]); the loop is [`super::design`]'s
//! (docs/paper-a-xy-table.md#sampled-loop-analysis): the `smc-pid` law
//! U = K_s S on the linear rig (friction, coupling, ripple and quantization
//! left out), on the scenario's own plant.
//!
//! - `plant`: [`AxisLoopModel::plant`], the drive's torque lag and the axis,
//!   U (A) to the encoder angle (rad); poles 0, −B/J and −1/τ_lag (rigid axis).
//! - `plant_discrete`: [`AxisLoopModel::sampled_plant`] (ZOH, the
//!   computation delay as one more state).
//! - `open_loop`: [`AxisLoopModel::open_loop`], broken at the command.
//! - `closed_loop`: from the reference angle θ_ref (rad) and rate ω_ref
//!   (rad/s) to the encoder angle — the law as the controller computes it:
//!   e = θ_ref − θ, ė = ω_ref − ω̂ (ω̂ the filtered difference of the
//!   *measured* angle), ∫e_k = ∫e_{k−1} + e_k T, U = K_s (ė + 2λe + λ²∫e).

use super::design::AxisLoopModel;
use super::scenario::XyScenario;
use neuroctl_analysis::linear::{close_loop, single_key, LinearModels, LinearizeError};
use neuroctl_analysis::{AnalysisError, Matrix, SignalName, StateSpace};

const ALLOWED: &str = "axis=x or axis=y";

/// The operating points `neuroctl design --plots` draws: both axes.
pub fn operating_points(_s: &XyScenario) -> Vec<Vec<(String, String)>> {
    ["x", "y"].iter().map(|a| vec![("axis".to_string(), a.to_string())]).collect()
}

/// The linear models at `at` (`axis=x|y`; default x).
pub fn linearize(s: &XyScenario, at: &[(String, String)]) -> Result<LinearModels, LinearizeError> {
    let axis = match single_key(at, "axis", "xy-table", ALLOWED)? {
        None | Some("x") => 0,
        Some("y") => 1,
        Some(v) => {
            return Err(LinearizeError::BadValue {
                key: "axis".into(),
                value: v.into(),
                reason: "the axis is x or y".into(),
            })
        }
    };
    let name = ["x", "y"][axis];
    let m = AxisLoopModel::of(s, axis);
    let plant_discrete = m.sampled_plant()?;
    let closed_loop = close_loop(
        &plant_discrete,
        &reference_law(&m)?,
        vec![SignalName::new("theta_ref", "rad"), SignalName::new("omega_ref", "rad/s")],
    )?;
    Ok(LinearModels {
        at: vec![("axis".into(), name.into())],
        label: format!("{name} axis"),
        slug: format!("axis-{name}"),
        models: vec![
            (
                "plant",
                format!("continuous {name} axis: drive torque lag and axis, current command U (A) to the encoder angle (rad)"),
                m.plant()?,
            ),
            (
                "plant_discrete",
                format!(
                    "the axis sampled every {} s with the command held (ZOH) and a computation delay of {} s",
                    m.dt_s, m.delay_s
                ),
                plant_discrete,
            ),
            (
                "open_loop",
                "the design's loop: U_k through the rig and the encoder to −U = K_s S(θ) (smc-pid), broken at the \
                 command; unity negative feedback closes it (crates/analysis)"
                    .into(),
                m.open_loop()?,
            ),
            (
                "closed_loop",
                "from the reference angle θ_ref (rad) and rate ω_ref (rad/s) to the encoder angle: U = K_s S, \
                 e = θ_ref − θ, ė = ω_ref − ω̂ (smc-pid)"
                    .into(),
                closed_loop,
            ),
        ],
    })
}

/// The law of [`AxisLoopModel::law`] with the reference as two more inputs:
/// `[θ_enc, θ_ref, ω_ref]` to −U. θ_ref enters the integral (which holds
/// Σ T(θ − θ_ref) = −∫e) and, with ω_ref, the output:
/// ∂(−U)/∂θ_ref = −K_s(2λ + λ²T), ∂(−U)/∂ω_ref = −K_s; the adaptive
/// integral (if any) sums s = −S, so its row gets T·D/K_s of each input.
pub fn reference_law(m: &AxisLoopModel) -> Result<StateSpace, AnalysisError> {
    let law = m.law()?;
    let n = law.n_states();
    let index = |name: &str| law.states.iter().position(|s| s.name == name);
    let integral = index("integral").ok_or_else(|| AnalysisError::Dimension("the law has no integral state".into()))?;
    let (t, ks, lam) = (m.dt_s, m.ks, m.lambda_per_s);
    let d_ref = [-ks * (2.0 * lam + lam * lam * t), -ks];
    let mut b = Matrix::zeros(n, 3);
    b.set_block(0, 0, &law.b)?;
    b[(integral, 1)] = -law.b[(integral, 0)];
    if let Some(adaptive) = index("adaptive_integral") {
        for (j, d) in d_ref.iter().enumerate() {
            b[(adaptive, j + 1)] = t * d / ks;
        }
    }
    let d = Matrix::from_rows(&[[law.d[(0, 0)], d_ref[0], d_ref[1]]])?;
    let mut inputs = law.inputs.clone();
    inputs.extend([SignalName::new("theta_ref", "rad"), SignalName::new("omega_ref", "rad/s")]);
    StateSpace::new(law.a.clone(), b, law.c.clone(), d, law.dt_s)?.with_names(
        law.states.clone(),
        inputs,
        law.outputs.clone(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use neuroctl_analysis::Complex;
    use neuroctl_core::control::rrnn_smc::{AxisMeasurement, AxisReference, Law, RrnnSmc};
    use neuroctl_core::control::Controller;

    fn scenario(set: &[(&str, &str)]) -> XyScenario {
        let ov: Vec<(String, String)> = set.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
        crate::OWN.load("xy-circle", &ov).unwrap().downcast::<XyScenario>().unwrap().clone()
    }

    fn sorted(mut v: Vec<Complex>) -> Vec<Complex> {
        v.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
        v
    }

    const POLE_TOLERANCE: f64 = 1e-9;

    #[test]
    fn the_axis_has_the_poles_zero_minus_b_over_j_and_the_torque_lag() {
        let s = scenario(&[]);
        let p = s.plant.params();
        for (axis, a) in [("x", p.x), ("y", p.y)] {
            let lin = linearize(&s, &[("axis".into(), axis.into())]).unwrap();
            let want = sorted(vec![
                Complex::new(-1.0 / a.torque_lag_s, 0.0),
                Complex::new(-a.damping_nm_s_per_rad / a.inertia_kg_m2, 0.0),
                Complex::ZERO,
            ]);
            let got = sorted(lin.get("plant").unwrap().poles().unwrap());
            assert_eq!(got.len(), 3);
            for (g, w) in got.iter().zip(&want) {
                assert!((*g - *w).norm() <= POLE_TOLERANCE * w.norm().max(1.0), "{axis}: {g:?} vs {w:?}");
            }
        }
    }

    #[test]
    fn the_reference_law_is_the_controllers_smc_pid_law() {
        // Feed the core controller and the linear law the same θ, θ_ref, ω_ref
        // (small, so nothing saturates): the same command at every sample.
        const LAW_TOLERANCE: f64 = 1e-9;
        for filter in ["150", "400"] {
            let s = scenario(&[("controller.velocity_filter_hz", filter)]);
            for axis in 0..2 {
                let m = AxisLoopModel::of(&s, axis);
                let law = reference_law(&m).unwrap();
                let mut c = RrnnSmc::<f64, { crate::sim::HIDDEN }>::new(s.axis_controller(axis, Law::SmcPid));
                let mut x = vec![0.0; law.n_states()];
                for k in 0..300 {
                    let kf = k as f64;
                    let (theta, theta_ref, omega_ref) = if k == 0 {
                        (0.0, 0.0, 0.0)
                    } else {
                        (1e-4 * (0.07 * kf).sin(), 1e-4 * (0.05 * kf).cos() - 1e-4, 2e-3 * (0.03 * kf).sin())
                    };
                    let u_vec = [theta, theta_ref, omega_ref];
                    let y: f64 = (0..x.len()).map(|j| law.c[(0, j)] * x[j]).sum::<f64>()
                        + (0..3).map(|j| law.d[(0, j)] * u_vec[j]).sum::<f64>();
                    x = (0..x.len())
                        .map(|i| {
                            (0..x.len()).map(|j| law.a[(i, j)] * x[j]).sum::<f64>()
                                + (0..3).map(|j| law.b[(i, j)] * u_vec[j]).sum::<f64>()
                        })
                        .collect();
                    let r = AxisReference { angle_rad: theta_ref, rate_rad_s: omega_ref, accel_rad_s2: 0.0 };
                    let (u, _) = c.update(&r, &AxisMeasurement { angle_rad: theta, rate_rad_s: None });
                    assert!(u.abs() < 0.5 * s.plant.x.current_limit_a, "saturates: {u}");
                    assert!(
                        (u + y).abs() < LAW_TOLERANCE * (1.0 + u.abs()),
                        "filter {filter}, axis {axis}, k {k}: {u} vs {}",
                        -y
                    );
                }
            }
        }
    }

    #[test]
    fn the_closed_loop_has_the_designs_poles_and_follows_a_constant_reference() {
        let s = scenario(&[]);
        for axis in ["x", "y"] {
            let lin = linearize(&s, &[("axis".into(), axis.into())]).unwrap();
            let cl = lin.get("closed_loop").unwrap();
            let design = lin.open_loop().unwrap().feedback().unwrap().poles().unwrap();
            for (a, b) in sorted(cl.poles().unwrap()).iter().zip(&sorted(design)) {
                assert!((*a - *b).norm() < 1e-9, "{axis}: {a:?} vs {b:?}");
            }
            // θ_ref → θ has unit DC gain (a constant reference is held exactly).
            let sys = StateSpace::new(
                cl.a.clone(),
                cl.b.block(0, 0, cl.n_states(), 1).unwrap(),
                cl.c.clone(),
                Matrix::zeros(1, 1),
                cl.dt_s,
            )
            .unwrap();
            let dc = sys.evaluate(Complex::ONE).unwrap();
            assert!((dc.re - 1.0).abs() < 1e-9 && dc.im.abs() < 1e-9, "{axis}: {dc:?}");
        }
        assert!(linearize(&s, &[("axis".into(), "z".into())]).unwrap_err().to_string().contains("x or y"));
        assert!(linearize(&s, &[("gap_mm".into(), "4".into())]).unwrap_err().to_string().contains("axis=x"));
    }
}
