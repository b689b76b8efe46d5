//! What a simulated system is to the rest of neuroctl: its [`SystemInfo`]
//! (name, scenario schema, controllers, experiments, built-in scenarios) and
//! the [`SystemScenario`] trait its parsed scenarios implement (loop,
//! metrics, design); and a [`Registry`], the list of systems a document's
//! `meta.system` is looked up in.
//!
//! `run`, `sweep`, `show`, `list`, `design` and the report reach a system
//! only through a registry and the [`SystemScenario`] trait, never by
//! matching on each system. The systems are crates of their own
//! (neuroctl-maglev, neuroctl-xy) that depend on this one; the registry of
//! all of them is neuroctl-systems' `REGISTRY`, one level up, so no system
//! imports another or the list of all (ARCHITECTURE.md, "Adding a system").

use std::any::Any;
use std::fmt::Debug;

use crate::error::{Invalid, ScenarioError};
use crate::sampled::RowSink;
use crate::scenario::{Deser, Meta, ScenarioTemplate, SimSettings, Source};
use crate::trace::Trace;

/// A controller a system offers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ControllerInfo {
    /// Its name on the command line, e.g. `rbf-pid`.
    pub name: &'static str,
    /// One line on what it is.
    pub summary: &'static str,
}

/// One paper experiment: a built-in scenario and the controllers it is run with.
pub type Experiment = (&'static str, &'static [&'static str]);

/// What a system registers.
#[derive(Debug)]
pub struct SystemInfo {
    /// `meta.system` in scenario files, e.g. `maglev`.
    pub name: &'static str,
    /// One line on what it is.
    pub title: &'static str,
    /// The paper it reproduces (short label used by `--paper`: `a`, `b`).
    pub paper: &'static str,
    /// Its controllers.
    pub controllers: &'static [ControllerInfo],
    /// The paper's experiments, in report order.
    pub experiments: &'static [Experiment],
    /// Parses a document of this system (its table tells which keys were
    /// given) and resolves its computed defaults; validation follows in
    /// [`SystemScenario::validate`].
    pub parse: fn(src: &Source) -> Result<Scenario, Deser>,
    /// `--set` overrides that shorten one of its experiments for smoke tests
    /// (`--quick`): every metric window still exists.
    pub quick_overrides: fn(scenario: &str) -> &'static [(&'static str, &'static str)],
    /// `(name, TOML text)` of its built-in scenarios.
    pub builtins: &'static [(&'static str, &'static str)],
}

impl SystemInfo {
    /// The controller named `name`, if this system offers it.
    pub fn controller(&self, name: &str) -> Option<&'static ControllerInfo> {
        self.controllers.iter().find(|c| c.name == name)
    }

    /// [`Self::quick_overrides`] of `scenario` as owned `--set` pairs.
    pub fn quick_set(&self, scenario: &str) -> Vec<(String, String)> {
        (self.quick_overrides)(scenario).iter().map(|(k, v)| (k.to_string(), v.to_string())).collect()
    }
}

/// One documented feasibility rule of a rig, evaluated on a scenario
/// ([`SystemScenario::feasibility`]): a rig that breaks one cannot run the
/// experiment (an actuator that cannot lift the ball, a baseline whose
/// nominal loop is unstable), so the claims ledger never simulates it into
/// a verdict. Every rule compares one number with one limit.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Feasibility {
    /// A short stable id, e.g. `lift` or `baseline-stable-x`.
    pub rule: String,
    /// The rule in words, with its reason (docs/ledger.md lists them).
    pub text: String,
    /// The number the rule tests.
    pub value: f64,
    /// The limit it is compared with.
    pub limit: f64,
    /// How: [`Bound::AtLeast`] (value ≥ limit) or [`Bound::Below`] (value < limit).
    pub bound: Bound,
}

/// How a feasibility rule compares its value with its limit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Bound {
    /// Feasible when value ≥ limit.
    AtLeast,
    /// Feasible when value < limit.
    Below,
}

