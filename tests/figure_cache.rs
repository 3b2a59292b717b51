//! The report's figure cache (src/report/figure.rs, `FigureCache`): a store of its own under
//! `data/store/report/.cache/figures/<figure id>/<key>/`, read with every hash verified. A cached
//! figure is reused; a damaged one is moved aside and drawn again, so that the report entry is
//! byte for byte the one an undamaged cache gives; a killed or failed draw leaves nothing the
//! next run does not remove; two reports drawing the same figures at once draw each once.

mod common;
use common::{cmd, copy_tree, mwm, text, tiny, write_pipeline, TINY_AUX};
use mwm_pipe::report::figure::{no_tables, Drawing, Figure, FigureCache, Origin, Sources, Style};
use mwm_pipe::report::FigureError;
use mwm_pipe::schemas::kind;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Output, Stdio};
use std::time::{Duration, Instant};

/// The figures the tiny study's report draws ([`TINY_AUX`]); it skips the others for want of data.
const DRAWN: [&str; 4] = ["fig01", "fig02", "fig04", "fig08"];

/// A store with the tiny study run once; returns the pipeline file.
fn study(root: &Path) -> String {
    let file = write_pipeline(root, "figcache", &tiny(TINY_AUX, "figcache", 1280));
    let o = mwm(root, &["run", &file, "--quiet", "-j", "2"]);
    assert!(o.status.success(), "{}", text(&o));
    file
}

/// Recomputes the report (its upstream is cached), drawing what the figure cache lacks.
fn rereport(root: &Path, file: &str) -> Output {
    let o = mwm(root, &["run", file, "--force", "curves"]);
    assert!(o.status.success(), "{}", text(&o));
    o
}

/// The report's note (`curves: redrew …; N unchanged; …`).
fn redraw_note(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr)
        .lines()
        .find(|l| l.starts_with("curves: redrew"))
        .unwrap_or_default()
        .to_string()
}

fn figures(root: &Path) -> PathBuf {
    root.join("data/store/report/.cache/figures")
}

/// The one entry folder of figure `id` in the cache.
fn entry(root: &Path, id: &str) -> PathBuf {
    let mut v: Vec<PathBuf> = std::fs::read_dir(figures(root).join(id))
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| !p.file_name().unwrap().to_string_lossy().starts_with('.'))
        .collect();
    assert_eq!(v.len(), 1, "{id}: {v:?}");
    v.remove(0)
}

/// Every file of the report's store entry with its bytes, `index.html` without the time it was
/// written and with `ROOT` for the folder the study is in (its provenance names the pipeline
/// file): what the report publishes, to compare byte for byte.
fn report_entry(root: &Path) -> BTreeMap<String, Vec<u8>> {
    let store = root.join("data/store/report");
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(&store)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| !p.file_name().unwrap().to_string_lossy().starts_with('.'))
        .collect();
    assert_eq!(dirs.len(), 1, "{dirs:?}");
    let dir = dirs.remove(0);
    let mut out = BTreeMap::new();
    for e in std::fs::read_dir(&dir).unwrap().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let mut bytes = std::fs::read(e.path()).unwrap();
        if name == "meta.json" {
            continue;
        }
        if name == "index.html" {
            let page = String::from_utf8(bytes).unwrap();
            let at = page.find("; written ").unwrap();
            let end = at + page[at..].find("Z. ").unwrap();
            bytes = format!("{}{}", &page[..at], &page[end..])
                .replace(root.to_str().unwrap(), "ROOT")
                .into_bytes();
        }
        out.insert(name, bytes);
    }
    assert!(out.contains_key("fig04.png") && out.contains_key("figures.parquet"));
    out
}

/// The names of the files in which two report entries differ (none: byte for byte the same).
fn differ(a: &BTreeMap<String, Vec<u8>>, b: &BTreeMap<String, Vec<u8>>) -> Vec<String> {
    a.keys()
        .chain(b.keys())
        .filter(|n| a.get(*n) != b.get(*n))
        .cloned()
        .collect()
}

