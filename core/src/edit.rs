//! Rewriting parameter constants in place, showing the change as a unified
//! diff, and writing the result atomically.
//!
//! A repair changes the text of the changed parameters' initializers and
//! nothing else: comments, layout, line endings and every other byte stay as
//! they are (SPEC §7, `--write`). [`param_edits`] says which bytes change,
//! [`apply`] makes the new text, [`unified_diff`] shows it, and
//! [`write_atomic`] puts it on disk so that a crash leaves either the old file
//! or the new one ([`replace_file`] also refuses when the file changed since
//! it was read). This module does not decide what the new values are, and
//! those two are the only functions in it that touch the file system.

use std::collections::BTreeMap;
use std::fs::{self, File, OpenOptions};
use std::io::{self, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::machine::{Machine, ParamId};
use crate::number::format_number;
use crate::span::TextEdit;

/// One edit per changed parameter, replacing its whole initializer
/// (`machine.param(id).value_span`) with the shortest literal of the new
/// value, sorted by position.
///
/// Values equal to the current value are skipped, so `pi / 50` stays `pi / 50`
/// when it does not change. A parameter listed twice gets its last value.
/// Non-finite values and unknown ids are skipped: they have no RSM literal and
/// no initializer, and writing them would break the file.
pub fn param_edits(machine: &Machine, new_values: &[(ParamId, f64)]) -> Vec<TextEdit> {
    let latest: BTreeMap<ParamId, f64> = new_values.iter().copied().collect();
    let mut edits: Vec<TextEdit> = latest
        .into_iter()
        .filter_map(|(id, value)| {
            let param = machine.params.get(id.index())?;
            if value == param.value || !value.is_finite() {
                return None;
            }
            Some(TextEdit {
                span: param.value_span,
                new_text: format_number(value),
            })
        })
        .collect();
    edits.sort_by_key(|edit| (edit.span.start, edit.span.end));
    edits
}

/// `source` with `edits` applied; every byte outside the edits is kept.
///
/// The edits must be sorted and must not overlap. An edit that breaks this,
/// lies outside `source` or splits a character is skipped rather than
/// panicking; [`param_edits`] never produces one.
pub fn apply(source: &str, edits: &[TextEdit]) -> String {
    let mut out = String::with_capacity(source.len());
    let mut cursor = 0;
    for edit in edits {
        let Some(kept) = source.get(cursor..edit.span.start) else {
            continue;
        };
        if source.get(edit.span.range()).is_none() {
            continue;
        }
        out.push_str(kept);
        out.push_str(&edit.new_text);
        cursor = edit.span.end;
    }
    out.push_str(source.get(cursor..).unwrap_or_default());
    out
}

/// Lines of context around each change, as `diff -u` and git print.
const CONTEXT: usize = 3;

/// How long the line diff may search for a shortest edit script. Past it,
/// what is left is shown as deleted and inserted whole: still a correct diff
/// (it applies), only not the shortest. A repair's few changed lines take
/// microseconds; a re-indented 100,000-line file would otherwise take
/// minutes (Myers' search is O((N+M)D)).
const DIFF_TIMEOUT: std::time::Duration = std::time::Duration::from_millis(500);

/// A unified diff from `old` to `new`, with headers `--- {old_label}` and
/// `+++ {new_label}` (pass `a/…` and `b/…` for git's style), hunks with
/// three lines of context, and hunks whose contexts touch or overlap merged.
/// Identical texts give the empty string.
///
/// Lines are compared and printed byte for byte, including a `\r` before the
/// `\n`: a CRLF file's diff has CRLF body lines, as GNU diff prints them, so
/// that the diff still applies with `patch` or `git apply`, and a line whose
/// only change is its line ending still shows up. A last line without a
/// newline is followed by `\ No newline at end of file`.
///
/// The line diff is `similar`'s Myers diff, bounded by [`DIFF_TIMEOUT`].
pub fn unified_diff(old_label: &str, new_label: &str, old: &str, new: &str) -> String {
    if old == new {
        return String::new();
    }
    let diff = similar::TextDiff::configure()
        .algorithm(similar::Algorithm::Myers)
        .timeout(DIFF_TIMEOUT)
        .diff_lines(old, new);
    let mut out = format!("--- {old_label}\n+++ {new_label}\n");
    for hunk in diff.grouped_ops(CONTEXT) {
        // `grouped_ops` gives no empty group.
        let (Some(first), Some(last)) = (hunk.first(), hunk.last()) else {
            continue;
        };
        let old_lines = first.old_range().start..last.old_range().end;
        let new_lines = first.new_range().start..last.new_range().end;
        out.push_str(&format!(
            "@@ -{} +{} @@\n",
            hunk_range(old_lines.start, old_lines.len()),
            hunk_range(new_lines.start, new_lines.len())
        ));
        // Within a run of changes, deletions come first, as diff prints them.
        let (mut deleted, mut inserted) = (Vec::new(), Vec::new());
        for change in hunk.iter().flat_map(|op| diff.iter_changes(op)) {
            match change.tag() {
                similar::ChangeTag::Equal => {
                    flush_change(&mut out, &mut deleted, &mut inserted);
                    print_line(&mut out, ' ', change.value());
                }
                similar::ChangeTag::Delete => deleted.push(change.value()),
                similar::ChangeTag::Insert => inserted.push(change.value()),
            }
        }
        flush_change(&mut out, &mut deleted, &mut inserted);
    }
    out
}

/// `start,count` of a hunk header: 1-based, `,count` left out when it is 1,
/// and for an empty range the line before it (so `0,0` at the top).
fn hunk_range(lines_before: usize, count: usize) -> String {
    match count {
        0 => format!("{lines_before},0"),
        1 => format!("{}", lines_before + 1),
        _ => format!("{},{count}", lines_before + 1),
    }
}

fn flush_change(out: &mut String, deleted: &mut Vec<&str>, inserted: &mut Vec<&str>) {
    for line in deleted.drain(..) {
        print_line(out, '-', line);
    }
    for line in inserted.drain(..) {
        print_line(out, '+', line);
    }
}

fn print_line(out: &mut String, marker: char, line: &str) {
    out.push(marker);
    out.push_str(line);
    if !line.ends_with('\n') {
        out.push_str("\n\\ No newline at end of file\n");
    }
}

/// Replaces the file at `path`, which held `expected` when it was read, by
/// `contents`: the write of `srtr repair --write` and `srtr fmt`.
///
/// It refuses, leaving the file as it is, when the file is read-only, or
/// when it no longer holds `expected` (the user changed it meanwhile); the
/// check is made again just before the new file takes its place. A file
/// with more than one hard link is rewritten in place, so that every link
/// still names it (not atomically: that cannot keep links); any other is
/// replaced atomically with [`write_atomic`].
#[allow(
    clippy::disallowed_methods,
    reason = "the atomic writer opens what it writes"
)]
pub fn replace_file(path: &Path, expected: &[u8], contents: &[u8]) -> io::Result<()> {
    let target = resolve_link(path)?;
    let metadata = fs::metadata(&target)?;
    if metadata.permissions().readonly() {
        return Err(io::Error::new(
            io::ErrorKind::PermissionDenied,
            "it is read-only; make it writable to let srtr change it",
        ));
    }
    let unchanged = || holds(&target, expected);
    unchanged()?;
    if std::os::unix::fs::MetadataExt::nlink(&metadata) > 1 {
        let mut file = OpenOptions::new().write(true).open(&target)?;
        unchanged()?;
        file.set_len(0)?;
        file.write_all(contents)?;
        return file.sync_all();
    }
    write_atomic_checked(&target, contents, &unchanged)
}

