//! The ledger on an identified plant (`neuroctl claims --plant
//! DIR/identified.toml`): the papers' claims judged on the user's rig as
//! `neuroctl identify` found it, instead of on the papers' priors.
//!
//! ```text
//! studies          only the paper of the identified system (maglev: B, xy-table: A)
//! overrides        every parameter identify.json lists (fitted and fixed), at the
//!                  value identified.toml holds, after each study's `set`
//! prior on key k   k identified (fitted, identifiable): normal(value, SE) truncated to
//!                  (0, ∞), SE = identify.json's std_error (the Jacobian's, not the
//!                  4-digit interval of the toml's comments); a paper prior on several
//!                  keys keeps its other keys
//! other priors     as the claims files give them (a study's own priors too: they are
//!                  its designed perturbations, factors on the identified nominal)
//! calibration      off: its targets are the papers' baseline numbers, their rigs
//! ```

use serde_json::{json, Value};

use super::defs::{fnv1a64, Definitions, PriorDef};

/// The largest identified.toml read (bytes).
pub const MAX_TOML_BYTES: usize = 1 << 20;
/// The largest identify.json read (bytes).
pub const MAX_JSON_BYTES: usize = 4 << 20;
/// The most parameters (fitted and fixed) an identification may list.
pub const MAX_PARAMETERS: usize = 32;

/// One parameter of the identification, as the ledger applies it.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// identify.json's name (`force_constant`).
    pub name: String,
    /// The scenario key (`plant.force_constant`).
    pub key: String,
    /// The value in the key's unit.
    pub value: f64,
    /// The standard error in the key's unit (fitted only).
    pub std_error: Option<f64>,
    /// Fitted (not held fixed).
    pub fitted: bool,
    /// Fitted and identifiable: its prior is replaced.
    pub identified: bool,
}

/// An identified plant, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct Plant {
    /// identified.toml as given.
    pub file: String,
    /// FNV-1a 64 of its bytes (hex).
    pub fnv1a64: String,
    /// identify.json next to it.
    pub json_file: String,
    /// FNV-1a 64 of its bytes (hex).
    pub json_fnv1a64: String,
    /// `maglev` or `xy-table`.
    pub system: String,
    /// The paper whose studies run on it.
    pub paper: String,
    /// The parameters, fitted then fixed.
    pub parameters: Vec<Parameter>,
    /// Structural keys the identified model needs (`plant.drive`).
    pub structure: Vec<(String, String)>,
}

/// The scenario key of an identify.json parameter of `model` (`axis` for
/// an X-Y axis) and the factor from its unit to the key's, as
/// `neuroctl identify` writes identified.toml.
pub fn scenario_key(model: &str, axis: &str, name: &str) -> Option<(String, f64)> {
    match model {
        "maglev" => match name {
            "mass_kg"
            | "force_constant"
            | "gravity_m_s2"
            | "coil_resistance_ohm"
            | "coil_inductance_h"
            | "current_bandwidth_hz" => Some((format!("plant.{name}"), 1.0)),
            "amp_gain_a_per_v" => Some(("actuator.amp_gain_a_per_v".into(), 1.0)),
            _ => None,
        },
        "xy-axis" => match name {
            "kt_nm_per_a"
            | "inertia_kg_m2"
            | "damping_nm_s_per_rad"
            | "coulomb_nm"
            | "static_nm"
            | "stribeck_rad_s"
            | "viscous_nm_s_per_rad" => Some((format!("plant.{axis}.{name}"), 1.0)),
            "torque_lag_s" => Some((format!("plant.{axis}.torque_lag_ms"), 1e3)),
            "ripple_nm" => Some(("plant.coupling.ripple_nm".into(), 1.0)),
            _ => None,
        },
        _ => None,
    }
}

fn number(table: &toml::Table, key: &str) -> Option<f64> {
    let mut t = table;
    let parts: Vec<&str> = key.split('.').collect();
    for p in &parts[..parts.len() - 1] {
        t = t.get(*p)?.as_table()?;
    }
    let v = t.get(*parts.last()?)?;
    v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
}

/// Equal to the toml's round-trip text of the value (identify writes the
/// f64 itself; a factor may cost the last bit).
fn same(a: f64, b: f64) -> bool {
    a == b || (a - b).abs() <= 4.0 * f64::EPSILON * a.abs().max(b.abs())
}

