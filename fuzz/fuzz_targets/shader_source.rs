#![no_main]
//! See `punos::robustness::shader_source` for what must hold.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| punos::robustness::shader_source(data));
