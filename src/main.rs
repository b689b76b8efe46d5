//! `neuroctl`: run the papers' experiments from a terminal.
//!
//! Exit codes: 0 success; 2 bad input (unknown scenario or controller, bad
//! `--set`, invalid file); 1 internal error (e.g. an output file could not be
//! written); 3 a run ended in a fault and `--fail-on-fault` was given.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use clap::{Parser, Subcommand};
use neuroctl_sim::io::write_atomic;
use neuroctl_sim::{overrides, RunResult};
use neuroctl_systems::load;
use neuroctl_systems::REGISTRY;

/// The version with the git commit it was built from (`-dirty` when the
/// work tree had uncommitted changes).
pub(crate) const VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), " (", env!("NEUROCTL_GIT_COMMIT"), ")");

#[derive(Parser)]
#[command(
    name = "neuroctl",
    version = VERSION,
    about = "Neural-network adaptive motion control: the papers' plants, controllers and experiments"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// List the built-in scenarios and the controllers.
    List,
    /// Print a scenario fully resolved (every default explicit) as TOML.
    Show {
        /// A built-in scenario name or a TOML file.
        scenario: String,
        /// Override a key, e.g. `--set plant.mass_kg=0.8` (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Fit a model of a rig to its recording (docs/identification.md):
    /// grey-box physical parameters with 95 % intervals, or black-box
    /// ARX/OE; validation on held-out data. Writes DIR/identify.json, the
    /// figure DIR/identify.{svg,png} and (grey-box) DIR/identified.toml, a
    /// scenario with the fitted plant.
    Identify {
        /// The system: maglev or xy-table.
        system: String,
        /// The recording (CSV with a header).
        #[arg(long, value_name = "FILE.csv")]
        data: PathBuf,
        /// The column map: role=column[:unit], e.g.
        /// t=time_s,u=coil_v,y=gap_mm,i=coil_ma (roles t, u, y, i, load).
        #[arg(long, value_name = "MAP")]
        columns: String,
        /// Output directory.
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// The scenario the initial values come from and identified.toml
        /// builds on (default maglev-sine-1hz, xy-circle).
        #[arg(long, value_name = "SCENARIO")]
        base: Option<String>,
        /// Override a key of the base scenario (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// `grey` (the system's physical model, default), `arx:NA,NB,NK`
        /// or `oe:NB,NF,NK`.
        #[arg(long, default_value = "grey", value_name = "MODEL")]
        model: String,
        /// The parameters to fit, comma-separated (default: maglev
        /// force_constant, plus coil_inductance_h,coil_resistance_ohm when
        /// voltage-driven; X-Y kt_nm_per_a,inertia_kg_m2,damping_nm_s_per_rad).
        #[arg(long, value_name = "NAMES")]
        fit: Option<String>,
        /// prediction (default: the stabilized one-step predictor) or simulation.
        #[arg(long, default_value = "prediction")]
        criterion: String,
        /// The last fraction of the window held out for validation.
        #[arg(long, default_value_t = 0.3, value_name = "F")]
        validate_fraction: f64,
        /// The sample time (s), if the data have no time column.
        #[arg(long, value_name = "S")]
        dt_s: Option<f64>,
        /// The part of the record to use, START:END in seconds.
        #[arg(long, value_name = "START:END")]
        window: Option<String>,
        /// none, mean or linear (black-box models; default mean).
        #[arg(long)]
        detrend: Option<String>,
        /// Units per role, e.g. y=mm,i=mA (else from the column names).
        #[arg(long, value_name = "ROLE=UNIT,...")]
        units: Option<String>,
        /// maglev: current-amplifier or voltage (default: the base scenario's).
        #[arg(long)]
        drive: Option<String>,
        /// xy-table: the identified axis, x or y.
        #[arg(long, default_value = "x")]
        axis: String,
    },
    /// Analyse a scenario's sampled linear loop: paper A per axis (spectral
    /// radius, margins, crossovers, least-damped mode;
    /// docs/paper-a-xy-table.md#sampled-loop-analysis), paper B the PID
    /// baseline's design and its stability at each gap
    /// (docs/paper-b-maglev.md#pid-baseline-design).
    Design {
        /// A built-in scenario name or a TOML file.
        scenario: String,
        /// Override a key (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Print the analysis as JSON.
        #[arg(long)]
        json: bool,
        /// Also write Bode, Nyquist and pole-zero figures (SVG and PNG) of
        /// the loop at every operating point into DIR.
        #[arg(long, value_name = "DIR")]
        plots: Option<PathBuf>,
    },
    /// Write the loop's linear models at one operating point (continuous
    /// plant, sampled plant, open and closed loop) as JSON that
    /// python-control and MATLAB load in one line.
    Linearize {
        /// A built-in scenario name or a TOML file.
        scenario: String,
        /// The operating point: `gap_mm=4` (maglev; default the design
        /// gap), `axis=x` or `axis=y` (X-Y table; default x).
        #[arg(long, value_name = "KEY=VALUE")]
        at: Vec<String>,
        /// Override a key (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// The JSON file to write (default: standard output).
        #[arg(long, value_name = "FILE.json")]
        out: Option<PathBuf>,
    },
    /// Draw the standard figures of a run folder (result.json and
    /// trace.csv) or a sweep folder (sweep.json) into DIR/figures/.
    Plot {
        /// The folder `neuroctl run`, `rt` or `sweep` wrote.
        dir: PathBuf,
    },
    /// Run every paper experiment with each of its controllers, in parallel,
    /// and write results.json, traces, figures and the report.
    Reproduce {
        /// Output directory.
        #[arg(long, default_value = "neuroctl-out")]
        out: PathBuf,
        /// Which paper: a, b or all.
        #[arg(long, default_value = "all", value_parser = ["a", "b", "all"])]
        paper: String,
        /// Worker threads (default: all cores).
        #[arg(long)]
        jobs: Option<usize>,
        /// Shortened scenarios (smoke tests): same files, smaller numbers.
        #[arg(long)]
        quick: bool,
    },
    /// Measure the per-step cost of every controller and plant, and the
    /// whole-experiment throughput (medians after warm-up; never a test).
    Bench {
        /// Print JSON: {"benches": [{name, unit, median, min, max, iterations}]}.
        #[arg(long)]
        json: bool,
        /// Only the benches whose name contains this.
        #[arg(long)]
        filter: Option<String>,
    },
    /// Monte Carlo or grid study over scenario keys, in parallel; writes
    /// DIR/sweep.json, DIR/sweep.csv and DIR/figures/.
    Sweep {
        /// A built-in scenario name or a TOML file.
        scenario: String,
        /// The controller (default: the scenario's).
        #[arg(long)]
        controller: Option<String>,
        /// KEY=DIST with DIST uniform:LO:HI, normal:MEAN:SD, scale:LO:HI or
        /// list:A,B,C; K1+K2=DIST applies one draw to several keys (repeatable).
        #[arg(long = "vary", value_name = "KEY=DIST", required = true)]
        vary: Vec<String>,
        /// A fixed override for every sample (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Number of random samples.
        #[arg(long, default_value_t = 100, conflicts_with = "grid")]
        samples: usize,
        /// The Cartesian grid of every `list:` (all --vary must be lists).
        #[arg(long)]
        grid: bool,
        /// The sweep seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Worker threads (default: all cores).
        #[arg(long)]
        jobs: Option<usize>,
        /// Output directory.
        #[arg(long, default_value = "neuroctl-out/sweep")]
        out: PathBuf,
        /// Run only the I-th of N slices, e.g. 0/4 (join with sweep-merge).
        #[arg(long, value_name = "I/N")]
        shard: Option<String>,
        /// Finish an interrupted sweep in --out (same arguments): keep the
        /// samples in DIR/samples.jsonl and run only the others.
        #[arg(long)]
        resume: bool,
    },
    /// The claims ledger: every testable claim of both papers, Monte Carlo
    /// over seeds and the priors of what the papers leave unknown (paired
    /// across the controllers of a comparison); writes DIR/claims.json,
    /// DIR/draws.json and DIR/figures/.
    Claims {
        /// Which paper: a, b or all.
        #[arg(long, default_value = "all", value_parser = ["a", "b", "all"])]
        paper: String,
        /// Draws per study (default 64; 4 with --quick).
        #[arg(long)]
        samples: Option<usize>,
        /// The ledger seed.
        #[arg(long, default_value_t = neuroctl_ledger::DEFAULT_SEED)]
        seed: u64,
        /// Worker threads (default: all cores).
        #[arg(long)]
        jobs: Option<usize>,
        /// Run only the I-th of N slices of the draws, e.g. 0/4 (join with claims-merge).
        #[arg(long, value_name = "I/N")]
        shard: Option<String>,
        /// Output directory.
        #[arg(long, default_value = "neuroctl-out/claims")]
        out: PathBuf,
        /// Shortened scenarios and a handful of draws (smoke tests).
        #[arg(long)]
        quick: bool,
        /// Print the `neuroctl run` command of one run of the ledger
        /// (PAPER/STUDY/VARIANT/INDEX, e.g. b/positioning/pid/3) and exit.
        #[arg(long, value_name = "PAPER/STUDY/VARIANT/INDEX")]
        show_run: Option<String>,
        /// Only these claims (and the studies they use), e.g. --claims B4,B5.
        #[arg(long, value_delimiter = ',', value_name = "ID,...")]
        claims: Vec<String>,
        /// Judge the claims on an identified plant: DIR/identified.toml of
        /// `neuroctl identify` (with its DIR/identify.json). Only the studies
        /// of its system run; the priors on the identified keys become
        /// normal(value, standard error); the calibration is off.
        #[arg(long, value_name = "DIR/identified.toml")]
        plant: Option<PathBuf>,
    },
    /// Join the draws of sharded `claims` runs and evaluate the ledger.
    ClaimsMerge {
        /// The shards' output directories.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Output directory of the merged ledger.
        #[arg(long, default_value = "neuroctl-out/claims")]
        out: PathBuf,
    },
    /// Join the outputs of sharded sweeps into one.
    SweepMerge {
        /// The shards' output directories.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Output directory of the merged sweep.
        #[arg(long, default_value = "neuroctl-out/sweep")]
        out: PathBuf,
    },
    /// Package a controller (rbf-pid, pid, rrnn-smc) as an FMI 2.0
    /// co-simulation FMU, with the shared library built into neuroctl from
    /// the same sources (or --lib).
    Fmu {
        /// rbf-pid, pid or rrnn-smc.
        controller: String,
        /// The .fmu file to write.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Change a parameter's start value, e.g. `--set gains.kp=5` (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Another shared library (default: the one embedded in neuroctl;
        /// without one, libneuroctl_fmu.so next to neuroctl).
        #[arg(long, value_name = "PATH")]
        lib: Option<PathBuf>,
        /// Print the FMU's variables instead of writing it.
        #[arg(long)]
        list: bool,
    },
    /// Run one experiment; write DIR/result.json and DIR/trace.csv.
    Run {
        /// A built-in scenario name or a TOML file.
        scenario: String,
        /// The controller (default: the scenario's `meta.controller`).
        #[arg(long)]
        controller: Option<String>,
        /// Override a key, e.g. `--set plant.mass_kg=0.8` (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Seed of the run's noise (default: the scenario's `sim.seed`).
        #[arg(long)]
        seed: Option<u64>,
        /// Output directory.
        #[arg(long, default_value = "neuroctl-out/run")]
        out: PathBuf,
        /// Exit with code 3 when the run ends in a fault.
        #[arg(long)]
        fail_on_fault: bool,
        /// Also draw the run's standard figures into DIR/figures/.
        #[arg(long)]
        plot: bool,
        /// `csv`: write DIR/trace.csv, streamed while the run goes; `none`:
        /// only DIR/result.json (the metrics are the same).
        #[arg(long, default_value = "csv", value_parser = ["csv", "none"])]
        trace: String,
    },
    /// Run a controller in real time (one sample per period, SCHED_FIFO when
    /// permitted) against a rig; write DIR/result.json (with metrics.timing),
    /// DIR/trace.csv (with timing columns) and DIR/figures/timing.png.
    Rt {
        /// A built-in scenario name or a TOML file.
        scenario: String,
        /// The controller (default: the scenario's `meta.controller`).
        #[arg(long)]
        controller: Option<String>,
        /// `sim` (the simulated rig, in process) or `udp://HOST:PORT` (a rig process).
        #[arg(long, value_name = "udp://HOST:PORT|sim")]
        rig: String,
        /// Override a key (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Seed (default: the scenario's `sim.seed`).
        #[arg(long)]
        seed: Option<u64>,
        /// Run length in seconds (sets `sim.duration_s`; shorter than the
        /// scenario allows, the run is cut and its windowed metrics are null).
        #[arg(long, value_name = "S")]
        duration: Option<f64>,
        /// On a missed deadline or a lost measurement: end the run, hold the
        /// last command, or skip the slot.
        #[arg(long, default_value = "halt", value_parser = ["halt", "hold", "skip"])]
        on_overrun: String,
        /// Under hold or skip: end the run after more than N deadline misses
        /// within one second (default: 5 % of a second's samples, 50 at 1 kHz).
        #[arg(long, value_name = "N")]
        max_misses: Option<u32>,
        /// End the run after N rejected measurements in a row (non-finite,
        /// out of the rig's range, replayed).
        #[arg(long, default_value_t = 2, value_name = "N")]
        max_rejects: u32,
        /// Wait this long for the rig process to answer (s).
        #[arg(long, default_value_t = 5.0, value_name = "S")]
        connect_timeout: f64,
        /// Do not ask for SCHED_FIFO and mlockall.
        #[arg(long)]
        no_rt_priority: bool,
        /// Output directory.
        #[arg(long, default_value = "neuroctl-out/rt")]
        out: PathBuf,
        /// Exit with code 3 when the run ends in a fault.
        #[arg(long)]
        fail_on_fault: bool,
    },
    /// Serve a scenario's simulated rig over UDP for `neuroctl rt`: one
    /// measurement per command packet (the protocol: docs/realtime.md).
    Rig {
        /// A built-in scenario name or a TOML file.
        scenario: String,
        /// Address to listen on, e.g. 127.0.0.1:5000 (port 0: any free port;
        /// the chosen address is printed).
        #[arg(long, value_name = "HOST:PORT")]
        listen: String,
        /// Override a key (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Seed (default: the scenario's `sim.seed`).
        #[arg(long)]
        seed: Option<u64>,
        /// Exit after the first session.
        #[arg(long)]
        once: bool,
        /// Write the safe command and end a session after this long without
        /// a packet (0: never).
        #[arg(long, default_value_t = 1000, value_name = "MS")]
        watchdog_ms: u64,
        /// Do not ask for SCHED_FIFO and mlockall.
        #[arg(long)]
        no_rt_priority: bool,
    },
}

