//! The figures of `neuroctl design SCENARIO --plots DIR`: for each operating
//! point of the scenario's loop ([`neuroctl_analysis::linear`]), the open loop L
//! the design analyses ([`neuroctl_analysis`]) as
//!
//! - **Bode** (`design-bode-<point>`): |L| (dB) and arg L (°, unwrapped)
//!   against frequency (log axis) up to the Nyquist frequency, with the
//!   0 dB and −180° (mod 360°) lines; each gain margin (upper: how far the
//!   gain may grow, lower: how far it may fall) drawn as a segment from |L|
//!   to 0 dB at its phase crossover, the phase margin as a segment from
//!   −180° to arg L at the gain crossover;
//! - **Nyquist** (`design-nyquist-<point>`): (a) L(e^{jωT}) for
//!   0 ≤ ω ≤ π/T and its mirror image, the −1 point, the unit circle, the
//!   phase crossovers (at −1/GM) and the gain crossovers, and, for a stable
//!   loop, the shortest distance to −1 (1/M_s), clipped to a square around
//!   the origin that holds the unit circle and every real-axis crossing
//!   within [`NYQUIST_MAX_EXTENT`]; (b) the whole curve with its radius
//!   compressed to log10(1 + |L|) (angles kept, so it winds around the
//!   image of −1 as L winds around −1), closed through infinity for an
//!   integrator, with the Nyquist count N, P and Z = P − N
//!   ([`nyquist_count`]);
//! - **pole-zero** (`design-pz-<point>`): the closed-loop poles (×) and the
//!   open-loop zeros (●) in the z-plane with the unit circle, whole (zeros
//!   beyond [`PZ_MAX_RADIUS`] are counted, not drawn) and zoomed on z = 1,
//!   where the slow modes are.
//!
//! Margins, crossovers, poles and zeros are the analysis module's (the same
//! numbers `neuroctl design --json` prints); the curves are its Bode and
//! Nyquist sweeps.

use std::f64::consts::PI;

use neuroctl_analysis::linear::LinearModels;
use neuroctl_analysis::{
    analyze_loop, nyquist, AnalysisError, BodeData, Complex, LoopAnalysis, NyquistData, StateSpace,
};

use crate::figures::{Axes, Figure, Panel, Series, Style};

/// Points of the Bode sweep ([`bode_sweep`]).
pub const BODE_POINTS: usize = 1200;
/// Points of the Nyquist sweep.
pub const NYQUIST_POINTS: usize = 4000;
/// The Nyquist plot's half-width never exceeds this (|L| beyond it is
/// clipped; an integrator's branch goes to infinity).
pub const NYQUIST_MAX_EXTENT: f64 = 20.0;
/// The Nyquist plot's half-width is at least this (the unit circle and −1
/// with room around them).
pub const NYQUIST_MIN_EXTENT: f64 = 2.0;
/// Zeros farther from the origin than this are not drawn on the pole-zero
/// map (they would shrink the unit circle to a dot); the legend counts them.
pub const PZ_MAX_RADIUS: f64 = 3.0;
/// The pole-zero map's zoom shows the poles and zeros this close to z = 1
/// (for T = 1 ms, modes slower than about 200 rad/s).
pub const PZ_ZOOM: f64 = 0.2;
/// A lower gain margin below this is the low-frequency end of a loop with
/// two integrators, not a margin (as `neuroctl design` reports it).
pub const NEGLIGIBLE_LOWER_MARGIN_DB: f64 = -100.0;

/// The three figures of one operating point, each with the axis options
/// of its panels (the Bode plot's log frequency axes).
pub fn design_figures(scenario: &str, lin: &LinearModels) -> Result<Vec<(Figure, Vec<Axes>)>, AnalysisError> {
    let l = lin
        .open_loop()
        .ok_or_else(|| AnalysisError::Dimension(format!("{}: no open loop among the linear models", lin.label)))?;
    let a = analyze_loop(l)?;
    let verdict = match (a.stable, a.spectral_radius) {
        (true, Some(r)) => format!("stable, ρ = {r:.4}"),
        (false, Some(r)) => format!("UNSTABLE, ρ = {r:.4}"),
        (s, None) => (if s { "stable" } else { "UNSTABLE" }).to_string(),
    };
    let head = format!("{scenario}, {} ({verdict})", lin.label);
    let log = Axes { log_x: true, log_y: false };
    Ok(vec![
        (bode_figure(&head, &lin.slug, l, &a)?, vec![log, log]),
        (nyquist_figure(&head, &lin.slug, l, &a)?, Vec::new()),
        (pole_zero_figure(&head, &lin.slug, &a), Vec::new()),
    ])
}

