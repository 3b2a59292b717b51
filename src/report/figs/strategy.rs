//! Fig. 3 (one example trajectory per strategy) and Figs. 5, 9, 10 (stacked strategy usage over the
//! analysed checkpoints, one panel per condition), from classify inputs.

use crate::analysis::strategy::Strategy;
use crate::analysis::trajectory::Episode;
use crate::pipeline::stage::TableDecl;
use crate::report::figure::{
    escape, html_table, no_tables, png_and_svg, Drawing, Figure, Sources, Style,
};
use crate::report::strategies::{examples_sheet, render_usage, Usage};
use crate::report::tasks::{condition, series_label};
use crate::report::FigureError;
use crate::stages::classify::Classify;
use crate::stages::Kind;
use crate::table::ColumnType::{Str, F64, U64};
use crate::table::{Column, Table, TableError};
use base64::Engine;
use std::collections::BTreeMap;
use std::path::Path;

fn err(id: &str, table: &str) -> impl Fn(TableError) -> FigureError {
    let input = format!("{id}: {table}");
    move |e| FigureError::Input {
        input: input.clone(),
        message: e.to_string(),
    }
}

/// Fig. 3: the most confidently classified episode of each strategy over all classify inputs.
/// This module's figures (see [`super::FIGURES`]).
pub const FIGURES: &[&Figure] = &[&FIG03, &FIG05];

pub const FIG03: Figure = Figure {
    id: "fig03",
    title: "Fig. 3: one example trajectory per strategy",
    version: 1,
    reads: &[Classify::KIND],
    size: (0, 0),
    summary: no_tables,
    drawing: fig03,
};

fn fig03(_: &Figure, src: &Sources, _: &Style, out: &Path) -> Result<Drawing, FigureError> {
    let mut best: BTreeMap<Strategy, (f64, Episode)> = BTreeMap::new();
    for input in src.of(Classify::KIND) {
        let ex = input.table("examples").map_err(FigureError::stage)?;
        let e = err(&input.id, "examples");
        let (class, conf) = (
            ex.strs("class").map_err(&e)?,
            ex.f64s("confidence").map_err(&e)?,
        );
        let (x, y, h) = (
            ex.f64s("x").map_err(&e)?,
            ex.f64s("y").map_err(&e)?,
            ex.f64s("heading").map_err(&e)?,
        );
        let ok = ex.bools("success").map_err(&e)?;
        let mut r = 0;
        while r < ex.num_rows() {
            let end = (r..ex.num_rows())
                .find(|&q| class[q] != class[r])
                .unwrap_or(ex.num_rows());
            if let Ok(s) = class[r].parse::<Strategy>() {
                if best.get(&s).is_none_or(|(c, _)| conf[r] > *c) {
                    let ep = Episode {
                        episode: 0,
                        x: x[r..end].to_vec(),
                        y: y[r..end].to_vec(),
                        heading: h[r..end].to_vec(),
                        action: vec![None; end - r],
                        success: ok[r],
                    };
                    best.insert(s, (conf[r], ep));
                }
            }
            r = end;
        }
    }
    if best.is_empty() {
        return Ok(Drawing::Skipped(
            "the report has no classify inputs (or they hold no examples)".into(),
        ));
    }
    let examples: Vec<(Strategy, Episode)> = best.into_iter().map(|(s, (_, ep))| (s, ep)).collect();
    let sheet = examples_sheet(&examples);
    let png = sheet.png();
    let io = |p: &Path, e: std::io::Error| FigureError::Draw {
        path: p.display().to_string(),
        message: e.to_string(),
    };
    let png_path = out.join("fig03.png");
    std::fs::write(&png_path, &png).map_err(|e| io(&png_path, e))?;
    // The §G.2 images are rasters by definition; the SVG embeds the same pixels.
    let svg = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\">\
         <image width=\"{w}\" height=\"{h}\" href=\"data:image/png;base64,{data}\"/></svg>\n",
        w = sheet.width,
        h = sheet.height,
        data = base64::engine::general_purpose::STANDARD.encode(&png)
    );
    let svg_path = out.join("fig03.svg");
    std::fs::write(&svg_path, svg).map_err(|e| io(&svg_path, e))?;
    Ok(Drawing::Drawn {
        caption: "The classifier's input images (§G.2, 224 × 224): one episode per strategy, \
                  the one the classifier is most confident about over all classified \
                  checkpoints. Green = start, cyan = platform reached, white → red = time \
                  spent at a position (stationary turning). As the paper's Fig. 3 (Direct, \
                  Uncertain Direct, Corner Test, Circling, Stuck)."
            .into(),
        tables: vec![],
    })
}

/// Figs. 5, 9, 10: stacked strategy fractions over checkpoints, one panel per condition.
/// 3: `strategy_agents`, each agent's fractions (for spreads over agents).
pub const FIG05: Figure = Figure {
    id: "fig05",
    title: "Figs. 5, 9, 10: strategy usage over training",
    version: 3,
    reads: &[Classify::KIND],
    size: (0, 0),
    summary: fig05_tables,
    drawing: fig05,
};

