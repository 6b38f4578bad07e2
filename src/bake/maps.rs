//! From baked texels to the maps an engine reads: base colour, tangent-space normal, height,
//! roughness, occlusion and the packed ORM, and their mip levels from the same moments.
//!
//! Normal. The map holds the mean of the texel's unit normals (Toksvig 2005), not the normal of
//! its mean gradient: across a jump of the weave (the plain weave's rows) the two differ most,
//! and only the former keeps the diffuse light of the texel (the mean of n.l is the mean n
//! dotted with l).
//!
//! Roughness. punos lights with Blinn-Phong of shininess s; its lobe is close to a Beckmann
//! distribution of slope variance m^2 = 2 / (s + 2) (Walter et al. 2007). A texel averages
//! normals whose slopes vary by the covariance C of the bumped gradient inside it (LEAN
//! mapping, Olano and Baker 2010), which widens the lobe to m^2 + C_xx + C_yy. glTF's
//! roughness is GGX's, whose alpha matches Beckmann's m closely, and glTF stores its square
//! root: roughness = (m^2 + C_xx + C_yy)^(1/4). The textured path turns it back the same way.

use crate::gpu::bake::{BakeTexel, MapChannel};

/// The green channel's convention of a normal map: OpenGL's (+Y up the map, as glTF
/// requires) or DirectX's (+Y down).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(not(target_arch = "wasm32"), derive(clap::ValueEnum))]
pub enum NormalConvention {
    Gl,
    Dx,
}

impl NormalConvention {
    /// The map's file name.
    pub fn file(self) -> &'static str {
        match self {
            NormalConvention::Gl => "normal_gl.png",
            NormalConvention::Dx => "normal_dx.png",
        }
    }
}

/// What turns a texel's moments into maps: the scene's bump strength and shininess.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Look {
    pub bump: f32,
    pub shininess: f32,
}

impl Look {
    /// The texel's tangent-space normal (OpenGL convention): the mean of its unit bumped
    /// normals, whose direction is the texel's normal and whose length (at most 1) keeps what
    /// their spread does to the diffuse term (Lambert is linear in the normal); an engine that
    /// normalises it still gets the direction.
    pub fn normal(&self, t: &BakeTexel) -> [f32; 3] {
        t.normal
    }

    /// Beckmann's m^2 for the shininess, widened by the bumped gradient's variance inside
    /// the texel.
    pub fn slope_variance(&self, t: &BakeTexel) -> f32 {
        let k2 = self.bump * self.bump;
        let vx = (t.second[0] - t.gradient[0] * t.gradient[0]).max(0.0);
        let vy = (t.second[2] - t.gradient[1] * t.gradient[1]).max(0.0);
        2.0 / (self.shininess + 2.0) + k2 * (vx + vy)
    }

    /// glTF's (perceptual) roughness, in [0, 1].
    pub fn roughness(&self, t: &BakeTexel) -> f32 {
        self.slope_variance(t).sqrt().sqrt().clamp(0.0, 1.0)
    }
}

/// The maps a bake writes, in the order they are written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Map {
    BaseColor,
    Normal(NormalConvention),
    Height,
    Roughness,
    Occlusion,
    Orm,
}

impl Map {
    /// The file's name without its extension.
    pub fn stem(self) -> &'static str {
        self.file().trim_end_matches(".png")
    }

    /// The file's name in `format`.
    pub fn file_for(self, format: super::MapFormat) -> String {
        match format {
            super::MapFormat::Png => self.file().to_string(),
            super::MapFormat::Exr => format!("{}.exr", self.stem()),
        }
    }

    /// The PNG file's name.
    pub fn file(self) -> &'static str {
        match self {
            Map::BaseColor => "basecolor.png",
            Map::Normal(c) => c.file(),
            Map::Height => "height.png",
            Map::Roughness => "roughness.png",
            Map::Occlusion => "occlusion.png",
            Map::Orm => "orm.png",
        }
    }

    /// Channels per texel and whether they hold sRGB colour.
    pub fn channels(self) -> (usize, bool) {
        match self {
            Map::BaseColor => (3, true),
            Map::Normal(_) | Map::Orm => (3, false),
            Map::Height | Map::Roughness | Map::Occlusion => (1, false),
        }
    }

    /// Where each of the map's channels lies in a tile of the GPU's maps.
    pub fn sources(self) -> [MapChannel; 3] {
        use MapChannel::*;
        match self {
            Map::BaseColor => [ColourOcclusion(0), ColourOcclusion(1), ColourOcclusion(2)],
            Map::Normal(NormalConvention::Gl) => {
                [NormalHeight(0), NormalHeight(1), NormalHeight(2)]
            }
            Map::Normal(NormalConvention::Dx) => {
                [NormalHeight(0), NormalHeightFlipped(1), NormalHeight(2)]
            }
            Map::Height => [NormalHeight(3), Zero, Zero],
            Map::Roughness => [Roughness, Zero, Zero],
            Map::Occlusion => [ColourOcclusion(3), Zero, Zero],
            Map::Orm => [ColourOcclusion(3), Roughness, Zero],
        }
    }

    /// The texel's channels as an EXR map holds them: the base colour linear, the height in
    /// world units (the bump strength times the pattern's height: the displacement whose
    /// normals the normal map holds), the others as in [`Map::values`].
    pub fn float_values(self, look: &Look, t: &BakeTexel) -> [f32; 3] {
        match self {
            Map::BaseColor => t.albedo,
            Map::Height => [t.height.clamp(0.0, 1.0) * look.bump, 0.0, 0.0],
            _ => self.values(look, t),
        }
    }

    /// The texel's channels in [0, 1] from its moments: the host's twin of the GPU's maps.
    pub fn values(self, look: &Look, t: &BakeTexel) -> [f32; 3] {
        match self {
            Map::BaseColor => t.albedo.map(linear_to_srgb),
            Map::Normal(c) => {
                let n = look.normal(t);
                let y = if c == NormalConvention::Dx {
                    -n[1]
                } else {
                    n[1]
                };
                [n[0] * 0.5 + 0.5, y * 0.5 + 0.5, n[2] * 0.5 + 0.5]
            }
            Map::Height => [t.height.clamp(0.0, 1.0), 0.0, 0.0],
            Map::Roughness => [look.roughness(t), 0.0, 0.0],
            Map::Occlusion => [t.occlusion.clamp(0.0, 1.0), 0.0, 0.0],
            // glTF's metallicRoughness reads G (roughness) and B (metallic: cloth is not).
            Map::Orm => [t.occlusion.clamp(0.0, 1.0), look.roughness(t), 0.0],
        }
    }
}

