//! The solve's parallel map: each index's work on the next free core, gathered in index
//! order.

use std::sync::OnceLock;

/// The machine's cores, read once. `std::thread::available_parallelism` reads the
/// process's cgroup files at every call on Linux (an open, a read and a close each), and
/// the offset frame's backups ask for the cores several times each, thousands of times a
/// stage.
pub(crate) fn cores() -> usize {
    static CORES: OnceLock<usize> = OnceLock::new();
    *CORES.get_or_init(|| std::thread::available_parallelism().map_or(1, usize::from))
}

/// `f(0), ..., f(n - 1)` in order, computed on as many scoped threads as the machine has
/// cores, each taking the next index not yet taken (the cells' costs differ widely: the
/// start's holds a point of every simulated search); each result lands at its index, so
/// the order of the work never shows. One index, or one core, runs on the caller's thread:
/// a thread is not started for nothing.
pub(crate) fn in_parallel<T: Send>(n: usize, f: impl Fn(usize) -> T + Sync) -> Vec<T> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let threads = cores().min(n.max(1));
    if threads <= 1 {
        return (0..n).map(f).collect();
    }
    let next = AtomicUsize::new(0);
    let mut results: Vec<(usize, T)> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|_| {
                scope.spawn(|| {
                    let mut done = Vec::new();
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        if i >= n {
                            break done;
                        }
                        done.push((i, f(i)));
                    }
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("a Perseus worker panicked"))
            .collect()
    });
    results.sort_by_key(|(i, _)| *i);
    results.into_iter().map(|(_, r)| r).collect()
}
