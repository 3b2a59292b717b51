//! The paper's claims (REFERENCE_SPEC §K.1–§K.9), each checked against the summary tables of the
//! study's reports: the paper's value, ours with its spread and n, the test, and a verdict.
//!
//! Pure functions over [`Table`]s (the report stage's outputs). The rules, written once here so
//! that every row is judged alike (docs/findings.md repeats them):
//!
//! - **A level** ("≈27 steps", "≈0.51"): the paper's value widened by its read-out tolerance (§K:
//!   ±5 steps, ±0.02 for scores, ±0.05 for strategy fractions read off stacked bars, ±0.01 for
//!   cosines, 10 % for losses) is compared with the 95 % Student-t interval of our mean over agents.
//!   They overlap → *holds*; they do not → *does not hold*; fewer than 2 agents → *not testable*.
//! - **A significant difference** (§F.1's two-sided Student t-test, p < 0.05): ours significant in
//!   the paper's direction → *holds*; significant the other way → *does not hold*; not significant
//!   → *not testable at this n* (the paper's 10 agents per condition have more power than ours).
//! - **No significant difference** claimed: ours not significant → *holds* (weak evidence at small
//!   n: the row says so); significant → *does not hold*.
//! - **An order or a sign** without a test in the paper: judged on the means, said so.

use super::stats::{mean, sample_sd, ttest_from_summary};
use crate::table::Table;
use std::collections::BTreeMap;

/// A report's tables by name, and which study it summarises.
#[derive(Debug, Default)]
pub struct Study {
    pub tables: BTreeMap<String, Table>,
}

impl Study {
    fn table(&self, name: &str) -> Option<&Table> {
        self.tables.get(name).filter(|t| t.num_rows() > 0)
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

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    Holds,
    DoesNotHold,
    NotTestable,
}

impl Verdict {
    pub fn label(self) -> &'static str {
        match self {
            Verdict::Holds => "holds",
            Verdict::DoesNotHold => "does not hold",
            Verdict::NotTestable => "not testable at this n",
        }
    }
}

/// One claim of §K and what our tables say of it.
#[derive(Debug, Clone, PartialEq)]
pub struct Finding {
    /// `K.4`.
    pub section: &'static str,
    pub claim: String,
    pub paper: String,
    pub ours: String,
    /// Agents behind `ours` (per group where several are compared).
    pub n: String,
    pub test: String,
    pub verdict: Verdict,
    /// Why, when the verdict needs a reason (missing data, low power, a likely cause).
    pub note: String,
}

/// Values of one group of a study: mean, sample SD and count over agents.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Summary {
    pub mean: f64,
    pub sd: f64,
    pub n: usize,
}

impl Summary {
    pub fn of(values: &[f64]) -> Summary {
        Summary {
            mean: mean(values),
            sd: sample_sd(values),
            n: values.len(),
        }
    }

    /// The 95 % Student-t interval of the mean (the mean itself below two agents).
    pub fn ci(&self) -> (f64, f64) {
        if self.n < 2 || !self.sd.is_finite() {
            return (self.mean, self.mean);
        }
        let half = t_quantile(self.n - 1) * self.sd / (self.n as f64).sqrt();
        (self.mean - half, self.mean + half)
    }

    fn text(&self, digits: usize) -> String {
        if self.n < 2 {
            return format!("{:.digits$}", self.mean);
        }
        let (lo, hi) = self.ci();
        format!(
            "{:.digits$} ± {:.digits$} (95 % CI {:.digits$} – {:.digits$})",
            self.mean, self.sd, lo, hi
        )
    }
}

/// The 0.975 quantile of Student's t with `df` degrees of freedom.
fn t_quantile(df: usize) -> f64 {
    use statrs::distribution::{ContinuousCDF, StudentsT};
    StudentsT::new(0.0, 1.0, df as f64)
        .map(|d| d.inverse_cdf(0.975))
        .unwrap_or(f64::NAN)
}

/// A level claim: the paper's range `[lo, hi]` widened by `tol`, against our interval.
pub fn level(ours: Summary, lo: f64, hi: f64, tol: f64) -> Verdict {
    if ours.n < 2 || !ours.mean.is_finite() {
        return Verdict::NotTestable;
    }
    let (a, b) = ours.ci();
    if b >= lo - tol && a <= hi + tol {
        Verdict::Holds
    } else {
        Verdict::DoesNotHold
    }
}

/// What the paper says of a task against control.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Paper {
    /// No significant difference.
    Same,
    /// Significantly shorter episodes (better).
    Better,
    /// Significantly longer episodes (worse).
    Worse,
}

/// A difference claim judged by a two-sided Student t-test at 0.05 on `(task, control)`, where
/// larger values are worse (episode lengths).
pub fn difference(paper: Paper, test: Option<(f64, f64)>) -> (Verdict, String) {
    let Some((t, p)) = test else {
        return (
            Verdict::NotTestable,
            "fewer than 2 agents, or no spread".into(),
        );
    };
    let ours = if p >= 0.05 {
        Paper::Same
    } else if t > 0.0 {
        Paper::Worse
    } else {
        Paper::Better
    };
    let verdict = match (paper, ours) {
        (a, b) if a == b => Verdict::Holds,
        (Paper::Same, _) => Verdict::DoesNotHold,
        (_, Paper::Same) => Verdict::NotTestable,
        _ => Verdict::DoesNotHold,
    };
    let note = match (paper, ours, verdict) {
        (Paper::Same, Paper::Same, _) => "n.s. as the paper (weak evidence at small n)".into(),
        (_, Paper::Same, _) => format!(
            "n.s.; our mean is {} than control",
            if t > 0.0 { "worse" } else { "better" }
        ),
        _ => String::new(),
    };
    (verdict, note)
}

fn sig_text(test: Option<(f64, f64)>) -> String {
    test.map_or("–".into(), |(t, p)| format!("t = {t:.2}, p = {p:.3}"))
}

/// Column accessors that treat a missing or mistyped column as no data.
fn strs<'a>(t: &'a Table, c: &str) -> &'a [String] {
    t.strs(c).map(|v| v.as_slice()).unwrap_or(&[])
}
fn f64s<'a>(t: &'a Table, c: &str) -> &'a [f64] {
    t.f64s(c).map(|v| v.as_slice()).unwrap_or(&[])
}
fn u64s<'a>(t: &'a Table, c: &str) -> &'a [u64] {
    t.u64s(c).map(|v| v.as_slice()).unwrap_or(&[])
}

