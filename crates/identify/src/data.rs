//! Data in, as users have it: a CSV recording with a header, a column map
//! naming which column plays which role, units per column converted to SI,
//! the sample time, a window and detrending.
//!
//! ```text
//! --columns t=time_s,u=coil_v,y=gap_mm,i=coil_ma      role=column[:unit]
//! unit:  the `:unit` given, else the column name's suffix (`gap_mm` → mm)
//! value_SI = factor(unit) · value                      (mm → m: 1e-3, mA → A: 1e-3, µm → m: 1e-6)
//! T      = the time column's median step (every step within 1e-3 T of it), or --dt-s
//! window = [start, end) in seconds of the time column
//! detrend: none | mean (x − x̄) | linear (x − least-squares line), per column
//! ```
//!
//! Roles: `t` time, `u` the input, `y` the (first) output, `i` the coil
//! current (a second output of the maglev), `load` a known load torque (a
//! second input of an X-Y axis). Every error is one line naming the row (1
//! is the header, as a spreadsheet numbers it) and the column: a missing
//! column, a field that is not a number, NaN or infinite, non-monotonic or
//! non-uniform time, too few samples, a constant input. The file size and
//! the number of rows are bounded ([`MAX_DATA_BYTES`], [`MAX_ROWS`]).

use serde::{Deserialize, Serialize};

use crate::error::IdentifyError;

/// The largest recording read (bytes).
pub const MAX_DATA_BYTES: u64 = 256 * 1024 * 1024;
/// The most data rows read.
pub const MAX_ROWS: usize = 2_000_000;
/// The most columns in a header.
pub const MAX_COLUMNS: usize = 1024;
/// Sample intervals may differ from T by this fraction of T.
pub const DT_UNIFORMITY: f64 = 1e-3;

/// A physical quantity, for checking that a column's unit fits its role.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Quantity {
    /// s.
    Time,
    /// m.
    Length,
    /// rad.
    Angle,
    /// A.
    Current,
    /// V.
    Voltage,
    /// m/s.
    Velocity,
    /// rad/s.
    AngularRate,
    /// N·m.
    Torque,
    /// No unit (black-box models).
    Dimensionless,
}

impl Quantity {
    /// The SI unit's name.
    pub fn si(self) -> &'static str {
        match self {
            Quantity::Time => "s",
            Quantity::Length => "m",
            Quantity::Angle => "rad",
            Quantity::Current => "A",
            Quantity::Voltage => "V",
            Quantity::Velocity => "m/s",
            Quantity::AngularRate => "rad/s",
            Quantity::Torque => "N·m",
            Quantity::Dimensionless => "1",
        }
    }
}

/// The units understood, as `(name, quantity, factor to SI)`; a name is
/// matched case-insensitively, as a `:unit` or as a column-name suffix
/// after `_` (the longest suffix wins: `rate_rad_s` is rad/s).
pub const UNITS: &[(&str, Quantity, f64)] = &[
    ("s", Quantity::Time, 1.0),
    ("ms", Quantity::Time, 1e-3),
    ("us", Quantity::Time, 1e-6),
    ("m", Quantity::Length, 1.0),
    ("mm", Quantity::Length, 1e-3),
    ("um", Quantity::Length, 1e-6),
    ("µm", Quantity::Length, 1e-6),
    ("rad", Quantity::Angle, 1.0),
    ("mrad", Quantity::Angle, 1e-3),
    ("deg", Quantity::Angle, std::f64::consts::PI / 180.0),
    ("a", Quantity::Current, 1.0),
    ("ma", Quantity::Current, 1e-3),
    ("v", Quantity::Voltage, 1.0),
    ("mv", Quantity::Voltage, 1e-3),
    ("m_s", Quantity::Velocity, 1.0),
    ("mm_s", Quantity::Velocity, 1e-3),
    ("um_s", Quantity::Velocity, 1e-6),
    ("rad_s", Quantity::AngularRate, 1.0),
    ("rpm", Quantity::AngularRate, std::f64::consts::PI / 30.0),
    ("nm", Quantity::Torque, 1.0),
    ("mnm", Quantity::Torque, 1e-3),
    ("1", Quantity::Dimensionless, 1.0),
];

/// The unit named `name` (case-insensitive): `(quantity, factor to SI)`.
pub fn unit(name: &str) -> Option<(Quantity, f64)> {
    let n = name.trim().to_lowercase().replace('/', "_");
    UNITS.iter().find(|(u, _, _)| *u == n).map(|(_, q, f)| (*q, *f))
}