/// Per group: agents, and per update (env steps, counts per strategy) summed over agents.
type UsageByGroup = BTreeMap<String, GroupUsage>;
type GroupUsage = (usize, BTreeMap<u64, (u64, [u64; 5])>);

fn fig05_tables() -> Vec<TableDecl> {
    vec![
        TableDecl::new(
            "strategy_usage",
            &[
                ("group", Str),
                ("agents", U64),
                ("env_steps", U64),
                ("class", Str),
                ("episodes", U64),
                ("fraction", F64),
            ],
        ),
        TableDecl::new(
            "strategy_agents",
            &[
                ("group", Str),
                ("agent", Str),
                ("env_steps", U64),
                ("class", Str),
                ("fraction", F64),
            ],
        ),
    ]
}

fn fig05(fig: &Figure, src: &Sources, _: &Style, out: &Path) -> Result<Drawing, FigureError> {
    let mut groups: UsageByGroup = BTreeMap::new();
    let mut per_agent = (vec![], vec![], vec![], vec![], vec![]);
    for input in src.of(Classify::KIND) {
        let fr = input.table("fractions").map_err(FigureError::stage)?;
        let e = err(&input.id, "fractions");
        let group = src.group_of(input, Some(&fr));
        let label = series_label(src.group_by, &group);
        let entry = groups.entry(group).or_default();
        entry.0 += 1;
        let fraction = fr.f64s("fraction").map_err(&e)?;
        let (upd, steps) = (
            fr.u64s("update").map_err(&e)?,
            fr.u64s("env_steps").map_err(&e)?,
        );
        let (class, n) = (
            fr.strs("class").map_err(&e)?,
            fr.u64s("episodes").map_err(&e)?,
        );
        for r in 0..fr.num_rows() {
            let s: Strategy = class[r].parse().map_err(|m: String| FigureError::Input {
                input: format!("{}: fractions", input.id),
                message: m,
            })?;
            let cell = entry.1.entry(upd[r]).or_insert((steps[r], [0; 5]));
            cell.1[s.index()] += n[r];
            per_agent.0.push(label.clone());
            per_agent.1.push(input.id.clone());
            per_agent.2.push(steps[r]);
            per_agent.3.push(s.label().to_string());
            per_agent.4.push(fraction[r]);
        }
    }
    let agents_table = Table::new("strategy_agents")
        .with("group", Column::Str(per_agent.0))
        .with("agent", Column::Str(per_agent.1))
        .with("env_steps", Column::U64(per_agent.2))
        .with("class", Column::Str(per_agent.3))
        .with("fraction", Column::F64(per_agent.4));
    if groups.is_empty() {
        return Ok(Drawing::Skipped("the report has no classify inputs".into()));
    }
    let mut order: Vec<(String, GroupUsage)> = groups.into_iter().collect();
    if src.group_by == "aux" {
        order.sort_by_key(|(g, _)| condition(g));
    }
    let usage: Vec<Usage> = order
        .into_iter()
        .map(|(g, (agents, by))| Usage {
            label: series_label(src.group_by, &g),
            agents,
            checkpoints: by.into_values().collect(),
        })
        .collect();
    png_and_svg(out, fig.id, |p| {
        render_usage(&usage, "Strategy usage over training", p)
    })?;
    let table = usage_rows(&usage);
    let caption = format!(
        "Fraction of the 100 fixed-start evaluation episodes (§F.2, deterministic policy) per \
         strategy at each analysed checkpoint, summed over the agents of each series of \
         <code>{}</code>. Paper (§K.5, 10 agents): control relies on circling throughout \
         (≈35–50 % late); categorical tasks almost eliminate circling at the cost of more \
         stuck episodes early; the Explore Bonus almost eliminates stuck; width-64 agents end \
         ≈70 % direct (Fig. 10).\n<details><summary>fractions per checkpoint</summary>\n{}</details>",
        escape(src.group_by),
        html_table(&table, 3)
    );
    Ok(Drawing::Drawn {
        caption,
        tables: vec![table, agents_table],
    })
}

fn usage_rows(usage: &[Usage]) -> Table {
    let mut c = (vec![], vec![], vec![], vec![], vec![], vec![]);
    for u in usage {
        for (steps, counts) in &u.checkpoints {
            let total = counts.iter().sum::<u64>().max(1);
            for (k, s) in Strategy::ALL.iter().enumerate() {
                c.0.push(u.label.clone());
                c.1.push(u.agents as u64);
                c.2.push(*steps);
                c.3.push(s.label().to_string());
                c.4.push(counts[k]);
                c.5.push(counts[k] as f64 / total as f64);
            }
        }
    }
    Table::new("strategy_usage")
        .with("group", Column::Str(c.0))
        .with("agents", Column::U64(c.1))
        .with("env_steps", Column::U64(c.2))
        .with("class", Column::Str(c.3))
        .with("episodes", Column::U64(c.4))
        .with("fraction", Column::F64(c.5))
}
