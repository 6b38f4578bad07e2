//! Scene: everything needed to reproduce a picture. Presets, PNG metadata, the CLI and the
//! UI all read and write this one type; parameter values are checked where they enter it.

use crate::mesh::{MeshKind, MeshSource};
use crate::shader::{ParamError, ParamLayout, ParamValue, ParamValues};
use glam::{Mat4, Vec3};
use serde::{Deserialize, Serialize};

/// A camera orbiting `target`; angles in degrees.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct OrbitCamera {
    pub target: [f32; 3],
    /// Rotation around the world y axis.
    pub yaw: f32,
    /// Elevation above the x-z plane, in (-90, 90).
    pub pitch: f32,
    pub distance: f32,
    /// Vertical field of view.
    pub fov: f32,
}

impl Default for OrbitCamera {
    fn default() -> Self {
        OrbitCamera {
            target: [0.0; 3],
            yaw: 20.0,
            pitch: 25.0,
            distance: 3.6,
            fov: 45.0,
        }
    }
}

/// How close the camera may get to straight up or down: the look-at basis degenerates at
/// exactly +-90 degrees.
pub const MAX_PITCH: f32 = 89.9;

impl OrbitCamera {
    /// A camera whose view holds the sphere at `centre` with `radius`.
    pub fn framing(centre: Vec3, radius: f32) -> OrbitCamera {
        let camera = OrbitCamera {
            target: centre.to_array(),
            ..Default::default()
        };
        OrbitCamera {
            distance: radius / (camera.fov.to_radians() * 0.5).sin(),
            ..camera
        }
    }

    pub fn eye(&self) -> Vec3 {
        let (yaw, pitch) = (
            self.yaw.to_radians(),
            self.pitch.clamp(-MAX_PITCH, MAX_PITCH).to_radians(),
        );
        let dir = Vec3::new(
            pitch.cos() * yaw.sin(),
            pitch.sin(),
            pitch.cos() * yaw.cos(),
        );
        Vec3::from_array(self.target) + dir * self.distance
    }

    /// The near plane's distance from the eye.
    pub fn near(&self) -> f32 {
        (self.distance * 0.01).max(1e-4)
    }

    /// Projection (wgpu depth range 0..1) times view.
    pub fn view_proj(&self, aspect: f32) -> Mat4 {
        let eye = self.eye();
        let view =
            glam::camera::rh::view::look_at_mat4(eye, Vec3::from_array(self.target), Vec3::Y);
        let near = self.near();
        let far = self.distance * 10.0 + 10.0;
        // wgpu's clip space: depth 0..1, y up (what glam calls the DirectX convention).
        glam::camera::rh::proj::directx::perspective(self.fov.to_radians(), aspect, near, far)
            * view
    }

    pub fn check(&self) -> Result<(), ParamError> {
        let bad = |name: &str, reason: String| {
            Err(ParamError {
                name: format!("camera.{name}"),
                reason,
                effect: false,
            })
        };
        if !self.target.iter().all(|v| v.is_finite()) {
            return bad("target", "must be finite".into());
        }
        if !(self.yaw.is_finite()) {
            return bad("yaw", format!("{} is not finite", self.yaw));
        }
        if !(self.pitch >= -MAX_PITCH && self.pitch <= MAX_PITCH) {
            return bad(
                "pitch",
                format!("{} is outside -{MAX_PITCH}..{MAX_PITCH}", self.pitch),
            );
        }
        if !(self.distance >= 1e-3 && self.distance <= 1e4) {
            return bad(
                "distance",
                format!("{} is outside 0.001..10000", self.distance),
            );
        }
        if !(self.fov >= 1.0 && self.fov <= 150.0) {
            return bad("fov", format!("{} is outside 1..150", self.fov));
        }
        Ok(())
    }
}

/// A directional light; angles in degrees.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Light {
    pub azimuth: f32,
    pub elevation: f32,
    pub intensity: f32,
}

impl Default for Light {
    fn default() -> Self {
        Light {
            azimuth: 40.0,
            elevation: 50.0,
            intensity: 1.0,
        }
    }
}

impl Light {
    /// Unit vector towards the light.
    pub fn direction(&self) -> Vec3 {
        let (az, el) = (self.azimuth.to_radians(), self.elevation.to_radians());
        Vec3::new(el.cos() * az.sin(), el.sin(), el.cos() * az.cos())
    }

