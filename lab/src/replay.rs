//! One traced run rebuilt from the lines of `arson run --trace`: what `arson plot-run` draws.

use arson_orchestrator::engine::TraceEvent;

use crate::figures::RunPicture;

/// Why a trace gave no picture.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// A line is not a trace event.
    #[error("line {line}: not a trace event: {source}")]
    NotAnEvent {
        /// The line's number, from 1.
        line: usize,
        /// What the JSON decoder said.
        source: serde_json::Error,
    },
    /// The trace has no start event of that run.
    #[error("holds no run {0}")]
    NoRun(u64),
}

/// The picture of run `run` of a trace: every UAV's sampled cells, the final shared belief
/// rebuilt from every sample of the run (exact under the perfect channel, where every UAV holds
/// every sample), the fires and the confirmed cells.
pub fn run_picture(trace: &str, run: u64) -> Result<RunPicture, ReplayError> {
    let mut start = None;
    let mut end = None;
    let mut decisions = Vec::new();
    for (n, line) in trace
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
    {
        let event: TraceEvent =
            serde_json::from_str(line).map_err(|source| ReplayError::NotAnEvent {
                line: n + 1,
                source,
            })?;
        match &event {
            TraceEvent::Start { run: r, .. } if *r == run => start = Some(event),
            TraceEvent::Decision { run: r, .. } if *r == run => decisions.push(event),
            TraceEvent::End { run: r, .. } if *r == run => end = Some(event),
            _ => {}
        }
    }
    let Some(TraceEvent::Start {
        grid,
        agents,
        sensor,
        fires,
        ..
    }) = start
    else {
        return Err(ReplayError::NoRun(run));
    };
    let model = arson_agents::SensorModel {
        p_tp: sensor[0],
        p_fp: sensor[1],
        prior: sensor[2],
        p_sure: sensor[3],
    };
    let cells = grid[0] as usize * grid[1] as usize;
    let mut counts = vec![[0u32; 2]; cells];
    let mut paths = vec![Vec::new(); agents as usize];
    let mut confirmed: Vec<[u32; 2]> = Vec::new();
    for d in &decisions {
        if let TraceEvent::Decision {
            uav,
            cell,
            sample,
            confirmed: c,
            ..
        } = d
        {
            let i = (cell[1] - 1) as usize * grid[0] as usize + (cell[0] - 1) as usize;
            match sample {
                Some(true) => counts[i][0] += 1,
                Some(false) => counts[i][1] += 1,
                None => {}
            }
            if sample.is_some()
                && let Some(p) = paths.get_mut(*uav as usize)
            {
                p.push(*cell);
            }
            for cell in c {
                if !confirmed.contains(cell) {
                    confirmed.push(*cell);
                }
            }
        }
    }
    let posterior = counts
        .iter()
        .map(|[p, n]| model.posterior(*p, *n))
        .collect();
    let outcome = match end {
        Some(TraceEvent::End {
            found,
            search_time_s,
            ..
        }) => {
            format!(
                "{}, {:.3} h",
                if found { "found" } else { "censored" },
                search_time_s / 3600.0
            )
        }
        _ => "unfinished".to_string(),
    };
    Ok(RunPicture {
        title: format!("run {run} ({agents} UAVs): {outcome}"),
        grid,
        posterior,
        paths,
        fires,
        confirmed,
    })
}
