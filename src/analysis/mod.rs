//! Pure analysis functions over tables' values (no I/O): learning-curve smoothing so far; behaviour
//! classification, gradient cosines and representation scores follow in their own modules.

pub mod curves;
