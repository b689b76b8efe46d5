//! Monte Carlo and grid studies over a scenario's parameters (`neuroctl
//! sweep`). Any key `neuroctl show` prints can be varied:
//!
//! ```text
//! --vary KEY=uniform:LO:HI     uniform in [LO, HI]
//! --vary KEY=normal:MEAN:SD    Gaussian
//! --vary KEY=scale:LO:HI       the nominal value times a factor uniform in [LO, HI]
//! --vary KEY=loguniform:LO:HI  log-uniform in [LO, HI] (0 < LO ≤ HI)
//! --vary KEY=logscale:LO:HI    the nominal value times a log-uniform factor in [LO, HI]
//! --vary KEY=list:A,B,C        one of the values (random mode) / a grid axis (--grid)
//! --vary K1+K2=scale:0.5:3     one draw applied to several keys (e.g. both axes' J)
//! ```
//!
//! An integer key (`sensor.adc_bits`) takes `list:` of integers, or
//! `uniform:LO:HI`, which draws each integer of ⌈LO⌉ … ⌊HI⌋ with equal
//! probability; the other distributions are rejected for it. A key is
//! varied by one `--vary` only, never also `--set`, and `sim.seed` is never
//! varied (`--seed` seeds the sweep, and each sample's run seed derives
//! from it). A sweep plans at most [`MAX_SWEEP_SAMPLES`] samples.
//!
//! Sample i draws its parameters from a generator seeded by (sweep seed, i)
//! and runs with `sim.seed` derived the same way, so a sweep is reproducible
//! and its results do not depend on the order or the thread that ran them.
//! `--shard I/N` runs only the I-th of N contiguous slices of the indices;
//! shards merge into exactly the unsharded result.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::rng::Rng;
use crate::{Registry, ScenarioTemplate};

/// A parameter distribution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Dist {
    /// Uniform in [lo, hi].
    Uniform(f64, f64),
    /// Gaussian (mean, sd).
    Normal(f64, f64),
    /// Nominal × uniform factor in [lo, hi].
    Scale(f64, f64),
    /// Log-uniform in [lo, hi] (ln x uniform; 0 < lo ≤ hi).
    LogUniform(f64, f64),
    /// Nominal × log-uniform factor in [lo, hi] (0 < lo ≤ hi).
    LogScale(f64, f64),
    /// One of these values.
    List(Vec<f64>),
}

/// One `--vary`: the keys it sets (one draw for all) and the distribution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Vary {
    /// The dotted keys.
    pub keys: Vec<String>,
    /// The distribution.
    pub dist: Dist,
}

/// A sweep error: bad `--vary`, `--shard`, or an unusable scenario.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// A bad `--vary KEY=DIST`.
    #[error("--vary {}: {}", crate::error::escape(arg), crate::error::escape(reason))]
    Vary {
        /// The argument.
        arg: String,
        /// Why.
        reason: String,
    },
    /// Other bad arguments.
    #[error("{}", crate::error::escape(.0))]
    Args(String),
    /// The scenario did not load.
    #[error(transparent)]
    Scenario(#[from] crate::ScenarioError),
}

fn nums(arg: &str, s: &str, n: usize) -> Result<Vec<f64>, SweepError> {
    let v: Vec<f64> = s.split(':').map(|x| x.trim().parse::<f64>()).collect::<Result<_, _>>().map_err(|_| {
        SweepError::Vary { arg: arg.into(), reason: format!("`{s}` is not {n} numbers separated by ':'") }
    })?;
    if v.len() != n || v.iter().any(|x| !x.is_finite()) {
        return Err(SweepError::Vary {
            arg: arg.into(),
            reason: format!("`{s}` must be {n} finite numbers separated by ':'"),
        });
    }
    Ok(v)
}

