//! A small YAML tree that keeps every node's source position, built from saphyr-parser's events.
//!
//! Why not a serde YAML crate: validation errors must name file:line:column of the offending node,
//! duplicate keys must be errors (not silently overwritten), and the supported subset (maps,
//! sequences, scalars; no anchors or tags) is small enough to own.

use saphyr_parser::{Event, Parser, ScalarStyle};
use std::fmt;

/// 1-based line and column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, PartialOrd, Ord)]
pub struct Pos {
    pub line: usize,
    pub col: usize,
}

impl fmt::Display for Pos {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}", self.line, self.col)
    }
}

/// A resolved scalar (YAML 1.2 core schema, plus `_` digit separators in integers).
#[derive(Debug, Clone, PartialEq)]
pub enum Scalar {
    Null,
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(String),
}

impl Scalar {
    /// The value as the text a parameter parser takes (`3e6` stays `3e6`; strings verbatim).
    pub fn text(&self) -> String {
        match self {
            Scalar::Null => "null".into(),
            Scalar::Bool(b) => b.to_string(),
            Scalar::Int(i) => i.to_string(),
            Scalar::Float(f) => format!("{f:?}"),
            Scalar::Str(s) => s.clone(),
        }
    }

    pub fn type_name(&self) -> &'static str {
        match self {
            Scalar::Null => "null",
            Scalar::Bool(_) => "a boolean",
            Scalar::Int(_) => "an integer",
            Scalar::Float(_) => "a number",
            Scalar::Str(_) => "a string",
        }
    }
}

/// A YAML node with its position.
#[derive(Debug, Clone, PartialEq)]
pub enum Node {
    Map(Vec<(String, Pos, Node)>, Pos),
    Seq(Vec<Node>, Pos),
    Scalar(Scalar, Pos),
}

impl Node {
    pub fn pos(&self) -> Pos {
        match self {
            Node::Map(_, p) | Node::Seq(_, p) | Node::Scalar(_, p) => *p,
        }
    }

    pub fn kind_name(&self) -> &'static str {
        match self {
            Node::Map(..) => "a mapping",
            Node::Seq(..) => "a list",
            Node::Scalar(s, _) => s.type_name(),
        }
    }
}

/// A syntax error with its position.
#[derive(Debug, Clone, PartialEq)]
pub struct YamlError {
    pub pos: Pos,
    pub message: String,
}

/// A plain scalar typed by the YAML 1.2 core schema. Its floats that no parameter can hold are
/// errors rather than text: `.inf`/`.nan` (parameters are finite numbers, and JSON, which keys are
/// made of, has neither), a literal beyond ±1.8e308, and a nonzero literal that underflows to 0.
fn resolve(text: &str, style: ScalarStyle) -> Result<Scalar, String> {
    if style != ScalarStyle::Plain {
        return Ok(Scalar::Str(text.to_string()));
    }
    match text {
        "" | "~" | "null" | "Null" | "NULL" => return Ok(Scalar::Null),
        "true" | "True" | "TRUE" => return Ok(Scalar::Bool(true)),
        "false" | "False" | "FALSE" => return Ok(Scalar::Bool(false)),
        ".inf" | ".Inf" | ".INF" | "+.inf" | "+.Inf" | "+.INF" | "-.inf" | "-.Inf" | "-.INF"
        | ".nan" | ".NaN" | ".NAN" => {
            return Err(format!(
                "`{text}` is a YAML float that is not a finite number; parameters take finite \
                 numbers only (quote it to mean the text)"
            ))
        }
        _ => {}
    }
    let digits = text.replace('_', "");
    let looks_numeric = digits
        .strip_prefix(['-', '+'])
        .unwrap_or(&digits)
        .starts_with(|c: char| c.is_ascii_digit() || c == '.');
    if looks_numeric {
        if let Ok(i) = digits.parse::<i64>() {
            return Ok(Scalar::Int(i));
        }
        if let Ok(f) = digits.parse::<f64>() {
            let mantissa = digits.split(['e', 'E']).next().unwrap_or_default();
            if !f.is_finite() {
                return Err(format!(
                    "`{text}` is beyond the range of a float (±1.8e308)"
                ));
            }
            if f == 0.0 && mantissa.contains(|c: char| ('1'..='9').contains(&c)) {
                return Err(format!(
                    "`{text}` is too small for a float: it would read as 0 (the smallest is ≈4.9e-324)"
                ));
            }
            return Ok(Scalar::Float(f));
        }
    }
    Ok(Scalar::Str(text.to_string()))
}

