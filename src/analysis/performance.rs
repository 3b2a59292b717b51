//! Performance of the auxiliary tasks against control (§F.1, §K.4; Figs. 8 and 15): each agent's
//! §F.1-smoothed episode length at an early and a late point of training, and per task a two-sided
//! Student t-test of its agents against the control's (shorter episodes are better).

use super::curves::SmoothedCurves;
use super::stats::{mean, ttest_ind};

/// "Early" (§K.4's 2e5): the first grid point past this many env steps.
pub const EARLY: f64 = 2e5;
/// "Late" (§K.4's "3e6"; runs of 3e6 steps end before it): the first grid point past this many
/// env steps.
pub const LATE: f64 = 2.9e6;
/// The phases the tests are made at, in the order they are listed: name and the env steps each
/// follows.
pub const PHASES: [(&str, f64); 2] = [("early", EARLY), ("late", LATE)];

/// The agents' smoothed values at the first grid point past `after`: `(env steps, values)`; `None`
/// when the curves end before it.
pub fn phase_values(curves: &SmoothedCurves, after: f64) -> Option<(u64, Vec<f64>)> {
    let k = curves.grid.iter().position(|&x| x > after)?;
    Some((
        curves.grid[k].round() as u64,
        curves.per_agent.iter().map(|a| a[k]).collect(),
    ))
}

/// §K.4's Fig. 8 as read off the paper: (task, early median, early significance, late median,
/// late significance); "n.s." or the stars and the direction ("*** worse").
pub const PAPER_FIG8: [(&str, &str, &str, &str, &str); 13] = [
    ("Control", "103", "—", "70", "—"),
    ("AD (E)", "115", "n.s.", "44", "*** better"),
    ("AD (N)", "125", "n.s.", "60", "n.s."),
    ("AD (N/E)", "118", "n.s.", "60", "n.s."),
    ("GD", "107", "n.s.", "62", "n.s."),
    ("TP", "110", "n.s.", "73", "n.s."),
    ("LR (E)", "130", "n.s.", "48", "n.s."),
    ("LR (N)", "168", "*** worse", "45", "** better"),
    ("LR (N/E)", "165", "** worse", "45", "** better"),
    ("QP", "185", "*** worse", "47", "** better"),
    ("FW", "165", "** worse", "47", "** better"),
    ("RD", "127", "n.s.", "68", "n.s."),
    ("RE", "85", "* better", "65", "n.s."),
];

/// The paper's significance stars: `*` p < 0.05, `**` p < 0.01, `***` p < 0.001, else empty.
pub fn stars(p: f64) -> &'static str {
    if p < 0.001 {
        "***"
    } else if p < 0.01 {
        "**"
    } else if p < 0.05 {
        "*"
    } else {
        ""
    }
}

/// Which way a task differs from control.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Effect {
    /// The task's mean episode length is larger (it learns the maze more slowly).
    Worse,
    /// Not larger.
    Better,
}

/// A task's agents against the control's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Comparison {
    /// Student's t (> 0 when the task's mean is larger).
    pub t: f64,
    /// Two-sided p.
    pub p: f64,
    /// [`stars`] of `p`.
    pub stars: &'static str,
    pub effect: Effect,
}

/// A task against control (§K.4: scipy's `ttest_ind`, equal variances): `None` when untestable
/// (fewer than two agents on a side, or no spread at all).
pub fn compare(task: &[f64], control: &[f64]) -> Option<Comparison> {
    let (t, p) = ttest_ind(task, control)?;
    let effect = if mean(task) > mean(control) {
        Effect::Worse
    } else {
        Effect::Better
    };
    Some(Comparison {
        t,
        p,
        stars: stars(p),
        effect,
    })
}

/// One condition's agents at one phase.
#[derive(Debug, Clone, PartialEq)]
pub struct PhaseTest {
    /// The condition's index in the slice given to [`phase_tests`].
    pub condition: usize,
    /// "early" or "late" (see [`PHASES`]).
    pub phase: &'static str,
    /// The grid point's env steps.
    pub env_steps: u64,
    /// Each agent's smoothed episode length there.
    pub values: Vec<f64>,
    /// Against control: `None` for the control itself, without control values at the phase, or
    /// when untestable.
    pub test: Option<Comparison>,
}

/// Fig. 8's tests (§K.4): for each phase in [`PHASES`] order, each condition's agents (given as
/// its curves and whether it is the control) against `control`'s at the same phase. A condition
/// whose curves end before a phase has no test there.
pub fn phase_tests(
    conditions: &[(&SmoothedCurves, bool)],
    control: &SmoothedCurves,
) -> Vec<PhaseTest> {
    let mut tests = Vec::new();
    for (phase, after) in PHASES {
        let reference = phase_values(control, after);
        for (k, (curves, is_control)) in conditions.iter().enumerate() {
            let Some((env_steps, values)) = phase_values(curves, after) else {
                continue;
            };
            let test = match &reference {
                Some((_, c)) if !is_control => compare(&values, c),
                _ => None,
            };
            tests.push(PhaseTest {
                condition: k,
                phase,
                env_steps,
                values,
                test,
            });
        }
    }
    tests
}

