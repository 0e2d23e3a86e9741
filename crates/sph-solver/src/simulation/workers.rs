//! Where the steps run: on a thread of the rayon pool, with the pool's other threads kept
//! looking for work while the steps run.
//!
//! A step holds ~20 parallel passes (DFSPH more: each Jacobi iteration has its own), separated
//! by short serial pieces (the time step, the grid's counting sort, the wall density's
//! scatter). A rayon worker that finds no work for a few microseconds goes to sleep, and
//! waking it takes longer than most passes: measured on this 2-core VM, two 20 µs tasks in
//! parallel take 22 µs while the other worker is awake and 55–62 µs once a serial piece of
//! 20 µs or more has let it sleep (the calling thread runs both). So while the steps run, each
//! other worker runs a job that polls the pool for work ([`rayon::yield_now`]), yielding to
//! the OS scheduler when there is none, until the steps end or it has found nothing for
//! [`IDLE_LIMIT`] (re-armed each step).
//!
//! Measured on the peer scene (22 k, 2 threads, alternating binaries, 10 runs each at
//! t = 0.3 s, 4 at t = 0.05 s), with the polling jobs against without: 2.41–2.50 ms per WCSPH
//! step at t = 0.3 s against 2.50–2.59 (medians 2.47 against 2.56, −4 %), 1.53–1.69 ms against
//! 1.61–1.74 at t = 0.05 s; DFSPH 8.48–8.77 ms against 8.66–9.12 (5 runs each, t = 0.3 s);
//! bitwise the same results.
//!
//! The polling job runs only on a thread that is not itself running steps (a thread-local
//! depth, [`STEPPING`]): a worker that waits inside a step (for a stolen half of a pass) and
//! picks up a polling job from its own queue leaves it at once, instead of polling above its
//! own suspended step. Two simulations stepped at once from the same pool stay free of
//! deadlock: a polling job sits above no step, and it ends after [`IDLE_LIMIT`] without work.

use std::cell::Cell;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// How long a polling job keeps looking without finding work before it ends (the steps
/// re-arm it at their next start): longer than any serial piece of a step, short enough to
/// give the cores back soon after a caller stops stepping in the middle of `advance_to`.
const IDLE_LIMIT: Duration = Duration::from_millis(1);

thread_local! {
    /// How many [`on_worker`] calls are running on this thread (nested through other
    /// simulations' jobs that this thread picked up).
    static STEPPING: Cell<u32> = const { Cell::new(0) };
}

/// The shared state of one [`on_worker`] call's polling jobs.
struct Polling {
    /// Set when the steps are over (also on a panic).
    done: AtomicBool,
    /// Polling jobs spawned and not yet ended.
    running: AtomicUsize,
    /// The pool's other threads.
    wanted: usize,
}

/// Keeps the pool's other threads polling for work during [`on_worker`]'s steps.
pub(super) struct KeepAwake<'a, 'scope> {
    scope: &'a rayon::Scope<'scope>,
    polling: &'scope Polling,
}

impl KeepAwake<'_, '_> {
    /// Spawns polling jobs until one per other thread of the pool is running (those that
    /// ended idle are replaced). Called at the start of every step.
    pub(super) fn rearm(&self) {
        let polling = self.polling;
        while polling.running.load(Ordering::Acquire) < polling.wanted {
            polling.running.fetch_add(1, Ordering::AcqRel);
            self.scope.spawn(move |_| poll(polling));
        }
    }
}

/// Sets `done` and leaves the thread's stepping depth when [`on_worker`]'s work ends, by
/// return or by panic.
struct StepsOver<'a>(&'a Polling);

impl Drop for StepsOver<'_> {
    fn drop(&mut self) {
        self.0.done.store(true, Ordering::Release);
        STEPPING.with(|depth| depth.set(depth.get() - 1));
    }
}

