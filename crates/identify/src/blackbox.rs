//! Black-box SISO models of given orders, discrete time.
//!
//! ```text
//! ARX(na, nb, nk):  y(k) + a₁ y(k−1) + … + a_na y(k−na) = b₁ u(k−nk) + … + b_nb u(k−nk−nb+1) + e(k)
//! OE(nb, nf, nk):   y(k) = B(q)/F(q) u(k) + e(k)
//!                   ŷ(k) = −f₁ ŷ(k−1) − … − f_nf ŷ(k−nf) + b₁ u(k−nk) + … + b_nb u(k−nk−nb+1)
//! ```
//!
//! ARX with the prediction criterion is the linear least-squares regression
//! on past y and u (its one-step predictor; the noise model 1/A); with the
//! simulation criterion the ARX polynomials are fitted as an output-error
//! model (ŷ fed back instead of y). An OE model's predictor is its
//! simulation (noise model 1), so both criteria are the same for it. Fits
//! run on the signals normalized by their standard deviations (the
//! coefficients and their errors are scaled back); the first
//! max(na, nf, nk + nb − 1) samples are the initial conditions (ŷ = y there).

use serde::{Deserialize, Serialize};

use crate::fit::Criterion;

/// A black-box structure.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", tag = "kind")]
pub enum BlackBox {
    /// ARX(na, nb, nk).
    Arx {
        /// Order of A.
        na: usize,
        /// Order of B.
        nb: usize,
        /// Input delay (samples).
        nk: usize,
    },
    /// OE(nb, nf, nk).
    Oe {
        /// Order of B.
        nb: usize,
        /// Order of F.
        nf: usize,
        /// Input delay (samples).
        nk: usize,
    },
}

/// The largest order accepted (a bound on the work an input controls).
pub const MAX_ORDER: usize = 50;

impl BlackBox {
    /// Parses `arx:2,2,1` or `oe:2,2,1` (orders na/nf, nb, nk as MATLAB's
    /// `arx(data, [na nb nk])`, `oe(data, [nb nf nk])`).
    pub fn parse(s: &str) -> Result<Self, crate::IdentifyError> {
        let bad = || {
            crate::IdentifyError::Option(format!("--orders: `{s}` is not arx:NA,NB,NK or oe:NB,NF,NK (e.g. arx:2,2,1)"))
        };
        let (kind, rest) = s.split_once(':').ok_or_else(bad)?;
        let n: Vec<usize> =
            rest.split(',').map(|v| v.trim().parse::<usize>()).collect::<Result<_, _>>().map_err(|_| bad())?;
        if n.len() != 3 || n.iter().any(|v| *v > MAX_ORDER) {
            return Err(bad());
        }
        let m = match kind {
            "arx" => BlackBox::Arx { na: n[0], nb: n[1], nk: n[2] },
            "oe" => BlackBox::Oe { nb: n[0], nf: n[1], nk: n[2] },
            _ => return Err(bad()),
        };
        if m.nb() == 0 {
            return Err(crate::IdentifyError::Option(format!("--orders: `{s}`: nb must be at least 1")));
        }
        Ok(m)
    }

    fn nb(&self) -> usize {
        match *self {
            BlackBox::Arx { nb, .. } | BlackBox::Oe { nb, .. } => nb,
        }
    }

    /// (order of the denominator, nb, nk).
    pub fn orders(&self) -> (usize, usize, usize) {
        match *self {
            BlackBox::Arx { na, nb, nk } => (na, nb, nk),
            BlackBox::Oe { nb, nf, nk } => (nf, nb, nk),
        }
    }

    /// The parameter names: a₁… (or f₁…) then b₁….
    pub fn names(&self) -> Vec<String> {
        let (nd, nb, _) = self.orders();
        let d = if matches!(self, BlackBox::Arx { .. }) { "a" } else { "f" };
        (1..=nd).map(|i| format!("{d}{i}")).chain((1..=nb).map(|j| format!("b{j}"))).collect()
    }

    /// The first sample with a full regressor.
    pub fn start(&self) -> usize {
        let (nd, nb, nk) = self.orders();
        nd.max(nk + nb - 1).max(1)
    }

    /// The name in reports: `ARX(2,2,1)`.
    pub fn label(&self) -> String {
        match *self {
            BlackBox::Arx { na, nb, nk } => format!("ARX({na},{nb},{nk})"),
            BlackBox::Oe { nb, nf, nk } => format!("OE({nb},{nf},{nk})"),
        }
    }

    /// Whether the criterion's predictor feeds back the measured y.
    pub fn uses_measured_y(&self, c: Criterion) -> bool {
        matches!(self, BlackBox::Arx { .. }) && c == Criterion::Prediction
    }
}

