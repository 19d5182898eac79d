//! Prior maps for the tests of `--prior-map` and `--fire-map`: a grid with a lake (cells of
//! prior 0) and a dry side where fires are likelier.

use std::path::{Path, PathBuf};

/// Which side of the grid is dry (likelier to burn).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dry {
    /// The east: the prior grows with the column.
    East,
    /// The west: the prior falls with the column.
    West,
}

/// Whether 0-based `(x, y)` of an `a x b` grid is in the lake: the middle third of the columns
/// and of the rows.
pub fn in_lake(a: u32, b: u32, x: u32, y: u32) -> bool {
    (a / 3..a - a / 3).contains(&x) && (b / 3..b - b / 3).contains(&y)
}

/// The map's values by linear index (`y a + x`): 0 in the lake, else `0.002 (1 + k)` with `k`
/// the column counted from the wet side.
pub fn lake_values(a: u32, b: u32, dry: Dry) -> Vec<f64> {
    (0..a * b)
        .map(|i| {
            let (x, y) = (i % a, i / a);
            if in_lake(a, b, x, y) {
                return 0.0;
            }
            let k = match dry {
                Dry::East => x,
                Dry::West => a - 1 - x,
            };
            0.002 * f64::from(1 + k)
        })
        .collect()
}

/// `values` as `arson run --prior-map` reads them: the northern row first.
pub fn map_text(a: u32, b: u32, values: &[f64]) -> String {
    let mut text = String::from("# written by arson_tests::maps\n");
    for y in (0..b).rev() {
        let row: Vec<String> = (0..a)
            .map(|x| values[(y * a + x) as usize].to_string())
            .collect();
        text.push_str(&row.join(","));
        text.push('\n');
    }
    text
}

/// Writes `values` as a map file `name` in `dir`.
pub fn write_map(dir: &Path, name: &str, a: u32, b: u32, values: &[f64]) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, map_text(a, b, values))
        .unwrap_or_else(|e| panic!("writing {}: {e}", path.display()));
    path
}
