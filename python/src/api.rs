//! The module-level functions: what `neuroctl list`, `show`, `run` and
//! `sweep` do, returning Python objects instead of writing files. Every
//! value comes from the Rust crates (metrics as their JSON, trace columns as
//! the trace names them), so the binding does not change when a scenario
//! key, a metric or a column does.

use std::collections::BTreeMap;

use neuroctl_sim::sweep::{self as sw, SampleResult, SweepOutput, SweepSpec};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rayon::prelude::*;

use crate::convert::{array, json_to_py, overrides};
use crate::errors::{nogil, Error};

/// Loads a built-in scenario or a TOML file with overrides and a seed.
pub fn load(scenario: &str, set: &[(String, String)], seed: Option<u64>) -> Result<neuroctl_sim::Scenario, Error> {
    let mut s = neuroctl_systems::load(scenario, set)?;
    if let Some(seed) = seed {
        s.set_seed(seed);
    }
    Ok(s)
}

/// The names of the built-in scenarios.
#[pyfunction]
pub fn scenarios() -> Vec<String> {
    neuroctl_systems::REGISTRY.builtins().map(|(n, _)| n.to_string()).collect()
}

/// The registered systems: name → {title, paper, controllers, experiments}.
#[pyfunction]
pub fn systems(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let out = PyDict::new(py);
    for s in neuroctl_systems::REGISTRY.systems() {
        let d = PyDict::new(py);
        d.set_item("title", s.title)?;
        d.set_item("paper", s.paper)?;
        let c = PyDict::new(py);
        for info in s.controllers {
            c.set_item(info.name, info.summary)?;
        }
        d.set_item("controllers", c)?;
        let e = PyList::empty(py);
        for (name, ctrls) in s.experiments {
            e.append((name.to_string(), ctrls.iter().map(|c| c.to_string()).collect::<Vec<_>>()))?;
        }
        d.set_item("experiments", e)?;
        out.set_item(s.name, d)?;
    }
    Ok(out)
}

/// Controller name → one-line summary, of one system or of all.
#[pyfunction]
#[pyo3(signature = (system=None))]
pub fn controllers(py: Python<'_>, system: Option<String>) -> PyResult<Bound<'_, PyDict>> {
    let chosen: Vec<_> = match &system {
        None => neuroctl_systems::REGISTRY.systems().to_vec(),
        Some(name) => vec![neuroctl_systems::REGISTRY.find(name).ok_or_else(|| {
            Error::Value(format!("unknown system `{name}`; known: {}", neuroctl_systems::REGISTRY.names().join(", ")))
        })?],
    };
    let out = PyDict::new(py);
    for s in chosen {
        for c in s.controllers {
            out.set_item(c.name, c.summary)?;
        }
    }
    Ok(out)
}

/// The resolved scenario as TOML (`neuroctl show`).
#[pyfunction]
#[pyo3(signature = (scenario, set=None))]
pub fn show(py: Python<'_>, scenario: String, set: Option<&Bound<'_, PyAny>>) -> PyResult<String> {
    let ov = overrides(set)?;
    Ok(nogil(py, move || Ok(load(&scenario, &ov, None)?.to_toml()))?)
}

/// What a scenario is: `[meta]`, the `[sim]` loop settings, the number of
/// samples and its system's controllers.
#[pyfunction]
#[pyo3(signature = (scenario, set=None))]
pub fn describe<'py>(
    py: Python<'py>,
    scenario: String,
    set: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let ov = overrides(set)?;
    let s = nogil(py, move || load(&scenario, &ov, None))?;
    let (meta, sim, system) = (s.meta(), s.sim(), s.system());
    let out = PyDict::new(py);
    out.set_item("name", &meta.name)?;
    out.set_item("title", &meta.title)?;
    out.set_item("paper", &meta.paper)?;
    out.set_item("reproduces", &meta.reproduces)?;
    out.set_item("system", system.name)?;
    out.set_item("controller", &meta.controller)?;
    let d = PyDict::new(py);
    d.set_item("dt_s", sim.dt_s)?;
    d.set_item("n_sub", sim.n_sub)?;
    d.set_item("duration_s", sim.duration_s)?;
    d.set_item("seed", sim.seed)?;
    d.set_item("computation_delay_s", sim.computation_delay_s)?;
    out.set_item("sim", d)?;
    let c = PyDict::new(py);
    for info in system.controllers {
        c.set_item(info.name, info.summary)?;
    }
    out.set_item("controllers", c)?;
    Ok(out)
}