/// Everything under `dir` whose name says it is a temporary or a lock owner.
fn temporaries(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with(".tmp-") || name.ends_with(".tmp") || name.contains(".owner") {
                out.push(e.path());
            }
            if e.path().is_dir() {
                todo.push(e.path());
            }
        }
    }
    out.sort();
    out
}

#[test]
fn a_cached_figure_is_reused_and_a_cache_of_the_old_layout_is_ignored() {
    let dir = tempfile::tempdir().unwrap();
    let file = study(dir.path());
    let reference = report_entry(dir.path());
    let metas: Vec<Vec<u8>> = DRAWN
        .iter()
        .map(|id| std::fs::read(entry(dir.path(), id).join("meta.json")).unwrap())
        .collect();
    let meta: serde_json::Value = serde_json::from_slice(&metas[2]).unwrap();
    assert_eq!(meta["kind"], "fig04");
    assert_eq!(meta["instance"], "curves");
    assert_eq!(meta["pipeline"], "figcache");
    assert_eq!(meta["inputs"].as_array().unwrap().len(), 4, "{meta}");
    assert!(meta["files"]
        .as_array()
        .unwrap()
        .iter()
        .any(|f| f["name"] == "fig04.png"));

    // A figure cache as versions before this one left it: a folder per key with a `done` marker.
    let old = figures(dir.path()).join("0123456789abcdef0123456789abcdef");
    std::fs::create_dir_all(old.join("files")).unwrap();
    std::fs::write(old.join("done"), b"").unwrap();
    std::fs::write(old.join("files/fig04.png"), b"not a png").unwrap();

    let o = rereport(dir.path(), &file);
    assert!(
        redraw_note(&o).starts_with("curves: redrew nothing; 4 unchanged; 9 skipped"),
        "{}",
        text(&o)
    );
    for (id, before) in DRAWN.iter().zip(&metas) {
        let now = std::fs::read(entry(dir.path(), id).join("meta.json")).unwrap();
        assert_eq!(&now, before, "{id} was drawn again");
    }
    assert_eq!(
        differ(&report_entry(dir.path()), &reference),
        Vec::<String>::new()
    );
    // The old folder is neither read nor damage of the store.
    assert!(old.join("done").is_file());
    let v = mwm(dir.path(), &["verify"]);
    assert!(v.status.success(), "{}", text(&v));
    let v = mwm(dir.path(), &["gc", &file, "--dry-run"]);
    assert!(
        text(&v).contains("would remove 0 unreferenced entries"),
        "{}",
        text(&v)
    );
}

/// What a damage does to fig04's cached entry.
type Damage = fn(&Path);

fn truncate_png(e: &Path) {
    let f = e.join("fig04.png");
    let b = std::fs::read(&f).unwrap();
    std::fs::write(&f, &b[..b.len() / 2]).unwrap();
}

fn edit_png_byte(e: &Path) {
    let f = e.join("fig04.png");
    let mut b = std::fs::read(&f).unwrap();
    let at = b.len() / 2;
    b[at] ^= 0x20;
    std::fs::write(&f, b).unwrap();
}

fn delete_svg(e: &Path) {
    std::fs::remove_file(e.join("fig04.svg")).unwrap();
}

fn garbage_meta(e: &Path) {
    std::fs::write(e.join("meta.json"), b"{\"key\": 12, garbage").unwrap();
}

