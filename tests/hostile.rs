//! Every command and flag with hostile values (issue 29): the command tree and each command's
//! flags are read from the binary's own `--help`, so a new flag is walked without editing this
//! file. Each flag that takes a value (and each positional argument) is given, one at a time over
//! a cheap valid invocation of its command, NaN, ±inf, 1e308, 0, −1, an empty string, a 64 KiB
//! string, a device, a FIFO (with a writer of garbage, as a process substitution would have), a
//! symlink to the command's input and the input itself.
//!
//! Every invocation must end by itself (within [`LIMIT`]) with exit 0, 1 or 2 and no panic, and
//! must leave the hostile objects as they were: the FIFO a FIFO, the device a device, the symlink
//! a symlink to the same file, the input's bytes unchanged. The counts are printed (docs/
//! reliability.md has the table).

mod common;
use common::bin;
use std::collections::BTreeMap;
use std::os::unix::fs::FileTypeExt;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::{Duration, Instant};

/// The longest one invocation may take before it counts as a hang.
const LIMIT: Duration = Duration::from_secs(20);

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn help(path: &[&str]) -> String {
    let o = bin().args(path).arg("--help").output().unwrap();
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The lines of the `--help` section `title` (`Commands:`, `Arguments:`, `Options:`).
fn section<'a>(text: &'a str, title: &str) -> Vec<&'a str> {
    text.lines()
        .skip_while(|l| *l != title)
        .skip(1)
        .take_while(|l| !l.is_empty())
        .collect()
}

/// Every leaf command, as its path of subcommand names.
fn commands(path: Vec<String>, out: &mut Vec<Vec<String>>) {
    let args: Vec<&str> = path.iter().map(String::as_str).collect();
    let text = help(&args);
    let subs: Vec<String> = section(&text, "Commands:")
        .iter()
        .filter_map(|l| l.split_whitespace().next())
        .filter(|c| *c != "help")
        .map(str::to_string)
        .collect();
    // A command with subcommands may take arguments itself (`report FILE`, `report curves`).
    if subs.is_empty() || !section(&text, "Arguments:").is_empty() {
        out.push(path.clone());
    }
    for s in subs {
        let mut p = path.clone();
        p.push(s);
        commands(p, out);
    }
}

/// What `--help` says a command takes: positional arguments and flags that take a value.
fn arguments(path: &[String]) -> (usize, Vec<String>) {
    let args: Vec<&str> = path.iter().map(String::as_str).collect();
    let text = help(&args);
    let positional = section(&text, "Arguments:").len();
    let flags = section(&text, "Options:")
        .iter()
        .filter_map(|l| {
            let l = l.trim_start();
            let l = l.split_once(", ").map_or(l, |(short, rest)| {
                if short.starts_with('-') && short.len() == 2 {
                    rest
                } else {
                    l
                }
            });
            let (flag, rest) = l.split_once(' ').unwrap_or((l, ""));
            (flag.starts_with("--") && rest.trim_start().starts_with('<')).then(|| flag.to_string())
        })
        .collect();
    (positional, flags)
}

/// A baseline as written: positional arguments, flags with values, other arguments, the input.
type Parts<'a> = (Vec<String>, Vec<(&'a str, String)>, Vec<&'a str>, &'a Path);

/// A cheap valid invocation: positional arguments, then flags with their values.
struct Base {
    positional: Vec<String>,
    flags: Vec<(String, String)>,
    /// Other arguments (boolean flags), kept as they are.
    extra: Vec<String>,
    /// The file the command reads (what "the input itself" names).
    input: PathBuf,
}

fn s(v: &str) -> String {
    v.to_string()
}

fn mkfifo(path: &Path) {
    let c = std::ffi::CString::new(path.as_os_str().as_encoded_bytes()).unwrap();
    // SAFETY: mkfifo reads the NUL-terminated path this test owns.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0);
}

