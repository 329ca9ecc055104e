//! The readers of untrusted input — JSON Lines traces, project files, ROS 2
//! recordings (the sample's, mutated) and the ROS 2 parameters files of
//! `[deploy]` —
//! end in a value or an error for any input, never a panic (the in-tree
//! counterpart of the cargo-fuzz targets in `fuzz/`). MCAP has its own
//! property tests in `core/src/trace/mcap.rs`.

use std::path::Path;

use proptest::prelude::*;

const TRACE: &str = include_str!("../../samples/fig3/traces/run1.jsonl");
const PROJECT: &str = include_str!("../../samples/fig3/srtr.toml");
const DEPLOY_PROJECT: &str = include_str!("../../tests/fixtures/deploy/srtr.toml");
const PARAMETERS: &str = include_str!("../../tests/fixtures/deploy/config/attacker.yaml");
const MACHINE: &str = include_str!("../../tests/fixtures/deploy/attacker.rsm");

/// The parameters file `text` bound to the fixture's machine and checked:
/// every span on a character boundary of its text, every rewrite applied.
fn bind_and_rewrite(text: &str) -> Result<(), TestCaseError> {
    let project = srtr_core::project::parse(Path::new("srtr.toml"), DEPLOY_PROJECT)
        .expect("the fixture parses");
    let machine = srtr_core::analyze(MACHINE).machine.expect("a machine");
    let file =
        srtr_core::deploy::ParamsFile::parse(Path::new("config/attacker.yaml"), text.to_owned());
    let check = srtr_core::deploy::check(&project, &file, Some((&machine, MACHINE)));
    for d in &check.file {
        prop_assert!(text.get(d.span.range()).is_some(), "{d:?}");
    }
    if let Ok(binding) = srtr_core::deploy::bind(&project, &machine, &file) {
        let values: Vec<_> = binding
            .bound
            .iter()
            .map(|b| (b.param, b.value + 1.5))
            .collect();
        if let Ok(edits) = binding.edits(&file, &values) {
            let _ = srtr_core::edit::apply(text, &edits);
        }
    }
    Ok(())
}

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

const BAG: &[u8] = include_bytes!("../../samples/ros2/bags/run1/run1.mcap");
const BAG_PROJECT: &str = include_str!("../../samples/ros2/srtr.toml");

/// The sample recording with `edits` (offset, byte) applied and cut to
/// `keep` bytes, opened with the sample's mapping and walked element by
/// element: an error is fine, a panic is not.
fn open_and_walk_bag(edits: &[(usize, u8)], keep: usize) {
    let mut bytes = BAG.to_vec();
    for &(at, byte) in edits {
        let at = at % bytes.len();
        bytes[at] = byte;
    }
    bytes.truncate(keep.max(1));
    let dir = tempfile::tempdir().expect("a temporary folder");
    let path = dir.path().join("run1.mcap");
    std::fs::write(&path, &bytes).expect("writes");
    let project = srtr_core::project::parse(Path::new("srtr.toml"), BAG_PROJECT)
        .expect("the sample's project parses");
    let mapping = project.traces[0].ros.as_ref().expect("a mapping");
    if let Ok(mut trace) = srtr_core::trace::TraceFile::open_ros(&path, mapping, &[]) {
        for t in 0..12 {
            let _ = trace.get(t);
        }
        let _ = trace.t_at_time(4.5);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, .. ProptestConfig::default() })]

    #[test]
    fn ros_2_recordings_never_panic(
        edits in proptest::collection::vec((0usize..BAG.len(), any::<u8>()), 0..8),
        keep in (BAG.len() / 2)..=BAG.len(),
    ) {
        open_and_walk_bag(&edits, keep);
    }

    #[test]
    fn jsonl_traces_never_panic(text in mutated(TRACE)) {
        let _ = srtr_core::trace::parse_jsonl(Path::new("run1.jsonl"), &text);
    }

    #[test]
    fn jsonl_of_random_text_never_panics(text in "\\PC{0,200}") {
        let _ = srtr_core::trace::parse_jsonl(Path::new("random.jsonl"), &text);
    }

    #[test]
    fn parameter_files_never_panic(text in mutated(PARAMETERS)) {
        bind_and_rewrite(&text)?;
    }

    #[test]
    fn yaml_of_random_text_never_panics(text in "\\PC{0,200}") {
        if let Err(error) = srtr_core::yaml::parse(&text) {
            prop_assert!(text.get(error.span.range()).is_some(), "{error:?}");
        }
        bind_and_rewrite(&text)?;
    }

    #[test]
    fn project_files_never_panic(text in mutated(PROJECT)) {
        if let Err(error) = srtr_core::project::parse(Path::new("srtr.toml"), &text) {
            // Every error that has a place names a line.
            prop_assert!(error.span.is_none() || error.line_col.is_some(), "{error:?}");
        }
    }
}
