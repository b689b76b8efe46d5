//! Dense real matrices and complex scalars, on nalgebra and num-complex.
//!
//! [`Matrix`] is a thin newtype over [`nalgebra::DMatrix<f64>`] that keeps
//! the shape-checked, `Result`-returning interface the loops of both
//! systems are written against (`from_rows`, `mul`, `set_block`, `expm`, …):
//! every operation validates its shapes (and, for the numerical algorithms,
//! size and finiteness) and returns an [`AnalysisError`] instead of
//! panicking as nalgebra's operators do on a mismatch. The storage and the
//! algorithms are nalgebra's: products, LU solves ([`nalgebra::linalg::LU`]),
//! the matrix exponential ([`nalgebra::Matrix::exp`]) and the eigenvalues
//! (balancing and the real Schur form, see [`crate::eig`]).
//! [`Matrix::as_nalgebra`] and `From` give the nalgebra matrix itself.
//!
//! [`Complex`] is num-complex's `Complex<f64>` (the type nalgebra's
//! `complex_eigenvalues` returns), so `|z|` is [`Complex::norm`].
//!
//! **Matrix exponential.** e^A = D e^{D⁻¹AD} D⁻¹: the matrix is first
//! balanced by nalgebra's `balance_parlett_reinsch` (D a diagonal of powers
//! of 2, so both similarities are exact; Higham, *Functions of Matrices*,
//! 2008, Algorithm 10.20, step 0), then nalgebra's `exp`, the
//! scaling-and-squaring algorithm of Higham (*SIAM J. Matrix Anal. Appl.*
//! 26(4), 2005; Al-Mohy & Higham 2009 for the ℓ bound) that SciPy's `expm`
//! (behind python-control's `c2d`) also implements: a Padé degree
//! m ∈ {3, 5, 7, 9, 13} and a number of squarings chosen from ‖Aᵏ‖^{1/k}
//! estimates so that the backward error is below the unit roundoff. That
//! bound is normwise; the balancing is what keeps the small entries of a
//! ZOH model accurate to themselves when its rows carry different units.
//! Measured on the maglev plant's ZOH (`neuroctl linearize
//! maglev-positioning --at gap_mm=G --set sim.computation_delay_s=0`,
//! `plant_discrete` against a 50-digit `mpmath.expm` of the `plant`'s
//! `[[A, B], [0, 0]]·T`, G = 1, 2, 3, 4, 4.45, 5, 6, 7 mm): the gap entry
//! of Γ, ~4.5e-7 of the largest entry, was off by up to 8.1e-13 relative
//! with nalgebra's `exp` alone (at 1–4.45 mm), and is off by at most
//! 4.9e-16 with the balancing; every entry is within 5.1e-15 of itself,
//! and within 1.8e-16 of the largest. (The Padé (6, 6) code this replaced:
//! 1.0e-15, 1.0e-14 and 1.7e-15.) Inputs whose ‖A‖∞ is above
//! [`EXPM_MAX_NORM`] (which bounds the number of squarings) or not finite
//! are rejected before any work, and a result that overflows is an error.
//!
//! **Products.** When the left factor has at most 5 rows or 5 columns, or
//! the right factor at most 5 columns, nalgebra multiplies column by
//! column, accumulating over the inner index in order; [`Matrix::mul`]
//! then writes every zero as +0 — exactly the values of a product
//! accumulated from +0 (which callers that form a product by hand, e.g.
//! the maglev design's allocation-free loop, rely on). Larger products (and
//! those inside nalgebra's `exp` of a matrix above 5 × 5, e.g. the ZOH of
//! a model with 6 or more states and inputs) go to the `matrixmultiply`
//! kernels, whose choice (with or without fused multiply-add) is made at
//! run time from the CPU: their last bits may differ between machines
//! (never between runs or thread counts on one machine).

use super::eig;
use super::AnalysisError;
use nalgebra::linalg::balancing;
use nalgebra::DMatrix;
use std::ops::{Index, IndexMut};

/// A complex number `re + j·im` (num-complex's `Complex<f64>`).
pub type Complex = num_complex::Complex64;

/// The largest dimension (rows or columns) the numerical algorithms accept.
pub const MAX_DIM: usize = 64;

/// The largest ‖A‖∞ [`Matrix::expm`] accepts: 1e8 means at most ~27
/// squarings. A sampled loop's `A·T` is many orders of magnitude below;
/// anything above is a unit or sample-time mistake, not a model.
pub const EXPM_MAX_NORM: f64 = 1e8;

