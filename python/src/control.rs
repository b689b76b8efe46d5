//! The controllers as steppable Python objects: paper B's self-tuning PID
//! and paper A's per-axis RRNN sliding-mode controller. Defaults are the
//! core's (`SelfTuningPidParams::paper_b()`, `AxisControllerParams::
//! paper_a_x()/paper_a_y()`), keyword arguments override single fields, and
//! the core's `validate()` checks the result.

use neuroctl_core::control::pid::PidGains;
use neuroctl_core::control::robust::{Bound as ParamBound, SaturationRule};
use neuroctl_core::control::rrnn_smc::{AxisControllerParams, AxisMeasurement, AxisReference, Law, RrnnSmc};
use neuroctl_core::control::self_tuning_pid::{Action, IdentifierInput, SelfTuningPid, SelfTuningPidParams};
use neuroctl_core::control::Controller;
use neuroctl_maglev::sim::MaglevController;
use neuroctl_maglev::MaglevScenario;
use neuroctl_xy::scenario::XyScenario;
use neuroctl_xy::sim::{law_by_name, HIDDEN};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::api::load;
use crate::convert::{boolean, check_keywords, number, numbers, optional_number, repr, string};
use crate::errors::{nogil, param_error, shield, Error};

/// The keyword names of [`SelfTuningPidParams`], flattened.
const PID_KEYS: &[&str] = &[
    "dt_s",
    "kp",
    "ki",
    "kd",
    "tuning",
    "eta_p",
    "eta_i",
    "eta_d",
    "learning_rate",
    "momentum",
    "min_width",
    "centres",
    "widths",
    "weights",
    "identifier_input",
    "measurement_filter_hz",
    "output_filter_hz",
    "prewarp",
    "action",
    "bias",
    "bias_per_reference",
    "output_min",
    "output_max",
    "sigma_per_s",
    "e_sigma",
    "dead_zone",
    "saturation_rule",
    "normalization",
    "gain_bound",
    "gain_max_ratio",
    "projection_band",
];

/// The keyword values of [`SaturationRule`].
fn saturation_rule_name(r: SaturationRule) -> &'static str {
    match r {
        SaturationRule::Ignore => "ignore",
        SaturationRule::Freeze => "freeze",
        SaturationRule::Conditional => "conditional",
    }
}

fn saturation_rule(owner: &str, k: &str, v: &Bound<'_, PyAny>) -> Result<SaturationRule, Error> {
    match string(k, v)?.as_str() {
        "ignore" => Ok(SaturationRule::Ignore),
        "freeze" => Ok(SaturationRule::Freeze),
        "conditional" => Ok(SaturationRule::Conditional),
        other => Err(Error::Value(format!(
            "{owner}: `{k}` = {other:?} must be \"ignore\" (the paper's law), \"freeze\" or \"conditional\""
        ))),
    }
}

/// The keyword values of [`ParamBound`].
fn bound_name(b: ParamBound) -> &'static str {
    match b {
        ParamBound::Clamp => "clamp",
        ParamBound::Project => "project",
        ParamBound::Off => "off",
    }
}

fn bound(owner: &str, k: &str, v: &Bound<'_, PyAny>) -> Result<ParamBound, Error> {
    match string(k, v)?.as_str() {
        "clamp" => Ok(ParamBound::Clamp),
        "project" => Ok(ParamBound::Project),
        "off" => Ok(ParamBound::Off),
        other => Err(Error::Value(format!(
            "{owner}: `{k}` = {other:?} must be \"clamp\" (the default), \"project\" or \"off\""
        ))),
    }
}

fn action_name(a: Action) -> &'static str {
    match a {
        Action::Direct => "direct",
        Action::Reverse => "reverse",
    }
}

/// The keyword values of [`IdentifierInput`]: X₁ = U(k−1), the command
/// written, or the filtered PID output before the bias (eq. 16 as printed).
fn identifier_input_name(i: IdentifierInput) -> &'static str {
    match i {
        IdentifierInput::Command => "command",
        IdentifierInput::FilteredOutput => "pid-output",
    }
}

