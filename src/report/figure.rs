//! One figure of the report as its own cached unit.
//!
//! A figure reads the report's inputs of the kinds it names, draws PNG + SVG files, writes a caption
//! and its summary tables. Its key hashes its id, its drawing code's version, its style and the
//! content keys of exactly the inputs it reads, so a report rerun redraws only the figures whose
//! inputs or style changed, and restyling one figure recomputes nothing upstream (the upstream keys
//! do not depend on report params). Drawn figures are kept in [`FigureCache`], a store of its own
//! in the report kind's cache folder (`<store>/report/.cache/figures/<figure id>/<key>/`): written
//! by `Store::commit` as stage entries are, every file's hash verified on every read, and a
//! damaged entry moved aside and drawn again.

use super::FigureError;
use crate::fsutil::now_unix;
use crate::pipeline::stage::{value_text, Canonical, InputInstance, StageOutput, TableDecl};
use crate::pipeline::store::{Meta, Store, StoreError};
use crate::schemas::kind;
use crate::table::{Column, ColumnType, Contract, Table};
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

    fn parsed<T: Contract + 'static>(&self, k: usize) -> Result<Rc<Parsed<T>>, FigureError> {
        let key = (k, TypeId::of::<T>());
        if let Some(hit) = self.parsed.borrow().get(&key) {
            if let Ok(p) = Rc::clone(hit).downcast::<Parsed<T>>() {
                return Ok(p);
            }
        }
        let input = self.inputs[k];
        let table = input.read_table::<T>().map_err(FigureError::stage)?;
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
        if self.input.kind == kind::TRAIN {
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

    /// The table `T` of every input of the kind that makes it, in the report's input order. The
    /// kind must be one the figure declares in its `reads` (only those inputs enter its key).
    pub fn tables<T: Contract + 'static>(&self) -> Result<Vec<Loaded<'a, T>>, FigureError> {
        let kind = T::KINDS[0];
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
    pub fn table_of<T: Contract + 'static>(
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

/// The `(instance id, key)` of the inputs `figure` reads, in the report's input order.
fn read_inputs<'i>(figure: &Figure, inputs: &[&'i InputInstance]) -> Vec<(&'i str, &'i str)> {
    inputs
        .iter()
        .filter(|i| figure.reads.contains(&i.kind))
        .map(|i| (i.id.as_str(), i.key.as_str()))
        .collect()
}

