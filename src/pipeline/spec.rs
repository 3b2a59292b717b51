//! Pipeline files: parsing, validation (every error names file:line:column, the field and a hint) and
//! expansion of stages over the matrix into instances with resolved params and inputs.
//!
//! ```yaml
//! name: demo
//! matrix:
//!   seed: {range: [0, 2]}          # integers 0, 1
//!   lr: [0.001, 0.0003]
//! defaults:
//!   fit: {steps: 2e5}              # params for every stage of kind `fit`
//! stages:
//!   model:
//!     kind: fit
//!     foreach: [seed, lr]
//!     params: {seed: "${seed}", lr: "${lr}"}
//!   summary: {kind: summarize, inputs: [model]}   # fan-in: one instance over every model instance
//! ```

use super::resources::{self, ExecutorKind, ExecutorSpec, SlurmResources};
use super::stage::{Canonical, ParamValue, Registry, Stage};
use crate::yaml::{self, Node, Pos, Scalar};
use std::collections::BTreeMap;
use std::fmt;

/// A validation error: where, which field, what is wrong, and what to do.
#[derive(Debug, Clone, PartialEq)]
pub struct SpecError {
    pub file: String,
    pub pos: Pos,
    pub field: String,
    pub message: String,
    pub hint: Option<String>,
}

impl fmt::Display for SpecError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.pos.line == 0 {
            write!(f, "{}: ", self.file)?;
        } else {
            write!(f, "{}:{}: ", self.file, self.pos)?;
        }
        if !self.field.is_empty() {
            write!(f, "field `{}`: ", self.field)?;
        }
        write!(f, "{}", self.message)?;
        if let Some(h) = &self.hint {
            write!(f, "\n  hint: {h}")?;
        }
        Ok(())
    }
}

impl std::error::Error for SpecError {}

/// A matrix axis and its values.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    pub name: String,
    pub values: Vec<Scalar>,
}

/// A stage as declared.
#[derive(Clone)]
pub struct StageDecl {
    pub name: String,
    pub pos: Pos,
    pub kind: &'static dyn Stage,
    /// Indices into the pipeline's axes.
    pub foreach: Vec<usize>,
    /// `where:`: per foreach axis, the value indices the stage keeps (other cells have no instance).
    pub filter: Vec<(usize, Vec<usize>)>,
    /// Indices into the pipeline's stages.
    pub inputs: Vec<usize>,
    /// Params as written (defaults of the kind's `defaults:` entry merged in first).
    pub params: Vec<(String, Pos, Node)>,
    pub threads: usize,
    /// Scheduler requests of `resources` (the Slurm executor's).
    pub slurm: SlurmResources,
}

impl fmt::Debug for StageDecl {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("StageDecl")
            .field("name", &self.name)
            .field("kind", &self.kind.kind())
            .field("foreach", &self.foreach)
            .field("inputs", &self.inputs)
            .finish_non_exhaustive()
    }
}

/// One stage × one matrix cell.
#[derive(Debug, Clone)]
pub struct Instance {
    pub stage: usize,
    /// `(axis name, value text)` in matrix order, for the stage's foreach axes.
    pub cell: Vec<(String, String)>,
    /// `stage[axis=value,…]`.
    pub id: String,
    pub params: Canonical,
    /// Indices into the pipeline's instances (in matrix order).
    pub inputs: Vec<usize>,
    /// Content key (hex BLAKE3), see [`super::key`].
    pub key: String,
}

/// A validated, expanded pipeline.
#[derive(Debug, Clone)]
pub struct Pipeline {
    pub file: String,
    pub name: String,
    pub axes: Vec<Axis>,
    /// In dependency order (inputs before the stages that read them).
    pub stages: Vec<StageDecl>,
    /// Grouped by stage in dependency order.
    pub instances: Vec<Instance>,
    /// The `executor:` section (defaults when absent).
    pub executor: ExecutorSpec,
    /// What is valid but likely a mistake (a matrix axis no stage expands over), each with its
    /// file:line:column, for the command to print.
    pub warnings: Vec<String>,
}

impl Pipeline {
    /// Fills every instance's content key ([`super::key::instance_key`]), inputs first (instances
    /// are in dependency order). [`load`] calls it; so does whoever changes an instance's inputs
    /// (the report command drawing a study that is not finished).
    pub fn assign_keys(&mut self) {
        for i in 0..self.instances.len() {
            let inst = &self.instances[i];
            let stage = &self.stages[inst.stage];
            let inputs: Vec<(&str, &str)> = inst
                .inputs
                .iter()
                .map(|&j| {
                    (
                        self.instances[j].id.as_str(),
                        self.instances[j].key.as_str(),
                    )
                })
                .collect();
            let key = super::key::instance_key(
                stage.kind.kind(),
                stage.kind.version(),
                &inst.params,
                &inputs,
            );
            self.instances[i].key = key;
        }
    }

    /// What stage `si` asks of Slurm: its `resources`, over its kind's entry of `executor.kinds`,
    /// over the executor's defaults; CPUs default to the stage's threads.
    pub fn slurm_resources(&self, si: usize) -> SlurmResources {
        let s = &self.stages[si];
        let settings = &self.executor.slurm;
        let kind = settings
            .kinds
            .get(s.kind.kind())
            .cloned()
            .unwrap_or_default();
        let mut r = s.slurm.over(&kind.over(&settings.defaults));
        r.cpus = r.cpus.or(Some(s.threads));
        r
    }
}

/// An override from the command line: `stage.param=value`.
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    pub stage: String,
    pub param: String,
    pub value: String,
}

impl std::str::FromStr for Override {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let (lhs, value) = s
            .split_once('=')
            .ok_or_else(|| format!("`{s}`: expected STAGE.PARAM=VALUE"))?;
        let (stage, param) = lhs
            .split_once('.')
            .ok_or_else(|| format!("`{s}`: expected STAGE.PARAM=VALUE"))?;
        Ok(Override {
            stage: stage.trim().to_string(),
            param: param.trim().to_string(),
            value: value.to_string(),
        })
    }
}

/// Longest pipeline, stage or axis name: names become folder names and instance ids, and a
/// file system takes at most 255 bytes per name.
pub const MAX_NAME: usize = 100;

/// Whether `name` may name a pipeline or a stage: letters, digits, `_` and `-`, at most
/// [`MAX_NAME`] of them.
fn valid_name(name: &str) -> bool {
    !name.is_empty()
        && name.len() <= MAX_NAME
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

/// Longest word (a run without spaces) an error message repeats in full.
const MAX_WORD: usize = 80;

/// `text` with every word longer than [`MAX_WORD`] characters cut to its start, an ellipsis and its
/// length, so that a 1 MB key or value yields a message of a line, not a megabyte.
pub fn clip(text: &str) -> String {
    if text.len() <= MAX_WORD {
        return text.to_string();
    }
    let mut out = String::with_capacity(text.len().min(4 * MAX_WORD));
    let mut rest = text;
    while !rest.is_empty() {
        let end = rest.find(char::is_whitespace).unwrap_or(rest.len());
        let (word, tail) = rest.split_at(end);
        if word.chars().count() > MAX_WORD {
            let head: String = word.chars().take(MAX_WORD / 2).collect();
            out.push_str(&format!("{head}…[{} bytes]", word.len()));
        } else {
            out.push_str(word);
        }
        let space = tail.len() - tail.trim_start().len();
        out.extend(tail[..space].chars().take(MAX_WORD));
        rest = &tail[space..];
    }
    out
}

struct Ctx<'a> {
    file: &'a str,
}

