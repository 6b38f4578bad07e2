//! The window's mesh files: opened from the mesh menu, dropped on the window, or named by a
//! scene. A file that cannot be read leaves the mesh that draws as it is, with a message.

use super::PunosApp;
use crate::mesh::load::{self, LoadedMesh};
use crate::mesh::{MeshKind, MeshSource};
use crate::scene::Scene;
use crate::shader::ParamError;
use std::sync::{Arc, Mutex};

/// Files read in the background (a browser reads a dropped or picked file asynchronously),
/// waiting for the next frame: a name and its bytes.
pub type Inbox = Arc<Mutex<Vec<(String, Vec<u8>)>>>;

impl PunosApp {
    /// Where background reads leave their files (the web page's file picker writes here).
    pub fn inbox(&self) -> Inbox {
        self.inbox.clone()
    }

    /// The mesh file the renderer has, if one was opened.
    pub fn mesh_file(&self) -> Option<&LoadedMesh> {
        self.mesh_file.as_deref()
    }

    /// The last thing said about a mesh file: what was loaded, repaired or refused.
    pub fn last_mesh_note(&self) -> Option<&str> {
        self.last_mesh_note.as_deref()
    }

    fn mesh_note(&mut self, message: String) {
        self.last_mesh_note = Some(message.clone());
        self.note(message);
    }

    /// Makes `mesh` drawable, without switching the scene to it.
    pub fn add_mesh(&mut self, mesh: LoadedMesh) {
        let mesh = Arc::new(mesh);
        if let Some(v) = &mut self.viewport {
            v.renderer.add_mesh(mesh.clone());
        }
        self.mesh_file = Some(mesh);
    }

    /// Reads a mesh from its bytes and draws the scene on it. `path`, where the file has one,
    /// lets a `.gltf` read its external buffers and is what the scene records.
    pub fn open_mesh(&mut self, name: &str, bytes: &[u8], path: Option<&std::path::Path>) {
        // A large mesh draws at once, with MikkTSpace's tangents swapped in when they are
        // done (`poll_tangents`); a browser has no thread to run it beside the page.
        #[cfg(not(target_arch = "wasm32"))]
        let loaded = match path {
            Some(path) => load::load_file_with(path, load::Tangents::Deferred),
            None => {
                load::load_bytes_with(name, bytes, &no_external_files, load::Tangents::Deferred)
            }
        };
        #[cfg(target_arch = "wasm32")]
        let loaded = load::load_bytes(name, bytes, &no_external_files);
        match loaded {
            Ok(mesh) => {
                #[cfg(not(target_arch = "wasm32"))]
                let mesh = self.final_tangents(mesh);
                let mut notes = format!(
                    "mesh {}: {} triangles, {} vertices, tangents from {}",
                    mesh.name,
                    mesh.triangle_count(),
                    mesh.vertex_count(),
                    mesh.tangents.describe()
                );
                for note in &mesh.notes {
                    notes.push_str("; ");
                    notes.push_str(note);
                }
                let source =
                    MeshSource::File(path.map_or_else(|| name.into(), |p| p.to_path_buf()));
                self.draw_on_file(source, &mesh);
                self.scene.uv_size = None;
                self.add_mesh(mesh);
                self.mesh_note(notes);
            }
            Err(e) => self.mesh_note(format!("{e}; the mesh that draws stays")),
        }
    }

    /// MikkTSpace now for a small mesh; for a large one, on a thread, the mesh drawing with
    /// its UV-gradient tangents meanwhile.
    #[cfg(not(target_arch = "wasm32"))]
    fn final_tangents(&mut self, mesh: LoadedMesh) -> LoadedMesh {
        if mesh.triangle_count() <= load::DEFER_MIKKTSPACE_ABOVE {
            return mesh.with_mikktspace().unwrap_or(mesh);
        }
        if mesh.tangents == load::TangentSource::UvGradients {
            let (send, receive) = std::sync::mpsc::channel();
            let (pending, ctx) = (mesh.clone(), self.ctx.clone());
            std::thread::spawn(move || {
                if let Some(done) = pending.with_mikktspace() {
                    let _ = send.send(done);
                    ctx.request_repaint();
                }
            });
            self.tangent_job = Some(receive);
        }
        mesh
    }

