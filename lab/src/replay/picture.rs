//! One traced run rebuilt for its static picture: what `arson plot-run` draws.

use super::{ReplayError, read_run};
use crate::figures::RunPicture;

/// The picture of run `run` of a trace: every UAV's sampled cells, the final shared belief
/// rebuilt from every sample of the run (exact under the perfect channel, where every UAV holds
/// every sample), the fires and the confirmed cells.
pub fn run_picture(trace: &str, run: u64) -> Result<RunPicture, ReplayError> {
    let traced = read_run(trace, run)?;
    let [a, b] = traced.grid;
    let cells = a as usize * b as usize;
    let mut counts = vec![[0u32; 2]; cells];
    let mut paths = vec![Vec::new(); traced.agents as usize];
    let mut confirmed: Vec<[u32; 2]> = Vec::new();
    for d in &traced.decisions {
        let i = (d.cell[1] - 1) as usize * a as usize + (d.cell[0] - 1) as usize;
        match d.sample {
            Some(true) => counts[i][0] += 1,
            Some(false) => counts[i][1] += 1,
            None => {}
        }
        if d.sample.is_some()
            && let Some(p) = paths.get_mut(d.uav as usize)
        {
            p.push(d.cell);
        }
        for cell in &d.confirmed {
            if !confirmed.contains(cell) {
                confirmed.push(*cell);
            }
        }
    }
    let posterior = counts
        .iter()
        .enumerate()
        .map(|(cell, [p, n])| match &traced.prior_map {
            Some(map) => traced.model.posterior_from(map[cell], *p, *n),
            None => traced.model.posterior(*p, *n),
        })
        .collect();
    let outcome = match traced.end {
        Some(end) => {
            let unit = crate::figures::axis::TimeUnit::for_max_s(end.search_time_s);
            format!(
                "{} at {:.1} {}",
                if end.found { "found" } else { "censored" },
                end.search_time_s / unit.seconds(),
                unit.symbol()
            )
        }
        None => "unfinished".to_string(),
    };
    Ok(RunPicture {
        title: format!("run {run} ({} UAVs): {outcome}", traced.agents),
        grid: traced.grid,
        prior: traced.model.prior,
        posterior,
        paths,
        fires: traced.fires,
        confirmed,
    })
}
