//! The fixed start sets of Appendix B, regenerated from the reference's sampler and stored as CSV.
//!
//! The shipped files under `data/reference/starts/` are the regenerated sets at full float64
//! precision; the test suite checks them against both the sampler and the 6-decimal tables printed in
//! the specification, so any of the three drifting is caught.

use super::env::{sample_start, StartRule};
use super::geometry::Pose;
use super::geometry::ARENA_CENTRE;
use super::rng::Mt19937;
use std::fmt::Write as _;
use std::path::Path;

/// A named start set of the study.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StartSet {
    /// Appendix B.1: 100 resets after `np.random.seed(2)`, used for behaviour classification.
    Evaluation,
    /// Appendix B.2: 100 resets after `np.random.seed(1)`, the random set of the representation maps.
    RepresentationRandom,
    /// Appendix B.3: 116 rim starts 5 units from the walls, facing the centre.
    RepresentationRim,
}

impl StartSet {
    pub const ALL: [StartSet; 3] = [
        StartSet::Evaluation,
        StartSet::RepresentationRandom,
        StartSet::RepresentationRim,
    ];

    pub fn name(self) -> &'static str {
        match self {
            StartSet::Evaluation => "evaluation",
            StartSet::RepresentationRandom => "representation_random",
            StartSet::RepresentationRim => "representation_rim",
        }
    }

    /// File name under `data/reference/starts/`.
    pub fn file_name(self) -> String {
        format!("{}.csv", self.name())
    }

    /// Regenerates the set from its definition.
    pub fn generate(self) -> Vec<Pose> {
        match self {
            StartSet::Evaluation => sampled_starts(2, 100),
            StartSet::RepresentationRandom => sampled_starts(1, 100),
            StartSet::RepresentationRim => rim_starts(),
        }
    }
}

impl std::str::FromStr for StartSet {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        StartSet::ALL
            .into_iter()
            .find(|set| set.name() == s)
            .ok_or_else(|| {
                format!("unknown start set `{s}`; expected evaluation, representation_random or representation_rim")
            })
    }
}

/// The first `n` starts the `character_reset_pos=1` sampler draws after `np.random.seed(seed)`.
pub fn sampled_starts(seed: u32, n: usize) -> Vec<Pose> {
    let mut rng = Mt19937::new(seed);
    (0..n)
        .map(|_| sample_start(&mut rng, StartRule::Code))
        .collect()
}

/// Appendix B.3: for x = 10…290 step 10, (x, 5) then (x, 295); then for y likewise (5, y) then (295, y);
/// each facing the arena centre.
pub fn rim_starts() -> Vec<Pose> {
    let face = |x: f64, y: f64| Pose {
        x,
        y,
        theta: (ARENA_CENTRE[1] - y).atan2(ARENA_CENTRE[0] - x),
    };
    let mut out = Vec::with_capacity(116);
    for k in 1..30 {
        let x = f64::from(k * 10);
        out.push(face(x, 5.0));
        out.push(face(x, 295.0));
    }
    for k in 1..30 {
        let y = f64::from(k * 10);
        out.push(face(5.0, y));
        out.push(face(295.0, y));
    }
    out
}

/// CSV text of a start set: `index,x,y,theta`, shortest round-trip float formatting.
pub fn to_csv(starts: &[Pose]) -> String {
    let mut s = String::from("index,x,y,theta\n");
    for (i, p) in starts.iter().enumerate() {
        // Writing to a String cannot fail.
        let _ = writeln!(s, "{i},{:?},{:?},{:?}", p.x, p.y, p.theta);
    }
    s
}

/// Error reading a start-set CSV, naming the file, line and column.
#[derive(Debug, thiserror::Error)]
pub enum StartsError {
    #[error("{path}: cannot read: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{path}:1: expected the header `index,x,y,theta`, found `{found}`")]
    Header { path: String, found: String },
    #[error("{path}:{line}: field `{field}`: {message}")]
    Field {
        path: String,
        line: usize,
        field: &'static str,
        message: String,
    },
}

