//! Search strategies of animal swim tracks in a circular water maze, in the vocabulary animal
//! researchers use, and their translation into the paper's five behaviour classes.
//!
//! The paper (Liu & Borisyuk) sorts its agents' square-maze trajectories into five classes and compares
//! them with mice (Overall et al. 2020, Rtrack) and humans (Schoenfeld et al. 2017). To make that
//! comparison from the animal side, a track in a round pool is first given one of the strategies of
//! Garthe, Behr & Kempermann 2009 (PLoS ONE 4:e5464) and Rtrack (Overall, Zocher, Garthe & Kempermann
//! 2020, bioRxiv 2020.02.27.967372), then mapped onto the paper's class and onto spatial/non-spatial.
//!
//! Rtrack calls strategies with a random forest trained on hand-labelled mouse tracks, which cannot be
//! reproduced without its training data; Garthe et al. used an ordered list of threshold rules (their
//! Matlab rules survive in Rtrack's `call_mwm_strategy_garthe`). This module follows the second route:
//! a short, ordered decision list over size-free track features, so every call can be explained by the
//! features it printed. Every threshold, its source, and which ones are this module's own choices are
//! listed in `docs/animal_tracks.md`; the constants below carry the same reasoning.
//!
//! Everything is computed in the pool's frame (origin at the pool centre) and in units of the pool
//! radius, so a track and its pool can be translated, scaled or mirrored without changing a call.
//! Time is counted in samples: the poses are taken as equally spaced in time. Fractions of time are
//! fractions of poses; path length and headings are measured on the track thinned to moves of 0.03 R,
//! so that neither tracking jitter nor the frame rate inflates them. Only the latency (in samples) and
//! the stationary fraction (a per-sample threshold) depend on the frame rate.

use std::f64::consts::{PI, TAU};

/// Outer zone ("wall zone"): farther than this from the centre, in pool radii. Rtrack's arena
/// definition (`read_arena`) uses 0.8 R, a ring 10 % of the pool diameter wide.
const WALL_ZONE: f64 = 0.8;
/// Half-width of the chaining annulus around the platform's distance from the centre, at least. Rtrack
/// uses ± the platform radius; a mouse platform is ≈ 0.07 R, narrow enough that ordinary swim noise
/// leaves the ring, so we take ± max(platform radius, 0.1 R) (our choice).
const ANNULUS_HALF_WIDTH: f64 = 0.1;
/// Half-angle of the goal corridor, a cone from the start towards the platform (degrees). Garthe's
/// rules count a step as off course when its direction deviates more than 22.5° from the start→goal
/// line; we use
/// 20° for positions, which is the same idea measured on where the animal is rather than on jittery
/// step directions (our choice).
const CORRIDOR_HALF_ANGLE_DEG: f64 = 20.0;
/// Poses this close to the start count as inside the corridor: there the bearing from the start is
/// undefined, and every track begins there (our choice, in pool radii).
const CORRIDOR_START_DISC: f64 = 0.1;
/// Steps shorter than this (pool radii) count towards the stationary fraction. 0.002 R is 1.5 mm in a
/// 1.5 m pool, below video-tracking noise, and a turn in place of an RL agent moves exactly 0 (our
/// choice).
const STILL_STEP: f64 = 0.002;
/// The same stillness as a speed, in pool radii per second, for tracks with times: [`STILL_STEP`]
/// per sample at 25 Hz (a common tracking rate, e.g. EthoVision's default), so a 25 Hz track is
/// judged alike with or without its times.
pub const STILL_SPEED: f64 = STILL_STEP * 25.0;
/// Path length and headings are measured on the track thinned to moves of at least this length (pool
/// radii): a pose is kept once it is this far from the last kept one, and the heading is the direction
/// of that move; poses in between are stationary and keep the previous heading. Measured on raw samples,
/// tracking jitter of a few millimetres adds to every step and turns each heading at random, so path
/// length, efficiency and turning would depend on the camera's noise and frame rate. 0.03 R is 2.25 cm
/// in a 1.5 m pool, above tracking noise and below the loops and zig-zags the strategies are made of;
/// an RL agent's forward step (10 in a 150-radius arena) is longer, so its track is used as is (our
/// choice).
const MOVE_STEP: f64 = 0.03;
/// Distance over which the initial heading is measured (pool radii, or half the start–platform distance
/// if that is shorter): long enough that a few noisy samples do not decide it (our choice).
const INITIAL_HEADING_BASE: f64 = 0.2;
/// The final approach starts at the last pose at least this far from the platform centre (pool radii,
/// our choice): far enough that a straight approach is a decision, not the last stroke.
const APPROACH_START: f64 = 0.4;
/// Side of the grid cells used for surface coverage (pool radii; 80 cells have their centre in the
/// pool). Garthe used an ellipse around the path instead (our [`spread_area`]); a grid also sees holes
/// in the searched region (our choice).
const COVERAGE_CELL: f64 = 0.2;
/// Track segments are sampled this densely for coverage so that it does not depend on the sampling
/// rate (pool radii).
const COVERAGE_STEP: f64 = 0.05;
/// Steps with an end closer than this to the centre are skipped for the angular sweep (pool radii,
/// our choice): the sweep is meant to measure going round the pool, and near the centre a small move
/// or a small loop changes the polar angle by a lot (a loop around the centre adds a whole turn).
const SWEEP_CENTRE_DISC: f64 = 0.2;
/// The heading error assigned when no heading exists (a track that never moves): the mean absolute
/// error of a uniformly random heading.
const NO_HEADING_ERROR_DEG: f64 = 90.0;

/// A circular pool with a circular platform, in the track's coordinates.
///
/// Built only through [`Pool::new`], so every pool a classifier sees is valid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pool {
    center: [f64; 2],
    radius: f64,
    platform: [f64; 2],
    platform_radius: f64,
}

