//! Plant models of the two papers.
//!
//! - [`maglev`]: paper B's magnetic-levitation ball with its coil, current
//!   amplifier and gap sensor (SPEC §3.1).
//! - [`xy_table`]: paper A's two-axis PMSM table with Stribeck friction and
//!   cross-coupling (SPEC §2.1).
pub mod maglev;
pub mod xy_table;
