//! The runs in flight on one fleet: what the fleet knows of each ([`RunSlot`]), the loop's calls
//! for one run ([`IpcFleet`]'s `*_in` methods), and the [`Fleet`] of one run at a time (slot 0,
//! waiting in place for each reply).

use std::collections::VecDeque;
use std::sync::atomic::Ordering;
use std::time::Instant;

use arson_agents::Outbox;
use arson_protocol::agent_to_agent::PeerMessage;
use arson_protocol::agent_to_orchestrator::{Confirmation, Reply, error, reply};
use arson_protocol::orchestrator_to_agent::{Command, Observation, RunStart, command};
use arson_protocol::rejection::KINDS;
use arson_transport::link::OrchestratorLink;

use super::launch_is_spawn;
use super::phase::{Phase, WaitError, expect_kind};
use super::{CHILD_CHECK_PERIOD, INTERRUPTED, IpcError, IpcFleet, NODE_SCAN_PERIOD};
use crate::engine::{Fleet, Outcome, Resume};

impl IpcFleet {
    /// The slot holding run `run`.
    pub(super) fn slot_of(&self, run: u32) -> Option<usize> {
        self.slots.iter().position(|s| s.run == run)
    }

    /// Keeps `r` for the run it is of when that run dispatched its sender a decision (or is
    /// restarting it); whether it was kept.
    pub(super) fn keep_for_its_run(&mut self, r: &Reply) -> bool {
        let sender = r.header.sender as usize;
        let Some(slot) = self.slot_of(r.header.run) else {
            return false;
        };
        let s = &mut self.slots[slot];
        let expected = s.dispatched.get(sender).is_some_and(Option::is_some)
            || s.waiting.is_some_and(|(u, _)| u as usize == sender);
        if expected && matches!(r.kind, reply::DECISION | reply::ERROR | reply::RESUMED) {
            s.early[sender].push_back(*r);
            return true;
        }
        false
    }

    /// Whether some run waiting for a decision can go on: the reply came, or the UAV is dead
    /// or lost in that run.
    pub(super) fn some_run_can_go(&self) -> bool {
        self.slots.iter().enumerate().any(|(slot, s)| {
            s.waiting
                .is_some_and(|(uav, _)| s.has_answer(uav) || !self.holds(slot, uav))
        })
    }

    /// Whether agent `uav`'s process is alive and holds its UAV in the run of `slot` (not lost
    /// there).
    pub(super) fn holds(&self, slot: usize, uav: u32) -> bool {
        self.is_alive(uav) && self.slots.get(slot).is_some_and(|s| !s.lost.contains(&uav))
    }

    /// Queues `cmd` for agent `uav` (sent, with one wake-up per agent, by [`IpcFleet::flush`]).
    pub(super) fn queue(&mut self, uav: u32, cmd: Command) {
        if let Some(q) = self.pending.get_mut(uav as usize) {
            q.push(cmd);
        }
    }

    /// Sends every queued command, each agent's in one batch with one wake-up, then the
    /// queued hints.
    pub(super) fn flush(&mut self) -> Result<(), IpcError> {
        for uav in 0..self.pending.len() {
            if self.pending[uav].is_empty() {
                continue;
            }
            let batch = std::mem::take(&mut self.pending[uav]);
            if self.is_alive(uav as u32) {
                self.ports()?.send_all(uav as u32, &batch)?;
            }
            // The allocation is kept for the next batch.
            self.pending[uav] = batch;
            self.pending[uav].clear();
        }
        for uav in std::mem::take(&mut self.wakes) {
            self.ports()?.wake(uav)?;
        }
        Ok(())
    }

    pub(super) fn begin_run_in(&mut self, slot: usize, start: &RunStart) -> Result<(), IpcError> {
        let s = &mut self.slots[slot];
        s.run = start.header.run;
        s.keep_from_t_s = f64::NEG_INFINITY;
        s.dispatched.fill(None);
        s.early.iter_mut().for_each(VecDeque::clear);
        s.rejected = [0; KINDS];
        s.waiting = None;
        s.lost.clear();
        // Every run starts with all M UAVs: agents lost before come back afresh.
        let before = self.incidents.len();
        self.check_children();
        // A crash found between two runs costs no run a UAV: say so where it is reported.
        let run = start.header.run;
        for incident in &mut self.incidents[before..] {
            incident.detail.push_str(&format!(
                "; found before run {run} started, which has all its UAVs"
            ));
        }
        if let Some(e) = self.take_failure() {
            return Err(e);
        }
        for uav in 0..self.children.len() as u32 {
            if !self.is_alive(uav) {
                self.respawn_retrying(slot, uav, &Phase::Restarting { run })?;
            }
        }
        self.slots[slot].noticed.clear();
        let mut start = *start;
        start.slot = slot as u32;
        for uav in 0..self.children.len() as u32 {
            self.send_with_control_in(slot, uav, command::RUN_START, |c| c.run_start = start)?;
        }
        Ok(())
    }