/// Why a pool description is unusable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PoolError {
    #[error("pool geometry must be finite: center {center:?}, radius {radius}, platform {platform:?}, platform radius {platform_radius}")]
    NonFinite {
        center: [f64; 2],
        radius: f64,
        platform: [f64; 2],
        platform_radius: f64,
    },
    #[error("the pool radius must be positive, got {0}")]
    Radius(f64),
    #[error("the platform radius must be positive, got {0}")]
    PlatformRadius(f64),
    #[error("the platform (centre {distance} from the pool centre, radius {platform_radius}) does not lie inside the pool of radius {radius}")]
    PlatformOutside {
        distance: f64,
        platform_radius: f64,
        radius: f64,
    },
}

impl Pool {
    /// Checks that both radii are positive and that the whole platform lies inside the pool: a
    /// platform reaching past the wall has no meaning, and every size-free feature divides by `radius`.
    pub fn new(
        center: [f64; 2],
        radius: f64,
        platform: [f64; 2],
        platform_radius: f64,
    ) -> Result<Self, PoolError> {
        let all = [
            center[0],
            center[1],
            radius,
            platform[0],
            platform[1],
            platform_radius,
        ];
        if !all.iter().all(|v| v.is_finite()) {
            return Err(PoolError::NonFinite {
                center,
                radius,
                platform,
                platform_radius,
            });
        }
        if radius <= 0.0 {
            return Err(PoolError::Radius(radius));
        }
        if platform_radius <= 0.0 {
            return Err(PoolError::PlatformRadius(platform_radius));
        }
        let distance = (platform[0] - center[0]).hypot(platform[1] - center[1]);
        if distance + platform_radius > radius {
            return Err(PoolError::PlatformOutside {
                distance,
                platform_radius,
                radius,
            });
        }
        Ok(Pool {
            center,
            radius,
            platform,
            platform_radius,
        })
    }

    pub fn center(&self) -> [f64; 2] {
        self.center
    }

    pub fn radius(&self) -> f64 {
        self.radius
    }

    pub fn platform(&self) -> [f64; 2] {
        self.platform
    }

    pub fn platform_radius(&self) -> f64 {
        self.platform_radius
    }

    /// A point in the pool frame: origin at the centre, unit = the pool radius.
    fn normalise(&self, p: [f64; 2]) -> [f64; 2] {
        [
            (p[0] - self.center[0]) / self.radius,
            (p[1] - self.center[1]) / self.radius,
        ]
    }
}

/// Search strategies of Garthe et al. 2009 and Rtrack (Overall et al. 2020), plus immobility.
///
/// Spatial (allocentric, "hippocampus-dependent") are directed search, corrected search, focal search
/// and direct path: Garthe et al. 2009 group directed search, focal search and direct swimming as the
/// spatially precise, hippocampus-dependent strategies, and Rtrack's strategy description lists directed
/// search, corrected path and direct path as allocentric. Everything else is non-spatial: thigmotaxis,
/// circling and random path are Rtrack's "non-goal-oriented" strategies, scanning and chaining its
/// "procedural" (egocentric) ones, which Garthe et al. also count as not hippocampus-dependent.
/// Immobility is neither author's category; it is added because the paper's `stuck` class needs an
/// animal counterpart, and an animal that does not swim shows no spatial knowledge.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum AnimalStrategy {
    /// Swims along the wall (most of the time in the outer 0.2 R).
    Thigmotaxis,
    /// Repeated tight loops around a roughly fixed point away from the platform (Rtrack's circling).
    Circling,
    /// Wanders over the whole pool without a recognisable pattern.
    RandomPath,
    /// Searches a restricted, mostly central part of the pool with loops or zig-zags.
    Scanning,
    /// Circles at the platform's distance from the wall (in the platform's annulus).
    Chaining,
    /// Heads roughly towards the platform, with deviations, staying mostly in the goal corridor.
    DirectedSearch,
    /// Starts in a wrong direction, then corrects and swims straight to the platform (Rtrack's
    /// "corrected path").
    CorrectedSearch,
    /// Searches close around the platform.
    FocalSearch,
    /// Swims straight to the platform.
    DirectPath,
    /// Barely moves.
    Immobile,
    /// Fits no rule (Garthe's scheme leaves such tracks unclassified), or has fewer than 2 poses
    /// left after missing samples are dropped. Neither spatial nor any of the paper's classes.
    Unknown,
}

impl AnimalStrategy {
    /// All strategies, from the least to the most goal-directed, then immobility and unknown.
    pub const ALL: [AnimalStrategy; 11] = [
        AnimalStrategy::Thigmotaxis,
        AnimalStrategy::Circling,
        AnimalStrategy::RandomPath,
        AnimalStrategy::Scanning,
        AnimalStrategy::Chaining,
        AnimalStrategy::DirectedSearch,
        AnimalStrategy::CorrectedSearch,
        AnimalStrategy::FocalSearch,
        AnimalStrategy::DirectPath,
        AnimalStrategy::Immobile,
        AnimalStrategy::Unknown,
    ];

