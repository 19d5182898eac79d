//! The figures of a sweep's output folder, drawn from its job files: what `arson sweep` writes
//! and `arson plot` redraws with other choices, without running anything.
//!
//! - `boxplots`: the search times of every cell, one box per policy, one scale for all panels.
//! - `mean` (search time), `errors` (false confirmations per run) and, when the UAVs sent
//!   messages, `duplicate_looks` and `belief_gap`: a statistic with its 95% CI against a numeric
//!   axis, one line per policy, one panel per value of another axis (small multiples).
//!
//! A figure that cannot be drawn is never skipped in silence: [`Figures::notes`] says why.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::store::JobResult;
use crate::figures::axis::TimeUnit;
use crate::figures::{
    COLOURS, Facet, FigureError, FigureStyle, Format, Line, LineFigure, Panel, boxplots, export,
    line_figure, log_possible, mean_with_ci,
};
use arson_orchestrator::scoring::RunRecord;

/// A statistic a line figure draws.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Metric {
    /// The mean search time (`mean`).
    SearchTime,
    /// False confirmations per run (`errors`).
    Errors,
    /// Duplicate looks per run (`duplicate_looks`).
    DuplicateLooks,
    /// The largest log-odds gap between UAVs at the end (`belief_gap`).
    BeliefGap,
}

impl Metric {
    /// Every metric, in the order figures are drawn.
    pub const ALL: [Metric; 4] = [
        Self::SearchTime,
        Self::Errors,
        Self::DuplicateLooks,
        Self::BeliefGap,
    ];

    /// The metrics' names, for messages.
    pub const ALLOWED: &'static str = "search-time, errors, duplicate-looks or belief-gap";

    /// The metric named `text`.
    pub fn parse(text: &str) -> Option<Self> {
        match text {
            "search-time" | "mean" => Some(Self::SearchTime),
            "errors" => Some(Self::Errors),
            "duplicate-looks" => Some(Self::DuplicateLooks),
            "belief-gap" => Some(Self::BeliefGap),
            _ => None,
        }
    }

    /// Its figure's file stem.
    pub fn stem(self) -> &'static str {
        match self {
            Self::SearchTime => "mean",
            Self::Errors => "errors",
            Self::DuplicateLooks => "duplicate_looks",
            Self::BeliefGap => "belief_gap",
        }
    }

    /// Whether it means anything only when the UAVs sent messages.
    fn needs_messages(self) -> bool {
        matches!(self, Self::DuplicateLooks | Self::BeliefGap)
    }

    fn of_run(self, r: &RunRecord, unit: TimeUnit) -> f64 {
        match self {
            Self::SearchTime => r.search_time_s / unit.seconds(),
            Self::Errors => f64::from(r.errors),
            Self::DuplicateLooks => r.duplicate_looks as f64,
            Self::BeliefGap => r.belief_spread.max_log_odds_gap,
        }
    }

    fn describe(self, unit: TimeUnit) -> String {
        match self {
            Self::SearchTime => format!("mean search time ({}), 95% CI", unit.symbol()),
            Self::Errors => "false confirmations per run, 95% CI".into(),
            Self::DuplicateLooks => "duplicate looks per run, 95% CI".into(),
            Self::BeliefGap => "largest log-odds gap between UAVs (nats), 95% CI".into(),
        }
    }

    fn headline(self) -> &'static str {
        match self {
            Self::SearchTime => "mean search time",
            Self::Errors => "false confirmations",
            Self::DuplicateLooks => "duplicate looks",
            Self::BeliefGap => "belief gap between UAVs",
        }
    }
}

/// The choices of a sweep's figures; the default is what `arson sweep` draws.
#[derive(Debug, Clone, PartialEq)]
pub struct PlotOptions {
    /// The title [default: from the sweep's name and axes].
    pub title: Option<String>,
    /// The axis along x [default: the last numeric axis].
    pub x: Option<String>,
    /// The axis whose values get a panel each, `policy`, or `none` [default: the first other
    /// axis].
    pub facet: Option<String>,
    /// The line figures [default: every one that applies].
    pub metrics: Vec<Metric>,
    /// Log x: `None` leaves it to the data (more than two decades).
    pub log_x: Option<bool>,
    /// Log y on the line figures.
    pub log_y: bool,
    /// The time unit [default: from the data].
    pub unit: Option<TimeUnit>,
    /// The file formats.
    pub formats: Vec<Format>,
    /// When the mean search time figure draws the cells' baselines.
    pub baselines: BaselineLines,
    /// The figures' size, text size and legend.
    pub style: FigureStyle,
}

