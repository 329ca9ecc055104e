//! Any message stream to the language server, as a client would frame it:
//! the bytes are cut at NULs into message bodies, each sent in a frame of
//! the right length (the first byte of a body picks a header variant). The
//! stream starts like a real session (initialize, its answer awaited, and
//! fig3 opened) and ends
//! with `shutdown`: whatever came before, the server must answer it within
//! [`ANSWER`], never panic (libFuzzer's panic hook aborts before the
//! handlers' `catch_unwind` could hide one), and end after `exit`.
#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;
use std::time::Duration;

use libfuzzer_sys::fuzz_target;
use serde_json::{Value, json};
use tokio::io::{AsyncBufReadExt, AsyncReadExt, AsyncWriteExt, BufReader};
use tokio::sync::mpsc;

/// How long the server may take to answer the final `shutdown`.
const ANSWER: Duration = Duration::from_secs(20);

const MACHINE: &str = include_str!("../../samples/fig3/attacker.rsm");
const PROJECT: &str = include_str!("../../samples/fig3/srtr.toml");
const TRACE: &str = include_str!("../../samples/fig3/traces/run1.jsonl");

/// fig3 in a fixed folder, so that the seeds' URIs name it:
/// `file:///tmp/srtr-fuzz-server/attacker.rsm`.
fn root() -> &'static PathBuf {
    static ROOT: OnceLock<PathBuf> = OnceLock::new();
    ROOT.get_or_init(|| {
        let root = PathBuf::from("/tmp/srtr-fuzz-server");
        std::fs::create_dir_all(root.join("traces")).expect("creates the folder");
        std::fs::write(root.join("attacker.rsm"), MACHINE).expect("writes");
        std::fs::write(root.join("srtr.toml"), PROJECT).expect("writes");
        std::fs::write(root.join("traces/run1.jsonl"), TRACE).expect("writes");
        root
    })
}

fn runtime() -> &'static tokio::runtime::Runtime {
    static RUNTIME: OnceLock<tokio::runtime::Runtime> = OnceLock::new();
    RUNTIME.get_or_init(|| {
        tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .thread_stack_size(srtr_core::syntax::STACK_SIZE)
            .build()
            .expect("a runtime")
    })
}

fn frame(body: &[u8], variant: u8) -> Vec<u8> {
    let header = match variant % 4 {
        0 => format!("Content-Length: {}\r\n\r\n", body.len()),
        1 => format!(
            "Content-Length: {}\r\nContent-Type: application/vscode-jsonrpc; charset=utf-8\r\n\r\n",
            body.len()
        ),
        2 => format!("content-length: {}\r\n\r\n", body.len()),
        _ => format!("Content-Type: x\r\nContent-Length:{}\r\n\r\n", body.len()),
    };
    let mut out = header.into_bytes();
    out.extend_from_slice(body);
    out
}

fn message(value: Value) -> Vec<u8> {
    frame(value.to_string().as_bytes(), 0)
}

/// Reads the server's frames, answers its requests, and says whether the
/// answer to the final `shutdown` came (false: the output ended first).
async fn client(
    output: impl tokio::io::AsyncRead + Unpin,
    replies: mpsc::UnboundedSender<Vec<u8>>,
    initialized: tokio::sync::oneshot::Sender<()>,
) -> bool {
    let mut initialized = Some(initialized);
    let mut reader = BufReader::new(output);
    loop {
        let mut length = None;
        loop {
            let mut line = String::new();
            match reader.read_line(&mut line).await {
                Ok(0) | Err(_) => return false,
                Ok(_) => {}
            }
            let line = line.trim_end();
            if line.is_empty() {
                break;
            }
            if let Some(n) = line.strip_prefix("Content-Length: ") {
                length = n.parse::<usize>().ok();
            }
        }
        let length = length.expect("the server frames with a Content-Length");
        let mut body = vec![0; length];
        if reader.read_exact(&mut body).await.is_err() {
            return false;
        }
        let received: Value = serde_json::from_slice(&body).expect("the server writes JSON");
        if received.get("method").is_none() {
            if received["id"] == json!("fuzz-end") {
                return true;
            }
            if received["id"] == json!("fuzz-init")
                && let Some(initialized) = initialized.take()
            {
                let _ = initialized.send(());
            }
        }
        if let (Some(method), Some(id)) = (received["method"].as_str(), received.get("id")) {
            let result = match method {
                "workspace/applyEdit" => json!({ "applied": true }),
                "workspace/configuration" => json!([]),
                _ => Value::Null,
            };
            let _ = replies.send(message(
                json!({ "jsonrpc": "2.0", "id": id, "result": result }),
            ));
        }
    }
}

async fn session(data: &[u8]) {
    let root = root();
    let uri = |name: &str| format!("file://{}/{name}", root.display());
    let (client_end, server_end) = tokio::io::duplex(1 << 20);
    let (server_read, server_write) = tokio::io::split(server_end);
    let serving = tokio::spawn(srtr_lsp::serve(server_read, server_write));
    let (client_read, mut client_write) = tokio::io::split(client_end);
    let (send, mut outgoing) = mpsc::unbounded_channel::<Vec<u8>>();
    let writer = tokio::spawn(async move {
        while let Some(bytes) = outgoing.recv().await {
            if client_write.write_all(&bytes).await.is_err() {
                break;
            }
        }
    });
    let (initialized, initialize_answered) = tokio::sync::oneshot::channel();
    let answered = tokio::spawn(client(client_read, send.clone(), initialized));

    let _ = send.send(message(json!({
        "jsonrpc": "2.0", "id": "fuzz-init", "method": "initialize",
        "params": { "processId": null, "rootUri": uri(""), "capabilities": {
            "textDocument": { "codeAction": { "resolveSupport": { "properties": ["edit"] } } },
            "window": { "workDoneProgress": true }
        } }
    })));
    // As a client must, nothing else before the answer: until then the
    // transport refuses every request ("Server not initialized").
    match tokio::time::timeout(ANSWER, initialize_answered).await {
        Ok(Ok(())) => {}
        Ok(Err(_)) => panic!("the server ended before answering `initialize`"),
        Err(_) => panic!("the server did not answer `initialize` within {ANSWER:?}"),
    }
    let _ = send.send(message(
        json!({ "jsonrpc": "2.0", "method": "initialized", "params": {} }),
    ));
    let _ = send.send(message(json!({
        "jsonrpc": "2.0", "method": "textDocument/didOpen",
        "params": { "textDocument": {
            "uri": uri("attacker.rsm"), "languageId": "rsm", "version": 1, "text": MACHINE
        } }
    })));
    for body in data.split(|&b| b == 0) {
        let (variant, body) = body.split_first().map_or((0, body), |(v, rest)| (*v, rest));
        let _ = send.send(frame(body, variant));
    }
    let _ = send.send(message(
        json!({ "jsonrpc": "2.0", "id": "fuzz-end", "method": "shutdown" }),
    ));

    match tokio::time::timeout(ANSWER, answered).await {
        Ok(Ok(_)) => {}
        Ok(Err(panic)) => std::panic::resume_unwind(panic.into_panic()),
        Err(_) => panic!("the server did not answer `shutdown` within {ANSWER:?}"),
    }
    let _ = send.send(message(json!({ "jsonrpc": "2.0", "method": "exit" })));
    drop(send);
    match tokio::time::timeout(ANSWER, serving).await {
        Ok(_) => {}
        Err(_) => panic!("the server did not end within {ANSWER:?} of `exit`"),
    }
    writer.abort();
}

fuzz_target!(|data: &[u8]| {
    runtime().block_on(session(data));
});
