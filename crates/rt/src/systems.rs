//! The real-time runner's adapter per system: channel counts, the safe
//! command, the controller side (`neuroctl_sim`'s [`MaglevControl`] and
//! [`XyControl`], the very code the offline loop runs) and the metrics.
//!
//! # The safe command
//!
//! Written when a run ends, whatever ended it (the last sample, a fault, a
//! missed deadline under `halt`, a rig that stopped answering, Ctrl-C):
//!
//! - **maglev: 0 V** on the DAC, so the amplifier's current command is 0 A
//!   and the coil is off. The ball falls onto its rest, the floor at 8 mm
//!   (`plant.floor_mm`), where the positioning experiment starts it: a
//!   passive, stable state with no energy in the coil. Holding the last
//!   command is not safe: levitation is an open-loop unstable equilibrium
//!   (a ball a micrometre off it either drops or is pulled up), so without
//!   the controller the ball leaves the last operating point anyway, and
//!   the worse way is up, against the magnet face with the coil at a high
//!   current, heating. 0 V is also the bottom of the DAC's span, so the
//!   value is exact on every rig.
//! - **X-Y table: 0 A** on both drives: no torque; the table coasts to rest
//!   under its friction (at the papers' speeds, within a few millimetres).

use neuroctl_maglev::sim::{MaglevCommand, MaglevControl, MaglevController, COLUMNS as MAGLEV_COLUMNS};
use neuroctl_sim::trace::{Fault, Trace};
use neuroctl_sim::Scenario;
use neuroctl_xy::sim::{law_by_name, XyCommand, XyControl, COLUMNS as XY_COLUMNS};

use crate::protocol::{SystemId, CHANNELS};
use crate::rig::{Reading, RigInfo, Span};

/// The rig description of `system` at sample period `dt_s`, with no
/// channel range declared.
pub fn info(system: SystemId, dt_s: f64) -> Option<RigInfo> {
    let (n_command, n_measurement, n_state) = match system {
        SystemId::Maglev => (1, 1, 3),
        SystemId::XyTable => (2, 2, 6),
        SystemId::Unknown => return None,
    };
    let undeclared = [Span::UNDECLARED; CHANNELS];
    Some(RigInfo {
        system,
        dt_s,
        n_command,
        n_measurement,
        n_state,
        command_range: undeclared,
        measurement_range: undeclared,
    })
}

/// How far past either end of an axis' travel an encoder angle may read
/// before it is refused as out of range, as a fraction of the travel: the
/// motor-side angle of a compliant drive leads the table's by its windup
/// and a reading is rounded to a count, both far below 1 % of the travel
/// (0.3 mm of a 300 mm axis); an angle beyond that is not the table's.
pub const XY_TRAVEL_MARGIN: f64 = 0.01;

/// The rig description of `scenario`'s system with the channel ranges its
/// scenario gives: maglev, the DAC's span [`actuator.dac_min_v`,
/// `dac_max_v`] (command) and the ADC's span [`sensor.adc_min_v`,
/// `adc_max_v`] (measurement); X-Y table, ±`plant.{x,y}.current_limit_a`
/// (command) and the encoder angles of the travel 0 … `travel_mm`, widened
/// by [`XY_TRAVEL_MARGIN`] at each end (measurement). The controllers never
/// command outside these ranges (their outputs are clamped to the same
/// limits), and the simulated rig never measures outside them.
pub fn info_of(scenario: &Scenario) -> Option<RigInfo> {
    let system = SystemId::from_name(scenario.system().name);
    let mut info = info(system, scenario.sim().dt_s)?;
    if let Some(s) = scenario.downcast::<neuroctl_maglev::MaglevScenario>() {
        info.command_range[0] = Span::new(s.actuator.dac_min_v, s.actuator.dac_max_v);
        info.measurement_range[0] = Span::new(s.sensor.adc_min_v, s.sensor.adc_max_v);
    } else if let Some(s) = scenario.downcast::<neuroctl_xy::XyScenario>() {
        let p = s.plant.params();
        for (a, (axis, limit)) in
            [(p.x, s.plant.x.current_limit_a), (p.y, s.plant.y.current_limit_a)].into_iter().enumerate()
        {
            info.command_range[a] = Span::new(-limit, limit);
            let travel_rad = axis.travel_m * axis.rad_per_m();
            let margin = XY_TRAVEL_MARGIN * travel_rad;
            info.measurement_range[a] = Span::new(-margin, travel_rad + margin);
        }
    }
    Some(info)
}

