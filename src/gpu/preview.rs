//! The viewport's preview scale. While the camera or a control is being dragged, the scene is
//! drawn at a fraction of the viewport's pixels, chosen from the measured cost of the frames
//! drawn so far, so interaction keeps [`INTERACTIVE_FPS`] on a slow adapter (lavapipe, a
//! laptop's GPU under a heavy effect set); once the input stops, the still frame is drawn at
//! full resolution. Screenshots, turntables, benches and `check` never use it: they draw
//! through the renderer at the size asked.

/// The frame rate interaction keeps.
pub const INTERACTIVE_FPS: f64 = 15.0;

/// What of a frame's time at [`INTERACTIVE_FPS`] the scene may take: the rest is the UI's and
/// the compositor's.
const SCENE_SHARE: f64 = 0.8;

/// The smallest fraction of the viewport's width and height drawn.
pub const MIN_SCALE: f32 = 0.125;

/// Scales are multiples of this, so a slightly different measurement does not reallocate the
/// texture every frame.
const STEP: f32 = 1.0 / 16.0;

/// The cost model: milliseconds per megapixel, smoothed over the frames drawn.
#[derive(Clone, Copy, Debug, Default)]
pub struct PreviewScale {
    ms_per_megapixel: Option<f64>,
}

impl PreviewScale {
    /// Records that a frame of `size` pixels took `ms` (submit to done).
    pub fn record(&mut self, size: [u32; 2], ms: f64) {
        let megapixels = size[0] as f64 * size[1] as f64 / 1e6;
        if !(ms.is_finite() && ms >= 0.0 && megapixels > 0.0) {
            return;
        }
        let rate = ms / megapixels;
        self.ms_per_megapixel = Some(match self.ms_per_megapixel {
            None => rate,
            Some(old) => 0.5 * (old + rate),
        });
    }

    /// The predicted time of a frame of `size` pixels (None before any frame was recorded).
    pub fn predicted_ms(&self, size: [u32; 2]) -> Option<f64> {
        self.ms_per_megapixel
            .map(|rate| rate * size[0] as f64 * size[1] as f64 / 1e6)
    }

    /// The fraction of width and height to draw a frame of `size` at while interacting: 1
    /// where the full frame fits the budget, else the largest step that does (at least
    /// [`MIN_SCALE`]).
    pub fn scale(&self, size: [u32; 2]) -> f32 {
        let budget = SCENE_SHARE * 1e3 / INTERACTIVE_FPS;
        let Some(full) = self.predicted_ms(size) else {
            return 1.0;
        };
        if full <= budget {
            return 1.0;
        }
        let fit = (budget / full).sqrt() as f32;
        ((fit / STEP).floor() * STEP).clamp(MIN_SCALE, 1.0)
    }
}

/// `size` at `scale`, at least one pixel a side.
pub fn scaled(size: [u32; 2], scale: f32) -> [u32; 2] {
    size.map(|s| ((s as f32 * scale).round() as u32).max(1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scale_fits_the_budget_and_stays_in_its_steps() {
        let mut p = PreviewScale::default();
        assert_eq!(
            p.scale([1050, 810]),
            1.0,
            "nothing measured: full resolution"
        );
        // The band-limited sphere on lavapipe: 697 ms at 1050x810.
        p.record([1050, 810], 697.0);
        let s = p.scale([1050, 810]);
        let predicted = p.predicted_ms(scaled([1050, 810], s)).unwrap();
        assert!(
            predicted <= 1e3 / INTERACTIVE_FPS * SCENE_SHARE,
            "{s}: {predicted} ms"
        );
        assert!(s > MIN_SCALE && s < 1.0 && (s / STEP).fract() == 0.0, "{s}");
        // A fast frame: full resolution.
        let mut fast = PreviewScale::default();
        fast.record([1050, 810], 4.0);
        assert_eq!(fast.scale([1050, 810]), 1.0);
        // Hopeless: the smallest scale, never below it; bad figures are ignored.
        let mut slow = PreviewScale::default();
        slow.record([100, 100], 1e6);
        slow.record([100, 100], f64::NAN);
        slow.record([0, 100], 1.0);
        assert_eq!(slow.scale([1050, 810]), MIN_SCALE);
        assert_eq!(scaled([1050, 810], MIN_SCALE), [131, 101]);
        assert_eq!(scaled([3, 3], MIN_SCALE), [1, 1]);
    }
}
