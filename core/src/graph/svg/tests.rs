//! The pictures measured: every sample machine's SVG read back as geometry
//! (state boxes, label boxes estimated from font size times characters,
//! edge lines sampled along their Béziers), and checked for what makes a
//! picture readable, not only that it is there.

use std::path::Path;

use crate::check::analyze;
use crate::graph::{CorrectionMark, StateGraph, state_graph};

/// A box: left, top, right, bottom.
#[derive(Clone, Copy, Debug)]
struct Rect {
    x0: f64,
    y0: f64,
    x1: f64,
    y1: f64,
}

impl Rect {
    fn overlaps(&self, other: &Rect) -> bool {
        // Boxes that touch do not overlap.
        let slack = 0.5;
        self.x0 + slack < other.x1
            && other.x0 + slack < self.x1
            && self.y0 + slack < other.y1
            && other.y0 + slack < self.y1
    }

    fn distance(&self, (x, y): (f64, f64)) -> f64 {
        let dx = (self.x0 - x).max(x - self.x1).max(0.0);
        let dy = (self.y0 - y).max(y - self.y1).max(0.0);
        dx.hypot(dy)
    }
}

/// What the SVG shows.
struct Picture {
    width: f64,
    height: f64,
    states: Vec<(String, Rect)>,
    edges: Vec<DrawnEdge>,
}

struct DrawnEdge {
    name: String,
    /// Points along the line.
    line: Vec<(f64, f64)>,
    labels: Vec<(String, Rect)>,
}

fn number(node: roxmltree::Node<'_, '_>, name: &str) -> f64 {
    node.attribute(name)
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no number {name} on {node:?}"))
}

fn has_class(node: roxmltree::Node<'_, '_>, class: &str) -> bool {
    node.attribute("class")
        .is_some_and(|c| c.split(' ').any(|c| c == class))
}

/// The points of a path `M x,y C x,y x,y x,y …`, each cubic sampled.
fn line_points(d: &str) -> Vec<(f64, f64)> {
    let numbers: Vec<f64> = d
        .split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-'))
        .filter_map(|n| n.parse().ok())
        .collect();
    let points: Vec<(f64, f64)> = numbers.chunks_exact(2).map(|p| (p[0], p[1])).collect();
    let mut out = vec![points[0]];
    for curve in points[1..].chunks_exact(3) {
        let p0 = *out.last().expect("a start");
        let [p1, p2, p3] = [curve[0], curve[1], curve[2]];
        for step in 1..=16 {
            let t = f64::from(step) / 16.0;
            let u = 1.0 - t;
            let at = |a: f64, b: f64, c: f64, d: f64| {
                u * u * u * a + 3.0 * u * u * t * b + 3.0 * u * t * t * c + t * t * t * d
            };
            out.push((at(p0.0, p1.0, p2.0, p3.0), at(p0.1, p1.1, p2.1, p3.1)));
        }
    }
    out
}

/// A label line's box: as wide as its characters at a monospace advance of
/// 0.6 em, from 0.9 em above its baseline to 0.3 em below.
fn text_box(node: roxmltree::Node<'_, '_>) -> (String, Rect) {
    let text: String = node
        .descendants()
        .filter(|n| n.is_text())
        .filter_map(|n| n.text())
        .collect();
    let (x, y, size) = (
        number(node, "x"),
        number(node, "y"),
        number(node, "font-size"),
    );
    let width = text.chars().count() as f64 * size * 0.6;
    let x0 = match node.attribute("text-anchor") {
        Some("middle") => x - width / 2.0,
        _ => x,
    };
    (
        text,
        Rect {
            x0,
            y0: y - 0.9 * size,
            x1: x0 + width,
            y1: y + 0.3 * size,
        },
    )
}

