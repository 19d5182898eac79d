//! `arson plot-run`: one traced run drawn (the grid, each UAV's path, the final belief, the
//! fires and false confirmations).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context as _;
use clap::Args;

use crate::refuse::refuse;

/// Runs `arson plot-run`: rebuilds one traced run and draws it.
pub(crate) fn plot_run_command(args: &PlotRunArgs) -> anyhow::Result<ExitCode> {
    let extension = args
        .out
        .extension()
        .and_then(|x| x.to_str())
        .map(str::to_ascii_lowercase);
    let Some(extension) = extension.filter(|x| ["svg", "png", "pdf"].contains(&x.as_str())) else {
        return Ok(refuse(&format!(
            "--out {}: name the figure FILE.svg (a PNG is written beside it), FILE.png or \
             FILE.pdf",
            args.out.display()
        )));
    };
    let trace = match crate::replay::open_trace(&args.trace) {
        Ok(t) => t,
        Err(refused) => return Ok(refused),
    };
    let traced = match arson_lab::replay::read_run_from(
        trace,
        Some(args.run),
        arson_lab::replay::Parts::NoMessages,
    ) {
        Ok(t) => t,
        Err(e) => return Ok(refuse(&format!("{} {e}", args.trace.display()))),
    };
    if traced.end.is_none() {
        eprintln!(
            "warning: trace {} stops before run {} ends{}: the picture shows it up to its last \
             event",
            args.trace.display(),
            args.run,
            if traced.cut_line {
                " (its last line is cut)"
            } else {
                ""
            }
        );
    }
    let mut picture = arson_lab::replay::picture::run_picture(&traced);
    if let Some(title) = &args.title {
        picture.title.clone_from(title);
    }
    if extension == "svg" {
        arson_lab::figures::run_picture(&args.out, &picture).context("drawing the run")?;
        let png = args.out.with_extension("png");
        arson_lab::figures::svg_to_png(&args.out, &png).context("rendering the PNG")?;
        eprintln!("plot-run: {} and {}", args.out.display(), png.display());
        return Ok(ExitCode::SUCCESS);
    }
    // PNG or PDF alone: drawn through an SVG of a name of its own, removed after.
    let mut name = args.out.as_os_str().to_owned();
    name.push(".drawing.svg");
    let svg = PathBuf::from(name);
    arson_lab::figures::run_picture(&svg, &picture).context("drawing the run")?;
    let rendered = if extension == "png" {
        arson_lab::figures::svg_to_png(&svg, &args.out).context("rendering the PNG")
    } else {
        arson_lab::figures::svg_to_pdf(&svg, &args.out).context("rendering the PDF")
    };
    let removed = std::fs::remove_file(&svg).with_context(|| format!("removing {}", svg.display()));
    rendered?;
    removed?;
    eprintln!("plot-run: {}", args.out.display());
    Ok(ExitCode::SUCCESS)
}

/// Options of `arson plot-run`.
#[derive(Debug, Args)]
pub struct PlotRunArgs {
    /// A trace written by `arson run --trace`.
    #[arg(value_name = "FILE.jsonl")]
    pub trace: PathBuf,
    /// The figure: FILE.svg (a PNG is written beside it), FILE.png or FILE.pdf.
    #[arg(long, value_name = "FILE.svg|png|pdf")]
    pub out: PathBuf,
    /// Which run of the trace.
    #[arg(long, default_value_t = 0)]
    pub run: u64,
    /// The figure's title ("" for none) [default: the trace's run, seed and outcome].
    #[arg(long, value_name = "TEXT")]
    pub title: Option<String>,
}
