//! Navigation strategies of evaluation episodes (§G): trajectory features, the rule classifier that
//! starts from §G.4's proposal, and the five classes of §G.1.
//!
//! Classes, in the paper's stack-plot order: Direct, Indirect (code label `uncertain_direct`),
//! Corner Test, Circling, Stuck. Spatial = {Direct, Indirect, Corner Test}.

use super::trajectory::Episode;
use crate::maze::geometry::{
    ARENA_CENTRE, ARENA_SIZE, GOAL_CENTRE, GOAL_CORNER, GOAL_FAR_CORNER, TURN,
};
use std::collections::BTreeMap;
use std::f64::consts::{PI, TAU};

/// A navigation strategy of §G.1.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Strategy {
    Direct,
    /// "Uncertain Direct" in the paper's captions, "Indirect" in its text and legends.
    Indirect,
    CornerTest,
    Circling,
    Stuck,
}

impl Strategy {
    /// Stack-plot order (bottom → top).
    pub const ALL: [Strategy; 5] = [
        Strategy::Direct,
        Strategy::Indirect,
        Strategy::CornerTest,
        Strategy::Circling,
        Strategy::Stuck,
    ];

    /// The label in tables and CSV files (the reference code's vocabulary).
    pub fn label(self) -> &'static str {
        match self {
            Strategy::Direct => "direct",
            Strategy::Indirect => "uncertain_direct",
            Strategy::CornerTest => "corner_test",
            Strategy::Circling => "circling",
            Strategy::Stuck => "stuck",
        }
    }

    /// The name in figures (the paper's).
    pub fn display(self) -> &'static str {
        match self {
            Strategy::Direct => "Direct",
            Strategy::Indirect => "Indirect",
            Strategy::CornerTest => "Corner Test",
            Strategy::Circling => "Circling",
            Strategy::Stuck => "Stuck",
        }
    }

    pub fn is_spatial(self) -> bool {
        matches!(
            self,
            Strategy::Direct | Strategy::Indirect | Strategy::CornerTest
        )
    }

    pub fn index(self) -> usize {
        Strategy::ALL.iter().position(|&s| s == self).unwrap_or(0)
    }

    /// The share of this class's labelled episodes of agents the default classifier had not seen
    /// that it calls this class: [`UNSEEN_AGENT_RECALL`] as a whole percentage.
    pub fn unseen_agent_recall(self) -> u32 {
        let (hits, n) = UNSEEN_AGENT_RECALL[self.index()];
        (100.0 * hits as f64 / n as f64).round() as u32
    }

    /// Labelled episodes of the class over the episodes called the class, on agents the default
    /// classifier had not seen ([`UNSEEN_AGENT_RECALL`], [`UNSEEN_AGENT_CALLS`]): precision over
    /// recall, the factor that takes a called share to the labelled share it most likely stands
    /// for, if the study's episodes are confused as the labelled set's are. It bounds how much of
    /// a share's distance from the paper the classifier can account for.
    pub fn labelled_per_called(self) -> f64 {
        let (_, labelled) = UNSEEN_AGENT_RECALL[self.index()];
        labelled as f64 / UNSEEN_AGENT_CALLS[self.index()] as f64
    }

    /// The name in figures with [`Strategy::unseen_agent_recall`], e.g. `Corner Test (94 %)`.
    pub fn display_with_recall(self) -> String {
        format!("{} ({} %)", self.display(), self.unseen_agent_recall())
    }

    /// Colour-blind palette of the paper's stack plots: blue, vermillion, green, pink, yellow.
    pub fn colour(self) -> (u8, u8, u8) {
        match self {
            Strategy::Direct => (0, 114, 178),
            Strategy::Indirect => (213, 94, 0),
            Strategy::CornerTest => (0, 158, 115),
            Strategy::Circling => (204, 121, 167),
            Strategy::Stuck => (240, 228, 66),
        }
    }
}

impl std::str::FromStr for Strategy {
    type Err = String;
    /// Accepts the label, the display name, and "indirect" (any case, spaces or underscores).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let norm = s.trim().to_ascii_lowercase().replace([' ', '-'], "_");
        match norm.as_str() {
            "direct" => Ok(Strategy::Direct),
            "uncertain_direct" | "indirect" => Ok(Strategy::Indirect),
            "corner_test" | "test_corner" => Ok(Strategy::CornerTest),
            "circling" => Ok(Strategy::Circling),
            "stuck" => Ok(Strategy::Stuck),
            _ => Err(format!(
                "unknown strategy `{s}`; expected direct, uncertain_direct (indirect), corner_test, circling or stuck"
            )),
        }
    }
}

/// Per class in [`Strategy::ALL`] order: (episodes called that class, labelled episodes of the
/// class), pooled over the leave-one-agent-out folds of the shipped labelled set with the default
/// forest — how often the classifier finds each class on agents it has not seen (docs/strategies.md;
/// `mwm-pipe tool strategy-eval --group agent`). tests/strategy_eval.rs refits the folds and checks
/// these counts, so a change of labels or features that moves them fails until they are updated.
pub const UNSEEN_AGENT_RECALL: [(usize, usize); 5] =
    [(228, 244), (176, 217), (74, 79), (265, 294), (137, 137)];

/// Per class in [`Strategy::ALL`] order: the episodes the default forest calls that class in the
/// same folds as [`UNSEEN_AGENT_RECALL`] (whatever their label), so that `hits / calls` is each
/// call's precision on unseen agents. tests/strategy_eval.rs checks them with the recall.
pub const UNSEEN_AGENT_CALLS: [usize; 5] = [240, 217, 97, 275, 142];

