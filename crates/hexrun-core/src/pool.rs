//! The thread pools of the parallel calls, and the cancellation hook of the long ones.
//!
//! Pools are kept per process: a `fork`ed child inherits a pool's bookkeeping but none of its
//! threads (a job sent to it would wait forever), so a pool is only used by the process that
//! built it, and a child builds its own ([`pool`], [`current`]). Rayon's global pool is never
//! used for work.
//!
//! A long call takes a [`Cancel`] hook, asked between units of work (a half stride, a member's
//! step) on every thread that works for the call, and about every [`POLL`] on the calling thread
//! while it waits for the pool ([`run`]); once it returns true the call ends early and reports
//! it.

use rayon::{ThreadPool, ThreadPoolBuilder};
use std::collections::HashMap;
use std::sync::{mpsc, Arc, Mutex, OnceLock, PoisonError};
use std::time::Duration;

/// A cancellation hook: true stops the call that asks it (asked from any thread of the call).
pub type Cancel<'a> = &'a (dyn Fn() -> bool + Sync);

/// The hook that never cancels.
pub fn never() -> bool {
    false
}

/// How often the calling thread asks its hook while it waits for a pool.
pub const POLL: Duration = Duration::from_millis(20);

/// The threads of a pool with no count given: `RAYON_NUM_THREADS` if set to a positive number,
/// else the cores.
pub fn default_threads() -> usize {
    std::env::var("RAYON_NUM_THREADS")
        .ok()
        .and_then(|s| s.trim().parse::<usize>().ok())
        .filter(|&n| n > 0)
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
}

type Pools = HashMap<usize, Arc<ThreadPool>>;

/// The pool of `threads` threads of this process, built once per count and kept (a chunk of a
/// sweep is a call: building a pool per call would start its threads every time). A forked
/// child gets pools of its own.
pub fn pool(threads: usize) -> Result<Arc<ThreadPool>, String> {
    static POOLS: OnceLock<Mutex<(u32, Pools)>> = OnceLock::new();
    let mut guard = POOLS.get_or_init(Default::default).lock().unwrap_or_else(PoisonError::into_inner);
    let (pid, pools) = &mut *guard;
    let me = std::process::id();
    if *pid != me {
        // Built by the parent before a fork: their threads do not exist here, so they are
        // neither used nor dropped (dropping would wait on them).
        std::mem::forget(std::mem::take(pools));
        *pid = me;
    }
    if let Some(p) = pools.get(&threads) {
        return Ok(p.clone());
    }
    let p = Arc::new(
        ThreadPoolBuilder::new()
            .num_threads(threads)
            .thread_name(|i| format!("hexrun-{i}"))
            .build()
            .map_err(|e| format!("cannot start {threads} threads: {e}"))?,
    );
    pools.insert(threads, p.clone());
    Ok(p)
}

/// The pool of [`default_threads`] threads of this process (see [`pool`]).
pub fn current() -> Arc<ThreadPool> {
    pool(default_threads()).unwrap_or_else(|_| pool(1).expect("a thread pool of one thread"))
}

/// Runs `work` on `pool` (None: [`current`]) while the calling thread asks `cancel` every
/// [`POLL`]; returns what `work` returns (`work` should itself stop once `cancel` says so).
pub fn run<R: Send>(pool: Option<&ThreadPool>, cancel: Cancel<'_>, work: impl FnOnce() -> R + Send) -> R {
    let owned;
    let pool = match pool {
        Some(p) => p,
        None => {
            owned = current();
            &owned
        }
    };
    let (tx, rx) = mpsc::channel();
    let out = pool.in_place_scope(|s| {
        s.spawn(move |_| {
            // A panic in `work` closes the channel; the scope re-raises it when it ends.
            let _ = tx.send(work());
        });
        loop {
            match rx.recv_timeout(POLL) {
                Ok(r) => return Some(r),
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    cancel();
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => return None,
            }
        }
    });
    out.expect("the work of a pool ran to its end or panicked")
}

#[cfg(test)]
mod tests {
    use super::*;
    use rayon::prelude::*;
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

    #[test]
    fn run_returns_the_work_and_polls_while_waiting() {
        let asked = AtomicUsize::new(0);
        let stop = AtomicBool::new(false);
        let cancel = || {
            asked.fetch_add(1, Ordering::Relaxed);
            stop.store(true, Ordering::Relaxed);
            true
        };
        // The work stops once the calling thread's poll has cancelled it.
        let n = run(None, &cancel, || {
            let mut k = 0u64;
            while !stop.load(Ordering::Relaxed) {
                std::thread::sleep(Duration::from_millis(1));
                k += 1;
            }
            k
        });
        assert!(n > 0 && asked.load(Ordering::Relaxed) >= 1);
        let v: Vec<usize> =
            run(Some(&pool(2).unwrap()), &never, || (0..100).into_par_iter().map(|i| i * 2).collect());
        assert_eq!(v[99], 198);
    }

    #[test]
    fn pools_are_kept_per_count() {
        assert!(Arc::ptr_eq(&pool(3).unwrap(), &pool(3).unwrap()));
        assert_eq!(pool(3).unwrap().current_num_threads(), 3);
    }
}
