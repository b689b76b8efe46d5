//! The claims ledger in the report: the ledger table (per claim the prior
//! and the calibrated verdict, effect, interval and counts, and what
//! decides it), the claims' definitions, the studies' feasible draws, the
//! calibrations (acceptance, ESS, prior against posterior), one figure per
//! claim (the statistic's distribution against the paper's value and the
//! threshold; a tornado chart of the unknowns' PRCC) and one per
//! calibration (the distances; prior against posterior of the unknowns
//! that moved).
//!
//! Verdict words come only from the ledger's rule
//! (`neuroctl_ledger::evaluate::decide`), never from a single run or a
//! median.

use neuroctl_ledger::defs::Kind;
use neuroctl_ledger::evaluate::{
    CalibrationResult, ClaimResult, Counts, Deciding, Judgement, Ledger, CALIBRATION_RULE, EFFECT_RULE,
    FEASIBILITY_RULE, SENSITIVITY_MEASURE, VERDICT_RULE,
};
use neuroctl_ledger::Verdict;

use crate::figures::{Figure, Panel, Series, Style};
use crate::tables::{fmt_sig3, PlainTable};

/// The ledger's part of the report.
#[derive(Debug, Clone)]
pub struct LedgerSection {
    /// The ledger table.
    pub table: PlainTable,
    /// How to read it (the rules, the counts).
    pub paragraph: String,
    /// Further tables, each with its paragraph: the claims' definitions,
    /// the studies' draws, the calibrations.
    pub extra: Vec<(PlainTable, String)>,
    /// One figure per claim, then one per calibration.
    pub figures: Vec<Figure>,
}

/// A statistic for the table: three significant digits, ∞ for infinities.
pub fn fmt_stat(x: f64) -> String {
    if x == f64::INFINITY {
        "∞".into()
    } else if x == f64::NEG_INFINITY {
        "−∞".into()
    } else if x.is_nan() {
        "N/A".into()
    } else if x.abs() >= 1e4 || (x != 0.0 && x.abs() < 1e-3) {
        format!("{x:.2e}")
    } else {
        fmt_sig3(Some(x))
    }
}

