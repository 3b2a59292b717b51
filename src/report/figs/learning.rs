//! Fig. 4 / Fig. 6: learning curves (§F.1 smoothing, mean ± 1 SD over agents), one series per value
//! of the report's `group_by` (Fig. 4 groups by `variant`, Fig. 6 by `batch_size`), and the final
//! performance per series.

use crate::analysis::curves::{smooth, EpisodeSeries, PAPER_ALPHA, PAPER_SPACING};
use crate::analysis::stats::sample_sd as sd;
use crate::pipeline::stage::TableDecl;
use crate::report::curves::{render, Series, SIZE};
use crate::report::figure::{escape, html_table, png_and_svg, Drawing, Figure, Sources, Style};
use crate::report::tasks::{condition, series_label};
use crate::report::FigureError;
use crate::stages::train::Train;
use crate::stages::Kind;
use crate::table::ColumnType::{Str, F64, U64};
use crate::table::{Column, Table};
use std::collections::BTreeMap;
use std::path::Path;

/// Final performance = mean episode length over an agent's last this many env steps.
const FINAL_WINDOW: u64 = 100_000;

/// This module's figures (see [`super::FIGURES`]).
pub const FIGURES: &[&Figure] = &[&FIG04];

pub const FIG04: Figure = Figure {
    id: "fig04",
    title: "Figs. 4 and 6: learning curves",
    version: 3,
    reads: &[Train::KIND],
    size: SIZE,
    summary: fig04_tables,
    drawing: fig04,
};

fn table_err(id: &str, e: crate::table::TableError) -> FigureError {
    FigureError::Input {
        input: format!("{id}: episodes"),
        message: e.to_string(),
    }
}

fn fig04_tables() -> Vec<TableDecl> {
    vec![
        TableDecl::new(
            "final_lengths",
            &[
                ("instance", Str),
                ("group", Str),
                ("final_mean_length_100k", F64),
                ("env_steps", U64),
            ],
        ),
        TableDecl::new(
            "final_performance",
            &[("group", Str), ("agents", U64), ("mean", F64), ("sd", F64)],
        ),
    ]
}

fn fig04(fig: &Figure, src: &Sources, style: &Style, out: &Path) -> Result<Drawing, FigureError> {
    let mut groups: BTreeMap<String, Vec<EpisodeSeries>> = BTreeMap::new();
    let (mut ids, mut labels, mut finals, mut steps) = (vec![], vec![], vec![], vec![]);
    for input in src.of(Train::KIND) {
        let group = src.group_of(input, None);
        let t = input.table("episodes").map_err(FigureError::stage)?;
        let s = t.u64s("env_step").map_err(|e| table_err(&input.id, e))?;
        let l = t.u32s("length").map_err(|e| table_err(&input.id, e))?;
        ids.push(input.id.clone());
        labels.push(group.clone());
        finals.push(
            crate::agent::run::final_mean_length(&t, FINAL_WINDOW)
                .map_err(|e| table_err(&input.id, e))?,
        );
        steps.push(s.iter().copied().max().unwrap_or(0));
        groups.entry(group).or_default().push(EpisodeSeries {
            steps: s.iter().map(|&x| x as f64).collect(),
            lengths: l.iter().map(|&x| f64::from(x)).collect(),
        });
    }
    if ids.is_empty() {
        return Ok(Drawing::Skipped("the report has no train inputs".into()));
    }
    // Paper order for task conditions (control first), else the values' order.
    let mut order: Vec<&String> = groups.keys().collect();
    if src.group_by == "aux" {
        order.sort_by_key(|g| condition(g));
    }
    let smoothed: Vec<(String, _)> = order
        .iter()
        .map(|g| {
            (
                series_label(src.group_by, g),
                smooth(&groups[*g], PAPER_ALPHA, PAPER_SPACING),
            )
        })
        .collect();
    let series: Vec<Series> = smoothed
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
    let (mut g, mut n, mut m, mut s) = (vec![], vec![], vec![], vec![]);
    for key in &order {
        let v: Vec<f64> = labels
            .iter()
            .zip(&finals)
            .filter(|(l, _)| l == key)
            .map(|(_, f)| *f)
            .collect();
        g.push(series_label(src.group_by, key));
        n.push(v.len() as u64);
        m.push(v.iter().sum::<f64>() / v.len() as f64);
        s.push(sd(&v));
    }
    let performance = Table::new("final_performance")
        .with("group", Column::Str(g))
        .with("agents", Column::U64(n))
        .with("mean", Column::F64(m))
        .with("sd", Column::F64(s));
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
    let lengths = Table::new("final_lengths")
        .with("instance", Column::Str(ids))
        .with("group", Column::Str(labels))
        .with("final_mean_length_100k", Column::F64(finals))
        .with("env_steps", Column::U64(steps));
    Ok(Drawing::Drawn {
        caption,
        tables: vec![lengths, performance],
    })
}
