#![no_main]
//! See `punos::robustness::probe_csv` for what must hold.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| punos::robustness::probe_csv(data));
