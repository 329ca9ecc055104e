//! Where the server's work runs, so that no request waits on work it did
//! not ask for and the process reserves little address space.
//!
//! The runtime's own threads have [`RUNTIME_STACK`]: they route messages,
//! take snapshots and drop them. Everything that walks a machine (parsing
//! and analysing a document, a handler, diagnostics, a picture, a repair,
//! a project reload) runs on a thread of its own with core's
//! [`STACK_SIZE`](srtr_core::syntax::STACK_SIZE), started for the job and
//! gone after it, so the big stacks exist only while work runs. Jobs wait
//! for room in their [`Lane`]: requests and pictures have separate ones,
//! so a state graph that takes half a minute never holds a hover back.
//! Reloads take no lane: `project.rs` runs at most one per project.
//!
//! It decides nothing about what runs when beyond that; handlers and the
//! order of messages are `server/mod.rs`'s business.

use std::sync::Arc;

use srtr_core::syntax::STACK_SIZE;
use tokio::sync::{Semaphore, oneshot};

/// The stack of the runtime's threads: enough to drop a document nested
/// to `syntax::MAX_DEPTH` (its trees drop recursively: 4 MiB in a debug
/// build), with room to spare. Nothing walks a machine on them.
pub const RUNTIME_STACK: usize = 16 << 20;

/// How many request jobs (handlers, diagnostics) run at once.
const REQUEST_JOBS: usize = 4;
/// How many long jobs (pictures, repairs) run at once.
const LONG_JOBS: usize = 2;

/// The kind of work a job is, each with its own bound.
#[derive(Clone, Copy, Debug)]
pub enum Lane {
    /// Answering a request or computing diagnostics: quick, from a snapshot.
    Request,
    /// Work whose cost the input decides: `srtr.stateGraph`,
    /// `srtr.timeline`, a repair.
    Long,
}

/// Why a job gave no value.
#[derive(Debug)]
pub enum Failure {
    /// It panicked, with this message.
    Panicked(String),
    /// No thread could be started for it.
    NoThread(String),
}

/// The lanes' room.
#[derive(Debug)]
pub struct Workers {
    request: Arc<Semaphore>,
    long: Arc<Semaphore>,
}

impl Default for Workers {
    fn default() -> Self {
        Workers {
            request: Arc::new(Semaphore::new(REQUEST_JOBS)),
            long: Arc::new(Semaphore::new(LONG_JOBS)),
        }
    }
}

impl Workers {
    /// Runs `f` on a deep thread once `lane` has room. The room is given
    /// back when `f` ends, even if the caller stopped waiting (a request
    /// cancelled): the lane's bound counts threads, not waiters.
    pub async fn run<T: Send + 'static>(
        &self,
        lane: Lane,
        f: impl FnOnce() -> T + Send + 'static,
    ) -> Result<T, Failure> {
        let room = match lane {
            Lane::Request => &self.request,
            Lane::Long => &self.long,
        };
        // The semaphores are never closed.
        let permit = room.clone().acquire_owned().await.ok();
        spawn(move || {
            let value = f();
            drop(permit);
            value
        })
        .await
    }
}

/// Runs `f` on a deep thread of its own, in no lane.
pub async fn spawn<T: Send + 'static>(
    f: impl FnOnce() -> T + Send + 'static,
) -> Result<T, Failure> {
    let (sender, receiver) = oneshot::channel();
    let started = std::thread::Builder::new()
        .name("srtr-work".to_owned())
        .stack_size(STACK_SIZE)
        .spawn(move || {
            let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
            let _ = sender.send(result);
        });
    if let Err(error) = started {
        return Err(Failure::NoThread(error.to_string()));
    }
    match receiver.await {
        Ok(Ok(value)) => Ok(value),
        Ok(Err(panic)) => Err(Failure::Panicked(panic_message(&*panic))),
        // The thread ended without sending: only a panic while sending.
        Err(_) => Err(Failure::Panicked(
            "the job ended without a result".to_owned(),
        )),
    }
}

/// Runs `f` on a deep thread and waits for it here, blocking this thread:
/// for the work a notification must finish before the next message is
/// looked at (a document parsed before its first change applies).
pub fn now<T: Send>(f: impl FnOnce() -> T + Send) -> Result<T, Failure> {
    std::thread::scope(|scope| {
        let started = std::thread::Builder::new()
            .name("srtr-work".to_owned())
            .stack_size(STACK_SIZE)
            .spawn_scoped(scope, f);
        match started {
            Ok(thread) => thread
                .join()
                .map_err(|panic| Failure::Panicked(panic_message(&*panic))),
            Err(error) => Err(Failure::NoThread(error.to_string())),
        }
    })
}

pub fn panic_message(panic: &(dyn std::any::Any + Send)) -> String {
    panic
        .downcast_ref::<&str>()
        .map(|s| (*s).to_owned())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic without a message".to_owned())
}
