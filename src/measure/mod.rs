//! Measurement on top of the engine: frame-time statistics, the error of a picture against
//! the reference, and what each effect costs. The benchmarks and the app's panels take their
//! figures from here, so a figure means the same wherever it is printed.

pub mod compare;
pub mod effects;
pub mod error;
pub mod timing;

#[derive(Debug, thiserror::Error)]
pub enum MeasureError {
    #[error(transparent)]
    Render(#[from] crate::gpu::RenderError),
    #[error(transparent)]
    Param(#[from] crate::shader::ParamError),
    #[error("comparing pictures: {0}")]
    Compare(#[from] image_compare::CompareError),
}

/// The value at quantile `q` (0..=1) of `values`, nearest rank: the smallest value with at
/// least a fraction `q` of the values at or below it. Always a value that was measured (no
/// interpolation between two frames); NaN for no values. Every published figure (medians,
/// p95) is one of these.
pub fn percentile(values: &[f64], q: f64) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let rank = (q * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}

/// The median as punos reports it: [`percentile`] at 0.5 (for an even count, the lower of
/// the two middle values).
pub fn median(values: &[f64]) -> f64 {
    percentile(values, 0.5)
}

#[cfg(test)]
mod tests {
    #[test]
    fn nearest_rank_percentiles() {
        let v: Vec<f64> = (1..=20).map(f64::from).collect();
        assert_eq!(super::percentile(&v, 0.5), 10.0);
        assert_eq!(super::percentile(&v, 0.95), 19.0);
        assert_eq!(super::percentile(&v, 1.0), 20.0);
        assert!(super::percentile(&[], 0.5).is_nan());
    }

    #[test]
    fn median_of_odd_and_even_counts() {
        assert_eq!(super::median(&[3.0, 1.0, 2.0]), 2.0);
        // Nearest rank: a measured value, the lower middle one.
        assert_eq!(super::median(&[4.0, 1.0, 3.0, 2.0]), 2.0);
    }
}
