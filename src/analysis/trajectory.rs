//! Episodes read from a trajectory table, checked row by row.
//!
//! The schema is the one `rollout-collect` writes and `mwm-pipe tool classify` accepts: `episode`
//! (i64), `t` (i64, 0 = the start pose), `x`, `y`, `heading` (f64), `action` (i64, null at t = 0),
//! `reward` (f64, 1.0 on the goal step, null at t = 0). Rows may come in any order; extra columns are
//! ignored; poses must lie in the arena ([`pose_out_of_range`]). Every problem names the column, and the episode and `t` where it lies, because these
//! tables also come from other tools (pandas, polars, animal trackers).

use crate::maze::geometry::ARENA_SIZE;
use crate::schemas::rollout_collect::Trajectories;
use crate::table::{Column, Table};
use std::collections::BTreeMap;

/// Largest heading magnitude (radians) a pose may have: unwrapped headings of long episodes stay in
/// the hundreds, and beyond ~1e15 an f64 angle no longer has a meaningful direction.
pub const MAX_HEADING: f64 = 1e4;

/// The range a pose column must lie in, as text for the error, if `value` is outside it: positions
/// within one arena width of the arena ([0, 300]² in the simulator's units, so [−300, 600]) and
/// headings within ±[`MAX_HEADING`]. A value beyond is not a pose in this maze (wrong units, a
/// tracker glitch); the readers refuse the table naming where it lies rather than score or
/// classify it.
pub fn pose_out_of_range(column: &str, value: f64) -> Option<String> {
    let ok = match column {
        "heading" => value.abs() <= MAX_HEADING,
        _ => (-ARENA_SIZE..=2.0 * ARENA_SIZE).contains(&value),
    };
    let allowed = match column {
        "heading" => format!("±{MAX_HEADING:e} rad"),
        _ => format!(
            "[{}, {}] (the arena is [0, {ARENA_SIZE}], give or take its width)",
            -ARENA_SIZE,
            2.0 * ARENA_SIZE
        ),
    };
    (!ok).then_some(allowed)
}

/// One episode: its poses in order of `t` (the start first), and the action and reward into each.
#[derive(Debug, Clone, PartialEq)]
pub struct Episode {
    pub episode: i64,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub heading: Vec<f64>,
    /// Per pose; `None` at the start.
    pub action: Vec<Option<i64>>,
    /// Whether the goal was reached (a reward of 1 on the last step).
    pub success: bool,
}

impl Episode {
    /// Actions taken (poses − 1).
    pub fn length(&self) -> usize {
        self.x.len().saturating_sub(1)
    }
}

/// A trajectory table that cannot be read as episodes.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum TrajectoryError {
    #[error("{origin}: the table has no rows")]
    Empty { origin: String },
    #[error("{origin}: column `{column}` is missing (needed: {needed})")]
    MissingColumn {
        origin: String,
        column: String,
        needed: String,
    },
    #[error("{origin}: column `{column}` has type {found}, expected {expected}")]
    WrongType {
        origin: String,
        column: String,
        found: String,
        expected: &'static str,
    },
    #[error("{origin}: column `{column}` is null in episode {episode} at t = {t}{why}")]
    Null {
        origin: String,
        column: String,
        episode: i64,
        t: i64,
        why: &'static str,
    },
    #[error("{origin}: column `{column}` is not a finite number in episode {episode} at t = {t}")]
    NotFinite {
        origin: String,
        column: String,
        episode: i64,
        t: i64,
    },
    #[error("{origin}: column `{column}` is {value:e} in episode {episode} at t = {t}, outside {allowed}")]
    OutOfRange {
        origin: String,
        column: String,
        value: f64,
        episode: i64,
        t: i64,
        allowed: String,
    },
    #[error(
        "{origin}: the position in episode {episode} at t = {t} lies {distance:e} from the pool \
         centre, beyond {max} (--missing drop or interpolate treats it as a tracking gap)"
    )]
    FarOff {
        origin: String,
        episode: i64,
        t: i64,
        distance: f64,
        max: f64,
    },
    #[error("{origin}: episode {episode} has no start pose (no row with t = 0; its first is t = {first})")]
    NoStart {
        origin: String,
        episode: i64,
        first: i64,
    },
    #[error("{origin}: episode {episode}: {message}")]
    Steps {
        origin: String,
        episode: i64,
        message: String,
    },
    #[error("{origin}: column `{column}` is null in row {row}")]
    NullKey {
        origin: String,
        column: String,
        row: usize,
    },
}

