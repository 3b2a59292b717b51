//! Replays reference traces (format of tests/fixtures/golden/README.md) through the environment and measures deviations.
//!
//! A trace file is JSON Lines, one episode per line: the variant, the fixed start, the initial
//! observation and aux vector, then per step the action and the state after it. Replay sets the start
//! exactly, applies the actions and compares every observation value, reward, done flag, pose, the
//! 13 auxiliary targets and the collision object.

use crate::maze::geometry::{Pose, Revision, ARENA_SIZE, MAX_GOAL_DIST, MAX_LEN, OBS_DIM};
use crate::maze::{Action, EnvConfig, MazeEnv, RewardShaping, Variant};
use serde::Deserialize;
use std::path::Path;

/// Default tolerance on every compared value.
pub const TOLERANCE: f64 = 1e-6;

/// The 13 auxiliary targets of the reference env's full task list, in the golden traces' order:
/// null, distance from start, AD E/N/W/S, GD, FW, LR E/N/W/S, QP.
pub fn reference_aux_vector(env: &MazeEnv) -> [f64; 13] {
    use crate::aux_tasks::{
        angle_distance, faced_wall, goal_distance, left_right, quadrant_position,
    };
    use crate::maze::Side::*;
    let Pose { x, y, theta } = env.pose();
    let dx = x - env.start_position()[0];
    let dy = y - env.start_position()[1];
    [
        0.0,
        (dx * dx + dy * dy).sqrt() / MAX_LEN,
        angle_distance(theta, East),
        angle_distance(theta, North),
        angle_distance(theta, West),
        angle_distance(theta, South),
        goal_distance(x, y),
        f64::from(faced_wall(theta)),
        f64::from(left_right(theta, East)),
        f64::from(left_right(theta, North)),
        f64::from(left_right(theta, West)),
        f64::from(left_right(theta, South)),
        f64::from(quadrant_position(x, y)),
    ]
}

/// A malformed trace, naming the file, the line (episode) and the field.
#[derive(Debug, thiserror::Error)]
pub enum TraceError {
    #[error("{path}: cannot read: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{path}:{line}:{column}: {}{message}", field_prefix(.field))]
    Json {
        path: String,
        line: usize,
        column: usize,
        field: String,
        message: String,
    },
    #[error("{path}:{line}: field `{field}`: {message}")]
    Invalid {
        path: String,
        line: usize,
        field: String,
        message: String,
    },
    #[error("{path}: no episodes (the file is empty)")]
    Empty { path: String },
}

fn field_prefix(field: &str) -> String {
    if field == "." {
        String::new()
    } else {
        format!("field `{field}`: ")
    }
}

#[derive(Debug, Deserialize)]
struct TraceStart {
    x: f64,
    y: f64,
    angle: f64,
}

#[derive(Debug, Deserialize)]
struct TraceInfo {
    auxiliary: Vec<f64>,
}

#[derive(Debug, Deserialize)]
struct TraceStep {
    action: i64,
    obs: Vec<f64>,
    reward: f64,
    done: bool,
    x: f64,
    y: f64,
    angle: f64,
    info: TraceInfo,
    #[serde(default)]
    collision: Option<String>,
}

#[derive(Debug, Default, Deserialize)]
struct TraceEnvKwargs {
    #[serde(default)]
    rew_structure: Option<String>,
    #[serde(default)]
    sub_goal_reward: Option<f64>,
}

#[derive(Debug, Deserialize)]
struct TraceEpisode {
    variant: String,
    #[serde(default)]
    env_kwargs: TraceEnvKwargs,
    start: TraceStart,
    initial_obs: Vec<f64>,
    initial_aux: Vec<f64>,
    steps: Vec<TraceStep>,
}

/// One validated episode of a trace file.
#[derive(Debug, Clone)]
pub struct Episode {
    /// 1-based line of the file.
    pub line: usize,
    pub variant: Variant,
    pub reward: RewardShaping,
    pub start: Pose,
    pub initial_obs: Vec<f64>,
    pub initial_aux: Vec<f64>,
    pub steps: Vec<Step>,
}

/// One recorded step: the action and the state after it.
#[derive(Debug, Clone)]
pub struct Step {
    pub action: Action,
    pub obs: Vec<f64>,
    pub reward: f64,
    pub done: bool,
    pub pose: Pose,
    pub aux: Vec<f64>,
    pub collision: Option<String>,
}

/// Number of auxiliary targets in the reference traces.
pub const TRACE_AUX_LEN: usize = 13;

/// Reads and validates every episode of a trace file.
pub fn read_trace_file(path: &Path) -> Result<Vec<Episode>, TraceError> {
    let p = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| TraceError::Io {
        path: p.clone(),
        source,
    })?;
    parse_trace(&text, &p)
}