/// Parses `KEY=DIST` (keys are checked against the scenario later).
pub fn parse_vary(arg: &str) -> Result<Vary, SweepError> {
    let bad = |reason: &str| SweepError::Vary { arg: arg.into(), reason: reason.into() };
    let (keys, dist) = arg.split_once('=').ok_or_else(|| bad("expected KEY=DIST, e.g. plant.mass_kg=scale:0.8:1.2"))?;
    let keys: Vec<String> = keys.split('+').map(|k| k.trim().to_string()).collect();
    if keys.iter().any(|k| k.is_empty()) {
        return Err(bad("empty key"));
    }
    for (i, k) in keys.iter().enumerate() {
        crate::overrides::split(&format!("{k}=0")).map_err(|_| bad(&format!("`{k}` is not a key name")))?;
        if k == "sim.seed" {
            return Err(bad(
                "sim.seed cannot be varied: --seed seeds the sweep, and each sample's run seed is derived from it",
            ));
        }
        if keys[..i].contains(k) {
            return Err(bad(&format!("`{k}` is given twice")));
        }
    }
    let (kind, rest) = dist.split_once(':').ok_or_else(|| {
        bad("expected uniform:LO:HI, normal:MEAN:SD, scale:LO:HI, loguniform:LO:HI, logscale:LO:HI or list:A,B,C")
    })?;
    let dist = match kind {
        "loguniform" | "logscale" => {
            let v = nums(arg, rest, 2)?;
            if v[0] <= 0.0 || v[0] > v[1] {
                return Err(bad("a log distribution needs 0 < LO ≤ HI"));
            }
            if kind == "loguniform" {
                Dist::LogUniform(v[0], v[1])
            } else {
                Dist::LogScale(v[0], v[1])
            }
        }
        "uniform" | "scale" => {
            let v = nums(arg, rest, 2)?;
            if v[0] > v[1] {
                return Err(bad("LO must not exceed HI"));
            }
            if kind == "uniform" {
                Dist::Uniform(v[0], v[1])
            } else {
                Dist::Scale(v[0], v[1])
            }
        }
        "normal" => {
            let v = nums(arg, rest, 2)?;
            if v[1] < 0.0 {
                return Err(bad("SD must be ≥ 0"));
            }
            Dist::Normal(v[0], v[1])
        }
        "list" => {
            if rest.split(',').count() > MAX_SWEEP_SAMPLES {
                return Err(bad(&format!("a list has at most {MAX_SWEEP_SAMPLES} values")));
            }
            let v: Result<Vec<f64>, _> = rest.split(',').map(|x| x.trim().parse::<f64>()).collect();
            let v = v.map_err(|_| bad("list values must be numbers separated by ','"))?;
            if v.is_empty() || v.iter().any(|x| !x.is_finite()) {
                return Err(bad("list values must be finite numbers"));
            }
            Dist::List(v)
        }
        other => {
            return Err(bad(&format!(
                "unknown distribution `{other}` (uniform, normal, scale, loguniform, logscale, list)"
            )))
        }
    };
    Ok(Vary { keys, dist })
}

/// The most samples one sweep plans (random or grid): every sample's
/// result is kept in memory (about 1 KiB each) and written to sweep.json.
pub const MAX_SWEEP_SAMPLES: usize = 100_000;

/// The most shards a sweep (or the claims ledger) is cut into.
pub const MAX_SHARDS: usize = 10_000;

/// Parses `--shard I/N` (0 ≤ I < N ≤ [`MAX_SHARDS`]).
pub fn parse_shard(s: &str) -> Result<(usize, usize), SweepError> {
    let bad = || SweepError::Args(format!("--shard {s}: expected I/N with 0 ≤ I < N ≤ {MAX_SHARDS}, e.g. 0/4"));
    let (i, n) = s.split_once('/').ok_or_else(bad)?;
    let (i, n): (usize, usize) = (i.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
    if n == 0 || i >= n || n > MAX_SHARDS {
        return Err(bad());
    }
    Ok((i, n))
}

/// Everything that defines a sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepSpec {
    /// Built-in name or file path.
    pub scenario: String,
    /// The controller.
    pub controller: String,
    /// Fixed overrides applied to every sample.
    pub set: Vec<(String, String)>,
    /// The varied parameters.
    pub vary: Vec<Vary>,
    /// Random samples (ignored with `grid`).
    pub samples: usize,
    /// Cartesian grid of `list:` values.
    pub grid: bool,
    /// The sweep seed.
    pub seed: u64,
}

/// The first line of a sweep's `samples.jsonl` (the samples follow, one a
/// line, as they finish): which sweep and slice they belong to, so that a
/// resumed sweep never mixes the samples of two.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SamplesHeader {
    /// The sweep.
    pub spec: SweepSpec,
    /// `"I/N"` for a shard.
    pub shard: Option<String>,
}

/// One planned sample: its index and its parameter values.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedSample {
    /// Index in the whole sweep.
    pub index: usize,
    /// `(key, value)` for every varied key.
    pub params: Vec<(String, f64)>,
}

/// A varied key's nominal value and whether the key is an integer.
#[derive(Debug, Clone, Copy)]
struct Nominal {
    value: f64,
    integer: bool,
}

