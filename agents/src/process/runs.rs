//! The runs in flight of one agent process: a [`Host`] per slot, and the routing of commands,
//! peer packets and catch-up requests to the host of their run.
//!
//! The orchestrator names a run's slot in its `RUN_START` (and `RESUME`); every other command
//! and every packet names its run, and goes to the slot that holds it. A packet of a run no slot
//! holds yet, but that may start next (at most [`Setup::in_flight`] runs after the newest one
//! started here), is held until that run starts; any other is refused and counted with the
//! next decision of any run.

use std::path::PathBuf;
use std::rc::Rc;

use arson_protocol::PROTOCOL_VERSION;
use arson_protocol::agent_to_agent::{CatchupChunk, CatchupRequest, PeerMessage, PeerPacket};
use arson_protocol::agent_to_orchestrator::{Reply, error, reply};
use arson_protocol::orchestrator_to_agent::{
    Command, MAX_IN_FLIGHT, PriorChunk, RunStart, Setup, command,
};
use arson_protocol::rejection::{KINDS, Rejection, RejectionCounts};
use arson_transport::link::AgentLink;

use super::args::{AgentArgs, MAX_HELD, MAX_PRIOR_CELLS, ProcessError};
use super::host::{Host, Shared};
use crate::agent::Agent;
use crate::config::{AgentConfig, SetupError};
use crate::journal::{Journal, Record, Retention, slot_journal_path};
use crate::prior::PriorMapError;

/// An agent process's state around its hosts.
pub(super) struct Process {
    uav: u32,
    shared: Rc<Shared>,
    journal_dir: Option<PathBuf>,
    retention: Retention,
    /// One per slot: one before the setup, [`Setup::in_flight`] after it.
    hosts: Vec<Host>,
    /// Packets of runs no slot holds yet that may start next.
    held: Vec<PeerPacket>,
    /// The newest run started (or resumed) here.
    newest_run: Option<u32>,
    /// Lost and back notices of runs no slot holds (a restarted process is told them before
    /// its `RESUME`), with their run.
    notices: Vec<(u32, Record)>,
    /// The prior map's pieces received so far, for the setup that announces it.
    pending_prior: Vec<f64>,
    /// Packets refused before any host judged them (of no run in flight), and what of those
    /// was reported.
    stray: RejectionCounts,
    stray_reported: [u64; KINDS],
    /// Runs this UAV is lost in while its process keeps its other runs in flight (`FORGET`),
    /// with the slot that held each: their packets are dropped unheard, as a process gone
    /// would never have read them, until a `RESUME` of the run or a new run in that slot.
    forgotten: Vec<(usize, u32)>,
}

impl Process {
    pub(super) fn new(args: &AgentArgs) -> Self {
        let shared = Rc::new(Shared::new(args.incarnation));
        Self {
            uav: args.uav_id,
            hosts: vec![Host::new(
                args.uav_id,
                0,
                Rc::clone(&shared),
                args.journal_dir.clone(),
            )],
            shared,
            journal_dir: args.journal_dir.clone(),
            retention: if args.journal_all_runs {
                Retention::AllRuns
            } else {
                Retention::LastRun
            },
            held: Vec::new(),
            newest_run: None,
            notices: Vec::new(),
            pending_prior: Vec::new(),
            stray: RejectionCounts::default(),
            stray_reported: [0; KINDS],
            forgotten: Vec::new(),
        }
    }

    fn configured(&self) -> bool {
        self.hosts[0].agent.is_some()
    }

    /// The slot holding run `run`.
    fn host_of(&self, run: u32) -> Option<usize> {
        self.hosts.iter().position(|h| h.run == Some(run))
    }

    /// A reply of `kind` about the process, not one run.
    pub(super) fn reply(&mut self, ports: &impl AgentLink, kind: u32) -> Result<(), ProcessError> {
        let host = &mut self.hosts[0];
        let r = Reply::new(host.header(), kind);
        host.send(ports, &r)
    }

    fn refuse(
        &mut self,
        ports: &impl AgentLink,
        code: u32,
        detail: u64,
    ) -> Result<(), ProcessError> {
        self.hosts[0].refuse(ports, code, detail)
    }

    /// Wakes the orchestrator if a reply went out since it was last woken.
    pub(super) fn wake_if_replied(&self, ports: &impl AgentLink) -> Result<(), ProcessError> {
        if self.shared.replied.replace(false) {
            ports.wake_orchestrator()?;
        }
        Ok(())
    }

