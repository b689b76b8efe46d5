//! # neuroctl-fmu
//!
//! neuroctl's controllers as **FMI 2.0 co-simulation FMUs**, so that a loop
//! built in Simulink, OpenModelica, Dymola or any FMI importer can run the
//! same controller code as `neuroctl run` and the Cortex-M firmware.
//!
//! - `rbf-pid`: paper B's RBF-NN self-tuning PID ([`models::Stp`]);
//! - `pid`: the same with fixed gains;
//! - `rrnn-smc`: one axis of paper A's RRNN sliding-mode controller
//!   ([`models::Rrnn`]), the law an enumeration parameter.
//!
//! **Why FMI 2.0.** It is the version every importer of interest reads today
//! (Simulink's FMU Import block, OpenModelica's `importFMU`, Dymola, FMPy,
//! OMSimulator); FMI 3.0 import is newer and uneven across them. Nothing
//! here needs 3.0 (no clocks, arrays or binary variables): a sampled
//! controller is a fixed-step co-simulation slave.
//!
//! **One shared library, three FMUs.** This crate builds as a `cdylib`
//! exporting the unprefixed `fmi2*` functions ([`ffi`]); every `.fmu` carries
//! a copy of it as `binaries/linux64/<modelIdentifier>.so`, and its
//! `resources/neuroctl_fmu.txt` says which controller it is and its
//! parameters' start values (the same values `modelDescription.xml` declares,
//! so `--set` changes both). `fmi2Instantiate` reads that file and checks
//! that the `modelDescription.xml`'s GUID is the one this build computes for
//! it ([`package::guid`]), which catches a binary and a description built
//! from different versions of the variable tables.
//!
//! **The variables** are declared once per controller in [`models`]; the
//! XML, the start values (read from the Rust `Default`s), the value
//! references, the documentation page and the getters/setters all come from
//! that declaration.
//!
//! **No global state.** Every instance owns its controller, parameters and
//! logger; several instances in one process are independent. Every entry
//! point catches panics (`catch_unwind`) and reports them as `fmi2Error`.
#![deny(missing_docs)]

pub mod ffi;
pub mod models;
pub mod package;
pub mod slave;
pub mod vars;

/// FNV-1a (64-bit) at compile time.
const fn fnv1a(bytes: &[u8], mut h: u64) -> u64 {
    let mut i = 0;
    while i < bytes.len() {
        h ^= bytes[i] as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
        i += 1;
    }
    h
}

/// A fingerprint of the sources the shared library is built from: this
/// crate's and the core's controllers, networks, filters and parameter
/// checks. `neuroctl fmu` (built from the same sources) refuses a
/// `libneuroctl_fmu.so` that does not carry the same [`BUILD_MARKER`], so an
/// FMU never packages a stale library.
const SOURCE_HASH: u64 = {
    let files: [&[u8]; 18] = [
        include_bytes!("lib.rs"),
        include_bytes!("ffi.rs"),
        include_bytes!("models.rs"),
        include_bytes!("package.rs"),
        include_bytes!("slave.rs"),
        include_bytes!("vars.rs"),
        include_bytes!("../Cargo.toml"),
        include_bytes!("../../core/src/control/mod.rs"),
        include_bytes!("../../core/src/control/pid.rs"),
        include_bytes!("../../core/src/control/rrnn_smc.rs"),
        include_bytes!("../../core/src/control/self_tuning_pid.rs"),
        include_bytes!("../../core/src/nn/mod.rs"),
        include_bytes!("../../core/src/nn/rbf.rs"),
        include_bytes!("../../core/src/nn/recurrent.rs"),
        include_bytes!("../../core/src/filter.rs"),
        include_bytes!("../../core/src/params.rs"),
        include_bytes!("../../core/src/real.rs"),
        include_bytes!("../../core/src/plants/xy_table.rs"),
    ];
    let mut h = 0xcbf2_9ce4_8422_2325;
    let mut i = 0;
    while i < files.len() {
        h = fnv1a(files[i], h);
        i += 1;
    }
    h
};

const fn build_marker() -> [u8; 36] {
    let prefix = b"neuroctl-fmu-build:";
    let mut m = [b'0'; 36];
    let mut i = 0;
    while i < prefix.len() {
        m[i] = prefix[i];
        i += 1;
    }
    let hex = b"0123456789abcdef";
    let mut k = 0;
    while k < 16 {
        m[prefix.len() + k] = hex[((SOURCE_HASH >> (60 - 4 * k)) & 0xf) as usize];
        k += 1;
    }
    m[35] = 0;
    m
}

