//! What the multi-process benches share: a fleet wrapper that times every decision, its
//! statistics, the agent program and the whole-experiment workload.

use std::time::{Duration, Instant};

use arson_agents::Outbox;
use arson_orchestrator::config::{RawConfig, RunConfig, validate};
use arson_orchestrator::engine::ipc::AgentCommand;
use arson_orchestrator::engine::{Fleet, Outcome, Resume, run_one};
use arson_protocol::agent_to_agent::PeerMessage;
use arson_protocol::orchestrator_to_agent::{Observation, RunStart};
use arson_protocol::rejection::KINDS;

/// Times every decision of the wrapped fleet.
pub(crate) struct Timed<F> {
    inner: F,
    /// From dispatch to collect, per decision (with lookahead several overlap).
    decisions_ns: Vec<u64>,
    started: Vec<Option<Instant>>,
}

impl<F: Fleet> Fleet for Timed<F> {
    type Error = F::Error;
    fn begin_run(&mut self, start: &RunStart) -> Result<(), F::Error> {
        self.inner.begin_run(start)
    }
    fn broadcast(&mut self, msg: &PeerMessage) -> Result<(), F::Error> {
        self.inner.broadcast(msg)
    }
    fn prepare(&mut self, uav: u32) -> Result<(), F::Error> {
        self.inner.prepare(uav)
    }
    fn dispatch(
        &mut self,
        uav: u32,
        obs: &Observation,
        expected: u64,
    ) -> Result<Outcome, F::Error> {
        self.started[uav as usize] = Some(Instant::now());
        self.inner.dispatch(uav, obs, expected)
    }
    async fn collect(&mut self, uav: u32, out: &mut Outbox) -> Result<Outcome, F::Error> {
        let r = self.inner.collect(uav, out).await;
        if let Some(t0) = self.started[uav as usize].take() {
            self.decisions_ns.push(t0.elapsed().as_nanos() as u64);
        }
        r
    }
    fn kill(&mut self, uav: u32) -> Result<(), F::Error> {
        self.inner.kill(uav)
    }
    fn peer_lost(&mut self, lost: u32, first_invalid_seq: u64) -> Result<(), F::Error> {
        self.inner.peer_lost(lost, first_invalid_seq)
    }
    async fn restart(&mut self, uav: u32, resume: &Resume) -> Result<Outcome, F::Error> {
        self.inner.restart(uav, resume).await
    }
    fn peer_back(&mut self, uav: u32, incarnation: u32) -> Result<(), F::Error> {
        self.inner.peer_back(uav, incarnation)
    }
    fn incarnation(&self, uav: u32) -> u32 {
        self.inner.incarnation(uav)
    }
    fn take_lost(&mut self) -> Vec<u32> {
        self.inner.take_lost()
    }
    fn take_rejected(&mut self) -> [u64; KINDS] {
        self.inner.take_rejected()
    }
}

pub(crate) struct Stats {
    pub(crate) decisions: usize,
    pub(crate) wall: Duration,
    pub(crate) median_us: f64,
    pub(crate) p99_us: f64,
}

pub(crate) fn stats(mut ns: Vec<u64>, wall: Duration) -> Stats {
    ns.sort_unstable();
    let q = |p: f64| {
        ns.get(((ns.len() as f64 - 1.0) * p).round() as usize)
            .copied()
            .unwrap_or(0) as f64
            / 1e3
    };
    Stats {
        decisions: ns.len(),
        wall,
        median_us: q(0.5),
        p99_us: q(0.99),
    }
}

pub(crate) fn run<F: Fleet>(cfg: &RunConfig, fleet: F) -> Stats {
    let mut timed = Timed {
        inner: fleet,
        decisions_ns: Vec::new(),
        started: vec![None; cfg.agents as usize],
    };
    let t0 = Instant::now();
    for run in 0..cfg.runs {
        if let Err(e) = run_one(cfg, &mut timed, run) {
            panic!("run {run}: {e}");
        }
    }
    stats(timed.decisions_ns, t0.elapsed())
}

pub(crate) fn agent_command() -> AgentCommand {
    let exe = std::env::current_exe().unwrap_or_default();
    let built = exe
        .parent()
        .and_then(|d| d.parent())
        .map(|d| d.join("arson-agent"));
    match built {
        Some(p) if p.is_file() => AgentCommand {
            program: p,
            leading_args: Vec::new(),
        },
        _ => AgentCommand {
            program: exe,
            leading_args: vec!["agent".into()],
        },
    }
}

/// This program as the agent (`BENCH agent ARGS`, what [`agent_command`] starts when no
/// `arson-agent` was built): its exit code, or `None` when `args` do not ask for it.
pub(crate) fn serve_as_agent(args: &[String]) -> Option<std::process::ExitCode> {
    use clap::Parser as _;
    #[derive(clap::Parser)]
    struct A {
        #[command(flatten)]
        a: arson_agents::process::AgentArgs,
    }
    if args.get(1).map(String::as_str) != Some("agent") {
        return None;
    }
    let a = A::parse_from(&args[1..]);
    Some(arson_agents::process::main(&a.a))
}

/// The whole-experiment workload at M UAVs: greedy at the defaults for one UAV, greedy-fee on
/// 10x10 for 4, greedy-fee on 20x20 from 16 on.
pub(crate) fn workload(m: u32) -> RunConfig {
    let (policy, grid, runs) = match m {
        1 => ("greedy", "10x10", 2000),
        2..=4 => ("greedy-fee", "10x10", 1000),
        5..=16 => ("greedy-fee", "20x20", 200),
        17..=64 => ("greedy-fee", "20x20", 40),
        _ => ("greedy-fee", "20x20", 10),
    };
    let raw = RawConfig {
        agents: Some(i64::from(m)),
        runs: Some(runs),
        policy: Some(policy.into()),
        grid: Some(grid.into()),
        ..RawConfig::default()
    };
    let mut cfg = validate(&raw).unwrap_or_else(|e| panic!("{e}"));
    // [`run`] drives one run at a time: a fleet of one slot.
    cfg.in_flight = 1;
    cfg
}