fn range_text(d: &Deciding, r: &[(f64, f64)]) -> String {
    r.iter()
        .map(|(a, b)| match &d.choices {
            Some(c) => {
                let pick = |x: f64| c.get(x as usize).cloned().unwrap_or_default();
                if a == b {
                    pick(*a)
                } else {
                    format!("{}…{}", pick(*a), pick(*b))
                }
            }
            None => format!("{}–{}", fmt_stat(*a), fmt_stat(*b)),
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// What decides a judgement, in words ("—" unless an unknown is named).
pub fn deciding_text(j: &Judgement) -> String {
    if j.deciding.is_empty() {
        return "—".into();
    }
    j.deciding
        .iter()
        .map(|d| {
            let mut s = format!("{} ({:+.2})", d.unknown, d.effect);
            if !d.holds_for.is_empty() {
                s.push_str(&format!(": holds for {}", range_text(d, &d.holds_for)));
            }
            if !d.fails_for.is_empty() {
                s.push_str(&format!(
                    "{} fails for {}",
                    if d.holds_for.is_empty() { ":" } else { ";" },
                    range_text(d, &d.fails_for)
                ));
            }
            s
        })
        .collect::<Vec<_>>()
        .join("; ")
}

/// "verdict · effect" (the table colours the cell by its verdict).
fn verdict_text(j: &Judgement) -> String {
    format!("{} · {}", j.verdict.as_str(), j.effect.as_str())
}

fn ours_text(j: &Judgement) -> String {
    match j.ours {
        Some(i) => format!("{} [{}, {}]", fmt_stat(i.median), fmt_stat(i.p05), fmt_stat(i.p95)),
        None => "N/A".into(),
    }
}

/// The counts of a judgement, compact: feasible of drawn (accepted), lost
/// on both sides, compared, faults per variant.
pub fn counts_text(c: &Counts) -> String {
    let mut s = match c.accepted {
        Some(a) => format!("accepted {a}, feasible {} of {}", c.feasible, c.draws),
        None => format!("feasible {} of {}", c.feasible, c.draws),
    };
    s.push_str(&format!("; compared {}", c.compared));
    if c.both_lost > 0 {
        s.push_str(&format!("; both lost {}", c.both_lost));
    }
    let faults: Vec<String> =
        c.faulted.iter().filter(|(_, f)| **f > 0.0).map(|(v, f)| format!("{v} {:.0} %", 100.0 * f)).collect();
    if !faults.is_empty() {
        s.push_str(&format!("; faulted {}", faults.join(", ")));
    }
    s
}

/// The ledger table, the definitions, studies and calibrations tables with
/// their paragraphs, and the figures.
pub fn section(ledger: &Ledger) -> LedgerSection {
    let smoke = ledger.spec.quick;
    let rows = ledger
        .claims
        .iter()
        .map(|c| {
            let cal = c.calibrated.as_ref();
            let target = if c.calibration_target { " (its target)" } else { "" };
            let deciding = [("prior", Some(&c.prior)), ("calibrated", cal)]
                .iter()
                .filter_map(|(name, j)| j.map(|j| (name, deciding_text(j))))
                .filter(|(_, t)| t != "—")
                .map(|(name, t)| format!("{name}: {t}"))
                .collect::<Vec<_>>();
            vec![
                format!("{} ({})", c.def.id, c.paper.to_uppercase()),
                c.def.paper_value.map(fmt_stat).unwrap_or_else(|| "—".into()),
                c.test.describe(),
                verdict_text(&c.prior),
                ours_text(&c.prior),
                counts_text(&c.prior.counts),
                cal.map(|j| format!("{}{target}", verdict_text(j))).unwrap_or_else(|| "—".into()),
                cal.map(ours_text).unwrap_or_else(|| "—".into()),
                cal.map(|j| counts_text(&j.counts)).unwrap_or_else(|| "—".into()),
                if deciding.is_empty() { "—".into() } else { deciding.join(" ∥ ") },
            ]
        })
        .collect();
    let s = &ledger.spec;
    let table = PlainTable {
        caption: format!(
            "The claims ledger{} — {} feasible draws per study over the seeds and the priors (ledger seed {}), and the draws the calibration accepted; ours: median [p05, p95] of the statistic",
            if smoke { " — SMOKE TEST (--quick: shortened scenarios, not results)" } else { "" },
            s.samples,
            s.seed
        ),
        columns: [
            "claim",
            "paper",
            "test",
            "prior: verdict · effect",
            "prior: ours",
            "prior: counts",
            "calibrated: verdict · effect",
            "calibrated: ours",
            "calibrated: counts",
            "what decides it",
        ]
        .map(String::from)
        .to_vec(),
        rows,
    };
    let count = |f: &dyn Fn(&ClaimResult) -> Option<Verdict>, v: Verdict| {
        ledger.claims.iter().filter(|c| f(c) == Some(v)).count()
    };
    let tally = |f: &dyn Fn(&ClaimResult) -> Option<Verdict>| {
        Verdict::ALL.iter().map(|v| format!("{} {}", count(f, *v), v.as_str())).collect::<Vec<_>>().join(", ")
    };
    let prior_tally = tally(&|c| Some(c.prior.verdict));
    let cal_tally = tally(&|c| c.calibrated.as_ref().map(|j| j.verdict));
    let paragraph = format!(
        "{}Each claim is judged twice: on the prior's feasible draws, and on the draws the calibration accepted (a rig on which the paper's baseline behaves as printed). Draw i gives every controller of a comparison the same rig and the same noise seed. Prior ledger: {prior_tally}. Calibrated ledger: {cal_tally}. \
         Verdict rule: {VERDICT_RULE} Effect: {EFFECT_RULE} What decides a claim: {SENSITIVITY_MEASURE} \
         `neuroctl claims` reproduces this table; `--samples` raises the number of draws.",
        if smoke { "SMOKE TEST: these verdicts come from shortened scenarios and a handful of draws; they test the machinery, not the papers. " } else { "" },
    );
    let mut extra = vec![definitions_table(ledger), studies_table(ledger)];
    for c in &ledger.calibrations {
        extra.push(calibration_table(c));
        if c.untestable {
            extra.push(closest_table(c));
        }
    }
    let mut figures = figures(ledger);
    figures.extend(calibration_figures(ledger));
    LedgerSection { table, paragraph, extra, figures }
}

fn definitions_table(ledger: &Ledger) -> (PlainTable, String) {
    let rows = ledger
        .claims
        .iter()
        .map(|c| {
            vec![
                c.def.id.clone(),
                c.def.text.clone(),
                c.def.describe.clone(),
                format!("{} ({})", c.test.describe(), c.def.test.meaning),
                c.band.map(|(lo, hi)| format!("[{lo}, {hi}]")).unwrap_or_else(|| "—".into()),
            ]
        })
        .collect();
    let t = PlainTable {
        caption: "The claims: the paper's words, the statistic per draw, the test and the equivalence band".into(),
        columns: ["claim", "the paper says", "statistic (per draw)", "test", "no-difference band"]
            .map(String::from)
            .to_vec(),
        rows,
    };
    (t, "Each band's reason is in `claims/paper-a.toml` and `claims/paper-b.toml` (`equivalence_source`) and in claims.json.".into())
}

fn studies_table(ledger: &Ledger) -> (PlainTable, String) {
    let inf = |c: &Counts| {
        if c.infeasible.is_empty() {
            "none".to_string()
        } else {
            c.infeasible.iter().map(|(r, n)| format!("{r} {n}")).collect::<Vec<_>>().join(", ")
        }
    };
    let rows = ledger
        .studies
        .iter()
        .map(|s| {
            vec![
                format!("{} ({})", s.id, s.paper.to_uppercase()),
                format!("{} of {}", s.prior.feasible, s.prior.draws),
                inf(&s.prior),
                format!("{} of {}", s.pool.feasible, s.pool.draws),
                inf(&s.pool),
                s.rules.iter().map(|r| format!("{}: {}", r.rule, r.text)).collect::<Vec<_>>().join("; "),
            ]
        })
        .collect();
    let t = PlainTable {
        caption: "The studies' draws: feasible of drawn for the prior ledger and over the calibration's candidates, infeasible by rule".into(),
        columns: ["study", "prior: feasible", "prior: infeasible by rule", "candidates: feasible", "candidates: infeasible by rule", "rules"]
            .map(String::from)
            .to_vec(),
        rows,
    };
    (t, format!("{FEASIBILITY_RULE} A draw may break several rules; `invalid` is a rig whose drawn values fail the scenario's own checks."))
}

fn iv(i: Option<neuroctl_ledger::stats::Interval>) -> String {
    i.map(|i| format!("{} [{}, {}]", fmt_stat(i.median), fmt_stat(i.p05), fmt_stat(i.p95)))
        .unwrap_or_else(|| "N/A".into())
}

fn calibration_table(c: &CalibrationResult) -> (PlainTable, String) {
    let rows = c
        .posterior
        .iter()
        .map(|p| {
            let counted = |accepted: bool| {
                p.choice_counts.as_ref().map(|c| {
                    c.iter()
                        .map(|(v, f, a)| format!("{v} {}", if accepted { a } else { f }))
                        .collect::<Vec<_>>()
                        .join(", ")
                })
            };
            vec![
                p.unknown.id.clone(),
                p.unknown.keys[0].clone(),
                p.unknown.dist.clone(),
                counted(false).unwrap_or_else(|| iv(p.feasible)),
                counted(true).unwrap_or_else(|| iv(p.posterior)),
                format!("{:.2} ({:.2})", p.ks, p.ks_critical),
                if p.moved { "moved".into() } else { "—".into() },
            ]
        })
        .collect();
    let t = PlainTable {
        caption: format!(
            "Calibration {} (paper {}): {} accepted of {} simulated candidates ({:.1} %), ESS {:.0}{}",
            c.def.id,
            c.paper.to_uppercase(),
            c.accepted.len(),
            c.simulated,
            100.0 * c.acceptance_rate,
            c.ess,
            if c.untestable {
                format!(" — fewer than {}: the calibrated verdicts are untestable", c.def.min_accepted)
            } else {
                String::new()
            }
        ),
        columns: [
            "unknown",
            "key",
            "prior",
            "feasible: median [90 %]",
            "posterior: median [90 %]",
            "KS D (5 % critical)",
            "",
        ]
        .map(String::from)
        .to_vec(),
        rows,
    };
    let targets = c
        .def
        .targets
        .iter()
        .map(|t| match t.value {
            Some(v) => format!("{} = {}", t.reference, fmt_stat(v)),
            None => format!("{} lost", t.reference),
        })
        .collect::<Vec<_>>()
        .join("; ");
    (
        t,
        format!(
            "It conditions on {} ({}): {targets}. Band: a factor {} ({}). Tolerance {}, at least {} accepted. {CALIBRATION_RULE}",
            c.def.text, c.def.source, c.def.band, c.def.band_source, c.def.tolerance, c.def.min_accepted
        ),
    )
}

fn closest_table(c: &CalibrationResult) -> (PlainTable, String) {
    // One row per target and one column per candidate: a study has more
    // targets (up to 13) than the report has closest candidates (5), and a
    // column per target ran 3 000 px wide.
    let mut columns = vec!["target".to_string(), "paper".to_string()];
    columns.extend(c.closest.iter().map(|k| format!("draw {} (distance {})", k.index, fmt_stat(k.distance))));
    let rows = c
        .def
        .targets
        .iter()
        .enumerate()
        .map(|(i, t)| {
            let mut r = vec![t.reference.clone(), t.value.map(fmt_stat).unwrap_or_else(|| "lost".into())];
            r.extend(c.closest.iter().map(|k| match k.targets.get(i) {
                Some(t) if t.distance.is_nan() => "not run (stopped earlier)".into(),
                Some(t) => {
                    format!("{} ({})", t.ours.map(fmt_stat).unwrap_or_else(|| "lost".into()), fmt_stat(t.distance))
                }
                None => "—".into(),
            }));
            r
        })
        .collect();
    (
        PlainTable {
            caption: format!(
                "Calibration {}: the {} candidates closest to the paper's baseline, one column each (ours, and each target's distance)",
                c.def.id,
                c.closest.len()
            ),
            columns,
            rows,
        },
        format!(
            "No candidate came within the tolerance {} often enough: the paper's baseline numbers are not reproduced by any rig of the prior at this number of draws.",
            c.def.tolerance
        ),
    )
}

fn vline(label: &str, x: f64, h: f64, color: usize, style: Style) -> Series {
    Series { label: label.into(), x: vec![x, x], y: vec![0.0, h], color, style }
}

/// An invisible point that widens a panel's x range to `x` (a one-point line draws nothing).
fn reach(x: f64) -> Series {
    Series { label: String::new(), x: vec![x], y: vec![0.0], color: 0, style: Style::Line }
}

/// `text` cut to `max` characters with an ellipsis (titles and captions
/// are single lines: a longer one would be clipped at the figure's edges).
pub fn fit(text: &str, max: usize) -> String {
    if text.chars().count() <= max {
        text.to_string()
    } else {
        let mut s: String = text.chars().take(max.saturating_sub(1)).collect();
        s.push('…');
        s
    }
}

/// The longest single-line figure title (22 px bold: about 12.5 px a
/// character on the 960 px figure).
pub const TITLE_CHARS: usize = 72;
/// The longest panel caption (16 px: about 9 px a character).
pub const CAPTION_CHARS: usize = 100;

/// A histogram of `values` with `bins` bins over their range; a range of
/// zero width (every value equal) gets one bar 10 % of the value wide (0.1
/// when the value is 0), so that it is drawn as a bar, not as a line.
pub fn histogram(values: &[f64], bins: usize) -> (Vec<f64>, Vec<f64>, f64) {
    let (lo, hi) = values.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(*v), b.max(*v)));
    if values.is_empty() || !lo.is_finite() {
        return (Vec::new(), Vec::new(), 1.0);
    }
    if hi - lo <= f64::EPSILON * lo.abs().max(1.0) {
        let w = if lo == 0.0 { 0.1 } else { 0.1 * lo.abs() };
        return (vec![lo], vec![values.len() as f64], w);
    }
    let width = (hi - lo) / bins as f64;
    let mut counts = vec![0.0; bins];
    for v in values {
        let i = (((v - lo) / width) as usize).min(bins - 1);
        counts[i] += 1.0;
    }
    ((0..bins).map(|i| lo + (i as f64 + 0.5) * width).collect(), counts, width)
}

/// The figure of each claim: (a) the statistic over the draws (prior and
/// calibrated) with the interval, the paper's value and the threshold;
/// (b) the unknowns' PRCC as a tornado chart.
pub fn figures(ledger: &Ledger) -> Vec<Figure> {
    ledger.claims.iter().map(|c| claim_figure(c, ledger.spec.quick)).collect()
}

/// Counts of `values` in `bins` equal bins over [lo, hi]: `(centres, counts, width)`.
pub fn binned(values: &[f64], lo: f64, hi: f64, bins: usize) -> (Vec<f64>, Vec<f64>, f64) {
    let w = (hi - lo) / bins as f64;
    let mut counts = vec![0.0; bins];
    for v in values {
        let i = (((v - lo) / w).floor().max(0.0) as usize).min(bins - 1);
        counts[i] += 1.0;
    }
    ((0..bins).map(|i| lo + (i as f64 + 0.5) * w).collect(), counts, w)
}

/// Bins of a claim histogram over the panel's x range.
const CLAIM_BINS: usize = 30;

/// The colours of a claim panel's lines and bars other than the quantiles':
/// the threshold (black), the prior and calibrated draws (blue, orange), the
/// paper's value (vermillion).
const CLAIM_COLORS: [usize; 4] = [0, 1, 5, 2];

/// The prior's p05, median and p95 lines: (label, colour, style), each in
/// its own colour (green, purple, sky blue) and none in another line's.
const QUANTILE_LINES: [(&str, usize, Style); 3] =
    [("p05", 3, Style::Dashed), ("median", 4, Style::Thick), ("p95", 6, Style::Dashed)];

fn claim_figure(c: &ClaimResult, smoke: bool) -> Figure {
    let log = matches!(c.def.statistic, Kind::Ratio | Kind::WorstFactor | Kind::GeomeanRatio | Kind::Value);
    let tr = |x: f64| if log { x.log10() } else { x };
    let shown = |v: &f64| v.is_finite() && (!log || *v > 0.0);
    let sets: Vec<(&str, &Judgement, usize)> =
        [Some(("prior", &c.prior, CLAIM_COLORS[1])), c.calibrated.as_ref().map(|j| ("calibrated", j, CLAIM_COLORS[2]))]
            .into_iter()
            .flatten()
            .collect();
    let threshold = match c.test {
        neuroctl_ledger::Test::Greater(t) | neuroctl_ledger::Test::Less(t) => vec![t],
        neuroctl_ledger::Test::Between(a, b) => vec![a, b],
    };
    // The panel's x range: every value and every line drawn, with room on
    // both sides so that no line sits on the frame.
    let mut xs: Vec<f64> = Vec::new();
    for (_, j, _) in &sets {
        xs.extend(j.values.iter().filter(|v| shown(v)).map(|v| tr(*v)));
        if let Some(i) = j.ours {
            xs.extend([i.p05, i.median, i.p95].into_iter().filter(|x| shown(x)).map(tr));
        }
    }
    xs.extend(threshold.iter().copied().filter(|x| shown(x)).map(tr));
    xs.extend(c.def.paper_value.filter(|x| shown(x)).map(tr));
    let (lo, hi) = xs.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(*x), b.max(*x)));
    let (lo, hi) = if lo.is_finite() {
        let span = (hi - lo).max(if log { 0.2 } else { 0.1 * lo.abs().max(1e-3) });
        (lo - 0.06 * span, hi + 0.06 * span)
    } else {
        (0.0, 1.0)
    };
    let mut series = Vec::new();
    let mut h = 1.0f64;
    let mut off = Vec::new();
    for (name, j, color) in &sets {
        let vals: Vec<f64> = j.values.iter().filter(|v| !v.is_nan()).copied().collect();
        let finite: Vec<f64> = vals.iter().filter(|v| shown(v)).map(|v| tr(*v)).collect();
        off.push(format!("{name}: {} compared, {} at ±∞ or 0", vals.len(), vals.len() - finite.len()));
        let (hx, hy, w) = binned(&finite, lo, hi, CLAIM_BINS);
        h = hy.iter().copied().fold(h, f64::max);
        let width = if *name == "prior" { w } else { 0.55 * w };
        series.push(Series { label: format!("{name} draws"), x: hx, y: hy, color: *color, style: Style::Bars(width) });
    }
    for (k, t) in threshold.into_iter().enumerate() {
        let label = if k == 0 { format!("threshold {}", c.test.describe()) } else { String::new() };
        series.push(vline(&label, tr(t), h, CLAIM_COLORS[0], Style::Dashed));
    }
    if let Some(i) = c.prior.ours {
        for ((label, color, style), x) in QUANTILE_LINES.into_iter().zip([i.p05, i.median, i.p95]) {
            if shown(&x) {
                series.push(vline(&format!("prior {label} {}", fmt_stat(x)), tr(x), h, color, style));
            }
        }
    }
    if let Some(p) = c.def.paper_value.filter(|p| !log || *p > 0.0) {
        series.push(vline(&format!("paper {}", fmt_stat(p)), tr(p), h, CLAIM_COLORS[3], Style::Thick));
    }
    series.push(reach(lo));
    series.push(reach(hi));
    let mut sens: Vec<&neuroctl_ledger::evaluate::Sensitivity> =
        c.prior.sensitivity.iter().filter(|s| s.prcc.is_some()).collect();
    sens.sort_by(|a, b| b.prcc.unwrap_or(0.0).abs().total_cmp(&a.prcc.unwrap_or(0.0).abs()));
    let bars: Vec<Series> = sens
        .iter()
        .take(12)
        .map(|s| {
            let r = s.prcc.unwrap_or(0.0);
            Series {
                label: format!("{}{}", s.unknown, if s.significant { " *" } else { "" }),
                x: vec![r],
                y: vec![0.0],
                // Blue: the statistic grows with the unknown; vermillion: it falls.
                color: if r >= 0.0 { 1 } else { 2 },
                style: Style::HBar,
            }
        })
        .collect();
    let name = format!(
        "claim-{}",
        c.def.id.chars().map(|ch| if ch.is_ascii_alphanumeric() || ch == '-' { ch } else { '_' }).collect::<String>()
    );
    let verdicts = match &c.calibrated {
        Some(j) => format!("prior {}, calibrated {}", c.prior.verdict.as_str(), j.verdict.as_str()),
        None => format!("prior {}", c.prior.verdict.as_str()),
    };
    let mut panels = vec![Panel {
        title: fit(&format!("(a) {} — {}", c.def.describe, off.join("; ")), CAPTION_CHARS),
        x_label: if log { "log10 of the statistic".into() } else { "statistic".into() },
        y_label: "draws".into(),
        series,
        equal_aspect: false,
    }];
    if !bars.is_empty() {
        panels.push(Panel {
            title: "(b) PRCC with each unknown, prior draws (blue > 0, vermillion < 0; * significant)".into(),
            x_label: "PRCC".into(),
            y_label: String::new(),
            series: bars,
            equal_aspect: false,
        });
    }
    Figure {
        name,
        title: fit(
            &format!(
                "{}Claim {} (paper {}): {verdicts}",
                if smoke { "SMOKE " } else { "" },
                c.def.id,
                c.paper.to_uppercase()
            ),
            TITLE_CHARS,
        ),
        panels,
        contour_left: false,
    }
}

