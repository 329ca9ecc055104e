//! Deployed parameters (SPEC §6.1): a project's machine parameters bound to
//! the ROS 2 parameters file the robot loads, so that `srtr check` reports
//! where the two disagree (`param-drift`), `srtr repair --write` rewrites
//! both, and `srtr params --format ros2` writes such a file.
//!
//! The file is read as ROS 2's rcl reads it: the top level maps node names
//! to `ros__parameters`, a node name is the path of keys above
//! `ros__parameters` (`/ns/node`, `ns: { node: … }`, or the wildcard `/**`,
//! which applies to every node; a node's own section overrides a wildcard's
//! values), and a parameter's name is the path of keys below it joined by
//! dots, whether written as nested mappings or as a dotted key. Every
//! parameter of the machine that the file holds for the node is bound: the
//! ROS name is the one `[deploy.names]` gives, or the RSM name.
//!
//! [`ParamsFile`] is the file as read, [`bind`] matches it to a machine
//! ([`Binding`]), [`check`] gives the diagnostics of all three files, and
//! [`Binding::edits`] the bytes a repair rewrites: only those of the bound
//! scalars, so comments, order, quoting, flow mappings and line endings stay
//! as they are. Nothing here writes a file; [`ParamsFile::read`] is the one
//! function that reads one.

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

use crate::diagnostic::{Code, Diagnostic};
use crate::machine::{Machine, ParamId};
use crate::number::format_number;
use crate::project::Project;
use crate::span::{LineCol, LineIndex, Span, TextEdit};
use crate::yaml::{self, Node, Scalar};

pub use crate::project::{Deploy, DeployName};

/// Which file a [`DeployError`] or a diagnostic is in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Place {
    /// `srtr.toml`, at `[deploy]`.
    Project,
    /// The parameters file.
    Parameters,
}

/// Something wrong with the deployed parameters: in which file, where, and
/// what was expected.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DeployError {
    pub place: Place,
    /// The file `place` names.
    pub path: PathBuf,
    pub span: Option<Span>,
    /// Where `span` starts, 1-based.
    pub line_col: Option<LineCol>,
    pub message: String,
}

impl fmt::Display for DeployError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line_col {
            Some(LineCol { line, column }) => {
                write!(
                    f,
                    "{}:{line}:{column}: {}",
                    self.path.display(),
                    self.message
                )
            }
            None => write!(f, "{}: {}", self.path.display(), self.message),
        }
    }
}

impl std::error::Error for DeployError {}

/// A ROS 2 parameters file as read: its text, which spans point into, and
/// its tree or why it has none.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamsFile {
    pub path: PathBuf,
    /// Empty when the file cannot be read.
    pub source: String,
    tree: Result<Option<Node>, DeployError>,
}

impl ParamsFile {
    /// Reads and parses the file at `path`.
    pub fn read(path: &Path) -> ParamsFile {
        match crate::source_file::read_text(path, crate::source_file::Kind::Parameters) {
            Ok(text) => ParamsFile::parse(path, text),
            Err(error) => ParamsFile {
                path: path.to_owned(),
                source: String::new(),
                tree: Err(DeployError {
                    place: Place::Project,
                    path: path.to_owned(),
                    span: None,
                    line_col: None,
                    message: format!("cannot read the parameters file: {error}"),
                }),
            },
        }
    }

    /// Parses `text`, the contents of the file at `path` (the editor's
    /// version, for the server).
    pub fn parse(path: &Path, text: String) -> ParamsFile {
        let tree = yaml::parse(&text).map_err(|error| DeployError {
            place: Place::Parameters,
            path: path.to_owned(),
            span: Some(error.span),
            line_col: Some(error.line_col),
            message: error.message,
        });
        ParamsFile {
            path: path.to_owned(),
            source: text,
            tree,
        }
    }
}

/// One machine parameter bound to a value of the parameters file.
#[derive(Clone, Debug, PartialEq)]
pub struct Bound {
    pub param: ParamId,
    /// Its dotted ROS name.
    pub name: String,
    /// The value the robot loads.
    pub value: f64,
    /// The scalar it is written as.
    pub scalar: Scalar,
}

/// The machine's parameters that the file holds for the node, in
/// declaration order.
#[derive(Clone, Debug, PartialEq)]
pub struct Binding {
    pub bound: Vec<Bound>,
    /// Values bound, or left unbound, in a way the user should know of:
    /// `param-wildcard` and `param-quoted` warnings in the parameters file.
    pub warnings: Vec<Diagnostic>,
}

