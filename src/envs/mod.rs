//! The environments the agent meets: the maze ([`crate::maze`]) with the supervised targets of
//! its auxiliary tasks ([`crate::aux_tasks`]), which the maze itself knows nothing of.
//!
//! - [`batched`]: N environments with auto-reset writing observations, rewards and aux targets into
//!   contiguous buffers;
//! - [`replay`]: conformance replay of the reference env's traces (observations, rewards, poses and
//!   its 13 aux targets).

pub mod batched;
pub mod replay;

pub use batched::{BatchedEnv, FinishedEpisode};