/// A figure's content key.
pub fn figure_key(
    figure: &Figure,
    style: &Style,
    shared: &serde_json::Value,
    inputs: &[&InputInstance],
) -> String {
    let doc = serde_json::json!({
        "figure": figure.id,
        "version": figure.version,
        "style": style,
        "shared": shared,
        "inputs": read_inputs(figure, inputs),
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

/// Beside the drawn files of an entry: its caption, and why it was skipped. Drawn files start with
/// the figure's id, so they never take these names.
const CAPTION: &str = "caption.html";
const SKIPPED: &str = "skipped.txt";

fn io(path: &Path, e: std::io::Error) -> FigureError {
    FigureError::Draw {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// Which report asks for a figure, and what the figure is drawn from besides its style and its
/// inputs' tables: what its entry's `meta.json` records.
pub struct Origin<'a> {
    pub pipeline: &'a str,
    /// The report instance.
    pub instance: &'a str,
    /// The report params every figure shares (`group_by`, `correlate_steps`).
    pub shared: &'a serde_json::Value,
    /// The report's inputs (an entry records those of the kinds its figure reads).
    pub inputs: &'a [&'a InputInstance],
}

/// How [`FigureCache::get`] came by a figure.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Fetched {
    /// Its intact entry was read.
    Cached,
    /// It was drawn (the cache had no entry) and stored.
    Drawn,
    /// Its entry was damaged: moved aside, and the figure drawn again. The text says what was
    /// wrong and where the entry went, for a warning.
    Redrawn(String),
}

/// Why a figure could be neither read from the cache nor drawn into it.
#[derive(Debug, thiserror::Error)]
pub enum CacheError {
    #[error(transparent)]
    Figure(#[from] FigureError),
    #[error(transparent)]
    Store(#[from] StoreError),
}

/// The report's drawn figures: a [`Store`] of its own, rooted in the report kind's cache folder
/// (`<store>/report/.cache/figures/`), whose "kinds" are the figure ids, so an entry is
/// `figures/<figure id>/<key>/` holding the drawn files, `caption.html` (`skipped.txt` for a
/// skipped figure), the summary tables as Parquet and a `meta.json` with every file's BLAKE3.
/// Entries are written as stage entries are (temporary folder, rename, removed on failure and on
/// a signal, swept after a SIGKILL) and verified by hash on every read; the store proper's
/// `verify` and `gc` skip the `.cache` folder.
pub struct FigureCache {
    store: Store,
}

/// A damaged entry: `why` it cannot be read.
fn damaged(entry: &Path, why: impl std::fmt::Display) -> StoreError {
    StoreError::Corrupt {
        path: entry.display().to_string(),
        message: why.to_string(),
    }
}

impl FigureCache {
    /// The figure cache of the report kind whose cache folder is `cache_dir`
    /// (`StageContext::cache_dir`).
    pub fn new(cache_dir: &Path) -> FigureCache {
        FigureCache {
            store: Store::new(cache_dir.join("figures")),
        }
    }

    /// The folder of the entry of `figure` with `key`.
    pub fn entry(&self, figure: &Figure, key: &str) -> PathBuf {
        self.store.entry_dir(figure.id, key)
    }

    /// The figure `key` from its entry, else drawn and stored. A complete entry is read without
    /// the key's lock (it exists whole or not at all, and a read verifies every hash); drawing
    /// and replacing a damaged entry take the lock, so concurrent reports draw a figure once and
    /// never both replace one entry.
    pub fn get(
        &self,
        figure: &Figure,
        src: &Sources,
        style: &Style,
        key: &str,
        origin: &Origin,
    ) -> Result<(Cached, Fetched), CacheError> {
        if self.store.exists(figure.id, key) {
            if let Ok(c) = self.load(figure, key) {
                return Ok((c, Fetched::Cached));
            }
        }
        let _lock = self.store.lock(figure.id, key)?;
        let mut fetched = Fetched::Drawn;
        if self.entry(figure, key).exists() {
            // Drawn meanwhile by another report, or damaged.
            match self.load(figure, key) {
                Ok(c) => return Ok((c, Fetched::Cached)),
                Err(StoreError::Corrupt { message, .. } | StoreError::Io { message, .. }) => {
                    let moved = self.store.retire(figure.id, key)?;
                    fetched = Fetched::Redrawn(format!(
                        "the cached drawing of {} ({}) is damaged: {message}; moved to {}, and \
                         drawn again",
                        figure.id,
                        self.entry(figure, key).display(),
                        moved.map_or_else(
                            || "nowhere (it vanished)".into(),
                            |p| p.display().to_string()
                        )
                    ));
                }
            }
        }
        let c = self.draw(figure, src, style, key, origin)?;
        Ok((c, fetched))
    }

    /// Reads the entry of `figure` with `key`, verifying every file's hash first; any damage (a
    /// changed or missing file, a `meta.json` that does not parse or records another entry, a
    /// table that does not read) is an error naming it.
    pub fn load(&self, figure: &Figure, key: &str) -> Result<Cached, StoreError> {
        let entry = self.entry(figure, key);
        let meta = self.store.verify(figure.id, key)?;
        let read = |name: &str| std::fs::read(entry.join(name)).map_err(|e| damaged(&entry, e));
        let text = |bytes: Vec<u8>, name: &str| {
            String::from_utf8(bytes).map_err(|_| damaged(&entry, format!("{name} is not UTF-8")))
        };
        let (mut caption, mut skipped, mut files) = (None, None, Vec::new());
        for f in &meta.files {
            let bytes = read(&f.name)?;
            match f.name.as_str() {
                CAPTION => caption = Some(text(bytes, CAPTION)?),
                SKIPPED => skipped = Some(text(bytes, SKIPPED)?),
                name => files.push((name.to_string(), bytes)),
            }
        }
        files.sort();
        let caption =
            caption.ok_or_else(|| damaged(&entry, format!("meta.json records no {CAPTION}")))?;
        let mut tables = Vec::new();
        if skipped.is_none() {
            for d in figure.tables() {
                let name = format!("{}.parquet", d.name);
                if !meta.tables.iter().any(|t| t.name == name) {
                    return Err(damaged(&entry, format!("meta.json records no {name}")));
                }
                tables.push(
                    Table::read_parquet(&entry.join(&name))
                        .map_err(|e| damaged(&entry, format!("{name}: {e}")))?,
                );
            }
        }
        Ok(Cached {
            files,
            caption,
            tables,
            skipped,
        })
    }

    /// Draws `figure` into a [`Scratch`](crate::pipeline::store::Scratch) folder and stores what it drew as the entry `key`
    /// (replacing one that exists): the caller holds the key's lock.
    fn draw(
        &self,
        figure: &Figure,
        src: &Sources,
        style: &Style,
        key: &str,
        origin: &Origin,
    ) -> Result<Cached, CacheError> {
        let started = now_unix();
        let scratch = self.store.scratch(figure.id, key)?;
        let out = scratch.path();
        let (caption, tables, skipped) = match figure.draw(src, style, out)? {
            Drawing::Drawn { caption, tables } => {
                let mut declared = Vec::new();
                for d in figure.tables() {
                    let t = tables.iter().find(|t| t.name == d.name).ok_or_else(|| {
                        FigureError::Draw {
                            path: figure.id.into(),
                            message: format!(
                                "the figure returned no table `{}` (a bug in the figure)",
                                d.name
                            ),
                        }
                    })?;
                    declared.push(t.clone());
                }
                (caption, declared, None)
            }
            Drawing::Skipped(why) => (String::new(), Vec::new(), Some(why)),
        };
        let mut files = Vec::new();
        for e in std::fs::read_dir(out).map_err(|e| io(out, e))?.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if !name.starts_with(figure.id) {
                return Err(FigureError::Draw {
                    path: name,
                    message: format!("figure files must start with `{}`", figure.id),
                }
                .into());
            }
            let bytes = std::fs::read(e.path()).map_err(|err| io(&e.path(), err))?;
            files.push((name, bytes));
        }
        files.sort();
        let mut stored = StageOutput {
            tables: tables.clone(),
            files: files.clone(),
            notes: Vec::new(),
        };
        stored
            .files
            .push((CAPTION.into(), caption.clone().into_bytes()));
        if let Some(why) = &skipped {
            stored
                .files
                .push((SKIPPED.into(), why.clone().into_bytes()));
        }
        let mut params = Canonical::new();
        if let Ok(serde_json::Value::Object(style)) = serde_json::to_value(style) {
            params.extend(style);
        }
        if let serde_json::Value::Object(shared) = origin.shared {
            params.extend(shared.clone());
        }
        let meta = Meta {
            pipeline: origin.pipeline.to_string(),
            instance: origin.instance.to_string(),
            params,
            inputs: read_inputs(figure, origin.inputs)
                .into_iter()
                .map(|(id, key)| (id.to_string(), key.to_string()))
                .collect(),
            ..Meta::new(key, figure.id, figure.version, started)
        };
        self.store.commit(meta, &stored)?;
        Ok(Cached {
            files,
            caption,
            tables,
            skipped,
        })
    }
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
