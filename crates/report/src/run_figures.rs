//! The standard figures of one run — `neuroctl plot DIR` and `neuroctl run
//! … --plot` — with the report's look ([`crate::figures`]).
//!
//! Each registered system ([`neuroctl_systems::REGISTRY`]) has a small
//! description of its standard panels here, [`STANDARD_PANELS`]: which
//! trace columns (by their `trace.csv` header, `name_unit`) each panel
//! draws and how. A figure is drawn from the columns the trace has: a
//! series whose column is missing is left out, a panel without series and
//! a figure without panels too (a real-time run's trace has more columns,
//! a custom one may have fewer).
//!
//! - maglev (paper B): the gap and the reference, the error r − Y, the coil
//!   current (`run-response`); the online PID gains relative to their start
//!   and the identified Jacobian beside the plant's true one-step
//!   sensitivity (`run-gains`).
//! - X-Y table (paper A): the commanded and the actual contour with the
//!   per-axis tracking errors (`run-contour`); the current commands, the
//!   sliding surfaces S and the bound estimates Ĥ of both axes
//!   (`run-signals`).

use neuroctl_sim::trace::{Signal, Trace};

use crate::figures::{Figure, Panel, Series, Style};

/// What a series plots, from the trace's columns (by header).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Quantity {
    /// A column times a factor (unit conversions).
    Column(&'static str, f64),
    /// The first column minus the second (an error).
    Difference(&'static str, &'static str),
    /// A column over its first value (a gain against its start; a first
    /// value of 0 leaves it unscaled).
    Relative(&'static str),
}

impl Quantity {
    /// The trace columns (headers) it reads.
    pub fn columns(&self) -> Vec<&'static str> {
        match *self {
            Quantity::Column(c, _) | Quantity::Relative(c) => vec![c],
            Quantity::Difference(a, b) => vec![a, b],
        }
    }

    fn values(&self, trace: &Trace) -> Option<Vec<f64>> {
        Some(match *self {
            Quantity::Column(c, k) => column(trace, c)?.iter().map(|v| v * k).collect(),
            Quantity::Difference(a, b) => column(trace, a)?.iter().zip(column(trace, b)?).map(|(x, y)| x - y).collect(),
            Quantity::Relative(c) => {
                let v = column(trace, c)?;
                let v0 = v.first().copied().unwrap_or(1.0);
                let k = if v0 != 0.0 && v0.is_finite() { 1.0 / v0 } else { 1.0 };
                v.iter().map(|x| x * k).collect()
            }
        })
    }
}

/// One series of a panel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeriesSpec {
    /// Legend text.
    pub label: &'static str,
    /// The x values: `None` is time.
    pub x: Option<Quantity>,
    /// The y values.
    pub y: Quantity,
    /// Palette index.
    pub color: usize,
    /// Dashed (references) or solid.
    pub dashed: bool,
    /// The controllers that have this quantity (empty: every one), e.g. the
    /// identified Jacobian only `rbf-pid`, which has an identifier: another
    /// controller's column holds zeros, not an estimate.
    pub only_for: &'static [&'static str],
}

/// One panel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PanelSpec {
    /// Caption.
    pub title: &'static str,
    /// x-axis label (time panels: "time (s)").
    pub x_label: &'static str,
    /// y-axis label with unit.
    pub y_label: &'static str,
    /// The series.
    pub series: &'static [SeriesSpec],
    /// Same scale on both axes (contours).
    pub equal_aspect: bool,
    /// An error-magnified contour: the second series (the actual path) is
    /// drawn as the first (the commanded one) plus its difference from it
    /// times [`crate::figures::error_magnification`].
    pub magnify_error: bool,
}

/// One figure.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FigureSpec {
    /// File stem, e.g. `run-response`.
    pub name: &'static str,
    /// What it shows (the title follows the run's name).
    pub title: &'static str,
    /// The panels.
    pub panels: &'static [PanelSpec],
    /// The first panel (a contour) on the left.
    pub contour_left: bool,
}

/// A system's standard figures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StandardPanels {
    /// The registry name of the system (`meta.system`).
    pub system: &'static str,
    /// Its figures.
    pub figures: &'static [FigureSpec],
}

const TIME: &str = "time (s)";

const fn s(label: &'static str, y: Quantity, color: usize, dashed: bool) -> SeriesSpec {
    SeriesSpec { label, x: None, y, color, dashed, only_for: &[] }
}

const fn col(c: &'static str) -> Quantity {
    Quantity::Column(c, 1.0)
}

