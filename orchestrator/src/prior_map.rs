//! Per-cell maps of fire probability (issue 19): the prior every UAV starts from
//! (`--prior-map`) and the map the world draws its fires from (`--fire-map`, by default the
//! prior map). A map is text: `B` lines of `A` comma-separated probabilities, the first line the
//! northern row `b = B` and the last the southern row `b = 1`, west to east along each line (the
//! grid as it is drawn, like a raster image); blank lines and lines starting with `#` are
//! skipped. Probabilities are in `[0, 1)`: a cell of 0 holds no fire and is never flown to.

use std::path::Path;
use std::sync::Arc;

use arson_agents::grid::Grid;
use arson_agents::prior::PriorMap;

use crate::input::{ReadError, read_text};

/// Largest map file, in bytes: 256 MiB.
pub const MAX_MAP_BYTES: u64 = 256 << 20;

/// A map read from a file, with the path it came from (which the configuration's outputs name).
#[derive(Debug, Clone, PartialEq)]
pub struct MapFile {
    /// The path as given.
    pub path: String,
    /// The values, checked.
    pub map: Arc<PriorMap>,
}

/// Why a map file was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MapFileError {
    /// The file could not be read.
    #[error("cannot read it: {0}")]
    Read(#[from] ReadError),
    /// Its contents are not a map of the grid.
    #[error("{0}")]
    Map(#[from] MapError),
}

/// Reads the map at `path` for `grid`, requiring at least `fires` cells above 0.
pub fn read(path: &str, grid: &Grid, fires: u32) -> Result<MapFile, MapFileError> {
    let text = read_text(Path::new(path), MAX_MAP_BYTES, "map file")?;
    let values = parse(&text, grid.a, grid.b, fires)?;
    // `parse` checked what `PriorMap` checks: the length, each value, some above 0.
    let map = PriorMap::new(grid, values).map_err(|_| MapError::TooFewCells {
        needed: fires.max(1),
    })?;
    Ok(MapFile {
        path: path.to_string(),
        map: Arc::new(map),
    })
}

/// Why a map was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MapError {
    /// Not as many rows as the grid has.
    #[error(
        "{rows} rows of numbers; the {a}x{b} grid needs {b} (the first line is row b = {b}, the north)"
    )]
    Rows {
        /// Rows found.
        rows: usize,
        /// Grid width `A`.
        a: u32,
        /// Grid height `B`.
        b: u32,
    },
    /// A row of the wrong length.
    #[error("line {line}: {values} values; the grid is {a} cells wide")]
    Columns {
        /// The line, 1-based in the file.
        line: usize,
        /// Values on it.
        values: usize,
        /// Grid width `A`.
        a: u32,
    },
    /// A value that is not a probability below 1.
    #[error("line {line}, value {column}: {text:?} is invalid: a probability, 0 <= p < 1")]
    Value {
        /// The line, 1-based in the file.
        line: usize,
        /// The value, 1-based along the line.
        column: usize,
        /// As written.
        text: String,
    },
    /// Every cell is 0: there is nowhere a fire could be.
    #[error("every cell is 0: a map needs at least {needed} cell(s) above 0 for the fires")]
    TooFewCells {
        /// Cells above 0 needed (the fires).
        needed: u32,
    },
}

/// Reads a map for an `a x b` grid, in linear index order (`i = (b - 1) A + (a - 1)`), and
/// requires at least `fires` cells above 0.
pub fn parse(text: &str, a: u32, b: u32, fires: u32) -> Result<Vec<f64>, MapError> {
    let rows: Vec<(usize, &str)> = text
        .lines()
        .enumerate()
        .map(|(k, l)| (k + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'))
        .collect();
    if rows.len() != b as usize {
        return Err(MapError::Rows {
            rows: rows.len(),
            a,
            b,
        });
    }
    let mut map = vec![0.0; a as usize * b as usize];
    for (k, (line, row)) in rows.iter().enumerate() {
        let values: Vec<&str> = row.split(',').map(str::trim).collect();
        if values.len() != a as usize {
            return Err(MapError::Columns {
                line: *line,
                values: values.len(),
                a,
            });
        }
        // The first row is the northern one, b = B.
        let y = b as usize - 1 - k;
        for (x, text) in values.iter().enumerate() {
            let p: f64 = text
                .parse()
                .ok()
                .filter(|p: &f64| (0.0..1.0).contains(p))
                .ok_or_else(|| MapError::Value {
                    line: *line,
                    column: x + 1,
                    text: (*text).to_string(),
                })?;
            map[y * a as usize + x] = p;
        }
    }
    if (map.iter().filter(|&&p| p > 0.0).count() as u64) < u64::from(fires.max(1)) {
        return Err(MapError::TooFewCells {
            needed: fires.max(1),
        });
    }
    Ok(map)
}

/// `map` (linear index order over an `a x b` grid) as [`parse`] reads it: the northern row
/// first, each value written exactly (Rust's shortest round-trip form). `comment` lines go first,
/// each behind `# `.
pub fn to_text(map: &[f64], a: u32, comment: &[String]) -> String {
    let a = a.max(1) as usize;
    let mut text = String::new();
    for line in comment {
        text.push_str("# ");
        text.push_str(line);
        text.push('\n');
    }
    for row in map.chunks(a).rev() {
        let values: Vec<String> = row.iter().map(f64::to_string).collect();
        text.push_str(&values.join(","));
        text.push('\n');
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_written_reads_back_to_the_same_map() {
        let map = [0.0, 0.5, 0.05, 0.1, 1.0 / 3.0, 0.3];
        let text = to_text(&map, 3, &["zones.geojson".into()]);
        assert!(text.starts_with("# zones.geojson\n0.1,0.3333333333333333,0.3\n"));
        assert_eq!(parse(&text, 3, 2, 1), Ok(map.to_vec()));
    }

    #[test]
    fn the_first_line_is_the_north_and_bad_maps_are_refused_by_line() {
        let text = "# a 3x2 grid\n0.1, 0.2, 0.3\n\n0, 0.5, 0.05\n";
        let map = parse(text, 3, 2, 1).unwrap_or_else(|e| panic!("{e}"));
        // Row b = 1 (the last line) first.
        assert_eq!(map, [0.0, 0.5, 0.05, 0.1, 0.2, 0.3]);
        assert_eq!(
            parse("0.1,0.2,0.3\n", 3, 2, 1),
            Err(MapError::Rows {
                rows: 1,
                a: 3,
                b: 2
            })
        );
        assert_eq!(
            parse("0.1,0.2\n0.1,0.2,0.3\n", 3, 2, 1),
            Err(MapError::Columns {
                line: 1,
                values: 2,
                a: 3
            })
        );
        assert_eq!(
            parse("0.1,0.2,0.3\n0.1,1,0.3\n", 3, 2, 1),
            Err(MapError::Value {
                line: 2,
                column: 2,
                text: "1".into()
            })
        );
        assert!(matches!(
            parse("0.1,x,0.3\n0.1,0.2,0.3\n", 3, 2, 1),
            Err(MapError::Value { column: 2, .. })
        ));
        assert_eq!(
            parse("0,0,0\n0,0.5,0\n", 3, 2, 2),
            Err(MapError::TooFewCells { needed: 2 })
        );
    }
}
