//! Scenario files: one TOML schema for every experiment (Drake's scenario
//! YAML). A scenario names the system in `meta.system`, then gives the
//! sections that system needs; every key has a documented default, so a
//! scenario file states only what its experiment changes, and `neuroctl
//! show` prints the fully resolved form.
//!
//! Parsing is strict: unknown keys are rejected (`deny_unknown_fields`), and
//! after parsing every value is checked (finite, in range, consistent) with
//! the key, the value and the rule in the error.
//!
//! Layout for `system = "maglev"` (paper B, SPEC §3):
//!
//! ```toml
//! [meta]        name, title, paper, reproduces, system, controller
//! [sim]         dt_s, n_sub, duration_s, seed
//! [plant]       SPEC §3.1 parameters and the initial state
//! [sensor]      noise and ADC
//! [actuator]    DAC and amplifier
//! [reference.positioning] or [reference.sine]     SPEC §3.4
//! [controller]  filters, bias; [controller.gains], [controller.tuning],
//!               [controller.identifier], [controller.constant]
//! [metrics]     settle windows and failure bounds
//! ```

use serde::{Deserialize, Serialize};

use crate::design::{design_pid, LoopModel};
use crate::error::{Invalid, ScenarioError};
use neuroctl_core::control::maglev::MaglevPidParams;
use neuroctl_core::plants::maglev::{ForceModel, MaglevParams};

/// Which system a scenario simulates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum System {
    /// Paper B's magnetic levitation ball.
    Maglev,
    /// Paper A's two-axis PMSM table.
    XyTable,
}

/// `[meta]`: what the scenario is and where it comes from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Meta {
    /// Short name, used in file names and `result.json`.
    pub name: String,
    /// One-line description.
    #[serde(default)]
    pub title: String,
    /// The paper it reproduces (citation).
    #[serde(default)]
    pub paper: String,
    /// The figures and tables it reproduces.
    #[serde(default)]
    pub reproduces: String,
    /// The system simulated.
    pub system: System,
    /// The controller run when the CLI names none.
    pub controller: String,
}

/// Per-system defaults of `[sim]`.
pub trait SimDefaults {
    /// RK4 sub-steps per sample.
    const N_SUB: u32;
    /// Simulated duration (s).
    const DURATION_S: f64;
    /// One-sample computation delay.
    const DELAY: bool;
}

/// Paper B's `[sim]` defaults: 4 sub-steps, no computation delay.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MaglevSim;
impl SimDefaults for MaglevSim {
    const N_SUB: u32 = 4;
    const DURATION_S: f64 = 10.0;
    const DELAY: bool = false;
}

/// Paper A's `[sim]` defaults: 4 sub-steps and
/// the one-sample computation delay on (the PC reads the encoder, computes,
/// then writes the DAC; SPEC §1).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct XySim;
impl SimDefaults for XySim {
    const N_SUB: u32 = 4;
    const DURATION_S: f64 = 20.0;
    const DELAY: bool = true;
}

/// `[sim]`: the sampled loop of SPEC §1.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default, bound = "")]
pub struct SimConfig<D: SimDefaults> {
    /// T, controller sample period (s). Both papers: 1 ms.
    pub dt_s: f64,
    /// RK4 sub-steps per sample (≥ 1).
    pub n_sub: u32,
    /// Simulated duration (s).
    pub duration_s: f64,
    /// Seed of the run's noise generator.
    pub seed: u64,
    /// Apply each command one sample late (computation delay).
    pub computation_delay: bool,
    #[serde(skip)]
    _system: std::marker::PhantomData<D>,
}

impl<D: SimDefaults> Default for SimConfig<D> {
    fn default() -> Self {
        Self {
            dt_s: 1e-3,
            n_sub: D::N_SUB,
            duration_s: D::DURATION_S,
            seed: 1,
            computation_delay: D::DELAY,
            _system: std::marker::PhantomData,
        }
    }
}

impl<D: SimDefaults> SimConfig<D> {
    /// The settings, without the system marker.
    pub fn settings(&self) -> SimSettings {
        SimSettings {
            dt_s: self.dt_s,
            n_sub: self.n_sub,
            duration_s: self.duration_s,
            seed: self.seed,
            computation_delay: self.computation_delay,
        }
    }

    /// Number of samples of a run.
    pub fn samples(&self) -> usize {
        (self.duration_s / self.dt_s).round() as usize
    }

    /// Checks the loop settings.
    pub fn validate(&self) -> Result<(), Invalid> {
        use crate::error::check::*;
        positive("sim.dt_s", self.dt_s)?;
        range("sim.dt_s", self.dt_s, 1e-6, 0.1)?;
        positive("sim.duration_s", self.duration_s)?;
        if self.duration_s <= self.dt_s {
            return Err(Invalid::new("sim.duration_s", self.duration_s, "must be longer than sim.dt_s"));
        }
        range("sim.duration_s", self.duration_s, 0.0, 1e5)?;
        int_range("sim.n_sub", self.n_sub as i64, 1, 10_000)
    }
}

