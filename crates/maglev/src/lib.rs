//! # neuroctl-maglev
//!
//! Paper B's system: the magnetic-levitation ball with the RBF-NN
//! self-tuning PID (docs/paper-b-maglev.md). It implements the common
//! layer's [`SystemScenario`] trait (neuroctl-sim) and registers itself with
//! one [`SystemInfo`] constant, [`SYSTEM`]; it imports no other system and
//! not the registry that lists them (neuroctl-systems).
//!
//! - [`scenario`]: the schema (`meta.system = "maglev"`), defaults, checks.
//! - [`sim`]: the rig (plant, sensor and actuator chains) and the loop.
//! - [`design`]: the documented designs of the PID baseline (a family).
//! - [`metrics`]: the steady-state maximum squared error, failed levels.
//! - [`reference`]: the staircase and the sine.
//! - [`study`]: Tables 2–3 over designs × seeds, the mechanism, the noise sweep.

#![deny(missing_docs)]

pub mod design;
pub mod linear;
pub mod metrics;
pub mod reference;
pub mod scenario;
pub mod sim;
pub mod study;

pub use scenario::MaglevScenario;

use neuroctl_sim::error::Invalid;
use neuroctl_sim::scenario::{Meta, SimSettings};
use neuroctl_sim::system::{ControllerInfo, Registry, SystemInfo, SystemScenario};
use neuroctl_sim::trace::Trace;

/// The maglev's registry entry.
pub static SYSTEM: SystemInfo = SystemInfo {
    name: "maglev",
    title: "magnetic-levitation ball (paper B)",
    paper: "b",
    controllers: &[
        ControllerInfo { name: "rbf-pid", summary: "RBF-NN self-tuning incremental PID (paper B, eqs. 16–41)" },
        ControllerInfo { name: "pid", summary: "same loop, fixed gains from controller.design (the baseline)" },
        ControllerInfo { name: "constant", summary: "fixed DAC voltage, open loop (plant validation)" },
    ],
    experiments: &[
        ("maglev-positioning", &["rbf-pid", "pid"]),
        ("maglev-sine-1hz", &["rbf-pid", "pid"]),
        ("maglev-sine-10hz", &["rbf-pid", "pid"]),
        // The long hold and the robust twins (issue 26, docs/robust-adaptation.md).
        ("maglev-hold-long", &["rbf-pid", "pid"]),
        ("maglev-hold-long-robust", &["rbf-pid"]),
        ("maglev-positioning-robust", &["rbf-pid", "pid"]),
    ],
    parse: MaglevScenario::parse,
    quick_overrides,
    builtins: BUILTIN,
};

/// `(name, TOML text)` of this system's built-in scenarios, compiled in from
/// `scenarios/`.
pub const BUILTIN: &[(&str, &str)] = &[
    ("maglev-positioning", include_str!("../../../scenarios/maglev-positioning.toml")),
    ("maglev-sine-1hz", include_str!("../../../scenarios/maglev-sine-1hz.toml")),
    ("maglev-sine-10hz", include_str!("../../../scenarios/maglev-sine-10hz.toml")),
    // The long hold and the robust twins (issue 26, docs/robust-adaptation.md).
    ("maglev-hold-long", include_str!("../../../scenarios/maglev-hold-long.toml")),
    ("maglev-hold-long-robust", include_str!("../../../scenarios/maglev-hold-long-robust.toml")),
    ("maglev-positioning-robust", include_str!("../../../scenarios/maglev-positioning-robust.toml")),
];

/// A registry of this system alone: its own built-ins and documents, for
/// its study and its tests. The registry of every system is neuroctl-systems'.
pub static OWN: Registry = Registry::new(&[&SYSTEM]);

/// `--quick`: shorter holds and sines; every metric window still exists.
fn quick_overrides(name: &str) -> &'static [(&'static str, &'static str)] {
    match name {
        "maglev-positioning" | "maglev-positioning-robust" => &[
            ("reference.positioning.hold_s", "2.2"),
            ("reference.positioning.ramp_s", "0.3"),
            ("reference.positioning.descent_s", "1.0"),
            ("metrics.settle_window_s", "1.0"),
            ("sim.duration_s", "19.5"),
        ],
        "maglev-sine-1hz" | "maglev-sine-10hz" => &[("sim.duration_s", "4.0"), ("metrics.settle_s", "1.0")],
        // The long hold as the quick staircase's: 2.2 s at 4 mm.
        "maglev-hold-long" | "maglev-hold-long-robust" => &[
            ("reference.positioning.hold_s", "2.2"),
            ("reference.positioning.ramp_s", "0.3"),
            ("reference.positioning.descent_s", "1.0"),
            ("metrics.settle_window_s", "1.0"),
            ("sim.duration_s", "4.5"),
        ],
        _ => &[],
    }
}

impl SystemScenario for MaglevScenario {
    fn system(&self) -> &'static SystemInfo {
        &SYSTEM
    }
    fn meta(&self) -> &Meta {
        &self.meta
    }
    fn meta_mut(&mut self) -> &mut Meta {
        &mut self.meta
    }
    fn sim(&self) -> SimSettings {
        self.sim.settings()
    }
    fn set_seed(&mut self, seed: u64) {
        self.sim.seed = seed;
    }
    fn validate(&self) -> Result<(), Invalid> {
        MaglevScenario::validate(self)
    }
    fn loop_into(&self, controller: &str, sink: Option<&mut dyn neuroctl_sim::sampled::RowSink>) -> Option<Trace> {
        let c = sim::MaglevController::by_name(self, controller)?;
        Some(neuroctl_sim::sampled::simulate_into(&mut sim::MaglevLoop::new(self, c), sink))
    }
    fn metrics(&self, controller: &str, trace: &Trace) -> Option<serde_json::Value> {
        let c = sim::MaglevController::by_name(self, controller)?;
        let tuned = matches!(c, sim::MaglevController::Pid(ref p) if p.controller().params().tuning.is_some());
        Some(serde_json::to_value(metrics::maglev_metrics(self, trace, tuned)).expect("metrics serialize"))
    }
    fn derived_keys(&self) -> &'static [&'static str] {
        &[
            "plant.initial_current_a",
            "controller.gains.kp",
            "controller.gains.ki",
            "controller.gains.kd",
            "controller.tuning.eta_p",
            "controller.tuning.eta_i",
            "controller.tuning.eta_d",
            "controller.robust.sigma_per_s",
            "controller.robust.e_sigma_per_mm_s",
            "controller.robust.dead_zone_mm",
            "controller.robust.normalization_v2_mm4",
        ]
    }
    fn design_report(&self) -> Option<String> {
        Some(design::report(self))
    }
    fn design_json(&self) -> Option<serde_json::Value> {
        Some(design::json(self))
    }
    fn operating_points(&self) -> Vec<Vec<(String, String)>> {
        linear::operating_points(self)
    }
    fn linearize(
        &self,
        at: &[(String, String)],
    ) -> Option<Result<neuroctl_analysis::linear::LinearModels, neuroctl_analysis::linear::LinearizeError>> {
        Some(linear::linearize(self, at))
    }
    neuroctl_sim::scenario_boilerplate!();
}
