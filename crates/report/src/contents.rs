//! Builds the report's tables, prose and figures from finished experiments.

use neuroctl_sim::Trace;
use neuroctl_systems::batch::Experiment;

use crate::figures::{Figure, Panel, Series, Style};
use crate::paper;
use crate::tables::{fmt_sig3, ratio, Cell, Row, Table};

/// What produced the report.
#[derive(Debug, Clone, PartialEq)]
pub struct Provenance {
    /// The exact command line.
    pub command: String,
    /// neuroctl's version.
    pub version: String,
    /// Every seed the job used, one statement per line (the experiments'
    /// `sim.seed`, the claims ledger's seed and draws, the paper B study's
    /// seeds).
    pub seeds: Vec<String>,
    /// Worker threads (`--jobs`; 0 = one per core).
    pub threads: usize,
    /// Total wall time (s).
    pub wall_s: f64,
    /// True for a `--quick` (shortened) run.
    pub quick: bool,
}

impl Provenance {
    /// The provenance as text lines (`key: value`), as the reports print it.
    pub fn lines(&self) -> Vec<String> {
        let mut l = vec![format!("command: {}", self.command), format!("version: neuroctl {}", self.version)];
        for (i, s) in self.seeds.iter().enumerate() {
            l.push(format!("{} {s}", if i == 0 { "seeds:  " } else { "        " }));
        }
        let threads = if self.threads == 0 { "one per core".to_string() } else { self.threads.to_string() };
        l.push(format!("threads: {threads} (results do not depend on it)"));
        l.push(format!("wall:    {:.2} s", self.wall_s));
        if self.quick {
            l.push("quick:   yes (shortened scenarios, smoke-test numbers)".into());
        }
        l
    }

    /// The provenance as JSON (results.json's `provenance`).
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "command": self.command,
            "version": self.version,
            "seeds": self.seeds,
            "threads": self.threads,
            "wall_s": self.wall_s,
            "quick": self.quick,
        })
    }
}

/// A table with its paragraph.
#[derive(Debug, Clone)]
pub struct Section {
    /// The table.
    pub table: Table,
    /// Where and why ours differ, in prose.
    pub paragraph: String,
}

/// One of our studies: a plain table with its paragraph.
#[derive(Debug, Clone)]
pub struct Study {
    /// The table.
    pub table: crate::tables::PlainTable,
    /// What it shows.
    pub paragraph: String,
}

/// The whole report.
#[derive(Debug, Clone)]
pub struct Report {
    /// Tables with their paragraphs, in order.
    pub sections: Vec<Section>,
    /// The claims ledger (first in the report), when it ran.
    pub ledger: Option<crate::claims::LedgerSection>,
    /// Our own studies (no paper numbers): paper A's loop analysis,
    /// mechanism metrics, input-scale sensitivity and disturbed windows.
    pub studies: Vec<Study>,
    /// The figures, in order.
    pub figures: Vec<Figure>,
    /// The axis options of the figures that need them (a logarithmic axis),
    /// by figure name, per panel ([`crate::figures::Axes`]).
    pub axes: std::collections::BTreeMap<String, Vec<crate::figures::Axes>>,
    /// What produced it.
    pub provenance: Provenance,
}

impl Report {
    /// The axis options of the figure `name` (none: the defaults).
    pub fn axes_of(&self, name: &str) -> &[crate::figures::Axes] {
        self.axes.get(name).map_or(&[], Vec::as_slice)
    }
}

fn find<'a>(exps: &'a [Experiment], scenario: &str, controller: &str) -> Option<&'a Experiment> {
    exps.iter().find(|e| e.result.scenario == scenario && e.result.controller == controller)
}

fn metric(exps: &[Experiment], scenario: &str, controller: &str, key: &str) -> Option<f64> {
    find(exps, scenario, controller)?.result.metrics.get(key)?.as_f64()
}

fn cell(paper: Option<f64>, ours: Option<f64>) -> Cell {
    Cell { paper, ours, note: None, detail: None }
}

use neuroctl_systems::batch::RNN_RATES_SUFFIX;

/// The RNN with the paper's own RNN rates (no paper number of its own: the
/// paper's RNN row is compared in the first row).
fn rnn_rates_row(exps: &[Experiment]) -> Row {
    let v = |s: &str, k: &str| metric(exps, &format!("{s}{RNN_RATES_SUFFIX}"), "rnn", k);
    Row {
        label: "rnn, the paper's RNN rates".into(),
        cells: vec![
            cell(Some(paper::TABLE1_RNN[0]), v("xy-circle", "mean_um")),
            cell(Some(paper::TABLE1_RNN[1]), v("xy-window", "mean_um")),
            cell(Some(paper::TABLE1_RNN[2]), v("xy-circle", "std_um")),
            cell(Some(paper::TABLE1_RNN[3]), v("xy-window", "std_um")),
        ],
    }
}

fn f3(v: Option<f64>) -> String {
    fmt_sig3(v)
}

fn pct(v: Option<f64>) -> String {
    v.map(|x| format!("{:.1} %", 100.0 * x)).unwrap_or_else(|| "N/A".into())
}

fn xy_scenario(exps: &[Experiment], scenario: &str) -> Option<neuroctl_xy::XyScenario> {
    exps.iter().find(|e| e.result.scenario == scenario)?.scenario.downcast::<neuroctl_xy::XyScenario>().cloned()
}

/// Paper A Table 1 on the stable rig, with the paragraph written from the runs.
fn table1(exps: &[Experiment]) -> Option<Section> {
    find(exps, "xy-circle", "rrnn-smc")?;
    let row = |label: &str, controller: &str, paper: Option<[f64; 4]>| {
        let ours = [
            metric(exps, "xy-circle", controller, "mean_um"),
            metric(exps, "xy-window", controller, "mean_um"),
            metric(exps, "xy-circle", controller, "std_um"),
            metric(exps, "xy-window", controller, "std_um"),
        ];
        Row { label: label.into(), cells: (0..4).map(|i| cell(paper.map(|p| p[i]), ours[i])).collect() }
    };
    let table = Table {
        caption: "Table 1 (paper A) — contour error, µm (window as printed)".into(),
        columns: vec!["mean, circle".into(), "mean, window".into(), "std, circle".into(), "std, window".into()],
        rows: vec![
            row("RNN / rnn, RRNN rates", "rnn", Some(paper::TABLE1_RNN)),
            rnn_rates_row(exps),
            row("RRNN sliding mode / rrnn-smc", "rrnn-smc", Some(paper::TABLE1_RRNN)),
            row("smc-pid (ablation: no network)", "smc-pid", None),
        ],
        ratio: Some(("ratio RNN (own rates) / RRNN".into(), 1, 2)),
    };
    let m = |s: &str, c: &str, k: &str| metric(exps, s, c, k);
    let (rr, rn, sp) =
        (m("xy-circle", "rrnn-smc", "mean_um"), m("xy-circle", "rnn", "mean_um"), m("xy-circle", "smc-pid", "mean_um"));
    let mut p = String::new();
    if let Some(s) = xy_scenario(exps, "xy-circle") {
        if let Ok(a) = neuroctl_xy::design::analyze(&s) {
            p.push_str(&format!(
                "The rig: the command reaches the drive {:.2} ms after the sample, ė comes from a {:.0} Hz filtered \
                 difference, and the sampled linear loop of each axis is stable with gain margins of {} (x) and {} dB (y) \
                 (`neuroctl design xy-circle`). ",
                s.sim.computation_delay_s * 1e3,
                s.controller.velocity_filter_hz,
                f3(a[0].gain_margin_db),
                f3(a[1].gain_margin_db)
            ));
        }
    }
    p.push_str(&format!(
        "On it the circle's mean error is {} (rrnn-smc), {} (rnn) and {} µm (smc-pid); the paper's RRNN has 7.5 µm, {}× ours. \
         The model has no measurement noise, so the seed changes nothing; the spread over the unknowns is the robustness study's. ",
        f3(rr),
        f3(rn),
        f3(sp),
        ratio(Some(paper::TABLE1_RRNN[0]), rr).map(|r| format!("{r:.0}")).unwrap_or_else(|| "N/A".into())
    ));
    p.push_str(
        "With the same rates the RRNN and the RNN are the same controller to within a few per cent: law (44), dĤ/dt = α5 S, \
         is law (39) for a unit whose activation is the constant 1, so Ĥ is a bias unit beside ten Gaussian units that \
         start nearly constant too. Linearized at the start, the network adds g ∫S with g = α1 ΣΘ_k² ",
    );
    if let Some(s) = xy_scenario(exps, "xy-circle") {
        use neuroctl_core::control::rrnn_smc::Law;
        let g = |axis, law| neuroctl_xy::design::adaptive_gain(&s, axis, law);
        p.push_str(&format!(
            "= {:.2} (x) and {:.2} (y) A/s per rad/s of S and Ĥ adds α5 = {} and {} ({:.1} % and {:.1} % more). ",
            g(0, Law::Rnn),
            g(1, Law::Rnn),
            s.controller.x.alpha[4],
            s.controller.y.alpha[4],
            100.0 * s.controller.x.alpha[4] / g(0, Law::Rnn),
            100.0 * s.controller.y.alpha[4] / g(1, Law::Rnn)
        ));
    }
    let own = m(&format!("xy-circle{RNN_RATES_SUFFIX}"), "rnn", "mean_um");
    let own_w = m(&format!("xy-window{RNN_RATES_SUFFIX}"), "rnn", "mean_um");
    p.push_str(&format!(
        "The paper's RNN-vs-RRNN gap appears with the rates the paper lists for its RNN (η = 2.1, 4.0, 4.0, 0.7, 2.0; \
         `neuroctl run xy-circle --controller rnn --set controller.rate_set=rnn-baseline`): {} µm on the circle and {} µm \
         on the window, {} and {}× the RRNN's, with the command at its limit on {} (x) and {} (y) of the circle's samples \
         — the large rates turn the network into a large gain. ",
        f3(own),
        f3(own_w),
        ratio(own, rr).map(|r| format!("{r:.1}")).unwrap_or_else(|| "N/A".into()),
        ratio(own_w, m("xy-window", "rrnn-smc", "mean_um")).map(|r| format!("{r:.1}")).unwrap_or_else(|| "N/A".into()),
        pct(m(&format!("xy-circle{RNN_RATES_SUFFIX}"), "rnn", "saturated_frac_x")),
        pct(m(&format!("xy-circle{RNN_RATES_SUFFIX}"), "rnn", "saturated_frac_y"))
    ));
    p.push_str(&format!(
        "The window is the printed one (eqs. 52–69, only segment i's sign corrected): its velocity direction jumps by 90° \
         at eight junctions a lap, each asking for more than the current limit, so its error is spikes at the corners \
         (max {} µm for rrnn-smc, std {} above the mean {}), the pattern of the paper's window column (std 15.7 above \
         mean 10.2). The table starts on the contour with the steady currents, so the first 0.2 s stay below {} µm \
         (`metrics.max_start_um`).",
        f3(m("xy-window", "rrnn-smc", "max_um")),
        f3(m("xy-window", "rrnn-smc", "std_um")),
        f3(m("xy-window", "rrnn-smc", "mean_um")),
        f3(["xy-circle", "xy-window"]
            .iter()
            .flat_map(|sc| ["rrnn-smc", "rnn", "smc-pid"].map(|c| m(sc, c, "max_start_um")))
            .flatten()
            .reduce(f64::max))
    ));
    Some(Section { table, paragraph: p })
}

