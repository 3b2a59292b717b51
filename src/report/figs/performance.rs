//! Fig. 8: performance of each auxiliary task against control (§F.1, §K.4). A: box plots of the
//! agents' smoothed episode length early (first grid point > 2e5) and late (first grid point >
//! 2.9e6, the paper's "3e6") with Student t-test stars; B: learning curves. One row per task
//! category (■ numerical, × categorical, ▲ reward), each with the control. Series are the train
//! param `aux` (paper names), whatever the report's `group_by`.

use crate::schemas::kind;
use crate::schemas::report::{PerformanceAgents, PerformanceTests};
use crate::schemas::train::Episodes;
use crate::analysis::curves::{
    by_condition, smooth_by_condition, EpisodeSeries, SmoothedCurves, PAPER_ALPHA, PAPER_SPACING,
};
use crate::analysis::performance::{
    phase_tests, phase_values, Comparison, Effect, EARLY, LATE, PAPER_FIG8, PHASES,
};
use crate::analysis::stats::{mean, median, sample_sd};
use crate::pipeline::stage::TableDecl;
use crate::report::curves::SKIP_POINTS;
use crate::report::draw::{box_panel, line_panel, BoxItem, Curve, LineAxes};
use crate::report::figure::{escape, html_table, png_and_svg, Drawing, Figure, Sources, Style};
use crate::report::tasks::{colour, condition, Category, Condition};
use crate::report::FigureError;
use crate::table::Table;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Significance colours: the task is worse (longer episodes) / better than control.
pub const WORSE: RGBColor = RGBColor(210, 0, 0);
pub const BETTER: RGBColor = BLACK;

/// The colour of a task's stars: red when it is worse than control, black when better.
pub fn effect_colour(effect: Effect) -> RGBColor {
    match effect {
        Effect::Worse => WORSE,
        Effect::Better => BETTER,
    }
}

/// One condition's agents: their §F.1-smoothed curves and train instance ids (same order).
pub struct Agents {
    pub condition: Condition,
    pub curves: SmoothedCurves,
    pub instances: Vec<String>,
}

/// The train inputs' agents by condition (train param `aux`, paper names), in paper order.
pub fn agents_by_condition(src: &Sources) -> Result<Vec<Agents>, FigureError> {
    let episodes = src.tables::<Episodes>()?;
    let of = |e: &crate::report::figure::Loaded<Episodes>| {
        condition(&e.train_param("aux").unwrap_or_else(|| "none".into()))
    };
    // `smooth` keeps the agents with episodes, in input order: so do the ids.
    let mut ids = by_condition(
        episodes
            .iter()
            .filter(|e| !e.rows.env_step.is_empty())
            .map(|e| (of(e), e.input.id.clone())),
    );
    Ok(smooth_by_condition(
        episodes.iter().map(|e| {
            (
                of(e),
                EpisodeSeries::from_columns(&e.rows.env_step, &e.rows.length),
            )
        }),
        PAPER_ALPHA,
        PAPER_SPACING,
    )
    .into_iter()
    .map(|(condition, curves)| Agents {
        instances: ids.remove(&condition).unwrap_or_default(),
        condition,
        curves,
    })
    .collect())
}

/// Every condition's agents at the early and late grid points (`performance_agents`).
pub fn agents_table(all: &[Agents]) -> Table {
    let mut t = PerformanceAgents::default();
    for a in all {
        for (phase, after) in PHASES {
            let Some((steps, values)) = phase_values(&a.curves, after) else {
                continue;
            };
            for (id, v) in a.instances.iter().zip(values) {
                t.instance.push(id.clone());
                t.group.push(a.condition.name.clone());
                t.phase.push(phase.to_string());
                t.env_steps.push(steps);
                t.length.push(v);
            }
        }
    }
    t.into_table()
}

/// Whether a condition is the control (no auxiliary task).
pub fn is_control(c: &Condition) -> bool {
    c.name == "Control"
}

/// One row of `performance_tests`.
pub struct TestRow {
    pub group: String,
    pub category: Category,
    pub phase: &'static str,
    pub env_steps: u64,
    pub values: Vec<f64>,
    /// Against control (None for control, or when untestable).
    pub test: Option<Comparison>,
}

/// The early and late rows of every condition in `agents` against `control` (§K.4's tests).
pub fn test_rows(agents: &[&Agents], control: &Agents) -> Vec<TestRow> {
    let conditions: Vec<(&SmoothedCurves, bool)> = agents
        .iter()
        .map(|a| (&a.curves, is_control(&a.condition)))
        .collect();
    phase_tests(&conditions, &control.curves)
        .into_iter()
        .map(|t| {
            let c = &agents[t.condition].condition;
            TestRow {
                group: c.name.clone(),
                category: c.category,
                phase: t.phase,
                env_steps: t.env_steps,
                values: t.values,
                test: t.test,
            }
        })
        .collect()
}

