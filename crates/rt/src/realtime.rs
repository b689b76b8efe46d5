//! `neuroctl rt` end to end: the scenario's controller side, a rig, the
//! timed loop in its own thread (SCHED_FIFO and locked memory when
//! permitted), the safe command, then the trace, the metrics and the timing
//! statistics.
//!
//! **Metrics of a run that did not cover its scenario.** The system's
//! metrics are windows of the whole run (the last whole sine periods, the
//! contour, each positioning hold). A run that stopped early (a fault, an
//! overload, Ctrl-C) or was asked to be shorter than the scenario's
//! `sim.duration_s` ([`RtOptions::run_s`]) has none: `metrics` then holds
//! `windowed: null`, `windowed_reason` (why, with `stopped at t = … s`),
//! `stopped_at_s`, and the timing, which is measured whatever the length.

use std::sync::atomic::AtomicBool;

use neuroctl_sim::trace::{Status, Trace};
use neuroctl_sim::{RunResult, Scenario};
use serde_json::{json, Value};

use crate::guard::{GuardConfig, DEFAULT_MAX_REJECTS, MAX_MAX_REJECTS};
use crate::os;
use crate::protocol::CHANNELS;
use crate::rig::{RigCounters, RigIo};
use crate::runner::{
    col, default_max_misses, run_loop, Buffers, LoopConfig, LoopEnd, Policy, MAX_MAX_MISSES, TIMING_COLUMNS,
};
use crate::sim_rig::SimRig;
use crate::systems::{self, ControlSide};
use crate::udp::UdpRig;
use crate::udp::DEFAULT_CONNECT_TIMEOUT_S;

/// Where the rig is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RigSpec {
    /// The simulated rig, in the loop's thread.
    Sim,
    /// A rig process at `HOST:PORT`.
    Udp(String),
}

impl RigSpec {
    /// `sim` or `udp://HOST:PORT`.
    pub fn parse(s: &str) -> Result<Self, String> {
        if s == "sim" {
            Ok(Self::Sim)
        } else if let Some(addr) = s.strip_prefix("udp://") {
            if addr.rsplit_once(':').is_some_and(|(h, p)| !h.is_empty() && p.parse::<u16>().is_ok()) {
                Ok(Self::Udp(addr.to_string()))
            } else {
                Err(format!("--rig udp://HOST:PORT needs a host and a port, got `{s}`"))
            }
        } else {
            Err(format!("--rig must be `sim` or `udp://HOST:PORT`, got `{s}`"))
        }
    }

    fn describe(&self) -> String {
        match self {
            Self::Sim => "sim".into(),
            Self::Udp(a) => format!("udp://{a}"),
        }
    }
}

/// How to run.
#[derive(Debug, Clone)]
pub struct RtOptions {
    /// The rig.
    pub rig: RigSpec,
    /// The overrun policy.
    pub policy: Policy,
    /// Under `hold` and `skip`: the most deadline misses within one second
    /// before the run ends ("overload"); `None`: [`default_max_misses`].
    pub max_misses: Option<u32>,
    /// Consecutive rejected measurements that end the run ([`crate::guard`]).
    pub max_rejects: u32,
    /// How long to wait for a rig process to answer HELLO (s).
    pub connect_timeout_s: f64,
    /// Run this long (s) instead of the scenario's `sim.duration_s`, with
    /// the reason the scenario could not be made this long (its windowed
    /// metrics are then `null` with that reason); `None`: the whole scenario.
    pub run_s: Option<(f64, String)>,
    /// Ask for SCHED_FIFO and mlockall.
    pub rt_priority: bool,
    /// Sleep until each slot (false only in tests of the policies).
    pub paced: bool,
}

