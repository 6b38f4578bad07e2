//! Controls generated from the shader's reflected `Params` layout: one per field, of the
//! kind its type and `// @ui` annotation ask for. Values go into the scene only through
//! `Scene::set_param`.

use crate::scene::Scene;
use crate::shader::{ParamField, ParamKind, ParamLayout, ParamValue};
use std::collections::BTreeMap;

/// The widget a field gets.
#[derive(Clone, Debug, PartialEq)]
pub enum Widget {
    Slider {
        lo: f32,
        hi: f32,
        log: bool,
        /// `step=S` of the annotation; None: continuous.
        step: Option<f32>,
    },
    /// A float without a documented range, or an integer.
    Number {
        integer: bool,
    },
    Checkbox,
    ComboBox {
        options: Vec<String>,
    },
    ColorPicker,
    Vector {
        len: usize,
    },
}

/// One generated control: what it edits (name and uniform offset) and how.
#[derive(Clone, Debug, PartialEq)]
pub struct Control {
    pub name: String,
    pub label: String,
    pub offset: u32,
    pub widget: Widget,
}

pub fn controls(layout: &ParamLayout) -> Vec<Control> {
    layout.fields.iter().map(control).collect()
}

fn control(field: &ParamField) -> Control {
    let widget = match &field.kind {
        ParamKind::Float {
            range: Some((lo, hi)),
            log,
            step,
            ..
        } => Widget::Slider {
            lo: *lo,
            hi: *hi,
            // A log slider needs a positive lower end.
            log: *log && *lo > 0.0,
            step: *step,
        },
        ParamKind::Float { range: None, .. } => Widget::Number { integer: false },
        ParamKind::Integer { .. } => Widget::Number { integer: true },
        ParamKind::Toggle { .. } => Widget::Checkbox,
        ParamKind::Choice { options, .. } => Widget::ComboBox {
            options: options.clone(),
        },
        ParamKind::Color { .. } => Widget::ColorPicker,
        ParamKind::Vector { default } => Widget::Vector { len: default.len() },
    };
    Control {
        name: field.name.clone(),
        label: field.label.clone(),
        offset: field.offset,
        widget,
    }
}

/// A value typed outside a slider's range is clamped into it; the note says so.
pub fn clamp_typed(value: f64, lo: f32, hi: f32) -> (f64, Option<String>) {
    let (lo, hi) = (lo as f64, hi as f64);
    if value.is_nan() {
        return (lo, Some(format!("not a number; set to {lo}")));
    }
    if value < lo {
        (lo, Some(format!("{value} is below {lo}; clamped to {lo}")))
    } else if value > hi {
        (hi, Some(format!("{value} is above {hi}; clamped to {hi}")))
    } else {
        (value, None)
    }
}

/// Shows the control of every parameter whose effect is on. `notes` holds a message per parameter (clamps, refusals) shown under its control
/// until the next good edit.
pub fn show(
    ui: &mut egui::Ui,
    layout: &ParamLayout,
    scene: &mut Scene,
    notes: &mut BTreeMap<String, String>,
) {
    for field in &layout.fields {
        if !layout.field_active(field, &scene.effects) {
            continue;
        }
        let c = control(field);
        let current = layout
            .value(&scene.params, &c.name)
            .expect("the control comes from this layout");
        let (new, note) = edit(ui, &c, &current);
        let set = new.filter(|v| *v != current).map(|value| {
            scene
                .set_param(layout, &c.name, &value)
                .map_err(|e| e.reason)
        });
        settle_note(notes, &c.name, note, set);
        show_note(ui, notes, &c.name);
    }
}

/// The note under control `name` after a frame: the edit's own (a clamp) where it made one,
/// the refusal where the value it made was refused; a good change with no note of its own
/// clears an earlier one, and no change keeps it.
fn settle_note(
    notes: &mut BTreeMap<String, String>,
    name: &str,
    edit_note: Option<String>,
    set: Option<Result<(), String>>,
) {
    let note = match set {
        Some(Err(reason)) => Some(reason),
        Some(Ok(())) => edit_note,
        None => edit_note.or_else(|| notes.get(name).cloned()),
    };
    match note {
        Some(note) => notes.insert(name.to_string(), note),
        None => notes.remove(name),
    };
}

/// The note kept for control `name`, if any, under it.
fn show_note(ui: &mut egui::Ui, notes: &BTreeMap<String, String>, name: &str) {
    if let Some(note) = notes.get(name) {
        ui.colored_label(ui.visuals().warn_fg_color, format!("  {note}"));
    }
}

