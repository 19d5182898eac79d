//! Reference lines for the mean plots: `LABEL=FILE.csv`, x in the first column and the mean
//! search time in seconds in a column `mean_search_time_s` (e.g. the thesis's printed values;
//! `mean_s`, its name before issue 35, is read too).
//!
//! The references a sweep (or merge) was given are kept in its folder as [`STORED`], so
//! `arson plot` redraws them without being told again.

use std::path::Path;

use crate::figures::Line;

/// The file of a sweep's folder that keeps the references it was given:
/// `label,x,mean_search_time_s`.
pub const STORED: &str = "references.csv";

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
            .position(|h| h == "mean_search_time_s")
            .or_else(|| headers.iter().position(|h| h == "mean_s"))
            .ok_or_else(|| bad("no column mean_search_time_s".into()))?;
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
                .map_err(|_| bad(format!("bad mean_search_time_s in {row:?}")))?;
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

/// The references kept in the sweep folder `dir` (none when it has no [`STORED`] file).
pub fn read_stored(dir: &Path) -> Result<Vec<Line>, ReferenceError> {
    let path = dir.join(STORED);
    let file = path.display().to_string();
    let bad = |problem: String| ReferenceError::File {
        file: file.clone(),
        problem,
    };
    let mut r = match csv::Reader::from_path(&path) {
        Ok(r) => r,
        Err(e) => {
            return match e.kind() {
                csv::ErrorKind::Io(io) if io.kind() == std::io::ErrorKind::NotFound => {
                    Ok(Vec::new())
                }
                _ => Err(bad(e.to_string())),
            };
        }
    };
    let headers = r.headers().map_err(|e| bad(e.to_string()))?.clone();
    let ours = ["label", "x", "mean_search_time_s"];
    if headers.iter().ne(ours) && headers.iter().ne(["label", "x", "mean_s"]) {
        return Err(bad("its columns are not label,x,mean_search_time_s".into()));
    }
    let mut lines: Vec<Line> = Vec::new();
    for row in r.records() {
        let row = row.map_err(|e| bad(e.to_string()))?;
        let number = |i: usize| -> Result<f64, ReferenceError> {
            row.get(i)
                .unwrap_or("")
                .parse()
                .map_err(|_| bad(format!("bad number in {row:?}")))
        };
        let label = row.get(0).unwrap_or("").to_string();
        let (x, y) = (number(1)?, number(2)?);
        match lines.iter_mut().find(|l| l.label == label) {
            Some(l) => l.points.push((x, y, y, y)),
            None => lines.push(Line {
                label,
                points: vec![(x, y, y, y)],
                reference: true,
            }),
        }
    }
    Ok(lines)
}

/// Keeps `given` in the sweep folder `dir` beside the references it already keeps (a label
/// given again replaces the kept one); returns them all, kept first.
pub fn store(dir: &Path, given: &[Line]) -> Result<Vec<Line>, ReferenceError> {
    let all = combined(dir, given)?;
    if given.is_empty() {
        return Ok(all);
    }
    write_lines(dir, &all)?;
    Ok(all)
}

/// The lines kept in `dir` with `given` over them (a label given again replaces its line):
/// what [`store`] keeps, without writing.
pub fn combined(dir: &Path, given: &[Line]) -> Result<Vec<Line>, ReferenceError> {
    let mut all = read_stored(dir)?;
    for line in given {
        match all.iter_mut().find(|l| l.label == line.label) {
            Some(l) => *l = line.clone(),
            None => all.push(line.clone()),
        }
    }
    Ok(all)
}

/// Writes `lines` as the references kept in `dir` (nothing when there are none), atomically.
pub fn write_lines(dir: &Path, lines: &[Line]) -> Result<(), ReferenceError> {
    if lines.is_empty() {
        return Ok(());
    }
    let path = dir.join(STORED);
    let file = path.display().to_string();
    let bad = |e: &dyn std::fmt::Display| ReferenceError::File {
        file: file.clone(),
        problem: e.to_string(),
    };
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(["label", "x", "mean_search_time_s"])
        .map_err(|e| bad(&e))?;
    for l in lines {
        for p in &l.points {
            w.write_record([l.label.clone(), p.0.to_string(), p.1.to_string()])
                .map_err(|e| bad(&e))?;
        }
    }
    let bytes = w.into_inner().map_err(|e| bad(&e))?;
    // Through a temporary file: shards sharing a folder each keep the lines they were given.
    crate::sweep::store::write_atomic(&path, &bytes).map_err(|e| bad(&e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stored_references_read_back_and_a_label_given_again_replaces_its_line() {
        let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
        assert!(
            read_stored(dir.path())
                .unwrap_or_else(|e| panic!("{e}"))
                .is_empty()
        );
        let line = |label: &str, y: f64| Line {
            label: label.into(),
            points: vec![(1.0, y, y, y), (2.0, y / 2.0, y / 2.0, y / 2.0)],
            reference: true,
        };
        store(dir.path(), &[line("a, thesis", 10.0), line("b", 4.0)])
            .unwrap_or_else(|e| panic!("{e}"));
        let all = store(dir.path(), &[line("b", 8.0)]).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(all, vec![line("a, thesis", 10.0), line("b", 8.0)]);
        assert_eq!(
            read_stored(dir.path()).unwrap_or_else(|e| panic!("{e}")),
            all
        );
        std::fs::write(dir.path().join(STORED), "x,y\n1,2\n").unwrap_or_else(|e| panic!("{e}"));
        let e = read_stored(dir.path())
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(e.contains("label,x,mean_search_time_s"), "{e}");
    }
}
