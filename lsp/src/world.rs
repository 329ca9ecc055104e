//! The server's state: open documents, the projects they belong to, and
//! the selected trace timestep of each project.
//!
//! What a project is lives in core: a [`ProjectEntry`] is core's
//! [`ProjectHost`] (session, stamps, last good load) with the version of
//! the editor's document it was read from, and a snapshot's
//! [`ProjectView`] is that host seen with the editor's machine and
//! parameters file; this file keeps documents, URIs and versions.
//!
//! Handlers never work on the state itself. A state-changing handler takes
//! the write lock, swaps in new `Arc`s and drops the lock; a read-only
//! handler takes a [`MachineSnapshot`] or [`ProjectSnapshot`] (cheap `Arc`
//! clones) under the read lock and drops the lock before doing any work.
//! Nothing here is held across an `.await`.

use std::collections::HashMap;
use std::ops::Deref;
use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

use srtr_core::check::{Analysis, analyze};
use srtr_core::ide::moment::{self, Moment, NoMoment};
use srtr_core::machine::Machine;
use srtr_core::project::RepairSettings;
use srtr_core::repair::{CostMode, Options, policy};
use srtr_core::repairability::Repairabilities;
use srtr_core::session::Session;
use srtr_core::source_file::{self, Kind as FileKind};
pub use srtr_core::view::{DeployCheck, Stamp, stamp};
use srtr_core::view::{MachineInput, ProjectHost, ProjectView, SourceText, ViewMachine};
use tower_lsp_server::ls_types::Uri;

use crate::capabilities::ClientSupport;
use crate::document::{Document, Kind};

/// A trace timestep: the selection of a project.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Selection {
    pub trace: String,
    pub t: u64,
}

/// One `srtr.toml` as the server last read it: core's [`ProjectHost`]
/// (its session, the files it reads with their stamps, its last good
/// load) and the version of the editor's document it was read from.
#[derive(Debug)]
pub struct ProjectEntry {
    pub host: Arc<ProjectHost>,
    /// The version of the open document `source` is, if it is one.
    pub version: Option<i32>,
}

impl Deref for ProjectEntry {
    type Target = ProjectHost;

    fn deref(&self) -> &ProjectHost {
        &self.host
    }
}

impl ProjectEntry {
    /// Reads (or takes) the project text and opens its traces, keeping the
    /// readers of `reuse` for traces that stay the same, and `previous`
    /// (the entry this one replaces) as the last good version while this
    /// one has errors. Blocking.
    pub fn load(
        path: &Path,
        text: Option<(String, i32)>,
        reuse: Option<&Session>,
        previous: Option<&ProjectEntry>,
    ) -> ProjectEntry {
        let version = text.as_ref().map(|(_, v)| *v);
        let mut host = ProjectHost::load(path, text.map(|(text, _)| text), reuse);
        host.keep_last_good(previous.map(|p| &p.host));
        ProjectEntry {
            host: Arc::new(host),
            version,
        }
    }
}

/// An open document's text, for core's view.
impl SourceText for Document {
    fn text(&self) -> &str {
        &self.text
    }
}

/// An open machine document as core's view takes it.
fn view_machine(doc: &Arc<Document>) -> ViewMachine {
    match &doc.machine {
        Some(syntax) => ViewMachine {
            source: doc.clone(),
            analysis: syntax.analysis.clone(),
            repairability: syntax.repairability.clone(),
        },
        None => ViewMachine::analyze(doc.text.clone()),
    }
}

/// `entry` seen with `machine` and the open parameters file, if any.
fn view(
    entry: &ProjectEntry,
    machine: MachineInput,
    deployed_doc: Option<&Arc<Document>>,
) -> ProjectView {
    let params = deployed_doc.map(|d| d.clone() as Arc<dyn SourceText>);
    ProjectView::new(entry.host.clone(), machine, params)
}

