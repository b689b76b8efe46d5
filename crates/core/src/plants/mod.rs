//! Plant models of the two papers.
//!
//! - [`maglev`]: paper B's magnetic-levitation ball with its coil, current
//!   amplifier and gap sensor (SPEC §3.1).
pub mod maglev;
