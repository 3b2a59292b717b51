//! What the compare-to-biology kind writes (§J): the agents' strategy fractions beside the
//! animals' (the biology figure reads them).

use super::kind;

crate::table_schema! {
    /// Per source, species and phase: the fraction of spatial strategy use.
    pub struct Fractions = "fractions" in kind::COMPARE_TO_BIOLOGY {
        source: String,
        species: String,
        /// early or late.
        phase: String,
        /// The agents' checkpoint (none for animals).
        env_steps: Option<i64>,
        spatial_fraction: f64,
        /// Episodes or animals behind the fraction, where known.
        n: Option<i64>,
        /// How the fraction was obtained.
        how: String,
    }
}

crate::table_schema! {
    /// Per source, species and phase: the share of each strategy, and whether it counts as spatial.
    pub struct Strategies = "strategies" in kind::COMPARE_TO_BIOLOGY {
        source: String,
        species: String,
        phase: String,
        strategy: String,
        fraction: f64,
        /// spatial or non_spatial.
        spatial: String,
    }
}
