//! Representations across agents (Figs. 13 and 14): the agent scores (§K.7: a unit score's mean
//! over the agent's 16 first-layer units) of each condition over training, their fit against
//! late direct-strategy use (§I.6), and the example units whose maps the figures show.
//!
//! Pure shaping of what the representation-score stage wrote: an agent's scores per checkpoint
//! ([`AgentSeries`]), its units' scores ([`UnitSeries`]) and its maps ([`MapRows`]), each as the
//! columns of its table.

use super::stats::{linregress, mean, sample_sd};
use std::collections::BTreeMap;

/// Which of the two representations: place (§I.3's spatial score) or heading (§I.5's direction
/// score).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Representation {
    Spatial,
    Direction,
}

/// One agent's agent scores per checkpoint (the columns of its `agent` table).
#[derive(Debug, Clone, Copy)]
pub struct AgentSeries<'a> {
    /// The agent's condition (the report's `group_by` value).
    pub group: &'a str,
    pub env_steps: &'a [u64],
    pub spatial: &'a [f64],
    pub direction: &'a [f64],
    /// Per checkpoint the share of evaluation episodes classified `direct` (none without a
    /// classify input).
    pub direct: &'a [Option<f64>],
}

/// One condition at one checkpoint: its agents' agent scores, in input order.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckpointScores {
    pub group: String,
    pub env_steps: u64,
    pub spatial: Vec<f64>,
    pub direction: Vec<f64>,
}

impl CheckpointScores {
    /// The agents' scores of one representation.
    pub fn of(&self, r: Representation) -> &[f64] {
        match r {
            Representation::Spatial => &self.spatial,
            Representation::Direction => &self.direction,
        }
    }

    /// Mean and sample SD over agents of one representation's score (the SD is NaN for one
    /// agent): what Figs. 13B/14B draw and the `representation_scores` table holds.
    pub fn mean_sd(&self, r: Representation) -> (f64, f64) {
        let v = self.of(r);
        (mean(v), sample_sd(v))
    }
}

/// The agents' scores grouped by condition and checkpoint, ordered by condition then env steps
/// (Figs. 13B/14B: one series per condition over training).
pub fn by_condition(agents: &[AgentSeries]) -> Vec<CheckpointScores> {
    let mut by: BTreeMap<(String, u64), (Vec<f64>, Vec<f64>)> = BTreeMap::new();
    for a in agents {
        for ((&steps, &s), &d) in a.env_steps.iter().zip(a.spatial).zip(a.direction) {
            let e = by.entry((a.group.to_string(), steps)).or_default();
            e.0.push(s);
            e.1.push(d);
        }
    }
    by.into_iter()
        .map(
            |((group, env_steps), (spatial, direction))| CheckpointScores {
                group,
                env_steps,
                spatial,
                direction,
            },
        )
        .collect()
}

/// The row of `group` at the checkpoint nearest `steps` (the first of two as near), if the
/// group has any: the "late" scores the figures compare with the paper's at ≈2.4e6 steps.
pub fn nearest<'r>(
    rows: &'r [CheckpointScores],
    group: &str,
    steps: u64,
) -> Option<&'r CheckpointScores> {
    rows.iter()
        .filter(|r| r.group == group)
        .min_by_key(|r| r.env_steps.abs_diff(steps))
}

/// One agent at the checkpoint correlated with strategy use (§I.6): its scores and its share of
/// direct episodes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Correlated {
    /// Index of the agent in the slice given to [`correlated`].
    pub agent: usize,
    /// Index of the checkpoint in the agent's series.
    pub checkpoint: usize,
    pub spatial: f64,
    pub direction: f64,
    pub direct: f64,
}

impl Correlated {
    /// The agent's score of one representation.
    pub fn of(&self, r: Representation) -> f64 {
        match r {
            Representation::Spatial => self.spatial,
            Representation::Direction => self.direction,
        }
    }
}

/// Per agent, in order, its checkpoint nearest `steps` (the first of two as near) when that
/// checkpoint has a direct-strategy share; agents without one are left out (Figs. 13C/14C).
pub fn correlated(agents: &[AgentSeries], steps: u64) -> Vec<Correlated> {
    agents
        .iter()
        .enumerate()
        .filter_map(|(agent, a)| {
            let k = (0..a.env_steps.len()).min_by_key(|&k| a.env_steps[k].abs_diff(steps))?;
            Some(Correlated {
                agent,
                checkpoint: k,
                spatial: *a.spatial.get(k)?,
                direction: *a.direction.get(k)?,
                direct: (*a.direct.get(k)?)?,
            })
        })
        .collect()
}

