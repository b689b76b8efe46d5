//! # neuroctl-ledger
//!
//! The claims ledger (`neuroctl claims`): every testable claim of both
//! papers, with a verdict and its uncertainty over what the papers leave
//! unknown.
//!
//! **Data, not code.** The claims are `claims/paper-a.toml` and
//! `claims/paper-b.toml`, the unknowns `claims/priors-a.toml` and
//! `claims/priors-b.toml` (compiled in; [`defs`]). A *study* is a scenario
//! and the controller variants run on it; a *claim* names a study, a
//! statistic over the variants' observables, the paper's value and a test.
//!
//! **Paired Monte Carlo on shared rigs** ([`plan`]). Draw i of a paper is
//! one rig: every prior of the paper is drawn from a stream of its own
//! (seeded by the ledger seed, the paper and the prior's id) at index i,
//! so every study of the paper sees the same rig in draw i, and one
//! `sim.seed` ([`neuroctl_sim::sweep::sample_seed`]); every variant of a
//! study runs with those same values and that same seed, so a ratio
//! between two controllers is a paired comparison. A prior may be limited
//! to some variants (the disturbance of a robustness claim), and a variant
//! may override keys after the priors (`set`) or multiply a key by a
//! factor (`scale`).
//!
//! **Feasible rigs only** ([`ledger`]). Each system declares feasibility
//! rules ([`neuroctl_sim::system::SystemScenario::feasibility`]); a
//! candidate whose rig breaks one is never simulated, and the prior ledger
//! of a study is its first N feasible candidates (rejection, the
//! infeasible ones counted by rule).
//!
//! **Calibration** ([`abc`]). A paper's `[calibration]` names what it
//! reports for its *baseline*; rejection ABC accepts the candidates whose
//! baseline runs land within the documented band of every target, and the
//! claims are judged again on the accepted candidates: "given a rig on
//! which the paper's baseline behaves as printed, does the paper's
//! controller do what the paper says?".
//!
//! **Statistics and verdicts** ([`evaluate`]): per draw a `ratio`, `holds`,
//! `worst_factor`, `geomean_ratio`, `max` or `value`; a draw in which both
//! sides lost or faulted is excluded and counted, never a tie. Over the
//! draws the 90 % interval decides `holds`, `fails`, `no-difference` (inside
//! the claim's equivalence band), `untestable` or `depends` (a named
//! unknown decides it, [`stats::prcc`]), and the paper's value against the
//! interval gives the `effect` (consistent, smaller, larger).
//!
//! **Sharding** ([`ledger::run_draws`], [`ledger::merge`],
//! [`ledger::verify`]): `--shard I/N` runs the I-th contiguous slice of
//! every paper's candidates and writes `draws.json`; `claims-merge` joins
//! the shards, checks them against their plan and evaluates the same
//! ledger, byte for byte.

#![deny(missing_docs)]

pub mod abc;
pub mod defs;
pub mod evaluate;
pub mod identified;
pub mod ledger;
pub mod observe;
pub mod plan;
pub mod stats;

pub use defs::{Definitions, DefsError};
pub use evaluate::{evaluate, Ledger};
pub use ledger::{merge, run_draws, verify, Draws, LedgerSpec};
pub use stats::{Effect, Test, Verdict};

/// The default number of feasible draws per study of `neuroctl claims` and
/// of `reproduce` (the calibrations' pools multiply it; docs/ledger.md#cost).
pub const DEFAULT_SAMPLES: usize = 64;

/// Draws per study with `--quick` (a smoke test: every line and claims.json say so).
pub const QUICK_SAMPLES: usize = 4;

/// The default ledger seed.
pub const DEFAULT_SEED: u64 = 2026;

#[cfg(test)]
mod tests;
