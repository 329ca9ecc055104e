//! ROS 2 message definitions: the `.msg` and IDL text that recordings store
//! beside their messages, read into [`Definitions`] and resolved into a
//! [`MessageType`] tree that the CDR decoder walks.
//!
//! Schemas come in the two encodings rosbag2 writes: `ros2msg` (the top
//! type's `.msg` text, then each dependency after a line of `=` and a
//! `MSG: pkg/Type` line) and `ros2idl` (the same with `IDL: pkg/msg/Type`
//! and OMG IDL as rosidl generates it). Type names are normalised to
//! `pkg/msg/Type`. A type that a schema leaves out can be looked up in `.msg`
//! files under install roots ([`Definitions::load_from_roots`]), which is the
//! only I/O here.
//!
//! Definition text is untrusted: every failure is a [`DefinitionError`]
//! naming the type and the line, nothing here panics, and resolving is
//! bounded in depth. Constants and default values are read past, not kept:
//! nothing downstream needs them.

use std::collections::{BTreeMap, BTreeSet, HashMap, HashSet};
use std::fmt;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The deepest nesting of message types that [`Definitions::resolve`]
/// accepts. Real types nest a handful of levels; the cap bounds the work
/// (and the decoder's recursion) for hostile definitions.
pub(super) const MAX_DEPTH: usize = 64;

/// The most fields one message type may expand to, nested messages counted
/// in full wherever they recur (an array or sequence of messages counts its
/// element type once). Resolved types share what recurs, but the field
/// paths that `trace map` and the decoder's plan enumerate do not: without
/// a cap, 24 types of two fields of the next type make 2^24 of them from a
/// 3 KB definition. Real types have at most a few thousand.
pub const MAX_FIELDS: usize = 200_000;

/// The largest `.msg` file [`Definitions::load_from_roots`] reads.
const MAX_MSG_FILE: u64 = 1 << 20;

/// Message definitions by full name (`pkg/msg/Type`), as read from schemas
/// and `.msg` files, with references between them not yet resolved.
#[derive(Clone, Debug, Default)]
pub struct Definitions {
    types: BTreeMap<String, Parsed>,
    /// Types whose `.msg` file [`Definitions::load_from_roots`] found but
    /// could not read or parse: [`Definitions::resolve`] reports this error
    /// instead of "not defined".
    unreadable: BTreeMap<String, DefinitionError>,
    /// Types asked for by name ([`Definitions::want`]) that no definition
    /// need refer to: a topic's own type when the recording has none.
    wanted: BTreeSet<String>,
}

/// A message type with every nested type resolved.
#[derive(Clone, Debug, PartialEq)]
pub struct MessageType {
    /// The full name, `pkg/msg/Type`.
    pub name: String,
    /// In the order they are serialised. Empty for a type with no fields
    /// (which CDR still encodes as one byte).
    pub fields: Vec<Field>,
}

/// One field of a [`MessageType`].
#[derive(Clone, Debug, PartialEq)]
pub struct Field {
    pub name: String,
    /// The element type when `arity` is not [`Arity::Single`].
    pub ty: FieldType,
    pub arity: Arity,
}

/// The type of a field, or of its elements.
#[derive(Clone, Debug, PartialEq)]
pub enum FieldType {
    Bool,
    Byte,
    Char,
    Int8,
    Int16,
    Int32,
    Int64,
    UInt8,
    UInt16,
    UInt32,
    UInt64,
    Float32,
    Float64,
    String { bound: Option<usize> },
    WString { bound: Option<usize> },
    Message(Arc<MessageType>),
}

/// Whether a field holds one value, a fixed number, or a counted sequence.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Arity {
    Single,
    /// `T[N]`: exactly N elements, no count on the wire.
    Array(usize),
    /// `T[]` or `T[<=N]`: a count on the wire, then the elements.
    Sequence {
        bound: Option<usize>,
    },
}

/// A definition that cannot be read or resolved: the type whose definition
/// is at fault, the 1-based line in that type's definition text when the
/// problem has one, and what is wrong.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DefinitionError {
    pub type_name: String,
    pub line: Option<usize>,
    pub message: String,
}

impl fmt::Display for DefinitionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(line) => write!(
                f,
                "line {line} of the definition of {}: {}",
                self.type_name, self.message
            ),
            None => write!(f, "the definition of {}: {}", self.type_name, self.message),
        }
    }
}

impl std::error::Error for DefinitionError {}

impl FieldType {
    /// The name a `.msg` file uses for the type, for messages.
    pub(super) fn describe(&self) -> String {
        match self {
            FieldType::Bool => "bool".to_owned(),
            FieldType::Byte => "byte".to_owned(),
            FieldType::Char => "char".to_owned(),
            FieldType::Int8 => "int8".to_owned(),
            FieldType::Int16 => "int16".to_owned(),
            FieldType::Int32 => "int32".to_owned(),
            FieldType::Int64 => "int64".to_owned(),
            FieldType::UInt8 => "uint8".to_owned(),
            FieldType::UInt16 => "uint16".to_owned(),
            FieldType::UInt32 => "uint32".to_owned(),
            FieldType::UInt64 => "uint64".to_owned(),
            FieldType::Float32 => "float32".to_owned(),
            FieldType::Float64 => "float64".to_owned(),
            FieldType::String { bound: None } => "string".to_owned(),
            FieldType::String { bound: Some(n) } => format!("string<={n}"),
            FieldType::WString { bound: None } => "wstring".to_owned(),
            FieldType::WString { bound: Some(n) } => format!("wstring<={n}"),
            FieldType::Message(message) => message.name.clone(),
        }
    }
}

impl Field {
    /// The field's type as a `.msg` file writes it (`float64[36]`).
    pub(super) fn describe_type(&self) -> String {
        let element = self.ty.describe();
        match self.arity {
            Arity::Single => element,
            Arity::Array(n) => format!("{element}[{n}]"),
            Arity::Sequence { bound: None } => format!("{element}[]"),
            Arity::Sequence { bound: Some(n) } => format!("{element}[<={n}]"),
        }
    }
}

/// A definition as written: fields refer to other types by name.
#[derive(Clone, Debug)]
struct Parsed {
    fields: Vec<ParsedField>,
}

#[derive(Clone, Debug)]
struct ParsedField {
    name: String,
    ty: ParsedType,
    arity: Arity,
}

#[derive(Clone, Debug, PartialEq)]
enum ParsedType {
    /// Never [`FieldType::Message`].
    Builtin(FieldType),
    /// A full name, `pkg/msg/Type`.
    Named(String),
}

impl Parsed {
    /// Whether two definitions of one type agree on what is serialised
    /// (names, types and arities; lines, comments and defaults aside).
    fn same_layout(&self, other: &Parsed) -> bool {
        self.fields.len() == other.fields.len()
            && self
                .fields
                .iter()
                .zip(&other.fields)
                .all(|(a, b)| a.name == b.name && a.ty == b.ty && a.arity == b.arity)
    }
}

impl Definitions {
    pub fn new() -> Definitions {
        Definitions::default()
    }

    /// Adds the types of one schema as a recording stores it: `encoding`
    /// `ros2msg` or `ros2idl`, `text` the top type's definition followed by
    /// its dependencies. Either every type of the schema is added or, on an
    /// error, none. A type that is already defined must be defined the same
    /// way again.
    pub fn add_schema(
        &mut self,
        type_name: &str,
        encoding: &str,
        text: &str,
    ) -> Result<(), DefinitionError> {
        let top = normalize_top(type_name)?;
        let mut parsed = BTreeMap::new();
        match encoding {
            "ros2msg" => {
                for section in split_sections(&top, text, "MSG:")? {
                    let definition = parse_msg(&section.name, section.text)?;
                    insert_new(&mut parsed, section.name, definition)?;
                }
            }
            "ros2idl" => {
                for section in split_sections(&top, text, "IDL:")? {
                    for (name, definition) in parse_idl(&section.name, section.text)? {
                        insert_new(&mut parsed, name, definition)?;
                    }
                }
            }
            other => {
                return Err(DefinitionError {
                    type_name: top,
                    line: None,
                    message: format!(
                        "schema encoding `{other}` is not supported; expected `ros2msg` or `ros2idl`"
                    ),
                });
            }
        }
        self.merge(parsed)
    }

    /// Adds one `.msg` file's text as the definition of `type_name`.
    pub fn add_msg(&mut self, type_name: &str, text: &str) -> Result<(), DefinitionError> {
        let name = normalize_top(type_name)?;
        let definition = parse_msg(&name, text)?;
        self.merge(BTreeMap::from([(name, definition)]))
    }

    fn merge(&mut self, parsed: BTreeMap<String, Parsed>) -> Result<(), DefinitionError> {
        for (name, definition) in &parsed {
            if let Some(known) = self.types.get(name)
                && !known.same_layout(definition)
            {
                return Err(DefinitionError {
                    type_name: name.clone(),
                    line: None,
                    message: "defined twice, differently (two schemas disagree on its fields)"
                        .to_owned(),
                });
            }
        }
        for (name, definition) in parsed {
            self.unreadable.remove(&name);
            self.types.entry(name).or_insert(definition);
        }
        Ok(())
    }

