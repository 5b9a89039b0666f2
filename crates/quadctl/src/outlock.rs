//! One writer per output directory: a command that writes `--out DIR` holds the lock file
//! `.DIR.quadctl-lock` beside it for its whole life, and removes what it leaves half-done (the
//! lock, its staging directory) when a signal ends it.
//!
//! The lock is an exclusive `flock(2)` on that file, which also holds the holder's PID, host and
//! start time. A second process is refused with "in use by PID N on HOST since T". A lock whose
//! `flock` nobody holds is stale: it is taken over when it names this host (its process ended),
//! and honoured when it names another host, since a file system that does not share `flock`
//! between hosts cannot tell whether that process still runs (Slurm tasks on a shared file
//! system). On a file system without `flock` the file alone decides: a live PID on this host or
//! any other host holds it.

use std::fs::File;
use std::io::{Read, Seek, Write};
use std::os::fd::AsRawFd;
use std::os::unix::fs::MetadataExt;
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use anyhow::{Context, Result, bail};

/// The suffix of a lock file's name (`.DIR` + this).
const SUFFIX: &str = ".quadctl-lock";

/// Paths removed when a signal ends the process ([`exit_now`]): lock files and staging
/// directories.
static CLEANUP: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// Removes `p` when a signal ends the process, until [`forget`].
pub(crate) fn remember(p: &Path) {
    if let Ok(mut v) = CLEANUP.lock() {
        v.push(p.to_path_buf());
    }
}

/// While an output's previous content is being removed (after the new one took its name): the
/// output and where the previous content is, for the signal handler's message.
static REMOVING: Mutex<Option<(PathBuf, PathBuf)>> = Mutex::new(None);

/// Says that `old`, the previous content of output `out`, is being removed (`None`: done).
pub(crate) fn removing(what: Option<(&Path, &Path)>) {
    if let Ok(mut r) = REMOVING.lock() {
        *r = what.map(|(o, p)| (o.to_path_buf(), p.to_path_buf()));
    }
}

/// `p` is no longer removed by [`exit_now`].
pub(crate) fn forget(p: &Path) {
    if let Ok(mut v) = CLEANUP.lock() {
        v.retain(|q| q != p);
    }
}

/// Set when [`exit_now`] has begun: the main thread, whose files it removes, then waits for the
/// exit rather than report the files it can no longer write.
static EXITING: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Whether the process is ending by [`exit_now`].
pub(crate) fn exiting() -> bool {
    EXITING.load(std::sync::atomic::Ordering::SeqCst)
}

