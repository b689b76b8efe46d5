//! `neuroctl sweep` and `neuroctl sweep-merge`.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use anyhow::{anyhow, Context};
use neuroctl_sim::io::write_atomic;
use neuroctl_sim::sweep::{self, SampleResult, SweepOutput, SweepSpec};
use rayon::prelude::*;

use crate::{bad_input, internal, Failure};

/// The arguments of `neuroctl sweep`.
pub struct SweepArgs {
    pub scenario: String,
    pub controller: Option<String>,
    pub vary: Vec<String>,
    pub set: Vec<String>,
    pub samples: usize,
    pub grid: bool,
    pub seed: u64,
    pub jobs: Option<usize>,
    pub out: PathBuf,
    pub shard: Option<String>,
}

/// Writes sweep.json, sweep.csv and figures/ for `output` into `dir`.
pub fn write_sweep(dir: &Path, output: &SweepOutput) -> Result<(), Failure> {
    let figs = dir.join("figures");
    std::fs::create_dir_all(&figs).with_context(|| format!("cannot create {}", figs.display())).map_err(internal)?;
    for f in neuroctl_report::sweep::figures(output) {
        let svg = neuroctl_report::figures::render_svg(&f).map_err(|e| internal(anyhow!(e)))?;
        let p = figs.join(format!("{}.svg", f.name));
        write_atomic(&p, |w| w.write_all(svg.as_bytes()))
            .with_context(|| format!("cannot write {}", p.display()))
            .map_err(internal)?;
        neuroctl_report::figures::render_png(&f, &figs.join(format!("{}.png", f.name)))
            .map_err(|e| internal(anyhow!(e)))?;
    }
    let csv = output.to_csv();
    let p = dir.join("sweep.csv");
    write_atomic(&p, |w| w.write_all(csv.as_bytes()))
        .with_context(|| format!("cannot write {}", p.display()))
        .map_err(internal)?;
    let json = serde_json::to_string_pretty(output).map_err(internal)?;
    let p = dir.join("sweep.json");
    write_atomic(&p, |w| {
        w.write_all(json.as_bytes())?;
        w.write_all(b"\n")
    })
    .with_context(|| format!("cannot write {}", p.display()))
    .map_err(internal)
}

fn print_summary(output: &SweepOutput) {
    let s = &output.summary;
    say!("{:<34} {:>12} {:>12} {:>12} {:>12} {:>7}", "metric", "min", "median", "p95", "max", "n");
    for (k, st) in &s.metrics {
        match st {
            Some(st) => {
                let f = |v: f64| neuroctl_report::tables::fmt_sig3(Some(v));
                say!(
                    "{:<34} {:>12} {:>12} {:>12} {:>12} {:>7}",
                    k,
                    f(st.min),
                    f(st.median),
                    f(st.p95),
                    f(st.max),
                    st.count
                )
            }
            None => say!("{k:<34} {:>12}", "N/A"),
        }
    }
    say!(
        "{} samples: {:.1} % faulted or invalid, {:.1} % failed (fault or failed level)",
        s.samples,
        100.0 * s.fault_fraction,
        100.0 * s.failed_fraction
    );
}

