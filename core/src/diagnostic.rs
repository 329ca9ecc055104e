//! Diagnostics: what is wrong, where, and what was expected.
//!
//! Core produces [`Diagnostic`]s and renders nothing: the CLI turns them into
//! compiler-style text or JSON, the language server into LSP diagnostics.
//! Every [`Code`] is a stable kebab-case string; `docs/diagnostics.md` documents
//! each once.

use std::fmt;

use crate::span::{Span, TextEdit};

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Severity {
    Error,
    Warning,
    Info,
}

impl Severity {
    pub fn as_str(self) -> &'static str {
        match self {
            Severity::Error => "error",
            Severity::Warning => "warning",
            Severity::Info => "info",
        }
    }
}

macro_rules! codes {
    ($($(#[doc = $doc:literal])* $variant:ident = $name:literal,)*) => {
        /// The stable identity of a kind of diagnostic.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
        pub enum Code {
            $($(#[doc = $doc])* $variant,)*
        }

        impl Code {
            /// Every code, in documentation order.
            pub const ALL: &'static [Code] = &[$(Code::$variant,)*];

            /// The code as it appears in output: stable, kebab-case.
            pub fn as_str(self) -> &'static str {
                match self {
                    $(Code::$variant => $name,)*
                }
            }

            /// One sentence on what the code means (its doc comment), for
            /// rule descriptions such as SARIF's.
            pub fn summary(self) -> &'static str {
                match self {
                    $(Code::$variant => concat!($($doc),*).trim(),)*
                }
            }
        }
    };
}

codes! {
    /// The text does not follow the grammar: an unexpected or missing token.
    SyntaxError = "syntax-error",
    /// The file holds no `machine` declaration.
    MissingMachine = "missing-machine",
    /// The file holds more than one `machine` declaration.
    DuplicateMachine = "duplicate-machine",
    /// The machine declares no states.
    MissingStates = "missing-states",
    /// The machine has no `transition` block.
    MissingTransition = "missing-transition",
    /// The machine has more than one `transition` block.
    DuplicateTransition = "duplicate-transition",
    /// More than one `start` declaration.
    DuplicateStart = "duplicate-start",
    /// Two declarations share a name (names are unique across kinds).
    DuplicateDeclaration = "duplicate-declaration",
    /// A keyword used as a name (`states start;`).
    KeywordAsName = "keyword-as-name",
    /// A `let` reuses the name of a declaration or of a `let` in scope.
    ShadowedName = "shadowed-name",
    /// A name that no declaration or `let` in scope defines.
    UnknownName = "unknown-name",
    /// `start` or `final` names something that is not a declared state.
    UnknownState = "unknown-state",
    /// A call to a function that is not a built-in.
    UnknownFunction = "unknown-function",
    /// A field other than `.x` or `.y`, or a field of something not a `vec2`.
    UnknownField = "unknown-field",
    /// A built-in called with the wrong number of arguments.
    WrongArgumentCount = "wrong-argument-count",
    /// An expression of one type where another is required.
    TypeMismatch = "type-mismatch",
    /// `return` of something that is not a state.
    ReturnNotState = "return-not-state",
    /// `a < b < c`: comparisons do not chain.
    ChainedComparison = "chained-comparison",
    /// A parameter initializer or bound that is not a constant expression.
    NotConstant = "not-constant",
    /// A constant expression that has no finite value (e.g. division by zero).
    InvalidConstant = "invalid-constant",
    /// Parameter bounds with `lo > hi`.
    InvalidBounds = "invalid-bounds",
    /// A parameter whose value lies outside its bounds.
    ParamOutOfBounds = "param-out-of-bounds",
    /// An input, var, parameter or `let` that nothing reads.
    UnusedDeclaration = "unused-declaration",
    /// A state that is neither the start state nor returned anywhere.
    UnreachableState = "unreachable-state",
    /// Statements after a `return` in the same block.
    UnreachableCode = "unreachable-code",
    /// A parameter that reaches a transcendental function: repairs keep it.
    UnrepairableParameter = "unrepairable-parameter",
    /// Repairable parameters multiplied together (or a division by one).
    NonlinearRepair = "nonlinear-repair",
    /// A project file (`srtr.toml`) that cannot be read, parsed or resolved:
    /// a bad key or value, a missing trace, a correction naming an unknown
    /// trace, timestep or state, or a parameters file of `[deploy]` that is
    /// not what it should be.
    InvalidProject = "invalid-project",
    /// A recorded correction that the current parameters violate.
    ViolatedCorrection = "violated-correction",
    /// Corrections that could not be evaluated because the project's
    /// machine has errors.
    UncheckedCorrections = "unchecked-corrections",
    /// A deployed parameter (`[deploy]` of `srtr.toml`) whose value in the
    /// ROS 2 parameters file differs from the machine's constant.
    ParamDrift = "param-drift",
    /// A deployed parameter whose value comes only from a wildcard section
    /// (`/**`) of the ROS 2 parameters file: rewriting it changes every node.
    ParamWildcard = "param-wildcard",
    /// A deployed parameter written as a quoted or `!!str` number, which
    /// ROS loads as a string: it is not bound and never rewritten.
    ParamQuoted = "param-quoted",
    /// A file of `[codegen]` in `srtr.toml` whose content is not what
    /// `srtr codegen` writes now for the machine (or that is missing).
    CodegenStale = "codegen-stale",
    /// Nesting deeper than srtr analyses: blocks, `else if`s and operands,
    /// or `let`s built on `let`s once substituted.
    TooDeep = "too-deep",
    /// A machine too large to analyse as it is edited (the language server's
    /// cap, [`crate::ide::LIVE_ANALYSIS_CAP`]).
    TooLarge = "too-large",
    /// A character in a comment that reorders how the text after it is
    /// shown (bidirectional embeddings, overrides, isolates).
    TextDirectionControl = "text-direction-control",
    /// Lines ended by a carriage return alone.
    LineEndings = "line-endings",
}

impl fmt::Display for Code {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A secondary location with a message of its own.
#[derive(Clone, Debug, PartialEq)]
pub struct Label {
    pub span: Span,
    pub message: String,
}

/// A mechanical fix a tool may offer (editors show it as a quick fix).
#[derive(Clone, Debug, PartialEq)]
pub struct Fix {
    pub message: String,
    pub edits: Vec<TextEdit>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Diagnostic {
    pub code: Code,
    pub severity: Severity,
    /// What is wrong and what was expected; lower case, no trailing period.
    pub message: String,
    /// Where it is wrong.
    pub span: Span,
    /// What the primary location's underline says, if anything.
    pub span_label: Option<String>,
    pub labels: Vec<Label>,
    pub notes: Vec<String>,
    pub fix: Option<Fix>,
}

impl Diagnostic {
    pub fn new(
        code: Code,
        severity: Severity,
        span: Span,
        message: impl Into<String>,
    ) -> Diagnostic {
        Diagnostic {
            code,
            severity,
            message: message.into(),
            span,
            span_label: None,
            labels: Vec::new(),
            notes: Vec::new(),
            fix: None,
        }
    }

    pub fn error(code: Code, span: Span, message: impl Into<String>) -> Diagnostic {
        Diagnostic::new(code, Severity::Error, span, message)
    }

    pub fn warning(code: Code, span: Span, message: impl Into<String>) -> Diagnostic {
        Diagnostic::new(code, Severity::Warning, span, message)
    }

    pub fn with_span_label(mut self, message: impl Into<String>) -> Diagnostic {
        self.span_label = Some(message.into());
        self
    }

    pub fn with_label(mut self, span: Span, message: impl Into<String>) -> Diagnostic {
        self.labels.push(Label {
            span,
            message: message.into(),
        });
        self
    }

    pub fn with_note(mut self, note: impl Into<String>) -> Diagnostic {
        self.notes.push(note.into());
        self
    }

    pub fn with_fix(mut self, message: impl Into<String>, edits: Vec<TextEdit>) -> Diagnostic {
        self.fix = Some(Fix {
            message: message.into(),
            edits,
        });
        self
    }

    pub fn is_error(&self) -> bool {
        self.severity == Severity::Error
    }
}
