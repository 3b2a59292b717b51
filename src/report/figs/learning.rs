//! Fig. 4 / Fig. 6: learning curves (§F.1 smoothing, mean ± 1 SD over agents), one series per value
//! of the report's `group_by` (Fig. 4 groups by `variant`, Fig. 6 by `batch_size`), and the final
//! performance per series.

use crate::schemas::kind;
use crate::schemas::report::{CurveAgents, FinalLengths};
use crate::schemas::train::Episodes;
use crate::analysis::curves::{
    by_condition, final_mean_length, final_performance, last_step, smooth_by_condition,
    EpisodeSeries, SmoothedCurves, PAPER_ALPHA, PAPER_SPACING,
};
use crate::pipeline::stage::TableDecl;
use crate::report::curves::{render, Series, SIZE};
use crate::report::figure::{escape, html_table, png_and_svg, Drawing, Figure, Sources, Style};
use crate::report::tasks::{condition, series_label};
use crate::report::FigureError;
use std::path::Path;

/// Final performance = mean episode length over an agent's last this many env steps.
const FINAL_WINDOW: u64 = 100_000;
/// `curve_agents` keeps each agent's smoothed curve every this many env steps.
const CURVE_EVERY: f64 = 100_000.0;

crate::table_schema! {
    /// Per series, its agents' final performance: mean ± sample SD over `agents`.
    pub struct FinalPerformance = "final_performance" {
        group: String,
        agents: u64,
        mean: f64,
        sd: f64,
    }
}

/// This module's figures (see [`super::FIGURES`]).
pub const FIGURES: &[&Figure] = &[&FIG04];

pub const FIG04: Figure = Figure {
    id: "fig04",
    title: "Figs. 4 and 6: learning curves",
    // 4: `curve_agents`, each agent's smoothed curve every 1e5 steps and at its end.
    version: 4,
    reads: &[kind::TRAIN],
    size: SIZE,
    summary: fig04_tables,
    drawing: fig04,
};

fn fig04_tables() -> Vec<TableDecl> {
    vec![
        FinalLengths::decl(),
        FinalPerformance::decl(),
        CurveAgents::decl(),
    ]
}

fn fig04(fig: &Figure, src: &Sources, style: &Style, out: &Path) -> Result<Drawing, FigureError> {
    let episodes = src.tables::<Episodes>()?;
    if episodes.is_empty() {
        return Ok(Drawing::Skipped("the report has no train inputs".into()));
    }
    let mut lengths = FinalLengths::default();
    for e in &episodes {
        let (steps, l) = (&e.rows.env_step, &e.rows.length);
        lengths.instance.push(e.input.id.clone());
        lengths.group.push(src.group(e));
        lengths
            .final_mean_length_100k
            .push(final_mean_length(steps, l, FINAL_WINDOW));
        lengths.env_steps.push(last_step(steps));
    }
    let mut smoothed = smooth_by_condition(
        lengths.group.iter().zip(&episodes).map(|(g, e)| {
            (
                g.clone(),
                EpisodeSeries::from_columns(&e.rows.env_step, &e.rows.length),
            )
        }),
        PAPER_ALPHA,
        PAPER_SPACING,
    );
    // The agents `smooth` keeps (those with episodes), by condition in the same order.
    let ids = by_condition(
        lengths
            .group
            .iter()
            .zip(&lengths.instance)
            .zip(&episodes)
            .filter(|(_, e)| !e.rows.env_step.is_empty())
            .map(|((g, id), _)| (g.clone(), id.clone())),
    );
    let mut curve_agents = CurveAgents::default();
    for (g, curves) in &smoothed {
        let of = ids.get(g).map(Vec::as_slice).unwrap_or_default();
        sample_curves(&mut curve_agents, g, of, curves);
    }
    // Paper order for task conditions (control first), else the values' order.
    if src.group_by == "aux" {
        smoothed.sort_by_key(|(g, _)| condition(g));
    }
    let labelled: Vec<(String, _)> = smoothed
        .iter()
        .map(|(g, curves)| (series_label(src.group_by, g), curves))
        .collect();
    let series: Vec<Series> = labelled
        .iter()
        .map(|(label, curves)| Series {
            label,
            curves,
            dashed: label == "Control",
        })
        .collect();
    let size = style.size(fig.size);
    png_and_svg(out, fig.id, |p| {
        render(
            &series,
            "Episode length over training (mean ± 1 SD over agents)",
            size,
            style.font(1.0),
            p,
        )
    })?;
    let order: Vec<&String> = smoothed.iter().map(|(g, _)| g).collect();
    let of: Vec<&String> = lengths.group.iter().collect();
    let mut performance = FinalPerformance::default();
    for ((label, _), f) in labelled
        .iter()
        .zip(final_performance(&order, &of, &lengths.final_mean_length_100k))
    {
        performance.group.push(label.clone());
        performance.agents.push(f.agents as u64);
        performance.mean.push(f.mean);
        performance.sd.push(f.sd);
    }
    let performance = performance.into_table();
    let caption = format!(
        "Training episode length (stochastic policy, all 100 envs; max 202) smoothed per agent \
         with an EWM of α = 0.001 and interpolated on a 200-step grid (§F.1); line = mean over \
         agents, band = ±1 SD, one series per value of <code>{}</code>; the first 20,000 \
         steps are not drawn. Paper (10 agents, batch 1600, at 3e6): ≈27 steps with 4 wall \
         colours, 2 asymmetric colours and East Poster (≈30), ≈65–75 North/West Poster, \
         ≈55–65 2 symmetric colours, ≈75–80 one colour (Fig. 4); batch 800/1600 ≈110–150 \
         and ≈65, 3200–12800 ≈43–47 (Fig. 6). Final performance below: mean episode length \
         over each agent's last {FINAL_WINDOW} steps, mean ± SD over agents.\n{}",
        escape(src.group_by),
        html_table(&performance, 1)
    );
    Ok(Drawing::Drawn {
        caption,
        tables: vec![lengths.into_table(), performance, curve_agents.into_table()],
    })
}

/// Appends each agent's smoothed curve at the first grid point at or past every [`CURVE_EVERY`]
/// env steps and at the grid's last point (`instances` in the curves' agent order).
fn sample_curves(t: &mut CurveAgents, group: &str, instances: &[String], c: &SmoothedCurves) {
    let Some(&end) = c.grid.last() else {
        return;
    };
    let mut points = Vec::new();
    let mut next = CURVE_EVERY;
    for (k, &x) in c.grid.iter().enumerate() {
        if x >= next {
            points.push(k);
            next = (x / CURVE_EVERY).floor() * CURVE_EVERY + CURVE_EVERY;
        }
    }
    let last = c.grid.len() - 1;
    if points.last() != Some(&last) {
        points.push(last);
    }
    for (id, curve) in instances.iter().zip(&c.per_agent) {
        for &k in &points {
            t.instance.push(id.clone());
            t.group.push(group.to_string());
            t.env_steps.push(c.grid[k] as u64);
            t.length.push(curve[k]);
            t.last.push(c.grid[k] == end);
        }
    }
}
