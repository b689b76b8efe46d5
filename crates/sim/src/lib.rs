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

/// Reads the file at `path`, refusing a directory and a file longer than
/// `max` bytes: a regular file by its size, before reading anything; any
/// other (a pipe, an endless device such as `/dev/zero`) after reading
/// `max + 1` bytes.
pub fn read_limited(path: &std::path::Path, max: u64) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    let file = std::fs::File::open(path)?;
    let meta = file.metadata()?;
    if meta.is_dir() {
        return Err(std::io::Error::new(std::io::ErrorKind::InvalidInput, "is a directory, not a file"));
    }
    let too_large = |size: String| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("{size}larger than the {} limit for this file", byte_size(max)),
        )
    };
    if meta.is_file() && meta.len() > max {
        return Err(too_large(format!("{} is ", byte_size(meta.len()))));
    }
    let mut bytes = Vec::new();
    file.take(max + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > max {
        return Err(too_large(String::new()));
    }
    Ok(bytes)
}

/// A size in bytes for messages, in the largest binary unit that keeps it
/// at least 1, with up to one decimal (`1 GiB`, `3.5 MiB`, `512 B`).
pub fn byte_size(bytes: u64) -> String {
    let units = ["B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"];
    let mut v = bytes as f64;
    let mut u = 0;
    while v >= 1024.0 && u + 1 < units.len() {
        v /= 1024.0;
        u += 1;
    }
    let text = format!("{v:.1}");
    format!("{} {}", text.strip_suffix(".0").unwrap_or(&text), units[u])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_over_the_limit_is_refused_by_its_size_and_one_at_it_is_read() {
        let dir = std::env::temp_dir().join(format!("neuroctl-read-limited-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("big");
        // Sparse: 3 GiB that occupy no disk.
        std::fs::File::create(&p).unwrap().set_len(3 << 30).unwrap();
        let e = read_limited(&p, 1 << 30).unwrap_err().to_string();
        assert_eq!(e, "3 GiB is larger than the 1 GiB limit for this file");
        std::fs::File::create(&p).unwrap().set_len(1024).unwrap();
        assert_eq!(read_limited(&p, 1024).unwrap().len(), 1024);
        assert!(read_limited(&p, 1023).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
        assert_eq!(
            (byte_size(512), byte_size(1536), byte_size(1 << 20)),
            ("512 B".into(), "1.5 KiB".into(), "1 MiB".into())
        );
    }
}
