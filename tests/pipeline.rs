//! The pipeline engine end to end through the CLI: validation errors, incremental reruns, stale
//! reasons, damaged store entries, concurrent runs, manifests and gc.

mod common;
use common::{cmd, mwm, stderr, stdout, tiny, write_pipeline, TINY_AUX};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Output;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Expected `line:col` and message fragment of every invalid pipeline file.
const INVALID: &[(&str, &str, &str)] = &[
    (
        "01_unknown_top_key",
        "2:1",
        "unknown key `stagess`\n  hint: did you mean `stages`?",
    ),
    ("02_missing_name", "1:1", "missing `name`"),
    (
        "03_bad_name",
        "1:7",
        "`my pipe` is not a valid pipeline name",
    ),
    (
        "04_unknown_kind",
        "4:11",
        "unknown stage kind `trian`\n  hint: did you mean `train`?",
    ),
    ("05_missing_kind", "3:3", "missing `kind`"),
    (
        "06_unknown_stage_key",
        "5:5",
        "unknown key `param`\n  hint: did you mean `params`?",
    ),
    (
        "07_unknown_param",
        "7:7",
        "field `stages.t.params.learning_rate`: unknown parameter",
    ),
    (
        "08_wrong_param_type",
        "6:7",
        "field `stages.t.params.total_steps`: \"lots\" is not a whole number ≥ 0",
    ),
    (
        "09_width_zero",
        "5:14",
        "field `stages.t.params.width`: must be at least 1",
    ),
    ("10_negative_steps", "6:7", "-5 is not a whole number ≥ 0"),
    ("11_unknown_input", "6:14", "unknown input stage `trian`"),
    ("12_cycle", "6:3", "dependency cycle: b → a → b"),
    ("13_undefined_var", "9:13", "undefined `${sed}`"),
    ("14_var_not_in_foreach", "10:12", "does not expand over it"),
    ("15_empty_axis", "3:8", "matrix axis `aux` has no values"),
    (
        "16_duplicate_stage",
        "4:3",
        "duplicate key `t` (first defined at line 3)",
    ),
    ("17_duplicate_axis_value", "3:9", "value `0` appears twice"),
    ("18_bad_range", "3:10", "expected [start, end] integers"),
    (
        "19_foreach_unknown_axis",
        "7:15",
        "unknown matrix axis `seeds`",
    ),
    ("20_foreach_twice", "7:21", "axis `seed` listed twice"),
    ("21_self_input", "5:14", "a stage cannot be its own input"),
    (
        "22_input_kind_mismatch",
        "7:14",
        "stage kind `checkpoint` cannot read `r`",
    ),
    (
        "23_threads_zero",
        "5:26",
        "expected an integer from 1 to 256",
    ),
    ("24_unknown_resource", "5:17", "unknown key `gpus`"),
    ("25_yaml_syntax", "4:1", "did not find expected ',' or '}'"),
    (
        "26_defaults_unknown_kind",
        "3:3",
        "unknown stage kind `trainer`",
    ),
    (
        "27_bad_aux_value",
        "9:7",
        "unknown auxiliary task `faced_wal`",
    ),
    (
        "28_bad_checkpoint_steps",
        "8:7",
        "\"soon\" is not a whole number ≥ 0",
    ),
    (
        "29_bad_group_by",
        "7:14",
        "`colour` is not a train parameter",
    ),
    (
        "30_params_not_a_map",
        "5:13",
        "expected a mapping, found a list",
    ),
    ("31_no_stages", "2:1", "no stages declared"),
    (
        "32_alias",
        "3:6",
        "anchors (`&name`) and tags (`!tag`) are not supported",
    ),
    (
        "33_minibatches",
        "6:7",
        "7 must divide the number of envs (100)",
    ),
    (
        "34_batch_not_multiple",
        "6:7",
        "150 is not a positive multiple of envs (100)",
    ),
    (
        "35_unknown_variant",
        "6:7",
        "unknown maze variant `south_poster`",
    ),
    ("36_unterminated_var", "9:13", "unterminated `${`"),
    (
        "37_empty_range_map",
        "3:9",
        "expected a list of values or {range: [start, end]}",
    ),
    (
        "38_reserved_axis_name",
        "3:3",
        "`key` is not a usable axis name",
    ),
    ("39_duplicate_input", "6:17", "input `t` listed twice"),
    (
        "40_range_overflow",
        "3:10",
        "ranges are limited to 1,000,000 values",
    ),
    (
        "41_too_many_instances",
        "6:3",
        "would expand to more than 1000000 instances",
    ),
    ("42_empty_stage_name", "3:3", "is not a valid stage name"),
    (
        "43_list_for_a_number",
        "6:7",
        "field `stages.t.params.lr`: invalid type: sequence, expected f64",
    ),
    (
        "44_steps_and_updates",
        "9:7",
        "field `stages.c.params.updates`: give either `steps` or `updates`, not both",
    ),
    (
        "45_text_for_a_flag",
        "6:7",
        "field `stages.t.params.use_gae`: invalid type: string \"maybe\", expected a boolean",
    ),
    (
        "46_bad_slurm_time",
        "5:35",
        "field `stages.t.resources.time`: `4h` is not a valid time",
    ),
    (
        "47_unknown_executor",
        "2:11",
        "field `executor`: unknown executor `pbs`: expected local or slurm",
    ),
    (
        "48_executor_unknown_kind",
        "5:5",
        "field `executor.kinds.trian`: unknown stage kind `trian`",
    ),
    (
        "49_executor_bad_memory",
        "4:11",
        "field `executor.memory`: `2GB` is not a valid memory",
    ),
    (
        "50_sbatch_not_an_option",
        "3:11",
        "field `executor.sbatch`: `qos=short` is not a long sbatch option",
    ),
    (
        "51_where_axis_not_in_foreach",
        "9:13",
        "field `stages.t.where.aux`: `aux` is not an axis this stage expands over",
    ),
    (
        "52_where_unknown_value",
        "9:25",
        "field `stages.t.where.aux`: `faced_wal` is not a value of axis `aux`",
    ),
    (
        "53_bad_figure_style",
        "12:7",
        "field `stages.r.params.figures`: invalid type: string \"wide\", expected u32",
    ),
    (
        "54_param_typo",
        "6:7",
        "field `stages.t.params.total_step`: unknown parameter\n  hint: did you mean `total_steps`? known parameters:",
    ),
    (
        "55_yaml_nan",
        "6:11",
        "`.nan` is a YAML float that is not a finite number",
    ),
    (
        "56_float_overflow",
        "6:11",
        "`1e999` is beyond the range of a float",
    ),
    (
        "57_float_underflow",
        "6:11",
        "`1e-400` is too small for a float: it would read as 0",
    ),
    (
        "58_not_utf8",
        "3:15",
        "the file is not UTF-8 text: byte 0xFF at offset 30 does not decode",
    ),
    ("59_empty_file", "1:1", "the file is empty"),
    ("60_comments_only", "1:1", "the file is empty"),
    (
        "61_deep_nesting",
        "6:71",
        "mappings and lists nest deeper than 64 levels here",
    ),
    (
        "62_bom_then_unknown_key",
        "2:1",
        "unknown key `stagess`\n  hint: did you mean `stages`?",
    ),
    ("63_tab_indentation", "3:2", "tabs disallowed"),
    (
        "64_duplicate_param",
        "7:7",
        "duplicate key `seed` (first defined at line 6)",
    ),
    ("65_alias_bomb", "2:4", "YAML anchors (`&name`) and tags"),
    (
        "66_defaults_bad_value",
        "5:5",
        "field `defaults.train.total_steps`: \"lots\" is not a whole number ≥ 0",
    ),
    (
        "67_defaults_param_typo",
        "3:11",
        "field `defaults.train.total_step`: unknown parameter\n  hint: did you mean `total_steps`?",
    ),
    (
        "68_checkpoint_update_beyond_run",
        "10:7",
        "field `stages.c.params.updates`: update 25 is beyond the run, which has 20 updates (0 to 19)\n  hint: the run saves updates 0, 10, 19",
    ),
    (
        "69_checkpoint_step_beyond_run",
        "9:14",
        "field `stages.c.params.steps`: step 1000000 is beyond the run, which ends at 32000 env steps (20 updates of 1600)",
    ),
    (
        "70_checkpoint_update_not_saved",
        "10:7",
        "field `stages.c.params.updates`: update 7 has no checkpoint: the run saves every 10 updates and its last, 19",
    ),
    (
        "71_stage_name_too_long",
        "3:3",
        "…[302 bytes] is not a valid stage name\n  hint: use letters, digits, `_` and `-`, at most 100",
    ),
    (
        "72_parquet_file",
        "2:6",
        "the file is not UTF-8 text: byte 0xB5 at offset 18",
    ),
    ("73_top_level_list", "1:1", "expected a mapping, found a list"),
    (
        "74_two_documents",
        "4:1",
        "a pipeline file holds one YAML document",
    ),
    ("75_mapping_as_key", "2:3", "mapping keys must be plain scalars"),
    ("76_scalar_file", "1:1", "expected a mapping, found a string"),
    (
        "77_latin1_comment",
        "2:6",
        "the file is not UTF-8 text: byte 0xE9 at offset 13",
    ),
    (
        "78_huge_value",
        "6:7",
        "unknown maze variant `xxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxx…[5003 bytes]",
    ),
    (
        "79_rollout_update_beyond_run",
        "9:14",
        "field `stages.r.params.updates`: update 20 is beyond the run, which has 20 updates",
    ),
    ("80_nul_bytes", "3:13", "found unprintable character"),
    // Issue 29: bad values in well-formed files.
    (
        "81_where_lists_nothing",
        "8:18",
        "field `stages.t.where.aux`: lists no value of axis `aux`: the stage would have no instance",
    ),
    (
        "82_unused_defaults_bad_value",
        "3:16",
        "field `defaults.checkpoint.steps`: \"bad\" is not a whole number",
    ),
    (
        "83_misspelt_foreach_axis",
        "5:30",
        "unknown matrix axis `sede`\n  hint: did you mean `seed`? matrix axes: seed",
    ),
    (
        "84_empty_matrix_foreach",
        "4:30",
        "hint: the pipeline has no matrix axes: declare them under `matrix:`",
    ),
    (
        "85_infinite_default",
        "3:18",
        "field `defaults.train.gamma`: `.inf` is a YAML float that is not a finite number",
    ),
    (
        "86_width_too_large",
        "5:14",
        "field `stages.t.params.width`: 50000 is more than 1024, the most hidden units",
    ),
    (
        "87_width_a_billion",
        "5:14",
        "field `stages.t.params.width`: 1000000000 is more than 1024",
    ),
    (
        "88_lr_beyond_f32",
        "5:14",
        "field `stages.t.params.lr`: 1e300 is beyond the range of a 32-bit float",
    ),
    (
        "89_entropy_coef_beyond_f32",
        "5:14",
        "field `stages.t.params.entropy_coef`: 1e300 is beyond the range of a 32-bit float",
    ),
    (
        "90_forest_too_large",
        "5:14",
        "field `stages.m.params.trees`: 100000000 is more than 10000",
    ),
    (
        "91_figure_too_wide",
        "4:3",
        "field `stages.r.params.figures.fig08.width`: 1000000 is more than 10000",
    ),
    (
        "92_batch_too_large",
        "3:3",
        "field `stages.t.params.batch_size`: 10000000 is more than 1000000",
    ),
];