enum Frame {
    Map(Vec<(String, Pos, Node)>, Pos, Option<(String, Pos)>),
    Seq(Vec<Node>, Pos),
}

/// Deepest nesting of mappings and lists a pipeline file may have. Real files nest 4 levels; the cap
/// keeps a hostile `[[[[…` from growing a tree whose recursive drop or walk would overflow the stack.
pub const MAX_DEPTH: usize = 64;

/// Parses one YAML document into a [`Node`] tree.
pub fn parse(text: &str) -> Result<Node, YamlError> {
    parse_with(text, true)
}

/// The dotted path (`defaults.train.gamma`, `stages.t.params.steps[1]`) of the scalar at `pos`
/// of `text`, for an error [`parse`] found in that scalar's value (`.inf`), which it reports
/// before any tree exists to name it by; `None` when the text does not parse even with such
/// values read as text.
pub fn path_at(text: &str, pos: Pos) -> Option<String> {
    fn find(n: &Node, pos: Pos, path: &str) -> Option<String> {
        match n {
            Node::Scalar(_, p) => (*p == pos).then(|| path.to_string()),
            Node::Seq(items, _) => items
                .iter()
                .enumerate()
                .find_map(|(i, v)| find(v, pos, &format!("{path}[{i}]"))),
            Node::Map(items, _) => items.iter().find_map(|(k, _, v)| {
                let sub = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                find(v, pos, &sub)
            }),
        }
    }
    find(&parse_with(text, false).ok()?, pos, "").filter(|p| !p.is_empty())
}

