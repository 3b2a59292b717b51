//! Figs. 11 and 12: gradient cosine similarities (§H.2) from gradient-cosine inputs. Fig. 11:
//! cosine(∇aux, ∇RL of the reference batches) of the supervised tasks, mean and 95 % t interval per
//! checkpoint (A) and pooled over checkpoints (B), pooled over the agents of each task. Fig. 12:
//! cosine(∇RL with bonus, ∇pure bonus) of the reward tasks against the goal rewards in the batch,
//! with the running exponential mean (α = 0.3 over the per-count means).

use crate::schemas::kind;
use crate::schemas::report::{
    CosineAgents, CosineSummary, RewardAgents, RewardCrossing, RewardRunningMean,
};
use crate::analysis::gradients::{
    checkpoint_cis, per_count, pool_agents, reward_curve, CiRow, CosinePoint, RewardCurve,
};
use crate::pipeline::stage::{value_text, TableDecl};
use crate::report::draw::{
    self, error_bar, legend_row, marker, row, steps_label, Glyph, InsideLegend, Swatch, Zero,
};
use crate::report::figure::{escape, html_table, png_and_svg, Drawing, Figure, Sources, Style};
use crate::report::tasks::{colour, condition, Category, Condition};
use crate::report::FigureError;
use crate::schemas::gradient_cosine::Cosines;
use crate::table::Table;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::collections::BTreeMap;
use std::path::Path;

/// One task's cosines pooled over its agents.
struct Task {
    aux: String,
    /// Paper name; Terminal Prediction says which targets it was probed with.
    name: String,
    condition: Condition,
    agents: usize,
    points: Vec<CosinePoint>,
}

/// The gradient-cosine inputs grouped by task (paper order).
fn tasks(src: &Sources) -> Result<Vec<Task>, FigureError> {
    let mut agents = Vec::new();
    for t in src.tables::<Cosines>()? {
        let c = &t.rows;
        let rows: Vec<(String, String, CosinePoint)> = (0..c.task.len())
            .map(|r| {
                let mut name = condition(&c.task[r]).name;
                if c.task[r] == "terminal_prediction" {
                    if let Some(v) = t.input.params.get("tp_targets") {
                        name = format!("{name} ({})", value_text(v));
                    }
                }
                (
                    name,
                    c.task[r].clone(),
                    (c.env_steps[r], c.cosine[r], c.goal_rewards[r]),
                )
            })
            .collect();
        agents.push(rows);
    }
    let mut v: Vec<Task> = pool_agents(&agents)
        .into_iter()
        .map(|(name, p)| Task {
            condition: condition(&p.task),
            aux: p.task,
            name,
            agents: p.agents,
            points: p.points,
        })
        .collect();
    // Paper order; Terminal Prediction's zero-target probe (the paper's) before the true one.
    let key = |t: &Task| {
        (
            t.condition.clone(),
            !t.name.ends_with("(zero)"),
            t.name.clone(),
        )
    };
    v.sort_by_key(key);
    Ok(v)
}

/// Each agent's mean cosine per supervised task name, over all its batches and checkpoints
/// (`cosine_agents`: spreads over agents, not batches).
fn agent_means(src: &Sources) -> Result<Table, FigureError> {
    let mut t = CosineAgents::default();
    for input in src.tables::<Cosines>()? {
        let c = &input.rows;
        let mut by: std::collections::BTreeMap<(String, String), Vec<f64>> = Default::default();
        for r in 0..c.task.len() {
            let cond = condition(&c.task[r]);
            if !supervised_category(cond.category) {
                continue;
            }
            let mut label = cond.name;
            if c.task[r] == "terminal_prediction" {
                if let Some(v) = input.input.params.get("tp_targets") {
                    label = format!("{label} ({})", value_text(v));
                }
            }
            by.entry((c.task[r].clone(), label))
                .or_default()
                .push(c.cosine[r]);
        }
        for ((task, label), v) in by {
            t.task.push(task);
            t.name.push(label);
            t.agent.push(input.input.id.clone());
            t.batches.push(v.len() as u64);
            t.mean.push(crate::analysis::stats::mean(&v));
        }
    }
    Ok(t.into_table())
}