/// Per-agent final mean episode length of a group (`final_lengths`).
fn finals(s: &Study, group: &str) -> Vec<f64> {
    let Some(t) = s.table("final_lengths") else {
        return vec![];
    };
    strs(t, "group")
        .iter()
        .zip(f64s(t, "final_mean_length_100k"))
        .filter(|(g, _)| g.as_str() == group)
        .map(|(_, &v)| v)
        .collect()
}

/// Which checkpoints of a group count as early and late: the §E.1 checkpoints sorted by steps,
/// early = the 2nd and 3rd (≈1e5, 2e5 at batch 1600; the 1st is the untrained net), late = the
/// last 3 (≈1e6, 1.5e6, 2.4e6).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    Early,
    Late,
    All,
}

/// Per agent, the mean fraction of `class` over the `phase` checkpoints of `group`.
pub fn strategy_share(s: &Study, group: &str, class: &str, phase: Phase) -> Vec<f64> {
    let Some(t) = s.table("strategy_agents") else {
        return vec![];
    };
    let (g, a, st, c, f) = (
        strs(t, "group"),
        strs(t, "agent"),
        u64s(t, "env_steps"),
        strs(t, "class"),
        f64s(t, "fraction"),
    );
    let mut steps: Vec<u64> = (0..g.len())
        .filter(|&r| g[r] == group)
        .map(|r| st[r])
        .collect();
    steps.sort_unstable();
    steps.dedup();
    let chosen: Vec<u64> = match phase {
        Phase::Early => steps.iter().skip(1).take(2).copied().collect(),
        Phase::Late => steps.iter().rev().take(3).copied().collect(),
        Phase::All => steps.clone(),
    };
    let mut per: BTreeMap<&str, Vec<f64>> = BTreeMap::new();
    for r in 0..g.len() {
        if g[r] == group && c[r] == class && chosen.contains(&st[r]) {
            per.entry(a[r].as_str()).or_default().push(f[r]);
        }
    }
    per.values().map(|v| mean(v)).collect()
}

/// A row of a `performance_tests`-shaped table: (median, mean ± sd over n, test against control).
fn perf_row(s: &Study, table: &str, group: &str, phase: &str) -> Option<(f64, Summary)> {
    let t = s.table(table)?;
    let (g, ph, med, m, sd, n) = (
        strs(t, "group"),
        strs(t, "phase"),
        f64s(t, "median"),
        f64s(t, "mean"),
        f64s(t, "sd"),
        u64s(t, "agents"),
    );
    (0..g.len())
        .find(|&r| g[r] == group && ph[r] == phase)
        .map(|r| {
            (
                med[r],
                Summary {
                    mean: m[r],
                    sd: sd[r],
                    n: n[r] as usize,
                },
            )
        })
}

fn summary_test(a: Summary, b: Summary) -> Option<(f64, f64)> {
    ttest_from_summary((a.mean, a.sd, a.n), (b.mean, b.sd, b.n))
}

struct Rows(Vec<Finding>);

impl Rows {
    #[allow(clippy::too_many_arguments)]
    fn push(
        &mut self,
        section: &'static str,
        claim: impl Into<String>,
        paper: impl Into<String>,
        ours: impl Into<String>,
        n: impl Into<String>,
        test: impl Into<String>,
        verdict: Verdict,
        note: impl Into<String>,
    ) {
        self.0.push(Finding {
            section,
            claim: claim.into(),
            paper: paper.into(),
            ours: ours.into(),
            n: n.into(),
            test: test.into(),
            verdict,
            note: note.into(),
        });
    }

    fn missing(&mut self, section: &'static str, claim: &str, paper: &str, what: &str) {
        self.push(
            section,
            claim,
            paper,
            "–",
            "0",
            "–",
            Verdict::NotTestable,
            format!("no data: {what}"),
        );
    }

    /// A level claim on per-agent values.
    #[allow(clippy::too_many_arguments)]
    fn level(
        &mut self,
        section: &'static str,
        claim: &str,
        paper: &str,
        values: &[f64],
        (lo, hi, tol): (f64, f64, f64),
        digits: usize,
        what: &str,
    ) {
        if values.is_empty() {
            return self.missing(section, claim, paper, what);
        }
        let s = Summary::of(values);
        let v = level(s, lo, hi, tol);
        self.push(
            section,
            claim,
            paper,
            s.text(digits),
            s.n.to_string(),
            format!("95 % CI vs paper ± {tol}"),
            v,
            if v == Verdict::NotTestable {
                "fewer than 2 agents"
            } else {
                ""
            },
        );
    }
}

/// The tolerance of a value read off the paper's plots (§K's header).
const STEPS: f64 = 5.0;
const SCORE: f64 = 0.02;
const SHARE: f64 = 0.05;
const COSINE: f64 = 0.01;

/// Every claim of §K.1–§K.9 that the studies present can speak to, in the paper's order.
pub fn findings(e: &Evidence) -> Vec<Finding> {
    let mut r = Rows(Vec::new());
    variants(&mut r, e.variants.as_ref());
    batches(&mut r, e.batches.as_ref());
    aux_losses(&mut r, e.aux1600.as_ref());
    performance(&mut r, e.aux1600.as_ref(), e.aux3200.as_ref());
    strategies(&mut r, e.aux1600.as_ref(), e.width64.as_ref());
    cosines(&mut r, e.aux1600.as_ref());
    representations(&mut r, e.aux1600.as_ref());
    fwqp(&mut r, e.aux1600.as_ref());
    biology(&mut r, e.aux1600.as_ref());
    for f in r.0.iter_mut().filter(|f| f.verdict == Verdict::DoesNotHold) {
        if let Some(why) = likely_reason(f) {
            f.note = if f.note.is_empty() {
                format!("likely: {why}")
            } else {
                format!("{}; likely: {why}", f.note)
            };
        }
    }
    r.0
}

