//! The repository's layout as its docs state it: `docs/adding-a-law.md` lists every source file
//! that names a law (for the SO(3) baseline, outside its own file, its tests, the docs and the
//! presets), so the recipe cannot miss a place or keep one that is gone.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Source files under `dir` (Rust, Python, C), skipping build outputs, tests and virtualenvs.
fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        let name = e.file_name().to_string_lossy().into_owned();
        if p.is_dir() {
            let skip = [
                "target",
                "tests",
                "benches",
                "examples",
                "presets",
                ".venv",
                "__pycache__",
            ];
            if !skip.contains(&name.as_str()) && !name.starts_with('.') {
                sources(&p, out);
            }
        } else if [".rs", ".py", ".c", ".h"].iter().any(|x| name.ends_with(x)) {
            out.push(p);
        }
    }
}

/// The files the recipe's section 2 lists: the backticked paths before each bullet's dash.
fn listed(doc: &str) -> BTreeSet<String> {
    let section = doc
        .split("\n## 2. ")
        .nth(1)
        .expect("docs/adding-a-law.md has a section 2")
        .split("\n## ")
        .next()
        .unwrap();
    let mut out = BTreeSet::new();
    for line in section.lines().filter(|l| l.starts_with("- ")) {
        let head = line.split(" — ").next().unwrap();
        out.extend(head.split('`').skip(1).step_by(2).map(str::to_string));
    }
    out
}

#[test]
fn the_recipe_for_a_new_law_lists_every_file_that_names_one() {
    let root = root();
    let doc = std::fs::read_to_string(root.join("docs/adding-a-law.md")).unwrap();
    let own = "crates/quadctl-core/src/baseline/geometric.rs";
    let mut files = Vec::new();
    for d in ["crates", "python", "embedded"] {
        sources(&root.join(d), &mut files);
    }
    let naming: BTreeSet<String> = files
        .iter()
        .filter(|p| {
            let text = std::fs::read_to_string(p).unwrap_or_default();
            ["geometric-so3", "GeometricSo3", "geometric_so3"]
                .iter()
                .any(|n| text.contains(n))
        })
        .map(|p| {
            p.strip_prefix(&root)
                .unwrap()
                .to_string_lossy()
                .replace('\\', "/")
        })
        .collect();
    assert!(
        files.len() > 100 && naming.contains(own),
        "the walk found {} sources, {naming:?} naming the law, not its own file: it is looking \
         in the wrong place",
        files.len(),
    );
    let naming: BTreeSet<String> = naming.into_iter().filter(|p| p != own).collect();
    // The target: a law is named by its own file and at most three others (the registry).
    assert!(
        naming.len() <= 3,
        "{} files besides its own name the law: {naming:?}",
        naming.len()
    );
    let listed = listed(&doc);
    let missing: Vec<_> = naming.difference(&listed).collect();
    let stale: Vec<_> = listed.difference(&naming).collect();
    assert!(
        missing.is_empty() && stale.is_empty(),
        "docs/adding-a-law.md, section 2: add {missing:?} (they name the law), remove {stale:?} \
         (they no longer do)"
    );
}

/// The top-level modules of core each source file's code (comments and its tests aside) reaches
/// through `crate::`.
fn core_imports() -> std::collections::BTreeMap<String, BTreeSet<String>> {
    let src = root().join("crates/quadctl-core/src");
    let mut files = Vec::new();
    sources(&src, &mut files);
    let mut graph = std::collections::BTreeMap::<String, BTreeSet<String>>::new();
    for f in files {
        let rel = f
            .strip_prefix(&src)
            .unwrap()
            .to_string_lossy()
            .replace('\\', "/");
        let module = rel
            .split('/')
            .next()
            .unwrap()
            .trim_end_matches(".rs")
            .to_string();
        let text = std::fs::read_to_string(&f).unwrap();
        let code = text.split("#[cfg(test)]").next().unwrap();
        let deps = graph.entry(module.clone()).or_default();
        for line in code.lines().filter(|l| !l.trim_start().starts_with("//")) {
            for part in line.split("crate::").skip(1) {
                let name: String = part
                    .chars()
                    .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                    .collect();
                if !name.is_empty() && name != module {
                    deps.insert(name);
                }
            }
        }
    }
    graph
}

#[test]
fn the_core_modules_import_each_other_without_a_cycle() {
    let graph = core_imports();
    assert!(
        graph.len() > 10 && graph["baseline"].contains("full_state"),
        "the scan of core's imports found {graph:?}"
    );
    // Depth-first search; a module met again on the current path closes a cycle.
    fn visit(
        m: &str,
        g: &std::collections::BTreeMap<String, BTreeSet<String>>,
        path: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) -> Option<Vec<String>> {
        if let Some(i) = path.iter().position(|p| p == m) {
            let mut cycle = path[i..].to_vec();
            cycle.push(m.to_string());
            return Some(cycle);
        }
        if !done.insert(m.to_string()) {
            return None;
        }
        path.push(m.to_string());
        for d in g.get(m).into_iter().flatten() {
            if let Some(c) = visit(d, g, path, done) {
                return Some(c);
            }
        }
        path.pop();
        None
    }
    let mut done = BTreeSet::new();
    for m in graph.keys() {
        if let Some(c) = visit(m, &graph, &mut Vec::new(), &mut done) {
            panic!("core's modules import in a circle: {}", c.join(" → "));
        }
    }
}
