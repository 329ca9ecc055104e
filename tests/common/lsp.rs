//! `srtr lsp`, the built binary, started for a test with a client on its
//! stdio. Included (with `#[path]`) by the tests that also include the
//! client, `lsp/tests/support`, as `crate::support`.

// Each test binary uses its own subset.
#![allow(dead_code)]

use std::process::Stdio;

use tokio::process::{Child, ChildStdin, ChildStdout};

use crate::support::TestClient;

pub type Client = TestClient<ChildStdout, ChildStdin>;

/// The server started, and a client on it; `stderr` is where its log goes.
/// The process is killed when the returned child is dropped.
pub fn start(stderr: Stdio) -> (Child, Client) {
    start_with(stderr, &[])
}

/// [`start`], with each of `env` set in the server's environment.
pub fn start_with(stderr: Stdio, env: &[(&str, &std::path::Path)]) -> (Child, Client) {
    let mut child = tokio::process::Command::new(env!("CARGO_BIN_EXE_srtr"))
        .arg("lsp")
        .envs(env.iter().copied())
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(stderr)
        .kill_on_drop(true)
        .spawn()
        .expect("srtr lsp starts");
    let stdin = child.stdin.take().expect("stdin");
    let stdout = child.stdout.take().expect("stdout");
    (child, TestClient::new(stdout, stdin))
}
