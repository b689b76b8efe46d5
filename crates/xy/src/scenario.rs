//! The scenario schema of paper A (`meta.system = "xy-table"`, docs/paper-a-xy-table.md).
//!
//! ```toml
//! [meta]             name, title, paper, reproduces, system, controller
//! [sim]              dt_s, n_sub (4), duration_s, seed, computation_delay_s (docs/estimates.md#a2)
//! [plant.x], [plant.y]   docs/paper-a-xy-table.md#axis-parameters + friction (eq. 4), DAC,
//!                    and the off-by-default rig options (two-mass axis, drive dead-band and
//!                    offset, encoder on the motor shaft) per axis
//! [plant.coupling]   κ_a, κ_v, T_rip
//! [[plant.loads]]    load steps: axis, t_s, torque_nm
//! [reference.circle] or [reference.window]        docs/paper-a-xy-table.md#reference-contours
//! [controller]       shared settings; [controller.x], [controller.y]: α, K_s, λ and the
//!                    network input scales (computed by their rule unless given)
//! ```
//!
//! Each axis has its own defaults (paper eq. 5 for x, eq. 6 for y), so a
//! partial `[plant.y]` or `[controller.y]` fills the rest from y's values.

use serde::{Deserialize, Serialize};

use neuroctl_core::control::robust::{dead_zone_width, Leakage, Resolution, DEFAULT_PROJECTION_BAND};
use neuroctl_core::control::rrnn_smc::{AxisControllerParams, AxisRobust, Law};
use neuroctl_core::plants::xy_table::{AxisParams, ComplianceParams, CouplingParams, FrictionParams, XyTableParams};
use neuroctl_core::reference::{Circle, Contour, ContourPoint, Window, WindowVariant};
use neuroctl_sim::error::check::Limits;
use neuroctl_sim::error::{check::*, Invalid};
use neuroctl_sim::robust::{BoundSetting, SaturationSetting};
use neuroctl_sim::scenario::{Deser, Meta, SimConfig, SimDefaults, Source};
use neuroctl_sim::system::Scenario;

/// Paper A's computation time τ (s) *(est.)*: the paper's PC reads both
/// encoders, computes both axes' laws and writes both DAC channels inside
/// one 1 ms subroutine, so the commands reach the drives τ after the sample
/// (docs/estimates.md#a2 gives the itemized budget and its range).
pub const PAPER_A_COMPUTATION_DELAY_S: f64 = 0.1e-3;

/// Paper A's `[sim]` defaults: 4 sub-steps and the computation time of the
/// paper's control subroutine ([`PAPER_A_COMPUTATION_DELAY_S`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct XySim;
impl SimDefaults for XySim {
    const N_SUB: u32 = 4;
    const DURATION_S: f64 = 20.0;
    const DELAY_S: f64 = PAPER_A_COMPUTATION_DELAY_S;
}

/// Where an axis' encoder reads (docs/paper-a-xy-table.md#rig-options).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EncoderOn {
    /// The table position (the default; the same as the motor on a rigid axis).
    #[default]
    Table,
    /// The motor shaft (differs from the table on a two-mass axis).
    Motor,
}

/// Which axis a per-axis section belongs to, for its defaults.
pub trait AxisSide {
    /// True for the y axis.
    const Y: bool;
}

/// The x axis marker.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct XAxis;
impl AxisSide for XAxis {
    const Y: bool = false;
}

/// The y axis marker.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct YAxis;
impl AxisSide for YAxis {
    const Y: bool = true;
}

/// `[plant.x]` or `[plant.y]`, with that axis' defaults.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default, bound = "")]
pub struct AxisConfig<A: AxisSide> {
    /// K_t (N·m/A).
    pub kt_nm_per_a: f64,
    /// J (N·m·s²).
    pub inertia_kg_m2: f64,
    /// B (N·m·s/rad).
    pub damping_nm_s_per_rad: f64,
    /// Screw lead (mm/rev).
    pub lead_mm: f64,
    /// Travel (mm).
    pub travel_mm: f64,
    /// Torque-loop lag (ms) *(est.)*.
    pub torque_lag_ms: f64,
    /// Drive current limit (A): 3.96 A = 3.8 N·m.
    pub current_limit_a: f64,
    /// Encoder resolution at the table (µm).
    pub encoder_um: f64,
    /// F_c (N·m) *(est.)*.
    pub coulomb_nm: f64,
    /// F_s (N·m) *(est.)*.
    pub static_nm: f64,
    /// ω_s (rad/s) *(est.)*.
    pub stribeck_rad_s: f64,
    /// K_v (N·m·s/rad) *(est.)*.
    pub viscous_nm_s_per_rad: f64,
    /// ω_c of the smooth sign (rad/s).
    pub smooth_sign_rad_s: f64,
    /// DAC resolution (bits) of the current command *(est.)*; 0 disables the
    /// quantization (docs/estimates.md#a31).
    pub dac_bits: u32,
    /// The DAC's bipolar span ±V (V) *(est.)*.
    pub dac_span_v: f64,
    /// The drive's analog torque-command voltage at the current limit (V):
    /// MR-J2S torque mode, maximum torque at ±8 V.
    pub drive_v_at_limit: f64,
    /// Drive dead-band on the current command (A), 0 = off (rig option).
    pub current_deadband_a: f64,
    /// Drive offset added to the current command (A), 0 = off (rig option).
    pub current_offset_a: f64,
    /// f_r of the two-mass axis (Hz); 0 = the rigid axis (rig option).
    pub resonance_hz: f64,
    /// ρ = J_l/J of the two-mass axis (used when `resonance_hz` > 0).
    pub table_inertia_frac: f64,
    /// ζ_r of the two-mass resonance (used when `resonance_hz` > 0).
    pub resonance_damping: f64,
    /// Where the encoder reads ("table" or "motor").
    pub encoder_on: EncoderOn,
    #[serde(skip)]
    _axis: std::marker::PhantomData<A>,
}

impl<A: AxisSide> Default for AxisConfig<A> {
    fn default() -> Self {
        let a = if A::Y { AxisParams::<f64>::paper_y() } else { AxisParams::<f64>::paper_x() };
        Self::from_params(&a)
    }
}

impl<A: AxisSide> AxisConfig<A> {
    fn from_params(a: &AxisParams<f64>) -> Self {
        Self {
            kt_nm_per_a: a.kt_nm_per_a,
            inertia_kg_m2: a.inertia_kg_m2,
            damping_nm_s_per_rad: a.damping_nm_s_per_rad,
            lead_mm: a.lead_m * 1e3,
            travel_mm: a.travel_m * 1e3,
            torque_lag_ms: a.torque_lag_s * 1e3,
            current_limit_a: 3.8 / a.kt_nm_per_a,
            encoder_um: 1.0,
            coulomb_nm: a.friction.coulomb_nm,
            static_nm: a.friction.static_nm,
            stribeck_rad_s: a.friction.stribeck_rad_s,
            viscous_nm_s_per_rad: a.friction.viscous_nm_s_per_rad,
            smooth_sign_rad_s: a.friction.smooth_sign_rad_s,
            dac_bits: 12,
            dac_span_v: 10.0,
            drive_v_at_limit: 8.0,
            current_deadband_a: 0.0,
            current_offset_a: 0.0,
            resonance_hz: 0.0,
            table_inertia_frac: 0.5,
            resonance_damping: 0.05,
            encoder_on: EncoderOn::Table,
            _axis: std::marker::PhantomData,
        }
    }

