//! Measurements printed by `punos bench`: accuracy against cost of every quality knob,
//! what each effect costs, phase precision, the hot-reload latency, loading a large mesh file, and the viewport's preview scale.

pub mod accuracy;
pub mod effects;
mod goals;
pub mod mesh;
pub mod phase;
pub mod plot;
pub mod preview;
pub mod reload;
pub mod scenes;
