//! The sampled loop for paper A (SPEC §1, §2): two axes, each with its own
//! controller instance and parameters; every T the encoders are read, both
//! controllers run, and the current commands go to the drives (one sample
//! late with the computation delay); between samples the coupled table is
//! integrated by RK4 under zero-order hold.
//!
//! ```text
//! sensor:   θ_i → encoder (1 µm at the table) → controller i
//! control:  (θ_m,i, θ̇_m,i, θ̈_m,i; θ_enc,i) → U_i        (rrnn-smc | rnn | smc-pid)
//! actuator: U_i → clamp ±3.96 A → [one-sample delay] → torque loop (0.5 ms) → K_t i_q
//! plant:    coupled axes with friction, coupling, ripple and load steps
//! ```
//!
//! Faults end the run at once, keeping the trace so far: a non-finite
//! measurement, command or state; with `faults.travel_end_is_fault` (the
//! default), an axis at a travel end; a drive held at its current limit for
//! longer than `faults.max_saturation_s`.
//!
//! The trace has, per axis, the commanded (`x_ref_um`), true (`x_um`) and
//! encoder-measured (`x_enc_um`) table positions, U, S, Ĥ and ‖Φ‖, and the
//! contour error T.
//!
//! Metrics (SPEC §2.5, eqs. 70–71) over the contour's duration, from the true
//! table positions: T_i = d_m,i − d_i (µm), T = sqrt(T_x² + T_y²),
//! m = mean T, σ = population std of T, max T, per-axis RMS.

use serde::Serialize;

use neuroctl_core::control::rrnn_smc::{AxisMeasurement, AxisReference, Law, RrnnSmc};
use neuroctl_core::control::Controller;
use neuroctl_core::plants::xy_table::{XyInput, XyTable, X_ANGLE, Y_ANGLE};
use neuroctl_core::real::all_finite;
use neuroctl_core::rk4::Rk4;

use crate::faults::SaturationWatch;
use crate::trace::{Status, Trace};
use crate::xy_scenario::{RateSet, XyScenario};

/// Hidden neurons per axis (paper A: 10).
pub const HIDDEN: usize = 10;

/// The trace columns after `t_s`.
pub const COLUMNS: [(&str, &str); 15] = [
    ("x_ref", "um"),
    ("x", "um"),
    ("x_enc", "um"),
    ("y_ref", "um"),
    ("y", "um"),
    ("y_enc", "um"),
    ("contour_err", "um"),
    ("x_u", "a"),
    ("y_u", "a"),
    ("x_s", "rad_s"),
    ("y_s", "rad_s"),
    ("x_h_hat", "a"),
    ("y_h_hat", "a"),
    ("x_phi_norm", "a"),
    ("y_phi_norm", "a"),
];

/// The controller law named `name`, if it is one of paper A's.
pub fn law_by_name(name: &str) -> Option<Law> {
    match name {
        "rrnn-smc" => Some(Law::RrnnSmc),
        "rnn" => Some(Law::Rnn),
        "smc-pid" => Some(Law::SmcPid),
        _ => None,
    }
}

fn quantize_angle(theta: f64, q: f64) -> f64 {
    if q > 0.0 {
        (theta / q).round() * q
    } else {
        theta
    }
}

