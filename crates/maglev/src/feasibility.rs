//! The feasibility rules of paper B's rig (docs/ledger.md#feasible-rigs):
//! what a drawn rig must satisfy before the claims ledger simulates it.
//!
//! ```text
//! lift             I_avail = min(σ · U_max, I_max, V_rail / R)  ≥  LIFT_MARGIN · I₀(Y_lift)
//!                  (a voltage-driven coil: I_avail = min(G_v · U_max, V_rail) / R)
//!                  I₀(Y) = sqrt(m g / F(Y, 1 A)) (eq. 2, the equilibrium current),
//!                  Y_lift = max(floor gap, initial gap, largest reference gap)
//! baseline-stable  ρ(Y_d) < 1: the spectral radius of the sampled loop of the *drawn* rig
//!                  closed by the baseline's gains at the design gap Y_d
//!                  (design.rs, `LoopModel::spectral_radius`)
//! ```
//!
//! **lift.** Paper B's ball rests on the floor (8 mm) before every
//! experiment and "more than 7 A is needed to lift it" (§肆). The current
//! the rig can put through the coil is the least of three: the amplifier's
//! transconductance times the DAC's largest output (eq. 8), the amplifier's
//! limit, and the rail over the coil's resistance (the steady current the
//! rail sustains). At exactly I₀ the ball floats without accelerating; the
//! margin [`LIFT_MARGIN`] = 1.1 asks for a net upward force of
//! 1.1² − 1 = 21 % of the weight at the lift gap (F ∝ I²), the authority a
//! controller needs to lift the ball and to correct a disturbance there.
//!
//! **baseline-stable.** The baseline PID is designed on the nominal plant
//! (design.rs); a drawn rig meets those gains. Paper B's PID holds the
//! 4 mm gap of its sine experiments and of its staircase (Tables 2–3): a
//! rig on which the baseline's linearized loop at the design gap is
//! unstable is not the paper's rig.

use neuroctl_core::plants::maglev::Maglev;
use neuroctl_sim::system::{Bound, Feasibility};

use super::scenario::{DriveConfig, MaglevReference, MaglevScenario};
use neuroctl_core::control::pid::PidGains;

/// The lift margin: the available current must be at least this factor
/// times the equilibrium current at the lift gap (module docs).
pub const LIFT_MARGIN: f64 = 1.1;

/// The gap the rig must lift the ball from (mm): the floor, the initial
/// gap or the reference's largest gap, whichever is largest.
pub fn lift_gap_mm(s: &MaglevScenario) -> f64 {
    let reference = match &s.reference {
        MaglevReference::Positioning(p) => p.levels_mm.iter().copied().fold(p.start_mm, f64::max),
        MaglevReference::Sine(q) => q.offset_mm + q.amplitude_mm.abs(),
    };
    s.plant.floor_mm.max(s.plant.initial_gap_mm).max(reference)
}

/// The steady current the rig can drive through the coil (A):
/// min(σ U_max, I_max, V_rail / R) behind the current amplifier;
/// min(G_v U_max, V_rail) / R for a voltage-driven coil (`plant.drive =
/// "voltage"`: no current loop and no current limit, the coil's own
/// resistance sets the steady current).
pub fn available_current_a(s: &MaglevScenario) -> f64 {
    let a = &s.actuator;
    let r = s.plant.coil_resistance_ohm;
    let per_ohm = |v: f64| if r > 0.0 { v / r } else { f64::INFINITY };
    match s.plant.drive {
        DriveConfig::CurrentAmplifier => {
            (a.amp_gain_a_per_v * a.dac_max_v).min(a.current_max_a).min(per_ohm(s.plant.rail_v))
        }
        DriveConfig::Voltage => per_ohm((a.voltage_gain(s.plant.rail_v) * a.dac_max_v).min(s.plant.rail_v)),
    }
}