    pub(super) fn flush_journals(&mut self) -> Result<(), ProcessError> {
        self.hosts.iter_mut().try_for_each(Host::flush_journal)
    }

    /// Answers a catch-up request from the host of its run (the first host judges and counts
    /// one of no run held here).
    pub(super) fn answer(&mut self, request: &CatchupRequest, chunk: &mut CatchupChunk) {
        let i = self.host_of(request.header.run).unwrap_or(0);
        self.hosts[i].answer(request, chunk);
    }

    /// Whether a packet of run `run`, which no slot holds, may be of a run that starts here
    /// next: runs start in order, at most one per slot ahead of the newest one started here.
    fn may_start(&self, run: u32) -> bool {
        let ahead = self.hosts.len() as u64;
        match self.newest_run {
            None => u64::from(run) < ahead,
            Some(newest) => run > newest && u64::from(run - newest) <= ahead,
        }
    }

    /// Drains the peer topic: each packet to the host of its run (its own packets aside), held
    /// for a run that may start next, or refused. Nothing is drained before a run is under way
    /// (a restarted process takes what it missed from the catch-up).
    pub(super) fn drain(&mut self, ports: &impl AgentLink) -> Result<(), ProcessError> {
        // (Runs this UAV is lost in count: their packets are drained, unheard.)
        if self.hosts.iter().all(|h| h.run.is_none()) && self.forgotten.is_empty() {
            return Ok(());
        }
        let mut batches: Vec<Vec<PeerMessage>> = Vec::new();
        while let Some(packet) = ports.try_peer()? {
            let run = packet.plan.header.run;
            let sender = packet.plan.header.sender;
            match self.host_of(run) {
                Some(_) if sender == self.uav => {}
                Some(i) => {
                    if batches.len() < self.hosts.len() {
                        batches.resize_with(self.hosts.len(), Vec::new);
                    }
                    batches[i].extend(packet.messages());
                }
                // Of a run this UAV is lost in: unheard, not refused.
                None if self.forgotten.iter().any(|&(_, r)| r == run) => {}
                None if self.may_start(run) && self.held.len() < MAX_HELD => {
                    self.held.push(packet);
                }
                None => {
                    // More than any run start can follow, or of no run that can come: refused
                    // and counted like any packet of a wrong run.
                    if self.stray.count(Rejection::Run) {
                        tracing::warn!(
                            uav = self.uav,
                            sender,
                            run,
                            "peer packet of no run in flight refused (further ones are \
                             counted, not logged)"
                        );
                    }
                }
            }
        }
        for (i, batch) in batches.into_iter().enumerate() {
            if !batch.is_empty() {
                self.hosts[i].take_all(batch)?;
            }
        }
        Ok(())
    }

    pub(super) fn handle(
        &mut self,
        ports: &impl AgentLink,
        cmd: &Command,
    ) -> Result<(), ProcessError> {
        if cmd.header.version != PROTOCOL_VERSION {
            tracing::error!(
                uav = self.uav,
                version = cmd.header.version,
                "command of another protocol version"
            );
            return self.refuse(ports, error::VERSION, u64::from(cmd.header.version));
        }
        if !self.configured() {
            self.shared.told_experiment.set(cmd.header.experiment_id);
        }
        match cmd.kind {
            command::SETUP => match ports.take_control(&cmd.header, |c| c.setup)? {
                Some(setup) => self.setup(ports, &setup),
                None => self.refuse(ports, error::NO_CONTROL, u64::from(cmd.kind)),
            },
            command::RUN_START => match ports.take_control(&cmd.header, |c| c.run_start)? {
                Some(start) => self.run_start(ports, &start),
                None => self.refuse(ports, error::NO_CONTROL, u64::from(cmd.kind)),
            },
            command::PEER_LOST | command::PEER_BACK => {
                if !self.configured() {
                    return self.refuse(ports, error::OUT_OF_ORDER, 0);
                }
                match self.host_of(cmd.header.run) {
                    Some(i) => self.hosts[i].notice(cmd),
                    None => {
                        // A restarted agent is told who is lost before it resumes its run.
                        self.notices.push((
                            cmd.header.run,
                            if cmd.kind == command::PEER_LOST {
                                Record::PeerLost {
                                    uav: cmd.peer,
                                    first_invalid_seq: cmd.first_invalid_seq,
                                }
                            } else {
                                Record::PeerBack {
                                    uav: cmd.peer,
                                    incarnation: cmd.peer_incarnation,
                                }
                            },
                        ));
                        Ok(())
                    }
                }
            }
            command::PRIOR => match ports.take_control(&cmd.header, |c| c.prior)? {
                Some(chunk) => self.prior_chunk(ports, &chunk),
                None => self.refuse(ports, error::NO_CONTROL, u64::from(cmd.kind)),
            },
            command::RESUME => self.resume(ports, cmd),
            command::DECIDE => self.decide(ports, cmd),
            command::FORGET => self.forget(ports, cmd),
            other => self.refuse(ports, error::UNKNOWN_COMMAND, u64::from(other)),
        }
    }

