//! `--set KEY=VALUE` overrides, applied to the TOML document before it is
//! parsed, so they go through exactly the same checks as the file.
//!
//! `VALUE` is read as a TOML value (`0.8`, `true`, `[1, 2]`, `"text"`);
//! anything that does not parse as one is taken as a bare string, so
//! `--set meta.controller=pid` works without quotes.

use crate::error::ScenarioError;

/// Splits `KEY=VALUE`.
pub fn split(arg: &str) -> Result<(String, String), ScenarioError> {
    match arg.split_once('=') {
        Some((k, v)) if !k.trim().is_empty() => Ok((k.trim().to_string(), v.trim().to_string())),
        _ => Err(ScenarioError::Override {
            key: arg.into(),
            reason: "expected KEY=VALUE, e.g. plant.mass_kg=0.8".into(),
        }),
    }
}

/// Parses a value as TOML, or as a bare string.
pub fn parse_value(v: &str) -> toml::Value {
    match format!("v = {v}").parse::<toml::Table>() {
        Ok(mut t) => t.remove("v").unwrap_or_else(|| toml::Value::String(v.into())),
        Err(_) => toml::Value::String(v.into()),
    }
}

/// Sets the dotted `key` in `table`, creating intermediate tables.
pub fn apply(table: &mut toml::Table, key: &str, value: &str) -> Result<(), ScenarioError> {
    let err = |reason: &str| ScenarioError::Override { key: key.into(), reason: reason.into() };
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(err("empty key segment"));
    }
    let mut cur = table;
    for p in &parts[..parts.len() - 1] {
        let entry = cur.entry(p.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        cur = match entry {
            toml::Value::Table(t) => t,
            _ => return Err(err(&format!("`{p}` is a value, not a table"))),
        };
    }
    let last = parts[parts.len() - 1];
    if let Some(toml::Value::Table(_)) = cur.get(last) {
        return Err(err(&format!("`{key}` is a table; set one of its keys")));
    }
    cur.insert(last.to_string(), parse_value(value));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_parse_as_toml_or_bare_strings() {
        assert_eq!(parse_value("0.8"), toml::Value::Float(0.8));
        assert_eq!(parse_value("3"), toml::Value::Integer(3));
        assert_eq!(parse_value("true"), toml::Value::Boolean(true));
        assert_eq!(parse_value("pid"), toml::Value::String("pid".into()));
        assert_eq!(parse_value("nan").as_float().map(f64::is_nan), Some(true));
    }

    #[test]
    fn apply_sets_nested_keys_and_refuses_tables() {
        let mut t: toml::Table = "[plant]\nmass_kg = 0.75\n".parse().unwrap();
        apply(&mut t, "plant.mass_kg", "0.9").unwrap();
        assert_eq!(t["plant"]["mass_kg"].as_float(), Some(0.9));
        apply(&mut t, "sim.seed", "4").unwrap();
        assert_eq!(t["sim"]["seed"].as_integer(), Some(4));
        assert!(apply(&mut t, "plant", "1").is_err());
        assert!(apply(&mut t, "plant.mass_kg.x", "1").is_err());
        assert!(split("novalue").is_err());
        assert_eq!(split("a.b=1").unwrap(), ("a.b".into(), "1".into()));
    }
}
