//! The timed loop: one controller sample per period T, at absolute times
//! t0 + jT on the monotonic clock, with the overrun policy, the miss budget
//! and the measurement guard.
//!
//! Slot j of the wall clock normally runs sample k = j:
//!
//! ```text
//! sleep until t0 + jT ─ wake (latency) ─ controller (compute) ─ write(k, u_k) ─ read(k+1) (round trip) ─ …
//!                                                                              deadline t0 + (j+1)T
//! ```
//!
//! **Guard.** Every reading is checked before the controller sees it
//! ([`crate::guard`]): a rejected one (non-finite, out of the rig's range, a
//! replay) is not given to the controller, the last command is written
//! again for its sample, and [`crate::guard::GuardConfig::max_rejects`] of
//! them with no accepted reading between end the run with a fault naming
//! the rule, the value and the sample.
//!
//! **Overrun**: the reading of k + 1 did not arrive before the deadline
//! (lost, late, or the rig is gone), or the sample's work ended after it (a
//! late wake-up or a long computation). A lost or out-of-order packet shows
//! as a reading that is not there: the client matches readings by sequence
//! number and drops the others. Then, by policy:
//!
//! - `halt`: the run ends at once with the fault "deadline missed".
//! - `hold`: the controller does not run at sample k + 1; the last command is
//!   written again for it (the rig steps on, the controller's state skips a
//!   sample). The row has NaN in the controller's columns and `held = 1`.
//! - `skip`: the next slot is given up (and any slot whose time has passed):
//!   if the reading was lost, that slot retransmits the command of sample k
//!   (the rig answers a repeat without applying it twice); sample k + 1
//!   runs in the slot after, with its reading. Every sample the rig runs
//!   is a controller sample, so a simulated rig keeps the offline
//!   trajectory, later on the wall clock; a real rig's DAC holds u_k longer.
//!
//! **Miss budget** (`hold`, `skip`): more than [`LoopConfig::max_misses`]
//! deadline misses within any second of wall clock (slots) end the run with
//! "overload": a computer that cannot keep the period degrades the loop a
//! little for a while, not for ever.
//!
//! Whatever the policy, a rig that sent nothing at all (no reading, not
//! even a late one) for two samples in a row in which it had at least half
//! a period to answer, and for at least [`SILENCE_NS`] (20 ms) of wall
//! clock, ends the run with "rig stopped answering"; a rig that refuses the
//! connection (its process is gone) ends it at once. So a dead rig stops
//! the loop within max(2 samples, 20 ms), and a rig process that a loaded
//! computer did not schedule for a few milliseconds does not. Ctrl-C ends it with
//! "interrupted". The caller writes the safe command afterwards, at once.
//!
//! Nothing in [`run_loop`] allocates on its success path: the rows and the
//! miss window are preallocated for the whole run ([`Buffers`]).

use std::sync::atomic::{AtomicBool, Ordering};

use neuroctl_sim::trace::Fault;

use crate::guard::{GuardConfig, Reject};
use crate::os::{now_ns, sleep_until_ns};
use crate::protocol::CHANNELS;
use crate::rig::{Reading, RigError, RigIo};
use crate::systems::{Command, ControlSide};

/// What to do when a sample misses its deadline.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Policy {
    /// End the run with a fault.
    Halt,
    /// Write the last command again for the next sample.
    Hold,
    /// Give up the next slot and run the sample late.
    Skip,
}

impl Policy {
    /// Its name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Halt => "halt",
            Self::Hold => "hold",
            Self::Skip => "skip",
        }
    }

    /// From its name.
    pub fn from_name(s: &str) -> Option<Self> {
        match s {
            "halt" => Some(Self::Halt),
            "hold" => Some(Self::Hold),
            "skip" => Some(Self::Skip),
            _ => None,
        }
    }
}

/// The timing columns appended to the system's columns, per sample row.
pub const TIMING_COLUMNS: [(&str, &str); 7] = [
    ("wake_latency", "us"),
    ("compute", "us"),
    ("round_trip", "us"),
    ("slot", ""),
    ("overrun", ""),
    ("held", ""),
    ("rejected", ""),
];