/// The rules evaluated on `s` (module docs).
pub fn rules(s: &MaglevScenario) -> Vec<Feasibility> {
    let y_lift = lift_gap_mm(s);
    let i0 = Maglev::new(s.plant.params()).equilibrium_current(y_lift * 1e-3);
    let gains = PidGains { kp: s.controller.gains.kp, ki: s.controller.gains.ki, kd: s.controller.gains.kd };
    let gap = s.controller.design.gap_mm;
    let rho = s.loop_model().spectral_radius(&gains, gap);
    vec![
        Feasibility {
            rule: "lift".into(),
            text: format!(
                "the actuator lifts the ball from {y_lift} mm: {avail} ≥ {LIFT_MARGIN} × I₀({y_lift} mm) (A), a net upward force of 21 % of the weight",
                avail = match s.plant.drive {
                    DriveConfig::CurrentAmplifier => "min(σ·U_max, I_max, V_rail/R)",
                    DriveConfig::Voltage => "min(G_v·U_max, V_rail)/R",
                }
            ),
            value: available_current_a(s),
            limit: LIFT_MARGIN * i0,
            bound: Bound::AtLeast,
        },
        Feasibility {
            rule: "baseline-stable".into(),
            text: format!(
                "the baseline's sampled loop on this rig, linearized at the design gap {gap} mm, is stable: spectral radius ρ < 1"
            ),
            value: rho,
            limit: 1.0,
            bound: Bound::Below,
        },
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn load(set: &[(&str, &str)]) -> MaglevScenario {
        let ov: Vec<(String, String)> = set.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
        crate::OWN.load("maglev-positioning", &ov).unwrap().downcast::<MaglevScenario>().unwrap().clone()
    }

    fn rule<'a>(r: &'a [Feasibility], id: &str) -> &'a Feasibility {
        r.iter().find(|f| f.rule == id).unwrap()
    }

    /// The default rig lifts the ball from the 8 mm floor: I₀(8 mm) =
    /// 8 mm · sqrt(m g / k) = 7.23 A (docs/estimates.md#b1), and the rig
    /// offers min(1.1 · 10, 11, 25 / 2) = 11 A ≥ 1.1 · 7.23 A.
    #[test]
    fn the_default_rig_lifts_the_ball_from_the_floor() {
        let s = load(&[]);
        assert_eq!(lift_gap_mm(&s), 8.0);
        let r = rules(&s);
        let lift = rule(&r, "lift");
        let (m, g, k) = (s.plant.mass_kg, s.plant.gravity_m_s2, s.plant.force_constant);
        let i0 = 8e-3 * (m * g / k).sqrt();
        assert!((lift.limit - LIFT_MARGIN * i0).abs() < 1e-9 * i0, "{lift:?}");
        assert_eq!(lift.value, 11.0);
        assert!(lift.ok());
        assert!(rule(&r, "baseline-stable").ok(), "{r:?}");
    }

    /// Each of the three current bounds decides when it is the smallest:
    /// a weak amplifier (σ · 10 V), a low amplifier limit, a coil the 25 V
    /// rail cannot drive; each makes the rig infeasible at 8 mm.
    #[test]
    fn each_current_bound_makes_a_rig_that_cannot_lift_infeasible() {
        for (key, value, avail) in [
            ("actuator.amp_gain_a_per_v", "0.75", 7.5),
            ("actuator.current_max_a", "7.5", 7.5),
            ("plant.coil_resistance_ohm", "3.4", 25.0 / 3.4),
        ] {
            let s = load(&[(key, value)]);
            let lift = rules(&s).into_iter().find(|f| f.rule == "lift").unwrap();
            assert!((lift.value - avail).abs() < 1e-12, "{key}: {lift:?}");
            assert!(!lift.ok(), "{key} = {value}: 7.5 A < 1.1 · 7.23 A must not lift");
        }
        // A stronger magnet (larger k) lowers I₀ = Y sqrt(m g / k): with
        // k = 1.05e-5, I₀(8 mm) = 6.69 A and 1.1 I₀ = 7.36 A ≤ 7.5 A.
        let s = load(&[("actuator.amp_gain_a_per_v", "0.75"), ("plant.force_constant", "1.05e-5")]);
        assert!(rules(&s)[0].ok());
    }

    /// The stability rule reads the spectral radius of the drawn rig's own
    /// loop: a slow current loop (a 40 Hz bandwidth against the design's
    /// 1 kHz) destabilizes the baseline at 4 mm; the default does not.
    #[test]
    fn a_rig_whose_baseline_loop_is_unstable_is_infeasible() {
        let s = load(&[("plant.current_bandwidth_hz", "40")]);
        let f = rules(&s).into_iter().find(|f| f.rule == "baseline-stable").unwrap();
        let rho = s.loop_model().spectral_radius(
            &PidGains { kp: s.controller.gains.kp, ki: s.controller.gains.ki, kd: s.controller.gains.kd },
            4.0,
        );
        assert_eq!(f.value, rho);
        assert!(rho >= 1.0 && !f.ok(), "{f:?}");
    }

    /// A voltage-driven coil (`plant.drive = "voltage"`) has no current
    /// loop and no current limit: its steady current is min(G_v U_max,
    /// V_rail)/R, 25 V / 2 Ω = 12.5 A by default (G_v = V_rail / U_max),
    /// whatever the amplifier's limit says; a 3.4 Ω coil gets 7.35 A,
    /// below 1.1 · I₀(8 mm) = 7.95 A.
    #[test]
    fn a_voltage_driven_coil_lifts_by_its_resistance_not_the_current_limit() {
        let s = load(&[("plant.drive", "\"voltage\""), ("actuator.current_max_a", "5")]);
        let lift = rule(&rules(&s), "lift").clone();
        assert!((lift.value - 25.0 / 2.0).abs() < 1e-12, "{lift:?}");
        assert!(lift.ok() && lift.text.contains("G_v"), "{lift:?}");
        let s = load(&[("plant.drive", "\"voltage\""), ("plant.coil_resistance_ohm", "3.4")]);
        let lift = rule(&rules(&s), "lift").clone();
        assert!((lift.value - 25.0 / 3.4).abs() < 1e-12, "{lift:?}");
        assert!(!lift.ok(), "{lift:?}");
    }

    #[test]
    fn the_lift_gap_is_the_floor_for_the_sines_too() {
        let s = crate::OWN.load("maglev-sine-10hz", &[]).unwrap().downcast::<MaglevScenario>().unwrap().clone();
        assert_eq!(s.plant.initial_gap_mm, 4.0);
        assert_eq!(lift_gap_mm(&s), s.plant.floor_mm);
    }
}
