//! The repair's wiring, once for the CLI and the server: the corrections
//! bound to their elements, the options (the request's settings over the
//! project's `[repair]` over the editor's), the repair, the machine's
//! edits, and with `[deploy]` the parameters file's binding and edits
//! (SPEC §6.1), with the order the files are written in. The front doors
//! only present and apply the [`RepairPlan`]: the CLI writes it through
//! [`crate::edit::replace_files`], the server sends it as one edit.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

use super::ProjectView;
use crate::deploy::{self, DeployError, ParamsFile};
use crate::edit;
use crate::machine::{Machine, ParamId};
use crate::project::{Project, RepairSettings};
use crate::repair::{self, Options, Repair, RepairError, policy};
use crate::repairability::Repairabilities;
use crate::session::{Correction, ElementProblem, ImpactError, Opened, Session};
use crate::source_file;
use crate::span::{LineCol, LineIndex, TextEdit};

/// What a repair is asked with, besides the project's `[repair]`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RepairRequest {
    /// The request's own settings (the command line's), which win.
    pub settings: RepairSettings,
    /// The editor's, which the project's win over.
    pub editor: RepairSettings,
}

/// Why no plan was made.
#[derive(Debug)]
pub enum RepairRefusal {
    MachineHasErrors,
    ProjectHasErrors,
    NoCorrections,
    /// A correction whose element cannot be bound to the machine.
    Correction(Box<(Correction, ElementProblem)>),
    /// A kept timestep (`[[keep]]`, `--keep`) whose element cannot be read
    /// or bound.
    Keep(ImpactError),
    /// The machine fails on an element while the repair evaluates it.
    Solver(RepairError),
    Cancelled,
}

/// What a repair works on: the session (its corrections and traces), the
/// machine with its text and file, and the parameters file as it is to be
/// rewritten, if the project deploys to one.
#[derive(Clone, Copy, Debug)]
pub struct RepairInput<'a> {
    pub session: &'a Session,
    pub machine: &'a Machine,
    pub repairability: &'a Repairabilities,
    pub machine_path: &'a Path,
    pub source: &'a str,
    pub params: Option<&'a ParamsFile>,
}

impl<'a> RepairInput<'a> {
    /// A PATH as the command line opened it (its `--trace`s and
    /// `--correct`s included), with the parameters file on disk.
    pub fn opened(
        opened: &'a Opened,
        machine: &'a Machine,
        repairability: &'a Repairabilities,
    ) -> RepairInput<'a> {
        RepairInput {
            session: &opened.session,
            machine,
            repairability,
            machine_path: &opened.machine_path,
            source: &opened.source,
            params: opened.session.deployed(),
        }
    }
}

/// A repair and what it changes.
#[derive(Debug)]
pub struct RepairPlan<'a> {
    pub repair: Repair,
    pub options: Options,
    /// The corrections, in the order of the repair's outcomes.
    pub corrections: Vec<Correction>,
    /// The changed parameters and their new values.
    pub new_values: Vec<(ParamId, f64)>,
    /// The machine's file, its text, and the edits of its constants.
    pub machine: FileEdits<'a>,
    /// The parameters file of `[deploy]` with the machine's new values, or
    /// every problem binding it; `None` without `[deploy]`.
    pub deployed: Option<Result<DeployedEdits<'a>, Vec<DeployError>>>,
    /// The files of `[codegen]` generated again from the repaired machine
    /// (SPEC §9); only those whose content changes. A file that cannot be
    /// read, or a machine the language cannot take, is left out: `srtr
    /// check` reports it.
    pub generated: Vec<GeneratedCode>,
}

/// One file of `[codegen]` as it is and as the repair regenerates it.
#[derive(Clone, Debug, PartialEq)]
pub struct GeneratedCode {
    pub path: std::path::PathBuf,
    pub lang: crate::codegen::Lang,
    /// Its text now; `None` when it does not exist yet.
    pub old: Option<String>,
    pub new: String,
}

/// Edits of one file's text.
#[derive(Clone, Debug)]
pub struct FileEdits<'a> {
    pub path: &'a Path,
    /// The text the edits' spans point into.
    pub source: &'a str,
    pub edits: Vec<TextEdit>,
}

impl FileEdits<'_> {
    /// The file's text with the edits applied.
    pub fn new_text(&self) -> String {
        edit::apply(self.source, &self.edits)
    }
}

/// The parameters file rewritten with the machine's new values.
#[derive(Clone, Debug)]
pub struct DeployedEdits<'a> {
    pub file: FileEdits<'a>,
    /// The bound values that change, in the order of the changes.
    pub values: Vec<DeployedValue>,
}

/// One bound value of the parameters file that a repair rewrites.
#[derive(Clone, Debug, PartialEq)]
pub struct DeployedValue {
    pub param: ParamId,
    /// The ROS parameter name.
    pub name: String,
    /// As written in the file, and as it is rewritten.
    pub old: String,
    pub new: String,
    /// Where the scalar is.
    pub at: LineCol,
}