/// A dense real matrix (nalgebra's column-major `DMatrix<f64>`).
#[derive(Debug, Clone, PartialEq)]
pub struct Matrix(DMatrix<f64>);

impl From<DMatrix<f64>> for Matrix {
    fn from(m: DMatrix<f64>) -> Self {
        Self(m)
    }
}

impl From<Matrix> for DMatrix<f64> {
    fn from(m: Matrix) -> Self {
        m.0
    }
}

impl AsRef<DMatrix<f64>> for Matrix {
    fn as_ref(&self) -> &DMatrix<f64> {
        &self.0
    }
}

impl Matrix {
    /// The `rows × cols` zero matrix.
    pub fn zeros(rows: usize, cols: usize) -> Self {
        Self(DMatrix::zeros(rows, cols))
    }

    /// The `n × n` identity.
    pub fn identity(n: usize) -> Self {
        Self(DMatrix::identity(n, n))
    }

    /// A matrix from row-major data; `data.len()` must be `rows · cols`
    /// and both dimensions at most [`MAX_DIM`].
    pub fn from_vec(rows: usize, cols: usize, data: Vec<f64>) -> Result<Self, AnalysisError> {
        if rows > MAX_DIM || cols > MAX_DIM {
            return Err(AnalysisError::TooLarge { rows, cols, max: MAX_DIM });
        }
        if data.len() != rows * cols {
            return Err(AnalysisError::Dimension(format!(
                "{rows}x{cols} matrix needs {} values, got {}",
                rows * cols,
                data.len()
            )));
        }
        Ok(Self(DMatrix::from_row_slice(rows, cols, &data)))
    }

    /// A matrix from its rows, which must all have the same length.
    pub fn from_rows<R: AsRef<[f64]>>(rows: &[R]) -> Result<Self, AnalysisError> {
        let cols = rows.first().map_or(0, |r| r.as_ref().len());
        let mut data = Vec::with_capacity(rows.len() * cols);
        for (i, r) in rows.iter().enumerate() {
            let r = r.as_ref();
            if r.len() != cols {
                return Err(AnalysisError::Dimension(format!("row {i} has {} values, row 0 has {cols}", r.len())));
            }
            data.extend_from_slice(r);
        }
        Self::from_vec(rows.len(), cols, data)
    }

    /// A column vector.
    pub fn column(values: &[f64]) -> Result<Self, AnalysisError> {
        Self::from_vec(values.len(), 1, values.to_vec())
    }

    /// A row vector.
    pub fn row_vector(values: &[f64]) -> Result<Self, AnalysisError> {
        Self::from_vec(1, values.len(), values.to_vec())
    }

    /// The nalgebra matrix.
    pub fn as_nalgebra(&self) -> &DMatrix<f64> {
        &self.0
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.0.nrows()
    }

    /// Number of columns.
    pub fn cols(&self) -> usize {
        self.0.ncols()
    }

    /// Square.
    pub fn is_square(&self) -> bool {
        self.0.is_square()
    }

    /// The entries in row-major order.
    pub fn to_row_major(&self) -> Vec<f64> {
        self.0.transpose().as_slice().to_vec()
    }

    /// The rows as vectors (for serialization).
    pub fn to_rows(&self) -> Vec<Vec<f64>> {
        self.0.row_iter().map(|r| r.iter().copied().collect()).collect()
    }

    /// All entries finite.
    pub fn is_finite(&self) -> bool {
        self.0.iter().all(|v| v.is_finite())
    }

    /// The transpose.
    pub fn transpose(&self) -> Matrix {
        Self(self.0.transpose())
    }

    /// `self · o` (module docs: zeros are +0).
    pub fn mul(&self, o: &Matrix) -> Result<Matrix, AnalysisError> {
        if self.cols() != o.rows() {
            return Err(AnalysisError::Dimension(format!(
                "cannot multiply {}x{} by {}x{}",
                self.rows(),
                self.cols(),
                o.rows(),
                o.cols()
            )));
        }
        // `v + 0.0` is v for every v but −0, which becomes +0.
        Ok(Self((&self.0 * &o.0).map(|v| v + 0.0)))
    }

    /// `self + o`.
    pub fn add(&self, o: &Matrix) -> Result<Matrix, AnalysisError> {
        self.check_same_shape(o, "add")?;
        Ok(Self(&self.0 + &o.0))
    }

