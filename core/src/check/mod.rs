//! The check stage: syntax tree to [`Machine`], with every semantic diagnostic.
//!
//! Names are resolved (one namespace for every declaration, block-scoped
//! `let`s that may not shadow), expressions are typed, parameter constants are
//! evaluated, and the lints run. A machine comes out whenever the file has a
//! `machine` with at least one state, even when it has errors, so an editor
//! keeps working on broken text; [`Analysis::runnable`] is the machine that is
//! safe to evaluate. This stage reads no files and knows nothing of traces.

mod consteval;
mod lints;
mod suggest;
mod transition;

use std::collections::HashMap;

use crate::builtins::Builtin;
use crate::diagnostic::{Code, Diagnostic};
use crate::machine::*;
use crate::span::Span;
use crate::syntax::{self, ast};
use crate::types::Type;

pub(crate) use suggest::similar;

/// Everything the front end knows about one source text.
#[derive(Clone, Debug)]
pub struct Analysis {
    pub file: ast::SourceFile,
    /// The checked machine; `None` only without a `machine` or without states.
    pub machine: Option<Machine>,
    /// Every definition and use of a name, in source order.
    pub symbols: Vec<Occurrence>,
    /// Syntax and semantic diagnostics, sorted by position.
    pub diagnostics: Vec<Diagnostic>,
}

impl Analysis {
    pub fn has_errors(&self) -> bool {
        self.diagnostics.iter().any(Diagnostic::is_error)
    }

    /// The machine, if the source has no errors and it may be evaluated.
    pub fn runnable(&self) -> Option<&Machine> {
        if self.has_errors() {
            None
        } else {
            self.machine.as_ref()
        }
    }
}

/// What a name refers to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Symbol {
    Machine,
    State(StateId),
    Input(InputId),
    Var(VarId),
    Param(ParamId),
    Let(LetId),
    Builtin(Builtin),
}

impl Symbol {
    /// The kind with an article, for messages: "a parameter".
    pub fn describe(self) -> &'static str {
        match self {
            Symbol::Machine => "the machine",
            Symbol::State(_) => "a state",
            Symbol::Input(_) => "an input",
            Symbol::Var(_) => "a program variable",
            Symbol::Param(_) => "a parameter",
            Symbol::Let(_) => "a `let` binding",
            Symbol::Builtin(_) => "a built-in function",
        }
    }
}

/// One occurrence of a name in the source.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Occurrence {
    pub span: Span,
    pub symbol: Symbol,
    pub is_definition: bool,
}

/// Parses and checks `text`.
pub fn analyze(text: &str) -> Analysis {
    let (file, syntax_errors) = syntax::parse(text);
    check(file, syntax_errors)
}

/// Checks a lowered file. `syntax_errors` are the parse's diagnostics: they
/// are kept, and their presence silences the lints that broken text would
/// make noisy (unused or unreachable things).
pub fn check(file: ast::SourceFile, mut syntax_errors: Vec<Diagnostic>) -> Analysis {
    // Read with the wrong line endings, the file is not the one its author
    // wrote: checking it would only report what follows from that.
    if syntax_errors.iter().any(|d| d.code == Code::LineEndings) {
        return Analysis {
            file,
            machine: None,
            symbols: Vec::new(),
            diagnostics: syntax_errors,
        };
    }
    if let Some(span) = file.too_deep {
        syntax_errors.push(too_deep_in_source(span));
    }
    let has_syntax_errors = !syntax_errors.is_empty();
    let mut checker = Checker::new(has_syntax_errors);
    checker.names_in_errors = file.names_in_errors.clone();
    checker.diagnostics = syntax_errors;
    let machine = match file.machines.as_slice() {
        [] => {
            checker.diagnostics.push(
                Diagnostic::error(Code::MissingMachine, Span::empty(0), "expected a `machine` declaration")
                    .with_note("an .rsm file holds one machine: `machine Name { states A; transition { ... } }`"),
            );
            None
        }
        [first, rest @ ..] => {
            for other in rest {
                checker.diagnostics.push(
                    Diagnostic::error(
                        Code::DuplicateMachine,
                        other.name.span,
                        "a file holds exactly one machine",
                    )
                    .with_span_label("second machine")
                    .with_label(first.name.span, "first machine")
                    .with_note("move each machine into a file of its own"),
                );
            }
            checker.machine(first)
        }
    };
    let mut diagnostics = checker.diagnostics;
    diagnostics.sort_by_key(|d| (d.span.start, d.span.end));
    let mut symbols = checker.occurrences;
    symbols.sort_by_key(|o| (o.span.start, o.span.end));
    Analysis {
        file,
        machine,
        symbols,
        diagnostics,
    }
}

