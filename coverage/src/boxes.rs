//! The Boxes method (thesis 3-3-2, Fig 3-8): the columns are split into M vertical strips, one
//! per UAV; each UAV flies along row 0 from the depot to its strip's lower-left point, flies the
//! strip's Hamiltonian cycle, and comes back.
//!
//! Generalised beyond the thesis's assumption that M divides A: the strips are as equal as
//! possible (the first `A mod M` one column wider). A strip needs two columns for a cycle, so with
//! more than `A / 2` UAVs the `A / 2` strips are cut into boxes stacked up the strip, of an even
//! number of rows each (the last may have one more): the UAVs go to the strips in turn, and each
//! flies along row 0 and up the strip's first column to its box, its box's cycle, and back. With
//! more than `(A / 2) (B / 2)` UAVs the rest stay at the depot. The transit costs `2 x0` edges for
//! the strip starting at column `x0` (`A (M - 1)` in all when M divides A, the thesis's (3-26)),
//! plus `2 y0` for a box starting at row `y0`.

use crate::hamiltonian::cycle;
use crate::hex::Vertex;

/// The paths of `uavs` UAVs over the `a x b` grid (`a, b >= 2`), each from and back to `[0, 0]`.
pub fn paths(a: u32, b: u32, uavs: u32) -> Option<Vec<Vec<Vertex>>> {
    if a < 2 || b < 2 || uavs == 0 {
        return None;
    }
    let strips = uavs.min(a / 2);
    // UAVs per strip: as equal as possible, at most one box per two rows.
    let per_strip = |s: u32| (uavs / strips + u32::from(s < uavs % strips)).min(b / 2);
    let (base, wider) = (a / strips, a % strips);
    let mut out = Vec::with_capacity(uavs as usize);
    let mut x0 = 0;
    for s in 0..strips {
        let width = base + u32::from(s < wider);
        let boxes = per_strip(s);
        // Boxes of 2-row units, as equal as possible; the last takes an odd row left over.
        let units = b / 2;
        let mut y0 = 0;
        for k in 0..boxes {
            let mut height = 2 * (units / boxes + u32::from(k < units % boxes));
            if k + 1 == boxes {
                height = b - y0;
            }
            let mut path: Vec<Vertex> = (0..x0).map(|i| [i, 0]).collect();
            path.extend((0..y0).map(|j| [x0, j]));
            path.extend(cycle(x0, y0, width, height)?);
            path.extend((0..y0).rev().map(|j| [x0, j]));
            path.extend((0..x0).rev().map(|i| [i, 0]));
            out.push(path);
            y0 += height;
        }
        x0 += width;
    }
    out.resize(uavs as usize, vec![[0, 0]]);
    Some(out)
}
