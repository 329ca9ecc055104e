//! The state graph as SVG, laid out by [`super::layout`] (no Graphviz
//! needed). Each state is a `<g class="srtr-state" data-state="NAME">` and
//! each edge a `<g class="srtr-edge" data-from data-to>` holding its line,
//! its arrowhead and its label, which the editors use to make the picture
//! clickable; an edge's whole condition is its `<title>` (a tooltip), its
//! label the condition shortened.
//!
//! No colour is written out: strokes and text are `currentColor`, set from
//! the CSS variables a VS Code webview takes from the theme (light, dark or
//! high contrast), with fallbacks that read well in a plain browser. Text is
//! in the editor's monospace font, so that a label's width is its length
//! times a known advance, which the layout and the tests rely on.

use std::fmt::Write as _;

use super::layout::{self, EdgeSpec, Graph, Point, Size};
use super::{CorrectionMark, StateGraph};

/// Font sizes of states and of labels, in SVG units.
const STATE_FONT: f64 = 13.0;
const LABEL_FONT: f64 = 12.0;
/// A monospace font's advance, and its line height, in ems.
const ADVANCE: f64 = 0.6;
const LINE: f64 = 1.25;
/// A label longer than this is broken onto two lines.
const LINE_CHARS: usize = 24;
/// Padding inside a state's box.
const PAD_X: f64 = 12.0;
const PAD_Y: f64 = 7.0;

