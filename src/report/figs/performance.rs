//! Fig. 8: performance of each auxiliary task against control (§F.1, §K.4). A: box plots of the
//! agents' smoothed episode length early (first grid point > 2e5) and late (first grid point >
//! 2.9e6, the paper's "3e6") with Student t-test stars; B: learning curves. One row per task
//! category (■ numerical, × categorical, ▲ reward), each with the control. Series are the train
//! param `aux` (paper names), whatever the report's `group_by`.

use crate::analysis::curves::{smooth, EpisodeSeries, SmoothedCurves, PAPER_ALPHA, PAPER_SPACING};
use crate::analysis::stats::{mean, median, sample_sd, ttest_ind};
use crate::pipeline::stage::TableDecl;
use crate::report::curves::SKIP_POINTS;
use crate::report::draw::{box_panel, line_panel, BoxItem, Curve, LineAxes};
use crate::report::figure::{escape, html_table, png_and_svg, Drawing, Figure, Sources, Style};
use crate::report::tasks::{colour, condition, Category, Condition};
use crate::report::FigureError;
use crate::stages::train::Train;
use crate::stages::Kind;
use crate::table::ColumnType::{OptF64, Str, F64, U64};
use crate::table::{Column, Table};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::collections::BTreeMap;
use std::path::Path;

/// "Early": the first grid point past this many env steps.
pub const EARLY: f64 = 2e5;
/// "Late" (labelled 3e6): the first grid point past this many env steps.
pub const LATE: f64 = 2.9e6;
/// Significance colours: the task is worse (longer episodes) / better than control.
pub const WORSE: RGBColor = RGBColor(210, 0, 0);
pub const BETTER: RGBColor = BLACK;

/// One condition's agents: their episodes and §F.1-smoothed curves.
pub struct Agents {
    pub condition: Condition,
    pub curves: SmoothedCurves,
}

/// The train inputs' agents by condition (train param `aux`, paper names), in paper order.
pub fn agents_by_condition(src: &Sources) -> Result<Vec<Agents>, FigureError> {
    let mut by: BTreeMap<Condition, Vec<EpisodeSeries>> = BTreeMap::new();
    for input in src.of("train") {
        let aux = Sources::train_param(input, None, "aux").unwrap_or_else(|| "none".into());
        let t = input.table("episodes").map_err(FigureError::stage)?;
        let e = |e: crate::table::TableError| FigureError::Input {
            input: format!("{}: episodes", input.id),
            message: e.to_string(),
        };
        let steps = t.u64s("env_step").map_err(e)?;
        let lengths = t.u32s("length").map_err(e)?;
        by.entry(condition(&aux)).or_default().push(EpisodeSeries {
            steps: steps.iter().map(|&x| x as f64).collect(),
            lengths: lengths.iter().map(|&x| f64::from(x)).collect(),
        });
    }
    Ok(by
        .into_iter()
        .map(|(condition, series)| Agents {
            curves: smooth(&series, PAPER_ALPHA, PAPER_SPACING),
            condition,
        })
        .collect())
}

/// Whether a condition is the control (no auxiliary task).
pub fn is_control(c: &Condition) -> bool {
    c.name == "Control"
}

/// The agents' smoothed values at the first grid point past `after`: `(env steps, values)`.
pub fn phase_values(curves: &SmoothedCurves, after: f64) -> Option<(u64, Vec<f64>)> {
    let k = curves.grid.iter().position(|&x| x > after)?;
    Some((
        curves.grid[k].round() as u64,
        curves.per_agent.iter().map(|a| a[k]).collect(),
    ))
}

/// `*` p < 0.05, `**` p < 0.01, `***` p < 0.001, else empty.
pub fn stars(p: f64) -> &'static str {
    if p < 0.001 {
        "***"
    } else if p < 0.01 {
        "**"
    } else if p < 0.05 {
        "*"
    } else {
        ""
    }
}

/// A task against control: `(t, p, stars, colour)`, red when the task's mean length is larger.
pub fn compare(task: &[f64], control: &[f64]) -> Option<(f64, f64, &'static str, RGBColor)> {
    let (t, p) = ttest_ind(task, control)?;
    let colour = if mean(task) > mean(control) {
        WORSE
    } else {
        BETTER
    };
    Some((t, p, stars(p), colour))
}

