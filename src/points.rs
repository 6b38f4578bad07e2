//! The probe's input: pattern points from CSV with header `x,y`, or footprints (a point and
//! the footprint's edges) with header `x,y,dx_x,dx_y,dy_x,dy_y`.

use std::io::Read;

/// Malformed input, located as `FILE:LINE: message`.
#[derive(Debug, thiserror::Error)]
#[error("{file}:{line}: {message}")]
pub struct PointsError {
    pub file: String,
    pub line: u64,
    pub message: String,
}

/// Reads `x,y` rows; any malformed or non-finite (in f32) value is an error naming its line,
/// and so is a coordinate whose phase at `cycles_per_unit` (of x, of y) is beyond what the
/// reduction keeps to its bound (`phase::check_phase_reach`).
pub fn read_points(
    input: impl Read,
    file: &str,
    cycles_per_unit: [f64; 2],
) -> Result<Vec<[f32; 2]>, PointsError> {
    read_rows::<2>(input, file, ["x", "y"], cycles_per_unit, |_| Ok(()))
}

/// The footprint columns: the point, then the edges dx and dy (pattern units).
pub const FOOTPRINT_COLUMNS: [&str; 6] = ["x", "y", "dx_x", "dx_y", "dy_x", "dy_y"];

/// Reads `x,y,dx_x,dx_y,dy_x,dy_y` rows, checked as [`read_points`] checks its points; so is
/// each footprint's farthest reach from 0 along each axis (|x| + (|dx_x| + |dy_x|) / 2), since
/// the filters take the pattern across the whole footprint.
pub fn read_footprints(
    input: impl Read,
    file: &str,
    cycles_per_unit: [f64; 2],
) -> Result<Vec<[f32; 6]>, PointsError> {
    read_rows::<6>(input, file, FOOTPRINT_COLUMNS, cycles_per_unit, |row| {
        for (axis, k) in cycles_per_unit.into_iter().enumerate() {
            let reach = f64::from(row[axis]).abs()
                + 0.5 * (f64::from(row[2 + axis]).abs() + f64::from(row[4 + axis]).abs());
            let name = format!("the footprint's reach in {}", FOOTPRINT_COLUMNS[axis]);
            crate::phase::check_phase_reach(&name, reach as f32, k).map_err(|e| e.to_string())?;
        }
        Ok(())
    })
}