#[test]
fn a_damaged_cached_figure_is_moved_aside_and_drawn_again_to_the_same_report() {
    let pristine = tempfile::tempdir().unwrap();
    let file = study(pristine.path());
    let reference = report_entry(pristine.path());
    let cases: [(&str, Damage, &str); 4] = [
        ("truncated PNG", truncate_png, "fig04.png has"),
        (
            "an edited byte in the PNG",
            edit_png_byte,
            "fig04.png does not match its recorded BLAKE3 hash",
        ),
        ("a deleted SVG", delete_svg, "fig04.svg is missing"),
        (
            "a garbage meta.json",
            garbage_meta,
            "meta.json is not an entry's metadata",
        ),
    ];
    for (name, damage, why) in cases {
        let copy = tempfile::tempdir().unwrap();
        copy_tree(pristine.path(), copy.path());
        let file = file.replace(
            pristine.path().to_str().unwrap(),
            copy.path().to_str().unwrap(),
        );
        let fig04 = entry(copy.path(), "fig04");
        damage(&fig04);
        let damaged: Vec<(PathBuf, Vec<u8>)> = std::fs::read_dir(&fig04)
            .unwrap()
            .flatten()
            .map(|e| (e.file_name().into(), std::fs::read(e.path()).unwrap()))
            .collect();

        let o = rereport(copy.path(), &file);
        let out = text(&o);
        assert!(
            redraw_note(&o).starts_with("curves: redrew fig04; 3 unchanged;"),
            "{name}: {out}"
        );
        let warning = out
            .lines()
            .find(|l| l.starts_with("warning: curves: the cached drawing of fig04"))
            .unwrap_or_else(|| panic!("{name}: no warning: {out}"));
        assert!(warning.contains(why), "{name}: {warning}");
        assert_eq!(
            differ(&report_entry(copy.path()), &reference),
            Vec::<String>::new(),
            "{name}"
        );

        // The damaged entry is in the figure cache's trash as it was; its place holds an intact one.
        let trash: Vec<PathBuf> = std::fs::read_dir(figures(copy.path()).join(".trash"))
            .unwrap()
            .flatten()
            .map(|e| e.path())
            .collect();
        assert_eq!(trash.len(), 1, "{name}: {trash:?}");
        assert!(
            warning.contains(&trash[0].display().to_string()),
            "{warning}"
        );
        let mut kept: Vec<(PathBuf, Vec<u8>)> = std::fs::read_dir(&trash[0])
            .unwrap()
            .flatten()
            .map(|e| (e.file_name().into(), std::fs::read(e.path()).unwrap()))
            .collect();
        kept.sort();
        let mut damaged = damaged;
        damaged.sort();
        assert_eq!(kept, damaged, "{name}");
        let key = fig04.file_name().unwrap().to_str().unwrap();
        mwm_pipe::pipeline::store::Store::new(figures(copy.path()))
            .verify("fig04", key)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let v = mwm(copy.path(), &["verify"]);
        assert!(v.status.success(), "{name}: {}", text(&v));
    }
}