/// An error unless the file at `target` holds `expected`.
fn holds(target: &Path, expected: &[u8]) -> io::Result<()> {
    let mut now = Vec::new();
    crate::source_file::open_regular(target)?
        .take(expected.len() as u64 + 1)
        .read_to_end(&mut now)?;
    if now == expected {
        Ok(())
    } else {
        Err(io::Error::other(
            "it changed since srtr read it; nothing was written (run the command again)",
        ))
    }
}

/// One file for [`replace_files`]: what it held when read, and what it
/// should hold.
#[derive(Clone, Copy, Debug)]
pub struct FileChange<'a> {
    pub path: &'a Path,
    pub expected: &'a [u8],
    pub contents: &'a [u8],
}

/// Replaces every file of `changes` with [`replace_file`], in order, or
/// none of them: each is first checked to hold what was read (and to be
/// writable), so a file changed meanwhile stops the write before anything
/// is written; and when a later file cannot be replaced after all, those
/// already replaced get their old contents back (each only if it still
/// holds what srtr wrote). The error names the file at fault.
pub fn replace_files(changes: &[FileChange<'_>]) -> Result<(), (PathBuf, io::Error)> {
    for change in changes {
        let checked = resolve_link(change.path).and_then(|target| {
            if fs::metadata(&target)?.permissions().readonly() {
                return Err(io::Error::new(
                    io::ErrorKind::PermissionDenied,
                    "it is read-only; make it writable to let srtr change it",
                ));
            }
            holds(&target, change.expected)
        });
        checked.map_err(|error| (change.path.to_owned(), error))?;
    }
    for (i, change) in changes.iter().enumerate() {
        if let Err(error) = replace_file(change.path, change.expected, change.contents) {
            for done in changes[..i].iter().rev() {
                let _ = replace_file(done.path, done.contents, done.expected);
            }
            return Err((change.path.to_owned(), error));
        }
    }
    Ok(())
}

/// Writes `contents` to `path` so that the file is, at every moment and
/// after a crash, either the old one or the new one.
///
/// The bytes go to a new temporary file in the same directory (named
/// `.{name}.srtr-tmp-{pid}-{n}`, created exclusively), which is flushed to
/// disk, given the original file's permissions, and renamed over the target.
/// On any error the temporary file is removed and the target is untouched.
/// When `path` is a symbolic link the file it points to is replaced and the
/// link kept. The owner and group of a replaced file are kept as far as
/// the process may ([`keep_owner`]); the directory is synced after the
/// rename on a best-effort basis, as the new file is already in place by
/// then.
pub fn write_atomic(path: &Path, contents: &[u8]) -> io::Result<()> {
    write_atomic_checked(path, contents, &|| Ok(()))
}

/// [`write_atomic`] of what `fill` writes to the temporary file, for
/// contents too large to hold in memory (a decompressed recording): an
/// error from `fill` leaves the target as it is.
pub fn write_atomic_from(
    path: &Path,
    fill: &mut dyn FnMut(&mut File) -> io::Result<()>,
) -> io::Result<()> {
    write_atomic_with(path, fill, &|| Ok(()))
}

/// [`write_atomic`], with `check` run just before the rename: an error
/// there leaves the target as it is.
fn write_atomic_checked(
    path: &Path,
    contents: &[u8],
    check: &dyn Fn() -> io::Result<()>,
) -> io::Result<()> {
    write_atomic_with(path, &mut |file| file.write_all(contents), check)
}

/// The atomic write: what `fill` writes goes to a temporary file next to
/// the target, `check` runs, then the rename.
#[allow(
    clippy::disallowed_methods,
    reason = "the atomic writer renames its temporary file over the target"
)]
fn write_atomic_with(
    path: &Path,
    fill: &mut dyn FnMut(&mut File) -> io::Result<()>,
    check: &dyn Fn() -> io::Result<()>,
) -> io::Result<()> {
    let target = resolve_link(path)?;
    let Some(name) = target.file_name() else {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("`{}` does not name a file", path.display()),
        ));
    };
    let directory = match target.parent() {
        Some(parent) if !parent.as_os_str().is_empty() => parent,
        _ => Path::new("."),
    };
    let original = match fs::metadata(&target) {
        Ok(metadata) => Some(metadata),
        Err(error) if error.kind() == io::ErrorKind::NotFound => None,
        Err(error) => return Err(error),
    };

    let (temp_path, mut file) = create_temp(directory, &name.to_string_lossy())?;
    let written = (|| {
        fill(&mut file)?;
        if let Some(original) = &original {
            keep_owner(&file, original);
            file.set_permissions(original.permissions())?;
        }
        file.sync_all()?;
        drop(file);
        check()?;
        fs::rename(&temp_path, &target)
    })();
    if let Err(error) = written {
        // The temporary file is ours and useless now; failing to remove it
        // must not hide the error that matters.
        let _ = fs::remove_file(&temp_path);
        return Err(error);
    }
    if let Ok(directory) = File::open(directory) {
        let _ = directory.sync_all();
    }
    Ok(())
}