/// The tests' table declared under `name`.
pub fn tests_decl(name: &'static str) -> TableDecl {
    TableDecl {
        name,
        ..PerformanceTests::decl()
    }
}

/// The tests' table of `rows` under `name`.
pub fn tests_table(name: &str, rows: &[TestRow]) -> Table {
    let mut t = PerformanceTests::default();
    for r in rows {
        t.group.push(r.group.clone());
        t.category.push(r.category.label().to_string());
        t.phase.push(r.phase.to_string());
        t.env_steps.push(r.env_steps);
        t.agents.push(r.values.len() as u64);
        t.median.push(median(&r.values));
        t.mean.push(mean(&r.values));
        t.sd.push(sample_sd(&r.values));
        t.t.push(r.test.map(|c| c.t));
        t.p.push(r.test.map(|c| c.p));
        t.stars.push(r.test.map_or("", |c| c.stars).to_string());
    }
    let mut table = t.into_table();
    table.name = name.to_string();
    table
}

/// The curves of one condition from the paper's first drawn grid point on (§F.1).
pub fn curve<'a>(a: &'a Agents, label: String, colour: RGBColor) -> Curve<'a> {
    let c = &a.curves;
    let from = SKIP_POINTS.min(c.grid.len());
    Curve {
        label,
        colour,
        dashed: is_control(&a.condition),
        x: &c.grid[from..],
        mean: &c.mean[from..],
        sd: &c.std[from..],
    }
}

/// The boxes of one phase: each condition's agents, hatched control, stars from `rows`.
pub fn boxes(agents: &[&Agents], rows: &[TestRow], phase: &str) -> Vec<BoxItem> {
    agents
        .iter()
        .enumerate()
        .filter_map(|(k, a)| {
            let r = rows
                .iter()
                .find(|r| r.phase == phase && r.group == a.condition.name)?;
            Some(BoxItem {
                label: a.condition.name.clone(),
                values: r.values.clone(),
                colour: colour(k),
                hatched: is_control(&a.condition),
                mark: r
                    .test
                    .filter(|c| !c.stars.is_empty())
                    .map(|c| (c.stars.to_string(), effect_colour(c.effect))),
            })
        })
        .collect()
}


/// "** worse" / "n.s." / "—" for a row, as the paper's table words it.
pub fn significance(r: &TestRow) -> String {
    match r.test {
        None if r.group == "Control" => "—".into(),
        None => "untested (fewer than 2 agents)".into(),
        Some(c) if !c.stars.is_empty() => {
            format!(
                "{} {} (p = {:.3})",
                c.stars,
                match c.effect {
                    Effect::Worse => "worse",
                    Effect::Better => "better",
                },
                c.p
            )
        }
        Some(c) => format!("n.s. (p = {:.3})", c.p),
    }
}

fn comparison_html(rows: &[TestRow]) -> String {
    let mut h = String::from(
        "<table class=\"summary\">\n<tr><th>task</th><th>agents</th><th>early median</th>\
         <th>early sig.</th><th>paper early</th><th>late median</th><th>late sig.</th>\
         <th>paper late</th></tr>\n",
    );
    let mut names: Vec<&TestRow> = rows.iter().filter(|r| r.phase == "early").collect();
    names.dedup_by(|a, b| a.group == b.group);
    for e in names {
        let late = rows
            .iter()
            .find(|r| r.phase == "late" && r.group == e.group);
        let paper = PAPER_FIG8.iter().find(|p| p.0 == e.group);
        let cell = |r: Option<&TestRow>| {
            r.map_or(("–".to_string(), "–".to_string()), |r| {
                (format!("{:.0}", median(&r.values)), significance(r))
            })
        };
        let (em, es) = cell(Some(e));
        let (lm, ls) = cell(late);
        h.push_str(&format!(
            "<tr><td>{} {}</td><td>{}</td><td>{em}</td><td>{es}</td><td>{}</td><td>{lm}</td>\
             <td>{ls}</td><td>{}</td></tr>\n",
            e.category.marker(),
            escape(&e.group),
            e.values.len(),
            paper.map_or("–".into(), |p| format!("{} {}", p.1, p.2)),
            paper.map_or("–".into(), |p| format!("{} {}", p.3, p.4)),
        ));
    }
    h.push_str("</table>\n");
    h
}