#[derive(Debug, Default)]
pub struct World {
    pub documents: HashMap<Uri, Arc<Document>>,
    /// By project file path.
    pub projects: HashMap<PathBuf, Arc<ProjectEntry>>,
    /// By project file path.
    pub selections: HashMap<PathBuf, Selection>,
    pub client: ClientSupport,
    /// The last semantic tokens sent, by document, for deltas.
    pub tokens: HashMap<Uri, (String, Vec<u32>)>,
    pub next_result_id: u64,
    /// The editor's repair settings; a project's `[repair]` wins over them.
    pub editor_repair: RepairSettings,
    /// The projects being reloaded, each with the reload asked for since
    /// it started, if any (whether that one must open the traces afresh):
    /// one runs at a time, and those asked for meanwhile become one.
    pub reloads: HashMap<PathBuf, Option<bool>>,
    /// For each project, a count of the diagnostics computations started:
    /// one that finishes after a later one started publishes nothing, so an
    /// older text's diagnostics never replace a newer one's.
    pub project_publishes: HashMap<PathBuf, u64>,
    /// Set by `shutdown`: no more requests to the client.
    pub shutting_down: bool,
    /// For each project, the parameters file whose diagnostics were last
    /// published, to clear them when `[deploy]` names another.
    pub deployed_published: HashMap<PathBuf, Uri>,
}

/// The editor's repair settings from `{ penalty, cost, timeoutMs }`
/// (`initializationOptions.repair`, or `srtr.repair` of the client's
/// settings). Values that are not valid are ignored, each with a message.
pub fn editor_repair(value: &serde_json::Value) -> (RepairSettings, Vec<String>) {
    let mut settings = RepairSettings::default();
    let mut problems = Vec::new();
    if let Some(penalty) = value.get("penalty").filter(|v| !v.is_null()) {
        match penalty.as_f64() {
            Some(h) if h > 0.0 && h.is_finite() => settings.penalty = Some(h),
            _ => problems.push(format!(
                "srtr.repair.penalty must be a positive number, not {penalty}"
            )),
        }
    }
    if let Some(cost) = value.get("cost").filter(|v| !v.is_null()) {
        match cost.as_str().map(str::parse::<CostMode>) {
            Some(Ok(mode)) => settings.cost = Some(mode),
            _ => problems.push(format!(
                "srtr.repair.cost must be \"absolute\", \"relative\" or \"range\", not {cost}"
            )),
        }
    }
    if let Some(timeout) = value.get("timeoutMs").filter(|v| !v.is_null()) {
        match timeout.as_u64() {
            Some(ms) if ms > 0 => settings.timeout_ms = Some(ms),
            _ => problems.push(format!(
                "srtr.repair.timeoutMs must be a positive integer, not {timeout}"
            )),
        }
    }
    (settings, problems)
}

/// A machine document with what surrounds it.
#[derive(Clone, Debug)]
pub struct MachineSnapshot {
    pub doc: Arc<Document>,
    pub project: Option<Arc<ProjectEntry>>,
    pub selection: Option<Selection>,
    /// The editor's repair settings.
    pub editor_repair: RepairSettings,
    /// The machine at the selection, computed on first use (after the lock
    /// is dropped: it reads the trace) and shared by every handler of the
    /// request.
    pub moment: OnceLock<Result<Moment, NoMoment>>,
    /// The project's parameters file when the editor has it open.
    pub deployed_doc: Option<Arc<Document>>,
    /// The project seen with this version of the machine, when there is a
    /// project.
    pub view: Option<Arc<ProjectView>>,
}

/// A project file with the machine it names.
#[derive(Clone, Debug)]
pub struct ProjectSnapshot {
    pub entry: Arc<ProjectEntry>,
    pub selection: Option<Selection>,
    /// The editor's repair settings.
    pub editor_repair: RepairSettings,
    /// The machine's document when the editor has it open.
    open_machine: Option<Arc<Document>>,
    /// The project's parameters file when the editor has it open.
    pub deployed_doc: Option<Arc<Document>>,
    /// The project seen with the editor's machine, else the file's (read
    /// on first use, off the lock).
    pub view: Arc<ProjectView>,
}

/// What a request works on, taken from the world under the read lock:
/// cheap `Arc` clones, no file read, nothing computed.
pub trait Snapshot: Sized + Send + 'static {
    /// The snapshot for the document `uri`; `None` when it is not open, or
    /// is not the kind of document the request is for.
    fn take(world: &World, uri: &Uri) -> Option<Self>;
}