/// Paper A: the sampled linear loop of each axis on each rig, and the
/// previous defaults for comparison.
fn design_study(exps: &[Experiment]) -> Option<Study> {
    use neuroctl_xy::design::{AxisDesign, AxisLoopModel};
    let mut rows = Vec::new();
    let mut push = |label: String, d: &AxisDesign| {
        rows.push(vec![
            label,
            d.axis.to_string(),
            if d.stable { "yes".into() } else { "NO".into() },
            format!("{:.5}", d.spectral_radius),
            f3(d.gain_margin_db),
            f3(d.phase_crossover_hz),
            d.lower_gain_margin_db.map(|v| format!("{v:.3}")).unwrap_or_else(|| "none".into()),
            f3(d.phase_margin_deg),
            f3(d.crossover_hz),
            f3(d.mode_hz),
        ]);
    };
    let base = xy_scenario(exps, "xy-circle")?;
    for axis in 0..2 {
        // The defaults before this rig: a whole sample of delay and a 100 Hz ė filter.
        let m =
            AxisLoopModel { delay_s: base.sim.dt_s, velocity_filter_hz: Some(100.0), ..AxisLoopModel::of(&base, axis) };
        if let Ok((d, _)) = AxisDesign::analyze(["x", "y"][axis], &m) {
            push("previous defaults: τ = T, 100 Hz ė filter".into(), &d);
        }
    }
    for (name, label) in [
        ("xy-circle", "xy-circle, xy-window, xy-window-load (nominal J)"),
        ("xy-window-heavy", "xy-window-heavy (J × 2)"),
        ("xy-window-light", "xy-window-light (J × 0.5)"),
    ] {
        let Some(s) = xy_scenario(exps, name) else { continue };
        if let Ok(a) = neuroctl_xy::design::analyze(&s) {
            for d in &a {
                push(label.into(), d);
            }
        }
    }
    let table = crate::tables::PlainTable {
        caption: "Sampled-loop analysis (paper A, ours) — U = K_s S per axis, `neuroctl design SCENARIO`".into(),
        columns: vec![
            "rig".into(),
            "axis".into(),
            "stable".into(),
            "radius".into(),
            "GM (dB)".into(),
            "at (Hz)".into(),
            "lower GM (dB)".into(),
            "PM (deg)".into(),
            "crossover (Hz)".into(),
            "least-damped mode (Hz)".into(),
        ],
        rows,
    };
    let previous_y = AxisDesign::analyze(
        "y",
        &AxisLoopModel { delay_s: base.sim.dt_s, velocity_filter_hz: Some(100.0), ..AxisLoopModel::of(&base, 1) },
    )
    .ok()
    .map(|(d, _)| d);
    let heavy = xy_scenario(exps, "xy-window-heavy").and_then(|s| neuroctl_xy::design::analyze(&s).ok());
    let light = xy_scenario(exps, "xy-window-light").and_then(|s| neuroctl_xy::design::analyze(&s).ok());
    // What a printed corner asks of each axis: K_s times the jump of the
    // reference rate (one axis stops, the other starts at v), over U_max.
    let demand = |axis: usize| {
        let lead = if axis == 0 { base.plant.x.lead_mm } else { base.plant.y.lead_mm };
        let (ks, limit) = if axis == 0 {
            (base.controller.x.ks, base.plant.x.current_limit_a)
        } else {
            (base.controller.y.ks, base.plant.y.current_limit_a)
        };
        let v_rad_s = 10e-3 * 2.0 * std::f64::consts::PI / (lead * 1e-3);
        ks * v_rad_s / limit
    };
    let mut paragraph = String::new();
    if let Some(d) = previous_y {
        paragraph.push_str(&format!(
            "With a whole sample of computation delay and the 100 Hz ė filter (the previous defaults) the y axis' loop is {} \
             (radius {:.5}, oscillating at {} Hz); with the paper's read-compute-write timing both axes are stable with \
             margin. ",
            if d.stable { "stable" } else { "unstable" },
            d.spectral_radius,
            f3(d.mode_hz)
        ));
    }
    paragraph.push_str(&format!(
        "The lower gain margin is how far the loop gain may fall before the loop loses stability; a saturated command \
         lowers the gain in effect. A printed corner asks for {:.1} (x) and {:.1} (y) times the current limit at once \
         ({:.1} and {:.1} dB of effective gain), more as the integral winds up. ",
        demand(0),
        demand(1),
        -20.0 * demand(0).log10(),
        -20.0 * demand(1).log10()
    ));
    if let Some(h) = heavy {
        paragraph.push_str(&format!(
            "With J × 2 the lower margins are {} dB (x) and {} dB (y), within reach once the integral winds up: every \
             controller loses the y axis at the first corner of `xy-window-heavy` (below). ",
            h[0].lower_gain_margin_db.map(|v| format!("{v:.1}")).unwrap_or_else(|| "none".into()),
            h[1].lower_gain_margin_db.map(|v| format!("{v:.1}")).unwrap_or_else(|| "none".into())
        ));
    }
    if let Some(l) = light {
        paragraph.push_str(&format!(
            "With J × 0.5 the loop gain doubles and the y axis keeps {} dB of gain margin.",
            f3(l[1].gain_margin_db)
        ));
    }
    Some(Study { table, paragraph })
}