#[macro_use]
mod output;
mod args;
mod claims_cmd;
mod design_cmd;
mod fmu_cmd;
mod identify_cmd;
mod linearize_cmd;
mod outdir;
mod plot_cmd;
mod progress;
mod reproduce;
mod rt_cmd;
mod signals;
mod sweep_cmd;

/// An error with its exit code.
pub(crate) struct Failure {
    code: u8,
    error: anyhow::Error,
}

pub(crate) fn bad_input(e: impl Into<anyhow::Error>) -> Failure {
    Failure { code: 2, error: e.into() }
}

pub(crate) fn internal(e: impl Into<anyhow::Error>) -> Failure {
    Failure { code: 1, error: e.into() }
}

fn main() -> ExitCode {
    signals::install();
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            if !e.use_stderr() {
                // --help, --version: the full text on stdout.
                let _ = e.print();
                return ExitCode::from(0);
            }
            // A bad argument: one line (the error and its tip; the usage
            // is one `--help` away), control characters escaped.
            use std::io::Write;
            let _ = writeln!(std::io::stderr(), "{}", one_line_clap_error(&e.render().to_string()));
            return ExitCode::from(2);
        }
    };
    match dispatch(cli) {
        Ok(code) => ExitCode::from(code),
        Err(f) => {
            // One line, whatever the error's text holds.
            use std::io::Write;
            let _ = writeln!(std::io::stderr(), "error: {}", neuroctl_sim::error::escape(&format!("{:#}", f.error)));
            ExitCode::from(f.code)
        }
    }
}