/// `given(field)`: "keyword = repr(value)" when the user passed it.
fn given_in<'a>(kwargs: Option<&'a Bound<'_, PyDict>>) -> impl Fn(&str) -> Option<String> + 'a {
    move |field: &str| {
        let v = kwargs?.get_item(field).ok()??;
        Some(format!("{field} = {}", repr(&v)))
    }
}

/// Applies keyword overrides to `p`.
fn apply_pid(p: &mut SelfTuningPidParams<f64>, kw: &Bound<'_, PyDict>) -> Result<(), Error> {
    check_keywords("SelfTuningPid", kw, PID_KEYS)?;
    // `tuning` first, so the rates apply to the law it selects.
    if let Some(v) = kw.get_item("tuning").map_err(Error::from)? {
        p.tuning =
            if boolean("tuning", &v)? { p.tuning.or(SelfTuningPidParams::<f64>::paper_b().tuning) } else { None };
    }
    for (k, v) in kw.iter() {
        let key: String = k.extract().map_err(Error::from)?;
        let k = key.as_str();
        match k {
            "tuning" => {}
            "dt_s" => p.dt_s = number(k, &v)?,
            "kp" => p.gains.kp = number(k, &v)?,
            "ki" => p.gains.ki = number(k, &v)?,
            "kd" => p.gains.kd = number(k, &v)?,
            "eta_p" | "eta_i" | "eta_d" => {
                if v.is_none() {
                    continue;
                }
                let x = number(k, &v)?;
                let t = p.tuning.as_mut().ok_or_else(|| {
                    Error::Value(format!("SelfTuningPid: `{k}` is a rate of the gain tuning; pass tuning=True with it"))
                })?;
                match k {
                    "eta_p" => t.eta_p = x,
                    "eta_i" => t.eta_i = x,
                    _ => t.eta_d = x,
                }
            }
            "learning_rate" => p.identifier.learning_rate = number(k, &v)?,
            "momentum" => p.identifier.momentum = number(k, &v)?,
            "min_width" => p.identifier.min_width = number(k, &v)?,
            "centres" => {
                let rows: Vec<Bound<'_, PyAny>> = v.extract().map_err(|_| {
                    Error::Type("`centres` must be a sequence of 3 (command, measurement) pairs".into())
                })?;
                let n = p.identifier.initial.centres.len();
                if rows.len() != n {
                    return Err(Error::Value(format!("`centres` must have {n} rows, got {}", rows.len())));
                }
                for (c, row) in p.identifier.initial.centres.iter_mut().zip(&rows) {
                    *c = numbers::<2>("centres[i]", row)?;
                }
            }
            "widths" => p.identifier.initial.widths = numbers(k, &v)?,
            "weights" => p.identifier.initial.weights = numbers(k, &v)?,
            "identifier_input" => {
                p.identifier_input = match string(k, &v)?.as_str() {
                    "command" => IdentifierInput::Command,
                    "pid-output" => IdentifierInput::FilteredOutput,
                    other => {
                        return Err(Error::Value(format!(
                            "SelfTuningPid: `identifier_input` = {other:?} must be \"command\" (X1 = U(k-1)) or \
                             \"pid-output\" (X1 = the filtered PID output, eq. 16 as printed)"
                        )))
                    }
                }
            }
            "measurement_filter_hz" => p.measurement_filter_hz = optional_number(k, &v)?,
            "output_filter_hz" => p.output_filter_hz = optional_number(k, &v)?,
            "prewarp" => p.prewarp = boolean(k, &v)?,
            "action" => {
                p.action = match string(k, &v)?.as_str() {
                    "direct" => Action::Direct,
                    "reverse" => Action::Reverse,
                    other => {
                        return Err(Error::Value(format!(
                            "SelfTuningPid: `action` = {other:?} must be \"direct\" or \"reverse\""
                        )))
                    }
                }
            }
            "bias" => p.bias = number(k, &v)?,
            "bias_per_reference" => p.bias_per_reference = optional_number(k, &v)?,
            "output_min" => p.output_min = number(k, &v)?,
            "output_max" => p.output_max = number(k, &v)?,
            "sigma_per_s" => p.robust.leakage.sigma_per_s = number(k, &v)?,
            "e_sigma" => p.robust.leakage.e_sigma = number(k, &v)?,
            "dead_zone" => p.robust.dead_zone = number(k, &v)?,
            "saturation_rule" => p.robust.saturation = saturation_rule("SelfTuningPid", k, &v)?,
            "normalization" => p.robust.normalization = number(k, &v)?,
            "gain_bound" => p.robust.gain_bound = bound("SelfTuningPid", k, &v)?,
            "gain_max_ratio" => p.robust.gain_max_ratio = number(k, &v)?,
            "projection_band" => p.robust.projection_band = number(k, &v)?,
            _ => unreachable!("checked by check_keywords"),
        }
    }
    Ok(())
}