/// Gives the new file `file` the owner and group of the file it replaces,
/// as far as this process may: the owner only with privileges, the group
/// when the process belongs to it (as in a shared workspace). Best effort:
/// what cannot be kept is left as the process creates it.
fn keep_owner(file: &File, original: &fs::Metadata) {
    use std::os::unix::fs::MetadataExt;
    let (uid, gid) = (original.uid(), original.gid());
    if std::os::unix::fs::fchown(file, Some(uid), Some(gid)).is_err() {
        let _ = std::os::unix::fs::fchown(file, None, Some(gid));
    }
}

/// The file that writing to `path` should replace: the target of a symbolic
/// link, `path` itself otherwise (also when it does not exist yet).
fn resolve_link(path: &Path) -> io::Result<PathBuf> {
    match fs::symlink_metadata(path) {
        Ok(metadata) if metadata.file_type().is_symlink() => fs::canonicalize(path),
        Ok(_) => Ok(path.to_owned()),
        Err(error) if error.kind() == io::ErrorKind::NotFound => Ok(path.to_owned()),
        Err(error) => Err(error),
    }
}

/// Creates a fresh temporary file next to the target; the counter keeps
/// names unique within the process, `create_new` against everyone else.
/// Temporary files of this target left by a process that no longer runs (a
/// `kill -9` mid-write) are removed first.
#[allow(
    clippy::disallowed_methods,
    reason = "the atomic writer makes its temporary file"
)]
fn create_temp(directory: &Path, name: &str) -> io::Result<(PathBuf, File)> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    const ATTEMPTS: usize = 100;
    let pid = std::process::id();
    remove_stale_temps(directory, name);
    let mut attempt = 0;
    loop {
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let temp_path = directory.join(format!(".{name}.srtr-tmp-{pid}-{n}"));
        match OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&temp_path)
        {
            Ok(file) => return Ok((temp_path, file)),
            // Left behind by an earlier process with the same pid.
            Err(error) if error.kind() == io::ErrorKind::AlreadyExists && attempt < ATTEMPTS => {
                attempt += 1;
            }
            Err(error) => return Err(error),
        }
    }
}

