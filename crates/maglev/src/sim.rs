//! The sampled loop for paper B (docs/paper-b-maglev.md): every T the
//! controller reads the sensor chain and writes the actuator chain; between
//! samples the plant is integrated by RK4 with `n_sub` sub-steps under
//! zero-order hold.
//!
//! ```text
//! sensor:   Y → V = poly⁻¹(Y) → + noise N(0, σ_v²) → ADC (16 bit, 0–5 V)
//! control:  (r(t_k), V_adc) → U                         (rbf-pid | pid | constant)
//! actuator: U → clamp(0–10 V) → DAC (14 bit) → I_cmd = clamp(σ U, 0, I_max)
//! plant:    ball + coil + current loop, integrated over [t_k, t_k + T]
//! ```
//!
//! [`MaglevRig`] is everything outside the controller (plant, sensor and
//! actuator chains, faults): it is what a real rig would be, and what the
//! real-time runner talks to. [`MaglevControl`] is the other side (the
//! reference and the controller); [`MaglevLoop`] closes the rig with it.
//!
//! Row k of the trace is taken at t_k: the reference, the true gap, the
//! measured gap (eq. 42 applied to the ADC voltage, before the controller's
//! filter), the filtered measured gap ỹ, the coil current, the DAC voltage
//! written at t_k, the gains used, the identified Jacobian J, the
//! identifier's error e_m and the plant's true one-step sensitivity
//! ∂ỹ(k)/∂ũ(k−1) at the current gap ([`SensitivityTable`]), in J's units.
//!
//! Faults end the run at once with a `fault` status, its reason, time and
//! sample, keeping the trace so far: a non-finite measurement, command or
//! state; with `faults.contact_is_fault`, the ball at the magnet ("ball
//! stuck to the magnet") or on the floor ("ball dropped to the floor") after
//! `faults.contact_after_s`; the DAC held at an end of its span for longer
//! than `faults.max_saturation_s`.

use neuroctl_core::control::self_tuning_pid::SelfTuningPidDiagnostics;
use neuroctl_core::control::Controller;
use neuroctl_core::plants::maglev::rig::{Constant, ConstantParams, RigPid};
use neuroctl_core::plants::maglev::{volts_from_gap_mm, Maglev, CURRENT, GAP};
use neuroctl_core::real::all_finite;
use neuroctl_core::rk4::Rk4;

use super::reference::{positioning, sine, PiecewiseLinear};
use super::scenario::{
    DriveConfig, MaglevActuatorConfig, MaglevFaults, MaglevReference, MaglevScenario, MaglevSensorConfig, SineConfig,
};
use neuroctl_sim::faults::SaturationWatch;
use neuroctl_sim::quantize::quantize;
use neuroctl_sim::rng::Rng;
use neuroctl_sim::sampled::{advance_delayed, SampledLoop};
use neuroctl_sim::trace::{Fault, Trace};

/// The trace columns after `t_s`, as `(name, unit)`.
pub const COLUMNS: [(&str, &str); 12] = [
    ("ref_gap", "mm"),
    ("gap", "mm"),
    ("gap_measured", "mm"),
    ("gap_filtered", "mm"),
    ("current", "a"),
    ("dac", "v"),
    ("kp", ""),
    ("ki", ""),
    ("kd", ""),
    ("jacobian", ""),
    ("identifier_error", "mm"),
    ("sensitivity_true", "mm_per_v"),
];

/// Spacing of the [`SensitivityTable`] grid (mm).
pub const SENSITIVITY_GRID_MM: f64 = 0.05;

/// The plant's true one-step sensitivity ∂ỹ(k)/∂ũ(k−1) (mm/V) against the
/// gap: [`super::design::LoopModel::one_step_sensitivity`] of the scenario's
/// own loop (its plant, actuator, measurement filter and delay), linearized
/// at the equilibrium of each gap, tabulated every [`SENSITIVITY_GRID_MM`]
/// from `plant.y_min_mm` to the floor and interpolated linearly.
#[derive(Debug, Clone, PartialEq)]
pub struct SensitivityTable {
    y0_mm: f64,
    values: Vec<f64>,
}

type SensitivityEntry = (super::design::LoopModel, std::sync::Arc<SensitivityTable>);
/// The memo of [`SensitivityTable::of`].
static SENSITIVITY_CACHE: std::sync::Mutex<Vec<SensitivityEntry>> = std::sync::Mutex::new(Vec::new());

impl SensitivityTable {
    /// Empties the memo of [`Self::of`].
    pub fn clear_cache() {
        SENSITIVITY_CACHE.lock().unwrap_or_else(|e| e.into_inner()).clear();
    }

    /// The table of scenario `s` (memoized per loop model).
    pub fn of(s: &MaglevScenario) -> std::sync::Arc<Self> {
        use std::sync::Arc;
        const CACHE: &std::sync::Mutex<Vec<SensitivityEntry>> = &SENSITIVITY_CACHE;
        let m = s.loop_model();
        if let Some((_, t)) = CACHE.lock().expect("cache lock").iter().find(|(k, _)| *k == m) {
            return t.clone();
        }
        let (lo, hi) = (s.plant.y_min_mm, s.plant.floor_mm);
        let n = ((hi - lo) / SENSITIVITY_GRID_MM).ceil() as usize + 1;
        let values = (0..n).map(|i| m.one_step_sensitivity((lo + i as f64 * SENSITIVITY_GRID_MM).min(hi))).collect();
        let t = Arc::new(Self { y0_mm: lo, values });
        let mut cache = CACHE.lock().expect("cache lock");
        if cache.len() > 1024 {
            cache.clear();
        }
        cache.push((m, t.clone()));
        t
    }

