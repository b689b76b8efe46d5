//! `neuroctl identify SYSTEM --data FILE.csv --columns MAP --out DIR`: fit
//! a model of a rig to its recording (crates/identify,
//! docs/identification.md) and write DIR/identify.json, the figure
//! DIR/identify.{svg,png} (measured vs model on the validation data,
//! residual autocorrelation with its 99 % band) and, for the grey-box
//! models, DIR/identified.toml: the base scenario with the fitted plant, a
//! scenario `show`, `run` and `design` accept.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{anyhow, Context};
use neuroctl_identify::blackbox::BlackBox;
use neuroctl_identify::data::{self, Detrend, Quantity, ReadSpec};
use neuroctl_identify::fit::sig;
use neuroctl_identify::grey::{parse_drive, AxisGrey, MaglevGrey, MaglevPhysical};
use neuroctl_identify::identify::{identify_blackbox, identify_grey, FitSpec, Identification, Provenance};
use neuroctl_identify::Criterion;
use neuroctl_maglev::scenario::{DriveConfig, MaglevScenario};
use neuroctl_sim::io::write_atomic;
use neuroctl_xy::scenario::XyScenario;

use crate::{bad_input, internal, Failure};

/// The arguments of `neuroctl identify`.
pub struct IdentifyArgs {
    pub system: String,
    pub data: PathBuf,
    pub columns: String,
    pub out: PathBuf,
    pub base: Option<String>,
    pub set: Vec<String>,
    pub model: String,
    pub fit: Option<String>,
    pub criterion: String,
    pub validate_fraction: f64,
    pub dt_s: Option<f64>,
    pub window: Option<String>,
    pub detrend: Option<String>,
    pub units: Option<String>,
    pub drive: Option<String>,
    pub axis: String,
}

/// The default base scenario of a system: its initial values and the
/// scenario identified.toml is built on.
fn default_base(system: &str) -> &'static str {
    match system {
        "xy-table" => "xy-circle",
        _ => "maglev-sine-1hz",
    }
}

/// `--units y=mm,i=mA`: the units folded into the column map.
fn with_units(columns: &str, units: Option<&str>) -> Result<String, Failure> {
    let Some(units) = units else { return Ok(columns.to_string()) };
    let mut specs = data::parse_columns(columns).map_err(bad_input)?;
    for item in units.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let (role, unit) =
            item.split_once('=').ok_or_else(|| bad_input(anyhow!("--units: `{item}` is not role=unit (e.g. y=mm)")))?;
        let c = specs
            .iter_mut()
            .find(|c| c.role == role.trim())
            .ok_or_else(|| bad_input(anyhow!("--units: role `{}` is not in --columns", role.trim())))?;
        c.unit = Some(unit.trim().to_string());
    }
    Ok(specs
        .iter()
        .map(|c| format!("{}={}{}", c.role, c.column, c.unit.as_ref().map(|u| format!(":{u}")).unwrap_or_default()))
        .collect::<Vec<_>>()
        .join(","))
}

