//! The Slurm executor's parts that need no Slurm: the `executor:` section and scheduler fields of
//! `resources`, the arrays `plan --executor slurm` shows, and `mwm-pipe exec`, which computes
//! exactly the instances it is given. The executor itself runs against a real Slurm in
//! scripts/test-slurm.sh.

mod common;
use common::{cmd, text};
use mwm_pipe::pipeline::resources::ExecutorKind;
use mwm_pipe::pipeline::slurm::plan_arrays;
use std::path::{Path, PathBuf};
use std::process::Output;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

const SMALL: &str = "tests/pipelines/slurm/small.yaml";

/// [`cmd`] run to its end from the repository's root, where [`SMALL`] and its fixtures are.
fn mwm(dir: &Path, args: &[&str]) -> Output {
    cmd(dir, args)
        .current_dir(root())
        .output()
        .expect("run mwm-pipe")
}

fn small() -> mwm_pipe::pipeline::Pipeline {
    mwm_pipe::pipeline::load_file(&root().join(SMALL), &[], &mwm_pipe::stages::REGISTRY).unwrap()
}

#[test]
fn stage_resources_fall_back_to_the_kind_then_the_executor() {
    let p = small();
    assert_eq!(p.executor.kind, ExecutorKind::Local);
    let s = &p.executor.slurm;
    assert_eq!((s.array_limit, s.max_jobs, s.poll_seconds), (2, 3, 0.5));
    let stage = |n: &str| p.stages.iter().position(|s| s.name == n).unwrap();
    let model = p.slurm_resources(stage("model"));
    assert_eq!(model.time.as_deref(), Some("5:00"), "the stage's own");
    let rollouts = p.slurm_resources(stage("rollouts"));
    assert_eq!(rollouts.pack, Some(2), "the kind's");
    assert_eq!(rollouts.time.as_deref(), Some("10:00"), "the executor's");
    assert_eq!(rollouts.cpus, Some(1), "the stage's threads");
    assert_eq!(rollouts.partition, None);
}

#[test]
fn plan_shows_arrays_cut_by_the_queue_limit_and_packing() {
    let p = small();
    let arrays = plan_arrays(&p, &vec![true; p.instances.len()]);
    let train: Vec<_> = arrays.iter().filter(|a| a.stage == "train").collect();
    // 4 train instances, at most 3 tasks in the queue: an array of 3, then one of 1.
    assert_eq!(
        train.iter().map(|a| a.array.as_str()).collect::<Vec<_>>(),
        ["0-2%2", "0-0%2"]
    );
    assert!(train[0].sbatch.contains(&"--time=10:00".to_string()));
    let rollouts: Vec<_> = arrays.iter().filter(|a| a.stage == "rollouts").collect();
    assert_eq!(rollouts.len(), 1);
    assert_eq!(
        (rollouts[0].tasks, rollouts[0].instances),
        (2, 4),
        "2 per task"
    );
    assert_eq!(rollouts[0].after, ["checkpoints"]);
    let total: usize = arrays.iter().map(|a| a.instances).sum();
    assert_eq!(total, p.instances.len());
    // Nothing to do: no arrays.
    assert!(plan_arrays(&p, &vec![false; p.instances.len()]).is_empty());

    let dir = tempfile::tempdir().unwrap();
    let o = mwm(dir.path(), &["plan", SMALL, "--executor", "slurm"]);
    assert!(o.status.success(), "{}", text(&o));
    let out = text(&o);
    assert!(
        out.contains("train            sbatch --array=0-2%2 --time=10:00 --cpus-per-task=1  (3 instances, 3 tasks; at once)"),
        "{out}"
    );
    assert!(
        out.contains(
            "slurm: 9 arrays, 16 tasks, 18 instances to submit; 0 queued already, 0 cached"
        ),
        "{out}"
    );
}

#[test]
fn exec_computes_exactly_the_given_instance_and_refuses_a_changed_pipeline() {
    let dir = tempfile::tempdir().unwrap();
    let store = dir.path().join("data/store");
    let count = || {
        walk(&store)
            .iter()
            .filter(|p| p.ends_with("meta.json"))
            .count()
    };
    let o = mwm(dir.path(), &["exec", SMALL, "--instance", "model"]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(count(), 1, "only the model");
    let o = mwm(dir.path(), &["exec", SMALL, "--instance", "model"]);
    assert!(text(&o).contains("cached model"), "{}", text(&o));
    assert_eq!(count(), 1);
    // An input that is not stored: the instance fails, naming it; exit 1 fails a Slurm job.
    let ck = "checkpoints[seed=0,aux=none]";
    let o = mwm(dir.path(), &["exec", SMALL, "--instance", ck]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("an input is not usable"), "{}", text(&o));
    for id in ["train[seed=0,aux=none]", ck] {
        let o = mwm(dir.path(), &["exec", SMALL, "--instance", id]);
        assert!(o.status.success(), "{id}: {}", text(&o));
    }
    assert_eq!(count(), 3);
    let o = mwm(dir.path(), &["exec", SMALL, "--instance", "train[seed=9]"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o).contains("no instance `train[seed=9]`"),
        "{}",
        text(&o)
    );
    // A task list written for other keys (the file changed after submission) is refused.
    let list = dir.path().join("list.tasks");
    std::fs::write(&list, "[[\"model\",\"0123\"]]\n").unwrap();
    let o = mwm(
        dir.path(),
        &[
            "exec",
            SMALL,
            "--tasks",
            list.to_str().unwrap(),
            "--task",
            "0",
        ],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o).contains("was submitted with key 0123"),
        "{}",
        text(&o)
    );
    let o = mwm(
        dir.path(),
        &[
            "exec",
            SMALL,
            "--tasks",
            list.to_str().unwrap(),
            "--task",
            "1",
        ],
    );
    assert!(text(&o).contains("has 1 tasks, no task 1"), "{}", text(&o));
    assert_eq!(count(), 3);
}

fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut out = vec![];
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                out.extend(walk(&p));
            } else {
                out.push(p);
            }
        }
    }
    out
}
