//! `report`: figures and an HTML index from upstream tables. For now: learning curves of every
//! `train` input (§F.1 smoothing), grouped into one series per value of a train parameter
//! (`group_by`, default `aux`), plus each run's mean episode length over its last 100k steps.

use super::{
    reject_unknown, Canonical, ParamError, ParamValue, Stage, StageContext, StageError, StageOutput,
};
use crate::analysis::curves::{smooth, EpisodeSeries, PAPER_ALPHA, PAPER_SPACING};
use crate::table::{Column, Table};
use std::collections::BTreeMap;

pub struct Report;

const DEFAULT_TITLE: &str = "Learning curves";
const DEFAULT_GROUP: &str = "aux";

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

impl Stage for Report {
    fn kind(&self) -> &'static str {
        "report"
    }

    fn version(&self) -> u32 {
        1
    }

    fn about(&self) -> &'static str {
        "figures and index.html from upstream tables (learning curves of train inputs, grouped by `group_by`)"
    }

    fn input_kinds(&self) -> &'static [&'static str] {
        &[]
    }

    fn resolve(&self, params: &[(String, ParamValue)]) -> Result<Canonical, ParamError> {
        reject_unknown(params, &["title", "group_by"], self.kind())?;
        let get = |k: &str, d: &str| {
            params
                .iter()
                .find(|(n, _)| n == k)
                .map_or(d.to_string(), |(_, v)| v.text())
        };
        let group = get("group_by", DEFAULT_GROUP);
        if !crate::agent::ppo::PpoConfig::KEYS.contains(&group.as_str()) {
            return Err(ParamError {
                param: "group_by".into(),
                message: format!("`{group}` is not a train parameter"),
                hint: Some(format!(
                    "one of: {}",
                    crate::agent::ppo::PpoConfig::KEYS.join(", ")
                )),
            });
        }
        Ok([
            ("title".to_string(), get("title", DEFAULT_TITLE)),
            ("group_by".to_string(), group),
        ]
        .into_iter()
        .collect())
    }

    fn publishes(&self) -> bool {
        true
    }

    fn run(&self, ctx: &mut StageContext) -> Result<StageOutput, StageError> {
        let group_by = &ctx.params["group_by"];
        let mut groups: BTreeMap<String, Vec<EpisodeSeries>> = BTreeMap::new();
        let (mut ids, mut labels, mut finals, mut steps) = (vec![], vec![], vec![], vec![]);
        for input in ctx.inputs.iter().filter(|i| i.kind == "train") {
            let label = input
                .params
                .get(group_by)
                .cloned()
                .unwrap_or_else(|| "all".into());
            let t = input.table("episodes")?;
            let err = |e: crate::table::TableError| StageError(e.to_string());
            let s = t.u64s("env_step").map_err(err)?;
            let l = t.u32s("length").map_err(err)?;
            ids.push(input.id.clone());
            labels.push(label.clone());
            finals.push(crate::agent::run::final_mean_length(&t, 100_000).map_err(err)?);
            steps.push(s.iter().copied().max().unwrap_or(0));
            groups.entry(label).or_default().push(EpisodeSeries {
                steps: s.iter().map(|&x| x as f64).collect(),
                lengths: l.iter().map(|&x| f64::from(x)).collect(),
            });
        }
        if ids.is_empty() {
            return Err(StageError(
                "a report needs at least one train instance among its inputs".into(),
            ));
        }
        let smoothed: Vec<(String, crate::analysis::curves::SmoothedCurves)> = groups
            .iter()
            .map(|(k, v)| {
                (
                    format!("{group_by}={k}"),
                    smooth(v, PAPER_ALPHA, PAPER_SPACING),
                )
            })
            .collect();
        let series: Vec<crate::report::curves::Series> = smoothed
            .iter()
            .map(|(label, curves)| crate::report::curves::Series { label, curves })
            .collect();
        let mut files = Vec::new();
        for ext in ["png", "svg"] {
            let path = ctx.work_dir.join(format!("learning_curves.{ext}"));
            crate::report::curves::render(&series, &ctx.params["title"], &path)
                .map_err(|e| StageError(e.to_string()))?;
            let bytes =
                std::fs::read(&path).map_err(|e| StageError(format!("{}: {e}", path.display())))?;
            files.push((format!("learning_curves.{ext}"), bytes));
        }
        let mut rows = String::new();
        for ((id, label), f) in ids.iter().zip(&labels).zip(&finals) {
            rows.push_str(&format!(
                "<tr><td>{}</td><td>{}</td><td>{f:.1}</td></tr>\n",
                escape(id),
                escape(label)
            ));
        }
        let html = format!(
            "<!doctype html>\n<meta charset=\"utf-8\">\n<title>{title}</title>\n<h1>{title}</h1>\n\
             <img src=\"learning_curves.svg\" alt=\"learning curves\" width=\"900\">\n\
             <h2>Mean episode length over the last 100k steps</h2>\n<table border=\"1\" cellpadding=\"4\">\n\
             <tr><th>instance</th><th>{group}</th><th>length</th></tr>\n{rows}</table>\n",
            title = escape(&ctx.params["title"]),
            group = escape(group_by),
        );
        files.push(("index.html".into(), html.into_bytes()));
        let table = Table::new("final_lengths")
            .with("instance", Column::Str(ids))
            .with("group", Column::Str(labels))
            .with("final_mean_length_100k", Column::F64(finals))
            .with("env_steps", Column::U64(steps));
        Ok(StageOutput {
            tables: vec![table],
            files,
        })
    }
}