/// The parameters as the keyword dict `SelfTuningPid(**params)` takes.
fn pid_params<'py>(py: Python<'py>, p: &SelfTuningPidParams<f64>) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("dt_s", p.dt_s)?;
    d.set_item("kp", p.gains.kp)?;
    d.set_item("ki", p.gains.ki)?;
    d.set_item("kd", p.gains.kd)?;
    d.set_item("tuning", p.tuning.is_some())?;
    d.set_item("eta_p", p.tuning.map(|t| t.eta_p))?;
    d.set_item("eta_i", p.tuning.map(|t| t.eta_i))?;
    d.set_item("eta_d", p.tuning.map(|t| t.eta_d))?;
    let id = &p.identifier;
    d.set_item("learning_rate", id.learning_rate)?;
    d.set_item("momentum", id.momentum)?;
    d.set_item("min_width", id.min_width)?;
    d.set_item("centres", id.initial.centres.iter().map(|c| c.to_vec()).collect::<Vec<_>>())?;
    d.set_item("widths", id.initial.widths.to_vec())?;
    d.set_item("weights", id.initial.weights.to_vec())?;
    d.set_item("identifier_input", identifier_input_name(p.identifier_input))?;
    d.set_item("measurement_filter_hz", p.measurement_filter_hz)?;
    d.set_item("output_filter_hz", p.output_filter_hz)?;
    d.set_item("prewarp", p.prewarp)?;
    d.set_item("action", action_name(p.action))?;
    d.set_item("bias", p.bias)?;
    d.set_item("bias_per_reference", p.bias_per_reference)?;
    d.set_item("output_min", p.output_min)?;
    d.set_item("output_max", p.output_max)?;
    let rb = &p.robust;
    d.set_item("sigma_per_s", rb.leakage.sigma_per_s)?;
    d.set_item("e_sigma", rb.leakage.e_sigma)?;
    d.set_item("dead_zone", rb.dead_zone)?;
    d.set_item("saturation_rule", saturation_rule_name(rb.saturation))?;
    d.set_item("normalization", rb.normalization)?;
    d.set_item("gain_bound", bound_name(rb.gain_bound))?;
    d.set_item("gain_max_ratio", rb.gain_max_ratio)?;
    d.set_item("projection_band", rb.projection_band)?;
    Ok(d)
}

/// Paper B's RBF-NN self-tuning incremental PID for any SISO plant.
#[pyclass(module = "neuroctl._neuroctl", name = "SelfTuningPid")]
pub struct PySelfTuningPid {
    inner: SelfTuningPid<f64>,
}

impl PySelfTuningPid {
    fn build(mut p: SelfTuningPidParams<f64>, kw: Option<&Bound<'_, PyDict>>) -> Result<Self, Error> {
        if let Some(kw) = kw {
            apply_pid(&mut p, kw)?;
        }
        p.validate().map_err(|e| param_error("SelfTuningPid", e, given_in(kw)))?;
        Ok(Self { inner: SelfTuningPid::new(p) })
    }
}

#[pymethods]
impl PySelfTuningPid {
    /// Paper B's rig parameters (`SelfTuningPidParams::paper_b()`), with
    /// keyword overrides for any field.
    #[new]
    #[pyo3(signature = (**overrides))]
    fn new(overrides: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        Ok(shield(|| Self::build(SelfTuningPidParams::paper_b(), overrides))?)
    }