    /// The current command of one DAC code (A); 0 when the DAC is off.
    pub fn dac_step_a(&self) -> f64 {
        if self.dac_bits == 0 {
            return 0.0;
        }
        2.0 * self.dac_span_v / (1u64 << self.dac_bits) as f64 * self.current_limit_a / self.drive_v_at_limit
    }

    /// The two-mass compliance, if on.
    pub fn compliance(&self) -> Option<ComplianceParams<f64>> {
        (self.resonance_hz > 0.0).then_some(ComplianceParams {
            resonance_hz: self.resonance_hz,
            table_inertia_frac: self.table_inertia_frac,
            damping_ratio: self.resonance_damping,
        })
    }

    /// The core axis parameters (SI).
    pub fn params(&self) -> AxisParams<f64> {
        AxisParams {
            kt_nm_per_a: self.kt_nm_per_a,
            inertia_kg_m2: self.inertia_kg_m2,
            damping_nm_s_per_rad: self.damping_nm_s_per_rad,
            lead_m: self.lead_mm * 1e-3,
            travel_m: self.travel_mm * 1e-3,
            torque_lag_s: self.torque_lag_ms * 1e-3,
            friction: FrictionParams {
                coulomb_nm: self.coulomb_nm,
                static_nm: self.static_nm,
                stribeck_rad_s: self.stribeck_rad_s,
                viscous_nm_s_per_rad: self.viscous_nm_s_per_rad,
                smooth_sign_rad_s: self.smooth_sign_rad_s,
            },
            compliance: self.compliance(),
        }
    }

    /// Motor angle of one encoder count (rad).
    pub fn encoder_rad(&self) -> f64 {
        self.encoder_um * 1e-6 * 2.0 * std::f64::consts::PI / (self.lead_mm * 1e-3)
    }

    /// The axis' stiffest linear mode (1/s) and the key that sets it: the
    /// torque-loop lag 1/τ (a zero lag is the core's 1 µs), the viscous
    /// decay (B + K_v)/J of the body carrying the friction, or the two-mass
    /// mode ω_r (ζ_r + √(ζ_r² − 1) when overdamped). The smooth sign's slope
    /// F_s/(ω_c J) is not counted: it is a bounded regularization of sgn,
    /// ±F_s over |ω| < 20 ω_c, and RK4 beyond its linear limit only
    /// chatters within that band (docs/estimates.md#a8).
    pub fn stiffest_mode(&self, axis: &str) -> (f64, String) {
        use neuroctl_sim::error::num;
        let lag = 1.0 / (self.torque_lag_ms * 1e-3).max(1e-6);
        let j = self.inertia_kg_m2;
        let (viscous, resonance) = match self.compliance() {
            None => ((self.damping_nm_s_per_rad + self.viscous_nm_s_per_rad) / j, 0.0),
            Some(c) => {
                let rho = c.table_inertia_frac;
                let motor = self.damping_nm_s_per_rad / j;
                let table = (rho * self.damping_nm_s_per_rad + self.viscous_nm_s_per_rad) / (rho * j);
                let z = c.damping_ratio;
                let w = 2.0 * std::f64::consts::PI * c.resonance_hz;
                (motor.max(table), w * (z + (z * z - 1.0).max(0.0).sqrt()))
            }
        };
        let k = |f: &str, v: f64| format!("plant.{axis}.{f} = {}", num(v));
        if lag >= viscous && lag >= resonance {
            (lag, format!("{} (the torque-loop lag)", k("torque_lag_ms", self.torque_lag_ms)))
        } else if resonance >= viscous {
            (resonance, format!("{} (the two-mass mode)", k("resonance_hz", self.resonance_hz)))
        } else {
            (viscous, format!("{} (the viscous decay (B + K_v)/J)", k("inertia_kg_m2", j)))
        }
    }

    fn validate(&self, axis: &str) -> Result<(), Invalid> {
        let k = |f: &str| format!("plant.{axis}.{f}");
        bounded(
            &k("kt_nm_per_a"),
            self.kt_nm_per_a,
            &Limits::above(0.0, 100.0, "N·m/A", "a servo motor's torque constant; paper A: 0.96"),
        )?;
        bounded(
            &k("inertia_kg_m2"),
            self.inertia_kg_m2,
            &Limits::above(0.0, 10.0, "N·m·s²", "a drive-level inertia; paper A: 2.9e-3"),
        )?;
        bounded(
            &k("damping_nm_s_per_rad"),
            self.damping_nm_s_per_rad,
            &Limits::closed(0.0, 100.0, "N·m·s/rad", "paper A: 0.1"),
        )?;
        range(&k("lead_mm"), self.lead_mm, 0.1, 100.0)?;
        range(&k("travel_mm"), self.travel_mm, 1.0, 1e4)?;
        bounded(
            &k("torque_lag_ms"),
            self.torque_lag_ms,
            &Limits::closed(0.0, 100.0, "ms", "a drive's torque-loop lag; estimate 0 … 1 ms, 0 = eq. 1"),
        )?;
        bounded(
            &k("current_limit_a"),
            self.current_limit_a,
            &Limits::above(0.0, 1e3, "A", "a drive's current limit; paper A: 3.96 A"),
        )?;
        finite(&k("encoder_um"), self.encoder_um)?;
        if self.encoder_um != 0.0 && !(1e-3..=1e3).contains(&self.encoder_um) {
            return Err(Invalid::new(
                &k("encoder_um"),
                self.encoder_um,
                "must be 0 (an ideal encoder) or in [0.001, 1000] µm (an encoder count: 1 nm … 1 mm; paper A: 1 µm)",
            ));
        }
        let friction = Limits::closed(0.0, 100.0, "N·m", "a friction torque; estimate 0.04 … 0.36");
        bounded(&k("coulomb_nm"), self.coulomb_nm, &friction)?;
        bounded(&k("static_nm"), self.static_nm, &friction)?;
        if self.static_nm < self.coulomb_nm {
            return Err(Invalid::new(
                &k("static_nm"),
                self.static_nm,
                &format!(
                    "must be ≥ plant.{axis}.coulomb_nm = {} (breakaway friction F_s ≥ F_c)",
                    neuroctl_sim::error::num(self.coulomb_nm)
                ),
            ));
        }
        bounded(
            &k("stribeck_rad_s"),
            self.stribeck_rad_s,
            &Limits::closed(1e-6, 1e3, "rad/s", "a Stribeck velocity; estimate 0.26 … 2.36"),
        )?;
        range(&k("viscous_nm_s_per_rad"), self.viscous_nm_s_per_rad, 0.0, 100.0)?;
        bounded(
            &k("smooth_sign_rad_s"),
            self.smooth_sign_rad_s,
            &Limits::closed(1e-6, 10.0, "rad/s", "the smooth sign's velocity; estimate 0.0039 … 0.078"),
        )?;
        int_range(&k("dac_bits"), self.dac_bits as i64, 0, 24)?;
        range(&k("dac_span_v"), self.dac_span_v, 0.1, 100.0)?;
        range(&k("drive_v_at_limit"), self.drive_v_at_limit, 0.1, 100.0)?;
        range(&k("current_deadband_a"), self.current_deadband_a, 0.0, self.current_limit_a)?;
        range(&k("current_offset_a"), self.current_offset_a, -self.current_limit_a, self.current_limit_a)?;
        range(&k("resonance_hz"), self.resonance_hz, 0.0, 1e5)?;
        range(&k("table_inertia_frac"), self.table_inertia_frac, 0.01, 0.99)?;
        range(&k("resonance_damping"), self.resonance_damping, 0.0, 10.0)?;
        if self.resonance_hz > 0.0 && self.resonance_hz < 1.0 {
            return Err(Invalid::new(&k("resonance_hz"), self.resonance_hz, "must be 0 (rigid) or ≥ 1 Hz"));
        }
        Ok(())
    }
}

