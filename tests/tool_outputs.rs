//! `mwm-pipe tool …` never writes an output over one of its inputs (issue 21): an output path that
//! resolves to an input — the same spelling, a `..` detour, a symlink or a hard link — is refused
//! with exit 2, an error naming both paths, and the input left as it was (same bytes, same inode).

mod common;
use common::{bin, stderr};
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The fixture `rel` copied into `dir` as `name` (a test's own input, which it may damage).
fn copied(dir: &Path, rel: &str, name: &str) -> PathBuf {
    let to = dir.join(name);
    std::fs::copy(fixture(rel), &to).unwrap();
    to
}

fn fixture(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(rel)
}

fn tool(args: &[&str]) -> Output {
    bin().arg("tool").args(args).output().expect("run mwm-pipe")
}

/// A file's bytes and inode: a tool that renames a new file over it changes the inode even when
/// the bytes happen to agree.
fn fingerprint(path: &Path) -> (Vec<u8>, u64) {
    (
        std::fs::read(path).unwrap(),
        std::fs::metadata(path).unwrap().ino(),
    )
}

/// Runs `args`, expects the refusal naming `out` and `input`, and checks that `input` is untouched.
fn refused(args: &[&str], out: &str, input: &Path, why: &str) {
    let before = fingerprint(input);
    let o = tool(args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{why}: {err}");
    assert!(
        err.contains(out) && err.contains(&input.display().to_string()),
        "{why}: the error names both paths: {err}"
    );
    assert!(err.contains("nothing was written"), "{why}: {err}");
    assert!(!err.contains("panicked"), "{why}: {err}");
    assert_eq!(fingerprint(input), before, "{why}: the input is untouched");
}

#[test]
fn an_output_that_is_an_input_is_refused_and_the_input_kept() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let traj = copied(d, "labels-small/episodes.parquet", "traj.parquet");
    let t = traj.to_str().unwrap();
    let detour = format!(
        "{}/../{}/traj.parquet",
        d.display(),
        d.file_name().unwrap().to_string_lossy()
    );
    let link = d.join("link.parquet");
    std::os::unix::fs::symlink(&traj, &link).unwrap();
    let hard = d.join("hard.parquet");
    std::fs::hard_link(&traj, &hard).unwrap();
    let (l, h) = (link.to_str().unwrap(), hard.to_str().unwrap());

    refused(
        &["classify", "--trajectories", t, "--out", t],
        t,
        &traj,
        "classify --out = input",
    );
    refused(
        &["classify", "--trajectories", t, "--out", &detour],
        &detour,
        &traj,
        "classify --out through ..",
    );
    refused(
        &["classify", "--trajectories", t, "--features", l],
        l,
        &traj,
        "classify --features through a symlink",
    );
    refused(
        &["classify", "--trajectories", t, "--out", h],
        h,
        &traj,
        "classify --out as a hard link",
    );
    let labels = copied(d, "labels-small/labels.csv", "labels.csv");
    refused(
        &[
            "classify",
            "--trajectories",
            t,
            "--labels",
            labels.to_str().unwrap(),
            "--features",
            labels.to_str().unwrap(),
        ],
        labels.to_str().unwrap(),
        &labels,
        "classify --features = --labels",
    );
    refused(
        &[
            "classify",
            "--arena",
            "circle",
            "--center",
            "0,0",
            "--radius",
            "1",
            "--platform",
            "0.5,0,0.1",
            "--trajectories",
            t,
            "--out",
            t,
        ],
        t,
        &traj,
        "classify --arena circle --out = input",
    );

    let act = copied(d, "representation/activations.parquet", "act.parquet");
    let a = act.to_str().unwrap();
    let scores = d.join("scores.parquet");
    refused(
        &["score", "--activations", a, "--out", a],
        a,
        &act,
        "score --out = input",
    );
    refused(
        &[
            "score",
            "--activations",
            a,
            "--out",
            scores.to_str().unwrap(),
            "--maps",
            a,
        ],
        a,
        &act,
        "score --maps = input",
    );
    assert!(!scores.exists(), "a refused score writes no other output");

    // Folder outputs: the folder's files that the tool writes are compared.
    let sample = d.join("sample");
    std::fs::create_dir(&sample).unwrap();
    let sample_episodes = sample.join("episodes.parquet");
    std::fs::copy(&traj, &sample_episodes).unwrap();
    std::fs::copy(&labels, sample.join("labels.csv")).unwrap();
    let s = sample.to_str().unwrap();
    refused(
        &["label-merge", s, "--out", s],
        &sample_episodes.display().to_string(),
        &sample_episodes,
        "label-merge --out = a sample folder",
    );
    refused(
        &[
            "label-sheets",
            "--trajectories",
            t,
            "--exclude",
            sample_episodes.to_str().unwrap(),
            "--out",
            s,
        ],
        &sample_episodes.display().to_string(),
        &sample_episodes,
        "label-sheets --out = the folder of an --exclude sample",
    );
}

#[test]
fn two_outputs_naming_one_file_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let traj = dir.path().join("traj.parquet");
    std::fs::copy(fixture("labels-small/episodes.parquet"), &traj).unwrap();
    let both = dir.path().join("both.parquet");
    let spelled = dir.path().join(".").join("both.parquet");
    let o = tool(&[
        "classify",
        "--trajectories",
        traj.to_str().unwrap(),
        "--out",
        both.to_str().unwrap(),
        "--features",
        spelled.to_str().unwrap(),
    ]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("are the same file"), "{err}");
    assert!(!both.exists(), "nothing written: {err}");
}

