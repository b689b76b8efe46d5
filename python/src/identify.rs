//! `identify` and `design`: what `neuroctl identify` and `neuroctl design
//! --json` do. The options are checked, the data read and the model fitted
//! by `neuroctl_systems::identify` — the CLI's own code — so the messages
//! and the numbers are the CLI's.

use std::path::PathBuf;

use neuroctl_sim::io::write_atomic;
use neuroctl_systems::identify::{self as ident, Request};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert::{array, json_to_py, overrides};
use crate::errors::{nogil, Error};

impl From<ident::Error> for Error {
    fn from(e: ident::Error) -> Self {
        match e {
            ident::Error::BadInput(m) => Error::Value(m),
            ident::Error::Internal(m) => Error::Internal(m),
        }
    }
}

fn write(path: &std::path::Path, text: &str) -> Result<(), Error> {
    write_atomic(path, |w| w.write_all(text.as_bytes()))
        .map_err(|e| Error::Value(format!("cannot write {}: {e}", path.display())))
}

/// An identification (`neuroctl identify`). Returns a dict: `doc` (the
/// `identify.json` document), `scenario` (identified.toml's text, or None
/// for a black-box model), `files` (the paths written into `out`, if
/// given), `traces` (the validation data: `t_s` and per output `measured`,
/// `model` in SI units), `base`, `system`.
#[pyfunction]
#[pyo3(signature = (system, data, columns, out, base, set, model, fit, criterion, validate_fraction, dt_s, window, detrend, units, drive, axis))]
#[allow(clippy::too_many_arguments)]
pub fn identify<'py>(
    py: Python<'py>,
    system: String,
    data: PathBuf,
    columns: String,
    out: Option<PathBuf>,
    base: Option<String>,
    set: Option<&Bound<'py, PyAny>>,
    model: String,
    fit: Option<Vec<String>>,
    criterion: String,
    validate_fraction: f64,
    dt_s: Option<f64>,
    window: Option<String>,
    detrend: Option<String>,
    units: Option<String>,
    drive: Option<String>,
    axis: String,
) -> PyResult<Bound<'py, PyDict>> {
    let set = overrides(set)?;
    let request = Request {
        system,
        data,
        columns,
        base,
        set,
        model,
        fit,
        criterion,
        validate_fraction,
        dt_s,
        window,
        detrend,
        units,
        drive,
        axis,
        version: format!("{} (Python)", env!("CARGO_PKG_VERSION")),
    };
    let (done, files) = nogil(py, move || {
        let done = ident::identify(&request)?;
        let mut files: Vec<(String, String)> = Vec::new();
        if let Some(dir) = &out {
            std::fs::create_dir_all(dir).map_err(|e| Error::Value(format!("cannot create {}: {e}", dir.display())))?;
            let json = serde_json::to_string_pretty(&done.id).map_err(|e| Error::Internal(e.to_string()))?;
            let path = dir.join("identify.json");
            write(&path, &json)?;
            files.push(("json".into(), path.display().to_string()));
            if let Some(text) = &done.scenario {
                let path = dir.join("identified.toml");
                write(&path, text)?;
                files.push(("scenario".into(), path.display().to_string()));
            }
        }
        Ok((done, files))
    })?;
    let doc = serde_json::to_value(&done.id).map_err(|e| Error::Internal(e.to_string()))?;
    let result = PyDict::new(py);
    result.set_item("doc", json_to_py(py, &doc)?)?;
    result.set_item("scenario", &done.scenario)?;
    let f = PyDict::new(py);
    for (k, v) in files {
        f.set_item(k, v)?;
    }
    result.set_item("files", f)?;
    let traces = PyDict::new(py);
    traces.set_item("t_s", array(py, &done.id.traces.time_s)?)?;
    let outs = PyList::empty(py);
    for o in &done.id.traces.outputs {
        let d = PyDict::new(py);
        d.set_item("role", &o.role)?;
        d.set_item("column", &o.column)?;
        d.set_item("unit", &o.unit)?;
        d.set_item("measured", array(py, &o.measured)?)?;
        d.set_item("model", array(py, &o.model)?)?;
        outs.append(d)?;
    }
    traces.set_item("outputs", outs)?;
    result.set_item("traces", traces)?;
    result.set_item("base", &done.base)?;
    result.set_item("system", done.system)?;
    Ok(result)
}

/// The sampled-loop analysis of a scenario (`neuroctl design`): the
/// `--json` document as Python objects, or with `report=True` the text the
/// CLI prints.
#[pyfunction]
#[pyo3(signature = (scenario, set=None, report=false))]
pub fn design<'py>(
    py: Python<'py>,
    scenario: String,
    set: Option<&Bound<'py, PyAny>>,
    report: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let ov = overrides(set)?;
    let out = nogil(py, move || {
        let s = neuroctl_systems::load(&scenario, &ov)?;
        let none = || {
            Error::Value(format!("`design` has no analysis for {} scenarios yet; `{scenario}` is one", s.system().name))
        };
        if report {
            Ok(serde_json::Value::String(s.design_report().ok_or_else(none)?))
        } else {
            s.design_json().ok_or_else(none)
        }
    })?;
    json_to_py(py, &out)
}
