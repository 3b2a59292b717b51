//! Fig. 7: auxiliary loss over training per supervised task (§K.3), mean ± 1 SD over agents;
//! numerical tasks in the top panel, categorical ones in the bottom. The logged loss (train table
//! `curve`, column `aux_loss`, one value per update) is the sum over the update's 40 minibatch
//! steps — the paper's "40 × mean minibatch loss". Series are the train param `aux`.

use crate::analysis::curves::{ewm_mean, interpolate};
use crate::pipeline::stage::TableDecl;
use crate::report::draw::{line_panel, Curve, LineAxes};
use crate::report::figure::{escape, html_table, png_and_svg, Drawing, Figure, Sources, Style};
use crate::report::tasks::{colour, condition, Category, Condition};
use crate::report::FigureError;
use crate::stages::train::Train;
use crate::stages::Kind;
use crate::table::ColumnType::{Str, F64, U64};
use crate::table::{Column, Table};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::collections::BTreeMap;
use std::path::Path;

/// EWM factor over updates (≈100 updates = 160,000 env steps at batch 1600).
pub const LOSS_ALPHA: f64 = 0.01;
/// Env steps not drawn at the start (as the learning curves, §F.1).
pub const SKIP_STEPS: f64 = 20_000.0;

/// One condition's aux-loss curves: the shared x (env steps) and mean/SD over agents.
struct Losses {
    condition: Condition,
    agents: usize,
    x: Vec<f64>,
    mean: Vec<f64>,
    sd: Vec<f64>,
}

/// Per agent: env steps and aux loss of each update.
type AgentLosses = Vec<(Vec<f64>, Vec<f64>)>;

/// Smooths each agent's per-update losses, puts them on the shortest agent's env steps (from
/// `SKIP_STEPS` on) and averages them (population SD, as §F.1).
fn summarise(condition: Condition, agents: &AgentLosses) -> Option<Losses> {
    let shortest = agents.iter().min_by_key(|a| a.0.len())?;
    let x: Vec<f64> = shortest
        .0
        .iter()
        .copied()
        .filter(|&s| s >= SKIP_STEPS)
        .collect();
    if x.is_empty() {
        return None;
    }
    let per: Vec<Vec<f64>> = agents
        .iter()
        .map(|(s, l)| interpolate(s, &ewm_mean(l, LOSS_ALPHA), &x))
        .collect();
    let n = per.len() as f64;
    let mean: Vec<f64> = (0..x.len())
        .map(|k| per.iter().map(|a| a[k]).sum::<f64>() / n)
        .collect();
    let sd = (0..x.len())
        .map(|k| (per.iter().map(|a| (a[k] - mean[k]).powi(2)).sum::<f64>() / n).sqrt())
        .collect();
    Some(Losses {
        condition,
        agents: agents.len(),
        x,
        mean,
        sd,
    })
}

/// §K.3: the paper's start → end values (40 × mean minibatch loss), read off Fig. 7.
const PAPER: [(&str, &str); 10] = [
    ("AD (E)", "≈2.0 → 0.55"),
    ("AD (N)", "≈1.8 → 0.77"),
    ("AD (N/E)", "≈2.0 → 0.70"),
    ("GD", "≈1.0 → 0.27"),
    ("TP", "≈2.0 → 1.3 (noisy)"),
    ("LR (E)", "≈26 → 17.6"),
    ("LR (N)", "≈27 → 17.5"),
    ("LR (N/E)", "≈53 → 35"),
    ("QP", "≈54.5 → 38.4"),
    ("FW", "≈54 → 40.2"),
];

/// This module's figures (see [`super::FIGURES`]).
pub const FIGURES: &[&Figure] = &[&FIG07];

pub const FIG07: Figure = Figure {
    id: "fig07",
    title: "Fig. 7: auxiliary losses",
    version: 3,
    reads: &[Train::KIND],
    size: (1000, HEAD + 2 * ROW),
    summary: fig07_tables,
    drawing: fig07,
};

const HEAD: u32 = 44;
const ROW: u32 = 400;

fn fig07_tables() -> Vec<TableDecl> {
    vec![TableDecl::new(
        "aux_losses",
        &[
            ("group", Str),
            ("category", Str),
            ("agents", U64),
            ("start_env_steps", U64),
            ("start", F64),
            ("end_env_steps", U64),
            ("end", F64),
        ],
    )]
}