/// `neuroctl-fmu-build:<16 hex digits of the source fingerprint>\0`.
pub const BUILD_MARKER: [u8; 36] = build_marker();

/// The [`BUILD_MARKER`], exported so that it stays in the shared library
/// (`nm -D` lists it) for `neuroctl fmu` to find.
#[no_mangle]
pub static NEUROCTL_FMU_BUILD: [u8; 36] = BUILD_MARKER;

use models::{Kind, Rrnn, RrnnParams, Stp};
use neuroctl_core::control::self_tuning_pid::SelfTuningPidParams;
use slave::{Component, Slave};
use vars::{describe, Access, Causality, Model, VarInfo, Variable};

/// A controller FMU's kind and the start values of its parameters: what
/// `neuroctl fmu` packages and what `fmi2Instantiate` starts from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Configuration {
    /// `rbf-pid` or `pid`.
    Stp(Kind, SelfTuningPidParams<f64>),
    /// `rrnn-smc`.
    Rrnn(RrnnParams),
}

impl Configuration {
    /// The controller's Rust defaults.
    pub fn defaults(kind: Kind) -> Self {
        match kind {
            Kind::RbfPid | Kind::Pid => Configuration::Stp(kind, models::stp_defaults(kind)),
            Kind::RrnnSmc => Configuration::Rrnn(RrnnParams::default()),
        }
    }

    /// Its kind.
    pub fn kind(&self) -> Kind {
        match self {
            Configuration::Stp(k, _) => *k,
            Configuration::Rrnn(_) => Kind::RrnnSmc,
        }
    }

    /// Every variable with its start value.
    pub fn variables(&self) -> Vec<VarInfo> {
        match self {
            Configuration::Stp(k, p) => describe(&models::stp_variables(*k == Kind::RbfPid), p, &Default::default()),
            Configuration::Rrnn(p) => describe(&models::rrnn_variables(), p, &Default::default()),
        }
    }

    /// Sets the parameter `name` from text (`true`, `reverse`, `1e-3`, …).
    /// The set is not validated as a whole: call [`Self::validate`].
    pub fn set_text(&mut self, name: &str, text: &str) -> Result<(), String> {
        match self {
            Configuration::Stp(k, p) => set_text(&models::stp_variables(*k == Kind::RbfPid), p, name, text),
            Configuration::Rrnn(p) => set_text(&models::rrnn_variables(), p, name, text),
        }
    }

    /// The controller's own `validate()`.
    pub fn validate(&self) -> Result<(), String> {
        match self {
            Configuration::Stp(_, p) => Stp::validate(p),
            Configuration::Rrnn(p) => Rrnn::validate(p),
        }
    }

    /// The sample period T (s): the FMU's only communication step size.
    pub fn sample_period_s(&self) -> f64 {
        match self {
            Configuration::Stp(_, p) => p.dt_s,
            Configuration::Rrnn(p) => p.axis.dt_s,
        }
    }

    /// A new instance starting from these values.
    pub fn component(&self) -> Box<dyn Component> {
        match *self {
            Configuration::Stp(k, p) => Box::new(Slave::<Stp>::new(k, models::stp_variables(k == Kind::RbfPid), p)),
            Configuration::Rrnn(p) => Box::new(Slave::<Rrnn>::new(Kind::RrnnSmc, models::rrnn_variables(), p)),
        }
    }
}

