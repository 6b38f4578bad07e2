//! What loading a large mesh file costs, part by part, against the `gltf` crate reading the
//! same file's attributes (its parse and accessor reads, which any loader of glTF pays).
//! The window draws a large mesh as soon as it is loaded, with UV-gradient tangents, and runs
//! MikkTSpace beside it (its time printed apart). Each run is a fresh read of the file; the first run of each is cold (the first in the
//! process), the median over the runs is the figure.

use crate::gpu::Renderer;
use crate::measure::median;
use crate::mesh::load;
use crate::mesh::{sample, write, MeshKind, MeshSource};
use crate::scene::Scene;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

/// The basket at about a million triangles: 1024 columns, 280 rows (1,002,496 triangles).
pub const COLUMNS: u32 = 1024;
pub const ROWS: u32 = 280;

/// One run's figures, in milliseconds.
#[derive(Clone, Copy, Debug, Default)]
pub struct Run {
    pub baseline: f64,
    pub read: f64,
    pub parse: f64,
    pub check: f64,
    pub metric: f64,
    /// The UV-gradient tangents the mesh first draws with.
    pub gradients: f64,
    pub upload: f64,
    /// MikkTSpace's tangents, run after the mesh draws (on a thread of its own in the window).
    pub mikktspace: f64,
}

impl Run {
    pub fn punos(&self) -> f64 {
        self.read + self.parse + self.check + self.metric + self.gradients + self.upload
    }
}

/// One row of the report: a figure of a run.
type Figure = fn(&Run) -> f64;

pub struct Report {
    pub triangles: usize,
    pub file_bytes: usize,
    pub runs: Vec<Run>,
}

/// Writes the large basket into `dir` and returns its path.
pub fn write_large(dir: &Path) -> std::io::Result<PathBuf> {
    let path = dir.join(format!("basket-{COLUMNS}x{ROWS}.glb"));
    std::fs::write(&path, write::glb(&sample::basket(COLUMNS, ROWS)))?;
    Ok(path)
}

/// The `gltf` crate's own read of a file: parse, then every attribute and index of every
/// primitive into vectors.
fn gltf_read(path: &Path) -> usize {
    let bytes = std::fs::read(path).expect("the bench's file");
    let gltf = gltf::Gltf::from_slice(&bytes).expect("a valid glTF");
    let blob = gltf.blob.as_deref();
    let mut values = 0;
    for mesh in gltf.meshes() {
        for primitive in mesh.primitives() {
            let reader = primitive.reader(|_| blob);
            let positions: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
            let normals: Vec<[f32; 3]> = reader.read_normals().map_or(Vec::new(), |r| r.collect());
            let uvs: Vec<[f32; 2]> = reader
                .read_tex_coords(0)
                .map_or(Vec::new(), |r| r.into_f32().collect());
            let indices: Vec<u32> = reader.read_indices().unwrap().into_u32().collect();
            values += positions.len() + normals.len() + uvs.len() + indices.len();
        }
    }
    values
}

pub fn run(renderer: &mut Renderer, path: &Path, runs: usize) -> Result<Report, String> {
    let ms = |d: std::time::Duration| d.as_secs_f64() * 1e3;
    let mut out = Vec::new();
    let mut triangles = 0;
    for _ in 0..runs.max(1) {
        let started = Instant::now();
        std::hint::black_box(gltf_read(path));
        let baseline = ms(started.elapsed());

        let started = Instant::now();
        let bytes = std::fs::read(path).map_err(|e| e.to_string())?;
        let read = ms(started.elapsed());
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let mesh = load::load_bytes_with(
            &name,
            &bytes,
            &|uri| Err(uri.to_string()),
            load::Tangents::Deferred,
        )
        .map_err(|e| e.to_string())?;
        triangles = mesh.triangle_count();
        let t = mesh.timing;
        let mut scene = Scene::new(MeshKind::Plane);
        scene.mesh = MeshSource::File(path.to_path_buf());
        scene.mesh_hash = Some(mesh.hash.clone());
        let started = Instant::now();
        renderer.add_mesh(Arc::new(mesh));
        renderer.upload_mesh(&scene).map_err(|e| e.to_string())?;
        let upload = ms(started.elapsed());
        // What the window then runs beside the drawing mesh.
        let mesh = Arc::try_unwrap(renderer.forget_meshes().pop().expect("added above"))
            .map_err(|_| "the mesh is still shared".to_string())?;
        let final_tangents = mesh.with_mikktspace().expect("deferred above");
        out.push(Run {
            baseline,
            read,
            parse: ms(t.parse),
            check: ms(t.check),
            metric: ms(t.metric),
            gradients: ms(t.tangents),
            upload,
            mikktspace: ms(final_tangents.timing.tangents),
        });
    }
    Ok(Report {
        triangles,
        file_bytes: std::fs::metadata(path).map_or(0, |m| m.len() as usize),
        runs: out,
    })
}

impl Report {
    pub fn print(&self, adapter: &str) {
        println!("adapter: {adapter}");
        println!(
            "mesh: {} triangles, {:.1} MB glTF binary; {} runs, the first cold",
            self.triangles,
            self.file_bytes as f64 / 1e6,
            self.runs.len()
        );
        let column = |f: Figure| -> (f64, f64) {
            let v: Vec<f64> = self.runs.iter().map(f).collect();
            (v[0], median(&v))
        };
        println!("{:<44} {:>10} {:>10}", "part", "cold ms", "median ms");
        let rows: [(&str, Figure); 11] = [
            ("gltf crate: parse and read every attribute", |r| r.baseline),
            ("punos: read the file", |r| r.read),
            ("punos: parse and read attributes, hash", |r| r.parse),
            ("punos: check values, normals", |r| r.check),
            ("punos: metric from UV Jacobians", |r| r.metric),
            ("punos: UV-gradient tangents", |r| r.gradients),
            ("punos: upload to the GPU", |r| r.upload),
            ("punos: whole load, to drawing", Run::punos),
            ("punos / gltf crate", |r| r.punos() / r.baseline),
            ("then MikkTSpace, beside the drawing mesh", |r| r.mikktspace),
            ("(MikkTSpace / gltf crate)", |r| r.mikktspace / r.baseline),
        ];
        for (name, f) in rows {
            let (cold, med) = column(f);
            println!("{name:<44} {cold:>10.1} {med:>10.1}");
        }
    }
}
