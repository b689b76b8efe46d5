//! The simulated rig behind [`RigIo`]: `neuroctl_sim`'s [`MaglevRig`] or
//! [`XyRig`], the same plant, sensor and actuator chains and faults as the
//! offline loop. `neuroctl rt --rig sim` runs it in the loop's thread;
//! `neuroctl rig` serves it over UDP ([`crate::server`]).
//!
//! It follows the protocol's sequence rules ([`crate::protocol`]): a
//! repeated write of the last sample is not applied again; a write ahead of
//! the rig's next sample first runs the missing samples with the actuator
//! holding the last command (before the first command: the safe command,
//! what a DAQ outputs at power-up). Driven one read and one write per
//! sample, it computes exactly what the offline loop computes.

use neuroctl_maglev::sim::MaglevRig;
use neuroctl_sim::trace::Fault;
use neuroctl_sim::Scenario;
use neuroctl_xy::sim::XyRig;

use crate::protocol::{SystemId, CHANNELS, MAX_CATCH_UP, STATE};
use crate::rig::{Reading, RigError, RigInfo, RigIo};
use crate::systems;

// Built once per run and used in place: boxing would only add an
// indirection to every sample.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
enum Plant {
    Maglev(MaglevRig),
    Xy(XyRig),
}

impl Plant {
    fn sample(&self) -> usize {
        match self {
            Plant::Maglev(r) => r.sample(),
            Plant::Xy(r) => r.sample(),
        }
    }

    fn t_s(&self) -> f64 {
        match self {
            Plant::Maglev(r) => r.t_s(),
            Plant::Xy(r) => r.t_s(),
        }
    }

    fn take_fault(&mut self) -> Option<Fault> {
        match self {
            Plant::Maglev(r) => r.take_fault(),
            Plant::Xy(r) => r.take_fault(),
        }
    }

    /// The state at t_k and the measurement (noise drawn here).
    fn measure(&mut self) -> Result<([f64; CHANNELS], [f64; STATE]), Fault> {
        let mut state = [f64::NAN; STATE];
        let mut y = [f64::NAN; CHANNELS];
        match self {
            Plant::Maglev(r) => {
                state[..3].copy_from_slice(r.state());
                y[0] = r.measure()?;
            }
            Plant::Xy(r) => {
                // [θ_x, θ̇_x, i_x, θ_y, θ̇_y, i_y] with θ the table's angle
                // (the motor's unless the two-mass option is on).
                use neuroctl_core::plants::xy_table::{X_CURRENT, X_RATE, Y_CURRENT, Y_RATE};
                let x = r.state();
                state[..6].copy_from_slice(&[
                    r.table_angle(0),
                    x[X_RATE],
                    x[X_CURRENT],
                    r.table_angle(1),
                    x[Y_RATE],
                    x[Y_CURRENT],
                ]);
                y[..2].copy_from_slice(&r.measure()?);
            }
        }
        Ok((y, state))
    }

    /// Writes `u` and runs the plant over one sample; the command as written.
    fn actuate(&mut self, u: &[f64; CHANNELS]) -> [f64; CHANNELS] {
        let mut out = [f64::NAN; CHANNELS];
        match self {
            Plant::Maglev(r) => out[0] = r.actuate(u[0]).dac_v,
            Plant::Xy(r) => out[..2].copy_from_slice(&r.actuate([u[0], u[1]])),
        }
        out
    }
}

/// A simulated rig, driven through [`RigIo`].
#[derive(Debug, Clone)]
pub struct SimRig {
    initial: Plant,
    plant: Plant,
    info: RigInfo,
    safe: [f64; CHANNELS],
    held: [f64; CHANNELS],
    actuated: [f64; CHANNELS],
    written: Option<u64>,
    cached: Option<(u64, Result<Reading, RigError>)>,
    stopped_with: Option<[f64; CHANNELS]>,
    fresh: bool,
}

impl SimRig {
    /// The rig of `scenario` at t = 0, or why there is none.
    pub fn new(scenario: &Scenario) -> Result<Self, String> {
        let system = SystemId::from_name(scenario.system().name);
        let plant = if let Some(s) = scenario.downcast::<neuroctl_maglev::MaglevScenario>() {
            Plant::Maglev(MaglevRig::new(s))
        } else if let Some(s) = scenario.downcast::<neuroctl_xy::XyScenario>() {
            Plant::Xy(XyRig::new(s))
        } else {
            return Err(format!("no simulated rig for {} scenarios", scenario.system().name));
        };
        let info = systems::info_of(scenario).ok_or_else(|| "unknown system".to_string())?;
        let safe = systems::safe_command(system);
        Ok(Self {
            initial: plant.clone(),
            plant,
            info,
            safe,
            held: safe,
            actuated: [f64::NAN; CHANNELS],
            written: None,
            cached: None,
            stopped_with: None,
            fresh: true,
        })
    }

