//! Messages of a scenario (or campaign) that cannot be read, made to point at the cause: the key
//! path down to the value, serde's jargon said in the file's terms, and "did you mean" for a
//! near-miss key, kind or preset name.

use crate::error::ConfigError;

/// The candidate nearest to `given`, if one is near enough to be what was meant: one that
/// `given` begins (`k1z` → `k1z_n`), one that begins `given` (`simx` → `sim`), else the nearest
/// by edit distance within a third of the length (at least 1, at most 3).
pub fn suggest<'a>(given: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let cands: Vec<&str> = candidates.into_iter().filter(|c| *c != given).collect();
    if given.is_empty() {
        return None;
    }
    let shortest = |it: &mut dyn Iterator<Item = &'a str>| it.min_by_key(|c| (c.len(), *c));
    if let Some(c) = shortest(&mut cands.iter().copied().filter(|c| c.starts_with(given))) {
        return Some(c);
    }
    if let Some(c) = cands
        .iter()
        .copied()
        .filter(|c| given.starts_with(*c) && c.len() * 2 >= given.len())
        .max_by_key(|c| c.len())
    {
        return Some(c);
    }
    let limit = (given.chars().count() / 3).clamp(1, 3);
    cands
        .iter()
        .map(|c| (edit_distance(given, c), *c))
        .filter(|(d, _)| *d <= limit)
        .min()
        .map(|(_, c)| c)
}

/// Levenshtein distance (characters).
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != *cb)).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

/// `` `a`, `b` `` of serde's "expected one of `a`, `b`" (empty when there is no such list).
fn listed(message: &str) -> Vec<&str> {
    let Some(i) = message.find("expected one of ") else {
        return Vec::new();
    };
    message[i..]
        .split('`')
        .skip(1)
        .step_by(2)
        .filter(|s| !s.is_empty())
        .collect()
}

/// The text between the first pair of backticks after `lead` (`` unknown field `x` `` → `x`).
fn quoted_after<'a>(message: &'a str, lead: &str) -> Option<&'a str> {
    let rest = &message[message.find(lead)? + lead.len()..];
    let rest = rest.strip_prefix('`')?;
    Some(&rest[..rest.find('`')?])
}

/// serde's message with the float it quotes printed as quadctl prints numbers (serde prints
/// every digit: `1e308` as 309 of them).
pub(crate) fn short_floats(message: String) -> String {
    match quoted_after(&message, "invalid type: floating point ").map(String::from) {
        Some(v) => match v.parse::<f64>() {
            Ok(x) => message.replacen(&format!("`{v}`"), &format!("`{}`", crate::text::num(x)), 1),
            Err(_) => message,
        },
        None => message,
    }
}

/// `"a.b"` joined: `.` (serde_path_to_error's root) is the empty path.
fn join(outer: &str, inner: &str) -> String {
    match (outer, inner) {
        ("" | ".", i) => i.to_string(),
        (o, "" | ".") => o.to_string(),
        (o, i) if i.starts_with('[') => format!("{o}{i}"),
        (o, i) => format!("{o}.{i}"),
    }
}

/// The key paths under `v` (relative, `a.b[2]`) of arrays with `len` elements.
fn arrays_of_len(v: &toml::Value, len: usize, at: &str, found: &mut Vec<String>) {
    match v {
        toml::Value::Array(a) => {
            if a.len() == len {
                found.push(at.to_string());
            }
            for (i, x) in a.iter().enumerate() {
                arrays_of_len(x, len, &format!("{at}[{i}]"), found);
            }
        }
        toml::Value::Table(t) => {
            for (k, x) in t {
                arrays_of_len(x, len, &join(at, k), found);
            }
        }
        _ => {}
    }
}

/// The error "at `path`: message", said so that it points at the cause. `value` is what the
/// document holds at `path`, when known: serde loses the path inside a table read by `kind`
/// (internally tagged), so an array of the wrong length is looked for under it.
pub fn at(path: &str, message: &str, value: Option<&toml::Value>) -> ConfigError {
    ConfigError::Parse(explain(path, message, value))
}