fn fig07(fig: &Figure, src: &Sources, style: &Style, out: &Path) -> Result<Drawing, FigureError> {
    let mut by: BTreeMap<Condition, AgentLosses> = BTreeMap::new();
    for input in src.of(Train::KIND) {
        let aux = Sources::train_param(input, None, "aux").unwrap_or_else(|| "none".into());
        let c = condition(&aux);
        if !matches!(c.category, Category::Numerical | Category::Categorical) {
            continue;
        }
        let t = input.table("curve").map_err(FigureError::stage)?;
        let e = |e: crate::table::TableError| FigureError::Input {
            input: format!("{}: curve", input.id),
            message: e.to_string(),
        };
        let steps = t.u64s("env_steps").map_err(e)?;
        let loss = t.f64s("aux_loss").map_err(e)?;
        if !loss.iter().any(|&l| l != 0.0 && l.is_finite()) {
            continue;
        }
        by.entry(c)
            .or_default()
            .push((steps.iter().map(|&s| s as f64).collect(), loss.clone()));
    }
    let losses: Vec<Losses> = by
        .into_iter()
        .filter_map(|(c, agents)| summarise(c, &agents))
        .collect();
    if losses.is_empty() {
        return Ok(Drawing::Skipped(
            "no train input has an auxiliary loss (only supervised tasks — numerical or \
             categorical — log one)"
                .into(),
        ));
    }
    let rows: Vec<(Category, Vec<&Losses>)> = [Category::Numerical, Category::Categorical]
        .into_iter()
        .map(|cat| {
            let r: Vec<&Losses> = losses
                .iter()
                .filter(|l| l.condition.category == cat)
                .collect();
            (cat, r)
        })
        .filter(|(_, r)| !r.is_empty())
        .collect();
    let (width, height) = style.size((fig.size.0, HEAD + ROW * rows.len() as u32));
    let font = style.font(1.0);
    png_and_svg(out, fig.id, |p| {
        render_file!(p, (width, height), |root: &DrawingArea<_, Shift>| {
            draw_fig07(root, &rows, font)
        })
    })?;
    let table = summary(&losses);
    let mut cmp = String::from(
        "<table class=\"summary\">\n<tr><th>task</th><th>agents</th><th>ours start → end</th>\
         <th>paper (§K.3)</th></tr>\n",
    );
    for l in &losses {
        let paper = PAPER.iter().find(|p| p.0 == l.condition.name);
        cmp.push_str(&format!(
            "<tr><td>{} {}</td><td>{}</td><td>{} → {}</td><td>{}</td></tr>\n",
            l.condition.category.marker(),
            escape(&l.condition.name),
            l.agents,
            sig3(l.mean[0]),
            sig3(l.mean[l.mean.len() - 1]),
            paper.map_or("–", |p| p.1)
        ));
    }
    cmp.push_str("</table>\n");
    let caption = format!(
        "Auxiliary loss per update as logged (sum over the update's 40 minibatch steps = the \
         paper's 40 × mean minibatch loss; categorical losses are cross-entropies over \
         softmax probabilities, summed over heads, §N.8), smoothed per agent with an EWM of \
         α = {LOSS_ALPHA} over updates; line = mean over agents, band = ±1 SD; the first \
         {SKIP_STEPS} steps are not drawn. Top ■ numerical tasks, bottom × categorical. \
         Start = first drawn point, end = last update:\n{cmp}\
         <details><summary>table</summary>\n{}</details>",
        html_table(&table, 3)
    );
    Ok(Drawing::Drawn {
        caption,
        tables: vec![table],
    })
}

/// Three significant digits (losses span 0.2 to 55).
fn sig3(v: f64) -> String {
    if v.abs() >= 10.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}

fn summary(losses: &[Losses]) -> Table {
    let last = |l: &Losses| l.mean.len() - 1;
    Table::new("aux_losses")
        .with(
            "group",
            Column::Str(losses.iter().map(|l| l.condition.name.clone()).collect()),
        )
        .with(
            "category",
            Column::Str(
                losses
                    .iter()
                    .map(|l| l.condition.category.label().to_string())
                    .collect(),
            ),
        )
        .with(
            "agents",
            Column::U64(losses.iter().map(|l| l.agents as u64).collect()),
        )
        .with(
            "start_env_steps",
            Column::U64(losses.iter().map(|l| l.x[0] as u64).collect()),
        )
        .with(
            "start",
            Column::F64(losses.iter().map(|l| l.mean[0]).collect()),
        )
        .with(
            "end_env_steps",
            Column::U64(losses.iter().map(|l| l.x[last(l)] as u64).collect()),
        )
        .with(
            "end",
            Column::F64(losses.iter().map(|l| l.mean[last(l)]).collect()),
        )
}

