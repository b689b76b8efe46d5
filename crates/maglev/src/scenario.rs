//! The scenario schema of paper B (`meta.system = "maglev"`,
//! docs/paper-b-maglev.md).
//!
//! ```toml
//! [meta]        name, title, paper, reproduces, system, controller
//! [sim]         dt_s, n_sub, duration_s, seed, computation_delay_s (0)
//! [plant]       ball, coil, amplifier and the initial state
//! [sensor]      noise and ADC
//! [actuator]    DAC and amplifier
//! [reference.positioning] or [reference.sine]
//! [controller]  filters, bias; [controller.design], [controller.gains],
//!               [controller.tuning], [controller.identifier], [controller.constant]
//! [metrics]     settle windows and failure bounds
//! [faults]      which events end a run
//! ```

use serde::{Deserialize, Serialize};

use super::design::{design, DesignMethod, DesignSpec, LoopModel};
use neuroctl_core::control::pid::PidGains;
use neuroctl_core::control::robust::{dead_zone_width, Leakage, Resolution, DEFAULT_PROJECTION_BAND};
use neuroctl_core::control::self_tuning_pid::{Action, GainRobust, GainTuning, IdentifierInput, SelfTuningPidParams};
use neuroctl_core::filter::LowPassParams;
use neuroctl_core::nn::rbf::{Rbf, RbfIdentifierParams};
use neuroctl_core::plants::maglev::sensor::{gap_slope_mm_per_volt, volts_from_gap_mm};
use neuroctl_core::plants::maglev::{ForceModel, MaglevParams};
use neuroctl_sim::error::Invalid;
use neuroctl_sim::robust::{BoundSetting, SaturationSetting};
use neuroctl_sim::scenario::{Deser, Meta, SimConfig, SimDefaults, Source};
use neuroctl_sim::system::Scenario;

/// Paper B's `[sim]` defaults: 4 sub-steps, no computation delay.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MaglevSim;
impl SimDefaults for MaglevSim {
    const N_SUB: u32 = 4;
    const DURATION_S: f64 = 10.0;
    const DELAY_S: f64 = 0.0;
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

/// What drives the coil, as named in scenario files (`plant.drive`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DriveConfig {
    /// Paper B's current amplifier: the DAC voltage commands the current,
    /// I_cmd = σ U (the default).
    #[default]
    CurrentAmplifier,
    /// A voltage amplifier: the DAC voltage commands the coil voltage,
    /// v = G_v U (`actuator.voltage_gain_v_per_v`), L dI/dt = v − R I.
    Voltage,
}

impl DriveConfig {
    fn is_default(&self) -> bool {
        *self == DriveConfig::CurrentAmplifier
    }

    /// The core plant's drive.
    pub fn core(self) -> neuroctl_core::plants::maglev::Drive {
        match self {
            DriveConfig::CurrentAmplifier => neuroctl_core::plants::maglev::Drive::CurrentAmplifier,
            DriveConfig::Voltage => neuroctl_core::plants::maglev::Drive::Voltage,
        }
    }
}

/// `[plant]` for the maglev (docs/paper-b-maglev.md#plant-parameters).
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
    /// What drives the coil: `"current-amplifier"` (paper B, the default)
    /// or `"voltage"` (docs/identification.md#a-voltage-driven-rig).
    #[serde(skip_serializing_if = "DriveConfig::is_default")]
    pub drive: DriveConfig,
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
            drive: DriveConfig::CurrentAmplifier,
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
            drive: self.drive.core(),
        }
    }
}

/// The sensor's full-scale output (V): IAS-10A24-IL, 0–15 mm → 0–4.57 V
/// (paper B §肆).
pub const SENSOR_FULL_SCALE_V: f64 = 4.57;
/// The sensor's stated repeatability, a fraction of full scale (< 0.1 %).
pub const SENSOR_REPEATABILITY: f64 = 1e-3;
/// How many standard deviations a datasheet bound on a random error spans
/// (docs/estimates.md#b8: a ± bound read as ±3σ of Gaussian noise).
pub const BOUND_SIGMAS: f64 = 3.0;
/// The default sensor noise σ_v = 0.1 % · 4.57 V / 3 = 1.523 mV rms *(est.)*.
pub const DEFAULT_NOISE_V_RMS: f64 = SENSOR_REPEATABILITY * SENSOR_FULL_SCALE_V / BOUND_SIGMAS;

/// `[sensor]`: gap sensor, noise and ADC (docs/paper-b-maglev.md#plant).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MaglevSensorConfig {
    /// White noise on the sensor voltage, rms (V) *(est.)*: the stated
    /// repeatability as a ±3σ bound, [`DEFAULT_NOISE_V_RMS`].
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
        Self { noise_v_rms: DEFAULT_NOISE_V_RMS, adc_bits: 16, adc_min_v: 0.0, adc_max_v: 5.0 }
    }
}

/// `[actuator]`: DAC and current amplifier (docs/paper-b-maglev.md#plant).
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
    /// G_v, the voltage amplifier's gain v = G_v U (V/V) of a
    /// `plant.drive = "voltage"` rig; absent: the rail over the DAC's top,
    /// `plant.rail_v / actuator.dac_max_v` (the DAC's span is the rail's).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub voltage_gain_v_per_v: Option<f64>,
}

impl Default for MaglevActuatorConfig {
    fn default() -> Self {
        Self {
            dac_bits: 14,
            dac_min_v: 0.0,
            dac_max_v: 10.0,
            amp_gain_a_per_v: 1.1,
            current_max_a: 11.0,
            voltage_gain_v_per_v: None,
        }
    }
}

impl MaglevActuatorConfig {
    /// G_v (V/V) for a voltage drive with rail `rail_v`.
    pub fn voltage_gain(&self, rail_v: f64) -> f64 {
        self.voltage_gain_v_per_v.unwrap_or(rail_v / self.dac_max_v)
    }

    /// The plant's input per DAC volt: σ (A/V) behind the current
    /// amplifier, G_v (V/V) for a voltage drive.
    pub fn input_gain(&self, plant: &MaglevPlantConfig) -> f64 {
        match plant.drive {
            DriveConfig::CurrentAmplifier => self.amp_gain_a_per_v,
            DriveConfig::Voltage => self.voltage_gain(plant.rail_v),
        }
    }
}

/// `[reference.positioning]`: rise, staircase, descent (docs/paper-b-maglev.md#experiments).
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