    /// `self − o`.
    pub fn sub(&self, o: &Matrix) -> Result<Matrix, AnalysisError> {
        self.check_same_shape(o, "subtract")?;
        Ok(Self(&self.0 - &o.0))
    }

    fn check_same_shape(&self, o: &Matrix, verb: &str) -> Result<(), AnalysisError> {
        if self.0.shape() == o.0.shape() {
            Ok(())
        } else {
            Err(AnalysisError::Dimension(format!(
                "cannot {verb} {}x{} and {}x{}",
                self.rows(),
                self.cols(),
                o.rows(),
                o.cols()
            )))
        }
    }

    /// `k · self`.
    pub fn scale(&self, k: f64) -> Matrix {
        Self(self.0.map(|v| v * k))
    }

    /// ‖·‖∞, the largest absolute row sum.
    pub fn norm_inf(&self) -> f64 {
        self.0.row_iter().map(|r| r.iter().map(|v| v.abs()).sum::<f64>()).fold(0.0, f64::max)
    }

    /// The block of `nr × nc` entries starting at `(r0, c0)`.
    pub fn block(&self, r0: usize, c0: usize, nr: usize, nc: usize) -> Result<Matrix, AnalysisError> {
        if r0 + nr > self.rows() || c0 + nc > self.cols() {
            return Err(AnalysisError::Dimension(format!(
                "block {nr}x{nc} at ({r0}, {c0}) is outside a {}x{} matrix",
                self.rows(),
                self.cols()
            )));
        }
        Ok(Self(self.0.view((r0, c0), (nr, nc)).clone_owned()))
    }

    /// Copies `src` into `self` with its top-left corner at `(r0, c0)`.
    pub fn set_block(&mut self, r0: usize, c0: usize, src: &Matrix) -> Result<(), AnalysisError> {
        if r0 + src.rows() > self.rows() || c0 + src.cols() > self.cols() {
            return Err(AnalysisError::Dimension(format!(
                "block {}x{} at ({r0}, {c0}) is outside a {}x{} matrix",
                src.rows(),
                src.cols(),
                self.rows(),
                self.cols()
            )));
        }
        self.0.view_mut((r0, c0), src.0.shape()).copy_from(&src.0);
        Ok(())
    }

    fn check_square(&self, what: &str) -> Result<usize, AnalysisError> {
        if !self.is_square() {
            return Err(AnalysisError::Dimension(format!(
                "{what} needs a square matrix, got {}x{}",
                self.rows(),
                self.cols()
            )));
        }
        if self.rows() > MAX_DIM {
            return Err(AnalysisError::TooLarge { rows: self.rows(), cols: self.cols(), max: MAX_DIM });
        }
        if !self.is_finite() {
            return Err(AnalysisError::NonFinite(what.into()));
        }
        Ok(self.rows())
    }

    /// Solves `self · X = rhs` by LU with partial pivoting (nalgebra's
    /// `LU`). Errors on a singular matrix (an exactly zero pivot) or a
    /// solution that is not finite.
    pub fn solve(&self, rhs: &Matrix) -> Result<Matrix, AnalysisError> {
        let n = self.check_square("solve")?;
        if rhs.rows() != n {
            return Err(AnalysisError::Dimension(format!(
                "solve: {n}x{n} system with a {}-row right side",
                rhs.rows()
            )));
        }
        if !rhs.is_finite() {
            return Err(AnalysisError::NonFinite("solve right side".into()));
        }
        match self.0.clone().lu().solve(&rhs.0) {
            Some(x) if x.iter().all(|v| v.is_finite()) => Ok(Self(x)),
            _ => Err(AnalysisError::Singular),
        }
    }

    /// The matrix exponential e^A (module docs: balancing, then nalgebra's
    /// Padé scaling and squaring). Errors on a non-square, oversized or non-finite input, on
    /// ‖A‖∞ > [`EXPM_MAX_NORM`], and if the result overflows.
    pub fn expm(&self) -> Result<Matrix, AnalysisError> {
        let n = self.check_square("matrix exponential")?;
        let norm = self.norm_inf();
        if norm > EXPM_MAX_NORM {
            return Err(AnalysisError::ExpmNorm { norm, max: EXPM_MAX_NORM });
        }
        if n == 0 {
            return Ok(Matrix::zeros(0, 0));
        }
        let mut a = self.0.clone();
        let d = balancing::balance_parlett_reinsch(&mut a);
        let mut e = a.exp();
        balancing::unbalance(&mut e, &d);
        if e.iter().all(|v| v.is_finite()) {
            Ok(Self(e))
        } else {
            Err(AnalysisError::ExpmOverflow)
        }
    }

