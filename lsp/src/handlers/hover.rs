//! `textDocument/hover`: on a machine, core's hover (with the residual at
//! the selected timestep inside `transition`); on a correction in
//! `srtr.toml`, the residual at that correction. Both head it with what the
//! correction expects and, when it holds, its margin.

use srtr_core::ide::hover::{self as core_hover, HoverContext};
use tower_lsp_server::ls_types::{Hover, HoverContents, MarkupContent, MarkupKind, Position};

use crate::from_proto;
use crate::position::LineIndex;
use crate::to_proto;
use crate::world::{MachineSnapshot, ProjectSnapshot};

pub fn machine(snapshot: &MachineSnapshot, position: Position) -> Option<Hover> {
    let doc = &snapshot.doc;
    let syntax = doc.machine.as_ref()?;
    let offset = from_proto::offset(&doc.text, &doc.index, position);
    let moment = snapshot.moment();
    let no_moment = snapshot.no_moment();
    let cx = HoverContext {
        source: &doc.text,
        analysis: &syntax.analysis,
        repairability: syntax.repairability.as_deref(),
        moment,
        no_moment: &no_moment,
        repair_options: snapshot.repair_options(),
    };
    let hover = core_hover::hover(&cx, offset)?;
    Some(markdown(
        hover.markdown,
        Some(to_proto::range(&doc.text, &doc.index, hover.span)),
    ))
}

pub fn project(snapshot: &ProjectSnapshot, position: Position) -> Option<Hover> {
    let entry = &snapshot.entry;
    let index = LineIndex::new(&entry.source);
    let offset = from_proto::offset(&entry.source, &index, position);
    let hover = core_hover::correction(
        entry.session()?,
        snapshot.runnable(),
        &snapshot.repair_options(),
        offset,
    )?;
    Some(markdown(
        hover.markdown,
        Some(to_proto::range(&entry.source, &index, hover.span)),
    ))
}

fn markdown(value: String, range: Option<tower_lsp_server::ls_types::Range>) -> Hover {
    Hover {
        contents: HoverContents::Markup(MarkupContent {
            kind: MarkupKind::Markdown,
            value,
        }),
        range,
    }
}
