//! Shortest paths of a UAV that turns no tighter than a radius (Dubins 1957): from a pose
//! (position and heading) to another, the shortest curve of bounded curvature is one of six
//! words of three segments, each an arc of the minimum radius turning left (L) or right (R), or
//! a straight line (S): LSL, RSR, LSR, RSL, RLR, LRL. This module computes each word's length
//! in closed form and takes the shortest.
//!
//! [`shortest_to_point`] is the path to a waypoint whose arrival heading is free (turn then
//! straight, or two turns when the waypoint lies inside a turning circle), checked against the
//! pose-to-pose paths over every arrival heading.
//!
//! Groundwork of issue 37's turning UAVs (`--turn-radius-m`): not yet used by the travel times,
//! the policies or the missions. Pure: no I/O.
//!
//! The words are evaluated in the frame where the start is at the origin and the goal on the
//! positive x axis, lengths in units of the radius: `d` is the distance over the radius, `a`
//! and `b` the start and goal headings measured from the line joining them. Each word's three
//! segment lengths follow from the tangency of its circles (Shkel and Lumelsky, 2001); a word
//! whose circles have no common tangent of its kind has no path.

use std::f64::consts::TAU;

/// A position in metres and a heading in radians (counter-clockwise from the x axis).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// East, metres.
    pub x_m: f64,
    /// North, metres.
    pub y_m: f64,
    /// Heading, radians from the x axis, counter-clockwise.
    pub heading_rad: f64,
}

/// The six Dubins words.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Word {
    /// Left, straight, left.
    Lsl,
    /// Right, straight, right.
    Rsr,
    /// Left, straight, right.
    Lsr,
    /// Right, straight, left.
    Rsl,
    /// Right, left, right.
    Rlr,
    /// Left, right, left.
    Lrl,
}

impl Word {
    /// Every word, in the order [`shortest`] tries them (ties go to the first).
    pub const ALL: [Word; 6] = [
        Word::Lsl,
        Word::Rsr,
        Word::Lsr,
        Word::Rsl,
        Word::Rlr,
        Word::Lrl,
    ];
}

/// A path: its word, its three segments' lengths (metres, in flying order) and their sum.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DubinsPath {
    /// The word.
    pub word: Word,
    /// The segments' lengths, metres.
    pub segments_m: [f64; 3],
    /// Their sum, metres.
    pub length_m: f64,
}

/// `x` in `[0, 2 pi)`.
fn wrap(x: f64) -> f64 {
    let r = x.rem_euclid(TAU);
    // rem_euclid may round up to TAU itself.
    if r >= TAU { 0.0 } else { r }
}

/// Below this a negative squared straight length, or a cosine beyond 1, is rounding: a word whose
/// straight segment is of length 0 (the goal on the start's circle) keeps its path.
const ROUNDING: f64 = 1e-10;

/// `p2` as a squared length: `None` when negative beyond rounding.
fn square(p2: f64) -> Option<f64> {
    (p2 >= -ROUNDING).then(|| p2.max(0.0))
}

/// `c` as a cosine: `None` when beyond 1 by more than rounding.
fn cosine(c: f64) -> Option<f64> {
    (c.abs() <= 1.0 + ROUNDING).then(|| c.clamp(-1.0, 1.0))
}

/// The segments of `word` in units of the radius, for the normalised problem `(d, a, b)`;
/// `None` when the word has no path.
fn segments(word: Word, d: f64, a: f64, b: f64) -> Option<[f64; 3]> {
    let (sa, ca) = a.sin_cos();
    let (sb, cb) = b.sin_cos();
    let cab = (a - b).cos();
    match word {
        Word::Lsl => {
            let p2 = square(2.0 + d * d - 2.0 * cab + 2.0 * d * (sa - sb))?;
            let theta = (cb - ca).atan2(d + sa - sb);
            Some([wrap(theta - a), p2.sqrt(), wrap(b - theta)])
        }
        Word::Rsr => {
            let p2 = square(2.0 + d * d - 2.0 * cab + 2.0 * d * (sb - sa))?;
            let theta = (ca - cb).atan2(d - sa + sb);
            Some([wrap(a - theta), p2.sqrt(), wrap(theta - b)])
        }
        Word::Lsr => {
            let p2 = square(-2.0 + d * d + 2.0 * cab + 2.0 * d * (sa + sb))?;
            let p = p2.sqrt();
            let theta = (-ca - cb).atan2(d + sa + sb) - (-2.0f64).atan2(p);
            Some([wrap(theta - a), p, wrap(theta - b)])
        }
        Word::Rsl => {
            let p2 = square(-2.0 + d * d + 2.0 * cab - 2.0 * d * (sa + sb))?;
            let p = p2.sqrt();
            let theta = (ca + cb).atan2(d - sa - sb) - 2.0f64.atan2(p);
            Some([wrap(a - theta), p, wrap(b - theta)])
        }
        Word::Rlr => {
            let c = cosine((6.0 - d * d + 2.0 * cab + 2.0 * d * (sa - sb)) / 8.0)?;
            let p = wrap(TAU - c.acos());
            let t = wrap(a - (ca - cb).atan2(d - sa + sb) + p / 2.0);
            Some([t, p, wrap(a - b - t + p)])
        }
        Word::Lrl => {
            let c = cosine((6.0 - d * d + 2.0 * cab + 2.0 * d * (sb - sa)) / 8.0)?;
            let p = wrap(TAU - c.acos());
            let t = wrap(-a - (ca - cb).atan2(d + sa - sb) + p / 2.0);
            Some([t, p, wrap(b - a - t + p)])
        }
    }
}

