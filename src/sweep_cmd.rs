//! `neuroctl sweep` and `neuroctl sweep-merge`.

use std::collections::{BTreeMap, BTreeSet};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use anyhow::{anyhow, Context};
use neuroctl_sim::io::{read_records, write_atomic, RecordLog};
use neuroctl_sim::sweep::{self, PlannedSample, SampleResult, SamplesHeader, SweepOutput, SweepSpec};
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
    pub resume: bool,
}

/// The file of finished samples: a header line, then one sample per line
/// as each finishes ([`RecordLog`]: one fsync per batch; an interrupted
/// sweep keeps every finished sample, and `--resume` runs only the others).
pub const SAMPLES_FILE: &str = "samples.jsonl";

/// The samples of `todo` already in `path` (a `--resume`), the length of a
/// cut final record to drop, and whether the header is there (a sweep
/// killed before its header was whole left none). Refuses a file of
/// another sweep or slice and a sample that is not one of `todo`'s or
/// disagrees with its plan.
fn kept_samples(
    path: &Path,
    header: &SamplesHeader,
    todo: &[PlannedSample],
) -> Result<(Vec<SampleResult>, usize, bool), Failure> {
    let shown = path.display();
    let records = read_records(path, crate::MAX_JSON_BYTES)
        .map_err(|e| bad_input(anyhow!("--resume: cannot read {shown}: {e} (run without --resume to start over)")))?;
    if records.cut > 0 {
        eprintln!("{shown}: ignored an incomplete last record ({} bytes, cut when the sweep was killed)", records.cut);
    }
    if records.lines.is_empty() {
        return Ok((Vec::new(), records.cut, false));
    }
    let mut lines = records.lines.iter().enumerate();
    let found: Option<SamplesHeader> = lines.next().and_then(|(_, l)| serde_json::from_str(l).ok());
    if found.as_ref() != Some(header) {
        return Err(bad_input(anyhow!(
            "--resume: {shown} holds the samples of another sweep (or slice) than these arguments; \
             give the same arguments, or run without --resume to start over"
        )));
    }
    let planned: BTreeMap<usize, &PlannedSample> = todo.iter().map(|p| (p.index, p)).collect();
    let mut seen = BTreeSet::new();
    let mut kept = Vec::new();
    for (i, line) in lines {
        let bad = |why: String| bad_input(anyhow!("--resume: {shown}, line {}: {why}", i + 1));
        let r: SampleResult = serde_json::from_str(line).map_err(|e| bad(format!("not a sample ({e})")))?;
        let p = planned.get(&r.index).ok_or_else(|| bad(format!("sample {} is not one of this sweep's", r.index)))?;
        if !sweep::matches_plan(&r, p) {
            return Err(bad(format!("sample {} has other parameter values than its plan", r.index)));
        }
        if !seen.insert(r.index) {
            return Err(bad(format!("sample {} is there twice", r.index)));
        }
        kept.push(r);
    }
    Ok((kept, records.cut, true))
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
            None => say!("{k:<34} {:>12}  (no sample has a value: every one failed there)", "N/A"),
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
    let base = neuroctl_systems::load(&a.scenario, &set).map_err(bad_input)?;
    let controller = a.controller.unwrap_or_else(|| base.meta().controller.clone());
    let shard = a.shard.as_deref().map(sweep::parse_shard).transpose().map_err(bad_input)?;
    let threads = crate::args::jobs(a.jobs)?;
    let spec =
        SweepSpec { scenario: a.scenario, controller, set, vary, samples: a.samples, grid: a.grid, seed: a.seed };
    let plan = sweep::plan(&spec, &neuroctl_systems::REGISTRY).map_err(bad_input)?;
    let range = shard.map(|s| sweep::shard_range(plan.len(), s)).unwrap_or(0..plan.len());
    let todo = &plan[range];

    let shard_label = shard.map(|(i, n)| format!("{i}/{n}"));
    let header = SamplesHeader { spec: spec.clone(), shard: shard_label.clone() };
    let log_path = a.out.join(SAMPLES_FILE);
    let header_line = serde_json::to_vec(&header).map_err(internal)?;
    let (kept, cut, has_header) =
        if a.resume { kept_samples(&log_path, &header, todo)? } else { (Vec::new(), 0, false) };
    // Everything this command writes is cleared, except the samples a
    // resumed sweep keeps.
    let cleared: Vec<&str> =
        crate::outdir::SWEEP.iter().copied().filter(|n| !(a.resume && *n == SAMPLES_FILE)).collect();
    crate::outdir::clear(&a.out, &cleared)
        .with_context(|| format!("cannot clear {}", a.out.display()))
        .map_err(internal)?;
    std::fs::create_dir_all(&a.out).with_context(|| format!("cannot create {}", a.out.display())).map_err(internal)?;
    let opened = if a.resume { RecordLog::reopen(&log_path, cut) } else { RecordLog::create(&log_path) };
    let log = opened
        .and_then(|log| {
            if !has_header {
                log.append(&header_line)?;
            }
            Ok(log)
        })
        .with_context(|| format!("cannot {} {}", if a.resume { "append to" } else { "write" }, log_path.display()))
        .map_err(internal)?;
    if a.resume {
        eprintln!("resuming: {} of {} samples kept from {}", kept.len(), todo.len(), log_path.display());
    }
    let kept_index: BTreeSet<usize> = kept.iter().map(|r| r.index).collect();
    let left: Vec<&PlannedSample> = todo.iter().filter(|p| !kept_index.contains(&p.index)).collect();
    let template = sweep::template(&spec, &neuroctl_systems::REGISTRY);
    let cancel = crate::reproduce::interrupt_flag();
    let bar = std::io::stderr().is_terminal().then(|| {
        let b = indicatif::ProgressBar::new(todo.len() as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template("{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} ETA {eta}")
                .expect("a valid template"),
        );
        b.set_position(kept.len() as u64);
        b
    });
    let done = AtomicUsize::new(kept.len());
    let write_error = Mutex::new(None::<anyhow::Error>);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().map_err(internal)?;
    let results: Vec<Option<SampleResult>> = pool.install(|| {
        left.par_iter()
            .map(|p| {
                if cancel.load(Ordering::SeqCst) {
                    return None;
                }
                let r = sweep::run_sample(&spec, &template, p);
                // Each sample is kept as soon as it finishes.
                let written = serde_json::to_vec(&r).map_err(std::io::Error::other).and_then(|line| log.append(&line));
                if let Err(e) = written {
                    write_error
                        .lock()
                        .expect("lock")
                        .get_or_insert(anyhow!("cannot write {}: {e}", log_path.display()));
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
    let synced = log.finish().with_context(|| format!("cannot write {}", log_path.display()));
    if let Some(e) = write_error.into_inner().expect("lock") {
        return Err(internal(e));
    }
    synced.map_err(internal)?;
    let mut finished = kept;
    finished.extend(results.into_iter().flatten());
    if cancel.load(Ordering::SeqCst) {
        eprintln!(
            "interrupted: {} of {} samples kept in {} (rerun with --resume to finish)",
            finished.len(),
            todo.len(),
            log_path.display()
        );
        return Ok(130);
    }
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
    let merged = sweep::merge(parts, &neuroctl_systems::REGISTRY).map_err(bad_input)?;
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
