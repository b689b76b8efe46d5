//! # neuroctl-report
//!
//! Turns finished experiments into the report: the claims ledger first
//! (every claim with its interval and verdict, [`claims`]), then the papers' Tables 1–3
//! beside ours, a paragraph per table on where and why we differ, the
//! papers' figures regenerated from simulation, and the command, version and
//! seed that produced them — as one self-contained HTML file (figures inline
//! as SVG, no external resources, readable without JavaScript) and as
//! Markdown with PNG figures.
#![deny(missing_docs)]

pub mod analysis_figures;
pub mod claims;
pub mod contents;
pub mod figures;
pub mod html;
pub mod paper;
pub mod robust;
pub mod run_figures;
pub mod sweep;
pub mod tables;

pub use contents::{build, Provenance, Report, Study};

use std::path::Path;

use neuroctl_sim::io::write_atomic;

/// Writes `DIR/figures/*.svg`, `*.png`, `DIR/report.html` and
/// `DIR/report.md`, each atomically. The documents are written last, so an
/// interrupted run leaves the previous report or none.
pub fn write(dir: &Path, report: &Report) -> Result<(), String> {
    let figs = dir.join("figures");
    std::fs::create_dir_all(&figs).map_err(|e| format!("{}: {e}", figs.display()))?;
    for f in report.ledger.iter().flat_map(|l| &l.figures).chain(&report.figures) {
        figures::write_figure(&figs, f, report.axes_of(&f.name))?;
    }
    let html = html::to_html(report)?;
    let md = html::to_markdown(report);
    for (name, text) in [("report.md", md.as_str()), ("report.html", html.as_str())] {
        let path = dir.join(name);
        write_atomic(&path, |w| w.write_all(text.as_bytes())).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    Ok(())
}
