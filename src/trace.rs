//! `srtr trace info|schema|convert`: summarise a trace, print the JSON Schema
//! of a machine's trace element, convert between JSON Lines and MCAP.

use std::io::Write;
use std::path::{Path, PathBuf};

use serde::Serialize;
use srtr_core::session::{self, LoadError};
use srtr_core::trace::{
    Recording, Summary, TopicSummary, TraceElement, TraceError, TraceFile, TraceFormat,
    TraceWriter, ament_prefix_path, guess_mapping, how_to_define, undefined_types,
};

use crate::{ColorMode, Format, Outcome, load};

#[derive(Serialize)]
struct JsonInfo<'a> {
    file: String,
    format: &'static str,
    elements: usize,
    t_first: Option<u64>,
    t_last: Option<u64>,
    gaps: u64,
    states: &'a std::collections::BTreeMap<String, usize>,
    inputs: Vec<&'a String>,
    vars: Vec<&'a String>,
    duration_s: Option<f64>,
}

pub fn info(path: &Path, topic: Option<&str>, format: Format, color: ColorMode) -> Outcome {
    if topic.is_none() && Recording::is_recording(path) {
        return recording_info(path, format, color);
    }
    let mut summary = Summary::empty();
    if let Err(error) = walk(path, topic, &mut |element| summary.add(&element)) {
        return load::report(&LoadError::Trace(error), color);
    }
    let kind = match TraceFormat::from_path(path) {
        Some(TraceFormat::Mcap) => "mcap",
        _ => "jsonl",
    };
    let mut out = std::io::stdout().lock();
    let written = match format {
        Format::Json => {
            let info = JsonInfo {
                file: load::shown(path),
                format: kind,
                elements: summary.elements,
                t_first: summary.t_range.map(|r| r.0),
                t_last: summary.t_range.map(|r| r.1),
                gaps: summary.gaps,
                states: &summary.states,
                inputs: summary.inputs.keys().collect(),
                vars: summary.vars.keys().collect(),
                duration_s: summary.stamps.map(|(a, b)| b - a),
            };
            serde_json::to_writer_pretty(&mut out, &info)
                .map_err(std::io::Error::from)
                .and_then(|()| writeln!(out))
        }
        Format::Human => human_info(
            &mut crate::render::Printable(&mut out),
            path,
            kind,
            &summary,
        ),
    };
    finish(written)
}

fn human_info(out: &mut dyn Write, path: &Path, kind: &str, s: &Summary) -> std::io::Result<()> {
    writeln!(out, "{} ({kind})", load::shown(path))?;
    match s.t_range {
        Some((first, last)) => {
            let gaps = if s.gaps == 0 {
                String::new()
            } else {
                format!(", {} missing", s.gaps)
            };
            writeln!(
                out,
                "  elements  {} (t = {first}..={last}{gaps})",
                s.elements
            )?;
        }
        None => writeln!(out, "  elements  0")?,
    }
    if let Some((a, b)) = s.stamps {
        writeln!(out, "  duration  {:.3} s (stamps {a} to {b})", b - a)?;
    }
    let states: Vec<String> = s.states.iter().map(|(n, c)| format!("{n} ×{c}")).collect();
    writeln!(out, "  states    {}", states.join(", "))?;
    let slots = |m: &std::collections::BTreeMap<String, Vec<&'static str>>| {
        m.iter()
            .map(|(n, kinds)| format!("{n}: {}", kinds.join("|")))
            .collect::<Vec<_>>()
            .join(", ")
    };
    writeln!(out, "  inputs    {}", slots(&s.inputs))?;
    writeln!(out, "  vars      {}", slots(&s.vars))
}

#[derive(Serialize)]
struct JsonRecording<'a> {
    path: String,
    format: &'static str,
    files: Vec<String>,
    /// Each file-compressed storage file and its decompressed copy.
    #[serde(skip_serializing_if = "<[_]>::is_empty")]
    decompressed: &'a [Decompressed],
    topics: &'a [TopicSummary],
    /// Message types defined neither in the recording nor in `.msg` files
    /// under AMENT_PREFIX_PATH.
    #[serde(skip_serializing_if = "<[_]>::is_empty")]
    undefined_types: &'a [String],
}

/// A file-compressed storage file and where it was decompressed to.
#[derive(Serialize)]
struct Decompressed {
    file: String,
    copy: String,
}

