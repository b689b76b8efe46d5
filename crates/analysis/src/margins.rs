//! Classical loop analysis of a SISO open loop L (negative feedback).
//!
//! [`analyze_loop`] computes, from the model of L alone: open-loop poles
//! and zeros, closed-loop poles (roots of 1 + L), stability, spectral
//! radius, gain / phase / delay margins with all crossovers, the
//! sensitivity peak and the least-damped closed-loop mode. [`bode`] and
//! [`nyquist`] return plain vectors for figures drawn elsewhere. The
//! equations and the python-control conventions followed are in the
//! [module docs of `analysis`](super).
//!
//! # Frequency grid
//!
//! The sweep covers [ω_lo, ω_hi] on a log grid of `n_points` points plus,
//! for every open-loop pole and zero and every closed-loop pole with
//! s-plane natural frequency ω_n inside the range, the point ω_n and — for
//! damping ratios below [`LIGHT_DAMPING`] — seven points across the
//! resonance, ω_d·(1 + kζ), k ∈ {0, ±½, ±1, ±2}, so that lightly damped
//! peaks and notches are never stepped over. ω_lo is [`FEATURE_DECADES`]
//! below the slowest feature; ω_hi is [`FEATURE_DECADES`] above the
//! fastest (continuous) or the Nyquist frequency π/T exactly (discrete,
//! evaluated at z = −1). Crossovers found as sign changes between grid
//! points are refined by the Illinois (modified regula falsi) method in
//! ln ω to [`CROSSOVER_REL_TOL`]; the sensitivity peak by golden-section
//! search to the same tolerance. Crossovers outside the range, or two
//! crossovers inside one grid interval away from any pole or zero, are not
//! seen (the grid makes the latter need features the model does not have).

// Dense loops read best with explicit indices.
#![allow(clippy::needless_range_loop)]

use super::matrix::Complex;
use super::statespace::{SisoResponse, StateSpace};
use super::AnalysisError;
use serde::Serialize;
use serde::Serializer;
use std::f64::consts::PI;

/// Default number of log-spaced sweep points (before the feature points).
pub const DEFAULT_POINTS: usize = 400;
/// Fewest sweep points accepted.
pub const MIN_POINTS: usize = 16;
/// Most sweep points accepted.
pub const MAX_POINTS: usize = 100_000;
/// Relative frequency tolerance of refined crossovers and of the
/// sensitivity peak (absolute in ln ω).
pub const CROSSOVER_REL_TOL: f64 = 1e-12;
/// Iteration cap of each refinement (Illinois converges superlinearly; the
/// cap only guarantees termination).
pub const MAX_REFINE_ITERATIONS: usize = 200;
/// Decades of margin beyond the slowest and fastest pole/zero.
pub const FEATURE_DECADES: f64 = 2.0;
/// Widest sweep, in decades (the low end is raised to respect it).
pub const MAX_DECADES: f64 = 12.0;
/// Features with |ζ| below this get extra points across their resonance.
pub const LIGHT_DAMPING: f64 = 0.3;
/// A phase crossover where |L| is below this (GM above 200 dB) is not
/// reported: it is round-off around a zero of L on the boundary (e.g. the
/// z = −1 zero of a Tustin filter, where L(−1) ≈ ±1e-17), not a crossing.
pub const NEGLIGIBLE_LOOP_GAIN: f64 = 1e-10;

/// Complex numbers in JSON as `{"re": …, "im": …}` (num-complex's own serde
/// form would be a pair `[re, im]`).
mod complex_json {
    use super::{Complex, Serializer};
    use serde::Serialize;

    #[derive(Serialize)]
    struct ReIm {
        re: f64,
        im: f64,
    }

    pub fn one<S: Serializer>(z: &Complex, s: S) -> Result<S::Ok, S::Error> {
        ReIm { re: z.re, im: z.im }.serialize(s)
    }

    pub fn many<S: Serializer>(v: &[Complex], s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(v.iter().map(|z| ReIm { re: z.re, im: z.im }))
    }
}

/// Options of [`analyze_loop_with`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnalysisOptions {
    /// Log-spaced sweep points, in [[`MIN_POINTS`], [`MAX_POINTS`]].
    pub n_points: usize,
}

impl Default for AnalysisOptions {
    /// [`DEFAULT_POINTS`] points.
    fn default() -> Self {
        Self { n_points: DEFAULT_POINTS }
    }
}

/// A phase crossover: L(jω) on the negative real axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PhaseCrossover {
    /// Frequency (Hz); 0 for a crossover at DC.
    pub frequency_hz: f64,
    /// Gain margin 1/|L| (absolute, python-control's `gm`).
    pub gain_margin: f64,
    /// 20·log10 of the gain margin (dB); negative when the loop gain may
    /// only be *reduced* by that much (conditionally stable loops,
    /// unstable open loops).
    pub gain_margin_db: f64,
    /// L at the crossover.
    #[serde(serialize_with = "complex_json::one")]
    pub response: Complex,
}

/// A gain crossover: |L(jω)| = 1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GainCrossover {
    /// Frequency (Hz).
    pub frequency_hz: f64,
    /// Phase margin (arg L mod 360°) − 180°, in [−180°, 180°) (deg).
    pub phase_margin_deg: f64,
    /// The smallest added delay τ ≥ 0 that moves this point onto −1:
    /// ((PM mod 360°) in rad) / ω (s).
    pub delay_margin_s: f64,
    /// L at the crossover.
    #[serde(serialize_with = "complex_json::one")]
    pub response: Complex,
}

/// The delay margin: the smallest extra loop delay that puts a closed-loop
/// pole on the stability boundary.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DelayMargin {
    /// Delay (s).
    pub delay_s: f64,
    /// The same in sample periods (discrete loops only; MATLAB
    /// `allmargin`'s unit for discrete systems).
    pub delay_samples: Option<f64>,
    /// The gain crossover at which it occurs (Hz).
    pub frequency_hz: f64,
}

/// The peak of the sensitivity |S| = |1/(1 + L)|.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SensitivityPeak {
    /// M_s = max |S| (∞, written `null` in JSON, if 1 + L vanishes on the
    /// boundary).
    pub ms: f64,
    /// 20·log10 M_s (dB).
    pub ms_db: f64,
    /// min |1 + L| = 1/M_s, python-control's stability margin `sm`.
    pub stability_margin: f64,
    /// Where the peak is (Hz).
    pub frequency_hz: f64,
}

