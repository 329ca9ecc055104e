//! The server's state: open documents, the projects they belong to, and
//! the selected trace timestep of each project.
//!
//! Handlers never work on the state itself. A state-changing handler takes
//! the write lock, swaps in new `Arc`s and drops the lock; a read-only
//! handler takes a [`MachineSnapshot`] or [`ProjectSnapshot`] (cheap `Arc`
//! clones) under the read lock and drops the lock before doing any work.
//! Nothing here is held across an `.await`.

use std::borrow::Cow;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

use srtr_core::check::{Analysis, analyze};
use srtr_core::deploy::{self, ParamsFile};
use srtr_core::ide::moment::{self, Moment, NoMoment};
use srtr_core::machine::Machine;
use srtr_core::project::{Project, ProjectError, RepairSettings};
use srtr_core::repair::CostMode;
use srtr_core::repairability::{self, Repairabilities};
use srtr_core::session::{self, Session};
use srtr_core::source_file::{self, Kind as FileKind};
use tower_lsp_server::ls_types::Uri;

use crate::capabilities::ClientSupport;
use crate::document::{Document, Kind};
use crate::paths::canonical;

/// A trace timestep: the selection of a project.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Selection {
    pub trace: String,
    pub t: u64,
}

/// One `srtr.toml` as the server last read it.
#[derive(Debug)]
pub struct ProjectEntry {
    pub path: PathBuf,
    /// Its text (the editor's, when the file is open), which spans point into.
    pub source: String,
    /// The version of the open document `source` is, if it is one.
    pub version: Option<i32>,
    /// The project's machine, canonical, when the file parses.
    pub machine: Option<PathBuf>,
    /// The ROS 2 parameters file of its `[deploy]`, canonical, if any.
    pub deployed: Option<PathBuf>,
    /// Every file the project reads (its machine and traces), each as the
    /// project names it and canonical.
    reads: Vec<(PathBuf, PathBuf)>,
    /// Every file on disk the project depends on (its project file, then
    /// its machine, traces and parameters file, canonical), with its stamp
    /// when the project read it.
    pub stamps: Vec<(PathBuf, Stamp)>,
    /// The session, or every error of the project file (at least one).
    pub loaded: Result<Session, Vec<ProjectError>>,
    /// While the file has errors (half typed), the newest version of it
    /// that loaded: completion still offers its traces' timesteps and its
    /// machine's names.
    pub last_good: Option<Arc<ProjectEntry>>,
}

/// What a change of a file on disk changes: its time and length (`None`:
/// no such file).
pub type Stamp = Option<(std::time::SystemTime, u64)>;

/// A file's [`Stamp`] now. Blocking.
pub fn stamp(path: &Path) -> Stamp {
    let meta = std::fs::metadata(path).ok()?;
    Some((meta.modified().ok()?, meta.len()))
}

impl ProjectEntry {
    /// Reads (or takes) the project text and opens its traces, keeping the
    /// readers of `previous` for traces that stay the same. Blocking.
    pub fn load(
        path: &Path,
        text: Option<(String, i32)>,
        previous: Option<&Session>,
    ) -> ProjectEntry {
        let version = text.as_ref().map(|(_, v)| *v);
        // Each file's stamp before it is read: a change after shows later.
        let mut stamps = vec![(path.to_owned(), stamp(path))];
        let (source, project) = match text {
            Some((text, _)) => {
                let project = session::parse_project(path, &text);
                (text, project)
            }
            None => session::read_project(path),
        };
        let reads: Vec<(PathBuf, PathBuf)> = project
            .iter()
            .flat_map(|p| {
                std::iter::once(&p.machine)
                    .chain(p.traces.iter().map(|t| &t.path))
                    .chain(p.deploy.iter().map(|d| &d.file))
            })
            .map(|path| (path.clone(), canonical(path)))
            .collect();
        stamps.extend(
            reads
                .iter()
                .map(|(named, resolved)| (resolved.clone(), stamp(named))),
        );
        let loaded = project.map(|p| Session::reopen(p, previous));
        let project = loaded.as_ref().ok().and_then(Session::project);
        ProjectEntry {
            path: path.to_owned(),
            machine: project.map(|p| canonical(&p.machine)),
            deployed: project
                .and_then(|p| p.deploy.as_ref())
                .map(|d| canonical(&d.file)),
            reads,
            stamps,
            loaded,
            source,
            version,
            last_good: None,
        }
    }