/// The text of [`at`].
pub fn explain(path: &str, message: &str, value: Option<&toml::Value>) -> String {
    let mut path = if path == "." {
        String::new()
    } else {
        path.to_string()
    };
    let mut message = message.trim().to_string();
    // An inner reader's own "at `x`: …" (the reference and controller tables are read in two
    // steps): one path.
    while let Some(rest) = message.strip_prefix("at `")
        && let Some(end) = rest.find("`: ")
    {
        path = join(&path, &rest[..end]);
        message = rest[end + 3..].to_string();
    }
    // An array of the wrong length inside a `kind` table: serde names only the table.
    if let Some(v) = value
        && let Some(n) = message
            .strip_prefix("invalid length ")
            .and_then(|r| r.split(',').next())
            .and_then(|n| n.trim().parse::<usize>().ok())
    {
        let inner = path_below(v, &path);
        let mut found = Vec::new();
        if let Some(inner) = inner {
            arrays_of_len(inner, n, "", &mut found);
        }
        match found.as_slice() {
            [one] => path = join(&path, one),
            [] => {}
            many => {
                message = format!(
                    "{message} (one of {})",
                    many.iter()
                        .map(|p| format!("`{}`", join(&path, p)))
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            }
        }
    }
    // A table with `kind = …` written as something else: serde's "variant identifier".
    if message.contains("expected variant identifier") {
        while path.ends_with(']') {
            path.truncate(path.rfind('[').unwrap_or(path.len()));
        }
        let found = message
            .strip_prefix("invalid type: ")
            .and_then(|r| r.split(',').next())
            .map(|f| match f {
                "sequence" => "an array".to_string(),
                "map" => "a table".to_string(),
                other => other.to_string(),
            })
            .unwrap_or_else(|| "another value".into());
        message = format!(
            "expected a table naming its `kind` (e.g. `{{ kind = \"…\" }}`; `quadctl show xian2015` shows the forms), found {found}"
        );
    }
    message = short_floats(message);
    // "did you mean": a near-miss key or kind.
    for lead in ["unknown field ", "unknown variant "] {
        if let Some(given) = quoted_after(&message, lead)
            && let Some(s) = suggest(given, listed(&message))
        {
            message = format!("{message}; did you mean `{s}`?");
            break;
        }
    }
    if path.is_empty() {
        message
    } else {
        format!("at `{path}`: {message}")
    }
}

/// The value at a dotted key path (`a.b[1].c`) under `v` (the document's root).
fn path_below<'a>(v: &'a toml::Value, path: &str) -> Option<&'a toml::Value> {
    let mut cur = v;
    for part in path.split('.').filter(|p| !p.is_empty()) {
        let (key, idx) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if !key.is_empty() {
            cur = cur.get(key)?;
        }
        for i in idx.split(['[', ']']).filter(|s| !s.is_empty()) {
            cur = cur.get(i.parse::<usize>().ok()?)?;
        }
    }
    Some(cur)
}

/// The top-level keys a scenario must have.
pub const SCENARIO_REQUIRED: [&str; 7] = [
    "name",
    "plant",
    "initial",
    "reference",
    "disturbance",
    "controller",
    "sim",
];

/// An empty document, or one without some of the keys it needs, said as such (serde would say
/// "missing field `name`" of an empty file). `None` when every required key is there.
pub fn missing_tables(doc: &toml::Table, required: &[&str], what: &str) -> Option<ConfigError> {
    if doc.is_empty() {
        return Some(ConfigError::Parse(format!(
            "the {what} is empty (no keys): it needs {} (`quadctl show xian2015` prints a complete one)",
            required
                .iter()
                .map(|k| format!("`{k}`"))
                .collect::<Vec<_>>()
                .join(", ")
        )));
    }
    let absent: Vec<&str> = required
        .iter()
        .copied()
        .filter(|k| !doc.contains_key(*k))
        .collect();
    let missing: Vec<String> = absent.iter().map(|k| format!("`{k}`")).collect();
    // A key present that is a near miss of a missing one (`simx` for `sim`).
    let meant: String = doc
        .keys()
        .filter_map(|k| {
            suggest(k, absent.iter().copied()).map(|m| format!("; did you mean `{m}` for `{k}`?"))
        })
        .collect();
    (!missing.is_empty()).then(|| {
        ConfigError::Parse(format!(
            "the {what} has no {} (it has {}; `quadctl show xian2015` prints a complete one){meant}",
            missing.join(", "),
            doc.keys()
                .map(|k| format!("`{k}`"))
                .collect::<Vec<_>>()
                .join(", ")
        ))
    })
}
