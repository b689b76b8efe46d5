//! Run-time fault detection shared by the loops: actuator saturation held
//! too long. (Non-finite values, contacts and travel ends are checked in
//! each loop, where their meaning is known.)

/// Tracks how long an actuator has been held at a limit.
#[derive(Debug, Clone, Copy)]
pub struct SaturationWatch {
    limit_s: f64,
    since: Option<f64>,
}

impl SaturationWatch {
    /// Faults after `limit_s` seconds of continuous saturation; 0 disables.
    pub fn new(limit_s: f64) -> Self {
        Self { limit_s, since: None }
    }

    /// Feeds one sample at time `t`; returns the fault reason when the limit
    /// has been exceeded.
    pub fn check(&mut self, t: f64, saturated: bool) -> Option<String> {
        if self.limit_s <= 0.0 || !saturated {
            self.since = None;
            return None;
        }
        let start = *self.since.get_or_insert(t);
        // The limit as the user gave it, short (1e-308, not 308 zeros).
        (t - start > self.limit_s)
            .then(|| format!("actuator saturated for longer than {} s", crate::error::num(self.limit_s)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn saturation_faults_only_when_held_past_the_limit() {
        let mut w = SaturationWatch::new(0.01);
        for k in 0..10 {
            assert!(w.check(k as f64 * 1e-3, true).is_none());
        }
        assert!(w.check(0.0105, true).is_some());
        // A tiny limit reads as the user wrote it.
        let mut w = SaturationWatch::new(1e-308);
        assert!(w.check(0.0, true).is_none());
        assert_eq!(w.check(1e-3, true).unwrap(), "actuator saturated for longer than 1e-308 s");
        // Leaving saturation resets the clock.
        let mut w = SaturationWatch::new(0.01);
        for k in 0..100 {
            assert!(w.check(k as f64 * 1e-3, k % 5 != 0).is_none());
        }
        let mut off = SaturationWatch::new(0.0);
        assert!((0..1000).all(|k| off.check(k as f64, true).is_none()));
    }

    #[test]
    fn saturation_exactly_at_the_limit_is_not_yet_a_fault() {
        // "Longer than" the limit: held for exactly 0.5 s is allowed.
        let mut w = SaturationWatch::new(0.5);
        assert!(w.check(1.0, true).is_none());
        assert!(w.check(1.5, true).is_none());
        let reason = w.check(1.625, true).expect("held past the limit");
        assert!(reason.contains("0.5 s"), "{reason}");
    }
}
