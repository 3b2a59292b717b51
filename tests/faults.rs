//! Faults a long study meets (issue 21; docs/reliability.md): SIGKILL at random moments, SIGINT
//! and SIGTERM (also with SIGINT inherited ignored, as a script's background job has it), a full
//! disk, a read-only store, four concurrent runs, another user, a garbage `state.json`. Each test
//! compares with an uninterrupted run's table hashes or the store's own verification. Tests that
//! need root (mounts, another user) print a SKIPPED line to stderr and return when not root.

mod common;
use common::{cmd, mwm, text, tiny, write_pipeline, EXE, TINY_SEEDS};
use std::collections::BTreeMap;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// One training run long enough (several seconds) to be interrupted while it computes.
const LONG: &str = "name: long\nstages:\n  train:\n    kind: train\n    params: {total_steps: 4e5, variant: 4_wall_colors, seed: 3}\n";

/// The tiny study [`TINY_SEEDS`] named `name` (also its file's name) in `dir`.
fn tiny_file(dir: &Path, name: &str) -> String {
    write_pipeline(dir, name, &tiny(TINY_SEEDS, name, 1280))
}

/// The `N ran, M cached, K failed …` line.
fn summary(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .find(|l| l.contains(" ran, "))
        .unwrap_or_default()
        .to_string()
}

fn count(summary: &str, what: &str) -> usize {
    summary
        .split(", ")
        .find_map(|part| {
            let mut w = part.split(' ');
            let n = w.next()?.parse().ok()?;
            (w.next()? == what).then_some(n)
        })
        .unwrap_or_else(|| panic!("no `{what}` count in {summary:?}"))
}

fn is_root() -> bool {
    // SAFETY: geteuid has no preconditions.
    unsafe { libc::geteuid() == 0 }
}

fn skipped(test: &str, why: &str) {
    eprintln!("SKIPPED {test}: {why}");
}

/// Every stored table's BLAKE3 by (kind, key), from the entries' meta.json.
fn table_hashes(data: &Path) -> BTreeMap<(String, String), Vec<(String, String)>> {
    let mut out = BTreeMap::new();
    for kind in std::fs::read_dir(data.join("store")).unwrap().flatten() {
        for entry in std::fs::read_dir(kind.path()).unwrap().flatten() {
            let Ok(t) = std::fs::read_to_string(entry.path().join("meta.json")) else {
                continue;
            };
            let meta: mwm_pipe::pipeline::store::Meta = serde_json::from_str(&t).unwrap();
            out.insert(
                (meta.kind.clone(), meta.key.clone()),
                meta.tables
                    .into_iter()
                    .map(|t| (t.name, t.blake3))
                    .collect(),
            );
        }
    }
    out
}

/// Everything under `dir` whose name says it is a temporary, a lock owner or a run marker.
fn leftovers(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with(".tmp-")
                || name.ends_with(".tmp")
                || name.contains(".owner")
                || name.starts_with(".running-")
            {
                out.push(e.path());
            }
            if e.path().is_dir() {
                todo.push(e.path());
            }
        }
    }
    out
}

fn assert_verifies(root: &Path) {
    let v = mwm(root, &["verify"]);
    assert!(v.status.success(), "verify: {}", text(&v));
}

