//! Residuals as RSM text: parameters by name, numbers in shortest
//! round-trip form, parentheses only where precedence needs them.

use std::fmt::{self, Write};

use super::{RStmt, Residual, Sym};
use crate::machine::Machine;
use crate::number::format_number;
use crate::syntax::ast::BinaryOp;

/// A residual ready to print (`Display`), or to print as a one-line
/// condition for each returned state.
#[derive(Debug)]
pub struct PrintedResidual<'a> {
    residual: &'a Residual,
    machine: &'a Machine,
}

impl<'a> PrintedResidual<'a> {
    pub(super) fn new(residual: &'a Residual, machine: &'a Machine) -> Self {
        PrintedResidual { residual, machine }
    }
}

impl fmt::Display for PrintedResidual<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut out = String::new();
        block(self.machine, &self.residual.body, 0, &mut out);
        f.write_str(&out)
    }
}

/// One symbolic expression as RSM text.
pub fn expression(machine: &Machine, sym: &Sym) -> String {
    let mut out = String::new();
    expr(machine, sym, 0, &mut out);
    out
}

fn indent(level: usize, out: &mut String) {
    for _ in 0..level {
        out.push_str("  ");
    }
}

fn block(machine: &Machine, stmts: &[RStmt], level: usize, out: &mut String) {
    for stmt in stmts {
        indent(level, out);
        stmt_text(machine, stmt, level, out);
    }
}

fn stmt_text(machine: &Machine, stmt: &RStmt, level: usize, out: &mut String) {
    match stmt {
        RStmt::Return(state) => {
            let _ = writeln!(out, "return {};", machine.state(*state).name);
        }
        RStmt::Fail(error) => {
            let _ = writeln!(out, "// run-time error here: {error}");
        }
        RStmt::If {
            condition,
            then,
            otherwise,
        } => {
            out.push_str("if (");
            expr(machine, condition, 0, out);
            out.push_str(") {\n");
            block(machine, then, level + 1, out);
            indent(level, out);
            match otherwise.as_slice() {
                [] => out.push_str("}\n"),
                [nested @ RStmt::If { .. }] => {
                    out.push_str("} else ");
                    stmt_text(machine, nested, level, out);
                }
                _ => {
                    out.push_str("} else {\n");
                    block(machine, otherwise, level + 1, out);
                    indent(level, out);
                    out.push_str("}\n");
                }
            }
        }
    }
}

/// Binding strength, loosest first, as SPEC §1 lists the operators.
fn precedence(op: BinaryOp) -> u8 {
    match op {
        BinaryOp::Or => 1,
        BinaryOp::And => 2,
        BinaryOp::Eq | BinaryOp::Ne => 3,
        BinaryOp::Lt | BinaryOp::Le | BinaryOp::Gt | BinaryOp::Ge => 4,
        BinaryOp::Add | BinaryOp::Sub => 5,
        BinaryOp::Mul | BinaryOp::Div => 6,
    }
}

const UNARY: u8 = 7;

fn expr(machine: &Machine, sym: &Sym, min: u8, out: &mut String) {
    match sym {
        Sym::Num(x) => {
            let text = format_number(*x);
            let paren = text.starts_with('-') && min > UNARY;
            wrap(paren, out, |out| out.push_str(&text));
        }
        Sym::Bool(b) => out.push_str(if *b { "true" } else { "false" }),
        Sym::Param(id) => out.push_str(&machine.param(*id).name),
        Sym::Fail(error) => {
            let _ = write!(out, "error(\"{error}\")");
        }
        Sym::Neg(operand) => wrap(min > UNARY, out, |out| {
            out.push('-');
            expr(machine, operand, UNARY, out);
        }),
        Sym::Not(operand) => wrap(min > UNARY, out, |out| {
            out.push('!');
            expr(machine, operand, UNARY, out);
        }),
        Sym::Call(builtin, args) => {
            out.push_str(builtin.name());
            out.push('(');
            for (i, arg) in args.iter().enumerate() {
                if i > 0 {
                    out.push_str(", ");
                }
                expr(machine, arg, 0, out);
            }
            out.push(')');
        }
        Sym::Binary(op, left, right) => {
            // `x + -2` reads better as `x - 2`; in f64 the two are equal.
            let (op, right_text) = match (op, &**right) {
                (BinaryOp::Add, Sym::Num(y)) if *y < 0.0 => {
                    (BinaryOp::Sub, Some(format_number(-y)))
                }
                (BinaryOp::Sub, Sym::Num(y)) if *y < 0.0 => {
                    (BinaryOp::Add, Some(format_number(-y)))
                }
                _ => (*op, None),
            };
            let p = precedence(op);
            // Arithmetic and logic associate to the left; comparisons and
            // equality do not chain, so both sides bind tighter.
            let (left_min, right_min) = match op {
                BinaryOp::Eq
                | BinaryOp::Ne
                | BinaryOp::Lt
                | BinaryOp::Le
                | BinaryOp::Gt
                | BinaryOp::Ge => (p + 1, p + 1),
                _ => (p, p + 1),
            };
            wrap(p < min, out, |out| {
                expr(machine, left, left_min, out);
                out.push(' ');
                out.push_str(op.as_str());
                out.push(' ');
                match right_text {
                    Some(text) => out.push_str(&text),
                    None => expr(machine, right, right_min, out),
                }
            });
        }
    }
}

fn wrap(paren: bool, out: &mut String, body: impl FnOnce(&mut String)) {
    if paren {
        out.push('(');
    }
    body(out);
    if paren {
        out.push(')');
    }
}
