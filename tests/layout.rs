//! The module layout's rules, checked on the source: no stage kind imports another (what kinds
//! share lives in src/stages/common.rs), and src/analysis/ neither reads files nor runs the agent
//! (simulation is in src/agent/, reading label files in src/readers.rs).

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