/// This module's figures (see [`super::FIGURES`]).
pub const FIGURES: &[&Figure] = &[&FIG08];

pub const FIG08: Figure = Figure {
    id: "fig08",
    title: "Fig. 8: auxiliary tasks' effect on performance",
    // 5: `performance_agents`, every agent's early and late value.
    version: 5,
    reads: &[kind::TRAIN],
    size: (1700, HEAD + 3 * ROW),
    summary: fig08_tables,
    drawing: fig08,
};

/// Pixels per row of Fig. 8 and above the rows (title).
const ROW: u32 = 430;
const HEAD: u32 = 44;

fn fig08_tables() -> Vec<TableDecl> {
    vec![tests_decl("performance_tests"), PerformanceAgents::decl()]
}

fn fig08(fig: &Figure, src: &Sources, style: &Style, out: &Path) -> Result<Drawing, FigureError> {
    let all = agents_by_condition(src)?;
    let Some(control) = all.iter().find(|a| is_control(&a.condition)) else {
        return Ok(Drawing::Skipped(
            "no control agents (train aux none) among the inputs".into(),
        ));
    };
    // FW+QP has its own figure (Fig. 15); conditions the paper does not name have no row.
    let task_rows: Vec<(Category, Vec<&Agents>)> =
        [Category::Numerical, Category::Categorical, Category::Reward]
            .into_iter()
            .map(|cat| {
                let row: Vec<&Agents> = std::iter::once(control)
                    .chain(
                        all.iter()
                            .filter(|a| a.condition.category == cat && a.condition.name != "FW+QP"),
                    )
                    .collect();
                (cat, row)
            })
            .filter(|(_, row)| row.len() > 1)
            .collect();
    if task_rows.is_empty() {
        return Ok(Drawing::Skipped(
            "no auxiliary-task agents (train aux other than none) among the inputs".into(),
        ));
    }
    let tasks: Vec<&Agents> = std::iter::once(control)
        .chain(task_rows.iter().flat_map(|(_, r)| r[1..].iter().copied()))
        .collect();
    let rows = test_rows(&tasks, control);
    let (width, height) = style.size((fig.size.0, HEAD + ROW * task_rows.len() as u32));
    let font = style.font(1.0);
    png_and_svg(out, fig.id, |p| {
        render_file!(p, (width, height), |root: &DrawingArea<_, Shift>| {
            draw_fig08(root, &task_rows, &rows, font)
        })
    })?;
    let (early, late) = (
        phase_values(&control.curves, EARLY).map(|v| v.0),
        phase_values(&control.curves, LATE).map(|v| v.0),
    );
    let steps = |s: Option<u64>| s.map_or("–".into(), |s| s.to_string());
    let table = tests_table("performance_tests", &rows);
    let caption = format!(
        "A: each agent's §F.1-smoothed training episode length (max 202) at the first grid \
         point past 2e5 (early, control at {} steps) and past 2.9e6 (late, the paper's \
         \"3e6\", control at {} steps) — box = quartiles, line = median, whiskers to 1.5 IQR, \
         outliers not drawn, control hatched; stars = two-sided Student t-test against \
         control (equal variances, scipy's <code>ttest_ind</code>): * p &lt; 0.05, \
         ** p &lt; 0.01, *** p &lt; 0.001, red = task worse (longer episodes), black = \
         better. B: learning curves, mean ± 1 SD over agents, control dashed. Series are \
         the train param <code>aux</code> (paper names). The paper used 10 agents per \
         condition (batch 1600); its medians (§K.4, read off the figure) beside ours:\n{}\
         <details><summary>all tests</summary>\n{}</details>",
        steps(early),
        steps(late),
        comparison_html(&rows),
        html_table(&table, 3)
    );
    Ok(Drawing::Drawn {
        caption,
        tables: vec![table, agents_table(&all)],
    })
}

