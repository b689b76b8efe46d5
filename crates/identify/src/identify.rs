//! The identification run: split, fit, covariance, validation, result.

use serde::{Deserialize, Serialize};

use crate::blackbox::{self, BlackBox};
use crate::data::Dataset;
use crate::fit::{self, covariance, estimates, minimize, Criterion, Estimate};
use crate::grey::{self, GreyBox, Parameter};
use crate::validate::{self, CorrelationTest};
use crate::IdentifyError;

/// LM patience: at most this × (p + 1) residual evaluations per pass.
pub const PATIENCE: usize = 100;
/// The largest validation fraction.
pub const MAX_VALIDATE_FRACTION: f64 = 0.9;

/// What to fit and how.
#[derive(Debug, Clone, PartialEq)]
pub struct FitSpec {
    /// The parameters to fit (names of the model's parameters); the others
    /// stay at their initial values. Ignored by black-box models.
    pub fit: Vec<String>,
    /// The criterion.
    pub criterion: Criterion,
    /// The last fraction of the window held out for validation (0: validate
    /// on the estimation data).
    pub validate_fraction: f64,
    /// Lags of the correlation tests.
    pub max_lag: usize,
}

impl Default for FitSpec {
    fn default() -> Self {
        Self { fit: vec![], criterion: Criterion::Prediction, validate_fraction: 0.3, max_lag: validate::MAX_LAG }
    }
}

/// One output's fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OutputFit {
    /// The role (`y`, `i`).
    pub role: String,
    /// The column.
    pub column: String,
    /// NRMSE fit (%) on the validation data.
    pub fit_percent: f64,
    /// NRMSE fit (%) on the estimation data.
    pub estimation_fit_percent: f64,
    /// How ŷ was computed: `simulation` or `prediction` (the criterion's predictor).
    pub compared_by: String,
    /// The residuals' standard deviation on the estimation data (SI).
    pub noise_std: f64,
    /// Residual autocorrelation on the validation data.
    pub whiteness: CorrelationTest,
    /// Input–residual cross-correlation on the validation data.
    pub cross_correlation: CorrelationTest,
}

/// The traces behind the figure (SI units): validation data measured and
/// predicted per output, and the residuals.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Traces {
    /// Time of each validation sample (s).
    pub time_s: Vec<f64>,
    /// Per output.
    pub outputs: Vec<TraceOutput>,
}

/// One output's validation trace.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TraceOutput {
    /// The role.
    pub role: String,
    /// The column.
    pub column: String,
    /// The SI unit.
    pub unit: String,
    /// Measured.
    pub measured: Vec<f64>,
    /// The model's (simulation or prediction).
    pub model: Vec<f64>,
}

/// Where the data came from (set by the caller that read the file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Provenance {
    /// The file.
    pub data_file: String,
    /// FNV-1a 64 of its bytes.
    pub data_fnv1a64: String,
    /// Its size (bytes).
    pub data_bytes: u64,
    /// The column map as given.
    pub columns: String,
    /// The window as given (`START:END` s) or `all`.
    pub window: String,
    /// The neuroctl version.
    pub version: String,
}

/// The result of an identification (`identify.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Identification {
    /// The model: `maglev`, `xy-axis`, `arx`, `oe`.
    pub model: String,
    /// A one-line description of the model structure.
    pub structure: String,
    /// The criterion.
    pub criterion: Criterion,
    /// The predictor actually used: `kalman (Q = 0)`, `simulation`, `regression`.
    pub predictor: String,
    /// T (s).
    pub dt_s: f64,
    /// Samples used for estimation.
    pub estimation_samples: usize,
    /// Samples held out for validation (0: validated on the estimation data).
    pub validation_samples: usize,
    /// The fitted parameters.
    pub parameters: Vec<Estimate>,
    /// The parameters held at their given values.
    pub fixed: Vec<Parameter>,
    /// The correlation matrix of the fitted parameters (their order).
    pub correlation: Vec<Vec<f64>>,
    /// The condition number of the column-scaled Jacobian (all estimated
    /// quantities, the initial state included).
    pub condition_number: f64,
    /// The residual variance factor s² (≈ 1: the weights are the noise levels).
    pub residual_variance_factor: f64,
    /// The estimated initial state (grey-box).
    pub initial_state: Vec<f64>,
    /// The spectral radius of the sampled model at the operating point
    /// (grey-box; > 1 open-loop unstable) or of 1/A, 1/F (black-box).
    pub open_loop_spectral_radius: f64,
    /// The minimizer's report.
    pub optimizer: Optimizer,
    /// Per output: fit, noise, residual tests.
    pub outputs: Vec<OutputFit>,
    /// Everything a user should read before using the model.
    pub warnings: Vec<String>,
    /// What the run did beyond the given options (e.g. a start from the data).
    pub notes: Vec<String>,
    /// Where the data came from.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub provenance: Option<Provenance>,
    /// The validation traces (not in the JSON).
    #[serde(skip)]
    pub traces: Traces,
}

