//! One FMU instance: the FMI 2.0 co-simulation state machine around a
//! controller, without any C. The `fmi2*` functions of [`crate::ffi`] are
//! thin wrappers of these methods; the tests drive them directly.
//!
//! ```text
//! Instantiated ─enterInitializationMode→ Initialization ─exitInitializationMode→ StepComplete
//!      ↑   (parameters, inputs settable)       (validate() here)          doStep(t, T) ↻
//!      └──────────────────────────── reset ──────────────────────────── Terminated / Error
//! ```
//!
//! **Sampling.** `doStep(t_k, h)` takes one controller sample with the inputs
//! set for t_k, and the outputs (command, diagnostics) are that sample's
//! until the next step. `h` must be the sample period `dt_s` (to a relative
//! [`STEP_SIZE_RELATIVE_TOLERANCE`]): a sampled controller has no other
//! step. An importer that reads the outputs after `doStep` and applies them
//! from t_k closes the loop like `neuroctl run` without a computation delay;
//! one that applies them from t_{k+1} sees a one-sample computation delay.
//!
//! **Parameters** are `fixed`: settable while instantiated or initializing,
//! checked with the controller's `validate()` at `exitInitializationMode`.
//! Afterwards a parameter may be written again only with the value it
//! already has (some importers, e.g. OpenModelica's generated wrappers, write
//! every parameter after initialization); another value is an error.
//!
//! **Errors** return [`Err`] with a one-line message; an error moves the
//! instance to the `Error` state (FMI 2.0 §2.1.3: only `fmi2Reset`,
//! `fmi2SetFMUstate`, getters and `fmi2FreeInstance` then).

use std::any::Any;

use crate::models::Kind;
use crate::vars::{describe, Access, Causality, Family, Model, Outputs, VarInfo, Variable};

/// The largest relative difference between the communication step size and
/// the sample period that counts as equal (a step computed as a difference
/// of two communication points of magnitude t carries a rounding of about
/// 1e-16 t / T relative; 1e-9 allows t up to ~10⁴ s at T = 1 ms).
pub const STEP_SIZE_RELATIVE_TOLERANCE: f64 = 1e-9;

/// The largest relative error of the step that adding it to the
/// communication point may make: a point t so large that t + h rounds off
/// more than this fraction of h (at T = 1 ms, t beyond about 10⁷ s; t =
/// 1e308 does not move at all) has a clock that no longer counts samples,
/// and is refused.
pub const TIME_RESOLUTION_RELATIVE: f64 = 1e-6;

/// Why a communication point `t` (s) with step `h` (s) cannot be a sampled
/// controller's time: not finite, negative (the controller's clock starts
/// at 0, t_k = k T), or too large to advance by `h`.
pub fn time_problem(what: &str, t: f64, h: f64) -> Option<String> {
    if !t.is_finite() {
        Some(format!("{what} = {t} s is not finite"))
    } else if t < 0.0 {
        Some(format!("{what} = {t} s is negative: a sampled controller's time starts at 0 (t_k = k·dt_s)"))
    } else if ((t + h) - t - h).abs() > TIME_RESOLUTION_RELATIVE * h {
        Some(format!("{what} = {t} s is too large to advance by the step {h} s (t + step rounds to {} s)", t + h))
    } else {
        None
    }
}

/// The FMI 2.0 co-simulation states (a subset of the standard's: no
/// asynchronous stepping).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// After `fmi2Instantiate` or `fmi2Reset`.
    Instantiated,
    /// Between `fmi2EnterInitializationMode` and `fmi2ExitInitializationMode`.
    Initialization,
    /// Ready for `fmi2DoStep`.
    StepComplete,
    /// After `fmi2Terminate`.
    Terminated,
    /// After an `fmi2Error`.
    Error,
}