/// Paper A: what the network does, per run.
fn mechanism_study(exps: &[Experiment]) -> Option<Study> {
    // One row: the label, then the run's mechanism metrics.
    let row = |label: String, e: &Experiment| {
        let g = |k: &str| e.result.metrics.get(k).and_then(|v| v.as_f64());
        let mut r = vec![label, f3(g("mean_um")), f3(g("max_start_um")), f3(g("max_um"))];
        r.extend([pct(g("saturated_frac_x")), pct(g("saturated_frac_y"))]);
        r.extend(["phi_norm_end_x", "phi_norm_end_y", "h_hat_range_x", "h_hat_range_y"].map(|k| f3(g(k))));
        r
    };
    let mut rows = Vec::new();
    for scenario in ["xy-circle", "xy-window"] {
        for c in ["rrnn-smc", "rnn", "smc-pid"] {
            if let Some(e) = find(exps, scenario, c) {
                rows.push(row(format!("{scenario}, {c}"), e));
            }
        }
        let variant = format!("{scenario}{RNN_RATES_SUFFIX}");
        if let Some(e) = find(exps, &variant, "rnn") {
            rows.push(row(format!("{scenario}, rnn with the paper's RNN rates"), e));
        }
    }
    if rows.is_empty() {
        return None;
    }
    let table = crate::tables::PlainTable {
        caption: "Mechanism (paper A, ours) — contour error (µm), commands at the limit, network weights and Ĥ (A)"
            .into(),
        columns: vec![
            "run".into(),
            "mean".into(),
            "max, first 0.2 s".into(),
            "max, rest".into(),
            "at limit x".into(),
            "at limit y".into(),
            "‖Φ‖ end x".into(),
            "‖Φ‖ end y".into(),
            "Ĥ range x".into(),
            "Ĥ range y".into(),
        ],
        rows,
    };
    let m = |sc: &str, c: &str, k: &str| metric(exps, sc, c, k);
    let own = format!("xy-circle{RNN_RATES_SUFFIX}");
    let paragraph = format!(
        "With the paper's RRNN rates the commands reach their limit only at the printed window's corners ({} on x and {} \
         on y for rrnn-smc, {} and {} for smc-pid) and never on the circle; ‖Φ‖ ends near {} A and Ĥ moves by {} A \
         (y, window). With the RNN rates ‖Φ‖ ends at {} A on the circle and the commands sit at the limit on {} (x) \
         and {} (y) of the samples.",
        pct(m("xy-window", "rrnn-smc", "saturated_frac_x")),
        pct(m("xy-window", "rrnn-smc", "saturated_frac_y")),
        pct(m("xy-window", "smc-pid", "saturated_frac_x")),
        pct(m("xy-window", "smc-pid", "saturated_frac_y")),
        f3(m("xy-window", "rrnn-smc", "phi_norm_end_y")),
        f3(m("xy-window", "rrnn-smc", "h_hat_range_y")),
        f3(m(&own, "rnn", "phi_norm_end_y")),
        pct(m(&own, "rnn", "saturated_frac_x")),
        pct(m(&own, "rnn", "saturated_frac_y"))
    );
    Some(Study { table, paragraph })
}

/// Paper A: Table 1's means with the network input scales × 0.1 … × 10.
fn sensitivity_study(exps: &[Experiment]) -> Option<Study> {
    use neuroctl_systems::batch::{input_scale_variant, INPUT_SCALE_CONTROLLERS, INPUT_SCALE_FACTORS};
    let factors: Vec<f64> = {
        let mut f = INPUT_SCALE_FACTORS.to_vec();
        f.push(1.0);
        f.sort_by(f64::total_cmp);
        f
    };
    let mut rows = Vec::new();
    for contour in ["xy-circle", "xy-window"] {
        for (scale, label) in [("e", "e_scale"), ("edot", "ė_scale")] {
            for c in INPUT_SCALE_CONTROLLERS {
                let mut r = vec![format!("{contour}, {c}, {label}")];
                for &f in &factors {
                    let v = if f == 1.0 {
                        metric(exps, contour, c, "mean_um")
                    } else {
                        metric(exps, &input_scale_variant(contour, scale, f), c, "mean_um")
                    };
                    r.push(f3(v));
                }
                rows.push(r);
            }
        }
    }
    if rows.iter().all(|r| r[1..].iter().all(|c| c == "N/A")) {
        return None;
    }
    let s = xy_scenario(exps, "xy-circle")?;
    let (x, y) = (s.input_scales(0), s.input_scales(1));
    let table = crate::tables::PlainTable {
        caption: format!(
            "Input-scale sensitivity (paper A, ours) — mean contour error (µm) with one network input scale × factor on both \
             axes; × 1 is the rule: e_scale = U_max/(2λK_s) = {:.1} / {:.1} µm, ė_scale = U_max/K_s = {:.2} / {:.2} mm/s (x / y)",
            x.0, y.0, x.1, y.1
        ),
        columns: std::iter::once("run".to_string()).chain(factors.iter().map(|f| format!("× {f}"))).collect(),
        rows,
    };
    let at = |f: f64, c: &str, contour: &str, scale: &str| {
        metric(exps, &input_scale_variant(contour, scale, f), c, "mean_um")
    };
    let base = metric(exps, "xy-circle", "rrnn-smc", "mean_um");
    let paragraph = format!(
        "Smaller scales make the Gaussians sharper in e and ė, so the same weights act as a larger gain: at × 0.1 the \
         circle's rrnn-smc error is {} (e) and {} µm (ė) against {} µm at × 1; above the rule the network is nearly \
         inert and the error settles near the sliding-surface law's. The previous estimates, 10 µm and 1 mm/s (one \
         encoder count per sample), were × {:.2} / {:.2} (e) and × {:.2} / {:.2} (ė) of the rule (x / y).",
        f3(at(0.1, "rrnn-smc", "xy-circle", "e")),
        f3(at(0.1, "rrnn-smc", "xy-circle", "edot")),
        f3(base),
        10.0 / x.0,
        10.0 / y.0,
        1.0 / x.1,
        1.0 / y.1
    );
    Some(Study { table, paragraph })
}

/// Paper A: the disturbed windows (ours).
fn disturbed_study(exps: &[Experiment]) -> Option<Study> {
    let mut rows = Vec::new();
    for (scenario, label) in [
        ("xy-window", "nominal"),
        ("xy-window-light", "J × 0.5"),
        ("xy-window-heavy", "J × 2, 0.3 N·m step on x at 10 s"),
        ("xy-window-load", "1 N·m steps, x at 10 s, y at 15 s"),
    ] {
        for c in ["rrnn-smc", "rnn", "smc-pid"] {
            let Some(e) = find(exps, scenario, c) else { continue };
            let g = |k: &str| e.result.metrics.get(k).and_then(|v| v.as_f64());
            let status = match &e.result.fault {
                // The whole reason but the sample number (the time says when).
                Some(f) => format!("fault: {}", f.split(" (sample ").next().unwrap_or(f)),
                None => "ok".into(),
            };
            rows.push(vec![
                format!("{scenario} ({label}), {c}"),
                status,
                f3(g("mean_um")),
                f3(g("std_um")),
                f3(g("max_um")),
                pct(g("saturated_frac_x")),
                pct(g("saturated_frac_y")),
            ]);
        }
    }
    if rows.len() <= 3 {
        return None;
    }
    let table = crate::tables::PlainTable {
        caption: "Disturbed windows (paper A, ours: the paper has no such runs) — contour error, µm".into(),
        columns: vec![
            "run".into(),
            "status".into(),
            "mean".into(),
            "std".into(),
            "max".into(),
            "at limit x".into(),
            "at limit y".into(),
        ],
        rows,
    };
    let light = |c: &str, k: &str| metric(exps, "xy-window-light", c, k);
    let load = |c: &str| metric(exps, "xy-window-load", c, "mean_um");
    let heavy_faults = ["rrnn-smc", "rnn", "smc-pid"]
        .iter()
        .filter(|c| find(exps, "xy-window-heavy", c).is_some_and(|e| e.result.status == "fault"))
        .count();
    let paragraph = format!(
        "J × 2: {heavy_faults} of 3 controllers lose the y axis at the first corner; the saturated loop winds up and \
         diverges (the lower gain margin above) until the drive has been at its limit for 1 s. J × 0.5 leaves the y loop \
         little gain margin, and the network controllers hold the y command at its limit on {} (rrnn-smc) and {} (rnn) \
         of the samples against {} for smc-pid: mean {}, {} and {} µm. The 1 N·m load steps give {}, {} and {} µm.",
        pct(light("rrnn-smc", "saturated_frac_y")),
        pct(light("rnn", "saturated_frac_y")),
        pct(light("smc-pid", "saturated_frac_y")),
        f3(light("rrnn-smc", "mean_um")),
        f3(light("rnn", "mean_um")),
        f3(light("smc-pid", "mean_um")),
        f3(load("rrnn-smc")),
        f3(load("rnn")),
        f3(load("smc-pid"))
    );
    Some(Study { table, paragraph })
}

