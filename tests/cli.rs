//! The `mwm-pipe env …` and `bench` commands end to end: good input works, bad input gets a clear
//! error naming file, line and field, a non-zero exit code and no panic.

mod common;
use common::{bin, stderr};
use std::path::{Path, PathBuf};
use std::process::Output;

fn golden(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/golden")
        .join(name)
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("run mwm-pipe")
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

#[test]
fn replay_prints_one_line_per_episode_and_a_summary() {
    let files =
        ["north_poster.jsonl", "4_wall_colors.jsonl"].map(|f| golden(f).display().to_string());
    let o = run(&["env", "replay", &files[0], &files[1]]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8(o.stdout).unwrap();
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 5, "{out}");
    assert!(
        lines[4].starts_with("replayed 4 episodes, 488 steps, max |Δ| = "),
        "{}",
        lines[4]
    );
    assert!(lines[4].ends_with("mismatches = 0"));
}

fn one_golden_line() -> String {
    std::fs::read_to_string(golden("north_poster.jsonl"))
        .unwrap()
        .lines()
        .next()
        .unwrap()
        .to_string()
}

#[test]
fn a_deviating_trace_exits_1() {
    let dir = tempfile::tempdir().unwrap();
    let line = one_golden_line().replacen("\"reward\": 1.0", "\"reward\": 0.5", 1);
    let f = write(dir.path(), "bad.jsonl", &line);
    let o = run(&["env", "replay", &f]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stdout).contains("mismatches = 1"));
}