    /// Marks `type_name` as needed, so that [`Definitions::missing`] lists
    /// it until it is defined and [`Definitions::load_from_roots`] looks for
    /// it: for a topic whose recording carries no definition.
    pub fn want(&mut self, type_name: &str) -> Result<(), DefinitionError> {
        let name = normalize_top(type_name)?;
        self.wanted.insert(name);
        Ok(())
    }

    /// The types that some definition refers to (or that were
    /// [wanted](Definitions::want)) but none defines, sorted.
    /// `builtin_interfaces/msg/Time` and `Duration` are never missing: they
    /// are built in when no schema defines them.
    pub fn missing(&self) -> Vec<String> {
        let mut missing: BTreeSet<String> = self
            .wanted
            .iter()
            .filter(|name| !self.types.contains_key(*name) && builtin(name).is_none())
            .cloned()
            .collect();
        for definition in self.types.values() {
            for field in &definition.fields {
                if let ParsedType::Named(name) = &field.ty
                    && !self.types.contains_key(name)
                    && builtin(name).is_none()
                {
                    missing.insert(name.clone());
                }
            }
        }
        missing.into_iter().collect()
    }

    /// Looks for each missing type `pkg/msg/T` as `ROOT/share/pkg/msg/T.msg`
    /// and then `ROOT/pkg/msg/T.msg` in each root in turn (install prefixes,
    /// or a project's message folders), adding the first found, until no
    /// new type turns up. Returns every path looked at, for the error that
    /// a type was found nowhere. A file that is found but cannot be read or
    /// parsed is remembered, and [`Definitions::resolve`] reports it.
    pub fn load_from_roots(&mut self, roots: &[PathBuf]) -> Vec<PathBuf> {
        let mut looked = Vec::new();
        let mut tried = BTreeSet::new();
        loop {
            let wanted: Vec<String> = self
                .missing()
                .into_iter()
                .filter(|name| !tried.contains(name))
                .collect();
            if wanted.is_empty() {
                return looked;
            }
            for name in wanted {
                tried.insert(name.clone());
                // Normalised names have exactly three parts, each an identifier.
                let parts: Vec<&str> = name.split('/').collect();
                let [package, kind, type_name] = parts[..] else {
                    continue;
                };
                let file_name = format!("{type_name}.msg");
                let candidates = roots.iter().flat_map(|root| {
                    [
                        root.join("share").join(package).join(kind).join(&file_name),
                        root.join(package).join(kind).join(&file_name),
                    ]
                });
                for candidate in candidates {
                    looked.push(candidate.clone());
                    match read_msg_file(&candidate) {
                        Ok(None) => continue,
                        Ok(Some(text)) => {
                            if let Err(mut error) = self.add_msg(&name, &text) {
                                error.message =
                                    format!("{} (in {})", error.message, candidate.display());
                                self.unreadable.insert(name.clone(), error);
                            }
                        }
                        Err(message) => {
                            self.unreadable.insert(
                                name.clone(),
                                DefinitionError {
                                    type_name: name.clone(),
                                    line: None,
                                    message: format!("{}: {message}", candidate.display()),
                                },
                            );
                        }
                    }
                    break;
                }
            }
        }
    }

    /// The fully resolved type `type_name` (`pkg/Type` or `pkg/msg/Type`).
    /// A type that is not defined, a type that contains itself, nesting
    /// deeper than 64 levels or a type of more than [`MAX_FIELDS`] fields
    /// is an error naming the chain of fields that leads there.
    pub fn resolve(&self, type_name: &str) -> Result<Arc<MessageType>, DefinitionError> {
        let name = normalize_top(type_name)?;
        let mut resolver = Resolver {
            definitions: self,
            root: name.clone(),
            done: BTreeMap::new(),
            sizes: BTreeMap::new(),
            stack: Vec::new(),
        };
        resolver.resolve(&name)
    }
}

/// Adds a type found in one schema, which must not define it twice.
fn insert_new(
    parsed: &mut BTreeMap<String, Parsed>,
    name: String,
    definition: Parsed,
) -> Result<(), DefinitionError> {
    if parsed.contains_key(&name) {
        return Err(DefinitionError {
            type_name: name,
            line: None,
            message: "defined twice in one schema".to_owned(),
        });
    }
    parsed.insert(name, definition);
    Ok(())
}

/// Reads a `.msg` file: `None` when there is no file at `path`.
fn read_msg_file(path: &Path) -> Result<Option<String>, String> {
    // Through the one reader that refuses what is not a regular file: a
    // FIFO named `T.msg` would block the read forever.
    let file = match crate::source_file::open_regular(path) {
        Ok(file) => file,
        Err(error) if error.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(_) if path.is_dir() => return Ok(None),
        Err(error) => return Err(error.to_string()),
    };
    let mut bytes = Vec::new();
    file.take(MAX_MSG_FILE + 1)
        .read_to_end(&mut bytes)
        .map_err(|error| error.to_string())?;
    if bytes.len() as u64 > MAX_MSG_FILE {
        return Err(format!(
            "larger than {} KiB, too large for a message definition",
            MAX_MSG_FILE / 1024
        ));
    }
    String::from_utf8(bytes)
        .map(Some)
        .map_err(|_| "not UTF-8 text".to_owned())
}

/// The definitions built in for schemas that leave them out.
fn builtin(name: &str) -> Option<Parsed> {
    let field = |name: &str, ty: FieldType| ParsedField {
        name: name.to_owned(),
        ty: ParsedType::Builtin(ty),
        arity: Arity::Single,
    };
    match name {
        "builtin_interfaces/msg/Time" | "builtin_interfaces/msg/Duration" => Some(Parsed {
            fields: vec![
                field("sec", FieldType::Int32),
                field("nanosec", FieldType::UInt32),
            ],
        }),
        _ => None,
    }
}

/// The private context of [`Definitions::resolve`].
struct Resolver<'a> {
    definitions: &'a Definitions,
    /// The type asked for, which errors name.
    root: String,
    /// Types already resolved, shared wherever they recur so that the tree
    /// stays as small as the definitions.
    done: BTreeMap<String, Arc<MessageType>>,
    /// The number of fields each type in `done` expands to (saturating),
    /// for [`MAX_FIELDS`].
    sizes: BTreeMap<String, usize>,
    /// The fields being resolved, outermost first, each with the name of
    /// the type that holds it.
    stack: Vec<(String, String)>,
}

/// The error for a type that expands to more than [`MAX_FIELDS`] fields.
pub(super) fn too_many_fields(name: &str) -> String {
    format!(
        "{name} expands to more than {MAX_FIELDS} fields (its nested messages counted in full), \
         more than srtr reads in one message"
    )
}

impl Resolver<'_> {
    fn resolve(&mut self, name: &str) -> Result<Arc<MessageType>, DefinitionError> {
        if let Some(done) = self.done.get(name) {
            return Ok(done.clone());
        }
        if self.stack.iter().any(|(holder, _)| holder == name) {
            return Err(self.error(format!("{name} contains itself through `{}`", self.chain())));
        }
        if self.stack.len() >= MAX_DEPTH {
            return Err(self.error(format!(
                "types nest deeper than {MAX_DEPTH} levels at `{}`",
                self.chain()
            )));
        }
        let builtin_definition;
        let parsed = match self.definitions.types.get(name) {
            Some(parsed) => parsed,
            None => {
                if let Some(error) = self.definitions.unreadable.get(name) {
                    return Err(error.clone());
                }
                builtin_definition = builtin(name).ok_or_else(|| {
                    if self.stack.is_empty() {
                        self.error(format!("{name} is not defined"))
                    } else {
                        self.error(format!(
                            "{name} is not defined; field `{}` needs it",
                            self.chain()
                        ))
                    }
                })?;
                &builtin_definition
            }
        };
        let mut fields = Vec::with_capacity(parsed.fields.len());
        let mut size = 0usize;
        for field in &parsed.fields {
            size = size.saturating_add(1);
            let ty = match &field.ty {
                ParsedType::Builtin(ty) => ty.clone(),
                ParsedType::Named(nested) => {
                    self.stack.push((name.to_owned(), field.name.clone()));
                    let resolved = self.resolve(nested);
                    self.stack.pop();
                    size = size.saturating_add(self.sizes.get(nested).copied().unwrap_or(0));
                    FieldType::Message(resolved?)
                }
            };
            fields.push(Field {
                name: field.name.clone(),
                ty,
                arity: field.arity,
            });
        }
        let resolved = Arc::new(MessageType {
            name: name.to_owned(),
            fields,
        });
        self.done.insert(name.to_owned(), resolved.clone());
        self.sizes.insert(name.to_owned(), size);
        if size > MAX_FIELDS {
            // Stop here rather than let every type above add to it.
            return Err(self.error(too_many_fields(name)));
        }
        Ok(resolved)
    }

    /// The fields from the root to the one being resolved: `pose.pose`.
    fn chain(&self) -> String {
        let names: Vec<&str> = self.stack.iter().map(|(_, field)| field.as_str()).collect();
        names.join(".")
    }

    fn error(&self, message: String) -> DefinitionError {
        DefinitionError {
            type_name: self.root.clone(),
            line: None,
            message,
        }
    }
}

