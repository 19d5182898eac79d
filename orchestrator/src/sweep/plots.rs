//! The figures of a sweep's output folder, drawn from its job files.

use std::collections::BTreeMap;
use std::path::Path;

use super::store::JobResult;
use crate::figures::{FigureError, Line, Panel, boxplots, mean_lines, mean_with_ci, svg_to_png};

/// The number an axis value stands for on a plot: the value itself, or `A B` for a grid `AxB`.
fn numeric(value: &str) -> Option<f64> {
    if let Ok(x) = value.parse::<f64>() {
        return Some(x);
    }
    let (a, b) = value.split_once(['x', 'X'])?;
    Some(a.trim().parse::<f64>().ok()? * b.trim().parse::<f64>().ok()?)
}

/// Writes `figures/boxplots.svg` and, for a sweep over one numeric axis, `figures/mean.svg` (with
/// the `references` lines added) and `figures/errors.svg`, each also as PNG. Returns the files
/// written.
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

    if axes.len() == 1 && jobs.values().all(|j| numeric(&j.axes[0].1).is_some()) {
        let mut lines: Vec<Line> = Vec::new();
        for j in jobs.values() {
            let x = numeric(&j.axes[0].1).unwrap_or(0.0);
            let (m, lo, hi) = mean_with_ci(&hours(j));
            match lines.iter_mut().find(|l| l.label == j.policy) {
                Some(l) => l.points.push((x, m, lo, hi)),
                None => lines.push(Line {
                    label: j.policy.clone(),
                    points: vec![(x, m, lo, hi)],
                }),
            }
        }
        for l in &mut lines {
            l.points.sort_by(|a, b| a.0.total_cmp(&b.0));
        }
        let key = &axes[0].0;
        let x_desc = if key == "grid" {
            "cells A B".to_string()
        } else {
            key.clone()
        };
        lines.extend(references.iter().cloned());
        let path = dir.join("mean.svg");
        mean_lines(
            &path,
            title,
            &x_desc,
            "mean search time (h), 95% CI",
            &lines,
        )?;
        written.push(path.display().to_string());

        // False confirmations per run (the thesis's error ratio), per policy.
        let mut errors: Vec<Line> = Vec::new();
        for j in jobs.values() {
            let x = numeric(&j.axes[0].1).unwrap_or(0.0);
            let r = j.summary.error_ratio;
            match errors.iter_mut().find(|l| l.label == j.policy) {
                Some(l) => l.points.push((x, r, r, r)),
                None => errors.push(Line {
                    label: j.policy.clone(),
                    points: vec![(x, r, r, r)],
                }),
            }
        }
        for l in &mut errors {
            l.points.sort_by(|a, b| a.0.total_cmp(&b.0));
        }
        let path = dir.join("errors.svg");
        mean_lines(
            &path,
            title,
            &x_desc,
            "false confirmations per run (error ratio)",
            &errors,
        )?;
        written.push(path.display().to_string());
    }
    for svg in written.clone() {
        let svg = Path::new(&svg).to_path_buf();
        let png = svg.with_extension("png");
        svg_to_png(&svg, &png)?;
        written.push(png.display().to_string());
    }
    Ok(written)
}