fn line(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>, color: usize, style: Style) -> Series {
    Series { label: label.into(), x, y, color, style }
}

/// The reported margins to mark: the upper and lower gain margins (phase
/// crossovers with the smallest GM > 1 and the largest GM < 1), the phase
/// margin (python-control's rule, [`LoopAnalysis::phase_margin`]).
fn marked_gain_margins(a: &LoopAnalysis) -> Vec<neuroctl_analysis::PhaseCrossover> {
    let pcs = || a.phase_crossovers.iter().filter(|p| p.gain_margin.is_finite() && p.frequency_hz > 0.0);
    let upper = pcs().filter(|p| p.gain_margin > 1.0).min_by(|p, q| p.gain_margin.total_cmp(&q.gain_margin));
    let lower = pcs()
        .filter(|p| p.gain_margin < 1.0 && p.gain_margin_db > NEGLIGIBLE_LOWER_MARGIN_DB)
        .max_by(|p, q| p.gain_margin.total_cmp(&q.gain_margin));
    upper.into_iter().chain(lower).copied().collect()
}

/// The unwrapped phase (°) of the Bode data at `f_hz`, on the branch of
/// `raw` (arg L there) nearest the sweep's interpolated value.
fn phase_at(freq: &[f64], phase: &[f64], f_hz: f64, raw: f64) -> f64 {
    let i = freq.partition_point(|&f| f < f_hz).clamp(1, freq.len().max(2) - 1);
    let (f0, f1) = (freq[i - 1], freq[i]);
    let w = if f1 > f0 { (f_hz.ln() - f0.ln()) / (f1.ln() - f0.ln()) } else { 0.0 };
    let guess = phase[i - 1] + w * (phase[i] - phase[i - 1]);
    let guess = if guess.is_finite() { guess } else { raw };
    raw + 360.0 * ((guess - raw) / 360.0).round()
}

/// The Bode sweep of the plot: [`BODE_POINTS`] log-spaced frequencies (Hz)
/// from [`BODE_DECADES_BELOW`] decades under the lowest crossover (at most
/// [`BODE_MAX_DECADES`] decades) to the top of the analysis range (the
/// Nyquist frequency of a sampled loop), the crossovers included; |L| (dB)
/// and arg L (°) unwrapped from a first value in (−360°, 0°] (phase lags
/// negative).
pub fn bode_sweep(l: &StateSpace, a: &LoopAnalysis) -> Result<BodeData, AnalysisError> {
    let hi = a.frequency_range_hz[1];
    let crossings =
        a.phase_crossovers.iter().map(|p| p.frequency_hz).chain(a.gain_crossovers.iter().map(|g| g.frequency_hz));
    let lowest = crossings.clone().filter(|f| *f > 0.0).fold(f64::INFINITY, f64::min);
    let lo = if lowest.is_finite() { lowest * 10f64.powf(-BODE_DECADES_BELOW) } else { hi * 1e-4 }
        .max(hi * 10f64.powf(-BODE_MAX_DECADES));
    let n = BODE_POINTS;
    let mut freq: Vec<f64> = (0..n).map(|k| lo * (hi / lo).powf(k as f64 / (n - 1) as f64)).collect();
    freq[n - 1] = hi;
    freq.extend(crossings.filter(|f| *f > lo && *f < hi));
    freq.sort_by(f64::total_cmp);
    freq.dedup();
    let mut ev = neuroctl_analysis::SisoResponse::new(l)?;
    let vals: Vec<Option<Complex>> = freq.iter().map(|f| ev.at_frequency(2.0 * PI * f)).collect();
    let mag = vals.iter().map(|v| v.map_or(f64::NAN, |g| 20.0 * g.norm().log10())).collect();
    let mut phase = Vec::with_capacity(vals.len());
    let mut last: Option<(f64, f64)> = None; // (raw, unwrapped)
    for v in &vals {
        let Some(g) = v else {
            phase.push(f64::NAN);
            continue;
        };
        let raw = g.arg().to_degrees();
        let un = match last {
            None => raw - 360.0 * ((raw / 360.0).ceil()),
            Some((p, u)) => u + (raw - p + 180.0).rem_euclid(360.0) - 180.0,
        };
        last = Some((raw, un));
        phase.push(un);
    }
    Ok(BodeData { frequency_hz: freq, magnitude_db: mag, phase_deg: phase })
}