impl<'a> RepairPlan<'a> {
    /// The files to write, in the order to write them: the robot's
    /// parameters file first and the machine last, so that a run that
    /// stops between the two leaves the `.rsm` unrepaired, which
    /// `srtr check` reports as drift, rather than a repaired machine the
    /// robot does not run. Files without edits are left out. The
    /// parameters file's problems, when it cannot take the repair.
    pub fn write_order(&self) -> Result<Vec<&FileEdits<'a>>, &[DeployError]> {
        let mut files = Vec::new();
        match &self.deployed {
            Some(Err(errors)) => return Err(errors),
            Some(Ok(deployed)) if !deployed.file.edits.is_empty() => files.push(&deployed.file),
            _ => {}
        }
        if !self.machine.edits.is_empty() {
            files.push(&self.machine);
        }
        Ok(files)
    }
}

/// Repairs `input` from its session's corrections. Blocking (it runs the
/// solver); stops early when `cancel` is set, and is then
/// [`RepairRefusal::Cancelled`].
pub fn repair<'a>(
    input: RepairInput<'a>,
    request: RepairRequest,
    cancel: Option<&AtomicBool>,
) -> Result<RepairPlan<'a>, RepairRefusal> {
    let RepairInput {
        session,
        machine,
        repairability,
        machine_path,
        source,
        params,
    } = input;
    let corrections = session.corrections(machine);
    if corrections.is_empty() {
        return Err(RepairRefusal::NoCorrections);
    }
    let inputs = session
        .correction_inputs(machine)
        .map_err(RepairRefusal::Correction)?;
    let keeps = session.keep_inputs(machine).map_err(RepairRefusal::Keep)?;
    let project = session.project().map(|p| p.repair);
    let options = policy::options(request.settings, project, request.editor);
    let outcome = repair::repair_keeping(machine, repairability, &inputs, &keeps, &options, cancel)
        .map_err(RepairRefusal::Solver)?;
    if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
        return Err(RepairRefusal::Cancelled);
    }
    let new_values: Vec<(ParamId, f64)> =
        outcome.changes.iter().map(|c| (c.param, c.new)).collect();
    let deployed = match (session.project(), params) {
        (Some(project), Some(file)) => Some(deployed(project, machine, file, &new_values)),
        _ => None,
    };
    let machine_edits = FileEdits {
        path: machine_path,
        source,
        edits: edit::param_edits(machine, &new_values),
    };
    let generated = match session.project() {
        Some(project) if !machine_edits.edits.is_empty() => {
            regenerated(project, &machine_edits.new_text())
        }
        _ => Vec::new(),
    };
    Ok(RepairPlan {
        machine: machine_edits,
        generated,
        repair: outcome,
        options,
        corrections,
        new_values,
        deployed,
    })
}

/// The files of `project`'s `[codegen]` whose content changes for the
/// machine `text` (the repaired one). Reads each file.
fn regenerated(project: &Project, text: &str) -> Vec<GeneratedCode> {
    if project.codegen.is_empty() {
        return Vec::new();
    }
    let analysis = crate::analyze(text);
    let Some(machine) = analysis.runnable() else {
        return Vec::new();
    };
    crate::codegen::project_files(project, machine, text)
        .into_iter()
        .filter_map(|(file, code)| {
            let new = code.ok()?;
            let old = match source_file::read_text(&file.path, source_file::Kind::Generated) {
                Ok(old) if old == new => return None,
                Ok(old) => Some(old),
                Err(error) if error.kind() == std::io::ErrorKind::NotFound => None,
                Err(_) => return None,
            };
            Some(GeneratedCode {
                path: file.path.clone(),
                lang: file.lang,
                old,
                new,
            })
        })
        .collect()
}

/// `file` bound to `machine` and rewritten with `new_values`.
fn deployed<'a>(
    project: &Project,
    machine: &Machine,
    file: &'a ParamsFile,
    new_values: &[(ParamId, f64)],
) -> Result<DeployedEdits<'a>, Vec<DeployError>> {
    let binding = deploy::bind(project, machine, file)?;
    let edits = binding.edits(file, new_values).map_err(|e| vec![e])?;
    let index = LineIndex::new(&file.source);
    let values = edits
        .iter()
        .filter_map(|edit| {
            let bound = binding
                .bound
                .iter()
                .find(|b| b.scalar.content == Some(edit.span))?;
            Some(DeployedValue {
                param: bound.param,
                name: bound.name.clone(),
                old: bound.scalar.value.clone(),
                new: edit.new_text.clone(),
                at: index.line_col(&file.source, bound.scalar.span.start),
            })
        })
        .collect();
    Ok(DeployedEdits {
        file: FileEdits {
            path: &file.path,
            source: &file.source,
            edits,
        },
        values,
    })
}

impl ProjectView {
    /// [`repair`] of the view's machine from the project's corrections,
    /// with the parameters file as the view has it (the editor's text, if
    /// open).
    pub fn repair(
        &self,
        request: RepairRequest,
        cancel: Option<&AtomicBool>,
    ) -> Result<RepairPlan<'_>, RepairRefusal> {
        let machine = self.machine().ok_or(RepairRefusal::MachineHasErrors)?;
        let (runnable, repairability) =
            machine.runnable().ok_or(RepairRefusal::MachineHasErrors)?;
        let session = self.host.session().ok_or(RepairRefusal::ProjectHasErrors)?;
        let project = session.project().ok_or(RepairRefusal::ProjectHasErrors)?;
        let input = RepairInput {
            session,
            machine: runnable,
            repairability,
            machine_path: &project.machine,
            source: machine.text(),
            params: self.deploy().map(|d| &d.file),
        };
        repair(input, request, cancel)
    }
}