const fn p(title: &'static str, y_label: &'static str, series: &'static [SeriesSpec]) -> PanelSpec {
    PanelSpec { title, x_label: TIME, y_label, series, equal_aspect: false, magnify_error: false }
}

/// The standard panels of every registered system.
pub static STANDARD_PANELS: &[StandardPanels] = &[
    StandardPanels {
        system: "maglev",
        figures: &[
            FigureSpec {
                name: "run-response",
                title: "gap, error and coil current",
                contour_left: false,
                panels: &[
                    p(
                        "(a) gap and reference",
                        "gap Y (mm)",
                        &[s("reference r", col("ref_gap_mm"), 0, true), s("gap Y", col("gap_mm"), 1, false)],
                    ),
                    p("(b) error", "r − Y (mm)", &[s("r − Y", Quantity::Difference("ref_gap_mm", "gap_mm"), 2, false)]),
                    p("(c) coil current", "current I (A)", &[s("coil current", col("current_a"), 3, false)]),
                ],
            },
            FigureSpec {
                name: "run-gains",
                title: "PID gains and Jacobian",
                contour_left: false,
                panels: &[
                    p(
                        "(a) PID gains relative to their start",
                        "K(t) / K(0)",
                        &[
                            s("k_p", Quantity::Relative("kp"), 1, false),
                            s("k_i", Quantity::Relative("ki"), 2, false),
                            s("k_d", Quantity::Relative("kd"), 3, false),
                        ],
                    ),
                    p(
                        "(b) the plant's true one-step sensitivity and, with an identifier (rbf-pid), its Jacobian J",
                        "∂ỹ/∂ũ (mm/V)",
                        &[
                            SeriesSpec { only_for: &["rbf-pid"], ..s("J (identified)", col("jacobian"), 4, false) },
                            s("true sensitivity", col("sensitivity_true_mm_per_v"), 0, true),
                        ],
                    ),
                ],
            },
        ],
    },
    StandardPanels {
        system: "xy-table",
        figures: &[
            FigureSpec {
                name: "run-contour",
                title: "contour and tracking errors",
                contour_left: true,
                panels: &[
                    PanelSpec {
                        title: "commanded and actual contour",
                        x_label: "x (mm)",
                        y_label: "y (mm)",
                        series: &[
                            SeriesSpec {
                                label: "commanded",
                                x: Some(Quantity::Column("x_ref_um", 1e-3)),
                                y: Quantity::Column("y_ref_um", 1e-3),
                                color: 0,
                                dashed: true,
                                only_for: &[],
                            },
                            SeriesSpec {
                                label: "actual",
                                x: Some(Quantity::Column("x_um", 1e-3)),
                                y: Quantity::Column("y_um", 1e-3),
                                color: 2,
                                dashed: false,
                                only_for: &[],
                            },
                        ],
                        equal_aspect: true,
                        magnify_error: true,
                    },
                    p(
                        "x-axis tracking error",
                        "T_x = x_ref − x (µm)",
                        &[s("T_x", Quantity::Difference("x_ref_um", "x_um"), 1, false)],
                    ),
                    p(
                        "y-axis tracking error",
                        "T_y = y_ref − y (µm)",
                        &[s("T_y", Quantity::Difference("y_ref_um", "y_um"), 2, false)],
                    ),
                ],
            },
            FigureSpec {
                name: "run-signals",
                title: "commands, sliding surfaces and bound estimates",
                contour_left: false,
                panels: &[
                    p(
                        "(a) current commands",
                        "U (A)",
                        &[s("U_x", col("x_u_a"), 1, false), s("U_y", col("y_u_a"), 2, false)],
                    ),
                    p(
                        "(b) sliding surfaces",
                        "S (rad/s)",
                        &[s("S_x", col("x_s_rad_s"), 1, false), s("S_y", col("y_s_rad_s"), 2, false)],
                    ),
                    p(
                        "(c) bound estimates",
                        "Ĥ (A)",
                        &[s("Ĥ_x", col("x_h_hat_a"), 1, false), s("Ĥ_y", col("y_h_hat_a"), 2, false)],
                    ),
                ],
            },
        ],
    },
];

/// The standard panels of the system registered as `system`.
pub fn standard_panels(system: &str) -> Option<&'static StandardPanels> {
    STANDARD_PANELS.iter().find(|p| p.system == system)
}

/// The samples of the column whose `trace.csv` header is `header`.
pub fn column<'a>(trace: &'a Trace, header: &str) -> Option<&'a [f64]> {
    trace.signals.iter().find(|s| s.header() == header).map(|s| s.data.as_slice())
}

