//! What must hold for any outside input, whatever its bytes: every parser either returns a
//! value that passed the same checks as the UI's, or an error; none panics. The fuzz targets
//! (`fuzz/`) call these on libFuzzer's inputs, and `tests/suite/fuzz_corpus.rs` replays the kept
//! corpus through them in `cargo test`. And the numerical hard cases: scenes on which the
//! shader must stay finite and in range (`tests/suite/numerics.rs`, `punos check`).

use crate::gpu::{RenderError, Renderer};
use crate::mesh::MeshKind;
use crate::scene::{OrbitCamera, Scene};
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

/// A dropped or opened mesh file (read as glTF binary, glTF JSON or OBJ by its first bytes):
/// refused, or a mesh the renderer can draw: every value finite, every index in range,
/// unit normals and tangents, a positive metric.
pub fn mesh_file(data: &[u8]) {
    let name = if data.starts_with(b"glTF") {
        "fuzz.glb"
    } else if data.first() == Some(&b'{') {
        "fuzz.gltf"
    } else {
        "fuzz.obj"
    };
    let Ok(loaded) = crate::mesh::load::load_bytes(name, data, &|uri| Err(format!("{uri}: none")))
    else {
        return;
    };
    let mesh = loaded.mesh(None);
    assert!(!mesh.indices.is_empty() && mesh.indices.len() % 3 == 0);
    assert!(mesh
        .indices
        .iter()
        .all(|&i| (i as usize) < mesh.vertices.len()));
    for v in &mesh.vertices {
        let unit = |a: &[f32]| (a.iter().map(|x| x * x).sum::<f32>().sqrt() - 1.0).abs() < 1e-3;
        assert!(
            v.position.iter().chain(&v.pattern).all(|x| x.is_finite()),
            "{v:?}"
        );
        assert!(v.metric.iter().all(|m| m.is_finite() && *m > 0.0), "{v:?}");
        assert!(unit(&v.normal) && unit(&v.tangent[..3]), "{v:?}");
    }
}

/// Errors point inside the file they name (line 1..=lines + 1, column >= 1): `source` for
/// its own name, else the library module.
fn assert_located(name: &str, source: &str, errors: &[shader::Diagnostic]) {
    assert!(!errors.is_empty(), "a refused shader says why");
    for e in errors {
        let text = if e.file == name {
            source
        } else {
            shader::compose::LIBRARY
                .iter()
                .find(|(file, _)| *file == e.file)
                .unwrap_or_else(|| panic!("an error in `{}`, no file of the program", e.file))
                .1
        };
        let lines = text.lines().count() as u32 + 1;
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
        Err(errors) => assert_located("fuzz.wgsl", source, &errors),
    }
}

/// Any text as the annotation of a parameter and of an effect in the shipped shader.
pub fn annotations(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let line = text.replace(['\n', '\r'], " ");
    // The weave file with an effect of its own, as a user may add one.
    let effect = "// @effect label=\"Fuzz\" tangents";
    let base = format!(
        "{}\n{effect}\noverride fuzz_effect: bool = false;\n",
        crate::DEFAULT_SHADER
    );
    let param = "// @ui label=\"Weft roundness r\" range=0..100 default=1";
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
            library: Vec::new(),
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
        self.exchange(&request, Duration::from_millis(20));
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

// ----------------------------------------------------------------------------------------
// Numerical hard cases: the scenes on which the shader must stay finite and in range. The
// numerics tests and `punos check` draw the same grid.
// ----------------------------------------------------------------------------------------

/// One hard case: what it is, and the scene.
#[derive(Clone, Debug)]
pub struct HardCase {
    pub what: String,
    pub scene: Scene,
}

/// The options of a choice parameter or effect, in the shader's order; empty where the
/// shader has no such choice.
fn choice_options(layout: &ParamLayout, name: &str) -> Vec<String> {
    let field = layout
        .effect(name)
        .map(|e| &e.field)
        .or_else(|| layout.field(name));
    match field.map(|f| &f.kind) {
        Some(shader::ParamKind::Choice { options, .. }) => options.clone(),
        _ => Vec::new(),
    }
}

/// `base` with `values` set through the text parser (as on the command line); `None` where
/// the shader lacks one of them or refuses its value.
fn with_values(layout: &ParamLayout, base: &Scene, values: &[(&str, &str)]) -> Option<Scene> {
    let mut scene = base.clone();
    for (name, text) in values {
        scene.set_text(layout, name, text).ok()?;
    }
    Some(scene)
}

/// The three method axes (normal method, tangent frame, anti-aliasing), each option the
/// shader offers; an axis it lacks is left out.
fn method_axes(layout: &ParamLayout) -> [Vec<String>; 3] {
    let axis = |name| {
        let options = choice_options(layout, name);
        if options.is_empty() {
            vec![String::new()]
        } else {
            options
        }
    };
    [axis("normal_mode"), axis("frame_mode"), axis("aa_mode")]
}

/// `(name, option)` pairs for the method axes (supersampling at its cheapest grid),
/// skipping the axes and the grid the shader lacks.
fn method_values<'a>(
    layout: &ParamLayout,
    normal: &'a str,
    frame: &'a str,
    aa: &'a str,
) -> Vec<(&'a str, &'a str)> {
    [
        ("normal_mode", normal),
        ("frame_mode", frame),
        ("aa_mode", aa),
        ("ss_grid", "2x2"),
    ]
    .into_iter()
    .filter(|(name, v)| {
        !v.is_empty() && (layout.field(name).is_some() || layout.effect(name).is_some())
    })
    .collect()
}

