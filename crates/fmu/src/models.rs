//! The three controller FMUs and their variable tables.
//!
//! - `rbf-pid`: [`SelfTuningPid`], paper B's RBF-NN self-tuning incremental
//!   PID for any SISO plant; defaults [`SelfTuningPidParams::default`]
//!   (paper B's rig: gap in mm in, DAC volts out).
//! - `pid`: the same with the tuning off (`tuning = None`): fixed gains, no
//!   identifier, so the tuning and identifier parameters are not listed.
//! - `rrnn-smc`: one axis of paper A's controller, [`RrnnSmc<f64, 10>`],
//!   with the law (`rrnn_smc`, `rnn`, `smc_pid`) an enumeration parameter;
//!   defaults [`AxisControllerParams::default`] (paper A's x axis).
//!
//! A table line per variable: adding a field to a `Params` struct is one
//! `param!` line here. Units are those of the defaults (for `rbf-pid`,
//! paper B's rig: measurement mm, command V; another plant reads them as its
//! own measurement and command units).

use neuroctl_core::control::rrnn_smc::{
    AxisControllerParams, AxisDiagnostics, AxisMeasurement, AxisReference, RrnnSmc,
};
use neuroctl_core::control::self_tuning_pid::{SelfTuningPid, SelfTuningPidDiagnostics, SelfTuningPidParams};
use neuroctl_core::control::Controller;

use crate::vars::{at_least, param, range, Model, Variable, ANY};
use crate::{input, output, param};

/// Paper A's hidden neurons per axis.
pub const HIDDEN: usize = 10;

/// Which controller an FMU holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// `rbf-pid`.
    RbfPid,
    /// `pid`.
    Pid,
    /// `rrnn-smc`.
    RrnnSmc,
}

impl Kind {
    /// Every kind.
    pub const ALL: [Kind; 3] = [Kind::RbfPid, Kind::Pid, Kind::RrnnSmc];

    /// The name the CLI takes (`neuroctl fmu NAME`).
    pub fn name(&self) -> &'static str {
        match self {
            Kind::RbfPid => "rbf-pid",
            Kind::Pid => "pid",
            Kind::RrnnSmc => "rrnn-smc",
        }
    }

    /// The kind named `name`.
    pub fn by_name(name: &str) -> Option<Kind> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }

    /// The FMI `modelIdentifier`: the shared library's file name
    /// (`binaries/linux64/<id>.so`), a C identifier.
    pub fn model_identifier(&self) -> &'static str {
        match self {
            Kind::RbfPid => "neuroctl_rbf_pid",
            Kind::Pid => "neuroctl_pid",
            Kind::RrnnSmc => "neuroctl_rrnn_smc",
        }
    }

    /// One line on what it is.
    pub fn description(&self) -> &'static str {
        match self {
            Kind::RbfPid => {
                "RBF-NN self-tuning incremental PID (S.-C. Chen and C.-Y. Kuo, RBF neural network based nonlinear \
                 gain controller to improve magnetic levitation system performance)"
            }
            Kind::Pid => "Incremental PID with fixed gains (the rbf-pid with its tuning off)",
            Kind::RrnnSmc => {
                "One axis of the robust recurrent-neural-network sliding-mode controller (P.-C. Hsieh and F.-J. Lin, \
                 robust RRNN sliding-mode control of the X-Y table of a CNC machine tool)"
            }
        }
    }
}

/// `rbf-pid` and `pid`: [`SelfTuningPid`] on one reference and one
/// measurement.
pub struct Stp;

/// The inputs of [`Stp`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StpInputs {
    /// r, the reference (measurement units).
    pub reference: f64,
    /// y, the measurement.
    pub measurement: f64,
}

impl Model for Stp {
    type Params = SelfTuningPidParams<f64>;
    type Inputs = StpInputs;
    type Controller = SelfTuningPid<f64>;
    type Diagnostics = SelfTuningPidDiagnostics<f64>;

    fn validate(p: &Self::Params) -> Result<(), String> {
        p.validate().map_err(|e| e.to_string())
    }

    fn sample_period_s(p: &Self::Params) -> f64 {
        p.dt_s
    }

    fn build(p: &Self::Params) -> (Self::Controller, f64) {
        // Before its first sample the controller holds the bias U₀.
        (SelfTuningPid::new(*p), p.bias)
    }

