//! A fleet file, any bytes, through what `rpf check` does: `check_str`, every diagnostic
//! rendered, and for an accepted fleet its radio budgets. A fleet comes out exactly when
//! there is no error, every span lies on the text's character boundaries, and an accepted
//! fleet holds no NaN or infinity. Seeds: `fleet.toml` and `tests/fleet-broken/*.toml`.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rpf_fleet::{budget, check_str};

fuzz_target!(|bytes: &[u8]| {
    let Ok(text) = std::str::from_utf8(bytes) else { return };
    let c = check_str(text, "fuzz.toml");
    let d = &c.diagnostics;
    assert_eq!(c.fleet.is_some(), !d.has_errors());
    for item in &d.items {
        let s = &item.span;
        assert!(s.start <= s.end && s.end <= text.len(), "{item:?}");
        assert!(text.is_char_boundary(s.start) && text.is_char_boundary(s.end), "{item:?}");
        let _ = (d.render(item), d.position(item));
    }
    if let Some(fleet) = &c.fleet {
        let all = format!("{fleet:?}");
        let word = |c: char| c.is_alphanumeric() || c == '_' || c == '"';
        for bad in ["NaN", "inf"] {
            for (i, _) in all.match_indices(bad) {
                let alone = !all[..i].ends_with(word) && !all[i + bad.len()..].starts_with(word);
                assert!(!alone, "an accepted fleet holds {bad}: {all}");
            }
        }
        for i in 0..fleet.radios.len() {
            let l = budget::load(fleet, i);
            assert!(l.total().is_finite(), "{l:?}");
            let _ = budget::drones_that_fit(fleet, i);
        }
    }
});
