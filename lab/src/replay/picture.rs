//! One traced run rebuilt for its static picture: what `arson plot-run` draws.

use super::TracedRun;
use crate::figures::RunPicture;

/// The picture of a traced run: every UAV's sampled cells, the final shared belief rebuilt from
/// every sample of the run (exact under the perfect channel, where every UAV holds every
/// sample), the fires and the confirmed cells. Its messages are not needed
/// ([`super::Parts::NoMessages`]).
pub fn run_picture(traced: &TracedRun) -> RunPicture {
    let run = traced.run;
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
    RunPicture {
        title: format!("run {run} ({} UAVs): {outcome}", traced.agents),
        grid: traced.grid,
        prior: traced.model.prior,
        posterior,
        paths,
        fires: traced.fires.clone(),
        confirmed,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::replay::read_run;

    /// Regression (issue 19): a traced run with a prior map was drawn with every cell at the
    /// map's mean; each cell's posterior starts from its own prior.
    #[test]
    fn a_prior_map_gives_each_cell_its_own_posterior() {
        let trace = concat!(
            r#"{"type":"start","run":0,"seed":1,"fires":[[2,1]],"grid":[2,1],"agents":1,"sensor":[0.9,0.1,0.05,0.95],"prior_map":[0.0,0.1]}"#,
            "\n",
            r#"{"type":"decision","run":0,"t_s":0.0,"uav":0,"cell":[1,1],"sample":null,"posterior":null,"next":[2,1],"confirmed":[],"belief_digest":0}"#,
            "\n",
            r#"{"type":"decision","run":0,"t_s":5.0,"uav":0,"cell":[2,1],"sample":true,"posterior":0.5,"next":[2,1],"confirmed":[],"belief_digest":1}"#,
            "\n",
        );
        let pic = run_picture(&read_run(trace, 0).unwrap_or_else(|e| panic!("{e}")));
        // Cell (2, 1): prior 0.1, one positive: 0.9 * 0.1 / (0.9 * 0.1 + 0.1 * 0.9) = 0.5.
        assert!(
            (pic.posterior[1] - 0.5).abs() < 1e-12,
            "{:?}",
            pic.posterior
        );
        assert_eq!(pic.posterior[0], 0.0);
        let short = trace.replacen("[0.0,0.1]", "[0.1]", 1);
        assert_eq!(
            read_run(&short, 0).err().map(|e| e.to_string()).as_deref(),
            Some("run 0: a prior map of 1 values for a grid of 2 cells")
        );
    }
}
