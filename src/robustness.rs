//! What must hold for any outside input, whatever its bytes: every parser either returns a
//! value that passed the same checks as the UI's, or an error; none panics. The fuzz targets
//! (`fuzz/`) call these on libFuzzer's inputs, and `tests/fuzz_corpus.rs` replays the kept
//! corpus through them in `cargo test`.

use crate::scene_file;
use crate::shader::{self, CompiledShader, ParamLayout};
use std::io::{Read, Write};
use std::sync::OnceLock;
use std::time::Duration;

/// The shipped shader, compiled once.
pub fn shipped() -> &'static CompiledShader {
    static SHADER: OnceLock<CompiledShader> = OnceLock::new();
    SHADER.get_or_init(|| {
        shader::compile("weave.wgsl", crate::DEFAULT_SHADER).expect("the shipped shader compiles")
    })
}

/// Every value the uniform buffer gets for a scene is a finite f32 or an integer.
fn assert_finite_uniforms(layout: &ParamLayout, scene: &crate::scene::Scene) {
    let bytes = layout.encode(&scene.params);
    for field in &layout.fields {
        if let shader::ParamKind::Float { .. } | shader::ParamKind::Color { .. } = field.kind {
            let at = field.offset as usize;
            let v = f32::from_le_bytes(bytes[at..at + 4].try_into().expect("4 bytes"));
            assert!(v.is_finite(), "{} encoded as {v}", field.name);
        }
    }
}

/// A preset file: refused, or a scene that passes `Scene::check` and survives a round trip.
pub fn preset_toml(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let layout = &shipped().layout;
    if let Ok(scene) = scene_file::from_toml(text, layout) {
        scene
            .check(layout)
            .expect("a read preset passes the checks");
        assert_finite_uniforms(layout, &scene);
        let again = scene_file::from_toml(&scene_file::to_toml(&scene), layout)
            .expect("a preset punos wrote reads back");
        assert_eq!(layout.encode(&again.params), layout.encode(&scene.params));
    }
}

/// A dropped or `--from` PNG: refused, or a scene that passes the checks.
pub fn png_metadata(data: &[u8]) {
    let layout = &shipped().layout;
    if let Ok(meta) = scene_file::scene_from_png(data, layout) {
        meta.scene
            .check(layout)
            .expect("a read scene passes the checks");
        assert_finite_uniforms(layout, &meta.scene);
    }
}

/// Errors point inside the text they are about (line 1..=lines + 1, column >= 1).
fn assert_located(source: &str, errors: &[shader::Diagnostic]) {
    assert!(!errors.is_empty(), "a refused shader says why");
    let lines = source.lines().count() as u32 + 1;
    for e in errors {
        assert!(
            e.line >= 1 && e.line <= lines && e.column >= 1,
            "{}:{} outside the file ({lines} lines): {}",
            e.line,
            e.column,
            e.message
        );
    }
}

/// Any shader text: compiled with its layout, or refused with located errors.
pub fn shader_source(data: &[u8]) {
    let Ok(source) = std::str::from_utf8(data) else {
        return;
    };
    match shader::compile("fuzz.wgsl", source) {
        Ok(compiled) => {
            let layout = &compiled.layout;
            let defaults = crate::scene::Scene {
                params: layout.defaults(),
                ..Default::default()
            };
            assert_finite_uniforms(layout, &defaults);
            let _ = layout.constants(&defaults.effects);
        }
        Err(errors) => assert_located(source, &errors),
    }
}

/// Any text as the annotation of a parameter and of an effect in the shipped shader.
pub fn annotations(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let line = text.replace(['\n', '\r'], " ");
    let base = crate::DEFAULT_SHADER;
    let param = "// @ui label=\"Bump strength\" range=0..10 default=1 effect=bump_mapping";
    let effect = "// @effect label=\"Bump mapping\" tangents";
    for (old, new) in [
        (param, format!("// @ui {line}")),
        (effect, format!("// @effect {line}")),
    ] {
        assert!(base.contains(old), "the shipped shader still has `{old}`");
        shader_source(base.replacen(old, &new, 1).as_bytes());
    }
}

