//! Any bytes as a JSON Lines trace: an error or a trace, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = srtr_core::trace::parse_jsonl(std::path::Path::new("fuzz.jsonl"), text);
    }
});
