//! Any text as a `srtr.toml`: an error with a location or a project, never a
//! panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = srtr_core::project::parse(std::path::Path::new("srtr.toml"), text);
    }
});