impl Snapshot for Arc<Document> {
    fn take(world: &World, uri: &Uri) -> Option<Self> {
        world.document(uri)
    }
}

impl Snapshot for MachineSnapshot {
    fn take(world: &World, uri: &Uri) -> Option<Self> {
        world.machine_snapshot(uri)
    }
}

/// A machine, or a project file with its machine: what hover and code
/// lens answer on.
#[derive(Clone, Debug)]
pub enum FileSnapshot {
    Machine(Box<MachineSnapshot>),
    Project(ProjectSnapshot),
}

impl Snapshot for FileSnapshot {
    fn take(world: &World, uri: &Uri) -> Option<Self> {
        let doc = world.document(uri)?;
        match (doc.kind, &doc.path) {
            (Kind::Project, Some(path)) => world.project_snapshot(path).map(FileSnapshot::Project),
            _ => world
                .machine_snapshot(uri)
                .map(|snapshot| FileSnapshot::Machine(Box::new(snapshot))),
        }
    }
}

impl World {
    pub fn document(&self, uri: &Uri) -> Option<Arc<Document>> {
        self.documents.get(uri).cloned()
    }

    /// The project whose machine is `path` (canonical), among those loaded.
    pub fn project_of(&self, path: &Path) -> Option<Arc<ProjectEntry>> {
        self.projects.values().find(|p| p.is_for(path)).cloned()
    }

    pub fn machine_snapshot(&self, uri: &Uri) -> Option<MachineSnapshot> {
        let doc = self.document(uri)?;
        if doc.kind != Kind::Machine {
            return None;
        }
        let project = doc.canonical.as_deref().and_then(|p| self.project_of(p));
        let selection = project
            .as_ref()
            .and_then(|p| self.selections.get(&p.path).cloned());
        let deployed_doc = project.as_ref().and_then(|p| self.deployed_doc(p));
        let mut snapshot = MachineSnapshot::new(doc, project, deployed_doc);
        snapshot.selection = selection;
        snapshot.editor_repair = self.editor_repair;
        Some(snapshot)
    }

    /// The project file at `path` with the open document of its machine,
    /// if any. Reads nothing: the machine's file is read by
    /// [`ProjectSnapshot::machine`], after the lock is dropped.
    pub fn project_snapshot(&self, path: &Path) -> Option<ProjectSnapshot> {
        let entry = self.projects.get(path)?.clone();
        let open_machine = entry
            .machine
            .as_deref()
            .and_then(|machine| self.document_at(machine))
            .filter(|doc| doc.machine.is_some());
        let deployed_doc = self.deployed_doc(&entry);
        let machine = match &open_machine {
            Some(doc) => MachineInput::Open(view_machine(doc)),
            None => MachineInput::Disk,
        };
        Some(ProjectSnapshot {
            selection: self.selections.get(path).cloned(),
            editor_repair: self.editor_repair,
            view: Arc::new(view(&entry, machine, deployed_doc.as_ref())),
            deployed_doc,
            entry,
            open_machine,
        })
    }

    /// The open machines, and the machines of loaded projects that are not
    /// open (by path, to be read off the lock), each once.
    pub fn machines(&self) -> (Vec<Arc<Document>>, Vec<PathBuf>) {
        let mut open: Vec<Arc<Document>> = self
            .documents
            .values()
            .filter(|d| d.kind == Kind::Machine)
            .cloned()
            .collect();
        open.sort_by(|a, b| a.uri.as_str().cmp(b.uri.as_str()));
        let mut unopened: Vec<PathBuf> = self
            .projects
            .values()
            .filter_map(|p| Some((p.machine.as_deref()?, p.project()?.machine.clone())))
            .filter(|(canonical, _)| self.document_at(canonical).is_none())
            .map(|(_, path)| path)
            .collect();
        unopened.sort();
        unopened.dedup();
        (open, unopened)
    }

