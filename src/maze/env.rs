//! One Morris Water Maze episode stream: start sampling, the step function, vision and reward (§A.5–§A.9).

use super::arena::{Arena, Layout, Obstacle};
use super::geometry::{
    wrap, Pose, Revision, GOAL_CENTRE, GOAL_CORNER, MAX_GOAL_DIST, MAX_LEN, NUM_RAYS, OBS_DIM,
    SPEED, TURN,
};
use super::rng::Mt19937;
use std::f64::consts::PI;

/// The four actions of §A.7.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Action {
    /// Rotate by −0.2 rad (clockwise).
    TurnRight = 0,
    /// Move 10 units along the heading, stopping one unit before any obstacle.
    Forward = 1,
    /// Rotate by +0.2 rad (counter-clockwise).
    TurnLeft = 2,
    /// Do nothing (the observation is not recomputed).
    Nothing = 3,
}

impl Action {
    pub const ALL: [Action; 4] = [
        Action::TurnRight,
        Action::Forward,
        Action::TurnLeft,
        Action::Nothing,
    ];

    /// The action with the reference's index, if `index < 4`.
    pub fn from_index(index: u64) -> Option<Action> {
        Action::ALL.get(usize::try_from(index).ok()?).copied()
    }
}

/// How starts are drawn at reset (§A.8).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum StartRule {
    /// `character_reset_pos=1`, what the experiments used: uniform in `[4, 296]²`, more than 30 units
    /// from the goal centre.
    #[default]
    Code,
    /// `character_reset_pos=0`, what the paper's text says: uniform in `[30, 270]²`, more than 50 units
    /// from the goal's lower-left corner (the code measures from the corner, not the centre).
    PaperText,
}

crate::named!(StartRule, "a start rule" {
    Code => "code",
    PaperText => "paper_text",
});
crate::named!(@serde StartRule);

/// Reward shaping of the reward auxiliary tasks (§B.3).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum RewardShaping {
    /// Plain goal task: 1 on the goal step, 0 otherwise.
    #[default]
    Goal,
    /// RD: `+ scale · (norm − d_goal) / norm` every step.
    DistanceReward { scale: f64, normaliser: f64 },
    /// RE: `+ bonus` for each 60×60 cell entered for the first time in the episode.
    ExploreBonus { bonus: f64 },
}

impl RewardShaping {
    /// The paper's RD (`rewdistscale0015`): scale 0.0015, normalised by the maximum goal distance.
    pub const PAPER_DISTANCE: RewardShaping = RewardShaping::DistanceReward {
        scale: 0.0015,
        normaliser: MAX_GOAL_DIST,
    };
    /// The paper's RE (`rewexplore`): 0.01 per new cell.
    pub const PAPER_EXPLORE: RewardShaping = RewardShaping::ExploreBonus { bonus: 0.01 };
}

/// Everything that defines an environment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnvConfig {
    pub layout: Layout,
    pub revision: Revision,
    pub start: StartRule,
    pub reward: RewardShaping,
    /// The time-limit test is `steps > max_steps` before the increment, so episodes last `max_steps + 2`.
    pub max_steps: u32,
}

impl EnvConfig {
    pub fn new(layout: Layout) -> Self {
        EnvConfig {
            layout,
            revision: Revision::default(),
            start: StartRule::default(),
            reward: RewardShaping::default(),
            max_steps: 200,
        }
    }

    /// Longest possible episode.
    pub fn max_episode_len(&self) -> u32 {
        self.max_steps + 2
    }
}

/// A start that overrides the sampled one (the reference's `fixed_reset`); the sample is still drawn.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FixedStart {
    pub position: Option<[f64; 2]>,
    /// Set verbatim: not wrapped into `[−π, π)`.
    pub heading: Option<f64>,
}

impl FixedStart {
    pub fn pose(p: Pose) -> Self {
        FixedStart {
            position: Some([p.x, p.y]),
            heading: Some(p.theta),
        }
    }
}

/// What one step produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutcome {
    pub reward: f64,
    pub done: bool,
    /// What a forward move ran into, if anything.
    pub collision: Option<Obstacle>,
    /// Shaping bonus earned this step before goal/wall rules (the reference's `info['bonus_reward']`).
    pub bonus: f64,
}

