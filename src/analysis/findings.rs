//! The paper's claims (REFERENCE_SPEC §K.1–§K.9), each judged from the per-agent tables of the
//! study's reports by a rule that can fail (src/analysis/verdict.rs has the rules and their
//! statistics; docs/findings.md repeats them).
//!
//! Every row says where the claim comes from: the paper's text (quoted as REFERENCE_SPEC §K words
//! it, the paper's own words where they are known), a value read off one of its figures, or not the
//! paper at all ("beyond the paper": a comparison this project adds, kept out of the tally). Each
//! claim is counted once: a row that re-measures the same agents as another says so and is not
//! counted again. n counts agents throughout.
//!
//! Pure functions over the report tables' typed schemas ([`crate::schemas::report`]).

use super::gradients::{running_mean_of_counts, zero_crossing, RUNNING_ALPHA};
use super::performance::PAPER_FIG8;
use super::stats::{linregress, mean, median};
use super::strategy::Strategy;
use super::verdict::{
    anova, bootstrap, bootstrap_share, correlation_interval, detectable, difference, effect,
    equivalence, level, mean_interval, order, power, seed_of, spearman, wilson, Effect, Interval,
    Verdict,
};
use crate::schemas::report::{
    AuxLossAgents, CosineAgents, CurveAgents, PerformanceAgents, RepresentationAgents,
    RewardAgents, RewardCrossing, RewardRunningMean, StrategyAgents,
};
use std::collections::BTreeMap;

/// One report's tables, each `Err(why)` when the report did not draw the figure that makes it.
#[derive(Debug)]
pub struct Study {
    pub curve_agents: Result<CurveAgents, String>,
    pub aux_loss_agents: Result<AuxLossAgents, String>,
    pub performance_agents: Result<PerformanceAgents, String>,
    pub strategy_agents: Result<StrategyAgents, String>,
    pub cosine_agents: Result<CosineAgents, String>,
    pub reward_running_mean: Result<RewardRunningMean, String>,
    pub reward_crossing: Result<RewardCrossing, String>,
    pub reward_agents: Result<RewardAgents, String>,
    pub representation_agents: Result<RepresentationAgents, String>,
}

impl Default for Study {
    fn default() -> Self {
        fn none<T>() -> Result<T, String> {
            Err("not drawn".to_string())
        }
        Study {
            curve_agents: none(),
            aux_loss_agents: none(),
            performance_agents: none(),
            strategy_agents: none(),
            cosine_agents: none(),
            reward_running_mean: none(),
            reward_crossing: none(),
            reward_agents: none(),
            representation_agents: none(),
        }
    }
}

/// The studies of the paper, each the tables of one report (None: not in the pipeline).
#[derive(Debug, Default)]
pub struct Evidence {
    /// North Poster, batch 1600, control and the auxiliary tasks (grouped by `aux`).
    pub aux1600: Option<Study>,
    /// The same at batch 3200.
    pub aux3200: Option<Study>,
    /// The maze variants, control, batch 1600 (grouped by `variant`).
    pub variants: Option<Study>,
    /// Control on North Poster by batch size (grouped by `batch_size`).
    pub batches: Option<Study>,
    /// The width-64, batch-19,200 agents (grouped by `width`).
    pub width64: Option<Study>,
}

/// Which study a claim reads: the key of its report in [`Evidence`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum StudyId {
    Aux1600,
    Aux3200,
    Variants,
    Batches,
    Width64,
}

impl StudyId {
    pub fn label(self) -> &'static str {
        match self {
            StudyId::Aux1600 => "auxiliary tasks, batch 1600",
            StudyId::Aux3200 => "auxiliary tasks, batch 3200",
            StudyId::Variants => "maze variants",
            StudyId::Batches => "batch size",
            StudyId::Width64 => "width-64 agents",
        }
    }

    fn of(self, e: &Evidence) -> Option<&Study> {
        match self {
            StudyId::Aux1600 => e.aux1600.as_ref(),
            StudyId::Aux3200 => e.aux3200.as_ref(),
            StudyId::Variants => e.variants.as_ref(),
            StudyId::Batches => e.batches.as_ref(),
            StudyId::Width64 => e.width64.as_ref(),
        }
    }
}

/// Where a claim comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum Source {
    /// The paper's text, quoted.
    Text(&'static str),
    /// A value read off one of the paper's figures (REFERENCE_SPEC §K's read-outs, ±tolerance).
    Figure(&'static str),
    /// Not claimed by the paper: a comparison this project adds (not in the tally).
    Beyond(&'static str),
}

impl Source {
    pub fn kind(&self) -> &'static str {
        match self {
            Source::Text(_) => "text",
            Source::Figure(_) => "figure",
            Source::Beyond(_) => "beyond the paper",
        }
    }

    pub fn detail(&self) -> &'static str {
        match self {
            Source::Text(s) | Source::Figure(s) | Source::Beyond(s) => s,
        }
    }
}

/// A measured reason a claim is contradicted or inconclusive.
#[derive(Debug, Clone, PartialEq)]
pub struct Cause {
    pub text: String,
    /// The cause lies in this project's own code or defaults (the classifier, a kernel, a
    /// default) rather than in seed noise or the paper: these are listed first on the page.
    pub ours: bool,
}

/// One claim of §K and what our tables say of it.
#[derive(Debug, Clone, PartialEq)]
pub struct Finding {
    /// `K.4`.
    pub section: &'static str,
    pub claim: String,
    pub source: Source,
    /// The study it reads, and the figure of its report the row is read from (`fig08`).
    pub study: StudyId,
    pub figure: &'static str,
    pub paper: String,
    pub ours: String,
    /// Agents behind `ours` (per group where groups are compared).
    pub n: String,
    pub test: String,
    pub verdict: Verdict,
    pub note: String,
    /// `Some(row)`: the same agents and measure as that row, which is the one counted.
    pub same_as: Option<String>,
    pub cause: Option<Cause>,
}

impl Finding {
    /// Whether the tally counts the row: paper claims, once each, with data.
    pub fn counted(&self) -> bool {
        !matches!(self.source, Source::Beyond(_))
            && self.same_as.is_none()
            && self.verdict != Verdict::NoData
    }
}

/// Read-out tolerances (§K's header) and margins (twice the tolerance: the smallest effect the
/// paper's figures would show, src/analysis/verdict.rs).
const STEPS: f64 = 5.0;
const SCORE: f64 = 0.02;
const SHARE: f64 = 0.05;
const COSINE: f64 = 0.01;
/// Tolerance of the reward cosine's running mean and of R² read off a figure title.
const COARSE: f64 = 0.1;
const R2: f64 = 0.05;
/// A loss falls when its per-agent relative change is below −this (10 %, the loss read-out
/// tolerance).
const LOSS_FALL: f64 = 0.10;

/// Strategies that count as spatial (§G.1).
const SPATIAL: [&str; 3] = ["direct", "uncertain_direct", "corner_test"];

/// Which checkpoints of an agent count as early and late: the §E.1 checkpoints sorted by steps,
/// early = the 2nd and 3rd (≈1e5, 2e5 at batch 1600; the 1st is the untrained net), late = the
/// last 3 (≈1e6, 1.5e6, 2.4e6).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    Early,
    Late,
    All,
}

/// Per agent (by id), the mean share of `classes` over the `phase` checkpoints of `group`.
pub fn strategy_share(
    t: &StrategyAgents,
    group: &str,
    classes: &[&str],
    phase: Phase,
) -> BTreeMap<String, f64> {
    let mut steps: Vec<u64> = (0..t.group.len())
        .filter(|&r| t.group[r] == group)
        .map(|r| t.env_steps[r])
        .collect();
    steps.sort_unstable();
    steps.dedup();
    let chosen: Vec<u64> = match phase {
        Phase::Early => steps.iter().skip(1).take(2).copied().collect(),
        Phase::Late => steps.iter().rev().take(3).copied().collect(),
        Phase::All => steps.clone(),
    };
    // Per agent and checkpoint, the summed share of the classes; then the mean over checkpoints.
    let mut per: BTreeMap<&str, BTreeMap<u64, f64>> = BTreeMap::new();
    for r in 0..t.group.len() {
        if t.group[r] == group && chosen.contains(&t.env_steps[r]) {
            let at = per.entry(&t.agent[r]).or_default();
            let v = at.entry(t.env_steps[r]).or_insert(0.0);
            if classes.contains(&t.class[r].as_str()) {
                *v += t.fraction[r];
            }
        }
    }
    per.into_iter()
        .map(|(a, by)| {
            (
                a.to_string(),
                mean(&by.values().copied().collect::<Vec<_>>()),
            )
        })
        .collect()
}

/// Per agent, its share of `classes` at each checkpoint, in step order.
fn strategy_series(t: &StrategyAgents, group: &str, classes: &[&str]) -> Vec<Vec<f64>> {
    let mut per: BTreeMap<&str, BTreeMap<u64, f64>> = BTreeMap::new();
    for r in 0..t.group.len() {
        if t.group[r] == group {
            let v = per
                .entry(&t.agent[r])
                .or_default()
                .entry(t.env_steps[r])
                .or_insert(0.0);
            if classes.contains(&t.class[r].as_str()) {
                *v += t.fraction[r];
            }
        }
    }
    per.into_values()
        .map(|by| by.into_values().collect())
        .collect()
}

/// Per agent, its share of `classes` at its checkpoint nearest `steps`.
fn strategy_at(
    t: &StrategyAgents,
    group: &str,
    classes: &[&str],
    steps: u64,
) -> BTreeMap<String, f64> {
    let mut per: BTreeMap<&str, BTreeMap<u64, f64>> = BTreeMap::new();
    for r in 0..t.group.len() {
        if t.group[r] == group {
            let v = per
                .entry(&t.agent[r])
                .or_default()
                .entry(t.env_steps[r])
                .or_insert(0.0);
            if classes.contains(&t.class[r].as_str()) {
                *v += t.fraction[r];
            }
        }
    }
    per.into_iter()
        .filter_map(|(a, by)| {
            let (_, v) = by.iter().min_by_key(|(s, _)| s.abs_diff(steps))?;
            Some((a.to_string(), *v))
        })
        .collect()
}

/// Per agent of `group`, its smoothed length at the curve's last grid point.
fn final_lengths(t: &CurveAgents, group: &str) -> Vec<f64> {
    (0..t.group.len())
        .filter(|&r| t.group[r] == group && t.last[r])
        .map(|r| t.length[r])
        .collect()
}

/// Per agent of `group`, its smoothed length at the first sampled point at or past `steps`.
fn lengths_at(t: &CurveAgents, group: &str, steps: u64) -> BTreeMap<String, f64> {
    let mut out: BTreeMap<String, (u64, f64)> = BTreeMap::new();
    for r in 0..t.group.len() {
        if t.group[r] == group && t.env_steps[r] >= steps {
            let e = out
                .entry(t.instance[r].clone())
                .or_insert((u64::MAX, f64::NAN));
            if t.env_steps[r] < e.0 {
                *e = (t.env_steps[r], t.length[r]);
            }
        }
    }
    out.into_iter().map(|(k, (_, v))| (k, v)).collect()
}

