//! The candidate draws of a study: every prior drawn from a stream of its
//! own, so that draw i of a paper is **one rig** shared by all the paper's
//! studies (the calibration on the baseline's numbers of one study applies
//! to the others), and each variant's overrides for a draw.
//!
//! ```text
//! paper seed            s_P = ledger seed XOR FNV-1a("paper/P")
//! prior q, draw i       x = dist_q(Rng::for_stream(s_P XOR FNV-1a(scope/q), i))
//!                       scope = "paper" for the paper's priors, the study's id for its own
//!                       a factor (scale:, logscale:) multiplies the key's nominal value
//!                       (every element of an array key); an integer key draws integers
//! run seed, draw i      sim.seed = sample_seed(s_P, i)
//! ```
//!
//! Overrides of variant v in draw i, in order (a later one wins):
//!
//! ```text
//! study set → (--quick: quick_set) → drawn values (limited to v where the prior says)
//!   → v's set → v's scale (factor × the value so far: v's set of the key, else the
//!     value before v's set) → sim.seed
//! ```
//!
//! The **rig** of draw i is the scenario with the drawn values that apply to
//! every variant (not those a prior limits to some variants, e.g. a
//! robustness study's disturbance): the feasibility rules are checked on it.

use serde::{Deserialize, Serialize};

use super::defs::{fnv1a64, parse_dist, PaperDefs, PriorDef, PriorDist, StudyDef, VariantDef};
use neuroctl_sim::rng::Rng;
use neuroctl_sim::sweep::{self, Dist};
use neuroctl_sim::system::{Feasibility, Scenario};
use neuroctl_sim::ScenarioTemplate;

/// A study's overrides table as `--set` pairs (TOML value texts).
pub fn table_overrides(t: &toml::Table) -> Vec<(String, String)> {
    t.iter().map(|(k, v)| (k.clone(), v.to_string())).collect()
}

/// An unknown of a study, as recorded with its draws.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Unknown {
    /// The prior's id.
    pub id: String,
    /// The keys it sets.
    pub keys: Vec<String>,
    /// Its distribution as written.
    pub dist: String,
    /// The docs/estimates.md row.
    pub estimate: Option<String>,
    /// Its source.
    pub source: String,
    /// The variants it applies to (all when `None`).
    pub variants: Option<Vec<String>>,
    /// For a choice: its values (the draw records the index).
    pub choices: Option<Vec<String>>,
    /// `paper` (one rig for all the paper's studies) or the study's id.
    #[serde(default)]
    pub scope: String,
    /// A truncated distribution: the open interval its draws lie in.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub truncate: Option<(f64, f64)>,
}

/// The most draws a truncated prior makes for one value; a value still
/// outside its interval after them is kept (the rig's checks then refuse
/// it and the draw is counted infeasible).
pub const MAX_TRUNCATION_TRIES: usize = 64;

/// One draw: the value of every unknown and the run seed.
#[derive(Debug, Clone, PartialEq)]
pub struct Draw {
    /// Index among the candidates.
    pub index: usize,
    /// `sim.seed` of every variant's run.
    pub seed: u64,
    /// One value per unknown: the first key's value (an array: its first
    /// element; a choice: its index).
    pub values: Vec<f64>,
    /// `(unknown, key, TOML value text)` to apply.
    pub params: Vec<(usize, String, String)>,
}

/// A planned study.
#[derive(Debug, Clone)]
pub struct StudyPlan {
    /// `a` or `b`.
    pub paper: String,
    /// The study's definition.
    pub def: StudyDef,
    /// The overrides before the priors.
    pub base: Vec<(String, String)>,
    /// The scenario read and parsed once with `base` applied, or the
    /// message loading it gives (then every run is invalid with it).
    pub template: Result<ScenarioTemplate, String>,
    /// The unknowns, in draw order.
    pub unknowns: Vec<Unknown>,
    /// The paper's seed (shared by its studies).
    pub seed: u64,
    /// Every candidate draw.
    pub draws: Vec<Draw>,
}

/// The seed of a paper's draws: the ledger seed mixed with the paper.
pub fn paper_seed(seed: u64, paper: &str) -> u64 {
    seed ^ fnv1a64(format!("paper/{paper}").as_bytes())
}

