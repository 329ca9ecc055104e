//! `srtr lsp`, the binary, against a hostile client: malformed frames, an
//! oversized one, `exit` without `shutdown`, documents nested past the
//! limit. After each, the server still answers.

use std::process::Stdio;
use std::time::Duration;

use serde_json::{Value, json};
use tokio::process::Child;

use crate::lsp::Client;
use crate::support::{full_capabilities, uri};

/// The binary started on a copy of fig3, initialized, with the machine open.
async fn start(name: &str) -> (Child, Client, String, std::path::PathBuf) {
    let dir = crate::fig3(name);
    let (child, mut client) = crate::lsp::start(Stdio::piped());
    client.initialize(full_capabilities(), &dir).await;
    let machine = client.open(&dir.join("attacker.rsm"), "rsm").await;
    client.diagnostics_of(&machine, 1).await;
    (child, client, machine, dir)
}

/// The document symbols of `uri`: any answer shows the server is alive.
async fn still_answers(client: &mut Client, uri: &str) {
    let symbols = client
        .request(
            "textDocument/documentSymbol",
            json!({ "textDocument": { "uri": uri } }),
        )
        .await;
    assert_eq!(symbols[0]["name"], "Attacker", "{symbols}");
}

/// The exit status once stdin is closed or `exit` was sent, and stderr
/// (read while waiting, so that a full pipe cannot stall the server).
async fn finish(child: Child) -> (Option<i32>, String) {
    let output = tokio::time::timeout(Duration::from_secs(60), child.wait_with_output())
        .await
        .expect("the server exits")
        .expect("waits");
    (
        output.status.code(),
        String::from_utf8_lossy(&output.stderr).into_owned(),
    )
}

fn frame(body: &str) -> Vec<u8> {
    format!("Content-Length: {}\r\n\r\n{body}", body.len()).into_bytes()
}