/// Normalises a type name that stands alone (no package to default to).
fn normalize_top(type_name: &str) -> Result<String, DefinitionError> {
    normalize(type_name.trim(), None).map_err(|message| DefinitionError {
        type_name: type_name.to_owned(),
        line: None,
        message,
    })
}

/// `pkg/Type` and `pkg/msg/Type` as `pkg/msg/Type`; a bare `Type` in the
/// package `package` (when there is one) as `package/msg/Type`, and a bare
/// `Header` as `std_msgs/msg/Header` (as rosidl reads it).
fn normalize(name: &str, package: Option<&str>) -> Result<String, String> {
    let parts: Vec<&str> = name.split('/').collect();
    let full = match parts[..] {
        ["Header"] => "std_msgs/msg/Header".to_owned(),
        [type_name] => match package {
            Some(package) => format!("{package}/msg/{type_name}"),
            None => {
                return Err(format!(
                    "`{name}` names no package (expected `pkg/msg/Type`)"
                ));
            }
        },
        [package, type_name] => format!("{package}/msg/{type_name}"),
        [_, _, _] => name.to_owned(),
        _ => {
            return Err(format!(
                "`{name}` is not a type name (expected `pkg/msg/Type`)"
            ));
        }
    };
    if full.split('/').all(is_identifier) {
        Ok(full)
    } else {
        Err(format!(
            "`{name}` is not a type name (expected `pkg/msg/Type` of letters, digits and `_`)"
        ))
    }
}

fn is_identifier(text: &str) -> bool {
    let mut chars = text.chars();
    chars.next().is_some_and(|c| c.is_ascii_alphabetic())
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// One type's part of a schema.
struct Section<'a> {
    name: String,
    text: &'a str,
}

/// Splits a schema at its separator lines (only `=`, at least three), each
/// followed by a `MSG: pkg/Type` (or `IDL: ...`) line. The line numbers of
/// later errors count from each section's own first line, since a section
/// is its type's definition.
fn split_sections<'a>(
    top: &str,
    text: &'a str,
    header: &str,
) -> Result<Vec<Section<'a>>, DefinitionError> {
    // Each line as (its start, its text without the line end, the next start).
    let mut lines = Vec::new();
    let mut offset = 0;
    for piece in text.split_inclusive('\n') {
        lines.push((
            offset,
            piece.trim_end_matches(['\n', '\r']),
            offset + piece.len(),
        ));
        offset += piece.len();
    }
    let mut sections = Vec::new();
    let mut name = top.to_owned();
    let mut start = 0;
    let mut index = 0;
    while index < lines.len() {
        let (line_start, line, _) = lines[index];
        let line = line.trim();
        index += 1;
        if line.len() < 3 || !line.bytes().all(|b| b == b'=') {
            continue;
        }
        sections.push(Section {
            name,
            text: &text[start..line_start],
        });
        let header_error = |message: String| DefinitionError {
            type_name: top.to_owned(),
            line: Some(index + 1),
            message,
        };
        let Some(&(_, header_line, next)) = lines.get(index) else {
            return Err(header_error(format!(
                "expected `{header} pkg/Type` after the separator line, found the end"
            )));
        };
        let Some(declared) = header_line.trim().strip_prefix(header) else {
            return Err(header_error(format!(
                "expected `{header} pkg/Type` after the separator line"
            )));
        };
        name = normalize(declared.trim(), None).map_err(header_error)?;
        start = next;
        index += 1;
    }
    sections.push(Section {
        name,
        text: &text[start..],
    });
    Ok(sections)
}

/// Reads one `.msg` file's text.
fn parse_msg(full_name: &str, text: &str) -> Result<Parsed, DefinitionError> {
    let package = full_name.split('/').next().unwrap_or_default();
    let mut fields: Vec<ParsedField> = Vec::new();
    // Each field's line by name, so that a type of many fields is read in
    // linear time.
    let mut lines: HashMap<&str, usize> = HashMap::new();
    for (index, raw) in text.lines().enumerate() {
        let number = index + 1;
        let error = |message: String| DefinitionError {
            type_name: full_name.to_owned(),
            line: Some(number),
            message,
        };
        let line = strip_comment(raw).trim();
        if line.is_empty() {
            continue;
        }
        let (type_token, rest) = line
            .split_once(|c: char| c.is_whitespace())
            .map(|(t, r)| (t, r.trim_start()))
            .unwrap_or((line, ""));
        let name_length = rest
            .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
            .unwrap_or(rest.len());
        let (name, after) = rest.split_at(name_length);
        if name.is_empty() {
            return Err(error(match rest.is_empty() {
                true => format!("expected a field name after `{type_token}`"),
                false => format!("expected a field name after `{type_token}`, found `{rest}`"),
            }));
        }
        if !after.is_empty() && !after.starts_with(|c: char| c.is_whitespace() || c == '=') {
            let word = rest.split_whitespace().next().unwrap_or(rest);
            return Err(error(format!("`{word}` is not a field name")));
        }
        if !is_identifier(name) {
            return Err(error(format!("`{name}` is not a field name")));
        }
        let (ty, arity) = parse_msg_type(type_token, package).map_err(error)?;
        if after.trim_start().starts_with('=') {
            // A constant: `TYPE NAME=value`. It is not serialised.
            continue;
        }
        if let Some(previous) = lines.insert(name, number) {
            return Err(error(format!(
                "field `{name}` is already defined on line {previous}"
            )));
        }
        fields.push(ParsedField {
            name: name.to_owned(),
            ty,
            arity,
        });
    }
    Ok(Parsed { fields })
}

/// A line up to its comment: the first `#` outside quotes.
fn strip_comment(line: &str) -> &str {
    let mut quote = None;
    let mut escaped = false;
    for (index, c) in line.char_indices() {
        match quote {
            Some(q) => {
                if escaped {
                    escaped = false;
                } else if c == '\\' {
                    escaped = true;
                } else if c == q {
                    quote = None;
                }
            }
            None => match c {
                '#' => return &line[..index],
                '"' | '\'' => quote = Some(c),
                _ => {}
            },
        }
    }
    line
}

/// A `.msg` field type: `float64`, `string<=8`, `Point[]`, `pkg/Type[<=3]`.
fn parse_msg_type(token: &str, package: &str) -> Result<(ParsedType, Arity), String> {
    let (base, arity) = match token.strip_suffix(']') {
        Some(open) => {
            let Some(bracket) = open.rfind('[') else {
                return Err(format!("expected a field type, found `{token}`"));
            };
            let inside = &open[bracket + 1..];
            let arity = if inside.is_empty() {
                Arity::Sequence { bound: None }
            } else if let Some(bound) = inside.strip_prefix("<=") {
                Arity::Sequence {
                    bound: Some(parse_size(bound, token)?),
                }
            } else {
                Arity::Array(parse_size(inside, token)?)
            };
            (&open[..bracket], arity)
        }
        None => (token, Arity::Single),
    };
    let builtin = match base {
        "bool" => FieldType::Bool,
        "byte" => FieldType::Byte,
        "char" => FieldType::Char,
        "int8" => FieldType::Int8,
        "int16" => FieldType::Int16,
        "int32" => FieldType::Int32,
        "int64" => FieldType::Int64,
        "uint8" => FieldType::UInt8,
        "uint16" => FieldType::UInt16,
        "uint32" => FieldType::UInt32,
        "uint64" => FieldType::UInt64,
        "float32" => FieldType::Float32,
        "float64" => FieldType::Float64,
        "string" => FieldType::String { bound: None },
        "wstring" => FieldType::WString { bound: None },
        _ => {
            if let Some(bound) = base.strip_prefix("string<=") {
                FieldType::String {
                    bound: Some(parse_size(bound, token)?),
                }
            } else if let Some(bound) = base.strip_prefix("wstring<=") {
                FieldType::WString {
                    bound: Some(parse_size(bound, token)?),
                }
            } else if base.contains('/') || base.starts_with(|c: char| c.is_ascii_uppercase()) {
                return Ok((ParsedType::Named(normalize(base, Some(package))?), arity));
            } else {
                return Err(format!("expected a field type, found `{base}`"));
            }
        }
    };
    Ok((ParsedType::Builtin(builtin), arity))
}

/// An array size or bound: a positive integer.
fn parse_size(text: &str, token: &str) -> Result<usize, String> {
    match text.trim().parse::<usize>() {
        Ok(0) => Err(format!("`{token}`: a size must be at least 1")),
        Ok(size) => Ok(size),
        Err(_) => Err(format!("`{token}`: expected a size, found `{text}`")),
    }
}

