//! Activation tables, long format (one row per time step and unit), read into the sample sets of
//! [`representation`](super::representation), and the `scores` / `maps` tables written from them.
//!
//! Input schema (what `mwm-pipe tool score` accepts, from any tool): `episode`, `t` (int64), `x`,
//! `y`, `heading` (float64, radians), `unit` (int64), `activation` (float64); nullable columns are
//! accepted where no value is null, float32 is widened, extra columns are ignored. Positions and
//! headings must be poses in the arena ([`pose_out_of_range`]) and activations at most
//! [`MAX_ACTIVATION`] in magnitude. Every problem names the column and the row, episode, `t` and
//! unit where it lies.

use super::representation::{score_units, MapOptions, Samples, UnitMaps, UnitScores};
use super::trajectory::pose_out_of_range;
use crate::table::{Column, Table};
use std::collections::BTreeMap;

/// Largest activation magnitude scored. Scores sum squares of activations over every step; below
/// 1e100 those sums stay far inside the f64 range (1e308), so a finite input always gives finite
/// scores, while a larger one (1e308 overflows to inf and then NaN) is refused naming its row.
pub const MAX_ACTIVATION: f64 = 1e100;

/// The columns an activation table needs.
pub const COLUMNS: [&str; 7] = ["episode", "t", "x", "y", "heading", "unit", "activation"];

/// An activation table that cannot be scored.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ActivationError {
    #[error("{origin}: the table has no rows (nothing to score)")]
    Empty { origin: String },
    #[error("{origin}: column `{column}` is missing (needed: {})", COLUMNS.join(", "))]
    MissingColumn { origin: String, column: String },
    #[error("{origin}: column `{column}` has type {found}, expected {expected}")]
    WrongType {
        origin: String,
        column: String,
        found: String,
        expected: &'static str,
    },
    #[error("{origin}: column `{column}` is null in row {row}")]
    Null {
        origin: String,
        column: String,
        row: usize,
    },
    #[error("{origin}: column `{column}` is {value} in row {row} (episode {episode}, t = {t}, unit {unit}); scores need finite numbers")]
    NotFinite {
        origin: String,
        column: String,
        value: f64,
        row: usize,
        episode: i64,
        t: i64,
        unit: i64,
    },
    #[error("{origin}: column `{column}` is {value:e} in row {row} (episode {episode}, t = {t}, unit {unit}), outside {allowed}")]
    OutOfRange {
        origin: String,
        column: String,
        value: f64,
        row: usize,
        episode: i64,
        t: i64,
        unit: i64,
        allowed: String,
    },
    #[error("{origin}: unit {unit} has two rows for episode {episode}, t = {t} (rows {first} and {second})")]
    Duplicate {
        origin: String,
        unit: i64,
        episode: i64,
        t: i64,
        first: usize,
        second: usize,
    },
}

fn int_column(t: &Table, name: &str, origin: &str) -> Result<Vec<i64>, ActivationError> {
    let values: Vec<Option<i64>> = match t.column(name) {
        Ok(Column::I64(v)) => v.iter().map(|&x| Some(x)).collect(),
        Ok(Column::OptI64(v)) => v.clone(),
        Ok(Column::U32(v)) => v.iter().map(|&x| Some(i64::from(x))).collect(),
        Ok(c) => return Err(wrong(origin, name, c, "int64")),
        Err(_) => return Err(missing(origin, name)),
    };
    unwrap_nulls(values, name, origin)
}

fn float_column(t: &Table, name: &str, origin: &str) -> Result<Vec<f64>, ActivationError> {
    let values: Vec<Option<f64>> = match t.column(name) {
        Ok(Column::F64(v)) => v.iter().map(|&x| Some(x)).collect(),
        Ok(Column::OptF64(v)) => v.clone(),
        Ok(Column::F32(v)) => v.iter().map(|&x| Some(f64::from(x))).collect(),
        Ok(c) => return Err(wrong(origin, name, c, "float64")),
        Err(_) => return Err(missing(origin, name)),
    };
    unwrap_nulls(values, name, origin)
}

fn unwrap_nulls<T>(
    values: Vec<Option<T>>,
    name: &str,
    origin: &str,
) -> Result<Vec<T>, ActivationError> {
    values
        .into_iter()
        .enumerate()
        .map(|(row, v)| {
            v.ok_or_else(|| ActivationError::Null {
                origin: origin.into(),
                column: name.into(),
                row,
            })
        })
        .collect()
}

