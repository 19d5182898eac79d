//! Paired comparison of two policies over the same runs (issue 15).
//!
//! Both policies meet the same fires and sensor draws run by run (common random numbers), so the
//! difference is taken run by run: its mean, standard error and 95% confidence interval are
//! those of the paired differences, far tighter than two independent means would give.

use arson_orchestrator::scoring::{RunRecord, mean_ci95, mean_se};
use serde::Serialize;

/// What `arson compare A B` reports (differences are A - B).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    /// Policy A.
    pub a: String,
    /// Policy B.
    pub b: String,
    /// Runs paired.
    pub runs: u64,
    /// Mean search time of A, seconds.
    pub mean_search_time_a_s: f64,
    /// Mean search time of B, seconds.
    pub mean_search_time_b_s: f64,
    /// Mean of the paired differences A - B, seconds.
    pub diff_s: f64,
    /// Its standard error, seconds.
    pub diff_se_s: Option<f64>,
    /// Low end of its 95% confidence interval (Student's t), seconds; `None` below two runs.
    pub diff_ci95_lo_s: Option<f64>,
    /// High end of that interval, seconds; `None` below two runs.
    pub diff_ci95_hi_s: Option<f64>,
    /// `diff_s / mean_search_time_b_s`.
    pub rel_change: f64,
    /// Share of the runs in which A was strictly faster.
    pub a_faster_share: f64,
    /// False confirmations per run of A.
    pub error_ratio_a: f64,
    /// False confirmations per run of B.
    pub error_ratio_b: f64,
    /// Low end of the 95% confidence interval of the paired difference of false
    /// confirmations per run (A - B).
    pub error_ratio_diff_ci95_lo: Option<f64>,
    /// High end of that interval.
    pub error_ratio_diff_ci95_hi: Option<f64>,
    /// The lower bound on any policy's mean (`arson bound`), seconds.
    pub bound_s: f64,
    /// The psychic policy's mean search time over the same runs, seconds.
    pub psychic_mean_search_time_s: f64,
}

impl Comparison {
    /// The 95% confidence interval of the mean difference, `[lo, hi]` seconds.
    pub fn diff_ci95_s(&self) -> Option<[f64; 2]> {
        self.diff_ci95_lo_s
            .zip(self.diff_ci95_hi_s)
            .map(|(lo, hi)| [lo, hi])
    }

    /// The 95% confidence interval of the error ratios' difference, `[lo, hi]`.
    pub fn error_ratio_diff_ci95(&self) -> Option<[f64; 2]> {
        self.error_ratio_diff_ci95_lo
            .zip(self.error_ratio_diff_ci95_hi)
            .map(|(lo, hi)| [lo, hi])
    }
}

/// Why two sets of runs cannot be paired.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PairError {
    /// They differ in length or in the seed of some run.
    #[error("run {run} of A has seed {a}, of B {b}: the runs are not paired")]
    Unpaired {
        /// The first run that differs.
        run: usize,
        /// A's seed (or `None` past its end).
        a: String,
        /// B's seed.
        b: String,
    },
}

/// The paired comparison of `a` against `b` (the same runs, in order).
pub fn compare(
    (name_a, a): (&str, &[RunRecord]),
    (name_b, b): (&str, &[RunRecord]),
    bound_s: f64,
    psychic_mean_search_time_s: f64,
) -> Result<Comparison, PairError> {
    for run in 0..a.len().max(b.len()) {
        let (sa, sb) = (
            a.get(run).map(|r| r.run_seed),
            b.get(run).map(|r| r.run_seed),
        );
        if sa != sb {
            return Err(PairError::Unpaired {
                run,
                a: format!("{sa:?}"),
                b: format!("{sb:?}"),
            });
        }
    }
    let n = a.len();
    let times = |r: &[RunRecord]| -> Vec<f64> { r.iter().map(|x| x.search_time_s).collect() };
    let (ta, tb) = (times(a), times(b));
    let diffs: Vec<f64> = ta.iter().zip(&tb).map(|(x, y)| x - y).collect();
    let (diff_s, diff_ci95_s) = mean_ci95(&diffs);
    let diff_se_s = mean_se(&diffs).1;
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (mean_search_time_a_s, mean_search_time_b_s) = (mean(&ta), mean(&tb));
    let errors = |r: &[RunRecord]| -> Vec<f64> { r.iter().map(|x| f64::from(x.errors)).collect() };
    let (ea, eb) = (errors(a), errors(b));
    let error_diffs: Vec<f64> = ea.iter().zip(&eb).map(|(x, y)| x - y).collect();
    let error_ci = mean_ci95(&error_diffs).1;
    Ok(Comparison {
        a: name_a.to_string(),
        b: name_b.to_string(),
        runs: n as u64,
        mean_search_time_a_s,
        mean_search_time_b_s,
        diff_s,
        diff_se_s,
        diff_ci95_lo_s: diff_ci95_s.map(|[lo, _]| lo),
        diff_ci95_hi_s: diff_ci95_s.map(|[_, hi]| hi),
        rel_change: diff_s / mean_search_time_b_s,
        a_faster_share: ta.iter().zip(&tb).filter(|(x, y)| x < y).count() as f64 / n as f64,
        error_ratio_a: mean(&ea),
        error_ratio_b: mean(&eb),
        error_ratio_diff_ci95_lo: error_ci.map(|[lo, _]| lo),
        error_ratio_diff_ci95_hi: error_ci.map(|[_, hi]| hi),
        bound_s,
        psychic_mean_search_time_s,
    })
}