/// The types of one IDL file, as rosidl generates them.
fn parse_idl(section_name: &str, text: &str) -> Result<Vec<(String, Parsed)>, DefinitionError> {
    let tokens = tokenize_idl(text).map_err(|(line, message)| DefinitionError {
        type_name: section_name.to_owned(),
        line: Some(line),
        message,
    })?;
    let mut parser = IdlParser {
        tokens: &tokens,
        position: 0,
        scope: Vec::new(),
        typedefs: BTreeMap::new(),
        via: Vec::new(),
        structs: Vec::new(),
    };
    parser
        .definitions(0)
        .and_then(|()| match parser.peek() {
            None => Ok(()),
            Some(token) => Err(parser.unexpected("a definition", token)),
        })
        .and_then(|()| parser.forward_typedefs())
        .map_err(|(line, message)| DefinitionError {
            type_name: section_name.to_owned(),
            line: Some(line),
            message,
        })?;
    Ok(parser.structs)
}

#[derive(Clone, Debug, PartialEq)]
enum Token<'a> {
    Identifier(&'a str),
    Number(&'a str),
    /// A string literal, its text not kept.
    Text,
    /// `::`
    Scope,
    Symbol(char),
}

/// A token and its 1-based line.
type Spanned<'a> = (Token<'a>, usize);

/// An IDL parse problem: the line and what is wrong.
type IdlError = (usize, String);

/// Splits IDL text into tokens, dropping comments and preprocessor lines.
fn tokenize_idl(text: &str) -> Result<Vec<Spanned<'_>>, IdlError> {
    let bytes = text.as_bytes();
    let mut tokens = Vec::new();
    let mut line = 1;
    let mut at_line_start = true;
    let mut i = 0;
    while i < bytes.len() {
        let b = bytes[i];
        if b == b'\n' {
            line += 1;
            at_line_start = true;
            i += 1;
            continue;
        }
        if b.is_ascii_whitespace() {
            i += 1;
            continue;
        }
        if b == b'#' && at_line_start {
            while i < bytes.len() && bytes[i] != b'\n' {
                i += 1;
            }
            continue;
        }
        at_line_start = false;
        if text[i..].starts_with("//") {
            while i < bytes.len() && bytes[i] != b'\n' {
                i += 1;
            }
        } else if text[i..].starts_with("/*") {
            let start_line = line;
            let Some(end) = text[i + 2..].find("*/") else {
                return Err((start_line, "comment is not closed".to_owned()));
            };
            line += text[i..i + 2 + end].matches('\n').count();
            i += end + 4;
        } else if b == b'"' || b == b'\'' {
            let start_line = line;
            let mut j = i + 1;
            loop {
                match bytes.get(j) {
                    None => return Err((start_line, "text literal is not closed".to_owned())),
                    Some(b'\\') => j += 2,
                    Some(&c) if c == b => break,
                    Some(b'\n') => {
                        line += 1;
                        j += 1;
                    }
                    Some(_) => j += 1,
                }
            }
            tokens.push((Token::Text, start_line));
            i = j + 1;
        } else if b.is_ascii_alphabetic() || b == b'_' {
            let end = scan(bytes, i, |c| c.is_ascii_alphanumeric() || c == b'_');
            tokens.push((Token::Identifier(&text[i..end]), line));
            i = end;
        } else if b.is_ascii_digit() {
            let end = scan(bytes, i, |c| c.is_ascii_alphanumeric() || c == b'.');
            tokens.push((Token::Number(&text[i..end]), line));
            i = end;
        } else if text[i..].starts_with("::") {
            tokens.push((Token::Scope, line));
            i += 2;
        } else {
            let c = text[i..].chars().next().unwrap_or('?');
            tokens.push((Token::Symbol(c), line));
            i += c.len_utf8();
        }
    }
    Ok(tokens)
}

fn scan(bytes: &[u8], start: usize, keep: impl Fn(u8) -> bool) -> usize {
    let mut end = start;
    while end < bytes.len() && keep(bytes[end]) {
        end += 1;
    }
    end
}

/// One IDL typedef: the type it names, resolved through the typedefs
/// declared before it (`via`, in order), and its line.
struct Typedef {
    ty: ParsedType,
    arity: Arity,
    line: usize,
    via: Vec<String>,
}

/// The private context of [`parse_idl`].
struct IdlParser<'t, 'a> {
    tokens: &'t [Spanned<'a>],
    position: usize,
    /// The enclosing modules, outermost first.
    scope: Vec<&'a str>,
    /// Typedefs by scoped name (`pkg::msg::double__36`), with their line
    /// and the typedefs their own type was resolved through.
    typedefs: BTreeMap<String, Typedef>,
    /// The typedefs the last type named went through, in order, for the
    /// error of a typedef loop.
    via: Vec<String>,
    /// The structs found, in order, by full name.
    structs: Vec<(String, Parsed)>,
}