/// The nominal values of the varied keys (with the `--set`s applied: a
/// `scale:` multiplies the set value), checking that each exists, is
/// numeric and (unless `repeats`) is varied once.
fn nominals(
    spec: &SweepSpec,
    registry: &'static Registry,
    repeats: bool,
) -> Result<BTreeMap<String, Nominal>, SweepError> {
    let base = registry.load(&spec.scenario, &spec.set)?;
    if base.system().controller(&spec.controller).is_none() {
        return Err(SweepError::Args(format!(
            "unknown controller `{}` for `{}`; available: {}",
            spec.controller,
            spec.scenario,
            base.controllers().iter().map(|c| c.name).collect::<Vec<_>>().join(", ")
        )));
    }
    let table: toml::Table = base.resolved_table();
    let mut out = BTreeMap::new();
    for v in &spec.vary {
        for k in &v.keys {
            let bad = |reason: String| SweepError::Vary { arg: k.clone(), reason };
            if k == "sim.seed" {
                return Err(bad(
                    "sim.seed cannot be varied: --seed seeds the sweep, and each sample's run seed is derived from it"
                        .into(),
                ));
            }
            let n = crate::overrides::get_number(&table, k).ok_or_else(|| {
                bad("no such numeric key in the resolved scenario (`neuroctl show` lists them)".into())
            })?;
            let integer = crate::overrides::get_value(&table, k).is_some_and(|v| v.is_integer());
            if out.insert(k.clone(), Nominal { value: n, integer }).is_some() && !repeats {
                return Err(bad("is varied by more than one --vary (give each key once)".into()));
            }
        }
        let ints = v.keys.iter().filter(|k| out[*k].integer).count();
        if ints > 0 && ints < v.keys.len() {
            return Err(SweepError::Vary {
                arg: v.keys.join("+"),
                reason: "mixes integer and real keys in one draw".into(),
            });
        }
        if ints > 0 {
            let arg = v.keys.join("+");
            let bad = |reason: String| SweepError::Vary { arg: arg.clone(), reason };
            match &v.dist {
                Dist::List(vals) => {
                    if let Some(x) = vals.iter().find(|x| x.fract() != 0.0 || x.abs() >= 2f64.powi(53)) {
                        return Err(bad(format!("an integer key takes integers; {} is not one", crate::error::num(*x))));
                    }
                }
                Dist::Uniform(lo, hi) => {
                    if lo.ceil() > hi.floor() {
                        return Err(bad(format!(
                            "uniform:{}:{} holds no integer for an integer key",
                            crate::error::num(*lo),
                            crate::error::num(*hi)
                        )));
                    }
                }
                _ => {
                    return Err(bad(
                        "an integer key takes list:A,B,C of integers or uniform:LO:HI (each integer of ⌈LO⌉ … ⌊HI⌋ equally likely)"
                            .into(),
                    ))
                }
            }
        }
    }
    Ok(out)
}

impl Dist {
    /// One draw (for `Scale` and `LogScale`, the factor).
    pub fn draw(&self, rng: &mut Rng) -> f64 {
        match self {
            Dist::Uniform(lo, hi) | Dist::Scale(lo, hi) => lo + (hi - lo) * rng.uniform(),
            Dist::Normal(m, sd) => m + sd * rng.normal(),
            Dist::LogUniform(lo, hi) | Dist::LogScale(lo, hi) => {
                libm::exp(libm::log(*lo) + (libm::log(*hi) - libm::log(*lo)) * rng.uniform())
            }
            Dist::List(v) => v[((rng.uniform() * v.len() as f64) as usize).min(v.len() - 1)],
        }
    }

    /// One draw for an integer key: `Uniform(lo, hi)` gives each integer of
    /// ⌈lo⌉ … ⌊hi⌋ with equal probability, from one uniform variate (as
    /// [`Self::draw`] uses); `List` one of its values.
    pub fn draw_integer(&self, rng: &mut Rng) -> f64 {
        match self {
            Dist::Uniform(lo, hi) => {
                let (lo, hi) = (lo.ceil(), hi.floor());
                (lo + (rng.uniform() * (hi - lo + 1.0)).floor()).min(hi)
            }
            d => d.draw(rng),
        }
    }

    /// True when a draw is a factor on the key's nominal value.
    pub fn is_factor(&self) -> bool {
        matches!(self, Dist::Scale(..) | Dist::LogScale(..))
    }
}

/// Plans every sample of the sweep (all indices; sharding selects later),
/// its scenario looked up in `registry`. A key varied by two `--vary` is an
/// error.
pub fn plan(spec: &SweepSpec, registry: &'static Registry) -> Result<Vec<PlannedSample>, SweepError> {
    plan_with(spec, registry, false)
}

/// [`plan`] allowing a key in several `Vary`s (each draw is listed; the
/// caller decides which applies): the claims ledger, whose study priors
/// refine the paper's priors for some of its variants.
pub fn plan_with_repeats(spec: &SweepSpec, registry: &'static Registry) -> Result<Vec<PlannedSample>, SweepError> {
    plan_with(spec, registry, true)
}