/// Per agent of `group`, its smoothed length at Fig. 8's `phase` point.
fn performance(t: &PerformanceAgents, group: &str, phase: &str) -> Vec<f64> {
    (0..t.group.len())
        .filter(|&r| t.group[r] == group && t.phase[r] == phase)
        .map(|r| t.length[r])
        .collect()
}

/// Per agent of `group`: (agent, env steps, spatial, direction, direct) at its checkpoint nearest
/// `steps` (`first`: at its first checkpoint).
fn scores_at(t: &RepresentationAgents, group: &str, steps: u64, first: bool) -> Vec<ScoreRow> {
    let mut per: BTreeMap<&str, usize> = BTreeMap::new();
    for r in 0..t.group.len() {
        if t.group[r] != group {
            continue;
        }
        let better = |k: usize| {
            if first {
                t.env_steps[r] < t.env_steps[k]
            } else {
                t.env_steps[r].abs_diff(steps) < t.env_steps[k].abs_diff(steps)
            }
        };
        match per.get(t.agent[r].as_str()) {
            Some(&k) if !better(k) => {}
            _ => {
                per.insert(&t.agent[r], r);
            }
        }
    }
    per.into_values()
        .map(|r| ScoreRow {
            env_steps: t.env_steps[r],
            spatial: t.spatial_score[r],
            direction: t.direction_score[r],
            direct: t.direct[r],
        })
        .collect()
}

#[derive(Debug, Clone, Copy)]
struct ScoreRow {
    env_steps: u64,
    spatial: f64,
    direction: f64,
    direct: Option<f64>,
}

impl ScoreRow {
    fn of(&self, spatial: bool) -> f64 {
        if spatial {
            self.spatial
        } else {
            self.direction
        }
    }
}

/// Per agent, the mean cosine of task `name` (TP read with the original's zero targets).
fn cosines(t: &CosineAgents, name: &str) -> Vec<f64> {
    let zero = format!("{name} (zero)");
    (0..t.name.len())
        .filter(|&r| t.name[r] == name || t.name[r] == zero)
        .map(|r| t.mean[r])
        .collect()
}

/// §F.1's stars of a p value, "n.s." when not significant.
fn stars(p: f64) -> &'static str {
    match super::performance::stars(p) {
        "" => "n.s.",
        s => s,
    }
}

/// Fig. 12's per-agent table for one reward task (its paper name): each agent's batches as
/// `count → (cosine sum, batches)`, agents in table order.
fn reward_agents(t: &RewardAgents, task: &str) -> Vec<BTreeMap<u64, (f64, usize)>> {
    let mut by: BTreeMap<&str, BTreeMap<u64, (f64, usize)>> = BTreeMap::new();
    for k in (0..t.name.len()).filter(|&k| t.name[k] == task) {
        by.entry(t.agent[k].as_str()).or_default().insert(
            t.goal_rewards[k].max(0) as u64,
            (t.sum_cosine[k], t.batches[k] as usize),
        );
    }
    by.into_values().collect()
}

fn fmt_interval(i: &Interval, digits: usize) -> String {
    format!(
        "{:.digits$} (95 % CI {:.digits$} – {:.digits$})",
        i.estimate, i.lo, i.hi
    )
}

/// The rows under construction, and the evidence they read.
struct Rows<'e> {
    e: &'e Evidence,
    rows: Vec<Finding>,
}

/// What a claim is, before it is judged.
#[derive(Clone)]
struct Claim {
    section: &'static str,
    text: String,
    source: Source,
    study: StudyId,
    figure: &'static str,
    paper: String,
}

/// What a rule made of a claim.
struct Outcome {
    ours: String,
    n: String,
    test: String,
    verdict: Verdict,
    note: String,
}

fn claim(
    section: &'static str,
    text: impl Into<String>,
    source: Source,
    study: StudyId,
    figure: &'static str,
    paper: impl Into<String>,
) -> Claim {
    Claim {
        section,
        text: text.into(),
        source,
        study,
        figure,
        paper: paper.into(),
    }
}

impl<'e> Rows<'e> {
    /// The study's table, or the reason it has none.
    fn push(&mut self, c: Claim, outcome: Result<Outcome, String>) {
        let (ours, n, test, verdict, note) = match outcome {
            Ok(o) => (o.ours, o.n, o.test, o.verdict, o.note),
            Err(why) => ("–".into(), "0".into(), "–".into(), Verdict::NoData, why),
        };
        self.rows.push(Finding {
            section: c.section,
            claim: c.text,
            source: c.source,
            study: c.study,
            figure: c.figure,
            paper: c.paper,
            ours,
            n,
            test,
            verdict,
            note,
            same_as: None,
            cause: None,
        });
    }

    /// Runs `judge` on the claim's study, or records why there is no data.
    fn judge(&mut self, c: Claim, judge: impl FnOnce(&Study) -> Result<Outcome, String>) {
        let outcome = match c.study.of(self.e) {
            None => Err(format!("no {} report in this pipeline", c.study.label())),
            Some(s) => judge(s),
        };
        self.push(c, outcome);
    }
}

fn table<'a, T>(t: &'a Result<T, String>, name: &str) -> Result<&'a T, String> {
    t.as_ref().map_err(|why| format!("no {name}: {why}"))
}

fn need(values: &[f64], what: &str) -> Result<(), String> {
    if values.len() < 2 {
        Err(format!(
            "{} agent{} of {what} in this report (2 needed)",
            values.len(),
            if values.len() == 1 { "" } else { "s" }
        ))
    } else {
        Ok(())
    }
}

/// §F.2's evaluation episodes per checkpoint, and so per agent over a phase's checkpoints.
fn phase_episodes(phase: Phase) -> f64 {
    100.0
        * match phase {
            Phase::Early => 2.0,
            Phase::Late => 3.0,
            Phase::All => 8.0,
        }
}

/// A level claim on per-agent values: the Student-t interval of the mean; for shares
/// (`episodes`: evaluation episodes behind each agent's value) the t interval within [0, 1] and at
/// least as wide as the Wilson interval of all the agents' episodes pooled (the interval if every
/// episode were independent: agents only add spread), so a share of 0 in every agent still has an
/// upper bound.
fn level_of(
    values: &[f64],
    (lo, hi, tol): (f64, f64, f64),
    episodes: Option<f64>,
    digits: usize,
) -> Result<Outcome, String> {
    let mut i = mean_interval(values).ok_or("fewer than 2 agents")?;
    if let Some(e) = episodes {
        let n = (values.len() as f64 * e).round();
        let w = wilson((i.estimate * n).round() as usize, n as usize);
        i.lo = i.lo.max(0.0).min(w.lo);
        i.hi = i.hi.min(1.0).max(w.hi);
    }
    Ok(Outcome {
        ours: fmt_interval(&i, digits),
        n: values.len().to_string(),
        test: format!(
            "95 % {} vs paper ± {tol:.digits$} = [{:.digits$}, {:.digits$}]",
            if episodes.is_some() {
                "t interval in [0, 1] (≥ Wilson of the episodes)"
            } else {
                "t interval"
            },
            lo - tol,
            hi + tol
        ),
        verdict: level(i, lo - tol, hi + tol),
        note: String::new(),
    })
}

/// A level claim on the per-agent share of `classes` over the `phase` checkpoints of `group`.
fn share_level(
    s: &Study,
    group: &str,
    classes: &[&str],
    phase: Phase,
    band: (f64, f64, f64),
    digits: usize,
) -> Result<Outcome, String> {
    let v = values(&strategy_share(
        table(&s.strategy_agents, "strategy_agents")?,
        group,
        classes,
        phase,
    ));
    need(&v, group)?;
    level_of(&v, band, Some(phase_episodes(phase)), digits)
}

/// A difference claim: `a − b` (or `a` alone: paired differences) in the paper's direction
/// (`sign` = +1: a larger, −1: a smaller), margin δ, with our stars beside the paper's.
fn difference_of(
    a: &[f64],
    b: &[f64],
    sign: f64,
    margin: f64,
    digits: usize,
    paper_stars: &str,
) -> Result<Outcome, String> {
    let e = effect(a, b).ok_or("fewer than 2 agents a group, or no spread")?;
    let d = Interval {
        estimate: sign * e.interval.estimate,
        lo: if sign > 0.0 {
            e.interval.lo
        } else {
            -e.interval.hi
        },
        hi: if sign > 0.0 {
            e.interval.hi
        } else {
            -e.interval.lo
        },
    };
    let verdict = difference(d, margin);
    Ok(Outcome {
        ours: effect_text(&e, digits),
        n: sizes(a, b),
        test: format!(
            "Student t, p = {:.3}{}; contradicted if the effect {} is excluded beyond δ = {margin}",
            e.p,
            if paper_stars.is_empty() {
                String::new()
            } else {
                format!(" (paper {paper_stars})")
            },
            if sign > 0.0 { "> 0" } else { "< 0" }
        ),
        verdict,
        note: String::new(),
    })
}

/// "Δ = +1.2 (95 % CI …), **".
fn effect_text(e: &Effect, digits: usize) -> String {
    format!(
        "Δ = {:+.digits$} (95 % CI {:+.digits$} – {:+.digits$}), {}",
        e.interval.estimate,
        e.interval.lo,
        e.interval.hi,
        stars(e.p)
    )
}

/// "10 vs 10", or "10 (paired)" for a one-sample test of paired differences.
fn sizes(a: &[f64], b: &[f64]) -> String {
    if b.is_empty() {
        format!("{} (paired)", a.len())
    } else {
        format!("{} vs {}", a.len(), b.len())
    }
}

/// A no-difference claim: equivalence within ±δ, with the power at δ and the detectable effect.
fn no_difference_of(a: &[f64], b: &[f64], margin: f64, digits: usize) -> Result<Outcome, String> {
    let e: Effect = effect(a, b).ok_or("fewer than 2 agents a group, or no spread")?;
    Ok(Outcome {
        ours: effect_text(&e, digits),
        n: sizes(a, b),
        test: format!(
            "equivalence within ±{margin} (TOST), p = {:.3}; power at δ {:.2}, detectable effect {:.digits$}",
            e.p,
            power(margin, e.se, e.df),
            detectable(e.se, e.df)
        ),
        verdict: equivalence(&e, margin),
        note: String::new(),
    })
}

/// An order claim judged by the bootstrap share of resamples in which it holds.
fn order_of(
    groups: &[Vec<f64>],
    seed: &str,
    holds: impl Fn(&[Vec<f64>]) -> bool,
    ours: String,
) -> Result<Outcome, String> {
    if let Some(g) = groups.iter().find(|g| g.len() < 2) {
        return Err(format!("a group has {} agent(s) (2 needed)", g.len()));
    }
    let (share, on_means) = bootstrap_share(groups, seed_of(seed), holds).ok_or("no agents")?;
    let sizes: Vec<String> = groups.iter().map(|g| g.len().to_string()).collect();
    Ok(Outcome {
        ours,
        n: sizes.join(" / "),
        test: format!(
            "bootstrap over agents: holds in {:.0} % of {} resamples{}",
            100.0 * share,
            super::verdict::RESAMPLES,
            if on_means { "" } else { " (not on our means)" }
        ),
        verdict: order(share, on_means),
        note: String::new(),
    })
}