/// Index of each timing column after the system's columns.
pub mod col {
    /// Actual wake-up − scheduled time (µs); NaN when not paced.
    pub const LATENCY: usize = 0;
    /// The controller update (µs); NaN when held.
    pub const COMPUTE: usize = 1;
    /// Write the command → the next reading received (µs); NaN when it did not arrive in time.
    pub const ROUND_TRIP: usize = 2;
    /// The wall-clock slot j that ran the sample.
    pub const SLOT: usize = 3;
    /// 1 when the sample missed its deadline.
    pub const OVERRUN: usize = 4;
    /// 1 when the last command was held instead of running the controller.
    pub const HELD: usize = 5;
    /// 1 when the sample's reading was rejected by the guard ([`crate::guard`]).
    pub const REJECTED: usize = 6;
}

/// The default miss budget: this fraction of one second's samples (50 at
/// 1 kHz). A rule, not a tuning: the loops are designed for one sample of
/// computation delay, and a held or late sample in twenty on average is a
/// computer that keeps up with occasional hiccups; above it the computer
/// does not keep the period and the run should stop.
pub const DEFAULT_MISS_FRACTION: f64 = 0.05;

/// The default `--max-misses` at sample period `dt_s`: [`DEFAULT_MISS_FRACTION`]
/// of the samples of one second, at least 1.
pub fn default_max_misses(dt_s: f64) -> u32 {
    ((DEFAULT_MISS_FRACTION / dt_s).round() as u32).max(1)
}

/// How the loop runs.
#[derive(Debug, Clone, Copy)]
pub struct LoopConfig {
    /// Samples to run.
    pub samples: usize,
    /// The scenario's sample period T (s): the controller's t_k = k T.
    pub dt_s: f64,
    /// The wall-clock period (ns).
    pub period_ns: u64,
    /// The overrun policy.
    pub policy: Policy,
    /// Under `hold` and `skip`: the most deadline misses allowed within any
    /// one second of slots; one more ends the run ("overload").
    pub max_misses: u32,
    /// The measurement guard.
    pub guard: GuardConfig,
    /// The command written for a sample before the controller ran (a first
    /// reading that is rejected): the system's safe command.
    pub safe: [f64; CHANNELS],
    /// Sleep until each slot and check deadlines on the clock. `false` runs
    /// as fast as possible and counts only readings the rig does not
    /// deliver as overruns: the policies' logic without the wall clock, for
    /// tests.
    pub paced: bool,
}

/// The largest `--max-misses` (per second): the miss window is a fixed
/// array of this many slots, so the loop allocates nothing for it.
pub const MAX_MAX_MISSES: u32 = 1000;

/// The slots of the last misses, a ring of the budget's length.
struct MissWindow {
    at: [u64; MAX_MAX_MISSES as usize],
    len: usize,
    head: usize,
}

impl MissWindow {
    /// Records a miss in `slot`; true when it is the (budget + 1)-th within
    /// `window` slots.
    fn record(&mut self, slot: u64, budget: u32, window: u64) -> bool {
        let budget = (budget.min(MAX_MAX_MISSES)) as usize;
        if budget == 0 {
            return true;
        }
        if self.len < budget {
            self.at[(self.head + self.len) % budget] = slot;
            self.len += 1;
            return false;
        }
        // Full: the oldest of the last `budget` misses is at `head`.
        let exceeded = slot.saturating_sub(self.at[self.head]) < window;
        self.at[self.head] = slot;
        self.head = (self.head + 1) % budget;
        exceeded
    }
}

/// The shortest silence of the rig (wall clock) that counts as "stopped
/// answering": a process that a loaded computer did not run resumes within
/// a scheduler tick or two (4 ms each at the common CONFIG_HZ = 250); five
/// ticks tell it from one that is gone. Unpaced loops count samples only.
pub const SILENCE_NS: u64 = 20_000_000;

/// How long an unpaced read waits for a reading.
const UNPACED_WAIT_NS: u64 = 1_000_000_000;
/// The first slot starts this long after the rig's first reading.
const START_LEAD_NS: u64 = 5_000_000;
/// One second (ns): the miss budget's window.
const SECOND_NS: u64 = 1_000_000_000;