/// The stream seed of prior `id` in `scope` (`paper` or a study id).
pub fn prior_stream(paper_seed: u64, scope: &str, id: &str) -> u64 {
    paper_seed ^ fnv1a64(format!("{scope}/{id}").as_bytes())
}

/// How one prior sets its keys in a draw.
#[derive(Debug, Clone)]
enum Drawn {
    /// A numeric distribution; per key its nominal value (for a factor)
    /// and whether it is an integer; an array key: its nominal elements.
    Numeric(Dist, Vec<Nominal>),
    /// One of these TOML value texts.
    Choice(Vec<String>),
}

#[derive(Debug, Clone)]
enum Nominal {
    Scalar { value: f64, integer: bool },
    Array(Vec<f64>),
}

fn nominal(table: &toml::Table, key: &str, prior: &str) -> Result<Nominal, String> {
    let v = neuroctl_sim::overrides::get_value(table, key).ok_or_else(|| format!("prior `{prior}`: no key `{key}`"))?;
    match v {
        toml::Value::Integer(i) => Ok(Nominal::Scalar { value: *i as f64, integer: true }),
        toml::Value::Float(f) => Ok(Nominal::Scalar { value: *f, integer: false }),
        toml::Value::Array(a) => a
            .iter()
            .map(|x| x.as_float().or_else(|| x.as_integer().map(|i| i as f64)))
            .collect::<Option<Vec<f64>>>()
            .filter(|v| !v.is_empty())
            .map(Nominal::Array)
            .ok_or_else(|| format!("prior `{prior}`: `{key}` is not an array of numbers")),
        _ => Err(format!("prior `{prior}`: `{key}` is not numeric")),
    }
}

fn unknown(p: &PriorDef, scope: &str) -> Result<(Unknown, PriorDist), String> {
    let dist = p.dist.clone().unwrap_or_default();
    let d = parse_dist(&p.keys, &dist)?;
    let choices = match &d {
        PriorDist::Choice(v) => Some(v.clone()),
        PriorDist::Numeric(_) => None,
    };
    Ok((
        Unknown {
            id: p.id.clone(),
            keys: p.keys.clone(),
            dist,
            estimate: p.estimate.clone(),
            source: p.source.clone(),
            variants: p.variants.clone(),
            choices,
            scope: scope.to_string(),
            truncate: p.truncate,
        },
        d,
    ))
}

/// The array text of `elements`, each in round-trip form.
fn array_text(elements: &[f64]) -> String {
    format!("[{}]", elements.iter().map(|v| format!("{v:?}")).collect::<Vec<_>>().join(", "))
}

/// The base overrides of a study (its `set`, then with `--quick` its
/// `quick_set` or the system's quick overrides).
pub fn base_overrides(study: &StudyDef, quick: bool) -> Vec<(String, String)> {
    let mut base = table_overrides(&study.set);
    if quick {
        match &study.quick_set {
            Some(q) => base.extend(table_overrides(q)),
            None => base.extend(neuroctl_systems::batch::quick_overrides(&study.scenario)),
        }
    }
    base
}

