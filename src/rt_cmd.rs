//! `neuroctl rt` (a controller in real time against a rig) and `neuroctl rig`
//! (the simulated rig as a UDP process); the work is in `neuroctl_rt`.

use std::io::Write;
use std::net::UdpSocket;
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::time::Instant;

use anyhow::{anyhow, Context};
use neuroctl_report::figures::{render_png, render_svg, Figure, Panel, Series, Style};
use neuroctl_rt::guard::MAX_MAX_REJECTS;
use neuroctl_rt::runner::{MAX_MAX_MISSES, TIMING_COLUMNS};
use neuroctl_rt::{os, server, Policy, RigSpec, RtOptions};
use neuroctl_sim::io::write_atomic;
use neuroctl_sim::{Scenario, Trace};
use neuroctl_systems::load;

use crate::{bad_input, internal, parse_overrides, Failure};

/// `neuroctl rt`'s arguments.
pub(crate) struct RtArgs {
    pub scenario: String,
    pub controller: Option<String>,
    pub rig: String,
    pub set: Vec<String>,
    pub seed: Option<u64>,
    pub duration: Option<f64>,
    pub on_overrun: String,
    pub max_misses: Option<u32>,
    pub max_rejects: u32,
    pub connect_timeout: f64,
    pub no_rt_priority: bool,
    pub out: PathBuf,
    pub fail_on_fault: bool,
}

/// The longest `--connect-timeout` (one hour).
const MAX_CONNECT_TIMEOUT_S: f64 = 3600.0;

fn scenario(spec: &str, set: &[String], seed: Option<u64>, duration: Option<f64>) -> Result<Scenario, Failure> {
    let mut ov = parse_overrides(set)?;
    if let Some(d) = duration {
        ov.push(("sim.duration_s".into(), format!("{d:?}")));
    }
    let mut s = load(spec, &ov).map_err(bad_input)?;
    if let Some(seed) = seed {
        s.set_seed(seed);
    }
    Ok(s)
}

/// The scenario of `rt --duration D`: made D long when it accepts that;
/// when it refuses a D shorter than its own duration (its metric windows do
/// not fit), the whole scenario, run for D only, with the refusal as the
/// reason its windowed metrics are null.
fn rt_scenario(a: &RtArgs, duration: Option<f64>) -> Result<(Scenario, Option<(f64, String)>), Failure> {
    let Some(d) = duration else { return Ok((scenario(&a.scenario, &a.set, a.seed, None)?, None)) };
    match scenario(&a.scenario, &a.set, a.seed, Some(d)) {
        Ok(s) => Ok((s, None)),
        Err(refused) => {
            let whole = scenario(&a.scenario, &a.set, a.seed, None)?;
            let (full, dt) = (whole.sim().duration_s, whole.sim().dt_s);
            if d >= full {
                return Err(refused);
            }
            if d < dt {
                return Err(bad_input(anyhow!("--duration {d}: shorter than one sample period ({dt} s)")));
            }
            let why = format!("--duration {d} s: {:#}", refused.error);
            Ok((whole, Some((d, why))))
        }
    }
}

