//! mwm-pipe: a declarative, cached reproduction of the Morris Water Maze auxiliary-task study
//! (Liu & Borisyuk). The library does all the work; the `mwm-pipe` binary is a thin CLI over it.

pub mod agent;
pub mod analysis;
pub mod aux_tasks;
pub mod bench;
pub mod envs;
pub mod fonts;
pub mod fsutil;
pub mod interrupt;
pub mod machine;
pub mod maze;
pub mod memory;
pub mod params;
pub mod pipeline;
pub mod progress;
pub mod readers;
pub mod report;
pub mod schemas;
pub mod snapshot;
pub mod stages;
pub mod table;
pub mod tensorboard;
pub mod yaml;
