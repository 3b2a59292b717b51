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
pub const FIGURES: &[&dyn Figure] = &[
    &arena::Fig01,
    &arena::Fig02,
    &strategy::Fig03,
    &learning::Fig04,
    &strategy::Fig05,
    &aux_losses::Fig07,
    &performance::Fig08,
    &gradients::Fig11,
    &gradients::Fig12,
    &representation::Fig13,
    &representation::Fig14,
    &fwqp::Fig15,
    &biology::Fig16,
];