    fn update(c: &mut Self::Controller, i: &Self::Inputs) -> (f64, Self::Diagnostics) {
        let (u, d) = c.update(&i.reference, &i.measurement);
        (u, *d)
    }
}

/// `rrnn-smc`: [`RrnnSmc`] with paper A's 10 hidden neurons, one axis.
pub struct Rrnn;

/// The parameters of the `rrnn-smc` FMU: the axis controller's, and the
/// steady command of a clean start.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RrnnParams {
    /// The controller's parameters.
    pub axis: AxisControllerParams<f64>,
    /// The steady command the axis starts with (A), within ±`u_max_a`: the
    /// controller's integral is preloaded so that its first command, on the
    /// trajectory (e = ė = 0), equals it ([`RrnnSmc::preload_command`]; the
    /// clean start of `neuroctl run`, where it is the drive current the
    /// table starts with). Applied whenever the controller is built: at
    /// `fmi2ExitInitializationMode`, also after `fmi2Reset`. 0: no preload.
    pub initial_command_a: f64,
}

impl Default for RrnnParams {
    /// [`AxisControllerParams::default`] (paper A's x axis), no preload.
    fn default() -> Self {
        Self { axis: AxisControllerParams::default(), initial_command_a: 0.0 }
    }
}

impl RrnnParams {
    /// The axis controller's `validate()`, then the preload: finite, within
    /// ±`u_max_a`, and reachable (K_s λ² > 0) unless it is 0.
    pub fn validate(&self) -> Result<(), String> {
        let (p, u0) = (&self.axis, self.initial_command_a);
        p.validate().map_err(|e| e.to_string())?;
        if !u0.is_finite() {
            return Err(format!("initial_command_a = {u0} is not finite"));
        }
        if u0.abs() > p.u_max_a {
            return Err(format!(
                "initial_command_a = {u0} A is beyond the drive's limit u_max_a = {} A (a steady command is within it)",
                p.u_max_a
            ));
        }
        if u0 != 0.0 && p.ks * p.lambda_per_s * p.lambda_per_s <= 0.0 {
            return Err(format!(
                "initial_command_a = {u0} A cannot be preloaded with ks = {} and lambda_per_s = {}: the preload is \
                 the integral term ks lambda^2 int e, which needs both above 0",
                p.ks, p.lambda_per_s
            ));
        }
        Ok(())
    }
}

/// The inputs of [`Rrnn`]: the reference trajectory and the encoder angle
/// (the rate is estimated from the angle, as on the rig).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RrnnInputs {
    /// θ_m, θ̇_m, θ̈_m.
    pub reference: AxisReference<f64>,
    /// θ_r.
    pub angle_rad: f64,
}

impl Model for Rrnn {
    type Params = RrnnParams;
    type Inputs = RrnnInputs;
    type Controller = RrnnSmc<f64, HIDDEN>;
    type Diagnostics = AxisDiagnostics<f64>;

    fn validate(p: &Self::Params) -> Result<(), String> {
        p.validate()
    }

    fn sample_period_s(p: &Self::Params) -> f64 {
        p.axis.dt_s
    }

    fn build(p: &Self::Params) -> (Self::Controller, f64) {
        // Preloaded with the steady command, which the drive holds before
        // the first sample; the diagnostics start at zero.
        let mut c = RrnnSmc::new(p.axis);
        c.preload_command(p.initial_command_a);
        (c, p.initial_command_a)
    }

    fn update(c: &mut Self::Controller, i: &Self::Inputs) -> (f64, Self::Diagnostics) {
        let (u, d) = c.update(&i.reference, &AxisMeasurement { angle_rad: i.angle_rad, rate_rad_s: None });
        (u, *d)
    }
}

/// A disabled optional value reads 0 (`Some(v)` for any other).
fn opt(v: Option<f64>) -> f64 {
    v.unwrap_or(0.0)
}

fn some_unless_zero(v: f64) -> Option<f64> {
    (v != 0.0).then_some(v)
}

/// The largest gain or rate `validate()` accepts.
const BIG: f64 = 1e6;
const FAST: f64 = 1e9;