/// The sRGB encoding of a linear value.
pub fn linear_to_srgb(v: f32) -> f32 {
    let v = v.clamp(0.0, 1.0);
    if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

/// The next mip level of a `side` x `side` level: each texel the average of the 2 x 2 it
/// covers. Every moment is an average over the footprint, so the average of four is that over
/// their union: the level's normal and roughness come from its own moments, not from
/// averaged normals.
pub fn next_level(level: &[BakeTexel], side: usize) -> Vec<BakeTexel> {
    let half = (side / 2).max(1);
    let mut out = vec![BakeTexel::default(); half * half];
    for (j, row) in out.chunks_mut(half).enumerate() {
        for (i, t) in row.iter_mut().enumerate() {
            let quad = [(0, 0), (1, 0), (0, 1), (1, 1)]
                .map(|(di, dj)| &level[((2 * j + dj) % side) * side + (2 * i + di) % side]);
            let mean = |f: &dyn Fn(&BakeTexel) -> f32| quad.iter().map(|q| f(q)).sum::<f32>() / 4.0;
            *t = BakeTexel {
                height: mean(&|q| q.height),
                gradient: [mean(&|q| q.gradient[0]), mean(&|q| q.gradient[1])],
                occlusion: mean(&|q| q.occlusion),
                second: [
                    mean(&|q| q.second[0]),
                    mean(&|q| q.second[1]),
                    mean(&|q| q.second[2]),
                ],
                warp: mean(&|q| q.warp),
                albedo: [
                    mean(&|q| q.albedo[0]),
                    mean(&|q| q.albedo[1]),
                    mean(&|q| q.albedo[2]),
                ],
                normal: [
                    mean(&|q| q.normal[0]),
                    mean(&|q| q.normal[1]),
                    mean(&|q| q.normal[2]),
                ],
            };
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A texel of one gradient throughout (bump 1): its normal is that gradient's.
    fn texel(gradient: [f32; 2], second: [f32; 3]) -> BakeTexel {
        let len = (gradient[0] * gradient[0] + gradient[1] * gradient[1] + 1.0).sqrt();
        BakeTexel {
            gradient,
            second,
            normal: [-gradient[0] / len, -gradient[1] / len, 1.0 / len],
            ..Default::default()
        }
    }

    #[test]
    fn a_flat_texel_has_the_lobe_of_the_shininess_and_detail_widens_it() {
        let look = Look {
            bump: 1.0,
            shininess: 48.0,
        };
        let flat = texel([0.0; 2], [0.0; 3]);
        assert_eq!(look.normal(&flat), [0.0, 0.0, 1.0]);
        let m2: f32 = 2.0 / 50.0;
        assert!((look.roughness(&flat) - m2.powf(0.25)).abs() < 1e-6);
        // A texel whose slopes vary by 0.1 each way (variance 0.01 along x and y).
        let rough = texel([0.0; 2], [0.01, 0.0, 0.01]);
        assert!((look.roughness(&rough) - (m2 + 0.02).powf(0.25)).abs() < 1e-6);
        // The mean slope tilts the normal, and does not widen the lobe.
        let tilted = texel([0.5, 0.0], [0.25, 0.0, 0.0]);
        let n = look.normal(&tilted);
        assert!((n[0] + 0.5 / 1.25f32.sqrt()).abs() < 1e-6);
        assert!((look.roughness(&tilted) - m2.powf(0.25)).abs() < 1e-6);
        // DirectX's green is OpenGL's upside down.
        let up = texel([0.0, -1.0], [0.0, 1.0, 1.0]);
        let gl = Map::Normal(NormalConvention::Gl).values(&look, &up);
        let dx = Map::Normal(NormalConvention::Dx).values(&look, &up);
        assert!(gl[1] > 0.5 && (dx[1] - (1.0 - gl[1])).abs() < 1e-6);
    }

    #[test]
    fn a_mip_level_keeps_the_variance_its_texels_average_away() {
        // Two slopes, +1 and -1, side by side: the level above has slope 0 and variance 1.
        let level: Vec<BakeTexel> = (0..4)
            .map(|i| {
                let g = if i % 2 == 0 { 1.0 } else { -1.0 };
                texel([g, 0.0], [g * g, 0.0, 0.0])
            })
            .collect();
        let up = next_level(&level, 2);
        assert_eq!(up.len(), 1);
        assert_eq!(up[0].gradient, [0.0, 0.0]);
        // Its normal points up and is shorter than 1: the two slopes' diffuse light, averaged.
        let n = up[0].normal;
        assert!(
            n[0].abs() < 1e-6 && (n[2] - 0.5f32.sqrt()).abs() < 1e-6,
            "{n:?}"
        );
        let look = Look {
            bump: 1.0,
            shininess: 48.0,
        };
        assert!((look.slope_variance(&up[0]) - (2.0 / 50.0 + 1.0)).abs() < 1e-6);
    }
}
