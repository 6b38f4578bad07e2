//! Orbit camera input on the viewport: drag to rotate, right or middle drag (or shift-drag)
//! to pan, wheel or pinch to zoom, double-click to reset. Ctrl-drag moves the light.

use crate::scene::{OrbitCamera, Scene, MAX_PITCH};
use glam::Vec3;

/// Degrees per point of drag.
const ROTATE_SPEED: f32 = 0.35;
/// Limits the camera's own check accepts, with a margin.
const MIN_DISTANCE: f32 = 0.05;
const MAX_DISTANCE: f32 = 5000.0;

/// What happened on the viewport this frame, in points.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Gesture {
    pub rotate: [f32; 2],
    pub pan: [f32; 2],
    pub light: [f32; 2],
    /// Scroll in points (positive: towards the scene).
    pub scroll: f32,
    /// Multiplicative zoom (pinch, ctrl+wheel); 1 = none.
    pub zoom: f32,
    pub reset: bool,
}

impl Gesture {
    pub fn from_response(ui: &egui::Ui, response: &egui::Response) -> Gesture {
        let mut g = Gesture {
            zoom: 1.0,
            ..Default::default()
        };
        let (modifiers, delta) = ui.input(|i| (i.modifiers, i.pointer.delta()));
        let d = [delta.x, delta.y];
        if response.dragged_by(egui::PointerButton::Primary) {
            if modifiers.ctrl || modifiers.command {
                g.light = d;
            } else if modifiers.shift {
                g.pan = d;
            } else {
                g.rotate = d;
            }
        } else if response.dragged_by(egui::PointerButton::Secondary)
            || response.dragged_by(egui::PointerButton::Middle)
        {
            g.pan = d;
        }
        if response.hovered() {
            let (scroll, zoom) = ui.input(|i| (i.smooth_scroll_delta.y, i.zoom_delta()));
            g.scroll = scroll;
            g.zoom = zoom;
        }
        g.reset = response.double_clicked();
        g
    }

    /// Applies the gesture to `scene`; `viewport_height` in points sets the pan scale, `home`
    /// is the camera a reset goes back to. Returns true when something moved.
    pub fn apply(&self, scene: &mut Scene, viewport_height: f32, home: OrbitCamera) -> bool {
        let before = (scene.camera, scene.light);
        let cam = &mut scene.camera;
        if self.reset {
            *cam = home;
        }
        if self.rotate != [0.0, 0.0] {
            cam.yaw = (cam.yaw - self.rotate[0] * ROTATE_SPEED).rem_euclid(360.0);
            cam.pitch = (cam.pitch + self.rotate[1] * ROTATE_SPEED).clamp(-MAX_PITCH, MAX_PITCH);
        }
        if self.pan != [0.0, 0.0] {
            pan(cam, self.pan, viewport_height);
        }
        if self.scroll != 0.0 || self.zoom != 1.0 {
            let factor = (-self.scroll * 0.002).exp() / self.zoom.max(1e-3);
            cam.distance = (cam.distance * factor).clamp(MIN_DISTANCE, MAX_DISTANCE);
        }
        if self.light != [0.0, 0.0] {
            let light = &mut scene.light;
            light.azimuth = (light.azimuth + self.light[0] * ROTATE_SPEED).rem_euclid(360.0);
            light.elevation = (light.elevation - self.light[1] * ROTATE_SPEED).clamp(-90.0, 90.0);
        }
        (scene.camera, scene.light) != before
    }
}

/// Moves the target in the view plane so the point under the cursor follows it.
fn pan(cam: &mut OrbitCamera, delta: [f32; 2], viewport_height: f32) {
    let target = Vec3::from_array(cam.target);
    let forward = (target - cam.eye()).normalize_or_zero();
    let right = forward.cross(Vec3::Y).normalize_or_zero();
    let up = right.cross(forward);
    // World units per point at the target's depth.
    let scale = 2.0 * cam.distance * (cam.fov.to_radians() * 0.5).tan() / viewport_height.max(1.0);
    let moved = target - right * delta[0] * scale + up * delta[1] * scale;
    if moved.is_finite() {
        cam.target = moved.to_array();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::MeshKind;

    #[test]
    fn gestures_move_the_camera_within_its_limits() {
        let mut scene = Scene::new(MeshKind::Plane);
        let start = scene.camera;
        let g = Gesture {
            rotate: [10.0, -1e6],
            zoom: 1.0,
            ..Default::default()
        };
        assert!(g.apply(&mut scene, 600.0, Scene::new(MeshKind::Plane).camera));
        assert_eq!(scene.camera.pitch, -MAX_PITCH);
        assert!((scene.camera.yaw - (start.yaw - 3.5)).abs() < 1e-4);
        let zoom_in = Gesture {
            scroll: 1e9,
            zoom: 1.0,
            ..Default::default()
        };
        zoom_in.apply(&mut scene, 600.0, Scene::new(MeshKind::Plane).camera);
        assert_eq!(scene.camera.distance, MIN_DISTANCE);
        let pan = Gesture {
            pan: [100.0, 0.0],
            zoom: 1.0,
            ..Default::default()
        };
        pan.apply(&mut scene, 600.0, Scene::new(MeshKind::Plane).camera);
        assert_ne!(scene.camera.target, start.target);
        scene.camera.check().unwrap();
        let reset = Gesture {
            reset: true,
            zoom: 1.0,
            ..Default::default()
        };
        reset.apply(&mut scene, 600.0, Scene::new(MeshKind::Plane).camera);
        assert_eq!(scene.camera, start);
        // No input leaves even an unnormalised angle alone.
        scene.camera.yaw = -33.5;
        let nothing = Gesture {
            zoom: 1.0,
            ..Default::default()
        };
        assert!(!nothing.apply(&mut scene, 600.0, Scene::new(MeshKind::Plane).camera));
    }
}
