//! `neuroctl plot DIR` and `neuroctl run … --plot`: the standard figures of
//! a run (`DIR/result.json` + `DIR/trace.csv`, chosen through the system
//! registry: crates/report/src/run_figures.rs) or of a sweep
//! (`DIR/sweep.json`, crates/report/src/sweep.rs), as SVG and PNG in
//! `DIR/figures/`.

use std::path::Path;

use anyhow::{anyhow, Context};
use neuroctl_report::figures::{write_figure, Figure};
use neuroctl_sim::sweep::SweepOutput;
use neuroctl_sim::Trace;

use crate::{bad_input, internal, Failure};

/// Writes `figs` into `DIR/figures/`; returns their names.
fn write_all(dir: &Path, figs: &[Figure]) -> anyhow::Result<Vec<String>> {
    let figures = dir.join("figures");
    std::fs::create_dir_all(&figures).with_context(|| format!("cannot create {}", figures.display()))?;
    for f in figs {
        write_figure(&figures, f, &[]).map_err(|e| anyhow!(e))?;
    }
    Ok(figs.iter().map(|f| f.name.clone()).collect())
}

/// The standard figures of a run of a `system` scenario into `DIR/figures/`.
pub fn write_run_figures(
    dir: &Path,
    system: &str,
    scenario: &str,
    controller: &str,
    seed: u64,
    faulted: bool,
    trace: &Trace,
) -> anyhow::Result<Vec<String>> {
    let head = format!("{scenario} with {controller}, seed {seed}{}", if faulted { " (faulted)" } else { "" });
    let figs = neuroctl_report::run_figures::run_figures(system, controller, trace, &head);
    if figs.is_empty() {
        return Err(anyhow!("no standard figures for the {system} system from this trace's columns"));
    }
    write_all(dir, &figs)
}

/// The largest `trace.csv` `plot` reads: 1 GiB (a run's trace has at most
/// [`neuroctl_sim::scenario::MAX_SAMPLES_PER_RUN`] rows, a few hundred
/// bytes each).
pub const MAX_TRACE_BYTES: u64 = 1 << 30;

/// The trace at `path`, refused before reading when larger than
/// [`MAX_TRACE_BYTES`], then read line by line (never whole) with at most
/// [`neuroctl_sim::scenario::MAX_SAMPLES_PER_RUN`] rows.
fn read_trace(path: &Path) -> Result<Trace, Failure> {
    use std::io::Read;
    let shown = path.display();
    let file = std::fs::File::open(path).map_err(|e| bad_input(anyhow!("cannot read {shown}: {e}")))?;
    let len = file.metadata().map_err(|e| bad_input(anyhow!("cannot read {shown}: {e}")))?.len();
    let too_large = |size: String| {
        bad_input(anyhow!(
            "{shown}{size} is larger than the {} limit of a trace to plot (a run's trace has at most {} samples)",
            neuroctl_sim::byte_size(MAX_TRACE_BYTES),
            neuroctl_sim::scenario::MAX_SAMPLES_PER_RUN
        ))
    };
    if len > MAX_TRACE_BYTES {
        return Err(too_large(format!(" ({})", neuroctl_sim::byte_size(len))));
    }
    let mut reader = std::io::BufReader::new(file.take(MAX_TRACE_BYTES + 1));
    let trace =
        neuroctl_report::run_figures::trace_from_reader(&mut reader, neuroctl_sim::scenario::MAX_SAMPLES_PER_RUN)
            .map_err(|e| bad_input(anyhow!("{shown}: {e}")))?;
    if reader.into_inner().limit() == 0 {
        return Err(too_large(String::new()));
    }
    Ok(trace)
}

pub fn run(dir: &Path) -> Result<u8, Failure> {
    let (sweep, result, trace) = (dir.join("sweep.json"), dir.join("result.json"), dir.join("trace.csv"));
    let names = if sweep.is_file() {
        let out: SweepOutput = serde_json::from_str(&crate::read_json_text(&sweep)?)
            .with_context(|| format!("{}: not a sweep.json", sweep.display()))
            .map_err(bad_input)?;
        write_all(dir, &neuroctl_report::sweep::figures(&out)).map_err(internal)?
    } else if result.is_file() && trace.is_file() {
        let r: serde_json::Value = serde_json::from_str(&crate::read_json_text(&result)?)
            .with_context(|| format!("{}: not JSON", result.display()))
            .map_err(bad_input)?;
        let field = |k: &str| {
            r.get(k).and_then(|v| v.as_str()).map(str::to_string).ok_or_else(|| {
                bad_input(anyhow!("{}: no `{k}` (not a result.json of `neuroctl run`)", result.display()))
            })
        };
        let (scenario, controller) = (field("scenario")?, field("controller")?);
        let system = neuroctl_systems::REGISTRY.system_of_controller(&controller).ok_or_else(|| {
            bad_input(anyhow!("{}: controller `{controller}` belongs to no registered system", result.display()))
        })?;
        let t = read_trace(&trace)?;
        let seed = r.get("seed").and_then(|v| v.as_u64()).unwrap_or_default();
        let faulted = r.get("status").and_then(|v| v.as_str()) == Some("fault");
        write_run_figures(dir, system.name, &scenario, &controller, seed, faulted, &t).map_err(internal)?
    } else {
        return Err(bad_input(anyhow!(
            "{} holds neither result.json and trace.csv (a `neuroctl run` folder) nor sweep.json (a sweep folder)",
            dir.display()
        )));
    };
    say!("wrote {} figures to {}/figures/ (SVG and PNG): {}", names.len(), dir.display(), names.join(", "));
    Ok(0)
}
