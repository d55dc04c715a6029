//! Interruptions, as Unix programs report them.
//!
//! The first Ctrl-C (SIGINT) or SIGTERM asks the run to stop: the recording is finished and
//! what was measured is printed, and the process then exits with the conventional status
//! 128 + the signal's number (130 after SIGINT, 143 after SIGTERM), so that a script can tell
//! an interrupted run from a complete one without reading its output.
//!
//! **Repeated signals.** Finishing a recording takes milliseconds (the final snapshot, the open
//! chunk, the summary), and a process killed in that window leaves a file whose last chunk is
//! lost. So further signals within [`GRACE_NS`] of the first are absorbed: a double Ctrl-C, or
//! a supervisor that signals the whole process group (SIGTERM, then SIGINT), still leaves a
//! complete file. A signal after that grace ends the process at once (the default action is
//! restored and the signal raised again), for a user whose run does not stop; the recording
//! then keeps every chunk already written (`docs/recording.md`).
//!
//! SIGXFSZ, which a file-size limit (`ulimit -f`) sends, is ignored by every command
//! ([`ignore_file_size_signal`]): the write then fails with EFBIG, which is reported as an
//! error, instead of the process being killed with no message.

use std::sync::atomic::{AtomicBool, AtomicI32, AtomicI64, Ordering};

/// Set by the first SIGINT or SIGTERM: every loop that can stop cleanly polls it.
static STOP: AtomicBool = AtomicBool::new(false);
/// The signal that set [`STOP`] (0: none).
static SIGNAL: AtomicI32 = AtomicI32::new(0);
/// When the first signal came (CLOCK_MONOTONIC, ns).
static FIRST_NS: AtomicI64 = AtomicI64::new(0);

/// Signals within this long after the first are absorbed (see the module's documentation):
/// 2 s, a hundred times what finishing a recording takes.
pub(crate) const GRACE_NS: i64 = 2_000_000_000;

#[cfg(unix)]
fn monotonic_ns() -> i64 {
    // SAFETY: clock_gettime is async-signal-safe (POSIX.1-2008) and writes only `ts`.
    let mut ts: libc::timespec = unsafe { std::mem::zeroed() };
    unsafe {
        libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts);
    }
    ts.tv_sec as i64 * 1_000_000_000 + ts.tv_nsec as i64
}

#[cfg(unix)]
extern "C" fn on_signal(sig: libc::c_int) {
    // Only atomics, clock_gettime, signal and raise here: all async-signal-safe.
    let now = monotonic_ns().max(1);
    // The first signal is the one that sets FIRST_NS, in one atomic step: two signals pending
    // at once can run this handler on two threads at the same instant, and with a flag set
    // before the time, the second read a time of 0, judged its grace long over and killed
    // the process (seen as a death by SIGTERM in tests/faults.rs, SIGTERM then SIGINT).
    let first = match FIRST_NS.compare_exchange(0, now, Ordering::SeqCst, Ordering::SeqCst) {
        Ok(_) => {
            SIGNAL.store(sig, Ordering::SeqCst);
            STOP.store(true, Ordering::SeqCst);
            return;
        }
        Err(first) => first,
    };
    if now - first > GRACE_NS {
        // SAFETY: restoring the default action and raising the signal again ends the process
        // as the signal would have.
        unsafe {
            libc::signal(sig, libc::SIG_DFL);
            libc::raise(sig);
        }
    }
}

/// Catch SIGINT and SIGTERM and return the flag they set.
pub(crate) fn stop_flag() -> &'static AtomicBool {
    #[cfg(unix)]
    // SAFETY: `sigaction` with a zeroed, then filled, struct; the handler is async-signal-safe.
    unsafe {
        let mut action: libc::sigaction = std::mem::zeroed();
        action.sa_sigaction = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
        action.sa_flags = libc::SA_RESTART;
        libc::sigemptyset(&mut action.sa_mask);
        for sig in [libc::SIGINT, libc::SIGTERM] {
            libc::sigaction(sig, &action, std::ptr::null_mut());
        }
    }
    #[cfg(not(unix))]
    {
        let _ = ctrlc::set_handler(|| {
            SIGNAL.store(2, Ordering::Relaxed);
            STOP.store(true, Ordering::Relaxed);
        });
    }
    &STOP
}

/// Exit status for a run a signal stopped: 128 + its number.
pub(crate) fn status() -> Option<i32> {
    match SIGNAL.load(Ordering::SeqCst) {
        0 => None,
        s => Some(128 + s),
    }
}

/// Ignore SIGXFSZ, so that exceeding a file-size limit is a write error, not a silent death.
pub(crate) fn ignore_file_size_signal() {
    #[cfg(unix)]
    // SAFETY: setting a signal's disposition to SIG_IGN, before any thread exists.
    unsafe {
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
    }
}

#[cfg(all(test, unix))]
mod tests {
    use super::*;

    /// Two signals handled at the same instant on two threads (SIGTERM then SIGINT from a
    /// supervisor, both pending): one of them is the first, its time is set, and the other is
    /// absorbed. Before, the second could read the first's time as 0 and end the process
    /// (which would end this test binary). 2000 rounds, released together by a barrier.
    #[test]
    fn two_signals_at_once_stop_the_run_and_never_end_the_process() {
        for _ in 0..2000 {
            FIRST_NS.store(0, Ordering::SeqCst);
            SIGNAL.store(0, Ordering::SeqCst);
            STOP.store(false, Ordering::SeqCst);
            let barrier = std::sync::Arc::new(std::sync::Barrier::new(2));
            let other = {
                let b = barrier.clone();
                std::thread::spawn(move || {
                    b.wait();
                    on_signal(libc::SIGTERM);
                })
            };
            barrier.wait();
            on_signal(libc::SIGINT);
            other.join().unwrap();
            assert!(STOP.load(Ordering::SeqCst));
            assert!(FIRST_NS.load(Ordering::SeqCst) > 0);
            assert!(matches!(status(), Some(130) | Some(143)), "{:?}", status());
        }
        // The interleaving that ended the process, made deterministic: the first handler has
        // raised the flag but not yet stored its time when the second runs. The old handler
        // read a time of 0 there and raised SIGTERM with its default action (this binary would
        // die); now a signal is the first exactly when it stores the time.
        FIRST_NS.store(0, Ordering::SeqCst);
        SIGNAL.store(0, Ordering::SeqCst);
        STOP.store(true, Ordering::SeqCst);
        on_signal(libc::SIGTERM);
        assert!(FIRST_NS.load(Ordering::SeqCst) > 0);
        assert_eq!(status(), Some(143));
        on_signal(libc::SIGINT);
        assert_eq!(
            status(),
            Some(143),
            "the second signal within the grace is absorbed"
        );
        FIRST_NS.store(0, Ordering::SeqCst);
        SIGNAL.store(0, Ordering::SeqCst);
        STOP.store(false, Ordering::SeqCst);
    }
}
