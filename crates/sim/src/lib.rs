//! # neuroctl-sim
//!
//! The common layer every simulated system stands on (std): the scenario
//! schema shared by all systems (`[meta]`, `[sim]`) and its strict
//! parse → validate pipeline, what a system is ([`system::SystemInfo`], the
//! [`system::SystemScenario`] trait) and a [`system::Registry`] to look
//! systems up in, the sampled-data loop driver, the [`trace::Trace`] every
//! run returns, seeded noise, quantizers, faults, sweeps, and atomic output
//! (docs/conventions.md). It knows no system: paper B's maglev
//! (neuroctl-maglev) and paper A's X-Y table (neuroctl-xy) implement its
//! traits, and neuroctl-systems registers both.
//!
//! - [`system`]: [`system::SystemInfo`], [`system::SystemScenario`],
//!   [`system::Scenario`], [`system::Registry`] (`load`, `template`).
//! - [`scenario`]: `[meta]`, `[sim]` and the strict parse/validate pipeline;
//!   [`overrides`] for `--set`; [`error`] for the one-line messages.
//! - [`sampled`]: the loop driver; [`trace`]: the result of a run;
//!   [`run`]: scenario + controller → `result.json` + trace;
//!   [`csv_stream`]: the trace written while the run goes.
//! - [`sweep`]: distributions, plans, shards, summaries; [`rng`],
//!   [`quantize`], [`faults`], [`io`]; [`robust`]: the settings of
//!   `[controller.robust]` both systems share.
#![deny(missing_docs)]

pub mod csv_stream;
pub mod error;
pub mod faults;
pub mod io;
pub mod overrides;
pub mod quantize;
pub mod rng;
pub mod robust;
pub mod run;
pub mod sampled;
pub mod scenario;
pub mod sweep;
pub mod system;
pub mod trace;

pub use error::ScenarioError;
pub use run::{run, RunResult};
pub use scenario::ScenarioTemplate;
pub use system::{Registry, Scenario, SystemScenario};
pub use trace::{Status, Trace};

/// Reads the file at `path`, refusing one longer than `max` bytes (after
/// reading `max + 1`, so an endless device such as `/dev/zero` ends too) and
/// a directory.
pub fn read_limited(path: &std::path::Path, max: u64) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    let file = std::fs::File::open(path)?;
    if file.metadata()?.is_dir() {
        return Err(std::io::Error::new(std::io::ErrorKind::InvalidInput, "is a directory, not a file"));
    }
    let mut bytes = Vec::new();
    file.take(max + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > max {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("larger than the {} KiB limit for this file", max / 1024),
        ));
    }
    Ok(bytes)
}
