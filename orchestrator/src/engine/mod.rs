//! The event loop of one run (SPEC section 6), written once for every engine.
//!
//! An engine is a [`Fleet`]: something that holds the M agent state machines (in this process,
//! or one per OS process) and lets the loop call them. The loop owns the world, the sensor, the
//! exact clock, the channel and the score; agents own their beliefs and policies. Because every
//! engine runs this same loop over the same agent code, their results are identical.
//!
//! Order of events: all UAVs start at `W(1,1)` and decide at `t = 0` in id order; then arrivals
//! are processed in order of time, ties by UAV id. Before a UAV decides, every message the channel
//! delivered to it at or before that time is handed to it; at its arrival it samples, updates its
//! belief, shares its evidence and confirmations, decides and announces its plan.

pub mod inproc;

use std::collections::VecDeque;

use arson_agents::Outbox;
use arson_protocol::agent_to_agent::PeerMessage;
use arson_protocol::channel::{ChannelParams, Transmission, delivery_time};
use arson_protocol::orchestrator_to_agent::{Observation, RunStart, sample};
use arson_protocol::{Header, MAX_FIRES, ORCHESTRATOR_ID};

use crate::clock::TravelLedger;
use crate::config::RunConfig;
use crate::scoring::{RunRecord, Score};
use crate::world::{Sensor, World};

/// The M agents of an experiment, however they are hosted.
pub trait Fleet {
    /// What can go wrong talking to an agent.
    type Error: std::error::Error + Send + Sync + 'static;

    /// Starts a run on every agent.
    fn begin_run(&mut self, start: &RunStart) -> Result<(), Self::Error>;

    /// Hands a message the channel delivered to `receiver`.
    fn deliver(&mut self, receiver: u32, msg: &PeerMessage) -> Result<(), Self::Error>;

    /// Lets `uav` decide on `obs`; its outbox is copied into `out`.
    fn decide(&mut self, uav: u32, obs: &Observation, out: &mut Outbox) -> Result<(), Self::Error>;
}

/// Where one UAV is in the run.
#[derive(Debug, Clone, Default)]
struct Flight {
    ledger: TravelLedger,
    position: u32,
    target: u32,
    arrival_t_s: f64,
}

/// Runs run number `run` of the experiment `cfg` on `fleet`.
pub fn run_one<F: Fleet>(cfg: &RunConfig, fleet: &mut F, run: u64) -> Result<RunRecord, F::Error> {
    let grid = cfg.grid();
    let kin = cfg.kinematics();
    let experiment_id = cfg.experiment_id();
    let run_seed = arson_protocol::keys::run_seed(cfg.seed, run);
    let run_u32 = run as u32;
    let world = World::draw(run_seed, grid.cells(), cfg.fires as usize);
    let mut sensor = Sensor::new(run_seed, cfg.p_tp, cfg.p_fp, grid.cells());
    let mut score = Score::new(&world);
    let channel = ChannelParams::PERFECT;
    let m = cfg.agents as usize;
    let mut orchestrator_seq = 0u64;
    let header = |seq: &mut u64| {
        let h = Header::new(ORCHESTRATOR_ID, experiment_id, run_u32, *seq);
        *seq += 1;
        h
    };

    let mut start = RunStart {
        header: header(&mut orchestrator_seq),
        run_seed,
        n_fires: 0,
        reserved: 0,
        fires: [0; MAX_FIRES],
    };
    if cfg.policy == arson_protocol::orchestrator_to_agent::PolicyKind::Psychic {
        start.n_fires = world.fires().len() as u32;
        start.fires[..world.fires().len()].copy_from_slice(world.fires());
    }
    fleet.begin_run(&start)?;

    let mut flights = vec![Flight::default(); m];
    let mut queues: Vec<VecDeque<(f64, PeerMessage)>> = vec![VecDeque::new(); m];
    let mut out = Outbox {
        evidence: None,
        confirmations: Vec::new(),
        plan: arson_protocol::agent_to_agent::Plan::empty(Header::default()),
    };

    // One UAV's turn: deliver what is due, decide, score, share, schedule the next arrival.
    let mut turn = |uav: usize,
                    t_s: f64,
                    sample_code: u32,
                    fleet: &mut F,
                    flights: &mut [Flight],
                    queues: &mut [VecDeque<(f64, PeerMessage)>],
                    score: &mut Score,
                    out: &mut Outbox|
     -> Result<(), F::Error> {
        while queues[uav].front().is_some_and(|(t_d, _)| *t_d <= t_s) {
            if let Some((_, msg)) = queues[uav].pop_front() {
                fleet.deliver(uav as u32, &msg)?;
            }
        }
        let obs = Observation {
            header: header(&mut orchestrator_seq),
            t_s,
            cell: flights[uav].position,
            sample: sample_code,
        };
        fleet.decide(uav as u32, &obs, out)?;
        for c in &out.confirmations {
            score.confirm(c.cell, c.t_s);
        }
        if m > 1 {
            let sender_pos = grid.centre_m(flights[uav].position);
            let mut share = |msg: PeerMessage| {
                for (receiver, queue) in queues.iter_mut().enumerate() {
                    if receiver == uav {
                        continue;
                    }
                    let tx = Transmission {
                        run_seed,
                        sender: uav as u32,
                        seq: msg.header().seq,
                        receiver: receiver as u32,
                        distance_m: (grid.centre_m(flights[receiver].position) - sender_pos).norm(),
                        t_send_s: t_s,
                    };
                    if let Some(t_d) = delivery_time(&channel, &tx) {
                        queue.push_back((t_d, msg));
                    }
                }
            };
            if let Some(e) = out.evidence {
                share(PeerMessage::Evidence(e));
            }
            share(PeerMessage::Plan(out.plan));
        }
        let f = &mut flights[uav];
        f.target = out.next_cell();
        let (dx, dy) = grid.offset(f.position, f.target);
        f.ledger.add_leg(dx, dy);
        f.arrival_t_s = f.ledger.time_s(&kin);
        Ok(())
    };

    for uav in 0..m {
        turn(uav, 0.0, sample::NONE, fleet, &mut flights, &mut queues, &mut score, &mut out)?;
    }

    let max_time_s = cfg.max_time_s();
    let mut censored = false;
    while !score.all_found() {
        let next = (0..m).min_by(|&i, &j| {
            flights[i].arrival_t_s.total_cmp(&flights[j].arrival_t_s).then(i.cmp(&j))
        });
        let Some(uav) = next else {
            censored = true;
            break;
        };
        let t_s = flights[uav].arrival_t_s;
        if t_s > max_time_s {
            censored = true;
            break;
        }
        let cell = flights[uav].target;
        flights[uav].position = cell;
        let positive = sensor.sample(&world, cell);
        let code = if positive { sample::POSITIVE } else { sample::NEGATIVE };
        turn(uav, t_s, code, fleet, &mut flights, &mut queues, &mut score, &mut out)?;
    }

    let distance_m = flights
        .iter_mut()
        .map(|f| {
            let (dx, dy) = grid.offset(f.position, f.target);
            f.ledger.remove_leg(dx, dy);
            f.ledger.distance_m(&kin)
        })
        .collect();
    Ok(RunRecord {
        run,
        seed: run_seed,
        fires: world.fires().iter().map(|&c| grid.one_based(c)).collect(),
        found: score.all_found(),
        fires_found: score.fires_found(),
        censored,
        search_time_s: if censored { max_time_s } else { score.last_found_t_s() },
        errors: score.errors(),
        samples: sensor.total(),
        distance_m,
        lost: Vec::new(),
    })
}
