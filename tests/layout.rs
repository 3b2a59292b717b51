//! The module layout's rules, checked on the source: no stage kind imports another (what kinds
//! share lives in src/stages/common.rs), and src/analysis/ neither reads files nor runs the agent
//! (simulation is in src/agent/, reading label files in src/readers.rs); the top-level modules form
//! no circle, and the report reads kinds only through the contracts of src/schemas/, as every kind,
//! figure and the findings read an input's tables.

use std::path::{Path, PathBuf};

fn rust_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "rs"))
        .collect();
    v.sort();
    v
}

fn src(sub: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src").join(sub)
}

/// The first path segment after each `prefix` in `text` (`super::{a, b::c}` gives a and b), with
/// its 1-based line.
fn segments_after(text: &str, prefix: &str) -> Vec<(usize, String)> {
    let ident = |s: &str| -> String {
        s.trim_start()
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect()
    };
    let mut out = Vec::new();
    for (at, _) in text.match_indices(prefix) {
        let line = text[..at].matches('\n').count() + 1;
        let rest = &text[at + prefix.len()..];
        if let Some(group) = rest.strip_prefix('{') {
            let end = group.find('}').unwrap_or(group.len());
            for item in group[..end].split(',') {
                out.push((line, ident(item)));
            }
        } else {
            out.push((line, ident(rest)));
        }
    }
    out
}

#[test]
fn segments_after_reads_plain_paths_and_groups() {
    let text = "use super::common::x;\nuse super::{Kind, checkpoint::Y};\nlet a = crate::stages::train::T;";
    assert_eq!(
        segments_after(text, "super::"),
        [
            (1, "common".to_string()),
            (2, "Kind".to_string()),
            (2, "checkpoint".to_string())
        ]
    );
    assert_eq!(segments_after(text, "stages::"), [(3, "train".to_string())]);
}

#[test]
fn no_stage_kind_imports_another() {
    let files = rust_files(&src("stages"));
    let stem = |p: &Path| p.file_stem().unwrap().to_string_lossy().into_owned();
    let kinds: Vec<String> = files
        .iter()
        .map(|p| stem(p))
        .filter(|s| s != "mod" && s != "common")
        .collect();
    assert!(kinds.len() >= 10, "{kinds:?}");
    let mut found = Vec::new();
    for file in files.iter().filter(|p| stem(p) != "mod") {
        let text = std::fs::read_to_string(file).unwrap();
        for prefix in ["super::", "stages::"] {
            for (line, seg) in segments_after(&text, prefix) {
                if seg != stem(file) && kinds.contains(&seg) {
                    found.push(format!("{}:{line}: uses stage `{seg}`", file.display()));
                }
            }
        }
    }
    assert!(
        found.is_empty(),
        "stage kinds import each other (move what they share to src/stages/common.rs):\n{}",
        found.join("\n")
    );
}

#[test]
fn analysis_reads_no_files_and_runs_no_agent() {
    let forbidden = [
        "std::fs",
        "File::",
        "read_parquet",
        "read_to_string",
        "crate::agent",
        "MazeEnv",
        "crate::stages",
        "crate::pipeline",
    ];
    let mut found = Vec::new();
    for file in rust_files(&src("analysis")) {
        let text = std::fs::read_to_string(&file).unwrap();
        for (n, line) in text.lines().enumerate() {
            let code = line.split("//").next().unwrap_or("");
            for f in forbidden.iter().filter(|f| code.contains(**f)) {
                found.push(format!("{}:{}: `{f}`", file.display(), n + 1));
            }
        }
    }
    assert!(
        found.is_empty(),
        "src/analysis/ is pure functions over tables and arrays:\n{}",
        found.join("\n")
    );
}

/// The top-level module of the library a `src/` file belongs to (`agent` for src/agent/ppo.rs,
/// `table` for src/table.rs), or None for lib.rs and main.rs.
fn top_module(file: &Path) -> Option<String> {
    let rel = file.strip_prefix(src("")).ok()?;
    let first = rel
        .components()
        .next()?
        .as_os_str()
        .to_string_lossy()
        .into_owned();
    let name = first.strip_suffix(".rs").unwrap_or(&first).to_string();
    (name != "lib" && name != "main" && name != "cli").then_some(name)
}

