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
    /// `{uri, expect}`: add a correction at the selected timestep.
    pub const ADD_CORRECTION: &str = "srtr.addCorrection";
    pub const ALL: [&str; 5] = [
        SELECT_TIMESTEP,
        LIST_TIMESTEPS,
        SHOW_RESIDUAL,
        REPAIR,
        ADD_CORRECTION,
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

pub fn server_capabilities() -> ServerCapabilities {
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
        document_formatting_provider: Some(OneOf::Left(true)),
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
        ..ServerCapabilities::default()
    }
}