    /// The sensitivity at `gap_mm` (clamped to the table's span).
    #[inline]
    pub fn at(&self, gap_mm: f64) -> f64 {
        let x = ((gap_mm - self.y0_mm) / SENSITIVITY_GRID_MM).clamp(0.0, (self.values.len() - 1) as f64);
        let i = (x.floor() as usize).min(self.values.len().saturating_sub(2));
        let f = x - i as f64;
        match self.values.get(i + 1) {
            Some(next) => self.values[i] + f * (next - self.values[i]),
            None => self.values[i],
        }
    }
}

/// The columns of [`COLUMNS`] the actuator writes (the DAC voltage).
pub const ACTUATOR_COLUMNS: [usize; 1] = [neuroctl_sim::trace::column_index(&COLUMNS, "dac")];

/// A maglev controller chosen by name: sensor volts in, DAC volts out.
#[derive(Debug, Clone)]
pub enum MaglevController {
    /// `rbf-pid` or `pid`.
    Pid(Box<RigPid<f64>>),
    /// `constant`.
    Constant(Constant<f64>),
}

impl MaglevController {
    /// The controller named `name` with the scenario's parameters, or `None`
    /// for an unknown name.
    pub fn by_name(s: &MaglevScenario, name: &str) -> Option<Self> {
        match name {
            "rbf-pid" => Some(Self::Pid(Box::new(RigPid::new(s.controller_params(true))))),
            "pid" => Some(Self::Pid(Box::new(RigPid::new(s.controller_params(false))))),
            "constant" => Some(Self::Constant(Constant::new(ConstantParams { dac_v: s.controller.constant.dac_v }))),
            _ => None,
        }
    }

    /// One sample: the DAC voltage and the diagnostics.
    #[inline]
    pub fn update(&mut self, r_mm: f64, volts: f64) -> (f64, &SelfTuningPidDiagnostics<f64>) {
        match self {
            Self::Pid(c) => c.update(&r_mm, &volts),
            Self::Constant(c) => c.update(&r_mm, &volts),
        }
    }
}

/// The reference r(t) of a maglev scenario.
#[derive(Debug, Clone)]
pub enum Reference {
    /// The positioning staircase.
    Staircase(PiecewiseLinear),
    /// The sine.
    Sine(SineConfig),
}

impl Reference {
    /// The reference of `s`.
    pub fn of(s: &MaglevScenario) -> Self {
        match &s.reference {
            MaglevReference::Positioning(p) => Reference::Staircase(positioning(p).0),
            MaglevReference::Sine(c) => Reference::Sine(c.clone()),
        }
    }

    /// r(t) (mm).
    #[inline]
    pub fn at(&self, t: f64) -> f64 {
        match self {
            Reference::Staircase(p) => p.at(t),
            Reference::Sine(c) => sine(c, t),
        }
    }
}

/// What the actuator chain did with one command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Actuation {
    /// The DAC voltage written at t_k (V), after clamping and quantization.
    pub dac_v: f64,
    /// The plant input written at t_k: the current command (A), or the coil
    /// voltage (V) of a `plant.drive = "voltage"` rig; it reaches the plant
    /// at t_k + τ (`sim.computation_delay_s`, 0 for paper B).
    pub i_cmd_a: f64,
}

/// Paper B's simulated rig: the plant with its sensor and actuator chains.
#[derive(Debug, Clone)]
pub struct MaglevRig {
    plant: Maglev<f64>,
    x: [f64; 3],
    rk: Rk4<f64, 3>,
    rng: Rng,
    sensor: MaglevSensorConfig,
    actuator: MaglevActuatorConfig,
    faults: MaglevFaults,
    delay_s: f64,
    /// The current command acting until t_k + τ (the previous sample's).
    previous_i_cmd: f64,
    saturation: SaturationWatch,
    floor_m: f64,
    dt_s: f64,
    n_sub: u32,
    k: usize,
    pending_fault: Option<Fault>,
    /// G_v of a voltage drive (`None`: the current amplifier).
    voltage_gain: Option<f64>,
}

/// The plant's input for DAC voltage `dac` and whether the amplifier is at
/// its current limit: I_cmd = clamp(σ U, 0, I_max) behind the current
/// amplifier, the coil voltage v = G_v U of a voltage drive (the plant
/// clamps it to its rail).
fn plant_input(act: &MaglevActuatorConfig, voltage_gain: Option<f64>, dac: f64) -> (f64, bool) {
    match voltage_gain {
        None => {
            let i_cmd = (act.amp_gain_a_per_v * dac).clamp(0.0, act.current_max_a);
            (i_cmd, i_cmd >= act.current_max_a)
        }
        Some(g) => (g * dac, false),
    }
}

impl MaglevRig {
    /// The rig of scenario `s` at its initial state (t = 0).
    pub fn new(s: &MaglevScenario) -> Self {
        let act = s.actuator.clone();
        // With a computation delay τ the command written at t_k acts from
        // t_k + τ; before the first command the DAC holds the bias.
        let bias_dac = quantize(s.controller.bias_v, act.dac_min_v, act.dac_max_v, act.dac_bits);
        let voltage_gain = match s.plant.drive {
            DriveConfig::CurrentAmplifier => None,
            DriveConfig::Voltage => Some(act.voltage_gain(s.plant.rail_v)),
        };
        let previous_i_cmd = plant_input(&act, voltage_gain, bias_dac).0;
        Self {
            voltage_gain,
            plant: Maglev::new(s.plant.params()),
            x: [s.plant.initial_gap_mm * 1e-3, 0.0, s.plant.initial_current_a.unwrap_or(0.0)],
            rk: Rk4::new(),
            rng: Rng::new(s.sim.seed),
            sensor: s.sensor.clone(),
            actuator: act,
            faults: s.faults.clone(),
            delay_s: s.sim.computation_delay_s,
            previous_i_cmd,
            saturation: SaturationWatch::new(s.faults.max_saturation_s),
            floor_m: s.plant.floor_mm * 1e-3,
            dt_s: s.sim.dt_s,
            n_sub: s.sim.n_sub,
            k: 0,
            pending_fault: None,
        }
    }

