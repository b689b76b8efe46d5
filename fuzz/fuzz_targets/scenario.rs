//! The scenario parser and validation never panic, hang or abort: arbitrary
//! text (plus, from the same bytes, a `--set` override of two built-ins)
//! either loads or is rejected with a one-line message without control
//! characters (issue 18).
#![no_main]

use libfuzzer_sys::fuzz_target;
use neuroctl_sim::Scenario;

/// A rejection is one line, its control characters escaped.
fn one_line<T>(r: Result<T, neuroctl_sim::error::ScenarioError>) {
    if let Err(e) = r {
        let m = e.to_string();
        assert!(!m.chars().any(char::is_control), "a control character in: {m:?}");
    }
}

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    one_line(Scenario::parse(&neuroctl_systems::REGISTRY, "fuzz", &text, &[]));
    // The same bytes as an override of a real scenario: `KEY=VALUE`.
    if let Some((k, v)) = text.split_once('=') {
        let ov = [(k.to_string(), v.to_string())];
        for name in ["maglev-sine-10hz", "xy-window"] {
            let base = neuroctl_systems::REGISTRY.builtin(name).unwrap();
            one_line(Scenario::parse(&neuroctl_systems::REGISTRY, "fuzz", base, &ov));
        }
    }
});