/// An FMU instance, whatever its controller.
pub trait Component {
    /// Its controller kind.
    fn kind(&self) -> Kind;
    /// Its state.
    fn mode(&self) -> Mode;
    /// Enters the error state (after a failure found outside, e.g. a panic).
    fn fail(&mut self);
    /// `fmi2SetupExperiment`.
    fn setup_experiment(&mut self, start_time: f64) -> Result<(), String>;
    /// `fmi2EnterInitializationMode`.
    fn enter_initialization(&mut self) -> Result<(), String>;
    /// `fmi2ExitInitializationMode`: validates the parameters and builds the
    /// controller.
    fn exit_initialization(&mut self) -> Result<(), String>;
    /// `fmi2DoStep`.
    fn do_step(&mut self, t: f64, h: f64) -> Result<(), String>;
    /// `fmi2Terminate`.
    fn terminate(&mut self) -> Result<(), String>;
    /// `fmi2Reset`: back to the start values, instantiated.
    fn reset(&mut self);
    /// `fmi2Get*` of one value reference through `family`.
    fn get(&mut self, vr: u32, family: Family) -> Result<f64, String>;
    /// `fmi2Set*` of one value reference through `family`.
    fn set(&mut self, vr: u32, family: Family, v: f64) -> Result<(), String>;
    /// `fmi2GetFMUstate`: a copy of everything that changes.
    fn get_state(&self) -> Box<dyn Any>;
    /// `fmi2SetFMUstate`.
    fn set_state(&mut self, s: &dyn Any) -> Result<(), String>;
    /// The time of the last communication point reached (s).
    fn time(&self) -> f64;
}

/// The instance of model `M`.
pub struct Slave<M: Model> {
    kind: Kind,
    vars: Vec<Variable<M>>,
    start: M::Params,
    s: Snapshot<M>,
}

/// What changes in an instance (also what `fmi2GetFMUstate` copies).
pub struct Snapshot<M: Model> {
    mode: Mode,
    params: M::Params,
    inputs: M::Inputs,
    /// The controller once built (invalidated by a parameter change).
    controller: Option<M::Controller>,
    outputs: Outputs<M::Diagnostics>,
    time: f64,
}

impl<M: Model> Clone for Snapshot<M> {
    fn clone(&self) -> Self {
        Self {
            mode: self.mode,
            params: self.params,
            inputs: self.inputs,
            controller: self.controller.clone(),
            outputs: self.outputs,
            time: self.time,
        }
    }
}

impl<M: Model> Slave<M> {
    /// An instance with the variables `vars` and the start values `start`
    /// (which should validate; `exitInitializationMode` checks).
    pub fn new(kind: Kind, vars: Vec<Variable<M>>, start: M::Params) -> Self {
        let s = Self::fresh(start);
        Self { kind, vars, start, s }
    }

    fn fresh(start: M::Params) -> Snapshot<M> {
        Snapshot {
            mode: Mode::Instantiated,
            params: start,
            inputs: M::Inputs::default(),
            controller: None,
            outputs: Outputs::default(),
            time: 0.0,
        }
    }

    /// The variables and their current values as start values.
    pub fn describe(&self) -> Vec<VarInfo> {
        describe(&self.vars, &self.s.params, &self.s.inputs)
    }

    /// The current parameters.
    pub fn params(&self) -> &M::Params {
        &self.s.params
    }

    fn expect(&mut self, what: &str, allowed: &[Mode]) -> Result<(), String> {
        if allowed.contains(&self.s.mode) {
            return Ok(());
        }
        let hint = if self.s.mode == Mode::Error { "; the instance is in the error state: call fmi2Reset" } else { "" };
        Err(format!("{what} is not allowed in the {:?} state{hint}", self.s.mode))
    }

    /// Validates the parameters and builds the controller if it is not.
    fn ensure_controller(&mut self) -> Result<(), String> {
        if self.s.controller.is_none() {
            M::validate(&self.s.params).map_err(|e| format!("invalid parameters: {e}"))?;
            let (c, u0) = M::build(&self.s.params);
            self.s.controller = Some(c);
            self.s.outputs = Outputs { command: u0, diag: M::Diagnostics::default() };
        }
        Ok(())
    }

