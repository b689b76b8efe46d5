//! # neuroctl-analysis
//!
//! Control-engineering analysis of sampled (and continuous) linear loops:
//! linear time-invariant models, ZOH discretization, poles and zeros,
//! margins, Bode and Nyquist data, step-response characteristics and the
//! linear models a loop exports. It knows nothing of the maglev or the X-Y
//! table: each system builds its own loops and hands them here.
//!
//! What python-control or MATLAB give a control engineer, for the
//! linearized loops of both papers (paper B's maglev PID loop, paper A's
//! X-Y axis sliding-mode loop): poles and zeros, closed-loop stability and
//! spectral radius, gain / phase / delay margins with their crossovers, the
//! sensitivity peak, the least-damped mode, Bode and Nyquist data, and an
//! export of the linear models. Generic; the loops themselves are built
//! elsewhere. The dense linear algebra is nalgebra's, the complex numbers
//! num-complex's (below).
//!
//! - [`matrix`]: [`Matrix`] (a shape-checked newtype over
//!   `nalgebra::DMatrix<f64>`), [`Complex`] (`num_complex::Complex64`), LU
//!   solves and `expm` (balancing, then nalgebra's Padé scaling and
//!   squaring), eigenvalues (via [`eig`]: balancing, then nalgebra's real
//!   Schur form with a bounded Francis double-shift QR iteration).
//! - [`statespace`]: [`StateSpace`] with ZOH discretization, series,
//!   feedback, poles, zeros, frequency response, JSON export.
//!
//! # Why nalgebra (and not faer)
//!
//! One linear-algebra crate serves this crate and system identification
//! (its Levenberg–Marquardt fits): the `levenberg-marquardt` crate, the
//! project's choice for least squares, is written on nalgebra's matrix and
//! vector types (version 0.15 on nalgebra 0.34, the version used here), so
//! with nalgebra both share one matrix type and one dependency, while faer
//! would mean conversions at every call or two linear-algebra crates.
//! nalgebra has every piece these loops need — dense products, LU with
//! partial pivoting, Householder Hessenberg reduction, the real Schur form
//! with an iteration bound (`Schur::try_new`), Parlett–Reinsch balancing
//! and the Padé matrix exponential — and returns num-complex's
//! `Complex<f64>` for complex eigenvalues. faer's own documentation puts
//! its focus on medium to large dense matrices and names nalgebra as the
//! better fit for low-dimensional ones; these loops have at most 12 states
//! (the limit is [`MAX_DIM`] = 64). What nalgebra does not have is written
//! here and is specific to state-space models: the balancing of [A B; C D]
//! by rows against columns (SLICOT `TB01ID`), the zeros by orthogonal
//! deflation, and the O(n²) frequency-response evaluation on the
//! Hessenberg form (SLICOT `TB05AD`).
//! - [`margins`]: [`analyze_loop`], [`bode`], [`nyquist`].
//!
//! # Conventions and equations
//!
//! **Loop.** L is the SISO open loop, closed by unity *negative* feedback,
//! u = r − y: the closed loop is T = L/(1 + L), the sensitivity
//! S = 1/(1 + L), and the characteristic equation is 1 + L = 0. With
//! L = (A, B, C, D) the closed loop is A_cl = A − B(1 + D)⁻¹C
//! ([`StateSpace::feedback`]); its eigenvalues are the closed-loop poles,
//! which alone decide stability (margins are computed from the frequency
//! response whether or not the open loop is stable).
//!
//! **Frequency response.** Continuous: L(jω). Discrete with sample period
//! T: L(e^{jωT}) for 0 ≤ ω ≤ π/T (the Nyquist frequency, where z = −1 is
//! used exactly, so L is exactly real there). Frequencies are reported in
//! Hz (f = ω/2π).
//!
//! **Gain margin.** A phase crossover ω_pc ≥ 0 is where L crosses the
//! negative real axis: Im L = 0, Re L < 0 (including ω = 0 when L(0) < 0,
//! and, for discrete loops, the Nyquist frequency when L(−1) < 0). There
//! GM = 1/|L(jω_pc)|, GM_dB = 20·log10 GM. Of several, the one reported is
//! the closest to 1 in ratio, min |ln GM| (so a *lower* gain margin,
//! GM_dB < 0, is reported for a loop that goes unstable when the gain is
//! reduced).
//!
//! **Phase margin.** A gain crossover ω_gc > 0 is where |L| = 1; there
//! PM = (arg L mod 360°) − 180°, in [−180°, 180°). Of several, the one with
//! the smallest |PM| is reported.
//!
//! **Delay margin.** A delay τ multiplies L by e^{−jωτ}; the smallest
//! τ ≥ 0 that makes L(jω)e^{−jωτ} = −1 at some ω is
//! DM = min over gain crossovers of ((PM_i mod 360°)·π/180)/ω_gc,i — for a
//! positive PM simply PM/ω_gc. It can occur at a different crossover than
//! the reported PM. For discrete loops DM is given in seconds and in
//! sample periods (DM/T). It is a margin only when the closed loop is
//! stable.
//!
//! **Sensitivity peak.** M_s = max_ω |1/(1 + L)| = 1/min_ω |1 + L|, the
//! inverse of the shortest distance from the Nyquist curve to −1;
//! M_s ≤ 2 (6 dB) is the usual robustness target. GM ≥ M_s/(M_s − 1) and
//! PM ≥ 2·asin(1/(2M_s)) follow.
//!
//! **Modes.** A discrete pole z maps to s = ln(z)/T. A mode's natural
//! frequency is ω_n = |s| and its damping ratio ζ = −Re s/|s| (as
//! python-control's `damp`). The spectral radius is max |z| (stable iff
//! < 1); for continuous loops the spectral abscissa max Re s (stable iff
//! < 0) is reported instead, and for discrete loops also ln(ρ)/T.
//!
//! **ZOH discretization.** With the input held over each period,
//! x(k+1) = A_d x(k) + B_d u(k), where
//! exp([[A, B], [0, 0]]·T) = [[A_d, B_d], [0, I]] (one matrix exponential;
//! exact for piecewise-constant inputs); C and D are unchanged, and each
//! pole maps as z = e^{sT}.
//!
//! # Agreement with python-control
//!
//! The conventions above follow python-control 0.10.2
//! (`control/margins.py`, `stability_margins`): `gm` absolute, chosen by
//! min |log gm| over phase crossovers with ω ≥ 0 (DC included, via
//! `epsw = 0`); `pm = remainder(angle(L, deg), 360) − 180`, chosen by
//! min |pm| over gain crossovers with ω > 0; `sm` = min |1 + L|
//! (= 1/M_s); `inf` margin and `nan` frequency when there is no crossover
//! (here `None`, and `null` in JSON). Known differences, for the comparisons
//! to come:
//!
//! - python-control has no delay margin (neither in `stability_margins`
//!   nor `margin`); the definition here is MATLAB `allmargin`'s, which gives
//!   it in seconds for continuous systems and in sample periods for
//!   discrete ones (both are reported).
//! - For discrete loops python-control's polynomial method keeps unit-circle
//!   roots with arg z in [0, π) (`_z_filter`), so a phase crossover exactly
//!   at the Nyquist frequency (e.g. K·T/(z − 1)) may be missed there; it is
//!   reported here.
//! - python-control's continuous `sm` considers interior local minima of
//!   |1 + L| only, and its discrete `sm` is a local minimization; M_s here
//!   is the maximum over the whole sweep including its ends. They agree
//!   whenever the peak is an interior maximum (any loop with a crossover).
//! - python-control finds crossovers as polynomial roots (or falls back to
//!   interpolated frequency data when it fears inaccuracy); here they are
//!   sign changes on a dense grid refined to 1e-12, which cannot miss a
//!   crossover the grid brackets and is free of polynomial conditioning.
//!   On the 8-state sampled maglev PID loop (poles clustered near z = 1)
//!   python-control's default method returned gain crossovers that a direct
//!   state-space sweep does not have, and no fallback warning; with
//!   `method='frd'` it agrees with this module (GM and `sm` to ~1e-9
//!   relative, PM to ~1e-7°). Compare discrete loops against
//!   `method='frd'` (which fails on continuous systems in 0.10.2) or a
//!   direct state-space sweep. For continuous loops whose phase only tends
//!   to −180° (e.g. K/(s(s + 1))) the polynomial method can report a
//!   spurious far-away phase crossover with GM ~1e15; here GM is infinite.
//! - A phase crossover with |L| < [`margins::NEGLIGIBLE_LOOP_GAIN`]
//!   (GM > 200 dB) is dropped as round-off around a zero of L on the
//!   boundary (e.g. a Tustin filter's zero at z = −1).
//!
//! `dt` in the JSON export follows python-control's timebase rule: 0 for
//! continuous, T > 0 for discrete (see [`StateSpace::to_json`]).