/// When the mean search time figure draws each cell's psychic time and lower bound
/// ([`super::baselines`]), dashed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BaselineLines {
    /// On the figures against the number of UAVs (the M plots).
    Auto,
    /// On every mean search time figure.
    Always,
    /// Never.
    Never,
}

impl BaselineLines {
    /// The choices' names, for messages.
    pub const ALLOWED: &'static str = "auto (against M only), always or never";

    /// The choice named `text`.
    pub fn parse(text: &str) -> Option<Self> {
        match text {
            "auto" => Some(Self::Auto),
            "always" => Some(Self::Always),
            "never" => Some(Self::Never),
            _ => None,
        }
    }
}

impl Default for PlotOptions {
    fn default() -> Self {
        Self {
            title: None,
            x: None,
            facet: None,
            metrics: Vec::new(),
            log_x: None,
            log_y: false,
            unit: None,
            formats: vec![Format::Svg, Format::Png],
            baselines: BaselineLines::Auto,
            style: FigureStyle::default(),
        }
    }
}

/// What [`write_figures`] wrote, and why any figure was not drawn.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Figures {
    /// The files written.
    pub written: Vec<PathBuf>,
    /// Why a figure was not drawn, one sentence each.
    pub notes: Vec<String>,
    /// How a figure drawn differs from what was asked (a linear axis for a log one, baselines
    /// missing), one sentence each.
    pub remarks: Vec<String>,
}

/// Why a sweep's figures were refused.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// No job files.
    #[error("no finished jobs to draw")]
    NoJobs,
    /// An option names an axis the sweep does not have.
    #[error("--{option} {axis}: the sweep has no axis {axis} (it has {allowed})")]
    NoAxis {
        /// `x` or `facet`.
        option: &'static str,
        /// The axis named.
        axis: String,
        /// The sweep's axes.
        allowed: String,
    },
    /// The x axis has values that are not numbers.
    #[error("--x {axis}: its values are not numbers ({value:?}), so it cannot be an x axis")]
    NotNumeric {
        /// The axis.
        axis: String,
        /// A value that is not a number.
        value: String,
    },
    /// The facet is the x axis.
    #[error("--facet {0}: that is the x axis; facet by another axis, policy or none")]
    FacetIsX(String),
    /// A figure failed to draw.
    #[error(transparent)]
    Figure(#[from] FigureError),
}

/// Adds point `p` to the line `label` of the panel `facet`, making either when it is new.
fn add_point(
    facets: &mut Vec<Facet>,
    facet: String,
    label: String,
    p: (f64, f64, f64, f64),
    reference: bool,
) {
    let k = match facets.iter().position(|f| f.title == facet) {
        Some(k) => k,
        None => {
            facets.push(Facet {
                title: facet,
                lines: Vec::new(),
            });
            facets.len() - 1
        }
    };
    let lines = &mut facets[k].lines;
    match lines.iter_mut().find(|l| l.label == label) {
        Some(l) => l.points.push(p),
        None => lines.push(Line {
            label,
            points: vec![p],
            reference,
        }),
    }
}

/// The number an axis value stands for on a plot: the value itself, or `A B` for a grid `AxB`.
fn numeric(value: &str) -> Option<f64> {
    if let Ok(x) = value.parse::<f64>() {
        return Some(x);
    }
    let (a, b) = value.split_once(['x', 'X'])?;
    Some(a.trim().parse::<f64>().ok()? * b.trim().parse::<f64>().ok()?)
}

/// How an axis reads on a figure: `P_TP`, `M (UAVs)`, ...
pub fn axis_name(key: &str) -> String {
    match key {
        "ptp" => "P_TP".into(),
        "pfp" => "P_FP".into(),
        "agents" | "uavs" => "M (UAVs)".into(),
        "grid" => "cells A x B".into(),
        "drop" => "message loss probability".into(),
        "latency-s" => "latency (s)".into(),
        "range-m" => "radio range (m)".into(),
        "cell-m" => "cell size (m)".into(),
        "speed" => "speed (m/s)".into(),
        other => other.replace('-', " "),
    }
}

