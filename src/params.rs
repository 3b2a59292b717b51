//! Typed, documented parameters: one struct per set of parameters (a stage kind's, a training
//! run's) is the single definition of their names, types, defaults and docs. Pipeline files and
//! `--set` values reach it through serde (unknown names are errors), the cache key is its canonical
//! serialisation, and `mwm-pipe params` prints its docs.
//!
//! Declare a struct with [`params_struct!`](crate::params_struct) and implement `Default` with the
//! paper's values; a param whose values are names is an enum whose names [`named!`](crate::named)
//! writes once.

use crate::yaml::Scalar;
use serde::de::{self, Deserializer};
use serde::Deserialize;
use serde_json::Value;

/// A parameter problem: which parameter (empty when not tied to one), what, and what to do.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamError {
    pub param: String,
    pub message: String,
    pub hint: Option<String>,
}

/// A problem with `param`, and what to give instead.
pub fn bad(param: &str, message: String, hint: &str) -> ParamError {
    ParamError {
        param: param.into(),
        message,
        hint: Some(hint.into()),
    }
}

/// One parameter as `mwm-pipe params` lists it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParamDoc {
    pub name: &'static str,
    pub ty: String,
    /// The default as JSON text.
    pub default: String,
    pub doc: String,
}

/// A params struct that can list its parameters.
pub trait Documented {
    fn docs() -> Vec<ParamDoc>;
}

/// How a parameter's type is described to users.
pub trait ParamType {
    fn name() -> String;
}

macro_rules! param_type {
    ($name:literal: $($t:ty),*) => {
        $(impl ParamType for $t {
            fn name() -> String {
                $name.into()
            }
        })*
    };
}
param_type!("integer ≥ 0": u32, u64, usize);
param_type!("number": f32, f64);
param_type!("boolean": bool);
param_type!("text": String);

impl<T: ParamType> ParamType for Option<T> {
    fn name() -> String {
        format!("{} or null", T::name())
    }
}

impl<T: ParamType> ParamType for std::collections::BTreeMap<String, T> {
    fn name() -> String {
        format!("mapping of names to {}", T::name())
    }
}

impl<T: ParamType> ParamType for Vec<T> {
    fn name() -> String {
        format!("list of {}", T::name())
    }
}

/// JSON text of a value (defaults in docs).
pub fn json_text<T: serde::Serialize>(v: &T) -> String {
    serde_json::to_string(v).unwrap_or_else(|_| "?".into())
}

/// Doc-comment lines joined into one paragraph.
pub fn join_doc(lines: &[&str]) -> String {
    lines.iter().map(|l| l.trim()).collect::<Vec<_>>().join(" ")
}

