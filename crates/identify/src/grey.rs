//! Grey-box identification: a physical model of neuroctl-core (the same
//! plant code the simulation integrates, advanced by the core's RK4),
//! some of whose parameters are fitted to a recording.
//!
//! ```text
//! x(k+1) = F_θ(x(k), u(k−1), u(k))     one sample of the core plant, RK4, n_sub sub-steps,
//!                                      u(k−1) acting for the delay τ, u(k) for T − τ
//! ŷ(k)   = h_θ(x(k))
//! simulation:  x̂(k+1) = F_θ(x̂(k), …)                         x̂(0) estimated
//! prediction:  x̂(k+1) = F_θ(x̂(k), …) + K_θ (y(k) − h_θ(x̂(k)))   x̂(0) estimated
//! K_θ = A P Cᵀ (C P Cᵀ + R)⁻¹,  P = A P Aᵀ − K (C P Cᵀ + R) Kᵀ   (Q = 0)
//! ```
//!
//! with (A, C) the Jacobians of (F, h) at the data's operating point
//! (central differences) and R = diag(σ_j²) the measurement-noise
//! variances. With no process noise (Q = 0) the steady-state gain leaves
//! the stable modes alone (the predictor *is* the simulation there) and
//! mirrors each unstable mode λ to 1/λ: the one-step-ahead predictor of a
//! model whose only disturbance is white noise on the measured outputs,
//! and the only bounded one for an open-loop unstable plant such as the
//! levitated ball. The Riccati recursion starts from a diffuse P and runs
//! until K changes by less than 1e-12 (at most [`RICCATI_MAX_ITER`] steps);
//! a model with no unstable mode has K = 0, the recursion's limit.
//!
//! Models: [`MaglevGrey`] (paper B's ball, current-amplifier or
//! voltage-driven coil, optional sensor map) and [`AxisGrey`] (one axis of
//! paper A's X-Y table).

use nalgebra::DMatrix;
use neuroctl_core::plant::Plant;
use neuroctl_core::plants::maglev::{gap_mm_from_volts, volts_from_gap_mm, Drive, ForceModel, Maglev, MaglevParams};
use neuroctl_core::plants::xy_table::{
    AxisParams, CouplingParams, XyInput, XyTable, XyTableParams, STATES as XY_STATES, X_ANGLE, X_CURRENT, X_RATE,
    Y_ANGLE,
};
use neuroctl_core::rk4::Rk4;
use serde::{Deserialize, Serialize};

use crate::data::{Dataset, Quantity};
use crate::fit::Criterion;

/// A sampled pole counts as unstable beyond |λ| = 1 + this: a marginal
/// mode's finite-difference linearization lands within it of 1 (1e-5 seen
/// for an X-Y axis in stiction), and a growth of 1e-4 per sample (0.1 rad/s
/// at 1 kHz) doubles an error in 7 s, longer than the records identified.
/// The levitated ball's pole is e^{aT} ≈ 1.07.
pub const UNSTABLE_MARGIN: f64 = 1e-4;
/// The most Riccati steps for the predictor gain.
pub const RICCATI_MAX_ITER: usize = 20_000;

/// One physical parameter of a grey-box model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Parameter {
    /// The name (the scenario key).
    pub name: String,
    /// The unit.
    pub unit: String,
    /// The value (initial, or fixed).
    pub value: f64,
}

/// One sample of a model with fixed parameters.
pub trait Simulator {
    /// The number of states.
    fn n_states(&self) -> usize;
    /// The number of outputs.
    fn n_outputs(&self) -> usize;
    /// Advances `x` over one sample with the inputs `u_prev` (acting for
    /// the delay) and `u`.
    fn step(&mut self, x: &mut [f64], u_prev: &[f64], u: &[f64]);
    /// The outputs at `x`.
    fn output(&self, x: &[f64], y: &mut [f64]);
}

/// A grey-box model family: its parameters, its simulator for given
/// values, how to read its inputs and outputs from a recording.
pub trait GreyBox {
    /// A short name (`maglev`, `xy-axis`).
    fn kind(&self) -> &'static str;
    /// Every parameter, with its initial value.
    fn parameters(&self) -> Vec<Parameter>;
    /// The simulator for parameter values `theta` (the order of
    /// [`Self::parameters`]); an error for values the plant rejects.
    fn simulator(&self, theta: &[f64]) -> Result<Box<dyn Simulator>, String>;
    /// The number of inputs per sample.
    fn n_inputs(&self) -> usize;
    /// The inputs of sample k, concatenated (n_inputs per sample).
    fn inputs(&self, data: &Dataset) -> Vec<f64>;
    /// The outputs' roles and names.
    fn output_roles(&self) -> Vec<&'static str>;
    /// The outputs as the model produces them (same units), per output.
    fn outputs(&self, data: &Dataset) -> Vec<Vec<f64>>;
    /// An initial state from the data, which of its entries are estimated,
    /// and a typical magnitude of each state (scaling).
    fn initial_state(&self, theta: &[f64], data: &Dataset) -> (Vec<f64>, Vec<bool>, Vec<f64>);
    /// The operating point (state, input) for the predictor's linearization.
    fn operating_point(&self, theta: &[f64], data: &Dataset) -> (Vec<f64>, Vec<f64>);
    /// A better start than the given values for some of the fitted
    /// parameters (indices `fitted`), computed from the data by a physical
    /// law; each change is described in a note. The default changes nothing.
    fn start(&self, _theta: &mut [f64], _fitted: &[usize], _data: &Dataset) -> Vec<String> {
        Vec::new()
    }
}