/// The colours, from the CSS variables a VS Code webview sets from its
/// theme. Each variable is preceded by its fallback alone, for the
/// renderers that do not read `var()` (librsvg, Inkscape) and drop that
/// declaration.
const STYLE: &str = "\
.srtr-graph { color: #1f2328; color: var(--vscode-editor-foreground, #1f2328); \
font-family: ui-monospace, SFMono-Regular, Menlo, Consolas, monospace; font-family: var(--vscode-editor-font-family, ui-monospace, SFMono-Regular, Menlo, Consolas, monospace); }
.srtr-graph .srtr-background { fill: #ffffff; fill: var(--vscode-editor-background, #ffffff); }
.srtr-graph text { fill: currentColor; stroke: none; }
.srtr-graph .srtr-box { fill: #ffffff; fill: var(--vscode-editor-background, #ffffff); stroke: currentColor; stroke-width: 1.5; }
.srtr-graph .start .srtr-box { stroke-width: 2.5; }
.srtr-graph .visited .srtr-box { stroke: #0969da; stroke: var(--vscode-charts-blue, #0969da); stroke-width: 2.5; }
.srtr-graph .unreachable { opacity: 0.6; }
.srtr-graph .unreachable .srtr-box { stroke-dasharray: 5 4; }
.srtr-graph .srtr-line { fill: none; stroke: currentColor; stroke-width: 1.2; }
.srtr-graph .srtr-arrow, .srtr-graph .srtr-start-mark { fill: currentColor; stroke: currentColor; }
.srtr-graph .taken { color: #0969da; color: var(--vscode-charts-blue, #0969da); }
.srtr-graph .taken .srtr-line { stroke-width: 2.4; }
.srtr-graph .srtr-correction .srtr-line { stroke-width: 2; stroke-dasharray: 6 4; }
.srtr-graph .srtr-correction.holds { color: #1a7f37; color: var(--vscode-charts-green, #1a7f37); }
.srtr-graph .srtr-correction.violated { color: #cf222e; color: var(--vscode-errorForeground, #cf222e); }
.srtr-graph .srtr-correction.unknown { color: #6e7781; color: var(--vscode-disabledForeground, #6e7781); }
";

/// An edge as drawn: its label's lines, its tooltip and its look.
struct Drawn {
    from: usize,
    to: usize,
    lines: Vec<String>,
    title: Option<String>,
    /// The group's attributes after its class.
    class: String,
    data: String,
}

pub(super) fn render(graph: &StateGraph) -> String {
    let tracing = graph.trace.is_some();
    let nodes: Vec<Vec<String>> = graph
        .states
        .iter()
        .map(|state| {
            let mut lines = vec![state.name.clone()];
            if state.unreachable {
                lines.push("(unreachable)".to_owned());
            }
            if tracing && state.visits > 0 {
                lines.push(super::visits(state.visits));
            }
            lines
        })
        .collect();
    let drawn = drawn_edges(graph);
    let count = graph.states.len();
    let spec = Graph {
        nodes: nodes.iter().map(|lines| state_size(lines)).collect(),
        edges: drawn
            .iter()
            .map(|d| EdgeSpec {
                from: d.from,
                to: d.to,
                label: label_size(&d.lines),
            })
            .collect(),
        first: graph.states.iter().position(|s| s.start),
        last: (0..count).filter(|i| graph.states[*i].is_final).collect(),
    };
    let laid = layout::lay_out(&spec);
    let (width, height) = (laid.width, laid.height);
    let mut out = String::with_capacity(512 + 400 * (count + drawn.len()));
    let _ = write!(
        out,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"srtr-graph\" width=\"{width:.0}\" height=\"{height:.0}\" \
         viewBox=\"0 0 {width:.0} {height:.0}\" role=\"img\" aria-label=\"{}\">\n<style>\n{STYLE}</style>\n\
         <rect class=\"srtr-background\" x=\"0\" y=\"0\" width=\"{width:.0}\" height=\"{height:.0}\"/>\n",
        escape(&format!("State graph of {}", graph.machine))
    );
    for (route, edge) in laid.edges.iter().zip(&drawn) {
        let _ = write!(out, "<g class=\"{}\"{}>", edge.class, edge.data);
        if let Some(title) = &edge.title {
            let _ = write!(out, "<title>{}</title>", escape(title));
        }
        let _ = write!(out, "<path class=\"srtr-line\" d=\"M{}", point(route.start));
        for [c1, c2, end] in &route.curves {
            let _ = write!(out, " C{} {} {}", point(*c1), point(*c2), point(*end));
        }
        out.push_str("\"/>");
        if let Some([_, c2, end]) = route.curves.last() {
            arrow(&mut out, *c2, *end);
        }
        label_text(&mut out, route.label, &edge.lines);
        out.push_str("</g>\n");
    }
    for (index, state) in graph.states.iter().enumerate() {
        let centre = laid.nodes[index];
        let size = spec.nodes[index];
        let (x, y) = (centre.x - size.width / 2.0, centre.y - size.height / 2.0);
        let mut class = String::from("srtr-state");
        for (on, name) in [
            (state.start, " start"),
            (state.is_final, " final"),
            (state.unreachable, " unreachable"),
            (tracing && state.visits > 0, " visited"),
        ] {
            if on {
                class.push_str(name);
            }
        }
        let _ = write!(
            out,
            "<g class=\"{class}\" data-state=\"{}\"><title>{}</title>",
            escape(&state.name),
            escape(&nodes[index].join(", "))
        );
        if state.start {
            // A dot above the start, with an arrow into it.
            let top = Point { x: centre.x, y };
            let dot = Point {
                x: centre.x,
                y: y - 16.0,
            };
            let _ = write!(
                out,
                "<circle class=\"srtr-start-mark\" cx=\"{:.1}\" cy=\"{:.1}\" r=\"3.5\"/>\
                 <path class=\"srtr-line\" d=\"M{} L{}\"/>",
                dot.x,
                dot.y,
                point(dot),
                point(top)
            );
            arrow(&mut out, dot, top);
        }
        let _ = write!(
            out,
            "<rect class=\"srtr-box\" x=\"{x:.1}\" y=\"{y:.1}\" width=\"{:.1}\" height=\"{:.1}\" rx=\"8\"/>",
            size.width, size.height
        );
        if state.is_final {
            let _ = write!(
                out,
                "<rect class=\"srtr-box\" x=\"{:.1}\" y=\"{:.1}\" width=\"{:.1}\" height=\"{:.1}\" rx=\"6\"/>",
                x + 3.0,
                y + 3.0,
                size.width - 6.0,
                size.height - 6.0
            );
        }
        // One `<text>`, a `<tspan>` a line: the editors take the first
        // line of a clicked label as the state's name.
        let _ = write!(out, "<text text-anchor=\"middle\">");
        for (line, text) in nodes[index].iter().enumerate() {
            let baseline = y + PAD_Y + STATE_FONT * (LINE * line as f64 + 0.95);
            let _ = write!(
                out,
                "<tspan x=\"{:.1}\" y=\"{baseline:.1}\" font-size=\"{}\"{}>{}</tspan>",
                centre.x,
                if line == 0 { STATE_FONT } else { LABEL_FONT },
                if line == 0 {
                    " font-weight=\"600\""
                } else {
                    ""
                },
                escape(text)
            );
        }
        out.push_str("</text>");
        out.push_str("</g>\n");
    }
    out.push_str("</svg>\n");
    out
}

/// The edges and the corrections, as drawn.
fn drawn_edges(graph: &StateGraph) -> Vec<Drawn> {
    let tracing = graph.trace.is_some();
    let count = graph.states.len();
    let data = |from, to| {
        format!(
            " data-from=\"{}\" data-to=\"{}\"",
            escape(graph.state_name(from)),
            escape(graph.state_name(to))
        )
    };
    let mut drawn = Vec::new();
    for edge in &graph.edges {
        if edge.from.index() >= count || edge.to.index() >= count {
            continue;
        }
        let mut label = edge.label().unwrap_or_default();
        let taken = tracing && edge.taken > 0;
        if taken {
            label = super::join_label(&label, &format!("×{}", edge.taken));
        }
        drawn.push(Drawn {
            from: edge.from.index(),
            to: edge.to.index(),
            lines: lines(&label),
            title: edge.condition.as_deref().map(super::flat),
            class: if taken {
                "srtr-edge taken".to_owned()
            } else {
                "srtr-edge".to_owned()
            },
            data: data(edge.from, edge.to),
        });
    }
    for mark in &graph.corrections {
        if mark.from.index() >= count || mark.expected.index() >= count {
            continue;
        }
        drawn.push(correction(graph, mark, &data));
    }
    drawn
}

fn correction(
    graph: &StateGraph,
    mark: &CorrectionMark,
    data: &dyn Fn(crate::machine::StateId, crate::machine::StateId) -> String,
) -> Drawn {
    let look = match mark.holds {
        Some(true) => "holds",
        Some(false) => "violated",
        None => "unknown",
    };
    let label = graph.correction_label(mark);
    Drawn {
        from: mark.from.index(),
        to: mark.expected.index(),
        lines: lines(&label),
        title: Some(label),
        class: format!("srtr-correction {look}"),
        data: format!(" data-t=\"{}\"{}", mark.t, data(mark.from, mark.expected)),
    }
}

/// `label` on one line, or two when it is long, broken at the space
/// nearest its middle.
fn lines(label: &str) -> Vec<String> {
    if label.is_empty() {
        return Vec::new();
    }
    let chars: Vec<char> = label.chars().collect();
    if chars.len() <= LINE_CHARS {
        return vec![label.to_owned()];
    }
    let middle = chars.len() / 2;
    let split = (0..chars.len())
        .filter(|i| chars[*i] == ' ')
        .min_by_key(|i| i.abs_diff(middle))
        .unwrap_or(middle);
    let first: String = chars[..split].iter().collect();
    let second: String = chars[split..].iter().collect();
    vec![first.trim().to_owned(), second.trim().to_owned()]
}

fn text_width(text: &str, font: f64) -> f64 {
    text.chars().count() as f64 * font * ADVANCE
}

fn state_size(lines: &[String]) -> Size {
    let widest = lines
        .iter()
        .enumerate()
        .map(|(i, l)| text_width(l, if i == 0 { STATE_FONT } else { LABEL_FONT }))
        .fold(0.0, f64::max);
    Size {
        width: (widest + 2.0 * PAD_X).max(56.0),
        height: STATE_FONT * LINE * lines.len() as f64 + 2.0 * PAD_Y,
    }
}

fn label_size(lines: &[String]) -> Size {
    if lines.is_empty() {
        return Size::default();
    }
    Size {
        width: lines
            .iter()
            .map(|l| text_width(l, LABEL_FONT))
            .fold(0.0, f64::max),
        height: LABEL_FONT * LINE * lines.len() as f64,
    }
}

/// A label's lines, from the top left corner of its box.
fn label_text(out: &mut String, at: Point, lines: &[String]) {
    for (line, text) in lines.iter().enumerate() {
        let baseline = at.y + LABEL_FONT * (LINE * line as f64 + 0.95);
        let _ = write!(
            out,
            "<text class=\"srtr-label\" x=\"{:.1}\" y=\"{baseline:.1}\" font-size=\"{LABEL_FONT}\">{}</text>",
            at.x,
            escape(text)
        );
    }
}

/// An arrowhead at `tip`, pointing away from `from`.
fn arrow(out: &mut String, from: Point, tip: Point) {
    let (dx, dy) = (tip.x - from.x, tip.y - from.y);
    let length = dx.hypot(dy);
    let (ux, uy) = if length > 1e-9 {
        (dx / length, dy / length)
    } else {
        (0.0, 1.0)
    };
    let back = Point {
        x: tip.x - 8.0 * ux,
        y: tip.y - 8.0 * uy,
    };
    let left = Point {
        x: back.x - 3.5 * uy,
        y: back.y + 3.5 * ux,
    };
    let right = Point {
        x: back.x + 3.5 * uy,
        y: back.y - 3.5 * ux,
    };
    let _ = write!(
        out,
        "<path class=\"srtr-arrow\" d=\"M{} L{} L{} Z\"/>",
        point(tip),
        point(left),
        point(right)
    );
}

fn point(p: Point) -> String {
    format!("{:.1},{:.1}", p.x, p.y)
}

fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            c => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests;