fn values(m: &BTreeMap<String, f64>) -> Vec<f64> {
    m.values().copied().collect()
}

/// Paired differences `later − earlier` over the agents both maps hold.
fn paired(later: &BTreeMap<String, f64>, earlier: &BTreeMap<String, f64>) -> Vec<f64> {
    later
        .iter()
        .filter_map(|(a, l)| earlier.get(a).map(|e| l - e))
        .collect()
}

/// Every claim of §K.1–§K.9 in the paper's order, then the comparisons beyond the paper.
pub fn findings(e: &Evidence) -> Vec<Finding> {
    let mut r = Rows {
        e,
        rows: Vec::new(),
    };
    variants(&mut r);
    batches(&mut r);
    aux_losses(&mut r);
    performance_claims(&mut r);
    strategies(&mut r);
    cosines_claims(&mut r);
    representations(&mut r);
    fwqp(&mut r);
    biology(&mut r);
    let mut rows = r.rows;
    for f in &mut rows {
        f.cause = cause(f);
    }
    rows
}

const VARIANT_FINALS: [(&str, &str, f64, f64); 7] = [
    ("4 Wall Colors", "≈27", 27.0, 27.0),
    ("2 Asymmetric Wall Colors", "≈27", 27.0, 27.0),
    ("East Poster", "≈30", 30.0, 30.0),
    ("North Poster", "≈65–75", 65.0, 75.0),
    ("West Poster", "≈65–75", 65.0, 75.0),
    ("2 Symmetric Wall Colors", "≈55–65", 55.0, 65.0),
    ("1 Wall Color", "≈75–80", 75.0, 80.0),
];

fn variants(r: &mut Rows) {
    const K: &str = "K.1";
    let v = StudyId::Variants;
    for (name, paper, lo, hi) in VARIANT_FINALS {
        let text = format!("{name}: final episode length at 3e6 steps (§F.1 smoothing)");
        r.judge(
            claim(
                K,
                &text,
                Source::Figure("Fig. 4 read-out"),
                v,
                "fig04",
                paper,
            ),
            |s| {
                let f = final_lengths(table(&s.curve_agents, "curve_agents")?, name);
                need(&f, name)?;
                level_of(&f, (lo, hi, STEPS), None, 1)
            },
        );
    }
    for (name, classes, label, paper, x) in [
        (
            "2 Symmetric Wall Colors",
            &["direct"][..],
            "direct",
            "≈50 %",
            0.5,
        ),
        (
            "2 Symmetric Wall Colors",
            &["corner_test"][..],
            "corner test",
            "≈50 %",
            0.5,
        ),
        ("1 Wall Color", &["direct"][..], "direct", "≈25 %", 0.25),
        (
            "1 Wall Color",
            &["corner_test"][..],
            "corner test",
            "≈25 %",
            0.25,
        ),
        ("1 Wall Color", &["circling"][..], "circling", "≈50 %", 0.5),
    ] {
        let text = format!("{name}: late share of {label}");
        let quote = if name.starts_with('2') {
            "2-symmetric-colours: 50 %/50 % direct/corner test (§K.0)"
        } else {
            "1 colour: 25–25–50 direct/corner test/circling (§K.0)"
        };
        r.judge(
            claim(K, &text, Source::Text(quote), v, "fig05", paper),
            |s| share_level(s, name, classes, Phase::Late, (x, x, SHARE), 2),
        );
    }
    let text = "East Poster corner-tests more than 4 Colors and 2 Asym. before convergence (early checkpoints)";
    r.judge(
        claim(
            K,
            text,
            Source::Text("East Poster uses more corner testing than 4/2-colour scenarios before convergence (§K.1)"),
            v,
            "fig05",
            "more",
        ),
        |s| {
            let t = table(&s.strategy_agents, "strategy_agents")?;
            let east = values(&strategy_share(t, "East Poster", &["corner_test"], Phase::Early));
            let mut colours = values(&strategy_share(t, "4 Wall Colors", &["corner_test"], Phase::Early));
            colours.extend(values(&strategy_share(
                t,
                "2 Asymmetric Wall Colors",
                &["corner_test"],
                Phase::Early,
            )));
            need(&east, "East Poster")?;
            need(&colours, "4 Wall Colors / 2 Asym.")?;
            difference_of(&east, &colours, 1.0, 2.0 * SHARE, 3, "")
        },
    );
    let text = "4 Wall Colors: corner testing almost never develops (all checkpoints)";
    r.judge(
        claim(
            K,
            text,
            Source::Text("corner testing almost never develops with 4 wall colours (§K.1)"),
            v,
            "fig05",
            "≈0",
        ),
        |s| {
            share_level(
                s,
                "4 Wall Colors",
                &["corner_test"],
                Phase::All,
                (0.0, 0.0, SHARE),
                3,
            )
        },
    );
    let name = "2 Symmetric Wall Colors";
    let text = "2 Symmetric Wall Colors: performance decays late (final vs 1.5e6 steps)";
    r.judge(
        claim(
            K,
            text,
            Source::Text("performance decays late because some agents become fully stuck (§K.1)"),
            v,
            "fig04",
            "longer at 3e6 than at 1.5e6",
        ),
        |s| {
            let t = table(&s.curve_agents, "curve_agents")?;
            let mid = lengths_at(t, name, 1_500_000);
            let mut end = BTreeMap::new();
            for r in 0..t.group.len() {
                if t.group[r] == name && t.last[r] {
                    end.insert(t.instance[r].clone(), t.length[r]);
                }
            }
            let d = paired(&end, &mid);
            need(&d, name)?;
            difference_of(&d, &[], 1.0, 2.0 * STEPS, 1, "")
        },
    );
    let text = "2 Symmetric Wall Colors: some agents become fully stuck (≥ 90 % stuck at the last checkpoint)";
    r.judge(
        claim(
            K,
            text,
            Source::Text("performance decays late because some agents become fully stuck (§K.1)"),
            v,
            "fig05",
            "some agents",
        ),
        |s| {
            let t = table(&s.strategy_agents, "strategy_agents")?;
            let last = strategy_at(t, name, &["stuck"], u64::MAX);
            let n = last.len();
            if n == 0 {
                return Err(format!("no {name} agents"));
            }
            let k = last.values().filter(|&&v| v >= 0.9).count();
            let w = wilson(k, n);
            Ok(Outcome {
                ours: format!("{k} of {n} agents (Wilson 95 % CI {:.2} – {:.2})", w.lo, w.hi),
                n: n.to_string(),
                test: "count: confirmed with ≥ 1 agent; contradicted if the Wilson interval excludes 10 %".into(),
                verdict: if k >= 1 {
                    Verdict::Confirmed
                } else if w.hi < 0.1 {
                    Verdict::Contradicted
                } else {
                    Verdict::Inconclusive
                },
                note: String::new(),
            })
        },
    );
    for name in ["North Poster", "West Poster"] {
        for (what, classes, sign, paper) in [
            (
                "circling falls from early to late",
                &["circling"][..],
                -1.0,
                "falls",
            ),
            (
                "direct + corner test rise from early to late",
                &["direct", "corner_test"][..],
                1.0,
                "rise",
            ),
        ] {
            let text = format!("{name}: {what}");
            r.judge(
                claim(
                    K,
                    &text,
                    Source::Text("circling common early, replaced primarily by direct and corner-test strategies (§K.1)"),
                    v,
                    "fig05",
                    paper,
                ),
                |s| {
                    let t = table(&s.strategy_agents, "strategy_agents")?;
                    let d = paired(
                        &strategy_share(t, name, classes, Phase::Late),
                        &strategy_share(t, name, classes, Phase::Early),
                    );
                    need(&d, name)?;
                    difference_of(&d, &[], sign, 2.0 * SHARE, 2, "")
                },
            );
        }
    }
}

fn batches(r: &mut Rows) {
    const K: &str = "K.2";
    let b = StudyId::Batches;
    for (batch, paper, lo, hi) in [
        (800, "≈110–150", 110.0, 150.0),
        (1600, "≈65", 65.0, 65.0),
        (3200, "≈43–47", 43.0, 47.0),
        (6400, "≈43–47", 43.0, 47.0),
        (12800, "≈43–47", 43.0, 47.0),
    ] {
        let text = format!("batch {batch}: final episode length at 3e6 steps (§F.1 smoothing)");
        r.judge(
            claim(
                K,
                &text,
                Source::Figure("Fig. 6 read-out"),
                b,
                "fig04",
                paper,
            ),
            |s| {
                let f = final_lengths(
                    table(&s.curve_agents, "curve_agents")?,
                    &format!("batch_size={batch}"),
                );
                need(&f, &format!("batch {batch}"))?;
                level_of(&f, (lo, hi, STEPS), None, 1)
            },
        );
        if batch == 1600 {
            if let Some(last) = r.rows.last_mut() {
                last.same_as =
                    Some("K.1 North Poster: final episode length (the same agents)".into());
            }
        }
    }
    let large = |s: &Study| -> Result<Vec<f64>, String> {
        let t = table(&s.curve_agents, "curve_agents")?;
        let v: Vec<f64> = [3200, 6400, 12800]
            .iter()
            .flat_map(|b| final_lengths(t, &format!("batch_size={b}")))
            .collect();
        need(&v, "batch 3200–12800")?;
        Ok(v)
    };
    for batch in [800, 1600] {
        let text = format!("batch {batch} ends longer than batches 3200–12800 (fails to converge)");
        r.judge(
            claim(
                K,
                &text,
                Source::Text(
                    "batch sizes 800, 1600 (fail to converge) vs 3200–12800 (comparable) (§K.0)",
                ),
                b,
                "fig04",
                "longer",
            ),
            |s| {
                let f = final_lengths(
                    table(&s.curve_agents, "curve_agents")?,
                    &format!("batch_size={batch}"),
                );
                need(&f, &format!("batch {batch}"))?;
                difference_of(&f, &large(s)?, 1.0, 2.0 * STEPS, 1, "")
            },
        );
    }
    let text =
        "batches 3200, 6400, 12800 reach comparable final lengths (range of the three means)";
    r.judge(
        claim(
            K,
            text,
            Source::Text("3200, 6400, 12800 all reach comparable final performance (§K.2)"),
            b,
            "fig04",
            "comparable",
        ),
        |s| {
            let t = table(&s.curve_agents, "curve_agents")?;
            let groups: Vec<Vec<f64>> = [3200, 6400, 12800]
                .iter()
                .map(|b| final_lengths(t, &format!("batch_size={b}")))
                .collect();
            for (g, b) in groups.iter().zip([3200, 6400, 12800]) {
                need(g, &format!("batch {b}"))?;
            }
            range_equivalence(&groups, 2.0 * STEPS, 1, text)
        },
    );
    let text = "batch 3200 converges faster per env step than 12800 (length at 1e6 steps)";
    r.judge(
        claim(
            K,
            text,
            Source::Text("3200 converges faster than 12800 per environment step (critical-batch-size argument) (§K.2)"),
            b,
            "fig04",
            "shorter at 3200",
        ),
        |s| {
            let t = table(&s.curve_agents, "curve_agents")?;
            let a = values(&lengths_at(t, "batch_size=3200", 1_000_000));
            let c = values(&lengths_at(t, "batch_size=12800", 1_000_000));
            need(&a, "batch 3200")?;
            need(&c, "batch 12800")?;
            difference_of(&a, &c, -1.0, 2.0 * STEPS, 1, "")
        },
    );
}

