//! `srtr.stateGraph {uri, trace?}`: the machine's state graph as SVG, and as
//! Mermaid and DOT text (core's
//! [`srtr_core::graph`]), with `trace` the steps it took and its
//! corrections drawn over it; and where each state is declared, for the
//! editor to go there when the state is clicked.

use serde_json::{Value, json};
use srtr_core::graph;

use crate::to_proto;
use crate::world::MachineSnapshot;

pub fn run(snapshot: &MachineSnapshot, trace: Option<&str>) -> Result<Value, String> {
    let doc = &snapshot.doc;
    let analysis = snapshot.analysis().ok_or("not a machine")?;
    let machine = analysis
        .runnable()
        .ok_or("the machine has errors; fix them to see its graph")?;
    let mut state_graph = graph::state_graph(machine, &doc.text);
    if let Some(name) = trace {
        let session = snapshot
            .session()
            .ok_or("no project with traces names this machine")?;
        let (recorded, corrections) =
            graph::trace_path(machine, session, name).map_err(|e| e.to_string())?;
        state_graph = state_graph.with_trace(name, &recorded, corrections);
    }
    let svg = state_graph.to_svg();
    let states: Vec<Value> = state_graph
        .states
        .iter()
        .map(|s| {
            json!({
                "name": s.name,
                "range": to_proto::range(&doc.text, &doc.index, s.span),
                "start": s.start,
                "final": s.is_final,
                "unreachable": s.unreachable,
            })
        })
        .collect();
    Ok(json!({
        "svg": svg,
        "mermaid": state_graph.to_mermaid(),
        "dot": state_graph.to_dot(),
        "states": states,
        "trace": trace,
    }))
}
