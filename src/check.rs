//! The visual regression gate behind `punos check` and the project's own golden tests.
//!
//! A golden is a punos PNG: it carries the scene that drew it and the shader's hash. The gate
//! draws each golden's scene again with the current shader and compares the pictures by
//! SSIM for structure and RMSE for colour ([`crate::measure::compare`], each the worst of R, G, B),
//! against [`MIN_SSIM`] and [`MAX_RMSE`]. A failure leaves a heat map and a
//! golden | now | diff picture, and names what changed among the inputs the scene does not
//! fix itself: the shader, and the defaults it gives to parameters and effects the scene
//! leaves unset. Goldens written here record those resolved inputs (`punos:inputs`), so
//! the change is named value by value; a plain screenshot works as a golden too, with the
//! shader hash as the only record.
//!
//! The numerics gate draws the shader's `check` view over the hard-case grid
//! ([`crate::robustness::hard_cases`]): no pixel may be non-finite or out of range.

use crate::gpu::{RenderError, Renderer};
use crate::measure::compare;
use crate::robustness::{self, HardCase};
use crate::scene::Scene;
use crate::scene_file::{self, SceneFileError, ShotMetadata};
use crate::shader::{CompiledShader, ParamLayout, ParamValue, ParamValues};
use image::RgbaImage;
use punos_files::FileError;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// SSIM below this fails: lavapipe against itself gives 1.0, other drivers about 0.99. SSIM
/// weighs structure: a scale change scores far below it, a colour change may not.
pub const MIN_SSIM: f64 = 0.97;

/// RMSE above this fails (2.5 of 255 levels, root-mean-square): one level of rounding on
/// every pixel is 0.004, while a colour change SSIM misses (the warp's red and green swapped)
/// is 0.014 or more.
pub const MAX_RMSE: f64 = 0.01;

/// What a picture must meet to pass.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Floors {
    /// SSIM at least this (worst channel).
    pub min_ssim: f64,
    /// RMSE at most this (worst channel).
    pub max_rmse: f64,
}

impl Default for Floors {
    fn default() -> Self {
        Floors {
            min_ssim: MIN_SSIM,
            max_rmse: MAX_RMSE,
        }
    }
}

impl std::fmt::Display for Floors {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "SSIM >= {}, RMSE <= {}", self.min_ssim, self.max_rmse)
    }
}

/// The PNG iTXt keyword of the resolved inputs a golden was drawn with.
pub const INPUTS_KEY: &str = "punos:inputs";

#[derive(Debug, thiserror::Error)]
pub enum CheckError {
    #[error(transparent)]
    File(#[from] FileError),
    #[error("{}: {source}", .path.display())]
    Scene {
        path: PathBuf,
        source: SceneFileError,
    },
    #[error("{}: {message}", .path.display())]
    Picture { path: PathBuf, message: String },
    #[error("{}: no PNG goldens there", .0.display())]
    NoGoldens(PathBuf),
    #[error("the shader has no `debug_view` option `check`: the numerics gate cannot run")]
    NoCheckView,
    #[error("the shader takes none of the hard cases: the numerics gate cannot run")]
    NoHardCases,
    #[error(transparent)]
    Render(#[from] RenderError),
}

/// Every value a scene's picture depends on besides the scene's own: each parameter and
/// effect as the shader resolves it (the scene's value, else the shader's default).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Inputs {
    pub shader_hash: String,
    pub params: ParamValues,
    pub effects: ParamValues,
}

impl Inputs {
    pub fn resolve(shader: &CompiledShader, scene: &Scene) -> Inputs {
        let layout = &shader.layout;
        let params = layout
            .fields
            .iter()
            .filter_map(|f| Some((f.name.clone(), layout.value(&scene.params, &f.name)?)))
            .collect();
        let effects = layout
            .effects
            .iter()
            .filter_map(|e| {
                let name = &e.field.name;
                Some((name.clone(), layout.effect_value(&scene.effects, name)?))
            })
            .collect();
        Inputs {
            shader_hash: shader.hash.clone(),
            params,
            effects,
        }
    }