    pub(super) fn prepare_in(&mut self, slot: usize, uav: u32) -> Result<(), IpcError> {
        let idle = self.is_alive(uav)
            && self.slots[slot].dispatched.get(uav as usize) == Some(&None)
            && self.pending.get(uav as usize).is_some_and(Vec::is_empty);
        if self.options.prewake.is_some() && idle && !self.wakes.contains(&uav) {
            self.wakes.push(uav);
        }
        Ok(())
    }

    pub(super) fn dispatch_in(
        &mut self,
        slot: usize,
        uav: u32,
        obs: &Observation,
        expected: u64,
    ) -> Result<Outcome, IpcError> {
        // Once per decision, so a Ctrl-C is noticed even when no wait ever runs out.
        if INTERRUPTED.load(Ordering::Relaxed) {
            return Err(IpcError::Interrupted);
        }
        if self.last_check.elapsed() >= CHILD_CHECK_PERIOD {
            self.check_children();
            if let Some(e) = self.take_failure() {
                return Err(e);
            }
            if self.last_scan.elapsed() >= NODE_SCAN_PERIOD {
                self.last_scan = Instant::now();
                self.clean("dead processes left", false);
            }
        }
        if !self.holds(slot, uav) {
            // Found dead just now: the loop hears of it as a loss at this decision.
            self.slots[slot].noticed.retain(|&u| u != uav);
            return Ok(Outcome::Lost);
        }
        let mut cmd = Command::new(self.header_in(slot), command::DECIDE);
        cmd.observation = *obs;
        cmd.expected_messages = expected;
        cmd.keep_from_t_s = self.slots[slot].keep_from_t_s;
        self.queue(uav, cmd);
        self.slots[slot].dispatched[uav as usize] = Some(obs.t_s);
        Ok(Outcome::Done)
    }

    pub(super) fn keep_from_in(&mut self, slot: usize, t_s: f64) {
        // A launched or hand-started agent may come back on a host without its journal (and
        // so without its checkpoints): it rebuilds the run from the start out of what the
        // others hold, so they keep all of the run.
        if launch_is_spawn(&self.options) {
            self.slots[slot].keep_from_t_s = t_s;
        }
    }

    /// The decision `uav` was dispatched for in `slot`, if its answer is there (or it died):
    /// `None` while it is still to come. Never waits.
    pub(super) fn take_decision(
        &mut self,
        slot: usize,
        uav: u32,
        out: &mut Outbox,
    ) -> Result<Option<Outcome>, IpcError> {
        let Some(t_s) = self.slots[slot].dispatched[uav as usize] else {
            return Err(IpcError::Protocol {
                uav,
                message: "a decision was taken that was never asked for".into(),
            });
        };
        let alive = self.holds(slot, uav);
        let s = &mut self.slots[slot];
        if !s.has_answer(uav) {
            if alive {
                if s.waiting.is_none() {
                    s.waiting = Some((uav, Instant::now()));
                }
                return Ok(None);
            }
            s.dispatched[uav as usize] = None;
            s.waiting = None;
            s.noticed.retain(|&u| u != uav);
            s.early[uav as usize].clear();
            out.confirmations.clear();
            return Ok(Some(Outcome::Lost));
        }
        s.dispatched[uav as usize] = None;
        s.waiting = None;
        out.confirmations.clear();
        // Formatted only if something goes wrong: the critical path allocates nothing.
        let during = Phase::Deciding { t_s, run: s.run };
        let last = loop {
            let Some(r) = s.early[uav as usize].pop_front() else {
                return Err(IpcError::Protocol {
                    uav,
                    message: "a decision's replies ended before its last".into(),
                });
            };
            expect_kind(&r, reply::DECISION, &during)?;
            out.confirmations
                .extend(r.confirmed().iter().map(|&cell| Confirmation {
                    header: r.header,
                    t_s,
                    cell,
                    reserved: 0,
                }));
            if r.more == 0 {
                break r;
            }
        };
        let packet = last.packet;
        if packet.plan.header.sender != uav
            || packet.plan.len == 0
            || packet.plan.cells[0] != last.next_cell
        {
            return Err(IpcError::Protocol {
                uav,
                message: "its plan and its reply disagree".into(),
            });
        }
        for (total, n) in s.rejected.iter_mut().zip(&last.rejected) {
            *total += n;
        }
        out.posterior = (!last.posterior.is_nan()).then_some(last.posterior);
        out.belief_digest = last.belief_digest;
        out.evidence = (packet.has_evidence == 1).then_some(packet.evidence);
        out.plan = packet.plan;
        Ok(Some(Outcome::Done))
    }

