//! `srtr.timeline {uri, trace?, repaired?}`: a trace's timeline as SVG
//! (core's [`srtr_core::timeline`]): the state returned at each timestep
//! and its corrections; with `repaired`, the repair runs first and the
//! timeline shows before and after it, the changed timesteps highlighted.
//! The trace is `trace`, else the selected one, else the project's first.

use std::sync::atomic::AtomicBool;

use serde_json::{Value, json};
use srtr_core::timeline;

use super::repair;
use crate::world::MachineSnapshot;

pub fn run(
    snapshot: &MachineSnapshot,
    trace: Option<&str>,
    repaired: bool,
    cancel: Option<&AtomicBool>,
) -> Result<Value, String> {
    let (machine, _) = snapshot
        .runnable()
        .ok_or("the machine has errors; fix them to see its timeline")?;
    let session = snapshot
        .session()
        .ok_or("no project with traces names this machine")?;
    let selected = snapshot.selection().map(|s| s.trace);
    let name = trace
        .map(str::to_owned)
        .or(selected)
        .or_else(|| session.trace_names().next().map(str::to_owned))
        .ok_or("the project has no traces")?;
    let old: Vec<f64> = machine.params.iter().map(|p| p.value).collect();
    let (values, summary) = if repaired {
        let (outcome, _) = repair::solve(snapshot, cancel)?;
        let summary = format!("{:?}", outcome.status).to_lowercase();
        (Some(outcome.values), Some(summary))
    } else {
        (None, None)
    };
    let timeline = timeline::timeline(machine, session, &name, &old, values.as_deref())
        .map_err(|e| e.to_string())?;
    let changed: Vec<u64> = timeline.changed().collect();
    Ok(json!({
        "svg": timeline.to_svg(),
        "trace": name,
        "elements": timeline.elements,
        "changed": changed,
        "status": summary,
    }))
}