/// A character device in `dir` (as root), else a symlink to /dev/null.
fn device(dir: &Path) -> PathBuf {
    let node = dir.join("device");
    let c = std::ffi::CString::new(node.as_os_str().as_encoded_bytes()).unwrap();
    // SAFETY: mknod reads the NUL-terminated path this test owns.
    let made = unsafe { libc::mknod(c.as_ptr(), libc::S_IFCHR | 0o666, libc::makedev(1, 3)) } == 0;
    if !made {
        std::os::unix::fs::symlink("/dev/null", &node).unwrap();
    }
    node
}

/// How an object the walk hands out looks: its type and (for a file) bytes, (for a link) target.
fn look(path: &Path) -> String {
    let Ok(m) = std::fs::symlink_metadata(path) else {
        return "missing".into();
    };
    let t = m.file_type();
    if t.is_symlink() {
        format!("symlink to {:?}", std::fs::read_link(path).unwrap())
    } else if t.is_fifo() {
        "fifo".into()
    } else if t.is_char_device() {
        "character device".into()
    } else if t.is_file() {
        format!(
            "file {}",
            blake3::hash(&std::fs::read(path).unwrap()).to_hex()
        )
    } else {
        "folder".into()
    }
}

/// Runs `mwm-pipe args` in `cwd`; a thread feeds `fifo` with garbage whenever the command opens
/// it for reading. Returns the exit code (None: killed by a signal, or by the walk past LIMIT),
/// stderr, and whether it hung.
fn invoke(cwd: &Path, args: &[String], fifo: &Path) -> (Option<i32>, String, bool) {
    let err_path = cwd.join(format!(".stderr-{}", std::process::id()));
    let mut child = bin()
        .args(args)
        .current_dir(cwd)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(&err_path).unwrap())
        .spawn()
        .unwrap();
    let started = Instant::now();
    let status = loop {
        if let Some(st) = child.try_wait().unwrap() {
            break Some(st);
        }
        // A reader waits on the FIFO: write it some garbage and close it.
        use std::os::unix::fs::OpenOptionsExt;
        if let Ok(mut w) = std::fs::OpenOptions::new()
            .write(true)
            .custom_flags(libc::O_NONBLOCK)
            .open(fifo)
        {
            let _ = std::io::Write::write_all(&mut w, b"garbage: [\x01\n");
        }
        if started.elapsed() > LIMIT {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let err = std::fs::read_to_string(&err_path).unwrap_or_default();
    let _ = std::fs::remove_file(&err_path);
    match status {
        Some(st) => (st.code(), err, false),
        None => (None, err, true),
    }
}

#[test]
fn every_command_and_flag_survives_hostile_values() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let fixtures = root().join("tests/fixtures");
    let traj = d.join("traj.parquet");
    std::fs::copy(fixtures.join("labels-small/episodes.parquet"), &traj).unwrap();
    let acts = d.join("acts.parquet");
    std::fs::copy(fixtures.join("representation/activations.parquet"), &acts).unwrap();
    let pipeline = d.join("p.yaml");
    std::fs::write(
        &pipeline,
        "name: p\nstages:\n  train:\n    kind: train\n    params: {total_steps: 640, envs: 20, minibatches: 4, variant: 4_wall_colors}\n",
    )
    .unwrap();
    let golden = d.join("trace.jsonl");
    let line = std::fs::read_to_string(fixtures.join("golden/north_poster.jsonl")).unwrap();
    std::fs::write(&golden, format!("{}\n", line.lines().next().unwrap())).unwrap();
    let update = d.join("update.json");
    std::fs::copy(
        fixtures.join("golden-update/north_poster_control.json"),
        &update,
    )
    .unwrap();
    let rollout = d.join("rollout.json");
    std::fs::copy(
        fixtures.join("golden-update/rollout_north_poster_control_20envs.json"),
        &rollout,
    )
    .unwrap();
    let labels = d.join("labels");
    std::fs::create_dir(&labels).unwrap();
    for name in ["episodes.parquet", "labels.csv"] {
        std::fs::copy(fixtures.join("labels-small").join(name), labels.join(name)).unwrap();
    }
    // A trained agent's folder for `report curves`, and a store for the pipeline commands.
    let trained = d.join("trained");
    let o = bin()
        .current_dir(d)
        .args(["train", "--quiet", "--out", trained.to_str().unwrap()])
        .args([
            "--set",
            "total_steps=640",
            "--set",
            "envs=20",
            "--set",
            "minibatches=4",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = bin()
        .current_dir(d)
        .args(["run", "--quiet", pipeline.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::create_dir(d.join("pipelines")).unwrap();
    std::fs::copy(&pipeline, d.join("pipelines/p.yaml")).unwrap();

    let fifo = d.join("fifo");
    mkfifo(&fifo);
    let dev = device(d);
    let p = |x: &Path| x.to_str().unwrap().to_string();
    let base = |cmd: &[String]| -> Base {
        let file = p(&pipeline);
        let (positional, flags, extra, input): Parts<'_> =
            match cmd.iter().map(String::as_str).collect::<Vec<_>>()[..] {
                ["plan"] | ["status"] | ["report"] | ["verify"] => {
                    (vec![file], vec![], vec![], &pipeline)
                }
                ["run"] => (vec![file], vec![], vec!["--quiet"], &pipeline),
                ["show"] => (vec![file, s("train")], vec![], vec![], &pipeline),
                ["exec"] => (
                    vec![file],
                    vec![("--instance", s("train"))],
                    vec![],
                    &pipeline,
                ),
                ["gc"] => (vec![file], vec![], vec!["--dry-run"], &pipeline),
                ["params"] => (vec![s("train")], vec![], vec![], &pipeline),
                ["bench", "report"] => (vec![file], vec![("--agents", s("1"))], vec![], &pipeline),
                ["bench", "env"] => (
                    vec![],
                    vec![("--seconds", s("0.05")), ("--envs", s("2"))],
                    vec![],
                    &pipeline,
                ),
                ["bench", "train"] => (
                    vec![],
                    vec![("--updates", s("1")), ("--agents", s("1"))],
                    vec![],
                    &pipeline,
                ),
                ["bench", "strategies"] => (
                    vec![],
                    vec![("--repeats", s("1")), ("--from", p(&trained))],
                    vec![],
                    &traj,
                ),
                ["env", "replay"] => (vec![p(&golden)], vec![], vec![], &golden),
                ["env", "render"] => (
                    vec![],
                    vec![
                        ("--variant", s("north_poster")),
                        ("--out", p(&d.join("a.png"))),
                    ],
                    vec![],
                    &pipeline,
                ),
                ["env", "starts"] => (vec![], vec![("--set", s("evaluation"))], vec![], &pipeline),
                ["train"] => (
                    vec![],
                    vec![
                        ("--out", p(&d.join("train-out"))),
                        ("--set", s("total_steps=640")),
                    ],
                    vec!["--quiet"],
                    &pipeline,
                ),
                ["report", "curves"] => (
                    vec![],
                    vec![
                        ("--series", format!("a={}", p(&trained))),
                        ("--out", p(&d.join("curves.png"))),
                    ],
                    vec![],
                    &trained.join("episodes.parquet"),
                ),
                ["tool", "classify"] => (
                    vec![],
                    vec![
                        ("--trajectories", p(&traj)),
                        ("--out", p(&d.join("c.parquet"))),
                    ],
                    vec![],
                    &traj,
                ),
                ["tool", "score"] => (
                    vec![],
                    vec![
                        ("--activations", p(&acts)),
                        ("--out", p(&d.join("s.parquet"))),
                    ],
                    vec![],
                    &acts,
                ),
                ["tool", "strategy-eval"] => {
                    (vec![], vec![("--labels", p(&labels))], vec![], &traj)
                }
                ["tool", "label-sheets"] => (
                    vec![],
                    vec![
                        ("--trajectories", p(&traj)),
                        ("--episodes", s("4")),
                        ("--out", p(&d.join("sheets"))),
                    ],
                    vec![],
                    &traj,
                ),
                ["tool", "label-merge"] => (
                    vec![p(&labels)],
                    vec![("--out", p(&d.join("merged")))],
                    vec![],
                    &labels.join("episodes.parquet"),
                ),
                ["tool", "replay-update"] => (vec![p(&update)], vec![], vec![], &update),
                ["tool", "replay-rollout"] => (vec![p(&rollout)], vec![], vec![], &rollout),
                _ => panic!("no baseline for `{}`: add one", cmd.join(" ")),
            };
        Base {
            positional,
            flags: flags.into_iter().map(|(f, v)| (s(f), v)).collect(),
            extra: extra.into_iter().map(str::to_string).collect(),
            input: input.to_path_buf(),
        }
    };

    let mut leaves = Vec::new();
    commands(Vec::new(), &mut leaves);
    assert!(leaves.len() >= 25, "{leaves:?}");
    assert!(leaves.iter().any(|c| c == &["report"]), "{leaves:?}");
    let huge = "x".repeat(64 << 10);
    let (mut invocations, mut flags_walked, mut panics, mut wrong, mut hangs) = (0, 0, 0, 0, 0);
    let mut by_code: BTreeMap<String, usize> = BTreeMap::new();
    let mut problems = Vec::new();
    let started = Instant::now();
    for cmd in &leaves {
        let b = base(cmd);
        let link = d.join("link-to-input");
        let _ = std::fs::remove_file(&link);
        std::os::unix::fs::symlink(&b.input, &link).unwrap();
        let values: Vec<String> = ["NaN", "inf", "-inf", "1e308", "0", "-1", "", &huge]
            .iter()
            .map(|v| v.to_string())
            .chain([p(&dev), p(&fifo), p(&link), p(&b.input)])
            .collect();
        let (positional, mut flags) = arguments(cmd);
        // The global flags are walked once, on `plan` and `run`.
        if !matches!(
            cmd.iter().map(String::as_str).collect::<Vec<_>>()[..],
            ["plan"] | ["run"]
        ) {
            flags.retain(|f| f != "--data" && f != "--reports");
        }
        let watched = [fifo.clone(), dev.clone(), link.clone(), b.input.clone()];
        let before: Vec<String> = watched.iter().map(|w| look(w)).collect();
        let slots: Vec<Option<String>> = (0..positional.min(b.positional.len()))
            .map(|_| None)
            .chain(flags.iter().cloned().map(Some))
            .collect();
        for (k, slot) in slots.iter().enumerate() {
            flags_walked += 1;
            for v in &values {
                let mut args: Vec<String> = cmd.clone();
                let mut pos = b.positional.clone();
                if slot.is_none() {
                    pos[k] = v.clone();
                }
                args.extend(pos);
                for (f, val) in &b.flags {
                    if Some(f) != slot.as_ref() {
                        args.push(f.clone());
                        args.push(val.clone());
                    }
                }
                if let Some(f) = slot {
                    // `--flag=value`: a value starting with `-` is not read as a flag.
                    args.push(format!("{f}={v}"));
                }
                args.extend(b.extra.iter().cloned());
                let (code, err, hung) = invoke(d, &args, &fifo);
                invocations += 1;
                let shown = |a: &[String]| {
                    a.iter()
                        .map(|x| {
                            if x.len() > 60 {
                                format!("{}…", &x[..20])
                            } else {
                                x.clone()
                            }
                        })
                        .collect::<Vec<_>>()
                        .join(" ")
                };
                *by_code
                    .entry(code.map_or_else(|| "signal".into(), |c| c.to_string()))
                    .or_default() += 1;
                if err.contains("panicked") || code == Some(101) {
                    panics += 1;
                    problems.push(format!("panic: {}: {}", shown(&args), err.trim()));
                } else if hung {
                    hangs += 1;
                    problems.push(format!("hang (> {LIMIT:?}): {}", shown(&args)));
                } else if !matches!(code, Some(0..=2)) {
                    wrong += 1;
                    problems.push(format!("exit {code:?}: {}: {}", shown(&args), err.trim()));
                }
                let after: Vec<String> = watched.iter().map(|w| look(w)).collect();
                if after != before {
                    problems.push(format!("changed {before:?} to {after:?}: {}", shown(&args)));
                    break;
                }
            }
        }
    }
    println!(
        "hostile walk: {} commands, {flags_walked} flags and arguments, {} values: {invocations} \
         invocations in {:.0} s; exit codes {by_code:?}; {panics} panics, {wrong} wrong exit \
         codes, {hangs} hangs",
        leaves.len(),
        12,
        started.elapsed().as_secs_f64()
    );
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}
