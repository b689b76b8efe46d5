//! # neuroctl-systems
//!
//! The registry: every system neuroctl simulates, listed once. Paper A's
//! X-Y table (neuroctl-xy) and paper B's maglev (neuroctl-maglev) each
//! implement the common layer's traits (neuroctl-sim) without knowing of
//! each other; this crate, one level up, puts them in one
//! [`REGISTRY`] (the order of `neuroctl list` and the report), so that a
//! scenario file, a built-in name or a controller name finds its system.
//! It also holds what spans the systems: the papers' experiment lists run
//! in parallel ([`batch`]) and the benchmarks ([`bench`]).
//!
//! ```
//! // Load a built-in scenario with an override, run it, read a metric.
//! let s = neuroctl_systems::load("maglev-sine-10hz", &[("sim.duration_s".into(), "3.5".into())]).unwrap();
//! let (result, trace) = neuroctl_sim::run(&s, Some("pid")).unwrap();
//! assert_eq!(result.status, "ok");
//! let err = result.metrics["ss_max_sq_err_mm2"].as_f64().unwrap();
//! assert!(err < 0.01, "{err} mm²");
//! assert_eq!(trace.time().len(), 3500);
//! ```
#![deny(missing_docs)]

pub mod batch;
pub mod bench;
pub mod identify;

/// The README's Rust examples, compiled and run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../../../README.md")]
struct ReadmeExamples;

pub use neuroctl_sim::{Registry, Scenario, ScenarioError, ScenarioTemplate};

/// Every system, in `neuroctl list` and report order.
pub static REGISTRY: Registry = Registry::new(&[&neuroctl_xy::SYSTEM, &neuroctl_maglev::SYSTEM]);

/// Empties every process-wide memo (the maglev baseline's designs and
/// sensitivity tables), so the next load computes them as a fresh process
/// does (the `process/*` benches).
pub fn clear_caches() {
    neuroctl_maglev::design::clear_cache();
    neuroctl_maglev::sim::SensitivityTable::clear_cache();
}

/// Loads a scenario by built-in name or file path, with `--set` overrides
/// ([`Registry::load`] on [`REGISTRY`]).
pub fn load(spec: &str, overrides: &[(String, String)]) -> Result<Scenario, ScenarioError> {
    REGISTRY.load(spec, overrides)
}

/// Reads and parses a scenario once, for many instantiations
/// ([`Registry::template`] on [`REGISTRY`]).
pub fn template(spec: &str, base: &[(String, String)]) -> Result<ScenarioTemplate, ScenarioError> {
    REGISTRY.template(spec, base)
}

/// Loads a paper B (maglev) scenario by name or path.
pub fn load_maglev(spec: &str) -> Result<neuroctl_maglev::MaglevScenario, ScenarioError> {
    REGISTRY.load_as(spec)
}

/// Loads a paper A (X-Y table) scenario by name or path.
pub fn load_xy(spec: &str) -> Result<neuroctl_xy::XyScenario, ScenarioError> {
    REGISTRY.load_as(spec)
}
