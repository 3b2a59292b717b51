//! Fig. 15: the combined Faced Wall + Quadrant Position task (§K.8) against control, FW and QP.
//! A: learning curves; B: late box plot (first grid point > 2.9e6) with t-test stars against
//! control; C and D: spatial and direction scores of the first actor layer over training
//! (representation-score `agent` table, mean ± 1 SD over agents). Series are the train param `aux`.

use crate::schemas::kind;
use super::performance::{
    agents_by_condition, boxes, curve, is_control, test_rows, tests_decl, tests_table, Agents,
    TestRow,
};
use crate::analysis::curves::{by_condition, over_checkpoints, CheckpointCurve};
use crate::analysis::performance::{compare, phase_values, LATE};
use crate::analysis::stats::median;
use crate::pipeline::stage::TableDecl;
use crate::report::draw::{box_panel, line_panel, Curve, LineAxes};
use crate::report::figure::{escape, html_table, png_and_svg, Drawing, Figure, Sources, Style};
use crate::report::tasks::{colour, condition};
use crate::report::FigureError;
use crate::schemas::representation_score::AgentScores;
use crate::table::Table;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::collections::BTreeMap;
use std::path::Path;

/// The conditions drawn, in order (colours 0–3).
const NAMES: [&str; 4] = ["Control", "FW", "QP", "FW+QP"];

/// Per drawn condition (its index in [`NAMES`]): (spatial, direction) score curves.
type ScoreCurves = BTreeMap<usize, (CheckpointCurve, CheckpointCurve)>;

/// The representation-score inputs' first-layer scores over training by drawn condition (the
/// agent's train param `aux`; agents of other conditions, or without one, are not drawn).
fn scores(src: &Sources) -> Result<ScoreCurves, FigureError> {
    let agents = src.tables::<AgentScores>()?;
    let drawn = agents.iter().filter_map(|a| {
        let name = condition(&a.train_param("aux")?).name;
        let k = NAMES.iter().position(|n| *n == name)?;
        Some((k, &a.rows))
    });
    Ok(by_condition(drawn)
        .into_iter()
        .map(|(k, rows)| {
            let of = |score: fn(&AgentScores) -> &Vec<f64>| {
                let columns: Vec<(&[u64], &[f64])> = rows
                    .iter()
                    .map(|r| (&r.env_steps[..], &score(r)[..]))
                    .collect();
                over_checkpoints(&columns)
            };
            (k, (of(|r| &r.spatial_score), of(|r| &r.direction_score)))
        })
        .collect())
}

/// This module's figures (see [`super::FIGURES`]).
pub const FIGURES: &[&Figure] = &[&FIG15];

pub const FIG15: Figure = Figure {
    id: "fig15",
    title: "Fig. 15: combined Faced Wall + Quadrant Position",
    version: 4,
    reads: &[kind::TRAIN, kind::REPRESENTATION_SCORE],
    size: (1400, 1000),
    summary: fig15_tables,
    drawing: fig15,
};

fn fig15_tables() -> Vec<TableDecl> {
    vec![tests_decl("fwqp_tests")]
}

fn fig15(fig: &Figure, src: &Sources, style: &Style, out: &Path) -> Result<Drawing, FigureError> {
    let all = agents_by_condition(src)?;
    let agents: Vec<&Agents> = NAMES
        .iter()
        .filter_map(|n| all.iter().find(|a| a.condition.name == *n))
        .collect();
    let scores = scores(src)?;
    let has_fwqp = agents.iter().any(|a| a.condition.name == "FW+QP")
        || scores.contains_key(&(NAMES.len() - 1));
    if !has_fwqp {
        return Ok(Drawing::Skipped(
            "no FW+QP agents (train aux faced_wall+quadrant_position or catfacequad) among \
             the inputs"
                .into(),
        ));
    }
    let control = agents.iter().copied().find(|a| is_control(&a.condition));
    let rows = control.map_or_else(Vec::new, |c| {
        test_rows(&agents, c)
            .into_iter()
            .filter(|r| r.phase == "late")
            .collect()
    });
    let (width, height) = style.size(fig.size);
    let font = style.font(1.0);
    png_and_svg(out, fig.id, |p| {
        render_file!(p, (width, height), |root: &DrawingArea<_, Shift>| {
            draw_fig15(root, &agents, &rows, &scores, font)
        })
    })?;
    let table = tests_table("fwqp_tests", &rows);
    let caption = caption(&agents, &rows, &scores, &table);
    Ok(Drawing::Drawn {
        caption,
        tables: vec![table],
    })
}

/// The colour index of a condition in this figure.
fn index(name: &str) -> usize {
    NAMES.iter().position(|n| *n == name).unwrap_or(0)
}