fn set_text<M: Model>(vars: &[Variable<M>], p: &mut M::Params, name: &str, text: &str) -> Result<(), String> {
    let Some(v) = vars.iter().find(|v| v.name == name) else {
        let names: Vec<_> = vars.iter().filter(|v| v.causality() == Causality::Parameter).map(|v| v.name).collect();
        return Err(format!("unknown parameter `{name}`; the parameters are: {}", names.join(", ")));
    };
    let Access::Parameter { set, .. } = &v.access else {
        return Err(format!("`{name}` is an {}, not a parameter", v.causality().attribute()));
    };
    let x = v.ty.parse(text).map_err(|e| format!("{name}: {e}"))?;
    set(p, x);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every parameter's declared range agrees with the controller's
    /// `validate()`: the start value is inside it, and a value outside it
    /// (just below min, just above max) is rejected.
    #[test]
    fn declared_ranges_agree_with_validate() {
        for kind in Kind::ALL {
            let c = Configuration::defaults(kind);
            c.validate().unwrap();
            let mut checked = 0;
            for v in c.variables().iter().filter(|v| v.causality == Causality::Parameter) {
                let start = v.start.unwrap();
                assert!(v.min.is_none_or(|m| start >= m) && v.max.is_none_or(|m| start <= m), "{}", v.name);
                for bad in [v.min.map(|m| m - m.abs().max(1e-9) * 1e-3), v.max.map(|m| m + m.abs() * 1e-3)]
                    .into_iter()
                    .flatten()
                {
                    let mut c2 = c;
                    c2.set_text(v.name, &vars::format_real(bad)).unwrap();
                    assert!(c2.validate().is_err(), "{} = {bad} passed validate()", v.name);
                    checked += 1;
                }
                // Not finite is never valid for a Real.
                if v.ty == vars::Type::Real {
                    let mut c2 = c;
                    c2.set_text(v.name, "NaN").unwrap();
                    assert!(c2.validate().is_err(), "{} = NaN passed validate()", v.name);
                }
            }
            assert!(checked > 10, "{kind:?}: only {checked} range ends checked");
        }
    }

    /// The start values are the Rust defaults, read through the accessors:
    /// writing each start value back leaves the parameters unchanged, and a
    /// changed value moves exactly one field.
    #[test]
    fn start_values_are_the_rust_defaults_and_each_variable_reaches_its_own_field() {
        for kind in Kind::ALL {
            let c = Configuration::defaults(kind);
            let vars = c.variables();
            let params: Vec<_> = vars.iter().filter(|v| v.causality == Causality::Parameter).collect();
            for v in &params {
                let mut c2 = c;
                c2.set_text(v.name, &v.ty.format(v.start.unwrap())).unwrap();
                assert_eq!(c2, c, "{}", v.name);
                // Another valid-typed value changes this variable and no other.
                let other = match v.ty {
                    vars::Type::Boolean => 1.0 - v.start.unwrap(),
                    vars::Type::Enumeration(e) => (v.start.unwrap() % e.items.len() as f64) + 1.0,
                    _ => v.start.unwrap() + 0.5,
                };
                c2.set_text(v.name, &v.ty.format(other)).unwrap();
                for (a, b) in c2.variables().iter().zip(&vars) {
                    if a.name == v.name {
                        assert_eq!(a.start, Some(other), "{}", v.name);
                    } else {
                        assert_eq!(a.start, b.start, "setting {} moved {}", v.name, a.name);
                    }
                }
            }
        }
        let Configuration::Stp(_, p) = Configuration::defaults(Kind::RbfPid) else { unreachable!() };
        assert_eq!(p, SelfTuningPidParams::default());
        let Configuration::Stp(_, p) = Configuration::defaults(Kind::Pid) else { unreachable!() };
        assert!(p.tuning.is_none());
        let Configuration::Rrnn(p) = Configuration::defaults(Kind::RrnnSmc) else { unreachable!() };
        assert_eq!(p.axis, neuroctl_core::control::rrnn_smc::AxisControllerParams::default());
        assert_eq!(p.initial_command_a, 0.0);
    }

    #[test]
    fn names_are_unique_and_pid_lists_no_tuning_parameter() {
        for kind in Kind::ALL {
            let vars = Configuration::defaults(kind).variables();
            let mut names: Vec<_> = vars.iter().map(|v| v.name).collect();
            names.sort_unstable();
            names.dedup();
            assert_eq!(names.len(), vars.len(), "{kind:?}");
        }
        let pid = Configuration::defaults(Kind::Pid).variables();
        assert!(pid.iter().all(|v| !v.name.starts_with("tuning.") && !v.name.starts_with("identifier.")));
        assert!(pid.iter().any(|v| v.name == "diag.jacobian"));
    }

    #[test]
    fn set_text_reports_unknown_names_outputs_and_bad_values() {
        let mut c = Configuration::defaults(Kind::RbfPid);
        assert!(c.set_text("gains.kq", "1").unwrap_err().contains("gains.kp"));
        assert!(c.set_text("command", "1").unwrap_err().contains("output"));
        assert!(c.set_text("action", "sideways").unwrap_err().contains("reverse"));
        c.set_text("action", "direct").unwrap();
        assert!(
            matches!(c, Configuration::Stp(_, p) if p.action == neuroctl_core::control::self_tuning_pid::Action::Direct)
        );
    }
}
