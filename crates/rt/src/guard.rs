//! The measurement guard: every reading the runner receives is checked
//! before the controller sees it.
//!
//! A reading of sample k is **rejected** when, on any measurement channel i
//! it carries,
//!
//! 1. `non-finite`: y_i is NaN or ±∞;
//! 2. `out of range`: y_i lies outside the rig's declared range
//!    [lo_i, hi_i] ([`crate::rig::RigInfo::measurement_range`]: the ADC's
//!    span for the maglev, the travel's encoder angles for the X-Y table);
//! 3. `sequence from the past`: its sequence number is older than the last
//!    reading accepted, or equal to it with other contents (a replay; the
//!    rig client sees this one, [`crate::udp::UdpRig`], and reports
//!    [`crate::rig::RigError::Rejected`]).
//!
//! A rejected sample is not given to the controller: the last command is
//! written again for it (the trace row has `held = 1` and `rejected = 1`).
//! [`GuardConfig::max_rejects`] rejected readings with no accepted reading
//! between them (default [`DEFAULT_MAX_REJECTS`] = 2) end the run with a
//! fault naming the rule, the channel, the value and the sample; the safe
//! command is then written at once. One reject is tolerated so that a single
//! corrupted reading does not stop a rig; two in a row are a sensor or a
//! link that has failed. The controller's own guard (a non-finite input
//! holds its previous output) stays as a second line.

use std::fmt;

use crate::protocol::CHANNELS;
use crate::rig::{Reading, Span};

/// The default count of consecutive rejected readings that ends a run.
pub const DEFAULT_MAX_REJECTS: u32 = 2;

/// The largest `--max-rejects` (a bound: a rejected reading holds the last
/// command, so more would run a plant open loop for long).
pub const MAX_MAX_REJECTS: u32 = 100;

/// The rule a rejected reading broke.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rule {
    /// A NaN or infinite value.
    NonFinite,
    /// Outside the declared range.
    OutOfRange(Span),
    /// A sequence number from the past: `seq` after `last` was accepted.
    Replayed {
        /// The last sequence number accepted.
        last: u64,
    },
}

/// A rejected reading: the rule, the channel and value, the sequence number.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reject {
    /// The rule broken.
    pub rule: Rule,
    /// The measurement channel (0 for a replay).
    pub channel: usize,
    /// The value on that channel.
    pub value: f64,
    /// The sequence number the reading carried.
    pub seq: u64,
}

impl Reject {
    /// The rule's name, as the fault and `metrics.timing` give it.
    pub fn rule_name(&self) -> &'static str {
        match self.rule {
            Rule::NonFinite => "non-finite",
            Rule::OutOfRange(_) => "out of range",
            Rule::Replayed { .. } => "sequence from the past",
        }
    }
}

impl fmt::Display for Reject {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (i, v) = (self.channel, self.value);
        match self.rule {
            Rule::NonFinite => write!(f, "non-finite measurement y[{i}] = {v}"),
            Rule::OutOfRange(s) => {
                write!(f, "measurement y[{i}] = {v} out of the rig's range [{}, {}]", s.lo, s.hi)
            }
            Rule::Replayed { last } => {
                write!(f, "measurement with a sequence number from the past (seq {} after seq {last})", self.seq)
            }
        }
    }
}

/// What the guard checks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GuardConfig {
    /// Measurement channels in use.
    pub n_measurement: usize,
    /// Their ranges.
    pub range: [Span; CHANNELS],
    /// Consecutive rejected readings that end the run (≥ 1).
    pub max_rejects: u32,
}

impl GuardConfig {
    /// Checks `r`'s measurement channels (rules 1 and 2 of the module docs).
    #[inline]
    pub fn check(&self, r: &Reading) -> Result<(), Reject> {
        for i in 0..self.n_measurement.min(CHANNELS) {
            let value = r.measurement[i];
            let rule = if !value.is_finite() {
                Rule::NonFinite
            } else if !self.range[i].contains(value) {
                Rule::OutOfRange(self.range[i])
            } else {
                continue;
            };
            return Err(Reject { rule, channel: i, value, seq: r.sample });
        }
        Ok(())
    }

    /// The fault reason after the limit was reached with `last`.
    pub fn fault_reason(&self, last: &Reject) -> String {
        format!(
            "measurement rejected {} sample{} in a row ({} rule): {}",
            self.max_rejects,
            if self.max_rejects == 1 { "" } else { "s" },
            last.rule_name(),
            last
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reading(y: [f64; 2]) -> Reading {
        let mut measurement = [f64::NAN; CHANNELS];
        measurement[..2].copy_from_slice(&y);
        Reading { sample: 7, t_s: 0.007, measurement, actuated: [f64::NAN; CHANNELS], state: [f64::NAN; 8] }
    }

    fn guard() -> GuardConfig {
        let mut range = [Span::UNDECLARED; CHANNELS];
        range[0] = Span::new(0.0, 5.0);
        GuardConfig { n_measurement: 2, range, max_rejects: 2 }
    }

    #[test]
    fn finite_values_inside_the_range_pass_and_the_ends_are_inside() {
        let g = guard();
        for y in [[0.0, 1e300], [5.0, -1e300], [2.5, 0.0]] {
            assert_eq!(g.check(&reading(y)), Ok(()), "{y:?}");
        }
        // Channels beyond n_measurement are not looked at (they are NaN here).
        assert_eq!(GuardConfig { n_measurement: 1, ..g }.check(&reading([1.0, f64::NAN])), Ok(()));
    }

    #[test]
    fn a_non_finite_or_out_of_range_value_is_rejected_naming_the_channel_and_the_value() {
        let g = guard();
        for (y, channel, rule) in [
            ([f64::NAN, 1.0], 0, "non-finite"),
            ([1.0, f64::INFINITY], 1, "non-finite"),
            ([1.0, f64::NEG_INFINITY], 1, "non-finite"),
            ([5.000001, 1.0], 0, "out of range"),
            ([-1e-9, 1.0], 0, "out of range"),
        ] {
            let e = g.check(&reading(y)).unwrap_err();
            assert_eq!((e.channel, e.rule_name(), e.seq), (channel, rule, 7), "{y:?}");
            assert_eq!(e.value.to_bits(), y[channel].to_bits());
            let text = g.fault_reason(&e);
            assert!(text.contains(rule) && text.contains(&format!("y[{channel}] = {}", y[channel])), "{text}");
            assert!(!text.contains("sample 7"), "the fault adds the sample itself: {text}");
        }
    }

    #[test]
    fn an_undeclared_range_still_rejects_non_finite_values() {
        let s = Span::UNDECLARED;
        assert!(s.contains(1e308) && s.contains(-1e308));
        assert!(!s.contains(f64::NAN) && !s.contains(f64::INFINITY));
        assert!(!Span::new(1.0, 0.0).is_declared(), "lo > hi is not a range");
    }
}
