//! Exact expected search times for psychic and coverage, derived independently of the engine.
//!
//! Both policies fly a path fixed in advance, so the only randomness is in the samples of the fire
//! cell: its posterior after `j` positives among `k` samples is a function of `(j, k)`, and the
//! fire is found at the first sample that lifts it to `p_sure`. A dynamic programme over `(k, j)`
//! gives `P(K = k)`, the probability that the k-th sample of the fire cell confirms it; the search
//! time is then `E[T] = mean over fire cells f of sum_k P(K = k) tau_k(f)`, where `tau_k(f)` is
//! the time of the k-th sample of `f` along the fixed path(s). One fire, uniform over the cells.
//!
//! With a per-cell prior (issue 19) the pmf is that of each cell's own prior, the fire is drawn
//! in proportion to a weight map, and coverage's strips leave out the cells of prior 0:
//! `E[T] = sum_c w_c / W sum_k P_c(K = k) tau_k(c)` ([`psychic_mean_map_s`],
//! [`coverage_mean_map_s`]).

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

/// Whether `j` positives and `n` negatives reach `p_sure` from the prior `prior`, written from
/// Bayes' rule in log-odds.
fn confirms(s: &Setting, prior: f64, j: u64, n: u64) -> bool {
    if s.p_fp == 0.0 && j > 0 {
        return true;
    }
    if s.p_tp == 1.0 && n > 0 {
        return false;
    }
    let log_odds = (prior / (1.0 - prior)).ln()
        + j as f64 * (s.p_tp / s.p_fp).ln()
        + n as f64 * ((1.0 - s.p_tp) / (1.0 - s.p_fp)).ln();
    let posterior = 1.0 / (1.0 + (-log_odds).exp());
    posterior >= s.p_sure
}

/// `P(K = k)` for `k = 1, 2, ...` until the remaining mass is below `1e-14`.
pub fn confirmation_index_pmf(s: &Setting) -> Vec<f64> {
    confirmation_index_pmf_at(s, s.prior)
}