/// An axis in a panel's title, short: `M = 4, loss = 0.3`.
fn axis_short(key: &str) -> String {
    match key {
        "agents" | "uavs" => "M".into(),
        "drop" => "loss".into(),
        "latency-s" => "latency (s)".into(),
        "range-m" => "range (m)".into(),
        other => axis_name(other),
    }
}

/// The title of a sweep's figure: `Fig 4-8: mean search time against M (UAVs)` for a sweep named
/// after a thesis figure, else the headline and the sweep's name.
fn title_of(sweep: &str, what: &str) -> String {
    let thesis = sweep
        .strip_prefix("fig")
        .and_then(|rest| rest.split_once('-'))
        .and_then(|(a, b)| {
            let b: String = b.chars().take_while(char::is_ascii_digit).collect();
            (a.chars().all(|c| c.is_ascii_digit()) && !a.is_empty() && !b.is_empty())
                .then(|| format!("Fig {a}-{b}"))
        });
    match thesis {
        Some(fig) => format!("{fig}: {what}"),
        None => format!("{what} ({sweep})"),
    }
}

/// How the line figures are split into panels.
#[derive(Debug, Clone, Copy, PartialEq)]
enum FacetBy {
    /// One panel.
    None,
    /// A panel per policy.
    Policy,
    /// A panel per value of this axis.
    Axis(usize),
}

/// The sweep's axes, and the x axis and facet of its line figures as `opts` asks or by default.
struct Layout<'a> {
    sweep: String,
    axes: Vec<String>,
    /// The x axis: as asked, else the last whose values are all numbers; none when no axis
    /// has numbers only (boxplots only).
    x_axis: Option<usize>,
    facet: FacetBy,
    jobs: &'a BTreeMap<usize, JobResult>,
}

impl<'a> Layout<'a> {
    fn new(jobs: &'a BTreeMap<usize, JobResult>, opts: &PlotOptions) -> Result<Self, PlotError> {
        let first = jobs.values().next().ok_or(PlotError::NoJobs)?;
        let axes: Vec<String> = first.axes.iter().map(|(k, _)| k.clone()).collect();
        let axis_index = |option: &'static str, name: &str| {
            axes.iter()
                .position(|a| a == name)
                .ok_or_else(|| PlotError::NoAxis {
                    option,
                    axis: name.to_string(),
                    allowed: if axes.is_empty() {
                        "none".into()
                    } else {
                        axes.join(", ")
                    },
                })
        };
        let x_axis = match &opts.x {
            Some(name) => {
                let i = axis_index("x", name)?;
                if let Some(j) = jobs.values().find(|j| numeric(&j.axes[i].1).is_none()) {
                    return Err(PlotError::NotNumeric {
                        axis: name.clone(),
                        value: j.axes[i].1.clone(),
                    });
                }
                Some(i)
            }
            None => (0..axes.len())
                .rev()
                .find(|&i| jobs.values().all(|j| numeric(&j.axes[i].1).is_some())),
        };
        // The facet: as asked (an axis, policy or none), else the first other axis.
        let facet = match opts.facet.as_deref() {
            Some("none") => FacetBy::None,
            Some("policy") => FacetBy::Policy,
            Some(name) => {
                let i = axis_index("facet", name)?;
                if Some(i) == x_axis {
                    return Err(PlotError::FacetIsX(name.to_string()));
                }
                FacetBy::Axis(i)
            }
            None => (0..axes.len())
                .find(|&i| Some(i) != x_axis)
                .map_or(FacetBy::None, FacetBy::Axis),
        };
        Ok(Layout {
            sweep: first.sweep.clone(),
            axes,
            x_axis,
            facet,
            jobs,
        })
    }

    /// The panel of job `j` in the line figures.
    fn facet_of(&self, j: &JobResult) -> String {
        match self.facet {
            FacetBy::None => String::new(),
            FacetBy::Policy => j.policy.clone(),
            FacetBy::Axis(i) => format!("{} = {}", axis_short(&j.axes[i].0), j.axes[i].1),
        }
    }

    /// The axes a line stands for within its panel: neither x nor the facet.
    fn others_of(&self, j: &JobResult, x_axis: usize) -> Vec<String> {
        j.axes
            .iter()
            .enumerate()
            .filter(|&(i, _)| i != x_axis && self.facet != FacetBy::Axis(i))
            .map(|(_, (k, v))| format!("{} = {v}", axis_short(k)))
            .collect()
    }
}

