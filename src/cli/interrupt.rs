//! Interruptions, as Unix programs report them.
//!
//! The first Ctrl-C (SIGINT) or SIGTERM asks the run to stop: the recording is finished and
//! what was measured is printed, and the process then exits with the conventional status
//! 128 + the signal's number (130 after SIGINT, 143 after SIGTERM), so that a script can tell
//! an interrupted run from a complete one without reading its output. The handler is
//! installed with `SA_RESETHAND`, so a second Ctrl-C ends the process at once (the recording
//! keeps every chunk already written: `docs/recording.md`).
//!
//! SIGXFSZ, which a file-size limit (`ulimit -f`) sends, is ignored by every command
//! ([`ignore_file_size_signal`]): the write then fails with EFBIG, which is reported as an
//! error, instead of the process being killed with no message.

use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};

/// Set by the first SIGINT or SIGTERM: every loop that can stop cleanly polls it.
static STOP: AtomicBool = AtomicBool::new(false);
/// The signal that set [`STOP`] (0: none).
static SIGNAL: AtomicI32 = AtomicI32::new(0);

#[cfg(unix)]
extern "C" fn on_signal(sig: libc::c_int) {
    // Only atomics here: async-signal-safe.
    SIGNAL.store(sig, Ordering::Relaxed);
    STOP.store(true, Ordering::Relaxed);
}

/// Catch SIGINT and SIGTERM (once each) and return the flag they set.
pub(crate) fn stop_flag() -> &'static AtomicBool {
    #[cfg(unix)]
    // SAFETY: `sigaction` with a zeroed, then filled, struct; the handler only stores atomics.
    unsafe {
        let mut action: libc::sigaction = std::mem::zeroed();
        action.sa_sigaction = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
        action.sa_flags = libc::SA_RESETHAND | libc::SA_RESTART;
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
    match SIGNAL.load(Ordering::Relaxed) {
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