pub(crate) fn rt(a: RtArgs) -> Result<u8, Failure> {
    crate::args::rig(&a.rig)?;
    let duration = crate::args::duration(a.duration)?;
    if !(a.connect_timeout.is_finite() && a.connect_timeout > 0.0 && a.connect_timeout <= MAX_CONNECT_TIMEOUT_S) {
        return Err(bad_input(anyhow!(
            "--connect-timeout {}: must be a number of seconds in (0, {MAX_CONNECT_TIMEOUT_S}]",
            neuroctl_sim::error::num(a.connect_timeout)
        )));
    }
    if !(1..=MAX_MAX_REJECTS).contains(&a.max_rejects) {
        return Err(bad_input(anyhow!("--max-rejects {}: must be 1 … {MAX_MAX_REJECTS}", a.max_rejects)));
    }
    let policy = Policy::from_name(&a.on_overrun)
        .ok_or_else(|| bad_input(anyhow!("--on-overrun must be halt, hold or skip, got `{}`", a.on_overrun)))?;
    if let Some(n) = a.max_misses {
        if policy == Policy::Halt {
            return Err(bad_input(anyhow!(
                "--max-misses applies to --on-overrun hold or skip (halt ends the run at the first miss)"
            )));
        }
        if n > MAX_MAX_MISSES {
            return Err(bad_input(anyhow!("--max-misses {n}: at most {MAX_MAX_MISSES} per second")));
        }
    }
    let (s, run_s) = rt_scenario(&a, duration)?;
    let rig = RigSpec::parse(&a.rig).map_err(|e| bad_input(anyhow!(e)))?;
    let controller = a.controller.clone().unwrap_or_else(|| s.meta().controller.clone());
    let opts = RtOptions {
        max_misses: a.max_misses,
        max_rejects: a.max_rejects,
        connect_timeout_s: a.connect_timeout,
        run_s,
        rt_priority: !a.no_rt_priority,
        ..RtOptions::new(rig, policy)
    };
    let stop = crate::reproduce::interrupt_flag();
    let started = Instant::now();
    let run = neuroctl_rt::run(&s, &controller, &opts, stop, &mut |line| eprintln!("rt: {line}"))
        .map_err(|e| bad_input(anyhow!(e)))?;
    let wall = started.elapsed().as_secs_f64();
    for w in &run.warnings {
        eprintln!("warning: {w}");
    }
    for (what, f) in [("SCHED_FIFO", &run.sched_fifo), ("mlockall", &run.mlockall)] {
        if let (false, Some(note)) = (f.on, &f.note) {
            eprintln!("note: {what} off: {note}");
        }
    }
    crate::write_outputs(&a.out, &run.result, &run.trace).map_err(internal)?;
    write_timing_figure(&a.out, &run.trace, s.sim().dt_s * 1e6).map_err(internal)?;
    let ran_s = run.trace.len() as f64 * s.sim().dt_s;
    let m = &run.result.metrics;
    if m.get("windowed").is_some_and(|w| w.is_null()) {
        // No windowed metric to print: say why, not "N/A over 7 periods".
        let r = &run.result;
        say!("{} with {} (seed {}): {}", r.scenario, r.controller, r.seed, r.status);
        if let Some(f) = &r.fault {
            say!("  fault: {f}");
        }
        say!("  metrics: none ({})", m["windowed_reason"].as_str().unwrap_or(""));
        say!("  {ran_s:.3} s run in {wall:.3} s; wrote {}/result.json and trace.csv", a.out.display());
    } else {
        crate::print_summary(&run.result, wall, ran_s, &a.out, true);
    }
    print_timing(&m["timing"]);
    if stop.load(Ordering::Relaxed) {
        return Ok(130);
    }
    Ok(if a.fail_on_fault && run.result.status == "fault" { 3 } else { 0 })
}

fn print_timing(t: &serde_json::Value) {
    let f = |v: &serde_json::Value| v.as_f64().map(|x| format!("{x:.1}")).unwrap_or_else(|| "N/A".into());
    say!("  timing (µs)        {:>8} {:>8} {:>8} {:>8}", "p50", "p99", "p99.9", "max");
    for (label, key) in
        [("wake-up latency", "wake_latency_us"), ("compute", "compute_us"), ("round trip", "round_trip_us")]
    {
        let p = &t[key];
        say!("  {label:<18} {:>8} {:>8} {:>8} {:>8}", f(&p["p50"]), f(&p["p99"]), f(&p["p99.9"]), f(&p["max"]));
    }
    let on = |k: &str| if t[k].as_bool() == Some(true) { "on" } else { "off" };
    let budget = match t["max_misses_per_s"].as_u64() {
        Some(n) => format!(" (budget {n} per second)"),
        None => String::new(),
    };
    say!(
        "  {} deadline misses{budget}: {} late readings, {} lost, {} samples held, {} slots skipped, {} \
         retransmissions; policy {}",
        t["deadline_misses"],
        t["late_samples"],
        t["lost_packets"],
        t["held_samples"],
        t["skipped_slots"],
        t["retransmissions"],
        t["policy"].as_str().unwrap_or(""),
    );
    say!(
        "  {} measurements rejected (limit {} in a row), {} replayed, {} stale, {} malformed packets; \
         SCHED_FIFO {}, mlockall {}; safe command {} {}",
        t["rejected_measurements"],
        t["max_rejects"],
        t["replayed_packets"],
        t["stale_packets"],
        t["rejected_packets"],
        on("sched_fifo"),
        on("mlockall"),
        t["safe_command"],
        if t["safe_command_acknowledged"].as_bool() == Some(true) { "acknowledged" } else { "sent, not acknowledged" },
    );
}

/// Bars per histogram.
const BINS: usize = 60;

