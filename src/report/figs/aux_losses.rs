//! Fig. 7: auxiliary loss over training per supervised task (§K.3), mean ± 1 SD over agents;
//! numerical tasks in the top panel, categorical ones in the bottom. The logged loss (train table
//! `curve`, column `aux_loss`, one value per update) is the sum over the update's 40 minibatch
//! steps — the paper's "40 × mean minibatch loss". Series are the train param `aux`.

use crate::schemas::kind;
use crate::schemas::report::{AuxLossAgents, AuxLosses};
use crate::schemas::train::Curve as CurveTable;
use crate::analysis::aux_losses::{
    logs_a_loss, loss_curve, AgentLosses, LossCurve, LOSS_ALPHA, SKIP_STEPS,
};
use crate::pipeline::stage::TableDecl;
use crate::report::draw::{line_panel, Curve, LineAxes};
use crate::report::figure::{escape, html_table, png_and_svg, Drawing, Figure, Sources, Style};
use crate::report::tasks::{colour, condition, Category, Condition};
use crate::report::FigureError;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::collections::BTreeMap;
use std::path::Path;

/// One condition's aux-loss curves.
struct Losses {
    condition: Condition,
    curve: LossCurve,
    /// Each agent's own curve (Fig. 7's smoothing on its own updates), with its instance id.
    agents: Vec<(String, LossCurve)>,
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
    // 4: `aux_loss_agents`, each agent's own start and end.
    version: 4,
    reads: &[kind::TRAIN],
    size: (1000, HEAD + 2 * ROW),
    summary: fig07_tables,
    drawing: fig07,
};

const HEAD: u32 = 44;
const ROW: u32 = 400;

fn fig07_tables() -> Vec<TableDecl> {
    vec![AuxLosses::decl(), AuxLossAgents::decl()]
}

fn fig07(fig: &Figure, src: &Sources, style: &Style, out: &Path) -> Result<Drawing, FigureError> {
    let mut by: BTreeMap<Condition, Vec<(String, AgentLosses)>> = BTreeMap::new();
    for t in src.tables::<CurveTable>()? {
        let aux = t.train_param("aux").unwrap_or_else(|| "none".into());
        let c = condition(&aux);
        if !matches!(c.category, Category::Numerical | Category::Categorical) {
            continue;
        }
        let (steps, loss) = (&t.rows.env_steps, &t.rows.aux_loss);
        if !logs_a_loss(loss) {
            continue;
        }
        by.entry(c).or_default().push((
            t.input.id.clone(),
            (steps.iter().map(|&s| s as f64).collect(), loss.clone()),
        ));
    }
    let losses: Vec<Losses> = by
        .into_iter()
        .filter_map(|(condition, agents)| {
            let all: Vec<AgentLosses> = agents.iter().map(|(_, a)| a.clone()).collect();
            let own = agents
                .into_iter()
                .filter_map(|(id, a)| loss_curve(&[a]).map(|c| (id, c)))
                .collect();
            loss_curve(&all).map(|curve| Losses {
                condition,
                curve,
                agents: own,
            })
        })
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
    let table = summary(&losses).into_table();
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
            l.curve.agents,
            sig3(l.curve.mean[0]),
            sig3(l.curve.mean[l.curve.mean.len() - 1]),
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
        tables: vec![table, agents_table(&losses).into_table()],
    })
}

/// Each agent's own start and end (`aux_loss_agents`).
fn agents_table(losses: &[Losses]) -> AuxLossAgents {
    let mut t = AuxLossAgents::default();
    for l in losses {
        for (id, c) in &l.agents {
            t.instance.push(id.clone());
            t.group.push(l.condition.name.clone());
            t.start.push(c.mean[0]);
            t.end.push(c.mean[c.mean.len() - 1]);
        }
    }
    t
}

/// Three significant digits (losses span 0.2 to 55).
fn sig3(v: f64) -> String {
    if v.abs() >= 10.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}

fn summary(losses: &[Losses]) -> AuxLosses {
    let last = |l: &Losses| l.curve.mean.len() - 1;
    AuxLosses {
        group: losses.iter().map(|l| l.condition.name.clone()).collect(),
        category: losses
            .iter()
            .map(|l| l.condition.category.label().to_string())
            .collect(),
        agents: losses.iter().map(|l| l.curve.agents as u64).collect(),
        start_env_steps: losses.iter().map(|l| l.curve.x[0] as u64).collect(),
        start: losses.iter().map(|l| l.curve.mean[0]).collect(),
        end_env_steps: losses.iter().map(|l| l.curve.x[last(l)] as u64).collect(),
        end: losses.iter().map(|l| l.curve.mean[last(l)]).collect(),
    }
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
                label: format!("{} (n = {})", l.condition.name, l.curve.agents),
                colour: colour(k + 1),
                dashed: false,
                x: &l.curve.x,
                mean: &l.curve.mean,
                sd: &l.curve.sd,
            })
            .collect();
        let top = losses
            .iter()
            .flat_map(|l| l.curve.mean.iter().zip(&l.curve.sd).map(|(m, s)| m + s))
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
        let n = steps.len();
        CurveTable {
            update: (1..=n as u64).collect(),
            env_steps: steps,
            episodes: vec![0; n],
            mean_episode_length: vec![0.0; n],
            success_rate: vec![0.0; n],
            policy_loss: vec![0.0; n],
            value_loss: vec![0.0; n],
            entropy: vec![0.0; n],
            aux_loss: l,
            approx_kl: vec![0.0; n],
            clip_fraction: vec![0.0; n],
            grad_norm: vec![0.0; n],
        }
        .into_table()
        .write_parquet(&d.join("curve.parquet"))
        .unwrap();
        InputInstance {
            stage: "train".into(),
            kind: kind::TRAIN,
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
