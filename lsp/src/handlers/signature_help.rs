//! `textDocument/signatureHelp`: the builtin call around the cursor.

use srtr_core::ide::completion;
use tower_lsp_server::ls_types::{
    Documentation, MarkupContent, MarkupKind, ParameterInformation, ParameterLabel, Position,
    SignatureHelp, SignatureInformation,
};

use crate::document::Document;
use crate::from_proto;
use crate::position::utf16_len;

pub fn signature_help(doc: &Document, position: Position) -> Option<SignatureHelp> {
    let offset = from_proto::offset(&doc.text, &doc.index, position);
    let help = completion::signature_help(&doc.text, offset)?;
    // Parameter labels as UTF-16 offsets into the label (it is ASCII, but
    // say so in the unit LSP uses).
    let parameters = help
        .params
        .iter()
        .map(|&(start, end)| ParameterInformation {
            label: ParameterLabel::LabelOffsets([
                utf16_len(&help.label[..start]),
                utf16_len(&help.label[..end]),
            ]),
            documentation: None,
        })
        .collect();
    let active = u32::try_from(help.active).unwrap_or(u32::MAX);
    Some(SignatureHelp {
        signatures: vec![SignatureInformation {
            label: help.label,
            documentation: Some(Documentation::MarkupContent(MarkupContent {
                kind: MarkupKind::Markdown,
                value: help.documentation,
            })),
            parameters: Some(parameters),
            active_parameter: Some(active),
        }],
        active_signature: Some(0),
        active_parameter: Some(active),
    })
}
