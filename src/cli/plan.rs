//! `mwm-pipe plan`.

use super::pipeline::{
    calibration_cache, check_of, load_pipeline, registry, save_calibrations, statuses, PipelineArgs,
};
use anyhow::Result;
use mwm_pipe::pipeline::estimate;
use mwm_pipe::pipeline::exec::Dirs;
use mwm_pipe::pipeline::plan::Status;
use mwm_pipe::pipeline::resources::ExecutorKind;
use std::process::ExitCode;

/// Say what `run` would compute and why (cached / missing / stale with the reason).
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    pipeline: PipelineArgs,
    /// One JSON object instead of text.
    #[arg(long)]
    json: bool,
    /// Plan for this executor (default: the pipeline's `executor`, else local); slurm shows
    /// the job arrays `run` would submit.
    #[arg(long)]
    executor: Option<ExecutorKind>,
    /// Check stored entries by every file's BLAKE3 (reads the whole store entry) instead of by
    /// their sizes, so an entry edited in place shows as damaged.
    #[arg(long)]
    verify: bool,
    /// Time the kinds' calibrations again on this CPU instead of using data/calibration.json.
    #[arg(long)]
    recalibrate: bool,
}

pub fn run(args: Args, dirs: &Dirs) -> Result<ExitCode> {
    let json = args.json;
    let p = load_pipeline(&args.pipeline)?;
    let st = statuses(&p, dirs, check_of(args.verify));
    if args.executor.unwrap_or(p.executor.kind) == ExecutorKind::Slurm {
        return plan_slurm(&p, dirs, &st, json);
    }
    let count = |l: &str| st.iter().filter(|s| s.label() == l).count();
    let mut cache = calibration_cache(dirs, args.recalibrate);
    let mut rater = estimate::Rater::new(
        estimate::measured(&dirs.store, &registry()),
        &mut cache,
        registry(),
    );
    let estimate = estimate::estimate(&p, &st, &mut rater);
    let failures = std::mem::take(&mut rater.failures);
    save_calibrations(&mut cache, &failures);
    if json {
        let instances: Vec<serde_json::Value> = p
            .instances
            .iter()
            .zip(&st)
            .map(|(i, s)| {
                serde_json::json!({
                    "instance": i.id,
                    "stage": p.stages[i.stage].name,
                    "key": i.key,
                    "status": s.label(),
                    "reasons": match s {
                        Status::Stale(r) => r.clone(),
                        Status::Damaged(why) => vec![why.clone()],
                        _ => vec![],
                    },
                })
            })
            .collect();
        let est: Vec<serde_json::Value> = estimate
            .iter()
            .map(|e| {
                let sources: Vec<serde_json::Value> = e
                    .sources
                    .iter()
                    .map(|(class, s)| serde_json::json!({"class": class, "source": s.label(), "detail": s.describe()}))
                    .collect();
                serde_json::json!({"kind": e.kind, "instances": e.instances, "seconds": e.seconds, "longest_seconds": e.longest, "unestimated": e.unestimated, "sources": sources})
            })
            .collect();
        let v = serde_json::json!({
            "pipeline": p.name,
            "instances": instances,
            "totals": {"cached": count("cached"), "missing": count("missing"), "stale": count("stale"), "damaged": count("damaged")},
            "estimate": est,
            "cpu": cache.cpu(),
            "calibration_file": cache.path(),
        });
        println!("{v}");
    } else {
        let mut out = String::new();
        for (i, s) in p.instances.iter().zip(&st) {
            let why = match s {
                Status::Stale(r) => format!("  ({})", r.join("; ")),
                Status::Damaged(why) => format!("  ({why})"),
                _ => String::new(),
            };
            out.push_str(&format!("{:<8} {}{why}\n", s.label(), i.id));
        }
        print!("{out}");
        // The damaged count only when there is one: the line reads as before on a sound store.
        let damaged = match count("damaged") {
            0 => String::new(),
            n => format!(", {n} damaged (`mwm-pipe verify` lists them; `run` recomputes them)"),
        };
        println!(
            "{} instances: {} cached, {} missing, {} stale{damaged}",
            st.len(),
            count("cached"),
            count("missing"),
            count("stale")
        );
        print_estimate(&estimate, &cache);
    }
    Ok(ExitCode::SUCCESS)
}