/// The most likely reason a claim does not hold, from what this project measured about each kind
/// of claim (the docs named in each text hold the measurement). `None` when nothing specific is
/// known: the row then stands without one rather than with a guess.
pub fn likely_reason(f: &Finding) -> Option<String> {
    let claim = f.claim.as_str();
    let agents = f.n.split(' ').next().unwrap_or("?");
    let seeds = || {
        format!(
            "seed variation — {agents} seeds here against the paper's 10, and RL levels move by \
             more than the tolerance between seed sets (North Poster, batch 3200: seeds 0–2 gave \
             40 ± 0.3 steps, seeds 10–19 53 ± 13)"
        )
    };
    let why = match f.section {
        "K.1" | "K.2" if claim.contains("final episode length") => seeds(),
        "K.1" | "K.5" if claim.contains("corner") => "the classifier under-reads corner tests: \
             it is its weakest class on agents it has not seen (leave-one-agent-out recall in \
             docs/strategies.md), and a missed corner test reads as Indirect or circling"
            .into(),
        "K.1" | "K.5" if claim.contains("share") || claim.contains("circling") => format!(
            "the classifier's boundaries (circling vs stuck, Indirect vs corner test) are its \
             least certain on unseen agents (docs/strategies.md), and {agents} agents here \
             against the paper's 10"
        ),
        "K.3" if claim.starts_with("TP:") => "the TP target (the fraction of the episode left) \
             spreads out as episodes shorten, so the loss floor — its variance — rises over \
             training; the target, head and loss match the original code (docs/gradients.md, \
             scripts/tp_loss_bounds.py)"
            .into(),
        "K.3" => "the loss is measured on each agent's own trajectories, so its end level follows \
             the behaviour reached; it falls as the paper says"
            .into(),
        "K.4" | "K.8" if claim.contains(" vs ") || claim.contains("than") => format!(
            "seed variation in the size of the effect: {agents} agents per group here against \
             the paper's 10, with episode lengths that differ by tens of steps between seeds"
        ),
        "K.6" if claim.contains("pooled over checkpoints") => "the interval treats every batch \
             as independent, but the batches come from a few agents, so it leaves out the \
             agent-to-agent spread and is too narrow (per-agent cosines: docs/gradients.md)"
            .into(),
        "K.6" => "a sign or crossing read from a few agents' running means, which move with \
             each agent's reward history (docs/gradients.md)"
            .into(),
        "K.7" | "K.8" if claim.contains("first checkpoint") => "at the first checkpoint the \
             untrained agents score at the noise baseline under every map choice; the control's \
             dip comes at the next checkpoints here, shallower than the paper's (Fig. 14B, \
             docs/representation.md)"
            .into(),
        "K.7" | "K.8" if claim.contains("score") => format!(
            "{agents} agents per condition here against 10; the paper's condition means differ \
             by as little as 0.005, and its values are read off plots (docs/representation.md \
             compares the map kernels against them)"
        ),
        _ => return None,
    };
    Some(why)
}

fn variants(r: &mut Rows, s: Option<&Study>) {
    const K: &str = "K.1";
    let Some(s) = s else {
        return r.missing(K, "maze variants", "Figs. 4–5", "no variants report");
    };
    for (name, paper, lo, hi) in [
        ("4 Wall Colors", "≈27", 27.0, 27.0),
        ("2 Asymmetric Wall Colors", "≈27", 27.0, 27.0),
        ("East Poster", "≈30", 30.0, 30.0),
        ("North Poster", "≈65–75", 65.0, 75.0),
        ("West Poster", "≈65–75", 65.0, 75.0),
        ("2 Symmetric Wall Colors", "≈55–65", 55.0, 65.0),
        ("1 Wall Color", "≈75–80", 75.0, 80.0),
    ] {
        r.level(
            K,
            &format!("{name}: final episode length at 3e6 steps"),
            paper,
            &finals(s, name),
            (lo, hi, STEPS),
            1,
            "final_lengths",
        );
    }
    for (name, class, paper, v) in [
        ("2 Symmetric Wall Colors", "direct", "≈50 %", 0.5),
        ("2 Symmetric Wall Colors", "corner_test", "≈50 %", 0.5),
        ("1 Wall Color", "direct", "≈25 %", 0.25),
        ("1 Wall Color", "corner_test", "≈25 %", 0.25),
        ("1 Wall Color", "circling", "≈50 %", 0.5),
    ] {
        r.level(
            K,
            &format!("{name}: late share of {class}"),
            paper,
            &strategy_share(s, name, class, Phase::Late),
            (v, v, SHARE),
            2,
            "strategy_agents",
        );
    }
    let east = strategy_share(s, "East Poster", "corner_test", Phase::Early);
    let mut colours = strategy_share(s, "4 Wall Colors", "corner_test", Phase::Early);
    colours.extend(strategy_share(
        s,
        "2 Asymmetric Wall Colors",
        "corner_test",
        Phase::Early,
    ));
    if east.is_empty() || colours.is_empty() {
        r.missing(
            K,
            "East Poster corner-tests more than 4/2-colour mazes early",
            "more",
            "strategy_agents",
        );
    } else {
        let (a, b) = (Summary::of(&east), Summary::of(&colours));
        // Larger share = "worse" in `difference`'s convention, so the paper's "more" is Worse.
        let test = summary_test(a, b);
        let (v, note) = difference(Paper::Worse, test);
        r.push(
            K,
            "East Poster corner-tests more than 4 Colors and 2 Asym. before convergence (early checkpoints)",
            "more",
            format!("{:.3} vs {:.3}", a.mean, b.mean),
            format!("{} vs {}", a.n, b.n),
            format!("Student t, {}", sig_text(test)),
            v,
            note.replace("worse", "larger").replace("better", "smaller").replace(" than control", " than the colour mazes'"),
        );
    }
    r.level(
        K,
        "4 Wall Colors: corner testing almost never develops (all checkpoints)",
        "≈0",
        &strategy_share(s, "4 Wall Colors", "corner_test", Phase::All),
        (0.0, 0.0, SHARE),
        3,
        "strategy_agents",
    );
}

