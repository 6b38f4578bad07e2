//! Benchmarks: accuracy against cost of every quality knob, and phase precision.

pub mod accuracy;
pub mod phase;
pub mod plot;
