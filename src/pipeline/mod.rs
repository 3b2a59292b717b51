//! The pipeline engine: YAML pipeline files ([`spec`], over the position-keeping [`crate::yaml`] tree),
//! content keys ([`key`]), the hash-verified store ([`store`]), plans ([`plan`]) and the local
//! executor ([`exec`]). See docs/pipeline.md.

pub mod calibrate;
pub mod estimate;
pub mod exec;
pub mod key;
pub mod lock;
pub mod plan;
pub mod resources;
pub mod slurm;
pub mod spec;
pub mod stage;
pub mod store;

pub use spec::{load_file, Override, Pipeline, SpecError};
