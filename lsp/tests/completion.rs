//! Completion, signature help, document highlight and workspace symbols
//! over the protocol (SPEC §8), whole results compared: in a machine (on
//! half-typed lines, where the syntax tree has errors, and at the ends of
//! the file) and in `srtr.toml`.

mod support;

use serde_json::{Value, json};
use support::{TestClient, fig3_copy, full_capabilities, uri};
use tokio::io::{DuplexStream, ReadHalf, WriteHalf};

type Client = TestClient<ReadHalf<DuplexStream>, WriteHalf<DuplexStream>>;

fn start() -> Client {
    let (client_end, server_end) = tokio::io::duplex(1 << 20);
    let (server_read, server_write) = tokio::io::split(server_end);
    tokio::spawn(srtr_lsp::serve(server_read, server_write));
    let (read, write) = tokio::io::split(client_end);
    TestClient::new(read, write)
}

/// The position of the end of the first `needle` in `text`.
fn after(text: &str, needle: &str) -> Value {
    let offset = text.find(needle).expect("the needle is there") + needle.len();
    let line = text[..offset].matches('\n').count();
    let column = text[..offset]
        .rsplit('\n')
        .next()
        .unwrap_or("")
        .encode_utf16()
        .count();
    json!({ "line": line, "character": column })
}

fn with_snippets() -> Value {
    let mut capabilities = full_capabilities();
    capabilities["textDocument"]["completion"] =
        json!({ "completionItem": { "snippetSupport": true } });
    capabilities
}

/// Each item as `label kind detail → new text`, and the range of the first.
fn shown(list: &Value) -> (Vec<String>, Value) {
    assert_eq!(list["isIncomplete"], false, "{list}");
    let items = list["items"].as_array().expect("items");
    let lines = items
        .iter()
        .map(|item| {
            format!(
                "{} {} {} → {}",
                item["label"].as_str().unwrap_or("?"),
                item["kind"],
                item["detail"].as_str().unwrap_or("-"),
                item["textEdit"]["newText"].as_str().unwrap_or("?")
            )
        })
        .collect();
    let range = items
        .first()
        .map(|i| i["textEdit"]["range"].clone())
        .unwrap_or(Value::Null);
    (lines, range)
}

async fn complete(client: &mut Client, uri: &str, position: Value) -> Value {
    client
        .request(
            "textDocument/completion",
            json!({ "textDocument": { "uri": uri }, "position": position }),
        )
        .await
}

