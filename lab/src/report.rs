//! What `arson run` prints without `--json`: a short human summary (with `--json` it prints the
//! [`ExperimentResult`] itself, stamped with the build by the command line).

use std::fmt::Write as _;

use arson_orchestrator::engine::incident::IncidentKind;
use arson_orchestrator::experiment::ExperimentResult;

/// Fewer runs than this and the summary says its interval means little (Student's t rests on
/// a nearly normal mean; search times are skewed).
pub const FEW_RUNS: u64 = 10;

/// The prior as the summary says it: one number, or the map files and the map's mean.
fn prior_text(c: &arson_orchestrator::config::RunConfig) -> String {
    let mut text = match &c.prior_map {
        Some(m) => format!("prior map {} (mean {:.3e})", m.path, c.sensor.prior),
        None => format!("prior {}", c.sensor.prior),
    };
    if let Some(f) = &c.fire_map {
        text.push_str(&format!(", fires drawn from {}", f.path));
    }
    text
}

/// The human summary of an experiment.
pub fn human_summary(result: &ExperimentResult) -> String {
    let c = &result.config;
    let s = &result.summary;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "ARSOn: {} x {} UAV(s), grid {}x{} of {} m, P_TP {}, P_FP {}, {}, p_sure {}, {} fire(s), seed {}, {}",
        c.policy.name(),
        c.agents,
        c.grid_a,
        c.grid_b,
        c.cell_m,
        c.sensor.p_tp,
        c.sensor.p_fp,
        prior_text(c),
        c.sensor.p_sure,
        c.fires,
        c.seed,
        c.transport.name(),
    );
    let _ = writeln!(
        out,
        "runs {}   found {}   censored {} (at {} h)",
        s.runs, s.found, s.censored, c.max_time_h
    );
    // One unit for every time of the line, chosen from the largest of them.
    let largest = [s.mean_search_time_s, s.q3_s]
        .into_iter()
        .chain(s.ci95_s().map(|[_, hi]| hi))
        .fold(0.0, f64::max);
    let unit = crate::figures::axis::TimeUnit::for_max_s(largest);
    let t = |v: f64| {
        let x = v / unit.seconds();
        if x == 0.0 {
            "0".to_string()
        } else if x >= 100.0 {
            format!("{x:.0}")
        } else if x >= 10.0 {
            format!("{x:.1}")
        } else {
            format!("{x:.2}")
        }
    };
    let u = unit.symbol();
    let ci = match s.ci95_s() {
        Some([lo, hi]) if s.runs < FEW_RUNS => format!(
            "[{}, {}] {u} (only {} runs: too few for this interval to mean much; it rests on a \
             nearly normal mean, use {FEW_RUNS} runs or more)",
            t(lo),
            t(hi),
            s.runs
        ),
        Some([lo, hi]) => format!("[{}, {}] {u}", t(lo), t(hi)),
        None => "n/a (one run)".to_string(),
    };
    let _ = writeln!(
        out,
        "search time: mean {} {u}   median {} {u}   q1 {} {u}   q3 {} {u}   95% CI of mean {}",
        t(s.mean_search_time_s),
        t(s.median_search_time_s),
        t(s.q1_s),
        t(s.q3_s),
        ci,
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
    let count = |kind| {
        result
            .incidents
            .iter()
            .filter(|i| i.incident.kind == kind)
            .count()
    };
    let (hung, crashed) = (count(IncidentKind::Hung), count(IncidentKind::Crashed));
    if hung + crashed > 0 {
        let _ = writeln!(
            out,
            "warning: agents hung {hung}, crashed {crashed} (each then lost like a UAV; not fault injections):"
        );
        for i in &result.incidents {
            let _ = writeln!(
                out,
                "  run {} UAV {}: {}",
                i.run, i.incident.uav, i.incident.detail
            );
        }
    }
    if let Some(stop) = &result.stopped {
        let _ = writeln!(
            out,
            "stopped early at run {} of {} ({}): {}",
            stop.run,
            c.runs,
            if stop.interrupted {
                "interrupted"
            } else {
                "error"
            },
            stop.reason
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use arson_orchestrator::config::RunConfig;
    use arson_orchestrator::engine::incident::{Incident, IncidentKind};
    use arson_orchestrator::experiment::{RunIncident, Stopped};
    use arson_orchestrator::scoring::summarize;

    use super::*;

    fn result(incidents: Vec<RunIncident>, stopped: Option<Stopped>) -> ExperimentResult {
        ExperimentResult {
            config: RunConfig::defaults(),
            runs: Vec::new(),
            summary: summarize(&[]),
            incidents,
            stopped,
            strangers: None,
        }
    }

    #[test]
    fn hangs_crashes_and_an_early_stop_are_said_in_words() {
        let incident = |run, uav, kind, detail: &str| RunIncident {
            run,
            incident: Incident {
                uav,
                kind,
                detail: detail.into(),
            },
        };
        let text = human_summary(&result(
            vec![
                incident(3, 1, IncidentKind::Hung, "no answer within 3s; killed"),
                incident(7, 2, IncidentKind::Crashed, "SIGSEGV (signal: 11)"),
            ],
            Some(Stopped {
                run: 9,
                interrupted: false,
                reason: "the agent process of UAV 0 failed".into(),
            }),
        ));
        assert!(text.contains("warning: agents hung 1, crashed 1"), "{text}");
        assert!(
            text.contains("  run 3 UAV 1: no answer within 3s; killed"),
            "{text}"
        );
        assert!(
            text.contains("  run 7 UAV 2: SIGSEGV (signal: 11)"),
            "{text}"
        );
        assert!(
            text.contains(
                "stopped early at run 9 of 100 (error): the agent process of UAV 0 failed"
            ),
            "{text}"
        );
        let quiet = human_summary(&result(Vec::new(), None));
        assert!(
            !quiet.contains("warning") && !quiet.contains("stopped"),
            "{quiet}"
        );
    }

    #[test]
    fn a_complete_experiment_has_no_incidents_or_stop_in_its_json() {
        // `arson run --json` prints this serialization, stamped with the build.
        let v = serde_json::to_value(result(Vec::new(), None)).unwrap_or_else(|e| panic!("{e}"));
        assert!(
            v.get("incidents").is_none() && v.get("stopped").is_none(),
            "{v}"
        );
    }
}