#[test]
fn sigkill_at_many_moments_then_a_finish_stores_what_an_uninterrupted_run_stores() {
    let clean = tempfile::tempdir().unwrap();
    let file = tiny_file(clean.path(), "kills");
    let o = mwm(clean.path(), &["run", &file, "--quiet"]);
    assert!(o.status.success(), "{}", text(&o));
    let reference = table_hashes(&clean.path().join("data"));
    assert_eq!(reference.len(), 6);

    let dir = tempfile::tempdir().unwrap();
    let file = tiny_file(dir.path(), "kills");
    // Kill moments spread over a run's life (start-up, training, commits, the report, the
    // bookkeeping), the same on every machine. A run that finishes before its kill starts the
    // store over, so that eight kills land however fast the machine is.
    let moments = [30u64, 60, 100, 150, 220, 300, 400, 520, 680];
    let mut killed = 0;
    for attempt in 0..60 {
        if killed == 8 {
            break;
        }
        let mut child = cmd(dir.path(), &["run", &file, "--quiet", "-j", "2"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(moments[attempt % moments.len()]));
        if child.try_wait().unwrap().is_none() {
            child.kill().unwrap();
            child.wait().unwrap();
            killed += 1;
            // After every kill the store holds only whole entries.
            let v = mwm(dir.path(), &["verify"]);
            assert!(v.status.success(), "after kill {killed}: {}", text(&v));
        } else {
            assert!(child.wait().unwrap().success());
            std::fs::remove_dir_all(dir.path().join("data")).unwrap();
        }
    }
    assert_eq!(killed, 8, "the runs kept finishing before their kill");
    let o = mwm(dir.path(), &["run", &file, "--quiet"]);
    assert!(o.status.success(), "{}", text(&o));
    assert_verifies(dir.path());
    assert_eq!(leftovers(dir.path()), Vec::<PathBuf>::new());
    assert_eq!(table_hashes(&dir.path().join("data")), reference);
}

/// Starts the long training with SIGINT ignored (as a script's background job inherits it), waits
/// until it computes, sends `signal` and returns (exit status, stderr, seconds to stop).
fn interrupt_long(dir: &Path, signal: libc::c_int) -> (std::process::ExitStatus, String, f64) {
    let file = write_pipeline(dir, "long", LONG);
    let mut c = cmd(dir, &["run", &file, "--quiet", "--snapshot-every", "0"]);
    c.stdout(Stdio::null()).stderr(Stdio::piped());
    // SAFETY: signal(2) in the forked child before exec; no allocation, no locks.
    unsafe {
        c.pre_exec(|| {
            libc::signal(libc::SIGINT, libc::SIG_IGN);
            Ok(())
        });
    }
    let mut child = c.spawn().unwrap();
    let store = dir.join("data/store/train");
    let started = Instant::now();
    // Computing, with resumable work saved: the moment a user would press Ctrl-C.
    while !std::fs::read_dir(&store)
        .into_iter()
        .flatten()
        .flatten()
        .any(|e| {
            e.file_name().to_string_lossy().starts_with(".work-")
                && e.path().join("snapshot.bin").is_file()
        })
    {
        assert!(
            started.elapsed().as_secs() < 60,
            "the run never started computing"
        );
        assert!(child.try_wait().unwrap().is_none(), "it finished first");
        std::thread::sleep(Duration::from_millis(20));
    }
    let pid = libc::pid_t::try_from(child.id()).unwrap();
    let sent = Instant::now();
    // SAFETY: kill(2) of our own child.
    assert_eq!(unsafe { libc::kill(pid, signal) }, 0);
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(
            sent.elapsed().as_secs() < 10,
            "no stop 10 s after the signal"
        );
        std::thread::sleep(Duration::from_millis(5));
    };
    let stopped = sent.elapsed().as_secs_f64();
    let mut err = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
    (status, err, stopped)
}

