//! The playground window: a viewport drawn by the renderer, controls generated from the
//! shader, hot reload, an editor, screenshots and presets. Native and web builds share this
//! app; what needs a file system sits behind [`crate::source::ShaderSource`] and the `native`
//! module.

mod bake_panel;
pub mod camera;
pub mod controls;
pub mod editor;
pub mod mesh_files;
mod panels;
mod viewport;

#[cfg(not(target_arch = "wasm32"))]
mod native;
#[cfg(target_arch = "wasm32")]
mod web_page;

use crate::scene::Scene;
use crate::scene_file::{self, ShotMetadata};
use crate::shader::{self, CompiledShader, Diagnostic, ParamError};
use crate::source::reload::{Origin, Reload};
use crate::source::{ShaderSource, SourceEvent};
use std::collections::{BTreeMap, BTreeSet};
use viewport::Viewport;
// web_time: std::time::Instant panics in the browser; on native it is std's.
use web_time::{Duration, Instant};

/// Where the viewport sits once it first shows the scene, in physical pixels of the window's
/// inner area (for scripts that photograph the window).
#[derive(Clone, Debug, serde::Serialize)]
pub struct Shown {
    /// The window's inner area on the screen: its top-left corner, where the system says.
    pub window: Option<[i32; 2]>,
    pub viewport: [u32; 4],
    pub pixels_per_point: f32,
    pub scene: Scene,
}

type ShownHook = Box<dyn FnOnce(&Shown)>;

/// Frames of a turntable taken in the window.
#[cfg(not(target_arch = "wasm32"))]
const TURNTABLE_FRAMES: u32 = 24;

/// The screenshot size: the viewport's, or `width` x `height` (up to what the adapter renders).
struct ShotSettings {
    at_viewport_size: bool,
    width: u32,
    height: u32,
}

pub struct PunosApp {
    ctx: egui::Context,
    source: Box<dyn ShaderSource>,
    viewport: Option<Viewport>,
    reload: Reload,
    scene: Scene,
    editor: editor::Editor,
    show_editor: bool,
    /// Text handed to `save`, until the source answers.
    saving: Option<String>,
    /// Per parameter: the last clamp or refusal.
    param_notes: BTreeMap<String, String>,
    /// Recent events for the user, newest last.
    messages: Vec<String>,
    /// Why the source cannot be read, while it cannot.
    source_problem: Option<String>,
    presets: Vec<(String, String)>,
    #[cfg(not(target_arch = "wasm32"))]
    preset_name: String,
    shot: ShotSettings,
    /// The Bake panel's options, and its bake under way.
    bake: crate::bake::BakeOptions,
    baking: Option<bake_panel::Baking>,
    /// The mesh file the renderer has, the last one opened (`mesh_files`).
    mesh_file: Option<std::sync::Arc<crate::mesh::load::LoadedMesh>>,
    /// MikkTSpace running for a large mesh, on a thread of its own.
    #[cfg(not(target_arch = "wasm32"))]
    tangent_job: Option<std::sync::mpsc::Receiver<crate::mesh::load::LoadedMesh>>,
    /// The path the scene last drew the mesh file by, while a built-in draws.
    file_source: Option<crate::mesh::MeshSource>,
    /// The last message about a mesh file (`mesh_files`).
    last_mesh_note: Option<String>,
    /// Files read in the background, opened on the next frame.
    inbox: mesh_files::Inbox,
    /// The "Open mesh..." path being typed, while its field is open.
    #[cfg(not(target_arch = "wasm32"))]
    mesh_path: Option<String>,
    viewport_px: [u32; 2],
    last_reload: Option<Duration>,
    ui_cpu: Option<Duration>,
    shown_hook: Option<ShownHook>,
    #[cfg(not(target_arch = "wasm32"))]
    writes: native::Writes,
    /// A screenshot on its way back from the GPU (the page cannot wait for it).
    #[cfg(target_arch = "wasm32")]
    pending_shot: Option<web_page::PendingShot>,
    #[cfg(target_arch = "wasm32")]
    page: web_page::PageKeeping,
    /// The last "error against the reference" measurement, with the scene it was made for.
    #[cfg(not(target_arch = "wasm32"))]
    accuracy: Option<(
        Scene,
        crate::measure::error::ErrorFigures,
        egui::TextureHandle,
    )>,
    /// The last effect-cost measurement, with the scene it was made for.
    #[cfg(not(target_arch = "wasm32"))]
    effect_costs: Option<(Scene, Vec<crate::measure::effects::EffectCost>)>,
}