    pub fn name(self) -> &'static str {
        match self {
            AnimalStrategy::Thigmotaxis => "thigmotaxis",
            AnimalStrategy::Circling => "circling",
            AnimalStrategy::RandomPath => "random_path",
            AnimalStrategy::Scanning => "scanning",
            AnimalStrategy::Chaining => "chaining",
            AnimalStrategy::DirectedSearch => "directed_search",
            AnimalStrategy::CorrectedSearch => "corrected_search",
            AnimalStrategy::FocalSearch => "focal_search",
            AnimalStrategy::DirectPath => "direct_path",
            AnimalStrategy::Immobile => "immobile",
            AnimalStrategy::Unknown => "unknown",
        }
    }

    /// Spatial (allocentric) per Garthe et al. 2009 and Rtrack; see the type's documentation.
    pub fn is_spatial(self) -> bool {
        matches!(
            self,
            AnimalStrategy::DirectedSearch
                | AnimalStrategy::CorrectedSearch
                | AnimalStrategy::FocalSearch
                | AnimalStrategy::DirectPath
        )
    }

    /// The nearest of the paper's five classes.
    ///
    /// A direct path is `direct`. Directed, corrected and focal search reach the platform by spatial
    /// knowledge but not in one straight swim, which is what the paper's `uncertain_direct`
    /// ("Indirect": to the platform after a few detours) describes. Chaining and thigmotaxis circle the
    /// pool at a roughly fixed wall distance, the behaviour the paper calls `circling` and itself
    /// compares with chaining; Rtrack's tight-loop circling is non-spatial looping too. Random path and
    /// scanning move without using the platform's position; the paper's only non-spatial class for an
    /// agent that keeps moving is `circling`, so they go there, although they do not circle (the
    /// alternative, `stuck`, would claim they barely move). Immobility is `stuck`. `corner_test` is never
    /// produced: it is the square maze's habit of checking corners, and a round pool has none. A track
    /// no rule fits is `unknown`, outside the five classes, so that shares over classified tracks are
    /// not diluted by a guess.
    pub fn paper_class(self) -> &'static str {
        match self {
            AnimalStrategy::DirectPath => "direct",
            AnimalStrategy::DirectedSearch
            | AnimalStrategy::CorrectedSearch
            | AnimalStrategy::FocalSearch => "uncertain_direct",
            AnimalStrategy::Chaining
            | AnimalStrategy::Thigmotaxis
            | AnimalStrategy::Circling
            | AnimalStrategy::RandomPath
            | AnimalStrategy::Scanning => "circling",
            AnimalStrategy::Immobile => "stuck",
            AnimalStrategy::Unknown => "unknown",
        }
    }
}

impl std::fmt::Display for AnimalStrategy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Size-free features of one track. Distances and lengths are in pool radii, angles in degrees,
/// turns in full turns, fractions over poses (or steps, where noted) in `[0, 1]`.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackFeatures {
    /// Number of poses.
    pub poses: usize,
    /// Total swim distance (of the track thinned to moves of at least 0.03 R).
    pub path_length: f64,
    /// Sample index of the first pose on the platform, or the last index if it was never reached
    /// (animal studies report the trial's ceiling latency for a failed trial).
    pub latency: usize,
    /// Whether some pose lies within the platform radius of its centre.
    pub success: bool,
    /// Distance from the start to the platform centre.
    pub start_distance: f64,
    /// Mean distance to the platform centre (Garthe's dtGOAL, Gallagher's proximity).
    pub mean_dist_platform: f64,
    /// Mean distance to the pool centre (Garthe's dtCENTER).
    pub mean_dist_center: f64,
    /// Mean distance to the track's own centroid: how spread out the search is.
    pub mean_dist_centroid: f64,
    /// Largest distance from the start.
    pub max_excursion: f64,
    /// Fraction of poses in the outer zone, r > 0.8 R.
    pub wall_fraction: f64,
    /// Fraction of poses whose distance from the centre is within max(platform radius, 0.1 R) of the
    /// platform's: the ring a chaining animal swims in.
    pub annulus_fraction: f64,
    /// Fraction of poses in the goal corridor: within 20° of the start→platform bearing seen from the
    /// start and no farther from the start than the platform's far edge, or within 0.1 R of the start.
    pub corridor_fraction: f64,
    /// Angle between the start→platform bearing and the start→(first pose 0.2 R away) direction.
    pub initial_heading_error: f64,
    /// Mean over moves (of at least 0.03 R) begun off the platform of the angle between the move's
    /// heading and the bearing from where it began to the platform (Garthe's mean alpha).
    pub mean_heading_error: f64,
    /// (start distance − platform radius) / path length up to the platform; 0 if never reached.
    pub path_efficiency: f64,
    /// The same ratio for the final approach, from the last pose at least 0.4 R from the platform
    /// centre; 0 if never reached.
    pub approach_efficiency: f64,
    /// Fraction of the pool's 0.2 R grid cells the path passes through.
    pub coverage: f64,
    /// Area of the 2σ covariance ellipse of the poses over the pool area (1 for poses spread uniformly
    /// over the pool): the convex spread of the search.
    pub spread_area: f64,
    /// Net unwrapped rotation around the pool centre, in turns, unsigned.
    pub angular_sweep: f64,
    /// Net unwrapped rotation of the heading from move to move, in turns, unsigned.
    pub heading_turns: f64,
    /// Heading turns per pool radius of path: 1/(2π r) for loops of radius r.
    pub turn_density: f64,
    /// Fraction of steps shorter than 0.002 R.
    pub stationary_fraction: f64,
}

impl TrackFeatures {
    /// The numeric features' names, in the order of [`TrackFeatures::values`] (the columns of
    /// `tool classify --arena circle --features`, the inputs of a fitted [`super::animal_model`]).
    pub const NAMES: [&'static str; 22] = [
        "poses",
        "path_length",
        "latency",
        "success",
        "start_distance",
        "mean_dist_platform",
        "mean_dist_center",
        "mean_dist_centroid",
        "max_excursion",
        "wall_fraction",
        "annulus_fraction",
        "corridor_fraction",
        "initial_heading_error",
        "mean_heading_error",
        "path_efficiency",
        "approach_efficiency",
        "coverage",
        "spread_area",
        "angular_sweep",
        "heading_turns",
        "turn_density",
        "stationary_fraction",
    ];

