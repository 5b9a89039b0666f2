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
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create `{}`", dir.display()))?;
    let mut written = Vec::new();
    fn pages(
        cmd: clap::Command,
        name: String,
        dir: &Path,
        written: &mut Vec<String>,
    ) -> Result<()> {
        let cmd = cmd.name(&*Box::leak(name.clone().into_boxed_str()));
        for sub in cmd.get_subcommands().filter(|s| s.get_name() != "help") {
            pages(
                sub.clone(),
                format!("{name}-{}", sub.get_name()),
                dir,
                written,
            )?;
        }
        let file = dir.join(format!("{name}.1"));
        quadctl_report::output::atomic_write_bytes(&file, &page(cmd)?)?;
        written.push(file.display().to_string());
        Ok(())
    }
    pages(cmd.clone(), "quadctl".into(), dir, &mut written)?;
    crate::say!("{} man pages in {}", written.len(), dir.display());
    Ok(ExitCode::SUCCESS)
}
