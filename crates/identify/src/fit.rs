//! Prediction-error minimization by Levenberg–Marquardt, and what the
//! Jacobian at the optimum says about the estimate.
//!
//! ```text
//! θ̂ = argmin_θ ½ Σ_k Σ_j (w_j ε_j(k, θ))²            ε = y − ŷ(θ), w_j = 1/σ_j
//! J  = ∂(w ε)/∂θ at θ̂ (central differences)
//! s² = Σ (w ε)² / (N n_y − p)                          (≈ 1 once w = 1/σ̂)
//! Cov(θ̂) = s² (JᵀJ)⁻¹          (by the SVD of J, columns scaled to unit norm)
//! SE_j = sqrt(Cov_jj),  95 %: θ̂_j ± 1.96 SE_j,  ρ_jk = Cov_jk / (SE_j SE_k)
//! ```
//!
//! A parameter is flagged **not identifiable** when the column-scaled
//! Jacobian is near-singular (condition number above
//! [`CONDITION_LIMIT`]) with the parameter in the badly determined
//! direction, or when its 95 % interval is wider than its value
//! (1.96 SE ≥ |θ̂|). The covariance assumes white residuals; the
//! validation's whiteness test ([`crate::validate`]) says whether they are.
//!
//! The minimizer is the `levenberg-marquardt` crate (MINPACK's LMDER
//! ported to nalgebra: trust region, pivoted QR, internal column scaling);
//! the residuals and their Jacobian come from the model's simulation or
//! predictor ([`crate::grey`], [`crate::blackbox`]).

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{storage::Owned, DMatrix, DVector, Dyn};
use serde::{Deserialize, Serialize};

/// The Jacobian's condition number (columns scaled to unit norm) above
/// which a fit is near-singular: central differences carry about 1e-8
/// relative error, so directions weaker than 1e-7 of the strongest are noise.
pub const CONDITION_LIMIT: f64 = 1e7;
/// A parameter whose share of the weakest right singular vector exceeds
/// this (in |v_j|) is in the badly determined direction.
pub const WEAK_DIRECTION_SHARE: f64 = 0.3;
/// The two-sided 95 % normal quantile (the residual degrees of freedom are
/// in the thousands, where Student's t is the normal to 1e-3).
pub const Z95: f64 = 1.959_963_984_540_054;
/// Relative central-difference step for the Jacobian (scaled coordinates).
pub const FD_STEP: f64 = 1e-6;

/// What the fit minimizes (docs/identification.md#criteria).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Criterion {
    /// One-step-ahead prediction error: ŷ(k|k−1) from the model's
    /// predictor (grey-box: the steady-state Kalman predictor of the model
    /// linearized at the data's operating point, for white measurement
    /// noise; ARX: the regression on past y and u). The default.
    #[default]
    Prediction,
    /// Simulation (output) error: ŷ from the model driven by the recorded
    /// input alone, from an estimated initial state.
    Simulation,
}

impl Criterion {
    /// By name.
    pub fn parse(s: &str) -> Result<Self, crate::IdentifyError> {
        match s {
            "prediction" => Ok(Criterion::Prediction),
            "simulation" => Ok(Criterion::Simulation),
            _ => Err(crate::IdentifyError::Option(format!("--criterion: `{s}` is not prediction or simulation"))),
        }
    }

    /// Its name.
    pub fn name(self) -> &'static str {
        match self {
            Criterion::Prediction => "prediction",
            Criterion::Simulation => "simulation",
        }
    }
}

/// A residual function of scaled parameters: `None` where it cannot be
/// evaluated (an invalid parameter, a diverging simulation).
pub type ResidualFn<'a> = dyn Fn(&[f64]) -> Option<Vec<f64>> + 'a;

struct Problem<'a> {
    f: &'a ResidualFn<'a>,
    p: DVector<f64>,
    r: Option<Vec<f64>>,
    /// The best point evaluated so far and its cost: the minimizer stops
    /// at a point it cannot evaluate (an invalid parameter), this one it can.
    best: (Vec<f64>, f64),
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for Problem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, p: &DVector<f64>) {
        self.p.copy_from(p);
        self.r = (self.f)(p.as_slice());
        if let Some(r) = &self.r {
            let cost: f64 = r.iter().map(|v| v * v).sum();
            if cost < self.best.1 {
                self.best = (p.as_slice().to_vec(), cost);
            }
        }
    }

    fn params(&self) -> DVector<f64> {
        self.p.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        self.r.as_ref().map(|r| DVector::from_column_slice(r))
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        jacobian(self.f, self.p.as_slice(), self.r.as_ref()?.len())
    }
}

