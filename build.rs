//! Build script of the `neuroctl` binary:
//!
//! 1. records the git commit (and whether the work tree had uncommitted
//!    changes) for `neuroctl --version` and the report's provenance;
//!    outside a git checkout the commit is "unknown";
//! 2. builds the FMU's shared library (`crates/fmu`, a cdylib) from the same
//!    sources, in release, in a target directory of its own
//!    (`<target>/fmu-embed`, beside the profile directories, shared by every
//!    profile), and hands it to `neuroctl fmu` to embed
//!    (`$OUT_DIR/libneuroctl_fmu.so`): an installed `neuroctl` packages FMUs
//!    without a library next to it, and the library always matches the
//!    binary's sources. When that build fails (no Linux target, no network
//!    for a dependency, `NEUROCTL_NO_EMBED_FMU` set) the file is empty, the
//!    build goes on with a warning, and `neuroctl fmu` looks for the library
//!    next to itself as before.

use std::path::{Path, PathBuf};
use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    out.status.success().then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

fn main() {
    let commit = git(&["rev-parse", "--short=12", "HEAD"]).unwrap_or_else(|| "unknown".into());
    let dirty = git(&["status", "--porcelain", "--untracked-files=no"]).is_some_and(|s| !s.is_empty());
    let describe = if dirty { format!("{commit}-dirty") } else { commit };
    println!("cargo:rustc-env=NEUROCTL_GIT_COMMIT={describe}");
    // Re-run when HEAD moves or the index changes (commits, checkouts, adds).
    for p in [".git/HEAD", ".git/index", ".git/refs/heads"] {
        if std::path::Path::new(p).exists() {
            println!("cargo:rerun-if-changed={p}");
        }
    }
    println!("cargo:rerun-if-changed=build.rs");
    embed_fmu_library();
}

/// The library's file name (a Linux shared object: the FMUs' platform is
/// `linux64`).
const LIBRARY: &str = "libneuroctl_fmu.so";

fn embed_fmu_library() {
    let out_dir = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    let dest = out_dir.join(LIBRARY);
    // The sources the library is built from (crates/fmu's SOURCE_HASH lists them).
    for p in ["crates/fmu/src", "crates/fmu/Cargo.toml", "crates/core/src", "crates/core/Cargo.toml", "Cargo.lock"] {
        println!("cargo:rerun-if-changed={p}");
    }
    println!("cargo:rerun-if-env-changed=NEUROCTL_NO_EMBED_FMU");
    let skip = |why: &str| {
        println!("cargo:warning=neuroctl fmu: the FMU library is not embedded ({why}); `neuroctl fmu` will look for {LIBRARY} next to itself or take --lib");
        std::fs::write(&dest, b"").expect("write OUT_DIR");
    };
    if std::env::var_os("NEUROCTL_NO_EMBED_FMU").is_some() {
        return skip("NEUROCTL_NO_EMBED_FMU is set");
    }
    if std::env::var("CARGO_CFG_TARGET_OS").as_deref() != Ok("linux") {
        return skip("the FMUs are built for Linux only");
    }
    match build_library(&out_dir) {
        Ok(lib) => {
            std::fs::copy(&lib, &dest).expect("copy the FMU library into OUT_DIR");
        }
        Err(e) => skip(&e),
    }
}

/// Builds crates/fmu's cdylib in release in `<target>/fmu-embed`; returns
/// the library's path.
fn build_library(out_dir: &Path) -> Result<PathBuf, String> {
    let manifest_dir = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").ok_or("no CARGO_MANIFEST_DIR")?);
    // OUT_DIR = <target>[/<triple>]/<profile>/build/neuroctl-<hash>/out.
    let target_dir = out_dir.ancestors().nth(4).ok_or("an unexpected OUT_DIR")?.join("fmu-embed");
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let (target, host) = (std::env::var("TARGET").unwrap_or_default(), std::env::var("HOST").unwrap_or_default());
    let mut cmd = Command::new(cargo);
    cmd.args(["build", "--release", "--locked", "--lib", "-p", "neuroctl-fmu", "--manifest-path"])
        .arg(manifest_dir.join("Cargo.toml"))
        .arg("--target-dir")
        .arg(&target_dir);
    let mut release = target_dir.clone();
    if !target.is_empty() && target != host {
        cmd.args(["--target", &target]);
        release.push(&target);
    }
    release.push("release");
    // Not the outer build's wrappers (`cargo clippy` runs clippy-driver as one).
    for var in ["RUSTC_WORKSPACE_WRAPPER", "CARGO_TARGET_DIR", "CARGO_BUILD_TARGET", "__CARGO_FIX_PLZ"] {
        cmd.env_remove(var);
    }
    let out = cmd.output().map_err(|e| format!("cannot run cargo: {e}"))?;
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        let last = err.lines().rev().find(|l| l.contains("error")).unwrap_or("cargo build failed");
        return Err(format!("cargo build -p neuroctl-fmu: {}", last.trim()));
    }
    let lib = release.join(LIBRARY);
    if lib.is_file() {
        Ok(lib)
    } else {
        Err(format!("{} was not built", lib.display()))
    }
}