fn plan_with(spec: &SweepSpec, registry: &'static Registry, repeats: bool) -> Result<Vec<PlannedSample>, SweepError> {
    if spec.vary.is_empty() {
        return Err(SweepError::Args("give at least one --vary KEY=DIST".into()));
    }
    let nominal = nominals(spec, registry, repeats)?;
    let value = |v: &Vary, key: &str, x: f64| if v.dist.is_factor() { nominal[key].value * x } else { x };
    let integer = |v: &Vary| v.keys.first().is_some_and(|k| nominal[k].integer);
    let too_many = |n: String| {
        SweepError::Args(format!(
            "{n} samples; a sweep plans at most {MAX_SWEEP_SAMPLES} (split the study into several sweeps)"
        ))
    };
    if spec.grid {
        let mut axes = Vec::new();
        for v in &spec.vary {
            match &v.dist {
                Dist::List(vals) => axes.push(vals.clone()),
                _ => {
                    return Err(SweepError::Vary {
                        arg: v.keys.join("+"),
                        reason: "--grid needs list:A,B,C for every varied key".into(),
                    })
                }
            }
        }
        let total = axes.iter().try_fold(1usize, |acc, a| acc.checked_mul(a.len()).filter(|&t| t <= MAX_SWEEP_SAMPLES));
        let total = total.ok_or_else(|| {
            let sizes: Vec<String> = axes.iter().map(|a| a.len().to_string()).collect();
            let product: f64 = axes.iter().map(|a| a.len() as f64).product();
            too_many(format!("--grid of {} = {}", sizes.join(" × "), crate::error::num(product)))
        })?;
        return Ok((0..total)
            .map(|index| {
                let mut rem = index;
                let mut params = Vec::new();
                // The last --vary varies fastest.
                let mut picks = vec![0; axes.len()];
                for (a, vals) in axes.iter().enumerate().rev() {
                    picks[a] = rem % vals.len();
                    rem /= vals.len();
                }
                for (v, (vals, &p)) in spec.vary.iter().zip(axes.iter().zip(&picks)) {
                    for k in &v.keys {
                        params.push((k.clone(), value(v, k, vals[p])));
                    }
                }
                PlannedSample { index, params }
            })
            .collect());
    }
    if spec.samples == 0 {
        return Err(SweepError::Args("--samples must be at least 1".into()));
    }
    if spec.samples > MAX_SWEEP_SAMPLES {
        return Err(SweepError::Args(format!(
            "--samples {}: a sweep plans at most {MAX_SWEEP_SAMPLES} samples (split the study into several sweeps)",
            spec.samples
        )));
    }
    Ok((0..spec.samples)
        .map(|index| {
            let mut rng = Rng::for_stream(spec.seed, index as u64);
            let mut params = Vec::new();
            for v in &spec.vary {
                let x = if integer(v) { v.dist.draw_integer(&mut rng) } else { v.dist.draw(&mut rng) };
                for k in &v.keys {
                    params.push((k.clone(), value(v, k, x)));
                }
            }
            PlannedSample { index, params }
        })
        .collect())
}

/// The indices of shard `i` of `n`: a contiguous slice.
pub fn shard_range(total: usize, (i, n): (usize, usize)) -> std::ops::Range<usize> {
    (i * total / n)..((i + 1) * total / n)
}

/// True when a finished sample's varied values are exactly those its plan
/// drew (a resumed sweep's kept samples and a merge's shards are checked
/// so: an edited value is refused, not carried into the result).
pub fn matches_plan(r: &SampleResult, p: &PlannedSample) -> bool {
    r.index == p.index && r.params.len() == p.params.len() && p.params.iter().all(|(k, v)| r.params.get(k) == Some(v))
}

/// One sample's outcome.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SampleResult {
    /// Index in the sweep.
    pub index: usize,
    /// The varied values.
    pub params: BTreeMap<String, f64>,
    /// "ok", "fault", or "invalid" (the drawn values failed validation).
    pub status: String,
    /// The fault or validation message.
    pub reason: Option<String>,
    /// The run's metrics (`null` when invalid).
    pub metrics: serde_json::Value,
}

/// The seed of sample `index`'s run (63 bits, so it is a TOML integer).
pub fn sample_seed(seed: u64, index: usize) -> u64 {
    Rng::for_stream(seed ^ 0x5EED_5EED_5EED_5EED, index as u64).next_u64() >> 1
}

/// The overrides one planned sample adds to the sweep's [`template`] (its
/// fixed `--set`s): the drawn values, then `sim.seed` (from the sweep seed
/// and the index).
pub fn drawn_overrides(spec: &SweepSpec, p: &PlannedSample) -> Vec<(String, String)> {
    let mut ov: Vec<(String, String)> = p.params.iter().map(|(k, v)| (k.clone(), override_value(*v))).collect();
    ov.push(("sim.seed".into(), sample_seed(spec.seed, p.index).to_string()));
    ov
}

/// The sweep's scenario, read and parsed once with the fixed `--set`s, for
/// [`run_sample`]. An error (as text) makes every sample invalid with the
/// message loading it would give.
pub fn template(spec: &SweepSpec, registry: &'static Registry) -> Result<ScenarioTemplate, String> {
    registry.template(&spec.scenario, &spec.set).map_err(|e| e.to_string())
}

/// A drawn value as a `--set` value: an integral value as a TOML integer
/// (so that an integer key takes it; a real key reads the same number),
/// anything else in Rust's round-trip form.
pub fn override_value(v: f64) -> String {
    if v.fract() == 0.0 && v.abs() < 2f64.powi(53) && !(v == 0.0 && v.is_sign_negative()) {
        format!("{}", v as i64)
    } else {
        format!("{v:?}")
    }
}

/// Runs one planned sample: its scenario is the sweep's [`template`]
/// instantiated with the sample's [`drawn_overrides`] (the scenario, or the
/// message, of loading it with the fixed `--set`s followed by those).
pub fn run_sample(spec: &SweepSpec, template: &Result<ScenarioTemplate, String>, p: &PlannedSample) -> SampleResult {
    let params: BTreeMap<String, f64> = p.params.iter().cloned().collect();
    let invalid = |reason: String| SampleResult {
        index: p.index,
        params: params.clone(),
        status: "invalid".into(),
        reason: Some(reason),
        metrics: serde_json::Value::Null,
    };
    let template = match template {
        Ok(t) => t,
        Err(e) => return invalid(e.clone()),
    };
    let scenario = match template.instantiate(&drawn_overrides(spec, p)) {
        Ok(s) => s,
        Err(e) => return invalid(e.to_string()),
    };
    match crate::run(&scenario, Some(&spec.controller)) {
        Ok((r, _)) => {
            SampleResult { index: p.index, params, status: r.status.into(), reason: r.fault, metrics: r.metrics }
        }
        Err(e) => invalid(e.to_string()),
    }
}

