//! The channel between UAVs (MODEL section 7): one pure function decides, per message and receiver,
//! whether and when a message is delivered.
//!
//! Each receiving agent applies [`delivery_time`] to every message it hears (its radio), and the
//! orchestrator applies it to the same arguments to count what was delivered, so the channel can
//! never make two engines, or an agent and the orchestrator, disagree. The random drop decision of
//! a message is keyed by `(run seed, sender, sequence number, receiver)`, so one link's traffic
//! never shifts another link's draws. A sender's bandwidth limit is its [`SendQueue`], kept by the
//! sending agent, which stamps each message with the time it leaves the queue.

use std::collections::VecDeque;

use bytemuck::{Pod, Zeroable};

use crate::keys::{Purpose, derive, unit_f64};
use crate::params::{ParamError, probability, whole};

/// Most messages a sender's queue holds ([`ChannelParams::queue_len`]).
pub const MAX_QUEUE_LEN: u32 = 1_000_000;

/// Limits of the radio link between UAVs (`--drop`, `--range-m`, `--latency-s`, `--bandwidth`,
/// `--bandwidth-queue`).
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
#[repr(C)]
pub struct ChannelParams {
    /// Probability that a message is lost on its way to one receiver, in `[0, 1]`. Default 0.
    pub drop_p: f64,
    /// Radio range, metres: a message is delivered only if the sender-receiver distance at send
    /// time is below it (so a range of 0 delivers nothing, as issue 6's contract wants: M
    /// independent UAVs). Default unlimited.
    pub range_m: f64,
    /// Delay between sending and delivery, seconds of simulation time. Default 0.
    pub latency_s: f64,
    /// Messages one UAV can send per second of simulation time, `> 0`; default unlimited
    /// (`f64::INFINITY`). What is over the budget waits in the sender's [`SendQueue`].
    pub bandwidth_per_s: f64,
    /// Messages that can wait in a sender's queue, `>= 1`; the one that finds it full is dropped
    /// at the sender, at most [`MAX_QUEUE_LEN`]. Default 64. (Only used with a finite
    /// bandwidth.)
    pub queue_len: u32,
    /// Zero: keeps the group free of padding bytes.
    pub reserved: u32,
}

impl ChannelParams {
    /// The thesis's channel: every message reaches every UAV at once.
    pub const PERFECT: ChannelParams = ChannelParams {
        drop_p: 0.0,
        range_m: f64::INFINITY,
        latency_s: 0.0,
        bandwidth_per_s: f64::INFINITY,
        queue_len: 64,
        reserved: 0,
    };

    /// A drop probability in `[0, 1]`, a range `>= 0` (infinite: unlimited), a latency finite
    /// and `>= 0`, a bandwidth `> 0` (infinite: unlimited) and a queue of 1 to
    /// [`MAX_QUEUE_LEN`] messages.
    pub fn check(&self) -> Result<(), ParamError> {
        let refuse = |option, value: f64, allowed: &str| ParamError {
            option,
            value: value.to_string(),
            allowed: allowed.to_string(),
        };
        probability("drop", self.drop_p)?;
        if self.range_m.is_nan() || self.range_m < 0.0 {
            return Err(refuse(
                "range-m",
                self.range_m,
                "a distance >= 0 in metres (unset: unlimited)",
            ));
        }
        if !(self.latency_s.is_finite() && self.latency_s >= 0.0) {
            return Err(refuse(
                "latency-s",
                self.latency_s,
                "a finite duration >= 0",
            ));
        }
        if self.bandwidth_per_s.is_nan() || self.bandwidth_per_s <= 0.0 {
            return Err(refuse(
                "bandwidth",
                self.bandwidth_per_s,
                "a positive number of messages per second (unset: unlimited)",
            ));
        }
        whole("bandwidth-queue", self.queue_len, MAX_QUEUE_LEN)
    }

    /// Whether this is the perfect channel.
    #[inline]
    pub fn is_perfect(&self) -> bool {
        self.drop_p == 0.0
            && self.range_m == f64::INFINITY
            && self.latency_s == 0.0
            && self.bandwidth_per_s == f64::INFINITY
    }
}

impl Default for ChannelParams {
    fn default() -> Self {
        Self::PERFECT
    }
}

/// One message on its way from `sender` to `receiver`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transmission {
    /// Seed of the run.
    pub run_seed: u64,
    /// Sending UAV.
    pub sender: u32,
    /// Sender's sequence number of the message.
    pub seq: u64,
    /// Receiving UAV.
    pub receiver: u32,
    /// Sender-receiver distance at send time, metres.
    pub distance_m: f64,
    /// Send time, seconds.
    pub t_send_s: f64,
}

/// When `tx` is delivered, in seconds of simulation time, or `None` when it is lost.
#[inline]
pub fn delivery_time(params: &ChannelParams, tx: &Transmission) -> Option<f64> {
    if tx.distance_m >= params.range_m || tx.distance_m.is_nan() {
        return None;
    }
    if params.drop_p > 0.0 {
        let draw = unit_f64(derive(
            tx.run_seed,
            Purpose::Channel,
            &[u64::from(tx.sender), tx.seq, u64::from(tx.receiver)],
        ));
        if draw < params.drop_p {
            return None;
        }
    }
    Some(tx.t_send_s + params.latency_s)
}

