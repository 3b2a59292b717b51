//! docs/extending.md's two diffs (adding an auxiliary task, adding a maze variant), checked against
//! the source: every hunk applies to today's files, so the documented diffs cannot rot. The ignored
//! test goes further and compiles: the crate with each diff applied builds, and with one place of
//! it left out does not, the compiler naming that place (`cargo test --release --test extending --
//! --ignored`; it checks a copy of the crate, a few minutes the first time).

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// One file's part of a diff: its path and hunks, each the lines it expects and the lines it
/// leaves (context included in both).
struct FileDiff {
    path: String,
    hunks: Vec<(Vec<String>, Vec<String>)>,
}

/// The ```diff blocks of docs/extending.md, in order, each parsed into its files.
fn documented_diffs() -> Vec<Vec<FileDiff>> {
    let doc = std::fs::read_to_string(root().join("docs/extending.md")).expect("docs/extending.md");
    let mut diffs = Vec::new();
    let mut lines = doc.lines();
    while lines.any(|l| l == "```diff") {
        let block: Vec<&str> = lines.by_ref().take_while(|l| *l != "```").collect();
        diffs.push(parse(&block));
    }
    diffs
}

fn parse(block: &[&str]) -> Vec<FileDiff> {
    let mut files: Vec<FileDiff> = Vec::new();
    for line in block {
        if let Some(path) = line.strip_prefix("+++ b/") {
            files.push(FileDiff {
                path: path.to_string(),
                hunks: Vec::new(),
            });
        } else if ["--- ", "diff ", "index "]
            .iter()
            .any(|p| line.starts_with(p))
        {
            continue;
        } else if line.starts_with("@@") {
            let file = files.last_mut().expect("a hunk before its file's +++ line");
            file.hunks.push((Vec::new(), Vec::new()));
        } else if let Some((old, new)) = files.last_mut().and_then(|f| f.hunks.last_mut()) {
            // An empty line is a blank context line whose one space an editor dropped.
            let (mark, text) = line.split_at(line.len().min(1));
            match mark {
                "-" => old.push(text.to_string()),
                "+" => new.push(text.to_string()),
                _ => {
                    old.push(text.to_string());
                    new.push(text.to_string());
                }
            }
        }
    }
    files
}

/// `text` with the hunks applied in order, each where its expected lines next occur; the hunks
/// one of whose added lines contains `skip` are left out. Err names a hunk that does not apply.
fn apply(text: &str, file: &FileDiff, skip: Option<&str>) -> Result<String, String> {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let mut from = 0;
    for (k, (old, new)) in file.hunks.iter().enumerate() {
        if skip.is_some_and(|s| new.iter().any(|l| l.contains(s) && !old.contains(l))) {
            continue;
        }
        let at = (from..lines.len())
            .find(|&i| lines.get(i..i + old.len()) == Some(&old[..]))
            .ok_or_else(|| format!("{}: hunk {} does not apply", file.path, k + 1))?;
        let tail = lines.split_off(at + old.len());
        lines.truncate(at);
        lines.extend(new.iter().cloned());
        from = lines.len();
        lines.extend(tail);
    }
    Ok(lines.join("\n") + "\n")
}

#[test]
fn the_documented_diffs_apply_to_todays_source() {
    let diffs = documented_diffs();
    assert_eq!(diffs.len(), 2, "an aux task and a maze variant");
    for diff in &diffs {
        for file in diff {
            let text = std::fs::read_to_string(root().join(&file.path)).expect(&file.path);
            let patched = apply(&text, file, None).unwrap();
            assert_ne!(patched, text, "{}", file.path);
        }
    }
}

/// Copies what `cargo check` of the library needs into `dir`, with `diff` applied (less the hunks
/// `skip` names).
fn patched_copy(dir: &Path, diff: &[FileDiff], skip: Option<&str>) {
    fn copy(from: &Path, to: &Path) {
        if from.is_dir() {
            std::fs::create_dir_all(to).unwrap();
            for e in std::fs::read_dir(from).unwrap() {
                let e = e.unwrap();
                copy(&e.path(), &to.join(e.file_name()));
            }
        } else {
            std::fs::copy(from, to).unwrap();
        }
    }
    // data/reference: the labelled set and the biology table the library embeds (include_bytes!).
    for item in [
        "Cargo.toml",
        "Cargo.lock",
        "build.rs",
        "src",
        "benches",
        "data/reference",
    ] {
        copy(&root().join(item), &dir.join(item));
    }
    // Cargo reads every declared target's file; the tests' own files are all it needs of tests/.
    std::fs::create_dir_all(dir.join("tests")).unwrap();
    for e in std::fs::read_dir(root().join("tests")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "rs") {
            std::fs::copy(&p, dir.join("tests").join(p.file_name().unwrap())).unwrap();
        }
    }
    for file in diff {
        let path = dir.join(&file.path);
        let text = std::fs::read_to_string(&path).unwrap();
        std::fs::write(&path, apply(&text, file, skip).unwrap()).unwrap();
    }
}

/// `cargo check --lib` of `dir`: whether it built, and what the compiler said.
fn check(dir: &Path) -> (bool, String) {
    let o = Command::new(env!("CARGO"))
        .args([
            "check",
            "--lib",
            "--release",
            "--locked",
            "--offline",
            "--quiet",
        ])
        .current_dir(dir)
        .env("CARGO_TARGET_DIR", root().join("target/extending"))
        .output()
        .unwrap();
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
#[ignore = "compiles two copies of the crate: run with --ignored"]
fn the_documented_diffs_compile_and_each_left_out_place_is_named() {
    let diffs = documented_diffs();
    // Per diff: a line one of its hunks adds, and the file the compiler must then name.
    let left_out = [
        ("| GoalAngle => None", "src/report/tasks.rs"),
        ("(WallColours::Three, None)", "src/maze/arena.rs"),
    ];
    for (diff, (skip, file)) in diffs.iter().zip(left_out) {
        let dir = tempfile::tempdir().unwrap();
        patched_copy(dir.path(), diff, None);
        let (ok, said) = check(dir.path());
        assert!(ok, "the documented diff does not compile:\n{said}");
        let dir = tempfile::tempdir().unwrap();
        patched_copy(dir.path(), diff, Some(skip));
        let (ok, said) = check(dir.path());
        assert!(!ok, "left out `{skip}`, the crate still compiles");
        assert!(
            said.contains("E0004") && said.contains(file),
            "left out `{skip}`, the compiler should name {file} (non-exhaustive patterns):\n{said}"
        );
    }
}
