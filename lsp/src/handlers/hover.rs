//! `textDocument/hover`: on a machine, core's hover (with the residual at
//! the selected timestep inside `transition`); on a correction in
//! `srtr.toml`, the residual at that correction.

use srtr_core::ide::hover::{self as core_hover, HoverContext, residual_markdown};
use srtr_core::span::Span;
use tower_lsp_server::ls_types::{Hover, HoverContents, MarkupContent, MarkupKind, Position};

use crate::position::LineIndex;
use crate::world::{MachineSnapshot, ProjectSnapshot, Selection, moment_at};

pub fn machine(snapshot: &MachineSnapshot, position: Position) -> Option<Hover> {
    let doc = &snapshot.doc;
    let syntax = doc.machine.as_ref()?;
    let offset = doc.index.offset(&doc.text, position);
    let moment = snapshot.moment();
    let no_moment = snapshot.no_moment();
    let cx = HoverContext {
        source: &doc.text,
        analysis: &syntax.analysis,
        repairability: syntax.repairability.as_deref(),
        moment,
        no_moment: &no_moment,
    };
    let hover = core_hover::hover(&cx, offset)?;
    Some(markdown(
        hover.markdown,
        Some(doc.index.range(&doc.text, hover.span)),
    ))
}

pub fn project(snapshot: &ProjectSnapshot, position: Position) -> Option<Hover> {
    let entry = &snapshot.entry;
    let session = entry.session()?;
    let index = LineIndex::new(&entry.source);
    let offset = index.offset(&entry.source, position);
    let corrections = session.recorded_corrections();
    let (correction, extent) = corrections
        .iter()
        .enumerate()
        .map(|(i, c)| (c, extent(&entry.source, corrections, i)))
        .find(|(_, extent)| extent.start <= offset && offset <= extent.end)?;
    let range = Some(index.range(&entry.source, extent));
    let Some((machine, repairability)) = snapshot.runnable() else {
        return Some(markdown(
            "The machine has errors; fix them to see the residual of this correction.".into(),
            range,
        ));
    };
    let selection = Selection {
        trace: correction.trace.clone(),
        t: correction.t,
    };
    let text = match moment_at(machine, &repairability, session, &selection) {
        Some(moment) => residual_markdown(machine, &moment),
        None => format!(
            "Trace `{}` has no element at t={} to evaluate.",
            selection.trace, selection.t
        ),
    };
    Some(markdown(text, range))
}

/// The text of correction `i`: from its start to the next correction or
/// table, whichever comes first (the project keeps only the spans of the
/// header or inline table and of each key).
fn extent(source: &str, corrections: &[srtr_core::project::Correction], i: usize) -> Span {
    let c = &corrections[i];
    let start = c.span.start;
    let fields = [
        c.span.end,
        c.trace_span.end,
        c.t_span.end,
        c.expect_span.end,
    ];
    let mut end = fields.into_iter().max().unwrap_or(start);
    if let Some(next) = corrections
        .get(i + 1)
        .map(|n| n.span.start)
        .filter(|n| *n > end)
    {
        end = next;
    } else {
        let rest = source.get(end..).unwrap_or("");
        end += rest.find("\n[").unwrap_or(rest.len());
    }
    // Not the blank lines before whatever follows.
    let text = source.get(start..end).unwrap_or("");
    Span::new(start, start + text.trim_end().len())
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
