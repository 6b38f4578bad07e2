#![no_main]
//! See `punos::robustness::preset_toml` for what must hold.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| punos::robustness::preset_toml(data));