#![deny(missing_docs)]

pub mod eig;
pub mod linear;
pub mod margins;
pub mod matrix;
pub mod statespace;
pub mod step_info;

pub use margins::{
    analyze_loop, analyze_loop_with, bode, nyquist, AnalysisOptions, BodeData, DelayMargin, GainCrossover,
    LoopAnalysis, Mode, NyquistData, PhaseCrossover, SensitivityPeak,
};
pub use matrix::{Complex, Matrix, MAX_DIM};
pub use statespace::{SignalName, SisoResponse, StateSpace};

/// Why an analysis could not be done. Every variant prints as one line.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AnalysisError {
    /// Shapes that do not fit together.
    #[error("dimension mismatch: {0}")]
    Dimension(String),
    /// A matrix above [`MAX_DIM`].
    #[error("{rows}x{cols} matrix is above the supported size {max}x{max}")]
    TooLarge {
        /// Rows.
        rows: usize,
        /// Columns.
        cols: usize,
        /// [`MAX_DIM`].
        max: usize,
    },
    /// A NaN or infinity where a finite number is needed.
    #[error("{0} contains a non-finite value")]
    NonFinite(String),
    /// `expm` input norm above [`matrix::EXPM_MAX_NORM`].
    #[error("matrix exponential: norm {norm:e} is above the supported {max:e} (check units and the sample time)")]
    ExpmNorm {
        /// ‖A‖∞.
        norm: f64,
        /// The bound.
        max: f64,
    },
    /// `expm` result overflowed.
    #[error("matrix exponential overflowed (eigenvalue real part too large for the sample time)")]
    ExpmOverflow,
    /// A singular linear system (or evaluation exactly on a pole).
    #[error("singular matrix (or evaluation exactly at a pole)")]
    Singular,
    /// The QR iteration hit its bound.
    #[error("eigenvalue iteration did not converge within {iterations} iterations")]
    NoConvergence {
        /// The bound on QR iterations (in all) that was reached.
        iterations: usize,
    },
    /// A sample period that is not positive and finite.
    #[error("sample time must be positive and finite, got {0} s")]
    SampleTime(f64),
    /// Continuous vs discrete mismatch.
    #[error("timebase: {0}")]
    Timebase(String),
    /// A SISO-only operation on a MIMO model.
    #[error("{what} needs a SISO model, got {inputs} inputs and {outputs} outputs")]
    NotSiso {
        /// The operation.
        what: String,
        /// m.
        inputs: usize,
        /// p.
        outputs: usize,
    },
    /// 1 + D = 0: the loop has no solution.
    #[error("feedback loop is not well posed (1 + D = 0)")]
    IllPosed,
    /// The transfer function is zero at every frequency.
    #[error("transfer function is identically zero (no zeros, no crossovers)")]
    IdenticallyZero,
    /// Bad JSON model text.
    #[error("state-space JSON: {0}")]
    Json(String),
    /// A sweep size out of range.
    #[error("{n} frequency points is outside {min}..={max}")]
    Points {
        /// Requested.
        n: usize,
        /// Minimum.
        min: usize,
        /// Maximum.
        max: usize,
    },
}