fn picture(svg: &str) -> Picture {
    let document = roxmltree::Document::parse(svg).expect("well-formed XML");
    let root = document.root_element();
    let view: Vec<f64> = root
        .attribute("viewBox")
        .expect("a view box")
        .split(' ')
        .map(|n| n.parse().expect("a number"))
        .collect();
    let mut states = Vec::new();
    let mut edges = Vec::new();
    for group in root.children().filter(|n| n.has_tag_name("g")) {
        if has_class(group, "srtr-state") {
            let rect = group
                .children()
                .find(|n| n.has_tag_name("rect"))
                .expect("a state's box");
            let (x, y) = (number(rect, "x"), number(rect, "y"));
            states.push((
                group.attribute("data-state").expect("a name").to_owned(),
                Rect {
                    x0: x,
                    y0: y,
                    x1: x + number(rect, "width"),
                    y1: y + number(rect, "height"),
                },
            ));
        } else {
            let line = group
                .children()
                .find(|n| has_class(*n, "srtr-line"))
                .expect("an edge's line");
            edges.push(DrawnEdge {
                name: format!(
                    "{} -> {}",
                    group.attribute("data-from").unwrap_or("?"),
                    group.attribute("data-to").unwrap_or("?")
                ),
                line: line_points(line.attribute("d").expect("a path")),
                labels: group
                    .children()
                    .filter(|n| has_class(*n, "srtr-label"))
                    .map(text_box)
                    .collect(),
            });
        }
    }
    Picture {
        width: view[2],
        height: view[3],
        states,
        edges,
    }
}

/// How far a label may be from its own edge's line.
const NEAR: f64 = 12.0;

/// The geometry checks, each failure named.
fn problems(picture: &Picture) -> Vec<String> {
    let mut found = Vec::new();
    let labels: Vec<(&str, &str, Rect)> = picture
        .edges
        .iter()
        .flat_map(|e| {
            e.labels
                .iter()
                .map(|(t, r)| (e.name.as_str(), t.as_str(), *r))
        })
        .collect();
    for (i, (edge, text, rect)) in labels.iter().enumerate() {
        for (other_edge, other, other_rect) in &labels[i + 1..] {
            if rect.overlaps(other_rect) {
                found.push(format!(
                    "label `{text}` ({edge}) overlaps `{other}` ({other_edge})"
                ));
            }
        }
        for (state, state_rect) in &picture.states {
            if rect.overlaps(state_rect) {
                found.push(format!("label `{text}` ({edge}) overlaps state {state}"));
            }
        }
        let inside = rect.x0 >= 0.0
            && rect.y0 >= 0.0
            && rect.x1 <= picture.width
            && rect.y1 <= picture.height;
        if !inside {
            found.push(format!("label `{text}` ({edge}) is outside the canvas"));
        }
    }
    for edge in &picture.edges {
        for (text, rect) in &edge.labels {
            let nearest = edge
                .line
                .iter()
                .map(|p| rect.distance(*p))
                .fold(f64::INFINITY, f64::min);
            if nearest > NEAR {
                found.push(format!(
                    "label `{text}` is {nearest:.0} units from its edge {}",
                    edge.name
                ));
            }
        }
        for &(x, y) in &edge.line {
            if !(0.0..=picture.width).contains(&x) || !(0.0..=picture.height).contains(&y) {
                found.push(format!(
                    "edge {} leaves the canvas at ({x:.0}, {y:.0})",
                    edge.name
                ));
                break;
            }
        }
    }
    for (i, (state, rect)) in picture.states.iter().enumerate() {
        for (other, other_rect) in &picture.states[i + 1..] {
            if rect.overlaps(other_rect) {
                found.push(format!("state {state} overlaps state {other}"));
            }
        }
    }
    found
}

/// Every machine under `samples/`, by path.
fn samples() -> Vec<(String, String)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../samples");
    let mut found = Vec::new();
    for folder in std::fs::read_dir(&root).expect("samples/") {
        let folder = folder.expect("an entry").path();
        let Ok(files) = std::fs::read_dir(&folder) else {
            continue;
        };
        for file in files {
            let path = file.expect("an entry").path();
            if path.extension().is_some_and(|e| e == "rsm") {
                let text = std::fs::read_to_string(&path).expect("a sample");
                let name = path
                    .strip_prefix(&root)
                    .expect("under samples")
                    .display()
                    .to_string();
                found.push((name, text));
            }
        }
    }
    found.sort();
    found
}

