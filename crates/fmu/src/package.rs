//! The `.fmu` archive: `modelDescription.xml`, the shared library, the
//! start-value resource the library reads at `fmi2Instantiate`, and a
//! documentation page — all generated from one [`Configuration`].
//!
//! ```text
//! modelDescription.xml                    FMI 2.0, co-simulation only
//! binaries/linux64/<modelIdentifier>.so   this crate's cdylib
//! resources/neuroctl_fmu.txt              controller + start values (+ GUID)
//! documentation/index.html                the variable table
//! ```

use crate::models::Kind;
use crate::vars::{Causality, Type, VarInfo, ACTION, BOUND, IDENTIFIER_INPUT, LAW, SATURATION_RULE};
use crate::Configuration;

/// The resource file's path inside the FMU's `resources/` folder.
pub const RESOURCE_FILE: &str = "neuroctl_fmu.txt";

/// This crate's version (part of the GUID).
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// The FMI `guid`: a 128-bit FNV-1a fingerprint, in GUID form, of this
/// crate's version, the controller, and every variable's value reference,
/// name, type, causality and start value. Two FMUs share a GUID exactly when
/// their `modelDescription.xml` declare the same interface and start values.
pub fn guid(c: &Configuration) -> String {
    let mut text = format!("neuroctl-fmu {VERSION}\n{}\n", c.kind().name());
    for v in c.variables() {
        let start = v.start.map(|s| v.ty.format(s)).unwrap_or_default();
        text.push_str(&format!("{} {} {} {} {start}\n", v.vr, v.name, v.ty.element(), v.causality.attribute()));
    }
    let h1 = fnv1a64(text.as_bytes(), 0xcbf2_9ce4_8422_2325);
    let h2 = fnv1a64(text.as_bytes(), 0x6c62_272e_07bb_0142);
    format!(
        "{{{:08x}-{:04x}-{:04x}-{:04x}-{:012x}}}",
        h1 >> 32,
        (h1 >> 16) & 0xffff,
        h1 & 0xffff,
        h2 >> 48,
        h2 & 0xffff_ffff_ffff
    )
}

fn fnv1a64(bytes: &[u8], basis: u64) -> u64 {
    bytes.iter().fold(basis, |h, b| (h ^ u64::from(*b)).wrapping_mul(0x0000_0100_0000_01b3))
}

/// The resource file: the controller, the GUID and every parameter's start
/// value, one `name = value` a line.
pub fn resource_text(c: &Configuration) -> String {
    let mut s = String::from(
        "# neuroctl FMU: the controller and its parameters' start values, read by fmi2Instantiate.\n\
         # Written by `neuroctl fmu`; must agree with modelDescription.xml (the GUID checks it).\n",
    );
    s.push_str(&format!("controller = {}\nguid = {}\n", c.kind().name(), guid(c)));
    for v in c.variables().iter().filter(|v| v.causality == Causality::Parameter) {
        s.push_str(&format!("{} = {}\n", v.name, v.ty.format(v.start.unwrap_or_default())));
    }
    s
}

/// Parses a resource file into its configuration and the GUID it records;
/// the configuration is validated.
pub fn parse_resource(text: &str) -> Result<(Configuration, String), String> {
    let mut config: Option<Configuration> = None;
    let mut guid_line = None;
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let Some((k, v)) = line.split_once('=') else {
            return Err(format!("{RESOURCE_FILE} line {}: expected `name = value`", n + 1));
        };
        let (k, v) = (k.trim(), v.trim());
        match (k, config.as_mut()) {
            ("controller", None) => {
                let kind = Kind::by_name(v).ok_or_else(|| format!("{RESOURCE_FILE}: unknown controller `{v}`"))?;
                config = Some(Configuration::defaults(kind));
            }
            ("guid", _) => guid_line = Some(v.to_string()),
            (_, Some(c)) => c.set_text(k, v).map_err(|e| format!("{RESOURCE_FILE} line {}: {e}", n + 1))?,
            (_, None) => return Err(format!("{RESOURCE_FILE}: `controller = ...` must come first")),
        }
    }
    let config = config.ok_or_else(|| format!("{RESOURCE_FILE}: no `controller = ...` line"))?;
    let guid = guid_line.ok_or_else(|| format!("{RESOURCE_FILE}: no `guid = ...` line"))?;
    config.validate().map_err(|e| format!("{RESOURCE_FILE}: invalid start values: {e}"))?;
    Ok((config, guid))
}