#[test]
fn a_killed_draw_leaves_nothing_the_next_run_does_not_remove() {
    let dir = tempfile::tempdir().unwrap();
    let file = study(dir.path());
    let reference = report_entry(dir.path());
    // Kill the report the moment a figure is being drawn (its lock owner or scratch folder is
    // there); a kill that lands just after the figure was stored leaves nothing, and is tried
    // again.
    let mut left = Vec::new();
    for _ in 0..30 {
        std::fs::remove_dir_all(figures(dir.path())).unwrap();
        let mut child = cmd(dir.path(), &["run", &file, "--quiet", "--force", "curves"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let started = Instant::now();
        while child.try_wait().unwrap().is_none() {
            if !temporaries(&figures(dir.path())).is_empty() {
                child.kill().unwrap();
                break;
            }
            assert!(started.elapsed().as_secs() < 60, "the report never ended");
            std::thread::sleep(Duration::from_millis(1));
        }
        child.wait().unwrap();
        left = temporaries(&figures(dir.path()));
        if !left.is_empty() {
            break;
        }
    }
    assert!(!left.is_empty(), "no kill landed while a figure was drawn");
    let o = rereport(dir.path(), &file);
    assert!(text(&o).contains("removed "), "{}", text(&o));
    for t in &left {
        assert!(!t.exists(), "{} is left", t.display());
    }
    assert_eq!(temporaries(&figures(dir.path())), Vec::<PathBuf>::new());
    assert_eq!(
        differ(&report_entry(dir.path()), &reference),
        Vec::<String>::new()
    );
}

#[test]
fn two_reports_drawing_the_same_figures_at_once_draw_each_once() {
    let dir = tempfile::tempdir().unwrap();
    let file = study(dir.path());
    std::fs::remove_dir_all(figures(dir.path())).unwrap();
    // Two titles: two report entries, whose figures have the same keys.
    let children: Vec<_> = ["A", "B"]
        .iter()
        .map(|t| {
            cmd(
                dir.path(),
                &["report", &file, "--set", &format!("curves.title={t}")],
            )
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
        })
        .collect();
    let mut redrawn = 0;
    for c in children {
        let o = c.wait_with_output().unwrap();
        assert!(o.status.success(), "{}", text(&o));
        let note = redraw_note(&o);
        let drew = note
            .strip_prefix("curves: redrew ")
            .and_then(|n| n.split(';').next())
            .unwrap_or_else(|| panic!("{}", text(&o)));
        if drew != "nothing" {
            redrawn += drew.split(", ").count();
        }
    }
    assert_eq!(redrawn, DRAWN.len(), "each figure drawn once");
    assert!(!figures(dir.path()).join(".trash").exists());
    assert_eq!(temporaries(&figures(dir.path())), Vec::<PathBuf>::new());
}

/// A figure that writes a file and then fails, as a full disk or a bug in a figure would.
const FAILS: Figure = Figure {
    id: "fig98",
    title: "Fig. 98: fails half-way",
    version: 1,
    reads: &[kind::TRAIN],
    size: (10, 10),
    summary: no_tables,
    drawing: fails,
};

fn fails(fig: &Figure, _: &Sources, _: &Style, out: &Path) -> Result<Drawing, FigureError> {
    let path = out.join(format!("{}.png", fig.id));
    std::fs::write(&path, b"half").unwrap();
    Err(FigureError::Draw {
        path: path.display().to_string(),
        message: "No space left on device".into(),
    })
}

/// A figure that writes a file of another figure's name.
const MISNAMES: Figure = Figure {
    id: "fig97",
    title: "Fig. 97: writes caption.html",
    version: 1,
    reads: &[kind::TRAIN],
    size: (10, 10),
    summary: no_tables,
    drawing: misnames,
};

fn misnames(_: &Figure, _: &Sources, _: &Style, out: &Path) -> Result<Drawing, FigureError> {
    std::fs::write(out.join("caption.html"), b"<p>mine</p>").unwrap();
    Ok(Drawing::Drawn {
        caption: String::new(),
        tables: vec![],
    })
}

#[test]
fn a_failed_draw_stores_nothing_and_leaves_no_temporary() {
    let dir = tempfile::tempdir().unwrap();
    let cache = FigureCache::new(dir.path());
    let shared = serde_json::json!({});
    let origin = Origin {
        pipeline: "p",
        instance: "report",
        shared: &shared,
        inputs: &[],
    };
    let key = "0123456789abcdef0123456789abcdef";
    for (fig, why) in [
        (&FAILS, "No space left on device"),
        (&MISNAMES, "figure files must start with `fig97`"),
    ] {
        let src = Sources::standalone(&[], fig, "aux", 0);
        let e = match cache.get(fig, &src, &Style::default(), key, &origin) {
            Ok((_, how)) => panic!("{}: {how:?}", fig.id),
            Err(e) => e,
        };
        assert!(e.to_string().contains(why), "{}: {e}", fig.id);
        assert!(!cache.entry(fig, key).exists(), "{}", fig.id);
        // Only the key's lock file (a flock, kept as the store's are) is left.
        let names: Vec<String> = std::fs::read_dir(dir.path().join("figures").join(fig.id))
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, vec![format!(".{key}.lock")], "{}", fig.id);
    }
    assert!(matches!(
        cache.load(&FAILS, key),
        Err(mwm_pipe::pipeline::store::StoreError::Corrupt { .. })
    ));
}