/// Least-squares fit of direct-strategy share on one representation's agent score (§I.6: the
/// paper reports R² = 0.14 spatial, 0.35 direction over 129 agents).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DirectFit {
    pub score: Representation,
    /// Agents in the fit.
    pub agents: u64,
    pub slope: f64,
    pub intercept: f64,
    pub r2: f64,
}

/// The fits of direct share on the spatial and then the direction score over `points`, each
/// left out when there is none (fewer than two agents, or no spread in the score).
pub fn direct_fits(points: &[Correlated]) -> Vec<DirectFit> {
    let y: Vec<f64> = points.iter().map(|p| p.direct).collect();
    [Representation::Spatial, Representation::Direction]
        .into_iter()
        .filter_map(|score| {
            let x: Vec<f64> = points.iter().map(|p| p.of(score)).collect();
            let (slope, intercept, r2) = linregress(&x, &y)?;
            Some(DirectFit {
                score,
                agents: y.len() as u64,
                slope,
                intercept,
                r2,
            })
        })
        .collect()
}

/// One agent's per-unit scores of one representation (columns of its `scores` table).
#[derive(Debug, Clone, Copy)]
pub struct UnitSeries<'a> {
    pub env_steps: &'a [u64],
    pub unit: &'a [i64],
    pub score: &'a [f64],
}

/// One unit's score at one checkpoint of one agent.
#[derive(Debug, Clone, PartialEq)]
pub struct UnitScore {
    /// Index of the agent in the slice given to [`unit_scores`].
    pub agent: usize,
    pub env_steps: u64,
    pub unit: i64,
    pub score: f64,
}

/// Every unit's score over all agents and checkpoints, agent by agent in table order.
pub fn unit_scores(agents: &[UnitSeries]) -> Vec<UnitScore> {
    let mut v = Vec::new();
    for (agent, a) in agents.iter().enumerate() {
        for ((&env_steps, &unit), &score) in a.env_steps.iter().zip(a.unit).zip(a.score) {
            v.push(UnitScore {
                agent,
                env_steps,
                unit,
                score,
            });
        }
    }
    v
}

/// The example units of Figs. 13A/14A: per condition of `groups` (in page order) the
/// highest-scoring unit over its agents at the checkpoint nearest `early` and at the one nearest
/// `late` (the paper's early examples are at 1e5 and 2e5 steps, its late ones at ≈2.4e6); with
/// more than three conditions only the late one. At most six, none twice. `group_of` gives each
/// agent's condition.
pub fn pick_examples(
    units: &[UnitScore],
    group_of: &[String],
    groups: &[String],
    early: u64,
    late: u64,
) -> Vec<UnitScore> {
    let phases: &[u64] = if groups.len() <= 3 {
        &[early, late]
    } else {
        &[late]
    };
    let mut picked: Vec<UnitScore> = Vec::new();
    for g in groups {
        let mine: Vec<&UnitScore> = units
            .iter()
            .filter(|u| group_of.get(u.agent) == Some(g))
            .collect();
        for &target in phases {
            let Some(at) = mine
                .iter()
                .map(|u| u.env_steps)
                .min_by_key(|s| s.abs_diff(target))
            else {
                continue;
            };
            let best = mine
                .iter()
                .filter(|u| u.env_steps == at)
                .max_by(|a, b| a.score.total_cmp(&b.score));
            if let Some(&b) = best {
                if !picked.contains(b) {
                    picked.push(b.clone());
                }
            }
        }
    }
    picked.truncate(6);
    picked
}

/// One agent's maps (columns of its `maps` table: per checkpoint, unit, kind and cell a value).
#[derive(Debug, Clone, Copy)]
pub struct MapRows<'a> {
    pub env_steps: &'a [u64],
    pub unit: &'a [i64],
    /// `spatial` or `direction`.
    pub kind: &'a [String],
    pub cell: &'a [i64],
    pub value: &'a [f64],
}