/// The Jacobian of `f` at `p` by central differences, steps
/// [`FD_STEP`] · max(|p_j|, 1).
pub fn jacobian(f: &ResidualFn<'_>, p: &[f64], m: usize) -> Option<DMatrix<f64>> {
    let mut j = DMatrix::zeros(m, p.len());
    let mut q = p.to_vec();
    for c in 0..p.len() {
        let h = FD_STEP * p[c].abs().max(1.0);
        q[c] = p[c] + h;
        let up = f(&q)?;
        q[c] = p[c] - h;
        let down = f(&q)?;
        q[c] = p[c];
        if up.len() != m || down.len() != m {
            return None;
        }
        for r in 0..m {
            j[(r, c)] = (up[r] - down[r]) / (2.0 * h);
        }
    }
    Some(j)
}

/// The outcome of a minimization.
#[derive(Debug, Clone)]
pub struct Minimum {
    /// The scaled parameters at the optimum.
    pub p: Vec<f64>,
    /// The residuals there.
    pub residuals: Vec<f64>,
    /// The Jacobian there (scaled parameters).
    pub jacobian: DMatrix<f64>,
    /// How the minimizer stopped (its `TerminationReason`, printed).
    pub termination: String,
    /// Whether it counts as converged.
    pub converged: bool,
    /// Residual evaluations (the Jacobian's are extra: 2 per parameter).
    pub evaluations: usize,
}

/// Minimizes ½‖f(p)‖² from `p0` with Levenberg–Marquardt (at most
/// `patience` · (p + 1) evaluations).
pub fn minimize(f: &ResidualFn<'_>, p0: &[f64], patience: usize) -> Result<Minimum, String> {
    let r0 = f(p0).ok_or("the model cannot be evaluated at the initial values")?;
    if p0.is_empty() {
        let m = r0.len();
        return Ok(Minimum {
            p: vec![],
            residuals: r0,
            jacobian: DMatrix::zeros(m, 0),
            termination: "no parameters".into(),
            converged: true,
            evaluations: 1,
        });
    }
    let c0: f64 = r0.iter().map(|v| v * v).sum();
    let problem = Problem { f, p: DVector::from_column_slice(p0), r: Some(r0), best: (p0.to_vec(), c0) };
    let lm = LevenbergMarquardt::new().with_patience(patience.max(1)).with_ftol(1e-12).with_xtol(1e-12);
    let (problem, report) = lm.minimize(problem);
    let p = problem.best.0;
    let residuals = f(&p).ok_or("the model cannot be evaluated at the optimum")?;
    let jacobian = jacobian(f, &p, residuals.len()).ok_or("the Jacobian cannot be evaluated at the optimum")?;
    let converged = report.termination.was_successful();
    Ok(Minimum {
        p,
        residuals,
        jacobian,
        termination: format!("{:?}", report.termination),
        converged,
        evaluations: report.number_of_evaluations,
    })
}

/// The covariance of the estimate from the Jacobian `j` (physical units)
/// and the residuals.
#[derive(Debug, Clone)]
pub struct Covariance {
    /// Cov(θ̂) (physical units), p × p.
    pub cov: DMatrix<f64>,
    /// s², the residual variance factor.
    pub s2: f64,
    /// The condition number of the column-scaled Jacobian.
    pub condition: f64,
    /// |v_j| of the weakest right singular vector, per column.
    pub weak_direction: Vec<f64>,
}

