//! `identify SYSTEM`: what `neuroctl identify` and the Python package's
//! `neuroctl.identify` share — the options checked in the CLI's order, the
//! base scenario and the grey-box model built from it, the fit
//! (neuroctl-identify), and the identified scenario (`identified.toml`:
//! the base scenario with the fitted plant, a provenance header and each
//! fitted value's interval as comments). The callers write the files and
//! the figure (docs/identification.md).

use std::fmt::Write as _;

use neuroctl_core::plants::maglev::Drive;
use neuroctl_identify::blackbox::BlackBox;
use neuroctl_identify::data::{self, Detrend, Quantity, ReadSpec};
use neuroctl_identify::fit::sig;
use neuroctl_identify::grey::{parse_drive, AxisGrey, MaglevGrey, MaglevPhysical};
use neuroctl_identify::identify::{identify_blackbox, identify_grey, FitSpec, Identification, Provenance};
use neuroctl_identify::Criterion;
use neuroctl_maglev::scenario::{DriveConfig, MaglevScenario};
use neuroctl_sim::SystemScenario;
use neuroctl_xy::scenario::XyScenario;

/// Why an identification did not run: bad input (exit code 2 of the CLI,
/// `ValueError` in Python) or a defect of neuroctl. One line each.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// Bad data, a bad option, a base scenario that does not load, a fit
    /// that cannot run on these data.
    #[error("{0}")]
    BadInput(String),
    /// A defect (the identified scenario does not load, a TOML that does
    /// not serialize).
    #[error("{0}")]
    Internal(String),
}

fn bad(e: impl std::fmt::Display) -> Error {
    Error::BadInput(e.to_string())
}

fn internal(e: impl std::fmt::Display) -> Error {
    Error::Internal(e.to_string())
}

/// The options of `neuroctl identify` (its flags, same names).
#[derive(Debug, Clone, PartialEq)]
pub struct Request {
    /// `maglev`, `xy-table` (or `xy`).
    pub system: String,
    /// The recording (a CSV file with a header; at most
    /// [`data::MAX_DATA_BYTES`]).
    pub data: std::path::PathBuf,
    /// The column map, `role=column[:unit],…`.
    pub columns: String,
    /// The base scenario (default maglev-sine-1hz, xy-circle).
    pub base: Option<String>,
    /// Overrides of the base scenario.
    pub set: Vec<(String, String)>,
    /// `grey`, `arx:NA,NB,NK` or `oe:NB,NF,NK`.
    pub model: String,
    /// The parameters to fit (None: the system's default).
    pub fit: Option<Vec<String>>,
    /// `prediction` or `simulation`.
    pub criterion: String,
    /// The held-out last fraction of the window.
    pub validate_fraction: f64,
    /// The sample time if the data have no time column.
    pub dt_s: Option<f64>,
    /// `START:END` (s).
    pub window: Option<String>,
    /// `none`, `mean`, `linear` (black-box models only).
    pub detrend: Option<String>,
    /// Units per role, `y=mm,i=mA`.
    pub units: Option<String>,
    /// maglev: `current-amplifier` or `voltage` (default the base scenario's).
    pub drive: Option<String>,
    /// xy-table: `x` or `y`.
    pub axis: String,
    /// The version written into the provenance.
    pub version: String,
}

impl Request {
    /// A request with the CLI's defaults for everything but the data and
    /// the column map.
    pub fn new(system: &str, data: impl Into<std::path::PathBuf>, columns: &str) -> Self {
        Self {
            system: system.into(),
            data: data.into(),
            columns: columns.into(),
            base: None,
            set: vec![],
            model: "grey".into(),
            fit: None,
            criterion: "prediction".into(),
            validate_fraction: 0.3,
            dt_s: None,
            window: None,
            detrend: None,
            units: None,
            drive: None,
            axis: "x".into(),
            version: env!("CARGO_PKG_VERSION").into(),
        }
    }
}

/// An identification and, for a grey-box model, the identified scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Identified {
    /// Every number (`identify.json`), the provenance set.
    pub id: Identification,
    /// `identified.toml` (grey-box models; it loads, checked here).
    pub scenario: Option<String>,
    /// The base scenario's name or path.
    pub base: String,
    /// The system (`maglev`, `xy-table`).
    pub system: &'static str,
}

