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
    tighten(&svg.finalize())
}

/// Room around the drawing, in SVG units.
const MARGIN: f64 = 16.0;

/// `svg` with its canvas cropped to what is drawn. layout-rs grows the
/// canvas by ten units of height per character of every label, so a graph
/// with long conditions comes out mostly empty below the drawing (and an
/// editor that scales it to a panel's width draws it tiny). The extent is
/// taken from the boxes, paths and text positions; unchanged if the
/// document does not parse or holds nothing.
fn tighten(svg: &str) -> String {
    let Ok(document) = roxmltree::Document::parse(svg) else {
        return svg.to_owned();
    };
    let mut extent = Extent::default();
    let number = |node: roxmltree::Node<'_, '_>, name: &str| {
        node.attribute(name)
            .and_then(|v| v.trim().parse::<f64>().ok())
    };
    for node in document.descendants().filter(roxmltree::Node::is_element) {
        match node.tag_name().name() {
            "rect" => {
                if let (Some(x), Some(y), Some(w), Some(h)) = (
                    number(node, "x"),
                    number(node, "y"),
                    number(node, "width"),
                    number(node, "height"),
                ) {
                    extent.add(x, y);
                    extent.add(x + w, y + h);
                }
            }
            "path" => {
                for (x, y) in path_points(node.attribute("d").unwrap_or("")) {
                    extent.add(x, y);
                }
            }
            "text" => {
                if let (Some(x), Some(y)) = (number(node, "x"), number(node, "y")) {
                    // Centred on x; about 0.6 em a character, two lines.
                    let chars = node
                        .descendants()
                        .filter_map(|n| n.text())
                        .map(|t| t.chars().count())
                        .max()
                        .unwrap_or(0) as f64;
                    extent.add(x - chars * 4.5, y - 16.0);
                    extent.add(x + chars * 4.5, y + 36.0);
                }
            }
            _ => {}
        }
    }
    let Some((x0, y0, x1, y1)) = extent.bounds() else {
        return svg.to_owned();
    };
    let (x0, y0) = ((x0 - MARGIN).max(0.0), (y0 - MARGIN).max(0.0));
    let (width, height) = (x1 + MARGIN - x0, y1 + MARGIN - y0);
    let Some(start) = svg.find("<svg ") else {
        return svg.to_owned();
    };
    let Some(end) = svg[start..].find('>').map(|e| start + e) else {
        return svg.to_owned();
    };
    format!(
        "{}<svg width=\"{width:.0}\" height=\"{height:.0}\" viewBox=\"{x0:.0} {y0:.0} {width:.0} {height:.0}\" xmlns=\"http://www.w3.org/2000/svg\"{}",
        &svg[..start],
        &svg[end..]
    )
}

#[derive(Default)]
struct Extent {
    bounds: Option<(f64, f64, f64, f64)>,
}

impl Extent {
    fn add(&mut self, x: f64, y: f64) {
        if !x.is_finite() || !y.is_finite() {
            return;
        }
        self.bounds = Some(match self.bounds {
            None => (x, y, x, y),
            Some((x0, y0, x1, y1)) => (x0.min(x), y0.min(y), x1.max(x), y1.max(y)),
        });
    }

    fn bounds(&self) -> Option<(f64, f64, f64, f64)> {
        self.bounds
    }
}

/// The points of a path's `d`: its numbers taken in pairs, as the crop of
/// the canvas reads them (and its test checks them).
pub(super) fn path_points(d: &str) -> Vec<(f64, f64)> {
    let numbers: Vec<f64> = d
        .split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-'))
        .filter_map(|n| n.parse().ok())
        .collect();
    numbers.chunks_exact(2).map(|p| (p[0], p[1])).collect()
}
