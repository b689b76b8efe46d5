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

fn read(path: &Path) -> Result<String, Failure> {
    std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display())).map_err(bad_input)
}

pub fn run(dir: &Path) -> Result<u8, Failure> {
    let (sweep, result, trace) = (dir.join("sweep.json"), dir.join("result.json"), dir.join("trace.csv"));
    let names = if sweep.is_file() {
        let out: SweepOutput = serde_json::from_str(&read(&sweep)?)
            .with_context(|| format!("{}: not a sweep.json", sweep.display()))
            .map_err(bad_input)?;
        write_all(dir, &neuroctl_report::sweep::figures(&out)).map_err(internal)?
    } else if result.is_file() && trace.is_file() {
        let r: serde_json::Value = serde_json::from_str(&read(&result)?)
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
        let t = neuroctl_report::run_figures::trace_from_csv(&read(&trace)?)
            .map_err(|e| bad_input(anyhow!("{}: {e}", trace.display())))?;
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