/// One switch or choice per effect, with what it costs where `costs` has a figure for it
/// (milliseconds with the effect as it is against without it). A refused change leaves its
/// reason in `notes`, shown under the control until the next good change.
pub fn show_effects(
    ui: &mut egui::Ui,
    layout: &ParamLayout,
    scene: &mut Scene,
    costs: &BTreeMap<String, String>,
    notes: &mut BTreeMap<String, String>,
) {
    for e in &layout.effects {
        let c = control(&e.field);
        let current = layout
            .effect_value(&scene.effects, &c.name)
            .expect("the control comes from this layout");
        let new = ui
            .horizontal(|ui| {
                let (new, _) = edit(ui, &c, &current);
                if let Some(cost) = costs.get(&c.name) {
                    ui.weak(cost);
                }
                new
            })
            .inner;
        if let Some(value) = new.filter(|v| *v != current) {
            match scene.set_effect(layout, &c.name, &value) {
                Ok(()) => {
                    notes.remove(&c.name);
                }
                Err(e) => {
                    notes.insert(c.name.clone(), e.reason);
                }
            }
        }
        show_note(ui, notes, &c.name);
    }
}

/// One control; returns the value the user made (if any) and a note.
fn edit(
    ui: &mut egui::Ui,
    c: &Control,
    current: &ParamValue,
) -> (Option<ParamValue>, Option<String>) {
    match &c.widget {
        Widget::Slider { lo, hi, log, step } => {
            edit_slider(ui, &c.label, number(current), (*lo, *hi), *log, *step)
        }
        Widget::Number { integer } => (edit_number(ui, &c.label, number(current), *integer), None),
        Widget::Checkbox => {
            let mut on = matches!(current, ParamValue::Bool(true));
            let response = ui.checkbox(&mut on, &c.label);
            (response.changed().then_some(ParamValue::Bool(on)), None)
        }
        Widget::ComboBox { options } => (edit_choice(ui, c, current, options), None),
        Widget::ColorPicker => (edit_colour(ui, &c.label, current), None),
        Widget::Vector { len } => (edit_vector(ui, &c.label, current, *len), None),
    }
}

fn number(v: &ParamValue) -> f64 {
    match v {
        ParamValue::Number(n) => *n,
        _ => 0.0,
    }
}

/// A slider; a typed value outside `lo..hi` is clamped, with a note saying so.
fn edit_slider(
    ui: &mut egui::Ui,
    label: &str,
    mut v: f64,
    (lo, hi): (f32, f32),
    log: bool,
    step: Option<f32>,
) -> (Option<ParamValue>, Option<String>) {
    let response = ui.add(
        egui::Slider::new(&mut v, lo as f64..=hi as f64)
            .logarithmic(log)
            .step_by(step.map_or(0.0, f64::from))
            // Typed values come through unclamped so the clamp can be reported.
            .clamping(egui::SliderClamping::Never)
            .text(label),
    );
    if response.changed() {
        let (v, note) = clamp_typed(v, lo, hi);
        return (Some(ParamValue::Number(v)), note);
    }
    (None, None)
}

/// A number field without a range (whole numbers for an integer).
fn edit_number(ui: &mut egui::Ui, label: &str, mut v: f64, integer: bool) -> Option<ParamValue> {
    let response = ui
        .horizontal(|ui| {
            let mut drag = egui::DragValue::new(&mut v);
            if integer {
                drag = drag.fixed_decimals(0);
            }
            let r = ui.add(drag);
            let label = ui.label(label);
            r.labelled_by(label.id)
        })
        .inner;
    let v = if integer { v.round() } else { v };
    response.changed().then_some(ParamValue::Number(v))
}

/// A drop-down of the options.
fn edit_choice(
    ui: &mut egui::Ui,
    c: &Control,
    current: &ParamValue,
    options: &[String],
) -> Option<ParamValue> {
    let selected = match current {
        ParamValue::Text(t) => t.clone(),
        _ => options[0].clone(),
    };
    let mut picked = None;
    egui::ComboBox::new(&c.name, &c.label)
        .selected_text(&selected)
        .show_ui(ui, |ui| {
            for o in options {
                if ui.selectable_label(*o == selected, o).clicked() {
                    picked = Some(ParamValue::Text(o.clone()));
                }
            }
        });
    picked
}

