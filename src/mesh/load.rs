//! A user's mesh: glTF 2.0 (`.gltf`, `.glb`) or Wavefront OBJ, read with the `gltf` and
//! `tobj` crates into the vertices the renderer draws.
//!
//! The mesh's first UV set is its pattern coordinates, with v pointing up (glTF's v, which
//! points down its textures, is negated; OBJ's already points up). Tangents come from the
//! file where it has them, else from MikkTSpace (`bevy_mikktspace`, byte for byte the
//! reference implementation Blender, Unity and Unreal bake normal maps with). The metric
//! comes from each triangle's UV Jacobian, averaged per vertex: vertices split at a UV seam
//! are separate vertices, so a seam never averages the two sides.
//!
//! Everything a file gets wrong is refused with a message that names the file and the
//! place (accessor, vertex, triangle), or repaired with a note ([`LoadedMesh::notes`]).

mod frame;
mod gltf_file;

use super::{Mesh, Vertex};
use frame::{frame_tangent, mikktspace_tangents, smooth_normals};
use glam::{Vec2, Vec3};
use sha2::{Digest, Sha256};
use std::fmt;
use web_time::{Duration, Instant};

/// The most triangles punos draws from a file: 4,194,304 (about 200 MiB of vertex data once
/// unwelded at UV seams, within every adapter's buffer limit).
pub const MAX_TRIANGLES: usize = 1 << 22;

/// The largest mesh file read (1 GiB).
pub const MAX_FILE_BYTES: u64 = 1 << 30;

/// Why a mesh file was refused: the file and what is wrong, where.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MeshError {
    pub file: String,
    pub message: String,
}

impl fmt::Display for MeshError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.file, self.message)
    }
}

impl std::error::Error for MeshError {}

/// Where the tangents of a loaded mesh come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TangentSource {
    File,
    MikkTSpace,
    /// Each vertex's area-weighted dP/du, until MikkTSpace replaces them
    /// ([`Tangents::Deferred`]): the same frame on a smooth UV layout, at a fraction of the
    /// time.
    UvGradients,
}

impl TangentSource {
    pub fn describe(self) -> &'static str {
        match self {
            TangentSource::File => "the file",
            TangentSource::MikkTSpace => "MikkTSpace",
            TangentSource::UvGradients => "UV gradients until MikkTSpace is done",
        }
    }
}

/// When MikkTSpace runs, where the file has no tangents.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tangents {
    /// During the load.
    Now,
    /// Later, by [`LoadedMesh::with_mikktspace`] (the window draws a large mesh at once and
    /// swaps the tangents in when they are done).
    Deferred,
}

/// Above this many triangles the window defers MikkTSpace (about 0.3 s of it here).
pub const DEFER_MIKKTSPACE_ABOVE: usize = 100_000;

/// Where a load's time went (the bench prints it).
#[derive(Clone, Copy, Debug, Default)]
pub struct LoadTiming {
    /// Parsing the file and reading its attributes (and external buffers).
    pub parse: Duration,
    /// Checking every value, and normals where the file has none.
    pub check: Duration,
    /// The metric from the UV Jacobians.
    pub metric: Duration,
    /// MikkTSpace (zero where the file has tangents).
    pub tangents: Duration,
}

/// A mesh read from a file, with its pattern coordinates in UV units (see [`LoadedMesh::mesh`]
/// for the scale).
#[derive(Clone, Debug)]
pub struct LoadedMesh {
    /// The file name it was read from (no folder).
    pub name: String,
    /// SHA-256 of the file's bytes and of every external buffer it reads, in hex.
    pub hash: String,
    /// Pattern = UV (v up), metric = surface length per UV unit.
    vertices: Vec<Vertex>,
    indices: Vec<u32>,
    /// Pattern units per UV unit that keep the weave at the size it has on the built-in
    /// meshes: sqrt(surface area / UV area), so one pattern unit is one world unit on average.
    pub uv_unit: f32,
    /// The centre and radius of the bounding box's sphere (the camera frames it).
    pub centre: Vec3,
    pub radius: f32,
    pub tangents: TangentSource,
    /// What was repaired, in words (empty: the file was used as it is).
    pub notes: Vec<String>,
    pub timing: LoadTiming,
}