/// fig3 with the correction's moment selected (run1 t=5): after `return`,
/// the states; in a half-typed `let` (an error in the tree), the lets in
/// scope with their values at the moment, then the names; `.x`/`.y` on a
/// vec2; a builtin as a snippet.
#[tokio::test]
async fn completion_in_a_machine_on_half_typed_lines() {
    let (_dir, root) = fig3_copy();
    let mut client = start();
    client.initialize(with_snippets(), &root).await;
    let path = root.join("attacker.rsm");
    let fig3 = std::fs::read_to_string(&path).expect("reads");
    let machine = client.open(&path, "rsm").await;
    client.diagnostics(&machine).await;

    let (items, range) =
        shown(&complete(&mut client, &machine, after(&fig3, "      return ")).await);
    assert_eq!(
        items,
        [
            "START 20 state (start) → START",
            "GOTO 20 state → GOTO",
            "KICK 20 state → KICK",
            "END 20 state (final) → END",
            "state 14 - → state",
        ]
    );
    // Nothing typed yet: the range is empty, at the cursor.
    assert_eq!(range["start"], range["end"]);

    // Type half a line: `let d = norm(re` with no `)` or `;`.
    let cut = fig3.find("      let aimErr").expect("there");
    let typed = format!("{}      let d = norm(re\n{}", &fig3[..cut], &fig3[cut..]);
    client
        .notify(
            "textDocument/didChange",
            json!({
                "textDocument": { "uri": machine, "version": 2 },
                "contentChanges": [{ "text": typed }],
            }),
        )
        .await;
    let list = complete(&mut client, &machine, after(&typed, "norm(re")).await;
    let (items, range) = shown(&list);
    assert_eq!(items[0], "relLoc 6 let relLoc: vec2 → relLoc", "{items:?}");
    assert_eq!(items[1], "ballLoc 6 input ballLoc: vec2 → ballLoc");
    assert!(
        items.contains(&"maxDist 21 param maxDist = 80 in [0, 500] → maxDist".to_owned()),
        "{items:?}"
    );
    assert!(
        items.contains(
            &"clamp 3 clamp(x: num, lo: num, hi: num) -> num → clamp(${1:x}, ${2:lo}, ${3:hi})"
                .to_owned()
        ),
        "{items:?}"
    );
    assert!(!items.iter().any(|i| i.starts_with("d ")), "{items:?}");
    // The typed `re` is what the item replaces.
    let at = after(&typed, "norm(");
    assert_eq!(range["start"], at);
    assert_eq!(range["end"], after(&typed, "norm(re"));

    // The docs: a parameter's repairability; no values while the machine
    // has errors (there is no moment to show).
    let items = list["items"].as_array().expect("items");
    let doc = |label: &str| {
        items
            .iter()
            .find(|i| i["label"] == label)
            .map(|i| i["documentation"]["value"].clone())
            .unwrap_or(Value::Null)
    };
    assert_eq!(
        doc("viewAng"),
        Value::Null,
        "unknown while the machine has errors"
    );
    assert_eq!(
        doc("aimMargin"),
        json!("Largest aim error at which the robot may kick.")
    );

    // Back to the valid machine: the values at run1 t=5 are in the docs.
    client
        .notify(
            "textDocument/didChange",
            json!({
                "textDocument": { "uri": machine, "version": 3 },
                "contentChanges": [{ "text": fig3 }],
            }),
        )
        .await;
    client.diagnostics_of(&machine, 3).await;
    let list = complete(&mut client, &machine, after(&fig3, "norm(")).await;
    let items = list["items"].as_array().expect("items");
    let doc = |label: &str| {
        items
            .iter()
            .find(|i| i["label"] == label)
            .map(|i| i["documentation"]["value"].clone())
            .unwrap_or(Value::Null)
    };
    assert_eq!(doc("relLoc"), json!("At run1 t=5: `(30, 40)`"));
    assert_eq!(doc("maxDist"), json!("Repairable: a repair may change it."));
    assert_eq!(
        doc("viewAng"),
        json!("Not repairable: `sin` is transcendental.")
    );

    // `.` after a vec2.
    let (items, _) = shown(&complete(&mut client, &machine, after(&fig3, "norm(relLoc")).await);
    assert!(items.iter().all(|i| !i.starts_with("x ")), "{items:?}");
    let dotted = fig3.replacen("norm(relLoc)", "norm(relLoc.)", 1);
    client
        .notify(
            "textDocument/didChange",
            json!({
                "textDocument": { "uri": machine, "version": 4 },
                "contentChanges": [{ "text": dotted }],
            }),
        )
        .await;
    let (items, _) = shown(&complete(&mut client, &machine, after(&dotted, "norm(relLoc.")).await);
    assert_eq!(items, ["x 5 num → x", "y 5 num → y"]);
}

#[tokio::test]
async fn completion_at_the_ends_of_a_file_and_without_snippets() {
    let (_dir, root) = fig3_copy();
    let mut client = start();
    // No snippet support: builtins insert their name alone.
    client.initialize(full_capabilities(), &root).await;
    let path = root.join("empty.rsm");
    let empty = client.open_text(&path, "rsm", "").await;
    let (items, _) =
        shown(&complete(&mut client, &empty, json!({ "line": 0, "character": 0 })).await);
    assert_eq!(items, ["machine 14 - → machine"]);

    let fig3_path = root.join("attacker.rsm");
    let fig3 = std::fs::read_to_string(&fig3_path).expect("reads");
    let machine = client.open(&fig3_path, "rsm").await;
    let lines = fig3.lines().count();
    // After the last `}`: one machine per file, nothing to add.
    let (items, _) = shown(
        &complete(
            &mut client,
            &machine,
            json!({ "line": lines, "character": 0 }),
        )
        .await,
    );
    assert_eq!(items, Vec::<String>::new());
    // Far past the end: the end.
    let (items, _) = shown(
        &complete(
            &mut client,
            &machine,
            json!({ "line": lines + 40, "character": 9 }),
        )
        .await,
    );
    assert_eq!(items, Vec::<String>::new());
    let (items, _) = shown(&complete(&mut client, &machine, after(&fig3, "if (")).await);
    assert!(
        items.contains(&"abs 3 abs(x: num) -> num → abs".to_owned()),
        "{items:?}"
    );
}

