//! `neuroctl fmu CONTROLLER --out FILE.fmu [--set KEY=VALUE ...]`: packages
//! a controller as an FMI 2.0 co-simulation FMU (crate `neuroctl-fmu`).
//!
//! The FMU's shared library is embedded in this binary: the root build
//! script builds `crates/fmu`'s cdylib from the same sources (build.rs), so
//! an installed `neuroctl` (`cargo install --path . --locked`) packages FMUs
//! with nothing beside it. `--lib PATH` (or `NEUROCTL_FMU_LIB`) packages
//! another; without an embedded library (a build that could not make it)
//! the `libneuroctl_fmu.so` next to the executable is used, as
//! `cargo build --release -p neuroctl-fmu` writes it. Any library must
//! carry the build marker of the sources this `neuroctl` was built from, so
//! a stale library is refused rather than packaged.

use std::path::{Path, PathBuf};

use neuroctl_fmu::models::Kind;
use neuroctl_fmu::package::{build_fmu, guid};
use neuroctl_fmu::vars::{Causality, VarInfo};
use neuroctl_fmu::{Configuration, BUILD_MARKER};
use neuroctl_sim::io::write_atomic;
use neuroctl_sim::overrides;

use crate::{bad_input, internal, Failure};

/// The shared library's file name.
const LIBRARY: &str = "libneuroctl_fmu.so";

/// The library the build script built from these sources (empty when it
/// could not).
const EMBEDDED: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/libneuroctl_fmu.so"));

/// Where the packaged library comes from.
enum Library {
    /// A file (`--lib`, `$NEUROCTL_FMU_LIB`, or next to the executable).
    File(PathBuf),
    /// The copy inside this binary.
    Embedded,
}

/// Runs `neuroctl fmu`.
pub(crate) fn run(
    controller: &str,
    out: Option<&Path>,
    set: &[String],
    lib: Option<&Path>,
    list: bool,
) -> Result<u8, Failure> {
    let Some(kind) = Kind::by_name(controller) else {
        let names: Vec<_> = Kind::ALL.iter().map(|k| k.name()).collect();
        return Err(bad_input(anyhow::anyhow!("unknown controller `{controller}`; FMUs: {}", names.join(", "))));
    };
    let mut config = Configuration::defaults(kind);
    for arg in set {
        let (k, v) = overrides::split(arg).map_err(bad_input)?;
        config.set_text(&k, &v).map_err(|e| bad_input(anyhow::anyhow!("--set {arg}: {e}")))?;
    }
    config.validate().map_err(|e| bad_input(anyhow::anyhow!("--set: the parameters are invalid: {e}")))?;
    if list {
        print_variables(&config.variables());
        return Ok(0);
    }
    let Some(out) = out else {
        return Err(bad_input(anyhow::anyhow!("--out FILE.fmu is required (or --list to print the variables)")));
    };
    let (library, shown) = match library_source(lib)? {
        Library::Embedded => (EMBEDDED.to_vec(), "embedded in neuroctl".to_string()),
        Library::File(p) => {
            let bytes =
                std::fs::read(&p).map_err(|e| bad_input(anyhow::anyhow!("cannot read {}: {e}", p.display())))?;
            (bytes, p.display().to_string())
        }
    };
    check_library(&library, &shown)?;
    let fmu = build_fmu(&config, &library).map_err(|e| internal(anyhow::anyhow!(e)))?;
    write_atomic(out, |w| w.write_all(&fmu))
        .map_err(|e| internal(anyhow::anyhow!("cannot write {}: {e}", out.display())))?;
    let vars = config.variables();
    let count = |c: Causality| vars.iter().filter(|v| v.causality == c).count();
    say!(
        "wrote {} ({} bytes): FMI 2.0 co-simulation, modelIdentifier {}, GUID {}",
        out.display(),
        fmu.len(),
        kind.model_identifier(),
        guid(&config)
    );
    say!(
        "  step {} s; {} inputs, {} outputs, {} parameters; library {}",
        config.sample_period_s(),
        count(Causality::Input),
        count(Causality::Output),
        count(Causality::Parameter),
        shown
    );
    Ok(0)
}

/// `--lib`, then `$NEUROCTL_FMU_LIB`, then the embedded library, then the
/// file next to the executable.
fn library_source(lib: Option<&Path>) -> Result<Library, Failure> {
    if let Some(p) = lib {
        return Ok(Library::File(p.to_path_buf()));
    }
    if let Some(p) = std::env::var_os("NEUROCTL_FMU_LIB") {
        return Ok(Library::File(PathBuf::from(p)));
    }
    if !EMBEDDED.is_empty() {
        return Ok(Library::Embedded);
    }
    let exe = std::env::current_exe().map_err(|e| internal(anyhow::anyhow!("cannot locate this executable: {e}")))?;
    let dir = exe.parent().unwrap_or(Path::new("."));
    let p = dir.join(LIBRARY);
    if p.is_file() {
        return Ok(Library::File(p));
    }
    Err(bad_input(anyhow::anyhow!(
        "this neuroctl was built without the FMU library (its build script could not build crates/fmu) and \
         {LIBRARY} is not next to {}: build it with `cargo build --release -p neuroctl-fmu` (it is written to \
         target/release/, beside target/release/neuroctl), or give its path with --lib PATH",
        exe.display()
    )))
}

/// An ELF shared object carrying this build's marker.
fn check_library(bytes: &[u8], shown: &str) -> Result<(), Failure> {
    if !bytes.starts_with(b"\x7fELF") {
        return Err(bad_input(anyhow::anyhow!("{shown} is not an ELF shared library")));
    }
    let marker = &BUILD_MARKER[..BUILD_MARKER.len() - 1];
    if !bytes.windows(marker.len()).any(|w| w == marker) {
        return Err(bad_input(anyhow::anyhow!(
            "{shown} was not built from the same sources as this neuroctl (no {}): rebuild it with \
             `cargo build --release -p neuroctl-fmu`",
            String::from_utf8_lossy(marker)
        )));
    }
    Ok(())
}

fn print_variables(vars: &[VarInfo]) {
    say!(
        "{:<34} {:>3} {:<9} {:<11} {:<10} {:>20} {:>12} {:>12}  description",
        "name",
        "vr",
        "causality",
        "type",
        "unit",
        "start",
        "min",
        "max"
    );
    for v in vars {
        let show = |x: Option<f64>| x.map(|x| v.ty.display(x)).unwrap_or_default();
        say!(
            "{:<34} {:>3} {:<9} {:<11} {:<10} {:>20} {:>12} {:>12}  {}",
            v.name,
            v.vr,
            v.causality.attribute(),
            v.ty.element(),
            v.unit,
            show(v.start),
            show(v.min),
            show(v.max),
            v.description
        );
    }
}
