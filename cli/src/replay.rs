//! `arson replay`: the page that plays one traced run.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context as _;
use clap::Args;

use arson_lab::replay::page::replay_page;
use arson_lab::replay::{Parts, read_run_from};

use crate::refuse::refuse;

/// Options of `arson replay`.
#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// A trace written by `arson run --trace`.
    #[arg(value_name = "TRACE.jsonl")]
    pub trace: PathBuf,
    /// The page to write: one self-contained HTML file (ends in .html or .htm).
    #[arg(long, value_name = "FILE.html")]
    pub out: PathBuf,
    /// Which run of the trace [default: its first].
    #[arg(long, value_name = "N")]
    pub run: Option<u64>,
    /// The page's title [default: the trace's file name and the run].
    #[arg(long, value_name = "TEXT")]
    pub title: Option<String>,
}

/// Runs `arson replay`.
pub(crate) fn replay_command(args: &ReplayArgs) -> anyhow::Result<ExitCode> {
    let is_html = args
        .out
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("html") || e.eq_ignore_ascii_case("htm"));
    if !is_html {
        return Ok(refuse(&format!(
            "--out {}: the replay page is HTML; give a file name ending in .html",
            args.out.display()
        )));
    }
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty())
        && !dir.is_dir()
    {
        return Ok(refuse(&format!(
            "--out {}: no folder {}",
            args.out.display(),
            dir.display()
        )));
    }
    let trace = match open_trace(&args.trace) {
        Ok(t) => t,
        Err(refused) => return Ok(refused),
    };
    let traced = match read_run_from(trace, args.run, Parts::All) {
        Ok(t) => t,
        Err(e) => return Ok(refuse(&format!("trace {} {e}", args.trace.display()))),
    };
    let run = traced.run;
    if traced.end.is_none() {
        eprintln!(
            "warning: trace {} stops before run {run} ends{}: the page shows it up to its last event",
            args.trace.display(),
            if traced.cut_line {
                " (its last line is cut)"
            } else {
                ""
            }
        );
    }
    let title = args.title.clone().unwrap_or_else(|| {
        let name = args
            .trace
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        format!("{name}: run {run}")
    });
    let page = replay_page(&traced, &title);
    std::fs::write(&args.out, page).with_context(|| format!("writing {}", args.out.display()))?;
    eprintln!(
        "replay: {} ({} decisions, {} messages, {} UAVs on {} x {})",
        args.out.display(),
        traced.decisions.len(),
        traced.messages.len(),
        traced.agents,
        traced.grid[0],
        traced.grid[1]
    );
    Ok(ExitCode::SUCCESS)
}

/// The trace at `path`, opened to be read line by line under its bound, or its refusal (exit
/// code 2, naming the file).
pub(crate) fn open_trace(
    path: &std::path::Path,
) -> Result<std::io::BufReader<arson_orchestrator::input::Bounded>, ExitCode> {
    arson_orchestrator::input::open_bounded(
        path,
        arson_orchestrator::input::MAX_TRACE_BYTES,
        "trace",
    )
    .map_err(|e| refuse(&format!("cannot read trace {}: {e}", path.display())))
}