/// Reads and checks identified.toml (`file`, its text) against
/// identify.json (`json_file`, its text): the system, every parameter's
/// key, value and standard error. A one-line error names what is wrong.
pub fn parse(file: &str, text: &str, json_file: &str, json_text: &str) -> Result<Plant, String> {
    let here = |m: String| format!("--plant {file}: {m}");
    if text.len() > MAX_TOML_BYTES {
        return Err(here(format!("larger than {MAX_TOML_BYTES} bytes: not an identified.toml")));
    }
    if json_text.len() > MAX_JSON_BYTES {
        return Err(here(format!("{json_file} is larger than {MAX_JSON_BYTES} bytes: not an identify.json")));
    }
    let table: toml::Table = text.parse().map_err(|e: toml::de::Error| {
        here(format!("not TOML ({})", e.message().lines().next().unwrap_or("").trim()))
    })?;
    let id: Value = serde_json::from_str(json_text)
        .map_err(|e| here(format!("{json_file} is not JSON ({e}): the identify.json written with it is needed")))?;
    let model = id.get("model").and_then(Value::as_str).unwrap_or("");
    let (system, paper) = match model {
        "maglev" => ("maglev", "b"),
        "xy-axis" => ("xy-table", "a"),
        "arx" | "oe" => {
            return Err(here(format!(
                "{json_file} is a black-box {model} model: the ledger's studies need a grey-box (physical) plant"
            )))
        }
        other => return Err(here(format!("{json_file}: unknown model `{other}` (maglev or xy-axis)"))),
    };
    if table.get("plant").and_then(|p| p.as_table()).is_none() {
        return Err(here("no [plant] table: not an identified scenario".into()));
    }
    let list = |k: &str| id.get(k).and_then(Value::as_array).cloned().unwrap_or_default();
    let (fitted, fixed) = (list("parameters"), list("fixed"));
    if fitted.is_empty() {
        return Err(here(format!("{json_file} lists no fitted parameters")));
    }
    if fitted.len() + fixed.len() > MAX_PARAMETERS {
        return Err(here(format!("{json_file} lists more than {MAX_PARAMETERS} parameters")));
    }
    let mut parameters = Vec::new();
    for (is_fitted, p) in fitted.iter().map(|p| (true, p)).chain(fixed.iter().map(|p| (false, p))) {
        let name = p
            .get("name")
            .and_then(Value::as_str)
            .ok_or_else(|| here(format!("{json_file}: a parameter without a name")))?;
        let value = p.get("value").and_then(Value::as_f64).filter(|v| v.is_finite() && *v > 0.0);
        let Some(value) = value else {
            return Err(here(format!("{json_file}: {name}: the value is not a finite positive number")));
        };
        let axes: &[&str] = if model == "xy-axis" { &["x", "y"] } else { &[""] };
        let keys: Vec<(String, f64)> = axes.iter().filter_map(|a| scenario_key(model, a, name)).collect();
        if keys.is_empty() {
            return Err(here(format!("{json_file}: `{name}` is not a parameter of the {system} plant")));
        }
        // The identified value is the toml's (an unidentifiable one: the initial).
        let identifiable = p.get("identifiable").and_then(Value::as_bool).unwrap_or(false);
        let initial = p.get("initial").and_then(Value::as_f64);
        let want = if is_fitted && !identifiable { initial.unwrap_or(value) } else { value };
        let hits: Vec<&(String, f64)> =
            keys.iter().filter(|(k, f)| number(&table, k).is_some_and(|x| same(x, want * f))).collect();
        let (key, factor) = match hits[..] {
            [one] => one.clone(),
            [] => {
                return Err(here(format!(
                    "{name} = {want:e} (identify.json) is not what it holds at {}: the two files are not of one identification",
                    keys.iter().map(|(k, _)| k.as_str()).collect::<Vec<_>>().join(" or ")
                )))
            }
            _ => return Err(here(format!("{name}: both axes hold {want:e}; which axis was identified is ambiguous"))),
        };
        let std_error = if is_fitted {
            let se = p.get("std_error").and_then(Value::as_f64).filter(|s| s.is_finite() && *s > 0.0);
            if identifiable && se.is_none() {
                return Err(here(format!("{json_file}: {name}: the standard error is not a finite positive number")));
            }
            se.map(|s| s * factor)
        } else {
            None
        };
        parameters.push(Parameter {
            name: name.into(),
            key,
            value: want * factor,
            std_error,
            fitted: is_fitted,
            identified: is_fitted && identifiable,
        });
    }
    let mut structure = Vec::new();
    if model == "maglev" {
        if let Some(d) = table.get("plant").and_then(|p| p.get("drive")).and_then(|d| d.as_str()) {
            structure.push(("plant.drive".to_string(), toml::Value::String(d.into()).to_string()));
        }
    }
    Ok(Plant {
        file: file.into(),
        fnv1a64: format!("{:016x}", fnv1a64(text.as_bytes())),
        json_file: json_file.into(),
        json_fnv1a64: format!("{:016x}", fnv1a64(json_text.as_bytes())),
        system: system.into(),
        paper: paper.into(),
        parameters,
        structure,
    })
}