fn read_rows<const N: usize>(
    mut input: impl Read,
    file: &str,
    columns: [&str; N],
    cycles_per_unit: [f64; 2],
    check_row: impl Fn(&[f32; N]) -> Result<(), String>,
) -> Result<Vec<[f32; N]>, PointsError> {
    let err = |line: u64, message: String| PointsError {
        file: file.to_string(),
        line,
        message,
    };
    let mut bytes = Vec::new();
    input
        .read_to_end(&mut bytes)
        .map_err(|e| err(0, format!("cannot read: {e}")))?;
    // csv's own line count skips blank lines; count from the byte offset instead.
    let line_at = |pos: Option<&csv::Position>| -> u64 {
        pos.map_or(0, |p| {
            let mut at = (p.byte() as usize).min(bytes.len());
            // A record's position includes the blank lines skipped before it.
            while at < bytes.len() && matches!(bytes[at], b'\n' | b'\r') {
                at += 1;
            }
            bytes[..at].iter().filter(|&&b| b == b'\n').count() as u64 + 1
        })
    };
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(bytes.as_slice());
    let headers = reader
        .headers()
        .map_err(|e| err(1, format!("cannot read the header: {e}")))?
        .iter()
        .collect::<Vec<_>>()
        .join(",");
    let wanted = columns.join(",");
    if headers != wanted {
        return Err(err(
            1,
            format!("the header must be `{wanted}`, found `{headers}`"),
        ));
    }
    let mut rows = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| err(line_at(e.position()), e.to_string()))?;
        let line = line_at(record.position());
        let mut row = [0.0f32; N];
        for (i, name) in columns.iter().enumerate() {
            let text = record.get(i).unwrap_or("");
            let value: f64 = text
                .parse()
                .map_err(|_| err(line, format!("{name} `{text}` is not a number")))?;
            let v32 = value as f32;
            if !v32.is_finite() {
                return Err(err(line, format!("{name} `{text}` is not a finite f32")));
            }
            if i < 2 {
                crate::phase::check_phase_reach(name, v32, cycles_per_unit[i])
                    .map_err(|e| err(line, e.to_string()))?;
            }
            row[i] = v32;
        }
        check_row(&row).map_err(|message| err(line, message))?;
        rows.push(row);
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    const K: [f64; 2] = [1.0, 1.0];

    #[test]
    fn reads_points_and_locates_errors() {
        let ok = read_points("x,y\n1, 2\n-3.5,1e3\n".as_bytes(), "p.csv", K).unwrap();
        assert_eq!(ok, vec![[1.0, 2.0], [-3.5, 1000.0]]);
        let e = read_points("x,y\n1,2\n\n3,inf\n".as_bytes(), "p.csv", K).unwrap_err();
        assert_eq!(e.to_string(), "p.csv:4: y `inf` is not a finite f32");
        assert!(read_points("".as_bytes(), "p.csv", K).is_err());
    }

    #[test]
    fn reads_footprints_and_locates_errors() {
        let text = "x,y,dx_x,dx_y,dy_x,dy_y\n1,2,0.1,0,0,0.2\n";
        let ok = read_footprints(text.as_bytes(), "f.csv", K).unwrap();
        assert_eq!(ok, vec![[1.0, 2.0, 0.1, 0.0, 0.0, 0.2]]);
        let e = read_footprints("x,y\n1,2\n".as_bytes(), "f.csv", K).unwrap_err();
        assert!(e.message.contains("x,y,dx_x,dx_y,dy_x,dy_y"), "{e}");
        let text = "x,y,dx_x,dx_y,dy_x,dy_y\n1,2,0.1,0,0,0.2\n1,2,nan,0,0,1\n";
        let e = read_footprints(text.as_bytes(), "f.csv", K).unwrap_err();
        assert_eq!(e.to_string(), "f.csv:3: dx_x `nan` is not a finite f32");
    }

    #[test]
    fn footprints_reaching_beyond_the_phase_precision_are_refused_by_line() {
        // The point is near 0, but the footprint reaches 2^27 cycles and more along y.
        let limit = crate::phase::MAX_PHASE_CYCLES as f32;
        let text = format!(
            "x,y,dx_x,dx_y,dy_x,dy_y\n0,0,1,0,0,1\n0,1,0,0,0,{}\n",
            3.0 * limit
        );
        let e = read_footprints(text.as_bytes(), "f.csv", K).unwrap_err();
        assert_eq!(e.line, 3, "{e}");
        assert!(
            e.message.starts_with("the footprint's reach in y = "),
            "{e}"
        );
        // Within it: half of each edge reaches as far as the point itself may lie.
        let text = format!(
            "x,y,dx_x,dx_y,dy_x,dy_y\n0,0,{limit},0,{limit},{}\n",
            2.0 * limit
        );
        assert!(read_footprints(text.as_bytes(), "f.csv", K).is_ok());
        let text = "x,y,dx_x,dx_y,dy_x,dy_y\n0,0,3e38,0,0,3e38\n";
        assert!(read_footprints(text.as_bytes(), "f.csv", K).is_err());
    }

    #[test]
    fn points_beyond_the_phase_precision_are_refused_by_line() {
        // 3e38 is a finite f32, but its phase is far beyond 2^27 cycles.
        let e = read_points("x,y\n1,2\n3e38,0\n".as_bytes(), "p.csv", K).unwrap_err();
        assert_eq!(e.line, 3, "{e}");
        assert!(
            e.message.contains("x = 3e38") && e.message.contains("2^27"),
            "{e}"
        );
        // The limit is |v| k <= 2^27 cycles, per axis with its own frequency.
        let k = [1e6, 1e-3];
        let edge = (crate::phase::MAX_PHASE_CYCLES / k[0]) as f32;
        let text = format!("x,y\n{edge},1e10\n");
        assert!(read_points(text.as_bytes(), "p.csv", k).is_ok());
        let text = format!("x,y\n0,0\n{},0\n", edge * 1.001);
        let e = read_points(text.as_bytes(), "p.csv", k).unwrap_err();
        assert_eq!(e.line, 3, "{e}");
        let text = format!("x,y\n0,{}\n", 2.0e11);
        assert!(read_points(text.as_bytes(), "p.csv", k)
            .unwrap_err()
            .message
            .contains("y = "));
    }
}