    /// Every feature as a number (counts as `f64`, `success` as 0 or 1), in the order of
    /// [`TrackFeatures::NAMES`].
    pub fn values(&self) -> [f64; 22] {
        [
            self.poses as f64,
            self.path_length,
            self.latency as f64,
            f64::from(u8::from(self.success)),
            self.start_distance,
            self.mean_dist_platform,
            self.mean_dist_center,
            self.mean_dist_centroid,
            self.max_excursion,
            self.wall_fraction,
            self.annulus_fraction,
            self.corridor_fraction,
            self.initial_heading_error,
            self.mean_heading_error,
            self.path_efficiency,
            self.approach_efficiency,
            self.coverage,
            self.spread_area,
            self.angular_sweep,
            self.heading_turns,
            self.turn_density,
            self.stationary_fraction,
        ]
    }
}

/// The call for one track.
#[derive(Debug, Clone, PartialEq)]
pub struct AnimalLabel {
    pub strategy: AnimalStrategy,
    /// `strategy.is_spatial()`.
    pub spatial: bool,
    /// `strategy.paper_class()`.
    pub paper_class: &'static str,
    /// How clearly the track met the rule that called it: 0.5 when some threshold was only just met,
    /// 1 when every condition cleared its threshold by its full margin; 0 for `unknown` (no rule
    /// matched: Garthe's scheme says unknown, and Rtrack reports confidence 0 for calls it cannot
    /// make).
    pub confidence: f64,
    pub features: TrackFeatures,
}

/// Why a single track cannot be classified.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrackError {
    #[error("a track needs at least 2 poses, got {poses}")]
    TooShort { poses: usize },
    #[error("pose {index} is not finite: ({x}, {y})")]
    NonFinite { index: usize, x: f64, y: f64 },
    #[error("times: {message}")]
    Times { message: String },
}

/// Why a table of tracks cannot be classified; names the episode (and `t`) at fault.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AnimalError {
    #[error("columns differ in length: episode {episode}, t {t}, x {x}, y {y}")]
    ColumnLengths {
        episode: usize,
        t: usize,
        x: usize,
        y: usize,
    },
    #[error("episode {episode} has no pose at t = 0 (its earliest t is {first})")]
    NoStart { episode: i64, first: i64 },
    #[error("episode {episode} has more than one pose at t = {t}")]
    DuplicateT { episode: i64, t: i64 },
    #[error("episode {episode} at t = {t}: position ({x}, {y}) is not finite")]
    NonFinite {
        episode: i64,
        t: i64,
        x: f64,
        y: f64,
    },
    #[error("episode {episode} has {poses} pose(s); a track needs at least 2")]
    TooShort { episode: i64, poses: usize },
}

/// Calls the strategy of one track (positions at equal time steps, the start first).
pub fn classify_track(pool: &Pool, track: &[[f64; 2]]) -> Result<AnimalLabel, TrackError> {
    classify_timed_track(pool, track, None)
}

/// [`classify_track`] with each pose's time in seconds, when the tracker exported it: stillness is
/// then judged by speed ([`STILL_SPEED`]), so unequal sampling and dropped samples do not make a
/// swimming animal look still or a still one swim. `times` must rise strictly, one per pose.
pub fn classify_timed_track(
    pool: &Pool,
    track: &[[f64; 2]],
    times: Option<&[f64]>,
) -> Result<AnimalLabel, TrackError> {
    if track.len() < 2 {
        return Err(TrackError::TooShort { poses: track.len() });
    }
    if let Some((index, p)) = track
        .iter()
        .enumerate()
        .find(|(_, p)| !(p[0].is_finite() && p[1].is_finite()))
    {
        return Err(TrackError::NonFinite {
            index,
            x: p[0],
            y: p[1],
        });
    }
    if let Some(times) = times {
        if times.len() != track.len() {
            return Err(TrackError::Times {
                message: format!("{} times for {} poses", times.len(), track.len()),
            });
        }
        if let Some(k) = (1..times.len())
            .find(|&k| times[k].partial_cmp(&times[k - 1]) != Some(std::cmp::Ordering::Greater))
        {
            return Err(TrackError::Times {
                message: format!(
                    "time {} at pose {k} does not follow {} (times must rise)",
                    times[k],
                    times[k - 1]
                ),
            });
        }
    }
    Ok(label_timed(pool, track, times))
}

/// Calls the strategy of every episode of a long table (one row per pose).
///
/// Rows may come in any order; each episode's rows are sorted by `t` and taken as consecutive samples
/// (a gap in `t` is not filled in). Each episode needs a pose at `t = 0`, distinct `t`s, finite
/// positions and at least 2 poses. The result is ordered by episode.
pub fn classify_tracks(
    pool: &Pool,
    episodes: &[i64],
    t: &[i64],
    x: &[f64],
    y: &[f64],
) -> Result<Vec<(i64, AnimalLabel)>, AnimalError> {
    let n = episodes.len();
    if t.len() != n || x.len() != n || y.len() != n {
        return Err(AnimalError::ColumnLengths {
            episode: n,
            t: t.len(),
            x: x.len(),
            y: y.len(),
        });
    }
    let mut rows: std::collections::BTreeMap<i64, Vec<usize>> = std::collections::BTreeMap::new();
    for (i, &e) in episodes.iter().enumerate() {
        rows.entry(e).or_default().push(i);
    }
    let mut labels = Vec::with_capacity(rows.len());
    for (episode, mut idx) in rows {
        idx.sort_by_key(|&i| t[i]);
        let first = t[idx[0]];
        if first != 0 {
            return Err(AnimalError::NoStart { episode, first });
        }
        if let Some(w) = idx.windows(2).find(|w| t[w[0]] == t[w[1]]) {
            return Err(AnimalError::DuplicateT {
                episode,
                t: t[w[0]],
            });
        }
        if let Some(&i) = idx
            .iter()
            .find(|&&i| !(x[i].is_finite() && y[i].is_finite()))
        {
            return Err(AnimalError::NonFinite {
                episode,
                t: t[i],
                x: x[i],
                y: y[i],
            });
        }
        if idx.len() < 2 {
            return Err(AnimalError::TooShort {
                episode,
                poses: idx.len(),
            });
        }
        let track: Vec<[f64; 2]> = idx.iter().map(|&i| [x[i], y[i]]).collect();
        labels.push((episode, label(pool, &track)));
    }
    Ok(labels)
}