#[test]
fn sigint_and_sigterm_stop_within_two_seconds_and_the_rerun_resumes() {
    let clean = tempfile::tempdir().unwrap();
    let file = write_pipeline(clean.path(), "long", LONG);
    let o = mwm(clean.path(), &["run", &file, "--quiet"]);
    assert!(o.status.success(), "{}", text(&o));
    let reference = table_hashes(&clean.path().join("data"));

    for (signal, name, code) in [
        (libc::SIGINT, "SIGINT", 130),
        (libc::SIGTERM, "SIGTERM", 143),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let (status, err, seconds) = interrupt_long(dir.path(), signal);
        assert_eq!(status.code(), Some(code), "{name}: {err}");
        assert!(seconds < 2.0, "{name}: stopped after {seconds} s");
        assert!(err.contains(&format!("stopped by {name}")), "{err}");
        // Nothing half-written: no entry, no temporary, no lock owner; the work folder stays.
        let store = dir.path().join("data/store/train");
        let names: Vec<String> = std::fs::read_dir(&store)
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        assert!(
            names
                .iter()
                .all(|n| n.starts_with(".work-") || n.ends_with(".lock")),
            "{name}: {names:?}"
        );
        let left: Vec<PathBuf> = leftovers(dir.path())
            .into_iter()
            .filter(|p| !p.to_string_lossy().contains(".running-"))
            .collect();
        assert_eq!(left, Vec::<PathBuf>::new(), "{name}");
        let file = dir.path().join("long.yaml");
        let o = mwm(dir.path(), &["run", file.to_str().unwrap(), "--quiet"]);
        assert!(o.status.success(), "{}", text(&o));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains("resuming: an earlier run of long was interrupted; 0 of 1 instances already stored, 1 continue from the work they saved"),
            "{err}"
        );
        assert_eq!(table_hashes(&dir.path().join("data")), reference, "{name}");
        assert_eq!(leftovers(dir.path()), Vec::<PathBuf>::new(), "{name}");
    }
}

/// A `mount` as root; false (with the reason on stderr) where it is not allowed here.
fn mount(args: &[&str]) -> bool {
    let o = Command::new("mount").args(args).output();
    match o {
        Ok(o) if o.status.success() => true,
        Ok(o) => {
            eprintln!("mount {args:?}: {}", String::from_utf8_lossy(&o.stderr));
            false
        }
        Err(e) => {
            eprintln!("mount {args:?}: {e}");
            false
        }
    }
}

fn umount(dir: &Path) {
    let _ = Command::new("umount").arg(dir).status();
}

#[test]
fn a_full_disk_fails_the_instances_that_do_not_fit_and_leaves_no_temporaries() {
    let test = "a_full_disk_fails_the_instances_that_do_not_fit_and_leaves_no_temporaries";
    if !is_root() {
        return skipped(test, "needs root to mount a small tmpfs");
    }
    let outer = tempfile::tempdir().unwrap();
    let file = tiny_file(outer.path(), "full");
    let disk = outer.path().join("disk");
    std::fs::create_dir_all(&disk).unwrap();
    // 1 MiB: training and checkpoints fit (≈ 0.3 MB), the report's figures (≈ 2.7 MB) do not.
    if !mount(&[
        "-t",
        "tmpfs",
        "-o",
        "size=1m",
        "tmpfs",
        disk.to_str().unwrap(),
    ]) {
        return skipped(test, "mount -t tmpfs is not allowed here");
    }
    let o = mwm(&disk, &["run", &file, "--quiet"]);
    let out = text(&o);
    // Not 2 (invalid input): the run ran, and says what it did.
    assert_eq!(o.status.code(), Some(1), "{out}");
    let s = summary(&o);
    assert!(count(&s, "failed") >= 1 && count(&s, "ran") >= 2, "{out}");
    assert!(out.contains("No space left on device"), "{out}");
    assert!(out.contains("failed: curves:"), "{out}");
    for line in out.lines().filter(|l| l.contains("No space left")) {
        let path = line
            .split_whitespace()
            .find(|w| w.contains(disk.to_str().unwrap()))
            .unwrap_or_else(|| panic!("no path in {line:?}"));
        let path = path.trim_end_matches(':');
        assert_eq!(line.matches(path).count(), 1, "the path once: {line}");
    }
    assert_eq!(leftovers(&disk), Vec::<PathBuf>::new());
    assert_verifies(&disk);
    // With room again the same command completes what failed.
    assert!(mount(&["-o", "remount,size=64m", disk.to_str().unwrap()]));
    let again = mwm(&disk, &["run", &file, "--quiet"]);
    let again_text = text(&again);
    umount(&disk);
    assert!(again.status.success(), "{again_text}");
    assert_eq!(count(&summary(&again), "failed"), 0, "{again_text}");
}