/// `[reference.sine]`: r = offset + amplitude sin(2π f (t − lead)) (docs/paper-b-maglev.md#experiments).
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
/// A key not given takes the value of `[controller.design]`
/// ([`super::design`]); a key given overrides it.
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

/// `[controller.tuning]`: the RBF gain-adaptation rates (docs/paper-b-maglev.md#controller).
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

/// `controller.identifier.input`: what the identifier's first input is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum IdentifierInputConfig {
    /// X₁ = U(k−1), the DAC command (V), where the centres {0, 3.5, 7} V lie.
    DacCommand,
    /// X₁ = ũ(k−1), the filtered PID output before the bias (eq. 16 as printed).
    PidOutput,
}

/// `[controller.design]`: how the fixed gains are designed
/// (docs/paper-b-maglev.md#pid-baseline-design).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DesignConfig {
    /// `"fastest-at-nominal"`, `"pole-ratio"` or `"robust-range"`.
    pub method: DesignMethod,
    /// p/a of `"pole-ratio"`.
    pub pole_ratio: f64,
    /// The design gap of the pole-placement methods (mm).
    pub gap_mm: f64,
    /// The gaps over which `"robust-range"` maximises the worst margin (mm).
    pub gaps_mm: Vec<f64>,
    /// The plant the gains are designed on: `"nominal"` (paper B's, the
    /// default: a varied plant meets the nominal controller) or
    /// `"scenario"` (this scenario's own plant and actuator: an identified
    /// rig, `neuroctl identify`).
    #[serde(skip_serializing_if = "DesignPlant::is_nominal")]
    pub plant: DesignPlant,
}

/// Which plant `[controller.design]` designs on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DesignPlant {
    /// Paper B's nominal plant and actuator (with the scenario's drive).
    #[default]
    Nominal,
    /// The scenario's own plant and actuator.
    Scenario,
}

impl DesignPlant {
    fn is_nominal(&self) -> bool {
        *self == DesignPlant::Nominal
    }
}

impl Default for DesignConfig {
    fn default() -> Self {
        Self {
            method: DesignMethod::FastestAtNominal,
            pole_ratio: 1.0,
            gap_mm: NOMINAL_GAP_MM,
            gaps_mm: vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0],
            plant: DesignPlant::Nominal,
        }
    }
}

impl DesignConfig {
    /// The design's specification.
    pub fn spec(&self) -> DesignSpec {
        DesignSpec {
            method: self.method,
            pole_ratio: self.pole_ratio,
            gap_mm: self.gap_mm,
            gaps_mm: self.gaps_mm.clone(),
        }
    }
}

/// `[controller.identifier]`: the RBF 2-3-1 identifier (paper B Table 1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IdentifierConfig {
    /// What X₁ is: `"dac-command"` (default) or `"pid-output"`.
    pub input: IdentifierInputConfig,
    /// μ.
    pub learning_rate: f64,
    /// ρ (the paper's ζ in eq. 21).
    pub momentum: f64,
    /// η_min.
    pub min_width: f64,
    /// Initial centres `[X₁ (V), ỹ (mm)]` per neuron.
    #[serde(deserialize_with = "neuroctl_sim::scenario::exact::matrix")]
    pub centres: [[f64; 2]; 3],
    /// Initial widths.
    #[serde(deserialize_with = "neuroctl_sim::scenario::exact::array")]
    pub widths: [f64; 3],
    /// Initial weights.
    #[serde(deserialize_with = "neuroctl_sim::scenario::exact::array")]
    pub weights: [f64; 3],
}

