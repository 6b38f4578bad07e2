//! The in-app shader editor: the source with error lines marked, edits applied live after a
//! short pause in typing, Save through the shader source; and the renderer's library files
//! beside it, to read (they change on disk, and punos follows them there).

use crate::shader::SourceFile;
use std::collections::BTreeSet;

/// Typing pause after which an edit is compiled and, if good, drawn.
pub const LIVE_DELAY_S: f64 = 0.3;

#[derive(Default)]
pub struct Editor {
    pub text: String,
    /// The text as last read from or written to the source.
    pub disk: String,
    /// egui time of the last edit not applied yet.
    edited_at: Option<f64>,
    /// The file changed while the editor held unsaved edits; the edits win until the user
    /// decides.
    pub conflict: Option<String>,
    pub saving: bool,
    /// The library file shown instead of the weave file, by its place in the library.
    pub viewing: Option<usize>,
}

#[derive(Debug, PartialEq, Eq)]
pub enum Action {
    Save,
    /// Save the editor's text over a version of the file it has not shown.
    SaveOver,
    TakeDisk,
}

impl Editor {
    pub fn dirty(&self) -> bool {
        self.text != self.disk
    }

    /// New text from the source. Returns true when the editor now shows it (it had no
    /// unsaved edits); otherwise the text is kept as a conflict.
    pub fn file_changed(&mut self, text: &str) -> bool {
        if self.dirty() && !self.disk.is_empty() {
            self.conflict = Some(text.to_string());
            return false;
        }
        self.text = text.to_string();
        self.disk = text.to_string();
        self.edited_at = None;
        self.conflict = None;
        true
    }

    /// Drops the editor's edits for the file's version.
    pub fn take_disk(&mut self) -> Option<String> {
        let text = self.conflict.take()?;
        self.text = text.clone();
        self.disk = text.clone();
        self.edited_at = None;
        Some(text)
    }

    pub fn mark_edited(&mut self, now: f64) {
        self.edited_at = Some(now);
    }

    pub fn saved(&mut self, text: &str) {
        self.disk = text.to_string();
        self.saving = false;
        self.conflict = None;
    }

    /// The text to apply once typing paused long enough; None while waiting, with the time
    /// left so the caller can ask for a repaint then.
    pub fn due(&mut self, now: f64) -> (Option<String>, Option<f64>) {
        match self.edited_at {
            Some(at) if now - at >= LIVE_DELAY_S => {
                self.edited_at = None;
                (Some(self.text.clone()), None)
            }
            Some(at) => (None, Some(LIVE_DELAY_S - (now - at))),
            None => (None, None),
        }
    }