/// Paper B Table 2.
fn table2(exps: &[Experiment]) -> Option<Section> {
    let level_cells = |controller: &str, paper: [Option<f64>; 7]| -> Option<Vec<Cell>> {
        let e = find(exps, "maglev-positioning", controller)?;
        let levels = e.result.metrics.get("levels")?.as_array()?;
        Some(
            (1..=7)
                .map(|mm| {
                    let l = levels.iter().find(|l| l["gap_mm"].as_f64() == Some(mm as f64));
                    let ours = l.and_then(|l| l["ss_max_sq_err_mm2"].as_f64());
                    let note = l.and_then(|l| l["reason"].as_str()).map(short_reason);
                    Cell { paper: paper[mm - 1], ours, note, detail: None }
                })
                .collect(),
        )
    };
    let rbf = level_cells("rbf-pid", paper::TABLE2_RBF)?;
    let pid = level_cells("pid", paper::TABLE2_PID)?;
    let failed = |cells: &[Cell]| {
        cells
            .iter()
            .enumerate()
            .filter(|(_, c)| c.ours.is_none())
            .map(|(i, _)| format!("{} mm", i + 1))
            .collect::<Vec<_>>()
    };
    let (frbf, fpid) = (failed(&rbf), failed(&pid));
    let at = |cells: &[Cell], mm: usize| cells[mm - 1].ours;
    let seed = find(exps, "maglev-positioning", "pid").map_or(1, |e| e.result.seed);
    let table = Table {
        caption: format!(
            "Table 2 (paper B) — one draw (seed {seed}, the default design) — positioning, steady-state max squared error on the measured gap, mm²"
        ),
        columns: (1..=7).map(|mm| format!("{mm} mm")).collect(),
        rows: vec![
            Row { label: "RBFNN-PID / rbf-pid".into(), cells: rbf.clone() },
            Row { label: "PID / pid".into(), cells: pid.clone() },
        ],
        ratio: Some(("ratio PID / RBF-PID".into(), 1, 0)),
    };
    let list = |v: &[String]| if v.is_empty() { "none".to_string() } else { v.join(", ") };
    let p = format!(
        "One draw of the sensor noise with the default baseline design (`fastest-at-nominal`: pole placement at 4 mm \
         with the fastest sampled-loop decay there; `neuroctl design maglev-positioning`). Levels lost: rbf-pid {}, pid {} \
         (the paper: PID loses 1 mm, RBFNN-PID none). At 4 mm ours are {} (rbf-pid) and {} mm² (pid) against the paper's \
         0.0016 and 0.0017. A single seed of a single design is not evidence: the table over four designs and 20 seeds \
         follows.",
        list(&frbf),
        list(&fpid),
        fmt_sig3(at(&rbf, 4)),
        fmt_sig3(at(&pid, 4)),
    );
    Some(Section { table, paragraph: p })
}

fn short_reason(r: &str) -> String {
    if r.contains("limit cycle") {
        "limit cycle".into()
    } else if r.contains("magnet") {
        "stuck to the magnet".into()
    } else if r.contains("floor") {
        "fell to the floor".into()
    } else if r.contains("faulted") {
        "run faulted".into()
    } else if r.contains('>') {
        "error beyond the bound".into()
    } else {
        r.chars().take(40).collect()
    }
}

/// Paper B Table 3.
fn table3(exps: &[Experiment]) -> Option<Section> {
    find(exps, "maglev-sine-1hz", "rbf-pid")?;
    let v = |s: &str, c: &str| metric(exps, s, c, "ss_max_sq_err_mm2");
    let row = |label: &str, c: &str, paper: [f64; 2]| Row {
        label: label.into(),
        cells: vec![cell(Some(paper[0]), v("maglev-sine-1hz", c)), cell(Some(paper[1]), v("maglev-sine-10hz", c))],
    };
    let seed = find(exps, "maglev-sine-10hz", "pid").map_or(1, |e| e.result.seed);
    let table = Table {
        caption: format!(
            "Table 3 (paper B) — one draw (seed {seed}, the default design) — sine tracking 4 mm ± 0.05 mm, steady-state max squared error on the measured gap, mm²"
        ),
        columns: vec!["1 Hz".into(), "10 Hz".into()],
        rows: vec![
            row("RBFNN-PID / rbf-pid", "rbf-pid", paper::TABLE3_RBF),
            row("PID / pid", "pid", paper::TABLE3_PID),
        ],
        ratio: Some(("ratio PID / RBF-PID".into(), 1, 0)),
    };
    let r10 = ratio(v("maglev-sine-10hz", "pid"), v("maglev-sine-10hz", "rbf-pid"));
    let p = format!(
        "One draw with the default design. The paper's PID has 3.2× the RBFNN-PID's error at 10 Hz; ours has {}×. The \
         table over designs and seeds follows.",
        r10.map(|r| format!("{r:.2}")).unwrap_or_else(|| "N/A".into())
    );
    Some(Section { table, paragraph: p })
}

fn col<'a>(t: &'a Trace, name: &str) -> &'a [f64] {
    t.get(name).unwrap_or(&[])
}

fn series(label: &str, x: &[f64], y: &[f64], color: usize, dashed: bool) -> Series {
    let style = if dashed { Style::Dashed } else { Style::Line };
    Series { label: label.into(), x: x.to_vec(), y: y.to_vec(), color, style }
}

fn diff(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x - y).collect()
}

fn scaled(a: &[f64], s: f64) -> Vec<f64> {
    a.iter().map(|x| x * s).collect()
}

/// Keeps the samples with time in [t0, t1].
fn window(t: &[f64], y: &[f64], t0: f64, t1: f64) -> (Vec<f64>, Vec<f64>) {
    t.iter().zip(y).filter(|(tk, _)| **tk >= t0 && **tk <= t1).map(|(a, b)| (*a, *b)).unzip()
}

fn label(controller: &str) -> &str {
    match controller {
        "rbf-pid" => "RBF-PID",
        "pid" => "PID",
        "rrnn-smc" => "RRNN",
        "rnn" => "RNN",
        "smc-pid" => "SMC-PID",
        other => other,
    }
}

/// Paper A Fig. 3: the reference contours, the window in both readings.
fn contour_figure() -> Figure {
    use neuroctl_core::reference::{Circle, Contour, Window, WindowVariant};
    let sample = |c: &dyn Contour<f64>| {
        let n = 4000;
        let d = c.duration();
        let (x, y): (Vec<f64>, Vec<f64>) = (0..=n)
            .map(|k| {
                let p = c.at(d * k as f64 / n as f64 * (1.0 - 1e-12));
                (p.pos[0] * 1e3, p.pos[1] * 1e3)
            })
            .unzip();
        (x, y)
    };
    let circle = Circle { radius_m: 0.02, omega_rad_s: 0.5, turns: 1.0 };
    let w = |variant| Window { segment_time_s: 2.0, length_m: 0.02, cycles: 1.0, variant };
    let (cx, cy) = sample(&circle);
    let (px, py) = sample(&w(WindowVariant::Printed));
    let (rx, ry) = sample(&w(WindowVariant::Rounded));
    Figure {
        name: "a-fig3-contours".into(),
        title: "Paper A Fig. 3 — contours: circle, window printed and rounded".into(),
        panels: vec![
            Panel {
                title: "(a) circle".into(),
                x_label: "x (mm)".into(),
                y_label: "y (mm)".into(),
                series: vec![series("circle", &cx, &cy, 0, false)],
                equal_aspect: true,
            },
            Panel {
                title: "(b) window: printed (Table 1) and rounded".into(),
                x_label: "x (mm)".into(),
                y_label: "y (mm)".into(),
                series: vec![series("printed", &px, &py, 1, false), series("rounded", &rx, &ry, 2, true)],
                equal_aspect: true,
            },
        ],
        contour_left: false,
    }
}