/// The standard figures of `trace`, a run of a `system` scenario with
/// `controller`; `head` (e.g. "maglev-positioning with pid, seed 1") starts
/// every title. Empty for a system without standard panels.
pub fn run_figures(system: &str, controller: &str, trace: &Trace, head: &str) -> Vec<Figure> {
    let Some(std) = standard_panels(system) else { return Vec::new() };
    let time = trace.time();
    let mut figs = Vec::new();
    for f in std.figures {
        let mut panels = Vec::new();
        for ps in f.panels {
            let series: Vec<Series> = ps
                .series
                .iter()
                .filter(|ss| ss.only_for.is_empty() || ss.only_for.contains(&controller))
                .filter_map(|ss| {
                    let y = ss.y.values(trace)?;
                    let x = match ss.x {
                        Some(q) => q.values(trace)?,
                        None => time.to_vec(),
                    };
                    let style = if ss.dashed { Style::Dashed } else { Style::Line };
                    Some(Series { label: ss.label.into(), x, y, color: ss.color, style })
                })
                .collect();
            let mut series = series;
            let mut title = ps.title.to_string();
            if let (true, [r, a]) = (ps.magnify_error, series.as_mut_slice()) {
                let m = crate::figures::error_magnification(&r.x, &r.y, &a.x, &a.y);
                (a.x, a.y) = crate::figures::magnify(&r.x, &r.y, &a.x, &a.y, m);
                let times = format!("error × {}", crate::figures::tick(m));
                a.label = format!("{}, {times}", a.label);
                title = format!("{title}, {times}");
                // The commanded path drawn last, on top of the magnified one.
                series.swap(0, 1);
            }
            if !series.is_empty() {
                panels.push(Panel {
                    title,
                    x_label: ps.x_label.into(),
                    y_label: ps.y_label.into(),
                    series,
                    equal_aspect: ps.equal_aspect,
                });
            }
        }
        if !panels.is_empty() {
            // The left contour layout needs its contour panel first.
            let contour_left = f.contour_left && panels.first().is_some_and(|p| p.equal_aspect);
            figs.push(Figure { name: f.name.into(), title: format!("{head} — {}", f.title), panels, contour_left });
        }
    }
    figs
}

/// A `trace.csv` read back as a [`Trace`]: each column is a signal named by
/// its header (unit empty), so [`column`] finds it by header. Errors name
/// the line; the first column must be `t_s`.
pub fn trace_from_csv(text: &str) -> Result<Trace, String> {
    trace_from_reader(text.as_bytes(), usize::MAX)
}

/// The most columns [`trace_from_reader`] reads (a run's trace has a few dozen).
pub const MAX_TRACE_COLUMNS: usize = 1024;

/// The most values (rows × columns) [`trace_from_reader`] keeps: 512 MB of
/// numbers (a 2 000 000-sample run of 32 columns).
pub const MAX_TRACE_VALUES: usize = 64 << 20;

