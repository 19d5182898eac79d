//! A lower bound on the mean search time of any policy that acts on the evidence (issue 15;
//! `psychic`, told where the fires are, is not bound by it).
//!
//! Every sample costs at least `c_s = min(d_circle, d_cell) / v` of one UAV's time: a loiter and
//! a move to a neighbour are the cheapest legs. Sampling the cell of highest posterior ("max
//! posterior") minimises the expected number of samples to find a target in this model of
//! discrete cells and random acceptance errors (Smith & Walsh, "Optimum sequential search with
//! discrete locations and random acceptance errors", NRLQ 18, 1971). So for one UAV
//! `E[T] >= c_s E[S*]`, and for M UAVs, which take at most M samples per `c_s`,
//! `E[T] >= c_s E[S*] / M`, where `S*` is the number of samples max posterior takes until it has
//! confirmed every fire (the model's confirmation rule, confirmed cells no longer sampled).
//!
//! The estimate uses the runs' own seeds, so max posterior meets the same fires and, cell by
//! cell and sample by sample, the same sensor draws as every policy (common random numbers).
//! Assumptions: the optimality argument is for one target; with several fires the bound is the
//! same estimate without that proof. A run whose sampler cannot finish within the censoring
//! time (`max_time * M / c_s` samples), or whose every cell is confirmed without the fires, is
//! counted at the censoring time, as the runs are.

use arson_agents::Belief;
use arson_agents::belief::CONFIRMED_WEIGHT;
use rayon::prelude::*;
use serde::Serialize;

use crate::config::RunConfig;
use crate::world::Sensor;

/// What max posterior did in one run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SamplerRun {
    /// Samples taken (at most the censoring cap).
    pub samples: u64,
    /// It did not confirm every fire within the cap.
    pub censored: bool,
}

/// The bound over the runs of a configuration.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Bound {
    /// `c_s E[S*] / M`, seconds.
    pub bound_s: f64,
    /// Its standard error, seconds; `None` (JSON `null`) for a single run.
    pub bound_se_s: Option<f64>,
    /// Runs.
    pub runs: u64,
    /// Mean samples of max posterior per run.
    pub mean_samples: f64,
    /// Runs counted at the censoring time.
    pub censored: u64,
    /// The cost of one sample, seconds.
    pub sample_cost_s: f64,
}

/// The cheapest sample of one UAV, seconds: a loiter or a move to a neighbouring cell.
pub fn sample_cost_s(cfg: &RunConfig) -> f64 {
    cfg.circle_m.min(cfg.cell_m) / cfg.speed_mps
}

/// The unconfirmed cell of highest posterior, the lowest index among ties.
fn max_posterior(belief: &Belief) -> Option<u32> {
    let mut best: Option<(u32, f64)> = None;
    for (cell, &w) in belief.target_weights().iter().enumerate() {
        if w != CONFIRMED_WEIGHT && best.is_none_or(|(_, b)| w > b) {
            best = Some((cell as u32, w));
        }
    }
    best.map(|(cell, _)| cell)
}

/// Max posterior in run `run` of `cfg`, until every fire is confirmed or the cap.
pub fn max_posterior_run(cfg: &RunConfig, run: u64) -> SamplerRun {
    let run_seed = arson_protocol::keys::run_seed(cfg.seed, run);
    let cells = cfg.cells();
    let world = cfg.draw_world(run_seed);
    let mut sensor = Sensor::new(run_seed, cfg.sensor.p_tp, cfg.sensor.p_fp, cells);
    let mut belief = Belief::with_prior_map(cfg.sensor, cells, cfg.shared_prior_map());
    let cap = (cfg.max_time_s() * f64::from(cfg.agents) / sample_cost_s(cfg)).floor() as u64;
    let mut found = 0;
    let mut samples = 0;
    while samples < cap {
        let Some(cell) = max_posterior(&belief) else {
            break;
        };
        let positive = sensor.sample(&world, cell);
        samples += 1;
        let confirmed =
            belief.update(cell, positive) == arson_agents::belief::UpdateOutcome::Confirmed;
        if confirmed && world.is_fire(cell) {
            found += 1;
            if found == world.fires().len() {
                return SamplerRun {
                    samples,
                    censored: false,
                };
            }
        }
    }
    SamplerRun {
        samples: cap,
        censored: true,
    }
}

