//! Warnings about declarations nothing uses and states nothing enters.
//!
//! These run only on text without syntax errors: a half-typed line would
//! otherwise make every later declaration look unused.

use super::{Checker, Symbol};
use crate::diagnostic::{Code, Diagnostic};
use crate::machine::{InputId, LetId, Machine, ParamId, StateId, VarId};

impl Checker {
    pub(super) fn lint(&mut self, machine: &Machine) {
        let mut unused = Vec::new();
        for (i, input) in machine.inputs.iter().enumerate() {
            if !self.is_used(Symbol::Input(InputId(i as u32))) {
                unused.push((
                    input.span,
                    format!("input `{}` is never used", input.name),
                    None,
                ));
            }
        }
        for (i, var) in machine.vars.iter().enumerate() {
            if !self.is_used(Symbol::Var(VarId(i as u32))) {
                unused.push((var.span, format!("var `{}` is never used", var.name), None));
            }
        }
        for (i, param) in machine.params.iter().enumerate() {
            if !self.is_used(Symbol::Param(ParamId(i as u32))) {
                let note = "the transition function does not read it, so no repair can change it";
                unused.push((
                    param.span,
                    format!("parameter `{}` is never used", param.name),
                    Some(note),
                ));
            }
        }
        for (i, binding) in machine.lets.iter().enumerate() {
            if !self.is_used(Symbol::Let(LetId(i as u32))) {
                unused.push((
                    binding.span,
                    format!("`let {}` is never used", binding.name),
                    None,
                ));
            }
        }
        for (span, message, note) in unused {
            let mut diagnostic = Diagnostic::warning(Code::UnusedDeclaration, span, message);
            if let Some(note) = note {
                diagnostic = diagnostic.with_note(note);
            }
            self.diagnostics.push(diagnostic);
        }

        for (i, state) in machine.states.iter().enumerate() {
            let id = StateId(i as u32);
            if id != machine.start && !self.returned[i] {
                let diagnostic = Diagnostic::warning(
                    Code::UnreachableState,
                    state.span,
                    format!("state `{}` is never entered", state.name),
                )
                .with_note("no `return` names it and it is not the start state");
                self.diagnostics.push(diagnostic);
            }
        }
    }

    fn is_used(&self, symbol: Symbol) -> bool {
        self.used.contains(symbol)
    }
}