/// One closed-loop mode, in the s-plane.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Mode {
    /// The pole s (rad/s); for discrete loops s = ln(z)/T.
    #[serde(serialize_with = "complex_json::one")]
    pub pole_s: Complex,
    /// ω_n / 2π = |s| / 2π (Hz).
    pub natural_frequency_hz: f64,
    /// |Im s| / 2π (Hz).
    pub damped_frequency_hz: f64,
    /// ζ = −Re s / |s| (0 for s = 0; negative when growing).
    pub damping_ratio: f64,
}

/// Everything [`analyze_loop`] finds. In JSON ([`LoopAnalysis::to_json`])
/// an absent margin (`None`) is `null` and means **infinite**: no phase
/// crossover (infinite gain margin) or no gain crossover (infinite phase and
/// delay margin); python-control returns `inf` for the margin and `nan` for
/// its frequency in the same cases. Non-finite numbers are `null` too.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LoopAnalysis {
    /// Sample period (s), `None` for a continuous loop.
    pub dt_s: Option<f64>,
    /// Poles of L (s or z).
    #[serde(serialize_with = "complex_json::many")]
    pub open_loop_poles: Vec<Complex>,
    /// Zeros of L (s or z).
    #[serde(serialize_with = "complex_json::many")]
    pub open_loop_zeros: Vec<Complex>,
    /// Closed-loop poles, roots of 1 + L (s or z).
    #[serde(serialize_with = "complex_json::many")]
    pub closed_loop_poles: Vec<Complex>,
    /// The closed-loop poles in the s-plane, s = ln(z)/T (identical to
    /// `closed_loop_poles` for continuous loops; z = 0 gives Re s = −∞).
    #[serde(serialize_with = "complex_json::many")]
    pub closed_loop_poles_s: Vec<Complex>,
    /// Discrete: spectral radius < 1. Continuous: spectral abscissa < 0.
    pub stable: bool,
    /// max |z| of the closed loop (discrete loops only).
    pub spectral_radius: Option<f64>,
    /// max Re s of the closed loop (1/s); ln(ρ)/T for discrete loops.
    pub spectral_abscissa_per_s: f64,
    /// The reported gain margin: the phase crossover whose margin is
    /// closest to 1 in ratio (min |ln gm|, python-control's rule); `None`:
    /// infinite.
    pub gain_margin: Option<PhaseCrossover>,
    /// The reported phase margin: the gain crossover with the smallest
    /// |PM| (python-control's rule); `None`: infinite.
    pub phase_margin: Option<GainCrossover>,
    /// The smallest delay margin over all gain crossovers; `None`:
    /// infinite. A margin only when the loop is `stable`.
    pub delay_margin: Option<DelayMargin>,
    /// The sensitivity peak over the sweep.
    pub sensitivity_peak: SensitivityPeak,
    /// The closed-loop mode with the smallest damping ratio (poles at
    /// z = 0 excluded: infinitely damped).
    pub least_damped_mode: Option<Mode>,
    /// All phase crossovers, by frequency (python-control `returnall`).
    pub phase_crossovers: Vec<PhaseCrossover>,
    /// All gain crossovers, by frequency.
    pub gain_crossovers: Vec<GainCrossover>,
    /// The swept range [low, high] (Hz).
    pub frequency_range_hz: [f64; 2],
}

impl LoopAnalysis {
    /// The gain margin in dB, +∞ if there is no phase crossover.
    pub fn gain_margin_db(&self) -> f64 {
        self.gain_margin.map_or(f64::INFINITY, |g| g.gain_margin_db)
    }

    /// The phase margin in degrees, +∞ if there is no gain crossover.
    pub fn phase_margin_deg(&self) -> f64 {
        self.phase_margin.map_or(f64::INFINITY, |g| g.phase_margin_deg)
    }

    /// The delay margin in seconds, +∞ if there is no gain crossover.
    pub fn delay_margin_s(&self) -> f64 {
        self.delay_margin.map_or(f64::INFINITY, |d| d.delay_s)
    }

    /// Pretty-printed JSON (see the type docs for `null`).
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }
}

/// Bode data: frequency (Hz), |L| (dB), arg L (deg, unwrapped: the first
/// point is the principal value in (−180°, 180°], each next point differs
/// from the previous by less than 180°).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BodeData {
    /// Frequencies (Hz), increasing.
    pub frequency_hz: Vec<f64>,
    /// 20·log10 |L| (dB); NaN where ω hits a pole exactly.
    pub magnitude_db: Vec<f64>,
    /// Unwrapped phase (deg); NaN where ω hits a pole exactly.
    pub phase_deg: Vec<f64>,
}

/// Nyquist data for ω ≥ 0 (the ω < 0 branch is the mirror image Re, −Im).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NyquistData {
    /// Frequencies (Hz), increasing.
    pub frequency_hz: Vec<f64>,
    /// Re L; NaN where ω hits a pole exactly.
    pub re: Vec<f64>,
    /// Im L; NaN where ω hits a pole exactly.
    pub im: Vec<f64>,
}

/// [`analyze_loop_with`] with [`AnalysisOptions::default`].
///
/// ```
/// use neuroctl_analysis::{analyze_loop, Matrix, StateSpace};
/// // A sampled integrator loop L(z) = K T / (z − 1).
/// let (k, t) = (10.0, 0.01);
/// let l = StateSpace::siso(Matrix::from_rows(&[[1.0]]).unwrap(), &[1.0], &[k * t], 0.0, Some(t)).unwrap();
/// let a = analyze_loop(&l).unwrap();
/// // Phase margin 90° − asin(KT/2), gain margin 2/(KT) at the Nyquist frequency.
/// let pm = 90.0 - (k * t / 2.0f64).asin().to_degrees();
/// assert!((a.phase_margin_deg() - pm).abs() < 1e-9);
/// let gm = a.gain_margin.unwrap();
/// assert!((gm.gain_margin - 2.0 / (k * t)).abs() < 1e-9);
/// assert!((gm.frequency_hz - 0.5 / t).abs() < 1e-9);
/// assert!(a.stable && (a.spectral_radius.unwrap() - (1.0 - k * t)).abs() < 1e-12);
/// ```
pub fn analyze_loop(l: &StateSpace) -> Result<LoopAnalysis, AnalysisError> {
    analyze_loop_with(l, &AnalysisOptions::default())
}