/// A bound value that differs from the machine's constant.
#[derive(Clone, Debug, PartialEq)]
pub struct Drift {
    pub param: ParamId,
    /// The ROS name.
    pub name: String,
    /// The value in the parameters file.
    pub deployed: f64,
    /// The scalar it is written as there.
    pub scalar: Scalar,
    /// The value in the `.rsm`.
    pub machine: f64,
    /// The parameter's initializer in the `.rsm`.
    pub machine_span: Span,
}

/// What differs by more than this, relative to the larger magnitude, is
/// drift: an f64 printed and read back is the same number, a value typed
/// with fewer digits is not.
pub const DRIFT_TOLERANCE: f64 = 1e-12;

/// Whether `a` and `b` differ as [`DRIFT_TOLERANCE`] says.
pub fn drifts(a: f64, b: f64) -> bool {
    let scale = a.abs().max(b.abs());
    scale > 0.0 && (a - b).abs() / scale > DRIFT_TOLERANCE
}

/// The reader of one project's parameters file, for errors and positions.
struct Context<'a> {
    project: &'a Project,
    deploy: &'a Deploy,
    file: &'a ParamsFile,
    project_index: LineIndex,
    file_index: LineIndex,
}

impl Context<'_> {
    fn at_project(&self, span: Span, message: impl Into<String>) -> DeployError {
        DeployError {
            place: Place::Project,
            path: self.project.path.clone(),
            span: Some(span),
            line_col: Some(
                self.project_index
                    .line_col(&self.project.source, span.start),
            ),
            message: message.into(),
        }
    }

    fn at_file(&self, span: Span, message: impl Into<String>) -> DeployError {
        DeployError {
            place: Place::Parameters,
            path: self.file.path.clone(),
            span: Some(span),
            line_col: Some(self.file_index.line_col(&self.file.source, span.start)),
            message: message.into(),
        }
    }

    /// An error about the parameters file as a whole, with no place in it:
    /// a file that is not a parameters file at all is not quoted (it may be
    /// anything the project named, a secret included).
    fn at_whole_file(&self, message: impl Into<String>) -> DeployError {
        DeployError {
            place: Place::Parameters,
            path: self.file.path.clone(),
            span: None,
            line_col: None,
            message: message.into(),
        }
    }

    /// The parameters file as the project names it.
    fn file_name(&self) -> String {
        shown(self.project, &self.file.path)
    }
}

/// `path` relative to the project's folder, as `srtr.toml` writes paths.
fn shown(project: &Project, path: &Path) -> String {
    let directory = project.path.parent().unwrap_or(Path::new(""));
    path.strip_prefix(directory)
        .unwrap_or(path)
        .display()
        .to_string()
}

/// A node's section: the `ros__parameters` mapping under a node name.
struct Section<'t> {
    /// The fully qualified node name (`/ns/node`, `/**`).
    name: String,
    parameters: &'t yaml::Mapping,
}

/// A parameter of a section: its dotted name and its value.
struct Leaf<'t> {
    name: String,
    value: &'t Node,
}