impl LoadedMesh {
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }

    pub fn vertex_count(&self) -> usize {
        self.vertices.len()
    }

    /// The mesh as drawn, with `uv_size` pattern units per UV unit (None: [`Self::uv_unit`]).
    /// A user's mesh is open: its UV seams are where the artist cut it, so nothing is snapped.
    pub fn mesh(&self, uv_size: Option<f32>) -> Mesh {
        let s = uv_size.unwrap_or(self.uv_unit);
        Mesh {
            vertices: self
                .vertices
                .iter()
                .map(|v| Vertex {
                    pattern: [v.pattern[0] * s, v.pattern[1] * s],
                    metric: [v.metric[0] / s, v.metric[1] / s],
                    ..*v
                })
                .collect(),
            indices: self.indices.clone(),
            wrap: [None, None],
        }
    }

    /// The mesh with MikkTSpace tangents in place of [`TangentSource::UvGradients`] (None:
    /// it has its final tangents already).
    pub fn with_mikktspace(&self) -> Option<LoadedMesh> {
        if self.tangents != TangentSource::UvGradients {
            return None;
        }
        let started = Instant::now();
        let positions: Vec<Vec3> = self
            .vertices
            .iter()
            .map(|v| Vec3::from_array(v.position))
            .collect();
        let normals: Vec<Vec3> = self
            .vertices
            .iter()
            .map(|v| Vec3::from_array(v.normal))
            .collect();
        let uvs: Vec<Vec2> = self
            .vertices
            .iter()
            .map(|v| Vec2::from_array(v.pattern))
            .collect();
        let triangles = triangles_of(&self.indices);
        let tangents = mikktspace_tangents(&positions, &normals, &uvs, &triangles);
        let mut out = self.clone();
        for (v, t) in out.vertices.iter_mut().zip(&tangents) {
            v.tangent = frame_tangent(Vec3::from_array(v.normal), *t);
        }
        out.tangents = TangentSource::MikkTSpace;
        out.timing.tangents = started.elapsed();
        Some(out)
    }

    /// The vertices and triangles in UV units (for references that cast rays at them).
    pub fn triangles(&self) -> (&[Vertex], &[u32]) {
        (&self.vertices, &self.indices)
    }
}

const NOT_A_MESH: &str = "not a mesh punos reads: expected a .gltf, .glb or .obj file";

/// The extensions of the mesh files punos reads.
pub const EXTENSIONS: [&str; 3] = ["gltf", "glb", "obj"];

/// Whether a file name has one of [`EXTENSIONS`] (in any case).
pub fn is_mesh_name(name: &str) -> bool {
    std::path::Path::new(name)
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()))
}

/// Reads a mesh file; a `.gltf`'s external buffers are read relative to it.
#[cfg(not(target_arch = "wasm32"))]
pub fn load_file(path: &std::path::Path) -> Result<LoadedMesh, MeshError> {
    load_file_with(path, Tangents::Now)
}

/// [`load_file`], with MikkTSpace run now or deferred.
#[cfg(not(target_arch = "wasm32"))]
pub fn load_file_with(path: &std::path::Path, tangents: Tangents) -> Result<LoadedMesh, MeshError> {
    let name = path.file_name().map_or_else(
        || path.display().to_string(),
        |n| n.to_string_lossy().into(),
    );
    let fail = |message: String| MeshError {
        file: path.display().to_string(),
        message,
    };
    if !is_mesh_name(&name) {
        return Err(fail(NOT_A_MESH.into()));
    }
    let len = std::fs::metadata(path)
        .map_err(|e| fail(format!("cannot read it: {e}")))?
        .len();
    if len > MAX_FILE_BYTES {
        return Err(fail(format!(
            "{len} bytes, more than the {MAX_FILE_BYTES} punos reads"
        )));
    }
    let bytes = std::fs::read(path).map_err(|e| fail(format!("cannot read it: {e}")))?;
    let base = path.parent().map(|p| p.to_path_buf()).unwrap_or_default();
    let external = |uri: &str| {
        let file = base.join(uri);
        std::fs::read(&file).map_err(|e| format!("{}: {e}", file.display()))
    };
    load_bytes_with(&name, &bytes, &external, tangents).map_err(|e| MeshError {
        file: path.display().to_string(),
        ..e
    })
}

/// Reads a mesh from its bytes. `name` says the format (by its extension) and names the mesh;
/// `external` reads a `.gltf`'s buffers by URI (the web page has none: it says so).
pub fn load_bytes(
    name: &str,
    bytes: &[u8],
    external: &dyn Fn(&str) -> Result<Vec<u8>, String>,
) -> Result<LoadedMesh, MeshError> {
    load_bytes_with(name, bytes, external, Tangents::Now)
}

