//! `textDocument/codeAction` and `codeAction/resolve`: quick fixes from the
//! diagnostics' fixes, "Repair parameters from N corrections", "Add
//! correction at t=T: expect S" and "…: not S" (S what it returns there) at
//! the selected timestep, and for drift
//! between the machine and its deployed parameters (SPEC §6.1), on either
//! file, "Use the .rsm value (X) in FILE" and "Use the deployed value (Y)
//! in FILE".
//!
//! The repair runs the solver, so the action carries only `data`; the
//! server computes its edit with [`super::command::repair::edit`] in the
//! long lane (`server/work.rs`), when the user picks it or, for clients
//! that cannot resolve, right away (`server/code_action.rs`).

use serde::{Deserialize, Serialize};
use srtr_core::diagnostic::Code;
use srtr_core::project_edit::{Expectation, with_correction};
use srtr_core::repair::Expect;
use srtr_core::span::Span;
use tower_lsp_server::ls_types::{
    CodeAction, CodeActionKind, CodeActionOrCommand, CodeActionResponse, Command, Diagnostic,
    NumberOrString, Range, Uri,
};

use super::formatting::minimal_edit_of;
use crate::position::LineIndex;
use crate::to_proto::{self, Text, workspace_edit};
use crate::world::{DeployCheck, DeployedSnapshot, MachineSnapshot};

pub const REPAIR_KIND: &str = "refactor.rewrite.repair";

/// What a repair action carries until it is resolved.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, Eq)]
pub struct RepairData {
    pub uri: Uri,
    pub version: i32,
}

pub fn actions(snapshot: &MachineSnapshot, range: Range) -> Vec<CodeActionOrCommand> {
    let doc = &snapshot.doc;
    let Some(syntax) = &doc.machine else {
        return Vec::new();
    };
    let span = doc.index.span(&doc.text, range);
    let text = Text {
        text: &doc.text,
        index: &doc.index,
    };
    let mut out = Vec::new();
    for d in &syntax.analysis.diagnostics {
        let Some(fix) = &d.fix else { continue };
        if d.span.end < span.start || d.span.start > span.end {
            continue;
        }
        out.push(CodeActionOrCommand::CodeAction(CodeAction {
            title: fix.message.clone(),
            kind: Some(CodeActionKind::QUICKFIX),
            diagnostics: Some(vec![to_proto::diagnostic(&doc.uri, text, d)]),
            edit: Some(workspace_edit(
                doc.uri.clone(),
                fix.edits.iter().map(|e| text.edit(e)).collect(),
            )),
            is_preferred: Some(true),
            ..CodeAction::default()
        }));
    }
    if let Some(deploy) = snapshot.deploy() {
        let yaml_uri = snapshot
            .deployed_doc
            .as_ref()
            .map(|d| d.uri.clone())
            .or_else(|| Uri::from_file_path(&deploy.file.path));
        if let Some(yaml_uri) = yaml_uri {
            let index = LineIndex::new(&deploy.file.source);
            let sides = Sides {
                machine: (&doc.uri, text),
                yaml: (
                    &yaml_uri,
                    Text {
                        text: &deploy.file.source,
                        index: &index,
                    },
                ),
                here: Here::Machine,
            };
            out.extend(drift_fixes(deploy, span, &sides));
        }
    }
    let Some((machine, _)) = snapshot.runnable() else {
        return out;
    };
    let Some(session) = snapshot.session() else {
        return out;
    };
    let corrections = session.corrections(machine).len();
    if corrections > 0 {
        let title = format!(
            "Repair parameters from {corrections} correction{}",
            if corrections == 1 { "" } else { "s" }
        );
        let data = RepairData {
            uri: doc.uri.clone(),
            version: doc.version,
        };
        // The edit comes with `codeAction/resolve`, or the server adds it
        // for clients that cannot resolve.
        out.push(CodeActionOrCommand::CodeAction(CodeAction {
            title,
            kind: Some(CodeActionKind::new(REPAIR_KIND)),
            data: serde_json::to_value(&data).ok(),
            ..CodeAction::default()
        }));
    }
    if let Some(moment) = snapshot.moment() {
        let project = snapshot
            .project
            .as_ref()
            .expect("a moment comes from a project");
        if let Some(uri) = Uri::from_file_path(&project.path) {
            let index = LineIndex::new(&project.source);
            let next = moment.next();
            let expected_state = moment.expected.as_ref().and_then(Expect::state);
            let verb = if moment.expected.is_some() {
                "Change"
            } else {
                "Add"
            };
            let mut add = |title: String, expected: Expectation<'_>| {
                let Ok(new) = with_correction(&project.source, &moment.trace, moment.t, expected)
                else {
                    return;
                };
                out.push(CodeActionOrCommand::CodeAction(CodeAction {
                    title,
                    kind: Some(CodeActionKind::REFACTOR_REWRITE),
                    edit: Some(workspace_edit(
                        uri.clone(),
                        vec![minimal_edit_of(&project.source, &index, &new)],
                    )),
                    ..CodeAction::default()
                }));
            };
            for (i, state) in machine.states.iter().enumerate() {
                let id = srtr_core::machine::StateId(i as u32);
                if expected_state == Some(id) || (moment.expected.is_none() && next == Some(id)) {
                    continue;
                }
                add(
                    format!("{verb} correction at t={}: expect {}", moment.t, state.name),
                    Expectation::State(&state.name),
                );
            }
            // "It should not have done what it does": the state it returns,
            // unless the correction there already rules it out.
            if let Some(next) = next
                && moment.expected.as_ref().is_none_or(|e| e.accepts(next))
            {
                let name = &machine.state(next).name;
                add(
                    format!("{verb} correction at t={}: not {name}", moment.t),
                    Expectation::Not(name),
                );
            }
        }
    }
    out
}

