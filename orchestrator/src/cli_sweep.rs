//! `arson sweep` and `arson merge`: the parts of the command line that write an output folder.

use std::io::IsTerminal as _;
use std::path::Path;
use std::process::ExitCode;
use std::time::{Instant, SystemTime, UNIX_EPOCH};

use anyhow::Context as _;
use serde_json::json;

use crate::cli::{MergeArgs, PlotRunArgs, SweepArgs, refuse};
use crate::config::Transport;
use crate::engine::ipc::{AgentCommand, IpcOptions};
use crate::experiment::{run_inproc, run_ipc};
use crate::figures::Line;
use crate::sweep::plots::write_figures;
use crate::sweep::store::{JobResult, completed, merge, read_jobs, write_job, write_tables};
use crate::sweep::{Sweep, parse_shard};

fn unix_s() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

fn git_commit() -> Option<String> {
    let out = std::process::Command::new("git")
        .args(["rev-parse", "HEAD"])
        .output()
        .ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

fn machine() -> serde_json::Value {
    let hostname = std::fs::read_to_string("/etc/hostname")
        .map(|s| s.trim().to_string())
        .unwrap_or_default();
    json!({
        "hostname": hostname,
        "cpus": std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
        "os": std::env::consts::OS,
        "arch": std::env::consts::ARCH,
    })
}

/// Runs `arson sweep`.
pub(crate) fn sweep_command(args: &SweepArgs) -> anyhow::Result<ExitCode> {
    let transport = match args.transport.as_deref() {
        None => None,
        Some("inproc") => Some(Transport::Inproc),
        Some("ipc") => Some(Transport::Ipc),
        Some(other) => {
            return Ok(refuse(&format!(
                "invalid transport = {other:?}: ipc or inproc"
            )));
        }
    };
    let sweep = match Sweep::from_file(&args.file, transport) {
        Ok(s) => s,
        Err(e) => return Ok(refuse(&e)),
    };
    let (shard, shards) = match args.shard.as_deref().map(parse_shard).transpose() {
        Ok(s) => s.unwrap_or((0, 1)),
        Err(e) => return Ok(refuse(&e)),
    };
    let references = match read_references(&args.reference) {
        Ok(r) => r,
        Err(e) => return Ok(refuse(&e)),
    };
    let out = &args.out;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let done = match completed(out, &sweep) {
        Ok(d) => d,
        Err(e) => return Ok(refuse(&e)),
    };
    if !done.is_empty() && !args.resume {
        return Ok(refuse(&format!(
            "{} already holds {} finished job(s) of this sweep: add --resume to complete it, or use another --out",
            out.display(),
            done.len()
        )));
    }
    let todo: Vec<_> = sweep
        .shard(shard, shards)
        .filter(|j| !done.contains(&j.id))
        .collect();
    let total_runs: u64 = todo.iter().map(|j| j.config.runs).sum();
    let started = unix_s();
    let clock = Instant::now();
    let bar = if args.quiet || !std::io::stderr().is_terminal() {
        indicatif::ProgressBar::hidden()
    } else {
        let bar = indicatif::ProgressBar::new(total_runs);
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} runs, job {msg}, ETA {eta}",
        ) {
            bar.set_style(style);
        }
        bar
    };
    tracing::info!(jobs = todo.len(), runs = total_runs, "sweep starts");
    for job in &todo {
        bar.set_message(job.id.to_string());
        let runs = match job.config.transport {
            Transport::Inproc => run_inproc(&job.config).context("in-process engine")?,
            Transport::Ipc => {
                let options = IpcOptions::new(
                    AgentCommand::resolve(args.agent_bin.clone()),
                    job.config.agents,
                );
                run_ipc(&job.config, &options).with_context(|| format!("job {}", job.id))?
            }
        };
        write_job(out, &JobResult::new(&sweep, job, runs)).context("writing a job file")?;
        bar.inc(job.config.runs);
        tracing::debug!(job = job.id, "job done");
    }
    bar.finish_and_clear();
    let jobs = read_jobs(out).context("reading the job files")?;
    write_tables(out, &jobs).context("writing the tables")?;
    let figures = write_figures(out, &jobs, &references).context("drawing the figures")?;
    let manifest = json!({
        "figures": figures,
        "arson_version": env!("CARGO_PKG_VERSION"),
        "git_commit": git_commit(),
        "command": std::env::args().collect::<Vec<_>>(),
        "sweep_file": args.file.display().to_string(),
        "sweep_source": sweep.source,
        "fingerprint": sweep.fingerprint,
        "shard": [shard, shards],
        "jobs_in_sweep": sweep.jobs.len(),
        "jobs_in_folder": jobs.len(),
        "jobs_run_now": todo.len(),
        "configs": sweep.jobs.iter().map(|j| json!({"job": j.id, "config": j.config})).collect::<Vec<_>>(),
        "start_unix_s": started,
        "end_unix_s": unix_s(),
        "wall_s": clock.elapsed().as_secs_f64(),
        "machine": machine(),
    });
    write_manifest(out, &manifest)?;
    eprintln!(
        "sweep: ran {} job(s), {} runs in {:.2} s; {} of {} jobs complete in {}",
        todo.len(),
        total_runs,
        clock.elapsed().as_secs_f64(),
        jobs.len(),
        sweep.jobs.len(),
        out.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// Reads `LABEL=FILE.csv` reference lines (x in the first column, seconds in `mean_s`).
fn read_references(specs: &[String]) -> Result<Vec<Line>, String> {
    let mut lines = Vec::new();
    for spec in specs {
        let (label, file) = spec
            .split_once('=')
            .ok_or_else(|| format!("invalid reference = {spec:?}: LABEL=FILE.csv"))?;
        let bad = |m: String| format!("reference {file}: {m}");
        let mut r = csv::Reader::from_path(file).map_err(|e| bad(e.to_string()))?;
        let headers = r.headers().map_err(|e| bad(e.to_string()))?.clone();
        let col = headers
            .iter()
            .position(|h| h == "mean_s")
            .ok_or_else(|| bad("no column mean_s".into()))?;
        let mut points = Vec::new();
        for row in r.records() {
            let row = row.map_err(|e| bad(e.to_string()))?;
            let x: f64 = row
                .get(0)
                .unwrap_or("")
                .parse()
                .map_err(|_| bad(format!("bad x in {row:?}")))?;
            let y: f64 = row
                .get(col)
                .unwrap_or("")
                .parse()
                .map_err(|_| bad(format!("bad mean_s in {row:?}")))?;
            let h = y / 3600.0;
            points.push((x, h, h, h));
        }
        lines.push(Line {
            label: label.to_string(),
            points,
        });
    }
    Ok(lines)
}

fn write_manifest(out: &Path, manifest: &serde_json::Value) -> anyhow::Result<()> {
    let path = out.join("manifest.json");
    let text = serde_json::to_string_pretty(manifest).context("encoding the manifest")?;
    std::fs::write(&path, text + "\n").with_context(|| format!("writing {}", path.display()))
}

/// Runs `arson merge`.
pub(crate) fn merge_command(args: &MergeArgs) -> anyhow::Result<ExitCode> {
    let references = match read_references(&args.reference) {
        Ok(r) => r,
        Err(e) => return Ok(refuse(&e)),
    };
    for dir in &args.inputs {
        if !dir.is_dir() {
            return Ok(refuse(&format!("{} is not a folder", dir.display())));
        }
    }
    let jobs = match merge(&args.inputs, &args.out) {
        Ok(j) => j,
        Err(e) => return Ok(refuse(&e)),
    };
    write_figures(&args.out, &jobs, &references).context("drawing the figures")?;
    let manifest = json!({
        "arson_version": env!("CARGO_PKG_VERSION"),
        "git_commit": git_commit(),
        "command": std::env::args().collect::<Vec<_>>(),
        "merged_from": args.inputs.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
        "jobs_in_folder": jobs.len(),
        "end_unix_s": unix_s(),
        "machine": machine(),
    });
    write_manifest(&args.out, &manifest)?;
    eprintln!("merge: {} job(s) into {}", jobs.len(), args.out.display());
    Ok(ExitCode::SUCCESS)
}

/// Runs `arson plot-run`: rebuilds one traced run and draws it.
pub(crate) fn plot_run_command(args: &PlotRunArgs) -> anyhow::Result<ExitCode> {
    use crate::engine::TraceEvent;
    let text = match std::fs::read_to_string(&args.trace) {
        Ok(t) => t,
        Err(e) => {
            return Ok(refuse(&format!(
                "cannot read trace {}: {e}",
                args.trace.display()
            )));
        }
    };
    let mut start = None;
    let mut end = None;
    let mut decisions = Vec::new();
    for (n, line) in text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
    {
        let event: TraceEvent = match serde_json::from_str(line) {
            Ok(ev) => ev,
            Err(e) => {
                return Ok(refuse(&format!(
                    "{} line {}: not a trace event: {e}",
                    args.trace.display(),
                    n + 1
                )));
            }
        };
        match &event {
            TraceEvent::Start { run, .. } if *run == args.run => start = Some(event),
            TraceEvent::Decision { run, .. } if *run == args.run => decisions.push(event),
            TraceEvent::End { run, .. } if *run == args.run => end = Some(event),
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
        return Ok(refuse(&format!(
            "{} holds no run {}",
            args.trace.display(),
            args.run
        )));
    };
    // The final shared belief, rebuilt from every sample of the run (exact under the perfect
    // channel, where every UAV holds every sample).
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
    let picture = crate::figures::RunPicture {
        title: format!("run {} ({} UAVs): {outcome}", args.run, agents),
        grid,
        posterior,
        paths,
        fires,
        confirmed,
    };
    crate::figures::run_picture(&args.out, &picture).context("drawing the run")?;
    let png = args.out.with_extension("png");
    crate::figures::svg_to_png(&args.out, &png).context("rendering the PNG")?;
    eprintln!("plot-run: {} and {}", args.out.display(), png.display());
    Ok(ExitCode::SUCCESS)
}