fn wrong(origin: &str, name: &str, c: &Column, expected: &'static str) -> ActivationError {
    ActivationError::WrongType {
        origin: origin.into(),
        column: name.into(),
        found: c.column_type().arrow_name().into(),
        expected,
    }
}

fn missing(origin: &str, name: &str) -> ActivationError {
    ActivationError::MissingColumn {
        origin: origin.into(),
        column: name.into(),
    }
}

/// Units and their sample sets: units observed at the same `(episode, t)` steps share one set.
#[derive(Debug, Clone, PartialEq)]
pub struct UnitSets {
    /// `(unit ids, their samples)`; `samples.units[k]` belongs to `ids[k]`.
    pub groups: Vec<(Vec<i64>, Samples)>,
}

/// Reads a long-format activation table, every row one pooled set. Rows may come in any order:
/// each unit's steps are ordered by `(episode, t)`, which fixes the order among equal headings in
/// the direction map.
pub fn read_activations(table: &Table, origin: &str) -> Result<UnitSets, ActivationError> {
    let episode = int_column(table, "episode", origin)?;
    let t = int_column(table, "t", origin)?;
    let x = float_column(table, "x", origin)?;
    let y = float_column(table, "y", origin)?;
    let heading = float_column(table, "heading", origin)?;
    let unit = int_column(table, "unit", origin)?;
    let activation = float_column(table, "activation", origin)?;
    if table.num_rows() == 0 {
        return Err(ActivationError::Empty {
            origin: origin.into(),
        });
    }
    for (name, col) in [
        ("x", &x),
        ("y", &y),
        ("heading", &heading),
        ("activation", &activation),
    ] {
        if let Some(row) = col.iter().position(|v| !v.is_finite()) {
            return Err(ActivationError::NotFinite {
                origin: origin.into(),
                column: name.into(),
                value: col[row],
                row,
                episode: episode[row],
                t: t[row],
                unit: unit[row],
            });
        }
    }
    for (name, col) in [
        ("x", &x),
        ("y", &y),
        ("heading", &heading),
        ("activation", &activation),
    ] {
        let range = |v: f64| match name {
            "activation" => (v.abs() > MAX_ACTIVATION).then(|| format!("±{MAX_ACTIVATION:e}")),
            _ => pose_out_of_range(name, v),
        };
        if let Some((row, allowed)) = col
            .iter()
            .enumerate()
            .find_map(|(r, &v)| range(v).map(|a| (r, a)))
        {
            return Err(ActivationError::OutOfRange {
                origin: origin.into(),
                column: name.into(),
                value: col[row],
                row,
                episode: episode[row],
                t: t[row],
                unit: unit[row],
                allowed,
            });
        }
    }
    // Per unit: its rows keyed by (episode, t).
    let mut per_unit: BTreeMap<i64, BTreeMap<(i64, i64), usize>> = BTreeMap::new();
    for row in 0..table.num_rows() {
        let steps = per_unit.entry(unit[row]).or_default();
        if let Some(&first) = steps.get(&(episode[row], t[row])) {
            return Err(ActivationError::Duplicate {
                origin: origin.into(),
                unit: unit[row],
                episode: episode[row],
                t: t[row],
                first,
                second: row,
            });
        }
        steps.insert((episode[row], t[row]), row);
    }
    // Units with the same steps share a set (and one pass of kernel weights).
    type Steps = Vec<(i64, i64)>;
    let mut groups: BTreeMap<Steps, (Vec<i64>, Samples)> = BTreeMap::new();
    for (u, steps) in per_unit {
        let keys: Vec<(i64, i64)> = steps.keys().copied().collect();
        let rows: Vec<usize> = steps.values().copied().collect();
        let (ids, samples) = groups.entry(keys).or_insert_with(|| {
            (
                Vec::new(),
                Samples {
                    x: rows.iter().map(|&r| x[r]).collect(),
                    y: rows.iter().map(|&r| y[r]).collect(),
                    heading: rows.iter().map(|&r| heading[r]).collect(),
                    units: Vec::new(),
                },
            )
        });
        ids.push(u);
        samples
            .units
            .push(rows.iter().map(|&r| activation[r]).collect());
    }
    Ok(UnitSets {
        groups: groups.into_values().collect(),
    })
}