impl Ctx<'_> {
    fn err(
        &self,
        pos: Pos,
        field: &str,
        message: impl Into<String>,
        hint: Option<String>,
    ) -> SpecError {
        // Line 0 marks values that came from `--set` on the command line.
        let file = if pos.line == 0 {
            "--set".to_string()
        } else {
            self.file.to_string()
        };
        SpecError {
            file,
            pos,
            field: clip(field),
            message: clip(&message.into()),
            hint: hint.as_deref().map(clip),
        }
    }

    fn map<'n>(&self, n: &'n Node, field: &str) -> Result<&'n [(String, Pos, Node)], SpecError> {
        match n {
            Node::Map(items, _) => Ok(items),
            other => Err(self.err(
                other.pos(),
                field,
                format!("expected a mapping, found {}", other.kind_name()),
                None,
            )),
        }
    }

    fn string(&self, n: &Node, field: &str) -> Result<String, SpecError> {
        match n {
            Node::Scalar(Scalar::Str(s), _) => Ok(s.clone()),
            other => Err(self.err(
                other.pos(),
                field,
                format!("expected a string, found {}", other.kind_name()),
                None,
            )),
        }
    }

    fn int(&self, n: &Node, field: &str, min: i64, max: i64) -> Result<usize, SpecError> {
        match n {
            Node::Scalar(Scalar::Int(v), _) if (min..=max).contains(v) => {
                usize::try_from(*v).map_err(|_| self.err(n.pos(), field, "out of range", None))
            }
            other => Err(self.err(
                other.pos(),
                field,
                format!("expected an integer from {min} to {max}"),
                None,
            )),
        }
    }

    /// A scalar as text (`time: 30` and `time: "30"` are one value).
    fn text(&self, n: &Node, field: &str) -> Result<String, SpecError> {
        match n {
            Node::Scalar(Scalar::Str(s), _) => Ok(s.clone()),
            Node::Scalar(Scalar::Int(i), _) => Ok(i.to_string()),
            other => Err(self.err(
                other.pos(),
                field,
                format!("expected a string, found {}", other.kind_name()),
                None,
            )),
        }
    }

    fn strings(&self, n: &Node, field: &str) -> Result<Vec<String>, SpecError> {
        match n {
            Node::Seq(items, _) => items.iter().map(|i| self.string(i, field)).collect(),
            other => Err(self.err(
                other.pos(),
                field,
                format!("expected a list of strings, found {}", other.kind_name()),
                None,
            )),
        }
    }

    fn names(&self, n: &Node, field: &str) -> Result<Vec<(String, Pos)>, SpecError> {
        match n {
            Node::Seq(items, _) => items
                .iter()
                .map(|i| self.string(i, field).map(|s| (s, i.pos())))
                .collect(),
            Node::Scalar(Scalar::Str(s), p) => Ok(vec![(s.clone(), *p)]),
            other => Err(self.err(
                other.pos(),
                field,
                format!("expected a list of names, found {}", other.kind_name()),
                None,
            )),
        }
    }

    fn check_keys(
        &self,
        items: &[(String, Pos, Node)],
        known: &[&str],
        field: &str,
    ) -> Result<(), SpecError> {
        for (k, p, _) in items {
            if !known.contains(&k.as_str()) {
                let path = if field.is_empty() {
                    k.clone()
                } else {
                    format!("{field}.{k}")
                };
                return Err(self.err(
                    *p,
                    &path,
                    format!("unknown key `{k}`"),
                    Some(format!(
                        "{}expected one of: {}",
                        crate::params::suggestion(k, known.iter().copied()),
                        known.join(", ")
                    )),
                ));
            }
        }
        Ok(())
    }
}

fn axis_values(ctx: &Ctx, name: &str, n: &Node) -> Result<Vec<Scalar>, SpecError> {
    let field = format!("matrix.{name}");
    let values = match n {
        Node::Seq(items, _) => items
            .iter()
            .map(|i| match i {
                Node::Scalar(Scalar::Null, p) => {
                    Err(ctx.err(*p, &field, "matrix values cannot be null", None))
                }
                Node::Scalar(s, _) => Ok(s.clone()),
                other => Err(ctx.err(
                    other.pos(),
                    &field,
                    format!("matrix values must be scalars, found {}", other.kind_name()),
                    None,
                )),
            })
            .collect::<Result<Vec<_>, _>>()?,
        Node::Map(items, _) => {
            ctx.check_keys(items, &["range"], &field)?;
            let Some((_, rp, r)) = items.first() else {
                return Err(ctx.err(
                    n.pos(),
                    &field,
                    "expected a list of values or {range: [start, end]}",
                    None,
                ));
            };
            let bad = || {
                ctx.err(
                    *rp,
                    &format!("{field}.range"),
                    "expected [start, end] integers (end excluded)",
                    Some("e.g. range: [0, 10] for 0…9".into()),
                )
            };
            let Node::Seq(ends, _) = r else {
                return Err(bad());
            };
            let [Node::Scalar(Scalar::Int(a), _), Node::Scalar(Scalar::Int(b), _)] =
                ends.as_slice()
            else {
                return Err(bad());
            };
            if b.checked_sub(*a).is_none_or(|n| n > 1_000_000) {
                return Err(ctx.err(
                    *rp,
                    &format!("{field}.range"),
                    "ranges are limited to 1,000,000 values",
                    None,
                ));
            }
            (*a..*b).map(Scalar::Int).collect()
        }
        other => {
            return Err(ctx.err(
                other.pos(),
                &field,
                format!(
                    "expected a list of values or {{range: [start, end]}}, found {}",
                    other.kind_name()
                ),
                None,
            ))
        }
    };
    if values.is_empty() {
        return Err(ctx.err(
            n.pos(),
            &field,
            format!("matrix axis `{name}` has no values"),
            Some("give at least one value; an empty axis would expand to no instances".into()),
        ));
    }
    let mut seen = std::collections::HashSet::with_capacity(values.len());
    for v in &values {
        let t = v.text();
        if !seen.insert(t.clone()) {
            return Err(ctx.err(n.pos(), &field, format!("value `{t}` appears twice"), None));
        }
    }
    Ok(values)
}

