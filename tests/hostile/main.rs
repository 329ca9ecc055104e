//! The hostile-input suite: every input surface — machine, project file,
//! traces, the server's stdin, the files `--write` touches — against hostile
//! content, sizes, depths and file types. Each case asserts the documented
//! outcome: a clear error naming the place, the right exit status, an answer
//! within a time bound and memory within a bound, and (for the server) that
//! it still answers afterwards.
//!
//! The bounds are guards against hangs and runaway memory, not speed
//! targets: a case that takes a tenth of its bound passes like one that
//! takes a hundredth. Speed is measured by the benchmarks.

#[path = "../common/mod.rs"]
mod common;
#[path = "../../core/benches/fixtures/mod.rs"]
mod fixtures;
#[path = "../common/lsp.rs"]
mod lsp;
#[path = "../../lsp/tests/support/mod.rs"]
mod support;

mod depth;
mod files;
mod gate;
mod paths;
mod ros2;
mod server;
mod sizes;
mod terminal;
mod write;

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::Duration;

/// The most any case may take before it counts as a hang.
pub const TIME_BOUND: Duration = Duration::from_secs(60);
/// The address space any case may use: `/dev/zero` read whole would pass it
/// in seconds.
pub const MEMORY_BOUND: u64 = 4 << 30;

/// `srtr ARGS…` from the repository root, killed after [`TIME_BOUND`] and
/// limited to [`MEMORY_BOUND`] of address space (through util-linux's
/// `prlimit` and coreutils' `timeout`). A kill fails the case.
pub fn bounded(args: &[&str]) -> Output {
    bounded_in(&common::root(), args)
}

/// [`bounded`], run in `dir`.
pub fn bounded_in(dir: &Path, args: &[&str]) -> Output {
    bounded_with(dir, args, &[])
}

/// [`bounded_in`], with each of `env` set (`Some`) or removed (`None`).
pub fn bounded_with(dir: &Path, args: &[&str], env: &[(&str, Option<&str>)]) -> Output {
    let mut command = Command::new("prlimit");
    command
        .arg(format!("--as={MEMORY_BOUND}"))
        .arg("--")
        .arg("timeout")
        .arg("--signal=KILL")
        .arg(TIME_BOUND.as_secs().to_string())
        .arg(env!("CARGO_BIN_EXE_srtr"))
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null());
    for (name, value) in env {
        match value {
            Some(value) => command.env(name, value),
            None => command.env_remove(name),
        };
    }
    let output = command.output().expect("prlimit and timeout run");
    assert_ne!(
        output.status.code(),
        Some(137),
        "srtr {args:?} was killed after {TIME_BOUND:?}\n{}",
        common::stderr(&output)
    );
    assert_ne!(
        output.status.code(),
        Some(134),
        "srtr {args:?} aborted\n{}",
        common::stderr(&output)
    );
    assert!(
        output.status.code().is_some(),
        "srtr {args:?} died of a signal: {:?}\n{}",
        output.status,
        common::stderr(&output)
    );
    output
}

/// Asserts exit status `code` and that `text` holds every one of `needles`.
pub fn expect(output: &Output, code: i32, needles: &[&str]) {
    let text = format!("{}{}", common::stdout(output), common::stderr(output));
    assert_eq!(output.status.code(), Some(code), "{text}");
    for needle in needles {
        assert!(text.contains(needle), "no {needle:?} in\n{text}");
    }
}

/// A fresh copy of samples/fig3 for case `name`.
pub fn fig3(name: &str) -> std::path::PathBuf {
    common::fig3_copy(&format!("hostile_{name}"))
}

/// Rewrites the file at `path` with `change` applied to its text.
pub fn rewrite(path: &Path, change: impl FnOnce(String) -> String) {
    let text = std::fs::read_to_string(path).expect("reads");
    std::fs::write(path, change(text)).expect("writes");
}

/// Makes a FIFO at `path`.
pub fn mkfifo(path: &Path) {
    let status = Command::new("mkfifo")
        .arg(path)
        .status()
        .expect("mkfifo runs");
    assert!(status.success(), "mkfifo {}", path.display());
}