/// Scores every unit of `sets` (each group pooled), sorted by unit id.
pub fn score_table_units(sets: &UnitSets, options: MapOptions) -> Vec<(i64, UnitMaps, UnitScores)> {
    let mut out: Vec<(i64, UnitMaps, UnitScores)> = sets
        .groups
        .iter()
        .flat_map(|(ids, samples)| {
            ids.iter()
                .copied()
                .zip(score_units(std::slice::from_ref(samples), options))
                .map(|(u, (m, s))| (u, m, s))
        })
        .collect();
    out.sort_by_key(|(u, _, _)| *u);
    out
}

crate::table_schema! {
    /// A `scores` table of `mwm-pipe tool score`: per unit, its four scores.
    pub struct ScoreColumns = "scores" {
        unit: i64,
        spatial_score: f64,
        direction_score: f64,
        spatial_info: f64,
        mvl: f64,
    }
}

impl ScoreColumns {
    pub fn push(&mut self, unit: i64, s: &UnitScores) {
        self.unit.push(unit);
        self.spatial_score.push(s.spatial_score);
        self.direction_score.push(s.direction_score);
        self.spatial_info.push(s.spatial_info);
        self.mvl.push(s.mvl);
    }
}

crate::table_schema! {
    /// A `maps` table of `mwm-pipe tool score`: `kind` is `spatial` (cell `iy·30 + ix`,
    /// mean-subtracted) or `direction` (cell `k`, angle `−π + 2πk/100`).
    pub struct MapColumns = "maps" {
        unit: i64,
        kind: String,
        cell: i64,
        value: f64,
    }
}