impl Bound {
    /// True when `value` satisfies the bound `limit` (NaN never does).
    pub fn holds(self, value: f64, limit: f64) -> bool {
        match self {
            Bound::AtLeast => value >= limit,
            Bound::Below => value < limit,
        }
    }
}

impl Feasibility {
    /// True when the rig satisfies the rule.
    pub fn ok(&self) -> bool {
        self.bound.holds(self.value, self.limit)
    }
}

/// A parsed scenario of one system, behind the registry's common interface.
pub trait SystemScenario: Debug + Send + Sync + 'static {
    /// The system's registry entry.
    fn system(&self) -> &'static SystemInfo;
    /// `[meta]`.
    fn meta(&self) -> &Meta;
    /// `[meta]`, to rename a variant.
    fn meta_mut(&mut self) -> &mut Meta;
    /// The `[sim]` settings.
    fn sim(&self) -> SimSettings;
    /// Sets `sim.seed` (for `--seed`).
    fn set_seed(&mut self, seed: u64);
    /// The resolved document as TOML (without the header comments).
    fn body_toml(&self) -> Result<String, toml::ser::Error>;
    /// The resolved document as a TOML table: [`Self::body_toml`] parsed,
    /// serialized straight to the table without the text.
    fn body_table(&self) -> Result<toml::Table, toml::ser::Error>;
    /// Checks every value.
    fn validate(&self) -> Result<(), Invalid>;
    /// Runs `controller` (one of [`SystemInfo::controllers`]) and returns
    /// the trace and the metrics; `None` for a controller this system does
    /// not offer.
    fn simulate(&self, controller: &str) -> Option<(Trace, serde_json::Value)> {
        self.simulate_into(controller, None)
    }
    /// [`Self::simulate`], handing the trace to `sink` as it grows.
    fn simulate_into(&self, controller: &str, sink: Option<&mut dyn RowSink>) -> Option<(Trace, serde_json::Value)> {
        let trace = self.loop_into(controller, sink)?;
        let m = self.metrics(controller, &trace)?;
        Some((trace, m))
    }
    /// Runs `controller`'s loop to its end and returns the trace; `None`
    /// for a controller this system does not offer.
    fn loop_for(&self, controller: &str) -> Option<Trace> {
        self.loop_into(controller, None)
    }
    /// [`Self::loop_for`], handing the trace to `sink` as it grows
    /// ([`crate::sampled::simulate_into`]).
    fn loop_into(&self, controller: &str, sink: Option<&mut dyn RowSink>) -> Option<Trace>;
    /// The metrics of `trace`, a run of `controller` on this scenario (the
    /// `metrics` of `result.json`); `None` for an unknown controller. The
    /// real-time runner computes its metrics here too.
    fn metrics(&self, controller: &str, trace: &Trace) -> Option<serde_json::Value>;
    /// The keys whose values are computed from other keys when a document
    /// does not give them (e.g. the equilibrium current, the designed
    /// gains). `neuroctl show` prints them as comments, so that an edited
    /// file re-derives them exactly as `--set` does.
    fn derived_keys(&self) -> &'static [&'static str] {
        &[]
    }
    /// The rig's feasibility rules evaluated on this scenario (empty: the
    /// system declares none). The claims ledger checks them on every drawn
    /// rig before it simulates it (docs/ledger.md#feasible-rigs).
    fn feasibility(&self) -> Vec<Feasibility> {
        Vec::new()
    }
    /// The control-design report of `neuroctl design`, if the system has one.
    fn design_report(&self) -> Option<String>;
    /// The same analysis as JSON (`neuroctl design --json`), if the system
    /// has one; paper A's is `{"axes": [{"axis", "spectral_radius",
    /// "gain_margin_db", "phase_margin_deg", "crossover_hz", "mode_hz",
    /// "closed_loop_poles", …}, …]}`.
    fn design_json(&self) -> Option<serde_json::Value> {
        None
    }
    /// The operating points of [`Self::linearize`], each as `KEY=VALUE`
    /// pairs (`neuroctl design --plots` draws one set of figures per point);
    /// empty if the system has no linear model.
    fn operating_points(&self) -> Vec<Vec<(String, String)>> {
        Vec::new()
    }
    /// The linear models of the loop at the operating point `at` (`--at
    /// KEY=VALUE` pairs; empty: the system's default point) for `neuroctl
    /// linearize` ([`neuroctl_analysis::linear`]); `None` if the system has none.
    fn linearize(
        &self,
        _at: &[(String, String)],
    ) -> Option<Result<neuroctl_analysis::linear::LinearModels, neuroctl_analysis::linear::LinearizeError>> {
        None
    }
    /// A boxed copy.
    fn clone_box(&self) -> Box<dyn SystemScenario>;
    /// For downcasting to the system's own scenario type.
    fn as_any(&self) -> &dyn Any;
    /// Equality with another system's scenario (false across systems).
    fn eq_dyn(&self, other: &dyn SystemScenario) -> bool;
}