/// [`load_bytes`], with MikkTSpace run now or deferred.
pub fn load_bytes_with(
    name: &str,
    bytes: &[u8],
    external: &dyn Fn(&str) -> Result<Vec<u8>, String>,
    tangents: Tangents,
) -> Result<LoadedMesh, MeshError> {
    let fail = |message: String| MeshError {
        file: name.to_string(),
        message,
    };
    let started = Instant::now();
    let lower = name.to_ascii_lowercase();
    // External buffers are part of what the mesh is: their bytes are hashed after the file's.
    let mut external_bytes = Sha256::new();
    let mut parse = || -> Result<Soup, String> {
        if bytes.starts_with(b"glTF") || lower.ends_with(".gltf") || lower.ends_with(".glb") {
            gltf_file::read_gltf(bytes, external, &mut external_bytes)
        } else if lower.ends_with(".obj") {
            read_obj(bytes)
        } else {
            Err(NOT_A_MESH.into())
        }
    };
    // The file's hash beside the parse, where there is a second thread for it.
    #[cfg(not(target_arch = "wasm32"))]
    let (soup, file_hash) = std::thread::scope(|scope| {
        let hashing = scope.spawn(|| Sha256::digest(bytes));
        let soup = parse();
        (soup, hashing.join().expect("hashing does not panic"))
    });
    #[cfg(target_arch = "wasm32")]
    let (soup, file_hash) = (parse(), Sha256::digest(bytes));
    let soup = soup.map_err(fail)?;
    // A mesh of one file has that file's SHA-256 (what `sha256sum` prints).
    let external_hash = external_bytes.finalize();
    let digest = if soup.external_buffers == 0 {
        file_hash
    } else {
        let mut both = Sha256::new();
        both.update(file_hash);
        both.update(external_hash);
        both.finalize()
    };
    let hash = digest.iter().map(|b| format!("{b:02x}")).collect();
    let parse = started.elapsed();
    let mut mesh = build(name, hash, soup, tangents).map_err(fail)?;
    mesh.timing.parse = parse;
    Ok(mesh)
}

/// Triangles as a file gives them, before checks and repairs.
#[derive(Default)]
struct Soup {
    positions: Vec<Vec3>,
    normals: Option<Vec<Vec3>>,
    tangents: Option<Vec<[f32; 4]>>,
    uvs: Option<Vec<Vec2>>,
    indices: Vec<u32>,
    notes: Vec<String>,
    /// Buffers read from files beside a `.gltf`.
    external_buffers: usize,
}

impl Soup {
    /// Appends `other`, its indices moved past this soup's vertices. An attribute only some
    /// parts have is dropped (normals and tangents are then computed for all).
    fn append(&mut self, other: Soup) -> Result<(), String> {
        let base = self.positions.len();
        let first = base == 0 && self.indices.is_empty();
        fn merge<T: Clone>(
            first: bool,
            mine: &mut Option<Vec<T>>,
            theirs: Option<Vec<T>>,
            base: usize,
        ) {
            match (first, mine.as_mut(), theirs) {
                (true, _, theirs) => *mine = theirs,
                (false, Some(m), Some(t)) if m.len() == base => m.extend(t),
                _ => *mine = None,
            }
        }
        merge(first, &mut self.normals, other.normals, base);
        merge(first, &mut self.tangents, other.tangents, base);
        merge(first, &mut self.uvs, other.uvs, base);
        self.positions.extend(other.positions);
        if self.positions.len() > u32::MAX as usize {
            return Err("more vertices than 32-bit indices reach".into());
        }
        self.indices
            .extend(other.indices.into_iter().map(|i| i + base as u32));
        self.notes.extend(other.notes);
        Ok(())
    }
}

/// Refuses the first index past `count` vertices, naming it and its triangle.
fn check_indices(indices: &[u32], count: usize, place: &str) -> Result<(), String> {
    match indices.iter().position(|&i| i as usize >= count) {
        Some(k) => Err(format!(
            "{place}: index {k} (triangle {}) is {}, past its {count} vertices",
            k / 3,
            indices[k]
        )),
        None => Ok(()),
    }
}