/// `[plant.coupling]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CouplingConfig {
    /// κ_a.
    pub kappa_a: f64,
    /// κ_v.
    pub kappa_v: f64,
    /// T_rip (N·m).
    pub ripple_nm: f64,
}

impl Default for CouplingConfig {
    fn default() -> Self {
        let c = CouplingParams::<f64>::default();
        Self { kappa_a: c.kappa_a, kappa_v: c.kappa_v, ripple_nm: c.ripple_nm }
    }
}

/// Which axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    /// x.
    X,
    /// y.
    Y,
}

/// One `[[plant.loads]]` entry: a load-torque step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoadStep {
    /// The axis it acts on.
    pub axis: Axis,
    /// When it starts (s).
    pub t_s: f64,
    /// The torque added from then on (N·m).
    pub torque_nm: f64,
}

/// `[plant]`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct XyPlantConfig {
    /// The x axis.
    pub x: AxisConfig<XAxis>,
    /// The y axis.
    pub y: AxisConfig<YAxis>,
    /// Coupling.
    pub coupling: CouplingConfig,
    /// Load steps T_ext(t).
    pub loads: Vec<LoadStep>,
}

impl XyPlantConfig {
    /// The core plant parameters.
    pub fn params(&self) -> XyTableParams<f64> {
        XyTableParams {
            x: self.x.params(),
            y: self.y.params(),
            coupling: CouplingParams {
                kappa_a: self.coupling.kappa_a,
                kappa_v: self.coupling.kappa_v,
                ripple_nm: self.coupling.ripple_nm,
            },
        }
    }

    /// T_ext on both axes at time t (N·m).
    pub fn loads_at(&self, t: f64) -> [f64; 2] {
        loads_at(&self.loads, t)
    }
}

/// T_ext on both axes at time t (N·m): the sum of the steps started by t.
pub fn loads_at(loads: &[LoadStep], t: f64) -> [f64; 2] {
    let mut out = [0.0; 2];
    for l in loads {
        if t >= l.t_s {
            out[l.axis as usize] += l.torque_nm;
        }
    }
    out
}

/// `[reference.circle]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CircleConfig {
    /// R (mm).
    pub radius_mm: f64,
    /// ω_c (rad/s).
    pub omega_rad_s: f64,
    /// Turns.
    pub turns: f64,
    /// Centre on the table (mm).
    #[serde(deserialize_with = "neuroctl_sim::scenario::exact::array")]
    pub centre_mm: [f64; 2],
}

impl Default for CircleConfig {
    fn default() -> Self {
        Self { radius_mm: 20.0, omega_rad_s: 0.5, turns: 2.0, centre_mm: [107.5, 59.0] }
    }
}

/// `[reference.window]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WindowConfig {
    /// t (s).
    pub segment_time_s: f64,
    /// L (mm).
    pub length_mm: f64,
    /// Cycles.
    pub cycles: f64,
    /// The window's first point on the table (mm).
    #[serde(deserialize_with = "neuroctl_sim::scenario::exact::array")]
    pub origin_mm: [f64; 2],
    /// The reading of eqs. (52)–(69): "printed" (default) or "rounded".
    pub variant: WindowReading,
}

/// `reference.window.variant` (docs/paper-a-xy-table.md#window).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum WindowReading {
    /// Eqs. (52)–(69) as printed, segment i's sign corrected (concave corners).
    #[default]
    Printed,
    /// All four arcs reversed: a rounded square.
    Rounded,
}

impl Default for WindowConfig {
    fn default() -> Self {
        let l = 20.0;
        let rw = l / std::f64::consts::PI;
        // Centred in the travel: the window spans x ∈ [0, 2R + 2L], y ∈ ±(L + R).
        Self {
            segment_time_s: 2.0,
            length_mm: l,
            cycles: 1.0,
            origin_mm: [107.5 - (rw + l), 59.0],
            variant: WindowReading::Printed,
        }
    }
}

/// `[reference]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub enum XyReference {
    /// Circle.
    Circle(CircleConfig),
    /// Window.
    Window(WindowConfig),
}

/// A contour placed on the table.
#[derive(Debug, Clone, Copy)]
pub enum PlacedContour {
    /// Circle about its centre.
    Circle(Circle<f64>, [f64; 2]),
    /// Window from its origin.
    Window(Window<f64>, [f64; 2]),
}

impl PlacedContour {
    /// Table position (m), velocity and acceleration at t.
    pub fn at(&self, t: f64) -> ContourPoint<f64> {
        let (mut p, o) = match self {
            PlacedContour::Circle(c, o) => (c.at(t), *o),
            PlacedContour::Window(w, o) => (w.at(t), *o),
        };
        p.pos[0] += o[0];
        p.pos[1] += o[1];
        p
    }

    /// When the contour ends (s).
    pub fn duration(&self) -> f64 {
        match self {
            PlacedContour::Circle(c, _) => c.duration(),
            PlacedContour::Window(w, _) => w.duration(),
        }
    }

    /// One cycle: a turn of the circle, a lap of the window (s).
    pub fn cycle_s(&self) -> f64 {
        match self {
            PlacedContour::Circle(c, _) => 2.0 * std::f64::consts::PI / c.omega_rad_s,
            PlacedContour::Window(w, _) => w.period(),
        }
    }

    /// The peak axis speed (m/s): R ω_c for the circle, L/t for the window.
    pub fn peak_speed_m_s(&self) -> f64 {
        match self {
            PlacedContour::Circle(c, _) => c.radius_m * c.omega_rad_s,
            PlacedContour::Window(w, _) => w.length_m / w.segment_time_s,
        }
    }
}

impl XyReference {
    /// The contour in SI, placed on the table.
    pub fn contour(&self) -> PlacedContour {
        match self {
            XyReference::Circle(c) => PlacedContour::Circle(
                Circle { radius_m: c.radius_mm * 1e-3, omega_rad_s: c.omega_rad_s, turns: c.turns },
                [c.centre_mm[0] * 1e-3, c.centre_mm[1] * 1e-3],
            ),
            XyReference::Window(w) => PlacedContour::Window(
                Window {
                    segment_time_s: w.segment_time_s,
                    length_m: w.length_mm * 1e-3,
                    cycles: w.cycles,
                    variant: match w.variant {
                        WindowReading::Printed => WindowVariant::Printed,
                        WindowReading::Rounded => WindowVariant::Rounded,
                    },
                },
                [w.origin_mm[0] * 1e-3, w.origin_mm[1] * 1e-3],
            ),
        }
    }