/// Which columns are needed: the agent schema, or positions only (animal tracks).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Schema {
    /// episode, t, x, y, heading, action, reward.
    Agent,
    /// episode, t, x, y.
    Positions,
}

impl Schema {
    fn needed(self) -> &'static [&'static str] {
        match self {
            Schema::Agent => &["episode", "t", "x", "y", "heading", "action", "reward"],
            Schema::Positions => &["episode", "t", "x", "y"],
        }
    }
}

/// Integer column values, nullable or not (pandas and polars write every column as nullable).
fn ints(t: &Table, name: &str, origin: &str) -> Result<Vec<Option<i64>>, TrajectoryError> {
    match t.column(name) {
        Ok(Column::I64(v)) => Ok(v.iter().map(|&x| Some(x)).collect()),
        Ok(Column::OptI64(v)) => Ok(v.clone()),
        Ok(Column::U32(v)) => Ok(v.iter().map(|&x| Some(i64::from(x))).collect()),
        Ok(c) => Err(wrong(origin, name, c, "int64")),
        Err(_) => Err(missing(t, origin, name)),
    }
}

/// Float column values, nullable or not (float32 is widened).
fn floats(t: &Table, name: &str, origin: &str) -> Result<Vec<Option<f64>>, TrajectoryError> {
    match t.column(name) {
        Ok(Column::F64(v)) => Ok(v.iter().map(|&x| Some(x)).collect()),
        Ok(Column::OptF64(v)) => Ok(v.clone()),
        Ok(Column::F32(v)) => Ok(v.iter().map(|&x| Some(f64::from(x))).collect()),
        Ok(c) => Err(wrong(origin, name, c, "float64")),
        Err(_) => Err(missing(t, origin, name)),
    }
}

fn wrong(origin: &str, name: &str, c: &Column, expected: &'static str) -> TrajectoryError {
    TrajectoryError::WrongType {
        origin: origin.into(),
        column: name.into(),
        found: c.column_type().arrow_name().into(),
        expected,
    }
}

fn missing(t: &Table, origin: &str, name: &str) -> TrajectoryError {
    let needed = if t.column("heading").is_ok() || name == "heading" {
        Schema::Agent.needed().join(", ")
    } else {
        Schema::Positions.needed().join(", ")
    };
    TrajectoryError::MissingColumn {
        origin: origin.into(),
        column: name.into(),
        needed,
    }
}

/// `(t, row)` of each of `rows`, by episode number, each episode in order of `t`.
fn by_episode(
    rows: impl Iterator<Item = usize>,
    episode: &[Option<i64>],
    t: &[Option<i64>],
    origin: &str,
) -> Result<BTreeMap<i64, Vec<(i64, usize)>>, TrajectoryError> {
    let mut groups: BTreeMap<i64, Vec<(i64, usize)>> = BTreeMap::new();
    for r in rows {
        let key = |column: &str, v: Option<i64>| {
            v.ok_or_else(|| TrajectoryError::NullKey {
                origin: origin.into(),
                column: column.into(),
                row: r,
            })
        };
        groups
            .entry(key("episode", episode[r])?)
            .or_default()
            .push((key("t", t[r])?, r));
    }
    for steps in groups.values_mut() {
        steps.sort_unstable();
    }
    Ok(groups)
}