    /// [`IpcFleet::take_decision`], waiting for the answer (one run at a time).
    fn collect_waiting(
        &mut self,
        slot: usize,
        uav: u32,
        out: &mut Outbox,
    ) -> Result<Outcome, IpcError> {
        loop {
            if let Some(outcome) = self.take_decision(slot, uav, out)? {
                return Ok(outcome);
            }
            let t_s = self.slots[slot].dispatched[uav as usize].unwrap_or(0.0);
            let during = Phase::Deciding {
                t_s,
                run: self.slots[slot].run,
            };
            match self.next_reply(Some(uav), &during) {
                Ok(r) => {
                    if !self.keep_for_its_run(&r) {
                        self.out_of_turn(&r);
                    }
                }
                // take_decision finds it dead.
                Err(WaitError::Died) => {}
                Err(WaitError::Failed(e)) => return Err(e),
            }
        }
    }

    /// A scheduled loss of `uav` in the run of `slot`. When the agents hold one run at a time
    /// (`--in-flight 1`), its process is killed. With more slots the process holds the UAV in
    /// the other runs too: it is told to drop this run alone (`FORGET`), and hears nothing more
    /// of it, as if killed, until [`IpcFleet::restart_in`] takes it up again from its journal;
    /// the other runs never see a loss.
    pub(super) fn kill_in(&mut self, slot: usize, uav: u32) -> Result<(), IpcError> {
        if self.slots.len() > 1 && self.is_alive(uav) {
            let run = self.slots[slot].run;
            tracing::info!(uav, run, "losing the UAV in its run (scheduled fault)");
            // What was queued for it in this run would have died with a process.
            self.pending[uav as usize].retain(|c| c.header.run != run);
            self.forget_in(slot, uav)?;
            // Losses fall between batches (`engine::drive_run`): no decision of it is
            // outstanding in this run, so nothing dispatched or read early is left to drop.
            let s = &mut self.slots[slot];
            if !s.lost.contains(&uav) {
                s.lost.push(uav);
            }
            s.noticed.retain(|&u| u != uav);
            return Ok(());
        }
        if let Some(mut child) = self.children[uav as usize].take() {
            tracing::info!(uav, pid = child.id(), "killing the agent (scheduled fault)");
            self.stop(uav, &mut child);
            self.clean("a killed agent left", false);
            self.pending[uav as usize].clear();
            // The other runs in flight lose it too, as to a kill from outside.
            self.notice_everywhere(uav);
        }
        // This run's loop made the loss: it needs no telling.
        self.slots[slot].noticed.retain(|&u| u != uav);
        Ok(())
    }

    /// Tells agent `uav` it is lost in the run of `slot` alone (`FORGET`, its control naming
    /// the slot).
    pub(super) fn forget_in(&mut self, slot: usize, uav: u32) -> Result<(), IpcError> {
        self.send_with_control_in(slot, uav, command::FORGET, |c| {
            c.run_start.slot = slot as u32;
        })
    }

    pub(super) fn peer_lost_in(
        &mut self,
        slot: usize,
        lost: u32,
        first_invalid_seq: u64,
    ) -> Result<(), IpcError> {
        let mut cmd = Command::new(self.header_in(slot), command::PEER_LOST);
        cmd.peer = lost;
        cmd.first_invalid_seq = first_invalid_seq;
        self.broadcast(cmd, lost);
        Ok(())
    }

