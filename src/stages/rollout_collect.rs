//! `rollout-collect`: evaluation episodes of a `train` or `checkpoint` instance (§E.1, §F.2).
//!
//! For each selected checkpoint, the policy runs from every start of a start set (Appendix B.1's 100
//! evaluation starts by default) as one batch: observation normalisation frozen at the checkpoint's
//! statistics, hidden state zero at each start, arg-max actions (ties to the lowest index) unless
//! `actions: sample`, until the goal or the time limit. Poses are recorded cleanly (§F.2's allowed
//! variant): `t = 0` is the start pose, row `t` the pose after `t` actions, the goal-touching pose
//! included. Every row carries the first actor layer's 16 activations, so the representation stage
//! reuses this collector on its own start sets.

use super::common::{checkpoints_of, Checkpoints};
use super::{Calibration, Kind, ParamError, StageContext, StageError, StageOutput, TableDecl};
use crate::agent::evaluate::collect;
use crate::agent::policy::{ActionMode, Policy};
use crate::agent::BackendKind;
use crate::maze::starts::{read_csv, StartSet};
use crate::maze::Pose;
use crate::params::CheckpointSelection;
use crate::schemas::kind;
use crate::schemas::rollout_collect::{Episodes, Trajectories};
use crate::table::Table;

crate::params_struct! {
    /// Which checkpoints, from which starts, acting how.
    pub struct RolloutParams {
        #[flatten]
        pub selection: CheckpointSelection,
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
            selection: CheckpointSelection::default(),
            starts: StartSet::Evaluation.name().into(),
            starts_digest: None,
            actions: "deterministic".into(),
            seed: 0,
            backend: BackendKind::Native.name().into(),
        }
    }
}

impl RolloutParams {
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

impl Kind for RolloutCollect {
    type Params = RolloutParams;
    const KIND: &'static str = kind::ROLLOUT_COLLECT;
    const VERSION: u32 = 1;
    const ABOUT: &'static str =
        "evaluation episodes of checkpoints from fixed starts (default: the 100 of Appendix B.1, arg-max actions)";
    const INPUT_KINDS: &'static [&'static str] = &["train", "checkpoint"];

    fn normalize(mut p: RolloutParams) -> Result<RolloutParams, ParamError> {
        p.selection.check()?;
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
        super::common::check_against_inputs(&p.selection, inputs)
    }

    /// An instance costs about 16,000 env steps of width-16 training: the ratio of medians over a
    /// 2-core AMD EPYC's study store (107 instances: 15,729 steps; 2026-12-24).
    fn calibrate(_params: &Self::Params) -> Result<Calibration, StageError> {
        Ok(Calibration::Relative {
            kind: kind::TRAIN,
            units: 16_000.0,
        })
    }

    fn outputs() -> Vec<TableDecl> {
        vec![Trajectories::decl(), Episodes::decl()]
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
        } = checkpoints_of(input, &params.selection)?;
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
            let mut policy = Policy::from_rows(&ck.rows, &rms.rows, update, backend)
                .map_err(|e| StageError::caused_by(format!("{}: update {update}", input.id), e))?;
            // Sampling differs per checkpoint but is reproducible from (seed, update).
            let seed = params.seed ^ update.wrapping_mul(0x9E37_79B9_7F4A_7C15);
            let r = collect(&mut policy, env, &starts, params.mode(), seed);
            push_rollouts(&mut traj, &policy, &r);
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
            tables: vec![meta(traj.into_table()), meta(eps.into_table())],
            files: vec![],
            ..Default::default()
        })
    }
}

fn push_rollouts(traj: &mut Trajectories, policy: &Policy, r: &crate::agent::evaluate::Rollouts) {
    let n = r.t.len();
    traj.update.extend(std::iter::repeat_n(policy.update, n));
    traj.env_steps
        .extend(std::iter::repeat_n(policy.env_steps, n));
    traj.episode.extend(r.episode.iter().map(|&e| i64::from(e)));
    traj.t.extend(r.t.iter().map(|&t| i64::from(t)));
    traj.x.extend(&r.x);
    traj.y.extend(&r.y);
    traj.heading.extend(&r.heading);
    traj.action
        .extend(r.action.iter().map(|a| a.map(i64::from)));
    traj.reward.extend(&r.reward);
    traj.actor0.extend(r.actor0.iter().cloned());
}