pub fn run(a: IdentifyArgs) -> Result<u8, Failure> {
    let system = match a.system.as_str() {
        "maglev" => "maglev",
        "xy" | "xy-table" => "xy-table",
        other => return Err(bad_input(anyhow!("identify: unknown system `{other}` (maglev, xy-table)"))),
    };
    let criterion = Criterion::parse(&a.criterion).map_err(bad_input)?;
    let columns = with_units(&a.columns, a.units.as_deref())?;
    let window = a.window.as_deref().map(data::parse_window).transpose().map_err(bad_input)?;
    let bytes = data::read_file(&a.data).map_err(bad_input)?;
    let origin = a.data.display().to_string();
    let blackbox = match a.model.as_str() {
        "grey" => None,
        m => Some(BlackBox::parse(m).map_err(bad_input)?),
    };
    let ov = crate::parse_overrides(&a.set)?;
    let base_name = a.base.clone().unwrap_or_else(|| default_base(system).to_string());
    let base = neuroctl_systems::load(&base_name, &ov).map_err(bad_input)?;
    if base.system().name != system {
        return Err(bad_input(anyhow!("--base {base_name} is a {} scenario, not {system}", base.system().name)));
    }
    let spec = FitSpec {
        fit: vec![],
        criterion,
        validate_fraction: a.validate_fraction,
        max_lag: neuroctl_identify::validate::MAX_LAG,
    };
    let read = |roles: &[(&str, &[Quantity])]| {
        let rs = ReadSpec { columns: data::parse_columns(&columns)?, dt_s: a.dt_s, window_s: window };
        data::read_csv(&origin, &bytes, &rs, roles)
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
        let mut d = read(&[("t", &[Quantity::Time]), ("u", ANY), ("y", ANY)]).map_err(bad_input)?;
        let how = Detrend::parse(a.detrend.as_deref().unwrap_or("mean")).map_err(bad_input)?;
        d.detrend(how, &["u", "y"]);
        (identify_blackbox(&bb, &d, &spec).map_err(bad_input)?, None)
    } else {
        if let Some(dt) = a.detrend.as_deref().filter(|d| *d != "none") {
            return Err(bad_input(anyhow!(
                "--detrend {dt}: a grey-box model fits the physical values; detrending is for --model arx/oe"
            )));
        }
        match system {
            "maglev" => {
                let s = base.downcast::<MaglevScenario>().expect("a maglev scenario").clone();
                let d = read(MaglevGrey::ROLES).map_err(bad_input)?;
                let drive = match a.drive.as_deref() {
                    Some(name) => parse_drive(name).map_err(|e| bad_input(anyhow!("--drive: {e}")))?,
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
                    .map_err(|e| bad_input(anyhow!("{origin}: {e}")))?;
                let default_fit: &[&str] = match drive {
                    neuroctl_core::plants::maglev::Drive::CurrentAmplifier => &["force_constant"],
                    neuroctl_core::plants::maglev::Drive::Voltage => {
                        &["force_constant", "coil_inductance_h", "coil_resistance_ohm"]
                    }
                };
                let spec = FitSpec { fit: fit_list(a.fit.as_deref(), default_fit), ..spec };
                let id = identify_grey(&m, &d, &spec).map_err(bad_input)?;
                let toml = maglev_scenario(&base.to_toml(), &s, &m, &id)?;
                (id, Some(toml))
            }
            _ => {
                let s = base.downcast::<XyScenario>().expect("an X-Y scenario").clone();
                let d = read(AxisGrey::ROLES).map_err(bad_input)?;
                let params = s.plant.params();
                let axis = match a.axis.as_str() {
                    "x" => params.x,
                    "y" => params.y,
                    o => return Err(bad_input(anyhow!("--axis {o}: x or y"))),
                };
                let m = AxisGrey::for_data(axis, params.coupling.ripple_nm, &d, s.sim.n_sub, s.sim.computation_delay_s)
                    .map_err(|e| bad_input(anyhow!("{origin}: {e}")))?;
                let spec = FitSpec {
                    fit: fit_list(a.fit.as_deref(), &["kt_nm_per_a", "inertia_kg_m2", "damping_nm_s_per_rad"]),
                    ..spec
                };
                let id = identify_grey(&m, &d, &spec).map_err(bad_input)?;
                let toml = xy_scenario(&base.to_toml(), &s, &a.axis, &id)?;
                (id, Some(toml))
            }
        }
    };
    id.provenance = Some(Provenance {
        data_file: origin.clone(),
        data_fnv1a64: data::fnv1a64(&bytes),
        data_bytes: bytes.len() as u64,
        columns: columns.clone(),
        window: a.window.clone().unwrap_or_else(|| "all".into()),
        version: crate::VERSION.into(),
    });
    std::fs::create_dir_all(&a.out).with_context(|| format!("cannot create {}", a.out.display())).map_err(internal)?;
    let json = serde_json::to_string_pretty(&id).map_err(internal)?;
    write_atomic(&a.out.join("identify.json"), |w| w.write_all(json.as_bytes()))
        .with_context(|| format!("cannot write {}", a.out.join("identify.json").display()))
        .map_err(internal)?;
    if let Some(body) = scenario {
        let text = format!("{}{}", header(&id, &base_name, criterion), body);
        // It must load: a scenario that does not is a defect of this command.
        neuroctl_sim::system::Scenario::parse(&neuroctl_systems::REGISTRY, "identified.toml", &text, &[])
            .map_err(|e| internal(anyhow!("the identified scenario does not load: {e}")))?;
        write_atomic(&a.out.join("identified.toml"), |w| w.write_all(text.as_bytes()))
            .with_context(|| format!("cannot write {}", a.out.join("identified.toml").display()))
            .map_err(internal)?;
    }
    figure(&id, &a.out)?;
    summary(&id, &a.out);
    Ok(0)
}

fn fit_list(given: Option<&str>, default: &[&str]) -> Vec<String> {
    match given {
        Some(s) => s.split(',').map(str::trim).filter(|s| !s.is_empty()).map(str::to_string).collect(),
        None => default.iter().map(|s| s.to_string()).collect(),
    }
}

/// The provenance header and the fitted values' intervals, as comments.
fn header(id: &Identification, base: &str, c: Criterion) -> String {
    let p = id.provenance.as_ref().expect("set before");
    let mut h = String::new();
    let _ = writeln!(h, "# Identified by `neuroctl identify` ({}) from {}", p.version, p.data_file);
    let _ = writeln!(
        h,
        "# data: FNV-1a 64 {} ({} bytes), columns {}, window {}",
        p.data_fnv1a64, p.data_bytes, p.columns, p.window
    );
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

fn table<'a>(doc: &'a mut toml::Table, path: &[&str]) -> &'a mut toml::Table {
    let mut t = doc;
    for p in path {
        t = t
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(Default::default()))
            .as_table_mut()
            .expect("a table");
    }
    t
}

