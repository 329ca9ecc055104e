//! The server in process, over a duplex pipe: every feature of SPEC §8 on
//! the fig3 sample, with whole JSON messages compared where they are the
//! contract.

mod support;

use expect_test::expect;
use serde_json::{Value, json};
use support::{TestClient, apply_edits, fig3_copy, full_capabilities, uri};
use tokio::io::{DuplexStream, ReadHalf, WriteHalf};

type Client = TestClient<ReadHalf<DuplexStream>, WriteHalf<DuplexStream>>;

fn start() -> Client {
    let (client_end, server_end) = tokio::io::duplex(1 << 20);
    let (server_read, server_write) = tokio::io::split(server_end);
    tokio::spawn(srtr_lsp::serve(server_read, server_write));
    let (read, write) = tokio::io::split(client_end);
    TestClient::new(read, write)
}

/// A started server with fig3 open; the machine's URI and the project's.
async fn fig3(
    capabilities: Value,
) -> (
    Client,
    tempfile::TempDir,
    std::path::PathBuf,
    String,
    String,
) {
    let (dir, root) = fig3_copy();
    let mut client = start();
    client.initialize(capabilities, &root).await;
    let machine = client.open(&root.join("attacker.rsm"), "rsm").await;
    let project = uri(&root.join("srtr.toml"));
    // The project's diagnostics come once the project is loaded.
    client.diagnostics(&project).await;
    (client, dir, root, machine, project)
}

fn position(text: &str, needle: &str, nth: usize) -> Value {
    let offset = text
        .match_indices(needle)
        .nth(nth)
        .expect("the needle is there")
        .0;
    let line = text[..offset].matches('\n').count();
    let column = text[..offset]
        .rsplit('\n')
        .next()
        .unwrap_or("")
        .encode_utf16()
        .count();
    json!({ "line": line, "character": column })
}

fn at(uri: &str, text: &str, needle: &str) -> Value {
    json!({ "textDocument": { "uri": uri }, "position": position(text, needle, 0) })
}

const FIG3: &str = include_str!("../../samples/fig3/attacker.rsm");

