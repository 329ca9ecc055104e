//! The state graph as SVG, laid out by `layout-rs` (a Rust port of the
//! Graphviz `dot` layout: ranks, crossing minimisation, spline edges), so
//! that no Graphviz install is needed. Each state's box carries
//! `data-state`, each edge `data-from` and `data-to`, which the editors use
//! to make the picture clickable.

use std::panic::{AssertUnwindSafe, catch_unwind};

use layout::backends::svg::SVGWriter;
use layout::core::base::Orientation;
use layout::core::color::Color;
use layout::core::style::{LineStyleKind, StyleAttr};
use layout::std_shapes::render::get_shape_size;
use layout::std_shapes::shapes::{Arrow, Element, LineEndKind, ShapeKind};
use layout::topo::layout::VisualGraph;

use super::StateGraph;

/// The layout library failed on a graph: a bug, reported rather than
/// passed on as a panic.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GraphError(pub String);

impl std::fmt::Display for GraphError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "the graph layout failed: {}", self.0)
    }
}

impl std::error::Error for GraphError {}

const FONT: usize = 14;

pub(super) fn render(graph: &StateGraph) -> Result<String, GraphError> {
    // layout-rs asserts its invariants; a graph it cannot lay out must not
    // take the server down with it.
    catch_unwind(AssertUnwindSafe(|| lay_out(graph))).map_err(|panic| {
        GraphError(
            panic
                .downcast_ref::<&str>()
                .map(|s| (*s).to_owned())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "a panic in layout-rs".to_owned()),
        )
    })
}

fn lay_out(graph: &StateGraph) -> String {
    let dir = Orientation::LeftToRight;
    let mut vg = VisualGraph::new(dir);
    let tracing = graph.trace.is_some();
    let handles: Vec<_> = graph
        .states
        .iter()
        .map(|state| {
            let mut label = state.name.clone();
            if state.start {
                label = format!("▶ {label}");
            }
            if state.unreachable {
                label.push_str("\n(unreachable)");
            }
            if tracing && state.visits > 0 {
                label.push_str(&format!("\n{}", super::visits(state.visits)));
            }
            let (line, fill) = if state.unreachable {
                ("gray", "#eeeeee")
            } else if state.start {
                ("black", "#e3f2e1")
            } else {
                ("black", "white")
            };
            let width = if state.is_final || (tracing && state.visits > 0) {
                3
            } else {
                1
            };
            let look = StyleAttr::new(Color::fast(line), width, Some(Color::fast(fill)), 8, FONT);
            // The shape is flipped for left-to-right graphs, as layout-rs's
            // own builder does.
            let shape = ShapeKind::Box(label);
            let size = get_shape_size(dir.flip(), &shape, FONT, false);
            let properties = format!(
                "class=\"srtr-state{}{}\" data-state=\"{}\"",
                if state.is_final { " final" } else { "" },
                if state.unreachable {
                    " unreachable"
                } else {
                    ""
                },
                state.name
            );
            vg.add_node(Element::create_with_properties(
                shape,
                look,
                dir.flip(),
                size,
                properties,
            ))
        })
        .collect();
    let arrow =
        |text: String, color: &str, width: usize, style: LineStyleKind, props: String| Arrow {
            start: LineEndKind::None,
            end: LineEndKind::Arrow,
            line_style: style,
            text,
            look: StyleAttr::new(Color::fast(color), width, None, 0, FONT - 2),
            properties: Some(props),
            src_port: None,
            dst_port: None,
        };
    let mut edges = Vec::new();
    for edge in &graph.edges {
        let mut text = edge.label().unwrap_or_default();
        let (color, width) = if tracing && edge.taken > 0 {
            text = super::join_label(&text, &format!("×{}", edge.taken));
            ("blue", 2)
        } else {
            ("black", 1)
        };
        let props = format!(
            "class=\"srtr-edge\" data-from=\"{}\" data-to=\"{}\"",
            graph.state_name(edge.from),
            graph.state_name(edge.to)
        );
        edges.push((
            arrow(text, color, width, LineStyleKind::Normal, props),
            edge.from,
            edge.to,
        ));
    }
    for mark in &graph.corrections {
        let color = match mark.holds {
            Some(true) => "darkgreen",
            Some(false) => "red",
            None => "gray",
        };
        let props = format!(
            "class=\"srtr-correction\" data-t=\"{}\" data-from=\"{}\" data-to=\"{}\"",
            mark.t,
            graph.state_name(mark.from),
            graph.state_name(mark.expected)
        );
        edges.push((
            arrow(
                graph.correction_label(mark),
                color,
                2,
                LineStyleKind::Dashed,
                props,
            ),
            mark.from,
            mark.expected,
        ));
    }
    for (arrow, from, to) in edges {
        if let (Some(from), Some(to)) = (handles.get(from.index()), handles.get(to.index())) {
            vg.add_edge(arrow, *from, *to);
        }
    }
    let mut svg = SVGWriter::new();
    vg.do_it(false, false, false, &mut svg);
    svg.finalize()
}