#[test]
fn temporaries_of_dead_processes_are_swept_by_run_and_gc_and_live_ones_kept() {
    let dir = tempfile::tempdir().unwrap();
    let file = tiny_file(dir.path(), "sweep");
    let o = mwm(dir.path(), &["run", &file, "--quiet"]);
    assert!(o.status.success(), "{}", text(&o));
    let host = mwm_pipe::fsutil::hostname();
    let dead = 2_147_483_600u32; // no such pid on this host
    let live = std::process::id();
    let key = "0123456789abcdef0123456789abcdef";
    let train = dir.path().join("data/store/train");
    let runs = dir.path().join("data/runs/sweep");
    let plant = |path: PathBuf, folder: bool| {
        if folder {
            std::fs::create_dir_all(&path).unwrap();
            std::fs::write(path.join("table.parquet"), b"half").unwrap();
        } else {
            std::fs::write(&path, b"half").unwrap();
        }
        path
    };
    let gone = vec![
        plant(train.join(format!(".tmp-{key}-{host}-{dead}")), true),
        plant(train.join(format!(".tmp-{key}-{dead}")), true),
        plant(train.join(format!(".{key}.owner.{host}.{dead}.0")), false),
        plant(
            runs.join(format!(".train.parquet.{host}.{dead}.3.tmp")),
            false,
        ),
    ];
    std::fs::write(
        train.join(format!(".{key}.owner")),
        format!("{host} {dead} 0 0\n"),
    )
    .unwrap();
    let kept = vec![
        plant(train.join(format!(".tmp-{key}-{host}-{live}")), true),
        plant(train.join(format!(".tmp-{key}-other-host-{dead}")), true),
        plant(
            runs.join(format!(".train.parquet.{host}.{live}.3.tmp")),
            false,
        ),
    ];
    let o = mwm(dir.path(), &["run", &file, "--quiet"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("removed 5 temporaries"), "{}", text(&o));
    for p in &gone {
        assert!(!p.exists(), "{} is left", p.display());
    }
    assert!(!train.join(format!(".{key}.owner")).exists());
    for p in &kept {
        assert!(p.exists(), "{} was removed", p.display());
    }
    // gc removes them too (a store no run touches any more).
    plant(train.join(format!(".tmp-{key}-{host}-{dead}")), true);
    let o = mwm(dir.path(), &["gc", &file]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains(&format!(
            ".tmp-{key}-{host}-{dead} (a temporary of a process"
        )),
        "{}",
        text(&o)
    );
    assert!(!train.join(format!(".tmp-{key}-{host}-{dead}")).exists());
    assert!(kept[0].exists());
}

#[test]
fn a_complete_store_on_a_read_only_folder_runs_to_all_cached() {
    let test = "a_complete_store_on_a_read_only_folder_runs_to_all_cached";
    let outer = tempfile::tempdir().unwrap();
    let file = tiny_file(outer.path(), "ro");
    let rw = outer.path().join("rw");
    let o = mwm(&rw, &["run", &file, "--quiet"]);
    assert!(o.status.success(), "{}", text(&o));
    let before = table_hashes(&rw.join("data"));
    let ro = outer.path().join("ro");
    std::fs::create_dir_all(&ro).unwrap();
    let mounted = is_root()
        && mount(&["--bind", rw.to_str().unwrap(), ro.to_str().unwrap()])
        && mount(&["-o", "remount,bind,ro", ro.to_str().unwrap()]);
    if !mounted {
        if is_root() {
            umount(&ro);
            return skipped(test, "a read-only bind mount is not allowed here");
        }
        // Without root, permissions make the folder read-only.
        for p in [&rw, &rw.join("data"), &rw.join("reports")] {
            let _ = Command::new("chmod").args(["-R", "a-w"]).arg(p).status();
        }
    }
    let root = if mounted { &ro } else { &rw };
    // It is read-only indeed.
    assert!(std::fs::write(root.join("data/probe"), b"x").is_err());
    let o = mwm(root, &["run", &file, "--quiet"]);
    let plan = mwm(root, &["plan", &file]);
    // Instances that must be computed fail, and their logs cannot be written either: the
    // failure says so instead of pointing at a log that does not exist (issue 29).
    let more = write_pipeline(
        outer.path(),
        "ro-more",
        "name: ro-more\nstages:\n  train: {kind: train, params: {total_steps: 640, envs: 20, minibatches: 4, seed: 7}}\n",
    );
    let fresh = mwm(root, &["run", &more, "--quiet"]);
    if mounted {
        umount(&ro);
    } else {
        let _ = Command::new("chmod").args(["-R", "u+w"]).arg(&rw).status();
    }
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        summary(&o).starts_with("0 ran, 6 cached, 0 failed"),
        "{}",
        text(&o)
    );
    assert!(!text(&o).contains("error"), "{}", text(&o));
    assert!(plan.status.success(), "{}", text(&plan));
    assert!(
        text(&plan).contains("6 instances: 6 cached"),
        "{}",
        text(&plan)
    );
    assert_eq!(table_hashes(&rw.join("data")), before);
    assert_eq!(fresh.status.code(), Some(1), "{}", text(&fresh));
    let out = text(&fresh);
    let logs: Vec<&str> = out
        .lines()
        .map(str::trim_start)
        .filter(|l| l.starts_with("log: "))
        .collect();
    assert!(!logs.is_empty(), "{out}");
    assert!(
        logs.iter().all(|l| l.starts_with("log: not written (")),
        "{logs:?}"
    );
}