/// The `[sim]` values of any system.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimSettings {
    /// T (s).
    pub dt_s: f64,
    /// RK4 sub-steps.
    pub n_sub: u32,
    /// Duration (s).
    pub duration_s: f64,
    /// Seed.
    pub seed: u64,
    /// Computation delay.
    pub computation_delay: bool,
}

/// The force law, as named in scenario files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ForceLaw {
    /// F = k I²/Y² (eq. 2).
    InverseSquare,
    /// F = −½ I² dL/dY with L(Y) = L∞ + L₀/(1 + Y/a), matched to k at
    /// `inductance_match_gap_mm`.
    Inductance,
}

/// `[plant]` for the maglev (SPEC §3.1 table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MaglevPlantConfig {
    /// m (kg).
    pub mass_kg: f64,
    /// k of eq. (2) (N·m²/A²).
    pub force_constant: f64,
    /// g (m/s²).
    pub gravity_m_s2: f64,
    /// Coil resistance R (Ω) *(est.)*.
    pub coil_resistance_ohm: f64,
    /// Coil inductance L (H) *(est.)*.
    pub coil_inductance_h: f64,
    /// Current-loop bandwidth (Hz) *(est.)*; sets K_amp = 2π f L − R.
    pub current_bandwidth_hz: f64,
    /// Amplifier rail (V).
    pub rail_v: f64,
    /// Floor gap (mm).
    pub floor_mm: f64,
    /// Smallest gap in the force law (mm).
    pub y_min_mm: f64,
    /// Force law.
    pub force_law: ForceLaw,
    /// For `force_law = "inductance"`: the gap where it matches k (mm).
    pub inductance_match_gap_mm: f64,
    /// Initial gap (mm).
    pub initial_gap_mm: f64,
    /// Initial coil current (A); absent: the equilibrium current at the
    /// initial gap (resolved and shown by `neuroctl show`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub initial_current_a: Option<f64>,
}

impl Default for MaglevPlantConfig {
    fn default() -> Self {
        let p = MaglevParams::<f64>::default();
        Self {
            mass_kg: p.mass_kg,
            force_constant: p.force_constant,
            gravity_m_s2: p.gravity_m_s2,
            coil_resistance_ohm: p.coil_resistance_ohm,
            coil_inductance_h: p.coil_inductance_h,
            current_bandwidth_hz: 1000.0,
            rail_v: p.rail_v,
            floor_mm: p.floor_m * 1e3,
            y_min_mm: p.y_min_m * 1e3,
            force_law: ForceLaw::InverseSquare,
            inductance_match_gap_mm: 4.0,
            initial_gap_mm: 8.0,
            initial_current_a: None,
        }
    }
}

impl MaglevPlantConfig {
    /// The core plant parameters (SI).
    pub fn params(&self) -> MaglevParams<f64> {
        let force_model = match self.force_law {
            ForceLaw::InverseSquare => ForceModel::InverseSquare,
            ForceLaw::Inductance => ForceModel::inductance_matched(
                self.force_constant,
                self.coil_inductance_h,
                self.inductance_match_gap_mm * 1e-3,
            ),
        };
        MaglevParams {
            mass_kg: self.mass_kg,
            force_constant: self.force_constant,
            gravity_m_s2: self.gravity_m_s2,
            coil_resistance_ohm: self.coil_resistance_ohm,
            coil_inductance_h: self.coil_inductance_h,
            amp_gain_v_per_a: 2.0 * std::f64::consts::PI * self.current_bandwidth_hz * self.coil_inductance_h
                - self.coil_resistance_ohm,
            rail_v: self.rail_v,
            floor_m: self.floor_mm * 1e-3,
            y_min_m: self.y_min_mm * 1e-3,
            force_model,
        }
    }
}

/// `[sensor]`: gap sensor, noise and ADC (SPEC §3.1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MaglevSensorConfig {
    /// White noise on the sensor voltage, rms (V) *(est.)*.
    pub noise_v_rms: f64,
    /// ADC resolution (bits). PCI-1716L: 16.
    pub adc_bits: u32,
    /// ADC span low end (V).
    pub adc_min_v: f64,
    /// ADC span high end (V).
    pub adc_max_v: f64,
}

impl Default for MaglevSensorConfig {
    fn default() -> Self {
        Self { noise_v_rms: 1e-3, adc_bits: 16, adc_min_v: 0.0, adc_max_v: 5.0 }
    }
}

