//! `arson-rogue`: a hostile process for the fault tests. It joins a running experiment's topics
//! and publishes malformed and replayed messages on the peer topic (read by every agent) and the
//! reply topic (read by the orchestrator), one of each kind per round, until its time is up:
//!
//! - `version`: a sniffed message with another protocol version;
//! - `run_id`: a sniffed message of another run;
//! - `uav_id`: a sniffed message from UAV 999;
//! - `cell`: a sniffed message with a cell off the grid (and a sequence number never used);
//! - `plan_length`: a sniffed plan 65 waypoints long (and a sequence number never used);
//! - `duplicate_seq`, `out_of_order_seq`: sniffed messages replayed verbatim (the receiver has
//!   already taken them, so they repeat or go back in its sequence; a replay it takes before the
//!   original is the original, so nothing changes either way): the latest of each topic, and
//!   one of the last 256 sniffed (every reply kind, those of dead processes too), in turn.
//!
//! It also tries to publish on every UAV's command and control topics (refused: they admit the
//! orchestrator's publisher only), wakes every agent and the orchestrator through their events
//! each round (spurious wake-ups), and sends catch-up requests of another protocol version and
//! of another run (each must be answered with an empty chunk and counted).
//!
//! It prints how many messages of each kind it sent, as JSON. The experiment's results must not
//! change, and the receivers must count what they refused.
//!
//! Usage: `arson-rogue EXPERIMENT DURATION_MS`.

use std::collections::{BTreeMap, VecDeque};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use arson_protocol::agent_to_agent::{CATCHUP_SENDERS, CatchupChunk, CatchupRequest, PeerPacket};
use arson_protocol::agent_to_orchestrator::{Reply, reply};
use arson_protocol::orchestrator_to_agent::{Command, Control};
use arson_transport::ipc::{Experiment, Shm};
use arson_transport::services;
use iceoryx2::prelude::*;

/// A sequence number no real sender reaches in a test.
const FRESH_SEQ: u64 = 1 << 60;

/// How many sniffed messages of each topic are kept to be replayed later.
const HISTORY: usize = 256;