    pub fn check(&self) -> Result<(), ParamError> {
        let bad = |name: &str, reason: String| {
            Err(ParamError {
                name: format!("light.{name}"),
                reason,
                effect: false,
            })
        };
        if !(self.azimuth.is_finite()) {
            return bad("azimuth", format!("{} is not finite", self.azimuth));
        }
        if !(self.elevation >= -90.0 && self.elevation <= 90.0) {
            return bad(
                "elevation",
                format!("{} is outside -90..90", self.elevation),
            );
        }
        if !(self.intensity >= 0.0 && self.intensity <= 100.0) {
            return bad("intensity", format!("{} is outside 0..100", self.intensity));
        }
        Ok(())
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    pub mesh: MeshSource,
    /// A mesh file's SHA-256 (`mesh::load::LoadedMesh::hash`): `render --from` refuses a
    /// file that changed since.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh_hash: Option<String>,
    /// A mesh file's pattern units per UV unit (the weave's texel density); none: the
    /// mesh's own, which keeps the weave the size it has on the built-in meshes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub uv_size: Option<f32>,
    /// The shipped weave (`punos::PATTERNS`, by name) the scene is drawn with; none: the
    /// weave file loaded. `render --from` and the window load it where no shader is named.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pattern: Option<String>,
    #[serde(default)]
    pub camera: OrbitCamera,
    #[serde(default)]
    pub light: Light,
    /// Values by `Params` field name. Missing ones take the shader's defaults; ones the
    /// current shader does not have are kept (a later shader may use them again).
    #[serde(default)]
    pub params: ParamValues,
    /// The effects this scene calls for, by `override` name; missing ones take the shader's
    /// defaults. The renderer specialises the pipeline for exactly this set.
    #[serde(default)]
    pub effects: ParamValues,
}

impl Default for Scene {
    fn default() -> Self {
        Scene::new(MeshKind::Plane)
    }
}

impl Scene {
    /// Whether every back face of the mesh lies behind a front face from this camera: the
    /// sphere (closed, convex, centred at the origin) wholly beyond the near plane, so the eye
    /// is outside it and no front face is clipped open. The renderer then culls them.
    pub fn back_faces_hidden(&self) -> bool {
        if self.mesh != MeshKind::Sphere {
            return false;
        }
        let eye = self.camera.eye();
        let forward = (Vec3::from_array(self.camera.target) - eye).normalize_or_zero();
        // The sphere's nearest point along the view axis.
        (-eye).dot(forward) - crate::mesh::SPHERE_RADIUS > self.camera.near()
    }

    /// The camera a scene starts from and resets to: a built-in mesh's own, or one that frames
    /// a mesh file (`file`, where it is loaded).
    pub fn home_camera(&self, file: Option<&crate::mesh::load::LoadedMesh>) -> OrbitCamera {
        match (self.mesh.builtin(), file) {
            (Some(kind), _) => Scene::new(kind).camera,
            (None, Some(file)) => OrbitCamera::framing(file.centre, file.radius),
            (None, None) => OrbitCamera::default(),
        }
    }

    pub fn new(mesh: MeshKind) -> Self {
        let camera = match mesh {
            MeshKind::Plane => OrbitCamera {
                pitch: 35.0,
                distance: 3.2,
                ..Default::default()
            },
            MeshKind::Cylinder => OrbitCamera {
                pitch: 15.0,
                distance: 3.4,
                ..Default::default()
            },
            MeshKind::Sphere => OrbitCamera {
                pitch: 20.0,
                distance: 3.0,
                ..Default::default()
            },
            // High enough to look into the hole, at the saddle of the inner ring.
            MeshKind::Torus => OrbitCamera {
                pitch: 40.0,
                distance: 3.0,
                ..Default::default()
            },
        };
        Scene {
            mesh: mesh.into(),
            mesh_hash: None,
            uv_size: None,
            pattern: None,
            camera,
            light: Light::default(),
            params: ParamValues::new(),
            effects: ParamValues::new(),
        }
    }

    /// Sets a parameter after checking it against the shader's layout.
    pub fn set_param(
        &mut self,
        layout: &ParamLayout,
        name: &str,
        value: &ParamValue,
    ) -> Result<(), ParamError> {
        let field = layout.field(name).ok_or_else(|| ParamError {
            name: name.to_string(),
            reason: "the shader has no such parameter".into(),
            effect: false,
        })?;
        self.params.insert(name.to_string(), field.check(value)?);
        Ok(())
    }

    /// Switches an effect after checking the value against the shader's layout.
    pub fn set_effect(
        &mut self,
        layout: &ParamLayout,
        name: &str,
        value: &ParamValue,
    ) -> Result<(), ParamError> {
        let effect = layout.effect(name).ok_or_else(|| ParamError {
            name: name.to_string(),
            reason: "the shader has no such effect".into(),
            effect: true,
        })?;
        let value = effect.field.check(value).map_err(ParamError::of_effect)?;
        self.effects.insert(name.to_string(), value);
        Ok(())
    }