fn draw_fig07<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    rows: &[(Category, Vec<&Losses>)],
    font: u32,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let e = |err: DrawingAreaErrorKind<DB::ErrorType>| err.to_string();
    root.fill(&WHITE).map_err(e)?;
    let (head, body) = root.split_vertically(HEAD);
    head.draw_text(
        "Auxiliary loss over training (40 × mean minibatch loss, mean ± 1 SD over agents)",
        &("sans-serif", font * 3 / 2).into_font().color(&BLACK),
        (12, 10),
    )
    .map_err(e)?;
    let areas = body.split_evenly((rows.len().max(1), 1));
    for ((cat, losses), area) in rows.iter().zip(&areas) {
        // Colours as in Fig. 8's rows: the control is blue (k = 0), tasks follow.
        let curves: Vec<Curve> = losses
            .iter()
            .enumerate()
            .map(|(k, l)| Curve {
                label: format!("{} (n = {})", l.condition.name, l.agents),
                colour: colour(k + 1),
                dashed: false,
                x: &l.x,
                mean: &l.mean,
                sd: &l.sd,
            })
            .collect();
        let top = losses
            .iter()
            .flat_map(|l| l.mean.iter().zip(&l.sd).map(|(m, s)| m + s))
            .filter(|v| v.is_finite())
            .fold(0.0f64, f64::max);
        line_panel(
            area,
            &LineAxes {
                title: &format!("{} {} tasks", cat.marker(), cat.label()),
                y_desc: "auxiliary loss (40 × minibatch mean)",
                y_range: (0.0, (top * 1.08).max(1e-6)),
                legend: SeriesLabelPosition::UpperRight,
            },
            &curves,
            font,
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::stage::InputInstance;

    fn input(dir: &Path, id: &str, aux: &str, loss: impl Fn(f64) -> f64) -> InputInstance {
        let d = dir.join(id);
        std::fs::create_dir_all(&d).unwrap();
        let steps: Vec<u64> = (1..=200u64).map(|u| u * 1600).collect();
        let l: Vec<f64> = steps.iter().map(|&s| loss(s as f64)).collect();
        Table::new("curve")
            .with("env_steps", Column::U64(steps))
            .with("aux_loss", Column::F64(l))
            .write_parquet(&d.join("curve.parquet"))
            .unwrap();
        InputInstance {
            stage: "train".into(),
            kind: "train",
            id: id.into(),
            cell: vec![],
            params: [("aux".to_string(), serde_json::json!(aux))].into(),
            key: id.into(),
            dir: d,
        }
    }

    fn draw(inputs: &[InputInstance], out: &Path) -> Drawing {
        std::fs::create_dir_all(out).unwrap();
        let src = Sources::standalone(inputs, &FIG07, "seed", 0);
        FIG07.draw(&src, &Style::default(), out).unwrap()
    }

    #[test]
    fn losses_start_after_20k_steps_and_reward_tasks_are_left_out() {
        let dir = tempfile::tempdir().unwrap();
        let mut inputs = vec![
            input(dir.path(), "c", "none", |_| 0.0),
            input(dir.path(), "re", "explore_bonus", |_| 0.0),
        ];
        match draw(&inputs, &dir.path().join("o0")) {
            Drawing::Skipped(why) => assert!(why.contains("auxiliary loss"), "{why}"),
            Drawing::Drawn { .. } => panic!("drawn without aux losses"),
        }
        inputs.push(input(dir.path(), "fw0", "faced_wall", |_| 50.0));
        inputs.push(input(dir.path(), "fw1", "faced_wall", |_| 40.0));
        let Drawing::Drawn { tables, caption } = draw(&inputs, &dir.path().join("o1")) else {
            panic!("skipped with a categorical task");
        };
        let t = &tables[0];
        assert_eq!(t.strs("group").unwrap(), &vec!["FW".to_string()]);
        assert_eq!(t.u64s("agents").unwrap(), &vec![2]);
        // The first update at or past 20,000 steps is update 13 (20,800 steps).
        assert_eq!(t.u64s("start_env_steps").unwrap(), &vec![20_800]);
        assert!((t.f64s("end").unwrap()[0] - 45.0).abs() < 1e-9);
        assert!(caption.contains("≈54 → 40.2"));
        assert!(dir.path().join("o1/fig07.png").is_file());
    }
}