/// The default base scenario of a system: its initial values and the
/// scenario identified.toml is built on.
pub fn default_base(system: &str) -> &'static str {
    match system {
        "xy-table" => "xy-circle",
        _ => "maglev-sine-1hz",
    }
}

/// The parameters fitted by default.
pub fn default_fit(system: &str, drive: Drive) -> &'static [&'static str] {
    match (system, drive) {
        ("xy-table", _) => &["kt_nm_per_a", "inertia_kg_m2", "damping_nm_s_per_rad"],
        (_, Drive::CurrentAmplifier) => &["force_constant"],
        (_, Drive::Voltage) => &["force_constant", "coil_inductance_h", "coil_resistance_ohm"],
    }
}

/// `--fit a,b`: the names, trimmed, empty items dropped.
pub fn parse_fit(s: &str) -> Vec<String> {
    s.split(',').map(str::trim).filter(|s| !s.is_empty()).map(str::to_string).collect()
}

/// `--units y=mm,i=mA`: the units folded into the column map.
pub fn with_units(columns: &str, units: Option<&str>) -> Result<String, Error> {
    let Some(units) = units else { return Ok(columns.to_string()) };
    let mut specs = data::parse_columns(columns).map_err(bad)?;
    for item in units.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let (role, unit) =
            item.split_once('=').ok_or_else(|| bad(format!("--units: `{item}` is not role=unit (e.g. y=mm)")))?;
        let c = specs
            .iter_mut()
            .find(|c| c.role == role.trim())
            .ok_or_else(|| bad(format!("--units: role `{}` is not in --columns", role.trim())))?;
        c.unit = Some(unit.trim().to_string());
    }
    Ok(specs
        .iter()
        .map(|c| format!("{}={}{}", c.role, c.column, c.unit.as_ref().map(|u| format!(":{u}")).unwrap_or_default()))
        .collect::<Vec<_>>()
        .join(","))
}

/// The system's canonical name.
pub fn system_name(system: &str) -> Result<&'static str, Error> {
    match system {
        "maglev" => Ok("maglev"),
        "xy" | "xy-table" => Ok("xy-table"),
        other => Err(bad(format!("identify: unknown system `{other}` (maglev, xy-table)"))),
    }
}