/// How many features an episode has.
pub const N_FEATURES: usize = 40;

/// Names of [`Features`] in order, as table columns.
pub const FEATURE_NAMES: [&str; N_FEATURES] = [
    "success",
    "length",
    "path_length",
    "straight_distance",
    "efficiency",
    "forward_fraction",
    "stationary_fraction",
    "turns",
    "excess_turns",
    "reversals",
    "bbox_diagonal",
    "max_distance_from_start",
    "sweep",
    "ring_radius",
    "ring_spread",
    "wall_fraction",
    "corner_visit",
    "corner_fraction",
    "approach_fraction",
    "bearing_error",
    "first_half_progress",
    "final_goal_distance",
    "min_goal_distance",
    "wall_bumps",
    "revisit_fraction",
    "longest_stationary",
    "tangential",
    "turn_consistency",
    "outer_fraction",
    "initial_bearing_error",
    "wall_distance",
    "ring_arc",
    "sweep_consistency",
    "corner_aim",
    "goal_aim",
    "corner_turn_distance",
    "after_turn_efficiency",
    "first_run_wall_distance",
    "turn_angle",
    "corner_run",
];

/// Per-episode features (§G.4's definitions, plus a few that separate the classes better).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Features {
    /// 1 if the goal was reached.
    pub success: f64,
    /// Actions taken.
    pub length: f64,
    /// Λ = Σ‖P_{t+1} − P_t‖.
    pub path_length: f64,
    /// D* = distance from the start to the nearest point of the goal, minus the 1-unit stop margin.
    pub straight_distance: f64,
    /// E = D* / max(Λ, 1).
    pub efficiency: f64,
    /// Forward moves that changed the position, per action.
    pub forward_fraction: f64,
    /// Actions after which the position had not changed, per action.
    pub stationary_fraction: f64,
    /// Θ_turn: turn actions.
    pub turns: f64,
    /// Θ_turn − |Δ|/0.2, Δ = the start heading's error toward the goal centre.
    pub excess_turns: f64,
    /// Heading reversals: > 90° of cumulative turning in one direction between forward runs, after
    /// the first forward move.
    pub reversals: f64,
    /// Diagonal of the poses' bounding box.
    pub bbox_diagonal: f64,
    pub max_distance_from_start: f64,
    /// Ψ = |unwrapped angle swept around the arena centre| (radians).
    pub sweep: f64,
    /// ρ̄: mean distance from the arena centre over forward-moving steps.
    pub ring_radius: f64,
    /// σ_ρ: its standard deviation.
    pub ring_spread: f64,
    /// Poses within 30 units of a wall, per pose.
    pub wall_fraction: f64,
    /// 1 if a pose came within 45 units (both coordinates) of a corner other than the goal's (SE)
    /// and other than the one it started in, before the goal, followed by ≥ 5 forward moves that
    /// approach the goal.
    pub corner_visit: f64,
    /// Poses within 45 units of a non-SE corner, per pose.
    pub corner_fraction: f64,
    /// Forward moves that reduced the distance to the goal centre, per forward move.
    pub approach_fraction: f64,
    /// Mean |heading − bearing to the goal centre| over forward moves (radians).
    pub bearing_error: f64,
    /// Goal distance gained by the midpoint of the episode, per unit of the start's goal distance.
    pub first_half_progress: f64,
    pub final_goal_distance: f64,
    pub min_goal_distance: f64,
    /// Forward actions that did not move (against a wall).
    pub wall_bumps: f64,
    /// Poses in a 20-unit grid cell visited before (after leaving it), per pose.
    pub revisit_fraction: f64,
    /// Longest run of actions without a position change.
    pub longest_stationary: f64,
    /// Mean |sin| of the angle between a forward move and the direction from the arena centre:
    /// 1 when moving around the centre (circling), 0 when moving toward or away from it.
    pub tangential: f64,
    /// |left turns − right turns| / turns: 1 when every turn goes the same way.
    pub turn_consistency: f64,
    /// Forward-moving poses at least 90 units from the arena centre (the outer ring), per move.
    pub outer_fraction: f64,
    /// |direction of the first five forward moves − bearing to the goal centre| (radians).
    pub initial_bearing_error: f64,
    /// Mean distance to the nearest wall over all poses.
    pub wall_distance: f64,
    /// Largest angle swept around the centre in one direction while staying at least 80 units
    /// from it: how far the agent follows the ring in one go (radians).
    pub ring_arc: f64,
    /// |net sweep| / Σ|dψ|: 1 when the agent only ever moves one way around the centre.
    pub sweep_consistency: f64,
    /// The first run: the forward moves from the first one up to the last before a move ≥ 60° off
    /// the first move's direction; its end is the turning point. `corner_aim` is the angle between
    /// the run (start → turning point) and the bearing from its start to the nearest-aimed corner
    /// other than the goal's and the start's (one it starts within 100 units of, both coordinates);
    /// π without a run or such a corner.
    pub corner_aim: f64,
    /// Angle between the first run and the bearing from its start to the goal centre (π without a
    /// run).
    pub goal_aim: f64,
    /// Distance from the turning point to the corner the first run aims at (the arena's diagonal
    /// without one).
    pub corner_turn_distance: f64,
    /// After the turning point: its distance to the goal per unit of path walked after it (0 on a
    /// failure or without a run): 1 when the agent goes straight to the platform from the turn, or
    /// when the first run ends on it.
    pub after_turn_efficiency: f64,
    /// Mean distance to the nearest wall over the first run's poses (0 without a run): small when
    /// the run follows a wall.
    pub first_run_wall_distance: f64,
    /// Angle between the first move and the move that ends the first run (0 if none does).
    pub turn_angle: f64,
    /// 1 for GUIDE.md's corner test read off the first run: a success whose first run, away from
    /// the walls (mean wall distance > 30), aims within 0.5 rad of a corner, turns within 95 units
    /// of it and then goes to the goal with an after-turn efficiency > 0.6.
    pub corner_run: f64,
}