/// One run (`neuroctl run`): a dict with the `result.json` keys, the trace
/// as `{column: numpy array}` and the columns as `(header, name, unit)`.
#[pyfunction]
#[pyo3(signature = (scenario, controller=None, seed=None, set=None))]
pub fn run<'py>(
    py: Python<'py>,
    scenario: String,
    controller: Option<String>,
    seed: Option<&Bound<'py, PyAny>>,
    set: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let (ov, seed) = (overrides(set)?, crate::convert::seed(seed)?);
    let (result, trace) = nogil(py, move || {
        let s = load(&scenario, &ov, seed)?;
        Ok(neuroctl_sim::run(&s, controller.as_deref())?)
    })?;
    let out = PyDict::new(py);
    out.set_item("scenario", &result.scenario)?;
    out.set_item("controller", &result.controller)?;
    out.set_item("seed", result.seed)?;
    out.set_item("status", result.status)?;
    out.set_item("fault", &result.fault)?;
    out.set_item("metrics", json_to_py(py, &result.metrics)?)?;
    let columns = PyList::empty(py);
    let signals = PyDict::new(py);
    for s in &trace.signals {
        columns.append((s.header(), &s.name, &s.unit))?;
        signals.set_item(s.header(), array(py, &s.data)?)?;
    }
    out.set_item("trace", signals)?;
    out.set_item("columns", columns)?;
    Ok(out)
}

/// A sweep (`neuroctl sweep`), run on `jobs` threads (all cores by
/// default) with the GIL released. Returns `(document, table)`: the
/// `sweep.json` document as Python objects, and the `sweep.csv` table as
/// `{column: list}`.
#[pyfunction]
#[pyo3(signature = (scenario, controller, vary, samples, grid, set, seed, jobs))]
#[allow(clippy::too_many_arguments)]
pub fn sweep<'py>(
    py: Python<'py>,
    scenario: String,
    controller: Option<String>,
    vary: Vec<String>,
    samples: usize,
    grid: bool,
    set: Option<&Bound<'py, PyAny>>,
    seed: u64,
    jobs: Option<usize>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>)> {
    let set = overrides(set)?;
    let output = nogil(py, move || {
        let vary = vary.iter().map(|v| sw::parse_vary(v)).collect::<Result<Vec<_>, _>>()?;
        let base = neuroctl_systems::load(&scenario, &set)?;
        let controller = controller.unwrap_or_else(|| base.meta().controller.clone());
        if jobs == Some(0) {
            return Err(Error::Value("jobs must be at least 1".into()));
        }
        let spec = SweepSpec { scenario, controller, set, vary, samples, grid, seed };
        let plan = sw::plan(&spec, &neuroctl_systems::REGISTRY)?;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(jobs.unwrap_or(0))
            .build()
            .map_err(|e| Error::Internal(e.to_string()))?;
        let template = sw::template(&spec, &neuroctl_systems::REGISTRY);
        let results: Vec<SampleResult> =
            pool.install(|| plan.par_iter().map(|p| sw::run_sample(&spec, &template, p)).collect());
        Ok(SweepOutput::new(&spec, results, None))
    })?;
    let doc = serde_json::to_value(&output).map_err(|e| Error::Internal(e.to_string()))?;
    Ok((json_to_py(py, &doc)?, table(py, &output)?))
}

/// The `sweep.csv` table as columns: index, the varied keys, status,
/// failure (what the sample lost, empty when nothing), and every summarized
/// metric (NaN where a sample has none).
fn table<'py>(py: Python<'py>, output: &SweepOutput) -> PyResult<Bound<'py, PyDict>> {
    let mut keys: Vec<String> = output.samples.iter().flat_map(|s| s.params.keys().cloned()).collect();
    keys.sort();
    keys.dedup();
    let metrics: Vec<String> = output.summary.metrics.keys().cloned().collect();
    let out = PyDict::new(py);
    out.set_item("index", output.samples.iter().map(|s| s.index).collect::<Vec<_>>())?;
    for k in &keys {
        out.set_item(
            k,
            output.samples.iter().map(|s| s.params.get(k).copied().unwrap_or(f64::NAN)).collect::<Vec<_>>(),
        )?;
    }
    out.set_item("status", output.samples.iter().map(|s| s.status.clone()).collect::<Vec<_>>())?;
    out.set_item("failure", output.samples.iter().map(sw::failure_text).collect::<Vec<_>>())?;
    let flat: Vec<BTreeMap<String, Option<f64>>> =
        output.samples.iter().map(|s| sw::flatten(&s.metrics).into_iter().collect()).collect();
    for m in &metrics {
        let col: Vec<f64> = flat.iter().map(|f| f.get(m).copied().flatten().unwrap_or(f64::NAN)).collect();
        out.set_item(m, array(py, &col)?)?;
    }
    Ok(out)
}

/// Gap (mm) from the sensor voltage: paper B's calibration polynomial, eq. (42).
#[pyfunction]
pub fn gap_mm_from_volts(v: f64) -> f64 {
    neuroctl_core::plants::maglev::sensor::gap_mm_from_volts(v)
}

/// Sensor voltage (V) for a gap (mm): eq. (42) inverted (gaps clamped to 0–8 mm).
#[pyfunction]
pub fn volts_from_gap_mm(gap_mm: f64) -> f64 {
    neuroctl_core::plants::maglev::sensor::volts_from_gap_mm(gap_mm)
}