    /// Bounding box (mm): [[x_min, x_max], [y_min, y_max]].
    pub fn bounds_mm(&self) -> [[f64; 2]; 2] {
        match self {
            XyReference::Circle(c) => [
                [c.centre_mm[0] - c.radius_mm, c.centre_mm[0] + c.radius_mm],
                [c.centre_mm[1] - c.radius_mm, c.centre_mm[1] + c.radius_mm],
            ],
            XyReference::Window(w) => {
                let rw = w.length_mm / std::f64::consts::PI;
                [
                    [w.origin_mm[0], w.origin_mm[0] + 2.0 * (rw + w.length_mm)],
                    [w.origin_mm[1] - (rw + w.length_mm), w.origin_mm[1] + (rw + w.length_mm)],
                ]
            }
        }
    }
}

/// Which rates the network uses (docs/paper-a-xy-table.md#variants).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RateSet {
    /// The per-axis α of `[controller.x]`, `[controller.y]` (the paper's RRNN rates).
    Paper,
    /// The paper's separate RNN-baseline rates η = (2.1, 4.0, 4.0, 0.7, 2.0), both axes.
    RnnBaseline,
}

/// The paper's RNN-baseline rates.
pub const RNN_BASELINE_RATES: [f64; 5] = [2.1, 4.0, 4.0, 0.7, 2.0];

/// `[controller.x]` / `[controller.y]`, with that axis' paper values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default, bound = "")]
pub struct AxisControllerConfig<A: AxisSide> {
    /// α1 … α5.
    #[serde(deserialize_with = "neuroctl_sim::scenario::exact::array")]
    pub alpha: [f64; 5],
    /// K_s (A per rad/s).
    pub ks: f64,
    /// λ (1/s).
    pub lambda_per_s: f64,
    /// e_scale, the network's input scale of e, as table travel (µm)
    /// *(est.)*; when not given, the rule of docs/estimates.md#a23:
    /// U_max / (2λK_s), the error at which the 2λK_s e term of K_s S alone
    /// reaches the current limit.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub e_scale_um: Option<f64>,
    /// ė_scale, the input scale of ė, as table speed (mm/s) *(est.)*; when
    /// not given, U_max / K_s (docs/estimates.md#a24).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub edot_scale_mm_s: Option<f64>,
    /// d₀, the dead zone on this axis' S (rad/s); when not given,
    /// `controller.robust.dead_zone` times the resolution rule
    /// ([`XyScenario::dead_zone_rule_rad_s`]: the largest |S| one encoder
    /// count can make through the controller's own filters).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dead_zone_rad_s: Option<f64>,
    /// σ of this axis' σ-modification (1/s); when not given,
    /// `controller.robust.sigma` times the rule
    /// ([`XyScenario::sigma_rule_per_s`]: a decade below the network's
    /// learning rate).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sigma_per_s: Option<f64>,
    /// σ_e of this axis' e-modification (1/rad: a leak of σ_e |S|); when
    /// not given, `controller.robust.e_sigma` times the rule (σ's rule over
    /// the dead-zone rule's d₀).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub e_sigma_per_rad: Option<f64>,
    #[serde(skip)]
    _axis: std::marker::PhantomData<A>,
}

impl<A: AxisSide> Default for AxisControllerConfig<A> {
    fn default() -> Self {
        let (alpha, ks, lambda_per_s) = if A::Y {
            ([0.75, 0.005, 0.001, 0.001, 0.21], 0.75, 90.0)
        } else {
            ([0.9, 0.007, 0.001, 0.01, 0.02], 0.55, 60.0)
        };
        Self {
            alpha,
            ks,
            lambda_per_s,
            e_scale_um: None,
            edot_scale_mm_s: None,
            dead_zone_rad_s: None,
            sigma_per_s: None,
            e_sigma_per_rad: None,
            _axis: std::marker::PhantomData,
        }
    }
}

/// The range of a network input scale e_scale_um (µm).
pub const E_SCALE_LIMITS: Limits = Limits::closed(1e-3, 1e9, "µm", "a position error scale");
/// The range of a network input scale edot_scale_mm_s (mm/s).
pub const EDOT_SCALE_LIMITS: Limits = Limits::closed(1e-6, 1e9, "mm/s", "a speed scale");

/// The rule of docs/estimates.md#a23–a24 for the network's input scales of
/// one axis: the ranges of e and ė over which each term of K_s S alone
/// stays within the current limit, e_scale = U_max/(2λK_s) and
/// ė_scale = U_max/K_s, as table travel (µm) and speed (mm/s). `None` if
/// K_s λ = 0.
pub fn input_scale_rule(u_max_a: f64, ks: f64, lambda_per_s: f64, lead_mm: f64) -> Option<(f64, f64)> {
    if !(ks > 0.0 && lambda_per_s > 0.0) {
        return None;
    }
    let um_per_rad = lead_mm * 1e3 / (2.0 * std::f64::consts::PI);
    let e_rad = u_max_a / (2.0 * lambda_per_s * ks);
    let edot_rad_s = u_max_a / ks;
    Some((e_rad * um_per_rad, edot_rad_s * um_per_rad * 1e-3))
}

/// How many times slower than the network's learning rate ω_a the
/// σ-modification's leak is by its rule (docs/robust-adaptation.md#leakage):
/// one decade, the usual separation of time scales.
pub const LEAK_TIME_SCALE_RATIO: f64 = 10.0;

/// How many times the sliding-surface bandwidth the ė filter's cutoff is
/// (docs/estimates.md#a22): a measurement filter five times faster than the
/// loop it serves adds little phase at that loop's bandwidth (atan(1/5) =
/// 11°).
pub const VELOCITY_FILTER_BANDWIDTH_RATIO: f64 = 5.0;

/// The ė filter's cutoff (Hz) by the rule of docs/estimates.md#a22:
/// [`VELOCITY_FILTER_BANDWIDTH_RATIO`] times the faster axis' sliding-surface
/// bandwidth |A_n − B_n K_s| / 2π (eq. 24) with the paper's nominal model and
/// gains: 5 × 294.4 / 2π = 234.3 Hz (the y axis; x: 216.7 rad/s).
pub fn velocity_filter_rule_hz() -> f64 {
    let bandwidth = |a: AxisParams<f64>, ks: f64| (a.a_n() - a.b_n() * ks).abs() / (2.0 * std::f64::consts::PI);
    let x = bandwidth(AxisParams::paper_x(), AxisControllerConfig::<XAxis>::default().ks);
    let y = bandwidth(AxisParams::paper_y(), AxisControllerConfig::<YAxis>::default().ks);
    VELOCITY_FILTER_BANDWIDTH_RATIO * x.max(y)
}

