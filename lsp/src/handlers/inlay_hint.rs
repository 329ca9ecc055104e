//! `textDocument/inlayHint`: the machine at the selected timestep, like a
//! debugger paused there (core's `ide::inlay`).

use srtr_core::ide::inlay;
use tower_lsp_server::ls_types::{InlayHint, InlayHintLabel, Range};

use crate::world::MachineSnapshot;

pub fn inlay_hints(snapshot: &MachineSnapshot, range: Range) -> Vec<InlayHint> {
    let doc = &snapshot.doc;
    let (Some((machine, _)), Some(moment)) = (snapshot.runnable(), snapshot.moment()) else {
        return Vec::new();
    };
    let span = doc.index.span(&doc.text, range);
    inlay::inlay_hints(machine, moment)
        .into_iter()
        .filter(|h| span.start <= h.offset && h.offset <= span.end)
        .map(|h| InlayHint {
            position: doc.index.position(&doc.text, h.offset),
            label: InlayHintLabel::String(h.label.trim_start().to_owned()),
            kind: None,
            text_edits: None,
            tooltip: None,
            padding_left: Some(true),
            padding_right: None,
            data: None,
        })
        .collect()
}
