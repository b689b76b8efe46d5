//! Closed-loop recordings made by neuroctl's own simulation, written as
//! CSV and read back through the data path a user's file takes. Every
//! import of the rigs (neuroctl-maglev, neuroctl-xy) is in this file.
//!
//! **The probe.** A random binary signal added to the controller's output
//! before the DAC: ±`PROBE_V` held for `PROBE_HOLD` samples (5 ms, most of
//! its power below 100 Hz), from its own generator (seed + 1000, not the
//! sensor noise's). It is what a user adds to excite a rig in closed loop;
//! the reference alone (a slow sine) excites little more than the static
//! balance.
//!
//! **The noise.** The scenarios' datasheet noise: the gap sensor's 0.1 %
//! repeatability as ±3σ (1.52 mV rms, docs/estimates.md#b8), the ADC and
//! DAC quantization, the encoder count. The voltage rig's current sensor:
//! [`CURRENT_NOISE_A_RMS`] *(est.)*.
#![allow(dead_code)]

use neuroctl_core::control::pid::{PidGains, PositionalPid};
use neuroctl_core::control::self_tuning_pid::SelfTuningPidParams;
use neuroctl_core::control::Controller;
use neuroctl_core::plants::maglev::rig::RigPid;
use neuroctl_core::plants::maglev::{volts_from_gap_mm, Drive, Maglev, MaglevParams, CURRENT, GAP};
use neuroctl_core::rk4::Rk4;
use neuroctl_identify::data::{self, Dataset, ReadSpec};
use neuroctl_maglev::scenario::MaglevScenario;
use neuroctl_maglev::sim::{MaglevControl, MaglevController, MaglevRig};
use neuroctl_sim::quantize::quantize;
use neuroctl_sim::rng::Rng;
use neuroctl_xy::scenario::XyScenario;
use neuroctl_xy::sim::XyRig;

/// Probe amplitude at the DAC (V).
pub const PROBE_V: f64 = 0.2;
/// Probe hold (samples).
pub const PROBE_HOLD: usize = 5;
/// The recording's length after the lead-in (s).
pub const RECORD_S: f64 = 3.0;
/// The bandwidth of the PID holding the X-Y table's other axis (Hz).
pub const Y_HOLD_HZ: f64 = 30.0;
/// The X-Y recording's length after the lead-in (s).
pub const XY_RECORD_S: f64 = 1.5;
/// The lead-in cut by the window (s): the start transient.
pub const LEAD_S: f64 = 0.5;
/// The voltage rig's current-sensor noise (A rms) *(est.)*: 0.05 % of a
/// 10 A Hall-effect transducer's range.
pub const CURRENT_NOISE_A_RMS: f64 = 5e-3;

/// The probe: ±`amp` held for `hold` samples.
pub struct Probe {
    rng: Rng,
    value: f64,
    amp: f64,
    hold: usize,
}

impl Probe {
    /// A probe from its own seed.
    pub fn new(seed: u64, amp: f64, hold: usize) -> Self {
        Self { rng: Rng::new(seed + 1000), value: 0.0, amp, hold }
    }
    /// Sample k's value.
    pub fn at(&mut self, k: usize) -> f64 {
        if k.is_multiple_of(self.hold) {
            self.value = if self.rng.uniform() < 0.5 { -self.amp } else { self.amp };
        }
        self.value
    }
}

fn csv(header: &str, rows: &[Vec<f64>]) -> String {
    let mut s = String::from(header);
    s.push('\n');
    for r in rows {
        let line: Vec<String> = r.iter().map(|v| format!("{v:e}")).collect();
        s.push_str(&line.join(","));
        s.push('\n');
    }
    s
}

/// Reads `text` with the column map and the lead-in cut.
pub fn read(text: &str, columns: &str, roles: &[(&str, &[data::Quantity])]) -> Dataset {
    let spec = ReadSpec {
        columns: data::parse_columns(columns).unwrap(),
        dt_s: None,
        window_s: Some((LEAD_S, f64::INFINITY)),
    };
    data::read_csv("recording.csv", text.as_bytes(), &spec, roles).unwrap()
}