/// Implements the boilerplate of [`SystemScenario`] (`body_toml`,
/// `body_table`, `clone_box`, `as_any`, `eq_dyn`) for a `Clone + PartialEq +
/// Serialize` scenario type.
#[macro_export]
macro_rules! scenario_boilerplate {
    () => {
        fn body_toml(&self) -> Result<String, toml::ser::Error> {
            toml::to_string(self)
        }
        fn body_table(&self) -> Result<toml::Table, toml::ser::Error> {
            toml::Table::try_from(self)
        }
        fn clone_box(&self) -> Box<dyn $crate::system::SystemScenario> {
            Box::new(self.clone())
        }
        fn as_any(&self) -> &dyn std::any::Any {
            self
        }
        fn eq_dyn(&self, other: &dyn $crate::system::SystemScenario) -> bool {
            other.as_any().downcast_ref::<Self>().is_some_and(|o| o == self)
        }
    };
}

/// A parsed, validated scenario of any registered system.
#[derive(Debug)]
pub struct Scenario(Box<dyn SystemScenario>, Vec<&'static str>, Option<&'static Registry>);

impl Scenario {
    /// Wraps a system's scenario.
    pub fn new(s: impl SystemScenario) -> Self {
        Self(Box::new(s), Vec::new(), None)
    }

    /// The registry the scenario was parsed with (what an unknown
    /// controller's message searches), if it came from a document.
    pub fn registry(&self) -> Option<&'static Registry> {
        self.2
    }

    /// Records the registry it was parsed with (the parser's job).
    pub(crate) fn set_registry(&mut self, registry: &'static Registry) {
        self.2 = Some(registry);
    }

    /// The derived keys ([`SystemScenario::derived_keys`]) the source
    /// document did not give, so their values were computed.
    pub fn derived(&self) -> &[&'static str] {
        &self.1
    }

    /// Records which derived keys were computed (the parser's job).
    pub(crate) fn set_derived(&mut self, keys: Vec<&'static str>) {
        self.1 = keys;
    }

    /// The system's own scenario type, e.g. `MaglevScenario`.
    pub fn downcast<T: SystemScenario>(&self) -> Option<&T> {
        self.0.as_any().downcast_ref::<T>()
    }

    /// The controllers this scenario's system offers.
    pub fn controllers(&self) -> &'static [ControllerInfo] {
        self.0.system().controllers
    }
}

impl std::ops::Deref for Scenario {
    type Target = dyn SystemScenario;
    fn deref(&self) -> &Self::Target {
        &*self.0
    }
}

impl std::ops::DerefMut for Scenario {
    fn deref_mut(&mut self) -> &mut Self::Target {
        &mut *self.0
    }
}

impl Clone for Scenario {
    fn clone(&self) -> Self {
        Self(self.0.clone_box(), self.1.clone(), self.2)
    }
}

impl PartialEq for Scenario {
    fn eq(&self, other: &Self) -> bool {
        self.0.eq_dyn(&*other.0)
    }
}

