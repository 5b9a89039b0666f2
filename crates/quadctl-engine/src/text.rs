//! Bounded text input: a file is read only up to a size stated before reading, so that a
//! device (`/dev/zero`), a pipe or a huge file cannot fill memory; and values quoted in messages
//! are cut to a readable length.

use std::io::Read;
use std::path::Path;

/// Reads `path` as UTF-8 text of at most `max` bytes. A regular file larger than that is refused
/// from its size, before anything is read; anything else (a device, a pipe) is read up to
/// `max + 1` bytes and refused when it has more.
pub fn read_bounded(path: &Path, max: u64) -> std::io::Result<String> {
    let too_big = |what: String| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("{what}; this input may be at most {}", size_text(max)),
        )
    };
    // Opening a named pipe blocks until something writes to it: refused before the open.
    #[cfg(unix)]
    if let Ok(m) = std::fs::metadata(path) {
        use std::os::unix::fs::FileTypeExt as _;
        let t = m.file_type();
        if t.is_fifo() || t.is_socket() {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "it is a named pipe or socket, not a file (reading it could wait forever)",
            ));
        }
    }
    let f = std::fs::File::open(path)?;
    let meta = f.metadata()?;
    if meta.is_dir() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "it is a directory",
        ));
    }
    if meta.is_file() && meta.len() > max {
        return Err(too_big(format!("the file is {}", size_text(meta.len()))));
    }
    let mut bytes = Vec::new();
    f.take(max + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > max {
        return Err(too_big(format!("it holds more than {}", size_text(max))));
    }
    String::from_utf8(bytes).map_err(|e| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("not UTF-8 text (byte {})", e.utf8_error().valid_up_to()),
        )
    })
}

/// `n` bytes as `12 MB`, `3.4 kB` or `17 bytes`.
fn size_text(n: u64) -> String {
    match n {
        0..1_000 => format!("{n} bytes"),
        1_000..1_000_000 => format!("{:.1} kB", n as f64 / 1e3),
        _ => format!("{:.1} MB", n as f64 / 1e6),
    }
}

/// `x` for a message: as `{}` prints it (`0.4`, `20`), but in exponent form (`1e-300`, `2e301`)
/// below 1e-4 or from 1e16 on in magnitude, where `{}` prints every digit.
///
/// ```
/// use quadctl_engine::text::num;
/// assert_eq!((num(20.0), num(0.0001), num(0.0)), ("20".into(), "0.0001".into(), "0".into()));
/// assert_eq!((num(1e-300), num(-2e301)), ("1e-300".into(), "-2e301".into()));
/// ```
pub fn num(x: f64) -> String {
    if exponent_form(x) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// A derived value (a rate from a step, a period from a rate) for a message: [`num`] to six
/// significant digits, trailing zeros dropped (`3333.33` for 1/3e-4, where `{}` prints
/// `3333.3333333333335`).
///
/// ```
/// use quadctl_engine::text::approx;
/// assert_eq!((approx(1.0 / 3e-4), approx(1.0 / 1000.0), approx(20.0)), ("3333.33".into(), "0.001".into(), "20".into()));
/// assert_eq!((approx(1.0 / 3e-7), approx(1.0 / 3e7)), ("3.33333e6".into(), "3.33333e-8".into()));
/// ```
pub fn approx(x: f64) -> String {
    let trim = |s: String| -> String {
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_owned()
        } else {
            s
        }
    };
    if !x.is_finite() || x == 0.0 {
        return num(x);
    }
    if exponent_form(x) || x.abs() >= 1e6 {
        let s = format!("{x:.5e}");
        let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
        return format!("{}e{e}", trim(m.to_owned()));
    }
    let digits = x.abs().log10().floor() as i32 + 1;
    let d = (6 - digits).max(0) as usize;
    trim(format!("{x:.d$}"))
}