/// Binds the parameters of `machine` to the values `file` holds for the
/// node of `project`'s `[deploy]`. Every error is reported (at least one):
/// a file that is not a ROS 2 parameters file, no section for the node, a
/// name of `[deploy.names]` that is not a parameter or that the file lacks,
/// a bound value that is not a number.
pub fn bind(
    project: &Project,
    machine: &Machine,
    file: &ParamsFile,
) -> Result<Binding, Vec<DeployError>> {
    let Some(deploy) = &project.deploy else {
        return Ok(Binding {
            bound: Vec::new(),
            warnings: Vec::new(),
        });
    };
    let cx = Context {
        project,
        deploy,
        file,
        project_index: LineIndex::new(&project.source),
        file_index: LineIndex::new(&file.source),
    };
    let params = parameters(&cx).map_err(|e| vec![e])?;
    let mut errors = Vec::new();
    for name in &deploy.names {
        if machine.param_named(&name.param).is_none() {
            let known: Vec<&str> = machine.params.iter().map(|p| p.name.as_str()).collect();
            let mut message = format!(
                "`{}` is not a parameter of `{}`; expected one of {}",
                name.param,
                machine.name,
                quoted(&known)
            );
            if let Some(similar) = crate::check::similar(&name.param, known.iter().copied()) {
                message += &format!("; did you mean `{similar}`?");
            }
            errors.push(cx.at_project(name.param_span, message));
        }
    }
    let mut bound = Vec::new();
    let mut warnings = Vec::new();
    let node_is_wildcard = deploy.node.contains('*');
    for (i, param) in machine.params.iter().enumerate() {
        let listed = deploy.names.iter().find(|n| n.param == param.name);
        let ros = listed.map_or(param.name.as_str(), |n| n.ros.as_str());
        let Some((value, section)) = params.get(ros) else {
            if let Some(listed) = listed {
                errors.push(cx.at_project(listed.ros_span, missing(&cx, ros, &params)));
            }
            continue;
        };
        if let Some((scalar, how)) = string_scalar(value) {
            // ROS hands the node a string: not the machine's number, so not
            // bound (never drift, never rewritten), but most likely a slip.
            warnings.push(
                Diagnostic::warning(
                    Code::ParamQuoted,
                    scalar.span,
                    format!(
                        "`{ros}` is the string \"{}\" ({how}), which ROS loads as a string, not a \
                         number: it is not bound to the parameter `{}` of `{}`, and repairs \
                         do not rewrite it",
                        scalar.value, param.name, machine.name
                    ),
                )
                .with_note(format!(
                    "write it plain (`{}`) to bind it; a node that declares `{ros}` a double \
                     rejects a string",
                    scalar.value.trim()
                )),
            );
            continue;
        }
        match number(value) {
            Ok((number, _, scalar)) => {
                if section.contains('*') && !node_is_wildcard {
                    warnings.push(
                        Diagnostic::warning(
                            Code::ParamWildcard,
                            scalar.span,
                            format!(
                                "`{ros}` of node `{}` is found only under `{section}`, which applies \
                                 to every node it matches: `srtr repair --write` rewrites it for all \
                                 of them",
                                deploy.node
                            ),
                        )
                        .with_note(format!(
                            "to change `{ros}` for this node alone, give it in the node's own \
                             section (`{}: {{ros__parameters: …}}`), whose values win over `{section}`'s",
                            qualified(&[deploy.node.as_str()])
                        )),
                    );
                }
                bound.push(Bound {
                    param: ParamId(i as u32),
                    name: ros.to_owned(),
                    value: number,
                    scalar: scalar.clone(),
                });
            }
            Err(found) => {
                errors.push(cx.at_file(
                    value.span(),
                    format!(
                        "`{ros}` is {found}, not a finite number; it is bound to the parameter \
                         `{}` of `{}`",
                        param.name, machine.name
                    ),
                ));
            }
        }
    }
    if errors.is_empty() {
        Ok(Binding { bound, warnings })
    } else {
        errors.sort_by_key(|e| (e.place == Place::Parameters, e.span.map(|s| s.start)));
        Err(errors)
    }
}

/// Why `ros`, which `[deploy.names]` names, is not in the file: with the
/// closest parameter the node has.
fn missing(cx: &Context<'_>, ros: &str, params: &BTreeMap<String, (&Node, String)>) -> String {
    let node = &cx.deploy.node;
    let mut message = format!(
        "`{ros}` is not a parameter of node `{node}` in {}",
        cx.file_name()
    );
    let names: Vec<&str> = params.keys().map(String::as_str).collect();
    if let Some(similar) = crate::check::similar(ros, names.iter().copied()) {
        message += &format!("; did you mean `{similar}`?");
    } else if names.is_empty() {
        message += "; it has no parameters for the node";
    } else {
        let shown: Vec<&str> = names.iter().copied().take(8).collect();
        message += &format!(
            "; it has {}{}",
            quoted(&shown),
            if names.len() > 8 { ", …" } else { "" }
        );
    }
    message
}

/// How ROS 2 loads a scalar parameter value (rcl's YAML reader): a plain
/// integer (`80`) as an integer, a plain decimal (`80.0`, `1e-3`) as a
/// double, a quoted value or one tagged `!!str` as a string whatever its
/// text, `!!int` and `!!float` as they say.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RosType {
    Integer,
    Double,
}

/// The value of a node parameter as a number and the type ROS loads it
/// as, or what it is instead (for the error: "the string \"2.0\"", "`true`").
/// Booleans, names, `.inf` and `.nan` are not numbers; neither is a quoted
/// `"2.0"`, which ROS loads as a string.
fn number(node: &Node) -> Result<(f64, RosType, &Scalar), String> {
    let Node::Scalar(scalar) = node else {
        return Err(node.kind().to_owned());
    };
    scalar_number(scalar).map(|(value, ty)| (value, ty, scalar))
}