fn read_obj(bytes: &[u8]) -> Result<Soup, String> {
    let options = tobj::LoadOptions {
        single_index: true,
        triangulate: true,
        ..Default::default()
    };
    // Materials are not read: the weave is the material.
    let (models, _) = tobj::load_obj_buf(&mut std::io::Cursor::new(bytes), &options, |_| {
        Err(tobj::LoadError::OpenFileFailed)
    })
    .map_err(|e| format!("not a valid OBJ: {e}"))?;
    let mut soup = Soup::default();
    for model in models {
        let m = model.mesh;
        let triples =
            |v: &[f32]| -> Vec<Vec3> { v.chunks_exact(3).map(Vec3::from_slice).collect() };
        let positions = triples(&m.positions);
        let count = positions.len();
        let part = Soup {
            normals: (m.normals.len() == m.positions.len() && count > 0)
                .then(|| triples(&m.normals)),
            uvs: (m.texcoords.len() / 2 == count && count > 0).then(|| {
                m.texcoords
                    .chunks_exact(2)
                    .map(|t| Vec2::new(t[0], t[1]))
                    .collect()
            }),
            positions,
            indices: m.indices,
            ..Soup::default()
        };
        check_indices(&part.indices, count, &format!("object {:?}", model.name))?;
        soup.append(part)?;
    }
    if soup.indices.len() / 3 > MAX_TRIANGLES {
        return Err(format!(
            "{} triangles, more than the {MAX_TRIANGLES} punos draws",
            soup.indices.len() / 3
        ));
    }
    Ok(soup)
}

