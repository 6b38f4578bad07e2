//! Measurements printed by `punos bench`: accuracy against cost of every quality knob,
//! what each effect costs, phase precision, and the hot-reload latency.

pub mod accuracy;
pub mod effects;
pub mod phase;
pub mod plot;
pub mod reload;