/// A probe CSV: refused with the line, or finite points (read at the default scale,
/// s_o = 40: 6.4 cycles per unit).
pub fn probe_csv(data: &[u8]) {
    let k = crate::weave::cycles_per_unit(40.0);
    match crate::points::read_points(data, "fuzz.csv", [k, k]) {
        Ok(points) => assert!(points.iter().flatten().all(|v| v.is_finite())),
        Err(e) => assert!(e.line >= 1, "{e}"),
    }
}

/// A `punos serve` on a scratch folder, for raw requests.
pub struct ServerHarness {
    server: crate::serve::Server,
    dir: std::path::PathBuf,
    shader: std::path::PathBuf,
    original: Vec<u8>,
}

/// Stands for `127.0.0.1:PORT` in a fuzzed request, so inputs can pass the Host check.
pub const HOST_TOKEN: &str = "HOSTPORT";

impl ServerHarness {
    pub fn start() -> ServerHarness {
        let dir = std::env::temp_dir().join(format!("punos-fuzz-server-{}", std::process::id()));
        let bundle = dir.join("bundle");
        std::fs::create_dir_all(&bundle).expect("scratch folder");
        std::fs::write(bundle.join("index.html"), "<!doctype html>punos").expect("page");
        let shader = dir.join("weave.wgsl");
        std::fs::write(&shader, crate::DEFAULT_SHADER).expect("shader");
        let server = crate::serve::Server::start(crate::serve::Config {
            bundle,
            shader: shader.clone(),
            port: 0,
        })
        .expect("the server starts");
        ServerHarness {
            server,
            dir,
            shader,
            original: crate::DEFAULT_SHADER.as_bytes().to_vec(),
        }
    }

    /// Writes `request` and reads until the server closes or `wait` passes without an
    /// answer (a partial request leaves it waiting for the rest). The write side stays open:
    /// hyper takes a half-closed connection for a client that left.
    fn exchange(&self, request: &[u8], wait: Duration) -> Vec<u8> {
        let mut stream =
            std::net::TcpStream::connect(self.server.addr()).expect("the server accepts");
        stream.set_read_timeout(Some(wait)).expect("timeout");
        // The server may answer and close before reading everything: write errors are fine.
        let _ = stream.write_all(request);
        let mut answer = Vec::new();
        let _ = stream.read_to_end(&mut answer);
        answer
    }

    /// Sends raw bytes as a request. Afterwards the server still answers, the shader is
    /// unchanged (no fuzzed request knows its ETag) and nothing new appeared on disk.
    pub fn request(&self, data: &[u8]) {
        let host = self.server.addr().to_string();
        let request = replace_bytes(data, HOST_TOKEN.as_bytes(), host.as_bytes());
        self.exchange(&request, Duration::from_millis(200));
        let health = format!("GET /shader HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n");
        let answer = self.exchange(health.as_bytes(), Duration::from_secs(5));
        assert!(
            answer.starts_with(b"HTTP/1.1 200"),
            "the server stopped answering: {:?}",
            String::from_utf8_lossy(&answer[..answer.len().min(200)])
        );
        assert_eq!(
            std::fs::read(&self.shader).expect("the shader is still there"),
            self.original
        );
        let mut names: Vec<_> = std::fs::read_dir(&self.dir)
            .expect("scratch folder")
            .map(|e| e.expect("entry").file_name())
            .collect();
        names.sort();
        assert_eq!(names, ["bundle", "weave.wgsl"], "files appeared");
    }
}

impl Drop for ServerHarness {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

fn replace_bytes(data: &[u8], from: &[u8], to: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(data.len());
    let mut i = 0;
    while i < data.len() {
        if data[i..].starts_with(from) {
            out.extend_from_slice(to);
            i += from.len();
        } else {
            out.push(data[i]);
            i += 1;
        }
    }
    out
}