/// What the minimizer said.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Optimizer {
    /// `levenberg-marquardt` (the crate).
    pub method: String,
    /// Its termination reason.
    pub termination: String,
    /// Converged by its criteria.
    pub converged: bool,
    /// Residual evaluations.
    pub evaluations: usize,
    /// ½ Σ (w ε)² at the optimum.
    pub cost: f64,
}

fn split(data: &Dataset, fraction: f64) -> Result<(Dataset, Option<Dataset>), IdentifyError> {
    if !(fraction.is_finite() && (0.0..=MAX_VALIDATE_FRACTION).contains(&fraction)) {
        return Err(IdentifyError::Option(format!(
            "--validate-fraction {fraction}: must be in 0 … {MAX_VALIDATE_FRACTION}"
        )));
    }
    let n = data.len();
    let n_val = (n as f64 * fraction).round() as usize;
    if n_val == 0 {
        return Ok((data.clone(), None));
    }
    let n_est = n - n_val;
    Ok((data.slice(0..n_est), Some(data.slice(n_est..n))))
}

fn std_dev(x: &[f64]) -> f64 {
    let m = x.iter().sum::<f64>() / x.len().max(1) as f64;
    (x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / x.len().max(1) as f64).sqrt()
}

fn rms(x: &[f64]) -> f64 {
    (x.iter().map(|v| v * v).sum::<f64>() / x.len().max(1) as f64).sqrt()
}

