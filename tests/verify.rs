//! `mwm-pipe verify` and the damaged status of `plan` / `status` (issue 21): a small store is built
//! once by a tiny pipeline; each of many corruptions is applied to its own copy of it, and each
//! must be named by `verify` (exit 1) while `plan` and `status` never count the entry cached.
//! Nothing they do changes the store.

mod common;
use common::{copy_tree, mwm, text, tiny, write_pipeline, TINY_SEEDS};
use std::path::{Path, PathBuf};

/// Every file under `dir` with its bytes (folders as `None`): what "changes nothing" compares.
fn tree(dir: &Path) -> Vec<(PathBuf, Option<Vec<u8>>)> {
    let mut out = Vec::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                out.push((p.clone(), None));
                todo.push(p);
            } else {
                out.push((p.clone(), Some(std::fs::read(&p).unwrap())));
            }
        }
    }
    out.sort();
    out
}

/// An entry of the pristine store: its stage's instance id and folder.
struct Entry {
    id: String,
    stage: String,
    dir: PathBuf,
}

/// The pipeline's instances and their store folders, from `plan --json`.
fn entries(root: &Path, file: &str) -> Vec<Entry> {
    let plan: serde_json::Value = serde_json::from_str(&String::from_utf8_lossy(
        &mwm(root, &["plan", file, "--json"]).stdout,
    ))
    .unwrap();
    fn kind_of(stage: &str) -> &str {
        match stage {
            "checkpoints" => "checkpoint",
            "model" => "strategy-model",
            "curves" => "report",
            s => s,
        }
    }
    plan["instances"]
        .as_array()
        .unwrap()
        .iter()
        .map(|i| {
            let stage = i["stage"].as_str().unwrap().to_string();
            Entry {
                id: i["instance"].as_str().unwrap().to_string(),
                dir: root
                    .join("data/store")
                    .join(kind_of(&stage))
                    .join(i["key"].as_str().unwrap()),
                stage,
            }
        })
        .collect()
}

fn first_file(dir: &Path, ext: &str) -> PathBuf {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == ext))
        .collect();
    v.sort();
    v.into_iter()
        .next()
        .unwrap_or_else(|| panic!("no .{ext} in {}", dir.display()))
}

/// One corruption: what it does to a store copy's entry `e`, the path `verify` must name, a
/// fragment of the reason, and whether the entry stays usable (stray items beside intact files).
struct Case {
    name: &'static str,
    stage: &'static str,
    damage: fn(&Path, &Entry) -> PathBuf,
    why: &'static str,
    /// Found by the default size check of plan/status (not only by `--verify`).
    by_size: bool,
    /// An entry `run` would recompute (plan must not call it cached); false for stray items.
    damaged: bool,
}

/// Rewrites the entry folder `d`'s meta.json after `edit` changed its JSON.
fn edit_meta(d: &Path, edit: impl FnOnce(&mut serde_json::Value)) {
    let f = d.join("meta.json");
    let mut m: serde_json::Value = serde_json::from_slice(&std::fs::read(&f).unwrap()).unwrap();
    edit(&mut m);
    std::fs::write(&f, m.to_string()).unwrap();
}

fn at(root: &Path, e: &Entry) -> PathBuf {
    root.join(
        e.dir
            .strip_prefix(e.dir.ancestors().nth(4).unwrap())
            .unwrap(),
    )
}

fn truncate(p: &Path, keep: usize) {
    let b = std::fs::read(p).unwrap();
    std::fs::write(p, &b[..keep.min(b.len())]).unwrap();
}

