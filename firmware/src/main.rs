//! neuroctl on a Cortex-M4F: the paper B controller (`rbf-pid`) closes the
//! loop on an in-firmware f32 maglev model, and the paper A controller
//! (`rrnn-smc`, one axis) tracks a ramp on a nominal motor model, each for a
//! few thousand samples; the results are printed over semihosting and the
//! program exits. The controllers and plants are exactly the `no_std` core
//! the simulator uses, in f32.
#![no_std]
#![no_main]

use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use panic_halt as _;

use neuroctl_core::control::Controller;
use neuroctl_core::rk4::Rk4;

#[cfg(feature = "rbf-pid")]
fn run_rbf_pid() -> (f32, f32) {
    use neuroctl_core::control::maglev::{GainTuning, MaglevPid, MaglevPidParams};
    use neuroctl_core::control::pid::PidGains;
    use neuroctl_core::plants::maglev::{volts_from_gap_mm, Maglev, MaglevParams};
    // The pole-placement gains at 4 mm (`neuroctl design maglev-positioning`).
    let gains = PidGains { kp: 8.90, ki: 0.341, kd: 63.7 };
    let params = MaglevPidParams::<f32> {
        dt_s: 1e-3,
        gains,
        tuning: Some(GainTuning { eta_p: gains.kp, eta_i: gains.ki, eta_d: gains.kd }),
        identifier: MaglevPidParams::default_identifier(),
        output_filter_hz: 200.0,
        measurement_filter_hz: 300.0,
        prewarp: false,
        bias_v: 3.288,
        bias_slope_v_per_mm: None,
        dac_min_v: 0.0,
        dac_max_v: 10.0,
    };
    let mut c = MaglevPid::new(params);
    let plant = Maglev::new(MaglevParams::<f32>::default());
    let mut x = [0.0041f32, 0.0, plant.equilibrium_current(0.004)];
    let mut rk = Rk4::<f32, 3>::new();
    let mut worst = 0.0f32;
    for k in 0..3000 {
        let (u, _) = c.update(&4.0, &volts_from_gap_mm(x[0] * 1e3));
        let i_cmd = (1.1 * u).clamp(0.0, 11.0);
        rk.advance(&plant, 0.0, &mut x, &i_cmd, 1e-3, 4);
        if k > 1500 {
            worst = worst.max((x[0] * 1e3 - 4.0).abs());
        }
    }
    (x[0] * 1e3, worst)
}

#[cfg(feature = "rrnn-smc")]
fn run_rrnn_smc() -> (f32, f32) {
    use neuroctl_core::control::rrnn_smc::{AxisControllerParams, AxisMeasurement, AxisReference, Law, RrnnSmc};
    use neuroctl_core::plant::Plant;
    struct Motor;
    impl Plant<f32, 2> for Motor {
        type Input = f32;
        fn derivative(&self, _t: f32, x: &[f32; 2], u: &f32, dx: &mut [f32; 2]) {
            dx[0] = x[1];
            dx[1] = (-0.1003 * x[1] + 0.96 * u) / 2.9e-3;
        }
    }
    let rad_per_m = 2.0 * core::f32::consts::PI / 4e-3;
    let params = AxisControllerParams::<f32> {
        dt_s: 1e-3,
        law: Law::RrnnSmc,
        lambda_per_s: 60.0,
        ks: 0.55,
        alpha: [0.9, 0.007, 0.001, 0.01, 0.02],
        per_sample_rates: false,
        e_scale_rad: 10e-6 * rad_per_m,
        edot_scale_rad_s: 1e-3 * rad_per_m,
        u_max_a: 3.96,
        delta_min: 0.05,
        r_max: 1.0,
        velocity_filter_hz: 100.0,
        model_feedforward: false,
        a_n: -0.1003 / 2.9e-3,
        b_n: 0.96 / 2.9e-3,
    };
    let mut c = RrnnSmc::<f32, 10>::new(params);
    let mut x = [0.0f32, 0.0];
    let mut rk = Rk4::<f32, 2>::new();
    let rate = 10e-3 * rad_per_m; // 10 mm/s
    let mut worst = 0.0f32;
    for k in 0..3000 {
        let t = k as f32 * 1e-3;
        let r = AxisReference { angle_rad: rate * t, rate_rad_s: rate, accel_rad_s2: 0.0 };
        let (u, _) = c.update(&r, &AxisMeasurement { angle_rad: x[0], rate_rad_s: None });
        rk.advance(&Motor, 0.0, &mut x, &u, 1e-3, 4);
        if k > 1500 {
            worst = worst.max(((rate * (t + 1e-3) - x[0]) / rad_per_m * 1e6).abs());
        }
    }
    (x[0] / rad_per_m * 1e3, worst)
}

#[entry]
fn main() -> ! {
    #[cfg(feature = "rbf-pid")]
    {
        let (gap, worst) = run_rbf_pid();
        hprintln!("rbf-pid: 3000 samples, gap {} mm, worst |e| after 1.5 s {} mm", gap, worst);
    }
    #[cfg(feature = "rrnn-smc")]
    {
        let (pos, worst) = run_rrnn_smc();
        hprintln!("rrnn-smc: 3000 samples, position {} mm, worst |e| after 1.5 s {} um", pos, worst);
    }
    debug::exit(debug::EXIT_SUCCESS);
    loop {
        cortex_m::asm::nop();
    }
}
