//! The Lanes method (thesis 3-3-2, Fig 3-13): the M UAVs sweep in a line formation, one lane each,
//! M rows at a time, with nested U-turns (the outer lane turns outermost) so that the paths never
//! share a point and what a right turn costs one UAV the next left turn gives back.
//!
//! Built on the grid-graph part of the T-graph (row neighbours and the point straight above), so
//! it works along the rows or, transposed, along the columns. Layout, along the rows: the sweep
//! region is columns `M..A`; band `k` is rows `k M .. k M + M`, swept to the right for even `k`
//! and to the left for odd `k`; UAV `p` takes row position `p` in even bands and `M - 1 - p` in
//! odd ones; at the right end it climbs column `A - 1 - p`, at the left end column `2 M - 1 - p`.
//! After the last band (there must be an even number of them: `2 M` divides `B`) UAV `p` flies
//! left along its row down to column `p` and descends column `p` (the return columns `0..M`),
//! then back to the depot along row 0. Its flight to its lane's start `(M, p)` and back from
//! `(p, 0)` are the only repeated points: the loss.
//!
//! Generalised: where `2 M` divides neither `B` (with `A >= 3 M`) nor, transposed, `A` (with
//! `B >= 3 M`), the largest `M' < M` that fits flies and the others stay at the depot; `None` when
//! not even one UAV fits (the Hamiltonian cycle or Boxes cover such grids).

use crate::hex::{Vertex, transit};

/// The paths of `uavs` UAVs over the `a x b` grid, each from and back to `[0, 0]`.
pub fn paths(a: u32, b: u32, uavs: u32) -> Option<Vec<Vec<Vertex>>> {
    let fits = |width: u32, height: u32, m: u32| height.is_multiple_of(2 * m) && width >= 3 * m;
    let (m, transposed) = (1..=uavs).rev().find_map(|m| {
        if fits(a, b, m) {
            Some((m, false))
        } else if fits(b, a, m) {
            Some((m, true))
        } else {
            None
        }
    })?;
    let (width, height) = if transposed { (b, a) } else { (a, b) };
    let at = |u: u32, v: u32| if transposed { [v, u] } else { [u, v] };
    let bands = height / m;
    let mut out = Vec::with_capacity(uavs as usize);
    for p in 0..m {
        let mut path = vec![[0, 0]];
        transit(&mut path, at(m, p));
        for k in 0..bands {
            let rightward = k % 2 == 0;
            let v = k * m + if rightward { p } else { m - 1 - p };
            let last = k + 1 == bands;
            if rightward {
                let from = if k == 0 { m } else { 2 * m - 1 - p };
                let to = width - 1 - p;
                extend(&mut path, (from..=to).map(|u| at(u, v)));
                let next = (k + 1) * m + (m - 1 - p);
                extend(&mut path, (v + 1..=next).map(|w| at(to, w)));
            } else {
                let to = if last { p } else { 2 * m - 1 - p };
                extend(&mut path, (to..=width - 1 - p).rev().map(|u| at(u, v)));
                if last {
                    extend(&mut path, (0..v).rev().map(|w| at(p, w)));
                } else {
                    let next = (k + 1) * m + p;
                    extend(&mut path, (v + 1..=next).map(|w| at(to, w)));
                }
            }
        }
        transit(&mut path, [0, 0]);
        out.push(path);
    }
    out.resize(uavs as usize, vec![[0, 0]]);
    Some(out)
}

/// Appends the points of `more`, leaving out one that repeats the path's last point.
fn extend(path: &mut Vec<Vertex>, more: impl Iterator<Item = Vertex>) {
    for v in more {
        if path.last() != Some(&v) {
            path.push(v);
        }
    }
}
