//! # neuroctl-xy
//!
//! Paper A's system: the CNC X-Y table with two PMSM axes and the RRNN
//! sliding-mode controller (docs/paper-a-xy-table.md). It implements the
//! common layer's [`SystemScenario`] trait (neuroctl-sim) and registers
//! itself with one [`SystemInfo`] constant, [`SYSTEM`]; it imports no other
//! system and not the registry that lists them (neuroctl-systems).
//!
//! - [`scenario`]: the schema (`meta.system = "xy-table"`), per-axis defaults.
//! - [`sim`]: the rig (table, encoders, drives) and the two-axis loop.
//! - [`metrics`]: the contour error of eqs. 70–71 and the mechanism metrics.
//! - [`design`]: the sampled linear loop of each axis and its analysis (`neuroctl design`).

#![deny(missing_docs)]

pub mod design;
pub mod linear;
pub mod metrics;
pub mod scenario;
pub mod sim;

pub use scenario::XyScenario;

use neuroctl_sim::error::Invalid;
use neuroctl_sim::scenario::{Meta, SimSettings};
use neuroctl_sim::system::{ControllerInfo, Registry, SystemInfo, SystemScenario};
use neuroctl_sim::trace::Trace;

/// The X-Y table's registry entry.
pub static SYSTEM: SystemInfo = SystemInfo {
    name: "xy-table",
    title: "CNC X-Y table, two PMSM axes (paper A)",
    paper: "a",
    controllers: &[
        ControllerInfo {
            name: "rrnn-smc",
            summary: "robust RNN sliding-mode control, U = Ŵ_RNN + Ĥ + K_s S (paper A, eqs. 11–44)",
        },
        ControllerInfo { name: "rnn", summary: "the paper's RNN baseline, U = Ŵ_RNN + K_s S" },
        ControllerInfo { name: "smc-pid", summary: "K_s S alone: PID with K_p = 2λK_s, K_i = λ²K_s, K_d = K_s" },
    ],
    experiments: &[
        ("xy-circle", &["rrnn-smc", "rnn", "smc-pid"]),
        ("xy-window", &["rrnn-smc", "rnn", "smc-pid"]),
        ("xy-window-heavy", &["rrnn-smc", "rnn", "smc-pid"]),
        ("xy-window-light", &["rrnn-smc", "rnn", "smc-pid"]),
        ("xy-window-load", &["rrnn-smc", "rnn", "smc-pid"]),
        // The long runs and the robust twins (issue 26, docs/robust-adaptation.md).
        ("xy-circle-long", &["rrnn-smc", "rnn", "smc-pid"]),
        ("xy-window-long", &["rrnn-smc", "rnn", "smc-pid"]),
        ("xy-circle-long-robust", &["rrnn-smc", "rnn", "smc-pid"]),
        ("xy-window-long-robust", &["rrnn-smc", "rnn", "smc-pid"]),
        ("xy-window-heavy-robust", &["rrnn-smc", "rnn", "smc-pid"]),
    ],
    parse: XyScenario::parse,
    quick_overrides,
    builtins: BUILTIN,
};

/// `(name, TOML text)` of this system's built-in scenarios, compiled in from
/// `scenarios/`.
pub const BUILTIN: &[(&str, &str)] = &[
    ("xy-circle", include_str!("../../../scenarios/xy-circle.toml")),
    ("xy-window", include_str!("../../../scenarios/xy-window.toml")),
    ("xy-window-heavy", include_str!("../../../scenarios/xy-window-heavy.toml")),
    ("xy-window-light", include_str!("../../../scenarios/xy-window-light.toml")),
    ("xy-window-load", include_str!("../../../scenarios/xy-window-load.toml")),
    // The long runs and their robust twins (issue 26, docs/robust-adaptation.md).
    ("xy-circle-long", include_str!("../../../scenarios/xy-circle-long.toml")),
    ("xy-window-long", include_str!("../../../scenarios/xy-window-long.toml")),
    ("xy-circle-long-robust", include_str!("../../../scenarios/xy-circle-long-robust.toml")),
    ("xy-window-long-robust", include_str!("../../../scenarios/xy-window-long-robust.toml")),
    ("xy-window-heavy-robust", include_str!("../../../scenarios/xy-window-heavy-robust.toml")),
];

/// A registry of this system alone: its own built-ins and documents, for
/// its study and its tests. The registry of every system is neuroctl-systems'.
pub static OWN: Registry = Registry::new(&[&SYSTEM]);

/// `--quick`: the first two seconds of each contour, as a contour that ends
/// there (the run must cover its reference): 0.159 turns of the circle
/// (2 s at 0.5 rad/s), a tenth of the window (2 s of its 20 s cycle); the
/// long circles like the circle, the long windows like the window.
fn quick_overrides(name: &str) -> &'static [(&'static str, &'static str)] {
    if name.starts_with("xy-circle") {
        &[("sim.duration_s", "2.0"), ("reference.circle.turns", QUICK_CIRCLE_TURNS)]
    } else {
        &[("sim.duration_s", "2.0"), ("reference.window.cycles", "0.1")]
    }
}

/// 2 s of the 0.5 rad/s circle: 2 · 0.5 / 2π turns.
const QUICK_CIRCLE_TURNS: &str = "0.15915494309189535";

impl SystemScenario for XyScenario {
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
        XyScenario::validate(self)
    }
    fn loop_into(&self, controller: &str, sink: Option<&mut dyn neuroctl_sim::sampled::RowSink>) -> Option<Trace> {
        let law = sim::law_by_name(controller)?;
        Some(neuroctl_sim::sampled::simulate_into(&mut sim::XyLoop::new(self, law), sink))
    }
    fn metrics(&self, controller: &str, trace: &Trace) -> Option<serde_json::Value> {
        let law = sim::law_by_name(controller)?;
        let mut m = metrics::xy_metrics(self, trace);
        if law == neuroctl_core::control::rrnn_smc::Law::SmcPid {
            // No network: no learning rates to report.
            m.rate_set = "none";
        }
        Some(serde_json::to_value(m).expect("metrics serialize"))
    }
    fn derived_keys(&self) -> &'static [&'static str] {
        &[
            "controller.x.e_scale_um",
            "controller.x.edot_scale_mm_s",
            "controller.y.e_scale_um",
            "controller.y.edot_scale_mm_s",
            "controller.x.dead_zone_rad_s",
            "controller.x.sigma_per_s",
            "controller.x.e_sigma_per_rad",
            "controller.y.dead_zone_rad_s",
            "controller.y.sigma_per_s",
            "controller.y.e_sigma_per_rad",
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
