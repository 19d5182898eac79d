//! The replay page of a traced run: one self-contained HTML file (the script, the style and the
//! run's events inline; nothing fetched) with a time slider, play and pause, every UAV's path
//! growing with time, the belief at that moment (shared, or one UAV's), the fires, the
//! confirmations, the messages between UAVs and the lost and restarted UAVs.
//!
//! The page rebuilds each belief from the samples a UAV holds at the slider's time: its own, and,
//! for one UAV's view, the evidence the channel delivered to it by then (the shared view holds
//! every sample taken, what each UAV holds under the perfect channel). A UAV's position between
//! two decisions is drawn on the straight line between their cells.

use std::fmt::Write;

use serde::Serialize;

use super::TracedRun;
use arson_orchestrator::engine::MessageKind;

const TEMPLATE: &str = include_str!("page.html");
const STYLE: &str = include_str!("page.css");
const SCRIPT: &str = include_str!("page.js");

/// The run as the page's script reads it: columns of numbers, cells as 0-based linear indices
/// (`(a, b)` 1-based is `(b - 1) * A + (a - 1)`).
#[derive(Debug, Serialize)]
struct PageData<'a> {
    title: &'a str,
    run: u64,
    /// As text: a script's numbers hold 53 bits.
    seed: String,
    grid: [u32; 2],
    agents: u32,
    /// Each UAV's colour, `[r, g, b]`: those of `arson plot-run`'s picture of the run.
    uav_colours: Vec<[u8; 3]>,
    model: Model,
    fires: Vec<u32>,
    end: Option<End>,
    cut_line: bool,
    duration_s: f64,
    decisions: Decisions,
    messages: Messages,
    lost: Vec<(f64, u32)>,
    restarted: Vec<(f64, u32)>,
}

#[derive(Debug, Serialize)]
struct Model {
    p_tp: f64,
    p_fp: f64,
    prior: f64,
    p_sure: f64,
    /// Per cell, with a prior map (else every cell is at `prior`).
    priors: Option<Vec<f64>>,
}

#[derive(Debug, Serialize)]
struct End {
    found: bool,
    censored: bool,
    search_time_s: f64,
    errors: u32,
}

/// One column per field, one row per decision.
#[derive(Debug, Default, Serialize)]
struct Decisions {
    t_s: Vec<f64>,
    uav: Vec<u32>,
    cell: Vec<u32>,
    /// 1 positive, 0 negative, -1 none.
    sample: Vec<i8>,
    next: Vec<u32>,
    /// `(decision row, cell)` of every confirmation.
    confirmed: Vec<(usize, u32)>,
}

/// One column per field, one row per message.
#[derive(Debug, Default, Serialize)]
struct Messages {
    t_s: Vec<f64>,
    uav: Vec<u32>,
    /// 0 evidence, 1 plan.
    kind: Vec<u8>,
    /// The evidence's cell, -1 for a plan.
    cell: Vec<i64>,
    /// 1 positive, 0 negative, -1 for a plan.
    positive: Vec<i8>,
    /// When it left its sender, -1 if never.
    sent_s: Vec<f64>,
    to: Vec<Vec<u32>>,
    due_s: Vec<Vec<f64>>,
    dropped: Vec<Vec<u32>>,
}

/// The page of `run`, titled `title`.
pub fn replay_page(run: &TracedRun, title: &str) -> String {
    let a = run.grid[0];
    let index = |c: [u32; 2]| (c[1].saturating_sub(1)) * a + c[0].saturating_sub(1);
    let mut decisions = Decisions::default();
    for (row, d) in run.decisions.iter().enumerate() {
        decisions.t_s.push(d.t_s);
        decisions.uav.push(d.uav);
        decisions.cell.push(index(d.cell));
        decisions.sample.push(match d.sample {
            Some(true) => 1,
            Some(false) => 0,
            None => -1,
        });
        decisions.next.push(index(d.next));
        decisions
            .confirmed
            .extend(d.confirmed.iter().map(|&c| (row, index(c))));
    }
    let mut messages = Messages::default();
    for m in &run.messages {
        messages.t_s.push(m.t_s);
        messages.uav.push(m.uav);
        messages.kind.push(match m.kind {
            MessageKind::Evidence => 0,
            MessageKind::Plan => 1,
        });
        messages
            .cell
            .push(m.evidence.map_or(-1, |(c, _)| i64::from(index(c))));
        messages
            .positive
            .push(m.evidence.map_or(-1, |(_, p)| i8::from(p)));
        messages.sent_s.push(m.sent_s.unwrap_or(-1.0));
        messages.to.push(m.delivered.iter().map(|d| d.0).collect());
        // Empty when every delivery is due as it leaves (no latency): the script reads `sent_s`.
        let on_time = m.delivered.iter().all(|d| Some(d.1) == m.sent_s);
        messages.due_s.push(if on_time {
            Vec::new()
        } else {
            m.delivered.iter().map(|d| d.1).collect()
        });
        messages.dropped.push(m.dropped.clone());
    }
    let data = PageData {
        title,
        run: run.run,
        seed: run.seed.to_string(),
        grid: run.grid,
        agents: run.agents,
        uav_colours: (0..run.agents as usize)
            .map(|u| {
                let c = crate::figures::common::uav_colour(u, run.agents as usize);
                [c.0, c.1, c.2]
            })
            .collect(),
        model: Model {
            p_tp: run.model.p_tp,
            p_fp: run.model.p_fp,
            prior: run.model.prior,
            p_sure: run.model.p_sure,
            priors: run.prior_map.clone(),
        },
        fires: run.fires.iter().map(|&c| index(c)).collect(),
        end: run.end.map(|e| End {
            found: e.found,
            censored: e.censored,
            search_time_s: e.search_time_s,
            errors: e.errors,
        }),
        cut_line: run.cut_line,
        duration_s: run.duration_s(),
        decisions,
        messages,
        lost: run.lost.clone(),
        restarted: run.restarted.clone(),
    };
    // Numbers and plain strings only: serialising cannot fail.
    let json = serde_json::to_string(&data).unwrap_or_else(|_| "null".to_string());
    let mut page = String::with_capacity(TEMPLATE.len() + STYLE.len() + SCRIPT.len() + json.len());
    for (k, part) in TEMPLATE.split("{{").enumerate() {
        if k == 0 {
            page.push_str(part);
            continue;
        }
        let (key, rest) = part.split_once("}}").unwrap_or(("", part));
        match key {
            "title" => page.push_str(&html_escape(title)),
            "style" => page.push_str(STYLE),
            "script" => page.push_str(SCRIPT),
            // Inside <script type="application/json">. Not only "</script" ends such an
            // element early: "<!--" followed by "<script" makes the parser skip the next
            // "</script>" too, and the page's own script is swallowed (a blank page, no error).
            // JSON has "<" and ">" only inside strings, where "\u003c" and "\u003e" are the
            // same characters to JSON.parse and none of them to the HTML parser.
            "data" => page.push_str(&json_for_a_script_element(&json)),
            other => {
                let _ = write!(page, "{{{{{other}}}}}");
            }
        }
        page.push_str(rest);
    }
    page
}