/// The fields of a result's metrics that are not summarized: text
/// (`status`, `reason`, `failure`, `rate_set`), objects (`mechanism`) and
/// the run's settings (`samples`, `periods`, `freq_hz`). A text or object
/// field is `null` when it has nothing to say (`failure` of a held sine,
/// `mechanism` of fixed gains), which the JSON cannot tell from a missing
/// number: they are named here.
pub const NOT_METRICS: &[&str] =
    &["samples", "periods", "freq_hz", "reason", "status", "rate_set", "failure", "mechanism"];

/// The numeric metrics of one result, flattened: `levels` become
/// `ss_max_sq_err_mm2@Nmm`; `None` where the metric is absent. Only numbers
/// and `null`s: text, objects and [`NOT_METRICS`] are left out.
pub fn flatten(metrics: &serde_json::Value) -> Vec<(String, Option<f64>)> {
    let mut out = Vec::new();
    let Some(obj) = metrics.as_object() else { return out };
    for (k, v) in obj {
        if k == "levels" {
            for l in v.as_array().into_iter().flatten() {
                let gap = l["gap_mm"].as_f64().unwrap_or(f64::NAN);
                out.push((format!("ss_max_sq_err_mm2@{gap}mm"), l["ss_max_sq_err_mm2"].as_f64()));
            }
        } else if NOT_METRICS.contains(&k.as_str()) {
            continue;
        } else if v.is_number() || v.is_null() {
            out.push((k.clone(), v.as_f64()));
        }
    }
    out
}

/// The keys of `metrics` that hold something other than a number or
/// `null` (text, an object, an array, a boolean): never a metric, even
/// where another sample has `null` there.
fn non_numeric_keys(metrics: &serde_json::Value) -> impl Iterator<Item = &String> {
    metrics.as_object().into_iter().flatten().filter(|(_, v)| !(v.is_number() || v.is_null())).map(|(k, _)| k)
}

/// What a sample lost, as `sweep.csv`'s `failure` column gives it: empty
/// when it held everything; `fault` or `invalid` for such a run (the
/// reason is in sweep.json); the sine's failure key (`limit-cycle`, …); for
/// positioning the failed levels as `KEY@Nmm`, space-separated
/// (`limit-cycle@3mm magnet@2mm`). Non-empty exactly when [`failed`].
pub fn failure_text(s: &SampleResult) -> String {
    if s.status != "ok" {
        return s.status.clone();
    }
    let m = &s.metrics;
    let key = |v: &serde_json::Value| v["failure"].as_str().unwrap_or("failed").to_string();
    if let Some(levels) = m.get("levels").and_then(|l| l.as_array()) {
        let lost: Vec<String> = levels
            .iter()
            .filter(|l| l["status"] != "ok")
            .map(|l| format!("{}@{}mm", key(l), l["gap_mm"].as_f64().unwrap_or(f64::NAN)))
            .collect();
        return lost.join(" ");
    }
    if m.get("status").and_then(|v| v.as_str()).is_some_and(|v| v != "ok") {
        return key(m);
    }
    String::new()
}

/// True when the sample faulted, was invalid, or failed a level or a sine.
pub fn failed(s: &SampleResult) -> bool {
    if s.status != "ok" {
        return true;
    }
    let m = &s.metrics;
    m.get("status").and_then(|v| v.as_str()).is_some_and(|v| v != "ok")
        || m.get("levels").and_then(|l| l.as_array()).is_some_and(|l| l.iter().any(|x| x["status"] != "ok"))
}

/// Summary statistics of one metric.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Stats {
    /// Samples with a value.
    pub count: usize,
    /// Smallest.
    pub min: f64,
    /// Median (mean of the two middle values for an even count).
    pub median: f64,
    /// 95th percentile, linear interpolation between order statistics.
    pub p95: f64,
    /// Largest.
    pub max: f64,
}

/// Quantile q ∈ [0, 1] of sorted values, linear interpolation (the
/// "linear" method of numpy and R type 7).
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    let h = (sorted.len() - 1) as f64 * q;
    let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

/// [`Stats`] of the values; `None` when there are none.
pub fn stats(values: &[f64]) -> Option<Stats> {
    if values.is_empty() {
        return None;
    }
    let mut v = values.to_vec();
    v.sort_by(|a, b| a.total_cmp(b));
    Some(Stats { count: v.len(), min: v[0], median: quantile(&v, 0.5), p95: quantile(&v, 0.95), max: v[v.len() - 1] })
}

/// The sweep summary: per metric statistics, and the fractions of samples
/// that faulted (or were invalid) and that failed (any failure).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Per metric, in name order.
    pub metrics: BTreeMap<String, Option<Stats>>,
    /// Fraction of samples whose run faulted or whose values were invalid.
    pub fault_fraction: f64,
    /// Fraction that faulted or failed a level (or the sine).
    pub failed_fraction: f64,
    /// Number of samples.
    pub samples: usize,
}

