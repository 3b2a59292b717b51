//! `rollout-collect`: evaluation episodes of a `train` or `checkpoint` instance (§E.1, §F.2).
//!
//! For each selected checkpoint, the policy runs from every start of a start set (Appendix B.1's 100
//! evaluation starts by default) as one batch: observation normalisation frozen at the checkpoint's
//! statistics, hidden state zero at each start, arg-max actions (ties to the lowest index) unless
//! `actions: sample`, until the goal or the time limit. Poses are recorded cleanly (§F.2's allowed
//! variant): `t = 0` is the start pose, row `t` the pose after `t` actions, the goal-touching pose
//! included. Every row carries the first actor layer's 16 activations, so the representation stage
//! reuses this collector on its own start sets.

use super::checkpoint::{select, CheckpointParams};
use super::{InputInstance, Kind, ParamError, StageContext, StageError, StageOutput, TableDecl};
use crate::agent::params::TrainParams;
use crate::agent::policy::{ActionMode, Policy};
use crate::agent::ppo::PpoConfig;
use crate::agent::BackendKind;
use crate::analysis::rollouts::collect;
use crate::analysis::trajectory::PoseColumns;
use crate::maze::starts::{read_csv, StartSet};
use crate::maze::Pose;
use crate::params::opt_counts;
use crate::table::ColumnType::{Bool, ListF32, OptF64, OptI64, F64, I64, U64};
use crate::table::{Column, Table};

crate::params_struct! {
    /// Which checkpoints, from which starts, acting how.
    pub struct RolloutParams {
        /// Env steps: for each, the saved update nearest to it. Neither this nor `updates` = every
        /// checkpoint of a checkpoint input, or the paper's eight (§E.1) of a train input.
        #[serde(deserialize_with = "opt_counts")]
        pub steps: Option<Vec<u64>>,
        /// Update indices, each of which must have a checkpoint.
        #[serde(deserialize_with = "opt_counts")]
        pub updates: Option<Vec<u64>>,
        /// Start set: evaluation (Appendix B.1), representation_random (B.2), representation_rim
        /// (B.3), or the path of a CSV file `index,x,y,theta`.
        pub starts: String,
        /// BLAKE3 of a starts file, filled in by mwm-pipe so that editing the file changes the
        /// cache key (leave unset).
        pub starts_digest: Option<String>,
        /// deterministic (arg-max, ties to the lowest index, as the paper) or sample.
        pub actions: String,
        /// Seed of sampled actions (ignored when deterministic).
        pub seed: u64,
        /// native (hand-written, fast) or tch (libtorch; needs a build with the `tch` feature).
        pub backend: String,
    }
}

impl Default for RolloutParams {
    fn default() -> Self {
        RolloutParams {
            steps: None,
            updates: None,
            starts: StartSet::Evaluation.name().into(),
            starts_digest: None,
            actions: "deterministic".into(),
            seed: 0,
            backend: "native".into(),
        }
    }
}

impl RolloutParams {
    pub fn selection(&self) -> CheckpointParams {
        CheckpointParams {
            steps: self.steps.clone(),
            updates: self.updates.clone(),
        }
    }

    fn mode(&self) -> ActionMode {
        if self.actions == "sample" {
            ActionMode::Sample
        } else {
            ActionMode::Deterministic
        }
    }

    /// The start poses: a named set regenerated from its definition, or the file's.
    pub fn start_poses(&self) -> Result<Vec<Pose>, String> {
        match self.starts.parse::<StartSet>() {
            Ok(set) => Ok(set.generate()),
            Err(_) => read_csv(std::path::Path::new(&self.starts)).map_err(|e| e.to_string()),
        }
    }
}

pub struct RolloutCollect;

/// The train params a checkpoint table was made with (its `param.*` metadata).
pub fn train_params_of(table: &Table) -> Result<TrainParams, String> {
    let pairs: Vec<(String, String)> = table
        .metadata
        .iter()
        .filter_map(|(k, v)| Some((k.strip_prefix("param.")?.to_string(), v.clone())))
        .collect();
    if pairs.is_empty() {
        return Err("has no `param.*` metadata (not written by a train stage)".into());
    }
    TrainParams::from_pairs(&pairs)
        .map_err(|e| format!("its `param.*` metadata: `{}`: {}", e.param, e.message))
}

/// A train or checkpoint input's saved policies, and the updates a stage analyses.
pub struct Checkpoints {
    pub table: Table,
    pub obs_rms: Table,
    /// The run's training configuration (from the tables' `param.*` metadata).
    pub config: PpoConfig,
    pub updates: Vec<u64>,
}