/// In srtr.toml: keys of the table not yet set, a correction's trace,
/// its expected state and its t (each timestep with the state recorded).
#[tokio::test]
async fn completion_in_the_project_file() {
    let (_dir, root) = fig3_copy();
    let mut client = start();
    client.initialize(with_snippets(), &root).await;
    let path = root.join("srtr.toml");
    let original = std::fs::read_to_string(&path).expect("reads");
    let project = client.open(&path, "toml").await;
    client.diagnostics(&project).await;
    let edit = |text: String, version: i64| {
        json!({
            "textDocument": { "uri": project, "version": version },
            "contentChanges": [{ "text": text }],
        })
    };

    let typed = format!("{original}\n[[corrections]]\ntrace = \"");
    client
        .notify("textDocument/didChange", edit(typed.clone(), 2))
        .await;
    let (items, _) = shown(&complete(&mut client, &project, after(&typed, "trace = \"")).await);
    assert_eq!(items, ["run1 5 trace → run1\""]);

    let typed = format!("{original}\n[[corrections]]\ntrace = \"run1\"\nexpect = \"K");
    client
        .notify("textDocument/didChange", edit(typed.clone(), 3))
        .await;
    let (items, range) =
        shown(&complete(&mut client, &project, after(&typed, "expect = \"K")).await);
    assert_eq!(
        items,
        [
            "START 20 state → START\"",
            "GOTO 20 state → GOTO\"",
            "KICK 20 state → KICK\"",
            "END 20 state → END\""
        ]
    );
    assert_eq!(range["end"]["character"], 11);
    assert_eq!(range["start"]["character"], 10);

    let typed = format!("{original}\n[[corrections]]\nt = \ntrace = \"run1\"\n");
    client
        .notify("textDocument/didChange", edit(typed.clone(), 4))
        .await;
    let (items, _) = shown(&complete(&mut client, &project, after(&typed, "\nt = ")).await);
    assert_eq!(items.len(), 9, "{items:?}");
    assert_eq!(items[0], "0 5 recorded START → 0");
    assert_eq!(items[5], "5 5 recorded GOTO → 5");

    let typed = format!("{original}\n[[corrections]]\ntrace = \"run1\"\n");
    client
        .notify("textDocument/didChange", edit(typed.clone(), 5))
        .await;
    let end = json!({ "line": typed.lines().count(), "character": 0 });
    let (items, _) = shown(&complete(&mut client, &project, end).await);
    assert_eq!(
        items,
        [
            "t 5 the timestep → t = $0",
            "time 5 seconds since the recording's first message (instead of t) → time = $0",
            "expect 5 the state the machine should return → expect = $0",
            "expect_not 5 a state (or a list) it should not return, instead of expect → expect_not = $0",
            "note 5 why, for the reader → note = $0",
        ]
    );
    let typed = format!("{original}\n[");
    client
        .notify("textDocument/didChange", edit(typed.clone(), 6))
        .await;
    let end = json!({ "line": typed.lines().count() - 1, "character": 1 });
    let (items, _) = shown(&complete(&mut client, &project, end).await);
    assert_eq!(
        items[0],
        "repair 14 penalty, cost and timeout of the repair → repair"
    );
    assert!(
        items.contains(&"traces.run1 14 trace run1: the mapping → traces.run1".to_owned()),
        "{items:?}"
    );
}

/// In a field written as an inline table (SPEC §5.1): the keys not set
/// yet, and the words of `as`.
#[tokio::test]
async fn completion_in_a_field_table_of_a_ros_2_mapping() {
    let (_dir, root) = fig3_copy();
    let mut client = start();
    client.initialize(with_snippets(), &root).await;
    let path = root.join("srtr.toml");
    let original = std::fs::read_to_string(&path).expect("reads");
    let project = client.open(&path, "toml").await;
    client.diagnostics(&project).await;
    let head = format!(
        "{original}\n[traces.bag]\npath = \"bag\"\ntick = \"/s\"\nstate = \"/s.data\"\n[traces.bag.inputs]\n"
    );
    let typed = format!("{head}ballLoc = {{ field = \"/b.point\", ");
    client
        .notify(
            "textDocument/didChange",
            json!({
                "textDocument": { "uri": project, "version": 2 },
                "contentChanges": [{ "text": typed }],
            }),
        )
        .await;
    let (items, _) = shown(&complete(&mut client, &project, after(&typed, "\", ")).await);
    assert_eq!(
        items,
        [
            "as 5 \"yaw\", \"seconds\" or \"unix_seconds\": what to take of the field → as = $0",
            "initial 5 the value before the topic's first message (a number, bool, state or [x, y]) → initial = $0",
            "max_age_ms 5 this field's own max_age_ms: older samples make an element incomplete → max_age_ms = $0",
        ]
    );
    let typed = format!("{head}seen = {{ field = \"/b.header.stamp\", as = \"");
    client
        .notify(
            "textDocument/didChange",
            json!({
                "textDocument": { "uri": project, "version": 3 },
                "contentChanges": [{ "text": typed }],
            }),
        )
        .await;
    let (items, _) = shown(&complete(&mut client, &project, after(&typed, "as = \"")).await);
    assert_eq!(
        items,
        [
            "yaw 14 the yaw of a geometry_msgs/Quaternion → yaw\"",
            "seconds 14 a builtin_interfaces/Time (a header stamp), seconds since the recording's first message → seconds\"",
            "unix_seconds 14 a builtin_interfaces/Time (a header stamp), seconds since the Unix epoch → unix_seconds\"",
        ]
    );
}