fn caption(
    agents: &[&Agents],
    rows: &[TestRow],
    scores: &ScoreCurves,
    table: &Table,
) -> String {
    let mut h = String::from(
        "A: training episode length (§F.1 smoothing), mean ± 1 SD over agents, control dashed. \
         B: each agent's smoothed length at the first grid point past 2.9e6 (\"3e6\"); box = \
         quartiles, whiskers to 1.5 IQR, outliers not drawn, control hatched; stars = Student \
         t-test against control (red worse, black better). C, D: spatial and direction scores of \
         the first actor layer (agent means over the 16 units), mean ± 1 SD over agents.\n",
    );
    let late = |name: &str| {
        let a = agents.iter().find(|a| a.condition.name == name)?;
        phase_values(&a.curves, LATE).map(|v| v.1)
    };
    h.push_str(
        "<table class=\"summary\">\n<tr><th>condition</th><th>agents</th><th>late median</th>\
         <th>paper</th></tr>\n",
    );
    for (name, paper) in NAMES.iter().zip(["≈75", "≈47", "≈46", "≈44"]) {
        let v = late(name);
        h.push_str(&format!(
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{paper}</td></tr>\n",
            escape(name),
            v.as_ref().map_or(0, Vec::len),
            v.as_ref()
                .map_or("–".into(), |v| format!("{:.0}", median(v)))
        ));
    }
    h.push_str("</table>\n");
    if let Some(fq) = late("FW+QP") {
        for (other, paper) in [("FW", "0.21"), ("QP", "0.12")] {
            if let Some(c) = late(other).and_then(|o| compare(&fq, &o)) {
                h.push_str(&format!(
                    "<p>Late FW+QP vs {other}: t = {:.2}, p = {:.3} (paper: p = {paper}, FW+QP \
                     better but not significant).</p>\n",
                    c.t, c.p
                ));
            }
        }
    }
    let last = |s: &CheckpointCurve| {
        s.mean
            .last()
            .map_or("–".into(), |m| format!("{m:.3} ({} agents)", s.agents))
    };
    h.push_str(
        "<table class=\"summary\">\n<tr><th>condition</th><th>spatial (last checkpoint)</th>\
         <th>paper</th><th>direction (last checkpoint)</th><th>paper</th></tr>\n",
    );
    for (k, (name, (ps, pd))) in NAMES
        .iter()
        .zip([
            ("≈0.425", "≈0.39"),
            ("≈0.51", "≈0.55"),
            ("≈0.56", "≈0.50"),
            ("≈0.56", "≈0.54"),
        ])
        .enumerate()
    {
        let (s, d) = scores
            .get(&k)
            .map_or(("–".into(), "–".into()), |(s, d)| (last(s), last(d)));
        h.push_str(&format!(
            "<tr><td>{}</td><td>{s}</td><td>{ps}</td><td>{d}</td><td>{pd}</td></tr>\n",
            escape(name)
        ));
    }
    h.push_str("</table>\n");
    if rows.is_empty() {
        h.push_str("<p>No control agents: no tests against control.</p>\n");
    }
    h.push_str(&format!(
        "<details><summary>late tests against control</summary>\n{}</details>",
        html_table(table, 3)
    ));
    h
}

fn score_range(curves: &[&CheckpointCurve]) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for s in curves {
        for (m, sd) in s.mean.iter().zip(&s.sd) {
            lo = lo.min(m - sd);
            hi = hi.max(m + sd);
        }
    }
    if !lo.is_finite() || !hi.is_finite() {
        return (0.0, 1.0);
    }
    // Room above for the legend.
    let span = (hi - lo).max(0.05);
    ((lo - 0.1 * span).max(0.0), (hi + 0.6 * span).min(1.0))
}