/// `s² (JᵀJ)⁻¹` by the SVD of the column-scaled J (pseudo-inverse: a
/// direction with no information gets an infinite variance).
pub fn covariance(j: &DMatrix<f64>, residuals: &[f64]) -> Covariance {
    let (m, n) = j.shape();
    let ssr: f64 = residuals.iter().map(|r| r * r).sum();
    let dof = (m as f64 - n as f64).max(1.0);
    let s2 = ssr / dof;
    if n == 0 {
        return Covariance { cov: DMatrix::zeros(0, 0), s2, condition: 1.0, weak_direction: vec![] };
    }
    let norms: Vec<f64> = (0..n).map(|c| j.column(c).norm()).collect();
    let mut js = j.clone();
    for c in 0..n {
        if norms[c] > 0.0 {
            js.column_mut(c).scale_mut(1.0 / norms[c]);
        }
    }
    let svd = js.svd(false, true);
    let sv = &svd.singular_values;
    let vt = svd.v_t.as_ref().expect("v_t computed");
    let smax = sv.iter().cloned().fold(0.0, f64::max);
    let (kmin, smin) =
        sv.iter().cloned().enumerate().fold((0, f64::INFINITY), |a, (k, s)| if s < a.1 { (k, s) } else { a });
    let condition = if smin > 0.0 { smax / smin } else { f64::INFINITY };
    let weak_direction: Vec<f64> = (0..n).map(|c| vt[(kmin, c)].abs()).collect();
    // (JsᵀJs)⁻¹ = V Σ⁻² Vᵀ; Cov = s² D⁻¹ V Σ⁻² Vᵀ D⁻¹ with D = diag(norms).
    let mut cov = DMatrix::zeros(n, n);
    for a in 0..n {
        for b in 0..n {
            let mut acc = 0.0;
            for k in 0..sv.len() {
                let s = sv[k];
                let inv = if s > 0.0 && s > smax * 1e-15 { 1.0 / (s * s) } else { f64::INFINITY };
                let term = vt[(k, a)] * vt[(k, b)];
                if term != 0.0 {
                    acc += term * inv;
                }
            }
            let scale = norms[a] * norms[b];
            cov[(a, b)] = if scale > 0.0 { s2 * acc / scale } else { f64::INFINITY };
        }
    }
    Covariance { cov, s2, condition, weak_direction }
}

/// One estimated parameter, as reported.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    /// Its name (the scenario key where there is one).
    pub name: String,
    /// Its unit.
    pub unit: String,
    /// The initial value.
    pub initial: f64,
    /// The estimate.
    pub value: f64,
    /// Its standard error.
    pub std_error: f64,
    /// The 95 % interval `[value − 1.96 SE, value + 1.96 SE]`.
    pub ci95: [f64; 2],
    /// Whether the data determine it (module docs).
    pub identifiable: bool,
    /// Why not, if not.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub warning: Option<String>,
}

/// The estimates, their correlation matrix and the warnings, from the
/// physical values `theta`, their `names`/`units`/`initial` and the covariance.
pub fn estimates(
    names: &[String],
    units: &[String],
    initial: &[f64],
    theta: &[f64],
    c: &Covariance,
) -> (Vec<Estimate>, Vec<Vec<f64>>) {
    let n = theta.len();
    let near_singular = c.condition > CONDITION_LIMIT || !c.condition.is_finite();
    let mut out = Vec::with_capacity(n);
    for j in 0..n {
        let var = c.cov[(j, j)];
        let se = if var.is_finite() && var >= 0.0 { var.sqrt() } else { f64::INFINITY };
        let half = Z95 * se;
        let mut warning = None;
        if near_singular && c.weak_direction[j] > WEAK_DIRECTION_SHARE {
            warning = Some(format!(
                "not identifiable from these data: the Jacobian is near-singular (condition {:.1e}) along this parameter",
                c.condition
            ));
        } else if half.is_nan() || half >= theta[j].abs() {
            warning = Some(format!(
                "not identifiable from these data: the 95 % interval ±{} is wider than the value {}",
                sig(half),
                sig(theta[j])
            ));
        }
        out.push(Estimate {
            name: names[j].clone(),
            unit: units[j].clone(),
            initial: initial[j],
            value: theta[j],
            std_error: se,
            ci95: [theta[j] - half, theta[j] + half],
            identifiable: warning.is_none(),
            warning,
        });
    }
    let corr = (0..n)
        .map(|a| {
            (0..n)
                .map(|b| {
                    let d = (c.cov[(a, a)] * c.cov[(b, b)]).sqrt();
                    if d.is_finite() && d > 0.0 {
                        (c.cov[(a, b)] / d).clamp(-1.0, 1.0)
                    } else if a == b {
                        1.0
                    } else {
                        f64::NAN
                    }
                })
                .collect()
        })
        .collect();
    (out, corr)
}

