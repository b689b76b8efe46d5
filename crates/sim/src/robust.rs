//! The settings of `[controller.robust]` both systems share: how an adapted
//! parameter is kept in its set and what the adaptation does while the
//! command is saturated, as scenario values (`"clamp"`, `"freeze"`, …), and
//! the checks of the numbers both tables have. The laws are the core's
//! (`neuroctl_core::control::robust`, docs/robust-adaptation.md); each
//! system's `[controller.robust]` table, with its own rules (the dead zone
//! from its sensor), is in its crate.

use neuroctl_core::control::robust::{Bound, SaturationRule};
use serde::{Deserialize, Serialize};

use crate::error::{check::range, Invalid};

/// [`Bound`] as a scenario value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BoundSetting {
    /// `"clamp"`: clamp into the set (the default, the code's historical clamp).
    #[default]
    Clamp,
    /// `"project"`: the smooth projection operator into the same set.
    Project,
    /// `"off"`: no bound.
    Off,
}

impl From<BoundSetting> for Bound {
    fn from(b: BoundSetting) -> Self {
        match b {
            BoundSetting::Clamp => Bound::Clamp,
            BoundSetting::Project => Bound::Project,
            BoundSetting::Off => Bound::Off,
        }
    }
}

/// [`SaturationRule`] as a scenario value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SaturationSetting {
    /// `"ignore"`: adapt as if unsaturated (the papers' laws, the default).
    #[default]
    Ignore,
    /// `"freeze"`: hold every adapted parameter (and the integral) while saturated.
    Freeze,
    /// `"conditional"`: hold a step only while it pushes the command further into its limit.
    Conditional,
}

impl From<SaturationSetting> for SaturationRule {
    fn from(s: SaturationSetting) -> Self {
        match s {
            SaturationSetting::Ignore => SaturationRule::Ignore,
            SaturationSetting::Freeze => SaturationRule::Freeze,
            SaturationSetting::Conditional => SaturationRule::Conditional,
        }
    }
}

/// The largest leak rate a scenario may ask for (1/s): a time constant of
/// 1 µs, far below any sample period.
pub const MAX_LEAK_PER_S: f64 = 1e6;

/// The largest multiple of a rule a scenario may ask for.
pub const MAX_RULE_FACTOR: f64 = 1e3;

/// Checks the factors every `[controller.robust]` has (multiples of their
/// rules: `sigma`, `e_sigma`, `dead_zone`) in [0, [`MAX_RULE_FACTOR`]] and
/// the projection band in (0, 0.5] (`prefix` is the table's key).
pub fn check_common(prefix: &str, sigma: f64, e_sigma: f64, dead_zone: f64, band: f64) -> Result<(), Invalid> {
    range(&format!("{prefix}.sigma"), sigma, 0.0, MAX_RULE_FACTOR)?;
    range(&format!("{prefix}.e_sigma"), e_sigma, 0.0, MAX_RULE_FACTOR)?;
    range(&format!("{prefix}.dead_zone"), dead_zone, 0.0, MAX_RULE_FACTOR)?;
    range(&format!("{prefix}.projection_band"), band, 1e-6, 0.5)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_map_to_the_core_values_and_default_to_the_papers() {
        assert_eq!(Bound::from(BoundSetting::default()), Bound::Clamp);
        assert_eq!(Bound::from(BoundSetting::Project), Bound::Project);
        assert_eq!(Bound::from(BoundSetting::Off), Bound::Off);
        assert_eq!(SaturationRule::from(SaturationSetting::default()), SaturationRule::Ignore);
        assert_eq!(SaturationRule::from(SaturationSetting::Freeze), SaturationRule::Freeze);
        assert_eq!(SaturationRule::from(SaturationSetting::Conditional), SaturationRule::Conditional);
    }

    #[test]
    fn the_common_checks_name_the_key_out_of_range() {
        assert!(check_common("controller.robust", 0.1, 0.0, 1.0, 0.1).is_ok());
        for (args, key) in [
            ((-0.1, 0.0, 1.0, 0.1), "sigma"),
            ((0.0, f64::NAN, 1.0, 0.1), "e_sigma"),
            ((0.0, 0.0, -1.0, 0.1), "dead_zone"),
            ((0.0, 0.0, 1.0, 0.0), "projection_band"),
            ((0.0, 0.0, 1.0, 0.6), "projection_band"),
        ] {
            let e = check_common("controller.robust", args.0, args.1, args.2, args.3).unwrap_err();
            assert!(e.to_string().contains(&format!("controller.robust.{key}")), "{e}");
        }
    }
}