fn too_deep_in_source(span: Span) -> Diagnostic {
    Diagnostic::error(
        Code::TooDeep,
        span,
        format!(
            "this nests deeper than {} levels, the most srtr analyses",
            syntax::MAX_DEPTH
        ),
    )
    .with_span_label("too deep")
    .with_note(
        "every block, `else if` and operand is one level; split the expression \
         or the `if` chain with `let`s or flatter conditions",
    )
}

/// Which inputs, vars, parameters and `let`s some expression reads, by id:
/// the lints report the others as unused. Flags in vectors rather than a map,
/// since every name in the transition function marks one.
#[derive(Debug, Default)]
struct Used {
    inputs: Vec<bool>,
    vars: Vec<bool>,
    params: Vec<bool>,
    lets: Vec<bool>,
}

impl Used {
    fn insert(&mut self, symbol: Symbol) {
        let (flags, index) = match symbol {
            Symbol::Input(id) => (&mut self.inputs, id.index()),
            Symbol::Var(id) => (&mut self.vars, id.index()),
            Symbol::Param(id) => (&mut self.params, id.index()),
            Symbol::Let(id) => (&mut self.lets, id.index()),
            Symbol::Machine | Symbol::State(_) | Symbol::Builtin(_) => return,
        };
        if flags.len() <= index {
            flags.resize(index + 1, false);
        }
        flags[index] = true;
    }

    fn contains(&self, symbol: Symbol) -> bool {
        let (flags, index) = match symbol {
            Symbol::Input(id) => (&self.inputs, id.index()),
            Symbol::Var(id) => (&self.vars, id.index()),
            Symbol::Param(id) => (&self.params, id.index()),
            Symbol::Let(id) => (&self.lets, id.index()),
            Symbol::Machine | Symbol::State(_) | Symbol::Builtin(_) => return false,
        };
        flags.get(index).copied().unwrap_or(false)
    }
}

/// One machine-level declaration as the namespace sees it.
#[derive(Clone, Copy, Debug)]
struct Global {
    symbol: Symbol,
    span: Span,
}

/// The state of one check: the namespace, what has been built so far, and
/// what has been used.
pub(super) struct Checker {
    diagnostics: Vec<Diagnostic>,
    /// Whether the syntax stage reported errors (the lints stay quiet then).
    has_syntax_errors: bool,
    /// Machine-level names: states, inputs, vars, parameters.
    globals: HashMap<String, Global>,
    states: Vec<State>,
    inputs: Vec<Slot>,
    vars: Vec<Slot>,
    params: Vec<Param>,
    lets: Vec<Let>,
    /// The depth of each `let`'s value with the `let`s it uses substituted;
    /// `None` past `MAX_DEPTH` (reported once, at the first such `let`).
    let_depths: Vec<Option<usize>>,
    /// `let`s in scope, by name; no shadowing means one per name.
    scope: HashMap<String, LetId>,
    /// The `let`s added to `scope`, popped at the end of their block.
    scope_log: Vec<LetId>,
    /// The symbols some expression reads.
    used: Used,
    /// For each state, whether some `return` names it.
    returned: Vec<bool>,
    occurrences: Vec<Occurrence>,
    /// The first `states` declaration, where a quick fix declares a new state.
    first_states_decl: Option<Span>,
    /// Names in text the parser skipped: never reported as unknown.
    names_in_errors: Vec<String>,
}

impl Checker {
    fn new(has_syntax_errors: bool) -> Checker {
        Checker {
            diagnostics: Vec::new(),
            has_syntax_errors,
            globals: HashMap::new(),
            states: Vec::new(),
            inputs: Vec::new(),
            vars: Vec::new(),
            params: Vec::new(),
            lets: Vec::new(),
            let_depths: Vec::new(),
            scope: HashMap::new(),
            scope_log: Vec::new(),
            used: Used::default(),
            returned: Vec::new(),
            occurrences: Vec::new(),
            first_states_decl: None,
            names_in_errors: Vec::new(),
        }
    }

