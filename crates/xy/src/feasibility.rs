//! The feasibility rules of paper A's rig (docs/ledger.md#feasible-rigs):
//! what a drawn rig must satisfy before the claims ledger simulates it.
//!
//! ```text
//! baseline-stable-{x,y}  ρ < 1: the spectral radius of the axis' sampled loop on the drawn
//!                        rig closed by the law both network controllers share, U = K_s S
//!                        (design.rs, `analyze`: `neuroctl design`'s loop)
//! steady-command-{x,y}   max over one cycle of |i_ss(t)|  <  U_max
//!                        i_ss: the steady drive current that keeps the table on the contour
//!                        (eq. 3 with friction, coupling, ripple, loads and, two-mass, the
//!                        spring; `XyTable::steady_state`), sampled every T
//! ```
//!
//! **baseline-stable.** The network controllers' sliding-surface law K_s S
//! is designed on the paper's nominal model (K_s, λ); a drawn rig (its J,
//! B, K_t, lag, delay, filter, compliance, encoder) meets it. Paper A
//! reports its RNN tracking both contours (Table 1): a rig on which that
//! loop is unstable is not the paper's rig. The network terms start at zero
//! and adapt within bounds; their linearization at the initial state is
//! not a feasibility rule: with per-sample rates (docs/estimates.md#a28) it
//! gives ρ = 1.52 on the nominal rig while the RNN runs there, saturated,
//! at a 26.8 µm mean error (`neuroctl run xy-circle --controller rnn --set
//! controller.per_sample_rates=true`) — a rule must not exclude a rig on
//! which the baseline demonstrably runs.
//!
//! **steady-command.** A contour whose steady current exceeds the drive's
//! limit cannot be followed by any controller: the command saturates for as
//! long as the demand stays above the limit, and the comparison of two
//! controllers is then a comparison of two saturated drives.

use neuroctl_core::plants::xy_table::XyTable;
use neuroctl_sim::system::{Bound, Feasibility};

use super::scenario::{loads_at, XyScenario};

/// The largest steady current magnitude of each axis over one cycle of the
/// contour (A), sampled every `sim.dt_s` from t = 0 to the end of the first
/// cycle (or of the contour, when shorter).
pub fn steady_command_a(s: &XyScenario) -> [f64; 2] {
    let params = s.plant.params();
    let rad_per_m = [params.x.rad_per_m(), params.y.rad_per_m()];
    let plant = XyTable::new(params);
    let contour = s.reference.contour();
    let end = contour.cycle_s().min(contour.duration());
    let dt = s.sim.dt_s;
    let n = if end.is_finite() && dt > 0.0 { (end / dt).floor() as usize } else { 0 };
    let scale = |v: [f64; 2]| [v[0] * rad_per_m[0], v[1] * rad_per_m[1]];
    let mut worst = [0.0f64; 2];
    for k in 0..=n {
        let t = k as f64 * dt;
        let r = contour.at(t);
        let (_, i) = plant.steady_state(scale(r.pos), scale(r.vel), scale(r.acc), loads_at(&s.plant.loads, t));
        for a in 0..2 {
            // A NaN demand is not feasible.
            worst[a] = if i[a].is_nan() { f64::NAN } else { worst[a].max(i[a].abs()) };
        }
    }
    worst
}