fn dispatch(cli: Cli) -> Result<u8, Failure> {
    match cli.command {
        Command::List => {
            list();
            Ok(0)
        }
        Command::Show { scenario, set } => {
            let ov = parse_overrides(&set)?;
            let s = load(&scenario, &ov).map_err(bad_input)?;
            say_raw!("{}", s.to_toml());
            Ok(0)
        }
        Command::Reproduce { out, paper, jobs, quick } => reproduce::run(&out, &paper, jobs, quick),
        Command::Sweep { scenario, controller, vary, set, samples, grid, seed, jobs, out, shard, resume } => {
            sweep_cmd::run(sweep_cmd::SweepArgs {
                scenario,
                controller,
                vary,
                set,
                samples,
                grid,
                seed,
                jobs,
                out,
                shard,
                resume,
            })
        }
        Command::SweepMerge { dirs, out } => sweep_cmd::merge(&dirs, &out),
        Command::Identify {
            system,
            data,
            columns,
            out,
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
        } => identify_cmd::run(identify_cmd::IdentifyArgs {
            system,
            data,
            columns,
            out,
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
        }),
        Command::Fmu { controller, out, set, lib, list } => {
            fmu_cmd::run(&controller, out.as_deref(), &set, lib.as_deref(), list)
        }
        Command::Claims { paper, samples, seed, jobs, shard, out, quick, show_run, claims, plant } => {
            claims_cmd::run(claims_cmd::ClaimsArgs {
                paper,
                samples,
                seed,
                jobs,
                shard,
                out,
                quick,
                show_run,
                claims,
                plant,
            })
        }
        Command::ClaimsMerge { dirs, out } => claims_cmd::merge(&dirs, &out),
        Command::Bench { json, filter } => {
            let results = neuroctl_systems::bench::run_benches(filter.as_deref(), &Default::default());
            if results.is_empty() {
                return Err(bad_input(anyhow::anyhow!("no bench matches --filter {}", filter.unwrap_or_default())));
            }
            if json {
                let v = serde_json::json!({ "benches": results });
                say!("{}", serde_json::to_string_pretty(&v).map_err(internal)?);
            } else {
                say!("{:<32} {:>14} {:>14} {:>14} {:>10}  unit", "bench", "median", "min", "max", "iters");
                for r in &results {
                    say!(
                        "{:<32} {:>14.1} {:>14.1} {:>14.1} {:>10}  {}",
                        r.name,
                        r.median,
                        r.min,
                        r.max,
                        r.iterations,
                        r.unit
                    );
                }
            }
            Ok(0)
        }
        Command::Design { scenario, set, json, plots } => {
            design_cmd::run(design_cmd::DesignArgs { scenario, set, json, plots })
        }
        Command::Linearize { scenario, at, set, out } => {
            linearize_cmd::run(linearize_cmd::LinearizeArgs { scenario, set, at, out })
        }
        Command::Plot { dir } => plot_cmd::run(&dir),
        Command::Rt {
            scenario,
            controller,
            rig,
            set,
            seed,
            duration,
            on_overrun,
            max_misses,
            max_rejects,
            connect_timeout,
            no_rt_priority,
            out,
            fail_on_fault,
        } => rt_cmd::rt(rt_cmd::RtArgs {
            scenario,
            controller,
            rig,
            set,
            seed,
            duration,
            on_overrun,
            max_misses,
            max_rejects,
            connect_timeout,
            no_rt_priority,
            out,
            fail_on_fault,
        }),
        Command::Rig { scenario, listen, set, seed, once, watchdog_ms, no_rt_priority } => {
            rt_cmd::rig(rt_cmd::RigArgs { scenario, listen, set, seed, once, watchdog_ms, no_rt_priority })
        }
        Command::Run { scenario, controller, set, seed, out, fail_on_fault, plot, trace } => {
            let ov = parse_overrides(&set)?;
            let mut s = load(&scenario, &ov).map_err(bad_input)?;
            if let Some(seed) = seed {
                s.set_seed(seed);
            }
            let name = controller.unwrap_or_else(|| s.meta().controller.clone());
            if s.system().controller(&name).is_none() {
                return Err(bad_input(neuroctl_sim::run::unknown_controller(&s, &name)));
            }
            prepare_out(&out).map_err(internal)?;
            let started = std::time::Instant::now();
            let with_csv = trace == "csv";
            let (result, trace) = if with_csv {
                // The trace is formatted and written while the run goes.
                let trace_path = out.join("trace.csv");
                let (result, trace, written) =
                    neuroctl_sim::run::run_with_csv(&s, Some(&name), &trace_path).map_err(bad_input)?;
                written.with_context(|| format!("cannot write {}", trace_path.display())).map_err(internal)?;
                (result, trace)
            } else {
                neuroctl_sim::run(&s, Some(&name)).map_err(bad_input)?
            };
            let wall = started.elapsed().as_secs_f64();
            write_result(&out, &result).map_err(internal)?;
            // The time actually simulated: a faulted run ends early.
            let simulated_s = trace.len() as f64 * s.sim().dt_s;
            print_summary(&result, wall, simulated_s, &out, with_csv);
            if plot {
                let faulted = result.status == "fault";
                let names = plot_cmd::write_run_figures(
                    &out,
                    s.system().name,
                    &result.scenario,
                    &result.controller,
                    result.seed,
                    faulted,
                    &trace,
                )
                .map_err(internal)?;
                say!("  figures: {}/figures/{{{}}}.svg|png", out.display(), names.join(","));
            }
            Ok(if fail_on_fault && result.status == "fault" { 3 } else { 0 })
        }
    }
}