    /// The safe command given to the last [`RigIo::stop`], if any.
    pub fn stopped_with(&self) -> Option<&[f64]> {
        self.stopped_with.as_ref().map(|s| &s[..self.info.n_command])
    }

    /// The command the actuator holds now (the last one applied; before the
    /// first, the safe command), its [`RigInfo::n_command`] channels.
    pub fn held_command(&self) -> &[f64] {
        &self.held[..self.info.n_command]
    }

    /// The index of the rig's next sample (the number of samples run).
    pub fn next_sample(&self) -> u64 {
        self.plant.sample() as u64
    }

    fn fault(&mut self, k: u64, fault: Fault, after_actuation: bool) -> Result<Reading, RigError> {
        let e = Err(RigError::Fault { fault, actuated: self.actuated, after_actuation });
        self.cached = Some((k, e.clone()));
        e
    }
}

impl RigIo for SimRig {
    fn info(&self) -> RigInfo {
        self.info
    }

    fn start(&mut self) -> Result<Reading, RigError> {
        // A rig that has run is reset to t = 0 (a copy of the initial one:
        // the only allocation, before the timed loop).
        if !self.fresh {
            self.plant = self.initial.clone();
        }
        self.fresh = false;
        self.held = self.safe;
        self.actuated = [f64::NAN; CHANNELS];
        self.written = None;
        self.cached = None;
        self.stopped_with = None;
        self.read(0, u64::MAX)
    }

    fn write(&mut self, k: u64, command: &[f64]) -> Result<(), RigError> {
        if matches!(self.cached, Some((_, Err(RigError::Fault { .. })))) {
            return Ok(()); // faulted: every read returns the fault
        }
        let next = self.next_sample();
        if self.written == Some(k) && next == k + 1 {
            return Ok(()); // a retransmission: applied once
        }
        if k < next || k - next > MAX_CATCH_UP {
            return Err(RigError::Protocol(format!("command for sample {k}, the rig's next sample is {next}")));
        }
        let mut u = [0.0; CHANNELS];
        let n = command.len().min(self.info.n_command);
        u[..n].copy_from_slice(&command[..n]);
        while self.next_sample() < k {
            let held = self.held;
            self.actuated = self.plant.actuate(&held);
            if let Some(f) = self.plant.take_fault() {
                let at = self.next_sample();
                let _ = self.fault(at, f, true);
                return Ok(());
            }
        }
        self.actuated = self.plant.actuate(&u);
        self.held = u;
        self.written = Some(k);
        self.cached = None;
        Ok(())
    }

    fn read(&mut self, k: u64, _deadline_ns: u64) -> Result<Reading, RigError> {
        if let Some((at, r)) = &self.cached {
            if *at == k || r.is_err() {
                return r.clone();
            }
        }
        let next = self.next_sample();
        if next != k {
            return Err(RigError::Protocol(format!("reading of sample {k} asked, the rig is at sample {next}")));
        }
        if let Some(f) = self.plant.take_fault() {
            return self.fault(k, f, true);
        }
        let t_s = self.plant.t_s();
        match self.plant.measure() {
            Ok((measurement, state)) => {
                let r = Reading { sample: k, t_s, measurement, actuated: self.actuated, state };
                self.cached = Some((k, Ok(r)));
                Ok(r)
            }
            Err(f) => self.fault(k, f, false),
        }
    }