/// Paper B's rig (current amplifier, the scenario `maglev-sine-1hz` with a
/// 0.5 mm sine) under its designed `pid` with the probe: the CSV
/// `time_s,dac_v,gap_mm,coil_ma`.
pub fn amplifier_rig_csv(seed: u64, overrides: &[(&str, &str)]) -> String {
    amplifier_rig_csv_probe(seed, PROBE_V, overrides)
}

/// [`amplifier_rig_csv`] with a probe of `probe_v` (V at the DAC).
pub fn amplifier_rig_csv_probe(seed: u64, probe_v: f64, overrides: &[(&str, &str)]) -> String {
    let mut ov: Vec<(String, String)> = vec![
        ("sim.seed".into(), seed.to_string()),
        ("sim.duration_s".into(), format!("{}", LEAD_S + RECORD_S)),
        ("reference.sine.amplitude_mm".into(), "0.5".into()),
        ("reference.sine.lead_s".into(), "0.2".into()),
    ];
    ov.extend(overrides.iter().map(|(a, b)| (a.to_string(), b.to_string())));
    let sc = neuroctl_maglev::OWN.load("maglev-sine-1hz", &ov).unwrap();
    let s = sc.downcast::<MaglevScenario>().unwrap();
    let mut rig = MaglevRig::new(s);
    let mut ctl = MaglevControl::new(s, MaglevController::by_name(s, "pid").unwrap());
    let mut probe = Probe::new(seed, probe_v, PROBE_HOLD);
    let mut rows = Vec::new();
    for k in 0..s.sim.samples() {
        let t = rig.t_s();
        let i = rig.state()[CURRENT];
        let v = rig.measure().unwrap();
        let c = ctl.update(t, k, v).unwrap();
        let a = rig.actuate(c.u_v + probe.at(k));
        rows.push(vec![t, a.dac_v, c.diagnostics.measurement, i * 1e3]);
    }
    assert!(rig.take_fault().is_none());
    csv("time_s,dac_v,gap_mm,coil_ma", &rows)
}

/// The voltage-driven rig of these tests *(ours, not a paper's)*: paper
/// B's ball and coil (30 mH) with a series resistance bringing R to 10 Ω,
/// as voltage-driven levitation needs (the coil's L/R = 3 ms well below
/// the ball's 1/a = 14 ms; with the bare 2 Ω coil L/R = 15 ms and a PID
/// alone has a few degrees of phase margin), on a 60 V amplifier.
pub fn voltage_rig_params() -> MaglevParams<f64> {
    MaglevParams { drive: Drive::Voltage, coil_resistance_ohm: 10.0, rail_v: 60.0, ..MaglevParams::default() }
}

/// Its amplifier's gain (V per DAC volt): 0–10 V → 0–60 V.
pub const VOLTAGE_AMP_GAIN: f64 = 6.0;

/// The voltage rig's PID gains (V/mm per sample): design.rs's pole
/// placement on the ball seen through the coil's DC gain,
/// `G(s) ≈ −K/(s² − a²)`, K = 1000 b G_v / R, a triple closed-loop pole at
/// −p = −a/2: `K_D = 3p/K`, `K_P = (3p² + a²)/K`, `K_I = p³/K` (the coil's
/// lag and the filters cost ≈ 30° of the design's phase margin).
pub fn voltage_pid_gains(p: &MaglevParams<f64>, y0_mm: f64, dt_s: f64) -> PidGains<f64> {
    let y0 = y0_mm * 1e-3;
    let a2 = 2.0 * p.gravity_m_s2 / y0;
    let b = 2.0 / y0 * (p.force_constant * p.gravity_m_s2 / p.mass_kg).sqrt();
    let k = 1000.0 * b * VOLTAGE_AMP_GAIN / p.coil_resistance_ohm;
    let pole = 0.5 * a2.sqrt();
    PidGains { kp: (3.0 * pole * pole + a2) / k, ki: pole.powi(3) / k * dt_s, kd: 3.0 * pole / k / dt_s }
}