/// `json` with every `<` and `>` written as a JSON escape: nothing in it can end, or change
/// the parsing of, the script element it is embedded in.
fn json_for_a_script_element(json: &str) -> String {
    json.replace('<', "\\u003c").replace('>', "\\u003e")
}

fn html_escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::replay::read_run;

    /// Issue 35 item 7: the UAVs' colours differed between `plot-run` and the replay page of
    /// the same run. The page is given the picture's colours, for few UAVs and for many.
    #[test]
    fn the_page_colours_each_uav_as_plot_run_does() {
        for agents in [3u32, 14] {
            let mut trace = format!(
                r#"{{"type":"start","run":0,"seed":1,"fires":[[2,1]],"grid":[4,4],"agents":{agents},"sensor":[0.9,0.1,0.25,0.95]}}"#
            );
            for u in 0..agents {
                trace.push_str(&format!(
                    "\n{{\"type\":\"decision\",\"run\":0,\"t_s\":0.0,\"uav\":{u},\"cell\":[1,1],\"sample\":null,\"posterior\":null,\"next\":[{},1],\"confirmed\":[],\"belief_digest\":0}}",
                    1 + u % 4
                ));
            }
            trace.push('\n');
            let run = read_run(&trace, 0).unwrap_or_else(|e| panic!("{e}"));
            let page = replay_page(&run, "colours");
            let svg =
                crate::figures::run::run_picture_svg(&crate::replay::picture::run_picture(&run))
                    .unwrap_or_else(|e| panic!("{e}"));
            let shown = agents.min(12);
            for u in 0..shown as usize {
                let c = crate::figures::common::uav_colour(u, agents as usize);
                let rgb = format!("[{},{},{}]", c.0, c.1, c.2);
                let hex = format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2);
                assert!(
                    page.contains(&rgb),
                    "UAV {u} of {agents}: {rgb} not in the page"
                );
                assert!(
                    svg.contains(&hex),
                    "UAV {u} of {agents}: {hex} not in the picture"
                );
            }
            assert!(SCRIPT.contains("D.uav_colours[u]"));
        }
    }

    #[test]
    fn the_page_is_self_contained_and_holds_the_run() {
        let trace = concat!(
            r#"{"type":"start","run":3,"seed":1,"fires":[[2,1]],"grid":[2,2],"agents":2,"sensor":[0.9,0.1,0.25,0.95]}"#,
            "\n",
            r#"{"type":"decision","run":3,"t_s":0.0,"uav":1,"cell":[1,2],"sample":null,"posterior":null,"next":[2,2],"confirmed":[[2,1]],"belief_digest":0}"#,
            "\n",
            r#"{"type":"message","run":3,"t_s":0.0,"uav":1,"kind":"evidence","cell":[2,2],"positive":false,"sent_s":0.0,"to":[0],"dropped":[]}"#,
            "\n",
        );
        let run = read_run(trace, 3).unwrap_or_else(|e| panic!("{e}"));
        let page = replay_page(&run, "a <b> run");
        assert!(page.contains("<title>a &lt;b&gt; run</title>"));
        assert!(!page.contains("{{"), "a placeholder is left");
        for outside in [
            "src=",
            "href=",
            "@import",
            "url(",
            "fetch(",
            "XMLHttpRequest",
        ] {
            assert!(
                !page.contains(outside),
                "the page reaches outside: {outside}"
            );
        }
        // The cells as linear indices: [1, 2] is 2, [2, 2] is 3, [2, 1] is 1.
        assert!(page.contains(r#""cell":[2],"#), "{page}");
        assert!(page.contains(r#""next":[3],"confirmed":[[0,1]]"#));
        assert!(page.contains(r#""fires":[1]"#));
        assert!(page.contains(r#""due_s":[[]]"#));
    }
}