/// A scalar that ROS loads as a string whatever its text: quoted, or
/// tagged `!!str`; with how it says so.
fn as_string(scalar: &Scalar) -> Option<&'static str> {
    match &scalar.tag {
        Some(yaml::CoreTag::Str) => Some("tagged `!!str`"),
        Some(_) => None,
        None if scalar.style.is_quoted() => Some("quoted"),
        None => None,
    }
}

/// `node` if it is a scalar that reads as a number but that ROS loads as
/// a string (`"2.0"`, `!!str 2.0`), with how it says so.
fn string_scalar(node: &Node) -> Option<(&Scalar, &'static str)> {
    let Node::Scalar(scalar) = node else {
        return None;
    };
    let how = as_string(scalar)?;
    let plain = Scalar {
        tag: None,
        style: yaml::Style::Plain,
        ..scalar.clone()
    };
    scalar_number(&plain).is_ok().then_some((scalar, how))
}

/// [`number`] of a scalar.
fn scalar_number(scalar: &Scalar) -> Result<(f64, RosType), String> {
    let text = scalar.value.trim();
    if let Some(how) = as_string(scalar) {
        return Err(format!(
            "the string \"{}\" ({how}, so ROS loads it as a string, not a number; \
             write it plain to make it one)",
            scalar.value
        ));
    }
    let found = || {
        if scalar.value.is_empty() {
            "empty".to_owned()
        } else {
            format!("`{}`", scalar.value)
        }
    };
    if !matches!(scalar.style, yaml::Style::Plain) {
        return Err(found());
    }
    let digits = text.strip_prefix(['-', '+']).unwrap_or(text);
    let integer_text = !digits.is_empty() && digits.chars().all(|c| c.is_ascii_digit());
    let decimal = digits.starts_with(|c: char| c.is_ascii_digit() || c == '.')
        && digits
            .chars()
            .all(|c| c.is_ascii_digit() || matches!(c, '.' | 'e' | 'E' | '-' | '+'));
    let ty = match &scalar.tag {
        Some(yaml::CoreTag::Int) => RosType::Integer,
        Some(yaml::CoreTag::Float) => RosType::Double,
        Some(yaml::CoreTag::Bool | yaml::CoreTag::Str) => return Err(found()),
        Some(yaml::CoreTag::Other(tag)) => return Err(format!("{} tagged `{tag}`", found())),
        None if integer_text => RosType::Integer,
        None => RosType::Double,
    };
    if !decimal || (ty == RosType::Integer && !integer_text) {
        return Err(found());
    }
    match text.parse::<f64>() {
        Ok(value) if value.is_finite() => Ok((value, ty)),
        _ => Err(found()),
    }
}

/// The type ROS loads the bound scalar `scalar` as.
pub fn ros_type(scalar: &Scalar) -> RosType {
    scalar_number(scalar).map_or(RosType::Double, |(_, ty)| ty)
}

/// Whether `value` can be written into a parameter that ROS loads as `ty`:
/// any finite number into a double, a whole number of at most 2^53 in
/// magnitude (so that its f64 is exact) into an integer.
fn fits(value: f64, ty: RosType) -> bool {
    value.is_finite()
        && match ty {
            RosType::Double => true,
            RosType::Integer => value.fract() == 0.0 && value.abs() <= 9_007_199_254_740_992.0,
        }
}

