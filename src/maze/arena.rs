//! The maze variants: wall colours, the optional poster, and the segments they put in the arena (§A.1–§A.3).

use super::geometry::{Segment, ARENA_SIZE, GOAL_CORNER, GOAL_SIDE};
use std::str::FromStr;

/// Colour codes of §A.2; the observation carries `code / 6`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Colour {
    Invisible = 0,
    Red = 1,
    Green = 2,
    Blue = 3,
    Yellow = 4,
    Purple = 5,
    White = 6,
}

impl Colour {
    pub fn code(self) -> u8 {
        self as u8
    }

    /// The value a ray of this colour contributes to the observation.
    pub fn obs_value(self) -> f64 {
        f64::from(self.code()) / 6.0
    }

    /// Fill colour used by the reference renderer (§A.10), as 8-bit RGB.
    pub fn rgb(self) -> (u8, u8, u8) {
        let f = |v: f64| (v * 255.0).round() as u8;
        let (r, g, b) = match self {
            Colour::Invisible => (0.6, 0.6, 0.6),
            Colour::Red => (0.9, 0.0, 0.0),
            Colour::Green => (0.0, 0.9, 0.0),
            Colour::Blue => (0.0, 0.0, 0.9),
            Colour::Yellow => (0.9, 0.9, 0.0),
            Colour::Purple => (0.9, 0.0, 0.9),
            Colour::White => (0.9, 0.9, 0.9),
        };
        (f(r), f(g), f(b))
    }
}

/// A wall of the square arena, also used as a compass direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    East,
    North,
    West,
    South,
}

impl Side {
    pub const ALL: [Side; 4] = [Side::East, Side::North, Side::West, Side::South];

    pub fn name(self) -> &'static str {
        match self {
            Side::East => "east",
            Side::North => "north",
            Side::West => "west",
            Side::South => "south",
        }
    }
}

impl FromStr for Side {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Side::ALL
            .into_iter()
            .find(|side| side.name() == s.to_ascii_lowercase())
            .ok_or_else(|| format!("unknown side `{s}`: expected east, north, west or south"))
    }
}

/// The reference's `wall_colors` option: colours of the East, North, West and South walls.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WallColours {
    /// `wall_colors=1`: all red.
    One,
    /// `wall_colors=2`: red, green, red, green (opposite walls alike).
    TwoSymmetric,
    /// `wall_colors=2.5`: red, red, green, green (adjacent walls alike).
    TwoAsymmetric,
    /// `wall_colors=3`: red, green, red, blue.
    Three,
    /// `wall_colors=3.5`: red, red, green, blue.
    ThreeAsymmetric,
    /// `wall_colors=4`: red, green, blue, purple.
    Four,
}

impl WallColours {
    pub const ALL: [WallColours; 6] = [
        WallColours::One,
        WallColours::TwoSymmetric,
        WallColours::TwoAsymmetric,
        WallColours::Three,
        WallColours::ThreeAsymmetric,
        WallColours::Four,
    ];

    /// Colours in the reference's list order `[East, North, West, South]`.
    pub fn colours(self) -> [Colour; 4] {
        use Colour::*;
        match self {
            WallColours::One => [Red, Red, Red, Red],
            WallColours::TwoSymmetric => [Red, Green, Red, Green],
            WallColours::TwoAsymmetric => [Red, Red, Green, Green],
            WallColours::Three => [Red, Green, Red, Blue],
            WallColours::ThreeAsymmetric => [Red, Red, Green, Blue],
            WallColours::Four => [Red, Green, Blue, Purple],
        }
    }

    /// The numeric code the reference constructor takes.
    pub fn code(self) -> f64 {
        match self {
            WallColours::One => 1.0,
            WallColours::TwoSymmetric => 2.0,
            WallColours::TwoAsymmetric => 2.5,
            WallColours::Three => 3.0,
            WallColours::ThreeAsymmetric => 3.5,
            WallColours::Four => 4.0,
        }
    }

    pub fn colour_of(self, side: Side) -> Colour {
        let c = self.colours();
        match side {
            Side::East => c[0],
            Side::North => c[1],
            Side::West => c[2],
            Side::South => c[3],
        }
    }
}

