//! A run's records rebuilt from the messages the other UAVs hold, for a restart whose own journal
//! is corrupt or missing.

use arson_protocol::agent_to_agent::{Evidence, PeerMessage};
use arson_protocol::orchestrator_to_agent::{Notice, RunStart, notice, sample};

use super::{JournaledMessage, Record};
use crate::agent::Agent;

/// The records of UAV `me`'s run `start` rebuilt from what others hold, for a restart whose
/// own journal is corrupt or missing: `mine` (what `me` published, as its peers received it)
/// gives each of its decisions (a plan per decision, after the evidence of its sample), `others`
/// what the other UAVs published, `notices` the losses and returns the orchestrator told (in
/// that order). Each input goes before the first decision of `me` that comes after it in event
/// order (time; at one time a loss first, then by UAV id, a return before that UAV's messages),
/// the rest at the end; duplicate messages are taken once. [`replay`](super::replay) of these records takes
/// the same decisions as the lost journal did under the perfect channel, which its caller checks
/// against `mine`.
///
/// With `from` (a [`Record::Checkpoint`] and the agent it restores), the records go on from
/// that checkpoint: only what the agent had not yet taken is placed (its own messages from its
/// next sequence number, the others' after the last it accepted from each, the notices after
/// its checkpointed decision in event order).
pub fn records_from_messages(
    start: &RunStart,
    me: u32,
    mine: &[PeerMessage],
    others: &[PeerMessage],
    notices: &[Notice],
    from: Option<(&Record, &Agent)>,
) -> Vec<Record> {
    let key = |m: &PeerMessage| (m.header().sender, m.header().seq);
    let mut records = vec![Record::run_start(start)];
    let mut decisions = 0u64;
    let mut after: Option<(f64, u8, u32, u64)> = None;
    let taken = |m: &PeerMessage| {
        from.is_some_and(|(_, agent)| {
            let h = m.header();
            if h.sender == me {
                h.seq < agent.next_seq()
            } else {
                agent
                    .last_seq_from(h.sender)
                    .is_some_and(|last| h.seq <= last)
            }
        })
    };
    if let Some((
        checkpoint @ Record::Checkpoint {
            decisions: n, t_s, ..
        },
        _,
    )) = from
    {
        records.push(checkpoint.clone());
        decisions = *n;
        after = Some((*t_s, 1, me, 0));
    }
    let mut mine: Vec<PeerMessage> = mine.iter().filter(|m| !taken(m)).copied().collect();
    mine.sort_by_key(key);
    mine.dedup_by_key(|m| key(m));
    let mut others: Vec<PeerMessage> = others
        .iter()
        .filter(|m| m.header().sender != me && !taken(m))
        .copied()
        .collect();
    others.sort_by_key(key);
    others.dedup_by_key(|m| key(m));
    // Every input with its place in event order: (time, rank, UAV, then 0 for a return or
    // 1 + seq for a message); a loss ranks first at its time.
    type Place = (f64, u8, u32, u64);
    let mut inputs: Vec<(Place, Record)> = others
        .iter()
        .map(|m| {
            let h = m.header();
            (
                (m.t_s(), 1, h.sender, 1 + h.seq),
                Record::Delivered(JournaledMessage::new(m)),
            )
        })
        .collect();
    for (i, n) in notices.iter().enumerate().filter(|(_, n)| n.uav != me) {
        let (place, record) = if n.kind == notice::LOST {
            (
                (n.t_s, 0, n.uav, i as u64),
                Record::PeerLost {
                    uav: n.uav,
                    first_invalid_seq: n.first_invalid_seq,
                },
            )
        } else {
            (
                (n.t_s, 1, n.uav, 0),
                Record::PeerBack {
                    uav: n.uav,
                    incarnation: n.incarnation,
                },
            )
        };
        inputs.push((place, record));
    }
    let order = |a: &Place, b: &Place| {
        a.0.total_cmp(&b.0)
            .then(a.1.cmp(&b.1))
            .then(a.2.cmp(&b.2))
            .then(a.3.cmp(&b.3))
    };
    // A notice the checkpoint already holds is not placed again.
    inputs.retain(|(place, record)| {
        matches!(record, Record::Delivered(_)) || after.is_none_or(|a| order(place, &a).is_gt())
    });
    inputs.sort_by(|a, b| order(&a.0, &b.0));
    let mut inputs = inputs.into_iter().peekable();
    let mut evidence: Option<Evidence> = None;
    for msg in &mine {
        let plan = match msg {
            PeerMessage::Evidence(e) => {
                evidence = Some(*e);
                continue;
            }
            PeerMessage::Plan(plan) => plan,
        };
        let t_s = plan.t_s;
        let decision: Place = (t_s, 1, me, 0);
        while let Some((_, record)) = inputs.next_if(|(place, _)| order(place, &decision).is_lt()) {
            records.push(record);
        }
        let sample = match evidence.filter(|e| e.t_s == t_s) {
            Some(e) if e.positive != 0 => sample::POSITIVE,
            Some(_) => sample::NEGATIVE,
            None if decisions == 0 => sample::NONE,
            None => sample::RESUME,
        };
        records.push(Record::Decide {
            seq: 0,
            t_s,
            cell: plan.from_cell,
            sample,
        });
        decisions += 1;
        // What a decision published is journaled after it (as the agent does).
        if let Some(e) = evidence.take() {
            records.push(Record::Published(JournaledMessage::new(
                &PeerMessage::Evidence(e),
            )));
        }
        records.push(Record::Published(JournaledMessage::new(msg)));
    }
    records.extend(inputs.map(|(_, record)| record));
    records
}