    /// The controller a maglev scenario builds for `controller` (`rbf-pid`
    /// or `pid`), with keyword overrides on top.
    #[staticmethod]
    #[pyo3(signature = (scenario, controller="rbf-pid".to_string(), set=None, **overrides))]
    fn from_scenario(
        py: Python<'_>,
        scenario: String,
        controller: String,
        set: Option<&Bound<'_, PyAny>>,
        overrides: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let ov = crate::convert::overrides(set)?;
        let params = nogil(py, move || {
            let s = load(&scenario, &ov, None)?;
            let m = s.downcast::<MaglevScenario>().ok_or_else(|| {
                Error::Value(format!(
                    "`{scenario}` is a {} scenario; SelfTuningPid needs a maglev one",
                    s.system().name
                ))
            })?;
            match MaglevController::by_name(m, &controller) {
                Some(MaglevController::Pid(rig)) => Ok(*rig.controller().params()),
                Some(_) => Err(Error::Value(format!("controller `{controller}` is not a SelfTuningPid"))),
                None => Err(neuroctl_sim::run::unknown_controller(&s, &controller).into()),
            }
        })?;
        Ok(shield(|| Self::build(params, overrides))?)
    }

    /// One sample: reference r and measurement y (the plant's units) in;
    /// the command U and the diagnostics of the sample out.
    fn update<'py>(
        &mut self,
        py: Python<'py>,
        reference: f64,
        measurement: f64,
    ) -> PyResult<(f64, Bound<'py, PyDict>)> {
        let (u, d) = shield(|| {
            let (u, d) = self.inner.update(&reference, &measurement);
            Ok((u, *d))
        })?;
        let out = PyDict::new(py);
        out.set_item("measurement", d.measurement)?;
        out.set_item("measurement_filtered", d.measurement_filtered)?;
        out.set_item("error", d.error)?;
        out.set_item("u", d.u)?;
        out.set_item("u_filtered", d.u_filtered)?;
        out.set_item("p", d.p)?;
        out.set_item("i", d.i)?;
        out.set_item("d", d.d)?;
        out.set_item("kp", d.gains.kp)?;
        out.set_item("ki", d.gains.ki)?;
        out.set_item("kd", d.gains.kd)?;
        out.set_item("jacobian", d.jacobian)?;
        out.set_item("identifier_error", d.identifier_error)?;
        out.set_item("rejected", d.rejected)?;
        Ok((u, out))
    }

    /// Back to the initial state.
    fn reset(&mut self) {
        self.inner.reset();
    }

    /// The parameters, as `SelfTuningPid(**params)` takes them.
    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        pid_params(py, self.inner.params())
    }

    /// The current gains (kp, ki, kd).
    #[getter]
    fn gains(&self) -> (f64, f64, f64) {
        let PidGains { kp, ki, kd } = self.inner.gains();
        (kp, ki, kd)
    }

    fn __repr__(&self) -> String {
        let p = self.inner.params();
        format!(
            "SelfTuningPid(kp={}, ki={}, kd={}, tuning={}, action={:?}, bias={}, output=[{}, {}])",
            p.gains.kp,
            p.gains.ki,
            p.gains.kd,
            if p.tuning.is_some() { "True" } else { "False" },
            action_name(p.action),
            p.bias,
            p.output_min,
            p.output_max
        )
    }
}

/// The keyword names of [`AxisControllerParams`] (the law is its own argument).
const AXIS_KEYS: &[&str] = &[
    "dt_s",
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
    "sigma_per_s",
    "e_sigma",
    "dead_zone_rad_s",
    "saturation_rule",
    "phi_bound",
    "h_bound",
    "r_bound",
    "delta_bound",
    "projection_band",
];

fn law_name(l: Law) -> &'static str {
    match l {
        Law::RrnnSmc => "rrnn-smc",
        Law::Rnn => "rnn",
        Law::SmcPid => "smc-pid",
    }
}