/// The parameters the file holds for the node, by dotted name: the
/// wildcard sections' first, then the node's own, a later value replacing
/// an earlier one of the same name (as rclcpp applies them).
/// With each value, the name of the section it comes from.
fn parameters<'t>(cx: &Context<'t>) -> Result<BTreeMap<String, (&'t Node, String)>, DeployError> {
    let expected = "a ROS 2 parameters file: node names mapping to `ros__parameters` \
                    (`attacker: {ros__parameters: {max_dist: 80.0}}`)";
    let root = match &cx.file.tree {
        Err(error) => return Err(error.clone()),
        Ok(None) => {
            return Err(cx.at_file(
                Span::empty(0),
                format!("the file holds no YAML document; expected {expected}"),
            ));
        }
        Ok(Some(root)) => root,
    };
    let Node::Mapping(top) = root else {
        return Err(cx.at_whole_file(format!("expected {expected}, found {}", root.kind())));
    };
    let mut sections = Vec::new();
    collect_sections(cx, top, &mut Vec::new(), &mut sections)?;
    if sections.is_empty() {
        return Err(cx.at_whole_file(format!(
            "no `ros__parameters` under any node name; expected {expected}"
        )));
    }
    let wanted = qualified(&[cx.deploy.node.as_str()]);
    let applies = |name: &str| {
        if wanted.contains('*') {
            name == wanted
        } else {
            matches_node(name, &wanted)
        }
    };
    let mut chosen: Vec<&Section<'t>> = sections.iter().filter(|s| applies(&s.name)).collect();
    if chosen.is_empty() {
        let mut names: Vec<&str> = sections.iter().map(|s| s.name.as_str()).collect();
        names.dedup();
        let mut message = format!(
            "{} has no section for node `{}` ({wanted}); it has {}",
            cx.file_name(),
            cx.deploy.node,
            quoted(&names)
        );
        if let Some(similar) = similar_node(&wanted, &names) {
            message += &format!("; did you mean `node = \"{similar}\"`?");
        }
        return Err(cx.at_project(cx.deploy.node_span, message));
    }
    // Only wildcards for a node that the file has in another namespace
    // (`/**` and `/robot1/attacker` for `attacker`): the node the robot
    // runs is that one, and binding the wildcard's values alone would
    // check nothing of it.
    let own = chosen.iter().any(|s| !s.name.contains('*'));
    if !own && !wanted.contains('*') {
        let names: Vec<&str> = sections.iter().map(|s| s.name.as_str()).collect();
        if let Some(similar) = similar_node(&wanted, &names) {
            let wildcards: Vec<&str> = chosen.iter().map(|s| s.name.as_str()).collect();
            return Err(cx.at_project(
                cx.deploy.node_span,
                format!(
                    "{} has no section of node `{}` ({wanted}) of its own, only {} for every \
                     node; did you mean `node = \"{similar}\"`?",
                    cx.file_name(),
                    cx.deploy.node,
                    quoted(&wildcards)
                ),
            ));
        }
    }
    // Wildcards first, so that the node's own values win.
    chosen.sort_by_key(|s| !s.name.contains('*'));
    let mut params = BTreeMap::new();
    for section in chosen {
        let mut leaves = Vec::new();
        flatten(section.parameters, &mut Vec::new(), &mut leaves);
        for leaf in leaves {
            params.insert(leaf.name, (leaf.value, section.name.clone()));
        }
    }
    Ok(params)
}

/// The section most likely meant for the node `wanted` (fully qualified):
/// the one node of that name in another namespace (`/robot1/attacker` for
/// `/attacker`), else a name spelled alike. Wildcards are never suggested:
/// a wildcard's values already apply.
fn similar_node<'n>(wanted: &str, names: &[&'n str]) -> Option<&'n str> {
    let base = wanted.rsplit('/').next().unwrap_or(wanted);
    let concrete: Vec<&str> = names.iter().copied().filter(|n| !n.contains('*')).collect();
    let same_base: Vec<&str> = concrete
        .iter()
        .copied()
        .filter(|n| n.rsplit('/').next() == Some(base))
        .collect();
    match same_base.as_slice() {
        [only] => Some(only),
        [] => crate::check::similar(wanted, concrete.iter().copied()),
        // In several namespaces: which one is the user's to say.
        _ => None,
    }
}

/// Every `ros__parameters` mapping below `mapping`, whose keys so far are
/// `path`, with the node name they make.
fn collect_sections<'t>(
    cx: &Context<'t>,
    mapping: &'t yaml::Mapping,
    path: &mut Vec<&'t str>,
    out: &mut Vec<Section<'t>>,
) -> Result<(), DeployError> {
    for entry in &mapping.entries {
        let key = entry.key.value.as_str();
        if key == "ros__parameters" {
            if path.is_empty() {
                return Err(cx.at_file(
                    entry.key.span,
                    "`ros__parameters` at the top level; it belongs under a node name \
                     (`attacker: {ros__parameters: …}`, or `/**` for every node)",
                ));
            }
            let Node::Mapping(parameters) = &entry.value else {
                return Err(cx.at_file(
                    entry.value.span(),
                    format!(
                        "`ros__parameters` of node `{}` must be a mapping of parameter names \
                         to values, found {}",
                        qualified(path),
                        entry.value.kind()
                    ),
                ));
            };
            out.push(Section {
                name: qualified(path),
                parameters,
            });
            continue;
        }
        let Node::Mapping(inner) = &entry.value else {
            return Err(cx.at_file(
                entry.value.span(),
                format!(
                    "`{key}` is {}; expected a node name (or namespace) holding \
                     `ros__parameters`",
                    entry.value.kind()
                ),
            ));
        };
        path.push(key);
        collect_sections(cx, inner, path, out)?;
        path.pop();
    }
    Ok(())
}

