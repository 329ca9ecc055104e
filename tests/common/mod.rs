//! Helpers shared by the end-to-end tests: running the built binary from the
//! repository root and making scratch copies of the fig3 project.

// Each test binary uses its own subset.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

/// `srtr ARGS…` run from the repository root.
pub fn srtr(args: &[&str]) -> Output {
    run(env!("CARGO_BIN_EXE_srtr"), args)
}

/// Any program run from the repository root.
pub fn run(program: &str, args: &[&str]) -> Output {
    Command::new(program)
        .args(args)
        .current_dir(root())
        .output()
        .unwrap_or_else(|e| panic!("run {program}: {e}"))
}

/// Python 3 with the PyPI packages scripts/test installs on its path: they
/// go to `$SRTR_PYTHON_TARGET`, by default `~/.cache/srtr-python`
/// (scripts/lib/install.sh), so that a plain `cargo test` finds them too.
pub fn python3() -> Command {
    let target = std::env::var_os("SRTR_PYTHON_TARGET")
        .map(PathBuf::from)
        .or_else(|| {
            let cache = std::env::var_os("XDG_CACHE_HOME")
                .map(PathBuf::from)
                .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")))?;
            Some(cache.join("srtr-python"))
        });
    let mut paths: Vec<PathBuf> = target.into_iter().collect();
    if let Some(existing) = std::env::var_os("PYTHONPATH") {
        paths.extend(std::env::split_paths(&existing));
    }
    let mut command = Command::new("python3");
    if let Ok(joined) = std::env::join_paths(paths) {
        command.env("PYTHONPATH", joined);
    }
    command.current_dir(root());
    command
}

pub fn stdout(output: &Output) -> String {
    String::from_utf8_lossy(&output.stdout).into_owned()
}

pub fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// A fresh folder `NAME` under the target's temporary folder holding a copy
/// of the fig3 project (machine, srtr.toml, trace).
pub fn fig3_copy(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("traces")).expect("create scratch folder");
    for file in ["attacker.rsm", "srtr.toml", "traces/run1.jsonl"] {
        std::fs::copy(root().join("samples/fig3").join(file), dir.join(file)).expect("copy");
    }
    dir
}

/// A copy of the folder `from` (its subfolders too) at `to`.
pub fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap_or_else(|e| panic!("create {}: {e}", to.display()));
    for entry in std::fs::read_dir(from).unwrap_or_else(|e| panic!("read {}: {e}", from.display()))
    {
        let entry = entry.expect("a folder entry");
        let target = to.join(entry.file_name());
        if entry.file_type().expect("a file type").is_dir() {
            copy_dir(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), &target)
                .unwrap_or_else(|e| panic!("copy {}: {e}", entry.path().display()));
        }
    }
}

/// A fresh folder `NAME` under the target's temporary folder holding a copy
/// of `samples/SAMPLE`, whole.
pub fn sample_copy(sample: &str, name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    copy_dir(&root().join("samples").join(sample), &dir);
    dir
}

/// `path` as the binary shows it: relative to the repository root (its
/// working directory in these tests) when it lies below it.
#[allow(dead_code)] // Not every test file compares shown paths.
pub fn shown(path: &Path) -> String {
    path.strip_prefix(root())
        .unwrap_or(path)
        .display()
        .to_string()
}

pub fn arg(path: &Path) -> &str {
    path.to_str().expect("UTF-8 path")
}

/// `tests/interop/ros2_bags.py write DIR ARGS…`: a ROS 2 recording written
/// by `rosbags` or `mcap-ros2-support` into the fresh folder `dir`, with the
/// elements srtr must read from it (expected.jsonl).
pub fn write_ros2_bag(dir: &Path, args: &[&str]) {
    let _ = std::fs::remove_dir_all(dir);
    let output = python3()
        .args(["tests/interop/ros2_bags.py", "write", arg(dir)])
        .args(args)
        .output()
        .expect("python3 runs");
    assert!(
        output.status.success(),
        "{}{}",
        stdout(&output),
        stderr(&output)
    );
}