/// Classifies a validated track (≥ 2 finite poses).
fn label(pool: &Pool, track: &[[f64; 2]]) -> AnimalLabel {
    label_timed(pool, track, None)
}

/// [`label`] with validated times (rising, one per pose) when given.
fn label_timed(pool: &Pool, track: &[[f64; 2]], times: Option<&[f64]>) -> AnimalLabel {
    let features = features(pool, track, times);
    let (strategy, confidence) = RULES
        .iter()
        .find_map(|rule| {
            rule.confidence(&features)
                .map(|confidence| (rule.strategy, confidence))
        })
        .unwrap_or((AnimalStrategy::Unknown, 0.0));
    AnimalLabel {
        strategy,
        spatial: strategy.is_spatial(),
        paper_class: strategy.paper_class(),
        confidence,
        features,
    }
}

/// One feature a rule can test.
#[derive(Debug, Clone, Copy)]
enum Feature {
    MeanDistPlatform,
    MeanDistCenter,
    MeanDistCentroid,
    WallFraction,
    AnnulusFraction,
    CorridorFraction,
    InitialHeadingError,
    MeanHeadingError,
    PathEfficiency,
    ApproachEfficiency,
    Coverage,
    SpreadArea,
    AngularSweep,
    HeadingTurns,
    TurnDensity,
    StationaryFraction,
}

impl Feature {
    fn of(self, f: &TrackFeatures) -> f64 {
        match self {
            Feature::MeanDistPlatform => f.mean_dist_platform,
            Feature::MeanDistCenter => f.mean_dist_center,
            Feature::MeanDistCentroid => f.mean_dist_centroid,
            Feature::WallFraction => f.wall_fraction,
            Feature::AnnulusFraction => f.annulus_fraction,
            Feature::CorridorFraction => f.corridor_fraction,
            Feature::InitialHeadingError => f.initial_heading_error,
            Feature::MeanHeadingError => f.mean_heading_error,
            Feature::PathEfficiency => f.path_efficiency,
            Feature::ApproachEfficiency => f.approach_efficiency,
            Feature::Coverage => f.coverage,
            Feature::SpreadArea => f.spread_area,
            Feature::AngularSweep => f.angular_sweep,
            Feature::HeadingTurns => f.heading_turns,
            Feature::TurnDensity => f.turn_density,
            Feature::StationaryFraction => f.stationary_fraction,
        }
    }
}

/// One condition of a rule. The margin (last field) is how far past the threshold a value must be for
/// the condition to count as met with full confidence.
#[derive(Debug, Clone, Copy)]
enum Test {
    Reached,
    NotReached,
    AtLeast(Feature, f64, f64),
    AtMost(Feature, f64, f64),
}

impl Test {
    /// `None` if the condition fails, else how clearly it holds in `[0, 1]`.
    fn clearance(self, f: &TrackFeatures) -> Option<f64> {
        let (beyond, margin) = match self {
            Test::Reached => return f.success.then_some(1.0),
            Test::NotReached => return (!f.success).then_some(1.0),
            Test::AtLeast(feature, threshold, margin) => (feature.of(f) - threshold, margin),
            Test::AtMost(feature, threshold, margin) => (threshold - feature.of(f), margin),
        };
        (beyond >= 0.0).then(|| (beyond / margin).min(1.0))
    }
}

/// A rule: all tests must hold.
struct Rule {
    strategy: AnimalStrategy,
    all: &'static [Test],
}

impl Rule {
    fn confidence(&self, f: &TrackFeatures) -> Option<f64> {
        self.all
            .iter()
            .try_fold(1.0f64, |worst, test| {
                test.clearance(f).map(|c| worst.min(c))
            })
            .map(|worst| 0.5 + 0.5 * worst)
    }
}