/// `[controller]` for paper A.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct XyControllerConfig {
    /// Which rate set the network uses.
    pub rate_set: RateSet,
    /// Read the rates per sample instead of per second.
    pub per_sample_rates: bool,
    /// Encoder-velocity filter cutoff (Hz) *(est.)*, docs/estimates.md#a22.
    pub velocity_filter_hz: f64,
    /// δ_min.
    pub delta_min: f64,
    /// r_max.
    pub r_max: f64,
    /// Add the nominal-model computed-torque feedforward (eq. 19).
    pub model_feedforward: bool,
    /// The x axis.
    pub x: AxisControllerConfig<XAxis>,
    /// The y axis.
    pub y: AxisControllerConfig<YAxis>,
    /// The robust modifications of the adaptation, both axes
    /// (docs/robust-adaptation.md); all off by default.
    pub robust: XyRobustConfig,
}

/// `[controller.robust]` for paper A: the robust modifications of
/// `neuroctl_core::control::rrnn_smc::AxisRobust` on both axes, all off by
/// default (the paper's laws).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct XyRobustConfig {
    /// σ-modification as a multiple of its rule (1: the rule, 0: off):
    /// every adapted parameter returns to its initial value at σ under zero
    /// error; an axis' `sigma_per_s` overrides it.
    pub sigma: f64,
    /// e-modification as a multiple of its rule (1: the rule, 0: off): a leak
    /// of σ_e |S|; an axis' `e_sigma_per_rad` overrides it.
    pub e_sigma: f64,
    /// The dead zone on S as a multiple of the resolution rule (1: the rule,
    /// 0: off); an axis' `dead_zone_rad_s` overrides it.
    pub dead_zone: f64,
    /// What the adaptation and ∫e do while |U| is at the current limit.
    pub saturation: SaturationSetting,
    /// How each |Φ_k| ≤ U_max is kept.
    pub phi_bound: BoundSetting,
    /// How |Ĥ| ≤ U_max is kept.
    pub h_bound: BoundSetting,
    /// How each |r_k| ≤ r_max is kept.
    pub r_bound: BoundSetting,
    /// How each δ_ik ≥ δ_min is kept.
    pub delta_bound: BoundSetting,
    /// The projection's band, a fraction of each set's scale.
    pub projection_band: f64,
}

impl Default for XyRobustConfig {
    fn default() -> Self {
        Self {
            sigma: 0.0,
            e_sigma: 0.0,
            dead_zone: 0.0,
            saturation: SaturationSetting::Ignore,
            phi_bound: BoundSetting::Clamp,
            h_bound: BoundSetting::Clamp,
            r_bound: BoundSetting::Clamp,
            delta_bound: BoundSetting::Clamp,
            projection_band: DEFAULT_PROJECTION_BAND,
        }
    }
}

impl Default for XyControllerConfig {
    fn default() -> Self {
        Self {
            rate_set: RateSet::Paper,
            per_sample_rates: false,
            velocity_filter_hz: velocity_filter_rule_hz(),
            delta_min: 0.05,
            r_max: 1.0,
            model_feedforward: false,
            x: AxisControllerConfig::default(),
            y: AxisControllerConfig::default(),
            robust: XyRobustConfig::default(),
        }
    }
}

/// `[faults]` for the X-Y table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct XyFaults {
    /// An axis at a travel end is a fault (the stop is still modelled).
    pub travel_end_is_fault: bool,
    /// A drive held at its current limit for longer than this is a fault
    /// (s); 0 disables the check.
    pub max_saturation_s: f64,
    /// Fault injection: the x encoder returns NaN from this time on (s).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sensor_nan_at_s: Option<f64>,
}

impl Default for XyFaults {
    fn default() -> Self {
        Self { travel_end_is_fault: true, max_saturation_s: 0.0, sensor_nan_at_s: None }
    }
}

/// A paper A scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct XyScenario {
    /// `[meta]`.
    pub meta: Meta,
    /// `[sim]`.
    #[serde(default)]
    pub sim: SimConfig<XySim>,
    /// `[plant]`.
    #[serde(default)]
    pub plant: XyPlantConfig,
    /// `[reference]`.
    pub reference: XyReference,
    /// `[controller]`.
    #[serde(default)]
    pub controller: XyControllerConfig,
    /// `[faults]`.
    #[serde(default)]
    pub faults: XyFaults,
}

impl XyScenario {
    /// The core parameters of axis `axis` (0 = x, 1 = y) for controller `law`.
    /// The nominal model (A_n, B_n) is the paper's eq. (5)/(6), not the
    /// scenario's (possibly varied) plant.
    pub fn axis_controller(&self, axis: usize, law: Law) -> AxisControllerParams<f64> {
        let c = &self.controller;
        let (alpha, ks, lambda, nominal, lead) = if axis == 0 {
            (c.x.alpha, c.x.ks, c.x.lambda_per_s, AxisParams::<f64>::paper_x(), self.plant.x.lead_mm * 1e-3)
        } else {
            (c.y.alpha, c.y.ks, c.y.lambda_per_s, AxisParams::<f64>::paper_y(), self.plant.y.lead_mm * 1e-3)
        };
        let (e_scale_um, edot_scale_mm_s) = self.input_scales(axis);
        let alpha = match c.rate_set {
            RateSet::Paper => alpha,
            RateSet::RnnBaseline => RNN_BASELINE_RATES,
        };
        let limit = if axis == 0 { self.plant.x.current_limit_a } else { self.plant.y.current_limit_a };
        let rad_per_m = 2.0 * std::f64::consts::PI / lead;
        AxisControllerParams {
            dt_s: self.sim.dt_s,
            law,
            lambda_per_s: lambda,
            ks,
            alpha,
            per_sample_rates: c.per_sample_rates,
            e_scale_rad: e_scale_um * 1e-6 * rad_per_m,
            edot_scale_rad_s: edot_scale_mm_s * 1e-3 * rad_per_m,
            u_max_a: limit,
            delta_min: c.delta_min,
            r_max: c.r_max,
            velocity_filter_hz: c.velocity_filter_hz,
            model_feedforward: c.model_feedforward,
            a_n: nominal.a_n(),
            b_n: nominal.b_n(),
            robust: self.axis_robust(axis),
        }
    }

    /// The robust settings of axis `axis` from `[controller.robust]`, with
    /// the axis' dead zone (given, or by the rule).
    fn axis_robust(&self, axis: usize) -> AxisRobust<f64> {
        let r = &self.controller.robust;
        let (d0, sigma, e_sigma) = if axis == 0 {
            let c = &self.controller.x;
            (c.dead_zone_rad_s, c.sigma_per_s, c.e_sigma_per_rad)
        } else {
            let c = &self.controller.y;
            (c.dead_zone_rad_s, c.sigma_per_s, c.e_sigma_per_rad)
        };
        let factor = |f: f64, rule: f64| if f == 0.0 { 0.0 } else { f * rule };
        AxisRobust {
            leakage: Leakage {
                sigma_per_s: sigma.unwrap_or_else(|| factor(r.sigma, self.sigma_rule_per_s(axis))),
                e_sigma: e_sigma.unwrap_or_else(|| factor(r.e_sigma, self.e_sigma_rule_per_rad(axis))),
            },
            dead_zone_rad_s: d0.unwrap_or_else(|| factor(r.dead_zone, self.dead_zone_rule_rad_s(axis))),
            saturation: r.saturation.into(),
            phi_bound: r.phi_bound.into(),
            h_bound: r.h_bound.into(),
            r_bound: r.r_bound.into(),
            delta_bound: r.delta_bound.into(),
            projection_band: r.projection_band,
        }
    }

