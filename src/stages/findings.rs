//! `findings`: the paper's claims (§K.1–§K.9), one row each, judged from the per-agent tables of
//! the study's report stages (src/analysis/findings.rs has the claims, src/analysis/verdict.rs the
//! rules), as a table, as `findings.md` (the page docs/findings.md is a copy of, so no number in it
//! is typed by hand) and as `index.html`, which the pipeline's combined report page shows.
//!
//! Which study a report input summarises is read from its `group_by` param: `aux` (the
//! auxiliary-task study, at the batch of its `batch` matrix value, else 1600), `variant` (the maze
//! variants), `batch_size` (the batch-size study) or `width` (the width-64 agents).
//!
//! A table a claim needs is read through its schema (crate::schemas::report): when the figure that
//! makes it was drawn, a missing table, a missing or retyped column is an error of this stage
//! naming the report, the table and the column — never a quiet "no data". A figure the report did
//! not draw (its inputs are not in the pipeline) makes its claims "no data", with the report's
//! reason, outside the tally.

use crate::schemas::kind;
use super::{Calibration, Kind, ParamError, StageContext, StageError, StageOutput, TableDecl};
use crate::analysis::findings::{findings, tally, Evidence, Finding, Source, Study, StudyId};
use crate::analysis::verdict::Verdict;
use crate::pipeline::stage::InputInstance;
use crate::report::tasks::series_label;
use crate::schemas::report::{
    AuxLossAgents, CosineAgents, CurveAgents, FigureIndex, PerformanceAgents,
    RepresentationAgents, RewardAgents, RewardCrossing, RewardRunningMean, StrategyAgents,
};
use crate::table::{Column, Contract, Table, TableError};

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

crate::table_schema! {
    /// One row per claim of the paper, as findings.md lists them.
    pub struct FindingsTable = "findings" {
        section: String,
        claim: String,
        /// text, figure, or beyond the paper.
        source: String,
        /// The quoted text or the figure read off.
        quote: String,
        /// The study (report) the row reads, and the figure of that report.
        study: String,
        figure: String,
        paper: String,
        ours: String,
        n: String,
        test: String,
        /// confirmed, consistent, inconclusive, contradicted, or no data.
        verdict: String,
        note: String,
        /// Whether the tally counts the row (a paper claim, once, with data).
        counted: bool,
        /// The row that measures the same agents and is counted instead (empty if none).
        same_as: String,
        /// Why the row is contradicted or inconclusive, where this project measured it.
        cause: String,
        /// The cause lies in this project's own code or defaults.
        cause_ours: bool,
    }
}

