//! Reference lines for the mean plots: `LABEL=FILE.csv`, x in the first column and the mean
//! search time in seconds in a column `mean_s` (e.g. the thesis's printed values).

use crate::figures::Line;

/// Why a reference line was refused.
#[derive(Debug, thiserror::Error)]
pub enum ReferenceError {
    /// The spec is not `LABEL=FILE.csv`.
    #[error("invalid reference = {0:?}: LABEL=FILE.csv")]
    Spec(String),
    /// The file is missing, unreadable or not of the expected form.
    #[error("reference {file}: {problem}")]
    File {
        /// The file named.
        file: String,
        /// What is wrong with it.
        problem: String,
    },
}

/// Reads `LABEL=FILE.csv` reference lines, in seconds (a reference has no spread).
pub fn read_references(specs: &[String]) -> Result<Vec<Line>, ReferenceError> {
    let mut lines = Vec::new();
    for spec in specs {
        let (label, file) = spec
            .split_once('=')
            .ok_or_else(|| ReferenceError::Spec(spec.clone()))?;
        let bad = |problem: String| ReferenceError::File {
            file: file.to_string(),
            problem,
        };
        let mut r = csv::Reader::from_path(file).map_err(|e| bad(e.to_string()))?;
        let headers = r.headers().map_err(|e| bad(e.to_string()))?.clone();
        let col = headers
            .iter()
            .position(|h| h == "mean_s")
            .ok_or_else(|| bad("no column mean_s".into()))?;
        let mut points = Vec::new();
        for row in r.records() {
            let row = row.map_err(|e| bad(e.to_string()))?;
            let x: f64 = row
                .get(0)
                .unwrap_or("")
                .parse()
                .map_err(|_| bad(format!("bad x in {row:?}")))?;
            let y: f64 = row
                .get(col)
                .unwrap_or("")
                .parse()
                .map_err(|_| bad(format!("bad mean_s in {row:?}")))?;
            points.push((x, y, y, y));
        }
        lines.push(Line {
            label: label.to_string(),
            points,
            reference: true,
        });
    }
    Ok(lines)
}
