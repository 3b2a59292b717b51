//! Spatial vs non-spatial strategy use of animals next to the agents' (§J, Fig. 16).
//!
//! Animal studies name strategies in their own vocabularies; each is mapped onto spatial or
//! non-spatial as the paper did (§J): mice after Garthe et al. 2009 (thigmotaxis, random search,
//! scanning non-spatial; chaining, directed search, focal/corrected search, direct path spatial),
//! humans after Schoenfeld et al. 2017 (floating, thigmotaxis, scanning non-spatial; focal search,
//! direct navigation spatial), the agents' five classes as §G.1. The paper counts the mouse's
//! chaining as spatial although the agents' analogue, circling, is non-spatial (§N.23); which way
//! chaining goes is the [`Chaining`] choice.
//!
//! Reference fractions come as CSV (`source,species,phase,strategy,fraction,n,citation,how`), one
//! row per strategy of a source and phase; every (source, phase) must sum to 1.

use std::collections::BTreeMap;

/// How the mouse's chaining is counted (the paper's inconsistency made explicit).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Chaining {
    /// As the paper's Fig. 16 (Garthe et al. 2009 count it as a spatial strategy).
    Spatial,
    /// As the agents' circling, its analogue.
    NonSpatial,
}

/// Whether `strategy` (in the vocabulary of `species`) is spatial; `None` if the vocabulary has
/// no such strategy. Names are lower case with `_` (spaces and `-` are accepted).
pub fn is_spatial(species: &str, strategy: &str, chaining: Chaining) -> Option<bool> {
    let s = strategy.trim().to_lowercase().replace([' ', '-'], "_");
    match species.trim().to_lowercase().as_str() {
        "mouse" | "mice" | "rat" | "rodent" => match s.as_str() {
            "thigmotaxis" | "random_search" | "random_path" | "scanning" | "circling"
            | "immobile" => Some(false),
            "chaining" => Some(chaining == Chaining::Spatial),
            "directed_search" | "focal_search" | "corrected_search" | "direct_path"
            | "perseverance" => Some(true),
            _ => None,
        },
        "human" | "humans" => match s.as_str() {
            "floating" | "thigmotaxis" | "scanning" | "random_search" => Some(false),
            "focal_search" | "direct_navigation" | "direct_path" => Some(true),
            _ => None,
        },
        "agent" | "rl" => match s.as_str() {
            "direct" | "uncertain_direct" | "indirect" | "corner_test" => Some(true),
            "circling" | "stuck" => Some(false),
            _ => None,
        },
        _ => None,
    }
}

/// One row of a reference table.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceRow {
    /// The file's line (1 = header).
    pub line: usize,
    pub source: String,
    pub species: String,
    /// `early` or `late`.
    pub phase: String,
    pub strategy: String,
    pub fraction: f64,
    /// Animals or trials behind the fraction, if known.
    pub n: Option<u64>,
    pub citation: String,
    /// How the value was obtained (e.g. "digitised from Fig. 5 with WebPlotDigitizer").
    pub how: String,
}

/// A reference table that cannot be used.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("{origin}:{line}: {message}")]
pub struct ReferenceError {
    pub origin: String,
    pub line: usize,
    pub message: String,
}

/// The header a reference table must start with.
pub const HEADER: [&str; 8] = [
    "source", "species", "phase", "strategy", "fraction", "n", "citation", "how",
];

/// Splits one CSV line: commas separate, double quotes enclose fields that hold commas (`""`
/// inside quotes is a quote).
pub(crate) fn fields(line: &str) -> Result<Vec<String>, String> {
    let (mut out, mut cur, mut quoted, mut chars) =
        (Vec::new(), String::new(), false, line.chars().peekable());
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            ('"', _) => quoted = !quoted,
            (',', false) => out.push(std::mem::take(&mut cur)),
            (c, _) => cur.push(c),
        }
    }
    if quoted {
        return Err("a quoted field is not closed".into());
    }
    out.push(cur);
    Ok(out)
}