impl Kind for Findings {
    type Params = FindingsParams;
    const KIND: &'static str = kind::FINDINGS;
    /// 2: series named as the paper names them whatever the report table used; TP's zero-target
    /// cosine; FW+QP from Fig. 15's table. 3: a claim that does not hold says its likely reason.
    /// 4: the first-checkpoint dip's reason says where the dip is. 5: four verdicts that can fail
    /// (confirmed / consistent / inconclusive / contradicted) from per-agent tables, provenance
    /// of every row, each claim counted once, the claims the text makes, an HTML page. 6: a
    /// contradicted row with no measured cause says so; rows link only to figures the report drew.
    /// 7: Fig. 12's rows with intervals over agents. 8: a strategy row's cause says what the
    /// classifier's calls on unseen agents can account for (its corner-test recall, labelled /
    /// called per class), and 1 Wall Color's corner tests point at GUIDE.md's wall rule.
    const VERSION: u32 = 8;
    const ABOUT: &'static str =
        "the paper's claims (§K) judged from the report stages' tables: confirmed / consistent / inconclusive / contradicted";
    const INPUT_KINDS: &'static [&'static str] = &["report"];
    const PUBLISHES: bool = true;

    fn normalize(p: FindingsParams) -> Result<FindingsParams, ParamError> {
        Ok(p)
    }

    /// An instance costs about 20,000 env steps of width-16 training: the ratio of medians over
    /// the full study's store on a 2-core AMD EPYC (9 instances: 0.29 s against 1.62e-5 s per
    /// step, ≈ 17,900 steps; 2026-12-24).
    fn calibrate(_params: &Self::Params) -> Result<Calibration, StageError> {
        Ok(Calibration::Relative {
            kind: kind::TRAIN,
            units: 20_000.0,
        })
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
        let mut links: Vec<Link> = Vec::new();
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
            let (id, slot) = match (group_by, batch) {
                ("aux", "1600") => (StudyId::Aux1600, &mut e.aux1600),
                ("aux", "3200") => (StudyId::Aux3200, &mut e.aux3200),
                ("variant", _) => (StudyId::Variants, &mut e.variants),
                ("batch_size", _) => (StudyId::Batches, &mut e.batches),
                ("width", _) => (StudyId::Width64, &mut e.width64),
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
            let (study, drawn) = read_study(input, group_by)?;
            *slot = Some(study);
            sources.push((input.id.clone(), input.key.clone()));
            links.push(Link {
                study: id,
                folder: published_folder(input),
                drawn,
            });
        }
        let rows = findings(&e);
        let markdown = page(&params.title, ctx.pipeline, &rows, &sources);
        let html = html_page(&params.title, ctx.pipeline, &rows, &links);
        let col = |f: &dyn Fn(&Finding) -> String| rows.iter().map(f).collect();
        let table = FindingsTable {
            section: col(&|r| r.section.to_string()),
            claim: col(&|r| r.claim.clone()),
            source: col(&|r| r.source.kind().to_string()),
            quote: col(&|r| r.source.detail().to_string()),
            study: col(&|r| r.study.label().to_string()),
            figure: col(&|r| r.figure.to_string()),
            paper: col(&|r| r.paper.clone()),
            ours: col(&|r| r.ours.clone()),
            n: col(&|r| r.n.clone()),
            test: col(&|r| r.test.clone()),
            verdict: col(&|r| r.verdict.label().to_string()),
            note: col(&|r| r.note.clone()),
            counted: rows.iter().map(Finding::counted).collect(),
            same_as: col(&|r| r.same_as.clone().unwrap_or_default()),
            cause: col(&|r| r.cause.as_ref().map_or(String::new(), |c| c.text.clone())),
            cause_ours: rows
                .iter()
                .map(|r| r.cause.as_ref().is_some_and(|c| c.ours))
                .collect(),
        }
        .into_table();
        Ok(StageOutput {
            tables: vec![table],
            files: vec![
                ("findings.md".into(), markdown.into_bytes()),
                ("index.html".into(), html.into_bytes()),
            ],
            notes: vec![tally_line(&rows)],
        })
    }
}

/// Where the pipeline publishes a report input's page, relative to the pipeline's report folder
/// (`report/batch=1600`): the findings page links each row to its figure there.
fn published_folder(input: &InputInstance) -> String {
    if input.cell.is_empty() {
        input.stage.clone()
    } else {
        let cell: Vec<String> = input.cell.iter().map(|(a, v)| format!("{a}={v}")).collect();
        format!("{}/{}", input.stage, cell.join(","))
    }
}

/// Where a study's report is published and which of its figures it drew (the rows link there).
struct Link {
    study: StudyId,
    folder: String,
    drawn: Vec<String>,
}

