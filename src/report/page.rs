//! `index.html`: one self-contained page (no network: the figures' PNGs are embedded as data URIs,
//! the PNG and SVG files lie beside it) with every figure, its caption and summary tables, the
//! figures that were skipped and why, and the report's provenance.

use super::figure::{escape, Cached, Figure};
use base64::Engine;

/// Where a report came from.
pub struct Provenance<'a> {
    pub pipeline: &'a str,
    pub pipeline_file: &'a str,
    pub instance: &'a str,
    /// `(input id, key)` of every input.
    pub inputs: Vec<(&'a str, &'a str)>,
    /// `(figure id, key)` of every figure.
    pub figures: Vec<(&'a str, &'a str)>,
    /// ISO-8601 UTC time the page was written.
    pub date: String,
}

const STYLE: &str = "body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;\
color:#222;line-height:1.45}figure{margin:1.5em 0}figure img{max-width:100%;height:auto;\
border:1px solid #ddd}table.summary{border-collapse:collapse;font-size:0.9em;margin:0.6em 0}\
table.summary td,table.summary th{border:1px solid #bbb;padding:2px 8px;text-align:right}\
table.summary th{background:#f0f0f0}code{background:#f4f4f4;padding:0 3px}\
.skipped{color:#777}nav a{margin-right:0.8em}";

/// The page for the drawn figures (in page order).
/// `figures`: each figure, what drawing it gave, and a line saying which inputs it had (how many
/// agents of each group: a report drawn mid-study says what it is drawn from).
pub fn page(title: &str, figures: &[(&Figure, &Cached, String)], prov: &Provenance) -> String {
    let mut h = format!(
        "<!doctype html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <title>{t}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n<h1>{t}</h1>\n<nav>",
        t = escape(title)
    );
    for (f, c, _) in figures {
        if c.skipped.is_none() {
            h.push_str(&format!("<a href=\"#{id}\">{id}</a>", id = f.id));
        }
    }
    h.push_str("</nav>\n");
    for (f, c, inputs) in figures.iter().filter(|(_, c, _)| c.skipped.is_none()) {
        h.push_str(&format!(
            "<section id=\"{id}\">\n<h2>{title}</h2>\n<figure>\n",
            id = f.id,
            title = escape(f.title)
        ));
        for (name, bytes) in c.files.iter().filter(|(n, _)| n.ends_with(".png")) {
            h.push_str(&format!(
                "<img src=\"data:image/png;base64,{}\" alt=\"{} ({})\">\n",
                base64::engine::general_purpose::STANDARD.encode(bytes),
                escape(f.title),
                escape(name)
            ));
        }
        let links: Vec<String> = c
            .files
            .iter()
            .map(|(n, _)| format!("<a href=\"{n}\">{n}</a>", n = escape(n)))
            .collect();
        h.push_str(&format!(
            "<figcaption>{}<br><small>drawn from: {}</small><br><small>files: {}</small></figcaption>\n</figure>\n</section>\n",
            c.caption,
            escape(inputs),
            links.join(" · ")
        ));
    }
    let skipped: Vec<_> = figures
        .iter()
        .filter_map(|(f, c, _)| c.skipped.as_ref().map(|why| (f, why)))
        .collect();
    if !skipped.is_empty() {
        h.push_str("<section class=\"skipped\">\n<h2>Not drawn</h2>\n<ul>\n");
        for (f, why) in skipped {
            h.push_str(&format!("<li>{}: {}</li>\n", escape(f.title), escape(why)));
        }
        h.push_str("</ul>\n</section>\n");
    }
    h.push_str(&format!(
        "<section id=\"provenance\">\n<h2>Provenance</h2>\n<p>Pipeline <code>{}</code> \
         (file <code>{}</code>), report <code>{}</code>; mwm-pipe {} (git {}); written {}. \
         Every summary table is also a Parquet file of this report's store entry \
         (<code>data/runs/{}/</code> lists them).</p>\n<details><summary>{} inputs and {} figure \
         keys</summary>\n<table class=\"summary\">\n<tr><th>input</th><th>key</th></tr>\n",
        escape(prov.pipeline),
        escape(prov.pipeline_file),
        escape(prov.instance),
        env!("CARGO_PKG_VERSION"),
        env!("MWM_GIT_REV"),
        escape(&prov.date),
        escape(prov.pipeline),
        prov.inputs.len(),
        prov.figures.len(),
    ));
    for (id, key) in prov.inputs.iter().chain(&prov.figures) {
        h.push_str(&format!(
            "<tr><td style=\"text-align:left\">{}</td><td><code>{}</code></td></tr>\n",
            escape(id),
            escape(key)
        ));
    }
    h.push_str("</table>\n</details>\n</section>\n</body>\n</html>\n");
    h
}