impl PunosApp {
    pub fn new(cc: &eframe::CreationContext<'_>, source: Box<dyn ShaderSource>) -> PunosApp {
        let label = source.label();
        let builtin =
            shader::compile(&label, crate::DEFAULT_SHADER).expect("the built-in shader compiles");
        let mut messages = Vec::new();
        let viewport = match cc.wgpu_render_state.clone() {
            Some(state) => {
                let mut v = Viewport::new(state);
                if let Err(e) = v.renderer.set_shader(&builtin) {
                    messages.push(format!("the GPU refused the built-in shader: {e}"));
                }
                Some(v)
            }
            None => {
                messages.push("no wgpu renderer: the viewport cannot draw".into());
                None
            }
        };
        let presets = scene_file::BUILTIN_PRESETS
            .iter()
            .map(|(n, t)| (n.to_string(), t.to_string()))
            .collect();
        let mut app = PunosApp {
            ctx: cc.egui_ctx.clone(),
            source,
            viewport,
            reload: Reload::new(&label, builtin),
            scene: Scene::default(),
            editor: editor::Editor::default(),
            show_editor: false,
            saving: None,
            param_notes: BTreeMap::new(),
            messages,
            source_problem: None,
            presets,
            #[cfg(not(target_arch = "wasm32"))]
            preset_name: String::new(),
            bake: bake_panel::default_options(),
            baking: None,
            shot: ShotSettings {
                at_viewport_size: true,
                width: 3840,
                height: 2160,
            },
            mesh_file: None,
            last_mesh_note: None,
            file_source: None,
            inbox: Default::default(),
            #[cfg(not(target_arch = "wasm32"))]
            tangent_job: None,
            #[cfg(not(target_arch = "wasm32"))]
            mesh_path: None,
            viewport_px: [0, 0],
            last_reload: None,
            ui_cpu: None,
            shown_hook: None,
            #[cfg(not(target_arch = "wasm32"))]
            writes: native::Writes::new(cc.egui_ctx.clone()),
            #[cfg(target_arch = "wasm32")]
            pending_shot: None,
            #[cfg(target_arch = "wasm32")]
            page: web_page::PageKeeping::new(),
            #[cfg(not(target_arch = "wasm32"))]
            accuracy: None,
            #[cfg(not(target_arch = "wasm32"))]
            effect_costs: None,
        };
        #[cfg(not(target_arch = "wasm32"))]
        native::add_preset_files(&mut app.presets);
        app.poll_source();
        app
    }

    /// Calls `hook` once, the frame after the viewport first showed the scene.
    pub fn on_shown(&mut self, hook: impl FnOnce(&Shown) + 'static) {
        self.shown_hook = Some(Box::new(hook));
    }

    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// Replaces the scene after checking it against the drawing shader; a scene on a mesh
    /// file needs that file added first ([`PunosApp::add_mesh`]).
    pub fn set_scene(&mut self, scene: Scene) -> Result<(), ParamError> {
        scene.check(&self.reload.good().layout)?;
        self.check_mesh(&scene)?;
        self.scene = scene;
        self.ctx.request_repaint();
        Ok(())
    }

    /// The size of the viewport's last frame and whether it was a preview (drawn below the
    /// viewport's size while the user interacts); None without a GPU.
    pub fn drawn_frame(&self) -> Option<([u32; 2], bool)> {
        self.viewport.as_ref().map(|v| (v.drawn_size, v.previewing))
    }

    /// The scale the viewport draws at while the user interacts, from what its frames cost.
    pub fn preview_scale(&self) -> f32 {
        self.viewport
            .as_ref()
            .map_or(1.0, |v| v.preview_scale(self.viewport_px))
    }

    /// The adapter's name (None without a GPU).
    pub fn adapter_name(&self) -> Option<String> {
        self.viewport.as_ref().map(|v| v.adapter_info().name)
    }