/// One report's tables, each read through its schema when the figure that makes it was drawn,
/// and the figures it drew.
fn read_study(input: &InputInstance, group_by: &str) -> Result<(Study, Vec<String>), StageError> {
    let index = FigureIndex::from_table(&input.read_table::<FigureIndex>()?)
        .map_err(|e| schema_error(input, e))?;
    let drawn = (0..index.figure.len())
        .filter(|&k| index.status[k] == "drawn")
        .map(|k| index.figure[k].clone())
        .collect();
    let report = ReportTables {
        input,
        index,
        group_by,
    };
    let study = Study {
        curve_agents: report.of::<CurveAgents>("fig04")?,
        aux_loss_agents: report.of::<AuxLossAgents>("fig07")?,
        performance_agents: report.of::<PerformanceAgents>("fig08")?,
        strategy_agents: report.of::<StrategyAgents>("fig05")?,
        cosine_agents: report.of::<CosineAgents>("fig11")?,
        reward_running_mean: report.of::<RewardRunningMean>("fig12")?,
        reward_crossing: report.of::<RewardCrossing>("fig12")?,
        reward_agents: report.of::<RewardAgents>("fig12")?,
        representation_agents: report.of::<RepresentationAgents>("fig13")?,
    };
    Ok((study, drawn))
}

/// A report input with its index of figures: which of the tables the claims need it holds.
struct ReportTables<'a> {
    input: &'a InputInstance,
    index: FigureIndex,
    group_by: &'a str,
}

impl ReportTables<'_> {
    /// Table `T` of `figure`, its groups under the paper's names; when the figure was not drawn,
    /// why (its claims are "no data"). A drawn figure's table that is missing or does not read as
    /// `T` is an error: the entry is from another version or damaged.
    fn of<T: Contract>(&self, figure: &str) -> Result<Result<T, String>, StageError> {
        let (input, index) = (self.input, &self.index);
        let Some(k) = index.figure.iter().position(|f| f == figure) else {
            return Ok(Err(format!("{} has no {figure}", input.id)));
        };
        if index.status[k] != "drawn" {
            return Ok(Err(format!(
                "{figure} of {} was not drawn: {}",
                input.id, index.note[k]
            )));
        }
        if !input.has::<T>() {
            return Err(StageError::new(format!(
                "{}: {figure} was drawn but its table `{}` is missing — the report entry is \
                 from another version or damaged: rerun the report stage (`mwm-pipe run … --force \
                 report`)",
                input.id,
                T::NAME
            )));
        }
        let mut t = input.read_table::<T>()?;
        paper_names(&mut t, self.group_by);
        T::from_table(&t).map(Ok).map_err(|e| schema_error(input, e))
    }
}