/// Runs the scenario with `law` on both axes.
pub fn simulate(s: &XyScenario, law: Law) -> Trace {
    let params = s.plant.params();
    let plant = XyTable::new(params);
    let contour = s.reference.contour();
    let axes = [&params.x, &params.y];
    let rad_per_m = [axes[0].rad_per_m(), axes[1].rad_per_m()];
    let q = [s.plant.x.encoder_rad(), s.plant.y.encoder_rad()];
    let limit = [s.plant.x.current_limit_a, s.plant.y.current_limit_a];
    let mut ctrl = [
        RrnnSmc::<f64, HIDDEN>::new(s.axis_controller(0, law)),
        RrnnSmc::<f64, HIDDEN>::new(s.axis_controller(1, law)),
    ];
    // The table starts on the contour: at its first point, moving at its
    // initial velocity (as after a lead-in), so there is no initial step.
    let start = contour.at(0.0);
    let v0 = contour.at(1e-9).vel;
    let mut x = [
        start.pos[0] * rad_per_m[0],
        v0[0] * rad_per_m[0],
        0.0,
        start.pos[1] * rad_per_m[1],
        v0[1] * rad_per_m[1],
        0.0,
    ];
    let mut rk = Rk4::<f64, 6>::new();
    let dt = s.sim.dt_s;
    let n = s.sim.samples();
    let mut pending = [0.0f64; 2];
    let f = &s.faults;
    let mut saturation = [SaturationWatch::new(f.max_saturation_s), SaturationWatch::new(f.max_saturation_s)];
    let ends = [params.x.travel_m * rad_per_m[0], params.y.travel_m * rad_per_m[1]];
    let mut trace = Trace::new(&COLUMNS);
    trace.reserve(n);
    for k in 0..n {
        let t = k as f64 * dt;
        let r = contour.at(t);
        let theta = [x[X_ANGLE], x[Y_ANGLE]];
        let mut u = [0.0; 2];
        let mut enc = [0.0; 2];
        let mut diag = [Default::default(); 2];
        for a in 0..2 {
            let reference = AxisReference {
                angle_rad: r.pos[a] * rad_per_m[a],
                rate_rad_s: r.vel[a] * rad_per_m[a],
                accel_rad_s2: r.acc[a] * rad_per_m[a],
            };
            let nan = a == 0 && f.sensor_nan_at_s.is_some_and(|t0| t >= t0);
            let angle = if nan { f64::NAN } else { quantize_angle(theta[a], q[a]) };
            if !angle.is_finite() {
                trace.status =
                    Status::Fault { reason: format!("non-finite measurement on {}", ["x", "y"][a]), t_s: t, sample: k };
                return trace;
            }
            enc[a] = angle / rad_per_m[a] * 1e6;
            let m = AxisMeasurement { angle_rad: angle, rate_rad_s: None };
            let (ua, d) = ctrl[a].update(&reference, &m);
            u[a] = ua.clamp(-limit[a], limit[a]);
            diag[a] = d;
        }
        if !all_finite(&u) {
            trace.status = Status::Fault { reason: "non-finite controller output".into(), t_s: t, sample: k };
            break;
        }
        let applied = if s.sim.computation_delay { std::mem::replace(&mut pending, u) } else { u };
        let um = |a: usize| theta[a] / rad_per_m[a] * 1e6;
        let (tx, ty) = (r.pos[0] * 1e6 - um(0), r.pos[1] * 1e6 - um(1));
        trace.push(
            t,
            &[
                r.pos[0] * 1e6,
                um(0),
                enc[0],
                r.pos[1] * 1e6,
                um(1),
                enc[1],
                (tx * tx + ty * ty).sqrt(),
                u[0],
                u[1],
                diag[0].s,
                diag[1].s,
                diag[0].h_hat,
                diag[1].h_hat,
                diag[0].phi_norm,
                diag[1].phi_norm,
            ],
        );
        for a in 0..2 {
            if let Some(why) = saturation[a].check(t, u[a].abs() >= limit[a]) {
                trace.status = Status::Fault { reason: format!("{} {why}", ["x", "y"][a]), t_s: t, sample: k };
                return trace;
            }
        }
        let input = XyInput { current_cmd_a: applied, load_nm: s.plant.loads_at(t) };
        rk.advance(&plant, t, &mut x, &input, dt, s.sim.n_sub);
        if !all_finite(&x) {
            trace.status = Status::Fault { reason: "non-finite plant state".into(), t_s: t + dt, sample: k + 1 };
            break;
        }
        if f.travel_end_is_fault {
            for (a, &i) in [X_ANGLE, Y_ANGLE].iter().enumerate() {
                if x[i] <= 0.0 || x[i] >= ends[a] {
                    let d_mm = x[i] / rad_per_m[a] * 1e3;
                    let reason = format!("{} axis at its travel end (d = {d_mm:.3} mm)", ["x", "y"][a]);
                    trace.status = Status::Fault { reason, t_s: t + dt, sample: k + 1 };
                    return trace;
                }
            }
        }
    }
    trace
}

/// Paper A's metrics (µm); every value `None` after a fault.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct XyMetrics {
    /// m, mean contour error (eq. 70).
    pub mean_um: Option<f64>,
    /// σ, population std of the contour error (eq. 71; the paper's T_s).
    pub std_um: Option<f64>,
    /// max T.
    pub max_um: Option<f64>,
    /// RMS of T_x.
    pub rms_x_um: Option<f64>,
    /// RMS of T_y.
    pub rms_y_um: Option<f64>,
    /// Which network rate set was used ("paper" or "rnn-baseline").
    pub rate_set: &'static str,
    /// Samples measured.
    pub samples: usize,
}

/// Contour statistics of eqs. (70)–(71) on per-axis errors (any unit).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContourStats {
    /// Mean of T.
    pub mean: f64,
    /// Population std of T.
    pub std: f64,
    /// Max of T.
    pub max: f64,
    /// RMS of T_x.
    pub rms_x: f64,
    /// RMS of T_y.
    pub rms_y: f64,
}

