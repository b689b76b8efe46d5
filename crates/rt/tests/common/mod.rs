//! Shared by the crate's integration tests: a rig that loses packets on
//! purpose, and the offline trace to compare with.
#![allow(dead_code)]

use std::collections::{HashMap, HashSet};
use std::sync::{Arc, Mutex};

use neuroctl_rt::rig::{Reading, RigError, RigInfo, RigIo};
use neuroctl_rt::sim_rig::SimRig;
use neuroctl_rt::{Policy, RigSpec, RtOptions};
use neuroctl_sim::{Scenario, Trace};

/// A built-in scenario cut to `duration_s` (a maglev sine with a short
/// lead and settling time, so one second holds whole periods; the X-Y
/// circle cut to the turns that fit, as the duration must cover the
/// reference).
pub fn scenario(name: &str, duration_s: f64) -> Scenario {
    scenario_with(name, duration_s, &[])
}

/// [`scenario`] with more overrides.
pub fn scenario_with(name: &str, duration_s: f64, extra: &[(&str, &str)]) -> Scenario {
    let mut ov = vec![("sim.duration_s".to_string(), duration_s.to_string())];
    if name.starts_with("xy-circle") {
        // The built-in circle runs at ω = 0.5 rad/s: turns = ω · duration / 2π, less a margin.
        let turns = 0.5 * duration_s / std::f64::consts::TAU * 0.99;
        ov.push(("reference.circle.turns".into(), turns.to_string()));
    }
    if name.starts_with("maglev-sine") {
        ov.push(("reference.sine.lead_s".into(), "0.1".into()));
        ov.push(("metrics.settle_s".into(), "0.1".into()));
    }
    ov.extend(extra.iter().map(|(k, v)| (k.to_string(), v.to_string())));
    neuroctl_systems::load(name, &ov).unwrap()
}

pub fn offline(s: &Scenario, controller: &str) -> Trace {
    neuroctl_sim::run(s, Some(controller)).unwrap().1
}

/// Unpaced: the policies' logic without the wall clock.
pub fn unpaced(policy: Policy) -> RtOptions {
    RtOptions { rt_priority: false, paced: false, ..RtOptions::new(RigSpec::Sim, policy) }
}

/// The number of leading rows whose system columns (and time) equal the
/// offline trace's bit for bit.
pub fn equal_rows(rt: &Trace, offline: &Trace) -> usize {
    let n = rt.len().min(offline.len());
    (0..n)
        .take_while(|&i| {
            offline.signals.iter().all(|s| rt.get(&s.name).is_some_and(|v| v[i].to_bits() == s.data[i].to_bits()))
        })
        .count()
}

/// A simulated rig that loses chosen readings and commands, or dies.
pub struct Flaky {
    pub inner: SimRig,
    /// Samples whose reading is lost once (the first read times out).
    pub lose_reading: HashSet<u64>,
    /// Samples whose command is lost once (never reaches the rig).
    pub lose_command: HashSet<u64>,
    /// From this sample on, nothing answers.
    pub dead_from: Option<u64>,
    /// Readings whose measurement channel is replaced: sample → (channel, value).
    pub corrupt: HashMap<u64, (usize, f64)>,
    /// The safe command given to `stop`.
    pub stopped_with: Arc<Mutex<Option<Vec<f64>>>>,
    /// When (monotonic ns) the last reading was given, and when `stop` came.
    pub times: Arc<Mutex<(u64, u64)>>,
    dropped_write: Option<u64>,
}

impl Flaky {
    pub fn new(s: &Scenario) -> Self {
        Self {
            inner: SimRig::new(s).unwrap(),
            lose_reading: HashSet::new(),
            lose_command: HashSet::new(),
            dead_from: None,
            corrupt: HashMap::new(),
            stopped_with: Arc::new(Mutex::new(None)),
            times: Arc::new(Mutex::new((0, 0))),
            dropped_write: None,
        }
    }
}

impl Flaky {
    fn corrupted(&self, mut r: Reading) -> Reading {
        if let Some(&(ch, v)) = self.corrupt.get(&r.sample) {
            r.measurement[ch] = v;
        }
        r
    }
}

impl RigIo for Flaky {
    fn info(&self) -> RigInfo {
        self.inner.info()
    }
    fn start(&mut self) -> Result<Reading, RigError> {
        let r = self.inner.start()?;
        Ok(self.corrupted(r))
    }
    fn write(&mut self, k: u64, command: &[f64]) -> Result<(), RigError> {
        if self.dead_from.is_some_and(|d| k + 1 >= d) || self.lose_command.remove(&k) {
            self.dropped_write = Some(k);
            return Ok(());
        }
        self.dropped_write = None;
        self.inner.write(k, command)
    }
    fn read(&mut self, k: u64, deadline_ns: u64) -> Result<Reading, RigError> {
        if self.dead_from.is_some_and(|d| k >= d)
            || self.dropped_write.is_some_and(|w| w + 1 == k)
            || self.lose_reading.remove(&k)
        {
            return Err(RigError::Timeout);
        }
        let r = self.inner.read(k, deadline_ns).map(|r| self.corrupted(r));
        self.times.lock().unwrap().0 = neuroctl_rt::os::now_ns();
        r
    }
    fn stop(&mut self, safe: &[f64]) -> Result<bool, RigError> {
        *self.stopped_with.lock().unwrap() = Some(safe.to_vec());
        self.times.lock().unwrap().1 = neuroctl_rt::os::now_ns();
        Ok(self.dead_from.is_none())
    }
}