/// `srtr trace info` of a ROS 2 recording: its storage files and topics.
fn recording_info(path: &Path, format: Format, color: ColorMode) -> Outcome {
    let summaries = Recording::open(path).and_then(|mut recording| {
        let files: Vec<String> = recording
            .file_paths()
            .iter()
            .map(|f| load::shown(f))
            .collect();
        let decompressed: Vec<Decompressed> = recording
            .decompressed_copies()
            .into_iter()
            .map(|(file, copy)| Decompressed {
                file: load::shown(file),
                copy: load::shown(copy),
            })
            .collect();
        let undefined = undefined_types(&recording, &ament_prefix_path());
        Ok((files, decompressed, recording.summaries()?, undefined))
    });
    let (files, decompressed, topics, undefined) = match summaries {
        Ok(found) => found,
        Err(error) => return load::report(&LoadError::Trace(error), color),
    };
    let mut out = std::io::stdout().lock();
    let written = match format {
        Format::Json => serde_json::to_writer_pretty(
            &mut out,
            &JsonRecording {
                path: load::shown(path),
                format: "rosbag2",
                files,
                decompressed: &decompressed,
                topics: &topics,
                undefined_types: &undefined,
            },
        )
        .map_err(std::io::Error::from)
        .and_then(|()| writeln!(out)),
        Format::Human => human_recording(
            &mut crate::render::Printable(&mut out),
            path,
            &files,
            &decompressed,
            &topics,
        ),
    };
    if written.is_ok() && !undefined.is_empty() && format == Format::Human {
        // Not an error: the topics are listed; mapping them needs this.
        eprintln!(
            "note: {}",
            how_to_define(&undefined, &ament_prefix_path()).replace('\n', "\n      ")
        );
    }
    finish(written)
}

fn human_recording(
    out: &mut dyn Write,
    path: &Path,
    files: &[String],
    decompressed: &[Decompressed],
    topics: &[TopicSummary],
) -> std::io::Result<()> {
    writeln!(out, "{} (ROS 2 recording)", load::shown(path))?;
    if files.len() > 1 || files.first().is_some_and(|f| *f != load::shown(path)) {
        writeln!(out, "  files     {}", files.join(", "))?;
    }
    for Decompressed { file, copy } in decompressed {
        writeln!(
            out,
            "  cached    {file} (zstd) decompressed once into {copy}"
        )?;
    }
    let messages: usize = topics.iter().map(|t| t.count).sum();
    let end = topics
        .iter()
        .filter_map(|t| t.last_s)
        .fold(0.0f64, f64::max);
    writeln!(
        out,
        "  messages  {messages} on {} topics over {end:.3} s",
        topics.len()
    )?;
    let name_width = topics
        .iter()
        .map(|t| t.name.len())
        .max()
        .unwrap_or(5)
        .max(5);
    let type_width = topics
        .iter()
        .map(|t| t.type_name.len())
        .max()
        .unwrap_or(4)
        .max(4);
    writeln!(
        out,
        "  {:<name_width$}  {:<type_width$}  {:>8}  {:>9}  {:>9}  {:>9}",
        "topic", "type", "count", "rate", "first", "last"
    )?;
    let time = |t: Option<f64>| t.map_or("-".to_owned(), |t| format!("{t:.3} s"));
    for topic in topics {
        writeln!(
            out,
            "  {:<name_width$}  {:<type_width$}  {:>8}  {:>9}  {:>9}  {:>9}",
            topic.name,
            topic.type_name,
            topic.count,
            topic
                .rate_hz
                .map_or("-".to_owned(), |r| format!("{r:.1} Hz")),
            time(topic.first_s),
            time(topic.last_s),
        )?;
    }
    Ok(())
}

pub fn schema(path: &Path, color: ColorMode) -> Outcome {
    let opened = match session::open(path) {
        Ok(opened) => opened,
        Err(error) => return load::report(&error, color),
    };
    let machine = match opened.machine() {
        Ok(m) => m,
        Err(error) => return load::report(&error, color),
    };
    let schema = srtr_core::trace::element_schema(machine);
    let mut out = std::io::stdout().lock();
    finish(
        serde_json::to_writer_pretty(&mut out, &schema)
            .map_err(std::io::Error::from)
            .and_then(|()| writeln!(out)),
    )
}

pub struct ConvertArgs<'a> {
    pub input: &'a Path,
    pub output: &'a Path,
    pub topic: Option<&'a str>,
    pub machine: Option<&'a Path>,
    pub force: bool,
    pub color: ColorMode,
}