/// The loop analysis of the SISO open loop `l` (module docs). Errors if
/// `l` is not SISO, is identically zero, makes an ill-posed loop
/// (1 + D = 0), or if an eigenvalue computation fails.
pub fn analyze_loop_with(l: &StateSpace, opts: &AnalysisOptions) -> Result<LoopAnalysis, AnalysisError> {
    check_points(opts.n_points)?;
    let dt = l.dt_s;
    let ol_poles = l.poles()?;
    let ol_zeros = l.zeros()?;
    let cl_poles = l.feedback()?.poles()?;
    let to_s = |z: &Complex| match dt {
        None => *z,
        Some(t) => z.ln() / t,
    };
    let cl_s: Vec<Complex> = cl_poles.iter().map(to_s).collect();
    let features: Vec<Complex> = ol_poles.iter().chain(&ol_zeros).map(to_s).chain(cl_s.iter().copied()).collect();
    let (lo, hi) = frequency_range(dt, &features);
    let grid = frequency_grid(lo, hi, opts.n_points, &features);

    let mut ev = SisoResponse::new(l)?;
    let vals: Vec<Option<Complex>> = grid.iter().map(|&w| ev.at_frequency(w)).collect();
    let phase_crossovers = phase_crossovers(&mut ev, &grid, &vals);
    let gain_crossovers = gain_crossovers(&mut ev, &grid, &vals);
    let sensitivity_peak = sensitivity_peak(&mut ev, &grid, &vals);

    let gain_margin = phase_crossovers
        .iter()
        .copied()
        .filter(|p| p.gain_margin.is_finite() && p.gain_margin > 0.0)
        .fold(None, |best: Option<PhaseCrossover>, p| match best {
            Some(b) if b.gain_margin.ln().abs() <= p.gain_margin.ln().abs() => Some(b),
            _ => Some(p),
        });
    let phase_margin = gain_crossovers.iter().copied().fold(None, |best: Option<GainCrossover>, g| match best {
        Some(b) if b.phase_margin_deg.abs() <= g.phase_margin_deg.abs() => Some(b),
        _ => Some(g),
    });
    let delay_margin = gain_crossovers
        .iter()
        .fold(None, |best: Option<&GainCrossover>, g| match best {
            Some(b) if b.delay_margin_s <= g.delay_margin_s => Some(b),
            _ => Some(g),
        })
        .map(|g| DelayMargin {
            delay_s: g.delay_margin_s,
            delay_samples: dt.map(|t| g.delay_margin_s / t),
            frequency_hz: g.frequency_hz,
        });

    let (spectral_radius, spectral_abscissa_per_s, stable) = match dt {
        Some(t) => {
            let rho = cl_poles.iter().map(|z| z.norm()).fold(0.0, f64::max);
            (Some(rho), rho.ln() / t, rho < 1.0)
        }
        None => {
            let a = cl_poles.iter().map(|s| s.re).fold(f64::NEG_INFINITY, f64::max);
            (None, a, a < 0.0)
        }
    };
    let least_damped_mode = cl_s
        .iter()
        .filter(|s| s.is_finite())
        .map(|&s| {
            let wn = s.norm();
            let zeta = if wn == 0.0 { 0.0 } else { -s.re / wn };
            Mode {
                pole_s: s,
                natural_frequency_hz: wn / (2.0 * PI),
                damped_frequency_hz: s.im.abs() / (2.0 * PI),
                damping_ratio: zeta,
            }
        })
        .fold(None, |best: Option<Mode>, m| match best {
            Some(b) if b.damping_ratio < m.damping_ratio => Some(b),
            Some(b) if b.damping_ratio == m.damping_ratio && b.pole_s.im >= 0.0 => Some(b),
            _ => Some(m),
        });

    Ok(LoopAnalysis {
        dt_s: dt,
        open_loop_poles: ol_poles,
        open_loop_zeros: ol_zeros,
        closed_loop_poles: cl_poles,
        closed_loop_poles_s: cl_s,
        stable,
        spectral_radius,
        spectral_abscissa_per_s,
        gain_margin,
        phase_margin,
        delay_margin,
        sensitivity_peak,
        least_damped_mode,
        phase_crossovers,
        gain_crossovers,
        frequency_range_hz: [lo / (2.0 * PI), hi / (2.0 * PI)],
    })
}

/// Bode data of the SISO loop `l` on `n_points` log-spaced frequencies over
/// the analysis range (module docs).
pub fn bode(l: &StateSpace, n_points: usize) -> Result<BodeData, AnalysisError> {
    let (grid, vals) = plot_sweep(l, n_points)?;
    let mut phase = Vec::with_capacity(vals.len());
    let mut last: Option<(f64, f64)> = None; // (raw, unwrapped)
    for v in &vals {
        match v {
            Some(g) => {
                let raw = g.arg().to_degrees();
                let un = match last {
                    None => raw,
                    Some((p, u)) => u + wrap_deg(raw - p),
                };
                last = Some((raw, un));
                phase.push(un);
            }
            None => phase.push(f64::NAN),
        }
    }
    Ok(BodeData {
        frequency_hz: grid.iter().map(|w| w / (2.0 * PI)).collect(),
        magnitude_db: vals.iter().map(|v| v.map_or(f64::NAN, |g| 20.0 * g.norm().log10())).collect(),
        phase_deg: phase,
    })
}

/// Nyquist data of the SISO loop `l` on `n_points` log-spaced frequencies
/// over the analysis range (module docs).
pub fn nyquist(l: &StateSpace, n_points: usize) -> Result<NyquistData, AnalysisError> {
    let (grid, vals) = plot_sweep(l, n_points)?;
    Ok(NyquistData {
        frequency_hz: grid.iter().map(|w| w / (2.0 * PI)).collect(),
        re: vals.iter().map(|v| v.map_or(f64::NAN, |g| g.re)).collect(),
        im: vals.iter().map(|v| v.map_or(f64::NAN, |g| g.im)).collect(),
    })
}

/// The analysis frequency range (rad/s) for a loop with these s-plane
/// features (module docs).
pub fn frequency_range(dt_s: Option<f64>, features_s: &[Complex]) -> (f64, f64) {
    let scale = 10f64.powf(FEATURE_DECADES);
    let mags = || features_s.iter().map(|s| s.norm()).filter(|m| m.is_finite() && *m > 0.0);
    let min = mags().fold(f64::INFINITY, f64::min);
    let max = mags().fold(0.0, f64::max);
    let widest = 10f64.powf(MAX_DECADES);
    match dt_s {
        Some(t) => {
            let nyq = PI / t;
            let lo = if min.is_finite() { (min.min(nyq) / scale).min(nyq / 1e3) } else { nyq / 1e4 };
            (lo.max(nyq / widest), nyq)
        }
        None => {
            let (lo, hi) = if min.is_finite() { (min / scale, max * scale) } else { (1e-2, 1e2) };
            (lo.max(hi / widest), hi)
        }
    }
}