/// The bound over the `cfg.runs` runs of `cfg` (in parallel; independent of the thread count).
pub fn bound(cfg: &RunConfig) -> Bound {
    let runs: Vec<SamplerRun> = (0..cfg.runs)
        .into_par_iter()
        .map(|run| max_posterior_run(cfg, run))
        .collect();
    let samples: Vec<f64> = runs.iter().map(|r| r.samples as f64).collect();
    let (mean, se) = crate::scoring::mean_se(&samples);
    let c_s = sample_cost_s(cfg);
    let per_uav = c_s / f64::from(cfg.agents);
    Bound {
        bound_s: per_uav * mean,
        bound_se_s: se.map(|se| per_uav * se),
        runs: cfg.runs,
        mean_samples: mean,
        censored: runs.iter().filter(|r| r.censored).count() as u64,
        sample_cost_s: c_s,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{RawConfig, validate};

    fn cfg(raw: RawConfig) -> RunConfig {
        validate(&raw).unwrap_or_else(|e| panic!("{e}"))
    }

    /// With a perfect sensor, max posterior samples the cells in index order (every negative
    /// leaves the others tied) and confirms the fire at its first sample: `S* = fire + 1`.
    #[test]
    fn a_perfect_sensor_samples_in_index_order_up_to_the_fire() {
        let c = cfg(RawConfig {
            ptp: Some(1.0),
            pfp: Some(0.0),
            runs: Some(50),
            ..RawConfig::default()
        });
        for run in 0..c.runs {
            let seed = arson_protocol::keys::run_seed(c.seed, run);
            let fire = crate::world::World::draw(seed, c.cells(), 1).fires()[0];
            assert_eq!(
                max_posterior_run(&c, run),
                SamplerRun {
                    samples: u64::from(fire) + 1,
                    censored: false
                }
            );
        }
        let b = bound(&c);
        // 100 m cells and circles at 22 m/s: 4.545 s a sample.
        assert!((b.sample_cost_s - 100.0 / 22.0).abs() < 1e-12);
        assert!((b.bound_s - b.mean_samples * 100.0 / 22.0).abs() < 1e-9);
    }

    /// M UAVs divide it by M; the same seeds give the same samples.
    #[test]
    fn m_uavs_divide_the_bound_and_the_seeds_fix_it() {
        let one = cfg(RawConfig {
            ptp: Some(0.75),
            pfp: Some(0.1),
            runs: Some(200),
            ..RawConfig::default()
        });
        let four = cfg(RawConfig {
            agents: Some(4),
            ..RawConfig {
                ptp: Some(0.75),
                pfp: Some(0.1),
                runs: Some(200),
                ..RawConfig::default()
            }
        });
        let (b1, b4) = (bound(&one), bound(&four));
        assert_eq!(b1.mean_samples, b4.mean_samples);
        assert!((b1.bound_s / 4.0 - b4.bound_s).abs() < 1e-9);
        assert!(b1.bound_se_s.is_some_and(|se| se > 0.0) && b1.censored == 0);
        assert_eq!(bound(&one), b1);
    }

    /// A sampler that cannot finish is counted at the censoring time.
    #[test]
    fn a_run_past_the_censoring_time_counts_at_it() {
        let c = cfg(RawConfig {
            ptp: Some(0.55),
            pfp: Some(0.5),
            max_time_h: Some(0.01),
            runs: Some(5),
            ..RawConfig::default()
        });
        let cap = (36.0 / (100.0 / 22.0_f64)).floor() as u64;
        for run in 0..5 {
            assert_eq!(
                max_posterior_run(&c, run),
                SamplerRun {
                    samples: cap,
                    censored: true
                }
            );
        }
        assert_eq!(bound(&c).censored, 5);
    }
}
