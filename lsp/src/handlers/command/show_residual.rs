//! `srtr.showResidual`: the residual at the selected timestep as an RSM
//! document.

use serde_json::{Value, json};

use crate::world::MachineSnapshot;

/// The residual at the selected timestep as an RSM document.
pub fn run(snapshot: &MachineSnapshot) -> Value {
    let (Some((machine, _)), Some(moment)) = (snapshot.runnable(), snapshot.moment()) else {
        return json!({ "text": format!("// {}\n", snapshot.no_moment()), "summary": null });
    };
    let summary = snapshot.summary().unwrap_or_default();
    let mut text = format!("// {summary}\n");
    match &moment.residual {
        Some(Ok(residual)) => {
            text += "// The residual transition function: inputs, vars and unrepairable\n";
            text += "// parameters at their values here; repairable parameters symbolic.\n";
            text += &residual.print(machine).to_string();
        }
        Some(Err(error)) => text += &format!("// no residual: {error}\n"),
        None => {
            if let Some(error) = moment.error() {
                text += &format!("// the machine cannot be evaluated here: {error}\n");
            }
        }
    }
    json!({ "text": text, "summary": summary })
}