/// A list of systems: where a document's `meta.system` is looked up, and
/// the built-in scenarios are found by name. neuroctl-systems' `REGISTRY`
/// lists every system; a system's own (`OWN`) lists itself, for its tests.
#[derive(Debug)]
pub struct Registry {
    systems: &'static [&'static SystemInfo],
}

impl Registry {
    /// The registry of `systems`, in `neuroctl list` and report order.
    pub const fn new(systems: &'static [&'static SystemInfo]) -> Self {
        Self { systems }
    }

    /// The systems, in order.
    pub fn systems(&self) -> &'static [&'static SystemInfo] {
        self.systems
    }

    /// The system registered under `name`.
    pub fn find(&self, name: &str) -> Option<&'static SystemInfo> {
        self.systems.iter().copied().find(|s| s.name == name)
    }

    /// The registered systems' names.
    pub fn names(&self) -> Vec<&'static str> {
        self.systems.iter().map(|s| s.name).collect()
    }

    /// The system that offers the controller `name`, if any.
    pub fn system_of_controller(&self, name: &str) -> Option<&'static SystemInfo> {
        self.systems.iter().copied().find(|s| s.controller(name).is_some())
    }

    /// `(name, TOML text)` of every built-in scenario, system by system.
    pub fn builtins(&self) -> impl Iterator<Item = (&'static str, &'static str)> + Clone {
        self.systems.iter().flat_map(|s| s.builtins.iter().copied())
    }

    /// The TOML text of the built-in scenario `name`.
    pub fn builtin(&self, name: &str) -> Option<&'static str> {
        self.builtins().find(|(n, _)| *n == name).map(|(_, t)| t)
    }

    /// Loads a scenario by built-in name or file path, with `--set`
    /// overrides: [`Self::template`] instantiated with no further overrides.
    pub fn load(&'static self, spec: &str, overrides: &[(String, String)]) -> Result<Scenario, ScenarioError> {
        self.template(spec, overrides)?.instantiate(&[])
    }

    /// Reads and parses a scenario by built-in name or file path once,
    /// checks the file as written and applies the `base` overrides: a
    /// template that [`ScenarioTemplate::instantiate`] turns into the
    /// scenario of each set of further overrides (a sweep's samples) without
    /// reading the text again.
    pub fn template(&'static self, spec: &str, base: &[(String, String)]) -> Result<ScenarioTemplate, ScenarioError> {
        if let Some(text) = self.builtin(spec) {
            return ScenarioTemplate::parse(self, &format!("built-in scenario `{spec}`"), text, base);
        }
        let path = std::path::Path::new(spec);
        if !path.exists() {
            // A path (or a file name) that is not there, or a mistyped built-in.
            if spec.contains(std::path::MAIN_SEPARATOR) || spec.contains('/') || spec.ends_with(".toml") {
                return Err(ScenarioError::NotFound(spec.into()));
            }
            let suggestion = crate::error::closest(spec, self.builtins().map(|(n, _)| n));
            return Err(ScenarioError::Unknown { name: spec.into(), suggestion });
        }
        let bytes = crate::read_limited(path, crate::error::MAX_SCENARIO_BYTES)
            .map_err(|e| ScenarioError::Io { origin: spec.into(), message: e.to_string() })?;
        let text = String::from_utf8(bytes).map_err(|e| ScenarioError::Toml {
            origin: spec.into(),
            line: None,
            column: None,
            message: format!("not UTF-8 text (invalid byte at offset {})", e.utf8_error().valid_up_to()),
        })?;
        ScenarioTemplate::parse(self, spec, &text, base)
    }

    /// Loads a scenario of one system's type (e.g. `MaglevScenario`).
    pub fn load_as<T: SystemScenario + Clone>(&'static self, spec: &str) -> Result<T, ScenarioError> {
        let s = self.load(spec, &[])?;
        s.downcast::<T>().cloned().ok_or_else(|| ScenarioError::WrongSystem {
            name: spec.into(),
            system: s.system().name.into(),
            wanted: std::any::type_name::<T>().rsplit("::").next().unwrap_or("other").into(),
        })
    }
}