fn all_rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
        let p = e.unwrap().path();
        if p.is_dir() {
            all_rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// Arrows between the library's top-level modules: `crate::m` paths (and `super::m` from a file
/// directly under a top-level module's folder, or from src/x.rs), an exported macro pointing to
/// the module defining it; each arrow with one place that makes it. The same reading as
/// scripts/imports.py, which also draws circles of files and the layers.
fn module_arrows() -> std::collections::BTreeMap<(String, String), String> {
    let mut files = Vec::new();
    all_rust_files(&src(""), &mut files);
    files.sort();
    let mut macros = std::collections::BTreeMap::new();
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        let mut rest = text.as_str();
        while let Some(at) = rest.find("#[macro_export]") {
            rest = &rest[at..];
            if let Some(m) = rest.find("macro_rules!") {
                let name: String = rest[m + "macro_rules!".len()..]
                    .trim_start()
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                if let Some(top) = top_module(f) {
                    macros.insert(name, top);
                }
            }
            rest = &rest["#[macro_export]".len()..];
        }
    }
    let mut arrows = std::collections::BTreeMap::new();
    for f in &files {
        let Some(from) = top_module(f) else { continue };
        let text = std::fs::read_to_string(f).unwrap();
        let code: String = text
            .lines()
            .map(|l| l.split("//").next().unwrap_or(""))
            .collect::<Vec<_>>()
            .join("\n");
        let depth = f.strip_prefix(src("")).unwrap().components().count();
        let parent_is_root = depth == 1 || (depth == 2 && f.ends_with("mod.rs"));
        let mut prefixes = vec!["crate::"];
        if parent_is_root {
            prefixes.push("super::");
        }
        for prefix in prefixes {
            for (line, seg) in segments_after(&code, prefix) {
                let to = macros.get(&seg).cloned().unwrap_or(seg);
                if to != from && !to.is_empty() {
                    arrows
                        .entry((from.clone(), to))
                        .or_insert_with(|| format!("{}:{line}", f.display()));
                }
            }
        }
    }
    arrows
}

#[test]
fn the_top_level_modules_form_no_circle() {
    let arrows = module_arrows();
    let modules: std::collections::BTreeSet<&String> =
        arrows.keys().flat_map(|(a, b)| [a, b]).collect();
    assert!(modules.len() >= 15, "{modules:?}");
    // A circle exists iff some module reaches itself: depth-first search from each.
    let next = |m: &String| -> Vec<&String> {
        arrows
            .keys()
            .filter(|(a, _)| a == m)
            .map(|(_, b)| b)
            .collect()
    };
    for start in &modules {
        let mut stack: Vec<Vec<&String>> = vec![vec![start]];
        let mut seen = std::collections::BTreeSet::new();
        while let Some(path) = stack.pop() {
            let last = *path.last().unwrap();
            for n in next(last) {
                if n == *start {
                    let circle: Vec<String> = path
                        .iter()
                        .zip(path.iter().skip(1).chain([start]))
                        .map(|(a, b)| {
                            format!("{a} → {b} ({})", arrows[&((*a).clone(), (*b).clone())])
                        })
                        .collect();
                    panic!(
                        "top-level modules import each other in a circle (move what they share to a lower module; scripts/imports.py draws the picture):\n{}",
                        circle.join("\n")
                    );
                }
                if seen.insert(n) {
                    let mut p = path.clone();
                    p.push(n);
                    stack.push(p);
                }
            }
        }
    }
}

#[test]
fn the_module_arrows_see_paths_super_and_exported_macros() {
    let arrows = module_arrows();
    // Facts of today's source that the reading must find: `use crate::` paths, and an exported
    // macro (`crate::table_schema!` used in schemas/ is an arrow to table.rs).
    assert!(
        arrows.contains_key(&("stages".into(), "agent".into())),
        "{arrows:?}"
    );
    assert!(
        arrows.contains_key(&("schemas".into(), "table".into())),
        "{arrows:?}"
    );
    assert!(
        arrows.contains_key(&("report".into(), "schemas".into())),
        "{arrows:?}"
    );
}

#[test]
fn report_reads_kinds_only_through_their_contracts() {
    // The figures read tables of src/schemas/, never a kind's module; analysis draws no figure.
    let arrows = module_arrows();
    for (from, to) in [
        ("report", "stages"),
        ("analysis", "report"),
        ("schemas", "stages"),
    ] {
        assert!(
            !arrows.contains_key(&(from.to_string(), to.to_string())),
            "{from} → {to} at {}",
            arrows[&(from.to_string(), to.to_string())]
        );
    }
}

#[test]
fn kinds_and_figures_read_their_inputs_only_through_contracts() {
    // `InputInstance::read::<T>()` and `read_table::<T>()` name a table by its contract; a file
    // name joined to an input's folder (`.dir`) would read one by a string again.
    let mut files = Vec::new();
    all_rust_files(&src("stages"), &mut files);
    all_rust_files(&src("report"), &mut files);
    files.sort();
    let mut found = Vec::new();
    for file in &files {
        let text = std::fs::read_to_string(file).unwrap();
        for (n, line) in text.lines().enumerate() {
            let code = line.split("//").next().unwrap_or("");
            let folder = code.match_indices(".dir").any(|(at, _)| {
                !code[at + ".dir".len()..].starts_with(|c: char| c.is_alphanumeric() || c == '_')
            });
            if folder {
                found.push(format!("{}:{}", file.display(), n + 1));
            }
        }
    }
    assert!(
        found.is_empty(),
        "an input's folder read directly (read its tables with `input.read::<T>()`):\n{}",
        found.join("\n")
    );
}
