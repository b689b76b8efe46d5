//! The ledger's data files (`claims/*.toml`, compiled in): claims, studies
//! and priors, parsed strictly and checked against the scenarios' keys.

use std::collections::{BTreeMap, BTreeSet};

use serde::{Deserialize, Serialize};

use super::stats::Test;
use neuroctl_sim::sweep::{parse_vary, Dist};

/// The largest calibration pool (candidates per draw asked for): bounds the
/// runs a definitions file can ask for.
pub const MAX_POOL: usize = 16;

/// `(file name, text)` of every definitions file, in load order.
pub const FILES: &[(&str, &str)] = &[
    ("paper-a.toml", include_str!("../../../claims/paper-a.toml")),
    ("priors-a.toml", include_str!("../../../claims/priors-a.toml")),
    ("paper-b.toml", include_str!("../../../claims/paper-b.toml")),
    ("priors-b.toml", include_str!("../../../claims/priors-b.toml")),
];

/// A definitions error: the file and what is wrong.
#[derive(Debug, thiserror::Error)]
#[error("claims/{file}: {message}")]
pub struct DefsError {
    /// The file.
    pub file: String,
    /// What is wrong.
    pub message: String,
}

fn err(file: &str, message: impl Into<String>) -> DefsError {
    DefsError { file: file.into(), message: message.into() }
}

/// `[citation]` of a claims file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Citation {
    /// `a` or `b`.
    pub paper: String,
    /// The paper's full reference (as in docs/references.md).
    pub reference: String,
    /// The docs section that describes it.
    pub docs: String,
    /// The priors file of this paper.
    pub priors: String,
}

/// `[citation]` of a priors file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PriorsCitation {
    /// `a` or `b`.
    pub paper: String,
    /// Where the estimates are documented.
    pub estimates: String,
}

/// One prior (`[[prior]]` or `[[study.prior]]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PriorDef {
    /// A short stable name.
    pub id: String,
    /// The keys one draw is applied to.
    pub keys: Vec<String>,
    /// The distribution (sweep grammar, or `choice:A,B`); none when fixed.
    #[serde(default)]
    pub dist: Option<String>,
    /// The docs/estimates.md row(s).
    #[serde(default)]
    pub estimate: Option<String>,
    /// Where the distribution comes from.
    pub source: String,
    /// Only these scenarios (default: every study of the paper).
    #[serde(default)]
    pub scenarios: Option<Vec<String>>,
    /// Only these variants of a study (default: all).
    #[serde(default)]
    pub variants: Option<Vec<String>>,
    /// The key does not exist yet: why, and when to activate it.
    #[serde(default)]
    pub pending: Option<String>,
    /// Deliberately not varied: why.
    #[serde(default)]
    pub fixed: Option<String>,
    /// Draws outside the open interval `(lo, hi)` are drawn again (a
    /// truncated distribution; set by an identified plant, not by the
    /// claims files).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub truncate: Option<(f64, f64)>,
}

impl PriorDef {
    /// Drawn by the ledger (neither pending nor fixed).
    pub fn active(&self) -> bool {
        self.pending.is_none() && self.fixed.is_none()
    }

    /// True when this prior applies to scenario `name`.
    pub fn applies_to(&self, name: &str) -> bool {
        self.scenarios.as_ref().is_none_or(|s| s.iter().any(|x| x == name))
    }
}

/// A prior's distribution, parsed.
#[derive(Debug, Clone, PartialEq)]
pub enum PriorDist {
    /// A numeric distribution of the sweep grammar.
    Numeric(Dist),
    /// One of these values, equally likely (TOML value texts).
    Choice(Vec<String>),
}

/// Parses a prior's `dist`.
pub fn parse_dist(keys: &[String], dist: &str) -> Result<PriorDist, String> {
    if let Some(rest) = dist.strip_prefix("choice:") {
        let vals: Vec<String> = rest.split(',').map(|s| s.trim().to_string()).collect();
        if vals.is_empty() || vals.iter().any(|v| v.is_empty()) {
            return Err(format!("`{dist}`: choice needs values separated by ','"));
        }
        return Ok(PriorDist::Choice(vals));
    }
    parse_vary(&format!("{}={dist}", keys.join("+"))).map(|v| PriorDist::Numeric(v.dist)).map_err(|e| e.to_string())
}