/// The predictor gain K (n_states × n_outputs) of the model linearized at
/// `(x̄, ū)`, for measurement-noise variances `r` and no process noise
/// (module docs); `None` if the linearization is not finite.
pub fn predictor_gain(
    sim: &mut dyn Simulator,
    xbar: &[f64],
    ubar: &[f64],
    scale: &[f64],
    r: &[f64],
) -> Option<DMatrix<f64>> {
    let (a, c) = linearize(sim, xbar, ubar, scale)?;
    let n = a.nrows();
    let ny = c.nrows();
    // With Q = 0 the Riccati solution vanishes on the modes with |λ| ≤ 1:
    // a model with no unstable mode has K = 0 (its simulation), exactly
    // the limit the recursion approaches (slowly, for a marginal mode).
    if spectral_radius(&a) <= 1.0 + UNSTABLE_MARGIN {
        return Some(DMatrix::zeros(n, ny));
    }
    let rm = DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(r));
    // A diffuse start: variances far above the states' magnitudes.
    let mut p = DMatrix::from_fn(n, n, |i, j| if i == j { (1e3 * scale[i]).powi(2) } else { 0.0 });
    let mut k = DMatrix::zeros(n, ny);
    for _ in 0..RICCATI_MAX_ITER {
        let s = &c * &p * c.transpose() + &rm;
        let s_inv = s.try_inverse()?;
        let k_new = &a * &p * c.transpose() * s_inv;
        let p_new = &a * &p * a.transpose() - &k_new * (&c * &p * c.transpose() + &rm) * k_new.transpose();
        p = (&p_new + p_new.transpose()) * 0.5;
        let change = (&k_new - &k).abs().max();
        let size = k_new.abs().max().max(1e-300);
        k = k_new;
        if !k.iter().all(|v| v.is_finite()) {
            return None;
        }
        if change <= 1e-12 * size {
            break;
        }
    }
    Some(k)
}

/// (A, C) = (∂F/∂x, ∂h/∂x) at (x̄, ū) by central differences (steps
/// 1e-6 of each state's scale).
pub fn linearize(
    sim: &mut dyn Simulator,
    xbar: &[f64],
    ubar: &[f64],
    scale: &[f64],
) -> Option<(DMatrix<f64>, DMatrix<f64>)> {
    let n = sim.n_states();
    let ny = sim.n_outputs();
    let mut a = DMatrix::zeros(n, n);
    let mut c = DMatrix::zeros(ny, n);
    let (mut yp, mut ym) = (vec![0.0; ny], vec![0.0; ny]);
    for j in 0..n {
        let h = 1e-6 * scale[j];
        let (mut xp, mut xm) = (xbar.to_vec(), xbar.to_vec());
        xp[j] += h;
        xm[j] -= h;
        sim.output(&xp, &mut yp);
        sim.output(&xm, &mut ym);
        for i in 0..ny {
            c[(i, j)] = (yp[i] - ym[i]) / (2.0 * h);
        }
        sim.step(&mut xp, ubar, ubar);
        sim.step(&mut xm, ubar, ubar);
        for i in 0..n {
            a[(i, j)] = (xp[i] - xm[i]) / (2.0 * h);
        }
    }
    if a.iter().chain(c.iter()).all(|v| v.is_finite()) {
        Some((a, c))
    } else {
        None
    }
}

/// The largest eigenvalue modulus of `a`.
pub fn spectral_radius(a: &DMatrix<f64>) -> f64 {
    a.complex_eigenvalues().iter().map(|z| z.norm()).fold(0.0, f64::max)
}

/// Runs the predictor (K `Some`) or the simulation (K `None`) over the
/// data: ŷ(k) per output, or `None` if the state leaves the finite numbers.
pub fn run(
    sim: &mut dyn Simulator,
    x0: &[f64],
    k_gain: Option<&DMatrix<f64>>,
    inputs: &[f64],
    n_u: usize,
    outputs: &[Vec<f64>],
) -> Option<Vec<Vec<f64>>> {
    let ny = outputs.len();
    let n = outputs.first().map_or(0, Vec::len);
    let mut x = x0.to_vec();
    let mut yk = vec![0.0; ny];
    let mut out = vec![Vec::with_capacity(n); ny];
    let mut e = vec![0.0; ny];
    for k in 0..n {
        sim.output(&x, &mut yk);
        for j in 0..ny {
            out[j].push(yk[j]);
            e[j] = outputs[j][k] - yk[j];
        }
        if k + 1 == n {
            break;
        }
        let u = &inputs[k * n_u..(k + 1) * n_u];
        let u_prev = if k == 0 { u } else { &inputs[(k - 1) * n_u..k * n_u] };
        sim.step(&mut x, u_prev, u);
        if let Some(kg) = k_gain {
            for i in 0..x.len() {
                let mut acc = 0.0;
                for j in 0..ny {
                    acc += kg[(i, j)] * e[j];
                }
                x[i] += acc;
            }
        }
        if !x.iter().all(|v| v.is_finite()) {
            return None;
        }
    }
    Some(out)
}

