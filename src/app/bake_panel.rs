//! The Bake panel: the loaded weave's material maps from the window (into a folder beside the
//! screenshots) or from the web page (one zip, downloaded), made as `punos bake` makes them.

use super::PunosApp;
use crate::bake::{self, maps::NormalConvention, BakeOptions, MapBake};
use web_time::Instant;

/// A bake under way in the app, and when it started.
pub struct Baking {
    job: MapBake,
    started: Instant,
}

impl PunosApp {
    /// The top bar's Bake button (its options are in the side panel's Bake section).
    pub(super) fn bake_button(&mut self, ui: &mut egui::Ui) {
        let target = if cfg!(target_arch = "wasm32") {
            "downloads a zip"
        } else {
            "writes a folder in screenshots/"
        };
        let button = egui::Button::new("Bake");
        let hover = format!(
            "{0}x{0} material maps of the weave: {target}",
            self.bake.size
        );
        if ui
            .add_enabled(self.baking.is_none(), button)
            .on_hover_text(hover)
            .clicked()
        {
            self.start_bake();
        }
    }

    pub(super) fn bake_ui(&mut self, ui: &mut egui::Ui) {
        ui.heading("Bake material maps");
        let o = &mut self.bake;
        egui::ComboBox::from_label("size")
            .selected_text(format!("{0} x {0}", o.size))
            .show_ui(ui, |ui| {
                for size in [256, 512, 1024, 2048, 4096, 8192] {
                    ui.selectable_value(&mut o.size, size, format!("{size} x {size}"));
                }
            });
        ui.horizontal(|ui| {
            let r = ui.label("repeats a side");
            ui.add(egui::DragValue::new(&mut o.repeats).range(bake::REPEATS))
                .labelled_by(r.id);
        });
        ui.horizontal(|ui| {
            ui.label("normal map");
            ui.selectable_value(
                &mut o.normal,
                NormalConvention::Gl,
                "OpenGL (glTF, Blender)",
            );
            ui.selectable_value(&mut o.normal, NormalConvention::Dx, "DirectX");
        });
        ui.checkbox(&mut o.gltf, "glTF material (plane and sphere)");
        let depth_16 = o.depth == 16;
        let mut sixteen = depth_16;
        ui.checkbox(&mut sixteen, "16-bit normal and height");
        o.depth = if sixteen { 16 } else { 8 };
        if let Some(b) = &self.baking {
            let (done, all) = b.job.progress();
            ui.add(egui::ProgressBar::new(done as f32 / all.max(1) as f32).text("baking"));
        }
        ui.small(
            "Bake (top bar) writes them. Every map tiles and carries the scene: `punos render \
             --from basecolor.png`.",
        );
    }

    /// Starts baking the scene's maps with the panel's options; frames keep drawing while
    /// the GPU bakes them tile by tile ([`PunosApp::step_bake`]).
    fn start_bake(&mut self) {
        let options = self.bake;
        let shader = self.reload.good().clone();
        let Some(v) = &mut self.viewport else {
            return;
        };
        match MapBake::start(&mut v.renderer, &shader, &self.scene, &options) {
            Ok(job) => {
                self.baking = Some(Baking {
                    job,
                    started: Instant::now(),
                })
            }
            Err(e) => self.note(format!("not baked: {e}")),
        }
    }

    /// Takes what the GPU has back of a bake under way; once done, hands the set on: to a
    /// folder (native), as a download (web).
    pub(super) fn step_bake(&mut self, ctx: &egui::Context) {
        let (Some(baking), Some(v)) = (&mut self.baking, &self.viewport) else {
            return;
        };
        ctx.request_repaint();
        let set = match baking.job.step(&v.renderer, false) {
            Ok(None) => return,
            Ok(Some(set)) => set,
            Err(e) => {
                self.baking = None;
                return self.note(format!("not baked: {e}"));
            }
        };
        let seconds = baking.started.elapsed().as_secs_f64();
        let size = self.bake.size;
        self.baking = None;
        #[cfg(not(target_arch = "wasm32"))]
        {
            self.writes.bake(set);
            self.note(format!(
                "baked {size}x{size} maps in {seconds:.1} s; writing them"
            ));
        }
        #[cfg(target_arch = "wasm32")]
        self.note(
            match super::web_page::download("punos-maps.zip", "application/zip", &set.zip()) {
                Ok(()) => format!("baked {size}x{size} maps in {seconds:.1} s: punos-maps.zip"),
                Err(e) => format!("baked, but the download failed: {e}"),
            },
        );
    }
}

/// The panel's options, as `punos bake` takes them.
pub fn default_options() -> BakeOptions {
    BakeOptions {
        size: 1024,
        ..BakeOptions::default()
    }
}
