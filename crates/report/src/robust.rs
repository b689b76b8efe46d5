//! The long runs and the robust modifications (issue 26,
//! docs/robust-adaptation.md): one table (paper A's long contours and the
//! heavy window, the papers' laws beside the recommended modifications) with
//! its paragraph (paper B's long hold and robust-range positioning), and
//! three figures: the mean error per contour cycle, the parameter norms over
//! time and the saturation per cycle.

use neuroctl_systems::batch::Experiment;
use neuroctl_xy::XyScenario;

use crate::contents::Study;
use crate::figures::{Figure, Panel, Series, Style};

fn find<'a>(exps: &'a [Experiment], scenario: &str, controller: &str) -> Option<&'a Experiment> {
    exps.iter().find(|e| e.result.scenario == scenario && e.result.controller == controller)
}

/// `metrics.cycle_mean_um` of a run (empty after a fault).
fn cycles(e: &Experiment) -> Vec<f64> {
    e.result
        .metrics
        .get("cycle_mean_um")
        .and_then(|v| v.as_array())
        .map(|a| a.iter().filter_map(|v| v.as_f64()).collect())
        .unwrap_or_default()
}

/// A command within this relative distance of the limit counts as
/// saturated (as `metrics.saturated_frac_*`).
const SATURATION_REL: f64 = 1e-9;

/// The fraction of samples with |U| at the limit on `axis` ("x", "y"), per
/// contour cycle (as many cycles as `cycle_mean_um` has).
pub fn saturation_per_cycle(e: &Experiment, axis: &str) -> Vec<f64> {
    let Some(s) = e.scenario.downcast::<XyScenario>() else { return Vec::new() };
    let n = cycles(e).len();
    let (Some(u), t) = (e.trace.get(&format!("{axis}_u")), e.trace.time()) else { return Vec::new() };
    let limit = if axis == "x" { s.plant.x.current_limit_a } else { s.plant.y.current_limit_a };
    let period = s.reference.contour().cycle_s();
    (0..n)
        .map(|i| {
            let (a, b) = (i as f64 * period - 1e-9, (i + 1) as f64 * period - 1e-9);
            let ks: Vec<usize> = (0..t.len().min(u.len())).filter(|&k| t[k] >= a && t[k] < b).collect();
            let sat = ks.iter().filter(|&&k| u[k].abs() >= limit * (1.0 - SATURATION_REL)).count();
            sat as f64 / ks.len().max(1) as f64
        })
        .collect()
}

fn f3(v: Option<f64>) -> String {
    crate::tables::fmt_sig3(v)
}

fn pct(v: Option<f64>) -> String {
    v.map(|x| format!("{:.1} %", 100.0 * x)).unwrap_or_else(|| "N/A".into())
}

fn max(v: &[f64]) -> Option<f64> {
    v.iter().cloned().fold(None, |m: Option<f64>, x| Some(m.map_or(x, |m| m.max(x))))
}

/// The pairs of the table: (the paper's-law scenario, its robust twin, label).
const PAIRS: [(&str, &str, &str); 3] = [
    ("xy-circle-long", "xy-circle-long-robust", "circle, 10 turns"),
    ("xy-window-long", "xy-window-long-robust", "window, 10 laps"),
    ("xy-window-heavy", "xy-window-heavy-robust", "heavy window (J × 2, 0.3 N·m), 1 lap"),
];

const CONTROLLERS: [&str; 3] = ["rrnn-smc", "rnn", "smc-pid"];

fn row(e: &Experiment, run: &str, law: &str) -> Vec<String> {
    let c = cycles(e);
    let (first, last) = (c.first().copied(), c.last().copied());
    let ratio = first.zip(last).map(|(a, b)| b / a);
    let sat = max(&saturation_per_cycle(e, "x")).zip(max(&saturation_per_cycle(e, "y"))).map(|(x, y)| x.max(y));
    let phi = |k: &str| e.result.metrics.get(k).and_then(|v| v.as_f64());
    let status = match &e.result.fault {
        Some(f) => format!("fault: {}", f.split(" at t").next().unwrap_or(f)),
        None => "ok".into(),
    };
    vec![
        run.into(),
        e.result.controller.clone(),
        law.into(),
        f3(first),
        f3(last),
        ratio.map(|r| format!("{r:.3}")).unwrap_or_else(|| "N/A".into()),
        pct(sat),
        format!("{} / {}", f3(phi("phi_norm_end_x")), f3(phi("phi_norm_end_y"))),
        status,
    ]
}

/// (max, end, rising) of a gain over its initial value; `rising` when the
/// last 10 s raised it.
fn gain_ratio(e: &Experiment, name: &str) -> Option<(f64, f64, bool)> {
    let v = e.trace.get(name)?;
    let k0 = *v.first()?;
    if k0 == 0.0 {
        return None;
    }
    let hi = v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let t = e.trace.time();
    let end = *v.last()?;
    let t_end = *t.last()?;
    let back = t.iter().rposition(|&tk| tk <= t_end - RISING_WINDOW_S).map(|k| v[k]);
    Some((hi / k0, end / k0, back.is_some_and(|b| end > b)))
}