/// Reads `input`'s checkpoints and picks the updates of `selection`: every checkpoint of a
/// checkpoint input unless `steps`/`updates` say otherwise, the paper's eight (§E.1) of a train
/// input.
pub fn checkpoints_of(
    input: &InputInstance,
    selection: &CheckpointParams,
) -> Result<Checkpoints, StageError> {
    let ck = input.table("checkpoints")?;
    let rms = input.table("obs_rms")?;
    let in_table = |e: crate::table::TableError| {
        StageError::caused_by(format!("{}: its checkpoint tables", input.id), e)
    };
    let train = train_params_of(&ck)
        .map_err(|e| StageError::new(format!("{}: checkpoints {e}", input.id)))?;
    let config = train
        .to_config()
        .map_err(|e| StageError::caused_by(format!("{}: its train params", input.id), e))?;
    let saved = rms.u64s("update").map_err(in_table)?.clone();
    let updates =
        if input.kind == "checkpoint" && selection.steps.is_none() && selection.updates.is_none() {
            let mut all = saved.clone();
            all.dedup();
            all
        } else {
            select(&saved, config.batch() as u64, selection)
                .map_err(|e| StageError::new(format!("{}: {e}", input.id)))?
                .1
        };
    Ok(Checkpoints {
        table: ck,
        obs_rms: rms,
        config,
        updates,
    })
}

impl Kind for RolloutCollect {
    type Params = RolloutParams;
    const KIND: &'static str = "rollout-collect";
    const VERSION: u32 = 1;
    const ABOUT: &'static str =
        "evaluation episodes of checkpoints from fixed starts (default: the 100 of Appendix B.1, arg-max actions)";
    const INPUT_KINDS: &'static [&'static str] = &["train", "checkpoint"];

    fn normalize(mut p: RolloutParams) -> Result<RolloutParams, ParamError> {
        <super::checkpoint::Checkpoint as Kind>::normalize(p.selection())?;
        if !["deterministic", "sample"].contains(&p.actions.as_str()) {
            return Err(ParamError {
                param: "actions".into(),
                message: format!("`{}` is not a way of acting", p.actions),
                hint: Some("deterministic or sample".into()),
            });
        }
        if p.backend.parse::<BackendKind>().is_err() {
            return Err(ParamError {
                param: "backend".into(),
                message: format!("unknown backend `{}`", p.backend),
                hint: Some("native or tch".into()),
            });
        }
        if p.actions == "deterministic" {
            p.seed = 0;
        }
        p.starts_digest = match p.starts.parse::<StartSet>() {
            Ok(_) => None,
            Err(_) => {
                let bytes = std::fs::read(&p.starts).map_err(|e| ParamError {
                    param: "starts".into(),
                    message: format!("`{}` is neither a start set nor a readable file: {e}", p.starts),
                    hint: Some("evaluation, representation_random, representation_rim, or a CSV `index,x,y,theta`".into()),
                })?;
                let poses = p.start_poses().map_err(|e| ParamError {
                    param: "starts".into(),
                    message: e,
                    hint: None,
                })?;
                if poses.is_empty() {
                    return Err(ParamError {
                        param: "starts".into(),
                        message: format!("{} holds no start", p.starts),
                        hint: None,
                    });
                }
                Some(blake3::hash(&bytes).to_hex().to_string())
            }
        };
        Ok(p)
    }

    fn seed(p: &RolloutParams) -> Option<u64> {
        (p.actions == "sample").then_some(p.seed)
    }

    fn check_inputs(
        p: &RolloutParams,
        inputs: &[(&str, &crate::pipeline::stage::Canonical)],
    ) -> Result<(), ParamError> {
        super::checkpoint::check_selection(&p.selection(), inputs)
    }

    fn outputs() -> Vec<TableDecl> {
        vec![
            TableDecl::new(
                "trajectories",
                &[
                    ("update", U64),
                    ("env_steps", U64),
                    ("episode", I64),
                    ("t", I64),
                    ("x", F64),
                    ("y", F64),
                    ("heading", F64),
                    ("action", OptI64),
                    ("reward", OptF64),
                    ("actor0", ListF32),
                ],
            ),
            TableDecl::new(
                "episodes",
                &[
                    ("update", U64),
                    ("env_steps", U64),
                    ("episode", I64),
                    ("start_x", F64),
                    ("start_y", F64),
                    ("start_heading", F64),
                    ("length", I64),
                    ("success", Bool),
                ],
            ),
        ]
    }

    fn run(
        &self,
        params: &RolloutParams,
        ctx: &mut StageContext,
    ) -> Result<StageOutput, StageError> {
        let [input] = ctx.inputs else {
            return Err(StageError::new(format!(
                "a rollout-collect instance reads exactly one train or checkpoint instance, got {}; give it the same `foreach` as its input stage",
                ctx.inputs.len()
            )));
        };
        let Checkpoints {
            table: ck,
            obs_rms: rms,
            config,
            updates,
        } = checkpoints_of(input, &params.selection())?;
        let starts = params
            .start_poses()
            .map_err(|e| StageError::new(format!("param `starts`: {e}")))?;
        let backend: BackendKind = params
            .backend
            .parse()
            .map_err(|e: String| StageError::new(format!("param `backend`: {e}")))?;
        let env = config.env_config();
        let mut traj = Trajectories::default();
        let mut eps = Episodes::default();
        for (i, &update) in updates.iter().enumerate() {
            ctx.progress.advance(
                i as u64,
                updates.len() as u64,
                &format!("checkpoint at update {update}"),
            );
            let mut policy = Policy::load(&ck, &rms, update, backend)
                .map_err(|e| StageError::caused_by(format!("{}: update {update}", input.id), e))?;
            // Sampling differs per checkpoint but is reproducible from (seed, update).
            let seed = params.seed ^ update.wrapping_mul(0x9E37_79B9_7F4A_7C15);
            let r = collect(&mut policy, env, &starts, params.mode(), seed);
            traj.push(&policy, &r);
            for (k, start) in starts.iter().enumerate() {
                eps.update.push(update);
                eps.env_steps.push(policy.env_steps);
                eps.episode.push(k as i64);
                eps.start_x.push(start.x);
                eps.start_y.push(start.y);
                eps.start_heading.push(start.theta);
                eps.length.push(i64::from(r.lengths[k]));
                eps.success.push(r.success[k]);
            }
        }
        let meta = |t: Table| {
            let mut t = t;
            t.metadata = ck.metadata.clone();
            t.with_meta("rollout.starts", params.starts.clone())
                .with_meta("rollout.actions", params.actions.clone())
        };
        Ok(StageOutput {
            tables: vec![meta(traj.table()), meta(eps.table())],
            files: vec![],
            ..Default::default()
        })
    }
}