/// The unit a column name ends with (`gap_mm` → mm), longest suffix first.
pub fn unit_of_column(column: &str) -> Option<(&'static str, Quantity, f64)> {
    let lower = column.to_lowercase();
    let mut best: Option<(&'static str, Quantity, f64)> = None;
    for (u, q, f) in UNITS {
        let suffix = format!("_{u}");
        if lower.ends_with(&suffix) && lower.len() > suffix.len() && best.is_none_or(|b| u.len() > b.0.len()) {
            best = Some((u, *q, *f));
        }
    }
    best
}

/// The roles a column can play.
pub const ROLES: &[&str] = &["t", "u", "y", "i", "load"];

/// One entry of the column map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ColumnSpec {
    /// The role (one of [`ROLES`]).
    pub role: String,
    /// The column's name in the header.
    pub column: String,
    /// The unit, if given after `:` (else the name's suffix).
    pub unit: Option<String>,
}

/// Parses `t=time_s,u=coil_v,y=gap:mm`: role=column[:unit], comma-separated.
pub fn parse_columns(spec: &str) -> Result<Vec<ColumnSpec>, IdentifyError> {
    let mut out: Vec<ColumnSpec> = Vec::new();
    for item in spec.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let Some((role, rest)) = item.split_once('=') else {
            return Err(IdentifyError::Option(format!(
                "--columns: `{item}` is not role=column (roles: {})",
                ROLES.join(", ")
            )));
        };
        let role = role.trim();
        if !ROLES.contains(&role) {
            return Err(IdentifyError::Option(format!(
                "--columns: unknown role `{role}` (roles: {})",
                ROLES.join(", ")
            )));
        }
        if out.iter().any(|c| c.role == role) {
            return Err(IdentifyError::Option(format!("--columns: role `{role}` given twice")));
        }
        let (column, unit) = match rest.rsplit_once(':') {
            Some((c, u)) => (c.trim(), Some(u.trim().to_string())),
            None => (rest.trim(), None),
        };
        if column.is_empty() {
            return Err(IdentifyError::Option(format!("--columns: role `{role}` has no column name")));
        }
        if let Some(u) = &unit {
            if self::unit(u).is_none() {
                return Err(IdentifyError::Option(format!(
                    "--columns: unknown unit `{u}` for `{column}` ({})",
                    unit_list()
                )));
            }
        }
        out.push(ColumnSpec { role: role.to_string(), column: column.to_string(), unit });
    }
    if out.is_empty() {
        return Err(IdentifyError::Option("--columns: empty column map".into()));
    }
    Ok(out)
}

fn unit_list() -> String {
    let names: Vec<&str> = UNITS.iter().map(|u| u.0).filter(|u| *u != "µm").collect();
    format!("units: {}", names.join(", "))
}

/// How each column is detrended before a black-box fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Detrend {
    /// The physical values (grey-box models need them).
    #[default]
    None,
    /// Minus the mean.
    Mean,
    /// Minus the least-squares straight line.
    Linear,
}

impl Detrend {
    /// By name.
    pub fn parse(s: &str) -> Result<Self, IdentifyError> {
        match s {
            "none" => Ok(Detrend::None),
            "mean" => Ok(Detrend::Mean),
            "linear" => Ok(Detrend::Linear),
            _ => Err(IdentifyError::Option(format!("--detrend: `{s}` is not none, mean or linear"))),
        }
    }
}

/// What to read: the column map, the expected quantity per role, the
/// sample time, the window.
#[derive(Debug, Clone, PartialEq)]
pub struct ReadSpec {
    /// The column map.
    pub columns: Vec<ColumnSpec>,
    /// The sample time (s) if given; else from the `t` column.
    pub dt_s: Option<f64>,
    /// `[start, end)` (s) of the time axis; `None`: everything.
    pub window_s: Option<(f64, f64)>,
}

/// One signal of a recording, in SI units.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Signal {
    /// Its role.
    pub role: String,
    /// The column it came from.
    pub column: String,
    /// The unit it was written in.
    pub unit: String,
    /// Its quantity.
    pub quantity: Quantity,
    /// The values (SI), one per sample.
    #[serde(skip)]
    pub values: Vec<f64>,
}