impl Features {
    /// Values in [`FEATURE_NAMES`] order.
    pub fn values(&self) -> [f64; N_FEATURES] {
        [
            self.success,
            self.length,
            self.path_length,
            self.straight_distance,
            self.efficiency,
            self.forward_fraction,
            self.stationary_fraction,
            self.turns,
            self.excess_turns,
            self.reversals,
            self.bbox_diagonal,
            self.max_distance_from_start,
            self.sweep,
            self.ring_radius,
            self.ring_spread,
            self.wall_fraction,
            self.corner_visit,
            self.corner_fraction,
            self.approach_fraction,
            self.bearing_error,
            self.first_half_progress,
            self.final_goal_distance,
            self.min_goal_distance,
            self.wall_bumps,
            self.revisit_fraction,
            self.longest_stationary,
            self.tangential,
            self.turn_consistency,
            self.outer_fraction,
            self.initial_bearing_error,
            self.wall_distance,
            self.ring_arc,
            self.sweep_consistency,
            self.corner_aim,
            self.goal_aim,
            self.corner_turn_distance,
            self.after_turn_efficiency,
            self.first_run_wall_distance,
            self.turn_angle,
            self.corner_run,
        ]
    }
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Distance from `p` to the goal square (0 inside).
fn goal_distance(p: [f64; 2]) -> f64 {
    let dx = (GOAL_CORNER[0] - p[0])
        .max(p[0] - GOAL_FAR_CORNER[0])
        .max(0.0);
    let dy = (GOAL_CORNER[1] - p[1])
        .max(p[1] - GOAL_FAR_CORNER[1])
        .max(0.0);
    dx.hypot(dy)
}

/// Angle wrapped into (−π, π].
fn wrap(a: f64) -> f64 {
    let r = a.rem_euclid(TAU);
    if r > PI {
        r - TAU
    } else {
        r
    }
}

/// The corners other than the goal's (south-east).
const CORNERS: [[f64; 2]; 3] = [[0.0, 0.0], [0.0, ARENA_SIZE], [ARENA_SIZE, ARENA_SIZE]];

/// The non-SE corner whose 45-unit square `p` lies in.
fn corner_of(p: [f64; 2]) -> Option<usize> {
    CORNERS
        .iter()
        .position(|c| (p[0] - c[0]).abs() < 45.0 && (p[1] - c[1]).abs() < 45.0)
}

fn near_corner(p: [f64; 2]) -> bool {
    corner_of(p).is_some()
}

fn wall_distance(q: [f64; 2]) -> f64 {
    q[0].min(q[1]).min(ARENA_SIZE - q[0]).min(ARENA_SIZE - q[1])
}

/// How far a first run's direction may turn before the run ends (the turning point).
const RUN_TURN: f64 = PI / 3.0;

/// The first-run features of `f` (see [`Features::corner_aim`]): where the agent's first run
/// points, where it turns and how straight it goes to the goal after the turn.
fn first_run(ep: &Episode, moved: &[bool], f: &mut Features) {
    f.corner_aim = PI;
    f.goal_aim = PI;
    f.corner_turn_distance = crate::maze::geometry::MAX_LEN;
    let n = ep.x.len();
    let p = |k: usize| [ep.x[k], ep.y[k]];
    let direction = |k: usize| (ep.y[k] - ep.y[k - 1]).atan2(ep.x[k] - ep.x[k - 1]);
    let Some(first) = moved.iter().position(|&m| m) else {
        return;
    };
    let from = p(first - 1);
    let d0 = direction(first);
    let mut turn = first;
    for k in (first + 1..n).filter(|&k| moved[k]) {
        let off = wrap(direction(k) - d0).abs();
        if off >= RUN_TURN {
            f.turn_angle = off;
            break;
        }
        turn = k;
    }
    let to = p(turn);
    f.first_run_wall_distance =
        (first - 1..=turn).map(|k| wall_distance(p(k))).sum::<f64>() / (turn + 2 - first) as f64;
    let run = (to[1] - from[1]).atan2(to[0] - from[0]);
    let bearing = |c: [f64; 2]| wrap((c[1] - from[1]).atan2(c[0] - from[0]) - run).abs();
    f.goal_aim = bearing(GOAL_CENTRE);
    let start = p(0);
    let aimed = CORNERS
        .iter()
        .filter(|c| (start[0] - c[0]).abs() >= 100.0 || (start[1] - c[1]).abs() >= 100.0)
        .map(|&c| (bearing(c), c))
        .min_by(|a, b| a.0.total_cmp(&b.0));
    if let Some((aim, corner)) = aimed {
        f.corner_aim = aim;
        f.corner_turn_distance = dist(to, corner);
    }
    if ep.success {
        let after: f64 = (turn + 1..n).map(|k| dist(p(k), p(k - 1))).sum();
        f.after_turn_efficiency = if after > 0.0 {
            (goal_distance(to) / after).min(1.0)
        } else {
            1.0
        };
    }
    let run = f.corner_aim < 0.5
        && f.corner_turn_distance < 95.0
        && f.after_turn_efficiency > 0.6
        && f.first_run_wall_distance > 30.0;
    f.corner_run = f64::from(u8::from(ep.success && run));
}

/// The features of an episode. Actions are those recorded; without them (animal tracks) turning
/// is read from the headings.
pub fn features(ep: &Episode) -> Features {
    let n = ep.x.len();
    let p = |k: usize| [ep.x[k], ep.y[k]];
    let len = n.saturating_sub(1);
    let per_action = |c: usize| if len == 0 { 0.0 } else { c as f64 / len as f64 };
    let mut f = Features {
        success: f64::from(u8::from(ep.success)),
        length: len as f64,
        ..Features::default()
    };
    if n == 0 {
        return f;
    }
    let start = p(0);
    let moved: Vec<bool> = (0..n)
        .map(|k| k > 0 && dist(p(k), p(k - 1)) > 0.0)
        .collect();
    let (mut forward, mut still, mut bumps, mut turns) = (0usize, 0usize, 0usize, 0usize);
    let (mut run, mut longest) = (0usize, 0usize);
    let (mut lefts, mut rights) = (0usize, 0usize);
    for (k, &m) in moved.iter().enumerate().skip(1) {
        f.path_length += dist(p(k), p(k - 1));
        if m {
            forward += 1;
            run = 0;
        } else {
            still += 1;
            run += 1;
            longest = longest.max(run);
        }
        match ep.action.get(k).copied().flatten() {
            Some(0) => {
                turns += 1;
                rights += 1;
            }
            Some(2) => {
                turns += 1;
                lefts += 1;
            }
            Some(1) if !m => bumps += 1,
            None if !m && wrap(ep.heading[k] - ep.heading[k - 1]).abs() > 1e-9 => {
                turns += 1;
                if wrap(ep.heading[k] - ep.heading[k - 1]) > 0.0 {
                    lefts += 1;
                } else {
                    rights += 1;
                }
            }
            _ => {}
        }
    }
    f.straight_distance = (goal_distance(start) - 1.0).max(0.0);
    f.efficiency = f.straight_distance / f.path_length.max(1.0);
    f.forward_fraction = per_action(forward);
    f.stationary_fraction = per_action(still);
    f.turns = turns as f64;
    let bearing0 = (GOAL_CENTRE[1] - start[1]).atan2(GOAL_CENTRE[0] - start[0]);
    let delta = wrap(bearing0 - ep.heading[0]).abs();
    f.excess_turns = f.turns - delta / TURN;
    f.wall_bumps = bumps as f64;
    f.longest_stationary = longest as f64;
    f.turn_consistency = lefts.abs_diff(rights) as f64 / turns.max(1) as f64;

    // Reversals: cumulative turning in one direction of more than 90° since the last forward run,
    // counted after the first forward move.
    let first_move = moved.iter().position(|&m| m);
    if let Some(first) = first_move {
        let mut acc = 0.0f64;
        for (k, &m) in moved.iter().enumerate().skip(first + 1) {
            if m {
                // A forward run after turning ends the turn; large turns count once.
                if acc.abs() > PI / 2.0 {
                    f.reversals += 1.0;
                }
                acc = 0.0;
            } else {
                acc += wrap(ep.heading[k] - ep.heading[k - 1]);
            }
        }
        if acc.abs() > PI / 2.0 {
            f.reversals += 1.0;
        }
    }

    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    let mut sweep = 0.0;
    let mut abs_sweep = 0.0;
    let mut arc = 0.0f64;
    let mut angle_prev = (start[1] - ARENA_CENTRE[1]).atan2(start[0] - ARENA_CENTRE[0]);
    let (mut near_wall, mut in_corner) = (0usize, 0usize);
    let mut cells: Vec<(i64, i64)> = Vec::new();
    let mut revisits = 0usize;
    f.min_goal_distance = f64::MAX;
    for k in 0..n {
        let q = p(k);
        x0 = x0.min(q[0]);
        x1 = x1.max(q[0]);
        y0 = y0.min(q[1]);
        y1 = y1.max(q[1]);
        f.max_distance_from_start = f.max_distance_from_start.max(dist(q, start));
        let a = (q[1] - ARENA_CENTRE[1]).atan2(q[0] - ARENA_CENTRE[0]);
        if k > 0 {
            let d = wrap(a - angle_prev);
            sweep += d;
            abs_sweep += d.abs();
            // The current one-way arc on the ring: grows while on the ring and turning the same
            // way, restarts otherwise.
            if dist(q, ARENA_CENTRE) >= 80.0 && dist(p(k - 1), ARENA_CENTRE) >= 80.0 {
                arc = if arc * d >= 0.0 { arc + d } else { d };
            } else {
                arc = 0.0;
            }
            f.ring_arc = f.ring_arc.max(arc.abs());
        }
        angle_prev = a;
        if q[0].min(q[1]).min(ARENA_SIZE - q[0]).min(ARENA_SIZE - q[1]) < 30.0 {
            near_wall += 1;
        }
        if near_corner(q) {
            in_corner += 1;
        }
        f.min_goal_distance = f.min_goal_distance.min(goal_distance(q));
        let cell = ((q[0] / 20.0).floor() as i64, (q[1] / 20.0).floor() as i64);
        if cells.last() != Some(&cell) {
            if cells.contains(&cell) {
                revisits += 1;
            }
            cells.push(cell);
        }
    }
    f.bbox_diagonal = (x1 - x0).hypot(y1 - y0);
    f.sweep = sweep.abs();
    f.sweep_consistency = if abs_sweep > 0.0 {
        sweep.abs() / abs_sweep
    } else {
        0.0
    };
    f.wall_fraction = near_wall as f64 / n as f64;
    f.corner_fraction = in_corner as f64 / n as f64;
    f.revisit_fraction = revisits as f64 / n as f64;
    f.final_goal_distance = goal_distance(p(n - 1));

    // Ring statistics over forward-moving steps.
    let radii: Vec<f64> = (1..n)
        .filter(|&k| moved[k])
        .map(|k| dist(p(k), ARENA_CENTRE))
        .collect();
    if !radii.is_empty() {
        let m = radii.iter().sum::<f64>() / radii.len() as f64;
        let v = radii.iter().map(|r| (r - m).powi(2)).sum::<f64>() / radii.len() as f64;
        f.ring_radius = m;
        f.ring_spread = v.sqrt();
    }

    // Approach and bearing over forward moves.
    let (mut approach, mut bearing, mut tangential, mut outer) = (0usize, 0.0f64, 0.0f64, 0usize);
    let mut initial = Vec::new();
    for k in (1..n).filter(|&k| moved[k]) {
        let (a, b) = (p(k - 1), p(k));
        if dist(b, GOAL_CENTRE) < dist(a, GOAL_CENTRE) {
            approach += 1;
        }
        let to_goal = (GOAL_CENTRE[1] - a[1]).atan2(GOAL_CENTRE[0] - a[0]);
        let dir = (b[1] - a[1]).atan2(b[0] - a[0]);
        bearing += wrap(dir - to_goal).abs();
        if initial.len() < 5 {
            initial.push(wrap(dir - to_goal).abs());
        }
        let radial = (a[1] - ARENA_CENTRE[1]).atan2(a[0] - ARENA_CENTRE[0]);
        if dist(a, ARENA_CENTRE) > 1.0 {
            tangential += (dir - radial).sin().abs();
        }
        if dist(b, ARENA_CENTRE) >= 90.0 {
            outer += 1;
        }
    }
    if forward > 0 {
        f.approach_fraction = approach as f64 / forward as f64;
        f.bearing_error = bearing / forward as f64;
        f.tangential = tangential / forward as f64;
        f.outer_fraction = outer as f64 / forward as f64;
        f.initial_bearing_error = initial.iter().sum::<f64>() / initial.len() as f64;
    }
    f.wall_distance = (0..n).map(|k| wall_distance(p(k))).sum::<f64>() / n as f64;
    first_run(ep, &moved, &mut f);
    let g0 = dist(start, GOAL_CENTRE).max(1.0);
    f.first_half_progress = (g0 - dist(p(n / 2), GOAL_CENTRE)) / g0;

    // Corner visit (§G.4): near a non-SE corner before the goal, then ≥ 5 forward moves toward it.
    // A corner the episode starts in does not count: being there is not a test of it. `later[k]`
    // counts the approaching moves after pose k (one backward pass instead of one per pose).
    let mut later = vec![0usize; n + 1];
    for j in (1..n).rev() {
        let approach = moved[j] && dist(p(j), GOAL_CENTRE) < dist(p(j - 1), GOAL_CENTRE);
        later[j - 1] = later[j] + usize::from(approach);
    }
    let start_corner = corner_of(start);
    if ep.success {
        let visited = (1..n)
            .any(|k| corner_of(p(k)).is_some_and(|c| Some(c) != start_corner) && later[k] >= 5);
        if visited {
            f.corner_visit = 1.0;
        }
    }
    f
}

/// A label with how sure it is and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Label {
    pub strategy: Strategy,
    /// Per class in [`Strategy::ALL`] order, summing to 1.
    pub scores: [f64; 5],
    pub confidence: f64,
    /// The features and thresholds that decided it, e.g. `efficiency=0.81≥0.75, reversals=0≤1`.
    pub because: String,
}