/// The seven maze variants of the paper (§A.3), named as the golden traces name them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Variant {
    FourWallColours,
    TwoAsymmetricWallColours,
    TwoSymmetricWallColours,
    OneWallColour,
    NorthPoster,
    EastPoster,
    WestPoster,
}

crate::named!(Variant {
    FourWallColours => "4_wall_colors",
    TwoAsymmetricWallColours => "2_asymmetric_wall_colors",
    TwoSymmetricWallColours => "2_symmetric_wall_colors",
    OneWallColour => "1_wall_color",
    NorthPoster => "north_poster",
    EastPoster => "east_poster",
    WestPoster => "west_poster",
});
crate::named!(@serde Variant);

/// A variant's other names and its arena: each a match with no wildcard, so a new variant does
/// not compile until it has them (docs/extending.md lists the rest).
impl Variant {
    /// The reference code's short name (`nav_<code>_batch16…` configs).
    pub fn code_name(self) -> &'static str {
        match self {
            Variant::FourWallColours => "4wall",
            Variant::TwoAsymmetricWallColours => "2wallasym",
            Variant::TwoSymmetricWallColours => "2wallsym",
            Variant::OneWallColour => "1wall",
            Variant::NorthPoster => "pdistal",
            Variant::EastPoster => "peast",
            Variant::WestPoster => "pwest",
        }
    }

    /// The paper's figure label.
    pub fn paper_name(self) -> &'static str {
        match self {
            Variant::FourWallColours => "4 Wall Colors",
            Variant::TwoAsymmetricWallColours => "2 Asymmetric Wall Colors",
            Variant::TwoSymmetricWallColours => "2 Symmetric Wall Colors",
            Variant::OneWallColour => "1 Wall Color",
            Variant::NorthPoster => "North Poster",
            Variant::EastPoster => "East Poster",
            Variant::WestPoster => "West Poster",
        }
    }

    /// The variant's wall colours and poster (§A.3).
    pub fn layout(self) -> Layout {
        let (walls, poster) = match self {
            Variant::FourWallColours => (WallColours::Four, None),
            Variant::TwoAsymmetricWallColours => (WallColours::TwoAsymmetric, None),
            Variant::TwoSymmetricWallColours => (WallColours::TwoSymmetric, None),
            Variant::OneWallColour => (WallColours::One, None),
            Variant::NorthPoster => (WallColours::One, Some(Side::North)),
            Variant::EastPoster => (WallColours::One, Some(Side::East)),
            Variant::WestPoster => (WallColours::One, Some(Side::West)),
        };
        Layout { walls, poster }
    }
}

/// Error for a variant name that is not one of [`Variant::ALL`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "unknown maze variant `{0}`; expected one of: {names}",
    names = Variant::ALL.map(Variant::name).join(", ")
)]
pub struct UnknownVariant(pub String);

impl FromStr for Variant {
    type Err = UnknownVariant;
    /// Accepts the canonical name and the reference code name (`pdistal`, `4wall`, …).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Variant::ALL
            .into_iter()
            .find(|v| v.name() == s || v.code_name() == s)
            .ok_or_else(|| UnknownVariant(s.to_string()))
    }
}

/// Wall colours plus optional poster: everything that distinguishes one arena from another.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Layout {
    pub walls: WallColours,
    pub poster: Option<Side>,
}

/// What a forward move ran into.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Obstacle {
    Wall(Side),
    Poster,
    Goal,
}

impl Obstacle {
    /// The name the golden traces use in their `collision` field.
    pub fn name(self) -> &'static str {
        match self {
            Obstacle::Wall(Side::East) => "east_wall",
            Obstacle::Wall(Side::North) => "north_wall",
            Obstacle::Wall(Side::West) => "west_wall",
            Obstacle::Wall(Side::South) => "south_wall",
            Obstacle::Poster => "poster",
            Obstacle::Goal => "goal",
        }
    }
}

/// Poster dimensions (§A.3): 2 units thick, 50 long, centred on the wall.
pub const POSTER_LENGTH: f64 = 50.0;
pub const POSTER_THICKNESS: f64 = 2.0;

