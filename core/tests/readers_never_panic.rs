//! The readers of untrusted input — JSON Lines traces and project files —
//! end in a value or an error for any input, never a panic (the in-tree
//! counterpart of the cargo-fuzz targets in `fuzz/`). MCAP has its own
//! property tests in `core/src/trace/mcap.rs`.

use std::path::Path;

use proptest::prelude::*;

const TRACE: &str = include_str!("../../samples/fig3/traces/run1.jsonl");
const PROJECT: &str = include_str!("../../samples/fig3/srtr.toml");

/// A valid text with a few bytes replaced, inserted or cut off.
fn mutated(base: &'static str) -> impl Strategy<Value = String> {
    (
        proptest::collection::vec((0..base.len(), any::<u8>(), 0..3u8), 0..6),
        0..=base.len(),
    )
        .prop_map(move |(edits, cut)| {
            let mut bytes = base.as_bytes()[..cut].to_vec();
            for (at, byte, kind) in edits {
                let at = at.min(bytes.len());
                match kind {
                    0 if at < bytes.len() => bytes[at] = byte,
                    1 => bytes.insert(at, byte),
                    _ if at < bytes.len() => {
                        bytes.remove(at);
                    }
                    _ => {}
                }
            }
            String::from_utf8_lossy(&bytes).into_owned()
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, .. ProptestConfig::default() })]

    #[test]
    fn jsonl_traces_never_panic(text in mutated(TRACE)) {
        let _ = srtr_core::trace::parse_jsonl(Path::new("run1.jsonl"), &text);
    }

    #[test]
    fn jsonl_of_random_text_never_panics(text in "\\PC{0,200}") {
        let _ = srtr_core::trace::parse_jsonl(Path::new("random.jsonl"), &text);
    }

    #[test]
    fn project_files_never_panic(text in mutated(PROJECT)) {
        if let Err(error) = srtr_core::project::parse(Path::new("srtr.toml"), &text) {
            // Every error that has a place names a line.
            prop_assert!(error.span.is_none() || error.line_col.is_some(), "{error:?}");
        }
    }
}