/// [`num`] with `d` decimals (`{:.d$}`), or `d` decimals of the mantissa in exponent form.
pub fn num_prec(x: f64, d: usize) -> String {
    if exponent_form(x) {
        format!("{x:.d$e}")
    } else {
        format!("{x:.d$}")
    }
}

/// Whether [`num`] prints `x` in exponent form: finite, non-zero, outside [1e-4, 1e16).
fn exponent_form(x: f64) -> bool {
    let a = x.abs();
    a != 0.0 && a.is_finite() && !(1e-4..1e16).contains(&a)
}

/// `s` cut to at most 60 characters (`…` and the count of the rest after it): a value quoted in
/// a message stays one readable line (messages quote it with `{:?}`, which escapes control
/// characters).
pub fn quoted(s: &str) -> String {
    quoted_at(s, 60)
}

/// [`quoted`] cut at `max` characters.
pub fn quoted_at(s: &str, max: usize) -> String {
    let n = s.chars().count();
    let head: String = s.chars().take(max).collect();
    if n > max {
        format!("{head}… ({} more characters)", n - max)
    } else {
        head
    }
}

/// TOML text (as the `toml` crate writes it) with every float written in more than 24
/// characters put in exponent form: the crate writes `1e300` as 301 digits and `2e-59` with 59
/// zeros. Strings and comments are kept as they are; the values read back bit for bit.
///
/// ```
/// use quadctl_engine::text::compact_toml_floats;
/// let big = format!("{}", 1e300); // what the toml crate writes (then ".0")
/// let t = format!("a = {big}.0\nb = [2.5, -{}]\ns = \"{big}.0 é\" # {big}.0\n", 2e-59);
/// let c = compact_toml_floats(&t);
/// assert_eq!(c, format!("a = 1e300\nb = [2.5, -2e-59]\ns = \"{big}.0 é\" # {big}.0\n"));
/// ```
pub fn compact_toml_floats(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    let mut prev: Option<char> = None;
    while let Some(c) = rest.chars().next() {
        let took = match c {
            '"' | '\'' => string_len(rest, c),
            '#' => rest.find('\n').unwrap_or(rest.len()),
            c if (c.is_ascii_digit() || c == '-' || c == '+')
                && !prev.is_some_and(|p| p.is_alphanumeric() || p == '_' || p == '-') =>
            {
                let n = rest
                    .find(|ch: char| !(ch.is_ascii_digit() || "+-._eE".contains(ch)))
                    .unwrap_or(rest.len());
                let tok = &rest[..n];
                match tok.parse::<f64>() {
                    Ok(v) if n > 24 && tok.contains('.') && v.is_finite() => {
                        out.push_str(&format!("{v:e}"));
                        rest = &rest[n..];
                        prev = tok.chars().last();
                        continue;
                    }
                    _ => n.max(c.len_utf8()),
                }
            }
            c => c.len_utf8(),
        };
        out.push_str(&rest[..took]);
        prev = rest[..took].chars().last();
        rest = &rest[took..];
    }
    out
}

/// The length of the TOML string that starts `s` (quote `q`; `"""`/`'''` multi-line; `\` escapes
/// in basic strings), or all of `s` when it is not closed.
fn string_len(s: &str, q: char) -> usize {
    let triple: String = [q; 3].iter().collect();
    let (open, close) = if s.starts_with(&triple) {
        (3, triple.as_str())
    } else {
        (1, if q == '"' { "\"" } else { "'" })
    };
    let mut i = open;
    let b = s.as_bytes();
    while i < b.len() {
        if q == '"' && b[i] == b'\\' {
            i += 2;
            continue;
        }
        if b[i..].starts_with(close.as_bytes()) {
            // A closing triple quote may be followed by one or two more quotes of the string.
            let mut j = i + close.len();
            while close.len() == 3 && j < b.len() && b[j] == q as u8 && j < i + 5 {
                j += 1;
            }
            return j;
        }
        i += 1;
    }
    s.len()
}
