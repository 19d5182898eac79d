//! Scoring (MODEL section 8): what one run found and when, and the statistics of an experiment.

use std::collections::BTreeSet;

use serde::{Deserialize, Serialize};
use statrs::distribution::{ContinuousCDF, StudentsT};

use crate::output::Ab;
use crate::world::World;

/// A UAV lost (or restarted) during a run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LostUav {
    /// The UAV.
    pub uav: u32,
    /// Simulation time of the loss (or restart), seconds.
    pub t_s: f64,
}

/// The result of one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// Index of the run in the experiment.
    pub run: u64,
    /// The run's seed (drawn from the experiment's `seed` and `run`).
    #[serde(alias = "seed")]
    pub run_seed: u64,
    /// The fire cells (1-based, as in the thesis).
    pub fires: Vec<Ab>,
    /// Whether every fire was found.
    pub found: bool,
    /// How many fires were found.
    pub fires_found: u32,
    /// Whether the run was censored (at `max_time`, or with no UAV left).
    pub censored: bool,
    /// Time of the sample that confirmed the last fire, or the censoring time, seconds.
    pub search_time_s: f64,
    /// Distinct cells falsely confirmed by any UAV.
    pub errors: u32,
    /// Samples taken by all UAVs.
    pub samples: u64,
    /// Distance flown by each UAV up to its last arrival, loiter circles included, metres.
    pub distance_m: Vec<f64>,
    /// UAVs lost during the run, in the order they were lost.
    #[serde(default)]
    pub lost: Vec<LostUav>,
    /// UAVs started again during the run, in the order they came back.
    #[serde(default)]
    pub restarted: Vec<LostUav>,
    /// Messages refused during the run, per kind (see [`arson_protocol::rejection`]).
    #[serde(default)]
    pub rejected_messages: RejectedMessages,
    /// What the channel did with the UAVs' messages.
    #[serde(default)]
    pub messages: MessageCounts,
    /// Samples of a cell that another UAV had sampled within one step time before (the time of a
    /// move to a neighbouring cell): effort spent twice.
    #[serde(default)]
    pub duplicate_looks: u64,
    /// How far apart the beliefs of the UAVs still flying were at the end of the search (the
    /// search time), each holding every sample the channel delivered to it by then.
    #[serde(default)]
    pub belief_spread: BeliefSpread,
}

/// How far apart the UAVs' beliefs are: zero when they share everything (with two or more UAVs
/// flying; zero with fewer).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct BeliefSpread {
    /// The largest difference between two UAVs' log-odds of one cell, nats (log-odds clamped to
    /// +-[`LOG_ODDS_BOUND`], where a posterior becomes 0 or 1 in `f64`).
    pub max_log_odds_gap: f64,
    /// Cells that some UAVs have confirmed and others have not.
    pub confirmation_disagreements: u64,
}

/// The log-odds beyond which a posterior rounds to 0 or 1 in `f64` (`logit(1 - 2^-53)`), nats.
pub const LOG_ODDS_BOUND: f64 = 36.7;

/// What the channel did with the messages between UAVs in one run, counted per message and
/// receiver. What was sent but neither dropped nor delivered was still on its way at the end.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct MessageCounts {
    /// Handed to the channel (one per receiver that flies or will come back).
    pub sent: u64,
    /// Handed to the receiver before the run ended.
    pub delivered: u64,
    /// Lost by the channel (drop or range).
    pub dropped: u64,
    /// Of the delivered, those that arrived later than they were sent.
    pub delayed: u64,
    /// Broadcasts that had to wait in their sender's queue (`--bandwidth`).
    #[serde(default)]
    pub queued: u64,
    /// Broadcasts dropped by their sender because its queue was full (`--bandwidth-queue`).
    #[serde(default)]
    pub queue_dropped: u64,
}

/// Refused messages per kind, written as a JSON object with every kind's key.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RejectedMessages(pub [u64; arson_protocol::rejection::KINDS]);

impl RejectedMessages {
    /// Total over every kind.
    pub fn total(&self) -> u64 {
        self.0.iter().sum()
    }
}

impl Serialize for RejectedMessages {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap as _;
        let mut map = s.serialize_map(Some(self.0.len()))?;
        for kind in arson_protocol::rejection::Rejection::ALL {
            map.serialize_entry(kind.key(), &self.0[kind.index()])?;
        }
        map.end()
    }
}