/// Removes every remembered lock and staging directory, then ends the process with `code`. The
/// registry stays locked to the end, so that a commit (which first [`forget`]s its staging
/// directory) either happened before, and that directory is not removed, or waits for the exit.
/// Directory creation is closed first ([`quadctl_report::output::close_dirs`]): the main thread,
/// still writing, cannot create a staging directory (or one inside it) again once removed.
pub(crate) fn exit_now(code: i32) -> ! {
    EXITING.store(true, std::sync::atomic::Ordering::SeqCst);
    quadctl_report::output::close_dirs();
    let held = CLEANUP.lock();
    let paths = held.as_ref().map(|v| (*v).clone()).unwrap_or_default();
    for p in paths.iter().rev() {
        // A directory the main thread is still writing into refuses while a file it creates
        // appears between the listing and the removal; once it is gone, nothing creates it
        // again, so trying for a while ends it (2 s: a loaded machine's time slices).
        let until = std::time::Instant::now() + std::time::Duration::from_secs(2);
        loop {
            let gone = match std::fs::symlink_metadata(p) {
                Err(e) => e.kind() == std::io::ErrorKind::NotFound,
                Ok(m) if m.is_dir() => std::fs::remove_dir_all(p).is_ok(),
                Ok(_) => std::fs::remove_file(p).is_ok(),
            };
            if gone || std::time::Instant::now() > until {
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
    }
    std::process::exit(code)
}

/// For the commands that write their outputs whole at the end (run, compare, reproduce, sweep,
/// replay, merge): a signal removes the staging directory and the lock and exits with 128 + its
/// number, the previous output as it was. Commands that stop gracefully (campaign, tune) install their own
/// handler first, and this one is then not installed. The exit status is 128 + the signal
/// (130 SIGINT, 143 SIGTERM, 129 SIGHUP).
pub(crate) fn clean_up_on_signal() {
    crate::signals::set_handler(|_| {
        let staging = CLEANUP.lock().is_ok_and(|v| v.iter().any(|p| p.is_dir()));
        let removing = REMOVING.lock().ok().and_then(|r| r.clone());
        if let Some((out, old)) = removing {
            eprintln!(
                "stopped by a signal while removing the previous output: the new output is complete in `{}`; what is left of the previous one, `{}`, is removed by the next command that writes there (or remove it yourself)",
                out.display(),
                old.display()
            );
        } else if staging {
            eprintln!("stopped by a signal: nothing was written");
        } else {
            eprintln!("stopped by a signal");
        }
        exit_now(i32::from(crate::signals::stopped_code()))
    });
}

/// The lock of an output directory, held until dropped.
pub(crate) struct OutLock {
    path: PathBuf,
    file: File,
}

/// Who holds a lock, as its file says.
#[derive(Debug, PartialEq, Eq)]
struct Holder {
    pid: u32,
    host: String,
    started: u64,
}

impl Holder {
    fn me() -> Self {
        Holder {
            pid: std::process::id(),
            host: hostname(),
            started: std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_secs()),
        }
    }

    fn text(&self) -> String {
        format!(
            "pid = {}\nhost = {:?}\nstarted = {}\n# quadctl writes the directory beside this file; it removes this file when it ends\n",
            self.pid, self.host, self.started
        )
    }

    /// The holder in a lock file's text (`None`: empty or not a lock's text).
    fn parse(text: &str) -> Option<Self> {
        let mut pid = None;
        let mut host = None;
        let mut started = None;
        for line in text.lines() {
            let Some((k, v)) = line.split_once(" = ") else {
                continue;
            };
            match k {
                "pid" => pid = v.parse().ok(),
                "host" => host = Some(v.trim_matches('"').to_owned()),
                "started" => started = v.parse().ok(),
                _ => {}
            }
        }
        Some(Holder {
            pid: pid?,
            host: host?,
            started: started?,
        })
    }

    /// "PID N on HOST since YYYY-MM-DD hh:mm:ss UTC".
    fn describe(&self) -> String {
        format!(
            "PID {} on {} since {}",
            self.pid,
            self.host,
            utc(self.started)
        )
    }

    /// Whether this holder's process still runs (on this host).
    fn alive_here(&self) -> bool {
        let Ok(pid) = libc::pid_t::try_from(self.pid) else {
            return false;
        };
        // SAFETY: kill with signal 0 sends nothing; it only checks that the process exists.
        let r = unsafe { libc::kill(pid, 0) };
        r == 0 || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
    }
}

/// This host's name (`gethostname(2)`), or `unknown-host`.
fn hostname() -> String {
    let mut buf = [0u8; 256];
    // SAFETY: the buffer is valid for its length; the name is NUL-terminated when it fits.
    let r = unsafe { libc::gethostname(buf.as_mut_ptr().cast(), buf.len()) };
    let end = buf.iter().position(|&b| b == 0).unwrap_or(buf.len());
    match (r, std::str::from_utf8(&buf[..end])) {
        (0, Ok(s)) if !s.is_empty() => s.to_owned(),
        _ => "unknown-host".into(),
    }
}

/// Seconds since 1970 as `YYYY-MM-DD hh:mm:ss UTC` (the proleptic Gregorian calendar).
fn utc(secs: u64) -> String {
    let days = (secs / 86_400) as i64;
    let s = secs % 86_400;
    // Days to the civil date: era of 400 years, day of era, year of era, day of year.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02} {:02}:{:02}:{:02} UTC",
        s / 3600,
        s / 60 % 60,
        s % 60
    )
}

/// The lock file of output directory `out`: `.NAME.quadctl-lock` beside it.
pub(crate) fn lock_path(out: &Path) -> PathBuf {
    // One lock whatever the spelling of the directory (`.`, `..`, `a/..`, relative or
    // absolute): the lock of its resolved path.
    let resolved =
        std::fs::canonicalize(out).unwrap_or_else(|_| match (out.parent(), out.file_name()) {
            (Some(p), Some(n)) => {
                let p = if p.as_os_str().is_empty() {
                    Path::new(".")
                } else {
                    p
                };
                std::fs::canonicalize(p).map_or_else(|_| out.to_path_buf(), |p| p.join(n))
            }
            _ => out.to_path_buf(),
        });
    let name = resolved
        .file_name()
        .map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned());
    resolved.with_file_name(format!(".{name}{SUFFIX}"))
}