fn graph_of(source: &str) -> StateGraph {
    let analysis = analyze(source);
    state_graph(analysis.runnable().expect("a valid sample"), source)
}

/// fig3 with a trace and a violated correction drawn over it, as the
/// editor shows it.
fn fig3_traced(source: &str) -> StateGraph {
    let analysis = analyze(source);
    let machine = analysis.runnable().expect("valid");
    let id = |name: &str| machine.state_named(name).expect("a state");
    let recorded = [id("START"), id("GOTO"), id("GOTO"), id("GOTO"), id("KICK")];
    state_graph(machine, source).with_trace(
        "run1",
        &recorded,
        vec![CorrectionMark {
            t: 5,
            from: id("GOTO"),
            expected: id("KICK"),
            holds: Some(false),
        }],
    )
}

#[test]
fn every_samples_picture_is_readable() {
    let samples = samples();
    assert!(samples.len() >= 5, "{samples:?}");
    for (name, source) in &samples {
        let mut graphs = vec![(name.clone(), graph_of(source))];
        if name.starts_with("fig3") {
            graphs.push((format!("{name} with run1"), fig3_traced(source)));
        }
        for (name, graph) in graphs {
            let svg = graph.to_svg();
            let picture = picture(&svg);
            assert_eq!(picture.states.len(), graph.states.len(), "{name}");
            assert_eq!(
                picture.edges.len(),
                graph.edges.len() + graph.corrections.len(),
                "{name}"
            );
            let problems = problems(&picture);
            assert!(
                problems.is_empty(),
                "{name}:\n{}\n{svg}",
                problems.join("\n")
            );
        }
    }
}

/// The paper's machines (fig3, the attacker, the deflector, the docker)
/// are at most three times as wide as tall, or as tall as wide.
#[test]
fn the_papers_machines_are_not_strips() {
    for (name, source) in samples() {
        if name.starts_with("ros2") {
            continue;
        }
        let picture = picture(&graph_of(&source).to_svg());
        let aspect = (picture.width / picture.height).max(picture.height / picture.width);
        assert!(
            aspect <= 3.0,
            "{name} is {:.0} × {:.0}",
            picture.width,
            picture.height
        );
    }
}

/// The checks catch what they are for: a label moved onto a state is
/// reported.
#[test]
fn the_checks_find_a_label_on_a_state() {
    let mut picture = picture(&graph_of(&samples()[0].1).to_svg());
    let (name, state) = picture.states[0].clone();
    let edge = picture
        .edges
        .iter_mut()
        .find(|e| !e.labels.is_empty() && !e.name.contains(&name))
        .expect("a label");
    edge.labels[0].1 = state;
    let found = problems(&picture);
    assert!(
        found.iter().any(|p| p.contains("overlaps state")),
        "{found:?}"
    );
    assert!(
        found.iter().any(|p| p.contains("units from its edge")),
        "{found:?}"
    );
}

/// The SVG names no colour of its own outside its style's fallbacks: a
/// dark theme's foreground and background reach every stroke and text.
#[test]
fn the_picture_takes_its_colours_from_the_theme() {
    let fig3 = samples()
        .into_iter()
        .find(|(name, _)| name.starts_with("fig3"))
        .expect("fig3");
    let svg = fig3_traced(&fig3.1).to_svg();
    let (style, body) = svg.split_once("</style>").expect("a style");
    for colour in ["black", "white", "#000", "fill=\"#", "stroke=\"#"] {
        assert!(!body.contains(colour), "{colour} in\n{body}");
    }
    for variable in [
        "var(--vscode-editor-foreground, #",
        "var(--vscode-editor-background, #",
        "currentColor",
    ] {
        assert!(style.contains(variable), "{variable} not in\n{style}");
    }
}