    fn variable(&self, vr: u32, family: Family) -> Result<&Variable<M>, String> {
        let v = self.vars.get(vr as usize).ok_or_else(|| {
            format!("value reference {vr} does not exist (this FMU has 0..{})", self.vars.len().saturating_sub(1))
        })?;
        if v.ty.family() != family {
            return Err(format!(
                "{} (value reference {vr}) is {} and is read and written with fmi2{:?} functions, not fmi2{family:?}",
                v.name,
                v.ty.element(),
                v.ty.family()
            ));
        }
        Ok(v)
    }

    fn guard<T>(&mut self, r: Result<T, String>) -> Result<T, String> {
        if r.is_err() {
            self.s.mode = Mode::Error;
        }
        r
    }

    fn set_inner(&mut self, vr: u32, family: Family, x: f64) -> Result<(), String> {
        self.variable(vr, family)?;
        let Self { vars, s, .. } = self;
        let v = &vars[vr as usize];
        v.ty.check(x).map_err(|e| format!("{}: {e}", v.name))?;
        let (name, mode) = (v.name, s.mode);
        match &v.access {
            Access::Parameter { get, set } => match mode {
                Mode::Instantiated | Mode::Initialization => {
                    let mut p = s.params;
                    set(&mut p, x);
                    if p != s.params {
                        s.params = p;
                        s.controller = None;
                    }
                    Ok(())
                }
                // Writing the value it already has is harmless (importers
                // that write every parameter after initialization).
                _ if get(&s.params) == x => Ok(()),
                _ => Err(format!(
                    "{name} is a fixed parameter: set it before fmi2ExitInitializationMode (or after fmi2Reset)"
                )),
            },
            Access::Input { set, .. } => match mode {
                Mode::Instantiated | Mode::Initialization | Mode::StepComplete => {
                    set(&mut s.inputs, x);
                    Ok(())
                }
                _ => Err(format!("{name}: inputs cannot be set in the {mode:?} state")),
            },
            Access::Output(_) => Err(format!("{name} is an output and cannot be set")),
        }
    }
}

impl<M: Model> Component for Slave<M> {
    fn kind(&self) -> Kind {
        self.kind
    }

    fn mode(&self) -> Mode {
        self.s.mode
    }

    fn fail(&mut self) {
        self.s.mode = Mode::Error;
    }

    fn setup_experiment(&mut self, start_time: f64) -> Result<(), String> {
        let r = self.expect("fmi2SetupExperiment", &[Mode::Instantiated]).and_then(|_| {
            let dt = M::sample_period_s(&self.s.params);
            match time_problem("startTime", start_time, dt) {
                None => Ok(()),
                Some(why) => Err(format!("fmi2SetupExperiment: {why}")),
            }
        });
        let r = self.guard(r);
        if r.is_ok() {
            self.s.time = start_time;
        }
        r
    }

    fn enter_initialization(&mut self) -> Result<(), String> {
        let r = self.expect("fmi2EnterInitializationMode", &[Mode::Instantiated]);
        self.guard(r)?;
        self.s.mode = Mode::Initialization;
        Ok(())
    }

    fn exit_initialization(&mut self) -> Result<(), String> {
        let r =
            self.expect("fmi2ExitInitializationMode", &[Mode::Initialization]).and_then(|_| self.ensure_controller());
        let r = r.map_err(|e| format!("fmi2ExitInitializationMode: {e}"));
        self.guard(r)?;
        self.s.mode = Mode::StepComplete;
        Ok(())
    }

