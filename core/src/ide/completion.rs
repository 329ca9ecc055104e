//! Completion and signature help in a machine's text (SPEC §8).
//!
//! Both work where the text is half typed, which is exactly where the
//! syntax tree has errors: they read the tokens before the cursor (comments
//! skipped), not the tree. A scan from the start of the file keeps the
//! braces open at the cursor (outside the machine, its declarations, the
//! `transition` block and the blocks in it), the `let`s in scope, the
//! calls open around the cursor and the last few tokens; what may come next
//! follows from those. The analysis, possibly of broken text, supplies the
//! declared names with their types, values and docs.

use super::moment::{Moment, show_value};
use crate::builtins::Builtin;
use crate::check::Analysis;
use crate::machine::Machine;
use crate::number::format_number;
use crate::repairability::{Repairabilities, Repairability};
use crate::span::Span;
use crate::types::Type;

/// What completion may draw on.
#[derive(Clone, Copy, Debug)]
pub struct CompletionContext<'a> {
    pub source: &'a str,
    pub analysis: &'a Analysis,
    /// `None` when the machine has errors.
    pub repairability: Option<&'a Repairabilities>,
    /// The selected trace element, if any: inputs, vars and lets show
    /// their values there.
    pub moment: Option<&'a Moment>,
}

/// What an item names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ItemKind {
    Keyword,
    State,
    Input,
    Var,
    Param,
    Let,
    Builtin,
    Type,
    /// `.x` and `.y` of a `vec2`.
    Field,
}

/// One completion item.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CompletionItem {
    pub label: String,
    pub kind: ItemKind,
    /// One line: the declaration or signature.
    pub detail: Option<String>,
    /// Markdown: docs, value, repairability.
    pub documentation: Option<String>,
    /// A snippet (`$1` placeholders, `$0` the final cursor) to insert
    /// instead of the label, for clients that take snippets.
    pub snippet: Option<String>,
}

/// The items for a cursor, and the text they replace: the part of the
/// word before the cursor (empty where nothing is typed yet).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Completions {
    pub replace: Span,
    pub items: Vec<CompletionItem>,
}

/// The completions at byte `offset`.
pub fn complete(cx: &CompletionContext<'_>, offset: usize) -> Completions {
    let offset = floor_char_boundary(cx.source, offset);
    let before = &cx.source[..offset];
    let word_start = offset
        - before
            .chars()
            .rev()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .map(char::len_utf8)
            .sum::<usize>();
    let replace = Span::new(word_start, offset);
    let none = Completions {
        replace,
        items: Vec::new(),
    };
    let Some(scan) = Scan::of(&cx.source[..word_start]) else {
        // Inside a comment.
        return none;
    };
    let typed = &cx.source[word_start..offset];
    if typed.starts_with(|c: char| c.is_ascii_digit()) {
        return none;
    }
    let items = Builder {
        cx,
        machine: cx.analysis.machine.as_ref(),
        scan: &scan,
    }
    .items();
    Completions { replace, items }
}

/// Signature help: the builtin call around the cursor.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SignatureHelp {
    pub builtin: Builtin,
    /// `clamp(x: num, lo: num, hi: num) -> num`.
    pub label: String,
    /// Each parameter's byte range in `label`.
    pub params: Vec<(usize, usize)>,
    /// The argument the cursor is in; past the last parameter for an
    /// argument too many.
    pub active: usize,
    pub documentation: String,
}

/// The signature of the innermost builtin call open at `offset`, if any.
pub fn signature_help(source: &str, offset: usize) -> Option<SignatureHelp> {
    let offset = floor_char_boundary(source, offset);
    let scan = Scan::of(&source[..offset])?;
    let call = scan.calls.iter().rev().find_map(|call| {
        let name = call.callee.as_deref()?;
        Some((Builtin::from_name(name)?, call.commas))
    })?;
    let (builtin, active) = call;
    let mut label = format!("{}(", builtin.name());
    let mut params = Vec::new();
    for (i, (name, ty)) in builtin
        .param_names()
        .iter()
        .zip(builtin.params())
        .enumerate()
    {
        if i > 0 {
            label.push_str(", ");
        }
        let start = label.len();
        label.push_str(&format!("{name}: {}", ty.name()));
        params.push((start, label.len()));
    }
    label.push_str(&format!(") -> {}", builtin.returns().name()));
    Some(SignatureHelp {
        builtin,
        label,
        params,
        active,
        documentation: format!("{}\n\n{}", builtin.doc(), builtin.class_note()),
    })
}