/// Equivalence of several groups: the bootstrap interval of the range of their means against δ.
/// Confirmed when its upper bound is below δ; contradicted when a one-way ANOVA finds the means
/// different (p < 0.05) and the lower bound is above δ; otherwise consistent when the range on
/// our means is below δ, else inconclusive.
fn range_equivalence(
    groups: &[Vec<f64>],
    margin: f64,
    digits: usize,
    seed: &str,
) -> Result<Outcome, String> {
    let range = |g: &[Vec<f64>]| {
        let m: Vec<f64> = g.iter().map(|v| mean(v)).collect();
        m.iter().copied().fold(f64::NEG_INFINITY, f64::max)
            - m.iter().copied().fold(f64::INFINITY, f64::min)
    };
    let i = bootstrap(groups, seed_of(seed), range).ok_or("no agents")?;
    let (f, p) = anova(groups).ok_or("too few agents for an ANOVA")?;
    let verdict = if i.hi < margin {
        Verdict::Confirmed
    } else if p < 0.05 && i.lo > margin {
        Verdict::Contradicted
    } else if i.estimate < margin {
        Verdict::Consistent
    } else {
        Verdict::Inconclusive
    };
    let means: Vec<String> = groups
        .iter()
        .map(|g| format!("{:.digits$}", mean(g)))
        .collect();
    Ok(Outcome {
        ours: format!("means {}; range {}", means.join(", "), fmt_interval(&i, digits)),
        n: groups
            .iter()
            .map(|g| g.len().to_string())
            .collect::<Vec<_>>()
            .join(" / "),
        test: format!(
            "range of means vs δ = {margin} (bootstrap over agents); one-way ANOVA F = {f:.2}, p = {p:.3}"
        ),
        verdict,
        note: String::new(),
    })
}

/// §K.3's read-outs of Fig. 7: (task, start, end).
const FIG7: [(&str, f64, f64); 10] = [
    ("AD (E)", 2.0, 0.55),
    ("AD (N)", 1.8, 0.77),
    ("AD (N/E)", 2.0, 0.70),
    ("GD", 1.0, 0.27),
    ("TP", 2.0, 1.3),
    ("LR (E)", 26.0, 17.6),
    ("LR (N)", 27.0, 17.5),
    ("LR (N/E)", 53.0, 35.0),
    ("QP", 54.5, 38.4),
    ("FW", 54.0, 40.2),
];

fn aux_losses(r: &mut Rows) {
    const K: &str = "K.3";
    let a = StudyId::Aux1600;
    const QUOTE: &str =
        "\"All tasks (with the exception of Terminal Prediction) have consistently decreasing losses\" (§K.3)";
    let changes = |t: &AuxLossAgents, name: &str| -> Vec<f64> {
        (0..t.group.len())
            .filter(|&k| t.group[k] == name && t.start[k] != 0.0)
            .map(|k| t.end[k] / t.start[k] - 1.0)
            .collect()
    };
    for (name, _, _) in FIG7 {
        let tp = name == "TP";
        let text = if tp {
            "TP: the exception, its loss does not consistently decrease (relative change start → end)".to_string()
        } else {
            format!("{name}: auxiliary loss decreases (relative change start → end)")
        };
        r.judge(
            claim(K, &text, Source::Text(QUOTE), a, "fig07", if tp { "no consistent decrease" } else { "decreases" }),
            |s| {
                let c = changes(table(&s.aux_loss_agents, "aux_loss_agents")?, name);
                need(&c, name)?;
                let i = mean_interval(&c).ok_or("fewer than 2 agents")?;
                // A decrease is a relative change below −LOSS_FALL.
                let verdict = if tp {
                    if i.lo > -LOSS_FALL {
                        Verdict::Confirmed
                    } else if i.hi < -LOSS_FALL {
                        Verdict::Contradicted
                    } else if i.estimate > -LOSS_FALL {
                        Verdict::Consistent
                    } else {
                        Verdict::Inconclusive
                    }
                } else {
                    difference(
                        Interval {
                            estimate: -i.estimate - LOSS_FALL,
                            lo: -i.hi - LOSS_FALL,
                            hi: -i.lo - LOSS_FALL,
                        },
                        LOSS_FALL,
                    )
                };
                Ok(Outcome {
                    ours: format!(
                        "{:+.0} % (95 % CI {:+.0} – {:+.0} %)",
                        100.0 * i.estimate,
                        100.0 * i.lo,
                        100.0 * i.hi
                    ),
                    n: c.len().to_string(),
                    test: if tp {
                        format!("confirmed if the interval excludes a fall of more than {:.0} %", 100.0 * LOSS_FALL)
                    } else {
                        format!(
                            "confirmed if the interval lies below −{:.0} %; contradicted if it excludes a fall of {:.0} % or more",
                            100.0 * LOSS_FALL,
                            200.0 * LOSS_FALL
                        )
                    },
                    verdict,
                    note: String::new(),
                })
            },
        );
    }
    for (name, start, end) in FIG7 {
        let text = format!("{name}: auxiliary loss at the end of training");
        r.judge(
            claim(
                K,
                &text,
                Source::Figure("Fig. 7 read-out"),
                a,
                "fig07",
                format!("≈{start} → ≈{end}"),
            ),
            |s| {
                let t = table(&s.aux_loss_agents, "aux_loss_agents")?;
                let v: Vec<f64> = (0..t.group.len())
                    .filter(|&k| t.group[k] == name)
                    .map(|k| t.end[k])
                    .collect();
                need(&v, name)?;
                level_of(&v, (end, end, 0.1 * end), None, 3)
            },
        );
    }
}

/// §K.4's Fig. 8 without its control row.
fn fig8() -> impl Iterator<
    Item = &'static (
        &'static str,
        &'static str,
        &'static str,
        &'static str,
        &'static str,
    ),
> {
    PAPER_FIG8.iter().filter(|f| f.0 != "Control")
}

/// A task-vs-control row of Fig. 8's kind: a difference when the paper has stars, else a
/// no-difference (larger lengths are worse).
fn versus_control(task: &[f64], control: &[f64], paper: &str) -> Result<Outcome, String> {
    need(task, "the task")?;
    need(control, "control")?;
    let (stars_text, dir) = paper.split_once(' ').unwrap_or((paper, ""));
    match dir {
        "worse" => difference_of(task, control, 1.0, 2.0 * STEPS, 1, stars_text),
        "better" => difference_of(task, control, -1.0, 2.0 * STEPS, 1, stars_text),
        _ => no_difference_of(task, control, 2.0 * STEPS, 1),
    }
}

fn performance_claims(r: &mut Rows) {
    const K: &str = "K.4";
    let a = StudyId::Aux1600;
    for phase in ["early", "late"] {
        for &(name, em, es, lm, ls) in fig8() {
            let (median_text, paper) = if phase == "early" { (em, es) } else { (lm, ls) };
            let text = format!(
                "{name} vs control, {phase} ({})",
                if phase == "early" { "2e5" } else { "2.9e6" }
            );
            r.judge(
                claim(
                    K,
                    &text,
                    Source::Figure("Fig. 8 stars (Student t vs control, 10 vs 10)"),
                    a,
                    "fig08",
                    format!("median ≈{median_text}, {paper}"),
                ),
                |s| {
                    let t = table(&s.performance_agents, "performance_agents")?;
                    let (task, control) = (
                        performance(t, name, phase),
                        performance(t, "Control", phase),
                    );
                    let mut o = versus_control(&task, &control, paper)?;
                    o.ours = format!(
                        "median {:.0} vs {:.0}; {}",
                        median(&task),
                        median(&control),
                        o.ours
                    );
                    Ok(o)
                },
            );
        }
    }
    let text =
        "RE is the only task that speeds up early learning (lowest early mean of the 12 tasks)";
    r.judge(
        claim(
            K,
            text,
            Source::Text("the Explore Bonus is the only task that speeds up early learning (§K.4)"),
            a,
            "fig08",
            "RE fastest",
        ),
        |s| {
            let t = table(&s.performance_agents, "performance_agents")?;
            let groups: Vec<Vec<f64>> = fig8().map(|f| performance(t, f.0, "early")).collect();
            let re = fig8().position(|f| f.0 == "RE").unwrap_or(0);
            let means: Vec<f64> = groups.iter().map(|g| mean(g)).collect();
            let best = fig8().nth(argmin(&means)).map_or("?", |f| f.0);
            order_of(
                &groups,
                text,
                |g| {
                    let m: Vec<f64> = g.iter().map(|v| mean(v)).collect();
                    argmin(&m) == re
                },
                format!(
                    "lowest early mean: {best} ({:.1}; RE {:.1})",
                    means[argmin(&means)],
                    means[re]
                ),
            )
        },
    );
    // The batch-3200 version (an earlier version of the figure, not the paper's Fig. 8).
    for phase in ["early", "late"] {
        for name in ["LR (E)", "LR (N)", "LR (N/E)", "QP", "FW"] {
            let paper = if phase == "early" { "** worse" } else { "n.s." };
            let text = format!("batch 3200: {name} vs control, {phase}");
            r.judge(
                claim(
                    K,
                    &text,
                    Source::Beyond("an earlier version of Fig. 8 at batch 3200; the paper's figure is batch 1600 only"),
                    StudyId::Aux3200,
                    "fig08",
                    paper,
                ),
                |s| {
                    let t = table(&s.performance_agents, "performance_agents")?;
                    versus_control(&performance(t, name, phase), &performance(t, "Control", phase), paper)
                },
            );
        }
    }
}

fn argmin(v: &[f64]) -> usize {
    (0..v.len())
        .min_by(|&a, &b| v[a].total_cmp(&v[b]))
        .unwrap_or(0)
}

fn argmax(v: &[f64]) -> usize {
    (0..v.len())
        .max_by(|&a, &b| v[a].total_cmp(&v[b]))
        .unwrap_or(0)
}

/// The 13 task conditions of the batch-1600 study, in paper order.
const TASKS: [&str; 12] = [
    "AD (E)", "AD (N)", "AD (N/E)", "GD", "TP", "LR (E)", "LR (N)", "LR (N/E)", "QP", "FW", "RD",
    "RE",
];
const CATEGORICAL: [&str; 5] = ["LR (E)", "LR (N)", "LR (N/E)", "QP", "FW"];
const NUMERICAL: [&str; 5] = ["AD (E)", "AD (N)", "AD (N/E)", "GD", "TP"];