/// The window over which a gain is called still rising (s).
const RISING_WINDOW_S: f64 = 10.0;

fn held(e: &Experiment) -> Option<(usize, usize)> {
    let levels = e.result.metrics.get("levels")?.as_array()?;
    Some((levels.iter().filter(|l| l["status"] == "ok").count(), levels.len()))
}

/// The table and its paragraph, when the long runs ran.
pub fn study(exps: &[Experiment]) -> Option<Study> {
    find(exps, "xy-circle-long", "rrnn-smc")?;
    let mut rows = Vec::new();
    for (paper, robust, label) in PAIRS {
        for c in CONTROLLERS {
            if let Some(e) = find(exps, paper, c) {
                rows.push(row(e, label, "paper"));
            }
            if let Some(e) = find(exps, robust, c) {
                rows.push(row(e, label, "robust"));
            }
        }
    }
    let table = crate::tables::PlainTable {
        caption: "Long runs, the papers' laws and the recommended robust modifications (paper A, ours; \
                  docs/robust-adaptation.md) — mean contour error of the first and last cycle (µm, \
                  metrics.cycle_mean_um), their ratio, the largest fraction of a cycle with a drive at its limit, \
                  ‖Φ‖ at the end (x / y, A)"
            .into(),
        columns: [
            "run",
            "controller",
            "law",
            "first cycle",
            "last cycle",
            "last / first",
            "saturated (max per cycle)",
            "‖Φ‖ end",
            "status",
        ]
        .map(String::from)
        .to_vec(),
        rows,
    };
    let c = |s: &str, ctl: &str| find(exps, s, ctl).map(cycles).unwrap_or_default();
    let ratio = |v: &[f64]| v.first().zip(v.last()).map(|(a, b)| b / a);
    let (cp, cr) = (c("xy-circle-long", "rrnn-smc"), c("xy-circle-long-robust", "rrnn-smc"));
    let (wp, wr) = (c("xy-window-long", "rrnn-smc"), c("xy-window-long-robust", "rrnn-smc"));
    let mut paragraph = format!(
        "With the paper's laws the rrnn-smc error grows over the long circle from {} to {} µm per turn (last / first \
         {}) and over the long window from {} to {} µm per lap ({}): the encoder's 1 µm count makes S mostly noise, \
         the unmodified gradient laws integrate its correlation with the network's inputs, ‖Φ‖ grows and the drives \
         saturate. With the recommended set (the dead zone and the σ-modification by their rules, conditional \
         integration, projection) the ratios are {} and {} and the first cycle's errors {} and {} µm. The first lap \
         of the window is lower with the set than with the paper's laws because conditional integration removes the \
         windup at the saturated corners (smc-pid gains the same); on the heavy window the paper's laws fault at the \
         first saturated corner and the set completes.",
        f3(cp.first().copied()),
        f3(cp.last().copied()),
        ratio(&cp).map(|r| format!("{r:.2}")).unwrap_or_else(|| "N/A".into()),
        f3(wp.first().copied()),
        f3(wp.last().copied()),
        ratio(&wp).map(|r| format!("{r:.2}")).unwrap_or_else(|| "N/A".into()),
        ratio(&cr).map(|r| format!("{r:.3}")).unwrap_or_else(|| "N/A".into()),
        ratio(&wr).map(|r| format!("{r:.3}")).unwrap_or_else(|| "N/A".into()),
        f3(cr.first().copied()),
        f3(wr.first().copied()),
    );
    let hold = |s: &str| find(exps, s, "rbf-pid").and_then(|e| gain_ratio(e, "ki"));
    if let (Some((hp, ep, rp)), Some((hr, er, _))) = (hold("maglev-hold-long"), hold("maglev-hold-long-robust")) {
        let rising = if rp { ", still rising over the last 10 s" } else { "" };
        paragraph.push_str(&format!(
            " Paper B, 120 s at 4 mm with the datasheet noise: with the paper's law k_i reaches {hp:.2} × its designed \
             value (ends at {ep:.2} ×{rising}); with the recommended set (normalized step, dead zone, σ-modification, \
             conditional hold) at most {hr:.3} × (ends at {er:.3} ×)."
        ));
    }
    let levels = |s: &str, c: &str| find(exps, s, c).and_then(held);
    if let (Some(p), Some(r)) =
        (levels("maglev-positioning-robust", "pid"), levels("maglev-positioning-robust", "rbf-pid"))
    {
        paragraph.push_str(&format!(
            " From the robust-range design the fixed PID holds {}/{} levels of the staircase and the normalized rbf-pid \
             {}/{} (the paper's law from the same start loses every level: `neuroctl run maglev-positioning --set \
             controller.design.method=robust-range`).",
            p.0, p.1, r.0, r.1
        ));
    }
    Some(Study { table, paragraph })
}

