//! Paper B's metric (docs/paper-b-maglev.md#metric): the **steady-state
//! maximum squared error**, `max (r − y)²` in mm² over the settled part of
//! each hold (positioning: the last `settle_window_s` of each hold) or over
//! the last whole sine periods after `lead_s + settle_s`.
//!
//! **Which y.** `ss_max_sq_err_mm2` uses the gap the controller measures,
//! the trace column `gap_measured` = eq. (42) applied to the ADC voltage
//! (noise and quantization included), *before* the controller's own eq. (41)
//! filter: it is the position the paper's PC records from its sensor, the
//! only one the paper could plot, and it does not depend on a filter
//! cutoff the paper does not give. `ss_max_sq_err_true_mm2` is the same
//! maximum on the true gap, which only the simulation knows.
//!
//! **Held.** A level (or the sine) is `failed` with its reason — the paper's
//! "N/A" — when, in its window, judged on the *true* gap (whether the ball
//! is held is a physical fact, and must not flip with a noise draw):
//!
//! 1. the run faulted (`failure = "fault"`);
//! 2. the ball is within `contact_margin_mm` of the magnet (`"magnet"`) or
//!    of the floor (`"floor"`) — a contact after the settling time;
//! 3. |r − y| exceeds `fail_bound_mm` (`"bound"`);
//! 4. the peak-to-peak excursion of y − r over the window exceeds
//!    `limit_cycle_pp_mm` (`"limit-cycle"`): a sustained oscillation, even
//!    one that stays inside the bound.
//!
//! A failed level has `null` errors and `null` step metrics (overshoot,
//! rise and settling times, IAE, ISE: a level that was not held has no step
//! response to measure); `peak_to_peak_mm` is reported whenever the window
//! has samples, so the verdict can be re-judged with another bound.
//!
//! **Mechanism** (`rbf-pid` only, `null` for fixed gains): over each whole
//! hold [start, end] (the sine: its window), the means of the identified
//! Jacobian J and of the plant's true one-step sensitivity ∂ỹ(k)/∂ũ(k−1)
//! (trace column `sensitivity_true`), their ratio, and the means of the
//! gain law's drive terms e·x_p, e·x_i = e², e·x_d (e = r − ỹ, ỹ the
//! filtered measurement, x_p = e(k) − e(k−1), x_d = e(k) − 2e(k−1) + e(k−2)):
//! with J > 0 each gain drifts as η_X · J · ⟨e·x_X⟩ per sample.

use serde::Serialize;

use super::reference::positioning;
use super::scenario::{MaglevReference, MaglevScenario};
use neuroctl_analysis::step_info::{step_metrics, StepMetrics};
use neuroctl_sim::trace::{Status, Trace};

/// The gain law's drive over a stretch of a run (module docs, "Mechanism").
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Mechanism {
    /// Samples averaged.
    pub samples: usize,
    /// ⟨J⟩, the identified Jacobian (mm/V).
    pub jacobian_mean_mm_per_v: f64,
    /// ⟨∂ỹ(k)/∂ũ(k−1)⟩, the plant's true one-step sensitivity (mm/V).
    pub sensitivity_true_mean_mm_per_v: f64,
    /// ⟨J⟩ / ⟨true sensitivity⟩.
    pub jacobian_ratio: f64,
    /// ⟨e·x_p⟩ (mm²): k_p drifts as η_P J ⟨e·x_p⟩ per sample.
    pub mean_e_xp_mm2: f64,
    /// ⟨e·x_i⟩ = ⟨e²⟩ (mm²).
    pub mean_e_xi_mm2: f64,
    /// ⟨e·x_d⟩ (mm²).
    pub mean_e_xd_mm2: f64,
    /// rms of the identifier's error e_m (mm).
    pub identifier_error_rms_mm: f64,
    /// k_p at the end over k_p at the start of the stretch.
    pub kp_ratio: f64,
    /// k_i at the end over k_i at the start.
    pub ki_ratio: f64,
    /// k_d at the end over k_d at the start.
    pub kd_ratio: f64,
}

/// One positioning level's result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LevelMetric {
    /// The level (mm).
    pub gap_mm: f64,
    /// "ok" or "failed".
    pub status: &'static str,
    /// Why it failed, in words; `None` when ok.
    pub reason: Option<String>,
    /// Why it failed, as a key: "fault", "magnet", "floor", "bound",
    /// "limit-cycle", "no-samples"; `None` when ok.
    pub failure: Option<&'static str>,
    /// max (r − y)² over the window, y the measured gap (mm²); `None` when failed.
    pub ss_max_sq_err_mm2: Option<f64>,
    /// max (r − y)² over the window, y the true gap (mm²); `None` when failed.
    pub ss_max_sq_err_true_mm2: Option<f64>,
    /// max − min of y − r over the window, true gap (mm).
    pub peak_to_peak_mm: Option<f64>,
    /// The gain law's drive over the whole hold; `None` for fixed gains.
    pub mechanism: Option<Mechanism>,
    /// The step from the previous level to this one, over the ramp and the
    /// hold, on the true gap ([`neuroctl_analysis::step_info`]): `overshoot_pct`,
    /// `rise_time_s`, `settling_time_s`, `iae` (mm·s), `ise` (mm²·s);
    /// all `null` for a failed level (a faulted run's included): a level
    /// that was not held has no step response to measure.
    #[serde(flatten)]
    pub step: StepMetrics,
}