    /// The dead zone of axis `axis` by the resolution rule
    /// (docs/robust-adaptation.md#dead-zone): d₀ = ‖h‖₁ q/2, the largest |S|
    /// that the encoder's quantization
    /// (q = one count, as a motor angle; an error of at most q/2) can make
    /// through the controller's e, its filtered ė and 2λe
    /// (`AxisControllerParams::s_error_gains`). The encoder has no analog
    /// noise (σ_n = 0). 0 when the encoder is unquantized or the
    /// controller's filter not valid (validation reports it).
    pub fn dead_zone_rule_rad_s(&self, axis: usize) -> f64 {
        let (count_rad, ks, lambda) = if axis == 0 {
            (self.plant.x.encoder_rad(), self.controller.x.ks, self.controller.x.lambda_per_s)
        } else {
            (self.plant.y.encoder_rad(), self.controller.y.ks, self.controller.y.lambda_per_s)
        };
        let dt = self.sim.dt_s;
        let hz = self.controller.velocity_filter_hz;
        let valid = dt > 0.0 && dt.is_finite() && hz > 0.0 && hz < 0.5 / dt && lambda.is_finite() && ks.is_finite();
        if count_rad == 0.0 || !valid || !count_rad.is_finite() {
            return 0.0;
        }
        let p = AxisControllerParams::<f64> {
            dt_s: dt,
            lambda_per_s: lambda,
            velocity_filter_hz: hz,
            ..AxisControllerParams::paper_a_x()
        };
        let res = Resolution { quantum: count_rad, noise_rms: 0.0 };
        dead_zone_width(&res, &p.s_error_gains())
    }

    /// σ of axis `axis` by the leakage rule (docs/robust-adaptation.md#leakage):
    /// ω_a / [`LEAK_TIME_SCALE_RATIO`], a decade below ω_a, the rate at which
    /// the network's output learns a constant disturbance at the centre of
    /// its input range (`AxisControllerParams::network_learning_rate_per_s`,
    /// with the scenario's α1, K_s and rate reading, the paper's nominal
    /// model and the initial network). The leak then biases what the network
    /// has learnt by σ/(ω_a + σ) ≈ 9 % and forgets over 1/σ, ten learning
    /// times. 0 when the rates or gains are not valid (validation reports
    /// them).
    pub fn sigma_rule_per_s(&self, axis: usize) -> f64 {
        let p = self.axis_controller_plain(axis);
        let w =
            p.network_learning_rate_per_s(&neuroctl_core::nn::recurrent::RecurrentGaussian::<f64, 2, 10>::initial());
        if w.is_finite() && w > 0.0 {
            w / LEAK_TIME_SCALE_RATIO
        } else {
            0.0
        }
    }

    /// σ_e of axis `axis` by the e-modification rule (1/rad): σ's rule over
    /// the dead-zone rule's d₀, so that the e-modification leaks at σ's rate
    /// where |S| is at the edge of what one encoder count can make it. 0 when
    /// either rule is 0.
    pub fn e_sigma_rule_per_rad(&self, axis: usize) -> f64 {
        let d0 = self.dead_zone_rule_rad_s(axis);
        if d0 > 0.0 {
            self.sigma_rule_per_s(axis) / d0
        } else {
            0.0
        }
    }

    /// The core parameters of axis `axis` for rrnn-smc without the robust
    /// settings (the rules' inputs).
    fn axis_controller_plain(&self, axis: usize) -> AxisControllerParams<f64> {
        let c = &self.controller;
        let (alpha, ks, lambda, nominal) = if axis == 0 {
            (c.x.alpha, c.x.ks, c.x.lambda_per_s, AxisParams::<f64>::paper_x())
        } else {
            (c.y.alpha, c.y.ks, c.y.lambda_per_s, AxisParams::<f64>::paper_y())
        };
        AxisControllerParams {
            dt_s: self.sim.dt_s,
            law: Law::RrnnSmc,
            lambda_per_s: lambda,
            ks,
            alpha: match c.rate_set {
                RateSet::Paper => alpha,
                RateSet::RnnBaseline => RNN_BASELINE_RATES,
            },
            per_sample_rates: c.per_sample_rates,
            a_n: nominal.a_n(),
            b_n: nominal.b_n(),
            ..AxisControllerParams::paper_a_x()
        }
    }

    /// The network input scales of axis `axis` (µm, mm/s): the given ones,
    /// else the rule [`input_scale_rule`]; NaN if neither exists (rejected by
    /// [`Self::validate`]).
    pub fn input_scales(&self, axis: usize) -> (f64, f64) {
        let (c, limit, lead) = if axis == 0 {
            let c = &self.controller.x;
            (
                (c.ks, c.lambda_per_s, c.e_scale_um, c.edot_scale_mm_s),
                self.plant.x.current_limit_a,
                self.plant.x.lead_mm,
            )
        } else {
            let c = &self.controller.y;
            (
                (c.ks, c.lambda_per_s, c.e_scale_um, c.edot_scale_mm_s),
                self.plant.y.current_limit_a,
                self.plant.y.lead_mm,
            )
        };
        let rule = input_scale_rule(limit, c.0, c.1, lead);
        (c.2.or(rule.map(|r| r.0)).unwrap_or(f64::NAN), c.3.or(rule.map(|r| r.1)).unwrap_or(f64::NAN))
    }

