//! The 2D Morris Water Maze of the study, as the paper's experiments ran it (REFERENCE_SPEC §A).
//!
//! - [`geometry`]: constants and the segment intersection shared by vision and movement;
//! - [`arena`]: the seven variants, wall colours, poster and the segments they place;
//! - [`env`]: one environment — starts, the step function, rays, rewards;
//! - [`batched`]: N environments with auto-reset writing into contiguous buffers;
//! - [`starts`]: the fixed start sets of Appendix B;
//! - [`replay`]: conformance replay of reference traces;
//! - [`rng`]: NumPy-compatible MT19937 and a fast generator.

pub mod arena;
pub mod batched;
pub mod env;
pub mod geometry;
pub mod replay;
pub mod rng;
pub mod starts;

pub use arena::{Arena, Colour, Layout, Obstacle, Side, Variant, WallColours};
pub use batched::{BatchedEnv, FinishedEpisode};
pub use env::{Action, EnvConfig, FixedStart, MazeEnv, RewardShaping, StartRule, StepOutcome};
pub use geometry::{Pose, Revision};