#[tokio::test]
async fn malformed_frames_are_logged_and_skipped() {
    let (child, mut client, machine, _dir) = start("server_malformed").await;
    let bad: Vec<Vec<u8>> = vec![
        frame("{not json"),
        frame(r#"{"hello":"world"}"#),
        frame(""),
        b"Content-Length: nope\r\n\r\n".to_vec(),
        b"this is not a header\r\n\r\n".to_vec(),
        b"Content-Type: text/plain; charset=latin1\r\nContent-Length: 2\r\n\r\n{}".to_vec(),
        // A duplicate key (found by fuzzing): the transport ended the
        // session on it.
        frame(r#"{"jsonrpc":"2.0","id":34,"id":43,"method":"shutdown","params":null}"#),
        b"Content-Length: 3\r\n\r\n\"\xff\"".to_vec(),
    ];
    for frame in &bad {
        client.send_raw(frame).await;
        still_answers(&mut client, &machine).await;
    }
    // A response to no request decodes, and the transport drops it.
    client.send_raw(&frame(r#"{"jsonrpc":"2.0"}"#)).await;
    still_answers(&mut client, &machine).await;
    client.shutdown().await;
    let (code, stderr) = finish(child).await;
    assert_eq!(code, Some(0), "{stderr}");
    let skipped = stderr
        .lines()
        .filter(|l| l.contains("skipped message"))
        .count();
    assert_eq!(skipped, bad.len(), "{stderr}");
}

/// A frame whose `Content-Length` is missing, not a number, past 2^64, a
/// lie over the limit, or counts characters instead of bytes (too short) or
/// more than was sent (too long): the frame is skipped, and the next
/// request, sent while the client waits, is answered. Before, the rest of
/// the body was read as headers, and every later frame was skipped.
#[tokio::test]
async fn after_a_bad_length_the_next_request_is_answered() {
    let (child, mut client, machine, _dir) = start("server_resync").await;
    let body = r#"{"jsonrpc":"2.0","method":"$/note","params":{"text":"état über ünïcödé"}}"#;
    let bad: Vec<String> = vec![
        format!("X-Other: 1\r\n\r\n{body}"),
        format!("Content-Length: abc\r\n\r\n{body}"),
        format!("Content-Length: 18446744073709551616\r\n\r\n{body}"),
        format!("Content-Length: 100000000\r\n\r\n{body}"),
        format!("Content-Length: {}\r\n\r\n{body}", body.chars().count()),
        format!("Content-Length: {}\r\n\r\n{body}", body.len() + 40),
        format!("Content-Length: 1000000\r\n\r\n{body}"),
    ];
    for frame in &bad {
        client.send_raw(frame.as_bytes()).await;
        let answered = tokio::time::timeout(
            Duration::from_secs(10),
            still_answers(&mut client, &machine),
        )
        .await;
        assert!(answered.is_ok(), "no answer after {frame:?}");
    }
    client.shutdown().await;
    let (code, stderr) = finish(child).await;
    assert_eq!(code, Some(0), "{stderr}");
    let skipped = stderr
        .lines()
        .filter(|l| l.contains("skipped message"))
        .count();
    assert_eq!(skipped, bad.len(), "{stderr}");
}

#[tokio::test]
async fn an_oversized_frame_is_refused_not_buffered() {
    let (child, mut client, machine, _dir) = start("server_oversized").await;
    // 65 MiB declared and sent: skipped as it streams in.
    let length = 65 << 20;
    client
        .send_raw(format!("Content-Length: {length}\r\n\r\n").as_bytes())
        .await;
    let chunk = vec![b' '; 1 << 20];
    for _ in 0..65 {
        client.send_raw(&chunk).await;
    }
    still_answers(&mut client, &machine).await;
    // 10^12 declared: refused; what follows is skipped up to the next
    // frame's header, and here the input ends first.
    client
        .send_raw(b"Content-Length: 1000000000000\r\n\r\n{}")
        .await;
    drop(client);
    let (code, stderr) = finish(child).await;
    assert_eq!(code, Some(1), "no shutdown was asked for: {stderr}");
    assert!(stderr.contains("over the 64 MiB limit"), "{stderr}");
}

#[tokio::test]
async fn exit_without_shutdown_is_exit_status_1() {
    let (child, mut client, _machine, _dir) = start("server_exit").await;
    client.notify("exit", Value::Null).await;
    let (code, stderr) = finish(child).await;
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains("exited without asking to shut down"),
        "{stderr}"
    );
}

/// Documents nested to the limit and far past it: every feature answers,
/// and the server lives on.
#[tokio::test]
async fn documents_nested_past_the_limit_do_not_overflow_the_server() {
    let (child, mut client, machine, dir) = start("server_deep").await;
    for (name, n) in [("within.rsm", 9_900), ("past.rsm", 100_000)] {
        let path = dir.join(name);
        let text = format!(
            "machine Deep {{\n  states A, B;\n  input x: num;\n  param p = 1;\n  transition {{\n    if ({}x{} > p) {{ return B; }}\n    return A;\n  }}\n}}\n",
            "(".repeat(n),
            ")".repeat(n)
        );
        let deep = client.open_text(&path, "rsm", &text).await;
        let diagnostics = client.diagnostics_of(&deep, 1).await;
        let too_deep = diagnostics.iter().any(|d| d["code"] == "too-deep");
        assert_eq!(too_deep, n > 10_000, "{name}");
        let position = json!({ "line": 5, "character": 10 });
        for (method, params) in [
            (
                "textDocument/hover",
                json!({ "textDocument": { "uri": deep }, "position": position }),
            ),
            (
                "textDocument/semanticTokens/full",
                json!({ "textDocument": { "uri": deep } }),
            ),
            (
                "textDocument/foldingRange",
                json!({ "textDocument": { "uri": deep } }),
            ),
            (
                "textDocument/documentSymbol",
                json!({ "textDocument": { "uri": deep } }),
            ),
            (
                "textDocument/inlayHint",
                json!({ "textDocument": { "uri": deep }, "range": { "start": { "line": 0, "character": 0 }, "end": { "line": 9, "character": 0 } } }),
            ),
            (
                "textDocument/codeAction",
                json!({ "textDocument": { "uri": deep }, "range": { "start": position, "end": position }, "context": { "diagnostics": [] } }),
            ),
            (
                "textDocument/formatting",
                json!({ "textDocument": { "uri": deep }, "options": { "tabSize": 2, "insertSpaces": true } }),
            ),
        ] {
            let response = client.request_raw(method, params).await;
            assert!(
                response.get("result").is_some() || response.get("error").is_some(),
                "{name} {method}: {response}"
            );
        }
        still_answers(&mut client, &machine).await;
    }
    client.shutdown().await;
    let (code, stderr) = finish(child).await;
    assert_eq!(code, Some(0), "{stderr}");
}

/// A 10 MB machine: past the editor's cap it is not lowered or checked on
/// every keystroke (that cost seconds and gigabytes an edit); it gets one
/// `too-large` warning, edits stay cheap, and the server answers throughout.
#[tokio::test]
async fn a_huge_document_is_not_analysed_on_every_edit() {
    let (child, mut client, machine, dir) = start("server_huge").await;
    let mut text =
        String::from("machine Huge {\n  states A, B;\n  input x: num;\n  transition {\n");
    let mut i = 0;
    while text.len() < 10_000_000 {
        text.push_str(&format!("    if (x > {i}) {{ return B; }}\n"));
        i += 1;
    }
    text.push_str("    return A;\n  }\n}\n");
    let huge = client.open_text(&dir.join("huge.rsm"), "rsm", &text).await;
    let diagnostics = client.diagnostics_of(&huge, 1).await;
    let codes: Vec<&str> = diagnostics
        .iter()
        .filter_map(|d| d["code"].as_str())
        .collect();
    assert_eq!(codes, ["too-large"], "{diagnostics:?}");
    assert!(
        diagnostics[0]["message"]
            .as_str()
            .is_some_and(|m| m.contains("up to 1 MiB")),
        "{diagnostics:?}"
    );
    let started = std::time::Instant::now();
    for version in 2..=6 {
        client
            .notify(
                "textDocument/didChange",
                json!({
                    "textDocument": { "uri": huge, "version": version },
                    "contentChanges": [{
                        "range": { "start": { "line": 4, "character": 4 }, "end": { "line": 4, "character": 4 } },
                        "text": " "
                    }]
                }),
            )
            .await;
        let diagnostics = client.diagnostics_of(&huge, version).await;
        assert_eq!(diagnostics.len(), 1, "{diagnostics:?}");
    }
    let edits = started.elapsed();
    let hover = client
        .request_raw(
            "textDocument/hover",
            json!({ "textDocument": { "uri": huge }, "position": { "line": 4, "character": 10 } }),
        )
        .await;
    assert!(hover.get("result").is_some(), "{hover}");
    still_answers(&mut client, &machine).await;
    // Five edits of a document the server analysed whole took 17 s in a
    // release build (3.5 s each); this is a guard, not a benchmark.
    assert!(edits < crate::TIME_BOUND / 2, "five edits took {edits:?}");
    client.shutdown().await;
    let (code, stderr) = finish(child).await;
    assert_eq!(code, Some(0), "{stderr}");
}

/// The time a request may take while the server is busy elsewhere: far
/// within [`crate::TIME_BOUND`], and far more than an answer from a
/// snapshot takes.
const PROMPT: Duration = Duration::from_secs(5);

/// `method` with `params`, answered within [`PROMPT`].
async fn promptly(client: &mut Client, method: &str, params: Value) -> Value {
    let started = std::time::Instant::now();
    let response = tokio::time::timeout(PROMPT, client.request_raw(method, params))
        .await
        .unwrap_or_else(|_| panic!("no answer to {method} within {PROMPT:?}"));
    assert!(
        started.elapsed() < PROMPT,
        "{method} took {:?}",
        started.elapsed()
    );
    response
}

/// `shutdown` answered within [`PROMPT`], then `exit`, and the server ends
/// with status 0.
async fn shut_down_promptly(child: Child, client: &mut Client) {
    let response = promptly(client, "shutdown", Value::Null).await;
    assert!(response.get("result").is_some(), "{response}");
    client.notify("exit", Value::Null).await;
    let (code, stderr) = finish(child).await;
    assert_eq!(code, Some(0), "{stderr}");
}

fn hover_at(uri: &str, line: u32, character: u32) -> Value {
    json!({ "textDocument": { "uri": uri }, "position": { "line": line, "character": character } })
}

/// A project whose new trace is a FIFO named `.db3` (SQLite blocked
/// opening it, before every open went through `source_file`), edited six
/// times: a hover answers and `shutdown` is answered. Before, the edits'
/// reloads held the transport's four request slots and nothing more was
/// answered. The reader now refuses the FIFO at once;
/// [`a_project_slow_to_reload_does_not_hold_requests`] keeps a reload
/// really slow.
#[tokio::test]
async fn a_project_that_never_reloads_does_not_hold_requests() {
    let (child, mut client, machine, dir) = start("server_stuck_reload").await;
    crate::mkfifo(&dir.join("traces/stuck.db3"));
    let toml = dir.join("srtr.toml");
    let text = std::fs::read_to_string(&toml).expect("reads");
    let project = client.open_text(&toml, "toml", &text).await;
    let edited = format!(
        "{text}\n[traces.stuck]\npath = \"traces/stuck.db3\"\ntick = \"/state\"\nstate = \"/state.data\"\n"
    );
    for version in 2..=7 {
        client
            .notify(
                "textDocument/didChange",
                json!({
                    "textDocument": { "uri": project, "version": version },
                    "contentChanges": [{ "text": format!("{edited}# edit {version}\n") }]
                }),
            )
            .await;
    }
    let hover = promptly(
        &mut client,
        "textDocument/hover",
        hover_at(&machine, 17, 12),
    )
    .await;
    assert!(hover.get("result").is_some(), "{hover}");
    still_answers(&mut client, &machine).await;
    shut_down_promptly(child, &mut client).await;
}

/// A project edited six times, each edit naming a 150,000-element JSON
/// Lines trace anew, so that each reload indexes it again (seconds in a
/// debug build): the hover, sent after the edits, is answered from the
/// last good snapshot while they run, and `shutdown` too.
#[tokio::test]
async fn a_project_slow_to_reload_does_not_hold_requests() {
    let (child, mut client, machine, dir) = start("server_slow_reload").await;
    let line = std::fs::read_to_string(dir.join("traces/run1.jsonl"))
        .expect("reads")
        .lines()
        .nth(1)
        .expect("a second element")
        .to_owned();
    let mut big = String::new();
    for t in 0..150_000 {
        big += &line.replacen("\"t\": 1,", &format!("\"t\": {t},"), 1);
        big.push('\n');
    }
    std::fs::write(dir.join("traces/big.jsonl"), big).expect("writes");
    let toml = dir.join("srtr.toml");
    let text = std::fs::read_to_string(&toml).expect("reads");
    let project = client.open_text(&toml, "toml", &text).await;
    for version in 2..=7 {
        let edited = text.replace(
            "[traces]\n",
            &format!("[traces]\nbig{version} = \"traces/big.jsonl\"\n"),
        );
        client
            .notify(
                "textDocument/didChange",
                json!({
                    "textDocument": { "uri": project, "version": version },
                    "contentChanges": [{ "text": edited }]
                }),
            )
            .await;
    }
    let hover = promptly(
        &mut client,
        "textDocument/hover",
        hover_at(&machine, 17, 12),
    )
    .await;
    assert!(hover.get("result").is_some(), "{hover}");
    shut_down_promptly(child, &mut client).await;
}

/// A machine of `states` states, each with `edges` transitions: with
/// layout-rs its state graph's layout grew steeply with both (20 and 3 took
/// seconds); core's layered layout takes milliseconds, so the test below
/// now asks only that the hover is answered among the graphs.
fn dense_machine(states: usize, edges: usize) -> String {
    let names: Vec<String> = (0..states).map(|i| format!("S{i}")).collect();
    let mut text = format!(
        "machine Dense {{\n  states {};\n  input x: num;\n  transition {{\n",
        names.join(", ")
    );
    for i in 0..states {
        let keyword = if i == 0 { "if" } else { "} else if" };
        text += &format!("    {keyword} (state == S{i}) {{\n");
        for j in 0..edges {
            let to = (i * 7 + j * 13 + 1) % states;
            text += &format!("      if (x > {j}) {{ return S{to}; }}\n");
        }
    }
    text += "    }\n    return state;\n  }\n}\n";
    text
}

/// State graphs that take seconds each, more of them asked for than the
/// transport handles at once: a hover sent after them is answered while
/// they are laid out. Before, one took 29 s to answer behind a graph.
#[tokio::test]
async fn pictures_that_take_long_do_not_hold_requests() {
    let (child, mut client, machine, dir) = start("server_slow_graph").await;
    let dense = client
        .open_text(&dir.join("dense.rsm"), "rsm", &dense_machine(20, 3))
        .await;
    client.diagnostics_of(&dense, 1).await;
    for id in 0..6 {
        client
            .send(&json!({
                "jsonrpc": "2.0",
                "id": format!("graph-{id}"),
                "method": "workspace/executeCommand",
                "params": { "command": "srtr.stateGraph", "arguments": [{ "uri": dense }] },
            }))
            .await;
    }
    let started = std::time::Instant::now();
    let hover = promptly(
        &mut client,
        "textDocument/hover",
        hover_at(&machine, 17, 12),
    )
    .await;

    assert!(
        hover["result"]["contents"]["value"]
            .as_str()
            .is_some_and(|v| v.contains("maxDist")),
        "{hover}"
    );
    let hovered = started.elapsed();
    // The graphs are still being laid out: none has answered yet (the
    // client keeps no response to a request it is not waiting on, so
    // this looks at the time instead).
    assert!(
        hovered < Duration::from_secs(2),
        "the hover took {hovered:?}"
    );
    shut_down_promptly(child, &mut client).await;
}

/// The server's address space after `initialize` and a `didOpen`: a dozen
/// idle threads each reserved core's 256 MiB stack (3.6 GB in all); the
/// deep stacks now exist only while work runs (at most seven), and their
/// threads end once idle for five seconds.
#[tokio::test]
async fn the_server_reserves_little_address_space() {
    let (child, mut client, machine, _dir) = start("server_address_space").await;
    still_answers(&mut client, &machine).await;
    let pid = child.id().expect("running");
    let vm_size = || {
        let status = std::fs::read_to_string(format!("/proc/{pid}/status")).expect("procfs");
        let kib: u64 = status
            .lines()
            .find_map(|l| l.strip_prefix("VmSize:"))
            .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
            .expect("a VmSize line");
        (kib, status)
    };
    // Busy: the runtime and at most seven deep stacks.
    let (busy, status) = vm_size();
    assert!(busy < 2_600_000, "VmSize {busy} kB while busy\n{status}");
    // Idle: the deep threads have ended.
    let bound = 1_000_000;
    let started = std::time::Instant::now();
    let (idle, status) = loop {
        let (kib, status) = vm_size();
        if kib < bound || started.elapsed() > Duration::from_secs(20) {
            break (kib, status);
        }
        tokio::time::sleep(Duration::from_millis(250)).await;
    };
    assert!(
        idle < bound,
        "VmSize {idle} kB when idle, over {bound} kB\n{status}"
    );
    client.shutdown().await;
    let (code, stderr) = finish(child).await;
    assert_eq!(code, Some(0), "{stderr}");
}

/// Thousands of machines open at once: opening them stays within a guard
/// bound, and `workspace/symbol` answers at most
/// `MAX_SYMBOLS` (an empty query answered 210,000 symbols, 45 MB), the
/// best matches first.
#[tokio::test]
async fn thousands_of_open_machines_stay_cheap() {
    let (child, mut client, machine, dir) = start("server_many").await;
    let fig3 = std::fs::read_to_string(dir.join("attacker.rsm")).expect("reads");
    let files = 2_000;
    let started = std::time::Instant::now();
    for i in 0..files {
        let text = fig3.replace("machine Attacker", &format!("machine Attacker{i}"));
        let last = client
            .open_text(&dir.join(format!("m{i}.rsm")), "rsm", &text)
            .await;
        // Read what the server sent, or its output pipe fills and it
        // stops reading, as a real client would not let happen.
        if i % 100 == 99 || i + 1 == files {
            client.diagnostics_of(&last, 1).await;
            client.forget();
        }
    }
    // A guard, not a benchmark (`lsp/benches/server.rs` times 5,000):
    // 2,000 take about 3 s in a debug build on a loaded machine.
    let opened = started.elapsed();
    assert!(
        opened < crate::TIME_BOUND / 2,
        "{files} opens took {opened:?}"
    );
    let all = promptly(&mut client, "workspace/symbol", json!({ "query": "" })).await;
    let all = all["result"].as_array().expect("symbols").len();
    assert_eq!(all, srtr_lsp::handlers::workspace_symbol::MAX_SYMBOLS);
    let found = promptly(
        &mut client,
        "workspace/symbol",
        json!({ "query": "Attacker1999" }),
    )
    .await;
    assert_eq!(found["result"][0]["name"], "Attacker1999", "{found}");
    still_answers(&mut client, &machine).await;
    client.shutdown().await;
    let (code, stderr) = finish(child).await;
    assert_eq!(code, Some(0), "{stderr}");
}

/// A project whose trace's message type doubles per level (24 levels of
/// two fields of the next, a 3 KB schema): the server aborted about 4 s
/// after the machine was opened, the field plan expanded as a tree. Now
/// the project gets the limit's error at the trace's line, and the server
/// answers and shuts down cleanly.
#[tokio::test]
async fn a_definition_that_doubles_per_level_does_not_bring_the_server_down() {
    let dir = crate::ros2::scratch("server_deep_definition");
    crate::ros2::deep_mcap(
        &dir.join("deep.mcap"),
        "ros2msg",
        &crate::ros2::deep_ros2msg(24),
    );
    crate::ros2::deep_project(&dir, "deep.mcap", 24, None);
    let (child, mut client) = crate::lsp::start(Stdio::piped());
    client.initialize(full_capabilities(), &dir).await;
    let machine = client.open(&dir.join("attacker.rsm"), "rsm").await;
    let diagnostics = client.diagnostics(&uri(&dir.join("srtr.toml"))).await;
    assert!(
        diagnostics.iter().any(|d| d["message"]
            .as_str()
            .is_some_and(|m| m.contains("deep/msg/T0") && m.contains("more than 200000 fields"))),
        "{diagnostics:?}"
    );
    let symbols = promptly(
        &mut client,
        "textDocument/documentSymbol",
        json!({ "textDocument": { "uri": machine } }),
    )
    .await;
    assert_eq!(symbols["result"][0]["name"], "Attacker", "{symbols}");
    shut_down_promptly(child, &mut client).await;
}