fn batches(r: &mut Rows, s: Option<&Study>) {
    const K: &str = "K.2";
    let Some(s) = s else {
        return r.missing(K, "batch sizes", "Fig. 6", "no batch-size report");
    };
    for (batch, paper, lo, hi) in [
        (800, "≈110–150", 110.0, 150.0),
        (1600, "≈65", 65.0, 65.0),
        (3200, "≈43–47", 43.0, 47.0),
        (6400, "≈43–47", 43.0, 47.0),
        (12800, "≈43–47", 43.0, 47.0),
    ] {
        r.level(
            K,
            &format!("batch {batch}: final episode length at 3e6 steps"),
            paper,
            &finals(s, &format!("batch_size={batch}")),
            (lo, hi, STEPS),
            1,
            "final_lengths",
        );
    }
}

fn aux_losses(r: &mut Rows, s: Option<&Study>) {
    const K: &str = "K.3";
    let Some(t) = s.and_then(|s| s.table("aux_losses")) else {
        return r.missing(K, "auxiliary losses", "Fig. 7", "aux_losses");
    };
    let (g, n, start, end) = (
        strs(t, "group"),
        u64s(t, "agents"),
        f64s(t, "start"),
        f64s(t, "end"),
    );
    for (name, a, b) in [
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
    ] {
        let claim = format!("{name}: auxiliary loss falls over training");
        let paper = format!("≈{a} → ≈{b}");
        let Some(k) = g.iter().position(|x| x == name) else {
            r.missing(K, &claim, &paper, "no such agents");
            continue;
        };
        let falls = end[k] < start[k];
        let near = (end[k] - b).abs() <= 0.1 * b;
        r.push(
            K,
            claim,
            paper,
            format!("{:.3} → {:.3}", start[k], end[k]),
            n[k].to_string(),
            "falls, and ends within 10 % of the paper (means over agents, no test)",
            if falls && near {
                Verdict::Holds
            } else {
                Verdict::DoesNotHold
            },
            match (falls, near) {
                (false, _) => "does not fall".to_string(),
                (true, false) => format!(
                    "falls, but ends {:+.0} % from the paper",
                    100.0 * (end[k] - b) / b
                ),
                _ => String::new(),
            },
        );
    }
}

/// §K.4's table: (paper name, early median, early claim, late median, late claim).
const FIG8: [(&str, &str, Paper, &str, Paper); 12] = [
    ("AD (E)", "115", Paper::Same, "44", Paper::Better),
    ("AD (N)", "125", Paper::Same, "60", Paper::Same),
    ("AD (N/E)", "118", Paper::Same, "60", Paper::Same),
    ("GD", "107", Paper::Same, "62", Paper::Same),
    ("TP", "110", Paper::Same, "73", Paper::Same),
    ("LR (E)", "130", Paper::Same, "48", Paper::Same),
    ("LR (N)", "168", Paper::Worse, "45", Paper::Better),
    ("LR (N/E)", "165", Paper::Worse, "45", Paper::Better),
    ("QP", "185", Paper::Worse, "47", Paper::Better),
    ("FW", "165", Paper::Worse, "47", Paper::Better),
    ("RD", "127", Paper::Same, "68", Paper::Same),
    ("RE", "85", Paper::Better, "65", Paper::Same),
];

fn claim_text(p: Paper) -> &'static str {
    match p {
        Paper::Same => "n.s.",
        Paper::Better => "better (p < 0.05)",
        Paper::Worse => "worse (p < 0.05)",
    }
}

fn performance(r: &mut Rows, s: Option<&Study>, s3200: Option<&Study>) {
    const K: &str = "K.4";
    let Some(s) = s else {
        return r.missing(K, "performance", "Fig. 8", "no batch-1600 aux report");
    };
    for phase in ["early", "late"] {
        let control = perf_row(s, "performance_tests", "Control", phase);
        for (name, em, ec, lm, lc) in FIG8 {
            let (median, claim) = if phase == "early" { (em, ec) } else { (lm, lc) };
            let text = format!(
                "{name} vs control, {phase} ({})",
                if phase == "early" { "2e5" } else { "2.9e6" }
            );
            let paper = format!("median ≈{median}, {}", claim_text(claim));
            let (Some((m, a)), Some((_, c))) =
                (perf_row(s, "performance_tests", name, phase), control)
            else {
                r.missing(K, &text, &paper, "performance_tests");
                continue;
            };
            let test = summary_test(a, c);
            let (v, note) = difference(claim, test);
            r.push(
                K,
                text,
                paper,
                format!("median {m:.0}, mean {:.1} vs control {:.1}", a.mean, c.mean),
                format!("{} vs {}", a.n, c.n),
                format!("Student t, {}", sig_text(test)),
                v,
                note,
            );
        }
    }
    // The batch-3200 version of Fig. 8: categorical tasks slower early, no late differences.
    let Some(s) = s3200 else {
        return r.missing(
            K,
            "batch 3200: categorical tasks slower early",
            "** to ***",
            "no batch-3200 aux report",
        );
    };
    for (phase, paper, claim) in [
        ("early", "worse (** to ***)", Paper::Worse),
        ("late", "n.s. (all ≈44–48)", Paper::Same),
    ] {
        let control = perf_row(s, "performance_tests", "Control", phase);
        for name in ["LR (E)", "LR (N)", "LR (N/E)", "QP", "FW"] {
            let text = format!("batch 3200: {name} vs control, {phase}");
            let (Some((m, a)), Some((_, c))) =
                (perf_row(s, "performance_tests", name, phase), control)
            else {
                r.missing(K, &text, paper, "performance_tests at batch 3200");
                continue;
            };
            let test = summary_test(a, c);
            let (v, note) = difference(claim, test);
            r.push(
                K,
                text,
                paper,
                format!("median {m:.0}, mean {:.1} vs control {:.1}", a.mean, c.mean),
                format!("{} vs {}", a.n, c.n),
                format!("Student t, {}", sig_text(test)),
                v,
                note,
            );
        }
    }
}