/// `[actuator]`: DAC and current amplifier (SPEC §3.1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MaglevActuatorConfig {
    /// DAC resolution (bits). PCI-1727U: 14.
    pub dac_bits: u32,
    /// DAC span low end (V).
    pub dac_min_v: f64,
    /// DAC span high end (V).
    pub dac_max_v: f64,
    /// σ, amplifier transconductance I_cmd = σ U (A/V), eq. (8).
    pub amp_gain_a_per_v: f64,
    /// Amplifier current limit (A).
    pub current_max_a: f64,
}

impl Default for MaglevActuatorConfig {
    fn default() -> Self {
        Self { dac_bits: 14, dac_min_v: 0.0, dac_max_v: 10.0, amp_gain_a_per_v: 1.1, current_max_a: 11.0 }
    }
}

/// `[reference.positioning]`: rise, staircase, descent (SPEC §3.4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PositioningConfig {
    /// Where the reference starts (mm): the floor.
    pub start_mm: f64,
    /// Time at the start before the rise (s).
    pub initial_hold_s: f64,
    /// The levels (mm), in order.
    pub levels_mm: Vec<f64>,
    /// Ramp time between levels (s) *(est.)*.
    pub ramp_s: f64,
    /// Hold time at each level (s) *(est.)*.
    pub hold_s: f64,
    /// Final descent to `start_mm` (s).
    pub descent_s: f64,
}

impl Default for PositioningConfig {
    fn default() -> Self {
        Self {
            start_mm: 8.0,
            initial_hold_s: 0.5,
            levels_mm: vec![7.0, 6.0, 5.0, 4.0, 3.0, 2.0, 1.0],
            ramp_s: 0.5,
            hold_s: 4.0,
            descent_s: 2.0,
        }
    }
}

/// `[reference.sine]`: r = offset + amplitude sin(2π f (t − lead)) (SPEC §3.4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SineConfig {
    /// Levitation gap (mm).
    pub offset_mm: f64,
    /// Amplitude (mm).
    pub amplitude_mm: f64,
    /// Frequency (Hz).
    pub freq_hz: f64,
    /// Time holding `offset_mm` before the sine starts (s).
    pub lead_s: f64,
}

impl Default for SineConfig {
    fn default() -> Self {
        Self { offset_mm: 4.0, amplitude_mm: 0.05, freq_hz: 1.0, lead_s: 1.0 }
    }
}

/// `[reference]`: exactly one of the reference kinds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub enum MaglevReference {
    /// Positioning staircase.
    Positioning(PositioningConfig),
    /// Sine tracking.
    Sine(SineConfig),
}

/// `[controller.gains]`: the fixed (`pid`) and initial (`rbf-pid`) gains.
/// Default: the pole-placement design of [`crate::design`] at 4 mm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GainsConfig {
    /// k_p (V/mm).
    pub kp: f64,
    /// k_i per sample (V/mm).
    pub ki: f64,
    /// k_d per sample (V/mm).
    pub kd: f64,
}

/// `[controller.tuning]`: the RBF gain-adaptation rates (SPEC §3.2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TuningConfig {
    /// η_P.
    pub eta_p: f64,
    /// η_I.
    pub eta_i: f64,
    /// η_D.
    pub eta_d: f64,
}

/// `[controller.identifier]`: the RBF 2-3-1 identifier (paper B Table 1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IdentifierConfig {
    /// μ.
    pub learning_rate: f64,
    /// ρ (the paper's ζ in eq. 21).
    pub momentum: f64,
    /// η_min.
    pub min_width: f64,
    /// Initial centres `[ũ (V), ỹ (mm)]` per neuron.
    pub centres: [[f64; 2]; 3],
    /// Initial widths.
    pub widths: [f64; 3],
    /// Initial weights.
    pub weights: [f64; 3],
}

impl Default for IdentifierConfig {
    fn default() -> Self {
        let p = MaglevPidParams::<f64>::default_identifier();
        Self {
            learning_rate: p.learning_rate,
            momentum: p.momentum,
            min_width: p.min_width,
            centres: p.initial.centres,
            widths: p.initial.widths,
            weights: p.initial.weights,
        }
    }
}

/// `[controller.constant]`: open-loop DAC voltage.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ConstantConfig {
    /// The DAC voltage (V); default the bias U₀.
    pub dac_v: f64,
}