/// [`trace_from_csv`] from a reader, line by line (the text is never held
/// whole), refusing more than `max_rows` rows, [`MAX_TRACE_COLUMNS`]
/// columns or [`MAX_TRACE_VALUES`] values.
pub fn trace_from_reader(reader: impl std::io::BufRead, max_rows: usize) -> Result<Trace, String> {
    let mut lines = reader.lines();
    let first = lines.next().ok_or("empty trace.csv")?.map_err(|e| format!("trace.csv: {e}"))?;
    let header: Vec<&str> = first.split(',').map(str::trim).collect();
    if header.first() != Some(&"t_s") {
        return Err(format!("trace.csv: the first column is `{}`, not `t_s`", header.first().unwrap_or(&"")));
    }
    if header.len() > MAX_TRACE_COLUMNS {
        return Err(format!("trace.csv has {} columns, more than {MAX_TRACE_COLUMNS}", header.len()));
    }
    let max_rows = max_rows.min(MAX_TRACE_VALUES / header.len());
    let mut signals: Vec<Signal> = header
        .iter()
        .enumerate()
        .map(|(i, h)| Signal {
            name: if i == 0 { "t".into() } else { (*h).into() },
            unit: if i == 0 { "s".into() } else { String::new() },
            data: Vec::new(),
        })
        .collect();
    let mut rows = 0usize;
    for (n, l) in lines.enumerate() {
        let l = l.map_err(|e| format!("trace.csv line {}: {e}", n + 2))?;
        if l.trim().is_empty() {
            continue;
        }
        rows += 1;
        if rows > max_rows {
            return Err(format!("trace.csv has more than {max_rows} rows of {} columns to plot", header.len()));
        }
        let mut count = 0;
        for (i, v) in l.split(',').enumerate() {
            let s = signals.get_mut(i).ok_or_else(|| format!("trace.csv line {}: more values than columns", n + 2))?;
            s.data.push(v.trim().parse().map_err(|_| format!("trace.csv line {}: `{v}` is not a number", n + 2))?);
            count += 1;
        }
        if count != signals.len() {
            return Err(format!("trace.csv line {}: {count} values for {} columns", n + 2, signals.len()));
        }
    }
    Ok(Trace { signals, status: neuroctl_sim::Status::Ok })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_system_has_standard_panels_drawn_from_its_own_columns() {
        for sys in neuroctl_systems::REGISTRY.systems() {
            let std = standard_panels(sys.name).unwrap_or_else(|| panic!("{} has no standard panels", sys.name));
            // A short run of one of the system's experiments has every column a panel names.
            // (The shortest `--quick` experiment.)
            let (scenario, controllers, s) = sys
                .experiments
                .iter()
                .map(|(name, c)| {
                    let quick: Vec<(String, String)> =
                        (sys.quick_overrides)(name).iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
                    (*name, *c, neuroctl_systems::load(name, &quick).unwrap())
                })
                .min_by(|a, b| a.2.sim().duration_s.total_cmp(&b.2.sim().duration_s))
                .unwrap();
            let (_, trace) = neuroctl_sim::run(&s, Some(controllers[0])).unwrap();
            for f in std.figures {
                for p in f.panels {
                    for ss in p.series {
                        for c in ss.y.columns().into_iter().chain(ss.x.map(|q| q.columns()).unwrap_or_default()) {
                            assert!(column(&trace, c).is_some(), "{}: {} names `{c}`, not a column", sys.name, f.name);
                        }
                    }
                }
            }
            let figs = run_figures(sys.name, controllers[0], &trace, scenario);
            assert_eq!(figs.len(), std.figures.len(), "{}", sys.name);
            // Through trace.csv and back: the same figures.
            let mut csv = Vec::new();
            trace.write_csv(&mut csv).unwrap();
            let back = trace_from_csv(std::str::from_utf8(&csv).unwrap()).unwrap();
            let again = run_figures(sys.name, controllers[0], &back, scenario);
            for (a, b) in figs.iter().zip(&again) {
                assert_eq!(a.panels.len(), b.panels.len());
                for (pa, pb) in a.panels.iter().zip(&b.panels) {
                    for (sa, sb) in pa.series.iter().zip(&pb.series) {
                        assert_eq!((&sa.x, &sa.y), (&sb.x, &sb.y), "{} {}", a.name, sa.label);
                    }
                }
            }
        }
        assert!(run_figures("no-such-system", "pid", &Trace::new(&[]), "x").is_empty());
    }

    #[test]
    fn only_a_controller_with_an_identifier_plots_an_identified_jacobian() {
        let mut t =
            Trace::new(&[("kp", ""), ("ki", ""), ("kd", ""), ("jacobian", ""), ("sensitivity_true", "mm_per_v")]);
        t.push(0.0, &[1.0, 1.0, 1.0, 0.0, 1e-3]);
        t.push(0.001, &[1.0, 1.0, 1.0, 0.0, 1e-3]);
        let labels = |controller: &str| -> Vec<String> {
            let figs = run_figures("maglev", controller, &t, "x");
            let gains = figs.iter().find(|f| f.name == "run-gains").unwrap();
            gains.panels[1].series.iter().map(|s| s.label.clone()).collect()
        };
        assert_eq!(labels("pid"), ["true sensitivity"]);
        assert_eq!(labels("rbf-pid"), ["J (identified)", "true sensitivity"]);
    }

    #[test]
    fn missing_columns_drop_their_series_and_bad_csv_names_the_line() {
        let mut t = Trace::new(&[("ref_gap", "mm"), ("gap", "mm")]);
        t.push(0.0, &[7.0, 7.5]);
        t.push(0.001, &[7.0, 7.2]);
        let figs = run_figures("maglev", "rbf-pid", &t, "partial");
        assert_eq!(figs.len(), 1);
        assert_eq!(figs[0].panels.len(), 2, "gap and error, no current");
        assert!(trace_from_csv("t_s,a\n0,1\n0.1,x\n").unwrap_err().contains("line 3"));
        assert!(trace_from_csv("t_s,a\n0,1,2\n").unwrap_err().contains("line 2"));
        assert!(trace_from_csv("a,b\n").is_err());
    }
}
