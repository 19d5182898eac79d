//! A Hamiltonian cycle of the `A x B` T-graph for every `A, B >= 2` (thesis section 3-3-2, single
//! robot), starting and ending at `W_hexa(1,1)`: `N` edges of `sqrt(3) r`, the lower bound.
//!
//! The T-graph contains the grid graph (row neighbours and the point straight above), so:
//! - `B` even: snake along the rows over columns `1..A`, back down column 0;
//! - `B` odd, `A` even: snake along the columns over rows `1..B`, back along row 0;
//! - both odd (the grid graph has no Hamiltonian cycle then: it is bipartite with an odd number of
//!   vertices): snake along rows `0..B-3` over columns `1..A`, sweep row `B - 3` to the right,
//!   zigzag back left over the top two rows, and leave the zigzag's end `(1, B - 2)` by the
//!   diagonal to `(0, B - 1)` (odd rows have a diagonal to the upper left), then down column 0.
//!
//! These are the four parity cases of the thesis's Fig 3-7 (even/even and odd A/even B share the
//! first construction).

use crate::hex::Vertex;

/// The cycle over the `a x b` rectangle whose lower-left point is `[x0, y0]`, as its vertices in
/// flying order from `[x0, y0]`, which is repeated at the end (`a b + 1` entries). `None` if
/// `a < 2`, `b < 2`, or `y0` is odd (the one diagonal it may use depends on the row's parity).
pub fn cycle(x0: u32, y0: u32, a: u32, b: u32) -> Option<Vec<Vertex>> {
    if a < 2 || b < 2 || !y0.is_multiple_of(2) {
        return None;
    }
    let mut path = Vec::with_capacity(a as usize * b as usize + 1);
    let mut push = |i: u32, j: u32| path.push([x0 + i, y0 + j]);
    if b.is_multiple_of(2) {
        push(0, 0);
        snake_rows(&mut push, b, a);
        for j in (0..b).rev() {
            push(0, j);
        }
    } else if a.is_multiple_of(2) {
        for j in 0..b {
            push(0, j);
        }
        for i in 1..a {
            if i % 2 == 1 {
                for j in (1..b).rev() {
                    push(i, j);
                }
            } else {
                for j in 1..b {
                    push(i, j);
                }
            }
        }
        for i in (0..a).rev() {
            push(i, 0);
        }
    } else {
        // Both odd (a, b >= 3).
        push(0, 0);
        snake_rows(&mut push, b - 3, a);
        for i in 1..a {
            push(i, b - 3);
        }
        // Columns a-1 down to 1 over rows b-2, b-1: up in the first, down in the next, ...
        for (k, i) in (1..a).rev().enumerate() {
            if k % 2 == 0 {
                push(i, b - 2);
                push(i, b - 1);
            } else {
                push(i, b - 1);
                push(i, b - 2);
            }
        }
        // At (1, b - 2), an odd row: its diagonal reaches (0, b - 1).
        for j in (0..b).rev() {
            push(0, j);
        }
    }
    Some(path)
}

/// Rows `0..rows` over columns `1..a`: left to right in even rows, right to left in odd ones.
fn snake_rows(push: &mut impl FnMut(u32, u32), rows: u32, a: u32) {
    for j in 0..rows {
        if j % 2 == 0 {
            for i in 1..a {
                push(i, j);
            }
        } else {
            for i in (1..a).rev() {
                push(i, j);
            }
        }
    }
}