/// `[controller]`: everything the maglev controllers need.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MaglevControllerConfig {
    /// Cutoff of the PID-output filter (Hz) *(est.)*.
    pub output_filter_hz: f64,
    /// Cutoff of the measurement filter (Hz) *(est.)*.
    pub measurement_filter_hz: f64,
    /// Pre-warp the filters.
    pub prewarp: bool,
    /// U₀ (V): I₀ at the nominal gap over σ, eq. (10).
    pub bias_v: f64,
    /// Schedule the bias on the setpoint (U₀ ∝ r).
    pub bias_scheduled: bool,
    /// The gain design's nominal gap (mm), for the record.
    pub design_gap_mm: f64,
    /// Fixed / initial gains.
    pub gains: GainsConfig,
    /// Adaptation rates (rbf-pid).
    pub tuning: TuningConfig,
    /// Identifier (rbf-pid).
    pub identifier: IdentifierConfig,
    /// Open loop.
    pub constant: ConstantConfig,
}

/// The nominal-gap design point.
pub const NOMINAL_GAP_MM: f64 = 4.0;

impl Default for MaglevControllerConfig {
    fn default() -> Self {
        Self::nominal(1e-3)
    }
}

impl Default for GainsConfig {
    fn default() -> Self {
        MaglevControllerConfig::default().gains
    }
}

impl Default for ConstantConfig {
    fn default() -> Self {
        MaglevControllerConfig::default().constant
    }
}

/// Relative adaptation rate c of the default tuning: η_X = c · k_X(0), so
/// that one sample changes a gain by `ΔK_X / K_X = c · e · J · x_X` (mm²/V).
///
/// SPEC §3.2 leaves η_P, η_I, η_D open "so that the adaptation visibly
/// acts". With c = 1 a positioning run raises k_i by 28 % over the 7 → 3 mm
/// levels (at lift-off) and moves k_p, k_d by ~2 %, visibly in the
/// gain plots (Fig. 13/20); c = 0.1 keeps the gains within 4 %; c = 10
/// quadruples k_i before 3 mm and loses the 3 mm level. The README's tables use c = 1.
pub const RELATIVE_TUNING_RATE: f64 = 1.0;

impl Default for TuningConfig {
    fn default() -> Self {
        MaglevControllerConfig::default().tuning
    }
}

impl MaglevControllerConfig {
    /// The defaults for the given nominal plant and loop: filters 200 Hz /
    /// 300 Hz, bias U₀ = I₀(4 mm)/σ, gains from [`design_pid`] on the
    /// *default* plant (SPEC table), never on a varied one.
    pub fn nominal(dt_s: f64) -> Self {
        // The design scans 251 pole ratios; memoize it per sample period.
        static CACHE: std::sync::Mutex<Vec<(u64, MaglevControllerConfig)>> = std::sync::Mutex::new(Vec::new());
        let key = dt_s.to_bits();
        if let Some((_, c)) = CACHE.lock().expect("cache lock").iter().find(|(k, _)| *k == key) {
            return c.clone();
        }
        let c = Self::design(dt_s);
        CACHE.lock().expect("cache lock").push((key, c.clone()));
        c
    }

    fn design(dt_s: f64) -> Self {
        let plant = MaglevPlantConfig::default().params();
        let act = MaglevActuatorConfig::default();
        let model = LoopModel {
            plant,
            amp_gain_a_per_v: act.amp_gain_a_per_v,
            dt_s,
            output_filter_hz: 200.0,
            measurement_filter_hz: 300.0,
            prewarp: false,
        };
        let d = design_pid(&model, NOMINAL_GAP_MM);
        let i0 = neuroctl_core::plants::maglev::Maglev::new(plant).equilibrium_current(NOMINAL_GAP_MM * 1e-3);
        let bias_v = i0 / act.amp_gain_a_per_v;
        Self {
            output_filter_hz: model.output_filter_hz,
            measurement_filter_hz: model.measurement_filter_hz,
            prewarp: false,
            bias_v,
            bias_scheduled: false,
            design_gap_mm: NOMINAL_GAP_MM,
            gains: GainsConfig { kp: d.gains.kp, ki: d.gains.ki, kd: d.gains.kd },
            tuning: TuningConfig {
                eta_p: RELATIVE_TUNING_RATE * d.gains.kp,
                eta_i: RELATIVE_TUNING_RATE * d.gains.ki,
                eta_d: RELATIVE_TUNING_RATE * d.gains.kd,
            },
            identifier: IdentifierConfig::default(),
            constant: ConstantConfig { dac_v: bias_v },
        }
    }
}

/// `[metrics]` for the maglev (SPEC §3.4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MaglevMetricsConfig {
    /// Positioning: the settled part is the last this-many seconds of each hold.
    pub settle_window_s: f64,
    /// Sine: time after the sine starts before measuring (s).
    pub settle_s: f64,
    /// A level (or the sine) fails when |r − y| exceeds this in the window (mm).
    pub fail_bound_mm: f64,
    /// The ball counts as on the floor / at the magnet within this (mm).
    pub contact_margin_mm: f64,
}