    /// Whether `name` may have been declared in text lost to a syntax error.
    fn maybe_lost(&self, name: &str) -> bool {
        self.names_in_errors
            .binary_search_by(|n| n.as_str().cmp(name))
            .is_ok()
    }

    fn error(&mut self, diagnostic: Diagnostic) {
        self.diagnostics.push(diagnostic);
    }

    fn define(&mut self, span: Span, symbol: Symbol) {
        self.occurrences.push(Occurrence {
            span,
            symbol,
            is_definition: true,
        });
    }

    fn reference(&mut self, span: Span, symbol: Symbol) {
        self.occurrences.push(Occurrence {
            span,
            symbol,
            is_definition: false,
        });
        self.used.insert(symbol);
    }

    /// Reports a keyword used as a name; the grammar's context-aware lexer
    /// accepts one wherever the keyword itself could not stand.
    fn reject_keyword(&mut self, name: &ast::Ident) -> bool {
        if !KEYWORDS.contains(&name.text.as_str()) {
            return false;
        }
        let diagnostic = Diagnostic::error(
            Code::KeywordAsName,
            name.span,
            format!("`{}` is a keyword and cannot be used as a name", name.text),
        )
        .with_note(format!("the keywords are {}", list(KEYWORDS)));
        self.error(diagnostic);
        true
    }

    /// Adds a machine-level name; reports a duplicate and returns false.
    fn declare(&mut self, name: &ast::Ident, symbol: Symbol) -> bool {
        if self.reject_keyword(name) {
            return false;
        }
        if let Some(first) = self.globals.get(&name.text) {
            let diagnostic = Diagnostic::error(
                Code::DuplicateDeclaration,
                name.span,
                format!("the name `{}` is declared more than once", name.text),
            )
            .with_span_label(format!("declared again here as {}", symbol.describe()))
            .with_label(
                first.span,
                format!("first declared here as {}", first.symbol.describe()),
            )
            .with_note("names are unique across states, inputs, vars and parameters");
            self.error(diagnostic);
            return false;
        }
        self.globals.insert(
            name.text.clone(),
            Global {
                symbol,
                span: name.span,
            },
        );
        self.define(name.span, symbol);
        true
    }