/// An agent's excess variation over its checkpoints: total variation minus net change (0 for a
/// monotone series): how much its direct share goes up and down.
fn excess_variation(series: &[f64]) -> f64 {
    let total: f64 = series.windows(2).map(|w| (w[1] - w[0]).abs()).sum();
    let net = match (series.first(), series.last()) {
        (Some(a), Some(b)) => (b - a).abs(),
        _ => 0.0,
    };
    total - net
}

fn strategies(r: &mut Rows) {
    const K: &str = "K.5";
    let a = StudyId::Aux1600;
    let text = "control relies on circling late in training";
    r.judge(
        claim(
            K,
            text,
            Source::Figure("Fig. 9 read-out"),
            a,
            "fig05",
            "≈35–50 %",
        ),
        |s| {
            share_level(
                s,
                "Control",
                &["circling"],
                Phase::Late,
                (0.35, 0.50, SHARE),
                2,
            )
        },
    );
    let text = "control's direct share fluctuates between checkpoints more than the tasks' (excess variation)";
    r.judge(
        claim(
            K,
            text,
            Source::Text("Control: direct fraction fluctuates between checkpoints; almost all aux tasks give steadier growth of direct navigation (§K.5)"),
            a,
            "fig05",
            "control fluctuates more",
        ),
        |s| {
            let t = table(&s.strategy_agents, "strategy_agents")?;
            let ev = |g: &str| -> Vec<f64> {
                strategy_series(t, g, &["direct"]).iter().map(|s| excess_variation(s)).collect()
            };
            let control = ev("Control");
            let tasks: Vec<f64> = TASKS.iter().flat_map(|g| ev(g)).collect();
            need(&control, "Control")?;
            need(&tasks, "the tasks")?;
            difference_of(&control, &tasks, 1.0, 2.0 * SHARE, 3, "")
        },
    );
    let text = "the tasks' direct share rises from early to late (all task agents, paired)";
    r.judge(
        claim(
            K,
            text,
            Source::Text("almost all aux tasks give steadier growth of direct navigation (§K.5)"),
            a,
            "fig05",
            "rises",
        ),
        |s| {
            let t = table(&s.strategy_agents, "strategy_agents")?;
            let d: Vec<f64> = TASKS
                .iter()
                .flat_map(|g| {
                    paired(
                        &strategy_share(t, g, &["direct"], Phase::Late),
                        &strategy_share(t, g, &["direct"], Phase::Early),
                    )
                })
                .collect();
            need(&d, "the tasks")?;
            difference_of(&d, &[], 1.0, 2.0 * SHARE, 2, "")
        },
    );
    let text = "Explore Bonus almost eliminates stuck, even early";
    r.judge(
        claim(
            K,
            text,
            Source::Text("Explore Bonus almost entirely eliminates \"stuck\" even early (§K.5)"),
            a,
            "fig05",
            "≈0",
        ),
        |s| share_level(s, "RE", &["stuck"], Phase::Early, (0.0, 0.0, SHARE), 3),
    );
    for name in ["LR (N)", "LR (N/E)", "QP", "FW"] {
        let text = format!(
            "{name} (categorical) almost eliminates circling, also early (all checkpoints)"
        );
        r.judge(
            claim(K, &text, Source::Text("Categorical tasks almost eliminate circling (also early, except LR (E)) (§K.5)"), a, "fig05", "≈0"),
            |s| share_level(s, name, &["circling"], Phase::All, (0.0, 0.0, SHARE), 3),
        );
    }
    let text = "categorical tasks have more stuck episodes than control early";
    r.judge(
        claim(
            K,
            text,
            Source::Text("at the cost of more \"stuck\" at early checkpoints (§K.5)"),
            a,
            "fig05",
            "more",
        ),
        |s| {
            let t = table(&s.strategy_agents, "strategy_agents")?;
            let cat: Vec<f64> = CATEGORICAL
                .iter()
                .flat_map(|g| values(&strategy_share(t, g, &["stuck"], Phase::Early)))
                .collect();
            let control = values(&strategy_share(t, "Control", &["stuck"], Phase::Early));
            need(&cat, "the categorical tasks")?;
            need(&control, "Control")?;
            difference_of(&cat, &control, 1.0, 2.0 * SHARE, 3, "")
        },
    );
    let w = StudyId::Width64;
    let text = "width-64 agents end ≈70 % direct";
    r.judge(
        claim(
            K,
            text,
            Source::Text("width-64/batch-19,200 \"optimal\" agents end ≈70 % direct (§K.5)"),
            w,
            "fig05",
            "≈70 %",
        ),
        |s| {
            share_level(
                s,
                "width=64",
                &["direct"],
                Phase::Late,
                (0.70, 0.70, SHARE),
                2,
            )
        },
    );
    let text = "width-64 agents: little circling or stuck late";
    r.judge(
        claim(
            K,
            text,
            Source::Text("width-64 agents end with little circling/stuck (§K.5)"),
            w,
            "fig05",
            "≈0",
        ),
        |s| {
            share_level(
                s,
                "width=64",
                &["circling", "stuck"],
                Phase::Late,
                (0.0, 0.0, 2.0 * SHARE),
                2,
            )
        },
    );
}

/// §K.6's pooled cosines read off Fig. 11B.
const FIG11: [(&str, f64); 10] = [
    ("AD (E)", 0.022),
    ("AD (N)", 0.037),
    ("AD (N/E)", 0.033),
    ("GD", 0.023),
    ("TP", -0.043),
    ("LR (E)", 0.039),
    ("LR (N)", 0.010),
    ("LR (N/E)", 0.018),
    ("QP", 0.029),
    ("FW", 0.020),
];

fn cosines_claims(r: &mut Rows) {
    const K: &str = "K.6";
    let a = StudyId::Aux1600;
    for (task, paper) in FIG11 {
        let text = format!("{task}: RL/auxiliary gradient cosine, pooled over checkpoints");
        r.judge(
            claim(
                K,
                &text,
                Source::Figure("Fig. 11B read-out"),
                a,
                "fig11",
                format!("≈{paper}"),
            ),
            |s| {
                let v = cosines(table(&s.cosine_agents, "cosine_agents")?, task);
                need(&v, task)?;
                let mut o = level_of(&v, (paper, paper, COSINE), None, 3)?;
                o.note = "interval over agents' mean cosines".into();
                Ok(o)
            },
        );
    }
    let names: Vec<&str> = FIG11.iter().map(|f| f.0).collect();
    let groups = |s: &Study| -> Result<Vec<Vec<f64>>, String> {
        let t = table(&s.cosine_agents, "cosine_agents")?;
        let g: Vec<Vec<f64>> = names.iter().map(|n| cosines(t, n)).collect();
        for (v, n) in g.iter().zip(&names) {
            need(v, n)?;
        }
        Ok(g)
    };
    let tp = names.iter().position(|n| *n == "TP").unwrap_or(4);
    let text = "TP's cosine is the only negative one";
    r.judge(
        claim(
            K,
            text,
            Source::Text("TP −0.043 (only negative) (§K.6)"),
            a,
            "fig11",
            "TP only",
        ),
        |s| {
            let g = groups(s)?;
            let negative: Vec<&str> = g
                .iter()
                .zip(&names)
                .filter(|(v, _)| mean(v) < 0.0)
                .map(|(_, n)| *n)
                .collect();
            order_of(
                &g,
                text,
                |g| {
                    g.iter()
                        .enumerate()
                        .all(|(k, v)| (mean(v) < 0.0) == (k == tp))
                },
                if negative.is_empty() {
                    "none negative".into()
                } else {
                    format!("negative: {}", negative.join(", "))
                },
            )
        },
    );
    let text = "cosines do not differ across the 10 supervised tasks";
    r.judge(
        claim(
            K,
            text,
            Source::Text("All small; little difference between tasks (§K.6)"),
            a,
            "fig11",
            "no significant difference",
        ),
        |s| range_equivalence(&groups(s)?, 2.0 * COSINE, 3, text),
    );
    let text =
        "cosines do not track usefulness (Spearman ρ of task cosine vs late gain over control)";
    r.judge(
        claim(
            K,
            text,
            Source::Text(
                "no relation to task usefulness (categorical tasks help despite ≈0 cosine) (§K.6)",
            ),
            a,
            "fig11",
            "no relation",
        ),
        |s| {
            let g = groups(s)?;
            let p = table(&s.performance_agents, "performance_agents")?;
            let control = mean(&performance(p, "Control", "late"));
            let mut xs = Vec::new();
            let mut ys = Vec::new();
            for (v, n) in g.iter().zip(&names) {
                let late = performance(p, n, "late");
                if !late.is_empty() {
                    xs.push(mean(v));
                    ys.push(control - mean(&late));
                }
            }
            let rho = spearman(&xs, &ys).ok_or("fewer than 3 tasks with both")?;
            let i = correlation_interval(rho, xs.len(), true).ok_or("fewer than 4 tasks")?;
            // A relation is |ρ| ≥ 0.5; "tracks usefulness" would be a positive one.
            let verdict = if i.lo > -0.5 && i.hi < 0.5 {
                Verdict::Confirmed
            } else if i.lo > 0.0 {
                Verdict::Contradicted
            } else if rho.abs() < 0.5 {
                Verdict::Consistent
            } else {
                Verdict::Inconclusive
            };
            Ok(Outcome {
                ours: format!("ρ = {}", fmt_interval(&i, 2)),
                n: format!("{} tasks", xs.len()),
                test: "Fisher-z 95 % interval of ρ within ±0.5 → confirmed; above 0 → contradicted"
                    .into(),
                verdict,
                note: String::new(),
            })
        },
    );
    for (task, lo, hi, end) in [("RD", 7.0, 10.0, -0.7), ("RE", 7.0, 10.0, -0.9)] {
        for (what, paper) in [
            (
                "running mean of the reward cosine crosses 0 (goal rewards per batch)",
                "≈7–10".to_string(),
            ),
            ("running mean at the most goal rewards", format!("≈{end}")),
        ] {
            let text = format!("{task}: {what}");
            let crossing = what.contains("crosses");
            r.judge(
                claim(K, &text, Source::Figure("Fig. 12 read-out"), a, "fig12", paper),
                |s| {
                    let t = table(&s.reward_crossing, "reward_crossing")?;
                    let k = t.name.iter().position(|n| n == task).ok_or(format!("no {task} agents"))?;
                    let band = if crossing {
                        (lo - 1.0, hi + 1.0)
                    } else {
                        (end - COARSE, end + COARSE)
                    };
                    let agents = reward_agents(table(&s.reward_agents, "reward_agents")?, task);
                    // The statistic of a set of agents: their batches pooled per count, as Fig. 12.
                    let stat = |g: &[Vec<BTreeMap<u64, (f64, usize)>>]| {
                        let mut by: BTreeMap<u64, (f64, usize)> = BTreeMap::new();
                        for (&n, &(sum, k)) in g[0].iter().flatten() {
                            let e = by.entry(n).or_insert((0.0, 0));
                            e.0 += sum;
                            e.1 += k;
                        }
                        let run = running_mean_of_counts(by, RUNNING_ALPHA);
                        if crossing {
                            zero_crossing(&run).unwrap_or(f64::NAN)
                        } else {
                            run.last().map_or(f64::NAN, |r| r.3)
                        }
                    };
                    let n = t.agents[k].to_string();
                    let value = if crossing {
                        t.zero_crossing[k]
                    } else {
                        Some(t.final_running_mean[k])
                    };
                    let seed = seed_of(&format!("{task}: {what}"));
                    match bootstrap(&[agents], seed, stat) {
                        Some(i) => Ok(Outcome {
                            ours: fmt_interval(&i, 2),
                            n,
                            test: format!(
                                "95 % bootstrap interval over agents (batches pooled per count as Fig. 12) \
                                 vs paper ± tolerance = [{:.1}, {:.1}]",
                                band.0, band.1
                            ),
                            verdict: level(i, band.0, band.1),
                            note: String::new(),
                        }),
                        None => {
                            let inside = value.is_some_and(|v| v >= band.0 && v <= band.1);
                            Ok(Outcome {
                                ours: value.map_or("never crosses".into(), |v| format!("{v:.2}")),
                                n,
                                test: format!(
                                    "point estimate of the pooled running mean in [{:.1}, {:.1}]",
                                    band.0, band.1
                                ),
                                verdict: if inside { Verdict::Consistent } else { Verdict::Contradicted },
                                note: "no interval: fewer than half of the resamples of agents give the \
                                       statistic (a running mean that does not cross 0), so a point \
                                       inside the band is at most consistent"
                                    .into(),
                            })
                        }
                    }
                },
            );
        }
    }
    let text = "RD and RE cosines do not differ at the same number of goal rewards per batch";
    r.judge(
        claim(
            K,
            text,
            Source::Text("no meaningful RD/RE difference (§K.6)"),
            a,
            "fig12",
            "no difference",
        ),
        |s| {
            let t = table(&s.reward_running_mean, "reward_running_mean")?;
            // Per goal-reward count that both tasks have ≥ 3 batches of: RD's mean − RE's.
            let at = |task: &str| -> BTreeMap<i64, f64> {
                (0..t.name.len())
                    .filter(|&k| t.name[k] == task && t.batches[k] >= 3)
                    .map(|k| (t.goal_rewards[k], t.mean_cosine[k]))
                    .collect()
            };
            let (rd, re) = (at("RD"), at("RE"));
            let d: Vec<f64> = rd
                .iter()
                .filter_map(|(g, x)| re.get(g).map(|y| x - y))
                .collect();
            if d.len() < 2 {
                return Err(format!(
                    "{} goal-reward counts with ≥ 3 batches of both (2 needed)",
                    d.len()
                ));
            }
            let mut o = no_difference_of(&d, &[], 2.0 * COARSE, 3)?;
            o.n = format!("{} goal-reward counts", d.len());
            o.note = "units are goal-reward counts (batches pooled over agents), not agents".into();
            Ok(o)
        },
    );
}

