//! Output folders never mix runs: before a command writes into `--out`, it
//! removes what an earlier run of the same command wrote there (and only
//! that: the names it owns), and says so on stderr. Files it does not own
//! are left alone.

use std::path::Path;

/// The entries `neuroctl run` writes.
pub const RUN: &[&str] = &["result.json", "trace.csv", "figures"];
/// The entries `neuroctl sweep` and `sweep-merge` write (`samples/`: the
/// per-sample files of earlier versions, before `samples.jsonl`).
pub const SWEEP: &[&str] = &["sweep.json", "sweep.csv", "samples.jsonl", "samples", "figures"];
/// The entries `neuroctl claims` and `claims-merge` write.
pub const CLAIMS: &[&str] = &["claims.json", "draws.json", "figures"];
/// The entries `neuroctl reproduce` writes.
pub const REPRODUCE: &[&str] =
    &["results.json", "report.html", "report.md", "traces", "results", "figures", "robustness", "tables", "claims"];

/// Removes the entries of `owned` from `dir` (files or folders), and the
/// temporary files (`.NAME.tmp-PID`, [`neuroctl_sim::io::AtomicFile`]) of
/// those entries that a process killed before it could clean up (SIGKILL,
/// a power cut) left there — never one of a process still running; returns
/// how many entries it removed. A missing `dir` is not an error.
pub fn clear(dir: &Path, owned: &[&str]) -> std::io::Result<usize> {
    let stale = remove_stale_temporaries(dir, owned)?;
    if stale > 0 {
        eprintln!(
            "removed {stale} temporary file{} left in {} by a killed run",
            if stale == 1 { "" } else { "s" },
            dir.display()
        );
    }
    let mut removed = 0;
    for name in owned {
        let p = dir.join(name);
        let meta = match std::fs::symlink_metadata(&p) {
            Ok(m) => m,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
            Err(e) => return Err(e),
        };
        if meta.is_dir() {
            std::fs::remove_dir_all(&p)?;
        } else {
            std::fs::remove_file(&p)?;
        }
        removed += 1;
    }
    if removed > 0 {
        eprintln!(
            "cleared {removed} entr{} of an earlier run from {}",
            if removed == 1 { "y" } else { "ies" },
            dir.display()
        );
    }
    Ok(removed)
}

/// The process that wrote `file_name` if it is a temporary file of one of
/// the `owned` entries: `.NAME.tmp-PID`.
fn temporary_of(file_name: &str, owned: &[&str]) -> Option<u32> {
    let rest = file_name.strip_prefix('.')?;
    let (name, pid) = rest.rsplit_once(".tmp-")?;
    if !owned.contains(&name) || pid.is_empty() || !pid.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    pid.parse().ok()
}

/// Whether process `pid` is running (or cannot be told: then it is taken
/// to run, so its files are kept). Linux: `/proc/PID` exists.
fn running(pid: u32) -> bool {
    if !Path::new("/proc/self").exists() {
        return true;
    }
    Path::new("/proc").join(pid.to_string()).exists()
}

/// Removes the temporaries of `owned` entries in `dir` whose process is
/// gone; returns how many.
fn remove_stale_temporaries(dir: &Path, owned: &[&str]) -> std::io::Result<usize> {
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(0),
        Err(e) => return Err(e),
    };
    let mut removed = 0;
    for entry in entries {
        let entry = entry?;
        let name = entry.file_name();
        let Some(pid) = name.to_str().and_then(|n| temporary_of(n, owned)) else { continue };
        if pid == std::process::id() || running(pid) || !entry.file_type()?.is_file() {
            continue;
        }
        match std::fs::remove_file(entry.path()) {
            Ok(()) => removed += 1,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(e),
        }
    }
    Ok(removed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_temporaries_of_owned_entries_name_their_process() {
        assert_eq!(temporary_of(".trace.csv.tmp-1234", RUN), Some(1234));
        assert_eq!(temporary_of(".result.json.tmp-7", RUN), Some(7));
        for other in
            [".notes.txt.tmp-1234", "trace.csv.tmp-1234", ".trace.csv.tmp-", ".trace.csv.tmp-12a", ".trace.csv"]
        {
            assert_eq!(temporary_of(other, RUN), None, "{other}");
        }
        assert!(running(std::process::id()));
    }
}