/// The compute estimate under the plan: per kind with where its rates came from, then the total
/// and its share per core, then the CPU the calibrations are for.
fn print_estimate(
    estimate: &[estimate::KindEstimate],
    cache: &mwm_pipe::pipeline::calibrate::Cache,
) {
    use estimate::duration;
    if estimate.is_empty() {
        return;
    }
    println!(
        "compute estimate (seconds per unit of work from this store's history, else calibrated on this CPU):"
    );
    let width = estimate.iter().map(|e| e.kind.len()).max().unwrap_or(0);
    for e in estimate {
        let estimated = e.instances - e.unestimated;
        let time = if estimated > 0 {
            duration(e.seconds)
        } else {
            "—".to_string()
        };
        let mut why: Vec<String> = match e.sources.as_slice() {
            [(_, s)] => vec![s.describe()],
            many => many
                .iter()
                .map(|(class, s)| format!("{class}: {}", s.describe()))
                .collect(),
        };
        if e.unestimated > 0 {
            why.push(format!(
                "{} not estimated: never run on this store and no calibration",
                e.unestimated
            ));
        }
        let word = if e.instances == 1 {
            "instance "
        } else {
            "instances"
        };
        println!(
            "  {:<width$}  {:>6} {word}  {time:>12}  {}",
            e.kind,
            e.instances,
            why.join("; ")
        );
    }
    let total: f64 = estimate.iter().map(|e| e.seconds).sum();
    let unestimated: usize = estimate.iter().map(|e| e.unestimated).sum();
    let longest = estimate.iter().map(|e| e.longest).fold(0.0, f64::max);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let spread = total / cores as f64;
    let apart = match unestimated {
        0 => String::new(),
        1 => "; plus 1 instance not estimated".to_string(),
        n => format!("; plus {n} instances not estimated"),
    };
    if total <= 0.0 && unestimated > 0 {
        println!("  total not estimated: {unestimated} instances have no rate");
    } else if longest > spread {
        println!(
            "  total {} of instance time; ≈ {} with -j {cores}: the longest instance alone{apart}",
            duration(total),
            duration(longest)
        );
    } else {
        println!(
            "  total {} of instance time; ≈ {} with -j {cores} if the instances keep every core busy{apart}",
            duration(total),
            duration(spread)
        );
    }
    println!(
        "  this CPU: {} (calibrations cached in {})",
        cache.cpu(),
        cache.path().display()
    );
}

/// `plan --executor slurm`: the arrays `run` would submit, stage by stage.
fn plan_slurm(
    p: &mwm_pipe::pipeline::Pipeline,
    dirs: &Dirs,
    st: &[mwm_pipe::pipeline::plan::Status],
    json: bool,
) -> Result<ExitCode> {
    use mwm_pipe::pipeline::slurm;
    let queued = slurm::queued_instances(p, dirs).unwrap_or_else(|e| {
        eprintln!("warning: cannot read the queue ({e}); instances an earlier run submitted are counted as to submit");
        Default::default()
    });
    let todo: Vec<bool> = p
        .instances
        .iter()
        .zip(st)
        .map(|(i, s)| *s != Status::Cached && !queued.contains_key(&i.key))
        .collect();
    let arrays = slurm::plan_arrays(p, &todo);
    let settings = &p.executor.slurm;
    if json {
        let v = serde_json::json!({
            "pipeline": p.name,
            "arrays": arrays,
            "queued": p.instances.iter().filter_map(|i| queued.get(&i.key).map(|j| serde_json::json!({"instance": i.id, "job": j}))).collect::<Vec<_>>(),
            "cached": st.iter().filter(|s| **s == Status::Cached).count(),
            "max_jobs": settings.max_jobs,
        });
        println!("{v}");
        return Ok(ExitCode::SUCCESS);
    }
    for i in &p.instances {
        if let Some(j) = queued.get(&i.key) {
            println!("queued   {} (job {j})", i.id);
        }
    }
    for a in &arrays {
        let after = if a.after.is_empty() {
            "at once".to_string()
        } else {
            format!("once {} are stored", a.after.join(", "))
        };
        println!(
            "{:<16} sbatch --array={} {}  ({} instances, {} tasks; {after})",
            a.stage,
            a.array,
            a.sbatch.join(" "),
            a.instances,
            a.tasks
        );
    }
    let cached = st.iter().filter(|s| **s == Status::Cached).count();
    println!(
        "slurm: {} arrays, {} tasks, {} instances to submit; {} queued already, {cached} cached; at most {} tasks in the queue at once",
        arrays.len(),
        arrays.iter().map(|a| a.tasks).sum::<usize>(),
        arrays.iter().map(|a| a.instances).sum::<usize>(),
        queued.len(),
        settings.max_jobs
    );
    Ok(ExitCode::SUCCESS)
}
