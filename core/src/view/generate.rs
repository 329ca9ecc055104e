//! The files of `[codegen]` as `srtr codegen` writes them now (SPEC §9):
//! what the editor's "Generate code" writes. Plain data out (each file's
//! text now and what it becomes); the server turns it into an edit.

use std::path::Path;

use super::ProjectView;
use super::repair::GeneratedCode;
use crate::codegen;
use crate::source_file;

/// Why nothing can be generated, as the editor says it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum GenerateRefusal {
    ProjectHasErrors,
    /// The project has no `[codegen]` section.
    NoCodegen,
    /// The machine cannot be read, or has errors.
    Machine(String),
    /// Every file that cannot be generated or read, each said in full.
    Files(Vec<String>),
}

impl std::fmt::Display for GenerateRefusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            GenerateRefusal::ProjectHasErrors => write!(f, "the project file has errors"),
            GenerateRefusal::NoCodegen => write!(
                f,
                "the project names no generated files: add a `[codegen]` section to `{}` \
                 (`cpp = \"…hpp\"`, `python = \"…py\"`)",
                crate::project::FILE_NAME
            ),
            GenerateRefusal::Machine(why) => write!(f, "{why}"),
            GenerateRefusal::Files(problems) => write!(f, "{}", problems.join("; ")),
        }
    }
}

/// Every file of the project's `[codegen]` whose content is not what
/// `srtr codegen` writes now for the view's machine (the editor's text
/// when it is open), in the section's order; a file that does not exist
/// has `old: None`. Empty when every file is current. Blocking: it reads
/// the generated files (and the machine when it is not open).
pub fn stale_files(view: &ProjectView) -> Result<Vec<GeneratedCode>, GenerateRefusal> {
    let project = view
        .host()
        .project()
        .ok_or(GenerateRefusal::ProjectHasErrors)?;
    if project.codegen.is_empty() {
        return Err(GenerateRefusal::NoCodegen);
    }
    let machine = view
        .machine_or_why()
        .as_ref()
        .map_err(|why| GenerateRefusal::Machine(format!("cannot read the machine: {why}")))?;
    let (runnable, _) = machine
        .runnable()
        .ok_or_else(|| GenerateRefusal::Machine("the machine has errors; fix them first".into()))?;
    let directory = project.path.parent().unwrap_or(Path::new(""));
    let shown = |path: &Path| {
        path.strip_prefix(directory)
            .unwrap_or(path)
            .display()
            .to_string()
    };
    let mut stale = Vec::new();
    let mut problems = Vec::new();
    for (file, code) in codegen::project_files(project, runnable, machine.text()) {
        let new = match code {
            Ok(code) => code,
            Err(error) => {
                problems.push(format!(
                    "cannot generate `{}` from {}: {error}",
                    shown(&file.path),
                    shown(&project.machine)
                ));
                continue;
            }
        };
        let old = match source_file::read_text(&file.path, source_file::Kind::Generated) {
            Ok(old) if old == new => continue,
            Ok(old) => Some(old),
            Err(error) if error.kind() == std::io::ErrorKind::NotFound => None,
            Err(error) => {
                problems.push(format!("cannot read `{}`: {error}", shown(&file.path)));
                continue;
            }
        };
        stale.push(GeneratedCode {
            path: file.path.clone(),
            lang: file.lang,
            old,
            new,
        });
    }
    if problems.is_empty() {
        Ok(stale)
    } else {
        Err(GenerateRefusal::Files(problems))
    }
}
