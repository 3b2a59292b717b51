//! One figure of the report as its own cached unit.
//!
//! A figure reads the report's inputs of the kinds it names, draws PNG + SVG files, writes a caption
//! and its summary tables. Its key hashes its id, its drawing code's version, its style and the
//! content keys of exactly the inputs it reads, so a report rerun redraws only the figures whose
//! inputs or style changed, and restyling one figure recomputes nothing upstream (the upstream keys
//! do not depend on report params). Drawn figures are kept in the report kind's cache folder
//! (`<store>/report/.cache/figures/<key>/`), written atomically (temp folder + rename).

use super::FigureError;
use crate::pipeline::stage::{value_text, InputInstance, TableDecl};
use crate::stages::train::Train;
use crate::stages::Kind;
use crate::table::{Column, ColumnType, Schema, Table};
use std::any::{Any, TypeId};
use std::cell::RefCell;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::rc::Rc;

crate::params_struct! {
    /// How one figure is drawn: the report's `figures:` param maps a figure id to these.
    pub struct Style {
        /// Width in pixels (0: the figure's default).
        pub width: u32,
        /// Height in pixels (0: the figure's default).
        pub height: u32,
        /// Font size of tick labels and legends in pixels (titles scale with it).
        pub font: u32,
    }
}

impl Default for Style {
    fn default() -> Self {
        Style {
            width: 0,
            height: 0,
            font: 15,
        }
    }
}

impl crate::params::ParamType for Style {
    fn name() -> String {
        "figure style {width, height, font}".into()
    }
}

impl Style {
    /// The size to draw at: the style's, else the figure's default.
    pub fn size(&self, default: (u32, u32)) -> (u32, u32) {
        (
            if self.width == 0 {
                default.0
            } else {
                self.width
            },
            if self.height == 0 {
                default.1
            } else {
                self.height
            },
        )
    }

    /// A font size relative to the style's base (`scale` 1.0 = tick labels).
    pub fn font(&self, scale: f64) -> u32 {
        ((f64::from(self.font) * scale).round() as u32).max(6)
    }
}

/// The report's inputs, each table read from the store and parsed into its schema at most once
/// however many figures read it: the one place the report reads Parquet.
pub struct Loader<'a> {
    inputs: Vec<&'a InputInstance>,
    parsed: RefCell<HashMap<(usize, TypeId), Rc<dyn Any>>>,
}

/// One table as parsed, with the metadata it carries.
struct Parsed<T> {
    rows: Rc<T>,
    metadata: Rc<Vec<(String, String)>>,
}

impl<'a> Loader<'a> {
    pub fn new(inputs: Vec<&'a InputInstance>) -> Self {
        Loader {
            inputs,
            parsed: RefCell::new(HashMap::new()),
        }
    }

    fn parsed<T: Schema + 'static>(&self, k: usize) -> Result<Rc<Parsed<T>>, FigureError> {
        let key = (k, TypeId::of::<T>());
        if let Some(hit) = self.parsed.borrow().get(&key) {
            if let Ok(p) = Rc::clone(hit).downcast::<Parsed<T>>() {
                return Ok(p);
            }
        }
        let input = self.inputs[k];
        let table = input.table(T::NAME).map_err(FigureError::stage)?;
        let rows = T::from_table(&table).map_err(|e| FigureError::Input {
            input: format!("{}: table {}", input.id, T::NAME),
            message: e.to_string(),
        })?;
        let p = Rc::new(Parsed {
            rows: Rc::new(rows),
            metadata: Rc::new(table.metadata),
        });
        self.parsed
            .borrow_mut()
            .insert(key, Rc::clone(&p) as Rc<dyn Any>);
        Ok(p)
    }
}

/// One input's table of schema `T`, typed, with the input it came from and the table's metadata.
pub struct Loaded<'a, T> {
    pub input: &'a InputInstance,
    pub rows: Rc<T>,
    metadata: Rc<Vec<(String, String)>>,
}