/// SPEC §4.2's keys: `[[keep]]` with its keys, its trace and its
/// timesteps; `expect_not`'s states; `keep_weight` and `placement`.
#[tokio::test]
async fn completion_of_keeps_expect_not_and_the_repair_knobs() {
    let (_dir, root) = fig3_copy();
    let mut client = start();
    client.initialize(with_snippets(), &root).await;
    let path = root.join("srtr.toml");
    let original = std::fs::read_to_string(&path).expect("reads");
    let project = client.open(&path, "toml").await;
    client.diagnostics(&project).await;
    let mut version = 1;
    let mut at_end = async |client: &mut Client, typed: String| {
        version += 1;
        client
            .notify(
                "textDocument/didChange",
                json!({
                    "textDocument": { "uri": project, "version": version },
                    "contentChanges": [{ "text": typed }],
                }),
            )
            .await;
        let last = typed.lines().last().unwrap_or("");
        let end = if typed.ends_with('\n') {
            json!({ "line": typed.lines().count(), "character": 0 })
        } else {
            json!({ "line": typed.lines().count() - 1, "character": last.encode_utf16().count() })
        };
        shown(&complete(client, &project, end).await).0
    };

    let items = at_end(&mut client, format!("{original}\n[[")).await;
    assert_eq!(
        items,
        [
            "corrections 14 a correction → corrections",
            "keep 14 a run, or a stretch of one, whose outcomes to keep → keep",
        ]
    );
    let items = at_end(
        &mut client,
        format!("{original}\n[[keep]]\ntrace = \"run1\"\n"),
    )
    .await;
    assert_eq!(
        items,
        [
            "from 5 the first timestep kept (the trace's first without it) → from = $0",
            "to 5 the last timestep kept (the trace's last without it) → to = $0",
            "from_time 5 seconds since the recording's first message (instead of from) → from_time = $0",
            "to_time 5 seconds since the recording's first message (instead of to) → to_time = $0",
        ]
    );
    let items = at_end(&mut client, format!("{original}\n[[keep]]\ntrace = \"")).await;
    assert_eq!(items, ["run1 5 trace → run1\""]);
    let items = at_end(
        &mut client,
        format!("{original}\n[[keep]]\ntrace = \"run1\"\nto = "),
    )
    .await;
    assert_eq!(items.len(), 9, "{items:?}");
    assert_eq!(items[8], "8 5 recorded GOTO → 8");
    let items = at_end(
        &mut client,
        format!("{original}\n[[corrections]]\ntrace = \"run1\"\nt = 6\nexpect_not = \""),
    )
    .await;
    assert_eq!(
        items,
        [
            "START 20 state → START\"",
            "GOTO 20 state → GOTO\"",
            "KICK 20 state → KICK\"",
            "END 20 state → END\""
        ]
    );
    let repair = original.replace("timeout_ms = 10000\n", "timeout_ms = 10000\nplacement = ");
    let typed = &repair[..repair.find("placement = ").expect("there") + 12];
    let items = at_end(&mut client, typed.to_owned()).await;
    assert_eq!(
        items,
        [
            "edge 14 the least change (the paper's) → \"edge\"",
            "center 14 the same evidence, parameters farthest from failing → \"center\"",
        ]
    );
    let typed = original.replace(
        "timeout_ms = 10000\n",
        "timeout_ms = 10000\nkeep_weight = \"",
    );
    let typed = &typed[..typed.find("keep_weight = \"").expect("there") + 15];
    let items = at_end(&mut client, typed.to_owned()).await;
    assert_eq!(
        items,
        ["auto 14 weigh kept timesteps and corrections by the behaviour each stands for → auto\""]
    );
    let typed = original.replace("timeout_ms = 10000\n", "timeout_ms = 10000\n\n");
    let typed = &typed[..typed.find("timeout_ms = 10000\n").expect("there") + 19];
    let items = at_end(&mut client, typed.to_owned()).await;
    assert_eq!(
        items,
        [
            "keep_weight 5 \"auto\" or a number: a kept timestep that changes, as a fraction of penalty → keep_weight = $0",
            "placement 5 \"edge\" (the least change) or \"center\" (farthest from failing) → placement = $0",
        ]
    );
}

