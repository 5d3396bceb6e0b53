//! Reporting a memory-mapped database cut short under the process, instead of dying of it.

/// Makes a SIGBUS print `message` on standard error and exit the process with status 2.
///
/// A database opened with [`crate::Storage::Map`] (files over [`crate::READ_LIMIT_BYTES`]
/// with the default storage) that another program truncates is a SIGBUS at the next read
/// of a lost page; safe Rust raises SIGBUS in no other way. For binaries (the CLI, the ROS
/// 2 node) to call at start, before any thread: a library or a Python extension should not
/// take over the process's signals. Does nothing off Unix.
pub fn exit_on_sigbus(message: &'static [u8]) {
    #[cfg(unix)]
    {
        static MESSAGE: std::sync::OnceLock<&'static [u8]> = std::sync::OnceLock::new();
        let _ = MESSAGE.set(message);
        extern "C" fn on_sigbus(_: libc::c_int) {
            let msg: &[u8] = MESSAGE.get().copied().unwrap_or(b"SIGBUS\n");
            // SAFETY: write(2) and _exit(2) are async-signal-safe, and the message is a
            // static buffer set before the handler was installed.
            unsafe {
                libc::write(2, msg.as_ptr().cast(), msg.len());
                libc::_exit(2);
            }
        }
        // SAFETY: installs a handler that only calls async-signal-safe functions and never
        // returns to the faulting instruction.
        unsafe {
            let mut action: libc::sigaction = std::mem::zeroed();
            action.sa_sigaction = on_sigbus as extern "C" fn(libc::c_int) as libc::sighandler_t;
            libc::sigemptyset(&mut action.sa_mask);
            libc::sigaction(libc::SIGBUS, &action, std::ptr::null_mut());
        }
    }
    #[cfg(not(unix))]
    let _ = message;
}