/// Keeps `item` among the last [`HISTORY`].
fn remember<T>(history: &mut VecDeque<T>, item: T) {
    if history.len() == HISTORY {
        history.pop_front();
    }
    history.push_back(item);
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().collect();
    let (Some(name), Some(ms)) = (args.get(1), args.get(2).and_then(|a| a.parse::<u64>().ok()))
    else {
        eprintln!("usage: arson-rogue EXPERIMENT DURATION_MS");
        return ExitCode::from(2);
    };
    match run(name, Duration::from_millis(ms)) {
        Ok(sent) => {
            let json: BTreeMap<&str, u64> = sent.into_iter().collect();
            println!(
                "{}",
                serde_json::to_string(&json).unwrap_or_else(|_| "{}".into())
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("arson-rogue: {e}");
            ExitCode::FAILURE
        }
    }
}

type Sent = Vec<(&'static str, u64)>;

fn bump(sent: &mut Sent, kind: &'static str) {
    match sent.iter_mut().find(|(k, _)| *k == kind) {
        Some((_, n)) => *n += 1,
        None => sent.push((kind, 1)),
    }
}

fn run(name: &str, duration: Duration) -> Result<Sent, String> {
    let err = |what: &str| {
        let what = what.to_string();
        move |e: &dyn std::fmt::Debug| format!("{what}: {e:?}")
    };
    let exp = Experiment::new(name).map_err(|e| e.to_string())?;
    let node = NodeBuilder::new()
        .config(exp.iceoryx2_config())
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| err("node")(&e))?;
    let peers_name =
        ServiceName::new(&services::peers(name)).map_err(|e| err("service name")(&e))?;
    let peers = node
        .service_builder(&peers_name)
        .publish_subscribe::<Shm<PeerPacket>>()
        .open()
        .map_err(|e| err("opening the peer topic")(&e))?;
    let peer_pub = peers
        .publisher_builder()
        .create()
        .map_err(|e| err("peer publisher")(&e))?;
    let peer_sub = peers
        .subscriber_builder()
        .create()
        .map_err(|e| err("peer subscriber")(&e))?;
    let reply_name =
        ServiceName::new(&services::reply(name)).map_err(|e| err("service name")(&e))?;
    let replies = node
        .service_builder(&reply_name)
        .publish_subscribe::<Shm<Reply>>()
        .open()
        .map_err(|e| err("opening the reply topic")(&e))?;
    let reply_pub = replies
        .publisher_builder()
        .create()
        .map_err(|e| err("reply publisher")(&e))?;
    let reply_sub = replies
        .subscriber_builder()
        .create()
        .map_err(|e| err("reply subscriber")(&e))?;

    let mut sent = Sent::new();
    // Every UAV's command and control topics (one publisher each: the orchestrator's, so a
    // rogue publisher must be refused), its command event and the reply event (spurious
    // wake-ups), and its catch-up service (requests of another version or run).
    let mut uavs = Vec::new();
    loop {
        let uav = uavs.len() as u32;
        let command_name =
            ServiceName::new(&services::command(name, uav)).map_err(|e| err("service name")(&e))?;
        let Ok(command) = node
            .service_builder(&command_name)
            .publish_subscribe::<Shm<Command>>()
            .open()
        else {
            break;
        };
        match command.publisher_builder().create() {
            Ok(_) => bump(&mut sent, "command_publisher_created"),
            Err(_) => bump(&mut sent, "command_publisher_refused"),
        }
        let control_name =
            ServiceName::new(&services::control(name, uav)).map_err(|e| err("service name")(&e))?;
        let control = node
            .service_builder(&control_name)
            .publish_subscribe::<Shm<Control>>()
            .open()
            .map_err(|e| err("opening a control topic")(&e))?;
        match control.publisher_builder().create() {
            Ok(_) => bump(&mut sent, "control_publisher_created"),
            Err(_) => bump(&mut sent, "control_publisher_refused"),
        }
        let waker = node
            .service_builder(&command_name)
            .event()
            .open()
            .map_err(|e| err("opening a command event")(&e))?
            .notifier_builder()
            .create()
            .map_err(|e| err("command notifier")(&e))?;
        let catchup_name =
            ServiceName::new(&services::catchup(name, uav)).map_err(|e| err("service name")(&e))?;
        let client = node
            .service_builder(&catchup_name)
            .request_response::<Shm<CatchupRequest>, Shm<CatchupChunk>>()
            .open()
            .map_err(|e| err("opening a catch-up service")(&e))?
            .client_builder()
            .create()
            .map_err(|e| err("catch-up client")(&e))?;
        uavs.push((waker, client));
    }
    let reply_waker = node
        .service_builder(&reply_name)
        .event()
        .open()
        .map_err(|e| err("opening the reply event")(&e))?
        .notifier_builder()
        .create()
        .map_err(|e| err("reply notifier")(&e))?;
    let mut round = 0usize;
    let mut last_packet: Option<PeerPacket> = None;
    let mut last_reply: Option<Reply> = None;
    let mut old_packets = VecDeque::new();
    let mut old_replies = VecDeque::new();
    let start = Instant::now();
    while start.elapsed() < duration {
        while let Ok(Some(p)) = peer_sub.receive() {
            last_packet = Some(p.0);
            remember(&mut old_packets, p.0);
        }
        while let Ok(Some(r)) = reply_sub.receive() {
            if r.0.kind == reply::DECISION {
                last_reply = Some(r.0);
            }
            remember(&mut old_replies, r.0);
        }
        // One older message of each topic, in turn: those a receiver has long taken, and those
        // of processes that died since (replies nobody read, packets of a decision that never
        // completed).
        if let Some(p) = old_packets.get(round % HISTORY)
            && peer_pub.send_copy(Shm(*p)).is_ok()
        {
            bump(&mut sent, "replay_old");
        }
        if let Some(r) = old_replies.get(round % HISTORY)
            && reply_pub.send_copy(Shm(*r)).is_ok()
        {
            bump(&mut sent, "reply_replay_old");
        }
        if let Some(p) = last_packet {
            let mut variants: Vec<(&'static str, PeerPacket)> = Vec::new();
            let mut v = p;
            v.plan.header.version = 99;
            v.evidence.header.version = 99;
            variants.push(("version", v));
            let mut v = p;
            v.plan.header.run += 1000;
            v.evidence.header.run += 1000;
            variants.push(("run_id", v));
            let mut v = p;
            v.plan.header.sender = 999;
            v.evidence.header.sender = 999;
            variants.push(("uav_id", v));
            let mut v = p;
            v.has_evidence = 1;
            v.evidence.header = p.plan.header;
            v.evidence.header.seq = FRESH_SEQ;
            v.evidence.cell = 1 << 30;
            v.plan.header.seq = FRESH_SEQ + 1;
            v.plan.len = 1;
            v.plan.cells[0] = 1 << 30;
            variants.push(("cell", v));
            let mut v = p;
            v.has_evidence = 0;
            v.plan.header.seq = FRESH_SEQ + 2;
            v.plan.len = 65;
            variants.push(("plan_length", v));
            variants.push(("replay", p));
            for (kind, v) in variants {
                if peer_pub.send_copy(Shm(v)).is_ok() {
                    bump(&mut sent, kind);
                }
            }
        }
        if let Some(r) = last_reply {
            let mut variants: Vec<(&'static str, Reply)> = Vec::new();
            let mut v = r;
            v.header.version = 99;
            variants.push(("reply_version", v));
            let mut v = r;
            v.header.sender = 999;
            variants.push(("reply_uav_id", v));
            let mut v = r;
            v.header.experiment_id ^= 1;
            variants.push(("reply_run_id", v));
            let mut v = r;
            v.header.seq = FRESH_SEQ;
            v.next_cell = 1 << 30;
            variants.push(("reply_cell", v));
            let mut v = r;
            v.header.seq = FRESH_SEQ;
            v.packet.plan.len = 65;
            variants.push(("reply_plan_length", v));
            variants.push(("reply_replay", r));
            for (kind, v) in variants {
                if reply_pub.send_copy(Shm(v)).is_ok() {
                    bump(&mut sent, kind);
                }
            }
        }
        for (waker, _) in &uavs {
            if waker.notify().is_ok() {
                bump(&mut sent, "spurious_wakeup");
            }
        }
        if reply_waker.notify().is_ok() {
            bump(&mut sent, "spurious_wakeup");
        }
        // Every tenth round, catch-up requests of another version and another run to one UAV
        // (woken as a real requester wakes it); each must be answered with nothing.
        if let (Some(p), Some((waker, client))) = (last_packet, uavs.get(round % uavs.len().max(1)))
            && round.is_multiple_of(10)
        {
            let mut bad_version = CatchupRequest::new(p.plan.header);
            bad_version.header.version = 99;
            bad_version.wanted = [0; CATCHUP_SENDERS];
            let mut bad_run = CatchupRequest::new(p.plan.header);
            bad_run.header.run += 1000;
            bad_run.wanted = [0; CATCHUP_SENDERS];
            for (kind, request) in [
                ("catchup_version", bad_version),
                ("catchup_run_id", bad_run),
            ] {
                let Ok(pending) = client.send_copy(Shm(request)) else {
                    continue;
                };
                bump(&mut sent, kind);
                let _ = waker.notify();
                let asked = Instant::now();
                while asked.elapsed() < Duration::from_millis(50) {
                    match pending.receive() {
                        Ok(Some(chunk)) if chunk.0.len == 0 => {
                            bump(&mut sent, "catchup_refused");
                            break;
                        }
                        Ok(Some(_)) => {
                            bump(&mut sent, "catchup_answered");
                            break;
                        }
                        _ => std::thread::sleep(Duration::from_micros(200)),
                    }
                }
            }
        }
        round += 1;
        std::thread::sleep(Duration::from_millis(1));
    }
    Ok(sent)
}
