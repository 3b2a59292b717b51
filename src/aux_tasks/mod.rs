//! The auxiliary tasks of the paper (§B): one definition each — its name, its target, its head, or
//! its reward shaping. Every property of a task is a table row or a match with no wildcard, so a new
//! task is completed by the compiler (docs/extending.md walks through one).
//!
//! Supervised targets describe the *post-action* state (§B.1); the environment computes them after
//! every step. Terminal prediction needs the running mean episode length of all envs, so its target is
//! produced by the batched environment ([`crate::envs::BatchedEnv`]).

use crate::maze::geometry::{heading_0_2pi, ARENA_CENTRE, GOAL_CENTRE, MAX_LEN};
use crate::maze::{Pose, RewardShaping, Side};
use std::f64::consts::PI;
use std::fmt;
use std::str::FromStr;

/// One auxiliary task. A paper condition is a list of these (e.g. AD (N/E) = AD (E) + AD (N)).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum AuxTask {
    /// GD: distance to the goal centre / MAX_LEN.
    GoalDistance,
    /// AD: shortest angular distance from the heading to facing a wall, / π.
    AngleDistance(Side),
    /// TP: elapsed steps / running mean episode length (§B.2 notes).
    TerminalPrediction,
    /// LR: is a left (1) or right (0) turn the shorter way to face a wall.
    LeftRight(Side),
    /// FW: heading quadrant with cardinal boundaries (the code's definition, §B.2).
    FacedWall,
    /// QP: which quarter of the arena the agent is in.
    QuadrantPosition,
    /// RD: reward shaping by closeness to the goal.
    DistanceReward,
    /// RE: reward for each new 60×60 cell visited in an episode.
    ExploreBonus,
}

/// How a task is trained.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AuxKind {
    /// A linear head regressed with ½·MSE.
    Numeric,
    /// A softmax head over `classes` labels.
    Categorical { classes: usize },
    /// No head: the task changes the environment's reward.
    Reward,
}

/// Declares every task's name and abbreviation in one table: from it come [`AuxTask::ALL`] (its
/// length counted from the table) and the two matches with no wildcard, so a new task, or a new
/// side of one, does not compile until it has a row.
macro_rules! task_table {
    ($($task:ident $(($side:ident))? => $name:literal, $abbreviation:literal;)+) => {
        impl AuxTask {
            /// Every task, in the table's order (the order error messages list them in).
            pub const ALL: [AuxTask; [$($name),+].len()] = [$(AuxTask::$task $((Side::$side))?),+];

            /// Name used in pipeline files and tables (paper vocabulary).
            pub fn name(self) -> &'static str {
                match self {
                    $(AuxTask::$task $((Side::$side))? => $name,)+
                }
            }

            /// The paper's abbreviation (figure legends).
            pub fn abbreviation(self) -> &'static str {
                match self {
                    $(AuxTask::$task $((Side::$side))? => $abbreviation,)+
                }
            }
        }
    };
}

task_table! {
    GoalDistance => "goal_distance", "GD";
    AngleDistance(East) => "angle_distance_e", "AD (E)";
    AngleDistance(North) => "angle_distance_n", "AD (N)";
    TerminalPrediction => "terminal_prediction", "TP";
    LeftRight(East) => "left_right_e", "LR (E)";
    LeftRight(North) => "left_right_n", "LR (N)";
    FacedWall => "faced_wall", "FW";
    QuadrantPosition => "quadrant_position", "QP";
    DistanceReward => "distance_reward", "RD";
    ExploreBonus => "explore_bonus", "RE";
    AngleDistance(West) => "angle_distance_w", "AD (W)";
    AngleDistance(South) => "angle_distance_s", "AD (S)";
    LeftRight(West) => "left_right_w", "LR (W)";
    LeftRight(South) => "left_right_s", "LR (S)";
}

impl AuxTask {
    pub fn kind(self) -> AuxKind {
        match self {
            AuxTask::GoalDistance | AuxTask::AngleDistance(_) | AuxTask::TerminalPrediction => {
                AuxKind::Numeric
            }
            AuxTask::LeftRight(_) => AuxKind::Categorical { classes: 2 },
            AuxTask::FacedWall | AuxTask::QuadrantPosition => AuxKind::Categorical { classes: 4 },
            AuxTask::DistanceReward | AuxTask::ExploreBonus => AuxKind::Reward,
        }
    }

