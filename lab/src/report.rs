//! What `arson run` prints: a short human summary, or one JSON document.

use std::fmt::Write as _;

use arson_orchestrator::experiment::ExperimentResult;

/// Hours from seconds.
fn h(s: f64) -> f64 {
    s / 3600.0
}

/// The human summary of an experiment.
pub fn human_summary(result: &ExperimentResult) -> String {
    let c = &result.config;
    let s = &result.summary;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "ARSOn: {} x {} UAV(s), grid {}x{} of {} m, P_TP {}, P_FP {}, prior {}, p_sure {}, {} fire(s), seed {}, {}",
        c.policy.name(),
        c.agents,
        c.grid_a,
        c.grid_b,
        c.cell_m,
        c.p_tp,
        c.p_fp,
        c.prior,
        c.p_sure,
        c.fires,
        c.seed,
        c.transport.name(),
    );
    let _ = writeln!(
        out,
        "runs {}   found {}   censored {} (at {} h)",
        s.runs, s.found, s.censored, c.max_time_h
    );
    let ci = match s.ci95_mean_s {
        Some([lo, hi]) => format!("[{:.3}, {:.3}]", h(lo), h(hi)),
        None => "n/a (one run)".to_string(),
    };
    let _ = writeln!(
        out,
        "search time: mean {:.3} h   median {:.3} h   95% CI of mean {}   q1 {:.3} h   q3 {:.3} h",
        h(s.mean_search_time_s),
        h(s.median_search_time_s),
        ci,
        h(s.q1_s),
        h(s.q3_s)
    );
    let lost: usize = result.runs.iter().map(|r| r.lost.len()).sum();
    let restarted: usize = result.runs.iter().map(|r| r.restarted.len()).sum();
    let rejected: u64 = result
        .runs
        .iter()
        .map(|r| r.rejected_messages.total())
        .sum();
    let _ = writeln!(
        out,
        "error ratio {:.3} (false confirmations per run)   UAVs lost {lost}   restarted {restarted}   messages rejected {rejected}",
        s.error_ratio
    );
    if s.censored > 0 {
        let _ = writeln!(
            out,
            "note: censored runs count at the censoring time, so mean and quantiles are lower bounds"
        );
    }
    out
}

/// The JSON document of an experiment.
pub fn json(result: &ExperimentResult) -> Result<String, serde_json::Error> {
    serde_json::to_string_pretty(result)
}