/// A gain-adaptation rate η_X (the tuning is on in `rbf-pid`).
macro_rules! rate {
    ($name:literal, $desc:literal, $field:ident) => {
        param::<M, _>(
            $name,
            "V2/mm4",
            range(0.0, FAST),
            $desc,
            |p| p.tuning.map_or(0.0, |t| t.$field),
            |p, x| {
                if let Some(t) = &mut p.tuning {
                    t.$field = x
                }
            },
        )
    };
}

/// The variables of `rbf-pid` (`tuned`) or `pid`.
pub fn stp_variables(tuned: bool) -> Vec<Variable<Stp>> {
    type M = Stp;
    let mut v: Vec<Variable<Stp>> = vec![
        input!("reference", "mm", "r, the reference (setpoint), in the measurement's units", i => i.reference),
        input!("measurement", "mm", "y, the measurement (for the maglev: the gap from the sensor polynomial)", i => i.measurement),
        output!("command", "V", "U, the command of the last sample, within [output_min, output_max]", o => o.command),
        output!("diag.measurement", "mm", "y received (unfiltered)", o => o.diag.measurement),
        output!("diag.measurement_filtered", "mm", "The filtered measurement (eq. 41)", o => o.diag.measurement_filtered),
        output!("diag.error", "mm", "e = r - filtered y", o => o.diag.error),
        output!("diag.u", "V", "The PID output u, before the bias and the action", o => o.diag.u),
        output!("diag.u_filtered", "V", "The filtered PID output", o => o.diag.u_filtered),
        output!("diag.p", "V", "The proportional increment Kp xp", o => o.diag.p),
        output!("diag.i", "V", "The integral increment Ki xi", o => o.diag.i),
        output!("diag.d", "V", "The derivative increment Kd xd", o => o.diag.d),
        output!("diag.gains.kp", "V/mm", "Kp used this sample", o => o.diag.gains.kp),
        output!("diag.gains.ki", "V/mm", "Ki used this sample", o => o.diag.gains.ki),
        output!("diag.gains.kd", "V/mm", "Kd used this sample", o => o.diag.gains.kd),
        output!("diag.jacobian", "mm/V", "The identified Jacobian dy/du (eq. 32); 0 with fixed gains", o => o.diag.jacobian),
        output!("diag.identifier_error", "mm", "The identifier's error e_m; 0 with fixed gains", o => o.diag.identifier_error),
        output!("diag.rejected", "", "Samples rejected so far (a non-finite input)", o => o.diag.rejected),
        param!("dt_s", "s", range(1e-6, 1.0), "T, the sample period: the communication step size", p => p.dt_s),
        param!("gains.kp", "V/mm", range(0.0, BIG), "Initial (rbf-pid) or fixed (pid) Kp", p => p.gains.kp),
        param!("gains.ki", "V/mm", range(0.0, BIG), "Initial or fixed Ki per sample (= KI T)", p => p.gains.ki),
        param!("gains.kd", "V/mm", range(0.0, BIG), "Initial or fixed Kd per sample (= KD / T)", p => p.gains.kd),
    ];
    if tuned {
        let tuning: Vec<Variable<Stp>> = vec![
            rate!("tuning.eta_p", "eta_P, the adaptation rate of Kp", eta_p),
            rate!("tuning.eta_i", "eta_I, the adaptation rate of Ki", eta_i),
            rate!("tuning.eta_d", "eta_D, the adaptation rate of Kd", eta_d),
            param!("identifier.learning_rate", "", range(0.0, 100.0), "mu, the identifier's learning rate (eq. 21)", p => p.identifier.learning_rate),
            param!("identifier.momentum", "", range(0.0, 1.0), "rho, its momentum factor, below 1", p => p.identifier.momentum),
            param!("identifier.min_width", "", range(f64::EPSILON, BIG), "eta_min, the smallest RBF width", p => p.identifier.min_width),
            param!("identifier_input", "", ANY, "The identifier's first input: command (U(k-1)) or pid_output (eq. 16 as printed)", p => p.identifier_input),
            param!("identifier.initial.centres[1,1]", "V", ANY, "Initial centre of neuron 1, command coordinate", p => p.identifier.initial.centres[0][0]),
            param!("identifier.initial.centres[1,2]", "mm", ANY, "Initial centre of neuron 1, measurement coordinate", p => p.identifier.initial.centres[0][1]),
            param!("identifier.initial.centres[2,1]", "V", ANY, "Initial centre of neuron 2, command coordinate", p => p.identifier.initial.centres[1][0]),
            param!("identifier.initial.centres[2,2]", "mm", ANY, "Initial centre of neuron 2, measurement coordinate", p => p.identifier.initial.centres[1][1]),
            param!("identifier.initial.centres[3,1]", "V", ANY, "Initial centre of neuron 3, command coordinate", p => p.identifier.initial.centres[2][0]),
            param!("identifier.initial.centres[3,2]", "mm", ANY, "Initial centre of neuron 3, measurement coordinate", p => p.identifier.initial.centres[2][1]),
            param!("identifier.initial.widths[1]", "", at_least(0.0), "Initial width of neuron 1 (>= min_width)", p => p.identifier.initial.widths[0]),
            param!("identifier.initial.widths[2]", "", at_least(0.0), "Initial width of neuron 2 (>= min_width)", p => p.identifier.initial.widths[1]),
            param!("identifier.initial.widths[3]", "", at_least(0.0), "Initial width of neuron 3 (>= min_width)", p => p.identifier.initial.widths[2]),
            param!("identifier.initial.weights[1]", "mm", ANY, "Initial output weight of neuron 1", p => p.identifier.initial.weights[0]),
            param!("identifier.initial.weights[2]", "mm", ANY, "Initial output weight of neuron 2", p => p.identifier.initial.weights[1]),
            param!("identifier.initial.weights[3]", "mm", ANY, "Initial output weight of neuron 3", p => p.identifier.initial.weights[2]),
            param!("robust.sigma_per_s", "1/s", range(0.0, FAST), "sigma-modification: the rate at which each gain returns to its designed value under zero error; 0 = off", p => p.robust.leakage.sigma_per_s),
            param!("robust.e_sigma", "1/(s.mm)", range(0.0, FAST), "e-modification: a leak of e_sigma |e| towards the designed gains; 0 = off", p => p.robust.leakage.e_sigma),
            param!("robust.dead_zone", "mm", range(0.0, FAST), "Dead zone on e: no gain step while |e| is within it; 0 = off", p => p.robust.dead_zone),
            param!("robust.saturation", "", ANY, "What the gain law does while the last command was at an end of the span: ignore, freeze or conditional", p => p.robust.saturation),
            param!("robust.normalization", "V2/mm4", range(0.0, FAST), "gamma_n of the normalized step, divided by 1 + gamma_n J^2 |x|^2; 0 = off", p => p.robust.normalization),
            param!("robust.gain_bound", "", ANY, "How each gain is kept in [0, gain_max_ratio K(0)]: clamp, project or off", p => p.robust.gain_bound),
            param!("robust.gain_max_ratio", "", range(0.0, FAST), "The upper end of each gain over its designed value (0 or >= 1); 0 = no upper end", p => p.robust.gain_max_ratio),
            param!("robust.projection_band", "", range(0.0, 0.5), "The projection's band as a fraction of each designed gain (> 0 to project)", p => p.robust.projection_band),
        ];
        v.extend(tuning);
    }
    let rest: Vec<Variable<Stp>> = vec![
        param::<M, _>(
            "measurement_filter_hz",
            "Hz",
            at_least(0.0),
            "Cutoff of the eq. (41) low-pass on the measurement, below 1/(2 dt_s); 0 = no filter",
            |p| opt(p.measurement_filter_hz),
            |p, x| p.measurement_filter_hz = some_unless_zero(x),
        ),
        param::<M, _>(
            "output_filter_hz",
            "Hz",
            at_least(0.0),
            "Cutoff of the eq. (41) low-pass on the PID output, below 1/(2 dt_s); 0 = no filter",
            |p| opt(p.output_filter_hz),
            |p, x| p.output_filter_hz = some_unless_zero(x),
        ),
        param!("prewarp", "", ANY, "Pre-warp both filters (the paper does not)", p => p.prewarp),
        param!("action", "", ANY, "direct (U = U0 + u) or reverse (U = U0 - u) acting", p => p.action),
        param!("bias", "V", range(-BIG, BIG), "U0, the command bias (eq. 10), within [output_min, output_max]", p => p.bias),
        param::<M, _>(
            "bias_per_reference",
            "V/mm",
            range(-BIG, BIG),
            "s: schedule the bias on the reference, U0 = s r; 0 = fixed bias",
            |p| opt(p.bias_per_reference),
            |p, x| p.bias_per_reference = some_unless_zero(x),
        ),
        param!("output_min", "V", range(-BIG, BIG), "Lowest command (the maglev DAC: 0 V)", p => p.output_min),
        param!("output_max", "V", range(-BIG, BIG), "Highest command (the maglev DAC: 10 V), above output_min", p => p.output_max),
    ];
    v.extend(rest);
    v
}