/// Whether `f` is still the file at `path` (a holder that ends removes its file: a process that
/// opened it just before then locks a file nobody else sees).
fn same_file(f: &File, path: &Path) -> bool {
    match (f.metadata(), std::fs::metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

impl OutLock {
    /// Takes the lock of output directory `out` (its parent is created), or says who holds it.
    pub(crate) fn take(out: &Path) -> Result<OutLock> {
        let path = lock_path(out);
        if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
            // A file on the way (`-o afile/sub`) is named as such, not as "File exists".
            if let Some(f) = parent.ancestors().find(|a| a.is_file()) {
                anyhow::bail!(
                    "--out `{}` lies inside `{}`, which is a file, not a directory: choose another --out",
                    out.display(),
                    f.display()
                );
            }
            std::fs::create_dir_all(parent).with_context(|| {
                format!("cannot create output directory `{}`", parent.display())
            })?;
        }
        let busy = |h: &Holder, why: &str| {
            anyhow::anyhow!(
                "--out `{}` is in use by {}{why}: one command at a time writes an output directory; wait for it, or choose another --out (lock file `{}`)",
                out.display(),
                h.describe(),
                path.display()
            )
        };
        for _ in 0..16 {
            // Never through a symbolic link (it would write the holder into the link's target).
            let mut file = match std::fs::OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .custom_flags(libc::O_NOFOLLOW)
                .open(&path)
            {
                Ok(f) => f,
                Err(e) if e.raw_os_error() == Some(libc::ELOOP) => bail!(
                    "the lock file `{}` of --out `{}` is a symbolic link: quadctl does not write through it; remove it (or choose another --out)",
                    path.display(),
                    out.display()
                ),
                Err(e) => {
                    return Err(e).with_context(|| {
                        format!("cannot open the lock file `{}`", path.display())
                    });
                }
            };
            if !file.metadata().is_ok_and(|m| m.is_file()) {
                bail!(
                    "the lock file `{}` of --out `{}` is not a regular file: remove it (or choose another --out)",
                    path.display(),
                    out.display()
                );
            }
            // SAFETY: flock on a file descriptor this function owns.
            let r = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
            let flocked = if r == 0 {
                true
            } else {
                let e = std::io::Error::last_os_error();
                match e.raw_os_error() {
                    Some(libc::EWOULDBLOCK) => {
                        let h = read_holder(&mut file).unwrap_or(Holder {
                            pid: 0,
                            host: "?".into(),
                            started: 0,
                        });
                        return Err(busy(&h, ""));
                    }
                    // No flock on this file system: the file alone decides.
                    Some(libc::ENOLCK | libc::EOPNOTSUPP | libc::ENOSYS | libc::EINVAL) => false,
                    _ => {
                        return Err(e).with_context(|| format!("cannot lock `{}`", path.display()));
                    }
                }
            };
            if !same_file(&file, &path) {
                continue;
            }
            let me = Holder::me();
            if let Some(h) = read_holder(&mut file)
                && h.pid != me.pid
            {
                if h.host != me.host {
                    return Err(busy(
                        &h,
                        " (another host: if that process has ended, remove the lock file)",
                    ));
                }
                if !flocked && h.alive_here() {
                    return Err(busy(&h, ""));
                }
                // Its process ended without removing its lock: taken over.
            }
            file.set_len(0)
                .and_then(|()| file.rewind())
                .and_then(|()| file.write_all(me.text().as_bytes()))
                .and_then(|()| file.sync_data())
                .with_context(|| format!("cannot write the lock file `{}`", path.display()))?;
            remember(&path);
            return Ok(OutLock { path, file });
        }
        bail!(
            "cannot lock `{}`: other processes keep replacing it",
            path.display()
        )
    }
}

/// The holder a lock file names (`None`: empty or unreadable).
fn read_holder(f: &mut File) -> Option<Holder> {
    let mut text = String::new();
    f.rewind().ok()?;
    f.take(4096).read_to_string(&mut text).ok()?;
    Holder::parse(&text)
}

impl Drop for OutLock {
    fn drop(&mut self) {
        // Removed while still locked, so that no one locks it in between; then unlocked by
        // closing.
        if same_file(&self.file, &self.path) {
            let _ = std::fs::remove_file(&self.path);
        }
        forget(&self.path);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_civil_date_of_known_instants() {
        assert_eq!(utc(0), "1970-01-01 00:00:00 UTC");
        assert_eq!(utc(951_782_400), "2000-02-29 00:00:00 UTC");
        assert_eq!(utc(1_798_156_861), "2026-12-25 00:01:01 UTC");
    }

    #[test]
    fn a_holder_round_trips_through_its_text() {
        let h = Holder::me();
        assert_eq!(Holder::parse(&h.text()), Some(h));
        assert_eq!(Holder::parse(""), None);
        assert_eq!(Holder::parse("pid = x\nhost = \"a\"\nstarted = 1\n"), None);
    }

    #[test]
    fn a_second_lock_is_refused_and_a_released_one_taken() {
        let dir = std::env::temp_dir().join(format!("quadctl-lock-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let out = dir.join("out");
        let a = OutLock::take(&out).unwrap();
        // Another open file description of the same file: flock refuses it as it would refuse
        // another process.
        let e = OutLock::take(&out).err().unwrap().to_string();
        assert!(e.contains("is in use by PID"), "{e}");
        assert!(e.contains(&hostname()), "{e}");
        drop(a);
        assert!(!lock_path(&out).exists());
        // A stale lock of a process of this host that ended: taken over.
        std::fs::write(
            lock_path(&out),
            Holder {
                pid: u32::MAX,
                host: hostname(),
                started: 1,
            }
            .text(),
        )
        .unwrap();
        let b = OutLock::take(&out).unwrap();
        drop(b);
        // A lock another host left: honoured.
        std::fs::write(
            lock_path(&out),
            Holder {
                pid: 1,
                host: "elsewhere.example".into(),
                started: 1,
            }
            .text(),
        )
        .unwrap();
        let e = OutLock::take(&out).err().unwrap().to_string();
        assert!(
            e.contains("PID 1 on elsewhere.example since 1970-01-01"),
            "{e}"
        );
        assert!(e.contains("another host"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