/// Replaces `${axis}` in a scalar by the cell's values. A scalar that is exactly `${axis}` takes the
/// value with its type; otherwise the result is a string.
fn interpolate(
    ctx: &Ctx,
    s: &Scalar,
    pos: Pos,
    field: &str,
    cell: &BTreeMap<&str, &Scalar>,
    all_axes: &[Axis],
) -> Result<Scalar, SpecError> {
    let Scalar::Str(text) = s else {
        return Ok(s.clone());
    };
    if !text.contains("${") {
        return Ok(s.clone());
    }
    let mut out = String::new();
    let mut rest = text.as_str();
    let mut whole: Option<Scalar> = None;
    while let Some(start) = rest.find("${") {
        out.push_str(&rest[..start]);
        let after = &rest[start + 2..];
        let end = after
            .find('}')
            .ok_or_else(|| ctx.err(pos, field, format!("unterminated `${{` in `{text}`"), None))?;
        let name = &after[..end];
        let v = cell.get(name).ok_or_else(|| {
            let hint = if all_axes.iter().any(|a| a.name == name) {
                format!("`{name}` is a matrix axis but this stage does not expand over it: add it to the stage's `foreach`")
            } else {
                axes_hint(name, all_axes)
            };
            ctx.err(pos, field, format!("undefined `${{{name}}}`"), Some(hint))
        })?;
        if start == 0 && end + 3 == rest.len() && out.is_empty() {
            whole = Some((*v).clone());
        }
        out.push_str(&v.text());
        rest = &after[end + 1..];
    }
    out.push_str(rest);
    Ok(whole.unwrap_or(Scalar::Str(out)))
}

/// The hint for an unknown axis `word`: the nearest axis, and every axis, or that there is none.
fn axes_hint(word: &str, axes: &[Axis]) -> String {
    if axes.is_empty() {
        return "the pipeline has no matrix axes: declare them under `matrix:` (e.g. `matrix: \
                {seed: {range: [0, 3]}}`)"
            .into();
    }
    let names = || axes.iter().map(|a| a.name.as_str());
    format!(
        "{}matrix axes: {}",
        crate::params::suggestion(word, names()),
        names().collect::<Vec<_>>().join(", ")
    )
}

fn param_value(
    ctx: &Ctx,
    n: &Node,
    field: &str,
    cell: &BTreeMap<&str, &Scalar>,
    axes: &[Axis],
) -> Result<ParamValue, SpecError> {
    match n {
        Node::Scalar(s, p) => Ok(ParamValue::Scalar(interpolate(
            ctx, s, *p, field, cell, axes,
        )?)),
        Node::Seq(items, _) => items
            .iter()
            .map(|i| match i {
                Node::Scalar(s, p) => interpolate(ctx, s, *p, field, cell, axes),
                other => Err(ctx.err(
                    other.pos(),
                    field,
                    format!("list params hold scalars, found {}", other.kind_name()),
                    None,
                )),
            })
            .collect::<Result<Vec<_>, _>>()
            .map(ParamValue::List),
        Node::Map(items, _) => items
            .iter()
            .map(|(k, _, v)| {
                param_value(ctx, v, &format!("{field}.{k}"), cell, axes).map(|v| (k.clone(), v))
            })
            .collect::<Result<Vec<_>, _>>()
            .map(ParamValue::Map),
    }
}

/// Parses, validates and expands a pipeline file's text, in phases that each check one part and
/// hand the next what it produced: header → axes → defaults → stages → wiring → expansion → keys.
/// A file with several mistakes reports the first one met, so the order of the phases (and of the
/// checks within each) is part of the behaviour; the `executor:` section is read between wiring
/// and expansion.
pub fn load(
    text: &str,
    file: &str,
    overrides: &[Override],
    registry: &Registry,
) -> Result<Pipeline, SpecError> {
    let ctx = Ctx { file };
    let root = parse_yaml(&ctx, text)?;
    let head = parse_header(&ctx, &root)?;
    let matrix = parse_axes(&ctx, &head, overrides)?;
    let defaults = parse_defaults(&ctx, &head, registry)?;
    let decls = parse_stages(&ctx, &head, &matrix, &defaults.params, overrides, registry)?;
    let stages = wire_stages(&ctx, decls)?;
    let executor = match head.section("executor") {
        Some((_, _, n)) => executor_spec(&ctx, n, registry)?,
        None => ExecutorSpec::default(),
    };
    let (instances, warnings) = expansion(&ctx, registry, &matrix, &defaults, &stages)?;
    let mut p = Pipeline {
        file: file.to_string(),
        name: head.name,
        axes: matrix.axes,
        stages,
        instances,
        executor,
        warnings,
    };
    p.assign_keys();
    Ok(p)
}

/// The top of a pipeline file once the header phase has checked it.
struct Header<'n> {
    /// The document's position: a missing section is reported there.
    pos: Pos,
    /// The top-level sections as written.
    sections: &'n [(String, Pos, Node)],
    name: String,
}

impl<'n> Header<'n> {
    /// The top-level section `key`, if written.
    fn section(&self, key: &str) -> Option<&'n (String, Pos, Node)> {
        self.sections.iter().find(|(n, _, _)| n == key)
    }
}

/// Header phase, first half: parses the text as YAML; a syntax error names the field path at its
/// position.
fn parse_yaml(ctx: &Ctx, text: &str) -> Result<Node, SpecError> {
    yaml::parse(text).map_err(|e| {
        let field = yaml::path_at(text, e.pos).unwrap_or_default();
        ctx.err(e.pos, &field, e.message, None)
    })
}

/// Header phase: checks that the document is a mapping of known sections with a valid `name`;
/// produces the sections and the name.
fn parse_header<'n>(ctx: &Ctx, root: &'n Node) -> Result<Header<'n>, SpecError> {
    let sections = ctx.map(root, "")?;
    ctx.check_keys(
        sections,
        &["name", "matrix", "defaults", "stages", "executor"],
        "",
    )?;
    let (name_pos, name) = match sections.iter().find(|(n, _, _)| n == "name") {
        Some((_, _, n)) => (n.pos(), ctx.string(n, "name")?),
        None => {
            return Err(ctx.err(
                root.pos(),
                "name",
                "missing `name`",
                Some(
                    "every pipeline has a name, used for data/runs/<name>/ and reports/<name>/"
                        .into(),
                ),
            ))
        }
    };
    if !valid_name(&name) {
        return Err(ctx.err(
            name_pos,
            "name",
            format!("`{name}` is not a valid pipeline name"),
            Some(format!(
                "use letters, digits, `_` and `-`, at most {MAX_NAME}"
            )),
        ));
    }
    Ok(Header {
        pos: root.pos(),
        sections,
        name,
    })
}

/// The matrix once the axes phase has checked it and applied `--set matrix.…`.
struct Matrix {
    axes: Vec<Axis>,
    /// Where each axis is declared, for the warning about an axis no stage expands over.
    at: Vec<Pos>,
    /// The axes `--set matrix.AXIS=…` replaced: `where` may name values they no longer have.
    overridden: Vec<String>,
}

