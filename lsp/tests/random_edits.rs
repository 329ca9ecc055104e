//! 10,000 random edits of the fig3 machine — invalid ranges, half-typed
//! syntax, multi-byte characters — interleaved with every request the
//! server answers. The server must answer each one in time and end in a
//! state that matches a fresh open of the same text.

mod support;

use serde_json::{Value, json};
use support::{TestClient, fig3_copy, full_capabilities};

/// xorshift64*: deterministic, no dependency.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }

    fn below(&mut self, n: u64) -> u64 {
        self.next() % n.max(1)
    }

    fn pick<'a>(&mut self, items: &[&'a str]) -> &'a str {
        items[self.below(items.len() as u64) as usize]
    }
}

const FRAGMENTS: &[&str] = &[
    "",
    " ",
    "\n",
    "\r\n",
    "{",
    "}",
    "(",
    ")",
    ";",
    "if (",
    "} else {",
    "let x = ",
    "return ",
    "maxDist",
    "viewAng * 2",
    "state == GOTO",
    "KICK",
    "param p = 1 in [0, 2];",
    "é𝜃",
    "//",
    "/*",
    "*/",
    "///",
    "1e309",
    "0.5",
    "&&",
    "||",
    "sin(",
    "vec2(1, 2)",
    ".x",
    "machine",
    "transition",
    "states A;",
    "\t",
    "\u{feff}",
    "\"",
    "\\",
];

fn position(rng: &mut Rng, lines: u64) -> Value {
    // Mostly inside the text, sometimes past its end.
    let line = if rng.below(10) == 0 {
        rng.below(lines + 20)
    } else {
        rng.below(lines.max(1))
    };
    json!({ "line": line, "character": rng.below(90) })
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn ten_thousand_random_edits_never_crash_or_hang_the_server() {
    let (_dir, root) = fig3_copy();
    let (client_end, server_end) = tokio::io::duplex(1 << 22);
    let (server_read, server_write) = tokio::io::split(server_end);
    let server = tokio::spawn(srtr_lsp::serve(server_read, server_write));
    let (read, write) = tokio::io::split(client_end);
    let mut client = TestClient::new(read, write);
    client.initialize(full_capabilities(), &root).await;
    let path = root.join("attacker.rsm");
    let uri = client.open(&path, "rsm").await;
    let mut rng = Rng(0x5eed_1234_abcd_ef01);
    let mut lines = 45u64;
    let mut result_id = Value::Null;
    for version in 2..10_002i64 {
        let text: String = (0..rng.below(3) + 1).map(|_| rng.pick(FRAGMENTS)).collect();
        let start = position(&mut rng, lines);
        // Sometimes backwards, sometimes empty, sometimes a whole-text change.
        let change = match rng.below(50) {
            0 => json!({ "text": text }),
            1 => {
                json!({ "range": { "start": position(&mut rng, lines), "end": start }, "text": text })
            }
            _ => {
                let mut end = start.clone();
                end["character"] = json!(start["character"].as_u64().unwrap_or(0) + rng.below(6));
                if rng.below(8) == 0 {
                    end["line"] = json!(start["line"].as_u64().unwrap_or(0) + rng.below(3));
                }
                json!({ "range": { "start": start, "end": end }, "text": text })
            }
        };
        lines = (lines + text.matches('\n').count() as u64).max(1);
        client
            .notify(
                "textDocument/didChange",
                json!({ "textDocument": { "uri": uri, "version": version }, "contentChanges": [change] }),
            )
            .await;
        if version % 4 != 0 {
            continue;
        }
        let at = json!({ "textDocument": { "uri": uri }, "position": position(&mut rng, lines) });
        let range = json!({ "start": position(&mut rng, lines), "end": position(&mut rng, lines) });
        let (method, params) = match rng.below(16) {
            0 => ("textDocument/hover", at.clone()),
            1 => (
                "textDocument/semanticTokens/full",
                json!({ "textDocument": { "uri": uri } }),
            ),
            2 => (
                "textDocument/semanticTokens/full/delta",
                json!({ "textDocument": { "uri": uri }, "previousResultId": result_id.clone() }),
            ),
            3 => (
                "textDocument/semanticTokens/range",
                json!({ "textDocument": { "uri": uri }, "range": range }),
            ),
            4 => (
                "textDocument/codeAction",
                json!({ "textDocument": { "uri": uri }, "range": range, "context": { "diagnostics": [] } }),
            ),
            5 => (
                "textDocument/codeLens",
                json!({ "textDocument": { "uri": uri } }),
            ),
            6 => (
                "textDocument/inlayHint",
                json!({ "textDocument": { "uri": uri }, "range": range }),
            ),
            7 => ("textDocument/definition", at.clone()),
            8 => {
                let mut p = at.clone();
                p["context"] = json!({ "includeDeclaration": true });
                ("textDocument/references", p)
            }
            9 => {
                let mut p = at.clone();
                p["newName"] = json!(rng.pick(&["x", "bad name", "KICK", "if", "z9"]));
                ("textDocument/rename", p)
            }
            10 => (
                "textDocument/documentSymbol",
                json!({ "textDocument": { "uri": uri } }),
            ),
            11 => (
                "textDocument/foldingRange",
                json!({ "textDocument": { "uri": uri } }),
            ),
            12 => ("textDocument/completion", at.clone()),
            13 => ("textDocument/signatureHelp", at.clone()),
            14 => ("textDocument/documentHighlight", at.clone()),
            _ => (
                "textDocument/formatting",
                json!({ "textDocument": { "uri": uri }, "options": { "tabSize": 2, "insertSpaces": true } }),
            ),
        };
        let response = client.request_raw(method, params).await;
        if let Some(error) = response.get("error") {
            // Refusals are fine (a rename to a bad name, formatting broken
            // text); an internal error is a bug.
            assert_ne!(error["code"], -32603, "{method}: {error}");
        }
        if method.starts_with("textDocument/semanticTokens/full") {
            result_id = response["result"]["resultId"].clone();
        }
        client.forget();
    }
    // Back to the sample: the server agrees with a fresh open of it.
    let sample = std::fs::read_to_string(&path).expect("reads");
    client
        .notify(
            "textDocument/didChange",
            json!({ "textDocument": { "uri": uri, "version": 20_000 }, "contentChanges": [{ "text": sample }] }),
        )
        .await;
    let diagnostics = client.diagnostics_of(&uri, 20_000).await;
    let codes: Vec<&str> = diagnostics
        .iter()
        .filter_map(|d| d["code"].as_str())
        .collect();
    assert_eq!(codes, ["unrepairable-parameter"]);
    let hover = client
        .request(
            "textDocument/hover",
            json!({ "textDocument": { "uri": uri }, "position": { "line": 33, "character": 8 } }),
        )
        .await;
    assert!(
        hover["contents"]["value"]
            .as_str()
            .is_some_and(|m| m.contains("run1 t=5")),
        "{hover}"
    );
    client.shutdown().await;
    server.await.expect("the server ends cleanly");
}