/// The path of `word` from `from` to `to` at `radius_m` (> 0), if the word has one.
pub fn path(word: Word, from: Pose, to: Pose, radius_m: f64) -> Option<DubinsPath> {
    let (dx, dy) = (to.x_m - from.x_m, to.y_m - from.y_m);
    let d = dx.hypot(dy) / radius_m;
    let phi = if d > 0.0 { dy.atan2(dx) } else { 0.0 };
    let a = wrap(from.heading_rad - phi);
    let b = wrap(to.heading_rad - phi);
    let s = segments(word, d, a, b)?;
    let segments_m = s.map(|x| x * radius_m);
    Some(DubinsPath {
        word,
        segments_m,
        length_m: segments_m.iter().sum(),
    })
}

/// The shortest path from `from` to `to` turning no tighter than `radius_m` (> 0): the
/// shortest of the six words (one of them always has a path).
pub fn shortest(from: Pose, to: Pose, radius_m: f64) -> Option<DubinsPath> {
    Word::ALL
        .iter()
        .filter_map(|&w| path(w, from, to, radius_m))
        .fold(None, |best: Option<DubinsPath>, p| match best {
            Some(b) if b.length_m <= p.length_m => Some(b),
            _ => Some(p),
        })
}

/// A path to a point whose heading on arrival is free: a turn of the minimum radius then a
/// straight line (`LS`, `RS`), or two turns (`LR`, `RL`) when the point lies inside the circle
/// the UAV would turn on first. Its length (metres) and the heading it arrives with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToPoint {
    /// Its length, metres.
    pub length_m: f64,
    /// The heading on arrival, radians.
    pub heading_rad: f64,
}

/// The shortest path from `from` to the point `(x_m, y_m)` turning no tighter than `radius_m`
/// (> 0), the arrival heading free (what a UAV flies to its next waypoint when only the
/// waypoint is given): the shortest of the turn-then-straight and turn-then-turn paths.
pub fn shortest_to_point(from: Pose, x_m: f64, y_m: f64, radius_m: f64) -> ToPoint {
    let left = to_point_turning_left(from, x_m, y_m, radius_m);
    // Turning right is turning left in the mirror image (y and headings negated).
    let mirror = Pose {
        x_m: from.x_m,
        y_m: -from.y_m,
        heading_rad: -from.heading_rad,
    };
    let right = to_point_turning_left(mirror, x_m, -y_m, radius_m);
    let right = ToPoint {
        length_m: right.length_m,
        heading_rad: wrap(-right.heading_rad),
    };
    if left.length_m <= right.length_m {
        left
    } else {
        right
    }
}