/// Axes phase: checks each `matrix:` axis's name (usable as a manifest column) and values, then
/// applies the `--set matrix.AXIS=VALUES` overrides; produces the matrix the stages expand over.
fn parse_axes(ctx: &Ctx, head: &Header, overrides: &[Override]) -> Result<Matrix, SpecError> {
    let mut axes = Vec::new();
    let mut at = Vec::new();
    if let Some((_, _, m)) = head.section("matrix") {
        for (k, kp, v) in ctx.map(m, "matrix")? {
            at.push(*kp);
            let reserved = ["instance", "key", "dir"].contains(&k.as_str()) || k.ends_with("_path");
            if k.is_empty()
                || k.len() > MAX_NAME
                || reserved
                || !k.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
            {
                return Err(ctx.err(
                    *kp,
                    &format!("matrix.{k}"),
                    format!("`{k}` is not a usable axis name"),
                    Some(format!("use letters, digits and `_`, at most {MAX_NAME}; `instance`, `key`, `dir` and `*_path` are manifest columns")),
                ));
            }
            axes.push(Axis {
                name: k.clone(),
                values: axis_values(ctx, k, v)?,
            });
        }
    }
    let overridden = override_axes(ctx, &mut axes, overrides)?;
    Ok(Matrix {
        axes,
        at,
        overridden,
    })
}

/// Applies `--set matrix.AXIS=VALUES` (checked as the file's values are) and returns the names of
/// the axes it replaced. It runs before any stage reads the axes, so a reduced study
/// (`--set matrix.seed='{range: [0, 3]}'`) expands exactly as if the file said so.
fn override_axes(
    ctx: &Ctx,
    axes: &mut [Axis],
    overrides: &[Override],
) -> Result<Vec<String>, SpecError> {
    let mut overridden: Vec<String> = Vec::new();
    for o in overrides.iter().filter(|o| o.stage == MATRIX) {
        overridden.push(o.param.clone());
        let field = format!("{MATRIX}.{}", o.param);
        let Some(axis) = axes.iter_mut().find(|a| a.name == o.param) else {
            return Err(SpecError {
                file: "--set".into(),
                pos: Pos::default(),
                field,
                message: format!("no matrix axis `{}` in {}", o.param, ctx.file),
                hint: Some(axes_hint(&o.param, axes)),
            });
        };
        let node = relocate(
            yaml::parse(&o.value)
                .unwrap_or(Node::Scalar(Scalar::Str(o.value.clone()), Pos::default())),
        );
        // A single value is an axis of one value.
        let node = match node {
            Node::Scalar(..) => Node::Seq(vec![node.clone()], node.pos()),
            other => other,
        };
        axis.values = axis_values(ctx, &o.param, &node)?;
    }
    Ok(overridden)
}

/// The `defaults:` section once the defaults phase has checked it.
struct DefaultsSection {
    params: Defaults,
    /// Where each kind's entry is written (its kind's key), in file order.
    at: Vec<(String, Pos)>,
}

/// Defaults phase: checks that each `defaults:` entry names a known kind and is a mapping;
/// produces the params by kind (their values are checked when a stage, or
/// [`unused_defaults`], resolves them).
fn parse_defaults(
    ctx: &Ctx,
    head: &Header,
    registry: &Registry,
) -> Result<DefaultsSection, SpecError> {
    let mut params = Defaults::new();
    let mut at: Vec<(String, Pos)> = Vec::new();
    if let Some((_, _, d)) = head.section("defaults") {
        for (kind, p, v) in ctx.map(d, "defaults")? {
            at.push((kind.clone(), *p));
            if registry.find(kind).is_none() {
                return Err(ctx.err(
                    *p,
                    &format!("defaults.{kind}"),
                    format!("unknown stage kind `{kind}`"),
                    Some(kinds_hint(registry, kind)),
                ));
            }
            params.insert(
                kind.clone(),
                ctx.map(v, &format!("defaults.{kind}"))?.to_vec(),
            );
        }
    }
    Ok(DefaultsSection { params, at })
}

/// A stage as the stages phase declares it, with its inputs still by name and where each is
/// written: the wiring phase resolves them once every stage is known.
type Declared = (StageDecl, Vec<(String, Pos)>);

/// Stages phase: checks that `stages:` declares at least one stage and checks each
/// ([`stage_decl`]), then applies the `--set STAGE.PARAM=VALUE` overrides; produces the
/// declarations in file order.
fn parse_stages(
    ctx: &Ctx,
    head: &Header,
    matrix: &Matrix,
    defaults: &Defaults,
    overrides: &[Override],
    registry: &Registry,
) -> Result<Vec<Declared>, SpecError> {
    let Some((_, stages_pos, stages_node)) = head.section("stages") else {
        return Err(ctx.err(
            head.pos,
            "stages",
            "missing `stages`",
            Some("declare at least one stage".into()),
        ));
    };
    let stage_items = ctx.map(stages_node, "stages")?;
    if stage_items.is_empty() {
        return Err(ctx.err(*stages_pos, "stages", "no stages declared", None));
    }
    let mut decls = stage_items
        .iter()
        .map(|(sname, spos, snode)| {
            stage_decl(ctx, sname, *spos, snode, matrix, defaults, registry)
        })
        .collect::<Result<Vec<_>, _>>()?;
    override_params(ctx, &mut decls, overrides)?;
    Ok(decls)
}

/// One stage of `stages:`: checks its name, its keys, its `kind` (registered), `foreach`,
/// `where` and `resources`; produces its declaration with params as written over its kind's
/// defaults (their values are checked at expansion, per cell).
fn stage_decl(
    ctx: &Ctx,
    sname: &str,
    spos: Pos,
    snode: &Node,
    matrix: &Matrix,
    defaults: &Defaults,
    registry: &Registry,
) -> Result<Declared, SpecError> {
    let f = format!("stages.{sname}");
    if !valid_name(sname) {
        return Err(ctx.err(
            spos,
            &f,
            format!("`{sname}` is not a valid stage name"),
            Some(format!(
                "use letters, digits, `_` and `-`, at most {MAX_NAME}"
            )),
        ));
    }
    if sname == MATRIX {
        return Err(ctx.err(
            spos,
            &f,
            format!("`{MATRIX}` cannot name a stage"),
            Some("`--set matrix.AXIS=…` overrides a matrix axis; rename the stage".into()),
        ));
    }
    let items = ctx.map(snode, &f)?;
    ctx.check_keys(
        items,
        &["kind", "params", "inputs", "foreach", "where", "resources"],
        &f,
    )?;
    let field = |k: &str| items.iter().find(|(n, _, _)| n == k);
    let Some((_, _, kind_node)) = field("kind") else {
        return Err(ctx.err(
            spos,
            &format!("{f}.kind"),
            "missing `kind`",
            Some(kinds_hint(registry, "")),
        ));
    };
    let kind_name = ctx.string(kind_node, &format!("{f}.kind"))?;
    let kind = registry.find(&kind_name).ok_or_else(|| {
        ctx.err(
            kind_node.pos(),
            &format!("{f}.kind"),
            format!("unknown stage kind `{kind_name}`"),
            Some(kinds_hint(registry, &kind_name)),
        )
    })?;
    let foreach = match field("foreach") {
        Some((_, _, n)) => foreach_axes(ctx, n, &f, &matrix.axes)?,
        None => vec![],
    };
    let filter = match field("where") {
        Some((_, _, n)) => where_filter(ctx, n, &f, &foreach, matrix)?,
        None => vec![],
    };
    let inputs = match field("inputs") {
        Some((_, _, n)) => ctx.names(n, &format!("{f}.inputs"))?,
        None => vec![],
    };
    let (threads, slurm) = match field("resources") {
        Some((_, _, n)) => stage_resources(ctx, n, &f)?,
        None => (1, SlurmResources::default()),
    };
    let mut params: Vec<(String, Pos, Node)> =
        defaults.get(kind.kind()).cloned().unwrap_or_default();
    if let Some((_, _, n)) = field("params") {
        for (k, p, v) in ctx.map(n, &format!("{f}.params"))? {
            params.retain(|(d, _, _)| d != k);
            params.push((k.clone(), *p, v.clone()));
        }
    }
    Ok((
        StageDecl {
            name: sname.to_string(),
            pos: spos,
            kind,
            foreach,
            filter,
            inputs: vec![],
            params,
            threads,
            slurm,
        },
        inputs,
    ))
}