/// Decades of the Bode plot below its lowest crossover.
pub const BODE_DECADES_BELOW: f64 = 2.0;
/// Most decades of the Bode plot.
pub const BODE_MAX_DECADES: f64 = 5.0;
/// |L| is drawn down to this far below the lowest marked level (dB); lower
/// values (a zero of L on the unit circle, e.g. a Tustin filter's at the
/// Nyquist frequency) are left out.
pub const BODE_FLOOR_DB: f64 = 40.0;

fn bode_figure(head: &str, slug: &str, l: &StateSpace, a: &LoopAnalysis) -> Result<Figure, AnalysisError> {
    let BodeData { frequency_hz: freq, magnitude_db: mag_db, phase_deg } = bode_sweep(l, a)?;
    let margins = marked_gain_margins(a);
    let floor = margins.iter().map(|p| -p.gain_margin_db).fold(0.0f64, f64::min) - BODE_FLOOR_DB;
    // Below the floor (a zero of L on the unit circle) neither |L| nor arg L is drawn.
    let shown = |k: usize| mag_db[k] >= floor;
    let phase_deg: Vec<f64> = (0..freq.len()).map(|k| if shown(k) { phase_deg[k] } else { f64::NAN }).collect();
    let mag_db: Vec<f64> = (0..freq.len()).map(|k| if shown(k) { mag_db[k] } else { f64::NAN }).collect();
    let b = BodeData { frequency_hz: freq, magnitude_db: mag_db, phase_deg };
    let (f0, f1) = (b.frequency_hz[0], *b.frequency_hz.last().unwrap_or(&1.0));
    let ends = vec![f0, f1];
    let mut mag = vec![line("|L|", b.frequency_hz.clone(), b.magnitude_db.clone(), 1, Style::Line)];
    mag.push(line("0 dB", ends.clone(), vec![0.0, 0.0], 0, Style::Dashed));
    let mut phase = vec![line("arg L", b.frequency_hz.clone(), b.phase_deg.clone(), 1, Style::Line)];
    // The −180° + k·360° lines the phase curve reaches.
    let (lo, hi) = b
        .phase_deg
        .iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(*v), h.max(*v)));
    if lo.is_finite() {
        let (k0, k1) = (((lo + 180.0) / 360.0).floor() as i64, ((hi + 180.0) / 360.0).ceil() as i64);
        let mut first = true;
        for k in k0..=k1 {
            let level = -180.0 + 360.0 * k as f64;
            if level >= lo - 30.0 && level <= hi + 30.0 {
                let label = if first { "−180° (mod 360°)" } else { "" };
                first = false;
                phase.push(line(label, ends.clone(), vec![level, level], 0, Style::Dashed));
            }
        }
    }
    for (i, pc) in margins.iter().enumerate() {
        let f = pc.frequency_hz;
        let label = format!(
            "{} GM {:+.2} dB at {:.1} Hz",
            if pc.gain_margin > 1.0 { "upper" } else { "lower" },
            pc.gain_margin_db,
            f
        );
        let color = if i == 0 { 2 } else { 5 };
        mag.push(line(label, vec![f, f], vec![-pc.gain_margin_db, 0.0], color, Style::Thick));
        let p = phase_at(&b.frequency_hz, &b.phase_deg, f, pc.response.arg().to_degrees());
        let which = if pc.gain_margin > 1.0 { "upper" } else { "lower" };
        phase.push(line(
            format!("phase crossover of the {which} GM, {f:.1} Hz"),
            vec![f],
            vec![p],
            color,
            Style::Crosses,
        ));
    }
    if let Some(gc) = a.phase_margin {
        let f = gc.frequency_hz;
        let p = phase_at(&b.frequency_hz, &b.phase_deg, f, gc.response.arg().to_degrees());
        let dm = a.delay_margin.map(|d| match d.delay_samples {
            Some(n) => format!(", delay margin {n:.2} samples"),
            None => format!(", delay margin {:.3e} s", d.delay_s),
        });
        let label = format!("PM {:.1}° at {:.1} Hz{}", gc.phase_margin_deg, f, dm.unwrap_or_default());
        phase.push(line(label, vec![f, f], vec![p - gc.phase_margin_deg, p], 3, Style::Thick));
        mag.push(line("gain crossover", vec![f], vec![0.0], 3, Style::Points));
    }
    Ok(Figure {
        name: format!("design-bode-{slug}"),
        title: format!("{head}: Bode plot of L"),
        panels: vec![
            Panel {
                title: "(a) loop gain |L(exp(jωT))| with the gain margins".into(),
                x_label: "frequency (Hz)".into(),
                y_label: "|L| (dB)".into(),
                series: mag,
                equal_aspect: false,
            },
            Panel {
                title: "(b) loop phase arg L with the phase margin".into(),
                x_label: "frequency (Hz)".into(),
                y_label: "arg L (°)".into(),
                series: phase,
                equal_aspect: false,
            },
        ],
        contour_left: false,
    })
}