/// The fully qualified node name of the keys `path`: joined by `/`, with
/// one leading `/` (rcl accepts `node`, `/node` and `ns: {node: …}` alike).
fn qualified(path: &[&str]) -> String {
    let parts: Vec<&str> = path
        .iter()
        .flat_map(|p| p.split('/'))
        .filter(|p| !p.is_empty())
        .collect();
    format!("/{}", parts.join("/"))
}

/// Whether the section name `pattern` applies to the node `name`: equal,
/// or a wildcard (`*` one name, `**` any number of them).
fn matches_node(pattern: &str, name: &str) -> bool {
    let pattern: Vec<&str> = pattern.split('/').filter(|p| !p.is_empty()).collect();
    let name: Vec<&str> = name.split('/').filter(|p| !p.is_empty()).collect();
    fn go(pattern: &[&str], name: &[&str]) -> bool {
        match pattern.split_first() {
            None => name.is_empty(),
            Some((&"**", rest)) => (0..=name.len()).any(|skip| go(rest, &name[skip..])),
            Some((first, rest)) => name
                .split_first()
                .is_some_and(|(n, others)| (*first == "*" || first == n) && go(rest, others)),
        }
    }
    go(&pattern, &name)
}

/// The parameters of `mapping`, whose keys so far are `path`: a mapping
/// nests (its keys join the name with dots), anything else is a value.
fn flatten<'t>(mapping: &'t yaml::Mapping, path: &mut Vec<&'t str>, out: &mut Vec<Leaf<'t>>) {
    for entry in &mapping.entries {
        path.push(&entry.key.value);
        match &entry.value {
            Node::Mapping(inner) => flatten(inner, path, out),
            value => out.push(Leaf {
                name: path.join("."),
                value,
            }),
        }
        path.pop();
    }
}

/// `` `a`, `b` ``.
fn quoted(names: &[&str]) -> String {
    let quoted: Vec<String> = names.iter().map(|n| format!("`{n}`")).collect();
    quoted.join(", ")
}

impl Drift {
    /// The edit of the parameters file that ends the drift by taking the
    /// machine's value, as a repair would write it; `None` when the scalar
    /// cannot be rewritten in place.
    pub fn file_edit(&self) -> Option<TextEdit> {
        if !fits(self.machine, ros_type(&self.scalar)) {
            return None;
        }
        Some(TextEdit {
            span: self.scalar.content?,
            new_text: yaml_number(self.machine, &self.scalar),
        })
    }

    /// The edit of the machine that ends the drift by taking the deployed
    /// value.
    pub fn machine_edit(&self) -> TextEdit {
        TextEdit {
            span: self.machine_span,
            new_text: format_number(self.deployed),
        }
    }
}

impl Binding {
    /// The bound value of `param`, if it is bound.
    pub fn get(&self, param: ParamId) -> Option<&Bound> {
        self.bound.iter().find(|b| b.param == param)
    }

    /// The bound values that differ from the machine's constants.
    pub fn drifts(&self, machine: &Machine) -> Vec<Drift> {
        self.bound
            .iter()
            .filter_map(|b| {
                let param = machine.params.get(b.param.index())?;
                drifts(b.value, param.value).then(|| Drift {
                    param: b.param,
                    name: b.name.clone(),
                    deployed: b.value,
                    scalar: b.scalar.clone(),
                    machine: param.value,
                    machine_span: param.value_span,
                })
            })
            .collect()
    }

