//! `arson plot`: a sweep's figures redrawn from its job files with other choices (axis, facet,
//! scale, unit, title, formats), without running anything.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;

use arson_lab::figures::axis::TimeUnit;
use arson_lab::figures::style::{parse_font_px, parse_size};
use arson_lab::figures::{FigureStyle, Format, LegendPlace};
use arson_lab::references::{read_references, read_stored};
use arson_lab::sweep::plots::{BaselineLines, Metric, PlotError, PlotOptions};
use arson_lab::sweep::store::read_jobs;

use crate::refuse::refuse;

/// Options of `arson plot`.
#[derive(Debug, Args)]
pub struct PlotArgs {
    /// A sweep's output folder (what `arson sweep --out` or `arson merge --out` wrote).
    #[arg(value_name = "DIR")]
    pub dir: PathBuf,
    /// The axis along x [default: the sweep's last axis whose values are numbers].
    #[arg(long, value_name = "AXIS")]
    pub x: Option<String>,
    /// A line figure to draw: search-time, errors, duplicate-looks or belief-gap (repeatable)
    /// [default: every one that applies].
    #[arg(long = "y", value_name = "METRIC", value_parser = parse_metric)]
    pub y: Vec<Metric>,
    /// One panel per value of this axis, `policy` (one panel per policy) or `none` [default:
    /// the first axis that is not x].
    #[arg(long, value_name = "AXIS")]
    pub facet: Option<String>,
    /// The title of every figure [default: from the sweep's name and axes].
    #[arg(long, value_name = "TEXT")]
    pub title: Option<String>,
    /// A log x axis [default: when the x values span more than two decades].
    #[arg(long, conflicts_with = "linear_x")]
    pub log_x: bool,
    /// A linear x axis, whatever the values span.
    #[arg(long)]
    pub linear_x: bool,
    /// A log y axis on the line figures.
    #[arg(long)]
    pub log_y: bool,
    /// The time unit: s, min or h [default: from the data: s below 2 min, min below 2 h].
    #[arg(long, value_name = "UNIT", value_parser = parse_unit)]
    pub unit: Option<TimeUnit>,
    /// A file format: svg, png or pdf (repeatable, or comma-separated) [default: svg and png].
    #[arg(long, value_name = "FORMAT", value_parser = parse_format, value_delimiter = ',')]
    pub format: Vec<Format>,
    /// Where to write the figures (into OUT/figures) [default: DIR].
    #[arg(long, value_name = "OUT")]
    pub out: Option<PathBuf>,
    /// An extra line for the mean search time figure: LABEL=FILE.csv, x in the first column and
    /// the mean search time in seconds in a column `mean_search_time_s` (repeatable; drawn
    /// beside those the sweep was given, which DIR/references.csv keeps).
    #[arg(long, value_name = "LABEL=FILE.csv")]
    pub reference: Vec<String>,
    /// When the mean search time figure draws each cell's psychic time and lower bound (dashed):
    /// auto (on the figures against M), always or never [default: auto].
    #[arg(long, value_name = "WHEN", value_parser = parse_baselines)]
    pub baselines: Option<BaselineLines>,
    /// Every figure's width and height in pixels, WxH (200 to 8000 each; a PDF keeps the
    /// proportions) [default: from its panels, 520x360 each].
    #[arg(long, value_name = "WxH", value_parser = parse_size)]
    pub size: Option<(u32, u32)>,
    /// The text size of tick labels and legends, pixels (6 to 48); titles, captions and axis
    /// descriptions scale with it [default: 13].
    #[arg(long, value_name = "PX", value_parser = parse_font_px)]
    pub font_size: Option<u32>,
    /// Where the line figures' legend goes: below (under the panels), right (beside them) or
    /// none [default: below].
    #[arg(long, value_name = "WHERE", value_parser = parse_legend)]
    pub legend: Option<LegendPlace>,
}

fn parse_legend(text: &str) -> Result<LegendPlace, String> {
    LegendPlace::parse(text)
        .ok_or_else(|| format!("{text:?} is not a place: {}", LegendPlace::ALLOWED))
}

fn parse_baselines(text: &str) -> Result<BaselineLines, String> {
    BaselineLines::parse(text)
        .ok_or_else(|| format!("{text:?} is not a choice: {}", BaselineLines::ALLOWED))
}

fn parse_metric(text: &str) -> Result<Metric, String> {
    Metric::parse(text).ok_or_else(|| format!("{text:?} is not a metric: {}", Metric::ALLOWED))
}

fn parse_unit(text: &str) -> Result<TimeUnit, String> {
    TimeUnit::parse(text).ok_or_else(|| format!("{text:?} is not a unit: {}", TimeUnit::ALLOWED))
}

fn parse_format(text: &str) -> Result<Format, String> {
    Format::parse(text).ok_or_else(|| format!("{text:?} is not a format: {}", Format::ALLOWED))
}

/// Runs `arson plot`.
pub(crate) fn plot_command(args: &PlotArgs) -> anyhow::Result<ExitCode> {
    if !args.dir.is_dir() {
        return Ok(refuse(&format!(
            "{} is not a folder (give a sweep's output folder)",
            args.dir.display()
        )));
    }
    let jobs = match read_jobs(&args.dir) {
        Ok(j) => j,
        Err(e) => return Ok(refuse(&e)),
    };
    if jobs.is_empty() {
        return Ok(refuse(&format!(
            "{} holds no job files (jobs/job-*.json): not a sweep's output folder, or a sweep \
             that finished no job",
            args.dir.display()
        )));
    }
    let references = match read_stored(&args.dir).and_then(|mut kept| {
        kept.extend(read_references(&args.reference)?);
        Ok(kept)
    }) {
        Ok(r) => r,
        Err(e) => return Ok(refuse(&e)),
    };
    let out = args.out.clone().unwrap_or_else(|| args.dir.clone());
    let mut formats = args.format.clone();
    if formats.is_empty() {
        formats = PlotOptions::default().formats;
    }
    formats.dedup();
    let opts = PlotOptions {
        title: args.title.clone(),
        x: args.x.clone(),
        facet: args.facet.clone(),
        metrics: args.y.clone(),
        log_x: if args.log_x {
            Some(true)
        } else if args.linear_x {
            Some(false)
        } else {
            None
        },
        log_y: args.log_y,
        unit: args.unit,
        formats,
        baselines: args.baselines.unwrap_or(BaselineLines::Auto),
        style: FigureStyle {
            size_px: args.size,
            font_px: args.font_size.unwrap_or(FigureStyle::default().font_px),
            legend: args.legend.unwrap_or(FigureStyle::default().legend),
        },
    };
    match crate::merge::draw_figures(&out, &jobs, &references, &opts) {
        Ok((written, not_drawn)) => {
            for w in &written {
                println!("{w}");
            }
            // A figure asked for by --x, --y or --facet that could not be drawn is a refusal.
            let asked = args.x.is_some() || !args.y.is_empty() || args.facet.is_some();
            if asked && not_drawn > 0 {
                return Ok(refuse(&format!(
                    "{not_drawn} figure(s) asked for could not be drawn (see the notes above)"
                )));
            }
            Ok(ExitCode::SUCCESS)
        }
        Err(e) => match e.downcast_ref::<PlotError>() {
            Some(PlotError::Figure(_)) | None => Err(e),
            Some(refused) => Ok(refuse(refused)),
        },
    }
}