fn paper_a_figures(exps: &[Experiment], out: &mut Vec<Figure>) {
    if find(exps, "xy-circle", "rrnn-smc").is_some() || find(exps, "xy-window", "rrnn-smc").is_some() {
        out.push(contour_figure());
    }
    // Fig. 4 is the paper's RNN: run with the rates the paper lists for it
    // (the `-rnn-rates` variants), the run behind its Table 1 row, not the
    // RRNN's rates (that run is Table 1's first row and the ablation's).
    for (fig, controller, suffix, which) in [
        ("4", "rnn", RNN_RATES_SUFFIX, "the paper's RNN rates η = 2.1, 4.0, 4.0, 0.7, 2.0"),
        ("5", "rrnn-smc", "", "the paper's RRNN rates"),
    ] {
        for contour in ["circle", "window"] {
            let Some(e) = find(exps, &format!("xy-{contour}{suffix}"), controller) else { continue };
            let t = &e.trace;
            let time = col(t, "t");
            let mm = |n| scaled(col(t, n), 1e-3);
            let (rx, ry, x, y) = (mm("x_ref"), mm("y_ref"), mm("x"), mm("y"));
            // The error is µm on a 40 mm contour: drawn magnified.
            let m = crate::figures::error_magnification(&rx, &ry, &x, &y);
            let (ax, ay) = crate::figures::magnify(&rx, &ry, &x, &y, m);
            out.push(Figure {
                name: format!("a-fig{fig}-{contour}-{controller}"),
                title: format!("Paper A Fig. {fig} — {} control, {contour} contour ({which})", label(controller)),
                panels: vec![
                    Panel {
                        title: format!("commanded and actual contour, error × {}", crate::figures::tick(m)),
                        x_label: "x (mm)".into(),
                        y_label: "y (mm)".into(),
                        // The commanded path on top, so the magnified actual one does not hide it.
                        series: vec![
                            series(&format!("actual, error × {}", crate::figures::tick(m)), &ax, &ay, 2, false),
                            series("commanded", &rx, &ry, 0, true),
                        ],
                        equal_aspect: true,
                    },
                    Panel {
                        title: "x-axis tracking error".into(),
                        x_label: "time (s)".into(),
                        y_label: "T_x = x_ref − x (µm)".into(),
                        series: vec![series("T_x", time, &diff(col(t, "x_ref"), col(t, "x")), 1, false)],
                        equal_aspect: false,
                    },
                    Panel {
                        title: "y-axis tracking error".into(),
                        x_label: "time (s)".into(),
                        y_label: "T_y = y_ref − y (µm)".into(),
                        series: vec![series("T_y", time, &diff(col(t, "y_ref"), col(t, "y")), 2, false)],
                        equal_aspect: false,
                    },
                ],
                contour_left: true,
            });
        }
    }
    for (scenario, title) in [
        ("xy-circle", "Ablation on the circle — contour error of the three controllers"),
        ("xy-window", "Ablation on the printed window — contour error of the three controllers"),
        ("xy-window-light", "Window with J × 0.5 (ours) — contour error"),
        (
            "xy-window-heavy",
            "Window with J × 2 and a 0.3 N·m load step on x at 10 s (ours) — contour error, up to the fault",
        ),
        ("xy-window-load", "Window with 1 N·m load steps on x at 10 s and y at 15 s (ours) — contour error"),
    ] {
        // The three controllers' traces overlap within the noise: the RRNN's
        // error, then each other controller's difference from it, as a
        // moving mean (what Table 1's means compare).
        let Some(base) = find(exps, scenario, "rrnn-smc") else { continue };
        let (bt, be, bu) = (col(&base.trace, "t"), col(&base.trace, "contour_err"), col(&base.trace, "y_u"));
        let window = (ABLATION_MEAN_S / base.scenario.sim().dt_s).round().max(1.0) as usize;
        let mut err = Vec::new();
        let mut u = Vec::new();
        for (i, c) in ["rnn", "smc-pid"].iter().enumerate() {
            if let Some(e) = find(exps, scenario, c) {
                let n = bt.len().min(e.trace.len());
                let d = |a: &[f64], b: &[f64]| moving_mean(&diff(&a[..n.min(a.len())], &b[..n.min(b.len())]), window);
                let label = format!("{} − RRNN", label(c));
                err.push(series(&label, &bt[..n], &d(col(&e.trace, "contour_err"), be), i + 2, false));
                u.push(series(&label, &bt[..n], &d(col(&e.trace, "y_u"), bu), i + 2, false));
            }
        }
        let zero = |t: &[f64]| series("", &[t[0], t[t.len() - 1]], &[0.0, 0.0], 0, true);
        if !bt.is_empty() {
            err.push(zero(bt));
            u.push(zero(bt));
        }
        out.push(Figure {
            name: format!("a-{scenario}-controllers"),
            title: format!("Paper A — {title}"),
            panels: vec![
                Panel {
                    title: "(a) contour error T of the RRNN".into(),
                    x_label: "time (s)".into(),
                    y_label: "T (µm)".into(),
                    series: vec![series("RRNN", bt, be, 1, false)],
                    equal_aspect: false,
                },
                Panel {
                    title: format!("(b) contour error minus the RRNN's, {ABLATION_MEAN_S} s moving mean"),
                    x_label: "time (s)".into(),
                    y_label: "ΔT (µm)".into(),
                    series: err,
                    equal_aspect: false,
                },
                Panel {
                    title: format!("(c) y-axis current command minus the RRNN's, {ABLATION_MEAN_S} s moving mean"),
                    x_label: "time (s)".into(),
                    y_label: "ΔU_y (A)".into(),
                    series: u,
                    equal_aspect: false,
                },
            ],
            contour_left: false,
        });
    }
}

/// The window of the ablation figures' moving means (s): long against the
/// noise and the chatter (1 ms samples), short against a 12.6 s circle or a
/// 2 s window side.
pub const ABLATION_MEAN_S: f64 = 0.5;

/// The centred moving mean of `v` over `window` samples (shorter at the ends).
pub fn moving_mean(v: &[f64], window: usize) -> Vec<f64> {
    let mut sums = Vec::with_capacity(v.len() + 1);
    sums.push(0.0);
    for x in v {
        sums.push(sums[sums.len() - 1] + x);
    }
    let half = window / 2;
    (0..v.len())
        .map(|k| {
            let (a, b) = (k.saturating_sub(half), (k + window - half).min(v.len()));
            (sums[b] - sums[a]) / (b - a) as f64
        })
        .collect()
}

/// A paper B figure of one quantity: (name, title, scenario, quantity, time span).
type PairFigure<'a> = (&'a str, &'a str, &'a str, &'a str, Option<(f64, f64)>);

/// Panels (a) PID, (b) RBF-PID of one quantity of a maglev run.
fn maglev_pair(exps: &[Experiment], scenario: &str, quantity: &str, span: Option<(f64, f64)>) -> Vec<Panel> {
    let mut panels = Vec::new();
    for (tag, c) in [("(a)", "pid"), ("(b)", "rbf-pid")] {
        let Some(e) = find(exps, scenario, c) else { continue };
        let t = &e.trace;
        let time = col(t, "t");
        let cut = |y: &[f64]| match span {
            Some((a, b)) => window(time, y, a, b),
            None => (time.to_vec(), y.to_vec()),
        };
        let (series, y_label) = match quantity {
            "position" => {
                let (tr, r) = cut(col(t, "ref_gap"));
                let (tg, g) = cut(col(t, "gap"));
                // The reference last, so the noisy gap does not hide it.
                (vec![series("gap", &tg, &g, 1, false), series("reference", &tr, &r, 0, true)], "gap Y (mm)")
            }
            "error" => {
                let (te, er) = cut(&diff(col(t, "ref_gap"), col(t, "gap")));
                (vec![series("r − Y", &te, &er, 2, false)], "error (mm)")
            }
            _ => {
                let (ti, i) = cut(col(t, "current"));
                (vec![series("coil current", &ti, &i, 3, false)], "current I (A)")
            }
        };
        panels.push(Panel {
            title: format!("{tag} {} control", label(c)),
            x_label: "time (s)".into(),
            y_label: y_label.into(),
            series,
            equal_aspect: false,
        });
    }
    panels
}

fn gains_figure(exps: &[Experiment], scenario: &str, name: &str, title: &str) -> Option<Figure> {
    let e = find(exps, scenario, "rbf-pid")?;
    let t = &e.trace;
    let time = col(t, "t");
    let rel = |n: &str| {
        let v = col(t, n);
        let v0 = v.first().copied().unwrap_or(1.0);
        scaled(v, if v0 != 0.0 { 1.0 / v0 } else { 1.0 })
    };
    Some(Figure {
        name: name.into(),
        title: title.into(),
        contour_left: false,
        panels: vec![
            Panel {
                title: "(a) online PID gains relative to the designed gains".into(),
                x_label: "time (s)".into(),
                y_label: "K(t) / K(0)".into(),
                series: vec![
                    series("k_p", time, &rel("kp"), 1, false),
                    series("k_i", time, &rel("ki"), 2, false),
                    series("k_d", time, &rel("kd"), 3, false),
                ],
                equal_aspect: false,
            },
            Panel {
                title: "(b) Jacobian ∂ỹ/∂ũ identified by the RBF network".into(),
                x_label: "time (s)".into(),
                y_label: "J (mm/V)".into(),
                series: vec![series("J", time, col(t, "jacobian"), 4, false)],
                equal_aspect: false,
            },
        ],
    })
}

