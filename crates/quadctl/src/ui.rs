//! What the global flags set for the whole command: `--quiet`, `-v`, `--color`, `--json`,
//! `--force`, `-j`; the progress bars, the coloured `error:`/`warning:`/`note:` prefixes.

use std::io::IsTerminal;
use std::sync::OnceLock;
use std::time::Duration;

/// `--color`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum ColorArg {
    /// Colour on a terminal, unless `NO_COLOR` is set (and not empty).
    Auto,
    /// Always colour (also through a pipe).
    Always,
    /// Never colour.
    Never,
}

/// The global flags of this process.
#[derive(Clone, Debug)]
pub(crate) struct Ui {
    pub(crate) quiet: bool,
    pub(crate) verbose: u8,
    pub(crate) json: bool,
    pub(crate) force: bool,
    pub(crate) threads: Option<usize>,
    /// Colour on stderr.
    pub(crate) color: bool,
}

static UI: OnceLock<Ui> = OnceLock::new();

impl Ui {
    /// Sets the process's flags (once; later calls are ignored).
    pub(crate) fn install(self) {
        console::set_colors_enabled_stderr(self.color);
        console::set_colors_enabled(self.color);
        let _ = UI.set(self);
    }
}

/// The process's flags (defaults before [`Ui::install`]).
pub(crate) fn ui() -> &'static Ui {
    UI.get_or_init(|| Ui {
        quiet: false,
        verbose: 0,
        json: false,
        force: false,
        threads: None,
        color: false,
    })
}

/// Whether `NO_COLOR` asks for no colour (set and not empty).
fn no_color() -> bool {
    std::env::var_os("NO_COLOR").is_some_and(|v| !v.is_empty())
}

/// Whether to colour stderr, for `--color` and the environment (`NO_COLOR`, a terminal).
pub(crate) fn color_enabled(c: ColorArg) -> bool {
    match c {
        ColorArg::Always => true,
        ColorArg::Never => false,
        ColorArg::Auto => !no_color() && std::io::stderr().is_terminal(),
    }
}

/// clap's colour choice for `--color`: with `auto`, clap decides per stream (help goes to
/// stdout, errors to stderr).
pub(crate) fn clap_color(c: ColorArg) -> clap::ColorChoice {
    match c {
        ColorArg::Always => clap::ColorChoice::Always,
        ColorArg::Never => clap::ColorChoice::Never,
        ColorArg::Auto if no_color() => clap::ColorChoice::Never,
        ColorArg::Auto => clap::ColorChoice::Auto,
    }
}

/// `--color` as written on the command line (before clap parses it: clap's own messages are
/// coloured by it too), `auto` when absent or not understood.
pub(crate) fn color_from_args(args: &[std::ffi::OsString]) -> ColorArg {
    let mut choice = ColorArg::Auto;
    let mut it = args.iter().map(|a| a.to_string_lossy());
    while let Some(a) = it.next() {
        if a == "--" {
            break;
        }
        let v = match a.strip_prefix("--color") {
            Some("") => it.next().map(|v| v.into_owned()),
            Some(rest) => rest.strip_prefix('=').map(str::to_string),
            None => None,
        };
        match v.as_deref() {
            Some("always") => choice = ColorArg::Always,
            Some("never") => choice = ColorArg::Never,
            Some("auto") => choice = ColorArg::Auto,
            _ => {}
        }
    }
    choice
}

/// `text` in `style` when stderr is coloured.
fn paint(text: &str, style: console::Style) -> String {
    if ui().color {
        style.for_stderr().apply_to(text).to_string()
    } else {
        text.to_string()
    }
}

/// `error:` (red, bold when coloured).
pub(crate) fn error_prefix() -> String {
    paint("error:", console::Style::new().red().bold())
}

/// `warning:` (yellow, bold when coloured).
pub(crate) fn warning_prefix() -> String {
    paint("warning:", console::Style::new().yellow().bold())
}

/// `note:` (cyan when coloured).
pub(crate) fn note_prefix() -> String {
    paint("note:", console::Style::new().cyan())
}

/// Prints a line on stderr, ignoring a failed write (a full disk): a note or a campaign's
/// progress must not end the runs, whose results go to files. Errors go through `eprintln!`
/// (a failed write of one ends quadctl with exit 1, as any failed print does).
#[macro_export]
macro_rules! status {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($t)*);
    }};
}

