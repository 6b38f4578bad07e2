//! The panels around the viewport: the top bar, the side panel of controls with its
//! sections (effects and their costs, weaves, presets, screenshots, accuracy), and the status
//! panel at the bottom.

use super::{controls, PunosApp};
use crate::source::reload::Status;
use std::collections::BTreeMap;
use web_time::Duration;

// The preset file and the turntable are native only.
#[cfg(not(target_arch = "wasm32"))]
use super::{native, TURNTABLE_FRAMES};
#[cfg(not(target_arch = "wasm32"))]
use crate::scene_file;

impl PunosApp {
    /// The shipped weaves: one click puts a weave's file into the editor, as an edit of the
    /// weave file (drawn at once; Save writes it there), so a shipped weave and the user's
    /// own edits take one path.
    fn patterns_ui(&mut self, ui: &mut egui::Ui) {
        let mut chosen = None;
        ui.horizontal_wrapped(|ui| {
            ui.label("Pattern:");
            for p in &crate::PATTERNS {
                let current = self.reload.good().user_source == p.source;
                if ui
                    .selectable_label(current, p.name)
                    .on_hover_text(p.path)
                    .clicked()
                {
                    chosen = Some(p);
                }
            }
        });
        if let Some(p) = chosen {
            self.select_pattern(p);
        }
    }