/// clap's multi-line error as one line: its lines but the usage and the
/// pointer to `--help`, joined with "; ".
fn one_line_clap_error(text: &str) -> String {
    let kept: Vec<&str> = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with("Usage:") && !l.starts_with("For more information"))
        .collect();
    neuroctl_sim::error::escape(&kept.join("; "))
}

/// The largest JSON input (`sweep-merge`, `claims-merge`): 1 GiB.
pub(crate) const MAX_JSON_BYTES: u64 = 1 << 30;

/// The text of a JSON input file, read with [`MAX_JSON_BYTES`] as the limit.
pub(crate) fn read_json_text(p: &Path) -> Result<String, Failure> {
    let bytes = neuroctl_sim::read_limited(p, MAX_JSON_BYTES)
        .map_err(|e| bad_input(anyhow::anyhow!("cannot read {}: {e}", p.display())))?;
    String::from_utf8(bytes).map_err(|_| bad_input(anyhow::anyhow!("{}: not UTF-8 text", p.display())))
}

pub(crate) fn parse_overrides(set: &[String]) -> Result<Vec<(String, String)>, Failure> {
    set.iter().map(|a| overrides::split(a).map_err(bad_input)).collect()
}

fn list() {
    say!("Scenarios (built in; `neuroctl show NAME` prints one):");
    for (name, text) in REGISTRY.builtins() {
        let title = neuroctl_sim::Scenario::parse(&REGISTRY, name, text, &[])
            .map(|s| s.meta().title.clone())
            .unwrap_or_else(|e| format!("(invalid: {e})"));
        say!("  {name:<22} {title}");
    }
    say!();
    say!("Controllers:");
    for sys in neuroctl_systems::REGISTRY.systems() {
        for c in sys.controllers {
            say!("  {:<22} [{}] {}", c.name, sys.name, c.summary);
        }
    }
}