/// Runs an identification: checks the options, reads the data, fits, and
/// builds the identified scenario (which is checked to load).
pub fn identify(a: &Request) -> Result<Identified, Error> {
    let system = system_name(&a.system)?;
    let criterion = Criterion::parse(&a.criterion).map_err(bad)?;
    let columns = with_units(&a.columns, a.units.as_deref())?;
    let window = a.window.as_deref().map(data::parse_window).transpose().map_err(bad)?;
    let bytes = &data::read_file(&a.data).map_err(bad)?;
    let origin = &a.data.display().to_string();
    let blackbox = match a.model.as_str() {
        "grey" => None,
        m => Some(BlackBox::parse(m).map_err(bad)?),
    };
    let base_name = a.base.clone().unwrap_or_else(|| default_base(system).to_string());
    let base = crate::load(&base_name, &a.set).map_err(bad)?;
    if base.system().name != system {
        return Err(bad(format!("--base {base_name} is a {} scenario, not {system}", base.system().name)));
    }
    let spec = FitSpec {
        fit: vec![],
        criterion,
        validate_fraction: a.validate_fraction,
        max_lag: neuroctl_identify::validate::MAX_LAG,
    };
    let read = |roles: &[(&str, &[Quantity])]| {
        let rs = ReadSpec { columns: data::parse_columns(&columns)?, dt_s: a.dt_s, window_s: window };
        data::read_csv(origin, bytes, &rs, roles)
    };
    let fit_list = |default: &[&str]| match &a.fit {
        Some(v) => v.clone(),
        None => default.iter().map(|s| s.to_string()).collect(),
    };
    let (mut id, scenario) = if let Some(bb) = blackbox {
        const ANY: &[Quantity] = &[
            Quantity::Time,
            Quantity::Length,
            Quantity::Angle,
            Quantity::Current,
            Quantity::Voltage,
            Quantity::Velocity,
            Quantity::AngularRate,
            Quantity::Torque,
            Quantity::Dimensionless,
        ];
        let mut d = read(&[("t", &[Quantity::Time]), ("u", ANY), ("y", ANY)]).map_err(bad)?;
        let how = Detrend::parse(a.detrend.as_deref().unwrap_or("mean")).map_err(bad)?;
        d.detrend(how, &["u", "y"]);
        (identify_blackbox(&bb, &d, &spec).map_err(bad)?, None)
    } else {
        if let Some(dt) = a.detrend.as_deref().filter(|d| *d != "none") {
            return Err(bad(format!(
                "--detrend {dt}: a grey-box model fits the physical values; detrending is for --model arx/oe"
            )));
        }
        match system {
            "maglev" => {
                let s = base.downcast::<MaglevScenario>().ok_or_else(|| internal("not a maglev scenario"))?.clone();
                let d = read(MaglevGrey::ROLES).map_err(bad)?;
                let drive = match a.drive.as_deref() {
                    Some(name) => parse_drive(name).map_err(|e| bad(format!("--drive: {e}")))?,
                    None => s.plant.drive.core(),
                };
                let p = &s.plant;
                let physical = MaglevPhysical {
                    mass_kg: p.mass_kg,
                    force_constant: p.force_constant,
                    gravity_m_s2: p.gravity_m_s2,
                    coil_resistance_ohm: p.coil_resistance_ohm,
                    coil_inductance_h: p.coil_inductance_h,
                    current_bandwidth_hz: p.current_bandwidth_hz,
                    rail_v: p.rail_v,
                    floor_mm: p.floor_mm,
                    y_min_mm: p.y_min_mm,
                    amp_gain_a_per_v: s.actuator.amp_gain_a_per_v,
                    current_max_a: s.actuator.current_max_a,
                };
                let m = MaglevGrey::for_data(physical, drive, &d, s.sim.n_sub, s.sim.computation_delay_s)
                    .map_err(|e| bad(format!("{origin}: {e}")))?;
                let spec = FitSpec { fit: fit_list(default_fit(system, drive)), ..spec };
                let id = identify_grey(&m, &d, &spec).map_err(bad)?;
                let toml = maglev_scenario(&base.to_toml(), &s, &m, &id)?;
                (id, Some(toml))
            }
            _ => {
                let s = base.downcast::<XyScenario>().ok_or_else(|| internal("not an X-Y scenario"))?.clone();
                let d = read(AxisGrey::ROLES).map_err(bad)?;
                let params = s.plant.params();
                let axis = match a.axis.as_str() {
                    "x" => params.x,
                    "y" => params.y,
                    o => return Err(bad(format!("--axis {o}: x or y"))),
                };
                let m = AxisGrey::for_data(axis, params.coupling.ripple_nm, &d, s.sim.n_sub, s.sim.computation_delay_s)
                    .map_err(|e| bad(format!("{origin}: {e}")))?;
                let spec = FitSpec { fit: fit_list(default_fit(system, Drive::CurrentAmplifier)), ..spec };
                let id = identify_grey(&m, &d, &spec).map_err(bad)?;
                let toml = xy_scenario(&base.to_toml(), &s, &a.axis, &id)?;
                (id, Some(toml))
            }
        }
    };
    id.provenance = Some(Provenance {
        data_file: origin.to_string(),
        data_fnv1a64: data::fnv1a64(bytes),
        data_bytes: bytes.len() as u64,
        columns: columns.clone(),
        window: a.window.clone().unwrap_or_else(|| "all".into()),
        version: a.version.clone(),
    });
    let scenario = match scenario {
        Some(body) => {
            let text = format!("{}{}", header(&id, &base_name, criterion), body);
            // It must load: a scenario that does not is a defect of this code.
            neuroctl_sim::system::Scenario::parse(&crate::REGISTRY, "identified.toml", &text, &[])
                .map_err(|e| internal(format!("the identified scenario does not load: {e}")))?;
            Some(text)
        }
        None => None,
    };
    Ok(Identified { id, scenario, base: base_name, system })
}

