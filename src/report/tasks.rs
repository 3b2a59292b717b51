//! The paper's vocabulary for conditions in figures: task names (GD, AD (E), …, FW+QP), the three
//! task rows of Figs. 7–9 and 11 (■ numerical, × categorical, ▲ reward), their order, and colours
//! (proplot's default cycle: control blue, then orange, green, red, purple, brown within a row).

use crate::aux_tasks::{parse_condition, AuxKind, AuxTask};
use crate::maze::arena::{Side, Variant};
use plotters::style::RGBColor;

/// The row a condition is drawn in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Category {
    Control,
    /// ■ supervised tasks with a linear head (GD, AD, TP).
    Numerical,
    /// × supervised tasks with a softmax head (LR, FW, QP).
    Categorical,
    /// ▲ tasks that change the reward (RD, RE).
    Reward,
}

impl Category {
    pub fn label(self) -> &'static str {
        match self {
            Category::Control => "control",
            Category::Numerical => "numerical",
            Category::Categorical => "categorical",
            Category::Reward => "reward",
        }
    }

    /// The paper's marker: ■ numerical, × categorical, ▲ reward (none for control).
    pub fn marker(self) -> &'static str {
        match self {
            Category::Control => "",
            Category::Numerical => "■",
            Category::Categorical => "×",
            Category::Reward => "▲",
        }
    }
}

/// A condition as figures name it.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct Condition {
    pub category: Category,
    /// Position in the paper's order (Fig. 8 rows, left to right).
    pub order: usize,
    /// "Control", "AD (E)", "FW+QP", or the raw value for conditions the paper does not name.
    pub name: String,
}

/// Where a condition stands in the paper's order (Table K.4; FW+QP last, from Fig. 15), `None`
/// for one the paper does not draw (figures put those after the paper's, by name). A condition of
/// one task is placed by a match with no wildcard, so a new task does not compile until it has a
/// place here; the paper's pairs are matched by their tasks.
fn paper_order(tasks: &[AuxTask]) -> Option<usize> {
    use AuxTask::*;
    match tasks {
        [] => Some(0),
        [task] => match task {
            AngleDistance(Side::East) => Some(1),
            AngleDistance(Side::North) => Some(2),
            GoalDistance => Some(4),
            TerminalPrediction => Some(5),
            LeftRight(Side::East) => Some(6),
            LeftRight(Side::North) => Some(7),
            QuadrantPosition => Some(9),
            FacedWall => Some(10),
            DistanceReward => Some(11),
            ExploreBonus => Some(12),
            AngleDistance(Side::West | Side::South) | LeftRight(Side::West | Side::South) => None,
        },
        [AngleDistance(Side::East), AngleDistance(Side::North)] => Some(3),
        [LeftRight(Side::East), LeftRight(Side::North)] => Some(8),
        [FacedWall, QuadrantPosition] => Some(13),
        _ => None,
    }
}

/// The order of a condition the paper does not draw: after all of the paper's.
const AFTER_THE_PAPERS: usize = 14;

/// Names an `aux` value (any spelling `parse_condition` takes) as the paper does.
pub fn condition(aux: &str) -> Condition {
    let Ok(tasks) = parse_condition(aux) else {
        return Condition {
            category: Category::Control,
            order: AFTER_THE_PAPERS,
            name: aux.to_string(),
        };
    };
    let category = match tasks.first().map(|t| t.kind()) {
        None => Category::Control,
        Some(AuxKind::Numeric) => Category::Numerical,
        Some(AuxKind::Categorical { .. }) => Category::Categorical,
        Some(AuxKind::Reward) => Category::Reward,
    };
    Condition {
        category,
        order: paper_order(&tasks).unwrap_or(AFTER_THE_PAPERS),
        name: paper_name(&tasks),
    }
}

/// "AD (N/E)" for both angle distances, "FW+QP", else the `+`-joined abbreviations.
fn paper_name(tasks: &[AuxTask]) -> String {
    use AuxTask::*;
    match tasks {
        [] => "Control".into(),
        [AngleDistance(Side::East), AngleDistance(Side::North)] => "AD (N/E)".into(),
        [LeftRight(Side::East), LeftRight(Side::North)] => "LR (N/E)".into(),
        _ => {
            let abbr: Vec<&str> = tasks.iter().map(|t| t.abbreviation()).collect();
            abbr.join("+")
        }
    }
}

/// A series label for a value of the report's `group_by`: the paper's task name for `aux`, the
/// paper's variant name for `variant`, else `name=value`.
pub fn series_label(group_by: &str, value: &str) -> String {
    match group_by {
        "aux" => condition(value).name,
        "variant" => Variant::ALL
            .into_iter()
            .find(|v| v.name() == value)
            .map_or_else(|| value.to_string(), |v| v.paper_name().to_string()),
        _ => format!("{group_by}={value}"),
    }
}

/// proplot's default colour cycle, in order.
pub const CYCLE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// The colour of the `k`-th series of a row (0 = control, blue).
pub fn colour(k: usize) -> RGBColor {
    CYCLE[k % CYCLE.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_and_task_names_give_the_papers_labels() {
        for (aux, name, category) in [
            ("none", "Control", Category::Control),
            ("wall01", "AD (N/E)", Category::Numerical),
            (
                "angle_distance_e+angle_distance_n",
                "AD (N/E)",
                Category::Numerical,
            ),
            ("catwall1", "LR (N)", Category::Categorical),
            ("faced_wall", "FW", Category::Categorical),
            ("catfacequad", "FW+QP", Category::Categorical),
            ("rewexplore", "RE", Category::Reward),
            ("terminal_prediction", "TP", Category::Numerical),
        ] {
            let c = condition(aux);
            assert_eq!((c.name.as_str(), c.category), (name, category), "{aux}");
        }
        assert!(condition("none").order < condition("goal_distance").order);
        assert!(condition("faced_wall").order < condition("explore_bonus").order);
        assert_eq!(condition("bogus").name, "bogus");
        // The paper's order, as Table K.4 lists its conditions.
        let paper = [
            "none",
            "wall0",
            "wall1",
            "wall01",
            "goaldist",
            "terminal",
            "catwall0",
            "catwall1",
            "catwall01",
            "catquad",
            "catfacewall",
            "rewdistscale0015",
            "rewexplore",
            "catfacequad",
        ];
        let orders: Vec<usize> = paper.iter().map(|a| condition(a).order).collect();
        assert_eq!(orders, (0..AFTER_THE_PAPERS).collect::<Vec<_>>());
        assert_eq!(
            condition("quadrant_position+faced_wall").order,
            AFTER_THE_PAPERS
        );
        assert_eq!(condition("angle_distance_w").name, "AD (W)");
    }

    #[test]
    fn series_labels_use_paper_names_where_they_exist() {
        assert_eq!(series_label("aux", "quadrant_position"), "QP");
        assert_eq!(series_label("variant", "east_poster"), "East Poster");
        assert_eq!(series_label("batch_size", "3200"), "batch_size=3200");
    }
}
