//! The Flower method (thesis 3-3-2, Fig 3-9): the area is cut into M petals, wedges with their
//! apex at the depot, one per UAV; each UAV flies out through one half of its petal and back
//! through the other.
//!
//! The thesis computes Flower's cost for even M with equal triangles mirrored in the diagonal and
//! an estimate `u` of where a petal becomes too narrow for a Hamiltonian cycle; it builds none.
//! This is a buildable generalisation for any M: the points are ordered by their angle seen from
//! the depot (then by distance) and cut into M petals of equal point counts; each petal into an
//! outward half (the lower angles) and a return half. A half is swept line by line (columns or
//! rows, whichever gives the shorter path for that petal), outward from the apex for the first
//! half and back towards it for the second, each line entered at its end nearer the UAV;
//! consecutive points that are not T-graph neighbours are joined by a shortest path through the
//! grid (already visited points flown over again: that is the loss, with the turn at the far end
//! and, near the apex where petals are narrower than a line, the steps between lines).

use crate::hex::{HexGrid, Vertex, distance, transit};

/// The paths of `uavs` UAVs over `grid`, each from and back to `[0, 0]`.
pub fn paths(grid: &HexGrid, uavs: u32) -> Option<Vec<Vec<Vertex>>> {
    if grid.a < 2 || grid.b < 2 || uavs == 0 {
        return None;
    }
    let depot = grid.position_m([0, 0]);
    let mut points: Vec<(f64, f64, Vertex)> = (0..grid.b)
        .flat_map(|j| (0..grid.a).map(move |i| [i, j]))
        .map(|v| {
            let d = grid.position_m(v) - depot;
            (d.y.atan2(d.x), d.norm(), v)
        })
        .collect();
    points.sort_unstable_by(|p, q| {
        p.0.total_cmp(&q.0)
            .then(p.1.total_cmp(&q.1))
            .then(p.2.cmp(&q.2))
    });
    let n = points.len();
    let m = (uavs as usize).min(n);
    let mut out = Vec::with_capacity(uavs as usize);
    let mut start = 0;
    for k in 0..m {
        let count = n / m + usize::from(k < n % m);
        let petal: Vec<Vertex> = points[start..start + count].iter().map(|p| p.2).collect();
        start += count;
        let (outward, back) = petal.split_at(petal.len().div_ceil(2));
        let by_columns = fly(outward, back, true);
        let by_rows = fly(outward, back, false);
        out.push(if by_columns.len() <= by_rows.len() {
            by_columns
        } else {
            by_rows
        });
    }
    out.resize(uavs as usize, vec![[0, 0]]);
    Some(out)
}

/// Depot, `outward` swept line by line away from the apex, `back` towards it, depot.
fn fly(outward: &[Vertex], back: &[Vertex], by_columns: bool) -> Vec<Vertex> {
    let mut path = vec![[0, 0]];
    sweep(&mut path, outward, by_columns, false);
    sweep(&mut path, back, by_columns, true);
    transit(&mut path, [0, 0]);
    path
}

/// Visits `points` line by line (columns or rows), lines in increasing order (decreasing when
/// `towards_apex`), each line from its end nearer the current position.
fn sweep(path: &mut Vec<Vertex>, points: &[Vertex], by_columns: bool, towards_apex: bool) {
    let (line, along) = if by_columns { (0, 1) } else { (1, 0) };
    let mut sorted = points.to_vec();
    sorted.sort_unstable_by_key(|v| (v[line], v[along]));
    if towards_apex {
        sorted.reverse();
    }
    for chunk in sorted.chunk_by(|p, q| p[line] == q[line]) {
        let here = path.last().copied().unwrap_or([0, 0]);
        let (first, last) = (chunk[0], chunk[chunk.len() - 1]);
        let forward = distance(here, first) <= distance(here, last);
        let mut visit = |v: Vertex| {
            if path.last() != Some(&v) {
                transit(path, v);
            }
        };
        if forward {
            chunk.iter().for_each(|&v| visit(v));
        } else {
            chunk.iter().rev().for_each(|&v| visit(v));
        }
    }
}
