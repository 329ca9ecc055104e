//! `srtr check`: every machine under PATH parsed, type-checked and analysed,
//! and every project's recorded corrections evaluated with the current
//! parameters (the pre-commit and CI gate, SPEC §7).

use std::collections::HashSet;
use std::io::Write;
use std::path::{Path, PathBuf};

use codespan_reporting::term::termcolor::WriteColor;
use serde::Serialize;
use srtr_core::diagnostic::{Code, Diagnostic, Severity};
use srtr_core::gate;

use crate::render::{self, FileReport, JsonDiagnostic};
use crate::{ColorMode, Outcome};

/// How `check` reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum CheckFormat {
    /// Compiler-style messages with source snippets.
    Human,
    /// A list of `{file, line, column, end_line, end_column, severity, code, message}`.
    Json,
    /// GitHub Actions workflow commands (`::error file=…,line=…::…`).
    Github,
    /// SARIF 2.1.0, for code-scanning tools.
    Sarif,
}

pub fn run(paths: &[PathBuf], format: CheckFormat, exit_zero: bool, color: ColorMode) -> Outcome {
    let found = match crate::files::check_inputs(paths) {
        Ok(found) => found,
        Err(message) => return usage_error(&message),
    };
    let projects: Vec<gate::ProjectCheck> = found
        .projects
        .iter()
        .map(|p| gate::check_project(p))
        .collect();
    // A file that cannot be read stops nothing else: every other file is
    // still checked and reported, and the run then fails (exit 2).
    let mut unreadable = Vec::new();
    let mut sources = Vec::with_capacity(found.machines.len());
    for path in &found.machines {
        match crate::files::read_source(path) {
            Ok(text) => sources.push((path.clone(), text)),
            Err(message) => unreadable.push(message),
        }
    }
    // A project's machine is checked with it, wherever it lies: named by
    // its srtr.toml, or outside the folder, its errors must not go unseen.
    // One it cannot read is an error on the project already.
    let mut seen: HashSet<PathBuf> = found.machines.iter().map(|p| canonical(p)).collect();
    for machine in projects.iter().filter_map(|p| p.machine.as_ref()) {
        if !seen.insert(canonical(machine)) {
            continue;
        }
        if let Ok(text) = crate::files::read_source(machine) {
            sources.push((machine.clone(), text));
        }
    }
    let analyses: Vec<_> = sources
        .iter()
        .map(|(_, text)| srtr_core::analyze(text))
        .collect();
    // The drift a project finds at its machine's parameters is reported
    // with the machine's own diagnostics.
    let from_projects: Vec<(PathBuf, &[Diagnostic])> = projects
        .iter()
        .filter(|p| !p.machine_diagnostics.is_empty())
        .filter_map(|p| Some((canonical(p.machine.as_ref()?), &p.machine_diagnostics[..])))
        .collect();
    let machine_diagnostics: Vec<Vec<Diagnostic>> = sources
        .iter()
        .zip(&analyses)
        .map(|((path, _), analysis)| {
            let mut all = analysis.diagnostics.clone();
            let here = canonical(path);
            for (machine, diagnostics) in &from_projects {
                if *machine == here {
                    all.extend(diagnostics.iter().cloned());
                }
            }
            all.sort_by_key(|d| (d.span.start, d.span.end));
            all
        })
        .collect();
    let mut reports: Vec<FileReport<'_>> = sources
        .iter()
        .zip(&machine_diagnostics)
        .map(|((path, text), diagnostics)| FileReport {
            name: crate::load::shown(path),
            text,
            diagnostics,
        })
        .collect();
    for p in &projects {
        reports.push(FileReport {
            name: crate::load::shown(&p.path),
            text: &p.source,
            diagnostics: &p.diagnostics,
        });
        // The parameters file of `[deploy]`, with the project.
        if let Some(file) = &p.deployed {
            reports.push(FileReport {
                name: crate::load::shown(&file.path),
                text: &file.source,
                diagnostics: &file.diagnostics,
            });
        }
    }

    let count = |severity| {
        reports
            .iter()
            .flat_map(|r| r.diagnostics)
            .filter(|d| d.severity == severity)
            .count()
    };
    let errors = count(Severity::Error);
    let warnings = count(Severity::Warning);
    let corrections: usize = projects.iter().map(|p| p.corrections).sum();

    let mut out = std::io::stdout().lock();
    let written = match format {
        CheckFormat::Json => {
            let all: Vec<_> = reports.iter().flat_map(render::json_diagnostics).collect();
            serde_json::to_writer_pretty(&mut out, &all)
                .map_err(std::io::Error::from)
                .and_then(|()| writeln!(out))
        }
        CheckFormat::Github => {
            let all: Vec<_> = reports.iter().flat_map(render::json_diagnostics).collect();
            github(&mut out, &all)
        }
        CheckFormat::Sarif => {
            let all: Vec<_> = reports.iter().flat_map(render::json_diagnostics).collect();
            serde_json::to_writer_pretty(&mut out, &sarif(&all))
                .map_err(std::io::Error::from)
                .and_then(|()| writeln!(out))
        }
        CheckFormat::Human => {
            drop(out);
            let writer = render::stdout(color);
            let mut buffer = writer.buffer();
            let summary = Summary {
                files: sources.len(),
                projects: projects.len(),
                corrections,
                errors,
                warnings,
            };
            human(&mut render::Printable(&mut buffer), &reports, &summary)
                .and_then(|()| writer.print(&buffer))
        }
    };
    if let Err(error) = written
        && error.kind() != std::io::ErrorKind::BrokenPipe
    {
        return usage_error(&format!("cannot write the report: {error}"));
    }
    if found.machines.is_empty() && found.projects.is_empty() {
        eprintln!("warning: no .rsm files or srtr.toml projects found");
    }
    if !unreadable.is_empty() {
        for message in &unreadable {
            eprintln!("error: {}", render::printable(message));
        }
        return Outcome::Failed;
    }
    if errors > 0 && !exit_zero {
        Outcome::Findings
    } else {
        Outcome::Clean
    }
}