/// Checks and repairs a soup and derives what the shader needs: normals, tangents, metric.
fn build(name: &str, hash: String, soup: Soup, when: Tangents) -> Result<LoadedMesh, String> {
    let Soup {
        positions,
        normals,
        tangents,
        uvs,
        indices,
        mut notes,
        external_buffers: _,
    } = soup;
    let mut timing = LoadTiming::default();
    let mut clock = Instant::now();
    let mut lap = || {
        let now = Instant::now();
        let took = now - clock;
        clock = now;
        took
    };
    if indices.is_empty() {
        return Err("no triangles".into());
    }
    if indices.len() / 3 > MAX_TRIANGLES {
        return Err(format!(
            "{} triangles, more than the {MAX_TRIANGLES} punos draws",
            indices.len() / 3
        ));
    }
    if let Some((k, p)) = positions
        .iter()
        .enumerate()
        .find(|(_, p)| !p.is_finite() || p.abs().max_element() > 1e18)
    {
        return Err(format!(
            "the position of vertex {k} is {p}, not a finite point"
        ));
    }
    let uvs = uvs.ok_or(
        "no texture coordinates (TEXCOORD_0 / vt): punos draws the weave in the mesh's UV \
         space; unwrap it first",
    )?;
    if let Some((k, uv)) = uvs
        .iter()
        .enumerate()
        .find(|(_, t)| !t.is_finite() || t.abs().max_element() > 1e9)
    {
        return Err(format!(
            "the texture coordinate of vertex {k} is {uv}, not a finite point"
        ));
    }

    let triangles = triangles_of(&indices);
    let face_cross = |t: &[usize; 3]| {
        (positions[t[1]] - positions[t[0]]).cross(positions[t[2]] - positions[t[0]])
    };
    let degenerate = triangles
        .iter()
        .filter(|t| face_cross(t).length_squared() == 0.0)
        .count();
    if degenerate == triangles.len() {
        return Err("every triangle has zero area".into());
    }
    if degenerate > 0 {
        notes.push(format!(
            "{degenerate} triangle(s) of zero area draw nothing"
        ));
    }

    // Normals: the file's where they are unit length, else the area-weighted average of
    // the faces around the point (welded by position, so a UV seam does not crease).
    let given = normals.unwrap_or_default();
    let usable = |n: &Vec3| n.is_finite() && n.length_squared() > 1e-12;
    let mut normals: Vec<Vec3> = if given.len() == positions.len() {
        given
            .iter()
            .map(|n| if usable(n) { n.normalize() } else { Vec3::ZERO })
            .collect()
    } else {
        vec![Vec3::ZERO; positions.len()]
    };
    let missing = normals.iter().filter(|n| **n == Vec3::ZERO).count();
    if missing > 0 {
        let computed = smooth_normals(&positions, &triangles);
        for (n, c) in normals.iter_mut().zip(computed) {
            if *n == Vec3::ZERO {
                *n = c;
            }
        }
        notes.push(if missing == positions.len() {
            "the file has no normals: smooth ones computed".to_string()
        } else {
            format!("{missing} vertex normal(s) zero or not finite: computed")
        });
    }
    // A vertex that only zero-area triangles touch has no normal to compute.
    for n in normals.iter_mut().filter(|n| !usable(n)) {
        *n = Vec3::Y;
    }

    timing.check = lap();
    // The metric, per triangle from its UV Jacobian [dP/du dP/dv], averaged per vertex by
    // area: |dP/du| along T, and the part of dP/dv across T (what a unit step in v moves
    // across the tangent), so a slope per UV unit becomes one per surface length.
    let mut metric_sum = vec![Vec2::ZERO; positions.len()];
    let mut weight = vec![0.0f32; positions.len()];
    // Area-weighted dP/du and dP/dv: the tangents where MikkTSpace is deferred.
    let mut gradient_sum = vec![[Vec3::ZERO; 2]; positions.len()];
    let (mut area, mut uv_area) = (0.0f64, 0.0f64);
    let mut flat_uv = 0;
    for t in &triangles {
        let (e1, e2) = (
            positions[t[1]] - positions[t[0]],
            positions[t[2]] - positions[t[0]],
        );
        let (d1, d2) = (uvs[t[1]] - uvs[t[0]], uvs[t[2]] - uvs[t[0]]);
        let det = d1.perp_dot(d2);
        let face_area = e1.cross(e2).length();
        area += 0.5 * face_area as f64;
        uv_area += 0.5 * det.abs() as f64;
        if det.abs() <= 1e-12 * d1.length_squared().max(d2.length_squared()) || det == 0.0 {
            flat_uv += 1;
            continue;
        }
        let p_u = (e1 * d2.y - e2 * d1.y) / det;
        let p_v = (e2 * d1.x - e1 * d2.x) / det;
        let along = p_u.length();
        if !(along.is_finite() && along > 0.0) {
            flat_uv += 1;
            continue;
        }
        let across = p_u.cross(p_v).length() / along;
        let m = Vec2::new(along, across);
        if !m.is_finite() {
            flat_uv += 1;
            continue;
        }
        for &k in t {
            metric_sum[k] += m * face_area;
            weight[k] += face_area;
            gradient_sum[k][0] += p_u / along * face_area;
            gradient_sum[k][1] += p_v * (face_area / along);
        }
    }
    if uv_area <= 0.0 {
        return Err("its texture coordinates cover no area (every UV triangle is flat)".into());
    }
    let uv_unit = (area / uv_area).sqrt() as f32;
    if flat_uv > 0 {
        notes.push(format!(
            "{flat_uv} triangle(s) with no UV area: they take their neighbours' metric"
        ));
    }
    let mut orphaned = 0;
    let metric: Vec<[f32; 2]> = metric_sum
        .iter()
        .zip(&weight)
        .map(|(m, &w)| {
            if w > 0.0 {
                (*m / w).to_array()
            } else {
                orphaned += 1;
                [uv_unit; 2]
            }
        })
        .collect();
    if orphaned > 0 {
        notes.push(format!(
            "{orphaned} vertex(es) touch only triangles with no UV area: the mesh's mean metric"
        ));
    }

    timing.metric = lap();
    let file_tangents = tangents.filter(|t| {
        t.len() == positions.len()
            && t.iter().all(|t| {
                let v = Vec3::new(t[0], t[1], t[2]);
                v.is_finite() && v.length_squared() > 1e-12 && t[3].abs() > 0.5
            })
    });
    let (tangents, source) = match (file_tangents, when) {
        (Some(t), _) => (t, TangentSource::File),
        (None, Tangents::Now) => (
            mikktspace_tangents(&positions, &normals, &uvs, &triangles),
            TangentSource::MikkTSpace,
        ),
        (None, Tangents::Deferred) => (
            gradient_sum
                .iter()
                .zip(&normals)
                .map(|([t, b], n)| {
                    let w = if n.cross(*t).dot(*b) < 0.0 { -1.0 } else { 1.0 };
                    [t.x, t.y, t.z, w]
                })
                .collect(),
            TangentSource::UvGradients,
        ),
    };

    timing.tangents = lap();
    let mut vertices = Vec::with_capacity(positions.len());
    for k in 0..positions.len() {
        vertices.push(Vertex {
            position: positions[k].to_array(),
            normal: normals[k].to_array(),
            tangent: frame_tangent(normals[k], tangents[k]),
            pattern: uvs[k].to_array(),
            metric: metric[k],
        });
    }
    let (lo, hi) = positions.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    );
    let centre = (lo + hi) * 0.5;
    Ok(LoadedMesh {
        name: name.to_string(),
        hash,
        vertices,
        indices,
        uv_unit,
        centre,
        radius: ((hi - lo).length() * 0.5).max(1e-6),
        tangents: source,
        notes,
        timing,
    })
}

fn triangles_of(indices: &[u32]) -> Vec<[usize; 3]> {
    indices
        .chunks_exact(3)
        .map(|t| [t[0] as usize, t[1] as usize, t[2] as usize])
        .collect()
}