/// Reward on the goal step (it replaces any bonus).
const GOAL_REWARD: f64 = 1.0;
/// Reward assigned on a wall bump in the paper's code revision (the bonus is discarded).
const COLLISION_PENALTY: f64 = 0.0;
/// The agent stops this far before an obstacle, along its heading.
const STOP_MARGIN: f64 = 0.1 * SPEED;
/// Explore-bonus grid: 5 × 5 cells of 60 units.
const EXPLORE_EDGES: [f64; 6] = [0.0, 60.0, 120.0, 180.0, 240.0, 300.0];

/// A single environment. Float64 throughout, like the reference.
#[derive(Debug, Clone)]
pub struct MazeEnv {
    config: EnvConfig,
    arena: Arena,
    rng: Mt19937,
    pose: Pose,
    cos_theta: f64,
    sin_theta: f64,
    start_position: [f64; 2],
    steps: u32,
    visited: u32,
    /// `cos`/`sin` of each ray's offset from the heading.
    ray_rotation: [(f64, f64); NUM_RAYS],
    obs: [f64; OBS_DIM],
}

impl MazeEnv {
    /// A new environment whose start stream is NumPy's after `np.random.seed(seed)`.
    /// Call [`MazeEnv::reset`] before stepping.
    pub fn new(config: EnvConfig, seed: u32) -> Self {
        let offsets = config.revision.ray_offsets();
        let ray_rotation = offsets.map(|o| (o.cos(), o.sin()));
        let mut env = MazeEnv {
            config,
            arena: Arena::new(config.layout),
            rng: Mt19937::new(seed),
            pose: Pose {
                x: 150.0,
                y: 150.0,
                theta: 0.0,
            },
            cos_theta: 1.0,
            sin_theta: 0.0,
            start_position: [150.0, 150.0],
            steps: 0,
            visited: 0,
            ray_rotation,
            obs: [0.0; OBS_DIM],
        };
        env.cast_rays();
        env
    }

    pub fn config(&self) -> &EnvConfig {
        &self.config
    }

    pub fn arena(&self) -> &Arena {
        &self.arena
    }

    pub fn pose(&self) -> Pose {
        self.pose
    }

    /// Steps taken in the current episode.
    pub fn steps(&self) -> u32 {
        self.steps
    }

    /// Where the current episode started.
    pub fn start_position(&self) -> [f64; 2] {
        self.start_position
    }

    /// The raw 24-value observation: colour codes / 6 (rays 0…11), then distances / MAX_LEN.
    pub fn observation(&self) -> &[f64; OBS_DIM] {
        &self.obs
    }

    /// Starts a new episode from a sampled start.
    pub fn reset(&mut self) {
        self.reset_with(FixedStart::default());
    }

    /// Starts a new episode; the sample is drawn (consuming the RNG) and then overridden by `fixed`.
    pub fn reset_with(&mut self, fixed: FixedStart) {
        let mut pose = sample_start(&mut self.rng, self.config.start);
        if let Some([x, y]) = fixed.position {
            pose.x = x;
            pose.y = y;
        }
        if let Some(theta) = fixed.heading {
            pose.theta = theta;
        }
        self.start_episode(pose);
    }

    /// Starts an episode at exactly `pose` without touching the RNG (trace replay, analysis starts).
    pub fn start_episode(&mut self, pose: Pose) {
        self.set_heading(pose.theta);
        self.pose.x = pose.x;
        self.pose.y = pose.y;
        self.start_position = [pose.x, pose.y];
        self.steps = 0;
        self.visited = 0;
        self.cast_rays();
    }

    fn set_heading(&mut self, theta: f64) {
        self.pose.theta = theta;
        let (s, c) = theta.sin_cos();
        self.sin_theta = s;
        self.cos_theta = c;
    }

    /// Applies one action (§A.9: action, bonus, collision rules, observation, time limit).
    pub fn step(&mut self, action: Action) -> StepOutcome {
        let mut collision = None;
        match action {
            Action::TurnRight => {
                self.set_heading(wrap(self.pose.theta - TURN));
                self.cast_rays();
            }
            Action::TurnLeft => {
                self.set_heading(wrap(self.pose.theta + TURN));
                self.cast_rays();
            }
            Action::Forward => {
                collision = self.move_forward();
                self.cast_rays();
            }
            Action::Nothing => {}
        }
        let bonus = self.bonus();
        let mut reward = bonus;
        let mut done = false;
        match collision {
            Some(Obstacle::Goal) => {
                reward = GOAL_REWARD;
                done = true;
            }
            Some(_) if self.config.revision == Revision::Training => reward = COLLISION_PENALTY,
            Some(_) | None => {}
        }
        if self.steps > self.config.max_steps {
            done = true;
        }
        self.steps += 1;
        StepOutcome {
            reward,
            done,
            collision,
            bonus,
        }
    }