fn law(name: &str) -> Result<Law, Error> {
    law_by_name(name).ok_or_else(|| {
        Error::Value(format!(
            "unknown law `{name}`; available: {}",
            neuroctl_xy::SYSTEM.controllers.iter().map(|c| c.name).collect::<Vec<_>>().join(", ")
        ))
    })
}

fn axis_index(axis: &str) -> Result<usize, Error> {
    match axis {
        "x" => Ok(0),
        "y" => Ok(1),
        other => Err(Error::Value(format!("`axis` = {other:?} must be \"x\" or \"y\""))),
    }
}

fn apply_axis(p: &mut AxisControllerParams<f64>, kw: &Bound<'_, PyDict>) -> Result<(), Error> {
    check_keywords("RrnnSmc", kw, AXIS_KEYS)?;
    for (k, v) in kw.iter() {
        let key: String = k.extract().map_err(Error::from)?;
        let k = key.as_str();
        match k {
            "dt_s" => p.dt_s = number(k, &v)?,
            "lambda_per_s" => p.lambda_per_s = number(k, &v)?,
            "ks" => p.ks = number(k, &v)?,
            "alpha" => p.alpha = numbers(k, &v)?,
            "per_sample_rates" => p.per_sample_rates = boolean(k, &v)?,
            "e_scale_rad" => p.e_scale_rad = number(k, &v)?,
            "edot_scale_rad_s" => p.edot_scale_rad_s = number(k, &v)?,
            "u_max_a" => p.u_max_a = number(k, &v)?,
            "delta_min" => p.delta_min = number(k, &v)?,
            "r_max" => p.r_max = number(k, &v)?,
            "velocity_filter_hz" => p.velocity_filter_hz = number(k, &v)?,
            "model_feedforward" => p.model_feedforward = boolean(k, &v)?,
            "a_n" => p.a_n = number(k, &v)?,
            "b_n" => p.b_n = number(k, &v)?,
            "sigma_per_s" => p.robust.leakage.sigma_per_s = number(k, &v)?,
            "e_sigma" => p.robust.leakage.e_sigma = number(k, &v)?,
            "dead_zone_rad_s" => p.robust.dead_zone_rad_s = number(k, &v)?,
            "saturation_rule" => p.robust.saturation = saturation_rule("RrnnSmc", k, &v)?,
            "phi_bound" => p.robust.phi_bound = bound("RrnnSmc", k, &v)?,
            "h_bound" => p.robust.h_bound = bound("RrnnSmc", k, &v)?,
            "r_bound" => p.robust.r_bound = bound("RrnnSmc", k, &v)?,
            "delta_bound" => p.robust.delta_bound = bound("RrnnSmc", k, &v)?,
            "projection_band" => p.robust.projection_band = number(k, &v)?,
            _ => unreachable!("checked by check_keywords"),
        }
    }
    Ok(())
}

/// Paper A's per-axis controller: RRNN sliding-mode (`rrnn-smc`) or its
/// baselines (`rnn`, `smc-pid`), with the paper's 10 hidden neurons.
#[pyclass(module = "neuroctl._neuroctl", name = "RrnnSmc")]
pub struct PyRrnnSmc {
    inner: RrnnSmc<f64, HIDDEN>,
    /// The steady command the integral is preloaded with (A), re-applied
    /// by `reset()`: the clean start of `from_scenario` or `preload_command`.
    preload_a: Option<f64>,
}

impl PyRrnnSmc {
    fn build(mut p: AxisControllerParams<f64>, kw: Option<&Bound<'_, PyDict>>) -> Result<Self, Error> {
        if let Some(kw) = kw {
            apply_axis(&mut p, kw)?;
        }
        p.validate().map_err(|e| param_error("RrnnSmc", e, given_in(kw)))?;
        Ok(Self { inner: RrnnSmc::new(p), preload_a: None })
    }

    /// Preloads the core controller and remembers it when it took effect
    /// (K_s λ² > 0 and `u_a` finite, as `RrnnSmc::preload_command` needs).
    fn preload(&mut self, u_a: f64) {
        let p = self.inner.params();
        let effective = p.ks * p.lambda_per_s * p.lambda_per_s > 0.0 && u_a.is_finite();
        self.inner.preload_command(u_a);
        self.preload_a = effective.then_some(u_a);
    }
}