fn draw_fig15<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    agents: &[&Agents],
    rows: &[TestRow],
    scores: &ScoreCurves,
    font: u32,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let e = |err: DrawingAreaErrorKind<DB::ErrorType>| err.to_string();
    root.fill(&WHITE).map_err(e)?;
    let panels = root.split_evenly((2, 2));
    let curves: Vec<Curve> = agents
        .iter()
        .map(|a| {
            curve(
                a,
                format!("{} (n = {})", a.condition.name, a.curves.per_agent.len()),
                colour(index(&a.condition.name)),
            )
        })
        .collect();
    line_panel(
        &panels[0],
        &LineAxes {
            title: "A  learning curves (mean ± 1 SD)",
            y_desc: "episode length (steps)",
            y_range: (0.0, 205.0),
            legend: SeriesLabelPosition::UpperRight,
        },
        &curves,
        font,
    )?;
    let mut items = boxes(agents, rows, "late");
    for (b, a) in items.iter_mut().zip(agents) {
        b.colour = colour(index(&a.condition.name));
    }
    box_panel(
        &panels[1],
        "B  late (3e6 steps)",
        "episode length (steps)",
        (0.0, 215.0),
        &items,
        font,
    )?;
    for (panel, title, which) in [
        (&panels[2], "C  spatial score", 0),
        (&panels[3], "D  direction score", 1),
    ] {
        let series: Vec<(usize, &CheckpointCurve)> = scores
            .iter()
            .map(|(k, s)| (*k, if which == 0 { &s.0 } else { &s.1 }))
            .collect();
        if series.is_empty() {
            panel
                .draw_text(
                    &format!("{title}: no representation-score inputs"),
                    &("sans-serif", font).into_font().color(&BLACK),
                    (20, 20),
                )
                .map_err(e)?;
            continue;
        }
        let curves: Vec<Curve> = series
            .iter()
            .map(|(k, s)| Curve {
                label: format!("{} (n = {})", NAMES[*k], s.agents),
                colour: colour(*k),
                dashed: *k == 0,
                x: &s.x,
                mean: &s.mean,
                sd: &s.sd,
            })
            .collect();
        let all: Vec<&CheckpointCurve> = series.iter().map(|(_, s)| *s).collect();
        line_panel(
            panel,
            &LineAxes {
                title: &format!("{title} (mean ± 1 SD)"),
                y_desc: if which == 0 {
                    "spatial score"
                } else {
                    "direction score (mean resultant length)"
                },
                y_range: score_range(&all),
                legend: SeriesLabelPosition::UpperLeft,
            },
            &curves,
            font,
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::super::performance::tests::train_input;
    use super::*;
    use crate::pipeline::stage::InputInstance;

    fn rep_input(dir: &Path, id: &str, aux: &str, spatial: f64) -> InputInstance {
        let d = dir.join(id);
        std::fs::create_dir_all(&d).unwrap();
        AgentScores {
            update: vec![0, 1],
            env_steps: vec![100_000, 1_000_000],
            spatial_score: vec![spatial - 0.1, spatial],
            direction_score: vec![0.3, 0.5],
            spatial_info: vec![0.0; 2],
            mvl: vec![0.0; 2],
            direct_fraction: vec![None; 2],
        }
        .into_table()
        .with_meta("param.aux", aux)
        .write_parquet(&d.join(format!("{}.parquet", AgentScores::NAME)))
        .unwrap();
        InputInstance {
            stage: "representation".into(),
            kind: kind::REPRESENTATION_SCORE,
            id: id.into(),
            cell: vec![],
            params: Default::default(),
            key: id.into(),
            dir: d,
        }
    }

    fn draw(inputs: &[InputInstance], out: &Path) -> Drawing {
        std::fs::create_dir_all(out).unwrap();
        let src = Sources::standalone(inputs, &FIG15, "seed", 0);
        FIG15.draw(&src, &Style::default(), out).unwrap()
    }

    #[test]
    fn fig15_needs_fw_qp_and_reads_scores_by_the_agents_aux() {
        let dir = tempfile::tempdir().unwrap();
        let mut inputs: Vec<InputInstance> = (0..2)
            .flat_map(|s| {
                [
                    train_input(dir.path(), &format!("c{s}"), "none", move |_| 70 + s),
                    train_input(dir.path(), &format!("fw{s}"), "faced_wall", move |_| 47 + s),
                ]
            })
            .collect();
        match draw(&inputs, &dir.path().join("o0")) {
            Drawing::Skipped(why) => assert!(why.contains("FW+QP"), "{why}"),
            Drawing::Drawn { .. } => panic!("drawn without FW+QP"),
        }
        for s in 0..2 {
            inputs.push(train_input(
                dir.path(),
                &format!("fq{s}"),
                "catfacequad",
                move |_| 44 + s,
            ));
            inputs.push(rep_input(
                dir.path(),
                &format!("rfq{s}"),
                "faced_wall+quadrant_position",
                0.5 + 0.02 * f64::from(s),
            ));
        }
        let Drawing::Drawn { caption, tables } = draw(&inputs, &dir.path().join("o1")) else {
            panic!("skipped with FW+QP");
        };
        // Both spellings are FW+QP; its last spatial score is the mean of 0.50 and 0.52.
        assert!(caption.contains("0.510 (2 agents)"), "{caption}");
        let t = &tables[0];
        let groups = t.strs("group").unwrap();
        assert_eq!(groups, &vec!["Control", "FW", "FW+QP"]);
        assert!(t.strs("phase").unwrap().iter().all(|p| p == "late"));
        assert!(dir.path().join("o1/fig15.png").is_file());
    }
}