    /// Forward move with the stop-one-unit-before rule (§A.7); returns what was hit.
    fn move_forward(&mut self) -> Option<Obstacle> {
        let Pose { x, y, .. } = self.pose;
        let (c, s) = (self.cos_theta, self.sin_theta);
        let ex = x + c * SPEED;
        let ey = y + s * SPEED;
        let rev = self.config.revision;
        let mut best = f64::INFINITY;
        let mut best_k = usize::MAX;
        for (k, seg) in self.arena.collidable.iter().enumerate() {
            let d = super::geometry::intersect(x, y, ex, ey, seg, rev);
            if d < best {
                best = d;
                best_k = k;
            }
        }
        if best_k == usize::MAX {
            self.pose.x += c * SPEED;
            self.pose.y += s * SPEED;
            None
        } else {
            let travel = best.max(STOP_MARGIN) - STOP_MARGIN;
            self.pose.x += c * travel;
            self.pose.y += s * travel;
            Some(self.arena.collidable_kind[best_k])
        }
    }

    /// Shaping bonus at the post-action position (§B.3).
    fn bonus(&mut self) -> f64 {
        match self.config.reward {
            RewardShaping::Goal => 0.0,
            RewardShaping::DistanceReward { scale, normaliser } => {
                let dx = GOAL_CENTRE[0] - self.pose.x;
                let dy = GOAL_CENTRE[1] - self.pose.y;
                let d = (dx * dx + dy * dy).sqrt();
                scale * (normaliser - d) / normaliser
            }
            RewardShaping::ExploreBonus { bonus } => {
                let cell = explore_cell(self.pose.x) + 5 * explore_cell(self.pose.y);
                let bit = 1u32 << cell;
                if self.visited & bit == 0 {
                    self.visited |= bit;
                    bonus
                } else {
                    0.0
                }
            }
        }
    }

    /// Ray casting (§A.5) into the observation buffer.
    ///
    /// Ray directions come from the heading's `cos`/`sin` rotated by each ray's fixed offset, which
    /// saves 24 libm calls per step and differs from the reference's per-ray `cos(φ_i)` by about one
    /// ulp — far below the 1e-6 conformance tolerance.
    fn cast_rays(&mut self) {
        let (x1, y1) = (self.pose.x, self.pose.y);
        let len = self.config.revision.ray_length();
        let mut x2 = [0.0; NUM_RAYS];
        let mut y2 = [0.0; NUM_RAYS];
        for i in 0..NUM_RAYS {
            let (co, so) = self.ray_rotation[i];
            let c = self.cos_theta * co - self.sin_theta * so;
            let s = self.sin_theta * co + self.cos_theta * so;
            x2[i] = x1 + len * c;
            y2[i] = y1 + len * s;
        }
        let (best, colour) = nearest_walls(&self.arena, self.config.revision, (x1, y1), &x2, &y2);
        let (colours, distances) = self.obs.split_at_mut(NUM_RAYS);
        colours.copy_from_slice(&colour);
        for (o, d) in distances.iter_mut().zip(best) {
            *o = d / MAX_LEN;
        }
    }

    /// Writes everything that determines future steps (pose, episode counters, RNG).
    pub fn save(&self, w: &mut crate::snapshot::Writer) {
        self.rng.save(w);
        w.f64s(&[
            self.pose.x,
            self.pose.y,
            self.pose.theta,
            self.start_position[0],
            self.start_position[1],
        ]);
        w.u32(self.steps);
        w.u32(self.visited);
    }

