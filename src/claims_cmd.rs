//! `neuroctl claims` and `neuroctl claims-merge`: the claims ledger
//! (neuroctl_ledger) — draws, verdicts, figures.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{anyhow, Context};
use neuroctl_ledger::{self as claims, ledger, Definitions, Draws, Ledger};
use neuroctl_sim::io::write_atomic;

use crate::{bad_input, internal, Failure};

/// The arguments of `neuroctl claims`.
pub struct ClaimsArgs {
    pub paper: String,
    pub samples: Option<usize>,
    pub seed: u64,
    pub jobs: Option<usize>,
    pub shard: Option<String>,
    pub out: PathBuf,
    pub quick: bool,
    pub show_run: Option<String>,
    pub claims: Vec<String>,
    pub plant: Option<PathBuf>,
}

/// `--show-run PAPER/STUDY/VARIANT/INDEX`: the `neuroctl run` command that
/// repeats one run of the ledger (the same overrides and seed).
fn show_run(defs: &Definitions, what: &str, samples: usize, seed: u64, quick: bool) -> Result<u8, Failure> {
    let bad = || bad_input(anyhow!("--show-run {what}: expected PAPER/STUDY/VARIANT/INDEX, e.g. b/positioning/pid/3"));
    let parts: Vec<&str> = what.split('/').collect();
    let [paper, study, variant, index] = parts[..] else { return Err(bad()) };
    let index: usize = index.parse().map_err(|_| bad())?;
    let p = defs.select(paper).into_iter().find(|p| p.paper == paper).ok_or_else(bad)?;
    let s = p.claims.studies.iter().find(|s| s.id == study).ok_or_else(bad)?;
    let v = s.variants.iter().find(|v| v.id == variant).ok_or_else(bad)?;
    let candidates = ledger::candidates(p, samples);
    if index >= candidates {
        return Err(bad_input(anyhow!(
            "--show-run {what}: index {index} ≥ {candidates}, the candidates of --samples {samples}"
        )));
    }
    let plan = neuroctl_ledger::plan::plan_study(p, s, candidates, seed, quick).map_err(|e| bad_input(anyhow!(e)))?;
    let ov = plan.overrides(&plan.draws[index], v).map_err(|e| bad_input(anyhow!(e)))?;
    let quote = |x: &str| format!("'{}'", x.replace('\'', "'\\''"));
    let mut cmd = format!("neuroctl run {} --controller {}", s.scenario, v.controller);
    for (k, x) in ov {
        cmd.push_str(&format!(" --set {}", quote(&format!("{k}={x}"))));
    }
    say!("{cmd}");
    Ok(0)
}

fn write_text(path: &Path, text: &str) -> Result<(), Failure> {
    write_atomic(path, |w| w.write_all(text.as_bytes()))
        .with_context(|| format!("cannot write {}", path.display()))
        .map_err(internal)
}

/// Writes `draws.json` and, for a whole ledger, `claims.json` and (unless
/// `figures` is false) `figures/claim-*.svg|png` and `figures/calibration-*`
/// into `dir`. A shard (`ledger` none) writes only its draws: its verdicts
/// need every candidate (`claims-merge`).
pub fn write_ledger(dir: &Path, draws: &Draws, ledger: Option<&Ledger>, figures: bool) -> Result<(), Failure> {
    crate::outdir::clear(dir, crate::outdir::CLAIMS)
        .with_context(|| format!("cannot clear {}", dir.display()))
        .map_err(internal)?;
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display())).map_err(internal)?;
    if let (true, Some(ledger)) = (figures, ledger) {
        let figs = dir.join("figures");
        std::fs::create_dir_all(&figs)
            .with_context(|| format!("cannot create {}", figs.display()))
            .map_err(internal)?;
        for f in
            neuroctl_report::claims::figures(ledger).iter().chain(&neuroctl_report::claims::calibration_figures(ledger))
        {
            let svg = neuroctl_report::figures::render_svg(f).map_err(|e| internal(anyhow!(e)))?;
            write_text(&figs.join(format!("{}.svg", f.name)), &svg)?;
            neuroctl_report::figures::render_png(f, &figs.join(format!("{}.png", f.name)))
                .map_err(|e| internal(anyhow!(e)))?;
        }
    }
    let mut d = serde_json::to_string(draws).map_err(internal)?;
    d.push('\n');
    write_text(&dir.join("draws.json"), &d)?;
    match ledger {
        Some(l) => write_text(&dir.join("claims.json"), &l.to_json_string()),
        None => Ok(()),
    }
}