impl Default for IdentifierConfig {
    fn default() -> Self {
        let p = SelfTuningPidParams::<f64>::paper_b_identifier();
        Self {
            input: IdentifierInputConfig::DacCommand,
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
    /// Schedule the bias on the setpoint, U₀(r) = U₀ · r / 4 mm (I₀ ∝ Y₀).
    pub bias_scheduled: bool,
    /// How the fixed / initial gains are designed.
    pub design: DesignConfig,
    /// Fixed / initial gains.
    pub gains: GainsConfig,
    /// Adaptation rates (rbf-pid).
    pub tuning: TuningConfig,
    /// Identifier (rbf-pid).
    pub identifier: IdentifierConfig,
    /// Open loop.
    pub constant: ConstantConfig,
    /// The robust modifications of the gain law (rbf-pid,
    /// docs/robust-adaptation.md); all off by default.
    pub robust: MaglevRobustConfig,
}

/// `[controller.robust]` for paper B: the robust modifications of the RBF
/// gain law (`neuroctl_core::control::self_tuning_pid::GainRobust`), all
/// off by default (the paper's law).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MaglevRobustConfig {
    /// σ-modification as a multiple of its rule (1: the rule, 0: off): each
    /// gain returns to its designed value at σ under zero error;
    /// `sigma_per_s` overrides it.
    pub sigma: f64,
    /// σ (1/s); when not given, `sigma` times the rule
    /// ([`MaglevScenario::sigma_rule_per_s`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sigma_per_s: Option<f64>,
    /// e-modification as a multiple of its rule (1: the rule, 0: off): a
    /// leak of σ_e |e|; `e_sigma_per_mm_s` overrides it.
    pub e_sigma: f64,
    /// σ_e (1/(s·mm)); when not given, `e_sigma` times the rule (σ's rule
    /// over the dead-zone rule's d₀).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub e_sigma_per_mm_s: Option<f64>,
    /// The dead zone on e as a multiple of the resolution rule (1: the rule,
    /// 0: off); `dead_zone_mm` overrides it.
    pub dead_zone: f64,
    /// d₀ (mm); when not given, `dead_zone` times the rule
    /// ([`MaglevScenario::dead_zone_rule_mm`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dead_zone_mm: Option<f64>,
    /// What the gain law does while the DAC is at an end of its span.
    pub saturation: SaturationSetting,
    /// The normalized step as a multiple of its rule (1: the rule, 0: off);
    /// `normalization_v2_mm4` overrides it.
    pub normalization: f64,
    /// γ_n (V²/mm⁴): the step over 1 + γ_n J²‖x‖²; when not given,
    /// `normalization` times the rule ([`MaglevScenario::normalization_rule`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub normalization_v2_mm4: Option<f64>,
    /// How each gain is kept in [0, `gain_max_ratio` · k_X(0)].
    pub gain_bound: BoundSetting,
    /// The upper end of each gain over its designed value (0: none, else ≥ 1).
    pub gain_max_ratio: f64,
    /// The projection's band, a fraction of each designed gain.
    pub projection_band: f64,
}

impl Default for MaglevRobustConfig {
    fn default() -> Self {
        Self {
            sigma: 0.0,
            sigma_per_s: None,
            e_sigma: 0.0,
            e_sigma_per_mm_s: None,
            dead_zone: 0.0,
            dead_zone_mm: None,
            saturation: SaturationSetting::Ignore,
            normalization: 0.0,
            normalization_v2_mm4: None,
            gain_bound: BoundSetting::Clamp,
            gain_max_ratio: 0.0,
            projection_band: DEFAULT_PROJECTION_BAND,
        }
    }
}

/// The nominal-gap design point.
pub const NOMINAL_GAP_MM: f64 = 4.0;

/// How many times slower than the closed loop's slowest mode the gain law
/// may adapt at most, and the leak below that (docs/robust-adaptation.md):
/// one decade each, the usual separation of time scales.
pub const ADAPTATION_TIME_SCALE_RATIO: f64 = 10.0;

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
/// that one sample changes a gain by `ΔK_X / K_X = c · e · J · x_X` (mm²/V);
/// k_X(0) are the resolved initial gains (designed or given).
///
/// docs/paper-b-maglev.md#controller leaves η_P, η_I, η_D open "so that the
/// adaptation visibly acts". Measured on the default positioning run (seed
/// 1, docs/estimates.md#b17): with c = 1 k_i rises 26 % at lift-off and
/// k_p, k_d move by ~2 %, visibly in the gain plots (Fig. 13/20); c = 0.1
/// keeps the gains within 4 %; c = 10 gives k_i × 3.5 at lift-off and loses
/// every level from 5 mm on.
pub const RELATIVE_TUNING_RATE: f64 = 1.0;

impl Default for TuningConfig {
    fn default() -> Self {
        MaglevControllerConfig::default().tuning
    }
}

impl MaglevControllerConfig {
    /// The defaults at sample period `dt_s`: filters 200 Hz / 300 Hz, bias
    /// U₀ = I₀(4 mm)/σ, gains from the default design
    /// (`fastest-at-nominal` at 4 mm, no computation delay) on the *default*
    /// plant (docs/paper-b-maglev.md#plant-parameters), rates η_X = c·k_X.
    pub fn nominal(dt_s: f64) -> Self {
        let plant = MaglevPlantConfig::default().params();
        let act = MaglevActuatorConfig::default();
        let model = LoopModel {
            plant,
            amp_gain_a_per_v: act.amp_gain_a_per_v,
            voltage_gain_v_per_v: act.voltage_gain(plant.rail_v),
            dt_s,
            delay_s: 0.0,
            output_filter_hz: 200.0,
            measurement_filter_hz: 300.0,
            prewarp: false,
        };
        let design_config = DesignConfig::default();
        let d = design(&model, &design_config.spec());
        let i0 = neuroctl_core::plants::maglev::Maglev::new(plant).equilibrium_current(NOMINAL_GAP_MM * 1e-3);
        let bias_v = i0 / act.amp_gain_a_per_v;
        let gains = GainsConfig { kp: d.gains.kp, ki: d.gains.ki, kd: d.gains.kd };
        Self {
            output_filter_hz: model.output_filter_hz,
            measurement_filter_hz: model.measurement_filter_hz,
            prewarp: false,
            bias_v,
            bias_scheduled: false,
            design: design_config,
            tuning: TuningConfig::relative_to(&gains),
            gains,
            identifier: IdentifierConfig::default(),
            constant: ConstantConfig { dac_v: bias_v },
            robust: MaglevRobustConfig::default(),
        }
    }
}

impl TuningConfig {
    /// The relative rule η_X = c · k_X(0), c = [`RELATIVE_TUNING_RATE`].
    pub fn relative_to(g: &GainsConfig) -> Self {
        Self {
            eta_p: RELATIVE_TUNING_RATE * g.kp,
            eta_i: RELATIVE_TUNING_RATE * g.ki,
            eta_d: RELATIVE_TUNING_RATE * g.kd,
        }
    }
}

/// `[metrics]` for the maglev (docs/paper-b-maglev.md#experiments).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MaglevMetricsConfig {
    /// Positioning: the settled part is the last this-many seconds of each hold.
    pub settle_window_s: f64,
    /// Sine: time after the sine starts before measuring (s).
    pub settle_s: f64,
    /// A level (or the sine) fails when |r − y| exceeds this in the window (mm).
    pub fail_bound_mm: f64,
    /// A level (or the sine) fails when y − r spans more than this peak to
    /// peak in the window (mm): a limit cycle (docs/estimates.md#b32).
    pub limit_cycle_pp_mm: f64,
    /// The ball counts as on the floor / at the magnet within this (mm).
    pub contact_margin_mm: f64,
}

/// The default limit-cycle bound: half the failure bound (docs/estimates.md#b32).
pub const LIMIT_CYCLE_FRACTION_OF_BOUND: f64 = 0.5;