    /// Restores what [`MazeEnv::save`] wrote; the observation is recomputed from the pose.
    pub fn load(
        &mut self,
        r: &mut crate::snapshot::Reader,
    ) -> Result<(), crate::snapshot::SnapshotError> {
        self.rng = Mt19937::load(r)?;
        let mut v = [0.0; 5];
        r.f64s_into(&mut v)?;
        self.pose.x = v[0];
        self.pose.y = v[1];
        self.set_heading(v[2]);
        self.start_position = [v[3], v[4]];
        self.steps = r.u32()?;
        self.visited = r.u32()?;
        self.cast_rays();
        Ok(())
    }
}

/// Each ray's nearest visible segment, from `origin` to the ends `(x2, y2)`: its distance (`+∞`
/// if none) and colour value (the first segment's if none); the first segment wins ties. On CPUs
/// with AVX2 four rays at a time ([`intersect4`](super::geometry::intersect4)), the same bits.
#[inline(always)]
fn nearest_walls(
    arena: &Arena,
    rev: Revision,
    origin: (f64, f64),
    x2: &[f64; NUM_RAYS],
    y2: &[f64; NUM_RAYS],
) -> ([f64; NUM_RAYS], [f64; NUM_RAYS]) {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2.
        return unsafe { nearest_walls_avx2(arena, rev, origin, x2, y2) };
    }
    nearest_walls_scalar(arena, rev, origin, x2, y2)
}

/// [`nearest_walls`] one ray at a time: the reference the AVX2 path is tested against.
fn nearest_walls_scalar(
    arena: &Arena,
    rev: Revision,
    (x1, y1): (f64, f64),
    x2: &[f64; NUM_RAYS],
    y2: &[f64; NUM_RAYS],
) -> ([f64; NUM_RAYS], [f64; NUM_RAYS]) {
    let mut best = [f64::INFINITY; NUM_RAYS];
    let mut colour = [arena.visible_colour[0].obs_value(); NUM_RAYS];
    for (seg, seg_colour) in arena.visible.iter().zip(&arena.visible_colour) {
        let value = seg_colour.obs_value();
        for i in 0..NUM_RAYS {
            let d = super::geometry::intersect(x1, y1, x2[i], y2[i], seg, rev);
            if d < best[i] {
                best[i] = d;
                colour[i] = value;
            }
        }
    }
    (best, colour)
}

/// [`nearest_walls`] four rays to an f64 lane: a lane takes a segment's distance and colour where
/// it is below the lane's best (`<`, as the scalar code, so the first of equal distances stays).
///
/// # Safety
/// The CPU must have AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn nearest_walls_avx2(
    arena: &Arena,
    rev: Revision,
    (x1, y1): (f64, f64),
    x2: &[f64; NUM_RAYS],
    y2: &[f64; NUM_RAYS],
) -> ([f64; NUM_RAYS], [f64; NUM_RAYS]) {
    use std::arch::x86_64::{
        _mm256_blendv_pd, _mm256_cmp_pd, _mm256_loadu_pd, _mm256_set1_pd, _mm256_storeu_pd,
        _CMP_LT_OQ,
    };
    const _: () = assert!(NUM_RAYS % 4 == 0);
    let mut best = [f64::INFINITY; NUM_RAYS];
    let mut colour = [arena.visible_colour[0].obs_value(); NUM_RAYS];
    for j in (0..NUM_RAYS).step_by(4) {
        let (ex, ey) = (
            _mm256_loadu_pd(x2[j..j + 4].as_ptr()),
            _mm256_loadu_pd(y2[j..j + 4].as_ptr()),
        );
        let mut b = _mm256_set1_pd(f64::INFINITY);
        let mut c = _mm256_set1_pd(colour[j]);
        for (seg, seg_colour) in arena.visible.iter().zip(&arena.visible_colour) {
            let d = super::geometry::intersect4(x1, y1, ex, ey, seg, rev);
            let nearer = _mm256_cmp_pd::<_CMP_LT_OQ>(d, b);
            b = _mm256_blendv_pd(b, d, nearer);
            c = _mm256_blendv_pd(c, _mm256_set1_pd(seg_colour.obs_value()), nearer);
        }
        _mm256_storeu_pd(best[j..j + 4].as_mut_ptr(), b);
        _mm256_storeu_pd(colour[j..j + 4].as_mut_ptr(), c);
    }
    (best, colour)
}