/// Escapes text for an XML attribute or element.
pub fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for ch in s.chars() {
        match ch {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            _ => out.push(ch),
        }
    }
    out
}

/// The base-unit exponents (kg, m, s, A, K, mol, cd, rad) and factor of the
/// units the tables use, for `UnitDefinitions`.
fn base_unit(unit: &str) -> Option<([i32; 8], f64)> {
    //                     kg  m  s  A  K mol cd rad
    Some(match unit {
        "s" => ([0, 0, 1, 0, 0, 0, 0, 0], 1.0),
        "mm" => ([0, 1, 0, 0, 0, 0, 0, 0], 1e-3),
        "V" => ([1, 2, -3, -1, 0, 0, 0, 0], 1.0),
        "A" => ([0, 0, 0, 1, 0, 0, 0, 0], 1.0),
        "Hz" => ([0, 0, -1, 0, 0, 0, 0, 0], 1.0),
        "1/s" => ([0, 0, -1, 0, 0, 0, 0, 0], 1.0),
        "rad" => ([0, 0, 0, 0, 0, 0, 0, 1], 1.0),
        "rad/s" => ([0, 0, -1, 0, 0, 0, 0, 1], 1.0),
        "rad/s2" => ([0, 0, -2, 0, 0, 0, 0, 1], 1.0),
        "V/mm" => ([1, 1, -3, -1, 0, 0, 0, 0], 1e3),
        "mm/V" => ([-1, -1, 3, 1, 0, 0, 0, 0], 1e-3),
        // V²/mm⁴ = kg² m⁴ s⁻⁶ A⁻² / (1e-12 m⁴).
        "V2/mm4" => ([2, 0, -6, -2, 0, 0, 0, 0], 1e12),
        "A.s/rad" => ([0, 0, 1, 1, 0, 0, 0, -1], 1.0),
        "A/rad" => ([0, 0, 0, 1, 0, 0, 0, -1], 1.0),
        "1/(rad.A)" => ([0, 0, 0, -1, 0, 0, 0, -1], 1.0),
        "rad/(s2.A)" => ([0, 0, -2, -1, 0, 0, 0, 1], 1.0),
        "1/rad" => ([0, 0, 0, 0, 0, 0, 0, -1], 1.0),
        "1/(s.mm)" => ([0, -1, -1, 0, 0, 0, 0, 0], 1e3),
        _ => return None,
    })
}

fn unit_definitions(vars: &[VarInfo]) -> String {
    let mut units: Vec<&str> = vars.iter().map(|v| v.unit).filter(|u| !u.is_empty()).collect();
    units.sort_unstable();
    units.dedup();
    let mut s = String::from("  <UnitDefinitions>\n");
    for u in units {
        s.push_str(&format!("    <Unit name=\"{}\">", xml_escape(u)));
        if let Some((exp, factor)) = base_unit(u) {
            s.push_str("<BaseUnit");
            for (name, e) in ["kg", "m", "s", "A", "K", "mol", "cd", "rad"].iter().zip(exp) {
                if e != 0 {
                    s.push_str(&format!(" {name}=\"{e}\""));
                }
            }
            if factor != 1.0 {
                s.push_str(&format!(" factor=\"{}\"", crate::vars::format_real(factor)));
            }
            s.push_str("/>");
        }
        s.push_str("</Unit>\n");
    }
    s.push_str("  </UnitDefinitions>\n");
    s
}

fn type_definitions(vars: &[VarInfo]) -> String {
    let mut s = String::from("  <TypeDefinitions>\n");
    for e in [&ACTION, &IDENTIFIER_INPUT, &LAW, &BOUND, &SATURATION_RULE] {
        if !vars.iter().any(|v| v.ty == Type::Enumeration(e)) {
            continue;
        }
        s.push_str(&format!(
            "    <SimpleType name=\"{}\" description=\"{}\">\n      <Enumeration>\n",
            e.name,
            xml_escape(e.description)
        ));
        for (i, (name, d)) in e.items.iter().enumerate() {
            s.push_str(&format!(
                "        <Item name=\"{name}\" value=\"{}\" description=\"{}\"/>\n",
                i + 1,
                xml_escape(d)
            ));
        }
        s.push_str("      </Enumeration>\n    </SimpleType>\n");
    }
    s.push_str("  </TypeDefinitions>\n");
    s
}

