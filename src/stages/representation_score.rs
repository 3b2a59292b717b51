//! `representation-score`: how the first actor layer's 16 units represent place and heading (§I),
//! per checkpoint of a `train` or `checkpoint` input.
//!
//! For each selected checkpoint the evaluation collector of `rollout-collect` runs the deterministic
//! policy from the 116 rim starts and the 100 random starts (Appendix B.2/B.3); their activations
//! give spatial maps (by default made per set and averaged, as the original code did) and
//! direction maps (by default from all steps pooled); each unit is scored (docs/representation.md). An optional `classify` input of the same
//! agent adds, per checkpoint, the share of evaluation episodes it classified `direct`, which is
//! what Figs. 13C/14C correlate with the scores.

use crate::schemas::classify::Fractions;
use crate::schemas::kind;
use crate::schemas::representation_score::{AgentScores, Maps, Scores};
use super::common::{checkpoints_of, Checkpoints};
use super::{Calibration, Kind, ParamError, StageContext, StageError, StageOutput, TableDecl};
use crate::agent::evaluate::{collect, Rollouts};
use crate::agent::policy::{ActionMode, Policy};
use crate::agent::BackendKind;
use crate::analysis::activations::{MapColumns, ScoreColumns};
use crate::analysis::representation::{
    score_units, MapNames, MapOptionError, MapOptions, Samples, UnitScores,
};
use crate::maze::starts::StartSet;
use crate::params::{bad, CheckpointSelection};
use crate::table::Table;
use std::collections::BTreeMap;

crate::params_struct! {
    /// Which checkpoints, from which starts, and how maps are made.
    pub struct RepresentationParams {
        #[flatten]
        pub selection: CheckpointSelection,
        /// Start sets, each run once per checkpoint: representation_rim (Appendix B.3, 116) and
        /// representation_random (B.2, 100), or evaluation (B.1).
        pub sets: Vec<String>,
        /// How the sets' spatial maps become one: average (each set's map made separately, then
        /// averaged: what the original code did, §I.2) or pooled (all sets' steps in one map, as
        /// the paper's text describes).
        pub combine: String,
        /// weighted (Σzg/Σg, the paper's maps) or literal ((1/N)Σzg, the printed formula).
        pub spatial_map: String,
        /// gaussian_truncated (e^(−d²/(2σ²)) over the samples where it exceeds 0.1, 0 where none
        /// does: the script that computed the paper's heatmaps, σ = 10) or exponential (e^(−d/σ)
        /// over every sample: §I.2's text, σ = 20).
        pub spatial_kernel: String,
        /// σ of the spatial kernel in arena units; null = the kernel's own (10 or 20). A σ equal
        /// to the kernel's own is written as null (one key per computation).
        pub spatial_sigma: Option<f64>,
        /// smoothed (§I.4: angle-sorted Gaussian smoothing, σ = 3 samples) or kernel.
        pub direction_map: String,
        /// σ of the direction kernel in radians (with `direction_map: kernel`).
        pub direction_sigma: f64,
        /// How the sets' direction maps become one: pooled (all steps in one map, as the paper's
        /// text describes; the original's code for it is not in its repositories) or average.
        pub direction_combine: String,
        /// clean (each activation with the pose it was computed at) or post_step (with the pose
        /// after that step's action: the original code's off-by-one, §I.1).
        pub pairing: String,
        /// native (hand-written, fast) or tch (libtorch; needs a build with the `tch` feature).
        pub backend: String,
    }
}

impl Default for RepresentationParams {
    fn default() -> Self {
        let names = MapNames::default();
        RepresentationParams {
            selection: CheckpointSelection::default(),
            sets: vec![
                StartSet::RepresentationRim.name().into(),
                StartSet::RepresentationRandom.name().into(),
            ],
            combine: names.combine.into(),
            spatial_map: names.spatial_map.into(),
            spatial_kernel: names.spatial_kernel.into(),
            spatial_sigma: names.spatial_sigma,
            direction_map: names.direction_map.into(),
            direction_sigma: names.direction_sigma,
            direction_combine: names.direction_combine.into(),
            pairing: "clean".into(),
            backend: BackendKind::Native.name().into(),
        }
    }
}

impl RepresentationParams {
    fn options(&self) -> Result<MapOptions, MapOptionError> {
        MapOptions::parse(&MapNames {
            spatial_map: &self.spatial_map,
            spatial_kernel: &self.spatial_kernel,
            spatial_sigma: self.spatial_sigma,
            combine: &self.combine,
            direction_map: &self.direction_map,
            direction_sigma: self.direction_sigma,
            direction_combine: &self.direction_combine,
        })
    }
}