/// `path` with symbolic links and `..` resolved, for telling whether two
/// names are one file; as it is when it cannot be resolved.
fn canonical(path: &Path) -> PathBuf {
    path.canonicalize().unwrap_or_else(|_| path.to_owned())
}

struct Summary {
    files: usize,
    projects: usize,
    corrections: usize,
    errors: usize,
    warnings: usize,
}

fn plural(n: usize, word: &str) -> String {
    format!("{n} {word}{}", if n == 1 { "" } else { "s" })
}

fn human(
    out: &mut dyn WriteColor,
    reports: &[FileReport<'_>],
    summary: &Summary,
) -> std::io::Result<()> {
    for report in reports {
        render::human(out, report)?;
    }
    let mut checked = plural(summary.files, "file");
    if summary.projects > 0 {
        checked += &format!(
            " and {} ({})",
            plural(summary.projects, "project"),
            plural(summary.corrections, "correction")
        );
    }
    let found = match (summary.errors, summary.warnings) {
        (0, 0) => "no problems found".to_owned(),
        (0, w) => plural(w, "warning"),
        (e, 0) => plural(e, "error"),
        (e, w) => format!("{}, {}", plural(e, "error"), plural(w, "warning")),
    };
    writeln!(out, "checked {checked}: {found}")
}

/// GitHub workflow commands: one annotation per diagnostic.
fn github(out: &mut dyn Write, all: &[JsonDiagnostic]) -> std::io::Result<()> {
    for d in all {
        let command = match d.severity {
            "error" => "error",
            "warning" => "warning",
            _ => "notice",
        };
        writeln!(
            out,
            "::{command} file={},line={},col={},endLine={},endColumn={},title={}::{}",
            escape_property(&d.file),
            d.line,
            d.column,
            d.end_line,
            d.end_column,
            escape_property(&format!("srtr {}", d.code)),
            escape_data(&d.message)
        )?;
    }
    Ok(())
}

/// Workflow command data: `%`, CR and LF escaped, and every other
/// character a terminal or the log viewer acts on (ESC, BEL, bidirectional
/// controls) made printable, as in human output.
fn escape_data(s: &str) -> String {
    crate::render::printable(s)
        .replace('%', "%25")
        .replace('\r', "%0D")
        .replace('\n', "%0A")
}

/// Workflow command properties: also `:` and `,`.
fn escape_property(s: &str) -> String {
    escape_data(s).replace(':', "%3A").replace(',', "%2C")
}

#[derive(Serialize)]
struct Sarif {
    #[serde(rename = "$schema")]
    schema: &'static str,
    version: &'static str,
    runs: Vec<SarifRun>,
}

#[derive(Serialize)]
struct SarifRun {
    tool: SarifTool,
    results: Vec<SarifResult>,
}

#[derive(Serialize)]
struct SarifTool {
    driver: SarifDriver,
}

#[derive(Serialize)]
#[serde(rename_all = "camelCase")]
struct SarifDriver {
    name: &'static str,
    version: &'static str,
    information_uri: &'static str,
    rules: Vec<SarifRule>,
}

#[derive(Serialize)]
#[serde(rename_all = "camelCase")]
struct SarifRule {
    id: &'static str,
    short_description: SarifText,
    help_uri: String,
}

#[derive(Serialize)]
struct SarifText {
    text: String,
}

#[derive(Serialize)]
#[serde(rename_all = "camelCase")]
struct SarifResult {
    rule_id: &'static str,
    rule_index: usize,
    level: &'static str,
    message: SarifText,
    locations: Vec<SarifLocation>,
}

#[derive(Serialize)]
#[serde(rename_all = "camelCase")]
struct SarifLocation {
    physical_location: SarifPhysical,
}

#[derive(Serialize)]
#[serde(rename_all = "camelCase")]
struct SarifPhysical {
    artifact_location: SarifArtifact,
    region: SarifRegion,
}

#[derive(Serialize)]
struct SarifArtifact {
    uri: String,
}

#[derive(Serialize)]
#[serde(rename_all = "camelCase")]
struct SarifRegion {
    start_line: usize,
    start_column: usize,
    end_line: usize,
    end_column: usize,
}

/// SARIF 2.1.0: every code is a rule with a stable id (the code) and its
/// index in `Code::ALL`.
fn sarif(all: &[JsonDiagnostic]) -> Sarif {
    let rules = Code::ALL
        .iter()
        .map(|code| SarifRule {
            id: code.as_str(),
            short_description: SarifText {
                text: code.summary().to_owned(),
            },
            help_uri: format!(
                "https://example.invalid/srtr/docs/diagnostics.md#{}",
                code.as_str()
            ),
        })
        .collect();
    let results = all
        .iter()
        .map(|d| SarifResult {
            rule_id: d.code,
            rule_index: Code::ALL
                .iter()
                .position(|c| c.as_str() == d.code)
                .unwrap_or(0),
            level: match d.severity {
                "error" => "error",
                "warning" => "warning",
                _ => "note",
            },
            message: SarifText {
                text: d.message.clone(),
            },
            locations: vec![SarifLocation {
                physical_location: SarifPhysical {
                    artifact_location: SarifArtifact { uri: uri(&d.file) },
                    region: SarifRegion {
                        start_line: d.line,
                        start_column: d.column,
                        end_line: d.end_line,
                        end_column: d.end_column,
                    },
                },
            }],
        })
        .collect();
    Sarif {
        schema: "https://json.schemastore.org/sarif-2.1.0.json",
        version: "2.1.0",
        runs: vec![SarifRun {
            tool: SarifTool {
                driver: SarifDriver {
                    name: "srtr",
                    version: env!("CARGO_PKG_VERSION"),
                    information_uri: "https://example.invalid/srtr",
                    rules,
                },
            },
            results,
        }],
    }
}

/// A relative path as a URI reference (forward slashes, spaces and `%`
/// escaped).
fn uri(file: &str) -> String {
    let path = Path::new(file);
    let text: Vec<String> = path
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    let joined = if path.is_absolute() {
        format!("file://{}", file.replace('\\', "/"))
    } else {
        text.join("/")
    };
    joined.replace('%', "%25").replace(' ', "%20")
}

fn usage_error(message: &str) -> Outcome {
    eprintln!("error: {message}");
    Outcome::Failed
}