/// The sub-steps of the two parts [0, τ) and [τ, T) of a sample, each no
/// longer than T/n_sub (the schedule of neuroctl-sim's sampled loop).
fn delay_sub_steps(dt: f64, tau_s: f64, n_sub: u32) -> (u32, u32) {
    let h = dt / f64::from(n_sub.max(1));
    let count = |len: f64| ((len / h - 1e-9).ceil().max(1.0)) as u32;
    (count(tau_s), count(dt - tau_s))
}

/// Integrates `plant` over one sample with the delay schedule.
#[allow(clippy::too_many_arguments)]
fn advance<P: Plant<f64, N>, const N: usize>(
    rk: &mut Rk4<f64, N>,
    plant: &P,
    x: &mut [f64; N],
    previous: &P::Input,
    current: &P::Input,
    dt: f64,
    tau_s: f64,
    n_sub: u32,
) {
    if tau_s <= 0.0 {
        rk.advance(plant, 0.0, x, current, dt, n_sub);
        return;
    }
    let (n1, n2) = delay_sub_steps(dt, tau_s, n_sub);
    rk.advance(plant, 0.0, x, previous, tau_s, n1);
    rk.advance(plant, tau_s, x, current, dt - tau_s, n2);
}

/// How the sampled loop integrates: T, RK4 sub-steps, the input delay.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Sampling {
    /// T (s): set from the data.
    pub dt_s: f64,
    /// RK4 sub-steps per sample.
    pub n_sub: u32,
    /// τ (s): the input of sample k acts from t_k + τ.
    pub delay_s: f64,
}

impl Default for Sampling {
    fn default() -> Self {
        Self { dt_s: 1e-3, n_sub: 4, delay_s: 0.0 }
    }
}

// ---------------------------------------------------------------------------
// Maglev

/// The maglev's physical parameters, named as in the scenario's `[plant]`
/// and `[actuator]` (docs/paper-b-maglev.md#plant-parameters).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MaglevPhysical {
    /// m (kg).
    pub mass_kg: f64,
    /// k (N·m²/A²).
    pub force_constant: f64,
    /// g (m/s²).
    pub gravity_m_s2: f64,
    /// R (Ω).
    pub coil_resistance_ohm: f64,
    /// L (H).
    pub coil_inductance_h: f64,
    /// The current amplifier's bandwidth (Hz): K_amp = 2π f L − R.
    pub current_bandwidth_hz: f64,
    /// The rail (V).
    pub rail_v: f64,
    /// The floor (mm).
    pub floor_mm: f64,
    /// The smallest gap of the force law (mm).
    pub y_min_mm: f64,
    /// σ, the amplifier's transconductance I_cmd = σ U (A/V), for a DAC-volts input.
    pub amp_gain_a_per_v: f64,
    /// The amplifier's current limit (A).
    pub current_max_a: f64,
}

impl Default for MaglevPhysical {
    /// Paper B's values (neuroctl-core's defaults and the scenario's actuator).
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
            amp_gain_a_per_v: 1.1,
            current_max_a: 11.0,
        }
    }
}

/// The fit-able maglev parameters, in [`GreyBox::parameters`] order.
pub const MAGLEV_PARAMETERS: [(&str, &str); 7] = [
    ("mass_kg", "kg"),
    ("force_constant", "N·m²/A²"),
    ("gravity_m_s2", "m/s²"),
    ("coil_resistance_ohm", "Ω"),
    ("coil_inductance_h", "H"),
    ("current_bandwidth_hz", "Hz"),
    ("amp_gain_a_per_v", "A/V"),
];

/// What the recorded input is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MaglevInput {
    /// The current amplifier's command I_cmd (A).
    CurrentCommand,
    /// The DAC voltage U of paper B's rig: I_cmd = clamp(σ U, 0, I_max).
    DacVolts,
    /// The coil voltage (V) of a voltage-driven coil.
    CoilVolts,
}

/// Paper B's ball as a grey-box model (module docs of
/// neuroctl_core::plants::maglev for the physics).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MaglevGrey {
    /// The initial (and the fixed) values.
    pub physical: MaglevPhysical,
    /// Current amplifier or voltage drive.
    #[serde(with = "drive_name")]
    pub drive: Drive,
    /// What u is.
    pub input: MaglevInput,
    /// y is the sensor voltage of paper B's IAS-10A24 (eq. 42 maps the
    /// gap to it) instead of the gap.
    pub sensor_volts: bool,
    /// The coil current is a second output (role `i`).
    pub current_output: bool,
    /// Integration.
    pub sampling: Sampling,
}