/// The variables of `rrnn-smc`.
pub fn rrnn_variables() -> Vec<Variable<Rrnn>> {
    type M = Rrnn;
    vec![
        input!("reference.angle_rad", "rad", "theta_m, the reference angle", i => i.reference.angle_rad),
        input!("reference.rate_rad_s", "rad/s", "d theta_m/dt, the reference rate", i => i.reference.rate_rad_s),
        input!("reference.accel_rad_s2", "rad/s2", "The reference acceleration (model feedforward only)", i => i.reference.accel_rad_s2),
        input!("measurement.angle_rad", "rad", "theta_r, the encoder angle (the rate is estimated from it)", i => i.angle_rad),
        output!("command", "A", "U, the current command of the last sample, within +-u_max_a", o => o.command),
        output!("diag.u", "A", "U after saturation", o => o.diag.u),
        output!("diag.s", "rad/s", "S, the sliding variable (eq. 11)", o => o.diag.s),
        output!("diag.e", "rad", "e = theta_m - theta_r", o => o.diag.e),
        output!("diag.edot", "rad/s", "de/dt (reference rate minus the filtered encoder rate)", o => o.diag.edot),
        output!("diag.w_rnn", "A", "W_RNN, the recurrent network's output", o => o.diag.w_rnn),
        output!("diag.h_hat", "A", "H, the robust compensator (eq. 44)", o => o.diag.h_hat),
        output!("diag.phi_norm", "A", "|Phi|, the norm of the output weights", o => o.diag.phi_norm),
        output!("diag.rejected", "", "Samples rejected so far (a non-finite input or update)", o => o.diag.rejected),
        param!("dt_s", "s", range(1e-6, 1.0), "T, the sample period: the communication step size", p => p.axis.dt_s),
        param!("law", "", ANY, "rrnn_smc, rnn or smc_pid", p => p.axis.law),
        param!("lambda_per_s", "1/s", range(0.0, FAST), "lambda of S = de/dt + 2 lambda e + lambda^2 int e", p => p.axis.lambda_per_s),
        param!("ks", "A.s/rad", range(0.0, FAST), "Ks, the sliding-mode gain", p => p.axis.ks),
        param!("alpha[1]", "A/rad", range(0.0, FAST), "alpha1, rate of the output weights Phi (eq. 39)", p => p.axis.alpha[0]),
        param!("alpha[2]", "1/(rad.A)", range(0.0, FAST), "alpha2, rate of the widths (eq. 40)", p => p.axis.alpha[1]),
        param!("alpha[3]", "1/(rad.A)", range(0.0, FAST), "alpha3, rate of the centres (eq. 41)", p => p.axis.alpha[2]),
        param!("alpha[4]", "1/(rad.A)", range(0.0, FAST), "alpha4, rate of the recurrent gains (eq. 42)", p => p.axis.alpha[3]),
        param!("alpha[5]", "A/rad", range(0.0, FAST), "alpha5, rate of the robust compensator H (eq. 44)", p => p.axis.alpha[4]),
        param!("per_sample_rates", "", ANY, "Read the rates as per-sample increments instead of per second", p => p.axis.per_sample_rates),
        param!("e_scale_rad", "rad", range(1e-12, FAST), "e_scale, the network's input scale of e", p => p.axis.e_scale_rad),
        param!("edot_scale_rad_s", "rad/s", range(1e-12, FAST), "The network's input scale of de/dt", p => p.axis.edot_scale_rad_s),
        param!("u_max_a", "A", range(1e-9, FAST), "U_max, the drive's current limit", p => p.axis.u_max_a),
        param!("delta_min", "", range(1e-9, FAST), "delta_min, the smallest width (projection)", p => p.axis.delta_min),
        param!("r_max", "", range(0.0, FAST), "r_max, the largest recurrent gain (projection)", p => p.axis.r_max),
        param!("velocity_filter_hz", "Hz", at_least(0.0), "Cutoff of the encoder-rate filter, in (0, 1/(2 dt_s))", p => p.axis.velocity_filter_hz),
        param!("model_feedforward", "", ANY, "Add the ideal computed-torque term of the nominal model (eq. 19)", p => p.axis.model_feedforward),
        param!("a_n", "1/s", range(-FAST, FAST), "A_n = -B/J of the nominal model", p => p.axis.a_n),
        param!("b_n", "rad/(s2.A)", range(1e-12, FAST), "B_n = Kt/J of the nominal model", p => p.axis.b_n),
        param!("robust.sigma_per_s", "1/s", range(0.0, FAST), "sigma-modification: the rate at which every adapted parameter returns to its initial value under zero error; 0 = off", p => p.axis.robust.leakage.sigma_per_s),
        param!("robust.e_sigma", "1/rad", range(0.0, FAST), "e-modification: a leak of e_sigma |S| towards the initial values; 0 = off", p => p.axis.robust.leakage.e_sigma),
        param!("robust.dead_zone_rad_s", "rad/s", range(0.0, FAST), "Dead zone on S: no gradient step while |S| is within it; 0 = off", p => p.axis.robust.dead_zone_rad_s),
        param!("robust.saturation", "", ANY, "What the adaptation and int e do while |U| >= u_max_a: ignore, freeze or conditional", p => p.axis.robust.saturation),
        param!("robust.phi_bound", "", ANY, "How each |Phi_k| <= u_max_a is kept: clamp, project or off", p => p.axis.robust.phi_bound),
        param!("robust.h_bound", "", ANY, "How |H| <= u_max_a is kept: clamp, project or off", p => p.axis.robust.h_bound),
        param!("robust.r_bound", "", ANY, "How each |r_k| <= r_max is kept: clamp, project or off", p => p.axis.robust.r_bound),
        param!("robust.delta_bound", "", ANY, "How each width >= delta_min is kept: clamp, project or off", p => p.axis.robust.delta_bound),
        param!("robust.projection_band", "", range(0.0, 0.5), "The projection's band as a fraction of each set's scale (> 0 to project)", p => p.axis.robust.projection_band),
        param!(
            "initial_command_a",
            "A",
            range(-FAST, FAST),
            "The steady command the axis starts with, within +-u_max_a; preloads the integral so the first command \
             equals it (RrnnSmc::preload_command, needs ks lambda^2 > 0); 0 = no preload",
            p => p.initial_command_a
        ),
    ]
}