impl Default for MaglevMetricsConfig {
    fn default() -> Self {
        Self { settle_window_s: 2.0, settle_s: 2.0, fail_bound_mm: 0.5, contact_margin_mm: 0.05 }
    }
}

/// `[faults]` for the maglev: which events end a run as a fault.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MaglevFaults {
    /// The ball at the magnet or on the floor is a fault rather than a
    /// physical event (true for the sines, false for positioning, which
    /// starts and ends on the floor and reports contacts as failed levels).
    pub contact_is_fault: bool,
    /// Contacts before this time are not faults (s).
    pub contact_after_s: f64,
    /// The DAC held at an end of its span for longer than this is a fault
    /// (s); 0 disables the check.
    pub max_saturation_s: f64,
    /// Fault injection: the sensor returns NaN from this time on (s).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sensor_nan_at_s: Option<f64>,
}

impl Default for MaglevFaults {
    fn default() -> Self {
        Self { contact_is_fault: false, contact_after_s: 0.0, max_saturation_s: 0.0, sensor_nan_at_s: None }
    }
}

/// A paper B scenario, fully resolved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaglevScenario {
    /// `[meta]`.
    pub meta: Meta,
    /// `[sim]`.
    #[serde(default)]
    pub sim: SimConfig<MaglevSim>,
    /// `[plant]`.
    #[serde(default)]
    pub plant: MaglevPlantConfig,
    /// `[sensor]`.
    #[serde(default)]
    pub sensor: MaglevSensorConfig,
    /// `[actuator]`.
    #[serde(default)]
    pub actuator: MaglevActuatorConfig,
    /// `[reference]`.
    pub reference: MaglevReference,
    /// `[controller]`; defaults from [`MaglevControllerConfig::nominal`].
    #[serde(default)]
    pub controller: MaglevControllerConfig,
    /// `[metrics]`.
    #[serde(default)]
    pub metrics: MaglevMetricsConfig,
    /// `[faults]`.
    #[serde(default)]
    pub faults: MaglevFaults,
}

/// A parsed, validated scenario.
#[derive(Debug, Clone, PartialEq)]
pub enum Scenario {
    /// Paper B.
    Maglev(MaglevScenario),
    /// Paper A.
    XyTable(crate::xy_scenario::XyScenario),
}

/// The controllers each system offers, with a line on each.
pub fn controllers(system: System) -> &'static [(&'static str, &'static str)] {
    match system {
        System::Maglev => &[
            ("rbf-pid", "RBF-NN self-tuning incremental PID (paper B, SPEC §3.2)"),
            ("pid", "same loop, fixed gains by pole placement at 4 mm (SPEC §3.3)"),
            ("constant", "fixed DAC voltage, open loop (plant validation)"),
        ],
        System::XyTable => &[
            ("rrnn-smc", "robust RNN sliding-mode control, U = Ŵ_RNN + Ĥ + K_s S (paper A, SPEC §2.2)"),
            ("rnn", "the paper's RNN baseline, U = Ŵ_RNN + K_s S (SPEC §2.3)"),
            ("smc-pid", "K_s S alone: PID with K_p = 2λK_s, K_i = λ²K_s, K_d = K_s (SPEC §2.3)"),
        ],
    }
}

enum Deser {
    Toml(toml::de::Error),
    Invalid(Invalid),
}

#[derive(Deserialize)]
struct Peek {
    meta: PeekMeta,
}
#[derive(Deserialize)]
struct PeekMeta {
    system: System,
}

impl Scenario {
    /// Parses TOML text, applies `--set` overrides, resolves defaults and
    /// validates. `origin` names the file in errors.
    pub fn parse(origin: &str, text: &str, overrides: &[(String, String)]) -> Result<Self, ScenarioError> {
        let toml_err = |e: toml::de::Error| ScenarioError::Toml { origin: origin.into(), message: e.to_string() };
        let mut table: toml::Table = text.parse().map_err(toml_err)?;
        // The file itself must be right, so its errors point at its own lines.
        let file_scenario = Self::from_table_text(text, &table).map_err(|e| match e {
            Deser::Toml(e) => toml_err(e),
            Deser::Invalid(invalid) => {
                let line = crate::error::locate_line(text, &invalid.key);
                ScenarioError::Invalid { origin: origin.into(), line, invalid }
            }
        })?;
        if overrides.is_empty() {
            return Ok(file_scenario);
        }
        for (key, value) in overrides {
            crate::overrides::apply(&mut table, key, value)?;
        }
        let keys = overrides.iter().map(|(k, v)| format!("{k}={v}")).collect::<Vec<_>>().join(" ");
        let doc = toml::to_string(&table)
            .map_err(|e| ScenarioError::Toml { origin: origin.into(), message: e.to_string() })?;
        Self::from_table_text(&doc, &table).map_err(|e| match e {
            Deser::Toml(e) => ScenarioError::Override { key: keys.clone(), reason: e.message().trim().to_string() },
            Deser::Invalid(invalid) => {
                ScenarioError::Invalid { origin: format!("{origin} with --set {keys}"), line: None, invalid }
            }
        })
    }

