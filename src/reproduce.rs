//! `neuroctl reproduce`: every paper experiment × controller, in parallel,
//! then results.json, traces, figures and the report — all written
//! atomically, the report last.

use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::sync::Mutex;
use std::time::Instant;

use anyhow::{anyhow, Context};
use neuroctl_sim::io::write_atomic;
use neuroctl_systems::batch::{paper_jobs, run_all, Experiment, Paper};

use crate::{bad_input, internal, Failure};

/// The file stem of an experiment's trace.
pub fn trace_name(e: &Experiment) -> String {
    format!("{}--{}", e.result.scenario, e.result.controller)
}

/// The flag a cooperative command (reproduce, sweep) polls: set by the
/// first SIGINT or SIGTERM ([`crate::signals`]).
pub fn interrupt_flag() -> &'static AtomicBool {
    crate::signals::cooperate()
}

pub fn run(out: &Path, paper: &str, jobs: Option<usize>, quick: bool) -> Result<u8, Failure> {
    let started = Instant::now();
    let which = match paper {
        "a" => Paper::A,
        "b" => Paper::B,
        _ => Paper::All,
    };
    let threads = crate::args::jobs(jobs)?;
    let list = paper_jobs(which, quick, &[]).map_err(bad_input)?;
    crate::outdir::clear(out, crate::outdir::REPRODUCE)
        .with_context(|| format!("cannot clear {}", out.display()))
        .map_err(internal)?;
    let traces = out.join("traces");
    std::fs::create_dir_all(&traces)
        .with_context(|| format!("cannot create {}", traces.display()))
        .map_err(internal)?;

    let total = list.len();
    let mut phases = vec!["experiments", "claims ledger"];
    if which.includes("b") {
        phases.push("paper B study");
    }
    phases.push("figures and report");
    let progress = crate::progress::Progress::new(&phases);
    progress.start("experiments", total);
    let results_dir = out.join("results");
    std::fs::create_dir_all(&results_dir)
        .with_context(|| format!("cannot create {}", results_dir.display()))
        .map_err(internal)?;
    // SIGINT / SIGTERM: finish the runs under way, write nothing more, exit 130.
    let cancel = interrupt_flag();
    let write_error = Mutex::new(None::<anyhow::Error>);
    let finished = run_all(&list, threads, cancel, |e, done| {
        // Each trace and result is written as soon as its run finishes: an
        // interrupted reproduce keeps every finished one.
        let path = traces.join(format!("{}.csv", trace_name(e)));
        let json = serde_json::to_vec_pretty(&e.result).map_err(std::io::Error::other);
        let written = write_atomic(&path, |w| e.trace.write_csv(w)).and_then(|_| {
            let json = json?;
            write_atomic(&results_dir.join(format!("{}.json", trace_name(e))), |w| w.write_all(&json))
        });
        if let Err(err) = written {
            write_error.lock().expect("lock").get_or_insert(anyhow!("cannot write {}: {err}", path.display()));
        }
        progress.update(done, total);
    })
    .map_err(internal)?;
    let faulted = finished.iter().flatten().filter(|e| e.result.status == "fault").count();
    progress.finish(&format!("{total} runs, {faulted} faulted"));
    if let Some(err) = write_error.into_inner().expect("lock") {
        return Err(internal(err));
    }
    let total_jobs = finished.len();
    let experiments: Vec<Experiment> = finished.into_iter().flatten().collect();
    if cancel.load(std::sync::atomic::Ordering::SeqCst) {
        eprintln!(
            "interrupted: {} of {total_jobs} experiments finished and kept in {}/traces and {}/results; no report written",
            experiments.len(),
            out.display(),
            out.display()
        );
        return Ok(130);
    }

    // The claims ledger (it contains the robustness claims): paired Monte
    // Carlo over the seeds and the priors, at its default size (--quick: a
    // handful of draws on shortened scenarios).
    progress.start("claims ledger", 0);
    let defs = crate::claims_cmd::definitions()?;
    let samples = if quick { neuroctl_ledger::QUICK_SAMPLES } else { neuroctl_ledger::DEFAULT_SAMPLES };
    let Some((draws, ledger)) = crate::claims_cmd::run_ledger(
        &defs,
        paper,
        samples,
        neuroctl_ledger::DEFAULT_SEED,
        quick,
        &[],
        None,
        threads,
        Some(&progress),
    )?
    else {
        eprintln!("interrupted during the claims ledger; no report written");
        return Ok(130);
    };
    crate::claims_cmd::write_ledger(&out.join("claims"), &draws, &ledger, false)?;
    progress.finish(&format!("{} claims, {samples} draws per study", ledger.claims.len()));

    // Paper B's Tables 2–3 over designs × seeds, the mechanism and the noise sweep.
    let study = if which.includes("b") {
        progress.start("paper B study", 0);
        let Some(study) = neuroctl_maglev::study::run_study(quick, threads, cancel, &|d, t| progress.update(d, t))
            .map_err(bad_input)?
        else {
            eprintln!("interrupted during the paper B study; no report written");
            return Ok(130);
        };
        let tables = out.join("tables");
        std::fs::create_dir_all(&tables)
            .with_context(|| format!("cannot create {}", tables.display()))
            .map_err(internal)?;
        for (name, v) in [
            ("table2.json", study.table2_json()),
            ("table3.json", study.table3_json()),
            ("mechanism.json", study.mechanism_json()),
            ("noise.json", study.noise_json()),
        ] {
            let path = tables.join(name);
            let text = serde_json::to_vec_pretty(&v).map_err(internal)?;
            write_atomic(&path, |w| {
                w.write_all(&text)?;
                w.write_all(b"\n")
            })
            .with_context(|| format!("cannot write {}", path.display()))
            .map_err(internal)?;
        }
        progress.finish(&format!(
            "{} runs ({} seeds × {} designs × 2 controllers × 3 experiments, and the noise sweep)",
            study.runs,
            study.seeds.len(),
            study.designs.len()
        ));
        Some(study)
    } else {
        None
    };

    progress.start("figures and report", 0);
    let provenance = neuroctl_report::Provenance {
        command: std::env::args().collect::<Vec<_>>().join(" "),
        version: crate::VERSION.to_string(),
        seeds: seed_lines(&experiments, samples, study.as_ref()),
        threads,
        wall_s: started.elapsed().as_secs_f64(),
        quick,
    };
    let results: Vec<_> = experiments.iter().map(|e| &e.result).collect();
    let json = serde_json::to_string_pretty(
        &serde_json::json!({ "provenance": provenance.to_json(), "experiments": results }),
    )
    .context("serializing results.json")
    .map_err(internal)?;
    let mut report = neuroctl_report::build(&experiments, Some(&ledger), provenance);
    if let Some(study) = &study {
        neuroctl_report::contents::add_paper_b_study(&mut report, study);
    }
    neuroctl_report::write(out, &report).map_err(|e| internal(anyhow!(e)))?;
    let path = out.join("results.json");
    write_atomic(&path, |w| {
        w.write_all(json.as_bytes())?;
        w.write_all(b"\n")
    })
    .with_context(|| format!("cannot write {}", path.display()))
    .map_err(internal)?;
    let figures = Figures {
        total: report.figures.len() + report.ledger.as_ref().map_or(0, |l| l.figures.len()),
        of_claims: report.ledger.as_ref().map_or(0, |l| l.figures.len()),
    };
    progress.finish(&figures.to_string());
    progress.close();

    // A short summary (the tables are in report.md / report.html).
    let results: Vec<&neuroctl_sim::RunResult> = experiments.iter().map(|e| &e.result).collect();
    let verdicts: Vec<&str> = ledger.claims.iter().map(|c| c.verdict.as_str()).collect();
    for line in summary_lines(&results, &verdicts, report.sections.len() + report.studies.len(), figures, out) {
        say!("{line}");
    }
    say!("wall time {:.2} s", started.elapsed().as_secs_f64());
    Ok(0)
}