#[test]
fn bad_traces_name_file_line_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let good = one_golden_line();
    let truncated = format!("{good}\n{}", &good[..good.len() / 2]);
    let nan_start = good.replacen("\"start\": {\"x\": 200.5", "\"start\": {\"x\": NaN", 1);
    let string_start = good.replacen("\"start\": {\"x\": 200.5", "\"start\": {\"x\": \"a\"", 1);
    let unknown = good.replacen(
        "\"variant\": \"north_poster\"",
        "\"variant\": \"south_poster\"",
        1,
    );
    let bad_action = good.replacen("\"action\": ", "\"action\": 7, \"was\": ", 1);
    let outside = good.replacen("\"start\": {\"x\": 200.5", "\"start\": {\"x\": 400.5", 1);
    let cases = [
        ("truncated.jsonl", truncated, ":2:", "the line is truncated"),
        ("nan.jsonl", nan_start, ":1:", "field `start.x`"),
        ("string.jsonl", string_start, ":1:", "field `start.x`"),
        (
            "variant.jsonl",
            unknown,
            ":1:",
            "field `variant`: unknown maze variant `south_poster`",
        ),
        (
            "action.jsonl",
            bad_action,
            ":1:",
            "field `steps[0].action`: 7 is not an action",
        ),
        (
            "outside.jsonl",
            outside,
            ":1:",
            "field `start.x`: 400.5 is not a position",
        ),
        ("empty.jsonl", String::new(), "", "no episodes"),
        (
            "garbage.jsonl",
            "not json\n".into(),
            ":1:2: expected",
            "expected",
        ),
    ];
    for (name, text, pos, want) in cases {
        let f = write(dir.path(), name, &text);
        let o = run(&["env", "replay", &f]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert!(err.contains(&format!("{f}{pos}")), "{name}: {err}");
        assert!(err.contains(want), "{name}: {err}");
        assert!(!err.contains("panicked"), "{name}: {err}");
    }
    let o = run(&["env", "replay", "/nonexistent/trace.jsonl"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("/nonexistent/trace.jsonl: cannot read"));
}

#[test]
fn render_writes_png_and_svg_and_rejects_bad_arguments() {
    let dir = tempfile::tempdir().unwrap();
    for variant in ["north_poster", "4_wall_colors", "west_poster"] {
        let png = dir.path().join(format!("{variant}.png"));
        let o = run(&[
            "env",
            "render",
            "--variant",
            variant,
            "--out",
            png.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let bytes = std::fs::read(&png).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        // IHDR width and height: 600 × 636.
        assert_eq!(u32::from_be_bytes(bytes[16..20].try_into().unwrap()), 600);
        assert_eq!(u32::from_be_bytes(bytes[20..24].try_into().unwrap()), 636);
    }
    let svg = dir.path().join("a.svg");
    let o = run(&[
        "env",
        "render",
        "--variant",
        "east_poster",
        "--out",
        svg.to_str().unwrap(),
        "--theta",
        "-1.0",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("<svg") && text.contains("East Poster"));
    // 12 sight lines plus the wall/poster/goal shapes.
    assert!(text.matches("<polyline").count() >= 12, "{text}");

    let o = run(&["env", "render", "--variant", "mars", "--out", "x.png"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("unknown maze variant `mars`"),
        "{}",
        stderr(&o)
    );
    let o = run(&[
        "env",
        "render",
        "--variant",
        "north_poster",
        "--out",
        dir.path().join("x.gif").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("unsupported figure format"));
    let o = run(&[
        "env",
        "render",
        "--variant",
        "north_poster",
        "--out",
        "x.png",
        "--x",
        "NaN",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--x NaN is outside"), "{}", stderr(&o));
}

#[test]
fn bench_env_json_reports_both_measurements() {
    let o = run(&[
        "bench",
        "env",
        "--seconds",
        "0.05",
        "--envs",
        "10",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["batched_envs"], 10);
    assert!(v["single_env_steps_per_s"].as_f64().unwrap() > 0.0);
    assert!(v["batched_steps_per_s"].as_f64().unwrap() > 0.0);
    let o = run(&["bench", "env", "--envs", "0"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn starts_command_prints_the_shipped_file() {
    let o = run(&["env", "starts", "--set", "evaluation"]);
    assert!(o.status.success());
    let shipped = std::fs::read_to_string(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/reference/starts/evaluation.csv"),
    )
    .unwrap();
    assert_eq!(String::from_utf8(o.stdout).unwrap(), shipped);
}

#[test]
fn params_lists_every_parameter_of_a_kind_from_its_params_struct() {
    let o = run(&["params", "train"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8(o.stdout).unwrap();
    let lines: Vec<&str> = out.lines().collect();
    assert!(lines[0].starts_with("train (version "), "{out}");
    assert_eq!(lines.len(), 1 + 29, "{out}");
    let lr = lines
        .iter()
        .find(|l| l.trim_start().starts_with("lr "))
        .unwrap();
    assert!(
        lr.contains("number") && lr.contains("0.0007") && lr.contains("learning rate"),
        "{lr}"
    );
    let o = run(&["params", "checkpoint"]);
    let out = String::from_utf8(o.stdout).unwrap();
    assert!(
        out.contains("steps") && out.contains("list of integer ≥ 0 or null"),
        "{out}"
    );
    let o = run(&["params", "trian"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o)
            .contains("unknown stage kind `trian` (kinds: train, checkpoint, rollout-collect,"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn out_of_range_run_and_tool_values_are_errors_not_panics() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(
        dir.path(),
        "p.yaml",
        "name: p\nstages:\n  t: {kind: train, params: {total_steps: 640, envs: 20, minibatches: 4}}\n",
    );
    for v in ["1e308", "inf", "NaN", "-1"] {
        let o = run(&[
            "--data",
            dir.path().join("data").to_str().unwrap(),
            "run",
            &file,
            &format!("--snapshot-every={v}"),
        ]);
        assert_eq!(
            o.status.code(),
            Some(2),
            "--snapshot-every {v}: {}",
            stderr(&o)
        );
        assert!(stderr(&o).contains("--snapshot-every"), "{}", stderr(&o));
        assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
    }
    // `where` that keeps nothing, and defaults of a kind no stage has: errors at their line.
    let empty = write(
        dir.path(),
        "e.yaml",
        "name: e\nmatrix: {aux: [none]}\nstages:\n  t: {kind: train, foreach: [aux], where: {aux: []}}\n",
    );
    let o = run(&["plan", &empty]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("e.yaml:4:"), "{}", stderr(&o));
    // A good default of a kind no stage has is a warning, not silence.
    let unused = write(
        dir.path(),
        "u.yaml",
        "name: u\ndefaults:\n  checkpoint: {steps: [0]}\nstages:\n  t: {kind: train, params: {total_steps: 640, envs: 20, minibatches: 4}}\n",
    );
    let o = run(&["plan", &unused]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o)
            .contains("u.yaml:3:3: field `defaults.checkpoint`: no stage is of kind `checkpoint`"),
        "{}",
        stderr(&o)
    );
    // A one-label set: strategy-eval says what it lacks.
    let one = dir.path().join("one");
    std::fs::create_dir(&one).unwrap();
    let fixtures = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/labels-small");
    std::fs::copy(
        fixtures.join("episodes.parquet"),
        one.join("episodes.parquet"),
    )
    .unwrap();
    let labels = std::fs::read_to_string(fixtures.join("labels.csv")).unwrap();
    let two: Vec<&str> = labels.lines().take(2).collect();
    std::fs::write(one.join("labels.csv"), format!("{}\n", two.join("\n"))).unwrap();
    let o = run(&["tool", "strategy-eval", "--labels", one.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("the labelled set has 1 labelled episodes")
            && stderr(&o).contains("label more episodes"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn a_signal_to_a_command_that_only_reads_does_not_promise_a_resume() {
    let dir = tempfile::tempdir().unwrap();
    // `plan` waits on a FIFO nobody writes: a command that changes nothing, stopped by SIGTERM.
    let fifo = dir.path().join("p.yaml");
    let c = std::ffi::CString::new(fifo.as_os_str().as_encoded_bytes()).unwrap();
    // SAFETY: mkfifo reads the NUL-terminated path this test owns.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0);
    let child = bin()
        .args(["plan", fifo.to_str().unwrap()])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Signal only once its handler is installed (a fixed sleep raced a slow start: a libtorch
    // build loads its libraries first, and an unhandled SIGTERM kills without an exit code).
    let status = format!("/proc/{}/status", child.id());
    let handles_sigterm = || {
        std::fs::read_to_string(&status).ok().is_some_and(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("SigCgt:"))
                .and_then(|m| u64::from_str_radix(m.trim(), 16).ok())
                .is_some_and(|m| m & (1 << (libc::SIGTERM - 1)) != 0)
        })
    };
    let start = std::time::Instant::now();
    while !handles_sigterm() {
        assert!(
            start.elapsed() < std::time::Duration::from_secs(60),
            "`plan` did not install its SIGTERM handler within 60 s"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    // SAFETY: kill(2) of our own child.
    assert_eq!(
        unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGTERM) },
        0
    );
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(143), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("stopped by SIGTERM: nothing is half-written"),
        "{}",
        stderr(&o)
    );
    assert!(!stderr(&o).contains("resumes"), "{}", stderr(&o));
}
