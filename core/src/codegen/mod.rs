//! Code generation (SPEC §9): the machine's transition function as a C++17
//! header ([`cpp`]) or a Python module ([`python`]) that behaves exactly as
//! [`crate::eval`] does: the same f64 operations in the same order, the
//! same builtins, the same run-time errors.
//!
//! Each generator is one pass over the checked [`Machine`], writing text.
//! Neither reads nor writes a file: the caller gives the machine's file name,
//! its text (for the hash in the header comment) and the ROS names of
//! `[deploy.names]`, and writes the result where it wants. Names that the
//! target language cannot take as they are (a parameter called `new` in
//! C++, `lambda` in Python) are refused with a [`CodegenError`] rather than
//! renamed, since the generated API is named after the machine.

use std::collections::BTreeMap;
use std::fmt;
use std::path::Path;

use crate::machine::Machine;
use crate::project::{GeneratedFile, Project};

mod cpp;
mod python;

pub use cpp::cpp;
pub use python::python;

/// What the generated code says about where it came from, and the names it
/// gives the parameters on a ROS 2 node.
#[derive(Clone, Debug, Default)]
pub struct Source<'a> {
    /// The machine's file, as the header comment names it
    /// (`attacker.rsm`).
    pub file: &'a str,
    /// The machine's text, whose hash the header comment carries.
    pub text: &'a str,
    /// `[deploy.names]`: RSM parameter name → dotted ROS parameter name.
    /// Unlisted parameters keep their RSM name.
    pub ros_names: BTreeMap<String, String>,
}

impl<'a> Source<'a> {
    /// The source of the machine `text`, named `file` (its file name
    /// alone, so that what is generated does not depend on where srtr
    /// runs), with the ROS names of `project`'s `[deploy.names]`. Every
    /// front door generates through this, so that `srtr codegen`, `srtr
    /// repair --write` and `codegen-stale` agree byte for byte.
    pub fn of(file: &'a str, text: &'a str, project: Option<&Project>) -> Source<'a> {
        let ros_names = project
            .and_then(|p| p.deploy.as_ref())
            .map(|d| {
                d.names
                    .iter()
                    .map(|n| (n.param.clone(), n.ros.clone()))
                    .collect()
            })
            .unwrap_or_default();
        Source {
            file,
            text,
            ros_names,
        }
    }

    fn ros_name<'b>(&'b self, param: &'b str) -> &'b str {
        self.ros_names.get(param).map_or(param, String::as_str)
    }
}

/// The target languages.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Lang {
    Cpp,
    Python,
}

impl Lang {
    pub fn name(self) -> &'static str {
        match self {
            Lang::Cpp => "C++",
            Lang::Python => "Python",
        }
    }
}

/// `machine` as code in `lang`.
pub fn generate(
    lang: Lang,
    machine: &Machine,
    source: &Source<'_>,
) -> Result<String, CodegenError> {
    match lang {
        Lang::Cpp => cpp(machine, source),
        Lang::Python => python(machine, source),
    }
}

/// The name a generated file gives the machine's file: its file name.
pub fn file_name(machine_path: &Path) -> String {
    machine_path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// What `srtr codegen` writes now for each file of `project`'s
/// `[codegen]`, for the machine `text` (checked as `machine`).
pub fn project_files<'p>(
    project: &'p Project,
    machine: &Machine,
    text: &str,
) -> Vec<(&'p GeneratedFile, Result<String, CodegenError>)> {
    let file = file_name(&project.machine);
    let source = Source::of(&file, text, Some(project));
    project
        .codegen
        .iter()
        .map(|generated| (generated, generate(generated.lang, machine, &source)))
        .collect()
}

/// Why a machine cannot be written in a language: names that it reserves.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CodegenError {
    pub lang: Lang,
    /// Every name refused: what it names (`parameter`, `state`…) and the
    /// name, in the machine's order.
    pub names: Vec<(&'static str, String)>,
}

impl fmt::Display for CodegenError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let names: Vec<String> = self
            .names
            .iter()
            .map(|(kind, name)| format!("{kind} `{name}`"))
            .collect();
        write!(
            f,
            "{} reserves the name{} of {}; rename {} in the machine",
            self.lang.name(),
            if names.len() == 1 { "" } else { "s" },
            names.join(", "),
            if names.len() == 1 { "it" } else { "them" }
        )
    }
}

impl std::error::Error for CodegenError {}

/// The 64-bit FNV-1a hash of `text`: stable across versions and platforms,
/// and enough to tell that a generated file is not of this text.
pub fn fnv1a64(text: &str) -> u64 {
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    for byte in text.bytes() {
        hash ^= u64::from(byte);
        hash = hash.wrapping_mul(0x0100_0000_01b3);
    }
    hash
}

/// A finite f64 as a literal both C++ and Python read back as the same
/// double: the shortest round-trip digits, always with a `.` or an
/// exponent (`80.0`, `0.05235987755982988`, `1e-7`), so that C++ never
/// sees an integer. `None` for infinities and NaN, which need a name.
fn float_literal(x: f64) -> Option<String> {
    x.is_finite().then(|| format!("{x:?}"))
}

/// Every name the machine declares that `refused` says no to, with what
/// it names.
fn refused_names(
    machine: &Machine,
    refused: &dyn Fn(&str, &str) -> bool,
) -> Vec<(&'static str, String)> {
    let mut names = Vec::new();
    let mut push = |kind: &'static str, name: &str| {
        if refused(kind, name) {
            names.push((kind, name.to_owned()));
        }
    };
    push("machine", &machine.name);
    for state in &machine.states {
        push("state", &state.name);
    }
    for input in &machine.inputs {
        push("input", &input.name);
    }
    for var in &machine.vars {
        push("var", &var.name);
    }
    for param in &machine.params {
        push("parameter", &param.name);
    }
    names
}

/// A doc comment as lines for a comment of the generated code: each as
/// [`comment_text`] makes it.
fn doc_lines(docs: Option<&str>) -> Vec<String> {
    docs.map(|d| d.lines().map(comment_text).collect())
        .unwrap_or_default()
}

/// `text` made safe inside a one-line comment of either language: control
/// characters (a lone carriage return ends a line for Python and C++) as
/// spaces, and no backslash at the end (which would continue a C++
/// comment onto the next line of code).
fn comment_text(text: &str) -> String {
    let spaced: String = text
        .chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect();
    spaced
        .trim_end()
        .trim_end_matches('\\')
        .trim_end()
        .to_owned()
}

#[cfg(test)]
mod tests;
