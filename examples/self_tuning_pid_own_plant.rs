//! Paper B's self-tuning PID on your own plant: the speed loop of a DC motor
//! defined here, integrated with the crate's RK4 between samples.
//!
//! ```text
//! L di/dt = V − R i − K_e ω        J dω/dt = K_t i − b ω − T_load
//! ```
//!
//! The controller knows nothing of the motor: it gets the speed setpoint and
//! the measured speed in rad/s and writes a voltage in 0–24 V. Its identifier
//! (a 2-3-1 RBF network on [ũ (V), ỹ (rad/s)]) learns the plant online and the
//! gain law adapts K_p, K_i, K_d; the run checks the loop settles on each
//! setpoint and rejects a load step.
//!
//! Run: `cargo run --release --example self_tuning_pid_own_plant`

use neuroctl_core::control::pid::PidGains;
use neuroctl_core::control::self_tuning_pid::{
    Action, GainRobust, GainTuning, IdentifierInput, SelfTuningPid, SelfTuningPidParams,
};
use neuroctl_core::control::Controller;
use neuroctl_core::nn::rbf::{Rbf, RbfIdentifierParams};
use neuroctl_core::plant::Plant;
use neuroctl_core::rk4::Rk4;
use neuroctl_core::signal::Signal;

/// A DC motor: state [i (A), ω (rad/s)], input (V, load torque N·m).
struct DcMotor {
    r_ohm: f64,
    l_h: f64,
    k_nm_per_a: f64,
    j_kg_m2: f64,
    b_nm_s: f64,
}

impl Plant<f64, 2> for DcMotor {
    type Input = (f64, f64);
    const STATES: [Signal; 2] = [Signal::new("current", "A"), Signal::new("speed", "rad/s")];

    fn derivative(&self, _t: f64, x: &[f64; 2], u: &(f64, f64), dx: &mut [f64; 2]) {
        let (i, w) = (x[0], x[1]);
        dx[0] = (u.0 - self.r_ohm * i - self.k_nm_per_a * w) / self.l_h;
        dx[1] = (self.k_nm_per_a * i - self.b_nm_s * w - u.1) / self.j_kg_m2;
    }
}

/// Settled within this fraction of the setpoint at the end of each step.
const SETTLE_TOLERANCE: f64 = 0.01;

fn main() {
    let motor = DcMotor { r_ohm: 1.0, l_h: 1e-3, k_nm_per_a: 0.05, j_kg_m2: 1e-4, b_nm_s: 1e-5 };
    // A PI design on the first-order approximation ω/V ≈ (1/K_e)/(τ_m s + 1),
    // τ_m = J R / K_t K_e = 40 ms, cancelling τ_m for a 50 rad/s loop:
    // K_p = 50 τ_m K_e, K_I = 50 K_e; per sample k_i = K_I T.
    let dt_s = 1e-3;
    let (kp, ki) = (50.0 * 0.04 * 0.05, 50.0 * 0.05 * dt_s);
    let gains = PidGains { kp, ki, kd: 0.0 };
    // The gain law ΔK_X = η_X e J x_X is not scale-free: with e in rad/s
    // (errors of ~100 on a step) paper B's rule η_X = K_X(0), made for errors
    // of a few µm in mm, would multiply the gains by e² J each sample. Scale
    // the rates so that one sample at the reference error e_ref and the
    // plant's per-sample sensitivity J_ref changes a gain by the fraction c:
    // η_X = c K_X(0) / (e_ref² J_ref).
    let (c, e_ref, j_ref) = (0.01, 100.0, 0.1);
    let scale = c / (e_ref * e_ref * j_ref);
    let params = SelfTuningPidParams {
        dt_s,
        gains,
        tuning: Some(GainTuning { eta_p: scale * kp, eta_i: scale * ki, eta_d: 0.0 }),
        // Centres where this plant lives: 0–12 V, 0–200 rad/s.
        identifier: RbfIdentifierParams {
            learning_rate: 0.8,
            momentum: 0.5,
            min_width: 0.05,
            initial: Rbf { centres: [[0.0, 0.0], [6.0, 100.0], [12.0, 200.0]], widths: [60.0; 3], weights: [0.1; 3] },
        },
        // The centres are in volts of the command U (0–24 V).
        identifier_input: IdentifierInput::Command,
        measurement_filter_hz: Some(300.0),
        output_filter_hz: None,
        prewarp: false,
        action: Action::Direct,
        bias: 0.0,
        bias_per_reference: None,
        output_min: 0.0,
        output_max: 24.0,
        // The paper's gain law (no robust modifications).
        robust: GainRobust::OFF,
    };
    params.validate().expect("valid parameters");
    let mut pid = SelfTuningPid::new(params);

    let (mut rk, mut x) = (Rk4::<f64, 2>::new(), [0.0, 0.0]);
    let steps = [(0.0, 100.0, 0.0), (1.0, 150.0, 0.0), (2.0, 150.0, 0.01), (3.0, 60.0, 0.01)];
    let end_s = 4.0;
    let n = (end_s / dt_s) as usize;
    let mut ok = true;
    for k in 0..n {
        let t = k as f64 * dt_s;
        let &(_, setpoint, load) = steps.iter().rev().find(|(t0, _, _)| t >= *t0).unwrap();
        let (volts, d) = pid.update(&setpoint, &x[1]);
        let (gains, jac) = (d.gains, d.jacobian);
        rk.advance(&motor, t, &mut x, &(volts, load), dt_s, 4);
        // Just before each change: settled?
        let next = t + dt_s;
        if steps.iter().any(|(t0, _, _)| (next - t0).abs() < 0.5 * dt_s) || k + 1 == n {
            let err = (x[1] - setpoint).abs() / setpoint;
            let verdict = if err < SETTLE_TOLERANCE { "settled" } else { "NOT settled" };
            ok &= err < SETTLE_TOLERANCE;
            println!(
                "t = {next:.1} s: setpoint {setpoint:5.1} rad/s, speed {:7.3} rad/s ({verdict}), {volts:5.2} V, \
                 kp {:.4} ki {:.5}, J {jac:.3} (rad/s)/V",
                x[1], gains.kp, gains.ki
            );
        }
    }
    println!("gains moved from kp {kp:.4}, ki {ki:.5} to kp {:.4}, ki {:.5}", pid.gains().kp, pid.gains().ki);
    // What the identifier's J estimates: the plant's one-step sensitivity
    // ∂ω(k+1)/∂V(k) ≈ (1/K_e)(1 − e^{−T/τ_m}) on the first-order model.
    let true_j = (1.0 / 0.05) * (1.0 - (-dt_s / 0.04f64).exp());
    println!("one-step sensitivity of the plant ≈ {true_j:.3} (rad/s)/V; the identifier's J above is its estimate");
    assert!(ok, "the loop did not settle within {SETTLE_TOLERANCE} of every setpoint");
    println!("ok: settled within {:.0} % of every setpoint, load step rejected", SETTLE_TOLERANCE * 100.0);
}
