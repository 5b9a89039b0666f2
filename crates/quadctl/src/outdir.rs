//! Safe output directories. quadctl writes a command's outputs into a hidden sibling
//! (`.DIR.quadctl-partial-PID`) and renames it to `DIR` when they are all written, so `DIR` is
//! either the previous output or the new one, whole: never half-written, never new results beside
//! stale files of another run. It replaces only a directory it wrote itself (the marker
//! [`MARKER`], or the files of an older quadctl); another command's output needs `--force`, and a
//! directory holding anything quadctl does not write is never replaced.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};

use crate::outlock::OutLock;

/// The file that marks a directory as quadctl's output (its text: the version and command).
pub(crate) const MARKER: &str = ".quadctl-output";

/// Pairs of files that quadctl's outputs hold together: a directory holding both of a pair is an
/// output of an older quadctl (from before [`MARKER`]). One file alone (a copied summary.json)
/// does not make a directory quadctl's.
const OWN_PAIRS: [[&str; 2]; 6] = [
    ["summary.json", "resolved.toml"],
    ["report.md", "report.html"],
    ["compare.json", "compare.md"],
    ["sweep.json", "sweep.md"],
    ["tune.json", "tuned.toml"],
    ["campaign.toml", "runlog.csv"],
];

/// The command each pair of [`OWN_PAIRS`] is the output of.
const PAIR_COMMANDS: [&str; 6] = ["run", "reproduce", "compare", "sweep", "tune", "campaign"];

/// The command that wrote output directory `dir`: the one its marker names, or for an older
/// quadctl's output the one its pair of files belongs to; `None` when quadctl did not write it.
pub(crate) fn writer(dir: &Path) -> Option<String> {
    // A marker still being written (a process killed then) counts when nothing but files
    // being written is beside it.
    let partial = dir.join(format!("{MARKER}.partial"));
    let only_partials = || {
        std::fs::read_dir(dir).is_ok_and(|mut r| {
            r.all(|e| e.is_ok_and(|e| e.file_name().to_string_lossy().ends_with(".partial")))
        })
    };
    let marker = if dir.join(MARKER).is_file() || !partial.is_file() || !only_partials() {
        dir.join(MARKER)
    } else {
        partial
    };
    if let Ok(text) = std::fs::read_to_string(marker) {
        // "written by quadctl VERSION (COMMAND); …"
        let cmd = text
            .split_once(" (")
            .and_then(|(_, rest)| rest.split_once(')'))
            .map_or("", |(c, _)| c);
        return Some(cmd.to_owned());
    }
    OWN_PAIRS
        .iter()
        .zip(PAIR_COMMANDS)
        .find(|([a, b], _)| dir.join(a).is_file() && dir.join(b).is_file())
        .map(|(_, c)| c.to_owned())
}

/// Whether outputs of commands `a` and `b` are the same kind (a campaign's replay is written
/// like `quadctl run`), so that one may replace the other without `--force`.
fn same_kind(a: &str, b: &str) -> bool {
    // A replay writes a run's output; a merge writes a campaign's (its marker says `campaign`).
    fn kind(c: &str) -> &str {
        match c {
            "campaign replay" => "run",
            "campaign merge" => "campaign",
            c => c,
        }
    }
    kind(a) == kind(b)
}

/// Refuses an `--out` that is, holds or lies inside one of `inputs` (files or directories the
/// command reads): writing it would destroy what is being read. `--force` does not change this.
pub(crate) fn check_inputs(out: &Path, inputs: &[&Path]) -> Result<()> {
    let Some(o) = absolute(out) else {
        return Ok(());
    };
    for i in inputs {
        let Ok(c) = std::fs::canonicalize(i) else {
            continue;
        };
        let how = if c == o {
            "is"
        } else if c.starts_with(&o) {
            "holds"
        } else if o.starts_with(&c) {
            "lies inside"
        } else {
            continue;
        };
        bail!(
            "--out `{}` {how} the input `{}`: writing it would destroy what this command reads; choose another --out",
            out.display(),
            i.display()
        );
    }
    Ok(())
}

/// The paths of `v`, for [`check_inputs`].
pub(crate) fn paths(v: &[PathBuf]) -> Vec<&Path> {
    v.iter().map(PathBuf::as_path).collect()
}