/// One row of `performance_tests`.
pub struct TestRow {
    pub group: String,
    pub category: Category,
    pub phase: &'static str,
    pub env_steps: u64,
    pub values: Vec<f64>,
    /// `(t, p, stars, colour)` against control (None for control, or when untestable).
    pub test: Option<(f64, f64, &'static str, RGBColor)>,
}

/// The early and late rows of every condition in `agents` against `control`.
pub fn test_rows(agents: &[&Agents], control: &Agents) -> Vec<TestRow> {
    let mut rows = Vec::new();
    for (phase, after) in [("early", EARLY), ("late", LATE)] {
        let reference = phase_values(&control.curves, after);
        for a in agents {
            let Some((env_steps, values)) = phase_values(&a.curves, after) else {
                continue;
            };
            let test = match &reference {
                Some((_, c)) if !is_control(&a.condition) => compare(&values, c),
                _ => None,
            };
            rows.push(TestRow {
                group: a.condition.name.clone(),
                category: a.condition.category,
                phase,
                env_steps,
                values,
                test,
            });
        }
    }
    rows
}

pub fn tests_decl(name: &'static str) -> TableDecl {
    TableDecl::new(
        name,
        &[
            ("group", Str),
            ("category", Str),
            ("phase", Str),
            ("env_steps", U64),
            ("agents", U64),
            ("median", F64),
            ("mean", F64),
            ("sd", F64),
            ("t", OptF64),
            ("p", OptF64),
            ("stars", Str),
        ],
    )
}

pub fn tests_table(name: &str, rows: &[TestRow]) -> Table {
    let col_s = |f: &dyn Fn(&TestRow) -> String| Column::Str(rows.iter().map(f).collect());
    let col_f = |f: &dyn Fn(&TestRow) -> f64| Column::F64(rows.iter().map(f).collect());
    Table::new(name)
        .with("group", col_s(&|r| r.group.clone()))
        .with("category", col_s(&|r| r.category.label().to_string()))
        .with("phase", col_s(&|r| r.phase.to_string()))
        .with(
            "env_steps",
            Column::U64(rows.iter().map(|r| r.env_steps).collect()),
        )
        .with(
            "agents",
            Column::U64(rows.iter().map(|r| r.values.len() as u64).collect()),
        )
        .with("median", col_f(&|r| median(&r.values)))
        .with("mean", col_f(&|r| mean(&r.values)))
        .with("sd", col_f(&|r| sample_sd(&r.values)))
        .with(
            "t",
            Column::OptF64(rows.iter().map(|r| r.test.map(|t| t.0)).collect()),
        )
        .with(
            "p",
            Column::OptF64(rows.iter().map(|r| r.test.map(|t| t.1)).collect()),
        )
        .with("stars", col_s(&|r| r.test.map_or("", |t| t.2).to_string()))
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
                    .filter(|t| !t.2.is_empty())
                    .map(|t| (t.2.to_string(), t.3)),
            })
        })
        .collect()
}

/// §K.4: (task, early median, early significance, late median, late significance).
const PAPER: [(&str, &str, &str, &str, &str); 13] = [
    ("Control", "103", "—", "70", "—"),
    ("AD (E)", "115", "n.s.", "44", "*** better"),
    ("AD (N)", "125", "n.s.", "60", "n.s."),
    ("AD (N/E)", "118", "n.s.", "60", "n.s."),
    ("GD", "107", "n.s.", "62", "n.s."),
    ("TP", "110", "n.s.", "73", "n.s."),
    ("LR (E)", "130", "n.s.", "48", "n.s."),
    ("LR (N)", "168", "*** worse", "45", "** better"),
    ("LR (N/E)", "165", "** worse", "45", "** better"),
    ("QP", "185", "*** worse", "47", "** better"),
    ("FW", "165", "** worse", "47", "** better"),
    ("RD", "127", "n.s.", "68", "n.s."),
    ("RE", "85", "* better", "65", "n.s."),
];

/// "** worse" / "n.s." / "—" for a row, as the paper's table words it.
pub fn significance(r: &TestRow) -> String {
    match r.test {
        None if r.group == "Control" => "—".into(),
        None => "untested (fewer than 2 agents)".into(),
        Some((_, p, s, c)) if !s.is_empty() => {
            format!(
                "{s} {} (p = {p:.3})",
                if c == WORSE { "worse" } else { "better" }
            )
        }
        Some((_, p, _, _)) => format!("n.s. (p = {p:.3})"),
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
        let paper = PAPER.iter().find(|p| p.0 == e.group);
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
    version: 4,
    reads: &[Train::KIND],
    size: (1700, HEAD + 3 * ROW),
    summary: fig08_tables,
    drawing: fig08,
};

/// Pixels per row of Fig. 8 and above the rows (title).
const ROW: u32 = 430;
const HEAD: u32 = 44;

fn fig08_tables() -> Vec<TableDecl> {
    vec![tests_decl("performance_tests")]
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
        tables: vec![table],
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
        Table::new("episodes")
            .with("env_step", Column::U64(steps))
            .with("length", Column::U32(lengths))
            .with("return", Column::F64(vec![1.0; n]))
            .with("success", Column::Bool(vec![true; n]))
            .write_parquet(&d.join("episodes.parquet"))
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

    fn sources(inputs: &[InputInstance]) -> Sources<'_> {
        Sources::standalone(inputs, &FIG08, "seed", 0)
    }

    #[test]
    fn stars_and_colours_follow_p_and_the_sign_of_the_difference() {
        assert_eq!(
            [0.0009, 0.001, 0.009, 0.04, 0.05].map(stars),
            ["***", "**", "**", "*", ""]
        );
        // Task lengths 44, 47.5, 41.2 vs control 70.1 … 68.8: scipy p = 2.124e-05, shorter = better.
        let (task, control) = (
            [44.0, 47.5, 41.2],
            [70.1, 66.3, 72.8, 69.0, 75.4, 61.9, 68.8],
        );
        let (_, p, s, c) = compare(&task, &control).unwrap();
        assert!((p - 2.124492251755919e-05).abs() < 1e-10);
        assert_eq!((s, c), ("***", BETTER));
        let (_, _, s, c) = compare(&control, &task).unwrap();
        assert_eq!((s, c), ("***", WORSE));
    }

    #[test]
    fn early_and_late_are_the_first_grid_points_past_2e5_and_2_9e6() {
        let dir = tempfile::tempdir().unwrap();
        // Every agent's length is a step function of the env step, so the smoothed value at a
        // grid point tells which side of a jump it lies on.
        let inputs = vec![train_input(dir.path(), "a", "none", |_| 100)];
        let agents = agents_by_condition(&sources(&inputs)).unwrap();
        let c = &agents[0].curves;
        // Grid from the first episode (1000) in steps of 200: 1000, 1200, …
        let (early, _) = phase_values(c, EARLY).unwrap();
        let (late, _) = phase_values(c, LATE).unwrap();
        assert_eq!((early, late), (200_200, 2_900_200));
        assert!(c.grid[c.grid.iter().position(|&x| x > EARLY).unwrap() - 1] <= EARLY);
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
