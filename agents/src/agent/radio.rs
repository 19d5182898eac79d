//! The agent's radio (MODEL section 7): which held messages the channel has delivered to this UAV
//! by a decision, judged from its own track of decisions, and when its own messages leave its
//! send queue.

use arson_protocol::agent_to_agent::{DROPPED_AT_SENDER, PeerMessage};
use arson_protocol::channel::{Release, Transmission, delivery_time};

use super::Agent;

impl Agent {
    /// Where this UAV was when UAV `sender` sent at `t_s`: the cell of its last decision before
    /// that event (events are ordered by time, then UAV id); the start cell before any. Only
    /// under a finite radio range (the track is not kept otherwise).
    pub(super) fn cell_at(&self, t_s: f64, sender: u32) -> u32 {
        let me = self.config.uav_id;
        let n = self
            .track
            .partition_point(|&(t, _)| t < t_s || (t == t_s && me < sender));
        n.checked_sub(1).map_or(0, |i| self.track[i].1)
    }

    /// Forgets the part of the track no message can be judged against any more, once it is
    /// more than half of it (so the cost per decision stays constant). A message is judged
    /// against the last decision of this UAV before it was sent. Those held are protected by
    /// their send times; one not yet heard was sent after this UAV's last decision, or within
    /// the clock's lookahead before it (at most the latency: a decision taken in the same
    /// batch); after a restart, the replay rebuilds the track the same way.
    pub(super) fn prune_track(&mut self, t_s: f64) {
        const AT_LEAST: usize = 64;
        if self.track.len() < AT_LEAST {
            return;
        }
        let oldest_held = self
            .held
            .iter()
            .map(PeerMessage::t_s)
            .fold(f64::INFINITY, f64::min);
        let horizon = oldest_held.min(t_s - self.config.channel.latency_s);
        // Kept: the last decision before the horizon, and every one after it.
        let keep_from = self
            .track
            .partition_point(|&(t, _)| t < horizon)
            .saturating_sub(1);
        if keep_from > self.track.len() / 2 {
            self.track.drain(..keep_from);
        }
    }

    /// What the channel does with held message `msg` as of this UAV's decision at `t_s`:
    /// `None` while it cannot be judged yet (sent at or after this decision in event order),
    /// `Some(None)` when it is dropped, `Some(Some(t))` when it is delivered at `t`.
    pub(super) fn reception(&self, msg: &PeerMessage, t_s: f64) -> Option<Option<f64>> {
        let h = msg.header();
        let me = self.config.uav_id;
        let t_sent = msg.t_s();
        if !(t_sent < t_s || (t_sent == t_s && h.sender < me)) {
            return None;
        }
        let released = msg.released_t_s();
        if released == DROPPED_AT_SENDER || released.is_nan() {
            return Some(None);
        }
        let channel = &self.config.channel;
        let distance_m = if channel.range_m.is_finite() {
            let grid = &self.config.grid;
            let here = self.cell_at(t_sent, h.sender);
            (grid.centre_m(here) - grid.centre_m(msg.from_cell())).norm()
        } else {
            0.0
        };
        Some(delivery_time(
            channel,
            &Transmission {
                run_seed: self.run_seed,
                sender: h.sender,
                seq: h.seq,
                receiver: me,
                distance_m,
                t_send_s: released,
            },
        ))
    }

    /// How many held messages the channel has delivered by this UAV's decision at `t_s`: the
    /// decision applies exactly these.
    pub fn due_messages(&self, t_s: f64) -> u64 {
        self.held
            .iter()
            .filter(|m| matches!(self.reception(m, t_s), Some(Some(t)) if t <= t_s))
            .count() as u64
    }

    /// Judges every held message as of the decision at `t_s`, into the scratch: `order`, the
    /// delivered ones as `(t_s, sender, seq, index)` in send order (confirmation is
    /// path-dependent, so evidence is applied in send order whatever order the transport handed it
    /// in; small keys are sorted, not messages), and `settled`, per held message, whether it is
    /// applied or dropped now. Changes nothing else.
    pub(super) fn judge(&mut self, t_s: f64) {
        let mut order = std::mem::take(&mut self.order);
        let mut settled = std::mem::take(&mut self.settled);
        order.clear();
        settled.clear();
        for (i, m) in self.held.iter().enumerate() {
            let judged = self.reception(m, t_s);
            let delivered = matches!(judged, Some(Some(t)) if t <= t_s);
            settled.push(delivered || judged == Some(None));
            if delivered {
                let h = m.header();
                order.push((m.t_s(), h.sender, h.seq, i));
            }
        }
        order.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
        self.order = order;
        self.settled = settled;
    }

    /// When a message made now, at `t_s`, leaves this UAV (only one UAV: nobody hears it).
    pub(super) fn release(&mut self, t_s: f64) -> f64 {
        if self.config.agents == 1 {
            return t_s;
        }
        match self.send_queue.release(&self.config.channel, t_s) {
            Release::At(t) => t,
            Release::Dropped => DROPPED_AT_SENDER,
        }
    }
}
