//! Fault schedules: which UAVs are lost at which simulation times, and when they come back.
//!
//! `--kill 2@300s,5@20min` names UAVs and times; `--kill-random K` draws K distinct UAVs and their
//! times (uniform in `(0, kill_window]`) from the run seed, so every engine kills the same UAVs at
//! the same times. `--restart-after D` starts a lost UAV again D seconds of simulation time later.
//! Pure: no I/O, no clock.

use rand::{Rng as _, SeedableRng as _};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use arson_protocol::keys::{self, Purpose};

/// One scheduled loss.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ScheduledKill {
    /// The UAV.
    pub uav: u32,
    /// Simulation time, seconds.
    pub t_s: f64,
}

/// What went wrong parsing a fault option.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FaultParseError {
    /// Not a duration.
    #[error(
        "{0:?} is not a duration: use seconds with an optional unit, e.g. 300, 300s, 5min, 1.5h"
    )]
    Duration(String),
    /// Not `UAV@TIME`.
    #[error("{0:?} is not UAV@TIME, e.g. 2@300s")]
    Kill(String),
}

/// Parses a duration in seconds: a non-negative finite number with an optional unit `s`, `min`
/// or `h` ([`arson_agents::duration::parse_duration_s`], the agents' syntax too).
pub fn parse_duration_s(text: &str) -> Result<f64, FaultParseError> {
    arson_agents::duration::parse_duration_s(text).map_err(|e| FaultParseError::Duration(e.0))
}

/// Parses a kill schedule `UAV@TIME[,UAV@TIME...]` (an empty text is no kill).
pub fn parse_kills(text: &str) -> Result<Vec<ScheduledKill>, FaultParseError> {
    let mut kills = Vec::new();
    for item in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let (uav, t) = item
            .split_once('@')
            .ok_or_else(|| FaultParseError::Kill(item.to_string()))?;
        let uav: u32 = uav
            .trim()
            .parse()
            .map_err(|_| FaultParseError::Kill(item.to_string()))?;
        kills.push(ScheduledKill {
            uav,
            t_s: parse_duration_s(t)?,
        });
    }
    Ok(kills)
}

/// The validated fault options of an experiment.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FaultPlan {
    /// Losses at given times, the same in every run.
    pub kills: Vec<ScheduledKill>,
    /// UAVs lost at random times in each run. Default 0.
    pub kill_random: u32,
    /// Random losses fall in `(0, kill_window_s]`, seconds of simulation time. Default 3600.
    pub kill_window_s: f64,
    /// A lost UAV starts again this many seconds of simulation time later; none if unset.
    pub restart_after_s: Option<f64>,
}

impl FaultPlan {
    /// No faults.
    pub fn none() -> Self {
        Self {
            kills: Vec::new(),
            kill_random: 0,
            kill_window_s: 3600.0,
            restart_after_s: None,
        }
    }

    /// Whether any loss is scheduled.
    pub fn is_empty(&self) -> bool {
        self.kills.is_empty() && self.kill_random == 0
    }

    /// Whether any loss is scheduled, or a restart after losses from outside.
    pub fn has_any(&self) -> bool {
        !self.is_empty() || self.restart_after_s.is_some()
    }

    /// The losses of the run seeded `run_seed` among `agents` UAVs, by time then UAV id.
    pub fn schedule(&self, run_seed: u64, agents: u32) -> Vec<ScheduledKill> {
        let mut all = self.kills.clone();
        if self.kill_random > 0 {
            let mut rng = ChaCha8Rng::seed_from_u64(keys::derive(run_seed, Purpose::Faults, &[]));
            let mut ids: Vec<u32> = (0..agents).collect();
            for i in 0..(self.kill_random.min(agents) as usize) {
                let j = rng.random_range(i..ids.len());
                ids.swap(i, j);
                // Uniform in (0, window]: 1 - U with U in [0, 1).
                let t_s = (1.0 - rng.random::<f64>()) * self.kill_window_s;
                all.push(ScheduledKill { uav: ids[i], t_s });
            }
        }
        all.sort_by(|a, b| a.t_s.total_cmp(&b.t_s).then(a.uav.cmp(&b.uav)));
        all
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations_and_kill_lists_parse() {
        // The syntax itself is tested with `arson_agents::duration`; here, its errors' mapping.
        assert_eq!(parse_duration_s("5min"), Ok(300.0));
        assert_eq!(
            parse_duration_s("5 m"),
            Err(FaultParseError::Duration("5 m".into()))
        );
        assert_eq!(
            parse_kills("2@300s, 5@1200s"),
            Ok(vec![
                ScheduledKill { uav: 2, t_s: 300.0 },
                ScheduledKill {
                    uav: 5,
                    t_s: 1200.0
                }
            ])
        );
        assert_eq!(parse_kills(""), Ok(vec![]));
        for bad in ["2", "a@3", "2@", "2@-3s", "-1@3"] {
            assert!(parse_kills(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn random_kills_are_distinct_seeded_and_in_the_window() {
        let plan = FaultPlan {
            kill_random: 3,
            kill_window_s: 600.0,
            ..FaultPlan::none()
        };
        let a = plan.schedule(42, 5);
        assert_eq!(a, plan.schedule(42, 5));
        assert_ne!(a, plan.schedule(43, 5));
        assert_eq!(a.len(), 3);
        let mut ids: Vec<u32> = a.iter().map(|k| k.uav).collect();
        ids.sort_unstable();
        ids.dedup();
        assert_eq!(ids.len(), 3);
        assert!(a.iter().all(|k| k.uav < 5 && k.t_s > 0.0 && k.t_s <= 600.0));
        assert!(a.windows(2).all(|w| w[0].t_s <= w[1].t_s));
        assert_eq!(plan.schedule(1, 2).len(), 2, "at most M UAVs");
    }
}