/// How many figures a reproduce wrote, and how many of them are the claims'.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Figures {
    /// Every figure.
    pub total: usize,
    /// The claims ledger's (one per claim).
    pub of_claims: usize,
}

impl std::fmt::Display for Figures {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} figures ({} of the claims)", self.total, self.of_claims)
    }
}

/// The terminal summary of a reproduce: the experiments with every faulted
/// one named (scenario, controller, reason), the claims' verdicts counted,
/// where the tables and figures are, and what was written.
pub fn summary_lines(
    results: &[&neuroctl_sim::RunResult],
    verdicts: &[&str],
    tables: usize,
    figures: Figures,
    out: &Path,
) -> Vec<String> {
    let faulted: Vec<&&neuroctl_sim::RunResult> = results.iter().filter(|r| r.status == "fault").collect();
    let mut lines = vec![format!(
        "{} experiments, {} faulted{}",
        results.len(),
        faulted.len(),
        if faulted.is_empty() { "" } else { ":" }
    )];
    for r in &faulted {
        lines.push(format!(
            "  {} with {} (seed {}): {}",
            r.scenario,
            r.controller,
            r.seed,
            r.fault.as_deref().unwrap_or("fault")
        ));
    }
    let mut counts: Vec<(&str, usize)> = Vec::new();
    for v in verdicts {
        match counts.iter_mut().find(|(k, _)| k == v) {
            Some((_, n)) => *n += 1,
            None => counts.push((v, 1)),
        }
    }
    let counted: Vec<String> = counts.iter().map(|(v, n)| format!("{n} {v}")).collect();
    lines.push(format!(
        "{} claims: {} (the ledger: {}/claims/claims.json, `neuroctl claims` prints it)",
        verdicts.len(),
        if counted.is_empty() { "none".to_string() } else { counted.join(", ") },
        out.display()
    ));
    lines.push(format!(
        "{tables} tables, the papers' numbers beside ours, and {figures}: {}/report.html (or report.md)",
        out.display()
    ));
    lines.push(format!("wrote {}/results.json, report.html, report.md, claims/, traces/, figures/", out.display()));
    lines
}

