//! The validity check of a coverage plan, written apart from the code that builds plans: it reads
//! only the paths in metres and the grid's size and radius, and re-derives the observation points
//! from MODEL section 11's formula.
//!
//! A plan is valid when every path starts and ends at the depot `W_hexa(1,1)`, every position is an
//! observation point, every step is one T-graph edge (length `sqrt(3) r`), and every point is
//! visited.

/// Violations listed one by one before the rest are only counted.
const LISTED: usize = 20;

/// The verdict on a set of paths.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Verdict {
    /// Steps of all paths together, edges.
    pub edges_total: u64,
    /// Steps of the longest path, edges: when the search is done.
    pub makespan_edges: u64,
    /// Whether nothing is wrong.
    pub valid: bool,
    /// What is wrong (the first few, then a count).
    pub violations: Vec<String>,
}

/// Checks `paths` (metres) against the `a x b` grid of radius `r_m`.
pub fn check(a: u32, b: u32, r_m: f64, paths: &[Vec<[f64; 2]>]) -> Verdict {
    let s3 = 3f64.sqrt();
    let tol = 1e-6 * r_m;
    let depot = [s3 * r_m / 2.0, r_m / 2.0];
    let mut violations = Vec::new();
    let mut extra = 0usize;
    let mut note = |v: String| {
        if violations.len() < LISTED {
            violations.push(v);
        } else {
            extra += 1;
        }
    };
    let cells = a as usize * b as usize;
    let mut seen = vec![false; cells];
    let (mut total, mut longest) = (0u64, 0u64);
    for (u, path) in paths.iter().enumerate() {
        let (Some(first), Some(last)) = (path.first(), path.last()) else {
            note(format!("UAV {u}: empty path"));
            continue;
        };
        let at = |p: &[f64; 2], q: [f64; 2]| (p[0] - q[0]).hypot(p[1] - q[1]) <= tol;
        if !at(first, depot) || !at(last, depot) {
            note(format!(
                "UAV {u}: does not start and end at the depot W_hexa(1,1)"
            ));
        }
        for (k, p) in path.iter().enumerate() {
            // Row from y = r (3/2 j + 1/2), column from x = sqrt(3) r (i + 1/2 if j even).
            let j = ((p[1] / r_m - 0.5) / 1.5).round();
            let shift = if j.rem_euclid(2.0) == 0.0 { 0.5 } else { 0.0 };
            let i = (p[0] / (s3 * r_m) - shift).round();
            let on_grid = j >= 0.0
                && i >= 0.0
                && j < f64::from(b)
                && i < f64::from(a)
                && (p[1] - r_m * (1.5 * j + 0.5)).abs() <= tol
                && (p[0] - s3 * r_m * (i + shift)).abs() <= tol;
            if on_grid {
                seen[j as usize * a as usize + i as usize] = true;
            } else {
                note(format!(
                    "UAV {u}, waypoint {k}: ({}, {}) is not an observation point",
                    p[0], p[1]
                ));
            }
            if k > 0 {
                let q = path[k - 1];
                let d = (p[0] - q[0]).hypot(p[1] - q[1]);
                if (d - s3 * r_m).abs() > tol {
                    note(format!(
                        "UAV {u}, step {k}: {d} m, not one T-graph edge ({} m)",
                        s3 * r_m
                    ));
                }
            }
        }
        let steps = path.len().saturating_sub(1) as u64;
        total += steps;
        longest = longest.max(steps);
    }
    let missed: Vec<usize> = seen
        .iter()
        .enumerate()
        .filter(|(_, s)| !**s)
        .map(|(k, _)| k)
        .collect();
    if let Some(&k) = missed.first() {
        note(format!(
            "{} observation points never visited (the first: W_hexa({}, {}))",
            missed.len(),
            k % a as usize + 1,
            k / a as usize + 1
        ));
    }
    if extra > 0 {
        violations.push(format!("and {extra} more"));
    }
    Verdict {
        edges_total: total,
        makespan_edges: longest,
        valid: violations.is_empty(),
        violations,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_broken_plan_is_refused_for_each_fault() {
        let s3 = 3f64.sqrt();
        let p = |i: f64, j: f64| {
            let shift = if (j as u32).is_multiple_of(2) {
                0.5
            } else {
                0.0
            };
            [s3 * (i + shift), 1.5 * j + 0.5]
        };
        // 2 x 2: the cycle (0,0) (1,0) (1,1) (0,1) (0,0).
        let good = vec![vec![p(0., 0.), p(1., 0.), p(1., 1.), p(0., 1.), p(0., 0.)]];
        let v = check(2, 2, 1.0, &good);
        assert!(v.valid, "{v:?}");
        assert_eq!((v.edges_total, v.makespan_edges), (4, 4));
        // A point skipped: a step too long and a point never visited.
        let skip = vec![vec![p(0., 0.), p(1., 0.), p(0., 1.), p(0., 0.)]];
        let v = check(2, 2, 1.0, &skip);
        assert!(!v.valid);
        assert!(v.violations.iter().any(|s| s.contains("never visited")));
        // (1,0) to (0,1) is sqrt(3) r in the T-graph? No: row 0 is shifted right, so it is not.
        assert!(
            v.violations
                .iter()
                .any(|s| s.contains("not one T-graph edge"))
        );
        // Not back at the depot.
        let open = vec![vec![p(0., 0.), p(1., 0.), p(1., 1.), p(0., 1.)]];
        assert!(!check(2, 2, 1.0, &open).valid);
        // Off the grid.
        let off = vec![vec![p(0., 0.), [9.0, 9.0], p(0., 0.)]];
        assert!(
            check(2, 2, 1.0, &off)
                .violations
                .iter()
                .any(|s| s.contains("not an observation point"))
        );
    }
}
