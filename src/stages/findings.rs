//! `findings`: the paper's claims (§K.1–§K.9), one row each, judged from the summary tables of the
//! study's report stages (src/analysis/findings.rs has the rules), as a table and as
//! `findings.md` — the page docs/findings.md is a copy of, so no number in it is typed by hand.
//!
//! Which study a report input summarises is read from its `group_by` param: `aux` (the
//! auxiliary-task study, at the batch of its `batch` matrix value, else 1600), `variant` (the maze
//! variants), `batch_size` (the batch-size study) or `width` (the width-64 agents).

use super::{Kind, ParamError, StageContext, StageError, StageOutput, TableDecl};
use crate::analysis::findings::{findings, tally, Evidence, Finding, Study};
use crate::report::tasks::series_label;
use crate::table::{Column, Table};

crate::params_struct! {
    /// What the findings page is called.
    pub struct FindingsParams {
        /// Heading of findings.md.
        pub title: String,
    }
}

impl Default for FindingsParams {
    fn default() -> Self {
        FindingsParams {
            title: "Findings: the paper's claims, claim by claim".into(),
        }
    }
}

pub struct Findings;

/// The report tables the claims read.
const TABLES: [&str; 11] = [
    "final_lengths",
    "aux_losses",
    "performance_tests",
    "strategy_agents",
    "cosine_summary",
    "reward_crossing",
    "representation_scores",
    "representation_vs_direct",
    "fwqp_tests",
    "biology_fractions",
    "strategy_usage",
];

crate::table_schema! {
    /// One row per claim of the paper, as findings.md lists them.
    pub struct FindingsTable = "findings" {
        section: String,
        claim: String,
        paper: String,
        ours: String,
        n: String,
        test: String,
        /// holds, does not hold, or not testable at this n.
        verdict: String,
        note: String,
    }
}

impl Kind for Findings {
    type Params = FindingsParams;
    const KIND: &'static str = "findings";
    /// 2: series named as the paper names them whatever the report table used; TP's zero-target
    /// cosine; FW+QP from Fig. 15's table. 3: a claim that does not hold says its likely reason. 4: the first-checkpoint dip's reason
    /// says where the dip is.
    const VERSION: u32 = 4;
    const ABOUT: &'static str =
        "the paper's claims (§K) judged from the report stages' tables: holds / does not hold / not testable";
    const INPUT_KINDS: &'static [&'static str] = &["report"];
    const PUBLISHES: bool = true;

    fn normalize(p: FindingsParams) -> Result<FindingsParams, ParamError> {
        Ok(p)
    }

    fn outputs() -> Vec<TableDecl> {
        vec![FindingsTable::decl()]
    }

    fn run(
        &self,
        params: &FindingsParams,
        ctx: &mut StageContext,
    ) -> Result<StageOutput, StageError> {
        let mut e = Evidence::default();
        let mut sources = Vec::new();
        for input in ctx.inputs {
            let group_by = input
                .params
                .get("group_by")
                .and_then(|v| v.as_str())
                .unwrap_or("aux");
            let batch = input
                .cell
                .iter()
                .find(|(a, _)| a == "batch")
                .map_or("1600", |(_, v)| v.as_str());
            let slot = match (group_by, batch) {
                ("aux", "1600") => &mut e.aux1600,
                ("aux", "3200") => &mut e.aux3200,
                ("variant", _) => &mut e.variants,
                ("batch_size", _) => &mut e.batches,
                ("width", _) => &mut e.width64,
                _ => {
                    return Err(StageError::new(format!(
                    "{}: a report grouped by `{group_by}` (batch {batch}) is none of the paper's \
                         studies (aux at batch 1600 or 3200, variant, batch_size, width)",
                    input.id
                )))
                }
            };
            if slot.is_some() {
                return Err(StageError::new(format!(
                    "{}: a second report of the same study (grouped by `{group_by}`, batch {batch})",
                    input.id
                )));
            }
            let mut study = Study::default();
            for name in TABLES {
                if input.dir.join(format!("{name}.parquet")).exists() {
                    let mut t = input.table(name)?;
                    paper_names(&mut t, group_by);
                    study.tables.insert(name.to_string(), t);
                }
            }
            *slot = Some(study);
            sources.push((input.id.clone(), input.key.clone()));
        }
        let rows = findings(&e);
        let markdown = page(&params.title, ctx.pipeline, &rows, &sources);
        let col = |f: &dyn Fn(&Finding) -> String| rows.iter().map(f).collect();
        let table = FindingsTable {
            section: col(&|r| r.section.to_string()),
            claim: col(&|r| r.claim.clone()),
            paper: col(&|r| r.paper.clone()),
            ours: col(&|r| r.ours.clone()),
            n: col(&|r| r.n.clone()),
            test: col(&|r| r.test.clone()),
            verdict: col(&|r| r.verdict.label().to_string()),
            note: col(&|r| r.note.clone()),
        }
        .into_table();
        let (h, f, u) = tally(&rows);
        Ok(StageOutput {
            tables: vec![table],
            files: vec![("findings.md".into(), markdown.into_bytes())],
            notes: vec![format!(
                "{} claims: {h} hold, {f} do not hold, {u} not testable",
                rows.len()
            )],
        })
    }
}

