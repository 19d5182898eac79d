//! One traced run, read back from the lines of `arson run --trace`: for its static picture
//! ([`picture`], what `arson plot-run` draws) and for the page that plays it ([`page`], what
//! `arson replay` writes).

pub mod page;
pub mod picture;

use arson_orchestrator::engine::{MessageKind, TraceEvent};

/// Why a trace gave no run.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// A line is not a trace event.
    #[error("line {line}: not a trace event: {source}")]
    NotAnEvent {
        /// The line's number, from 1.
        line: usize,
        /// What the JSON decoder said.
        source: serde_json::Error,
    },
    /// The trace has no start event of that run.
    #[error("holds no run {run} (it holds {})", runs_text(.held))]
    NoRun {
        /// The run asked for.
        run: u64,
        /// The runs the trace starts, in order.
        held: Vec<u64>,
    },
    /// The trace could not be read (or holds more than its bound).
    #[error("cannot be read: {0}")]
    Read(String),
    /// An event of the run names a cell outside its grid or a UAV it does not have, or the
    /// grid is larger than a picture can show.
    #[error("line {line}: {what}")]
    OutOfRun {
        /// The line's number, from 1.
        line: usize,
        /// What is wrong.
        what: String,
    },
    /// The run's prior map has not one value per cell.
    #[error("run {run}: a prior map of {got} values for a grid of {cells} cells")]
    PriorMap {
        /// The run.
        run: u64,
        /// Values in the map.
        got: usize,
        /// Cells of the grid.
        cells: usize,
    },
}