    /// Swaps in MikkTSpace's tangents for the large mesh opened last, once they are done.
    #[cfg(not(target_arch = "wasm32"))]
    pub(super) fn poll_tangents(&mut self) {
        let Some(job) = &self.tangent_job else { return };
        let Ok(done) = job.try_recv() else { return };
        self.tangent_job = None;
        // Only if that mesh is still the one opened last.
        if self.mesh_file.as_ref().is_some_and(|m| m.hash == done.hash) {
            let seconds = done.timing.tangents.as_secs_f64();
            let name = done.name.clone();
            self.add_mesh(done);
            self.mesh_note(format!(
                "mesh {name}: MikkTSpace tangents in after {seconds:.1} s"
            ));
        }
    }

    /// Puts the scene on a mesh file, with the camera that frames it.
    fn draw_on_file(&mut self, source: MeshSource, mesh: &LoadedMesh) {
        self.scene.mesh = source;
        self.scene.mesh_hash = Some(mesh.hash.clone());
        self.scene.camera = crate::scene::OrbitCamera::framing(mesh.centre, mesh.radius);
    }

    /// Switches to a built-in mesh, with its camera.
    pub(super) fn select_builtin(&mut self, kind: MeshKind) {
        if self.scene.mesh.builtin().is_none() {
            // Kept for the way back (`select_mesh_file`): the path screenshots record.
            self.file_source = Some(self.scene.mesh.clone());
        }
        if self.scene.mesh != kind {
            self.scene.mesh = kind.into();
            self.scene.mesh_hash = None;
            self.scene.camera = Scene::new(kind).camera;
        }
    }

    /// Switches back to the mesh file opened last.
    pub(super) fn select_mesh_file(&mut self) {
        let Some(mesh) = self.mesh_file.clone() else {
            return;
        };
        if self.scene.mesh_hash.as_ref() != Some(&mesh.hash) {
            let source = self
                .file_source
                .clone()
                .unwrap_or_else(|| MeshSource::File(mesh.name.clone().into()));
            self.draw_on_file(source, &mesh);
        }
    }

    /// Refuses a scene on a mesh file the renderer does not have.
    pub(super) fn check_mesh(&self, scene: &Scene) -> Result<(), ParamError> {
        if scene.mesh.builtin().is_some() {
            return Ok(());
        }
        let loaded = self.mesh_file.as_ref().map(|m| &m.hash);
        if scene.mesh_hash.is_some() && scene.mesh_hash.as_ref() == loaded {
            return Ok(());
        }
        Err(ParamError {
            name: "mesh".into(),
            reason: format!("the mesh file {} is not loaded", scene.mesh),
            effect: false,
        })
    }

    /// Makes sure the mesh file a restored scene (from `origin`, a dropped or chosen file)
    /// names is loaded: read from beside `origin` where the platform can, refused otherwise.
    pub(super) fn mesh_for(&mut self, scene: &mut Scene, origin: &str) -> Result<(), String> {
        if self.check_mesh(scene).is_ok() {
            return Ok(());
        }
        #[cfg(not(target_arch = "wasm32"))]
        {
            let base = std::path::Path::new(origin)
                .parent()
                .map(|p| p.to_path_buf())
                .unwrap_or_default();
            let mesh = crate::scene_file::load_scene_mesh(scene, &base)
                .map_err(|e| e.to_string())?
                .expect("a scene on a mesh file");
            self.add_mesh(mesh);
            Ok(())
        }
        #[cfg(target_arch = "wasm32")]
        {
            let _ = origin;
            Err(format!(
                "the scene is drawn on the mesh file {}: open that file first",
                scene.mesh
            ))
        }
    }