    /// The viewport's size in pixels, as last laid out.
    pub fn viewport_size(&self) -> [u32; 2] {
        self.viewport_px
    }

    /// The shader that draws.
    pub fn shader(&self) -> &CompiledShader {
        self.reload.good()
    }

    /// Diagnostics of the latest shader text (empty when it draws).
    pub fn errors(&self) -> &[Diagnostic] {
        self.reload.errors()
    }

    /// The hash of the shader the renderer is drawing with (None without a GPU).
    pub fn renderer_shader_hash(&self) -> Option<String> {
        self.viewport
            .as_ref()
            .and_then(|v| v.renderer.shader())
            .map(|s| s.hash.clone())
    }

    /// Times the viewport was drawn: it does not move while nothing changes.
    /// The Bake panel's map size.
    pub fn set_bake_size(&mut self, side: u32) {
        self.bake.size = side;
    }

    pub fn draws(&self) -> u64 {
        self.viewport.as_ref().map_or(0, |v| v.draws)
    }

    /// Why the shader source cannot be read right now, if it cannot.
    pub fn source_problem(&self) -> Option<&str> {
        self.source_problem.as_deref()
    }

    pub fn messages(&self) -> &[String] {
        &self.messages
    }

    pub fn editor_text(&self) -> &str {
        &self.editor.text
    }

    /// Replaces the editor's text as typing would (applied after the live delay).
    pub fn type_in_editor(&mut self, text: &str) {
        self.editor.text = text.to_string();
        self.editor.mark_edited(self.ctx.input(|i| i.time));
        self.ctx.request_repaint();
    }

    /// Saves the editor's text, unless the file changed on disk since the editor's edits
    /// began: that version, which the editor has not shown, is not overwritten unasked
    /// ([`PunosApp::save_editor_over`] does).
    pub fn save_editor(&mut self) {
        if self.editor.conflict.is_some() {
            self.note(
                "not saved: the file changed on disk while you edited it; Load it (drop my \
                 edits) or Save mine over it (its version kept as FILE.bak)",
            );
            return;
        }
        self.save_editor_over();
    }

    /// Saves the editor's text over whatever the file holds now.
    pub fn save_editor_over(&mut self) {
        let text = self.editor.text.clone();
        self.editor.saving = true;
        self.source.save(&text);
        self.saving = Some(text);
    }

    fn note(&mut self, message: impl Into<String>) {
        self.messages.push(message.into());
        let excess = self.messages.len().saturating_sub(6);
        self.messages.drain(..excess);
    }

    fn poll_source(&mut self) {
        let events = self.source.poll();
        // A burst of changes (a file rewritten many times a second) compiles only its last.
        let last_change = events
            .iter()
            .rposition(|e| matches!(e, SourceEvent::Changed(_)));
        for (i, event) in events.into_iter().enumerate() {
            match event {
                SourceEvent::Changed(_) if Some(i) != last_change => {}
                SourceEvent::Changed(text) => {
                    self.source_problem = None;
                    if self.editor.file_changed(&text) {
                        self.apply_text(&text, Origin::File);
                    } else {
                        self.note("the shader file changed; the editor keeps your unsaved edits");
                    }
                }
                SourceEvent::Saved => {
                    if let Some(text) = self.saving.take() {
                        self.editor.saved(&text);
                        self.apply_text(&text, Origin::Editor);
                    }
                    let label = self.source.label();
                    self.note(format!("saved {label}"));
                }
                SourceEvent::SaveFailed(why) => {
                    self.saving = None;
                    self.editor.saving = false;
                    self.note(format!("not saved: {why}"));
                }
                SourceEvent::Unavailable(why) => self.source_problem = Some(why),
                SourceEvent::Library(files) => {
                    if self.reload.set_library(files) {
                        let text = self.reload.latest().to_string();
                        self.apply_text(&text, Origin::File);
                    }
                }
            }
        }
    }