/// The start state is at the top of every sample's picture and its final
/// states at the bottom.
#[test]
fn the_start_comes_first_and_the_final_states_last() {
    for (name, source) in samples() {
        let graph = graph_of(&source);
        let picture = picture(&graph.to_svg());
        let top = |state: &str| {
            picture
                .states
                .iter()
                .find(|(n, _)| n == state)
                .map(|(_, r)| r.y0)
                .expect("drawn")
        };
        let highest = picture
            .states
            .iter()
            .map(|(_, r)| r.y0)
            .fold(f64::INFINITY, f64::min);
        let lowest = picture.states.iter().map(|(_, r)| r.y0).fold(0.0, f64::max);
        for state in &graph.states {
            if state.start {
                assert_eq!(top(&state.name), highest, "{name}: {}", state.name);
            }
            if state.is_final {
                assert_eq!(top(&state.name), lowest, "{name}: {}", state.name);
            }
        }
    }
}

/// Shapes the samples lack: unreachable states and a final one with no way
/// in, a state with three self-loops, two states that loop into each other,
/// and a correction that expects the state to stay.
#[test]
fn hand_made_machines_are_readable() {
    let machines = [
        "machine M {\n  states A, B, C, D;\n  final C;\n  input go: bool;\n  transition {\n    if (state == A && go) { return B; }\n    if (state == B) { return B; }\n    if (state == D) { return C; }\n  }\n}\n",
        "machine M {\n  states A, B;\n  input x: num;\n  transition {\n    if (state == A) {\n      if (x < 1) { return A; }\n      if (x < 2) { return A; }\n      if (x < 3) { return A; }\n      return B;\n    }\n    if (x > 10) { return A; }\n    return B;\n  }\n}\n",
        "machine M {\n  states A, B, C;\n  final C;\n  input x: num;\n  transition {\n    if (state == A && x > 1) { return B; }\n    if (state == B && x > 2) { return A; }\n    if (state == B && x > 3) { return C; }\n    if (state == C) { return A; }\n    return state;\n  }\n}\n",
    ];
    for source in machines {
        let graph = graph_of(source);
        let stays = graph.states.len() - 1;
        let graph = graph.with_trace(
            "t",
            &[],
            vec![CorrectionMark {
                t: 3,
                from: crate::machine::StateId(stays as u32),
                expected: crate::machine::StateId(stays as u32),
                holds: None,
            }],
        );
        let svg = graph.to_svg();
        let problems = problems(&picture(&svg));
        assert!(problems.is_empty(), "{}\n{svg}", problems.join("\n"));
    }
}

/// A machine too tangled to read still makes a picture with no overlap: 80
/// states with five transitions each, half of them to states far away
/// (long edges, which cross the layers between in one curve).
#[test]
fn a_dense_machine_still_has_no_overlaps() {
    let states = 80;
    let mut seed: u64 = 0x2545_f491_4f6c_dd1d;
    let mut next = |bound: usize| {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed % bound as u64) as usize
    };
    let names: Vec<String> = (0..states).map(|i| format!("S{i}")).collect();
    let mut source = format!(
        "machine Dense {{\n  states {};\n  input x: num;\n  transition {{\n",
        names.join(", ")
    );
    for i in 0..states {
        source += &format!("    if (state == S{i}) {{\n");
        for k in 0..5 {
            let to = if k % 2 == 0 {
                (i + 1 + next(3)) % states
            } else {
                next(states)
            };
            source += &format!("      if (x > {k}) {{ return S{to}; }}\n");
        }
        source += "    }\n";
    }
    source += "    return state;\n  }\n}\n";
    let graph = graph_of(&source);
    let svg = graph.to_svg();
    let picture = picture(&svg);
    assert_eq!(picture.edges.len(), graph.edges.len());
    let problems = problems(&picture);
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}