/// Clears what an earlier `run` wrote into `dir` and creates it.
fn prepare_out(dir: &Path) -> anyhow::Result<()> {
    outdir::clear(dir, outdir::RUN).with_context(|| format!("cannot clear {}", dir.display()))?;
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))
}

pub(crate) fn write_outputs(dir: &Path, result: &RunResult, trace: &neuroctl_sim::Trace) -> anyhow::Result<()> {
    prepare_out(dir)?;
    let trace_path = dir.join("trace.csv");
    write_atomic(&trace_path, |w| trace.write_csv(w))
        .with_context(|| format!("cannot write {}", trace_path.display()))?;
    write_result(dir, result)
}

/// Writes DIR/result.json atomically.
fn write_result(dir: &Path, result: &RunResult) -> anyhow::Result<()> {
    let json = serde_json::to_string_pretty(result).context("serializing result.json")?;
    let result_path = dir.join("result.json");
    write_atomic(&result_path, |w| {
        w.write_all(json.as_bytes())?;
        w.write_all(b"\n")
    })
    .with_context(|| format!("cannot write {}", result_path.display()))?;
    Ok(())
}

fn fmt_opt(v: Option<f64>) -> String {
    v.map(|x| format!("{x:.5}")).unwrap_or_else(|| "N/A".into())
}