/// The trace rows of a run, allocated and touched before it starts.
#[derive(Debug, Clone)]
pub struct Buffers {
    rows: Vec<f64>,
    width: usize,
    n: usize,
}

impl Buffers {
    /// Room for `samples` rows of `columns` system columns plus the timing columns.
    pub fn new(samples: usize, columns: usize) -> Self {
        let width = columns + TIMING_COLUMNS.len();
        // Written (not just reserved) so every page is mapped before the loop.
        Self { rows: vec![f64::NAN; samples * width], width, n: 0 }
    }

    /// Row i: the system's columns then the timing columns.
    pub fn row(&self, i: usize) -> &[f64] {
        &self.rows[i * self.width..(i + 1) * self.width]
    }

    /// Rows written.
    pub fn len(&self) -> usize {
        self.n
    }

    /// True when no row was written.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Values per row.
    pub fn width(&self) -> usize {
        self.width
    }

    fn row_mut(&mut self, i: usize) -> &mut [f64] {
        &mut self.rows[i * self.width..(i + 1) * self.width]
    }
}

/// How the loop ended and what it counted.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LoopEnd {
    /// The fault that ended it; `None` when every sample ran.
    pub fault: Option<Fault>,
    /// The rule of the rejected reading that ended it (the guard's limit).
    pub reject_fault: Option<Reject>,
    /// Samples that missed their deadline (late or lost readings, late
    /// retransmissions).
    pub misses: u64,
    /// Readings that arrived, but after their deadline.
    pub late: u64,
    /// Readings that did not arrive before their deadline (late or lost).
    pub lost: u64,
    /// Samples whose command was held (after a lost or rejected reading).
    pub held: u64,
    /// Readings rejected by the guard (and replays the rig client refused).
    pub rejected: u64,
    /// The first sample whose reading was rejected.
    pub first_rejected: Option<u64>,
    /// Slots given up under `skip`.
    pub skipped_slots: u64,
    /// Retransmissions under `skip`.
    pub retransmissions: u64,
    /// The last sample whose reading arrived.
    pub last_reading: Option<u64>,
    /// The first sample that missed its deadline.
    pub first_miss: Option<u64>,
    /// Wall-clock slots used.
    pub slots: u64,
}

/// What one exchange (write, then read) gave.
enum Exchange {
    /// The reading, and whether it came after the deadline.
    Reading(Reading, bool),
    /// No reading by the deadline.
    Lost {
        /// The rig sent something (a late reading, another packet): alive.
        heard: bool,
        /// The rig had at least half a period to answer (a loop that is
        /// itself late does not blame the rig).
        had_time: bool,
    },
    /// The rig client refused the reading (a replay).
    Rejected(Reject),
    /// The run ends (with the last command as written, for its row).
    End(Fault, [f64; CHANNELS]),
    /// The reading of the sample after the last one reports a measurement
    /// fault: the offline loop never takes it, so the run is complete.
    Complete([f64; CHANNELS]),
}

const NAN4: [f64; CHANNELS] = [f64::NAN; CHANNELS];
const STOPPED_ANSWERING: &str = "rig stopped answering: nothing received for 2 samples in a row and 20 ms";

#[inline]
fn us(ns: u64) -> f64 {
    ns as f64 * 1e-3
}

/// The loop's position and what it needs between samples.
struct State<'a> {
    cfg: &'a LoopConfig,
    n: u64,
    n_cmd: usize,
    t0: u64,
    k: u64,
    slot: u64,
    last_command: [f64; CHANNELS],
    /// Consecutive exchanges in which the rig had time and sent nothing.
    silent: u32,
    /// When the rig was last heard from (ns).
    heard_ns: u64,
    rejects_in_row: u32,
    misses: MissWindow,
    /// Slots in one second.
    window_slots: u64,
}