    /// A file dropped on the window: a mesh, else a scene (PNG or preset).
    pub(super) fn open_dropped(&mut self, file: egui::DroppedFileHandle) {
        let name = file.path().display().to_string();
        #[cfg(not(target_arch = "wasm32"))]
        match file.bytes() {
            Ok(bytes) if load::is_mesh_name(&name) => {
                self.open_mesh(&name, &bytes, Some(file.path()))
            }
            Ok(bytes) => self.open_scene_file(&name, &bytes),
            Err(e) => self.note(format!("{name}: {e}")),
        }
        #[cfg(target_arch = "wasm32")]
        {
            let (inbox, ctx) = (self.inbox.clone(), self.ctx.clone());
            wasm_bindgen_futures::spawn_local(async move {
                match file.bytes_async().await {
                    Ok(bytes) => inbox.lock().expect("inbox").push((name, bytes)),
                    Err(e) => log::warn!("{name}: {e}"),
                }
                ctx.request_repaint();
            });
        }
    }

    /// Opens what background reads have left in the inbox.
    pub(super) fn open_inbox(&mut self) {
        let files = std::mem::take(&mut *self.inbox.lock().expect("inbox"));
        for (name, bytes) in files {
            if load::is_mesh_name(&name) {
                self.open_mesh(&name, &bytes, None);
            } else {
                self.open_scene_file(&name, &bytes);
            }
        }
    }

    /// The mesh menu: the built-ins, the opened file, and "Open mesh...".
    pub(super) fn mesh_menu(&mut self, ui: &mut egui::Ui) {
        for kind in MeshKind::ALL {
            if ui
                .selectable_label(self.scene.mesh == kind, kind.name())
                .clicked()
            {
                self.select_builtin(kind);
            }
        }
        if let Some(name) = self.mesh_file.as_ref().map(|m| m.name.clone()) {
            let on = self.scene.mesh.builtin().is_none();
            if ui.selectable_label(on, &name).clicked() {
                self.select_mesh_file();
            }
        }
        let open = ui
            .button("Open mesh...")
            .on_hover_text("a glTF (.gltf, .glb) or OBJ with UVs; or drop one on the window");
        #[cfg(not(target_arch = "wasm32"))]
        {
            if open.clicked() {
                self.mesh_path = Some(self.mesh_path.take().unwrap_or_default());
            }
            let mut chosen = None;
            if let Some(path) = &mut self.mesh_path {
                let field = ui.add(
                    egui::TextEdit::singleline(path)
                        .hint_text("path to .gltf, .glb or .obj")
                        .desired_width(220.0),
                );
                if open.clicked() {
                    field.request_focus();
                }
                if field.lost_focus() {
                    chosen = Some(
                        ui.input(|i| i.key_pressed(egui::Key::Enter))
                            .then(|| path.clone()),
                    );
                }
            }
            if let Some(chosen) = chosen {
                self.mesh_path = None;
                let Some(path) = chosen else { return };
                let path = std::path::PathBuf::from(path.trim());
                let name = path.display().to_string();
                self.open_mesh(&name, &[], Some(&path));
            }
        }
        #[cfg(target_arch = "wasm32")]
        if open.clicked() {
            pick_mesh_file();
        }
    }
}

/// Opens the page's file picker for a mesh (`<input id="mesh-file">`); the page reads what
/// is chosen into the inbox.
#[cfg(target_arch = "wasm32")]
fn pick_mesh_file() {
    use wasm_bindgen::JsCast;
    if let Some(input) = web_sys::window()
        .and_then(|w| w.document())
        .and_then(|d| d.get_element_by_id("mesh-file"))
        .and_then(|e| e.dyn_into::<web_sys::HtmlInputElement>().ok())
    {
        input.click();
    }
}

fn no_external_files(uri: &str) -> Result<Vec<u8>, String> {
    Err(format!(
        "{uri} is a separate file, which cannot be read here: use a .glb, or a .gltf with \
         its buffers embedded"
    ))
}