/// The first line of `run`'s summary: the run's status and, for paper B's
/// runs, what was held — "4 of 7 levels held; lost: 3, 2, 1 mm" or "sine
/// held" — since a run without a fault (`status` "ok") can still lose levels.
pub(crate) fn headline(r: &RunResult) -> String {
    let m = &r.metrics;
    let run = if r.status == "ok" { "no fault".to_string() } else { r.status.to_string() };
    let held = if let Some(levels) = m.get("levels").and_then(|l| l.as_array()) {
        let lost: Vec<String> =
            levels.iter().filter(|l| l["status"] != "ok").map(|l| l["gap_mm"].to_string()).collect();
        let n = levels.len();
        let mut s = format!("{} of {n} level{} held", n - lost.len(), if n == 1 { "" } else { "s" });
        if !lost.is_empty() {
            s.push_str(&format!("; lost: {} mm", lost.join(", ")));
        }
        Some(s)
    } else if m.get("freq_hz").is_some() {
        Some(if m["status"] == "ok" { "sine held".to_string() } else { "sine lost".to_string() })
    } else {
        None
    };
    match held {
        Some(h) => format!("{} with {} (seed {}): {h} ({run})", r.scenario, r.controller, r.seed),
        None => format!("{} with {} (seed {}): {}", r.scenario, r.controller, r.seed, r.status),
    }
}