fn paper_b_figures(exps: &[Experiment], out: &mut Vec<Figure>) {
    let first = out.len();
    let end10 = find(exps, "maglev-sine-10hz", "pid").and_then(|e| e.trace.time().last().copied()).unwrap_or(5.0);
    let span10 = Some((end10 - 0.3, end10));
    let pairs: [PairFigure; 9] = [
        ("b-fig10-position", "Paper B Fig. 10 — positioning: gap response", "maglev-positioning", "position", None),
        ("b-fig11-error", "Paper B Fig. 11 — positioning: gap error", "maglev-positioning", "error", None),
        ("b-fig12-current", "Paper B Fig. 12 — positioning: coil current", "maglev-positioning", "current", None),
        ("b-fig14-position-1hz", "Paper B Fig. 14 — 1 Hz sine: gap response", "maglev-sine-1hz", "position", None),
        ("b-fig15-error-1hz", "Paper B Fig. 15 — 1 Hz sine: gap error", "maglev-sine-1hz", "error", None),
        ("b-fig16-current-1hz", "Paper B Fig. 16 — 1 Hz sine: coil current", "maglev-sine-1hz", "current", None),
        (
            "b-fig17-position-10hz",
            "Paper B Fig. 17 — 10 Hz sine: gap response (last 0.3 s)",
            "maglev-sine-10hz",
            "position",
            span10,
        ),
        (
            "b-fig18-error-10hz",
            "Paper B Fig. 18 — 10 Hz sine: gap error (last 0.3 s)",
            "maglev-sine-10hz",
            "error",
            span10,
        ),
        (
            "b-fig19-current-10hz",
            "Paper B Fig. 19 — 10 Hz sine: coil current (last 0.3 s)",
            "maglev-sine-10hz",
            "current",
            span10,
        ),
    ];
    for (name, title, scenario, quantity, span) in pairs {
        let panels = maglev_pair(exps, scenario, quantity, span);
        if !panels.is_empty() {
            out.push(Figure { name: name.into(), title: title.into(), panels, contour_left: false });
        }
    }
    if let Some(f) = gains_figure(
        exps,
        "maglev-positioning",
        "b-fig13-gains-jacobian",
        "Paper B Fig. 13 — positioning: online gains and Jacobian (RBF-PID)",
    ) {
        out.push(f);
    }
    // The paper's one Fig. 20 shows the gains and the Jacobian of sine
    // tracking: here both frequencies, one above the other.
    let sines: Vec<(&str, Figure)> = [("1 Hz", "maglev-sine-1hz"), ("10 Hz", "maglev-sine-10hz")]
        .into_iter()
        .filter_map(|(label, scenario)| Some((label, gains_figure(exps, scenario, "", "")?)))
        .collect();
    if !sines.is_empty() {
        let letters = ["(a)", "(b)", "(c)", "(d)"];
        let panels = sines
            .into_iter()
            .flat_map(|(label, f)| f.panels.into_iter().map(move |p| (label, p)))
            .zip(letters)
            .map(|((label, mut p), letter)| {
                let what = p.title.split_once(") ").map_or(p.title.clone(), |(_, w)| w.to_string());
                p.title = format!("{letter} {label} sine: {what}");
                p
            })
            .collect();
        out.push(Figure {
            name: "b-fig20-gains-jacobian".into(),
            title: "Paper B Fig. 20 — sine tracking: online gains and Jacobian (RBF-PID)".into(),
            panels,
            contour_left: false,
        });
    }
    // In the paper's order: Fig. 10, 11, 12, 13, 14, …, 20.
    out[first..].sort_by_key(|f| paper_figure_number(&f.name));
}

/// The paper figure a figure regenerates, from its name (`b-fig13-…` → 13);
/// figures of ours (no number) sort after the paper's.
fn paper_figure_number(name: &str) -> u32 {
    name.split('-').find_map(|part| part.strip_prefix("fig")?.parse().ok()).unwrap_or(u32::MAX)
}

/// Builds the report from the experiments that ran (either paper or both)
/// and the claims ledger.
pub fn build(exps: &[Experiment], ledger: Option<&neuroctl_ledger::Ledger>, provenance: Provenance) -> Report {
    let sections = [table1(exps), table2(exps), table3(exps)].into_iter().flatten().collect();
    let ledger = ledger.map(crate::claims::section);
    let studies = [
        design_study(exps),
        mechanism_study(exps),
        sensitivity_study(exps),
        disturbed_study(exps),
        crate::robust::study(exps),
    ]
    .into_iter()
    .flatten()
    .collect();
    let mut figures = Vec::new();
    paper_a_figures(exps, &mut figures);
    paper_b_figures(exps, &mut figures);
    crate::robust::figures(exps, &mut figures);
    Report { sections, ledger, studies, figures, axes: Default::default(), provenance }
}

/// A study cell's detail: "held k/n, p05–p95" or "held 0/n: magnet 18, bound 2".
fn study_detail(r: &neuroctl_maglev::study::Row) -> String {
    let held = (r.held_frac * r.seeds as f64).round() as usize;
    let mut d = format!("held {held}/{}", r.seeds);
    if let (Some(a), Some(b)) = (r.p05, r.p95) {
        d.push_str(&format!(", {}–{}", fmt_sig3(Some(a)), fmt_sig3(Some(b))));
    }
    if !r.failures.is_empty() {
        let f: Vec<String> = r.failures.iter().map(|(k, n)| format!("{k} {n}")).collect();
        d.push_str(&format!("; lost: {}", f.join(", ")));
    }
    d
}

fn held_count(r: &neuroctl_maglev::study::Row) -> usize {
    (r.held_frac * r.seeds as f64).round() as usize
}

type StudyRows<'a> = Vec<&'a neuroctl_maglev::study::Row>;

/// A study table's cell: the paper's value beside the row's median, with
/// its held count and range as the detail (empty where no row).
fn study_cell(paper: Option<f64>, r: Option<&neuroctl_maglev::study::Row>) -> Cell {
    Cell { paper, ours: r.and_then(|r| r.median), note: None, detail: r.map(study_detail) }
}

fn study_rows<'a>(rows: &'a [neuroctl_maglev::study::Row], design: &str, controller: &str) -> StudyRows<'a> {
    rows.iter().filter(|r| r.design == design && r.controller == controller).collect()
}

/// Table 2 over designs × seeds.
fn study_table2(study: &neuroctl_maglev::study::Study) -> Section {
    let n = study.seeds.len();
    let mut rows = Vec::new();
    for d in &study.designs {
        for (c, paper) in [("rbf-pid", paper::TABLE2_RBF), ("pid", paper::TABLE2_PID)] {
            let rs = study_rows(&study.table2, &d.design, c);
            let cells = (1..=7)
                .map(|mm| study_cell(paper[mm - 1], rs.iter().find(|r| r.gap_mm == Some(mm as f64)).copied()))
                .collect();
            rows.push(Row { label: format!("{} / {c}", d.design), cells });
        }
    }
    let table = Table {
        caption: format!(
            "Table 2 (paper B) over designs × {n} seeds — positioning, steady-state max squared error on the measured gap, mm²: median over the seeds that held the level, with the held count and the 5–95 % range"
        ),
        columns: (1..=7).map(|mm| format!("{mm} mm")).collect(),
        rows,
        ratio: None,
    };
    Section { table, paragraph: table2_claims(study) }
}