/// Removes `.{name}.srtr-tmp-{pid}-{n}` files in `directory` whose process
/// is gone. Best effort: what cannot be removed stays.
#[allow(
    clippy::disallowed_methods,
    reason = "the atomic writer removes the temporary files of writers that died"
)]
fn remove_stale_temps(directory: &Path, name: &str) {
    let prefix = format!(".{name}.srtr-tmp-");
    let Ok(entries) = fs::read_dir(directory) else {
        return;
    };
    for entry in entries.flatten() {
        let file_name = entry.file_name();
        let Some(rest) = file_name.to_str().and_then(|n| n.strip_prefix(&prefix)) else {
            continue;
        };
        let Some(pid) = rest.split('-').next().and_then(|p| p.parse::<u32>().ok()) else {
            continue;
        };
        if pid != std::process::id() && !Path::new(&format!("/proc/{pid}")).exists() {
            let _ = fs::remove_file(entry.path());
        }
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use crate::span::Span;

    use super::*;

    /// The machine of `source`, which must check without errors.
    fn machine(source: &str) -> Machine {
        let analysis = crate::analyze(source);
        assert!(
            !analysis.has_errors(),
            "fixture has errors: {:?}",
            analysis.diagnostics
        );
        analysis.machine.expect("fixture has a machine")
    }

    fn id(machine: &Machine, name: &str) -> ParamId {
        machine
            .param_named(name)
            .expect("fixture declares the parameter")
    }

    /// The numbers 1 to `n`, one a line.
    fn numbers(n: usize) -> String {
        (1..=n).map(|i| format!("{i}\n")).collect()
    }

    /// `text` with line `number` (1-based) replaced by `line`.
    fn with_line(text: &str, number: usize, line: &str) -> String {
        text.split_inclusive('\n')
            .enumerate()
            .map(|(i, old)| {
                if i + 1 == number {
                    format!("{line}\n")
                } else {
                    old.to_owned()
                }
            })
            .collect()
    }

    const SOURCE: &str = "/// Winkel in Grad — größer\r\n\
        machine Grenze {\r\n\
        \x20 states A, B;\r\n\
        \x20 input x: num;\r\n\
        \x20 /// Größte Distanz — in Metern\r\n\
        \x20 param maxDist = 80 in [0, 500]; // Grenze: 80 → ?\r\n\
        \x20 param aim = pi / 50; /* π/50 */\r\n\
        \x20 param k = 2;\r\n\
        \x20 transition {\r\n\
        \x20   if (x < maxDist && x > k && x < aim) { return B; }\r\n\
        \x20   return A;\r\n\
        \x20 }\r\n\
        }\r\n";

    #[test]
    fn a_replaced_file_keeps_its_group() {
        use std::os::unix::fs::MetadataExt;
        let dir = tempfile::tempdir().expect("a temporary directory");
        let path = dir.path().join("params.yaml");
        fs::write(&path, "max_dist: 80.0").expect("writes");
        // A group other than the process's own, where the process may
        // choose one (root, in CI); otherwise the case says nothing.
        let other = 1;
        if std::os::unix::fs::chown(&path, None, Some(other)).is_err() {
            return;
        }
        replace_file(&path, b"max_dist: 80.0", b"max_dist: 80.01").expect("replaces");
        let metadata = fs::metadata(&path).expect("exists");
        assert_eq!(metadata.gid(), other);
        assert_eq!(fs::read(&path).expect("reads"), b"max_dist: 80.01");
    }

    #[test]
    fn edits_change_only_the_constants() {
        let machine = machine(SOURCE);
        let aim = machine.param(id(&machine, "aim")).value;
        let edits = param_edits(
            &machine,
            &[
                (id(&machine, "k"), -0.5),
                (id(&machine, "maxDist"), 80.01),
                (id(&machine, "aim"), aim),
            ],
        );
        assert_eq!(
            edits
                .iter()
                .map(|e| e.new_text.as_str())
                .collect::<Vec<_>>(),
            ["80.01", "-0.5"]
        );
        let expected = SOURCE
            .replace("maxDist = 80 in", "maxDist = 80.01 in")
            .replace("k = 2;", "k = -0.5;");
        assert_eq!(apply(SOURCE, &edits), expected);
    }

    #[test]
    fn an_expression_initializer_is_replaced_whole() {
        let machine = machine(SOURCE);
        let edits = param_edits(&machine, &[(id(&machine, "aim"), 0.07)]);
        assert_eq!(
            apply(SOURCE, &edits),
            SOURCE.replace("aim = pi / 50;", "aim = 0.07;")
        );
    }

    #[test]
    fn unchanged_unknown_and_non_finite_values_make_no_edit() {
        let machine = machine(SOURCE);
        let k = id(&machine, "k");
        assert_eq!(param_edits(&machine, &[(k, 2.0)]), []);
        assert_eq!(param_edits(&machine, &[(k, f64::NAN)]), []);
        assert_eq!(param_edits(&machine, &[(k, f64::INFINITY)]), []);
        assert_eq!(param_edits(&machine, &[(ParamId(99), 1.0)]), []);
        assert_eq!(apply(SOURCE, &[]), SOURCE);
    }

    #[test]
    fn the_last_value_of_a_parameter_wins() {
        let machine = machine(SOURCE);
        let k = id(&machine, "k");
        let edits = param_edits(&machine, &[(k, 3.0), (k, 4.0)]);
        assert_eq!(edits.len(), 1);
        assert_eq!(edits[0].new_text, "4");
        assert_eq!(&SOURCE[edits[0].span.range()], "2");
    }

    #[test]
    fn apply_skips_edits_it_cannot_make() {
        let source = "aä b";
        let edit = |start, end, text: &str| TextEdit {
            span: Span::new(start, end),
            new_text: text.to_owned(),
        };
        // Inside `ä`, past the end, and overlapping the edit before.
        assert_eq!(apply(source, &[edit(2, 3, "x")]), source);
        assert_eq!(apply(source, &[edit(4, 9, "x")]), source);
        assert_eq!(
            apply(source, &[edit(0, 1, "A"), edit(0, 3, "y"), edit(4, 5, "B")]),
            "Aä B"
        );
        // An empty span inserts.
        assert_eq!(apply(source, &[edit(3, 3, "!")]), "aä! b");
    }

    #[test]
    fn a_diff_of_equal_texts_is_empty() {
        assert_eq!(unified_diff("a/x", "b/x", "same\n", "same\n"), "");
        assert_eq!(unified_diff("a/x", "b/x", "", ""), "");
    }

    #[test]
    fn one_change_in_the_middle() {
        let old = numbers(10);
        let new = with_line(&old, 5, "five");
        assert_eq!(
            unified_diff("a/m.rsm", "b/m.rsm", &old, &new),
            "--- a/m.rsm\n+++ b/m.rsm\n\
             @@ -2,7 +2,7 @@\n 2\n 3\n 4\n-5\n+five\n 6\n 7\n 8\n"
        );
    }

    #[test]
    fn distant_changes_make_two_hunks() {
        let old = numbers(20);
        let new = with_line(&with_line(&old, 3, "three"), 15, "fifteen");
        assert_eq!(
            unified_diff("a/m.rsm", "b/m.rsm", &old, &new),
            "--- a/m.rsm\n+++ b/m.rsm\n\
             @@ -1,6 +1,6 @@\n 1\n 2\n-3\n+three\n 4\n 5\n 6\n\
             @@ -12,7 +12,7 @@\n 12\n 13\n 14\n-15\n+fifteen\n 16\n 17\n 18\n"
        );
    }

    #[test]
    fn changes_six_lines_apart_share_a_hunk() {
        let old = numbers(20);
        let new = with_line(&with_line(&old, 3, "three"), 10, "ten");
        assert_eq!(
            unified_diff("a/m.rsm", "b/m.rsm", &old, &new),
            "--- a/m.rsm\n+++ b/m.rsm\n\
             @@ -1,13 +1,13 @@\n 1\n 2\n-3\n+three\n 4\n 5\n 6\n 7\n 8\n 9\n-10\n+ten\n 11\n 12\n 13\n"
        );
    }

    #[test]
    fn changes_seven_lines_apart_do_not() {
        let old = numbers(20);
        let new = with_line(&with_line(&old, 3, "three"), 11, "eleven");
        assert_eq!(
            unified_diff("a/m.rsm", "b/m.rsm", &old, &new),
            "--- a/m.rsm\n+++ b/m.rsm\n\
             @@ -1,6 +1,6 @@\n 1\n 2\n-3\n+three\n 4\n 5\n 6\n\
             @@ -8,7 +8,7 @@\n 8\n 9\n 10\n-11\n+eleven\n 12\n 13\n 14\n"
        );
    }

    #[test]
    fn first_and_last_lines() {
        assert_eq!(
            unified_diff("a/m", "b/m", "1\n2\n3\n", "one\n2\nthree\n"),
            "--- a/m\n+++ b/m\n@@ -1,3 +1,3 @@\n-1\n+one\n 2\n-3\n+three\n"
        );
        assert_eq!(
            unified_diff("a/m", "b/m", "1\n", "2\n"),
            "--- a/m\n+++ b/m\n@@ -1 +1 @@\n-1\n+2\n"
        );
    }

    #[test]
    fn insertions_and_deletions() {
        let old = numbers(10);
        let new = old.replace("5\n", "5\nx\n");
        assert_eq!(
            unified_diff("a/m", "b/m", &old, &new),
            "--- a/m\n+++ b/m\n@@ -3,6 +3,7 @@\n 3\n 4\n 5\n+x\n 6\n 7\n 8\n"
        );
        assert_eq!(
            unified_diff("a/m", "b/m", "", "a\n"),
            "--- a/m\n+++ b/m\n@@ -0,0 +1 @@\n+a\n"
        );
        assert_eq!(
            unified_diff("a/m", "b/m", "a\nb\n", ""),
            "--- a/m\n+++ b/m\n@@ -1,2 +0,0 @@\n-a\n-b\n"
        );
    }

    #[test]
    fn a_missing_final_newline_is_marked() {
        assert_eq!(
            unified_diff("a/m", "b/m", "a\nb", "a\nc"),
            "--- a/m\n+++ b/m\n@@ -1,2 +1,2 @@\n a\n-b\n\\ No newline at end of file\n+c\n\\ No newline at end of file\n"
        );
        assert_eq!(
            unified_diff("a/m", "b/m", "a\nb", "a\nb\n"),
            "--- a/m\n+++ b/m\n@@ -1,2 +1,2 @@\n a\n-b\n\\ No newline at end of file\n+b\n"
        );
        assert_eq!(
            unified_diff("a/m", "b/m", "x\na\nb", "y\na\nb"),
            "--- a/m\n+++ b/m\n@@ -1,3 +1,3 @@\n-x\n+y\n a\n b\n\\ No newline at end of file\n"
        );
    }

    #[test]
    fn crlf_lines_are_kept_as_they_are() {
        assert_eq!(
            unified_diff("a/m", "b/m", "a\r\nb\r\nc\r\n", "a\r\nB\r\nc\r\n"),
            "--- a/m\n+++ b/m\n@@ -1,3 +1,3 @@\n a\r\n-b\r\n+B\r\n c\r\n"
        );
        // A change of line ending alone is a change.
        assert_eq!(
            unified_diff("a/m", "b/m", "a\r\n", "a\n"),
            "--- a/m\n+++ b/m\n@@ -1 +1 @@\n-a\r\n+a\n"
        );
    }

    #[test]
    fn a_repair_diff() {
        let machine = machine(SOURCE);
        let edits = param_edits(&machine, &[(id(&machine, "maxDist"), 80.01)]);
        let new = apply(SOURCE, &edits);
        assert_eq!(
            unified_diff("a/grenze.rsm", "b/grenze.rsm", SOURCE, &new),
            "--- a/grenze.rsm\n+++ b/grenze.rsm\n@@ -3,7 +3,7 @@\n\
             \x20\x20 states A, B;\r\n\
             \x20\x20 input x: num;\r\n\
             \x20\x20 /// Größte Distanz — in Metern\r\n\
             -  param maxDist = 80 in [0, 500]; // Grenze: 80 → ?\r\n\
             +  param maxDist = 80.01 in [0, 500]; // Grenze: 80 → ?\r\n\
             \x20\x20 param aim = pi / 50; /* π/50 */\r\n\
             \x20\x20 param k = 2;\r\n\
             \x20\x20 transition {\r\n"
        );
    }

    #[test]
    fn large_inputs_stay_cheap() {
        let old = numbers(20_000);
        let new = with_line(&with_line(&old, 10, "x"), 19_990, "y");
        let diff = unified_diff("a/m", "b/m", &old, &new);
        assert_eq!(diff.matches("@@ -").count(), 2);
        assert_eq!(patch(&old, &diff), new);

        // Nothing in common: the worst case, quadratic in time only.
        let old: String = (0..1000).map(|i| format!("a{i}\n")).collect();
        let new: String = (0..1000).map(|i| format!("b{i}\n")).collect();
        let diff = unified_diff("a/m", "b/m", &old, &new);
        assert!(diff.starts_with("--- a/m\n+++ b/m\n@@ -1,1000 +1,1000 @@\n-a0\n"));
        assert_eq!(patch(&old, &diff), new);
    }

    /// Applies a diff printed by [`unified_diff`] to `old`, checking every
    /// context and deleted line against it.
    fn patch(old: &str, diff: &str) -> String {
        let old_lines: Vec<&str> = old.split_inclusive('\n').collect();
        let mut out = String::new();
        let mut next_old = 0;
        let mut lines = diff.split_inclusive('\n').skip(2).peekable();
        while let Some(header) = lines.next() {
            let range = header
                .strip_prefix("@@ -")
                .and_then(|rest| rest.split(' ').next())
                .expect("a hunk header");
            let (start, count) = match range.split_once(',') {
                Some((start, count)) => (start, count),
                None => (range, "1"),
            };
            let start: usize = start.parse().expect("a line number");
            let count: usize = count.parse().expect("a line count");
            let first = if count == 0 { start } else { start - 1 };
            for line in &old_lines[next_old..first] {
                out.push_str(line);
            }
            next_old = first;
            while let Some(line) = lines.next_if(|line| !line.starts_with("@@")) {
                let mut text = line[1..].to_owned();
                if lines.next_if(|l| l.starts_with('\\')).is_some() {
                    text.pop();
                }
                match line.as_bytes()[0] {
                    b' ' | b'-' => {
                        assert_eq!(old_lines[next_old], text, "context or deletion");
                        next_old += 1;
                        if line.starts_with(' ') {
                            out.push_str(&text);
                        }
                    }
                    b'+' => out.push_str(&text),
                    other => panic!("unexpected line marker {other}"),
                }
            }
        }
        for line in &old_lines[next_old..] {
            out.push_str(line);
        }
        out
    }

    /// The length of a longest common subsequence, by dynamic programming.
    fn lcs_len(old: &[&str], new: &[&str]) -> usize {
        let mut table = vec![vec![0; new.len() + 1]; old.len() + 1];
        for i in (0..old.len()).rev() {
            for j in (0..new.len()).rev() {
                table[i][j] = if old[i] == new[j] {
                    table[i + 1][j + 1] + 1
                } else {
                    table[i + 1][j].max(table[i][j + 1])
                };
            }
        }
        table[0][0]
    }

    /// Texts of a few lines from a small alphabet, so that they share lines.
    fn text() -> impl Strategy<Value = String> {
        (
            prop::collection::vec(prop::sample::select(vec!["a", "b", "c", "d\r"]), 0..12),
            any::<bool>(),
        )
            .prop_map(|(lines, final_newline)| {
                let mut text = lines.join("\n");
                if final_newline && !text.is_empty() {
                    text.push('\n');
                }
                text
            })
    }

    proptest! {
        #[test]
        fn the_diff_is_a_shortest_one(old in text(), new in text()) {
            let old_lines: Vec<&str> = old.split_inclusive('\n').collect();
            let new_lines: Vec<&str> = new.split_inclusive('\n').collect();
            let diff = unified_diff("a/m", "b/m", &old, &new);
            let changed = |sign: char| {
                diff.lines().skip(2).filter(|l| l.starts_with(sign)).count()
            };
            let common = lcs_len(&old_lines, &new_lines);
            prop_assert_eq!(changed('-'), old_lines.len() - common);
            prop_assert_eq!(changed('+'), new_lines.len() - common);
        }

        #[test]
        fn the_diff_applies(old in text(), new in text()) {
            let diff = unified_diff("a/m", "b/m", &old, &new);
            if old == new {
                prop_assert_eq!(diff, "");
            } else {
                prop_assert_eq!(patch(&old, &diff), new);
            }
        }
    }

    #[test]
    fn replace_file_never_overwrites_a_change_made_since_the_read() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let path = dir.path().join("m.rsm");
        fs::write(&path, "read by srtr").expect("writes");
        // The user saves their own edit while the repair runs.
        fs::write(&path, "the user's edit").expect("writes");
        let error = replace_file(&path, b"read by srtr", b"repaired").expect_err("refused");
        assert_eq!(
            error.to_string(),
            "it changed since srtr read it; nothing was written (run the command again)"
        );
        assert_eq!(fs::read_to_string(&path).expect("reads"), "the user's edit");
        replace_file(&path, b"the user's edit", b"repaired").expect("unchanged: replaced");
        assert_eq!(fs::read_to_string(&path).expect("reads"), "repaired");
        assert!(replace_file(&dir.path().join("missing.rsm"), b"", b"x").is_err());
    }

    #[test]
    fn replace_files_writes_all_or_none() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let yaml = dir.path().join("attacker.yaml");
        let rsm = dir.path().join("attacker.rsm");
        fs::write(&yaml, "max_dist: 80.0").expect("writes");
        fs::write(&rsm, "the user's edit").expect("writes");
        let changes = [
            FileChange {
                path: &yaml,
                expected: b"max_dist: 80.0",
                contents: b"max_dist: 80.01",
            },
            FileChange {
                path: &rsm,
                expected: b"maxDist = 80",
                contents: b"maxDist = 80.01",
            },
        ];
        // The second file changed since it was read: neither is written,
        // the first not even for a moment.
        let (path, error) = replace_files(&changes).expect_err("refused");
        assert_eq!(path, rsm);
        assert!(
            error
                .to_string()
                .starts_with("it changed since srtr read it")
        );
        assert_eq!(fs::read_to_string(&yaml).expect("reads"), "max_dist: 80.0");
        assert_eq!(fs::read_to_string(&rsm).expect("reads"), "the user's edit");
        fs::write(&rsm, "maxDist = 80").expect("writes");
        replace_files(&changes).expect("both unchanged: replaced");
        assert_eq!(fs::read_to_string(&yaml).expect("reads"), "max_dist: 80.01");
        assert_eq!(fs::read_to_string(&rsm).expect("reads"), "maxDist = 80.01");
    }

    #[test]
    fn write_atomic_creates_and_replaces() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let path = dir.path().join("m.rsm");
        write_atomic(&path, b"first").expect("creates");
        assert_eq!(fs::read(&path).expect("read"), b"first");
        write_atomic(&path, "zweite — größer\r\n".as_bytes()).expect("replaces");
        assert_eq!(
            fs::read_to_string(&path).expect("read"),
            "zweite — größer\r\n"
        );
        assert_eq!(entries(dir.path()), ["m.rsm"]);
    }

    #[test]
    fn write_atomic_leaves_the_target_alone_on_error() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        // Renaming a file over a non-empty directory fails.
        let target = dir.path().join("m.rsm");
        fs::create_dir(&target).expect("mkdir");
        fs::write(target.join("inside"), "kept").expect("write");
        assert!(write_atomic(&target, b"new").is_err());
        assert_eq!(
            fs::read_to_string(target.join("inside")).expect("read"),
            "kept"
        );
        assert_eq!(entries(dir.path()), ["m.rsm"]);

        let missing = dir.path().join("no such dir").join("m.rsm");
        assert!(write_atomic(&missing, b"new").is_err());
        assert!(write_atomic(Path::new("/"), b"new").is_err());
    }

    #[cfg(unix)]
    #[test]
    fn write_atomic_keeps_permissions_and_links() {
        use std::os::unix::fs::{PermissionsExt, symlink};

        let dir = tempfile::tempdir().expect("a temporary directory");
        let path = dir.path().join("m.rsm");
        fs::write(&path, "old").expect("write");
        fs::set_permissions(&path, fs::Permissions::from_mode(0o640)).expect("chmod");
        write_atomic(&path, b"new").expect("replaces");
        let mode = fs::metadata(&path).expect("stat").permissions().mode();
        assert_eq!(mode & 0o777, 0o640);

        let link = dir.path().join("link.rsm");
        symlink(&path, &link).expect("symlink");
        write_atomic(&link, b"through the link").expect("writes");
        assert!(
            fs::symlink_metadata(&link)
                .expect("stat")
                .file_type()
                .is_symlink()
        );
        assert_eq!(fs::read_to_string(&path).expect("read"), "through the link");
        assert_eq!(entries(dir.path()), ["link.rsm", "m.rsm"]);
    }

    /// The names in `dir`, sorted: no temporary file may be left behind.
    fn entries(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = fs::read_dir(dir)
            .expect("list")
            .map(|entry| {
                entry
                    .expect("entry")
                    .file_name()
                    .to_string_lossy()
                    .into_owned()
            })
            .collect();
        names.sort();
        names
    }
}
