//! The integration tests as one binary, so the GPU stack (wgpu, naga, egui) is linked once:
//! each module is one area. `cargo test --test suite NAME` runs the tests whose path holds
//! NAME (`cargo test --test suite golden`).

// Each area uses its own part of the shared set-up.
#[allow(dead_code)]
mod common;

mod accuracy;
mod app;
mod bake;
mod cli;
mod draws;
mod edits;
mod effects;
mod file_faults;
mod filter;
mod fuzz_corpus;
mod golden;
mod gpu_faults;
mod layers;
mod mesh_files;
mod mutations;
mod normal_reference;
mod numerics;
mod probe;
mod serve;
mod validate;
mod window;