/// The rule classifier's thresholds (§G.4's proposal, tuned on the labelled set; docs/strategies.md).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rules {
    pub stuck_bbox: f64,
    pub stuck_forward_fraction: f64,
    pub circling_sweep: f64,
    pub circling_spread: f64,
    pub circling_radius: (f64, f64),
    pub failed_circling_sweep: f64,
    pub direct_efficiency: f64,
    pub direct_reversals: f64,
    pub direct_excess_turns: f64,
}

impl Default for Rules {
    /// §G.4's proposal as written.
    fn default() -> Self {
        Rules {
            stuck_bbox: 60.0,
            stuck_forward_fraction: 0.15,
            circling_sweep: 1.5 * PI,
            circling_spread: 35.0,
            circling_radius: (60.0, 150.0),
            failed_circling_sweep: PI,
            direct_efficiency: 0.75,
            direct_reversals: 1.0,
            direct_excess_turns: 6.0,
        }
    }
}

/// How far `value` is past `threshold` in units of `scale`, squashed to a confidence in (0.5, 1).
fn margin(value: f64, threshold: f64, scale: f64) -> f64 {
    let z = ((value - threshold).abs() / scale).min(20.0);
    1.0 / (1.0 + (-z).exp())
}

impl Rules {
    /// The decision list of §G.4 (with these thresholds).
    pub fn classify(&self, f: &Features) -> Label {
        let ok = f.success > 0.5;
        let label = |s: Strategy, conf: f64, because: String| {
            let mut scores = [(1.0 - conf) / 4.0; 5];
            scores[s.index()] = conf;
            Label {
                strategy: s,
                scores,
                confidence: conf,
                because,
            }
        };
        let stuck_bbox = f.bbox_diagonal < self.stuck_bbox;
        let stuck_moves = f.forward_fraction < self.stuck_forward_fraction;
        if !ok && (stuck_bbox || stuck_moves) {
            let conf = if stuck_bbox {
                margin(f.bbox_diagonal, self.stuck_bbox, 20.0)
            } else {
                margin(f.forward_fraction, self.stuck_forward_fraction, 0.05)
            };
            return label(
                Strategy::Stuck,
                conf,
                format!(
                    "failed, bbox_diagonal={:.0}{}{}, forward_fraction={:.2}{}{}",
                    f.bbox_diagonal,
                    if stuck_bbox { "<" } else { "≥" },
                    self.stuck_bbox,
                    f.forward_fraction,
                    if stuck_moves { "<" } else { "≥" },
                    self.stuck_forward_fraction
                ),
            );
        }
        let (r0, r1) = self.circling_radius;
        let lap = f.sweep >= self.circling_sweep
            && f.ring_spread < self.circling_spread
            && (r0..=r1).contains(&f.ring_radius);
        if lap || (!ok && f.sweep >= self.failed_circling_sweep) {
            return label(
                Strategy::Circling,
                margin(f.sweep, self.circling_sweep, 1.0),
                format!(
                    "sweep={:.2}π, ring_spread={:.0}, ring_radius={:.0}{}",
                    f.sweep / PI,
                    f.ring_spread,
                    f.ring_radius,
                    if ok { "" } else { ", failed" }
                ),
            );
        }
        if ok && f.corner_visit > 0.5 {
            return label(
                Strategy::CornerTest,
                margin(f.corner_fraction, 0.0, 0.05),
                format!("corner visit, corner_fraction={:.2}", f.corner_fraction),
            );
        }
        if ok {
            let direct = f.efficiency >= self.direct_efficiency
                && f.reversals <= self.direct_reversals
                && f.excess_turns <= self.direct_excess_turns;
            let conf = margin(f.efficiency, self.direct_efficiency, 0.1);
            let because = format!(
                "efficiency={:.2}, reversals={}, excess_turns={:.0}",
                f.efficiency, f.reversals, f.excess_turns
            );
            return if direct {
                label(Strategy::Direct, conf, because)
            } else {
                label(Strategy::Indirect, conf, because)
            };
        }
        if f.sweep >= self.failed_circling_sweep {
            label(
                Strategy::Circling,
                margin(f.sweep, self.failed_circling_sweep, 1.0),
                format!("failed, sweep={:.2}π", f.sweep / PI),
            )
        } else {
            label(
                Strategy::Stuck,
                margin(f.sweep, self.failed_circling_sweep, 1.0),
                format!("failed, sweep={:.2}π<1π", f.sweep / PI),
            )
        }
    }
}