/// An axis reference: a number (angle, rad; rates 0) or (angle, rate, accel).
fn axis_reference(v: &Bound<'_, PyAny>) -> Result<AxisReference<f64>, Error> {
    if let Ok(a) = v.extract::<f64>() {
        return Ok(AxisReference { angle_rad: a, ..Default::default() });
    }
    let [angle_rad, rate_rad_s, accel_rad_s2] = numbers::<3>("reference", v)?;
    Ok(AxisReference { angle_rad, rate_rad_s, accel_rad_s2 })
}

/// An axis measurement: a number (encoder angle, rad) or (angle, rate).
fn axis_measurement(v: &Bound<'_, PyAny>) -> Result<AxisMeasurement<f64>, Error> {
    if let Ok(a) = v.extract::<f64>() {
        return Ok(AxisMeasurement { angle_rad: a, rate_rad_s: None });
    }
    let [angle_rad, rate] = numbers::<2>("measurement", v)?;
    Ok(AxisMeasurement { angle_rad, rate_rad_s: Some(rate) })
}

#[pymethods]
impl PyRrnnSmc {
    /// Paper A's parameters of `axis` (`paper_a_x()` / `paper_a_y()`) with
    /// `law`, and keyword overrides for any field.
    #[new]
    #[pyo3(signature = (axis="x".to_string(), law="rrnn-smc".to_string(), **overrides))]
    fn new(axis: String, law: String, overrides: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        Ok(shield(|| {
            let mut p = if axis_index(&axis)? == 0 {
                AxisControllerParams::paper_a_x()
            } else {
                AxisControllerParams::paper_a_y()
            };
            p.law = self::law(&law)?;
            Self::build(p, overrides)
        })?)
    }

    /// The controller an X-Y scenario builds for `axis` and `controller`
    /// (default: the scenario's), with keyword overrides on top.
    #[staticmethod]
    #[pyo3(signature = (scenario, axis="x".to_string(), controller=None, set=None, **overrides))]
    fn from_scenario(
        py: Python<'_>,
        scenario: String,
        axis: String,
        controller: Option<String>,
        set: Option<&Bound<'_, PyAny>>,
        overrides: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let ov = crate::convert::overrides(set)?;
        let params = nogil(py, move || {
            let a = axis_index(&axis)?;
            let s = load(&scenario, &ov, None)?;
            let xy = s.downcast::<XyScenario>().ok_or_else(|| {
                Error::Value(format!("`{scenario}` is a {} scenario; RrnnSmc needs an xy one", s.system().name))
            })?;
            let name = controller.unwrap_or_else(|| s.meta().controller.clone());
            // The clean start: the scenario's loop preloads each controller
            // with the drive current the rig starts with (XyControl::new).
            let steady = neuroctl_xy::sim::XyRig::new(xy).steady_current_a()[a];
            Ok((xy.axis_controller(a, law(&name)?), steady))
        })?;
        let (params, steady) = params;
        let mut c = shield(|| Self::build(params, overrides))?;
        c.preload(steady);
        Ok(c)
    }

