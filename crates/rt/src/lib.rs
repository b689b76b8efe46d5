//! # neuroctl-rt
//!
//! Runs the papers' controllers in real time, as both papers did on a PC at
//! 1 kHz with a DAQ card (paper A: encoders and a DAC for the X-Y table;
//! paper B: an ADC and a DAC for the maglev): a loop that keeps the sample
//! period, says when it misses a deadline, and stops safely.
//!
//! - [`rig`]: the I/O boundary, [`rig::RigIo`]: read one measurement and
//!   write one command per sample.
//! - [`sim_rig`]: the simulated rig behind it (the offline loop's plant,
//!   sensor and actuator chains).
//! - [`protocol`]: the UDP packet format between the controller and a rig
//!   process; [`udp`]: the client; [`server`]: the rig process.
//! - [`systems`]: per system, the controller side (the offline loop's own
//!   code), channels, the safe command, metrics.
//! - [`guard`]: the checks every measurement passes before the controller
//!   sees it (finite, inside the rig's declared range, not a replay).
//! - [`runner`]: the timed loop, its overrun policies and miss budget;
//!   [`os`]: the clock, sleep, scheduling and memory-locking calls.
//! - [`realtime`]: `neuroctl rt` end to end.
//!
//! Driven by a simulated rig (in process or over UDP) with no deadline
//! missed, the loop computes exactly the offline trajectory of
//! `neuroctl run`: the same controller code gets the same measurements.
#![deny(missing_docs)]

pub mod guard;
pub mod os;
pub mod protocol;
pub mod realtime;
pub mod rig;
pub mod runner;
pub mod server;
pub mod sim_rig;
pub mod systems;
pub mod udp;

pub use realtime::{run, RigSpec, RtOptions, RtRun};
pub use runner::Policy;