    pub(super) fn restart_in(
        &mut self,
        slot: usize,
        uav: u32,
        resume: &Resume,
    ) -> Result<Outcome, IpcError> {
        let run = self.slots[slot].run;
        let during = Phase::Restarting { run };
        // Lost in this run alone, its process still up (runs in flight): no new process.
        let in_place = self.slots[slot].lost.contains(&uav) && self.is_alive(uav);
        self.slots[slot].lost.retain(|&u| u != uav);
        let respawned = if in_place {
            Ok(())
        } else {
            self.respawn(slot, uav, &during)
        };
        let restarted = respawned.and_then(|()| {
            // Who is lost, and which of their messages count, before it takes up the run.
            for &(peer, first_invalid_seq) in &resume.lost {
                let mut cmd = Command::new(self.header_in(slot), command::PEER_LOST);
                cmd.peer = peer;
                cmd.first_invalid_seq = first_invalid_seq;
                self.queue(uav, cmd);
            }
            let header = self.header_in(slot);
            let mut start = resume.start;
            start.slot = slot as u32;
            self.ports()?.send_control(uav, header, |c| {
                c.run_start = start;
                c.alive = resume.alive;
                if resume.notices.len() <= c.notices.len() {
                    c.n_notices = resume.notices.len() as u32;
                    c.notices[..resume.notices.len()].copy_from_slice(&resume.notices);
                } else {
                    c.n_notices = u32::MAX;
                }
            })?;
            let mut cmd = Command::new(header, command::RESUME);
            cmd.completed_decisions = resume.completed_decisions;
            self.queue(uav, cmd);
            self.slots[slot].waiting = Some((uav, Instant::now()));
            let r = self.await_one(slot, uav, reply::RESUMED, &during);
            self.slots[slot].waiting = None;
            r
        });
        match restarted {
            Ok(r) => {
                tracing::info!(uav, caught_up = r.detail, "agent restarted");
                Ok(Outcome::Done)
            }
            Err(WaitError::Died) => {
                self.slots[slot].noticed.retain(|&u| u != uav);
                Ok(Outcome::Lost)
            }
            // A peer it was catching up from died meanwhile: try again later, when that peer is
            // known lost and its messages are asked of another.
            Err(WaitError::Failed(IpcError::Refused { code, .. }))
                if code == error::RESUME_FAILED
                    && (self.check_children()
                        || self.slots[slot].noticed.iter().any(|&u| u != uav)) =>
            {
                tracing::warn!(uav, "a peer died during the catch-up: restart put off");
                self.kill_in(slot, uav)?;
                Ok(Outcome::Lost)
            }
            Err(WaitError::Failed(e)) => Err(e),
        }
    }

    pub(super) fn peer_back_in(
        &mut self,
        slot: usize,
        uav: u32,
        incarnation: u32,
    ) -> Result<(), IpcError> {
        let mut cmd = Command::new(self.header_in(slot), command::PEER_BACK);
        cmd.peer = uav;
        cmd.peer_incarnation = incarnation;
        self.broadcast(cmd, uav);
        Ok(())
    }

    pub(super) fn take_lost_in(&mut self, slot: usize) -> Vec<u32> {
        let mut lost = std::mem::take(&mut self.slots[slot].noticed);
        lost.sort_unstable();
        lost.dedup();
        lost
    }

    /// What the agents refused in this run's decisions since the last call, with what the
    /// fleet itself refused since any run last asked.
    pub(super) fn take_rejected_in(&mut self, slot: usize) -> [u64; KINDS] {
        let mut delta = std::mem::take(&mut self.slots[slot].rejected);
        for (i, d) in delta.iter_mut().enumerate() {
            *d += self.rejected.counts[i] - self.reported[i];
        }
        self.reported = self.rejected.counts;
        delta
    }
}

/// One run at a time: slot 0, each reply waited for in place.
impl Fleet for IpcFleet {
    type Error = IpcError;

    fn begin_run(&mut self, start: &RunStart) -> Result<(), IpcError> {
        self.begin_run_in(0, start)
    }

    fn broadcast(&mut self, _msg: &PeerMessage) -> Result<(), IpcError> {
        // The sender published it on the peer topic itself; every radio hears it there.
        Ok(())
    }

    fn prepare(&mut self, uav: u32) -> Result<(), IpcError> {
        self.prepare_in(0, uav)
    }

    fn dispatch(
        &mut self,
        uav: u32,
        obs: &Observation,
        expected: u64,
    ) -> Result<Outcome, IpcError> {
        self.dispatch_in(0, uav, obs, expected)
    }

    fn keep_from(&mut self, t_s: f64) {
        self.keep_from_in(0, t_s);
    }

    async fn collect(&mut self, uav: u32, out: &mut Outbox) -> Result<Outcome, IpcError> {
        self.collect_waiting(0, uav, out)
    }

    fn kill(&mut self, uav: u32) -> Result<(), IpcError> {
        self.kill_in(0, uav)
    }

    fn peer_lost(&mut self, lost: u32, first_invalid_seq: u64) -> Result<(), IpcError> {
        self.peer_lost_in(0, lost, first_invalid_seq)
    }

    async fn restart(&mut self, uav: u32, resume: &Resume) -> Result<Outcome, IpcError> {
        self.restart_in(0, uav, resume)
    }

    fn peer_back(&mut self, uav: u32, incarnation: u32) -> Result<(), IpcError> {
        self.peer_back_in(0, uav, incarnation)
    }

    fn incarnation(&self, uav: u32) -> u32 {
        self.told_incarnation(uav).unwrap_or(0)
    }

    fn take_lost(&mut self) -> Vec<u32> {
        self.take_lost_in(0)
    }

    fn take_rejected(&mut self) -> [u64; KINDS] {
        self.take_rejected_in(0)
    }
}