fn maglev_scenario(base: &str, s: &MaglevScenario, m: &MaglevGrey, id: &Identification) -> Result<String, Failure> {
    use neuroctl_sim::SystemScenario;
    let mut doc: toml::Table = toml::from_str(base).map_err(internal)?;
    drop_derived(&mut doc, s.derived_keys());
    drop_derived(&mut doc, &["controller.bias_v", "controller.constant.dac_v"]);
    let meta = table(&mut doc, &["meta"]);
    meta.insert("name".into(), toml::Value::String(format!("{}-identified", s.meta.name)));
    meta.insert("title".into(), toml::Value::String(format!("{} on the identified plant", s.meta.title)));
    let plant = table(&mut doc, &["plant"]);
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
        neuroctl_core::plants::maglev::Drive::CurrentAmplifier => DriveConfig::CurrentAmplifier,
        neuroctl_core::plants::maglev::Drive::Voltage => DriveConfig::Voltage,
    };
    if drive == DriveConfig::Voltage {
        plant.insert("drive".into(), toml::Value::String("voltage".into()));
    } else {
        plant.remove("drive");
    }
    if let Some(v) = chosen(id, "amp_gain_a_per_v") {
        table(&mut doc, &["actuator"]).insert("amp_gain_a_per_v".into(), toml::Value::Float(v));
    }
    table(&mut doc, &["controller", "design"]).insert("plant".into(), toml::Value::String("scenario".into()));
    toml::to_string(&doc).map_err(internal)
}

fn xy_scenario(base: &str, s: &XyScenario, axis: &str, id: &Identification) -> Result<String, Failure> {
    use neuroctl_sim::SystemScenario;
    let mut doc: toml::Table = toml::from_str(base).map_err(internal)?;
    drop_derived(&mut doc, s.derived_keys());
    let meta = table(&mut doc, &["meta"]);
    meta.insert("name".into(), toml::Value::String(format!("{}-identified", s.meta.name)));
    let a = table(&mut doc, &["plant", axis]);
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
        table(&mut doc, &["plant", "coupling"]).insert("ripple_nm".into(), toml::Value::Float(v));
    }
    toml::to_string(&doc).map_err(internal)
}