/// A stage's `foreach` (field `f.foreach`): checks each name is a matrix axis listed once;
/// produces the axis indices in matrix order.
fn foreach_axes(ctx: &Ctx, n: &Node, f: &str, axes: &[Axis]) -> Result<Vec<usize>, SpecError> {
    let mut foreach = Vec::new();
    for (a, p) in ctx.names(n, &format!("{f}.foreach"))? {
        let idx = axes.iter().position(|x| x.name == a).ok_or_else(|| {
            ctx.err(
                p,
                &format!("{f}.foreach"),
                format!("unknown matrix axis `{a}`"),
                Some(axes_hint(&a, axes)),
            )
        })?;
        if foreach.contains(&idx) {
            return Err(ctx.err(
                p,
                &format!("{f}.foreach"),
                format!("axis `{a}` listed twice"),
                None,
            ));
        }
        foreach.push(idx);
    }
    foreach.sort_unstable();
    Ok(foreach)
}

/// A stage's `where` (field `f.where`): checks each entry names a `foreach` axis and values of
/// it; produces, per axis, the value indices kept.
fn where_filter(
    ctx: &Ctx,
    n: &Node,
    f: &str,
    foreach: &[usize],
    matrix: &Matrix,
) -> Result<Vec<(usize, Vec<usize>)>, SpecError> {
    let axes = &matrix.axes;
    let mut filter = Vec::new();
    let wf = format!("{f}.where");
    for (a, p, values) in ctx.map(n, &wf)? {
        let field = format!("{wf}.{a}");
        let idx = axes
            .iter()
            .position(|x| x.name == *a)
            .filter(|i| foreach.contains(i))
            .ok_or_else(|| {
                ctx.err(
                    *p,
                    &field,
                    format!("`{a}` is not an axis this stage expands over"),
                    Some("`where` keeps some values of a `foreach` axis".into()),
                )
            })?;
        let listed: Vec<&Node> = match values {
            Node::Seq(items, _) => items.iter().collect(),
            other => vec![other],
        };
        if listed.is_empty() {
            return Err(ctx.err(
                values.pos(),
                &field,
                format!("lists no value of axis `{a}`: the stage would have no instance"),
                Some(format!(
                    "name the values to keep (of: {}), or remove `{a}` from `where`",
                    values_text(&axes[idx].values)
                )),
            ));
        }
        let mut keep = Vec::new();
        for v in listed {
            let Node::Scalar(sv, vp) = v else {
                return Err(ctx.err(v.pos(), &field, "values must be scalars", None));
            };
            let text = sv.text();
            let k = axes[idx].values.iter().position(|x| x.text() == text);
            // An axis narrowed by `--set matrix.…` keeps what `where` names of it: a
            // reduced study drops the values it no longer has instead of failing.
            if k.is_none() && matrix.overridden.contains(a) {
                continue;
            }
            let Some(k) = k else {
                return Err(ctx.err(
                    *vp,
                    &field,
                    format!("`{text}` is not a value of axis `{a}`"),
                    Some(format!("its values: {}", values_text(&axes[idx].values))),
                ));
            };
            keep.push(k);
        }
        filter.push((idx, keep));
    }
    Ok(filter)
}

/// A stage's `resources` (field `f.resources`): checks its keys and values; produces its threads
/// and its Slurm requests.
fn stage_resources(ctx: &Ctx, n: &Node, f: &str) -> Result<(usize, SlurmResources), SpecError> {
    let rf = format!("{f}.resources");
    let r = ctx.map(n, &rf)?;
    let mut known = vec!["threads"];
    known.extend_from_slice(SLURM_FIELDS);
    ctx.check_keys(r, &known, &rf)?;
    let threads = match r.iter().find(|(k, _, _)| k == "threads") {
        Some((_, _, t)) => ctx.int(t, &format!("{rf}.threads"), 1, 256)?,
        None => 1,
    };
    Ok((threads, slurm_fields(ctx, r, &rf)?))
}

/// Applies `--set STAGE.PARAM=VALUE` to the declared stages (checking the stage exists): the
/// value replaces the param as written, its positions marked as the command line's.
fn override_params(
    ctx: &Ctx,
    decls: &mut [Declared],
    overrides: &[Override],
) -> Result<(), SpecError> {
    for o in overrides.iter().filter(|o| o.stage != MATRIX) {
        let Some((d, _)) = decls.iter_mut().find(|(d, _)| d.name == o.stage) else {
            return Err(SpecError {
                file: "--set".into(),
                pos: Pos::default(),
                field: format!("{}.{}", o.stage, o.param),
                message: format!("no stage `{}` in {}", o.stage, ctx.file),
                hint: None,
            });
        };
        d.params.retain(|(k, _, _)| *k != o.param);
        let node = relocate(
            yaml::parse(&o.value)
                .unwrap_or(Node::Scalar(Scalar::Str(o.value.clone()), Pos::default())),
        );
        d.params
            .push((o.param.clone(), Pos { line: 0, col: 0 }, node));
    }
    Ok(())
}

/// Wiring phase: resolves each stage's inputs by name ([`resolve_inputs`]), checks their kinds
/// ([`check_input_kinds`]) and orders the stages so that inputs come first (a cycle is an
/// error); produces the stages in that order, their inputs as indices into it.
fn wire_stages(ctx: &Ctx, mut decls: Vec<Declared>) -> Result<Vec<StageDecl>, SpecError> {
    let names: Vec<String> = decls.iter().map(|(d, _)| d.name.clone()).collect();
    resolve_inputs(ctx, &mut decls, &names)?;
    check_input_kinds(ctx, &decls, &names)?;
    let order = topo_order(
        &decls
            .iter()
            .map(|(d, _)| d.inputs.clone())
            .collect::<Vec<_>>(),
    )
    .map_err(|cycle| {
        let (d, _) = &decls[cycle[0]];
        let path: Vec<&str> = cycle.iter().map(|&i| names[i].as_str()).collect();
        ctx.err(
            d.pos,
            &format!("stages.{}.inputs", d.name),
            format!("dependency cycle: {} → {}", path.join(" → "), path[0]),
            Some("remove one of these inputs".into()),
        )
    })?;
    let mut remap = vec![0; decls.len()];
    for (new, &old) in order.iter().enumerate() {
        remap[old] = new;
    }
    let mut sorted: Vec<StageDecl> = order.iter().map(|&i| decls[i].0.clone()).collect();
    for s in &mut sorted {
        s.inputs = s.inputs.iter().map(|&i| remap[i]).collect();
    }
    Ok(sorted)
}