/// Parses trace text; `origin` names the source in errors.
pub fn parse_trace(text: &str, origin: &str) -> Result<Vec<Episode>, TraceError> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let line_no = i + 1;
        let de = &mut serde_json::Deserializer::from_str(line);
        let raw: TraceEpisode = serde_path_to_error::deserialize(de).map_err(|e| {
            let field = e.path().to_string();
            let inner = e.into_inner();
            TraceError::Json {
                path: origin.to_string(),
                line: line_no,
                column: inner.column(),
                field,
                message: json_message(&inner),
            }
        })?;
        out.push(validate(raw, origin, line_no)?);
    }
    if out.is_empty() {
        return Err(TraceError::Empty {
            path: origin.to_string(),
        });
    }
    Ok(out)
}

/// serde_json's message without its own " at line L column C" suffix (we report the position ourselves).
fn json_message(e: &serde_json::Error) -> String {
    let msg = e.to_string();
    let hint = if e.is_eof() {
        " (the line is truncated)"
    } else {
        ""
    };
    let base = msg.split(" at line ").next().unwrap_or(&msg).to_string();
    format!("{base}{hint}")
}

fn validate(raw: TraceEpisode, origin: &str, line: usize) -> Result<Episode, TraceError> {
    let err = |field: String, message: String| TraceError::Invalid {
        path: origin.to_string(),
        line,
        field,
        message,
    };
    let variant: Variant = raw
        .variant
        .parse()
        .map_err(|e: crate::maze::arena::UnknownVariant| err("variant".into(), e.to_string()))?;
    let reward = match raw.env_kwargs.rew_structure.as_deref() {
        None | Some("goal") => RewardShaping::Goal,
        Some("dist") => RewardShaping::DistanceReward {
            scale: raw.env_kwargs.sub_goal_reward.unwrap_or(0.0015),
            normaliser: MAX_GOAL_DIST,
        },
        Some("explore") | Some("explorebonus") => RewardShaping::ExploreBonus {
            bonus: raw.env_kwargs.sub_goal_reward.unwrap_or(0.01),
        },
        Some(other) => {
            return Err(err(
                "env_kwargs.rew_structure".into(),
                format!("unsupported reward structure `{other}` (expected goal, dist or explore)"),
            ))
        }
    };
    for (v, name) in [(raw.start.x, "start.x"), (raw.start.y, "start.y")] {
        if !v.is_finite() || !(0.0..=ARENA_SIZE).contains(&v) {
            return Err(err(
                name.into(),
                format!("{v} is not a position inside the arena [0, 300]"),
            ));
        }
    }
    if !raw.start.angle.is_finite() {
        return Err(err(
            "start.angle".into(),
            format!("{} is not a finite heading", raw.start.angle),
        ));
    }
    check_len(&raw.initial_obs, OBS_DIM, "initial_obs")
        .map_err(|m| err("initial_obs".into(), m))?;
    check_len(&raw.initial_aux, TRACE_AUX_LEN, "initial_aux")
        .map_err(|m| err("initial_aux".into(), m))?;
    let mut steps = Vec::with_capacity(raw.steps.len());
    for (t, s) in raw.steps.into_iter().enumerate() {
        let action = u64::try_from(s.action)
            .ok()
            .and_then(Action::from_index)
            .ok_or_else(|| {
                err(
                    format!("steps[{t}].action"),
                    format!("{} is not an action 0…3", s.action),
                )
            })?;
        check_len(&s.obs, OBS_DIM, "obs").map_err(|m| err(format!("steps[{t}].obs"), m))?;
        check_len(&s.info.auxiliary, TRACE_AUX_LEN, "auxiliary")
            .map_err(|m| err(format!("steps[{t}].info.auxiliary"), m))?;
        steps.push(Step {
            action,
            obs: s.obs,
            reward: s.reward,
            done: s.done,
            pose: Pose {
                x: s.x,
                y: s.y,
                theta: s.angle,
            },
            aux: s.info.auxiliary,
            collision: s.collision,
        });
    }
    Ok(Episode {
        line,
        variant,
        reward,
        start: Pose {
            x: raw.start.x,
            y: raw.start.y,
            theta: raw.start.angle,
        },
        initial_obs: raw.initial_obs,
        initial_aux: raw.initial_aux,
        steps,
    })
}

fn check_len(v: &[f64], want: usize, what: &str) -> Result<(), String> {
    if v.len() != want {
        return Err(format!("{what} has {} values, expected {want}", v.len()));
    }
    Ok(())
}