/// The decision list, tried in order; the first rule whose tests all hold names the strategy.
///
/// The order is Garthe's (most goal-directed first, so a track that qualifies as a direct path is not
/// also called a search), with immobility in front (an animal that does not move satisfies "stays near
/// X" rules trivially) and Rtrack's corrected path and circling slotted in. Thresholds are in pool radii,
/// degrees and fractions; see `docs/animal_tracks.md` for the source of each.
const RULES: &[Rule] = &[
    // Stays within ≈ 0.05 R of one place without reaching the platform. The mean distance to the
    // track's centroid rather than the largest excursion, so that one tracking glitch or a single short
    // swim does not make a floating animal a swimmer.
    Rule {
        strategy: AnimalStrategy::Immobile,
        all: &[
            Test::NotReached,
            Test::AtMost(Feature::MeanDistCentroid, 0.05, 0.025),
        ],
    },
    // Or floats for most of the trial.
    Rule {
        strategy: AnimalStrategy::Immobile,
        all: &[
            Test::NotReached,
            Test::AtLeast(Feature::StationaryFraction, 0.8, 0.1),
        ],
    },
    // Reaches the platform on a near-straight line (Garthe: mean heading error < 25°, ≥ 80 % of
    // steps within 15°).
    Rule {
        strategy: AnimalStrategy::DirectPath,
        all: &[
            Test::Reached,
            Test::AtLeast(Feature::PathEfficiency, 0.7, 0.1),
            Test::AtLeast(Feature::CorridorFraction, 0.8, 0.1),
        ],
    },
    // Stays close to the platform (Garthe: mean distance < 0.36 R) in a compact region.
    Rule {
        strategy: AnimalStrategy::FocalSearch,
        all: &[
            Test::AtMost(Feature::MeanDistPlatform, 0.36, 0.1),
            Test::AtMost(Feature::MeanDistCentroid, 0.3, 0.1),
        ],
    },
    // Sets off the wrong way, then swims straight in (Rtrack's corrected path): the detour costs at most
    // as much as the direct part, so the whole path is at most twice the straight line.
    Rule {
        strategy: AnimalStrategy::CorrectedSearch,
        all: &[
            Test::Reached,
            Test::AtLeast(Feature::InitialHeadingError, 45.0, 30.0),
            Test::AtLeast(Feature::ApproachEfficiency, 0.7, 0.15),
            Test::AtLeast(Feature::PathEfficiency, 0.5, 0.1),
        ],
    },
    // Mostly inside the goal corridor (Garthe: < 45 % of steps off course).
    Rule {
        strategy: AnimalStrategy::DirectedSearch,
        all: &[Test::AtLeast(Feature::CorridorFraction, 0.5, 0.2)],
    },
    // Several tight loops (≥ 3 heading turns, ≤ 0.27 R of path per turn on average) around one place.
    // After the corridor rules: loops on the way to the platform are part of a directed search.
    Rule {
        strategy: AnimalStrategy::Circling,
        all: &[
            Test::AtLeast(Feature::HeadingTurns, 3.0, 2.0),
            Test::AtLeast(Feature::TurnDensity, 0.6, 0.3),
            Test::AtMost(Feature::MeanDistCentroid, 0.35, 0.1),
        ],
    },
    // Mostly in the platform's annulus (Garthe: > 50 %), going round the pool.
    Rule {
        strategy: AnimalStrategy::Chaining,
        all: &[
            Test::AtLeast(Feature::AnnulusFraction, 0.5, 0.2),
            Test::AtLeast(Feature::AngularSweep, 0.5, 0.5),
        ],
    },
    // Mostly in the wall zone (Garthe: > 65 %).
    Rule {
        strategy: AnimalStrategy::Thigmotaxis,
        all: &[Test::AtLeast(Feature::WallFraction, 0.65, 0.2)],
    },
    // Outside the corridor but heading for the platform on average (Garthe's directed search is
    // defined on headings): a heading unrelated to the platform errs by 90° on average. After chaining,
    // because a chain that meets the platform also heads roughly towards it near the end.
    Rule {
        strategy: AnimalStrategy::DirectedSearch,
        all: &[Test::AtMost(Feature::MeanHeadingError, 60.0, 15.0)],
    },
    // A restricted, central region (Garthe: ellipse < 70 % of the pool, mean distance to the centre
    // < 0.6 R), entering at most half of the pool's cells.
    Rule {
        strategy: AnimalStrategy::Scanning,
        all: &[
            Test::AtMost(Feature::SpreadArea, 0.6, 0.2),
            Test::AtMost(Feature::MeanDistCenter, 0.6, 0.15),
            Test::AtMost(Feature::Coverage, 0.5, 0.15),
        ],
    },
    // Much of the pool (Garthe: ellipse > 35 % of the pool).
    Rule {
        strategy: AnimalStrategy::RandomPath,
        all: &[Test::AtLeast(Feature::Coverage, 0.35, 0.2)],
    },
];

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// `θ` wrapped into `[−π, π)`.
fn wrap(theta: f64) -> f64 {
    (theta + PI).rem_euclid(TAU) - PI
}

fn bearing(from: [f64; 2], to: [f64; 2]) -> f64 {
    (to[1] - from[1]).atan2(to[0] - from[0])
}

fn mean(values: impl Iterator<Item = f64>) -> f64 {
    let (sum, n) = values.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    if n == 0 {
        0.0
    } else {
        sum / n as f64
    }
}

/// Swim distance along `q[from..=to]`, thinned to moves of at least [`MOVE_STEP`], plus the last
/// shorter stretch to `q[to]`.
fn length(q: &[[f64; 2]], from: usize, to: usize) -> f64 {
    let mut anchor = q[from];
    let mut total = 0.0;
    for &p in &q[from + 1..=to] {
        let d = dist(anchor, p);
        if d >= MOVE_STEP {
            total += d;
            anchor = p;
        }
    }
    total + dist(anchor, q[to])
}

/// (straight distance to the platform edge) / (swim distance), capped at 1; 1 when no swim was needed.
fn efficiency(q: &[[f64; 2]], from: usize, to: usize, goal: [f64; 2], rho: f64) -> f64 {
    let straight = (dist(q[from], goal) - rho).max(0.0);
    let swum = length(q, from, to);
    if swum <= 0.0 {
        1.0
    } else {
        (straight / swum).min(1.0)
    }
}

/// The moves of the thinned track (see [`MOVE_STEP`]): where each began and its heading.
fn moves(q: &[[f64; 2]]) -> Vec<([f64; 2], f64)> {
    let mut anchor = q[0];
    let mut out = Vec::new();
    for &p in &q[1..] {
        if dist(anchor, p) >= MOVE_STEP {
            out.push((anchor, bearing(anchor, p)));
            anchor = p;
        }
    }
    out
}