    fn from_table_text(doc: &str, table: &toml::Table) -> Result<Self, Deser> {
        let peek: Peek = toml::from_str(doc).map_err(Deser::Toml)?;
        let scenario = match peek.meta.system {
            System::Maglev => {
                let mut s: MaglevScenario = toml::from_str(doc).map_err(Deser::Toml)?;
                let given = |k: &str| table.get("controller").is_some_and(|c| c.get(k).is_some());
                // Gains and rates not given follow the design at the scenario's sample period.
                if s.sim.dt_s != 1e-3 && s.sim.dt_s.is_finite() && s.sim.dt_s > 0.0 {
                    let nominal = MaglevControllerConfig::nominal(s.sim.dt_s);
                    if !given("gains") {
                        s.controller.gains = nominal.gains;
                    }
                    if !given("tuning") {
                        s.controller.tuning = nominal.tuning;
                    }
                }
                s.resolve();
                Scenario::Maglev(s)
            }
            System::XyTable => Scenario::XyTable(toml::from_str(doc).map_err(Deser::Toml)?),
        };
        scenario.validate().map_err(Deser::Invalid)?;
        Ok(scenario)
    }

    /// The scenario's name.
    pub fn name(&self) -> &str {
        &self.meta().name
    }

    /// `[meta]`.
    pub fn meta(&self) -> &Meta {
        match self {
            Scenario::Maglev(s) => &s.meta,
            Scenario::XyTable(s) => &s.meta,
        }
    }

    /// Sets `sim.seed` (for `--seed`).
    pub fn set_seed(&mut self, seed: u64) {
        match self {
            Scenario::Maglev(s) => s.sim.seed = seed,
            Scenario::XyTable(s) => s.sim.seed = seed,
        }
    }

    /// The `[sim]` settings.
    pub fn sim(&self) -> SimSettings {
        match self {
            Scenario::Maglev(s) => s.sim.settings(),
            Scenario::XyTable(s) => s.sim.settings(),
        }
    }

    /// The fully resolved scenario as TOML, every default explicit, with a
    /// citation header.
    pub fn to_toml(&self) -> String {
        let (meta, body) = match self {
            Scenario::Maglev(s) => (&s.meta, toml::to_string(s)),
            Scenario::XyTable(s) => (&s.meta, toml::to_string(s)),
        };
        let body = body.expect("a resolved scenario always serializes");
        let mut out = String::new();
        out.push_str(&format!("# {} — {}\n", meta.name, meta.title));
        if !meta.paper.is_empty() {
            out.push_str(&format!("# Paper: {}\n", meta.paper));
        }
        if !meta.reproduces.is_empty() {
            out.push_str(&format!("# Reproduces: {}\n", meta.reproduces));
        }
        out.push_str("# Resolved by `neuroctl show`: every default is explicit.\n\n");
        out.push_str(&body);
        out
    }

    /// The controllers this scenario's system offers.
    pub fn controllers(&self) -> &'static [(&'static str, &'static str)] {
        controllers(self.meta().system)
    }

    fn validate(&self) -> Result<(), Invalid> {
        match self {
            Scenario::Maglev(s) => s.validate(),
            Scenario::XyTable(s) => s.validate(),
        }
    }
}

impl MaglevScenario {
    /// Fills computed defaults (the initial current).
    fn resolve(&mut self) {
        if self.plant.initial_current_a.is_none() {
            let p = neuroctl_core::plants::maglev::Maglev::new(self.plant.params());
            let i0 = p.equilibrium_current(self.plant.initial_gap_mm * 1e-3);
            self.plant.initial_current_a = Some(i0);
        }
    }

    /// The time at which the reference ends (s).
    pub fn reference_end_s(&self) -> f64 {
        match &self.reference {
            MaglevReference::Positioning(p) => {
                p.initial_hold_s + p.levels_mm.len() as f64 * (p.ramp_s + p.hold_s) + p.descent_s
            }
            MaglevReference::Sine(s) => s.lead_s,
        }
    }