mod drive_name {
    use neuroctl_core::plants::maglev::Drive;
    pub fn serialize<S: serde::Serializer>(d: &Drive, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(super::drive_str(*d))
    }
    pub fn deserialize<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Drive, D::Error> {
        let s: String = serde::Deserialize::deserialize(d)?;
        super::parse_drive(&s).map_err(serde::de::Error::custom)
    }
}

/// The drive's name in scenario files: `current-amplifier` or `voltage`.
pub fn drive_str(d: Drive) -> &'static str {
    match d {
        Drive::CurrentAmplifier => "current-amplifier",
        Drive::Voltage => "voltage",
    }
}

/// A drive by name.
pub fn parse_drive(s: &str) -> Result<Drive, String> {
    match s {
        "current-amplifier" => Ok(Drive::CurrentAmplifier),
        "voltage" => Ok(Drive::Voltage),
        _ => Err(format!("drive `{s}` is not current-amplifier or voltage")),
    }
}

impl MaglevGrey {
    /// The roles and accepted quantities of a maglev recording.
    pub const ROLES: &'static [(&'static str, &'static [Quantity])] = &[
        ("t", &[Quantity::Time]),
        ("u", &[Quantity::Voltage, Quantity::Current]),
        ("y", &[Quantity::Length, Quantity::Voltage]),
        ("i", &[Quantity::Current]),
    ];

    /// The model of a recording: the input's meaning from the drive and the
    /// u column's quantity, the sensor map from y's, the current output if
    /// `i` is mapped.
    pub fn for_data(
        physical: MaglevPhysical,
        drive: Drive,
        data: &Dataset,
        n_sub: u32,
        delay_s: f64,
    ) -> Result<Self, String> {
        let u = data.signal("u").ok_or("the maglev needs an input column (role u)")?;
        let input = match (drive, u.quantity) {
            (Drive::CurrentAmplifier, Quantity::Current) => MaglevInput::CurrentCommand,
            (Drive::CurrentAmplifier, Quantity::Voltage) => MaglevInput::DacVolts,
            (Drive::Voltage, Quantity::Voltage) => MaglevInput::CoilVolts,
            (Drive::Voltage, _) => {
                return Err(format!("column `{}`: a voltage-driven coil's input is its voltage (V)", u.column))
            }
            _ => return Err(format!("column `{}`: unit {} is not an input of the maglev", u.column, u.unit)),
        };
        let y = data.signal("y").ok_or("the maglev needs an output column (role y)")?;
        Ok(Self {
            physical,
            drive,
            input,
            sensor_volts: y.quantity == Quantity::Voltage,
            current_output: data.signal("i").is_some(),
            sampling: Sampling { dt_s: data.dt_s, n_sub, delay_s },
        })
    }

    /// The physical values with `theta` (in [`MAGLEV_PARAMETERS`] order).
    pub fn physical_with(&self, theta: &[f64]) -> MaglevPhysical {
        MaglevPhysical {
            mass_kg: theta[0],
            force_constant: theta[1],
            gravity_m_s2: theta[2],
            coil_resistance_ohm: theta[3],
            coil_inductance_h: theta[4],
            current_bandwidth_hz: theta[5],
            amp_gain_a_per_v: theta[6],
            ..self.physical
        }
    }

    /// The core plant parameters for `theta` (K_amp = 2π f L − R, as the
    /// scenario's `[plant]` computes it).
    pub fn core_params(&self, theta: &[f64]) -> MaglevParams<f64> {
        let p = self.physical_with(theta);
        MaglevParams {
            mass_kg: p.mass_kg,
            force_constant: p.force_constant,
            gravity_m_s2: p.gravity_m_s2,
            coil_resistance_ohm: p.coil_resistance_ohm,
            coil_inductance_h: p.coil_inductance_h,
            amp_gain_v_per_a: 2.0 * std::f64::consts::PI * p.current_bandwidth_hz * p.coil_inductance_h
                - p.coil_resistance_ohm,
            rail_v: p.rail_v,
            floor_m: p.floor_mm * 1e-3,
            y_min_m: p.y_min_mm * 1e-3,
            force_model: ForceModel::InverseSquare,
            drive: self.drive,
        }
    }

    fn gap_m_of_output(&self, y: f64) -> f64 {
        if self.sensor_volts {
            gap_mm_from_volts(y) * 1e-3
        } else {
            y
        }
    }
}

struct MaglevSim {
    plant: Maglev<f64>,
    rk: Rk4<f64, 3>,
    model: MaglevGrey,
    sigma: f64,
}

impl MaglevSim {
    fn plant_input(&self, u: f64) -> f64 {
        match self.model.input {
            MaglevInput::CurrentCommand | MaglevInput::CoilVolts => u,
            MaglevInput::DacVolts => (self.sigma * u).clamp(0.0, self.model.physical.current_max_a),
        }
    }
}

