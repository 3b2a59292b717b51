//! The report's figures, each a [`Figure`](super::figure::Figure) in its own module. Adding one: a
//! module here and a line in [`FIGURES`] (the page shows them in this order).

pub mod arena;
pub mod aux_losses;
pub mod biology;
pub mod fwqp;
pub mod gradients;
pub mod learning;
pub mod performance;
pub mod representation;
pub mod strategy;

use super::figure::Figure;

/// Every figure the report draws, in page order.
pub const FIGURES: &[&Figure] = &[
    &arena::FIG01,
    &arena::FIG02,
    &strategy::FIG03,
    &learning::FIG04,
    &strategy::FIG05,
    &aux_losses::FIG07,
    &performance::FIG08,
    &gradients::FIG11,
    &gradients::FIG12,
    &representation::FIG13,
    &representation::FIG14,
    &fwqp::FIG15,
    &biology::FIG16,
];