impl Plant {
    /// The overrides every study gets after its `set`.
    pub fn overrides(&self) -> Vec<(String, String)> {
        let mut ov = self.structure.clone();
        ov.extend(self.parameters.iter().map(|p| (p.key.clone(), neuroctl_sim::sweep::override_value(p.value))));
        ov
    }

    /// The prior distribution of an identified parameter (sweep grammar).
    pub fn dist(p: &Parameter) -> Option<String> {
        p.std_error.filter(|_| p.identified).map(|se| format!("normal:{:?}:{se:?}", p.value))
    }

    /// The provenance recorded in draws.json and claims.json (`plant`).
    pub fn provenance(&self, skipped: &[String]) -> Value {
        json!({
            "file": self.file,
            "fnv1a64": self.fnv1a64,
            "identify_json": self.json_file,
            "identify_json_fnv1a64": self.json_fnv1a64,
            "system": self.system,
            "paper": self.paper,
            "skipped_papers": skipped,
            "calibration": "off: its targets are the papers' baseline numbers, which describe the papers' rigs",
            "parameters": self.parameters.iter().map(|p| json!({
                "name": p.name,
                "key": p.key,
                "value": p.value,
                "std_error": p.std_error,
                "identified": p.identified,
                "prior": Self::dist(p).map(|d| format!("{d} truncated to (0, inf)")),
            })).collect::<Vec<_>>(),
            "rule": "studies of the identified system's paper only; every parameter identify.json lists set at its identified.toml value after each study's set; a paper prior on an identified (fitted, identifiable) key replaced by normal(value, SE) truncated to (0, inf), SE from identify.json; other priors as written; calibration off",
        })
    }