impl<'a> IdlParser<'_, 'a> {
    fn peek(&self) -> Option<&Token<'a>> {
        self.tokens.get(self.position).map(|(token, _)| token)
    }

    fn line(&self) -> usize {
        self.tokens
            .get(self.position)
            .or(self.tokens.last())
            .map_or(1, |(_, line)| *line)
    }

    fn next(&mut self) -> Option<Token<'a>> {
        let token = self
            .tokens
            .get(self.position)
            .map(|(token, _)| token.clone());
        self.position += 1;
        token
    }

    fn unexpected(&self, expected: &str, found: &Token<'_>) -> IdlError {
        let found = match found {
            Token::Identifier(text) | Token::Number(text) => format!("`{text}`"),
            Token::Text => "a text literal".to_owned(),
            Token::Scope => "`::`".to_owned(),
            Token::Symbol(c) => format!("`{c}`"),
        };
        (self.line(), format!("expected {expected}, found {found}"))
    }

    fn expect_symbol(&mut self, symbol: char) -> Result<(), IdlError> {
        match self.peek() {
            Some(Token::Symbol(c)) if *c == symbol => {
                self.position += 1;
                Ok(())
            }
            Some(token) => Err(self.unexpected(&format!("`{symbol}`"), token)),
            None => Err((self.line(), format!("expected `{symbol}`, found the end"))),
        }
    }

    fn identifier(&mut self, what: &str) -> Result<&'a str, IdlError> {
        match self.peek() {
            Some(Token::Identifier(name)) => {
                let name = *name;
                self.position += 1;
                Ok(name)
            }
            Some(token) => Err(self.unexpected(what, token)),
            None => Err((self.line(), format!("expected {what}, found the end"))),
        }
    }

    fn number(&mut self, what: &str) -> Result<usize, IdlError> {
        match self.peek() {
            Some(Token::Number(text)) => {
                let text = *text;
                let line = self.line();
                self.position += 1;
                match text.parse::<usize>() {
                    Ok(0) => Err((line, format!("{what} must be at least 1"))),
                    Ok(n) => Ok(n),
                    Err(_) => Err((line, format!("expected {what}, found `{text}`"))),
                }
            }
            Some(token) => Err(self.unexpected(what, token)),
            None => Err((self.line(), format!("expected {what}, found the end"))),
        }
    }

    /// Skips annotations: `@name`, `@name(...)`.
    fn annotations(&mut self) -> Result<(), IdlError> {
        while let Some(Token::Symbol('@')) = self.peek() {
            self.position += 1;
            self.identifier("an annotation name")?;
            while let Some(Token::Scope) = self.peek() {
                self.position += 1;
                self.identifier("an annotation name")?;
            }
            if let Some(Token::Symbol('(')) = self.peek() {
                let start = self.line();
                let mut depth = 0usize;
                loop {
                    match self.next() {
                        Some(Token::Symbol('(')) => depth += 1,
                        Some(Token::Symbol(')')) => {
                            depth -= 1;
                            if depth == 0 {
                                break;
                            }
                        }
                        Some(_) => {}
                        None => return Err((start, "annotation is not closed".to_owned())),
                    }
                }
            }
        }
        Ok(())
    }

    /// Module contents up to a `}` or the end.
    fn definitions(&mut self, depth: usize) -> Result<(), IdlError> {
        if depth > MAX_DEPTH {
            return Err((self.line(), format!("modules nest deeper than {MAX_DEPTH}")));
        }
        loop {
            self.annotations()?;
            let keyword = match self.peek() {
                None | Some(Token::Symbol('}')) => return Ok(()),
                Some(Token::Identifier(keyword)) => *keyword,
                Some(token) => return Err(self.unexpected("a definition", token)),
            };
            self.position += 1;
            match keyword {
                "module" => {
                    let name = self.identifier("a module name")?;
                    self.expect_symbol('{')?;
                    self.scope.push(name);
                    self.definitions(depth + 1)?;
                    self.scope.pop();
                    self.expect_symbol('}')?;
                    self.expect_symbol(';')?;
                }
                "struct" => self.structure()?,
                "typedef" => {
                    let line = self.line();
                    self.via.clear();
                    let (ty, arity) = self.type_spec()?;
                    let name = self.identifier("a typedef name")?;
                    let arity = self.dimensions(arity)?;
                    self.expect_symbol(';')?;
                    let mut scoped = self.scope.clone();
                    scoped.push(name);
                    if ty == ParsedType::Named(scoped.join("/")) {
                        // `typedef A A;`, or `typedef B A; typedef A B;`.
                        let mut names = vec![format!("`{}`", scoped.join("::"))];
                        names.extend(self.via.iter().map(|via| format!("`{via}`")));
                        names.push(format!("`{}`", scoped.join("::")));
                        return Err((
                            line,
                            format!("typedef loop: {} (each names the next)", names.join(" → ")),
                        ));
                    }
                    let via = std::mem::take(&mut self.via);
                    self.typedefs.insert(
                        scoped.join("::"),
                        Typedef {
                            ty,
                            arity,
                            line,
                            via,
                        },
                    );
                }
                "const" => loop {
                    match self.next() {
                        Some(Token::Symbol(';')) => break,
                        Some(_) => {}
                        None => {
                            return Err((self.line(), "expected `;`, found the end".to_owned()));
                        }
                    }
                },
                other => {
                    self.position -= 1;
                    return Err((
                        self.line(),
                        format!(
                            "expected `module`, `struct`, `typedef` or `const`, found `{other}`"
                        ),
                    ));
                }
            }
        }
    }

    fn structure(&mut self) -> Result<(), IdlError> {
        let struct_line = self.line();
        let name = self.identifier("a struct name")?;
        let mut scoped: Vec<&str> = self.scope.clone();
        scoped.push(name);
        let full = normalize(&scoped.join("/"), None).map_err(|_| {
            (
                struct_line,
                format!(
                    "struct `{name}` must be inside `module package {{ module msg {{ ... }} }}`"
                ),
            )
        })?;
        self.expect_symbol('{')?;
        let mut fields: Vec<ParsedField> = Vec::new();
        let mut names: HashSet<&str> = HashSet::new();
        loop {
            self.annotations()?;
            if let Some(Token::Symbol('}')) = self.peek() {
                self.position += 1;
                break;
            }
            let line = self.line();
            let (ty, arity) = self.type_spec()?;
            loop {
                let field_name = self.identifier("a member name")?;
                let arity = self.dimensions(arity)?;
                if !names.insert(field_name) {
                    return Err((line, format!("member `{field_name}` is defined twice")));
                }
                fields.push(ParsedField {
                    name: field_name.to_owned(),
                    ty: ty.clone(),
                    arity,
                });
                match self.next() {
                    Some(Token::Symbol(',')) => continue,
                    Some(Token::Symbol(';')) => break,
                    Some(token) => {
                        self.position -= 1;
                        return Err(self.unexpected("`;`", &token));
                    }
                    None => return Err((self.line(), "expected `;`, found the end".to_owned())),
                }
            }
        }
        self.expect_symbol(';')?;
        if self.structs.iter().any(|(known, _)| *known == full) {
            return Err((struct_line, format!("struct `{name}` is defined twice")));
        }
        self.structs.push((full, Parsed { fields }));
        Ok(())
    }

    /// Resolves the names that were typedefs declared after their use
    /// (`typedef B A; typedef double B;`), which a struct's members only
    /// name as types; a typedef that leads back to itself is an error
    /// naming the loop, not a missing type.
    fn forward_typedefs(&mut self) -> Result<(), IdlError> {
        // Typedefs by the full name a member's type would have.
        let by_full: BTreeMap<String, (&str, &Typedef)> = self
            .typedefs
            .iter()
            .map(|(scoped, typedef)| (scoped.replace("::", "/"), (scoped.as_str(), typedef)))
            .collect();
        let mut structs = std::mem::take(&mut self.structs);
        for (_, parsed) in &mut structs {
            for field in &mut parsed.fields {
                // The typedefs followed so far, each naming the next; a
                // typedef's own `via` are the ones its declaration went
                // through, so `typedef B A; typedef C B; typedef A C;` is
                // named whole.
                let mut chain: Vec<&str> = Vec::new();
                while let ParsedType::Named(name) = &field.ty {
                    let Some(&(scoped, typedef)) = by_full.get(name.as_str()) else {
                        break;
                    };
                    if chain.contains(&scoped) {
                        let start = chain.iter().position(|&name| name == scoped).unwrap_or(0);
                        let names: Vec<String> = chain[start..]
                            .iter()
                            .chain(std::iter::once(&scoped))
                            .map(|name| format!("`{name}`"))
                            .collect();
                        return Err((
                            typedef.line,
                            format!("typedef loop: {} (each names the next)", names.join(" → ")),
                        ));
                    }
                    chain.push(scoped);
                    chain.extend(typedef.via.iter().map(String::as_str));
                    if typedef.arity != Arity::Single && field.arity != Arity::Single {
                        return Err((
                            typedef.line,
                            "arrays of arrays are not supported".to_owned(),
                        ));
                    }
                    if field.arity == Arity::Single {
                        field.arity = typedef.arity;
                    }
                    field.ty = typedef.ty.clone();
                }
            }
        }
        self.structs = structs;
        Ok(())
    }

    /// `[N]` after a declarator, on a type that is not already an array.
    fn dimensions(&mut self, arity: Arity) -> Result<Arity, IdlError> {
        if let Some(Token::Symbol('[')) = self.peek() {
            let line = self.line();
            self.position += 1;
            let size = self.number("an array size")?;
            self.expect_symbol(']')?;
            if arity != Arity::Single || matches!(self.peek(), Some(Token::Symbol('['))) {
                return Err((line, "arrays of arrays are not supported".to_owned()));
            }
            return Ok(Arity::Array(size));
        }
        Ok(arity)
    }

    fn type_spec(&mut self) -> Result<(ParsedType, Arity), IdlError> {
        let line = self.line();
        let first = match self.peek() {
            Some(Token::Identifier(word)) => *word,
            Some(Token::Scope) => "",
            Some(token) => return Err(self.unexpected("a type", token)),
            None => return Err((line, "expected a type, found the end".to_owned())),
        };
        let builtin = |ty: FieldType| Ok((ParsedType::Builtin(ty), Arity::Single));
        if !first.is_empty() {
            self.position += 1;
        }
        match first {
            "boolean" => builtin(FieldType::Bool),
            "octet" => builtin(FieldType::Byte),
            "char" => builtin(FieldType::Char),
            "int8" => builtin(FieldType::Int8),
            "uint8" => builtin(FieldType::UInt8),
            "int16" | "short" => builtin(FieldType::Int16),
            "uint16" => builtin(FieldType::UInt16),
            "int32" => builtin(FieldType::Int32),
            "uint32" => builtin(FieldType::UInt32),
            "int64" => builtin(FieldType::Int64),
            "uint64" => builtin(FieldType::UInt64),
            "float" => builtin(FieldType::Float32),
            "double" => builtin(FieldType::Float64),
            "long" => match self.peek() {
                Some(Token::Identifier("long")) => {
                    self.position += 1;
                    builtin(FieldType::Int64)
                }
                Some(Token::Identifier("double")) => {
                    Err((line, "`long double` is not supported".to_owned()))
                }
                _ => builtin(FieldType::Int32),
            },
            "unsigned" => match self.identifier("`short` or `long`")? {
                "short" => builtin(FieldType::UInt16),
                "long" => match self.peek() {
                    Some(Token::Identifier("long")) => {
                        self.position += 1;
                        builtin(FieldType::UInt64)
                    }
                    _ => builtin(FieldType::UInt32),
                },
                other => Err((line, format!("expected `short` or `long`, found `{other}`"))),
            },
            "string" | "wstring" => {
                let bound = if let Some(Token::Symbol('<')) = self.peek() {
                    self.position += 1;
                    let bound = self.number("a string bound")?;
                    self.expect_symbol('>')?;
                    Some(bound)
                } else {
                    None
                };
                if first == "string" {
                    builtin(FieldType::String { bound })
                } else {
                    builtin(FieldType::WString { bound })
                }
            }
            "sequence" => {
                self.expect_symbol('<')?;
                let (element, arity) = self.type_spec()?;
                if arity != Arity::Single {
                    return Err((line, "sequences of arrays are not supported".to_owned()));
                }
                let bound = if let Some(Token::Symbol(',')) = self.peek() {
                    self.position += 1;
                    Some(self.number("a sequence bound")?)
                } else {
                    None
                };
                self.expect_symbol('>')?;
                Ok((element, Arity::Sequence { bound }))
            }
            "wchar" | "fixed" | "any" | "map" => {
                Err((line, format!("IDL type `{first}` is not supported")))
            }
            _ => self.scoped_type(first, line),
        }
    }

    /// A typedef or struct named `a::b::C` (or `C`, or `::a::b::C`), its
    /// first identifier `first` already taken (empty for a leading `::`).
    fn scoped_type(
        &mut self,
        first: &'a str,
        line: usize,
    ) -> Result<(ParsedType, Arity), IdlError> {
        let absolute = first.is_empty();
        let mut parts: Vec<&str> = Vec::new();
        if !absolute {
            parts.push(first);
        }
        while let Some(Token::Scope) = self.peek() {
            self.position += 1;
            parts.push(self.identifier("a type name")?);
        }
        // A name is looked up from the innermost enclosing module outwards.
        let prefixes = if absolute { 0 } else { self.scope.len() };
        for used in (0..=prefixes).rev() {
            let mut scoped: Vec<&str> = self.scope[..used].to_vec();
            scoped.extend(&parts);
            let scoped = scoped.join("::");
            if let Some(typedef) = self.typedefs.get(&scoped) {
                let found = (typedef.ty.clone(), typedef.arity);
                self.via = typedef.via.clone();
                self.via.push(scoped);
                return Ok(found);
            }
        }
        let full = if parts.len() == 1 && !absolute {
            let mut scoped: Vec<&str> = self.scope.clone();
            scoped.extend(&parts);
            scoped.join("/")
        } else {
            parts.join("/")
        };
        let name = parts.join("::");
        let full = normalize(&full, None)
            .map_err(|_| (line, format!("expected a type, found `{name}`")))?;
        Ok((ParsedType::Named(full), Arity::Single))
    }
}

