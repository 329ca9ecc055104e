//! Where the server's work runs, so that no request waits on work it did
//! not ask for and the process reserves little address space.
//!
//! The runtime's own threads have [`RUNTIME_STACK`]: they route messages,
//! take snapshots and drop them. Everything that walks a machine (parsing
//! and analysing a document, a handler, diagnostics, a picture, a repair,
//! a project reload) runs on a thread with core's
//! [`STACK_SIZE`](srtr_core::syntax::STACK_SIZE). Those threads are kept
//! in small pools, one per [`Lane`], each thread started when work comes
//! and none free, and ended after [`KEEP_ALIVE`] without work: the big
//! stacks exist only while there is work, and starting a thread (a
//! millisecond on a loaded machine) is not paid per message. The lanes are
//! separate so that a state graph that takes half a minute never holds a
//! hover back, nor hovers a document's parse. Reloads take no lane:
//! `project.rs` runs at most one per project, on a thread of its own.
//!
//! It decides nothing about what runs when beyond that; handlers and the
//! order of messages are `server/mod.rs`'s business.

use std::collections::VecDeque;
use std::sync::{Arc, Condvar, Mutex, PoisonError};
use std::time::Duration;

use srtr_core::syntax::STACK_SIZE;
use tokio::sync::oneshot;

/// The stack of the runtime's threads: enough to drop a document nested
/// to `syntax::MAX_DEPTH` (its trees drop recursively: 4 MiB in a debug
/// build), with room to spare. Nothing walks a machine on them.
pub const RUNTIME_STACK: usize = 16 << 20;

/// How long a pool's thread waits for work before it ends.
const KEEP_ALIVE: Duration = Duration::from_secs(5);

/// The kind of work a job is, each with its own threads.
#[derive(Clone, Copy, Debug)]
pub enum Lane {
    /// Answering a request or computing diagnostics: quick, from a snapshot.
    Request,
    /// Work whose cost the input decides: `srtr.stateGraph`,
    /// `srtr.timeline`, a repair.
    Long,
    /// Parsing and analysing an opened document (`order.rs` keeps the
    /// messages after it waiting).
    Document,
}

/// Why a job gave no value.
#[derive(Debug)]
pub enum Failure {
    /// It panicked, with this message.
    Panicked(String),
    /// No thread could be started for it.
    NoThread(String),
}

/// The lanes' pools.
#[derive(Debug)]
pub struct Workers {
    document: Arc<Pool>,
    request: Arc<Pool>,
    long: Arc<Pool>,
}

impl Default for Workers {
    fn default() -> Self {
        Workers {
            // Opened documents are parsed side by side (`order.rs`), one
            // per core of a small machine; changes wait for it one at a
            // time.
            document: Pool::new(2),
            request: Pool::new(4),
            long: Pool::new(2),
        }
    }
}

impl Workers {
    /// Runs `f` in `lane` and waits for it without blocking the runtime. A
    /// job whose caller stopped waiting (a cancelled request) before it
    /// started is not run.
    pub async fn run<T: Send + 'static>(
        &self,
        lane: Lane,
        f: impl FnOnce() -> T + Send + 'static,
    ) -> Result<T, Failure> {
        let (sender, receiver) = oneshot::channel();
        self.pool(lane).submit(Box::new(move || {
            if sender.is_closed() {
                return;
            }
            let _ = sender.send(catch(f));
        }))?;
        receiver
            .await
            .unwrap_or_else(|_| Err(Failure::Panicked("the job ended without a result".into())))
    }

    /// Runs `f` in the document lane and waits for it here, blocking this
    /// thread: for the work a notification must finish before the next
    /// message is looked at (a change applied before the request after
    /// it).
    pub fn now<T: Send + 'static>(
        &self,
        f: impl FnOnce() -> T + Send + 'static,
    ) -> Result<T, Failure> {
        let (sender, receiver) = std::sync::mpsc::sync_channel(1);
        self.document.submit(Box::new(move || {
            let _ = sender.send(catch(f));
        }))?;
        receiver
            .recv()
            .unwrap_or_else(|_| Err(Failure::Panicked("the job ended without a result".into())))
    }

    fn pool(&self, lane: Lane) -> &Arc<Pool> {
        match lane {
            Lane::Request => &self.request,
            Lane::Long => &self.long,
            Lane::Document => &self.document,
        }
    }
}