impl Simulator for MaglevSim {
    fn n_states(&self) -> usize {
        3
    }

    fn n_outputs(&self) -> usize {
        1 + usize::from(self.model.current_output)
    }

    fn step(&mut self, x: &mut [f64], u_prev: &[f64], u: &[f64]) {
        let mut s = [x[0], x[1], x[2]];
        let (a, b) = (self.plant_input(u_prev[0]), self.plant_input(u[0]));
        let m = &self.model.sampling;
        advance(&mut self.rk, &self.plant, &mut s, &a, &b, m.dt_s, m.delay_s, m.n_sub);
        x.copy_from_slice(&s);
    }

    fn output(&self, x: &[f64], y: &mut [f64]) {
        y[0] = if self.model.sensor_volts { volts_from_gap_mm(x[0] * 1e3) } else { x[0] };
        if self.model.current_output {
            y[1] = x[2];
        }
    }
}

impl GreyBox for MaglevGrey {
    fn kind(&self) -> &'static str {
        "maglev"
    }

    fn parameters(&self) -> Vec<Parameter> {
        let p = &self.physical;
        let values = [
            p.mass_kg,
            p.force_constant,
            p.gravity_m_s2,
            p.coil_resistance_ohm,
            p.coil_inductance_h,
            p.current_bandwidth_hz,
            p.amp_gain_a_per_v,
        ];
        MAGLEV_PARAMETERS
            .iter()
            .zip(values)
            .map(|((n, u), v)| Parameter { name: n.to_string(), unit: u.to_string(), value: v })
            .collect()
    }

    fn simulator(&self, theta: &[f64]) -> Result<Box<dyn Simulator>, String> {
        let params = self.core_params(theta);
        params.validate().map_err(|e| e.to_string())?;
        if !(theta[6].is_finite() && theta[6] > 0.0) {
            return Err("amp_gain_a_per_v must be positive".into());
        }
        Ok(Box::new(MaglevSim { plant: Maglev::new(params), rk: Rk4::new(), model: self.clone(), sigma: theta[6] }))
    }

    fn n_inputs(&self) -> usize {
        1
    }

    fn inputs(&self, data: &Dataset) -> Vec<f64> {
        data.signal("u").map(|s| s.values.clone()).unwrap_or_default()
    }

    fn output_roles(&self) -> Vec<&'static str> {
        if self.current_output {
            vec!["y", "i"]
        } else {
            vec!["y"]
        }
    }

    fn outputs(&self, data: &Dataset) -> Vec<Vec<f64>> {
        self.output_roles().iter().map(|r| data.signal(r).map(|s| s.values.clone()).unwrap_or_default()).collect()
    }

    fn initial_state(&self, theta: &[f64], data: &Dataset) -> (Vec<f64>, Vec<bool>, Vec<f64>) {
        let y = &data.signal("y").expect("checked").values;
        let y0 = self.gap_m_of_output(y[0]);
        let plant = Maglev::new(self.core_params(theta));
        let i0 = match data.signal("i") {
            Some(i) => i.values[0],
            None => plant.equilibrium_current(y0.max(1e-4)),
        };
        // The current is free where the data carry information on it (a
        // voltage-driven coil); behind the amplifier it follows the command.
        let current_free = self.drive == Drive::Voltage;
        (vec![y0, 0.0, i0], vec![true, true, current_free], vec![1e-3, 1e-2, 1.0])
    }

    /// A fitted force constant starts from the static balance of the
    /// window, `k = m g / mean(I²/Y²)` (the ball levitates on average: the
    /// mean acceleration is zero), with I the measured current or the
    /// commanded one: the predictor of a model whose k is tens of percent
    /// off drives the ball into a stop, where the criterion is flat.
    fn start(&self, theta: &mut [f64], fitted: &[usize], data: &Dataset) -> Vec<String> {
        if !fitted.contains(&1) {
            return Vec::new();
        }
        let y = &data.signal("y").expect("checked").values;
        let currents: Vec<f64> = match data.signal("i") {
            Some(i) => i.values.clone(),
            None => match self.input {
                MaglevInput::CurrentCommand => self.inputs(data),
                MaglevInput::DacVolts => {
                    self.inputs(data).iter().map(|u| (theta[6] * u).clamp(0.0, self.physical.current_max_a)).collect()
                }
                MaglevInput::CoilVolts => self.inputs(data).iter().map(|u| u / theta[3]).collect(),
            },
        };
        let ratio = y.iter().zip(&currents).map(|(y, i)| {
            let g = self.gap_m_of_output(*y).max(self.physical.y_min_mm * 1e-3);
            i * i / (g * g)
        });
        let mean = ratio.sum::<f64>() / y.len() as f64;
        let k = theta[0] * theta[2] / mean;
        if !(k.is_finite() && k > 0.0) {
            return Vec::new();
        }
        let note = format!(
            "force_constant started from the static balance of the data, {} (given {})",
            crate::fit::sig(k),
            crate::fit::sig(theta[1])
        );
        theta[1] = k;
        vec![note]
    }

    fn operating_point(&self, theta: &[f64], data: &Dataset) -> (Vec<f64>, Vec<f64>) {
        let y = &data.signal("y").expect("checked").values;
        let mean = y.iter().sum::<f64>() / y.len() as f64;
        let gap = self.gap_m_of_output(mean).max(1e-4);
        let plant = Maglev::new(self.core_params(theta));
        let i0 = plant.equilibrium_current(gap);
        let u = match self.input {
            MaglevInput::CurrentCommand => i0,
            MaglevInput::DacVolts => i0 / theta[6],
            MaglevInput::CoilVolts => plant.equilibrium_input(gap),
        };
        (vec![gap, 0.0, i0], vec![u])
    }
}