/// The summary of `samples`.
pub fn summarize(samples: &[SampleResult]) -> Summary {
    let mut values: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    for s in samples {
        for (k, v) in flatten(&s.metrics) {
            let e = values.entry(k).or_default();
            if let Some(v) = v {
                e.push(v);
            }
        }
    }
    for s in samples {
        for k in non_numeric_keys(&s.metrics) {
            values.remove(k);
        }
    }
    let n = samples.len().max(1) as f64;
    Summary {
        metrics: values.into_iter().map(|(k, v)| (k, stats(&v))).collect(),
        fault_fraction: samples.iter().filter(|s| s.status != "ok").count() as f64 / n,
        failed_fraction: samples.iter().filter(|s| failed(s)).count() as f64 / n,
        samples: samples.len(),
    }
}

/// The `sweep.json` document.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepOutput {
    /// The scenario.
    pub scenario: String,
    /// The controller.
    pub controller: String,
    /// The sweep seed.
    pub seed: u64,
    /// The spec (varied keys and distributions, fixed overrides, sizes).
    pub spec: SweepSpec,
    /// `"I/N"` for a shard; absent for a whole or merged sweep.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub shard: Option<String>,
    /// The samples, by index.
    pub samples: Vec<SampleResult>,
    /// Their summary.
    pub summary: Summary,
}

impl SweepOutput {
    /// Assembles the document (samples sorted by index).
    pub fn new(spec: &SweepSpec, mut samples: Vec<SampleResult>, shard: Option<String>) -> Self {
        samples.sort_by_key(|s| s.index);
        let summary = summarize(&samples);
        Self {
            scenario: spec.scenario.clone(),
            controller: spec.controller.clone(),
            seed: spec.seed,
            spec: spec.clone(),
            shard,
            samples,
            summary,
        }
    }

    /// `sweep.csv`: one row per sample — index, params, status (the run's:
    /// `ok`, `fault` or `invalid`), failure ([`failure_text`]: what it
    /// lost), then the summarized metrics.
    pub fn to_csv(&self) -> String {
        let mut keys: Vec<String> = self.samples.iter().flat_map(|s| s.params.keys().cloned()).collect();
        keys.sort();
        keys.dedup();
        let mut metrics: Vec<String> = self.summary.metrics.keys().cloned().collect();
        metrics.sort();
        let mut w = csv::Writer::from_writer(Vec::new());
        let mut header = vec!["index".to_string()];
        header.extend(keys.iter().cloned());
        header.push("status".into());
        header.push("failure".into());
        header.extend(metrics.iter().cloned());
        let _ = w.write_record(&header);
        for s in &self.samples {
            let flat: BTreeMap<String, Option<f64>> = flatten(&s.metrics).into_iter().collect();
            let mut row = vec![s.index.to_string()];
            row.extend(keys.iter().map(|k| s.params.get(k).map(|v| v.to_string()).unwrap_or_default()));
            row.push(s.status.clone());
            row.push(failure_text(s));
            row.extend(
                metrics.iter().map(|m| flat.get(m).copied().flatten().map(|v| v.to_string()).unwrap_or_default()),
            );
            let _ = w.write_record(&row);
        }
        String::from_utf8(w.into_inner().unwrap_or_default()).unwrap_or_default()
    }
}

/// The number of samples a spec plans: `samples`, or the grid's size.
pub fn planned_total(spec: &SweepSpec) -> usize {
    if spec.grid {
        spec.vary
            .iter()
            .map(|v| if let Dist::List(l) = &v.dist { l.len() } else { 0 })
            .try_fold(1usize, |acc, n| acc.checked_mul(n))
            .unwrap_or(usize::MAX)
    } else {
        spec.samples
    }
}

