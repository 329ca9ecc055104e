//! srtr-lsp: the language server of srtr (SPEC §8), a thin layer over
//! `srtr-core` on `tower-lsp-server` and tokio.
//!
//! [`document`] keeps the open documents (incremental sync and reparse),
//! [`position`] converts UTF-16 positions, [`from_proto`] and [`to_proto`]
//! convert between LSP's types and core's, [`paths`] says when two paths
//! are one file, [`world`] holds the projects and selected timesteps,
//! [`handlers`] answers one request (or command) each by calling core, and
//! [`server`] ties them to the protocol through one request path. The
//! server decides nothing about machines itself.

#![deny(clippy::print_stdout, clippy::print_stderr)]

pub mod capabilities;
pub mod document;
pub mod framing;
pub mod from_proto;
pub mod handlers;
pub mod paths;
pub mod position;
pub mod server;
pub mod to_proto;
pub mod world;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use tokio::io::{AsyncRead, AsyncWrite};
use tower_lsp_server::{LspService, Server as Transport};

pub use server::Server;

/// How many messages the transport handles at once (its default is 4).
const MESSAGES_AT_ONCE: usize = 64;

/// How long the tasks still running when the client leaves may take.
const EXIT_GRACE: std::time::Duration = std::time::Duration::from_secs(2);

/// Serves one client over `input` and `output` until it exits; whether it
/// asked to shut down first (the exit status of `srtr lsp` says so, as LSP
/// wants). Every frame passes [`framing`] first, so one malformed message
/// is logged and skipped instead of ending the session.
pub async fn serve(input: impl AsyncRead + Unpin, output: impl AsyncWrite) -> bool {
    let shutdown = Arc::new(AtomicBool::new(false));
    let flag = shutdown.clone();
    let order = Arc::new(server::order::Order::default());
    let for_server = order.clone();
    let (service, socket) = LspService::new(move |client| Server::new(client, flag, for_server));
    let service = server::order::Ordered::new(service, order);
    let (checked_in, checked_out) = tokio::io::duplex(1 << 16);
    let guard = framing::forward_logging_to_stderr(input, checked_in);
    // Requests that wait (a picture, a repair) must not take every slot of
    // the transport: past its limit it reads no further message, and so
    // answers none. Work is bounded where it runs (`server/work.rs`).
    let serving = Transport::new(checked_out, output, socket)
        .concurrency_level(MESSAGES_AT_ONCE)
        .serve(service);
    tokio::pin!(guard, serving);
    tokio::select! {
        () = &mut serving => {}
        // The input ended, or `exit` came: the transport ends once its
        // tasks do, but one awaiting an answer from a client that has gone
        // never would. They get a moment, then the session ends anyway.
        () = &mut guard => {
            let _ = tokio::time::timeout(EXIT_GRACE, serving).await;
        }
    }
    shutdown.load(Ordering::SeqCst)
}

/// `srtr lsp`: serves on stdin and stdout; whether the client asked to shut
/// down before it exited.
pub fn run_stdio() -> std::io::Result<bool> {
    // These threads route messages; the deep work runs on threads with
    // core's big stack, started for it (`server/work.rs`), so that the
    // process does not reserve 256 MiB for each of a dozen idle threads.
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .thread_stack_size(server::work::RUNTIME_STACK)
        .max_blocking_threads(8)
        .build()?;
    let shut_down = runtime.block_on(serve(tokio::io::stdin(), tokio::io::stdout()));
    // A repair still running after `exit` does not keep the process.
    runtime.shutdown_timeout(std::time::Duration::from_millis(200));
    Ok(shut_down)
}