pub fn convert(args: &ConvertArgs<'_>) -> Outcome {
    let format = match output_format(args.output, args.force) {
        Ok(format) => format,
        Err(outcome) => return outcome,
    };
    // The input is opened (and, for JSON Lines, checked line by line)
    // before anything is written.
    let mut input = match TraceFile::open(args.input, args.topic) {
        Ok(file) => file,
        Err(error) => return load::report(&LoadError::Trace(error), args.color),
    };
    let schema = match args.machine {
        Some(path) => {
            let opened = match session::open(path) {
                Ok(opened) => opened,
                Err(error) => return load::report(&error, args.color),
            };
            match opened.machine() {
                Ok(m) => Some(srtr_core::trace::element_schema(m)),
                Err(error) => return load::report(&error, args.color),
            }
        }
        None => None,
    };
    let written = write_atomically(args.output, args.color, &mut |temp| {
        let mut writer = TraceWriter::create(temp, format, args.topic, schema.clone())?;
        let mut count = 0;
        for position in 0..input.len() {
            let Some(element) = input.element_at(position)? else {
                break;
            };
            writer.write(&element)?;
            count += 1;
        }
        writer.finish()?;
        Ok(count)
    });
    match written {
        Ok(count) => {
            eprintln!("wrote {} ({count} elements)", load::shown(args.output));
            Outcome::Clean
        }
        Err(outcome) => outcome,
    }
}

/// The format of `output` by its extension, which must not exist unless
/// `force`; else the error, said.
fn output_format(output: &Path, force: bool) -> Result<TraceFormat, Outcome> {
    let Some(format) = TraceFormat::from_path(output) else {
        eprintln!(
            "error: {}: expected an output file ending in `.jsonl` or `.mcap`",
            load::shown(output)
        );
        return Err(Outcome::Failed);
    };
    if output.exists() && !force {
        eprintln!(
            "error: {} exists; pass --force to replace it",
            load::shown(output)
        );
        return Err(Outcome::Failed);
    }
    Ok(format)
}

/// Runs `write` on a file beside `output`, then renames it over `output`,
/// so that a failure leaves no half-written trace; the count `write`
/// returns, or the error, said.
fn write_atomically(
    output: &Path,
    color: ColorMode,
    write: &mut dyn FnMut(&Path) -> Result<usize, TraceError>,
) -> Result<usize, Outcome> {
    // A link is written through, as `repair --write` does: the file it
    // names is replaced and the link kept.
    let target = match std::fs::symlink_metadata(output) {
        Ok(metadata) if metadata.file_type().is_symlink() => match std::fs::canonicalize(output) {
            Ok(target) => target,
            Err(error) => {
                eprintln!("error: cannot write {}: {error}", load::shown(output));
                return Err(Outcome::Failed);
            }
        },
        _ => output.to_owned(),
    };
    let temp = temporary(&target);
    let count = match write(&temp) {
        Ok(count) => count,
        Err(mut error) => {
            let _ = std::fs::remove_file(&temp);
            // The temporary file is ours: the user knows the output.
            if error.path == temp {
                error.path = output.to_owned();
            }
            let temp_shown = temp.display().to_string();
            if error.message.contains(&temp_shown) {
                error.message = error
                    .message
                    .replace(&temp_shown, &output.display().to_string());
            }
            return Err(load::report(&LoadError::Trace(error), color));
        }
    };
    if let Err(error) = std::fs::rename(&temp, &target) {
        let _ = std::fs::remove_file(&temp);
        eprintln!("error: cannot write {}: {error}", load::shown(output));
        return Err(Outcome::Failed);
    }
    Ok(count)
}

/// `srtr trace map PATH --bag BAG`: a `[traces.NAME]` mapping of the
/// recording for the machine at PATH, printed for the user to check and
/// paste into srtr.toml.
pub fn map(path: &Path, bag: &Path, name: &str, color: ColorMode) -> Outcome {
    // The project's traces are not opened: a broken one does not stop the
    // mapping of a new recording.
    let located = match session::locate(path) {
        Ok(located) => located,
        Err(error) => return load::report(&error, color),
    };
    let machine = match located.machine() {
        Ok(m) => m,
        Err(error) => return load::report(&error, color),
    };
    let mut recording = match Recording::open(bag) {
        Ok(recording) => recording,
        Err(error) => return load::report(&LoadError::Trace(error), color),
    };
    // `path` as srtr.toml will say it: relative to the project's folder,
    // or, with no srtr.toml yet, to the machine's, where one would go.
    let project = located.project.as_ref();
    let project_dir = match project {
        Some(project) => project.path.parent().map(Path::to_path_buf),
        None => located.machine_path.parent().map(Path::to_path_buf),
    }
    .map(|dir| {
        if dir.as_os_str().is_empty() {
            PathBuf::from(".")
        } else {
            dir
        }
    });
    let shown_from = |file: &Path| match project_dir.as_deref().map(|dir| relative_to(file, dir)) {
        Some(Some(relative)) => relative,
        _ => file.display().to_string(),
    };
    let bag_text = shown_from(bag);
    let machine_text = project.is_none().then(|| shown_from(&located.machine_path));
    // `.msg` files where the project's traces find theirs, then where the
    // installed packages are.
    let mut roots: Vec<PathBuf> = project
        .into_iter()
        .flat_map(|p| &p.traces)
        .filter_map(|t| t.ros.as_ref())
        .flat_map(|ros| ros.msg_path.iter().cloned())
        .collect();
    roots.extend(ament_prefix_path());
    roots.dedup();
    match guess_mapping(
        machine,
        &mut recording,
        name,
        &bag_text,
        machine_text.as_deref(),
        &roots,
    ) {
        Ok(text) => {
            let mut out = std::io::stdout().lock();
            finish(out.write_all(text.as_bytes()))
        }
        Err(error) => load::report(&LoadError::Trace(error), color),
    }
}

