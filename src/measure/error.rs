//! The error of a picture against the reference.
//!
//! Reference (per scene): the same scene with the pattern supersampled 16 x 16 inside the
//! shader (256 samples on a grid over each pixel's footprint), reduced phase, analytic
//! normals. Error: 1 - SSIM (image-compare MSSIMSimple, worst of R, G, B) and RMSE of the
//! 8-bit sRGB pictures, as a user sees them.

use super::{compare, MeasureError};
use crate::gpu::{PathDraw, Renderer};
use crate::scene::Scene;
use crate::shader::{ParamError, ParamLayout};
use image::RgbaImage;

/// What the reference is, for reports.
pub const REFERENCE: &str =
    "16x16 pattern supersampling in the shader, reduced phase, analytic normals";
/// How error is measured, for reports.
pub const METRIC: &str =
    "1 - SSIM (image-compare MSSIMSimple, worst of R,G,B) and RMSE of the 8-bit sRGB images";

/// One combination of quality knobs: parameter overrides on top of a scene, and how the
/// renderer draws it (`None`: its own choice for the adapter).
#[derive(Clone, Debug, PartialEq)]
pub struct Setting {
    pub name: String,
    pub values: Vec<(&'static str, &'static str)>,
    pub paths: Option<PathDraw>,
}

impl Setting {
    pub fn new(name: &str, values: &[(&'static str, &'static str)]) -> Self {
        Setting {
            name: name.to_string(),
            values: values.to_vec(),
            paths: None,
        }
    }

    /// This setting drawn as `paths` says.
    pub fn drawn(mut self, paths: PathDraw) -> Self {
        self.paths = Some(paths);
        self
    }

    /// `scene` with this setting's knobs (parameters or effects), each checked against the
    /// shader's layout.
    pub fn apply(&self, scene: &Scene, layout: &ParamLayout) -> Result<Scene, ParamError> {
        let mut out = scene.clone();
        for (name, value) in &self.values {
            out.set_text(layout, name, value)?;
        }
        Ok(out)
    }
}

/// The reference setting.
pub fn reference_setting() -> Setting {
    Setting::new(
        "reference",
        &[
            ("aa_mode", "supersample"),
            ("ss_grid", "16x16"),
            ("normal_mode", "analytic"),
            ("phase_mode", "reduced"),
        ],
    )
}

/// Error of one picture against another.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorFigures {
    /// 1 - SSIM: 0 for identical pictures.
    pub dssim: f64,
    pub rmse: f64,
}

/// The error of `image` against `reference`.
pub fn compare_images(
    image: &RgbaImage,
    reference: &RgbaImage,
) -> Result<ErrorFigures, MeasureError> {
    Ok(ErrorFigures {
        dssim: (1.0 - compare::ssim(image, reference)?).max(0.0),
        rmse: compare::rmse(image, reference)?,
    })
}

/// A setting's picture next to its reference, with the error between them.
pub struct Comparison {
    pub image: RgbaImage,
    pub reference: RgbaImage,
    pub error: ErrorFigures,
}

/// "How far is this scene's setting from the reference?": renders `scene` as it is and with
/// the reference setting at `width` x `height`, and compares them. For the accuracy panel
/// and the benchmark alike.
pub fn error_against_reference(
    renderer: &mut Renderer,
    scene: &Scene,
    width: u32,
    height: u32,
) -> Result<Comparison, MeasureError> {
    let layout = renderer.layout()?;
    let reference_scene = reference_setting().apply(scene, &layout)?;
    let reference = renderer.render_image(&reference_scene, width, height)?;
    let image = renderer.render_image(scene, width, height)?;
    let error = compare_images(&image, &reference)?;
    Ok(Comparison {
        image,
        reference,
        error,
    })
}

/// Pixels whose linear colour is non-finite, or exactly the shader's magenta marker.
pub fn bad_pixels(linear: &[[f32; 4]]) -> usize {
    linear
        .iter()
        .filter(|p| !p.iter().all(|c| c.is_finite()) || p[..3] == [1.0, 0.0, 1.0])
        .count()
}