#[derive(Default)]
struct Trajectories {
    update: Vec<u64>,
    env_steps: Vec<u64>,
    poses: PoseColumns,
    actor0: Vec<Vec<f32>>,
}

impl Trajectories {
    fn push(&mut self, policy: &Policy, r: &crate::analysis::rollouts::Rollouts) {
        let n = r.t.len();
        self.update.extend(std::iter::repeat_n(policy.update, n));
        self.env_steps
            .extend(std::iter::repeat_n(policy.env_steps, n));
        let p = &mut self.poses;
        p.episode.extend(r.episode.iter().map(|&e| i64::from(e)));
        p.t.extend(r.t.iter().map(|&t| i64::from(t)));
        p.x.extend(&r.x);
        p.y.extend(&r.y);
        p.heading.extend(&r.heading);
        p.action.extend(r.action.iter().map(|a| a.map(i64::from)));
        p.reward.extend(&r.reward);
        self.actor0.extend(r.actor0.iter().cloned());
    }

    fn table(self) -> Table {
        let head = Table::new("trajectories")
            .with("update", Column::U64(self.update))
            .with("env_steps", Column::U64(self.env_steps));
        self.poses
            .append_to(head)
            .with("actor0", Column::ListF32(self.actor0))
    }
}

#[derive(Default)]
struct Episodes {
    update: Vec<u64>,
    env_steps: Vec<u64>,
    episode: Vec<i64>,
    start_x: Vec<f64>,
    start_y: Vec<f64>,
    start_heading: Vec<f64>,
    length: Vec<i64>,
    success: Vec<bool>,
}

impl Episodes {
    fn table(self) -> Table {
        Table::new("episodes")
            .with("update", Column::U64(self.update))
            .with("env_steps", Column::U64(self.env_steps))
            .with("episode", Column::I64(self.episode))
            .with("start_x", Column::F64(self.start_x))
            .with("start_y", Column::F64(self.start_y))
            .with("start_heading", Column::F64(self.start_heading))
            .with("length", Column::I64(self.length))
            .with("success", Column::Bool(self.success))
    }
}