fn print_summary(r: &RunResult, wall_s: f64, sim_s: f64, out: &Path, with_trace: bool) {
    say!("{}", headline(r));
    if let Some(f) = &r.fault {
        say!("  fault: {f}");
    }
    let m = &r.metrics;
    if let Some(levels) = m.get("levels").and_then(|l| l.as_array()) {
        say!(
            "  {:>8}  {:>22}  {:>9}  {:>8}  {:>9}  {:>10}  {:>11}  status",
            "gap (mm)",
            "ss max sq err (mm²)",
            "overshoot",
            "rise",
            "settling",
            "IAE",
            "ISE"
        );
        say!("  {:>8}  {:>22}  {:>9}  {:>8}  {:>9}  {:>10}  {:>11}", "", "", "(%)", "(s)", "(s)", "(mm·s)", "(mm²·s)");
        for l in levels {
            let reason = l.get("reason").and_then(|v| v.as_str()).unwrap_or("");
            let f = |k: &str, d: usize| l[k].as_f64().map(|x| format!("{x:.d$}")).unwrap_or_else(|| "N/A".into());
            let ise = l["ise"].as_f64().map(|x| format!("{x:.3e}")).unwrap_or_else(|| "N/A".into());
            say!(
                "  {:>8}  {:>22}  {:>9}  {:>8}  {:>9}  {:>10}  {:>11}  {} {}",
                l["gap_mm"],
                fmt_opt(l["ss_max_sq_err_mm2"].as_f64()),
                f("overshoot_pct", 1),
                f("rise_time_s", 3),
                f("settling_time_s", 3),
                f("iae", 4),
                ise,
                l["status"].as_str().unwrap_or(""),
                reason
            );
        }
    } else if m.get("mean_um").is_some() {
        match m["rate_set"].as_str() {
            Some(rates) if rates != "none" => say!("  contour error (µm), eqs. 70–71, network rates: {rates}"),
            _ => say!("  contour error (µm), eqs. 70–71"),
        }
        say!("  {:>10} {:>10} {:>10} {:>10} {:>10}", "mean", "std", "max", "rms x", "rms y");
        let v = |k: &str| m[k].as_f64().map(|x| format!("{x:.3}")).unwrap_or_else(|| "N/A".into());
        say!(
            "  {:>10} {:>10} {:>10} {:>10} {:>10}",
            v("mean_um"),
            v("std_um"),
            v("max_um"),
            v("rms_x_um"),
            v("rms_y_um")
        );
        let f = |k: &str, d: usize| m[k].as_f64().map(|x| format!("{x:.d$}")).unwrap_or_else(|| "N/A".into());
        say!(
            "  start max {} µm; saturated x {} y {}; ‖Φ‖ end x {} y {} A; Ĥ range x {} y {} A",
            f("max_start_um", 3),
            f("saturated_frac_x", 4),
            f("saturated_frac_y", 4),
            f("phi_norm_end_x", 3),
            f("phi_norm_end_y", 3),
            f("h_hat_range_x", 3),
            f("h_hat_range_y", 3)
        );
        if let Some(c) = m["cycle_mean_um"].as_array().filter(|c| c.len() > 1) {
            let c: Vec<String> = c.iter().map(|v| v.as_f64().map(|x| format!("{x:.3}")).unwrap_or_default()).collect();
            say!("  mean per cycle (µm): {}", c.join(", "));
        }
    } else if let Some(f) = m.get("freq_hz") {
        say!(
            "  sine {} Hz: ss max sq err = {} mm² over {} periods ({})",
            f,
            fmt_opt(m["ss_max_sq_err_mm2"].as_f64()),
            m["periods"],
            m["reason"].as_str().unwrap_or(m["status"].as_str().unwrap_or(""))
        );
    }
    let files = if with_trace { "result.json and trace.csv" } else { "result.json" };
    say!("  {sim_s:.1} s simulated in {wall_s:.3} s; wrote {}/{files}", out.display());
}