/// The episodes of `rows` of `table` (all rows when `rows` is `None`), sorted by episode number.
/// With [`Schema::Positions`], `heading` comes from the motion (the direction of the last move;
/// the first move's for the start) and `action`/`reward` are absent (`success` = false).
pub fn read_episodes(
    table: &Table,
    rows: Option<&[usize]>,
    schema: Schema,
    origin: &str,
) -> Result<Vec<Episode>, TrajectoryError> {
    let n = table.num_rows();
    let all: Vec<usize>;
    let rows = match rows {
        Some(r) => r,
        None => {
            all = (0..n).collect();
            &all
        }
    };
    for name in schema.needed() {
        if table.column(name).is_err() {
            return Err(missing(table, origin, name));
        }
    }
    if rows.is_empty() {
        return Err(TrajectoryError::Empty {
            origin: origin.into(),
        });
    }
    let episode = ints(table, "episode", origin)?;
    let t = ints(table, "t", origin)?;
    let x = floats(table, "x", origin)?;
    let y = floats(table, "y", origin)?;
    let agent = schema == Schema::Agent;
    let (heading, action, reward) = if agent {
        (
            floats(table, "heading", origin)?,
            ints(table, "action", origin)?,
            floats(table, "reward", origin)?,
        )
    } else {
        (Vec::new(), Vec::new(), Vec::new())
    };
    let poses = Poses {
        episode,
        t,
        x,
        y,
        heading,
        action,
        reward,
        agent,
    };
    episodes_of(&poses, rows, origin)
}

/// The episodes of `rows` of a rollout-collect `trajectories` table, read and checked as
/// [`read_episodes`] reads a table of the agent schema. The columns are the contract's fields
/// (src/schemas/rollout_collect.rs), so a column renamed there fails to compile here.
pub fn rollout_episodes(
    traj: &Trajectories,
    rows: &[usize],
    origin: &str,
) -> Result<Vec<Episode>, TrajectoryError> {
    if rows.is_empty() {
        return Err(TrajectoryError::Empty {
            origin: origin.into(),
        });
    }
    // Only `rows`, renumbered in their order: the poses' order within an episode, and every
    // check, are the same as on the whole table (no error names a row of a non-null key).
    let present = |v: &[f64]| -> Vec<Option<f64>> { rows.iter().map(|&r| Some(v[r])).collect() };
    let poses = Poses {
        episode: rows.iter().map(|&r| Some(traj.episode[r])).collect(),
        t: rows.iter().map(|&r| Some(traj.t[r])).collect(),
        x: present(&traj.x),
        y: present(&traj.y),
        heading: present(&traj.heading),
        action: rows.iter().map(|&r| traj.action[r]).collect(),
        reward: rows.iter().map(|&r| traj.reward[r]).collect(),
        agent: true,
    };
    let renumbered: Vec<usize> = (0..rows.len()).collect();
    episodes_of(&poses, &renumbered, origin)
}

/// A trajectory table's columns, nullable as other tools write them: what episodes are read from.
struct Poses {
    episode: Vec<Option<i64>>,
    t: Vec<Option<i64>>,
    x: Vec<Option<f64>>,
    y: Vec<Option<f64>>,
    /// Empty unless `agent`.
    heading: Vec<Option<f64>>,
    action: Vec<Option<i64>>,
    reward: Vec<Option<f64>>,
    /// The agent schema (else positions only: headings from the motion, no actions).
    agent: bool,
}

