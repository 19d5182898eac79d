//! `arson plot` with the real binary: a sweep's figures redrawn from its folder (another x axis,
//! facet, unit, scale, formats including PDF) without running anything, figures that cannot be
//! drawn said and never skipped in silence, bad input refused with exit code 2.

use std::path::Path;

use arson_tests::ipc::arson_output;

/// The texts of an SVG figure (titles, labels, ticks), trimmed.
fn texts(svg: &str) -> Vec<String> {
    svg.split("</text>")
        .filter_map(|part| part.rsplit_once('>').map(|(_, t)| t.trim().to_string()))
        .filter(|t| !t.is_empty())
        .collect()
}

fn has(svg: &str, text: &str) -> bool {
    texts(svg).iter().any(|t| t == text)
}

fn path(p: &Path) -> &str {
    p.to_str().unwrap_or_default()
}

/// A sweep of 4 policies x 3 x 2 cells (12 lines if drawn in one panel) and one over the prior
/// (three decades), in `dir`.
fn sweeps(dir: &Path) -> (std::path::PathBuf, std::path::PathBuf) {
    let two = dir.join("two.toml");
    std::fs::write(
        &two,
        "runs = 6\nseed = 5\npolicies = [\"psychic\", \"random\", \"coverage\", \"greedy\"]\n\
         [base]\ngrid = \"5x5\"\n[axes]\nptp = [0.9, 0.6, 0.5]\npfp = [0.0, 0.1]\n",
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let prior = dir.join("prior.toml");
    std::fs::write(
        &prior,
        "runs = 6\nseed = 5\npolicies = [\"greedy\"]\n[base]\ngrid = \"5x5\"\n\
         [axes]\nprior = [0.001, 0.01, 0.1, 0.5]\n",
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let mut outs = Vec::new();
    for file in [&two, &prior] {
        let out = file.with_extension("");
        let o = arson_output(&["sweep", path(file), "--out", path(&out), "--quiet"]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        outs.push(out);
    }
    (outs[0].clone(), outs[1].clone())
}

#[test]
fn plot_redraws_a_sweep_with_other_choices_and_every_format() {
    let tmp = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let (two, prior) = sweeps(tmp.path());
    let runs_before = std::fs::read(two.join("runs.csv")).unwrap_or_else(|e| panic!("{e}"));
    // The sweep's own mean figure: 12 lines faceted into a panel per P_TP, never skipped.
    let mean = std::fs::read_to_string(two.join("figures/mean.svg"))
        .unwrap_or_else(|e| panic!("mean.svg of a 16-line sweep: {e}"));
    assert!(
        has(&mean, "P_TP = 0.9") && has(&mean, "P_TP = 0.5"),
        "{:?}",
        texts(&mean)
    );

    let redrawn = tmp.path().join("redrawn");
    let out = arson_output(&[
        "plot",
        path(&two),
        "--x",
        "ptp",
        "--facet",
        "policy",
        "--unit",
        "s",
        "--title",
        "Sensor quality",
        "--format",
        "svg,pdf",
        "--format",
        "png",
        "--out",
        path(&redrawn),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for stem in ["boxplots", "mean", "errors"] {
        for ext in ["svg", "pdf", "png"] {
            let f = redrawn.join(format!("figures/{stem}.{ext}"));
            let bytes = std::fs::read(&f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
            let magic: &[u8] = match ext {
                "pdf" => b"%PDF-",
                "png" => b"\x89PNG",
                _ => b"<svg",
            };
            assert!(bytes.starts_with(magic), "{} is not {ext}", f.display());
        }
    }
    let mean =
        std::fs::read_to_string(redrawn.join("figures/mean.svg")).unwrap_or_else(|e| panic!("{e}"));
    assert!(has(&mean, "Sensor quality"), "{:?}", texts(&mean));
    assert!(has(&mean, "mean search time (s), 95% CI"));
    // Regression (issue 35, item 7): `--title ""` left an empty band above every figure.
    // Without the band the panels start higher: so does the mean figure's y description.
    let mean_with_title = |title: &str| {
        let dir = tmp
            .path()
            .join(if title.is_empty() { "bare" } else { "titled" });
        let out = arson_output(&[
            "plot",
            path(&two),
            "--title",
            title,
            "--unit",
            "s",
            "--format",
            "svg",
            "--out",
            path(&dir),
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        std::fs::read_to_string(dir.join("figures/mean.svg")).unwrap_or_else(|e| panic!("{e}"))
    };
    let y_desc = |svg: &str| arson_tests::svg_text_y(svg, "mean search time (s), 95% CI");
    assert!(
        y_desc(&mean_with_title("")) < y_desc(&mean_with_title("T")),
        "an empty title kept its band"
    );
    assert!(
        has(&mean, "greedy") && has(&mean, "P_FP = 0.1"),
        "facets by policy, lines by P_FP: {:?}",
        texts(&mean)
    );
    // Nothing ran: the tables are untouched.
    let runs_after = std::fs::read(two.join("runs.csv")).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(runs_before, runs_after);

    // PDF only: no SVG left behind.
    let pdf_only = tmp.path().join("pdf-only");
    let out = arson_output(&[
        "plot",
        path(&prior),
        "--format",
        "pdf",
        "--out",
        path(&pdf_only),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(pdf_only.join("figures/mean.pdf").exists());
    assert!(!pdf_only.join("figures/mean.svg").exists());

    // The prior spans three decades: a log x axis by itself, with decade ticks; --linear-x
    // gives a linear one.
    let svg = |dir: &Path| {
        std::fs::read_to_string(dir.join("figures/mean.svg")).unwrap_or_else(|e| panic!("{e}"))
    };
    let log = svg(&prior);
    assert!(
        has(&log, "0.001") && has(&log, "0.01") && has(&log, "0.1"),
        "{:?}",
        texts(&log)
    );
    let linear = tmp.path().join("linear");
    let out = arson_output(&["plot", path(&prior), "--linear-x", "--out", path(&linear)]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let linear = svg(&linear);
    assert!(
        has(&linear, "0.2") && has(&linear, "0.3") && !has(&linear, "0.001"),
        "a linear axis ticks 0.1 apart: {:?}",
        texts(&linear)
    );
    assert!(
        !has(&log, "0.3"),
        "a log axis has no 0.3 tick: {:?}",
        texts(&log)
    );
}

#[test]
fn plot_says_what_it_cannot_draw_and_refuses_bad_input() {
    let tmp = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let (two, _) = sweeps(tmp.path());
    let d = path(&two);
    let empty = tmp.path().join("empty");
    std::fs::create_dir_all(&empty).unwrap_or_else(|e| panic!("{e}"));
    let elsewhere = tmp.path().join("elsewhere");
    let o = path(&elsewhere);
    for (args, says) in [
        (
            vec!["plot", d, "--x", "nope", "--out", o],
            "the sweep has no axis nope (it has ptp, pfp)",
        ),
        (
            vec!["plot", d, "--facet", "pfp", "--out", o],
            "--facet pfp: that is the x axis",
        ),
        (
            vec!["plot", d, "--unit", "days", "--out", o],
            "\"days\" is not a unit: s, min or h",
        ),
        (
            vec!["plot", d, "--format", "jpg", "--out", o],
            "\"jpg\" is not a format: svg, png or pdf",
        ),
        (
            vec!["plot", d, "--y", "speed", "--out", o],
            "is not a metric: search-time, errors",
        ),
        (
            vec!["plot", d, "--size", "100x80", "--out", o],
            "\"100x80\" is not a size: WxH in pixels, each from 200 to 8000",
        ),
        (
            vec!["plot", d, "--font-size", "60", "--out", o],
            "\"60\" is not a font size: whole pixels from 6 to 48",
        ),
        (
            vec!["plot", d, "--legend", "left", "--out", o],
            "\"left\" is not a place: below, right or none",
        ),
        (vec!["plot", path(&empty)], "holds no job files"),
        (
            vec!["plot", path(&tmp.path().join("none"))],
            "is not a folder",
        ),
        // Asked for and impossible: said, and refused.
        (
            vec!["plot", d, "--facet", "none", "--out", o],
            "mean: not drawn, 12 lines in one panel and 10 colours to tell them apart",
        ),
        (
            vec!["plot", d, "--y", "belief-gap", "--out", o],
            "belief_gap: not drawn, the UAVs sent no messages",
        ),
    ] {
        let out = arson_output(&args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(says), "{args:?}: {stderr}");
    }
}

/// The column `name` of a CSV table, row by row.
fn column(table: &str, name: &str) -> Vec<String> {
    let mut lines = table.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let Some(i) = header.iter().position(|h| *h == name) else {
        panic!("no column {name} in {header:?}");
    };
    lines
        .map(|l| l.split(',').nth(i).unwrap_or_default().to_string())
        .collect()
}

fn number(text: &str) -> f64 {
    text.parse()
        .unwrap_or_else(|e| panic!("{text:?} is not a number: {e}"))
}

#[test]
fn m_figures_draw_each_cells_psychic_time_and_lower_bound_and_kept_references() {
    let tmp = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let file = tmp.path().join("m.toml");
    let sweep = "runs = 8\nseed = 3\npolicies = [\"greedy\", \"greedy-fee\"]\n\
                 [base]\ngrid = \"6x6\"\n[axes]\nagents = [1, 2, 3]\n";
    std::fs::write(&file, sweep).unwrap_or_else(|e| panic!("{e}"));
    let reference = tmp.path().join("thesis.csv");
    std::fs::write(
        &reference,
        "agents,mean_search_time_s\n1,900\n2,500\n3,400\n",
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let out = tmp.path().join("m");
    let spec = format!("printed line={}", path(&reference));
    let o = arson_output(&[
        "sweep",
        path(&file),
        "--out",
        path(&out),
        "--quiet",
        "--reference",
        &spec,
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    // baselines.csv: a row per cell; psychic is exactly `arson run --policy psychic` on the
    // same seeds and below greedy's mean; the bound is exactly `arson bound` of the cell.
    let baselines =
        std::fs::read_to_string(out.join("baselines.csv")).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(column(&baselines, "cell"), ["0", "1", "2"]);
    assert_eq!(column(&baselines, "agents"), ["1", "2", "3"]);
    let summary =
        std::fs::read_to_string(out.join("summary.csv")).unwrap_or_else(|e| panic!("{e}"));
    let means = column(&summary, "mean_search_time_s");
    for (cell, agents) in ["1", "2", "3"].iter().enumerate() {
        let run = arson_output(&[
            "run",
            "--policy",
            "psychic",
            "--agents",
            agents,
            "--grid",
            "6x6",
            "--runs",
            "8",
            "--seed",
            "3",
            "--transport",
            "inproc",
            "--json",
        ]);
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        let v: serde_json::Value =
            serde_json::from_slice(&run.stdout).unwrap_or_else(|e| panic!("{e}"));
        let psychic = v["summary"]["mean_search_time_s"]
            .as_f64()
            .unwrap_or(f64::NAN);
        assert_eq!(
            number(&column(&baselines, "psychic_mean_search_time_s")[cell]),
            psychic
        );
        let greedy = number(&means[2 * cell]);
        assert!(
            psychic < greedy,
            "cell {cell}: psychic {psychic}, greedy {greedy}"
        );
        let bound = arson_output(&[
            "bound", "--agents", agents, "--grid", "6x6", "--runs", "8", "--seed", "3", "--json",
        ]);
        assert!(
            bound.status.success(),
            "{}",
            String::from_utf8_lossy(&bound.stderr)
        );
        let v: serde_json::Value =
            serde_json::from_slice(&bound.stdout).unwrap_or_else(|e| panic!("{e}"));
        let bound = v["bound_s"].as_f64().unwrap_or(f64::NAN);
        assert_eq!(number(&column(&baselines, "bound_s")[cell]), bound);
        assert!(bound > 0.0, "cell {cell}: bound {bound}");
    }

    // The M figure draws both, dashed, in its legend; and the reference the sweep was given.
    let mean =
        std::fs::read_to_string(out.join("figures/mean.svg")).unwrap_or_else(|e| panic!("{e}"));
    for label in [
        "psychic (told the fires)",
        "lower bound (any policy on the evidence)",
        "printed line",
    ] {
        assert!(has(&mean, label), "{label}: {:?}", texts(&mean));
    }
    assert!(out.join("references.csv").exists());

    // `arson plot` redraws the kept reference without being told; --baselines never drops the
    // baselines; --log-y puts the boxplots on a log axis (no 0 tick).
    let redrawn = tmp.path().join("redrawn");
    let o = arson_output(&[
        "plot",
        path(&out),
        "--baselines",
        "never",
        "--log-y",
        "--out",
        path(&redrawn),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mean =
        std::fs::read_to_string(redrawn.join("figures/mean.svg")).unwrap_or_else(|e| panic!("{e}"));
    assert!(has(&mean, "printed line"), "{:?}", texts(&mean));
    assert!(
        !has(&mean, "psychic (told the fires)"),
        "{:?}",
        texts(&mean)
    );
    let boxes = |dir: &Path| {
        std::fs::read_to_string(dir.join("figures/boxplots.svg")).unwrap_or_else(|e| panic!("{e}"))
    };
    assert!(has(&boxes(&out), "0"), "linear: {:?}", texts(&boxes(&out)));
    assert!(
        !has(&boxes(&redrawn), "0"),
        "log: {:?}",
        texts(&boxes(&redrawn))
    );
    let o = arson_output(&["plot", path(&out), "--baselines", "sometimes"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("auto (against M only), always or never"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );

    // `baselines = false`: none computed, and the M figure says so instead of staying silent.
    let off = tmp.path().join("off.toml");
    std::fs::write(&off, format!("baselines = false\n{sweep}")).unwrap_or_else(|e| panic!("{e}"));
    let off_out = tmp.path().join("off");
    let o = arson_output(&["sweep", path(&off), "--out", path(&off_out), "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!off_out.join("baselines.csv").exists());
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains("mean: no baselines in the job files"),
        "{stderr}"
    );
}

/// Issue 35 item 7: a figure for a paper is sized, lettered and its legend placed as asked
/// (`--size`, `--font-size`, `--legend`), PNG and PDF from the same drawing.
#[test]
fn plot_sets_the_size_text_and_legend_asked_for() {
    let tmp = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let (two, _) = sweeps(tmp.path());
    let out = tmp.path().join("paper");
    let args = [
        "plot",
        path(&two),
        "--y",
        "search-time",
        "--size",
        "900x600",
        "--font-size",
        "18",
        "--legend",
        "right",
        "--format",
        "svg,pdf",
        "--out",
        path(&out),
    ];
    let o = arson_output(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let svg =
        std::fs::read_to_string(out.join("figures/mean.svg")).unwrap_or_else(|e| panic!("{e}"));
    assert!(
        svg.starts_with("<svg width=\"900\" height=\"600\""),
        "{}",
        &svg[..80.min(svg.len())]
    );
    // Every text scaled from the base size: 18 against the default's 13.
    let plain = tmp.path().join("plain");
    let o = arson_output(&[
        "plot",
        path(&two),
        "--y",
        "search-time",
        "--out",
        path(&plain),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let default =
        std::fs::read_to_string(plain.join("figures/mean.svg")).unwrap_or_else(|e| panic!("{e}"));
    let sizes = |svg: &str| -> Vec<f64> {
        let mut v: Vec<f64> = svg
            .split("font-size=\"")
            .skip(1)
            .filter_map(|rest| rest.split('"').next()?.parse().ok())
            .collect();
        v.sort_by(f64::total_cmp);
        v.dedup();
        v
    };
    let (big, small) = (sizes(&svg), sizes(&default));
    assert!(
        !small.is_empty() && big.len() == small.len(),
        "{big:?} {small:?}"
    );
    for (b, s) in big.iter().zip(&small) {
        assert!(
            (b / s - 18.0 / 13.0).abs() < 0.08,
            "{big:?} against {small:?}"
        );
    }
    assert!(out.join("figures/mean.pdf").is_file());
    let boxes =
        std::fs::read_to_string(out.join("figures/boxplots.svg")).unwrap_or_else(|e| panic!("{e}"));
    assert!(boxes.starts_with("<svg width=\"900\" height=\"600\""));
}