    /// The open document of `entry`'s parameters file, if any.
    fn deployed_doc(&self, entry: &ProjectEntry) -> Option<Arc<Document>> {
        self.document_at(entry.deployed.as_deref()?)
    }

    /// The project that deploys to the file at `canonical`, if one does.
    pub fn project_deploying_to(&self, canonical: &Path) -> Option<Arc<ProjectEntry>> {
        self.projects
            .values()
            .find(|p| p.deploys_to(canonical))
            .cloned()
    }

    /// The open document at `canonical` (a path with links resolved), if
    /// any.
    pub fn document_at(&self, canonical: &Path) -> Option<Arc<Document>> {
        self.documents
            .values()
            .find(|d| d.canonical.as_deref() == Some(canonical))
            .cloned()
    }

    pub fn next_result_id(&mut self) -> String {
        self.next_result_id += 1;
        self.next_result_id.to_string()
    }
}

impl MachineSnapshot {
    /// The machine document `doc` with its project and the project's open
    /// parameters file, no selection and the default repair settings.
    pub fn new(
        doc: Arc<Document>,
        project: Option<Arc<ProjectEntry>>,
        deployed_doc: Option<Arc<Document>>,
    ) -> MachineSnapshot {
        let view = project.as_ref().map(|p| {
            let machine = MachineInput::Open(view_machine(&doc));
            Arc::new(view(p, machine, deployed_doc.as_ref()))
        });
        MachineSnapshot {
            doc,
            project,
            selection: None,
            editor_repair: RepairSettings::default(),
            moment: OnceLock::new(),
            deployed_doc,
            view,
        }
    }

    pub fn analysis(&self) -> Option<&Analysis> {
        self.doc.machine.as_ref().map(|m| &*m.analysis)
    }

    pub fn runnable(&self) -> Option<(&Machine, &Repairabilities)> {
        let syntax = self.doc.machine.as_ref()?;
        Some((
            syntax.analysis.runnable()?,
            syntax.repairability.as_deref()?,
        ))
    }

    pub fn session(&self) -> Option<&Session> {
        self.project.as_ref()?.session()
    }

    /// The selected timestep, or the default one.
    pub fn selection(&self) -> Option<Selection> {
        if let Some(selection) = &self.selection {
            return Some(selection.clone());
        }
        let (machine, _) = self.runnable()?;
        let (trace, t) = self.session()?.default_selection(machine)?;
        Some(Selection { trace, t })
    }

    /// The machine at the selected timestep, computed once.
    pub fn moment(&self) -> Option<&Moment> {
        self.moment_or_why().as_ref().ok()
    }

    /// Why [`MachineSnapshot::moment`] is `None`, for the hover and lens.
    pub fn no_moment(&self) -> String {
        match self.moment_or_why() {
            Ok(_) => String::new(),
            Err(why) => why.to_string(),
        }
    }

    /// What a repair of this machine runs with: the project's `[repair]`,
    /// then the editor's settings. A margin is measured in its cost.
    pub fn repair_options(&self) -> Options {
        repair_options(self.session(), self.editor_repair)
    }

    /// The line a lens or status bar shows for the selected timestep
    /// ([`Moment::summary`], with the margin of the correction there).
    pub fn summary(&self) -> Option<String> {
        let (moment, (machine, repairability)) = (self.moment()?, self.runnable()?);
        let margin = moment.margin(machine, repairability, &self.repair_options());
        Some(moment.summary(machine, margin))
    }

    fn moment_or_why(&self) -> &Result<Moment, NoMoment> {
        self.moment.get_or_init(|| {
            let (machine, repairability) = self.runnable().ok_or(NoMoment::MachineHasErrors)?;
            let project = self.project.as_ref().ok_or(NoMoment::NoProject)?;
            let session = project
                .loaded
                .as_ref()
                .map_err(|errors| NoMoment::ProjectHasErrors {
                    count: errors.len(),
                    first: errors
                        .first()
                        .map(|e| e.message.clone())
                        .unwrap_or_default(),
                })?;
            let selection = self.selection.as_ref().map(|s| (s.trace.as_str(), s.t));
            moment::at(machine, repairability, session, selection)
        })
    }
}