#[tokio::test]
async fn signature_help_highlights_and_workspace_symbols() {
    let (_dir, root) = fig3_copy();
    let mut client = start();
    client.initialize(full_capabilities(), &root).await;
    let path = root.join("attacker.rsm");
    let fig3 = std::fs::read_to_string(&path).expect("reads");
    let machine = client.open(&path, "rsm").await;
    client.diagnostics(&machine).await;

    let help = client
        .request(
            "textDocument/signatureHelp",
            json!({ "textDocument": { "uri": machine }, "position": after(&fig3, "dot(robotYAxis, ") }),
        )
        .await;
    assert_eq!(
        help,
        json!({
            "signatures": [{
                "label": "dot(a: vec2, b: vec2) -> num",
                "documentation": { "kind": "markdown", "value": "The dot product of `a` and `b`.\n\nPolynomial: the parameters in its arguments stay repairable." },
                "parameters": [{ "label": [4, 11] }, { "label": [13, 20] }],
                "activeParameter": 1,
            }],
            "activeSignature": 0,
            "activeParameter": 1,
        })
    );
    let outside = client
        .request(
            "textDocument/signatureHelp",
            json!({ "textDocument": { "uri": machine }, "position": after(&fig3, "let relLoc = ") }),
        )
        .await;
    assert_eq!(outside, Value::Null);

    let highlights = client
        .request(
            "textDocument/documentHighlight",
            json!({ "textDocument": { "uri": machine }, "position": after(&fig3, "let relLoc") }),
        )
        .await;
    let kinds: Vec<i64> = highlights
        .as_array()
        .expect("highlights")
        .iter()
        .map(|h| h["kind"].as_i64().expect("a kind"))
        .collect();
    // The definition (write) and its two uses (read).
    assert_eq!(kinds, [3, 2, 2]);

    let symbols = client
        .request("workspace/symbol", json!({ "query": "maxd" }))
        .await;
    assert_eq!(
        symbols,
        json!([{
            "name": "maxDist",
            "kind": 14,
            "containerName": "Attacker",
            "location": {
                "uri": uri(&path),
                "range": { "start": { "line": 17, "character": 8 }, "end": { "line": 17, "character": 15 } },
            },
        }])
    );
}

/// A machine of 300 states: after `return ` the first 200 come, marked
/// incomplete; what is typed filters on the server, so `S29` finds S290–S299
/// however far down the list they are.
#[tokio::test]
async fn long_lists_are_cut_and_filtered_by_what_is_typed() {
    let (_dir, root) = fig3_copy();
    let mut client = start();
    client.initialize(with_snippets(), &root).await;
    let states: Vec<String> = (0..300).map(|i| format!("S{i}")).collect();
    let text = format!(
        "machine Many {{\n  states {};\n  transition {{\n    return S29;\n  }}\n}}\n",
        states.join(", ")
    );
    let machine = client.open_text(&root.join("many.rsm"), "rsm", &text).await;
    client.diagnostics(&machine).await;
    let all = complete(&mut client, &machine, after(&text, "    return ")).await;
    assert_eq!(all["isIncomplete"], true);
    assert_eq!(all["items"].as_array().map(Vec::len), Some(200));
    let typed = complete(&mut client, &machine, after(&text, "    return S29")).await;
    let labels: Vec<&str> = typed["items"]
        .as_array()
        .expect("items")
        .iter()
        .filter_map(|i| i["label"].as_str())
        .collect();
    // The characters in order, as clients filter (S129 has S, 2, 9).
    assert_eq!(
        labels,
        [
            "S29", "S129", "S209", "S219", "S229", "S239", "S249", "S259", "S269", "S279", "S289",
            "S290", "S291", "S292", "S293", "S294", "S295", "S296", "S297", "S298", "S299"
        ]
    );
}