/// The episodes of `rows` of `p` (not empty), sorted by episode number (see [`read_episodes`]).
fn episodes_of(p: &Poses, rows: &[usize], origin: &str) -> Result<Vec<Episode>, TrajectoryError> {
    let Poses {
        episode,
        t,
        x,
        y,
        heading,
        action,
        reward,
        agent,
    } = p;
    let agent = *agent;
    let groups = by_episode(rows.iter().copied(), episode, t, origin)?;
    let mut out = Vec::with_capacity(groups.len());
    for (e, steps) in groups {
        let first = steps[0].0;
        if first < 0 {
            return Err(TrajectoryError::Steps {
                origin: origin.into(),
                episode: e,
                message: format!(
                    "a row has t = {first}: t counts the steps from the start pose at t = 0, so \
                     it is never negative"
                ),
            });
        }
        if first != 0 {
            return Err(TrajectoryError::NoStart {
                origin: origin.into(),
                episode: e,
                first,
            });
        }
        for (k, pair) in steps.windows(2).enumerate() {
            let (a, b) = (pair[0].0, pair[1].0);
            if a == b || b != a + 1 {
                let message = if a == b {
                    format!("two rows at t = {a} (a table of several checkpoints or runs must be split by them first)")
                } else {
                    format!("t jumps from {a} to {b} (row {} of the episode)", k + 1)
                };
                return Err(TrajectoryError::Steps {
                    origin: origin.into(),
                    episode: e,
                    message,
                });
            }
        }
        let finite = |column: &str, v: &[Option<f64>], r: usize, step: i64, nullable: bool| match v
            [r]
        {
            Some(z) if z.is_finite() && column != "reward" => match pose_out_of_range(column, z) {
                None => Ok(Some(z)),
                Some(allowed) => Err(TrajectoryError::OutOfRange {
                    origin: origin.into(),
                    column: column.into(),
                    value: z,
                    episode: e,
                    t: step,
                    allowed,
                }),
            },
            Some(z) if z.is_finite() => Ok(Some(z)),
            Some(_) => Err(TrajectoryError::NotFinite {
                origin: origin.into(),
                column: column.into(),
                episode: e,
                t: step,
            }),
            None if nullable => Ok(None),
            None => Err(TrajectoryError::Null {
                origin: origin.into(),
                column: column.into(),
                episode: e,
                t: step,
                why: "",
            }),
        };
        let len = steps.len();
        let mut ep = Episode {
            episode: e,
            x: Vec::with_capacity(len),
            y: Vec::with_capacity(len),
            heading: Vec::with_capacity(len),
            action: Vec::with_capacity(len),
            success: false,
        };
        for &(step, r) in &steps {
            ep.x.push(finite("x", x, r, step, false)?.unwrap_or_default());
            ep.y.push(finite("y", y, r, step, false)?.unwrap_or_default());
            if agent {
                ep.heading
                    .push(finite("heading", heading, r, step, false)?.unwrap_or_default());
                let rew = finite("reward", reward, r, step, true)?;
                if step > 0 {
                    let a = action[r].ok_or_else(|| TrajectoryError::Null {
                        origin: origin.into(),
                        column: "action".into(),
                        episode: e,
                        t: step,
                        why: " (only the start pose, t = 0, has no action)",
                    })?;
                    if !(0..4).contains(&a) {
                        return Err(TrajectoryError::Steps {
                            origin: origin.into(),
                            episode: e,
                            message: format!("action {a} at t = {step} is not 0–3 (right, forward, left, nothing)"),
                        });
                    }
                    ep.action.push(Some(a));
                    if rew.is_none() {
                        return Err(TrajectoryError::Null {
                            origin: origin.into(),
                            column: "reward".into(),
                            episode: e,
                            t: step,
                            why: " (only the start pose, t = 0, has no reward)",
                        });
                    }
                    ep.success = rew == Some(1.0);
                } else {
                    ep.action.push(None);
                }
            }
        }
        if !agent {
            ep.heading = motion_headings(&ep.x, &ep.y);
        }
        out.push(ep);
    }
    Ok(out)
}

/// What reading an animal track does with a sample whose `x` or `y` is missing (null or not
/// finite: a tracker that lost the animal), and with a `time` that does not rise.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Missing {
    /// Leave the sample out (the default): the track goes on from the next sample it has.
    Drop,
    /// Fill it in on the straight line between the samples before and after it (linear in `time`
    /// when the table has one, else in `t`); a gap at either end of a track is left out.
    Interpolate,
    /// Refuse the file, naming the episode and `t` (every sample must be there).
    Error,
}

impl Missing {
    const ALL: [Missing; 3] = [Missing::Drop, Missing::Interpolate, Missing::Error];

    /// The name `--missing` takes.
    pub fn name(self) -> &'static str {
        match self {
            Missing::Drop => "drop",
            Missing::Interpolate => "interpolate",
            Missing::Error => "error",
        }
    }
}

impl std::str::FromStr for Missing {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Missing::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| {
                format!("`{s}` is not a missing-sample policy: drop, interpolate or error")
            })
    }
}

/// One animal track as read: its samples in order of `t`, each with its time in seconds when the
/// table has a `time` column.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    pub episode: i64,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub time: Option<Vec<f64>>,
}

/// Where a track's positions can lie: within `max` of `centre`, in the track's own units. A sample
/// beyond is no position of the animal (a reflection the tracker followed, a lost frame exported as
/// a far-off value) and is handled as a missing sample under the [`Missing`] policy.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reach {
    pub centre: [f64; 2],
    pub max: f64,
}

impl Reach {
    fn holds(&self, x: f64, y: f64) -> bool {
        (x - self.centre[0]).hypot(y - self.centre[1]) <= self.max
    }
}