    /// What differs from `before`, one line per changed input.
    pub fn changes_since(&self, before: &Inputs) -> Vec<String> {
        let mut out = Vec::new();
        if self.shader_hash != before.shader_hash {
            out.push(format!(
                "shader {} -> {}",
                crate::shader::short_hash(&before.shader_hash),
                crate::shader::short_hash(&self.shader_hash)
            ));
        }
        for (kind, old, new) in [
            ("effect", &before.effects, &self.effects),
            ("parameter", &before.params, &self.params),
        ] {
            let names: std::collections::BTreeSet<&String> = old.keys().chain(new.keys()).collect();
            for name in names {
                match (old.get(name), new.get(name)) {
                    // Compared as the GPU gets them (f32), not as JSON spelled them.
                    (Some(a), Some(b)) if show(a) != show(b) => {
                        out.push(format!("{kind} {name} {} -> {}", show(a), show(b)))
                    }
                    (Some(a), None) => out.push(format!("{kind} {name} {} -> gone", show(a))),
                    (None, Some(b)) => out.push(format!("{kind} {name} new = {}", show(b))),
                    _ => {}
                }
            }
        }
        out
    }
}

/// A value for a message, as the GPU gets it: numbers at f32 precision, switches on or off.
fn show(value: &ParamValue) -> String {
    let number = |v: f64| (v as f32).to_string();
    match value {
        ParamValue::Number(v) => number(*v),
        ParamValue::Vector(vs) => format!(
            "[{}]",
            vs.iter().map(|&v| number(v)).collect::<Vec<_>>().join(", ")
        ),
        ParamValue::Bool(b) => if *b { "on" } else { "off" }.to_string(),
        ParamValue::Text(t) => t.clone(),
    }
}

/// The PNGs in `dir`, by name.
pub fn golden_paths(dir: &Path) -> Result<Vec<PathBuf>, CheckError> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(FileError::at(dir))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x.eq_ignore_ascii_case("png")))
        .collect();
    paths.sort();
    if paths.is_empty() {
        return Err(CheckError::NoGoldens(dir.to_path_buf()));
    }
    Ok(paths)
}

/// Draws `scene` at `width` x `height` and writes it to `path` as a golden: the PNG with its
/// scene and the resolved inputs.
pub fn write_golden(
    renderer: &mut Renderer,
    shader: &CompiledShader,
    scene: &Scene,
    [width, height]: [u32; 2],
    path: &Path,
) -> Result<(), CheckError> {
    let image = renderer.render_image(scene, width, height)?;
    let meta = ShotMetadata {
        scene: scene.clone(),
        shader_hash: shader.hash.clone(),
        width,
        height,
        drawn: Vec::new(),
    };
    let inputs = serde_json::to_string(&Inputs::resolve(shader, scene)).expect("serialises");
    let png =
        scene_file::encode_png_with(&image, &meta, &[(INPUTS_KEY, inputs)]).map_err(|source| {
            CheckError::Scene {
                path: path.to_path_buf(),
                source,
            }
        })?;
    Ok(std::fs::write(path, png).map_err(FileError::at(path))?)
}

/// A golden as read from its file.
pub struct Golden {
    pub path: PathBuf,
    pub meta: ShotMetadata,
    /// The inputs recorded when it was written, where it has them.
    pub inputs: Option<Inputs>,
    pub image: RgbaImage,
}

impl Golden {
    /// Reads a golden; its scene must fit `layout`.
    pub fn read(path: &Path, layout: &ParamLayout) -> Result<Golden, CheckError> {
        let bytes = std::fs::read(path).map_err(FileError::at(path))?;
        let scene_error = |source| CheckError::Scene {
            path: path.to_path_buf(),
            source,
        };
        let meta = scene_file::scene_from_png(&bytes, layout).map_err(scene_error)?;
        let inputs = scene_file::png_text(&bytes, INPUTS_KEY)
            .map_err(scene_error)?
            .and_then(|json| serde_json::from_str(&json).ok());
        let image = image::load_from_memory(&bytes)
            .map_err(|e| CheckError::Picture {
                path: path.to_path_buf(),
                message: e.to_string(),
            })?
            .to_rgba8();
        if image.dimensions() != (meta.width, meta.height) {
            return Err(CheckError::Picture {
                path: path.to_path_buf(),
                message: format!(
                    "the picture is {}x{} but its scene says {}x{}",
                    image.width(),
                    image.height(),
                    meta.width,
                    meta.height
                ),
            });
        }
        Ok(Golden {
            path: path.to_path_buf(),
            meta,
            inputs,
            image,
        })
    }
}

/// One golden checked.
#[derive(Clone, Debug)]
pub struct Outcome {
    pub golden: PathBuf,
    /// SSIM, worst channel.
    pub score: f64,
    /// RMSE in [0, 1] of the 8-bit values, worst channel.
    pub rmse: f64,
    pub passed: bool,
    /// What changed among the scene-relevant inputs since the golden was drawn.
    pub changes: Vec<String>,
    /// Written for a failure: the heat map and golden | now | diff.
    pub heatmap: Option<PathBuf>,
    pub side_by_side: Option<PathBuf>,
}