/// Identifies the fitted subset of a grey-box model's parameters.
pub fn identify_grey(model: &dyn GreyBox, data: &Dataset, spec: &FitSpec) -> Result<Identification, IdentifyError> {
    let params = model.parameters();
    let names: Vec<String> = params.iter().map(|p| p.name.clone()).collect();
    let mut idx = Vec::new();
    for f in &spec.fit {
        match names.iter().position(|n| n == f) {
            Some(i) if !idx.contains(&i) => idx.push(i),
            Some(_) => return Err(IdentifyError::Option(format!("--fit: `{f}` given twice"))),
            None => {
                return Err(IdentifyError::Option(format!(
                    "--fit: `{f}` is not a {} parameter ({})",
                    model.kind(),
                    names.join(", ")
                )))
            }
        }
    }
    if idx.is_empty() {
        return Err(IdentifyError::Option(format!("--fit: name at least one parameter ({})", names.join(", "))));
    }
    data.check_excited("u")?;
    let (est, val) = split(data, spec.validate_fraction)?;
    let given: Vec<f64> = params.iter().map(|p| p.value).collect();
    let mut theta0 = given.clone();
    let notes = model.start(&mut theta0, &idx, &est);
    let theta0 = theta0;
    let (x0_guess, free, xscale) = model.initial_state(&theta0, &est);
    let free_idx: Vec<usize> = (0..free.len()).filter(|i| free[*i]).collect();
    est.check_length(idx.len() + free_idx.len())?;
    model.simulator(&theta0).map_err(|e| IdentifyError::Option(format!("the initial values: {e}")))?;
    let radius = grey::open_loop_radius(model, &theta0, &est).unwrap_or(f64::NAN);
    if spec.criterion == Criterion::Simulation && (radius.is_nan() || radius > 1.0 + grey::UNSTABLE_MARGIN) {
        return Err(IdentifyError::Fit(format!(
            "--criterion simulation: the model is open-loop unstable at the data's operating point (a sampled pole of modulus {radius:.4}), so its simulation over the record diverges; use --criterion prediction (the stabilized one-step predictor)"
        )));
    }
    let outputs = model.outputs(&est);
    let inputs = model.inputs(&est);
    let n_u = model.n_inputs();
    let ny = outputs.len();
    let pscale: Vec<f64> = idx.iter().map(|&i| if theta0[i] != 0.0 { theta0[i].abs() } else { 1e-3 }).collect();
    let unpack = |p: &[f64]| -> (Vec<f64>, Vec<f64>) {
        let mut theta = theta0.clone();
        for (j, &i) in idx.iter().enumerate() {
            theta[i] = p[j] * pscale[j];
        }
        let mut x0 = x0_guess.clone();
        for (j, &i) in free_idx.iter().enumerate() {
            x0[i] = p[idx.len() + j] * xscale[i];
        }
        (theta, x0)
    };
    let mut p0: Vec<f64> = idx.iter().enumerate().map(|(j, &i)| theta0[i] / pscale[j]).collect();
    p0.extend(free_idx.iter().map(|&i| x0_guess[i] / xscale[i]));

    let residual_with = |weights: &[f64], data: &Dataset, outputs: &[Vec<f64>], inputs: &[f64], p: &[f64]| {
        let (theta, x0) = unpack(p);
        let r: Vec<f64> = weights.iter().map(|w| 1.0 / (w * w)).collect();
        let (mut sim, k) = grey::setup(model, &theta, data, spec.criterion, &r).ok()?;
        let yhat = grey::run(sim.as_mut(), &x0, k.as_ref(), inputs, n_u, outputs)?;
        let mut res = Vec::with_capacity(ny * outputs[0].len());
        for j in 0..ny {
            res.extend(outputs[j].iter().zip(&yhat[j]).map(|(y, yh)| (y - yh) * weights[j]));
        }
        Some(res)
    };
    // Pass 1: outputs weighted by their spread; pass 2 (several outputs):
    // by the noise each leaves.
    let mut weights: Vec<f64> = outputs.iter().map(|y| 1.0 / std_dev(y).max(1e-300)).collect();
    let f1 = |p: &[f64]| residual_with(&weights, &est, &outputs, &inputs, p);
    let mut best = minimize(&f1, &p0, PATIENCE).map_err(IdentifyError::Fit)?;
    let n_est = outputs[0].len();
    let noise: Vec<f64> = (0..ny).map(|j| rms(&best.residuals[j * n_est..(j + 1) * n_est]) / weights[j]).collect();
    weights = noise.iter().map(|s| 1.0 / s.max(1e-300)).collect();
    let f2 = |p: &[f64]| residual_with(&weights, &est, &outputs, &inputs, p);
    if ny > 1 {
        best = minimize(&f2, &best.p, PATIENCE).map_err(IdentifyError::Fit)?;
    } else {
        let residuals = f2(&best.p).ok_or_else(|| IdentifyError::Fit("the optimum cannot be re-evaluated".into()))?;
        let jac = fit::jacobian(&f2, &best.p, residuals.len())
            .ok_or_else(|| IdentifyError::Fit("the Jacobian cannot be evaluated at the optimum".into()))?;
        best.residuals = residuals;
        best.jacobian = jac;
    }
    let noise: Vec<f64> = (0..ny).map(|j| rms(&best.residuals[j * n_est..(j + 1) * n_est]) / weights[j]).collect();
    // Covariance in physical units (the initial state's columns stay scaled).
    let mut jphys = best.jacobian.clone();
    for j in 0..idx.len() {
        jphys.column_mut(j).scale_mut(1.0 / pscale[j]);
    }
    let cov = covariance(&jphys, &best.residuals);
    let (theta, x0) = unpack(&best.p);
    let nfit = idx.len();
    let sub = fit::Covariance {
        cov: cov.cov.view((0, 0), (nfit, nfit)).into_owned(),
        s2: cov.s2,
        condition: cov.condition,
        weak_direction: cov.weak_direction[..nfit].to_vec(),
    };
    let fitted_names: Vec<String> = idx.iter().map(|&i| names[i].clone()).collect();
    let units: Vec<String> = idx.iter().map(|&i| params[i].unit.clone()).collect();
    let init: Vec<f64> = idx.iter().map(|&i| given[i]).collect();
    let values: Vec<f64> = idx.iter().map(|&i| theta[i]).collect();
    let (parameters, correlation) = estimates(&fitted_names, &units, &init, &values, &sub);
    let fixed = params.iter().enumerate().filter(|(i, _)| !idx.contains(i)).map(|(_, p)| p.clone()).collect();

    // Validation: the initial state of the held-out part re-estimated with θ fixed.
    let vdata = val.as_ref().unwrap_or(&est);
    let voutputs = model.outputs(vdata);
    let vinputs = model.inputs(vdata);
    let r: Vec<f64> = noise.iter().map(|s| s * s).collect();
    let (vx0g, _, _) = model.initial_state(&theta, vdata);
    let vx = |q: &[f64]| {
        let mut x = vx0g.clone();
        for (j, &i) in free_idx.iter().enumerate() {
            x[i] = q[j] * xscale[i];
        }
        x
    };
    let open_loop_stable = radius <= 1.0 + grey::UNSTABLE_MARGIN;
    let compare = if open_loop_stable { Criterion::Simulation } else { Criterion::Prediction };
    let vres = |crit: Criterion, q: &[f64]| -> Option<Vec<Vec<f64>>> {
        let (mut sim, k) = grey::setup(model, &theta, vdata, crit, &r).ok()?;
        grey::run(sim.as_mut(), &vx(q), k.as_ref(), &vinputs, n_u, &voutputs)
    };
    let q0: Vec<f64> = free_idx.iter().map(|&i| vx0g[i] / xscale[i]).collect();
    let vf = |q: &[f64]| {
        let yh = vres(compare, q)?;
        Some(
            (0..ny)
                .flat_map(|j| voutputs[j].iter().zip(&yh[j]).map(|(y, h)| (y - h) / noise[j]).collect::<Vec<_>>())
                .collect(),
        )
    };
    let q = minimize(&vf, &q0, PATIENCE).map(|m| m.p).unwrap_or(q0);
    let yh_val =
        vres(compare, &q).ok_or_else(|| IdentifyError::Fit("the model diverges on the validation data".into()))?;
    // The criterion's own predictor on the validation data, for the residual tests.
    let yh_pred = vres(spec.criterion, &q).unwrap_or_else(|| yh_val.clone());
    let (theta_e, x0_e) = (theta.clone(), x0.clone());
    let yh_est = {
        let (mut sim, k) = grey::setup(model, &theta_e, &est, compare, &r).map_err(IdentifyError::Fit)?;
        grey::run(sim.as_mut(), &x0_e, k.as_ref(), &inputs, n_u, &outputs)
            .ok_or_else(|| IdentifyError::Fit("the model diverges on the estimation data".into()))?
    };
    let roles = model.output_roles();
    let u_first: Vec<f64> = (0..vinputs.len() / n_u).map(|k| vinputs[k * n_u]).collect();
    let mut outs = Vec::new();
    let mut traces = Traces { time_s: vdata.time_s.clone(), outputs: vec![] };
    for j in 0..ny {
        let sigl = vdata.signal(roles[j]).expect("mapped");
        let e: Vec<f64> = voutputs[j].iter().zip(&yh_pred[j]).map(|(y, h)| y - h).collect();
        outs.push(OutputFit {
            role: roles[j].into(),
            column: sigl.column.clone(),
            fit_percent: validate::fit_percent(&voutputs[j], &yh_val[j]),
            estimation_fit_percent: validate::fit_percent(&outputs[j], &yh_est[j]),
            compared_by: compare.name().into(),
            noise_std: noise[j],
            whiteness: validate::whiteness(&e, spec.max_lag),
            cross_correlation: validate::cross_correlation(&u_first, &e, spec.max_lag),
        });
        traces.outputs.push(TraceOutput {
            role: roles[j].into(),
            column: sigl.column.clone(),
            unit: sigl.quantity.si().into(),
            measured: voutputs[j].clone(),
            model: yh_val[j].clone(),
        });
    }
    let mut warnings: Vec<String> =
        parameters.iter().filter_map(|p| p.warning.as_ref().map(|w| format!("{}: {w}", p.name))).collect();
    if !best.converged {
        warnings.push(format!("the minimizer stopped without converging ({})", best.termination));
    }
    warnings.extend(residual_warnings(&outs));
    if val.is_none() {
        warnings.push("validated on the estimation data (--validate-fraction 0): the fit % is optimistic".into());
    }
    let predictor = match spec.criterion {
        Criterion::Prediction => "kalman (Q = 0)".to_string(),
        Criterion::Simulation => "simulation".to_string(),
    };
    Ok(Identification {
        model: model.kind().into(),
        structure: format!("{} grey-box, outputs {}", model.kind(), roles.join(", ")),
        criterion: spec.criterion,
        predictor,
        dt_s: data.dt_s,
        estimation_samples: est.len(),
        validation_samples: val.as_ref().map_or(0, Dataset::len),
        parameters,
        fixed,
        correlation,
        condition_number: cov.condition,
        residual_variance_factor: cov.s2,
        initial_state: x0,
        open_loop_spectral_radius: radius,
        optimizer: Optimizer {
            method: "levenberg-marquardt".into(),
            termination: best.termination.clone(),
            converged: best.converged,
            evaluations: best.evaluations,
            cost: 0.5 * best.residuals.iter().map(|r| r * r).sum::<f64>(),
        },
        outputs: outs,
        warnings,
        notes,
        provenance: None,
        traces,
    })
}