/// Loads and checks the built-in definitions (bad data is bad input).
pub fn definitions() -> Result<Definitions, Failure> {
    let defs = Definitions::builtin().map_err(bad_input)?;
    for note in defs.check_keys().map_err(bad_input)? {
        eprintln!("note: {note}");
    }
    Ok(defs)
}

/// Runs the ledger; returns the draws and the evaluated ledger (none for a
/// shard), or `None` when interrupted.
#[allow(clippy::too_many_arguments)]
pub fn run_ledger(
    defs: &Definitions,
    paper: &str,
    samples: usize,
    seed: u64,
    quick: bool,
    only: &[String],
    shard: Option<(usize, usize)>,
    threads: usize,
    progress: Option<&crate::progress::Progress>,
) -> Result<Option<(Draws, Option<Ledger>)>, Failure> {
    run_ledger_on(defs, paper, samples, seed, quick, only, shard, threads, progress, None)
}

/// [`run_ledger`] with the provenance of an identified plant recorded in
/// the spec (`defs` already on that plant: [`neuroctl_ledger::identified`]).
#[allow(clippy::too_many_arguments)]
fn run_ledger_on(
    defs: &Definitions,
    paper: &str,
    samples: usize,
    seed: u64,
    quick: bool,
    only: &[String],
    shard: Option<(usize, usize)>,
    threads: usize,
    progress: Option<&crate::progress::Progress>,
    plant: Option<serde_json::Value>,
) -> Result<Option<(Draws, Option<Ledger>)>, Failure> {
    let mut spec = ledger::spec(defs, paper, samples, seed, quick);
    spec.only = only.to_vec();
    spec.plant = plant;
    let restricted;
    let defs = if only.is_empty() {
        defs
    } else {
        restricted = defs.restrict(only).map_err(bad_input)?;
        &restricted
    };
    let cancel = crate::reproduce::interrupt_flag();
    // Inside a larger job its display counts the runs; alone, a bar of our own.
    let bar = (progress.is_none() && std::io::stderr().is_terminal()).then(|| {
        let b = indicatif::ProgressBar::new(0);
        b.set_style(
            indicatif::ProgressStyle::with_template(if quick {
                "{spinner} [{elapsed_precise}] claims (smoke) {bar:30} {pos}/{len} ETA {eta}"
            } else {
                "{spinner} [{elapsed_precise}] claims {bar:30} {pos}/{len} ETA {eta}"
            })
            .expect("a valid template"),
        );
        b
    });
    let draws = claims::run_draws(defs, &spec, shard, threads, cancel, |done, total| match (&bar, progress) {
        (_, Some(p)) => p.update(done, total),
        (Some(b), None) => {
            b.set_length(total as u64);
            b.set_position(done as u64);
        }
        (None, None) if done.is_multiple_of(200) || done == total => {
            eprintln!("{}[{done}/{total}] claims runs", if quick { "smoke: " } else { "" })
        }
        (None, None) => {}
    })
    .map_err(|e| bad_input(anyhow!(e)))?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    if cancel.load(std::sync::atomic::Ordering::SeqCst) {
        return Ok(None);
    }
    if shard.is_some() {
        return Ok(Some((draws, None)));
    }
    let ledger = claims::evaluate(defs, &draws).map_err(|e| internal(anyhow!(e)))?;
    Ok(Some((draws, Some(ledger))))
}

/// A one-screen summary of the ledger: per claim the prior and the
/// calibrated verdict, effect and interval; per study its feasible draws;
/// per calibration its acceptance. Every line of a `--quick` ledger starts
/// with "smoke:" (its verdicts are a smoke test's, not results).
pub fn print_ledger(ledger: &Ledger) {
    for line in ledger_lines(ledger) {
        say!("{line}");
    }
}