/// The voltage rig ([`voltage_rig_params`], the core plant with
/// `Drive::Voltage`) under paper B's PID loop (filters, reverse action,
/// 0–10 V DAC) with [`voltage_pid_gains`], the 4 mm bias R I₀ / G_v, a
/// 0.3 mm 0.5 Hz sine and the probe; paper B's sensor chain, the coil
/// current measured with [`CURRENT_NOISE_A_RMS`]. CSV
/// `time_s,coil_v,gap_mm,coil_ma`.
pub fn voltage_rig_csv(seed: u64) -> String {
    let params = voltage_rig_params();
    let plant = Maglev::new(params);
    let dt = 1e-3;
    let y0_mm = 4.0;
    let mut pid = SelfTuningPidParams::<f64>::paper_b();
    pid.tuning = None;
    pid.gains = voltage_pid_gains(&params, y0_mm, dt);
    pid.bias = plant.equilibrium_input(y0_mm * 1e-3) / VOLTAGE_AMP_GAIN;
    let mut c = RigPid::new(pid);
    let mut x = [y0_mm * 1e-3, 0.0, plant.equilibrium_current(y0_mm * 1e-3)];
    let mut rk = Rk4::<f64, 3>::new();
    let mut noise = Rng::new(seed);
    let mut probe = Probe::new(seed, PROBE_V, PROBE_HOLD);
    let sigma_v = neuroctl_maglev::scenario::DEFAULT_NOISE_V_RMS;
    let n = ((LEAD_S + RECORD_S) / dt).round() as usize;
    let mut rows = Vec::new();
    for k in 0..n {
        let t = k as f64 * dt;
        let v_adc = quantize(volts_from_gap_mm(x[GAP] * 1e3) + sigma_v * noise.normal(), 0.0, 5.0, 16);
        let i_meas = x[CURRENT] + CURRENT_NOISE_A_RMS * noise.normal();
        let r = y0_mm + if t > 0.2 { 0.3 * (2.0 * std::f64::consts::PI * 0.5 * (t - 0.2)).sin() } else { 0.0 };
        let (u, d) = c.update(&r, &v_adc);
        let y_meas = d.measurement;
        let dac = quantize((u + probe.at(k)).clamp(0.0, 10.0), 0.0, 10.0, 14);
        let volts = VOLTAGE_AMP_GAIN * dac;
        rows.push(vec![t, volts, y_meas, i_meas * 1e3]);
        rk.advance(&plant, t, &mut x, &volts, dt, 4);
        assert!(x[GAP] > 0.5e-3 && x[GAP] < 7.5e-3, "the voltage loop lost the ball at {t} s: {x:?}");
    }
    csv("time_s,coil_v,gap_mm,coil_ma", &rows)
}

/// Paper A's x axis on its rig (`xy-circle`'s table, encoders, DACs,
/// drives, 0.1 ms delay, coupling and ripple), the y axis held by a PID,
/// the x axis following a 2 mm 0.5 Hz sine about its start under a PID
/// with the probe (±`probe_a` A every 5 ms) and, with `loads`, known load
/// torque steps (±0.3 N·m every 0.4 s, a load motor). CSV
/// `time_s,current_a,position_um,load_nm,current2_a,position2_um`: per
/// axis the drive current (after the DAC, offset and dead-band) and the
/// encoder position at the table. [`XY_RECORD_S`] after the lead-in.
pub fn xy_axis_csv(seed: u64, loads: bool, probe_a: f64) -> String {
    xy_axis_csv_with(seed, loads, probe_a, &[])
}