/// A uniformly sampled recording.
#[derive(Debug, Clone, PartialEq)]
pub struct Dataset {
    /// Where it came from (file name), for messages.
    pub origin: String,
    /// The sample time T (s).
    pub dt_s: f64,
    /// The time of each sample (s), as recorded (or k T).
    pub time_s: Vec<f64>,
    /// The first data row of the window (1-based, header = 1), for messages.
    pub first_row: usize,
    /// Every mapped signal except time.
    pub signals: Vec<Signal>,
}

impl Dataset {
    /// The number of samples.
    pub fn len(&self) -> usize {
        self.time_s.len()
    }

    /// No samples.
    pub fn is_empty(&self) -> bool {
        self.time_s.is_empty()
    }

    /// The signal of `role`, if mapped.
    pub fn signal(&self, role: &str) -> Option<&Signal> {
        self.signals.iter().find(|s| s.role == role)
    }

    /// The samples `range` of every signal.
    pub fn slice(&self, range: std::ops::Range<usize>) -> Dataset {
        Dataset {
            origin: self.origin.clone(),
            dt_s: self.dt_s,
            time_s: self.time_s[range.clone()].to_vec(),
            first_row: self.first_row + range.start,
            signals: self
                .signals
                .iter()
                .map(|s| Signal { values: s.values[range.clone()].to_vec(), ..s.clone() })
                .collect(),
        }
    }