    /// The time of the next sample t_k (s).
    pub fn t_s(&self) -> f64 {
        self.k as f64 * self.dt_s
    }

    /// The index k of the next sample.
    pub fn sample(&self) -> usize {
        self.k
    }

    /// The plant state `[Y (m), Ẏ (m/s), I (A)]` at t_k.
    pub fn state(&self) -> &[f64; 3] {
        &self.x
    }

    /// Reads the sensor chain at t_k: the ADC voltage (noise is drawn here).
    /// Returns a fault detected after the previous sample, or a non-finite
    /// measurement.
    pub fn measure(&mut self) -> Result<f64, Fault> {
        if let Some(f) = self.pending_fault.take() {
            return Err(f);
        }
        let (t, se) = (self.t_s(), &self.sensor);
        let noise = if se.noise_v_rms > 0.0 { se.noise_v_rms * self.rng.normal() } else { 0.0 };
        let v_adc = if self.faults.sensor_nan_at_s.is_some_and(|t0| t >= t0) {
            f64::NAN
        } else {
            quantize(volts_from_gap_mm(self.x[GAP] * 1e3) + noise, se.adc_min_v, se.adc_max_v, se.adc_bits)
        };
        if !v_adc.is_finite() {
            return Err(Fault::new("non-finite measurement", t, self.k));
        }
        Ok(v_adc)
    }

    /// Writes the command `u_v` (V) at t_k and integrates the plant to
    /// t_k + T. A fault found on the way (held saturation at t_k, a
    /// non-finite state or a contact at t_k + T) is reported by the next
    /// [`Self::measure`] (or [`Self::take_fault`]), since the sample at t_k
    /// did happen.
    pub fn actuate(&mut self, u_v: f64) -> Actuation {
        let (t, k, act) = (self.t_s(), self.k, &self.actuator);
        let dac = quantize(u_v.clamp(act.dac_min_v, act.dac_max_v), act.dac_min_v, act.dac_max_v, act.dac_bits);
        let (i_cmd, at_limit) = plant_input(act, self.voltage_gain, dac);
        let previous = std::mem::replace(&mut self.previous_i_cmd, i_cmd);
        let out = Actuation { dac_v: dac, i_cmd_a: i_cmd };
        self.k += 1;
        let saturated = dac <= act.dac_min_v || dac >= act.dac_max_v || at_limit;
        if let Some(why) = self.saturation.check(t, saturated) {
            self.pending_fault = Some(Fault::new(why, t, k));
            return out;
        }
        advance_delayed(
            &mut self.rk,
            &self.plant,
            t,
            &mut self.x,
            &previous,
            &i_cmd,
            self.dt_s,
            self.delay_s,
            self.n_sub,
        );
        let (t1, k1) = (t + self.dt_s, k + 1);
        if !all_finite(&self.x) {
            self.pending_fault = Some(Fault::new("non-finite plant state", t1, k1));
        } else if self.faults.contact_is_fault && t1 >= self.faults.contact_after_s {
            if self.x[GAP] <= 0.0 {
                self.pending_fault = Some(Fault::new("ball stuck to the magnet", t1, k1));
            } else if self.x[GAP] >= self.floor_m {
                self.pending_fault = Some(Fault::new("ball dropped to the floor", t1, k1));
            }
        }
        out
    }

    /// The fault found by the last [`Self::actuate`], if any (clears it).
    pub fn take_fault(&mut self) -> Option<Fault> {
        self.pending_fault.take()
    }
}

/// The controller side of paper B's loop: the reference and the controller,
/// everything that runs on the control computer. [`MaglevLoop`] and the
/// real-time runner both call [`Self::update`] and [`MaglevCommand::fill_row`],
/// so they compute the same thing from the same measurements.
#[derive(Debug, Clone)]
pub struct MaglevControl {
    controller: MaglevController,
    reference: Reference,
    /// The plant's true one-step sensitivity, logged beside J (the
    /// controller never reads it).
    sensitivity: std::sync::Arc<SensitivityTable>,
}

/// What the controller side computed at one sample.
#[derive(Debug, Clone)]
pub struct MaglevCommand {
    /// The reference r(t_k) (mm).
    pub r_mm: f64,
    /// The command U (V), finite.
    pub u_v: f64,
    /// The controller's diagnostics.
    pub diagnostics: SelfTuningPidDiagnostics<f64>,
    sensitivity: std::sync::Arc<SensitivityTable>,
}

impl MaglevControl {
    /// The controller side of scenario `s` with `controller`, at t = 0.
    pub fn new(s: &MaglevScenario, controller: MaglevController) -> Self {
        Self { controller, reference: Reference::of(s), sensitivity: SensitivityTable::of(s) }
    }

    /// The controller.
    pub fn controller(&self) -> &MaglevController {
        &self.controller
    }

    /// Sample k at t_k: the reference and the command from the ADC voltage
    /// `v_adc`; a non-finite command is a fault (it never reaches the DAC).
    #[inline]
    pub fn update(&mut self, t_s: f64, k: usize, v_adc: f64) -> Result<MaglevCommand, Fault> {
        let r_mm = self.reference.at(t_s);
        let (u_v, d) = self.controller.update(r_mm, v_adc);
        if !u_v.is_finite() {
            return Err(Fault::new("non-finite controller output", t_s, k));
        }
        Ok(MaglevCommand { r_mm, u_v, diagnostics: *d, sensitivity: self.sensitivity.clone() })
    }
}