#[cfg(test)]
mod tests {
    use expect_test::{Expect, expect};

    use super::*;

    const STRING: &str = include_str!("testdata/std_msgs_String.ros2msg");
    const ODOMETRY: &str = include_str!("testdata/nav_msgs_Odometry.ros2msg");
    const POINT_STAMPED_IDL: &str = include_str!("testdata/geometry_msgs_PointStamped.ros2idl");

    /// The resolved type, printed as nested `.msg` lines.
    fn print(ty: &MessageType) -> String {
        fn walk(ty: &MessageType, indent: usize, out: &mut String) {
            for field in &ty.fields {
                out.push_str(&format!(
                    "{:indent$}{} {}\n",
                    "",
                    field.describe_type(),
                    field.name
                ));
                if let FieldType::Message(nested) = &field.ty {
                    walk(nested, indent + 2, out);
                }
            }
        }
        let mut out = format!("{}\n", ty.name);
        walk(ty, 2, &mut out);
        out
    }

    fn check_schema(type_name: &str, encoding: &str, text: &str, expect: Expect) {
        let mut definitions = Definitions::new();
        let actual = match definitions.add_schema(type_name, encoding, text) {
            Ok(()) => match definitions.resolve(type_name) {
                Ok(ty) => print(&ty),
                Err(error) => error.to_string(),
            },
            Err(error) => error.to_string(),
        };
        expect.assert_eq(&actual);
    }

    fn check_msg(text: &str, expect: Expect) {
        check_schema("srtr_test/msg/Test", "ros2msg", text, expect);
    }