/// ŷ over the record for coefficients `p` (denominator, then numerator):
/// the one-step predictor (`measured` true) or the simulation. `None` if
/// the simulation leaves the finite numbers.
pub fn predict(m: &BlackBox, p: &[f64], u: &[f64], y: &[f64], measured: bool) -> Option<Vec<f64>> {
    let (nd, nb, nk) = m.orders();
    let (den, num) = p.split_at(nd);
    let n = y.len();
    let start = m.start().min(n);
    let mut yh = y[..start].to_vec();
    yh.reserve(n - start);
    let bound = 1e12 * y.iter().fold(1.0f64, |a, v| a.max(v.abs()));
    for k in start..n {
        let mut acc = 0.0;
        for i in 1..=nd {
            let past = if measured { y[k - i] } else { yh[k - i] };
            acc -= den[i - 1] * past;
        }
        for j in 1..=nb {
            let idx = k as i64 - nk as i64 - j as i64 + 1;
            if idx >= 0 {
                acc += num[j - 1] * u[idx as usize];
            }
        }
        if acc.is_nan() || acc.abs() > bound {
            return None;
        }
        yh.push(acc);
    }
    Some(yh)
}

/// The linear least-squares ARX estimate (denominator, numerator) by QR,
/// the start for an OE or ARX-simulation fit.
pub fn arx_least_squares(nd: usize, nb: usize, nk: usize, u: &[f64], y: &[f64]) -> Option<Vec<f64>> {
    let m = BlackBox::Arx { na: nd, nb, nk };
    let start = m.start();
    let n = y.len();
    if n <= start + nd + nb {
        return None;
    }
    let rows = n - start;
    let phi = nalgebra::DMatrix::from_fn(rows, nd + nb, |r, c| {
        let k = start + r;
        if c < nd {
            -y[k - c - 1]
        } else {
            let j = c - nd + 1;
            let idx = k as i64 - nk as i64 - j as i64 + 1;
            if idx >= 0 {
                u[idx as usize]
            } else {
                0.0
            }
        }
    });
    let rhs = nalgebra::DVector::from_column_slice(&y[start..]);
    let svd = phi.svd(true, true);
    let sol = svd.solve(&rhs, 1e-12).ok()?;
    Some(sol.as_slice().to_vec())
}

/// Whether the polynomial 1 + d₁ z⁻¹ + … has all roots inside the unit circle.
pub fn is_stable(den: &[f64]) -> bool {
    if den.is_empty() {
        return true;
    }
    let n = den.len();
    // Companion matrix of z^n + d₁ z^{n−1} + … + d_n.
    let c = nalgebra::DMatrix::from_fn(n, n, |r, col| {
        if r == 0 {
            -den[col]
        } else if r == col + 1 {
            1.0
        } else {
            0.0
        }
    });
    c.complex_eigenvalues().iter().all(|z| z.norm() < 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn orders_parse_and_bad_ones_are_refused() {
        assert_eq!(BlackBox::parse("arx:2,2,1").unwrap(), BlackBox::Arx { na: 2, nb: 2, nk: 1 });
        assert_eq!(BlackBox::parse("oe:1,2,0").unwrap(), BlackBox::Oe { nb: 1, nf: 2, nk: 0 });
        for s in ["arx:2,2", "bj:1,1,1", "arx:2,0,1", "arx:99,1,1", "arx"] {
            assert!(BlackBox::parse(s).is_err(), "{s}");
        }
        assert_eq!(BlackBox::parse("arx:2,2,1").unwrap().names(), vec!["a1", "a2", "b1", "b2"]);
    }

    #[test]
    fn least_squares_recovers_a_noise_free_arx_system_exactly() {
        // y(k) = 1.5 y(k−1) − 0.7 y(k−2) + 1.0 u(k−1) + 0.5 u(k−2).
        let n = 300;
        let u: Vec<f64> = (0..n).map(|k| if (k * 7919) % 13 < 6 { 1.0 } else { -1.0 }).collect();
        let mut y = vec![0.0; n];
        for k in 2..n {
            y[k] = 1.5 * y[k - 1] - 0.7 * y[k - 2] + u[k - 1] + 0.5 * u[k - 2];
        }
        let p = arx_least_squares(2, 2, 1, &u, &y).unwrap();
        let want = [-1.5, 0.7, 1.0, 0.5];
        for (a, b) in p.iter().zip(want) {
            assert!((a - b).abs() < 1e-9, "{p:?}");
        }
        // Its simulation reproduces y, its prediction too.
        let m = BlackBox::Arx { na: 2, nb: 2, nk: 1 };
        let sim = predict(&m, &p, &u, &y, false).unwrap();
        assert!(sim.iter().zip(&y).all(|(a, b)| (a - b).abs() < 1e-6));
        assert!(is_stable(&p[..2]) && !is_stable(&[-2.5, 1.2]));
    }
}