/// Plans `candidates` draws of study `study` of `paper`.
pub fn plan_study(
    paper: &PaperDefs,
    study: &StudyDef,
    candidates: usize,
    seed: u64,
    quick: bool,
) -> Result<StudyPlan, String> {
    let base = base_overrides(study, quick);
    let template = neuroctl_systems::template(&study.scenario, &base).map_err(|e| e.to_string());
    let priors: Vec<(&PriorDef, &str)> = paper
        .priors
        .priors
        .iter()
        .filter(|p| p.active() && p.applies_to(&study.scenario))
        .map(|p| (p, "paper"))
        .chain(study.priors.iter().filter(|p| p.active()).map(|p| (p, study.id.as_str())))
        .collect();
    let table: Option<toml::Table> =
        template.as_ref().ok().and_then(|t| t.instantiate(&[]).ok()).map(|s| s.resolved_table());
    let mut unknowns = Vec::new();
    let mut drawn = Vec::new();
    for (p, scope) in &priors {
        let (u, d) = unknown(p, scope).map_err(|e| format!("prior `{}`: {e}", p.id))?;
        let how = match d {
            PriorDist::Choice(v) => Drawn::Choice(v),
            PriorDist::Numeric(dist) => {
                let table = table.as_ref().ok_or_else(|| {
                    format!(
                        "study `{}`: the scenario does not load ({})",
                        study.id,
                        template.as_ref().err().cloned().unwrap_or_default()
                    )
                })?;
                let noms = p.keys.iter().map(|k| nominal(table, k, &p.id)).collect::<Result<Vec<_>, _>>()?;
                if noms.iter().any(|n| matches!(n, Nominal::Array(_))) && !dist.is_factor() {
                    return Err(format!("prior `{}`: an array key takes a factor (scale:, logscale:)", p.id));
                }
                Drawn::Numeric(dist, noms)
            }
        };
        unknowns.push(u);
        drawn.push(how);
    }
    let pseed = paper_seed(seed, &paper.paper);
    let streams: Vec<u64> = unknowns.iter().map(|u| prior_stream(pseed, &u.scope, &u.id)).collect();
    let draws = (0..candidates)
        .map(|index| {
            let mut values = vec![f64::NAN; unknowns.len()];
            let mut params = Vec::new();
            for (u, how) in drawn.iter().enumerate() {
                let mut rng = Rng::for_stream(streams[u], index as u64);
                match how {
                    Drawn::Choice(vals) => {
                        let i = ((rng.uniform() * vals.len() as f64) as usize).min(vals.len() - 1);
                        values[u] = i as f64;
                        for k in &unknowns[u].keys {
                            params.push((u, k.clone(), vals[i].clone()));
                        }
                    }
                    Drawn::Numeric(dist, noms) => {
                        let integer = matches!(noms.first(), Some(Nominal::Scalar { integer: true, .. }));
                        let mut x = if integer { dist.draw_integer(&mut rng) } else { dist.draw(&mut rng) };
                        if let Some((lo, hi)) = unknowns[u].truncate {
                            for _ in 1..MAX_TRUNCATION_TRIES {
                                if x > lo && x < hi {
                                    break;
                                }
                                x = dist.draw(&mut rng);
                            }
                        }
                        for (j, (k, n)) in unknowns[u].keys.iter().zip(noms).enumerate() {
                            let (first, text) = match n {
                                Nominal::Scalar { value, .. } => {
                                    let v = if dist.is_factor() { value * x } else { x };
                                    (v, sweep::override_value(v))
                                }
                                Nominal::Array(a) => {
                                    let v: Vec<f64> = a.iter().map(|e| e * x).collect();
                                    (v[0], array_text(&v))
                                }
                            };
                            if j == 0 {
                                values[u] = first;
                            }
                            params.push((u, k.clone(), text));
                        }
                    }
                }
            }
            Draw { index, seed: sweep::sample_seed(pseed, index), values, params }
        })
        .collect();
    Ok(StudyPlan { paper: paper.paper.clone(), def: study.clone(), base, template, unknowns, seed: pseed, draws })
}

/// A variant's own setting of `key` (`set` or `scale`), which a drawn value
/// of the key does not reach.
pub fn owns(variant: &VariantDef, key: &str) -> bool {
    variant.set.contains_key(key) || variant.scale.contains_key(key)
}

impl StudyPlan {
    /// The overrides of `variant` in `draw` (see the module docs); the
    /// `scale` factors need the value so far, read from the scenario loaded
    /// with the overrides before them.
    pub fn overrides(&self, draw: &Draw, variant: &VariantDef) -> Result<Vec<(String, String)>, String> {
        let mut ov = self.base.clone();
        ov.extend(self.drawn_overrides(draw, variant)?);
        Ok(ov)
    }

    /// True when unknown `u` applies to `variant`.
    pub fn applies(&self, u: usize, variant: &str) -> bool {
        self.unknowns[u].variants.as_ref().is_none_or(|vs| vs.iter().any(|v| v == variant))
    }

    /// True when the run of `variant` holds unknown `u`'s drawn value in its
    /// first key: `u` applies to it, the variant does not set the key
    /// itself, and no later unknown that applies to it sets the key too (a
    /// study's own prior on a key of the paper's, as the robustness
    /// studies' mass variation, wins).
    pub fn holds_drawn(&self, u: usize, variant: &VariantDef) -> bool {
        let key = &self.unknowns[u].keys[0];
        self.applies(u, &variant.id)
            && !owns(variant, key)
            && !(u + 1..self.unknowns.len())
                .any(|w| self.applies(w, &variant.id) && self.unknowns[w].keys.contains(key))
    }