/// The default parameters of `kind` (the Rust `Default`s).
pub fn stp_defaults(kind: Kind) -> SelfTuningPidParams<f64> {
    let p = SelfTuningPidParams::<f64>::default();
    match kind {
        Kind::Pid => SelfTuningPidParams { tuning: None, ..p },
        _ => p,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vars::{describe, Causality};
    use neuroctl_core::control::pid::PidGains;
    use neuroctl_core::control::robust::Leakage;
    use neuroctl_core::control::rrnn_smc::AxisRobust;
    use neuroctl_core::control::rrnn_smc::Law;
    use neuroctl_core::control::self_tuning_pid::{GainRobust, GainTuning};
    use neuroctl_core::nn::rbf::{Rbf, RbfIdentifierParams};

    fn names<M: Model>(vars: &[Variable<M>], p: &M::Params, c: Causality) -> Vec<&'static str> {
        describe(vars, p, &Default::default()).into_iter().filter(|v| v.causality == c).map(|v| v.name).collect()
    }

    fn has(names: &[&str], field: &str) -> bool {
        names.iter().any(|n| *n == field || n.starts_with(&format!("{field}.")) || n.starts_with(&format!("{field}[")))
    }

    /// Every field of the controllers' `Params` and `Diagnostics` structs is
    /// a variable. The patterns are exhaustive (no `..`): a field added to a
    /// core struct stops this test from compiling until the table has it.
    #[test]
    fn every_params_and_diagnostics_field_is_a_variable() {
        let p = stp_defaults(Kind::RbfPid);
        let SelfTuningPidParams {
            dt_s: _,
            gains: PidGains { kp: _, ki: _, kd: _ },
            tuning: Some(GainTuning { eta_p: _, eta_i: _, eta_d: _ }),
            identifier:
                RbfIdentifierParams {
                    learning_rate: _,
                    momentum: _,
                    min_width: _,
                    initial: Rbf { centres: _, widths: _, weights: _ },
                },
            identifier_input: _,
            measurement_filter_hz: _,
            output_filter_hz: _,
            prewarp: _,
            action: _,
            bias: _,
            bias_per_reference: _,
            output_min: _,
            output_max: _,
            robust:
                GainRobust {
                    leakage: Leakage { sigma_per_s: _, e_sigma: _ },
                    dead_zone: _,
                    saturation: _,
                    normalization: _,
                    gain_bound: _,
                    gain_max_ratio: _,
                    projection_band: _,
                },
        } = p
        else {
            panic!("rbf-pid tunes its gains")
        };
        let params = names(&stp_variables(true), &p, Causality::Parameter);
        for f in [
            "dt_s",
            "gains.kp",
            "gains.ki",
            "gains.kd",
            "tuning.eta_p",
            "tuning.eta_i",
            "tuning.eta_d",
            "identifier.learning_rate",
            "identifier.momentum",
            "identifier.min_width",
            "identifier.initial.centres",
            "identifier.initial.widths",
            "identifier.initial.weights",
            "identifier_input",
            "measurement_filter_hz",
            "output_filter_hz",
            "prewarp",
            "action",
            "bias",
            "bias_per_reference",
            "output_min",
            "output_max",
            "robust.sigma_per_s",
            "robust.e_sigma",
            "robust.dead_zone",
            "robust.saturation",
            "robust.normalization",
            "robust.gain_bound",
            "robust.gain_max_ratio",
            "robust.projection_band",
        ] {
            assert!(has(&params, f), "rbf-pid has no parameter {f}");
        }
        assert_eq!(params.iter().filter(|n| n.starts_with("identifier.initial.centres[")).count(), 6);

        let SelfTuningPidDiagnostics {
            measurement: _,
            measurement_filtered: _,
            error: _,
            u: _,
            u_filtered: _,
            p: _,
            i: _,
            d: _,
            gains: PidGains { kp: _, ki: _, kd: _ },
            jacobian: _,
            identifier_error: _,
            rejected: _,
        } = SelfTuningPidDiagnostics::<f64>::default();
        let outputs = names(&stp_variables(false), &stp_defaults(Kind::Pid), Causality::Output);
        for f in [
            "measurement",
            "measurement_filtered",
            "error",
            "u",
            "u_filtered",
            "p",
            "i",
            "d",
            "gains.kp",
            "gains.ki",
            "gains.kd",
            "jacobian",
            "identifier_error",
            "rejected",
        ] {
            assert!(has(&outputs, &format!("diag.{f}")), "pid has no output diag.{f}");
        }

        let a = RrnnParams::default();
        let RrnnParams { axis, initial_command_a: _ } = a;
        let AxisControllerParams {
            dt_s: _,
            law: _,
            lambda_per_s: _,
            ks: _,
            alpha: _,
            per_sample_rates: _,
            e_scale_rad: _,
            edot_scale_rad_s: _,
            u_max_a: _,
            delta_min: _,
            r_max: _,
            velocity_filter_hz: _,
            model_feedforward: _,
            a_n: _,
            b_n: _,
            robust:
                AxisRobust {
                    leakage: Leakage { sigma_per_s: _, e_sigma: _ },
                    dead_zone_rad_s: _,
                    saturation: _,
                    phi_bound: _,
                    h_bound: _,
                    r_bound: _,
                    delta_bound: _,
                    projection_band: _,
                },
        } = axis;
        let params = names(&rrnn_variables(), &a, Causality::Parameter);
        for f in [
            "dt_s",
            "law",
            "lambda_per_s",
            "ks",
            "alpha",
            "per_sample_rates",
            "e_scale_rad",
            "edot_scale_rad_s",
            "u_max_a",
            "delta_min",
            "r_max",
            "velocity_filter_hz",
            "model_feedforward",
            "a_n",
            "b_n",
            "initial_command_a",
            "robust.sigma_per_s",
            "robust.e_sigma",
            "robust.dead_zone_rad_s",
            "robust.saturation",
            "robust.phi_bound",
            "robust.h_bound",
            "robust.r_bound",
            "robust.delta_bound",
            "robust.projection_band",
        ] {
            assert!(has(&params, f), "rrnn-smc has no parameter {f}");
        }
        assert_eq!(params.iter().filter(|n| n.starts_with("alpha[")).count(), axis.alpha.len());
        let AxisDiagnostics { u: _, s: _, e: _, edot: _, w_rnn: _, h_hat: _, phi_norm: _, rejected: _ } =
            AxisDiagnostics::<f64>::default();
        let outputs = names(&rrnn_variables(), &a, Causality::Output);
        for f in ["u", "s", "e", "edot", "w_rnn", "h_hat", "phi_norm", "rejected"] {
            assert!(has(&outputs, &format!("diag.{f}")), "rrnn-smc has no output diag.{f}");
        }
    }

    /// The FMU computes what the controller computes: a run through the
    /// instance's accessors equals the controller called directly.
    #[test]
    fn a_model_sample_is_the_controllers_update() {
        let p = stp_defaults(Kind::RbfPid);
        let (mut c, u0) = Stp::build(&p);
        assert_eq!(u0, p.bias);
        let mut direct = SelfTuningPid::new(p);
        for k in 0..200 {
            let i = StpInputs { reference: 4.0, measurement: 4.0 + 0.3 * (0.05 * k as f64).sin() };
            let (u, d) = Stp::update(&mut c, &i);
            let (v, e) = direct.update(&i.reference, &i.measurement);
            assert_eq!((u, d), (v, *e));
        }
    }

    /// The preload: the first command on the trajectory (e = ė = 0) is
    /// `initial_command_a`, the same sample as the core controller
    /// preloaded directly, and the command before the first sample is it.
    #[test]
    fn a_preloaded_axis_starts_with_its_steady_command() {
        for law in [Law::RrnnSmc, Law::Rnn, Law::SmcPid] {
            let p = RrnnParams { axis: AxisControllerParams { law, ..Default::default() }, initial_command_a: 0.37 };
            p.validate().unwrap();
            let (mut c, before) = Rrnn::build(&p);
            assert_eq!(before, p.initial_command_a);
            let mut direct = RrnnSmc::<f64, HIDDEN>::new(p.axis);
            direct.preload_command(p.initial_command_a);
            let on_track = AxisReference { angle_rad: 1.5, rate_rad_s: 2.0, accel_rad_s2: 0.0 };
            for k in 0..50 {
                // Starting on the trajectory, then drifting off it.
                let i = RrnnInputs { reference: on_track, angle_rad: 1.5 - 1e-4 * (k * k) as f64 };
                let (u, d) = Rrnn::update(&mut c, &i);
                let (v, e) = direct.update(&i.reference, &AxisMeasurement { angle_rad: i.angle_rad, rate_rad_s: None });
                assert_eq!((u, d), (v, *e));
                if k == 0 {
                    assert!((u - p.initial_command_a).abs() < PRELOAD_TOLERANCE_A, "{law:?}: {u}");
                }
            }
        }
    }

    /// The first command of a preloaded axis on its trajectory equals the
    /// preload to this (A): one rounding of ∫e = u/(K_s λ²) and back.
    const PRELOAD_TOLERANCE_A: f64 = 1e-12;

    #[test]
    fn a_preload_beyond_the_limit_or_without_an_integral_term_is_refused() {
        let axis = AxisControllerParams::<f64>::default();
        let ok = RrnnParams { axis, initial_command_a: -axis.u_max_a };
        assert_eq!(ok.validate(), Ok(()));
        let e = RrnnParams { initial_command_a: axis.u_max_a * 1.001, ..ok }.validate().unwrap_err();
        assert!(e.contains("initial_command_a") && e.contains("u_max_a"), "{e}");
        let e = RrnnParams { initial_command_a: f64::NAN, ..ok }.validate().unwrap_err();
        assert!(e.contains("not finite"), "{e}");
        let no_integral = RrnnParams { axis: AxisControllerParams { ks: 0.0, ..axis }, initial_command_a: 0.5 };
        assert!(no_integral.validate().unwrap_err().contains("ks"));
        // Without a preload the same controller is fine.
        assert_eq!(RrnnParams { initial_command_a: 0.0, ..no_integral }.validate(), Ok(()));
    }
}
