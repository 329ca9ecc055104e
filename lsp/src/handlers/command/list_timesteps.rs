//! `srtr.listTimesteps`: the traces, corrections and timesteps a picker
//! offers.

use serde_json::{Value, json};
use srtr_core::session::Session;

use crate::world::MachineSnapshot;

/// Traces whose every timestep is listed (with its recorded state).
const LIST_LIMIT: usize = 2000;

/// The traces, the corrections and the timesteps to pick from.
pub fn run(snapshot: &MachineSnapshot) -> Value {
    let Some(session) = snapshot.session() else {
        return json!({ "traces": [], "corrections": [], "selected": null, "states": [] });
    };
    let states: Vec<String> = snapshot
        .runnable()
        .map(|(m, _)| m.states.iter().map(|s| s.name.clone()).collect())
        .unwrap_or_default();
    let traces: Vec<Value> = session
        .trace_names()
        .map(|name| {
            let range = session.t_range(name);
            let len = session.len(name);
            let timesteps: Option<Vec<Value>> = listed(session, name).map(|steps| {
                steps
                    .into_iter()
                    .map(|(t, state, time)| match time {
                        // A ROS 2 recording's tick: its time since the start.
                        Some(time) => json!({ "t": t, "state": state, "time": time }),
                        None => json!({ "t": t, "state": state }),
                    })
                    .collect()
            });
            json!({
                "name": name,
                "len": len,
                "first": range.map(|r| r.0),
                "last": range.map(|r| r.1),
                "timesteps": timesteps,
            })
        })
        .collect();
    let corrections: Vec<Value> = session
        .recorded_corrections()
        .iter()
        .map(|c| {
            let t = session.timestep_of(c);
            let recorded = t
                .and_then(|t| session.element(&c.trace, t).ok().flatten())
                .map(|e| e.state);
            let mut entry = json!({ "trace": c.trace, "t": t, "state": recorded, "note": c.note });
            // One or the other, as SPEC §4.2's JSON says it.
            if c.expect_not.is_empty() {
                entry["expect"] = json!(c.expect);
            } else {
                let not: Vec<&str> = c.expect_not.iter().map(|(s, _)| s.as_str()).collect();
                entry["expect_not"] = json!(not);
            }
            if let srtr_core::project::At::Time(seconds) = c.at {
                entry["time"] = json!(seconds);
            }
            entry
        })
        .collect();
    json!({
        "traces": traces,
        "corrections": corrections,
        "selected": snapshot.selection().map(|s| json!({ "trace": s.trace, "t": s.t })),
        "states": states,
    })
}

/// Each timestep of trace `name` with its recorded state and, for a ROS 2
/// recording, its tick's time; `None` past [`LIST_LIMIT`] timesteps. The
/// timesteps the trace holds, not every t in its range: a sparse trace
/// (nanosecond stamps as `t`) spans up to 2^64.
pub fn listed(session: &Session, name: &str) -> Option<Vec<(u64, String, Option<f64>)>> {
    (session.len(name) <= LIST_LIMIT).then(|| {
        session
            .timesteps(name)
            .unwrap_or_default()
            .into_iter()
            .filter_map(|t| session.element(name, t).ok().flatten())
            .map(|e| {
                let time = session.time_of(name, e.t);
                (e.t, e.state, time)
            })
            .collect()
    })
}
