//! Exact expected search times for psychic and coverage, derived independently of the engine.
//!
//! Both policies fly a path fixed in advance, so the only randomness is in the samples of the fire
//! cell: its posterior after `j` positives among `k` samples is a function of `(j, k)`, and the
//! fire is found at the first sample that lifts it to `p_sure`. A dynamic programme over `(k, j)`
//! gives `P(K = k)`, the probability that the k-th sample of the fire cell confirms it; the search
//! time is then `E[T] = mean over fire cells f of sum_k P(K = k) tau_k(f)`, where `tau_k(f)` is
//! the time of the k-th sample of `f` along the fixed path(s). One fire, uniform over the cells.

/// Parameters of the exact computation (a subset of `arson run`'s).
#[derive(Debug, Clone, Copy)]
pub struct Setting {
    /// Cells along x.
    pub a: u32,
    /// Cells along y.
    pub b: u32,
    /// Cell width, metres.
    pub cell_m: f64,
    /// Speed, metres per second.
    pub speed: f64,
    /// Loiter circle, metres.
    pub circle_m: f64,
    /// True-positive rate.
    pub p_tp: f64,
    /// False-positive rate.
    pub p_fp: f64,
    /// Prior.
    pub prior: f64,
    /// Confirmation threshold.
    pub p_sure: f64,
    /// Number of UAVs.
    pub agents: u32,
}

/// Whether `j` positives and `n` negatives reach `p_sure`, written from Bayes' rule in log-odds.
fn confirms(s: &Setting, j: u64, n: u64) -> bool {
    if s.p_fp == 0.0 && j > 0 {
        return true;
    }
    if s.p_tp == 1.0 && n > 0 {
        return false;
    }
    let log_odds = (s.prior / (1.0 - s.prior)).ln()
        + j as f64 * (s.p_tp / s.p_fp).ln()
        + n as f64 * ((1.0 - s.p_tp) / (1.0 - s.p_fp)).ln();
    let posterior = 1.0 / (1.0 + (-log_odds).exp());
    posterior >= s.p_sure
}

/// `P(K = k)` for `k = 1, 2, ...` until the remaining mass is below `1e-14`.
pub fn confirmation_index_pmf(s: &Setting) -> Vec<f64> {
    let mut alive = vec![1.0f64]; // alive[j]: not yet confirmed with j positives so far
    let mut pmf = Vec::new();
    let mut k = 0u64;
    loop {
        let mut next = vec![0.0; alive.len() + 1];
        let mut absorbed = 0.0;
        for (j, &mass) in alive.iter().enumerate() {
            if mass == 0.0 {
                continue;
            }
            let j = j as u64;
            // positive
            if confirms(s, j + 1, k - j) {
                absorbed += mass * s.p_tp;
            } else {
                next[j as usize + 1] += mass * s.p_tp;
            }
            // negative
            if s.p_tp < 1.0 {
                if confirms(s, j, k - j + 1) {
                    absorbed += mass * (1.0 - s.p_tp);
                } else {
                    next[j as usize] += mass * (1.0 - s.p_tp);
                }
            }
        }
        pmf.push(absorbed);
        k += 1;
        alive = next;
        let rest: f64 = alive.iter().sum();
        if rest < 1e-14 || k > 200_000 {
            break;
        }
    }
    pmf
}

fn leg_s(s: &Setting, from: u32, to: u32) -> f64 {
    let (fa, fb) = (from % s.a, from / s.a);
    let (ta, tb) = (to % s.a, to / s.a);
    let dx = f64::from(fa.abs_diff(ta));
    let dy = f64::from(fb.abs_diff(tb));
    if from == to {
        s.circle_m / s.speed
    } else {
        (dx * dx + dy * dy).sqrt() * s.cell_m / s.speed
    }
}

/// Psychic: every UAV flies straight to the fire and loiters; the k-th sample of the fire is taken
/// at the `ceil(k / M)`-th arrival there.
pub fn psychic_mean_s(s: &Setting) -> f64 {
    let pmf = confirmation_index_pmf(s);
    let loiter = s.circle_m / s.speed;
    let cells = s.a * s.b;
    let mut total = 0.0;
    for fire in 0..cells {
        let first = leg_s(s, 0, fire);
        for (i, p) in pmf.iter().enumerate() {
            let arrival = (i as u64) / u64::from(s.agents); // 0-based arrival index at the fire
            total += p * (first + arrival as f64 * loiter);
        }
    }
    total / f64::from(cells)
}

