//! Running independent model calls of the build side by side, results kept in input order.

use crate::{Error, Result};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;

/// `f` of every item, in the items' order, on up to `jobs` threads (0 or 1: on this thread).
/// Items are handed out one at a time, so a slow item does not hold back a whole share. The
/// first error in item order is returned; workers stop taking items once one has failed.
pub(crate) fn map_in_order<T, R, F>(items: &[T], jobs: usize, f: F) -> Result<Vec<R>>
where
    T: Sync,
    R: Send,
    F: Fn(&T) -> Result<R> + Sync,
{
    let jobs = jobs.min(items.len());
    if jobs <= 1 {
        return items.iter().map(&f).collect();
    }
    let next = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    let results: Mutex<Vec<Option<Result<R>>>> =
        Mutex::new((0..items.len()).map(|_| None).collect());
    std::thread::scope(|scope| {
        for _ in 0..jobs {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::SeqCst);
                if i >= items.len() || failed.load(Ordering::SeqCst) {
                    break;
                }
                let r = f(&items[i]);
                if r.is_err() {
                    failed.store(true, Ordering::SeqCst);
                }
                if let Ok(mut all) = results.lock() {
                    all[i] = Some(r);
                }
            });
        }
    });
    let results = results
        .into_inner()
        .map_err(|_| Error::Internal("a build worker panicked".into()))?;
    let mut out = Vec::with_capacity(items.len());
    for r in results {
        match r {
            Some(r) => out.push(r?),
            // Not run because an earlier-handed item failed: that error is in the list.
            None if failed.load(Ordering::SeqCst) => continue,
            None => return Err(Error::Internal("a build item was not run".into())),
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_come_in_item_order_for_any_number_of_jobs() {
        let items: Vec<u64> = (0..50).collect();
        for jobs in [0, 1, 2, 7, 64] {
            let got = map_in_order(&items, jobs, |&x| Ok(x * x)).expect("map");
            assert_eq!(
                got,
                items.iter().map(|x| x * x).collect::<Vec<_>>(),
                "{jobs}"
            );
        }
    }

    #[test]
    fn an_error_is_returned() {
        let items: Vec<u64> = (0..20).collect();
        for jobs in [1, 3] {
            let e = map_in_order(&items, jobs, |&x| {
                if x == 5 {
                    Err(Error::invalid("five"))
                } else {
                    Ok(x)
                }
            })
            .expect_err("fails");
            assert!(e.to_string().contains("five"), "{e}");
        }
    }
}
