//! Replies: how the orchestrator waits for them, and the checks every reply passes before use
//! (methods of [`IpcFleet`]; the phases and wait errors they report are in `phase.rs`).

use std::collections::VecDeque;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use arson_protocol::MAX_PLAN_LEN;
use arson_protocol::PROTOCOL_VERSION;
use arson_protocol::agent_to_orchestrator::{Reply, reply};
use arson_protocol::rejection::Rejection;
use arson_transport::link::OrchestratorLink;

use super::phase::{Phase, WaitError, expect_kind};
use super::{INTERRUPTED, IpcError, IpcFleet};

impl IpcFleet {
    /// Checks `r` before it is used; a refused reply is counted (and logged the first time of
    /// its kind).
    fn accept(&mut self, r: &Reply) -> bool {
        let m = self.children.len() as u32;
        let h = &r.header;
        let verdict = if h.version != PROTOCOL_VERSION {
            Err(Rejection::Version)
        } else if h.sender >= m {
            Err(Rejection::Uav)
        } else if let Some(current) = self.told_incarnation(h.sender)
            && h.incarnation != current
        {
            // An earlier process of that UAV (a reply it left unread, or a replay of one) comes
            // before the current one in the UAV's order; a later one does not exist.
            Err(if h.incarnation < current {
                Rejection::OutOfOrder
            } else {
                Rejection::Uav
            })
        } else if r.kind != reply::READY
            && (h.experiment_id != self.experiment_id
                || (matches!(r.kind, reply::DECISION | reply::RESUMED)
                    && self.slot_of(h.run).is_none()))
        {
            Err(Rejection::Run)
        } else {
            match self.last_reply_seq[h.sender as usize] {
                Some(last) if h.seq == last => Err(Rejection::Duplicate),
                Some(last) if h.seq < last => Err(Rejection::OutOfOrder),
                _ if r.kind == reply::DECISION => self.check_decision(r),
                _ => Ok(()),
            }
        };
        match verdict {
            Ok(()) => {
                self.last_reply_seq[h.sender as usize] = Some(h.seq);
                true
            }
            Err(kind) => {
                if self.rejected.count(kind) {
                    tracing::warn!(
                        sender = h.sender,
                        "reply refused: {kind} (further ones of this kind are counted, not logged)"
                    );
                }
                false
            }
        }
    }

    /// The cells and the plan a decision reply carries must fit the grid.
    fn check_decision(&self, r: &Reply) -> Result<(), Rejection> {
        let plan = &r.packet.plan;
        if plan.len as usize > MAX_PLAN_LEN || r.n_confirmed as usize > r.confirmed.len() {
            return Err(Rejection::PlanLength);
        }
        let inside = |c: &u32| *c < self.cells;
        let evidence_ok = r.packet.has_evidence == 0 || inside(&r.packet.evidence.cell);
        if !inside(&r.next_cell)
            || !evidence_ok
            || !plan.cells().iter().all(inside)
            || !r.confirmed().iter().all(inside)
        {
            return Err(Rejection::Cell);
        }
        Ok(())
    }

    /// The next valid reply, if one is queued. Replies are read in batches and taken in
    /// (sender, sequence number) order: a batch holds everything sent before it was read, so a
    /// republished copy (which comes after its original) cannot overtake an earlier reply of the
    /// same agent and make it look out of order.
    pub(super) fn try_reply(&mut self) -> Result<Option<Reply>, IpcError> {
        loop {
            if self.inbox.is_empty() {
                while let Some(r) = self.ports()?.try_reply()? {
                    self.inbox.push_back(r);
                }
                if self.inbox.len() > 1 {
                    self.inbox
                        .make_contiguous()
                        .sort_by_key(|r| (r.header.sender, r.header.seq));
                }
            }
            let Some(r) = self.inbox.pop_front() else {
                return Ok(None);
            };
            if self.accept(&r) {
                return Ok(Some(r));
            }
        }
    }