    pub(super) fn top_bar(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            ui.strong("punos");
            ui.separator();
            self.mesh_menu(ui);
            ui.separator();
            ui.toggle_value(&mut self.show_editor, "Shader editor");
            if ui.button("Screenshot").on_hover_text("F12").clicked() {
                self.take_screenshot();
            }
            #[cfg(not(target_arch = "wasm32"))]
            if ui
                .button("Turntable")
                .on_hover_text(format!(
                    "{TURNTABLE_FRAMES} frames around the target at the screenshot's size"
                ))
                .clicked()
            {
                self.take_turntable();
            }
            self.bake_button(ui);
            ui.separator();
            match self.reload.status() {
                Status::Current => ui.label(format!("{} ok", self.source.label())),
                Status::Broken => ui.colored_label(
                    ui.visuals().error_fg_color,
                    format!(
                        "{}: {} error(s), the last good shader is drawing",
                        self.source.label(),
                        self.reload.errors().len()
                    ),
                ),
            };
        });
    }

    pub(super) fn side_panel(&mut self, ui: &mut egui::Ui) {
        egui::ScrollArea::vertical().show(ui, |ui| {
            ui.heading("View");
            ui.add(
                egui::Slider::new(&mut self.scene.light.azimuth, 0.0..=360.0).text("Light azimuth"),
            );
            ui.add(
                egui::Slider::new(&mut self.scene.light.elevation, -90.0..=90.0)
                    .text("Light elevation"),
            );
            ui.add(
                egui::Slider::new(&mut self.scene.light.intensity, 0.0..=4.0)
                    .text("Light intensity"),
            );
            ui.add(
                egui::Slider::new(&mut self.scene.camera.fov, 10.0..=120.0).text("Field of view"),
            );
            if ui
                .button("Reset camera")
                .on_hover_text("or double-click the view")
                .clicked()
            {
                self.scene.camera = self.scene.home_camera(self.mesh_file.as_deref());
            }
            if let Some(mesh) = self
                .mesh_file
                .clone()
                .filter(|_| self.scene.mesh.builtin().is_none())
            {
                let mut size = self.scene.uv_size.unwrap_or(mesh.uv_unit);
                let own = mesh.uv_unit;
                if ui
                    .add(
                        egui::Slider::new(&mut size, own / 16.0..=own * 16.0)
                            .logarithmic(true)
                            .text("UV size"),
                    )
                    .on_hover_text(format!(
                        "pattern units per UV unit (the weave's texel density); the mesh's own \
                         is {own:.4}, which keeps the weave the size it has on the built-in meshes"
                    ))
                    .changed()
                {
                    self.scene.uv_size = Some(size);
                }
                if self.scene.uv_size.is_some() && ui.small_button("mesh's own UV size").clicked() {
                    self.scene.uv_size = None;
                }
            }
            ui.small("drag: rotate · right/shift-drag: pan · wheel: zoom · ctrl-drag: light");
            ui.separator();
            let layout = self.reload.good().layout.clone();
            ui.heading("Effects");
            let costs = self.effect_cost_labels();
            controls::show_effects(ui, &layout, &mut self.scene, &costs, &mut self.param_notes);
            #[cfg(not(target_arch = "wasm32"))]
            self.effect_costs_ui(ui);
            ui.separator();
            ui.heading("Weave");
            self.patterns_ui(ui);
            controls::show(ui, &layout, &mut self.scene, &mut self.param_notes);
            if ui.button("Defaults").clicked() {
                self.scene.params.clear();
                self.scene.effects.clear();
                self.param_notes.clear();
            }
            ui.separator();
            self.presets_ui(ui);
            ui.separator();
            self.screenshot_ui(ui);
            ui.separator();
            self.bake_ui(ui);
            #[cfg(not(target_arch = "wasm32"))]
            {
                ui.separator();
                self.accuracy_ui(ui);
            }
        });
    }

    /// Each effect's cost label: measured for this very scene, or marked as older.
    fn effect_cost_labels(&self) -> BTreeMap<String, String> {
        #[cfg(not(target_arch = "wasm32"))]
        if let Some((scene, costs)) = &self.effect_costs {
            let stale = if scene == &self.scene {
                ""
            } else {
                " (earlier)"
            };
            return costs
                .iter()
                .map(|c| {
                    let d = c.with_ms - c.without_ms;
                    (
                        c.effect.clone(),
                        format!("{d:+.2} ms ({:+.0} %){stale}", 100.0 * d / c.without_ms),
                    )
                })
                .collect();
        }
        BTreeMap::new()
    }

    /// Measures what each effect that is on costs in the scene as it is.
    #[cfg(not(target_arch = "wasm32"))]
    fn effect_costs_ui(&mut self, ui: &mut egui::Ui) {
        const SIZE: [u32; 2] = [320, 240];
        let pipelines = self
            .viewport
            .as_ref()
            .map_or(0, |v| v.renderer.pipelines_built());
        ui.small(format!(
            "Each effect is compiled in or out. Pipelines built so far: {pipelines} (a set seen before is reused)."
        ));
        if ui
            .button("Measure effect costs")
            .on_hover_text(
                "frame time with each effect as it is against the same frame without it, 320x240",
            )
            .clicked()
        {
            if let Some(v) = &mut self.viewport {
                match crate::measure::effects::effect_costs(
                    &mut v.renderer,
                    &self.scene,
                    SIZE[0],
                    SIZE[1],
                    5,
                ) {
                    Ok(costs) => self.effect_costs = Some((self.scene.clone(), costs)),
                    Err(e) => self.note(format!("effect costs: {e}")),
                }
            }
        }
    }

    /// This setting's cost, and on request its error against the reference (the pattern
    /// 16x16 supersampled) with a heat map of where it differs.
    #[cfg(not(target_arch = "wasm32"))]
    fn accuracy_ui(&mut self, ui: &mut egui::Ui) {
        const SIZE: [u32; 2] = [320, 240];
        ui.heading("Accuracy");
        let cost = self.viewport.as_ref().and_then(|v| v.last_gpu_ms);
        ui.label(match cost {
            Some(ms) => format!("cost: GPU weave pass {ms:.2} ms at the viewport's size"),
            None => "cost: no GPU timestamps on this adapter (see the status line)".into(),
        });
        if ui
            .button("Measure error against the reference")
            .on_hover_text(crate::measure::error::REFERENCE)
            .clicked()
        {
            if let Some(v) = &mut self.viewport {
                match crate::measure::error::error_against_reference(
                    &mut v.renderer,
                    &self.scene,
                    SIZE[0],
                    SIZE[1],
                ) {
                    Ok(c) => {
                        let heat = crate::measure::compare::heatmap(&c.image, &c.reference);
                        let image = egui::ColorImage::from_rgba_unmultiplied(
                            [heat.width() as usize, heat.height() as usize],
                            heat.as_raw(),
                        );
                        let texture =
                            ui.ctx()
                                .load_texture("accuracy-heatmap", image, Default::default());
                        self.accuracy = Some((self.scene.clone(), c.error, texture));
                    }
                    Err(e) => self.note(format!("accuracy: {e}")),
                }
            }
        }
        if let Some((scene, error, texture)) = &self.accuracy {
            let stale = if *scene == self.scene {
                ""
            } else {
                " (for an earlier setting)"
            };
            ui.label(format!(
                "1 - SSIM {:.4} · RMSE {:.4}{stale}",
                error.dssim, error.rmse
            ));
            ui.add(egui::Image::new((
                texture.id(),
                egui::vec2(SIZE[0] as f32, SIZE[1] as f32) * 0.75,
            )))
            .on_hover_text("error heat map: where this setting differs from the reference");
        }
    }

    fn presets_ui(&mut self, ui: &mut egui::Ui) {
        ui.heading("Presets");
        let mut load = None;
        ui.horizontal_wrapped(|ui| {
            for (name, text) in &self.presets {
                if ui.button(name).clicked() {
                    load = Some((name.clone(), text.clone()));
                }
            }
        });
        if let Some((name, text)) = load {
            self.load_preset(&name, &text);
        }
        #[cfg(not(target_arch = "wasm32"))]
        ui.horizontal(|ui| {
            ui.add(
                egui::TextEdit::singleline(&mut self.preset_name)
                    .hint_text("name")
                    .desired_width(120.0),
            );
            if ui.button("Save preset").clicked() {
                let text = scene_file::to_toml(&self.scene.known_to(&self.reload.good().layout));
                match native::save_preset(&self.preset_name, &text) {
                    Ok(path) => {
                        self.presets.retain(|(n, _)| *n != self.preset_name);
                        self.presets.push((self.preset_name.clone(), text));
                        self.note(format!("saved {}", path.display()));
                    }
                    Err(e) => self.note(format!("preset not saved: {e}")),
                }
            }
        });
    }

    fn screenshot_ui(&mut self, ui: &mut egui::Ui) {
        ui.heading("Screenshot");
        ui.checkbox(&mut self.shot.at_viewport_size, "at the viewport's size");
        // Beyond one texture the renderer draws in tiles.
        let max = crate::gpu::MAX_PICTURE_SIDE;
        ui.add_enabled_ui(!self.shot.at_viewport_size, |ui| {
            ui.horizontal(|ui| {
                let w = ui.label("width");
                ui.add(egui::DragValue::new(&mut self.shot.width).range(1..=max))
                    .labelled_by(w.id);
                let h = ui.label("height");
                ui.add(egui::DragValue::new(&mut self.shot.height).range(1..=max))
                    .labelled_by(h.id);
                ui.label(format!("(up to {max})"));
            });
        });
        ui.small("The PNG carries the scene: drop it on the window or run `punos render --from`.");
    }

    pub(super) fn bottom_panel(&mut self, ui: &mut egui::Ui) {
        if let Some(problem) = &self.source_problem {
            ui.colored_label(ui.visuals().warn_fg_color, problem);
        }
        if !self.reload.errors().is_empty() {
            ui.colored_label(
                ui.visuals().error_fg_color,
                "Shader errors (the last good shader keeps drawing):",
            );
            egui::ScrollArea::vertical()
                .max_height(260.0)
                .id_salt("errors")
                .show(ui, |ui| {
                    for d in self.reload.errors() {
                        let r = ui.add(
                            egui::Label::new(egui::RichText::new(d.to_string()).monospace())
                                .sense(egui::Sense::click()),
                        );
                        if r.on_hover_text("show in the editor").clicked() {
                            self.show_editor = true;
                        }
                        if !d.snippet.is_empty() {
                            ui.label(egui::RichText::new(&d.snippet).monospace());
                        }
                    }
                });
        }
        if let Some(v) = &self.viewport {
            for s in v.renderer.substitutions() {
                ui.colored_label(ui.visuals().warn_fg_color, s.to_string());
            }
        }
        ui.horizontal_wrapped(|ui| {
            self.frame_cost_ui(ui);
            if let Some(last) = self.messages.last() {
                ui.separator();
                ui.label(last).on_hover_text(self.messages.join("\n"));
            }
        });
    }

    /// Frame cost: the weave pass's GPU time from timestamp queries where the adapter has
    /// them, and CPU clock times, each labelled as what it is.
    fn frame_cost_ui(&self, ui: &mut egui::Ui) {
        let ms = |d: Option<Duration>| {
            d.map_or("-".into(), |d| format!("{:.2} ms", d.as_secs_f64() * 1e3))
        };
        let draw = self.viewport.as_ref().and_then(|v| v.last_cpu);
        let gpu = match self.viewport.as_ref().and_then(|v| v.last_gpu_ms) {
            Some(g) => format!("GPU weave pass {g:.2} ms (timestamp queries) · "),
            None => "GPU time: no timestamp queries on this adapter · ".into(),
        };
        let scale = match self.viewport.as_ref() {
            Some(v) if v.previewing => format!(
                "preview {}x{} ({:.0} %) while you interact",
                v.drawn_size[0],
                v.drawn_size[1],
                100.0 * v.drawn_size[0] as f32 / self.viewport_px[0].max(1) as f32
            ),
            Some(v) => {
                let s = v.preview_scale(self.viewport_px);
                if s < 1.0 {
                    format!("full resolution (previews at {:.0} %)", 100.0 * s)
                } else {
                    "full resolution".into()
                }
            }
            None => String::new(),
        };
        ui.label(format!(
            "{gpu}CPU time: UI {} · viewport draw {} · last reload {} (naga {}, overlapped) · {}x{} {scale} · draws {}",
            ms(self.ui_cpu),
            ms(draw),
            ms(self.last_reload),
            ms(self.reload.compile_time()),
            self.viewport_px[0],
            self.viewport_px[1],
            self.draws(),
        ))
        .on_hover_text(self.viewport.as_ref().map_or("no adapter".into(), |v| {
            crate::gpu::describe_adapter(&v.adapter_info())
        }));
    }
}