    /// The overrides of the rig of `draw` after `base`: the drawn values
    /// that apply to every variant, and the run seed.
    pub fn rig_overrides(&self, draw: &Draw) -> Vec<(String, String)> {
        let mut ov: Vec<(String, String)> = draw
            .params
            .iter()
            .filter(|(u, _, _)| self.unknowns[*u].variants.is_none())
            .map(|(_, k, v)| (k.clone(), v.clone()))
            .collect();
        ov.push(("sim.seed".into(), draw.seed.to_string()));
        ov
    }

    /// The rig of `draw` as a scenario (module docs), or why it does not
    /// load (the scenario's message without the list of overrides).
    pub fn rig(&self, draw: &Draw) -> Result<Scenario, String> {
        let template = self.template.as_ref().map_err(String::clone)?;
        template.instantiate(&self.rig_overrides(draw)).map_err(|e| short_reason(&e.to_string()))
    }

    /// The feasibility rules on the rig of `draw`; a rig that does not
    /// load (its drawn values fail the scenario's checks) is the error.
    pub fn feasibility(&self, draw: &Draw) -> Result<Vec<Feasibility>, String> {
        self.rig(draw).map(|s| s.feasibility())
    }

    /// The overrides of `variant` in `draw` after `base`: what
    /// [`Self::overrides`] adds to `base`, to instantiate [`Self::template`]
    /// with.
    pub fn drawn_overrides(&self, draw: &Draw, variant: &VariantDef) -> Result<Vec<(String, String)>, String> {
        let mut ov = Vec::new();
        for (u, k, v) in &draw.params {
            if self.applies(*u, &variant.id) {
                ov.push((k.clone(), v.clone()));
            }
        }
        let own = table_overrides(&variant.set);
        if !variant.scale.is_empty() {
            // The value so far: the variant's own `set` of the key if it has
            // one, else the scenario's before the variant's set (which may
            // be invalid until the scale applies: more cycles need the
            // longer duration).
            let template = self.template.as_ref().map_err(String::clone)?;
            let s = template.instantiate(&ov).map_err(|e| e.to_string())?;
            let table: toml::Table = s.resolved_table();
            let mut scaled = Vec::new();
            for (k, f) in &variant.scale {
                let set = variant.set.get(k).and_then(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)));
                let x = set
                    .or_else(|| neuroctl_sim::overrides::get_number(&table, k))
                    .ok_or_else(|| format!("scale: no numeric key `{k}`"))?;
                scaled.push((k.clone(), format!("{:?}", x * f)));
            }
            ov.extend(own);
            ov.extend(scaled);
        } else {
            ov.extend(own);
        }
        ov.push(("sim.seed".into(), draw.seed.to_string()));
        Ok(ov)
    }

    /// The values of the unknowns as the resolved scenario `table` holds
    /// them, in the order of [`Draw::values`] (the first key; an array's
    /// first element; a choice: the index of the value it holds): what a
    /// run really ran with, for the pairing check.
    pub fn read_back(&self, table: &toml::Table) -> Vec<Option<f64>> {
        self.unknowns
            .iter()
            .map(|u| {
                let v = neuroctl_sim::overrides::get_value(table, &u.keys[0])?;
                match &u.choices {
                    Some(c) => c.iter().position(|x| same_text(x, v)).map(|i| i as f64),
                    None => match v {
                        toml::Value::Array(a) => {
                            a.first().and_then(|x| x.as_float().or_else(|| x.as_integer().map(|i| i as f64)))
                        }
                        x => x.as_float().or_else(|| x.as_integer().map(|i| i as f64)),
                    },
                }
            })
            .collect()
    }
}

/// A scenario message without the `with --set …` list that precedes the
/// reason (the draw records its values already): the text after the run
/// seed's override, the last of the list.
pub fn short_reason(message: &str) -> String {
    match message.rfind("sim.seed=").and_then(|i| message[i..].find(": ").map(|j| i + j + 2)) {
        Some(k) => message[k..].to_string(),
        None => message.to_string(),
    }
}

/// A choice's TOML value text against a resolved value (`"printed"` vs the
/// string printed, `true` vs the boolean).
fn same_text(text: &str, v: &toml::Value) -> bool {
    let wrapped = format!("x = {text}");
    wrapped.parse::<toml::Table>().ok().and_then(|t| t.get("x").cloned()).as_ref() == Some(v)
}
