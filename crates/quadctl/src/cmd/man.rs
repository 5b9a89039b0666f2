//! `quadctl man`: the man page (roff) generated from the command-line definition.

use std::path::Path;
use std::process::ExitCode;

use anyhow::{Context, Result};

/// Renders `cmd`'s page into a byte buffer.
fn page(cmd: clap::Command) -> Result<Vec<u8>> {
    let mut buf = Vec::new();
    clap_mangen::Man::new(cmd)
        .render(&mut buf)
        .context("cannot render the man page")?;
    Ok(buf)
}

/// Whether `text` is a man page quadctl wrote for `name` (its `.TH` line names it).
fn is_our_page(text: &[u8], name: &str) -> bool {
    let text = String::from_utf8_lossy(text);
    text.lines().any(|l| l.starts_with(&format!(".TH {name} ")))
}

/// `quadctl man`: the top page on stdout; `--out DIR`: `quadctl.1` and `quadctl-SUB.1` for
/// every subcommand (and their subcommands).
pub(crate) fn man_cmd(cmd: clap::Command, out: Option<&Path>) -> Result<ExitCode> {
    let cmd = cmd.version(env!("CARGO_PKG_VERSION"));
    let Some(dir) = out else {
        use std::io::Write;
        std::io::stdout()
            .write_all(&page(cmd)?)
            .context("cannot write the man page")?;
        return Ok(ExitCode::SUCCESS);
    };
    // Not into another command's output: its next run would refuse the pages (not its files),
    // and a campaign's resume would carry them.
    if let Some(w) = crate::outdir::writer(dir) {
        anyhow::bail!(
            "--out `{}` holds the output of `quadctl {w}`: write the pages into a directory of their own",
            dir.display()
        );
    }
    quadctl_report::output::create_dir_all(dir)
        .with_context(|| format!("cannot create `{}`", dir.display()))?;
    // Every page rendered and every name checked before the first is written.
    let mut pages_out = Vec::new();
    fn pages(cmd: clap::Command, name: String, out: &mut Vec<(String, Vec<u8>)>) -> Result<()> {
        let cmd = cmd.name(&*Box::leak(name.clone().into_boxed_str()));
        for sub in cmd.get_subcommands().filter(|s| s.get_name() != "help") {
            pages(sub.clone(), format!("{name}-{}", sub.get_name()), out)?;
        }
        out.push((name, page(cmd)?));
        Ok(())
    }
    pages(cmd.clone(), "quadctl".into(), &mut pages_out)?;
    for (name, _) in &pages_out {
        let file = dir.join(format!("{name}.1"));
        // A file of that name quadctl did not write is the user's: kept unless --force.
        if let Ok(old) = std::fs::read(&file)
            && !is_our_page(&old, name)
            && !crate::ui::ui().force
        {
            anyhow::bail!(
                "`{}` exists and is not a page quadctl wrote: choose another --out, or pass --force to replace it (nothing was written)",
                file.display()
            );
        }
    }
    let mut written = Vec::new();
    for (name, bytes) in &pages_out {
        let file = dir.join(format!("{name}.1"));
        quadctl_report::output::atomic_write_bytes(&file, bytes)?;
        written.push(file.display().to_string());
    }
    crate::say!("{} man pages in {}", written.len(), dir.display());
    Ok(ExitCode::SUCCESS)
}