fn draw_fig08<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    task_rows: &[(Category, Vec<&Agents>)],
    rows: &[TestRow],
    font: u32,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let e = |err: DrawingAreaErrorKind<DB::ErrorType>| err.to_string();
    root.fill(&WHITE).map_err(e)?;
    let (head, body) = root.split_vertically(HEAD);
    head.draw_text(
        "Auxiliary tasks vs control: A early / late episode length, B learning curves",
        &("sans-serif", font * 3 / 2).into_font().color(&BLACK),
        (12, 10),
    )
    .map_err(e)?;
    let areas = body.split_evenly((task_rows.len().max(1), 1));
    for ((cat, agents), area) in task_rows.iter().zip(&areas) {
        let w = area.dim_in_pixel().0;
        let (boxes_area, curves_area) = area.split_horizontally(w * 56 / 100);
        let (early_area, late_area) = boxes_area.split_horizontally(w * 28 / 100);
        let name = format!("{} {}", cat.marker(), cat.label());
        for (phase, label, a) in [
            ("early", "early (2e5 steps)", &early_area),
            ("late", "late (3e6 steps)", &late_area),
        ] {
            let items = boxes(agents, rows, phase);
            box_panel(
                a,
                &format!("A  {name}: {label}"),
                "episode length (steps)",
                (0.0, 215.0),
                &items,
                font,
            )?;
        }
        let curves: Vec<Curve> = agents
            .iter()
            .enumerate()
            .map(|(k, a)| {
                curve(
                    a,
                    format!("{} (n = {})", a.condition.name, a.curves.per_agent.len()),
                    colour(k),
                )
            })
            .collect();
        line_panel(
            &curves_area,
            &LineAxes {
                title: &format!("B  {name}: learning curves (mean ± 1 SD)"),
                y_desc: "episode length (steps)",
                y_range: (0.0, 205.0),
                legend: SeriesLabelPosition::UpperRight,
            },
            &curves,
            font,
        )?;
    }
    Ok(())
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::pipeline::stage::InputInstance;

    /// A train input of `aux` whose 100 envs finish episodes of `length(step)` every 1000 steps.
    pub(crate) fn train_input(
        dir: &Path,
        id: &str,
        aux: &str,
        length: impl Fn(u64) -> u32,
    ) -> InputInstance {
        let d = dir.join(id);
        std::fs::create_dir_all(&d).unwrap();
        let steps: Vec<u64> = (1..=3_000u64).map(|k| k * 1000).collect();
        let lengths: Vec<u32> = steps.iter().map(|&s| length(s)).collect();
        let n = steps.len();
        Episodes {
            env_step: steps,
            length: lengths,
            ret: vec![1.0; n],
            success: vec![true; n],
        }
        .into_table()
        .write_parquet(&d.join(format!("{}.parquet", Episodes::NAME)))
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

    fn sources(inputs: &[InputInstance]) -> Sources<'_> {
        Sources::standalone(inputs, &FIG08, "seed", 0)
    }

    #[test]
    fn stars_are_red_when_the_task_is_worse_and_black_when_better() {
        assert_eq!(effect_colour(Effect::Worse), RGBColor(210, 0, 0));
        assert_eq!(effect_colour(Effect::Better), BLACK);
    }

    #[test]
    fn fig08_tests_tasks_against_control_and_skips_without_control() {
        let dir = tempfile::tempdir().unwrap();
        let mut inputs: Vec<InputInstance> = (0..3)
            .map(|s| {
                train_input(dir.path(), &format!("fw{s}"), "faced_wall", move |_| {
                    40 + s as u32
                })
            })
            .collect();
        let out = dir.path().join("out0");
        std::fs::create_dir_all(&out).unwrap();
        match FIG08
            .draw(&sources(&inputs), &Style::default(), &out)
            .unwrap()
        {
            Drawing::Skipped(why) => assert!(why.contains("control"), "{why}"),
            Drawing::Drawn { .. } => panic!("drawn without control"),
        }
        for s in 0..3 {
            inputs.push(train_input(
                dir.path(),
                &format!("c{s}"),
                "none",
                move |_| 70 + 2 * s as u32,
            ));
        }
        let out = dir.path().join("out1");
        std::fs::create_dir_all(&out).unwrap();
        let Drawing::Drawn { tables, caption } = FIG08
            .draw(&sources(&inputs), &Style::default(), &out)
            .unwrap()
        else {
            panic!("skipped with control and a task");
        };
        assert!(out.join("fig08.png").is_file() && out.join("fig08.svg").is_file());
        assert!(caption.contains("165 ** worse"), "the paper's FW row");
        let t = &tables[0];
        let (group, phase, stars) = (
            t.strs("group").unwrap(),
            t.strs("phase").unwrap(),
            t.strs("stars").unwrap(),
        );
        let late_fw = (0..t.num_rows())
            .find(|&r| group[r] == "FW" && phase[r] == "late")
            .unwrap();
        // FW 40, 41, 42 vs control 70, 72, 74: t ≈ −24.0 on 4 df, p ≈ 2e-5 → *** better.
        assert_eq!(stars[late_fw], "***");
        assert_eq!(t.u64s("agents").unwrap()[late_fw], 3);
        assert!((t.f64s("median").unwrap()[late_fw] - 41.0).abs() < 1e-9);
    }
}
