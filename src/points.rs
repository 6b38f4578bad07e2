//! The probe's input: pattern points from CSV with header `x,y`.

use std::io::Read;

/// Malformed input, located as `FILE:LINE: message`.
#[derive(Debug, thiserror::Error)]
#[error("{file}:{line}: {message}")]
pub struct PointsError {
    pub file: String,
    pub line: u64,
    pub message: String,
}

/// Reads `x,y` rows; any malformed or non-finite (in f32) value is an error naming its line.
pub fn read_points(input: impl Read, file: &str) -> Result<Vec<[f32; 2]>, PointsError> {
    let err = |line: u64, message: String| PointsError {
        file: file.to_string(),
        line,
        message,
    };
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(input);
    let headers = reader
        .headers()
        .map_err(|e| err(1, format!("cannot read the header: {e}")))?
        .iter()
        .collect::<Vec<_>>()
        .join(",");
    if headers != "x,y" {
        return Err(err(
            1,
            format!("the header must be `x,y`, found `{headers}`"),
        ));
    }
    let mut points = Vec::new();
    for record in reader.records() {
        let record =
            record.map_err(|e| err(e.position().map_or(0, |p| p.line()), e.to_string()))?;
        let line = record.position().map_or(0, |p| p.line());
        let mut xy = [0.0f32; 2];
        for (i, name) in ["x", "y"].iter().enumerate() {
            let text = record.get(i).unwrap_or("");
            let value: f64 = text
                .parse()
                .map_err(|_| err(line, format!("{name} `{text}` is not a number")))?;
            let v32 = value as f32;
            if !v32.is_finite() {
                return Err(err(line, format!("{name} `{text}` is not a finite f32")));
            }
            xy[i] = v32;
        }
        points.push(xy);
    }
    Ok(points)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_points_and_locates_errors() {
        let ok = read_points("x,y\n1, 2\n-3.5,1e3\n".as_bytes(), "p.csv").unwrap();
        assert_eq!(ok, vec![[1.0, 2.0], [-3.5, 1000.0]]);
        let e = read_points("x,y\n1,2\n\n3,inf\n".as_bytes(), "p.csv").unwrap_err();
        assert_eq!(e.to_string(), "p.csv:4: y `inf` is not a finite f32");
        assert!(read_points("".as_bytes(), "p.csv").is_err());
    }
}