    /// Compiles `text`; if it builds on the GPU it draws from the next frame, otherwise the
    /// last good shader keeps drawing and the errors panel says why. The GPU builds the text
    /// here while naga checks it on a second thread.
    fn apply_text(&mut self, text: &str, origin: Origin) {
        let started = Instant::now();
        let Some(v) = &mut self.viewport else {
            if let Some(candidate) = self.reload.offer(text, origin) {
                self.reload.accept(candidate);
            }
            return;
        };
        let renderer = &v.renderer;
        let program = self.reload.program(text);
        let Some((candidate, build)) = self
            .reload
            .offer_while(text, origin, || renderer.start_build(&program))
        else {
            return;
        };
        match v.renderer.finish_build(&candidate, build) {
            Ok(_) => {
                self.reload.accept(candidate);
                self.last_reload = Some(started.elapsed());
            }
            Err(e) => self.reload.reject(&candidate, e.to_string()),
        }
    }

    fn select_pattern(&mut self, pattern: &crate::Pattern) {
        self.editor.text = pattern.source.to_string();
        self.apply_text(pattern.source, Origin::Editor);
        self.scene.pattern = Some(pattern.name.to_string());
        self.note(format!(
            "weave `{}` ({}) in the editor; Save writes it to the weave file",
            pattern.name, pattern.path
        ));
    }

    fn load_preset(&mut self, name: &str, text: &str) {
        // A preset of a shipped weave brings that weave along.
        if let Ok(Some(p)) = scene_file::pattern_named(text.as_bytes()) {
            match crate::Pattern::named(&p) {
                Some(pattern) if self.reload.good().user_source != pattern.source => {
                    self.select_pattern(pattern)
                }
                Some(_) => {}
                None => {
                    self.note(format!("preset `{name}` names the weave `{p}`, which punos does not ship; nothing changed"));
                    return;
                }
            }
        }
        match scene_file::from_toml_leaving_out(text, &self.reload.good().layout) {
            Ok((mut scene, left_out)) => {
                // A preset of the preset folder names its mesh file relative to that folder.
                #[cfg(not(target_arch = "wasm32"))]
                let origin = match name.contains(['/', '\\']) {
                    true => name.to_string(),
                    false => format!("{}/{name}.toml", native::PRESET_DIR),
                };
                #[cfg(target_arch = "wasm32")]
                let origin = name.to_string();
                if let Err(e) = self.mesh_for(&mut scene, &origin) {
                    self.note(format!("preset `{name}` not loaded: {e}; nothing changed"));
                    return;
                }
                self.scene = scene;
                self.param_notes.clear();
                self.note(match left_out.is_empty() {
                    true => format!("loaded preset `{name}`"),
                    false => format!(
                        "loaded preset `{name}`, without {}: the weave loaded has no such names",
                        left_out.join(", ")
                    ),
                });
            }
            Err(e) => self.note(format!("preset `{name}` not loaded: {e}; nothing changed")),
        }
    }

    /// Restores the scene a punos PNG (or a preset file) carries.
    pub fn open_scene_file(&mut self, name: &str, bytes: &[u8]) {
        let layout = &self.reload.good().layout;
        if bytes.starts_with(b"\x89PNG") {
            match scene_file::scene_from_png(bytes, layout) {
                Ok(mut meta) => {
                    if let Err(e) = self.mesh_for(&mut meta.scene, name) {
                        self.note(format!("{name}: {e}; nothing changed"));
                        return;
                    }
                    let same = meta.shader_hash == self.reload.good().hash;
                    self.scene = meta.scene;
                    self.note(if same {
                        format!("restored the scene of {name}")
                    } else {
                        format!(
                            "restored the scene of {name}; it was drawn by another shader version ({})",
                            crate::shader::short_hash(&meta.shader_hash)
                        )
                    });
                }
                Err(e) => self.note(format!("{name}: {e}; nothing changed")),
            }
        } else {
            match std::str::from_utf8(bytes) {
                Ok(text) => self.load_preset(name, text),
                Err(_) => self.note(format!("{name}: neither a PNG nor a TOML preset")),
            }
        }
    }

    /// The size screenshots and turntables are drawn at.
    fn shot_size(&self) -> [u32; 2] {
        let [w, h] = if self.shot.at_viewport_size {
            self.viewport_px
        } else {
            [self.shot.width, self.shot.height]
        };
        [w.max(1), h.max(1)]
    }