    /// The reward shaping of a reward task (the environment computes it, §B.3); `None` for a
    /// supervised task, which leaves the reward alone.
    pub fn shaping(self) -> Option<RewardShaping> {
        match self {
            AuxTask::DistanceReward => Some(RewardShaping::PAPER_DISTANCE),
            AuxTask::ExploreBonus => Some(RewardShaping::PAPER_EXPLORE),
            AuxTask::GoalDistance
            | AuxTask::AngleDistance(_)
            | AuxTask::TerminalPrediction
            | AuxTask::LeftRight(_)
            | AuxTask::FacedWall
            | AuxTask::QuadrantPosition => None,
        }
    }

    /// The target of a supervised task at a post-action pose; `None` for TP (batched env) and reward tasks.
    pub fn target(self, pose: &Pose) -> Option<f64> {
        match self {
            AuxTask::GoalDistance => Some(goal_distance(pose.x, pose.y)),
            AuxTask::AngleDistance(s) => Some(angle_distance(pose.theta, s)),
            AuxTask::LeftRight(s) => Some(f64::from(left_right(pose.theta, s))),
            AuxTask::FacedWall => Some(f64::from(faced_wall(pose.theta))),
            AuxTask::QuadrantPosition => Some(f64::from(quadrant_position(pose.x, pose.y))),
            AuxTask::TerminalPrediction | AuxTask::DistanceReward | AuxTask::ExploreBonus => None,
        }
    }
}

impl fmt::Display for AuxTask {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Error for an auxiliary task name that is not known.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "unknown auxiliary task `{0}`; expected `none` or `+`-joined names among: {names} (or the \
     reference config names goaldist, wall0, wall01, catfacewall, catfacequad, rewexplore, …)",
    names = AuxTask::ALL.map(AuxTask::name).join(", ")
)]
pub struct UnknownAuxTask(pub String);

impl FromStr for AuxTask {
    type Err = UnknownAuxTask;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let t = s.trim();
        AuxTask::ALL
            .into_iter()
            .find(|task| task.name() == t || task.abbreviation().eq_ignore_ascii_case(t))
            .ok_or_else(|| UnknownAuxTask(s.to_string()))
    }
}

/// The reward shaping a condition's tasks ask for: its reward task's ([`AuxTask::shaping`]), else
/// the goal reward. At most one reward task applies per condition; the run's configuration
/// (`PpoConfig::validate`) refuses more.
pub fn reward_shaping(tasks: &[AuxTask]) -> RewardShaping {
    tasks
        .iter()
        .find_map(|t| t.shaping())
        .unwrap_or(RewardShaping::Goal)
}

/// A condition's tasks as the `aux` parameter holds them: read from any spelling
/// [`parse_condition`] takes, written as `none` or the `+`-joined task names, so equal conditions
/// give equal cache keys.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct AuxTasks(pub Vec<AuxTask>);

impl fmt::Display for AuxTasks {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.0.is_empty() {
            return f.write_str("none");
        }
        let names: Vec<&str> = self.0.iter().map(|t| t.name()).collect();
        f.write_str(&names.join("+"))
    }
}

impl serde::Serialize for AuxTasks {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> serde::Deserialize<'de> for AuxTasks {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let text = <String as serde::Deserialize>::deserialize(d)?;
        parse_condition(&text)
            .map(AuxTasks)
            .map_err(serde::de::Error::custom)
    }
}

impl crate::params::ParamType for AuxTasks {
    fn name() -> String {
        <String as crate::params::ParamType>::name()
    }
}