    fn stop(&mut self, safe: &[f64]) -> Result<bool, RigError> {
        let mut s = [0.0; CHANNELS];
        let n = safe.len().min(CHANNELS);
        s[..n].copy_from_slice(&safe[..n]);
        self.stopped_with = Some(s);
        self.held = s;
        Ok(true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use neuroctl_maglev::sim::MaglevRig;

    fn scenario_with(extra: &[(&str, &str)]) -> Scenario {
        // Open-loop commands: the ball may reach the floor, not a fault here.
        let short = [
            ("sim.duration_s", "0.5"),
            ("reference.sine.lead_s", "0.1"),
            ("metrics.settle_s", "0.1"),
            ("faults.contact_is_fault", "false"),
        ];
        let ov: Vec<(String, String)> =
            short.iter().chain(extra).map(|(k, v)| (k.to_string(), v.to_string())).collect();
        neuroctl_systems::load("maglev-sine-10hz", &ov).unwrap()
    }

    fn scenario() -> Scenario {
        scenario_with(&[])
    }

    #[test]
    fn driven_one_read_and_one_write_per_sample_it_is_the_offline_rig() {
        let s = scenario();
        let ms = s.downcast::<neuroctl_maglev::MaglevScenario>().unwrap();
        let mut offline = MaglevRig::new(ms);
        let mut rig = SimRig::new(&s).unwrap();
        let r0 = rig.start().unwrap();
        assert_eq!(r0.sample, 0);
        assert!(r0.actuated[0].is_nan());
        let mut reading = r0;
        for k in 0..200u64 {
            let state = *offline.state();
            let v = offline.measure().unwrap();
            assert_eq!(reading.measurement[0].to_bits(), v.to_bits(), "sample {k}");
            assert_eq!(&reading.state[..3], &state);
            let u = 3.0 + 0.01 * (k as f64).sin();
            let a = offline.actuate(u);
            rig.write(k, &[u]).unwrap();
            // A retransmission is not applied twice.
            rig.write(k, &[u]).unwrap();
            reading = rig.read(k + 1, 0).unwrap();
            assert!(same(&rig.read(k + 1, 0).unwrap(), &reading), "a second read is the same reading");
            assert_eq!(reading.actuated[0].to_bits(), a.dac_v.to_bits());
        }
    }

    fn same(a: &Reading, b: &Reading) -> bool {
        let bits = |r: &Reading| -> Vec<u64> {
            r.measurement.iter().chain(&r.actuated).chain(&r.state).chain([&r.t_s]).map(|v| v.to_bits()).collect()
        };
        a.sample == b.sample && bits(a) == bits(b)
    }

    #[test]
    fn a_write_ahead_runs_the_missing_samples_with_the_last_command_held() {
        let s = scenario();
        let ms = s.downcast::<neuroctl_maglev::MaglevScenario>().unwrap();
        let mut offline = MaglevRig::new(ms);
        let mut rig = SimRig::new(&s).unwrap();
        rig.start().unwrap();
        let (u0, u3) = (3.1, 3.4);
        // Offline: u0 at 0, held at 1 and 2, u3 at 3.
        for u in [u0, u0, u0, u3] {
            offline.measure().unwrap();
            offline.actuate(u);
        }
        rig.write(0, &[u0]).unwrap();
        rig.read(1, 0).unwrap();
        rig.write(3, &[u3]).unwrap(); // commands 1 and 2 lost
        let r = rig.read(4, 0).unwrap();
        assert_eq!(&r.state[..3], offline.state());
        // Behind, or too far ahead: refused.
        assert!(matches!(rig.write(2, &[u0]), Err(RigError::Protocol(_))));
        assert!(matches!(rig.write(4 + MAX_CATCH_UP + 1, &[u0]), Err(RigError::Protocol(_))));
        assert!(matches!(rig.read(7, 0), Err(RigError::Protocol(_))));
        assert_eq!(rig.stop(&[0.0]), Ok(true));
        assert_eq!(rig.stopped_with(), Some(&[0.0][..]));
    }

    #[test]
    fn a_plant_fault_is_returned_with_the_last_command_and_repeated() {
        // A sensor that fails at 0.1 s: the measurement fault at sample 100.
        let s = scenario_with(&[("faults.sensor_nan_at_s", "0.1")]);
        let mut rig = SimRig::new(&s).unwrap();
        rig.start().unwrap();
        let mut k = 0;
        let err = loop {
            rig.write(k, &[3.0]).unwrap();
            match rig.read(k + 1, 0) {
                Ok(_) => k += 1,
                Err(e) => break e,
            }
        };
        let RigError::Fault { fault, actuated, after_actuation } = err.clone() else { panic!("{err:?}") };
        assert_eq!(fault.sample, 100);
        assert!(!after_actuation);
        assert!(actuated[0].is_finite());
        let Err(RigError::Fault { fault: again, .. }) = rig.read(k + 1, 0) else { panic!("the fault is repeated") };
        assert_eq!(again, fault);
    }
}