/// `n_points` log-spaced frequencies in [lo, hi] plus the feature points
/// (module docs), sorted, without duplicates.
pub fn frequency_grid(lo: f64, hi: f64, n_points: usize, features_s: &[Complex]) -> Vec<f64> {
    const OFFSETS: [f64; 7] = [-2.0, -1.0, -0.5, 0.0, 0.5, 1.0, 2.0];
    let mut g = Vec::with_capacity(n_points + features_s.len() * (OFFSETS.len() + 1));
    let (llo, lhi) = (lo.ln(), hi.ln());
    let n = n_points.max(2);
    for k in 0..n {
        g.push((llo + (lhi - llo) * k as f64 / (n - 1) as f64).exp());
    }
    g[0] = lo;
    g[n - 1] = hi;
    let inside = |w: f64| w > lo && w < hi;
    for s in features_s.iter().filter(|s| s.is_finite()) {
        let wn = s.norm();
        if inside(wn) {
            g.push(wn);
        }
        let zeta = if wn > 0.0 { (-s.re / wn).abs() } else { 1.0 };
        let wd = s.im.abs();
        if zeta < LIGHT_DAMPING && wd > 0.0 {
            g.extend(OFFSETS.iter().map(|k| wd * (1.0 + k * zeta)).filter(|&w| inside(w)));
        }
    }
    g.sort_by(f64::total_cmp);
    g.dedup();
    g
}

fn check_points(n: usize) -> Result<(), AnalysisError> {
    if (MIN_POINTS..=MAX_POINTS).contains(&n) {
        Ok(())
    } else {
        Err(AnalysisError::Points { n, min: MIN_POINTS, max: MAX_POINTS })
    }
}

fn plot_sweep(l: &StateSpace, n_points: usize) -> Result<(Vec<f64>, Vec<Option<Complex>>), AnalysisError> {
    check_points(n_points)?;
    let dt = l.dt_s;
    let to_s = |z: &Complex| match dt {
        None => *z,
        Some(t) => z.ln() / t,
    };
    let features: Vec<Complex> =
        l.poles()?.iter().chain(&l.zeros()?).chain(&l.feedback()?.poles()?).map(to_s).collect();
    let (lo, hi) = frequency_range(dt, &features);
    let grid = frequency_grid(lo, hi, n_points, &[]);
    let mut ev = SisoResponse::new(l)?;
    let vals = grid.iter().map(|&w| ev.at_frequency(w)).collect();
    Ok((grid, vals))
}

/// An angle difference in degrees, wrapped into (−180, 180].
fn wrap_deg(d: f64) -> f64 {
    let r = (d + 180.0).rem_euclid(360.0) - 180.0;
    if r == -180.0 {
        180.0
    } else {
        r
    }
}

/// (arg L mod 360°) − 180°, in [−180°, 180°) — python-control's
/// `np.remainder(np.angle(L, deg=True), 360) - 180`.
pub fn phase_margin_deg(l: Complex) -> f64 {
    let mut r = l.arg().to_degrees().rem_euclid(360.0);
    if r >= 360.0 {
        r -= 360.0;
    }
    r - 180.0
}

/// Root of `f(L(e^u))` between `u = a` and `u = b` (ln ω), with
/// `fa · fb < 0`, by the Illinois method. `None` if L is undefined on the
/// way (a pole exactly on the boundary).
fn refine(
    ev: &mut SisoResponse,
    f: impl Fn(Complex) -> f64,
    (mut a, mut fa): (f64, f64),
    (mut b, mut fb): (f64, f64),
) -> Option<(f64, Complex)> {
    let mut lb = ev.at_frequency(b.exp())?;
    for _ in 0..MAX_REFINE_ITERATIONS {
        if (b - a).abs() <= CROSSOVER_REL_TOL {
            break;
        }
        let mut c = b - fb * (b - a) / (fb - fa);
        if !c.is_finite() || (c - a) * (c - b) > 0.0 {
            c = 0.5 * (a + b);
        }
        let lc = ev.at_frequency(c.exp())?;
        let fc = f(lc);
        if !fc.is_finite() {
            return None;
        }
        if fc == 0.0 {
            return Some((c, lc));
        }
        if fc * fb < 0.0 {
            a = b;
            fa = fb;
        } else {
            fa *= 0.5;
        }
        b = c;
        fb = fc;
        lb = lc;
    }
    Some((b, lb))
}

fn phase_crossing(l: Complex) -> f64 {
    l.im / l.norm()
}

fn gain_crossing(l: Complex) -> f64 {
    l.norm().ln()
}

fn phase_crossover(omega: f64, l: Complex) -> PhaseCrossover {
    let gm = 1.0 / l.norm();
    PhaseCrossover { frequency_hz: omega / (2.0 * PI), gain_margin: gm, gain_margin_db: 20.0 * gm.log10(), response: l }
}

/// Sign changes of `f` between grid points (refined) and exact zeros at
/// grid points, in increasing frequency.
fn crossings(
    ev: &mut SisoResponse,
    grid: &[f64],
    vals: &[Option<Complex>],
    f: impl Fn(Complex) -> f64 + Copy,
    mut found: impl FnMut(f64, Complex),
) {
    for k in 0..grid.len() {
        let Some(lk) = vals[k] else { continue };
        let fk = f(lk);
        if fk == 0.0 {
            found(grid[k], lk);
            continue;
        }
        if k + 1 == grid.len() {
            break;
        }
        let Some(ln) = vals[k + 1] else { continue };
        let fnext = f(ln);
        if fk.is_finite() && fnext.is_finite() && fk * fnext < 0.0 {
            if let Some((u, l)) = refine(ev, f, (grid[k].ln(), fk), (grid[k + 1].ln(), fnext)) {
                found(u.exp(), l);
            }
        }
    }
}

fn phase_crossovers(ev: &mut SisoResponse, grid: &[f64], vals: &[Option<Complex>]) -> Vec<PhaseCrossover> {
    let mut out = Vec::new();
    // ω = 0 (s = 0 or z = 1): L(0) is real for a real model.
    let genuine = |l: Complex| l.re < 0.0 && l.norm() > NEGLIGIBLE_LOOP_GAIN;
    if let Some(l0) = ev.at_frequency(0.0) {
        if genuine(l0) {
            out.push(phase_crossover(0.0, l0));
        }
    }
    crossings(ev, grid, vals, phase_crossing, |w, l| {
        if genuine(l) {
            out.push(phase_crossover(w, l));
        }
    });
    out
}