impl State<'_> {
    /// The deadline of the current slot (sleeping until it starts when paced).
    #[inline]
    fn enter_slot(&self) -> (u64, f64) {
        if self.cfg.paced {
            let sched = self.t0 + self.slot * self.cfg.period_ns;
            sleep_until_ns(sched);
            (sched + self.cfg.period_ns, us(now_ns().saturating_sub(sched)))
        } else {
            (now_ns() + UNPACED_WAIT_NS, f64::NAN)
        }
    }

    /// Writes `command` for sample `k` and reads sample `expect` by
    /// `deadline`; also returns the round trip (ns).
    #[inline]
    fn exchange(&self, rig: &mut dyn RigIo, k: u64, command: &[f64], expect: u64, deadline: u64) -> (Exchange, u64) {
        let t_s = k as f64 * self.cfg.dt_s;
        let received = rig.counters().received;
        let s0 = now_ns();
        if let Err(e) = rig.write(k, &command[..self.n_cmd]) {
            return (Exchange::End(rig_fault(e, t_s, k), NAN4), 0);
        }
        let res = rig.read(expect, deadline);
        let s1 = now_ns();
        let ex = match res {
            Ok(r) => Exchange::Reading(r, self.cfg.paced && s1 > deadline),
            Err(RigError::Timeout) => Exchange::Lost {
                heard: rig.counters().received != received,
                had_time: !self.cfg.paced || deadline.saturating_sub(s0) >= self.cfg.period_ns / 2,
            },
            Err(RigError::Rejected(j)) => Exchange::Rejected(j),
            Err(RigError::Fault { fault, actuated, after_actuation }) => {
                if after_actuation || expect < self.n {
                    Exchange::End(fault, actuated)
                } else {
                    Exchange::Complete(actuated)
                }
            }
            Err(e) => Exchange::End(rig_fault(e, t_s, k), NAN4),
        };
        (ex, s1 - s0)
    }

    /// Moves past every slot whose time has already come (under `skip`).
    fn resync(&mut self, end: &mut LoopEnd) {
        if self.cfg.paced {
            let current = now_ns().saturating_sub(self.t0) / self.cfg.period_ns;
            if self.slot <= current {
                end.skipped_slots += current + 1 - self.slot;
                self.slot = current + 1;
            }
        }
    }

    /// Counts a missed deadline of sample `k` (in the current slot) and, under
    /// `hold` and `skip`, checks the miss budget: the fault when it is exceeded.
    fn miss(&mut self, end: &mut LoopEnd, k: u64) -> Option<Fault> {
        end.misses += 1;
        end.first_miss.get_or_insert(k);
        let budget = self.cfg.max_misses;
        if self.cfg.policy == Policy::Halt || u64::from(budget) >= self.window_slots {
            return None;
        }
        self.misses.record(self.slot, budget, self.window_slots).then(|| {
            Fault::new(
                format!(
                    "overload: {} deadline misses within 1 s, more than the budget of {budget} (--max-misses)",
                    budget + 1
                ),
                k as f64 * self.cfg.dt_s,
                k as usize,
            )
        })
    }

    /// Notes what a lost reading says of the rig; true when it has now
    /// stopped answering (module docs).
    fn silence(&mut self, heard: bool, had_time: bool) -> bool {
        if heard {
            self.silent = 0;
            self.heard_ns = now_ns();
        } else if had_time {
            self.silent += 1;
        }
        self.silent >= 2 && (!self.cfg.paced || now_ns().saturating_sub(self.heard_ns) >= SILENCE_NS)
    }

    /// A rejected reading of sample `k`: counted; the fault when it reaches
    /// the guard's limit.
    fn reject(&mut self, end: &mut LoopEnd, j: Reject, k: u64) -> Option<Fault> {
        end.rejected += 1;
        end.first_rejected.get_or_insert(k);
        self.rejects_in_row += 1;
        self.silent = 0;
        self.heard_ns = now_ns();
        (self.rejects_in_row >= self.cfg.guard.max_rejects).then(|| {
            end.reject_fault = Some(j);
            Fault::new(self.cfg.guard.fault_reason(&j), k as f64 * self.cfg.dt_s, k as usize)
        })
    }
}

fn rig_fault(e: RigError, t_s: f64, k: u64) -> Fault {
    match e {
        RigError::Fault { fault, .. } => fault,
        e => Fault::new(e.to_string(), t_s, k as usize),
    }
}

fn set_actuated(buf: &mut Buffers, i: usize, columns: &[usize], actuated: &[f64; CHANNELS]) {
    let row = buf.row_mut(i);
    for (ch, &c) in columns.iter().enumerate() {
        row[c] = actuated[ch];
    }
}

