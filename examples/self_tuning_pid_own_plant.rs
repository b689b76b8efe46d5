//! Paper B's self-tuning PID on your own plant: the speed loop of a DC motor
//! defined here, integrated with the crate's RK4 between samples.
//!
//! ```text
//! L di/dt = V − R i − K_e ω        J dω/dt = K_t i − b ω − T_load
//! ```
//!
//! The controller knows nothing of the motor: it gets the speed setpoint and
//! the measured speed in rad/s and writes a voltage in 0–24 V. Its identifier
//! (a 2-3-1 RBF network on [U(k−1) (V), ỹ(k−1) (rad/s)]) learns online and
//! the gain law adapts K_p, K_i with its Jacobian J. The run checks what it
//! demonstrates: the loop settles on each setpoint and rejects a load step.
//!
//! **J is not the plant's sensitivity here**, and the run checks why. The
//! plant's one-step sensitivity ∂ω(k+1)/∂V(k) is measured at each check by a
//! central difference on the motor itself (≈ 0.18 (rad/s)/V: below the
//! first-order estimate (1/K_e)(1 − e^{−T/τ_m}) = 0.49 because the current
//! lags the voltage by L/R = 1 ms, a whole sample). The identifier's J is
//! the slope ∂y_rbf/∂U its network has; on a settled setpoint both of its
//! inputs are constant (the command and the speed do not move), so nothing
//! identifies that slope: J stays where the last transient left it, of
//! either sign (−0.01 on the first steps). The run asserts that: the inputs'
//! spread over each settled window is nil and J does not change there. (A
//! setpoint dither makes the inputs vary; then J moves towards the plant's
//! value, though a 3-neuron network 60 V wide gives its order only.)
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

/// The settled window before each check (s): the last half of each step.
const WINDOW_S: f64 = 0.5;

/// "Constant" over a settled window: a spread of the identifier's command
/// input below this (V), and of J below this ((rad/s)/V).
const NO_EXCITATION_V: f64 = 1e-3;
const FROZEN_J: f64 = 1e-3;

/// The plant's one-step sensitivity ∂ω(k+1)/∂V(k) at state `x`, by a
/// central difference of ±`h` volts on one RK4 sample.
fn one_step_sensitivity(motor: &DcMotor, t: f64, x: &[f64; 2], v: f64, load: f64, dt_s: f64) -> f64 {
    let h = 1e-3;
    let step = |dv: f64| {
        let mut y = *x;
        Rk4::<f64, 2>::new().advance(motor, t, &mut y, &(v + dv, load), dt_s, 4);
        y[1]
    };
    (step(h) - step(-h)) / (2.0 * h)
}

/// max − min.
fn spread(v: &[f64]) -> f64 {
    v.iter().cloned().fold(f64::NEG_INFINITY, f64::max) - v.iter().cloned().fold(f64::INFINITY, f64::min)
}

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
    // Over the current settled window: the identifier's command input
    // U(k−1) and the speed it sees, and J.
    let (mut inputs, mut speeds, mut jacobians) = (Vec::new(), Vec::new(), Vec::new());
    let mut last_volts = 0.0;
    for k in 0..n {
        let t = k as f64 * dt_s;
        let &(t0, setpoint, load) = steps.iter().rev().find(|(t0, _, _)| t >= *t0).unwrap();
        let (volts, d) = pid.update(&setpoint, &x[1]);
        let (gains, jac) = (d.gains, d.jacobian);
        let true_j = one_step_sensitivity(&motor, t, &x, volts, load, dt_s);
        if t - t0 >= 1.0 - WINDOW_S {
            inputs.push(last_volts);
            speeds.push(d.measurement_filtered);
            jacobians.push(jac);
        }
        last_volts = volts;
        rk.advance(&motor, t, &mut x, &(volts, load), dt_s, 4);
        // Just before each change: settled? And what did the identifier see?
        let next = t + dt_s;
        if steps.iter().any(|(t0, _, _)| (next - t0).abs() < 0.5 * dt_s) || k + 1 == n {
            let err = (x[1] - setpoint).abs() / setpoint;
            let verdict = if err < SETTLE_TOLERANCE { "settled" } else { "NOT settled" };
            ok &= err < SETTLE_TOLERANCE;
            println!(
                "t = {next:.1} s: setpoint {setpoint:5.1} rad/s, speed {:7.3} rad/s ({verdict}), {volts:5.2} V, \
                 kp {:.4} ki {:.5}",
                x[1], gains.kp, gains.ki
            );
            let (du, dy, dj) = (spread(&inputs), spread(&speeds), spread(&jacobians));
            println!(
                "    last {WINDOW_S} s: the identifier's inputs spread {du:.1e} V and {dy:.1e} rad/s, its J {jac:+.3} \
                 (spread {dj:.1e}); the plant's one-step sensitivity {true_j:.3} (rad/s)/V"
            );
            assert!(
                du < NO_EXCITATION_V && dj < FROZEN_J,
                "the identifier's input moved ({du} V) or J did ({dj}): the explanation above does not hold"
            );
            inputs.clear();
            speeds.clear();
            jacobians.clear();
        }
    }
    println!("gains moved from kp {kp:.4}, ki {ki:.5} to kp {:.4}, ki {:.5}", pid.gains().kp, pid.gains().ki);
    assert!(ok, "the loop did not settle within {SETTLE_TOLERANCE} of every setpoint");
    println!(
        "ok: settled within {:.0} % of every setpoint, load step rejected; J is not the plant's sensitivity: on a \
         settled setpoint the identifier's inputs do not move, so nothing identifies its slope (it holds the last \
         transient's value)",
        SETTLE_TOLERANCE * 100.0
    );
}