/// Fills each declaration's `inputs` with the file-order indices of the stages it names: each
/// must be declared, not the stage itself, and listed once.
fn resolve_inputs(ctx: &Ctx, decls: &mut [Declared], names: &[String]) -> Result<(), SpecError> {
    for (d, inputs) in decls.iter_mut() {
        for (i, p) in inputs.iter() {
            let idx = names.iter().position(|n| n == i).ok_or_else(|| {
                ctx.err(
                    *p,
                    &format!("stages.{}.inputs", d.name),
                    format!("unknown input stage `{i}`"),
                    Some(format!(
                        "{}stages: {}",
                        crate::params::suggestion(i, names.iter().map(String::as_str)),
                        names.join(", ")
                    )),
                )
            })?;
            if idx
                == names
                    .iter()
                    .position(|n| *n == d.name)
                    .unwrap_or(usize::MAX)
            {
                return Err(ctx.err(
                    *p,
                    &format!("stages.{}.inputs", d.name),
                    "a stage cannot be its own input",
                    None,
                ));
            }
            if d.inputs.contains(&idx) {
                return Err(ctx.err(
                    *p,
                    &format!("stages.{}.inputs", d.name),
                    format!("input `{i}` listed twice"),
                    None,
                ));
            }
            d.inputs.push(idx);
        }
    }
    Ok(())
}

/// Checks that every input is of a kind its reader accepts (a kind that lists none reads any).
fn check_input_kinds(ctx: &Ctx, decls: &[Declared], names: &[String]) -> Result<(), SpecError> {
    for (d, inputs) in decls {
        let accepted = d.kind.input_kinds();
        for (&i, (_, p)) in d.inputs.iter().zip(inputs) {
            let k = decls[i].0.kind.kind();
            if !accepted.is_empty() && !accepted.contains(&k) {
                return Err(ctx.err(
                    *p,
                    &format!("stages.{}.inputs", d.name),
                    format!(
                        "stage kind `{}` cannot read `{}` (a `{k}` stage)",
                        d.kind.kind(),
                        names[i]
                    ),
                    Some(format!("it reads: {}", accepted.join(", "))),
                ));
            }
        }
    }
    Ok(())
}

/// Expansion phase: expands every stage over its cells into instances with resolved params and
/// inputs ([`expand`]) and checks the defaults of kinds no stage has ([`unused_defaults`]);
/// produces the instances and the warnings (axes no stage expands over, then unused defaults).
fn expansion(
    ctx: &Ctx,
    registry: &Registry,
    matrix: &Matrix,
    defaults: &DefaultsSection,
    stages: &[StageDecl],
) -> Result<(Vec<Instance>, Vec<String>), SpecError> {
    let instances = expand(ctx, &matrix.axes, stages, &defaults.params)?;
    let unused = unused_defaults(
        ctx,
        registry,
        &defaults.params,
        &defaults.at,
        stages,
        &matrix.axes,
    )?;
    let mut warnings = unused_axes(ctx, matrix, stages);
    warnings.extend(unused);
    Ok((instances, warnings))
}

/// A warning for each matrix axis no stage expands over: it is valid but has no effect.
fn unused_axes(ctx: &Ctx, matrix: &Matrix, stages: &[StageDecl]) -> Vec<String> {
    matrix
        .axes
        .iter()
        .zip(&matrix.at)
        .enumerate()
        .filter(|(a, _)| !stages.iter().any(|s| s.foreach.contains(a)))
        .map(|(_, (axis, pos))| {
            let n = axis.values.len();
            ctx.err(
                *pos,
                &format!("matrix.{}", axis.name),
                format!(
                    "no stage expands over axis `{}` ({n} value{}): it has no effect",
                    axis.name,
                    if n == 1 { "" } else { "s" }
                ),
                Some("add it to a stage's `foreach`, or remove it".into()),
            )
            .to_string()
        })
        .collect()
}

/// The `--set` prefix that overrides a matrix axis instead of a stage param.
const MATRIX: &str = "matrix";

/// The scheduler fields a stage's `resources`, an `executor.kinds` entry and `executor` share.
const SLURM_FIELDS: &[&str] = &["partition", "account", "time", "memory", "cpus", "pack"];

/// The scheduler fields of a mapping (other keys are checked by the caller).
fn slurm_fields(
    ctx: &Ctx,
    items: &[(String, Pos, Node)],
    field: &str,
) -> Result<SlurmResources, SpecError> {
    let mut r = SlurmResources::default();
    for (k, _, v) in items {
        let f = format!("{field}.{k}");
        let checked = |ok: fn(&str) -> bool, hint: &str| -> Result<Option<String>, SpecError> {
            let t = ctx.text(v, &f)?;
            if ok(&t) {
                Ok(Some(t))
            } else {
                Err(ctx.err(
                    v.pos(),
                    &f,
                    format!("`{t}` is not a valid {k}"),
                    Some(hint.into()),
                ))
            }
        };
        match k.as_str() {
            "partition" => {
                r.partition = checked(
                    resources::valid_name,
                    "a partition name, or several separated by commas",
                )?
            }
            "account" => r.account = checked(resources::valid_name, "an account name")?,
            "time" => {
                r.time = checked(
                    resources::valid_time,
                    "Slurm's --time syntax: minutes, HH:MM:SS or D-HH:MM:SS",
                )?
            }
            "memory" => {
                r.memory = checked(
                    resources::valid_memory,
                    "Slurm's --mem syntax: a number with an optional K, M, G or T suffix (2G)",
                )?
            }
            "cpus" => r.cpus = Some(ctx.int(v, &f, 1, 1024)?),
            "pack" => r.pack = Some(ctx.int(v, &f, 1, 100_000)?),
            _ => {}
        }
    }
    Ok(r)
}