    /// The definitions on this plant: its paper only (the others are
    /// returned, skipped), the overrides in every study's `set`, the priors
    /// on identified keys replaced and the calibration off.
    pub fn apply(&self, defs: &Definitions) -> Result<(Definitions, Vec<String>), String> {
        let mut out = defs.clone();
        let skipped: Vec<String> =
            out.papers.iter().filter(|p| p.paper != self.paper).map(|p| p.paper.clone()).collect();
        out.papers.retain(|p| p.paper == self.paper);
        let p = out.papers.first_mut().ok_or_else(|| format!("no claims of paper {}", self.paper))?;
        // Off; its pool stays, the candidates a study's first `--samples`
        // feasible draws are found among.
        p.pool = p.claims.calibration.take().map(|c| c.pool);
        for s in &mut p.claims.studies {
            for (k, v) in self.overrides() {
                let value: toml::Value = format!("x = {v}")
                    .parse::<toml::Table>()
                    .ok()
                    .and_then(|t| t.get("x").cloned())
                    .ok_or_else(|| format!("{k} = {v}: not a TOML value"))?;
                s.set.insert(k, value);
            }
        }
        let source = format!(
            "identified: normal(value, standard error) from {} (FNV-1a {}) next to {} (FNV-1a {}), truncated to (0, inf)",
            self.json_file, self.json_fnv1a64, self.file, self.fnv1a64
        );
        let mut priors = Vec::new();
        for prior in std::mem::take(&mut p.priors.priors) {
            let (mine, rest): (Vec<String>, Vec<String>) =
                prior.keys.iter().cloned().partition(|k| self.parameters.iter().any(|x| x.identified && &x.key == k));
            if mine.is_empty() || !prior.active() {
                priors.push(prior);
                continue;
            }
            for (n, key) in mine.iter().enumerate() {
                let x = self.parameters.iter().find(|x| &x.key == key).expect("an identified key");
                let id = if rest.is_empty() && mine.len() == 1 {
                    prior.id.clone()
                } else {
                    format!("{}-identified-{n}", prior.id)
                };
                priors.push(PriorDef {
                    id,
                    keys: vec![key.clone()],
                    dist: Self::dist(x),
                    source: source.clone(),
                    truncate: Some((0.0, f64::INFINITY)),
                    scenarios: prior.scenarios.clone(),
                    ..prior.clone()
                });
            }
            if !rest.is_empty() {
                priors.push(PriorDef { keys: rest, ..prior });
            }
        }
        // An identified key no prior draws: its interval is drawn all the same.
        for x in self.parameters.iter().filter(|x| x.identified) {
            if !priors.iter().any(|q| q.active() && q.keys.contains(&x.key)) {
                priors.push(PriorDef {
                    id: format!("identified-{}", x.name),
                    keys: vec![x.key.clone()],
                    dist: Self::dist(x),
                    estimate: None,
                    source: source.clone(),
                    scenarios: None,
                    variants: None,
                    pending: None,
                    fixed: None,
                    truncate: Some((0.0, f64::INFINITY)),
                });
            }
        }
        p.priors.priors = priors;
        out.digests.insert("identified.toml".into(), self.fnv1a64.clone());
        out.digests.insert("identify.json".into(), self.json_fnv1a64.clone());
        Ok((out, skipped))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The force constant identified and its standard error (any values
    /// far from the papers' prior, uniform 3.89e-6 … 9.61e-6).
    const K: f64 = 1.2e-5;
    const SE: f64 = 2.0e-7;
    /// Draws per study in the test of the drawn prior.
    const DRAWS: usize = 400;
    /// Mean within this many standard errors of the mean; SD within this
    /// relative error of SE (400 normal draws: 3 SE/√400, ±15 %).
    const MEAN_TOL_SE: f64 = 3.0 / 20.0;
    const SD_REL_TOL: f64 = 0.15;

    fn maglev_files(k_toml: f64) -> (String, String) {
        let toml =
            format!("[plant]\nforce_constant = {k_toml:?}\nmass_kg = 0.75\n\n[actuator]\namp_gain_a_per_v = 1.1\n");
        let json = json!({
            "model": "maglev",
            "parameters": [{"name": "force_constant", "initial": 9e-6, "value": K, "std_error": SE, "identifiable": true}],
            "fixed": [{"name": "mass_kg", "value": 0.75}, {"name": "amp_gain_a_per_v", "value": 1.1}],
        });
        (toml, json.to_string())
    }

    #[test]
    fn the_ledger_draws_the_identified_value_and_its_standard_error() {
        let (t, j) = maglev_files(K);
        let plant = parse("id/identified.toml", &t, "id/identify.json", &j).unwrap();
        let defs = Definitions::builtin().unwrap();
        let (on, skipped) = plant.apply(&defs).unwrap();
        assert_eq!(skipped, vec!["a".to_string()]);
        assert_eq!(on.papers.len(), 1);
        assert_eq!(on.papers[0].paper, "b");
        assert!(on.papers[0].claims.calibration.is_none(), "the calibration is off");
        let pool = defs.papers.iter().find(|p| p.paper == "b").unwrap().claims.calibration.as_ref().unwrap().pool;
        assert_eq!(crate::ledger::candidates(&on.papers[0], 8), pool * 8, "the pool kept for the feasibility");
        let p = &on.papers[0];
        for s in &p.claims.studies {
            let plan = crate::plan::plan_study(p, s, DRAWS, 7, true).unwrap();
            let u = plan.unknowns.iter().position(|u| u.keys == ["plant.force_constant"]).expect("a prior on it");
            assert!(plan.unknowns[u].source.starts_with("identified"));
            let xs: Vec<f64> = plan.draws.iter().map(|d| d.values[u]).collect();
            let mean = xs.iter().sum::<f64>() / xs.len() as f64;
            let sd = (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (xs.len() - 1) as f64).sqrt();
            assert!((mean - K).abs() < MEAN_TOL_SE * SE, "study {}: mean {mean:e}, identified {K:e}", s.id);
            assert!((sd / SE - 1.0).abs() < SD_REL_TOL, "study {}: SD {sd:e}, SE {SE:e}", s.id);
            // The base overrides hold the identified value (the nominal of a factor).
            assert!(plan.base.iter().any(|(k, v)| k == "plant.force_constant" && v.parse::<f64>() == Ok(K)));
            // A prior on a key not identified is the paper's as written.
            let m = plan.unknowns.iter().find(|u| u.id == "ball-mass").unwrap();
            assert_eq!(m.dist, "uniform:0.745:0.755");
        }
    }

    #[test]
    fn a_truncated_prior_stays_inside_its_range() {
        let (t, j) = maglev_files(K);
        let mut plant = parse("f", &t, "j", &j).unwrap();
        plant.parameters[0].std_error = Some(K); // half the draws would be < 0
        let (on, _) = plant.apply(&Definitions::builtin().unwrap()).unwrap();
        let p = &on.papers[0];
        let plan = crate::plan::plan_study(p, &p.claims.studies[0], DRAWS, 3, true).unwrap();
        let u = plan.unknowns.iter().position(|u| u.keys == ["plant.force_constant"]).unwrap();
        assert!(plan.draws.iter().all(|d| d.values[u] > 0.0));
    }

    #[test]
    fn bad_files_are_refused_in_one_line() {
        let (t, j) = maglev_files(K);
        let (t2, _) = maglev_files(K * 1.01);
        let arx = json!({"model": "arx", "parameters": [{"name": "a1", "value": 1.0}]}).to_string();
        let no_se = j.replace(&format!("\"std_error\":{SE:?}"), "\"std_error\":null");
        assert_ne!(no_se, j);
        let other = j.replace("force_constant", "spring_rate");
        for (toml, json, says) in [
            (t2.as_str(), j.as_str(), "not of one identification"),
            (t.as_str(), arx.as_str(), "black-box"),
            (t.as_str(), no_se.as_str(), "standard error"),
            (t.as_str(), other.as_str(), "`spring_rate` is not a parameter"),
            ("not = [toml", j.as_str(), "not TOML"),
            (t.as_str(), "{", "not JSON"),
            ("[meta]\n", j.as_str(), "no [plant]"),
        ] {
            let e = parse("id/identified.toml", toml, "id/identify.json", json).unwrap_err();
            assert!(e.contains(says) && e.starts_with("--plant id/identified.toml: "), "{e}");
            assert!(!e.contains('\n'), "one line: {e}");
        }
        let big = "#".repeat(MAX_TOML_BYTES + 1);
        assert!(parse("f", &big, "j", &j).unwrap_err().contains("larger than"));
    }

    #[test]
    fn an_axis_plant_runs_paper_a_and_skips_paper_b() {
        let kt = 0.4321;
        let t = format!("[plant.x]\nkt_nm_per_a = {kt:?}\n[plant.y]\nkt_nm_per_a = 0.5\n");
        let j = json!({"model": "xy-axis", "parameters": [{"name": "kt_nm_per_a", "value": kt, "std_error": 0.01, "identifiable": true}], "fixed": []}).to_string();
        let plant = parse("f", &t, "j", &j).unwrap();
        assert_eq!(plant.parameters[0].key, "plant.x.kt_nm_per_a");
        let (on, skipped) = plant.apply(&Definitions::builtin().unwrap()).unwrap();
        assert_eq!(skipped, vec!["b".to_string()]);
        assert!(on.papers.iter().all(|p| p.paper == "a") && on.papers[0].claims.calibration.is_none());
        // The paper's prior on both axes keeps the y axis; x is the identified one.
        let pr = &on.papers[0].priors.priors;
        let x = pr.iter().find(|p| p.keys == ["plant.x.kt_nm_per_a"]).unwrap();
        assert_eq!(x.dist.as_deref(), Some("normal:0.4321:0.01"));
        assert!(pr.iter().any(|p| p.keys == ["plant.y.kt_nm_per_a"] && p.dist != x.dist));
    }
}
