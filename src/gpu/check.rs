//! The plain weave's check on the CPU side: the bands it draws (zero width and the
//! footprints, with their bounds), how a running check stands, and the verdict on its values.
//! The drawing is `Renderer::start_plain_weave_check` (probe.rs).

use super::error::RenderError;
use super::readback::PendingRead;
use crate::shader::CheckBand;

/// How the plain weave's check stands for one set of parameter values.
pub(super) enum CheckState {
    /// Drawn, its values on their way back.
    Running(PendingRead),
    /// `Err(why)` where the analytic filter is not the loaded pattern.
    Done(Result<(), String>),
}

/// The verdict of a running check once its values are back (None while they are not);
/// `wait` blocks for them (native only).
pub(super) fn finish_check(
    device: &wgpu::Device,
    read: &PendingRead,
    wait: bool,
) -> Result<Option<Result<(), String>>, RenderError> {
    let Some(bytes) = read.poll(device, wait) else {
        return Ok(None);
    };
    let values: Vec<[f32; 4]> = bytemuck::pod_collect_to_vec(&bytes?);
    Ok(Some(plain_weave_verdict(&check_bands(), &values)))
}

/// The check's values: the bits of 32-bit floats (`float_bits` in the shader), in a target
/// every adapter renders, float targets or not.
pub(super) const CHECK_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Uint;

/// What a texel holds where no band drew it.
pub(super) const UNDRAWN: f32 = f32::MAX;

/// The check's target is this many phases wide; its bands lie one below the other.
pub(super) const CHECK_COLUMNS: u32 = 64;

/// Rows of the zero-width band (a 64 x 64 grid of phases over one repeat) and of each
/// footprint's band (256 phases, sheared so their offsets from the jump lines all differ).
const POINT_ROWS: u32 = 64;
const FOOTPRINT_ROWS: u32 = 4;

/// The quadrature over a footprint: a Fibonacci lattice of F_16 = 987 points, step F_15.
/// The weave's jump lines cross a footprint at every angle; such a lattice misses a line's
/// integral by O(log n / n) where a 32 x 32 grid aligned with it misses by half a strip,
/// 1/64 of the jump (0.67 in height at r = 1).
const LATTICE: [u32; 2] = [987, 610];

/// A footprint the filter is compared at: its edges in repeats, and how far the filter and
/// the quadrature may differ there (height, slope per repeat along x and y, warp share).
pub(super) struct CheckFootprint {
    pub dx: [f32; 2],
    pub dy: [f32; 2],
    pub bound: [f32; 4],
}

/// At zero width the two formulations differ by f32 rounding alone (below 1e-6 for the
/// seed); an edit that moves the weave moves it by far more at some point of the grid:
/// height and warp share to 2e-3, the slope per repeat (up to 2 pi) to 2e-2.
const POINT_BOUND: [f32; 4] = [2e-3, 2e-2, 2e-2, 2e-3];

/// The footprints: narrow ones, cut at the jump (reaching under a quarter repeat in e:
/// `is_wide`), and wide ones, filtered whole; aligned with the weave and turned, square and
/// long (grazing). Over a footprint the filter is exact only to its approximations (a
/// piece's box, the separable rest), so each bound is twice the seed's worst there over
/// r 0..100, s_o 0.001..1e5 and bl_harmonics 0..32 (lavapipe; the check filters with all 32
/// harmonics). The long cut footprint is the filter's worst: 0.048 in height, 0.30 in slope.
pub(super) const FOOTPRINTS: [CheckFootprint; 7] = [
    CheckFootprint {
        dx: [0.05, 0.0],
        dy: [0.0, 0.05],
        bound: [0.002, 0.005, 0.012, 0.002],
    },
    CheckFootprint {
        dx: [0.12, 0.04],
        dy: [-0.03, 0.18],
        bound: [0.0025, 0.017, 0.04, 0.01],
    },
    CheckFootprint {
        dx: [0.8, 0.12],
        dy: [-0.04, 0.24],
        bound: [0.1, 0.6, 0.05, 0.14],
    },
    CheckFootprint {
        dx: [0.3, 0.0],
        dy: [0.0, 0.6],
        bound: [0.0035, 0.025, 0.0125, 0.03],
    },
    CheckFootprint {
        dx: [0.94, 0.342],
        dy: [-0.058, 0.16],
        bound: [0.003, 0.02, 0.042, 0.055],
    },
    CheckFootprint {
        dx: [2.0, 0.5],
        dy: [-0.3, 1.2],
        bound: [0.011, 0.066, 0.04, 0.026],
    },
    CheckFootprint {
        dx: [0.2, 0.0],
        dy: [0.0, 3.0],
        bound: [0.005, 0.03, 0.0375, 0.007],
    },
];