/// `modelDescription.xml` (FMI 2.0, co-simulation).
pub fn model_description(c: &Configuration) -> String {
    let kind = c.kind();
    let vars = c.variables();
    let dt = crate::vars::format_real(c.sample_period_s());
    let mut s = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    s.push_str(&format!(
        "<fmiModelDescription fmiVersion=\"2.0\" modelName=\"neuroctl {name}\" guid=\"{guid}\"\n  \
         description=\"{desc}\"\n  author=\"neuroctl\" version=\"{VERSION}\" license=\"MIT OR Apache-2.0\"\n  \
         generationTool=\"neuroctl {VERSION}\" variableNamingConvention=\"structured\" numberOfEventIndicators=\"0\">\n",
        name = kind.name(),
        guid = guid(c),
        desc = xml_escape(kind.description()),
    ));
    s.push_str(&format!(
        "  <CoSimulation modelIdentifier=\"{}\" needsExecutionTool=\"false\" \
         canHandleVariableCommunicationStepSize=\"false\" canInterpolateInputs=\"false\" \
         maxOutputDerivativeOrder=\"0\" canRunAsynchronuously=\"false\" canBeInstantiatedOnlyOncePerProcess=\"false\" \
         canNotUseMemoryManagementFunctions=\"true\" canGetAndSetFMUstate=\"true\" canSerializeFMUstate=\"false\" \
         providesDirectionalDerivative=\"false\"/>\n",
        kind.model_identifier()
    ));
    s.push_str(&unit_definitions(&vars));
    s.push_str(&type_definitions(&vars));
    s.push_str(
        "  <LogCategories>\n    <Category name=\"logStatusError\" description=\"Errors (always logged)\"/>\n    \
         <Category name=\"logEvents\" description=\"Instantiation, initialization, reset (with loggingOn)\"/>\n  \
         </LogCategories>\n",
    );
    s.push_str(&format!("  <DefaultExperiment startTime=\"0\" stepSize=\"{dt}\"/>\n"));
    s.push_str("  <ModelVariables>\n");
    for v in &vars {
        s.push_str(&format!(
            "    <!-- index {} --><ScalarVariable name=\"{}\" valueReference=\"{}\" description=\"{}\" causality=\"{}\" variability=\"{}\"{}>\n",
            v.vr + 1,
            xml_escape(v.name),
            v.vr,
            xml_escape(v.description),
            v.causality.attribute(),
            v.causality.variability(),
            if v.causality == Causality::Output { " initial=\"calculated\"" } else { "" },
        ));
        let mut attrs = String::new();
        if let Type::Enumeration(e) = v.ty {
            attrs.push_str(&format!(" declaredType=\"{}\"", e.name));
        }
        if !v.unit.is_empty() {
            attrs.push_str(&format!(" unit=\"{}\"", xml_escape(v.unit)));
        }
        for (name, x) in [("min", v.min), ("max", v.max)] {
            if let Some(x) = x {
                attrs.push_str(&format!(" {name}=\"{}\"", v.ty.format(x)));
            }
        }
        if let Some(x) = v.start {
            attrs.push_str(&format!(" start=\"{}\"", v.ty.format(x)));
        }
        s.push_str(&format!("      <{}{attrs}/>\n    </ScalarVariable>\n", v.ty.element()));
    }
    s.push_str("  </ModelVariables>\n  <ModelStructure>\n");
    // Outputs are the last sample's: no direct feedthrough from the inputs.
    let outputs: Vec<&VarInfo> = vars.iter().filter(|v| v.causality == Causality::Output).collect();
    s.push_str("    <Outputs>\n");
    for v in &outputs {
        s.push_str(&format!("      <Unknown index=\"{}\" dependencies=\"\"/>\n", v.vr + 1));
    }
    s.push_str("    </Outputs>\n    <InitialUnknowns>\n");
    for v in &outputs {
        s.push_str(&format!("      <Unknown index=\"{}\" dependencies=\"\"/>\n", v.vr + 1));
    }
    s.push_str("    </InitialUnknowns>\n  </ModelStructure>\n</fmiModelDescription>\n");
    s
}