/// Writes the figures of the sweep whose jobs are `jobs` into `out/figures/`, with `references`
/// (search times in seconds) on the mean search time figure. Returns the files written and why
/// any figure was not drawn.
pub fn write_figures(
    out: &Path,
    jobs: &BTreeMap<usize, JobResult>,
    references: &[Line],
    opts: &PlotOptions,
) -> Result<Figures, PlotError> {
    let layout = Layout::new(jobs, opts)?;
    let dir = out.join("figures");
    std::fs::create_dir_all(&dir).map_err(|e| FigureError {
        path: dir.display().to_string(),
        message: e.to_string(),
    })?;
    let mut figures = Figures::default();
    write_boxplots(&dir, &layout, opts, &mut figures)?;
    let Some(x_axis) = layout.x_axis else {
        let axes = &layout.axes;
        figures.notes.push(if axes.is_empty() {
            "no line figures: the sweep has no axis to draw them against (boxplots only)".into()
        } else {
            format!(
                "no line figures: no axis has numbers only ({}); boxplots only",
                axes.join(", ")
            )
        });
        return Ok(figures);
    };
    let messages = jobs
        .values()
        .any(|j| j.runs.iter().any(|r| r.messages.sent > 0));
    let metrics: Vec<Metric> = if opts.metrics.is_empty() {
        Metric::ALL.to_vec()
    } else {
        opts.metrics.clone()
    };
    // The line figures draw means: their unit comes from the means' intervals, not from the
    // longest single run the boxplots show (one run of 3 h should not put 10 min means in h).
    let unit = opts.unit.unwrap_or_else(|| {
        let max_s = jobs
            .values()
            .map(|j| {
                let s = &j.summary;
                s.ci95_s().map_or(s.mean_search_time_s, |[_, hi]| hi)
            })
            .fold(0.0, f64::max);
        TimeUnit::for_max_s(max_s)
    });
    for metric in metrics {
        if metric.needs_messages() && !messages {
            // Asked for, it is said; by default these figures are only made when they apply.
            if !opts.metrics.is_empty() {
                figures.notes.push(format!(
                    "{}: not drawn, the UAVs sent no messages (one UAV each, or a channel that \
                     delivers nothing)",
                    metric.stem()
                ));
            }
            continue;
        }
        let mut facets = metric_facets(&layout, x_axis, metric, unit);
        let x_key = &layout.axes[x_axis];
        let wants_baselines = match opts.baselines {
            BaselineLines::Never => false,
            BaselineLines::Always => true,
            BaselineLines::Auto => matches!(x_key.as_str(), "agents" | "uavs"),
        };
        if metric == Metric::SearchTime && wants_baselines {
            add_baselines(&layout, x_axis, unit, &mut facets, &mut figures);
        }
        for f in &mut facets {
            for l in &mut f.lines {
                l.points.sort_by(|a, b| a.0.total_cmp(&b.0));
            }
            if metric == Metric::SearchTime {
                f.lines.extend(references.iter().map(|r| in_unit(r, unit)));
            }
        }
        let what = format!("{} against {}", metric.headline(), axis_name(x_key));
        let figure = LineFigure {
            title: opts
                .title
                .clone()
                .unwrap_or_else(|| title_of(&layout.sweep, &what)),
            x_desc: axis_name(x_key),
            y_desc: metric.describe(unit),
            log_x: opts.log_x,
            log_y: opts.log_y,
            facets,
        };
        write_line_figure(&dir, metric, &figure, &layout.axes, opts, &mut figures)?;
    }
    Ok(figures)
}

