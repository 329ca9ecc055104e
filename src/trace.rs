//! `srtr trace info|schema|convert`: summarise a trace, print the JSON Schema
//! of a machine's trace element, convert between JSON Lines and MCAP.

use std::io::Write;
use std::path::{Path, PathBuf};

use serde::Serialize;
use srtr_core::session::{self, LoadError};
use srtr_core::trace::{Summary, TraceElement, TraceError, TraceFile, TraceFormat, TraceWriter};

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
    let Some(format) = TraceFormat::from_path(args.output) else {
        eprintln!(
            "error: {}: expected an output file ending in `.jsonl` or `.mcap`",
            load::shown(args.output)
        );
        return Outcome::Failed;
    };
    if args.output.exists() && !args.force {
        eprintln!(
            "error: {} exists; pass --force to replace it",
            load::shown(args.output)
        );
        return Outcome::Failed;
    }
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
    // Write beside the target and rename, so that a failure leaves no
    // half-written trace.
    let temp = temporary(args.output);
    let mut count = 0;
    let written = (|| {
        let mut writer = TraceWriter::create(&temp, format, args.topic, schema)?;
        for position in 0..input.len() {
            let Some(element) = input.element_at(position)? else {
                break;
            };
            writer.write(&element)?;
            count += 1;
        }
        writer.finish()
    })();
    if let Err(error) = written {
        let _ = std::fs::remove_file(&temp);
        return load::report(&LoadError::Trace(error), args.color);
    }
    if let Err(error) = std::fs::rename(&temp, args.output) {
        let _ = std::fs::remove_file(&temp);
        eprintln!("error: cannot write {}: {error}", load::shown(args.output));
        return Outcome::Failed;
    }
    eprintln!("wrote {} ({} elements)", load::shown(args.output), count);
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