    /// Takes the next piece of the prior map (offset 0 starts a new one).
    fn prior_chunk(
        &mut self,
        ports: &impl AgentLink,
        chunk: &PriorChunk,
    ) -> Result<(), ProcessError> {
        if chunk.offset == 0 {
            self.pending_prior.clear();
        }
        let values = chunk.values();
        if chunk.offset as usize != self.pending_prior.len() || values.is_empty() {
            tracing::error!(
                uav = self.uav,
                offset = chunk.offset,
                len = chunk.len,
                "prior map piece out of order"
            );
            self.pending_prior.clear();
            return self.refuse(ports, error::OUT_OF_ORDER, u64::from(chunk.offset));
        }
        if self.pending_prior.len() + values.len() > MAX_PRIOR_CELLS {
            self.pending_prior.clear();
            return self.refuse(ports, error::BAD_SETUP, u64::from(chunk.offset));
        }
        self.pending_prior.extend_from_slice(values);
        self.reply(ports, reply::PRIOR_OK)
    }

    fn setup(&mut self, ports: &impl AgentLink, setup: &Setup) -> Result<(), ProcessError> {
        let pending = std::mem::take(&mut self.pending_prior);
        let config = AgentConfig::from_setup(setup).and_then(|config| {
            if setup.prior_cells == 0 {
                Ok(config)
            } else if pending.len() != setup.prior_cells as usize {
                Err(SetupError::PriorMap(PriorMapError::Length {
                    got: pending.len(),
                    cells: config.grid.cells(),
                }))
            } else {
                config.with_prior_values(pending)
            }
        });
        let slots = setup.in_flight;
        match config {
            Ok(config) if config.uav_id == self.uav && (1..=MAX_IN_FLIGHT).contains(&slots) => {
                let mut hosts = Vec::with_capacity(slots as usize);
                for slot in 0..slots {
                    let mut host = Host::new(
                        self.uav,
                        slot,
                        Rc::clone(&self.shared),
                        self.journal_dir.clone(),
                    );
                    if let Some(dir) = &self.journal_dir {
                        host.journal = Some(Journal::open(
                            &slot_journal_path(dir, self.uav, slot),
                            self.retention,
                        )?);
                    }
                    host.store = vec![Vec::new(); config.agents as usize];
                    host.agent = Some(Agent::new(config.clone()));
                    hosts.push(host);
                }
                self.hosts = hosts;
                self.reply(ports, reply::SETUP_OK)
            }
            Ok(_) => {
                tracing::error!(
                    uav = self.uav,
                    in_flight = slots,
                    "setup refused: another UAV's, or runs in flight not in 1..={MAX_IN_FLIGHT}"
                );
                self.refuse(ports, error::BAD_SETUP, 0)
            }
            Err(e) => {
                tracing::error!(uav = self.uav, "setup refused: {e}");
                let code = match e {
                    SetupError::UnknownPolicy { .. } => error::UNKNOWN_POLICY,
                    _ => error::BAD_SETUP,
                };
                self.refuse(ports, code, 0)
            }
        }
    }

    fn run_start(&mut self, ports: &impl AgentLink, start: &RunStart) -> Result<(), ProcessError> {
        let slot = start.slot as usize;
        if !self.configured() || slot >= self.hosts.len() {
            return self.refuse(ports, error::OUT_OF_ORDER, u64::from(start.slot));
        }
        if let Some(fire) = self.hosts[slot]
            .agent
            .as_ref()
            .and_then(|a| a.fire_off_the_grid(start))
        {
            return self.refuse(ports, error::BAD_RUN_START, u64::from(fire));
        }
        // What is queued goes to the runs it is of first: the others published the last
        // packets of the run this slot held before the orchestrator ended it, and those of the
        // new run (another agent may have taken its first decision before this one read its
        // RUN_START) are held for it.
        self.drain(ports)?;
        let run = start.header.run;
        self.newest_run = Some(self.newest_run.map_or(run, |n| n.max(run)));
        let (early, later): (Vec<PeerPacket>, Vec<PeerPacket>) = std::mem::take(&mut self.held)
            .into_iter()
            .partition(|p| p.plan.header.run == run);
        self.held = later;
        self.forgotten.retain(|&(s, _)| s != slot);
        self.hosts[slot].begin(start, early)
    }