    /// Remembers `previous` (the entry this one replaces) as the last good
    /// version while this one has errors.
    pub fn keep_last_good(&mut self, previous: Option<&Arc<ProjectEntry>>) {
        self.last_good = match (&self.loaded, previous) {
            (Err(_), Some(previous)) if previous.loaded.is_ok() => Some(previous.clone()),
            (Err(_), Some(previous)) => previous.last_good.clone(),
            _ => None,
        };
    }

    /// This entry if it loaded, else the last good one, if any.
    pub fn good(&self) -> Option<&ProjectEntry> {
        match &self.loaded {
            Ok(_) => Some(self),
            Err(_) => self.last_good.as_deref(),
        }
    }

    pub fn session(&self) -> Option<&Session> {
        self.loaded.as_ref().ok()
    }

    /// The project file as read, when it has no errors.
    pub fn project(&self) -> Option<&Project> {
        self.session()?.project()
    }

    /// Whether the project's machine is the file at `machine` (canonical).
    pub fn is_for(&self, machine: &Path) -> bool {
        self.machine.as_deref() == Some(machine)
    }

    /// Whether `[deploy]` binds the project to the file at `path`
    /// (canonical).
    pub fn deploys_to(&self, path: &Path) -> bool {
        self.deployed.as_deref() == Some(path)
    }

    /// The parameters file as the editor has it (`open`, the document at
    /// its path, if any) or as the session read it.
    pub fn params_file(&self, open: Option<&Document>) -> Option<Cow<'_, ParamsFile>> {
        let read = self.session()?.deployed()?;
        Some(match open {
            Some(doc) => Cow::Owned(ParamsFile::parse(&read.path, doc.text.clone())),
            None => Cow::Borrowed(read),
        })
    }

    /// Whether the project reads `path` (a trace, or its machine), given
    /// as the client names it and `canonical`.
    pub fn reads(&self, path: &Path, canonical: &Path) -> bool {
        self.reads
            .iter()
            // A rosbag2 folder is read through the files in it.
            .any(|(named, resolved)| path.starts_with(named) || canonical.starts_with(resolved))
    }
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
    /// The deployed parameters checked against this machine, on first use.
    pub deploy: OnceLock<Option<Box<DeployCheck>>>,
}

/// The deployed parameters of a project checked against a machine, with
/// the texts their spans point into.
#[derive(Clone, Debug)]
pub struct DeployCheck {
    pub check: deploy::Check,
    /// The parameters file as checked (the editor's text, if open).
    pub file: ParamsFile,
    /// The document of the parameters file, if open (for its version).
    pub version: Option<i32>,
}

/// A project file with the machine it names.
#[derive(Clone, Debug)]
pub struct ProjectSnapshot {
    pub entry: Arc<ProjectEntry>,
    pub selection: Option<Selection>,
    /// The machine when the editor has it open, taken under the lock.
    open_machine: Option<ProjectMachine>,
    /// The machine: the editor's, else the file's, read on first use, off
    /// the lock.
    machine: OnceLock<Option<ProjectMachine>>,
    /// The project's parameters file when the editor has it open.
    pub deployed_doc: Option<Arc<Document>>,
    deploy: OnceLock<Option<Box<DeployCheck>>>,
}

/// The machine a project names, analysed, as a project snapshot has it.
#[derive(Clone, Debug)]
pub struct ProjectMachine {
    pub analysis: Arc<Analysis>,
    /// `None` when the machine has errors.
    repairability: Option<Arc<Repairabilities>>,
    source: MachineSource,
}

/// The text a [`ProjectMachine`] was analysed from.
#[derive(Clone, Debug)]
enum MachineSource {
    Open(Arc<Document>),
    Read(Arc<String>),
}

impl ProjectMachine {
    /// The URI of the editor's document, when the machine is open.
    pub fn uri(&self) -> Option<Uri> {
        match &self.source {
            MachineSource::Open(doc) => Some(doc.uri.clone()),
            MachineSource::Read(_) => None,
        }
    }

