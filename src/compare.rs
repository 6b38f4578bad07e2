//! Image metrics for golden tests and accuracy figures, through `image-compare`.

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
