//! Benchmarks that drive the server in process over a pipe, as an editor
//! does, against the targets:
//!
//! - semantic tokens (full) of a 10,000-line machine ≤ 20 ms median;
//! - a keystroke in a 1,000-line machine to its published diagnostics
//!   ≤ 30 ms median;
//! - the residual hover at any t of a 1,000,000-element MCAP trace
//!   ≤ 10 ms median (each hover after selecting a random timestep).
//!
//! - completion in a 10,000-line machine ≤ 10 ms median (at the end of
//!   its transition, where the scan of the text before the cursor is
//!   longest);
//! - the state graph of the paper's attacker (6 states) as SVG through
//!   `srtr.stateGraph` ≤ 50 ms median.
//!
//! - opening 5,000 machines (5,000 `didOpen`s, to the last one's
//!   diagnostics) ≤ 1 s in all, in a folder with a project and without;
//! - `workspace/symbol` with an empty query over those 5,000 machines
//!   ≤ 50 ms median (the answer is capped).
//!
//! `cargo bench -p srtr-lsp --bench server`. Times include the JSON-RPC
//! round trip (serialization, the pipe, deserialization) of this client.

#[path = "../../core/benches/fixtures/mod.rs"]
mod fixtures;
#[path = "../tests/support/mod.rs"]
mod support;

use std::time::{Duration, Instant};

use fixtures::report;
use serde_json::{Value, json};
use srtr_core::trace::{TraceFormat, TraceWriter};
use support::{TestClient, full_capabilities, uri};
use tokio::io::{DuplexStream, ReadHalf, WriteHalf};

type Client = TestClient<ReadHalf<DuplexStream>, WriteHalf<DuplexStream>>;

const FIG3: &str = include_str!("../../samples/fig3/attacker.rsm");

fn start() -> Client {
    let (client_end, server_end) = tokio::io::duplex(1 << 24);
    let (server_read, server_write) = tokio::io::split(server_end);
    tokio::spawn(srtr_lsp::serve(server_read, server_write));
    let (read, write) = tokio::io::split(client_end);
    TestClient::new(read, write)
}

async fn semantic_tokens(dir: &std::path::Path) {
    let text = fixtures::generated_machine(10_000);
    let lines = text.lines().count();
    // The handler alone, without the protocol.
    let doc = srtr_lsp::document::Document::open(
        uri(&dir.join("big.rsm")).parse().expect("a URI"),
        Some("rsm"),
        1,
        text.clone(),
    );
    let samples = (0..40)
        .map(|_| {
            let start = Instant::now();
            std::hint::black_box(srtr_lsp::handlers::semantic_tokens::encode(&doc, None));
            start.elapsed()
        })
        .collect();
    report(
        &format!("semantic tokens, encoding alone, {lines} lines"),
        samples,
        Duration::from_millis(20),
    );
    let mut client = start();
    client.initialize(full_capabilities(), dir).await;
    let uri = client.open_text(&dir.join("big.rsm"), "rsm", &text).await;
    let params = json!({ "textDocument": { "uri": uri } });
    let first = client
        .request("textDocument/semanticTokens/full", params.clone())
        .await;
    let tokens = first["data"].as_array().map_or(0, |d| d.len() / 5);
    let mut samples = Vec::new();
    for _ in 0..40 {
        let start = Instant::now();
        let result = client
            .request("textDocument/semanticTokens/full", params.clone())
            .await;
        samples.push(start.elapsed());
        assert!(result["data"].is_array());
        client.forget();
    }
    report(
        &format!("semantic tokens, full, {lines} lines ({tokens} tokens)"),
        samples,
        Duration::from_millis(20),
    );
    client.shutdown().await;
}

async fn keystroke(dir: &std::path::Path) {
    let text = fixtures::generated_machine(1_000);
    let lines = text.lines().count();
    let mut client = start();
    client.initialize(full_capabilities(), dir).await;
    let uri = client.open_text(&dir.join("keys.rsm"), "rsm", &text).await;
    client.diagnostics_of(&uri, 1).await;
    // Type into the value of the first parameter: `80` → `801` → `80`, ...
    let offset = text.find("= 80").expect("a parameter") + 4;
    let line = text[..offset].matches('\n').count();
    let character = offset - text[..offset].rfind('\n').map_or(0, |i| i + 1);
    let mut samples = Vec::new();
    for version in 2..82i64 {
        let change = if version % 2 == 0 {
            json!({ "range": { "start": { "line": line, "character": character }, "end": { "line": line, "character": character } }, "text": "1" })
        } else {
            json!({ "range": { "start": { "line": line, "character": character }, "end": { "line": line, "character": character + 1 } }, "text": "" })
        };
        let start = Instant::now();
        client
            .notify(
                "textDocument/didChange",
                json!({ "textDocument": { "uri": uri, "version": version }, "contentChanges": [change] }),
            )
            .await;
        client.diagnostics_of(&uri, version).await;
        samples.push(start.elapsed());
        client.forget();
    }
    report(
        &format!("keystroke to published diagnostics, {lines} lines"),
        samples,
        Duration::from_millis(30),
    );
    client.shutdown().await;
}