/// Eqs. (70)–(71) on the error samples `(T_x, T_y)`; `None` when empty.
pub fn contour_stats(tx: &[f64], ty: &[f64]) -> Option<ContourStats> {
    let n = tx.len().min(ty.len());
    if n == 0 {
        return None;
    }
    let t: Vec<f64> = tx.iter().zip(ty).map(|(a, b)| (a * a + b * b).sqrt()).collect();
    let nf = n as f64;
    let mean = t.iter().sum::<f64>() / nf;
    let std = (t.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / nf).sqrt();
    let max = t.iter().cloned().fold(0.0, f64::max);
    let rms = |v: &[f64]| (v.iter().map(|e| e * e).sum::<f64>() / nf).sqrt();
    Some(ContourStats { mean, std, max, rms_x: rms(&tx[..n]), rms_y: rms(&ty[..n]) })
}

/// The metrics of a run of `s`.
pub fn xy_metrics(s: &XyScenario, trace: &Trace) -> XyMetrics {
    let rate_set = match s.controller.rate_set {
        RateSet::Paper => "paper",
        RateSet::RnnBaseline => "rnn-baseline",
    };
    let none =
        XyMetrics { mean_um: None, std_um: None, max_um: None, rms_x_um: None, rms_y_um: None, rate_set, samples: 0 };
    if trace.status != Status::Ok {
        return none;
    }
    let end = s.reference.contour().duration();
    let (t, xr, xm, yr, ym) = (trace.time(), trace.get("x_ref"), trace.get("x"), trace.get("y_ref"), trace.get("y"));
    let (Some(xr), Some(xm), Some(yr), Some(ym)) = (xr, xm, yr, ym) else {
        return none;
    };
    let n = t.iter().take_while(|&&tk| tk <= end + 1e-9).count();
    let tx: Vec<f64> = (0..n).map(|k| xr[k] - xm[k]).collect();
    let ty: Vec<f64> = (0..n).map(|k| yr[k] - ym[k]).collect();
    match contour_stats(&tx, &ty) {
        Some(c) => XyMetrics {
            mean_um: Some(c.mean),
            std_um: Some(c.std),
            max_um: Some(c.max),
            rms_x_um: Some(c.rms_x),
            rms_y_um: Some(c.rms_y),
            rate_set,
            samples: n,
        },
        None => none,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const STATS_TOLERANCE: f64 = 1e-9;

    #[test]
    fn contour_stats_of_a_constant_offset_are_exact() {
        // T_x = 3, T_y = 4 everywhere: T = 5, σ = 0.
        let tx = vec![3.0; 100];
        let ty = vec![4.0; 100];
        let c = contour_stats(&tx, &ty).unwrap();
        assert!((c.mean - 5.0).abs() < STATS_TOLERANCE);
        assert!(c.std.abs() < STATS_TOLERANCE);
        assert!((c.max - 5.0).abs() < STATS_TOLERANCE);
        assert!((c.rms_x - 3.0).abs() < STATS_TOLERANCE && (c.rms_y - 4.0).abs() < STATS_TOLERANCE);
    }

    #[test]
    fn contour_stats_of_a_rotating_error_with_alternating_radius_match_the_formulas() {
        // T alternates between 2 and 6 (mean 4, population std 2), in any
        // direction; per-axis RMS of a vector of uniformly spread angle.
        let n = 10_000;
        let mut tx = Vec::with_capacity(n);
        let mut ty = Vec::with_capacity(n);
        for k in 0..n {
            let r = if k % 2 == 0 { 2.0 } else { 6.0 };
            let a = 2.0 * std::f64::consts::PI * (k as f64 + 0.5) / n as f64 * 7.0;
            tx.push(r * a.cos());
            ty.push(r * a.sin());
        }
        let c = contour_stats(&tx, &ty).unwrap();
        assert!((c.mean - 4.0).abs() < STATS_TOLERANCE);
        assert!((c.std - 2.0).abs() < STATS_TOLERANCE);
        assert!((c.max - 6.0).abs() < STATS_TOLERANCE);
        // E[r² cos²] = E[r²]/2 = (4 + 36)/4 = 10.
        assert!((c.rms_x - 10f64.sqrt()).abs() < 1e-3);
        assert!((c.rms_y - 10f64.sqrt()).abs() < 1e-3);
        assert!(contour_stats(&[], &[]).is_none());
    }
}