/// One sender's queue under a bandwidth limit: message `k` leaves `1 / bandwidth` seconds after
/// message `k - 1`, and never before it was made.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SendQueue {
    /// Release times of the messages still waiting, oldest first.
    waiting: VecDeque<f64>,
    /// Release time of the last message, seconds (`None` before the first).
    last_release_s: Option<f64>,
}

/// What the queue did with one message.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Release {
    /// It leaves at this time, seconds (the time it was made when the budget allows).
    At(f64),
    /// The queue was full: dropped at the sender.
    Dropped,
}

impl SendQueue {
    /// Empties the queue (a new run).
    pub fn clear(&mut self) {
        self.waiting.clear();
        self.last_release_s = None;
    }

    /// When a message made at `t_s` leaves the sender. Calls come in time order.
    #[inline]
    pub fn release(&mut self, params: &ChannelParams, t_s: f64) -> Release {
        if params.bandwidth_per_s == f64::INFINITY {
            return Release::At(t_s);
        }
        while self.waiting.front().is_some_and(|&t| t <= t_s) {
            self.waiting.pop_front();
        }
        if self.waiting.len() >= params.queue_len as usize {
            return Release::Dropped;
        }
        let t_release = self
            .last_release_s
            .map_or(t_s, |last| t_s.max(last + 1.0 / params.bandwidth_per_s));
        self.last_release_s = Some(t_release);
        if t_release > t_s {
            self.waiting.push_back(t_release);
        }
        Release::At(t_release)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_links_draws_are_its_own() {
        let p = ChannelParams {
            drop_p: 0.5,
            ..ChannelParams::PERFECT
        };
        // The draw of one link and message depends on nothing else: not on the send time, the
        // distance or any other link's traffic.
        let moved = |seq, receiver| Transmission {
            t_send_s: 99.0,
            distance_m: 3.0,
            ..tx(seq, receiver)
        };
        for seq in 0..200 {
            assert_eq!(
                delivery_time(&p, &tx(seq, 2)).is_some(),
                delivery_time(&p, &moved(seq, 2)).is_some()
            );
        }
        // Two receivers of one message are dropped independently: both about a quarter of the time.
        let both = (0..10_000)
            .filter(|&s| {
                delivery_time(&p, &tx(s, 2)).is_none() && delivery_time(&p, &tx(s, 3)).is_none()
            })
            .count();
        assert!((2_200..2_800).contains(&both), "{both}");
    }

    #[test]
    fn send_queue_spaces_messages_and_drops_when_full() {
        let p = ChannelParams {
            bandwidth_per_s: 2.0,
            queue_len: 2,
            ..ChannelParams::PERFECT
        };
        let mut q = SendQueue::default();
        assert_eq!(q.release(&p, 1.0), Release::At(1.0));
        assert_eq!(q.release(&p, 1.0), Release::At(1.5));
        assert_eq!(q.release(&p, 1.0), Release::At(2.0));
        // Two wait (1.5, 2.0): the queue is full.
        assert_eq!(q.release(&p, 1.0), Release::Dropped);
        // At 1.5 the first has left: room for one, after the last release.
        assert_eq!(q.release(&p, 1.5), Release::At(2.5));
        // Long after, at once again.
        assert_eq!(q.release(&p, 10.0), Release::At(10.0));
        let mut unlimited = SendQueue::default();
        for _ in 0..1000 {
            assert_eq!(
                unlimited.release(&ChannelParams::PERFECT, 3.0),
                Release::At(3.0)
            );
        }
    }

    fn tx(seq: u64, receiver: u32) -> Transmission {
        Transmission {
            run_seed: 9,
            sender: 1,
            seq,
            receiver,
            distance_m: 50.0,
            t_send_s: 10.0,
        }
    }

    #[test]
    fn perfect_channel_delivers_at_send_time() {
        assert_eq!(
            delivery_time(&ChannelParams::PERFECT, &tx(0, 2)),
            Some(10.0)
        );
    }

    #[test]
    fn range_latency_and_drop_apply() {
        let p = ChannelParams {
            range_m: 40.0,
            ..ChannelParams::PERFECT
        };
        assert_eq!(delivery_time(&p, &tx(0, 2)), None);
        let p = ChannelParams {
            range_m: 60.0,
            latency_s: 2.5,
            ..ChannelParams::PERFECT
        };
        assert_eq!(delivery_time(&p, &tx(0, 2)), Some(12.5));
        // Range 0 delivers nothing, not even to a UAV at the same place.
        let p = ChannelParams {
            range_m: 0.0,
            ..ChannelParams::PERFECT
        };
        let same_place = Transmission {
            distance_m: 0.0,
            ..tx(0, 2)
        };
        assert_eq!(delivery_time(&p, &same_place), None);
        let p = ChannelParams {
            drop_p: 1.0,
            ..ChannelParams::PERFECT
        };
        assert_eq!(delivery_time(&p, &tx(0, 2)), None);
        let p = ChannelParams {
            drop_p: 0.3,
            ..ChannelParams::PERFECT
        };
        let delivered = (0..10_000)
            .filter(|&s| delivery_time(&p, &tx(s, 2)).is_some())
            .count();
        assert!((6_700..7_300).contains(&delivered), "{delivered}");
    }
}