/// Parses a condition: `none`, a `+`-joined list of task names (`faced_wall+quadrant_position`), or a
/// reference config name (`wall01`, `catfacequad`, `rewdistscale0015`, …).
pub fn parse_condition(s: &str) -> Result<Vec<AuxTask>, UnknownAuxTask> {
    use AuxTask::*;
    let t = s.trim();
    let reference = match t {
        "none" | "control" | "" => Some(vec![]),
        "goaldist" => Some(vec![GoalDistance]),
        "wall0" => Some(vec![AngleDistance(Side::East)]),
        "wall1" => Some(vec![AngleDistance(Side::North)]),
        "wall01" => Some(vec![AngleDistance(Side::East), AngleDistance(Side::North)]),
        "terminal" => Some(vec![TerminalPrediction]),
        "catwall0" => Some(vec![LeftRight(Side::East)]),
        "catwall1" => Some(vec![LeftRight(Side::North)]),
        "catwall01" => Some(vec![LeftRight(Side::East), LeftRight(Side::North)]),
        "catfacewall" => Some(vec![FacedWall]),
        "catquad" => Some(vec![QuadrantPosition]),
        "catfacequad" => Some(vec![FacedWall, QuadrantPosition]),
        "rewdistscale0015" => Some(vec![DistanceReward]),
        "rewexplore" => Some(vec![ExploreBonus]),
        _ => None,
    };
    if let Some(tasks) = reference {
        return Ok(tasks);
    }
    let mut tasks = Vec::new();
    for part in t.split('+') {
        let task: AuxTask = part.parse().map_err(|_| UnknownAuxTask(s.to_string()))?;
        if !tasks.contains(&task) {
            tasks.push(task);
        }
    }
    Ok(tasks)
}

/// Angle of the direction that faces `side` (the reference maps South, arg 3, to −π/2).
pub fn facing_angle(side: Side) -> f64 {
    match side {
        Side::East => 0.0,
        Side::North => PI / 2.0,
        Side::West => PI,
        Side::South => -PI / 2.0,
    }
}

/// GD target: `‖p − (250, 70)‖ / MAX_LEN`.
pub fn goal_distance(x: f64, y: f64) -> f64 {
    let dx = x - GOAL_CENTRE[0];
    let dy = y - GOAL_CENTRE[1];
    (dx * dx + dy * dy).sqrt() / MAX_LEN
}

/// AD target: `min(|w − θ′|, |w + 2π − θ′|) / π` with `θ′ = (θ + 2π) mod 2π`.
pub fn angle_distance(theta: f64, side: Side) -> f64 {
    let t = heading_0_2pi(theta);
    let w = facing_angle(side);
    (w - t).abs().min((w + 2.0 * PI - t).abs()) / PI
}

/// LR label: 0 if turning right (clockwise) is the shorter way to face `side`, else 1 (ties → 1).
pub fn left_right(theta: f64, side: Side) -> u8 {
    let t = heading_0_2pi(theta);
    let mut left = facing_angle(side) - t;
    if left < 0.0 {
        left += 2.0 * PI;
    }
    let right = 2.0 * PI - left;
    if left > right {
        0
    } else {
        1
    }
}

/// FW label: the heading quadrant, 0 = between East and North, 1 = N–W, 2 = W–S, 3 = S–E.
pub fn faced_wall(theta: f64) -> u8 {
    let t = heading_0_2pi(theta);
    if t < PI / 2.0 {
        0
    } else if t < PI {
        1
    } else if t < 3.0 * PI / 2.0 {
        2
    } else {
        3
    }
}