    /// A dataset from signals already in SI units (for tests and Python).
    pub fn from_signals(origin: &str, dt_s: f64, signals: Vec<Signal>) -> Result<Self, IdentifyError> {
        let n = signals.first().map_or(0, |s| s.values.len());
        if let Some(s) = signals.iter().find(|s| s.values.len() != n) {
            return Err(IdentifyError::data(origin, None, Some(&s.column), "length differs from the other signals"));
        }
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(IdentifyError::Option(format!("dt_s = {dt_s} must be a positive number of seconds")));
        }
        for s in &signals {
            if let Some(k) = s.values.iter().position(|v| !v.is_finite()) {
                return Err(IdentifyError::data(origin, Some(k + 2), Some(&s.column), "NaN or infinite value"));
            }
        }
        Ok(Dataset {
            origin: origin.into(),
            dt_s,
            time_s: (0..n).map(|k| k as f64 * dt_s).collect(),
            first_row: 2,
            signals,
        })
    }

    /// Detrends every signal of the roles in `roles`.
    pub fn detrend(&mut self, how: Detrend, roles: &[&str]) {
        for s in self.signals.iter_mut().filter(|s| roles.contains(&s.role.as_str())) {
            detrend(&mut s.values, how);
        }
    }

    /// Checks the input of role `role` is not constant: nothing could be
    /// identified from it.
    pub fn check_excited(&self, role: &str) -> Result<(), IdentifyError> {
        if let Some(s) = self.signal(role) {
            let (lo, hi) = s.values.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(*v), b.max(*v)));
            if hi <= lo {
                return Err(IdentifyError::data(
                    &self.origin,
                    None,
                    Some(&s.column),
                    format!(
                        "the input is constant ({} {}) over the window: nothing to identify",
                        lo / unit(&s.unit).map_or(1.0, |u| u.1),
                        s.unit
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Checks there are more samples than parameters to fit.
    pub fn check_length(&self, parameters: usize) -> Result<(), IdentifyError> {
        if self.len() <= parameters {
            return Err(IdentifyError::data(
                &self.origin,
                None,
                None,
                format!(
                    "{} samples in the window, fewer than {} + 1 for {} parameters",
                    self.len(),
                    parameters,
                    parameters
                ),
            ));
        }
        Ok(())
    }
}

/// Subtracts the mean or the least-squares line from `x`.
pub fn detrend(x: &mut [f64], how: Detrend) {
    let n = x.len();
    if n == 0 {
        return;
    }
    match how {
        Detrend::None => {}
        Detrend::Mean => {
            let m = x.iter().sum::<f64>() / n as f64;
            x.iter_mut().for_each(|v| *v -= m);
        }
        Detrend::Linear => {
            let nf = n as f64;
            let tm = (nf - 1.0) / 2.0;
            let m = x.iter().sum::<f64>() / nf;
            let (mut sxy, mut sxx) = (0.0, 0.0);
            for (k, v) in x.iter().enumerate() {
                let d = k as f64 - tm;
                sxy += d * (v - m);
                sxx += d * d;
            }
            let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
            for (k, v) in x.iter_mut().enumerate() {
                *v -= m + slope * (k as f64 - tm);
            }
        }
    }
}

/// Parses `--window START:END` (s); either side may be empty.
pub fn parse_window(s: &str) -> Result<(f64, f64), IdentifyError> {
    let bad = || IdentifyError::Option(format!("--window: `{s}` is not START:END in seconds (e.g. 1.5:9)"));
    let (a, b) = s.split_once(':').ok_or_else(bad)?;
    let a = if a.trim().is_empty() { f64::NEG_INFINITY } else { a.trim().parse::<f64>().map_err(|_| bad())? };
    let b = if b.trim().is_empty() { f64::INFINITY } else { b.trim().parse::<f64>().map_err(|_| bad())? };
    if a.is_nan() || b.is_nan() || a >= b {
        return Err(bad());
    }
    Ok((a, b))
}

/// Reads a CSV recording (`origin` names it in messages) from its bytes.
/// `expected` gives, per role, the quantities the model accepts.
pub fn read_csv(
    origin: &str,
    bytes: &[u8],
    spec: &ReadSpec,
    expected: &[(&str, &[Quantity])],
) -> Result<Dataset, IdentifyError> {
    if bytes.len() as u64 > MAX_DATA_BYTES {
        return Err(IdentifyError::data(
            origin,
            None,
            None,
            format!("larger than the {} MiB limit", MAX_DATA_BYTES >> 20),
        ));
    }
    let mut rdr = csv::ReaderBuilder::new().has_headers(true).trim(csv::Trim::All).from_reader(bytes);
    let header = rdr
        .headers()
        .map_err(|e| IdentifyError::data(origin, Some(1), None, format!("cannot read the header: {e}")))?
        .clone();
    if header.len() > MAX_COLUMNS {
        return Err(IdentifyError::data(
            origin,
            Some(1),
            None,
            format!("{} columns, more than {MAX_COLUMNS}", header.len()),
        ));
    }
    if header.is_empty() || header.iter().all(|h| h.is_empty()) {
        return Err(IdentifyError::data(origin, Some(1), None, "no header"));
    }
    // Every role the model needs must be mapped; every mapped column must exist.
    for (role, _) in expected {
        let optional = matches!(*role, "i" | "load" | "t");
        if !optional && !spec.columns.iter().any(|c| c.role == *role) {
            return Err(IdentifyError::Option(format!(
                "--columns: the model needs role `{role}` (e.g. {role}=COLUMN)"
            )));
        }
    }
    if spec.dt_s.is_none() && !spec.columns.iter().any(|c| c.role == "t") {
        return Err(IdentifyError::Option("--columns: give a time column (t=COLUMN) or --dt-s".into()));
    }
    struct Col {
        role: String,
        name: String,
        index: usize,
        unit: String,
        quantity: Quantity,
        factor: f64,
    }
    let mut cols = Vec::new();
    for c in &spec.columns {
        let Some(accepts) = expected.iter().find(|(r, _)| *r == c.role).map(|e| e.1) else {
            return Err(IdentifyError::Option(format!("--columns: this model has no role `{}`", c.role)));
        };
        let Some(index) = header.iter().position(|h| h == c.column) else {
            let names: Vec<&str> = header.iter().take(12).collect();
            return Err(IdentifyError::data(
                origin,
                Some(1),
                Some(&c.column),
                format!("missing column (role {}); the header has: {}", c.role, names.join(", ")),
            ));
        };
        let (unit_name, quantity, factor) = match &c.unit {
            Some(u) => {
                let (q, f) = unit(u).expect("checked by parse_columns");
                (u.clone(), q, f)
            }
            None => match unit_of_column(&c.column) {
                Some((u, q, f)) => (u.to_string(), q, f),
                None => {
                    return Err(IdentifyError::data(
                        origin,
                        Some(1),
                        Some(&c.column),
                        format!(
                            "no unit: write {}={}:UNIT or name the column like gap_mm ({})",
                            c.role,
                            c.column,
                            unit_list()
                        ),
                    ))
                }
            },
        };
        if !accepts.contains(&quantity) {
            let want: Vec<&str> = accepts.iter().map(|q| q.si()).collect();
            return Err(IdentifyError::data(
                origin,
                Some(1),
                Some(&c.column),
                format!("unit `{unit_name}` is {}, role {} needs {}", quantity.si(), c.role, want.join(" or ")),
            ));
        }
        cols.push(Col { role: c.role.clone(), name: c.column.clone(), index, unit: unit_name, quantity, factor });
    }
    let mut values: Vec<Vec<f64>> = vec![Vec::new(); cols.len()];
    let mut record = csv::StringRecord::new();
    let mut row = 1usize;
    loop {
        match rdr.read_record(&mut record) {
            Ok(false) => break,
            Ok(true) => {}
            Err(e) => {
                let r = e.position().map(|p| p.line() as usize).unwrap_or(row + 1);
                return Err(IdentifyError::data(origin, Some(r), None, crate::error::one_line(e.to_string())));
            }
        }
        row += 1;
        if row - 1 > MAX_ROWS {
            return Err(IdentifyError::data(origin, Some(row), None, format!("more than {MAX_ROWS} data rows")));
        }
        for (c, out) in cols.iter().zip(values.iter_mut()) {
            let field = record.get(c.index).unwrap_or("");
            let v: f64 = field.parse().map_err(|_| {
                IdentifyError::data(origin, Some(row), Some(&c.name), format!("`{}` is not a number", short(field)))
            })?;
            if !v.is_finite() {
                return Err(IdentifyError::data(
                    origin,
                    Some(row),
                    Some(&c.name),
                    format!("{field} (NaN or infinite)"),
                ));
            }
            out.push(v * c.factor);
        }
    }
    let n = values.first().map_or(0, Vec::len);
    if n < 2 {
        return Err(IdentifyError::data(origin, None, None, format!("{n} data rows: nothing to identify")));
    }
    // The time axis.
    let t_col = cols.iter().position(|c| c.role == "t");
    let time: Vec<f64> = match t_col {
        Some(j) => values[j].clone(),
        None => (0..n).map(|k| k as f64 * spec.dt_s.unwrap_or(1.0)).collect(),
    };
    if let Some(j) = t_col {
        let name = &cols[j].name;
        for k in 1..n {
            if time[k] <= time[k - 1] {
                return Err(IdentifyError::data(
                    origin,
                    Some(k + 2),
                    Some(name),
                    format!("time is not increasing ({} after {})", time[k], time[k - 1]),
                ));
            }
        }
    }
    let dt = match (spec.dt_s, t_col) {
        (Some(dt), _) if !(dt.is_finite() && dt > 0.0) => {
            return Err(IdentifyError::Option(format!("--dt-s {dt}: must be a positive number of seconds")))
        }
        (Some(dt), _) => dt,
        (None, _) => {
            // The median step: one gap in the record does not move T.
            let mut steps: Vec<f64> = time.windows(2).map(|w| w[1] - w[0]).collect();
            steps.sort_by(f64::total_cmp);
            steps[(steps.len() - 1) / 2]
        }
    };
    if let Some(j) = t_col {
        for k in 1..n {
            let step = time[k] - time[k - 1];
            if (step - dt).abs() > DT_UNIFORMITY * dt {
                return Err(IdentifyError::data(
                    origin,
                    Some(k + 2),
                    Some(&cols[j].name),
                    format!("sample interval {step:.6e} s differs from T = {dt:.6e} s (uniform sampling needed)"),
                ));
            }
        }
    }
    // The window.
    let (lo, hi) = spec.window_s.unwrap_or((f64::NEG_INFINITY, f64::INFINITY));
    let start = time.iter().position(|t| *t >= lo).unwrap_or(n);
    let end = time.iter().position(|t| *t >= hi).unwrap_or(n).max(start);
    if end - start < 2 {
        return Err(IdentifyError::data(
            origin,
            None,
            t_col.map(|j| cols[j].name.as_str()),
            format!(
                "the window {lo}:{hi} s holds {} samples (the data span {} … {} s)",
                end - start,
                time[0],
                time[n - 1]
            ),
        ));
    }
    let signals = cols
        .iter()
        .zip(values)
        .filter(|(c, _)| c.role != "t")
        .map(|(c, v)| Signal {
            role: c.role.clone(),
            column: c.name.clone(),
            unit: c.unit.clone(),
            quantity: c.quantity,
            values: v[start..end].to_vec(),
        })
        .collect();
    Ok(Dataset { origin: origin.into(), dt_s: dt, time_s: time[start..end].to_vec(), first_row: start + 2, signals })
}

fn short(s: &str) -> String {
    if s.chars().count() > 24 {
        format!("{}…", s.chars().take(24).collect::<String>())
    } else {
        s.to_string()
    }
}

/// Reads a recording file, refusing one larger than [`MAX_DATA_BYTES`].
pub fn read_file(path: &std::path::Path) -> Result<Vec<u8>, IdentifyError> {
    use std::io::Read;
    let origin = path.display().to_string();
    let f = std::fs::File::open(path).map_err(|e| IdentifyError::data(&origin, None, None, e.to_string()))?;
    if f.metadata().map(|m| m.is_dir()).unwrap_or(false) {
        return Err(IdentifyError::data(&origin, None, None, "is a directory, not a file"));
    }
    let mut bytes = Vec::new();
    f.take(MAX_DATA_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| IdentifyError::data(&origin, None, None, e.to_string()))?;
    if bytes.len() as u64 > MAX_DATA_BYTES {
        return Err(IdentifyError::data(
            &origin,
            None,
            None,
            format!("larger than the {} MiB limit", MAX_DATA_BYTES >> 20),
        ));
    }
    Ok(bytes)
}

/// FNV-1a, 64 bits, of `bytes` as 16 hex digits: the fingerprint of a
/// recording in a provenance header (as the claims ledger fingerprints its
/// definitions; it detects a changed file, it is not cryptographic).
pub fn fnv1a64(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

#[cfg(test)]
mod tests {
    use super::*;

    const MAGLEV: &[(&str, &[Quantity])] = &[
        ("t", &[Quantity::Time]),
        ("u", &[Quantity::Voltage, Quantity::Current]),
        ("y", &[Quantity::Length, Quantity::Voltage]),
        ("i", &[Quantity::Current]),
    ];

    fn read(text: &str, columns: &str) -> Result<Dataset, IdentifyError> {
        let spec = ReadSpec { columns: parse_columns(columns)?, dt_s: None, window_s: None };
        read_csv("rec.csv", text.as_bytes(), &spec, MAGLEV)
    }

    const GOOD: &str =
        "time_s,coil_v,gap_mm,coil_ma\n0,1,4,3000\n0.001,2,4.1,3100\n0.002,1,4.2,3200\n0.003,2,4.1,3150\n";

    #[test]
    fn units_are_converted_to_si_and_the_sample_time_comes_from_the_time_column() {
        let d = read(GOOD, "t=time_s,u=coil_v,y=gap_mm,i=coil_ma").unwrap();
        assert_eq!(d.len(), 4);
        assert!((d.dt_s - 1e-3).abs() < 1e-15);
        assert!((d.signal("y").unwrap().values[1] - 4.1e-3).abs() < 1e-15);
        assert!((d.signal("i").unwrap().values[2] - 3.2).abs() < 1e-12);
        assert_eq!(d.signal("u").unwrap().values, vec![1.0, 2.0, 1.0, 2.0]);
        // An explicit unit overrides the name; µm and um are the same.
        let d = read(GOOD, "t=time_s,u=coil_v,y=gap_mm:um").unwrap();
        assert!((d.signal("y").unwrap().values[0] - 4e-6).abs() < 1e-18);
        assert_eq!(unit("µm"), unit("um"));
        assert_eq!(unit_of_column("rate_rad_s").unwrap().0, "rad_s");
        assert_eq!(unit_of_column("pos_um").unwrap().1, Quantity::Length);
    }

    #[test]
    fn the_window_cuts_by_time_and_the_first_row_is_remembered() {
        let spec = ReadSpec {
            columns: parse_columns("t=time_s,u=coil_v,y=gap_mm").unwrap(),
            dt_s: None,
            window_s: Some(parse_window("0.001:0.003").unwrap()),
        };
        let d = read_csv("rec.csv", GOOD.as_bytes(), &spec, MAGLEV).unwrap();
        assert_eq!(d.time_s, vec![0.001, 0.002]);
        assert_eq!(d.first_row, 3);
        assert!(parse_window("3:1").is_err() && parse_window("x").is_err());
        assert_eq!(parse_window(":2").unwrap().0, f64::NEG_INFINITY);
    }

    #[test]
    fn each_bad_data_case_gives_one_line_with_its_row_and_column() {
        let cases: &[(&str, &str, &str)] = &[
            (
                "time_s,coil_v,gap_mm\n0,1,4\n0.002,1,4\n0.001,2,4\n",
                "t=time_s,u=coil_v,y=gap_mm",
                "row 4, column `time_s`: time is not increasing",
            ),
            (
                "time_s,coil_v,gap_mm\n0,1,4\n0.001,NaN,4\n0.002,2,4\n",
                "t=time_s,u=coil_v,y=gap_mm",
                "row 3, column `coil_v`: NaN (NaN or infinite)",
            ),
            (
                "time_s,coil_v,gap_mm\n0,1,4\n0.001,1,inf\n0.002,2,4\n",
                "t=time_s,u=coil_v,y=gap_mm",
                "row 3, column `gap_mm`: inf",
            ),
            (
                "time_s,coil_v,gap_mm\n0,1,4\n0.001,1,x4\n",
                "t=time_s,u=coil_v,y=gap_mm",
                "row 3, column `gap_mm`: `x4` is not a number",
            ),
            ("time_s,coil_v\n0,1\n0.001,1\n", "t=time_s,u=coil_v,y=gap_mm", "row 1, column `gap_mm`: missing column"),
            (
                "time_s,coil_v,gap_mm\n0,1,4\n0.001,1,4\n0.002,1,4\n0.006,1,4\n",
                "t=time_s,u=coil_v,y=gap_mm",
                "row 5, column `time_s`: sample interval 4.000000e-3 s differs from T = 1.000000e-3 s",
            ),
            ("time_s,coil_v,gap\n0,1,4\n0.001,1,4\n", "t=time_s,u=coil_v,y=gap", "column `gap`: no unit"),
            (
                "time_s,coil_v,gap_rad\n0,1,4\n0.001,1,4\n",
                "t=time_s,u=coil_v,y=gap_rad",
                "column `gap_rad`: unit `rad` is rad, role y needs m or V",
            ),
            ("time_s,coil_v,gap_mm\n0,1,4\n0.001,1\n", "t=time_s,u=coil_v,y=gap_mm", "row 3:"),
        ];
        for (text, cols, want) in cases {
            let e = read(text, cols).unwrap_err().to_string();
            assert!(e.contains(want), "{e:?} should contain {want:?}");
            assert!(!e.contains('\n'), "{e:?}");
            assert!(e.starts_with("rec.csv: "), "{e:?}");
        }
        // A constant input and too few samples are checked on the window.
        let d = read("time_s,coil_v,gap_mm\n0,2,4\n0.001,2,4.1\n0.002,2,4\n", "t=time_s,u=coil_v,y=gap_mm").unwrap();
        let e = d.check_excited("u").unwrap_err().to_string();
        assert_eq!(e, "rec.csv: column `coil_v`: the input is constant (2 v) over the window: nothing to identify");
        let e = d.check_length(3).unwrap_err().to_string();
        assert!(e.contains("3 samples in the window, fewer than 3 + 1 for 3 parameters"), "{e}");
        d.check_length(2).unwrap();
    }

    #[test]
    fn bad_column_maps_are_refused_on_one_line() {
        for (spec, want) in [
            ("t=time_s,q=x_mm", "unknown role `q`"),
            ("t=time_s,t=x_s", "role `t` given twice"),
            ("y", "is not role=column"),
            ("y=gap:furlong", "unknown unit `furlong`"),
            ("", "empty column map"),
        ] {
            let e = parse_columns(spec).unwrap_err().to_string();
            assert!(e.contains(want), "{e}");
        }
        let e = read(GOOD, "t=time_s,y=gap_mm").unwrap_err().to_string();
        assert!(e.contains("needs role `u`"), "{e}");
    }

    #[test]
    fn detrending_removes_the_mean_or_the_line_exactly() {
        let mut x: Vec<f64> = (0..50).map(|k| 3.0 + 0.5 * k as f64).collect();
        detrend(&mut x, Detrend::Linear);
        assert!(x.iter().all(|v| v.abs() < 1e-12));
        let mut x = vec![1.0, 2.0, 6.0];
        detrend(&mut x, Detrend::Mean);
        assert_eq!(x, vec![-2.0, -1.0, 3.0]);
    }

    #[test]
    fn the_fingerprint_is_fnv1a_64() {
        // Known answers of FNV-1a 64.
        assert_eq!(fnv1a64(b""), "cbf29ce484222325");
        assert_eq!(fnv1a64(b"a"), "af63dc4c8601ec8c");
    }
}