/// A colour button; the picked colour is held to 0..1 per channel.
fn edit_colour(ui: &mut egui::Ui, label: &str, current: &ParamValue) -> Option<ParamValue> {
    let mut rgb = [0.0f32; 3];
    if let ParamValue::Vector(v) = current {
        for (dst, src) in rgb.iter_mut().zip(v) {
            *dst = *src as f32;
        }
    }
    let response = ui
        .horizontal(|ui| {
            let r = ui.color_edit_button_rgb(&mut rgb);
            let label = ui.label(label);
            r.labelled_by(label.id)
        })
        .inner;
    let value = ParamValue::Vector(rgb.iter().map(|&c| c.clamp(0.0, 1.0) as f64).collect());
    response.changed().then_some(value)
}

/// One number field per component.
fn edit_vector(
    ui: &mut egui::Ui,
    label: &str,
    current: &ParamValue,
    len: usize,
) -> Option<ParamValue> {
    let mut v = match current {
        ParamValue::Vector(v) => v.clone(),
        _ => vec![0.0; len],
    };
    let mut changed = false;
    ui.horizontal(|ui| {
        let label = ui.label(label);
        for x in v.iter_mut() {
            changed |= ui
                .add(egui::DragValue::new(x).speed(0.01))
                .labelled_by(label.id)
                .changed();
        }
    });
    changed.then_some(ParamValue::Vector(v))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_note_stays_until_a_good_change_of_its_own_control() {
        let mut notes = BTreeMap::new();
        let clamp = || Some("5 is above 2; clamped to 2".to_string());
        // Typed out of range: clamped, and said.
        settle_note(&mut notes, "r", clamp(), Some(Ok(())));
        assert_eq!(notes.get("r"), clamp().as_ref());
        // Frames with no change keep it; a refusal replaces it.
        settle_note(&mut notes, "r", None, None);
        assert_eq!(notes.get("r"), clamp().as_ref());
        settle_note(&mut notes, "r", None, Some(Err("refused".into())));
        assert_eq!(notes.get("r").map(String::as_str), Some("refused"));
        // Dragged to a good value afterwards: the note goes.
        settle_note(&mut notes, "r", None, Some(Ok(())));
        assert!(notes.is_empty());
    }

    #[test]
    fn every_field_gets_its_widget_and_offset() {
        let shader = crate::shader::compile("weave.wgsl", crate::DEFAULT_SHADER).unwrap();
        let cs = controls(&shader.layout);
        assert_eq!(cs.len(), shader.layout.fields.len());
        let by = |n: &str| cs.iter().find(|c| c.name == n).unwrap().clone();
        assert_eq!(
            by("so").widget,
            Widget::Slider {
                lo: 0.001,
                hi: 100000.0,
                log: true,
                step: None
            }
        );
        assert_eq!(by("so").offset, 0);
        assert_eq!(by("warp_color").widget, Widget::ColorPicker);
        assert_eq!(by("warp_color").offset, 16);
        assert!(
            matches!(by("frame_mode").widget, Widget::ComboBox { ref options } if options.len() == 3)
        );
    }

    #[test]
    fn an_added_field_gets_a_control_at_its_offset() {
        let src = crate::DEFAULT_SHADER.replace(
            "    r: f32,\n",
            "    r: f32,\n    // @ui label=\"Fibre sheen\" toggle default=true\n    sheen: u32,\n    // @ui label=\"Tint\" color default=1,0,0\n    tint: vec3<f32>,\n",
        );
        let shader = crate::shader::compile("weave.wgsl", &src).unwrap();
        let cs = controls(&shader.layout);
        let last = cs.iter().find(|c| c.name == "r").unwrap().offset;
        let sheen = cs.iter().find(|c| c.name == "sheen").unwrap();
        assert_eq!((sheen.offset, &sheen.widget), (last + 4, &Widget::Checkbox));
        let tint = cs.iter().find(|c| c.name == "tint").unwrap();
        // vec3 aligns to 16 bytes.
        assert_eq!(tint.offset, (last + 8).next_multiple_of(16));
        assert_eq!(tint.widget, Widget::ColorPicker);
        assert_eq!(tint.label, "Tint");
    }

    #[test]
    fn typed_values_are_clamped_with_a_note() {
        assert_eq!(clamp_typed(5.0, 0.0, 10.0), (5.0, None));
        let (v, note) = clamp_typed(1e9, 0.001, 100000.0);
        assert_eq!(v, 100000.0);
        assert!(note.unwrap().contains("clamped to 100000"));
        let (v, note) = clamp_typed(-3.0, 0.0, 1.0);
        assert_eq!(v, 0.0);
        assert!(note.unwrap().contains("below"));
        assert_eq!(clamp_typed(f64::NAN, 1.0, 2.0).0, 1.0);
    }
}