fn floor_char_boundary(text: &str, offset: usize) -> usize {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    offset
}

/// A token before the cursor.
#[derive(Clone, Debug, PartialEq, Eq)]
enum Token<'a> {
    Word(&'a str),
    Number,
    /// An operator or a punctuation mark (`==`, `&&`, `(`, `;`, ...).
    Punct(&'static str),
}

impl Token<'_> {
    fn is(&self, punct: &str) -> bool {
        matches!(self, Token::Punct(p) if *p == punct)
    }

    fn is_word(&self, word: &str) -> bool {
        matches!(self, Token::Word(w) if *w == word)
    }
}

/// What a pair of braces open at the cursor holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Frame {
    /// `machine NAME { ... }`: declarations.
    Machine,
    /// `transition { ... }` and the blocks in it: statements.
    Statements,
    /// Braces anywhere else (broken text).
    Other,
}

/// A call whose `(` is open at the cursor.
#[derive(Clone, Debug)]
struct Call {
    /// The word before the `(`, if any (a parenthesized expression has none).
    callee: Option<String>,
    /// Commas at this call's depth so far.
    commas: usize,
}

/// A `let` in scope at the cursor.
#[derive(Clone, Debug)]
struct ScopedLet {
    name: String,
    /// The byte offset of its name.
    at: usize,
    /// The block it is scoped to.
    block: usize,
}

/// The text before the cursor, scanned once.
#[derive(Debug, Default)]
struct Scan<'a> {
    /// The tokens of the current statement, after the `;`, `{` or `}` that
    /// ends the one before (kept as the first), with their starts.
    tokens: Vec<(Token<'a>, usize)>,
    /// The braces open at the end, outermost first, with the ids of the
    /// blocks that `let`s are scoped to.
    frames: Vec<(Frame, usize)>,
    /// The `let`s whose statement ended in a block still open.
    lets: Vec<ScopedLet>,
    /// The calls and parentheses open at the end of the current statement,
    /// outermost first.
    calls: Vec<Call>,
}

const PUNCTS: &[&str] = &[
    "==", "!=", "<=", ">=", "&&", "||", "(", ")", "{", "}", "[", "]", ";", ",", ":", ".", "=", "<",
    ">", "+", "-", "*", "/", "!", "|", "&",
];

impl<'a> Scan<'a> {
    /// `None` when `text` ends inside a comment.
    fn of(text: &'a str) -> Option<Scan<'a>> {
        let mut scan = Scan::default();
        let bytes = text.as_bytes();
        let mut i = 0;
        let mut next_block = 0usize;
        // A `let` whose name is seen but whose `;` is not: (name, at,
        // block id).
        let mut pending_let: Option<(String, usize, usize)> = None;
        while i < bytes.len() {
            let c = bytes[i];
            if c.is_ascii_whitespace() {
                i += 1;
                continue;
            }
            if text[i..].starts_with("//") {
                match text[i..].find('\n') {
                    Some(end) => i += end + 1,
                    None => return None,
                }
                continue;
            }
            if text[i..].starts_with("/*") {
                match text[i + 2..].find("*/") {
                    Some(end) => i += 2 + end + 2,
                    None => return None,
                }
                continue;
            }
            let start = i;
            if c.is_ascii_alphabetic() || c == b'_' {
                while i < bytes.len() && (bytes[i].is_ascii_alphanumeric() || bytes[i] == b'_') {
                    i += 1;
                }
                let word = &text[start..i];
                if scan.last_is_word("let")
                    && let Some(&(Frame::Statements, block)) = scan.frames.last()
                {
                    pending_let = Some((word.to_owned(), start, block));
                }
                scan.tokens.push((Token::Word(word), start));
                continue;
            }
            let after_operand = matches!(
                scan.tokens.last(),
                Some((Token::Word(_) | Token::Number, _))
            ) || scan.last_is(")");
            if c.is_ascii_digit() || (c == b'.' && !after_operand && next_is_digit(bytes, i)) {
                i = number_end(bytes, i);
                scan.tokens.push((Token::Number, start));
                continue;
            }
            let Some(punct) = PUNCTS.iter().find(|p| text[i..].starts_with(**p)) else {
                // A character RSM does not have: skip it.
                i += text[i..].chars().next().map_or(1, char::len_utf8);
                continue;
            };
            i += punct.len();
            if matches!(*punct, "{" | "}" | ";") {
                // What came before cannot matter past here, except to say
                // what a `{` opens.
                if *punct == "{" {
                    let frame = scan.frame_opened();
                    next_block += 1;
                    scan.frames.push((frame, next_block));
                    scan.calls.clear();
                }
                scan.tokens.clear();
            }
            match *punct {
                "}" => {
                    if let Some((_, closed)) = scan.frames.pop() {
                        scan.lets.retain(|l| l.block != closed);
                    }
                    pending_let = None;
                    scan.calls.clear();
                }
                ";" => {
                    if let Some((name, at, block)) = pending_let.take() {
                        scan.lets.push(ScopedLet { name, at, block });
                    }
                    scan.calls.clear();
                }
                "(" => {
                    let callee = match scan.tokens.last() {
                        Some((Token::Word(w), _)) => Some((*w).to_owned()),
                        _ => None,
                    };
                    scan.calls.push(Call { callee, commas: 0 });
                }
                ")" => {
                    scan.calls.pop();
                }
                "," => {
                    if let Some(call) = scan.calls.last_mut() {
                        call.commas += 1;
                    }
                }
                _ => {}
            }
            scan.tokens.push((Token::Punct(punct), start));
        }
        Some(scan)
    }

    /// What the `{` about to be pushed opens, from the tokens before it.
    fn frame_opened(&self) -> Frame {
        let n = self.tokens.len();
        let word = |back: usize| -> Option<&str> {
            match self.tokens.get(n.checked_sub(back)?) {
                Some((Token::Word(w), _)) => Some(w),
                _ => None,
            }
        };
        match self.frames.last().map(|f| f.0) {
            None if word(2) == Some("machine") => Frame::Machine,
            Some(Frame::Machine) if word(1) == Some("transition") => Frame::Statements,
            Some(Frame::Statements) => Frame::Statements,
            _ => Frame::Other,
        }
    }

    fn last(&self) -> Option<&Token<'a>> {
        self.tokens.last().map(|(t, _)| t)
    }