/// Parses and checks a reference table: the header, 8 fields per row, a known phase, a strategy
/// of the species' vocabulary, a fraction in [0, 1], and fractions summing to 1 (± 0.01) per source
/// and phase.
pub fn read_reference(
    text: &str,
    origin: &str,
    chaining: Chaining,
) -> Result<Vec<ReferenceRow>, ReferenceError> {
    let err = |line: usize, message: String| ReferenceError {
        origin: origin.into(),
        line,
        message,
    };
    let mut lines = text.lines().enumerate().map(|(k, l)| (k + 1, l));
    let header = lines
        .next()
        .map(|(_, l)| fields(l.trim_end_matches('\r')).unwrap_or_default())
        .unwrap_or_default();
    if header.iter().map(|h| h.trim()).ne(HEADER) {
        return Err(err(1, format!("the header must be `{}`", HEADER.join(","))));
    }
    let mut rows = Vec::new();
    for (line, text) in lines {
        let text = text.trim_end_matches('\r');
        if text.trim().is_empty() || text.starts_with('#') {
            continue;
        }
        let f = fields(text).map_err(|m| err(line, m))?;
        let [source, species, phase, strategy, fraction, n, citation, how] =
            <[String; 8]>::try_from(f).map_err(|f| {
                err(
                    line,
                    format!(
                        "expected 8 fields ({}), found {}",
                        HEADER.join(","),
                        f.len()
                    ),
                )
            })?;
        if !["early", "late"].contains(&phase.trim()) {
            return Err(err(line, format!("phase `{phase}` is not early or late")));
        }
        if is_spatial(&species, &strategy, chaining).is_none() {
            return Err(err(
                line,
                format!("`{strategy}` is not a strategy of species `{species}` (docs/biology.md lists each vocabulary)"),
            ));
        }
        let fraction: f64 = fraction
            .trim()
            .parse()
            .ok()
            .filter(|v: &f64| (0.0..=1.0).contains(v))
            .ok_or_else(|| {
                err(
                    line,
                    format!("fraction `{fraction}` is not a number in [0, 1]"),
                )
            })?;
        let n = match n.trim() {
            "" => None,
            v => Some(
                v.parse()
                    .map_err(|_| err(line, format!("n `{v}` is not a whole number")))?,
            ),
        };
        if citation.trim().is_empty() {
            return Err(err(
                line,
                "citation is empty: every value must say where it comes from".into(),
            ));
        }
        rows.push(ReferenceRow {
            line,
            source: source.trim().into(),
            species: species.trim().into(),
            phase: phase.trim().into(),
            strategy: strategy.trim().into(),
            fraction,
            n,
            citation: citation.trim().into(),
            how: how.trim().into(),
        });
    }
    let mut sums: BTreeMap<(&str, &str), (f64, usize)> = BTreeMap::new();
    for r in &rows {
        let e = sums.entry((&r.source, &r.phase)).or_insert((0.0, r.line));
        e.0 += r.fraction;
    }
    for ((source, phase), (sum, line)) in sums {
        if (sum - 1.0).abs() > 0.01 {
            return Err(err(
                line,
                format!("the fractions of source `{source}`, phase {phase} sum to {sum:.3}, not 1"),
            ));
        }
    }
    Ok(rows)
}

/// One spatial fraction of Fig. 16.
#[derive(Debug, Clone, PartialEq)]
pub struct SpatialFraction {
    pub source: String,
    pub species: String,
    pub phase: String,
    pub spatial: f64,
    pub n: Option<u64>,
}

/// Per (source, species, phase): the sum of its spatial strategies' fractions.
pub fn spatial_fractions(rows: &[ReferenceRow], chaining: Chaining) -> Vec<SpatialFraction> {
    let mut by: BTreeMap<(String, String, String), (f64, Option<u64>)> = BTreeMap::new();
    for r in rows {
        let e = by
            .entry((r.source.clone(), r.species.clone(), r.phase.clone()))
            .or_insert((0.0, r.n));
        if is_spatial(&r.species, &r.strategy, chaining) == Some(true) {
            e.0 += r.fraction;
        }
    }
    by.into_iter()
        .map(|((source, species, phase), (spatial, n))| SpatialFraction {
            source,
            species,
            phase,
            spatial,
            n,
        })
        .collect()
}

/// Whose strategy use a fraction is: Fig. 16's three panels, in its order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Subject {
    Mice,
    Humans,
    Agents,
}

impl Subject {
    /// The subject of a species name (any case, spaces around ignored); `None` for one Fig. 16
    /// has no panel for.
    pub fn of(species: &str) -> Option<Subject> {
        match species.trim().to_lowercase().as_str() {
            "mouse" | "mice" | "rat" | "rodent" => Some(Subject::Mice),
            "human" | "humans" => Some(Subject::Humans),
            "agent" | "agents" | "rl" => Some(Subject::Agents),
            _ => None,
        }
    }
}

/// One bar of Fig. 16: a compare-to-biology `fractions` row.
#[derive(Debug, Clone, PartialEq)]
pub struct PhaseFraction {
    pub source: String,
    pub species: String,
    /// `early` or `late`.
    pub phase: String,
    /// The share of spatial strategies.
    pub spatial: f64,
    /// Episodes or animals behind it, where known.
    pub n: Option<i64>,
    /// The agents' checkpoint (none for animals).
    pub env_steps: Option<i64>,
}

