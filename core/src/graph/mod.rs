//! The state graph of a machine (SPEC §7 `srtr graph`, §8
//! `srtr.stateGraph`): one node per state, start and final marked, those no
//! path from the start reaches flagged; one edge per transition the
//! `transition` block can take, labelled with its condition as written
//! (shortened); over it, optionally, the path a trace took and its
//! corrections. Written as Graphviz DOT, as Mermaid, or as SVG ([`svg`])
//! laid out by core's own layered layout ([`layout`]). Every label is the
//! condition of its own branch, so each format's size is linear in the
//! machine's.
//!
//! The edges come from the `state == S` guards: a `return T` reached with
//! the states that its enclosing conditions allow is one edge from each of
//! them to `T`, labelled with those conditions that do not test the state.
//! `return state` and falling off the end (the state stays) are not drawn.

mod layout;
mod svg;

use std::collections::{BTreeSet, VecDeque};

use crate::eval;
use crate::machine::{Expr, ExprKind, Machine, StateId, Stmt};
use crate::session::Session;
use crate::span::Span;
use crate::syntax::ast::BinaryOp;
use crate::trace::TraceError;

/// The longest edge label drawn, in characters; longer ones end in `…`.
pub const LABEL_CHARS: usize = 40;

#[derive(Clone, Debug, PartialEq)]
pub struct StateGraph {
    pub machine: String,
    pub states: Vec<StateNode>,
    pub edges: Vec<Edge>,
    /// The corrections of the trace drawn over the graph.
    pub corrections: Vec<CorrectionMark>,
    /// The name of that trace, if one is drawn.
    pub trace: Option<String>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct StateNode {
    pub name: String,
    pub start: bool,
    pub is_final: bool,
    /// No path of edges leads here from the start state.
    pub unreachable: bool,
    /// The name in `states`.
    pub span: Span,
    /// How many trace elements were recorded in this state (with a trace).
    pub visits: usize,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Edge {
    pub from: StateId,
    pub to: StateId,
    /// The conditions of the branches that lead to it (other than the
    /// state tests), as written, joined by `&&`; never the negations of the
    /// branches before it, which would make an else-if chain's labels grow
    /// with its length. `otherwise` when only such negations lead here;
    /// `None` when it is taken whenever the state is `from`.
    pub condition: Option<String>,
    /// The `return` statement.
    pub span: Span,
    /// How many steps of the trace went from `from` to `to` (with a trace).
    pub taken: usize,
}

impl Edge {
    /// The condition shortened to [`LABEL_CHARS`], for a picture.
    pub fn label(&self) -> Option<String> {
        self.condition.as_deref().map(shorten)
    }
}

/// A correction of the drawn trace: at `t`, recorded in `from`, the
/// machine should return `expected`.
#[derive(Clone, Debug, PartialEq)]
pub struct CorrectionMark {
    pub t: u64,
    pub from: StateId,
    pub expected: StateId,
    /// Whether the current parameters satisfy it; `None` when it could not
    /// be evaluated.
    pub holds: Option<bool>,
}

/// Why a trace cannot be drawn over the graph.
#[derive(Clone, Debug, PartialEq)]
pub enum TracePathError {
    /// The session has no open trace of this name.
    Unknown {
        name: String,
        known: Vec<String>,
    },
    Trace(TraceError),
}

impl std::fmt::Display for TracePathError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TracePathError::Unknown { name, known } if known.is_empty() => {
                write!(f, "no trace `{name}`: the project has no traces")
            }
            TracePathError::Unknown { name, known } => write!(
                f,
                "no trace `{name}`: the project's traces are {}",
                known
                    .iter()
                    .map(|k| format!("`{k}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            TracePathError::Trace(error) => error.fmt(f),
        }
    }
}

impl std::error::Error for TracePathError {}

/// `Ok` when `session` has an open trace `name`; else the error naming the
/// traces it has.
pub fn known_trace(session: &Session, name: &str) -> Result<(), TracePathError> {
    if session.trace_names().any(|n| n == name) {
        return Ok(());
    }
    Err(TracePathError::Unknown {
        name: name.to_owned(),
        known: session.trace_names().map(str::to_owned).collect(),
    })
}

/// The states recorded in trace `name` of `session`, in order of `t` (an
/// element whose state the machine lacks is left out), and its
/// corrections, each evaluated with the machine's current parameters.
/// Reads the trace through its reader, one chunk at a time.
pub fn trace_path(
    machine: &Machine,
    session: &Session,
    name: &str,
) -> Result<(Vec<StateId>, Vec<CorrectionMark>), TracePathError> {
    known_trace(session, name)?;
    let mut recorded = Vec::new();
    session
        .walk(name, &mut |element| {
            if let Ok(env) = eval::bind(machine, element) {
                recorded.push(env.state);
            }
            Ok(())
        })
        .map_err(TracePathError::Trace)?;
    let params: Vec<f64> = machine.params.iter().map(|p| p.value).collect();
    let marks = session
        .corrections(machine)
        .into_iter()
        .filter(|c| c.trace == name)
        .filter_map(|c| {
            // A correction with `expect_not` names no edge to draw.
            let expected = c.expected.state()?;
            let element = session.element(name, c.t).ok().flatten()?;
            let from = eval::bind(machine, &element).ok()?.state;
            let holds = eval::step(machine, &params, &element)
                .ok()
                .map(|next| next == expected);
            Some(CorrectionMark {
                t: c.t,
                from,
                expected,
                holds,
            })
        })
        .collect();
    Ok((recorded, marks))
}

/// Every `(from, to)` transition the `state == S` guards of the transition
/// function allow, self-loops left out (the hover over a state lists them).
pub fn transitions(machine: &Machine) -> BTreeSet<(StateId, StateId)> {
    state_graph(machine, "")
        .edges
        .into_iter()
        .map(|e| (e.from, e.to))
        .filter(|(from, to)| from != to)
        .collect()
}

/// The graph of `machine`, whose spans point into `source`.
pub fn state_graph(machine: &Machine, source: &str) -> StateGraph {
    let all: BTreeSet<StateId> = (0..machine.states.len())
        .map(|i| StateId(i as u32))
        .collect();
    let mut edges = Vec::new();
    let mut conditions = Vec::new();
    walk(
        &machine.transition,
        &all,
        source,
        &mut conditions,
        &mut edges,
    );
    let reachable = reachable_from(machine.start, machine.states.len(), &edges);
    let states = machine
        .states
        .iter()
        .enumerate()
        .map(|(i, state)| StateNode {
            name: state.name.clone(),
            start: machine.start.index() == i,
            is_final: machine.finals.iter().any(|f| f.index() == i),
            unreachable: !reachable[i],
            span: state.span,
            visits: 0,
        })
        .collect();
    StateGraph {
        machine: machine.name.clone(),
        states,
        edges,
        corrections: Vec::new(),
        trace: None,
    }
}

impl StateGraph {
    /// Draws trace `name` over the graph: `recorded` is the state of each
    /// element in order of `t`; each step between two elements counts on
    /// its edge (a step no edge allows is left out: the recording and the
    /// machine disagree there, which `srtr check` reports).
    pub fn with_trace(
        mut self,
        name: &str,
        recorded: &[StateId],
        corrections: Vec<CorrectionMark>,
    ) -> StateGraph {
        for state in recorded {
            if let Some(node) = self.states.get_mut(state.index()) {
                node.visits += 1;
            }
        }
        for pair in recorded.windows(2) {
            if let Some(edge) = self
                .edges
                .iter_mut()
                .find(|e| e.from == pair[0] && e.to == pair[1])
            {
                edge.taken += 1;
            }
        }
        self.trace = Some(name.to_owned());
        self.corrections = corrections;
        self
    }

    fn state_name(&self, id: StateId) -> &str {
        self.states.get(id.index()).map_or("?", |s| s.name.as_str())
    }

    /// Graphviz DOT.
    pub fn to_dot(&self) -> String {
        let mut out = format!("digraph {} {{\n", dot_id(&self.machine));
        out.push_str("  node [shape=box, style=rounded];\n");
        if self.states.iter().any(|s| s.start) {
            out.push_str("  __start [shape=point, label=\"\"];\n");
        }
        for state in &self.states {
            let mut attrs = Vec::new();
            let mut label = state.name.clone();
            if state.unreachable {
                label.push_str("\\n(unreachable)");
                attrs.push("color=gray, fontcolor=gray, style=\"rounded,dashed\"".to_owned());
            }
            if state.is_final {
                attrs.push("peripheries=2".to_owned());
            }
            if self.trace.is_some() && state.visits > 0 {
                label.push_str(&format!("\\n{}", visits(state.visits)));
                attrs.push("penwidth=2".to_owned());
            }
            attrs.insert(0, format!("label={}", dot_string(&label)));
            out.push_str(&format!(
                "  {} [{}];\n",
                dot_id(&state.name),
                attrs.join(", ")
            ));
        }
        for state in self.states.iter().filter(|s| s.start) {
            out.push_str(&format!("  __start -> {};\n", dot_id(&state.name)));
        }
        for edge in &self.edges {
            let mut attrs = Vec::new();
            let mut label = edge.label().unwrap_or_default();
            if self.trace.is_some() && edge.taken > 0 {
                label = join_label(&label, &format!("×{}", edge.taken));
                attrs.push("penwidth=2, color=blue".to_owned());
            }
            if !label.is_empty() {
                attrs.insert(0, format!("label={}", dot_string(&label)));
            }
            // The whole condition on hover, where the label is shortened.
            if let Some(condition) = &edge.condition
                && edge.label().as_deref() != Some(flat(condition).as_str())
            {
                attrs.push(format!("tooltip={}", dot_string(&flat(condition))));
            }
            out.push_str(&format!(
                "  {} -> {}{};\n",
                dot_id(self.state_name(edge.from)),
                dot_id(self.state_name(edge.to)),
                if attrs.is_empty() {
                    String::new()
                } else {
                    format!(" [{}]", attrs.join(", "))
                }
            ));
        }
        for mark in &self.corrections {
            out.push_str(&format!(
                "  {} -> {} [label={}, style=dashed, color={}];\n",
                dot_id(self.state_name(mark.from)),
                dot_id(self.state_name(mark.expected)),
                dot_string(&self.correction_label(mark)),
                match mark.holds {
                    Some(true) => "darkgreen",
                    Some(false) => "red",
                    None => "gray",
                }
            ));
        }
        out.push_str("}\n");
        out
    }

    /// A Mermaid `stateDiagram-v2`.
    pub fn to_mermaid(&self) -> String {
        let mut out = String::from("stateDiagram-v2\n    direction TB\n");
        for state in &self.states {
            let mut notes = Vec::new();
            if state.unreachable {
                notes.push("unreachable".to_owned());
            }
            if self.trace.is_some() && state.visits > 0 {
                notes.push(visits(state.visits));
            }
            if !notes.is_empty() {
                out.push_str(&format!(
                    "    {}: {} ({})\n",
                    state.name,
                    state.name,
                    notes.join(", ")
                ));
            }
        }
        for state in self.states.iter().filter(|s| s.start) {
            out.push_str(&format!("    [*] --> {}\n", state.name));
        }
        for edge in &self.edges {
            let mut label = edge.label().unwrap_or_default();
            if self.trace.is_some() && edge.taken > 0 {
                label = join_label(&label, &format!("×{}", edge.taken));
            }
            out.push_str(&format!(
                "    {} --> {}{}\n",
                self.state_name(edge.from),
                self.state_name(edge.to),
                mermaid_label(&label)
            ));
        }
        for mark in &self.corrections {
            out.push_str(&format!(
                "    {} --> {}{}\n",
                self.state_name(mark.from),
                self.state_name(mark.expected),
                mermaid_label(&self.correction_label(mark))
            ));
        }
        for state in self.states.iter().filter(|s| s.is_final) {
            out.push_str(&format!("    {} --> [*]\n", state.name));
        }
        for state in self.states.iter().filter(|s| s.unreachable) {
            out.push_str(&format!("    class {} unreachable\n", state.name));
        }
        if self.states.iter().any(|s| s.unreachable) {
            out.push_str("    classDef unreachable stroke-dasharray: 5 5, color: gray\n");
        }
        out
    }

    /// `✗ t=5: expect KICK`.
    fn correction_label(&self, mark: &CorrectionMark) -> String {
        let sign = match mark.holds {
            Some(true) => "✓",
            Some(false) => "✗",
            None => "?",
        };
        format!(
            "{sign} t={}: expect {}",
            mark.t,
            self.state_name(mark.expected)
        )
    }

    /// SVG, top to bottom, in the theme's colours; each state's group
    /// carries `data-state="NAME"` and each edge's `data-from`/`data-to`,
    /// for an editor to make them clickable.
    pub fn to_svg(&self) -> String {
        svg::render(self)
    }
}

/// `1 visit`, `3 visits`.
fn visits(count: usize) -> String {
    if count == 1 {
        "1 visit".to_owned()
    } else {
        format!("{count} visits")
    }
}

fn join_label(label: &str, more: &str) -> String {
    if label.is_empty() {
        more.to_owned()
    } else {
        format!("{label} {more}")
    }
}

/// A Mermaid transition label: `: text`, without the characters Mermaid
/// reads as syntax.
fn mermaid_label(label: &str) -> String {
    if label.is_empty() {
        return String::new();
    }
    let cleaned: String = label
        .chars()
        .map(|c| match c {
            ':' | ';' | '\n' | '"' | '#' | '{' | '}' => ' ',
            c => c,
        })
        .collect();
    format!(" : {}", cleaned.trim())
}

/// `text` on one line.
fn flat(text: &str) -> String {
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// `text` on one line, at most [`LABEL_CHARS`] characters.
fn shorten(text: &str) -> String {
    let flat = flat(text);
    if flat.chars().count() <= LABEL_CHARS {
        return flat;
    }
    let cut: String = flat.chars().take(LABEL_CHARS - 1).collect();
    format!("{}…", cut.trim_end())
}

fn dot_id(name: &str) -> String {
    if !name.is_empty()
        && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        && !name.starts_with(|c: char| c.is_ascii_digit())
        && !matches!(
            name.to_ascii_lowercase().as_str(),
            "node" | "edge" | "graph" | "digraph" | "subgraph" | "strict"
        )
    {
        name.to_owned()
    } else {
        dot_string(name)
    }
}

fn dot_string(text: &str) -> String {
    let mut out = String::from("\"");
    for c in text.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\n' => out.push_str("\\n"),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// Which states a path of edges reaches from `start`.
fn reachable_from(start: StateId, count: usize, edges: &[Edge]) -> Vec<bool> {
    let mut seen = vec![false; count];
    let mut queue = VecDeque::new();
    if let Some(slot) = seen.get_mut(start.index()) {
        *slot = true;
        queue.push_back(start);
    }
    while let Some(state) = queue.pop_front() {
        for edge in edges.iter().filter(|e| e.from == state) {
            if let Some(slot) = seen.get_mut(edge.to.index())
                && !*slot
            {
                *slot = true;
                queue.push_back(edge.to);
            }
        }
    }
    seen
}

/// Walks `stmts` with `possible` the states that can be current here and
/// `conditions` the conditions (as written) that hold on the way. Returns
/// whether the block always returns.
fn walk(
    stmts: &[Stmt],
    possible: &BTreeSet<StateId>,
    source: &str,
    conditions: &mut Vec<Condition>,
    out: &mut Vec<Edge>,
) -> bool {
    walk_nested(stmts, possible, source, conditions, out).returns
}

/// How a block ends.
struct Ending {
    /// It always returns.
    returns: bool,
    /// The conditions under which it falls through (the negations of its
    /// branches that return).
    rest: Vec<Condition>,
    /// The states that can fall through.
    falling: BTreeSet<StateId>,
}

/// [`walk`], and how the block falls through.
fn walk_nested(
    stmts: &[Stmt],
    possible: &BTreeSet<StateId>,
    source: &str,
    conditions: &mut Vec<Condition>,
    out: &mut Vec<Edge>,
) -> Ending {
    let depth = conditions.len();
    let (returns, falling) = walk_block(stmts, possible, source, conditions, out);
    // The conditions the rest of this block ran under end with it.
    let rest = conditions.split_off(depth);
    Ending {
        returns,
        rest,
        falling,
    }
}

fn walk_block(
    stmts: &[Stmt],
    possible: &BTreeSet<StateId>,
    source: &str,
    conditions: &mut Vec<Condition>,
    out: &mut Vec<Edge>,
) -> (bool, BTreeSet<StateId>) {
    let mut possible = possible.clone();
    for stmt in stmts {
        match stmt {
            Stmt::Let { .. } => {}
            Stmt::If {
                condition,
                then,
                otherwise,
                ..
            } => {
                let guard = Guard::of(condition, &possible, source);
                let depth = conditions.len();
                conditions.extend(guard.then_condition.clone());
                let then_end = walk_nested(then, &guard.when_true, source, conditions, out);
                conditions.truncate(depth);
                conditions.extend(guard.else_condition.clone());
                let else_end = walk_nested(otherwise, &guard.when_false, source, conditions, out);
                conditions.truncate(depth);
                // What follows runs only where a branch fell through, under
                // the conditions it fell through with.
                possible = match (then_end.returns, else_end.returns) {
                    (true, true) => return (true, BTreeSet::new()),
                    (true, false) => {
                        conditions.extend(guard.else_condition);
                        conditions.extend(else_end.rest);
                        else_end.falling
                    }
                    (false, true) => {
                        conditions.extend(guard.then_condition);
                        conditions.extend(then_end.rest);
                        then_end.falling
                    }
                    (false, false) => then_end.falling.union(&else_end.falling).copied().collect(),
                };
            }
            Stmt::Return { value, span } => {
                if let ExprKind::State(to) = &value.kind {
                    let held: Vec<&str> = conditions
                        .iter()
                        .filter(|c| !c.negated)
                        .map(|c| c.text.as_str())
                        .collect();
                    let condition = match (held.is_empty(), conditions.is_empty()) {
                        (false, _) => Some(conjunction(&held)),
                        (true, false) => Some("otherwise".to_owned()),
                        (true, true) => None,
                    };
                    for from in &possible {
                        out.push(Edge {
                            from: *from,
                            to: *to,
                            condition: condition.clone(),
                            span: *span,
                            taken: 0,
                        });
                    }
                }
                return (true, BTreeSet::new());
            }
        }
    }
    (false, possible)
}

/// A condition on the way to a `return`, as written.
#[derive(Clone)]
struct Condition {
    text: String,
    /// A branch not taken (its text is left empty).
    negated: bool,
}

/// `conditions` joined by `&&`, each with `||` at its top in parentheses.
fn conjunction(conditions: &[&str]) -> String {
    if let [one] = conditions {
        return (*one).to_owned();
    }
    conditions
        .iter()
        .map(|c| {
            if has_top_level_or(c) {
                format!("({c})")
            } else {
                (*c).to_owned()
            }
        })
        .collect::<Vec<_>>()
        .join(" && ")
}

fn has_top_level_or(text: &str) -> bool {
    let mut depth = 0i32;
    let bytes = text.as_bytes();
    for (i, b) in bytes.iter().enumerate() {
        match b {
            b'(' => depth += 1,
            b')' => depth -= 1,
            b'|' if depth == 0 && bytes.get(i + 1) == Some(&b'|') => return true,
            _ => {}
        }
    }
    false
}

/// What an `if` condition says about the current state, and what it adds
/// to the conditions of each branch.
struct Guard {
    when_true: BTreeSet<StateId>,
    when_false: BTreeSet<StateId>,
    then_condition: Option<Condition>,
    else_condition: Option<Condition>,
}

impl Guard {
    fn of(condition: &Expr, possible: &BTreeSet<StateId>, source: &str) -> Guard {
        let text = |e: &Expr| {
            source
                .get(e.span.range())
                .unwrap_or("")
                .split_whitespace()
                .collect::<Vec<_>>()
                .join(" ")
        };
        if let Some(states) = state_set(condition, possible) {
            return Guard {
                when_true: possible.intersection(&states).copied().collect(),
                when_false: possible.difference(&states).copied().collect(),
                then_condition: None,
                else_condition: None,
            };
        }
        if let ExprKind::Binary(BinaryOp::And, left, right) = &condition.kind
            && let Some(states) = state_set(left, possible)
        {
            // `state == S && rest`: from S when `rest` holds. The else
            // branch is every state: S when `rest` fails, the others
            // whatever `rest` is; the picture leaves its condition out
            // rather than give the other states a condition that says
            // nothing about them.
            return Guard {
                when_true: possible.intersection(&states).copied().collect(),
                when_false: possible.clone(),
                then_condition: Some(Condition {
                    text: text(right),
                    negated: false,
                }),
                else_condition: None,
            };
        }
        Guard {
            when_true: possible.clone(),
            when_false: possible.clone(),
            then_condition: Some(Condition {
                text: text(condition),
                negated: false,
            }),
            // Only counted: a label never spells a branch not taken.
            else_condition: Some(Condition {
                text: String::new(),
                negated: true,
            }),
        }
    }
}

/// The states (of `possible`) for which `expr` holds, when it tests
/// nothing but the state: `state == S`, `state != S`, and `||`, `&&` and
/// `!` of such tests.
fn state_set(expr: &Expr, possible: &BTreeSet<StateId>) -> Option<BTreeSet<StateId>> {
    match &expr.kind {
        ExprKind::Binary(op @ (BinaryOp::Eq | BinaryOp::Ne), left, right) => {
            let state = match (&left.kind, &right.kind) {
                (ExprKind::CurrentState, ExprKind::State(s))
                | (ExprKind::State(s), ExprKind::CurrentState) => *s,
                _ => return None,
            };
            Some(
                possible
                    .iter()
                    .copied()
                    .filter(|s| (*s == state) == (*op == BinaryOp::Eq))
                    .collect(),
            )
        }
        ExprKind::Binary(BinaryOp::Or, left, right) => {
            let left = state_set(left, possible)?;
            Some(left.union(&state_set(right, possible)?).copied().collect())
        }
        ExprKind::Binary(BinaryOp::And, left, right) => {
            let left = state_set(left, possible)?;
            Some(
                left.intersection(&state_set(right, possible)?)
                    .copied()
                    .collect(),
            )
        }
        ExprKind::Unary(crate::syntax::ast::UnaryOp::Not, inner) => {
            let inner = state_set(inner, possible)?;
            Some(possible.difference(&inner).copied().collect())
        }
        _ => None,
    }
}

#[cfg(test)]
mod tests;