    fn machine(&mut self, decl: &ast::MachineDecl) -> Option<Machine> {
        self.define(decl.name.span, Symbol::Machine);
        // Sized once: a big machine would otherwise grow the map many times.
        let names: usize = decl
            .decls
            .iter()
            .map(|item| match &item.kind {
                ast::DeclKind::States(names) => names.len(),
                ast::DeclKind::Input(_) | ast::DeclKind::Var(_) | ast::DeclKind::Param(_) => 1,
                ast::DeclKind::Start(_)
                | ast::DeclKind::Final(_)
                | ast::DeclKind::Transition(_) => 0,
            })
            .sum();
        self.globals.reserve(names);
        let mut start: Option<&ast::Ident> = None;
        let mut finals: Vec<&ast::Ident> = Vec::new();
        let mut transition: Option<(&ast::Block, Span)> = None;
        for item in &decl.decls {
            match &item.kind {
                ast::DeclKind::States(names) => {
                    self.first_states_decl.get_or_insert(item.span);
                    for name in names {
                        let id = StateId(self.states.len() as u32);
                        if self.declare(name, Symbol::State(id)) {
                            self.states.push(State {
                                name: name.text.clone(),
                                span: name.span,
                            });
                        }
                    }
                }
                ast::DeclKind::Start(name) => match start {
                    None => start = Some(name),
                    Some(first) => {
                        let diagnostic = Diagnostic::error(
                            Code::DuplicateStart,
                            item.span,
                            "the start state is declared twice",
                        )
                        .with_label(first.span, "first declared here");
                        self.error(diagnostic);
                    }
                },
                ast::DeclKind::Final(names) => finals.extend(names),
                ast::DeclKind::Input(slot) => {
                    let id = InputId(self.inputs.len() as u32);
                    if self.declare(&slot.name, Symbol::Input(id)) {
                        self.inputs.push(make_slot(slot, item));
                    }
                }
                ast::DeclKind::Var(slot) => {
                    let id = VarId(self.vars.len() as u32);
                    if self.declare(&slot.name, Symbol::Var(id)) {
                        self.vars.push(make_slot(slot, item));
                    }
                }
                ast::DeclKind::Param(param) => {
                    let id = ParamId(self.params.len() as u32);
                    if self.declare(&param.name, Symbol::Param(id)) {
                        let param = self.param(param, item);
                        self.params.push(param);
                    }
                }
                ast::DeclKind::Transition(block) => match transition {
                    None => transition = Some((block, item.span)),
                    Some((_, first)) => {
                        let diagnostic = Diagnostic::error(
                            Code::DuplicateTransition,
                            keyword_span(item.span, "transition"),
                            "a machine has exactly one `transition`",
                        )
                        .with_span_label("second `transition`")
                        .with_label(keyword_span(first, "transition"), "first `transition`")
                        .with_note("merge the two into one transition function");
                        self.error(diagnostic);
                    }
                },
            }
        }

        if self.states.is_empty() {
            let diagnostic = Diagnostic::error(
                Code::MissingStates,
                decl.name.span,
                format!("machine `{}` declares no states", decl.name.text),
            )
            .with_note("declare them with `states A, B, C;`");
            self.error(diagnostic);
            return None;
        }
        self.returned = vec![false; self.states.len()];

        let start = match start {
            Some(name) => self.state_ref(name, "start").unwrap_or(StateId(0)),
            None => StateId(0),
        };
        let mut final_ids = Vec::new();
        for name in finals {
            if let Some(id) = self.state_ref(name, "final")
                && !final_ids.contains(&id)
            {
                final_ids.push(id);
            }
        }

        let (body, transition_span) = match transition {
            Some((block, span)) => (self.transition(block), span),
            None if self.has_syntax_errors => {
                // Most likely the parser lost it in the syntax error.
                (Vec::new(), decl.name.span)
            }
            None => {
                let diagnostic = Diagnostic::error(
                    Code::MissingTransition,
                    decl.name.span,
                    format!("machine `{}` has no `transition`", decl.name.text),
                )
                .with_note("add the transition function: `transition { ... return STATE; }`");
                self.error(diagnostic);
                (Vec::new(), decl.name.span)
            }
        };

        let machine = Machine {
            name: decl.name.text.clone(),
            name_span: decl.name.span,
            docs: decl.docs.clone(),
            states: std::mem::take(&mut self.states),
            start,
            finals: final_ids,
            inputs: std::mem::take(&mut self.inputs),
            vars: std::mem::take(&mut self.vars),
            params: std::mem::take(&mut self.params),
            lets: std::mem::take(&mut self.lets),
            transition: body,
            transition_span,
        };
        if !self.has_syntax_errors {
            self.lint(&machine);
            self.diagnostics
                .extend(crate::repairability::analyze(&machine).diagnostics(&machine));
        }
        Some(machine)
    }

    /// Resolves the state named in `start` or `final`.
    fn state_ref(&mut self, name: &ast::Ident, keyword: &str) -> Option<StateId> {
        match self.globals.get(&name.text).copied() {
            Some(Global {
                symbol: Symbol::State(id),
                ..
            }) => {
                self.reference(name.span, Symbol::State(id));
                Some(id)
            }
            Some(global) => {
                let diagnostic = Diagnostic::error(
                    Code::UnknownState,
                    name.span,
                    format!(
                        "`{keyword}` needs a state, but `{}` is {}",
                        name.text,
                        global.symbol.describe()
                    ),
                )
                .with_label(global.span, "declared here");
                self.error(diagnostic);
                None
            }
            None => {
                let mut diagnostic = Diagnostic::error(
                    Code::UnknownState,
                    name.span,
                    format!("unknown state `{}`", name.text),
                )
                .with_span_label(format!("`{keyword}` names no declared state"));
                let states: Vec<&str> = self.states.iter().map(|s| s.name.as_str()).collect();
                if let Some(similar) = similar(&name.text, states.iter().copied()) {
                    diagnostic = diagnostic
                        .with_note(format!("a state with a similar name exists: `{similar}`"))
                        .with_fix(
                            format!("replace with `{similar}`"),
                            vec![crate::span::TextEdit {
                                span: name.span,
                                new_text: similar.to_owned(),
                            }],
                        );
                } else {
                    diagnostic = diagnostic.with_note(format!("the states are {}", list(&states)));
                }
                self.error(diagnostic);
                None
            }
        }
    }