/// How far one replayed episode is from its trace.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeReport {
    pub line: usize,
    pub variant: Variant,
    pub steps: usize,
    /// Largest absolute deviation per compared quantity.
    pub max_obs: f64,
    pub max_reward: f64,
    pub max_pose: f64,
    pub max_aux: f64,
    /// Steps (0 = the initial state) where something deviates by more than the tolerance, or where
    /// the done flag or the collision object differs.
    pub mismatches: usize,
    /// Description of the first mismatch.
    pub first_mismatch: Option<String>,
}

impl EpisodeReport {
    pub fn max_abs(&self) -> f64 {
        self.max_obs
            .max(self.max_reward)
            .max(self.max_pose)
            .max(self.max_aux)
    }
}

fn max_dev(a: &[f64], b: &[f64]) -> (f64, usize) {
    a.iter()
        .zip(b)
        .enumerate()
        .map(|(i, (x, y))| (deviation(*x, *y), i))
        .fold((0.0, 0), |acc, v| if v.0 > acc.0 { v } else { acc })
}

/// |a − b|, with two equal infinities deviating by 0 and a NaN by +∞.
fn deviation(a: f64, b: f64) -> f64 {
    if a == b {
        0.0
    } else {
        let d = (a - b).abs();
        if d.is_nan() {
            f64::INFINITY
        } else {
            d
        }
    }
}

/// The env a trace episode ran in, under the given code revision.
pub fn episode_config(ep: &Episode, revision: Revision) -> EnvConfig {
    let mut config = EnvConfig::new(ep.variant.layout());
    config.reward = ep.reward;
    config.revision = revision;
    config
}

/// Replays one episode and compares it with its trace.
pub fn replay_episode(ep: &Episode, revision: Revision, tolerance: f64) -> EpisodeReport {
    let mut env = MazeEnv::new(episode_config(ep, revision), 0);
    env.start_episode(ep.start);
    let mut report = EpisodeReport {
        line: ep.line,
        variant: ep.variant,
        steps: ep.steps.len(),
        max_obs: 0.0,
        max_reward: 0.0,
        max_pose: 0.0,
        max_aux: 0.0,
        mismatches: 0,
        first_mismatch: None,
    };
    let note = |report: &mut EpisodeReport, t: usize, what: String| {
        report.mismatches += 1;
        if report.first_mismatch.is_none() {
            report.first_mismatch = Some(format!("step {t}: {what}"));
        }
    };
    let (d_obs, i_obs) = max_dev(env.observation(), &ep.initial_obs);
    let (d_aux, i_aux) = max_dev(&reference_aux_vector(&env), &ep.initial_aux);
    report.max_obs = d_obs;
    report.max_aux = d_aux;
    if d_obs > tolerance || d_aux > tolerance {
        let what = if d_obs > tolerance {
            format!("obs[{i_obs}] differs by {d_obs:.3e}")
        } else {
            format!("aux[{i_aux}] differs by {d_aux:.3e}")
        };
        note(&mut report, 0, what);
    }
    for (i, s) in ep.steps.iter().enumerate() {
        let t = i + 1;
        let out = env.step(s.action);
        let pose = env.pose();
        let (d_obs, i_obs) = max_dev(env.observation(), &s.obs);
        let (d_aux, i_aux) = max_dev(&reference_aux_vector(&env), &s.aux);
        let d_reward = deviation(out.reward, s.reward);
        let d_pose = deviation(pose.x, s.pose.x)
            .max(deviation(pose.y, s.pose.y))
            .max(deviation(pose.theta, s.pose.theta));
        report.max_obs = report.max_obs.max(d_obs);
        report.max_aux = report.max_aux.max(d_aux);
        report.max_reward = report.max_reward.max(d_reward);
        report.max_pose = report.max_pose.max(d_pose);
        let ours = out.collision.map(|c| c.name().to_string());
        let what = if out.done != s.done {
            Some(format!(
                "done is {} but the trace says {}",
                out.done, s.done
            ))
        } else if ours != s.collision {
            Some(format!(
                "collision {ours:?} but the trace says {:?}",
                s.collision
            ))
        } else if d_obs > tolerance {
            Some(format!("obs[{i_obs}] differs by {d_obs:.3e}"))
        } else if d_aux > tolerance {
            Some(format!("aux[{i_aux}] differs by {d_aux:.3e}"))
        } else if d_reward > tolerance {
            Some(format!("reward {} vs {}", out.reward, s.reward))
        } else if d_pose > tolerance {
            Some(format!(
                "pose ({}, {}, {}) vs ({}, {}, {})",
                pose.x, pose.y, pose.theta, s.pose.x, s.pose.y, s.pose.theta
            ))
        } else {
            None
        };
        if let Some(what) = what {
            note(&mut report, t, what);
        }
    }
    report
}