// ---------------------------------------------------------------------------
// X-Y axis

/// The fit-able axis parameters, in [`GreyBox::parameters`] order (the
/// scenario's `[plant.x]` keys, `ripple_nm` of `[plant.coupling]`).
pub const AXIS_PARAMETERS: [(&str, &str); 9] = [
    ("kt_nm_per_a", "N·m/A"),
    ("inertia_kg_m2", "kg·m²"),
    ("damping_nm_s_per_rad", "N·m·s/rad"),
    ("coulomb_nm", "N·m"),
    ("static_nm", "N·m"),
    ("stribeck_rad_s", "rad/s"),
    ("viscous_nm_s_per_rad", "N·m·s/rad"),
    ("torque_lag_s", "s"),
    ("ripple_nm", "N·m"),
];

/// What an axis recording's y is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum AxisOutput {
    /// The table position (m): θ · lead / 2π.
    Position,
    /// The motor angle (rad).
    Angle,
    /// The table velocity (m/s).
    Velocity,
    /// The motor rate (rad/s).
    Rate,
}

/// One axis of paper A's X-Y table, the other at rest and uncoupled:
/// identify one axis at a time with the other held still (a neighbour
/// free to move lowers the inertia the axis shows by up to κ_a² = 1 %,
/// docs/identification.md#models).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AxisGrey {
    /// The initial (and fixed) values; `compliance` must be `None`.
    #[serde(skip, default = "AxisParams::paper_x")]
    pub axis: AxisParams<f64>,
    /// T_rip (N·m).
    pub ripple_nm: f64,
    /// What y is.
    pub output: AxisOutput,
    /// A known load torque is a second input (role `load`, N·m).
    pub load_input: bool,
    /// Integration.
    pub sampling: Sampling,
}

impl AxisGrey {
    /// The roles and accepted quantities of an axis recording.
    pub const ROLES: &'static [(&'static str, &'static [Quantity])] = &[
        ("t", &[Quantity::Time]),
        ("u", &[Quantity::Current]),
        ("y", &[Quantity::Length, Quantity::Angle, Quantity::Velocity, Quantity::AngularRate]),
        ("load", &[Quantity::Torque]),
    ];

    /// The model of a recording.
    pub fn for_data(
        axis: AxisParams<f64>,
        ripple_nm: f64,
        data: &Dataset,
        n_sub: u32,
        delay_s: f64,
    ) -> Result<Self, String> {
        let y = data.signal("y").ok_or("the axis needs an output column (role y)")?;
        let output = match y.quantity {
            Quantity::Length => AxisOutput::Position,
            Quantity::Angle => AxisOutput::Angle,
            Quantity::Velocity => AxisOutput::Velocity,
            Quantity::AngularRate => AxisOutput::Rate,
            _ => return Err(format!("column `{}`: not a position or velocity", y.column)),
        };
        if axis.compliance.is_some() {
            return Err("the axis model is rigid (eq. 3): no two-mass compliance".into());
        }
        Ok(Self {
            axis,
            ripple_nm,
            output,
            load_input: data.signal("load").is_some(),
            sampling: Sampling { dt_s: data.dt_s, n_sub, delay_s },
        })
    }

    /// The axis parameters with `theta` (in [`AXIS_PARAMETERS`] order).
    pub fn axis_with(&self, theta: &[f64]) -> (AxisParams<f64>, f64) {
        let mut a = self.axis;
        a.kt_nm_per_a = theta[0];
        a.inertia_kg_m2 = theta[1];
        a.damping_nm_s_per_rad = theta[2];
        a.friction.coulomb_nm = theta[3];
        a.friction.static_nm = theta[4];
        a.friction.stribeck_rad_s = theta[5];
        a.friction.viscous_nm_s_per_rad = theta[6];
        a.torque_lag_s = theta[7];
        (a, theta[8])
    }

    fn to_angle(&self, y: f64) -> f64 {
        match self.output {
            AxisOutput::Position | AxisOutput::Velocity => y * self.axis.rad_per_m(),
            AxisOutput::Angle | AxisOutput::Rate => y,
        }
    }
}

struct AxisSim {
    table: XyTable<f64>,
    rk: Rk4<f64, XY_STATES>,
    model: AxisGrey,
    rest: [f64; XY_STATES],
    rad_per_m: f64,
}