fn strategies(r: &mut Rows, s: Option<&Study>, w64: Option<&Study>) {
    const K: &str = "K.5";
    if let Some(s) = s {
        r.level(
            K,
            "control relies on circling late in training",
            "≈35–50 %",
            &strategy_share(s, "Control", "circling", Phase::Late),
            (0.35, 0.50, SHARE),
            2,
            "strategy_agents",
        );
        r.level(
            K,
            "Explore Bonus almost eliminates stuck, even early",
            "≈0",
            &strategy_share(s, "RE", "stuck", Phase::Early),
            (0.0, 0.0, SHARE),
            3,
            "strategy_agents",
        );
        for name in ["LR (N)", "LR (N/E)", "QP", "FW"] {
            r.level(
                K,
                &format!("{name} (categorical) almost eliminates circling, also early"),
                "≈0",
                &strategy_share(s, name, "circling", Phase::All),
                (0.0, 0.0, SHARE),
                3,
                "strategy_agents",
            );
        }
    } else {
        r.missing(
            K,
            "strategy usage",
            "Figs. 9–10",
            "no batch-1600 aux report",
        );
    }
    let Some(w) = w64 else {
        return r.missing(
            K,
            "width-64 agents end ≈70 % direct",
            "≈70 %",
            "no width-64 report",
        );
    };
    r.level(
        K,
        "width-64 agents end ≈70 % direct",
        "≈70 %",
        &strategy_share(w, "width=64", "direct", Phase::Late),
        (0.70, 0.70, SHARE),
        2,
        "strategy_agents",
    );
    let mut little = strategy_share(w, "width=64", "circling", Phase::Late);
    let stuck = strategy_share(w, "width=64", "stuck", Phase::Late);
    for (a, b) in little.iter_mut().zip(&stuck) {
        *a += b;
    }
    r.level(
        K,
        "width-64 agents: little circling or stuck late",
        "≈0",
        &little,
        (0.0, 0.0, 2.0 * SHARE),
        2,
        "strategy_agents",
    );
}

fn cosines(r: &mut Rows, s: Option<&Study>) {
    const K: &str = "K.6";
    let Some(t) = s.and_then(|s| s.table("cosine_summary")) else {
        return r.missing(K, "gradient cosines", "Figs. 11–12", "cosine_summary");
    };
    let (name, steps, n, m, lo, hi) = (
        strs(t, "name"),
        t.opt_i64s("env_steps").map(|v| v.as_slice()).unwrap_or(&[]),
        u64s(t, "n"),
        f64s(t, "mean"),
        f64s(t, "ci_low"),
        f64s(t, "ci_high"),
    );
    // TP is measured with the original's zero targets by default: "TP (zero)" (docs/gradients.md).
    let pooled = |task: &str| {
        (0..name.len()).find(|&k| {
            (name[k] == task || name[k] == format!("{task} (zero)")) && steps.get(k) == Some(&None)
        })
    };
    let mut negatives = Vec::new();
    let mut measured = 0;
    for (task, paper) in [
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
    ] {
        let claim = format!("{task}: RL/auxiliary gradient cosine, pooled over checkpoints");
        let Some(k) = pooled(task) else {
            r.missing(K, &claim, &format!("≈{paper}"), "cosine_summary");
            continue;
        };
        measured += 1;
        if m[k] < 0.0 {
            negatives.push(task);
        }
        let holds = hi[k] >= paper - COSINE && lo[k] <= paper + COSINE;
        r.push(
            K,
            claim,
            format!("≈{paper}"),
            format!("{:.3} (95 % CI {:.3} – {:.3})", m[k], lo[k], hi[k]),
            format!("{} batches", n[k]),
            format!("95 % CI vs paper ± {COSINE}"),
            if holds {
                Verdict::Holds
            } else {
                Verdict::DoesNotHold
            },
            "",
        );
    }
    if measured > 1 {
        r.push(
            K,
            "TP's cosine is the only negative one",
            "TP only",
            if negatives.is_empty() {
                "none negative".into()
            } else {
                negatives.join(", ")
            },
            format!("{measured} tasks"),
            "sign of the pooled means",
            if negatives == ["TP"] {
                Verdict::Holds
            } else {
                Verdict::DoesNotHold
            },
            "",
        );
    }
    let Some(t) = s.and_then(|s| s.table("reward_crossing")) else {
        return r.missing(
            K,
            "reward cosine crosses 0 at ≈7–10 goal rewards",
            "≈7–10",
            "reward_crossing",
        );
    };
    let (name, agents, cross, last) = (
        strs(t, "name"),
        u64s(t, "agents"),
        t.opt_f64s("zero_crossing")
            .map(|v| v.as_slice())
            .unwrap_or(&[]),
        f64s(t, "final_running_mean"),
    );
    for (task, end) in [("RD", -0.7), ("RE", -0.9)] {
        let Some(k) = name.iter().position(|x| x == task) else {
            r.missing(
                K,
                &format!("{task}: reward cosine crosses 0 at ≈7–10 goal rewards"),
                "≈7–10",
                "reward_crossing",
            );
            continue;
        };
        let c = cross.get(k).copied().flatten();
        r.push(
            K,
            format!("{task}: running mean of the reward cosine crosses 0 at ≈7–10 goal rewards per batch"),
            "≈7–10",
            c.map_or("never".into(), |c| format!("{c:.1}")),
            format!("{} agents", agents[k]),
            "crossing within 7–10 ± 1 (no test)",
            match c {
                Some(c) if (6.0..=11.0).contains(&c) => Verdict::Holds,
                _ => Verdict::DoesNotHold,
            },
            "",
        );
        r.push(
            K,
            format!("{task}: running mean at the most goal rewards"),
            format!("≈{end}"),
            format!("{:.2}", last[k]),
            format!("{} agents", agents[k]),
            "within ± 0.1 (no test)",
            if (last[k] - end).abs() <= 0.1 {
                Verdict::Holds
            } else {
                Verdict::DoesNotHold
            },
            "",
        );
    }
}

/// (group, env_steps, spatial, direction) at the checkpoint nearest `at` of each group.
fn scores_at(t: &Table, group: &str, at: u64, first: bool) -> Option<(u64, Summary, Summary)> {
    let (g, n, st, sm, ss, dm, ds) = (
        strs(t, "group"),
        u64s(t, "agents"),
        u64s(t, "env_steps"),
        f64s(t, "spatial_mean"),
        f64s(t, "spatial_sd"),
        f64s(t, "direction_mean"),
        f64s(t, "direction_sd"),
    );
    let rows = (0..g.len()).filter(|&k| g[k] == group);
    let k = if first {
        rows.min_by_key(|&k| st[k])?
    } else {
        rows.min_by_key(|&k| st[k].abs_diff(at))?
    };
    let n = n[k] as usize;
    Some((
        st[k],
        Summary {
            mean: sm[k],
            sd: ss[k],
            n,
        },
        Summary {
            mean: dm[k],
            sd: ds[k],
            n,
        },
    ))
}

