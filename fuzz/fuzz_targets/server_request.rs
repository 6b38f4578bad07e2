#![no_main]
//! Raw bytes as an HTTP request to a running `punos serve` (`HOSTPORT` stands for its
//! address); see `punos::robustness::ServerHarness::request` for what must hold.
use libfuzzer_sys::fuzz_target;
use punos::robustness::ServerHarness;
use std::sync::OnceLock;

static SERVER: OnceLock<ServerHarness> = OnceLock::new();

fuzz_target!(|data: &[u8]| SERVER.get_or_init(ServerHarness::start).request(data));