    /// `FORGET`: this UAV is lost in the command's run alone; the slot's state of it goes (its
    /// journal stays, for the `RESUME`), and nothing more of the run is heard. Packets of it
    /// still queued are not drained first: a process killed at this point would not have
    /// read them either. A process started after the UAV was lost in the run (its old one died
    /// holding several runs) holds nothing of it: the run is only marked forgotten in the
    /// slot the command's control names.
    fn forget(&mut self, ports: &impl AgentLink, cmd: &Command) -> Result<(), ProcessError> {
        let run = cmd.header.run;
        let Some(slot) = ports.take_control(&cmd.header, |c| c.run_start.slot)? else {
            return self.refuse(ports, error::NO_CONTROL, u64::from(cmd.kind));
        };
        let slot = slot as usize;
        if !self.configured() || slot >= self.hosts.len() {
            return self.refuse(ports, error::OUT_OF_ORDER, u64::from(run));
        }
        match self.host_of(run) {
            Some(i) if i == slot => self.hosts[i].forget()?,
            // Held in another slot than the orchestrator's: a confused or hostile command.
            Some(_) => return self.refuse(ports, error::OUT_OF_ORDER, u64::from(run)),
            None => {}
        }
        self.notices.retain(|&(r, _)| r != run);
        // Runs start in order: the runs a new process starts next come after the one it is
        // lost in (their packets, sent before their run start is read, are held for them).
        self.newest_run = Some(self.newest_run.map_or(run, |n| n.max(run)));
        // A slot holds one run: one it forgot before has ended.
        self.forgotten.retain(|&(s, _)| s != slot);
        self.forgotten.push((slot, run));
        Ok(())
    }

    fn decide(&mut self, ports: &impl AgentLink, cmd: &Command) -> Result<(), ProcessError> {
        let Some(i) = self.host_of(cmd.header.run).filter(|_| self.configured()) else {
            return self.refuse(ports, error::OUT_OF_ORDER, 0);
        };
        self.hosts[i].before_decision(cmd)?;
        // Everything the other UAVs published before this command is in the queue: drain it.
        self.drain(ports)?;
        let mut stray = [0; KINDS];
        for (k, s) in stray.iter_mut().enumerate() {
            *s = self.stray.counts[k] - self.stray_reported[k];
        }
        self.stray_reported = self.stray.counts;
        let host = &mut self.hosts[i];
        host.rejected.add(&stray);
        host.decide(ports, cmd)
    }

    fn resume(&mut self, ports: &impl AgentLink, cmd: &Command) -> Result<(), ProcessError> {
        if !self.configured() || self.journal_dir.is_none() {
            return self.refuse(ports, error::OUT_OF_ORDER, 0);
        }
        let Some((start, alive, notices)) = ports.take_control(&cmd.header, |c| {
            (c.run_start, c.alive, c.notices().map(<[_]>::to_vec))
        })?
        else {
            return self.refuse(ports, error::NO_CONTROL, u64::from(cmd.kind));
        };
        let slot = start.slot as usize;
        if slot >= self.hosts.len() {
            return self.refuse(ports, error::OUT_OF_ORDER, u64::from(start.slot));
        }
        let run = start.header.run;
        self.newest_run = Some(self.newest_run.map_or(run, |n| n.max(run)));
        if self.forgotten.iter().any(|&(_, r)| r == run) {
            // Taken up again in the same process: what others published of the run while it
            // was lost goes unheard first (the catch-up brings it, as to a new process, which
            // would not have had it queued); the other runs' packets go to their slots.
            self.drain(ports)?;
            self.forgotten.retain(|&(_, r)| r != run);
        }
        let (mine, others): (Vec<_>, Vec<_>) = std::mem::take(&mut self.notices)
            .into_iter()
            .partition(|(r, _)| *r == run);
        self.notices = others;
        let host = &mut self.hosts[slot];
        host.notices = mine.into_iter().map(|(_, n)| n).collect();
        host.resume(ports, cmd, &start, &alive, notices.as_deref())
    }
}