/// What reading the tracks repaired, for the note the tool prints and the output's metadata.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Repairs {
    /// Samples left out for a missing position.
    pub dropped: usize,
    /// Samples filled in.
    pub interpolated: usize,
    /// Samples left out because their time was missing or did not rise (a repeated timestamp).
    pub untimed: usize,
    /// Samples whose position lay beyond the [`Reach`] (also counted as dropped or interpolated).
    pub outside: usize,
    /// Tracks with any of the above.
    pub tracks: usize,
}

/// Animal tracks (columns episode, t, x, y, optionally time in seconds) with missing samples
/// handled by `missing`. Rows may come in any order; each episode is sorted by `t`, which must not
/// repeat. A track starts at its first sample with a position (not necessarily `t = 0`: trackers
/// often lose the animal at the release); gaps in `t` are allowed (frames the tracker skipped). A
/// position beyond `reach` counts as missing.
pub fn read_tracks(
    table: &Table,
    origin: &str,
    missing: Missing,
    reach: Option<Reach>,
) -> Result<(Vec<Track>, Repairs), TrajectoryError> {
    for name in Schema::Positions.needed() {
        if table.column(name).is_err() {
            return Err(self::missing(table, origin, name));
        }
    }
    let n = table.num_rows();
    if n == 0 {
        return Err(TrajectoryError::Empty {
            origin: origin.into(),
        });
    }
    let episode = ints(table, "episode", origin)?;
    let t = ints(table, "t", origin)?;
    let x = floats(table, "x", origin)?;
    let y = floats(table, "y", origin)?;
    let time = match table.column("time") {
        Ok(_) => Some(floats(table, "time", origin)?),
        Err(_) => None,
    };
    let groups = by_episode(0..n, &episode, &t, origin)?;
    let mut repairs = Repairs::default();
    let mut out = Vec::with_capacity(groups.len());
    for (e, steps) in groups {
        if let Some(w) = steps.windows(2).find(|w| w[0].0 == w[1].0) {
            return Err(TrajectoryError::Steps {
                origin: origin.into(),
                episode: e,
                message: format!("two rows at t = {}", w[0].0),
            });
        }
        let before = repairs;
        let valid = |v: &[Option<f64>], r: usize| v[r].filter(|z| z.is_finite());
        // Samples whose time is missing or does not rise go first (they cannot be placed).
        let mut last_time = f64::NEG_INFINITY;
        let mut kept: Vec<(i64, usize)> = Vec::with_capacity(steps.len());
        for &(step, r) in &steps {
            if let Some(time) = &time {
                match valid(time, r) {
                    Some(s) if s > last_time => last_time = s,
                    _ if missing == Missing::Error => {
                        return Err(TrajectoryError::Steps {
                            origin: origin.into(),
                            episode: e,
                            message: format!(
                                "time at t = {step} is missing or does not rise (--missing drop \
                                 leaves such samples out)"
                            ),
                        })
                    }
                    _ => {
                        repairs.untimed += 1;
                        continue;
                    }
                }
            }
            kept.push((step, r));
        }
        let finite = |r: usize| valid(&x, r).is_some() && valid(&y, r).is_some();
        let inside = |r: usize| {
            reach.is_none_or(|reach| {
                reach.holds(
                    valid(&x, r).unwrap_or_default(),
                    valid(&y, r).unwrap_or_default(),
                )
            })
        };
        let has = |r: usize| finite(r) && inside(r);
        let abscissa = |(step, r): (i64, usize)| {
            time.as_ref()
                .and_then(|tv| valid(tv, r))
                .unwrap_or(step as f64)
        };
        let mut track = Track {
            episode: e,
            x: Vec::new(),
            y: Vec::new(),
            time: time.as_ref().map(|_| Vec::new()),
        };
        for (k, &(step, r)) in kept.iter().enumerate() {
            let (px, py) = if has(r) {
                (
                    valid(&x, r).unwrap_or_default(),
                    valid(&y, r).unwrap_or_default(),
                )
            } else {
                // A finite position here lies beyond the reach.
                let far = if finite(r) { reach } else { None };
                if far.is_some() {
                    repairs.outside += 1;
                }
                let column = if valid(&x, r).is_none() { "x" } else { "y" };
                let prev = kept[..k].iter().rev().find(|s| has(s.1));
                let next = kept[k + 1..].iter().find(|s| has(s.1));
                match (missing, prev, next) {
                    (Missing::Error, _, _) => {
                        if let Some(reach) = far {
                            let (px, py) = (
                                valid(&x, r).unwrap_or_default(),
                                valid(&y, r).unwrap_or_default(),
                            );
                            return Err(TrajectoryError::FarOff {
                                origin: origin.into(),
                                episode: e,
                                t: step,
                                distance: (px - reach.centre[0]).hypot(py - reach.centre[1]),
                                max: reach.max,
                            });
                        }
                        let present = if column == "x" { x[r] } else { y[r] };
                        return Err(if present.is_some() {
                            TrajectoryError::NotFinite {
                                origin: origin.into(),
                                column: column.into(),
                                episode: e,
                                t: step,
                            }
                        } else {
                            TrajectoryError::Null {
                                origin: origin.into(),
                                column: column.into(),
                                episode: e,
                                t: step,
                                why: " (--missing drop or interpolate handles tracking gaps)",
                            }
                        });
                    }
                    (Missing::Interpolate, Some(&a), Some(&b)) => {
                        let (ta, tb, tk) = (abscissa(a), abscissa(b), abscissa((step, r)));
                        let w = (tk - ta) / (tb - ta);
                        let lerp = |v: &[Option<f64>]| {
                            let (va, vb) = (
                                valid(v, a.1).unwrap_or_default(),
                                valid(v, b.1).unwrap_or_default(),
                            );
                            va + w * (vb - va)
                        };
                        repairs.interpolated += 1;
                        (lerp(&x), lerp(&y))
                    }
                    _ => {
                        repairs.dropped += 1;
                        continue;
                    }
                }
            };
            track.x.push(px);
            track.y.push(py);
            if let Some(tv) = &mut track.time {
                tv.push(abscissa((step, r)));
            }
        }
        if repairs != before {
            repairs.tracks += 1;
        }
        out.push(track);
    }
    Ok((out, repairs))
}