/// QP label: `[x > 150] + 2·[y > 150]` (0 = SW, 1 = SE, 2 = NW, 3 = NE).
pub fn quadrant_position(x: f64, y: f64) -> u8 {
    let [cx, cy] = ARENA_CENTRE;
    u8::from(x > cx) + 2 * u8::from(y > cy)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn verification_vector_e() {
        // REFERENCE_SPEC §A.13 E: p = (100, 200), θ = 2.3 after one right turn from 2.5.
        let (x, y, th) = (100.0, 200.0, 2.5 - 0.2);
        assert!((angle_distance(th, Side::East) - 0.732_112_738_222_718_8).abs() < 1e-12);
        assert!((angle_distance(th, Side::North) - 0.232_112_738_222_718_8).abs() < 1e-12);
        assert!((goal_distance(x, y) - 0.467_855_628_253_94).abs() < 1e-12);
        assert_eq!(faced_wall(th), 1);
        assert_eq!(left_right(th, Side::East), 0);
        assert_eq!(left_right(th, Side::North), 0);
        assert_eq!(quadrant_position(x, y), 2);
    }

    #[test]
    fn faced_wall_boundaries_are_cardinal_directions() {
        assert_eq!(faced_wall(0.0), 0);
        assert_eq!(faced_wall(PI / 2.0 - 1e-9), 0);
        assert_eq!(faced_wall(PI / 2.0), 1);
        assert_eq!(faced_wall(PI - 1e-9), 1);
        assert_eq!(faced_wall(-PI), 2);
        assert_eq!(faced_wall(-PI / 2.0 - 1e-9), 2);
        assert_eq!(faced_wall(-PI / 2.0 + 1e-9), 3);
        assert_eq!(faced_wall(-1e-9), 3);
    }

    #[test]
    fn left_right_picks_shorter_turn() {
        // Facing South, East is a left (counter-clockwise) quarter turn away.
        assert_eq!(left_right(-PI / 2.0, Side::East), 1);
        // Facing North, East is a right quarter turn away.
        assert_eq!(left_right(PI / 2.0, Side::East), 0);
        // Facing East exactly counts as left (tie rule), facing West is a tie at π → left.
        assert_eq!(left_right(0.0, Side::East), 1);
        assert_eq!(left_right(PI, Side::East), 1);
        assert_eq!(left_right(0.1, Side::North), 1);
        assert_eq!(left_right(2.0, Side::North), 0);
    }

    #[test]
    fn angle_distance_is_symmetric_and_bounded() {
        for k in -100..100 {
            let th = k as f64 * 0.0731;
            for s in Side::ALL {
                let d = angle_distance(th, s);
                assert!((0.0..=1.0 + 1e-12).contains(&d), "{th} {s:?} {d}");
            }
        }
        assert!((angle_distance(PI, Side::East) - 1.0).abs() < 1e-15);
        assert!((angle_distance(-PI / 2.0, Side::North) - 1.0).abs() < 1e-15);
        assert!(angle_distance(-PI / 2.0, Side::South).abs() < 1e-15);
    }

    #[test]
    fn quadrant_boundaries_belong_to_the_lower_side() {
        assert_eq!(quadrant_position(150.0, 150.0), 0);
        assert_eq!(quadrant_position(150.1, 10.0), 1);
        assert_eq!(quadrant_position(10.0, 150.1), 2);
        assert_eq!(quadrant_position(299.0, 299.0), 3);
    }

    #[test]
    fn conditions_parse_from_both_vocabularies() {
        use AuxTask::*;
        assert_eq!(parse_condition("none").unwrap(), vec![]);
        assert_eq!(
            parse_condition("catfacequad").unwrap(),
            vec![FacedWall, QuadrantPosition]
        );
        assert_eq!(
            parse_condition("faced_wall+quadrant_position").unwrap(),
            vec![FacedWall, QuadrantPosition]
        );
        assert_eq!(
            parse_condition("wall01").unwrap(),
            vec![AngleDistance(Side::East), AngleDistance(Side::North)]
        );
        assert_eq!(parse_condition("FW").unwrap(), vec![FacedWall]);
        assert!(parse_condition("faced_wal").is_err());
        for t in AuxTask::ALL {
            assert_eq!(t.name().parse::<AuxTask>(), Ok(t));
            assert_eq!(t.abbreviation().parse::<AuxTask>(), Ok(t));
        }
    }

    #[test]
    fn reward_tasks_and_only_they_shape_the_reward() {
        for t in AuxTask::ALL {
            assert_eq!(t.kind() == AuxKind::Reward, t.shaping().is_some(), "{t}");
        }
        assert_eq!(
            reward_shaping(&[AuxTask::FacedWall, AuxTask::ExploreBonus]),
            RewardShaping::PAPER_EXPLORE
        );
        assert_eq!(
            reward_shaping(&[AuxTask::GoalDistance]),
            RewardShaping::Goal
        );
    }

    #[test]
    fn a_condition_is_written_back_in_task_names() {
        let read = |text: &str| serde_json::from_value::<AuxTasks>(serde_json::json!(text));
        let c = read("catfacequad").unwrap();
        assert_eq!(
            serde_json::to_value(&c).unwrap(),
            serde_json::json!("faced_wall+quadrant_position")
        );
        assert_eq!(
            serde_json::to_value(read("control").unwrap()).unwrap(),
            serde_json::json!("none")
        );
        let e = read("faced_wal").unwrap_err().to_string();
        assert!(e.starts_with("unknown auxiliary task `faced_wal`"), "{e}");
    }
}