/// Merges shard outputs, each named (its directory) for the messages, into
/// the whole sweep. They must be exactly the shards 0 … N−1 of one sweep:
/// the same spec (scenario, controller, `--set`, `--vary`, sizes, seed),
/// each labelled `I/N` with the same N, every I once, each holding exactly
/// the samples of its slice, and every sample's varied values those of the
/// sweep's plan (planned again here, with `registry`, as `--resume` does).
pub fn merge(parts: Vec<(String, SweepOutput)>, registry: &'static Registry) -> Result<SweepOutput, SweepError> {
    let bad = |m: String| SweepError::Args(m);
    let (first_name, first) = parts.first().ok_or_else(|| bad("sweep-merge needs at least one shard".into()))?;
    let spec = first.spec.clone();
    let planned = plan(&spec, registry).map_err(|e| bad(format!("{first_name}: its sweep cannot be planned: {e}")))?;
    let total = planned.len();
    let mut count = None;
    let mut seen: BTreeMap<usize, &str> = BTreeMap::new();
    let mut samples: Vec<SampleResult> = Vec::new();
    for (name, p) in &parts {
        if p.spec != spec {
            return Err(bad(format!(
                "{name} and {first_name} come from different sweeps (scenario, controller, seed, --vary, --set or --samples differ)"
            )));
        }
        let label =
            p.shard.as_deref().ok_or_else(|| bad(format!("{name} is not a shard (it was run without --shard I/N)")))?;
        let (i, n) = parse_shard(label).map_err(|_| bad(format!("{name}: shard label `{label}` is not I/N")))?;
        match count {
            None => count = Some(n),
            Some(c) if c != n => {
                return Err(bad(format!("{name} is shard {i}/{n}, but {first_name} is one of {c} shards")));
            }
            _ => {}
        }
        if let Some(other) = seen.insert(i, name) {
            return Err(bad(format!("{name} and {other} are both shard {i}/{n}")));
        }
        let want = shard_range(total, (i, n));
        let indices: Vec<usize> = p.samples.iter().map(|s| s.index).collect();
        if !indices.iter().copied().eq(want.clone()) {
            return Err(bad(format!(
                "{name} (shard {i}/{n}) holds {} samples, not exactly the {} of its slice {}..{}: it is incomplete or altered",
                indices.len(),
                want.len(),
                want.start,
                want.end
            )));
        }
        if let Some(r) = p.samples.iter().find(|r| !matches_plan(r, &planned[r.index])) {
            return Err(bad(format!(
                "{name} (shard {i}/{n}): sample {} has other parameter values than the sweep's plan: it was edited \
                 (rerun the shard)",
                r.index
            )));
        }
        samples.try_reserve(p.samples.len()).map_err(|_| bad("out of memory merging the shards".into()))?;
        samples.extend(p.samples.iter().cloned());
    }
    let n = count.unwrap_or(1);
    let missing: Vec<String> = (0..n).filter(|i| !seen.contains_key(i)).map(|i| format!("{i}/{n}")).collect();
    if !missing.is_empty() {
        return Err(bad(format!(
            "shard{} {} {} missing: a merge needs all {n} shards",
            if missing.len() == 1 { "" } else { "s" },
            missing.join(", "),
            if missing.len() == 1 { "is" } else { "are" }
        )));
    }
    Ok(SweepOutput::new(&spec, samples, None))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distributions_parse_and_bad_ones_are_rejected() {
        assert_eq!(parse_vary("plant.mass_kg=uniform:0.6:0.9").unwrap().dist, Dist::Uniform(0.6, 0.9));
        assert_eq!(parse_vary("a=normal:1:0.1").unwrap().dist, Dist::Normal(1.0, 0.1));
        assert_eq!(parse_vary("a+b=scale:0.5:3").unwrap().keys, vec!["a".to_string(), "b".to_string()]);
        assert_eq!(parse_vary("a=list:1,2,3").unwrap().dist, Dist::List(vec![1.0, 2.0, 3.0]));
        assert_eq!(parse_vary("a=loguniform:1e-3:1").unwrap().dist, Dist::LogUniform(1e-3, 1.0));
        assert_eq!(parse_vary("a=logscale:0.5:2").unwrap().dist, Dist::LogScale(0.5, 2.0));
        for bad in [
            "a=loguniform:0:1",
            "a=loguniform:-1:1",
            "a=logscale:2:1",
            "a",
            "a=uniform:1",
            "a=uniform:2:1",
            "a=normal:1:-1",
            "a=gamma:1:2",
            "a=list:",
            "a=list:1,x",
            "=scale:1:2",
            "a=uniform:nan:1",
            "sim.seed=uniform:1:9",
            "a+a=scale:1:2",
            "a\u{1b}[31m=scale:1:2",
        ] {
            assert!(parse_vary(bad).is_err(), "{bad}");
        }
        assert_eq!(parse_shard("1/4").unwrap(), (1, 4));
        for bad in ["4/4", "1", "a/b", "0/0", "0/10001"] {
            assert!(parse_shard(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn statistics_are_right_on_known_inputs() {
        let v: Vec<f64> = (1..=100).map(f64::from).collect();
        let s = stats(&v).unwrap();
        assert_eq!((s.count, s.min, s.max), (100, 1.0, 100.0));
        assert!((s.median - 50.5).abs() < 1e-12);
        // numpy.percentile(range(1, 101), 95) = 95.05
        assert!((s.p95 - 95.05).abs() < 1e-12);
        let s = stats(&[3.0, 1.0, 2.0]).unwrap();
        assert_eq!((s.median, s.min, s.max), (2.0, 1.0, 3.0));
        assert!((s.p95 - 2.9).abs() < 1e-12);
        assert!(stats(&[]).is_none());
    }

    #[test]
    fn summary_counts_faults_and_failed_levels() {
        let ok = |i: usize, v: f64| SampleResult {
            index: i,
            params: BTreeMap::new(),
            status: "ok".into(),
            reason: None,
            metrics: serde_json::json!({"levels": [{"gap_mm": 1.0, "status": "ok", "reason": null, "ss_max_sq_err_mm2": v}]}),
        };
        let mut samples = vec![ok(0, 1.0), ok(1, 3.0)];
        samples.push(SampleResult { status: "fault".into(), metrics: serde_json::json!({"levels": []}), ..ok(2, 0.0) });
        samples.push(SampleResult {
            metrics: serde_json::json!({"levels": [{"gap_mm": 1.0, "status": "failed", "reason": "x", "ss_max_sq_err_mm2": null}]}),
            ..ok(3, 0.0)
        });
        let s = summarize(&samples);
        assert_eq!(s.samples, 4);
        assert!((s.fault_fraction - 0.25).abs() < 1e-12);
        assert!((s.failed_fraction - 0.5).abs() < 1e-12);
        let st = s.metrics["ss_max_sq_err_mm2@1mm"].clone().unwrap();
        assert_eq!((st.count, st.min, st.median, st.max), (2, 1.0, 2.0, 3.0));
    }

    #[test]
    fn only_numbers_are_metrics_and_the_csv_says_what_each_sample_lost() {
        // A sine result as the maglev system writes it: `failure` and
        // `mechanism` are null when there is nothing to say, text or an
        // object otherwise; a number absent where the sine failed is null.
        let sine = |i: usize, failure: Option<&str>, err: Option<f64>, mech: serde_json::Value| SampleResult {
            index: i,
            params: BTreeMap::from([("plant.mass_kg".to_string(), 0.8)]),
            status: "ok".into(),
            reason: None,
            metrics: serde_json::json!({
                "freq_hz": 1.0, "periods": 5, "status": if failure.is_some() { "failed" } else { "ok" },
                "reason": failure.map(|f| format!("{f}: why")), "failure": failure, "mechanism": mech,
                "ss_max_sq_err_mm2": err, "peak_to_peak_mm": 0.1, "rate_set": null,
            }),
        };
        let held =
            [sine(0, None, Some(1e-3), serde_json::Value::Null), sine(1, None, Some(2e-3), serde_json::Value::Null)];
        let out = SweepOutput::new(&spec_for_csv(), held.to_vec(), None);
        let keys: Vec<&String> = out.summary.metrics.keys().collect();
        assert_eq!(keys, ["peak_to_peak_mm", "ss_max_sq_err_mm2"], "null text fields are not metrics");
        let mut samples = held.to_vec();
        samples.push(sine(2, Some("limit-cycle"), None, serde_json::json!({"samples": 3})));
        let out = SweepOutput::new(&spec_for_csv(), samples, None);
        let keys: Vec<&String> = out.summary.metrics.keys().collect();
        assert_eq!(keys, ["peak_to_peak_mm", "ss_max_sq_err_mm2"]);
        // Every summarized metric has a value in some sample.
        assert!(out.summary.metrics.values().all(|s| s.as_ref().is_some_and(|s| s.count > 0)));
        // sweep.csv: the run's status, what was lost, the numbers.
        let csv = out.to_csv();
        let rows: Vec<&str> = csv.lines().collect();
        assert_eq!(rows[0], "index,plant.mass_kg,status,failure,peak_to_peak_mm,ss_max_sq_err_mm2");
        assert_eq!(rows[1], "0,0.8,ok,,0.1,0.001");
        assert_eq!(rows[3], "2,0.8,ok,limit-cycle,0.1,");
        // Positioning: the lost levels by key and gap; a fault as such.
        let level = |gap: f64, failure: Option<&str>| serde_json::json!({"gap_mm": gap, "status": if failure.is_some() { "failed" } else { "ok" }, "failure": failure});
        let pos = SampleResult {
            metrics: serde_json::json!({"levels": [level(7.0, None), level(3.0, Some("limit-cycle")), level(2.0, Some("magnet"))]}),
            ..sine(3, None, None, serde_json::Value::Null)
        };
        assert_eq!(failure_text(&pos), "limit-cycle@3mm magnet@2mm");
        assert!(failed(&pos));
        let faulted = SampleResult { status: "fault".into(), ..pos.clone() };
        assert_eq!(failure_text(&faulted), "fault");
        for s in &out.samples {
            assert_eq!(failure_text(s).is_empty(), !failed(s), "{s:?}");
        }
    }

    fn spec_for_csv() -> SweepSpec {
        SweepSpec {
            scenario: "s".into(),
            controller: "c".into(),
            set: Vec::new(),
            vary: vec![parse_vary("plant.mass_kg=uniform:0.6:0.9").unwrap()],
            samples: 3,
            grid: false,
            seed: 1,
        }
    }

    /// Log-uniform draws: inside [lo, hi], and ln x uniform (each decade of
    /// 1e-3 … 1 holds about a third of the draws).
    #[test]
    fn log_uniform_draws_are_uniform_in_the_logarithm() {
        const DRAWS: usize = 30_000;
        const SHARE_TOLERANCE: f64 = 0.02;
        let d = Dist::LogUniform(1e-3, 1.0);
        let mut rng = Rng::new(5);
        let mut decades = [0usize; 3];
        for _ in 0..DRAWS {
            let x = d.draw(&mut rng);
            assert!((1e-3..=1.0).contains(&x), "{x}");
            decades[((x.log10() + 3.0).floor() as usize).min(2)] += 1;
        }
        for c in decades {
            assert!((c as f64 / DRAWS as f64 - 1.0 / 3.0).abs() < SHARE_TOLERANCE, "{decades:?}");
        }
        assert!(Dist::LogScale(0.5, 2.0).is_factor() && !d.is_factor());
    }

    #[test]
    fn shards_partition_the_indices() {
        let total = 1003;
        let mut all = Vec::new();
        for i in 0..7 {
            all.extend(shard_range(total, (i, 7)));
        }
        assert_eq!(all, (0..total).collect::<Vec<_>>());
    }
}