    /// The core controller parameters for `rbf-pid` (`tuned`) or `pid`.
    pub fn pid_params(&self, tuned: bool) -> MaglevPidParams<f64> {
        let c = &self.controller;
        let id = &c.identifier;
        let identifier = neuroctl_core::nn::rbf::RbfIdentifierParams {
            learning_rate: id.learning_rate,
            momentum: id.momentum,
            min_width: id.min_width,
            initial: neuroctl_core::nn::rbf::Rbf { centres: id.centres, widths: id.widths, weights: id.weights },
        };
        // I₀ ∝ Y₀ (eq. 11), so the scheduled bias is U₀ · r / Y_nom.
        let slope = c.bias_v / c.design_gap_mm;
        MaglevPidParams {
            dt_s: self.sim.dt_s,
            gains: neuroctl_core::control::pid::PidGains { kp: c.gains.kp, ki: c.gains.ki, kd: c.gains.kd },
            tuning: tuned.then_some(neuroctl_core::control::maglev::GainTuning {
                eta_p: c.tuning.eta_p,
                eta_i: c.tuning.eta_i,
                eta_d: c.tuning.eta_d,
            }),
            identifier,
            output_filter_hz: c.output_filter_hz,
            measurement_filter_hz: c.measurement_filter_hz,
            prewarp: c.prewarp,
            bias_v: c.bias_v,
            bias_slope_v_per_mm: c.bias_scheduled.then_some(slope),
            dac_min_v: self.actuator.dac_min_v,
            dac_max_v: self.actuator.dac_max_v,
        }
    }