/// Fig. 16's bar order (§J): by species, then source, early before late within a source (a
/// stable sort: rows alike in all three keep their order).
pub fn in_bar_order(mut bars: Vec<PhaseFraction>) -> Vec<PhaseFraction> {
    bars.sort_by(|a, b| {
        (&a.species, &a.source, a.phase != "early").cmp(&(
            &b.species,
            &b.source,
            b.phase != "early",
        ))
    });
    bars
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEAD: &str = "source,species,phase,strategy,fraction,n,citation,how\n";

    #[test]
    fn spatial_fractions_follow_the_mapping_and_chaining_is_a_choice() {
        let text = format!(
            "{HEAD}m,mouse,early,thigmotaxis,0.5,10,\"Synthetic, 2026\",made up\nm,mouse,early,chaining,0.3,10,x,y\nm,mouse,early,direct path,0.2,10,x,y\nh,human,late,focal_search,0.6,,x,y\nh,human,late,floating,0.4,,x,y\n"
        );
        let rows = read_reference(&text, "t.csv", Chaining::Spatial).unwrap();
        assert_eq!(rows[0].citation, "Synthetic, 2026");
        let f = spatial_fractions(&rows, Chaining::Spatial);
        assert_eq!(f.len(), 2);
        assert!(
            (f[1].spatial - 0.5).abs() < 1e-12 && f[1].n == Some(10),
            "{f:?}"
        );
        assert!((f[0].spatial - 0.6).abs() < 1e-12 && f[0].n.is_none());
        let g = spatial_fractions(&rows, Chaining::NonSpatial);
        assert!((g[1].spatial - 0.2).abs() < 1e-12);
    }

    #[test]
    fn bad_tables_name_the_line() {
        let bad_sum =
            format!("{HEAD}m,mouse,early,thigmotaxis,0.5,,x,y\nm,mouse,early,scanning,0.3,,x,y\n");
        let e = read_reference(&bad_sum, "t.csv", Chaining::Spatial).unwrap_err();
        assert_eq!(e.line, 2);
        assert!(e.to_string().contains("sum to 0.800, not 1"), "{e}");
        let unknown = format!("{HEAD}m,human,late,chaining,1.0,,x,y\n");
        let e = read_reference(&unknown, "t.csv", Chaining::Spatial).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("t.csv:2: `chaining` is not a strategy of species `human`"),
            "{e}"
        );
        let e = read_reference("a,b\n", "t.csv", Chaining::Spatial).unwrap_err();
        assert_eq!(e.line, 1);
        let e = read_reference(
            &format!("{HEAD}m,mouse,mid,scanning,1,,x,y\n"),
            "t.csv",
            Chaining::Spatial,
        )
        .unwrap_err();
        assert!(e.to_string().contains("phase `mid`"), "{e}");
        let e = read_reference(
            &format!("{HEAD}m,mouse,late,scanning,1.5,,x,y\n"),
            "t.csv",
            Chaining::Spatial,
        )
        .unwrap_err();
        assert!(e.to_string().contains("not a number in [0, 1]"), "{e}");
        let e = read_reference(
            &format!("{HEAD}m,mouse,late,scanning,1,,,y\n"),
            "t.csv",
            Chaining::Spatial,
        )
        .unwrap_err();
        assert!(e.to_string().contains("citation is empty"), "{e}");
        assert!(read_reference(HEAD, "t.csv", Chaining::Spatial)
            .unwrap()
            .is_empty());
    }

    fn bar(source: &str, species: &str, phase: &str, spatial: f64) -> PhaseFraction {
        PhaseFraction {
            source: source.into(),
            species: species.into(),
            phase: phase.into(),
            spatial,
            n: None,
            env_steps: None,
        }
    }

    #[test]
    fn bars_sort_by_species_and_source_early_first() {
        let bars = in_bar_order(vec![
            bar("agents/fw", "agent", "late", 0.9),
            bar("b", "mouse", "early", 0.1),
            bar("agents/fw", "agent", "early", 0.1),
            bar("a", "mouse", "late", 0.7),
            bar("a", "mouse", "late", 0.8),
            bar("a", "mouse", "early", 0.2),
        ]);
        let order: Vec<(&str, &str, f64)> = bars
            .iter()
            .map(|b| (b.source.as_str(), b.phase.as_str(), b.spatial))
            .collect();
        assert_eq!(
            order,
            [
                ("agents/fw", "early", 0.1),
                ("agents/fw", "late", 0.9),
                ("a", "early", 0.2),
                ("a", "late", 0.7),
                ("a", "late", 0.8),
                ("b", "early", 0.1),
            ]
        );
    }

    #[test]
    fn subjects_of_species_names() {
        assert_eq!(Subject::of(" Mice "), Some(Subject::Mice));
        assert_eq!(Subject::of("rat"), Some(Subject::Mice));
        assert_eq!(Subject::of("HUMANS"), Some(Subject::Humans));
        assert_eq!(Subject::of("agents"), Some(Subject::Agents));
        assert_eq!(Subject::of("rl"), Some(Subject::Agents));
        assert_eq!(Subject::of("fish"), None);
    }
}