/// The provenance header and the fitted values' intervals, as comments.
fn header(id: &Identification, base: &str, c: Criterion) -> String {
    let mut h = String::new();
    if let Some(p) = id.provenance.as_ref() {
        let _ = writeln!(h, "# Identified by `neuroctl identify` ({}) from {}", p.version, p.data_file);
        let _ = writeln!(
            h,
            "# data: FNV-1a 64 {} ({} bytes), columns {}, window {}",
            p.data_fnv1a64, p.data_bytes, p.columns, p.window
        );
    }
    let _ = writeln!(
        h,
        "# model {}, criterion {} ({}), {} estimation + {} validation samples at T = {} s; base scenario {base}",
        id.model,
        c.name(),
        id.predictor,
        id.estimation_samples,
        id.validation_samples,
        id.dt_s
    );
    for e in &id.parameters {
        let _ = writeln!(
            h,
            "# {} = {} {} ± {} (95 %: {} … {}){}",
            e.name,
            sig(e.value),
            e.unit,
            sig(1.959964 * e.std_error),
            sig(e.ci95[0]),
            sig(e.ci95[1]),
            if e.identifiable { String::new() } else { " NOT IDENTIFIABLE: kept at the given value".into() }
        );
    }
    for o in &id.outputs {
        let _ = writeln!(h, "# validation fit {}: {:.1} % ({})", o.column, o.fit_percent, o.compared_by);
    }
    for w in &id.warnings {
        let _ = writeln!(h, "# warning: {w}");
    }
    for n in &id.notes {
        let _ = writeln!(h, "# note: {n}");
    }
    h.push('\n');
    h
}

/// The value written for a fitted parameter: the estimate where the data
/// determine it, the given value where they do not.
fn chosen(id: &Identification, name: &str) -> Option<f64> {
    id.parameters.iter().find(|e| e.name == name).map(|e| if e.identifiable { e.value } else { e.initial })
}

/// Drops the keys a system derives from the plant, so that they follow the
/// identified one.
fn drop_derived(doc: &mut toml::Table, keys: &[&str]) {
    fn remove(t: &mut toml::Table, parts: &[&str]) {
        match parts {
            [] => {}
            [last] => {
                t.remove(*last);
            }
            [first, rest @ ..] => {
                if let Some(next) = t.get_mut(*first).and_then(|v| v.as_table_mut()) {
                    remove(next, rest);
                }
            }
        }
    }
    for key in keys {
        remove(doc, &key.split('.').collect::<Vec<_>>());
    }
}

fn table<'a>(doc: &'a mut toml::Table, path: &[&str]) -> Result<&'a mut toml::Table, Error> {
    let mut t = doc;
    for p in path {
        t = t
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(Default::default()))
            .as_table_mut()
            .ok_or_else(|| internal(format!("`{p}` of the base scenario is not a table")))?;
    }
    Ok(t)
}

fn maglev_scenario(base: &str, s: &MaglevScenario, m: &MaglevGrey, id: &Identification) -> Result<String, Error> {
    let mut doc: toml::Table = toml::from_str(base).map_err(internal)?;
    drop_derived(&mut doc, s.derived_keys());
    drop_derived(&mut doc, &["controller.bias_v", "controller.constant.dac_v"]);
    let meta = table(&mut doc, &["meta"])?;
    meta.insert("name".into(), toml::Value::String(format!("{}-identified", s.meta.name)));
    meta.insert("title".into(), toml::Value::String(format!("{} on the identified plant", s.meta.title)));
    let plant = table(&mut doc, &["plant"])?;
    for key in [
        "mass_kg",
        "force_constant",
        "gravity_m_s2",
        "coil_resistance_ohm",
        "coil_inductance_h",
        "current_bandwidth_hz",
    ] {
        if let Some(v) = chosen(id, key) {
            plant.insert(key.into(), toml::Value::Float(v));
        }
    }
    let drive = match m.drive {
        Drive::CurrentAmplifier => DriveConfig::CurrentAmplifier,
        Drive::Voltage => DriveConfig::Voltage,
    };
    if drive == DriveConfig::Voltage {
        plant.insert("drive".into(), toml::Value::String("voltage".into()));
    } else {
        plant.remove("drive");
    }
    if let Some(v) = chosen(id, "amp_gain_a_per_v") {
        table(&mut doc, &["actuator"])?.insert("amp_gain_a_per_v".into(), toml::Value::Float(v));
    }
    table(&mut doc, &["controller", "design"])?.insert("plant".into(), toml::Value::String("scenario".into()));
    toml::to_string(&doc).map_err(internal)
}