/// [`xy_axis_csv`] with scenario overrides.
pub fn xy_axis_csv_with(seed: u64, loads: bool, probe_a: f64, overrides: &[(&str, &str)]) -> String {
    let duration = LEAD_S + XY_RECORD_S;
    let mut text = neuroctl_xy::OWN.builtin("xy-circle").unwrap().to_string();
    let steps: Vec<(f64, f64)> =
        (0..(duration / 0.4) as usize).map(|j| (0.2 + 0.4 * j as f64, if j % 2 == 0 { 0.3 } else { -0.3 })).collect();
    if loads {
        for (t, torque) in &steps {
            text.push_str(&format!("\n[[plant.loads]]\naxis = \"x\"\nt_s = {t}\ntorque_nm = {torque}\n"));
        }
    }
    // The contour only places the start (the PIDs below follow their own
    // reference): a tenth of a turn, so that the short run covers it.
    let ov: Vec<(String, String)> = [
        ("sim.seed", seed.to_string()),
        ("sim.duration_s", format!("{duration}")),
        ("reference.circle.turns", "0.1".to_string()),
    ]
    .into_iter()
    .map(|(a, b)| (a.to_string(), b))
    .chain(overrides.iter().map(|(a, b)| (a.to_string(), b.to_string())))
    .collect();
    let sc = neuroctl_sim::system::Scenario::parse(&neuroctl_xy::OWN, "xy-axis-id", &text, &ov).unwrap();
    let s = sc.downcast::<XyScenario>().unwrap();
    let mut rig = XyRig::new(s);
    let params = s.plant.params();
    // PD(+I) on the motor angle, ζ = 0.8 on J θ̈ + B θ̇ = K_t i: the
    // identified x axis at ω_n = 2π·5 Hz, the held y axis stiffer at
    // 2π·Y_HOLD_HZ (it is to stay at rest).
    let gains = |a: &neuroctl_core::plants::xy_table::AxisParams<f64>, hz: f64| {
        let w = 2.0 * std::f64::consts::PI * hz;
        let kp = a.inertia_kg_m2 * w * w / a.kt_nm_per_a;
        let kd = (2.0 * 0.8 * w * a.inertia_kg_m2 - a.damping_nm_s_per_rad) / a.kt_nm_per_a;
        PidGains { kp, ki: kp * w / 10.0 * 1e-3, kd: kd / 1e-3 }
    };
    let g = [gains(&params.x, 5.0), gains(&params.y, Y_HOLD_HZ)];
    let mut pid = [PositionalPid::<f64>::new(), PositionalPid::<f64>::new()];
    let start = [rig.table_angle(0), rig.table_angle(1)];
    let steady = rig.steady_current_a();
    let mut probe = Probe::new(seed, probe_a, PROBE_HOLD);
    let rad_per_m = rig.rad_per_m();
    let mut rows = Vec::new();
    for k in 0..s.sim.samples() {
        let t = rig.t_s();
        let enc = rig.measure().unwrap();
        let r = [start[0] + 2e-3 * rad_per_m[0] * (2.0 * std::f64::consts::PI * 0.5 * t).sin(), start[1]];
        let mut cmd = [0.0; 2];
        for a in 0..2 {
            cmd[a] = steady[a] + pid[a].update(r[a] - enc[a], &g[a]);
        }
        cmd[0] += probe.at(k);
        let chain = [*rig.drive_chain(0), *rig.drive_chain(1)];
        let u = rig.actuate(cmd);
        let applied = [chain[0].drive(chain[0].dac(u[0])), chain[1].drive(chain[1].dac(u[1]))];
        let load = if loads { steps.iter().filter(|(ts, _)| t >= *ts).map(|(_, q)| q).sum::<f64>() } else { 0.0 };
        rows.push(vec![t, applied[0], enc[0] / rad_per_m[0] * 1e6, load, applied[1], enc[1] / rad_per_m[1] * 1e6]);
    }
    assert!(rig.take_fault().is_none());
    csv("time_s,current_a,position_um,load_nm,current2_a,position2_um", &rows)
}

/// A known discrete system, y(k) = 1.5 y(k−1) − 0.7 y(k−2) + u(k−1) + 0.5 u(k−2) + e(k),
/// u a random binary ±1 held 3 samples, e white N(0, 0.1²); CSV `k_s,u_1,y_1`.
pub fn arx_csv(seed: u64, n: usize) -> String {
    let mut rng = Rng::new(seed);
    let mut probe = Probe::new(seed, 1.0, 3);
    let u: Vec<f64> = (0..n).map(|k| probe.at(k)).collect();
    let mut y = vec![0.0; n];
    for k in 2..n {
        y[k] = 1.5 * y[k - 1] - 0.7 * y[k - 2] + u[k - 1] + 0.5 * u[k - 2] + 0.1 * rng.normal();
    }
    let rows: Vec<Vec<f64>> = (0..n).map(|k| vec![k as f64, u[k], y[k]]).collect();
    csv("k_s,u_1,y_1", &rows)
}

/// The true ARX(2,2,1) coefficients of [`arx_csv`]: a₁, a₂, b₁, b₂.
pub const ARX_TRUE: [f64; 4] = [-1.5, 0.7, 1.0, 0.5];