/// The safe command of `system` (see the module docs); unused channels 0.
pub fn safe_command(system: SystemId) -> [f64; CHANNELS] {
    match system {
        SystemId::Maglev | SystemId::XyTable | SystemId::Unknown => [0.0; CHANNELS],
    }
}

/// The controller side of one system.
// Built once per run and used in place: boxing would only add an
// indirection to every sample.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum ControlSide {
    /// Paper B.
    Maglev(MaglevControl),
    /// Paper A.
    Xy(XyControl),
}

/// What the controller side computed at one sample.
#[derive(Debug, Clone)]
pub enum Command {
    /// Paper B.
    Maglev(MaglevCommand),
    /// Paper A.
    Xy(XyCommand),
}

impl ControlSide {
    /// The controller side of `scenario` with the controller `name`.
    pub fn new(scenario: &Scenario, name: &str) -> Result<Self, String> {
        let unknown = || {
            let names: Vec<&str> = scenario.controllers().iter().map(|c| c.name).collect();
            format!("unknown controller `{name}` for scenario `{}`; available: {}", scenario.name(), names.join(", "))
        };
        if let Some(s) = scenario.downcast::<neuroctl_maglev::MaglevScenario>() {
            let c = MaglevController::by_name(s, name).ok_or_else(unknown)?;
            Ok(Self::Maglev(MaglevControl::new(s, c)))
        } else if let Some(s) = scenario.downcast::<neuroctl_xy::XyScenario>() {
            let law = law_by_name(name).ok_or_else(unknown)?;
            Ok(Self::Xy(XyControl::new(s, law)))
        } else {
            Err(format!("`neuroctl rt` has no adapter for {} scenarios", scenario.system().name))
        }
    }

    /// The system.
    pub fn system(&self) -> SystemId {
        match self {
            Self::Maglev(_) => SystemId::Maglev,
            Self::Xy(_) => SystemId::XyTable,
        }
    }

    /// The system's trace columns (after `t_s`), as the offline trace has them.
    pub fn columns(&self) -> &'static [(&'static str, &'static str)] {
        match self {
            Self::Maglev(_) => &MAGLEV_COLUMNS,
            Self::Xy(_) => &XY_COLUMNS,
        }
    }

    /// The indices (in [`Self::columns`]) of the command as the actuator
    /// wrote it, one per command channel.
    pub fn actuator_columns(&self) -> &'static [usize] {
        match self {
            Self::Maglev(_) => &neuroctl_maglev::sim::ACTUATOR_COLUMNS,
            Self::Xy(_) => &neuroctl_xy::sim::ACTUATOR_COLUMNS,
        }
    }

    /// Sample k at t_k from its reading: what the offline loop's `step`
    /// computes from the same measurement.
    #[inline]
    pub fn update(&mut self, t_s: f64, k: usize, r: &Reading) -> Result<Command, Fault> {
        match self {
            Self::Maglev(c) => c.update(t_s, k, r.measurement[0]).map(Command::Maglev),
            Self::Xy(c) => c.update(t_s, k, [r.measurement[0], r.measurement[1]]).map(Command::Xy),
        }
    }
}

impl Command {
    /// The command to write (unused channels 0).
    #[inline]
    pub fn values(&self) -> [f64; CHANNELS] {
        let mut v = [0.0; CHANNELS];
        match self {
            Self::Maglev(c) => v[0] = c.u_v,
            Self::Xy(c) => v[..2].copy_from_slice(&c.u_a),
        }
        v
    }