/// Names of the rule thresholds, in [`Rules::named`] order.
const THRESHOLDS: [&str; 10] = [
    "stuck_bbox",
    "stuck_forward_fraction",
    "circling_sweep",
    "circling_spread",
    "circling_radius_min",
    "circling_radius_max",
    "failed_circling_sweep",
    "direct_efficiency",
    "direct_reversals",
    "direct_excess_turns",
];

impl Rules {
    /// Every threshold with its name.
    pub fn named(&self) -> Vec<(&'static str, f64)> {
        THRESHOLDS.into_iter().zip(self.get()).collect()
    }

    /// Thresholds by name over §G.4's values; an unknown name is an error.
    pub fn from_named(pairs: &[(&str, f64)]) -> Result<Rules, String> {
        let mut v = Rules::default().get();
        for (name, value) in pairs {
            let k = THRESHOLDS
                .iter()
                .position(|t| t == name)
                .ok_or_else(|| format!("unknown rule threshold `{name}`"))?;
            v[k] = *value;
        }
        Ok(Rules::set(v))
    }

    /// The thresholds as a vector, for tuning.
    fn get(&self) -> [f64; 10] {
        [
            self.stuck_bbox,
            self.stuck_forward_fraction,
            self.circling_sweep,
            self.circling_spread,
            self.circling_radius.0,
            self.circling_radius.1,
            self.failed_circling_sweep,
            self.direct_efficiency,
            self.direct_reversals,
            self.direct_excess_turns,
        ]
    }