/// Declares a parameters struct: serde with unknown fields denied and every missing field taken from
/// `Default`, plus [`Documented`] from the fields' doc comments, types and defaults. Every field
/// needs a doc comment. Fields marked `#[flatten]` (first) are shared fragments, themselves
/// declared with this macro: their params appear at this level, listed first with their own docs
/// and defaults (e.g. [`CheckpointSelection`]).
#[macro_export]
macro_rules! params_struct {
    (
        $(#[$smeta:meta])*
        pub struct $name:ident {
            $(
                #[flatten]
                pub $ffield:ident: $fty:ty,
            )*
            $(
                $(#[doc = $doc:literal])+
                $(#[serde($($attr:tt)*)])*
                pub $field:ident: $ty:ty,
            )*
        }
    ) => {
        $(#[$smeta])*
        #[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
        #[serde(deny_unknown_fields, default)]
        pub struct $name {
            $(
                #[serde(flatten)]
                pub $ffield: $fty,
            )*
            $(
                $(#[doc = $doc])+
                $(#[serde($($attr)*)])*
                pub $field: $ty,
            )*
        }

        impl $crate::params::Documented for $name {
            fn docs() -> Vec<$crate::params::ParamDoc> {
                #[allow(unused_variables)]
                let d = <Self as Default>::default();
                #[allow(unused_mut)]
                let mut docs: Vec<$crate::params::ParamDoc> = Vec::new();
                $(docs.extend(<$fty as $crate::params::Documented>::docs());)*
                docs.extend([$(
                    $crate::params::ParamDoc {
                        name: stringify!($field),
                        ty: <$ty as $crate::params::ParamType>::name(),
                        default: $crate::params::json_text(&d.$field),
                        doc: $crate::params::join_doc(&[$($doc),+]),
                    },
                )*]);
                docs
            }
        }
    };
}

/// Gives a fieldless enum its one spelling: each variant with the name that pipeline files, tables
/// and cache keys write. From that one list come `ALL` (its length counted from the list, not
/// typed), `name()` (a match with no wildcard: a new variant does not compile until it is named
/// here), `Display` as the name, and `text` as the type `mwm-pipe params` shows (the field's doc
/// lists the names, and a test of the params struct checks that it does). With a `what` (`"a code
/// revision"`) also `FromStr`, whose error names the value, what it should be and every name;
/// `named!(@serde T)` adds `Serialize` and `Deserialize` as the name, read through `FromStr`.
///
/// ```compile_fail
/// // A variant the list leaves out does not compile (`name()`'s match is not exhaustive):
/// #[derive(Clone, Copy)]
/// enum Shape { Round, Square, Star }
/// mwm_pipe::named!(Shape { Round => "round", Square => "square" });
/// ```
///
/// ```
/// // Listed, it does; the names read back and are listed in errors.
/// #[derive(Clone, Copy, Debug, PartialEq)]
/// enum Shape { Round, Square, Star }
/// mwm_pipe::named!(Shape, "a shape" { Round => "round", Square => "square", Star => "star" });
/// assert_eq!(Shape::ALL.len(), 3);
/// assert_eq!("star".parse::<Shape>(), Ok(Shape::Star));
/// assert_eq!(
///     "oval".parse::<Shape>().unwrap_err(),
///     "`oval` is not a shape: expected round, square or star"
/// );
/// ```
#[macro_export]
macro_rules! named {
    (@serde $ty:ident) => {
        impl ::serde::Serialize for $ty {
            fn serialize<S: ::serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_str(self.name())
            }
        }

        impl<'de> ::serde::Deserialize<'de> for $ty {
            fn deserialize<D: ::serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                let text = <String as ::serde::Deserialize>::deserialize(d)?;
                text.parse().map_err(::serde::de::Error::custom)
            }
        }
    };
    ($ty:ident { $($variant:ident => $name:literal),+ $(,)? }) => {
        impl $ty {
            /// Every value, in the order of its names.
            pub const ALL: [$ty; [$($name),+].len()] = [$($ty::$variant),+];

            /// The name pipeline files, tables and cache keys write.
            pub fn name(self) -> &'static str {
                match self {
                    $($ty::$variant => $name,)+
                }
            }
        }

        impl ::std::fmt::Display for $ty {
            fn fmt(&self, f: &mut ::std::fmt::Formatter<'_>) -> ::std::fmt::Result {
                f.write_str(self.name())
            }
        }

        impl $crate::params::ParamType for $ty {
            fn name() -> String {
                <String as $crate::params::ParamType>::name()
            }
        }
    };
    ($ty:ident, $what:literal { $($variant:ident => $name:literal),+ $(,)? }) => {
        $crate::named!($ty { $($variant => $name),+ });

        impl ::std::str::FromStr for $ty {
            type Err = String;
            fn from_str(s: &str) -> Result<Self, String> {
                $ty::ALL.into_iter().find(|v| v.name() == s).ok_or_else(|| {
                    format!(
                        "`{s}` is not {}: expected {}",
                        $what,
                        $crate::params::either(&$ty::ALL.map($ty::name))
                    )
                })
            }
        }
    };
}

/// Names as a reader lists the choices: `a`, `a or b`, `a, b or c`.
pub fn either(names: &[&str]) -> String {
    match names {
        [] => String::new(),
        [one] => (*one).to_string(),
        [rest @ .., last] => format!("{} or {last}", rest.join(", ")),
    }
}

/// An f32 as the f64 with the same shortest decimal (7e-4, not 0.000699999975…), so params that
/// train as 32-bit floats are written as they were given, and equal floats give equal keys.
pub fn decimal(x: f32) -> f64 {
    x.to_string().parse().unwrap_or(f64::from(x))
}

/// serde `serialize_with` for a param that trains as a 32-bit float: its [`decimal`].
pub fn f32_decimal<S: serde::Serializer>(x: &f32, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_f64(decimal(*x))
}

/// serde `deserialize_with` for a param that trains as a 32-bit float: a number beyond that range
/// is named as written, not as the `inf` (or 0) it would become.
pub fn f32_param<'de, D: Deserializer<'de>>(d: D) -> Result<f32, D::Error> {
    let v = f64::deserialize(d)?;
    if v.is_finite() && v.abs() > f64::from(f32::MAX) {
        return Err(de::Error::custom(format!(
            "{v:e} is beyond the range of a 32-bit float (±3.4e38), which it trains as"
        )));
    }
    let x = v as f32;
    if v != 0.0 && x == 0.0 {
        return Err(de::Error::custom(format!(
            "{v:e} is too small for a 32-bit float (the smallest is ≈1.4e-45), which it trains \
             as: it would be 0"
        )));
    }
    Ok(x)
}

params_struct! {
    /// Which checkpoints of a `train` or `checkpoint` input a stage analyses: a fragment of the
    /// params of every kind that selects checkpoints. Neither given = every checkpoint of a
    /// checkpoint input, or the paper's eight (§E.1) of a train input.
    #[derive(Default)]
    pub struct CheckpointSelection {
        /// Env steps: for each, the saved update nearest to it. Neither this nor `updates` = every
        /// checkpoint of a checkpoint input, or the paper's eight (§E.1) of a train input.
        #[serde(deserialize_with = "opt_counts")]
        pub steps: Option<Vec<u64>>,
        /// Update indices, each of which must have a checkpoint.
        #[serde(deserialize_with = "opt_counts")]
        pub updates: Option<Vec<u64>>,
    }
}

impl CheckpointSelection {
    /// At most one of `steps` and `updates`, and not an empty list.
    pub fn check(&self) -> Result<(), ParamError> {
        let err = |param: &str, message: &str| {
            Err(ParamError {
                param: param.into(),
                message: message.into(),
                hint: Some(format!("a list of {param}, e.g. [0, 1e5, 2e5]")),
            })
        };
        match (&self.steps, &self.updates) {
            (Some(_), Some(_)) => err("updates", "give either `steps` or `updates`, not both"),
            (Some(v), None) if v.is_empty() => err("steps", "needs at least one step"),
            (None, Some(v)) if v.is_empty() => err("updates", "needs at least one update"),
            _ => Ok(()),
        }
    }
}

/// A whole number written as an integer, as a float with no fraction (`3e6`), or as text with `_`
/// separators or float notation (`"3_000_000"`, `"3e6"`), so equal counts give equal keys; else why not.
fn whole(v: &serde_json::Value) -> Result<u64, String> {
    let float = match v {
        serde_json::Value::Number(n) => match n.as_u64() {
            Some(u) => return Ok(u),
            None => n.as_f64(),
        },
        serde_json::Value::String(s) => {
            let plain = s.trim().replace('_', "");
            match plain.parse::<u64>() {
                Ok(u) => return Ok(u),
                Err(_) => plain.parse::<f64>().ok(),
            }
        }
        _ => None,
    };
    match float {
        Some(f) if f.is_finite() && f >= 0.0 && f.fract() == 0.0 => {
            if f < 1.8e19 {
                Ok(f as u64)
            } else {
                Err(format!("{v} is too large"))
            }
        }
        _ => Err(format!("{v} is not a whole number ≥ 0")),
    }
}

fn to_count<T: TryFrom<u64>, E: de::Error>(v: &serde_json::Value) -> Result<T, E> {
    let n = whole(v).map_err(E::custom)?;
    T::try_from(n).map_err(|_| E::custom(format!("{n} is too large")))
}

/// serde `deserialize_with` for counts (see [`whole`]).
pub fn count<'de, D: Deserializer<'de>, T: TryFrom<u64>>(d: D) -> Result<T, D::Error> {
    to_count(&serde_json::Value::deserialize(d)?)
}

/// [`count`] for an optional count.
pub fn opt_count<'de, D: Deserializer<'de>, T: TryFrom<u64>>(d: D) -> Result<Option<T>, D::Error> {
    match serde_json::Value::deserialize(d)? {
        serde_json::Value::Null => Ok(None),
        v => to_count(&v).map(Some),
    }
}

/// [`count`] for an optional list of counts (a single count is a list of one).
pub fn opt_counts<'de, D: Deserializer<'de>, T: TryFrom<u64>>(
    d: D,
) -> Result<Option<Vec<T>>, D::Error> {
    match serde_json::Value::deserialize(d)? {
        serde_json::Value::Null => Ok(None),
        serde_json::Value::Array(items) => items
            .iter()
            .map(to_count)
            .collect::<Result<_, _>>()
            .map(Some),
        v => to_count(&v).map(|n| Some(vec![n])),
    }
}

/// An error unless the count `value` of `param` is at most `max`: every size-like param has a
/// bound, so no value asks for more than a machine could give before the run checks it.
pub fn at_most(param: &str, value: u64, max: u64, what: &str) -> Result<(), ParamError> {
    if value > max {
        return Err(ParamError {
            param: param.into(),
            message: format!("{value} is more than {max}, the most {what}"),
            hint: Some(format!("a count from 1 to {max}")),
        });
    }
    Ok(())
}

/// The candidate nearest to a misspelt `word`, as cargo suggests: within an edit distance of a
/// third of its length (at least 1), or containing it / contained in it; `None` if nothing is near.
pub fn did_you_mean<'a>(
    word: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> Option<&'a str> {
    let limit = (word.chars().count() / 3).max(1);
    candidates
        .into_iter()
        .filter(|c| *c != word)
        .map(|c| (edit_distance(word, c), c))
        .filter(|&(d, c)| {
            d <= limit
                || (word.len() >= 3 && (c.contains(word) || word.contains(c)) && c.len() >= 3)
        })
        .min_by_key(|&(d, c)| (d, c.len()))
        .map(|(_, c)| c)
}

/// Edit distance over characters, a swap of neighbours counting one edit (optimal string
/// alignment): `trian` is one edit from `train`.
fn edit_distance(a: &str, b: &str) -> usize {
    let (a, b): (Vec<char>, Vec<char>) = (a.chars().collect(), b.chars().collect());
    let mut d = vec![vec![0usize; b.len() + 1]; a.len() + 1];
    for (i, row) in d.iter_mut().enumerate() {
        row[0] = i;
    }
    for (j, cell) in d[0].iter_mut().enumerate() {
        *cell = j;
    }
    for i in 1..=a.len() {
        for j in 1..=b.len() {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            let mut best = (d[i - 1][j] + 1)
                .min(d[i][j - 1] + 1)
                .min(d[i - 1][j - 1] + cost);
            if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                best = best.min(d[i - 2][j - 2] + 1);
            }
            d[i][j] = best;
        }
    }
    d[a.len()][b.len()]
}

/// `did you mean `x`? ` for a hint, or nothing.
pub fn suggestion<'a>(word: &str, candidates: impl IntoIterator<Item = &'a str>) -> String {
    did_you_mean(word, candidates).map_or_else(String::new, |c| format!("did you mean `{c}`? "))
}