pub fn run(a: SweepArgs) -> Result<u8, Failure> {
    let started = Instant::now();
    let vary = a.vary.iter().map(|v| sweep::parse_vary(v)).collect::<Result<Vec<_>, _>>().map_err(bad_input)?;
    let set =
        a.set.iter().map(|s| neuroctl_sim::overrides::split(s)).collect::<Result<Vec<_>, _>>().map_err(bad_input)?;
    let base = neuroctl_sim::load(&a.scenario, &set).map_err(bad_input)?;
    let controller = a.controller.unwrap_or_else(|| base.meta().controller.clone());
    let shard = a.shard.as_deref().map(sweep::parse_shard).transpose().map_err(bad_input)?;
    let threads = crate::args::jobs(a.jobs)?;
    let spec =
        SweepSpec { scenario: a.scenario, controller, set, vary, samples: a.samples, grid: a.grid, seed: a.seed };
    let plan = sweep::plan(&spec).map_err(bad_input)?;
    let range = shard.map(|s| sweep::shard_range(plan.len(), s)).unwrap_or(0..plan.len());
    let todo = &plan[range];

    crate::outdir::clear(&a.out, crate::outdir::SWEEP)
        .with_context(|| format!("cannot clear {}", a.out.display()))
        .map_err(internal)?;
    let samples_dir = a.out.join("samples");
    std::fs::create_dir_all(&samples_dir)
        .with_context(|| format!("cannot create {}", samples_dir.display()))
        .map_err(internal)?;
    let template = sweep::template(&spec);
    let cancel = crate::reproduce::interrupt_flag();
    let bar = std::io::stderr().is_terminal().then(|| {
        let b = indicatif::ProgressBar::new(todo.len() as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template("{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} ETA {eta}")
                .expect("a valid template"),
        );
        b
    });
    let done = AtomicUsize::new(0);
    let write_error = Mutex::new(None::<anyhow::Error>);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().map_err(internal)?;
    let results: Vec<Option<SampleResult>> = pool.install(|| {
        todo.par_iter()
            .map(|p| {
                if cancel.load(Ordering::SeqCst) {
                    return None;
                }
                let r = sweep::run_sample(&spec, &template, p);
                // Each sample is kept as soon as it finishes.
                let path = samples_dir.join(format!("{:06}.json", r.index));
                let written = serde_json::to_vec(&r)
                    .map_err(std::io::Error::other)
                    .and_then(|bytes| write_atomic(&path, |w| w.write_all(&bytes)));
                if let Err(e) = written {
                    write_error.lock().expect("lock").get_or_insert(anyhow!("cannot write {}: {e}", path.display()));
                }
                let n = done.fetch_add(1, Ordering::SeqCst) + 1;
                match &bar {
                    Some(b) => b.inc(1),
                    None if n.is_multiple_of(100) || n == todo.len() => eprintln!("[{n}/{}] samples", todo.len()),
                    None => {}
                }
                Some(r)
            })
            .collect()
    });
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    if let Some(e) = write_error.into_inner().expect("lock") {
        return Err(internal(e));
    }
    let finished: Vec<SampleResult> = results.into_iter().flatten().collect();
    if cancel.load(Ordering::SeqCst) {
        eprintln!("interrupted: {} of {} samples kept in {}", finished.len(), todo.len(), samples_dir.display());
        return Ok(130);
    }
    let shard_label = shard.map(|(i, n)| format!("{i}/{n}"));
    let output = SweepOutput::new(&spec, finished, shard_label);
    write_sweep(&a.out, &output)?;
    print_summary(&output);
    say!(
        "wrote {}/sweep.json, sweep.csv, figures/; wall time {:.2} s",
        a.out.display(),
        started.elapsed().as_secs_f64()
    );
    Ok(0)
}

pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<u8, Failure> {
    let mut parts = Vec::new();
    for d in dirs {
        let p = d.join("sweep.json");
        let text = crate::read_json_text(&p)?;
        let part: SweepOutput =
            serde_json::from_str(&text).map_err(|e| bad_input(anyhow!("{}: not a sweep.json ({e})", p.display())))?;
        parts.push((d.display().to_string(), part));
    }
    let merged = sweep::merge(parts).map_err(bad_input)?;
    let same = |d: &Path| d.canonicalize().ok().zip(out.canonicalize().ok()).is_some_and(|(a, b)| a == b);
    if let Some(d) = dirs.iter().find(|d| same(d)) {
        return Err(bad_input(anyhow::anyhow!(
            "--out {} is one of the shards; merge into another folder",
            d.display()
        )));
    }
    crate::outdir::clear(out, crate::outdir::SWEEP)
        .with_context(|| format!("cannot clear {}", out.display()))
        .map_err(internal)?;
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display())).map_err(internal)?;
    write_sweep(out, &merged)?;
    print_summary(&merged);
    say!("merged {} shards into {}/sweep.json", dirs.len(), out.display());
    Ok(0)
}