/// Every seed of a reproduce job, one statement per line: the experiments'
/// `sim.seed` grouped by value, the claims ledger's seed and draw rule, and
/// the paper B study's seeds.
fn seed_lines(
    experiments: &[neuroctl_systems::batch::Experiment],
    claims_samples: usize,
    study: Option<&neuroctl_maglev::study::Study>,
) -> Vec<String> {
    let mut by_seed: std::collections::BTreeMap<u64, Vec<&str>> = std::collections::BTreeMap::new();
    for e in experiments {
        let names = by_seed.entry(e.result.seed).or_default();
        if !names.contains(&e.result.scenario.as_str()) {
            names.push(&e.result.scenario);
        }
    }
    let mut lines: Vec<String> = by_seed
        .iter()
        .map(|(seed, names)| format!("sim.seed = {seed} in the tables' runs of {}", names.join(", ")))
        .collect();
    lines.push(format!(
        "claims ledger: seed {}, {claims_samples} draws per study (study seed = ledger seed XOR FNV-1a(paper/study); draw i runs with sample_seed(study seed, i))",
        neuroctl_ledger::DEFAULT_SEED
    ));
    if let Some(s) = study {
        let (lo, hi) = (s.seeds.first().copied().unwrap_or(0), s.seeds.last().copied().unwrap_or(0));
        lines.push(format!(
            "paper B study: sim.seed = {lo}..={hi} for every design × controller × experiment ({} runs)",
            s.runs
        ));
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    fn result(scenario: &str, controller: &str, fault: Option<&str>) -> neuroctl_sim::RunResult {
        neuroctl_sim::RunResult {
            scenario: scenario.into(),
            controller: controller.into(),
            seed: 1,
            status: if fault.is_some() { "fault" } else { "ok" },
            fault: fault.map(str::to_string),
            metrics: serde_json::Value::Null,
        }
    }

    #[test]
    fn the_summary_names_every_faulted_run_and_counts_the_verdicts() {
        let ok = result("xy-circle", "rrnn-smc", None);
        let bad = result("xy-window-heavy", "rnn", Some("y actuator saturated for longer than 1 s at t = 4.193 s"));
        let figures = Figures { total: 46, of_claims: 23 };
        let lines = summary_lines(&[&ok, &bad], &["holds", "fails", "holds"], 7, figures, Path::new("out"));
        assert_eq!(lines[0], "2 experiments, 1 faulted:");
        assert_eq!(
            lines[1],
            "  xy-window-heavy with rnn (seed 1): y actuator saturated for longer than 1 s at t = 4.193 s"
        );
        assert!(!lines.iter().any(|l| l.contains("xy-circle")), "a run that did not fault is not listed: {lines:?}");
        assert!(lines[2].starts_with("3 claims: 2 holds, 1 fails"), "{}", lines[2]);
        assert!(lines.iter().any(|l| l.contains("46 figures (23 of the claims)")), "{lines:?}");
        // Short: a line per faulted run, four more.
        assert_eq!(lines.len(), 5);
        let none = summary_lines(&[&ok], &[], 0, figures, Path::new("out"));
        assert_eq!(none[0], "1 experiments, 0 faulted");
    }
}