fn schema_error(input: &InputInstance, e: TableError) -> StageError {
    StageError::new(format!(
        "{}: {e} — the findings read this report table through its schema \
         (src/schemas/report.rs); a report of another version needs rerunning",
        input.id
    ))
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

/// "12 confirmed, 3 consistent, …" of one provenance kind.
fn counts(rows: &[Finding], kind: &str) -> String {
    let t = tally(rows, kind);
    let n: usize = t.values().sum();
    let parts: Vec<String> = Verdict::ALL
        .iter()
        .filter(|v| **v != Verdict::NoData)
        .map(|v| format!("{} {}", t.get(v).copied().unwrap_or(0), v.label()))
        .collect();
    format!("{n} {kind} claims: {}", parts.join(", "))
}

fn tally_line(rows: &[Finding]) -> String {
    let no_data = rows
        .iter()
        .filter(|r| r.verdict == Verdict::NoData && !matches!(r.source, Source::Beyond(_)))
        .count();
    let beyond = rows
        .iter()
        .filter(|r| matches!(r.source, Source::Beyond(_)))
        .count();
    let repeats = rows.iter().filter(|r| r.same_as.is_some()).count();
    format!(
        "{}; {}; not counted: {no_data} without data in this pipeline, {repeats} repeat{} of a counted row, {beyond} beyond the paper",
        counts(rows, "text"),
        counts(rows, "figure"),
        if repeats == 1 { "" } else { "s" }
    )
}

const RULES: &str = "Rules (src/analysis/verdict.rs). **Levels** (a value read off a figure): the \
paper's value ± its read-out tolerance (±5 steps, ±0.02 for scores, ±0.05 for strategy shares, \
±0.01 for cosines, 10 % for losses) is a band; our 95 % Student-t interval over agents (for shares \
kept within [0, 1] and at least as wide as the Wilson interval of the pooled episodes) inside the \
band → confirmed (two one-sided tests), disjoint from it → contradicted, wider than the band → inconclusive, otherwise consistent. \
**Differences** (\"better **\"): the effect in the paper's direction with its 95 % Student-t \
interval (§F.1's test; our stars beside the paper's); lower bound above 0 → confirmed, upper bound \
below the margin δ → contradicted (no effect the paper's figure would show, or the opposite one), \
otherwise consistent if our estimate points the paper's way, else inconclusive. **No difference** \
(\"n.s.\"): equivalence within ±δ (TOST) → confirmed, a significant difference → contradicted, \
otherwise consistent if the test had ≥ 80 % power at δ, else inconclusive (each row prints the \
power and the minimum detectable effect). **Orders** (\"categorical > numerical > control\"): the \
share of 2,000 bootstrap resamples over agents in which the order holds: ≥ 95 % → confirmed, ≤ 5 % \
→ contradicted, else consistent if it holds on our means, inconclusive if not. The margin δ is \
twice the read-out tolerance (10 steps, 0.04 for scores, 0.10 for shares, 0.02 for cosines, 0.2 \
for reward cosines). n counts agents. Each claim is counted once: a row that re-measures another \
row's agents says so and is left out of the tally, as are the comparisons beyond the paper and the \
claims whose study this pipeline does not run.";

/// findings.md: the tally, the causes in our own code, the rules, then one table row per claim by
/// section, and the comparisons beyond the paper.
fn page(title: &str, pipeline: &str, rows: &[Finding], sources: &[(String, String)]) -> String {
    let mut md = format!(
        "# {title}\n\nWritten by the `findings` stage of pipeline `{pipeline}` from its report \
         tables (mwm-pipe {}); do not edit by hand — rerun the pipeline.\n\n\
         **{}.**\n\n**{}.**\n\n{}\n\n",
        env!("CARGO_PKG_VERSION"),
        counts(rows, "text"),
        counts(rows, "figure"),
        tally_line(rows)
            .split("; ")
            .last()
            .map(|s| format!("Not counted: {}.", s.trim_start_matches("not counted: ")))
            .unwrap_or_default(),
    );
    let ours = own_causes(rows);
    if !ours.is_empty() {
        md.push_str("## Where our own code is the measured cause\n\nContradicted or inconclusive rows whose measured cause lies in this project's code or defaults — the next fidelity work:\n\n");
        for (cause, claims) in &ours {
            md.push_str(&format!("- {cause} ({} rows: {})\n", claims.len(), claims.join("; ")));
        }
        md.push('\n');
    }
    md.push_str(RULES);
    md.push('\n');
    let head = "| claim | source | paper | ours | n | test | verdict | note |\n|---|---|---|---|---|---|---|---|\n";
    let line = |r: &Finding| {
        let mut note = r.note.clone();
        if let Some(s) = &r.same_as {
            note = join(&note, &format!("not counted: {s}"));
        }
        if let Some(c) = &r.cause {
            note = join(&note, &format!("cause: {}", c.text));
        }
        format!(
            "| {} | {}: {} | {} | {} | {} | {} | **{}** | {} |\n",
            cell(&r.claim),
            r.source.kind(),
            cell(r.source.detail()),
            cell(&r.paper),
            cell(&r.ours),
            cell(&r.n),
            cell(&r.test),
            r.verdict.label(),
            cell(&note)
        )
    };
    let mut section = "";
    for r in rows.iter().filter(|r| !matches!(r.source, Source::Beyond(_))) {
        if r.section != section {
            section = r.section;
            md.push_str(&format!("\n## §{section}\n\n{head}"));
        }
        md.push_str(&line(r));
    }
    let beyond: Vec<&Finding> = rows
        .iter()
        .filter(|r| matches!(r.source, Source::Beyond(_)))
        .collect();
    if !beyond.is_empty() {
        md.push_str(&format!(
            "\n## Beyond the paper (not in the tally)\n\n{head}"
        ));
        for r in beyond {
            md.push_str(&line(r));
        }
    }
    md.push_str("\n## Inputs\n\n");
    for (id, key) in sources {
        md.push_str(&format!("- `{id}` `{key}`\n"));
    }
    md
}

fn join(a: &str, b: &str) -> String {
    if a.is_empty() {
        b.to_string()
    } else {
        format!("{a}; {b}")
    }
}

/// The causes in our own code of contradicted or inconclusive rows, each with its rows' claims.
fn own_causes(rows: &[Finding]) -> Vec<(String, Vec<String>)> {
    let mut out: Vec<(String, Vec<String>)> = Vec::new();
    for r in rows.iter().filter(|r| r.counted()) {
        let Some(c) = r.cause.as_ref().filter(|c| c.ours) else {
            continue;
        };
        let claim = format!("§{} {}", r.section, r.claim);
        match out.iter_mut().find(|(t, _)| *t == c.text) {
            Some((_, v)) => v.push(claim),
            None => out.push((c.text.clone(), vec![claim])),
        }
    }
    out
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The findings as an HTML page: the tally, the causes in our code, the rules, and one table
/// with verdict colours, filters by verdict and section, and each claim linked to the figure
/// (in its report's published page) it reads.
fn html_page(title: &str, pipeline: &str, rows: &[Finding], links: &[Link]) -> String {
    let mut h = format!(
        "<!doctype html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{t}</title>\n<style>\
body{{font-family:sans-serif;margin:1.5em;max-width:110em}}table{{border-collapse:collapse;font-size:0.85em}}\
td,th{{border:1px solid #ccc;padding:0.25em 0.4em;vertical-align:top}}th{{background:#f3f3f3}}\
td.v{{font-weight:bold;white-space:nowrap}}.confirmed{{background:#d7f0d2}}.consistent{{background:#eef6d8}}\
.inconclusive{{background:#f2f2f2}}.contradicted{{background:#f7d4d0}}.no-data{{background:#fff;color:#888}}\
.filters label{{margin-right:1em}}</style>\n</head>\n<body>\n<h1>{t}</h1>\n\
<p>Written by the <code>findings</code> stage of pipeline <code>{p}</code> (mwm-pipe {v}) from its report tables; \
<a href=\"findings.md\">findings.md</a> holds the same rows.</p>\n<p><strong>{text}.</strong><br><strong>{fig}.</strong><br>{rest}</p>\n",
        t = escape(title),
        p = escape(pipeline),
        v = env!("CARGO_PKG_VERSION"),
        text = escape(&counts(rows, "text")),
        fig = escape(&counts(rows, "figure")),
        rest = escape(tally_line(rows).split("; ").last().unwrap_or_default()),
    );
    let ours = own_causes(rows);
    if !ours.is_empty() {
        h.push_str("<h2>Where our own code is the measured cause</h2>\n<ul>\n");
        for (cause, claims) in &ours {
            h.push_str(&format!(
                "<li>{} <em>({} rows: {})</em></li>\n",
                escape(cause),
                claims.len(),
                escape(&claims.join("; "))
            ));
        }
        h.push_str("</ul>\n");
    }
    h.push_str(&format!(
        "<details><summary>Rules</summary><p>{}</p></details>\n",
        escape(&RULES.replace("**", ""))
    ));
    let mut sections: Vec<&str> = rows.iter().map(|r| r.section).collect();
    sections.dedup();
    h.push_str("<p class=\"filters\">Show: ");
    for v in Verdict::ALL {
        let c = v.label().replace(' ', "-");
        h.push_str(&format!(
            "<label><input type=\"checkbox\" class=\"fv\" value=\"{c}\" checked> <span class=\"{c}\">{}</span></label>",
            v.label()
        ));
    }
    h.push_str("<label>section <select class=\"fs\"><option value=\"\">all</option>");
    for s in &sections {
        h.push_str(&format!("<option value=\"{s}\">§{s}</option>"));
    }
    h.push_str("<option value=\"beyond\">beyond the paper</option></select></label></p>\n");
    h.push_str("<table class=\"findings\">\n<tr><th>§</th><th>claim</th><th>source</th><th>paper</th><th>ours</th><th>n</th><th>test</th><th>verdict</th><th>note</th></tr>\n");
    for r in rows {
        let class = r.verdict.label().replace(' ', "-");
        let section = if matches!(r.source, Source::Beyond(_)) {
            "beyond"
        } else {
            r.section
        };
        let link = links
            .iter()
            .find(|l| l.study == r.study && l.drawn.iter().any(|f| f == r.figure));
        let claim = match link {
            Some(l) => format!(
                "<a href=\"../{}/index.html#{}\">{}</a>",
                escape(&l.folder),
                r.figure,
                escape(&r.claim)
            ),
            None => escape(&r.claim),
        };
        let mut note = escape(&r.note);
        if let Some(s) = &r.same_as {
            note = join(&note, &format!("not counted: {}", escape(s)));
        }
        if let Some(c) = &r.cause {
            note = join(
                &note,
                &format!(
                    "<b>cause{}:</b> {}",
                    if c.ours { " (our code)" } else { "" },
                    escape(&c.text)
                ),
            );
        }
        h.push_str(&format!(
            "<tr data-v=\"{class}\" data-s=\"{section}\"><td>{}</td><td>{claim}</td><td>{}: {}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td class=\"v {class}\">{}</td><td>{note}</td></tr>\n",
            r.section,
            r.source.kind(),
            escape(r.source.detail()),
            escape(&r.paper),
            escape(&r.ours),
            escape(&r.n),
            escape(&r.test),
            r.verdict.label(),
        ));
    }
    h.push_str("</table>\n<script>\n(function(){\nfunction apply(){\nvar on={};document.querySelectorAll('.fv').forEach(function(c){on[c.value]=c.checked;});\nvar s=document.querySelector('.fs').value;\ndocument.querySelectorAll('table.findings tr[data-v]').forEach(function(r){\nr.style.display=(on[r.dataset.v]&&(s===''||r.dataset.s===s))?'':'none';});}\ndocument.querySelectorAll('.fv').forEach(function(c){c.addEventListener('change',apply);});\ndocument.querySelector('.fs').addEventListener('change',apply);\n})();\n</script>\n</body>\n</html>\n");
    h
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::findings::Cause;

    fn row(verdict: Verdict, source: Source, cause: Option<Cause>) -> Finding {
        Finding {
            section: "K.4",
            claim: "FW vs control, late (2.9e6)".into(),
            source,
            study: StudyId::Aux1600,
            figure: "fig08",
            paper: "median ≈47, ** better".into(),
            ours: "x".into(),
            n: "10 vs 10".into(),
            test: "t".into(),
            verdict,
            note: String::new(),
            same_as: None,
            cause,
        }
    }

    /// A batch-size report whose Fig. 4 was drawn, with a `curve_agents` table of three agents.
    fn batch_report(dir: &std::path::Path, rename: Option<(&str, &str)>) -> InputInstance {
        let mut index = FigureIndex::default();
        index.figure.push("fig04".into());
        index.title.push("Figs. 4 and 6".into());
        index.status.push("drawn".into());
        index.note.push(String::new());
        index.key.push("k".into());
        index.files.push("fig04.png".into());
        index.into_table().write_parquet(&dir.join("figures.parquet")).unwrap();
        let mut c = CurveAgents::default();
        for (k, v) in [64.0, 66.0, 65.0].iter().enumerate() {
            c.instance.push(format!("a{k}"));
            c.group.push("1600".into());
            c.env_steps.push(2_999_800);
            c.length.push(*v);
            c.last.push(true);
        }
        let mut t = c.into_table();
        if let Some((from, to)) = rename {
            for (name, _) in &mut t.columns {
                if name == from {
                    *name = to.to_string();
                }
            }
        }
        t.write_parquet(&dir.join("curve_agents.parquet")).unwrap();
        InputInstance {
            stage: "batch_report".into(),
            kind: kind::REPORT,
            id: "batch_report".into(),
            cell: vec![],
            params: [("group_by".to_string(), serde_json::json!("batch_size"))]
                .into_iter()
                .collect(),
            key: "key".into(),
            dir: dir.to_path_buf(),
        }
    }

    #[test]
    fn a_renamed_column_is_an_error_naming_the_report_table_and_column() {
        let dir = tempfile::tempdir().unwrap();
        let (good, drawn) = read_study(&batch_report(dir.path(), None), "batch_size").unwrap();
        assert_eq!(drawn, ["fig04"]);
        let c = good.curve_agents.as_ref().expect("curve_agents read");
        // Groups become the paper's names; a figure not in the index is no data, with its reason.
        assert_eq!(c.group[0], "batch_size=1600");
        assert!(good.strategy_agents.as_ref().unwrap_err().contains("has no fig05"));
        let bad = read_study(
            &batch_report(dir.path(), Some(("length", "smoothed_length"))),
            "batch_size",
        )
        .unwrap_err()
        .to_string();
        assert!(bad.contains("batch_report") && bad.contains("curve_agents") && bad.contains("`length`"), "{bad}");
        // A drawn figure whose table is gone is an error too, not a quiet row without data.
        let input = batch_report(dir.path(), None);
        std::fs::remove_file(dir.path().join("curve_agents.parquet")).unwrap();
        let gone = read_study(&input, "batch_size").unwrap_err().to_string();
        assert!(gone.contains("`curve_agents` is missing"), "{gone}");
    }

    #[test]
    fn the_pages_count_text_and_figure_claims_apart_and_list_our_causes_first() {
        let rows = vec![
            row(Verdict::Confirmed, Source::Text("q"), None),
            row(
                Verdict::Contradicted,
                Source::Figure("Fig. 8 stars"),
                Some(Cause {
                    text: "the classifier".into(),
                    ours: true,
                }),
            ),
            row(Verdict::Contradicted, Source::Beyond("b"), None),
        ];
        let md = page("T", "paper", &rows, &[]);
        assert!(md.contains("**1 text claims: 1 confirmed, 0 consistent, 0 inconclusive, 0 contradicted.**"));
        assert!(md.contains("**1 figure claims: 0 confirmed, 0 consistent, 0 inconclusive, 1 contradicted.**"));
        assert!(md.contains("1 beyond the paper"));
        let ours_at = md.find("the classifier (1 rows").expect("our cause listed");
        assert!(ours_at < md.find("## §K.4").unwrap());
        assert!(md.contains("## Beyond the paper (not in the tally)"));
        let link = |drawn: &[&str]| Link {
            study: StudyId::Aux1600,
            folder: "report/batch=1600".into(),
            drawn: drawn.iter().map(|f| f.to_string()).collect(),
        };
        let html = html_page("T", "paper", &rows, &[link(&["fig08"])]);
        assert!(html.contains("<a href=\"../report/batch=1600/index.html#fig08\">FW vs control"));
        assert!(html.contains("class=\"v contradicted\""));
        // A figure the report did not draw has no section to link to.
        let unlinked = html_page("T", "paper", &rows, &[link(&["fig04"])]);
        assert!(!unlinked.contains("index.html#fig08"));
        assert_eq!(html.matches("<tr data-v=").count(), 3);
    }
}