/// The paper's Table 2 claims, judged per design from the seed study.
fn table2_claims(study: &neuroctl_maglev::study::Study) -> String {
    let n = study.seeds.len();
    let at = |design: &str, c: &str, mm: f64| {
        study.table2.iter().find(|r| r.design == design && r.controller == c && r.gap_mm == Some(mm))
    };
    let count = |design: &str, c: &str, mm: f64| at(design, c, mm).map_or(0, held_count);
    let mut held = Vec::new();
    let (mut pid_loses_1, mut rbf_holds_1, mut saves, mut costs) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for d in &study.designs {
        let l = d.design.as_str();
        held.push(format!(
            "{l}: rbf-pid {}/{n} and {}/{n}, pid {}/{n} and {}/{n}",
            count(l, "rbf-pid", 1.0),
            count(l, "rbf-pid", 2.0),
            count(l, "pid", 1.0),
            count(l, "pid", 2.0)
        ));
        if count(l, "pid", 1.0) == 0 {
            pid_loses_1.push(l.to_string());
        }
        if 2 * count(l, "rbf-pid", 1.0) >= n {
            rbf_holds_1.push(l.to_string());
        }
        for mm in 1..=7 {
            let (r, p) = (count(l, "rbf-pid", mm as f64), count(l, "pid", mm as f64));
            if 2 * r >= n && 2 * p < n {
                saves.push(format!("{mm} mm under {l} ({r}/{n} vs {p}/{n})"));
            }
            if 2 * p >= n && 2 * r < n {
                costs.push(format!("{mm} mm under {l} ({r}/{n} vs {p}/{n})"));
            }
        }
    }
    let list = |v: &[String]| if v.is_empty() { "none".to_string() } else { v.join(", ") };
    // Where both hold in most seeds: is rbf-pid's error smaller beyond the seed spread?
    let (mut better, mut worse, mut overlap) = (Vec::new(), Vec::new(), 0usize);
    for d in &study.designs {
        for mm in 1..=7 {
            let (Some(r), Some(p)) = (at(&d.design, "rbf-pid", mm as f64), at(&d.design, "pid", mm as f64)) else {
                continue;
            };
            if 2 * held_count(r) < n || 2 * held_count(p) < n {
                continue;
            }
            match (r.p05, r.p95, p.p05, p.p95) {
                (Some(_), Some(r95), Some(p05), Some(_)) if r95 < p05 => better.push(format!("{mm} mm ({})", d.design)),
                (Some(r05), Some(_), Some(_), Some(p95)) if p95 < r05 => worse.push(format!("{mm} mm ({})", d.design)),
                _ => overlap += 1,
            }
        }
    }
    format!(
        "Held at 1 mm and 2 mm (seeds out of {n}): {}. The paper's claims, design by design: PID cannot hold 1 mm — \
         true in every seed under {}; RBFNN-PID holds 1 mm — in at least half the seeds under {}; the adaptation saves a \
         level the fixed gains lose (rbf-pid in at least half the seeds, pid in fewer) — {}; the reverse, a level the \
         adaptation loses and the fixed gains hold — {}. Where both hold a level in \
         most seeds, rbf-pid's 5–95 % range lies below pid's at {}, above it at {}, and the two overlap in the other {} \
         cells. The metric is the paper's, on the measured gap (eq. 42 of the ADC voltage, noise included); on the true gap the \
         medians are {:.1}–{:.1}× smaller. Each design's gains and spectral radii are in `tables/table2.json` and \
         `neuroctl design maglev-positioning --set controller.design.method=…`.",
        held.join("; "),
        list(&pid_loses_1),
        list(&rbf_holds_1),
        list(&saves),
        list(&costs),
        list(&better),
        list(&worse),
        overlap,
        true_ratio(study).0,
        true_ratio(study).1,
    )
}

/// The range of measured / true medians over the held Table 2 cells.
fn true_ratio(study: &neuroctl_maglev::study::Study) -> (f64, f64) {
    study
        .table2
        .iter()
        .filter_map(|r| Some(r.median? / r.median_true?))
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), v| (lo.min(v), hi.max(v)))
}

/// Table 3 over designs × seeds.
fn study_table3(study: &neuroctl_maglev::study::Study) -> Section {
    let n = study.seeds.len();
    let mut rows = Vec::new();
    for d in &study.designs {
        for (c, paper) in [("rbf-pid", paper::TABLE3_RBF), ("pid", paper::TABLE3_PID)] {
            let rs = study_rows(&study.table3, &d.design, c);
            let cells = [1.0, 10.0]
                .iter()
                .enumerate()
                .map(|(i, f)| study_cell(Some(paper[i]), rs.iter().find(|r| r.freq_hz == Some(*f)).copied()))
                .collect();
            rows.push(Row { label: format!("{} / {c}", d.design), cells });
        }
    }
    let table = Table {
        caption: format!(
            "Table 3 (paper B) over designs × {n} seeds — sine tracking 4 mm ± 0.05 mm, steady-state max squared error on the measured gap, mm²: median, held count, 5–95 % range"
        ),
        columns: vec!["1 Hz".into(), "10 Hz".into()],
        rows,
        ratio: None,
    };
    let mut ratios = Vec::new();
    for d in &study.designs {
        let m = |c: &str| {
            study_rows(&study.table3, &d.design, c).into_iter().find(|r| r.freq_hz == Some(10.0)).and_then(|r| r.median)
        };
        if let Some(r) = ratio(m("pid"), m("rbf-pid")) {
            ratios.push(format!("{} {r:.2}×", d.design));
        }
    }
    let paragraph = format!(
        "The paper's PID has 3.2× the RBFNN-PID's error at 10 Hz (0.0041 vs 0.0013 mm²). Our ratio of medians pid / rbf-pid \
         at 10 Hz, per design: {}. With a 0.05 mm command the tracking errors are a few µm, the gain law's drive (∝ e·x) is \
         tiny, and the gains barely move within a run: the two controllers are nearly the same loop, and the measured-gap \
         error is set by the sensor noise (the noise sweep below).",
        if ratios.is_empty() { "N/A".to_string() } else { ratios.join(", ") }
    );
    Section { table, paragraph }
}

/// A fraction as a whole percentage.
fn pct_whole(v: Option<f64>) -> String {
    v.map(|x| format!("{:.0} %", 100.0 * x)).unwrap_or_else(|| "N/A".into())
}

/// The mechanism: J against the true sensitivity, and the drift signs.
fn mechanism_section(study: &neuroctl_maglev::study::Study) -> Study {
    let rows: Vec<Vec<String>> = study
        .mechanism
        .iter()
        .filter(|m| m.seeds > 0)
        .map(|m| {
            vec![
                m.design.clone(),
                format!("{} mm", m.gap_mm),
                m.seeds.to_string(),
                f3(m.jacobian_median_mm_per_v),
                f3(m.sensitivity_true_median_mm_per_v),
                format!("{} ({}–{})", f3(m.jacobian_ratio_median), f3(m.jacobian_ratio_p05), f3(m.jacobian_ratio_p95)),
                pct_whole(m.jacobian_positive_frac),
                pct_whole(m.e_xp_positive_frac),
                pct_whole(m.e_xd_negative_frac),
                f3(m.ki_ratio_median),
                f3(m.kd_ratio_median),
            ]
        })
        .collect();
    let table = crate::tables::PlainTable {
        caption: "The gain law's mechanism (rbf-pid, levels held; medians over the seeds): the identified Jacobian J against the plant's true one-step sensitivity ∂ỹ(k)/∂ũ(k−1) (mm/V), and the signs of the drive terms over each hold".into(),
        columns: vec![
            "design".into(),
            "level".into(),
            "seeds held".into(),
            "⟨J⟩".into(),
            "true ∂ỹ/∂ũ".into(),
            "J / true (5–95 %)".into(),
            "⟨J⟩ > 0".into(),
            "⟨e·x_p⟩ > 0".into(),
            "⟨e·x_d⟩ < 0".into(),
            "k_i end/start".into(),
            "k_d end/start".into(),
        ],
        rows,
    };
    let held: Vec<_> = study.mechanism.iter().filter(|m| m.seeds > 0).collect();
    let (rlo, rhi) = held
        .iter()
        .filter_map(|m| m.jacobian_ratio_median)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    let all = |f: &dyn Fn(&&neuroctl_maglev::study::MechanismRow) -> Option<f64>| {
        held.iter().all(|m| f(m).is_some_and(|v| v == 1.0))
    };
    let signs =
        if all(&|m| m.e_xp_positive_frac) && all(&|m| m.e_xd_negative_frac) && all(&|m| m.jacobian_positive_frac) {
            "in every held level of every seed ⟨J⟩ > 0, ⟨e·x_p⟩ > 0, ⟨e·x_i⟩ = ⟨e²⟩ > 0 and ⟨e·x_d⟩ < 0"
        } else {
            "the signs are not the same in every held level (see the table)"
        };
    let paragraph = format!(
        "The law ΔK_X = η_X e J x_X drifts each gain by η_X J ⟨e·x_X⟩ per sample. Over the holds {signs}: k_p and k_i can \
         only rise and k_d only fall — no scalar J lowers all three gains, which is what a smaller gap needs (designed per \
         gap the gains scale roughly ∝ Y₀). The identified J is {} to {}× the plant's true one-step sensitivity (medians per \
         level), and it grows with the gap where the true sensitivity falls: the identifier fits ỹ(k) from ỹ(k−1), and its \
         slope in the command is not the plant's. Over one hold the gains move by a few per cent (k_i end/start), far \
         less than the factor of ~4 between the gains designed at 1 and at 4 mm.",
        fmt_sig3(Some(rlo)),
        fmt_sig3(Some(rhi))
    );
    Study { table, paragraph }
}