/// Runs `work` on a thread of the current rayon pool (the global one unless the caller is
/// inside another): directly when already on one, else handed to the pool once. Called from a
/// thread outside the pool, each parallel pass would be injected into the pool with the caller
/// sleeping on a lock until it ends; measured on this 2-core VM: an empty pass over 22 k values
/// 17–81 µs from outside against 7–16 µs inside; the peer scene (22 k, t = 0.3 s, 2 threads,
/// alternating binaries) 3.30–3.31 ms per WCSPH step inside against 3.44–3.50 from outside,
/// 11.8–12.7 ms per DFSPH step against 12.6–13.0; futex calls per step 2 against 41. `work`
/// gets the [`KeepAwake`] to re-arm at each step.
pub(super) fn on_worker<T: Send>(work: impl FnOnce(&KeepAwake<'_, '_>) -> T + Send) -> T {
    let polling = Polling {
        done: AtomicBool::new(false),
        running: AtomicUsize::new(0),
        wanted: rayon::current_num_threads().saturating_sub(1),
    };
    let polling = &polling;
    rayon::scope(|scope| {
        STEPPING.with(|depth| depth.set(depth.get() + 1));
        let _over = StepsOver(polling);
        let awake = KeepAwake { scope, polling };
        awake.rearm();
        work(&awake)
    })
}

/// A polling job: runs the pool's pending jobs as they come, until the steps are over or it
/// has found none for [`IDLE_LIMIT`]; on a thread running steps itself, nothing.
fn poll(polling: &Polling) {
    if STEPPING.with(Cell::get) == 0 {
        let mut idle_since: Option<Instant> = None;
        while !polling.done.load(Ordering::Acquire) {
            if rayon::yield_now() == Some(rayon::Yield::Executed) {
                idle_since = None;
                continue;
            }
            if idle_since.get_or_insert_with(Instant::now).elapsed() > IDLE_LIMIT {
                break;
            }
            std::thread::yield_now();
        }
    }
    polling.running.fetch_sub(1, Ordering::AcqRel);
}

#[cfg(test)]
mod tests {
    use super::*;

    use rayon::prelude::*;

    fn two_threads() -> rayon::ThreadPool {
        rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .expect("pool")
    }

    /// The passes run and return their results; with two threads the polling job is spawned
    /// and ends with the steps (`on_worker` returns only once it has), also when the work
    /// panics.
    #[test]
    fn work_runs_and_the_polling_jobs_end() {
        let pool = two_threads();
        let sum = pool.install(|| {
            on_worker(|awake| {
                (0..100)
                    .map(|k| {
                        awake.rearm();
                        (0..1000u64).into_par_iter().map(|x| x * k).sum::<u64>()
                    })
                    .sum::<u64>()
            })
        });
        assert_eq!(sum, 499_500 * 4950);
        let panicked = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            pool.install(|| on_worker(|_| -> u32 { panic!("a failing step") }))
        }));
        assert!(panicked.is_err());
        // Every thread of the pool has left its steps, and the pool still runs them.
        assert_eq!(pool.broadcast(|_| STEPPING.with(Cell::get)), [0, 0]);
        let again = pool.install(|| on_worker(|_| (0..1000u64).into_par_iter().sum::<u64>()));
        assert_eq!(again, 499_500);
    }

    /// Several simulations' steps at once on one pool (each from its own outside thread, and
    /// nested in a parallel iterator): every one finishes.
    #[test]
    fn concurrent_steps_on_one_pool_finish() {
        let pool = two_threads();
        let nested: u64 = pool.install(|| {
            (0..8u64)
                .into_par_iter()
                .map(|s| {
                    on_worker(|awake| {
                        (0..20)
                            .map(|_| {
                                awake.rearm();
                                (0..500u64).into_par_iter().map(|x| x + s).sum::<u64>()
                            })
                            .sum::<u64>()
                    })
                })
                .sum()
        });
        let expected: u64 = (0..8u64).map(|s| 20 * (124_750 + 500 * s)).sum();
        assert_eq!(nested, expected);
        std::thread::scope(|threads| {
            for s in 0..3u64 {
                let pool = &pool;
                threads.spawn(move || {
                    let got = pool.install(|| {
                        on_worker(|awake| {
                            (0..50)
                                .map(|_| {
                                    awake.rearm();
                                    (0..500u64).into_par_iter().map(|x| x * s).sum::<u64>()
                                })
                                .sum::<u64>()
                        })
                    });
                    assert_eq!(got, 50 * 124_750 * s);
                });
            }
        });
    }
}