    /// One sample. `reference`: angle (rad) or (angle, rate, accel);
    /// `measurement`: encoder angle (rad) or (angle, rate). Returns the
    /// current command U (A) and the diagnostics.
    fn update<'py>(
        &mut self,
        py: Python<'py>,
        reference: &Bound<'py, PyAny>,
        measurement: &Bound<'py, PyAny>,
    ) -> PyResult<(f64, Bound<'py, PyDict>)> {
        let (r, m) = (axis_reference(reference)?, axis_measurement(measurement)?);
        let (u, d) = shield(|| {
            let (u, d) = self.inner.update(&r, &m);
            Ok((u, *d))
        })?;
        let out = PyDict::new(py);
        out.set_item("u", d.u)?;
        out.set_item("s", d.s)?;
        out.set_item("e", d.e)?;
        out.set_item("edot", d.edot)?;
        out.set_item("w_rnn", d.w_rnn)?;
        out.set_item("h_hat", d.h_hat)?;
        out.set_item("phi_norm", d.phi_norm)?;
        out.set_item("rejected", d.rejected)?;
        Ok((u, out))
    }

    /// Preloads the integral so that, on the trajectory (e = ė = 0), the
    /// first command is `u_a` (A), the steady current of a start on it
    /// (`RrnnSmc::preload_command`; `from_scenario` preloads the scenario's).
    /// `reset()` keeps the preload. A `u_a` that is not finite or beyond
    /// ±u_max_a, or a law without the integral term (K_s λ² = 0), is a
    /// `ValueError`.
    fn preload_command(&mut self, u_a: f64) -> PyResult<()> {
        let p = *self.inner.params();
        let g = p.ks * p.lambda_per_s * p.lambda_per_s;
        if !u_a.is_finite() || u_a.abs() > p.u_max_a {
            return Err(Error::Value(format!(
                "RrnnSmc.preload_command: `u_a` = {u_a} must be finite and within ±u_max_a = ±{} A",
                p.u_max_a
            ))
            .into());
        }
        if g <= 0.0 {
            return Err(Error::Value(format!(
                "RrnnSmc.preload_command: the preload is the integral term ks lambda^2 int e, which needs ks = {} \
                 and lambda_per_s = {} above 0",
                p.ks, p.lambda_per_s
            ))
            .into());
        }
        self.preload(u_a);
        Ok(())
    }

    /// Back to the initial state, with the preload (if any) re-applied: the
    /// start `from_scenario` or `preload_command` gave.
    fn reset(&mut self) {
        self.inner.reset();
        if let Some(u) = self.preload_a {
            self.inner.preload_command(u);
        }
    }

    /// The steady command the integral is preloaded with (A), or None.
    #[getter]
    fn initial_command_a(&self) -> Option<f64> {
        self.preload_a
    }

    /// The Lyapunov function at the last sample.
    fn lyapunov(&self) -> f64 {
        self.inner.lyapunov()
    }

    /// The law: `rrnn-smc`, `rnn` or `smc-pid`.
    #[getter]
    fn law(&self) -> &'static str {
        law_name(self.inner.params().law)
    }

    /// The parameters, as `RrnnSmc(law=..., **params)` takes them.
    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let p = self.inner.params();
        let d = PyDict::new(py);
        d.set_item("dt_s", p.dt_s)?;
        d.set_item("lambda_per_s", p.lambda_per_s)?;
        d.set_item("ks", p.ks)?;
        d.set_item("alpha", p.alpha.to_vec())?;
        d.set_item("per_sample_rates", p.per_sample_rates)?;
        d.set_item("e_scale_rad", p.e_scale_rad)?;
        d.set_item("edot_scale_rad_s", p.edot_scale_rad_s)?;
        d.set_item("u_max_a", p.u_max_a)?;
        d.set_item("delta_min", p.delta_min)?;
        d.set_item("r_max", p.r_max)?;
        d.set_item("velocity_filter_hz", p.velocity_filter_hz)?;
        d.set_item("model_feedforward", p.model_feedforward)?;
        d.set_item("a_n", p.a_n)?;
        d.set_item("b_n", p.b_n)?;
        let rb = &p.robust;
        d.set_item("sigma_per_s", rb.leakage.sigma_per_s)?;
        d.set_item("e_sigma", rb.leakage.e_sigma)?;
        d.set_item("dead_zone_rad_s", rb.dead_zone_rad_s)?;
        d.set_item("saturation_rule", saturation_rule_name(rb.saturation))?;
        d.set_item("phi_bound", bound_name(rb.phi_bound))?;
        d.set_item("h_bound", bound_name(rb.h_bound))?;
        d.set_item("r_bound", bound_name(rb.r_bound))?;
        d.set_item("delta_bound", bound_name(rb.delta_bound))?;
        d.set_item("projection_band", rb.projection_band)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        let p = self.inner.params();
        format!("RrnnSmc(law={:?}, lambda_per_s={}, ks={}, alpha={:?})", law_name(p.law), p.lambda_per_s, p.ks, p.alpha)
    }
}