#[test]
fn four_concurrent_runs_of_overlapping_pipelines_compute_each_instance_once() {
    let dir = tempfile::tempdir().unwrap();
    // Four pipelines over one store: the same six instances (keys do not depend on the
    // pipeline's name), started at once.
    let files: Vec<String> = ["c1", "c2", "c3", "c4"]
        .iter()
        .map(|n| tiny_file(dir.path(), n))
        .collect();
    let children: Vec<_> = files
        .iter()
        .map(|f| {
            cmd(dir.path(), &["run", f, "--quiet", "-j", "2"])
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();
    let outs: Vec<Output> = children
        .into_iter()
        .map(|c| c.wait_with_output().unwrap())
        .collect();
    for o in &outs {
        assert!(o.status.success(), "{}", text(o));
        assert_eq!(count(&summary(o), "failed"), 0, "{}", text(o));
    }
    let ran: usize = outs.iter().map(|o| count(&summary(o), "ran")).sum();
    let cached: usize = outs.iter().map(|o| count(&summary(o), "cached")).sum();
    let stored = table_hashes(&dir.path().join("data"));
    assert_eq!(stored.len(), 6);
    assert_eq!(ran, 6, "each instance computed once");
    assert_eq!(cached, 3 * 6);
    // Nothing computed twice was moved aside.
    assert!(!dir.path().join("data/store/.trash").exists());
    let alone = tempfile::tempdir().unwrap();
    let o = mwm(alone.path(), &["run", &files[0], "--quiet"]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(table_hashes(&alone.path().join("data")), stored);
}

#[test]
fn a_run_as_another_user_stores_the_same_tables() {
    let test = "a_run_as_another_user_stores_the_same_tables";
    if !is_root() {
        return skipped(test, "needs root to run as another user");
    }
    let mine = tempfile::tempdir().unwrap();
    let file = tiny_file(mine.path(), "user");
    let o = mwm(mine.path(), &["run", &file, "--quiet"]);
    assert!(o.status.success(), "{}", text(&o));
    let theirs = tempfile::tempdir().unwrap();
    let root = theirs.path().join("nobody");
    std::fs::create_dir_all(&root).unwrap();
    let chown = Command::new("chown")
        .args(["nobody"])
        .arg(&root)
        .status()
        .unwrap();
    assert!(chown.success());
    // The pipeline file and a copy of the binary, readable by all, in the other user's folder, so
    // neither depends on who may enter the build's target folder.
    let file = tiny_file(&root, "user");
    let exe = root.join("mwm-pipe");
    std::fs::copy(EXE, &exe).unwrap();
    let as_nobody = || {
        let mut c = Command::new("setpriv");
        c.args(["--reuid=nobody", "--regid=nogroup", "--clear-groups", "--"])
            .arg(&exe)
            .env("HOME", &root);
        c
    };
    let probe = match as_nobody().arg("--version").output() {
        Ok(o) => o,
        Err(e) => return skipped(test, &format!("setpriv: {e}")),
    };
    if !probe.status.success() && cfg!(feature = "tch") {
        // A tch binary loads libtorch through its RUNPATH, which may lie in a folder only its
        // builder can read (CI keeps it under /root). The default build, which links no
        // libtorch, runs this test too (scripts/test.sh).
        return skipped(
            test,
            &format!(
                "the tch binary does not start as nobody: {}",
                text(&probe).trim()
            ),
        );
    }
    assert!(probe.status.success(), "{}", text(&probe));
    let mut c = as_nobody();
    c.arg("--data")
        .arg(root.join("data"))
        .arg("--reports")
        .arg(root.join("reports"))
        .args(["run", &file, "--quiet"]);
    let o = c.output().expect("setpriv ran a moment ago");
    assert!(o.status.success(), "{}", text(&o));
    let owner = std::fs::metadata(root.join("data/store")).unwrap();
    assert_eq!(std::os::unix::fs::MetadataExt::uid(&owner), 65534);
    let (a, b) = (
        table_hashes(&mine.path().join("data")),
        table_hashes(&root.join("data")),
    );
    assert_eq!(a.len(), 6);
    assert_eq!(a, b);
}

#[test]
fn a_garbage_state_json_is_kept_aside_with_a_warning_not_silently_replaced() {
    let dir = tempfile::tempdir().unwrap();
    let file = tiny_file(dir.path(), "state");
    let o = mwm(dir.path(), &["run", &file, "--quiet"]);
    assert!(o.status.success(), "{}", text(&o));
    let state = dir.path().join("data/runs/state/state.json");
    let garbage = b"{\"instances\": 12, not json";
    std::fs::write(&state, garbage).unwrap();
    let plan = mwm(dir.path(), &["plan", &file]);
    assert!(plan.status.success(), "{}", text(&plan));
    let warned = String::from_utf8_lossy(&plan.stderr);
    assert!(
        warned.contains(&format!("warning: {}: not a run state", state.display())),
        "{warned}"
    );
    assert_eq!(
        std::fs::read(&state).unwrap(),
        garbage,
        "plan changes nothing"
    );
    let o = mwm(dir.path(), &["run", &file, "--quiet"]);
    assert!(o.status.success(), "{}", text(&o));
    let aside = dir.path().join("data/runs/state/state.json.unreadable");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains(&format!("{}: not a run state", state.display()))
            && err.contains(&format!("kept as {}", aside.display())),
        "{err}"
    );
    assert_eq!(std::fs::read(&aside).unwrap(), garbage);
    let rebuilt =
        mwm_pipe::pipeline::plan::RunState::read(&dir.path().join("data/runs"), "state").unwrap();
    assert_eq!(rebuilt.instances.len(), 6);
}

/// A stopped process holding a lock (issue 29): a second run says what it waits for and by whom
/// (pid, host, stopped), computes the instances that do not need it meanwhile, and finishes once
/// the holder is continued, finding its instance stored.
#[test]
fn a_run_waiting_on_a_stopped_holder_says_who_and_runs_what_it_can() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let long = write_pipeline(d, "long", LONG);
    let mut holder = cmd(d, &["run", &long, "--quiet", "--snapshot-every", "0"]);
    holder.stdout(Stdio::null()).stderr(Stdio::null());
    let mut holder = holder.spawn().unwrap();
    let pid = libc::pid_t::try_from(holder.id()).unwrap();
    let store = d.join("data/store/train");
    let started = Instant::now();
    // It holds the key's lock once its owner file exists.
    while !std::fs::read_dir(&store)
        .into_iter()
        .flatten()
        .flatten()
        .any(|e| e.file_name().to_string_lossy().ends_with(".owner"))
    {
        assert!(started.elapsed().as_secs() < 60, "the holder never locked");
        std::thread::sleep(Duration::from_millis(20));
    }
    // SAFETY: kill(2) of our own child.
    assert_eq!(unsafe { libc::kill(pid, libc::SIGSTOP) }, 0);

    // The same agent plus an independent one, on a single worker.
    let both = write_pipeline(
        d,
        "both",
        "name: both\nstages:\n  train:\n    kind: train\n    params: {total_steps: 4e5, variant: 4_wall_colors, seed: 3}\n  other:\n    kind: train\n    params: {total_steps: 640, envs: 20, minibatches: 4, variant: 4_wall_colors, seed: 9}\n",
    );
    let log = d.join("waiter.err");
    let mut waiter = cmd(d, &["run", &both, "-j", "1"]);
    waiter
        .stdout(Stdio::piped())
        .stderr(std::fs::File::create(&log).unwrap());
    let waiter = waiter.spawn().unwrap();
    let entries = |dir: &Path| {
        std::fs::read_dir(dir)
            .into_iter()
            .flatten()
            .flatten()
            .filter(|e| {
                let n = e.file_name().to_string_lossy().into_owned();
                n.len() == 32 && e.path().join("meta.json").is_file()
            })
            .count()
    };
    let said = loop {
        let err = std::fs::read_to_string(&log).unwrap_or_default();
        if err.contains("waiting: train") && entries(&store) == 1 {
            break err;
        }
        if started.elapsed().as_secs() > 120 {
            // SAFETY: kill(2) of our own child.
            unsafe { libc::kill(pid, libc::SIGKILL) };
            panic!("no wait announced, or the independent instance did not run: {err}");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let line = said.lines().find(|l| l.contains("waiting: train")).unwrap();
    assert!(
        line.contains(&format!("locked by pid {pid} on host "))
            && line.contains("which is stopped: `kill -CONT")
            && line.contains("running what does not need it meanwhile"),
        "{line}"
    );
    assert_eq!(
        said.matches("waiting: train").count(),
        1,
        "said once, not every second: {said}"
    );
    // SAFETY: kill(2) of our own child.
    assert_eq!(unsafe { libc::kill(pid, libc::SIGCONT) }, 0);
    assert!(holder.wait().unwrap().success());
    let o = waiter.wait_with_output().unwrap();
    assert!(
        o.status.success(),
        "{}",
        std::fs::read_to_string(&log).unwrap()
    );
    let s = summary(&o);
    assert_eq!((count(&s, "ran"), count(&s, "cached")), (1, 1), "{s}");
}

/// An instance that would need more memory than the machine has fails before it allocates
/// (issue 29: `width: 50000` aborted the whole process): its siblings are stored, the summary is
/// printed, exit 1.
#[test]
fn an_instance_too_large_for_memory_fails_alone_and_the_run_finishes() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // Within every bound, but 10^10 checkpoints of a width-1024 network.
    let file = write_pipeline(
        d,
        "huge",
        "name: huge\nstages:\n  big:\n    kind: train\n    params: {width: 1024, envs: 1, minibatches: 1, num_steps: 1, total_steps: 1e10, checkpoint_interval: 1}\n  small:\n    kind: train\n    params: {total_steps: 640, envs: 20, minibatches: 4, variant: 4_wall_colors}\n",
    );
    let plan = mwm(d, &["plan", &file]);
    assert!(plan.status.success(), "{}", text(&plan));
    let o = mwm(d, &["run", &file, "--quiet", "-j", "2"]);
    let out = text(&o);
    assert_eq!(o.status.code(), Some(1), "{out}");
    let s = summary(&o);
    assert_eq!((count(&s, "ran"), count(&s, "failed")), (1, 1), "{out}");
    assert!(
        out.contains("failed: big: ")
            && out.contains("needs ≈ ")
            && out.contains("of memory")
            && out.contains("lower `checkpoint_interval`"),
        "{out}"
    );
}