/// `executor: local | slurm`, or a mapping with `type` and the Slurm executor's settings.
fn executor_spec(ctx: &Ctx, n: &Node, registry: &Registry) -> Result<ExecutorSpec, SpecError> {
    let parse_kind = |v: &Node, f: &str| -> Result<ExecutorKind, SpecError> {
        let t = ctx.string(v, f)?;
        t.parse()
            .map_err(|m: String| ctx.err(v.pos(), f, m, Some("local or slurm".into())))
    };
    let mut spec = ExecutorSpec::default();
    let items = match n {
        Node::Scalar(..) => {
            spec.kind = parse_kind(n, "executor")?;
            return Ok(spec);
        }
        other => ctx.map(other, "executor")?,
    };
    let mut known = vec![
        "type",
        "array_limit",
        "max_jobs",
        "array_size",
        "poll",
        "setup",
        "sbatch",
        "kinds",
    ];
    known.extend_from_slice(SLURM_FIELDS);
    ctx.check_keys(items, &known, "executor")?;
    let s = &mut spec.slurm;
    s.defaults = slurm_fields(ctx, items, "executor")?;
    for (k, _, v) in items {
        let f = format!("executor.{k}");
        match k.as_str() {
            "type" => spec.kind = parse_kind(v, &f)?,
            "array_limit" => s.array_limit = ctx.int(v, &f, 1, 1_000_000)?,
            "max_jobs" => s.max_jobs = ctx.int(v, &f, 1, 10_000_000)?,
            "array_size" => s.array_size = ctx.int(v, &f, 1, 4_000_000)?,
            "poll" => {
                s.poll_seconds = match v {
                    Node::Scalar(Scalar::Int(i), _) if (1..=3600).contains(i) => *i as f64,
                    Node::Scalar(Scalar::Float(x), _) if (0.05..=3600.0).contains(x) => *x,
                    other => {
                        return Err(ctx.err(
                            other.pos(),
                            &f,
                            "expected seconds from 0.05 to 3600",
                            None,
                        ))
                    }
                }
            }
            "setup" => s.setup = ctx.strings(v, &f)?,
            "sbatch" => {
                s.sbatch = ctx.strings(v, &f)?;
                if let Some(bad) = s.sbatch.iter().find(|a| !a.starts_with("--")) {
                    return Err(ctx.err(
                        v.pos(),
                        &f,
                        format!("`{bad}` is not a long sbatch option"),
                        Some("write options as --name=value, e.g. --qos=short".into()),
                    ));
                }
            }
            "kinds" => {
                for (kind, kp, kv) in ctx.map(v, &f)? {
                    let kf = format!("{f}.{kind}");
                    if registry.find(kind).is_none() {
                        return Err(ctx.err(
                            *kp,
                            &kf,
                            format!("unknown stage kind `{kind}`"),
                            Some(kinds_hint(registry, kind)),
                        ));
                    }
                    let r = ctx.map(kv, &kf)?;
                    ctx.check_keys(r, SLURM_FIELDS, &kf)?;
                    s.kinds.insert(kind.clone(), slurm_fields(ctx, r, &kf)?);
                }
            }
            _ => {}
        }
    }
    Ok(spec)
}

/// Marks every position of an override's value as coming from the command line (line 0).
fn relocate(n: Node) -> Node {
    let cli = Pos { line: 0, col: 0 };
    match n {
        Node::Scalar(v, _) => Node::Scalar(v, cli),
        Node::Seq(items, _) => Node::Seq(items.into_iter().map(relocate).collect(), cli),
        Node::Map(items, _) => Node::Map(
            items
                .into_iter()
                .map(|(k, _, v)| (k, cli, relocate(v)))
                .collect(),
            cli,
        ),
    }
}

/// The known kinds, after the nearest to a misspelt `asked` if any.
fn kinds_hint(registry: &Registry, asked: &str) -> String {
    let names: Vec<&str> = registry.kinds().iter().map(|k| k.kind()).collect();
    format!(
        "{}stage kinds: {}",
        crate::params::suggestion(asked, names),
        registry.names()
    )
}

/// Kahn's algorithm over `inputs[i]` (the stages `i` reads); `Err` holds one cycle.
fn topo_order(inputs: &[Vec<usize>]) -> Result<Vec<usize>, Vec<usize>> {
    let n = inputs.len();
    let mut indegree: Vec<usize> = inputs.iter().map(Vec::len).collect();
    let mut order = Vec::with_capacity(n);
    let mut ready: Vec<usize> = (0..n).rev().filter(|&i| indegree[i] == 0).collect();
    while let Some(i) = ready.pop() {
        order.push(i);
        for j in (0..n).rev() {
            if inputs[j].contains(&i) {
                indegree[j] -= inputs[j].iter().filter(|&&x| x == i).count();
                if indegree[j] == 0 {
                    ready.push(j);
                }
            }
        }
    }
    if order.len() == n {
        return Ok(order);
    }
    // Walk back along inputs from an unfinished stage until a stage repeats.
    let mut path = vec![(0..n).find(|i| !order.contains(i)).unwrap_or(0)];
    loop {
        let last = *path.last().unwrap_or(&0);
        let next = inputs[last]
            .iter()
            .copied()
            .find(|i| !order.contains(i))
            .unwrap_or(last);
        if let Some(k) = path.iter().position(|&p| p == next) {
            let mut cycle: Vec<usize> = path[k..].to_vec();
            cycle.reverse();
            return Err(cycle);
        }
        path.push(next);
    }
}

/// Every cell of the product of `axes_idx` axes, in matrix order (last axis fastest).
fn cells(axes: &[Axis], axes_idx: &[usize]) -> Vec<Vec<usize>> {
    let mut out = vec![vec![]];
    for &a in axes_idx {
        let mut next = Vec::with_capacity(out.len() * axes[a].values.len());
        for c in &out {
            for v in 0..axes[a].values.len() {
                let mut c2 = c.clone();
                c2.push(v);
                next.push(c2);
            }
        }
        out = next;
    }
    out
}

/// Most instances one pipeline may expand to (a guard against a matrix typo exhausting memory).
pub const MAX_INSTANCES: usize = 1_000_000;

/// Checks the `defaults:` entries of kinds no stage has as a stage of that kind would (an error
/// at the param's line and column), and returns a warning for each: they have no effect. A
/// value that interpolates an axis (`${seed}`) is left to the stages that would expand it.
fn unused_defaults(
    ctx: &Ctx,
    registry: &Registry,
    defaults: &Defaults,
    defaults_at: &[(String, Pos)],
    stages: &[StageDecl],
    axes: &[Axis],
) -> Result<Vec<String>, SpecError> {
    fn interpolates(n: &Node) -> bool {
        match n {
            Node::Scalar(Scalar::Str(s), _) => s.contains("${"),
            Node::Scalar(..) => false,
            Node::Seq(items, _) => items.iter().any(interpolates),
            Node::Map(items, _) => items.iter().any(|(_, _, v)| interpolates(v)),
        }
    }
    let mut warnings = Vec::new();
    for (kind, at) in defaults_at {
        if stages.iter().any(|s| s.kind.kind() == kind) {
            continue;
        }
        let (Some(stage), Some(entries)) = (registry.find(kind), defaults.get(kind)) else {
            continue;
        };
        let mut values = Vec::new();
        for (k, _, node) in entries.iter().filter(|(_, _, n)| !interpolates(n)) {
            let field = format!("defaults.{kind}.{k}");
            values.push((
                k.clone(),
                param_value(ctx, node, &field, &BTreeMap::new(), axes)?,
            ));
        }
        stage.resolve(&values).map_err(|e| {
            let pos = entries
                .iter()
                .find(|(k, _, _)| *k == e.param)
                .map_or(*at, |(_, p, _)| *p);
            ctx.err(
                pos,
                &format!("defaults.{kind}.{}", e.param),
                e.message,
                e.hint,
            )
        })?;
        warnings.push(
            ctx.err(
                *at,
                &format!("defaults.{kind}"),
                format!("no stage is of kind `{kind}`: these defaults have no effect"),
                Some("add a stage of that kind, or remove the entry".into()),
            )
            .to_string(),
        );
    }
    Ok(warnings)
}

/// Params a stage took from `defaults:`, by kind: their errors name `defaults.<kind>.<param>`.
type Defaults = BTreeMap<String, Vec<(String, Pos, Node)>>;