/// Every normal method x tangent frame x anti-aliasing mode on every mesh.
pub fn method_grid(layout: &ParamLayout) -> Vec<HardCase> {
    let [normals, frames, aas] = method_axes(layout);
    let mut out = Vec::new();
    for mesh in MeshKind::ALL {
        for normal in &normals {
            for frame in &frames {
                for aa in &aas {
                    let values = method_values(layout, normal, frame, aa);
                    if let Some(scene) = with_values(layout, &Scene::new(mesh), &values) {
                        out.push(HardCase {
                            what: format!("{mesh:?} {normal} {frame} {aa}"),
                            scene,
                        });
                    }
                }
            }
        }
    }
    out
}

/// The ends of every documented range that changes the numbers, and combinations that make
/// the phase huge or the slopes steep, with each normal method on every mesh.
pub fn extreme_parameters(layout: &ParamLayout) -> Vec<HardCase> {
    let cases: &[&[(&str, &str)]] = &[
        &[("so", "0.001")],
        &[("so", "100000")],
        &[("so", "100000"), ("sa", "0.001"), ("se", "0.001")],
        &[("sa", "1000"), ("se", "1000")],
        &[("r", "0")],
        &[("r", "100")],
        &[("bump", "0")],
        &[("bump", "10"), ("so", "2000")],
        &[("fd_step", "0.000001")],
        &[("fd_step", "1")],
        &[("shininess", "512"), ("specular", "1")],
        &[("shininess", "1"), ("ambient", "1")],
        &[("offset_x", "100000"), ("offset_y", "-100000")],
        &[
            ("offset_x", "-100000"),
            ("so", "100000"),
            ("sa", "0.001"),
            ("phase_mode", "naive"),
        ],
    ];
    let [normals, _, aas] = method_axes(layout);
    let mut out = Vec::new();
    for (i, case) in cases.iter().enumerate() {
        for mesh in MeshKind::ALL {
            for (j, normal) in normals.iter().enumerate() {
                let mut values = case.to_vec();
                values.extend(method_values(layout, normal, "", &aas[(i + j) % aas.len()]));
                if let Some(scene) = with_values(layout, &Scene::new(mesh), &values) {
                    out.push(HardCase {
                        what: format!("{mesh:?} {values:?}"),
                        scene,
                    });
                }
            }
        }
    }
    out
}

/// Views where the geometry degenerates: the sphere's poles, the plane edge-on and from
/// below, the inside of the cylinder; each with every tangent frame and normal method.
pub fn degenerate_views(layout: &ParamLayout) -> Vec<HardCase> {
    let cam = |pitch: f32, distance: f32| OrbitCamera {
        pitch,
        distance,
        ..Default::default()
    };
    let views = [
        // Looking down on the sphere's poles, where the UV tangent pinches.
        (MeshKind::Sphere, cam(89.9, 2.5), "north pole"),
        (MeshKind::Sphere, cam(-89.9, 2.5), "south pole"),
        // The plane's normal is +y, the reference frame's vector: parallel, from above.
        (
            MeshKind::Plane,
            cam(89.9, 2.0),
            "normal parallel to the reference",
        ),
        // 89.9 degrees from the normal: thin triangles on screen, huge footprints.
        (MeshKind::Plane, cam(0.1, 2.0), "grazing 89.9 degrees"),
        (
            MeshKind::Plane,
            cam(-35.0, 3.0),
            "plane from below (back face)",
        ),
        // Inside the open cylinder: back faces everywhere; the seam is in view.
        (MeshKind::Cylinder, cam(10.0, 0.3), "inside the cylinder"),
        (
            MeshKind::Cylinder,
            cam(89.9, 3.0),
            "cylinder along its axis",
        ),
    ];
    let [normals, frames, aas] = method_axes(layout);
    let mut out = Vec::new();
    for (mesh, camera, what) in views {
        for frame in &frames {
            for (j, normal) in normals.iter().enumerate() {
                let values = method_values(layout, normal, frame, &aas[j % aas.len()]);
                let base = Scene {
                    camera,
                    ..Scene::new(mesh)
                };
                if let Some(scene) = with_values(layout, &base, &values) {
                    out.push(HardCase {
                        what: format!("{what} {frame} {normal}"),
                        scene,
                    });
                }
            }
        }
    }
    out
}

/// Every hard case: [`method_grid`], [`extreme_parameters`] and [`degenerate_views`].
pub fn hard_cases(layout: &ParamLayout) -> Vec<HardCase> {
    let mut out = method_grid(layout);
    out.extend(extreme_parameters(layout));
    out.extend(degenerate_views(layout));
    out
}

/// The size hard cases are drawn at: small, since they test values, not looks.
pub const HARD_CASE_SIZE: [u32; 2] = [40, 30];

/// Pixels of `scene` that the shader's `check` view flags (magenta: non-finite or out of
/// range) or that come back non-finite; `None` where the shader has no `check` view.
pub fn check_view_bad_pixels(
    renderer: &mut Renderer,
    layout: &ParamLayout,
    scene: &Scene,
) -> Result<Option<usize>, RenderError> {
    let mut check = scene.clone();
    if check.set_text(layout, "debug_view", "check").is_err() {
        return Ok(None);
    }
    let [w, h] = HARD_CASE_SIZE;
    let linear = renderer.render_linear(&check, w, h)?;
    Ok(Some(crate::measure::error::bad_pixels(&linear)))
}