/// The boxplots: a panel per cell, in job order; rows by the first axis when there are two.
fn write_boxplots(
    dir: &Path,
    layout: &Layout<'_>,
    opts: &PlotOptions,
    figures: &mut Figures,
) -> Result<(), PlotError> {
    let (jobs, axes) = (layout.jobs, &layout.axes);
    let unit = opts.unit.unwrap_or_else(|| {
        let max_s = jobs
            .values()
            .flat_map(|j| j.runs.iter().map(|r| r.search_time_s))
            .fold(0.0, f64::max);
        TimeUnit::for_max_s(max_s)
    });
    let mut cells: BTreeMap<usize, Vec<&JobResult>> = BTreeMap::new();
    for j in jobs.values() {
        cells.entry(j.cell).or_default().push(j);
    }
    let panels: Vec<Panel> = cells
        .values()
        .map(|js| Panel {
            title: js[0]
                .axes
                .iter()
                .map(|(k, v)| format!("{} = {v}", axis_short(k)))
                .collect::<Vec<_>>()
                .join(", "),
            boxes: js
                .iter()
                .map(|j| {
                    let v = j.runs.iter().map(|r| r.search_time_s / unit.seconds());
                    (j.policy.clone(), v.collect())
                })
                .collect(),
        })
        .collect();
    let columns = if axes.len() == 2 {
        let mut seen: Vec<&str> = jobs.values().map(|j| j.axes[1].1.as_str()).collect();
        seen.sort_unstable();
        seen.dedup();
        seen.len()
    } else {
        panels.len().min(4)
    };
    let over = if axes.is_empty() {
        String::new()
    } else {
        format!(
            " for each {}",
            axes.iter()
                .map(|a| axis_name(a))
                .collect::<Vec<_>>()
                .join(" and ")
        )
    };
    let title = opts
        .title
        .clone()
        .unwrap_or_else(|| title_of(&layout.sweep, &format!("search time of each policy{over}")));
    let path = dir.join("boxplots.svg");
    if opts.log_y && !log_possible(&panels) {
        figures.remarks.push(
            "boxplots: drawn on a linear y axis, not the log axis asked for: some search time \
             is 0"
                .into(),
        );
    }
    boxplots(
        &path,
        &title,
        &format!("search time ({})", unit.symbol()),
        &panels,
        columns,
        opts.log_y,
        &opts.style,
    )?;
    figures.written.extend(export(&path, &opts.formats)?);
    Ok(())
}

/// The jobs as panels of lines of `metric` against the x axis: a point per job, its mean with
/// the 95 % interval.
fn metric_facets(layout: &Layout<'_>, x_axis: usize, metric: Metric, unit: TimeUnit) -> Vec<Facet> {
    let mut facets: Vec<Facet> = Vec::new();
    for j in layout.jobs.values() {
        let mut label: Vec<String> = Vec::new();
        if layout.facet != FacetBy::Policy {
            label.push(j.policy.clone());
        }
        label.extend(layout.others_of(j, x_axis));
        let x = numeric(&j.axes[x_axis].1).unwrap_or(f64::NAN);
        let values: Vec<f64> = j.runs.iter().map(|r| metric.of_run(r, unit)).collect();
        let (m, lo, hi) = mean_with_ci(&values);
        add_point(
            &mut facets,
            layout.facet_of(j),
            label.join(", "),
            (x, m, lo, hi),
            false,
        );
    }
    facets
}

/// The psychic and lower-bound lines of the jobs' baselines, one point per cell (psychic left
/// out when the sweep runs it: its own line is the same runs).
fn add_baselines(
    layout: &Layout<'_>,
    x_axis: usize,
    unit: TimeUnit,
    facets: &mut Vec<Facet>,
    figures: &mut Figures,
) {
    let has_psychic = layout.jobs.values().any(|j| j.policy == "psychic");
    let mut seen_cells = Vec::new();
    for j in layout.jobs.values() {
        let Some(b) = &j.baselines else { continue };
        if seen_cells.contains(&j.cell) {
            continue;
        }
        seen_cells.push(j.cell);
        let x = numeric(&j.axes[x_axis].1).unwrap_or(f64::NAN);
        let lines = [
            (
                "psychic (told the fires)",
                b.psychic_mean_search_time_s,
                !has_psychic,
            ),
            ("lower bound (any policy on the evidence)", b.bound_s, true),
        ];
        for (what, value_s, drawn) in lines {
            if !drawn {
                continue;
            }
            let label = std::iter::once(what.to_string())
                .chain(layout.others_of(j, x_axis))
                .collect::<Vec<_>>()
                .join(", ");
            let m = value_s / unit.seconds();
            add_point(facets, layout.facet_of(j), label, (x, m, m, m), true);
        }
    }
    if seen_cells.is_empty() {
        figures.remarks.push(
            "mean: no baselines in the job files (a sweep with `baselines = false`, or one run \
             before they existed)"
                .into(),
        );
    }
}