impl<T> Loaded<'_, T> {
    /// A metadata value of the table.
    pub fn meta(&self, key: &str) -> Option<&str> {
        self.metadata
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    /// A train parameter of the agent behind the table: from the input's params when it is a
    /// train instance, else from the table's `param.<name>` metadata (every analysis table
    /// carries its agent's).
    pub fn train_param(&self, name: &str) -> Option<String> {
        if self.input.kind == Train::KIND {
            return self.input.params.get(name).map(value_text);
        }
        self.meta(&format!("param.{name}")).map(str::to_string)
    }
}

/// What a figure sees: the report's inputs of the kinds it reads, loaded on request, and the
/// report's shared params.
pub struct Sources<'a> {
    loader: Rc<Loader<'a>>,
    reads: &'static [&'static str],
    /// The train parameter whose values form one series each (`group_by`).
    pub group_by: &'a str,
    /// Env steps of the checkpoint the strategy/representation correlation uses.
    pub correlate_steps: u64,
}

impl<'a> Sources<'a> {
    /// What `figure` sees of `loader`'s inputs (shared by every figure of a report run).
    pub fn new(
        loader: &Rc<Loader<'a>>,
        figure: &Figure,
        group_by: &'a str,
        correlate_steps: u64,
    ) -> Self {
        Sources {
            loader: Rc::clone(loader),
            reads: figure.reads,
            group_by,
            correlate_steps,
        }
    }

    /// What `figure` sees of `inputs` alone (a figure drawn outside a report run: tests).
    pub fn standalone(
        inputs: &'a [InputInstance],
        figure: &Figure,
        group_by: &'a str,
        correlate_steps: u64,
    ) -> Self {
        Self::new(
            &Rc::new(Loader::new(inputs.iter().collect())),
            figure,
            group_by,
            correlate_steps,
        )
    }

    /// The table `T` of every input of `kind`, in the report's input order. `kind` must be one
    /// the figure declares in its `reads` (only those inputs enter its key).
    pub fn tables<T: Schema + 'static>(
        &self,
        kind: &'static str,
    ) -> Result<Vec<Loaded<'a, T>>, FigureError> {
        if !self.reads.contains(&kind) {
            return Err(FigureError::Draw {
                path: T::NAME.into(),
                message: format!(
                    "the figure reads `{kind}` inputs without declaring them in its `reads` (a bug in the figure)"
                ),
            });
        }
        let mut out = Vec::new();
        for (k, input) in self.loader.inputs.iter().enumerate() {
            if input.kind == kind {
                let p = self.loader.parsed::<T>(k)?;
                out.push(Loaded {
                    input,
                    rows: Rc::clone(&p.rows),
                    metadata: Rc::clone(&p.metadata),
                });
            }
        }
        Ok(out)
    }

    /// The table `T` of one input the figure reads (one that [`Sources::tables`] gave), parsed
    /// once per report run as every table is: for a large table a figure needs of a few inputs
    /// only (Figs. 13/14 read the maps of their example units), which [`Sources::tables`] would
    /// parse, and hold for the whole run, for every input of the kind.
    pub fn table_of<T: Schema + 'static>(
        &self,
        input: &'a InputInstance,
    ) -> Result<Loaded<'a, T>, FigureError> {
        let at = self
            .loader
            .inputs
            .iter()
            .position(|i| std::ptr::eq(*i, input))
            .filter(|_| self.reads.contains(&input.kind));
        let Some(k) = at else {
            return Err(FigureError::Draw {
                path: T::NAME.into(),
                message: format!(
                    "the figure reads input {} that is not among its inputs (a bug in the figure)",
                    input.id
                ),
            });
        };
        let p = self.loader.parsed::<T>(k)?;
        Ok(Loaded {
            input,
            rows: Rc::clone(&p.rows),
            metadata: Rc::clone(&p.metadata),
        })
    }

    /// The inputs of one kind, in the report's input order.
    pub fn of<'s>(&'s self, kind: &'s str) -> impl Iterator<Item = &'a InputInstance> + 's {
        let reads = self.reads;
        self.loader
            .inputs
            .iter()
            .copied()
            .filter(move |i| i.kind == kind && reads.contains(&i.kind))
    }

    /// A train parameter of the agent behind `input` (see [`Loaded::train_param`]).
    pub fn train_param(input: &InputInstance, table: Option<&Table>, name: &str) -> Option<String> {
        if input.kind == Train::KIND {
            return input.params.get(name).map(value_text);
        }
        table?.meta(&format!("param.{name}")).map(str::to_string)
    }

    /// The series an input belongs to (see [`Sources::group`]).
    pub fn group_of(&self, input: &InputInstance, table: Option<&Table>) -> String {
        Self::train_param(input, table, self.group_by).unwrap_or_else(|| "all".into())
    }

    /// The series a table belongs to: its agent's value of `group_by` ("all" when it has none).
    pub fn group<T>(&self, table: &Loaded<T>) -> String {
        table
            .train_param(self.group_by)
            .unwrap_or_else(|| "all".into())
    }
}

