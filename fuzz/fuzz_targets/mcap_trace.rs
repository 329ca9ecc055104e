//! Any bytes as an MCAP trace, through both readers: an error or a trace,
//! never a panic.
#![no_main]

use std::io::Write;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = std::env::temp_dir().join(format!("srtr-fuzz-{}.mcap", std::process::id()));
    if let Ok(mut file) = std::fs::File::create(&path) {
        if file.write_all(data).is_ok() {
            let _ = srtr_core::trace::read_mcap(&path, None);
            if let Ok(mut trace) = srtr_core::trace::McapTrace::open(&path, None) {
                for t in 0..4 {
                    let _ = trace.get(t);
                }
            }
        }
    }
});