    fn set(v: [f64; 10]) -> Rules {
        Rules {
            stuck_bbox: v[0],
            stuck_forward_fraction: v[1],
            circling_sweep: v[2],
            circling_spread: v[3],
            circling_radius: (v[4], v[5]),
            failed_circling_sweep: v[6],
            direct_efficiency: v[7],
            direct_reversals: v[8],
            direct_excess_turns: v[9],
        }
    }

    /// Candidate values per threshold (the §G.4 value among them).
    fn grid(k: usize) -> Vec<f64> {
        let range = |lo: f64, hi: f64, n: usize| -> Vec<f64> {
            (0..=n)
                .map(|i| lo + (hi - lo) * i as f64 / n as f64)
                .collect()
        };
        match k {
            0 => range(20.0, 200.0, 18),
            1 => range(0.05, 0.5, 9),
            2 => range(0.5 * PI, 2.5 * PI, 16),
            3 => range(10.0, 60.0, 10),
            4 => range(40.0, 130.0, 9),
            5 => range(120.0, 220.0, 5),
            6 => range(0.25 * PI, 2.0 * PI, 7),
            7 => range(0.4, 0.95, 11),
            8 => range(0.0, 4.0, 4),
            _ => range(0.0, 40.0, 20),
        }
    }

    /// Coordinate descent from `self` over each threshold's grid, maximising agreement with `labels`
    /// on `features` (ties keep the current value, so the §G.4 proposal moves only where it helps).
    pub fn tune(&self, features: &[Features], labels: &[Strategy]) -> Rules {
        let score = |r: &Rules| {
            features
                .iter()
                .zip(labels)
                .filter(|(f, l)| r.classify(f).strategy == **l)
                .count()
        };
        let mut v = self.get();
        let mut best = score(self);
        for _round in 0..4 {
            let before = best;
            for k in 0..v.len() {
                for c in Rules::grid(k) {
                    let mut w = v;
                    w[k] = c;
                    let s = score(&Rules::set(w));
                    if s > best {
                        best = s;
                        v = w;
                    }
                }
            }
            if best == before {
                break;
            }
        }
        Rules::set(v)
    }
}

