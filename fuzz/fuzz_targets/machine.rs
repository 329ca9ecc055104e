//! Any text as a machine, through everything that reads one: parse, lower,
//! check, the formatter, repairability, binding an element, evaluation, the
//! residual and its printing. Each stage answers (a value or a diagnostic),
//! never panics, never overflows its stack.
//!
//! The first bytes up to a NUL are the source; what follows feeds the
//! element's numbers, so the fuzzer steers both.
#![no_main]

use libfuzzer_sys::fuzz_target;
use srtr_core::trace::{TraceElement, TraceValue};
use srtr_core::types::Type;

/// Numbers from the bytes after the source: interesting ones first.
struct Numbers<'a>(&'a [u8]);

impl Numbers<'_> {
    fn next(&mut self) -> f64 {
        const SPECIAL: [f64; 8] = [0.0, -0.0, 1.0, -1.0, 1e308, f64::MIN_POSITIVE, 0.5, 3.0];
        match self.0.split_first() {
            None => 1.0,
            Some((&b, rest)) if b < 0x80 => {
                self.0 = rest;
                SPECIAL[(b % 8) as usize] * f64::from(b / 8)
            }
            Some(_) if self.0.len() >= 9 => {
                let bytes: [u8; 8] = self.0[1..9].try_into().expect("eight bytes");
                self.0 = &self.0[9..];
                f64::from_le_bytes(bytes)
            }
            Some(_) => {
                self.0 = &[];
                2.0
            }
        }
    }

    fn value(&mut self, ty: &Type) -> TraceValue {
        match ty {
            Type::Bool => TraceValue::Bool(self.next() > 0.0),
            Type::Vec2 => TraceValue::Vec2([self.next(), self.next()]),
            _ => TraceValue::Num(self.next()),
        }
    }
}

fuzz_target!(|data: &[u8]| {
    // On a stack as big as the CLI's and the server's threads have: core
    // promises no overflow there (a `too-deep` error past MAX_DEPTH).
    let data = data.to_vec();
    std::thread::Builder::new()
        .stack_size(srtr_core::syntax::STACK_SIZE)
        .spawn(move || run(&data))
        .expect("a thread")
        .join()
        .expect("no panic");
});

fn run(data: &[u8]) {
    let split = data.iter().position(|&b| b == 0).unwrap_or(data.len());
    let Ok(text) = std::str::from_utf8(&data[..split]) else {
        return;
    };
    let mut numbers = Numbers(data.get(split + 1..).unwrap_or(&[]));

    let analysis = srtr_core::analyze(text);
    let _ = srtr_core::format::format(text);
    let Some(machine) = analysis.runnable() else {
        return;
    };
    let repairability = srtr_core::repairability::analyze(machine);
    let state = machine.states[numbers.next().abs() as usize % machine.states.len()]
        .name
        .clone();
    let element = TraceElement {
        t: 0,
        state,
        inputs: machine
            .inputs
            .iter()
            .map(|slot| (slot.name.clone(), numbers.value(&slot.ty)))
            .collect(),
        vars: machine
            .vars
            .iter()
            .map(|slot| (slot.name.clone(), numbers.value(&slot.ty)))
            .collect(),
        stamp: None,
    };
    let Ok(env) = srtr_core::eval::bind(machine, &element) else {
        return;
    };
    let values = machine.param_values();
    let _ = srtr_core::eval::next_state(machine, &values, &env);
    let _ = srtr_core::eval::explain(machine, &values, &env);
    let symbolic = |id| repairability.is_repairable(id);
    if let Ok(residual) = srtr_core::residual::residual(machine, &values, &symbolic, &env) {
        let _ = residual.print(machine).to_string();
        let _ = residual.returnable_states();
    }
}