const CASES: &[Case] = &[
    Case {
        name: "train table truncated to half",
        stage: "train",
        by_size: true,
        damaged: true,
        why: "bytes, meta.json records",
        damage: |r, e| {
            let d = at(r, e);
            let f = d.join("curve.parquet");
            let n = std::fs::metadata(&f).unwrap().len() as usize;
            truncate(&f, n / 2);
            d
        },
    },
    Case {
        name: "checkpoint table truncated to nothing",
        stage: "checkpoints",
        by_size: true,
        damaged: true,
        why: "has 0 bytes",
        damage: |r, e| {
            let d = at(r, e);
            truncate(&first_file(&d, "parquet"), 0);
            d
        },
    },
    Case {
        name: "train table zeroed, same size",
        stage: "train",
        by_size: false,
        damaged: true,
        why: "does not match its recorded BLAKE3 hash",
        damage: |r, e| {
            let d = at(r, e);
            let f = first_file(&d, "parquet");
            let n = std::fs::metadata(&f).unwrap().len() as usize;
            std::fs::write(&f, vec![0u8; n]).unwrap();
            d
        },
    },
    Case {
        name: "one byte of a checkpoint table edited",
        stage: "checkpoints",
        by_size: false,
        damaged: true,
        why: "does not match its recorded BLAKE3 hash",
        damage: |r, e| {
            let d = at(r, e);
            let f = first_file(&d, "parquet");
            let mut b = std::fs::read(&f).unwrap();
            let k = b.len() / 2;
            b[k] ^= 0x10;
            std::fs::write(&f, b).unwrap();
            d
        },
    },
    Case {
        name: "one byte of the model's table edited",
        stage: "model",
        by_size: false,
        damaged: true,
        why: "does not match its recorded BLAKE3 hash",
        damage: |r, e| {
            let d = at(r, e);
            let f = first_file(&d, "parquet");
            let mut b = std::fs::read(&f).unwrap();
            b[10] = b[10].wrapping_add(1);
            std::fs::write(&f, b).unwrap();
            d
        },
    },
    Case {
        name: "bytes appended to a report figure",
        stage: "curves",
        by_size: true,
        damaged: true,
        why: "bytes, meta.json records",
        damage: |r, e| {
            let d = at(r, e);
            let f = first_file(&d, "png");
            let mut b = std::fs::read(&f).unwrap();
            b.extend_from_slice(b"tail");
            std::fs::write(&f, b).unwrap();
            d
        },
    },
    Case {
        name: "one byte of the report page edited",
        stage: "curves",
        by_size: false,
        damaged: true,
        why: "index.html does not match",
        damage: |r, e| {
            let d = at(r, e);
            let f = d.join("index.html");
            let mut b = std::fs::read(&f).unwrap();
            b[0] ^= 1;
            std::fs::write(&f, b).unwrap();
            d
        },
    },
    Case {
        name: "a train table deleted",
        stage: "train",
        by_size: true,
        damaged: true,
        why: "curve.parquet is missing",
        damage: |r, e| {
            let d = at(r, e);
            std::fs::remove_file(d.join("curve.parquet")).unwrap();
            d
        },
    },
    Case {
        name: "a report figure deleted",
        stage: "curves",
        by_size: true,
        damaged: true,
        why: "is missing",
        damage: |r, e| {
            let d = at(r, e);
            std::fs::remove_file(first_file(&d, "png")).unwrap();
            d
        },
    },
    Case {
        name: "a table replaced by a folder",
        stage: "model",
        by_size: true,
        damaged: true,
        why: "is not a file",
        damage: |r, e| {
            let d = at(r, e);
            let f = first_file(&d, "parquet");
            std::fs::remove_file(&f).unwrap();
            std::fs::create_dir(&f).unwrap();
            d
        },
    },
    Case {
        name: "meta.json deleted",
        stage: "checkpoints",
        by_size: true,
        damaged: true,
        why: "meta.json is missing",
        damage: |r, e| {
            let d = at(r, e);
            std::fs::remove_file(d.join("meta.json")).unwrap();
            d
        },
    },
    Case {
        name: "meta.json garbage",
        stage: "train",
        by_size: true,
        damaged: true,
        why: "meta.json is not an entry's metadata",
        damage: |r, e| {
            let d = at(r, e);
            std::fs::write(d.join("meta.json"), [0xde, 0xad, 0xbe, 0xef, 0x00, 0x7b]).unwrap();
            d
        },
    },
    Case {
        name: "meta.json truncated",
        stage: "model",
        by_size: true,
        damaged: true,
        why: "meta.json is not an entry's metadata",
        damage: |r, e| {
            let d = at(r, e);
            let f = d.join("meta.json");
            let n = std::fs::metadata(&f).unwrap().len() as usize;
            truncate(&f, n / 2);
            d
        },
    },
    Case {
        name: "meta.json emptied",
        stage: "curves",
        by_size: true,
        damaged: true,
        why: "meta.json is not an entry's metadata",
        damage: |r, e| {
            let d = at(r, e);
            std::fs::write(d.join("meta.json"), b"").unwrap();
            d
        },
    },
    Case {
        name: "meta.json of another key",
        stage: "train",
        by_size: true,
        damaged: true,
        why: "meta.json records key",
        damage: |r, e| {
            let d = at(r, e);
            edit_meta(&d, |m| {
                m["key"] = "0123456789abcdef0123456789abcdef".into();
            });
            d
        },
    },
    Case {
        name: "meta.json of another kind",
        stage: "checkpoints",
        by_size: true,
        damaged: true,
        why: "meta.json records kind train",
        damage: |r, e| {
            let d = at(r, e);
            edit_meta(&d, |m| {
                m["kind"] = "train".into();
            });
            d
        },
    },
    Case {
        name: "meta.json records another size",
        stage: "model",
        by_size: true,
        damaged: true,
        why: "bytes, meta.json records",
        damage: |r, e| {
            let d = at(r, e);
            edit_meta(&d, |m| {
                let b = m["tables"][0]["bytes"].as_u64().unwrap();
                m["tables"][0]["bytes"] = (b + 1).into();
            });
            d
        },
    },
    Case {
        name: "meta.json records another hash",
        stage: "curves",
        by_size: false,
        damaged: true,
        why: "does not match its recorded BLAKE3 hash",
        damage: |r, e| {
            let d = at(r, e);
            edit_meta(&d, |m| {
                m["files"][0]["blake3"] = "00".repeat(32).into();
            });
            d
        },
    },
    Case {
        name: "meta.json replaced by a folder",
        stage: "train",
        by_size: true,
        damaged: true,
        why: "meta.json is unreadable",
        damage: |r, e| {
            let d = at(r, e);
            let f = d.join("meta.json");
            std::fs::remove_file(&f).unwrap();
            std::fs::create_dir(&f).unwrap();
            d
        },
    },
    Case {
        name: "entry folder emptied",
        stage: "checkpoints",
        by_size: true,
        damaged: true,
        why: "meta.json is missing",
        damage: |r, e| {
            let d = at(r, e);
            std::fs::remove_dir_all(&d).unwrap();
            std::fs::create_dir(&d).unwrap();
            d
        },
    },
    Case {
        name: "entry folder replaced by a file",
        stage: "model",
        by_size: true,
        damaged: true,
        why: "a file where the entry's folder should be",
        damage: |r, e| {
            let d = at(r, e);
            std::fs::remove_dir_all(&d).unwrap();
            std::fs::write(&d, b"x").unwrap();
            d
        },
    },
    Case {
        name: "stray file in an entry",
        stage: "train",
        by_size: true,
        damaged: false,
        why: "a file in the entry that its meta.json does not record",
        damage: |r, e| {
            let f = at(r, e).join("notes.txt");
            std::fs::write(&f, b"hi").unwrap();
            f
        },
    },
    Case {
        name: "stray folder in an entry",
        stage: "curves",
        by_size: true,
        damaged: false,
        why: "a folder in the entry",
        damage: |r, e| {
            let f = at(r, e).join("old");
            std::fs::create_dir(&f).unwrap();
            f
        },
    },
    Case {
        name: "stray folder among a kind's entries",
        stage: "train",
        by_size: true,
        damaged: false,
        why: "not an entry",
        damage: |r, e| {
            let f = at(r, e).parent().unwrap().join("backup");
            std::fs::create_dir(&f).unwrap();
            f
        },
    },
    Case {
        name: "stray file among a kind's entries",
        stage: "checkpoints",
        by_size: true,
        damaged: false,
        why: "not an entry",
        damage: |r, e| {
            let f = at(r, e).parent().unwrap().join("README");
            std::fs::write(&f, b"x").unwrap();
            f
        },
    },
    Case {
        name: "stray file at the store's top",
        stage: "train",
        by_size: true,
        damaged: false,
        why: "a file where the store keeps one folder per stage kind",
        damage: |r, _| {
            let f = r.join("data/store/index.txt");
            std::fs::write(&f, b"x").unwrap();
            f
        },
    },
    Case {
        name: "stray folder of no stage kind",
        stage: "train",
        by_size: true,
        damaged: false,
        why: "is not a stage kind of this build",
        damage: |r, _| {
            let f = r.join("data/store/tmp-copy");
            std::fs::create_dir_all(f.join("0123456789abcdef0123456789abcdef")).unwrap();
            f
        },
    },
];