/// One classify input's `examples` columns: per class, the poses of its most confident episode,
/// the consecutive rows of one class being one episode.
pub struct ExampleRows<'a> {
    pub class: &'a [String],
    pub confidence: &'a [f64],
    pub x: &'a [f64],
    pub y: &'a [f64],
    pub heading: &'a [f64],
    pub success: &'a [bool],
}

/// Fig. 3 (§G.2): per strategy (stack order), the example episode the classifier is most confident
/// about over all inputs; of equal confidences the first in input order. Classes that are no
/// strategy are passed over; a strategy without examples has no entry.
pub fn most_confident_examples(inputs: &[ExampleRows]) -> Vec<(Strategy, Episode)> {
    let mut best: BTreeMap<Strategy, (f64, Episode)> = BTreeMap::new();
    for ex in inputs {
        let rows = ex.class.len();
        let mut r = 0;
        while r < rows {
            let end = (r..rows)
                .find(|&q| ex.class[q] != ex.class[r])
                .unwrap_or(rows);
            if let Ok(s) = ex.class[r].parse::<Strategy>() {
                if best.get(&s).is_none_or(|(c, _)| ex.confidence[r] > *c) {
                    let ep = Episode {
                        episode: 0,
                        x: ex.x[r..end].to_vec(),
                        y: ex.y[r..end].to_vec(),
                        heading: ex.heading[r..end].to_vec(),
                        action: vec![None; end - r],
                        success: ex.success[r],
                    };
                    best.insert(s, (ex.confidence[r], ep));
                }
            }
            r = end;
        }
    }
    best.into_iter().map(|(s, (_, ep))| (s, ep)).collect()
}

/// One agent's classified checkpoints (a classify input's `fractions`): per row a checkpoint's
/// update and env steps, a strategy and its episodes.
pub struct AgentCounts<'a> {
    /// The series the agent belongs to.
    pub group: String,
    pub update: &'a [u64],
    pub env_steps: &'a [u64],
    pub class: &'a [Strategy],
    pub episodes: &'a [u64],
}

/// One series' strategy usage.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct GroupUsage {
    pub agents: usize,
    /// Per checkpoint by update (ascending): its env steps and the episodes of each strategy
    /// (stack order) summed over the series' agents.
    pub checkpoints: BTreeMap<u64, (u64, [u64; 5])>,
}

/// Figs. 5, 9, 10 (§K.5): per series (ascending), the strategy counts of its agents summed per
/// checkpoint. A checkpoint's env steps are those of the first agent that has it; an agent with
/// no rows still counts as one of its series' agents.
pub fn usage_by_group(agents: &[AgentCounts]) -> BTreeMap<String, GroupUsage> {
    let mut groups: BTreeMap<String, GroupUsage> = BTreeMap::new();
    for a in agents {
        let entry = groups.entry(a.group.clone()).or_default();
        entry.agents += 1;
        for r in 0..a.class.len() {
            let cell = entry
                .checkpoints
                .entry(a.update[r])
                .or_insert((a.env_steps[r], [0; 5]));
            cell.1[a.class[r].index()] += a.episodes[r];
        }
    }
    groups
}