/// What drawing a figure gave.
pub enum Drawing {
    /// Files were written; `caption` is an HTML fragment (what it shows, how it compares with the
    /// paper), `tables` the figure's summary tables (declared by [`Figure::tables`]).
    Drawn { caption: String, tables: Vec<Table> },
    /// The pipeline does not produce this figure's data: why, for the report page.
    Skipped(String),
}

/// A figure of the paper (or of the study) drawn from stage tables, declared once as a `const` in
/// its module (src/report/figs/) and listed in its module's `FIGURES` (see [`FIGURES`](super::figs::FIGURES)).
pub struct Figure {
    /// `fig08`: file-name prefix, key of the `figures:` param, name in messages.
    pub id: &'static str,
    /// Heading on the report page.
    pub title: &'static str,
    /// Version of the drawing code: bump it when a change alters the output (tests/figure_guard.rs
    /// pins every figure's PNG per version and fails until it is bumped).
    pub version: u32,
    /// The input kinds it reads, each as its kind's `Kind::KIND` (a misspelt kind does not
    /// compile): only those inputs' keys enter its key, only those inputs reach `drawing`.
    pub reads: &'static [&'static str],
    /// Default size in pixels.
    pub size: (u32, u32),
    /// Summary tables it returns when drawn (names unique over all figures).
    pub summary: fn() -> Vec<TableDecl>,
    /// Draws into `out` (an empty folder). Files it writes must start with its id.
    pub drawing: fn(&Figure, &Sources, &Style, &Path) -> Result<Drawing, FigureError>,
}

impl Figure {
    /// Summary tables it returns when drawn.
    pub fn tables(&self) -> Vec<TableDecl> {
        (self.summary)()
    }

    /// Draws into `out` (an empty folder).
    pub fn draw(&self, src: &Sources, style: &Style, out: &Path) -> Result<Drawing, FigureError> {
        (self.drawing)(self, src, style, out)
    }
}

/// The summary tables of a figure that has none.
pub fn no_tables() -> Vec<TableDecl> {
    Vec::new()
}

/// A figure's content key.
pub fn figure_key(
    figure: &Figure,
    style: &Style,
    shared: &serde_json::Value,
    inputs: &[&InputInstance],
) -> String {
    let reads: Vec<(&str, &str)> = inputs
        .iter()
        .filter(|i| figure.reads.contains(&i.kind))
        .map(|i| (i.id.as_str(), i.key.as_str()))
        .collect();
    let doc = serde_json::json!({
        "figure": figure.id,
        "version": figure.version,
        "style": style,
        "shared": shared,
        "inputs": reads,
    });
    blake3::hash(doc.to_string().as_bytes()).to_hex()[..32].to_string()
}

