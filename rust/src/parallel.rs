//! Sharing independent jobs among the threads of a rayon pool when their results must be used
//! in index order (merging Monte Carlo chunks, collecting a batch of solves).

use crate::error::{CablersError, Result};
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;

/// Runs `job(i)` for i in `range` on every thread of the current rayon pool, each thread taking
/// the next index as soon as it is free (so jobs of unequal cost balance), and passes the results
/// to `consume` in index order as soon as every earlier one has arrived (so only a few wait at a
/// time). The first failing job stops the run: the results before it are still consumed, those
/// after it dropped, and its error (the lowest failing index's) is returned, exactly as after a
/// serial run. Setting `cancelled` (from any thread) stops the run before the next job with
/// [`CablersError::Cancelled`].
pub fn for_each_ordered<T: Send>(
    range: std::ops::Range<usize>,
    cancelled: &AtomicBool,
    job: impl Fn(usize) -> Result<T> + Sync,
    consume: impl FnMut(T) + Send,
) -> Result<()> {
    struct Merge<T, C> {
        consume: C,
        next: usize,
        pending: BTreeMap<usize, T>,
        failure: Option<(usize, CablersError)>,
    }
    let next_job = AtomicUsize::new(range.start);
    let stop = AtomicBool::new(false);
    let merge = Mutex::new(Merge {
        consume,
        next: range.start,
        pending: BTreeMap::new(),
        failure: None,
    });
    rayon::broadcast(|_| loop {
        if stop.load(Ordering::Relaxed) || cancelled.load(Ordering::Relaxed) {
            return;
        }
        let i = next_job.fetch_add(1, Ordering::Relaxed);
        if i >= range.end {
            return;
        }
        let result = job(i);
        let mut m = merge.lock().unwrap_or_else(|e| e.into_inner());
        match result {
            Ok(value) => {
                m.pending.insert(i, value);
                loop {
                    let next = m.next;
                    let Some(value) = m.pending.remove(&next) else {
                        break;
                    };
                    (m.consume)(value);
                    m.next += 1;
                }
            }
            Err(err) => {
                if m.failure.as_ref().is_none_or(|(k, _)| i < *k) {
                    m.failure = Some((i, err));
                }
                stop.store(true, Ordering::Relaxed);
            }
        }
    });
    let m = merge.into_inner().unwrap_or_else(|e| e.into_inner());
    match m.failure {
        Some((_, err)) => Err(err),
        None if m.next < range.end => Err(CablersError::Cancelled),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pool(threads: usize) -> rayon::ThreadPool {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
    }

    #[test]
    fn results_arrive_in_index_order() {
        for threads in [1, 2, 4] {
            let mut seen = Vec::new();
            let never = AtomicBool::new(false);
            pool(threads)
                .install(|| for_each_ordered(3..200, &never, |i| Ok(i * i), |v| seen.push(v)))
                .unwrap();
            assert_eq!(seen, (3..200).map(|i| i * i).collect::<Vec<_>>());
        }
    }

    #[test]
    fn the_lowest_failure_wins_and_earlier_results_are_kept() {
        for threads in [1, 2, 4] {
            let mut seen = Vec::new();
            let never = AtomicBool::new(false);
            let err = pool(threads)
                .install(|| {
                    for_each_ordered(
                        0..100,
                        &never,
                        |i| {
                            if i == 40 || i == 41 || i == 90 {
                                Err(CablersError::invalid("job", i, "fails"))
                            } else {
                                Ok(i)
                            }
                        },
                        |v| seen.push(v),
                    )
                })
                .unwrap_err();
            assert_eq!(err, CablersError::invalid("job", 40, "fails"));
            assert_eq!(seen, (0..40).collect::<Vec<_>>());
        }
    }

    #[test]
    fn a_cancelled_run_stops() {
        let cancelled = AtomicBool::new(true);
        let mut seen = Vec::new();
        let err = for_each_ordered(0..10, &cancelled, Ok, |v: usize| seen.push(v)).unwrap_err();
        assert_eq!(err, CablersError::Cancelled);
        assert!(seen.is_empty());
    }
}
