//! One view of a project, for `srtr check` and the editor alike (after
//! rust-analyzer's `AnalysisHost`/`Analysis`): a [`ProjectHost`] (the
//! project as last loaded, with its last good load) seen with one version
//! of its machine and of its parameters file. It answers the project's
//! diagnostics ([`ProjectView::project_diagnostics`]) and its repair
//! ([`ProjectView::repair`], a [`RepairPlan`] that each front door applies).
//!
//! The machine is an input: the editor's unsaved buffer, analysed already
//! ([`MachineInput::Open`]), or the file the project names, read and
//! analysed here on first use ([`MachineInput::Disk`]). The parameters file
//! is the editor's text when given, else the session's. Nothing here knows
//! of LSP or the terminal, and nothing is written: the CLI writes a plan
//! through [`crate::edit::replace_files`], the server sends it as an edit.

mod diagnostics;
pub mod generate;
mod host;
pub mod repair;

use std::fmt;
use std::sync::{Arc, OnceLock};

pub use diagnostics::{FileCheck, ProjectDiagnostics};
pub use generate::{GenerateRefusal, stale_files};
pub use host::{ProjectHost, Stamp, canonical, stamp};
pub use repair::{RepairPlan, RepairRefusal, RepairRequest};

use crate::check::{Analysis, analyze};
use crate::deploy::{self, ParamsFile};
use crate::machine::Machine;
use crate::repairability::{self, Repairabilities};
use crate::source_file::{self, Kind};

/// A text the view reads without copying it: the editor's document, or a
/// file's contents.
pub trait SourceText: fmt::Debug + Send + Sync {
    fn text(&self) -> &str;
}

impl SourceText for String {
    fn text(&self) -> &str {
        self
    }
}

/// A version of the machine, analysed.
#[derive(Clone, Debug)]
pub struct ViewMachine {
    pub source: Arc<dyn SourceText>,
    pub analysis: Arc<Analysis>,
    /// `None` when the machine has errors.
    pub repairability: Option<Arc<Repairabilities>>,
}

impl ViewMachine {
    /// `text` analysed.
    pub fn analyze(text: String) -> ViewMachine {
        let analysis = Arc::new(analyze(&text));
        let repairability = analysis
            .runnable()
            .map(|machine| Arc::new(repairability::analyze(machine)));
        ViewMachine {
            source: Arc::new(text),
            analysis,
            repairability,
        }
    }

    pub fn text(&self) -> &str {
        self.source.text()
    }

    /// The machine and its repairabilities, when it has no errors.
    pub fn runnable(&self) -> Option<(&Machine, &Repairabilities)> {
        Some((self.analysis.runnable()?, self.repairability.as_deref()?))
    }
}

/// Where the view's machine comes from.
#[derive(Clone, Debug)]
pub enum MachineInput {
    /// The editor's version, saved or not.
    Open(ViewMachine),
    /// The file the project names, read on first use.
    Disk,
}

/// The deployed parameters checked against the view's machine, with the
/// file as checked (the editor's text, if given), which spans point into.
#[derive(Clone, Debug)]
pub struct DeployCheck {
    pub check: deploy::Check,
    pub file: ParamsFile,
}

/// A project with one version of its machine and parameters file.
/// Cheap to make (`Arc` clones); what it computes it computes once.
#[derive(Debug)]
pub struct ProjectView {
    host: Arc<ProjectHost>,
    input: MachineInput,
    /// The editor's text of the parameters file, if it has it open.
    params: Option<Arc<dyn SourceText>>,
    machine: OnceLock<Result<ViewMachine, String>>,
    deploy: OnceLock<Option<Box<DeployCheck>>>,
}

impl ProjectView {
    pub fn new(
        host: Arc<ProjectHost>,
        input: MachineInput,
        params: Option<Arc<dyn SourceText>>,
    ) -> ProjectView {
        ProjectView {
            host,
            input,
            params,
            machine: OnceLock::new(),
            deploy: OnceLock::new(),
        }
    }

    pub fn host(&self) -> &Arc<ProjectHost> {
        &self.host
    }

    /// The machine: the one given, else the project's file read and
    /// analysed (once), or why it cannot be read. Blocking when it reads.
    pub fn machine_or_why(&self) -> &Result<ViewMachine, String> {
        self.machine.get_or_init(|| {
            if let MachineInput::Open(machine) = &self.input {
                return Ok(machine.clone());
            }
            let path = &self
                .host
                .project()
                .ok_or("the project file has errors")?
                .machine;
            let text = source_file::read_text(path, Kind::Machine).map_err(|e| e.to_string())?;
            Ok(ViewMachine::analyze(text))
        })
    }

    /// [`ProjectView::machine_or_why`], when there is a machine.
    pub fn machine(&self) -> Option<&ViewMachine> {
        self.machine_or_why().as_ref().ok()
    }

    pub fn runnable(&self) -> Option<(&Machine, &Repairabilities)> {
        self.machine()?.runnable()
    }

    /// The deployed parameters checked against the machine (the file alone
    /// while the machine has errors or cannot be read), once; `None`
    /// without `[deploy]`. Blocking: it may read the machine.
    pub fn deploy(&self) -> Option<&DeployCheck> {
        self.deploy
            .get_or_init(|| {
                let project = self.host.project()?;
                let read = self.host.params_file()?;
                let file = match &self.params {
                    Some(text) => ParamsFile::parse(&read.path, text.text().to_owned()),
                    None => read.clone(),
                };
                let machine = self
                    .machine()
                    .and_then(|m| Some((m.analysis.runnable()?, m.text())));
                Some(Box::new(DeployCheck {
                    check: deploy::check(project, &file, machine),
                    file,
                }))
            })
            .as_deref()
    }
}

#[cfg(test)]
mod tests;