/// Runs the timed loop: `rig.start()`, then the samples, to the end or the
/// first fault. Rows go to `buf` (allocated for `cfg.samples` rows of
/// `control`'s columns). The caller writes the safe command afterwards.
pub fn run_loop(
    rig: &mut dyn RigIo,
    control: &mut ControlSide,
    cfg: &LoopConfig,
    buf: &mut Buffers,
    stop: &AtomicBool,
) -> LoopEnd {
    let mut end = LoopEnd::default();
    let ncols = control.columns().len();
    let actuators = control.actuator_columns();
    buf.n = 0;
    let mut reading = match rig.start() {
        Ok(r) => Some(r),
        Err(e) => {
            end.fault = Some(rig_fault(e, 0.0, 0));
            return end;
        }
    };
    end.last_reading = Some(0);
    let mut st = State {
        cfg,
        n: cfg.samples as u64,
        n_cmd: rig.info().n_command.min(CHANNELS),
        t0: now_ns() + START_LEAD_NS,
        k: 0,
        slot: 0,
        last_command: cfg.safe,
        silent: 0,
        heard_ns: now_ns(),
        rejects_in_row: 0,
        misses: MissWindow { at: [0; MAX_MAX_MISSES as usize], len: 0, head: 0 },
        window_slots: (SECOND_NS / cfg.period_ns.max(1)).max(1),
    };
    // The controller does not see a rejected reading: its sample holds the
    // last command (before the first, the safe command).
    let mut hold_next = false;
    let mut rejected = false;
    if let Some(j) = reading.and_then(|r| cfg.guard.check(&r).err()) {
        if let Some(f) = st.reject(&mut end, j, 0) {
            end.fault = Some(f);
            return end;
        }
        (hold_next, rejected) = (true, true);
    }
    while st.k < st.n {
        let (k, t_k) = (st.k, st.k as f64 * cfg.dt_s);
        if stop.load(Ordering::Relaxed) {
            end.fault = Some(Fault::new("interrupted", t_k, k as usize));
            break;
        }
        let (deadline, latency) = st.enter_slot();
        // This sample's command: the controller's, or the last one held.
        let (cmd, compute): (Option<Command>, f64) = match (reading, hold_next) {
            (Some(r), false) => {
                let c0 = now_ns();
                let out = control.update(t_k, k as usize, &r);
                let c1 = now_ns();
                match out {
                    Ok(c) => (Some(c), us(c1 - c0)),
                    Err(f) => {
                        end.fault = Some(f);
                        break;
                    }
                }
            }
            _ => (None, f64::NAN),
        };
        let values = cmd.as_ref().map_or(st.last_command, Command::values);
        let (ex, rtt_ns) = st.exchange(rig, k, &values, k + 1, deadline);
        st.last_command = values;
        let (actuated, next, late, lost_how, reject, ended) = match ex {
            Exchange::Reading(r, late) => match cfg.guard.check(&r) {
                Ok(()) => (r.actuated, Some(r), late, None, None, None),
                Err(j) => (r.actuated, None, late, None, Some(j), None),
            },
            Exchange::Lost { heard, had_time } => (NAN4, None, false, Some((heard, had_time)), None, None),
            Exchange::Rejected(j) => (NAN4, None, false, None, Some(j), None),
            Exchange::End(f, a) => (a, None, false, None, None, Some(Some(f))),
            Exchange::Complete(a) => (a, None, false, None, None, Some(None)),
        };
        // Row k.
        let row = buf.row_mut(buf.n);
        match (&cmd, &reading) {
            (Some(c), Some(r)) => c.fill_row(r, &actuated, &mut row[..ncols]),
            _ => row[..ncols].fill(f64::NAN),
        }
        let lost = next.is_none() && reject.is_none() && ended.is_none();
        let overrun = lost || late;
        let timing = &mut row[ncols..];
        timing[col::LATENCY] = latency;
        timing[col::COMPUTE] = compute;
        timing[col::ROUND_TRIP] = if next.is_some() && !late { us(rtt_ns) } else { f64::NAN };
        timing[col::SLOT] = st.slot as f64;
        timing[col::OVERRUN] = if overrun { 1.0 } else { 0.0 };
        timing[col::HELD] = if cmd.is_none() { 1.0 } else { 0.0 };
        timing[col::REJECTED] = if rejected { 1.0 } else { 0.0 };
        set_actuated(buf, buf.n, actuators, &actuated);
        buf.n += 1;
        end.held += u64::from(cmd.is_none());
        st.k += 1;
        st.slot += 1;
        if let Some(f) = ended {
            end.fault = f;
            break;
        }
        (hold_next, rejected) = (false, false);
        reading = next;
        let mut stopped_answering = false;
        if next.is_some() {
            end.last_reading = Some(k + 1);
            (st.silent, st.heard_ns) = (0, now_ns());
            st.rejects_in_row = 0;
        } else if let Some(j) = reject {
            if late {
                end.late += 1;
            }
            if let Some(f) = st.reject(&mut end, j, k + 1) {
                end.fault = Some(f);
                break;
            }
            (hold_next, rejected) = (true, true);
        } else if let Some((heard, had_time)) = lost_how {
            end.lost += 1;
            stopped_answering = st.silence(heard, had_time);
        }
        if !overrun {
            continue;
        }
        end.late += u64::from(late && reject.is_none());
        if let Some(f) = st.miss(&mut end, k) {
            end.fault = Some(f);
            break;
        }
        if stopped_answering {
            end.fault = Some(Fault::new(STOPPED_ANSWERING, t_k, k as usize));
            break;
        }
        match cfg.policy {
            Policy::Halt => {
                end.fault = Some(Fault::new("deadline missed", t_k, k as usize));
                break;
            }
            Policy::Hold => hold_next = true,
            Policy::Skip => {
                if let Some(f) = skip(rig, &mut st, &mut end, &mut reading, lost, buf, actuators) {
                    end.fault = Some(f);
                    break;
                }
            }
        }
    }
    end.slots = st.slot;
    end
}

