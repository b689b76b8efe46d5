//! The scenario parser and validation never panic: arbitrary text (plus,
//! from the same bytes, a `--set` override) either loads or is rejected with
//! an error.
#![no_main]

use libfuzzer_sys::fuzz_target;
use neuroctl_sim::Scenario;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let _ = Scenario::parse("fuzz", &text, &[]);
    // The same bytes as an override of a real scenario: `KEY=VALUE`.
    if let Some((k, v)) = text.split_once('=') {
        let base = neuroctl_sim::builtin::get("maglev-sine-10hz").unwrap();
        let _ = Scenario::parse("fuzz", base, &[(k.to_string(), v.to_string())]);
        let base = neuroctl_sim::builtin::get("xy-window").unwrap();
        let _ = Scenario::parse("fuzz", base, &[(k.to_string(), v.to_string())]);
    }
});