/// Prints `warning: …` on stderr (also with `--quiet`: a warning is about the results).
#[macro_export]
macro_rules! warn {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        // A warning is about the results: one that cannot be written fails the command.
        if writeln!(std::io::stderr(), "{} {}", $crate::ui::warning_prefix(), format!($($t)*)).is_err() {
            $crate::ui::WARNING_LOST.store(true, std::sync::atomic::Ordering::SeqCst);
        }
    }};
}

/// Set when a warning could not be written (stderr full or closed): the command then exits 1,
/// whatever it would have (its results stand, but what was said of them was lost).
pub static WARNING_LOST: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Prints `note: …` on stderr, unless `--quiet`.
#[macro_export]
macro_rules! note {
    ($($t:tt)*) => {
        if !$crate::ui::ui().quiet {
            $crate::status!("{} {}", $crate::ui::note_prefix(), format!($($t)*))
        }
    };
}

/// Prints on stdout unless `--json` (whose stdout is the JSON document alone).
#[macro_export]
macro_rules! say {
    ($($t:tt)*) => {
        if !$crate::ui::ui().json {
            println!($($t)*)
        }
    };
}

/// Whether a bar is shown: stderr is a terminal and not `--quiet`.
pub(crate) fn bars_enabled() -> bool {
    !ui().quiet && std::io::stderr().is_terminal()
}

/// A progress bar of `len` units on stderr (none when [`bars_enabled`] is false).
pub(crate) fn bar(len: u64, template: &str) -> Option<indicatif::ProgressBar> {
    bars_enabled().then(|| {
        let b = indicatif::ProgressBar::with_draw_target(
            Some(len),
            indicatif::ProgressDrawTarget::stderr_with_hz(5),
        );
        b.set_style(indicatif::ProgressStyle::with_template(template).expect("template"));
        b
    })
}

/// A bar over the plant steps of the runs `f` integrates (`planned`: their nominal steps, from
/// [`quadctl_sim::progress::nominal_steps`]), updated from [`quadctl_sim::progress::steps`]
/// by a thread while `f` runs. `what` names the work (`3 presets and 3 sweeps`).
pub(crate) fn with_step_bar<T>(planned: u64, what: &str, f: impl FnOnce() -> T) -> T {
    let Some(b) = bar(
        planned,
        "{spinner} {msg} {wide_bar} {percent:>3}% {elapsed_precise} ETA {eta}",
    ) else {
        return f();
    };
    b.set_message(what.to_string());
    let base = quadctl_sim::progress::steps();
    let done = std::sync::atomic::AtomicBool::new(false);
    /// Stops the drawing thread when `f` returns or panics (a panic must not leave the scope
    /// waiting for it).
    struct Stop<'a>(&'a std::sync::atomic::AtomicBool);
    impl Drop for Stop<'_> {
        fn drop(&mut self) {
            self.0.store(true, std::sync::atomic::Ordering::Relaxed);
        }
    }
    std::thread::scope(|s| {
        s.spawn(|| {
            while !done.load(std::sync::atomic::Ordering::Relaxed) {
                let n = quadctl_sim::progress::steps().saturating_sub(base);
                b.set_position(n.min(planned));
                std::thread::sleep(Duration::from_millis(100));
            }
        });
        let stop = Stop(&done);
        let r = f();
        drop(stop);
        b.finish_and_clear();
        r
    })
}

/// Prints a JSON value on stdout (pretty, one document).
pub(crate) fn print_json(v: &serde_json::Value) {
    println!(
        "{}",
        serde_json::to_string_pretty(v).expect("a JSON value serialises")
    );
}

/// Prints the JSON file `path` on stdout (what `--json` prints of a command that wrote it).
pub(crate) fn print_json_file(path: &std::path::Path) -> anyhow::Result<()> {
    use anyhow::Context;
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read back `{}`", path.display()))?;
    // Checked, then printed as written: a parse and print again would round some floats
    // (serde_json's default parser is not correctly rounded: 1.9260000000000002 → 1.926).
    serde_json::from_str::<serde_json::Value>(&text)
        .with_context(|| format!("`{}` is not JSON", path.display()))?;
    print!("{}", text.trim_end());
    println!();
    Ok(())
}