fn gain_crossovers(ev: &mut SisoResponse, grid: &[f64], vals: &[Option<Complex>]) -> Vec<GainCrossover> {
    let mut out = Vec::new();
    crossings(ev, grid, vals, gain_crossing, |w, l| {
        let pm = phase_margin_deg(l);
        out.push(GainCrossover {
            frequency_hz: w / (2.0 * PI),
            phase_margin_deg: pm,
            delay_margin_s: pm.rem_euclid(360.0).to_radians() / w,
            response: l,
        });
    });
    out
}

fn sensitivity_peak(ev: &mut SisoResponse, grid: &[f64], vals: &[Option<Complex>]) -> SensitivityPeak {
    let dist = |l: Complex| (l + 1.0).norm();
    let mut best = (f64::INFINITY, grid[0]);
    let mut best_k = 0;
    for (k, v) in vals.iter().enumerate() {
        if let Some(l) = v {
            let d = dist(*l);
            if d < best.0 {
                best = (d, grid[k]);
                best_k = k;
            }
        }
    }
    if best_k > 0 && best_k + 1 < grid.len() && best.0 > 0.0 {
        // Golden-section search on ln ω over the neighbouring interval.
        let g = (5f64.sqrt() - 1.0) / 2.0;
        let (mut a, mut b) = (grid[best_k - 1].ln(), grid[best_k + 1].ln());
        let mut eval = |u: f64| ev.at_frequency(u.exp()).map_or(f64::INFINITY, dist);
        let mut c = b - g * (b - a);
        let mut d = a + g * (b - a);
        let (mut fc, mut fd) = (eval(c), eval(d));
        for _ in 0..MAX_REFINE_ITERATIONS {
            if (b - a).abs() <= CROSSOVER_REL_TOL {
                break;
            }
            if fc < fd {
                b = d;
                d = c;
                fd = fc;
                c = b - g * (b - a);
                fc = eval(c);
            } else {
                a = c;
                c = d;
                fc = fd;
                d = a + g * (b - a);
                fd = eval(d);
            }
        }
        let (u, f) = if fc < fd { (c, fc) } else { (d, fd) };
        if f < best.0 {
            best = (f, u.exp());
        }
    }
    let ms = 1.0 / best.0;
    SensitivityPeak { ms, ms_db: 20.0 * ms.log10(), stability_margin: best.0, frequency_hz: best.1 / (2.0 * PI) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Matrix;

    /// Closed-form margins vs refined crossovers: the refinement stops at
    /// 1e-12 relative in ω, so margins agree to ~1e-10.
    const MARGIN_TOL: f64 = 1e-9;
    /// Padé [6/6] of e^{−x} has phase error < 1e-9 rad for x ≤ 0.5.
    const PADE_PHASE_TOL_DEG: f64 = 1e-6;
    /// Closed-loop poles vs polynomial roots.
    const POLE_TOL: f64 = 1e-10;
    /// Re-evaluating the same response, or short closed-form arithmetic.
    const EVAL_TOL: f64 = 1e-12;
    /// Frequencies that are exact by construction (grid ends, π/T).
    const EXACT_TOL: f64 = 1e-15;
    /// |1 + L(p)| at a computed closed-loop pole p, relative to 1 + |L(p)|
    /// (eigenvalue error times |L'(p)|).
    const RESIDUAL_TOL: f64 = 1e-8;
    /// Where a flat maximum is: a relative error δ in M_s allows √δ in ω.
    const FLAT_PEAK_FREQ_TOL: f64 = 1e-5;
    /// A ZOH-sampled loop's mode vs the continuous one: shifts by O(ω_n T)
    /// (here ω_n T = 3e-3).
    const SAMPLING_SHIFT_TOL: f64 = 1e-2;
    /// The Bode phase at the sweep ends, two decades beyond the poles,
    /// differs from its asymptote by 3·atan(0.01) ≈ 1.7°.
    const ASYMPTOTE_TOL_DEG: f64 = 2.0;

    /// Controllable canonical form of num/den (highest power first).
    fn tf(num: &[f64], den: &[f64], dt_s: Option<f64>) -> StateSpace {
        let n = den.len() - 1;
        let lead = den[0];
        let den: Vec<f64> = den.iter().map(|c| c / lead).collect();
        let mut nm = vec![0.0; n + 1 - num.len()];
        nm.extend(num.iter().map(|c| c / lead));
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

    fn polymul(a: &[f64], b: &[f64]) -> Vec<f64> {
        let mut r = vec![0.0; a.len() + b.len() - 1];
        for (i, x) in a.iter().enumerate() {
            for (j, y) in b.iter().enumerate() {
                r[i + j] += x * y;
            }
        }
        r
    }

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * (1.0 + b.abs())
    }

    fn hz(w: f64) -> f64 {
        w / (2.0 * PI)
    }

    /// K/(s+1)³.
    fn cubic_lag(k: f64) -> StateSpace {
        tf(&[k], &[1.0, 3.0, 3.0, 1.0], None)
    }

    #[test]
    fn cubic_lag_gain_margin_is_8_over_k_at_root_3() {
        for k in [0.5, 2.0, 4.0, 7.9, 12.0] {
            let a = analyze_loop(&cubic_lag(k)).unwrap();
            let gm = a.gain_margin.unwrap();
            assert!(close(gm.gain_margin, 8.0 / k, MARGIN_TOL), "K={k}: {}", gm.gain_margin);
            assert!(close(gm.frequency_hz, hz(3f64.sqrt()), MARGIN_TOL));
            // Routh: stable iff K < 8.
            assert_eq!(a.stable, k < 8.0, "K={k}");
        }
    }

    #[test]
    fn cubic_lag_phase_margin_matches_its_closed_form() {
        for k in [2.0, 4.0, 12.0] {
            let a = analyze_loop(&cubic_lag(k)).unwrap();
            // |L| = 1 ⇒ ω_c = √(K^{2/3} − 1); PM = 180° − 3·atan ω_c.
            let wc = (k.powf(2.0 / 3.0) - 1.0).sqrt();
            let pm = 180.0 - 3.0 * wc.atan().to_degrees();
            let got = a.phase_margin.unwrap();
            assert!(close(got.frequency_hz, hz(wc), MARGIN_TOL), "K={k}");
            assert!(close(got.phase_margin_deg, pm, MARGIN_TOL), "K={k}: {} vs {pm}", got.phase_margin_deg);
            assert!(close(a.delay_margin_s(), pm.rem_euclid(360.0).to_radians() / wc, MARGIN_TOL));
        }
        // K ≤ 1: |L| ≤ 1 everywhere: no gain crossover, infinite PM.
        let a = analyze_loop(&cubic_lag(0.5)).unwrap();
        assert!(a.phase_margin.is_none() && a.delay_margin.is_none());
        assert_eq!(a.phase_margin_deg(), f64::INFINITY);
    }

    #[test]
    fn integrator_lag_loop_has_closed_form_phase_margin_and_no_phase_crossover() {
        // L = K/(s(s+1)): ω_c² = (√(1+4K²) − 1)/2, PM = 90° − atan ω_c.
        for k in [0.3, 1.0, 10.0, 100.0] {
            let a = analyze_loop(&tf(&[k], &[1.0, 1.0, 0.0], None)).unwrap();
            let wc = (((1.0 + 4.0 * k * k).sqrt() - 1.0) / 2.0).sqrt();
            let pm = 90.0 - wc.atan().to_degrees();
            assert!(close(a.phase_margin_deg(), pm, MARGIN_TOL), "K={k}");
            assert!(close(a.phase_margin.unwrap().frequency_hz, hz(wc), MARGIN_TOL));
            assert!(a.gain_margin.is_none(), "phase only tends to −180°");
            assert_eq!(a.gain_margin_db(), f64::INFINITY);
            // Closed-loop poles: roots of s² + s + K.
            let disc = Complex::new(1.0 - 4.0 * k, 0.0);
            let sq =
                if disc.re >= 0.0 { Complex::new(disc.re.sqrt(), 0.0) } else { Complex::new(0.0, (-disc.re).sqrt()) };
            for want in [(sq - 1.0) * 0.5, (-sq - 1.0) * 0.5] {
                assert!(a.closed_loop_poles.iter().any(|p| (*p - want).norm() < POLE_TOL * (1.0 + k)), "K={k}");
            }
        }
    }

    #[test]
    fn integrator_lag_sensitivity_peak_matches_its_closed_form() {
        // |S|² = x(1+x)/((K−x)² + x), x = ω², maximal at x* = (K + √(K²+2K))/2.
        for k in [0.5, 1.0, 4.0, 25.0] {
            let a = analyze_loop(&tf(&[k], &[1.0, 1.0, 0.0], None)).unwrap();
            let x = (k + (k * k + 2.0 * k).sqrt()) / 2.0;
            let ms = (x * (1.0 + x) / ((k - x).powi(2) + x)).sqrt();
            let got = a.sensitivity_peak;
            assert!(close(got.ms, ms, MARGIN_TOL), "K={k}: {} vs {ms}", got.ms);
            // The peak is flat: its frequency is known to ~√tol only.
            assert!(close(got.frequency_hz, hz(x.sqrt()), FLAT_PEAK_FREQ_TOL), "K={k}");
            assert!(close(got.stability_margin * got.ms, 1.0, EXACT_TOL));
        }
    }

    /// Padé [m/m] of e^{−sτ}: an all-pass with |·| = 1 exactly. Realized
    /// in p = sτ (A/τ, B/τ) to keep the canonical form well scaled.
    fn pade_delay(tau: f64, m: usize) -> StateSpace {
        let fact = |k: usize| (1..=k).map(|i| i as f64).product::<f64>();
        let c: Vec<f64> = (0..=m).map(|k| fact(2 * m - k) * fact(m) / (fact(2 * m) * fact(k) * fact(m - k))).collect();
        // Highest power first: Σ c_k (∓p)^k.
        let den: Vec<f64> = (0..=m).rev().map(|k| c[k]).collect();
        let num: Vec<f64> = (0..=m).rev().map(|k| c[k] * (-1f64).powi(k as i32)).collect();
        let mut h = tf(&num, &den, None);
        h.a = h.a.scale(1.0 / tau);
        h.b = h.b.scale(1.0 / tau);
        h
    }

    #[test]
    fn delayed_integrator_phase_and_delay_margins_lose_omega_tau() {
        // L = ω_c e^{−sτ}/s: |L| = 1 at ω_c; PM = 90° − ω_c τ; DM = π/(2ω_c) − τ.
        for (wc, tau) in [(10.0, 0.01), (2.0, 0.1), (50.0, 0.004)] {
            let integ = tf(&[wc], &[1.0, 0.0], None);
            let l = integ.series(&pade_delay(tau, 6)).unwrap();
            let a = analyze_loop(&l).unwrap();
            let pm = 90.0 - (wc * tau).to_degrees();
            let g = a.phase_margin.unwrap();
            assert!(close(g.frequency_hz, hz(wc), MARGIN_TOL), "{wc} {tau}");
            assert!((g.phase_margin_deg - pm).abs() < PADE_PHASE_TOL_DEG, "{} vs {pm}", g.phase_margin_deg);
            let dm = PI / 2.0 / wc - tau;
            assert!(
                (a.delay_margin_s() - dm).abs() < PADE_PHASE_TOL_DEG.to_radians() / wc,
                "{} vs {dm}",
                a.delay_margin_s()
            );
            assert!(a.stable);
        }
    }

    /// K T/(z − 1), optionally times z^{−n}.
    fn sampled_integrator(k: f64, t: f64, delay_samples: usize) -> StateSpace {
        let mut den = vec![1.0, -1.0];
        den.resize(2 + delay_samples, 0.0);
        tf(&[k * t], &den, Some(t))
    }

    #[test]
    fn sampled_integrator_gain_margin_is_2_over_kt_at_nyquist() {
        let t = 1e-3;
        for k in [10.0, 300.0, 1500.0, 2500.0] {
            let a = analyze_loop(&sampled_integrator(k, t, 0)).unwrap();
            let gm = a.gain_margin.unwrap();
            assert!(close(gm.gain_margin, 2.0 / (k * t), MARGIN_TOL), "K={k}: {}", gm.gain_margin);
            assert!(close(gm.frequency_hz, 0.5 / t, EXACT_TOL));
            // Closed loop z = 1 − KT: stable iff KT < 2.
            assert!(close(a.spectral_radius.unwrap(), (1.0 - k * t).abs(), POLE_TOL));
            assert_eq!(a.stable, k * t < 2.0);
            if k * t < 2.0 {
                let pm = 90.0 - (k * t / 2.0).asin().to_degrees();
                assert!(close(a.phase_margin_deg(), pm, MARGIN_TOL), "K={k}");
                // M_s = 2/(2 − KT), at Nyquist (|S| increases with ω).
                assert!(close(a.sensitivity_peak.ms, 2.0 / (2.0 - k * t), MARGIN_TOL));
                assert!(close(a.sensitivity_peak.frequency_hz, 0.5 / t, EXACT_TOL));
            }
        }
    }

    #[test]
    fn a_zero_of_l_at_nyquist_is_not_a_phase_crossover() {
        // Bilinear integrator L = (KT/2)(z + 1)/(z − 1) = −j (KT/2) cot(θ/2):
        // phase −90° at every frequency, L(−1) = 0. No gain margin; PM = 90°
        // at θ_c = 2·atan(KT/2).
        let (k, t) = (40.0, 1e-3);
        let l = tf(&[k * t / 2.0, k * t / 2.0], &[1.0, -1.0], Some(t));
        let a = analyze_loop(&l).unwrap();
        assert!(a.gain_margin.is_none(), "{:?}", a.phase_crossovers);
        assert!(close(a.phase_margin_deg(), 90.0, MARGIN_TOL));
        let wc = 2.0 * (k * t / 2.0).atan() / t;
        assert!(close(a.phase_margin.unwrap().frequency_hz, hz(wc), MARGIN_TOL));
        // Behind two Tustin low-passes (a double zero at −1) L(−1) is pure
        // round-off (~1e-19, either sign); the one genuine crossover is the
        // −180° crossing below Nyquist.
        let p = 2.0 * PI * 100.0 * t;
        let lp = tf(&[p / (p + 2.0), p / (p + 2.0)], &[1.0, (p - 2.0) / (p + 2.0)], Some(t));
        let a = analyze_loop(&l.series(&lp).unwrap().series(&lp).unwrap()).unwrap();
        assert_eq!(a.phase_crossovers.len(), 1, "{:?}", a.phase_crossovers);
        assert!(a.phase_crossovers[0].frequency_hz < 0.4 / t);
    }

    #[test]
    fn a_pure_sample_delay_reduces_the_delay_margin_by_whole_samples() {
        let (k, t) = (100.0, 1e-3);
        let base = analyze_loop(&sampled_integrator(k, t, 0)).unwrap();
        for n in 1..=3 {
            let a = analyze_loop(&sampled_integrator(k, t, n)).unwrap();
            let d0 = base.delay_margin.unwrap();
            let d = a.delay_margin.unwrap();
            assert!(close(d.frequency_hz, d0.frequency_hz, MARGIN_TOL));
            assert!((d.delay_s - (d0.delay_s - n as f64 * t)).abs() < MARGIN_TOL * t, "n={n}");
            assert!((d.delay_samples.unwrap() - (d0.delay_samples.unwrap() - n as f64)).abs() < MARGIN_TOL);
        }
    }

    #[test]
    fn unstable_open_loop_margins_come_from_the_response_and_stability_from_poles() {
        // L = K/(s − 1): L(0) = −K is a phase crossover at DC (GM = 1/K < 1);
        // |L| = 1 at ω_c = √(K² − 1) with PM = atan ω_c; closed loop s = 1 − K.
        for k in [1.5, 3.0, 10.0] {
            let a = analyze_loop(&tf(&[k], &[1.0, -1.0], None)).unwrap();
            assert!(a.open_loop_poles[0].re > 0.0);
            let gm = a.gain_margin.unwrap();
            assert_eq!(gm.frequency_hz, 0.0);
            assert!(close(gm.gain_margin, 1.0 / k, MARGIN_TOL) && gm.gain_margin_db < 0.0);
            let wc = (k * k - 1.0).sqrt();
            assert!(close(a.phase_margin_deg(), wc.atan().to_degrees(), MARGIN_TOL), "K={k}");
            assert!(a.stable);
            assert!(close(a.spectral_abscissa_per_s, 1.0 - k, POLE_TOL));
        }
        let a = analyze_loop(&tf(&[0.5], &[1.0, -1.0], None)).unwrap();
        assert!(!a.stable && a.phase_margin.is_none());
    }

    #[test]
    fn no_crossover_gives_infinite_margins_written_as_null() {
        let a = analyze_loop(&tf(&[0.5], &[1.0, 1.0], None)).unwrap();
        assert!(a.gain_margin.is_none() && a.phase_margin.is_none() && a.delay_margin.is_none());
        let v: serde_json::Value = serde_json::from_str(&a.to_json()).unwrap();
        assert!(v["gain_margin"].is_null() && v["phase_margin"].is_null() && v["delay_margin"].is_null());
        assert!(v["spectral_radius"].is_null(), "continuous loop");
        assert_eq!(v["stable"], true);
    }

    #[test]
    fn complex_numbers_are_written_as_re_im_objects() {
        // L = K/(s+1)³ with K = 4: poles −1 (×3), closed-loop poles complex.
        let a = analyze_loop(&cubic_lag(4.0)).unwrap();
        let v: serde_json::Value = serde_json::from_str(&a.to_json()).unwrap();
        let re_im = |x: &serde_json::Value, z: Complex| {
            assert_eq!((x["re"].as_f64(), x["im"].as_f64()), (Some(z.re), Some(z.im)), "{x}");
        };
        re_im(&v["open_loop_poles"][0], a.open_loop_poles[0]);
        re_im(&v["closed_loop_poles"][2], a.closed_loop_poles[2]);
        re_im(&v["closed_loop_poles_s"][2], a.closed_loop_poles_s[2]);
        re_im(&v["gain_margin"]["response"], a.gain_margin.unwrap().response);
        re_im(&v["phase_margin"]["response"], a.phase_margin.unwrap().response);
        re_im(&v["least_damped_mode"]["pole_s"], a.least_damped_mode.unwrap().pole_s);
        assert!(a.closed_loop_poles[2].im != 0.0);
    }

    #[test]
    fn several_crossovers_are_all_found_and_the_smallest_margins_reported() {
        // A type-1 loop with a lightly damped resonance above crossover:
        // L = K ω_n² / (s (s+1) (s² + 2ζω_n s + ω_n²)), several crossings.
        let (k, wn, zeta) = (0.8, 5.0, 0.005);
        let den = polymul(&[1.0, 1.0, 0.0], &[1.0, 2.0 * zeta * wn, wn * wn]);
        let l = tf(&[k * wn * wn], &den, None);
        let a = analyze_loop(&l).unwrap();
        assert!(a.gain_crossovers.len() >= 3, "{:?}", a.gain_crossovers);
        assert!(!a.phase_crossovers.is_empty());
        for g in &a.gain_crossovers {
            assert!((g.response.norm() - 1.0).abs() < MARGIN_TOL, "{g:?}");
            let w = 2.0 * PI * g.frequency_hz;
            assert!(close(g.response.norm(), l.freq_response(w).unwrap().norm(), EVAL_TOL));
        }
        for p in &a.phase_crossovers {
            assert!(p.response.re < 0.0 && (p.response.im / p.response.norm()).abs() < MARGIN_TOL, "{p:?}");
        }
        let min_pm = a.gain_crossovers.iter().map(|g| g.phase_margin_deg.abs()).fold(f64::INFINITY, f64::min);
        assert_eq!(a.phase_margin.unwrap().phase_margin_deg.abs(), min_pm);
        let min_gm = a.phase_crossovers.iter().map(|p| p.gain_margin.ln().abs()).fold(f64::INFINITY, f64::min);
        assert_eq!(a.gain_margin.unwrap().gain_margin.ln().abs(), min_gm);
        let min_dm = a.gain_crossovers.iter().map(|g| g.delay_margin_s).fold(f64::INFINITY, f64::min);
        assert_eq!(a.delay_margin_s(), min_dm);
        // Crossover lists are in increasing frequency.
        assert!(a.gain_crossovers.windows(2).all(|w| w[0].frequency_hz < w[1].frequency_hz));
        // Every closed-loop pole solves 1 + L = 0.
        for p in &a.closed_loop_poles {
            let lp = l.evaluate(*p).unwrap();
            assert!((lp + 1.0).norm() < RESIDUAL_TOL * (1.0 + lp.norm()), "{p:?}: 1 + L = {:?}", lp + 1.0);
        }
    }

    #[test]
    fn closed_loop_poles_are_roots_of_one_plus_l_for_discrete_loops() {
        let t = 1e-3;
        let l = tf(&[0.02, 0.015], &[1.0, -2.5, 2.1, -0.6], Some(t));
        let a = analyze_loop(&l).unwrap();
        for p in &a.closed_loop_poles {
            let lp = l.evaluate(*p).unwrap();
            assert!((lp + 1.0).norm() < RESIDUAL_TOL * (1.0 + lp.norm()), "{p:?}");
        }
        for (z, s) in a.closed_loop_poles.iter().zip(&a.closed_loop_poles_s) {
            assert!(((*s * t).exp() - *z).norm() < EVAL_TOL);
        }
        let rho = a.closed_loop_poles.iter().map(|z| z.norm()).fold(0.0, f64::max);
        assert_eq!(a.spectral_radius, Some(rho));
        assert!(close(a.spectral_abscissa_per_s, rho.ln() / t, EVAL_TOL));
    }

    #[test]
    fn least_damped_mode_is_the_resonant_closed_loop_pair() {
        // L = ω_n²/(s(s + 2ζω_n)): closed loop s² + 2ζω_n s + ω_n².
        let (wn, zeta) = (30.0, 0.15);
        let a = analyze_loop(&tf(&[wn * wn], &[1.0, 2.0 * zeta * wn, 0.0], None)).unwrap();
        let m = a.least_damped_mode.unwrap();
        assert!(close(m.damping_ratio, zeta, POLE_TOL));
        assert!(close(m.natural_frequency_hz, hz(wn), POLE_TOL));
        assert!(close(m.damped_frequency_hz, hz(wn * (1.0 - zeta * zeta).sqrt()), POLE_TOL));
        assert!(m.pole_s.im > 0.0);
        // The same loop sampled fast: the mode maps back through s = ln z / T.
        let d = analyze_loop(&tf(&[wn * wn], &[1.0, 2.0 * zeta * wn, 0.0], None).c2d_zoh(1e-4).unwrap()).unwrap();
        let md = d.least_damped_mode.unwrap();
        assert!((md.natural_frequency_hz / m.natural_frequency_hz - 1.0).abs() < SAMPLING_SHIFT_TOL);
    }

    #[test]
    fn bode_phase_is_unwrapped_past_minus_180_and_matches_the_response() {
        let l = cubic_lag(2.0);
        let b = bode(&l, 300).unwrap();
        assert_eq!(b.frequency_hz.len(), 300);
        assert!(b.phase_deg.windows(2).all(|w| (w[1] - w[0]).abs() < 180.0));
        // Starts at 0°, ends near −270° (three lags).
        assert!(b.phase_deg[0].abs() < ASYMPTOTE_TOL_DEG, "{}", b.phase_deg[0]);
        assert!((b.phase_deg[299] + 270.0).abs() < ASYMPTOTE_TOL_DEG, "{}", b.phase_deg[299]);
        for k in [0, 100, 299] {
            let g = l.freq_response(2.0 * PI * b.frequency_hz[k]).unwrap();
            assert!(close(b.magnitude_db[k], 20.0 * g.norm().log10(), EVAL_TOL));
        }
        let ny = nyquist(&l, 100).unwrap();
        let g = l.freq_response(2.0 * PI * ny.frequency_hz[50]).unwrap();
        assert_eq!((ny.re[50], ny.im[50]), (g.re, g.im));
        assert!(bode(&l, 1).is_err());
    }

    #[test]
    fn discrete_sweeps_end_exactly_at_nyquist() {
        let t = 2e-3;
        let b = bode(&sampled_integrator(50.0, t, 0), 64).unwrap();
        assert!(close(*b.frequency_hz.last().unwrap(), 0.5 / t, EXACT_TOL));
        assert!((b.phase_deg.last().unwrap() + 180.0).abs() < MARGIN_TOL);
    }

    #[test]
    fn bad_loops_are_clear_errors() {
        let mimo =
            StateSpace::new(Matrix::identity(1), Matrix::zeros(1, 2), Matrix::zeros(1, 1), Matrix::zeros(1, 2), None)
                .unwrap();
        assert!(matches!(analyze_loop(&mimo), Err(AnalysisError::NotSiso { .. })));
        let ill = tf(&[-1.0, 0.0], &[1.0, 1.0], None);
        assert!(matches!(analyze_loop(&ill), Err(AnalysisError::IllPosed)));
        let zero = StateSpace::siso(Matrix::identity(1), &[1.0], &[0.0], 0.0, None).unwrap();
        assert!(matches!(analyze_loop(&zero), Err(AnalysisError::IdenticallyZero)));
        assert!(analyze_loop_with(&cubic_lag(1.0), &AnalysisOptions { n_points: 3 }).is_err());
    }

    #[test]
    fn phase_margin_convention_is_python_controls_remainder() {
        let at = |deg: f64| phase_margin_deg(Complex::from_polar(1.0, deg.to_radians()));
        assert!(close(at(-135.0), 45.0, EVAL_TOL));
        assert!(close(at(135.0), -45.0, EVAL_TOL));
        assert!(close(at(-200.0), -20.0, EVAL_TOL));
        assert!(close(at(0.0), 180.0 - 360.0, EVAL_TOL));
    }
}