/// The bands: zero width first, then one per footprint.
pub(super) fn check_bands() -> Vec<CheckBand> {
    let mut bands = vec![([0.0f32; 2], [0.0f32; 2], POINT_ROWS, [1, 0], 0.0)];
    bands.extend(
        FOOTPRINTS
            .iter()
            .map(|f| (f.dx, f.dy, FOOTPRINT_ROWS, LATTICE, 0.618_034)),
    );
    let total: u32 = bands.iter().map(|b| b.2).sum();
    let mut first = 0;
    bands
        .into_iter()
        .map(|(dx, dy, rows, [points, step], shear)| {
            let band = CheckBand {
                footprint: [dx[0], dx[1], dy[0], dy[1]],
                rows: [
                    first as f32,
                    rows as f32,
                    CHECK_COLUMNS as f32,
                    total as f32,
                ],
                lattice: [points as f32, step as f32, shear, 0.0],
            };
            first += rows;
            band
        })
        .collect()
}

/// The verdict on the check's values (height, slope x, slope y, warp differences), band by
/// band, texel by texel.
fn plain_weave_verdict(bands: &[CheckBand], values: &[[f32; 4]]) -> Result<(), String> {
    let columns = CHECK_COLUMNS as usize;
    let drawn = values.iter().flatten().any(|v| *v != 0.0);
    let bounds = std::iter::once(POINT_BOUND).chain(FOOTPRINTS.iter().map(|f| f.bound));
    for (band, bound) in bands.iter().zip(bounds) {
        let (first, rows) = (band.rows[0] as usize, band.rows[1] as usize);
        let zero_width = band.footprint == [0.0; 4];
        let texels = values.get(first * columns..(first + rows) * columns);
        let Some(texels) = texels.filter(|t| drawn && t.iter().flatten().all(|v| *v != UNDRAWN))
        else {
            return Err("the check of the analytic filter drew nothing on this adapter".into());
        };
        let bad = texels
            .iter()
            .enumerate()
            .find(|(_, d)| !d.iter().zip(bound).all(|(d, b)| d.abs() <= b));
        if let Some((i, d)) = bad {
            let (col, row) = ((i % columns) as f32, (i / columns) as f32);
            let t = [
                (col + 0.37) / columns as f32,
                ((row + 0.61) / rows as f32 + col * band.lattice[2]).fract(),
            ];
            let over = if zero_width {
                String::new()
            } else {
                let f = band.footprint;
                format!(
                    " averaged over the footprint dx ({:.3}, {:.3}), dy ({:.3}, {:.3}) repeats",
                    f[0], f[1], f[2], f[3]
                )
            };
            return Err(format!(
                "the loaded pattern is not the plain weave the analytic filter is exact for: at phase \
                 ({:.3}, {:.3}) of a repeat{over} they differ by {:.3} in height, ({:.3}, {:.3}) in \
                 slope and {:.3} in the warp's share",
                t[0], t[1], d[0], d[1], d[2], d[3]
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_verdict_names_the_first_point_that_differs() {
        let bands = check_bands();
        let rows: u32 = bands.iter().map(|b| b.rows[1] as u32).sum();
        assert_eq!(rows, POINT_ROWS + FOOTPRINTS.len() as u32 * FOOTPRINT_ROWS);
        assert_eq!(bands[0].footprint, [0.0; 4]);
        let n = (rows * CHECK_COLUMNS) as usize;
        let mut values = vec![[1e-5f32; 4]; n];
        assert_eq!(plain_weave_verdict(&bands, &values), Ok(()));
        values[70][2] = 0.5;
        let why = plain_weave_verdict(&bands, &values).unwrap_err();
        assert!(why.contains("0.500) in"), "{why}");
        assert!(!why.contains("footprint"), "{why}");
        values[70][2] = f32::NAN;
        assert!(plain_weave_verdict(&bands, &values).is_err());
        // Within the footprints' bound there, beyond the points'.
        values[70][2] = 1e-5;
        let in_footprint = (POINT_ROWS * CHECK_COLUMNS) as usize + 3;
        values[in_footprint][0] = 0.0015;
        assert_eq!(plain_weave_verdict(&bands, &values), Ok(()));
        values[in_footprint][0] = 0.0025;
        let why = plain_weave_verdict(&bands, &values).unwrap_err();
        assert!(why.contains("footprint dx (0.050, 0.000)"), "{why}");
        // Nothing drawn (a target the adapter could not draw), or one band left out.
        assert!(plain_weave_verdict(&bands, &vec![[0.0; 4]; n]).is_err());
        values[in_footprint][0] = UNDRAWN;
        let why = plain_weave_verdict(&bands, &values).unwrap_err();
        assert!(why.contains("drew nothing"), "{why}");
    }
}