/// The seven columns of the trajectory schema, filled row by row (rollout-collect's `trajectories`,
/// labelling samples), appended to a table in schema order.
#[derive(Debug, Default)]
pub struct PoseColumns {
    pub episode: Vec<i64>,
    pub t: Vec<i64>,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub heading: Vec<f64>,
    pub action: Vec<Option<i64>>,
    pub reward: Vec<Option<f64>>,
}

impl PoseColumns {
    /// `table` with episode, t, x, y, heading, action, reward appended.
    pub fn append_to(self, table: Table) -> Table {
        table
            .with("episode", Column::I64(self.episode))
            .with("t", Column::I64(self.t))
            .with("x", Column::F64(self.x))
            .with("y", Column::F64(self.y))
            .with("heading", Column::F64(self.heading))
            .with("action", Column::OptI64(self.action))
            .with("reward", Column::OptF64(self.reward))
    }
}

/// Headings from motion: each pose faces the way it last moved; poses before the first move face the
/// first move's direction (0 if the track never moves).
pub fn motion_headings(x: &[f64], y: &[f64]) -> Vec<f64> {
    let n = x.len();
    let mut h = vec![f64::NAN; n];
    let mut last = f64::NAN;
    for k in 1..n {
        let (dx, dy) = (x[k] - x[k - 1], y[k] - y[k - 1]);
        if dx != 0.0 || dy != 0.0 {
            last = dy.atan2(dx);
        }
        h[k] = last;
    }
    let first = h.iter().copied().find(|v| !v.is_nan()).unwrap_or(0.0);
    for v in &mut h {
        if v.is_nan() {
            *v = first;
        }
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table() -> Table {
        Table::new("traj")
            .with("episode", Column::I64(vec![1, 1, 0, 0, 1]))
            .with("t", Column::I64(vec![1, 0, 0, 1, 2]))
            .with("x", Column::F64(vec![11.0, 10.0, 50.0, 50.0, 12.0]))
            .with("y", Column::F64(vec![20.0; 5]))
            .with("heading", Column::F64(vec![0.0; 5]))
            .with(
                "action",
                Column::OptI64(vec![Some(1), None, None, Some(0), Some(1)]),
            )
            .with(
                "reward",
                Column::OptF64(vec![Some(0.0), None, None, Some(0.0), Some(1.0)]),
            )
            .with("extra", Column::Str(vec!["ignored".into(); 5]))
    }

    #[test]
    fn rows_in_any_order_make_episodes_in_order_of_t() {
        let eps = read_episodes(&table(), None, Schema::Agent, "f").unwrap();
        assert_eq!(eps.len(), 2);
        assert_eq!(
            (eps[0].episode, eps[0].length(), eps[0].success),
            (0, 1, false)
        );
        assert_eq!(eps[1].x, vec![10.0, 11.0, 12.0]);
        assert_eq!(eps[1].action, vec![None, Some(1), Some(1)]);
        assert!(eps[1].success);
    }

    #[test]
    fn motion_headings_follow_the_last_move() {
        let h = motion_headings(&[0.0, 0.0, 1.0, 1.0, 1.0], &[0.0, 0.0, 0.0, 0.0, 1.0]);
        let q = std::f64::consts::FRAC_PI_2;
        assert_eq!(h, vec![0.0, 0.0, 0.0, 0.0, q]);
    }

    #[test]
    fn poses_far_outside_the_arena_are_refused_naming_episode_and_t() {
        let with = |column: &str, value: f64| {
            let mut t = table();
            let Ok(Column::F64(v)) = t.column(column).cloned() else {
                panic!("{column}")
            };
            let mut v = v;
            v[0] = value; // episode 1, t = 1
            t.columns.retain(|(n, _)| n != column);
            t.with(column, Column::F64(v))
        };
        for (column, value, want) in [
            (
                "x",
                1e6,
                "column `x` is 1e6 in episode 1 at t = 1, outside [-300, 600]",
            ),
            ("y", -1e3, "column `y` is -1e3 in episode 1 at t = 1"),
            (
                "heading",
                1e300,
                "column `heading` is 1e300 in episode 1 at t = 1, outside ±1e4 rad",
            ),
        ] {
            let e = read_episodes(&with(column, value), None, Schema::Agent, "f")
                .unwrap_err()
                .to_string();
            assert!(e.contains(want), "want {want}, got {e}");
        }
        // At the edges of the allowed range a pose is read as it is.
        let eps = read_episodes(&with("x", 600.0), None, Schema::Agent, "f").unwrap();
        assert_eq!(eps[1].x[1], 600.0);
        let eps = read_episodes(&with("heading", -MAX_HEADING), None, Schema::Agent, "f").unwrap();
        assert_eq!(eps[1].heading[1], -MAX_HEADING);
    }

    #[test]
    fn a_rollout_table_reads_as_the_same_table_read_by_column_names() {
        let t = table();
        let f64s = |name: &str| t.f64s(name).unwrap().clone();
        let mut traj = Trajectories {
            update: vec![3; 5],
            env_steps: vec![4800; 5],
            episode: t.i64s("episode").unwrap().clone(),
            t: t.i64s("t").unwrap().clone(),
            x: f64s("x"),
            y: f64s("y"),
            heading: f64s("heading"),
            action: t.opt_i64s("action").unwrap().clone(),
            reward: t.opt_f64s("reward").unwrap().clone(),
            actor0: vec![vec![0.5; 16]; 5],
        };
        let by_name = |traj: &Trajectories, rows: Option<&[usize]>| {
            read_episodes(&traj.clone().into_table(), rows, Schema::Agent, "f")
        };
        let all = [0, 1, 2, 3, 4];
        assert_eq!(rollout_episodes(&traj, &all, "f"), by_name(&traj, None));
        assert_eq!(rollout_episodes(&traj, &all, "f").unwrap().len(), 2);
        // A subset of the rows (one checkpoint's), and a pose that fails a check, alike.
        let episode_1 = [0, 1, 4];
        assert_eq!(
            rollout_episodes(&traj, &episode_1, "f"),
            by_name(&traj, Some(&episode_1[..]))
        );
        traj.x[4] = f64::NAN;
        let e = rollout_episodes(&traj, &episode_1, "f");
        assert!(e.is_err());
        assert_eq!(e, by_name(&traj, Some(&episode_1[..])));
        assert_eq!(
            rollout_episodes(&traj, &[], "f"),
            Err(TrajectoryError::Empty { origin: "f".into() })
        );
    }
}
