//! `neuroctl identify SYSTEM --data FILE.csv --columns MAP --out DIR`: fit
//! a model of a rig to its recording (crates/identify,
//! docs/identification.md) and write DIR/identify.json, the figure
//! DIR/identify.{svg,png} (measured vs model on the validation data,
//! residual autocorrelation with its 99 % band) and, for the grey-box
//! models, DIR/identified.toml: the base scenario with the fitted plant, a
//! scenario `show`, `run` and `design` accept. The options, the fit and the
//! identified scenario are `neuroctl_systems::identify`, which the Python
//! package calls too; this file writes the files, the figure and the summary.

use std::path::{Path, PathBuf};

use anyhow::{anyhow, Context};
use neuroctl_identify::fit::sig;
use neuroctl_identify::identify::Identification;
use neuroctl_sim::io::write_atomic;
use neuroctl_systems::identify::{self as ident, Request};

use crate::{bad_input, internal, Failure};

/// The arguments of `neuroctl identify`.
pub struct IdentifyArgs {
    pub system: String,
    pub data: PathBuf,
    pub columns: String,
    pub out: PathBuf,
    pub base: Option<String>,
    pub set: Vec<String>,
    pub model: String,
    pub fit: Option<String>,
    pub criterion: String,
    pub validate_fraction: f64,
    pub dt_s: Option<f64>,
    pub window: Option<String>,
    pub detrend: Option<String>,
    pub units: Option<String>,
    pub drive: Option<String>,
    pub axis: String,
}

pub fn run(a: IdentifyArgs) -> Result<u8, Failure> {
    let request = Request {
        system: a.system,
        data: a.data,
        columns: a.columns,
        base: a.base,
        set: crate::parse_overrides(&a.set)?,
        model: a.model,
        fit: a.fit.as_deref().map(ident::parse_fit),
        criterion: a.criterion,
        validate_fraction: a.validate_fraction,
        dt_s: a.dt_s,
        window: a.window,
        detrend: a.detrend,
        units: a.units,
        drive: a.drive,
        axis: a.axis,
        version: crate::VERSION.into(),
    };
    let done = ident::identify(&request).map_err(|e| match e {
        ident::Error::BadInput(m) => bad_input(anyhow!(m)),
        ident::Error::Internal(m) => internal(anyhow!(m)),
    })?;
    let id = &done.id;
    std::fs::create_dir_all(&a.out).with_context(|| format!("cannot create {}", a.out.display())).map_err(internal)?;
    let json = serde_json::to_string_pretty(id).map_err(internal)?;
    write_atomic(&a.out.join("identify.json"), |w| w.write_all(json.as_bytes()))
        .with_context(|| format!("cannot write {}", a.out.join("identify.json").display()))
        .map_err(internal)?;
    if let Some(text) = &done.scenario {
        write_atomic(&a.out.join("identified.toml"), |w| w.write_all(text.as_bytes()))
            .with_context(|| format!("cannot write {}", a.out.join("identified.toml").display()))
            .map_err(internal)?;
    }
    figure(id, &a.out)?;
    summary(id, &a.out);
    Ok(0)
}

/// DIR/identify.{svg,png}: measured vs model on the validation data (one
/// panel per output) and the residual autocorrelation with its 99 % band.
fn figure(id: &Identification, dir: &Path) -> Result<(), Failure> {
    use neuroctl_report::figures::{decimate, write_figure, Figure, Panel, Series, Style};
    let mut panels = Vec::new();
    let t = &id.traces.time_s;
    for (o, fit) in id.traces.outputs.iter().zip(&id.outputs) {
        let (scale, unit) = display_unit(&o.unit);
        let y: Vec<f64> = o.measured.iter().map(|v| v * scale).collect();
        let yh: Vec<f64> = o.model.iter().map(|v| v * scale).collect();
        let pts = |v: &[f64]| decimate(t, v, 1200);
        let (mx, my): (Vec<f64>, Vec<f64>) = pts(&y).into_iter().unzip();
        let (hx, hy): (Vec<f64>, Vec<f64>) = pts(&yh).into_iter().unzip();
        panels.push(Panel {
            title: format!(
                "{}: measured and model ({}), validation fit {:.1} %",
                o.column, fit.compared_by, fit.fit_percent
            ),
            x_label: "time (s)".into(),
            y_label: format!("{} ({unit})", o.column),
            series: vec![
                Series { label: "measured".into(), x: mx, y: my, color: 0, style: Style::Line },
                Series { label: "model".into(), x: hx, y: hy, color: 2, style: Style::Dashed },
            ],
            equal_aspect: false,
        });
    }
    let mut series = Vec::new();
    for (j, o) in id.outputs.iter().enumerate() {
        let w = &o.whiteness;
        let lags: Vec<f64> = w.lags.iter().map(|l| *l as f64).collect();
        series.push(Series {
            label: format!("r_ε(τ) {}", o.column),
            x: lags.clone(),
            y: w.values.clone(),
            color: 1 + j,
            style: Style::Points,
        });
        if j == 0 {
            let ends = vec![0.0, *lags.last().unwrap_or(&1.0)];
            series.push(Series {
                label: "99 % band".into(),
                x: ends.clone(),
                y: vec![w.band; 2],
                color: 0,
                style: Style::Dashed,
            });
            series.push(Series { label: String::new(), x: ends, y: vec![-w.band; 2], color: 0, style: Style::Dashed });
        }
    }
    panels.push(Panel {
        title: "residual autocorrelation (validation data)".into(),
        x_label: "lag τ (samples)".into(),
        y_label: "r_ε(τ)".into(),
        series,
        equal_aspect: false,
    });
    let fig = Figure {
        name: "identify".into(),
        title: format!("neuroctl identify — {} ({})", id.structure, id.criterion.name()),
        panels,
        contour_left: false,
    };
    write_figure(dir, &fig, &[]).map_err(|e| internal(anyhow!(e)))
}

fn display_unit(si: &str) -> (f64, &str) {
    match si {
        "m" => (1e3, "mm"),
        "rad" => (1.0, "rad"),
        "A" => (1.0, "A"),
        "V" => (1.0, "V"),
        "m/s" => (1e3, "mm/s"),
        other => (1.0, other),
    }
}

fn summary(id: &Identification, dir: &Path) {
    say!(
        "{} ({}, {}): {} estimation + {} validation samples",
        id.structure,
        id.criterion.name(),
        id.predictor,
        id.estimation_samples,
        id.validation_samples
    );
    say!("{:<24} {:>14} {:>14} {:>30}  identifiable", "parameter", "estimate", "± 95 %", "95 % interval");
    for e in &id.parameters {
        say!(
            "{:<24} {:>14} {:>14} {:>30}  {}",
            e.name,
            sig(e.value),
            sig(1.959964 * e.std_error),
            format!("{} … {}", sig(e.ci95[0]), sig(e.ci95[1])),
            if e.identifiable { "yes" } else { "NO" }
        );
    }
    for o in &id.outputs {
        say!(
            "{}: fit {:.1} % on the validation data ({}); residuals white: {}; uncorrelated with past input: {}",
            o.column,
            o.fit_percent,
            o.compared_by,
            if o.whiteness.pass { "yes" } else { "no" },
            if o.cross_correlation.pass { "yes" } else { "no" }
        );
    }
    for w in &id.warnings {
        say!("warning: {w}");
    }
    for n in &id.notes {
        say!("note: {n}");
    }
    say!("wrote {}", dir.display());
}
