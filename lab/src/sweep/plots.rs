//! The figures of a sweep's output folder, drawn from its job files.

use std::collections::BTreeMap;
use std::path::Path;

use super::store::JobResult;
use crate::figures::{
    COLOURS, FigureError, Line, Panel, boxplots, mean_lines, mean_with_ci, svg_to_png,
};

/// The number an axis value stands for on a plot: the value itself, or `A B` for a grid `AxB`.
fn numeric(value: &str) -> Option<f64> {
    if let Ok(x) = value.parse::<f64>() {
        return Some(x);
    }
    let (a, b) = value.split_once(['x', 'X'])?;
    Some(a.trim().parse::<f64>().ok()? * b.trim().parse::<f64>().ok()?)
}

/// Writes `figures/boxplots.svg` and, for a sweep whose last axis is numeric (of one axis, or of
/// two with lines per value of the first), `figures/mean.svg` (with the `references` lines added)
/// and `figures/errors.svg`, plus `figures/duplicate_looks.svg` and `figures/belief_gap.svg` when
/// the UAVs sent messages, each also as PNG (the lines only while each gets its own colour).
/// Returns the files written.
pub fn write_figures(
    out: &Path,
    jobs: &BTreeMap<usize, JobResult>,
    references: &[Line],
) -> Result<Vec<String>, FigureError> {
    let title = jobs
        .values()
        .next()
        .map(|j| j.sweep.clone())
        .unwrap_or_default();
    let title = title.as_str();
    let dir = out.join("figures");
    std::fs::create_dir_all(&dir).map_err(|e| FigureError {
        path: dir.display().to_string(),
        message: e.to_string(),
    })?;
    let mut written = Vec::new();
    // Cells in job order; within a cell, policies in job order.
    let mut cells: BTreeMap<usize, Vec<&JobResult>> = BTreeMap::new();
    for j in jobs.values() {
        cells.entry(j.cell).or_default().push(j);
    }
    let hours = |j: &JobResult| {
        j.runs
            .iter()
            .map(|r| r.search_time_s / 3600.0)
            .collect::<Vec<f64>>()
    };
    let panels: Vec<Panel> = cells
        .values()
        .map(|js| Panel {
            title: js[0]
                .axes
                .iter()
                .map(|(k, v)| format!("{k} = {v}"))
                .collect::<Vec<_>>()
                .join(", "),
            boxes: js.iter().map(|j| (j.policy.clone(), hours(j))).collect(),
        })
        .collect();
    let axes = jobs
        .values()
        .next()
        .map(|j| j.axes.clone())
        .unwrap_or_default();
    // Two axes: one row per value of the first, one column per value of the second (Fig 4-5).
    let columns = if axes.len() == 2 {
        let mut seen: Vec<&str> = jobs.values().map(|j| j.axes[1].1.as_str()).collect();
        seen.sort_unstable();
        seen.dedup();
        seen.len()
    } else {
        panels.len().min(4)
    };
    let path = dir.join("boxplots.svg");
    boxplots(&path, title, &panels, columns)?;
    written.push(path.display().to_string());

    // Lines against the last axis when it is numeric: one per policy (one axis), or one per
    // policy and value of the first axis (two axes), as long as each line gets its own colour.
    let x_axis = axes.len().checked_sub(1).filter(|&i| i <= 1);
    let line_of = |j: &JobResult| -> Option<(String, f64)> {
        let i = x_axis?;
        let x = numeric(&j.axes[i].1)?;
        let label = if i == 0 {
            j.policy.clone()
        } else {
            format!("{}, {} = {}", j.policy, j.axes[0].0, j.axes[0].1)
        };
        Some((label, x))
    };
    let all_numeric = jobs.values().all(|j| line_of(j).is_some());
    let mut labels: Vec<String> = jobs
        .values()
        .filter_map(|j| line_of(j).map(|l| l.0))
        .collect();
    labels.sort_unstable();
    labels.dedup();
    if all_numeric && x_axis.is_some() && labels.len() <= COLOURS {
        let key = &axes[axes.len() - 1].0;
        let x_desc = if key == "grid" {
            "cells A B".to_string()
        } else {
            key.clone()
        };
        let lines_of = |value: &dyn Fn(&JobResult) -> (f64, f64, f64)| {
            let mut lines: Vec<Line> = Vec::new();
            for j in jobs.values() {
                let Some((label, x)) = line_of(j) else {
                    continue;
                };
                let (m, lo, hi) = value(j);
                match lines.iter_mut().find(|l| l.label == label) {
                    Some(l) => l.points.push((x, m, lo, hi)),
                    None => lines.push(Line {
                        label,
                        points: vec![(x, m, lo, hi)],
                    }),
                }
            }
            for l in &mut lines {
                l.points.sort_by(|a, b| a.0.total_cmp(&b.0));
            }
            lines
        };
        let mut lines = lines_of(&|j| mean_with_ci(&hours(j)));
        lines.extend(references.iter().cloned());
        let mut figures = vec![("mean.svg", "mean search time (h), 95% CI", lines)];
        // False confirmations per run (the thesis's error ratio), per policy.
        let errors = lines_of(&|j| {
            let r = j.summary.error_ratio;
            (r, r, r)
        });
        figures.push((
            "errors.svg",
            "false confirmations per run (error ratio)",
            errors,
        ));
        // With messages between UAVs: what cooperation did.
        if jobs
            .values()
            .any(|j| j.runs.iter().any(|r| r.messages.sent > 0))
        {
            let per_run = |f: fn(&arson_orchestrator::scoring::RunRecord) -> f64| {
                move |j: &JobResult| mean_with_ci(&j.runs.iter().map(f).collect::<Vec<f64>>())
            };
            figures.push((
                "duplicate_looks.svg",
                "duplicate looks per run, 95% CI",
                lines_of(&per_run(|r| r.duplicate_looks as f64)),
            ));
            figures.push((
                "belief_gap.svg",
                "largest log-odds gap between UAVs at the end (nats), 95% CI",
                lines_of(&per_run(|r| r.belief_spread.max_log_odds_gap)),
            ));
        }
        for (name, y_desc, lines) in figures {
            let path = dir.join(name);
            mean_lines(&path, title, &x_desc, y_desc, &lines)?;
            written.push(path.display().to_string());
        }
    }
    for svg in written.clone() {
        let svg = Path::new(&svg).to_path_buf();
        let png = svg.with_extension("png");
        svg_to_png(&svg, &png)?;
        written.push(png.display().to_string());
    }
    Ok(written)
}