    fn last_is(&self, punct: &str) -> bool {
        self.last().is_some_and(|t| t.is(punct))
    }

    fn last_is_word(&self, word: &str) -> bool {
        self.last().is_some_and(|t| t.is_word(word))
    }

    fn back(&self, n: usize) -> Option<&Token<'a>> {
        let len = self.tokens.len();
        self.tokens.get(len.checked_sub(n)?).map(|(t, _)| t)
    }

    /// The tokens of the statement or declaration the cursor is in, from
    /// just after the last `;`, `{` or `}`.
    fn statement(&self) -> &[(Token<'a>, usize)] {
        let start = self
            .tokens
            .iter()
            .rposition(|(t, _)| t.is(";") || t.is("{") || t.is("}"))
            .map_or(0, |i| i + 1);
        &self.tokens[start..]
    }

    fn frame(&self) -> Option<Frame> {
        self.frames.last().map(|f| f.0)
    }
}

fn next_is_digit(bytes: &[u8], i: usize) -> bool {
    bytes.get(i + 1).is_some_and(u8::is_ascii_digit)
}

/// The end of the number literal starting at `i` (`80`, `0.5`, `.5`,
/// `1e-3`, `2.5E+2`).
fn number_end(bytes: &[u8], mut i: usize) -> usize {
    while i < bytes.len() && (bytes[i].is_ascii_digit() || bytes[i] == b'.') {
        i += 1;
    }
    if i < bytes.len() && (bytes[i] == b'e' || bytes[i] == b'E') {
        let mut j = i + 1;
        if j < bytes.len() && (bytes[j] == b'+' || bytes[j] == b'-') {
            j += 1;
        }
        if j < bytes.len() && bytes[j].is_ascii_digit() {
            i = j;
            while i < bytes.len() && bytes[i].is_ascii_digit() {
                i += 1;
            }
        }
    }
    i
}

const DECLARATION_KEYWORDS: &[&str] = &[
    "states",
    "start",
    "final",
    "input",
    "var",
    "param",
    "transition",
];

struct Builder<'a> {
    cx: &'a CompletionContext<'a>,
    machine: Option<&'a Machine>,
    scan: &'a Scan<'a>,
}

