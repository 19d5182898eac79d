//! The Boxes method (thesis 3-3-2, Fig 3-8): the columns are split into M vertical strips, one
//! per UAV; each UAV flies along row 0 from the depot to its strip's lower-left point, flies the
//! strip's Hamiltonian cycle, and comes back.
//!
//! Generalised beyond the thesis's assumption that M divides A: the strips are as equal as
//! possible (the first `A mod M` one column wider), and since a strip needs two columns for a
//! cycle, at most `A / 2` UAVs get one; the others stay at the depot. The transit along row 0
//! costs `2 x0` edges for the strip starting at column `x0`: `A (M - 1)` in all when M divides A,
//! the thesis's (3-26).

use super::hamiltonian::cycle;
use super::hex::Vertex;

/// The paths of `uavs` UAVs over the `a x b` grid (`a, b >= 2`), each from and back to `[0, 0]`.
pub fn paths(a: u32, b: u32, uavs: u32) -> Option<Vec<Vec<Vertex>>> {
    if a < 2 || b < 2 || uavs == 0 {
        return None;
    }
    let strips = uavs.min(a / 2);
    let (base, wider) = (a / strips, a % strips);
    let mut out = Vec::with_capacity(uavs as usize);
    let mut x0 = 0;
    for m in 0..strips {
        let width = base + u32::from(m < wider);
        let mut path: Vec<Vertex> = (0..x0).map(|i| [i, 0]).collect();
        path.extend(cycle(x0, width, b)?);
        path.extend((0..x0).rev().map(|i| [i, 0]));
        out.push(path);
        x0 += width;
    }
    out.resize(uavs as usize, vec![[0, 0]]);
    Some(out)
}