    fn validate(&self) -> Result<(), Invalid> {
        use crate::error::check::*;
        let s = &self.sim;
        s.validate()?;

        let p = &self.plant;
        positive("plant.mass_kg", p.mass_kg)?;
        positive("plant.force_constant", p.force_constant)?;
        positive("plant.gravity_m_s2", p.gravity_m_s2)?;
        range("plant.coil_resistance_ohm", p.coil_resistance_ohm, 0.0, 1e4)?;
        positive("plant.coil_inductance_h", p.coil_inductance_h)?;
        positive("plant.current_bandwidth_hz", p.current_bandwidth_hz)?;
        if p.params().amp_gain_v_per_a < 0.0 {
            return Err(Invalid::new(
                "plant.current_bandwidth_hz",
                p.current_bandwidth_hz,
                "must exceed R/(2πL), the coil's own bandwidth",
            ));
        }
        positive("plant.rail_v", p.rail_v)?;
        range("plant.floor_mm", p.floor_mm, 0.5, 8.0)?;
        range("plant.y_min_mm", p.y_min_mm, 1e-3, p.floor_mm)?;
        range("plant.inductance_match_gap_mm", p.inductance_match_gap_mm, 0.1, 8.0)?;
        range("plant.initial_gap_mm", p.initial_gap_mm, 0.0, p.floor_mm)?;
        if let Some(i) = p.initial_current_a {
            range("plant.initial_current_a", i, 0.0, 100.0)?;
        }
        if let ForceLaw::Inductance = p.force_law {
            let m = p.params();
            m.validate().map_err(|e| {
                Invalid::new("plant.inductance_match_gap_mm", p.inductance_match_gap_mm, &e.to_string())
            })?;
        }

        let se = &self.sensor;
        range("sensor.noise_v_rms", se.noise_v_rms, 0.0, 1.0)?;
        int_range("sensor.adc_bits", se.adc_bits as i64, 1, 32)?;
        finite("sensor.adc_min_v", se.adc_min_v)?;
        greater("sensor.adc_max_v", se.adc_max_v, "sensor.adc_min_v", se.adc_min_v)?;

        let a = &self.actuator;
        int_range("actuator.dac_bits", a.dac_bits as i64, 1, 32)?;
        finite("actuator.dac_min_v", a.dac_min_v)?;
        greater("actuator.dac_max_v", a.dac_max_v, "actuator.dac_min_v", a.dac_min_v)?;
        positive("actuator.amp_gain_a_per_v", a.amp_gain_a_per_v)?;
        positive("actuator.current_max_a", a.current_max_a)?;

        let floor = p.floor_mm;
        match &self.reference {
            MaglevReference::Positioning(r) => {
                range("reference.positioning.start_mm", r.start_mm, 0.0, floor)?;
                range("reference.positioning.initial_hold_s", r.initial_hold_s, 0.0, 1e4)?;
                range("reference.positioning.ramp_s", r.ramp_s, 0.0, 1e4)?;
                positive("reference.positioning.hold_s", r.hold_s)?;
                range("reference.positioning.descent_s", r.descent_s, 0.0, 1e4)?;
                if r.levels_mm.is_empty() {
                    return Err(Invalid::text("reference.positioning.levels_mm", "[]", "must list at least one level"));
                }
                for l in &r.levels_mm {
                    range("reference.positioning.levels_mm", *l, 0.0, floor)?;
                }
                if self.metrics.settle_window_s > r.hold_s {
                    return Err(Invalid::new(
                        "metrics.settle_window_s",
                        self.metrics.settle_window_s,
                        "must not exceed reference.positioning.hold_s",
                    ));
                }
            }
            MaglevReference::Sine(r) => {
                range("reference.sine.offset_mm", r.offset_mm, 0.0, floor)?;
                range("reference.sine.amplitude_mm", r.amplitude_mm, 0.0, floor)?;
                if r.offset_mm - r.amplitude_mm < 0.0 || r.offset_mm + r.amplitude_mm > floor {
                    return Err(Invalid::new(
                        "reference.sine.amplitude_mm",
                        r.amplitude_mm,
                        "offset ± amplitude must stay inside 0 mm .. plant.floor_mm",
                    ));
                }
                positive("reference.sine.freq_hz", r.freq_hz)?;
                if r.freq_hz >= 0.5 / s.dt_s {
                    return Err(Invalid::new(
                        "reference.sine.freq_hz",
                        r.freq_hz,
                        "must be below the Nyquist frequency 1/(2·sim.dt_s)",
                    ));
                }
                range("reference.sine.lead_s", r.lead_s, 0.0, 1e4)?;
                let window = s.duration_s - r.lead_s - self.metrics.settle_s;
                if window * r.freq_hz < 1.0 {
                    return Err(Invalid::new(
                        "sim.duration_s",
                        s.duration_s,
                        "must leave at least one whole sine period after reference.sine.lead_s + metrics.settle_s",
                    ));
                }
            }
        }
        if self.reference_end_s() > s.duration_s + 1e-9 {
            return Err(Invalid::new(
                "sim.duration_s",
                s.duration_s,
                &format!("must cover the reference, which ends at {:.3} s", self.reference_end_s()),
            ));
        }

        let f = &self.faults;
        range("faults.contact_after_s", f.contact_after_s, 0.0, 1e5)?;
        range("faults.max_saturation_s", f.max_saturation_s, 0.0, 1e5)?;
        if let Some(t) = f.sensor_nan_at_s {
            range("faults.sensor_nan_at_s", t, 0.0, 1e5)?;
        }
        let m = &self.metrics;
        positive("metrics.settle_window_s", m.settle_window_s)?;
        range("metrics.settle_s", m.settle_s, 0.0, 1e4)?;
        positive("metrics.fail_bound_mm", m.fail_bound_mm)?;
        range("metrics.contact_margin_mm", m.contact_margin_mm, 0.0, 1.0)?;

        let c = &self.controller;
        for (k, v) in [
            ("controller.gains.kp", c.gains.kp),
            ("controller.gains.ki", c.gains.ki),
            ("controller.gains.kd", c.gains.kd),
        ] {
            range(k, v, 0.0, 1e6)?;
        }
        for (k, v) in [
            ("controller.tuning.eta_p", c.tuning.eta_p),
            ("controller.tuning.eta_i", c.tuning.eta_i),
            ("controller.tuning.eta_d", c.tuning.eta_d),
        ] {
            range(k, v, 0.0, 1e9)?;
        }
        let nyq = 0.5 / s.dt_s;
        for (k, v) in [
            ("controller.output_filter_hz", c.output_filter_hz),
            ("controller.measurement_filter_hz", c.measurement_filter_hz),
        ] {
            positive(k, v)?;
            if v >= nyq {
                return Err(Invalid::new(k, v, &format!("must be below the Nyquist frequency {nyq} Hz")));
            }
        }
        range("controller.bias_v", c.bias_v, a.dac_min_v, a.dac_max_v)?;
        range("controller.design_gap_mm", c.design_gap_mm, 0.1, floor)?;
        range("controller.constant.dac_v", c.constant.dac_v, a.dac_min_v, a.dac_max_v)?;
        let id = &c.identifier;
        range("controller.identifier.learning_rate", id.learning_rate, 0.0, 100.0)?;
        range("controller.identifier.momentum", id.momentum, 0.0, 0.999)?;
        positive("controller.identifier.min_width", id.min_width)?;
        for row in &id.centres {
            for v in row {
                finite("controller.identifier.centres", *v)?;
            }
        }
        for w in &id.widths {
            if !w.is_finite() || *w < id.min_width {
                return Err(Invalid::new(
                    "controller.identifier.widths",
                    *w,
                    "must be finite and ≥ controller.identifier.min_width",
                ));
            }
        }
        for w in &id.weights {
            finite("controller.identifier.weights", *w)?;
        }
        // The core's own checks, as a last line of defence.
        self.pid_params(true)
            .validate()
            .map_err(|e| Invalid::text("controller", "", &format!("rejected by the controller: {e}")))?;
        self.plant
            .params()
            .validate()
            .map_err(|e| Invalid::text("plant", "", &format!("rejected by the plant model: {e}")))?;
        Ok(())
    }
}