/// One controller variant of a study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VariantDef {
    /// Its name in the claims' references.
    pub id: String,
    /// The controller.
    pub controller: String,
    /// Overrides applied after the priors.
    #[serde(default)]
    pub set: toml::Table,
    /// Keys multiplied by a factor after the priors and `set`.
    #[serde(default)]
    pub scale: BTreeMap<String, f64>,
    /// What it is.
    #[serde(default)]
    pub note: Option<String>,
}

/// A study: a scenario, fixed overrides, its own priors and its variants.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyDef {
    /// Its name in the claims.
    pub id: String,
    /// A built-in scenario.
    pub scenario: String,
    /// Fixed overrides (before the priors).
    #[serde(default)]
    pub set: toml::Table,
    /// Overrides for `--quick` (after `set`); default: the system's quick overrides.
    #[serde(default)]
    pub quick_set: Option<toml::Table>,
    /// What it is.
    #[serde(default)]
    pub note: Option<String>,
    /// At most this many draws in the prior ledger (of the ledger's N, the
    /// first feasible ones): a costly study judged on fewer draws. Default N.
    #[serde(default)]
    pub draws: Option<usize>,
    /// Priors of this study only (drawn after the paper's).
    #[serde(default, rename = "prior")]
    pub priors: Vec<PriorDef>,
    /// The variants.
    #[serde(rename = "variant")]
    pub variants: Vec<VariantDef>,
}

/// `test = { op, value | lo, hi, meaning }`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TestDef {
    /// `>`, `<` or `between`.
    pub op: String,
    /// The threshold of `>` and `<`.
    #[serde(default)]
    pub value: Option<f64>,
    /// The band of `between`.
    #[serde(default)]
    pub lo: Option<f64>,
    /// The band of `between`.
    #[serde(default)]
    pub hi: Option<f64>,
    /// What passing means, in words.
    pub meaning: String,
}

/// The statistic kinds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    /// Π num / Π den.
    Ratio,
    /// 1 when every reference is defined, else 0.
    Holds,
    /// max over pairs of max(r, 1/r).
    WorstFactor,
    /// Geometric mean of the pair ratios.
    GeomeanRatio,
    /// The largest reference.
    Max,
    /// The one reference's value itself (an absolute entry of a paper's
    /// table); a lost level or a fault is +∞.
    Value,
}

/// One claim (`[[claim]]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClaimDef {
    /// Stable id, e.g. `B2`.
    pub id: String,
    /// The paper's claim, in English.
    pub text: String,
    /// Where the paper says it.
    pub source: String,
    /// The study whose draws it uses.
    pub study: String,
    /// How the statistic is computed.
    pub statistic: Kind,
    /// Numerator references (`VARIANT:OBSERVABLE`).
    #[serde(default)]
    pub num: Vec<String>,
    /// Denominator references.
    #[serde(default)]
    pub den: Vec<String>,
    /// References of `holds` and `max`.
    #[serde(default)]
    pub refs: Vec<String>,
    /// The statistic in words.
    pub describe: String,
    /// The paper's value of the statistic, where it has one.
    #[serde(default)]
    pub paper_value: Option<f64>,
    /// The test.
    pub test: TestDef,
    /// The equivalence band `[lo, hi]` of the statistic: a 90 % interval
    /// inside it is `no-difference` (docs/ledger.md#verdicts).
    #[serde(default)]
    pub equivalence: Option<Vec<f64>>,
    /// Why the band is that wide.
    #[serde(default)]
    pub equivalence_source: Option<String>,
}

impl ClaimDef {
    /// Every reference the claim reads.
    pub fn references(&self) -> impl Iterator<Item = &String> {
        self.num.iter().chain(&self.den).chain(&self.refs)
    }

    /// The equivalence band, checked: `(lo, hi)` with lo ≤ 1 ≤ hi finite.
    pub fn band(&self) -> Result<Option<(f64, f64)>, String> {
        match (&self.equivalence, &self.equivalence_source) {
            (None, None) => Ok(None),
            (Some(b), Some(src)) if !src.trim().is_empty() => match b[..] {
                [lo, hi] if lo.is_finite() && hi.is_finite() && lo < hi => Ok(Some((lo, hi))),
                _ => Err(format!("equivalence {b:?}: needs [lo, hi] with lo < hi, finite")),
            },
            _ => Err("equivalence and equivalence_source go together".into()),
        }
    }