/// `path` relative to `dir`, when one is inside the other's tree.
fn relative_to(path: &Path, dir: &Path) -> Option<String> {
    let path = std::fs::canonicalize(path).ok()?;
    let dir = std::fs::canonicalize(dir).ok()?;
    let mut up = PathBuf::new();
    let mut base = dir.as_path();
    loop {
        if let Ok(rest) = path.strip_prefix(base) {
            let joined = up.join(rest);
            return Some(joined.to_string_lossy().into_owned());
        }
        base = base.parent()?;
        up.push("..");
    }
}

pub struct ExportArgs<'a> {
    pub path: &'a Path,
    pub trace: Option<&'a str>,
    pub output: &'a Path,
    pub force: bool,
    pub color: ColorMode,
}

/// `srtr trace export`: a project's trace (a mapped ROS 2 recording
/// included) written as SPEC §5 elements, complete ones only, `t` kept.
pub fn export(args: &ExportArgs<'_>) -> Outcome {
    let format = match output_format(args.output, args.force) {
        Ok(format) => format,
        Err(outcome) => return outcome,
    };
    // The machine need not be runnable: only its schema is used, if any.
    let opened = match session::open(args.path) {
        Ok(opened) => opened,
        Err(error) => return load::report(&error, args.color),
    };
    let session = &opened.session;
    let name = match args.trace {
        Some(name) => name.to_owned(),
        None => match session.default_trace("say which one with `--trace NAME`") {
            Ok(name) => name,
            Err(error) => return load::report(&error, args.color),
        },
    };
    if !session.trace_names().any(|n| n == name) {
        if let Some(error) = session.trace_error(&name) {
            return load::report(&LoadError::Trace(error.clone()), args.color);
        }
        let names: Vec<String> = session.trace_names().map(|n| format!("`{n}`")).collect();
        eprintln!(
            "error: the project has no trace `{name}` (it has {})",
            if names.is_empty() {
                "none".to_owned()
            } else {
                names.join(", ")
            }
        );
        return Outcome::Failed;
    }
    let schema = opened.machine().ok().map(srtr_core::trace::element_schema);
    let written = write_atomically(args.output, args.color, &mut |temp| {
        let mut writer = TraceWriter::create(temp, format, None, schema.clone())?;
        let count = session.walk(&name, &mut |element| writer.write(element))?;
        writer.finish()?;
        Ok(count)
    });
    let count = match written {
        Ok(count) => count,
        Err(outcome) => return outcome,
    };
    eprintln!(
        "wrote {} ({count} elements of trace `{name}`)",
        load::shown(args.output)
    );
    Outcome::Clean
}

fn temporary(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let extension = path
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    path.with_file_name(format!(
        ".{name}.srtr-tmp-{}{extension}",
        std::process::id()
    ))
}

fn finish(written: std::io::Result<()>) -> Outcome {
    match written {
        Ok(()) => Outcome::Clean,
        Err(error) if error.kind() == std::io::ErrorKind::BrokenPipe => Outcome::Clean,
        Err(error) => {
            eprintln!("error: cannot write the output: {error}");
            Outcome::Failed
        }
    }
}

/// Reads the trace at `path` element by element, in order of `t`, one
/// chunk at a time: a trace of any size in bounded memory.
fn walk(
    path: &Path,
    topic: Option<&str>,
    visit: &mut dyn FnMut(TraceElement),
) -> Result<(), TraceError> {
    let mut file = TraceFile::open(path, topic)?;
    for position in 0..file.len() {
        match file.element_at(position)? {
            Some(element) => visit(element),
            None => break,
        }
    }
    Ok(())
}
