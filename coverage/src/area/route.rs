//! Legs that go around the no-fly zones: a straight line where it meets no hole's interior (a
//! leg may run along a shore or touch a corner), else the shortest way around, found on the
//! visibility graph of the holes' convex corners (a shortest path around polygonal obstacles
//! bends only there).

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use geo::algorithm::coordinate_position::CoordPos;
use geo::algorithm::dimensions::Dimensions;
use geo::{BoundingRect, Coord, Line, Polygon, Rect, Relate, Winding};

/// Plans legs around a set of holes.
#[derive(Debug, Clone)]
pub struct Router {
    holes: Vec<(Polygon<f64>, Rect<f64>)>,
    /// The holes' convex corners.
    nodes: Vec<[f64; 2]>,
    /// Per node, the nodes it sees and how far they are, metres.
    sees: Vec<Vec<(usize, f64)>>,
}

fn dist(p: [f64; 2], q: [f64; 2]) -> f64 {
    (p[0] - q[0]).hypot(p[1] - q[1])
}

impl Router {
    /// The router around `holes` (polygons without holes of their own).
    pub fn new(holes: &[Polygon<f64>]) -> Router {
        let holes: Vec<(Polygon<f64>, Rect<f64>)> = holes
            .iter()
            .filter_map(|h| Some((h.clone(), h.bounding_rect()?)))
            .collect();
        let mut nodes = Vec::new();
        for (hole, _) in &holes {
            let mut ring: Vec<Coord<f64>> = hole.exterior().0.clone();
            ring.pop(); // The closing repeat of the first corner.
            if hole.exterior().is_cw() {
                ring.reverse();
            }
            let n = ring.len();
            for k in 0..n {
                let (a, b, c) = (ring[(k + n - 1) % n], ring[k], ring[(k + 1) % n]);
                // Counter-clockwise ring: a left turn at b is a convex corner.
                let turn = (b.x - a.x) * (c.y - b.y) - (b.y - a.y) * (c.x - b.x);
                if turn > 0.0 {
                    nodes.push([b.x, b.y]);
                }
            }
        }
        let mut router = Router {
            holes,
            sees: vec![Vec::new(); nodes.len()],
            nodes,
        };
        for a in 0..router.nodes.len() {
            for b in a + 1..router.nodes.len() {
                let (p, q) = (router.nodes[a], router.nodes[b]);
                if router.clear(p, q) {
                    let d = dist(p, q);
                    router.sees[a].push((b, d));
                    router.sees[b].push((a, d));
                }
            }
        }
        router
    }

    /// Whether the segment `p`-`q` meets no hole's interior.
    pub fn clear(&self, p: [f64; 2], q: [f64; 2]) -> bool {
        let line = Line::new(Coord { x: p[0], y: p[1] }, Coord { x: q[0], y: q[1] });
        let (lo_x, hi_x) = (p[0].min(q[0]), p[0].max(q[0]));
        let (lo_y, hi_y) = (p[1].min(q[1]), p[1].max(q[1]));
        self.holes.iter().all(|(hole, bx)| {
            let apart =
                hi_x < bx.min().x || lo_x > bx.max().x || hi_y < bx.min().y || lo_y > bx.max().y;
            apart || line.relate(hole).get(CoordPos::Inside, CoordPos::Inside) == Dimensions::Empty
        })
    }

    /// The way from `p` to `q`: the corners it bends at, then `q` (`p` left out). `None` if no
    /// way exists (`p` or `q` inside a hole).
    pub fn leg(&self, p: [f64; 2], q: [f64; 2]) -> Option<Vec<[f64; 2]>> {
        if self.clear(p, q) {
            return Some(vec![q]);
        }
        // Dijkstra from p over the corners to q; node indices: corners, then p, then q.
        let n = self.nodes.len();
        let (src, dst) = (n, n + 1);
        let at = |k: usize| match k {
            k if k < n => self.nodes[k],
            k if k == src => p,
            _ => q,
        };
        let to_q: Vec<Option<f64>> = self
            .nodes
            .iter()
            .map(|&c| self.clear(c, q).then(|| dist(c, q)))
            .collect();
        let mut best = vec![f64::INFINITY; n + 2];
        let mut from = vec![usize::MAX; n + 2];
        let mut heap = BinaryHeap::new();
        best[src] = 0.0;
        heap.push(Visit(0.0, src));
        while let Some(Visit(d, k)) = heap.pop() {
            if d > best[k] || k == dst {
                if k == dst {
                    break;
                }
                continue;
            }
            let mut relax = |next: usize, step: f64, heap: &mut BinaryHeap<Visit>| {
                if d + step < best[next] {
                    best[next] = d + step;
                    from[next] = k;
                    heap.push(Visit(d + step, next));
                }
            };
            if k == src {
                for (c, &corner) in self.nodes.iter().enumerate() {
                    if self.clear(p, corner) {
                        relax(c, dist(p, corner), &mut heap);
                    }
                }
            } else {
                for &(c, step) in &self.sees[k] {
                    relax(c, step, &mut heap);
                }
                if let Some(step) = to_q[k] {
                    relax(dst, step, &mut heap);
                }
            }
        }
        if !best[dst].is_finite() {
            return None;
        }
        let mut way = vec![q];
        let mut k = from[dst];
        while k != src {
            way.push(at(k));
            k = from[k];
        }
        way.reverse();
        Some(way)
    }

    /// Length of [`Router::leg`], metres.
    pub fn length_m(&self, p: [f64; 2], q: [f64; 2]) -> Option<f64> {
        let way = self.leg(p, q)?;
        let mut here = p;
        let mut total = 0.0;
        for w in way {
            total += dist(here, w);
            here = w;
        }
        Some(total)
    }
}

/// A heap entry: distance so far, node; the nearest first.
#[derive(Debug, PartialEq)]
struct Visit(f64, usize);

impl Eq for Visit {}

impl Ord for Visit {
    fn cmp(&self, other: &Self) -> Ordering {
        other.0.total_cmp(&self.0).then(other.1.cmp(&self.1))
    }
}

impl PartialOrd for Visit {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::area::tests::field_with_lake;

    #[test]
    fn a_leg_across_the_lake_goes_round_its_nearer_corners() {
        let area = field_with_lake();
        let router = Router::new(area.holes());
        // Along the south shore: straight.
        assert_eq!(
            router.leg([300.0, 200.0], [700.0, 200.0]),
            Some(vec![[700.0, 200.0]])
        );
        // Across the middle, below the centre line: round the two southern corners.
        let way = router
            .leg([300.0, 290.0], [700.0, 290.0])
            .unwrap_or_else(|| panic!("a way"));
        assert_eq!(way, vec![[350.0, 200.0], [650.0, 200.0], [700.0, 290.0]]);
        let expected = 2.0 * 50f64.hypot(90.0) + 300.0;
        let length = router
            .length_m([300.0, 290.0], [700.0, 290.0])
            .unwrap_or_else(|| panic!("a way"));
        assert!((length - expected).abs() < 1e-9);
        // From inside the lake there is no way out.
        assert_eq!(router.leg([500.0, 300.0], [900.0, 300.0]), None);
    }
}
