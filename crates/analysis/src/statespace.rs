//! Linear state-space models `x' = A x + B u`, `y = C x + D u`.
//!
//! `x'` is ẋ for a continuous model (`dt_s = None`) and x(k+1) for a
//! discrete one (`dt_s = Some(T)`). Every model carries the names and units
//! of its states, inputs and outputs so that an exported model documents
//! itself.
//!
//! - [`StateSpace::c2d_zoh`]: zero-order-hold discretization,
//!   `exp([[A, B], [0, 0]]·T) = [[A_d, B_d], [0, I]]`, `C_d = C`, `D_d = D`.
//! - [`StateSpace::series`], [`StateSpace::feedback`]: interconnections with
//!   python-control's state ordering (`series(G1, G2)` = G2·G1 has the
//!   states of G1 first).
//! - [`StateSpace::zeros`]: SISO invariant zeros by orthogonal deflation of
//!   the system pencil (see the method's docs for the method and accuracy).
//! - [`StateSpace::to_json`]: an export that python-control and MATLAB load
//!   in one line (see the method's docs).
//! - [`SisoResponse`]: a reusable evaluator of G(s) or G(z) that balances
//!   the states and reduces A to Hessenberg form once (nalgebra's
//!   Householder `Hessenberg`) and then costs O(n²) per point,
//!   allocation-free (SLICOT `TB05AD`'s method; nalgebra has no Hessenberg
//!   solver, and a general complex LU would cost O(n³) and allocate per
//!   point).
//!
//! The state balancing ([`StateSpace::zeros`], [`SisoResponse`]) scales
//! the rows of [A B] against the columns of [A; C] (SLICOT `TB01ID`), which
//! nalgebra's matrix balancing (A alone) does not do; it is written here.

// Dense linear algebra reads best with explicit indices.
#![allow(clippy::needless_range_loop)]

use super::matrix::{Complex, Matrix, MAX_DIM};
use super::AnalysisError;
use nalgebra::linalg::Hessenberg;
use nalgebra::{DMatrix, DVector, RowDVector};
use serde::{Deserialize, Serialize};

/// A Markov parameter (C·A^k·B) or a reduced input/output vector whose norm
/// is below this fraction of the current C (or B) norm is treated as zero
/// by [`StateSpace::zeros`]. Treating a true 1e-10 as zero drops a zero of
/// magnitude ≳ 1e10·‖A‖, i.e. one at infinity for every plot and margin.
pub const ZERO_DEFLATION_TOL: f64 = 1e-10;

/// ωT within this relative distance of π is evaluated at z = −1 exactly, so
/// that (π/T)·T rounding never moves the Nyquist point off the real axis.
pub const NYQUIST_SNAP: f64 = 4.0 * f64::EPSILON;

/// Two sample times are the same if they differ by less than this fraction.
pub const SAMPLE_TIME_REL_TOL: f64 = 1e-12;

/// The name and unit of a state, input or output.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct SignalName {
    /// Name, e.g. `gap`.
    pub name: String,
    /// Unit, e.g. `mm` (empty if dimensionless or unknown).
    pub unit: String,
}

impl SignalName {
    /// A name with its unit.
    pub fn new(name: &str, unit: &str) -> Self {
        Self { name: name.into(), unit: unit.into() }
    }
}

fn default_names(prefix: &str, n: usize) -> Vec<SignalName> {
    (0..n).map(|i| SignalName::new(&format!("{prefix}{i}"), "")).collect()
}

/// A linear time-invariant model in state-space form.
///
/// The fields are public for reading; build with [`StateSpace::new`] (which
/// validates shapes, finiteness and the sample time) and keep them
/// consistent if you mutate them.
#[derive(Debug, Clone, PartialEq)]
pub struct StateSpace {
    /// A, n × n.
    pub a: Matrix,
    /// B, n × m.
    pub b: Matrix,
    /// C, p × n.
    pub c: Matrix,
    /// D, p × m.
    pub d: Matrix,
    /// `None`: continuous time; `Some(T)`: discrete with sample period T (s).
    pub dt_s: Option<f64>,
    /// The n states.
    pub states: Vec<SignalName>,
    /// The m inputs.
    pub inputs: Vec<SignalName>,
    /// The p outputs.
    pub outputs: Vec<SignalName>,
}

impl StateSpace {
    /// A model with default names `x0…`, `u0…`, `y0…` (no units). Errors on
    /// inconsistent shapes, more than [`MAX_DIM`] states, non-finite
    /// entries, or a sample time that is not positive and finite.
    pub fn new(a: Matrix, b: Matrix, c: Matrix, d: Matrix, dt_s: Option<f64>) -> Result<Self, AnalysisError> {
        let n = a.rows();
        let (m, p) = (b.cols(), c.rows());
        let shapes_ok = a.is_square() && b.rows() == n && c.cols() == n && d.rows() == p && d.cols() == m;
        if !shapes_ok {
            return Err(AnalysisError::Dimension(format!(
                "A {}x{}, B {}x{}, C {}x{}, D {}x{} are not a state-space model",
                a.rows(),
                a.cols(),
                b.rows(),
                b.cols(),
                c.rows(),
                c.cols(),
                d.rows(),
                d.cols()
            )));
        }
        if n > MAX_DIM {
            return Err(AnalysisError::TooLarge { rows: n, cols: n, max: MAX_DIM });
        }
        for (mat, name) in [(&a, "A"), (&b, "B"), (&c, "C"), (&d, "D")] {
            if !mat.is_finite() {
                return Err(AnalysisError::NonFinite(format!("state-space matrix {name}")));
            }
        }
        if let Some(t) = dt_s {
            if !(t.is_finite() && t > 0.0) {
                return Err(AnalysisError::SampleTime(t));
            }
        }
        Ok(Self {
            a,
            b,
            c,
            d,
            dt_s,
            states: default_names("x", n),
            inputs: default_names("u", m),
            outputs: default_names("y", p),
        })
    }