/// The metrics of a maglev run.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum MaglevMetrics {
    /// Positioning: one entry per level, in the order 7 … 1 mm.
    Positioning {
        /// The levels.
        levels: Vec<LevelMetric>,
    },
    /// Sine tracking.
    Sine {
        /// The sine frequency (Hz).
        freq_hz: f64,
        /// "ok" or "failed".
        status: &'static str,
        /// Why it failed.
        reason: Option<String>,
        /// Why it failed, as a key (as [`LevelMetric::failure`]).
        failure: Option<&'static str>,
        /// max (r − y)² over the last whole periods, measured gap (mm²).
        ss_max_sq_err_mm2: Option<f64>,
        /// The same on the true gap (mm²).
        ss_max_sq_err_true_mm2: Option<f64>,
        /// max − min of y − r over the window, true gap (mm).
        peak_to_peak_mm: Option<f64>,
        /// Number of whole periods measured.
        periods: u32,
        /// The gain law's drive over the window; `None` for fixed gains.
        mechanism: Option<Mechanism>,
    },
}

/// A window's verdict.
#[derive(Debug, Clone, PartialEq)]
pub struct Judged {
    /// `Ok((measured, true))` max squared errors, or `Err((failure key, reason))`.
    pub result: Result<(f64, f64), (&'static str, String)>,
    /// max − min of y − r (true gap) over the window's samples.
    pub peak_to_peak_mm: Option<f64>,
}

/// The indices of the samples in `[t0, t1]`: t_k + T/2 inside it. The
/// trace's clock t_k = k T never decreases, and neither does t_k + T/2
/// (rounded addition is monotone), so those samples are one run of
/// indices, found by two binary searches instead of a scan of the trace.
fn indices(t: &[f64], half_dt: f64, t0: f64, t1: f64) -> std::ops::Range<usize> {
    let start = t.partition_point(|&tk| tk + half_dt < t0);
    let end = t.partition_point(|&tk| tk + half_dt <= t1);
    start..end.max(start)
}

/// Judges the window `[t0, t1]` of a trace (module docs, "Held").
pub fn judge(trace: &Trace, s: &MaglevScenario, t0: f64, t1: f64) -> Judged {
    let fail = |key, why: String| Judged { result: Err((key, why)), peak_to_peak_mm: None };
    if let Status::Fault { .. } = trace.status {
        return fail("fault", format!("run faulted: {}", trace.status.fault_message().unwrap_or_default()));
    }
    let t = trace.time();
    let (Some(r), Some(y), Some(ym)) = (trace.get("ref_gap"), trace.get("gap"), trace.get("gap_measured")) else {
        return fail("no-samples", "trace lacks ref_gap, gap or gap_measured".into());
    };
    let m = &s.metrics;
    let floor = s.plant.floor_mm;
    let (mut worst, mut worst_true) = (0.0f64, 0.0f64);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut first_failure: Option<(&'static str, String)> = None;
    let mut count = 0usize;
    for k in indices(t, 0.5 * s.sim.dt_s, t0, t1) {
        count += 1;
        let d = y[k] - r[k];
        lo = lo.min(d);
        hi = hi.max(d);
        if first_failure.is_none() {
            if y[k] >= floor - m.contact_margin_mm {
                first_failure = Some(("floor", format!("ball on the floor at t = {:.3} s", t[k])));
            } else if y[k] <= m.contact_margin_mm {
                first_failure = Some(("magnet", format!("ball stuck to the magnet at t = {:.3} s", t[k])));
            } else if d.abs() > m.fail_bound_mm {
                first_failure = Some((
                    "bound",
                    format!("|r − y| = {:.3} mm > {} mm at t = {:.3} s", d.abs(), m.fail_bound_mm, t[k]),
                ));
            }
        }
        let em = r[k] - ym[k];
        worst = worst.max(em * em);
        worst_true = worst_true.max(d * d);
    }
    if count == 0 {
        return fail("no-samples", "the window holds no samples".into());
    }
    let pp = hi - lo;
    if first_failure.is_none() && pp > m.limit_cycle_pp_mm {
        first_failure = Some((
            "limit-cycle",
            format!("limit cycle: y − r spans {pp:.3} mm peak to peak > {} mm", m.limit_cycle_pp_mm),
        ));
    }
    Judged { result: first_failure.map_or(Ok((worst, worst_true)), Err), peak_to_peak_mm: Some(pp) }
}

/// The gain law's drive over `[t0, t1]` (module docs, "Mechanism"); `None`
/// without the trace columns or with fewer than three samples.
pub fn mechanism(trace: &Trace, s: &MaglevScenario, t0: f64, t1: f64) -> Option<Mechanism> {
    let t = trace.time();
    let col = |n| trace.get(n);
    let (r, yf, j, st, em) =
        (col("ref_gap")?, col("gap_filtered")?, col("jacobian")?, col("sensitivity_true")?, col("identifier_error")?);
    let (kp, ki, kd) = (col("kp")?, col("ki")?, col("kd")?);
    // From the third sample on: x_d needs e(k − 2).
    let window = indices(t, 0.5 * s.sim.dt_s, t0, t1);
    let idx = window.start.max(2)..window.end;
    if idx.len() < 3 {
        return None;
    }
    let (first, last) = (idx.start, idx.end - 1);
    let n = idx.len() as f64;
    let e = |k: usize| r[k] - yf[k];
    let mean = |f: &dyn Fn(usize) -> f64| idx.clone().map(f).sum::<f64>() / n;
    let jm = mean(&|k| j[k]);
    let sm = mean(&|k| st[k]);
    let ratio = |a: &[f64]| if a[first] != 0.0 { a[last] / a[first] } else { f64::NAN };
    Some(Mechanism {
        samples: idx.len(),
        jacobian_mean_mm_per_v: jm,
        sensitivity_true_mean_mm_per_v: sm,
        jacobian_ratio: jm / sm,
        mean_e_xp_mm2: mean(&|k| e(k) * (e(k) - e(k - 1))),
        mean_e_xi_mm2: mean(&|k| e(k) * e(k)),
        mean_e_xd_mm2: mean(&|k| e(k) * (e(k) - 2.0 * e(k - 1) + e(k - 2))),
        identifier_error_rms_mm: mean(&|k| em[k] * em[k]).sqrt(),
        kp_ratio: ratio(kp),
        ki_ratio: ratio(ki),
        kd_ratio: ratio(kd),
    })
}

/// The step metrics of the step from `from_mm` to `to_mm` over `[t0, t1]`
/// (the ramp into the level and its hold) on the true gap; none for a
/// faulted run (module docs of [`neuroctl_analysis::step_info`]).
pub fn level_step(trace: &Trace, s: &MaglevScenario, t0: f64, t1: f64, from_mm: f64, to_mm: f64) -> StepMetrics {
    if let Status::Fault { .. } = trace.status {
        return StepMetrics::NONE;
    }
    let (Some(r), Some(y)) = (trace.get("ref_gap"), trace.get("gap")) else { return StepMetrics::NONE };
    let t = trace.time();
    let w = indices(t, 0.5 * s.sim.dt_s, t0, t1);
    step_metrics(&t[w.clone()], &y[w.clone()], &r[w], t0, from_mm, to_mm, s.sim.dt_s)
}

/// A window's verdict as the fields of [`LevelMetric`] and
/// [`MaglevMetrics::Sine`] carry it.
struct Verdict {
    status: &'static str,
    reason: Option<String>,
    failure: Option<&'static str>,
    ss_max_sq_err_mm2: Option<f64>,
    ss_max_sq_err_true_mm2: Option<f64>,
}

impl Judged {
    /// "ok" with both errors, or "failed" with the reason and its key.
    fn verdict(&self) -> Verdict {
        match &self.result {
            Ok((measured, true_gap)) => Verdict {
                status: "ok",
                reason: None,
                failure: None,
                ss_max_sq_err_mm2: Some(*measured),
                ss_max_sq_err_true_mm2: Some(*true_gap),
            },
            Err((key, why)) => Verdict {
                status: "failed",
                reason: Some(why.clone()),
                failure: Some(*key),
                ss_max_sq_err_mm2: None,
                ss_max_sq_err_true_mm2: None,
            },
        }
    }
}

/// The metrics of `trace`, a run of `s`; `tuned` adds the mechanism
/// (the controller adapts its gains).
pub fn maglev_metrics(s: &MaglevScenario, trace: &Trace, tuned: bool) -> MaglevMetrics {
    let faulted = matches!(trace.status, Status::Fault { .. });
    let mech = |t0, t1| if tuned && !faulted { mechanism(trace, s, t0, t1) } else { None };
    match &s.reference {
        MaglevReference::Positioning(p) => {
            let (_, holds) = positioning(p);
            let levels = holds
                .iter()
                .enumerate()
                .map(|(i, h)| {
                    // The step starts where the previous hold (or the initial hold) ends.
                    let (from_mm, from_s) = if i == 0 {
                        (p.start_mm, p.initial_hold_s)
                    } else {
                        (holds[i - 1].level_mm, holds[i - 1].end_s)
                    };
                    let j = judge(trace, s, h.end_s - s.metrics.settle_window_s, h.end_s);
                    let v = j.verdict();
                    // A lost level has no step response: no step metrics.
                    let step = if j.result.is_ok() {
                        level_step(trace, s, from_s, h.end_s, from_mm, h.level_mm)
                    } else {
                        StepMetrics::NONE
                    };
                    LevelMetric {
                        gap_mm: h.level_mm,
                        status: v.status,
                        reason: v.reason,
                        failure: v.failure,
                        ss_max_sq_err_mm2: v.ss_max_sq_err_mm2,
                        ss_max_sq_err_true_mm2: v.ss_max_sq_err_true_mm2,
                        peak_to_peak_mm: j.peak_to_peak_mm,
                        mechanism: mech(h.start_s, h.end_s),
                        step,
                    }
                })
                .collect();
            MaglevMetrics::Positioning { levels }
        }
        MaglevReference::Sine(c) => {
            let end = s.sim.duration_s;
            let start = c.lead_s + s.metrics.settle_s;
            let periods = ((end - start) * c.freq_hz + 1e-9).floor().max(0.0) as u32;
            let t0 = end - periods as f64 / c.freq_hz;
            let j = judge(trace, s, t0, end);
            let v = j.verdict();
            MaglevMetrics::Sine {
                freq_hz: c.freq_hz,
                status: v.status,
                reason: v.reason,
                failure: v.failure,
                ss_max_sq_err_mm2: v.ss_max_sq_err_mm2,
                ss_max_sq_err_true_mm2: v.ss_max_sq_err_true_mm2,
                peak_to_peak_mm: j.peak_to_peak_mm,
                periods,
                mechanism: mech(t0, end),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::COLUMNS;
    use neuroctl_sim::system::Scenario;

    #[test]
    fn the_window_indices_are_exactly_the_samples_whose_midpoint_lies_in_it() {
        // The definition, by a scan; the binary searches must agree on
        // every window, including edges on a sample, one ulp either side of
        // it, empty, reversed and beyond the trace.
        let dt = 1e-3;
        let t: Vec<f64> = (0..5000).map(|k| k as f64 * dt).collect();
        let scan = |t0: f64, t1: f64| -> Vec<usize> {
            (0..t.len()).filter(|&k| t[k] + 0.5 * dt >= t0 && t[k] + 0.5 * dt <= t1).collect()
        };
        let mut edges = vec![-1.0, 0.0, 0.0005, 1.2345, 2.5, 4.9995, 5.0, 7.0];
        for k in [0usize, 1, 17, 2500, 4998, 4999] {
            let m = t[k] + 0.5 * dt;
            edges.extend([m, f64::from_bits(m.to_bits() + 1), f64::from_bits(m.to_bits().saturating_sub(1))]);
        }
        for &t0 in &edges {
            for &t1 in &edges {
                assert_eq!(indices(&t, 0.5 * dt, t0, t1).collect::<Vec<_>>(), scan(t0, t1), "[{t0}, {t1}]");
            }
        }
    }

    /// A one-level staircase: 7 mm held 1 s after a 0.5 s ramp, window the
    /// last 0.5 s: samples k = 1500 … 1999 (t_k + T/2 in [1.5, 2.0]).
    fn scenario() -> MaglevScenario {
        let text = "[meta]\nname = \"t\"\nsystem = \"maglev\"\ncontroller = \"pid\"\n[sim]\nduration_s = 3.0\n\
                    [reference.positioning]\ninitial_hold_s = 0.5\nlevels_mm = [7.0]\nramp_s = 0.0\nhold_s = 1.5\n\
                    descent_s = 1.0\n[metrics]\nsettle_window_s = 0.5\n";
        Scenario::parse(&crate::OWN, "test", text, &[]).unwrap().downcast::<MaglevScenario>().unwrap().clone()
    }

    const FIRST_IN: usize = 1500;
    const LAST_IN: usize = 1999;

    /// A trace holding 7 mm exactly, with `edit(k, row)` applied per sample.
    fn trace(s: &MaglevScenario, edit: impl Fn(usize, &mut [f64])) -> Trace {
        let mut t = Trace::new(&COLUMNS);
        let n = s.sim.samples();
        let idx = |name: &str| COLUMNS.iter().position(|(c, _)| *c == name).unwrap();
        for k in 0..n {
            let mut row = vec![0.0; COLUMNS.len()];
            for c in ["ref_gap", "gap", "gap_measured", "gap_filtered"] {
                row[idx(c)] = 7.0;
            }
            edit(k, &mut row);
            t.push(k as f64 * s.sim.dt_s, &row);
        }
        t
    }

    fn col(name: &str) -> usize {
        COLUMNS.iter().position(|(c, _)| *c == name).unwrap()
    }

    fn level(s: &MaglevScenario, t: &Trace) -> LevelMetric {
        match maglev_metrics(s, t, false) {
            MaglevMetrics::Positioning { levels } => levels[0].clone(),
            m => panic!("{m:?}"),
        }
    }

    #[test]
    fn a_spike_counts_exactly_when_its_sample_is_inside_the_window() {
        let s = scenario();
        let spike = |at: usize, dy: f64| {
            let t = trace(&s, |k, row| {
                if k == at {
                    row[col("gap")] += dy;
                    row[col("gap_measured")] += dy;
                }
            });
            level(&s, &t)
        };
        let beyond = 1.2 * s.metrics.fail_bound_mm;
        // Beyond the bound: fails only inside the window.
        for (at, inside) in [(FIRST_IN - 1, false), (FIRST_IN, true), (LAST_IN, true), (LAST_IN + 1, false)] {
            let l = spike(at, beyond);
            assert_eq!(l.status == "failed", inside, "sample {at}: {l:?}");
            if inside {
                assert_eq!(l.failure, Some("bound"));
            }
        }
        // Inside the bound (and the limit-cycle bound): the maximum is the spike's.
        let small = 0.2 * s.metrics.limit_cycle_pp_mm;
        for (at, inside) in [(FIRST_IN - 1, false), (FIRST_IN, true), (LAST_IN, true), (LAST_IN + 1, false)] {
            let l = spike(at, small);
            let want = if inside { small * small } else { 0.0 };
            assert_eq!(l.status, "ok");
            assert!((l.ss_max_sq_err_mm2.unwrap() - want).abs() < 1e-15, "sample {at}: {l:?}");
            assert!((l.ss_max_sq_err_true_mm2.unwrap() - want).abs() < 1e-15);
        }
    }

    #[test]
    fn the_metric_is_on_the_measured_gap_and_its_twin_on_the_true_gap() {
        let s = scenario();
        let t = trace(&s, |k, row| {
            if k == FIRST_IN + 10 {
                row[col("gap_measured")] += 0.03;
            }
            if k == FIRST_IN + 20 {
                row[col("gap")] += 0.01;
            }
        });
        let l = level(&s, &t);
        assert!((l.ss_max_sq_err_mm2.unwrap() - 0.03f64.powi(2)).abs() < 1e-15);
        assert!((l.ss_max_sq_err_true_mm2.unwrap() - 0.01f64.powi(2)).abs() < 1e-15);
        // A wild measurement does not fail a held ball: the verdict is on the true gap.
        let t = trace(&s, |k, row| {
            if k == FIRST_IN + 10 {
                row[col("gap_measured")] += 2.0;
            }
        });
        assert_eq!(level(&s, &t).status, "ok");
    }

    #[test]
    fn an_oscillation_inside_the_bound_fails_when_its_peak_to_peak_exceeds_the_limit_cycle_bound() {
        let s = scenario();
        let bound = s.metrics.limit_cycle_pp_mm;
        assert!(bound < s.metrics.fail_bound_mm);
        let osc = |pp: f64| {
            let t = trace(&s, |k, row| {
                let d = 0.5 * pp * (2.0 * std::f64::consts::PI * 20.0 * k as f64 * 1e-3).sin().signum();
                row[col("gap")] += d;
                row[col("gap_measured")] += d;
            });
            level(&s, &t)
        };
        let l = osc(0.98 * bound);
        assert_eq!(l.status, "ok", "{l:?}");
        assert!((l.peak_to_peak_mm.unwrap() - 0.98 * bound).abs() < 1e-12);
        let l = osc(1.02 * bound);
        assert_eq!((l.status, l.failure), ("failed", Some("limit-cycle")), "{l:?}");
        assert!(l.ss_max_sq_err_mm2.is_none() && l.reason.unwrap().contains("limit cycle"));
    }

    #[test]
    fn a_contact_fails_the_level_only_after_the_settling_time() {
        let s = scenario();
        let at_magnet = |at: usize| {
            let t = trace(&s, |k, row| {
                if k == at {
                    row[col("gap")] = 0.5 * s.metrics.contact_margin_mm;
                }
            });
            level(&s, &t)
        };
        assert_eq!(at_magnet(FIRST_IN - 1).status, "ok");
        let l = at_magnet(FIRST_IN);
        assert_eq!((l.status, l.failure), ("failed", Some("magnet")), "{l:?}");
        let t = trace(&s, |k, row| {
            if k == LAST_IN {
                row[col("gap")] = s.plant.floor_mm;
            }
        });
        assert_eq!(level(&s, &t).failure, Some("floor"));
    }

    #[test]
    fn the_drive_terms_of_a_sampled_sine_error_have_their_analytic_means() {
        // e(k) = A sin(ωk): ⟨e·x_p⟩ = A²(1 − cos ω)/2 > 0,
        // ⟨e·x_d⟩ = A² cos ω (cos ω − 1) < 0, ⟨e²⟩ = A²/2 (whole periods).
        let s = scenario();
        let (amp, w) = (0.01, 2.0 * std::f64::consts::PI / 50.0);
        let t = trace(&s, |k, row| {
            row[col("gap_filtered")] = 7.0 - amp * (w * k as f64).sin();
            row[col("jacobian")] = 0.2;
            row[col("sensitivity_true")] = 0.001;
            row[col("kp")] = 1.0 + k as f64 * 1e-3;
            row[col("ki")] = 1.0;
            row[col("kd")] = 1.0;
        });
        let m = mechanism(&t, &s, 1.0, 2.0).unwrap();
        let a2 = amp * amp;
        const MEAN_TOLERANCE: f64 = 1e-12;
        assert!((m.mean_e_xp_mm2 - 0.5 * a2 * (1.0 - w.cos())).abs() < MEAN_TOLERANCE, "{m:?}");
        assert!((m.mean_e_xd_mm2 - a2 * w.cos() * (w.cos() - 1.0)).abs() < MEAN_TOLERANCE, "{m:?}");
        assert!((m.mean_e_xi_mm2 - 0.5 * a2).abs() < MEAN_TOLERANCE, "{m:?}");
        assert!((m.jacobian_ratio - 200.0).abs() < 1e-9);
        assert!(m.kp_ratio > 1.0 && m.ki_ratio == 1.0);
    }

    #[test]
    fn a_level_carries_the_step_metrics_of_its_step_from_the_start_on_the_true_gap() {
        // The ball drops from the 8 mm start to 7 mm as a first-order lag from
        // t = 0.5 s (the end of the initial hold; no ramp): rise τ ln 9,
        // settling τ ln 50 (2 % of the 1 mm step), no overshoot, IAE ≈ τ.
        let s = scenario();
        let tau = 0.05;
        let gap = |k: usize| {
            let t = k as f64 * s.sim.dt_s;
            if t < 0.5 {
                8.0
            } else {
                7.0 + (-(t - 0.5) / tau).exp()
            }
        };
        let t = trace(&s, |k, row| {
            row[col("gap")] = gap(k);
            // The measured gap is not the one the step metrics use.
            row[col("gap_measured")] = gap(k) + if k % 2 == 0 { 0.1 } else { -0.1 };
        });
        let l = level(&s, &t);
        const ONE_SAMPLE: f64 = 1.0e-3;
        assert!((l.step.rise_time_s.unwrap() - tau * 9f64.ln()).abs() <= 2.0 * ONE_SAMPLE, "{l:?}");
        assert!((l.step.settling_time_s.unwrap() - tau * 50f64.ln()).abs() <= ONE_SAMPLE, "{l:?}");
        assert_eq!(l.step.overshoot_pct, Some(0.0));
        assert!((l.step.iae.unwrap() - tau).abs() < ONE_SAMPLE, "{l:?}");
        assert!((l.step.ise.unwrap() - 0.5 * tau).abs() < ONE_SAMPLE, "{l:?}");
        // In result.json the fields sit on the level itself.
        let v = serde_json::to_value(&l).unwrap();
        for k in ["overshoot_pct", "rise_time_s", "settling_time_s", "iae", "ise"] {
            assert!(v[k].is_number(), "{k}: {v}");
        }
    }

    #[test]
    fn a_lost_level_carries_no_step_metrics() {
        // The same first-order step, held, has every step metric; with the
        // ball at the magnet for one sample of the window the level is lost
        // and has none (the response it would measure is not a held step).
        let s = scenario();
        let gap = |k: usize| if k < 500 { 8.0 } else { 7.0 + (-((k - 500) as f64) * s.sim.dt_s / 0.05).exp() };
        let held = level(&s, &trace(&s, |k, row| row[col("gap")] = gap(k)));
        assert_eq!(held.status, "ok", "{held:?}");
        let lost = level(
            &s,
            &trace(&s, |k, row| {
                row[col("gap")] = if k == LAST_IN { 0.5 * s.metrics.contact_margin_mm } else { gap(k) };
            }),
        );
        assert_eq!((lost.status, lost.failure), ("failed", Some("magnet")), "{lost:?}");
        let fields = |l: &LevelMetric| {
            [l.step.overshoot_pct, l.step.rise_time_s, l.step.settling_time_s, l.step.iae, l.step.ise]
        };
        assert!(fields(&held).iter().all(Option::is_some), "{held:?}");
        assert!(fields(&lost).iter().all(Option::is_none), "{lost:?}");
        let v = serde_json::to_value(&lost).unwrap();
        for k in ["overshoot_pct", "rise_time_s", "settling_time_s", "iae", "ise"] {
            assert!(v[k].is_null(), "{k}: {v}");
        }
    }

    #[test]
    fn each_level_after_the_first_steps_from_the_previous_level_at_the_end_of_its_hold() {
        // 7 mm held over [0.5, 2.0] s, then 5 mm over [2.0, 3.5] s (no ramps).
        // The ball follows each step as a first-order lag from the end of the
        // previous hold: the second level's step is 7 → 5 mm from 2.0 s, so
        // rise τ ln 9, settling τ ln 50, no overshoot, IAE 2τ, ISE 4τ/2.
        let text = "[meta]\nname = \"t\"\nsystem = \"maglev\"\ncontroller = \"pid\"\n[sim]\nduration_s = 4.5\n\
                    [reference.positioning]\ninitial_hold_s = 0.5\nlevels_mm = [7.0, 5.0]\nramp_s = 0.0\nhold_s = 1.5\n\
                    descent_s = 1.0\n[metrics]\nsettle_window_s = 0.5\n";
        let s = Scenario::parse(&crate::OWN, "test", text, &[]).unwrap().downcast::<MaglevScenario>().unwrap().clone();
        let tau = 0.05;
        let lag = |t: f64, t0: f64, from: f64, to: f64| to + (from - to) * (-(t - t0) / tau).exp();
        let gap = |k: usize| {
            let t = k as f64 * s.sim.dt_s;
            if t < 0.5 {
                8.0
            } else if t < 2.0 {
                lag(t, 0.5, 8.0, 7.0)
            } else {
                lag(t, 2.0, lag(2.0, 0.5, 8.0, 7.0), 5.0)
            }
        };
        let (r, _) = positioning(match &s.reference {
            MaglevReference::Positioning(p) => p,
            _ => unreachable!(),
        });
        let t = trace(&s, |k, row| {
            for c in ["ref_gap", "gap", "gap_measured", "gap_filtered"] {
                row[col(c)] = if c == "ref_gap" { r.at(k as f64 * s.sim.dt_s) } else { gap(k) };
            }
        });
        let MaglevMetrics::Positioning { levels } = maglev_metrics(&s, &t, false) else { panic!() };
        assert_eq!(levels.iter().map(|l| (l.gap_mm, l.status)).collect::<Vec<_>>(), [(7.0, "ok"), (5.0, "ok")]);
        let l = &levels[1];
        const ONE_SAMPLE: f64 = 1.0e-3;
        assert!((l.step.rise_time_s.unwrap() - tau * 9f64.ln()).abs() <= 2.0 * ONE_SAMPLE, "{l:?}");
        assert!((l.step.settling_time_s.unwrap() - tau * 50f64.ln()).abs() <= ONE_SAMPLE, "{l:?}");
        assert_eq!(l.step.overshoot_pct, Some(0.0));
        assert!((l.step.iae.unwrap() - 2.0 * tau).abs() < 2.0 * ONE_SAMPLE, "{l:?}");
        assert!((l.step.ise.unwrap() - 2.0 * tau).abs() < 4.0 * ONE_SAMPLE, "{l:?}");
    }

    #[test]
    fn a_faulted_run_has_no_values_and_says_so() {
        let s = scenario();
        let mut t = trace(&s, |_, _| {});
        t.status = neuroctl_sim::trace::Status::Fault { reason: "x".into(), t_s: 1.0, sample: 1000 };
        let l = level(&s, &t);
        assert_eq!((l.status, l.failure), ("failed", Some("fault")));
        assert!(l.ss_max_sq_err_mm2.is_none() && l.ss_max_sq_err_true_mm2.is_none() && l.peak_to_peak_mm.is_none());
        assert_eq!(l.step, neuroctl_analysis::step_info::StepMetrics::NONE);
    }

    /// A one-level staircase trace at 7 mm with `d(k)` added to both the
    /// true and the measured gap.
    fn offset(s: &MaglevScenario, d: impl Fn(usize) -> f64) -> Trace {
        trace(s, |k, row| {
            row[col("gap")] += d(k);
            row[col("gap_measured")] += d(k);
        })
    }

    #[test]
    fn the_fail_bound_is_strict_and_counts_either_sign() {
        // The limit-cycle bound out of the way: only |r − y| > fail_bound_mm fails.
        let mut s = scenario();
        s.metrics.limit_cycle_pp_mm = 10.0;
        let b = s.metrics.fail_bound_mm;
        assert_eq!(7.0 + b - 7.0, b, "the spike below is exactly the bound");
        for sign in [1.0, -1.0] {
            let l = level(&s, &offset(&s, |k| if k == FIRST_IN + 7 { sign * b } else { 0.0 }));
            assert_eq!(l.status, "ok", "exactly at the bound holds: {l:?}");
            assert!((l.ss_max_sq_err_mm2.unwrap() - b * b).abs() < 1e-15);
            let l = level(&s, &offset(&s, |k| if k == FIRST_IN + 7 { sign * (b + 1e-9) } else { 0.0 }));
            assert_eq!((l.status, l.failure), ("failed", Some("bound")), "{l:?}");
            assert!(l.reason.unwrap().contains("t = 1.507 s"));
        }
    }

    #[test]
    fn the_limit_cycle_bound_is_strict_and_judged_inside_the_window_only() {
        let s = scenario();
        let half = 0.5 * s.metrics.limit_cycle_pp_mm;
        // ±half alternating: peak to peak exactly the bound (all exact in binary).
        assert_eq!((7.0 + half) - (7.0 - half), s.metrics.limit_cycle_pp_mm);
        let square = |amp: f64| move |k: usize| if k.is_multiple_of(2) { amp } else { -amp };
        let l = level(&s, &offset(&s, square(half)));
        assert_eq!(l.status, "ok", "{l:?}");
        assert_eq!(l.peak_to_peak_mm, Some(s.metrics.limit_cycle_pp_mm));
        let l = level(&s, &offset(&s, square(half * (1.0 + 1e-9))));
        assert_eq!((l.status, l.failure), ("failed", Some("limit-cycle")), "{l:?}");
        // A cycle of twice the bound that ends before the window does not count,
        // nor one that starts after it.
        let wide = square(2.0 * half);
        let l = level(&s, &offset(&s, |k| if k < FIRST_IN { wide(k) } else { 0.0 }));
        assert_eq!((l.status, l.peak_to_peak_mm), ("ok", Some(0.0)), "{l:?}");
        let l = level(&s, &offset(&s, |k| if k > LAST_IN { wide(k) } else { 0.0 }));
        assert_eq!((l.status, l.peak_to_peak_mm), ("ok", Some(0.0)), "{l:?}");
        // The peak to peak is of y − r, not of |y − r|: +half and −half span 2·half.
        let l = level(
            &s,
            &offset(&s, |k| {
                if k == FIRST_IN {
                    half
                } else if k == LAST_IN {
                    -half
                } else {
                    0.0
                }
            }),
        );
        assert_eq!(l.peak_to_peak_mm, Some(2.0 * half));
    }

    #[test]
    fn the_contact_margins_are_inclusive_and_the_earliest_failure_is_the_one_reported() {
        let s = scenario();
        let m = s.metrics.contact_margin_mm;
        let at = |k0: usize, y: f64| {
            level(
                &s,
                &trace(&s, |k, row| {
                    if k == k0 {
                        row[col("gap")] = y
                    }
                }),
            )
        };
        // Within the margin of the magnet: "magnet"; just outside it the ball
        // is merely far from 7 mm: "bound".
        assert_eq!(at(FIRST_IN, m).failure, Some("magnet"));
        assert_eq!(at(FIRST_IN, m + 1e-9).failure, Some("bound"));
        // The floor likewise.
        let floor = s.plant.floor_mm - m;
        assert_eq!(at(LAST_IN, floor).failure, Some("floor"));
        assert_eq!(at(LAST_IN, floor - 1e-9).failure, Some("bound"));
        // Outside the window neither counts.
        assert_eq!(at(LAST_IN + 1, 0.0).status, "ok");
        assert_eq!(at(FIRST_IN - 1, s.plant.floor_mm).status, "ok");
        // Two failures: the first in time is reported.
        let t = trace(&s, |k, row| {
            if k == FIRST_IN + 3 {
                row[col("gap")] = 7.9;
            }
            if k == FIRST_IN + 5 {
                row[col("gap")] = 0.0;
            }
        });
        let l = level(&s, &t);
        assert_eq!(l.failure, Some("bound"));
        assert!(l.reason.unwrap().contains("t = 1.503 s"));
        // A failed level has no errors, but its peak to peak.
        assert!(l.ss_max_sq_err_mm2.is_none() && l.ss_max_sq_err_true_mm2.is_none());
        assert!((l.peak_to_peak_mm.unwrap() - 7.9).abs() < 1e-12);
    }

    /// A sine scenario of `duration_s` at `freq_hz`, lead and settling 0.5 s each.
    fn sine_scenario(freq_hz: f64, duration_s: f64) -> MaglevScenario {
        let text = format!(
            "[meta]\nname = \"t\"\nsystem = \"maglev\"\ncontroller = \"pid\"\n[sim]\nduration_s = {duration_s}\n\
             [reference.sine]\nfreq_hz = {freq_hz}\nlead_s = 0.5\n[metrics]\nsettle_s = 0.5\n"
        );
        Scenario::parse(&crate::OWN, "test", &text, &[]).unwrap().downcast::<MaglevScenario>().unwrap().clone()
    }

    fn sine_metric(s: &MaglevScenario, t: &Trace, tuned: bool) -> (u32, &'static str, Option<f64>, Option<Mechanism>) {
        let MaglevReference::Sine(c) = &s.reference else { panic!("not a sine") };
        match maglev_metrics(s, t, tuned) {
            MaglevMetrics::Sine { periods, status, ss_max_sq_err_mm2, mechanism, freq_hz, .. } => {
                assert_eq!(freq_hz, c.freq_hz);
                (periods, status, ss_max_sq_err_mm2, mechanism)
            }
            m => panic!("{m:?}"),
        }
    }

    #[test]
    fn the_sine_is_judged_over_its_last_whole_periods_only() {
        // 3.3 s, measuring from 1.0 s: 2 whole periods at 1 Hz (from 1.3 s),
        // 23 at 10 Hz (from 1.0 s). A sample counts when t_k + T/2 is inside.
        for (f, periods, first_in) in [(1.0, 2, 1300), (10.0, 23, 1000)] {
            let s = sine_scenario(f, 3.3);
            let n = s.sim.samples();
            assert_eq!(n, 3300);
            let spike = |at: usize, dy: f64| {
                let t = trace(&s, |k, row| {
                    for c in ["ref_gap", "gap", "gap_measured"] {
                        row[col(c)] = 4.0;
                    }
                    if k == at {
                        row[col("gap")] += dy;
                        row[col("gap_measured")] += dy;
                    }
                });
                sine_metric(&s, &t, false)
            };
            let small = 0.1;
            let beyond = 2.0 * s.metrics.fail_bound_mm;
            for (at, inside) in [(first_in - 1, false), (first_in, true), (n - 1, true)] {
                let (p, status, err, _) = spike(at, small);
                assert_eq!((p, status), (periods, "ok"), "{f} Hz, sample {at}");
                let want = if inside { small * small } else { 0.0 };
                assert!((err.unwrap() - want).abs() < 1e-15, "{f} Hz, sample {at}: {err:?}");
                let (_, status, ..) = spike(at, beyond);
                assert_eq!(status, if inside { "failed" } else { "ok" }, "{f} Hz, sample {at}");
            }
            // Before the settling time ends (lead + settle = 1.0 s) nothing counts either.
            let (_, status, ..) = spike(900, beyond);
            assert_eq!(status, "ok");
        }
    }

    #[test]
    fn the_mechanism_averages_the_whole_hold_from_the_third_sample_on() {
        // The hold is [0.5, 2.0] s: samples 500 … 1999 (1500), not just the
        // settling window's 500. J(k) = k averages to 1249.5 over it.
        let s = scenario();
        let t = trace(&s, |k, row| {
            let k = k as f64;
            row[col("jacobian")] = k;
            row[col("sensitivity_true")] = 2.0;
            row[col("identifier_error")] = if (k as usize).is_multiple_of(2) { 3.0 } else { -3.0 };
            row[col("kp")] = 1.0 + k * 1e-3;
            row[col("ki")] = 2.0 - k * 1e-4;
            row[col("kd")] = 0.5;
        });
        let m = level_tuned(&s, &t).mechanism.unwrap();
        assert_eq!(m.samples, 1500);
        assert!((m.jacobian_mean_mm_per_v - 1249.5).abs() < 1e-9, "{m:?}");
        assert_eq!(m.sensitivity_true_mean_mm_per_v, 2.0);
        assert!((m.jacobian_ratio - 1249.5 / 2.0).abs() < 1e-9);
        assert!((m.identifier_error_rms_mm - 3.0).abs() < 1e-12);
        assert!((m.kp_ratio - 2.999 / 1.5).abs() < 1e-12 && (m.ki_ratio - 1.8001 / 1.95).abs() < 1e-12);
        assert_eq!(m.kd_ratio, 1.0);
        // A zero starting gain has no ratio.
        let z = trace(&s, |k, row| {
            row[col("kp")] = if k == 500 { 0.0 } else { 1.0 };
        });
        assert!(level_tuned(&s, &z).mechanism.unwrap().kp_ratio.is_nan());
        // Fixed gains, or a faulted run: none.
        assert!(level(&s, &t).mechanism.is_none());
        let mut f = t.clone();
        f.status = Status::Fault { reason: "x".into(), t_s: 1.0, sample: 1000 };
        assert!(level_tuned(&s, &f).mechanism.is_none());
        // The drive terms need e(k − 2): samples 0 and 1 never count, and
        // fewer than three samples give none.
        assert!(mechanism(&t, &s, 0.0, 0.004).is_none(), "samples 2, 3");
        let m = mechanism(&t, &s, 0.0, 0.005).unwrap();
        assert_eq!(m.samples, 3, "samples 2, 3, 4");
        assert!((m.jacobian_mean_mm_per_v - 3.0).abs() < 1e-12);
        assert!(mechanism(&t, &s, 1.998, 2.0).is_none(), "samples 1998, 1999");
        assert_eq!(mechanism(&t, &s, 1.997, 2.0).unwrap().samples, 3);
        // The sine's mechanism is over its window (last whole periods).
        let ss = sine_scenario(1.0, 3.3);
        let t = trace(&ss, |k, row| {
            row[col("jacobian")] = k as f64;
            row[col("sensitivity_true")] = 1.0;
            for c in ["kp", "ki", "kd"] {
                row[col(c)] = 1.0;
            }
        });
        let m = sine_metric(&ss, &t, true).3.unwrap();
        assert_eq!(m.samples, 2000);
        assert!((m.jacobian_mean_mm_per_v - (1300.0 + 3299.0) / 2.0).abs() < 1e-9, "{m:?}");
        assert!(sine_metric(&ss, &t, false).3.is_none());
    }

    fn level_tuned(s: &MaglevScenario, t: &Trace) -> LevelMetric {
        match maglev_metrics(s, t, true) {
            MaglevMetrics::Positioning { levels } => levels[0].clone(),
            m => panic!("{m:?}"),
        }
    }

    #[test]
    fn a_window_without_samples_or_a_trace_without_the_gaps_fails_as_no_samples() {
        let s = scenario();
        let t = trace(&s, |_, _| {});
        let j = judge(&t, &s, 10.0, 11.0);
        assert_eq!(j.result.unwrap_err().0, "no-samples");
        assert_eq!(j.peak_to_peak_mm, None);
        let mut bare = Trace::new(&[("ref_gap", "mm"), ("gap", "mm")]);
        bare.push(0.0, &[7.0, 7.0]);
        assert_eq!(judge(&bare, &s, 0.0, 1.0).result.unwrap_err().0, "no-samples");
        assert!(mechanism(&bare, &s, 0.0, 1.0).is_none());
        // A whole window of samples is exactly the samples in it.
        assert!(judge(&t, &s, 1.5, 2.0).result.is_ok());
    }
}