/// The report's tables name a series by its raw value (`faced_wall`, `1600`) or by the paper's
/// name (`FW`, `batch_size=1600`); the claims use the paper's, so every `group` becomes that.
fn paper_names(t: &mut Table, group_by: &str) {
    let prefix = format!("{group_by}=");
    for (name, col) in &mut t.columns {
        if let (true, Column::Str(values)) = (name == "group", col) {
            for v in values.iter_mut() {
                if !v.starts_with(&prefix) {
                    *v = series_label(group_by, v);
                }
            }
        }
    }
}

fn cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

/// findings.md: the tally, the rules, then one table row per claim, by section.
fn page(title: &str, pipeline: &str, rows: &[Finding], sources: &[(String, String)]) -> String {
    let (h, f, u) = tally(rows);
    let mut md = format!(
        "# {title}\n\nWritten by the `findings` stage of pipeline `{pipeline}` from its report \
         tables (mwm-pipe {}); do not edit by hand — rerun the pipeline.\n\n\
         **{} claims: {h} hold, {f} do not hold, {u} not testable at this n.**\n\n\
         Rules (src/analysis/findings.rs): a level read off the paper's plots is widened by its \
         read-out tolerance (±5 steps, ±0.02 for scores, ±0.05 for strategy shares, ±0.01 for \
         cosines, 10 % for losses) and holds when it meets the 95 % Student-t interval of our mean \
         over agents; a significant difference (two-sided Student t-test, p < 0.05, as §F.1) holds \
         when ours is significant in the paper's direction, and is not testable when ours is not \
         significant; a claimed absence of difference holds when ours is not significant either \
         (weak evidence at small n). Orders and signs the paper states without a test are judged on \
         the means, and the row says so. n counts agents (batches for cosines).\n",
        env!("CARGO_PKG_VERSION"),
        rows.len(),
    );
    let mut section = "";
    for r in rows {
        if r.section != section {
            section = r.section;
            md.push_str(&format!(
                "\n## §{section}\n\n| claim | paper | ours | n | test | verdict | note |\n|---|---|---|---|---|---|---|\n"
            ));
        }
        md.push_str(&format!(
            "| {} | {} | {} | {} | {} | **{}** | {} |\n",
            cell(&r.claim),
            cell(&r.paper),
            cell(&r.ours),
            cell(&r.n),
            cell(&r.test),
            r.verdict.label(),
            cell(&r.note)
        ));
    }
    md.push_str("\n## Inputs\n\n");
    for (id, key) in sources {
        md.push_str(&format!("- `{id}` `{key}`\n"));
    }
    md
}