/// Cell index of the explore-bonus grid along one axis: first edge above `v`, minus one (4 if none).
fn explore_cell(v: f64) -> u32 {
    EXPLORE_EDGES
        .iter()
        .position(|&e| v < e)
        .map_or(4, |k| k.saturating_sub(1) as u32)
}

/// Draws a start by the reference's rejection sampler: x, then y, until far enough from the goal; then
/// the heading `wrap(U(0, 2π))`.
pub fn sample_start(rng: &mut Mt19937, rule: StartRule) -> Pose {
    let (lo, hi, anchor, min_dist) = match rule {
        StartRule::Code => (4.0, 296.0, GOAL_CENTRE, 30.0),
        StartRule::PaperText => (30.0, 270.0, GOAL_CORNER, 50.0),
    };
    loop {
        let x = rng.uniform(lo, hi);
        let y = rng.uniform(lo, hi);
        let dx = anchor[0] - x;
        let dy = anchor[1] - y;
        if (dx * dx + dy * dy).sqrt() > min_dist {
            let theta = wrap(rng.uniform(0.0, 2.0 * PI));
            return Pose { x, y, theta };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::maze::arena::{Side, WallColours};
    use crate::maze::geometry::intersect;

    /// The AVX2 rays give the scalar rays' distances and colours bit for bit: every wall colouring
    /// with and without each poster, both revisions, random origins (the rim included) and
    /// headings, and origins on a wall.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx2_rays_are_the_scalar_rays() {
        if !std::is_x86_feature_detected!("avx2") {
            return;
        }
        let mut rng = crate::maze::rng::FastRng::new(5);
        let mut u = |lo: f64, hi: f64| lo + (hi - lo) * rng.next_f64();
        let posters = [
            None,
            Some(Side::East),
            Some(Side::North),
            Some(Side::West),
            Some(Side::South),
        ];
        let (mut finite, mut ties) = (0, 0);
        for walls in WallColours::ALL {
            for poster in posters {
                let arena = Arena::new(Layout { walls, poster });
                for rev in [Revision::Training, Revision::PpoAux] {
                    let offsets = rev.ray_offsets();
                    for k in 0..2_000 {
                        let (x1, y1) = match k % 4 {
                            0 => (0.0, u(0.0, 300.0)),
                            1 => (u(0.0, 300.0), 300.0),
                            _ => (u(0.0, 300.0), u(0.0, 300.0)),
                        };
                        let theta = u(-PI, PI);
                        let len = rev.ray_length();
                        let mut x2 = offsets.map(|o| x1 + len * (theta + o).cos());
                        let mut y2 = offsets.map(|o| y1 + len * (theta + o).sin());
                        if k % 4 == 3 {
                            // Rays that end in the walls' corners (two walls at the same
                            // distance, where the first must stay) and on the segments' ends.
                            let (lo, hi) = (arena.visible[0].x3, arena.visible[3].x3);
                            let corners = [(lo, lo), (lo, hi), (hi, lo), (hi, hi)];
                            for (i, &(cx, cy)) in corners.iter().enumerate() {
                                (x2[i], y2[i]) = (cx, cy);
                            }
                            for (i, seg) in arena.visible.iter().enumerate() {
                                (x2[i + 4], y2[i + 4]) = (seg.x4, seg.y4);
                            }
                        }
                        let a = nearest_walls_scalar(&arena, rev, (x1, y1), &x2, &y2);
                        ties += (0..NUM_RAYS)
                            .filter(|&i| {
                                let d = |s| intersect(x1, y1, x2[i], y2[i], s, rev);
                                let ds: Vec<f64> = arena.visible.iter().map(d).collect();
                                ds.iter().filter(|&&v| v == a.0[i]).count() > 1
                            })
                            .count();
                        // SAFETY: AVX2 was detected above.
                        let b = unsafe { nearest_walls_avx2(&arena, rev, (x1, y1), &x2, &y2) };
                        for i in 0..NUM_RAYS {
                            assert_eq!(a.0[i].to_bits(), b.0[i].to_bits(), "distance, ray {i}");
                            assert_eq!(a.1[i].to_bits(), b.1[i].to_bits(), "colour, ray {i}");
                            finite += usize::from(a.0[i].is_finite());
                        }
                    }
                }
            }
        }
        assert!(finite > 500_000, "the rays must hit walls ({finite})");
        assert!(ties > 10_000, "the cases must include ties ({ties})");
    }
}