/// The map of kind `kind` of `unit` at `env_steps`: `cells` values (900 grid points or 100
/// angles), NaN where the table has none; rows whose cell lies outside are ignored.
pub fn unit_map(maps: MapRows, env_steps: u64, unit: i64, kind: &str, cells: usize) -> Vec<f64> {
    let mut values = vec![f64::NAN; cells];
    let rows = maps
        .env_steps
        .iter()
        .zip(maps.unit)
        .zip(maps.kind)
        .zip(maps.cell)
        .zip(maps.value);
    for ((((&s, &u), k), &c), &v) in rows {
        if s == env_steps && u == unit && k == kind {
            if let Some(slot) = usize::try_from(c).ok().and_then(|i| values.get_mut(i)) {
                *slot = v;
            }
        }
    }
    values
}

#[cfg(test)]
mod tests {
    use super::*;

    fn series<'a>(
        group: &'a str,
        env_steps: &'a [u64],
        spatial: &'a [f64],
        direction: &'a [f64],
        direct: &'a [Option<f64>],
    ) -> AgentSeries<'a> {
        AgentSeries {
            group,
            env_steps,
            spatial,
            direction,
            direct,
        }
    }

    #[test]
    fn scores_group_by_condition_and_checkpoint_with_mean_and_sd() {
        let steps = [100, 200];
        let agents = [
            series("none", &steps, &[0.2, 0.4], &[0.1, 0.3], &[None, None]),
            series(
                "faced_wall",
                &steps,
                &[0.5, 0.7],
                &[0.6, 0.8],
                &[None, None],
            ),
            series("none", &steps, &[0.4, 0.8], &[0.3, 0.5], &[None, None]),
        ];
        let rows = by_condition(&agents);
        let keys: Vec<(&str, u64)> = rows
            .iter()
            .map(|r| (r.group.as_str(), r.env_steps))
            .collect();
        assert_eq!(
            keys,
            [
                ("faced_wall", 100),
                ("faced_wall", 200),
                ("none", 100),
                ("none", 200)
            ]
        );
        assert_eq!(rows[3].spatial, [0.4, 0.8]);
        assert_eq!(rows[3].direction, [0.3, 0.5]);
        let (m, sd) = rows[3].mean_sd(Representation::Spatial);
        // Mean 0.6, SD √((0.2² + 0.2²)/1) = 0.2√2.
        assert!((m - 0.6).abs() < 1e-12 && (sd - 0.2 * 2f64.sqrt()).abs() < 1e-12);
        let (m, sd) = rows[0].mean_sd(Representation::Direction);
        assert!((m - 0.6).abs() < 1e-12 && sd.is_nan(), "one agent: no SD");
        assert_eq!(nearest(&rows, "none", 160).map(|r| r.env_steps), Some(200));
        assert_eq!(
            nearest(&rows, "none", 150).map(|r| r.env_steps),
            Some(100),
            "a tie goes to the first"
        );
        assert!(nearest(&rows, "goal_distance", 150).is_none());
        assert!(by_condition(&[]).is_empty());
    }

    #[test]
    fn the_fit_uses_each_agents_nearest_checkpoint_with_a_direct_share() {
        let steps = [100, 1000];
        let agents = [
            series(
                "a",
                &steps,
                &[9.0, 1.0],
                &[9.0, 2.0],
                &[Some(9.0), Some(0.2)],
            ),
            series(
                "a",
                &steps,
                &[9.0, 2.0],
                &[9.0, 4.0],
                &[Some(9.0), Some(0.4)],
            ),
            // Its nearest checkpoint has no share: left out, not moved to another checkpoint.
            series("b", &steps, &[9.0, 3.0], &[9.0, 1.0], &[Some(9.0), None]),
            series(
                "b",
                &steps,
                &[9.0, 3.0],
                &[9.0, 5.0],
                &[Some(9.0), Some(0.6)],
            ),
        ];
        let points = correlated(&agents, 900);
        assert_eq!(
            points.iter().map(|p| p.agent).collect::<Vec<_>>(),
            [0, 1, 3]
        );
        assert!(points.iter().all(|p| p.checkpoint == 1));
        assert_eq!(points[2].of(Representation::Direction), 5.0);
        let fits = direct_fits(&points);
        assert_eq!(fits.len(), 2);
        // Spatial: y = 0.2x exactly.
        let s = fits[0];
        assert_eq!((s.score, s.agents), (Representation::Spatial, 3));
        assert!((s.slope - 0.2).abs() < 1e-12 && s.intercept.abs() < 1e-12);
        assert!((s.r2 - 1.0).abs() < 1e-12);
        // Direction: x = 2, 4, 5 → y = 0.2, 0.4, 0.6; slope Sxy/Sxx = 0.6/4.667.
        let d = fits[1];
        assert_eq!(d.score, Representation::Direction);
        assert!((d.slope - 0.6 / (14.0 / 3.0)).abs() < 1e-12);
        // Fewer than two agents: no fit.
        assert!(direct_fits(&points[..1]).is_empty());
        assert!(correlated(&[series("a", &[], &[], &[], &[])], 0).is_empty());
    }

    fn u(agent: usize, env_steps: u64, unit: i64, score: f64) -> UnitScore {
        UnitScore {
            agent,
            env_steps,
            unit,
            score,
        }
    }

    #[test]
    fn unit_scores_flatten_agents_in_order() {
        let a = UnitSeries {
            env_steps: &[10, 10],
            unit: &[0, 1],
            score: &[0.1, 0.2],
        };
        let b = UnitSeries {
            env_steps: &[20],
            unit: &[3],
            score: &[0.3],
        };
        assert_eq!(
            unit_scores(&[a, b]),
            [u(0, 10, 0, 0.1), u(0, 10, 1, 0.2), u(1, 20, 3, 0.3)]
        );
    }

    #[test]
    fn examples_are_the_best_unit_per_group_early_and_late() {
        let units = vec![
            u(0, 81_600, 0, 0.40),
            u(0, 81_600, 1, 0.45),
            u(1, 81_600, 3, 0.50),
            u(0, 2_401_600, 0, 0.70),
            u(1, 2_401_600, 2, 0.60),
            u(2, 81_600, 0, 0.90),
            u(2, 2_401_600, 5, 0.30),
            u(2, 2_401_600, 6, 0.35),
        ];
        let group_of: Vec<String> = ["none", "none", "faced_wall"].map(String::from).to_vec();
        let groups: Vec<String> = ["none", "faced_wall"].map(String::from).to_vec();
        let picked = pick_examples(&units, &group_of, &groups, 100_000, 2_400_000);
        assert_eq!(
            picked,
            vec![
                u(1, 81_600, 3, 0.50),
                u(0, 2_401_600, 0, 0.70),
                u(2, 81_600, 0, 0.90),
                u(2, 2_401_600, 6, 0.35),
            ]
        );
        // One checkpoint only: early and late are the same unit, picked once.
        let one = [u(0, 5, 0, 0.1), u(0, 5, 1, 0.2)];
        let only = ["none".to_string()];
        assert_eq!(
            pick_examples(&one, &only, &only, 100_000, 2_400_000),
            [u(0, 5, 1, 0.2)]
        );
        // More than three groups: the late checkpoint only, at most six maps.
        let many: Vec<String> = (0..8).map(|k| format!("g{k}")).collect();
        let units: Vec<UnitScore> = (0..8)
            .flat_map(|k| [u(k, 0, 0, 0.9), u(k, 2_401_600, 1, 0.1)])
            .collect();
        let picked = pick_examples(&units, &many, &many, 100_000, 2_400_000);
        assert_eq!(picked.len(), 6);
        assert!(picked.iter().all(|p| p.env_steps == 2_401_600));
    }

    #[test]
    fn a_unit_map_is_its_rows_cells_and_nan_elsewhere() {
        let kind = [
            "spatial",
            "direction",
            "direction",
            "direction",
            "direction",
        ]
        .map(String::from);
        let maps = MapRows {
            env_steps: &[7, 7, 7, 8, 7],
            unit: &[1, 1, 2, 1, 1],
            kind: &kind,
            cell: &[0, 2, 0, 0, 9],
            value: &[1.0, 2.0, 3.0, 4.0, 5.0],
        };
        let m = unit_map(maps, 7, 1, "direction", 4);
        assert_eq!(m.len(), 4);
        assert_eq!(m[2], 2.0);
        assert!(m[0].is_nan() && m[1].is_nan() && m[3].is_nan());
    }
}