impl Outcome {
    /// One line: the golden, its scores against the floors and what changed.
    pub fn summary(&self, floors: Floors) -> String {
        let verdict = if self.passed { "ok" } else { "FAILED" };
        let changed = if self.changes.is_empty() {
            "no input changed".to_string()
        } else {
            format!("changed: {}", self.changes.join("; "))
        };
        format!(
            "{}: {verdict}, SSIM {:.5} RMSE {:.4} (pass: {floors}); {changed}",
            self.golden.display(),
            self.score,
            self.rmse
        )
    }
}

/// Draws `golden`'s scene with `shader` and compares; a failure writes
/// `OUT/NAME-diff.png` (heat map) and `OUT/NAME-side.png` (golden | now | diff).
pub fn check_golden(
    renderer: &mut Renderer,
    shader: &CompiledShader,
    golden: &Golden,
    floors: Floors,
    out: &Path,
) -> Result<Outcome, CheckError> {
    let (w, h) = (golden.meta.width, golden.meta.height);
    let now = renderer.render_image(&golden.meta.scene, w, h)?;
    let picture = |e: image_compare::CompareError| CheckError::Picture {
        path: golden.path.clone(),
        message: e.to_string(),
    };
    let score = compare::ssim(&golden.image, &now).map_err(picture)?;
    let rmse = compare::rmse(&golden.image, &now).map_err(picture)?;
    let current = Inputs::resolve(shader, &golden.meta.scene);
    let changes = match &golden.inputs {
        Some(before) => current.changes_since(before),
        None if golden.meta.shader_hash != shader.hash => vec![format!(
            "shader {} -> {} (the golden records no other input)",
            crate::shader::short_hash(&golden.meta.shader_hash),
            crate::shader::short_hash(&shader.hash)
        )],
        None => Vec::new(),
    };
    let mut outcome = Outcome {
        golden: golden.path.clone(),
        score,
        rmse,
        passed: score >= floors.min_ssim && rmse <= floors.max_rmse,
        changes,
        heatmap: None,
        side_by_side: None,
    };
    if !outcome.passed {
        std::fs::create_dir_all(out).map_err(FileError::at(out))?;
        let stem = golden
            .path
            .file_stem()
            .map_or("golden".into(), |s| s.to_string_lossy().into_owned());
        let diff = compare::heatmap(&golden.image, &now);
        let mut side = RgbaImage::new(3 * w, h);
        for (i, picture) in [&golden.image, &now, &diff].into_iter().enumerate() {
            image::imageops::replace(&mut side, picture, i as i64 * w as i64, 0);
        }
        let save = |picture: &RgbaImage, name: String| -> Result<PathBuf, CheckError> {
            let path = out.join(name);
            picture.save(&path).map_err(|e| CheckError::Picture {
                path: path.clone(),
                message: e.to_string(),
            })?;
            Ok(path)
        };
        outcome.heatmap = Some(save(&diff, format!("{stem}-diff.png"))?);
        outcome.side_by_side = Some(save(&side, format!("{stem}-side.png"))?);
    }
    Ok(outcome)
}

/// Rewrites `golden` from its own scene with `shader`.
pub fn bless(
    renderer: &mut Renderer,
    shader: &CompiledShader,
    golden: &Golden,
) -> Result<(), CheckError> {
    let size = [golden.meta.width, golden.meta.height];
    write_golden(renderer, shader, &golden.meta.scene, size, &golden.path)
}

/// A hard case the `check` view flags.
#[derive(Clone, Debug)]
pub struct BadCase {
    pub what: String,
    pub bad_pixels: usize,
}

/// The numerics gate's cases, in the order [`numerics_case`] takes them; none is an error,
/// not a clean pass.
pub fn numerics_cases(shader: &CompiledShader) -> Result<Vec<HardCase>, CheckError> {
    let cases = robustness::hard_cases(&shader.layout);
    if cases.is_empty() {
        return Err(CheckError::NoHardCases);
    }
    Ok(cases)
}

/// One hard case through the `check` view: `Some` where it flags pixels.
pub fn numerics_case(
    renderer: &mut Renderer,
    shader: &CompiledShader,
    case: &HardCase,
) -> Result<Option<BadCase>, CheckError> {
    let bad = robustness::check_view_bad_pixels(renderer, &shader.layout, &case.scene)?
        .ok_or(CheckError::NoCheckView)?;
    Ok((bad > 0).then(|| BadCase {
        what: case.what.clone(),
        bad_pixels: bad,
    }))
}