impl Simulator for AxisSim {
    fn n_states(&self) -> usize {
        3
    }

    fn n_outputs(&self) -> usize {
        1
    }

    fn step(&mut self, x: &mut [f64], u_prev: &[f64], u: &[f64]) {
        let mut s = self.rest;
        s[X_ANGLE] = x[0];
        s[X_RATE] = x[1];
        s[X_CURRENT] = x[2];
        // The load is not the controller's: it is not delayed.
        let load = |u: &[f64]| if self.model.load_input { u[1] } else { 0.0 };
        let a = XyInput { current_cmd_a: [u_prev[0], 0.0], load_nm: [load(u), 0.0] };
        let b = XyInput { current_cmd_a: [u[0], 0.0], load_nm: [load(u), 0.0] };
        let m = &self.model.sampling;
        advance(&mut self.rk, &self.table, &mut s, &a, &b, m.dt_s, m.delay_s, m.n_sub);
        x[0] = s[X_ANGLE];
        x[1] = s[X_RATE];
        x[2] = s[X_CURRENT];
    }

    fn output(&self, x: &[f64], y: &mut [f64]) {
        y[0] = match self.model.output {
            AxisOutput::Position => x[0] / self.rad_per_m,
            AxisOutput::Angle => x[0],
            AxisOutput::Velocity => x[1] / self.rad_per_m,
            AxisOutput::Rate => x[1],
        };
    }
}

impl GreyBox for AxisGrey {
    fn kind(&self) -> &'static str {
        "xy-axis"
    }

    fn parameters(&self) -> Vec<Parameter> {
        let a = &self.axis;
        let values = [
            a.kt_nm_per_a,
            a.inertia_kg_m2,
            a.damping_nm_s_per_rad,
            a.friction.coulomb_nm,
            a.friction.static_nm,
            a.friction.stribeck_rad_s,
            a.friction.viscous_nm_s_per_rad,
            a.torque_lag_s,
            self.ripple_nm,
        ];
        AXIS_PARAMETERS
            .iter()
            .zip(values)
            .map(|((n, u), v)| Parameter { name: n.to_string(), unit: u.to_string(), value: v })
            .collect()
    }

    fn simulator(&self, theta: &[f64]) -> Result<Box<dyn Simulator>, String> {
        let (axis, ripple_nm) = self.axis_with(theta);
        let params = XyTableParams {
            x: axis,
            y: AxisParams::paper_y(),
            coupling: CouplingParams { kappa_a: 0.0, kappa_v: 0.0, ripple_nm },
        };
        params.validate().map_err(|e| e.to_string())?;
        // The other axis rests mid-travel with no current (it never moves
        // the identified one: no coupling).
        let mut rest = [0.0; XY_STATES];
        rest[Y_ANGLE] = 0.5 * params.y.travel_m * params.y.rad_per_m();
        Ok(Box::new(AxisSim {
            table: XyTable::new(params),
            rk: Rk4::new(),
            model: self.clone(),
            rest,
            rad_per_m: axis.rad_per_m(),
        }))
    }

    fn n_inputs(&self) -> usize {
        if self.load_input {
            2
        } else {
            1
        }
    }

    fn inputs(&self, data: &Dataset) -> Vec<f64> {
        let u = &data.signal("u").expect("checked").values;
        match data.signal("load") {
            Some(l) if self.load_input => u.iter().zip(&l.values).flat_map(|(a, b)| [*a, *b]).collect(),
            _ => u.clone(),
        }
    }

    fn output_roles(&self) -> Vec<&'static str> {
        vec!["y"]
    }

    fn outputs(&self, data: &Dataset) -> Vec<Vec<f64>> {
        vec![data.signal("y").expect("checked").values.clone()]
    }

    fn initial_state(&self, _theta: &[f64], data: &Dataset) -> (Vec<f64>, Vec<bool>, Vec<f64>) {
        let y = &data.signal("y").expect("checked").values;
        let u0 = data.signal("u").expect("checked").values[0];
        let dt = data.dt_s;
        let (angle, rate, angle_free) = match self.output {
            AxisOutput::Position | AxisOutput::Angle => {
                let rate = if y.len() > 2 { self.to_angle(y[2] - y[0]) / (2.0 * dt) } else { 0.0 };
                (self.to_angle(y[0]), rate, true)
            }
            AxisOutput::Velocity | AxisOutput::Rate => {
                (0.5 * self.axis.travel_m * self.axis.rad_per_m(), self.to_angle(y[0]), false)
            }
        };
        (vec![angle, rate, u0], vec![angle_free, true, false], vec![1.0, 1.0, 1.0])
    }

    fn operating_point(&self, _theta: &[f64], data: &Dataset) -> (Vec<f64>, Vec<f64>) {
        let (x0, _, _) = self.initial_state(_theta, data);
        let u = self.inputs(data);
        let n_u = self.n_inputs();
        let n = u.len() / n_u;
        let ubar: Vec<f64> = (0..n_u).map(|j| (0..n).map(|k| u[k * n_u + j]).sum::<f64>() / n as f64).collect();
        (x0, ubar)
    }
}