/// Each strategy's share of a checkpoint's episodes, in stack order (all 0 when it has none): the
/// heights of Fig. 5's stacked areas.
pub fn shares(counts: &[u64; 5]) -> [f64; 5] {
    let total = counts.iter().sum::<u64>().max(1) as f64;
    counts.map(|v| v as f64 / total)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An episode that turns on the spot toward each waypoint in turn and walks to it in moves of
    /// 10 units (the last one shorter), starting at `from` facing east.
    fn walk(from: [f64; 2], waypoints: &[[f64; 2]], success: bool) -> Episode {
        let mut ep = Episode {
            episode: 0,
            x: vec![from[0]],
            y: vec![from[1]],
            heading: vec![0.0],
            action: vec![None],
            success,
        };
        let mut at = from;
        for w in waypoints {
            let want = (w[1] - at[1]).atan2(w[0] - at[0]);
            let mut h = *ep.heading.last().unwrap_or(&0.0);
            while wrap(want - h).abs() > TURN / 2.0 {
                let left = wrap(want - h) > 0.0;
                h += if left { TURN } else { -TURN };
                ep.x.push(at[0]);
                ep.y.push(at[1]);
                ep.heading.push(h);
                ep.action.push(Some(if left { 2 } else { 0 }));
            }
            while dist(at, *w) > 1e-9 {
                let step = dist(at, *w).min(10.0);
                at = [at[0] + step * want.cos(), at[1] + step * want.sin()];
                ep.x.push(at[0]);
                ep.y.push(at[1]);
                ep.heading.push(h);
                ep.action.push(Some(1));
            }
        }
        ep
    }

    #[test]
    fn a_first_run_at_a_corner_then_straight_to_the_goal_is_measured_from_the_agents_path() {
        // From the centre toward the NW corner, turning 72 units short of it, then to the goal.
        let turn_at = [150.0 - 99.0, 150.0 + 99.0];
        let f = features(&walk([150.0, 150.0], &[turn_at, GOAL_CENTRE], true));
        assert!(f.corner_aim < 1e-9, "{f:?}");
        assert!(
            (f.corner_turn_distance - 51.0 * 2f64.sqrt()).abs() < 1e-9,
            "{f:?}"
        );
        // The goal lies 174° off the run; the second run is 150° off it.
        let to_goal = (GOAL_CENTRE[1] - 150.0).atan2(GOAL_CENTRE[0] - 150.0);
        assert!(
            (f.goal_aim - wrap(to_goal - 0.75 * PI).abs()).abs() < 1e-9,
            "{f:?}"
        );
        let second = (GOAL_CENTRE[1] - turn_at[1]).atan2(GOAL_CENTRE[0] - turn_at[0]);
        assert!(
            (f.turn_angle - wrap(second - 0.75 * PI).abs()).abs() < 1e-9,
            "{f:?}"
        );
        // Straight from the turn to the goal centre: the goal's edge is 1 − 14/dist short of it.
        let leg = dist(turn_at, GOAL_CENTRE);
        assert!(f.after_turn_efficiency > (leg - 15.0) / leg, "{f:?}");
        assert!(f.first_run_wall_distance > 51.0 && f.first_run_wall_distance < 150.0);
        assert_eq!(f.corner_run, 1.0);
        // The same path along the walls (W wall to the NW corner) is no corner run.
        let f = features(&walk([10.0, 150.0], &[[10.0, 249.0], GOAL_CENTRE], true));
        assert!(
            f.corner_aim < 0.2 && f.first_run_wall_distance < 30.0,
            "{f:?}"
        );
        assert_eq!(f.corner_run, 0.0);
    }

    #[test]
    fn a_run_straight_at_the_goal_aims_at_no_corner() {
        let f = features(&walk([100.0, 200.0], &[GOAL_CENTRE], true));
        assert!(f.goal_aim < 1e-9, "{f:?}");
        assert!(f.corner_aim > 1.0, "{f:?}");
        assert_eq!((f.turn_angle, f.after_turn_efficiency), (0.0, 1.0));
        assert_eq!(f.corner_run, 0.0);
        // A failure that never moves has no run.
        let still = walk([100.0, 200.0], &[], false);
        let f = features(&still);
        assert_eq!(
            (f.corner_aim, f.goal_aim, f.after_turn_efficiency),
            (PI, PI, 0.0)
        );
    }

    fn strings(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn the_most_confident_episode_of_each_strategy_wins_over_inputs() {
        let (class_a, class_b) = (
            strings(&["stuck", "stuck", "direct", "bogus"]),
            strings(&["direct", "direct", "direct", "stuck"]),
        );
        let a = ExampleRows {
            class: &class_a,
            confidence: &[0.5, 0.5, 0.9, 1.0],
            x: &[1.0, 2.0, 3.0, 4.0],
            y: &[0.0; 4],
            heading: &[0.0; 4],
            success: &[false, false, true, true],
        };
        let b = ExampleRows {
            class: &class_b,
            confidence: &[0.95, 0.95, 0.95, 0.5],
            x: &[5.0, 6.0, 7.0, 8.0],
            y: &[1.0; 4],
            heading: &[2.0; 4],
            success: &[true, true, true, false],
        };
        let best = most_confident_examples(&[a, b]);
        let found: Vec<Strategy> = best.iter().map(|e| e.0).collect();
        // Stack order; the unknown class is passed over.
        assert_eq!(found, [Strategy::Direct, Strategy::Stuck]);
        // Direct: input b's (0.95 > 0.9), all three of its consecutive rows.
        assert_eq!(best[0].1.x, [5.0, 6.0, 7.0]);
        assert_eq!(best[0].1.heading, [2.0; 3]);
        assert_eq!(best[0].1.action, [None; 3]);
        assert!(best[0].1.success);
        // Stuck: a tie at 0.5 keeps input a's, the first.
        assert_eq!(best[1].1.x, [1.0, 2.0]);
        assert!(!best[1].1.success);
        assert!(most_confident_examples(&[]).is_empty());
    }

    #[test]
    fn usage_sums_agents_per_series_and_checkpoint() {
        use Strategy::{Circling, Direct, Stuck};
        let agent = |group: &str, update, env_steps, class, episodes| AgentCounts {
            group: group.into(),
            update,
            env_steps,
            class,
            episodes,
        };
        let agents = [
            agent("fw", &[5, 0], &[8000, 0], &[Direct, Stuck], &[60, 100]),
            agent("fw", &[5, 5], &[8001, 8001], &[Direct, Circling], &[30, 70]),
            agent("none", &[], &[], &[], &[]),
        ];
        let g = usage_by_group(&agents);
        assert_eq!(g.keys().collect::<Vec<_>>(), ["fw", "none"]);
        assert_eq!(g["fw"].agents, 2);
        // Ascending updates; the first agent's env steps.
        assert_eq!(
            g["fw"].checkpoints.iter().collect::<Vec<_>>(),
            [
                (&0, &(0, [0, 0, 0, 0, 100])),
                (&5, &(8000, [90, 0, 0, 70, 0]))
            ]
        );
        assert_eq!(
            g["none"],
            GroupUsage {
                agents: 1,
                ..Default::default()
            }
        );
    }

    #[test]
    fn shares_divide_by_the_checkpoint_total() {
        assert_eq!(shares(&[1, 0, 3, 0, 0]), [0.25, 0.0, 0.75, 0.0, 0.0]);
        assert_eq!(shares(&[0; 5]), [0.0; 5]);
        let s = shares(&[1, 1, 1, 0, 0]);
        assert_eq!(s[0], 1.0 / 3.0);
    }
}