    /// The parsed test.
    pub fn parsed_test(&self) -> Result<Test, String> {
        let t = &self.test;
        let finite = |v: Option<f64>, what: &str| {
            v.filter(|x| x.is_finite()).ok_or_else(|| format!("test `{}` needs a finite `{what}`", t.op))
        };
        match t.op.as_str() {
            ">" => Ok(Test::Greater(finite(t.value, "value")?)),
            "<" => Ok(Test::Less(finite(t.value, "value")?)),
            "between" => {
                let (lo, hi) = (finite(t.lo, "lo")?, finite(t.hi, "hi")?);
                if lo > hi {
                    return Err("test `between` needs lo ≤ hi".into());
                }
                Ok(Test::Between(lo, hi))
            }
            other => Err(format!("unknown test op `{other}` (>, <, between)")),
        }
    }
}

/// A claims file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClaimsFile {
    /// The paper.
    pub citation: Citation,
    /// Its studies.
    #[serde(rename = "study")]
    pub studies: Vec<StudyDef>,
    /// Its claims.
    #[serde(rename = "claim")]
    pub claims: Vec<ClaimDef>,
    /// The calibration of its unknowns on its baseline's evidence.
    #[serde(default)]
    pub calibration: Option<CalibrationDef>,
}

/// `[calibration]`: approximate Bayesian computation (rejection) of the
/// paper's unknowns on what the paper reports for its *baseline*
/// (docs/ledger.md#calibration).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationDef {
    /// Its name.
    pub id: String,
    /// What it conditions on, in words.
    pub text: String,
    /// Where the paper reports it.
    pub source: String,
    /// Candidate draws per study: `pool` × the ledger's draws.
    pub pool: usize,
    /// A value target matches when ours lies within a factor `band` of the paper's.
    pub band: f64,
    /// Why the band is that wide.
    pub band_source: String,
    /// A candidate is accepted when its distance is at most this.
    pub tolerance: f64,
    /// Fewer accepted candidates than this: the calibrated verdicts are `untestable`.
    pub min_accepted: usize,
    /// The studies judged on the accepted candidates (default: every study of the paper).
    #[serde(default)]
    pub studies: Option<Vec<String>>,
    /// The paper's baseline numbers.
    #[serde(rename = "target")]
    pub targets: Vec<TargetDef>,
}

/// One number the paper reports for its baseline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetDef {
    /// `STUDY/VARIANT:OBSERVABLE`.
    #[serde(rename = "ref")]
    pub reference: String,
    /// The paper's value (absent for a `lost` target).
    #[serde(default)]
    pub value: Option<f64>,
    /// The paper reports the level lost (N/A).
    #[serde(default)]
    pub lost: bool,
}

impl TargetDef {
    /// `(study, "VARIANT:OBSERVABLE")`.
    pub fn split(&self) -> Option<(&str, &str)> {
        self.reference.split_once('/')
    }
}

impl CalibrationDef {
    /// True when study `id` is judged on the accepted candidates.
    pub fn judges(&self, id: &str) -> bool {
        self.studies.as_ref().is_none_or(|s| s.iter().any(|x| x == id))
    }
}

/// A priors file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PriorsFile {
    /// The paper.
    pub citation: PriorsCitation,
    /// Its priors.
    #[serde(rename = "prior")]
    pub priors: Vec<PriorDef>,
}

/// One paper's definitions.
#[derive(Debug, Clone, PartialEq)]
pub struct PaperDefs {
    /// `a` or `b`.
    pub paper: String,
    /// Candidates per draw asked for when there is no calibration (none:
    /// 1): an identified plant keeps the calibration's pool for the
    /// feasibility rejection ([`crate::identified`]).
    pub pool: Option<usize>,
    /// The claims file.
    pub claims: ClaimsFile,
    /// The priors file.
    pub priors: PriorsFile,
}

/// All definitions, with a digest of each file's text.
#[derive(Debug, Clone, PartialEq)]
pub struct Definitions {
    /// Paper A then paper B.
    pub papers: Vec<PaperDefs>,
    /// File name → FNV-1a 64 digest of its text (hex).
    pub digests: BTreeMap<String, String>,
}

/// FNV-1a, 64 bits (a stable digest; not cryptographic).
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

fn parse_file<T: serde::de::DeserializeOwned>(name: &str, text: &str) -> Result<T, DefsError> {
    toml::from_str(text).map_err(|e| err(name, e.to_string().lines().collect::<Vec<_>>().join(" ")))
}