/// Reads a start-set CSV written by [`to_csv`] (or by hand, in the same format).
pub fn read_csv(path: &Path) -> Result<Vec<Pose>, StartsError> {
    let p = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| StartsError::Io {
        path: p.clone(),
        source,
    })?;
    parse_csv(&text, &p)
}

/// Parses start-set CSV text; `origin` names the source in errors.
pub fn parse_csv(text: &str, origin: &str) -> Result<Vec<Pose>, StartsError> {
    let mut lines = text.lines();
    let header = lines.next().unwrap_or_default().trim();
    if header != "index,x,y,theta" {
        return Err(StartsError::Header {
            path: origin.to_string(),
            found: header.to_string(),
        });
    }
    let mut out = Vec::new();
    for (n, line) in lines.enumerate() {
        let line_no = n + 2;
        if line.trim().is_empty() {
            continue;
        }
        let field_err = |field: &'static str, message: String| StartsError::Field {
            path: origin.to_string(),
            line: line_no,
            field,
            message,
        };
        let cols: Vec<&str> = line.split(',').map(str::trim).collect();
        if cols.len() != 4 {
            return Err(field_err(
                "index",
                format!("expected 4 columns, found {}", cols.len()),
            ));
        }
        let index: usize = cols[0]
            .parse()
            .map_err(|_| field_err("index", format!("`{}` is not a row index", cols[0])))?;
        if index != out.len() {
            return Err(field_err(
                "index",
                format!("expected {}, found {index}", out.len()),
            ));
        }
        let num = |k: usize, field: &'static str| -> Result<f64, StartsError> {
            let v: f64 = cols[k]
                .parse()
                .map_err(|_| field_err(field, format!("`{}` is not a number", cols[k])))?;
            if !v.is_finite() {
                return Err(field_err(field, format!("{v} is not finite")));
            }
            Ok(v)
        };
        let (x, y, theta) = (num(1, "x")?, num(2, "y")?, num(3, "theta")?);
        for (v, field) in [(x, "x"), (y, "y")] {
            if !(1.0..=299.0).contains(&v) {
                return Err(field_err(
                    field,
                    format!("{v} is outside the arena's inner walls [1, 299]"),
                ));
            }
        }
        out.push(Pose { x, y, theta });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_evaluation_start_matches_spec() {
        let s = StartSet::Evaluation.generate();
        assert_eq!(s.len(), 100);
        assert!((s[0].x - 131.310511).abs() < 5e-7);
        assert!((s[0].y - 11.570460).abs() < 5e-7);
        assert!((s[0].theta + 2.829554).abs() < 5e-7);
    }

    #[test]
    fn rim_set_has_116_centre_facing_starts() {
        let r = rim_starts();
        assert_eq!(r.len(), 116);
        assert_eq!((r[0].x, r[0].y), (10.0, 5.0));
        assert!((r[0].theta - 0.802_940_2).abs() < 1e-7);
        let last_of_x = r[57];
        assert_eq!((last_of_x.x, last_of_x.y), (290.0, 295.0));
        assert!((last_of_x.theta + 2.338_652_4).abs() < 1e-7);
        assert_eq!((r[58].x, r[58].y), (5.0, 10.0));
    }

    #[test]
    fn csv_round_trip_is_exact() {
        let s = StartSet::RepresentationRandom.generate();
        let back = parse_csv(&to_csv(&s), "mem").unwrap();
        assert_eq!(s, back);
    }

    #[test]
    fn csv_errors_name_line_and_field() {
        let e = parse_csv("index,x,y,theta\n0,0.5,2,0\n", "f.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("f.csv:2: field `x`"), "{e}");
        let e = parse_csv("index,x,y,theta\n0,10,20,NaN\n", "f.csv")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("f.csv:2: field `theta`: NaN is not finite"),
            "{e}"
        );
        let e = parse_csv("index,x,y,theta\n0,10,20,0\n2,10,20,0\n", "f.csv")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("f.csv:3: field `index`: expected 1, found 2"),
            "{e}"
        );
        let e = parse_csv("i,x\n", "f.csv").unwrap_err().to_string();
        assert!(e.contains("f.csv:1: expected the header"), "{e}");
    }
}