/// The parts of the polyline (x, y) inside the square |x|, |y| ≤ r, each
/// segment cut at the square's edge (Liang–Barsky); non-finite points break it.
pub fn clip_polyline(x: &[f64], y: &[f64], r: f64) -> Vec<(Vec<f64>, Vec<f64>)> {
    let mut parts: Vec<(Vec<f64>, Vec<f64>)> = Vec::new();
    let mut open = false;
    for k in 1..x.len().min(y.len()) {
        let (x0, y0, x1, y1) = (x[k - 1], y[k - 1], x[k], y[k]);
        if !(x0.is_finite() && y0.is_finite() && x1.is_finite() && y1.is_finite()) {
            open = false;
            continue;
        }
        let (dx, dy) = (x1 - x0, y1 - y0);
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        let mut visible = true;
        for (p, q) in [(-dx, x0 + r), (dx, r - x0), (-dy, y0 + r), (dy, r - y0)] {
            if p == 0.0 {
                if q < 0.0 {
                    visible = false;
                }
            } else {
                let t = q / p;
                if p < 0.0 {
                    t0 = t0.max(t);
                } else {
                    t1 = t1.min(t);
                }
            }
        }
        if !visible || t0 > t1 {
            open = false;
            continue;
        }
        let (ax, ay) = (x0 + t0 * dx, y0 + t0 * dy);
        let (bx, by) = (x0 + t1 * dx, y0 + t1 * dy);
        if !open || t0 > 0.0 {
            parts.push((vec![ax], vec![ay]));
        }
        let last = parts.last_mut().expect("a part was opened");
        last.0.push(bx);
        last.1.push(by);
        open = t1 >= 1.0;
    }
    parts
}

/// Series for the clipped parts of a curve: the first carries the label.
fn clipped(label: &str, x: &[f64], y: &[f64], r: f64, color: usize, style: Style) -> Vec<Series> {
    clip_polyline(x, y, r)
        .into_iter()
        .enumerate()
        .map(|(i, (px, py))| line(if i == 0 { label } else { "" }, px, py, color, style))
        .collect()
}

fn circle(radius: f64, cx: f64) -> (Vec<f64>, Vec<f64>) {
    (0..=360).map(|k| (k as f64).to_radians()).map(|t| (cx + radius * t.cos(), radius * t.sin())).unzip()
}

/// The Nyquist count of a loop from its frequency sweep: the closed curve
/// L(e^{jωT}) over −π/T < ω ≤ π/T (the sweep and its mirror), closed by
/// an arc at infinity for each open-loop pole at z = 1 (an integrator: the
/// contour passes it outside the unit circle, L turns clockwise by π per
/// pole), winds N times counter-clockwise around −1; with P open-loop poles
/// outside the unit circle the closed loop has Z = P − N outside it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NyquistCount {
    /// N, counter-clockwise encirclements of −1.
    pub encirclements: i64,
    /// P, open-loop poles outside the unit circle.
    pub unstable_open_loop: usize,
    /// Open-loop poles at z = 1 (the arcs at infinity).
    pub integrators: usize,
}

impl NyquistCount {
    /// Z = P − N, the closed-loop poles outside the unit circle.
    pub fn unstable_closed_loop(&self) -> i64 {
        self.unstable_open_loop as i64 - self.encirclements
    }
}

/// An open-loop pole this close to z = 1 is an integrator's.
pub const INTEGRATOR_POLE_TOLERANCE: f64 = 1e-6;
/// Points of each arc at infinity.
const ARC_POINTS: usize = 360;

/// An integrator's pole pair is resolved by the numerics (a double pole at
/// z = 1 comes out as 1 ± 2e-11): the count's path starts where ωT is this
/// many times the poles' distance from z = 1, so that L follows the
/// integrators' asymptote there.
pub const INTEGRATOR_RESOLUTION: f64 = 1e3;

