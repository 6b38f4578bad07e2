#![no_main]
//! See `punos::robustness::png_metadata` for what must hold.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| punos::robustness::png_metadata(data));
