//! The layering of ARCHITECTURE.md, checked on the manifests: the analysis
//! and the common layer know no system, a system depends neither on another
//! nor on the registry that lists them, and the core depends on no crate of
//! the workspace. Cargo forbids cycles; these are the arrows it would allow
//! but the architecture does not.

use std::collections::BTreeSet;

/// The workspace crates a manifest depends on (normal dependencies).
fn workspace_deps(crate_dir: &str) -> BTreeSet<String> {
    let path = format!("{}/{crate_dir}/Cargo.toml", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let doc: toml::Table = text.parse().unwrap_or_else(|e| panic!("{path}: {e}"));
    let deps = doc.get("dependencies").and_then(|d| d.as_table()).cloned().unwrap_or_default();
    deps.keys().filter(|k| k.starts_with("neuroctl-")).cloned().collect()
}

fn set(names: &[&str]) -> BTreeSet<String> {
    names.iter().map(|s| s.to_string()).collect()
}

#[test]
fn the_core_depends_on_no_workspace_crate() {
    assert_eq!(workspace_deps("crates/core"), set(&[]));
}

#[test]
fn identification_knows_the_plants_only() {
    // Its rigs' data come from neuroctl-maglev / neuroctl-xy in its tests
    // (dev-dependencies); the library fits the core's plant models.
    assert_eq!(workspace_deps("crates/identify"), set(&["neuroctl-core"]));
}

#[test]
fn the_analysis_and_the_common_layer_know_no_system() {
    assert_eq!(workspace_deps("crates/analysis"), set(&[]));
    assert_eq!(workspace_deps("crates/sim"), set(&["neuroctl-core", "neuroctl-analysis"]));
}

#[test]
fn a_system_imports_neither_another_system_nor_the_registry() {
    for system in ["crates/maglev", "crates/xy"] {
        assert_eq!(
            workspace_deps(system),
            set(&["neuroctl-core", "neuroctl-analysis", "neuroctl-sim"]),
            "{system} depends only on the layers below it"
        );
    }
}

#[test]
fn the_registry_lists_the_systems_and_nothing_above_it() {
    // And identification, whose grey-box models it builds from a system's
    // scenario (`identify SYSTEM`, shared by the CLI and the Python package).
    assert_eq!(
        workspace_deps("crates/systems"),
        set(&["neuroctl-core", "neuroctl-sim", "neuroctl-maglev", "neuroctl-xy", "neuroctl-identify"])
    );
    // The ledger, the report and the runner sit side by side above it.
    for (above, not) in [
        ("crates/ledger", ["neuroctl-report", "neuroctl-rt", "neuroctl-fmu"]),
        ("crates/report", ["neuroctl-rt", "neuroctl-fmu", "neuroctl-report"]),
        ("crates/rt", ["neuroctl-ledger", "neuroctl-report", "neuroctl-fmu"]),
    ] {
        let deps = workspace_deps(above);
        for n in not {
            assert!(!deps.contains(n), "{above} depends on {n}: {deps:?}");
        }
    }
    // The FMUs are the controllers alone: the core, nothing simulated.
    assert_eq!(workspace_deps("crates/fmu"), set(&["neuroctl-core"]));
}