/// The noise sweep.
fn noise_section(study: &neuroctl_maglev::study::Study) -> Study {
    let mut rows = Vec::new();
    let mut levels: Vec<f64> = study.noise.iter().map(|r| r.noise_v_rms).collect();
    levels.dedup();
    for n in &levels {
        for c in ["rbf-pid", "pid"] {
            let mut row = vec![format!("{:.1} mV", n * 1e3), c.to_string()];
            for what in ["4 mm", "10 Hz"] {
                let r = study.noise.iter().find(|r| r.noise_v_rms == *n && r.controller == c && r.experiment == what);
                row.push(r.map_or("N/A".into(), |r| {
                    format!(
                        "{} ({}–{}), held {}/{}",
                        f3(r.median),
                        f3(r.p05),
                        f3(r.p95),
                        (r.held_frac * r.seeds as f64).round(),
                        r.seeds
                    )
                }));
            }
            rows.push(row);
        }
    }
    let table = crate::tables::PlainTable {
        caption: format!(
            "Sensor-noise sweep (default design, {} seeds): steady-state max squared error on the measured gap at the 4 mm level and on the 10 Hz sine, mm², median (5–95 %)",
            study.seeds.len()
        ),
        columns: vec!["noise (rms)".into(), "controller".into(), "4 mm".into(), "10 Hz".into()],
        rows,
    };
    let paragraph = format!(
        "The default noise, {:.2} mV rms, is the sensor's repeatability (< 0.1 % of its 4.57 V full scale) read as a ±3σ \
         bound (docs/estimates.md#b8). The errors grow with the noise and both controllers lose the 4 mm level and the \
         10 Hz sine by 4 mV: the fastest-at-nominal loop has a sensitivity peak M_s ≈ 4 at 4 mm and amplifies the noise, and \
         its derivative gain puts it on the DAC. The paper's 4 mm and 10 Hz values (0.0016–0.0017 and 0.0013–0.0041 mm²) \
         lie inside this sweep.",
        study.noise_v_rms * 1e3
    );
    Study { table, paragraph }
}

fn noise_figure(study: &neuroctl_maglev::study::Study) -> Figure {
    let mut panels = Vec::new();
    for (what, title) in [("4 mm", "(a) 4 mm positioning level"), ("10 Hz", "(b) 10 Hz sine")] {
        let mut series_v = Vec::new();
        for (i, c) in ["rbf-pid", "pid"].iter().enumerate() {
            let pts: Vec<(f64, f64, f64, f64)> = study
                .noise
                .iter()
                .filter(|r| r.controller == *c && r.experiment == what)
                .filter_map(|r| Some((r.noise_v_rms * 1e3, r.median?, r.p05?, r.p95?)))
                .collect();
            let x: Vec<f64> = pts.iter().map(|p| p.0).collect();
            series_v.push(series(
                &format!("{} median", label(c)),
                &x,
                &pts.iter().map(|p| p.1).collect::<Vec<_>>(),
                i + 1,
                false,
            ));
            let xx: Vec<f64> = x.iter().chain(&x).copied().collect();
            let yy: Vec<f64> = pts.iter().map(|p| p.2).chain(pts.iter().map(|p| p.3)).collect();
            let mut s = series(&format!("{} 5 % and 95 %", label(c)), &xx, &yy, i + 1, true);
            s.style = Style::Points;
            series_v.push(s);
        }
        // The levels where every seed was lost have no value: marked on the
        // top of the panel, so the sweep's end is not mistaken for 3 mV.
        let top = series_v.iter().flat_map(|s| s.y.iter().copied()).filter(|v| v.is_finite()).fold(0.0f64, f64::max);
        for (i, c) in ["rbf-pid", "pid"].iter().enumerate() {
            let lost: Vec<f64> = study
                .noise
                .iter()
                .filter(|r| r.controller == *c && r.experiment == what && r.median.is_none())
                .map(|r| r.noise_v_rms * 1e3)
                .collect();
            if !lost.is_empty() {
                let y = vec![top * (1.04 + 0.04 * i as f64); lost.len()];
                let mut s = series(&format!("{}: every seed lost (no value)", label(c)), &lost, &y, i + 1, false);
                s.style = Style::Crosses;
                series_v.push(s);
            }
        }
        panels.push(Panel {
            title: title.into(),
            x_label: "sensor noise (mV rms)".into(),
            y_label: "ss max sq err, measured gap (mm²)".into(),
            series: series_v,
            equal_aspect: false,
        });
    }
    Figure {
        name: "b-noise-sweep".into(),
        title: "Paper B — steady-state error against the sensor noise (held seeds)".into(),
        panels,
        contour_left: false,
    }
}

fn jacobian_figure(study: &neuroctl_maglev::study::Study) -> Figure {
    let mut a = Vec::new();
    let mut b = Vec::new();
    let mut truth: Option<(Vec<f64>, Vec<f64>)> = None;
    for (i, d) in study.designs.iter().enumerate() {
        let rows: Vec<_> = study
            .mechanism
            .iter()
            .filter(|m| {
                m.design == d.design
                    && m.jacobian_ratio_median.is_some()
                    && m.sensitivity_true_median_mm_per_v.is_some()
            })
            .collect();
        let x: Vec<f64> = rows.iter().map(|m| m.gap_mm).collect();
        let j: Vec<f64> = rows.iter().map(|m| m.jacobian_median_mm_per_v.unwrap_or(f64::NAN)).collect();
        let r: Vec<f64> = rows.iter().map(|m| m.jacobian_ratio_median.unwrap_or(f64::NAN)).collect();
        if x.is_empty() {
            continue;
        }
        let mut s = series(&format!("⟨J⟩, {}", d.design), &x, &j, i + 1, false);
        s.style = Style::Points;
        a.push(s);
        let mut s = series(&d.design, &x, &r, i + 1, false);
        s.style = Style::Points;
        b.push(s);
        if truth.as_ref().is_none_or(|t| t.0.len() < x.len()) {
            truth = Some((
                x.clone(),
                rows.iter().map(|m| m.sensitivity_true_median_mm_per_v.unwrap_or(f64::NAN)).collect(),
            ));
        }
    }
    if let Some((x, y)) = truth {
        a.push(series("true ∂ỹ(k)/∂ũ(k−1)", &x, &y, 0, true));
    }
    Figure {
        name: "b-jacobian-vs-true".into(),
        title: "Paper B — identified Jacobian J vs the true sensitivity (rbf-pid, held seeds)".into(),
        panels: vec![
            Panel {
                title: "(a) mean J per hold and the true sensitivity (log axis)".into(),
                x_label: "level (mm)".into(),
                y_label: "∂ỹ/∂ũ (mm/V)".into(),
                series: a,
                equal_aspect: false,
            },
            Panel {
                title: "(b) ratio ⟨J⟩ / ⟨true⟩".into(),
                x_label: "level (mm)".into(),
                y_label: "J / true (—)".into(),
                series: b,
                equal_aspect: false,
            },
        ],
        contour_left: false,
    }
}

/// Adds paper B's study (Tables 2–3 over designs × seeds, the mechanism,
/// the noise sweep, their figures) to the report: each seed table right
/// after its one-draw table.
pub fn add_paper_b_study(report: &mut Report, study: &neuroctl_maglev::study::Study) {
    for (prefix, section) in [("Table 2 (paper B)", study_table2(study)), ("Table 3 (paper B)", study_table3(study))] {
        let at = report
            .sections
            .iter()
            .rposition(|s| s.table.caption.starts_with(prefix))
            .map_or(report.sections.len(), |i| i + 1);
        report.sections.insert(at, section);
    }
    report.studies.push(mechanism_section(study));
    report.studies.push(noise_section(study));
    let jacobian = jacobian_figure(study);
    // J (≈ 0.1 mm/V) and the true sensitivity (≈ 1e-3 mm/V) on one axis: logarithmic.
    report.axes.insert(jacobian.name.clone(), vec![crate::figures::Axes { log_x: false, log_y: true }]);
    report.figures.push(jacobian);
    report.figures.push(noise_figure(study));
}
