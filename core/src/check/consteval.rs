//! Constant expressions: the values and bounds of parameters.
//!
//! A constant is built from numbers, `pi`, unary minus, `+ - * /` and
//! parentheses (SPEC §1). Anything else is reported, naming what the
//! offending name is, so the user sees why it is not constant.

use std::f64::consts::PI;

use crate::diagnostic::{Code, Diagnostic};
use crate::syntax::ast::{BinaryOp, Expr, ExprKind, UnaryOp};

/// Evaluates a constant. `Err(None)` means the expression is broken source,
/// already reported; `describe` says what a name refers to, if anything.
pub(crate) fn eval(
    expr: &Expr,
    describe: &dyn Fn(&str) -> Option<&'static str>,
) -> Result<f64, Option<Box<Diagnostic>>> {
    let value = eval_inner(expr, describe)?;
    if value.is_finite() {
        Ok(value)
    } else {
        Err(Some(Box::new(
            Diagnostic::error(
                Code::InvalidConstant,
                expr.span,
                "this constant is not a finite number",
            )
            .with_span_label(format!("evaluates to {value}")),
        )))
    }
}

const NOTE: &str = "a constant is built from numbers, `pi`, unary `-`, `+ - * /` and parentheses";

fn eval_inner(
    expr: &Expr,
    describe: &dyn Fn(&str) -> Option<&'static str>,
) -> Result<f64, Option<Box<Diagnostic>>> {
    let not_constant = |label: String| {
        Err(Some(Box::new(
            Diagnostic::error(
                Code::NotConstant,
                expr.span,
                "parameter values and bounds must be constants",
            )
            .with_span_label(label)
            .with_note(NOTE),
        )))
    };
    match &expr.kind {
        ExprKind::Number(value) => Ok(*value),
        ExprKind::Pi => Ok(PI),
        ExprKind::Paren(inner) => eval_inner(inner, describe),
        ExprKind::Unary {
            op: UnaryOp::Neg,
            operand,
        } => Ok(-eval_inner(operand, describe)?),
        ExprKind::Binary {
            op, left, right, ..
        } => {
            let arithmetic = matches!(
                op,
                BinaryOp::Add | BinaryOp::Sub | BinaryOp::Mul | BinaryOp::Div
            );
            if !arithmetic {
                return not_constant(format!("`{}` is not allowed in a constant", op.as_str()));
            }
            let l = eval_inner(left, describe)?;
            let r = eval_inner(right, describe)?;
            Ok(match op {
                BinaryOp::Add => l + r,
                BinaryOp::Sub => l - r,
                BinaryOp::Mul => l * r,
                _ if r == 0.0 => {
                    return Err(Some(Box::new(
                        Diagnostic::error(
                            Code::InvalidConstant,
                            expr.span,
                            "division by zero in a constant",
                        )
                        .with_label(right.span, "this is zero"),
                    )));
                }
                _ => l / r,
            })
        }
        ExprKind::Unary {
            op: UnaryOp::Not, ..
        } => not_constant("`!` is not allowed in a constant".into()),
        ExprKind::Bool(_) => not_constant("a `bool` is not a number".into()),
        ExprKind::CurrentState => not_constant("`state` is known only at run time".into()),
        ExprKind::Name(ident) => match describe(&ident.text) {
            Some(kind) => not_constant(format!("`{}` is {kind}", ident.text)),
            None => not_constant(format!("`{}` is not a constant", ident.text)),
        },
        ExprKind::Field { .. } => not_constant("fields are not allowed in a constant".into()),
        ExprKind::Call { function, .. } => not_constant(format!(
            "calls (here to `{}`) are not allowed in a constant",
            function.text
        )),
        ExprKind::Error => Err(None),
    }
}