async fn residual_hover(dir: &std::path::Path) {
    const ELEMENTS: u64 = 1_000_000;
    let project = dir.join("hover");
    std::fs::create_dir_all(&project).expect("creates");
    std::fs::write(project.join("attacker.rsm"), FIG3).expect("writes");
    let trace = project.join("long.mcap");
    let started = Instant::now();
    let mut writer = TraceWriter::create(&trace, TraceFormat::Mcap, None, None).expect("creates");
    for t in 0..ELEMENTS {
        writer.write(&fixtures::element(t)).expect("writes");
    }
    writer.finish().expect("finishes");
    println!(
        "wrote a {ELEMENTS}-element MCAP trace in {:.1?} ({:.0} MB)",
        started.elapsed(),
        std::fs::metadata(&trace).expect("written").len() as f64 / 1e6
    );
    std::fs::write(
        project.join("srtr.toml"),
        "machine = \"attacker.rsm\"\n\n[traces]\nlong = \"long.mcap\"\n\n[[corrections]]\ntrace = \"long\"\nt = 300\nexpect = \"KICK\"\n",
    )
    .expect("writes");
    let mut client = start();
    client.initialize(full_capabilities(), &project).await;
    let machine = client.open(&project.join("attacker.rsm"), "rsm").await;
    client.diagnostics(&uri(&project.join("srtr.toml"))).await;
    let offset = FIG3.find("return KICK").expect("there");
    let line = FIG3[..offset].matches('\n').count();
    let hover =
        json!({ "textDocument": { "uri": machine }, "position": { "line": line, "character": 8 } });
    let mut random = 0x9E37_79B9_7F4A_7C15u64;
    let (mut cold, mut warm, mut selects) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..60 {
        random ^= random << 13;
        random ^= random >> 7;
        random ^= random << 17;
        let t = random % ELEMENTS;
        let start_select = Instant::now();
        client
            .request(
                "workspace/executeCommand",
                json!({ "command": "srtr.selectTimestep", "arguments": [{ "uri": machine, "trace": "long", "t": t }] }),
            )
            .await;
        let select_time = start_select.elapsed();
        client.forget();
        let start = Instant::now();
        let result: Value = client.request("textDocument/hover", hover.clone()).await;
        cold.push(start.elapsed());
        selects.push(select_time + start.elapsed());
        assert!(
            result["contents"]["value"]
                .as_str()
                .is_some_and(|m| m.contains(&format!("long t={t}"))),
            "{result}"
        );
        let start = Instant::now();
        client.request("textDocument/hover", hover.clone()).await;
        warm.push(start.elapsed());
    }
    report(
        "select a random t, then hover (1M MCAP)",
        selects,
        Duration::from_millis(10),
    );
    report(
        "residual hover after selecting a random t (1M MCAP)",
        cold,
        Duration::from_millis(10),
    );
    report(
        "residual hover again at the same t",
        warm,
        Duration::from_millis(10),
    );
    client.shutdown().await;
}

async fn completion(dir: &std::path::Path) {
    let text = fixtures::generated_machine(10_000);
    let lines = text.lines().count();
    // Core's completion alone, without the protocol.
    let analysis = srtr_core::check::analyze(&text);
    let at = text.rfind("return ").expect("a return") + "return ".len();
    let cx = srtr_core::ide::completion::CompletionContext {
        source: &text,
        analysis: &analysis,
        repairability: None,
        moment: None,
    };
    let samples = (0..40)
        .map(|_| {
            let start = Instant::now();
            std::hint::black_box(srtr_core::ide::completion::complete(&cx, at));
            start.elapsed()
        })
        .collect();
    report(
        &format!("completion, core alone, {lines} lines"),
        samples,
        Duration::from_millis(10),
    );
    let mut client = start();
    client.initialize(full_capabilities(), dir).await;
    let uri = client
        .open_text(&dir.join("complete.rsm"), "rsm", &text)
        .await;
    client.diagnostics_of(&uri, 1).await;
    // After the last `return` of the transition: the states come.
    let offset = text.rfind("return ").expect("a return") + "return ".len();
    let line = text[..offset].matches('\n').count();
    let character = offset - text[..offset].rfind('\n').map_or(0, |i| i + 1);
    let params = json!({ "textDocument": { "uri": uri }, "position": { "line": line, "character": character } });
    let mut samples = Vec::new();
    let mut items = 0;
    for _ in 0..40 {
        let start = Instant::now();
        let result = client
            .request("textDocument/completion", params.clone())
            .await;
        samples.push(start.elapsed());
        items = result["items"].as_array().map_or(0, Vec::len);
        client.forget();
    }
    assert!(items > 0, "no completions");
    report(
        &format!("completion, {lines} lines ({items} items)"),
        samples,
        Duration::from_millis(10),
    );
    client.shutdown().await;
}