    /// The editor; `label` names the weave file, `library` is what it is composed with.
    pub fn show(
        &mut self,
        ui: &mut egui::Ui,
        error_lines: &BTreeSet<u32>,
        label: &str,
        library: &[SourceFile],
    ) -> Option<Action> {
        let mut action = None;
        if self.viewing.is_some_and(|i| i >= library.len()) {
            self.viewing = None;
        }
        let shown = |v: Option<usize>| v.map_or(label, |i| library[i].name.as_str());
        egui::ComboBox::from_id_salt("editor-file")
            .selected_text(shown(self.viewing))
            .width(ui.available_width() - 8.0)
            .show_ui(ui, |ui| {
                ui.selectable_value(&mut self.viewing, None, label);
                for i in 0..library.len() {
                    ui.selectable_value(&mut self.viewing, Some(i), shown(Some(i)));
                }
            });
        if let Some(i) = self.viewing {
            ui.label("The renderer's library, read-only here: punos follows edits of it on disk.");
            egui::ScrollArea::both()
                .id_salt("library-view")
                .show(ui, |ui| {
                    egui::TextEdit::multiline(&mut library[i].text.as_str())
                        .id_salt("library-text")
                        .code_editor()
                        .desired_width(f32::INFINITY)
                        .desired_rows(40)
                        .show(ui)
                });
            return None;
        }
        ui.horizontal(|ui| {
            let save = ui.add_enabled(
                self.dirty() && !self.saving,
                egui::Button::new(if self.saving { "Saving..." } else { "Save" }),
            );
            if save.on_hover_text("Ctrl+S").clicked() {
                action = Some(Action::Save);
            }
            if self.dirty() {
                ui.label("unsaved edits");
            }
        });
        if let Some(_theirs) = &self.conflict {
            ui.horizontal(|ui| {
                ui.colored_label(ui.visuals().warn_fg_color, "The file changed on disk.");
                if ui.button("Load it (drop my edits)").clicked() {
                    action = Some(Action::TakeDisk);
                }
                let over = ui.add_enabled(!self.saving, egui::Button::new("Save mine over it"));
                if over
                    .on_hover_text("the file's version is kept as FILE.bak")
                    .clicked()
                {
                    action = Some(Action::SaveOver);
                }
            });
        }
        let warn = ui.visuals().error_fg_color.gamma_multiply(0.35);
        let mut layouter = |ui: &egui::Ui, buf: &dyn egui::TextBuffer, _wrap: f32| {
            let font = egui::TextStyle::Monospace.resolve(ui.style());
            let colour = ui.visuals().text_color();
            let mut job = egui::text::LayoutJob::default();
            for (i, line) in buf.as_str().split_inclusive('\n').enumerate() {
                let mut format = egui::TextFormat::simple(font.clone(), colour);
                if error_lines.contains(&(i as u32 + 1)) {
                    format.background = warn;
                }
                job.append(line, 0.0, format);
            }
            // Lines are not wrapped, so that each stays beside its number (the area scrolls).
            job.wrap.max_width = f32::INFINITY;
            ui.fonts_mut(|f| f.layout_job(job))
        };
        // The line numbers errors are given by, in a gutter beside the text.
        let lines =
            self.text.split_inclusive('\n').count().max(1) + usize::from(self.text.ends_with('\n'));
        let gutter: String = (1..=lines).map(|n| format!("{n:>4}\n")).collect();
        let output = egui::ScrollArea::both()
            .id_salt("shader-editor")
            .show(ui, |ui| {
                ui.horizontal_top(|ui| {
                    let margin = egui::Margin::symmetric(4, 2);
                    egui::Frame::new().inner_margin(margin).show(ui, |ui| {
                        ui.add(
                            egui::Label::new(
                                egui::RichText::new(gutter.trim_end()).monospace().weak(),
                            )
                            .selectable(false),
                        );
                    });
                    egui::TextEdit::multiline(&mut self.text)
                        .id_salt("shader-text")
                        .code_editor()
                        .margin(margin)
                        .desired_width(f32::INFINITY)
                        .desired_rows(40)
                        .layouter(&mut layouter)
                        .show(ui)
                })
                .inner
            })
            .inner;
        if output.response.changed() {
            self.mark_edited(ui.input(|i| i.time));
        }
        if ui.input_mut(|i| i.consume_key(egui::Modifiers::COMMAND, egui::Key::S)) && self.dirty() {
            action = Some(Action::Save);
        }
        action
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn live_apply_waits_for_a_pause() {
        let mut e = Editor::default();
        assert!(e.file_changed("a"));
        e.text = "ab".into();
        e.edited_at = Some(10.0);
        let (none, wait) = e.due(10.1);
        assert!(none.is_none());
        assert!((wait.unwrap() - 0.2).abs() < 1e-9);
        assert_eq!(e.due(10.31).0.as_deref(), Some("ab"));
        assert_eq!(e.due(11.0), (None, None));
    }

    #[test]
    fn unsaved_edits_are_not_overwritten_by_the_file() {
        let mut e = Editor::default();
        e.file_changed("v1");
        e.text = "mine".into();
        assert!(!e.file_changed("v2"));
        assert_eq!(e.text, "mine");
        assert_eq!(e.take_disk().as_deref(), Some("v2"));
        assert_eq!(e.text, "v2");
        assert!(!e.dirty());
        e.text = "v3".into();
        e.saved("v3");
        assert!(!e.dirty());
    }
}