    /// A SISO model from A, the column b, the row c and the scalar d.
    pub fn siso(a: Matrix, b: &[f64], c: &[f64], d: f64, dt_s: Option<f64>) -> Result<Self, AnalysisError> {
        Self::new(a, Matrix::column(b)?, Matrix::row_vector(c)?, Matrix::from_rows(&[[d]])?, dt_s)
    }

    /// The same model with names; the lengths must match n, m and p.
    pub fn with_names(
        mut self,
        states: Vec<SignalName>,
        inputs: Vec<SignalName>,
        outputs: Vec<SignalName>,
    ) -> Result<Self, AnalysisError> {
        if states.len() != self.n_states() || inputs.len() != self.n_inputs() || outputs.len() != self.n_outputs() {
            return Err(AnalysisError::Dimension(format!(
                "{} state, {} input and {} output names for a model with {}, {} and {}",
                states.len(),
                inputs.len(),
                outputs.len(),
                self.n_states(),
                self.n_inputs(),
                self.n_outputs()
            )));
        }
        self.states = states;
        self.inputs = inputs;
        self.outputs = outputs;
        Ok(self)
    }

    /// n.
    pub fn n_states(&self) -> usize {
        self.a.rows()
    }

    /// m.
    pub fn n_inputs(&self) -> usize {
        self.b.cols()
    }

    /// p.
    pub fn n_outputs(&self) -> usize {
        self.c.rows()
    }

    /// One input and one output.
    pub fn is_siso(&self) -> bool {
        self.n_inputs() == 1 && self.n_outputs() == 1
    }

    /// Discrete time.
    pub fn is_discrete(&self) -> bool {
        self.dt_s.is_some()
    }

    fn require_siso(&self, what: &str) -> Result<(), AnalysisError> {
        if self.is_siso() {
            Ok(())
        } else {
            Err(AnalysisError::NotSiso { what: what.into(), inputs: self.n_inputs(), outputs: self.n_outputs() })
        }
    }

