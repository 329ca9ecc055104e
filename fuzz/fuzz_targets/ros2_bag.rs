//! Any bytes as a rosbag2 folder: `metadata.yaml` and its storage files
//! together, read as `srtr trace info` and `srtr trace map` read them (open,
//! summaries, each topic's definition resolved and a field compiled, a few
//! messages decoded): an error or data, never a panic, a hang or an
//! allocation the input does not pay for.
//!
//! The input is parts joined by [`SEPARATOR`]: the first is `metadata.yaml`,
//! each further one a storage file `fN.mcap` (first byte even) or `fN.db3`
//! (odd), that first byte dropped. `seeds/ros2_bag/` holds a real MCAP bag
//! and a `.db3` bag in this form.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use srtr_core::trace::{Definitions, Extractor, Recording, parse_field_path};

/// What separates the parts of an input.
const SEPARATOR: &[u8] = b"\n\0srtr-file\0\n";

/// At most this many storage files are written.
const MAX_FILES: usize = 8;

fn split(data: &[u8]) -> Vec<&[u8]> {
    let mut parts = Vec::new();
    let mut rest = data;
    while let Some(at) = rest
        .windows(SEPARATOR.len())
        .position(|window| window == SEPARATOR)
    {
        parts.push(&rest[..at]);
        rest = &rest[at + SEPARATOR.len()..];
    }
    parts.push(rest);
    parts
}

fn read(folder: &Path) {
    // No cache folder: a file-compressed storage file is an error, not a
    // decompression onto the disk.
    let Ok(mut recording) = Recording::open_with_cache(folder, None) else {
        return;
    };
    let _ = recording.start_time();
    let _ = recording.summaries();
    let topics = recording.topics().to_vec();
    for (index, topic) in topics.iter().enumerate().take(16) {
        let mut definitions = Definitions::new();
        if let Some((encoding, text)) = topic.definition.as_deref() {
            let _ = definitions.add_schema(&topic.type_name, encoding, text);
        }
        let ty = definitions.resolve(&topic.type_name).ok();
        // The first field of the type, as a mapping would name it.
        let extractor = ty.as_ref().and_then(|ty| {
            let field = ty.fields.first()?;
            let path = parse_field_path(&field.name).ok()?;
            Extractor::new(ty, &[path]).ok()
        });
        let Ok(messages) = recording.messages(index) else {
            continue;
        };
        for message in messages.iter().take(4) {
            if let Ok(data) = recording.data(&topic.name, message)
                && let Some(extractor) = &extractor
            {
                let _ = extractor.extract(data);
            }
        }
    }
}

fuzz_target!(|data: &[u8]| {
    let folder = std::env::temp_dir().join(format!("srtr-fuzz-bag-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&folder);
    if std::fs::create_dir_all(&folder).is_err() {
        return;
    }
    let parts = split(data);
    let written = std::fs::write(folder.join("metadata.yaml"), parts[0]).is_ok()
        && parts[1..]
            .iter()
            .take(MAX_FILES)
            .enumerate()
            .all(|(number, part)| {
                let (extension, bytes) = match part.split_first() {
                    Some((first, bytes)) if first % 2 == 1 => ("db3", bytes),
                    Some((_, bytes)) => ("mcap", bytes),
                    None => ("mcap", &[][..]),
                };
                std::fs::write(folder.join(format!("f{number}.{extension}")), bytes).is_ok()
            });
    if written {
        read(&folder);
    }
});
