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

/// Removes the entries of `owned` from `dir` (files or folders); returns how
/// many it removed. A missing `dir` is not an error.
pub fn clear(dir: &Path, owned: &[&str]) -> std::io::Result<usize> {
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
