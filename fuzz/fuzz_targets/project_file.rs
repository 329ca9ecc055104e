//! Any text as a `srtr.toml`: an error with a location or a project, never a
//! panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let path = std::path::Path::new("srtr.toml");
        let first = srtr_core::project::parse(path, text);
        // The gate and the server read every error; the first is the same.
        let all = srtr_core::project::parse_all(path, text);
        assert_eq!(first.is_ok(), all.is_ok());
    }
});