/// §K.7's read-outs of Figs. 13B/14B at ≈2.4e6: (condition, spatial, direction).
const FIG13: [(&str, f64, f64); 13] = [
    ("Control", 0.425, 0.39),
    ("AD (E)", 0.51, 0.53),
    ("AD (N/E)", 0.50, 0.51),
    ("AD (N)", 0.49, 0.48),
    ("GD", 0.49, 0.445),
    ("TP", 0.47, 0.45),
    ("QP", 0.56, 0.50),
    ("LR (E)", 0.515, 0.56),
    ("FW", 0.51, 0.54),
    ("LR (N/E)", 0.51, 0.59),
    ("LR (N)", 0.51, 0.50),
    ("RD", 0.485, 0.41),
    ("RE", 0.487, 0.43),
];
const LATE: u64 = 2_400_000;

/// Per condition, its agents' score at ≈2.4e6 (spatial or direction).
fn late_scores(
    t: &RepresentationAgents,
    names: &[&str],
    spatial: bool,
) -> Result<Vec<Vec<f64>>, String> {
    names
        .iter()
        .map(|n| {
            let v: Vec<f64> = scores_at(t, n, LATE, false)
                .iter()
                .map(|s| s.of(spatial))
                .collect();
            need(&v, n).map(|_| v)
        })
        .collect()
}

fn representations(r: &mut Rows) {
    const K: &str = "K.7";
    let a = StudyId::Aux1600;
    for (name, ps, pd) in FIG13 {
        for (what, spatial, paper) in [("spatial", true, ps), ("direction", false, pd)] {
            let text = format!("{name}: {what} score at ≈2.4e6 steps");
            r.judge(
                claim(
                    K,
                    &text,
                    Source::Figure(if spatial {
                        "Fig. 13B read-out"
                    } else {
                        "Fig. 14B read-out"
                    }),
                    a,
                    if spatial { "fig13" } else { "fig14" },
                    format!("≈{paper}"),
                ),
                |s| {
                    let rows = scores_at(
                        table(&s.representation_agents, "representation_agents")?,
                        name,
                        LATE,
                        false,
                    );
                    let v: Vec<f64> = rows.iter().map(|x| x.of(spatial)).collect();
                    need(&v, name)?;
                    let mut o = level_of(&v, (paper, paper, SCORE), None, 3)?;
                    o.note = format!("at {} steps", rows[0].env_steps);
                    Ok(o)
                },
            );
        }
    }
    for (what, spatial, paper) in [("spatial", true, 0.39), ("direction", false, 0.25)] {
        let text = format!("Control: {what} score at the first checkpoint");
        r.judge(
            claim(
                K,
                &text,
                Source::Figure(if spatial {
                    "Fig. 13B read-out"
                } else {
                    "Fig. 14B read-out"
                }),
                a,
                if spatial { "fig13" } else { "fig14" },
                format!("≈{paper}"),
            ),
            |s| {
                let v: Vec<f64> = scores_at(
                    table(&s.representation_agents, "representation_agents")?,
                    "Control",
                    0,
                    true,
                )
                .iter()
                .map(|x| x.of(spatial))
                .collect();
                need(&v, "Control")?;
                level_of(&v, (paper, paper, SCORE), None, 3)
            },
        );
    }
    let text = "spatial score: categorical > numerical > control (means of the tasks' agent means, ≈2.4e6)";
    r.judge(
        claim(
            K,
            text,
            Source::Text("Categorical > numerical > control (§K.7)"),
            a,
            "fig13",
            "categorical > numerical > control",
        ),
        |s| {
            let names: Vec<&str> = std::iter::once("Control")
                .chain(NUMERICAL)
                .chain(CATEGORICAL)
                .collect();
            let g = late_scores(
                table(&s.representation_agents, "representation_agents")?,
                &names,
                true,
            )?;
            let cats = |g: &[Vec<f64>]| -> (f64, f64, f64) {
                let m: Vec<f64> = g.iter().map(|v| mean(v)).collect();
                (m[0], mean(&m[1..6]), mean(&m[6..11]))
            };
            let (c, nu, ca) = cats(&g);
            order_of(
                &g,
                text,
                |g| {
                    let (c, nu, ca) = cats(g);
                    ca > nu && nu > c
                },
                format!("categorical {ca:.3}, numerical {nu:.3}, control {c:.3}"),
            )
        },
    );
    let text = "direction score: every non-reward task above control (≈2.4e6)";
    r.judge(
        claim(
            K,
            text,
            Source::Text("All non-reward tasks improve direction representations (§K.7)"),
            a,
            "fig14",
            "all 10 above",
        ),
        |s| {
            let names: Vec<&str> = std::iter::once("Control")
                .chain(NUMERICAL)
                .chain(CATEGORICAL)
                .collect();
            let g = late_scores(
                table(&s.representation_agents, "representation_agents")?,
                &names,
                false,
            )?;
            let below: Vec<&str> = (1..g.len())
                .filter(|&k| mean(&g[k]) <= mean(&g[0]))
                .map(|k| names[k])
                .collect();
            order_of(
                &g,
                text,
                |g| g[1..].iter().all(|v| mean(v) > mean(&g[0])),
                if below.is_empty() {
                    "all 10 above".into()
                } else {
                    format!("not above: {}", below.join(", "))
                },
            )
        },
    );
    for name in ["RD", "RE"] {
        let text =
            format!("{name}: direction score not above control (reward tasks are the exception)");
        r.judge(
            claim(K, &text, Source::Text("All non-reward tasks improve direction representations (§K.7): the reward tasks do not"), a, "fig14", "no improvement"),
            |s| {
                let g = late_scores(table(&s.representation_agents, "representation_agents")?, &["Control", name], false)?;
                no_difference_of(&g[1], &g[0], 2.0 * SCORE, 3)
            },
        );
    }
    for (what, spatial) in [("spatial", true), ("direction", false)] {
        let text = format!("AD (E) has the highest {what} score of the numerical tasks");
        r.judge(
            claim(
                K,
                &text,
                Source::Text(if spatial {
                    "AD (E) ≈0.51 (highest numerical) (§K.7)"
                } else {
                    "AD (E) ≈0.53, the highest numerical direction score (§K.7)"
                }),
                a,
                if spatial { "fig13" } else { "fig14" },
                "AD (E) highest",
            ),
            |s| {
                let g = late_scores(
                    table(&s.representation_agents, "representation_agents")?,
                    &NUMERICAL,
                    spatial,
                )?;
                let m: Vec<f64> = g.iter().map(|v| mean(v)).collect();
                order_of(
                    &g,
                    &text,
                    |g| argmax(&g.iter().map(|v| mean(v)).collect::<Vec<_>>()) == 0,
                    format!("highest: {} ({:.3})", NUMERICAL[argmax(&m)], m[argmax(&m)]),
                )
            },
        );
    }
    let text = "QP has the highest spatial score of all tasks";
    r.judge(
        claim(
            K,
            text,
            Source::Text("QP ≈0.56 (highest overall) (§K.7)"),
            a,
            "fig13",
            "QP highest",
        ),
        |s| {
            let g = late_scores(
                table(&s.representation_agents, "representation_agents")?,
                &TASKS,
                true,
            )?;
            let qp = TASKS.iter().position(|n| *n == "QP").unwrap_or(8);
            let m: Vec<f64> = g.iter().map(|v| mean(v)).collect();
            order_of(
                &g,
                text,
                |g| argmax(&g.iter().map(|v| mean(v)).collect::<Vec<_>>()) == qp,
                format!("highest: {} ({:.3})", TASKS[argmax(&m)], m[argmax(&m)]),
            )
        },
    );
    for (what, spatial) in [("spatial", true), ("direction", false)] {
        let text =
            format!("{what} scores stabilise after ≈1e6 steps (≈2.4e6 vs ≈1e6, every agent)");
        r.judge(
            claim(
                K,
                &text,
                Source::Text("representation scores stabilise after ≈10^6 steps (§K.0)"),
                a,
                if spatial { "fig13" } else { "fig14" },
                "no change",
            ),
            |s| {
                let t = table(&s.representation_agents, "representation_agents")?;
                let d: Vec<f64> = FIG13
                    .iter()
                    .flat_map(|(n, _, _)| {
                        let late = scores_at(t, n, LATE, false);
                        let mid = scores_at(t, n, 1_000_000, false);
                        late.into_iter()
                            .zip(mid)
                            .map(|(l, m)| l.of(spatial) - m.of(spatial))
                            .collect::<Vec<_>>()
                    })
                    .collect();
                need(&d, "the conditions")?;
                no_difference_of(&d, &[], 2.0 * SCORE, 3)
            },
        );
    }
    let points = |s: &Study| -> Result<Vec<(f64, f64, f64)>, String> {
        let t = table(&s.representation_agents, "representation_agents")?;
        let mut groups: Vec<&str> = t.group.iter().map(String::as_str).collect();
        groups.sort_unstable();
        groups.dedup();
        let p: Vec<(f64, f64, f64)> = groups
            .iter()
            .flat_map(|g| scores_at(t, g, LATE, false))
            .filter_map(|x| x.direct.map(|d| (x.spatial, x.direction, d)))
            .collect();
        if p.len() < 4 {
            return Err(format!("{} agents with a direct share (4 needed)", p.len()));
        }
        Ok(p)
    };
    let r2 = |p: &[(f64, f64, f64)], spatial: bool| -> f64 {
        let x: Vec<f64> = p.iter().map(|q| if spatial { q.0 } else { q.1 }).collect();
        let y: Vec<f64> = p.iter().map(|q| q.2).collect();
        linregress(&x, &y).map_or(f64::NAN, |(_, _, r)| r * r)
    };
    for (what, spatial, paper) in [("spatial", true, 0.14), ("direction", false, 0.35)] {
        let text = format!("late direct-strategy use vs {what} score: R²");
        r.judge(
            claim(
                K,
                &text,
                Source::Figure(if spatial {
                    "Fig. 13C title"
                } else {
                    "Fig. 14C title"
                }),
                a,
                if spatial { "fig13" } else { "fig14" },
                format!("{paper}"),
            ),
            |s| {
                let p = points(s)?;
                let i = bootstrap(std::slice::from_ref(&p), seed_of(&text), |g| {
                    r2(&g[0], spatial)
                })
                .ok_or("no finite R²")?;
                Ok(Outcome {
                    ours: fmt_interval(&i, 2),
                    n: p.len().to_string(),
                    test: format!(
                        "95 % bootstrap interval vs paper ± {R2} = [{:.2}, {:.2}]",
                        paper - R2,
                        paper + R2
                    ),
                    verdict: level(i, paper - R2, paper + R2),
                    note: String::new(),
                })
            },
        );
    }
    let text =
        "direction score predicts direct use better than spatial score (R² direction > spatial)";
    r.judge(
        claim(
            K,
            text,
            Source::Figure("Figs. 13C/14C titles: R² 0.14 vs 0.35"),
            a,
            "fig14",
            "direction > spatial",
        ),
        |s| {
            let p = points(s)?;
            let (sp, di) = (r2(&p, true), r2(&p, false));
            let (share, holds) = bootstrap_share(std::slice::from_ref(&p), seed_of(text), |g| {
                r2(&g[0], false) > r2(&g[0], true)
            })
            .ok_or("no agents")?;
            Ok(Outcome {
                ours: format!("R² spatial {sp:.2}, direction {di:.2}"),
                n: p.len().to_string(),
                test: format!(
                    "bootstrap over agents: holds in {:.0} % of {} resamples",
                    100.0 * share,
                    super::verdict::RESAMPLES
                ),
                verdict: order(share, holds),
                note: String::new(),
            })
        },
    );
}