fn xy_scenario(base: &str, s: &XyScenario, axis: &str, id: &Identification) -> Result<String, Error> {
    let mut doc: toml::Table = toml::from_str(base).map_err(internal)?;
    drop_derived(&mut doc, s.derived_keys());
    let meta = table(&mut doc, &["meta"])?;
    meta.insert("name".into(), toml::Value::String(format!("{}-identified", s.meta.name)));
    let a = table(&mut doc, &["plant", axis])?;
    for key in [
        "kt_nm_per_a",
        "inertia_kg_m2",
        "damping_nm_s_per_rad",
        "coulomb_nm",
        "static_nm",
        "stribeck_rad_s",
        "viscous_nm_s_per_rad",
    ] {
        if let Some(v) = chosen(id, key) {
            a.insert(key.into(), toml::Value::Float(v));
        }
    }
    if let Some(v) = chosen(id, "torque_lag_s") {
        a.insert("torque_lag_ms".into(), toml::Value::Float(v * 1e3));
    }
    if let Some(v) = chosen(id, "ripple_nm") {
        table(&mut doc, &["plant", "coupling"])?.insert("ripple_nm".into(), toml::Value::Float(v));
    }
    toml::to_string(&doc).map_err(internal)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_fold_into_the_column_map_and_bad_ones_name_the_role() {
        assert_eq!(with_units("t=t_s,y=gap", Some("y=mm")).unwrap(), "t=t_s,y=gap:mm");
        assert_eq!(with_units("t=t_s,y=gap:m", Some(" y = mm ")).unwrap(), "t=t_s,y=gap:mm");
        assert_eq!(with_units("t=t_s,y=gap", None).unwrap(), "t=t_s,y=gap");
        let e = with_units("t=t_s,y=gap", Some("i=mA")).unwrap_err();
        assert_eq!(e, Error::BadInput("--units: role `i` is not in --columns".into()));
        assert!(matches!(with_units("t=t_s", Some("mm")), Err(Error::BadInput(m)) if m.contains("`mm`")));
    }

    #[test]
    fn systems_fit_lists_and_bases_follow_the_cli() {
        assert_eq!(system_name("xy").unwrap(), "xy-table");
        assert_eq!(system_name("maglev").unwrap(), "maglev");
        assert!(matches!(system_name("ball"), Err(Error::BadInput(m)) if m.contains("`ball`")));
        assert_eq!(parse_fit(" a, ,b "), vec!["a".to_string(), "b".to_string()]);
        assert_eq!(default_base("xy-table"), "xy-circle");
        assert_eq!(default_base("maglev"), "maglev-sine-1hz");
        assert_eq!(default_fit("maglev", Drive::CurrentAmplifier), ["force_constant"]);
        assert_eq!(default_fit("maglev", Drive::Voltage).len(), 3);
    }

    #[test]
    fn a_missing_file_and_a_wrong_base_are_bad_input() {
        let r = Request::new("maglev", "/nonexistent/rec.csv", "t=t_s,u=dac_v,y=gap_mm");
        assert!(matches!(identify(&r), Err(Error::BadInput(m)) if m.contains("/nonexistent/rec.csv")));
        let dir = std::env::temp_dir().join(format!("neuroctl-systems-identify-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let data = dir.join("rec.csv");
        std::fs::write(&data, "t_s,dac_v,gap_mm\n0,1,4\n0.001,2,4\n").unwrap();
        let r = Request { base: Some("xy-circle".into()), ..Request::new("maglev", &data, "t=t_s,u=dac_v,y=gap_mm") };
        assert_eq!(
            identify(&r).unwrap_err(),
            Error::BadInput("--base xy-circle is a xy-table scenario, not maglev".into())
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