/// The shortest path to the point that starts by turning left: `LS` (when the point lies
/// outside the left circle: leave it along the tangent through the point) or `LR` (left until
/// touching a right circle through the point: there is one when the point is 1 to 3 radii from
/// the left circle's centre), whichever is shorter. A point inside the left circle is reached
/// by turning right first (the mirror image's `LR`).
fn to_point_turning_left(from: Pose, x_m: f64, y_m: f64, r: f64) -> ToPoint {
    let (s, c) = from.heading_rad.sin_cos();
    let (cx, cy) = (from.x_m - r * s, from.y_m + r * c);
    // Where on the left circle the UAV starts, as an angle about its centre.
    let start = from.heading_rad - std::f64::consts::FRAC_PI_2;
    let (px, py) = (x_m - cx, y_m - cy);
    let dc = px.hypot(py);
    let mut best = ToPoint {
        length_m: f64::INFINITY,
        heading_rad: from.heading_rad,
    };
    if dc >= r {
        let leave = py.atan2(px) - (r / dc).min(1.0).acos();
        let arc = wrap(leave - start);
        let straight = (dc * dc - r * r).max(0.0).sqrt();
        best = ToPoint {
            length_m: r * arc + straight,
            heading_rad: wrap(leave + std::f64::consts::FRAC_PI_2),
        };
    }
    if (r..=3.0 * r).contains(&dc) {
        // The triangle of the two centres (2r apart), the point (r from the right centre, dc
        // from the left one): the angle at the left centre between the point and the right
        // centre, either side.
        let gamma = py.atan2(px);
        let cos_angle = ((3.0 * r * r + dc * dc) / (4.0 * r * dc)).clamp(-1.0, 1.0);
        let spread = cos_angle.acos();
        for side in [-1.0, 1.0] {
            let towards = gamma + side * spread;
            let (qx, qy) = (2.0 * r * towards.cos(), 2.0 * r * towards.sin());
            let first = wrap(towards - start);
            // The circles touch at angle `towards` about the left centre, `towards + pi` about
            // the right one, which the UAV follows clockwise to the point.
            let enter = towards + std::f64::consts::PI;
            let at_point = (py - qy).atan2(px - qx);
            let second = wrap(enter - at_point);
            let length_m = r * (first + second);
            if length_m < best.length_m {
                best = ToPoint {
                    length_m,
                    heading_rad: wrap(at_point - std::f64::consts::FRAC_PI_2),
                };
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// Uniform draws in [0, 1) from `seed`, one after the other.
    fn uniforms(mut state: u64) -> impl FnMut() -> f64 {
        move || {
            state = arson_protocol::keys::mix64(state);
            arson_protocol::keys::unit_f64(state)
        }
    }

    fn pose(x_m: f64, y_m: f64, heading_rad: f64) -> Pose {
        Pose {
            x_m,
            y_m,
            heading_rad,
        }
    }

    #[test]
    fn straight_ahead_is_the_distance_and_turning_back_is_a_half_circle() {
        let ahead = shortest(pose(0.0, 0.0, 0.0), pose(500.0, 0.0, 0.0), 50.0);
        assert!(
            ahead.is_some_and(|p| (p.length_m - 500.0).abs() < 1e-9),
            "{ahead:?}"
        );
        // A U-turn onto the parallel track two radii to the left: half a circle.
        let back = shortest(pose(0.0, 0.0, 0.0), pose(0.0, 100.0, PI), 50.0);
        assert!(
            back.is_some_and(|p| (p.length_m - PI * 50.0).abs() < 1e-9),
            "{back:?}"
        );
        // A quarter turn left, one radius away: LSL and LSR are both that one arc (their
        // other segments of length 0).
        let quarter = shortest(pose(0.0, 0.0, 0.0), pose(50.0, 50.0, PI / 2.0), 50.0);
        assert!(
            quarter.is_some_and(|p| (p.length_m - PI * 25.0).abs() < 1e-9),
            "{quarter:?}"
        );
    }

    #[test]
    fn every_path_ends_at_its_goal() {
        // Fly each path's segments and land on the goal pose.
        let mut next = uniforms(0x2545_f491_4f6c_dd1du64);
        for _ in 0..2000 {
            let from = pose(next() * 2000.0, next() * 2000.0, next() * TAU);
            let to = pose(next() * 2000.0, next() * 2000.0, next() * TAU);
            let r = 20.0 + next() * 300.0;
            for word in Word::ALL {
                let Some(p) = path(word, from, to, r) else {
                    continue;
                };
                let turns = match word {
                    Word::Lsl => [1.0, 0.0, 1.0],
                    Word::Rsr => [-1.0, 0.0, -1.0],
                    Word::Lsr => [1.0, 0.0, -1.0],
                    Word::Rsl => [-1.0, 0.0, 1.0],
                    Word::Rlr => [-1.0, 1.0, -1.0],
                    Word::Lrl => [1.0, -1.0, 1.0],
                };
                let (mut x, mut y, mut h) = (from.x_m, from.y_m, from.heading_rad);
                for (len, turn) in p.segments_m.iter().zip(turns) {
                    if turn == 0.0 {
                        x += len * h.cos();
                        y += len * h.sin();
                    } else {
                        let dh = turn * len / r;
                        x += turn * r * ((h + dh).sin() - h.sin());
                        y -= turn * r * ((h + dh).cos() - h.cos());
                        h += dh;
                    }
                }
                let miss = (x - to.x_m).hypot(y - to.y_m);
                let heading = (wrap(h) - wrap(to.heading_rad)).abs();
                assert!(
                    miss < 1e-6 * r,
                    "{word:?} {from:?} {to:?} {r}: {miss} m off"
                );
                assert!(
                    heading < 1e-9 || (TAU - heading) < 1e-9,
                    "{word:?}: heading {heading} off"
                );
            }
        }
    }

    /// Regression: the goal on the start's turning circle (a quarter turn, straight segment of
    /// length 0) gave a squared straight length of -4e-16, and the word had no path: the
    /// shortest came out as the other way round (5 times as long).
    #[test]
    fn a_goal_on_the_starting_circle_is_one_arc() {
        for quarter in 1..4 {
            let angle = f64::from(quarter) * PI / 2.0;
            let to = pose(50.0 * angle.sin(), 50.0 - 50.0 * angle.cos(), angle);
            let p = shortest(pose(0.0, 0.0, 0.0), to, 50.0);
            assert!(
                p.is_some_and(|p| (p.length_m - angle * 50.0).abs() < 1e-6),
                "{quarter}: {p:?}"
            );
        }
    }

    /// The path to a point, checked against the pose-to-pose paths (themselves checked against
    /// an independent implementation, below): the full path to the point with the free path's
    /// arrival heading has its length; no arrival heading gives a shorter one (720 sampled);
    /// and the least over headings (the best sample refined) equals it. Points near the start,
    /// inside its turning circles, are a third of them.
    #[test]
    fn a_path_to_a_point_is_the_shortest_over_every_arrival_heading() {
        let mut next = uniforms(0x51_7cc1_b727_220au64);
        for _ in 0..300 {
            let from = pose(next() * 1000.0, next() * 1000.0, next() * TAU);
            // Points near the start too, inside its turning circles.
            let near = next() < 0.3;
            let span = if near { 150.0 } else { 1000.0 };
            let (x, y) = (
                from.x_m + (next() - 0.5) * span,
                from.y_m + (next() - 0.5) * span,
            );
            let r = 30.0 + next() * 100.0;
            let free = shortest_to_point(from, x, y, r);
            let full =
                |h: f64| shortest(from, pose(x, y, h), r).map_or(f64::INFINITY, |p| p.length_m);
            // Its own arrival heading gives a full path of the same length.
            let at_own = full(free.heading_rad);
            assert!(
                (at_own - free.length_m).abs() <= 1e-9 * at_own.max(1.0),
                "{from:?} ({x}, {y}) {r}: free {free:?}, full at its heading {at_own}"
            );
            let samples = 720;
            let (mut best_h, mut best) = (0.0, f64::INFINITY);
            for k in 0..samples {
                let h = TAU * f64::from(k) / f64::from(samples);
                let l = full(h);
                assert!(
                    free.length_m <= l + 1e-9 * l.max(1.0),
                    "{from:?} ({x}, {y}) {r}: free {} longer than at heading {h}: {l}",
                    free.length_m
                );
                if l < best {
                    (best_h, best) = (h, l);
                }
            }
            // Golden-section refinement around the best sample.
            let step = TAU / f64::from(samples);
            let (mut lo, mut hi) = (best_h - step, best_h + step);
            let g = (5f64.sqrt() - 1.0) / 2.0;
            for _ in 0..80 {
                let (a, b) = (hi - g * (hi - lo), lo + g * (hi - lo));
                if full(a) < full(b) {
                    hi = b;
                } else {
                    lo = a;
                }
            }
            let refined = full((lo + hi) / 2.0).min(best);
            assert!(
                (refined - free.length_m).abs() <= 1e-6 * refined.max(1.0),
                "{from:?} ({x}, {y}) {r}: free {}, least full {refined}",
                free.length_m
            );
        }
    }

    /// Issue 37's check: over thousands of random pose pairs and radii, the shortest length
    /// equals an independent implementation's (the `dubins_paths` crate, a port of Andrew
    /// Walker's library with formulas arranged its own way) to 1e-9 relative.
    #[test]
    fn lengths_equal_an_independent_implementations() {
        use dubins_paths::f64::{DubinsPath as Theirs, PosRot};
        let mut next = uniforms(0x9e37_79b9_7f4a_7c15u64);
        let mut checked = 0;
        for _ in 0..5000 {
            let from = pose(next() * 2000.0, next() * 2000.0, next() * TAU);
            let to = pose(next() * 2000.0, next() * 2000.0, next() * TAU);
            let r = 20.0 + next() * 300.0;
            let ours = shortest(from, to, r).map(|p| p.length_m);
            let theirs = Theirs::shortest_from(
                PosRot::from_floats(from.x_m, from.y_m, from.heading_rad),
                PosRot::from_floats(to.x_m, to.y_m, to.heading_rad),
                r,
            )
            .map(|p| p.length())
            .ok();
            let (Some(ours), Some(theirs)) = (ours, theirs) else {
                panic!("{from:?} {to:?} {r}: ours {ours:?}, theirs {theirs:?}");
            };
            assert!(
                (ours - theirs).abs() <= 1e-9 * theirs.max(1.0),
                "{from:?} {to:?} {r}: ours {ours}, theirs {theirs}"
            );
            checked += 1;
        }
        assert_eq!(checked, 5000);
    }
}
