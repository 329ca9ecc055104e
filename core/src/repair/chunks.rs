//! Work over many corrections split across the cores: encoding them
//! (a residual each) and classifying them per box of the linear search are
//! the two loops that grow with the corrections, and each item is
//! independent of the others.

use std::num::NonZeroUsize;
use std::sync::OnceLock;
use std::thread;

/// Most threads a loop is split across.
const MOST_THREADS: usize = 4;

/// How many cores this process may use. Asking reads cgroup files: once,
/// and only when it matters.
fn cores() -> usize {
    static CORES: OnceLock<usize> = OnceLock::new();
    *CORES.get_or_init(|| thread::available_parallelism().map_or(1, NonZeroUsize::get))
}

/// `a()` and `b()`, side by side on two cores when there are two, else one
/// after the other on this thread.
pub(crate) fn both<A: Send, B: Send>(
    a: impl FnOnce() -> A + Send,
    b: impl FnOnce() -> B + Send,
) -> (A, B) {
    if cores() < 2 {
        return (a(), b());
    }
    thread::scope(|scope| {
        let other = scope.spawn(b);
        let here = a();
        // A panic there is a panic here, as on one thread.
        let there = other
            .join()
            .unwrap_or_else(|panic| std::panic::resume_unwind(panic));
        (here, there)
    })
}

/// `f` of consecutive chunks of `items`, in order: one chunk per core (at
/// most [`MOST_THREADS`]), each of at least `min` items; one chunk, on this
/// thread, when there are fewer.
pub(crate) fn map<T: Sync, R: Send>(
    items: &[T],
    min: usize,
    f: impl Fn(&[T]) -> R + Sync,
) -> Vec<R> {
    let most = items.len() / min.max(1);
    let threads = if most < 2 {
        1
    } else {
        cores().min(MOST_THREADS).min(most)
    };
    if threads == 1 {
        return vec![f(items)];
    }
    let size = items.len().div_ceil(threads);
    let f = &f;
    thread::scope(|scope| {
        let mut chunks = items.chunks(size);
        let first = chunks.next().unwrap_or(&[]);
        let rest: Vec<_> = chunks.map(|chunk| scope.spawn(move || f(chunk))).collect();
        let mut out = vec![f(first)];
        for handle in rest {
            // A panic in a chunk is a panic here, as on one thread.
            out.push(
                handle
                    .join()
                    .unwrap_or_else(|panic| std::panic::resume_unwind(panic)),
            );
        }
        out
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunks_come_back_in_order_and_cover_every_item() {
        let items: Vec<u32> = (0..10_000).collect();
        for min in [1, 100, 4_000, 20_000] {
            let sums = map(&items, min, |chunk| chunk.to_vec());
            assert_eq!(sums.concat(), items, "min {min}");
            assert!(sums.iter().all(|c| !c.is_empty()));
        }
        assert_eq!(map(&items, 20_000, |c| c.len()), vec![10_000]);
        assert_eq!(map(&[] as &[u32], 1, |c| c.len()), vec![0]);
    }
}