fn check_prior(file: &str, p: &PriorDef) -> Result<(), DefsError> {
    // A fixed estimate without a scenario key (the untrained initial
    // network) lists no keys; every other prior names at least one.
    if (p.keys.is_empty() && p.fixed.is_none()) || p.keys.iter().any(|k| k.trim().is_empty()) {
        return Err(err(file, format!("prior `{}`: keys must be non-empty", p.id)));
    }
    match (&p.dist, &p.pending, &p.fixed) {
        (_, Some(_), Some(_)) => {
            return Err(err(file, format!("prior `{}`: pending and fixed exclude each other", p.id)))
        }
        (None, None, None) => return Err(err(file, format!("prior `{}`: needs a dist (or pending/fixed)", p.id))),
        _ => {}
    }
    if let Some(d) = &p.dist {
        parse_dist(&p.keys, d).map_err(|e| err(file, format!("prior `{}`: {e}", p.id)))?;
    }
    Ok(())
}

impl Definitions {
    /// The definitions compiled into the binary.
    pub fn builtin() -> Result<Self, DefsError> {
        Self::from_texts(FILES)
    }

    /// Parses `(file name, text)` pairs: `paper-X.toml` and `priors-X.toml`.
    pub fn from_texts(files: &[(&str, &str)]) -> Result<Self, DefsError> {
        let text =
            |name: &str| files.iter().find(|(n, _)| *n == name).map(|(_, t)| *t).ok_or_else(|| err(name, "missing"));
        let mut papers = Vec::new();
        let mut digests = BTreeMap::new();
        for (name, t) in files {
            digests.insert(name.to_string(), format!("{:016x}", fnv1a64(t.as_bytes())));
        }
        for (name, _) in files.iter().filter(|(n, _)| n.starts_with("paper-")) {
            let claims: ClaimsFile = parse_file(name, text(name)?)?;
            let pname = claims.citation.priors.clone();
            let priors: PriorsFile = parse_file(&pname, text(&pname)?)?;
            if priors.citation.paper != claims.citation.paper {
                return Err(err(&pname, "its paper differs from the claims file's"));
            }
            let d = PaperDefs { paper: claims.citation.paper.clone(), pool: None, claims, priors };
            d.check(name)?;
            papers.push(d);
        }
        let mut ids = BTreeSet::new();
        for p in &papers {
            for c in &p.claims.claims {
                if !ids.insert(c.id.clone()) {
                    return Err(err("", format!("claim id `{}` is used twice", c.id)));
                }
            }
        }
        Ok(Self { papers, digests })
    }

    /// Only the claims `ids` and the studies they use (`--claims`).
    pub fn restrict(&self, ids: &[String]) -> Result<Self, DefsError> {
        let mut out = self.clone();
        for id in ids {
            if !self.papers.iter().any(|p| p.claims.claims.iter().any(|c| c.id == *id)) {
                return Err(err("", format!("--claims: no claim `{id}`")));
            }
        }
        for p in &mut out.papers {
            p.claims.claims.retain(|c| ids.contains(&c.id));
            let mut used: BTreeSet<String> = p.claims.claims.iter().map(|c| c.study.clone()).collect();
            // A calibrated study needs the calibration's target studies.
            if let Some(cal) = &p.claims.calibration {
                if used.iter().any(|s| cal.judges(s)) {
                    used.extend(cal.targets.iter().filter_map(|t| t.split()).map(|(s, _)| s.to_string()));
                }
            }
            p.claims.studies.retain(|s| used.contains(&s.id));
            if let Some(cal) = &mut p.claims.calibration {
                if let Some(st) = &mut cal.studies {
                    st.retain(|s| used.contains(s));
                }
            }
        }
        Ok(out)
    }

    /// The papers selected by `paper` (`a`, `b` or `all`).
    pub fn select(&self, paper: &str) -> Vec<&PaperDefs> {
        self.papers.iter().filter(|p| paper == "all" || p.paper == paper).collect()
    }