/// `p` made absolute through its nearest existing ancestor (which is canonicalized), so that a
/// path not created yet compares with canonical ones.
fn absolute(p: &Path) -> Option<PathBuf> {
    let p = normal(p);
    let mut rest = Vec::new();
    let mut cur: &Path = &p;
    loop {
        if let Ok(c) = std::fs::canonicalize(cur) {
            return Some(rest.iter().rev().fold(c, |acc: PathBuf, n| acc.join(n)));
        }
        rest.push(cur.file_name()?.to_os_string());
        cur = match cur.parent() {
            Some(q) if !q.as_os_str().is_empty() => q,
            _ => Path::new("."),
        };
    }
}

/// A quadctl output directory below `dir` (not `dir` itself): replacing `dir` would delete it.
fn nested_output(dir: &Path) -> Option<PathBuf> {
    let mut todo: Vec<PathBuf> = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        let Ok(rd) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in rd.flatten() {
            // Not through symbolic links (their targets are not deleted with `dir`).
            if e.file_type().is_ok_and(|t| t.is_dir()) {
                let p = e.path();
                if p.join(MARKER).is_file() {
                    return Some(p);
                }
                todo.push(p);
            }
        }
    }
    None
}

/// The names of the files quadctl writes into an output (any command, any version): a directory
/// holding anything else is not replaced, even with `--force`. Subdirectories (a compare's
/// scenarios and laws, a report's runs) hold these too; a `figures` directory holds figures.
const OWN_FILES: [&str; 31] = [
    MARKER,
    "summary.json",
    "summary.md",
    "resolved.toml",
    "timeseries.csv",
    "timeseries.parquet",
    "report.md",
    "report.html",
    "compare.json",
    "compare.md",
    "compare.csv",
    "compare.html",
    "sweep.json",
    "sweep.md",
    "sweep.csv",
    "sweep.png",
    "sweep.svg",
    "tune.json",
    "tuned.toml",
    "convergence.csv",
    "convergence.png",
    "convergence.svg",
    "campaign.toml",
    "base.toml",
    "runlog.csv",
    "runlog.json",
    "runs.csv",
    "runs.parquet",
    "campaign.md",
    "campaign.html",
    "figures",
];

/// Most entries [`foreign_entry`] looks at before it calls the directory not quadctl's (the
/// largest output, a reproduce report, holds a few hundred).
const MAX_OWN_ENTRIES: usize = 20_000;

/// The first entry of `dir` (a path inside it) that quadctl does not write — not in
/// [`OWN_FILES`] (nor its `NAME.partial`, a write cut short), not a subdirectory holding only
/// such files, not a figure (an `.svg` or `.png` file directly in a `figures` folder) — or `dir`
/// itself when it holds more than [`MAX_OWN_ENTRIES`]. `None`: replacing `dir` deletes only
/// what quadctl wrote.
fn foreign_entry(dir: &Path) -> Option<PathBuf> {
    let own = |n: &str| {
        let n = n.strip_suffix(".partial").unwrap_or(n);
        OWN_FILES.contains(&n)
    };
    let figure = |n: &str| {
        let n = n.strip_suffix(".partial").unwrap_or(n);
        n.ends_with(".svg") || n.ends_with(".png")
    };
    let mut seen = 0usize;
    // Directories to look at, and whether each is a `figures` folder.
    let mut todo: Vec<(PathBuf, bool)> = vec![(dir.to_path_buf(), false)];
    while let Some((d, in_figures)) = todo.pop() {
        let Ok(rd) = std::fs::read_dir(&d) else {
            return Some(d);
        };
        for e in rd.flatten() {
            seen += 1;
            if seen > MAX_OWN_ENTRIES {
                return Some(dir.to_path_buf());
            }
            let name = e.file_name().to_string_lossy().into_owned();
            let is_dir = e.file_type().is_ok_and(|t| t.is_dir());
            let is_file = e.file_type().is_ok_and(|t| t.is_file());
            match (is_dir, name.as_str()) {
                // quadctl writes no folder inside `figures`, and only its figures there.
                _ if in_figures => {
                    if !(is_file && figure(&name)) {
                        return Some(e.path());
                    }
                }
                (true, "figures") => todo.push((e.path(), true)),
                // A staging sibling of a nested output.
                (true, n) if n.starts_with('.') && n.contains(quadctl_report::output::STAGING) => {}
                (true, _) => todo.push((e.path(), false)),
                (false, n) if own(n) => {}
                (false, _) => return Some(e.path()),
            }
        }
    }
    None
}