    /// Sets a parameter or an effect from text (a command line, a text field, a benchmark
    /// setting), parsed and checked as its kind asks.
    pub fn set_text(
        &mut self,
        layout: &ParamLayout,
        name: &str,
        text: &str,
    ) -> Result<(), ParamError> {
        if let Some(effect) = layout.effect(name) {
            let value = effect
                .field
                .parse_text(text)
                .map_err(ParamError::of_effect)?;
            return self.set_effect(layout, name, &value);
        }
        let field = layout.field(name).ok_or_else(|| ParamError {
            name: name.to_string(),
            reason: "the shader has no such parameter or effect".into(),
            effect: false,
        })?;
        let value = field.parse_text(text)?;
        self.set_param(layout, name, &value)
    }

    /// Checks every part of a scene that came from outside (a file, metadata). Errors name
    /// the parameter; nothing is changed.
    pub fn check(&self, layout: &ParamLayout) -> Result<(), ParamError> {
        self.camera.check()?;
        self.light.check()?;
        if let Some(size) = self.uv_size {
            if !(size > 0.0 && size.is_finite() && size <= 1e6) {
                return Err(ParamError {
                    name: "uv_size".into(),
                    reason: format!("{size} is not in (0, 1e6]"),
                    effect: false,
                });
            }
        }
        for (name, value) in &self.params {
            if let Some(field) = layout.field(name) {
                field.check(value)?;
            }
        }
        for (name, value) in &self.effects {
            if let Some(effect) = layout.effect(name) {
                effect.field.check(value).map_err(ParamError::of_effect)?;
            }
        }
        Ok(())
    }

    /// This scene with only the parameters and effects `layout` has: what a preset of it
    /// holds, since a preset refuses the others ([`Scene::check_names`]).
    pub fn known_to(&self, layout: &ParamLayout) -> Scene {
        let mut out = self.clone();
        out.params.retain(|name, _| layout.field(name).is_some());
        out.effects.retain(|name, _| layout.effect(name).is_some());
        out
    }

    /// Refuses parameters and effects `layout` does not have, as `--param` does. For scenes
    /// written by hand (presets), where an unknown name is a typo; a screenshot's scene may
    /// keep values an earlier shader had, and [`Scene::check`] lets them be.
    pub fn check_names(&self, layout: &ParamLayout) -> Result<(), ParamError> {
        // Named as the preset has it: under [params] a parameter, under [effects] an effect.
        for (effect, values) in [(false, &self.params), (true, &self.effects)] {
            let (own, misplaced) = match effect {
                false => ("parameter", "it is an effect: it goes under [effects]"),
                true => ("effect", "it is a parameter: it goes under [params]"),
            };
            let is = |name: &str, effect: bool| match effect {
                false => layout.field(name).is_some(),
                true => layout.effect(name).is_some(),
            };
            if let Some(name) = values.keys().find(|n| !is(n, effect)) {
                let reason = match is(name, !effect) {
                    true => misplaced.to_string(),
                    false => format!("the shader has no such {own}"),
                };
                return Err(ParamError {
                    name: name.clone(),
                    reason,
                    effect,
                });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sphere_from(distance: f32) -> Scene {
        let mut s = Scene::new(MeshKind::Sphere);
        s.camera.distance = distance;
        s
    }

    #[test]
    fn back_faces_are_hidden_only_from_outside_the_sphere_and_its_near_plane() {
        assert!(Scene::new(MeshKind::Sphere).back_faces_hidden());
        assert!(sphere_from(1.05).back_faces_hidden());
        // Inside: every face seen is a back face.
        assert!(!sphere_from(0.5).back_faces_hidden());
        // Just outside, the near plane (1 % of the distance) would clip the front faces open.
        assert!(!sphere_from(1.005).back_faces_hidden());
        // Looking away from the sphere, its nearest point is behind the eye.
        let mut away = Scene::new(MeshKind::Sphere);
        away.camera.target = [0.0, 0.0, 5.0];
        away.camera.distance = 2.0;
        away.camera.yaw = 180.0;
        away.camera.pitch = 0.0;
        assert!(!away.back_faces_hidden());
        // The plane is seen from below, the open cylinder from inside.
        assert!(!Scene::new(MeshKind::Plane).back_faces_hidden());
        assert!(!Scene::new(MeshKind::Cylinder).back_faces_hidden());
    }
}
