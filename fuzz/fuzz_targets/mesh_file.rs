#![no_main]
//! See `punos::robustness::mesh_file` for what must hold.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| punos::robustness::mesh_file(data));