    /// Zero-order-hold discretization with period `dt_s` (module docs).
    /// Errors if the model is already discrete, `dt_s` is not positive and
    /// finite, n + m exceeds [`MAX_DIM`], or ‖[A B]‖·T is absurd.
    pub fn c2d_zoh(&self, dt_s: f64) -> Result<StateSpace, AnalysisError> {
        if self.is_discrete() {
            return Err(AnalysisError::Timebase("c2d_zoh needs a continuous model".into()));
        }
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(AnalysisError::SampleTime(dt_s));
        }
        let (n, m) = (self.n_states(), self.n_inputs());
        let mut aug = Matrix::zeros(n + m, n + m);
        aug.set_block(0, 0, &self.a.scale(dt_s))?;
        aug.set_block(0, n, &self.b.scale(dt_s))?;
        let e = aug.expm()?;
        let mut out = self.clone();
        out.a = e.block(0, 0, n, n)?;
        out.b = e.block(0, n, n, m)?;
        out.dt_s = Some(dt_s);
        Ok(out)
    }

    /// The poles: eigenvalues of A (s for continuous, z for discrete),
    /// sorted by (re, im).
    pub fn poles(&self) -> Result<Vec<Complex>, AnalysisError> {
        self.a.eigenvalues()
    }

    /// The invariant zeros of a SISO model (s or z), sorted by (re, im).
    ///
    /// Method (a SISO form of the Emami-Naeini & Van Dooren 1982 structure
    /// reduction, orthogonal transformations only):
    /// - D ≠ 0 (exactly): the zeros are the eigenvalues of A − B D⁻¹ C.
    /// - D = 0: balance the states (exact diagonal scaling of [A B; C 0],
    ///   so that the test below is not fooled by units), rotate the state by a Householder reflection so that B is
    ///   β·e_last. With x = [x₁; x₂] and C = [c₁, c₂]: if c₂ (= CB/β) is
    ///   not negligible, the zeros are the eigenvalues of A₁₁ − a₁₂ c₂⁻¹ c₁
    ///   (the zero dynamics of y ≡ 0); otherwise x₂ acts as a free input and
    ///   the zeros are those of the smaller system (A₁₁, a₁₂, c₁, 0): repeat.
    ///   "Negligible" means below [`ZERO_DEFLATION_TOL`] times ‖C‖.
    ///
    /// Accuracy: every step is backward stable, so each zero is the exact
    /// zero of a system perturbed by O(ε·‖[A B; C D]‖); well-separated
    /// zeros of systems with n ≤ 20 are found to ~1e-10 relative in the
    /// tests, a zero of multiplicity k to ~ε^{1/k}. Like MATLAB's `tzero`
    /// these are invariant zeros: uncontrollable or unobservable modes
    /// appear as zeros (cancelling the matching poles). Errors if the
    /// transfer function is identically zero.
    pub fn zeros(&self) -> Result<Vec<Complex>, AnalysisError> {
        self.require_siso("zeros")?;
        let n = self.n_states();
        let d = self.d[(0, 0)];
        let mut out = if d != 0.0 {
            let bc = self.b.mul(&self.c)?.scale(1.0 / d);
            self.a.sub(&bc)?.eigenvalues()?
        } else {
            siso_zeros_strictly_proper(&self.a, &self.b.to_row_major(), &self.c.to_row_major(), n)?
        };
        out.sort_by(|x, y| x.re.total_cmp(&y.re).then(x.im.total_cmp(&y.im)));
        Ok(out)
    }

    /// The SISO frequency response at ω (rad/s): G(jω) for continuous
    /// models, G(e^{jωT}) for discrete ones (z = −1 exactly at ω = π/T).
    /// Errors if ω is not finite or lands exactly on a pole. Building a
    /// [`SisoResponse`] once is cheaper for many frequencies.
    pub fn freq_response(&self, omega_rad_s: f64) -> Result<Complex, AnalysisError> {
        if !omega_rad_s.is_finite() {
            return Err(AnalysisError::NonFinite("frequency".into()));
        }
        SisoResponse::new(self)?.at_frequency(omega_rad_s).ok_or(AnalysisError::Singular)
    }

    /// G evaluated at a complex point (s or z): C (xI − A)⁻¹ B + D.
    pub fn evaluate(&self, x: Complex) -> Result<Complex, AnalysisError> {
        SisoResponse::new(self)?.eval(x).ok_or(AnalysisError::Singular)
    }

    /// `other ∘ self`: the output of `self` drives `other` (python-control
    /// `series(self, other)` = other·self). States of `self` come first.
    /// Errors if the signal counts or the timebases differ.
    pub fn series(&self, other: &StateSpace) -> Result<StateSpace, AnalysisError> {
        if self.n_outputs() != other.n_inputs() {
            return Err(AnalysisError::Dimension(format!(
                "series: {} outputs feed a model with {} inputs",
                self.n_outputs(),
                other.n_inputs()
            )));
        }
        let dt = same_timebase(self.dt_s, other.dt_s)?;
        let (n1, n2) = (self.n_states(), other.n_states());
        let n = n1 + n2;
        if n > MAX_DIM {
            return Err(AnalysisError::TooLarge { rows: n, cols: n, max: MAX_DIM });
        }
        let mut a = Matrix::zeros(n, n);
        a.set_block(0, 0, &self.a)?;
        a.set_block(n1, n1, &other.a)?;
        a.set_block(n1, 0, &other.b.mul(&self.c)?)?;
        let mut b = Matrix::zeros(n, self.n_inputs());
        b.set_block(0, 0, &self.b)?;
        b.set_block(n1, 0, &other.b.mul(&self.d)?)?;
        let mut c = Matrix::zeros(other.n_outputs(), n);
        c.set_block(0, 0, &other.d.mul(&self.c)?)?;
        c.set_block(0, n1, &other.c)?;
        let d = other.d.mul(&self.d)?;
        let mut states = self.states.clone();
        states.extend(other.states.iter().cloned());
        StateSpace::new(a, b, c, d, dt)?.with_names(states, self.inputs.clone(), other.outputs.clone())
    }

    /// The unity negative-feedback closed loop of a SISO open loop L:
    /// u = r − y, so y = L/(1 + L)·r. With e = 1/(1 + D):
    /// A_cl = A − B e C, B_cl = B e, C_cl = e C, D_cl = e D. The input is
    /// named `r` with the output's unit; states and output keep their names.
    /// Errors if the loop is not SISO or 1 + D = 0 (not well posed).
    pub fn feedback(&self) -> Result<StateSpace, AnalysisError> {
        self.require_siso("feedback")?;
        let d = self.d[(0, 0)];
        if 1.0 + d == 0.0 {
            return Err(AnalysisError::IllPosed);
        }
        let e = 1.0 / (1.0 + d);
        let a = self.a.sub(&self.b.mul(&self.c)?.scale(e))?;
        let b = self.b.scale(e);
        let c = self.c.scale(e);
        let dd = self.d.scale(e);
        let r = SignalName::new("r", &self.outputs[0].unit);
        StateSpace::new(a, b, c, dd, self.dt_s)?.with_names(self.states.clone(), vec![r], self.outputs.clone())
    }

    /// The model as JSON:
    ///
    /// ```text
    /// {"A": [[…], …], "B": [[…], …], "C": [[…]], "D": [[…]],
    ///  "dt": 0.001, "states": [{"name": "gap", "unit": "m"}, …],
    ///  "inputs": […], "outputs": […]}
    /// ```
    ///
    /// Matrices are lists of rows. `dt` is the sample period in seconds, or
    /// `0` for a continuous model: python-control's timebase convention
    /// (`dt = 0` continuous, `dt > 0` discrete with that period; `True`
    /// would mean discrete with an unspecified period and `None` an
    /// unspecified timebase — neither is ever written), which is also
    /// MATLAB's `Ts = 0` for continuous models. One-line loads:
    ///
    /// - Python: `d = json.load(open(p)); sys = control.ss(d["A"], d["B"], d["C"], d["D"], d["dt"])`
    ///   (optionally `states=[s["name"] for s in d["states"]]`, likewise
    ///   `inputs`, `outputs`).
    /// - MATLAB: `d = jsondecode(fileread(p)); sys = ss(d.A, d.B, d.C, d.D, d.dt);`
    ///   (`jsondecode` turns a list of equal-length rows into a matrix).
    ///
    /// Numbers are written with the shortest representation that reads back
    /// to the same f64, so the round trip is exact.
    pub fn to_json(&self) -> String {
        let names = |v: &[SignalName]| serde_json::to_value(v).unwrap_or_default();
        let value = serde_json::json!({
            "A": self.a.to_rows(),
            "B": self.b.to_rows(),
            "C": self.c.to_rows(),
            "D": self.d.to_rows(),
            "dt": self.dt_s.unwrap_or(0.0),
            "states": names(&self.states),
            "inputs": names(&self.inputs),
            "outputs": names(&self.outputs),
        });
        serde_json::to_string_pretty(&value).unwrap_or_default()
    }

    /// Reads the [`StateSpace::to_json`] format back. Names are optional
    /// (defaults as in [`StateSpace::new`]). An empty list of rows is a
    /// matrix with 0 rows whose column count follows from the other
    /// matrices.
    pub fn from_json(text: &str) -> Result<StateSpace, AnalysisError> {
        let v: serde_json::Value = serde_json::from_str(text).map_err(|e| AnalysisError::Json(e.to_string()))?;
        let rows = |key: &str| -> Result<Vec<Vec<f64>>, AnalysisError> {
            serde_json::from_value(v.get(key).cloned().ok_or_else(|| AnalysisError::Json(format!("missing `{key}`")))?)
                .map_err(|e| AnalysisError::Json(format!("`{key}`: {e}")))
        };
        let (ra, rb, rc, rd) = (rows("A")?, rows("B")?, rows("C")?, rows("D")?);
        let n = ra.len();
        let m = rb.first().map(Vec::len).or_else(|| rd.first().map(Vec::len)).unwrap_or(0);
        let p = rc.len().max(rd.len());
        let build = |r: &[Vec<f64>], nr: usize, nc: usize, key: &str| -> Result<Matrix, AnalysisError> {
            if r.is_empty() {
                return Ok(Matrix::zeros(nr, nc));
            }
            Matrix::from_rows(r).map_err(|e| AnalysisError::Json(format!("`{key}`: {e}")))
        };
        let a = build(&ra, n, n, "A")?;
        let b = build(&rb, n, m, "B")?;
        let c = build(&rc, p, n, "C")?;
        let d = build(&rd, p, m, "D")?;
        let dt = v
            .get("dt")
            .and_then(serde_json::Value::as_f64)
            .ok_or_else(|| AnalysisError::Json("`dt` must be a number".into()))?;
        let dt_s = if dt == 0.0 { None } else { Some(dt) };
        let mut sys = StateSpace::new(a, b, c, d, dt_s)?;
        let names = |key: &str, default: Vec<SignalName>| -> Result<Vec<SignalName>, AnalysisError> {
            match v.get(key) {
                None => Ok(default),
                Some(x) => serde_json::from_value(x.clone()).map_err(|e| AnalysisError::Json(format!("`{key}`: {e}"))),
            }
        };
        let states = names("states", sys.states.clone())?;
        let inputs = names("inputs", sys.inputs.clone())?;
        let outputs = names("outputs", sys.outputs.clone())?;
        sys = sys.with_names(states, inputs, outputs)?;
        Ok(sys)
    }
}

