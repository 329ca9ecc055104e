//! A minimal LSP client for tests: frames JSON-RPC messages, answers the
//! server's requests (`workspace/applyEdit` is recorded and applied as
//! accepted), and keeps every notification for later assertions.
//!
//! Shared by the in-process tests (over a duplex pipe) and the tests of the
//! `srtr lsp` binary (over its stdio).

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::time::Duration;

use serde_json::{Value, json};
use tokio::io::{AsyncBufReadExt, AsyncRead, AsyncReadExt, AsyncWrite, AsyncWriteExt, BufReader};

pub struct TestClient<R, W> {
    reader: BufReader<R>,
    writer: W,
    next_id: i64,
    /// Every notification received, in order.
    pub notifications: Vec<Value>,
    /// Every request the server sent, in order.
    pub server_requests: Vec<Value>,
}

/// How long any single wait may take before the test fails.
pub const TIMEOUT: Duration = Duration::from_secs(30);

impl<R: AsyncRead + Unpin, W: AsyncWrite + Unpin> TestClient<R, W> {
    pub fn new(reader: R, writer: W) -> Self {
        TestClient {
            reader: BufReader::new(reader),
            writer,
            next_id: 0,
            notifications: Vec::new(),
            server_requests: Vec::new(),
        }
    }

    pub async fn send(&mut self, message: &Value) {
        let body = serde_json::to_string(message).expect("serializes");
        let frame = format!("Content-Length: {}\r\n\r\n{body}", body.len());
        self.writer
            .write_all(frame.as_bytes())
            .await
            .expect("the server reads");
        self.writer.flush().await.expect("flushes");
    }

    /// Writes `bytes` as they are: for frames no client should send.
    pub async fn send_raw(&mut self, bytes: &[u8]) {
        self.writer
            .write_all(bytes)
            .await
            .expect("the server reads");
        self.writer.flush().await.expect("flushes");
    }

    /// The next message, or `None` when the server closed its output.
    pub async fn receive(&mut self) -> Option<Value> {
        let read = async {
            let mut length = None;
            loop {
                let mut line = String::new();
                if self.reader.read_line(&mut line).await.ok()? == 0 {
                    return None;
                }
                let line = line.trim_end();
                if line.is_empty() {
                    break;
                }
                if let Some(n) = line.strip_prefix("Content-Length: ") {
                    length = n.parse::<usize>().ok();
                }
            }
            let mut body = vec![0; length?];
            self.reader.read_exact(&mut body).await.ok()?;
            serde_json::from_slice(&body).ok()
        };
        tokio::time::timeout(TIMEOUT, read)
            .await
            .expect("the server answers in time")
    }

    /// Handles one incoming message: records notifications, answers
    /// requests. Returns responses.
    async fn dispatch(&mut self, message: Value) -> Option<Value> {
        if message.get("method").is_some() {
            if let Some(id) = message.get("id").cloned() {
                let result = match message["method"].as_str() {
                    Some("workspace/applyEdit") => json!({ "applied": true }),
                    Some("workspace/configuration") => json!([]),
                    _ => Value::Null,
                };
                self.server_requests.push(message);
                self.send(&json!({ "jsonrpc": "2.0", "id": id, "result": result }))
                    .await;
            } else {
                self.notifications.push(message);
            }
            None
        } else {
            Some(message)
        }
    }

    pub async fn request(&mut self, method: &str, params: Value) -> Value {
        let response = self.request_raw(method, params).await;
        if let Some(error) = response.get("error") {
            panic!("{method} failed: {error}");
        }
        response["result"].clone()
    }

    /// The whole response (with `error` when the request failed).
    pub async fn request_raw(&mut self, method: &str, params: Value) -> Value {
        self.next_id += 1;
        let id = self.next_id;
        self.send(&json!({ "jsonrpc": "2.0", "id": id, "method": method, "params": params }))
            .await;
        loop {
            let message = self
                .receive()
                .await
                .expect("the server answers before closing");
            if let Some(response) = self.dispatch(message).await
                && response["id"] == json!(id)
            {
                return response;
            }
        }
    }

    pub async fn notify(&mut self, method: &str, params: Value) {
        self.send(&json!({ "jsonrpc": "2.0", "method": method, "params": params }))
            .await;
    }

    /// Waits for a notification `method` for which `matches` holds (one
    /// already received counts), and removes it from the record.
    pub async fn notification(&mut self, method: &str, matches: impl Fn(&Value) -> bool) -> Value {
        // Those received so far are looked at once, then each new one as it
        // comes: waiting after thousands of notifications stays linear.
        let mut looked = 0;
        loop {
            if let Some(i) = self.notifications[looked..]
                .iter()
                .position(|n| n["method"] == method && matches(&n["params"]))
            {
                return self.notifications.remove(looked + i)["params"].clone();
            }
            looked = self.notifications.len();
            let message = self
                .receive()
                .await
                .expect("the server sends it before closing");
            self.dispatch(message).await;
        }
    }

    /// Waits for a request `method` from the server (one already received
    /// counts; it is answered either way).
    pub async fn server_request(&mut self, method: &str) -> Value {
        loop {
            if let Some(request) = self.server_requests.iter().find(|r| r["method"] == method) {
                return request.clone();
            }
            let message = self
                .receive()
                .await
                .expect("the server sends it before closing");
            self.dispatch(message).await;
        }
    }