    /// A turntable of the scene at the screenshot's size, the light fixed, into a folder
    /// beside the screenshots (as `punos render --turntable`).
    #[cfg(not(target_arch = "wasm32"))]
    fn take_turntable(&mut self) {
        use crate::turntable;
        let [width, height] = self.shot_size();
        let spec = turntable::Spec {
            frames: TURNTABLE_FRAMES,
            light: turntable::Light::Fixed,
            width,
            height,
        };
        let first = turntable::frame(&self.scene, 0, spec.frames, spec.light);
        if self.viewport.is_none() {
            return;
        }
        let hash = self.reload.good().hash.clone();
        let frames = match self.writes.turntable(&first, &hash, spec) {
            Ok(frames) => frames,
            Err(e) => return self.note(format!("turntable not saved: {e}")),
        };
        let v = self.viewport.as_mut().expect("checked above");
        let started = Instant::now();
        let drawn = turntable::render(&mut v.renderer, &self.scene, spec, |k, scene, image| {
            // A writer that stopped reports why itself.
            let _ = frames.send((k, scene, image));
            Ok::<(), turntable::TurntableError>(())
        });
        let ms = started.elapsed().as_secs_f64() * 1e3;
        self.note(match drawn {
            Ok(()) => format!(
                "rendered a {}-frame turntable {width}x{height} in {ms:.0} ms; writing the PNGs",
                spec.frames
            ),
            Err(e) => format!("turntable failed: {e}"),
        });
    }

    fn take_screenshot(&mut self) {
        let [width, height] = self.shot_size();
        let meta = ShotMetadata {
            scene: self.scene.clone(),
            shader_hash: self.reload.good().hash.clone(),
            width,
            height,
            drawn: Vec::new(),
        };
        #[cfg(target_arch = "wasm32")]
        self.start_screenshot(meta);
        #[cfg(not(target_arch = "wasm32"))]
        {
            let Some(v) = &mut self.viewport else {
                return;
            };
            let started = Instant::now();
            match v.renderer.render_image(&self.scene, width, height) {
                Ok(image) => {
                    let ms = started.elapsed().as_secs_f64() * 1e3;
                    self.note(format!(
                        "rendered {width}x{height} in {ms:.0} ms; writing the PNG"
                    ));
                    self.writes.screenshot(image, meta);
                }
                Err(e) => self.note(format!("screenshot failed: {e}")),
            }
        }
    }

    fn handle_input(&mut self) {
        let (dropped, shot) = self.ctx.input_mut(|i| {
            (
                std::mem::take(&mut i.raw.dropped_files),
                i.consume_key(egui::Modifiers::NONE, egui::Key::F12),
            )
        });
        for file in dropped {
            self.open_dropped(file);
        }
        if shot {
            self.take_screenshot();
        }
    }

    fn central(&mut self, ui: &mut egui::Ui) {
        let rect = ui.available_rect_before_wrap();
        let ppp = ui.ctx().pixels_per_point();
        let px = [
            (rect.width() * ppp).round().max(1.0) as u32,
            (rect.height() * ppp).round().max(1.0) as u32,
        ];
        self.viewport_px = px;
        let Some(v) = &mut self.viewport else {
            ui.label("no GPU renderer");
            return;
        };
        let drawn_before = v.draws;
        // A drag (of the camera or of any control), a held button or a scroll: a preview.
        let (interacting, frame_ms) = ui.ctx().input(|i| {
            (
                i.pointer.any_down() || i.smooth_scroll_delta != egui::Vec2::ZERO,
                i.unstable_dt as f64 * 1e3,
            )
        });
        let interacting = interacting || ui.ctx().dragged_id().is_some();
        let shown = v.renderer.substitutions().to_vec();
        match v.texture_for(&self.scene, px, interacting, frame_ms) {
            Ok(id) => {
                // Drawn again when the check's answer is back; laid out again when what the
                // status line says of the frame changed (it was laid out before the draw).
                if v.renderer.checking() || v.renderer.substitutions() != shown || v.building {
                    ui.ctx().request_repaint();
                }
                let response = ui.add(
                    egui::Image::new((id, rect.size()))
                        .fit_to_exact_size(rect.size())
                        .sense(egui::Sense::click_and_drag()),
                );
                let gesture = camera::Gesture::from_response(ui, &response);
                let home = self.scene.home_camera(self.mesh_file.as_deref());
                if gesture.apply(&mut self.scene, rect.height(), home) {
                    ui.ctx().request_repaint();
                }
                if let Some(hook) = self.shown_hook.take() {
                    if v.draws > drawn_before || v.draws == 0 {
                        // Drawn this frame: report next frame, when it is on screen.
                        self.shown_hook = Some(hook);
                        ui.ctx().request_repaint();
                    } else {
                        let window = ui.ctx().input(|i| i.viewport().inner_rect).map(|r| {
                            [
                                (r.min.x * ppp).round() as i32,
                                (r.min.y * ppp).round() as i32,
                            ]
                        });
                        hook(&Shown {
                            window,
                            viewport: [
                                (rect.min.x * ppp).round() as u32,
                                (rect.min.y * ppp).round() as u32,
                                px[0],
                                px[1],
                            ],
                            pixels_per_point: ppp,
                            scene: self.scene.clone(),
                        });
                    }
                }
            }
            Err(e) => {
                ui.colored_label(ui.visuals().error_fg_color, e.to_string());
            }
        }
    }

