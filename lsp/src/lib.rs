//! srtr-lsp: the language server of srtr (SPEC §8), a thin layer over
//! `srtr-core` on `tower-lsp-server` and tokio.
//!
//! [`document`] keeps the open documents (incremental sync and reparse),
//! [`position`] converts UTF-16 positions, [`world`] holds the projects and
//! selected timesteps, [`handlers`] answers one request each by calling
//! core, and [`server`] ties them to the protocol. The server decides
//! nothing about machines itself.

#![deny(clippy::print_stdout, clippy::print_stderr)]

pub mod capabilities;
pub mod convert;
pub mod document;
pub mod handlers;
pub mod position;
pub mod server;
pub mod world;

use tokio::io::{AsyncRead, AsyncWrite};
use tower_lsp_server::{LspService, Server as Transport};

pub use server::Server;

/// Serves one client over `input` and `output` until it exits.
pub async fn serve(input: impl AsyncRead + Unpin, output: impl AsyncWrite) {
    let (service, socket) = LspService::new(Server::new);
    Transport::new(input, output, socket).serve(service).await;
}

/// `srtr lsp`: serves on stdin and stdout.
pub fn run_stdio() -> std::io::Result<()> {
    // Analyses, hovers and repairs run on these threads: each gets the stack
    // a machine nested as deep as core analyses needs.
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .thread_stack_size(srtr_core::syntax::STACK_SIZE)
        .max_blocking_threads(8)
        .build()?;
    runtime.block_on(serve(tokio::io::stdin(), tokio::io::stdout()));
    // A repair still running after `exit` does not keep the process.
    runtime.shutdown_timeout(std::time::Duration::from_millis(200));
    Ok(())
}
