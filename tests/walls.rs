//! The stage walls, read from the source: scene -> render -> frames ->
//! measure -> sweep -> report, each stage importing only the stages and
//! data formats before it. The measurement in particular sees frames,
//! geometry and the layout file, never the scene or the renderer that made
//! a frame (so it cannot be tuned to them).

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// Every `.rs` file under `dir`.
fn rust_files(dir: &Path) -> Vec<std::path::PathBuf> {
    let (mut out, mut stack) = (Vec::new(), vec![dir.to_path_buf()]);
    while let Some(p) = stack.pop() {
        if p.is_dir() {
            stack.extend(std::fs::read_dir(&p).unwrap().map(|e| e.unwrap().path()));
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
    out
}

/// The crate modules a top-level module's code (tests and comments aside)
/// names as `crate::X`.
fn imports(src: &Path) -> BTreeMap<String, BTreeSet<String>> {
    let mut out: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for p in rust_files(src) {
        let rel = p.strip_prefix(src).unwrap();
        let top = rel
            .components()
            .next()
            .unwrap()
            .as_os_str()
            .to_string_lossy();
        let top = top.trim_end_matches(".rs").to_string();
        let text = std::fs::read_to_string(&p).unwrap();
        let code = text.split("#[cfg(test)]").next().unwrap_or("");
        let deps = out.entry(top.clone()).or_default();
        for line in code.lines() {
            let line = line.trim_start();
            if line.starts_with("//") {
                continue;
            }
            for (i, _) in line.match_indices("crate::") {
                let name: String = line[i + 7..]
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                if name != top {
                    deps.insert(name);
                }
            }
        }
    }
    out
}

#[test]
fn each_stage_imports_only_the_stages_before_it() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let got = imports(&src);
    let allowed: &[(&str, &[&str])] = &[
        ("geom", &[]),
        ("stats", &[]),
        ("layout_file", &[]),
        ("frame", &["geom"]),
        ("input", &["frame", "geom", "stats"]),
        ("scene", &["geom"]),
        ("render", &["scene", "frame", "geom"]),
        ("truth", &["scene", "render", "geom"]),
        (
            "sequence",
            &["scene", "render", "frame", "truth", "geom", "layout_file"],
        ),
        (
            "measure",
            &["frame", "input", "geom", "layout_file", "stats"],
        ),
        ("overlay", &["frame", "measure", "geom"]),
        ("tables", &[]),
        (
            "sweep",
            &[
                "scene",
                "render",
                "frame",
                "truth",
                "geom",
                "layout_file",
                "sequence",
                "measure",
                "stats",
                "tables",
            ],
        ),
        // The report reads the bench's tables, never the sweep's code.
        ("report", &["measure", "stats", "tables"]),
    ];
    for (stage, may) in allowed {
        let deps = got
            .get(*stage)
            .unwrap_or_else(|| panic!("no module {stage}"));
        let bad: Vec<&String> = deps.iter().filter(|d| !may.contains(&d.as_str())).collect();
        assert!(
            bad.is_empty(),
            "{stage} imports {bad:?} (may import {may:?})"
        );
    }
}

/// Every file says what it uses: no glob imports (`use super::*`, `use
/// x::*`) in `src/`, tests included, but rayon's prelude, which is meant
/// to be imported whole (its traits' methods are all it holds).
#[test]
fn no_file_hides_what_it_imports() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut globs = Vec::new();
    for p in rust_files(&src) {
        for (n, line) in std::fs::read_to_string(&p).unwrap().lines().enumerate() {
            let l = line.trim();
            if l.starts_with("use ") && l.ends_with("::*;") && l != "use rayon::prelude::*;" {
                globs.push(format!("{}:{}: {l}", p.display(), n + 1));
            }
        }
    }
    assert!(globs.is_empty(), "glob imports:\n{}", globs.join("\n"));
}

/// No two files import each other, directly or round a loop: a module
/// path's file for each `crate::…`, `super::…` path in a file's code (tests
/// and comments aside; `{a, b}` groups expanded), ancestors and
/// descendants left out (a child naming its parent's items, a parent its
/// child's, is one room), and the graph of the rest must have no cycle.
/// (`estimate` ↔ `measurer` through `FrameObs`, `cli/layout` ↔
/// `cli/measure` through `read` were two.)
#[test]
fn no_two_files_import_each_other() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let src = root.join("src");
    let files = rust_files(&src);
    let mods: BTreeMap<Vec<String>, usize> = files
        .iter()
        .enumerate()
        .map(|(i, p)| (module_of(&src, p), i))
        .collect();
    let mut edges: Vec<BTreeSet<usize>> = vec![BTreeSet::new(); files.len()];
    for (i, p) in files.iter().enumerate() {
        let me = module_of(&src, p);
        // The binary's files (main.rs, cli/) are their own crate: their
        // `crate::` is not the library's.
        let bin = me.first().is_some_and(|f| f == "cli") || me.is_empty() && p.ends_with("main.rs");
        let text = std::fs::read_to_string(p).unwrap();
        let code = text.split("#[cfg(test)]").next().unwrap_or("");
        for line in code
            .lines()
            .map(str::trim_start)
            .filter(|l| !l.starts_with("//"))
        {
            for (base, tail) in path_starts(line, &me, bin) {
                for rest in expand(tail) {
                    let mut base = base.clone();
                    let mut rest = rest.as_slice();
                    while rest.first().is_some_and(|s| s == "super") {
                        base.pop();
                        rest = &rest[1..];
                    }
                    // The longest prefix that is a file's module.
                    let mut best = None;
                    for s in rest {
                        base.push(s.clone());
                        if let Some(j) = mods.get(&base) {
                            best = Some((*j, base.clone()));
                        }
                    }
                    let Some((j, tm)) = best else { continue };
                    if j != i && !(tm.starts_with(&me) || me.starts_with(&tm)) {
                        edges[i].insert(j);
                    }
                }
            }
        }
    }
    let mut state = vec![0u8; files.len()];
    for n in 0..files.len() {
        if state[n] == 0
            && let Some(c) = cycle_from(n, &edges, &mut state, &mut Vec::new())
        {
            let names: Vec<String> = (c.iter())
                .map(|i| files[*i].strip_prefix(root).unwrap().display().to_string())
                .collect();
            panic!("an import circle: {}", names.join(" -> "));
        }
    }
}

