//! Recording a trace from robot-side Rust code: one `TraceWriter::write` per
//! control tick.
//!
//! This example drives a toy version of the fig3 attacker towards a ball,
//! runs the machine's transition function (samples/fig3/attacker.rsm) every
//! tick, and records each tick as a trace element (SPEC §5):
//!
//!     cargo run -p srtr-core --example record_trace -- /tmp/approach.mcap
//!     cargo run -p srtr-core --example record_trace -- /tmp/approach.jsonl
//!
//! The format follows the extension. Open the MCAP file in Foxglove to see
//! the `state` field over time (see the README, "Traces in Foxglove").

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::ExitCode;

use srtr_core::eval;
use srtr_core::trace::{TraceElement, TraceFormat, TraceValue, TraceWriter, element_schema};

const MACHINE: &str = include_str!("../fig3/attacker.rsm");

fn main() -> ExitCode {
    let Some(path) = std::env::args_os().nth(1).map(PathBuf::from) else {
        eprintln!("usage: record_trace OUTPUT.mcap|OUTPUT.jsonl");
        return ExitCode::from(2);
    };
    let Some(format) = TraceFormat::from_path(&path) else {
        eprintln!("error: {}: expected a .mcap or .jsonl file", path.display());
        return ExitCode::from(2);
    };
    let analysis = srtr_core::analyze(MACHINE);
    let Some(machine) = analysis.runnable() else {
        eprintln!("error: the sample machine has errors");
        return ExitCode::FAILURE;
    };
    let mut writer = match TraceWriter::create(&path, format, None, Some(element_schema(machine))) {
        Ok(writer) => writer,
        Err(error) => {
            eprintln!("error: {error}");
            return ExitCode::FAILURE;
        }
    };
    let params = machine.param_values();
    let ball = [30.0, 40.0];
    let mut robot = [-60.0, 0.0];
    let mut state = "START".to_owned();
    let mut time_in_kick = 0.0;
    for t in 0..40u64 {
        let time = t as f64 * 0.1;
        let num = TraceValue::Num;
        let element = TraceElement {
            t,
            state: state.clone(),
            inputs: BTreeMap::from([
                ("ballLoc".to_owned(), TraceValue::Vec2(ball)),
                ("robotLoc".to_owned(), TraceValue::Vec2(robot)),
                ("robotAng".to_owned(), num(0.0)),
                ("targetAng".to_owned(), num(std::f64::consts::PI / 60.0)),
                ("time".to_owned(), num(time)),
            ]),
            vars: BTreeMap::from([
                ("lastKick".to_owned(), num(-10.0)),
                ("timeInKick".to_owned(), num(time_in_kick)),
            ]),
            stamp: Some(time),
        };
        // The robot's code: record the tick, then take the transition.
        if let Err(error) = writer.write(&element) {
            eprintln!("error: {error}");
            return ExitCode::FAILURE;
        }
        let next = match eval::step(machine, &params, &element) {
            Ok(next) => machine.state(next).name.clone(),
            Err(error) => {
                eprintln!("error at t={t}: {error}");
                return ExitCode::FAILURE;
            }
        };
        time_in_kick = if next == "KICK" {
            time_in_kick + 0.1
        } else {
            0.0
        };
        state = next;
        if state == "GOTO" {
            robot[0] = (robot[0] + 4.0).min(0.0);
        }
    }
    match writer.finish() {
        Ok(()) => {
            eprintln!("wrote {} (40 ticks)", path.display());
            ExitCode::SUCCESS
        }
        Err(error) => {
            eprintln!("error: {error}");
            ExitCode::FAILURE
        }
    }
}