/// Parses a JSON object into `T`, naming the offending parameter.
pub fn from_object<T: serde::de::DeserializeOwned + Documented>(
    object: serde_json::Map<String, serde_json::Value>,
) -> Result<T, ParamError> {
    let known = || {
        Some(format!(
            "known parameters: {}",
            T::docs()
                .iter()
                .map(|d| d.name)
                .collect::<Vec<_>>()
                .join(", ")
        ))
    };
    for k in object.keys() {
        if !T::docs().iter().any(|d| d.name == k) {
            let docs = T::docs();
            return Err(ParamError {
                param: k.clone(),
                message: "unknown parameter".into(),
                hint: known().map(|h| format!("{}{h}", suggestion(k, docs.iter().map(|d| d.name)))),
            });
        }
    }
    let culprit = |object: &serde_json::Map<String, serde_json::Value>| {
        // serde reads a flattened fragment's params after the others, outside the path it
        // tracks; the culprit is the one param that does not parse on its own (all have defaults).
        object
            .iter()
            .find(|(k, v)| {
                let alone = std::iter::once(((*k).clone(), (*v).clone())).collect();
                serde_json::from_value::<T>(serde_json::Value::Object(alone)).is_err()
            })
            .map(|(k, _)| k.clone())
            .unwrap_or_default()
    };
    serde_path_to_error::deserialize(serde_json::Value::Object(object.clone())).map_err(|e| {
        let param = e
            .path()
            .iter()
            .next()
            .map(|s| s.to_string())
            .filter(|s| s != "?")
            .unwrap_or_else(|| culprit(&object));
        let doc = T::docs().into_iter().find(|d| d.name == param);
        ParamError {
            message: e.into_inner().to_string(),
            hint: doc.map(|d| format!("expected {}: {}", d.ty, d.doc)),
            param,
        }
    })
}