/// The quick fixes for the drift under `range` of a parameters file.
pub fn deployed(snapshot: &DeployedSnapshot, range: Range) -> Vec<CodeActionOrCommand> {
    let doc = &snapshot.doc;
    let Some(deploy) = snapshot.project.deploy() else {
        return Vec::new();
    };
    let Some(machine) = snapshot.project.machine() else {
        return Vec::new();
    };
    let machine_uri = snapshot.project.machine_uri().or_else(|| {
        let project = snapshot.project.entry.project()?;
        Uri::from_file_path(&project.machine)
    });
    let Some(machine_uri) = machine_uri else {
        return Vec::new();
    };
    let machine_index = LineIndex::new(machine.text());
    let sides = Sides {
        machine: (
            &machine_uri,
            Text {
                text: machine.text(),
                index: &machine_index,
            },
        ),
        yaml: (
            &doc.uri,
            Text {
                text: &doc.text,
                index: &doc.index,
            },
        ),
        here: Here::Yaml,
    };
    let span = doc.index.span(&doc.text, range);
    drift_fixes(deploy, span, &sides)
}

/// Which file a request is on.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Here {
    Machine,
    Yaml,
}

/// The two files a drift is between, each with its URI and text, and the
/// one the request is on.
struct Sides<'a> {
    machine: (&'a Uri, Text<'a>),
    yaml: (&'a Uri, Text<'a>),
    here: Here,
}

/// For each drift whose place in the file of the request meets `span`:
/// one action taking the machine's value into the parameters file, one
/// taking the deployed value into the machine.
fn drift_fixes(deploy: &DeployCheck, span: Span, sides: &Sides<'_>) -> Vec<CodeActionOrCommand> {
    let name = |uri: &Uri| {
        let path = uri.as_str().split(['?', '#']).next().unwrap_or("");
        path.rsplit('/').next().unwrap_or(path).to_owned()
    };
    let (machine_uri, machine_text) = sides.machine;
    let (yaml_uri, yaml_text) = sides.yaml;
    let mut out = Vec::new();
    for drift in &deploy.check.drifts {
        let (here, diagnostics, uri, text) = match sides.here {
            Here::Machine => (
                drift.machine_span,
                &deploy.check.machine,
                machine_uri,
                machine_text,
            ),
            Here::Yaml => (drift.scalar.span, &deploy.check.file, yaml_uri, yaml_text),
        };
        if here.end < span.start || here.start > span.end {
            continue;
        }
        let diagnostic = diagnostics
            .iter()
            .find(|d| d.span == here)
            .map(|d| vec![to_proto::diagnostic(uri, text, d)]);
        if let Some(edit) = drift.file_edit() {
            out.push(CodeActionOrCommand::CodeAction(CodeAction {
                title: format!(
                    "Use the .rsm value ({}) in {}",
                    edit.new_text,
                    name(yaml_uri)
                ),
                kind: Some(CodeActionKind::QUICKFIX),
                diagnostics: diagnostic.clone(),
                edit: Some(workspace_edit(
                    yaml_uri.clone(),
                    vec![yaml_text.edit(&edit)],
                )),
                ..CodeAction::default()
            }));
        }
        let edit = drift.machine_edit();
        out.push(CodeActionOrCommand::CodeAction(CodeAction {
            title: format!(
                "Use the deployed value ({}) in {}",
                edit.new_text,
                name(machine_uri)
            ),
            kind: Some(CodeActionKind::QUICKFIX),
            diagnostics: diagnostic,
            edit: Some(workspace_edit(
                machine_uri.clone(),
                vec![machine_text.edit(&edit)],
            )),
            ..CodeAction::default()
        }));
    }
    out
}

/// The quick fix of each `codegen-stale` diagnostic the client gives in
/// `srtr.toml` (at `project`): the command `srtr.generateCode`, which
/// computes the edit when it runs, since it reads the generated files.
pub fn codegen_fixes(project: &std::path::Path, diagnostics: &[Diagnostic]) -> CodeActionResponse {
    let stale: Vec<Diagnostic> = diagnostics
        .iter()
        .filter(|d| d.code == Some(NumberOrString::String(Code::CodegenStale.as_str().into())))
        .cloned()
        .collect();
    if stale.is_empty() {
        return Vec::new();
    }
    let title = "Generate code: write the files of [codegen] from the machine".to_owned();
    vec![CodeActionOrCommand::CodeAction(CodeAction {
        title: title.clone(),
        kind: Some(CodeActionKind::QUICKFIX),
        diagnostics: Some(stale),
        command: Some(Command {
            title,
            command: crate::capabilities::command::GENERATE_CODE.to_owned(),
            arguments: Some(vec![serde_json::json!({ "project": project })]),
        }),
        is_preferred: Some(true),
        ..CodeAction::default()
    })]
}