/// The closed Nyquist path of a sampled loop as complex points (the mirror
/// from −π/T down to the lowest frequency the integrators' asymptote holds
/// at, the arcs at infinity, the sweep up to π/T) and the count; `None` for
/// a continuous loop, or when the sweep has gaps, a pole on the unit
/// circle other than z = 1, or starts too near −1 for the arcs to be at
/// infinity.
pub fn nyquist_count(n: &NyquistData, a: &LoopAnalysis) -> Option<(Vec<Complex>, NyquistCount)> {
    let dt = a.dt_s?;
    let near_one: Vec<f64> = a
        .open_loop_poles
        .iter()
        .map(|p| (*p - Complex::ONE).norm())
        .filter(|d| *d < INTEGRATOR_POLE_TOLERANCE)
        .collect();
    let split = near_one.iter().copied().fold(0.0f64, f64::max);
    let sweep: Vec<Complex> =
        n.re.iter()
            .zip(&n.im)
            .zip(&n.frequency_hz)
            .filter(|(_, f)| 2.0 * PI * **f * dt >= INTEGRATOR_RESOLUTION * split)
            .map(|((r, i), _)| Complex::new(*r, *i))
            .collect();
    if sweep.len() < 2 || sweep.iter().any(|c| !c.is_finite()) {
        return None;
    }
    let at_one = near_one.len();
    let on_circle = a.open_loop_poles.iter().filter(|p| (p.norm() - 1.0).abs() < INTEGRATOR_POLE_TOLERANCE).count();
    if on_circle != at_one {
        return None;
    }
    let outside = a.open_loop_poles.iter().filter(|p| p.norm() > 1.0 + INTEGRATOR_POLE_TOLERANCE).count();
    let mut path: Vec<Complex> = sweep.iter().rev().map(|c| c.conj()).collect();
    if at_one > 0 {
        let start = sweep[0];
        // The arc's radius must dwarf the distance to −1.
        if start.norm() < 100.0 {
            return None;
        }
        let (r, from, to) = (start.norm(), -start.arg(), start.arg());
        // Clockwise from the mirror's end to the sweep's start, by about m π.
        let want = at_one as f64 * std::f64::consts::PI;
        let mut cw = from - to;
        cw += 2.0 * std::f64::consts::PI * ((want - cw) / (2.0 * std::f64::consts::PI)).round();
        for k in 1..ARC_POINTS {
            path.push(Complex::from_polar(r, from - cw * k as f64 / ARC_POINTS as f64));
        }
    }
    path.extend(sweep.iter().copied());
    let turn: f64 = path
        .windows(2)
        .map(|w| {
            let d = (w[1] + Complex::ONE).arg() - (w[0] + Complex::ONE).arg();
            (d + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI
        })
        .sum();
    let encirclements = (turn / (2.0 * std::f64::consts::PI)).round() as i64;
    Some((path, NyquistCount { encirclements, unstable_open_loop: outside, integrators: at_one }))
}

/// The whole-curve Nyquist view draws |L| beyond this on its rim.
pub const NYQUIST_RIM: f64 = 1000.0;

/// A point of the whole-curve Nyquist view: the angle kept, the radius
/// log10(1 + min(|L|, [`NYQUIST_RIM`])). The map is monotone in |L| and
/// moves points beyond the rim only radially, outside −1, so the view winds
/// around the image of −1 exactly as the curve winds around −1.
fn log_radius(c: Complex) -> (f64, f64) {
    let r = (1.0 + c.norm().min(NYQUIST_RIM)).log10();
    let t = c.arg();
    (r * t.cos(), r * t.sin())
}

fn nyquist_figure(head: &str, slug: &str, l: &StateSpace, a: &LoopAnalysis) -> Result<Figure, AnalysisError> {
    let n = nyquist(l, NYQUIST_POINTS)?;
    let crossings = a.phase_crossovers.iter().map(|p| p.response.norm()).filter(|m| *m <= NYQUIST_MAX_EXTENT);
    let r = crossings.fold(NYQUIST_MIN_EXTENT, |m, v| m.max(1.2 * v)).min(NYQUIST_MAX_EXTENT);
    let mut series = clipped("L(exp(jωT)), ω ≥ 0", &n.re, &n.im, r, 1, Style::Thick);
    let mirror: Vec<f64> = n.im.iter().map(|v| -v).collect();
    series.extend(clipped("ω < 0 (mirror)", &n.re, &mirror, r, 1, Style::Dashed));
    let (cx, cy) = circle(1.0, 0.0);
    series.push(line("unit circle", cx, cy, 0, Style::Dashed));
    let sp = a.sensitivity_peak;
    if a.stable && sp.ms.is_finite() && sp.frequency_hz.is_finite() {
        if let Ok(v) = l.freq_response(2.0 * PI * sp.frequency_hz) {
            series.push(line(
                format!("1/M_s = {:.3} at {:.1} Hz (closest to −1)", sp.stability_margin, sp.frequency_hz),
                vec![-1.0, v.re],
                vec![0.0, v.im],
                3,
                Style::Thick,
            ));
        }
    }
    let on = |c: &Complex| c.re.abs() <= r && c.im.abs() <= r;
    let pcs: Vec<Complex> = a.phase_crossovers.iter().map(|p| p.response).filter(on).collect();
    if !pcs.is_empty() {
        series.push(line(
            "phase crossovers (−1/GM)",
            pcs.iter().map(|c| c.re).collect(),
            pcs.iter().map(|c| c.im).collect(),
            5,
            Style::Points,
        ));
    }
    let gcs: Vec<Complex> = a.gain_crossovers.iter().map(|g| g.response).collect();
    if !gcs.is_empty() {
        series.push(line(
            "gain crossovers (|L| = 1)",
            gcs.iter().map(|c| c.re).collect(),
            gcs.iter().map(|c| c.im).collect(),
            4,
            Style::Points,
        ));
    }
    series.push(line("−1", vec![-1.0], vec![0.0], 2, Style::Crosses));
    let zoom = Panel {
        title: format!("(a) near −1: |Re L|, |Im L| ≤ {r:.1}"),
        x_label: "Re L".into(),
        y_label: "Im L".into(),
        series,
        equal_aspect: true,
    };

    // (b) The whole curve, radius compressed, closed through infinity: the
    // encirclements of −1 can be counted there.
    let mut whole = Vec::new();
    let count = nyquist_count(&n, a);
    let to_view = |pts: &[Complex]| -> (Vec<f64>, Vec<f64>) { pts.iter().map(|c| log_radius(*c)).unzip() };
    let sweep: Vec<Complex> = n.re.iter().zip(&n.im).map(|(r, i)| Complex::new(*r, *i)).collect();
    let (sx, sy) = to_view(&sweep);
    whole.push(line("L, ω ≥ 0", sx, sy, 1, Style::Thick));
    let conj: Vec<Complex> = sweep.iter().map(|c| c.conj()).collect();
    let (mx, my) = to_view(&conj);
    whole.push(line("ω < 0 (mirror)", mx, my, 1, Style::Dashed));
    let biggest = sweep.iter().map(|c| c.norm()).filter(|v| v.is_finite()).fold(1.0f64, f64::max);
    let mut decade = 1.0;
    while decade <= biggest.min(NYQUIST_RIM) * 10.0 && decade <= NYQUIST_RIM {
        let (x, y) = circle((1.0 + decade).log10(), 0.0);
        let label = if decade == 1.0 {
            format!("|L| = 1, 10, … {} (the rim: |L| beyond it)", crate::figures::tick(NYQUIST_RIM))
        } else {
            String::new()
        };
        whole.push(line(label, x, y, 0, Style::Dashed));
        decade *= 10.0;
    }
    // The arc on top of the rim it runs along.
    if let Some((path, c)) = &count {
        if c.integrators > 0 {
            // The arc: the path's points between the mirror and the sweep
            // (the path is the mirror, the arc and the sweep, each half alike).
            let half = (path.len() - (ARC_POINTS - 1)) / 2;
            let arc = &path[half - 1..half + ARC_POINTS];
            let (ax, ay) = to_view(arc);
            whole.push(line(
                format!(
                    "arc at |L| → ∞ ({} pole{} at z = 1)",
                    c.integrators,
                    if c.integrators == 1 { "" } else { "s" }
                ),
                ax,
                ay,
                5,
                Style::Thick,
            ));
        }
    }
    let pcs: Vec<(f64, f64)> = a.phase_crossovers.iter().map(|p| log_radius(p.response)).collect();
    if !pcs.is_empty() {
        whole.push(line(
            "phase crossovers (−1/GM)",
            pcs.iter().map(|p| p.0).collect(),
            pcs.iter().map(|p| p.1).collect(),
            5,
            Style::Points,
        ));
    }
    let m1 = log_radius(Complex::new(-1.0, 0.0));
    let eig = a.closed_loop_poles.iter().filter(|p| p.norm() > 1.0).count() as i64;
    let counted = match &count {
        Some((_, c)) => {
            let z = c.unstable_closed_loop();
            let agree = if z == eig { String::new() } else { format!(" (eigenvalues: {eig})") };
            format!("−1: N = {} ccw, P = {}, Z = P − N = {z}{agree}", c.encirclements, c.unstable_open_loop)
        }
        None => "−1 (not counted: a pole on the unit circle)".into(),
    };
    whole.push(line(counted, vec![m1.0], vec![m1.1], 2, Style::Crosses));
    let whole = Panel {
        title: "(b) whole curve, radius log10(1 + |L|)".into(),
        x_label: "log10(1 + |L|) cos arg L".into(),
        y_label: "log10(1 + |L|) sin arg L".into(),
        series: whole,
        equal_aspect: true,
    };
    Ok(Figure {
        name: format!("design-nyquist-{slug}"),
        title: format!("{head}: Nyquist plot of L"),
        panels: vec![zoom, whole],
        contour_left: true,
    })
}

fn pole_zero_panel(title: String, a: &LoopAnalysis, keep: &dyn Fn(&Complex) -> bool, arc: Vec<Series>) -> Panel {
    let (poles, zeros): (Vec<&Complex>, Vec<&Complex>) = (
        a.closed_loop_poles.iter().filter(|z| keep(z)).collect(),
        a.open_loop_zeros.iter().filter(|z| keep(z)).collect(),
    );
    let hidden = |all: &[Complex], shown: usize| {
        if all.len() > shown {
            format!("; {} not shown", all.len() - shown)
        } else {
            String::new()
        }
    };
    let mut series = arc;
    if !zeros.is_empty() {
        series.push(line(
            format!("open-loop zeros ({}{})", zeros.len(), hidden(&a.open_loop_zeros, zeros.len())),
            zeros.iter().map(|z| z.re).collect(),
            zeros.iter().map(|z| z.im).collect(),
            1,
            Style::Points,
        ));
    }
    series.push(line(
        format!("closed-loop poles ({}{})", poles.len(), hidden(&a.closed_loop_poles, poles.len())),
        poles.iter().map(|z| z.re).collect(),
        poles.iter().map(|z| z.im).collect(),
        2,
        Style::Crosses,
    ));
    Panel { title, x_label: "Re z".into(), y_label: "Im z".into(), series, equal_aspect: true }
}

fn pole_zero_figure(head: &str, slug: &str, a: &LoopAnalysis) -> Figure {
    let (cx, cy) = circle(1.0, 0.0);
    let circle_series = vec![line("unit circle", cx.clone(), cy.clone(), 0, Style::Dashed)];
    let whole = pole_zero_panel("(a) z-plane".into(), a, &|z: &Complex| z.norm() <= PZ_MAX_RADIUS, circle_series);
    // The zoom: the poles and zeros within PZ_ZOOM of z = 1 (the slow modes), with room.
    let near = |z: &Complex| (*z - Complex::ONE).norm() <= PZ_ZOOM;
    let w = a
        .closed_loop_poles
        .iter()
        .chain(&a.open_loop_zeros)
        .filter(|z| near(z))
        .map(|z| (*z - Complex::ONE).norm())
        .fold(0.02f64, f64::max)
        * 1.3;
    let in_box = |z: &Complex| (z.re - 1.0).abs() <= w && z.im.abs() <= w;
    let shifted: Vec<f64> = cx.iter().map(|x| x - 1.0).collect();
    let arc = clipped("unit circle", &shifted, &cy, w, 0, Style::Dashed)
        .into_iter()
        .map(|mut s| {
            s.x.iter_mut().for_each(|x| *x += 1.0);
            s
        })
        .collect();
    let zoom = pole_zero_panel(format!("(b) near z = 1 (±{w:.3})"), a, &in_box, arc);
    Figure {
        name: format!("design-pz-{slug}"),
        title: format!("{head}: closed-loop poles and open-loop zeros"),
        panels: vec![whole, zoom],
        contour_left: true,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clipping_keeps_the_inside_and_cuts_at_the_edge() {
        // A line from (−3, 0) to (3, 0) through the square of half-width 1.
        let parts = clip_polyline(&[-3.0, 3.0], &[0.0, 0.0], 1.0);
        assert_eq!(parts, vec![(vec![-1.0, 1.0], vec![0.0, 0.0])]);
        // In, out, in again: two parts.
        let parts = clip_polyline(&[0.0, 0.5, 5.0, 0.5, 0.0], &[0.0; 5], 1.0);
        assert_eq!(parts.len(), 2);
        assert_eq!(parts[0].0, vec![0.0, 0.5, 1.0]);
        assert_eq!(parts[1].0, vec![1.0, 0.5, 0.0]);
        // Wholly outside, and a NaN break.
        assert!(clip_polyline(&[2.0, 3.0], &[2.0, 3.0], 1.0).is_empty());
        assert_eq!(clip_polyline(&[0.0, 0.1, f64::NAN, 0.2, 0.3], &[0.0; 5], 1.0).len(), 2);
    }

    fn maglev(gap: &str) -> LinearModels {
        let s = neuroctl_systems::load("maglev-positioning", &[]).unwrap();
        s.linearize(&[("gap_mm".into(), gap.into())]).unwrap().unwrap()
    }

    #[test]
    fn the_nyquist_count_gives_the_closed_loop_poles_outside_the_unit_circle() {
        // The design's loop is unstable at 1 and 2 mm, stable from 3 mm on
        // (`neuroctl design maglev-positioning`); the X-Y axes are stable.
        // Z = P − N from the curve must equal the eigenvalue count, and the
        // open loop is unstable (P ≥ 1: the levitated ball) at every gap.
        let xy = neuroctl_systems::load("xy-circle", &[]).unwrap();
        let mut loops: Vec<LinearModels> = (1..=7).map(|g| maglev(&g.to_string())).collect();
        for axis in ["x", "y"] {
            loops.push(xy.linearize(&[("axis".into(), axis.into())]).unwrap().unwrap());
        }
        let mut unstable = 0;
        for lin in &loops {
            let l = lin.open_loop().unwrap();
            let a = analyze_loop(l).unwrap();
            let n = nyquist(l, NYQUIST_POINTS).unwrap();
            let (_, c) = nyquist_count(&n, &a).unwrap_or_else(|| panic!("{}: not counted", lin.label));
            let eig = a.closed_loop_poles.iter().filter(|p| p.norm() > 1.0).count() as i64;
            assert_eq!(c.unstable_closed_loop(), eig, "{}: {c:?}", lin.label);
            assert_eq!(eig == 0, a.stable, "{}", lin.label);
            unstable += usize::from(eig > 0);
            if lin.label.contains("gap") {
                assert!(c.unstable_open_loop >= 1, "{}: {c:?}", lin.label);
            }
        }
        // Both verdicts are exercised.
        assert!(unstable > 0 && unstable < loops.len(), "{unstable} of {}", loops.len());
        // The figure says so in its whole-curve panel.
        let figs = design_figures("maglev-positioning", &maglev("1")).unwrap();
        let nyq = &figs[1].0;
        let count = nyq.panels[1].series.iter().find(|s| s.label.starts_with("−1: N = ")).unwrap();
        assert!(count.label.contains("Z = P − N = ") && !count.label.contains("= 0"), "{}", count.label);
    }

    #[test]
    fn the_bode_plot_marks_the_designs_margins_where_the_curves_cross() {
        let lin = maglev("4");
        let a = analyze_loop(lin.open_loop().unwrap()).unwrap();
        let figs = design_figures("maglev-positioning", &lin).unwrap();
        let names: Vec<&str> = figs.iter().map(|(f, _)| f.name.as_str()).collect();
        assert_eq!(names, ["design-bode-gap-4mm", "design-nyquist-gap-4mm", "design-pz-gap-4mm"]);
        let (bode, axes) = &figs[0];
        assert!(axes.iter().all(|a| a.log_x));
        // The upper-GM segment ends at 0 dB and starts at |L| there = −GM.
        let gm = a
            .phase_crossovers
            .iter()
            .filter(|p| p.gain_margin > 1.0)
            .map(|p| p.gain_margin_db)
            .fold(f64::INFINITY, f64::min);
        let seg = bode.panels[0].series.iter().find(|s| s.label.starts_with("upper GM")).unwrap();
        assert_eq!(seg.y, vec![-gm, 0.0]);
        // The PM segment spans PM degrees and ends on the phase curve, at an
        // odd multiple of 180° below.
        let pm = bode.panels[1].series.iter().find(|s| s.label.starts_with("PM")).unwrap();
        assert!((pm.y[1] - pm.y[0] - a.phase_margin_deg()).abs() < 1e-9);
        assert!(((pm.y[0] + 180.0) / 360.0 - ((pm.y[0] + 180.0) / 360.0).round()).abs() < 1e-9, "{:?}", pm.y);
        // The pole-zero map shows every closed-loop pole (all inside the circle: stable).
        let (pz, _) = &figs[2];
        let poles = pz.panels[0].series.iter().find(|s| s.label.starts_with("closed-loop poles")).unwrap();
        assert_eq!(poles.x.len(), a.closed_loop_poles.len());
        // And every figure renders.
        for (f, ax) in &figs {
            let svg = crate::figures::render_svg_with(f, ax).unwrap();
            assert!(svg.contains("Hz") || svg.contains("Re"), "{}", f.name);
        }
    }
}