fn supervised_category(c: Category) -> bool {
    !matches!(c, Category::Reward | Category::Control)
}

/// The paper's pooled cosine of a task (§K.6), by its name here.
fn paper_pooled(name: &str) -> Option<f64> {
    Some(match name {
        "AD (E)" => 0.022,
        "AD (N)" => 0.037,
        "AD (N/E)" => 0.033,
        "GD" => 0.023,
        // The paper's TP gradients were taken against zero targets (§H.2).
        "TP" | "TP (zero)" => -0.043,
        "LR (E)" => 0.039,
        "LR (N)" => 0.010,
        "LR (N/E)" => 0.018,
        "QP" => 0.029,
        "FW" => 0.020,
        _ => return None,
    })
}

/// This module's figures (see [`super::FIGURES`]).
pub const FIGURES: &[&Figure] = &[&FIG11, &FIG12];

pub const FIG11: Figure = Figure {
    id: "fig11",
    title: "Fig. 11: cosine similarity of auxiliary and RL gradients (supervised tasks)",
    // 4: `cosine_agents`, each agent's mean cosine.
    version: 4,
    reads: &[kind::GRADIENT_COSINE],
    size: (1500, 620),
    summary: fig11_tables,
    drawing: fig11,
};

fn fig11_tables() -> Vec<TableDecl> {
    vec![CosineSummary::decl(), CosineAgents::decl()]
}

fn fig11(fig: &Figure, src: &Sources, style: &Style, out: &Path) -> Result<Drawing, FigureError> {
    let supervised: Vec<Task> = tasks(src)?
        .into_iter()
        .filter(|t| {
            !matches!(t.condition.category, Category::Reward | Category::Control)
                && !t.points.is_empty()
        })
        .collect();
    if supervised.is_empty() {
        return Ok(Drawing::Skipped(
            "the report has no gradient-cosine inputs of supervised auxiliary tasks".into(),
        ));
    }
    let cis: Vec<Vec<CiRow>> = supervised
        .iter()
        .map(|t| checkpoint_cis(&t.points))
        .collect();
    let size = style.size(fig.size);
    png_and_svg(out, fig.id, |p| {
        render_file!(p, size, |root| draw_fig11(root, &supervised, &cis, style))
    })?;
    let mut c = CosineSummary::default();
    for (t, rows) in supervised.iter().zip(&cis) {
        for &(s, n, m, lo, hi) in rows {
            c.task.push(t.aux.clone());
            c.name.push(t.name.clone());
            c.env_steps.push(s.map(|s| s as i64));
            c.n.push(n as u64);
            c.mean.push(m);
            c.ci_low.push(lo);
            c.ci_high.push(hi);
        }
    }
    let table = c.into_table();
    let mut compare = String::new();
    for (t, rows) in supervised.iter().zip(&cis) {
        if let Some(&(None, n, m, lo, hi)) = rows.last() {
            let paper = paper_pooled(&t.name).map_or_else(
                || "not in the paper".to_string(),
                |p| format!("paper ≈ {p:+.3}"),
            );
            compare.push_str(&format!(
                "<li>{}: {m:+.3} [{lo:+.3}, {hi:+.3}] ({} agent{}, {n} batches; {paper})</li>\n",
                escape(&t.name),
                t.agents,
                if t.agents == 1 { "" } else { "s" },
            ));
        }
    }
    let caption = format!(
        "Cosine similarity between the auxiliary gradient of each 1,600-step batch and the RL \
         gradient of the three 25,600-step reference batches (averaged over the three), over \
         all parameters concatenated (§H.2). A: mean and 95 % Student-t interval over the \
         batches × agents of each checkpoint; B: pooled over the checkpoints (■ numerical, \
         × categorical; hollow grey circles = the paper's pooled values, §K.6, 10 agents). \
         Terminal Prediction is shown with the targets it was probed with: <em>zero</em> as \
         the original script did (the paper's value), <em>true</em> with the real targets. \
         Pooled, ours vs the paper:\n<ul>\n{compare}</ul>\nThe paper: all small (≈0.01–0.04) \
         and TP the only negative one (−0.043); little difference between tasks.\n\
         <details><summary>intervals per checkpoint</summary>\n{}</details>",
        html_table(&table, 3)
    );
    Ok(Drawing::Drawn {
        caption,
        tables: vec![
            table,
            agent_means(src)?,
        ],
    })
}

