//! Image metrics for golden tests and accuracy figures, through `image-compare`, and an
//! error heat map.

use image::{DynamicImage, RgbaImage};

/// Structural similarity (mean SSIM, the worst of the R, G, B channels): 1 for identical
/// pictures, lower the more their structure differs.
pub fn ssim(a: &RgbaImage, b: &RgbaImage) -> Result<f64, image_compare::CompareError> {
    let (a, b) = (
        DynamicImage::ImageRgba8(a.clone()).to_rgb8(),
        DynamicImage::ImageRgba8(b.clone()).to_rgb8(),
    );
    Ok(
        image_compare::rgb_similarity_structure(&image_compare::Algorithm::MSSIMSimple, &a, &b)?
            .score,
    )
}

/// Root-mean-square difference in [0, 1] on the 8-bit sRGB values (the worst of R, G, B),
/// through `image-compare` (which scores 1 - RMSE).
pub fn rmse(a: &RgbaImage, b: &RgbaImage) -> Result<f64, image_compare::CompareError> {
    let (a, b) = (
        DynamicImage::ImageRgba8(a.clone()).to_rgb8(),
        DynamicImage::ImageRgba8(b.clone()).to_rgb8(),
    );
    Ok(1.0
        - image_compare::rgb_similarity_structure(
            &image_compare::Algorithm::RootMeanSquared,
            &a,
            &b,
        )?
        .score)
}

/// A heat map of |a - b| per pixel (largest channel), black = equal, white = 1/8 or more.
pub fn heatmap(a: &RgbaImage, b: &RgbaImage) -> RgbaImage {
    RgbaImage::from_fn(
        a.width().min(b.width()),
        a.height().min(b.height()),
        |x, y| {
            let (p, q) = (a.get_pixel(x, y), b.get_pixel(x, y));
            let d = (0..3).map(|c| p[c].abs_diff(q[c])).max().unwrap_or(0);
            let v = (d as u32 * 8).min(255) as f32 / 255.0;
            // black -> red -> yellow -> white
            let ch = |lo: f32| ((v * 3.0 - lo).clamp(0.0, 1.0) * 255.0) as u8;
            image::Rgba([ch(0.0), ch(1.0), ch(2.0), 255])
        },
    )
}