/// The human summary of a comparison.
pub fn summary(c: &Comparison) -> String {
    let ci = |v: Option<[f64; 2]>, unit: &str| match v {
        Some([lo, hi]) => format!("[{lo:.3}, {hi:.3}]{unit}"),
        None => "n/a (one run)".to_string(),
    };
    format!(
        "{a} against {b}, {n} paired runs:\n\
         mean search time: {a} {ma:.1} s, {b} {mb:.1} s; difference {d:+.1} s (s.e. {se} s, \
         95% CI {dci}), {rel:+.1} %\n\
         {a} faster in {share:.1} % of the runs\n\
         error ratio: {a} {ea:.3}, {b} {eb:.3} (difference 95% CI {eci})\n\
         lower bound {bound:.1} s, psychic {psy:.1} s\n",
        a = c.a,
        b = c.b,
        n = c.runs,
        ma = c.mean_search_time_a_s,
        mb = c.mean_search_time_b_s,
        d = c.diff_s,
        se = c
            .diff_se_s
            .map_or_else(|| "n/a".to_string(), |se| format!("{se:.1}")),
        dci = ci(c.diff_ci95_s(), " s"),
        rel = 100.0 * c.rel_change,
        share = 100.0 * c.a_faster_share,
        ea = c.error_ratio_a,
        eb = c.error_ratio_b,
        eci = ci(c.error_ratio_diff_ci95(), ""),
        bound = c.bound_s,
        psy = c.psychic_mean_search_time_s,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(run: u64, t: f64, errors: u32) -> RunRecord {
        RunRecord {
            run,
            run_seed: 100 + run,
            fires: Vec::new(),
            found: true,
            fires_found: 1,
            censored: false,
            search_time_s: t,
            errors,
            samples: 0,
            distance_m: Vec::new(),
            lost: Vec::new(),
            restarted: Vec::new(),
            rejected_messages: Default::default(),
            messages: Default::default(),
            duplicate_looks: 0,
            belief_spread: Default::default(),
        }
    }

    #[test]
    fn differences_are_paired_run_by_run() {
        let a = [record(0, 10.0, 0), record(1, 30.0, 1), record(2, 20.0, 0)];
        let b = [record(0, 12.0, 0), record(1, 29.0, 0), record(2, 26.0, 0)];
        let c = compare(("x", &a), ("y", &b), 5.0, 4.0).unwrap_or_else(|e| panic!("{e}"));
        // Differences -2, +1, -6: mean -7/3, variance (1/9 + 100/9 + 121/9) / 2 = 37/3,
        // s.e. sqrt(37/9).
        assert!((c.diff_s + 7.0 / 3.0).abs() < 1e-12);
        assert!(
            c.diff_se_s
                .is_some_and(|se| (se - (37.0_f64 / 9.0).sqrt()).abs() < 1e-12)
        );
        let [lo, hi] = c.diff_ci95_s().unwrap_or([f64::NAN; 2]);
        // t(0.975, 2 d.o.f.) = 4.3027.
        assert!((hi - lo - 2.0 * 4.302_652_7 * (37.0_f64 / 9.0).sqrt()).abs() < 1e-5);
        assert!(
            (c.mean_search_time_a_s - 20.0).abs() < 1e-12
                && (c.mean_search_time_b_s - 67.0 / 3.0).abs() < 1e-12
        );
        assert!((c.rel_change - (-7.0 / 3.0) / (67.0 / 3.0)).abs() < 1e-12);
        assert!((c.a_faster_share - 2.0 / 3.0).abs() < 1e-12);
        assert!((c.error_ratio_a - 1.0 / 3.0).abs() < 1e-12 && c.error_ratio_b == 0.0);
        assert_eq!((c.bound_s, c.psychic_mean_search_time_s), (5.0, 4.0));
        assert!(summary(&c).contains("x faster in 66.7 % of the runs"));
    }

    #[test]
    fn runs_of_other_seeds_are_not_paired() {
        let a = [record(0, 10.0, 0)];
        let mut b = [record(0, 10.0, 0)];
        b[0].run_seed = 7;
        assert!(matches!(
            compare(("x", &a), ("y", &b), 0.0, 0.0),
            Err(PairError::Unpaired { run: 0, .. })
        ));
        assert!(compare(("x", &a), ("y", &[]), 0.0, 0.0).is_err());
    }
}