/// A figure as the cache holds it.
pub struct Cached {
    /// `(file name, bytes)` of the drawn files, sorted by name.
    pub files: Vec<(String, Vec<u8>)>,
    pub caption: String,
    pub tables: Vec<Table>,
    /// Set when the figure was skipped (then `files` and `tables` are empty).
    pub skipped: Option<String>,
}

const CAPTION: &str = "caption.html";
const SKIPPED: &str = "skipped.txt";
const DONE: &str = "done";

/// The cache folder of one figure key.
pub fn cache_entry(cache: &Path, key: &str) -> PathBuf {
    cache.join("figures").join(key)
}

fn io(path: &Path, e: std::io::Error) -> FigureError {
    FigureError::Draw {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// Reads a cached figure; `None` when the entry is absent or incomplete (it is then redrawn).
pub fn load(entry: &Path, decls: &[TableDecl]) -> Option<Cached> {
    if !entry.join(DONE).is_file() {
        return None;
    }
    let skipped = std::fs::read_to_string(entry.join(SKIPPED)).ok();
    let caption = std::fs::read_to_string(entry.join(CAPTION)).unwrap_or_default();
    let mut tables = Vec::new();
    if skipped.is_none() {
        for d in decls {
            tables.push(Table::read_parquet(&entry.join(format!("{}.parquet", d.name))).ok()?);
        }
    }
    let mut files = Vec::new();
    for e in std::fs::read_dir(entry.join("files")).ok()?.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        files.push((name, std::fs::read(e.path()).ok()?));
    }
    files.sort();
    Some(Cached {
        files,
        caption,
        tables,
        skipped,
    })
}

/// Draws a figure into a temporary folder beside `entry` and renames it into place. On failure
/// (a full disk) the temporary folder is removed, as it is when a signal ends the process; one a
/// SIGKILL leaves, `Store::sweep` removes (its name carries host and pid).
pub fn draw_into(
    figure: &Figure,
    src: &Sources,
    style: &Style,
    entry: &Path,
) -> Result<Cached, FigureError> {
    let parent = entry.parent().unwrap_or(entry);
    std::fs::create_dir_all(parent).map_err(|e| io(parent, e))?;
    let name = entry
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = parent.join(format!(
        ".tmp-{name}-{}-{}",
        crate::pipeline::lock::hostname(),
        std::process::id()
    ));
    let guard = crate::interrupt::register(tmp.clone());
    let drawn = draw_via(figure, src, style, entry, &tmp, guard);
    if drawn.is_err() {
        let _ = std::fs::remove_dir_all(&tmp);
    }
    drawn
}

fn draw_via(
    figure: &Figure,
    src: &Sources,
    style: &Style,
    entry: &Path,
    tmp: &Path,
    guard: crate::interrupt::Registered,
) -> Result<Cached, FigureError> {
    let _ = std::fs::remove_dir_all(tmp);
    let files_dir = tmp.join("files");
    std::fs::create_dir_all(&files_dir).map_err(|e| io(&files_dir, e))?;
    let drawing = figure.draw(src, style, &files_dir)?;
    let decls = figure.tables();
    let (caption, tables, skipped) = match drawing {
        Drawing::Drawn { caption, tables } => (caption, tables, None),
        Drawing::Skipped(why) => {
            std::fs::write(tmp.join(SKIPPED), &why).map_err(|e| io(tmp, e))?;
            (String::new(), Vec::new(), Some(why))
        }
    };
    if skipped.is_none() {
        for d in &decls {
            let t = tables
                .iter()
                .find(|t| t.name == d.name)
                .ok_or_else(|| FigureError::Draw {
                    path: figure.id.into(),
                    message: format!(
                        "the figure returned no table `{}` (a bug in the figure)",
                        d.name
                    ),
                })?;
            let path = tmp.join(format!("{}.parquet", d.name));
            t.write_parquet(&path).map_err(|e| FigureError::Draw {
                path: path.display().to_string(),
                message: e.to_string(),
            })?;
        }
    }
    std::fs::write(tmp.join(CAPTION), &caption).map_err(|e| io(tmp, e))?;
    let mut files = Vec::new();
    for e in std::fs::read_dir(&files_dir)
        .map_err(|e| io(&files_dir, e))?
        .flatten()
    {
        let name = e.file_name().to_string_lossy().into_owned();
        if !name.starts_with(figure.id) {
            return Err(FigureError::Draw {
                path: name,
                message: format!("figure files must start with `{}`", figure.id),
            });
        }
        files.push((
            name,
            std::fs::read(e.path()).map_err(|err| io(&e.path(), err))?,
        ));
    }
    files.sort();
    std::fs::write(tmp.join(DONE), b"").map_err(|e| io(tmp, e))?;
    if guard.finish(|| std::fs::rename(tmp, entry)).is_err() {
        // Another report drew the same key meanwhile: its copy is as good as ours.
        let _ = std::fs::remove_dir_all(tmp);
    }
    let tables = decls
        .iter()
        .filter_map(|d| tables.iter().find(|t| t.name == d.name).cloned())
        .collect();
    Ok(Cached {
        files,
        caption,
        tables,
        skipped,
    })
}

/// An empty table of a declared schema (what a skipped figure's tables are).
pub fn empty_table(decl: &TableDecl) -> Table {
    let mut t = Table::new(decl.name);
    for (name, ty) in &decl.columns {
        let c = match ty {
            ColumnType::U32 => Column::U32(vec![]),
            ColumnType::U64 => Column::U64(vec![]),
            ColumnType::I64 => Column::I64(vec![]),
            ColumnType::F32 => Column::F32(vec![]),
            ColumnType::F64 => Column::F64(vec![]),
            ColumnType::Bool => Column::Bool(vec![]),
            ColumnType::Str => Column::Str(vec![]),
            ColumnType::ListF32 => Column::ListF32(vec![]),
            ColumnType::ListF64 => Column::ListF64(vec![]),
            ColumnType::ListU64 => Column::ListU64(vec![]),
            ColumnType::OptI64 => Column::OptI64(vec![]),
            ColumnType::OptF64 => Column::OptF64(vec![]),
        };
        t = t.with(name, c);
    }
    t
}

/// Draws `figure` as PNG and SVG (`<id>.png`, `<id>.svg`) into `out` with `render(path)`.
pub fn png_and_svg(
    out: &Path,
    id: &str,
    mut render: impl FnMut(&Path) -> Result<(), FigureError>,
) -> Result<(), FigureError> {
    for ext in ["png", "svg"] {
        render(&out.join(format!("{id}.{ext}")))?;
    }
    Ok(())
}

/// HTML-escapes text.
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// An HTML table of a summary table's columns (floats with `digits` decimals).
pub fn html_table(t: &Table, digits: usize) -> String {
    let mut h = String::from("<table class=\"summary\">\n<tr>");
    for (name, _) in &t.columns {
        h.push_str(&format!("<th>{}</th>", escape(name)));
    }
    h.push_str("</tr>\n");
    for r in 0..t.num_rows() {
        h.push_str("<tr>");
        for (_, c) in &t.columns {
            let cell = match c {
                Column::U32(v) => v[r].to_string(),
                Column::U64(v) => v[r].to_string(),
                Column::I64(v) => v[r].to_string(),
                Column::F32(v) => format!("{:.digits$}", v[r]),
                Column::F64(v) => format!("{:.digits$}", v[r]),
                Column::Bool(v) => v[r].to_string(),
                Column::Str(v) => escape(&v[r]),
                Column::OptI64(v) => v[r].map_or_else(|| "–".into(), |x| x.to_string()),
                Column::OptF64(v) => v[r].map_or_else(|| "–".into(), |x| format!("{x:.digits$}")),
                Column::ListF32(_) | Column::ListF64(_) | Column::ListU64(_) => "…".into(),
            };
            h.push_str(&format!("<td>{cell}</td>"));
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</table>\n");
    h
}