/// The path an error about param `k` (written at `pos`) of stage `s` names: where it was written.
fn param_field(s: &StageDecl, defaults: &Defaults, k: &str, pos: Pos) -> String {
    let kind = s.kind.kind();
    let from_defaults = defaults
        .get(kind)
        .is_some_and(|d| d.iter().any(|(dk, dp, _)| dk == k && *dp == pos));
    if from_defaults {
        format!("defaults.{kind}.{k}")
    } else {
        format!("stages.{}.params.{k}", s.name)
    }
}

fn expand(
    ctx: &Ctx,
    axes: &[Axis],
    stages: &[StageDecl],
    defaults: &Defaults,
) -> Result<Vec<Instance>, SpecError> {
    let mut total = 0usize;
    for s in stages {
        let n = s
            .foreach
            .iter()
            .try_fold(1usize, |acc, &a| acc.checked_mul(axes[a].values.len()));
        total = n.and_then(|n| total.checked_add(n)).unwrap_or(usize::MAX);
        if total > MAX_INSTANCES {
            return Err(ctx.err(
                s.pos,
                &format!("stages.{}.foreach", s.name),
                format!("the pipeline would expand to more than {MAX_INSTANCES} instances"),
                Some("check the matrix ranges and foreach lists".into()),
            ));
        }
    }
    let mut instances: Vec<Instance> = Vec::new();
    // Per stage: (first instance index, the value indices of each of its instances).
    let mut layout: Vec<(usize, Vec<Vec<usize>>)> = Vec::new();
    for (si, s) in stages.iter().enumerate() {
        let first = instances.len();
        let stage_cells: Vec<Vec<usize>> = cells(axes, &s.foreach)
            .into_iter()
            .filter(|c| {
                s.filter.iter().all(|(a, keep)| {
                    s.foreach
                        .iter()
                        .position(|x| x == a)
                        .is_some_and(|pos| keep.contains(&c[pos]))
                })
            })
            .collect();
        for c in &stage_cells {
            let cell: BTreeMap<&str, &Scalar> = s
                .foreach
                .iter()
                .zip(c)
                .map(|(&a, &v)| (axes[a].name.as_str(), &axes[a].values[v]))
                .collect();
            let mut values = Vec::with_capacity(s.params.len());
            for (k, p, node) in &s.params {
                let field = param_field(s, defaults, k, *p);
                values.push((k.clone(), param_value(ctx, node, &field, &cell, axes)?));
            }
            let cell_text: Vec<(String, String)> = s
                .foreach
                .iter()
                .zip(c)
                .map(|(&a, &v)| (axes[a].name.clone(), axes[a].values[v].text()))
                .collect();
            let id = if cell_text.is_empty() {
                s.name.clone()
            } else {
                let inner: Vec<String> =
                    cell_text.iter().map(|(a, v)| format!("{a}={v}")).collect();
                format!("{}[{}]", s.name, inner.join(","))
            };
            let blame = |e: super::stage::ParamError| {
                let written = s.params.iter().find(|(k, _, _)| *k == e.param);
                let pos = written.map_or(s.pos, |(_, p, _)| *p);
                let field = match written {
                    Some((k, p, _)) => param_field(s, defaults, k, *p),
                    None if e.param.is_empty() => format!("stages.{}.params", s.name),
                    None => format!("stages.{}.params.{}", s.name, e.param),
                };
                let message = if cell_text.is_empty() {
                    e.message
                } else {
                    format!("{} (in instance {id})", e.message)
                };
                ctx.err(pos, &field, message, e.hint)
            };
            let params = s.kind.resolve(&values).map_err(blame)?;
            // Inputs: upstream instances that agree on the shared axes.
            let mut inputs = Vec::new();
            for &u in &s.inputs {
                let (ufirst, ucells) = &layout[u];
                for (k, uc) in ucells.iter().enumerate() {
                    let agrees = stages[u].foreach.iter().zip(uc).all(|(a, v)| {
                        s.foreach
                            .iter()
                            .position(|x| x == a)
                            .is_none_or(|pos| c[pos] == *v)
                    });
                    if agrees {
                        inputs.push(ufirst + k);
                    }
                }
            }
            let upstream: Vec<(&str, &Canonical)> = inputs
                .iter()
                .map(|&i| {
                    let u: &Instance = &instances[i];
                    (stages[u.stage].kind.kind(), &u.params)
                })
                .collect();
            s.kind.check_inputs(&params, &upstream).map_err(blame)?;
            instances.push(Instance {
                stage: si,
                cell: cell_text,
                id,
                params,
                inputs,
                key: String::new(),
            });
        }
        layout.push((first, stage_cells));
    }
    Ok(instances)
}

/// Largest pipeline file read (16 MiB). The biggest shipped pipeline is a few kilobytes; the cap
/// stops a wrong path (`/dev/zero`, a data file) from being read into memory whole.
pub const MAX_FILE_BYTES: u64 = 16 << 20;

/// Reads and loads a pipeline file.
pub fn load_file(
    path: &std::path::Path,
    overrides: &[Override],
    registry: &Registry,
) -> Result<Pipeline, SpecError> {
    let file = path.display().to_string();
    let text = read_text(path, &file)?;
    load(&text, &file, overrides, registry)
}

/// A pipeline file's text: at most [`MAX_FILE_BYTES`], UTF-8 (the error names the first bad byte's
/// line, column and offset).
fn read_text(path: &std::path::Path, file: &str) -> Result<String, SpecError> {
    use std::io::Read;
    let fail = |pos: Pos, message: String, hint: Option<String>| SpecError {
        file: file.to_string(),
        pos,
        field: String::new(),
        message,
        hint,
    };
    // No position: the file itself could not be read.
    let unread = |e: std::io::Error| {
        fail(
            Pos::default(),
            format!("cannot read the pipeline file: {e}"),
            None,
        )
    };
    let too_big = || {
        fail(
            Pos::default(),
            format!(
                "the file is larger than {} MiB, too large for a pipeline file",
                MAX_FILE_BYTES >> 20
            ),
            Some("is this the pipeline file? pipeline files are a few kilobytes of YAML".into()),
        )
    };
    let f = std::fs::File::open(path).map_err(unread)?;
    if f.metadata().map_err(unread)?.len() > MAX_FILE_BYTES {
        return Err(too_big());
    }
    let mut bytes = Vec::new();
    f.take(MAX_FILE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(unread)?;
    if bytes.len() as u64 > MAX_FILE_BYTES {
        return Err(too_big());
    }
    String::from_utf8(bytes).map_err(|e| {
        let good = e.utf8_error().valid_up_to();
        let bytes = e.as_bytes();
        let before = String::from_utf8_lossy(&bytes[..good]);
        let line = before.matches('\n').count() + 1;
        let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
        fail(
            Pos { line, col },
            format!(
                "the file is not UTF-8 text: byte 0x{:02X} at offset {good} does not decode",
                bytes[good]
            ),
            Some("save the pipeline file as UTF-8".into()),
        )
    })
}

/// An axis's values as a message lists them (`0, 1, 2`).
fn values_text(values: &[Scalar]) -> String {
    values
        .iter()
        .map(Scalar::text)
        .collect::<Vec<_>>()
        .join(", ")
}