/// The lines of [`print_ledger`].
pub fn ledger_lines(ledger: &Ledger) -> Vec<String> {
    use neuroctl_ledger::evaluate::Judgement;
    let f = neuroctl_report::claims::fmt_stat;
    let smoke = if ledger.spec.quick { "smoke: " } else { "" };
    let mut out = Vec::new();
    let cell = |j: Option<&Judgement>| match j {
        Some(j) => {
            let iv =
                j.ours.map(|i| format!("{} [{}, {}]", f(i.median), f(i.p05), f(i.p95))).unwrap_or_else(|| "N/A".into());
            format!("{:<13} {:<10} {:>28} n={:<3}", j.verdict.as_str(), j.effect.as_str(), iv, j.counts.compared)
        }
        None => format!("{:<13} {:<10} {:>28} {:<5}", "—", "", "", ""),
    };
    out.push(format!(
        "{smoke}{:<22} {:>9}  {:<60}  {}",
        "claim",
        "paper",
        "prior: verdict, effect, median [p05, p95], compared",
        "calibrated: verdict, effect, median [p05, p95], compared"
    ));
    for c in &ledger.claims {
        let paper = c.def.paper_value.map(f).unwrap_or_else(|| "—".into());
        let target = if c.calibration_target { " (target)" } else { "" };
        out.push(format!(
            "{smoke}{:<22} {:>9}  {:<60}  {}{target}",
            c.def.id,
            paper,
            cell(Some(&c.prior)),
            cell(c.calibrated.as_ref())
        ));
    }
    for s in &ledger.studies {
        let inf: Vec<String> = s.prior.infeasible.iter().map(|(r, n)| format!("{r} {n}")).collect();
        out.push(format!(
            "{smoke}study {}/{}: {} feasible of {} drawn{}; {} of {} candidates feasible",
            s.paper,
            s.id,
            s.prior.feasible,
            s.prior.draws,
            if inf.is_empty() { String::new() } else { format!(" (infeasible: {})", inf.join(", ")) },
            s.pool.feasible,
            s.pool.draws
        ));
    }
    for c in &ledger.calibrations {
        let moved: Vec<&str> = c.posterior.iter().filter(|p| p.moved).map(|p| p.unknown.id.as_str()).collect();
        out.push(format!(
            "{smoke}calibration {} (paper {}): {} accepted of {} simulated ({:.1} %), ESS {:.0}{}; moved: {}",
            c.def.id,
            c.paper,
            c.accepted.len(),
            c.simulated,
            100.0 * c.acceptance_rate,
            c.ess,
            if c.untestable {
                format!(", fewer than {}: calibrated verdicts untestable", c.def.min_accepted)
            } else {
                String::new()
            },
            if moved.is_empty() { "none".to_string() } else { moved.join(", ") }
        ));
        if c.untestable {
            for k in &c.closest {
                out.push(format!("{smoke}  closest candidate {}: distance {}", k.index, f(k.distance)));
            }
        }
    }
    out
}

/// Reads `--plant FILE` and the identify.json beside it, bounded, and
/// checks them (one-line errors).
fn read_plant(path: &Path) -> Result<claims::identified::Plant, Failure> {
    let json = path.with_file_name("identify.json");
    let read = |p: &Path, max: usize, what: &str| -> Result<String, Failure> {
        let len = std::fs::metadata(p)
            .map_err(|e| bad_input(anyhow!("--plant {}: cannot read {} ({e})", path.display(), p.display())))?
            .len();
        if len > max as u64 {
            return Err(bad_input(anyhow!(
                "--plant {}: {} is {len} bytes, more than {max}: not {what}",
                path.display(),
                p.display()
            )));
        }
        std::fs::read_to_string(p)
            .map_err(|e| bad_input(anyhow!("--plant {}: cannot read {} ({e})", path.display(), p.display())))
    };
    let text = read(path, claims::identified::MAX_TOML_BYTES, "an identified.toml")?;
    let json_text = read(&json, claims::identified::MAX_JSON_BYTES, "an identify.json")?;
    claims::identified::parse(&path.display().to_string(), &text, &json.display().to_string(), &json_text)
        .map_err(|e| bad_input(anyhow!(e)))
}

/// What a ledger on an identified plant says before its verdicts.
fn plant_lines(plant: &claims::identified::Plant, skipped: &[String]) -> Vec<String> {
    let mut out = vec![format!(
        "verdicts on the identified plant {} (FNV-1a {}; {} plant): paper {}'s studies{}; calibration off (its targets are the papers' baseline numbers, the papers' rigs)",
        plant.file,
        plant.fnv1a64,
        plant.system,
        plant.paper.to_uppercase(),
        if skipped.is_empty() {
            String::new()
        } else {
            format!(
                "; paper {}'s studies skipped (another system)",
                skipped.iter().map(|p| p.to_uppercase()).collect::<Vec<_>>().join(", ")
            )
        }
    )];
    for p in &plant.parameters {
        out.push(match claims::identified::Plant::dist(p) {
            Some(d) => format!("  {} ~ {d} truncated to (0, inf) (from {})", p.key, plant.json_file),
            None => format!(
                "  {} = {:e} ({}: its prior, if any, as written)",
                p.key,
                p.value,
                if p.fitted { "fitted, not identifiable" } else { "held fixed by the identification" }
            ),
        });
    }
    out
}