#[test]
fn command_line_overrides_are_validated_and_blamed_on_set() {
    let dir = tempfile::tempdir().unwrap();
    let file = write_pipeline(dir.path(), "tiny", &tiny_study());
    for (set, want) in [
        (
            "train.lr=abc",
            "--set: field `stages.train.params.lr`: invalid type: string \"abc\", expected f64",
        ),
        (
            "train.seed=${foo}",
            "--set: field `stages.train.params.seed`: undefined `${foo}`",
        ),
        ("nope.lr=1", "no stage `nope`"),
        ("train", "expected STAGE.PARAM=VALUE"),
    ] {
        let o = mwm(dir.path(), &["plan", &file, "--set", set]);
        assert_eq!(o.status.code(), Some(2), "{set}");
        assert!(stderr(&o).contains(want), "{set}: {}", stderr(&o));
    }
}

#[test]
fn two_stages_naming_one_computation_compute_it_once() {
    let dir = tempfile::tempdir().unwrap();
    let file = write_pipeline(
        dir.path(),
        "tiny",
        "name: twice
matrix:
  seed: [0]
defaults:
  train: {envs: 20, minibatches: 4, total_steps: 1280, variant: 4_wall_colors}
stages:
  a:
    kind: train
    foreach: [seed]
    params: {seed: '${seed}'}
  b:
    kind: train
    params: {seed: 0}
",
    );
    let o = mwm(dir.path(), &["run", &file, "-j", "2", "--quiet"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        summary(&o).starts_with("1 ran, 1 cached, 0 failed"),
        "{}",
        summary(&o)
    );
}

#[test]
fn matrix_axes_are_overridden_from_the_command_line() {
    let dir = tempfile::tempdir().unwrap();
    let file = write_pipeline(dir.path(), "tiny", &tiny_study());
    let plan = |sets: &[&str]| -> serde_json::Value {
        let mut args = vec!["plan", file.as_str(), "--json"];
        for s in sets {
            args.extend(["--set", s]);
        }
        let o = mwm(dir.path(), &args);
        assert_eq!(o.status.code(), Some(0), "{sets:?}: {}", stderr(&o));
        serde_json::from_str(&stdout(&o)).unwrap()
    };
    let ids = |v: &serde_json::Value| -> Vec<String> {
        v["instances"]
            .as_array()
            .unwrap()
            .iter()
            .map(|i| i["instance"].as_str().unwrap().to_string())
            .collect()
    };
    // 2 seeds × 2 conditions: 4 train, 4 checkpoints, 1 report.
    assert_eq!(ids(&plan(&[])).len(), 9);
    // One seed by range, one by a single value, three by a list: 2, 2 and 6 per stage, + 1 report.
    let one = plan(&["matrix.seed={range: [1, 2]}"]);
    assert_eq!(ids(&one).len(), 5);
    assert!(ids(&one).contains(&"train[seed=1,aux=faced_wall]".to_string()));
    assert!(!ids(&one).iter().any(|i| i.contains("seed=0")));
    assert_eq!(ids(&plan(&["matrix.aux=none"])).len(), 5);
    assert_eq!(
        ids(&plan(&["matrix.seed=[0, 5, 7]", "train.lr=0.0003"])).len(),
        13
    );
    // The instance of an overridden matrix is the same computation as the file's: same key.
    let key_of = |v: &serde_json::Value, id: &str| {
        v["instances"]
            .as_array()
            .unwrap()
            .iter()
            .find(|i| i["instance"] == id)
            .map(|i| i["key"].clone())
    };
    let id = "train[seed=1,aux=none]";
    assert!(key_of(&one, id).is_some());
    assert_eq!(key_of(&one, id), key_of(&plan(&[]), id));
    for (set, want) in [
        ("matrix.trial=[0]", "no matrix axis `trial`"),
        ("matrix.seed=[]", "matrix axis `seed` has no values"),
        ("matrix.seed={range: [0]}", "expected [start, end] integers"),
    ] {
        let o = mwm(dir.path(), &["plan", &file, "--set", set]);
        assert_eq!(o.status.code(), Some(2), "{set}");
        assert!(stderr(&o).contains(want), "{set}: {}", stderr(&o));
    }
}

#[test]
fn every_invalid_pipeline_names_file_line_column_and_leaves_the_store_alone() {
    let dir = tempfile::tempdir().unwrap();
    let files: Vec<_> = std::fs::read_dir(root().join("tests/pipelines/invalid"))
        .unwrap()
        .collect();
    assert_eq!(
        files.len(),
        INVALID.len(),
        "every corpus file has an expectation"
    );
    // An existing store must stay as it is.
    let store = dir.path().join("data/store/train/keep");
    std::fs::create_dir_all(&store).unwrap();
    std::fs::write(store.join("meta.json"), "{}").unwrap();
    for (name, pos, want) in INVALID {
        let file = format!("tests/pipelines/invalid/{name}.yaml");
        let path = root().join(&file);
        for cmd in ["plan", "run"] {
            let o = mwm(dir.path(), &[cmd, path.to_str().unwrap()]);
            let err = stderr(&o);
            assert_eq!(o.status.code(), Some(2), "{name} ({cmd}): {err}");
            assert!(
                err.contains(&format!("{file}:{pos}: ")),
                "{name} ({cmd}): want {pos}, got {err}"
            );
            assert!(
                err.contains(want),
                "{name} ({cmd}): want `{want}`, got {err}"
            );
        }
    }
    let entries: Vec<_> = walk(&dir.path().join("data"));
    assert_eq!(
        entries,
        vec![store.join("meta.json")],
        "nothing was written"
    );
}

#[test]
fn invalid_pipeline_messages_stay_short() {
    // Every corpus message is a few lines, whatever the file holds (a 5000-byte value, a
    // 300-character stage name, a Parquet file).
    let dir = tempfile::tempdir().unwrap();
    for (name, _, _) in INVALID {
        let path = root().join(format!("tests/pipelines/invalid/{name}.yaml"));
        let err = stderr(&mwm(dir.path(), &["plan", path.to_str().unwrap()]));
        assert!(err.len() < 2000, "{name}: {} bytes: {err}", err.len());
    }
    // A 1 MB stage name (YAML refuses implicit keys beyond 1024 characters) and a 1 MB value:
    // short messages, the value shown by its start, an ellipsis and its length.
    let mb = 1 << 20;
    for (text, want) in [
        (
            format!("name: p\nstages:\n  {}: {{kind: train}}\n", "s".repeat(mb)),
            format!("tiny.yaml:3:{}: ", mb + 3),
        ),
        (
            format!(
                "name: p\nstages:\n  t: {{kind: train, params: {{variant: {}}}}}\n",
                "v".repeat(mb)
            ),
            format!(
                "unknown maze variant `{}…[{} bytes]",
                "v".repeat(39),
                mb + 3
            ),
        ),
    ] {
        let file = write_pipeline(dir.path(), "tiny", &text);
        let o = mwm(dir.path(), &["plan", &file]);
        assert_eq!(o.status.code(), Some(2));
        let err = stderr(&o);
        assert!(err.len() < 1000, "{} bytes: {err}", err.len());
        assert!(err.contains(&want), "want {want}: {err}");
    }
}

#[test]
fn pipeline_files_beyond_16_mib_are_refused_unread() {
    let dir = tempfile::tempdir().unwrap();
    // Sparse: 17 MiB long, no disk used; the size alone refuses it.
    let sparse = dir.path().join("big.yaml");
    std::fs::File::create(&sparse)
        .unwrap()
        .set_len(17 << 20)
        .unwrap();
    let mut files = vec![sparse.display().to_string()];
    // A device of endless zeros reports no size: reading stops at the cap.
    if Path::new("/dev/zero").exists() {
        files.push("/dev/zero".into());
    }
    for f in files {
        let o = mwm(dir.path(), &["plan", &f]);
        assert_eq!(o.status.code(), Some(2), "{f}");
        assert!(
            stderr(&o).contains(&format!(
                "{f}: the file is larger than 16 MiB, too large for a pipeline file"
            )),
            "{f}: {}",
            stderr(&o)
        );
    }
}

#[test]
fn an_axis_no_stage_expands_over_is_warned_about() {
    let dir = tempfile::tempdir().unwrap();
    let file = write_pipeline(
        dir.path(),
        "tiny",
        "name: p
matrix:
  seed: [0, 1]
  trial: {range: [0, 1000000]}
stages:
  t:
    kind: train
    foreach: [seed]
    params: {seed: '${seed}'}
",
    );
    let o = mwm(dir.path(), &["plan", &file]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.contains(&format!(
            "warning: {file}:4:3: field `matrix.trial`: no stage expands over axis `trial` (1000000 values): it has no effect"
        )),
        "{err}"
    );
    assert!(!err.contains("axis `seed`"), "{err}");
    assert_eq!(err.matches("warning:").count(), 1, "{err}");
}

#[test]
fn status_columns_line_up_for_long_kind_names() {
    let dir = tempfile::tempdir().unwrap();
    let file = write_pipeline(
        dir.path(),
        "tiny",
        "name: p
stages:
  t: {kind: train}
  a_rather_long_stage_name: {kind: rollout-collect, inputs: [t]}
  rep: {kind: representation-score, inputs: [t]}
",
    );
    let o = mwm(dir.path(), &["status", &file]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let out = stdout(&o);
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 4, "{out}");
    // Each column starts where its header does.
    let starts = |l: &str| -> Vec<usize> {
        let chars: Vec<char> = l.chars().collect();
        (0..chars.len())
            .filter(|&i| chars[i] != ' ' && (i == 0 || chars[i - 1] == ' '))
            .collect()
    };
    let ends = |l: &str| -> Vec<usize> {
        let chars: Vec<char> = l.chars().collect();
        (0..chars.len())
            .filter(|&i| chars[i] != ' ' && (i + 1 == chars.len() || chars[i + 1] == ' '))
            .collect()
    };
    let (hs, he) = (starts(lines[0]), ends(lines[0]));
    for l in &lines[1..] {
        // stage and kind are left-aligned, the four counts right-aligned.
        assert_eq!(starts(l)[..2], hs[..2], "{out}");
        assert_eq!(ends(l)[2..], he[2..], "{out}");
    }
    assert!(lines[3].contains("representation-score"), "{out}");
}

fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut out = vec![];
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            if e.path().is_dir() {
                out.extend(walk(&e.path()));
            } else {
                out.push(e.path());
            }
        }
    }
    out.sort();
    out
}