    /// The edits of the parameters file that write `new_values` into the
    /// bound scalars, sorted: each replaces a scalar's content (inside its
    /// quotes, if quoted) with [`yaml_number`], and nothing else. Unbound
    /// parameters and values the file already holds make no edit; a bound
    /// scalar that cannot be rewritten in place is an error.
    pub fn edits(
        &self,
        file: &ParamsFile,
        new_values: &[(ParamId, f64)],
    ) -> Result<Vec<TextEdit>, DeployError> {
        let mut edits = Vec::new();
        for &(param, value) in new_values {
            let Some(bound) = self.get(param) else {
                continue;
            };
            if bound.value == value || !value.is_finite() {
                continue;
            }
            let at_scalar = |message: String| DeployError {
                place: Place::Parameters,
                path: file.path.clone(),
                span: Some(bound.scalar.span),
                line_col: Some(
                    LineIndex::new(&file.source).line_col(&file.source, bound.scalar.span.start),
                ),
                message,
            };
            let Some(content) = bound.scalar.content else {
                return Err(at_scalar(format!(
                    "cannot rewrite `{}` in place: write it on one line, plain or quoted",
                    bound.name
                )));
            };
            if !fits(value, ros_type(&bound.scalar)) {
                return Err(at_scalar(format!(
                    "cannot write {} into `{}`: it is written as the integer `{}`, so ROS \
                     loads it as an integer and a node that declares it so rejects a \
                     fraction; write it as `{}.0` (and declare it a double in the node) \
                     to let repairs change it",
                    format_number(value),
                    bound.name,
                    bound.scalar.value,
                    bound.scalar.value.trim(),
                )));
            }
            edits.push(TextEdit {
                span: content,
                new_text: yaml_number(value, &bound.scalar),
            });
        }
        edits.sort_by_key(|e| (e.span.start, e.span.end));
        Ok(edits)
    }
}

/// The text of `value` in place of the scalar `old`: the literal the `.rsm`
/// gets ([`format_number`]), with `.0` added when `old` was written as a
/// floating-point number and the literal would read as an integer, so that
/// ROS goes on loading a double (`80.0` → `81.0`, not `81`).
pub fn yaml_number(value: f64, old: &Scalar) -> String {
    let text = format_number(value);
    let was_float = old.value.contains(['.', 'e', 'E']);
    if was_float && !text.contains(['.', 'e', 'E']) {
        text + ".0"
    } else {
        text
    }
}

/// `value` as a ROS 2 double: always with a decimal point, and an
/// exponent with its sign (`2.0`, `1.0e-7`, `2.5e+20`), which every YAML
/// reader ROS uses takes for a floating-point number.
pub fn ros_double(value: f64) -> String {
    let text = format_number(value);
    match text.split_once('e') {
        Some((mantissa, exponent)) => {
            let mantissa = if mantissa.contains('.') {
                mantissa.to_owned()
            } else {
                format!("{mantissa}.0")
            };
            let exponent = if exponent.starts_with('-') {
                exponent.to_owned()
            } else {
                format!("+{exponent}")
            };
            format!("{mantissa}e{exponent}")
        }
        None if text.contains('.') => text,
        None => text + ".0",
    }
}

/// The machine's parameters as a ROS 2 parameters file for `node`, each
/// under its ROS name (`names`: RSM name to dotted name; the RSM name when
/// absent), dotted names nested as mappings, every value a double.
pub fn ros2_file(machine: &Machine, node: &str, names: &[DeployName]) -> String {
    /// A mapping being built: entries in order of first appearance.
    #[derive(Default)]
    struct Group(Vec<(String, Item)>);
    enum Item {
        Value(f64),
        Group(Group),
    }
    impl Group {
        fn insert(&mut self, path: &[&str], value: f64) {
            let Some((first, rest)) = path.split_first() else {
                return;
            };
            if rest.is_empty() {
                self.0.push(((*first).to_owned(), Item::Value(value)));
                return;
            }
            let existing = self.0.iter_mut().find(|(k, _)| k == first);
            match existing {
                Some((_, Item::Group(group))) => group.insert(rest, value),
                // A value of that name already: the rest as a dotted key.
                Some((_, Item::Value(_))) => self.0.push((path.join("."), Item::Value(value))),
                None => {
                    let mut group = Group::default();
                    group.insert(rest, value);
                    self.0.push(((*first).to_owned(), Item::Group(group)));
                }
            }
        }

        fn print(&self, depth: usize, out: &mut String) {
            for (key, item) in &self.0 {
                let pad = "  ".repeat(depth);
                match item {
                    Item::Value(value) => {
                        out.push_str(&format!("{pad}{}: {}\n", yaml_key(key), ros_double(*value)));
                    }
                    Item::Group(group) => {
                        out.push_str(&format!("{pad}{}:\n", yaml_key(key)));
                        group.print(depth + 1, out);
                    }
                }
            }
        }
    }
    let mut parameters = Group::default();
    for param in &machine.params {
        let ros = names
            .iter()
            .find(|n| n.param == param.name)
            .map_or(param.name.as_str(), |n| n.ros.as_str());
        let path: Vec<&str> = ros.split('.').collect();
        // A name whose group is already a value goes in whole.
        parameters.insert(&path, param.value);
    }
    let mut out = format!("{}:\n  ros__parameters:\n", yaml_key(node));
    parameters.print(2, &mut out);
    out
}

