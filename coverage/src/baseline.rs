//! A peer baseline: a general multi-vehicle routing heuristic that knows nothing of the lattice's
//! structure, on the same points from the same depot. Route first, cluster second: a nearest
//! neighbour tour through every point from the depot, improved by 2-opt (first improvement until
//! no exchange shortens it), cut into M consecutive pieces of equal tour length (Frederickson,
//! Hecht and Kim's tour splitting), each closed through the depot. Distances are T-graph shortest
//! paths, and each leg is flown along one, so the paths certify like the others.
//!
//! O(N^2) per 2-opt pass: meant for the comparison in `docs/COVERAGE.md` (N up to a few
//! thousand), not for big areas.

use crate::hex::{HexGrid, Vertex, distance, transit};

/// Largest number of points the baseline takes on.
pub const MAX_POINTS: u64 = 20_000;

/// The paths of `uavs` UAVs over `grid`, each from and back to `[0, 0]`; `None` beyond
/// [`MAX_POINTS`].
pub fn paths(grid: &HexGrid, uavs: u32) -> Option<Vec<Vec<Vertex>>> {
    if grid.points() > MAX_POINTS || uavs == 0 {
        return None;
    }
    let mut tour = nearest_neighbour(grid);
    two_opt(&mut tour);
    // Tour length up to each point, and the cuts at equal shares of the whole closed tour.
    let n = tour.len();
    let mut upto = vec![0u64; n];
    for k in 1..n {
        upto[k] = upto[k - 1] + distance(tour[k - 1], tour[k]);
    }
    let total = upto[n - 1] + distance(tour[n - 1], tour[0]);
    let m = (uavs as usize).min(n);
    let mut out = Vec::with_capacity(uavs as usize);
    let mut from = 1; // tour[0] is the depot.
    for k in 0..m {
        let share = total * (k as u64 + 1) / m as u64;
        let to = if k + 1 == m {
            n
        } else {
            upto.partition_point(|&l| l <= share).clamp(from, n)
        };
        let mut path = vec![[0, 0]];
        for &v in &tour[from..to] {
            transit(&mut path, v);
        }
        transit(&mut path, [0, 0]);
        out.push(path);
        from = to;
    }
    out.resize(uavs as usize, vec![[0, 0]]);
    Some(out)
}

/// From the depot, always to the nearest unvisited point (ties: lowest row, then column).
fn nearest_neighbour(grid: &HexGrid) -> Vec<Vertex> {
    let mut left: Vec<Vertex> = (0..grid.b)
        .flat_map(|j| (0..grid.a).map(move |i| [i, j]))
        .filter(|&v| v != [0, 0])
        .collect();
    let mut tour = Vec::with_capacity(left.len() + 1);
    tour.push([0, 0]);
    while !left.is_empty() {
        let here = tour[tour.len() - 1];
        let (k, _) = left
            .iter()
            .enumerate()
            .min_by_key(|(_, v)| (distance(here, **v), v[1], v[0]))
            .unwrap_or((0, &[0, 0]));
        tour.push(left.swap_remove(k));
    }
    tour
}

/// Reverses tour segments while that shortens the closed tour (the depot stays first).
fn two_opt(tour: &mut [Vertex]) {
    let n = tour.len();
    if n < 4 {
        return;
    }
    let mut improved = true;
    while improved {
        improved = false;
        for i in 0..n - 2 {
            for j in i + 2..n {
                let (a, b) = (tour[i], tour[i + 1]);
                let (c, d) = (tour[j], tour[(j + 1) % n]);
                if d == a {
                    continue;
                }
                let before = distance(a, b) + distance(c, d);
                let after = distance(a, c) + distance(b, d);
                if after < before {
                    tour[i + 1..=j].reverse();
                    improved = true;
                }
            }
        }
    }
}