/// [`parse`]; with `strict` false a scalar whose value is refused (`.inf`, `1e999`) is read as
/// text instead.
fn parse_with(text: &str, strict: bool) -> Result<Node, YamlError> {
    let mut parser = Parser::new_from_str(text);
    let mut stack: Vec<Frame> = Vec::new();
    let mut root: Option<Node> = None;
    let mut documents = 0;
    while let Some(ev) = parser.next_event() {
        let (event, span) = ev.map_err(|e| YamlError {
            pos: Pos {
                line: e.marker().line(),
                col: e.marker().col() + 1,
            },
            message: e.info().to_string(),
        })?;
        let pos = Pos {
            line: span.start.line(),
            col: span.start.col() + 1,
        };
        let node = match event {
            Event::StreamStart | Event::StreamEnd | Event::Nothing | Event::DocumentEnd => continue,
            Event::DocumentStart(_) => {
                documents += 1;
                if documents > 1 {
                    return Err(YamlError {
                        pos,
                        message: "a pipeline file holds one YAML document (found a second `---`)".into(),
                    });
                }
                continue;
            }
            Event::Alias(_) => {
                return Err(YamlError {
                    pos,
                    message: "YAML aliases (`*name`) are not supported in pipeline files".into(),
                })
            }
            Event::Scalar(value, style, anchor, tag) => {
                if anchor != 0 || tag.is_some() {
                    return Err(YamlError {
                        pos,
                        message: "YAML anchors (`&name`) and tags (`!tag`) are not supported in pipeline files".into(),
                    });
                }
                let scalar = match resolve(&value, style) {
                    Ok(s) => s,
                    Err(_) if !strict => Scalar::Str(value.to_string()),
                    Err(message) => return Err(YamlError { pos, message }),
                };
                Node::Scalar(scalar, pos)
            }
            Event::SequenceStart(anchor, tag) | Event::MappingStart(anchor, tag) if anchor != 0 || tag.is_some() => {
                return Err(YamlError {
                    pos,
                    message: "YAML anchors (`&name`) and tags (`!tag`) are not supported in pipeline files".into(),
                })
            }
            Event::SequenceStart(..) | Event::MappingStart(..) if stack.len() >= MAX_DEPTH => {
                return Err(YamlError {
                    pos,
                    message: format!(
                        "mappings and lists nest deeper than {MAX_DEPTH} levels here"
                    ),
                })
            }
            Event::SequenceStart(..) => {
                stack.push(Frame::Seq(Vec::new(), pos));
                continue;
            }
            Event::MappingStart(..) => {
                stack.push(Frame::Map(Vec::new(), pos, None));
                continue;
            }
            Event::SequenceEnd => match stack.pop() {
                Some(Frame::Seq(items, p)) => Node::Seq(items, p),
                _ => unreachable!("the parser balances sequence events"),
            },
            Event::MappingEnd => match stack.pop() {
                Some(Frame::Map(items, p, _)) => Node::Map(items, p),
                _ => unreachable!("the parser balances mapping events"),
            },
        };
        match stack.last_mut() {
            None => root = Some(node),
            Some(Frame::Seq(items, _)) => items.push(node),
            Some(Frame::Map(items, _, pending)) => match pending.take() {
                None => match node {
                    Node::Scalar(s, p) => {
                        let key = s.text();
                        if let Some((_, first, _)) = items.iter().find(|(k, _, _)| *k == key) {
                            return Err(YamlError {
                                pos: p,
                                message: format!(
                                    "duplicate key `{key}` (first defined at line {})",
                                    first.line
                                ),
                            });
                        }
                        *pending = Some((key, p));
                    }
                    other => {
                        return Err(YamlError {
                            pos: other.pos(),
                            message: "mapping keys must be plain scalars".into(),
                        })
                    }
                },
                Some((key, kp)) => items.push((key, kp, node)),
            },
        }
    }
    root.ok_or(YamlError {
        pos: Pos { line: 1, col: 1 },
        message: "the file is empty".into(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn positions_and_scalars() {
        let n = parse("name: q\nmatrix:\n  seed: [0, 1]\n  lr: 7e-4\nx: '3'\ny: 3_000_000\nz: ~\n")
            .unwrap();
        let Node::Map(items, _) = n else { panic!() };
        assert_eq!(items[0].0, "name");
        assert_eq!(items[0].1, Pos { line: 1, col: 1 });
        let Node::Map(m, _) = &items[1].2 else {
            panic!()
        };
        assert_eq!(m[0].1, Pos { line: 3, col: 3 });
        let Node::Seq(s, p) = &m[0].2 else { panic!() };
        assert_eq!(*p, Pos { line: 3, col: 9 });
        assert_eq!(s[1], Node::Scalar(Scalar::Int(1), Pos { line: 3, col: 13 }));
        assert_eq!(
            m[1].2,
            Node::Scalar(Scalar::Float(7e-4), Pos { line: 4, col: 7 })
        );
        assert_eq!(
            items[2].2,
            Node::Scalar(Scalar::Str("3".into()), Pos { line: 5, col: 4 })
        );
        assert!(matches!(
            items[3].2,
            Node::Scalar(Scalar::Int(3_000_000), _)
        ));
        assert!(matches!(items[4].2, Node::Scalar(Scalar::Null, _)));
    }

    #[test]
    fn duplicates_aliases_and_syntax_errors_have_positions() {
        let e = parse("a: 1\nb: 2\na: 3\n").unwrap_err();
        assert_eq!(e.pos, Pos { line: 3, col: 1 });
        assert!(e
            .message
            .contains("duplicate key `a` (first defined at line 1)"));
        let e = parse("a: &x 1\nb: *x\n").unwrap_err();
        assert!(e.message.contains("not supported"));
        let e = parse("a: [1, 2\n").unwrap_err();
        assert!(e.pos.line >= 1);
        assert!(parse("").is_err());
    }
}