fn initial_heading_error(q: &[[f64; 2]], goal: [f64; 2], rho: f64) -> f64 {
    let start = q[0];
    let d0 = dist(start, goal);
    if d0 <= rho {
        return 0.0;
    }
    let base = INITIAL_HEADING_BASE.min(0.5 * d0);
    let far = q
        .iter()
        .copied()
        .find(|&p| dist(p, start) >= base)
        .or_else(|| {
            q.iter()
                .copied()
                .max_by(|a, b| dist(*a, start).total_cmp(&dist(*b, start)))
                .filter(|&p| dist(p, start) >= STILL_STEP)
        });
    match far {
        Some(p) => wrap(bearing(start, p) - bearing(start, goal))
            .abs()
            .to_degrees(),
        None => NO_HEADING_ERROR_DEG,
    }
}

fn corridor_fraction(q: &[[f64; 2]], goal: [f64; 2], rho: f64) -> f64 {
    let start = q[0];
    let reach = dist(start, goal) + rho;
    let towards = bearing(start, goal);
    let half = CORRIDOR_HALF_ANGLE_DEG.to_radians();
    mean(q.iter().map(|&p| {
        let d = dist(p, start);
        let inside = d <= CORRIDOR_START_DISC
            || (d <= reach && wrap(bearing(start, p) - towards).abs() <= half);
        f64::from(u8::from(inside))
    }))
}

/// Fraction of the grid cells whose centre lies in the pool that the (densely resampled) path enters.
fn coverage(q: &[[f64; 2]]) -> f64 {
    const HALF: i64 = 5; // cells of side 0.2 span [−1, 1) in 10 columns
    let side = (2 * HALF) as usize;
    let cell = |p: [f64; 2]| -> (usize, usize) {
        let index = |v: f64| ((v / COVERAGE_CELL).floor() as i64).clamp(-HALF, HALF - 1) + HALF;
        (index(p[0]) as usize, index(p[1]) as usize)
    };
    let in_pool = |i: usize, j: usize| {
        let centre = |k: usize| (k as f64 + 0.5) * COVERAGE_CELL - 1.0;
        centre(i).hypot(centre(j)) < 1.0
    };
    let mut visited = vec![false; side * side];
    let mut mark = |p: [f64; 2]| {
        let (i, j) = cell(p);
        visited[i * side + j] = true;
    };
    mark(q[0]);
    for w in q.windows(2) {
        let pieces = (dist(w[0], w[1]) / COVERAGE_STEP).ceil().max(1.0) as usize;
        for s in 1..=pieces {
            let f = s as f64 / pieces as f64;
            mark([
                w[0][0] + f * (w[1][0] - w[0][0]),
                w[0][1] + f * (w[1][1] - w[0][1]),
            ]);
        }
    }
    let (mut pool_cells, mut entered) = (0usize, 0usize);
    for i in 0..side {
        for j in 0..side {
            if in_pool(i, j) {
                pool_cells += 1;
                entered += usize::from(visited[i * side + j]);
            }
        }
    }
    entered as f64 / pool_cells as f64
}

/// 4·√det Σ: the 2σ covariance ellipse's area π·2σ₁·2σ₂ over the unit pool's area π.
fn spread_area(q: &[[f64; 2]], centroid: [f64; 2]) -> f64 {
    let sxx = mean(q.iter().map(|p| (p[0] - centroid[0]).powi(2)));
    let syy = mean(q.iter().map(|p| (p[1] - centroid[1]).powi(2)));
    let sxy = mean(
        q.iter()
            .map(|p| (p[0] - centroid[0]) * (p[1] - centroid[1])),
    );
    4.0 * (sxx * syy - sxy * sxy).max(0.0).sqrt()
}

fn angular_sweep(q: &[[f64; 2]]) -> f64 {
    let origin = [0.0, 0.0];
    let total: f64 = q
        .windows(2)
        .filter(|w| {
            dist(w[0], origin) >= SWEEP_CENTRE_DISC && dist(w[1], origin) >= SWEEP_CENTRE_DISC
        })
        .map(|w| wrap(bearing(origin, w[1]) - bearing(origin, w[0])))
        .sum();
    total.abs() / TAU
}