/// `out` without a trailing `/` (so that a symbolic link is seen as one).
fn normal(out: &Path) -> PathBuf {
    let p: PathBuf = out.components().collect();
    if p.as_os_str().is_empty() {
        PathBuf::from(".")
    } else {
        p
    }
}

/// How a command writes its `--out`.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(crate) enum Writes {
    /// Replaces the directory whole ([`OutDir`]).
    Replaces,
    /// Writes into it as it goes (a campaign: its run log is what `--resume` continues).
    Into,
}

/// The directory `--out` names: `out`, or the directory a symbolic link `out` points at.
pub(crate) fn resolve(out: &Path) -> PathBuf {
    let out = normal(out);
    match std::fs::symlink_metadata(&out) {
        Ok(m) if m.file_type().is_symlink() => std::fs::canonicalize(&out).unwrap_or(out),
        _ => out,
    }
}

/// Checks that `out` may be written by `command`: absent, empty, an output of the same kind of
/// command, or `--force`; never a directory holding the working directory or another quadctl
/// output (both would be deleted with it). Through a symbolic link only a quadctl output (or an
/// empty directory) is replaced: `--force` does not delete the files of a link's target. Returns
/// the directory to write: `out`, or where a symbolic link `out` points.
pub(crate) fn check_target(out: &Path, writes: Writes, command: &str) -> Result<PathBuf> {
    let force = crate::ui::ui().force;
    let out = normal(out);
    let (target, linked) = match std::fs::symlink_metadata(&out) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(out),
        Err(e) => return Err(e).with_context(|| format!("cannot read `{}`", out.display())),
        // A link to a directory: the directory is replaced, the link stays.
        Ok(m) if m.file_type().is_symlink() => {
            let t = std::fs::canonicalize(&out)
                .with_context(|| format!("--out `{}` is a broken symbolic link", out.display()))?;
            if !t.is_dir() {
                bail!(
                    "--out `{}` links to `{}`, which is not a directory: choose another --out",
                    out.display(),
                    t.display()
                );
            }
            (t, true)
        }
        Ok(m) if !m.is_dir() => bail!(
            "--out `{}` exists and is not a directory: choose another --out",
            out.display()
        ),
        Ok(_) => (out.clone(), false),
    };
    let deletes = writes == Writes::Replaces || force;
    if deletes
        && let (Ok(cwd), Ok(o)) = (std::env::current_dir(), std::fs::canonicalize(&target))
        && cwd.starts_with(&o)
    {
        bail!(
            "--out `{}` is (or holds) the working directory: quadctl replaces its output directory whole; give a directory of its own, e.g. `--out results`",
            out.display()
        );
    }
    let empty = std::fs::read_dir(&target)
        .with_context(|| format!("cannot read `{}`", out.display()))?
        .next()
        .is_none();
    if empty {
        return Ok(target);
    }
    // What replacing it would delete: only files quadctl writes, whatever --force says (a
    // `--force` at a home directory deleted it).
    let foreign = deletes.then(|| foreign_entry(&target)).flatten();
    let holds = |f: &Path| match f.strip_prefix(&target) {
        Ok(rel) if !rel.as_os_str().is_empty() => format!("`{}`", rel.display()),
        _ => format!("more than {MAX_OWN_ENTRIES} entries"),
    };
    match writer(&target) {
        None if linked && writes == Writes::Replaces => bail!(
            "--out `{}` is a symbolic link to `{}`, which is not empty and was not written by quadctl: --force does not delete a link's target; choose another --out, or remove the link",
            out.display(),
            target.display()
        ),
        None if foreign.is_some() => bail!(
            "--out `{}` is not empty and was not written by quadctl (it holds {}): choose another --out, or empty it (quadctl deletes only files it wrote, even with --force)",
            out.display(),
            holds(foreign.as_deref().expect("some"))
        ),
        None if !force => bail!(
            "--out `{}` is not empty and was not written by quadctl: choose another --out, empty it, or pass --force to replace it (its files are deleted)",
            out.display()
        ),
        Some(w) if !force && !same_kind(&w, command) => bail!(
            "--out `{}` holds the output of `quadctl {w}`, not of `quadctl {command}`: choose another --out, or pass --force to replace it (its files are deleted)",
            out.display()
        ),
        _ => {}
    }
    if let Some(f) = &foreign {
        bail!(
            "--out `{}` holds {}, which quadctl did not write: replacing the output would delete it; move it out, or choose another --out (quadctl deletes only files it wrote, even with --force)",
            out.display(),
            holds(f)
        );
    }
    if deletes
        && !force
        && let Some(n) = nested_output(&target)
    {
        bail!(
            "--out `{}` holds another quadctl output, `{}`, which replacing it would delete: move that out, choose another --out, or pass --force",
            out.display(),
            n.display()
        );
    }
    Ok(target)
}