    fn param(&mut self, decl: &ast::ParamDecl, item: &ast::Decl) -> Param {
        if let Some(annotation) = decl.ty
            && annotation.ty != ast::TypeName::Num
        {
            let diagnostic = Diagnostic::error(
                Code::TypeMismatch,
                annotation.span,
                format!("expected `num`, found `{}`", Type::from(annotation.ty)),
            )
            .with_span_label("parameters are real numbers")
            .with_note("write `param NAME = VALUE;` or `param NAME: num = VALUE;`");
            self.error(diagnostic);
        }
        let value = self.constant(&decl.value).unwrap_or(0.0);
        let bounds = decl.bounds.as_ref().and_then(|bounds| {
            let lo = self.constant(&bounds.lo);
            let hi = self.constant(&bounds.hi);
            Some(ParamBounds {
                lo: lo?,
                hi: hi?,
                span: bounds.span,
            })
        });
        if let (Some(bounds), Some(syntax)) = (bounds, &decl.bounds) {
            if bounds.lo > bounds.hi {
                let diagnostic = Diagnostic::error(
                    Code::InvalidBounds,
                    bounds.span,
                    format!(
                        "the lower bound {} is greater than the upper bound {}",
                        bounds.lo, bounds.hi
                    ),
                )
                .with_label(syntax.lo.span, "lower bound")
                .with_label(syntax.hi.span, "upper bound")
                .with_note("bounds are written `in [LO, HI]` with LO ≤ HI");
                self.error(diagnostic);
            } else if !(bounds.lo..=bounds.hi).contains(&value) {
                let diagnostic = Diagnostic::error(
                    Code::ParamOutOfBounds,
                    decl.value.span,
                    format!(
                        "the value {value} of `{}` is outside its bounds [{}, {}]",
                        decl.name.text, bounds.lo, bounds.hi
                    ),
                )
                .with_label(bounds.span, "the bounds")
                .with_note("change the value or widen the bounds");
                self.error(diagnostic);
            }
        }
        Param {
            name: decl.name.text.clone(),
            value,
            bounds,
            span: decl.name.span,
            value_span: decl.value.span,
            decl_span: item.span,
            docs: item.docs.clone(),
        }
    }

    fn constant(&mut self, expr: &ast::Expr) -> Option<f64> {
        let globals = &self.globals;
        let describe = |name: &str| globals.get(name).map(|g| g.symbol.describe());
        match consteval::eval(expr, &describe) {
            Ok(value) => Some(value),
            Err(diagnostic) => {
                self.diagnostics.extend(diagnostic.map(|d| *d));
                None
            }
        }
    }
}

fn make_slot(slot: &ast::Slot, item: &ast::Decl) -> Slot {
    Slot {
        name: slot.name.text.clone(),
        ty: slot
            .ty
            .map_or(Type::Error, |annotation| annotation.ty.into()),
        span: slot.name.span,
        decl_span: item.span,
        docs: item.docs.clone(),
    }
}

/// The span of the leading keyword of a declaration.
fn keyword_span(decl: Span, keyword: &str) -> Span {
    Span::new(decl.start, decl.start + keyword.len())
}

/// The reserved words of SPEC §1 (and the type names): the language's
/// keywords, which every editor-side list is held to
/// (`core/tests/editor_lists.rs`).
pub const KEYWORDS: &[&str] = &[
    "machine",
    "states",
    "start",
    "final",
    "input",
    "var",
    "param",
    "transition",
    "let",
    "if",
    "else",
    "return",
    "state",
    "true",
    "false",
    "in",
    "pi",
    "num",
    "bool",
    "vec2",
];

/// `A`, `A and B`, `A, B and C`, with backticks.
pub(crate) fn list(names: &[&str]) -> String {
    let quoted: Vec<String> = names.iter().map(|n| format!("`{n}`")).collect();
    match quoted.as_slice() {
        [] => "none".to_owned(),
        [one] => one.clone(),
        [rest @ .., last] => format!("{} and {last}", rest.join(", ")),
    }
}

#[cfg(test)]
mod tests;
