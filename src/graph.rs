//! `srtr graph PATH`: the state graph of the machine as Graphviz DOT,
//! Mermaid or SVG (SPEC §7), with `--trace` the path a trace took and its
//! corrections drawn over it. The graph itself is core's ([`srtr_core::graph`]).

use std::io::Write;
use std::path::Path;

use srtr_core::graph;

use crate::{ColorMode, Outcome, load, render};

/// What `graph` prints.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum GraphFormat {
    /// Graphviz DOT (`| dot -Tpng`).
    Dot,
    /// A Mermaid `stateDiagram-v2` (Markdown on GitHub and GitLab draws it).
    Mermaid,
    /// SVG, laid out without Graphviz.
    Svg,
}

pub fn run(path: &Path, format: GraphFormat, trace: Option<&str>, color: ColorMode) -> Outcome {
    let opened = match load::open(path, &[], &[]) {
        Ok(opened) => opened,
        Err(error) => return load::report(&error, color),
    };
    let Ok(machine) = opened.machine() else {
        return Outcome::Failed;
    };
    let mut state_graph = graph::state_graph(machine, &opened.source);
    if let Some(name) = trace {
        match graph::trace_path(machine, &opened.session, name) {
            Ok((recorded, corrections)) => {
                state_graph = state_graph.with_trace(name, &recorded, corrections);
            }
            Err(error) => {
                eprintln!("error: {}", render::printable(&error.to_string()));
                return Outcome::Failed;
            }
        }
    }
    let text = match format {
        GraphFormat::Dot => state_graph.to_dot(),
        GraphFormat::Mermaid => state_graph.to_mermaid(),
        GraphFormat::Svg => state_graph.to_svg(),
    };
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => Outcome::Clean,
        // A closed pipe (`| head`) is the reader's choice, not an error.
        Err(error) if error.kind() == std::io::ErrorKind::BrokenPipe => Outcome::Clean,
        Err(error) => {
            eprintln!("error: cannot write the graph: {error}");
            Outcome::Failed
        }
    }
}
