//! Scenario templates against the pipeline `load` ran before them, over
//! every built-in scenario of every registered system: the same scenario or
//! the same message, for any split of the overrides.

use neuroctl_sim::error::toml_error;
use neuroctl_sim::scenario::{from_source, Deser, Source};
use neuroctl_sim::{Scenario, ScenarioError, ScenarioTemplate};
use neuroctl_systems::REGISTRY;

/// The pipeline `load` ran before templates (kept here as the
/// reference): the text parsed and checked, the overrides applied to the
/// parsed document, which is written out and parsed again.
fn reference(name: &str, overrides: &[(String, String)]) -> Result<Scenario, ScenarioError> {
    let origin = format!("built-in scenario `{name}`");
    let text = REGISTRY.builtin(name).expect("a built-in");
    let mut table: toml::Table = text.parse().map_err(|e| toml_error(&origin, text, &e, true))?;
    let file_scenario = from_source(&Source::text(text, &table), &origin, &REGISTRY).map_err(|e| match e {
        Deser::Toml(e) => toml_error(&origin, text, &e, true),
        Deser::Invalid(invalid) => {
            let line = neuroctl_sim::error::locate_line(text, &invalid.key);
            ScenarioError::Invalid { origin: origin.clone(), line, invalid }
        }
        Deser::Write(m) => panic!("{m}"),
    })?;
    if overrides.is_empty() {
        return Ok(file_scenario);
    }
    for (key, value) in overrides {
        neuroctl_sim::overrides::apply(&mut table, key, value)?;
    }
    let keys =
        overrides.iter().map(|(k, v)| neuroctl_sim::error::clip(&format!("{k}={v}"))).collect::<Vec<_>>().join(" ");
    let with = format!("{origin} with --set {keys}");
    // Deserialized from the written text, as before templates.
    let doc = toml::to_string(&table).unwrap();
    from_source(&Source::text(&doc, &table), &origin, &REGISTRY).map_err(|e| match e {
        Deser::Toml(e) => toml_error(&with, &doc, &e, false),
        Deser::Invalid(invalid) => ScenarioError::Invalid { origin: with, line: None, invalid },
        Deser::Write(m) => panic!("{m}"),
    })
}

/// The scenario in full (its derived keys too), or the message.
fn shown(r: Result<Scenario, ScenarioError>) -> String {
    match r {
        Ok(s) => format!("{s:?}"),
        Err(e) => format!("error: {e}"),
    }
}

fn ov(pairs: &[(&str, &str)]) -> Vec<(String, String)> {
    pairs.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect()
}

#[test]
fn a_template_gives_the_scenario_and_the_message_of_loading_for_every_builtin() {
    let sets = [
        ov(&[]),
        ov(&[("sim.seed", "7")]),
        ov(&[("sim.seed", "7"), ("sim.duration_s", "30"), ("sim.n_sub", "8")]),
        ov(&[("meta.controller", "pid"), ("sim.seed", "12345678901")]),
        // Invalid until the last override (a template's base may be).
        ov(&[("sim.dt_s", "-1"), ("sim.seed", "5"), ("sim.dt_s", "0.0005")]),
        // Bad ones: a range, a type, an unknown key, an unknown system,
        // an override that is no key, a table set to a value.
        ov(&[("sim.seed", "3"), ("sim.dt_s", "-1")]),
        ov(&[("sim.n_sub", "2.5")]),
        ov(&[("sim.seed", "3"), ("plant.no_such_key", "1")]),
        ov(&[("meta.system", "no-such-system")]),
        ov(&[("meta.controller", "no-such-controller")]),
        ov(&[("sim.seed", "3"), ("sim.dt_s.x", "1")]),
        ov(&[("sim", "1")]),
        // Keys of one system (for the other: unknown keys): a kind, an
        // array, an integer, a string, each valid and not.
        ov(&[("controller.design.gaps_mm", "[2, 4.5, 6]"), ("sensor.adc_bits", "12")]),
        ov(&[("controller.design.method", "no-such-method")]),
        ov(&[("controller.design.gaps_mm", "[2, \"x\"]")]),
        ov(&[("plant.x.encoder_on", "motor"), ("plant.loads", "[]")]),
        ov(&[("plant.x.encoder_on", "nowhere")]),
        ov(&[("plant.x.dac_bits", "-3")]),
    ];
    let mut errors = 0;
    for (name, _) in REGISTRY.builtins() {
        for set in &sets {
            let want = shown(reference(name, set));
            errors += usize::from(want.starts_with("error: "));
            assert_eq!(shown(neuroctl_systems::load(name, set)), want, "{name} {set:?}: load");
            // Any split of the overrides between the template and the
            // instance, and a template instantiated more than once.
            for k in 0..=set.len() {
                let (base, extra) = set.split_at(k);
                match neuroctl_systems::template(name, base) {
                    Ok(t) => {
                        assert_eq!(shown(t.instantiate(extra)), want, "{name} {base:?} + {extra:?}");
                        assert_eq!(shown(t.instantiate(extra)), want, "{name} {base:?} + {extra:?}, again");
                    }
                    Err(e) => assert_eq!(format!("error: {e}"), want, "{name} {base:?}: template"),
                }
            }
        }
    }
    assert!(errors >= 6 * REGISTRY.builtins().count(), "the bad overrides were refused ({errors})");
}

#[test]
fn the_resolved_table_is_the_resolved_text_parsed() {
    let (mut checked, mut expected) = (0, 0);
    for (name, _) in REGISTRY.builtins() {
        // A 30 s run must load unless the scenario's reference outlasts it
        // (the staircases, the long runs).
        let own_s = neuroctl_systems::load(name, &[]).unwrap().sim().duration_s;
        expected += 1 + usize::from(own_s <= 30.0);
        for set in [ov(&[]), ov(&[("sim.seed", "18446744073709551615"), ("sim.duration_s", "30")])] {
            let Ok(s) = neuroctl_systems::load(name, &set) else { continue };
            checked += 1;
            let text: toml::Table = s.body_toml().unwrap().parse().unwrap();
            // The same values, bit for bit (floats as their bits: NaN
            // is not equal to itself).
            assert_eq!(format!("{:?}", s.resolved_table()), format!("{text:?}"), "{name} {set:?}");
            assert_eq!(s.resolved_table(), text, "{name} {set:?}");
        }
    }
    assert!(checked >= expected && expected > REGISTRY.builtins().count(), "{checked} of {expected} scenarios checked");
}

#[test]
fn a_file_error_points_at_its_line_through_the_template() {
    // The file's own errors (a range, a type) keep its line, with or
    // without overrides, as loading gave them.
    let text = REGISTRY.builtin("maglev-positioning").unwrap();
    let line = text.lines().position(|l| l.starts_with("dt_s")).unwrap() + 1;
    for (bad, column) in [("dt_s = -1.0", false), ("dt_s = \"x\"", true)] {
        let text = text.replacen("dt_s = 0.001", bad, 1);
        let e = ScenarioTemplate::parse(&REGISTRY, "f.toml", &text, &[]).unwrap_err().to_string();
        assert!(e.starts_with(&format!("f.toml, line {line}")), "{e}");
        assert_eq!(e.contains("column"), column, "{e}");
        for set in [ov(&[]), ov(&[("sim.seed", "2")])] {
            assert_eq!(Scenario::parse(&REGISTRY, "f.toml", &text, &set).unwrap_err().to_string(), e);
        }
    }
}
