//! Eigenvalues of a general real matrix, on nalgebra.
//!
//! The path LAPACK's `dgeev` (and so numpy's `eigvals`, behind
//! python-control's `poles`) takes, with nalgebra's pieces:
//!
//! 1. **Balancing** ([`nalgebra::linalg::balancing::balance_parlett_reinsch`]):
//!    a diagonal similarity D⁻¹AD with powers of 2 (exact in floating
//!    point) that makes row and column 2-norms comparable (James, Langou &
//!    Lowery 2014, LAPACK ≥ 3.5's `dgebal`); this matters for loops mixing
//!    units (mm, V, A) whose entries span many decades. Its squared norms
//!    would overflow for entries beyond ~1e150 (and nalgebra's loop would
//!    then not end), so such a matrix is first scaled by a power of 2
//!    (exact; the eigenvalues scale back exactly).
//! 2. **Real Schur form** ([`nalgebra::linalg::Schur::try_new`]):
//!    Householder reduction to Hessenberg form and the implicit
//!    double-shift (Francis) QR iteration, deflating on subdiagonal entries
//!    below ε·(|t_mm| + |t_nn|), with at most
//!    [`QR_MAX_ITERATIONS_PER_EIGENVALUE`] · n iterations in all, then an
//!    error ([`AnalysisError::NoConvergence`]) instead of an endless loop
//!    (nalgebra's `complex_eigenvalues()` iterates without a bound and has
//!    no exceptional shifts, so it is not used).
//! 3. **The eigenvalues of T**, block by block: a 1 × 1 block is a real
//!    eigenvalue; a 2 × 2 block [[a, b], [c, d]] gives
//!    (a + d)/2 ± √((a − d)²/4 + bc), nalgebra's formula, as an exact
//!    conjugate pair when the discriminant is negative and as two real
//!    eigenvalues otherwise (nalgebra's own reader takes √(−disc) blindly,
//!    which is NaN when rounding leaves a block with real eigenvalues).

use super::matrix::{Complex, Matrix, MAX_DIM};
use super::AnalysisError;
use nalgebra::linalg::{balancing, Schur};
use nalgebra::DMatrix;

/// The QR iterations allowed per eigenvalue (EISPACK used 30; LAPACK's
/// `dhseqr` allows 30 per eigenvalue of the active block): the total bound
/// is this times n. It exists so that the iteration can never hang.
pub const QR_MAX_ITERATIONS_PER_EIGENVALUE: usize = 60;

/// A matrix whose largest |entry| is outside [2^−500, 2^500] is scaled by a
/// power of 2 before balancing (module docs), far from where balancing's
/// squared 2-norms of up to 64 entries would overflow or underflow.
const PRESCALE_EXPONENT: i32 = 500;

/// Eigenvalues of `a`, with at most `max_iterations_per_eigenvalue` · n QR
/// iterations in all (at least one). Sorted by (re, im).
pub fn eigenvalues(a: &Matrix, max_iterations_per_eigenvalue: usize) -> Result<Vec<Complex>, AnalysisError> {
    if !a.is_square() {
        return Err(AnalysisError::Dimension(format!(
            "eigenvalues need a square matrix, got {}x{}",
            a.rows(),
            a.cols()
        )));
    }
    let mut out = eigenvalues_of(a.as_nalgebra().clone(), max_iterations_per_eigenvalue)?;
    out.sort_by(|x, y| x.re.total_cmp(&y.re).then(x.im.total_cmp(&y.im)));
    Ok(out)
}

/// The spectral radius max |λ| of the row-major n × n matrix `h`: the same
/// operations as [`eigenvalues`] (the same errors), bit for bit. `h` is
/// left unchanged.
pub fn spectral_radius_in_place(h: &mut [f64], n: usize, max_iterations: usize) -> Result<f64, AnalysisError> {
    if h.len() != n * n {
        return Err(AnalysisError::Dimension(format!("spectral radius of {} values as a {n}x{n} matrix", h.len())));
    }
    let lambda = eigenvalues_of(DMatrix::from_row_slice(n, n, h), max_iterations)?;
    Ok(lambda.iter().map(|z| z.norm()).fold(0.0, f64::max))
}

