//! The server (`srtr lsp`, the binary) on a file-compressed ROS 2 bag
//! (`ros2 bag record --compression-mode file`): `samples/ros2` with its
//! `run1.mcap` as `run1.mcap.zstd` answers as the uncompressed sample
//! does, its copy decompressed into the cache folder the server's
//! environment names (never the user's).

#[path = "common/lsp.rs"]
mod lsp;
#[path = "../lsp/tests/support/mod.rs"]
mod support;

use std::path::Path;
use std::process::Stdio;

use serde_json::{Value, json};
use support::{copy_of, full_capabilities, uri};

/// The lens titles and the timestep list of the sample at `root`, from a
/// server whose cache folder is `cache`.
async fn answers(root: &Path, cache: &Path) -> (Vec<Value>, Value) {
    let (_child, mut client) = lsp::start_with(Stdio::null(), &[("XDG_CACHE_HOME", cache)]);
    client.initialize(full_capabilities(), root).await;
    let machine = client.open(&root.join("attacker.rsm"), "rsm").await;
    client.diagnostics(&uri(&root.join("srtr.toml"))).await;
    let lenses = client
        .request(
            "textDocument/codeLens",
            json!({ "textDocument": { "uri": machine } }),
        )
        .await;
    let listing = client
        .request(
            "workspace/executeCommand",
            json!({ "command": "srtr.listTimesteps", "arguments": [{ "uri": machine }] }),
        )
        .await;
    let titles = lenses
        .as_array()
        .expect("lenses")
        .iter()
        .map(|l| l["command"]["title"].clone())
        .collect();
    (titles, listing)
}

#[tokio::test]
async fn a_file_compressed_bag_answers_as_the_uncompressed_one() {
    let (_plain_dir, plain) = copy_of("samples/ros2");
    let (_dir, root) = copy_of("samples/ros2");
    let bag = root.join("bags/run1");
    let mcap = std::fs::read(bag.join("run1.mcap")).expect("reads");
    let compressed = zstd::encode_all(&mcap[..], 3).expect("compresses");
    std::fs::write(bag.join("run1.mcap.zstd"), compressed).expect("writes");
    std::fs::remove_file(bag.join("run1.mcap")).expect("removes");
    let metadata = std::fs::read_to_string(bag.join("metadata.yaml")).expect("reads");
    let metadata = metadata
        .replace("compression_format: ''", "compression_format: zstd")
        .replace("compression_mode: ''", "compression_mode: file")
        .replace("run1.mcap", "run1.mcap.zstd");
    std::fs::write(bag.join("metadata.yaml"), metadata).expect("writes");

    let cache = root.join("cache");
    let (titles, listing) = answers(&root, &cache).await;
    let (plain_titles, plain_listing) = answers(&plain, &plain.join("cache")).await;
    assert_eq!(titles[0], "run1 t=5: GOTO → GOTO, expected KICK ✗");
    assert_eq!(titles, plain_titles);
    assert_eq!(listing, plain_listing);
    let copies: Vec<_> = std::fs::read_dir(cache.join("srtr/rosbag2"))
        .expect("the cache folder")
        .map(|entry| entry.expect("an entry").file_name())
        .collect();
    assert_eq!(copies.len(), 1, "{copies:?}");
    assert!(!plain.join("cache").exists(), "nothing cached uncompressed");
}