/// The segments of one arena, in the reference's list order (which is also its tie-break order).
#[derive(Debug, Clone)]
pub struct Arena {
    pub layout: Layout,
    /// Visible segments: West, South, North, East, then the poster if any.
    pub visible: Vec<Segment>,
    /// Colour of each visible segment.
    pub visible_colour: Vec<Colour>,
    /// Collidable segments: the visible ones followed by the four platform edges.
    pub collidable: Vec<Segment>,
    /// What each collidable segment is.
    pub collidable_kind: Vec<Obstacle>,
}

impl Arena {
    pub fn new(layout: Layout) -> Self {
        let lo = 1.0;
        let hi = ARENA_SIZE - 1.0;
        let mut visible = vec![
            Segment::new(lo, 0.0, lo, ARENA_SIZE),
            Segment::new(0.0, lo, ARENA_SIZE, lo),
            Segment::new(0.0, hi, ARENA_SIZE, hi),
            Segment::new(hi, 0.0, hi, ARENA_SIZE),
        ];
        let sides = [Side::West, Side::South, Side::North, Side::East];
        let mut visible_colour: Vec<Colour> =
            sides.iter().map(|&s| layout.walls.colour_of(s)).collect();
        let mut collidable_kind: Vec<Obstacle> = sides.iter().map(|&s| Obstacle::Wall(s)).collect();
        if let Some(side) = layout.poster {
            visible.push(poster_segment(side));
            visible_colour.push(Colour::Yellow);
            collidable_kind.push(Obstacle::Poster);
        }
        let mut collidable = visible.clone();
        let [gx, gy] = GOAL_CORNER;
        let s = GOAL_SIDE;
        collidable.extend([
            Segment::new(gx, gy, gx, gy + s),
            Segment::new(gx, gy, gx + s, gy),
            Segment::new(gx, gy + s, gx + s, gy + s),
            Segment::new(gx + s, gy, gx + s, gy + s),
        ]);
        collidable_kind.extend([Obstacle::Goal; 4]);
        Arena {
            layout,
            visible,
            visible_colour,
            collidable,
            collidable_kind,
        }
    }
}

/// The poster's ray/collision segment: one unit in front of the wall face it hangs on.
pub fn poster_segment(side: Side) -> Segment {
    let a = (ARENA_SIZE - POSTER_LENGTH) / 2.0;
    let b = a + POSTER_LENGTH;
    let near = POSTER_THICKNESS;
    let far = ARENA_SIZE - POSTER_THICKNESS;
    match side {
        Side::East => Segment::new(far, a, far, b),
        Side::North => Segment::new(a, far, b, far),
        Side::West => Segment::new(near, a, near, b),
        Side::South => Segment::new(a, near, b, near),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn variant_names_round_trip() {
        for v in Variant::ALL {
            assert_eq!(v.name().parse::<Variant>(), Ok(v));
            assert_eq!(v.code_name().parse::<Variant>(), Ok(v));
        }
        let err = "south_poster".parse::<Variant>().unwrap_err();
        assert!(err.to_string().contains("north_poster"));
    }

    #[test]
    fn poster_sits_one_unit_in_front_of_its_wall() {
        assert_eq!(
            poster_segment(Side::North),
            Segment::new(125.0, 298.0, 175.0, 298.0)
        );
        assert_eq!(
            poster_segment(Side::East),
            Segment::new(298.0, 125.0, 298.0, 175.0)
        );
        assert_eq!(
            poster_segment(Side::West),
            Segment::new(2.0, 125.0, 2.0, 175.0)
        );
        assert_eq!(
            poster_segment(Side::South),
            Segment::new(125.0, 2.0, 175.0, 2.0)
        );
    }

    #[test]
    fn arena_lists_follow_reference_order() {
        let a = Arena::new(Variant::FourWallColours.layout());
        assert_eq!(a.visible.len(), 4);
        assert_eq!(a.collidable.len(), 8);
        assert_eq!(
            a.visible_colour,
            vec![Colour::Blue, Colour::Purple, Colour::Green, Colour::Red]
        );
        let p = Arena::new(Variant::NorthPoster.layout());
        assert_eq!(p.visible.len(), 5);
        assert_eq!(p.collidable_kind[4], Obstacle::Poster);
        assert_eq!(p.collidable_kind[5..], [Obstacle::Goal; 4]);
    }
}
