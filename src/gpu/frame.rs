//! The per-frame constants of a draw: the shader's `Frame` uniform, and the window one tile
//! of a larger picture sees.

use crate::phase::{self, Repeat};
use crate::scene::Scene;
use crate::shader::CompiledShader;

/// The `Frame` uniform of the shader (checked against it by `shader::FRAME_MEMBERS`).
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct FrameUniform {
    pub view_proj: [[f32; 4]; 4],
    pub eye: [f32; 4],
    pub light: [f32; 4],
    pub cycles_x: [f32; 4],
    pub cycles_y: [f32; 4],
    /// (whole cycles mod 2^24, part) of offset_x, then of offset_y (`phase::reduce_offset`).
    pub offset_cycles: [f32; 4],
    /// Threads per repeat along x and y, the plain weave's roundness, 0.
    pub pattern: [f32; 4],
}

const _: () = assert!(std::mem::size_of::<FrameUniform>() == crate::shader::FRAME_SIZE as usize);

impl FrameUniform {
    /// The per-frame constants of `scene` at the given aspect ratio. `wraps` are the mesh's
    /// closing lengths along x and y: the repeat is snapped to whole repeats over them, so
    /// the pattern meets itself at the seams.
    pub fn new(
        scene: &Scene,
        shader: &CompiledShader,
        aspect: f32,
        wraps: [Option<f32>; 2],
    ) -> Self {
        let repeat = Repeat::of(shader, &scene.params).on_surface(wraps.map(|w| w.map(f64::from)));
        let [kx, ky] = repeat.frequency;
        let offset = |name: &str| shader.layout.float(&scene.params, name).unwrap_or(0.0) as f64;
        let (ox, oy) = (
            phase::reduce_offset(offset("offset_x"), kx),
            phase::reduce_offset(offset("offset_y"), ky),
        );
        let eye = scene.camera.eye();
        let l = scene.light.direction();
        FrameUniform {
            view_proj: scene.camera.view_proj(aspect).to_cols_array_2d(),
            eye: [eye.x, eye.y, eye.z, 1.0],
            light: [l.x, l.y, l.z, scene.light.intensity],
            cycles_x: phase::cycle_pieces(kx),
            cycles_y: phase::cycle_pieces(ky),
            // Whole repeats below 2^24 are exact in f32.
            offset_cycles: [ox.0 as f32, ox.1, oy.0 as f32, oy.1],
            pattern: [
                repeat.threads[0] as f32,
                repeat.threads[1] as f32,
                repeat.roundness.unwrap_or(0.0) as f32,
                0.0,
            ],
        }
    }
}

/// The largest picture side `render_image` makes (in tiles beyond the adapter's texture
/// limit): 16384 x 16384 is 1 GiB of RGBA.
pub const MAX_PICTURE_SIDE: u32 = 16384;

/// One tile of a larger picture: the target shows pixels `x0..x0 + w`, `y0..y0 + h` of a
/// `full_w` x `full_h` frame. The projection is moved off-centre and scaled so the tile's part
/// of the frame fills the target; each pixel sees the same footprint as in one piece.
#[derive(Clone, Copy, Debug)]
pub(super) struct TileWindow {
    pub(super) aspect: f32,
    pub(super) clip: glam::Mat4,
}

impl TileWindow {
    pub(super) fn new(full_w: u32, full_h: u32, x0: u32, y0: u32, w: u32, h: u32) -> TileWindow {
        let (fw, fh) = (full_w as f32, full_h as f32);
        let nx0 = -1.0 + 2.0 * x0 as f32 / fw;
        let nx1 = -1.0 + 2.0 * (x0 + w) as f32 / fw;
        // Pixel rows go down, NDC y goes up.
        let ny_top = 1.0 - 2.0 * y0 as f32 / fh;
        let ny_bottom = 1.0 - 2.0 * (y0 + h) as f32 / fh;
        let sx = 2.0 / (nx1 - nx0);
        let sy = 2.0 / (ny_top - ny_bottom);
        let ox = -(nx1 + nx0) / (nx1 - nx0);
        let oy = -(ny_top + ny_bottom) / (ny_top - ny_bottom);
        TileWindow {
            aspect: fw / fh,
            clip: glam::Mat4::from_cols(
                glam::Vec4::new(sx, 0.0, 0.0, 0.0),
                glam::Vec4::new(0.0, sy, 0.0, 0.0),
                glam::Vec4::Z,
                glam::Vec4::new(ox, oy, 0.0, 1.0),
            ),
        }
    }
}