fn line(label: &str, x: Vec<f64>, y: Vec<f64>, color: usize, dashed: bool) -> Series {
    Series { label: label.into(), x, y, color, style: if dashed { Style::Dashed } else { Style::Line } }
}

fn per_cycle(values: &[f64]) -> Vec<f64> {
    (1..=values.len()).map(|i| i as f64).collect()
}

/// The three figures, when the long runs ran.
pub fn figures(exps: &[Experiment], out: &mut Vec<Figure>) {
    if find(exps, "xy-circle-long", "rrnn-smc").is_none() {
        return;
    }
    let runs = [
        ("rrnn-smc", false, "rrnn-smc, paper's laws", 1, false),
        ("rnn", false, "rnn, paper's laws", 2, true),
        ("smc-pid", false, "smc-pid", 3, false),
        ("rrnn-smc", true, "rrnn-smc, robust", 4, false),
    ];
    let mut cycle_panels = Vec::new();
    let mut sat_panels = Vec::new();
    for (paper, robust, label) in &PAIRS[..2] {
        let mut cyc = Vec::new();
        let mut sat = Vec::new();
        for (c, is_robust, name, color, dashed) in runs {
            let Some(e) = find(exps, if is_robust { robust } else { paper }, c) else { continue };
            let v = cycles(e);
            cyc.push(line(name, per_cycle(&v), v.clone(), color, dashed));
            if c != "smc-pid" {
                let y = saturation_per_cycle(e, "y");
                sat.push(line(name, per_cycle(&y), y.iter().map(|f| 100.0 * f).collect(), color, dashed));
            }
        }
        cycle_panels.push(Panel {
            title: format!("({}) {label}", if cycle_panels.is_empty() { "a" } else { "b" }),
            x_label: "cycle".into(),
            y_label: "mean contour error (µm)".into(),
            series: cyc,
            equal_aspect: false,
        });
        sat_panels.push(Panel {
            title: format!("({}) {label}: y drive", if sat_panels.is_empty() { "a" } else { "b" }),
            x_label: "cycle".into(),
            y_label: "samples at the current limit (%)".into(),
            series: sat,
            equal_aspect: false,
        });
    }
    out.push(Figure {
        name: "robust-cycles".into(),
        title: "Long runs — mean contour error per cycle, the paper's laws and the recommended robust set".into(),
        panels: cycle_panels,
        contour_left: false,
    });
    let mut norm_panels = Vec::new();
    let mut norms = Vec::new();
    for (s, name, color) in [("xy-circle-long", "paper's laws", 1), ("xy-circle-long-robust", "robust", 4)] {
        if let Some(e) = find(exps, s, "rrnn-smc") {
            if let Some(phi) = e.trace.get("y_phi_norm") {
                norms.push(line(&format!("‖Φ‖ y, {name}"), e.trace.time().to_vec(), phi.to_vec(), color, false));
            }
            if let Some(phi) = e.trace.get("x_phi_norm") {
                norms.push(line(&format!("‖Φ‖ x, {name}"), e.trace.time().to_vec(), phi.to_vec(), color, true));
            }
        }
    }
    norm_panels.push(Panel {
        title: "(a) circle, 10 turns, rrnn-smc: the norm of the network's output weights".into(),
        x_label: "time (s)".into(),
        y_label: "‖Φ‖ (A)".into(),
        series: norms,
        equal_aspect: false,
    });
    let mut gains = Vec::new();
    for (s, name, color) in [("maglev-hold-long", "paper's law", 1), ("maglev-hold-long-robust", "robust", 4)] {
        if let Some(e) = find(exps, s, "rbf-pid") {
            for (k, dashed) in [("ki", false), ("kp", true)] {
                if let Some(v) = e.trace.get(k) {
                    let v0 = v.first().copied().filter(|v| *v != 0.0).unwrap_or(1.0);
                    let rel = v.iter().map(|x| x / v0).collect();
                    gains.push(line(&format!("{k}/{k}(0), {name}"), e.trace.time().to_vec(), rel, color, dashed));
                }
            }
        }
    }
    if !gains.is_empty() {
        norm_panels.push(Panel {
            title: "(b) maglev, 120 s at 4 mm, rbf-pid: the online gains over their designed values".into(),
            x_label: "time (s)".into(),
            y_label: "K(t) / K(0)".into(),
            series: gains,
            equal_aspect: false,
        });
    }
    out.push(Figure {
        name: "robust-norms".into(),
        title: "Long runs — parameter norms over time, the papers' laws and the recommended robust set".into(),
        panels: norm_panels,
        contour_left: false,
    });
    out.push(Figure {
        name: "robust-saturation".into(),
        title: "Long runs — saturation per cycle (y drive), the paper's laws and the recommended robust set".into(),
        panels: sat_panels,
        contour_left: false,
    });
}