/// A simulator and the predictor gain (`None`: simulation).
pub type Setup = (Box<dyn Simulator>, Option<DMatrix<f64>>);

/// What a criterion needs of a model at `theta`: the simulator and, for
/// the prediction criterion, the gain (`r` the noise variances per output).
pub fn setup(
    model: &dyn GreyBox,
    theta: &[f64],
    data: &Dataset,
    criterion: Criterion,
    r: &[f64],
) -> Result<Setup, String> {
    let mut sim = model.simulator(theta)?;
    let (_, _, scale) = model.initial_state(theta, data);
    let (xbar, ubar) = model.operating_point(theta, data);
    let k = match criterion {
        Criterion::Simulation => None,
        Criterion::Prediction => {
            let k = predictor_gain(sim.as_mut(), &xbar, &ubar, &scale, r)
                .ok_or("the model's linearization at the operating point is not finite")?;
            Some(k)
        }
    };
    Ok((sim, k))
}

/// The spectral radius of the model's sampled linearization at the data's
/// operating point (> 1: open-loop unstable).
pub fn open_loop_radius(model: &dyn GreyBox, theta: &[f64], data: &Dataset) -> Option<f64> {
    let mut sim = model.simulator(theta).ok()?;
    let (_, _, scale) = model.initial_state(theta, data);
    let (xbar, ubar) = model.operating_point(theta, data);
    let (a, _) = linearize(sim.as_mut(), &xbar, &ubar, &scale)?;
    Some(spectral_radius(&a))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::Signal;

    fn maglev_data(n: usize, u: f64) -> Dataset {
        let sig = |role: &str, q: Quantity, v: f64| Signal {
            role: role.into(),
            column: role.into(),
            unit: "".into(),
            quantity: q,
            values: vec![v; n],
        };
        Dataset::from_signals("t", 1e-3, vec![sig("u", Quantity::Current, u), sig("y", Quantity::Length, 4e-3)])
            .unwrap()
    }

    #[test]
    fn the_predictor_gain_mirrors_the_unstable_pole_and_leaves_stable_ones_alone() {
        // The ball behind the amplifier at 4 mm: sampled poles e^{±aT} and
        // the current loop's. With Q = 0 the predictor A − K C has 1/λ for
        // λ = e^{aT} and keeps e^{−aT}.
        let d = maglev_data(100, 3.6);
        let m = MaglevGrey::for_data(MaglevPhysical::default(), Drive::CurrentAmplifier, &d, 4, 0.0).unwrap();
        let theta: Vec<f64> = m.parameters().iter().map(|p| p.value).collect();
        let mut sim = m.simulator(&theta).unwrap();
        let (_, _, scale) = m.initial_state(&theta, &d);
        let (xbar, ubar) = m.operating_point(&theta, &d);
        let (a, c) = linearize(sim.as_mut(), &xbar, &ubar, &scale).unwrap();
        let k = predictor_gain(sim.as_mut(), &xbar, &ubar, &scale, &[1e-12]).unwrap();
        let closed = &a - &k * &c;
        let mut mods: Vec<f64> = closed.complex_eigenvalues().iter().map(|z| z.norm()).collect();
        mods.sort_by(f64::total_cmp);
        let lam = (2.0 * 9.81 / 4e-3_f64).sqrt() * 1e-3;
        const POLE_TOLERANCE: f64 = 1e-3;
        assert!(spectral_radius(&a) > 1.0);
        assert!((mods[2] - (-lam).exp()).abs() < POLE_TOLERANCE, "{mods:?}");
        assert!((mods[1] - (-lam).exp()).abs() < POLE_TOLERANCE, "{mods:?}");
        // Independent of the noise level (single output, Q = 0).
        let k2 = predictor_gain(sim.as_mut(), &xbar, &ubar, &scale, &[1e-6]).unwrap();
        assert!((&k - &k2).abs().max() < 1e-6 * k.abs().max());
    }

    #[test]
    fn simulating_the_held_ball_with_its_equilibrium_input_keeps_it_there() {
        let d = maglev_data(50, 0.0);
        for (drive, volts) in [(Drive::CurrentAmplifier, false), (Drive::Voltage, true)] {
            let mut d2 = d.clone();
            if volts {
                d2.signals[0].quantity = Quantity::Voltage;
            }
            let m = MaglevGrey::for_data(MaglevPhysical::default(), drive, &d2, 4, 0.0).unwrap();
            let theta: Vec<f64> = m.parameters().iter().map(|p| p.value).collect();
            let (x, u) = m.operating_point(&theta, &d2);
            let inputs = vec![u[0]; 50];
            let mut sim = m.simulator(&theta).unwrap();
            let y = run(sim.as_mut(), &x, None, &inputs, 1, &[vec![0.0; 50]]).unwrap();
            assert!((y[0][49] - 4e-3).abs() < 1e-12, "{drive:?}: {}", y[0][49]);
        }
    }
}
