//! Measurements printed by `punos bench`: accuracy against cost of every quality knob,
//! what each effect costs, phase precision, and the hot-reload latency.

pub mod accuracy;
pub mod effects;
pub mod phase;
pub mod plot;
pub mod reload;

/// The value at quantile `q` (0..=1) of `values`, nearest rank.
pub fn percentile(values: &[f64], q: f64) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let rank = (q * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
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
}