    pub fn text(&self) -> &str {
        match &self.source {
            MachineSource::Open(doc) => &doc.text,
            MachineSource::Read(text) => text,
        }
    }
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
        Some(MachineSnapshot {
            doc,
            project,
            selection,
            editor_repair: self.editor_repair,
            moment: OnceLock::new(),
            deployed_doc,
            deploy: OnceLock::new(),
        })
    }

    /// The project file at `path` with the open document of its machine,
    /// if any. Reads nothing: the machine's file is read by
    /// [`ProjectSnapshot::machine`], after the lock is dropped.
    pub fn project_snapshot(&self, path: &Path) -> Option<ProjectSnapshot> {
        let entry = self.projects.get(path)?.clone();
        let open_machine = entry.machine.as_deref().and_then(|machine| {
            let doc = self.document_at(machine)?;
            let syntax = doc.machine.as_ref()?;
            Some(ProjectMachine {
                analysis: syntax.analysis.clone(),
                repairability: syntax.repairability.clone(),
                source: MachineSource::Open(doc.clone()),
            })
        });
        Some(ProjectSnapshot {
            selection: self.selections.get(path).cloned(),
            deployed_doc: self.deployed_doc(&entry),
            entry,
            open_machine,
            machine: OnceLock::new(),
            deploy: OnceLock::new(),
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
    /// The machine: the editor's if it is open, else read from its file
    /// and analysed (once). Blocking: call it off the lock.
    pub fn machine(&self) -> Option<&ProjectMachine> {
        self.machine
            .get_or_init(|| {
                if let Some(open) = &self.open_machine {
                    return Some(open.clone());
                }
                let (text, analysis) = read_machine(&self.entry.project()?.machine)?;
                let analysis = Arc::new(analysis);
                let repairability = analysis
                    .runnable()
                    .map(|machine| Arc::new(repairability::analyze(machine)));
                Some(ProjectMachine {
                    analysis,
                    repairability,
                    source: MachineSource::Read(Arc::new(text)),
                })
            })
            .as_ref()
    }

    pub fn runnable(&self) -> Option<(&Machine, &Repairabilities)> {
        let machine = self.machine()?;
        Some((
            machine.analysis.runnable()?,
            machine.repairability.as_deref()?,
        ))
    }

    /// The deployed parameters checked against the machine (the file
    /// alone while the machine has errors), once. Blocking: it may read
    /// the machine.
    pub fn deploy(&self) -> Option<&DeployCheck> {
        self.deploy
            .get_or_init(|| {
                let machine = self.machine();
                let runnable = machine.and_then(|m| Some((m.analysis.runnable()?, m.text())));
                deploy_check(&self.entry, self.deployed_doc.as_deref(), runnable)
            })
            .as_deref()
    }
}

impl MachineSnapshot {
    /// The deployed parameters checked against this version of the
    /// machine, once.
    pub fn deploy(&self) -> Option<&DeployCheck> {
        self.deploy
            .get_or_init(|| {
                let project = self.project.as_ref()?;
                let machine = self.analysis().and_then(Analysis::runnable)?;
                deploy_check(
                    project,
                    self.deployed_doc.as_deref(),
                    Some((machine, &self.doc.text)),
                )
            })
            .as_deref()
    }
}

/// `entry`'s deployed parameters, as the editor has the file, checked
/// against `machine` and its text.
fn deploy_check(
    entry: &ProjectEntry,
    open: Option<&Document>,
    machine: Option<(&Machine, &str)>,
) -> Option<Box<DeployCheck>> {
    let project = entry.project()?;
    let file = entry.params_file(open)?;
    Some(Box::new(DeployCheck {
        check: deploy::check(project, &file, machine),
        version: open.map(|d| d.version),
        file: file.into_owned(),
    }))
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
pub fn moment_at(
    machine: &Machine,
    repairability: &Repairabilities,
    session: &Session,
    selection: &Selection,
) -> Option<Moment> {
    moment::at(
        machine,
        repairability,
        session,
        Some((&selection.trace, selection.t)),
    )
    .ok()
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
        });
        assert_eq!(merged.penalty, Some(2.0));
        assert_eq!(merged.cost, Some(CostMode::Relative));
    }
}
