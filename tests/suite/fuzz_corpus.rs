//! The kept fuzz corpus (`fuzz/corpus/TARGET/`, seeds plus what `cargo xtask fuzz` found)
//! replayed through the same checks as the fuzz targets, on the stable toolchain.

use punos::robustness;
use std::path::Path;

fn replay(target: &str, check: impl Fn(&[u8])) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fuzz/corpus")
        .join(target);
    let mut count = 0;
    for entry in std::fs::read_dir(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
        let path = entry.unwrap().path();
        let data = std::fs::read(&path).unwrap();
        let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| check(&data)));
        assert!(outcome.is_ok(), "{target}: {} fails", path.display());
        count += 1;
    }
    assert!(count >= 3, "{target}: only {count} corpus files");
}

#[test]
fn preset_toml() {
    replay("preset_toml", robustness::preset_toml);
}

#[test]
fn png_metadata() {
    replay("png_metadata", robustness::png_metadata);
}

#[test]
fn shader_source() {
    replay("shader_source", robustness::shader_source);
    robustness::shader_source(punos::DEFAULT_SHADER.as_bytes());
}

#[test]
fn annotations() {
    replay("annotations", robustness::annotations);
}

#[test]
fn probe_csv() {
    replay("probe_csv", robustness::probe_csv);
}

#[test]
fn server_request() {
    let server = robustness::ServerHarness::start();
    replay("server_request", |data| server.request(data));
}

#[test]
fn mesh_file() {
    replay("mesh_file", robustness::mesh_file);
}
