//! Fig. 15: the combined Faced Wall + Quadrant Position task (§K.8) against control, FW and QP.
//! A: learning curves; B: late box plot (first grid point > 2.9e6) with t-test stars against
//! control; C and D: spatial and direction scores of the first actor layer over training
//! (representation-score `agent` table, mean ± 1 SD over agents). Series are the train param `aux`.

use super::performance::{
    agents_by_condition, boxes, compare, curve, is_control, phase_values, test_rows, tests_decl,
    tests_table, Agents, LATE,
};
use crate::analysis::stats::median;
use crate::pipeline::stage::TableDecl;
use crate::report::draw::{box_panel, line_panel, Curve, LineAxes};
use crate::report::figure::{escape, html_table, png_and_svg, Drawing, Figure, Sources, Style};
use crate::report::tasks::{colour, condition};
use crate::report::FigureError;
use crate::stages::representation_score::RepresentationScore;
use crate::stages::train::Train;
use crate::stages::Kind;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::collections::BTreeMap;
use std::path::Path;

/// The conditions drawn, in order (colours 0–3).
const NAMES: [&str; 4] = ["Control", "FW", "QP", "FW+QP"];

/// One condition's score over checkpoints: env steps, mean and population SD over agents.
#[derive(Default)]
struct Scores {
    agents: usize,
    x: Vec<f64>,
    mean: Vec<f64>,
    sd: Vec<f64>,
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    (
        m,
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n).sqrt(),
    )
}

/// Per drawn condition: (spatial, direction) score curves.
type ScoreCurves = BTreeMap<usize, (Scores, Scores)>;

fn scores(src: &Sources) -> Result<ScoreCurves, FigureError> {
    // Per condition and checkpoint: agents' (spatial, direction) scores.
    type Cells = BTreeMap<u64, (Vec<f64>, Vec<f64>)>;
    let mut by: BTreeMap<usize, (usize, Cells)> = BTreeMap::new();
    for input in src.of("representation-score") {
        let t = input.table("agent").map_err(FigureError::stage)?;
        let Some(aux) = Sources::train_param(input, Some(&t), "aux") else {
            continue;
        };
        let name = condition(&aux).name;
        let Some(k) = NAMES.iter().position(|n| *n == name) else {
            continue;
        };
        let e = |e: crate::table::TableError| FigureError::Input {
            input: format!("{}: agent", input.id),
            message: e.to_string(),
        };
        let steps = t.u64s("env_steps").map_err(e)?;
        let spatial = t.f64s("spatial_score").map_err(e)?;
        let direction = t.f64s("direction_score").map_err(e)?;
        let entry = by.entry(k).or_default();
        entry.0 += 1;
        for r in 0..steps.len() {
            let cell = entry.1.entry(steps[r]).or_default();
            cell.0.push(spatial[r]);
            cell.1.push(direction[r]);
        }
    }
    Ok(by
        .into_iter()
        .map(|(k, (agents, cells))| {
            let (mut s, mut d) = (
                Scores {
                    agents,
                    ..Scores::default()
                },
                Scores {
                    agents,
                    ..Scores::default()
                },
            );
            for (steps, (sp, di)) in cells {
                for (out, v) in [(&mut s, &sp), (&mut d, &di)] {
                    let (m, sd) = mean_sd(v);
                    out.x.push(steps as f64);
                    out.mean.push(m);
                    out.sd.push(sd);
                }
            }
            (k, (s, d))
        })
        .collect())
}

/// This module's figures (see [`super::FIGURES`]).
pub const FIGURES: &[&Figure] = &[&FIG15];

pub const FIG15: Figure = Figure {
    id: "fig15",
    title: "Fig. 15: combined Faced Wall + Quadrant Position",
    version: 4,
    reads: &[Train::KIND, RepresentationScore::KIND],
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
    rows: &[super::performance::TestRow],
    scores: &ScoreCurves,
    table: &crate::table::Table,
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
            if let Some((t, p, _, _)) = late(other).and_then(|o| compare(&fq, &o)) {
                h.push_str(&format!(
                    "<p>Late FW+QP vs {other}: t = {t:.2}, p = {p:.3} (paper: p = {paper}, FW+QP \
                     better but not significant).</p>\n"
                ));
            }
        }
    }
    let last = |s: &Scores| {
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

fn score_range(curves: &[&Scores]) -> (f64, f64) {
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
    rows: &[super::performance::TestRow],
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
        let series: Vec<(usize, &Scores)> = scores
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
        let all: Vec<&Scores> = series.iter().map(|(_, s)| *s).collect();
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
    use crate::table::{Column, Table};

    fn rep_input(dir: &Path, id: &str, aux: &str, spatial: f64) -> InputInstance {
        let d = dir.join(id);
        std::fs::create_dir_all(&d).unwrap();
        Table::new("agent")
            .with("env_steps", Column::U64(vec![100_000, 1_000_000]))
            .with("spatial_score", Column::F64(vec![spatial - 0.1, spatial]))
            .with("direction_score", Column::F64(vec![0.3, 0.5]))
            .with_meta("param.aux", aux)
            .write_parquet(&d.join("agent.parquet"))
            .unwrap();
        InputInstance {
            stage: "representation".into(),
            kind: "representation-score",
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