#[tokio::test]
async fn initialize_announces_the_capabilities() {
    let (_dir, root) = fig3_copy();
    let mut client = start();
    let result = client.initialize(json!({}), &root).await;
    expect![[r#"
        {
          "capabilities": {
            "codeActionProvider": {
              "codeActionKinds": [
                "quickfix",
                "refactor.rewrite",
                "refactor.rewrite.repair"
              ],
              "resolveProvider": true,
              "workDoneProgress": true
            },
            "codeLensProvider": {
              "resolveProvider": false
            },
            "completionProvider": {
              "triggerCharacters": [
                ".",
                "\"",
                "["
              ]
            },
            "definitionProvider": true,
            "documentFormattingProvider": true,
            "documentHighlightProvider": true,
            "documentSymbolProvider": true,
            "executeCommandProvider": {
              "commands": [
                "srtr.selectTimestep",
                "srtr.listTimesteps",
                "srtr.showResidual",
                "srtr.repair",
                "srtr.addCorrection",
                "srtr.addKeep",
                "srtr.stateGraph",
                "srtr.timeline",
                "srtr.generateCode"
              ]
            },
            "foldingRangeProvider": true,
            "hoverProvider": true,
            "inlayHintProvider": true,
            "positionEncoding": "utf-16",
            "referencesProvider": true,
            "renameProvider": {
              "prepareProvider": true
            },
            "semanticTokensProvider": {
              "full": {
                "delta": true
              },
              "legend": {
                "tokenModifiers": [
                  "declaration",
                  "readonly",
                  "documentation",
                  "defaultLibrary",
                  "repairable",
                  "unrepairable"
                ],
                "tokenTypes": [
                  "keyword",
                  "number",
                  "comment",
                  "type",
                  "namespace",
                  "enumMember",
                  "variable",
                  "parameter",
                  "function",
                  "property"
                ]
              },
              "range": true
            },
            "signatureHelpProvider": {
              "retriggerCharacters": [
                ")"
              ],
              "triggerCharacters": [
                "(",
                ","
              ]
            },
            "textDocumentSync": {
              "change": 2,
              "openClose": true,
              "save": true
            },
            "workspaceSymbolProvider": true
          },
          "serverInfo": {
            "name": "srtr",
            "version": "0.1.0"
          }
        }"#]]
    .assert_eq(&serde_json::to_string_pretty(&result).expect("prints"));
    client.shutdown().await;
}

#[tokio::test]
async fn diagnostics_follow_every_change() {
    let (mut client, _dir, _root, machine, _) = fig3(full_capabilities()).await;
    // The sample has only info diagnostics (viewAng is unrepairable).
    let initial = client.diagnostics_of(&machine, 1).await;
    let codes: Vec<&str> = initial.iter().filter_map(|d| d["code"].as_str()).collect();
    assert_eq!(codes, ["unrepairable-parameter"], "{initial:?}");
    // Inject an error: `maxDist` misspelled in the transition.
    let use_of = position(FIG3, "norm(relLoc) < maxDist", 0);
    let line = use_of["line"].as_u64().expect("a line");
    let column = use_of["character"].as_u64().expect("a column") + "norm(relLoc) < ".len() as u64;
    client
        .notify(
            "textDocument/didChange",
            json!({
                "textDocument": { "uri": machine, "version": 2 },
                "contentChanges": [{
                    "range": { "start": { "line": line, "character": column }, "end": { "line": line, "character": column + 7 } },
                    "text": "maxDis",
                }],
            }),
        )
        .await;
    let diagnostics = client.diagnostics_of(&machine, 2).await;
    let error = diagnostics
        .iter()
        .find(|d| d["severity"] == 1)
        .expect("an error for the unknown name");
    assert_eq!(error["code"], "unknown-name");
    assert_eq!(error["source"], "srtr");
    assert!(
        error["message"]
            .as_str()
            .expect("a message")
            .starts_with("unknown name `maxDis`"),
        "{error}"
    );
    assert_eq!(
        error["range"]["start"],
        json!({ "line": line, "character": column })
    );
    // The quick fix offers the similar name.
    let actions = code_actions(
        &mut client,
        &machine,
        &error["range"],
        std::slice::from_ref(error),
    )
    .await;
    let fix = actions
        .iter()
        .find(|a| a["kind"] == "quickfix")
        .expect("a quick fix");
    assert_eq!(fix["title"], "replace with `maxDist`");
    let edits = fix["edit"]["changes"][&machine].as_array().expect("edits");
    assert_eq!(edits[0]["newText"], "maxDist");
    // Undo: the error goes.
    client
        .notify(
            "textDocument/didChange",
            json!({
                "textDocument": { "uri": machine, "version": 3 },
                "contentChanges": [{ "text": FIG3 }],
            }),
        )
        .await;
    let diagnostics = client.diagnostics_of(&machine, 3).await;
    assert!(
        diagnostics.iter().all(|d| d["severity"] != 1),
        "{diagnostics:?}"
    );
}

#[tokio::test]
async fn violated_corrections_show_on_the_project_file() {
    let (dir, root) = fig3_copy();
    let mut client = start();
    client.initialize(full_capabilities(), &root).await;
    client.open(&root.join("attacker.rsm"), "rsm").await;
    let project = uri(&root.join("srtr.toml"));
    let diagnostics = client.diagnostics(&project).await;
    assert_eq!(diagnostics.len(), 1, "{diagnostics:?}");
    let d = &diagnostics[0];
    assert_eq!(d["code"], "violated-correction");
    assert_eq!(
        d["message"].as_str().expect("a message").lines().next(),
        Some("correction violated: at run1 t=5 the machine returns `GOTO`, not `KICK`")
    );
    let toml = std::fs::read_to_string(root.join("srtr.toml")).expect("reads");
    assert_eq!(d["range"]["start"], position(&toml, "\"KICK\"", 0));
    drop(dir);
}

/// The semantic tokens of `data` as `(text, type, modifiers)`.
fn decode(text: &str, data: &[Value], legend: &Value) -> Vec<(String, String, Vec<String>)> {
    let types = legend["tokenTypes"].as_array().expect("types");
    let modifiers = legend["tokenModifiers"].as_array().expect("modifiers");
    let lines: Vec<&str> = text.split('\n').collect();
    let (mut line, mut start) = (0usize, 0usize);
    data.chunks(5)
        .map(|c| {
            let n = |i: usize| c[i].as_u64().expect("a number") as usize;
            if n(0) > 0 {
                line += n(0);
                start = n(1);
            } else {
                start += n(1);
            }
            let utf16: Vec<u16> = lines[line].encode_utf16().collect();
            let token = String::from_utf16_lossy(&utf16[start..start + n(2)]);
            let mods = (0..modifiers.len())
                .filter(|b| n(4) & (1 << b) != 0)
                .map(|b| modifiers[b].as_str().expect("a name").to_owned())
                .collect();
            (
                token,
                types[n(3)].as_str().expect("a name").to_owned(),
                mods,
            )
        })
        .collect()
}

#[tokio::test]
async fn semantic_tokens_mark_repairability_full_range_and_delta() {
    let (mut client, _dir, root, machine, _) = fig3(full_capabilities()).await;
    let legend = client.initialize_result_legend(&root).await;
    let full = client
        .request(
            "textDocument/semanticTokens/full",
            json!({ "textDocument": { "uri": machine } }),
        )
        .await;
    let tokens = decode(FIG3, full["data"].as_array().expect("data"), &legend);
    let of = |name: &str| -> Vec<Vec<String>> {
        tokens
            .iter()
            .filter(|t| t.0 == name)
            .map(|t| t.2.clone())
            .collect()
    };
    assert!(
        of("maxDist")
            .iter()
            .all(|m| m.contains(&"repairable".to_owned())),
        "{:?}",
        of("maxDist")
    );
    assert_eq!(of("maxDist").len(), 3);
    assert!(
        of("viewAng")
            .iter()
            .all(|m| m.contains(&"unrepairable".to_owned()))
    );
    let kick = tokens.iter().find(|t| t.0 == "KICK").expect("a state");
    assert_eq!(
        (kick.1.as_str(), kick.2.clone()),
        ("enumMember", vec!["declaration".to_owned()])
    );
    assert!(
        tokens
            .iter()
            .any(|t| t.0 == "transition" && t.1 == "keyword")
    );
    assert!(
        tokens
            .iter()
            .any(|t| t.0.starts_with("/// Largest") && t.1 == "comment")
    );

    // A range: only the tokens inside it.
    let range = client
        .request(
            "textDocument/semanticTokens/range",
            json!({
                "textDocument": { "uri": machine },
                "range": { "start": position(FIG3, "param maxDist", 0), "end": position(FIG3, "param viewAng", 0) },
            }),
        )
        .await;
    let in_range: Vec<String> = decode(FIG3, range["data"].as_array().expect("data"), &legend)
        .into_iter()
        .map(|t| t.0)
        .collect();
    assert_eq!(
        in_range,
        [
            "param",
            "maxDist",
            "80",
            "in",
            "0",
            "500",
            "// optional physical bounds"
        ]
    );

    // Rename `maxDist` by an edit; the delta rebuilds the new tokens.
    let line = position(FIG3, "param maxDist", 0)["line"].clone();
    client
        .notify(
            "textDocument/didChange",
            json!({
                "textDocument": { "uri": machine, "version": 2 },
                "contentChanges": [{
                    "range": { "start": { "line": line, "character": 8 }, "end": { "line": line, "character": 8 } },
                    "text": "// ",
                }],
            }),
        )
        .await;
    let edited = {
        let mut lines: Vec<String> = FIG3.split('\n').map(str::to_owned).collect();
        let l = line.as_u64().expect("a line") as usize;
        lines[l].insert_str(8, "// ");
        lines.join("\n")
    };
    let delta = client
        .request(
            "textDocument/semanticTokens/full/delta",
            json!({ "textDocument": { "uri": machine }, "previousResultId": full["resultId"] }),
        )
        .await;
    let edits = delta["edits"].as_array().expect("a delta");
    let mut data: Vec<Value> = full["data"].as_array().expect("data").clone();
    for edit in edits.iter().rev() {
        let start = edit["start"].as_u64().expect("start") as usize;
        let count = edit["deleteCount"].as_u64().expect("count") as usize;
        let new: Vec<Value> = edit["data"].as_array().cloned().unwrap_or_default();
        data.splice(start..start + count, new);
    }
    let fresh = client
        .request(
            "textDocument/semanticTokens/full",
            json!({ "textDocument": { "uri": machine } }),
        )
        .await;
    assert_eq!(data, *fresh["data"].as_array().expect("data"));
    assert!(
        decode(&edited, &data, &legend)
            .iter()
            .any(|t| t.0.starts_with("// maxDist") && t.1 == "comment")
    );
    // An unknown previous id gets the full tokens.
    let full_again = client
        .request(
            "textDocument/semanticTokens/full/delta",
            json!({ "textDocument": { "uri": machine }, "previousResultId": "nope" }),
        )
        .await;
    assert!(full_again["data"].is_array());
}

fn markdown(hover: &Value) -> &str {
    hover["contents"]["value"]
        .as_str()
        .unwrap_or_else(|| panic!("a markdown hover: {hover}"))
}

#[tokio::test]
async fn hovers_parameters_inputs_states_and_the_residual() {
    let (mut client, _dir, root, machine, project) = fig3(full_capabilities()).await;
    let hover = client
        .request("textDocument/hover", at(&machine, FIG3, "maxDist = 80"))
        .await;
    expect![[r#"
        ```rsm
        param maxDist = 80 in [0, 500]
        ```

        Value: `80` · bounds: [0, 500]

        **Repairable**: a repair may change it."#]]
    .assert_eq(markdown(&hover));
    let hover = client
        .request("textDocument/hover", at(&machine, FIG3, "viewAng = "))
        .await;
    assert!(
        markdown(&hover)
            .contains("**Not repairable**: `viewAng → maxYLoc = maxDist * sin(viewAng)`"),
        "{hover}"
    );
    // An input, at the selected timestep (the first correction, t=5).
    let hover = client
        .request("textDocument/hover", at(&machine, FIG3, "ballLoc: vec2"))
        .await;
    assert!(
        markdown(&hover).ends_with("At run1 t=5: `(30, 40)`"),
        "{hover}"
    );
    // Inside the transition: the residual, the state returned, the correction.
    let hover = client
        .request("textDocument/hover", at(&machine, FIG3, "return KICK"))
        .await;
    expect![[r#"
        **run1 t=5: GOTO → GOTO, expected KICK ✗**

        Residual (repairable parameters kept symbolic):

        ```rsm
        if (0.05235987755982988 < aimMargin && 50 < maxDist && 40 < maxDist * 0.49999999999999994 && 5 > 2 + kickTimeout) {
          return KICK;
        } else {
          return GOTO;
        }
        ```"#]]
    .assert_eq(markdown(&hover));
    assert_eq!(hover["range"]["start"], position(FIG3, "return KICK", 0));
    // A state: its transitions.
    let hover = client
        .request("textDocument/hover", at(&machine, FIG3, "KICK, END"))
        .await;
    assert!(
        markdown(&hover).contains("Entered from: `GOTO`  \nLeaves to: `END`"),
        "{hover}"
    );
    // On the correction in srtr.toml: its residual.
    let toml = std::fs::read_to_string(root.join("srtr.toml")).expect("reads");
    client.open(&root.join("srtr.toml"), "toml").await;
    let hover = client
        .request(
            "textDocument/hover",
            at(&project, &toml, "expect = \"KICK\""),
        )
        .await;
    assert!(
        markdown(&hover).starts_with("**run1 t=5: GOTO → GOTO, expected KICK ✗**"),
        "{hover}"
    );
    // Outside the transition and off any name: nothing.
    let hover = client
        .request("textDocument/hover", at(&machine, FIG3, "  start START"))
        .await;
    assert_eq!(hover, Value::Null);
}

#[tokio::test]
async fn the_selected_timestep_drives_lens_hints_and_hover() {
    let (mut client, _dir, _root, machine, _) = fig3(full_capabilities()).await;
    let lenses = client
        .request(
            "textDocument/codeLens",
            json!({ "textDocument": { "uri": machine } }),
        )
        .await;
    assert_eq!(
        lenses[0]["command"]["title"],
        "run1 t=5: GOTO → GOTO, expected KICK ✗"
    );
    assert_eq!(
        lenses[0]["range"]["start"],
        position(FIG3, "transition {", 0)
    );

    let hints = client
        .request(
            "textDocument/inlayHint",
            json!({ "textDocument": { "uri": machine }, "range": { "start": { "line": 0, "character": 0 }, "end": { "line": 99, "character": 0 } } }),
        )
        .await;
    let labels: Vec<&str> = hints
        .as_array()
        .expect("hints")
        .iter()
        .map(|h| h["label"].as_str().expect("a label"))
        .collect();
    assert_eq!(
        labels,
        [
            "⇒ false",
            "⇒ true",
            "relLoc = (30, 40)",
            "aimErr = 0.0523599",
            "robotYAxis = (0, -1)",
            "relLocY = -40",
            "maxYLoc = 40",
            "⇒ false",
            "← returned at run1 t=5"
        ]
    );

    client.forget();
    let status = client
        .request(
            "workspace/executeCommand",
            json!({ "command": "srtr.selectTimestep", "arguments": [{ "uri": machine, "trace": "run1", "t": 2 }] }),
        )
        .await;
    assert_eq!(status["t"], 2);
    assert_eq!(status["summary"], "run1 t=2: GOTO → GOTO");
    // The client is asked to refresh the lenses and hints.
    assert!(
        client
            .server_requests
            .iter()
            .any(|r| r["method"] == "workspace/codeLens/refresh")
    );
    let lenses = client
        .request(
            "textDocument/codeLens",
            json!({ "textDocument": { "uri": machine } }),
        )
        .await;
    assert_eq!(lenses[0]["command"]["title"], "run1 t=2: GOTO → GOTO");
    let hover = client
        .request("textDocument/hover", at(&machine, FIG3, "return KICK"))
        .await;
    assert!(
        markdown(&hover).starts_with("**run1 t=2: GOTO → GOTO**"),
        "{hover}"
    );

    let error = client
        .request_raw(
            "workspace/executeCommand",
            json!({ "command": "srtr.selectTimestep", "arguments": [{ "uri": machine, "trace": "run1", "t": 99 }] }),
        )
        .await;
    assert_eq!(
        error["error"]["message"],
        "trace `run1` has no element at t=99 (it runs from t=0 to t=8)"
    );
    let error = client
        .request_raw(
            "workspace/executeCommand",
            json!({ "command": "srtr.selectTimestep", "arguments": [{ "project": "/etc/passwd", "trace": "run1", "t": 1 }] }),
        )
        .await;
    assert_eq!(
        error["error"]["message"],
        "no project `/etc/passwd` is loaded: open a machine it names first"
    );
    let error = client
        .request_raw(
            "workspace/executeCommand",
            json!({ "command": "srtr.selectTimestep", "arguments": [{ "uri": machine, "trace": "run9", "t": 1 }] }),
        )
        .await;
    assert_eq!(
        error["error"]["message"],
        "the project has no trace `run9` (traces: `run1`)"
    );

    let list = client
        .request(
            "workspace/executeCommand",
            json!({ "command": "srtr.listTimesteps", "arguments": [{ "uri": machine }] }),
        )
        .await;
    assert_eq!(
        list["corrections"][0],
        json!({ "trace": "run1", "t": 5, "expect": "KICK", "state": "GOTO", "note": list["corrections"][0]["note"] })
    );
    assert_eq!(list["selected"], json!({ "trace": "run1", "t": 2 }));
    assert_eq!(
        list["traces"][0]["timesteps"]
            .as_array()
            .expect("listed")
            .len(),
        9
    );
    assert_eq!(list["states"], json!(["START", "GOTO", "KICK", "END"]));
    let residual = client
        .request(
            "workspace/executeCommand",
            json!({ "command": "srtr.showResidual", "arguments": [{ "uri": machine }] }),
        )
        .await;
    assert!(
        residual["text"]
            .as_str()
            .expect("text")
            .starts_with("// run1 t=2: GOTO → GOTO\n"),
        "{residual}"
    );
}

/// The code actions at `range` of the document `uri`.
async fn code_actions(
    client: &mut Client,
    uri: &str,
    range: &Value,
    diagnostics: &[Value],
) -> Vec<Value> {
    let actions = client
        .request(
            "textDocument/codeAction",
            json!({ "textDocument": { "uri": uri }, "range": range, "context": { "diagnostics": diagnostics } }),
        )
        .await;
    actions.as_array().cloned().unwrap_or_default()
}

/// The repair action titled `title` at the transition, as the client gets
/// it (resolved or not).
async fn repair_action_titled(client: &mut Client, machine: &str, title: &str) -> Value {
    let at = position(FIG3, "transition", 0);
    let actions = code_actions(client, machine, &json!({ "start": at, "end": at }), &[]).await;
    let action = actions
        .iter()
        .find(|a| a["title"] == title)
        .unwrap_or_else(|| panic!("no {title:?} in {actions:?}"))
        .clone();
    assert_eq!(action["kind"], "refactor.rewrite.repair");
    action
}

async fn repair_action(client: &mut Client, machine: &str) -> Value {
    repair_action_titled(client, machine, "Repair parameters from 1 correction").await
}

fn check_repaired(text: &str) {
    let analysis = srtr_core::analyze(text);
    let machine = analysis.runnable().expect("still valid");
    let changed: Vec<(String, f64)> = machine
        .params
        .iter()
        .filter(|p| {
            let old = srtr_core::analyze(FIG3);
            let old = old
                .runnable()
                .expect("valid")
                .params
                .iter()
                .find(|o| o.name == p.name)
                .map(|o| o.value);
            old != Some(p.value)
        })
        .map(|p| (p.name.clone(), p.value))
        .collect();
    assert_eq!(changed.len(), 1, "{changed:?}");
    assert_eq!(changed[0].0, "maxDist");
    assert!(changed[0].1 > 80.0 && changed[0].1 <= 80.08, "{changed:?}");
}

#[tokio::test]
async fn the_repair_action_resolves_to_an_edit_of_maxdist_only() {
    let (mut client, _dir, _root, machine, _) = fig3(full_capabilities()).await;
    let action = repair_action(&mut client, &machine).await;
    assert!(
        action.get("edit").is_none(),
        "computed only when resolved: {action}"
    );
    client.forget();
    let resolved = client.request("codeAction/resolve", action).await;
    let edits = resolved["edit"]["changes"][&machine]
        .as_array()
        .expect("edits");
    assert_eq!(edits.len(), 1);
    check_repaired(&apply_edits(FIG3, edits));
    // It reported progress.
    assert!(
        client
            .server_requests
            .iter()
            .any(|r| r["method"] == "window/workDoneProgress/create")
    );
    let progress: Vec<&Value> = client
        .notifications
        .iter()
        .filter(|n| n["method"] == "$/progress")
        .collect();
    assert_eq!(
        progress.first().map(|p| &p["params"]["value"]["kind"]),
        Some(&json!("begin"))
    );
    // The server ends the progress before it answers, but the transport
    // may write the answer first: wait for the end.
    let end = client
        .notification("$/progress", |p| p["value"]["kind"] == "end")
        .await;
    assert_eq!(
        end["value"]["message"],
        "maxDist 80 → 80.01; 1 of 1 corrections hold"
    );
}

#[tokio::test]
async fn a_client_without_resolve_gets_the_edit_at_once() {
    let (mut client, _dir, _root, machine, _) = fig3(json!({})).await;
    let action = repair_action(&mut client, &machine).await;
    let edits = action["edit"]["changes"][&machine]
        .as_array()
        .expect("edits");
    check_repaired(&apply_edits(FIG3, edits));
    // The command form applies the edit through the client.
    client.forget();
    let result = client
        .request(
            "workspace/executeCommand",
            json!({ "command": "srtr.repair", "arguments": [{ "uri": machine }] }),
        )
        .await;
    assert_eq!(result["applied"], true);
    assert!(
        result["summary"]
            .as_str()
            .expect("a summary")
            .starts_with("maxDist 80 → 80.0"),
        "{result}"
    );
    let apply = client
        .server_requests
        .iter()
        .find(|r| r["method"] == "workspace/applyEdit")
        .expect("an applyEdit request");
    check_repaired(&apply_edits(
        FIG3,
        apply["params"]["edit"]["changes"][&machine]
            .as_array()
            .expect("edits"),
    ));
}

#[tokio::test]
async fn add_correction_edits_the_project_file_and_keeps_its_formatting() {
    let (mut client, _dir, root, machine, project) = fig3(full_capabilities()).await;
    let toml = std::fs::read_to_string(root.join("srtr.toml")).expect("reads");
    client
        .request(
            "workspace/executeCommand",
            json!({ "command": "srtr.selectTimestep", "arguments": [{ "uri": machine, "trace": "run1", "t": 7 }] }),
        )
        .await;
    let start = json!({ "line": 0, "character": 0 });
    let actions = code_actions(
        &mut client,
        &machine,
        &json!({ "start": start, "end": start }),
        &[],
    )
    .await;
    let titles: Vec<&str> = actions
        .iter()
        .map(|a| a["title"].as_str().expect("a title"))
        .collect();
    assert_eq!(
        titles,
        [
            "Repair parameters from 1 correction",
            "Add correction at t=7: expect START",
            "Add correction at t=7: expect KICK",
            "Add correction at t=7: expect END",
            "Add correction at t=7: not GOTO"
        ]
    );
    let add = &actions[3];
    let edits = add["edit"]["changes"][&project]
        .as_array()
        .expect("edits of srtr.toml");
    let new = apply_edits(&toml, edits);
    assert!(new.starts_with(&toml), "only appended:\n{new}");
    assert_eq!(
        &new[toml.len()..],
        "\n[[corrections]]\ntrace = \"run1\"\nt = 7\nexpect = \"END\"\n"
    );
    // The command form applies it through the client.
    client.forget();
    let result = client
        .request(
            "workspace/executeCommand",
            json!({ "command": "srtr.addCorrection", "arguments": [{ "uri": machine, "expect": "KICK" }] }),
        )
        .await;
    assert_eq!(result["applied"], true);
    let error = client
        .request_raw(
            "workspace/executeCommand",
            json!({ "command": "srtr.addCorrection", "arguments": [{ "uri": machine, "expect": "KIK" }] }),
        )
        .await;
    assert_eq!(
        error["error"]["message"],
        "`KIK` is not a state of `Attacker`; expected one of `START`, `GOTO`, `KICK`, `END`"
    );
}

/// The last `workspace/applyEdit` the server sent, applied to `text` of
/// `uri`.
fn applied_to(client: &Client, uri: &str, text: &str) -> String {
    let request = client
        .server_requests
        .iter()
        .rev()
        .find(|r| r["method"] == "workspace/applyEdit")
        .expect("an edit was sent");
    let edits = request["params"]["edit"]["changes"][uri]
        .as_array()
        .expect("edits of the file");
    apply_edits(text, edits)
}

/// With `corrections = "corrections.jsonl"` (SPEC §6), the file's
/// corrections are checked where the file is named, and "Add correction"
/// writes its line into the file, not into srtr.toml.
#[tokio::test]
async fn a_corrections_file_is_checked_and_gets_the_added_line() {
    let (dir, root) = fig3_copy();
    let toml = std::fs::read_to_string(root.join("srtr.toml")).expect("reads");
    let head = toml.split("[[corrections]]").next().expect("a head");
    std::fs::write(
        root.join("srtr.toml"),
        head.replace(
            "machine = \"attacker.rsm\"",
            "machine = \"attacker.rsm\"\ncorrections = \"corrections.jsonl\"",
        ),
    )
    .expect("writes");
    let lines = "{\"trace\": \"run1\", \"t\": 5, \"expect\": \"KICK\"}\n";
    std::fs::write(root.join("corrections.jsonl"), lines).expect("writes");
    let mut client = start();
    client.initialize(full_capabilities(), &root).await;
    let machine = client.open(&root.join("attacker.rsm"), "rsm").await;
    let project = uri(&root.join("srtr.toml"));
    let diagnostics = client.diagnostics(&project).await;
    let messages: Vec<&str> = diagnostics
        .iter()
        .filter_map(|d| d["message"].as_str())
        .collect();
    assert!(
        messages.iter().any(|m| m.contains(
            "at run1 t=5 (corrections.jsonl line 1) the machine returns `GOTO`, not `KICK`"
        )),
        "{messages:?}"
    );
    client
        .request(
            "workspace/executeCommand",
            json!({ "command": "srtr.selectTimestep", "arguments": [{ "uri": machine, "trace": "run1", "t": 7 }] }),
        )
        .await;
    let result = client
        .request(
            "workspace/executeCommand",
            json!({ "command": "srtr.addCorrection", "arguments": [{ "uri": machine, "expect": "END" }] }),
        )
        .await;
    assert_eq!(result["applied"], true);
    let file = uri(&root.join("corrections.jsonl"));
    assert_eq!(
        applied_to(&client, &file, lines),
        format!("{lines}{{\"trace\": \"run1\", \"t\": 7, \"expect\": \"END\"}}\n")
    );
    drop(dir);
}

/// "Should not have been S" and "keep this stretch" (SPEC §4.2) write
/// srtr.toml through the client; the correction with `expect_not` then
/// shows everywhere a correction does, with its margin where it holds.
#[tokio::test]
async fn expect_not_and_keep_edit_the_project_file_and_show_their_margin() {
    let (mut client, _dir, root, machine, project) = fig3(full_capabilities()).await;
    let path = root.join("srtr.toml");
    let toml = std::fs::read_to_string(&path).expect("reads");
    client
        .request(
            "workspace/executeCommand",
            json!({ "command": "srtr.selectTimestep", "arguments": [{ "uri": machine, "trace": "run1", "t": 7 }] }),
        )
        .await;
    let result = client
        .request(
            "workspace/executeCommand",
            json!({ "command": "srtr.addCorrection", "arguments": [{ "uri": machine, "expect": "KICK", "expectNot": true }] }),
        )
        .await;
    assert_eq!(result["applied"], true);
    let corrected = applied_to(&client, &project, &toml);
    assert_eq!(
        &corrected[toml.len()..],
        "\n[[corrections]]\ntrace = \"run1\"\nt = 7\nexpect_not = \"KICK\"\n"
    );
    // The stretch of the selected trace; then one named, to its end.
    let result = client
        .request(
            "workspace/executeCommand",
            json!({ "command": "srtr.addKeep", "arguments": [{ "uri": machine, "from": 0, "to": 4 }] }),
        )
        .await;
    assert_eq!(result["applied"], true);
    assert_eq!(
        &applied_to(&client, &project, &toml)[toml.len()..],
        "\n[[keep]]\ntrace = \"run1\"\nfrom = 0\nto = 4\n"
    );
    client
        .request(
            "workspace/executeCommand",
            json!({ "command": "srtr.addKeep", "arguments": [{ "project": path, "trace": "run1", "from": 6 }] }),
        )
        .await;
    assert_eq!(
        &applied_to(&client, &project, &toml)[toml.len()..],
        "\n[[keep]]\ntrace = \"run1\"\nfrom = 6\n"
    );
    for (arguments, message) in [
        (
            json!({ "uri": machine, "trace": "run2" }),
            "`run2` is not a trace of the project; expected one of `run1`",
        ),
        (
            json!({ "uri": machine, "from": 20, "to": 30 }),
            "trace `run1` runs from t=0 to t=8; the stretch t=20..=30 is outside it",
        ),
        (
            json!({ "uri": machine, "from": 4, "to": 2 }),
            "the stretch to keep is empty: `from` (4) is after `to` (2)",
        ),
    ] {
        let error = client
            .request_raw(
                "workspace/executeCommand",
                json!({ "command": "srtr.addKeep", "arguments": [arguments] }),
            )
            .await;
        assert_eq!(error["error"]["message"], message, "{error}");
    }

    // The editor takes the edit; with `maxDist = 70` the robot at t=7 goes
    // on to the ball until maxDist passes 80: the correction holds with a
    // margin of 10.
    let opened = client.open_text(&path, "toml", &corrected).await;
    assert_eq!(opened, project);
    client.diagnostics_of(&project, 1).await;
    let machine_text = FIG3.replace("param maxDist = 80", "param maxDist = 70");
    client
        .notify(
            "textDocument/didChange",
            json!({
                "textDocument": { "uri": machine, "version": 2 },
                "contentChanges": [{ "text": machine_text }],
            }),
        )
        .await;
    client.diagnostics_of(&machine, 2).await;
    let lenses = client
        .request(
            "textDocument/codeLens",
            json!({ "textDocument": { "uri": machine } }),
        )
        .await;
    assert_eq!(
        lenses[0]["command"]["title"],
        "run1 t=7: GOTO → GOTO, expected not KICK ✓, margin 10"
    );
    let hover = client
        .request(
            "textDocument/hover",
            at(&machine, &machine_text, "return KICK"),
        )
        .await;
    assert!(
        markdown(&hover).starts_with("**run1 t=7: GOTO → GOTO, expected not KICK ✓, margin 10**"),
        "{hover}"
    );
    let lenses = client
        .request(
            "textDocument/codeLens",
            json!({ "textDocument": { "uri": project } }),
        )
        .await;
    let titles: Vec<&str> = lenses
        .as_array()
        .expect("lenses")
        .iter()
        .map(|l| l["command"]["title"].as_str().expect("a title"))
        .collect();
    // Only the selected correction's margin: each costs a small repair.
    assert_eq!(
        titles,
        [
            "run1 t=5: GOTO → GOTO, expected KICK ✗",
            "run1 t=7: GOTO → GOTO, expected not KICK ✓, margin 10 (selected)"
        ]
    );
    let hover = client
        .request("textDocument/hover", at(&project, &corrected, "expect_not"))
        .await;
    assert!(
        markdown(&hover).starts_with("**run1 t=7: GOTO → GOTO, expected not KICK ✓, margin 10**"),
        "{hover}"
    );
    let listed = client
        .request(
            "workspace/executeCommand",
            json!({ "command": "srtr.listTimesteps", "arguments": [{ "uri": machine }] }),
        )
        .await;
    assert_eq!(listed["corrections"][0]["expect"], "KICK");
    assert_eq!(
        listed["corrections"][1],
        json!({ "trace": "run1", "t": 7, "expect_not": ["KICK"], "state": "GOTO", "note": null })
    );
    // Renaming KICK renames it in `expect_not` too.
    let mut params = at(&machine, &machine_text, "KICK;");
    params["newName"] = json!("SHOOT");
    let edit = client.request("textDocument/rename", params).await;
    let renamed = apply_edits(
        &corrected,
        edit["changes"][&project].as_array().expect("project edits"),
    );
    assert_eq!(renamed, corrected.replace("\"KICK\"", "\"SHOOT\""));
}

#[tokio::test]
async fn navigation_symbols_folding_and_formatting() {
    let (mut client, _dir, root, machine, project) = fig3(full_capabilities()).await;
    let definition = client
        .request("textDocument/definition", at(&machine, FIG3, "maxDist &&"))
        .await;
    assert_eq!(
        definition["range"]["start"],
        position(FIG3, "maxDist = 80", 0)
    );
    let mut params = at(&machine, FIG3, "maxDist = 80");
    params["context"] = json!({ "includeDeclaration": true });
    let references = client.request("textDocument/references", params).await;
    assert_eq!(references.as_array().expect("references").len(), 3);

    // Renaming a state renames the corrections that expect it too.
    let mut params = at(&machine, FIG3, "KICK;");
    params["newName"] = json!("SHOOT");
    let prepared = client
        .request("textDocument/prepareRename", at(&machine, FIG3, "KICK;"))
        .await;
    assert_eq!(prepared["start"], position(FIG3, "KICK;", 0));
    let edit = client.request("textDocument/rename", params).await;
    let renamed = apply_edits(
        FIG3,
        edit["changes"][&machine].as_array().expect("machine edits"),
    );
    assert_eq!(renamed, FIG3.replace("KICK", "SHOOT"));
    let toml = std::fs::read_to_string(root.join("srtr.toml")).expect("reads");
    let toml_renamed = apply_edits(
        &toml,
        edit["changes"][&project].as_array().expect("project edits"),
    );
    assert_eq!(toml_renamed, toml.replace("\"KICK\"", "\"SHOOT\""));
    let mut params = at(&machine, FIG3, "KICK;");
    params["newName"] = json!("GOTO");
    let error = client.request_raw("textDocument/rename", params).await;
    assert_eq!(error["error"]["message"], "`GOTO` is already declared");

    let symbols = client
        .request(
            "textDocument/documentSymbol",
            json!({ "textDocument": { "uri": machine } }),
        )
        .await;
    assert_eq!(symbols[0]["name"], "Attacker");
    let children: Vec<&str> = symbols[0]["children"]
        .as_array()
        .expect("children")
        .iter()
        .map(|c| c["name"].as_str().expect("a name"))
        .collect();
    assert_eq!(children.len(), 16, "{children:?}");
    assert_eq!(children[13], "viewAng");

    let folds = client
        .request(
            "textDocument/foldingRange",
            json!({ "textDocument": { "uri": machine } }),
        )
        .await;
    assert_eq!(folds[0]["startLine"], 1);
    assert_eq!(folds.as_array().expect("folds").len(), 7);

    let edits = client
        .request("textDocument/formatting", json!({ "textDocument": { "uri": machine }, "options": { "tabSize": 2, "insertSpaces": true } }))
        .await;
    assert_eq!(edits, json!([]), "the sample is canonical");
    formatting_restores_a_messy_line(&mut client, &machine).await;
}

/// Makes a line of the open fig3 `machine` messy (version 2) and formats
/// it: the edits give the sample back.
async fn formatting_restores_a_messy_line(client: &mut Client, machine: &str) {
    let messy = FIG3.replace("  param kickTimeout = 2;", "param   kickTimeout=2 ;");
    client
        .notify(
            "textDocument/didChange",
            json!({ "textDocument": { "uri": machine, "version": 2 }, "contentChanges": [{ "text": messy }] }),
        )
        .await;
    let edits = client
        .request("textDocument/formatting", json!({ "textDocument": { "uri": machine }, "options": { "tabSize": 2, "insertSpaces": true } }))
        .await;
    assert_eq!(apply_edits(&messy, edits.as_array().expect("edits")), FIG3);
}

#[tokio::test]
async fn formatting_is_registered_for_machines_when_the_client_can_take_a_registration() {
    // A client that registers formatting itself (VS Code): no static
    // capability, which it would apply to every document it sends, YAML
    // and TOML included; a registration for machines instead.
    let mut capabilities = full_capabilities();
    capabilities["textDocument"]["formatting"] = json!({ "dynamicRegistration": true });
    let (dir, root) = fig3_copy();
    let mut client = start();
    let result = client.initialize(capabilities, &root).await;
    assert_eq!(
        result["capabilities"].get("documentFormattingProvider"),
        None,
        "{result}"
    );
    let registration = client.server_request("client/registerCapability").await;
    let formatting = registration["params"]["registrations"]
        .as_array()
        .expect("registrations")
        .iter()
        .find(|r| r["method"] == "textDocument/formatting")
        .cloned()
        .expect("formatting is registered");
    assert_eq!(
        formatting["registerOptions"]["documentSelector"],
        json!([{ "language": "rsm" }, { "pattern": "**/*.rsm" }])
    );
    // Machines still format.
    let machine = client.open(&root.join("attacker.rsm"), "rsm").await;
    formatting_restores_a_messy_line(&mut client, &machine).await;
    drop(dir);

    // A client that cannot register it gets the static capability.
    let (_dir, root) = fig3_copy();
    let mut client = start();
    let result = client.initialize(full_capabilities(), &root).await;
    assert_eq!(result["capabilities"]["documentFormattingProvider"], true);
}

#[tokio::test]
async fn requests_for_documents_not_open_answer_nothing() {
    let (mut client, _dir, root, _, _) = fig3(full_capabilities()).await;
    let other = uri(&root.join("other.rsm"));
    let position =
        json!({ "textDocument": { "uri": other }, "position": { "line": 0, "character": 0 } });
    assert_eq!(
        client.request("textDocument/hover", position.clone()).await,
        Value::Null
    );
    assert_eq!(
        client.request("textDocument/definition", position).await,
        Value::Null
    );
    assert_eq!(
        client
            .request(
                "textDocument/semanticTokens/full",
                json!({ "textDocument": { "uri": other } })
            )
            .await,
        Value::Null
    );
    let warning = client
        .notification("window/logMessage", |p| p["type"] == 2)
        .await;
    assert!(
        warning["message"]
            .as_str()
            .expect("a message")
            .contains("which is not open")
    );
}

#[tokio::test]
async fn watched_project_and_trace_files_reload() {
    let (mut client, _dir, root, machine, project) = fig3(full_capabilities()).await;
    // The server asked to watch the project files and traces.
    // Sent from a task after `initialized`: wait for it.
    let registration = client.server_request("client/registerCapability").await;
    let registrations = registration["params"]["registrations"]
        .as_array()
        .expect("registrations");
    let watch = registrations
        .iter()
        .find(|r| r["method"] == "workspace/didChangeWatchedFiles")
        .expect("a registration of watched files");
    let watchers = &watch["registerOptions"]["watchers"];
    assert_eq!(watchers[0]["globPattern"], "**/srtr.toml");

    // A second correction written to disk (the file is not open).
    let toml_path = root.join("srtr.toml");
    let toml = std::fs::read_to_string(&toml_path).expect("reads");
    std::fs::write(
        &toml_path,
        format!("{toml}\n[[corrections]]\ntrace = \"run1\"\nt = 6\nexpect = \"KICK\"\n"),
    )
    .expect("writes");
    client.forget();
    client
        .notify(
            "workspace/didChangeWatchedFiles",
            json!({ "changes": [{ "uri": project, "type": 2 }] }),
        )
        .await;
    let diagnostics = client.diagnostics(&project).await;
    assert_eq!(diagnostics.len(), 2, "{diagnostics:?}");
    let action = repair_action_titled(
        &mut client,
        &machine,
        "Repair parameters from 2 corrections",
    )
    .await;
    assert_eq!(action["kind"], "refactor.rewrite.repair");

    // The trace rewritten so that t=5 and t=6 are gone: both corrections
    // now name missing timesteps.
    let trace_path = root.join("traces/run1.jsonl");
    let trace = std::fs::read_to_string(&trace_path).expect("reads");
    let kept: Vec<&str> = trace
        .lines()
        .filter(|l| !l.starts_with("{\"t\": 5,") && !l.starts_with("{\"t\": 6,"))
        .collect();
    std::fs::write(&trace_path, kept.join("\n") + "\n").expect("writes");
    client.forget();
    client
        .notify(
            "workspace/didChangeWatchedFiles",
            json!({ "changes": [{ "uri": uri(&trace_path), "type": 2 }] }),
        )
        .await;
    let diagnostics = client.diagnostics(&project).await;
    let messages: Vec<&str> = diagnostics
        .iter()
        .map(|d| d["message"].as_str().expect("a message"))
        .collect();
    assert_eq!(
        messages,
        [
            "trace `run1` has no t 5: it runs from t 0 to t 8; the nearest are t 4 and t 7",
            "trace `run1` has no t 6: it runs from t 0 to t 8; the nearest are t 4 and t 7"
        ]
    );
}

#[tokio::test]
async fn a_quick_fix_declares_a_missing_state() {
    let (mut client, _dir, _root, machine, _) = fig3(full_capabilities()).await;
    let broken = FIG3.replace("return END;", "return DONE;");
    client
        .notify(
            "textDocument/didChange",
            json!({ "textDocument": { "uri": machine, "version": 2 }, "contentChanges": [{ "text": broken }] }),
        )
        .await;
    let diagnostics = client.diagnostics_of(&machine, 2).await;
    let error = diagnostics
        .iter()
        .find(|d| d["severity"] == 1)
        .expect("an unknown state")
        .clone();
    let actions = code_actions(
        &mut client,
        &machine,
        &error["range"],
        std::slice::from_ref(&error),
    )
    .await;
    let fix = actions
        .iter()
        .find(|a| a["kind"] == "quickfix")
        .expect("a quick fix")
        .clone();
    assert_eq!(fix["title"], "declare state `DONE`");
    let fixed = apply_edits(
        &broken,
        fix["edit"]["changes"][&machine].as_array().expect("edits"),
    );
    assert!(
        fixed.contains("states START, GOTO, KICK, END, DONE;"),
        "{fixed}"
    );
    assert!(!srtr_core::analyze(&fixed).has_errors());
}

#[tokio::test]
async fn the_editors_repair_settings_apply_where_the_project_sets_none() {
    let (_dir, root) = fig3_copy();
    // A project without `[repair]`.
    let toml = std::fs::read_to_string(root.join("srtr.toml")).expect("reads");
    let from = toml.find("[repair]").expect("a repair table");
    let to = toml.find("[traces]").expect("traces");
    std::fs::write(
        root.join("srtr.toml"),
        format!("{}{}", &toml[..from], &toml[to..]),
    )
    .expect("writes");
    let mut client = start();
    client
        .request(
            "initialize",
            json!({
                "processId": null,
                "rootUri": uri(&root),
                "capabilities": {},
                "initializationOptions": { "repair": { "penalty": 1e-12 } },
            }),
        )
        .await;
    client.notify("initialized", json!({})).await;
    let machine = client.open(&root.join("attacker.rsm"), "rsm").await;
    client.diagnostics(&uri(&root.join("srtr.toml"))).await;
    // Even the least move of maxDist (past 80, by about 1e-10) costs more
    // than H = 1e-12.
    let action = repair_action(&mut client, &machine).await;
    assert_eq!(
        action["disabled"]["reason"],
        // The reason `srtr repair --penalty 1e-12` gives for the correction.
        "changing nothing is the best repair (penalty 1e-12): run1 t=5: left violated: the change it needs costs 8e-8, more than the penalty 1e-12"
    );
    // The editor's settings change.
    client
        .notify(
            "workspace/didChangeConfiguration",
            json!({ "settings": { "srtr": { "repair": { "penalty": 1 } } } }),
        )
        .await;
    let action = repair_action(&mut client, &machine).await;
    check_repaired(&apply_edits(
        FIG3,
        action["edit"]["changes"][&machine]
            .as_array()
            .expect("edits"),
    ));
}

#[tokio::test]
async fn the_newest_project_text_wins_whatever_order_reloads_finish_in() {
    let (mut client, _dir, root, _machine, project) = fig3(full_capabilities()).await;
    let toml = std::fs::read_to_string(root.join("srtr.toml")).expect("reads");
    let added = format!("{toml}\n[[corrections]]\ntrace = \"run1\"\nt = 2\nexpect = \"KICK\"\n");
    // Opened and changed at once, as an editor applying an edit does.
    client
        .open_text(&root.join("srtr.toml"), "toml", &toml)
        .await;
    client
        .notify(
            "textDocument/didChange",
            json!({ "textDocument": { "uri": project, "version": 2 }, "contentChanges": [{ "text": added }] }),
        )
        .await;
    let diagnostics = client.diagnostics_of(&project, 2).await;
    assert_eq!(diagnostics.len(), 2, "{diagnostics:?}");
    let lenses = client
        .request(
            "textDocument/codeLens",
            json!({ "textDocument": { "uri": project } }),
        )
        .await;
    assert_eq!(lenses.as_array().expect("lenses").len(), 2);
}

#[tokio::test]
async fn the_selection_shows_the_recorded_state_while_the_machine_has_errors() {
    let (mut client, _dir, _root, machine, _) = fig3(full_capabilities()).await;
    client
        .notify(
            "textDocument/didChange",
            json!({ "textDocument": { "uri": machine, "version": 2 }, "contentChanges": [{ "text": FIG3.replace("return END;", "return END") }] }),
        )
        .await;
    client.diagnostics_of(&machine, 2).await;
    let status = client
        .request(
            "workspace/executeCommand",
            json!({ "command": "srtr.selectTimestep", "arguments": [{ "uri": machine, "trace": "run1", "t": 2 }] }),
        )
        .await;
    assert_eq!(status["state"], "GOTO");
    assert_eq!(
        status["summary"],
        Value::Null,
        "no summary without a runnable machine"
    );
}

/// A sparse trace — nanosecond stamps used as `t` — spans up to 2^64 values
/// of `t`: listing its timesteps walks the elements it holds, not its range,
/// and the server still answers afterwards.
#[tokio::test]
async fn list_timesteps_answers_at_once_on_a_sparse_trace() {
    let (dir, root) = fig3_copy();
    let trace = root.join("traces/run1.jsonl");
    let text = std::fs::read_to_string(&trace).expect("reads");
    let last = text.lines().last().expect("a last line");
    let sparse = text.replace(
        last,
        &last.replacen("\"t\": 8", "\"t\": 1000000000000000", 1),
    );
    assert_ne!(sparse, text, "the last element moved to t = 10^15");
    std::fs::write(&trace, sparse).expect("writes");
    let mut client = start();
    client.initialize(full_capabilities(), &root).await;
    let machine = client.open(&root.join("attacker.rsm"), "rsm").await;
    client.diagnostics(&uri(&root.join("srtr.toml"))).await;

    let list = tokio::time::timeout(
        std::time::Duration::from_secs(30),
        client.request(
            "workspace/executeCommand",
            json!({ "command": "srtr.listTimesteps", "arguments": [{ "uri": machine }] }),
        ),
    )
    .await
    .expect("srtr.listTimesteps answers");
    let listed: Vec<u64> = list["traces"][0]["timesteps"]
        .as_array()
        .expect("listed")
        .iter()
        .map(|step| step["t"].as_u64().expect("a t"))
        .collect();
    assert_eq!(listed, [0, 1, 2, 3, 4, 5, 6, 7, 1_000_000_000_000_000]);
    assert_eq!(list["traces"][0]["last"], 1_000_000_000_000_000_u64);
    let hover = client
        .request("textDocument/hover", at(&machine, FIG3, "return KICK"))
        .await;
    assert!(!hover.is_null(), "the server still answers");
    client.shutdown().await;
    drop(dir);
}

/// Opens run side by side; every message after them still sees each
/// document opened before it, and changes apply in the order they came.
#[tokio::test]
async fn messages_after_many_opens_see_every_opened_document() {
    let (dir, root) = fig3_copy();
    let mut client = start();
    client.initialize(full_capabilities(), &root).await;
    const OPENS: usize = 200;
    // The last one is big: its parse is still under way when the messages
    // after it come.
    let padding: String = (0..3_000)
        .map(|i| format!("  param pad{i} = {i};\n"))
        .collect();
    let machine = |name: &str, i: usize| {
        let text = FIG3.replace("machine Attacker", &format!("machine {name}"));
        if i == OPENS - 1 {
            text.replacen("{\n", &format!("{{\n{padding}"), 1)
        } else {
            text
        }
    };
    let mut uris = Vec::new();
    for i in 0..OPENS {
        let text = machine(&format!("Attacker{i}"), i);
        uris.push(
            client
                .open_text(&dir.path().join(format!("m{i}.rsm")), "rsm", &text)
                .await,
        );
    }
    let last = OPENS - 1;
    // At once, with the opens still under way: a change of the last, then
    // requests on it and on the first.
    client
        .notify(
            "textDocument/didChange",
            json!({
                "textDocument": { "uri": uris[last], "version": 2 },
                "contentChanges": [{ "text": machine("Changed", last) }],
            }),
        )
        .await;
    let machines = |symbols: &Value| -> Vec<String> {
        symbols
            .as_array()
            .map(|s| {
                s.iter()
                    .filter(|s| s["kind"] == json!(5))
                    .filter_map(|s| s["name"].as_str().map(str::to_owned))
                    .collect()
            })
            .unwrap_or_default()
    };
    let changed = client
        .request(
            "textDocument/documentSymbol",
            json!({ "textDocument": { "uri": uris[last] } }),
        )
        .await;
    assert_eq!(machines(&changed), ["Changed"], "{changed}");
    let first = client
        .request(
            "textDocument/documentSymbol",
            json!({ "textDocument": { "uri": uris[0] } }),
        )
        .await;
    assert_eq!(machines(&first), ["Attacker0"], "{first}");
    let found = client
        .request("workspace/symbol", json!({ "query": "Attacker" }))
        .await;
    assert_eq!(
        machines(&found).len(),
        OPENS - 1,
        "every machine but the renamed one: {found}"
    );
    // Every document got its diagnostics, the changed one at version 2.
    client.diagnostics_of(&uris[0], 1).await;
    client.diagnostics_of(&uris[last], 2).await;
    let complaints: Vec<&Value> = client
        .notifications
        .iter()
        .filter(|n| n["method"] == "window/logMessage")
        .filter(|n| {
            n["params"]["message"]
                .as_str()
                .is_some_and(|m| m.contains("not open"))
        })
        .collect();
    assert!(complaints.is_empty(), "{complaints:?}");
    client.shutdown().await;
}