/// `documentation/index.html`: what the FMU is and its variable table.
pub fn documentation_html(c: &Configuration) -> String {
    let kind = c.kind();
    let mut rows = String::new();
    for v in c.variables() {
        let fmt = |x: Option<f64>| x.map(|x| v.ty.display(x)).unwrap_or_default();
        rows.push_str(&format!(
            "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            xml_escape(v.name),
            v.vr,
            v.causality.attribute(),
            v.ty.element(),
            xml_escape(v.unit),
            fmt(v.start),
            fmt(v.min),
            fmt(v.max),
            xml_escape(v.description)
        ));
    }
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>neuroctl {name}</title>\n\
         <style>body{{font-family:sans-serif;max-width:70em;margin:2em auto}}td,th{{border-bottom:1px solid #ccc;\
         padding:2px 6px;text-align:left;vertical-align:top}}table{{border-collapse:collapse}}</style></head><body>\n\
         <h1>neuroctl {name} (FMI 2.0 co-simulation)</h1>\n<p>{desc}.</p>\n\
         <p>GUID <code>{guid}</code>, neuroctl {VERSION}. The communication step is fixed to the sample period \
         <code>dt_s</code> = {dt} s (DefaultExperiment stepSize); any other step size makes <code>fmi2DoStep</code> \
         return fmi2Error, and so does a negative, non-finite or unresolvably large communication point (the time \
         starts at 0; one that the step cannot advance by a millionth of dt_s is refused). <code>fmi2DoStep(t, dt_s)</code> takes one controller sample with the inputs set for \
         <code>t</code>; the outputs are that sample's until the next step. Parameters are fixed: set them before \
         <code>fmi2ExitInitializationMode</code>, which checks them with the controller's <code>validate()</code>.</p>\n\
         <table><tr><th>name</th><th>vr</th><th>causality</th><th>type</th><th>unit</th><th>start</th><th>min</th>\
         <th>max</th><th>description</th></tr>\n{rows}</table>\n</body></html>\n",
        name = kind.name(),
        desc = xml_escape(kind.description()),
        guid = guid(c),
        dt = crate::vars::format_real(c.sample_period_s()),
    )
}