/// The unsorted eigenvalues (module docs, steps 1–3).
fn eigenvalues_of(mut m: DMatrix<f64>, max_iterations_per_eigenvalue: usize) -> Result<Vec<Complex>, AnalysisError> {
    let n = m.nrows();
    if n > MAX_DIM {
        return Err(AnalysisError::TooLarge { rows: n, cols: n, max: MAX_DIM });
    }
    if !m.iter().all(|v| v.is_finite()) {
        return Err(AnalysisError::NonFinite("eigenvalue input".into()));
    }
    if n == 0 {
        return Ok(Vec::new());
    }
    let amax = m.amax();
    let mut unscale = 1.0;
    let k = if amax > 0.0 { amax.log2().floor() as i32 } else { 0 };
    if !(-PRESCALE_EXPONENT..=PRESCALE_EXPONENT).contains(&k) {
        m.iter_mut().for_each(|v| *v *= 2f64.powi(-k));
        unscale = 2f64.powi(k);
    }
    balancing::balance_parlett_reinsch(&mut m);
    let bound = (max_iterations_per_eigenvalue * n).max(1);
    let schur = Schur::try_new(m, f64::EPSILON, bound).ok_or(AnalysisError::NoConvergence { iterations: bound })?;
    let (_, t) = schur.unpack();
    let out: Vec<Complex> = quasi_triangular_eigenvalues(&t).into_iter().map(|z| z * unscale).collect();
    if out.iter().any(|z| !z.is_finite()) {
        return Err(AnalysisError::NonFinite("eigenvalue result".into()));
    }
    Ok(out)
}