    fn do_step(&mut self, t: f64, h: f64) -> Result<(), String> {
        let r = self.expect("fmi2DoStep", &[Mode::StepComplete]).and_then(|_| {
            let dt = M::sample_period_s(&self.s.params);
            if !h.is_finite() || h <= 0.0 {
                return Err(format!("fmi2DoStep: communicationStepSize = {h} s must be a finite step > 0"));
            }
            if let Some(why) = time_problem("currentCommunicationPoint", t, h) {
                return Err(format!("fmi2DoStep: {why}"));
            }
            if (h - dt).abs() > STEP_SIZE_RELATIVE_TOLERANCE * dt {
                return Err(format!(
                    "fmi2DoStep: communicationStepSize = {h} s at t = {t} s, but this controller samples every \
                     dt_s = {dt} s: set the importer's fixed communication step to dt_s (DefaultExperiment stepSize)"
                ));
            }
            Ok(())
        });
        self.guard(r)?;
        let controller = self.s.controller.as_mut().expect("built at exitInitializationMode");
        let (command, diag) = M::update(controller, &self.s.inputs);
        self.s.outputs = Outputs { command, diag };
        self.s.time = t + h;
        Ok(())
    }

    fn terminate(&mut self) -> Result<(), String> {
        let r = self.expect("fmi2Terminate", &[Mode::StepComplete]);
        self.guard(r)?;
        self.s.mode = Mode::Terminated;
        Ok(())
    }

    fn reset(&mut self) {
        self.s = Self::fresh(self.start);
    }

    fn get(&mut self, vr: u32, family: Family) -> Result<f64, String> {
        let r = self.variable(vr, family).map(|v| v.causality());
        let causality = self.guard(r)?;
        if causality == Causality::Output {
            // Before the first sample the outputs are those of the
            // controller built from the current parameters.
            let r = self.ensure_controller().map_err(|e| format!("cannot compute the outputs yet: {e}"));
            self.guard(r)?;
        }
        let v = &self.vars[vr as usize];
        Ok(match &v.access {
            Access::Parameter { get, .. } => get(&self.s.params),
            Access::Input { get, .. } => get(&self.s.inputs),
            Access::Output(get) => get(&self.s.outputs),
        })
    }

    fn set(&mut self, vr: u32, family: Family, v: f64) -> Result<(), String> {
        let r = self.expect("fmi2Set*", &[Mode::Instantiated, Mode::Initialization, Mode::StepComplete]);
        let r = r.and_then(|_| self.set_inner(vr, family, v));
        self.guard(r)
    }

    fn get_state(&self) -> Box<dyn Any> {
        Box::new(self.s.clone())
    }

    fn set_state(&mut self, s: &dyn Any) -> Result<(), String> {
        match s.downcast_ref::<Snapshot<M>>() {
            Some(s) => {
                self.s = s.clone();
                Ok(())
            }
            None => Err("fmi2SetFMUstate: that state was taken from an FMU of another controller".into()),
        }
    }