/// The samples of one start set's rollouts: the steps at which the agent acted (one per action),
/// each activation paired with the pose it was computed at (`clean`) or the pose after the action
/// (`post_step`).
pub fn samples_of(r: &Rollouts, post_step: bool) -> Samples {
    let width = r.actor0.first().map_or(0, Vec::len);
    let mut s = Samples {
        units: vec![Vec::new(); width],
        ..Samples::default()
    };
    let mut row = 0;
    for &len in &r.lengths {
        let len = len as usize;
        for k in 0..len {
            let pose = row + k + usize::from(post_step);
            s.x.push(r.x[pose]);
            s.y.push(r.y[pose]);
            s.heading.push(r.heading[pose]);
            for (u, z) in s.units.iter_mut().enumerate() {
                z.push(f64::from(r.actor0[row + k][u]));
            }
        }
        row += len + 1;
    }
    s
}

pub struct RepresentationScore;

impl Kind for RepresentationScore {
    type Params = RepresentationParams;
    const KIND: &'static str = kind::REPRESENTATION_SCORE;
    const VERSION: u32 = 2;
    const ABOUT: &'static str =
        "spatial and direction scores of the first actor layer's units (§I), per checkpoint";
    const INPUT_KINDS: &'static [&'static str] = &["train", "checkpoint", "classify"];

    fn normalize(p: RepresentationParams) -> Result<RepresentationParams, ParamError> {
        p.selection.check()?;
        if p.sets.is_empty() {
            return Err(bad(
                "sets",
                "no start set".into(),
                "e.g. [representation_rim, representation_random]",
            ));
        }
        for set in &p.sets {
            set.parse::<StartSet>().map_err(|_| {
                bad(
                    "sets",
                    format!("`{set}` is not a start set"),
                    "representation_rim, representation_random or evaluation",
                )
            })?;
        }
        if !["clean", "post_step"].contains(&p.pairing.as_str()) {
            return Err(bad(
                "pairing",
                format!("`{}` is not a pairing", p.pairing),
                "clean or post_step",
            ));
        }
        let options = p.options().map_err(|e| {
            bad(
                e.param,
                e.message,
                "spatial_map: weighted | literal; spatial_kernel: gaussian_truncated | exponential; spatial_sigma: > 0 or null; combine, direction_combine: average | pooled; direction_map: smoothed | kernel",
            )
        })?;
        if p.backend.parse::<BackendKind>().is_err() {
            return Err(bad(
                "backend",
                format!("unknown backend `{}`", p.backend),
                "native or tch",
            ));
        }
        let mut p = p;
        if p.direction_map != "kernel" {
            p.direction_sigma = 0.2;
        }
        if p.spatial_sigma == Some(options.kernel.own_sigma()) {
            p.spatial_sigma = None;
        }
        Ok(p)
    }

    fn check_inputs(
        p: &RepresentationParams,
        inputs: &[(&str, &crate::pipeline::stage::Canonical)],
    ) -> Result<(), ParamError> {
        super::common::check_against_inputs(&p.selection, inputs)
    }

    /// An instance costs about 70,000 env steps of width-16 training: the ratio of medians over a
    /// 2-core AMD EPYC's study store (42 instances: 70,745 steps; 2026-12-24).
    fn calibrate(_params: &Self::Params) -> Result<Calibration, StageError> {
        Ok(Calibration::Relative {
            kind: kind::TRAIN,
            units: 70_000.0,
        })
    }

    fn outputs() -> Vec<TableDecl> {
        vec![Maps::decl(), Scores::decl(), AgentScores::decl()]
    }

    fn run(
        &self,
        params: &RepresentationParams,
        ctx: &mut StageContext,
    ) -> Result<StageOutput, StageError> {
        let (classified, policies): (Vec<_>, Vec<_>) =
            ctx.inputs.iter().partition(|i| i.kind == kind::CLASSIFY);
        let ([input], rest @ ([] | [_])) = (policies.as_slice(), classified.as_slice()) else {
            return Err(StageError::new(format!(
                "a representation-score instance reads one train or checkpoint instance and at most one classify instance of the same agent, got {} and {}; give it the same `foreach` as its inputs",
                policies.len(),
                classified.len()
            )));
        };
        let direct = match rest {
            [c] => Some(direct_fractions(&c.read::<Fractions>()?.rows)),
            _ => None,
        };
        let options = params
            .options()
            .map_err(|e| StageError::new(format!("param `{}`: {e}", e.param)))?;
        let backend: BackendKind = params
            .backend
            .parse()
            .map_err(|e: String| StageError::new(format!("param `backend`: {e}")))?;
        let sets: Vec<StartSet> = params
            .sets
            .iter()
            .map(|s| s.parse())
            .collect::<Result<_, _>>()
            .map_err(|e: String| StageError::new(format!("param `sets`: {e}")))?;
        let starts: Vec<_> = sets.iter().map(|s| s.generate()).collect();
        let Checkpoints {
            table: ck,
            obs_rms: rms,
            config,
            updates,
        } = checkpoints_of(input, &params.selection)?;
        let env = config.env_config();
        let post_step = params.pairing == "post_step";
        let (mut maps, mut units) = (MapColumns::default(), ScoreColumns::default());
        let (mut map_update, mut unit_update) = (Vec::new(), Vec::new());
        let mut agent = AgentScores::default();
        for (i, &update) in updates.iter().enumerate() {
            ctx.progress.advance(
                i as u64,
                updates.len() as u64,
                &format!("checkpoint at update {update}"),
            );
            let mut policy = Policy::from_rows(&ck.rows, &rms.rows, update, backend)
                .map_err(|e| StageError::caused_by(format!("{}: update {update}", input.id), e))?;
            let samples: Vec<Samples> = starts
                .iter()
                .map(|s| {
                    let r = collect(&mut policy, env, s, ActionMode::Deterministic, 0);
                    samples_of(&r, post_step)
                })
                .collect();
            let scored = score_units(&samples, options);
            let steps = policy.env_steps;
            for (u, (m, s)) in scored.iter().enumerate() {
                let rows = maps.push(u as i64, m);
                map_update.extend(std::iter::repeat_n((update, steps), rows));
                units.push(u as i64, s);
                unit_update.push((update, steps));
            }
            let s: Vec<UnitScores> = scored.iter().map(|(_, s)| *s).collect();
            agent.push(
                update,
                steps,
                &s,
                direct.as_ref().and_then(|d| d.get(&update).copied()),
            );
        }
        let (update, env_steps) = map_update.into_iter().unzip();
        let maps = Maps {
            update,
            env_steps,
            unit: maps.unit,
            kind: maps.kind,
            cell: maps.cell,
            value: maps.value,
        };
        let (update, env_steps) = unit_update.into_iter().unzip();
        let units = Scores {
            update,
            env_steps,
            unit: units.unit,
            spatial_score: units.spatial_score,
            direction_score: units.direction_score,
            spatial_info: units.spatial_info,
            mvl: units.mvl,
        };
        let meta = |t: Table| {
            let mut t = t;
            t.metadata = ck.metadata.clone();
            t.with_meta("representation.sets", params.sets.join(","))
                .with_meta("representation.combine", params.combine.clone())
                .with_meta("representation.spatial_kernel", options.kernel.to_string())
                .with_meta(
                    "representation.direction_combine",
                    params.direction_combine.clone(),
                )
                .with_meta("representation.pairing", params.pairing.clone())
        };
        Ok(StageOutput {
            tables: vec![
                meta(maps.into_table()),
                meta(units.into_table()),
                meta(agent.into_table()),
            ],
            files: vec![],
            ..Default::default()
        })
    }
}

/// Per update, the fraction of episodes a classify instance labelled `direct`.
fn direct_fractions(fractions: &Fractions) -> BTreeMap<u64, f64> {
    fractions
        .update
        .iter()
        .zip(&fractions.class)
        .zip(&fractions.fraction)
        .filter(|((_, c), _)| c.as_str() == "direct")
        .map(|((&u, _), &f)| (u, f))
        .collect()
}

impl AgentScores {
    fn push(&mut self, update: u64, env_steps: u64, s: &[UnitScores], direct: Option<f64>) {
        self.update.push(update);
        self.env_steps.push(env_steps);
        let n = s.len().max(1) as f64;
        let mean = |f: fn(&UnitScores) -> f64| s.iter().map(f).sum::<f64>() / n;
        self.spatial_score.push(mean(|u| u.spatial_score));
        self.direction_score.push(mean(|u| u.direction_score));
        self.spatial_info.push(mean(|u| u.spatial_info));
        self.mvl.push(mean(|u| u.mvl));
        self.direct_fraction.push(direct);
    }
}