impl RtOptions {
    /// The defaults with `rig` and `policy`: the default budgets, the
    /// connect timeout, the whole scenario, real-time priority asked, paced.
    pub fn new(rig: RigSpec, policy: Policy) -> Self {
        Self {
            rig,
            policy,
            max_misses: None,
            max_rejects: DEFAULT_MAX_REJECTS,
            connect_timeout_s: DEFAULT_CONNECT_TIMEOUT_S,
            run_s: None,
            rt_priority: true,
            paced: true,
        }
    }
}

/// Whether a real-time facility was obtained, and the note when not.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Facility {
    /// Obtained.
    pub on: bool,
    /// Why not (or that it was not asked for).
    pub note: Option<String>,
}

/// A finished real-time run.
#[derive(Debug, Clone)]
pub struct RtRun {
    /// `result.json`: the keys of `neuroctl run`, with `metrics.timing`.
    pub result: RunResult,
    /// The trace: the system's columns, then [`TIMING_COLUMNS`].
    pub trace: Trace,
    /// SCHED_FIFO on the loop's thread.
    pub sched_fifo: Facility,
    /// mlockall.
    pub mlockall: Facility,
    /// The loop's counts.
    pub end: LoopEnd,
    /// The rig client's counts.
    pub counters: RigCounters,
    /// Warnings to print (e.g. the rig runs another scenario).
    pub warnings: Vec<String>,
}

/// Percentiles of one timing column (µs), nearest rank, NaN ignored.
pub fn percentiles(values: &[f64]) -> Value {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return json!({ "p50": null, "p99": null, "p99.9": null, "max": null, "count": 0 });
    }
    v.sort_by(f64::total_cmp);
    let at = |p: f64| {
        let rank = ((p / 100.0) * v.len() as f64).ceil() as usize;
        v[rank.clamp(1, v.len()) - 1]
    };
    json!({ "p50": at(50.0), "p99": at(99.0), "p99.9": at(99.9), "max": v[v.len() - 1], "count": v.len() })
}

/// Runs `scenario` with `controller` in real time against the rig of `opts`.
/// `stop` (set by Ctrl-C) ends the loop with a fault and the safe command;
/// `waiting` gets the one line said while waiting for a rig process.
/// `Err` is bad input or a rig that cannot be reached: nothing ran.
pub fn run(
    scenario: &Scenario,
    controller: &str,
    opts: &RtOptions,
    stop: &AtomicBool,
    waiting: &mut dyn FnMut(&str),
) -> Result<RtRun, String> {
    // A bad controller name is refused before any rig is contacted.
    ControlSide::new(scenario, controller)?;
    let info = systems::info_of(scenario).ok_or("unknown system")?;
    let mut warnings = Vec::new();
    let rig: Box<dyn RigIo + Send> = match &opts.rig {
        RigSpec::Sim => Box::new(SimRig::new(scenario)?),
        RigSpec::Udp(addr) => {
            let r = UdpRig::connect(addr, info, scenario.name(), opts.connect_timeout_s, waiting)?;
            if r.rig_scenario() != scenario.name() {
                warnings.push(format!(
                    "the rig runs scenario `{}`, this controller `{}`: same system and T, check the rest",
                    r.rig_scenario(),
                    scenario.name()
                ));
            }
            Box::new(r)
        }
    };
    let mut run = run_with_rig(scenario, controller, rig, opts, stop)?;
    run.warnings.extend(warnings);
    Ok(run)
}

