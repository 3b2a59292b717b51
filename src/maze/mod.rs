//! The 2D Morris Water Maze of the study, as the paper's experiments ran it (REFERENCE_SPEC §A).
//!
//! - [`geometry`]: constants and the segment intersection shared by vision and movement;
//! - [`arena`]: the seven variants, wall colours, poster and the segments they place;
//! - [`env`]: one environment — starts, the step function, rays, rewards;
//! - [`starts`]: the fixed start sets of Appendix B;
//! - [`rng`]: NumPy-compatible MT19937 and a fast generator.

pub mod arena;
pub mod env;
pub mod geometry;
pub mod rng;
pub mod starts;

pub use arena::{Arena, Colour, Layout, Obstacle, Side, Variant, WallColours};
pub use env::{Action, EnvConfig, FixedStart, MazeEnv, RewardShaping, StartRule, StepOutcome};
pub use geometry::{Pose, Revision};