/// A reference line (search times in seconds) in `unit`.
fn in_unit(reference: &Line, unit: TimeUnit) -> Line {
    let s = unit.seconds();
    Line {
        points: reference
            .points
            .iter()
            .map(|p| (p.0, p.1 / s, p.2 / s, p.3 / s))
            .collect(),
        ..reference.clone()
    }
}

/// Draws one line figure, unless it has more lines in a panel than colours (then says why).
fn write_line_figure(
    dir: &Path,
    metric: Metric,
    figure: &LineFigure,
    axes: &[String],
    opts: &PlotOptions,
    figures: &mut Figures,
) -> Result<(), PlotError> {
    if figure.most_lines() > COLOURS {
        figures.notes.push(format!(
            "{}: not drawn, {} lines in one panel and {COLOURS} colours to tell them apart; \
             choose a facet with --facet (policy or one of {})",
            metric.stem(),
            figure.most_lines(),
            axes.join(", ")
        ));
        return Ok(());
    }
    if figure.log_y && !figure.log_y_possible() {
        figures.remarks.push(format!(
            "{}: drawn on a linear y axis, not the log axis asked for: a value or the lower end \
             of its interval is 0 or below",
            metric.stem()
        ));
    }
    let path = dir.join(format!("{}.svg", metric.stem()));
    line_figure(&path, figure, &opts.style)?;
    figures.written.extend(export(&path, &opts.formats)?);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use arson_orchestrator::config::{RawConfig, validate};
    use arson_orchestrator::experiment::run_inproc;
    use arson_orchestrator::scoring::summarize;

    /// Regression: the mean figure took its unit from the longest single run, so one run of
    /// 2.5 h put means of about 12 min in hours (0.2 h) in comm-latency's figure.
    #[test]
    fn the_mean_figure_takes_its_unit_from_the_means_and_the_boxplots_from_the_runs() {
        let raw = RawConfig {
            grid: Some("4x4".into()),
            runs: Some(30),
            transport: Some("inproc".into()),
            ..RawConfig::default()
        };
        let cfg = validate(&raw).unwrap_or_else(|e| panic!("{e}"));
        let mut jobs = BTreeMap::new();
        for (id, agents) in ["1", "2"].into_iter().enumerate() {
            let mut runs = run_inproc(&cfg).unwrap_or_else(|e| panic!("{e}"));
            for (k, r) in runs.iter_mut().enumerate() {
                r.search_time_s = if k == 0 { 9000.0 } else { 600.0 };
            }
            jobs.insert(
                id,
                JobResult {
                    fingerprint: 1,
                    sweep: "unit".into(),
                    job: id,
                    cell: id,
                    policy: "greedy".into(),
                    axes: vec![("agents".into(), agents.into())],
                    summary: summarize(&runs),
                    runs,
                    baselines: None,
                    jobs_in_sweep: Some(2),
                    settings: Some(cfg.to_raw()),
                    first_run: None,
                    runs_in_job: None,
                },
            );
        }
        let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
        let opts = PlotOptions {
            formats: vec![Format::Svg],
            ..PlotOptions::default()
        };
        write_figures(dir.path(), &jobs, &[], &opts).unwrap_or_else(|e| panic!("{e}"));
        let read = |name: &str| {
            std::fs::read_to_string(dir.path().join("figures").join(name))
                .unwrap_or_else(|e| panic!("{e}"))
        };
        assert!(read("boxplots.svg").contains("search time (h)"));
        assert!(read("mean.svg").contains("mean search time (min), 95% CI"));
    }
}
