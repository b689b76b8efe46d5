//! What the ledger reads from one run: the run's metrics flattened
//! ([`neuroctl_sim::sweep::flatten`]) and a few observables derived from its trace.
//!
//! ```text
//! cycle_mean_um@K, cycle_std_um@K   eqs. (70)–(71), m = Σ T(k)/n and σ = sqrt(Σ (T(k) − m)²/n)
//!                                   with T = |(x_ref − x, y_ref − y)|, over cycle K of a contour
//!                                   with `reference.window.cycles` (or `reference.circle.turns`) c:
//!                                   the samples with (K−1)·D₁ − T/2 ≤ t < K·D₁ − T/2, D₁ the
//!                                   duration of one cycle, T = `sim.dt_s` — so that cycle 1 is
//!                                   exactly the one-cycle run's metric (round(D₁/T) samples);
//!                                   absent for a cycle the run did not complete (a fault
//!                                   before its end)
//! gain_drift@Nmm                    max over X ∈ {p, i, d} of (max K_X − min K_X) / |K_X(0)| over
//!                                   level N's steady-state window (the last
//!                                   `metrics.settle_window_s` of its hold); absent when it failed
//! hold_rms_first_um@Nmm,            sqrt(mean (r − Y)²) of the true gap Y over the first
//! hold_rms_last_um@Nmm              HOLD_WINDOW_S = 10 s of level N's hold after `metrics.settle_s`,
//!                                   and over its last 10 s: samples with a ≤ t_k < b; only for holds
//!                                   of at least settle + 2 · 10 s (a long hold); absent when it failed
//! ```
//!
//! Like the rest of the shared modules this reads a system only through the
//! registry's interfaces: the resolved scenario's keys (`to_toml`), the
//! trace's named signals and the metrics. An absent value (a fault, a lost
//! level, a cycle not simulated) is `None`.

use std::collections::BTreeMap;

use neuroctl_sim::overrides::get_number;
use neuroctl_sim::system::Scenario;
use neuroctl_sim::trace::{Status, Trace};

/// The observables of a run.
pub fn observe(s: &Scenario, trace: &Trace, metrics: &serde_json::Value) -> BTreeMap<String, Option<f64>> {
    let mut out: BTreeMap<String, Option<f64>> = neuroctl_sim::sweep::flatten(metrics).into_iter().collect();
    let table: toml::Table = s.resolved_table();
    if let (Some((c, d1)), Some(dt)) = (cycle_duration(&table), get_number(&table, "sim.dt_s")) {
        contour_cycles(c, d1, dt, trace, &mut out);
    }
    if table.get("reference").and_then(|r| r.get("positioning")).is_some() {
        gain_drift(&table, trace, metrics, &mut out);
        hold_windows(&table, trace, metrics, &mut out);
    }
    out
}

/// The windows of a long hold (module docs) are this long (s).
pub const HOLD_WINDOW_S: f64 = 10.0;

/// The levels of a positioning table and the staircase's timing:
/// `(levels, t0, ramp, hold)`.
fn staircase(table: &toml::Table) -> Option<(Vec<f64>, f64, f64, f64)> {
    let num = |k: &str| get_number(table, k);
    let levels: Vec<f64> = table
        .get("reference")?
        .get("positioning")?
        .get("levels_mm")?
        .as_array()
        .map(|a| a.iter().filter_map(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64))).collect())?;
    Some((
        levels,
        num("reference.positioning.initial_hold_s")?,
        num("reference.positioning.ramp_s")?,
        num("reference.positioning.hold_s")?,
    ))
}

/// True when `metrics` reports level `level` held.
fn level_held(metrics: &serde_json::Value, level: f64) -> bool {
    metrics
        .get("levels")
        .and_then(|l| l.as_array())
        .is_some_and(|ls| ls.iter().any(|l| l["gap_mm"].as_f64() == Some(level) && l["status"].as_str() == Some("ok")))
}

fn hold_windows(
    table: &toml::Table,
    trace: &Trace,
    metrics: &serde_json::Value,
    out: &mut BTreeMap<String, Option<f64>>,
) {
    let (Some((levels, t0, ramp, hold)), Some(settle)) = (staircase(table), get_number(table, "metrics.settle_s"))
    else {
        return;
    };
    if hold < settle + 2.0 * HOLD_WINDOW_S {
        return;
    }
    let (t, r, y) = (trace.time(), trace.get("ref_gap"), trace.get("gap"));
    let rms = |a: f64, b: f64| -> Option<f64> {
        let (r, y) = (r?, y?);
        let idx: Vec<usize> = (0..t.len()).filter(|&k| t[k] >= a && t[k] < b).collect();
        if idx.is_empty() {
            return None;
        }
        let ms = idx.iter().map(|&k| (r[k] - y[k]).powi(2)).sum::<f64>() / idx.len() as f64;
        Some(1e3 * ms.sqrt())
    };
    for (i, level) in levels.iter().enumerate() {
        let start = t0 + i as f64 * (ramp + hold) + ramp;
        let end = start + hold;
        let held = level_held(metrics, *level) && trace.status == Status::Ok;
        let first = held.then(|| rms(start + settle, start + settle + HOLD_WINDOW_S)).flatten();
        let last = held.then(|| rms(end - HOLD_WINDOW_S, end)).flatten();
        out.insert(format!("hold_rms_first_um@{level}mm"), first);
        out.insert(format!("hold_rms_last_um@{level}mm"), last);
    }
}