    /// The trace row of sample k from this command, the reading of sample k
    /// and the command as the actuator wrote it (from the reading of k + 1).
    #[inline]
    pub fn fill_row(&self, r: &Reading, actuated: &[f64; CHANNELS], row: &mut [f64]) {
        match self {
            // The state is [Y (m), Ẏ, I]; the offline row has Y in mm.
            Self::Maglev(c) => c.fill_row(r.state[0] * 1e3, r.state[2], actuated[0], row),
            // The state is [θ_x, θ̇_x, i_x, θ_y, θ̇_y, i_y].
            Self::Xy(c) => c.fill_row(
                [r.state[0], r.state[3]],
                [r.measurement[0], r.measurement[1]],
                [actuated[0], actuated[1]],
                row,
            ),
        }
    }
}

/// The system's metrics of `trace` (a run of `scenario` with `controller`),
/// as `neuroctl run` writes them (the registry's [`SystemScenario::metrics`]).
pub fn metrics(scenario: &Scenario, controller: &str, trace: &Trace) -> serde_json::Value {
    scenario.metrics(controller, trace).unwrap_or(serde_json::Value::Null)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn actuator_columns_name_the_commands() {
        let s = neuroctl_systems::load("maglev-sine-1hz", &[]).unwrap();
        let c = ControlSide::new(&s, "pid").unwrap();
        let names: Vec<&str> = c.actuator_columns().iter().map(|&i| c.columns()[i].0).collect();
        assert_eq!(names, ["dac"]);
        assert_eq!(info(c.system(), 1e-3).unwrap().n_command, names.len());
        let s = neuroctl_systems::load("xy-circle", &[]).unwrap();
        let c = ControlSide::new(&s, "rrnn-smc").unwrap();
        let names: Vec<&str> = c.actuator_columns().iter().map(|&i| c.columns()[i].0).collect();
        assert_eq!(names, ["x_u", "y_u"]);
        assert_eq!(info(c.system(), 1e-3).unwrap().n_command, names.len());
        assert!(ControlSide::new(&s, "rbf-pid").unwrap_err().contains("available: rrnn-smc"));
    }

    #[test]
    fn the_declared_ranges_are_the_converters_spans_and_the_travel() {
        let s = neuroctl_systems::load("maglev-sine-1hz", &[]).unwrap();
        let i = info_of(&s).unwrap();
        let m = s.downcast::<neuroctl_maglev::MaglevScenario>().unwrap();
        assert_eq!(i.command_range[0], Span::new(m.actuator.dac_min_v, m.actuator.dac_max_v));
        assert_eq!(i.measurement_range[0], Span::new(m.sensor.adc_min_v, m.sensor.adc_max_v));
        assert!(!i.command_range[1].is_declared() && !i.measurement_range[1].is_declared());
        // The safe command is inside the command range.
        assert!(i.command_range[0].contains(safe_command(SystemId::Maglev)[0]));
        let s = neuroctl_systems::load("xy-circle", &[("plant.y.current_limit_a".into(), "2.5".into())]).unwrap();
        let i = info_of(&s).unwrap();
        let x = s.downcast::<neuroctl_xy::XyScenario>().unwrap();
        assert_eq!(i.command_range[0], Span::new(-x.plant.x.current_limit_a, x.plant.x.current_limit_a));
        assert_eq!(i.command_range[1], Span::new(-2.5, 2.5));
        let p = x.plant.params();
        for (a, axis) in [p.x, p.y].into_iter().enumerate() {
            let end = axis.travel_m * axis.rad_per_m();
            let r = i.measurement_range[a];
            assert!(r.lo < 0.0 && r.hi > end && r.hi - end < 0.02 * end, "{r:?} vs travel {end} rad");
            assert!(r.contains(0.0) && r.contains(end) && r.contains(0.5 * end));
        }
    }
}