/// The eigenvalues of a quasi-upper-triangular T (module docs, step 3), in
/// diagonal order.
fn quasi_triangular_eigenvalues(t: &DMatrix<f64>) -> Vec<Complex> {
    let n = t.nrows();
    let mut out = Vec::with_capacity(n);
    let mut m = 0;
    while m < n {
        if m + 1 < n && t[(m + 1, m)] != 0.0 {
            let (a, b, c, d) = (t[(m, m)], t[(m, m + 1)], t[(m + 1, m)], t[(m + 1, m + 1)]);
            let half_diff = (a - d) * 0.5;
            let disc = b * c + half_diff * half_diff;
            let half_trace = (a + d) * 0.5;
            if disc < 0.0 {
                let s = (-disc).sqrt();
                out.push(Complex::new(half_trace, s));
                out.push(Complex::new(half_trace, -s));
            } else {
                let s = disc.sqrt();
                out.push(Complex::new(half_trace + s, 0.0));
                out.push(Complex::new(half_trace - s, 0.0));
            }
            m += 2;
        } else {
            out.push(Complex::new(t[(m, m)], 0.0));
            m += 1;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    //! What this module adds to nalgebra: balancing first, the prescaling,
    //! the iteration bound, the block reader and the input checks. The
    //! eigenvalues of the loops themselves are tested against closed forms
    //! and python-control in the state-space and margin tests and the
    //! oracle.
    use super::*;

    /// Simple eigenvalues of well-conditioned matrices, relative to ‖A‖.
    const SIMPLE_TOL: f64 = 1e-12;

    /// A deterministic generator for test matrices (splitmix64).
    fn random_matrix(seed: u64, n: usize) -> Matrix {
        let mut s = seed;
        let mut next = || {
            s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = s;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        Matrix::from_vec(n, n, (0..n * n).map(|_| next()).collect()).unwrap()
    }

    fn assert_same_set(got: &[Complex], want: &[Complex], tol: f64) {
        assert_eq!(got.len(), want.len());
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

    #[test]
    fn badly_scaled_matrices_are_balanced_before_iteration() {
        // D A D⁻¹ with D spanning 24 decades has the eigenvalues of A.
        let a = Matrix::from_rows(&[[-1.0, 2.0, 0.0], [0.5, -3.0, 1.0], [0.0, 4.0, -0.5]]).unwrap();
        let d = [1e-12, 1.0, 1e12];
        let mut b = a.clone();
        for i in 0..3 {
            for j in 0..3 {
                b[(i, j)] = d[i] * a[(i, j)] / d[j];
            }
        }
        assert_same_set(&b.eigenvalues().unwrap(), &a.eigenvalues().unwrap(), SIMPLE_TOL);
    }

    #[test]
    fn huge_and_tiny_matrices_are_prescaled_exactly_not_left_to_overflow() {
        // Balancing alone would square entries of 1e200 to ∞ and never end.
        let a = random_matrix(5, 6);
        let base = a.eigenvalues().unwrap();
        for s in [2f64.powi(700), 2f64.powi(-700), 1e200] {
            let got = a.scale(s).eigenvalues().unwrap();
            let want: Vec<Complex> = base.iter().map(|z| z * s).collect();
            for (g, w) in got.iter().zip(&want) {
                assert!((g - w).norm() <= SIMPLE_TOL * s * 8.0, "×{s:e}: {g:?} vs {w:?}");
            }
        }
    }

    #[test]
    fn a_two_by_two_block_with_real_eigenvalues_gives_two_real_ones() {
        // T = [[1, 2], [0.5, 1]]: (a − d)²/4 + bc = 1 > 0, λ = 2 and 0;
        // [[1, −2], [0.5, 1]] has λ = 1 ± j.
        let t = DMatrix::from_row_slice(3, 3, &[1.0, 2.0, 7.0, 0.5, 1.0, 3.0, 0.0, 0.0, -4.0]);
        assert_eq!(
            quasi_triangular_eigenvalues(&t),
            vec![Complex::new(2.0, 0.0), Complex::new(0.0, 0.0), Complex::new(-4.0, 0.0)]
        );
        let t = DMatrix::from_row_slice(2, 2, &[1.0, -2.0, 0.5, 1.0]);
        assert_eq!(quasi_triangular_eigenvalues(&t), vec![Complex::new(1.0, 1.0), Complex::new(1.0, -1.0)]);
    }

    #[test]
    fn conjugate_pairs_are_exact_and_sorted_adjacent() {
        for seed in 0..20 {
            let lam = random_matrix(seed, 7).eigenvalues().unwrap();
            let sum: Complex = lam.iter().sum();
            assert_eq!(sum.im, 0.0, "seed {seed}: {lam:?}");
            for (k, z) in lam.iter().enumerate() {
                if z.im < 0.0 {
                    assert_eq!(lam[k + 1], z.conj(), "seed {seed}");
                }
            }
            assert!(lam.windows(2).all(|w| w[0].re <= w[1].re));
        }
    }

    #[test]
    fn the_iteration_bound_is_respected_and_reported() {
        let a = random_matrix(3, 8);
        assert!(matches!(eigenvalues(&a, 0), Err(AnalysisError::NoConvergence { iterations: 1 })));
        assert!(matches!(eigenvalues(&a, 1), Err(AnalysisError::NoConvergence { iterations: 8 })));
        assert!(eigenvalues(&a, QR_MAX_ITERATIONS_PER_EIGENVALUE).is_ok());
    }

    #[test]
    fn trivial_non_finite_and_non_square_inputs() {
        assert!(Matrix::zeros(0, 0).eigenvalues().unwrap().is_empty());
        assert_eq!(Matrix::from_rows(&[[3.5]]).unwrap().eigenvalues().unwrap(), vec![Complex::new(3.5, 0.0)]);
        assert!(Matrix::zeros(5, 5).eigenvalues().unwrap().iter().all(|z| *z == Complex::ZERO));
        let a = Matrix::from_rows(&[[1.0, f64::NAN], [0.0, 1.0]]).unwrap();
        assert!(matches!(a.eigenvalues(), Err(AnalysisError::NonFinite(_))));
        assert!(Matrix::zeros(2, 3).eigenvalues().is_err());
        let mut h = vec![0.0; 5];
        assert!(spectral_radius_in_place(&mut h, 2, QR_MAX_ITERATIONS_PER_EIGENVALUE).is_err());
    }

    #[test]
    fn the_spectral_radius_is_the_largest_eigenvalue_modulus_bit_for_bit() {
        for seed in 0..10 {
            let a = random_matrix(seed, 9);
            let rho = a.eigenvalues().unwrap().iter().map(|z| z.norm()).fold(0.0, f64::max);
            let mut h = a.to_row_major();
            let fast = spectral_radius_in_place(&mut h, 9, QR_MAX_ITERATIONS_PER_EIGENVALUE).unwrap();
            assert_eq!(fast.to_bits(), rho.to_bits());
            assert_eq!(h, a.to_row_major(), "left unchanged");
        }
    }
}