    /// The eigenvalues of a general real square matrix ([`crate::eig`]:
    /// balancing, then nalgebra's real Schur form, at most
    /// [`eig::QR_MAX_ITERATIONS_PER_EIGENVALUE`] QR iterations per
    /// eigenvalue). Sorted by real part, then imaginary part (conjugate
    /// pairs are adjacent, negative imaginary part first).
    pub fn eigenvalues(&self) -> Result<Vec<Complex>, AnalysisError> {
        eig::eigenvalues(self, eig::QR_MAX_ITERATIONS_PER_EIGENVALUE)
    }
}

impl Index<(usize, usize)> for Matrix {
    type Output = f64;
    fn index(&self, ij: (usize, usize)) -> &f64 {
        &self.0[ij]
    }
}

impl IndexMut<(usize, usize)> for Matrix {
    fn index_mut(&mut self, ij: (usize, usize)) -> &mut f64 {
        &mut self.0[ij]
    }
}

#[cfg(test)]
mod tests {
    //! The wrapper's own behaviour: shapes and errors, and which
    //! nalgebra result it hands back. The numerics themselves are
    //! nalgebra's (and tested there); what the loops need of them is
    //! tested through the state-space and margin tests.
    use super::*;

    /// A 3×3 well-conditioned solve, relative.
    const SOLVE_TOL: f64 = 1e-13;
    /// e^A of unit-norm inputs against closed forms, relative.
    const EXPM_TOL: f64 = 1e-13;