pub fn run(a: ClaimsArgs) -> Result<u8, Failure> {
    let started = Instant::now();
    let threads = crate::args::jobs(a.jobs)?;
    let samples = crate::args::claims_samples(a.samples.unwrap_or(if a.quick {
        claims::QUICK_SAMPLES
    } else {
        claims::DEFAULT_SAMPLES
    }))?;
    let shard = a.shard.as_deref().map(neuroctl_sim::sweep::parse_shard).transpose().map_err(bad_input)?;
    let mut defs = definitions()?;
    let mut paper = a.paper.clone();
    let mut provenance = None;
    if let Some(path) = &a.plant {
        if shard.is_some() {
            return Err(bad_input(anyhow!(
                "--plant with --shard: not supported (claims-merge re-plans the papers' priors); run the ledger whole"
            )));
        }
        let plant = read_plant(path)?;
        if a.paper != "all" && a.paper != plant.paper {
            return Err(bad_input(anyhow!(
                "--plant {}: a {} plant, paper {}'s studies; --paper {} has none on it",
                path.display(),
                plant.system,
                plant.paper.to_uppercase(),
                a.paper
            )));
        }
        for c in &a.claims {
            let of = defs.papers.iter().find(|p| p.claims.claims.iter().any(|x| x.id == *c));
            if let Some(p) = of.filter(|p| p.paper != plant.paper) {
                return Err(bad_input(anyhow!(
                    "--claims {c}: paper {}'s claim, but --plant {} is a {} plant (paper {})",
                    p.paper.to_uppercase(),
                    path.display(),
                    plant.system,
                    plant.paper.to_uppercase()
                )));
            }
        }
        let (on, skipped) = plant.apply(&defs).map_err(|e| bad_input(anyhow!(e)))?;
        if a.show_run.is_none() {
            for line in plant_lines(&plant, &skipped) {
                say!("{line}");
            }
        }
        provenance = Some(plant.provenance(&skipped));
        defs = on;
        paper = plant.paper.clone();
    }
    if let Some(w) = &a.show_run {
        return show_run(&defs, w, samples, a.seed, a.quick);
    }
    let Some((draws, ledger)) =
        run_ledger_on(&defs, &paper, samples, a.seed, a.quick, &a.claims, shard, threads, None, provenance)?
    else {
        eprintln!("interrupted: no ledger written");
        return Ok(130);
    };
    write_ledger(&a.out, &draws, ledger.as_ref(), shard.is_none())?;
    let runs: usize = draws.studies.iter().map(|s| s.draws.iter().map(|d| d.runs.len()).sum::<usize>()).sum();
    let smoke = if a.quick { "smoke: " } else { "" };
    match &ledger {
        Some(ledger) => {
            print_ledger(ledger);
            say!(
                "{smoke}{} claims, {} draws per study, {runs} runs; wrote {}/claims.json, draws.json, figures/; wall time {:.2} s",
                ledger.claims.len(),
                samples,
                a.out.display(),
                started.elapsed().as_secs_f64()
            );
        }
        None => say!(
            "{smoke}shard {}: {runs} runs; wrote {}/draws.json (`neuroctl claims-merge` joins the shards into the ledger); wall time {:.2} s",
            draws.shard.as_deref().unwrap_or(""),
            a.out.display(),
            started.elapsed().as_secs_f64()
        ),
    }
    Ok(0)
}

pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<u8, Failure> {
    let mut parts = Vec::new();
    for d in dirs {
        let p = d.join("draws.json");
        let text = crate::read_json_text(&p)?;
        let part: Draws = serde_json::from_str(&text)
            .map_err(|e| bad_input(anyhow!("{}: not a claims draws.json ({e})", p.display())))?;
        parts.push(part);
    }
    let parts_for_rerun = parts.clone();
    let merged = claims::merge(parts).map_err(|e| bad_input(anyhow!(e)))?;
    let defs = definitions()?;
    if merged.spec.definitions != defs.digests {
        return Err(bad_input(anyhow!(
            "the shards were made with other claims/priors definitions than this neuroctl's; re-run them"
        )));
    }
    let defs = if merged.spec.only.is_empty() { defs } else { defs.restrict(&merged.spec.only).map_err(bad_input)? };
    // The shards against their plan (as `sweep --resume` checks its
    // samples), and one run of each shard re-run bit for bit.
    claims::verify(&defs, &merged).map_err(|e| bad_input(anyhow!("claims-merge: {e}")))?;
    for (d, part) in dirs.iter().zip(&parts_for_rerun) {
        claims::ledger::rerun_first(&defs, part)
            .map_err(|e| bad_input(anyhow!("claims-merge: {}: {e}", d.display())))?;
    }
    let ledger = claims::evaluate(&defs, &merged).map_err(|e| internal(anyhow!(e)))?;
    write_ledger(out, &merged, Some(&ledger), true)?;
    print_ledger(&ledger);
    say!(
        "{}merged {} shards into {}/claims.json",
        if merged.spec.quick { "smoke: " } else { "" },
        dirs.len(),
        out.display()
    );
    Ok(0)
}
