//! Which parameters a repair may change (SPEC §2).
//!
//! A parameter is unrepairable when a value that depends on it, directly or
//! through `let`s, is an argument of a transcendental built-in: the SMT
//! encoding cannot express `sin(viewAng)` exactly, so the repair keeps such a
//! parameter at its value and treats it as a constant. Every other parameter
//! reaches the conditions through arithmetic the encoding expresses exactly.
//!
//! For each unrepairable parameter the analysis keeps the chain that makes it
//! so — the `let`s the value flows through and the call it reaches — because
//! "unrepairable" without a reason is something a user must guess about.
//! It also finds the places where repairable parameters meet in a product (or
//! a division by one), which make the repair problem nonlinear.

use std::collections::BTreeMap;

use crate::builtins::{Builtin, FunctionClass};
use crate::diagnostic::{Code, Diagnostic, Severity};
use crate::machine::{Expr, ExprKind, LetId, Machine, ParamId, Stmt};
use crate::span::Span;
use crate::syntax::ast::BinaryOp;

/// Whether a repair may change one parameter.
#[derive(Clone, Debug, PartialEq)]
pub enum Repairability {
    Repairable,
    Unrepairable(Reason),
}

impl Repairability {
    pub fn is_repairable(&self) -> bool {
        matches!(self, Repairability::Repairable)
    }
}

/// How a parameter reaches a transcendental call: `param → let … → call`.
#[derive(Clone, Debug, PartialEq)]
pub struct Reason {
    pub param: ParamId,
    /// The `let` statements the value flows through, in order; the last one
    /// holds the call when the call is inside a `let`.
    pub lets: Vec<ReasonLet>,
    /// The transcendental function and the span of its call.
    pub function: Builtin,
    pub call_span: Span,
    /// Whether the call is inside the last of `lets` (rather than in a
    /// condition or in a `let` of its own that is not listed).
    pub call_in_last_let: bool,
}

/// One `let` on a reason's chain.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReasonLet {
    pub id: LetId,
    /// The whole `let` statement.
    pub span: Span,
}

impl Reason {
    /// The chain as a user reads it, with source text for each step:
    /// `viewAng → maxYLoc = maxDist * sin(viewAng)`.
    pub fn describe(&self, machine: &Machine, source: &str) -> String {
        let mut out = machine.param(self.param).name.clone();
        for step in &self.lets {
            out.push_str(" → ");
            out.push_str(&let_text(source, step.span));
        }
        if !self.call_in_last_let {
            out.push_str(" → ");
            out.push_str(&collapse(source.get(self.call_span.range()).unwrap_or("")));
        }
        out
    }
}

/// `let x = e;` without `let` and `;`, whitespace collapsed.
fn let_text(source: &str, span: Span) -> String {
    let text = source.get(span.range()).unwrap_or("");
    let text = text.trim();
    let text = text.strip_prefix("let").unwrap_or(text);
    let text = text.strip_suffix(';').unwrap_or(text);
    collapse(text)
}