/// One param as written in the pipeline (after `${axis}` interpolation).
#[derive(Debug, Clone, PartialEq)]
pub enum ParamValue {
    Scalar(Scalar),
    List(Vec<Scalar>),
    /// A mapping (e.g. the report's per-figure `figures:` styles), keys in file order.
    Map(Vec<(String, ParamValue)>),
}

fn scalar_json(s: &Scalar) -> Value {
    match s {
        Scalar::Null => Value::Null,
        Scalar::Bool(b) => Value::Bool(*b),
        Scalar::Int(i) => Value::from(*i),
        Scalar::Float(f) => Value::from(*f),
        Scalar::Str(s) => Value::String(s.clone()),
    }
}

impl ParamValue {
    /// The value as JSON, as serde reads it into a kind's params struct.
    pub fn json(&self) -> Value {
        match self {
            ParamValue::Scalar(s) => scalar_json(s),
            ParamValue::List(items) => Value::Array(items.iter().map(scalar_json).collect()),
            ParamValue::Map(items) => {
                Value::Object(items.iter().map(|(k, v)| (k.clone(), v.json())).collect())
            }
        }
    }
}

/// `key=value` pairs (`--set`) as a JSON object, each value read as the YAML scalar (or flow list)
/// it would be in a pipeline file: `3e6` a number, `True` a boolean, `[0, 1e5]` a list, `null`,
/// `{fig04: {width: 1200}}` a mapping.
pub fn object_from_pairs(pairs: &[(String, String)]) -> serde_json::Map<String, serde_json::Value> {
    use crate::yaml::{parse, Node};
    fn value(n: Node) -> Option<ParamValue> {
        match n {
            Node::Scalar(s, _) => Some(ParamValue::Scalar(s)),
            Node::Seq(items, _) => items
                .into_iter()
                .map(|n| match n {
                    Node::Scalar(s, _) => Some(s),
                    _ => None,
                })
                .collect::<Option<Vec<_>>>()
                .map(ParamValue::List),
            Node::Map(items, _) => items
                .into_iter()
                .map(|(k, _, v)| value(v).map(|v| (k, v)))
                .collect::<Option<Vec<_>>>()
                .map(ParamValue::Map),
        }
    }
    let json = |text: &str| {
        parse(text)
            .ok()
            .and_then(value)
            .map_or_else(|| serde_json::Value::String(text.to_string()), |v| v.json())
    };
    pairs.iter().map(|(k, v)| (k.clone(), json(v))).collect()
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_misspelt_name_gets_the_nearest_known_one() {
        let names = ["total_steps", "batch_size", "lr", "aux", "aux_coef", "seed"];
        assert_eq!(
            super::did_you_mean("totl_steps", names),
            Some("total_steps")
        );
        assert_eq!(super::did_you_mean("batchsize", names), Some("batch_size"));
        assert_eq!(super::did_you_mean("auxcoef", names), Some("aux_coef"));
        assert_eq!(super::did_you_mean("sed", names), Some("seed"));
        assert_eq!(super::did_you_mean("learning_rate", names), None);
        assert_eq!(super::did_you_mean("xyz", names), None);
        assert_eq!(super::edit_distance("kitten", "sitting"), 3);
        assert_eq!(super::edit_distance("", "abc"), 3);
        assert_eq!(super::edit_distance("trian", "train"), 1);
        assert_eq!(
            super::suggestion("inptus", ["inputs", "params"]),
            "did you mean `inputs`? "
        );
        assert_eq!(super::suggestion("zzz", ["inputs"]), "");
    }

    use super::*;

    #[test]
    fn counts_written_differently_are_equal() {
        #[derive(serde::Deserialize)]
        struct S {
            #[serde(deserialize_with = "count")]
            n: u64,
        }
        for v in [
            serde_json::json!(3_000_000),
            serde_json::json!(3e6),
            serde_json::json!("3_000_000"),
            serde_json::json!("3e6"),
        ] {
            let s: S = serde_json::from_value(serde_json::json!({ "n": v })).unwrap();
            assert_eq!(s.n, 3_000_000);
        }
        for bad in [
            serde_json::json!(2.5),
            serde_json::json!(-1),
            serde_json::json!("many"),
        ] {
            let e = serde_json::from_value::<S>(serde_json::json!({ "n": bad }))
                .err()
                .unwrap();
            assert!(e.to_string().contains("is not a whole number ≥ 0"), "{e}");
        }
        let e = serde_json::from_value::<S>(serde_json::json!({ "n": 3e21 }))
            .err()
            .unwrap();
        assert!(e.to_string().contains("is too large"), "{e}");
    }

    #[test]
    fn set_values_read_like_yaml_scalars() {
        let pairs: Vec<(String, String)> = [
            ("a", "3e6"),
            ("b", "3_000_000"),
            ("c", "0.0007"),
            ("d", "True"),
            ("e", "north_poster"),
            ("f", "null"),
            ("g", "[0, 1e5]"),
        ]
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
        let o = object_from_pairs(&pairs);
        assert_eq!(o["a"], serde_json::json!(3e6));
        assert_eq!(o["b"], serde_json::json!(3_000_000));
        assert_eq!(o["c"], serde_json::json!(0.0007));
        assert_eq!(o["d"], serde_json::json!(true));
        assert_eq!(o["e"], serde_json::json!("north_poster"));
        assert_eq!(o["f"], serde_json::Value::Null);
        assert_eq!(o["g"], serde_json::json!([0, 1e5]));
    }
}