    /// Checks every key the definitions name against the scenario each
    /// applies to (as `neuroctl show` resolves it, with the study's `set`):
    /// priors, variant `set` and `scale` keys. Pending priors are skipped:
    /// their keys are listed in the returned notes when they now exist.
    pub fn check_keys(&self) -> Result<Vec<String>, DefsError> {
        let mut notes = Vec::new();
        for p in &self.papers {
            let file = format!("paper-{}.toml", p.paper);
            for s in &p.claims.studies {
                let base = super::plan::table_overrides(&s.set);
                let scen = neuroctl_systems::load(&s.scenario, &base)
                    .map_err(|e| err(&file, format!("study `{}`: {e}", s.id)))?;
                let table: toml::Table = scen.resolved_table();
                let has = |k: &str| key_exists(&table, k);
                // A pending key that now exists as a scalar can be drawn.
                let scalar =
                    |k: &str| neuroctl_sim::overrides::get_number(&table, k).is_some() || key_is_text(&table, k);
                let priors = p.priors.priors.iter().filter(|q| q.applies_to(&s.scenario)).chain(&s.priors);
                for q in priors {
                    for k in &q.keys {
                        match (&q.pending, has(k)) {
                            (Some(_), true) if scalar(k) => notes.push(format!(
                                "pending prior `{}`: key `{k}` now exists in `{}`; activate it in claims/priors-{}.toml",
                                q.id, s.scenario, p.paper
                            )),
                            (Some(_), _) => {}
                            (None, false) => {
                                return Err(err(
                                    &file,
                                    format!(
                                        "study `{}`: prior `{}` names `{k}`, not a key of `{}` (`neuroctl show {}`)",
                                        s.id, q.id, s.scenario, s.scenario
                                    ),
                                ))
                            }
                            (None, true) => {}
                        }
                    }
                    if q.active() {
                        if let Ok(PriorDist::Numeric(_)) = parse_dist(&q.keys, q.dist.as_deref().unwrap_or("")) {
                            for k in &q.keys {
                                // A number, or (for a factor) an array of numbers.
                                let array = neuroctl_sim::overrides::get_value(&table, k)
                                    .and_then(|v| v.as_array())
                                    .is_some_and(|a| !a.is_empty() && a.iter().all(|x| x.is_float() || x.is_integer()));
                                if neuroctl_sim::overrides::get_number(&table, k).is_none() && !array {
                                    return Err(err(&file, format!("prior `{}`: `{k}` is not numeric", q.id)));
                                }
                            }
                        }
                    }
                }
                for v in &s.variants {
                    for k in v.set.keys().chain(v.scale.keys()) {
                        let top = k.split('[').next().unwrap_or(k);
                        if !has(k) && !has(top) {
                            return Err(err(
                                &file,
                                format!("study `{}` variant `{}`: `{k}` is not a key of `{}`", s.id, v.id, s.scenario),
                            ));
                        }
                    }
                }
            }
        }
        notes.sort();
        notes.dedup();
        Ok(notes)
    }
}

/// True when the dotted `key` holds a string or a boolean.
fn key_is_text(table: &toml::Table, key: &str) -> bool {
    let mut cur: Option<&toml::Value> = None;
    for (i, part) in key.split('.').enumerate() {
        cur = if i == 0 { table.get(part) } else { cur.and_then(|v| v.as_table()).and_then(|t| t.get(part)) };
    }
    matches!(cur, Some(toml::Value::String(_)) | Some(toml::Value::Boolean(_)))
}

/// True when the dotted `key` (with array indices) exists in `table`.
pub fn key_exists(table: &toml::Table, key: &str) -> bool {
    let mut cur = toml::Value::Table(table.clone());
    for part in key.split('.') {
        let (name, idx) = match part.split_once('[') {
            Some((n, rest)) => (n, rest.strip_suffix(']').and_then(|i| i.parse::<usize>().ok())),
            None => (part, None),
        };
        let Some(next) = cur.as_table().and_then(|t| t.get(name)).cloned() else { return false };
        cur = match idx {
            Some(i) => match next.as_array().and_then(|a| a.get(i)) {
                Some(v) => v.clone(),
                None => return false,
            },
            None => next,
        };
    }
    true
}