fn collapse(text: &str) -> String {
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// A product (or division) in which repairable parameters meet.
#[derive(Clone, Debug, PartialEq)]
pub struct Product {
    pub span: Span,
    /// The repairable parameters on the left and on the right.
    pub left: Vec<ParamId>,
    pub right: Vec<ParamId>,
    pub op: ProductOp,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ProductOp {
    Mul,
    Div,
    Dot,
    Cross,
}

/// The result of the analysis for one machine.
#[derive(Clone, Debug, PartialEq)]
pub struct Repairabilities {
    /// By [`ParamId`].
    pub params: Vec<Repairability>,
    /// Where the repair problem becomes nonlinear, in source order.
    pub products: Vec<Product>,
}

impl Repairabilities {
    pub fn get(&self, id: ParamId) -> &Repairability {
        &self.params[id.index()]
    }

    pub fn is_repairable(&self, id: ParamId) -> bool {
        self.get(id).is_repairable()
    }

    pub fn is_nonlinear(&self) -> bool {
        !self.products.is_empty()
    }

    /// Info diagnostics: one per unrepairable parameter (with its chain as
    /// labels) and one per product of repairable parameters.
    pub fn diagnostics(&self, machine: &Machine) -> Vec<Diagnostic> {
        let mut out = Vec::new();
        for (i, repairability) in self.params.iter().enumerate() {
            let Repairability::Unrepairable(reason) = repairability else {
                continue;
            };
            let param = machine.param(ParamId(i as u32));
            let mut diagnostic = Diagnostic::new(
                Code::UnrepairableParameter,
                Severity::Info,
                param.span,
                format!(
                    "parameter `{}` cannot be repaired: it reaches `{}`, which the solver cannot reason about exactly",
                    param.name,
                    reason.function.name()
                ),
            )
            .with_span_label("kept at its current value in every repair");
            for step in &reason.lets {
                let name = &machine.lets[step.id.index()].name;
                diagnostic = diagnostic.with_label(step.span, format!("flows into `{name}`"));
            }
            diagnostic = diagnostic
                .with_label(
                    reason.call_span,
                    format!("`{}` is transcendental", reason.function.name()),
                )
                .with_note(
                    "repairs treat it as a constant; the other parameters are repaired around it",
                );
            out.push(diagnostic);
        }
        for product in &self.products {
            let names = |ids: &[ParamId]| {
                ids.iter()
                    .map(|id| format!("`{}`", machine.param(*id).name))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            let message = match product.op {
                ProductOp::Div => format!(
                    "dividing by repairable parameter {} makes the repair problem nonlinear",
                    names(&product.right)
                ),
                _ => {
                    let mut all = product.left.clone();
                    all.extend(&product.right);
                    all.sort();
                    all.dedup();
                    if all.len() == 1 {
                        format!(
                            "repairable parameter {} is multiplied by itself here, which makes the repair problem nonlinear",
                            names(&all)
                        )
                    } else {
                        format!(
                            "repairable parameters {} are multiplied here, which makes the repair problem nonlinear",
                            names(&all)
                        )
                    }
                }
            };
            out.push(
                Diagnostic::new(Code::NonlinearRepair, Severity::Info, product.span, message)
                    .with_note(
                        "the parameters stay repairable; the solver is slower on such problems and cannot prove its answer optimal",
                    ),
            );
        }
        out
    }
}

/// Analyses `machine`'s transition function.
pub fn analyze(machine: &Machine) -> Repairabilities {
    let mut analysis = Analysis {
        lets: vec![Deps::new(); machine.lets.len()],
        let_spans: vec![Span::default(); machine.lets.len()],
        reasons: BTreeMap::new(),
        products: Vec::new(),
        current_let: None,
    };
    analysis.block(&machine.transition);
    let params = (0..machine.params.len())
        .map(|i| match analysis.reasons.remove(&ParamId(i as u32)) {
            Some(reason) => Repairability::Unrepairable(reason),
            None => Repairability::Repairable,
        })
        .collect::<Vec<_>>();
    let repairable = |id: &ParamId| params[id.index()].is_repairable();
    let products = analysis
        .products
        .into_iter()
        .filter_map(|(span, op, left, right)| {
            let left: Vec<ParamId> = left.into_iter().filter(repairable).collect();
            let right: Vec<ParamId> = right.into_iter().filter(repairable).collect();
            let meets = match op {
                ProductOp::Div => !right.is_empty(),
                _ => !left.is_empty() && !right.is_empty(),
            };
            meets.then_some(Product {
                span,
                left,
                right,
                op,
            })
        })
        .collect();
    Repairabilities { params, products }
}

/// The parameters a value depends on, each with the `let`s it flows through.
type Deps = BTreeMap<ParamId, Vec<ReasonLet>>;

struct Analysis {
    /// What each `let` depends on.
    lets: Vec<Deps>,
    let_spans: Vec<Span>,
    /// The first (in source order) reason found for each parameter.
    reasons: BTreeMap<ParamId, Reason>,
    /// Products whose operands both depend on parameters, before filtering
    /// to repairable ones.
    products: Vec<(Span, ProductOp, Vec<ParamId>, Vec<ParamId>)>,
    /// The `let` whose value is being analysed.
    current_let: Option<ReasonLet>,
}

impl Analysis {
    fn block(&mut self, stmts: &[Stmt]) {
        for stmt in stmts {
            match stmt {
                Stmt::Let { id, value, span } => {
                    let step = ReasonLet {
                        id: *id,
                        span: *span,
                    };
                    self.let_spans[id.index()] = *span;
                    self.current_let = Some(step);
                    let deps = self.expr(value);
                    self.current_let = None;
                    self.lets[id.index()] = deps;
                }
                Stmt::If {
                    condition,
                    then,
                    otherwise,
                    ..
                } => {
                    self.expr(condition);
                    self.block(then);
                    self.block(otherwise);
                }
                Stmt::Return { value, .. } => {
                    self.expr(value);
                }
            }
        }
    }

    fn expr(&mut self, expr: &Expr) -> Deps {
        match &expr.kind {
            ExprKind::Num(_)
            | ExprKind::Bool(_)
            | ExprKind::State(_)
            | ExprKind::CurrentState
            | ExprKind::Input(_)
            | ExprKind::Var(_)
            | ExprKind::Error => Deps::new(),
            ExprKind::Param(id) => Deps::from([(*id, Vec::new())]),
            ExprKind::Let(id) => {
                let step = ReasonLet {
                    id: *id,
                    span: self.let_spans[id.index()],
                };
                self.lets[id.index()]
                    .iter()
                    .map(|(param, chain)| {
                        let mut chain = chain.clone();
                        chain.push(step);
                        (*param, chain)
                    })
                    .collect()
            }
            ExprKind::Unary(_, operand) | ExprKind::Field(operand, _) => self.expr(operand),
            ExprKind::Binary(op, left, right) => {
                let (l, r) = (self.expr(left), self.expr(right));
                let product = match op {
                    BinaryOp::Mul => Some(ProductOp::Mul),
                    BinaryOp::Div => Some(ProductOp::Div),
                    _ => None,
                };
                if let Some(op) = product {
                    self.note_product(expr.span, op, &l, &r);
                }
                union(l, r)
            }
            ExprKind::Call(builtin, args) => {
                let deps: Vec<Deps> = args.iter().map(|arg| self.expr(arg)).collect();
                match builtin {
                    Builtin::Dot | Builtin::Cross if deps.len() == 2 => {
                        let op = if *builtin == Builtin::Dot {
                            ProductOp::Dot
                        } else {
                            ProductOp::Cross
                        };
                        self.note_product(expr.span, op, &deps[0], &deps[1]);
                    }
                    _ => {}
                }
                let all = deps.into_iter().fold(Deps::new(), union);
                if builtin.class() == FunctionClass::Transcendental {
                    for (param, chain) in &all {
                        self.reasons.entry(*param).or_insert_with(|| {
                            let mut lets = chain.clone();
                            let call_in_last_let = self.current_let.is_some();
                            if let Some(current) = self.current_let {
                                lets.push(current);
                            }
                            Reason {
                                param: *param,
                                lets,
                                function: *builtin,
                                call_span: expr.span,
                                call_in_last_let,
                            }
                        });
                    }
                }
                all
            }
        }
    }

    fn note_product(&mut self, span: Span, op: ProductOp, left: &Deps, right: &Deps) {
        let meets = match op {
            ProductOp::Div => !right.is_empty(),
            _ => !left.is_empty() && !right.is_empty(),
        };
        if meets {
            self.products.push((
                span,
                op,
                left.keys().copied().collect(),
                right.keys().copied().collect(),
            ));
        }
    }
}

/// Both dependency sets, keeping the shorter chain for a parameter in both.
fn union(mut a: Deps, b: Deps) -> Deps {
    for (param, chain) in b {
        match a.get(&param) {
            Some(existing) if existing.len() <= chain.len() => {}
            _ => {
                a.insert(param, chain);
            }
        }
    }
    a
}

#[cfg(test)]
mod tests {
    use super::*;

    fn machine(text: &str) -> Machine {
        let analysis = crate::analyze(text);
        assert!(
            !analysis.has_errors(),
            "test machine has errors: {:?}",
            analysis.diagnostics
        );
        analysis.machine.expect("a machine")
    }

    const FIG3: &str = include_str!("../../samples/fig3/attacker.rsm");

    #[test]
    fn the_paper_attacker_has_one_unrepairable_parameter() {
        let m = machine(FIG3);
        let result = analyze(&m);
        let by_name = |name: &str| result.get(m.param_named(name).expect("declared"));
        assert!(by_name("aimMargin").is_repairable());
        assert!(by_name("maxDist").is_repairable());
        assert!(by_name("kickTimeout").is_repairable());
        let Repairability::Unrepairable(reason) = by_name("viewAng") else {
            panic!("viewAng should be unrepairable");
        };
        assert_eq!(
            reason.describe(&m, FIG3),
            "viewAng → maxYLoc = maxDist * sin(viewAng)"
        );
        assert_eq!(&FIG3[reason.call_span.range()], "sin(viewAng)");
        assert!(!result.is_nonlinear());
    }

    #[test]
    fn chains_go_through_lets_and_conditions() {
        let text = "machine M { states A, B; input x: num; param p = 1; param q = 2;
            transition {
              let a = p * 2;
              let b = a + x;
              if (cos(b) > 0 && q < x) { return B; }
              return A;
            } }";
        let m = machine(text);
        let result = analyze(&m);
        let Repairability::Unrepairable(reason) = result.get(ParamId(0)) else {
            panic!("p should be unrepairable");
        };
        assert_eq!(
            reason.describe(&m, text),
            "p → a = p * 2 → b = a + x → cos(b)"
        );
        assert!(result.is_repairable(ParamId(1)));
    }

    #[test]
    fn products_of_repairable_parameters_are_nonlinear() {
        let text = "machine M { states A, B; input x: num; param p = 1; param q = 2; param r = 3;
            transition {
              let s = p * q;
              if (s > x && x / r > 1 && 2 * p < x) { return B; }
              return A;
            } }";
        let m = machine(text);
        let result = analyze(&m);
        assert_eq!(result.products.len(), 2);
        assert_eq!(result.products[0].op, ProductOp::Mul);
        assert_eq!(result.products[1].op, ProductOp::Div);
        let diagnostics = result.diagnostics(&m);
        assert_eq!(diagnostics.len(), 2);
        assert!(diagnostics[0].message.contains("`p`, `q` are multiplied"));
        assert!(
            diagnostics[1]
                .message
                .contains("dividing by repairable parameter `r`")
        );
    }

    #[test]
    fn a_product_with_an_unrepairable_parameter_stays_linear() {
        let m = machine(FIG3);
        // maxDist * sin(viewAng): viewAng is a constant in every repair.
        assert!(analyze(&m).products.is_empty());
    }
}