    /// The next valid reply, polling for the spin time, then sleeping on the event in short
    /// steps that check the agents and the interrupt flag, never longer than the timeout.
    /// `Died` when `waiting_for` (if any) dies first.
    pub(super) fn next_reply(
        &mut self,
        waiting_for: Option<u32>,
        during: &Phase,
    ) -> Result<Reply, WaitError> {
        // Nothing is awaited that was not sent.
        self.flush()?;
        let start = Instant::now();
        loop {
            if let Some(r) = self.try_reply()? {
                return Ok(r);
            }
            if start.elapsed() >= self.options.orchestrator_spin {
                break;
            }
            std::hint::spin_loop();
        }
        // Children and the interrupt flag are checked only when a wait ended without a reply,
        // so the cost of watching M processes stays off the critical path.
        const STEP: Duration = Duration::from_millis(20);
        loop {
            let elapsed = start.elapsed();
            self.ports()?
                .wait(STEP.min(self.options.timeout.saturating_sub(elapsed)))?;
            if let Some(r) = self.try_reply()? {
                return Ok(r);
            }
            if INTERRUPTED.load(Ordering::SeqCst) {
                return Err(IpcError::Interrupted.into());
            }
            let died = self.check_children();
            if let Some(e) = self.take_failure() {
                return Err(WaitError::Failed(e));
            }
            if died {
                // A reply sent just before the death still counts.
                if let Some(r) = self.try_reply()? {
                    return Ok(r);
                }
            }
            // Whenever it was noticed: a dead agent will not answer.
            let dead = match waiting_for {
                Some(uav) => !self.is_alive(uav),
                None => self.children.iter().any(Option::is_none),
            };
            if dead {
                return Err(WaitError::Died);
            }
            if start.elapsed() >= self.options.timeout {
                // A UAV that hangs is lost, not the end of the experiment; a fleet that does
                // not start is.
                if let Some(uav) = waiting_for {
                    self.lose_hung(uav, during);
                    return Err(WaitError::Died);
                }
                return Err(IpcError::Timeout {
                    uavs: Vec::new(),
                    timeout: self.options.timeout,
                    during: during.to_string(),
                }
                .into());
            }
        }
    }

    /// Waits for a reply of `kind` from every agent.
    pub(super) fn await_all(&mut self, kind: u32, during: &Phase) -> Result<(), WaitError> {
        let m = self.children.len();
        let mut seen = vec![false; m];
        let mut missing = m;
        while missing > 0 {
            let r = match self.next_reply(None, during) {
                Ok(r) => r,
                // Name the ones that did not answer.
                Err(WaitError::Failed(IpcError::Timeout {
                    timeout, during, ..
                })) => {
                    let uavs = (0..m as u32).filter(|&u| !seen[u as usize]).collect();
                    return Err(IpcError::Timeout {
                        uavs,
                        timeout,
                        during,
                    }
                    .into());
                }
                Err(e) => return Err(e),
            };
            let uav = r.header.sender;
            expect_kind(&r, kind, during)?;
            match seen.get_mut(uav as usize) {
                Some(s) if !*s => {
                    *s = true;
                    missing -= 1;
                }
                _ => {
                    return Err(IpcError::Protocol {
                        uav,
                        message: format!("a second reply {during}"),
                    }
                    .into());
                }
            }
        }
        Ok(())
    }

    /// Waits for a reply of `kind` from `uav` in the run of `slot`. A valid reply of another
    /// run's or agent's decision (several decide at once) is kept for its turn; any other is out
    /// of turn (counted as a wrong UAV id).
    pub(super) fn await_one(
        &mut self,
        slot: usize,
        uav: u32,
        kind: u32,
        during: &Phase,
    ) -> Result<Reply, WaitError> {
        loop {
            if let Some(r) = self.slots[slot]
                .early
                .get_mut(uav as usize)
                .and_then(VecDeque::pop_front)
            {
                expect_kind(&r, kind, during)?;
                return Ok(r);
            }
            let r = self.next_reply(Some(uav), during)?;
            if self.keep_for_its_run(&r) {
                continue;
            }
            if r.header.sender != uav {
                self.out_of_turn(&r);
                continue;
            }
            expect_kind(&r, kind, during)?;
            return Ok(r);
        }
    }

    /// Counts a reply nobody waits for (as a wrong UAV id).
    pub(super) fn out_of_turn(&mut self, r: &Reply) {
        if self.rejected.count(Rejection::Uav) {
            tracing::warn!(
                sender = r.header.sender,
                "reply out of turn refused (further ones are counted, not logged)"
            );
        }
    }
}
