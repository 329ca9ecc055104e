//! The project's diagnostics (SPEC §7), the one source for `srtr check` and
//! the server: the project file's problems, its corrections evaluated with
//! the machine's current parameters, and with `[deploy]` the parameters
//! file's problems and its drift from the machine (SPEC §6.1).

use std::path::{Path, PathBuf};

use super::ProjectView;
use crate::codegen;
use crate::diagnostic::{Code, Diagnostic};
use crate::machine::Machine;
use crate::project::Project;
use crate::source_file;
use crate::span::Span;

/// Everything a project says, by the file it is said in.
#[derive(Debug, Default)]
pub struct ProjectDiagnostics {
    /// On `srtr.toml`, sorted.
    pub project: Vec<Diagnostic>,
    /// On the machine's text (`param-drift`), to report with the `.rsm`'s
    /// own diagnostics, which are not repeated here.
    pub machine: Vec<Diagnostic>,
    /// The ROS 2 parameters file of `[deploy]`, when the project has one.
    pub deployed: Option<FileCheck>,
    /// The number of corrections evaluated.
    pub corrections: usize,
}

/// A file other than `srtr.toml` and the `.rsm` that a project reports on.
#[derive(Debug)]
pub struct FileCheck {
    pub path: PathBuf,
    /// Its text, which the spans point into.
    pub source: String,
    pub diagnostics: Vec<Diagnostic>,
}

impl ProjectView {
    /// The project's diagnostics against the view's machine. A machine with
    /// errors leaves the corrections unevaluated, and that is an error too
    /// (`unchecked-corrections`): the gate never passes what it did not
    /// check. Blocking: it may read the machine and reads one element per
    /// correction.
    pub fn project_diagnostics(&self) -> ProjectDiagnostics {
        let mut out = ProjectDiagnostics::default();
        let session = match &self.host.loaded {
            Ok(session) => session,
            Err(errors) => {
                out.project = errors
                    .iter()
                    .map(|error| invalid(error.span.unwrap_or_default(), error.message.clone()))
                    .collect();
                return out;
            }
        };
        let Some(project) = session.project() else {
            return out;
        };
        let deployed = |out: &mut ProjectDiagnostics| {
            let deploy = self.deploy()?;
            out.machine = deploy.check.machine.clone();
            out.deployed = Some(FileCheck {
                path: deploy.file.path.clone(),
                source: deploy.file.source.clone(),
                diagnostics: deploy.check.file.clone(),
            });
            Some(deploy.check.project.clone())
        };
        let machine = match self.machine_or_why() {
            Ok(machine) => machine,
            Err(error) => {
                // Nothing else is checked without the machine; the
                // parameters file alone still is.
                deployed(&mut out);
                out.project = vec![invalid(
                    project.machine_span,
                    format!(
                        "cannot read the machine `{}`: {error}",
                        project.machine.display()
                    ),
                )];
                return out;
            }
        };
        // The machine's own errors are reported on the .rsm file; without
        // a runnable machine only the traces are checked.
        let runnable = machine.analysis.runnable();
        let (mut diagnostics, count) = session.diagnostics(runnable);
        out.corrections = count;
        if let Some(more) = deployed(&mut out) {
            diagnostics.extend(more);
        }
        if let Some(runnable) = runnable {
            diagnostics.extend(generated(project, runnable, machine.text()));
        }
        diagnostics.sort_by_key(|d| (d.span.start, d.span.end));
        if runnable.is_none() {
            let directory = project.path.parent().unwrap_or(Path::new(""));
            let name = project
                .machine
                .strip_prefix(directory)
                .unwrap_or(&project.machine)
                .display();
            let pending = match project.corrections.len() {
                1 => "the 1 correction was".to_owned(),
                n => format!("the {n} corrections were"),
            };
            diagnostics.insert(
                0,
                Diagnostic::error(
                    Code::UncheckedCorrections,
                    project.machine_span,
                    format!("{pending} not checked: the machine `{name}` has errors"),
                ),
            );
        }
        out.project = diagnostics;
        out
    }
}

/// `codegen-stale` at each file of `[codegen]` that is not what `srtr
/// codegen` writes now (SPEC §9), on its entry in `srtr.toml`; a machine
/// the language cannot take is an `invalid-project` error there. Reads
/// each generated file.
fn generated(project: &Project, machine: &Machine, text: &str) -> Vec<Diagnostic> {
    let directory = project.path.parent().unwrap_or(Path::new(""));
    let shown = |path: &Path| {
        path.strip_prefix(directory)
            .unwrap_or(path)
            .display()
            .to_string()
    };
    let machine_name = shown(&project.machine);
    let mut out = Vec::new();
    for (file, code) in codegen::project_files(project, machine, text) {
        let name = shown(&file.path);
        let lang = match file.lang {
            codegen::Lang::Cpp => "cpp",
            codegen::Lang::Python => "python",
        };
        let regenerate = format!(
            "`srtr codegen {machine_name} --lang {lang} -o {name}` writes it, and `srtr repair \
             --write` keeps it in step"
        );
        let code = match code {
            Ok(code) => code,
            Err(error) => {
                out.push(invalid(
                    file.span,
                    format!("cannot generate `{name}` from {machine_name}: {error}"),
                ));
                continue;
            }
        };
        let message = match source_file::read_text(&file.path, source_file::Kind::Generated) {
            Ok(now) if now == code => continue,
            Ok(_) => format!(
                "`{name}` is not what `srtr codegen` writes for {machine_name} now: the robot \
                 would not run this machine"
            ),
            Err(error) if error.kind() == std::io::ErrorKind::NotFound => {
                format!("`{name}` does not exist: it is generated from {machine_name}")
            }
            Err(error) => format!("cannot read `{name}`: {error}"),
        };
        out.push(
            Diagnostic::error(Code::CodegenStale, file.span, message)
                .with_span_label("generated from the machine")
                .with_note(regenerate),
        );
    }
    out
}

fn invalid(span: Span, message: impl Into<String>) -> Diagnostic {
    Diagnostic::error(Code::InvalidProject, span, message)
}
