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
        ("input", &["frame", "geom"]),
        ("scene", &["geom"]),
        ("render", &["scene", "frame", "geom"]),
        ("truth", &["scene", "render", "geom"]),
        (
            "sequence",
            &["scene", "render", "frame", "truth", "geom", "layout_file"],
        ),
        ("measure", &["frame", "geom", "layout_file", "stats"]),
        ("overlay", &["frame", "measure", "geom"]),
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
    // The sweep and the report may read everything before them, never the
    // command line.
    for stage in ["sweep", "report"] {
        assert!(!got[stage].contains("cli"), "{stage}: {:?}", got[stage]);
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