impl<'de> Deserialize<'de> for RejectedMessages {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let map = std::collections::BTreeMap::<String, u64>::deserialize(d)?;
        let mut out = [0; arson_protocol::rejection::KINDS];
        for (key, n) in map {
            let kind = arson_protocol::rejection::Rejection::ALL
                .into_iter()
                .find(|k| k.key() == key)
                .ok_or_else(|| serde::de::Error::custom(format!("unknown kind {key:?}")))?;
            out[kind.index()] = n;
        }
        Ok(Self(out))
    }
}

/// Tracks the confirmations of one run.
#[derive(Debug, Clone)]
pub struct Score {
    found: Vec<bool>,
    fires: Vec<u32>,
    n_found: usize,
    false_confirmations: BTreeSet<u32>,
    last_found_t_s: f64,
}

impl Score {
    /// A score for the fires of `world`, none found yet.
    pub fn new(world: &World) -> Self {
        Self {
            found: vec![false; world.fires().len()],
            fires: world.fires().to_vec(),
            n_found: 0,
            false_confirmations: BTreeSet::new(),
            last_found_t_s: 0.0,
        }
    }

    /// Some UAV confirmed `cell` at `t_s`.
    pub fn confirm(&mut self, cell: u32, t_s: f64) {
        match self.fires.binary_search(&cell) {
            Ok(i) if !self.found[i] => {
                self.found[i] = true;
                self.n_found += 1;
                self.last_found_t_s = t_s;
            }
            Ok(_) => {}
            Err(_) => {
                self.false_confirmations.insert(cell);
            }
        }
    }

    /// Whether every fire has been found.
    pub fn all_found(&self) -> bool {
        self.n_found == self.fires.len()
    }

    /// Fires found so far.
    pub fn fires_found(&self) -> u32 {
        self.n_found as u32
    }

    /// Time the last fire was found, seconds.
    pub fn last_found_t_s(&self) -> f64 {
        self.last_found_t_s
    }

    /// Distinct falsely confirmed cells.
    pub fn errors(&self) -> u32 {
        self.false_confirmations.len() as u32
    }
}

/// Statistics of an experiment's search times. Censored runs count at their censoring time, so
/// with censored runs the mean and quantiles are lower bounds. Its names are `summary.csv`'s
/// columns too (docs/OUTPUTS.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(from = "SummaryFields")]
pub struct Summary {
    /// Runs.
    pub runs: u64,
    /// Runs that found every fire.
    pub found: u64,
    /// Runs censored.
    pub censored: u64,
    /// Mean search time, seconds.
    pub mean_search_time_s: f64,
    /// Median search time, seconds.
    pub median_search_time_s: f64,
    /// Low end of the 95% confidence interval of the mean search time (Student's t, clipped
    /// at 0), seconds; `null` for fewer than 2 runs.
    pub ci95_lo_s: Option<f64>,
    /// High end of that interval, seconds; `null` for fewer than 2 runs.
    pub ci95_hi_s: Option<f64>,
    /// First quartile of the search time, seconds (linear interpolation between order
    /// statistics).
    pub q1_s: f64,
    /// Third quartile of the search time, seconds.
    pub q3_s: f64,
    /// False confirmations per run (the thesis's error ratio, 4-4-2).
    pub error_ratio: f64,
}

impl Summary {
    /// The 95% confidence interval of the mean search time, `[lo, hi]` seconds.
    pub fn ci95_s(&self) -> Option<[f64; 2]> {
        self.ci95_lo_s.zip(self.ci95_hi_s).map(|(lo, hi)| [lo, hi])
    }
}

/// A [`Summary`] as read: also as job files written before issue 35 hold it (the interval as
/// one pair, `ci95_mean_s`).
#[derive(Deserialize)]
struct SummaryFields {
    runs: u64,
    found: u64,
    censored: u64,
    mean_search_time_s: f64,
    median_search_time_s: f64,
    #[serde(default)]
    ci95_lo_s: Option<f64>,
    #[serde(default)]
    ci95_hi_s: Option<f64>,
    #[serde(default)]
    ci95_mean_s: Option<[f64; 2]>,
    q1_s: f64,
    q3_s: f64,
    error_ratio: f64,
}

