//! `arson replay` with the real binary, and its page in a real browser (headless Chromium): the
//! page draws, shows another picture at another time, logs no error; bad input is refused with
//! exit code 2.

use std::path::Path;

use arson_tests::browser;
use arson_tests::ipc::arson_output;

/// A traced run of 3 UAVs with a lossy, slow channel, a loss and a restart: every kind of event
/// the page draws.
fn traced_run(dir: &Path) -> std::path::PathBuf {
    let trace = dir.join("trace.jsonl");
    let t = trace.to_str().unwrap_or_default();
    let out = arson_output(&[
        "run",
        "--agents",
        "3",
        "--grid",
        "12x12",
        "--runs",
        "2",
        "--seed",
        "8",
        "--drop",
        "0.3",
        "--latency-s",
        "20",
        "--kill",
        "1@60s",
        "--restart-after",
        "45s",
        "--trace",
        t,
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    trace
}

/// The RGB pixels of a PNG file.
fn pixels(path: &Path) -> (u32, u32, Vec<[u8; 3]>) {
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut reader = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader
        .next_frame(&mut buf)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let step = info.color_type.samples();
    assert!(step >= 3, "{}: not a colour image", path.display());
    let px = buf[..info.buffer_size()]
        .chunks(step)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    (info.width, info.height, px)
}

#[test]
fn the_replay_page_plays_the_run_in_a_real_browser() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let trace = traced_run(dir.path());
    let events = arson_tests::trace::events(&trace);
    let of_run_1 = |kind: &str| {
        events
            .iter()
            .filter(|e| e["run"] == 1 && e["type"] == kind)
            .count()
    };
    // The run holds what the page is to show.
    assert!(of_run_1("message") > 0 && of_run_1("lost") > 0 && of_run_1("restarted") > 0);
    let dropped = events
        .iter()
        .filter(|e| e["run"] == 1 && e["type"] == "message")
        .any(|e| e["dropped"].as_array().is_some_and(|d| !d.is_empty()));
    assert!(dropped, "the channel dropped nothing in run 1");

    let page = dir.path().join("run.html");
    let out = arson_output(&[
        "replay",
        trace.to_str().unwrap_or_default(),
        "--run",
        "1",
        "--out",
        page.to_str().unwrap_or_default(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let html = std::fs::read_to_string(&page).unwrap_or_else(|e| panic!("{e}"));
    for outside in ["src=", "href=", "url(", "http://", "https://"] {
        assert!(
            !html.contains(outside),
            "the page reaches outside: {outside}"
        );
    }

    // Two moments of the run, the second in UAV 2's own view.
    let url = format!("file://{}", page.display());
    let mut shots = Vec::new();
    for (k, fragment) in ["#t=0.15", "#t=0.85&view=uav2&msgs=all"].iter().enumerate() {
        let png = dir.path().join(format!("shot-{k}.png"));
        let profile = dir.path().join(format!("profile-{k}"));
        let out = browser::screenshot(&profile, &format!("{url}{fragment}"), &png, 1200, 900);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "chromium {fragment}: {stderr}");
        let logged = browser::console_messages(&stderr);
        assert_eq!(logged.len(), 1, "{fragment}: the page logged {logged:?}");
        assert!(
            logged[0].starts_with("arson-replay: ready in "),
            "{fragment}: the page logged {logged:?}"
        );
        shots.push(pixels(&png));
    }
    for (k, (w, h, px)) in shots.iter().enumerate() {
        assert_eq!((*w, *h), (1200, 900), "screenshot {k}");
        let mut colours: Vec<[u8; 3]> = px.clone();
        colours.sort_unstable();
        colours.dedup();
        let light = px.iter().filter(|p| p.iter().all(|&c| c > 235)).count();
        assert!(
            colours.len() > 50,
            "screenshot {k} is blank: {} colours",
            colours.len()
        );
        assert!(
            light < px.len() * 98 / 100,
            "screenshot {k} is nearly blank: {light} of {} pixels light",
            px.len()
        );
    }
    let differ = shots[0]
        .2
        .iter()
        .zip(&shots[1].2)
        .filter(|(a, b)| a != b)
        .count();
    assert!(
        differ > shots[0].2.len() / 100,
        "the two moments look the same: {differ} pixels differ"
    );

    // The document after the script: drawn, no error shown.
    let out = browser::dom(&dir.path().join("profile-dom"), &url);
    let dom = String::from_utf8_lossy(&out.stdout);
    assert!(
        dom.contains("data-ready=\"1\""),
        "the page never got ready: {dom}"
    );
    assert!(!dom.contains("data-error"), "the page failed: {dom}");

    // Keep the screenshots of a run when asked (docs/figures holds the chapter 4 demo run's).
    if let Some(keep) = std::env::var_os("ARSON_KEEP_SCREENSHOTS") {
        for k in 0..2 {
            let from = dir.path().join(format!("shot-{k}.png"));
            let to = Path::new(&keep).join(format!("replay-{k}.png"));
            std::fs::copy(&from, &to).unwrap_or_else(|e| panic!("{}: {e}", to.display()));
        }
    }
}

#[test]
fn bad_replay_input_is_refused_with_what_is_wrong() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let trace = traced_run(dir.path());
    let t = trace.to_str().unwrap_or_default();
    let html = dir.path().join("r.html");
    let h = html.to_str().unwrap_or_default();
    let missing = dir.path().join("none.jsonl");
    let bad = dir.path().join("bad.jsonl");
    let text = std::fs::read_to_string(&trace).unwrap_or_else(|e| panic!("{e}"));
    // The first decision's line (after the build and start lines) is the one spoilt.
    let first_decision = text
        .lines()
        .position(|l| l.contains("\"type\":\"decision\""))
        .unwrap_or_else(|| panic!("the trace has a decision"));
    assert_eq!(first_decision, 2, "build, start, then the first decision");
    let bad_line = format!("line {}: not a trace event", first_decision + 1);
    std::fs::write(
        &bad,
        text.replacen("\"type\":\"decision\"", "\"type\":\"decide\"", 1),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let nowhere = dir.path().join("no-such-folder").join("r.html");
    for (args, says) in [
        (
            vec!["replay", t, "--out", "r.svg"],
            "the replay page is HTML; give a file name ending in .html",
        ),
        (
            vec!["replay", t, "--out", nowhere.to_str().unwrap_or_default()],
            "no folder",
        ),
        (
            vec!["replay", missing.to_str().unwrap_or_default(), "--out", h],
            "cannot read trace",
        ),
        (
            vec!["replay", t, "--out", h, "--run", "5"],
            "holds no run 5 (it holds runs 0 to 1)",
        ),
        (
            vec!["replay", bad.to_str().unwrap_or_default(), "--out", h],
            bad_line.as_str(),
        ),
    ] {
        let out = arson_output(&args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(says), "{args:?}: {stderr}");
        assert!(!html.exists(), "{args:?} wrote a page");
    }
    // A trace cut in the middle of a line (an interrupted run) still plays, with a warning.
    let cut = dir.path().join("cut.jsonl");
    let end = text.rfind("{\"type\":\"end\"").unwrap_or(text.len());
    std::fs::write(&cut, &text[..end + 10]).unwrap_or_else(|e| panic!("{e}"));
    let out = arson_output(&[
        "replay",
        cut.to_str().unwrap_or_default(),
        "--run",
        "1",
        "--out",
        h,
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("stops before run 1 ends (its last line is cut)"),
        "{stderr}"
    );
    assert!(html.exists());
}

/// With a prior map the page starts each cell at its own prior: at the start of the run the lake
/// (prior 0) is drawn in the scale's darkest blue, which a run without a map does not show.
#[test]
fn the_replay_page_draws_a_prior_map_in_a_real_browser() {
    use arson_tests::maps::{Dry, lake_values, write_map};
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let map = write_map(
        dir.path(),
        "map.csv",
        12,
        12,
        &lake_values(12, 12, Dry::East),
    );
    let darkest = |with_map: bool| {
        let tag = if with_map { "map" } else { "flat" };
        let trace = dir.path().join(format!("{tag}.jsonl"));
        let page = dir.path().join(format!("{tag}.html"));
        let mut args = vec![
            "run",
            "--grid",
            "12x12",
            "--runs",
            "1",
            "--transport",
            "inproc",
        ];
        args.extend(["--trace", trace.to_str().unwrap_or_default()]);
        if with_map {
            args.extend(["--prior-map", map.to_str().unwrap_or_default()]);
        }
        let out = arson_output(&args);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let (t, p) = (
            trace.to_str().unwrap_or_default(),
            page.to_str().unwrap_or_default(),
        );
        let out = arson_output(&["replay", t, "--run", "0", "--out", p]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let png = dir.path().join(format!("{tag}.png"));
        let url = format!("file://{}#t=0", page.display());
        let out = browser::screenshot(&dir.path().join(tag), &url, &png, 1200, 900);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "chromium: {stderr}");
        let logged = browser::console_messages(&stderr);
        assert!(
            logged.len() == 1 && logged[0].starts_with("arson-replay: ready in "),
            "{tag}: the page logged {logged:?}"
        );
        let (_, _, px) = pixels(&png);
        px.iter().filter(|&&c| c == [8, 48, 107]).count()
    };
    let (with_map, without) = (darkest(true), darkest(false));
    assert!(
        with_map > 2000 && without * 10 < with_map,
        "darkest blue pixels: {with_map} with the map, {without} without"
    );
}

/// Issue 32: a title (or a trace's file name, the default title) holding "<!--" and "<script"
/// blanked the page: inside the script element that holds the run, that text makes the HTML
/// parser skip the element's end, and the page's own script with it (nothing drawn, no error).
/// Every hostile string below, as a title and as a file name, gives a page that draws, and
/// shows the string as written.
#[test]
fn hostile_titles_and_file_names_never_blank_the_replay_page() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let trace = traced_run(dir.path());
    let hostile = [
        "<!--<script>",
        "<!-- <script> </script> -->",
        "</script><script>document.body.textContent='owned'</script>",
        "--><!--",
        "<SCRIPT>",
        "]]></title><h1>x</h1>",
        "a & b \u{2028} \" ' `${x}`",
    ];
    for (k, text) in hostile.iter().enumerate() {
        // As the title; and as the file name of the trace (no '/' in a name), its default title.
        let named = dir.path().join(format!("{}.jsonl", text.replace('/', "|")));
        std::fs::copy(&trace, &named).unwrap_or_else(|e| panic!("{}: {e}", named.display()));
        for (how, from, title) in [("title", &trace, Some(*text)), ("file name", &named, None)] {
            let page = dir.path().join(format!("hostile-{k}-{}.html", how.len()));
            let mut args = vec![
                "replay",
                from.to_str().unwrap_or_default(),
                "--run",
                "1",
                "--out",
                page.to_str().unwrap_or_default(),
            ];
            // `--title=TEXT`: a title may begin with "--".
            let title_arg = title.map(|t| format!("--title={t}"));
            if let Some(t) = &title_arg {
                args.push(t);
            }
            let out = arson_output(&args);
            assert!(
                out.status.success(),
                "{how} {text:?}: {}",
                String::from_utf8_lossy(&out.stderr)
            );
            let url = format!("file://{}", page.display());
            let profile = dir
                .path()
                .join(format!("profile-hostile-{k}-{}", how.len()));
            let out = browser::dom(&profile, &url);
            let dom = String::from_utf8_lossy(&out.stdout);
            let logged = browser::console_messages(&String::from_utf8_lossy(&out.stderr));
            assert!(
                dom.contains("data-ready=\"1\"") && !dom.contains("data-error"),
                "{how} {text:?}: the page never got ready (logged {logged:?}): {dom}"
            );
            // Shown as written (the dump escapes a text node's &, < and >).
            let shown = text
                .replace('&', "&amp;")
                .replace('<', "&lt;")
                .replace('>', "&gt;");
            if title.is_some() {
                assert!(
                    dom.contains(&format!("<h1 id=\"title\">{shown}</h1>")),
                    "{how} {text:?}: the title is not shown as written: {dom}"
                );
            }
            assert!(
                logged.len() == 1 && logged[0].starts_with("arson-replay: ready in "),
                "{how} {text:?}: the page logged {logged:?}"
            );
        }
    }
}

/// Issue 32, found by fuzzing: a trace whose decision names a cell off its grid (`[0, 1]`, a
/// hand-edited or damaged trace) made `arson plot-run` panic (an index computed from the cell),
/// and a UAV the run does not have, or a grid larger than a page can show, went through to the
/// page. Each is refused (exit 2) naming the line and what is wrong, by `plot-run` and `replay`.
#[test]
fn a_trace_that_names_cells_or_uavs_its_run_does_not_have_is_refused() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let trace = traced_run(dir.path());
    let text = std::fs::read_to_string(&trace).unwrap_or_else(|e| panic!("{e}"));
    let first_decision = text
        .lines()
        .position(|l| l.contains("\"type\":\"decision\""))
        .unwrap_or_else(|| panic!("the trace has a decision"))
        + 1;
    let spoilt = |from: &str, to: &str, at_decision: bool| {
        let lines: Vec<String> = text
            .lines()
            .enumerate()
            .map(|(k, l)| {
                let hit = if at_decision {
                    k + 1 == first_decision
                } else {
                    k == 1
                };
                if hit {
                    l.replacen(from, to, 1)
                } else {
                    l.to_string()
                }
            })
            .collect();
        lines.join("\n") + "\n"
    };
    let cases = [
        (
            spoilt("\"cell\":{", "\"cell\":{\"a\":0,\"b\":1},\"was\":{", true),
            format!("line {first_decision}: cell [0, 1] outside the 12 x 12 grid"),
        ),
        (
            spoilt("\"uav\":", "\"uav\":7,\"was\":", true),
            format!("line {first_decision}: UAV 7 in a run of 3 UAVs"),
        ),
        (
            spoilt(
                "\"grid\":{\"a\":12,\"b\":12}",
                "\"grid\":{\"a\":65536,\"b\":65536}",
                false,
            ),
            "line 2: grid 65536 x 65536: allowed at least 1 x 1 and at most".to_string(),
        ),
    ];
    for (k, (bad, says)) in cases.iter().enumerate() {
        let path = dir.path().join(format!("spoilt-{k}.jsonl"));
        std::fs::write(&path, bad).unwrap_or_else(|e| panic!("{e}"));
        let p = path.to_str().unwrap_or_default();
        let svg = dir.path().join("r.svg");
        let html = dir.path().join("r.html");
        for args in [
            vec![
                "plot-run",
                p,
                "--run",
                "0",
                "--out",
                svg.to_str().unwrap_or_default(),
            ],
            vec![
                "replay",
                p,
                "--run",
                "0",
                "--out",
                html.to_str().unwrap_or_default(),
            ],
        ] {
            let out = arson_output(&args);
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
            assert!(stderr.contains(says.as_str()), "{args:?}: {stderr}");
        }
    }
}