impl PaperDefs {
    fn check(&self, file: &str) -> Result<(), DefsError> {
        let c = &self.claims;
        if c.citation.reference.trim().is_empty() {
            return Err(err(file, "the citation needs the paper's full reference"));
        }
        let pfile = c.citation.priors.as_str();
        let mut ids = BTreeSet::new();
        for p in &self.priors.priors {
            if !ids.insert(p.id.clone()) {
                return Err(err(pfile, format!("prior id `{}` is used twice", p.id)));
            }
            check_prior(pfile, p)?;
            if p.variants.is_some() {
                return Err(err(pfile, format!("prior `{}`: `variants` belongs in a study's own prior", p.id)));
            }
        }
        let mut studies = BTreeMap::new();
        for s in &c.studies {
            if neuroctl_systems::REGISTRY.builtin(&s.scenario).is_none() {
                return Err(err(file, format!("study `{}`: `{}` is not a built-in scenario", s.id, s.scenario)));
            }
            if s.variants.is_empty() {
                return Err(err(file, format!("study `{}` has no variant", s.id)));
            }
            let vids: BTreeSet<&str> = s.variants.iter().map(|v| v.id.as_str()).collect();
            if vids.len() != s.variants.len() {
                return Err(err(file, format!("study `{}`: a variant id is used twice", s.id)));
            }
            for q in &s.priors {
                check_prior(file, q)?;
                for v in q.variants.iter().flatten() {
                    if !vids.contains(v.as_str()) {
                        return Err(err(file, format!("study `{}` prior `{}`: no variant `{v}`", s.id, q.id)));
                    }
                }
            }
            for v in &s.variants {
                if let Some(f) = v.scale.values().find(|f| !f.is_finite()) {
                    return Err(err(file, format!("variant `{}`: scale {f} is not finite", v.id)));
                }
            }
            if studies.insert(s.id.as_str(), vids).is_some() {
                return Err(err(file, format!("study id `{}` is used twice", s.id)));
            }
        }
        for cl in &c.claims {
            let bad = |m: String| err(file, format!("claim `{}`: {m}", cl.id));
            let vids = studies.get(cl.study.as_str()).ok_or_else(|| bad(format!("no study `{}`", cl.study)))?;
            cl.parsed_test().map_err(bad)?;
            for r in cl.references() {
                let (v, m) = r.split_once(':').ok_or_else(|| bad(format!("`{r}` is not VARIANT:OBSERVABLE")))?;
                if !vids.contains(v) || m.is_empty() {
                    return Err(bad(format!("`{r}`: no variant `{v}` in study `{}`", cl.study)));
                }
            }
            let pairs = matches!(cl.statistic, Kind::WorstFactor | Kind::GeomeanRatio);
            match cl.statistic {
                Kind::Ratio | Kind::WorstFactor | Kind::GeomeanRatio if cl.num.is_empty() || cl.den.is_empty() => {
                    return Err(bad("needs num and den".into()))
                }
                Kind::Holds | Kind::Max | Kind::Value if cl.refs.is_empty() => return Err(bad("needs refs".into())),
                _ => {}
            }
            if pairs && cl.num.len() != cl.den.len() {
                return Err(bad("num and den must pair up".into()));
            }
            if cl.statistic == Kind::Value && cl.refs.len() != 1 {
                return Err(bad("a `value` statistic reads exactly one reference".into()));
            }
            cl.band().map_err(bad)?;
        }
        if let Some(cal) = &c.calibration {
            let bad = |m: String| err(file, format!("calibration `{}`: {m}", cal.id));
            if cal.pool == 0 || cal.pool > MAX_POOL {
                return Err(bad(format!("pool must be 1 … {MAX_POOL}")));
            }
            if !(cal.band.is_finite() && cal.band > 1.0) {
                return Err(bad("band must be a factor > 1".into()));
            }
            if !(cal.tolerance.is_finite() && cal.tolerance > 0.0) || cal.min_accepted == 0 {
                return Err(bad("tolerance must be > 0 and min_accepted ≥ 1".into()));
            }
            if cal.targets.is_empty() {
                return Err(bad("needs at least one target".into()));
            }
            for s in cal.studies.iter().flatten() {
                if !studies.contains_key(s.as_str()) {
                    return Err(bad(format!("no study `{s}`")));
                }
            }
            for t in &cal.targets {
                let (st, r) =
                    t.split().ok_or_else(|| bad(format!("`{}` is not STUDY/VARIANT:OBSERVABLE", t.reference)))?;
                let vids = studies.get(st).ok_or_else(|| bad(format!("`{}`: no study `{st}`", t.reference)))?;
                match r.split_once(':') {
                    Some((v, m)) if vids.contains(v) && !m.is_empty() => {}
                    _ => return Err(bad(format!("`{}`: no such variant in study `{st}`", t.reference))),
                }
                match (t.value, t.lost) {
                    (Some(v), false) if v.is_finite() && v > 0.0 => {}
                    (None, true) => {}
                    _ => return Err(bad(format!("`{}`: give a positive value or lost = true", t.reference))),
                }
            }
        }
        Ok(())
    }
}