impl MaglevCommand {
    /// Trace row k ([`COLUMNS`] order) from this command, the true gap and
    /// coil current at t_k and the DAC voltage the actuator wrote.
    #[inline]
    pub fn fill_row(&self, gap_mm: f64, current_a: f64, dac_v: f64, row: &mut [f64]) {
        let (d, r) = (&self.diagnostics, self.r_mm);
        let g = d.gains;
        row.copy_from_slice(&[
            r,
            gap_mm,
            d.measurement,
            d.measurement_filtered,
            current_a,
            dac_v,
            g.kp,
            g.ki,
            g.kd,
            d.jacobian,
            d.identifier_error,
            self.sensitivity.at(gap_mm),
        ]);
    }
}

/// Paper B's closed loop: the rig and the controller side.
#[derive(Debug, Clone)]
pub struct MaglevLoop {
    rig: MaglevRig,
    control: MaglevControl,
    samples: usize,
}

impl MaglevLoop {
    /// The loop of scenario `s` with `controller`, at t = 0.
    pub fn new(s: &MaglevScenario, controller: MaglevController) -> Self {
        Self { rig: MaglevRig::new(s), control: MaglevControl::new(s, controller), samples: s.sim.samples() }
    }

    /// The rig.
    pub fn rig(&self) -> &MaglevRig {
        &self.rig
    }

    /// The controller.
    pub fn controller(&self) -> &MaglevController {
        self.control.controller()
    }
}

impl SampledLoop for MaglevLoop {
    fn columns(&self) -> &'static [(&'static str, &'static str)] {
        &COLUMNS
    }

    fn samples(&self) -> usize {
        self.samples
    }

    fn t_s(&self) -> f64 {
        self.rig.t_s()
    }

    #[inline]
    fn step(&mut self, row: &mut [f64]) -> Result<(), Fault> {
        let (t, k) = (self.rig.t_s(), self.rig.sample());
        let (gap_mm, current_a) = (self.rig.state()[GAP] * 1e3, self.rig.state()[CURRENT]);
        let v_adc = self.rig.measure()?;
        let c = self.control.update(t, k, v_adc)?;
        let a = self.rig.actuate(c.u_v);
        c.fill_row(gap_mm, current_a, a.dac_v, row);
        Ok(())
    }

    fn finish(&mut self) -> Option<Fault> {
        self.rig.take_fault()
    }
}

/// Number of samples of a run.
pub fn samples(s: &MaglevScenario) -> usize {
    s.sim.samples()
}