/// [`run`] with a rig of the caller's (e.g. a DAQ card's, or a test's).
/// `opts.rig` only names it in `metrics.timing.rig`.
pub fn run_with_rig(
    scenario: &Scenario,
    controller: &str,
    mut rig: Box<dyn RigIo + Send + '_>,
    opts: &RtOptions,
    stop: &AtomicBool,
) -> Result<RtRun, String> {
    let mut control = ControlSide::new(scenario, controller)?;
    let system = control.system();
    let sim = scenario.sim();
    let info = systems::info_of(scenario).ok_or("unknown system")?;
    let got = rig.info();
    if (got.system, got.n_command, got.n_measurement) != (info.system, info.n_command, info.n_measurement) {
        return Err(format!("the rig is a {} rig; the scenario is a {} scenario", got.system.name(), system.name()));
    }
    let warnings = Vec::new();
    // As `SimConfig::samples`.
    let scenario_samples = (sim.duration_s / sim.dt_s).round() as usize;
    let samples = match &opts.run_s {
        Some((s, _)) => ((s / sim.dt_s).round() as usize).min(scenario_samples),
        None => scenario_samples,
    };
    if samples == 0 {
        return Err(format!("the run is shorter than one sample period ({} s)", sim.dt_s));
    }
    let rig_info = rig.info();
    let safe = systems::safe_command(system);
    let cfg = LoopConfig {
        samples,
        dt_s: sim.dt_s,
        period_ns: (sim.dt_s * 1e9).round().max(1.0) as u64,
        policy: opts.policy,
        max_misses: opts.max_misses.unwrap_or_else(|| default_max_misses(sim.dt_s)).min(MAX_MAX_MISSES),
        guard: GuardConfig {
            n_measurement: info.n_measurement,
            range: rig_info.measurement_range,
            max_rejects: opts.max_rejects.clamp(1, MAX_MAX_REJECTS),
        },
        safe,
        paced: opts.paced,
    };
    let columns = control.columns();
    let mut buf = Buffers::new(cfg.samples, columns.len());
    let not_asked = || Facility { on: false, note: Some("not asked for (--no-rt-priority)".into()) };
    let mlockall = if opts.rt_priority {
        match os::lock_memory() {
            Ok(()) => Facility { on: true, note: None },
            Err(why) => Facility { on: false, note: Some(why) },
        }
    } else {
        not_asked()
    };
    let (end, sched_fifo) = std::thread::scope(|sc| {
        let h = std::thread::Builder::new()
            .name("neuroctl-rt".into())
            .spawn_scoped(sc, || {
                let fifo = if opts.rt_priority {
                    match os::set_fifo(os::FIFO_PRIORITY) {
                        Ok(()) => Facility { on: true, note: None },
                        Err(why) => Facility { on: false, note: Some(why) },
                    }
                } else {
                    not_asked()
                };
                prefault_stack();
                (run_loop(&mut *rig, &mut control, &cfg, &mut buf, stop), fifo)
            })
            .map_err(|e| format!("cannot start the loop's thread: {e}"))?;
        h.join().map_err(|_| "the loop's thread panicked".to_string())
    })?;
    if mlockall.on {
        os::unlock_memory();
    }
    let stop_result = rig.stop(&safe[..info.n_command]);
    let counters = rig.counters();

    // The trace: the system's columns, then the timing columns.
    let mut all: Vec<(&str, &str)> = columns.to_vec();
    all.extend_from_slice(&TIMING_COLUMNS);
    let mut trace = Trace::new(&all);
    trace.reserve(buf.len());
    for i in 0..buf.len() {
        trace.push(i as f64 * sim.dt_s, buf.row(i));
    }
    if let Some(f) = end.fault.clone() {
        trace.status = f.into();
    }
    // The system's metrics over the samples the controller ran whose
    // command as written is known (a held sample has NaN in the controller's
    // columns; a lost reading leaves the actuator's unknown).
    let mut complete = Trace::new(columns);
    complete.status = trace.status.clone();
    let actuators = control.actuator_columns();
    for i in 0..buf.len() {
        let row = buf.row(i);
        if row[columns.len() + col::HELD] == 0.0 && actuators.iter().all(|&c| !row[c].is_nan()) {
            complete.push(i as f64 * sim.dt_s, &row[..columns.len()]);
        }
    }
    // The windowed metrics exist only for a run that covered its scenario.
    let covered = end.fault.is_none() && buf.len() == scenario_samples;
    let stopped_at_s = match &end.fault {
        Some(f) => f.t_s,
        None => buf.len() as f64 * sim.dt_s,
    };
    let mut metrics = if covered {
        systems::metrics(scenario, controller, &complete)
    } else {
        let why = match (&end.fault, &opts.run_s) {
            (Some(f), _) => format!("the run stopped at t = {stopped_at_s:.3} s: {}", f.reason),
            (None, Some((_, why))) => format!("the run stopped at t = {stopped_at_s:.3} s as asked; {why}"),
            (None, None) => format!("the run stopped at t = {stopped_at_s:.3} s"),
        };
        json!({
            "windowed": null,
            "windowed_reason": format!(
                "{why}; the metric windows need the whole {:.3} s run (sim.duration_s)",
                scenario_samples as f64 * sim.dt_s
            ),
            "stopped_at_s": stopped_at_s,
        })
    };
    let timing_col = |c: usize| -> Vec<f64> { (0..buf.len()).map(|i| buf.row(i)[columns.len() + c]).collect() };
    let range: Vec<Value> = cfg.guard.range[..info.n_measurement]
        .iter()
        .map(|r| if r.is_declared() { json!([r.lo, r.hi]) } else { Value::Null })
        .collect();
    let timing = json!({
        "rig": opts.rig.describe(),
        "policy": opts.policy.name(),
        "period_us": cfg.period_ns as f64 * 1e-3,
        "planned_samples": cfg.samples,
        "samples": buf.len(),
        "stopped_at_s": stopped_at_s,
        "slots": end.slots,
        "wake_latency_us": percentiles(&timing_col(col::LATENCY)),
        "compute_us": percentiles(&timing_col(col::COMPUTE)),
        "round_trip_us": percentiles(&timing_col(col::ROUND_TRIP)),
        "deadline_misses": end.misses,
        "max_misses_per_s": if opts.policy == Policy::Halt { Value::Null } else { json!(cfg.max_misses) },
        "first_miss_sample": end.first_miss,
        "late_samples": end.late,
        "lost_packets": end.lost,
        "stale_packets": counters.stale,
        "rejected_packets": counters.rejected,
        "held_samples": end.held,
        "skipped_slots": end.skipped_slots,
        "retransmissions": end.retransmissions,
        "rejected_measurements": end.rejected,
        "replayed_packets": counters.replayed,
        "first_rejected_sample": end.first_rejected,
        "max_rejects": cfg.guard.max_rejects,
        "reject_rule": end.reject_fault.map(|j| j.rule_name()),
        "measurement_range": range,
        "last_measurement_sample": end.last_reading,
        "sched_fifo": sched_fifo.on,
        "sched_fifo_note": sched_fifo.note,
        "mlockall": mlockall.on,
        "mlockall_note": mlockall.note,
        "safe_command": &safe[..info.n_command],
        "safe_command_sent": stop_result.is_ok(),
        "safe_command_acknowledged": matches!(stop_result, Ok(true)),
    });
    match &mut metrics {
        Value::Object(m) => {
            m.insert("timing".into(), timing);
        }
        other => *other = json!({ "timing": timing }),
    }
    let status = match &trace.status {
        Status::Ok => "ok",
        Status::Fault { .. } => "fault",
    };
    let result = RunResult {
        scenario: scenario.name().into(),
        controller: controller.into(),
        seed: sim.seed,
        status,
        fault: trace.status.fault_message(),
        metrics,
    };
    Ok(RtRun { result, trace, sched_fifo, mlockall, end, counters, warnings })
}

/// Touches 256 KiB of stack so the loop does not page-fault on it.
fn prefault_stack() {
    let mut a = [0u8; 256 * 1024];
    for i in (0..a.len()).step_by(4096) {
        a[i] = 1;
    }
    std::hint::black_box(&a);
}

/// Safe command of the scenario's system (its command channels).
pub fn safe_command_of(scenario: &Scenario) -> Vec<f64> {
    let system = crate::protocol::SystemId::from_name(scenario.system().name);
    let n = systems::info(system, 1.0).map_or(CHANNELS, |i| i.n_command);
    systems::safe_command(system)[..n].to_vec()
}