/// `key` as a YAML mapping key: plain when that reads back as the same
/// string, double-quoted otherwise.
fn yaml_key(key: &str) -> String {
    let plain = !key.is_empty()
        && key
            .chars()
            .all(|c| c.is_alphanumeric() || matches!(c, '_' | '/' | '*' | '.' | '~' | '-'))
        && !key.starts_with(['*', '-', '~'])
        && !matches!(
            key.to_ascii_lowercase().as_str(),
            "true" | "false" | "yes" | "no" | "on" | "off" | "null"
        )
        && key.parse::<f64>().is_err();
    if plain {
        key.to_owned()
    } else {
        format!("{key:?}")
    }
}

/// The diagnostics of a project's deployed parameters, each in its file.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Check {
    /// At `[deploy]` in `srtr.toml`.
    pub project: Vec<Diagnostic>,
    /// In the parameters file.
    pub file: Vec<Diagnostic>,
    /// At the machine's parameters (drift).
    pub machine: Vec<Diagnostic>,
    /// The bound values that differ, for quick fixes.
    pub drifts: Vec<Drift>,
}

/// Checks `file` against `machine` (with its text `machine_source`, whose
/// file is `project.machine`): every problem of the file or of
/// `[deploy.names]` as an `invalid-project` error where it is, every
/// drift as a `param-drift` error at both places, and the binding's
/// `param-wildcard` and `param-quoted` warnings at their values. Without a runnable
/// machine only the file itself is checked.
pub fn check(project: &Project, file: &ParamsFile, machine: Option<(&Machine, &str)>) -> Check {
    let mut out = Check::default();
    let Some(deploy) = &project.deploy else {
        return out;
    };
    let result = match machine {
        Some((machine, _)) => bind(project, machine, file),
        None => {
            let cx = Context {
                project,
                deploy,
                file,
                project_index: LineIndex::new(&project.source),
                file_index: LineIndex::new(&file.source),
            };
            parameters(&cx)
                .map(|_| Binding {
                    bound: Vec::new(),
                    warnings: Vec::new(),
                })
                .map_err(|e| vec![e])
        }
    };
    let binding = match result {
        Ok(binding) => binding,
        Err(errors) => {
            for error in errors {
                // A file that cannot be read, or that is no parameters file
                // at all, is blamed on `file = …`: its text is not quoted.
                let (list, span, message) = match (error.place, error.span) {
                    (Place::Project, span) => (
                        &mut out.project,
                        span.unwrap_or(deploy.file_span),
                        error.message,
                    ),
                    (Place::Parameters, Some(span)) => (&mut out.file, span, error.message),
                    (Place::Parameters, None) => (
                        &mut out.project,
                        deploy.file_span,
                        format!("{}: {}", shown(project, &file.path), error.message),
                    ),
                };
                list.push(Diagnostic::error(Code::InvalidProject, span, message));
            }
            return out;
        }
    };
    out.file.extend(binding.warnings.iter().cloned());
    let Some((machine, machine_source)) = machine else {
        return out;
    };
    let file_name = shown(project, &file.path);
    let machine_name = shown(project, &project.machine);
    let file_index = LineIndex::new(&file.source);
    let machine_index = LineIndex::new(machine_source);
    for drift in binding.drifts(machine) {
        let param = &machine.params[drift.param.index()].name;
        let ours = format_number(drift.machine);
        let theirs = &drift.scalar.value;
        let at_machine = machine_index.line_col(machine_source, drift.machine_span.start);
        let at_file = file_index.line_col(&file.source, drift.scalar.span.start);
        out.file.push(
            Diagnostic::error(
                Code::ParamDrift,
                drift.scalar.span,
                format!(
                    "deployed `{}` is {theirs}, but `{param}` is {ours} in {machine_name}:{}:{}",
                    drift.name, at_machine.line, at_machine.column
                ),
            )
            .with_span_label(format!("the machine has {ours}"))
            .with_note(
                "`srtr repair --write` keeps both in step; take one side's value to end the drift",
            ),
        );
        out.machine.push(
            Diagnostic::error(
                Code::ParamDrift,
                drift.machine_span,
                format!(
                    "`{param}` is {ours}, but the deployed `{}` is {theirs} in {file_name}:{}:{}",
                    drift.name, at_file.line, at_file.column
                ),
            )
            .with_span_label(format!("the robot loads {theirs}")),
        );
        out.drifts.push(drift);
    }
    out
}

#[cfg(test)]
mod tests;
