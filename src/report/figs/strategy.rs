//! Fig. 3 (one example trajectory per strategy) and Figs. 5, 9, 10 (stacked strategy usage over the
//! analysed checkpoints, one panel per condition), from classify inputs.

use crate::schemas::kind;
use crate::schemas::report::{StrategyAgents};
use crate::analysis::strategy::{
    most_confident_examples, shares, usage_by_group, AgentCounts, ExampleRows, Strategy,
    UNSEEN_AGENT_RECALL,
};
use crate::pipeline::stage::TableDecl;
use crate::report::figure::{
    escape, html_table, no_tables, png_and_svg, Drawing, Figure, Sources, Style,
};
use crate::report::strategies::{examples_sheet, render_usage, Usage};
use crate::report::tasks::{condition, series_label};
use crate::report::FigureError;
use crate::schemas::classify::{Examples, Fractions};
use base64::Engine;
use std::path::Path;

/// This module's figures (see [`super::FIGURES`]).
pub const FIGURES: &[&Figure] = &[&FIG03, &FIG05];

/// Fig. 3: the most confidently classified episode of each strategy over all classify inputs.
/// 2: each image's caption gives its class's recall on unseen agents.
pub const FIG03: Figure = Figure {
    id: "fig03",
    title: "Fig. 3: one example trajectory per strategy",
    version: 2,
    reads: &[kind::CLASSIFY],
    size: (0, 0),
    summary: no_tables,
    drawing: fig03,
};

fn fig03(_: &Figure, src: &Sources, _: &Style, out: &Path) -> Result<Drawing, FigureError> {
    let loaded = src.tables::<Examples>()?;
    let inputs: Vec<ExampleRows> = loaded
        .iter()
        .map(|t| ExampleRows {
            class: &t.rows.class,
            confidence: &t.rows.confidence,
            x: &t.rows.x,
            y: &t.rows.y,
            heading: &t.rows.heading,
            success: &t.rows.success,
        })
        .collect();
    let examples = most_confident_examples(&inputs);
    if examples.is_empty() {
        return Ok(Drawing::Skipped(
            "the report has no classify inputs (or they hold no examples)".into(),
        ));
    }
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
                  Uncertain Direct, Corner Test, Circling, Stuck). {RECALL}"
            .replace("{RECALL}", &recall_note()),
        tables: vec![],
    })
}

/// Figs. 5, 9, 10: stacked strategy fractions over checkpoints, one panel per condition.
/// 3: `strategy_agents`, each agent's fractions (for spreads over agents). 4: the legend is
/// draw.rs's legend row of filled boxes, on as many lines as the width needs. 5: each legend
/// entry gives its class's recall on unseen agents.
pub const FIG05: Figure = Figure {
    id: "fig05",
    title: "Figs. 5, 9, 10: strategy usage over training",
    version: 5,
    reads: &[kind::CLASSIFY],
    size: (0, 0),
    summary: fig05_tables,
    drawing: fig05,
};

crate::table_schema! {
    /// Per series, checkpoint and strategy: the episodes summed over the series' agents and their
    /// share of the checkpoint's (Fig. 5's stacked areas).
    struct StrategyUsage = "strategy_usage" {
        group: String,
        agents: u64,
        env_steps: u64,
        class: String,
        episodes: u64,
        fraction: f64,
    }
}

fn fig05_tables() -> Vec<TableDecl> {
    vec![StrategyUsage::decl(), StrategyAgents::decl()]
}

fn fig05(fig: &Figure, src: &Sources, _: &Style, out: &Path) -> Result<Drawing, FigureError> {
    let loaded = src.tables::<Fractions>()?;
    let mut classes = Vec::new();
    for t in &loaded {
        let parsed = t
            .rows
            .class
            .iter()
            .map(|c| c.parse::<Strategy>())
            .collect::<Result<Vec<_>, String>>()
            .map_err(|m| FigureError::Input {
                input: format!("{}: fractions", t.input.id),
                message: m,
            })?;
        classes.push(parsed);
    }
    let mut per_agent = StrategyAgents::default();
    let mut agents = Vec::new();
    for (t, class) in loaded.iter().zip(&classes) {
        let group = src.group(t);
        let label = series_label(src.group_by, &group);
        for (r, s) in class.iter().enumerate() {
            per_agent.group.push(label.clone());
            per_agent.agent.push(t.input.id.clone());
            per_agent.env_steps.push(t.rows.env_steps[r]);
            per_agent.class.push(s.label().to_string());
            per_agent.fraction.push(t.rows.fraction[r]);
        }
        agents.push(AgentCounts {
            group,
            update: &t.rows.update,
            env_steps: &t.rows.env_steps,
            class,
            episodes: &t.rows.episodes,
        });
    }
    let groups = usage_by_group(&agents);
    if groups.is_empty() {
        return Ok(Drawing::Skipped("the report has no classify inputs".into()));
    }
    let mut order: Vec<_> = groups.into_iter().collect();
    if src.group_by == "aux" {
        order.sort_by_key(|(g, _)| condition(g));
    }
    let usage: Vec<Usage> = order
        .into_iter()
        .map(|(g, u)| Usage {
            label: series_label(src.group_by, &g),
            agents: u.agents,
            checkpoints: u.checkpoints.into_values().collect(),
        })
        .collect();
    png_and_svg(out, fig.id, |p| {
        render_usage(&usage, "Strategy usage over training", p)
    })?;
    let table = usage_rows(&usage).into_table();
    let caption = format!(
        "Fraction of the 100 fixed-start evaluation episodes (§F.2, deterministic policy) per \
         strategy at each analysed checkpoint, summed over the agents of each series of \
         <code>{}</code>. Paper (§K.5, 10 agents): control relies on circling throughout \
         (≈35–50 % late); categorical tasks almost eliminate circling at the cost of more \
         stuck episodes early; the Explore Bonus almost eliminates stuck; width-64 agents end \
         ≈70 % direct (Fig. 10). {}\n<details><summary>fractions per checkpoint</summary>\n{}</details>",
        escape(src.group_by),
        recall_note(),
        html_table(&table, 3)
    );
    Ok(Drawing::Drawn {
        caption,
        tables: vec![table, per_agent.into_table()],
    })
}

/// What the percentages after the class names mean, with their counts.
fn recall_note() -> String {
    let counts: Vec<String> = Strategy::ALL
        .iter()
        .map(|s| {
            let (hits, n) = UNSEEN_AGENT_RECALL[s.index()];
            format!("{} {hits}/{n}", s.display())
        })
        .collect();
    format!(
        "The percentage after each class is how far to trust its share: of the labelled episodes \
         of that class, the share the default classifier (the forest fitted on the shipped \
         labelled set) calls that class on agents it has not seen (leave-one-agent-out: {}; \
         docs/strategies.md).",
        counts.join(", ")
    )
}

fn usage_rows(usage: &[Usage]) -> StrategyUsage {
    let mut t = StrategyUsage::default();
    for u in usage {
        for (steps, counts) in &u.checkpoints {
            let fractions = shares(counts);
            for (k, s) in Strategy::ALL.iter().enumerate() {
                t.group.push(u.label.clone());
                t.agents.push(u.agents as u64);
                t.env_steps.push(*steps);
                t.class.push(s.label().to_string());
                t.episodes.push(counts[k]);
                t.fraction.push(fractions[k]);
            }
        }
    }
    t
}
