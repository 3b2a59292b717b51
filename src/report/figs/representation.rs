//! Figs. 13 and 14: spatial and direction representation scores of the first actor layer, from
//! representation-score inputs: scores per condition and checkpoint (mean ± SD over agents), and
//! the fit of late direct-strategy use on agent score (§I.6, R²).

use crate::pipeline::stage::TableDecl;
use crate::report::figure::{escape, Drawing, Figure, Sources, Style};
use crate::report::FigureError;
use crate::table::ColumnType::{Str, F64, U64};
use crate::table::{Column, Table};
use std::collections::BTreeMap;
use std::path::Path;

pub struct Fig13;

/// Per group and checkpoint: agents and their spatial and direction scores.
struct ScoreRow {
    group: String,
    env_steps: u64,
    spatial: Vec<f64>,
    direction: Vec<f64>,
}

/// `(score, agents, slope, intercept, r²)` of direct-strategy use on agent score (Figs. 13C/14C).
type Fit = (String, u64, f64, f64, f64);

fn sd(v: &[f64]) -> f64 {
    let n = v.len() as f64;
    if v.len() < 2 {
        return f64::NAN;
    }
    let m = v.iter().sum::<f64>() / n;
    (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

fn tables(rows: &[ScoreRow], fits: &[Fit]) -> (Table, Table) {
    let scores = Table::new("representation_scores")
        .with(
            "group",
            Column::Str(rows.iter().map(|r| r.group.clone()).collect()),
        )
        .with(
            "agents",
            Column::U64(rows.iter().map(|r| r.spatial.len() as u64).collect()),
        )
        .with(
            "env_steps",
            Column::U64(rows.iter().map(|r| r.env_steps).collect()),
        )
        .with(
            "spatial_mean",
            Column::F64(rows.iter().map(|r| mean(&r.spatial)).collect()),
        )
        .with(
            "spatial_sd",
            Column::F64(rows.iter().map(|r| sd(&r.spatial)).collect()),
        )
        .with(
            "direction_mean",
            Column::F64(rows.iter().map(|r| mean(&r.direction)).collect()),
        )
        .with(
            "direction_sd",
            Column::F64(rows.iter().map(|r| sd(&r.direction)).collect()),
        );
    let fit = Table::new("representation_vs_direct")
        .with(
            "score",
            Column::Str(fits.iter().map(|f| f.0.clone()).collect()),
        )
        .with("agents", Column::U64(fits.iter().map(|f| f.1).collect()))
        .with("slope", Column::F64(fits.iter().map(|f| f.2).collect()))
        .with("intercept", Column::F64(fits.iter().map(|f| f.3).collect()))
        .with("r2", Column::F64(fits.iter().map(|f| f.4).collect()));
    (scores, fit)
}

impl Figure for Fig13 {
    fn id(&self) -> &'static str {
        "fig13"
    }
    fn title(&self) -> &'static str {
        "Figs. 13 and 14: representation scores"
    }
    fn version(&self) -> u32 {
        1
    }
    fn reads(&self) -> &'static [&'static str] {
        &["representation-score"]
    }
    fn size(&self) -> (u32, u32) {
        (0, 0)
    }
    fn tables(&self) -> Vec<TableDecl> {
        vec![
            TableDecl::new(
                "representation_scores",
                &[
                    ("group", Str),
                    ("agents", U64),
                    ("env_steps", U64),
                    ("spatial_mean", F64),
                    ("spatial_sd", F64),
                    ("direction_mean", F64),
                    ("direction_sd", F64),
                ],
            ),
            TableDecl::new(
                "representation_vs_direct",
                &[
                    ("score", Str),
                    ("agents", U64),
                    ("slope", F64),
                    ("intercept", F64),
                    ("r2", F64),
                ],
            ),
        ]
    }

    /// Agent scores per group and checkpoint (mean ± SD over agents), and the least-squares fit of
    /// each agent's direct-strategy share on its score at the checkpoint nearest `correlate_steps`
    /// (agents without a classify input are left out of the fit).
    fn draw(&self, src: &Sources, _: &Style, _: &Path) -> Result<Drawing, FigureError> {
        let mut by: BTreeMap<(String, u64), (Vec<f64>, Vec<f64>)> = BTreeMap::new();
        let (mut xs, mut xd, mut y) = (vec![], vec![], vec![]);
        for input in src.of("representation-score") {
            let t = input.table("agent").map_err(FigureError::stage)?;
            let err = |e: crate::table::TableError| FigureError::Input {
                input: format!("{}: agent", input.id),
                message: e.to_string(),
            };
            let group = src.group(input, Some(&t));
            let steps = t.u64s("env_steps").map_err(err)?;
            let spatial = t.f64s("spatial_score").map_err(err)?;
            let direction = t.f64s("direction_score").map_err(err)?;
            let direct = t.opt_f64s("direct_fraction").map_err(err)?;
            for k in 0..steps.len() {
                let e = by.entry((group.clone(), steps[k])).or_default();
                e.0.push(spatial[k]);
                e.1.push(direction[k]);
            }
            let nearest = (0..steps.len()).min_by_key(|&k| steps[k].abs_diff(src.correlate_steps));
            if let Some(k) = nearest {
                if let Some(d) = direct[k] {
                    xs.push(spatial[k]);
                    xd.push(direction[k]);
                    y.push(d);
                }
            }
        }
        if by.is_empty() {
            return Ok(Drawing::Skipped(
                "the report has no representation-score inputs".into(),
            ));
        }
        let rows: Vec<ScoreRow> = by
            .into_iter()
            .map(|((group, env_steps), (spatial, direction))| ScoreRow {
                group,
                env_steps,
                spatial,
                direction,
            })
            .collect();
        let fits: Vec<Fit> = [("spatial_score", &xs), ("direction_score", &xd)]
            .into_iter()
            .filter_map(|(name, x)| {
                let (slope, intercept, r2) = crate::analysis::stats::linregress(x, &y)?;
                Some((name.to_string(), y.len() as u64, slope, intercept, r2))
            })
            .collect();
        let mut html = String::from(
            "<p>Agent means over the 16 first-layer units.</p>\n<table class=\"summary\">\n\
             <tr><th>group</th><th>env steps</th><th>agents</th><th>spatial score</th>\
             <th>direction score</th></tr>\n",
        );
        for r in &rows {
            html.push_str(&format!(
                "<tr><td>{}</td><td>{}</td><td>{}</td><td>{:.3}</td><td>{:.3}</td></tr>\n",
                escape(&r.group),
                r.env_steps,
                r.spatial.len(),
                mean(&r.spatial),
                mean(&r.direction)
            ));
        }
        html.push_str("</table>\n");
        for f in &fits {
            html.push_str(&format!(
                "<p>Direct-strategy share vs {} ({} agents, checkpoint nearest {} steps): R² = {:.2} (paper: {}).</p>\n",
                f.0,
                f.1,
                src.correlate_steps,
                f.4,
                if f.0 == "spatial_score" { "0.14" } else { "0.35" }
            ));
        }
        let (scores, fit) = tables(&rows, &fits);
        Ok(Drawing::Drawn {
            caption: html,
            tables: vec![scores, fit],
        })
    }
}