fn same_timebase(a: Option<f64>, b: Option<f64>) -> Result<Option<f64>, AnalysisError> {
    match (a, b) {
        (None, None) => Ok(None),
        (Some(x), Some(y)) if (x - y).abs() <= SAMPLE_TIME_REL_TOL * x.max(y) => Ok(Some(x)),
        _ => Err(AnalysisError::Timebase(format!("cannot connect models with timebases {a:?} and {b:?} (s)"))),
    }
}

/// The most balancing sweeps (each sweep must shrink a row+column norm by
/// 5% to continue, so this is reached only by pathological inputs).
const MAX_BALANCE_SWEEPS: usize = 100;

/// Balances a system in place: the diagonal similarity x = D x̃ (powers of
/// 2, so exact) that makes, for every state i, the norm of row i of
/// [A B] comparable to the norm of column i of [A; C] (the state-space
/// analogue of `balanc`, as SLICOT `TB01ID`). A ← D⁻¹AD, `left` (B, row-major
/// n × `left_cols`) ← D⁻¹B, `right` (C, row-major `right_rows` × n) ← CD.
/// Eigenvalues, zeros and the transfer function are unchanged.
fn balance_system(h: &mut [f64], n: usize, left: &mut [f64], left_cols: usize, right: &mut [f64], right_rows: usize) {
    const RADIX: f64 = 2.0;
    let sqrdx = RADIX * RADIX;
    for _ in 0..MAX_BALANCE_SWEEPS {
        let mut done = true;
        for i in 0..n {
            let (mut c, mut r) = (0.0f64, 0.0f64);
            for j in 0..n {
                if j != i {
                    c += h[j * n + i].abs();
                    r += h[i * n + j].abs();
                }
            }
            for j in 0..left_cols {
                r += left[i * left_cols + j].abs();
            }
            for j in 0..right_rows {
                c += right[j * n + i].abs();
            }
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let s = c + r;
            let mut f = 1.0;
            let mut g = r / RADIX;
            while c < g {
                f *= RADIX;
                c *= sqrdx;
            }
            g = r * RADIX;
            while c > g {
                f /= RADIX;
                c /= sqrdx;
            }
            if (c + r) / f < 0.95 * s {
                done = false;
                let gi = 1.0 / f;
                for j in 0..n {
                    h[i * n + j] *= gi;
                }
                for j in 0..left_cols {
                    left[i * left_cols + j] *= gi;
                }
                for j in 0..n {
                    h[j * n + i] *= f;
                }
                for j in 0..right_rows {
                    right[j * n + i] *= f;
                }
            }
        }
        if done {
            break;
        }
    }
}