fn representations(r: &mut Rows, s: Option<&Study>) {
    const K: &str = "K.7";
    let Some(t) = s.and_then(|s| s.table("representation_scores")) else {
        return r.missing(
            K,
            "representation scores",
            "Figs. 13–14",
            "representation_scores",
        );
    };
    const LATE: u64 = 2_400_000;
    let table: [(&str, f64, f64); 13] = [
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
    let mut late: BTreeMap<&str, (Summary, Summary)> = BTreeMap::new();
    for (name, ps, pd) in table {
        let Some((steps, sp, di)) = scores_at(t, name, LATE, false) else {
            r.missing(
                K,
                &format!("{name}: spatial and direction scores at ≈2.4e6"),
                &format!("{ps}, {pd}"),
                "representation_scores",
            );
            continue;
        };
        late.insert(name, (sp, di));
        for (what, ours, paper) in [("spatial", sp, ps), ("direction", di, pd)] {
            let v = level(ours, paper, paper, SCORE);
            r.push(
                K,
                format!("{name}: {what} score at {steps} steps"),
                format!("≈{paper}"),
                ours.text(3),
                ours.n.to_string(),
                format!("95 % CI vs paper ± {SCORE}"),
                v,
                "",
            );
        }
    }
    if let Some((steps, sp, di)) = scores_at(t, "Control", 0, true) {
        for (what, ours, paper) in [("spatial", sp, 0.39), ("direction", di, 0.25)] {
            r.push(
                K,
                format!("Control: {what} score at the first checkpoint ({steps} steps)"),
                format!("≈{paper}"),
                ours.text(3),
                ours.n.to_string(),
                format!("95 % CI vs paper ± {SCORE}"),
                level(ours, paper, paper, SCORE),
                "",
            );
        }
    }
    let category = |names: &[&str], direction: bool| -> Option<f64> {
        let v: Vec<f64> = names
            .iter()
            .filter_map(|n| late.get(n))
            .map(|(s, d)| if direction { d.mean } else { s.mean })
            .collect();
        (!v.is_empty()).then(|| mean(&v))
    };
    let numerical = ["AD (E)", "AD (N)", "AD (N/E)", "GD", "TP"];
    let categorical = ["LR (E)", "LR (N)", "LR (N/E)", "QP", "FW"];
    if let (Some(c), Some(nu), Some(ca)) = (
        category(&["Control"], false),
        category(&numerical, false),
        category(&categorical, false),
    ) {
        r.push(
            K,
            "spatial score: categorical > numerical > control (means of the tasks' agent means, ≈2.4e6)",
            "categorical > numerical > control",
            format!("categorical {ca:.3}, numerical {nu:.3}, control {c:.3}"),
            format!("{} conditions", late.len()),
            "order of the means (no test)",
            if ca > nu && nu > c { Verdict::Holds } else { Verdict::DoesNotHold },
            "",
        );
    }
    if let Some((_, cd)) = late.get("Control") {
        let mut above = Vec::new();
        let mut below = Vec::new();
        for name in numerical.iter().chain(&categorical) {
            if let Some((_, d)) = late.get(name) {
                if d.mean > cd.mean {
                    above.push(*name)
                } else {
                    below.push(*name)
                }
            }
        }
        if !above.is_empty() || !below.is_empty() {
            r.push(
                K,
                "direction score: every non-reward task above control (≈2.4e6)",
                "all above",
                if below.is_empty() {
                    format!("all {} above", above.len())
                } else {
                    format!("not above: {}", below.join(", "))
                },
                format!("{} tasks", above.len() + below.len()),
                "means (no test)",
                if below.is_empty() {
                    Verdict::Holds
                } else {
                    Verdict::DoesNotHold
                },
                "",
            );
        }
    }
    let Some(t) = s.and_then(|s| s.table("representation_vs_direct")) else {
        return;
    };
    let (score, agents, slope, r2) = (
        strs(t, "score"),
        u64s(t, "agents"),
        f64s(t, "slope"),
        f64s(t, "r2"),
    );
    for (what, paper) in [("spatial", 0.14f64), ("direction", 0.35)] {
        let Some(k) = score.iter().position(|x| x == what) else {
            continue;
        };
        let n = agents[k] as usize;
        let rr = r2[k].sqrt() * slope[k].signum();
        // Fisher's z interval for r (normal approximation, n − 3 degrees of freedom).
        let verdict = if n < 4 {
            Verdict::NotTestable
        } else {
            let z = rr.clamp(-0.999_999, 0.999_999).atanh();
            let half = 1.959_963_984_540_054 / ((n - 3) as f64).sqrt();
            let (lo, hi) = ((z - half).tanh(), (z + half).tanh());
            let p = paper.sqrt();
            if (lo..=hi).contains(&p) {
                Verdict::Holds
            } else {
                Verdict::DoesNotHold
            }
        };
        r.push(
            K,
            format!("late direct-strategy use vs {what} score: R²"),
            format!("{paper}"),
            format!("{:.2} (r = {rr:.2})", r2[k]),
            n.to_string(),
            "paper's r in our Fisher-z 95 % CI of r",
            verdict,
            if n < 4 { "fewer than 4 agents" } else { "" },
        );
    }
}

fn fwqp(r: &mut Rows, s: Option<&Study>) {
    const K: &str = "K.8";
    let Some(s) = s else {
        return r.missing(K, "FW+QP", "Fig. 15", "no batch-1600 aux report");
    };
    // Fig. 15's own table tests FW, QP and FW+QP against control; their summaries give FW+QP vs each.
    let row = |g: &str, phase: &str| perf_row(s, "fwqp_tests", g, phase).map(|x| x.1);
    for other in ["FW", "QP"] {
        let text = format!("FW+QP slower than {other} early");
        match (row("FW+QP", "early"), row(other, "early")) {
            (Some(a), Some(b)) => r.push(
                K,
                text,
                "slower than either",
                format!("{:.1} vs {:.1}", a.mean, b.mean),
                format!("{} vs {}", a.n, b.n),
                "means (no test in the paper)",
                if a.mean > b.mean {
                    Verdict::Holds
                } else {
                    Verdict::DoesNotHold
                },
                "",
            ),
            _ => r.missing(K, &text, "slower", "fwqp_tests"),
        }
    }
    for (other, p) in [("FW", 0.21), ("QP", 0.12)] {
        let text = format!("FW+QP better than {other} late, not significant");
        match (row("FW+QP", "late"), row(other, "late")) {
            (Some(a), Some(b)) => {
                let test = summary_test(a, b);
                let (mut v, note) = difference(Paper::Same, test);
                if a.mean >= b.mean && v == Verdict::Holds {
                    v = Verdict::DoesNotHold;
                }
                r.push(
                    K,
                    text,
                    format!("better, p = {p}"),
                    format!("{:.1} vs {:.1}", a.mean, b.mean),
                    format!("{} vs {}", a.n, b.n),
                    format!("Student t, {}", sig_text(test)),
                    v,
                    if a.mean >= b.mean {
                        "not better".to_string()
                    } else {
                        note.replace("than control", &format!("than {other}"))
                    },
                );
            }
            _ => r.missing(K, &text, "better, n.s.", "fwqp_tests"),
        }
    }
    if let Some(t) = s.table("representation_scores") {
        for (what, paper, idx) in [("spatial", 0.56, 0), ("direction", 0.54, 1)] {
            match scores_at(t, "FW+QP", 2_400_000, false) {
                Some((steps, sp, di)) => {
                    let ours = if idx == 0 { sp } else { di };
                    r.push(
                        K,
                        format!("FW+QP: {what} score at {steps} steps"),
                        format!("≈{paper}"),
                        ours.text(3),
                        ours.n.to_string(),
                        format!("95 % CI vs paper ± {SCORE}"),
                        level(ours, paper, paper, SCORE),
                        "",
                    );
                }
                None => r.missing(
                    K,
                    &format!("FW+QP: {what} score"),
                    &format!("≈{paper}"),
                    "representation_scores",
                ),
            }
        }
    }
}

fn biology(r: &mut Rows, s: Option<&Study>) {
    const K: &str = "K.9";
    let Some(t) = s.and_then(|s| s.table("biology_fractions")) else {
        return r.missing(
            K,
            "agents' spatial share rises early → late",
            "rises",
            "biology_fractions",
        );
    };
    let (src, phase, frac, n) = (
        strs(t, "source"),
        strs(t, "phase"),
        f64s(t, "spatial_fraction"),
        t.opt_i64s("n").map(|v| v.as_slice()).unwrap_or(&[]),
    );
    // compare-to-biology names its agent rows `agents/<aux>`.
    let agent = |p: &str| (0..src.len()).find(|&k| src[k].starts_with("agents") && phase[k] == p);
    match (agent("early"), agent("late")) {
        (Some(e), Some(l)) => r.push(
            K,
            "Faced Wall agents' spatial-strategy share rises from early to late learning",
            "rises (as in mice and humans)",
            format!("{:.2} → {:.2}", frac[e], frac[l]),
            n.get(l)
                .copied()
                .flatten()
                .map_or("–".into(), |n| format!("{n} episodes")),
            "early vs late share (no test)",
            if frac[l] > frac[e] {
                Verdict::Holds
            } else {
                Verdict::DoesNotHold
            },
            "",
        ),
        _ => r.missing(
            K,
            "agents' spatial share rises early → late",
            "rises",
            "biology_fractions",
        ),
    }
}

/// The counts of each verdict.
pub fn tally(rows: &[Finding]) -> (usize, usize, usize) {
    let c = |v: Verdict| rows.iter().filter(|r| r.verdict == v).count();
    (
        c(Verdict::Holds),
        c(Verdict::DoesNotHold),
        c(Verdict::NotTestable),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::table::Column;

    fn row(section: &'static str, claim: &str, n: &str) -> Finding {
        Finding {
            section,
            claim: claim.into(),
            paper: String::new(),
            ours: String::new(),
            n: n.into(),
            test: String::new(),
            verdict: Verdict::DoesNotHold,
            note: String::new(),
        }
    }

    #[test]
    fn each_kind_of_failed_claim_gets_its_measured_likely_reason() {
        let why = |section, claim, n| likely_reason(&row(section, claim, n)).unwrap_or_default();
        assert!(
            why("K.3", "TP: auxiliary loss falls over training", "3").contains("tp_loss_bounds")
        );
        assert!(why("K.3", "FW: auxiliary loss falls over training", "3")
            .contains("falls as the paper"));
        assert!(why("K.1", "1 Wall Color: late share of corner_test", "3").contains("corner tests"));
        assert!(why("K.1", "1 Wall Color: late share of circling", "3").contains("3 agents"));
        assert!(
            why("K.2", "batch 800: final episode length at 3e6 steps", "3").contains("3 seeds")
        );
        assert!(why(
            "K.6",
            "LR (N): RL/auxiliary gradient cosine, pooled over checkpoints",
            "480 batches"
        )
        .contains("too narrow"));
        assert!(why(
            "K.7",
            "Control: direction score at the first checkpoint (1600 steps)",
            "3"
        )
        .contains("dip"));
        assert!(why("K.7", "FW: spatial score at 2401600 steps", "3").contains("3 agents"));
        assert!(why("K.4", "AD (N/E) vs control, late (2.9e6)", "3 vs 3").contains("3 agents"));
        assert_eq!(likely_reason(&row("K.9", "anything", "3")), None);
    }

    #[test]
    fn levels_compare_the_interval_with_the_widened_paper_value() {
        // n = 3, mean 30, sd 2: half-width t(0.975, 2) · 2/√3 = 4.303 · 1.1547 = 4.968.
        let s = Summary::of(&[28.0, 30.0, 32.0]);
        let (lo, hi) = s.ci();
        assert!((hi - lo - 2.0 * 4.302_652_729_911_275 * 2.0 / 3f64.sqrt()).abs() < 1e-9);
        assert_eq!(level(s, 27.0, 27.0, 0.0), Verdict::Holds); // 27 is inside [25.03, 34.97]
        assert_eq!(level(s, 39.0, 39.0, 5.0), Verdict::Holds); // [34, 44] meets it
        assert_eq!(level(s, 40.0, 40.0, 5.0), Verdict::DoesNotHold); // [35, 45] misses 34.97
        assert_eq!(
            level(Summary::of(&[30.0]), 30.0, 30.0, 5.0),
            Verdict::NotTestable
        );
    }

    #[test]
    fn differences_need_significance_in_the_papers_direction() {
        assert_eq!(
            difference(Paper::Worse, Some((3.0, 0.01))).0,
            Verdict::Holds
        );
        assert_eq!(
            difference(Paper::Worse, Some((-3.0, 0.01))).0,
            Verdict::DoesNotHold
        );
        assert_eq!(
            difference(Paper::Worse, Some((1.0, 0.3))).0,
            Verdict::NotTestable
        );
        assert_eq!(difference(Paper::Same, Some((1.0, 0.3))).0, Verdict::Holds);
        assert_eq!(
            difference(Paper::Same, Some((-4.0, 0.001))).0,
            Verdict::DoesNotHold
        );
        assert_eq!(difference(Paper::Better, None).0, Verdict::NotTestable);
    }

    fn study(tables: Vec<Table>) -> Study {
        Study {
            tables: tables.into_iter().map(|t| (t.name.clone(), t)).collect(),
        }
    }

    #[test]
    fn strategy_shares_are_per_agent_means_over_the_phase_checkpoints() {
        // One agent, 5 checkpoints; direct share 0, .1, .2, .3, .4: early = .1, .2; late = .2–.4.
        let steps = [0u64, 10, 20, 30, 40];
        let t = Table::new("strategy_agents")
            .with("group", Column::Str(vec!["FW".into(); 5]))
            .with("agent", Column::Str(vec!["a".into(); 5]))
            .with("env_steps", Column::U64(steps.to_vec()))
            .with("class", Column::Str(vec!["direct".into(); 5]))
            .with("fraction", Column::F64(vec![0.0, 0.1, 0.2, 0.3, 0.4]));
        let s = study(vec![t]);
        let early = strategy_share(&s, "FW", "direct", Phase::Early);
        let late = strategy_share(&s, "FW", "direct", Phase::Late);
        assert!((early[0] - 0.15).abs() < 1e-12 && (late[0] - 0.3).abs() < 1e-12);
        assert!(strategy_share(&s, "QP", "direct", Phase::Late).is_empty());
    }

    #[test]
    fn a_missing_study_makes_every_claim_of_it_untestable_and_none_hold() {
        let rows = findings(&Evidence::default());
        assert!(!rows.is_empty());
        assert_eq!(tally(&rows), (0, 0, rows.len()));
    }

    #[test]
    fn fig8_rows_are_judged_by_the_t_test_from_the_table_summaries() {
        let rows = |g: &[&str], mean: &[f64]| {
            Table::new("performance_tests")
                .with(
                    "group",
                    Column::Str(g.iter().map(|x| x.to_string()).collect()),
                )
                .with("category", Column::Str(vec!["".into(); g.len()]))
                .with("phase", Column::Str(vec!["late".into(); g.len()]))
                .with("env_steps", Column::U64(vec![2_900_000; g.len()]))
                .with("agents", Column::U64(vec![3; g.len()]))
                .with("median", Column::F64(mean.to_vec()))
                .with("mean", Column::F64(mean.to_vec()))
                .with("sd", Column::F64(vec![3.0; g.len()]))
        };
        let judged = |fw: f64| {
            let s = study(vec![rows(&["Control", "FW", "GD"], &[75.0, fw, 74.0])]);
            let r = findings(&Evidence {
                aux1600: Some(s),
                ..Evidence::default()
            });
            let v = |claim: &str| r.iter().find(|x| x.claim == claim).unwrap().verdict;
            (
                v("FW vs control, late (2.9e6)"),
                v("GD vs control, late (2.9e6)"),
            )
        };
        // FW 47 vs 75 ± 3 (n = 3 each): t ≈ −11.4, p < 0.001, better as the paper; GD n.s. as the paper.
        assert_eq!(judged(47.0), (Verdict::Holds, Verdict::Holds));
        // FW 74: n.s. where the paper found FW better.
        assert_eq!(judged(74.0).0, Verdict::NotTestable);
        // FW 95: significantly worse where the paper found it better.
        assert_eq!(judged(95.0).0, Verdict::DoesNotHold);
    }

    #[test]
    fn the_biology_row_reads_the_agents_rows_of_compare_to_biology() {
        let t = Table::new("biology_fractions")
            .with(
                "source",
                Column::Str(vec!["agents/faced_wall".into(), "agents/faced_wall".into()]),
            )
            .with("species", Column::Str(vec!["agent".into(), "agent".into()]))
            .with("phase", Column::Str(vec!["early".into(), "late".into()]))
            .with(
                "env_steps",
                Column::OptI64(vec![Some(81_600), Some(1_601_600)]),
            )
            .with("spatial_fraction", Column::F64(vec![0.12, 0.97]))
            .with("n", Column::OptI64(vec![Some(300), Some(300)]));
        let r = findings(&Evidence {
            aux1600: Some(study(vec![t])),
            ..Evidence::default()
        });
        let row = r.iter().find(|x| x.section == "K.9").unwrap();
        assert_eq!(
            (row.verdict, row.ours.as_str()),
            (Verdict::Holds, "0.12 → 0.97")
        );
    }

    #[test]
    fn batch_levels_read_final_lengths_per_group() {
        let t = Table::new("final_lengths")
            .with(
                "instance",
                Column::Str(vec!["a".into(), "b".into(), "c".into()]),
            )
            .with("group", Column::Str(vec!["batch_size=1600".into(); 3]))
            .with(
                "final_mean_length_100k",
                Column::F64(vec![64.0, 66.0, 65.0]),
            )
            .with("env_steps", Column::U64(vec![3_000_000; 3]));
        let rows = findings(&Evidence {
            batches: Some(study(vec![t])),
            ..Evidence::default()
        });
        let b1600 = rows
            .iter()
            .find(|r| r.claim.starts_with("batch 1600"))
            .unwrap();
        assert_eq!(b1600.verdict, Verdict::Holds);
        assert_eq!(b1600.n, "3");
        let b800 = rows
            .iter()
            .find(|r| r.claim.starts_with("batch 800"))
            .unwrap();
        assert_eq!(b800.verdict, Verdict::NotTestable);
    }
}