impl From<SummaryFields> for Summary {
    fn from(f: SummaryFields) -> Self {
        let [lo, hi] = f
            .ci95_mean_s
            .map_or([f.ci95_lo_s, f.ci95_hi_s], |[lo, hi]| [Some(lo), Some(hi)]);
        Self {
            runs: f.runs,
            found: f.found,
            censored: f.censored,
            mean_search_time_s: f.mean_search_time_s,
            median_search_time_s: f.median_search_time_s,
            ci95_lo_s: lo,
            ci95_hi_s: hi,
            q1_s: f.q1_s,
            q3_s: f.q3_s,
            error_ratio: f.error_ratio,
        }
    }
}

/// The `p`-quantile of ascending `sorted` by linear interpolation (Hyndman-Fan type 7).
pub fn quantile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let h = (sorted.len() - 1) as f64 * p;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(sorted.len() - 1);
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

/// Mean and standard error of the mean of `values`: the mean is NaN without values, the
/// standard error `None` with fewer than 2 (one value says nothing of the spread; a NaN would
/// become `null` in JSON, which no number reads back).
pub fn mean_se(values: &[f64]) -> (f64, Option<f64>) {
    let n = values.len();
    if n == 0 {
        return (f64::NAN, None);
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    if n < 2 {
        return (mean, None);
    }
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    (mean, Some((var / n as f64).sqrt()))
}

/// Mean and 95% confidence interval of the mean (Student's t) of `values`.
pub fn mean_ci95(values: &[f64]) -> (f64, Option<[f64; 2]>) {
    let n = values.len();
    let (mean, se) = mean_se(values);
    let Some(se) = se.filter(|_| n >= 2) else {
        return (mean, None);
    };
    let t = StudentsT::new(0.0, 1.0, (n - 1) as f64)
        .map(|d| d.inverse_cdf(0.975))
        .unwrap_or(1.96);
    (mean, Some([mean - t * se, mean + t * se]))
}

/// Summarises the runs of an experiment.
pub fn summarize(records: &[RunRecord]) -> Summary {
    let mut times: Vec<f64> = records.iter().map(|r| r.search_time_s).collect();
    let (mean, ci) = mean_ci95(&times);
    // A search time is never negative: neither is the interval of its mean (clipped at 0,
    // which keeps its coverage).
    let ci = ci.map(|[lo, hi]| [lo.max(0.0), hi]);
    times.sort_by(f64::total_cmp);
    let errors: u64 = records.iter().map(|r| u64::from(r.errors)).sum();
    Summary {
        runs: records.len() as u64,
        found: records.iter().filter(|r| r.found).count() as u64,
        censored: records.iter().filter(|r| r.censored).count() as u64,
        mean_search_time_s: mean,
        median_search_time_s: quantile(&times, 0.5),
        ci95_lo_s: ci.map(|[lo, _]| lo),
        ci95_hi_s: ci.map(|[_, hi]| hi),
        q1_s: quantile(&times, 0.25),
        q3_s: quantile(&times, 0.75),
        error_ratio: if records.is_empty() {
            0.0
        } else {
            errors as f64 / records.len() as f64
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_interpolate() {
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(quantile(&v, 0.5), 2.5);
        assert_eq!(quantile(&v, 0.25), 1.75);
        assert_eq!(quantile(&v, 1.0), 4.0);
        assert_eq!(quantile(&[7.0], 0.25), 7.0);
    }

    #[test]
    fn confidence_interval_uses_student_t() {
        let (m, ci) = mean_ci95(&[1.0, 2.0, 3.0]);
        assert_eq!(m, 2.0);
        let [lo, hi] = ci.unwrap_or([0.0, 0.0]);
        // t(0.975, 2) = 4.3027, s = 1, se = 1/sqrt(3).
        assert!((hi - 2.0 - 4.302_652_7 / 3f64.sqrt()).abs() < 1e-6, "{hi}");
        assert!((2.0 - lo - (hi - 2.0)).abs() < 1e-12);
        assert_eq!(mean_ci95(&[5.0]), (5.0, None));
    }

    #[test]
    fn score_counts_fires_once_and_distinct_errors() {
        let w = World::with_fires(10, vec![3, 7]);
        let mut s = Score::new(&w);
        s.confirm(3, 10.0);
        s.confirm(3, 11.0);
        s.confirm(5, 12.0);
        s.confirm(5, 13.0);
        assert!(!s.all_found());
        s.confirm(7, 20.0);
        assert!(s.all_found());
        assert_eq!(
            (s.fires_found(), s.errors(), s.last_found_t_s()),
            (2, 1, 20.0)
        );
    }
}