impl ProjectSnapshot {
    /// What a repair of this project runs with (see
    /// [`MachineSnapshot::repair_options`]).
    pub fn repair_options(&self) -> Options {
        repair_options(self.entry.session(), self.editor_repair)
    }

    /// The machine: the editor's if it is open, else read from its file
    /// and analysed (once). Blocking: call it off the lock.
    pub fn machine(&self) -> Option<&ViewMachine> {
        self.view.machine()
    }

    /// The URI of the editor's document of the machine, when it is open.
    pub fn machine_uri(&self) -> Option<Uri> {
        self.open_machine.as_ref().map(|doc| doc.uri.clone())
    }

    pub fn runnable(&self) -> Option<(&Machine, &Repairabilities)> {
        self.view.runnable()
    }

    /// The deployed parameters checked against the machine (the file
    /// alone while the machine has errors), once. Blocking: it may read
    /// the machine.
    pub fn deploy(&self) -> Option<&DeployCheck> {
        self.view.deploy()
    }
}

impl MachineSnapshot {
    /// The deployed parameters checked against this version of the
    /// machine, once; `None` while it has errors.
    pub fn deploy(&self) -> Option<&DeployCheck> {
        self.analysis().and_then(Analysis::runnable)?;
        self.view.as_ref()?.deploy()
    }
}

/// A parameters file open in the editor, with the project it belongs to.
#[derive(Clone, Debug)]
pub struct DeployedSnapshot {
    pub doc: Arc<Document>,
    pub project: ProjectSnapshot,
}

impl Snapshot for DeployedSnapshot {
    fn take(world: &World, uri: &Uri) -> Option<Self> {
        let doc = world.document(uri)?;
        if doc.kind != Kind::Other {
            return None;
        }
        let entry = world.project_deploying_to(doc.canonical.as_deref()?)?;
        let project = world.project_snapshot(&entry.path)?;
        Some(DeployedSnapshot { doc, project })
    }
}

/// `machine` at `selection` of `session`, with the correction there.
/// The options of a repair: the project's `[repair]` over the editor's.
fn repair_options(session: Option<&Session>, editor: RepairSettings) -> Options {
    let project = session.and_then(Session::project).map(|p| p.repair);
    policy::options(RepairSettings::default(), project, editor)
}

/// The machine at `path` read from disk and analysed; `None` when it does
/// not read. Blocking: call it off the lock.
pub fn read_machine(path: &Path) -> Option<(String, Analysis)> {
    let text = source_file::read_text(path, FileKind::Machine).ok()?;
    let analysis = analyze(&text);
    Some((text, analysis))
}

#[cfg(test)]
mod tests {
    use serde_json::json;

    use super::*;

    #[test]
    fn editor_repair_settings_are_checked() {
        let (settings, problems) =
            editor_repair(&json!({ "penalty": 0.5, "cost": "range", "timeoutMs": 250 }));
        assert_eq!(
            settings,
            RepairSettings {
                penalty: Some(0.5),
                cost: Some(CostMode::Range),
                timeout_ms: Some(250),
                ..RepairSettings::default()
            }
        );
        assert!(problems.is_empty());
        let (settings, problems) =
            editor_repair(&json!({ "penalty": -1, "cost": "cheap", "timeoutMs": 0, "other": 1 }));
        assert_eq!(settings, RepairSettings::default());
        assert_eq!(
            problems,
            [
                "srtr.repair.penalty must be a positive number, not -1",
                "srtr.repair.cost must be \"absolute\", \"relative\" or \"range\", not \"cheap\"",
                "srtr.repair.timeoutMs must be a positive integer, not 0"
            ]
        );
        // The project file's settings win.
        let project = RepairSettings {
            penalty: Some(2.0),
            ..RepairSettings::default()
        };
        let merged = project.or(RepairSettings {
            penalty: Some(0.5),
            cost: Some(CostMode::Relative),
            timeout_ms: None,
            ..RepairSettings::default()
        });
        assert_eq!(merged.penalty, Some(2.0));
        assert_eq!(merged.cost, Some(CostMode::Relative));
    }
}