/// Gives up the slot after a missed sample (and every slot already past);
/// when the reading was lost, the next slot retransmits the last command,
/// and the sample runs in the slot after that.
fn skip(
    rig: &mut dyn RigIo,
    st: &mut State,
    end: &mut LoopEnd,
    reading: &mut Option<Reading>,
    lost: bool,
    buf: &mut Buffers,
    actuators: &[usize],
) -> Option<Fault> {
    let (k, t_k) = (st.k, st.k as f64 * st.cfg.dt_s);
    st.slot += 1;
    end.skipped_slots += 1;
    st.resync(end);
    while lost && reading.is_none() {
        let (deadline, _) = st.enter_slot();
        st.slot += 1;
        end.retransmissions += 1;
        let last = st.last_command;
        let (ex, _) = st.exchange(rig, k - 1, &last, k, deadline);
        match ex {
            Exchange::Reading(r, late) => {
                // Row k − 1 gets the command as written, now known.
                set_actuated(buf, buf.n - 1, actuators, &r.actuated);
                (st.silent, st.heard_ns) = (0, now_ns());
                match st.cfg.guard.check(&r) {
                    Ok(()) => {
                        *reading = Some(r);
                        st.rejects_in_row = 0;
                        end.last_reading = Some(k);
                    }
                    // A rejected reading: sample k holds the last command.
                    Err(j) => {
                        if let Some(f) = st.reject(end, j, k) {
                            return Some(f);
                        }
                        return None;
                    }
                }
                if late {
                    end.late += 1;
                    if let Some(f) = st.miss(end, k) {
                        return Some(f);
                    }
                    st.slot += 1;
                    end.skipped_slots += 1;
                }
            }
            Exchange::Lost { heard, had_time } => {
                end.lost += 1;
                if let Some(f) = st.miss(end, k) {
                    return Some(f);
                }
                if st.silence(heard, had_time) {
                    return Some(Fault::new(STOPPED_ANSWERING, t_k, k as usize));
                }
            }
            Exchange::Rejected(j) => {
                return st.reject(end, j, k);
            }
            Exchange::End(f, _) => return Some(f),
            Exchange::Complete(a) => {
                set_actuated(buf, buf.n - 1, actuators, &a);
                return None;
            }
        }
        st.resync(end);
    }
    None
}
