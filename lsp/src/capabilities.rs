//! What the server offers in `initialize`, in one place: the contract the
//! tests assert whole.

use srtr_core::ide::TokenKind;
use srtr_core::ide::highlight::modifier;
use tower_lsp_server::ls_types::*;

/// The commands of `workspace/executeCommand`.
pub mod command {
    /// `{trace, t}`: select the trace timestep of the machine's project.
    pub const SELECT_TIMESTEP: &str = "srtr.selectTimestep";
    /// `{uri}`: the traces and timesteps to choose from, corrections first.
    pub const LIST_TIMESTEPS: &str = "srtr.listTimesteps";
    /// `{uri}`: the residual at the selected timestep, as RSM text.
    pub const SHOW_RESIDUAL: &str = "srtr.showResidual";
    /// `{uri}`: repair and apply the edit through `workspace/applyEdit`.
    pub const REPAIR: &str = "srtr.repair";
    /// `{uri, expect, expectNot?}`: add a correction at the selected
    /// timestep ("should have been S", or with `expectNot` "should not").
    pub const ADD_CORRECTION: &str = "srtr.addCorrection";
    /// `{uri, trace?, from?, to?}`: keep what a stretch of a trace did.
    pub const ADD_KEEP: &str = "srtr.addKeep";
    /// `{uri, trace?}`: the state graph as SVG, with where each state is.
    pub const STATE_GRAPH: &str = "srtr.stateGraph";
    /// `{uri, trace?, repaired?}`: a trace's timeline as SVG.
    pub const TIMELINE: &str = "srtr.timeline";
    /// `{uri}` or `{project}`: write the files of the project's
    /// `[codegen]` as `srtr codegen` would, through `workspace/applyEdit`;
    /// answers `{applied, summary, files}` (the URIs written, to save).
    pub const GENERATE_CODE: &str = "srtr.generateCode";
    pub const ALL: [&str; 9] = [
        SELECT_TIMESTEP,
        LIST_TIMESTEPS,
        SHOW_RESIDUAL,
        REPAIR,
        ADD_CORRECTION,
        ADD_KEEP,
        STATE_GRAPH,
        TIMELINE,
        GENERATE_CODE,
    ];
}

pub fn token_type(kind: TokenKind) -> SemanticTokenType {
    match kind {
        TokenKind::Keyword => SemanticTokenType::KEYWORD,
        TokenKind::Number => SemanticTokenType::NUMBER,
        TokenKind::Comment => SemanticTokenType::COMMENT,
        TokenKind::Type => SemanticTokenType::TYPE,
        TokenKind::Namespace => SemanticTokenType::NAMESPACE,
        TokenKind::EnumMember => SemanticTokenType::ENUM_MEMBER,
        TokenKind::Variable => SemanticTokenType::VARIABLE,
        TokenKind::Parameter => SemanticTokenType::PARAMETER,
        TokenKind::Function => SemanticTokenType::FUNCTION,
        TokenKind::Property => SemanticTokenType::PROPERTY,
    }
}

pub fn legend() -> SemanticTokensLegend {
    SemanticTokensLegend {
        token_types: TokenKind::ALL.iter().map(|k| token_type(*k)).collect(),
        token_modifiers: modifier::NAMES
            .iter()
            .map(|name| SemanticTokenModifier::new(name))
            .collect(),
    }
}

/// What the server offers a client that can do `support`. Formatting is
/// registered after `initialized` for machines only when the client can
/// take a registration ([`formatting_registration`]): a static capability
/// would make the server a formatter for every document the client sends
/// it, the project's YAML and TOML files included, which it leaves alone.
pub fn server_capabilities(support: &ClientSupport) -> ServerCapabilities {
    ServerCapabilities {
        position_encoding: Some(PositionEncodingKind::UTF16),
        text_document_sync: Some(TextDocumentSyncCapability::Options(
            TextDocumentSyncOptions {
                open_close: Some(true),
                change: Some(TextDocumentSyncKind::INCREMENTAL),
                will_save: None,
                will_save_wait_until: None,
                save: Some(TextDocumentSyncSaveOptions::Supported(true)),
            },
        )),
        hover_provider: Some(HoverProviderCapability::Simple(true)),
        definition_provider: Some(OneOf::Left(true)),
        references_provider: Some(OneOf::Left(true)),
        document_symbol_provider: Some(OneOf::Left(true)),
        code_action_provider: Some(CodeActionProviderCapability::Options(CodeActionOptions {
            code_action_kinds: Some(vec![
                CodeActionKind::QUICKFIX,
                CodeActionKind::REFACTOR_REWRITE,
                CodeActionKind::new("refactor.rewrite.repair"),
            ]),
            work_done_progress_options: WorkDoneProgressOptions {
                work_done_progress: Some(true),
            },
            resolve_provider: Some(true),
        })),
        code_lens_provider: Some(CodeLensOptions {
            resolve_provider: Some(false),
        }),
        document_formatting_provider: (!support.register_formatting).then_some(OneOf::Left(true)),
        rename_provider: Some(OneOf::Right(RenameOptions {
            prepare_provider: Some(true),
            work_done_progress_options: WorkDoneProgressOptions::default(),
        })),
        folding_range_provider: Some(FoldingRangeProviderCapability::Simple(true)),
        execute_command_provider: Some(ExecuteCommandOptions {
            commands: command::ALL.iter().map(|c| (*c).to_owned()).collect(),
            work_done_progress_options: WorkDoneProgressOptions::default(),
        }),
        semantic_tokens_provider: Some(SemanticTokensServerCapabilities::SemanticTokensOptions(
            SemanticTokensOptions {
                work_done_progress_options: WorkDoneProgressOptions::default(),
                legend: legend(),
                range: Some(true),
                full: Some(SemanticTokensFullOptions::Delta { delta: Some(true) }),
            },
        )),
        inlay_hint_provider: Some(OneOf::Left(true)),
        completion_provider: Some(CompletionOptions {
            // `.x` of a vec2, a quoted value and a table header in srtr.toml.
            trigger_characters: Some(vec![".".to_owned(), "\"".to_owned(), "[".to_owned()]),
            ..CompletionOptions::default()
        }),
        signature_help_provider: Some(SignatureHelpOptions {
            trigger_characters: Some(vec!["(".to_owned(), ",".to_owned()]),
            retrigger_characters: Some(vec![")".to_owned()]),
            work_done_progress_options: WorkDoneProgressOptions::default(),
        }),
        document_highlight_provider: Some(OneOf::Left(true)),
        workspace_symbol_provider: Some(OneOf::Left(true)),
        ..ServerCapabilities::default()
    }
}