impl MapColumns {
    /// Appends one unit's maps; returns how many rows were added.
    pub fn push(&mut self, unit: i64, m: &UnitMaps) -> usize {
        for (kind, values) in [("spatial", &m.spatial), ("direction", &m.direction)] {
            for (c, &v) in values.iter().enumerate() {
                self.unit.push(unit);
                self.kind.push(kind.into());
                self.cell.push(c as i64);
                self.value.push(v);
            }
        }
        m.spatial.len() + m.direction.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(rows: &[(i64, i64, f64, f64, f64, i64, f64)]) -> Table {
        Table::new("activations")
            .with("episode", Column::I64(rows.iter().map(|r| r.0).collect()))
            .with("t", Column::I64(rows.iter().map(|r| r.1).collect()))
            .with("x", Column::F64(rows.iter().map(|r| r.2).collect()))
            .with("y", Column::F64(rows.iter().map(|r| r.3).collect()))
            .with("heading", Column::F64(rows.iter().map(|r| r.4).collect()))
            .with("unit", Column::I64(rows.iter().map(|r| r.5).collect()))
            .with(
                "activation",
                Column::F64(rows.iter().map(|r| r.6).collect()),
            )
    }

    #[test]
    fn units_with_the_same_steps_share_a_set_in_episode_t_order() {
        let t = table(&[
            (1, 0, 10.0, 10.0, 0.0, 0, 0.1),
            (0, 1, 20.0, 10.0, 0.0, 0, 0.2),
            (0, 0, 30.0, 10.0, 0.0, 0, 0.3),
            (0, 0, 30.0, 10.0, 0.0, 1, 0.4),
            (0, 1, 20.0, 10.0, 0.0, 1, 0.5),
            (1, 0, 10.0, 10.0, 0.0, 1, 0.6),
            (0, 0, 30.0, 10.0, 0.0, 2, 0.7),
        ]);
        let sets = read_activations(&t, "a.parquet").unwrap();
        assert_eq!(sets.groups.len(), 2);
        let (ids, s) = sets.groups.iter().find(|(ids, _)| ids.len() == 2).unwrap();
        assert_eq!(ids, &[0, 1]);
        assert_eq!(s.x, [30.0, 20.0, 10.0]);
        assert_eq!(s.units, [vec![0.3, 0.2, 0.1], vec![0.4, 0.5, 0.6]]);
    }

    #[test]
    fn bad_tables_name_the_column_and_where() {
        let good = table(&[(0, 0, 1.0, 2.0, 0.0, 3, 0.5), (0, 1, 1.0, 2.0, 0.0, 3, 0.5)]);
        let mut no_unit = good.clone();
        no_unit.columns.retain(|(n, _)| n != "unit");
        let e = read_activations(&no_unit, "a.parquet").unwrap_err();
        assert!(e.to_string().contains("column `unit` is missing"), "{e}");
        let nan = table(&[
            (0, 0, 1.0, 2.0, 0.0, 3, 0.5),
            (4, 7, 1.0, 2.0, 0.0, 3, f64::NAN),
        ]);
        let e = read_activations(&nan, "a.parquet").unwrap_err().to_string();
        assert!(
            e.contains("`activation` is NaN in row 1 (episode 4, t = 7, unit 3)"),
            "{e}"
        );
        let e = read_activations(&table(&[]), "a.parquet").unwrap_err();
        assert!(matches!(e, ActivationError::Empty { .. }));
        let dup = table(&[(0, 0, 1.0, 2.0, 0.0, 3, 0.5), (0, 0, 1.0, 2.0, 0.0, 3, 0.6)]);
        let e = read_activations(&dup, "a.parquet").unwrap_err().to_string();
        assert!(
            e.contains("unit 3 has two rows for episode 0, t = 0"),
            "{e}"
        );
        let mut typed = good.clone();
        typed.columns[5].1 = Column::Str(vec!["a".into(), "b".into()]);
        let e = read_activations(&typed, "a.parquet")
            .unwrap_err()
            .to_string();
        assert!(e.contains("column `unit` has type"), "{e}");
        let mut nulls = good;
        nulls.columns[6].1 = Column::OptF64(vec![Some(0.5), None]);
        let e = read_activations(&nulls, "a.parquet")
            .unwrap_err()
            .to_string();
        assert!(e.contains("`activation` is null in row 1"), "{e}");
    }

    #[test]
    fn activations_and_poses_no_score_can_use_are_refused_by_row() {
        let ok = |a: f64| {
            table(&[
                (0, 0, 10.0, 20.0, 0.0, 3, 0.5),
                (2, 5, 30.0, 40.0, 1.0, 3, a),
            ])
        };
        for (t, want) in [
            (
                ok(1e308),
                "column `activation` is 1e308 in row 1 (episode 2, t = 5, unit 3), outside ±1e100",
            ),
            (
                ok(-2e100),
                "column `activation` is -2e100 in row 1 (episode 2, t = 5, unit 3)",
            ),
            (
                table(&[(0, 0, 1e6, 20.0, 0.0, 3, 0.5)]),
                "column `x` is 1e6 in row 0 (episode 0, t = 0, unit 3), outside [-300, 600]",
            ),
            (
                table(&[(0, 0, 1.0, -301.0, 0.0, 3, 0.5)]),
                "column `y` is -3.01e2 in row 0",
            ),
            (
                table(&[(0, 0, 1.0, 2.0, 1e300, 3, 0.5)]),
                "column `heading` is 1e300 in row 0 (episode 0, t = 0, unit 3), outside ±1e4 rad",
            ),
        ] {
            let e = read_activations(&t, "a.parquet").unwrap_err().to_string();
            assert!(e.contains(want), "want {want}, got {e}");
        }
    }

    #[test]
    fn the_largest_accepted_activations_give_finite_scores() {
        // Units at ±MAX_ACTIVATION along a walk over the arena: every score is a number.
        let mut rows = Vec::new();
        for k in 0..400i64 {
            let (x, y) = ((k % 20) as f64 * 15.0, (k / 20) as f64 * 15.0);
            let h = (k as f64 * 0.7).rem_euclid(std::f64::consts::TAU);
            let a = if k % 3 == 0 {
                MAX_ACTIVATION
            } else {
                -MAX_ACTIVATION * 0.5
            };
            rows.push((0, k, x, y, h, 0, a));
            rows.push((0, k, x, y, h, 1, MAX_ACTIVATION * (k as f64 / 400.0)));
        }
        let sets = read_activations(&table(&rows), "a.parquet").unwrap();
        let scored = score_table_units(&sets, MapOptions::default());
        assert_eq!(scored.len(), 2);
        for (unit, _, s) in scored {
            for v in [s.spatial_score, s.direction_score, s.spatial_info, s.mvl] {
                assert!(v.is_finite(), "unit {unit}: {s:?}");
            }
        }
    }
}