/// `x` to 4 significant digits.
pub fn sig(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let e = x.abs().log10().floor() as i32;
    if (-3..5).contains(&e) {
        let d = (3 - e).max(0) as usize;
        format!("{x:.d$}")
    } else {
        format!("{x:.3e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// y = a e^{−b t} + noise-free: LM finds (a, b) from a poor start.
    #[test]
    fn levenberg_marquardt_recovers_an_exponential_and_its_jacobian_matches_the_analytic_one() {
        let t: Vec<f64> = (0..50).map(|k| k as f64 * 0.1).collect();
        let y: Vec<f64> = t.iter().map(|t| 2.0 * (-0.7 * t).exp()).collect();
        let f = |p: &[f64]| Some(t.iter().zip(&y).map(|(t, y)| y - p[0] * (-p[1] * t).exp()).collect::<Vec<_>>());
        let m = minimize(&f, &[1.0, 0.2], 200).unwrap();
        assert!(m.converged, "{}", m.termination);
        assert!((m.p[0] - 2.0).abs() < 1e-8 && (m.p[1] - 0.7).abs() < 1e-8, "{:?}", m.p);
        for (k, t) in t.iter().enumerate() {
            let da = -(-m.p[1] * t).exp();
            let db = m.p[0] * t * (-m.p[1] * t).exp();
            assert!((m.jacobian[(k, 0)] - da).abs() < 1e-7);
            assert!((m.jacobian[(k, 1)] - db).abs() < 1e-7);
        }
    }

    /// Straight-line regression y = a + b x + e: the covariance is
    /// σ²(XᵀX)⁻¹, the textbook formula.
    #[test]
    fn covariance_is_s2_times_the_inverse_normal_matrix() {
        let x: Vec<f64> = (0..20).map(|k| k as f64).collect();
        let e: Vec<f64> = (0..20).map(|k| if k % 2 == 0 { 0.1 } else { -0.1 } * (1.0 + 0.01 * k as f64)).collect();
        let j = DMatrix::from_fn(20, 2, |r, c| if c == 0 { -1.0 } else { -x[r] });
        let c = covariance(&j, &e);
        let s2 = e.iter().map(|v| v * v).sum::<f64>() / 18.0;
        let n = 20.0;
        let sx: f64 = x.iter().sum();
        let sxx: f64 = x.iter().map(|v| v * v).sum();
        let det = n * sxx - sx * sx;
        approx_eq(c.cov[(0, 0)], s2 * sxx / det);
        approx_eq(c.cov[(1, 1)], s2 * n / det);
        approx_eq(c.cov[(0, 1)], -s2 * sx / det);
        assert!(c.condition > 1.0 && c.condition < 100.0);
    }

    fn approx_eq(a: f64, b: f64) {
        assert!((a - b).abs() <= 1e-10 * b.abs().max(1e-300), "{a} vs {b}");
    }

    #[test]
    fn parameters_the_data_cannot_tell_apart_are_flagged_and_a_determined_one_is_not() {
        // Columns 1 and 2 nearly collinear (x and x + 1e-10 z): only their
        // sum is determined. Column 0 is independent.
        let x: Vec<f64> = (0..40).map(|k| (k as f64 * 0.37).sin()).collect();
        let z: Vec<f64> = (0..40).map(|k| (k as f64 * 1.91).cos()).collect();
        let j = DMatrix::from_fn(40, 3, |r, c| match c {
            0 => 1.0,
            1 => x[r],
            _ => x[r] + 1e-10 * z[r],
        });
        let r: Vec<f64> = (0..40).map(|k| ((k * 7) % 5) as f64 * 0.01 - 0.02).collect();
        let c = covariance(&j, &r);
        assert!(c.condition > CONDITION_LIMIT);
        let names = ["a".to_string(), "b".to_string(), "c".to_string()];
        let units = vec![String::new(); 3];
        let (e, corr) = estimates(&names, &units, &[1.0; 3], &[1.0; 3], &c);
        assert!(e[0].identifiable, "{:?}", e[0]);
        for k in [1, 2] {
            assert!(!e[k].identifiable && e[k].warning.as_ref().unwrap().contains("near-singular"), "{:?}", e[k]);
        }
        assert_eq!(corr[0][0], 1.0);
        assert!(corr[1][2] < -0.99, "{corr:?}");
        // A well-conditioned fit with an interval wider than the value is flagged too.
        let j = DMatrix::from_fn(40, 1, |_, _| -1.0);
        let c = covariance(&j, &r);
        let (e, _) = estimates(&names[..1], &units[..1], &[1.0], &[1e-4], &c);
        assert!(!e[0].identifiable && e[0].warning.as_ref().unwrap().contains("wider than the value"), "{:?}", e[0]);
        let (e, _) = estimates(&names[..1], &units[..1], &[1.0], &[1.0], &c);
        assert!(e[0].identifiable);
    }
}