#[cfg(test)]
mod tests {
    use super::super::curves::{smooth, EpisodeSeries, PAPER_ALPHA, PAPER_SPACING};
    use super::*;

    /// Curves with the given agents' values on `grid` (mean and SD are not read here).
    fn curves(grid: &[f64], per_agent: &[&[f64]]) -> SmoothedCurves {
        SmoothedCurves {
            grid: grid.to_vec(),
            per_agent: per_agent.iter().map(|a| a.to_vec()).collect(),
            mean: vec![],
            std: vec![],
        }
    }

    #[test]
    fn stars_and_effects_follow_p_and_the_sign_of_the_difference() {
        assert_eq!(
            [0.0009, 0.001, 0.009, 0.04, 0.05].map(stars),
            ["***", "**", "**", "*", ""]
        );
        // Task lengths 44, 47.5, 41.2 vs control 70.1 … 68.8: scipy p = 2.124e-05, shorter = better.
        let (task, control) = (
            [44.0, 47.5, 41.2],
            [70.1, 66.3, 72.8, 69.0, 75.4, 61.9, 68.8],
        );
        let c = compare(&task, &control).unwrap();
        assert!((c.p - 2.124492251755919e-05).abs() < 1e-10);
        assert!(c.t < 0.0);
        assert_eq!((c.stars, c.effect), ("***", Effect::Better));
        let c = compare(&control, &task).unwrap();
        assert!(c.t > 0.0);
        assert_eq!((c.stars, c.effect), ("***", Effect::Worse));
        // One agent on a side, or no spread on either: untestable.
        assert_eq!(compare(&[44.0], &control), None);
        assert_eq!(compare(&[1.0, 1.0], &[2.0, 2.0]), None);
    }

    #[test]
    fn early_and_late_are_the_first_grid_points_past_2e5_and_2_9e6() {
        // One agent finishing an episode of length 100 every 1000 env steps up to 3e6.
        let steps: Vec<u64> = (1..=3_000u64).map(|k| k * 1000).collect();
        let agent = EpisodeSeries::from_columns(&steps, &vec![100; steps.len()]);
        let c = smooth(&[agent], PAPER_ALPHA, PAPER_SPACING);
        // Grid from the first episode (1000) in steps of 200: 1000, 1200, …
        let (early, values) = phase_values(&c, EARLY).unwrap();
        let (late, _) = phase_values(&c, LATE).unwrap();
        assert_eq!((early, late), (200_200, 2_900_200));
        assert!(c.grid[c.grid.iter().position(|&x| x > EARLY).unwrap() - 1] <= EARLY);
        assert_eq!(values.len(), 1);
        assert!((values[0] - 100.0).abs() < 1e-9);
        // Curves that end before a phase have no values there.
        assert_eq!(
            phase_values(&curves(&[1e5, 2e5], &[&[1.0, 2.0]]), EARLY),
            None
        );
    }

    #[test]
    fn phase_tests_list_early_then_late_and_test_tasks_only() {
        let grid = [1e5, 3e5, 3e6];
        let control = curves(
            &grid,
            &[&[0.0, 70.0, 70.0], &[0.0, 72.0, 72.0], &[0.0, 74.0, 74.0]],
        );
        let fw = curves(
            &grid,
            &[
                &[0.0, 100.0, 40.0],
                &[0.0, 101.0, 41.0],
                &[0.0, 102.0, 42.0],
            ],
        );
        // A condition whose curves end before the late phase.
        let short = curves(&grid[..2], &[&[0.0, 50.0], &[0.0, 60.0]]);
        let tests = phase_tests(&[(&control, true), (&fw, false), (&short, false)], &control);
        let listed: Vec<(&str, usize, u64)> = tests
            .iter()
            .map(|t| (t.phase, t.condition, t.env_steps))
            .collect();
        assert_eq!(
            listed,
            [
                ("early", 0, 300_000),
                ("early", 1, 300_000),
                ("early", 2, 300_000),
                ("late", 0, 3_000_000),
                ("late", 1, 3_000_000),
            ]
        );
        assert_eq!(tests[0].test, None, "control is not tested against itself");
        assert_eq!(tests[1].values, [100.0, 101.0, 102.0]);
        let effect = |k: usize| tests[k].test.map(|c| c.effect);
        assert_eq!(
            [effect(1), effect(2), effect(4)],
            [
                Some(Effect::Worse),
                Some(Effect::Better),
                Some(Effect::Better)
            ]
        );
        // Late FW 40, 41, 42 vs control 70, 72, 74: pooled variance (2 + 8) / 4, so
        // t = −31 / √(2.5 · 2/3) = −24.0125 on 4 df.
        let late = tests[4].test.unwrap();
        assert!((late.t + 31.0 / (2.5f64 * 2.0 / 3.0).sqrt()).abs() < 1e-9);
        assert_eq!(late.stars, "***");
        // A control that ends before the late phase: tasks are listed there untested.
        let tests = phase_tests(&[(&fw, false)], &short);
        assert_eq!(tests.len(), 2);
        assert!(tests[0].test.is_some());
        assert_eq!((tests[1].phase, tests[1].test), ("late", None));
    }
}