#[test]
fn distinct_outputs_are_written_as_before() {
    let dir = tempfile::tempdir().unwrap();
    let traj = dir.path().join("traj.parquet");
    std::fs::copy(fixture("labels-small/episodes.parquet"), &traj).unwrap();
    let before = fingerprint(&traj);
    let (out, features) = (
        dir.path().join("strategies.parquet"),
        dir.path().join("features.parquet"),
    );
    let o = tool(&[
        "classify",
        "--trajectories",
        traj.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--features",
        features.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let t = mwm_pipe::table::Table::read_parquet(&out).unwrap();
    assert!(t.num_rows() > 0);
    assert!(features.is_file());
    assert_eq!(fingerprint(&traj), before);
}

/// What is at `path`, in `stat -c %F` words, without following a symlink.
fn file_kind(path: &Path) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    let t = std::fs::symlink_metadata(path).unwrap().file_type();
    if t.is_symlink() {
        "symlink"
    } else if t.is_fifo() {
        "fifo"
    } else if t.is_char_device() {
        "character device"
    } else if t.is_dir() {
        "folder"
    } else {
        "regular file"
    }
}

fn mkfifo(path: &Path) {
    let c = std::ffi::CString::new(path.as_os_str().as_encoded_bytes()).unwrap();
    // SAFETY: mkfifo reads the NUL-terminated path this test owns.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0, "mkfifo");
}

/// A character device in `dir` (a copy of /dev/null's, as root), else a symlink to /dev/null.
fn device_like(dir: &Path) -> PathBuf {
    let node = dir.join("null");
    let c = std::ffi::CString::new(node.as_os_str().as_encoded_bytes()).unwrap();
    // SAFETY: mknod reads the NUL-terminated path this test owns; makedev has no preconditions.
    let made = unsafe { libc::mknod(c.as_ptr(), libc::S_IFCHR | 0o666, libc::makedev(1, 3)) } == 0;
    if !made {
        std::os::unix::fs::symlink("/dev/null", &node).unwrap();
    }
    node
}

#[test]
fn an_output_on_a_fifo_a_device_or_a_symlink_never_replaces_it() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let traj = copied(d, "labels-small/episodes.parquet", "traj.parquet");
    let t = traj.to_str().unwrap();
    let act = copied(d, "representation/activations.parquet", "act.parquet");
    let fifo = d.join("fifo");
    mkfifo(&fifo);
    let device = device_like(d);
    let to_device = d.join("to-device");
    std::os::unix::fs::symlink(&device, &to_device).unwrap();
    let folder = d.join("folder");
    std::fs::create_dir(&folder).unwrap();
    let full = PathBuf::from("/dev/full");
    for target in [&fifo, &device, &to_device, &folder, &full] {
        let kind = file_kind(target);
        let out = target.to_str().unwrap();
        for args in [
            vec!["classify", "--trajectories", t, "--out", out],
            vec!["classify", "--trajectories", t, "--features", out],
            vec![
                "score",
                "--activations",
                act.to_str().unwrap(),
                "--out",
                out,
            ],
        ] {
            let o = tool(&args);
            let err = stderr(&o);
            assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
            assert!(
                err.contains(out) && err.contains("nothing was written"),
                "{args:?}: {err}"
            );
            assert!(
                String::from_utf8_lossy(&o.stdout).is_empty(),
                "{args:?}: no `classified into` claim"
            );
            assert_eq!(file_kind(target), kind, "{args:?}: {out} is still a {kind}");
        }
    }
    let sheets = tool(&[
        "label-sheets",
        "--trajectories",
        t,
        "--out",
        device.to_str().unwrap(),
    ]);
    assert_eq!(sheets.status.code(), Some(2), "{}", stderr(&sheets));
    assert!(file_kind(&device) != "regular file" && file_kind(&device) != "folder");

    // A symlink to a regular file is written through: the link stays, its target gets the table.
    let kept = d.join("kept.parquet");
    std::fs::write(&kept, b"an older result").unwrap();
    let link = d.join("link.parquet");
    std::os::unix::fs::symlink("kept.parquet", &link).unwrap();
    let o = tool(&[
        "classify",
        "--trajectories",
        t,
        "--out",
        link.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(file_kind(&link), "symlink");
    assert_eq!(
        std::fs::read_link(&link).unwrap(),
        Path::new("kept.parquet")
    );
    let written = mwm_pipe::table::Table::read_parquet(&kept).unwrap();
    assert_eq!(written.num_rows(), 50);
}

#[test]
fn a_full_disk_fails_a_tool_with_exit_1_and_the_systems_message() {
    // SAFETY: geteuid has no preconditions.
    if unsafe { libc::geteuid() } != 0 {
        eprintln!("SKIPPED a_full_disk_fails_a_tool…: mounting a tmpfs needs root");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let disk = dir.path().join("disk");
    std::fs::create_dir(&disk).unwrap();
    let mounted = Command::new("mount")
        .args([
            "-t",
            "tmpfs",
            "-o",
            "size=100k",
            "tmpfs",
            disk.to_str().unwrap(),
        ])
        .status()
        .is_ok_and(|s| s.success());
    if !mounted {
        eprintln!("SKIPPED a_full_disk_fails_a_tool…: mount is not allowed here");
        return;
    }
    // Fill it to the last block.
    let _ = std::fs::write(disk.join("fill"), vec![0u8; 200 * 1024]);
    let out = disk.join("strategies.parquet");
    let traj = fixture("labels-small/episodes.parquet");
    let o = tool(&[
        "classify",
        "--trajectories",
        traj.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = stderr(&o);
    let left: Vec<String> = std::fs::read_dir(&disk)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    let _ = Command::new("umount").arg(&disk).status();
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("No space left on device"), "{err}");
    assert!(
        !err.contains("External") && !err.contains("inner writer"),
        "{err}"
    );
    assert_eq!(left, ["fill"], "no output and no temporary left: {err}");
}