/// DIR/identify.{svg,png}: measured vs model on the validation data (one
/// panel per output) and the residual autocorrelation with its 99 % band.
fn figure(id: &Identification, dir: &Path) -> Result<(), Failure> {
    use neuroctl_report::figures::{decimate, write_figure, Figure, Panel, Series, Style};
    let mut panels = Vec::new();
    let t = &id.traces.time_s;
    for (o, fit) in id.traces.outputs.iter().zip(&id.outputs) {
        let (scale, unit) = display_unit(&o.unit);
        let y: Vec<f64> = o.measured.iter().map(|v| v * scale).collect();
        let yh: Vec<f64> = o.model.iter().map(|v| v * scale).collect();
        let pts = |v: &[f64]| decimate(t, v, 1200);
        let (mx, my): (Vec<f64>, Vec<f64>) = pts(&y).into_iter().unzip();
        let (hx, hy): (Vec<f64>, Vec<f64>) = pts(&yh).into_iter().unzip();
        panels.push(Panel {
            title: format!(
                "{}: measured and model ({}), validation fit {:.1} %",
                o.column, fit.compared_by, fit.fit_percent
            ),
            x_label: "time (s)".into(),
            y_label: format!("{} ({unit})", o.column),
            series: vec![
                Series { label: "measured".into(), x: mx, y: my, color: 0, style: Style::Line },
                Series { label: "model".into(), x: hx, y: hy, color: 2, style: Style::Dashed },
            ],
            equal_aspect: false,
        });
    }
    let mut series = Vec::new();
    for (j, o) in id.outputs.iter().enumerate() {
        let w = &o.whiteness;
        let lags: Vec<f64> = w.lags.iter().map(|l| *l as f64).collect();
        series.push(Series {
            label: format!("r_ε(τ) {}", o.column),
            x: lags.clone(),
            y: w.values.clone(),
            color: 1 + j,
            style: Style::Points,
        });
        if j == 0 {
            let ends = vec![0.0, *lags.last().unwrap_or(&1.0)];
            series.push(Series {
                label: "99 % band".into(),
                x: ends.clone(),
                y: vec![w.band; 2],
                color: 0,
                style: Style::Dashed,
            });
            series.push(Series { label: String::new(), x: ends, y: vec![-w.band; 2], color: 0, style: Style::Dashed });
        }
    }
    panels.push(Panel {
        title: "residual autocorrelation (validation data)".into(),
        x_label: "lag τ (samples)".into(),
        y_label: "r_ε(τ)".into(),
        series,
        equal_aspect: false,
    });
    let fig = Figure {
        name: "identify".into(),
        title: format!("neuroctl identify — {} ({})", id.structure, id.criterion.name()),
        panels,
        contour_left: false,
    };
    write_figure(dir, &fig, &[]).map_err(|e| internal(anyhow!(e)))
}

fn display_unit(si: &str) -> (f64, &str) {
    match si {
        "m" => (1e3, "mm"),
        "rad" => (1.0, "rad"),
        "A" => (1.0, "A"),
        "V" => (1.0, "V"),
        "m/s" => (1e3, "mm/s"),
        other => (1.0, other),
    }
}

fn summary(id: &Identification, dir: &Path) {
    say!(
        "{} ({}, {}): {} estimation + {} validation samples",
        id.structure,
        id.criterion.name(),
        id.predictor,
        id.estimation_samples,
        id.validation_samples
    );
    say!("{:<24} {:>14} {:>14} {:>30}  identifiable", "parameter", "estimate", "± 95 %", "95 % interval");
    for e in &id.parameters {
        say!(
            "{:<24} {:>14} {:>14} {:>30}  {}",
            e.name,
            sig(e.value),
            sig(1.959964 * e.std_error),
            format!("{} … {}", sig(e.ci95[0]), sig(e.ci95[1])),
            if e.identifiable { "yes" } else { "NO" }
        );
    }
    for o in &id.outputs {
        say!(
            "{}: fit {:.1} % on the validation data ({}); residuals white: {}; uncorrelated with past input: {}",
            o.column,
            o.fit_percent,
            o.compared_by,
            if o.whiteness.pass { "yes" } else { "no" },
            if o.cross_correlation.pass { "yes" } else { "no" }
        );
    }
    for w in &id.warnings {
        say!("warning: {w}");
    }
    for n in &id.notes {
        say!("note: {n}");
    }
    say!("wrote {}", dir.display());
}