/// Runs the scenario with `controller` and returns its trace.
pub fn simulate(s: &MaglevScenario, controller: MaglevController) -> Trace {
    neuroctl_sim::sampled::simulate(&mut MaglevLoop::new(s, controller))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::{maglev_metrics, MaglevMetrics};
    use neuroctl_sim::system::Scenario;
    use neuroctl_sim::trace::Status;

    fn sine_scenario(extra: &str) -> MaglevScenario {
        let text = format!(
            "[meta]\nname = \"t\"\nsystem = \"maglev\"\ncontroller = \"pid\"\n[sim]\nduration_s = 2.0\n\
             [plant]\ninitial_gap_mm = 4.0\n[reference.sine]\nfreq_hz = 1.0\nlead_s = 0.5\n[metrics]\nsettle_s = 0.5\n{extra}"
        );
        Scenario::parse(&crate::OWN, "test", &text, &[]).unwrap().downcast::<MaglevScenario>().unwrap().clone()
    }

    #[test]
    fn constant_equilibrium_voltage_cannot_hold_a_displaced_ball() {
        // Open loop at the equilibrium current is an unstable equilibrium: a
        // ball 1 µm below it has less force than weight and falls to the floor.
        let mut s = sine_scenario("");
        s.sensor.noise_v_rms = 0.0;
        s.reference = MaglevReference::Sine(SineConfig { amplitude_mm: 0.0, ..Default::default() });
        s.plant.initial_gap_mm = 4.001;
        let i0 = Maglev::new(s.plant.params()).equilibrium_current(4e-3);
        s.plant.initial_current_a = Some(i0);
        s.controller.constant.dac_v = i0 / s.actuator.amp_gain_a_per_v;
        let c = MaglevController::by_name(&s, "constant").unwrap();
        let tr = simulate(&s, c);
        let gap = tr.get("gap").unwrap();
        // It falls to the floor (more gap than equilibrium: less force).
        assert_eq!(*gap.last().unwrap(), 8.0);
        assert_eq!(tr.status, Status::Ok);
    }

    #[test]
    fn pid_holds_4mm_and_the_trace_has_every_column() {
        let s = sine_scenario("");
        let tr = simulate(&s, MaglevController::by_name(&s, "pid").unwrap());
        assert_eq!(tr.status, Status::Ok);
        assert_eq!(tr.len(), samples(&s));
        assert_eq!(tr.signals.len(), COLUMNS.len() + 1);
        assert!(tr.get("gap_measured").is_some() && tr.get("sensitivity_true").is_some());
        let gap = tr.get("gap").unwrap();
        let r = tr.get("ref_gap").unwrap();
        let worst = gap.iter().zip(r).skip(1000).map(|(g, r)| (g - r).abs()).fold(0.0, f64::max);
        assert!(worst < 0.1, "worst tracking error {worst} mm");
    }

    #[test]
    fn the_true_sensitivity_column_is_the_loop_models_at_the_true_gap() {
        let s = sine_scenario("");
        let tr = simulate(&s, MaglevController::by_name(&s, "pid").unwrap());
        let (gap, sens) = (tr.get("gap").unwrap(), tr.get("sensitivity_true").unwrap());
        let m = s.loop_model();
        // Linear interpolation on a 0.05 mm grid of a smooth curve.
        const INTERPOLATION_TOLERANCE: f64 = 1e-3;
        for k in (0..tr.len()).step_by(250) {
            let want = m.one_step_sensitivity(gap[k]);
            assert!((sens[k] / want - 1.0).abs() < INTERPOLATION_TOLERANCE, "{} mm: {} vs {want}", gap[k], sens[k]);
        }
        // The measured gap is eq. (42) of the ADC voltage: the true gap plus noise.
        let meas = tr.get("gap_measured").unwrap();
        let rms = (gap.iter().zip(meas).map(|(g, m)| (g - m).powi(2)).sum::<f64>() / gap.len() as f64).sqrt();
        let expected =
            s.sensor.noise_v_rms * neuroctl_core::plants::maglev::gap_slope_mm_per_volt(volts_from_gap_mm(4.0));
        assert!((rms / expected - 1.0).abs() < 0.1, "{rms} mm rms vs {expected}");
    }

    #[test]
    fn the_gain_laws_drive_has_the_documented_signs_on_a_held_level() {
        // Over a held level: ⟨e·x_p⟩ > 0 and ⟨e·x_i⟩ = ⟨e²⟩ > 0 (so with J > 0
        // k_p and k_i only rise), ⟨e·x_d⟩ < 0 (k_d only falls).
        let ov: Vec<(String, String)> = crate::SYSTEM.quick_set("maglev-positioning");
        let sc = crate::OWN.load("maglev-positioning", &ov).unwrap();
        let s = sc.downcast::<MaglevScenario>().unwrap();
        let tr = simulate(s, MaglevController::by_name(s, "rbf-pid").unwrap());
        let MaglevMetrics::Positioning { levels } = maglev_metrics(s, &tr, true) else { panic!() };
        let held: Vec<_> = levels.iter().filter(|l| l.status == "ok" && l.gap_mm >= 4.0).collect();
        assert!(!held.is_empty(), "{levels:?}");
        for l in held {
            let m = l.mechanism.unwrap();
            assert!(m.mean_e_xp_mm2 > 0.0 && m.mean_e_xi_mm2 > 0.0 && m.mean_e_xd_mm2 < 0.0, "{} mm: {m:?}", l.gap_mm);
            assert!(m.jacobian_mean_mm_per_v > 0.0, "{} mm: {m:?}", l.gap_mm);
            // The ratio is a reported quantity, not a target: today it is
            // about 10² (≈ 90 at 4 mm, ≈ 400 at 7 mm, docs/paper-b-maglev.md).
            assert!(m.jacobian_ratio.is_finite() && m.jacobian_ratio > 0.0, "{m:?}");
        }
    }

    #[test]
    fn the_robust_range_baseline_holds_the_levels_the_fastest_design_loses() {
        // The purpose of robust-range: stable over 1–7 mm. Its fixed gains hold
        // 2 … 7 mm (20/20 seeds in the study, 1 mm in 15/20), where the
        // fastest-at-nominal gains lose 2 mm (0/20).
        let run = |method: &str| {
            let ov = vec![("controller.design.method".to_string(), method.to_string())];
            let sc = crate::OWN.load("maglev-positioning", &ov).unwrap();
            let s = sc.downcast::<MaglevScenario>().unwrap();
            let tr = simulate(s, MaglevController::by_name(s, "pid").unwrap());
            let MaglevMetrics::Positioning { levels } = maglev_metrics(s, &tr, false) else { panic!() };
            levels
        };
        let robust = run("robust-range");
        assert!(robust.iter().filter(|l| l.gap_mm >= 2.0).all(|l| l.status == "ok"), "{robust:?}");
        let fastest = run("fastest-at-nominal");
        assert_eq!(fastest.iter().find(|l| l.gap_mm == 2.0).unwrap().status, "failed");
    }

    #[test]
    fn same_seed_gives_identical_traces_and_another_seed_differs() {
        let s = sine_scenario("");
        let a = simulate(&s, MaglevController::by_name(&s, "rbf-pid").unwrap());
        let b = simulate(&s, MaglevController::by_name(&s, "rbf-pid").unwrap());
        assert_eq!(a, b);
        let mut s2 = s.clone();
        s2.sim.seed += 1;
        let c = simulate(&s2, MaglevController::by_name(&s2, "rbf-pid").unwrap());
        assert_ne!(a.get("gap"), c.get("gap"));
    }

    /// The code nearest to `v` on an n-bit converter over [lo, hi], computed
    /// here from the converter's definition (docs/conventions.md).
    fn nearest_code(v: f64, lo: f64, hi: f64, bits: u32) -> f64 {
        let step = (hi - lo) / ((1u64 << bits) - 1) as f64;
        lo + ((v.clamp(lo, hi) - lo) / step).round() * step
    }

    /// |code − round(code)|: how far `v` is from the grid, in steps.
    fn off_grid(v: f64, lo: f64, hi: f64, bits: u32) -> f64 {
        let code = (v - lo) / ((hi - lo) / ((1u64 << bits) - 1) as f64);
        (code - code.round()).abs()
    }

    /// A: RK4 on the coil's first-order lag, 200 sub-steps of T (h/τ_c ≈ 0.03).
    const COIL_TOLERANCE_A: f64 = 1e-8;

    #[test]
    fn a_command_impulse_reaches_the_coil_exactly_tau_after_the_sample() {
        // With the inverse-square law L is constant and the coil equation,
        // off the rail, is L dI/dt = (K_amp + R)(I_cmd − I): a first-order lag
        // τ_c = L/(K_amp + R) that sees only the command. Over a sample with
        // the previous command p acting on [t_k, t_k + τ) and the new one c
        // on [t_k + τ, t_k + T):
        //   I(t_k + τ) = p + (I(t_k) − p) e^{−τ/τ_c},
        //   I(t_k + T) = c + (I(t_k + τ) − c) e^{−(T − τ)/τ_c}.
        for tau in [0.0, 3.7e-4, 8e-4] {
            let mut s = sine_scenario("");
            s.sim.computation_delay_s = tau;
            s.sim.n_sub = 200;
            s.plant.initial_gap_mm = s.plant.floor_mm;
            s.plant.initial_current_a = Some(1.0);
            let act = s.actuator.clone();
            s.controller.bias_v = 1.0 / act.amp_gain_a_per_v;
            let p = s.plant.params();
            let tau_c = p.coil_inductance_h / (p.amp_gain_v_per_a + p.coil_resistance_ohm);
            let dac = |v: f64| nearest_code(v, act.dac_min_v, act.dac_max_v, act.dac_bits);
            let mut rig = MaglevRig::new(&s);
            // Before the first command the DAC holds the bias.
            let mut previous = act.amp_gain_a_per_v * dac(s.controller.bias_v);
            let step_v = (act.dac_max_v - act.dac_min_v) / ((1u64 << act.dac_bits) - 1) as f64;
            let bias = s.controller.bias_v;
            // The bias, a 50 mV impulse (0.4 of a code off the grid), the bias, a −30 mV step.
            for u in [bias, bias + 0.05 + 0.4 * step_v, bias, bias - 0.03, bias - 0.03] {
                let i0 = rig.state()[CURRENT];
                let a = rig.actuate(u);
                assert!(rig.take_fault().is_none());
                let c = act.amp_gain_a_per_v * dac(u);
                assert_eq!(a.i_cmd_a, c, "the command on the DAC grid");
                // Off the rail throughout (the closed form needs it).
                for (cmd, i) in [(previous, i0), (c, i0), (c, previous)] {
                    assert!(p.amp_gain_v_per_a * (cmd - i).abs() + p.coil_resistance_ohm * cmd < p.rail_v);
                }
                let mid = previous + (i0 - previous) * (-tau / tau_c).exp();
                let want = c + (mid - c) * (-(s.sim.dt_s - tau) / tau_c).exp();
                let got = rig.state()[CURRENT];
                assert!((got - want).abs() < COIL_TOLERANCE_A, "τ = {tau}: I = {got} vs {want} A");
                previous = c;
            }
        }
    }

    #[test]
    fn the_adc_reads_and_the_dac_writes_the_nearest_code_of_their_grids() {
        let mut s = sine_scenario("");
        s.sensor.noise_v_rms = 0.0;
        let (se, act) = (s.sensor.clone(), s.actuator.clone());
        for k in 0..=28 {
            let gap = 0.5 + 0.25 * k as f64;
            s.plant.initial_gap_mm = gap;
            let mut rig = MaglevRig::new(&s);
            let v = rig.measure().unwrap();
            let exact = volts_from_gap_mm(gap);
            assert!(off_grid(v, se.adc_min_v, se.adc_max_v, se.adc_bits) < 1e-9, "{gap} mm: {v} V is not a code");
            assert!((v - nearest_code(exact, se.adc_min_v, se.adc_max_v, se.adc_bits)).abs() < 1e-12, "{gap} mm");
        }
        let mut rig = MaglevRig::new(&s);
        let step = (act.dac_max_v - act.dac_min_v) / ((1u64 << act.dac_bits) - 1) as f64;
        for u in [-1.0, 0.0, 0.3 * step, 0.6 * step, 1.234_567, 5.0 + 0.49 * step, 9.999_9, 10.0, 12.0] {
            let a = rig.actuate(u);
            let want = nearest_code(u, act.dac_min_v, act.dac_max_v, act.dac_bits);
            assert!(off_grid(a.dac_v, act.dac_min_v, act.dac_max_v, act.dac_bits) < 1e-9, "{u} V → {}", a.dac_v);
            assert!((a.dac_v - want).abs() < 1e-12, "{u} V → {} vs {want}", a.dac_v);
            assert_eq!(a.i_cmd_a, (act.amp_gain_a_per_v * a.dac_v).clamp(0.0, act.current_max_a));
        }
    }

    /// Relative: the rms of n = 20 000 normal draws has a relative standard
    /// error of 1/sqrt(2n) = 0.5 %; 2.5 % is five of them (the 16-bit ADC
    /// adds step²/12, 0.03 % of the variance at 1 mV).
    const NOISE_RMS_TOLERANCE: f64 = 0.025;

    #[test]
    fn the_sensor_noise_has_the_configured_rms_over_a_fixed_seed() {
        let n = 20_000;
        for sigma in [crate::scenario::DEFAULT_NOISE_V_RMS, 5e-3] {
            let mut s = sine_scenario("");
            s.sensor.noise_v_rms = sigma;
            s.plant.initial_gap_mm = 4.0;
            let mut rig = MaglevRig::new(&s);
            let exact = volts_from_gap_mm(4.0);
            let d: Vec<f64> = (0..n).map(|_| rig.measure().unwrap() - exact).collect();
            let mean = d.iter().sum::<f64>() / n as f64;
            let rms = (d.iter().map(|x| x * x).sum::<f64>() / n as f64).sqrt();
            assert!((rms / sigma - 1.0).abs() < NOISE_RMS_TOLERANCE, "σ = {sigma}: rms {rms}");
            // Zero mean: within five standard errors σ/sqrt(n).
            assert!(mean.abs() < 5.0 * sigma / (n as f64).sqrt(), "σ = {sigma}: mean {mean}");
            // Gaussian: 68.3 % within ±σ (binomial standard error 0.33 %).
            let inside = d.iter().filter(|x| x.abs() <= sigma).count() as f64 / n as f64;
            assert!((inside - 0.6827).abs() < 0.017, "σ = {sigma}: {inside} within ±σ");
        }
    }

    /// Relative: the table against the loop model at a grid point, where the
    /// interpolation weight is 0 or 1 to rounding.
    const GRID_TOLERANCE: f64 = 1e-9;
    /// Relative: a chord of the table against the straight line between its
    /// two grid values (only rounding separates them).
    const CHORD_TOLERANCE: f64 = 1e-9;

    #[test]
    fn the_sensitivity_table_interpolates_the_loop_model_over_the_whole_span_and_clamps_outside_it() {
        // The default span 0.2–8 mm, and 2–8 mm (a larger y_min: the table
        // spans floor − y_min, not floor / y_min).
        for y_min_mm in [None, Some(2.0)] {
            let mut s = sine_scenario("");
            if let Some(y) = y_min_mm {
                s.plant.y_min_mm = y;
            }
            sensitivity_table_follows_the_loop_model(&s);
        }
    }

    fn sensitivity_table_follows_the_loop_model(s: &MaglevScenario) {
        let (t, m) = (SensitivityTable::of(s), s.loop_model());
        let (lo, hi) = (s.plant.y_min_mm, s.plant.floor_mm);
        let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
        // Every grid point from y_min to the floor, the floor itself included.
        let n = ((hi - lo) / SENSITIVITY_GRID_MM).round() as usize;
        assert!(n > 100, "{n} grid intervals");
        for i in 0..=n {
            let g = (lo + i as f64 * SENSITIVITY_GRID_MM).min(hi);
            let want = m.one_step_sensitivity(g);
            assert!(want.is_finite() && want != 0.0, "{g} mm: {want}");
            assert!(rel(t.at(g), want) < GRID_TOLERANCE, "{g} mm: {} vs {want}", t.at(g));
        }
        // Between grid points: linear, a quarter and three quarters of the way
        // along the chord (a step function, or a wrong weight, is off it).
        for i in 0..n {
            let (g0, g1) = (lo + i as f64 * SENSITIVITY_GRID_MM, (lo + (i + 1) as f64 * SENSITIVITY_GRID_MM).min(hi));
            let (v0, v1) = (m.one_step_sensitivity(g0), m.one_step_sensitivity(g1));
            assert!(rel(v1, v0) > 1e3 * CHORD_TOLERANCE, "{g0} mm: the curve is not flat");
            for w in [0.25, 0.75] {
                let g = g0 + w * (g1 - g0);
                let chord = v0 + w * (v1 - v0);
                assert!(rel(t.at(g), chord) < CHORD_TOLERANCE, "{g} mm: {} vs the chord's {chord}", t.at(g));
            }
        }
        // Outside the span: the end values.
        assert_eq!(t.at(lo - 0.15), t.at(lo));
        assert_eq!(t.at(lo - 5.0), t.at(lo));
        assert_eq!(t.at(hi + 0.03), t.at(hi));
        assert_eq!(t.at(hi + 2.0), t.at(hi));
    }

    #[test]
    fn the_sensitivity_memo_keeps_one_table_per_loop_model_and_forgets_them_when_cleared() {
        // (The only other caller of `clear_cache` is the process benchmark,
        // not a test: nothing else empties the memo while this runs.)
        let a = sine_scenario("");
        let mut b = a.clone();
        b.sim.computation_delay_s = 3e-4;
        assert_ne!(a.loop_model(), b.loop_model());
        let (ta, tb) = (SensitivityTable::of(&a), SensitivityTable::of(&b));
        // Each model gets its own table, the one of its own loop.
        assert!(!std::sync::Arc::ptr_eq(&ta, &tb));
        for (t, sc) in [(&ta, &a), (&tb, &b)] {
            let want = sc.loop_model().one_step_sensitivity(4.0);
            assert!((t.at(4.0) / want - 1.0).abs() < GRID_TOLERANCE, "{} vs {want}", t.at(4.0));
        }
        assert_ne!(ta.at(4.0), tb.at(4.0), "the delay changes the one-step sensitivity");
        // Asking again (after another model) gives the memoized table.
        assert!(std::sync::Arc::ptr_eq(&SensitivityTable::of(&a), &ta));
        assert!(std::sync::Arc::ptr_eq(&SensitivityTable::of(&b), &tb));
        // Cleared, the memo computes a new (equal) table.
        SensitivityTable::clear_cache();
        let again = SensitivityTable::of(&a);
        assert!(!std::sync::Arc::ptr_eq(&again, &ta));
        assert_eq!(*again, *ta);
    }

    #[test]
    fn the_rig_counts_its_samples_and_its_clock_is_k_times_the_period() {
        let mut s = sine_scenario("");
        s.sim.dt_s = 2e-3;
        let mut rig = MaglevRig::new(&s);
        for k in 0..5 {
            assert_eq!(rig.sample(), k);
            assert_eq!(rig.t_s(), k as f64 * 2e-3);
            rig.measure().unwrap();
            rig.actuate(s.controller.bias_v);
        }
        assert_eq!(rig.sample(), 5);
    }

    #[test]
    fn the_sensor_noise_adds_sigma_times_the_seeds_normal_draws_one_per_sample() {
        // Noise is additive on the sensor voltage: sample k reads the ADC code
        // nearest to V(Y) + σ n_k, n_k the k-th standard normal of the seed's
        // stream (so a seed reproduces a run, and −σ n_k is another run).
        let mut s = sine_scenario("");
        let sigma = 5e-3;
        s.sensor.noise_v_rms = sigma;
        s.plant.initial_gap_mm = s.plant.floor_mm;
        s.plant.initial_current_a = Some(0.0);
        let se = s.sensor.clone();
        let mut rig = MaglevRig::new(&s);
        let mut rng = Rng::new(s.sim.seed);
        let exact = volts_from_gap_mm(s.plant.floor_mm);
        let mut differs = 0;
        for _ in 0..200 {
            let n = rng.normal();
            let got = rig.measure().unwrap();
            let want = nearest_code(exact + sigma * n, se.adc_min_v, se.adc_max_v, se.adc_bits);
            assert!((got - want).abs() < 1e-12, "{got} V vs {want} V (n = {n})");
            if (got - nearest_code(exact - sigma * n, se.adc_min_v, se.adc_max_v, se.adc_bits)).abs() > 1e-12 {
                differs += 1;
            }
            // The ball rests on the floor: the voltage stays the same.
            rig.actuate(0.0);
            assert_eq!(rig.state()[GAP] * 1e3, s.plant.floor_mm);
        }
        assert!(differs > 150, "the sign of the draw shows in {differs} of 200 samples");
    }

    /// The fault `rig`'s next sample reports.
    fn next_fault(rig: &mut MaglevRig) -> Option<Fault> {
        rig.measure().err()
    }

    #[test]
    fn a_contact_is_a_fault_from_contact_after_s_on_reported_at_the_end_of_its_step() {
        // The ball resting on the floor (no current), and held at the magnet
        // (full current from 0 mm): a contact fault is found at t_k + T, the
        // end of the step that ends in contact, once t_k + T ≥ contact_after_s.
        for (gap, u, reason) in [(8.0, 0.0, "ball dropped to the floor"), (0.0, 10.0, "ball stuck to the magnet")] {
            let mut s = sine_scenario("");
            s.plant.initial_gap_mm = gap;
            s.plant.initial_current_a = Some(if gap == 0.0 { 10.0 } else { 0.0 });
            s.faults.contact_is_fault = true;
            s.faults.contact_after_s = 3.5e-3;
            let mut rig = MaglevRig::new(&s);
            // Steps ending at 1, 2, 3 ms: before contact_after_s.
            for _ in 0..3 {
                rig.measure().unwrap();
                rig.actuate(u);
                assert_eq!(rig.state()[GAP] * 1e3, gap);
            }
            // The step from 3 to 4 ms ends in contact after 3.5 ms.
            rig.measure().unwrap();
            rig.actuate(u);
            let f = next_fault(&mut rig).expect("a contact fault");
            assert_eq!(f.reason, reason);
            assert!((f.t_s - 4e-3).abs() < 1e-15 && f.sample == 4, "{f:?}");
            // Reported once.
            assert!(rig.take_fault().is_none());
            // Not a fault when contacts are physical events (positioning).
            s.faults.contact_is_fault = false;
            let mut rig = MaglevRig::new(&s);
            for _ in 0..10 {
                rig.measure().unwrap();
                rig.actuate(u);
            }
            assert!(rig.take_fault().is_none());
        }
    }

    #[test]
    fn a_fault_found_by_the_last_step_ends_the_run_with_it() {
        let mut s = sine_scenario("");
        s.sim.duration_s = 0.01;
        s.plant.initial_gap_mm = s.plant.floor_mm;
        s.plant.initial_current_a = Some(0.0);
        s.controller.constant.dac_v = 0.0;
        s.faults.contact_is_fault = true;
        // Only the step that ends the run (at 10 ms) ends after it.
        s.faults.contact_after_s = 0.0095;
        let tr = simulate(&s, MaglevController::by_name(&s, "constant").unwrap());
        assert_eq!(tr.len(), 10, "every sample ran");
        // Row k is taken at t_k = k T.
        let t = tr.time();
        assert!((0..10).all(|k| t[k] == k as f64 * s.sim.dt_s), "{t:?}");
        match &tr.status {
            Status::Fault { reason, t_s, sample } => {
                assert_eq!(reason, "ball dropped to the floor");
                assert!((t_s - 0.01).abs() < 1e-15 && *sample == 10, "{:?}", tr.status);
            }
            st => panic!("{st:?}"),
        }
    }

    #[test]
    fn a_nan_sensor_faults_from_its_time_on() {
        let mut s = sine_scenario("");
        s.faults.sensor_nan_at_s = Some(2.5e-3);
        let mut rig = MaglevRig::new(&s);
        for _ in 0..3 {
            assert!(rig.measure().unwrap().is_finite());
            rig.actuate(s.controller.bias_v);
        }
        let f = rig.measure().unwrap_err();
        assert_eq!(f.reason, "non-finite measurement");
        assert!((f.t_s - 3e-3).abs() < 1e-15 && f.sample == 3, "{f:?}");
    }

    #[test]
    fn the_saturation_watch_sees_the_dac_at_either_end_and_the_current_at_its_limit() {
        // A 5 A current limit (below σ·10 V = 11 A), so the current saturates
        // with the DAC inside its span. Held for longer than 5 ms (the watch
        // starts at the first saturated sample, t = 0) is a fault, found at the
        // first sample more than 5 ms after it, 6 ms.
        let mut s = sine_scenario("");
        s.actuator.current_max_a = 5.0;
        s.faults.max_saturation_s = 5e-3;
        let gain = s.actuator.amp_gain_a_per_v;
        let saturating = [(-1.0, "DAC at 0 V"), (0.0, "DAC at 0 V"), (12.0, "DAC at 10 V"), (10.0, "DAC at 10 V")];
        let at_limit = [(5.0 / gain + 0.01, "current at its limit"), (9.0, "current at its limit")];
        for (u, what) in saturating.into_iter().chain(at_limit) {
            let mut rig = MaglevRig::new(&s);
            for k in 0..6 {
                assert!(rig.measure().is_ok(), "{what} ({u} V): fault at sample {k}");
                rig.actuate(u);
            }
            rig.measure().unwrap();
            rig.actuate(u);
            let f = next_fault(&mut rig).unwrap_or_else(|| panic!("{what} ({u} V): no fault"));
            assert!(f.reason.contains("saturated"), "{f:?}");
            assert!((f.t_s - 6e-3).abs() < 1e-15 && f.sample == 6, "{what}: {f:?}");
        }
        // Inside the span and below the limit, held 20 ms: no fault.
        for u in [0.05, 3.0, 5.0 / gain - 0.01] {
            let mut rig = MaglevRig::new(&s);
            for k in 0..20 {
                assert!(rig.measure().is_ok(), "{u} V: fault at sample {k}");
                rig.actuate(u);
            }
            assert!(rig.take_fault().is_none(), "{u} V");
        }
    }
}