fn features(pool: &Pool, track: &[[f64; 2]], times: Option<&[f64]>) -> TrackFeatures {
    let q: Vec<[f64; 2]> = track.iter().map(|&p| pool.normalise(p)).collect();
    let goal = pool.normalise(pool.platform);
    let rho = pool.platform_radius / pool.radius;
    let n = q.len();
    let start = q[0];

    let path_length = length(&q, 0, n - 1);
    let reached = q.iter().position(|&p| dist(p, goal) <= rho);
    let latency = reached.unwrap_or(n - 1);
    let centroid = [mean(q.iter().map(|p| p[0])), mean(q.iter().map(|p| p[1]))];
    let goal_radius = dist(goal, [0.0, 0.0]);
    let annulus = ANNULUS_HALF_WIDTH.max(rho);
    let fraction =
        |inside: &dyn Fn([f64; 2]) -> bool| mean(q.iter().map(|&p| f64::from(u8::from(inside(p)))));

    let (path_efficiency, approach_efficiency) = match reached {
        Some(k) => {
            let from = q[..=k]
                .iter()
                .rposition(|&p| dist(p, goal) >= APPROACH_START)
                .unwrap_or(0);
            (
                efficiency(&q, 0, k, goal, rho),
                efficiency(&q, from, k, goal, rho),
            )
        }
        None => (0.0, 0.0),
    };

    let moves = moves(&q);
    let errors: Vec<f64> = moves
        .iter()
        .filter(|(from, _)| dist(*from, goal) > rho)
        .map(|&(from, h)| wrap(h - bearing(from, goal)).abs().to_degrees())
        .collect();
    let mean_heading_error = if errors.is_empty() {
        NO_HEADING_ERROR_DEG
    } else {
        mean(errors.into_iter())
    };
    let heading_turns = moves
        .windows(2)
        .map(|w| wrap(w[1].1 - w[0].1))
        .sum::<f64>()
        .abs()
        / TAU;
    let turn_density = if path_length > 0.0 {
        heading_turns / path_length
    } else {
        0.0
    };
    let still = |k: usize| match times {
        Some(t) => dist(q[k], q[k + 1]) / (t[k + 1] - t[k]) < STILL_SPEED,
        None => dist(q[k], q[k + 1]) < STILL_STEP,
    };
    let stationary_fraction = mean((0..n - 1).map(|k| f64::from(u8::from(still(k)))));

    TrackFeatures {
        poses: n,
        path_length,
        latency,
        success: reached.is_some(),
        start_distance: dist(start, goal),
        mean_dist_platform: mean(q.iter().map(|&p| dist(p, goal))),
        mean_dist_center: mean(q.iter().map(|&p| dist(p, [0.0, 0.0]))),
        mean_dist_centroid: mean(q.iter().map(|&p| dist(p, centroid))),
        max_excursion: q.iter().map(|&p| dist(p, start)).fold(0.0, f64::max),
        wall_fraction: fraction(&|p| dist(p, [0.0, 0.0]) > WALL_ZONE),
        annulus_fraction: fraction(&|p| (dist(p, [0.0, 0.0]) - goal_radius).abs() <= annulus),
        corridor_fraction: corridor_fraction(&q, goal, rho),
        initial_heading_error: initial_heading_error(&q, goal, rho),
        mean_heading_error,
        path_efficiency,
        approach_efficiency,
        coverage: coverage(&q),
        spread_area: spread_area(&q, centroid),
        angular_sweep: angular_sweep(&q),
        heading_turns,
        turn_density,
        stationary_fraction,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_pool() -> Pool {
        Pool::new([0.0, 0.0], 1.0, [0.5, 0.0], 0.07).unwrap()
    }

    #[test]
    fn coverage_of_the_whole_pool_is_one_and_of_a_point_is_one_cell() {
        let mut sweep = Vec::new();
        let mut y = -1.0;
        while y <= 1.0 {
            sweep.push([-1.0, y]);
            sweep.push([1.0, y]);
            y += 0.05;
        }
        assert_eq!(coverage(&sweep), 1.0);
        let point = coverage(&[[0.01, 0.01], [0.01, 0.01]]);
        assert!((point - 1.0 / 80.0).abs() < 1e-12, "{point}");
    }

    #[test]
    fn spread_of_a_uniform_disc_is_the_pool() {
        let mut points = Vec::new();
        for i in 0..200 {
            for j in 0..200 {
                let p = [
                    -1.0 + (i as f64 + 0.5) / 100.0,
                    -1.0 + (j as f64 + 0.5) / 100.0,
                ];
                if p[0].hypot(p[1]) < 1.0 {
                    points.push(p);
                }
            }
        }
        let c = [
            mean(points.iter().map(|p| p[0])),
            mean(points.iter().map(|p| p[1])),
        ];
        assert!((spread_area(&points, c) - 1.0).abs() < 1e-3);
    }

    #[test]
    fn thinning_ignores_stationary_steps_and_jitter_but_counts_loops() {
        let q = [[0.0, 0.0], [0.0, 0.0], [0.1, 0.0], [0.1, 0.001], [0.1, 0.1]];
        let m = moves(&q);
        assert_eq!(m.len(), 2);
        assert_eq!(m[0], ([0.0, 0.0], 0.0));
        assert!((m[1].1 - PI / 2.0).abs() < 1e-12);
        assert!((length(&q, 0, 4) - 0.2).abs() < 1e-12);
        // A straight line sampled every 0.001 with ±0.003 zig-zag: thinning recovers its length.
        let zigzag: Vec<[f64; 2]> = (0..=1000)
            .map(|k| {
                [
                    -0.5 + 0.001 * k as f64,
                    if k % 2 == 0 { 0.003 } else { -0.003 },
                ]
            })
            .collect();
        assert!((length(&zigzag, 0, 1000) - 1.0).abs() < 0.03);
        // Two loops of a circle of radius 0.2 around (−0.3, 0.3): two heading turns, 1/(2π·0.2) per R.
        let circle: Vec<[f64; 2]> = (0..=200)
            .map(|k| {
                let a = k as f64 / 100.0 * TAU;
                [-0.3 + 0.2 * a.cos(), 0.3 + 0.2 * a.sin()]
            })
            .collect();
        let f = features(&unit_pool(), &circle, None);
        // Moves are taken every third sample here, so the first and last half-move are not seen.
        assert!((f.heading_turns - 2.0).abs() < 0.06, "{}", f.heading_turns);
        assert!(
            (f.turn_density - 1.0 / (TAU * 0.2)).abs() < 0.02,
            "{}",
            f.turn_density
        );
        assert!(f.angular_sweep < 0.01);
    }

    #[test]
    fn a_straight_swim_is_efficient_and_on_course() {
        let track: Vec<[f64; 2]> = (0..=40)
            .map(|k| [-0.9 + 1.4 * k as f64 / 40.0, 0.0])
            .collect();
        let f = features(&unit_pool(), &track, None);
        assert!(f.success);
        // The first pose on the platform is 0.035 past its edge: 1.33 straight over 1.365 swum.
        assert!((f.path_efficiency - 1.33 / 1.365).abs() < 1e-9, "{f:?}");
        assert_eq!(f.corridor_fraction, 1.0);
        assert!(f.initial_heading_error < 1e-9);
        assert!(f.mean_heading_error < 1e-9);
    }
}
