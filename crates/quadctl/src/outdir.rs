//! Safe output directories. quadctl writes a command's outputs into a hidden sibling
//! (`.DIR.quadctl-partial-PID`) and renames it to `DIR` when they are all written, so `DIR` is
//! either the previous output or the new one, whole: never half-written, never new results beside
//! stale files of another run. It replaces only a directory it wrote itself (the marker
//! [`MARKER`], or the files of an older quadctl); anything else needs `--force`.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};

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

/// Whether `dir` (which exists) is an output directory quadctl wrote.
pub(crate) fn is_own(dir: &Path) -> bool {
    dir.join(MARKER).is_file()
        || OWN_PAIRS
            .iter()
            .any(|[a, b]| dir.join(a).is_file() && dir.join(b).is_file())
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

/// Checks that `out` may be written: absent, empty, quadctl's own, or `--force`; never a
/// directory holding the working directory or another quadctl output (both would be deleted
/// with it). Returns the directory to write: `out`, or where a symbolic link `out` points.
pub(crate) fn check_target(out: &Path, writes: Writes) -> Result<PathBuf> {
    let force = crate::ui::ui().force;
    let out = normal(out);
    let target = match std::fs::symlink_metadata(&out) {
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
            t
        }
        Ok(m) if !m.is_dir() => bail!(
            "--out `{}` exists and is not a directory: choose another --out",
            out.display()
        ),
        Ok(_) => out.clone(),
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
    if !(is_own(&target) || force) {
        bail!(
            "--out `{}` is not empty and was not written by quadctl: choose another --out, empty it, or pass --force to replace it (its files are deleted)",
            out.display()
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
/// staging directory is removed and the previous output stays as it was.
pub(crate) struct OutDir {
    target: PathBuf,
    work: PathBuf,
    done: bool,
}

impl OutDir {
    /// Checks `out` ([`check_target`]) and creates an empty staging directory beside it.
    pub(crate) fn begin(out: &Path, command: &str) -> Result<Self> {
        let target = check_target(out, Writes::Replaces)?;
        let work = quadctl_report::output::staging_dir(&target);
        if let Some(parent) = work.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(parent).with_context(|| {
                format!("cannot create output directory `{}`", parent.display())
            })?;
        }
        std::fs::create_dir(&work)
            .with_context(|| format!("cannot create output directory `{}`", work.display()))?;
        let me = Self {
            target,
            work,
            done: false,
        };
        mark(&me.work, command)?;
        Ok(me)
    }

    /// Where the outputs are written until [`OutDir::commit`].
    pub(crate) fn path(&self) -> &Path {
        &self.work
    }

    /// Renames the staging directory to the final name, replacing what was there (moved aside
    /// first, removed after). When a rename fails, the complete outputs stay in the staging
    /// directory, which the error names.
    pub(crate) fn commit(mut self) -> Result<()> {
        let old = self.work.with_file_name(format!(
            "{}.old",
            self.work.file_name().unwrap_or_default().to_string_lossy()
        ));
        let had_old = self.target.exists();
        // From here on the outputs are complete: kept, whatever happens.
        self.done = true;
        let kept = |e: std::io::Error, what: String| {
            anyhow::Error::new(e).context(format!(
                "{what}; the complete outputs are in `{}`",
                self.work.display()
            ))
        };
        if had_old {
            std::fs::rename(&self.target, &old).map_err(|e| {
                kept(
                    e,
                    format!(
                        "cannot move the previous output `{}` aside",
                        self.target.display()
                    ),
                )
            })?;
        }
        if let Err(e) = std::fs::rename(&self.work, &self.target) {
            if had_old {
                let _ = std::fs::rename(&old, &self.target);
            }
            return Err(kept(
                e,
                format!("cannot rename the outputs to `{}`", self.target.display()),
            ));
        }
        if had_old {
            std::fs::remove_dir_all(&old).with_context(|| {
                format!(
                    "cannot remove the previous output (moved to `{}`)",
                    old.display()
                )
            })?;
        }
        Ok(())
    }
}

impl Drop for OutDir {
    fn drop(&mut self) {
        if !self.done {
            let _ = std::fs::remove_dir_all(&self.work);
        }
    }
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