fn residual_warnings(outs: &[OutputFit]) -> Vec<String> {
    let mut w = Vec::new();
    for o in outs {
        if !o.whiteness.pass {
            w.push(format!(
                "{}: the residuals are not white ({} of {} lags outside the 99 % band): the standard errors assume they are",
                o.column, o.whiteness.outside, o.whiteness.tested
            ));
        }
        if !o.cross_correlation.pass {
            w.push(format!(
                "{}: the residuals correlate with past inputs ({} of {} lags outside the 99 % band): the model misses some of the dynamics",
                o.column, o.cross_correlation.outside, o.cross_correlation.tested
            ));
        }
    }
    w
}

/// Identifies a black-box SISO model (u → y) of the given structure.
pub fn identify_blackbox(m: &BlackBox, data: &Dataset, spec: &FitSpec) -> Result<Identification, IdentifyError> {
    let (nd, nb, nk) = m.orders();
    let np = nd + nb;
    data.check_excited("u")?;
    let (est, val) = split(data, spec.validate_fraction)?;
    est.check_length(np + m.start())?;
    let get = |d: &Dataset, role: &str| {
        d.signal(role)
            .map(|s| s.values.clone())
            .ok_or_else(|| IdentifyError::Option(format!("--columns: the model needs role `{role}`")))
    };
    let (u, y) = (get(&est, "u")?, get(&est, "y")?);
    let (su, sy) = (std_dev(&u).max(1e-300), std_dev(&y).max(1e-300));
    let un: Vec<f64> = u.iter().map(|v| v / su).collect();
    let yn: Vec<f64> = y.iter().map(|v| v / sy).collect();
    let measured = m.uses_measured_y(spec.criterion);
    let start = m.start();
    let p0 = blackbox::arx_least_squares(nd, nb, nk, &un, &yn)
        .ok_or_else(|| IdentifyError::Fit("the ARX regression is singular on these data".into()))?;
    if !measured && !blackbox::is_stable(&p0[..nd]) {
        return Err(IdentifyError::Fit(
            "the least-squares start of the output-error fit is unstable (1/A has a pole outside the unit circle): its simulation diverges; fit an ARX model with the prediction criterion".into(),
        ));
    }
    let f = |p: &[f64]| {
        let yh = blackbox::predict(m, p, &un, &yn, measured)?;
        Some(yn[start..].iter().zip(&yh[start..]).map(|(a, b)| a - b).collect::<Vec<_>>())
    };
    let best = minimize(&f, &p0, PATIENCE).map_err(IdentifyError::Fit)?;
    // Physical scale: denominator coefficients are scale-free, b_j scale by σ_y/σ_u.
    let scale: Vec<f64> = (0..np).map(|j| if j < nd { 1.0 } else { sy / su }).collect();
    let mut jphys = best.jacobian.clone();
    for j in 0..np {
        jphys.column_mut(j).scale_mut(1.0 / scale[j]);
    }
    let cov = covariance(&jphys, &best.residuals);
    let values: Vec<f64> = best.p.iter().zip(&scale).map(|(p, s)| p * s).collect();
    let names = m.names();
    let units = vec![String::new(); np];
    let init: Vec<f64> = p0.iter().zip(&scale).map(|(p, s)| p * s).collect();
    let (parameters, correlation) = estimates(&names, &units, &init, &values, &cov);
    let noise = rms(&best.residuals) * sy;
    // Validation.
    let vdata = val.as_ref().unwrap_or(&est);
    let (vu, vy) = (get(vdata, "u")?, get(vdata, "y")?);
    let vun: Vec<f64> = vu.iter().map(|v| v / su).collect();
    let vyn: Vec<f64> = vy.iter().map(|v| v / sy).collect();
    let stable = blackbox::is_stable(&best.p[..nd]);
    let compare = if stable { Criterion::Simulation } else { Criterion::Prediction };
    let uses_y = |c: Criterion| m.uses_measured_y(c) || !stable;
    let yh = |uu: &[f64], yy: &[f64], c: Criterion| blackbox::predict(m, &best.p, uu, yy, uses_y(c));
    let yv = yh(&vun, &vyn, compare)
        .ok_or_else(|| IdentifyError::Fit("the model diverges on the validation data".into()))?;
    let yp = yh(&vun, &vyn, spec.criterion).unwrap_or_else(|| yv.clone());
    let ye =
        yh(&un, &yn, compare).ok_or_else(|| IdentifyError::Fit("the model diverges on the estimation data".into()))?;
    let sl = start.min(vyn.len());
    let e: Vec<f64> = vyn[sl..].iter().zip(&yp[sl..]).map(|(a, b)| (a - b) * sy).collect();
    let ysig = vdata.signal("y").expect("mapped");
    let out = OutputFit {
        role: "y".into(),
        column: ysig.column.clone(),
        fit_percent: validate::fit_percent(&vyn[sl..], &yv[sl..]),
        estimation_fit_percent: validate::fit_percent(&yn[start..], &ye[start..]),
        compared_by: compare.name().into(),
        noise_std: noise,
        whiteness: validate::whiteness(&e, spec.max_lag),
        cross_correlation: validate::cross_correlation(&vu[sl..], &e, spec.max_lag),
    };
    let mut warnings: Vec<String> =
        parameters.iter().filter_map(|p| p.warning.as_ref().map(|w| format!("{}: {w}", p.name))).collect();
    if !best.converged {
        warnings.push(format!("the minimizer stopped without converging ({})", best.termination));
    }
    if !stable {
        warnings.push("the identified model is unstable (1/A or 1/F has a pole outside the unit circle): compared by its one-step prediction".into());
    }
    warnings.extend(residual_warnings(std::slice::from_ref(&out)));
    if val.is_none() {
        warnings.push("validated on the estimation data (--validate-fraction 0): the fit % is optimistic".into());
    }
    let den = &best.p[..nd];
    let radius = if nd == 0 {
        0.0
    } else {
        let c = nalgebra::DMatrix::from_fn(nd, nd, |r, col| {
            if r == 0 {
                -den[col]
            } else if r == col + 1 {
                1.0
            } else {
                0.0
            }
        });
        grey::spectral_radius(&c)
    };
    let traces = Traces {
        time_s: vdata.time_s[sl..].to_vec(),
        outputs: vec![TraceOutput {
            role: "y".into(),
            column: ysig.column.clone(),
            unit: ysig.quantity.si().into(),
            measured: vy[sl..].to_vec(),
            model: yv[sl..].iter().map(|v| v * sy).collect(),
        }],
    };
    let kind = if matches!(m, BlackBox::Arx { .. }) { "arx" } else { "oe" };
    Ok(Identification {
        model: kind.into(),
        structure: m.label(),
        criterion: spec.criterion,
        predictor: if measured { "regression".into() } else { "simulation".into() },
        dt_s: data.dt_s,
        estimation_samples: est.len(),
        validation_samples: val.as_ref().map_or(0, Dataset::len),
        parameters,
        fixed: vec![],
        correlation,
        condition_number: cov.condition,
        residual_variance_factor: cov.s2,
        initial_state: vec![],
        open_loop_spectral_radius: radius,
        optimizer: Optimizer {
            method: "levenberg-marquardt".into(),
            termination: best.termination.clone(),
            converged: best.converged,
            evaluations: best.evaluations,
            cost: 0.5 * best.residuals.iter().map(|r| r * r).sum::<f64>(),
        },
        outputs: vec![out],
        warnings,
        notes: vec![],
        provenance: None,
        traces,
    })
}