/// y range covering every interval (and 0), padded.
fn y_range(cis: &[Vec<CiRow>], extra: &[f64]) -> (f64, f64) {
    let (mut lo, mut hi) = (0.0f64, 0.0f64);
    for r in cis.iter().flatten() {
        if r.3.is_finite() && r.4.is_finite() {
            lo = lo.min(r.3);
            hi = hi.max(r.4);
        }
    }
    for &v in extra {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    let pad = ((hi - lo) * 0.08).max(0.01);
    (lo - pad, hi + pad)
}

fn draw_fig11<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    tasks: &[Task],
    cis: &[Vec<CiRow>],
    style: &Style,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let font = style.font(1.0);
    root.fill(&WHITE).map_err(draw::draw_err)?;
    let (w, _) = root.dim_in_pixel();
    let (head, body) = root.split_vertically(font * 2 + 12 + font * 2 + 10);
    head.draw(&Text::new(
        "Cosine(auxiliary gradient, reference RL gradient), batch 1600",
        (12, 6),
        ("sans-serif", style.font(1.4)).into_font().color(&BLACK),
    ))
    .map_err(draw::draw_err)?;
    let (_, legend) = head.split_vertically(font * 2 + 6);
    let mut entries: Vec<(String, RGBColor, Swatch)> = tasks
        .iter()
        .enumerate()
        .map(|(k, t)| {
            (
                format!("{} (n = {})", t.name, t.agents),
                colour(k + 1),
                row::marker(t.condition.category),
            )
        })
        .collect();
    entries.push(("paper (§K.6)".into(), RGBColor(120, 120, 120), row::HOLLOW));
    legend_row(&legend, &entries, font)?;
    let (a, b) = body.split_horizontally(w * 62 / 100);
    let paper: Vec<f64> = tasks.iter().filter_map(|t| paper_pooled(&t.name)).collect();
    let (y0, y1) = y_range(cis, &paper);

    // A: per checkpoint.
    let mut steps: Vec<u64> = cis.iter().flatten().filter_map(|r| r.0).collect();
    steps.sort_unstable();
    steps.dedup();
    let n = steps.len().max(1);
    let mut chart = ChartBuilder::on(&a)
        .caption("A: per checkpoint", ("sans-serif", style.font(1.2)))
        .margin(10)
        .x_label_area_size(font * 3 + 6)
        .y_label_area_size(font * 5)
        .build_cartesian_2d(-0.5..(n as f64 - 0.5), y0..y1)
        .map_err(draw::draw_err)?;
    let labels = steps.clone();
    chart
        .configure_mesh()
        .light_line_style(WHITE)
        .disable_x_mesh()
        .x_labels(n)
        .x_label_formatter(&|v| {
            let k = v.round();
            if (v - k).abs() < 1e-6 && k >= 0.0 {
                labels
                    .get(k as usize)
                    .map_or_else(String::new, |s| steps_label(*s as f64))
            } else {
                String::new()
            }
        })
        .y_label_formatter(&|v| draw::tick(*v, 2, Zero::Unsigned))
        .x_desc("checkpoint (environment steps)")
        .y_desc("cosine similarity")
        .label_style(("sans-serif", font))
        .axis_desc_style(("sans-serif", font))
        .draw()
        .map_err(draw::draw_err)?;
    zero_line(&mut chart, -0.5, n as f64 - 0.5)?;
    let m = tasks.len() as f64;
    let width = 0.7 / m.max(1.0);
    for (j, (t, rows)) in tasks.iter().zip(cis).enumerate() {
        let c = colour(j + 1);
        let off = (j as f64 - (m - 1.0) / 2.0) * width;
        for &(s, _, mean, lo, hi) in rows {
            let Some(k) = s.and_then(|s| steps.iter().position(|x| *x == s)) else {
                continue;
            };
            let x = k as f64 + off;
            let (px, plo) = chart.backend_coord(&(x, lo));
            let (_, phi) = chart.backend_coord(&(x, hi));
            let (_, pm) = chart.backend_coord(&(x, mean));
            error_bar(root, px, plo, phi, c)?;
            marker(root, t.condition.category, (px, pm), 5, c)?;
        }
    }

    // B: pooled over checkpoints.
    let names: Vec<String> = tasks.iter().map(|t| t.name.clone()).collect();
    let mut chart = ChartBuilder::on(&b)
        .caption(
            "B: pooled over checkpoints",
            ("sans-serif", style.font(1.2)),
        )
        .margin(10)
        .x_label_area_size(font * 3 + 6)
        .y_label_area_size(font * 5)
        .build_cartesian_2d(-0.6..(m - 0.4), y0..y1)
        .map_err(draw::draw_err)?;
    chart
        .configure_mesh()
        .light_line_style(WHITE)
        .disable_x_mesh()
        .x_labels(tasks.len())
        .x_label_formatter(&|v| {
            let k = v.round();
            if (v - k).abs() < 1e-6 && k >= 0.0 {
                names.get(k as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        })
        .y_label_formatter(&|v| draw::tick(*v, 2, Zero::Unsigned))
        .x_desc("auxiliary task")
        .y_desc("cosine similarity")
        .label_style(("sans-serif", font))
        .axis_desc_style(("sans-serif", font))
        .draw()
        .map_err(draw::draw_err)?;
    zero_line(&mut chart, -0.6, m - 0.4)?;
    for (j, (t, rows)) in tasks.iter().zip(cis).enumerate() {
        let c = colour(j + 1);
        if let Some(&(None, _, mean, lo, hi)) = rows.last() {
            let (px, plo) = chart.backend_coord(&(j as f64 - 0.1, lo));
            let (_, phi) = chart.backend_coord(&(j as f64 - 0.1, hi));
            let (_, pm) = chart.backend_coord(&(j as f64 - 0.1, mean));
            error_bar(root, px, plo, phi, c)?;
            marker(root, t.condition.category, (px, pm), 6, c)?;
        }
        if let Some(p) = paper_pooled(&t.name) {
            let at = chart.backend_coord(&(j as f64 + 0.15, p));
            root.draw(&Circle::new(at, 6, RGBColor(120, 120, 120).stroke_width(2)))
                .map_err(draw::draw_err)?;
        }
    }
    Ok(())
}

/// The dotted line at 0.
fn zero_line<DB: DrawingBackend>(
    chart: &mut ChartContext<
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    x0: f64,
    x1: f64,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    chart
        .draw_series(DashedLineSeries::new(
            vec![(x0, 0.0), (x1, 0.0)],
            3,
            4,
            RGBColor(90, 90, 90).stroke_width(1),
        ))
        .map_err(draw::draw_err)?;
    Ok(())
}

pub const FIG12: Figure = Figure {
    id: "fig12",
    title: "Fig. 12: cosine of RL+bonus and pure-bonus gradients vs goal rewards (reward tasks)",
    // v3 was taken by an earlier layout (34cc016): versions only ever increase, since a
    // report's key is a digest of its figures' versions.
    version: 4,
    reads: &[kind::GRADIENT_COSINE],
    size: (0, 0),
    summary: fig12_tables,
    drawing: fig12,
};

/// A reward task and its curve.
struct RewardPanel {
    task: Task,
    curve: RewardCurve,
}

fn reward_panels(src: &Sources) -> Result<Vec<RewardPanel>, FigureError> {
    Ok(tasks(src)?
        .into_iter()
        .filter(|t| t.condition.category == Category::Reward)
        .filter_map(|task| reward_curve(&task.points).map(|curve| RewardPanel { task, curve }))
        .collect())
}

fn fig12_tables() -> Vec<TableDecl> {
    vec![
        RewardRunningMean::decl(),
        RewardCrossing::decl(),
        RewardAgents::decl(),
    ]
}

/// Each agent's batches of a reward task per goal-reward count (`reward_agents`), counted as
/// [`reward_curve`] counts them (negative counts as 0, batches without a count left out).
fn reward_agents(src: &Sources) -> Result<Table, FigureError> {
    let mut t = RewardAgents::default();
    for input in src.tables::<Cosines>()? {
        let c = &input.rows;
        let mut by: BTreeMap<(String, String), Vec<(u64, f64)>> = Default::default();
        for r in 0..c.task.len() {
            let cond = condition(&c.task[r]);
            let Some(g) = c.goal_rewards[r] else { continue };
            if cond.category != Category::Reward {
                continue;
            }
            by.entry((c.task[r].clone(), cond.name))
                .or_default()
                .push((g.max(0) as u64, c.cosine[r]));
        }
        for ((task, name), points) in by {
            for (n, (sum, k)) in per_count(&points) {
                t.task.push(task.clone());
                t.name.push(name.clone());
                t.agent.push(input.input.id.clone());
                t.goal_rewards.push(n as i64);
                t.batches.push(k as u64);
                t.sum_cosine.push(sum);
            }
        }
    }
    Ok(t.into_table())
}

fn fig12(fig: &Figure, src: &Sources, style: &Style, out: &Path) -> Result<Drawing, FigureError> {
    let panels = reward_panels(src)?;
    if panels.is_empty() {
        return Ok(Drawing::Skipped(
            "the report has no gradient-cosine inputs of reward auxiliary tasks".into(),
        ));
    }
    let size = style.size(((560 * panels.len() as u32 + 20).max(960), 540));
    png_and_svg(out, fig.id, |p| {
        render_file!(p, size, |root| draw_fig12(root, &panels, style))
    })?;
    let mut r = RewardRunningMean::default();
    let mut x = RewardCrossing::default();
    let mut lines = String::new();
    for p in &panels {
        for &(n, b, m, rm) in &p.curve.run {
            r.task.push(p.task.aux.clone());
            r.name.push(p.task.name.clone());
            r.goal_rewards.push(n as i64);
            r.batches.push(b as u64);
            r.mean_cosine.push(m);
            r.running_mean.push(rm);
        }
        let last = p.curve.run.last().map_or((0, f64::NAN), |l| (l.0, l.3));
        x.task.push(p.task.aux.clone());
        x.name.push(p.task.name.clone());
        x.agents.push(p.task.agents as u64);
        x.batches.push(p.curve.points.len() as u64);
        x.zero_crossing.push(p.curve.crossing);
        x.max_goal_rewards.push(last.0 as i64);
        x.final_running_mean.push(last.1);
        let paper = match p.task.name.as_str() {
            "RD" => "≈ −0.7 at ≈32 rewards",
            "RE" => "≈ −0.9 at ≈40 rewards",
            _ => "not in the paper",
        };
        lines.push_str(&format!(
            "<li>{} ({} agent{}, {} batches): the running mean {} (paper ≈7–10) and is {:+.2} \
             at the largest count, {} goal rewards (paper {paper}).</li>\n",
            escape(&p.task.name),
            p.task.agents,
            if p.task.agents == 1 { "" } else { "s" },
            p.curve.points.len(),
            p.curve.crossing.map_or_else(
                || "never crosses 0".to_string(),
                |c| format!("crosses 0 at ≈{c:.1} goal rewards per batch")
            ),
            last.1,
            last.0
        ));
    }
    let (run, crossing) = (r.into_table(), x.into_table());
    let caption = format!(
        "Cosine between the full PPO gradient with the bonus rewards and the pure-bonus \
         gradient (goal rewards removed) of each 1,600-step batch, against the goal rewards \
         earned in the batch (§H.2); one dot per batch over all agents and checkpoints. \
         Orange: running exponential mean (per-count means in ascending count, EWM α = 0.3). \
         The paper (10 agents): ≈ +1 with no goal rewards, falling with more; the running \
         mean crosses 0 at ≈7–10 goal rewards per batch; no meaningful RD/RE difference. \
         Ours:\n<ul>\n{lines}</ul>\n<details><summary>running mean per count</summary>\n{}\
         </details>",
        html_table(&run, 3)
    );
    Ok(Drawing::Drawn {
        caption,
        tables: vec![run, crossing, reward_agents(src)?],
    })
}

fn draw_fig12<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    panels: &[RewardPanel],
    style: &Style,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let font = style.font(1.0);
    root.fill(&WHITE).map_err(draw::draw_err)?;
    let (head, body) = root.split_vertically(font * 2 + 14);
    head.draw(&Text::new(
        "Cosine(RL + bonus gradient, pure-bonus gradient) vs goal rewards in the batch",
        (12, 8),
        ("sans-serif", style.font(1.4)).into_font().color(&BLACK),
    ))
    .map_err(draw::draw_err)?;
    let areas = body.split_evenly((1, panels.len()));
    for (p, area) in panels.iter().zip(&areas) {
        let x_max = p.curve.points.iter().map(|q| q.0 as f64).fold(40.0f64, f64::max) + 2.0;
        let mut chart = ChartBuilder::on(area)
            .caption(
                format!(
                    "{} ({} agent{}, {} batches)",
                    p.task.name,
                    p.task.agents,
                    if p.task.agents == 1 { "" } else { "s" },
                    p.curve.points.len()
                ),
                ("sans-serif", style.font(1.2)),
            )
            .margin(12)
            .x_label_area_size(font * 3)
            .y_label_area_size(font * 4)
            .build_cartesian_2d(-1.0..x_max, -1.1..1.1)
            .map_err(draw::draw_err)?;
        chart
            .configure_mesh()
            .light_line_style(WHITE)
            .x_label_formatter(&|v| draw::tick(*v, 0, Zero::Unsigned))
            .y_label_formatter(&|v| draw::tick(*v, 1, Zero::Unsigned))
            .x_desc("goal rewards in the batch")
            .y_desc("cosine similarity")
            .label_style(("sans-serif", font))
            .axis_desc_style(("sans-serif", font))
            .draw()
            .map_err(draw::draw_err)?;
        zero_line(&mut chart, -1.0, x_max)?;
        let dot = colour(0);
        chart
            .draw_series(
                p.curve
                    .points
                    .iter()
                    .map(|&(n, c)| Circle::new((n as f64, c), 3, dot.mix(0.45).filled())),
            )
            .map_err(draw::draw_err)?
            .label("one batch")
            .legend(move |at| {
                Glyph::new(
                    Swatch::Circle {
                        dx: 9,
                        r: 3,
                        filled: true,
                    },
                    dot,
                    at,
                )
            });
        let orange = colour(1);
        chart
            .draw_series(LineSeries::new(
                p.curve.run.iter().map(|r| (r.0 as f64, r.3)),
                orange.stroke_width(3),
            ))
            .map_err(draw::draw_err)?
            .label("running mean (EWM α = 0.3)")
            .legend(move |at| Glyph::new(Swatch::line(3), orange, at));
        if let Some(c) = p.curve.crossing {
            let grey = RGBColor(90, 90, 90);
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(c, -1.1), (c, 1.1)],
                    6,
                    4,
                    grey.stroke_width(1),
                ))
                .map_err(draw::draw_err)?
                .label(format!("crosses 0 at ≈{c:.1}"))
                .legend(move |at| Glyph::new(Swatch::line(1), grey, at));
        }
        InsideLegend {
            position: SeriesLabelPosition::UpperRight,
            margin: 10,
            background: 0.9,
            border: BLACK.into(),
        }
        .draw(&mut chart, font)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::stage::InputInstance;
    use crate::table::{Column, Table};

    fn gradient_input(
        dir: &Path,
        id: &str,
        rows: &[(&str, u64, Option<i64>, f64)],
    ) -> InputInstance {
        let t = Table::new("cosines")
            .with(
                "update",
                Column::U64(rows.iter().map(|r| r.1 / 1600).collect()),
            )
            .with("env_steps", Column::U64(rows.iter().map(|r| r.1).collect()))
            .with(
                "task",
                Column::Str(rows.iter().map(|r| r.0.to_string()).collect()),
            )
            .with("batch", Column::I64((0..rows.len() as i64).collect()))
            .with(
                "goal_rewards",
                Column::OptI64(rows.iter().map(|r| r.2).collect()),
            )
            .with("cosine", Column::F64(rows.iter().map(|r| r.3).collect()));
        let folder = dir.join(id);
        std::fs::create_dir_all(&folder).expect("temp folder");
        t.write_parquet(&folder.join("cosines.parquet"))
            .expect("write table");
        InputInstance {
            stage: "gradients".into(),
            kind: kind::GRADIENT_COSINE,
            id: id.into(),
            cell: vec![],
            params: Default::default(),
            key: id.into(),
            dir: folder,
        }
    }

    fn sources(inputs: &[InputInstance]) -> Sources<'_> {
        Sources::standalone(inputs, &FIG11, "aux", 2_400_000)
    }

    #[test]
    fn intervals_lie_around_the_mean_and_pool_agents() {
        let dir = tempfile::tempdir().expect("tempdir");
        let a = gradient_input(
            dir.path(),
            "a",
            &[
                ("goal_distance", 1600, None, 0.1),
                ("goal_distance", 1600, None, 0.3),
                ("goal_distance", 81600, None, -0.2),
                ("goal_distance", 81600, None, 0.0),
            ],
        );
        let b = gradient_input(dir.path(), "b", &[("goal_distance", 1600, None, 0.2)]);
        let inputs = [a, b];
        let t = tasks(&sources(&inputs)).expect("tasks");
        assert_eq!(t.len(), 1);
        assert_eq!((t[0].name.as_str(), t[0].agents), ("GD", 2));
        // Both agents' points pooled (the intervals are analysis::gradients' tests).
        let rows = checkpoint_cis(&t[0].points);
        assert_eq!((rows[0].0, rows[0].1), (Some(1600), 3));
        assert_eq!((rows[2].0, rows[2].1), (None, 5));
        let fig = FIG11
            .draw(&sources(&inputs), &Style::default(), dir.path())
            .expect("draw");
        let Drawing::Drawn { tables, .. } = fig else {
            panic!("fig11 skipped")
        };
        assert_eq!(tables[0].num_rows(), 3);
        assert!(dir.path().join("fig11.png").is_file());
    }

    #[test]
    fn figures_skip_without_their_tasks() {
        let dir = tempfile::tempdir().expect("tempdir");
        let none: [InputInstance; 0] = [];
        assert!(matches!(
            FIG11.draw(&sources(&none), &Style::default(), dir.path()),
            Ok(Drawing::Skipped(_))
        ));
        // Supervised tasks only: Fig. 12 has nothing to draw.
        let a = gradient_input(dir.path(), "a", &[("faced_wall", 1600, None, 0.1)]);
        let inputs = [a];
        assert!(matches!(
            FIG12.draw(&sources(&inputs), &Style::default(), dir.path()),
            Ok(Drawing::Skipped(_))
        ));
    }

    #[test]
    fn reward_panel_counts_batches_and_crossing() {
        let dir = tempfile::tempdir().expect("tempdir");
        let rows: Vec<(&str, u64, Option<i64>, f64)> = (0..30)
            .map(|n| {
                (
                    "explore_bonus",
                    1600,
                    Some(n),
                    if n < 10 { 0.9 } else { -0.9 },
                )
            })
            .collect();
        let inputs = [gradient_input(dir.path(), "eb", &rows)];
        let fig = FIG12
            .draw(&sources(&inputs), &Style::default(), dir.path())
            .expect("draw");
        let Drawing::Drawn { tables, .. } = fig else {
            panic!("fig12 skipped")
        };
        let crossing = &tables[1];
        assert_eq!(crossing.u64s("batches").expect("batches"), &vec![30]);
        let c = crossing.opt_f64s("zero_crossing").expect("crossing")[0].expect("crosses");
        assert!((10.0..11.0).contains(&c), "{c}");
        assert!(dir.path().join("fig12.svg").is_file());
    }
}