/// An output directory being written: [`OutDir::path`] is the staging sibling until
/// [`OutDir::commit`] renames it to its final name. Dropped without a commit (an error), the
/// staging directory is removed and the previous output stays as it was. It holds the output's
/// lock ([`OutLock`]) from [`OutDir::begin`] until it is dropped.
pub(crate) struct OutDir {
    target: PathBuf,
    work: PathBuf,
    done: bool,
    _lock: OutLock,
}

impl OutDir {
    /// Takes the lock of `out`, checks it ([`check_target`], [`check_inputs`] against the files
    /// and directories the command reads), removes staging directories that ended processes
    /// left beside it, and creates an empty staging directory there. A signal from here on
    /// removes the staging directory and the lock ([`crate::outlock::clean_up_on_signal`]).
    pub(crate) fn begin(out: &Path, command: &str, inputs: &[&Path]) -> Result<Self> {
        check_inputs(out, inputs)?;
        let lock = OutLock::take(&resolve(out))?;
        let target = check_target(out, Writes::Replaces, command)?;
        // The handler first: a signal while removing what others left still removes the lock.
        crate::outlock::clean_up_on_signal();
        remove_stale_staging(&target);
        let work = quadctl_report::output::staging_dir(&target);
        // Remembered before it exists: a signal between the two would leave it (its name, of
        // this PID and instant, is no one else's).
        crate::outlock::remember(&work);
        if let Err(e) = quadctl_report::output::create_dir(&work) {
            crate::outlock::forget(&work);
            return Err(e)
                .with_context(|| format!("cannot create output directory `{}`", work.display()));
        }
        let me = Self {
            target,
            work,
            done: false,
            _lock: lock,
        };
        mark(&me.work, command)?;
        Ok(me)
    }

    /// Where the outputs are written until [`OutDir::commit`].
    pub(crate) fn path(&self) -> &Path {
        &self.work
    }

    /// Puts the staging directory in place of the final name: one atomic exchange with the
    /// previous output (`renameat2(RENAME_EXCHANGE)`), which is then removed, so the name never
    /// stops naming a whole output. Where the file system cannot exchange, the previous output
    /// is moved aside first (the name is missing between the two renames). When a rename fails,
    /// the complete outputs stay in the staging directory, which the error names.
    pub(crate) fn commit(mut self) -> Result<()> {
        let had_old = self.target.exists();
        // From here on the outputs are complete: kept, whatever happens.
        self.done = true;
        crate::outlock::forget(&self.work);
        let kept = |e: std::io::Error, what: String| {
            anyhow::Error::new(e).context(format!(
                "{what}; the complete outputs are in `{}`",
                self.work.display()
            ))
        };
        if !had_old {
            return std::fs::rename(&self.work, &self.target).map_err(|e| {
                kept(
                    e,
                    format!("cannot rename the outputs to `{}`", self.target.display()),
                )
            });
        }
        let old = match exchange(&self.work, &self.target) {
            // The staging name now holds the previous output.
            Ok(()) => self.work.clone(),
            Err(e) if exchange_unsupported(&e) => self.move_aside().map_err(|(e, w)| kept(e, w))?,
            Err(e) => {
                return Err(kept(
                    e,
                    format!(
                        "cannot exchange the outputs with `{}`",
                        self.target.display()
                    ),
                ));
            }
        };
        crate::outlock::removing(Some((&self.target, &old)));
        let r = std::fs::remove_dir_all(&old).with_context(|| {
            format!(
                "cannot remove the previous output (moved to `{}`)",
                old.display()
            )
        });
        crate::outlock::removing(None);
        r
    }