    /// A network input scale derived by [`input_scale_rule`] (the file does
    /// not give it) that leaves its range is the fault of the K_s or λ that
    /// derived it: the message names that key, as given, and the scale it
    /// gave (`controller.x.ks = 1e-308` makes e_scale = U_max/(2λK_s) infinite).
    fn check_derived_input_scales(&self, axis: usize, name: &str) -> Result<(), Invalid> {
        use neuroctl_sim::error::num;
        let (c, defaults, limit, lead) = if axis == 0 {
            let c = &self.controller.x;
            let d = AxisControllerConfig::<XAxis>::default();
            (
                (c.ks, c.lambda_per_s, c.e_scale_um, c.edot_scale_mm_s),
                (d.ks, d.lambda_per_s),
                self.plant.x.current_limit_a,
                self.plant.x.lead_mm,
            )
        } else {
            let c = &self.controller.y;
            let d = AxisControllerConfig::<YAxis>::default();
            (
                (c.ks, c.lambda_per_s, c.e_scale_um, c.edot_scale_mm_s),
                (d.ks, d.lambda_per_s),
                self.plant.y.current_limit_a,
                self.plant.y.lead_mm,
            )
        };
        let (ks, lambda, e_given, edot_given) = c;
        let Some((e, edot)) = input_scale_rule(limit, ks, lambda, lead) else {
            // K_s λ = 0: no default; the scale must be given.
            let (key, value) = if ks > 0.0 {
                (format!("controller.{name}.lambda_per_s"), lambda)
            } else {
                (format!("controller.{name}.ks"), ks)
            };
            let missing: Vec<String> = [(e_given, "e_scale_um"), (edot_given, "edot_scale_mm_s")]
                .iter()
                .filter(|(given, _)| given.is_none())
                .map(|(_, scale)| format!("`controller.{name}.{scale}`"))
                .collect();
            if missing.is_empty() {
                return Ok(());
            }
            return Err(Invalid::new(
                &key,
                value,
                &format!(
                    "leaves {} without a default (K_s λ = 0): give {}",
                    missing.join(" and "),
                    missing.join(" and ")
                ),
            ));
        };
        // The factor the user moved: the one farther from its default.
        let off = |v: f64, d: f64| if v > 0.0 && d > 0.0 { (v / d).ln().abs() } else { f64::INFINITY };
        let (key, value) = if off(lambda, defaults.1) > off(ks, defaults.0) {
            (format!("controller.{name}.lambda_per_s"), lambda)
        } else {
            (format!("controller.{name}.ks"), ks)
        };
        let derived = [
            (e_given.is_none(), "e_scale_um", "U_max/(2 λ K_s)", e, E_SCALE_LIMITS),
            (edot_given.is_none(), "edot_scale_mm_s", "U_max/K_s", edot, EDOT_SCALE_LIMITS),
        ];
        for (derived_here, scale, rule, v, range) in derived {
            if derived_here && !range.contains(v) {
                return Err(Invalid::new(
                    &key,
                    value,
                    &format!(
                        "gives the derived `controller.{name}.{scale}` = {rule} = {} {unit}, outside [{}, {}] {unit}: \
                         give `controller.{name}.{scale}` or another {}",
                        num(v),
                        num(range.lo),
                        num(range.hi),
                        if key.ends_with("ks") { "K_s" } else { "λ" },
                        unit = range.unit
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The two-mass model of axis `axis` for the linear analysis, if on.
    pub fn two_mass(&self, axis: usize) -> Option<super::design::TwoMass> {
        let a = if axis == 0 { self.plant.x.params() } else { self.plant.y.params() };
        let on_motor = if axis == 0 { self.plant.x.encoder_on } else { self.plant.y.encoder_on } == EncoderOn::Motor;
        a.compliance.map(|c| {
            let j = a.inertia_kg_m2;
            let rho = c.table_inertia_frac;
            super::design::TwoMass {
                motor_inertia: (1.0 - rho) * j,
                load_inertia: rho * j,
                stiffness: c.stiffness(j),
                damping: c.damping(j),
                motor_viscous: (1.0 - rho) * a.damping_nm_s_per_rad,
                load_viscous: rho * a.damping_nm_s_per_rad,
                encoder_on_motor: on_motor,
            }
        })
    }

    /// Fills the computed defaults (the network input scales), so that
    /// `neuroctl show` prints them.
    fn resolve(&mut self) {
        for axis in 0..2 {
            let (e, edot) = self.input_scales(axis);
            let c = if axis == 0 {
                (&mut self.controller.x.e_scale_um, &mut self.controller.x.edot_scale_mm_s)
            } else {
                (&mut self.controller.y.e_scale_um, &mut self.controller.y.edot_scale_mm_s)
            };
            // A derived value outside its range is left underived: validation
            // then blames the K_s or λ that gave it (check_derived_input_scales).
            if c.0.is_none() && E_SCALE_LIMITS.contains(e) {
                *c.0 = Some(e);
            }
            if c.1.is_none() && EDOT_SCALE_LIMITS.contains(edot) {
                *c.1 = Some(edot);
            }
            let r = self.axis_robust(axis);
            let c = if axis == 0 {
                (
                    &mut self.controller.x.dead_zone_rad_s,
                    &mut self.controller.x.sigma_per_s,
                    &mut self.controller.x.e_sigma_per_rad,
                )
            } else {
                (
                    &mut self.controller.y.dead_zone_rad_s,
                    &mut self.controller.y.sigma_per_s,
                    &mut self.controller.y.e_sigma_per_rad,
                )
            };
            c.0.get_or_insert(r.dead_zone_rad_s);
            c.1.get_or_insert(r.leakage.sigma_per_s);
            c.2.get_or_insert(r.leakage.e_sigma);
        }
    }

    /// Parses an X-Y table document (the registry's `parse`).
    pub(crate) fn parse(src: &Source) -> Result<Scenario, Deser> {
        let mut s: XyScenario = src.deserialize()?;
        s.resolve();
        Ok(Scenario::new(s))
    }

    /// Checks every value: each within its physical bounds (with the
    /// reason), the contour inside the travel and covered by the run,
    /// `sim.n_sub` stable for both axes' stiffest modes; the core's own
    /// checks last, their field names mapped to the scenario's keys.
    pub fn validate(&self) -> Result<(), Invalid> {
        use neuroctl_sim::error::num;
        self.sim.validate()?;
        let p = &self.plant;
        p.x.validate("x")?;
        p.y.validate("y")?;
        range("plant.coupling.kappa_a", p.coupling.kappa_a, -0.9, 0.9)?;
        range("plant.coupling.kappa_v", p.coupling.kappa_v, -10.0, 10.0)?;
        range("plant.coupling.ripple_nm", p.coupling.ripple_nm, 0.0, 100.0)?;
        at_most("plant.loads", p.loads.len(), MAX_LOADS, "load steps")?;
        for (i, l) in p.loads.iter().enumerate() {
            range(&format!("plant.loads[{i}].t_s"), l.t_s, 0.0, 1e5)?;
            range(&format!("plant.loads[{i}].torque_nm"), l.torque_nm, -100.0, 100.0)?;
        }
        let travel = [p.x.travel_mm, p.y.travel_mm];
        let repeats = Limits::above(0.0, 1000.0, "", "repetitions of the contour in one run");
        match &self.reference {
            XyReference::Circle(c) => {
                bounded(
                    "reference.circle.radius_mm",
                    c.radius_mm,
                    &Limits::above(0.0, 1e4, "mm", "within the travel"),
                )?;
                bounded(
                    "reference.circle.omega_rad_s",
                    c.omega_rad_s,
                    &Limits::above(0.0, 1e4, "rad/s", "a contour's angular rate; the paper's: 0.5 rad/s"),
                )?;
                bounded("reference.circle.turns", c.turns, &repeats)?;
                finite("reference.circle.centre_mm", c.centre_mm[0])?;
                finite("reference.circle.centre_mm", c.centre_mm[1])?;
            }
            XyReference::Window(w) => {
                let shortest = 2.0 * self.sim.dt_s;
                if !(w.segment_time_s.is_finite() && w.segment_time_s >= shortest && w.segment_time_s <= 1e4) {
                    return Err(Invalid::new(
                        "reference.window.segment_time_s",
                        w.segment_time_s,
                        &format!(
                            "must be in [{}, 10000] s (its shortest part, 0.5 t, must last at least one sample sim.dt_s)",
                            num(shortest)
                        ),
                    ));
                }
                bounded(
                    "reference.window.length_mm",
                    w.length_mm,
                    &Limits::above(0.0, 1e4, "mm", "within the travel"),
                )?;
                bounded("reference.window.cycles", w.cycles, &repeats)?;
                finite("reference.window.origin_mm", w.origin_mm[0])?;
                finite("reference.window.origin_mm", w.origin_mm[1])?;
            }
        }
        let b = self.reference.bounds_mm();
        for (axis, (bounds, t)) in b.iter().zip(travel).enumerate() {
            if bounds[0] < 0.0 || bounds[1] > t {
                let name = ["x", "y"][axis];
                return Err(Invalid::text(
                    "reference",
                    &format!("{name} ∈ [{:.3}, {:.3}] mm", bounds[0], bounds[1]),
                    &format!("must stay inside the {name} travel 0 .. {} mm (plant.{name}.travel_mm)", num(t)),
                ));
            }
        }
        let end = self.reference.contour().duration();
        if end > self.sim.duration_s + 1e-9 {
            let (kind, rule) = match &self.reference {
                XyReference::Circle(_) => ("circle", "2π · turns / omega_rad_s"),
                XyReference::Window(_) => ("window", "10 · segment_time_s · cycles"),
            };
            return Err(Invalid::new(
                "sim.duration_s",
                self.sim.duration_s,
                &format!("must cover the reference, which ends at {end:.3} s (reference.{kind}: {rule})"),
            ));
        }
        range("faults.max_saturation_s", self.faults.max_saturation_s, 0.0, 1e5)?;
        if let Some(t) = self.faults.sensor_nan_at_s {
            range("faults.sensor_nan_at_s", t, 0.0, 1e5)?;
        }
        let c = &self.controller;
        for (axis, (alpha, ks, lambda)) in
            [("x", (c.x.alpha, c.x.ks, c.x.lambda_per_s)), ("y", (c.y.alpha, c.y.ks, c.y.lambda_per_s))]
        {
            for a in alpha {
                range(&format!("controller.{axis}.alpha"), a, 0.0, 1e6)?;
            }
            range(&format!("controller.{axis}.ks"), ks, 0.0, 1e4)?;
            range(&format!("controller.{axis}.lambda_per_s"), lambda, 0.0, 1e4)?;
        }
        let nyq = 0.5 / self.sim.dt_s;
        positive("controller.velocity_filter_hz", c.velocity_filter_hz)?;
        if c.velocity_filter_hz >= nyq {
            return Err(Invalid::new(
                "controller.velocity_filter_hz",
                c.velocity_filter_hz,
                &format!("must be below the Nyquist frequency {} Hz", num(nyq)),
            ));
        }
        bounded(
            "controller.delta_min",
            c.delta_min,
            &Limits::closed(1e-6, 1e3, "", "a Gaussian width in scaled inputs; the initial δ is 1"),
        )?;
        range("controller.r_max", c.r_max, 0.0, 1e3)?;
        let rb = &c.robust;
        neuroctl_sim::robust::check_common(
            "controller.robust",
            rb.sigma,
            rb.e_sigma,
            rb.dead_zone,
            rb.projection_band,
        )?;
        for (name, d0, sigma, e_sigma) in [
            ("x", c.x.dead_zone_rad_s, c.x.sigma_per_s, c.x.e_sigma_per_rad),
            ("y", c.y.dead_zone_rad_s, c.y.sigma_per_s, c.y.e_sigma_per_rad),
        ] {
            for (key, v, hi) in [
                ("dead_zone_rad_s", d0, 1e6),
                ("sigma_per_s", sigma, neuroctl_sim::robust::MAX_LEAK_PER_S),
                ("e_sigma_per_rad", e_sigma, neuroctl_sim::robust::MAX_LEAK_PER_S),
            ] {
                if let Some(v) = v {
                    range(&format!("controller.{name}.{key}"), v, 0.0, hi)?;
                }
            }
        }
        for (axis, name) in [(0, "x"), (1, "y")] {
            self.check_derived_input_scales(axis, name)?;
            let (e, edot) = self.input_scales(axis);
            let why = "must be > 0";
            if !(e.is_finite() && e > 0.0) {
                return Err(Invalid::new(&format!("controller.{name}.e_scale_um"), e, why));
            }
            if !(edot.is_finite() && edot > 0.0) {
                return Err(Invalid::new(&format!("controller.{name}.edot_scale_mm_s"), edot, why));
            }
            bounded(&format!("controller.{name}.e_scale_um"), e, &E_SCALE_LIMITS)?;
            bounded(&format!("controller.{name}.edot_scale_mm_s"), edot, &EDOT_SCALE_LIMITS)?;
        }
        for (pole, source) in [p.x.stiffest_mode("x"), p.y.stiffest_mode("y")] {
            self.sim.check_substeps(pole, &source)?;
        }
        // The core's own checks, as a last line of defence, with its field
        // names mapped to the scenario's keys.
        let core_key = |axis: &str, f: &str| -> String {
            match f {
                "lead_m" => format!("plant.{axis}.lead_mm"),
                "travel_m" => format!("plant.{axis}.travel_mm"),
                "torque_lag_s" => format!("plant.{axis}.torque_lag_ms"),
                "damping_ratio" => format!("plant.{axis}.resonance_damping"),
                f => format!("plant.{axis}.{f}"),
            }
        };
        for (axis, a) in [("x", p.x.params()), ("y", p.y.params())] {
            a.validate().map_err(|e| {
                Invalid::text(&core_key(axis, e.field()), "", &neuroctl_sim::error::core_rule(&e, "plant model"))
            })?;
        }
        self.plant.params().validate().map_err(|e| {
            Invalid::text(
                &format!("plant.coupling.{}", e.field()),
                "",
                &neuroctl_sim::error::core_rule(&e, "plant model"),
            )
        })?;
        for (axis, name) in [(0, "x"), (1, "y")] {
            self.axis_controller(axis, Law::RrnnSmc).validate().map_err(|e| {
                let key = match e.field() {
                    "dt_s" => "sim.dt_s".to_string(),
                    "e_scale_rad" => format!("controller.{name}.e_scale_um"),
                    "edot_scale_rad_s" => format!("controller.{name}.edot_scale_mm_s"),
                    "u_max_a" => format!("plant.{name}.current_limit_a"),
                    "delta_min" | "r_max" | "velocity_filter_hz" => format!("controller.{}", e.field()),
                    "a_n" | "b_n" => format!("plant.{name}.inertia_kg_m2"),
                    "robust.dead_zone_rad_s" => format!("controller.{name}.dead_zone_rad_s"),
                    "robust.sigma_per_s" => format!("controller.{name}.sigma_per_s"),
                    "robust.e_sigma" => format!("controller.{name}.e_sigma_per_rad"),
                    f if f.starts_with("robust.") => format!("controller.{f}"),
                    f => format!("controller.{name}.{f}"),
                };
                Invalid::text(&key, "", &neuroctl_sim::error::core_rule(&e, "controller"))
            })?;
        }
        Ok(())
    }
}

/// The most load steps `[[plant.loads]]` lists (each is summed at every
/// sample).
pub const MAX_LOADS: usize = 1000;