    fn time(&self) -> f64 {
        self.s.time
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Configuration;

    fn vr(c: &Configuration, name: &str) -> u32 {
        c.variables().iter().find(|v| v.name == name).unwrap_or_else(|| panic!("{name}")).vr
    }

    fn running(kind: Kind) -> (Configuration, Box<dyn Component>) {
        let c = Configuration::defaults(kind);
        let mut s = c.component();
        s.setup_experiment(0.0).unwrap();
        s.enter_initialization().unwrap();
        s.exit_initialization().unwrap();
        (c, s)
    }

    #[test]
    fn a_parameter_set_before_initialization_is_used_and_a_bad_one_fails_exit() {
        let c = Configuration::defaults(Kind::Pid);
        let mut s = c.component();
        s.enter_initialization().unwrap();
        s.set(vr(&c, "bias"), Family::Real, 2.5).unwrap();
        s.exit_initialization().unwrap();
        // Before the first sample the command is the bias.
        assert_eq!(s.get(vr(&c, "command"), Family::Real).unwrap(), 2.5);

        let mut s = c.component();
        s.set(vr(&c, "output_max"), Family::Real, -1.0).unwrap();
        s.enter_initialization().unwrap();
        let e = s.exit_initialization().unwrap_err();
        assert!(e.contains("output_max"), "{e}");
        assert_eq!(s.mode(), Mode::Error);
        // Reset brings the start values back and the instance recovers.
        s.reset();
        s.enter_initialization().unwrap();
        s.exit_initialization().unwrap();
    }

    #[test]
    fn the_step_must_be_the_sample_period() {
        let (c, mut s) = running(Kind::RbfPid);
        let dt = s.get(vr(&c, "dt_s"), Family::Real).unwrap();
        let e = s.do_step(0.0, 2.0 * dt).unwrap_err();
        assert!(e.contains("communicationStepSize"), "{e}");
        assert_eq!(s.mode(), Mode::Error);
        let (_, mut s) = running(Kind::RbfPid);
        s.do_step(0.0, dt * (1.0 + 0.1 * STEP_SIZE_RELATIVE_TOLERANCE)).unwrap();
        assert!((s.time() - dt).abs() <= 2.0 * STEP_SIZE_RELATIVE_TOLERANCE * dt);
    }

    #[test]
    fn a_negative_non_finite_or_unresolvable_time_or_step_is_an_error() {
        let dt = 1e-3;
        for (t, h, needle) in [
            (-1.0, dt, "negative"),
            (-1e-12, dt, "negative"),
            (f64::NAN, dt, "not finite"),
            (f64::INFINITY, dt, "not finite"),
            (1e308, dt, "too large"),
            (1e12, dt, "too large"),
            (0.0, -dt, "finite step > 0"),
            (0.0, f64::NAN, "finite step > 0"),
            (0.0, f64::INFINITY, "finite step > 0"),
        ] {
            let (_, mut s) = running(Kind::Pid);
            let e = s.do_step(t, h).unwrap_err();
            assert!(e.starts_with("fmi2DoStep") && e.contains(needle), "t = {t}, h = {h}: {e}");
            assert_eq!(s.mode(), Mode::Error, "t = {t}, h = {h}");
        }
        // The edges that are fine: t = 0, and t = 10⁴ s (2.8 h at 1 kHz).
        for t in [0.0, 1e4] {
            let (_, mut s) = running(Kind::Pid);
            s.do_step(t, dt).unwrap();
        }
        for (start, needle) in [(-1.0, "negative"), (f64::NAN, "not finite"), (1e308, "too large")] {
            let mut s = Configuration::defaults(Kind::RbfPid).component();
            let e = s.setup_experiment(start).unwrap_err();
            assert!(e.starts_with("fmi2SetupExperiment") && e.contains(needle), "{start}: {e}");
            assert_eq!(s.mode(), Mode::Error);
        }
    }

    #[test]
    fn fixed_parameters_cannot_change_after_initialization_but_may_be_rewritten() {
        let (c, mut s) = running(Kind::RbfPid);
        let kp = vr(&c, "gains.kp");
        let now = s.get(kp, Family::Real).unwrap();
        s.set(kp, Family::Real, now).unwrap();
        assert!(s.set(kp, Family::Real, now + 1.0).unwrap_err().contains("fixed parameter"));
    }

    #[test]
    fn wrong_family_unknown_reference_and_setting_an_output_are_errors() {
        let (c, mut s) = running(Kind::RrnnSmc);
        assert!(s.get(vr(&c, "law"), Family::Real).unwrap_err().contains("Enumeration"));
        let (_, mut s) = running(Kind::RrnnSmc);
        assert!(s.get(100_000, Family::Real).unwrap_err().contains("does not exist"));
        let (_, mut s) = running(Kind::RrnnSmc);
        assert!(s.set(vr(&c, "command"), Family::Real, 1.0).is_err());
        let (_, mut s) = running(Kind::RrnnSmc);
        assert!(s.set(vr(&c, "law"), Family::Integer, 7.0).unwrap_err().contains("enumeration"));
    }

    #[test]
    fn a_saved_state_replays_the_same_samples() {
        let (c, mut s) = running(Kind::RbfPid);
        let (r, y, u) = (vr(&c, "reference"), vr(&c, "measurement"), vr(&c, "command"));
        let dt = 1e-3;
        let drive = |s: &mut Box<dyn Component>, k: usize| -> f64 {
            s.set(r, Family::Real, 4.0).unwrap();
            s.set(y, Family::Real, 4.0 + 0.1 * (k as f64 * 0.05).sin()).unwrap();
            s.do_step(k as f64 * dt, dt).unwrap();
            s.get(u, Family::Real).unwrap()
        };
        for k in 0..100 {
            drive(&mut s, k);
        }
        let saved = s.get_state();
        let first: Vec<f64> = (100..200).map(|k| drive(&mut s, k)).collect();
        s.set_state(saved.as_ref()).unwrap();
        let again: Vec<f64> = (100..200).map(|k| drive(&mut s, k)).collect();
        assert_eq!(first, again);
        // A state of another controller is refused.
        let (_, other) = running(Kind::RrnnSmc);
        assert!(s.set_state(other.get_state().as_ref()).is_err());
    }

    #[test]
    fn reset_returns_to_the_start() {
        let (c, mut s) = running(Kind::RrnnSmc);
        let (r, u) = (vr(&c, "reference.angle_rad"), vr(&c, "command"));
        let run = |s: &mut Box<dyn Component>| -> Vec<f64> {
            (0..50)
                .map(|k| {
                    s.set(r, Family::Real, 1e-3 * k as f64).unwrap();
                    s.do_step(k as f64 * 1e-3, 1e-3).unwrap();
                    s.get(u, Family::Real).unwrap()
                })
                .collect()
        };
        let first = run(&mut s);
        s.reset();
        assert_eq!(s.mode(), Mode::Instantiated);
        s.enter_initialization().unwrap();
        s.exit_initialization().unwrap();
        assert_eq!(run(&mut s), first);
        assert!(first.iter().any(|u| *u != 0.0));
    }

    #[test]
    fn the_preload_is_applied_at_exit_initialization_and_again_after_reset() {
        let mut c = Configuration::defaults(Kind::RrnnSmc);
        c.set_text("initial_command_a", "0.3").unwrap();
        let names = ["reference.angle_rad", "reference.rate_rad_s", "measurement.angle_rad", "command"];
        let [r, rate, y, u] = names.map(|n| vr(&c, n));
        // Initializes, checks the command the drive holds before the first
        // sample, and runs 20 samples starting on the trajectory θ = 2t.
        let run = |s: &mut Box<dyn Component>, before: f64| -> Vec<f64> {
            s.enter_initialization().unwrap();
            s.exit_initialization().unwrap();
            assert_eq!(s.get(u, Family::Real).unwrap(), before);
            (0..20)
                .map(|k| {
                    let t = k as f64 * 1e-3;
                    s.set(r, Family::Real, 2.0 * t).unwrap();
                    s.set(rate, Family::Real, 2.0).unwrap();
                    s.set(y, Family::Real, 2.0 * t - 1e-5 * k as f64).unwrap();
                    s.do_step(t, 1e-3).unwrap();
                    s.get(u, Family::Real).unwrap()
                })
                .collect()
        };
        let mut s = c.component();
        let first = run(&mut s, 0.3);
        assert!((first[0] - 0.3).abs() < 1e-12, "{}", first[0]);
        s.reset();
        assert_eq!(run(&mut s, 0.3), first);
        // Without the preload the first command on the trajectory is 0.
        let unloaded = run(&mut Configuration::defaults(Kind::RrnnSmc).component(), 0.0);
        assert_eq!(unloaded[0], 0.0);
    }
}