/// The rules evaluated on `s` (module docs).
pub fn rules(s: &XyScenario) -> Vec<Feasibility> {
    let radius = match super::design::analyze(s) {
        Ok(a) => [a[0].spectral_radius, a[1].spectral_radius],
        Err(_) => [f64::NAN; 2],
    };
    let steady = steady_command_a(s);
    let limit = [s.plant.x.current_limit_a, s.plant.y.current_limit_a];
    let mut out = Vec::new();
    for (a, name) in ["x", "y"].iter().enumerate() {
        out.push(Feasibility {
            rule: format!("baseline-stable-{name}"),
            text: format!(
                "the {name} axis' sampled loop on this rig closed by the law the network controllers share, U = K_s S, is stable: spectral radius ρ < 1"
            ),
            value: radius[a],
            limit: 1.0,
            bound: Bound::Below,
        });
    }
    for (a, name) in ["x", "y"].iter().enumerate() {
        out.push(Feasibility {
            rule: format!("steady-command-{name}"),
            text: format!(
                "the contour's steady drive current on the {name} axis stays inside the current limit: max |i_ss| over one cycle < U_max (A)"
            ),
            value: steady[a],
            limit: limit[a],
            bound: Bound::Below,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn load(name: &str, set: &[(&str, &str)]) -> XyScenario {
        let ov: Vec<(String, String)> = set.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
        crate::OWN.load(name, &ov).unwrap().downcast::<XyScenario>().unwrap().clone()
    }

    /// The rigid circle with viscous damping only: the steady current of
    /// the x axis is (J θ̈ + B θ̇)/K_t along x = R cos ωt, whose largest
    /// magnitude over a turn is sqrt((J R ω²)² + (B R ω)²)·(rad/m)/K_t.
    #[test]
    fn the_steady_command_of_a_frictionless_circle_is_its_analytic_peak() {
        let s = load(
            "xy-circle",
            &[
                ("plant.x.coulomb_nm", "0.0"),
                ("plant.x.static_nm", "0.0"),
                ("plant.y.coulomb_nm", "0.0"),
                ("plant.y.static_nm", "0.0"),
                ("plant.coupling.kappa_a", "0.0"),
                ("plant.coupling.kappa_v", "0.0"),
                ("plant.coupling.ripple_nm", "0.0"),
            ],
        );
        let p = s.plant.params();
        let (xy, r_m, w) = (p.x, 20e-3, 0.5);
        let k = xy.rad_per_m();
        let want = ((xy.inertia_kg_m2 * r_m * w * w).powi(2) + (xy.damping_nm_s_per_rad * r_m * w).powi(2)).sqrt() * k
            / xy.kt_nm_per_a;
        let got = steady_command_a(&s)[0];
        // Sampled every 1 ms over a 12.6 s turn: the peak is missed by at
        // most ω T / 2 = 2.5e-4 rad of phase, a relative 3e-8.
        assert!((got - want).abs() <= 1e-6 * want, "{got} vs {want}");
    }

    #[test]
    fn the_default_rigs_are_feasible_and_a_low_current_limit_is_not() {
        for name in ["xy-circle", "xy-window"] {
            let r = rules(&load(name, &[]));
            assert_eq!(r.len(), 4);
            assert!(r.iter().all(|f| f.ok()), "{name}: {r:?}");
        }
        // Four times the friction (F_s = 0.48 N·m = 0.5 A of steady current)
        // against a 0.3 A limit.
        let s = load(
            "xy-circle",
            &[("plant.x.current_limit_a", "0.3"), ("plant.x.static_nm", "0.48"), ("plant.x.coulomb_nm", "0.32")],
        );
        let r = rules(&s);
        let f = r.iter().find(|f| f.rule == "steady-command-x").unwrap();
        assert!(f.value > 0.3 && !f.ok(), "{f:?}");
        assert!(r.iter().find(|f| f.rule == "steady-command-y").unwrap().ok());
    }

    /// The stability rule is the design analysis of the K_s S loop: a
    /// computation delay of 0.95 ms with twice the y axis' K_s (0.75 → 1.5)
    /// loses its margin (ρ = 1.065, `neuroctl design xy-circle --json`).
    #[test]
    fn the_stability_rule_is_the_sliding_surface_loop_analysis() {
        let s = load("xy-circle", &[]);
        let r = rules(&s);
        let a = crate::design::analyze(&s).unwrap();
        assert_eq!(r[0].value, a[0].spectral_radius);
        assert_eq!(r[1].value, a[1].spectral_radius);
        let s = load("xy-circle", &[("controller.y.ks", "1.5"), ("sim.computation_delay_s", "0.00095")]);
        let y = rules(&s).into_iter().find(|f| f.rule == "baseline-stable-y").unwrap();
        assert!(y.value >= 1.0 && !y.ok(), "{y:?}");
    }
}