/// A file's module path ("measure::sphere::limb" as its segments).
fn module_of(src: &Path, p: &Path) -> Vec<String> {
    let rel = p.strip_prefix(src).unwrap().with_extension("");
    let mut parts: Vec<String> = rel
        .iter()
        .map(|c| c.to_string_lossy().to_string())
        .collect();
    if parts
        .last()
        .is_some_and(|l| l == "mod" || l == "lib" || l == "main")
    {
        parts.pop();
    }
    parts
}

/// Each `super::…` or (in the library) `crate::…` path in `line`: the
/// module it starts from and the text after its first segment.
fn path_starts<'a>(line: &'a str, me: &[String], bin: bool) -> Vec<(Vec<String>, &'a str)> {
    let mut out = Vec::new();
    for (word, base) in [
        ("super::", me[..me.len().saturating_sub(1)].to_vec()),
        ("crate::", Vec::new()),
    ] {
        if word == "crate::" && bin {
            continue;
        }
        for (at, _) in line.match_indices(word) {
            let before = line[..at].chars().last();
            if before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':') {
                continue;
            }
            out.push((base.clone(), &line[at + word.len() - 2..]));
        }
    }
    out
}

/// The segment lists of `::a::b`, `::a::{b, c::d}` (one level of group).
fn expand(tail: &str) -> Vec<Vec<String>> {
    let word = |t: &str| -> String {
        t.trim_start()
            .split(|c: char| !(c.is_alphanumeric() || c == '_'))
            .next()
            .unwrap_or("")
            .to_string()
    };
    let mut head: Vec<String> = Vec::new();
    let mut t = tail;
    while let Some(r) = t.strip_prefix("::") {
        if let Some(group) = r.strip_prefix('{') {
            let inner = group.split('}').next().unwrap_or("");
            return inner
                .split(',')
                .map(|name| {
                    let mut b = head.clone();
                    for seg in name.split("::") {
                        let w = word(seg);
                        if w.is_empty() || w == "self" {
                            break;
                        }
                        b.push(w);
                    }
                    b
                })
                .collect();
        }
        let w = word(r);
        if w.is_empty() {
            break;
        }
        t = &r[w.len()..];
        head.push(w);
    }
    vec![head]
}

/// A cycle through `n` in `edges`, by depth-first search.
fn cycle_from(
    n: usize,
    edges: &[BTreeSet<usize>],
    state: &mut [u8],
    stack: &mut Vec<usize>,
) -> Option<Vec<usize>> {
    state[n] = 1;
    stack.push(n);
    for &m in &edges[n] {
        if state[m] == 1 {
            let k = stack.iter().position(|x| *x == m).unwrap_or(0);
            return Some(stack[k..].to_vec());
        }
        if state[m] == 0
            && let Some(c) = cycle_from(m, edges, state, stack)
        {
            return Some(c);
        }
    }
    stack.pop();
    state[n] = 2;
    None
}

/// Rooms a reader can hold in mind: no file in `src/` over 600 lines, no
/// function over 80 (its code before any `#[cfg(test)]`; a function is
/// counted from its `fn` line to the `}` at the same indentation).
#[test]
fn no_file_over_600_lines_and_no_function_over_80() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut long = Vec::new();
    for p in rust_files(&src) {
        let text = std::fs::read_to_string(&p).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        if lines.len() > 600 {
            long.push(format!("{}: {} lines", p.display(), lines.len()));
        }
        let code = lines
            .iter()
            .position(|l| l.starts_with("#[cfg(test)]"))
            .unwrap_or(lines.len());
        for (i, l) in lines[..code].iter().enumerate() {
            let t = l.trim_start();
            let indent = &l[..l.len() - t.len()];
            let head = [
                "pub(crate) fn ",
                "pub(super) fn ",
                "pub fn ",
                "fn ",
                "const fn ",
            ];
            if !head.iter().any(|h| t.starts_with(h)) || t.ends_with(';') {
                continue;
            }
            let close = format!("{indent}}}");
            if let Some(n) = lines[i + 1..code].iter().position(|x| *x == close)
                && n + 2 > 80
            {
                long.push(format!(
                    "{}:{}: a function of {} lines",
                    p.display(),
                    i + 1,
                    n + 2
                ));
            }
        }
    }
    assert!(long.is_empty(), "too long:\n{}", long.join("\n"));
}