fn fwqp(r: &mut Rows) {
    const K: &str = "K.8";
    let a = StudyId::Aux1600;
    for other in ["FW", "QP"] {
        let text = format!("FW+QP slower than {other} early");
        r.judge(
            claim(
                K,
                &text,
                Source::Text("Slower early learning than either single task (§K.8)"),
                a,
                "fig15",
                "slower",
            ),
            |s| {
                let t = table(&s.performance_agents, "performance_agents")?;
                let (x, y) = (
                    performance(t, "FW+QP", "early"),
                    performance(t, other, "early"),
                );
                need(&x, "FW+QP")?;
                need(&y, other)?;
                difference_of(&x, &y, 1.0, 2.0 * STEPS, 1, "")
            },
        );
    }
    for (other, p) in [("FW", 0.21), ("QP", 0.12)] {
        for stat in ["mean", "median"] {
            let text = format!("FW+QP better than {other} late, in the {stat} (not significant)");
            r.judge(
                claim(K, &text, Source::Text("late (2.9e6) better mean and median than FW (p = 0.21) and QP (p = 0.12), not significant (§K.8)"), a, "fig15", format!("better {stat}, p = {p}")),
                |s| {
                    let t = table(&s.performance_agents, "performance_agents")?;
                    let g = vec![performance(t, "FW+QP", "late"), performance(t, other, "late")];
                    let f = |v: &[f64]| if stat == "mean" { mean(v) } else { median(v) };
                    let e = effect(&g[0], &g[1]);
                    let mut o = order_of(
                        &g,
                        &text,
                        |g| f(&g[0]) < f(&g[1]),
                        format!("{stat} {:.1} vs {:.1}", f(&g[0]), f(&g[1])),
                    )?;
                    if let Some(e) = e {
                        o.note = format!("Student t p = {:.3} (paper {p})", e.p);
                    }
                    Ok(o)
                },
            );
        }
    }
    for (what, spatial, paper, best) in [
        ("spatial", true, 0.56, "QP"),
        ("direction", false, 0.54, "FW"),
    ] {
        let text = format!("FW+QP: {what} score at ≈2.4e6 steps");
        r.judge(
            claim(
                K,
                &text,
                Source::Figure("Fig. 15C/D read-out"),
                a,
                "fig15",
                format!("≈{paper}"),
            ),
            |s| {
                let v: Vec<f64> = scores_at(
                    table(&s.representation_agents, "representation_agents")?,
                    "FW+QP",
                    LATE,
                    false,
                )
                .iter()
                .map(|x| x.of(spatial))
                .collect();
                need(&v, "FW+QP")?;
                level_of(&v, (paper, paper, SCORE), None, 3)
            },
        );
        let text =
            format!("FW+QP's {what} score is comparable to {best}'s (the better single task)");
        r.judge(
            claim(K, &text, Source::Text("Representations comparable to the best of either task (spatial ≈QP level, direction ≈FW level) (§K.8)"), a, "fig15", "comparable"),
            |s| {
                let g = late_scores(table(&s.representation_agents, "representation_agents")?, &["FW+QP", best], spatial)?;
                no_difference_of(&g[0], &g[1], 2.0 * SCORE, 3)
            },
        );
    }
}

fn biology(r: &mut Rows) {
    const K: &str = "K.9";
    let text =
        "Faced Wall agents' spatial-strategy share rises from early (8e4) to late (1.6e6) learning";
    r.judge(
        claim(
            K,
            text,
            Source::Text(
                "spatial fraction increases early→late in mice, humans and FW agents (§K.9)",
            ),
            StudyId::Aux1600,
            "fig16",
            "rises",
        ),
        |s| {
            let t = table(&s.strategy_agents, "strategy_agents")?;
            let d = paired(
                &strategy_at(t, "FW", &SPATIAL, 1_600_000),
                &strategy_at(t, "FW", &SPATIAL, 80_000),
            );
            need(&d, "FW")?;
            difference_of(&d, &[], 1.0, 2.0 * SHARE, 2, "")
        },
    );
}

/// What the classifier's calls on unseen agents can do to a strategy share: its corner-test
/// recall, and per class the factor that takes a called share to the labelled share it stands for
/// (src/analysis/strategy.rs `labelled_per_called`) — a few per cent for all but the corner test.
fn classifier_bounds() -> String {
    let factors: Vec<String> = Strategy::ALL
        .iter()
        .map(|s| format!("{} ×{:.2}", s.display(), s.labelled_per_called()))
        .collect();
    format!(
        "on agents it has not seen the forest finds {} % of corner tests, and a called share times {} is about the labelled share it stands for (labelled / called episodes per class, docs/strategies.md)",
        Strategy::CornerTest.unseen_agent_recall(),
        factors.join(", ")
    )
}

/// The measured reason a row is contradicted or inconclusive, where this project measured one.
fn cause(f: &Finding) -> Option<Cause> {
    let (claim, section) = (f.claim.as_str(), f.section);
    let ours = |text: &str| {
        Some(Cause {
            text: text.into(),
            ours: true,
        })
    };
    let theirs = |text: String| Some(Cause { text, ours: false });
    match f.verdict {
        Verdict::Inconclusive => theirs(format!(
            "too few agents for this spread: n = {}; the interval is wider than the test can decide at this n",
            f.n
        )),
        Verdict::Contradicted => match section {
            "K.1" if claim.starts_with("1 Wall Color") && claim.contains("corner") => ours(
                &format!(
                    "GUIDE.md's rule, not the classifier's recall: {}; these agents' late episodes, looked at, are rings along the walls and runs from corner to corner, which GUIDE.md calls circling (docs/strategies.md, §K.1 shares at 10 agents, with pictures)",
                    classifier_bounds()
                ),
            ),
            "K.1" | "K.5" | "K.9" if claim.contains("share") || claim.contains("corner") || claim.contains("circling") || claim.contains("stuck") || claim.contains("direct") => theirs(
                format!(
                    "not the classifier, as far as its unseen-agent calls tell: {}; nothing else measured",
                    classifier_bounds()
                ),
            ),
            "K.1" | "K.2" => theirs(
                "seed variation of RL levels: our agents' smoothed lengths spread by tens of steps between seeds (the n and interval of the row)".into(),
            ),
            "K.3" if claim.starts_with("TP") => theirs(
                "the TP target (the fraction of the episode left) spreads out as episodes shorten, so its loss floor — the target's variance — rises over training; target, head and loss match the original code (scripts/tp_loss_bounds.py)".into(),
            ),
            "K.3" if NUMERICAL.iter().any(|n| claim.starts_with(n)) => theirs(
                "not the update: the numerical heads' update, loss form and targets replay the original's within 1e-5 (tests/fixtures/golden-update: GD, AD (N/E), TP); the loss is measured on each agent's own trajectories, so its end level follows the behaviour it reached".into(),
            ),
            "K.3" => theirs(
                "the loss is measured on each agent's own trajectories, so its end level follows the behaviour the agent reached".into(),
            ),
            "K.6" if NUMERICAL.iter().any(|n| claim.starts_with(n)) => ours(
                "not the update (it replays the original's within 1e-5, issue 30's fixtures): the gradient probe's own auxiliary-loss code (src/agent/probe.rs) is checked against no recording of the original's §H.2 script — the next place to look",
            ),
            "K.7" | "K.8" if claim.contains("first checkpoint") => theirs(
                "at the first checkpoint the untrained agents score at the noise baseline of the map lattice under every map choice measured (docs/representation.md); the paper's dip is not reproduced by any of them".into(),
            ),
            "K.7" | "K.8" if claim.contains("spatial") => ours(
                "the spatial-map kernel (truncated Gaussian σ = 10) and start-set averaging are this project's defaults, chosen against §K.7 on the reduced study (docs/representation.md); the paper's condition means differ by as little as 0.005",
            ),
            "K.7" | "K.8" if claim.contains("direction") => ours(
                "direction maps pool the rim and random start sets (this project's default `direction_combine: pooled`, chosen against §K.7 on the reduced study, docs/representation.md)",
            ),
            _ => theirs(
                "none measured yet: no measurement of this project points at a cause; the row's \
                 interval says how far from the paper it lies"
                    .into(),
            ),
        },
        _ => None,
    }
}

