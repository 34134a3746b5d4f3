//! Signals a long run turns into a clean exit.
//!
//! Contract: [`catch_stop`] (called by `train`, `resume` and a sweep's cell, never by a short
//! command) makes the first SIGINT or SIGTERM a request: the update in flight finishes, its
//! checkpoint is written, and the run stops with [`crate::algo::ppo::TrainError::Interrupted`]
//! naming the update and the `resume` command. A second signal of the same kind acts as the
//! default would (the handler is reset after the first), so a stuck process can still be
//! stopped. [`ignore_file_size_limit`] makes SIGXFSZ (a write past `ulimit -f`) an error of the
//! write (`EFBIG`, "File too large") that the command reports, instead of killing the process
//! mid-write.

use std::sync::atomic::{AtomicI32, Ordering};

static STOP: AtomicI32 = AtomicI32::new(0);

extern "C" fn on_stop(sig: libc::c_int) {
    // Only an atomic store: async-signal-safe.
    STOP.store(sig, Ordering::SeqCst);
}

/// Installs the SIGINT and SIGTERM handlers (module doc).
pub fn catch_stop() {
    for sig in [libc::SIGINT, libc::SIGTERM] {
        // SAFETY: a zeroed sigaction is valid; the handler only stores to an atomic.
        unsafe {
            let mut act: libc::sigaction = std::mem::zeroed();
            act.sa_sigaction = on_stop as *const () as libc::sighandler_t;
            act.sa_flags = libc::SA_RESETHAND | libc::SA_RESTART;
            libc::sigemptyset(&mut act.sa_mask);
            libc::sigaction(sig, &act, std::ptr::null_mut());
        }
    }
}

/// SIGXFSZ ignored: a write past the file size limit fails with `EFBIG` (module doc).
pub fn ignore_file_size_limit() {
    // SAFETY: setting a signal's disposition to SIG_IGN has no preconditions.
    unsafe {
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
    }
}

/// The signal that asked the run to stop, if one did.
pub fn stop_requested() -> Option<i32> {
    match STOP.load(Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

/// A signal's name, for messages.
pub fn name(sig: i32) -> &'static str {
    match sig {
        libc::SIGINT => "SIGINT",
        libc::SIGTERM => "SIGTERM",
        _ => "a signal",
    }
}