#[test]
fn verify_names_every_corruption_and_plan_never_calls_it_cached() {
    let pristine = tempfile::tempdir().unwrap();
    let file = write_pipeline(pristine.path(), "vtiny", &tiny(TINY_SEEDS, "vtiny", 1280));
    let o = mwm(pristine.path(), &["run", &file, "--quiet"]);
    assert!(o.status.success(), "{}", text(&o));
    let all = entries(pristine.path(), &file);
    assert_eq!(all.len(), 6, "2 train, 2 checkpoints, a model, a report");

    // The intact store: verify passes, plan says everything is cached, nothing changes.
    let before = tree(pristine.path());
    let o = mwm(pristine.path(), &["verify"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains(
            "6 entries checked (every file's BLAKE3): 6 intact, 0 damaged; 0 stray items"
        ),
        "{}",
        text(&o)
    );
    let o = mwm(pristine.path(), &["verify", &file]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("6 intact"), "{}", text(&o));
    let o = mwm(pristine.path(), &["plan", &file, "--verify"]);
    assert!(
        text(&o).contains("6 instances: 6 cached, 0 missing, 0 stale\n"),
        "{}",
        text(&o)
    );
    assert_eq!(
        tree(pristine.path()),
        before,
        "verify and plan change nothing"
    );

    assert!(CASES.len() >= 20);
    let (mut by_verify, mut by_plan, mut by_plan_verify) = (0, 0, 0);
    for (n, case) in CASES.iter().enumerate() {
        let copy = tempfile::tempdir().unwrap();
        copy_tree(pristine.path(), copy.path());
        let e = all.iter().find(|e| e.stage == case.stage).unwrap();
        let named = (case.damage)(copy.path(), e);
        let named = named.display().to_string();
        let before = tree(copy.path());

        // verify over the whole store names it, with the reason.
        let o = mwm(copy.path(), &["verify"]);
        let out = text(&o);
        assert_eq!(o.status.code(), Some(1), "{}: {out}", case.name);
        let line = out
            .lines()
            .find(|l| l.contains(&format!(" {named}: ")))
            .unwrap_or_else(|| panic!("{}: verify does not name {named}: {out}", case.name));
        assert!(line.contains(case.why), "{}: {line}", case.name);
        assert!(
            line.starts_with(if case.damaged { "damaged " } else { "stray   " }),
            "{}: {line}",
            case.name
        );
        by_verify += 1;
        // verify over the pipeline file names damaged entries too (stray items beside entries
        // are the whole-store check's).
        if case.damaged {
            let o = mwm(copy.path(), &["verify", &file]);
            assert_eq!(o.status.code(), Some(1), "{}: {}", case.name, text(&o));
            assert!(text(&o).contains(&named), "{}: {}", case.name, text(&o));
        }

        // plan and status: a damaged entry is never cached; stray items leave the entries cached.
        for verify in [false, true] {
            let flag: &[&str] = if verify { &["--verify"] } else { &[] };
            let plan = text(&mwm(
                copy.path(),
                &[&["plan", file.as_str()][..], flag].concat(),
            ));
            let line = plan
                .lines()
                .find(|l| l.ends_with(&e.id) || l.contains(&format!(" {}  (", e.id)))
                .unwrap_or_else(|| panic!("{}: no plan line for {}: {plan}", case.name, e.id));
            let status = text(&mwm(
                copy.path(),
                &[&["status", file.as_str()][..], flag].concat(),
            ));
            let row = status
                .lines()
                .find(|l| l.starts_with(&format!("{} ", e.stage)))
                .unwrap();
            let damaged_count: usize = row.split_whitespace().last().unwrap().parse().unwrap();
            if case.damaged && (verify || case.by_size) {
                assert!(
                    line.starts_with("damaged  "),
                    "{} (--verify {verify}): {line}",
                    case.name
                );
                assert!(line.contains(case.why), "{}: {line}", case.name);
                assert_eq!(
                    damaged_count, 1,
                    "{} (--verify {verify}): {status}",
                    case.name
                );
                if verify {
                    by_plan_verify += 1;
                } else {
                    by_plan += 1;
                }
            } else if case.damaged {
                // A same-size edit: only the hashes see it.
                assert!(line.starts_with("cached   "), "{}: {line}", case.name);
            } else {
                assert!(line.starts_with("cached   "), "{}: {line}", case.name);
                assert_eq!(damaged_count, 0, "{}: {status}", case.name);
            }
        }
        assert_eq!(
            tree(copy.path()),
            before,
            "{}: verify, plan and status change nothing",
            case.name
        );
        eprintln!("case {n} ({}): named by verify", case.name);
    }
    let damaged = CASES.iter().filter(|c| c.damaged).count();
    let sized = CASES.iter().filter(|c| c.damaged && c.by_size).count();
    println!(
        "{} corruptions: {by_verify} named by verify; of the {damaged} that damage an entry, plan calls {by_plan_verify} damaged with --verify and {by_plan} of the {sized} that change a size without it",
        CASES.len()
    );
    assert_eq!(by_verify, CASES.len());
    assert_eq!(by_plan_verify, damaged);
    assert_eq!(by_plan, sized);
}

#[test]
fn gc_removes_only_entries_and_refuses_an_empty_pipelines_folder() {
    use common::cmd;
    let root = tempfile::tempdir().unwrap();
    let r = root.path();
    let one = "name: gcone
defaults:
  train: {envs: 20, minibatches: 4, total_steps: 640, variant: 4_wall_colors}
stages:
  train: {kind: train, params: {seed: SEED}}
";
    std::fs::write(r.join("one.yaml"), one.replace("SEED", "0")).unwrap();
    let o = mwm(r, &["run", r.join("one.yaml").to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", text(&o));
    let store = r.join("data/store");
    // A user's folders in the store: beside the entries, and of no stage kind.
    std::fs::create_dir_all(store.join("train/backup")).unwrap();
    std::fs::write(store.join("train/backup/notes.txt"), b"mine").unwrap();
    std::fs::create_dir_all(store.join("mine")).unwrap();
    std::fs::write(store.join("mine/keep.txt"), b"mine too").unwrap();
    let gc = |args: &[&str]| {
        let o = cmd(r, &[&["gc"], args].concat())
            .current_dir(r)
            .output()
            .unwrap();
        (o.status.code(), text(&o))
    };

    // No pipelines/ at all, and an empty one: refused, nothing removed.
    let before = tree(&store);
    let (code, out) = gc(&[]);
    assert_eq!(code, Some(2), "{out}");
    std::fs::create_dir(r.join("pipelines")).unwrap();
    let (code, out) = gc(&[]);
    assert_eq!(code, Some(2), "{out}");
    assert!(
        out.contains("pipelines/ holds no pipeline file") && out.contains("nothing was removed"),
        "{out}"
    );
    let (code, out) = gc(&["--dry-run"]);
    assert_eq!(code, Some(2), "{out}");
    assert_eq!(tree(&store), before, "a refused gc removes nothing");

    // A pipeline that references another agent: the entry goes, the user's folders stay.
    std::fs::write(r.join("pipelines/two.yaml"), one.replace("SEED", "1")).unwrap();
    let (code, out) = gc(&["--dry-run"]);
    assert_eq!(code, Some(0), "{out}");
    assert!(!out.contains("backup") && !out.contains("mine"), "{out}");
    assert!(out.contains("would remove 1 unreferenced entries"), "{out}");
    let (code, out) = gc(&[]);
    assert_eq!(code, Some(0), "{out}");
    assert!(
        out.contains("removed 1 unreferenced entries; 1 referenced by 1 pipeline files; left 2 items that are not entries"),
        "{out}"
    );
    assert_eq!(
        std::fs::read(store.join("train/backup/notes.txt")).unwrap(),
        b"mine"
    );
    assert_eq!(
        std::fs::read(store.join("mine/keep.txt")).unwrap(),
        b"mine too"
    );
}
