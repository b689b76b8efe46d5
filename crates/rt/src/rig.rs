//! The I/O boundary between the controller and a rig: [`RigIo`], read one
//! measurement and write one command per sample.
//!
//! Two implementations: [`crate::sim_rig::SimRig`], the simulated rig in the
//! same process, and [`crate::udp::UdpRig`], a client of a rig process over
//! UDP ([`crate::protocol`]). A rig for a DAQ card in the same process would
//! be a third.
//!
//! One sample k of the loop, in order:
//!
//! ```text
//! (reading k, already there) → controller → write(k, u_k) → read(k + 1, deadline t_{k+1})
//! ```

use neuroctl_sim::trace::Fault;

use crate::guard::Reject;
use crate::protocol::{SystemId, CHANNELS, STATE};

/// A closed interval [lo, hi] of one channel's values; NaN ends when
/// undeclared.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Span {
    /// The lowest value.
    pub lo: f64,
    /// The highest value.
    pub hi: f64,
}

impl Span {
    /// No range declared.
    pub const UNDECLARED: Self = Self { lo: f64::NAN, hi: f64::NAN };

    /// [lo, hi].
    pub const fn new(lo: f64, hi: f64) -> Self {
        Self { lo, hi }
    }

    /// Both ends finite and lo ≤ hi.
    pub fn is_declared(&self) -> bool {
        self.lo.is_finite() && self.hi.is_finite() && self.lo <= self.hi
    }

    /// `v` inside [lo, hi]; any value when undeclared, except a non-finite one.
    #[inline]
    pub fn contains(&self, v: f64) -> bool {
        v.is_finite() && (!self.is_declared() || (self.lo..=self.hi).contains(&v))
    }
}

/// What a rig is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigInfo {
    /// The system it simulates or drives.
    pub system: SystemId,
    /// Its sample period T (s).
    pub dt_s: f64,
    /// Command channels (≤ [`CHANNELS`]).
    pub n_command: usize,
    /// Measurement channels (≤ [`CHANNELS`]).
    pub n_measurement: usize,
    /// Entries of the true state it reports (≤ [`STATE`]; NaN when unknown).
    pub n_state: usize,
    /// The range of each command channel it accepts (the DAC's span, the
    /// drive's input range); [`Span::UNDECLARED`] when not declared.
    pub command_range: [Span; CHANNELS],
    /// The range of each measurement channel it can deliver (the ADC's
    /// span, the travel's encoder angles); [`Span::UNDECLARED`] when not declared.
    pub measurement_range: [Span; CHANNELS],
}

/// The rig's side of one sample k.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reading {
    /// The sample index k.
    pub sample: u64,
    /// t_k on the rig's clock (s).
    pub t_s: f64,
    /// The measurement at t_k (the first `n_measurement` entries).
    pub measurement: [f64; CHANNELS],
    /// The command of sample k − 1 as the actuator chain wrote it (after
    /// clamping and quantization); NaN for k = 0 or when unknown.
    pub actuated: [f64; CHANNELS],
    /// The true plant state at t_k; NaN when the rig does not know it.
    pub state: [f64; STATE],
}

/// Why a read or write did not give a reading.
#[derive(Debug, Clone, PartialEq)]
pub enum RigError {
    /// The measurement did not arrive before the deadline.
    Timeout,
    /// The rig reports a fault that ends the run.
    Fault {
        /// Why, when, at which sample.
        fault: Fault,
        /// The last command as the actuator wrote it (NaN when unknown).
        actuated: [f64; CHANNELS],
        /// True when the plant faulted while running the last command (the
        /// offline loop's "fault found after the row"); false for a
        /// measurement that could not be taken.
        after_actuation: bool,
    },
    /// The rig cannot be reached (e.g. connection refused: the rig process is gone).
    Unreachable(String),
    /// The rig answered something that is not a reading (e.g. an error packet).
    Protocol(String),
    /// The rig answered with a reading the client refuses (a sequence
    /// number from the past): the sample is rejected ([`crate::guard`]).
    Rejected(Reject),
}

impl std::fmt::Display for RigError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Timeout => write!(f, "no measurement before the deadline"),
            Self::Fault { fault, .. } => write!(f, "{}", fault.reason),
            Self::Unreachable(why) => write!(f, "rig unreachable: {why}"),
            Self::Protocol(why) => write!(f, "rig error: {why}"),
            Self::Rejected(r) => write!(f, "{r}"),
        }
    }
}

/// Packets a rig client saw that were not the reading it waited for.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RigCounters {
    /// Well-formed packets for another sample (late, duplicated or out of
    /// order), discarded by their sequence number.
    pub stale: u64,
    /// Malformed packets (size, magic, version, kind, channels), discarded.
    pub rejected: u64,
    /// Measurements with a sequence number from the past (older than the
    /// last one accepted, or equal to it with other contents).
    pub replayed: u64,
    /// Every datagram received from the rig: a sign of life, even late.
    pub received: u64,
}

/// A rig, seen from the controller: one [`Self::read`] and one
/// [`Self::write`] per sample.
pub trait RigIo {
    /// What the rig is.
    fn info(&self) -> RigInfo;

    /// Puts the rig at sample 0 and returns its reading. Called once, before
    /// the timed loop; may block (for a network rig, up to about a second).
    fn start(&mut self) -> Result<Reading, RigError>;

    /// Writes the command of sample `k`: `command` has
    /// [`RigInfo::n_command`] finite entries (the loop checks).
    ///
    /// Contract: called once per sample, after the reading of sample `k` was
    /// taken, and never blocks (a network rig sends one datagram). The
    /// exceptions are the loop's overrun policies: `k` may repeat the last
    /// written sample with the same command (a retransmission after a lost
    /// reading: the rig does not apply it twice), or be ahead of the rig's
    /// next sample (a lost command: the rig runs the missing samples with the
    /// actuator holding its last value, then applies this one).
    fn write(&mut self, k: u64, command: &[f64]) -> Result<(), RigError>;

    /// Returns the reading of sample `k`, waiting at most until the
    /// monotonic clock reads `deadline_ns` ([`crate::os::now_ns`]).
    ///
    /// Contract: called once per sample, after `write(k − 1)` (and again
    /// after a retransmission); returns [`RigError::Timeout`] at the
    /// deadline and never blocks past it; discards (and counts) readings of
    /// other samples. Allocates nothing on the success path.
    fn read(&mut self, k: u64, deadline_ns: u64) -> Result<Reading, RigError>;

    /// Ends the session: the rig writes `safe` (a command of
    /// [`RigInfo::n_command`] entries) and holds it. Called once, after the
    /// loop, whatever ended it; best effort, blocks at most about 100 ms.
    /// `Ok(true)` when the rig acknowledged, `Ok(false)` when it was sent but
    /// not acknowledged.
    fn stop(&mut self, safe: &[f64]) -> Result<bool, RigError>;

    /// Packets discarded so far.
    fn counters(&self) -> RigCounters {
        RigCounters::default()
    }
}