fn runs_text(held: &[u64]) -> String {
    match held {
        [] => "no run at all".to_string(),
        [one] => format!("run {one} only"),
        [first, .., last] if (last - first) as usize + 1 == held.len() => {
            format!("runs {first} to {last}")
        }
        _ => format!(
            "runs {}",
            held.iter()
                .map(u64::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// One decision of a traced run (cells 1-based).
#[derive(Debug, Clone, PartialEq)]
pub struct TracedDecision {
    /// Simulation time, seconds.
    pub t_s: f64,
    /// The UAV.
    pub uav: u32,
    /// Where it decided.
    pub cell: [u32; 2],
    /// Its sample there (none at the start).
    pub sample: Option<bool>,
    /// Where it flies next.
    pub next: [u32; 2],
    /// The cells it confirmed.
    pub confirmed: Vec<[u32; 2]>,
}

/// One shared message of a traced run.
#[derive(Debug, Clone, PartialEq)]
pub struct TracedMessage {
    /// When it was made, seconds.
    pub t_s: f64,
    /// The sender.
    pub uav: u32,
    /// Evidence or plan.
    pub kind: MessageKind,
    /// The evidence: the cell (1-based) and the sample.
    pub evidence: Option<([u32; 2], bool)>,
    /// When it left the sender's queue (none: never).
    pub sent_s: Option<f64>,
    /// `(receiver, due time in seconds)` of every delivery.
    pub delivered: Vec<(u32, f64)>,
    /// The receivers the channel dropped it for.
    pub dropped: Vec<u32>,
}

/// How a traced run ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TracedEnd {
    /// Every fire found.
    pub found: bool,
    /// Stopped at the time limit.
    pub censored: bool,
    /// The search time, seconds.
    pub search_time_s: f64,
    /// False confirmations.
    pub errors: u32,
}

/// Everything a trace holds of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct TracedRun {
    /// The run's number.
    pub run: u64,
    /// Its seed.
    pub seed: u64,
    /// `[A, B]`.
    pub grid: [u32; 2],
    /// Number of UAVs.
    pub agents: u32,
    /// The sensor model.
    pub model: arson_agents::SensorModel,
    /// The per-cell prior by linear index, if the run had a prior map.
    pub prior_map: Option<Vec<f64>>,
    /// The fire cells, 1-based.
    pub fires: Vec<[u32; 2]>,
    /// Decisions in trace order (time order).
    pub decisions: Vec<TracedDecision>,
    /// Messages in trace order.
    pub messages: Vec<TracedMessage>,
    /// `(t_s, uav)` of every loss.
    pub lost: Vec<(f64, u32)>,
    /// `(t_s, uav)` of every restart.
    pub restarted: Vec<(f64, u32)>,
    /// The end; none when the trace stops before it (interrupted or cut short).
    pub end: Option<TracedEnd>,
    /// The trace's last line was cut in the middle (and ignored) before the run's end.
    pub cut_line: bool,
}

impl TracedRun {
    /// The time of the last thing that happened: the search time, or the last event's time.
    pub fn duration_s(&self) -> f64 {
        if let Some(end) = self.end {
            return end.search_time_s;
        }
        let last = |x: f64, y: f64| x.max(y);
        let d = self.decisions.iter().map(|d| d.t_s).fold(0.0, last);
        let m = self
            .messages
            .iter()
            .flat_map(|m| m.delivered.iter().map(|x| x.1))
            .fold(d, last);
        self.lost
            .iter()
            .chain(&self.restarted)
            .map(|x| x.0)
            .fold(m, last)
    }
}

/// What of a run [`read_run_from`] keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Parts {
    /// Every event (the replay page plays them all).
    All,
    /// Everything but the messages (a static picture draws none): the memory of a run's
    /// reading is then that of its decisions.
    NoMessages,
}

/// Most cells of a traced run's grid that its picture and page draw (a 4096 x 4096 grid): a
/// trace that says more is refused before anything of that size is made.
pub const MAX_TRACED_CELLS: usize = 1 << 24;

/// Whether 1-based `cell` is on `grid`.
fn inside(cell: [u32; 2], grid: [u32; 2]) -> bool {
    (1..=grid[0]).contains(&cell[0]) && (1..=grid[1]).contains(&cell[1])
}

/// The run an event is of (none for the build line).
fn event_run(event: &TraceEvent) -> Option<u64> {
    match event {
        TraceEvent::Build { .. } => None,
        TraceEvent::Start { run, .. }
        | TraceEvent::Decision { run, .. }
        | TraceEvent::Message { run, .. }
        | TraceEvent::Lost { run, .. }
        | TraceEvent::Restarted { run, .. }
        | TraceEvent::End { run, .. } => Some(*run),
    }
}

/// A run's start: a grid a picture can show, its fires on it.
fn start_fits(grid: [u32; 2], fires: &[[u32; 2]]) -> Result<(), String> {
    let cells = grid[0] as usize * grid[1] as usize;
    if grid[0] == 0 || grid[1] == 0 || cells > MAX_TRACED_CELLS {
        return Err(format!(
            "grid {} x {}: allowed at least 1 x 1 and at most {MAX_TRACED_CELLS} cells (more \
             than a picture or a page can show)",
            grid[0], grid[1]
        ));
    }
    match fires.iter().find(|c| !inside(**c, grid)) {
        Some(c) => Err(format!(
            "fire {c:?} outside the {} x {} grid",
            grid[0], grid[1]
        )),
        None => Ok(()),
    }
}

/// An event of a run on `grid` with `agents` UAVs names only its cells and its UAVs (a trace
/// written by hand or damaged may not: the picture indexes its cells by them).
fn fits(event: &TraceEvent, grid: [u32; 2], agents: u32) -> Result<(), String> {
    let cell = |c: [u32; 2], what: &str| {
        if inside(c, grid) {
            Ok(())
        } else {
            Err(format!(
                "{what} {c:?} outside the {} x {} grid",
                grid[0], grid[1]
            ))
        }
    };
    let uav = |u: u32| {
        if u < agents {
            Ok(())
        } else {
            Err(format!("UAV {u} in a run of {agents} UAVs"))
        }
    };
    match event {
        TraceEvent::Decision {
            uav: u,
            cell: c,
            next,
            confirmed,
            ..
        } => {
            uav(*u)?;
            cell(c.pair(), "cell")?;
            cell(next.pair(), "next cell")?;
            confirmed
                .iter()
                .try_for_each(|c| cell(c.pair(), "confirmed cell"))
        }
        TraceEvent::Message {
            uav: u,
            cell: c,
            to,
            dropped,
            ..
        } => {
            uav(*u)?;
            if let Some(c) = c {
                cell(c.pair(), "cell")?;
            }
            to.iter().chain(dropped).try_for_each(|u| uav(*u))
        }
        TraceEvent::Lost { uav: u, .. } | TraceEvent::Restarted { uav: u, .. } => uav(*u),
        TraceEvent::Build { .. } | TraceEvent::Start { .. } | TraceEvent::End { .. } => Ok(()),
    }
}

/// Reads run `run` of the JSON-lines `trace`. A last line cut in the middle (a trace of an
/// interrupted run) is ignored and noted in [`TracedRun::cut_line`]; any other line that is not an
/// event is refused.
pub fn read_run(trace: &str, run: u64) -> Result<TracedRun, ReplayError> {
    read_run_from(trace.as_bytes(), Some(run), Parts::All)
}

/// [`read_run`] from a stream, one line at a time (a trace is never held whole): run `run`, or
/// the first one the trace starts; of it, `parts`.
pub fn read_run_from(
    mut trace: impl std::io::BufRead,
    run: Option<u64>,
    parts: Parts,
) -> Result<TracedRun, ReplayError> {
    let mut wanted = run;
    let mut line = String::new();
    let mut n = 0;
    let mut held = Vec::new();
    let mut out: Option<TracedRun> = None;
    let mut cut_line = false;
    loop {
        line.clear();
        let read = trace
            .read_line(&mut line)
            .map_err(|e| ReplayError::Read(e.to_string()))?;
        if read == 0 {
            break;
        }
        n += 1;
        if line.trim().is_empty() {
            continue;
        }
        let event: TraceEvent = match serde_json::from_str(&line) {
            Ok(e) => e,
            // Only the last line can lack its end of line.
            Err(_) if !line.ends_with('\n') => {
                cut_line = true;
                break;
            }
            Err(source) => {
                return Err(ReplayError::NotAnEvent { line: n, source });
            }
        };
        let of_run = event_run(&event);
        if let Some(o) = &out
            && of_run == wanted
            && let Err(what) = fits(&event, o.grid, o.agents)
        {
            return Err(ReplayError::OutOfRun { line: n, what });
        }
        if let TraceEvent::Start { run: r, .. } = event {
            held.push(r);
            let run = *wanted.get_or_insert(r);
            if r == run {
                out = Some(TracedRun::started(n, event)?);
            }
        } else if let Some(o) = out
            .as_mut()
            .filter(|_| of_run.is_some() && of_run == wanted)
            && o.take(event, parts)
        {
            // Nothing of a run comes after its end: the rest is not read.
            break;
        }
    }
    let mut out = out.ok_or(ReplayError::NoRun {
        run: run.unwrap_or(0),
        held,
    })?;
    out.cut_line = cut_line;
    Ok(out)
}

impl TracedRun {
    /// The run that the trace's `Start` event at line `line` begins, its grid, fires and prior
    /// map checked.
    fn started(line: usize, start: TraceEvent) -> Result<Self, ReplayError> {
        let TraceEvent::Start {
            run,
            run_seed: seed,
            fires,
            grid,
            agents,
            sensor,
            prior_map,
        } = start
        else {
            return Err(ReplayError::OutOfRun {
                line,
                what: "not a run's start".into(),
            });
        };
        let grid = grid.pair();
        let fires: Vec<[u32; 2]> = fires.iter().map(|c| c.pair()).collect();
        start_fits(grid, &fires).map_err(|what| ReplayError::OutOfRun { line, what })?;
        let cells = grid[0] as usize * grid[1] as usize;
        if let Some(got) = prior_map.as_ref().map(Vec::len).filter(|&n| n != cells) {
            return Err(ReplayError::PriorMap { run, got, cells });
        }
        Ok(TracedRun {
            run,
            seed,
            grid,
            agents,
            model: arson_agents::SensorModel {
                p_tp: sensor.ptp,
                p_fp: sensor.pfp,
                prior: sensor.prior,
                p_sure: sensor.p_sure,
            },
            prior_map,
            fires,
            decisions: Vec::new(),
            messages: Vec::new(),
            lost: Vec::new(),
            restarted: Vec::new(),
            end: None,
            cut_line: false,
        })
    }

    /// Takes one event of this run (its messages only when `parts` asks for them); whether it
    /// was the run's end.
    fn take(&mut self, event: TraceEvent, parts: Parts) -> bool {
        match event {
            TraceEvent::Build { .. } | TraceEvent::Start { .. } => {}
            TraceEvent::Decision {
                t_s,
                uav,
                cell,
                sample,
                next,
                confirmed,
                ..
            } => self.decisions.push(TracedDecision {
                t_s,
                uav,
                cell: cell.pair(),
                sample,
                next: next.pair(),
                confirmed: confirmed.iter().map(|c| c.pair()).collect(),
            }),
            TraceEvent::Message {
                t_s,
                uav,
                kind,
                cell,
                positive,
                sent_s,
                to,
                due_s,
                dropped,
                ..
            } => {
                if parts == Parts::All {
                    let due = |i: usize| due_s.get(i).copied().or(sent_s).unwrap_or(t_s);
                    self.messages.push(TracedMessage {
                        t_s,
                        uav,
                        kind,
                        evidence: cell.map(|c| c.pair()).zip(positive),
                        sent_s,
                        delivered: to.iter().enumerate().map(|(i, &u)| (u, due(i))).collect(),
                        dropped,
                    });
                }
            }
            TraceEvent::Lost { t_s, uav, .. } => self.lost.push((t_s, uav)),
            TraceEvent::Restarted { t_s, uav, .. } => self.restarted.push((t_s, uav)),
            TraceEvent::End {
                found,
                censored,
                search_time_s,
                errors,
                ..
            } => {
                self.end = Some(TracedEnd {
                    found,
                    censored,
                    search_time_s,
                    errors,
                });
                return true;
            }
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TRACE: &str = concat!(
        r#"{"type":"start","run":0,"seed":1,"fires":[[2,1]],"grid":[2,2],"agents":2,"sensor":[0.9,0.1,0.25,0.95]}"#,
        "\n",
        r#"{"type":"decision","run":0,"t_s":0.0,"uav":0,"cell":[1,1],"sample":null,"posterior":null,"next":[2,1],"confirmed":[],"belief_digest":0}"#,
        "\n",
        r#"{"type":"message","run":0,"t_s":0.0,"uav":0,"kind":"plan","sent_s":0.0,"to":[1],"due_s":[5.0],"dropped":[]}"#,
        "\n",
        r#"{"type":"message","run":0,"t_s":4.0,"uav":0,"kind":"evidence","cell":[2,1],"positive":true,"sent_s":4.0,"to":[],"dropped":[1]}"#,
        "\n",
        r#"{"type":"lost","run":0,"t_s":6.0,"uav":1}"#,
        "\n",
        r#"{"type":"end","run":0,"found":true,"censored":false,"search_time_s":9.0,"errors":0}"#,
        "\n",
        r#"{"type":"start","run":1,"seed":2,"fires":[[1,1]],"grid":[2,2],"agents":2,"sensor":[0.9,0.1,0.25,0.95]}"#,
        "\n",
    );

    #[test]
    fn a_run_is_read_with_its_messages_losses_and_end() {
        let r = read_run(TRACE, 0).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(r.decisions.len(), 1);
        assert_eq!(r.messages.len(), 2);
        assert_eq!(r.messages[0].delivered, vec![(1, 5.0)]);
        assert_eq!(r.messages[1].evidence, Some(([2, 1], true)));
        assert_eq!(r.messages[1].dropped, vec![1]);
        assert_eq!(r.lost, vec![(6.0, 1)]);
        assert_eq!(r.end.map(|e| e.search_time_s), Some(9.0));
        assert!(!r.cut_line);
        // Run 1 has no end: its duration is that of its last event (none: 0).
        let r1 = read_run(TRACE, 1).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!((r1.end, r1.duration_s()), (None, 0.0));
    }

    #[test]
    fn a_missing_run_names_the_runs_held_and_a_cut_last_line_is_noted() {
        let e = read_run(TRACE, 7).err().map(|e| e.to_string());
        assert_eq!(e.as_deref(), Some("holds no run 7 (it holds runs 0 to 1)"));
        // Cut in the middle of run 0's end: the run is read up to it.
        let end = TRACE.find(r#"{"type":"end""#).unwrap_or(0);
        let cut = &TRACE[..end + 20];
        let r = read_run(cut, 0).unwrap_or_else(|e| panic!("{e}"));
        assert!(r.cut_line && r.end.is_none());
        assert_eq!(r.lost, vec![(6.0, 1)]);
        // A cut after the run's end is not the run's: it is read no further.
        let r = read_run(&TRACE[..TRACE.len() - 20], 0).unwrap_or_else(|e| panic!("{e}"));
        assert!(!r.cut_line && r.end.is_some());
        // A bad line elsewhere is refused with its number.
        let bad = TRACE.replacen(r#"{"type":"lost""#, r#"{"type":"lose""#, 1);
        let e = read_run(&bad, 0)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(e.starts_with("line 5: not a trace event"), "{e}");
    }
}