/// Coverage: UAV `j` flies its strip of columns in ping-pong ox order, starting with a flight (or,
/// for the strip at the start cell, a loiter) to the strip's first cell.
pub fn coverage_mean_s(s: &Setting) -> f64 {
    let pmf = confirmation_index_pmf(s);
    let cells = s.a * s.b;
    let mut total = 0.0;
    for uav in 0..s.agents {
        // The strip: the first a % M strips are one column wider.
        let base = s.a / s.agents;
        let extra = s.a % s.agents;
        let width = base + u32::from(uav < extra);
        let first_col = uav * base + uav.min(extra);
        let mut order = Vec::new();
        for row in 0..s.b {
            let mut cols: Vec<u32> = (first_col..first_col + width).collect();
            if row % 2 == 1 {
                cols.reverse();
            }
            order.extend(cols.into_iter().map(|c| row * s.a + c));
        }
        let n = order.len();
        // The ping-pong walk: 0, 1, .., n-1, n-2, .., 1, 0, 1, ...
        let walk = |step: usize| -> u32 {
            if n == 1 {
                return order[0];
            }
            let period = 2 * n - 2;
            let r = step % period;
            order[if r < n { r } else { period - r }]
        };
        // The times of every visit of every strip cell, until each has as many as the pmf needs.
        let need = pmf.len();
        let mut visits: Vec<Vec<f64>> = vec![Vec::new(); cells as usize];
        let mut t = 0.0;
        let mut at = 0u32;
        let mut step = 0usize;
        let mut satisfied = 0usize;
        while satisfied < n {
            let next = walk(step);
            t += leg_s(s, at, next);
            at = next;
            let v = &mut visits[next as usize];
            if v.len() < need {
                v.push(t);
                if v.len() == need {
                    satisfied += 1;
                }
            }
            step += 1;
        }
        for &cell in &order {
            total += pmf
                .iter()
                .zip(&visits[cell as usize])
                .map(|(p, tau)| p * tau)
                .sum::<f64>();
        }
    }
    total / f64::from(cells)
}

#[cfg(test)]
mod tests {
    use super::*;

    const DEFAULT: Setting = Setting {
        a: 10,
        b: 10,
        cell_m: 100.0,
        speed: 22.0,
        circle_m: 100.0,
        p_tp: 0.9,
        p_fp: 0.05,
        prior: 0.01,
        p_sure: 0.95,
        agents: 1,
    };

    #[test]
    fn pmf_sums_to_one_and_perfect_sensor_confirms_at_once() {
        let pmf = confirmation_index_pmf(&DEFAULT);
        assert!((pmf.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        // Three positives confirm from the default prior; two cannot.
        assert_eq!(pmf[0], 0.0);
        assert_eq!(pmf[1], 0.0);
        assert!((pmf[2] - 0.9f64.powi(3)).abs() < 1e-15);
        let perfect = Setting {
            p_tp: 1.0,
            p_fp: 0.0,
            ..DEFAULT
        };
        assert_eq!(confirmation_index_pmf(&perfect), vec![1.0]);
    }

    #[test]
    fn perfect_sensor_means_by_hand() {
        let perfect = Setting {
            p_tp: 1.0,
            p_fp: 0.0,
            ..DEFAULT
        };
        // Coverage: cell at ox position p (0-based) is reached at step p; step 0 is a loiter.
        // Mean over p of (100/22 + p * 100/22) = 100/22 * (1 + 49.5).
        let expect = 100.0 / 22.0 * 50.5;
        assert!((coverage_mean_s(&perfect) - expect).abs() < 1e-9);
        // Psychic: the mean straight-line distance from (1,1), or a loiter for (1,1) itself.
        let mut d = 100.0;
        for c in 1..100u32 {
            d += 100.0 * f64::from((c % 10).pow(2) + (c / 10).pow(2)).sqrt();
        }
        assert!((psychic_mean_s(&perfect) - d / 100.0 / 22.0).abs() < 1e-9);
    }
}