/// One figure per calibration: (a) the simulated candidates' distances
/// against the tolerance; then, for each unknown that moved (at most four),
/// its feasible (prior) and accepted (posterior) values as histograms of
/// equal area.
pub fn calibration_figures(ledger: &Ledger) -> Vec<Figure> {
    ledger.calibrations.iter().map(|c| calibration_figure(c, ledger.spec.quick)).collect()
}

fn calibration_figure(c: &CalibrationResult, smoke: bool) -> Figure {
    let d: Vec<f64> = c.distances.iter().map(|x| x.1).filter(|x| x.is_finite()).map(|x| x.max(1e-3).log10()).collect();
    let inf = c.distances.len() - d.len();
    let tol = c.def.tolerance.log10();
    let (lo, hi) = d.iter().fold((tol, tol), |(a, b), x| (a.min(*x), b.max(*x)));
    let pad = 0.06 * (hi - lo).max(0.5);
    let (lo, hi) = (lo - pad, hi + pad);
    let (hx, hy, w) = binned(&d, lo, hi, 30);
    let h = hy.iter().copied().fold(1.0, f64::max);
    let mut panels = vec![Panel {
        title: fit(
            &format!(
                "(a) distance to the paper's baseline: {} simulated, {inf} at ∞ (a level lost or held against the paper)",
                c.distances.len()
            ),
            CAPTION_CHARS,
        ),
        x_label: "log10 distance (a candidate stopped early: the stages it ran)".into(),
        y_label: "candidates".into(),
        series: vec![
            Series { label: "candidates".into(), x: hx, y: hy, color: 1, style: Style::Bars(w) },
            vline(&format!("tolerance {}", c.def.tolerance), tol, h, 2, Style::Thick),
            reach(lo),
            reach(hi),
        ],
        equal_aspect: false,
    }];
    let mut moved: Vec<&neuroctl_ledger::evaluate::Posterior> = c.posterior.iter().filter(|p| p.moved).collect();
    moved.sort_by(|a, b| (b.ks - b.ks_critical).total_cmp(&(a.ks - a.ks_critical)));
    for p in moved.into_iter().take(4) {
        let log = p.unknown.dist.starts_with("log");
        let tr = |x: &f64| if log { x.log10() } else { *x };
        let f: Vec<f64> = p.feasible_values.iter().map(tr).collect();
        let a: Vec<f64> = p.accepted_values.iter().map(tr).collect();
        // Both on the prior's bins, each normalized to unit area.
        let (hx, _, w) = histogram(&f, 16);
        let lo = hx.first().copied().unwrap_or(0.0) - 0.5 * w;
        let dens = |v: &[f64]| {
            let mut counts = vec![0.0; hx.len()];
            for x in v {
                let i = (((x - lo) / w).floor().max(0.0) as usize).min(hx.len().saturating_sub(1));
                if !counts.is_empty() {
                    counts[i] += 1.0;
                }
            }
            let n = v.len().max(1) as f64;
            counts.iter().map(|c| c / (n * w)).collect::<Vec<f64>>()
        };
        panels.push(Panel {
            title: fit(
                &format!(
                    "({}) {}: prior {} → posterior {} (KS D {:.2} > {:.2})",
                    (b'a' + panels.len() as u8) as char,
                    p.unknown.id,
                    iv(p.feasible),
                    iv(p.posterior),
                    p.ks,
                    p.ks_critical
                ),
                CAPTION_CHARS,
            ),
            x_label: format!("{}{}", if log { "log10 " } else { "" }, p.unknown.keys[0]),
            y_label: "density".into(),
            series: vec![
                Series {
                    label: "prior (feasible)".into(),
                    x: hx.clone(),
                    y: dens(&f),
                    color: 0,
                    style: Style::Bars(w),
                },
                Series {
                    label: "posterior (accepted)".into(),
                    x: hx.clone(),
                    y: dens(&a),
                    color: 5,
                    style: Style::Bars(0.6 * w),
                },
            ],
            equal_aspect: false,
        });
    }
    Figure {
        name: format!("calibration-{}", c.def.id),
        title: fit(
            &format!(
                "{}Calibration {} (paper {}): {} of {} accepted",
                if smoke { "SMOKE " } else { "" },
                c.def.id,
                c.paper.to_uppercase(),
                c.accepted.len(),
                c.simulated
            ),
            TITLE_CHARS,
        ),
        panels,
        contour_left: false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_histogram_of_equal_values_is_one_visible_bar() {
        let (x, y, w) = histogram(&[2.0; 62], 20);
        assert_eq!((x, y), (vec![2.0], vec![62.0]));
        assert!((w - 0.2).abs() < 1e-12);
        let (_, y, w) = histogram(&[0.0; 3], 20);
        assert_eq!((y, w), (vec![3.0], 0.1));
        let (x, y, _) = histogram(&[0.0, 1.0, 1.0, 2.0], 2);
        assert_eq!((x, y), (vec![0.5, 1.5], vec![1.0, 3.0]));
    }

    #[test]
    fn the_quantile_lines_have_colours_of_their_own() {
        let n = crate::figures::PALETTE.len();
        let mut seen: Vec<usize> = CLAIM_COLORS.iter().map(|c| c % n).collect();
        for (label, color, _) in QUANTILE_LINES {
            assert!(!seen.contains(&(color % n)), "{label}: colour {color} is taken");
            seen.push(color % n);
        }
    }

    #[test]
    fn titles_and_captions_fit_on_one_line() {
        assert_eq!(fit("short", 10), "short");
        let long = "x".repeat(200);
        assert_eq!(fit(&long, TITLE_CHARS).chars().count(), TITLE_CHARS);
        assert!(fit(&long, 5).ends_with('…'));
    }
}