/// The tiny study [`TINY_AUX`] named `tiny`.
fn tiny_study() -> String {
    tiny(TINY_AUX, "tiny", 1280)
}

fn summary(o: &Output) -> String {
    stdout(o).lines().last().unwrap_or_default().to_string()
}

/// The lines of `plan`'s compute estimate (kinds, total, CPU).
fn estimate_lines(plan: &str) -> Vec<&str> {
    plan.lines()
        .skip_while(|l| !l.starts_with("compute estimate"))
        .skip(1)
        .collect()
}

#[test]
fn plan_on_an_empty_store_estimates_from_calibrations_cached_per_cpu() {
    let dir = tempfile::tempdir().unwrap();
    let file = write_pipeline(dir.path(), "tiny", &tiny_study());
    let o = mwm(dir.path(), &["plan", &file]);
    assert!(o.status.success(), "{}", stderr(&o));
    let plan = stdout(&o);
    let est = estimate_lines(&plan);
    let line = |kind: &str| {
        est.iter()
            .find(|l| l.trim_start().starts_with(&format!("{kind} ")))
            .unwrap_or_else(|| panic!("no {kind} line: {plan}"))
            .to_string()
    };
    // The trainer is timed now; the report goes by its ratio to training.
    assert!(
        line("train").contains("calibrated on this CPU (PPO updates at width 16; just now)"),
        "{plan}"
    );
    assert!(line("report").contains("a ratio measured once"), "{plan}");
    assert!(
        line("report").contains("train calibrated on this CPU"),
        "{plan}"
    );
    assert!(!plan.contains("not estimated"), "{plan}");
    let total = est
        .iter()
        .find(|l| l.trim_start().starts_with("total "))
        .unwrap();
    assert!(!total.contains("total 0 s"), "{plan}");
    assert!(est.iter().any(|l| l.contains("this CPU: ")), "{plan}");
    assert!(dir.path().join("data/calibration.json").is_file());

    // The next plan takes the calibration from the cache; the JSON says the same.
    let plan = stdout(&mwm(dir.path(), &["plan", &file]));
    assert!(
        plan.contains("calibrated on this CPU (PPO updates at width 16; cached)"),
        "{plan}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&stdout(&mwm(dir.path(), &["plan", &file, "--json"]))).unwrap();
    let train = &json["estimate"][0];
    assert_eq!(train["kind"], "train");
    assert!(train["seconds"].as_f64().unwrap() > 0.0, "{json}");
    assert_eq!(train["sources"][0]["source"], "calibrated", "{json}");
    assert_eq!(train["unestimated"], 0, "{json}");
}

#[test]
fn reruns_compute_only_what_changed_and_plan_says_why() {
    let dir = tempfile::tempdir().unwrap();
    let file = write_pipeline(dir.path(), "tiny", &tiny_study());
    let o = mwm(dir.path(), &["run", &file, "-j", "2", "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        summary(&o).starts_with("9 ran, 0 cached, 0 failed in "),
        "{}",
        summary(&o)
    );
    let o = mwm(dir.path(), &["run", &file, "--quiet"]);
    assert!(
        summary(&o).starts_with("0 ran, 9 cached, 0 failed in "),
        "{}",
        summary(&o)
    );

    // One checkpoint param changes: exactly the 4 checkpoint instances rerun.
    let edited = tiny_study().replace("updates: [0, 3]", "updates: [3]");
    write_pipeline(dir.path(), "tiny", &edited);
    let plan = stdout(&mwm(dir.path(), &["plan", &file]));
    assert!(
        plan.contains("stale    checkpoints[seed=0,aux=none]  (params.updates [0,3] → [3])"),
        "{plan}"
    );
    assert!(
        plan.contains("cached   train[seed=1,aux=faced_wall]"),
        "{plan}"
    );
    assert!(
        plan.contains("\n9 instances: 5 cached, 0 missing, 4 stale\n"),
        "{plan}"
    );
    // The estimate names exactly what would run, at this store's own checkpoint rate.
    let est = estimate_lines(&plan);
    assert!(
        est[0]
            .trim_start()
            .starts_with("checkpoint       4 instances"),
        "{plan}"
    );
    assert!(
        est[0].ends_with("measured on this store (4 instances)"),
        "{plan}"
    );
    assert!(est[1].trim_start().starts_with("total "), "{plan}");
    let o = mwm(dir.path(), &["run", &file, "--quiet"]);
    assert!(
        summary(&o).starts_with("4 ran, 5 cached, 0 failed"),
        "{}",
        summary(&o)
    );

    // A train param set on the command line: its instances and all their dependents rerun.
    let plan = stdout(&mwm(
        dir.path(),
        &["plan", &file, "--set", "train.lr=0.0003"],
    ));
    assert!(
        plan.contains("stale    train[seed=0,aux=none]  (params.lr 0.0007 → 0.0003)"),
        "{plan}"
    );
    assert!(
        plan.contains(
            "stale    checkpoints[seed=1,aux=none]  (input train[seed=1,aux=none] changed)"
        ),
        "{plan}"
    );
    assert!(
        plan.contains("stale    curves  (input train[seed=0,aux=none] changed;"),
        "{plan}"
    );
    let json: serde_json::Value = serde_json::from_str(&stdout(&mwm(
        dir.path(),
        &["plan", &file, "--json", "--set", "train.lr=0.0003"],
    )))
    .unwrap();
    assert_eq!(json["totals"]["stale"], 9);
    assert_eq!(
        json["instances"][0]["reasons"][0],
        "params.lr 0.0007 → 0.0003"
    );

    // Only one stage, forced: recomputed although cached.
    let o = mwm(
        dir.path(),
        &[
            "run", &file, "--quiet", "--only", "curves", "--force", "curves",
        ],
    );
    assert!(
        summary(&o).starts_with("1 ran, 4 cached, 0 failed"),
        "{}",
        summary(&o)
    );
    let o = mwm(dir.path(), &["run", &file, "--quiet", "--only", "nope"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("--only nope: no stage of that name"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn two_concurrent_runs_compute_every_instance_once() {
    let dir = tempfile::tempdir().unwrap();
    let file = write_pipeline(dir.path(), "tiny", &tiny_study());
    let spawn = || {
        cmd(dir.path(), &["run", &file, "--quiet"])
            .stdout(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (a, b) = (spawn(), spawn());
    let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
    assert!(a.status.success() && b.status.success());
    let ran = |o: &Output| -> usize { summary(o).split(' ').next().unwrap().parse().unwrap() };
    let cached = |o: &Output| -> usize {
        summary(o)
            .split(", ")
            .nth(1)
            .unwrap()
            .split(' ')
            .next()
            .unwrap()
            .parse()
            .unwrap()
    };
    assert_eq!(ran(&a) + ran(&b), 9, "{} / {}", summary(&a), summary(&b));
    assert_eq!(cached(&a) + cached(&b), 9);
}

#[test]
fn manifests_list_instances_and_gc_keeps_what_is_referenced() {
    let dir = tempfile::tempdir().unwrap();
    let file = write_pipeline(dir.path(), "tiny", &tiny_study());
    assert!(mwm(dir.path(), &["run", &file, "--quiet"]).status.success());
    let m = mwm_pipe::table::Table::read_parquet(
        &dir.path().join("data/runs/tiny/checkpoints.parquet"),
    )
    .unwrap();
    // Matrix values keep their YAML types: the seed axis is an integer column.
    assert_eq!(
        m.column("seed").unwrap(),
        &mwm_pipe::table::Column::I64(vec![0, 0, 1, 1])
    );
    assert_eq!(
        m.strs("aux").unwrap(),
        &vec!["none", "faced_wall", "none", "faced_wall"]
    );
    for p in m.strs("checkpoints_path").unwrap() {
        let t = mwm_pipe::table::Table::read_parquet(Path::new(p)).unwrap();
        let mut u = t.u64s("update").unwrap().clone();
        u.dedup();
        assert_eq!(u, vec![0, 3]);
    }
    assert!(dir.path().join("reports/tiny/curves/fig04.png").is_file());
    assert!(dir.path().join("reports/tiny/curves/index.html").is_file());
    // A report expanded over an axis publishes one folder per instance.
    let per_aux = tiny_study()
        .replace("name: tiny", "name: tiny_aux")
        .replace(
            "  curves:\n    kind: report\n    inputs: [train]\n",
            "  curves:\n    kind: report\n    foreach: [aux]\n    inputs: [train]\n",
        );
    assert_ne!(per_aux, tiny_study());
    let per_aux_file = dir.path().join("per_aux.yaml");
    std::fs::write(&per_aux_file, per_aux).unwrap();
    assert!(mwm(
        dir.path(),
        &["run", per_aux_file.to_str().unwrap(), "--quiet"]
    )
    .status
    .success());
    for aux in ["none", "faced_wall"] {
        let index = dir
            .path()
            .join(format!("reports/tiny_aux/curves/aux={aux}/index.html"));
        let index = std::fs::read_to_string(index).unwrap();
        assert!(
            index.contains(&format!("train[seed=1,aux={aux}]")),
            "{index}"
        );
        assert!(
            !index.contains(if aux == "none" {
                "aux=faced_wall"
            } else {
                "aux=none"
            }),
            "{index}"
        );
    }
    let show = stdout(&mwm(dir.path(), &["show", &file, "train", "--paths"]));
    assert!(
        show.contains("train[seed=1,aux=faced_wall]\tseed=1,aux=faced_wall\t"),
        "{show}"
    );
    assert!(show.contains("curve.parquet"), "{show}");
    let schema = stdout(&mwm(
        dir.path(),
        &["show", &file, "checkpoints", "--schema"],
    ));
    assert!(
        schema.contains("table checkpoints.parquet\trequested_step: uint64, update: uint64, env_steps: uint64, param: string, shape: list<uint64>, values: list<float32>"),
        "{schema}"
    );

    // Another pipeline's entries are removed by gc over this file; this one's are kept.
    let other = dir.path().join("other.yaml");
    std::fs::write(
        &other,
        tiny_study()
            .replace("name: tiny", "name: other")
            .replace("total_steps: 1280", "total_steps: 640")
            // A 640-step run has updates 0 and 1 only: update 3 is refused when the file loads.
            .replace("updates: [0, 3]", "updates: [0, 1]"),
    )
    .unwrap();
    let o = mwm(
        dir.path(),
        &["run", other.to_str().unwrap(), "--quiet", "--only", "train"],
    );
    assert!(summary(&o).starts_with("4 ran"), "{}", summary(&o));
    let both = [file.as_str(), per_aux_file.to_str().unwrap()];
    let dry = stdout(&mwm(dir.path(), &["gc", both[0], both[1], "--dry-run"]));
    assert!(
        dry.ends_with("would remove 4 unreferenced entries; 11 referenced by 2 pipeline files\n"),
        "{dry}"
    );
    let done = stdout(&mwm(dir.path(), &["gc", both[0], both[1]]));
    assert!(done.contains("removed 4 unreferenced entries"), "{done}");
    let o = mwm(dir.path(), &["run", &file, "--quiet"]);
    assert!(
        summary(&o).starts_with("0 ran, 9 cached"),
        "{}",
        summary(&o)
    );
}

/// Every instance of each study file is an instance of pipelines/paper.yaml with the same id and
/// key (so the studies and the paper share every store entry), and paper.yaml adds only its
/// findings over all of them.
fn study_files_are_parts_of_the_paper(set: &[mwm_pipe::pipeline::Override]) {
    let load = |name: &str| {
        mwm_pipe::pipeline::load_file(
            &root().join("pipelines").join(name),
            set,
            &mwm_pipe::stages::REGISTRY,
        )
        .unwrap()
    };
    let ids = |p: &mwm_pipe::pipeline::Pipeline| -> std::collections::BTreeSet<(String, String)> {
        p.instances
            .iter()
            .map(|i| (i.id.clone(), i.key.clone()))
            .collect()
    };
    let paper = ids(&load("paper.yaml"));
    let mut union = std::collections::BTreeSet::new();
    for study in [
        "aux_tasks.yaml",
        "maze_variants.yaml",
        "batch_size.yaml",
        "width64.yaml",
    ] {
        let s = ids(&load(study));
        let missing: Vec<_> = s.difference(&paper).take(3).collect();
        assert!(
            missing.is_empty(),
            "{study} {set:?}: not in paper.yaml: {missing:?}"
        );
        union.extend(s);
    }
    let extra: Vec<_> = paper
        .difference(&union)
        .map(|(id, _)| id.as_str())
        .collect();
    assert_eq!(
        extra,
        ["findings"],
        "paper.yaml {set:?}: only the findings are its own"
    );
}

#[test]
fn shipped_pipelines_are_valid_and_expand_as_designed() {
    let q = mwm_pipe::pipeline::load_file(
        &root().join("pipelines/quickstart.yaml"),
        &[],
        &mwm_pipe::stages::REGISTRY,
    )
    .unwrap();
    assert_eq!(
        q.instances.len(),
        5 * 4 + 2 + 2 + 1 + 1,
        "train, checkpoint, rollouts, classify and representation × 4 cells, one model, \
         gradient-cosine on the 2 Faced Wall cells, one biology comparison, one report, findings"
    );
    let gradients: Vec<&str> = q
        .instances
        .iter()
        .filter(|i| q.stages[i.stage].name == "gradients")
        .map(|i| i.id.as_str())
        .collect();
    assert_eq!(
        gradients,
        [
            "gradients[seed=0,aux=faced_wall]",
            "gradients[seed=1,aux=faced_wall]"
        ],
        "`where` keeps the Faced Wall cells"
    );
    let kinds: std::collections::BTreeSet<&str> = q.stages.iter().map(|s| s.kind.kind()).collect();
    let all: std::collections::BTreeSet<&str> = mwm_pipe::stages::REGISTRY
        .kinds()
        .iter()
        .map(|k| k.kind())
        .collect();
    assert_eq!(kinds, all, "quickstart runs every stage kind");
    let s = mwm_pipe::pipeline::load_file(
        &root().join("pipelines/strategies.yaml"),
        &[],
        &mwm_pipe::stages::REGISTRY,
    )
    .unwrap();
    let report = s.instances.iter().find(|i| i.id == "report").unwrap();
    assert_eq!(
        report.inputs.len(),
        9 + 9,
        "3 seeds × 3 conditions, train and classify"
    );
    let l = mwm_pipe::pipeline::load_file(
        &root().join("pipelines/labelling.yaml"),
        &[],
        &mwm_pipe::stages::REGISTRY,
    )
    .unwrap();
    assert_eq!(
        l.instances.len(),
        3 * 6 * 3 + 3 * 3 * 3,
        "train, checkpoints, rollouts × 3 seeds of 6 conditions and of the 3 maze variants \
         labelled for corner tests"
    );
    let a = mwm_pipe::pipeline::load_file(
        &root().join("pipelines/aux_tasks.yaml"),
        &[],
        &mwm_pipe::stages::REGISTRY,
    )
    .unwrap();
    let trains = a
        .instances
        .iter()
        .filter(|i| a.stages[i.stage].name == "train")
        .count();
    assert_eq!(trains, 10 * 2 * 14);
    let inputs_of = |id: &str| {
        a.instances
            .iter()
            .find(|i| i.id == id)
            .unwrap()
            .inputs
            .len()
    };
    assert_eq!(
        inputs_of("report[batch=3200]"),
        140 + 140,
        "train and classify, fanned in over seeds and aux within one batch size"
    );
    assert_eq!(
        inputs_of("report[batch=1600]"),
        140 + 140 + 140 + 12 * 10 + 1,
        "… plus representations, the 12 single tasks' gradient cosines and the biology comparison"
    );
    assert_eq!(inputs_of("biology[batch=1600,aux=faced_wall]"), 10);
    study_files_are_parts_of_the_paper(&[]);
    study_files_are_parts_of_the_paper(&["matrix.seed={range: [0, 3]}".parse().unwrap()]);
    let synthetic = mwm_pipe::pipeline::load_file(
        &root().join("tests/pipelines/synthetic_10k.yaml"),
        &[],
        &mwm_pipe::stages::REGISTRY,
    )
    .unwrap();
    assert_eq!(synthetic.instances.len(), 10_000);
}

#[test]
fn kill_9_during_training_then_rerun_resumes_to_the_uninterrupted_tables() {
    let text = "name: killme\nstages:\n  train:\n    kind: train\n    params: {total_steps: 4e5, variant: 4_wall_colors, seed: 3}\n";
    let clean = tempfile::tempdir().unwrap();
    let file_a = write_pipeline(clean.path(), "tiny", text);
    assert!(mwm(clean.path(), &["run", &file_a, "--quiet"])
        .status
        .success());

    let dir = tempfile::tempdir().unwrap();
    let file = write_pipeline(dir.path(), "tiny", text);
    // A snapshot at every checkpoint update, however fast the machine trains.
    let mut child = cmd(
        dir.path(),
        &["run", &file, "--quiet", "--snapshot-every", "0"],
    )
    .spawn()
    .unwrap();
    let store = dir.path().join("data/store/train");
    let snapshot = || -> Option<PathBuf> {
        std::fs::read_dir(&store)
            .ok()?
            .flatten()
            .map(|e| e.path().join("snapshot.bin"))
            .find(|p| p.is_file())
    };
    let started = std::time::Instant::now();
    while snapshot().is_none() {
        assert!(started.elapsed().as_secs() < 60, "no snapshot appeared");
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run finished before it could be killed"
        );
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let entries: Vec<String> = std::fs::read_dir(&store)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| !n.starts_with('.'))
        .collect();
    assert!(
        entries.is_empty(),
        "no store entry after the kill: {entries:?}"
    );

    let o = mwm(dir.path(), &["run", &file, "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        summary(&o).starts_with("1 ran, 0 cached, 0 failed"),
        "{}",
        summary(&o)
    );
    let meta = |root: &Path| -> mwm_pipe::pipeline::store::Meta {
        let train = root.join("data/store/train");
        let key = std::fs::read_dir(&train)
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .find(|n| !n.starts_with('.'))
            .unwrap();
        serde_json::from_str(&std::fs::read_to_string(train.join(key).join("meta.json")).unwrap())
            .unwrap()
    };
    let (a, b) = (meta(clean.path()), meta(dir.path()));
    assert_eq!(a.key, b.key);
    assert_eq!(
        a.tables, b.tables,
        "identical table hashes after kill -9 and resume"
    );
    let leftovers: Vec<_> = std::fs::read_dir(&store)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with(".work-"))
        .collect();
    assert!(
        leftovers.is_empty(),
        "the work folder is removed once the instance is stored"
    );
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(400))]

    /// Any edit of a valid pipeline file gives a pipeline or an error, never a panic.
    #[test]
    fn mangled_pipeline_files_never_panic(cut in 0usize..2000, len in 0usize..40, insert in "[a-z{}\\[\\]:,$ \n'-]{0,12}") {
        let text = std::fs::read_to_string(root().join("pipelines/quickstart.yaml")).unwrap();
        let bytes: Vec<char> = text.chars().collect();
        let at = cut.min(bytes.len());
        let end = (at + len).min(bytes.len());
        let mangled: String = bytes[..at].iter().chain(insert.chars().collect::<Vec<_>>().iter()).chain(bytes[end..].iter()).collect();
        let _ = mwm_pipe::pipeline::spec::load(&mangled, "mangled.yaml", &[], &mwm_pipe::stages::REGISTRY);
    }
}

/// The report's note for one run (`curves: redrew …`), from stderr.
fn redraw_note(o: &Output) -> String {
    stderr(o)
        .lines()
        .find(|l| l.starts_with("curves: redrew"))
        .unwrap_or_default()
        .to_string()
}

#[test]
fn report_redraws_only_the_figures_whose_inputs_or_style_changed() {
    let dir = tempfile::tempdir().unwrap();
    let file = write_pipeline(dir.path(), "tiny", &tiny_study());
    let o = mwm(dir.path(), &["run", &file, "-j", "2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    // The tiny agents train 1,280 steps: too short for aux losses (drawn from 20k steps), and the
    // pipeline has no classify, gradient, representation or biology stage.
    let skipped = "9 skipped for want of data (fig03, fig05, fig07, fig11, fig12, fig13, fig14, fig15, fig16)";
    assert_eq!(
        redraw_note(&o),
        format!("curves: redrew fig01, fig02, fig04, fig08; 0 unchanged; {skipped}")
    );
    assert!(dir.path().join("reports/tiny/index.html").is_file());
    let page = std::fs::read_to_string(dir.path().join("reports/tiny/index.html")).unwrap();
    assert!(
        page.contains("<base href=\"curves/\">"),
        "the top page points its links into the stage folder"
    );
    assert!(
        page.contains("data:image/png;base64,"),
        "figures are embedded"
    );

    // Restyling one figure redraws it alone, and `report` runs nothing upstream.
    let style = "curves.figures={fig04: {width: 700, height: 420}}";
    let o = mwm(dir.path(), &["report", &file, "--set", style]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        redraw_note(&o),
        format!("curves: redrew fig04; 3 unchanged; {skipped}")
    );
    assert!(
        summary(&o).starts_with("1 ran, 0 cached, 0 failed"),
        "{}",
        summary(&o)
    );
    let png = std::fs::read(dir.path().join("reports/tiny/curves/fig04.png")).unwrap();
    assert_eq!(
        &png[16..24],
        &[0, 0, 2, 188, 0, 0, 1, 164],
        "IHDR says 700 × 420"
    );

    // Nothing changed: the report entry itself is cached.
    let o = mwm(dir.path(), &["report", &file, "--set", style]);
    assert!(
        summary(&o).starts_with("0 ran, 1 cached, 0 failed"),
        "{}",
        summary(&o)
    );
    assert_eq!(redraw_note(&o), "");

    // A training param: the agents retrain and only the figures reading them are redrawn.
    let o = mwm(
        dir.path(),
        &["run", &file, "--set", "train.lr=0.0003", "--set", style],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        redraw_note(&o),
        format!("curves: redrew fig04, fig08; 2 unchanged; {skipped}")
    );

    // Mid-study (seed 2 not trained yet): `report` draws from what exists and says so, on the
    // page too, and the finished study's report is a different entry.
    let o = mwm(
        dir.path(),
        &[
            "report",
            &file,
            "--set",
            "train.lr=0.0003",
            "--set",
            "matrix.seed=[0, 1, 2]",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("curves: drawing from the 4 of its 6 inputs that are computed"),
        "{}",
        stderr(&o)
    );
    assert!(
        summary(&o).starts_with("1 ran, 0 cached, 0 failed"),
        "{}",
        summary(&o)
    );
    let page = std::fs::read_to_string(dir.path().join("reports/tiny/curves/index.html")).unwrap();
    assert!(
        page.contains("drawn from: train: Control 2, FW 2"),
        "{page}"
    );

    // `report` does not train: with every input missing, the report is skipped and says so.
    let o = mwm(dir.path(), &["report", &file, "--set", "train.lr=0.0001"]);
    assert!(summary(&o).contains("1 skipped"), "{}", summary(&o));
    assert!(stderr(&o).contains("did not complete"), "{}", stderr(&o));

    // An unknown figure id is an error naming the param.
    let o = mwm(
        dir.path(),
        &[
            "report",
            &file,
            "--set",
            "curves.figures={fig99: {width: 1}}",
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("figures.fig99"), "{}", stderr(&o));
}

/// Every stored table's BLAKE3 by (kind, key), from the entries' meta.json.
fn table_hashes(data: &Path) -> BTreeMap<(String, String), Vec<(String, String)>> {
    let mut out = BTreeMap::new();
    for kind in std::fs::read_dir(data.join("store")).unwrap().flatten() {
        for entry in std::fs::read_dir(kind.path()).unwrap().flatten() {
            let Ok(text) = std::fs::read_to_string(entry.path().join("meta.json")) else {
                continue;
            };
            let meta: serde_json::Value = serde_json::from_str(&text).unwrap();
            let tables = meta["tables"]
                .as_array()
                .unwrap()
                .iter()
                .map(|t| {
                    (
                        t["name"].as_str().unwrap().to_string(),
                        t["blake3"].as_str().unwrap().to_string(),
                    )
                })
                .collect();
            out.insert(
                (
                    kind.file_name().to_string_lossy().into_owned(),
                    entry.file_name().to_string_lossy().into_owned(),
                ),
                tables,
            );
        }
    }
    out
}

#[test]
fn one_worker_and_two_in_other_folders_store_identical_tables() {
    // Every stage kind the report draws (tests/browser/pipeline.yaml), run with -j 1 in one folder
    // and -j 2 in another: the same keys, and every table byte-identical.
    let file = root().join("tests/browser/pipeline.yaml");
    let file = file.to_str().unwrap();
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    for (dir, jobs) in [(&a, "1"), (&b, "2")] {
        let o = mwm(dir.path(), &["run", file, "-j", jobs, "--quiet"]);
        assert!(o.status.success(), "-j {jobs}: {}", stderr(&o));
    }
    let (ha, hb) = (
        table_hashes(&a.path().join("data")),
        table_hashes(&b.path().join("data")),
    );
    let kinds: std::collections::BTreeSet<&str> = ha.keys().map(|(k, _)| k.as_str()).collect();
    assert!(kinds.len() >= 9, "{kinds:?}");
    assert!(ha.values().all(|t| !t.is_empty()));
    assert_eq!(ha, hb);
}