    /// Whether the picture shown stands while the next frame's pipelines are built (see
    /// `Viewport::building`).
    pub fn building_pipelines(&self) -> bool {
        self.viewport.as_ref().is_some_and(|v| v.building)
    }

    /// What the last frame was drawn with instead of what the scene asks, and why (empty:
    /// as asked).
    pub fn substitutions(&self) -> Vec<String> {
        self.viewport.as_ref().map_or(Vec::new(), |v| {
            v.renderer
                .substitutions()
                .iter()
                .map(|s| s.to_string())
                .collect()
        })
    }

    /// Lines of the editor's text that have errors.
    fn error_lines(&self) -> BTreeSet<u32> {
        if self.reload.errors_text() != self.editor.text {
            return BTreeSet::new();
        }
        self.reload.errors().iter().map(|d| d.line).collect()
    }
}

impl eframe::App for PunosApp {
    fn logic(&mut self, ctx: &egui::Context, _frame: &mut eframe::Frame) {
        self.poll_source();
        let now = ctx.input(|i| i.time);
        match self.editor.due(now) {
            (Some(text), _) => self.apply_text(&text, Origin::Editor),
            (None, Some(wait)) => ctx.request_repaint_after(Duration::from_secs_f64(wait)),
            (None, None) => {}
        }
        #[cfg(not(target_arch = "wasm32"))]
        for message in self.writes.poll() {
            self.note(message);
        }
        self.handle_input();
        self.open_inbox();
        self.step_bake(ctx);
        #[cfg(target_arch = "wasm32")]
        {
            self.step_screenshot();
            self.keep_unsaved();
        }
        #[cfg(not(target_arch = "wasm32"))]
        self.poll_tangents();
    }

    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let started = Instant::now();
        egui::Panel::top("top").show(ui, |ui| self.top_bar(ui));
        egui::Panel::bottom("status").show(ui, |ui| self.bottom_panel(ui));
        egui::Panel::left("controls")
            .resizable(true)
            .default_size(330.0)
            .show(ui, |ui| self.side_panel(ui));
        if self.show_editor {
            let lines = self.error_lines();
            // Wide enough for the weave file's lines, leaving the picture most of a small
            // window.
            let width = (ui.available_width() * 0.4).clamp(320.0, 560.0);
            let action = egui::Panel::right("editor")
                .resizable(true)
                .default_size(width)
                .show(ui, |ui| {
                    let label = self.source.label();
                    self.editor.show(ui, &lines, &label, self.reload.library())
                })
                .inner;
            match action {
                Some(editor::Action::Save) => self.save_editor(),
                Some(editor::Action::SaveOver) => self.save_editor_over(),
                Some(editor::Action::TakeDisk) => {
                    if let Some(text) = self.editor.take_disk() {
                        self.apply_text(&text, Origin::File);
                    }
                }
                None => {}
            }
        }
        egui::CentralPanel::no_frame().show(ui, |ui| self.central(ui));
        self.ui_cpu = Some(started.elapsed());
    }
}
