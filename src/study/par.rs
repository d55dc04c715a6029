//! The one parallel map of the studies and the command line: a shared work queue served by
//! scoped threads, results returned in the items' order whatever order they ran in.
//!
//! Work is taken from the queue in the order given (a sweep runs its longest points first, so
//! the last to finish are short), and a worker stops taking work as soon as `go` says so (an
//! interrupted sweep). Which thread ran an item never changes its result: each item is
//! computed by `f` alone, so the output is the same for any number of threads.

use std::sync::Mutex;

/// Run `f(index, item)` for every index in `order` (each at most once), on `jobs` threads,
/// while `go()` holds. Returns `(index, result)` for the items that ran, sorted by index.
pub fn map_in_order<T, R, F, G>(
    items: &[T],
    order: &[usize],
    jobs: usize,
    go: G,
    f: F,
) -> Vec<(usize, R)>
where
    T: Sync,
    R: Send,
    F: Fn(usize, &T) -> R + Sync,
    G: Fn() -> bool + Sync,
{
    let queue = Mutex::new(order.iter().copied().filter(|&k| k < items.len()));
    let done: Mutex<Vec<(usize, R)>> = Mutex::new(Vec::with_capacity(order.len()));
    let jobs = jobs.max(1).min(order.len().max(1));
    std::thread::scope(|s| {
        for _ in 0..jobs {
            s.spawn(|| loop {
                if !go() {
                    break;
                }
                // A poisoned queue means another worker panicked; stop taking work (the scope
                // re-raises that panic when it joins).
                let Some(k) = queue.lock().ok().and_then(|mut q| q.next()) else {
                    break;
                };
                let r = f(k, &items[k]);
                if let Ok(mut d) = done.lock() {
                    d.push((k, r));
                }
            });
        }
    });
    let mut done = done.into_inner().unwrap_or_default();
    done.sort_by_key(|(k, _)| *k);
    done
}

/// [`map_in_order`] over every item, in index order, to completion: one result per item.
pub fn map<T, R, F>(items: &[T], jobs: usize, f: F) -> Vec<R>
where
    T: Sync,
    R: Send,
    F: Fn(&T) -> R + Sync,
{
    let order: Vec<usize> = (0..items.len()).collect();
    map_in_order(items, &order, jobs, || true, |_, t| f(t))
        .into_iter()
        .map(|(_, r)| r)
        .collect()
}

/// The number of worker threads to use: `jobs` if given, else every core.
pub fn jobs(jobs: Option<usize>) -> usize {
    jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    #[test]
    fn results_come_back_in_item_order_for_any_thread_count() {
        let items: Vec<u64> = (0..97).collect();
        for jobs in [1, 2, 3, 8] {
            let out = map(&items, jobs, |&x| x * x + 1);
            assert_eq!(
                out,
                items.iter().map(|x| x * x + 1).collect::<Vec<_>>(),
                "jobs = {jobs}"
            );
        }
    }

    #[test]
    fn work_stops_when_told_and_nothing_runs_twice() {
        let items: Vec<usize> = (0..50).collect();
        let order: Vec<usize> = (0..50).rev().collect();
        let ran = AtomicUsize::new(0);
        let out = map_in_order(
            &items,
            &order,
            2,
            || ran.load(Ordering::SeqCst) < 10,
            |k, _| {
                ran.fetch_add(1, Ordering::SeqCst);
                k
            },
        );
        // Each worker checks before taking an item: at most jobs − 1 items past the limit.
        assert!((10..=11).contains(&out.len()), "{} ran", out.len());
        let mut ks: Vec<usize> = out.iter().map(|(k, _)| *k).collect();
        ks.dedup();
        assert_eq!(ks.len(), out.len(), "an item ran twice");
        // The queue was served in the given order: the highest indices ran.
        assert!(out.iter().all(|(k, _)| *k >= 38), "{out:?}");
    }
}