    /// The fallback of [`OutDir::commit`]: the previous output renamed aside, the new one
    /// renamed in. Returns where the previous output went.
    fn move_aside(&self) -> std::result::Result<PathBuf, (std::io::Error, String)> {
        let old = self.work.with_file_name(format!(
            "{}.old",
            self.work.file_name().unwrap_or_default().to_string_lossy()
        ));
        std::fs::rename(&self.target, &old).map_err(|e| {
            (
                e,
                format!(
                    "cannot move the previous output `{}` aside",
                    self.target.display()
                ),
            )
        })?;
        if let Err(e) = std::fs::rename(&self.work, &self.target) {
            let _ = std::fs::rename(&old, &self.target);
            return Err((
                e,
                format!("cannot rename the outputs to `{}`", self.target.display()),
            ));
        }
        Ok(old)
    }
}

impl Drop for OutDir {
    fn drop(&mut self) {
        if !self.done {
            let _ = std::fs::remove_dir_all(&self.work);
            crate::outlock::forget(&self.work);
        }
    }
}

/// Exchanges the directories `a` and `b` atomically (Linux `renameat2(RENAME_EXCHANGE)`;
/// elsewhere `ENOSYS`, and [`OutDir::commit`] moves the previous output aside).
#[cfg(not(any(target_os = "linux", target_os = "android")))]
fn exchange(_: &Path, _: &Path) -> std::io::Result<()> {
    Err(std::io::Error::from_raw_os_error(libc::ENOSYS))
}

/// Exchanges the directories `a` and `b` atomically (Linux `renameat2(RENAME_EXCHANGE)`).
#[cfg(any(target_os = "linux", target_os = "android"))]
fn exchange(a: &Path, b: &Path) -> std::io::Result<()> {
    use std::os::unix::ffi::OsStrExt;
    let cstr = |p: &Path| {
        std::ffi::CString::new(p.as_os_str().as_bytes())
            .map_err(|_| std::io::Error::from(std::io::ErrorKind::InvalidInput))
    };
    let (ca, cb) = (cstr(a)?, cstr(b)?);
    // SAFETY: two NUL-terminated paths relative to the working directory.
    let r = unsafe {
        libc::renameat2(
            libc::AT_FDCWD,
            ca.as_ptr(),
            libc::AT_FDCWD,
            cb.as_ptr(),
            libc::RENAME_EXCHANGE,
        )
    };
    if r == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

/// Whether `exchange` failed because the kernel or file system cannot exchange (the fallback
/// then renames aside).
fn exchange_unsupported(e: &std::io::Error) -> bool {
    matches!(
        e.raw_os_error(),
        Some(libc::EINVAL | libc::ENOSYS | libc::EOPNOTSUPP)
    )
}

/// Removes the staging directories (and moved-aside previous outputs) of `target` that other
/// processes left: the caller holds `target`'s lock, and only a lock holder makes them, so every
/// one found belongs to a process that ended (a signal, SIGKILL, a crash).
fn remove_stale_staging(target: &Path) {
    let Some(name) = target.file_name().map(|n| n.to_string_lossy().into_owned()) else {
        return;
    };
    let parent = match target.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let prefix = format!(".{name}{}", quadctl_report::output::STAGING);
    let Ok(rd) = std::fs::read_dir(parent) else {
        return;
    };
    for e in rd.flatten() {
        let f = e.file_name().to_string_lossy().into_owned();
        let Some(rest) = f.strip_prefix(&prefix) else {
            continue;
        };
        // `PID-NANOS` or `PID-NANOS.old`: not another directory whose name starts alike.
        let rest = rest.strip_suffix(".old").unwrap_or(rest);
        let ours = rest
            .split_once('-')
            .is_some_and(|(p, n)| is_digits(p) && is_digits(n));
        if ours && e.file_type().is_ok_and(|t| t.is_dir()) {
            crate::note!(
                "removing `{}`, which an earlier command that was stopped left beside `{}`",
                e.path().display(),
                target.display()
            );
            let _ = std::fs::remove_dir_all(e.path());
        }
    }
}

fn is_digits(s: &str) -> bool {
    !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit())
}

/// Writes the marker into `dir`.
pub(crate) fn mark(dir: &Path, command: &str) -> Result<()> {
    quadctl_report::output::atomic_write_bytes(
        &dir.join(MARKER),
        format!(
            "written by quadctl {} ({command}); quadctl replaces this directory whole when asked to write here again\n",
            crate::common::VERSION
        )
        .as_bytes(),
    )?;
    Ok(())
}