/// Eqs. (70)–(71) over samples `lo..hi` of the trace.
fn contour_stats(trace: &Trace, lo: usize, hi: usize) -> Option<(f64, f64)> {
    let (xr, xm, yr, ym) = (trace.get("x_ref")?, trace.get("x")?, trace.get("y_ref")?, trace.get("y")?);
    if hi > xr.len() || lo >= hi {
        return None;
    }
    let t: Vec<f64> = (lo..hi)
        .map(|k| {
            let (a, b) = (xr[k] - xm[k], yr[k] - ym[k]);
            (a * a + b * b).sqrt()
        })
        .collect();
    let n = t.len() as f64;
    let mean = t.iter().sum::<f64>() / n;
    let std = (t.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
    Some((mean, std))
}

/// The number of cycles of a contour and the duration of one (the core's
/// reference contours with one cycle).
fn cycle_duration(table: &toml::Table) -> Option<(f64, f64)> {
    use neuroctl_core::reference::{Circle, Contour, Window};
    let n = |k: &str| get_number(table, k);
    if let Some(c) = n("reference.window.cycles") {
        // Both readings of the window take 10 t per cycle.
        let w = Window {
            segment_time_s: n("reference.window.segment_time_s")?,
            length_m: 0.0,
            cycles: 1.0,
            variant: Default::default(),
        };
        return Some((c, w.duration()));
    }
    let c = n("reference.circle.turns")?;
    let circle = Circle { radius_m: 0.0, omega_rad_s: n("reference.circle.omega_rad_s")?, turns: 1.0 };
    Some((c, circle.duration()))
}

fn contour_cycles(cycles: f64, d1: f64, dt: f64, trace: &Trace, out: &mut BTreeMap<String, Option<f64>>) {
    let c = cycles.floor();
    if !(1.0..=1000.0).contains(&c) || cycles != c || d1.is_nan() || d1 <= 0.0 {
        return;
    }
    let c = c as usize;
    let t = trace.time();
    let last = t.last().copied().unwrap_or(f64::NEG_INFINITY);
    let before = |end: f64| t.iter().take_while(|&&tk| tk < end - 0.5 * dt).count();
    for k in 1..=c {
        let (lo, hi) = (before((k - 1) as f64 * d1), before(k as f64 * d1));
        // A cycle counts only when the run reached its end: a run that
        // faults later keeps the cycles before the fault (the simulation
        // is causal, so they are those of a run that stops there; cycle 1
        // is the one-cycle run's).
        let whole = last + 1.5 * dt >= k as f64 * d1;
        let stats = if whole { contour_stats(trace, lo, hi) } else { None };
        out.insert(format!("cycle_mean_um@{k}"), stats.map(|s| s.0));
        out.insert(format!("cycle_std_um@{k}"), stats.map(|s| s.1));
    }
}

fn gain_drift(
    table: &toml::Table,
    trace: &Trace,
    metrics: &serde_json::Value,
    out: &mut BTreeMap<String, Option<f64>>,
) {
    let num = |k: &str| get_number(table, k);
    let (Some(t0), Some(ramp), Some(hold), Some(window), Some(dt)) = (
        num("reference.positioning.initial_hold_s"),
        num("reference.positioning.ramp_s"),
        num("reference.positioning.hold_s"),
        num("metrics.settle_window_s"),
        num("sim.dt_s"),
    ) else {
        return;
    };
    let levels: Vec<f64> = table["reference"]["positioning"]
        .get("levels_mm")
        .and_then(|l| l.as_array())
        .map(|a| a.iter().filter_map(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64))).collect())
        .unwrap_or_default();
    let t = trace.time();
    let gains: Vec<&[f64]> = ["kp", "ki", "kd"].iter().filter_map(|g| trace.get(g)).collect();
    let reported = metrics.get("levels").and_then(|l| l.as_array());
    for (i, level) in levels.iter().enumerate() {
        // Hold i ends at initial_hold + (i + 1)(ramp + hold) (the staircase of
        // docs/paper-b-maglev.md#experiments).
        let end = t0 + (i + 1) as f64 * (ramp + hold);
        let held = reported.is_some_and(|ls| {
            ls.iter().any(|l| l["gap_mm"].as_f64() == Some(*level) && l["status"].as_str() == Some("ok"))
        });
        let half = 0.5 * dt;
        let value = (held && gains.len() == 3 && !t.is_empty()).then(|| {
            let idx: Vec<usize> = (0..t.len()).filter(|&k| t[k] + half >= end - window && t[k] + half <= end).collect();
            gains
                .iter()
                .map(|g| {
                    let k0 = g[0].abs();
                    let (lo, hi) =
                        idx.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &k| (a.min(g[k]), b.max(g[k])));
                    if idx.is_empty() || k0 == 0.0 {
                        0.0
                    } else {
                        (hi - lo) / k0
                    }
                })
                .fold(0.0, f64::max)
        });
        out.insert(format!("gain_drift@{level}mm"), value);
    }
}