impl Default for MaglevMetricsConfig {
    fn default() -> Self {
        let fail_bound_mm = 0.5;
        Self {
            settle_window_s: 2.0,
            settle_s: 2.0,
            fail_bound_mm,
            limit_cycle_pp_mm: LIMIT_CYCLE_FRACTION_OF_BOUND * fail_bound_mm,
            contact_margin_mm: 0.05,
        }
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

impl MaglevScenario {
    /// Fills computed defaults (the initial current).
    fn resolve(&mut self) {
        let g = self.gain_robust();
        let r = &mut self.controller.robust;
        r.sigma_per_s.get_or_insert(g.leakage.sigma_per_s);
        r.e_sigma_per_mm_s.get_or_insert(g.leakage.e_sigma);
        r.dead_zone_mm.get_or_insert(g.dead_zone);
        r.normalization_v2_mm4.get_or_insert(g.normalization);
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

    /// The core controller parameters for `rbf-pid` (`tuned`) or `pid`: the
    /// self-tuning PID, reverse acting with the DAC span as its output span.
    pub fn controller_params(&self, tuned: bool) -> SelfTuningPidParams<f64> {
        let c = &self.controller;
        let id = &c.identifier;
        let identifier = RbfIdentifierParams {
            learning_rate: id.learning_rate,
            momentum: id.momentum,
            min_width: id.min_width,
            initial: Rbf { centres: id.centres, widths: id.widths, weights: id.weights },
        };
        // I₀ ∝ Y₀ (eq. 11), so the scheduled bias is U₀ · r / Y_nom.
        let slope = c.bias_v / NOMINAL_GAP_MM;
        SelfTuningPidParams {
            dt_s: self.sim.dt_s,
            gains: PidGains { kp: c.gains.kp, ki: c.gains.ki, kd: c.gains.kd },
            tuning: tuned.then_some(GainTuning { eta_p: c.tuning.eta_p, eta_i: c.tuning.eta_i, eta_d: c.tuning.eta_d }),
            identifier,
            identifier_input: match id.input {
                IdentifierInputConfig::DacCommand => IdentifierInput::Command,
                IdentifierInputConfig::PidOutput => IdentifierInput::FilteredOutput,
            },
            measurement_filter_hz: Some(c.measurement_filter_hz),
            output_filter_hz: Some(c.output_filter_hz),
            prewarp: c.prewarp,
            action: Action::Reverse,
            bias: c.bias_v,
            bias_per_reference: c.bias_scheduled.then_some(slope),
            output_min: self.actuator.dac_min_v,
            output_max: self.actuator.dac_max_v,
            robust: self.gain_robust(),
        }
    }

    /// The core's robust settings from `[controller.robust]`, the dead zone
    /// given or by the rule.
    fn gain_robust(&self) -> GainRobust<f64> {
        let r = &self.controller.robust;
        let factor = |f: f64, rule: &dyn Fn() -> f64| if f == 0.0 { 0.0 } else { f * rule() };
        GainRobust {
            leakage: Leakage {
                sigma_per_s: r.sigma_per_s.unwrap_or_else(|| factor(r.sigma, &|| self.sigma_rule_per_s())),
                e_sigma: r.e_sigma_per_mm_s.unwrap_or_else(|| factor(r.e_sigma, &|| self.e_sigma_rule_per_mm_s())),
            },
            dead_zone: r.dead_zone_mm.unwrap_or_else(|| factor(r.dead_zone, &|| self.dead_zone_rule_mm())),
            saturation: r.saturation.into(),
            normalization: r
                .normalization_v2_mm4
                .unwrap_or_else(|| factor(r.normalization, &|| self.normalization_rule())),
            gain_bound: r.gain_bound.into(),
            gain_max_ratio: r.gain_max_ratio,
            projection_band: r.projection_band,
        }
    }

    /// The smallest gap the reference visits (mm): the lowest level (or the
    /// start) of the staircase, the sine's trough.
    pub fn reference_min_gap_mm(&self) -> f64 {
        match &self.reference {
            MaglevReference::Positioning(p) => p.levels_mm.iter().fold(p.start_mm, |m, l| m.min(*l)),
            MaglevReference::Sine(c) => c.offset_mm - c.amplitude_mm.abs(),
        }
    }

    /// The dead zone on e by the resolution rule (docs/robust-adaptation.md#dead-zone):
    /// d₀ = ‖h‖₁ q/2 + 3 ‖h‖₂ σ_n, with
    /// q and σ_n the ADC code and the sensor noise rms converted to mm by
    /// the sensor's slope d(gap)/dV (eq. 42) at the smallest gap the
    /// reference visits (where one volt is the most millimetres), and h the
    /// controller's measurement filter (eq. 41). 0 when a setting it needs
    /// is invalid (validation reports it).
    pub fn dead_zone_rule_mm(&self) -> f64 {
        let (se, dt, hz) = (&self.sensor, self.sim.dt_s, self.controller.measurement_filter_hz);
        let valid = dt > 0.0
            && dt.is_finite()
            && hz > 0.0
            && hz < 0.5 / dt
            && se.adc_max_v > se.adc_min_v
            && se.noise_v_rms >= 0.0
            && se.adc_bits <= 32;
        if !valid {
            return 0.0;
        }
        let gap = self.reference_min_gap_mm().clamp(0.0, 8.0);
        let slope = gap_slope_mm_per_volt(volts_from_gap_mm(gap)).abs();
        let code_v = if se.adc_bits == 0 { 0.0 } else { (se.adc_max_v - se.adc_min_v) / (1u64 << se.adc_bits) as f64 };
        let res = Resolution { quantum: code_v * slope, noise_rms: se.noise_v_rms * slope };
        let lp = LowPassParams { cutoff_hz: hz, dt_s: dt, prewarp: self.controller.prewarp };
        dead_zone_width(&res, &lp.impulse_norms())
    }

    /// ρ, the spectral radius of the sampled linear loop with the
    /// scenario's initial gains on the design model (the nominal plant) at
    /// the design gap (`controller.design.gap_mm`): e^{−ω T} for the loop's
    /// slowest mode ω. NaN when the design inputs are invalid.
    pub fn loop_radius(&self) -> f64 {
        if self.validate_design_inputs().is_err() {
            return f64::NAN;
        }
        let g = &self.controller.gains;
        self.design_model().spectral_radius(&PidGains { kp: g.kp, ki: g.ki, kd: g.kd }, self.controller.design.gap_mm)
    }

    /// The largest relative gain step per sample the normalized law may take
    /// (docs/robust-adaptation.md#normalized-gain-law): the closed loop's
    /// slowest mode per sample, −ln ρ ([`Self::loop_radius`]), a decade
    /// slower ([`ADAPTATION_TIME_SCALE_RATIO`]). 0 when ρ is not in (0, 1)
    /// (no stable design to be slower than).
    pub fn max_relative_step(&self) -> f64 {
        let rho = self.loop_radius();
        if rho.is_finite() && rho > 0.0 && rho < 1.0 {
            -rho.ln() / ADAPTATION_TIME_SCALE_RATIO
        } else {
            0.0
        }
    }

    /// γ_n by the normalized-gain-law rule (V²/mm⁴): the normalized step is
    /// at most η_X |e| / (2√γ_n) for any J and x (core
    /// `robust::normalized_step_bound`), i.e. a relative step
    /// c |e| / (2√γ_n) with c = max_X η_X / k_X(0); at the largest error a
    /// hold may have (`metrics.fail_bound_mm`, e_max) it is set to
    /// [`Self::max_relative_step`]: γ_n = (c e_max / (2 r_max))². 0 when
    /// there is no rate, no designed gain or no stable loop.
    pub fn normalization_rule(&self) -> f64 {
        let (g, t) = (&self.controller.gains, &self.controller.tuning);
        let c = [(t.eta_p, g.kp), (t.eta_i, g.ki), (t.eta_d, g.kd)]
            .iter()
            .filter(|(_, k)| *k > 0.0)
            .fold(0.0f64, |m, (eta, k)| m.max(eta / k));
        let r = self.max_relative_step();
        let e_max = self.metrics.fail_bound_mm;
        if !(c > 0.0 && r > 0.0 && e_max > 0.0 && c.is_finite() && e_max.is_finite()) {
            return 0.0;
        }
        (c * e_max / (2.0 * r)).powi(2)
    }

    /// σ by the leakage rule (1/s): a decade ([`ADAPTATION_TIME_SCALE_RATIO`])
    /// below the normalized law's largest relative rate
    /// [`Self::max_relative_step`] / T, the gains' fastest learning.
    pub fn sigma_rule_per_s(&self) -> f64 {
        let dt = self.sim.dt_s;
        if dt > 0.0 && dt.is_finite() {
            self.max_relative_step() / dt / ADAPTATION_TIME_SCALE_RATIO
        } else {
            0.0
        }
    }

    /// σ_e by the e-modification rule (1/(s·mm)): σ's rule over the
    /// dead-zone rule's d₀, so that it leaks at σ's rate where |e| is at
    /// the edge of what the sensor alone makes it. 0 when either is 0.
    pub fn e_sigma_rule_per_mm_s(&self) -> f64 {
        let d0 = self.dead_zone_rule_mm();
        if d0 > 0.0 {
            self.sigma_rule_per_s() / d0
        } else {
            0.0
        }
    }

    /// The model the gains are designed on: the *nominal* plant and
    /// actuator, the scenario's own controller settings (T, filters,
    /// pre-warp) and computation delay.
    pub fn design_model(&self) -> LoopModel {
        match self.controller.design.plant {
            DesignPlant::Scenario => self.loop_model(),
            DesignPlant::Nominal => {
                let plant = MaglevPlantConfig { drive: self.plant.drive, ..MaglevPlantConfig::default() };
                let act = MaglevActuatorConfig::default();
                LoopModel {
                    plant: plant.params(),
                    amp_gain_a_per_v: act.amp_gain_a_per_v,
                    voltage_gain_v_per_v: act.voltage_gain(plant.rail_v),
                    ..self.loop_model()
                }
            }
        }
    }

    /// The DAC bias U₀ that holds the design plant at the nominal gap:
    /// I₀(4 mm)/σ, or R I₀(4 mm)/G_v for a voltage drive.
    pub fn design_bias_v(&self) -> f64 {
        let m = self.design_model();
        let plant = neuroctl_core::plants::maglev::Maglev::new(m.plant);
        plant.equilibrium_input(NOMINAL_GAP_MM * 1e-3) / m.input_gain()
    }

    /// The linear model of this scenario's own loop (its plant, actuator,
    /// filters and delay): what the gains meet.
    pub fn loop_model(&self) -> LoopModel {
        LoopModel {
            plant: self.plant.params(),
            amp_gain_a_per_v: self.actuator.amp_gain_a_per_v,
            voltage_gain_v_per_v: self.actuator.voltage_gain(self.plant.rail_v),
            dt_s: self.sim.dt_s,
            delay_s: super::design::delay_s(&self.sim.settings()),
            output_filter_hz: self.controller.output_filter_hz,
            measurement_filter_hz: self.controller.measurement_filter_hz,
            prewarp: self.controller.prewarp,
        }
    }

    /// The checks the design needs before it can run (the rest of
    /// [`Self::validate`] follows the design).
    fn validate_design_inputs(&self) -> Result<(), Invalid> {
        use neuroctl_sim::error::check::*;
        self.sim.validate()?;
        let floor = self.plant.floor_mm;
        range("plant.floor_mm", floor, 0.5, 8.0)?;
        if self.controller.design.plant == DesignPlant::Scenario || self.plant.drive == DriveConfig::Voltage {
            // The design (and the bias) are computed on this plant next.
            self.validate_plant_model()?;
            let g = self.actuator.input_gain(&self.plant);
            positive(
                if self.plant.drive == DriveConfig::Voltage {
                    "actuator.voltage_gain_v_per_v"
                } else {
                    "actuator.amp_gain_a_per_v"
                },
                g,
            )?;
        }
        let nyq = 0.5 / self.sim.dt_s;
        let c = &self.controller;
        for (k, v) in [
            ("controller.output_filter_hz", c.output_filter_hz),
            ("controller.measurement_filter_hz", c.measurement_filter_hz),
        ] {
            positive(k, v)?;
            if v >= nyq {
                return Err(Invalid::new(k, v, &format!("must be below the Nyquist frequency {nyq} Hz")));
            }
        }
        let d = &c.design;
        range("controller.design.pole_ratio", d.pole_ratio, 0.05, 20.0)?;
        range("controller.design.gap_mm", d.gap_mm, 0.5, floor)?;
        if d.gaps_mm.is_empty() || d.gaps_mm.len() > 32 {
            return Err(Invalid::text(
                "controller.design.gaps_mm",
                &format!("{:?}", d.gaps_mm),
                "must list 1 to 32 gaps",
            ));
        }
        for g in &d.gaps_mm {
            range("controller.design.gaps_mm", *g, 0.5, floor)?;
        }
        Ok(())
    }

    /// Parses a maglev document (the registry's `parse`): gains not given
    /// follow `[controller.design]` (key by key), rates not given follow
    /// the relative rule on the resolved gains; the initial current is
    /// resolved.
    pub(crate) fn parse(src: &Source) -> Result<Scenario, Deser> {
        let mut s: MaglevScenario = src.deserialize()?;
        let table = src.table();
        let given = |section: &str, key: &str| {
            table.get("controller").and_then(|c| c.get(section)).is_some_and(|g| g.get(key).is_some())
        };
        s.validate_design_inputs().map_err(Deser::Invalid)?;
        // The bias follows the design plant where it is not given and the
        // plant is not paper B's amplifier rig (whose default is U₀ of eq. 10).
        let top = |key: &str| table.get("controller").is_some_and(|c| c.get(key).is_some());
        if (s.plant.drive != DriveConfig::CurrentAmplifier || s.controller.design.plant == DesignPlant::Scenario)
            && !top("bias_v")
        {
            s.controller.bias_v = s.design_bias_v();
            if !given("constant", "dac_v") {
                s.controller.constant.dac_v = s.controller.bias_v;
            }
        }
        let d = design(&s.design_model(), &s.controller.design.spec());
        let g = &mut s.controller.gains;
        for (key, slot, value) in
            [("kp", &mut g.kp, d.gains.kp), ("ki", &mut g.ki, d.gains.ki), ("kd", &mut g.kd, d.gains.kd)]
        {
            if !given("gains", key) {
                *slot = value;
            }
        }
        let rel = TuningConfig::relative_to(&s.controller.gains);
        let t = &mut s.controller.tuning;
        for (key, slot, value) in
            [("eta_p", &mut t.eta_p, rel.eta_p), ("eta_i", &mut t.eta_i, rel.eta_i), ("eta_d", &mut t.eta_d, rel.eta_d)]
        {
            if !given("tuning", key) {
                *slot = value;
            }
        }
        s.resolve();
        Ok(Scenario::new(s))
    }

    /// The plant's stiffest mode (1/s) and the key that sets it, for the
    /// `sim.n_sub` check: the current loop, rate (K_amp + R)/L(Y) =
    /// 2π f_bw · L/L(Y) at its largest (the smallest inductance on 0 …
    /// floor: the floor gap for the inductance law), or the ball's open-loop
    /// pole √(2g/Y) at the smallest gap of the force law, `plant.y_min_mm`.
    pub fn stiffest_mode(&self) -> (f64, String) {
        use neuroctl_sim::error::num;
        let p = &self.plant;
        let plant = neuroctl_core::plants::maglev::Maglev::new(p.params());
        let (l_min, _) = plant.inductance(p.floor_mm * 1e-3);
        let l_min = l_min.min(p.coil_inductance_h);
        let electrical = 2.0 * std::f64::consts::PI * p.current_bandwidth_hz * p.coil_inductance_h / l_min;
        let mechanical = (2.0 * p.gravity_m_s2 / (p.y_min_mm * 1e-3)).sqrt();
        if electrical.is_nan() || electrical >= mechanical {
            (electrical, format!("plant.current_bandwidth_hz = {} (the current loop)", num(p.current_bandwidth_hz)))
        } else {
            (mechanical, format!("plant.y_min_mm = {} (the ball's pole √(2g/Y))", num(p.y_min_mm)))
        }
    }

    /// Checks every value: each within its physical bounds (with the
    /// reason), the settings consistent, `sim.n_sub` stable for the plant's
    /// stiffest mode; the core's own checks last, their field names mapped
    /// to the scenario's keys.
    pub fn validate(&self) -> Result<(), Invalid> {
        use neuroctl_sim::error::check::*;
        let s = &self.sim;
        s.validate()?;

        let p = &self.plant;
        bounded(
            "plant.mass_kg",
            p.mass_kg,
            &Limits::above(0.0, 100.0, "kg", "a levitated body; paper B's ball: 0.75 kg"),
        )?;
        bounded(
            "plant.force_constant",
            p.force_constant,
            &Limits::above(0.0, 1e-3, "N·m²/A²", "k of eq. 2; paper B's rig: 3.9e-6 … 9.6e-6"),
        )?;
        bounded(
            "plant.gravity_m_s2",
            p.gravity_m_s2,
            &Limits::above(0.0, 100.0, "m/s²", "a gravitational acceleration; Earth: 9.78 … 9.83"),
        )?;
        bounded(
            "plant.coil_resistance_ohm",
            p.coil_resistance_ohm,
            &Limits::closed(0.0, 1e3, "Ω", "a coil's winding resistance; estimate 0.67 … 3.46 Ω"),
        )?;
        bounded(
            "plant.coil_inductance_h",
            p.coil_inductance_h,
            &Limits::closed(1e-6, 10.0, "H", "a coil's inductance; estimate 10 … 90 mH"),
        )?;
        bounded(
            "plant.current_bandwidth_hz",
            p.current_bandwidth_hz,
            &Limits::above(0.0, 1e6, "Hz", "a current amplifier's bandwidth; estimate 333 … 3000 Hz"),
        )?;
        if p.params().amp_gain_v_per_a < 0.0 {
            return Err(Invalid::new(
                "plant.current_bandwidth_hz",
                p.current_bandwidth_hz,
                "must exceed R/(2πL), the coil's own bandwidth",
            ));
        }
        bounded("plant.rail_v", p.rail_v, &Limits::above(0.0, 1e3, "V", "an amplifier's supply rail; paper B: 25 V"))?;
        bounded("plant.floor_mm", p.floor_mm, &Limits::closed(0.5, 8.0, "mm", "the rig's gap range; paper B: 8 mm"))?;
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
        int_bounded("sensor.adc_bits", se.adc_bits as i64, 1, 32, "a converter's resolution in bits; PCI-1716L: 16")?;
        let converter = Limits::closed(-100.0, 100.0, "V", "a data-acquisition card's span; PCI-1716L: ±10 V");
        bounded("sensor.adc_min_v", se.adc_min_v, &converter)?;
        bounded("sensor.adc_max_v", se.adc_max_v, &converter)?;
        greater("sensor.adc_max_v", se.adc_max_v, "sensor.adc_min_v", se.adc_min_v)?;

        let a = &self.actuator;
        int_bounded("actuator.dac_bits", a.dac_bits as i64, 1, 32, "a converter's resolution in bits; PCI-1727U: 14")?;
        let converter = Limits::closed(-100.0, 100.0, "V", "a data-acquisition card's span; PCI-1727U: 0 … 10 V");
        bounded("actuator.dac_min_v", a.dac_min_v, &converter)?;
        bounded("actuator.dac_max_v", a.dac_max_v, &converter)?;
        greater("actuator.dac_max_v", a.dac_max_v, "actuator.dac_min_v", a.dac_min_v)?;
        bounded(
            "actuator.amp_gain_a_per_v",
            a.amp_gain_a_per_v,
            &Limits::above(0.0, 100.0, "A/V", "a transconductance amplifier's gain; estimate 0.72 … 1.1 A/V"),
        )?;
        bounded(
            "actuator.current_max_a",
            a.current_max_a,
            &Limits::above(0.0, 1e3, "A", "an amplifier's current limit; paper B's supply: 11 A"),
        )?;
        if let Some(g) = a.voltage_gain_v_per_v {
            bounded(
                "actuator.voltage_gain_v_per_v",
                g,
                &Limits::above(0.0, 1e3, "V/V", "a voltage amplifier's gain; default rail / DAC top, 2.5"),
            )?;
        }

        let floor = p.floor_mm;
        let time = |key: &str, v: f64| bounded(key, v, &Limits::closed(0.0, 1e4, "s", "an experiment's phase"));
        match &self.reference {
            MaglevReference::Positioning(r) => {
                range("reference.positioning.start_mm", r.start_mm, 0.0, floor)?;
                time("reference.positioning.initial_hold_s", r.initial_hold_s)?;
                time("reference.positioning.ramp_s", r.ramp_s)?;
                positive("reference.positioning.hold_s", r.hold_s)?;
                time("reference.positioning.hold_s", r.hold_s)?;
                time("reference.positioning.descent_s", r.descent_s)?;
                if r.levels_mm.is_empty() {
                    return Err(Invalid::text("reference.positioning.levels_mm", "[]", "must list at least one level"));
                }
                at_most("reference.positioning.levels_mm", r.levels_mm.len(), MAX_LEVELS, "levels")?;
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
                time("reference.sine.lead_s", r.lead_s)?;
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
        let gap_error = Limits::above(0.0, floor, "mm", "a gap error, within the gap range 0 … plant.floor_mm");
        bounded("metrics.fail_bound_mm", m.fail_bound_mm, &gap_error)?;
        bounded("metrics.limit_cycle_pp_mm", m.limit_cycle_pp_mm, &gap_error)?;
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
                return Err(Invalid::new(
                    k,
                    v,
                    &format!("must be below the Nyquist frequency {} Hz", neuroctl_sim::error::num(nyq)),
                ));
            }
        }
        range("controller.bias_v", c.bias_v, a.dac_min_v, a.dac_max_v)?;
        range("controller.constant.dac_v", c.constant.dac_v, a.dac_min_v, a.dac_max_v)?;
        let id = &c.identifier;
        range("controller.identifier.learning_rate", id.learning_rate, 0.0, 100.0)?;
        range("controller.identifier.momentum", id.momentum, 0.0, 0.999)?;
        bounded(
            "controller.identifier.min_width",
            id.min_width,
            &Limits::closed(1e-6, 1e3, "", "a Gaussian width in V and mm"),
        )?;
        let network = Limits::closed(-1e3, 1e3, "", "V and mm: the DAC span and the gap range are a few units");
        for row in &id.centres {
            for v in row {
                bounded("controller.identifier.centres", *v, &network)?;
            }
        }
        for w in &id.widths {
            if !w.is_finite() || *w < id.min_width || *w > 1e3 {
                return Err(Invalid::new(
                    "controller.identifier.widths",
                    *w,
                    "must be finite, ≥ controller.identifier.min_width and ≤ 1000",
                ));
            }
        }
        for w in &id.weights {
            bounded("controller.identifier.weights", *w, &Limits::closed(-1e6, 1e6, "mm", "an output weight"))?;
        }
        let rb = &c.robust;
        neuroctl_sim::robust::check_common(
            "controller.robust",
            rb.sigma,
            rb.e_sigma,
            rb.dead_zone,
            rb.projection_band,
        )?;
        range("controller.robust.normalization", rb.normalization, 0.0, neuroctl_sim::robust::MAX_RULE_FACTOR)?;
        for (key, v, hi) in [
            ("sigma_per_s", rb.sigma_per_s, neuroctl_sim::robust::MAX_LEAK_PER_S),
            ("e_sigma_per_mm_s", rb.e_sigma_per_mm_s, neuroctl_sim::robust::MAX_LEAK_PER_S),
            ("dead_zone_mm", rb.dead_zone_mm, 8.0),
            ("normalization_v2_mm4", rb.normalization_v2_mm4, 1e15),
        ] {
            if let Some(v) = v {
                range(&format!("controller.robust.{key}"), v, 0.0, hi)?;
            }
        }
        if rb.gain_max_ratio != 0.0 {
            range("controller.robust.gain_max_ratio", rb.gain_max_ratio, 1.0, 1e6)?;
        }
        let (pole, source) = self.stiffest_mode();
        s.check_substeps(pole, &source)?;
        // The core's own checks, as a last line of defence, with its field
        // names mapped to the scenario's keys.
        self.controller_params(true).validate().map_err(|e| {
            let key = match e.field() {
                "dt_s" => "sim.dt_s".to_string(),
                "output_min" => "actuator.dac_min_v".into(),
                "output_max" => "actuator.dac_max_v".into(),
                "bias" | "bias_per_reference" => "controller.bias_v".into(),
                "measurement_filter_hz" | "output_filter_hz" => format!("controller.{}", e.field()),
                "initial" => "controller.identifier.centres".into(),
                "robust.dead_zone" => "controller.robust.dead_zone_mm".into(),
                "robust.sigma_per_s" => "controller.robust.sigma_per_s".into(),
                "robust.e_sigma" => "controller.robust.e_sigma_per_mm_s".into(),
                "robust.normalization" => "controller.robust.normalization_v2_mm4".into(),
                f if f.starts_with("gains.") || f.starts_with("tuning.") || f.starts_with("robust.") => {
                    format!("controller.{f}")
                }
                f => format!("controller.identifier.{f}"),
            };
            Invalid::text(&key, "", &neuroctl_sim::error::core_rule(&e, "controller"))
        })?;
        self.validate_plant_model()
    }

    /// The core plant model's own checks, named by the scenario's keys.
    fn validate_plant_model(&self) -> Result<(), Invalid> {
        self.plant.params().validate().map_err(|e| {
            let key = match e.field() {
                "amp_gain_v_per_a" => "plant.current_bandwidth_hz".to_string(),
                "floor_m" => "plant.floor_mm".into(),
                "y_min_m" => "plant.y_min_mm".into(),
                f if f.starts_with("inductance.") => "plant.inductance_match_gap_mm".into(),
                f => format!("plant.{f}"),
            };
            Invalid::text(&key, "", &neuroctl_sim::error::core_rule(&e, "plant model"))
        })
    }
}

/// The most levels a positioning staircase lists.
pub const MAX_LEVELS: usize = 1000;

#[cfg(test)]
mod tests {
    use super::*;

    /// The rounding of the constants the core carries (6 significant digits).
    const CONSTANT_ROUNDING: f64 = 1e-5;

    #[test]
    fn the_cores_paper_b_constants_are_the_documented_design_and_bias() {
        let c = MaglevControllerConfig::default();
        let k = neuroctl_core::control::self_tuning_pid::PAPER_B_GAINS;
        for (ours, core) in [(c.gains.kp, k.kp), (c.gains.ki, k.ki), (c.gains.kd, k.kd)] {
            assert!((core / ours - 1.0).abs() < CONSTANT_ROUNDING, "{core} vs the design's {ours}");
        }
        let b = neuroctl_core::control::self_tuning_pid::PAPER_B_BIAS_V;
        assert!((b / c.bias_v - 1.0).abs() < CONSTANT_ROUNDING, "{b} vs {}", c.bias_v);
    }

    fn load(set: &[(&str, &str)]) -> MaglevScenario {
        let ov: Vec<(String, String)> = set.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
        crate::OWN.load("maglev-positioning", &ov).unwrap().downcast::<MaglevScenario>().unwrap().clone()
    }

    fn gains(s: &MaglevScenario) -> PidGains<f64> {
        PidGains { kp: s.controller.gains.kp, ki: s.controller.gains.ki, kd: s.controller.gains.kd }
    }

    #[test]
    fn the_design_gap_re_designs_the_gains() {
        let at4 = load(&[]);
        let at2 = load(&[("controller.design.gap_mm", "2.0")]);
        let want = super::super::design::fastest_at(&at2.design_model(), 2.0).gains;
        assert_eq!(gains(&at2), want);
        assert_ne!(gains(&at2), gains(&at4));
        // Designed for a smaller gap the gains are smaller (the plant gain ∝ 1/Y₀).
        assert!(at2.controller.gains.kd < at4.controller.gains.kd);
    }

    #[test]
    fn given_gains_override_the_design_key_by_key_and_the_rates_follow_the_gains() {
        let d = load(&[("controller.design.method", "pole-ratio"), ("controller.design.pole_ratio", "1.5")]);
        let s = load(&[
            ("controller.design.method", "pole-ratio"),
            ("controller.design.pole_ratio", "1.5"),
            ("controller.gains.kp", "2.5"),
        ]);
        assert_eq!(s.controller.gains.kp, 2.5);
        assert_eq!((s.controller.gains.ki, s.controller.gains.kd), (d.controller.gains.ki, d.controller.gains.kd));
        assert_eq!(s.controller.tuning.eta_p, RELATIVE_TUNING_RATE * 2.5);
        assert_eq!(s.controller.tuning.eta_d, RELATIVE_TUNING_RATE * d.controller.gains.kd);
        let t = load(&[("controller.tuning.eta_i", "0.5")]);
        assert_eq!(t.controller.tuning.eta_i, 0.5);
        // rbf-pid and pid start from the same gains.
        assert_eq!(s.controller_params(true).gains, s.controller_params(false).gains);
    }

    #[test]
    fn the_design_includes_the_computation_delay() {
        let none = load(&[]);
        let delayed = load(&[("sim.computation_delay_s", "0.0005")]);
        assert_eq!(delayed.design_model().delay_s, 0.0005);
        assert_eq!(none.design_model().delay_s, 0.0);
        assert_ne!(gains(&delayed), gains(&none));
        // The delayed design is stable on the delayed loop at its design gap.
        assert!(delayed.design_model().spectral_radius(&gains(&delayed), 4.0) < 1.0);
    }

    #[test]
    fn the_default_noise_is_the_datasheet_repeatability_as_a_three_sigma_bound() {
        assert!((MaglevSensorConfig::default().noise_v_rms - 4.57e-3 / 3.0).abs() < 1e-12);
    }

    #[test]
    fn bad_design_keys_are_rejected_with_their_key() {
        for (k, v) in [
            ("controller.design.method", "fastest"),
            ("controller.design.pole_ratio", "0"),
            ("controller.design.gap_mm", "9"),
            ("controller.design.gaps_mm", "[]"),
        ] {
            let ov = vec![(k.to_string(), v.to_string())];
            let e = crate::OWN.load("maglev-positioning", &ov).unwrap_err().to_string();
            assert!(e.contains(k.rsplit('.').next().unwrap()), "{k}={v}: {e}");
        }
    }

    /// A voltage-driven rig: paper B's ball, a 10 Ω coil, a 60 V amplifier.
    const VOLTAGE: [(&str, &str); 5] = [
        ("plant.drive", "voltage"),
        ("plant.coil_resistance_ohm", "10.0"),
        ("plant.rail_v", "60.0"),
        ("actuator.voltage_gain_v_per_v", "6.0"),
        ("controller.design.plant", "scenario"),
    ];

    #[test]
    fn a_voltage_drive_biases_at_r_i0_over_gv_and_is_designed_on_its_own_plant() {
        let s = load(&VOLTAGE);
        assert_eq!(s.plant.params().drive, neuroctl_core::plants::maglev::Drive::Voltage);
        let i0 = neuroctl_core::plants::maglev::Maglev::new(s.plant.params()).equilibrium_current(4e-3);
        assert!((s.controller.bias_v - 10.0 * i0 / 6.0).abs() < 1e-12, "{}", s.controller.bias_v);
        assert_eq!(s.controller.constant.dac_v, s.controller.bias_v);
        let m = s.design_model();
        assert_eq!((m.input_gain(), m.dc_current_gain()), (6.0, 0.6));
        // The designed gains stabilize the sampled loop at the design gap.
        let g = neuroctl_core::control::pid::PidGains {
            kp: s.controller.gains.kp,
            ki: s.controller.gains.ki,
            kd: s.controller.gains.kd,
        };
        assert!(m.spectral_radius(&g, 4.0) < 1.0);
        // Paper B's amplifier-designed gains do not on this rig.
        let paper = MaglevControllerConfig::default().gains;
        let pg = neuroctl_core::control::pid::PidGains { kp: paper.kp, ki: paper.ki, kd: paper.kd };
        assert!(m.spectral_radius(&pg, 4.0) > 1.0);
        // The default G_v is the rail over the DAC's top.
        let d = load(&VOLTAGE[..3]);
        assert_eq!(d.actuator.input_gain(&d.plant), 6.0);
    }

    #[test]
    fn the_new_keys_are_not_shown_at_their_defaults() {
        let t = neuroctl_sim::SystemScenario::body_toml(&load(&[])).unwrap();
        assert!(!t.contains("drive") && !t.contains("voltage_gain") && !t.contains("plant = "), "{t}");
        let t = neuroctl_sim::SystemScenario::body_toml(&load(&VOLTAGE)).unwrap();
        assert!(t.contains("drive = \"voltage\"") && t.contains("plant = \"scenario\""), "{t}");
    }
}