async fn state_graph(dir: &std::path::Path) {
    let project = dir.join("graph");
    std::fs::create_dir_all(&project).expect("creates");
    let path = project.join("attacker.rsm");
    let text = include_str!("../../samples/attacker/attacker.rsm");
    let mut client = start();
    client.initialize(full_capabilities(), &project).await;
    let uri = client.open_text(&path, "rsm", text).await;
    client.diagnostics_of(&uri, 1).await;
    let params = json!({ "command": "srtr.stateGraph", "arguments": [{ "uri": uri }] });
    let mut samples = Vec::new();
    for _ in 0..40 {
        let start = Instant::now();
        let result = client
            .request("workspace/executeCommand", params.clone())
            .await;
        samples.push(start.elapsed());
        assert!(result["svg"].is_string(), "{result}");
        client.forget();
    }
    report(
        "state graph of the attacker (6 states) as SVG",
        samples,
        Duration::from_millis(50),
    );
    client.shutdown().await;
}

/// 5,000 `didOpen`s of small machines, timed to the diagnostics of the
/// last (three servers, each started afresh); then `workspace/symbol` with
/// an empty query and with a short one.
async fn many_files(dir: &std::path::Path) {
    const FILES: usize = 5_000;
    const RUNS: usize = 3;
    for with_project in [false, true] {
        let folder = dir.join(if with_project { "many-project" } else { "many" });
        std::fs::create_dir_all(&folder).expect("creates");
        if with_project {
            std::fs::write(folder.join("attacker.rsm"), FIG3).expect("writes");
            std::fs::write(folder.join("srtr.toml"), "machine = \"attacker.rsm\"\n")
                .expect("writes");
        }
        let texts: Vec<String> = (0..FILES)
            .map(|i| FIG3.replace("machine Attacker", &format!("machine Attacker{i}")))
            .collect();
        let mut samples = Vec::new();
        for run in 0..RUNS {
            let mut client = start();
            client.initialize(full_capabilities(), &folder).await;
            let started = Instant::now();
            let mut last = String::new();
            for (i, text) in texts.iter().enumerate() {
                last = client
                    .open_text(&folder.join(format!("m{i}.rsm")), "rsm", text)
                    .await;
            }
            client.diagnostics_of(&last, 1).await;
            samples.push(started.elapsed());
            client.forget();
            if with_project || run + 1 < RUNS {
                client.shutdown().await;
                continue;
            }
            for (query, target) in [("", 50), ("kick", 50)] {
                let mut samples = Vec::new();
                let mut count = 0;
                for _ in 0..10 {
                    let start = Instant::now();
                    let result = client
                        .request("workspace/symbol", json!({ "query": query }))
                        .await;
                    samples.push(start.elapsed());
                    count = result.as_array().map_or(0, Vec::len);
                }
                report(
                    &format!("workspace/symbol `{query}` over {FILES} machines ({count} symbols)"),
                    samples,
                    Duration::from_millis(target),
                );
            }
            client.shutdown().await;
        }
        report(
            &format!(
                "open {FILES} machines, to the last one's diagnostics{}",
                if with_project {
                    " (in a project's folder)"
                } else {
                    ""
                }
            ),
            samples,
            Duration::from_secs(1),
        );
    }
}

fn main() {
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .expect("a runtime");
    let dir = tempfile::tempdir().expect("a temporary directory");
    let dir = dir.path().canonicalize().expect("canonical");
    // `cargo bench -p srtr-lsp --bench server -- tokens` runs only the
    // benchmarks whose name contains an argument (`tokens`, `keystroke`,
    // `hover`, `completion`, `graph`, `files`); flags cargo passes (`--bench`) are ignored.
    let filters: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let wanted =
        |name: &str| filters.is_empty() || filters.iter().any(|f| name.contains(f.as_str()));
    runtime.block_on(async {
        if wanted("tokens") {
            semantic_tokens(&dir).await;
        }
        if wanted("keystroke") {
            keystroke(&dir).await;
        }
        if wanted("hover") {
            residual_hover(&dir).await;
        }
        if wanted("completion") {
            completion(&dir).await;
        }
        if wanted("graph") {
            state_graph(&dir).await;
        }
        if wanted("files") {
            many_files(&dir).await;
        }
    });
}