/// Zeros of (A, b, c, 0) by orthogonal deflation ([`StateSpace::zeros`]).
fn siso_zeros_strictly_proper(a: &Matrix, b: &[f64], c: &[f64], n: usize) -> Result<Vec<Complex>, AnalysisError> {
    let mut k = n;
    let mut a = a.to_row_major(); // k × k, row stride k (repacked on shrink)
    let mut b = b.to_vec();
    let mut c = c.to_vec();
    // Scale the states first so that "negligible" compares like with like.
    balance_system(&mut a, n, &mut b, 1, &mut c, 1);
    let b_scale = b.iter().map(|v| v * v).sum::<f64>().sqrt();
    let a_scale = a.iter().map(|v| v * v).sum::<f64>().sqrt();
    let mut v = vec![0.0; n];
    let mut first = true;
    loop {
        if k == 0 {
            return Err(AnalysisError::IdenticallyZero);
        }
        let bn = b[..k].iter().map(|x| x * x).sum::<f64>().sqrt();
        let cn = c[..k].iter().map(|x| x * x).sum::<f64>().sqrt();
        // After the first step the "input" is a column of A.
        let b_ref = if first { b_scale } else { a_scale };
        first = false;
        if cn == 0.0 || bn == 0.0 || bn <= ZERO_DEFLATION_TOL * b_ref {
            return Err(AnalysisError::IdenticallyZero);
        }
        // Householder P (symmetric, orthogonal) with P b = β e_{k−1}.
        let last = k - 1;
        let mut beta_sign = 1.0;
        if b[last] < 0.0 {
            beta_sign = -1.0;
        }
        let sigma = beta_sign * bn;
        v[..k].copy_from_slice(&b[..k]);
        v[last] += sigma;
        let vtv: f64 = v[..k].iter().map(|x| x * x).sum();
        let w = 2.0 / vtv;
        // A ← P A P, c ← c P.
        for j in 0..k {
            let s: f64 = (0..k).map(|i| v[i] * a[i * k + j]).sum::<f64>() * w;
            for i in 0..k {
                a[i * k + j] -= s * v[i];
            }
        }
        for r in 0..k {
            let s: f64 = (0..k).map(|i| a[r * k + i] * v[i]).sum::<f64>() * w;
            for i in 0..k {
                a[r * k + i] -= s * v[i];
            }
        }
        let s: f64 = (0..k).map(|i| c[i] * v[i]).sum::<f64>() * w;
        for i in 0..k {
            c[i] -= s * v[i];
        }
        let c2 = c[last];
        let cn = c[..k].iter().map(|x| x * x).sum::<f64>().sqrt();
        let m = k - 1;
        if c2.abs() > ZERO_DEFLATION_TOL * cn {
            // Zeros: eig(A11 − a12 c1 / c2).
            let mut z = Matrix::zeros(m, m);
            for i in 0..m {
                for j in 0..m {
                    z[(i, j)] = a[i * k + j] - a[i * k + last] * c[j] / c2;
                }
            }
            return z.eigenvalues();
        }
        // x₂ is a free input of (A11, a12, c1, 0).
        let mut next = vec![0.0; m * m];
        for i in 0..m {
            next[i * m..(i + 1) * m].copy_from_slice(&a[i * k..i * k + m]);
            b[i] = a[i * k + last];
        }
        a = next;
        k = m;
        if k == 0 {
            return Err(AnalysisError::IdenticallyZero);
        }
    }
}

/// An allocation-free evaluator of a SISO transfer function.
///
/// [`SisoResponse::new`] balances the states (an exact diagonal scaling)
/// and reduces A to Hessenberg form H = QᵀAQ once with nalgebra's
/// `Hessenberg` (b ← Qᵀb, c ← cQ); each evaluation then solves (xI − H) w = b by
/// Gaussian elimination with partial pivoting on the Hessenberg structure,
/// O(n²) flops, in preallocated scratch.
#[derive(Debug, Clone)]
pub struct SisoResponse {
    n: usize,
    h: Vec<f64>,
    b: Vec<f64>,
    c: Vec<f64>,
    d: f64,
    dt_s: Option<f64>,
    m: Vec<Complex>,
    w: Vec<Complex>,
    inv: Vec<Complex>,
}

impl SisoResponse {
    /// Prepares the evaluation of a SISO model.
    pub fn new(sys: &StateSpace) -> Result<Self, AnalysisError> {
        sys.require_siso("frequency response")?;
        let n = sys.n_states();
        let mut h = sys.a.to_row_major();
        let mut b = sys.b.to_row_major();
        let mut c = sys.c.to_row_major();
        balance_system(&mut h, n, &mut b, 1, &mut c, 1);
        // n ≤ 2 is Hessenberg already.
        if n >= 3 {
            let (q, hess) = Hessenberg::new(DMatrix::from_row_slice(n, n, &h)).unpack();
            let qt_b = q.tr_mul(&DVector::from_column_slice(&b));
            let c_q = RowDVector::from_row_slice(&c) * &q;
            h = hess.transpose().as_slice().to_vec();
            b = qt_b.as_slice().to_vec();
            c = c_q.iter().copied().collect();
        }
        Ok(Self {
            n,
            h,
            b,
            c,
            d: sys.d[(0, 0)],
            dt_s: sys.dt_s,
            m: vec![Complex::ZERO; n * n],
            w: vec![Complex::ZERO; n],
            inv: vec![Complex::ZERO; n],
        })
    }

    /// The sample period of the model (None: continuous).
    pub fn dt_s(&self) -> Option<f64> {
        self.dt_s
    }

    /// The point of the complex plane at frequency ω: jω, or e^{jωT}
    /// (exactly −1 at the Nyquist frequency ω = π/T).
    pub fn point(&self, omega_rad_s: f64) -> Complex {
        match self.dt_s {
            None => Complex::new(0.0, omega_rad_s),
            Some(t) => {
                let theta = omega_rad_s * t;
                if (theta - std::f64::consts::PI).abs() <= NYQUIST_SNAP * std::f64::consts::PI {
                    Complex::new(-1.0, 0.0)
                } else {
                    Complex::new(theta.cos(), theta.sin())
                }
            }
        }
    }

    /// G at frequency ω (rad/s); `None` exactly on a pole.
    pub fn at_frequency(&mut self, omega_rad_s: f64) -> Option<Complex> {
        let x = self.point(omega_rad_s);
        self.eval(x)
    }

    /// G(x) = c (xI − H)⁻¹ b + d; `None` if xI − A is exactly singular or
    /// the result is not finite.
    pub fn eval(&mut self, x: Complex) -> Option<Complex> {
        let n = self.n;
        let (m, w, inv, h) = (&mut self.m, &mut self.w, &mut self.inv, &self.h);
        for i in 0..n {
            for j in i.saturating_sub(1)..n {
                m[i * n + j] = Complex::new(-h[i * n + j], 0.0);
            }
            m[i * n + i] += x;
            w[i] = Complex::new(self.b[i], 0.0);
        }
        // Elimination with partial pivoting between rows k and k+1; the
        // pivots' reciprocals are kept for the back substitution.
        for k in 0..n {
            if k + 1 < n && m[(k + 1) * n + k].l1_norm() > m[k * n + k].l1_norm() {
                for j in k..n {
                    m.swap(k * n + j, (k + 1) * n + j);
                }
                w.swap(k, k + 1);
            }
            let piv = m[k * n + k];
            if piv == Complex::ZERO {
                return None; // then the subdiagonal entry is 0 too: singular
            }
            inv[k] = reciprocal(piv);
            if k + 1 < n {
                let l = m[(k + 1) * n + k] * inv[k];
                if l != Complex::ZERO {
                    for j in k + 1..n {
                        let t = l * m[k * n + j];
                        m[(k + 1) * n + j] -= t;
                    }
                    let t = l * w[k];
                    w[k + 1] -= t;
                }
            }
        }
        let mut g = Complex::new(self.d, 0.0);
        for i in (0..n).rev() {
            let mut s = w[i];
            for j in i + 1..n {
                s -= m[i * n + j] * w[j];
            }
            w[i] = s * inv[i];
            g += w[i] * self.c[i];
        }
        g.is_finite().then_some(g)
    }
}