/// What the client can do, from `initialize`.
#[derive(Clone, Copy, Debug, Default)]
pub struct ClientSupport {
    /// `codeAction/resolve` may fill in `edit`.
    pub resolve_edit: bool,
    /// `window/workDoneProgress/create`.
    pub work_done_progress: bool,
    pub code_lens_refresh: bool,
    pub inlay_hint_refresh: bool,
    pub semantic_tokens_refresh: bool,
    /// Dynamic registration of `workspace/didChangeWatchedFiles`.
    pub watch_files: bool,
    /// Dynamic registration of `textDocument/formatting`.
    pub register_formatting: bool,
    /// Completion items may be snippets.
    pub snippets: bool,
    /// A `WorkspaceEdit` may carry versioned `documentChanges`.
    pub document_changes: bool,
    /// A `WorkspaceEdit` may create files (`documentChanges` with the
    /// `create` resource operation).
    pub create_files: bool,
}

/// What the client can do, from its capabilities in `initialize`.
pub fn client_support(capabilities: &ClientCapabilities) -> ClientSupport {
    let text = capabilities.text_document.as_ref();
    let workspace = capabilities.workspace.as_ref();
    ClientSupport {
        resolve_edit: text
            .and_then(|t| t.code_action.as_ref())
            .and_then(|c| c.resolve_support.as_ref())
            .is_some_and(|r| r.properties.iter().any(|p| p == "edit")),
        work_done_progress: capabilities
            .window
            .as_ref()
            .and_then(|w| w.work_done_progress)
            .unwrap_or(false),
        code_lens_refresh: workspace
            .and_then(|w| w.code_lens.as_ref())
            .and_then(|c| c.refresh_support)
            .unwrap_or(false),
        inlay_hint_refresh: workspace
            .and_then(|w| w.inlay_hint.as_ref())
            .and_then(|c| c.refresh_support)
            .unwrap_or(false),
        semantic_tokens_refresh: workspace
            .and_then(|w| w.semantic_tokens.as_ref())
            .and_then(|c| c.refresh_support)
            .unwrap_or(false),
        watch_files: workspace
            .and_then(|w| w.did_change_watched_files.as_ref())
            .and_then(|c| c.dynamic_registration)
            .unwrap_or(false),
        register_formatting: text
            .and_then(|t| t.formatting.as_ref())
            .and_then(|f| f.dynamic_registration)
            .unwrap_or(false),
        snippets: text
            .and_then(|t| t.completion.as_ref())
            .and_then(|c| c.completion_item.as_ref())
            .and_then(|i| i.snippet_support)
            .unwrap_or(false),
        document_changes: workspace
            .and_then(|w| w.workspace_edit.as_ref())
            .and_then(|e| e.document_changes)
            .unwrap_or(false),
        create_files: workspace
            .and_then(|w| w.workspace_edit.as_ref())
            .is_some_and(|e| {
                e.document_changes == Some(true)
                    && e.resource_operations
                        .as_ref()
                        .is_some_and(|ops| ops.contains(&ResourceOperationKind::Create))
            }),
    }
}

/// `textDocument/formatting` for machines only: the `rsm` language, or a
/// `.rsm` file whatever language the client gives it.
pub fn formatting_registration() -> Registration {
    let machines = |language: Option<&str>, pattern: Option<&str>| DocumentFilter {
        language: language.map(str::to_owned),
        scheme: None,
        pattern: pattern.map(str::to_owned),
    };
    let options = TextDocumentRegistrationOptions {
        document_selector: Some(vec![
            machines(Some("rsm"), None),
            machines(None, Some("**/*.rsm")),
        ]),
    };
    Registration {
        id: "srtr-formatting".to_owned(),
        method: "textDocument/formatting".to_owned(),
        register_options: serde_json::to_value(options).ok(),
    }
}