/// [`confirmation_index_pmf`] of a cell whose prior is `prior`.
pub fn confirmation_index_pmf_at(s: &Setting, prior: f64) -> Vec<f64> {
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
            if confirms(s, prior, j + 1, k - j) {
                absorbed += mass * s.p_tp;
            } else {
                next[j as usize + 1] += mass * s.p_tp;
            }
            // negative
            if s.p_tp < 1.0 {
                if confirms(s, prior, j, k - j + 1) {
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
    let cells = (s.a * s.b) as usize;
    psychic_mean_map_s(s, &vec![s.prior; cells], &vec![1.0; cells])
}

/// Coverage: UAV `j` flies its strip of columns in ping-pong ox order, starting with a flight (or,
/// for the strip at the start cell, a loiter) to the strip's first cell.
pub fn coverage_mean_s(s: &Setting) -> f64 {
    let cells = (s.a * s.b) as usize;
    coverage_mean_map_s(s, &vec![s.prior; cells], &vec![1.0; cells])
}

/// The [`Setting`] of a configuration.
pub fn setting_of(c: &arson_orchestrator::config::RunConfig) -> Setting {
    Setting {
        a: c.grid_a,
        b: c.grid_b,
        cell_m: c.cell_m,
        speed: c.speed_mps,
        circle_m: c.circle_m,
        p_tp: c.sensor.p_tp,
        p_fp: c.sensor.p_fp,
        prior: c.sensor.prior,
        p_sure: c.sensor.p_sure,
        agents: c.agents,
    }
}

/// Runs `c` in process and asserts that every run found its fire and that the mean search time
/// lies within 4 standard errors of `exact_s` (a false alarm rate of about 6e-5 per check; the
/// seeds are fixed, so a pass or a fail is reproducible).
pub fn assert_mean_near(c: &arson_orchestrator::config::RunConfig, exact_s: f64) {
    let runs = arson_orchestrator::experiment::run_inproc(c).unwrap_or_else(|e| panic!("{e}"));
    assert!(runs.iter().all(|r| r.found && !r.censored));
    let times: Vec<f64> = runs.iter().map(|r| r.search_time_s).collect();
    let n = times.len() as f64;
    let mean = times.iter().sum::<f64>() / n;
    let sd = (times.iter().map(|t| (t - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    let se = sd / n.sqrt();
    let z = (mean - exact_s) / se;
    eprintln!(
        "{} M={} {}x{} P_TP={} P_FP={}: MC {mean:.2} s, exact {exact_s:.2} s, se {se:.2}, z {z:.2}",
        c.policy.name(),
        c.agents,
        c.grid_a,
        c.grid_b,
        c.sensor.p_tp,
        c.sensor.p_fp
    );
    assert!(
        z.abs() < 4.0,
        "Monte Carlo mean {mean} s is {z:.2} standard errors from exact {exact_s} s"
    );
}

/// The pmf of every cell's prior, computed once per distinct prior.
fn pmfs_of(s: &Setting, priors: &[f64]) -> Vec<std::rc::Rc<Vec<f64>>> {
    let mut known: Vec<(u64, std::rc::Rc<Vec<f64>>)> = Vec::new();
    priors
        .iter()
        .map(|&p| {
            if let Some((_, pmf)) = known.iter().find(|(bits, _)| *bits == p.to_bits()) {
                return pmf.clone();
            }
            let pmf = std::rc::Rc::new(if p > 0.0 {
                confirmation_index_pmf_at(s, p)
            } else {
                Vec::new()
            });
            known.push((p.to_bits(), pmf.clone()));
            pmf
        })
        .collect()
}

/// Psychic with a per-cell prior `priors` and the fire drawn in proportion to `weights` (both
/// by linear index `b A + a`).
pub fn psychic_mean_map_s(s: &Setting, priors: &[f64], weights: &[f64]) -> f64 {
    let pmfs = pmfs_of(s, priors);
    let loiter = s.circle_m / s.speed;
    let total_weight: f64 = weights.iter().sum();
    let mut total = 0.0;
    for (fire, &w) in weights.iter().enumerate() {
        if w == 0.0 {
            continue;
        }
        assert!(priors[fire] > 0.0, "a fire where the prior is 0");
        let first = leg_s(s, 0, fire as u32);
        let mean: f64 = pmfs[fire]
            .iter()
            .enumerate()
            .map(|(i, p)| p * (first + (i as u64 / u64::from(s.agents)) as f64 * loiter))
            .sum();
        total += w * mean;
    }
    total / total_weight
}

/// Coverage with a per-cell prior `priors` (strips without the cells of prior 0) and the fire
/// drawn in proportion to `weights`.
pub fn coverage_mean_map_s(s: &Setting, priors: &[f64], weights: &[f64]) -> f64 {
    let pmfs = pmfs_of(s, priors);
    let total_weight: f64 = weights.iter().sum();
    let mut total = 0.0;
    for uav in 0..s.agents {
        let base = s.a / s.agents;
        let extra = s.a % s.agents;
        let width = base + u32::from(uav < extra);
        let first_col = uav * base + uav.min(extra);
        let mut order = Vec::new();
        for row in 0..s.b {
            for k in 0..width {
                let col = if row % 2 == 0 {
                    first_col + k
                } else {
                    first_col + width - 1 - k
                };
                let cell = row * s.a + col;
                if priors[cell as usize] > 0.0 {
                    order.push(cell);
                }
            }
        }
        if order.is_empty() {
            continue;
        }
        let n = order.len();
        let walk = |step: usize| -> u32 {
            if n == 1 {
                return order[0];
            }
            let period = 2 * n - 2;
            let r = step % period;
            order[if r < n { r } else { period - r }]
        };
        let mut visits: Vec<Vec<f64>> = vec![Vec::new(); (s.a * s.b) as usize];
        let mut t = 0.0;
        let mut at = 0u32;
        let mut step = 0usize;
        let mut satisfied = 0usize;
        while satisfied < n {
            let next = walk(step);
            t += leg_s(s, at, next);
            at = next;
            let need = pmfs[next as usize].len();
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
            let mean: f64 = pmfs[cell as usize]
                .iter()
                .zip(&visits[cell as usize])
                .map(|(p, tau)| p * tau)
                .sum();
            total += weights[cell as usize] * mean;
        }
    }
    total / total_weight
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

    #[test]
    fn a_closed_row_is_skipped_by_coverage_by_hand() {
        // 2x3, one UAV, a perfect sensor: row b = 2 closed, so the ox order is cells 0, 1 (row
        // 1), then 4, 5 (row 3, left to right as every odd row): a loiter of 100 m at 0, 100 m
        // to 1, hypot(1, 2) cells to 4, 100 m to 5.
        let s = Setting {
            a: 2,
            b: 3,
            p_tp: 1.0,
            p_fp: 0.0,
            ..DEFAULT
        };
        let priors = [0.2, 0.2, 0.0, 0.0, 0.2, 0.2];
        let weights = [1.0, 0.0, 0.0, 0.0, 0.0, 3.0];
        let t = |m: f64| m / 22.0;
        let expect = (t(100.0) + 3.0 * t(300.0 + 100.0 * 5f64.sqrt())) / 4.0;
        assert!((coverage_mean_map_s(&s, &priors, &weights) - expect).abs() < 1e-9);
        // Psychic: the loiter at 0, or the flight of hypot(1, 2) cells to 5.
        let expect = (t(100.0) + 3.0 * t(100.0 * 5f64.sqrt())) / 4.0;
        assert!((psychic_mean_map_s(&s, &priors, &weights) - expect).abs() < 1e-9);
    }
}
