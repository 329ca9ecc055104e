//! Any text as a ROS 2 schema in both encodings (`ros2msg`, `ros2idl`),
//! then resolved: a type or an error, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use srtr_core::trace::Definitions;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        for encoding in ["ros2msg", "ros2idl"] {
            let mut definitions = Definitions::new();
            if definitions
                .add_schema("pkg/msg/Fuzz", encoding, text)
                .is_ok()
            {
                let _ = definitions.missing();
                let _ = definitions.resolve("pkg/msg/Fuzz");
            }
        }
    }
});