    #[test]
    fn reads_std_msgs_string_as_rosbag2_stores_it() {
        check_schema(
            "std_msgs/msg/String",
            "ros2msg",
            STRING,
            expect![[r#"
                std_msgs/msg/String
                  string data
            "#]],
        );
    }

    #[test]
    fn reads_the_standard_types_as_rosbag2_stores_them() {
        let schemas = [
            (
                "std_msgs/msg/Float64",
                include_str!("testdata/std_msgs_Float64.ros2msg"),
            ),
            (
                "std_msgs/msg/Bool",
                include_str!("testdata/std_msgs_Bool.ros2msg"),
            ),
            (
                "std_msgs/msg/Int32",
                include_str!("testdata/std_msgs_Int32.ros2msg"),
            ),
            (
                "std_msgs/msg/Header",
                include_str!("testdata/std_msgs_Header.ros2msg"),
            ),
            (
                "geometry_msgs/msg/Quaternion",
                include_str!("testdata/geometry_msgs_Quaternion.ros2msg"),
            ),
            (
                "geometry_msgs/msg/PointStamped",
                include_str!("testdata/geometry_msgs_PointStamped.ros2msg"),
            ),
            (
                "geometry_msgs/msg/PoseStamped",
                include_str!("testdata/geometry_msgs_PoseStamped.ros2msg"),
            ),
        ];
        let mut printed = String::new();
        for (name, text) in schemas {
            let mut definitions = Definitions::new();
            definitions
                .add_schema(name, "ros2msg", text)
                .expect("reads");
            assert_eq!(definitions.missing(), Vec::<String>::new());
            printed.push_str(&print(&definitions.resolve(name).expect("resolves")));
        }
        expect![[r#"
            std_msgs/msg/Float64
              float64 data
            std_msgs/msg/Bool
              bool data
            std_msgs/msg/Int32
              int32 data
            std_msgs/msg/Header
              builtin_interfaces/msg/Time stamp
                int32 sec
                uint32 nanosec
              string frame_id
            geometry_msgs/msg/Quaternion
              float64 x
              float64 y
              float64 z
              float64 w
            geometry_msgs/msg/PointStamped
              std_msgs/msg/Header header
                builtin_interfaces/msg/Time stamp
                  int32 sec
                  uint32 nanosec
                string frame_id
              geometry_msgs/msg/Point point
                float64 x
                float64 y
                float64 z
            geometry_msgs/msg/PoseStamped
              std_msgs/msg/Header header
                builtin_interfaces/msg/Time stamp
                  int32 sec
                  uint32 nanosec
                string frame_id
              geometry_msgs/msg/Pose pose
                geometry_msgs/msg/Point position
                  float64 x
                  float64 y
                  float64 z
                geometry_msgs/msg/Quaternion orientation
                  float64 x
                  float64 y
                  float64 z
                  float64 w
        "#]]
        .assert_eq(&printed);
    }

    #[test]
    fn reads_nav_msgs_odometry_with_its_dependencies() {
        check_schema(
            "nav_msgs/msg/Odometry",
            "ros2msg",
            ODOMETRY,
            expect![[r#"
                nav_msgs/msg/Odometry
                  std_msgs/msg/Header header
                    builtin_interfaces/msg/Time stamp
                      int32 sec
                      uint32 nanosec
                    string frame_id
                  string child_frame_id
                  geometry_msgs/msg/PoseWithCovariance pose
                    geometry_msgs/msg/Pose pose
                      geometry_msgs/msg/Point position
                        float64 x
                        float64 y
                        float64 z
                      geometry_msgs/msg/Quaternion orientation
                        float64 x
                        float64 y
                        float64 z
                        float64 w
                    float64[36] covariance
                  geometry_msgs/msg/TwistWithCovariance twist
                    geometry_msgs/msg/Twist twist
                      geometry_msgs/msg/Vector3 linear
                        float64 x
                        float64 y
                        float64 z
                      geometry_msgs/msg/Vector3 angular
                        float64 x
                        float64 y
                        float64 z
                    float64[36] covariance
            "#]],
        );
    }

    #[test]
    fn reads_point_stamped_as_ros2idl() {
        check_schema(
            "geometry_msgs/msg/PointStamped",
            "ros2idl",
            POINT_STAMPED_IDL,
            expect![[r#"
                geometry_msgs/msg/PointStamped
                  std_msgs/msg/Header header
                    builtin_interfaces/msg/Time stamp
                      int32 sec
                      uint32 nanosec
                    string frame_id
                  geometry_msgs/msg/Point point
                    float64 x
                    float64 y
                    float64 z
            "#]],
        );
    }

    #[test]
    fn msg_and_idl_forms_agree() {
        let mut definitions = Definitions::new();
        definitions
            .add_schema(
                "geometry_msgs/msg/PointStamped",
                "ros2idl",
                POINT_STAMPED_IDL,
            )
            .expect("reads idl");
        // The same types again in the other encoding: no disagreement.
        definitions
            .add_schema(
                "geometry_msgs/PointStamped",
                "ros2msg",
                include_str!("testdata/geometry_msgs_PointStamped.ros2msg"),
            )
            .expect("reads msg");
    }

    #[test]
    fn idl_typedef_loops_are_named() {
        let idl = |typedefs: &str| {
            format!("module pkg {{ module msg {{\n{typedefs}\nstruct S {{ A value; }};\n}}; }};\n")
        };
        check_schema(
            "pkg/msg/S",
            "ros2idl",
            &idl("typedef B A;\ntypedef A B;"),
            expect![
                "line 3 of the definition of pkg/msg/S: typedef loop: `pkg::msg::B` → `pkg::msg::A` → `pkg::msg::B` (each names the next)"
            ],
        );
        check_schema(
            "pkg/msg/S",
            "ros2idl",
            &idl("typedef A A;"),
            expect![
                "line 2 of the definition of pkg/msg/S: typedef loop: `pkg::msg::A` → `pkg::msg::A` (each names the next)"
            ],
        );
        check_schema(
            "pkg/msg/S",
            "ros2idl",
            &idl("typedef B A;\ntypedef C B;\ntypedef A C;"),
            expect![
                "line 3 of the definition of pkg/msg/S: typedef loop: `pkg::msg::B` → `pkg::msg::C` → `pkg::msg::A` → `pkg::msg::B` (each names the next)"
            ],
        );
        check_schema(
            "pkg/msg/S",
            "ros2idl",
            &idl("typedef B A;\ntypedef C B;\ntypedef D C;\ntypedef A D;"),
            expect![
                "line 3 of the definition of pkg/msg/S: typedef loop: `pkg::msg::B` → `pkg::msg::C` → `pkg::msg::D` → `pkg::msg::A` → `pkg::msg::B` (each names the next)"
            ],
        );
        // A typedef used before it is declared is still read.
        check_schema(
            "pkg/msg/S",
            "ros2idl",
            &idl("typedef B A;\ntypedef double B[3];"),
            expect![[r#"
                pkg/msg/S
                  float64[3] value
            "#]],
        );
    }

    #[test]
    fn idl_constants_typedefs_sequences_and_annotations() {
        check_schema(
            "pkg/msg/Everything",
            "ros2idl",
            r#"
// generated from rosidl_adapter/resource/msg.idl.em
#include "geometry_msgs/msg/Point.idl"

module pkg {
  module msg {
    typedef double double__9[9];
    typedef geometry_msgs::msg::Point geometry_msgs__msg__Point__3[3];
    module Everything_Constants {
      const uint8 MODE_A = 1;
      const string NAME = "a;b}";
    };
    @verbatim (language="comment", text=
      "A struct with \"quotes\" and (parentheses)")
    struct Everything {
      @default (value=TRUE)
      boolean flag;
      octet raw;
      char letter;
      int8 a; uint8 b; int16 c; uint16 d; int32 e; uint32 f; int64 g; uint64 h;
      short s; unsigned short us; long l; unsigned long ul; long long ll; unsigned long long ull;
      float f32; double f64;
      string text;
      string<8> short_text;
      wstring wide;
      wstring<3> short_wide;
      sequence<int32> counts;
      sequence<string<4>, 5> labels;
      sequence<geometry_msgs::msg::Point> points;
      double__9 matrix;
      geometry_msgs__msg__Point__3 corners;
      int32 fixed[4];
      @key
      Other other;
    };
    struct Other {
      double x, y;
    };
  };
};
================================================================================
IDL: geometry_msgs/msg/Point
module geometry_msgs { module msg { struct Point { double x; double y; double z; }; }; };
"#,
            expect![[r#"
                pkg/msg/Everything
                  bool flag
                  byte raw
                  char letter
                  int8 a
                  uint8 b
                  int16 c
                  uint16 d
                  int32 e
                  uint32 f
                  int64 g
                  uint64 h
                  int16 s
                  uint16 us
                  int32 l
                  uint32 ul
                  int64 ll
                  uint64 ull
                  float32 f32
                  float64 f64
                  string text
                  string<=8 short_text
                  wstring wide
                  wstring<=3 short_wide
                  int32[] counts
                  string<=4[<=5] labels
                  geometry_msgs/msg/Point[] points
                    float64 x
                    float64 y
                    float64 z
                  float64[9] matrix
                  geometry_msgs/msg/Point[3] corners
                    float64 x
                    float64 y
                    float64 z
                  int32[4] fixed
                  pkg/msg/Other other
                    float64 x
                    float64 y
            "#]],
        );
    }

    #[test]
    fn msg_grammar() {
        check_msg(
            r#"
# comment line
bool a
byte b
char c
int8 d
uint64 e   # trailing comment
float32 f 1.5
string g "default # not a comment"
string<=10 h
wstring i
wstring<=2 j
int32[] k
int32[4] l
int32[<=5] m [1, 2]
string<=3[<=2] n
Header header
geometry_msgs/Point point
Other[2] other
int32 CONSTANT=7
string NAME = "x#y"
uint8 SPACED =1
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: geometry_msgs/Point
float64 x
================================================================================
MSG: srtr_test/Other
"#,
            expect![[r#"
                srtr_test/msg/Test
                  bool a
                  byte b
                  char c
                  int8 d
                  uint64 e
                  float32 f
                  string g
                  string<=10 h
                  wstring i
                  wstring<=2 j
                  int32[] k
                  int32[4] l
                  int32[<=5] m
                  string<=3[<=2] n
                  std_msgs/msg/Header header
                    builtin_interfaces/msg/Time stamp
                      int32 sec
                      uint32 nanosec
                    string frame_id
                  geometry_msgs/msg/Point point
                    float64 x
                  srtr_test/msg/Other[2] other
            "#]],
        );
    }

    #[test]
    fn bare_names_are_in_the_same_package() {
        let mut definitions = Definitions::new();
        definitions
            .add_msg(
                "srtr_test/Test",
                "Header header\ngeometry_msgs/Point point\nOther other\n",
            )
            .expect("reads");
        assert_eq!(
            definitions.missing(),
            vec![
                "geometry_msgs/msg/Point".to_owned(),
                "srtr_test/msg/Other".to_owned(),
                "std_msgs/msg/Header".to_owned(),
            ]
        );
    }

    #[test]
    fn time_and_duration_are_built_in_when_left_out() {
        check_msg(
            "builtin_interfaces/Time stamp\nbuiltin_interfaces/msg/Duration age\n",
            expect![[r#"
                srtr_test/msg/Test
                  builtin_interfaces/msg/Time stamp
                    int32 sec
                    uint32 nanosec
                  builtin_interfaces/msg/Duration age
                    int32 sec
                    uint32 nanosec
            "#]],
        );
    }

    #[test]
    fn an_empty_message_has_no_fields() {
        check_msg(
            "# nothing here\n\n",
            expect![[r#"
                srtr_test/msg/Test
            "#]],
        );
    }

    #[test]
    fn errors_name_the_type_and_line() {
        let cases = [
            (
                "float64 x\ntime stamp\n",
                expect![[
                    r#"line 2 of the definition of srtr_test/msg/Test: expected a field type, found `time`"#
                ]],
            ),
            (
                "float64\n",
                expect![[
                    r#"line 1 of the definition of srtr_test/msg/Test: expected a field name after `float64`"#
                ]],
            ),
            (
                "float64 x-y\n",
                expect![[
                    r#"line 1 of the definition of srtr_test/msg/Test: `x-y` is not a field name"#
                ]],
            ),
            (
                "float64 x\nint32 x\n",
                expect![[
                    r#"line 2 of the definition of srtr_test/msg/Test: field `x` is already defined on line 1"#
                ]],
            ),
            (
                "int32[0] x\n",
                expect![[
                    r#"line 1 of the definition of srtr_test/msg/Test: `int32[0]`: a size must be at least 1"#
                ]],
            ),
            (
                "int32[99999999999999999999999] x\n",
                expect![[
                    r#"line 1 of the definition of srtr_test/msg/Test: `int32[99999999999999999999999]`: expected a size, found `99999999999999999999999`"#
                ]],
            ),
            (
                "string<=x y\n",
                expect![[
                    r#"line 1 of the definition of srtr_test/msg/Test: `string<=x`: expected a size, found `x`"#
                ]],
            ),
            (
                "a/b/c/D x\n",
                expect![[
                    r#"line 1 of the definition of srtr_test/msg/Test: `a/b/c/D` is not a type name (expected `pkg/msg/Type`)"#
                ]],
            ),
            (
                "pkg/9x y\n",
                expect![[
                    r#"line 1 of the definition of srtr_test/msg/Test: `pkg/9x` is not a type name (expected `pkg/msg/Type` of letters, digits and `_`)"#
                ]],
            ),
        ];
        for (text, expect) in cases {
            check_msg(text, expect);
        }
    }

    #[test]
    fn schema_errors() {
        check_schema(
            "pkg/msg/A",
            "ros2msg",
            "B b\n=====\nnot a header\n",
            expect![[
                r#"line 3 of the definition of pkg/msg/A: expected `MSG: pkg/Type` after the separator line"#
            ]],
        );
        check_schema(
            "pkg/msg/A",
            "ros2msg",
            "B b\n=====\nMSG: pkg/B\nfloat64 x\nwhat\n",
            expect!["line 2 of the definition of pkg/msg/B: expected a field name after `what`"],
        );
        check_schema(
            "pkg/msg/A",
            "json",
            "",
            expect![[
                r#"the definition of pkg/msg/A: schema encoding `json` is not supported; expected `ros2msg` or `ros2idl`"#
            ]],
        );
        check_schema(
            "A",
            "ros2msg",
            "",
            expect!["the definition of A: `A` names no package (expected `pkg/msg/Type`)"],
        );
        check_schema(
            "pkg/msg/A",
            "ros2msg",
            "B b\n=====\nMSG: pkg/B\nfloat64 x\n=====\nMSG: pkg/B\nfloat64 x\n",
            expect!["the definition of pkg/msg/B: defined twice in one schema"],
        );
    }

    #[test]
    fn idl_errors() {
        let cases = [
            (
                "module pkg { module msg { struct A { long double x; }; }; };",
                expect!["line 1 of the definition of pkg/msg/A: `long double` is not supported"],
            ),
            (
                "module pkg { module msg { struct A { double x[2][3]; }; }; };",
                expect![[
                    r#"line 1 of the definition of pkg/msg/A: arrays of arrays are not supported"#
                ]],
            ),
            (
                "module pkg { module msg { struct A { double x }; }; };",
                expect!["line 1 of the definition of pkg/msg/A: expected `;`, found `}`"],
            ),
            (
                "module pkg {\n module msg {\n  enum E { A };\n }; };",
                expect![[
                    r#"line 3 of the definition of pkg/msg/A: expected `module`, `struct`, `typedef` or `const`, found `enum`"#
                ]],
            ),
            (
                "module pkg { module msg { struct A { double x; }; }; ",
                expect!["line 1 of the definition of pkg/msg/A: expected `}`, found the end"],
            ),
            (
                "struct A { double x; };",
                expect![[
                    r#"line 1 of the definition of pkg/msg/A: struct `A` must be inside `module package { module msg { ... } }`"#
                ]],
            ),
            (
                "/* open",
                expect!["line 1 of the definition of pkg/msg/A: comment is not closed"],
            ),
            (
                "module pkg { module msg { struct A { sequence<double, 0> x; }; }; };",
                expect![[
                    r#"line 1 of the definition of pkg/msg/A: a sequence bound must be at least 1"#
                ]],
            ),
        ];
        for (text, expect) in cases {
            check_schema("pkg/msg/A", "ros2idl", text, expect);
        }
    }

    #[test]
    fn missing_types_name_the_chain_of_fields() {
        let mut definitions = Definitions::new();
        definitions
            .add_schema(
                "nav_msgs/msg/Odometry",
                "ros2msg",
                // Odometry without the section for Point.
                &ODOMETRY.replace("MSG: geometry_msgs/Point", "MSG: geometry_msgs/Unused"),
            )
            .expect("reads");
        assert_eq!(
            definitions.missing(),
            vec!["geometry_msgs/msg/Point".to_owned()]
        );
        let error = definitions
            .resolve("nav_msgs/Odometry")
            .expect_err("misses Point");
        expect![[r#"the definition of nav_msgs/msg/Odometry: geometry_msgs/msg/Point is not defined; field `pose.pose.position` needs it"#]]
            .assert_eq(&error.to_string());
        expect!["the definition of pkg/msg/Nothing: pkg/msg/Nothing is not defined"].assert_eq(
            &definitions
                .resolve("pkg/Nothing")
                .expect_err("none")
                .to_string(),
        );
    }

    #[test]
    fn cycles_are_errors() {
        check_schema(
            "pkg/msg/A",
            "ros2msg",
            "B b\n===\nMSG: pkg/B\nC[] c\n===\nMSG: pkg/C\nA a\n",
            expect!["the definition of pkg/msg/A: pkg/msg/A contains itself through `b.c.a`"],
        );
        check_msg(
            "Test again\n",
            expect![[
                r#"the definition of srtr_test/msg/Test: srtr_test/msg/Test contains itself through `again`"#
            ]],
        );
    }

    #[test]
    fn deep_nesting_is_capped() {
        let mut text = String::from("T0 next\n");
        for level in 0..100 {
            text.push_str(&format!("===\nMSG: pkg/T{level}\nT{} next\n", level + 1));
        }
        text.push_str("===\nMSG: pkg/T100\nfloat64 x\n");
        let mut definitions = Definitions::new();
        definitions
            .add_schema("pkg/msg/Top", "ros2msg", &text)
            .expect("reads");
        let error = definitions.resolve("pkg/msg/Top").expect_err("too deep");
        assert!(
            error
                .message
                .starts_with("types nest deeper than 64 levels at `next.next"),
            "{error}"
        );
    }

    #[test]
    fn schemas_that_disagree_are_an_error_and_add_nothing() {
        let mut definitions = Definitions::new();
        definitions.add_msg("pkg/B", "float64 x\n").expect("reads");
        let error = definitions
            .add_schema("pkg/A", "ros2msg", "B b\n===\nMSG: pkg/B\nfloat32 x\n")
            .expect_err("disagrees");
        expect!["the definition of pkg/msg/B: defined twice, differently (two schemas disagree on its fields)"]
            .assert_eq(&error.to_string());
        assert!(definitions.resolve("pkg/A").is_err(), "pkg/A was not added");
    }

    proptest::proptest! {
        #[test]
        fn any_text_reads_or_fails_cleanly(text in "(?s).{0,300}") {
            for encoding in ["ros2msg", "ros2idl"] {
                let mut definitions = Definitions::new();
                if definitions.add_schema("pkg/msg/A", encoding, &text).is_ok() {
                    let _ = definitions.resolve("pkg/msg/A");
                    let _ = definitions.missing();
                }
            }
        }

        #[test]
        fn mangled_schemas_read_or_fail_cleanly(at in 0usize..2000, cut in 0usize..40) {
            for (encoding, text) in [("ros2msg", ODOMETRY), ("ros2idl", POINT_STAMPED_IDL)] {
                let start = text.char_indices().map(|(i, _)| i).nth(at % text.chars().count()).unwrap_or(0);
                let end = text[start..].char_indices().map(|(i, _)| start + i).nth(cut).unwrap_or(text.len());
                let mangled = format!("{}{}", &text[..start], &text[end..]);
                let mut definitions = Definitions::new();
                if definitions.add_schema("pkg/msg/A", encoding, &mangled).is_ok() {
                    let _ = definitions.resolve("pkg/msg/A");
                }
            }
        }
    }

    #[test]
    fn loads_missing_types_from_roots() {
        let install = tempfile::tempdir().expect("temp dir");
        let project = tempfile::tempdir().expect("temp dir");
        let share = install.path().join("share/geometry_msgs/msg");
        std::fs::create_dir_all(&share).expect("mkdir");
        std::fs::write(
            share.join("Pose.msg"),
            "Point position\nQuaternion orientation\n",
        )
        .expect("write");
        std::fs::write(share.join("Point.msg"), "float64 x\nfloat64 y\nfloat64 z\n")
            .expect("write");
        let local = project.path().join("geometry_msgs/msg");
        std::fs::create_dir_all(&local).expect("mkdir");
        std::fs::write(
            local.join("Quaternion.msg"),
            "float64 x\nfloat64 y\nfloat64 z\nfloat64 w\n",
        )
        .expect("write");

        let mut definitions = Definitions::new();
        definitions
            .add_msg("pkg/Robot", "geometry_msgs/Pose pose\npkg/Missing gone\n")
            .expect("reads");
        let roots = vec![install.path().to_owned(), project.path().to_owned()];
        let looked = definitions.load_from_roots(&roots);
        assert_eq!(definitions.missing(), vec!["pkg/msg/Missing".to_owned()]);
        let relative: Vec<String> = looked
            .iter()
            .map(|path| {
                let (root, rest) = if let Ok(rest) = path.strip_prefix(install.path()) {
                    ("INSTALL", rest)
                } else {
                    (
                        "PROJECT",
                        path.strip_prefix(project.path()).expect("under a root"),
                    )
                };
                format!("{root}/{}", rest.display())
            })
            .collect();
        expect![[r#"
            INSTALL/share/geometry_msgs/msg/Pose.msg
            INSTALL/share/pkg/msg/Missing.msg
            INSTALL/pkg/msg/Missing.msg
            PROJECT/share/pkg/msg/Missing.msg
            PROJECT/pkg/msg/Missing.msg
            INSTALL/share/geometry_msgs/msg/Point.msg
            INSTALL/share/geometry_msgs/msg/Quaternion.msg
            INSTALL/geometry_msgs/msg/Quaternion.msg
            PROJECT/share/geometry_msgs/msg/Quaternion.msg
            PROJECT/geometry_msgs/msg/Quaternion.msg
        "#]]
        .assert_eq(&(relative.join("\n") + "\n"));
        let pose = definitions.resolve("geometry_msgs/Pose").expect("resolves");
        assert_eq!(
            pose.fields[1].describe_type(),
            "geometry_msgs/msg/Quaternion"
        );
    }

    #[test]
    fn a_broken_file_in_a_root_is_reported_by_resolve() {
        let root = tempfile::tempdir().expect("temp dir");
        let folder = root.path().join("share/pkg/msg");
        std::fs::create_dir_all(&folder).expect("mkdir");
        std::fs::write(folder.join("Broken.msg"), "float64\n").expect("write");
        std::fs::write(
            folder.join("Huge.msg"),
            vec![b'#'; (MAX_MSG_FILE + 1) as usize],
        )
        .expect("write");
        let mut definitions = Definitions::new();
        definitions
            .add_msg("pkg/Top", "Broken a\nHuge b\n")
            .expect("reads");
        definitions.load_from_roots(&[root.path().to_owned()]);
        let error = definitions.resolve("pkg/Top").expect_err("broken");
        assert!(
            error.to_string().starts_with("line 1 of the definition of pkg/msg/Broken: expected a field name after `float64` (in "),
            "{error}"
        );
        let error = definitions.resolve("pkg/Huge").expect_err("huge");
        assert!(
            error
                .message
                .ends_with("larger than 1024 KiB, too large for a message definition"),
            "{error}"
        );
    }
}