    #[test]
    fn constructors_are_row_major_and_reject_bad_shapes_and_oversized_matrices() {
        assert!(Matrix::from_rows(&[vec![1.0, 2.0], vec![3.0]]).is_err());
        assert!(Matrix::from_vec(2, 2, vec![1.0; 3]).is_err());
        assert!(matches!(
            Matrix::from_vec(MAX_DIM + 1, 1, vec![0.0; MAX_DIM + 1]),
            Err(AnalysisError::TooLarge { .. })
        ));
        let m = Matrix::from_rows(&[[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]).unwrap();
        assert_eq!((m.rows(), m.cols(), m[(0, 1)], m[(1, 2)]), (2, 3, 2.0, 6.0));
        assert_eq!(m.to_row_major(), vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        assert_eq!(m.to_rows(), vec![vec![1.0, 2.0, 3.0], vec![4.0, 5.0, 6.0]]);
        assert_eq!(m.transpose()[(2, 1)], 6.0);
        assert!(m.mul(&m).is_err() && m.add(&m.transpose()).is_err() && m.sub(&m.transpose()).is_err());
        let p = m.mul(&m.transpose()).unwrap();
        assert_eq!(p.to_row_major(), vec![14.0, 32.0, 32.0, 77.0]);
        assert_eq!(m.norm_inf(), 15.0);
    }

    #[test]
    fn blocks_copy_in_and_out_and_refuse_to_leave_the_matrix() {
        let mut m = Matrix::zeros(3, 4);
        let b = Matrix::from_rows(&[[1.0, 2.0], [3.0, 4.0]]).unwrap();
        m.set_block(1, 2, &b).unwrap();
        assert_eq!(m.to_rows(), vec![vec![0.0; 4], vec![0.0, 0.0, 1.0, 2.0], vec![0.0, 0.0, 3.0, 4.0]]);
        assert_eq!(m.block(1, 2, 2, 2).unwrap(), b);
        assert!(m.set_block(2, 2, &b).is_err() && m.block(0, 3, 1, 2).is_err());
    }

    #[test]
    fn products_write_zeros_as_plus_zero() {
        // (−1)·0 = −0 and 0·(−3) = −0 alone; a product accumulated from +0
        // gives +0 (module docs).
        let p = Matrix::column(&[-1.0, 0.0]).unwrap().mul(&Matrix::row_vector(&[0.0, -3.0]).unwrap()).unwrap();
        assert!(p.to_row_major().iter().all(|v| v.to_bits() != (-0.0f64).to_bits()), "{p:?}");
        assert_eq!(p[(0, 1)], 3.0);
    }

    #[test]
    fn lu_solve_recovers_a_known_solution_and_rejects_singular_systems() {
        let a = Matrix::from_rows(&[[1e-3, 2.0, 0.0], [3.0, -1.0, 4.0], [0.5, 0.25, -2.0]]).unwrap();
        let x = Matrix::column(&[1.0, -2.0, 0.5]).unwrap();
        let got = a.solve(&a.mul(&x).unwrap()).unwrap();
        for i in 0..3 {
            assert!((got[(i, 0)] - x[(i, 0)]).abs() < SOLVE_TOL * (1.0 + x[(i, 0)].abs()));
        }
        let sing = Matrix::from_rows(&[[1.0, 2.0], [2.0, 4.0]]).unwrap();
        assert!(matches!(sing.solve(&Matrix::column(&[1.0, 1.0]).unwrap()), Err(AnalysisError::Singular)));
        assert!(a.solve(&Matrix::column(&[1.0, 1.0]).unwrap()).is_err());
    }

    #[test]
    fn expm_of_a_skew_generator_is_the_rotation_and_of_a_scalar_its_exponential() {
        for theta in [0.1, 1.0, 3.0, 25.0] {
            let e = Matrix::from_rows(&[[0.0, -theta], [theta, 0.0]]).unwrap().expm().unwrap();
            let want = [theta.cos(), -theta.sin(), theta.sin(), theta.cos()];
            for (g, w) in e.to_row_major().iter().zip(want) {
                assert!((g - w).abs() < EXPM_TOL * theta.max(1.0), "θ = {theta}: {g} vs {w}");
            }
        }
        for a in [-30.0, 0.0, 0.7, 40.0] {
            let e = Matrix::from_rows(&[[a]]).unwrap().expm().unwrap()[(0, 0)];
            assert!((e - f64::exp(a)).abs() <= EXPM_TOL * f64::exp(a), "e^{a}: {e}");
        }
        assert_eq!(Matrix::zeros(0, 0).expm().unwrap().rows(), 0);
    }

    #[test]
    fn expm_keeps_the_small_entries_of_a_badly_scaled_zoh_accurate_to_themselves() {
        // [[A, B], [0, 0]]·T of the maglev plant at 4 mm (x = [Y (m), Ẏ (m/s),
        // I (A)], T = 1 ms): row 0 is ~1e-3 of rows 1–2, and e^M[0][3] (the
        // gap's response to a held input, Γ[0]) is ~5e-7 of the largest
        // entry. Reference: the Taylor series Σ M^k/k! (80 terms), whose row 0
        // sums with little cancellation (measured against a 50-digit
        // mpmath.expm: 5e-16 for [0][3], 1.2e-15 for [0][2]). Without the
        // balancing, nalgebra's exp alone was off by 2.6e-13 on [0][3].
        const SMALL_ENTRY_TOL: f64 = 1e-14;
        let m = Matrix::from_rows(&[
            [0.0, 0.001, 0.0, -0.0],
            [4.905000002608517, 0.0, -0.005424942396636823, -0.0],
            [0.0, 0.0, -6.283185308072112, -6.911503838879324],
            [0.0, 0.0, 0.0, 0.0],
        ])
        .unwrap();
        let (mut sum, mut term) = (Matrix::identity(4), Matrix::identity(4));
        for k in 1..80 {
            term = term.mul(&m).unwrap().scale(1.0 / k as f64);
            sum = sum.add(&term).unwrap();
        }
        let e = m.expm().unwrap();
        for j in 0..4 {
            let (got, want) = (e[(0, j)], sum[(0, j)]);
            assert!((got - want).abs() <= SMALL_ENTRY_TOL * want.abs(), "[0][{j}]: {got:e} vs {want:e}");
        }
    }

    #[test]
    fn expm_rejects_non_finite_huge_and_overflowing_inputs_promptly() {
        for bad in [f64::INFINITY, f64::NAN, f64::NEG_INFINITY] {
            let m = Matrix::from_rows(&[[1.0, bad], [0.0, 1.0]]).unwrap();
            assert!(matches!(m.expm(), Err(AnalysisError::NonFinite(_))), "{bad}");
        }
        let huge = Matrix::from_rows(&[[1e300, 0.0], [0.0, -1e300]]).unwrap();
        assert!(matches!(huge.expm(), Err(AnalysisError::ExpmNorm { .. })));
        // Within the norm bound but e^800 overflows: an error, not inf.
        for big in [Matrix::from_rows(&[[800.0]]).unwrap(), Matrix::from_rows(&[[800.0, 1.0], [0.0, 1.0]]).unwrap()] {
            assert!(matches!(big.expm(), Err(AnalysisError::ExpmOverflow)));
        }
        assert!(Matrix::zeros(2, 3).expm().is_err());
    }
}