impl Builder<'_> {
    fn items(&self) -> Vec<CompletionItem> {
        let scan = self.scan;
        let statement = scan.statement();
        let first = statement.first().map(|(t, _)| t);
        match scan.frame() {
            None => {
                if statement.is_empty() && self.cx.analysis.file.machines.is_empty() {
                    vec![keyword("machine", Some("machine ${1:Name} {\n\t$0\n}"))]
                } else {
                    Vec::new()
                }
            }
            Some(Frame::Other) => Vec::new(),
            Some(Frame::Machine) => self.declaration(statement, first),
            Some(Frame::Statements) => self.statement_items(statement),
        }
    }

    /// Inside `machine { }`, in the declaration `statement`.
    fn declaration(
        &self,
        statement: &[(Token<'_>, usize)],
        first: Option<&Token<'_>>,
    ) -> Vec<CompletionItem> {
        let scan = self.scan;
        let Some(first) = first else {
            return DECLARATION_KEYWORDS
                .iter()
                .filter(|k| **k != "transition" || !self.has_transition())
                .map(|k| keyword(k, declaration_snippet(k)))
                .collect();
        };
        match first {
            Token::Word(w) if *w == "start" || *w == "final" => {
                if scan.last_is_word(w) || scan.last_is(",") {
                    self.states()
                } else {
                    Vec::new()
                }
            }
            Token::Word(w) if *w == "input" || *w == "var" => {
                if scan.last_is(":") && statement.len() == 3 {
                    ["num", "bool", "vec2"]
                        .iter()
                        .map(|t| type_item(t))
                        .collect()
                } else {
                    Vec::new()
                }
            }
            Token::Word(w) if *w == "param" => {
                if scan.last_is(":") && statement.len() == 3 {
                    return vec![type_item("num")];
                }
                let in_value = statement.iter().any(|(t, _)| t.is("="));
                if !in_value {
                    return Vec::new();
                }
                let ended = matches!(scan.last(), Some(Token::Number))
                    || scan.last_is_word("pi")
                    || scan.last_is(")");
                let has_bounds = statement.iter().any(|(t, _)| t.is_word("in"));
                if ended && !has_bounds && scan.calls.is_empty() {
                    vec![keyword("in", Some("in [${1:lo}, ${2:hi}]"))]
                } else if !ended && !scan.last_is("]") {
                    vec![keyword("pi", None)]
                } else {
                    Vec::new()
                }
            }
            _ => Vec::new(),
        }
    }

    /// Whether the machine has its `transition` block, before or after the
    /// cursor.
    fn has_transition(&self) -> bool {
        self.cx.analysis.file.machines.iter().any(|m| {
            m.decls
                .iter()
                .any(|d| matches!(d.kind, crate::syntax::ast::DeclKind::Transition(_)))
        })
    }

    /// Inside `transition { }`, in `statement`.
    fn statement_items(&self, statement: &[(Token<'_>, usize)]) -> Vec<CompletionItem> {
        let scan = self.scan;
        let Some(last) = scan.last() else {
            return Vec::new();
        };
        if statement.is_empty() {
            let mut items = vec![
                keyword("let", Some("let ${1:name} = $0;")),
                keyword("if", Some("if ($1) {\n\t$0\n}")),
                keyword("return", Some("return $0;")),
            ];
            if last.is("}") {
                items.push(keyword("else", Some("else {\n\t$0\n}")));
            }
            return items;
        }
        match last {
            Token::Word(w) if *w == "return" => {
                let mut items = self.states();
                items.push(keyword("state", None));
                return items;
            }
            Token::Word(w) if *w == "else" => {
                return vec![keyword("if", Some("if ($1) {\n\t$0\n}"))];
            }
            Token::Punct(".") => return self.fields(),
            _ => {}
        }
        if (last.is("==") || last.is("!=")) && scan.back(2).is_some_and(|t| t.is_word("state")) {
            return self.states();
        }
        if self.at_operand() {
            return self.operands();
        }
        Vec::new()
    }

    /// Whether an operand may come next in `statement`.
    fn at_operand(&self) -> bool {
        let scan = self.scan;
        let Some(last) = scan.last() else {
            return false;
        };
        match last {
            Token::Punct(p) => !matches!(*p, ")" | "]" | "." | ";" | "{" | "}"),
            // After `let NAME` comes `=`, after `if` comes `(`; after a
            // name or a number an operator.
            Token::Word(_) | Token::Number => false,
        }
    }

    fn states(&self) -> Vec<CompletionItem> {
        let Some(machine) = self.machine else {
            return Vec::new();
        };
        machine
            .states
            .iter()
            .enumerate()
            .map(|(i, state)| {
                let mut marks = Vec::new();
                if machine.start.index() == i {
                    marks.push("start");
                }
                if machine.finals.iter().any(|f| f.index() == i) {
                    marks.push("final");
                }
                CompletionItem {
                    label: state.name.clone(),
                    kind: ItemKind::State,
                    detail: Some(if marks.is_empty() {
                        "state".to_owned()
                    } else {
                        format!("state ({})", marks.join(", "))
                    }),
                    documentation: None,
                    snippet: None,
                }
            })
            .collect()
    }

    /// `.x` and `.y`, unless the receiver is known not to be a `vec2`.
    fn fields(&self) -> Vec<CompletionItem> {
        if let Some(ty) = self.receiver_type()
            && ty != Type::Vec2
            && ty != Type::Error
        {
            return Vec::new();
        }
        ["x", "y"]
            .iter()
            .map(|axis| CompletionItem {
                label: (*axis).to_owned(),
                kind: ItemKind::Field,
                detail: Some("num".to_owned()),
                documentation: Some(format!("The {axis} component of the vector.")),
                snippet: None,
            })
            .collect()
    }

    /// The type of the expression before the `.`, where it is a name or a
    /// call.
    fn receiver_type(&self) -> Option<Type> {
        let scan = self.scan;
        let machine = self.machine?;
        match scan.back(2)? {
            Token::Word(name) => {
                if let Some(l) = scan.lets.iter().rev().find(|l| l.name == *name) {
                    return machine
                        .lets
                        .iter()
                        .find(|b| b.span.start == l.at)
                        .map(|b| b.ty);
                }
                machine
                    .inputs
                    .iter()
                    .chain(&machine.vars)
                    .find(|s| s.name == *name)
                    .map(|s| s.ty)
                    .or_else(|| {
                        machine
                            .params
                            .iter()
                            .any(|p| p.name == *name)
                            .then_some(Type::Num)
                    })
            }
            Token::Punct(")") => {
                // The word before the matching `(`.
                let mut depth = 0usize;
                let len = scan.tokens.len();
                for i in (0..len - 1).rev() {
                    match &scan.tokens[i].0 {
                        t if t.is(")") => depth += 1,
                        t if t.is("(") => {
                            if depth == 0 {
                                let callee = i.checked_sub(1).map(|j| &scan.tokens[j].0);
                                return match callee {
                                    Some(Token::Word(w)) => {
                                        Builtin::from_name(w).map(Builtin::returns)
                                    }
                                    _ => None,
                                };
                            }
                            depth -= 1;
                        }
                        _ => {}
                    }
                }
                None
            }
            _ => None,
        }
    }

    /// What may stand in an expression: the lets in scope (innermost
    /// first), inputs, vars, parameters, `state`, the constants and the
    /// builtins.
    fn operands(&self) -> Vec<CompletionItem> {
        let mut items = Vec::new();
        let moment = self.cx.moment;
        let at = |what: Option<String>| -> Option<String> {
            let moment = moment?;
            Some(format!(
                "At {} t={}: `{}`",
                moment.trace,
                moment.t,
                what.unwrap_or_else(|| "not evaluated".to_owned())
            ))
        };
        if let Some(machine) = self.machine {
            let mut seen = Vec::new();
            for l in self.scan.lets.iter().rev() {
                let name = l.name.as_str();
                if seen.contains(&name) {
                    continue;
                }
                seen.push(name);
                let binding = machine
                    .lets
                    .iter()
                    .enumerate()
                    .find(|(_, b)| b.span.start == l.at);
                let ty = binding.map_or("{unknown}", |(_, b)| b.ty.name());
                let value = binding.and_then(|(id, _)| {
                    let moment = moment?;
                    let explanation = moment.explanation.as_ref()?;
                    let value = explanation
                        .lets
                        .iter()
                        .find(|(l, _)| l.index() == id)
                        .map(|(_, v)| show_value(machine, *v));
                    at(value)
                });
                items.push(CompletionItem {
                    label: name.to_owned(),
                    kind: ItemKind::Let,
                    detail: Some(format!("let {name}: {ty}")),
                    documentation: value,
                    snippet: None,
                });
            }
            let env = moment.and_then(|m| m.env.as_ref().ok());
            let slots = [
                (
                    ItemKind::Input,
                    "input",
                    &machine.inputs,
                    env.map(|e| &e.inputs),
                ),
                (ItemKind::Var, "var", &machine.vars, env.map(|e| &e.vars)),
            ];
            for (kind, keyword, slots, values) in slots {
                for (i, slot) in slots.iter().enumerate() {
                    let value = values
                        .and_then(|v| v.get(i))
                        .map(|v| show_value(machine, *v));
                    items.push(CompletionItem {
                        label: slot.name.clone(),
                        kind,
                        detail: Some(format!("{keyword} {}: {}", slot.name, slot.ty)),
                        documentation: join_docs(
                            slot.docs.clone(),
                            value.and_then(|v| at(Some(v))),
                        ),
                        snippet: None,
                    });
                }
            }
            for (i, param) in machine.params.iter().enumerate() {
                let mut detail = format!("param {} = {}", param.name, format_number(param.value));
                if let Some(bounds) = &param.bounds {
                    detail += &format!(
                        " in [{}, {}]",
                        format_number(bounds.lo),
                        format_number(bounds.hi)
                    );
                }
                let repairability = self.cx.repairability.and_then(|r| {
                    let id = crate::machine::ParamId(u32::try_from(i).ok()?);
                    Some(match r.get(id) {
                        Repairability::Repairable => {
                            "Repairable: a repair may change it.".to_owned()
                        }
                        Repairability::Unrepairable(reason) => format!(
                            "Not repairable: `{}` is transcendental.",
                            reason.function.name()
                        ),
                    })
                });
                items.push(CompletionItem {
                    label: param.name.clone(),
                    kind: ItemKind::Param,
                    detail: Some(detail),
                    documentation: join_docs(param.docs.clone(), repairability),
                    snippet: None,
                });
            }
        }
        items.push(keyword("state", None));
        for constant in ["true", "false", "pi"] {
            items.push(keyword(constant, None));
        }
        for builtin in Builtin::ALL {
            let snippet = builtin
                .param_names()
                .iter()
                .enumerate()
                .map(|(i, name)| format!("${{{}:{name}}}", i + 1))
                .collect::<Vec<_>>()
                .join(", ");
            items.push(CompletionItem {
                label: builtin.name().to_owned(),
                kind: ItemKind::Builtin,
                detail: Some(builtin.labelled_signature()),
                documentation: Some(format!("{}\n\n{}", builtin.doc(), builtin.class_note())),
                snippet: Some(format!("{}({snippet})", builtin.name())),
            });
        }
        items
    }
}

fn join_docs(docs: Option<String>, more: Option<String>) -> Option<String> {
    match (docs, more) {
        (Some(d), Some(m)) => Some(format!("{d}\n\n{m}")),
        (d, m) => d.or(m),
    }
}

fn keyword(word: &str, snippet: Option<&str>) -> CompletionItem {
    CompletionItem {
        label: word.to_owned(),
        kind: ItemKind::Keyword,
        detail: None,
        documentation: None,
        snippet: snippet.map(str::to_owned),
    }
}

fn type_item(name: &str) -> CompletionItem {
    CompletionItem {
        label: name.to_owned(),
        kind: ItemKind::Type,
        detail: None,
        documentation: None,
        snippet: None,
    }
}

fn declaration_snippet(keyword: &str) -> Option<&'static str> {
    Some(match keyword {
        "states" => "states ${1:A, B};",
        "start" => "start ${1:A};",
        "final" => "final ${1:A};",
        "input" => "input ${1:name}: ${2|num,bool,vec2|};",
        "var" => "var ${1:name}: ${2|num,bool,vec2|};",
        "param" => "param ${1:name} = ${2:0};",
        "transition" => "transition {\n\t$0\n}",
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::analyze;
    use crate::repairability;
    use expect_test::{Expect, expect};

    const FIG3: &str = include_str!("../../../samples/fig3/attacker.rsm");

    /// FIG3 with `insert` put after the first `after` (and `$0` in it the
    /// cursor), and the completions there, one line each.
    fn at(after: &str, insert: &str) -> String {
        let at = FIG3.find(after).expect("in fig3") + after.len();
        let cursor = insert.find("$0").expect("a cursor");
        let text = format!("{}{}{}", &FIG3[..at], insert.replace("$0", ""), &FIG3[at..]);
        show(&text, at + cursor)
    }

    fn show(text: &str, offset: usize) -> String {
        let analysis = analyze(text);
        let rep = analysis.runnable().map(repairability::analyze);
        let cx = CompletionContext {
            source: text,
            analysis: &analysis,
            repairability: rep.as_ref(),
            moment: None,
        };
        let completions = complete(&cx, offset);
        let mut out = format!("replace {:?}\n", &text[completions.replace.range()]);
        for item in completions.items {
            out.push_str(&format!(
                "{:?} {}{}{}\n",
                item.kind,
                item.label,
                item.detail.map(|d| format!(" — {d}")).unwrap_or_default(),
                item.snippet.map(|s| format!(" «{s}»")).unwrap_or_default(),
            ));
        }
        out
    }

    fn check(actual: String, expected: Expect) {
        expected.assert_eq(&actual);
    }

    #[test]
    fn after_return_the_states_and_state() {
        check(
            at("    if (state == START) {\n      return ", "G$0"),
            expect![[r#"
                replace "G"
                State START — state (start)
                State GOTO — state
                State KICK — state
                State END — state (final)
                Keyword state
            "#]],
        );
    }

    #[test]
    fn after_state_equals_the_states() {
        check(
            at("} else if (state == KICK && ", "state != $0"),
            expect![[r#"
                replace ""
                State START — state (start)
                State GOTO — state
                State KICK — state
                State END — state (final)
            "#]],
        );
    }

    #[test]
    fn in_a_condition_the_lets_in_scope_innermost_first_then_the_names() {
        let shown = at("      if (aimErr < aimMargin && ", "rel$0 && ");
        let lines: Vec<&str> = shown.lines().take(12).collect();
        expect![[r#"
            replace "rel"
            Let maxYLoc — let maxYLoc: num
            Let relLocY — let relLocY: num
            Let robotYAxis — let robotYAxis: vec2
            Let aimErr — let aimErr: num
            Let relLoc — let relLoc: vec2
            Input ballLoc — input ballLoc: vec2
            Input robotLoc — input robotLoc: vec2
            Input robotAng — input robotAng: num
            Input targetAng — input targetAng: num
            Input time — input time: num
            Var lastKick — var lastKick: num"#]]
        .assert_eq(&lines.join("\n"));
        assert!(
            shown.contains("Param maxDist — param maxDist = 80 in [0, 500]\n"),
            "{shown}"
        );
        assert!(
            shown.contains("Builtin clamp — clamp(x: num, lo: num, hi: num) -> num «clamp(${1:x}, ${2:lo}, ${3:hi})»\n"),
            "{shown}"
        );
        assert!(
            shown.contains("Keyword state\n") && shown.contains("Keyword pi\n"),
            "{shown}"
        );
    }

    #[test]
    fn a_half_typed_let_sees_the_lets_before_it_and_not_itself_or_other_blocks() {
        // The line is unfinished: no `;`, so the tree has an error here.
        let shown = at(
            "      let relLoc = ballLoc - robotLoc;\n",
            "      let d = norm(re$0\n",
        );
        assert!(
            shown.starts_with("replace \"re\"\nLet relLoc — let relLoc: vec2\nInput ballLoc"),
            "{shown}"
        );
        assert!(!shown.contains("Let d "), "{shown}");
        assert!(!shown.contains("Let aimErr"), "{shown}");
        // A let of a closed block is out of scope after it.
        let after_block = at("      return END;\n    }\n", "    let z = $0;\n");
        assert!(!after_block.contains("Let "), "{after_block}");
    }

    #[test]
    fn fields_after_a_vec2_and_nothing_after_a_num() {
        check(
            at(
                "      let relLoc = ballLoc - robotLoc;\n",
                "      let a = relLoc.$0\n",
            ),
            expect![[r#"
                replace ""
                Field x — num
                Field y — num
            "#]],
        );
        check(
            at(
                "      let relLoc = ballLoc - robotLoc;\n",
                "      let a = vec2(1, 2).y$0\n",
            ),
            expect![[r#"
                replace "y"
                Field x — num
                Field y — num
            "#]],
        );
        check(
            at(
                "      let relLoc = ballLoc - robotLoc;\n",
                "      let a = robotAng.$0\n",
            ),
            expect![[r#"
                replace ""
            "#]],
        );
    }

    #[test]
    fn statement_keywords_at_the_start_of_a_statement() {
        check(
            at("      return END;\n    }\n", "    $0\n"),
            expect![[r#"
                replace ""
                Keyword let «let ${1:name} = $0;»
                Keyword if «if ($1) {
                	$0
                }»
                Keyword return «return $0;»
                Keyword else «else {
                	$0
                }»
            "#]],
        );
    }

    #[test]
    fn declarations_in_the_machine_body() {
        check(
            at("  var timeInKick: num;\n", "  i$0\n"),
            expect![[r#"
                replace "i"
                Keyword states «states ${1:A, B};»
                Keyword start «start ${1:A};»
                Keyword final «final ${1:A};»
                Keyword input «input ${1:name}: ${2|num,bool,vec2|};»
                Keyword var «var ${1:name}: ${2|num,bool,vec2|};»
                Keyword param «param ${1:name} = ${2:0};»
            "#]],
        );
        check(
            at("  var timeInKick: num;\n", "  input speed: $0\n"),
            expect![[r#"
                replace ""
                Type num
                Type bool
                Type vec2
            "#]],
        );
        check(
            at("  var timeInKick: num;\n", "  final KICK, $0\n"),
            expect![[r#"
                replace ""
                State START — state (start)
                State GOTO — state
                State KICK — state (final)
                State END — state (final)
            "#]],
        );
        check(
            at("  var timeInKick: num;\n", "  param slack = 2 $0\n"),
            expect![[r#"
                replace ""
                Keyword in «in [${1:lo}, ${2:hi}]»
            "#]],
        );
    }

    #[test]
    fn nothing_in_comments_numbers_or_new_names() {
        for (after, insert) in [
            ("  transition {\n", "    // let x = $0\n"),
            ("  transition {\n", "    /* $0 */\n"),
            ("  transition {\n", "    let x = 1$0\n"),
            ("  transition {\n", "    let x$0\n"),
            ("  var timeInKick: num;\n", "  param sl$0\n"),
        ] {
            let shown = at(after, insert);
            assert_eq!(shown.lines().count(), 1, "{insert}: {shown}");
        }
    }

    #[test]
    fn the_ends_of_the_file() {
        // Before and after the machine: nothing (one machine per file).
        assert_eq!(show(FIG3, 0).lines().count(), 1);
        assert_eq!(show(FIG3, FIG3.len()).lines().count(), 1);
        // An empty file: the machine.
        check(
            show("", 0),
            expect![[r#"
                replace ""
                Keyword machine «machine ${1:Name} {
                	$0
                }»
            "#]],
        );
        // A file cut off inside the transition.
        let cut = &FIG3[..FIG3.find("let relLoc").expect("there")];
        let shown = show(cut, cut.len());
        assert!(shown.contains("Keyword let "), "{shown}");
    }

    #[test]
    fn values_at_the_moment_in_the_docs() {
        let analysis = analyze(FIG3);
        let machine = analysis.runnable().expect("valid");
        let rep = repairability::analyze(machine);
        let text = include_str!("../../../samples/fig3/traces/run1.jsonl");
        let trace = crate::trace::parse_jsonl(std::path::Path::new("run1.jsonl"), text)
            .expect("the sample parses");
        let moment = Moment::new(machine, &rep, "run1", trace.get(5).expect("t=5"), None);
        let offset = FIG3.find("norm(relLoc)").expect("there");
        let cx = CompletionContext {
            source: FIG3,
            analysis: &analysis,
            repairability: Some(&rep),
            moment: Some(&moment),
        };
        let items = complete(&cx, offset).items;
        let doc = |label: &str| {
            items
                .iter()
                .find(|i| i.label == label)
                .and_then(|i| i.documentation.clone())
                .unwrap_or_default()
        };
        assert_eq!(doc("relLoc"), "At run1 t=5: `(30, 40)`");
        assert_eq!(doc("ballLoc"), "At run1 t=5: `(30, 40)`");
        assert!(
            doc("maxDist").ends_with("Repairable: a repair may change it."),
            "{}",
            doc("maxDist")
        );
        assert!(
            doc("viewAng").ends_with("Not repairable: `sin` is transcendental."),
            "{}",
            doc("viewAng")
        );
        assert!(
            doc("aimMargin").starts_with("Largest aim error"),
            "{}",
            doc("aimMargin")
        );
    }

    #[test]
    fn signature_help_in_builtin_calls() {
        let text = "machine M { states A; transition { let a = clamp(1, max(2, (3 + 4)), ";
        let help = signature_help(text, text.len()).expect("in clamp");
        assert_eq!(help.label, "clamp(x: num, lo: num, hi: num) -> num");
        assert_eq!(help.active, 2);
        assert_eq!(&help.label[help.params[2].0..help.params[2].1], "hi: num");
        let inner = "machine M { states A; transition { let a = clamp(1, max(2, (3";
        let help = signature_help(inner, inner.len()).expect("in max");
        assert_eq!((help.builtin, help.active), (Builtin::Max, 1));
        assert!(
            help.documentation.starts_with("The larger of"),
            "{}",
            help.documentation
        );
        let closed = "machine M { states A; transition { let a = abs(1); ";
        assert_eq!(signature_help(closed, closed.len()), None);
        let not_builtin = "machine M { states A; transition { let a = (1, ";
        assert_eq!(signature_help(not_builtin, not_builtin.len()), None);
    }
}