/// The `.fmu` archive of `c` with the shared library `library` (the
/// `libneuroctl_fmu.so` this crate builds), or why it cannot be written.
///
/// Written by the `zip` crate, every entry **stored** (compression method
/// 0), which the FMI standard allows beside deflate (its "FMU Distribution"
/// section: compression method 8 (deflate) or 0 (store), version needed to
/// extract ≤ 2.0, no data descriptor on a stored entry, no encryption). Stored rather than
/// deflated because (1) the bytes then depend only on the inputs and the ZIP
/// layout, not on a compressor's version (deflate output may change with a
/// flate2 or zlib-rs update), so the same library and parameters give the
/// same `.fmu` after any dependency update; (2) it needs no compression
/// dependency; (3) the cost is size only, and an importer unpacks the
/// archive once: the three FMUs are 0.70–0.71 MB stored, and would be
/// 0.29 MB deflated (Python's zipfile at level 9 on the same entries). Every entry's time is
/// the DOS epoch (1980-01-01 00:00) and the library's Unix mode is 0755
/// (the others 0644), so the archive is deterministic.
pub fn build_fmu(c: &Configuration, library: &[u8]) -> Result<Vec<u8>, String> {
    use std::io::Write;
    use zip::write::SimpleFileOptions;
    let so = format!("binaries/linux64/{}.so", c.kind().model_identifier());
    let resource = format!("resources/{RESOURCE_FILE}");
    let md = model_description(c);
    let res = resource_text(c);
    let doc = documentation_html(c);
    let entries: [(&str, &[u8], u32); 4] = [
        ("modelDescription.xml", md.as_bytes(), 0o644),
        (so.as_str(), library, 0o755),
        (resource.as_str(), res.as_bytes(), 0o644),
        ("documentation/index.html", doc.as_bytes(), 0o644),
    ];
    let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    for (path, data, mode) in entries {
        let options = SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Stored)
            .last_modified_time(zip::DateTime::default())
            .unix_permissions(mode);
        zip.start_file(path, options).map_err(|e| format!("cannot add {path} to the FMU: {e}"))?;
        zip.write_all(data).map_err(|e| format!("cannot add {path} to the FMU: {e}"))?;
    }
    let out = zip.finish().map_err(|e| format!("cannot finish the FMU archive: {e}"))?;
    Ok(out.into_inner())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Read;

    /// Every entry of an archive: (name, bytes, Unix mode, compression).
    fn entries(fmu: &[u8]) -> Vec<(String, Vec<u8>, Option<u32>, zip::CompressionMethod)> {
        let mut z = zip::ZipArchive::new(std::io::Cursor::new(fmu)).expect("a ZIP archive");
        (0..z.len())
            .map(|i| {
                let mut f = z.by_index(i).unwrap();
                let mut data = Vec::new();
                // Reading to the end checks the entry's CRC-32.
                f.read_to_end(&mut data).unwrap();
                (f.name().to_string(), data, f.unix_mode(), f.compression())
            })
            .collect()
    }

    #[test]
    fn an_fmu_holds_the_four_files_stored_with_the_library_executable_and_is_deterministic() {
        let c = Configuration::defaults(Kind::RbfPid);
        let library = b"\x7fELF not really a library".to_vec();
        let fmu = build_fmu(&c, &library).unwrap();
        assert_eq!(fmu, build_fmu(&c, &library).unwrap(), "same inputs, same bytes");
        let e = entries(&fmu);
        let names: Vec<&str> = e.iter().map(|x| x.0.as_str()).collect();
        assert_eq!(
            names,
            [
                "modelDescription.xml",
                "binaries/linux64/neuroctl_rbf_pid.so",
                "resources/neuroctl_fmu.txt",
                "documentation/index.html"
            ]
        );
        assert_eq!(e[0].1, model_description(&c).into_bytes());
        assert_eq!(e[1].1, library);
        assert_eq!(parse_resource(std::str::from_utf8(&e[2].1).unwrap()).unwrap(), (c, guid(&c)));
        for (name, _, mode, method) in &e {
            assert_eq!(*method, zip::CompressionMethod::Stored, "{name}");
            let want = if name.ends_with(".so") { 0o755 } else { 0o644 };
            assert_eq!(mode.map(|m| m & 0o777), Some(want), "{name}");
        }
        // Another start value: another description and resource, same layout.
        let mut d = c;
        d.set_text("gains.kp", "9").unwrap();
        assert_ne!(build_fmu(&d, &library).unwrap(), fmu);
    }

    #[test]
    fn a_corrupted_fmu_is_caught_by_its_crc() {
        let c = Configuration::defaults(Kind::Pid);
        let library = vec![0xA5u8; 4096];
        let mut fmu = build_fmu(&c, &library).unwrap();
        // Flip one byte inside the stored library (its data is verbatim in the archive).
        let at = fmu.windows(64).position(|w| w == &library[..64]).unwrap() + 100;
        fmu[at] ^= 1;
        let mut z = zip::ZipArchive::new(std::io::Cursor::new(&fmu[..])).unwrap();
        let mut f = z.by_name("binaries/linux64/neuroctl_pid.so").unwrap();
        let mut data = Vec::new();
        assert!(f.read_to_end(&mut data).is_err(), "a CRC mismatch is an error");
    }

    #[test]
    fn the_resource_file_round_trips_every_start_value() {
        for kind in Kind::ALL {
            let mut c = Configuration::defaults(kind);
            c.set_text("dt_s", "0.0005").unwrap();
            let (back, g) = parse_resource(&resource_text(&c)).unwrap();
            assert_eq!(back, c);
            assert_eq!(g, guid(&c));
        }
        assert!(parse_resource("controller = pid\nguid = x\ngains.kp = -1\n").unwrap_err().contains("gains.kp"));
        assert!(parse_resource("controller = lqr\n").is_err());
        assert!(parse_resource("gains.kp = 1\n").is_err());
    }

    #[test]
    fn the_guid_changes_with_a_start_value_and_differs_between_controllers() {
        let a = Configuration::defaults(Kind::RbfPid);
        let mut b = a;
        b.set_text("gains.kp", "9").unwrap();
        assert_ne!(guid(&a), guid(&b));
        assert_eq!(guid(&a), guid(&Configuration::defaults(Kind::RbfPid)));
        let all: Vec<_> = Kind::ALL.iter().map(|k| guid(&Configuration::defaults(*k))).collect();
        assert!(all[0] != all[1] && all[1] != all[2] && all[0] != all[2]);
        assert_eq!(all[0].len(), 38);
    }

    #[test]
    fn the_model_description_declares_the_step_every_variable_and_every_output_once() {
        let c = Configuration::defaults(Kind::RrnnSmc);
        let md = model_description(&c);
        assert!(md.contains("stepSize=\"0.001\""));
        assert!(md.contains("modelIdentifier=\"neuroctl_rrnn_smc\""));
        let vars = c.variables();
        assert_eq!(md.matches("<ScalarVariable ").count(), vars.len());
        let outputs = vars.iter().filter(|v| v.causality == Causality::Output).count();
        assert_eq!(md.matches("dependencies=\"\"").count(), 2 * outputs);
        assert!(md.contains("<Item name=\"smc_pid\" value=\"3\""));
        // Every unit used is defined, with its SI base.
        for v in &vars {
            if !v.unit.is_empty() {
                assert!(md.contains(&format!("<Unit name=\"{}\"><BaseUnit", xml_escape(v.unit))), "{}", v.unit);
            }
        }
    }
}
