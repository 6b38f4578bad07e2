//! The meshes on the GPU: the built-ins, uploaded on first use, and the mesh files added to
//! the renderer, each at the UV scale its scene asks for. Tangents go up only when an
//! effect needs the tangent frame.

use super::error::RenderError;
use crate::mesh::load::LoadedMesh;
use crate::mesh::{FrameVertex, Mesh, MeshKind, MeshSource, PlainVertex};
use crate::scene::Scene;
use std::collections::HashMap;
use std::sync::Arc;
use wgpu::util::DeviceExt;

/// A mesh on the GPU: a built-in, or a file at one UV scale (bits of the f32; 0: its own).
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub(super) enum MeshKey {
    Builtin(MeshKind),
    File(String, u32),
}

pub(super) struct GpuMesh {
    pub(super) vertices: wgpu::Buffer,
    /// Uploaded on the first draw whose effects need the tangent frame; until then the
    /// mesh's tangents stay on the CPU (and are dropped there once uploaded).
    pub(super) tangents: Option<wgpu::Buffer>,
    cpu_tangents: Vec<FrameVertex>,
    pub(super) indices: wgpu::Buffer,
    pub(super) index_count: u32,
    pub(super) wrap: [Option<f32>; 2],
}

pub(super) struct MeshStore {
    device: wgpu::Device,
    meshes: HashMap<MeshKey, GpuMesh>,
    /// Mesh files added with `Renderer::add_mesh`, by their hash.
    files: HashMap<String, Arc<LoadedMesh>>,
}

impl MeshStore {
    pub(super) fn new(device: &wgpu::Device) -> MeshStore {
        MeshStore {
            device: device.clone(),
            meshes: HashMap::new(),
            files: HashMap::new(),
        }
    }

    pub(super) fn add_file(&mut self, mesh: Arc<LoadedMesh>) {
        let hash = mesh.hash.clone();
        self.drop_file(&hash);
        self.files.insert(hash, mesh);
    }

    pub(super) fn forget_files(&mut self) -> Vec<Arc<LoadedMesh>> {
        self.meshes.retain(|k, _| matches!(k, MeshKey::Builtin(_)));
        self.files.drain().map(|(_, m)| m).collect()
    }

    /// The GPU buffers of a file, at every UV scale.
    fn drop_file(&mut self, hash: &str) {
        self.meshes
            .retain(|k, _| !matches!(k, MeshKey::File(h, _) if h == hash));
    }

    /// The mesh a scene draws, as the store keys it; an error names a mesh file that was
    /// not added.
    pub(super) fn key(&self, scene: &Scene) -> Result<MeshKey, RenderError> {
        match &scene.mesh {
            MeshSource::Builtin(kind) => Ok(MeshKey::Builtin(*kind)),
            MeshSource::File(path) => match &scene.mesh_hash {
                Some(hash) if self.files.contains_key(hash) => Ok(MeshKey::File(
                    hash.clone(),
                    scene.uv_size.map_or(0, f32::to_bits),
                )),
                _ => Err(RenderError::MeshNotLoaded(path.display().to_string())),
            },
        }
    }

    /// The mesh on the GPU, with its tangent buffer when `tangents` asks for it.
    pub(super) fn on_gpu(&mut self, key: &MeshKey, tangents: bool) -> &GpuMesh {
        if !self.meshes.contains_key(key) {
            let (label, mesh) = match key {
                MeshKey::Builtin(kind) => (kind.name().to_string(), kind.build()),
                MeshKey::File(hash, size) => {
                    // One UV scale of a file on the GPU at a time: a dragged slider would
                    // leave a mesh behind per value.
                    self.drop_file(hash);
                    let file = &self.files[hash];
                    let uv_size = (*size != 0).then(|| f32::from_bits(*size));
                    (file.name.clone(), file.mesh(uv_size))
                }
            };
            let gpu = self.upload(&label, mesh);
            self.meshes.insert(key.clone(), gpu);
        }
        let device = &self.device;
        let mesh = self.meshes.get_mut(key).expect("inserted above");
        if tangents && mesh.tangents.is_none() {
            mesh.tangents = Some(
                device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("punos tangents"),
                    contents: bytemuck::cast_slice(&std::mem::take(&mut mesh.cpu_tangents)),
                    usage: wgpu::BufferUsages::VERTEX,
                }),
            );
        }
        mesh
    }

    /// A mesh [`MeshStore::on_gpu`] has put there.
    pub(super) fn uploaded(&self, key: &MeshKey) -> &GpuMesh {
        &self.meshes[key]
    }

    fn upload(&self, label: &str, mesh: Mesh) -> GpuMesh {
        let Mesh {
            vertices,
            indices,
            wrap,
        } = mesh;
        let plain: Vec<PlainVertex> = vertices.iter().map(|v| v.plain()).collect();
        let buffer = |contents: &[u8], usage| {
            self.device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(label),
                    contents,
                    usage,
                })
        };
        GpuMesh {
            vertices: buffer(bytemuck::cast_slice(&plain), wgpu::BufferUsages::VERTEX),
            tangents: None,
            cpu_tangents: vertices.iter().map(|v| v.frame()).collect(),
            indices: buffer(bytemuck::cast_slice(&indices), wgpu::BufferUsages::INDEX),
            index_count: indices.len() as u32,
            wrap,
        }
    }

    pub(super) fn tangents_uploaded(&self, kind: MeshKind) -> bool {
        self.meshes
            .get(&MeshKey::Builtin(kind))
            .is_some_and(|m| m.tangents.is_some())
    }
}