    /// The diagnostics published for `uri` next (the newest first if some
    /// are already in).
    pub async fn diagnostics(&mut self, uri: &str) -> Vec<Value> {
        let params = self
            .notification("textDocument/publishDiagnostics", |p| p["uri"] == uri)
            .await;
        params["diagnostics"]
            .as_array()
            .cloned()
            .unwrap_or_default()
    }

    /// The diagnostics published for version `version` of `uri`.
    pub async fn diagnostics_of(&mut self, uri: &str, version: i64) -> Vec<Value> {
        let params = self
            .notification("textDocument/publishDiagnostics", |p| {
                p["uri"] == uri && p["version"] == version
            })
            .await;
        params["diagnostics"]
            .as_array()
            .cloned()
            .unwrap_or_default()
    }

    /// Drops every notification received so far.
    pub fn forget(&mut self) {
        self.notifications.clear();
    }

    pub async fn initialize(&mut self, capabilities: Value, root: &Path) -> Value {
        let result = self
            .request(
                "initialize",
                json!({
                    "processId": null,
                    "rootUri": uri(root),
                    "capabilities": capabilities,
                }),
            )
            .await;
        self.notify("initialized", json!({})).await;
        result
    }

    /// The semantic tokens legend, as the server announces it.
    pub async fn initialize_result_legend(&mut self, _root: &Path) -> Value {
        serde_json::to_value(srtr_lsp::capabilities::legend()).expect("serializes")
    }

    pub async fn open(&mut self, path: &Path, language: &str) -> String {
        let text = std::fs::read_to_string(path).expect("the fixture reads");
        self.open_text(path, language, &text).await
    }

    pub async fn open_text(&mut self, path: &Path, language: &str, text: &str) -> String {
        let uri = uri(path);
        self.notify(
            "textDocument/didOpen",
            json!({ "textDocument": { "uri": uri, "languageId": language, "version": 1, "text": text } }),
        )
        .await;
        uri
    }

    pub async fn shutdown(&mut self) {
        self.request("shutdown", Value::Null).await;
        self.notify("exit", Value::Null).await;
    }
}

pub fn uri(path: &Path) -> String {
    format!("file://{}", path.display())
}

/// What Neovim-like and VS Code-like clients say they can do.
pub fn full_capabilities() -> Value {
    json!({
        "textDocument": {
            "codeAction": { "resolveSupport": { "properties": ["edit"] } },
            "semanticTokens": {
                "requests": { "full": { "delta": true }, "range": true },
                "tokenTypes": ["keyword", "number", "comment", "type", "namespace", "enumMember", "variable", "parameter", "function", "property"],
                "tokenModifiers": ["declaration", "readonly", "documentation", "defaultLibrary"],
                "formats": ["relative"],
            },
        },
        "workspace": {
            "didChangeWatchedFiles": { "dynamicRegistration": true },
            "codeLens": { "refreshSupport": true },
            "inlayHint": { "refreshSupport": true },
            "applyEdit": true,
        },
        "window": { "workDoneProgress": true },
    })
}

/// A copy of `samples/fig3` in a temporary directory, so tests may write.
pub fn fig3_copy() -> (tempfile::TempDir, PathBuf) {
    copy_of("samples/fig3")
}

/// A copy of the repository's folder `relative` in a temporary directory,
/// under its last name.
pub fn copy_of(relative: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().expect("a temporary directory");
    let from = Path::new(relative);
    let name = from.file_name().expect("a folder name");
    let root = dir.path().canonicalize().expect("canonical").join(name);
    // This file serves the lsp crate's tests and the root package's.
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
    let source = if manifest.join("samples").is_dir() {
        manifest.join(from)
    } else {
        manifest.join("..").join(from)
    };
    copy_dir(&source, &root);
    (dir, root)
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).expect("creates");
    for entry in std::fs::read_dir(from).expect("reads") {
        let entry = entry.expect("an entry");
        let target = to.join(entry.file_name());
        if entry.file_type().expect("a type").is_dir() {
            copy_dir(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), &target).expect("copies");
        }
    }
}

/// `text` with LSP `edits` (`[{range, newText}]`) applied.
pub fn apply_edits(text: &str, edits: &[Value]) -> String {
    let index = |position: &Value| -> usize {
        let line = position["line"].as_u64().expect("a line") as usize;
        let character = position["character"].as_u64().expect("a character") as usize;
        let start: usize = text.split_inclusive('\n').take(line).map(str::len).sum();
        let rest = &text[start.min(text.len())..];
        let mut units = 0;
        for (i, c) in rest.char_indices() {
            if units >= character || c == '\n' {
                return start + i;
            }
            units += c.len_utf16();
        }
        text.len()
    };
    let mut edits: Vec<(usize, usize, String)> = edits
        .iter()
        .map(|e| {
            (
                index(&e["range"]["start"]),
                index(&e["range"]["end"]),
                e["newText"].as_str().expect("new text").to_owned(),
            )
        })
        .collect();
    edits.sort_by_key(|e| std::cmp::Reverse(e.0));
    let mut out = text.to_owned();
    for (start, end, new) in edits {
        out.replace_range(start..end, &new);
    }
    out
}
