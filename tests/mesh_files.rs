//! Mesh files: the shipped sample is the generator's, loads with the metric its geometry
//! has, and every broken file is refused or repaired with a message that names it.

use punos::mesh::load::{self, LoadedMesh, MeshError, TangentSource};
use punos::mesh::sample;
use punos::mesh::write::{self, TriangleMesh};
use std::f32::consts::TAU;
use std::path::Path;

const SAMPLE: &str = "assets/meshes/basket.glb";

fn sample_path() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(SAMPLE)
}

fn from_glb(name: &str, mesh: &TriangleMesh) -> Result<LoadedMesh, MeshError> {
    load::load_bytes(name, &write::glb(mesh), &|uri| Err(format!("{uri}: no such file")))
}

#[test]
fn the_sample_mesh_is_the_generators() {
    let made = write::glb(&sample::basket(64, 24));
    if std::env::var_os("PUNOS_BLESS").is_some() {
        std::fs::write(sample_path(), &made).unwrap();
    }
    let shipped = std::fs::read(sample_path()).unwrap();
    assert!(shipped == made, "{SAMPLE} is not what mesh::sample::basket(64, 24) makes; PUNOS_BLESS=1 rewrites it");
}
