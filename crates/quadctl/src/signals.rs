//! SIGINT, SIGTERM and SIGHUP delivered to one handler with the signal's number, so that a
//! command a signal stops exits with 128 + N as a shell reports it: 130 (SIGINT), 143 (SIGTERM),
//! 129 (SIGHUP).
//!
//! The handler proper only writes the number to a pipe (write(2) is async-signal-safe); a
//! thread reads it and calls the command's closure, which may print, take locks and exit.

use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};

static INSTALLED: AtomicBool = AtomicBool::new(false);
/// The pipe's write end, or −1 before [`set_handler`].
static PIPE: AtomicI32 = AtomicI32::new(-1);
/// The first signal received, 0 before any.
static FIRST: AtomicI32 = AtomicI32::new(0);

/// This thread's errno slot (null where it is not known: errno is then not restored).
fn errno() -> *mut libc::c_int {
    #[cfg(any(target_os = "linux", target_os = "android"))]
    // SAFETY: returns the calling thread's errno slot.
    return unsafe { libc::__errno_location() };
    #[cfg(any(target_os = "macos", target_os = "ios", target_os = "freebsd"))]
    // SAFETY: as above.
    return unsafe { libc::__error() };
    #[allow(unreachable_code)]
    std::ptr::null_mut()
}

extern "C" fn deliver(sig: libc::c_int) {
    let slot = errno();
    // SAFETY: this thread's slot, read here and written back after write(2).
    let saved = if slot.is_null() { 0 } else { unsafe { *slot } };
    let _ = FIRST.compare_exchange(0, sig, Ordering::SeqCst, Ordering::SeqCst);
    let fd = PIPE.load(Ordering::SeqCst);
    if fd >= 0 {
        let b = sig as u8;
        // SAFETY: one byte from a live local to the pipe this module opened and never closes.
        unsafe { libc::write(fd, (&b as *const u8).cast(), 1) };
    }
    if !slot.is_null() {
        // SAFETY: as above.
        unsafe { *slot = saved };
    }
}

/// The exit status of a command stopped by the first signal it received: 128 + its number
/// (130 when none was received, as for an interruption the command noticed otherwise).
pub(crate) fn stopped_code() -> u8 {
    match FIRST.load(Ordering::SeqCst) {
        s @ 1..=127 => 128 + s as u8,
        _ => 130,
    }
}

/// Calls `f` with the signal's number on each SIGINT, SIGTERM or SIGHUP, from a thread of its
/// own. The first handler installed stays (`false` for a later call), so a command that stops
/// gracefully installs its own before the generic clean-up one.
pub(crate) fn set_handler(mut f: impl FnMut(i32) + Send + 'static) -> bool {
    if INSTALLED.swap(true, Ordering::SeqCst) {
        return false;
    }
    let mut fds = [0 as libc::c_int; 2];
    // SAFETY: `fds` has room for the two descriptors pipe(2) writes.
    if unsafe { libc::pipe(fds.as_mut_ptr()) } != 0 {
        INSTALLED.store(false, Ordering::SeqCst);
        return false;
    }
    for fd in fds {
        // SAFETY: descriptors just opened; FD_CLOEXEC keeps them from child processes.
        unsafe { libc::fcntl(fd, libc::F_SETFD, libc::FD_CLOEXEC) };
    }
    // The handler's write never blocks (a full pipe already holds a signal to act on).
    // SAFETY: the write end just opened.
    unsafe { libc::fcntl(fds[1], libc::F_SETFL, libc::O_NONBLOCK) };
    PIPE.store(fds[1], Ordering::SeqCst);
    let read_end = fds[0];
    let spawned = std::thread::Builder::new()
        .name("signals".into())
        .spawn(move || {
            loop {
                let mut b = 0u8;
                // SAFETY: one byte into a live local from the pipe's read end.
                let n = unsafe { libc::read(read_end, (&mut b as *mut u8).cast(), 1) };
                if n == 1 {
                    f(i32::from(b));
                } else if n < 0
                    && std::io::Error::last_os_error().kind() == std::io::ErrorKind::Interrupted
                {
                    continue;
                } else {
                    break;
                }
            }
        });
    if spawned.is_err() {
        INSTALLED.store(false, Ordering::SeqCst);
        return false;
    }
    for sig in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
        // SAFETY: a zeroed sigaction with an empty mask and a handler that only calls
        // async-signal-safe functions; the previous action read first.
        unsafe {
            let mut old: libc::sigaction = std::mem::zeroed();
            libc::sigaction(sig, std::ptr::null(), &mut old);
            // A signal the parent set to be ignored stays ignored (`nohup` ignores SIGHUP).
            if old.sa_sigaction == libc::SIG_IGN {
                continue;
            }
            let mut sa: libc::sigaction = std::mem::zeroed();
            sa.sa_sigaction = deliver as extern "C" fn(libc::c_int) as libc::sighandler_t;
            sa.sa_flags = libc::SA_RESTART;
            libc::sigemptyset(&mut sa.sa_mask);
            libc::sigaction(sig, &sa, std::ptr::null_mut());
        }
    }
    true
}