/// A histogram panel of one timing column: linear bins up to 1.25 × its
/// p99.9 (the rest counted in the title), log-scaled counts so the tail shows.
fn histogram(title: &str, values: &[f64], color: usize, period_us: f64) -> Panel {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    let (mut x, mut y) = (Vec::new(), Vec::new());
    let mut caption = format!("{title}: no samples");
    if let Some(&max) = v.last() {
        let p = |q: f64| v[(((q / 100.0) * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1];
        let hi = (1.25 * p(99.9)).min(max).max(1e-3);
        let w = hi / BINS as f64;
        let mut counts = [0usize; BINS];
        let mut above = 0;
        for &s in &v {
            if s > hi {
                above += 1;
            } else {
                counts[((s / w) as usize).min(BINS - 1)] += 1;
            }
        }
        for (i, c) in counts.iter().enumerate() {
            x.push((i as f64 + 0.5) * w);
            y.push((1.0 + *c as f64).log10());
        }
        caption = format!(
            "{title}: p50 {:.1}, p99 {:.1}, p99.9 {:.1}, max {:.1} µs ({above} above {:.1} µs; period {:.0} µs)",
            p(50.0),
            p(99.0),
            p(99.9),
            max,
            hi,
            period_us
        );
        return Panel {
            title: caption,
            x_label: "µs".into(),
            y_label: "log10(1 + samples)".into(),
            series: vec![Series { label: title.into(), x, y, color, style: Style::Bars(w) }],
            equal_aspect: false,
        };
    }
    Panel {
        title: caption,
        x_label: "µs".into(),
        y_label: "log10(1 + samples)".into(),
        series: vec![],
        equal_aspect: false,
    }
}

/// DIR/figures/timing.{svg,png}: histograms of the three timing columns.
fn write_timing_figure(dir: &Path, trace: &Trace, period_us: f64) -> anyhow::Result<()> {
    let get = |name: &str| trace.get(name).map(<[f64]>::to_vec).unwrap_or_default();
    let (lat, comp, rtt) = (TIMING_COLUMNS[0].0, TIMING_COLUMNS[1].0, TIMING_COLUMNS[2].0);
    let fig = Figure {
        name: "timing".into(),
        title: "Real-time loop: timing per sample".into(),
        panels: vec![
            histogram("wake-up latency", &get(lat), 1, period_us),
            histogram("compute (controller update)", &get(comp), 2, period_us),
            histogram("round trip (command → measurement)", &get(rtt), 3, period_us),
        ],
        contour_left: false,
    };
    let figs = dir.join("figures");
    std::fs::create_dir_all(&figs).with_context(|| format!("cannot create {}", figs.display()))?;
    let svg = render_svg(&fig).map_err(|e| anyhow!(e))?;
    let p = figs.join("timing.svg");
    write_atomic(&p, |w| w.write_all(svg.as_bytes())).with_context(|| format!("cannot write {}", p.display()))?;
    render_png(&fig, &figs.join("timing.png")).map_err(|e| anyhow!(e))?;
    Ok(())
}

/// `neuroctl rig`'s arguments.
pub(crate) struct RigArgs {
    pub scenario: String,
    pub listen: String,
    pub set: Vec<String>,
    pub seed: Option<u64>,
    pub once: bool,
    pub watchdog_ms: u64,
    pub no_rt_priority: bool,
}

pub(crate) fn rig(a: RigArgs) -> Result<u8, Failure> {
    crate::args::host_port("--listen", &a.listen, 0)?;
    crate::args::watchdog_ms(a.watchdog_ms)?;
    let s = scenario(&a.scenario, &a.set, a.seed, None)?;
    let mut rig = neuroctl_rt::sim_rig::SimRig::new(&s).map_err(|e| bad_input(anyhow!(e)))?;
    let sock = UdpSocket::bind(&a.listen)
        .map_err(|e| bad_input(anyhow!("cannot listen on {}: {e}", neuroctl_sim::error::escape(&a.listen))))?;
    let addr = sock.local_addr().map_err(internal)?;
    if !a.no_rt_priority {
        for r in [os::lock_memory(), os::set_fifo(os::FIFO_PRIORITY)] {
            if let Err(note) = r {
                eprintln!("rig: note: {note}");
            }
        }
    }
    let mut safe = [0.0; neuroctl_rt::protocol::CHANNELS];
    let given = neuroctl_rt::realtime::safe_command_of(&s);
    safe[..given.len()].copy_from_slice(&given);
    let opts = server::ServeOptions { scenario: s.name().into(), safe, watchdog_ms: a.watchdog_ms, once: a.once };
    // Cooperative before the address is announced: a signal from then on
    // ends the serving loop, which writes the safe command.
    let stop = crate::reproduce::interrupt_flag();
    say!("rig: {} ({}, T = {} s) listening on udp://{addr}", s.name(), s.system().name, s.sim().dt_s);
    let _ = std::io::stdout().flush();
    let stats = server::serve(&sock, &mut rig, &opts, stop, &mut |line| eprintln!("rig: {line}")).map_err(internal)?;
    eprintln!(
        "rig: {} sessions, {} commands, {} repeated, {} malformed packets rejected, {} refused, {} out of range, \
         {} watchdog stops",
        stats.sessions,
        stats.commands,
        stats.duplicates,
        stats.rejected,
        stats.refused,
        stats.out_of_range,
        stats.watchdog
    );
    if stop.load(Ordering::Relaxed) {
        eprintln!("rig: interrupted");
        return Ok(130);
    }
    Ok(0)
}