/// Each verdict's count over the counted rows with the given provenance kind (`text`, `figure`).
pub fn tally(rows: &[Finding], kind: &str) -> BTreeMap<Verdict, usize> {
    let mut t: BTreeMap<Verdict, usize> = BTreeMap::new();
    for f in rows
        .iter()
        .filter(|f| f.counted() && f.source.kind() == kind)
    {
        *t.entry(f.verdict).or_default() += 1;
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    fn strategy(rows: &[(&str, &str, u64, &str, f64)]) -> StrategyAgents {
        let mut t = StrategyAgents::default();
        for &(g, a, s, c, f) in rows {
            t.group.push(g.into());
            t.agent.push(a.into());
            t.env_steps.push(s);
            t.class.push(c.into());
            t.fraction.push(f);
        }
        t
    }

    #[test]
    fn strategy_shares_are_per_agent_means_over_the_phase_checkpoints() {
        // One agent, 5 checkpoints; direct share 0, .1, .2, .3, .4: early = .1, .2; late = .2–.4.
        let rows: Vec<(&str, &str, u64, &str, f64)> = (0..5)
            .map(|k| ("FW", "a", 10 * k as u64, "direct", 0.1 * k as f64))
            .collect();
        let t = strategy(&rows);
        let early = strategy_share(&t, "FW", &["direct"], Phase::Early);
        let late = strategy_share(&t, "FW", &["direct"], Phase::Late);
        assert!((early["a"] - 0.15).abs() < 1e-12 && (late["a"] - 0.3).abs() < 1e-12);
        assert!(strategy_share(&t, "QP", &["direct"], Phase::Late).is_empty());
        // Two classes sum per checkpoint before the mean over checkpoints.
        let two = strategy(&[
            ("FW", "a", 0, "direct", 0.2),
            ("FW", "a", 0, "corner_test", 0.3),
            ("FW", "a", 0, "stuck", 0.5),
        ]);
        assert!(
            (strategy_share(&two, "FW", &["direct", "corner_test"], Phase::All)["a"] - 0.5).abs()
                < 1e-12
        );
    }

    #[test]
    fn a_missing_study_gives_rows_without_data_that_the_tally_leaves_out() {
        let rows = findings(&Evidence::default());
        assert!(rows.len() > 100, "{}", rows.len());
        assert!(rows.iter().all(|r| r.verdict == Verdict::NoData));
        assert!(tally(&rows, "text").is_empty() && tally(&rows, "figure").is_empty());
    }

    fn performance_table(groups: &[(&str, &[f64])]) -> PerformanceAgents {
        let mut t = PerformanceAgents::default();
        for (g, values) in groups {
            for (k, v) in values.iter().enumerate() {
                t.instance.push(format!("{g}{k}"));
                t.group.push(g.to_string());
                t.phase.push("late".into());
                t.env_steps.push(2_900_000);
                t.length.push(*v);
            }
        }
        t
    }

    fn aux_study(p: PerformanceAgents) -> Evidence {
        Evidence {
            aux1600: Some(Study {
                performance_agents: Ok(p),
                ..Study::default()
            }),
            ..Evidence::default()
        }
    }

    #[test]
    fn fig8_rows_can_be_confirmed_contradicted_or_left_open() {
        let verdict = |fw: &[f64], gd: &[f64]| {
            let control = [70.0, 72.0, 75.0, 78.0, 80.0, 68.0, 74.0, 76.0, 71.0, 79.0];
            let rows = findings(&aux_study(performance_table(&[
                ("Control", &control),
                ("FW", fw),
                ("GD", gd),
            ])));
            let v = |c: &str| rows.iter().find(|x| x.claim == c).unwrap().verdict;
            (
                v("FW vs control, late (2.9e6)"),
                v("GD vs control, late (2.9e6)"),
            )
        };
        let spread = |m: f64| -> Vec<f64> { (0..10).map(|k| m + (k % 5) as f64 - 2.0).collect() };
        // FW far better (the paper's **), GD equal within ±10 steps (the paper's n.s.).
        assert_eq!(
            verdict(&spread(47.0), &spread(74.9)),
            (Verdict::Confirmed, Verdict::Confirmed)
        );
        // FW the same as control: the paper's improvement is excluded → contradicted; GD far
        // worse: the paper's "no difference" is contradicted.
        assert_eq!(
            verdict(&spread(75.0), &spread(110.0)),
            (Verdict::Contradicted, Verdict::Contradicted)
        );
        // Wide noise at n = 3: neither decides.
        let (f, g) = verdict(&[20.0, 70.0, 120.0], &[30.0, 80.0, 130.0]);
        assert_eq!((f, g), (Verdict::Consistent, Verdict::Inconclusive));
    }

    #[test]
    fn reward_running_mean_rows_get_a_bootstrap_interval_over_agents() {
        // RD: 10 agents, each +1 below 8 goal rewards and −1 from 8 to 30: every resample of agents
        // is the same curve, so the interval is the point; crossing in 8–9, end near −1.
        let (mut a, mut c) = (RewardAgents::default(), RewardCrossing::default());
        let mut pooled = Vec::new();
        for agent in 0..10 {
            for n in 0..=30u64 {
                let cos = if n < 8 { 1.0 } else { -1.0 };
                a.task.push("reward_distal".into());
                a.name.push("RD".into());
                a.agent.push(format!("a{agent}"));
                a.goal_rewards.push(n as i64);
                a.batches.push(1);
                a.sum_cosine.push(cos);
                pooled.push((n, cos));
            }
        }
        let run = crate::analysis::gradients::running_mean(&pooled, RUNNING_ALPHA);
        c.task.push("reward_distal".into());
        c.name.push("RD".into());
        c.agents.push(10);
        c.batches.push(pooled.len() as u64);
        c.zero_crossing.push(zero_crossing(&run));
        c.max_goal_rewards.push(30);
        c.final_running_mean.push(run.last().unwrap().3);
        let study = Study {
            reward_agents: Ok(a),
            reward_crossing: Ok(c),
            ..Study::default()
        };
        let rows = findings(&Evidence {
            aux1600: Some(study),
            ..Evidence::default()
        });
        let row = |c: &str| rows.iter().find(|x| x.claim == c).unwrap();
        let crossing =
            row("RD: running mean of the reward cosine crosses 0 (goal rewards per batch)");
        assert_eq!(crossing.verdict, Verdict::Confirmed, "{}", crossing.ours);
        assert!(crossing.ours.starts_with("8."), "{}", crossing.ours);
        assert!(crossing.test.contains("bootstrap interval over agents"));
        // The end of the running mean is ≈ −1, outside −0.7 ± 0.1 with no spread: contradicted.
        let end = row("RD: running mean at the most goal rewards");
        assert_eq!(end.verdict, Verdict::Contradicted, "{}", end.ours);
        // RE has no agents in the table: its rows say so rather than being dropped.
        assert!(rows
            .iter()
            .any(|x| x.claim.starts_with("RE: running mean") && x.verdict == Verdict::NoData));
    }

    #[test]
    fn batch_1600_is_counted_once_with_north_poster() {
        let mut c = CurveAgents::default();
        for (g, k, v) in [
            ("batch_size=1600", "a", 64.0),
            ("batch_size=1600", "b", 66.0),
            ("batch_size=1600", "c", 65.0),
        ] {
            c.instance.push(k.into());
            c.group.push(g.into());
            c.env_steps.push(3_000_000);
            c.length.push(v);
            c.last.push(true);
        }
        let rows = findings(&Evidence {
            batches: Some(Study {
                curve_agents: Ok(c),
                ..Study::default()
            }),
            ..Evidence::default()
        });
        let b1600 = rows
            .iter()
            .find(|r| r.claim.starts_with("batch 1600: final"))
            .unwrap();
        assert_eq!(b1600.verdict, Verdict::Confirmed);
        assert!(b1600.same_as.is_some() && !b1600.counted());
        let b800 = rows
            .iter()
            .find(|r| r.claim.starts_with("batch 800: final"))
            .unwrap();
        assert_eq!(b800.verdict, Verdict::NoData);
    }

    #[test]
    fn the_batch_3200_rows_are_beyond_the_paper_and_not_tallied() {
        let p = performance_table(&[
            ("Control", &[70.0, 72.0, 74.0]),
            ("FW", &[40.0, 42.0, 44.0]),
        ]);
        let rows = findings(&Evidence {
            aux3200: Some(Study {
                performance_agents: Ok(p),
                ..Study::default()
            }),
            ..Evidence::default()
        });
        let late = rows
            .iter()
            .find(|r| r.claim == "batch 3200: FW vs control, late")
            .unwrap();
        assert!(matches!(late.source, Source::Beyond(_)) && !late.counted());
        assert_eq!(late.verdict, Verdict::Contradicted);
        assert!(tally(&rows, "text").is_empty() && tally(&rows, "figure").is_empty());
    }

    #[test]
    fn the_tp_loss_row_says_what_the_text_says() {
        let mut t = AuxLossAgents::default();
        for (k, (s, e)) in [(1.7, 1.8), (1.6, 1.75), (1.8, 1.76), (1.7, 1.7)]
            .iter()
            .enumerate()
        {
            t.instance.push(format!("tp{k}"));
            t.group.push("TP".into());
            t.start.push(*s);
            t.end.push(*e);
        }
        let rows = findings(&Evidence {
            aux1600: Some(Study {
                aux_loss_agents: Ok(t),
                ..Study::default()
            }),
            ..Evidence::default()
        });
        let tp = rows
            .iter()
            .find(|r| r.claim.starts_with("TP: the exception"))
            .unwrap();
        assert_eq!(tp.verdict, Verdict::Confirmed, "{tp:?}");
        let end = rows
            .iter()
            .find(|r| r.claim == "TP: auxiliary loss at the end of training")
            .unwrap();
        assert_eq!(end.verdict, Verdict::Contradicted);
        assert!(end
            .cause
            .as_ref()
            .is_some_and(|c| c.text.contains("tp_loss_bounds")));
    }

    #[test]
    fn excess_variation_is_zero_for_monotone_series() {
        assert_eq!(excess_variation(&[0.1, 0.2, 0.5]), 0.0);
        assert!((excess_variation(&[0.1, 0.5, 0.2, 0.6]) - (0.4 + 0.3 + 0.4 - 0.5)).abs() < 1e-12);
    }
}