/// Runs `f` on a deep thread of its own, in no lane.
pub async fn spawn<T: Send + 'static>(
    f: impl FnOnce() -> T + Send + 'static,
) -> Result<T, Failure> {
    let (sender, receiver) = oneshot::channel();
    std::thread::Builder::new()
        .name("srtr-work".to_owned())
        .stack_size(STACK_SIZE)
        .spawn(move || {
            let _ = sender.send(catch(f));
        })
        .map_err(|error| Failure::NoThread(error.to_string()))?;
    receiver
        .await
        .unwrap_or_else(|_| Err(Failure::Panicked("the job ended without a result".into())))
}

fn catch<T>(f: impl FnOnce() -> T) -> Result<T, Failure> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f))
        .map_err(|panic| Failure::Panicked(panic_message(&*panic)))
}

pub fn panic_message(panic: &(dyn std::any::Any + Send)) -> String {
    panic
        .downcast_ref::<&str>()
        .map(|s| (*s).to_owned())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic without a message".to_owned())
}

type Job = Box<dyn FnOnce() + Send>;

/// Up to `most` deep threads taking jobs in order.
#[derive(Debug)]
struct Pool {
    most: usize,
    state: Mutex<PoolState>,
    work_came: Condvar,
}

#[derive(Default)]
struct PoolState {
    queue: VecDeque<Job>,
    /// Threads alive, and of them those waiting for work.
    threads: usize,
    idle: usize,
}

impl std::fmt::Debug for PoolState {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PoolState")
            .field("queued", &self.queue.len())
            .field("threads", &self.threads)
            .field("idle", &self.idle)
            .finish()
    }
}

impl Pool {
    fn new(most: usize) -> Arc<Pool> {
        Arc::new(Pool {
            most,
            state: Mutex::default(),
            work_came: Condvar::new(),
        })
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, PoolState> {
        // Jobs run outside the lock, and catch their panics.
        self.state.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// Queues `job`, starting a thread for it when every one alive is busy
    /// and there is room for another.
    fn submit(self: &Arc<Self>, job: Job) -> Result<(), Failure> {
        let mut state = self.lock();
        state.queue.push_back(job);
        if state.queue.len() > state.idle && state.threads < self.most {
            let pool = self.clone();
            let started = std::thread::Builder::new()
                .name("srtr-work".to_owned())
                .stack_size(STACK_SIZE)
                .spawn(move || pool.work());
            match started {
                Ok(_) => state.threads += 1,
                // A busy thread will take it.
                Err(_) if state.threads > 0 => {}
                Err(error) => {
                    state.queue.pop_back();
                    return Err(Failure::NoThread(error.to_string()));
                }
            }
        }
        drop(state);
        self.work_came.notify_one();
        Ok(())
    }

    /// A thread's life: jobs until none comes for [`KEEP_ALIVE`].
    fn work(self: Arc<Self>) {
        let mut state = self.lock();
        loop {
            if let Some(job) = state.queue.pop_front() {
                drop(state);
                job();
                state = self.lock();
                continue;
            }
            state.idle += 1;
            let (next, waited) = self
                .work_came
                .wait_timeout(state, KEEP_ALIVE)
                .unwrap_or_else(PoisonError::into_inner);
            state = next;
            state.idle -= 1;
            if waited.timed_out() && state.queue.is_empty() {
                state.threads -= 1;
                return;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn jobs_run_on_deep_threads_and_panics_are_failures() {
        let workers = Workers::default();
        // Deeper than the 2 MiB a test thread has.
        fn deep(n: u32) -> u32 {
            let pad = std::hint::black_box([0u8; 512]);
            if n == 0 {
                u32::from(pad[0])
            } else {
                deep(n - 1) + 1
            }
        }
        let depth = workers.run(Lane::Request, || deep(100_000)).await;
        assert_eq!(depth.ok(), Some(100_000));
        let panicked = workers.run(Lane::Long, || -> u8 { panic!("boom") }).await;
        assert!(matches!(panicked, Err(Failure::Panicked(m)) if m == "boom"));
        assert_eq!(workers.now(|| 7).ok(), Some(7));
        // More jobs than threads: all run.
        let jobs: Vec<_> = (0..20)
            .map(|i| workers.run(Lane::Request, move || i))
            .collect();
        let mut sum = 0;
        for job in jobs {
            sum += job.await.expect("runs");
        }
        assert_eq!(sum, 190);
        let state = workers.request.lock();
        assert!(state.threads <= 4, "{state:?}");
    }
}