/// 1/z with one real division (conj z / |z|²), falling back to
/// conj z / |z| / |z| (num-complex's `finv`) when |z|² is not a normal
/// number (|z| beyond ~1e±154).
fn reciprocal(z: Complex) -> Complex {
    let q = z.norm_sqr();
    if q.is_normal() {
        let r = 1.0 / q;
        Complex::new(z.re * r, -z.im * r)
    } else {
        z.finv()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Round-off on short, well-conditioned computations.
    const TIGHT: f64 = 1e-12;
    /// Well-separated zeros (see [`StateSpace::zeros`] docs).
    const ZERO_TOL: f64 = 1e-9;

    /// Controllable canonical form of num(x)/den(x) (coefficients highest
    /// power first, den monic, deg num ≤ deg den).
    fn tf(num: &[f64], den: &[f64], dt_s: Option<f64>) -> StateSpace {
        let n = den.len() - 1;
        let mut nm = vec![0.0; n + 1 - num.len()];
        nm.extend_from_slice(num);
        let d = nm[0];
        let mut a = Matrix::zeros(n, n);
        for j in 0..n {
            a[(0, j)] = -den[j + 1];
        }
        for i in 1..n {
            a[(i, i - 1)] = 1.0;
        }
        let mut b = vec![0.0; n];
        if n > 0 {
            b[0] = 1.0;
        }
        let c: Vec<f64> = (0..n).map(|j| nm[j + 1] - d * den[j + 1]).collect();
        StateSpace::siso(a, &b, &c, d, dt_s).unwrap()
    }

    fn poly(coef: &[f64], x: Complex) -> Complex {
        coef.iter().fold(Complex::ZERO, |acc, &c| acc * x + c)
    }

    fn poly_from_roots(roots: &[Complex]) -> Vec<f64> {
        let mut c = vec![Complex::ONE];
        for &r in roots {
            let mut next = vec![Complex::ZERO; c.len() + 1];
            for (i, &ci) in c.iter().enumerate() {
                next[i] += ci;
                next[i + 1] -= ci * r;
            }
            c = next;
        }
        c.iter().map(|z| z.re).collect()
    }

    fn assert_same_set(got: &[Complex], want: &[Complex], tol: f64) {
        assert_eq!(got.len(), want.len(), "{got:?} vs {want:?}");
        let mut used = vec![false; got.len()];
        for w in want {
            let (k, d) = got
                .iter()
                .enumerate()
                .filter(|(k, _)| !used[*k])
                .map(|(k, g)| (k, (*g - *w).norm()))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap();
            assert!(d <= tol * (1.0 + w.norm()), "{w:?}: nearest {:?} at {d:e}", got[k]);
            used[k] = true;
        }
    }

    /// A fixed orthogonal similarity to hide the canonical structure.
    fn scramble(sys: &StateSpace) -> StateSpace {
        let n = sys.n_states();
        let mut q = Matrix::zeros(n, n);
        for i in 0..n {
            for j in 0..n {
                q[(i, j)] = ((i * 7 + j * 3 + 1) as f64).sin();
            }
        }
        // Orthonormalize the columns (modified Gram–Schmidt, twice).
        for _ in 0..2 {
            for j in 0..n {
                for p in 0..j {
                    let d: f64 = (0..n).map(|i| q[(i, j)] * q[(i, p)]).sum();
                    for i in 0..n {
                        q[(i, j)] -= d * q[(i, p)];
                    }
                }
                let nrm = (0..n).map(|i| q[(i, j)] * q[(i, j)]).sum::<f64>().sqrt();
                for i in 0..n {
                    q[(i, j)] /= nrm;
                }
            }
        }
        let qt = q.transpose();
        let mut out = sys.clone();
        out.a = qt.mul(&sys.a).unwrap().mul(&q).unwrap();
        out.b = qt.mul(&sys.b).unwrap();
        out.c = sys.c.mul(&q).unwrap();
        out
    }

    #[test]
    fn zoh_of_a_double_integrator_matches_its_closed_form() {
        let t = 0.01;
        let sys = StateSpace::siso(
            Matrix::from_rows(&[[0.0, 1.0], [0.0, 0.0]]).unwrap(),
            &[0.0, 1.0],
            &[1.0, 0.0],
            0.0,
            None,
        )
        .unwrap();
        let d = sys.c2d_zoh(t).unwrap();
        let want_a = [1.0, t, 0.0, 1.0];
        let want_b = [t * t / 2.0, t];
        for (g, w) in d.a.to_row_major().iter().zip(want_a) {
            assert!((g - w).abs() < TIGHT, "{g} vs {w}");
        }
        for (g, w) in d.b.to_row_major().iter().zip(want_b) {
            assert!((g - w).abs() < TIGHT * t, "{g} vs {w}");
        }
        assert_eq!(d.dt_s, Some(t));
        assert_eq!((d.c.clone(), d.d.clone()), (sys.c.clone(), sys.d.clone()));
    }

    #[test]
    fn zoh_of_a_first_order_lag_matches_its_closed_form() {
        // τ ẋ = −x + k u: A_d = e^{−T/τ}, B_d = k (1 − e^{−T/τ}).
        let (tau, k) = (0.05, 3.0);
        let sys = StateSpace::siso(Matrix::from_rows(&[[-1.0 / tau]]).unwrap(), &[k / tau], &[1.0], 0.0, None).unwrap();
        for t in [1e-4, 1e-3, 0.05, 0.5] {
            let d = sys.c2d_zoh(t).unwrap();
            let e = (-t / tau).exp();
            assert!((d.a[(0, 0)] - e).abs() < TIGHT, "T = {t}");
            assert!((d.b[(0, 0)] - k * (1.0 - e)).abs() < TIGHT * k, "T = {t}");
        }
    }

    #[test]
    fn zoh_maps_poles_as_z_equals_e_to_the_st() {
        let sys = tf(
            &[1.0],
            &poly_from_roots(&[Complex::new(-1.0, 4.0), Complex::new(-1.0, -4.0), Complex::new(-20.0, 0.0)]),
            None,
        );
        let t = 0.02;
        let s_poles = sys.poles().unwrap();
        let want: Vec<Complex> = s_poles.iter().map(|s| (*s * t).exp()).collect();
        assert_same_set(&sys.c2d_zoh(t).unwrap().poles().unwrap(), &want, TIGHT * 10.0);
    }

    #[test]
    fn c2d_rejects_bad_sample_times_and_discrete_models() {
        let sys = tf(&[1.0], &[1.0, 1.0], None);
        for t in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(matches!(sys.c2d_zoh(t), Err(AnalysisError::SampleTime(_))), "{t}");
        }
        assert!(matches!(sys.c2d_zoh(0.1).unwrap().c2d_zoh(0.1), Err(AnalysisError::Timebase(_))));
        // A·T absurd: a clear error, not a hang.
        assert!(matches!(sys.c2d_zoh(1e300), Err(AnalysisError::ExpmNorm { .. })));
    }

    #[test]
    fn discrete_frequency_response_equals_the_transfer_function_at_e_jwt() {
        let (num, den) = ([0.3, -0.1, 0.05], [1.0, -1.2, 0.5, -0.08]);
        let t = 1e-3;
        let sys = scramble(&tf(&num, &den, Some(t)));
        let mut eval = SisoResponse::new(&sys).unwrap();
        for k in 0..50 {
            let w = std::f64::consts::PI / t * (k as f64 + 0.5) / 50.0;
            let z = Complex::from_polar(1.0, w * t);
            let want = poly(&num, z) / poly(&den, z);
            let got = eval.at_frequency(w).unwrap();
            assert!((got - want).norm() < TIGHT * (1.0 + want.norm()), "ω={w}: {got:?} vs {want:?}");
            assert_eq!(sys.freq_response(w).unwrap(), got);
        }
        // At Nyquist z = −1 exactly, so G is exactly real.
        let g = eval.at_frequency(std::f64::consts::PI / t).unwrap();
        assert_eq!(g.im, 0.0);
    }

    #[test]
    fn continuous_frequency_response_equals_the_transfer_function_at_jw() {
        let (num, den) = ([2.0, 1.0, 5.0], [1.0, 3.0, 4.0, 2.0, 0.5]);
        let sys = scramble(&tf(&num, &den, None));
        let mut eval = SisoResponse::new(&sys).unwrap();
        for w in [1e-3, 0.1, 1.0, 2.5, 10.0, 1e3] {
            let s = Complex::new(0.0, w);
            let want = poly(&num, s) / poly(&den, s);
            let got = eval.at_frequency(w).unwrap();
            assert!((got - want).norm() < TIGHT * (1.0 + want.norm()), "ω={w}: {got:?} vs {want:?}");
        }
    }

    #[test]
    fn evaluation_on_a_pole_is_reported_not_infinite() {
        let integ = StateSpace::siso(Matrix::from_rows(&[[0.0]]).unwrap(), &[1.0], &[1.0], 0.0, None).unwrap();
        assert!(matches!(integ.freq_response(0.0), Err(AnalysisError::Singular)));
        assert!(integ.freq_response(f64::NAN).is_err());
    }

    #[test]
    fn zeros_of_strictly_proper_systems_are_the_numerator_roots() {
        let zs = [Complex::new(-2.0, 0.0), Complex::new(0.5, 3.0), Complex::new(0.5, -3.0)];
        let num: Vec<f64> = poly_from_roots(&zs).iter().map(|c| 4.0 * c).collect();
        let den = poly_from_roots(&[
            Complex::new(-1.0, 0.0),
            Complex::new(-3.0, 1.0),
            Complex::new(-3.0, -1.0),
            Complex::new(-0.2, 0.0),
            Complex::new(-7.0, 0.0),
        ]);
        // Relative degree 2, in canonical and scrambled coordinates.
        let sys = tf(&num, &den, None);
        assert_same_set(&sys.zeros().unwrap(), &zs, ZERO_TOL);
        assert_same_set(&scramble(&sys).zeros().unwrap(), &zs, ZERO_TOL);
        // Relative degree 1.
        let zs1 = [Complex::new(-2.0, 0.0), Complex::new(1.0, 0.0), Complex::new(-0.5, 0.5), Complex::new(-0.5, -0.5)];
        let sys1 = scramble(&tf(&poly_from_roots(&zs1), &den, None));
        assert_same_set(&sys1.zeros().unwrap(), &zs1, ZERO_TOL);
        // No finite zeros.
        assert!(scramble(&tf(&[3.0], &den, None)).zeros().unwrap().is_empty());
    }

    #[test]
    fn zeros_do_not_depend_on_the_scaling_of_the_states() {
        // x̃ = S x with S spanning 16 decades: same zeros (balancing undoes it).
        let zs = [Complex::new(-3.0, 0.0), Complex::new(-0.5, 2.0), Complex::new(-0.5, -2.0)];
        let den = poly_from_roots(&[
            Complex::new(-1.0, 0.0),
            Complex::new(-2.0, 5.0),
            Complex::new(-2.0, -5.0),
            Complex::new(-9.0, 0.0),
            Complex::new(-30.0, 0.0),
        ]);
        let sys = scramble(&tf(&poly_from_roots(&zs), &den, None));
        let s: Vec<f64> = (0..5).map(|i| 10f64.powi(4 * i - 8)).collect();
        let mut scaled = sys.clone();
        for i in 0..5 {
            for j in 0..5 {
                scaled.a[(i, j)] = s[i] * sys.a[(i, j)] / s[j];
            }
            scaled.b[(i, 0)] = s[i] * sys.b[(i, 0)];
            scaled.c[(0, i)] = sys.c[(0, i)] / s[i];
        }
        assert_same_set(&scaled.zeros().unwrap(), &zs, ZERO_TOL);
    }

    #[test]
    fn zeros_of_a_biproper_system_use_the_feedthrough() {
        let zs = [Complex::new(-4.0, 0.0), Complex::new(0.3, 0.0)];
        let num: Vec<f64> = poly_from_roots(&zs).iter().map(|c| -2.0 * c).collect();
        let sys = scramble(&tf(&num, &[1.0, 2.0, 5.0], None));
        assert!(sys.d[(0, 0)] != 0.0);
        assert_same_set(&sys.zeros().unwrap(), &zs, ZERO_TOL);
    }

    #[test]
    fn zeros_of_an_identically_zero_system_are_an_error() {
        let sys = StateSpace::siso(
            Matrix::from_rows(&[[-1.0, 0.0], [0.0, -2.0]]).unwrap(),
            &[1.0, 0.0],
            &[0.0, 1.0],
            0.0,
            None,
        )
        .unwrap();
        assert!(matches!(sys.zeros(), Err(AnalysisError::IdenticallyZero)));
    }

    #[test]
    fn series_multiplies_transfer_functions_with_python_control_state_order() {
        let g1 = tf(&[1.0, 2.0], &[1.0, 3.0, 1.0], None);
        let g2 = tf(&[0.5, 1.0], &[1.0, 4.0], None);
        let s = g1.series(&g2).unwrap();
        assert_eq!(s.n_states(), 3);
        assert_eq!(s.a.block(0, 0, 2, 2).unwrap(), g1.a);
        for w in [0.1, 1.0, 7.0] {
            let want = g1.freq_response(w).unwrap() * g2.freq_response(w).unwrap();
            let got = s.freq_response(w).unwrap();
            assert!((got - want).norm() < TIGHT * (1.0 + want.norm()));
        }
        assert!(g1.series(&g2.c2d_zoh(0.1).unwrap()).is_err());
    }

    #[test]
    fn feedback_closes_the_loop_as_l_over_one_plus_l() {
        let l = scramble(&tf(&[2.0, 1.0], &[1.0, 1.0, 0.0, 0.5], None));
        let cl = l.feedback().unwrap();
        for w in [0.05, 0.7, 3.0] {
            let lw = l.freq_response(w).unwrap();
            let want = lw / (lw + 1.0);
            let got = cl.freq_response(w).unwrap();
            assert!((got - want).norm() < TIGHT * (1.0 + want.norm()));
        }
        // Closed-loop poles are the roots of 1 + L: den + num.
        let want = [1.0, 1.0, 2.0, 1.5];
        let roots = tf(&[1.0], &want, None).poles().unwrap();
        assert_same_set(&cl.poles().unwrap(), &roots, ZERO_TOL);
        // D = −1: not well posed.
        let bad = tf(&[-1.0, 0.0], &[1.0, 1.0], None);
        assert!(matches!(bad.feedback(), Err(AnalysisError::IllPosed)));
    }

    #[test]
    fn json_round_trip_rebuilds_the_same_matrices_names_and_timebase() {
        let sys = scramble(&tf(&[0.1, -0.3], &[1.0, -1.5, 0.7], Some(1e-3)))
            .with_names(
                vec![SignalName::new("gap", "mm"), SignalName::new("speed", "mm/s")],
                vec![SignalName::new("voltage", "V")],
                vec![SignalName::new("gap", "mm")],
            )
            .unwrap();
        let text = sys.to_json();
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(v["dt"].as_f64(), Some(1e-3));
        assert_eq!(v["A"].as_array().unwrap().len(), 2);
        assert_eq!(v["C"][0].as_array().unwrap().len(), 2);
        assert_eq!(v["states"][1]["unit"], "mm/s");
        let back = StateSpace::from_json(&text).unwrap();
        assert_eq!(back, sys);
        // Continuous models write dt = 0.
        let cont = tf(&[1.0], &[1.0, 2.0], None);
        let v: serde_json::Value = serde_json::from_str(&cont.to_json()).unwrap();
        assert_eq!(v["dt"].as_f64(), Some(0.0));
        assert_eq!(StateSpace::from_json(&cont.to_json()).unwrap(), cont);
        assert!(StateSpace::from_json("{\"A\": 1}").is_err());
        assert!(StateSpace::from_json("{\"A\": [[1]], \"B\": [[1]], \"C\": [[1]], \"D\": [[0]], \"dt\": -1}").is_err());
    }

    #[test]
    fn constructors_reject_inconsistent_or_non_finite_models() {
        let a = Matrix::identity(2);
        assert!(StateSpace::siso(a.clone(), &[1.0], &[1.0, 0.0], 0.0, None).is_err());
        assert!(StateSpace::siso(a.clone(), &[1.0, f64::NAN], &[1.0, 0.0], 0.0, None).is_err());
        assert!(StateSpace::siso(a.clone(), &[1.0, 0.0], &[1.0, 0.0], 0.0, Some(0.0)).is_err());
        let ok = StateSpace::siso(a, &[1.0, 0.0], &[1.0, 0.0], 0.0, Some(0.1)).unwrap();
        assert!(ok.clone().with_names(vec![], vec![], vec![]).is_err());
        assert_eq!(ok.states[1].name, "x1");
    }
}
