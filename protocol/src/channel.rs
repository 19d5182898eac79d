//! The channel between UAVs (SPEC section 7): one pure function decides, per message and receiver,
//! whether and when a message is delivered.
//!
//! Both engines call [`delivery_time`] with the same arguments, so the channel can never make them
//! disagree. The random drop decision of a message is keyed by `(run seed, sender, sequence number,
//! receiver)`, so one link's traffic never shifts another link's draws.

use crate::keys::{Purpose, derive, unit_f64};

/// Limits of the radio link between UAVs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChannelParams {
    /// Probability that a message is lost on its way to one receiver, in `[0, 1]`. Default 0.
    pub drop_p: f64,
    /// Radio range, metres: a message is delivered only if the sender-receiver distance at send
    /// time is below it (so a range of 0 delivers nothing, as issue 6's contract wants: M
    /// independent UAVs). Default unlimited.
    pub range_m: f64,
    /// Delay between sending and delivery, seconds of simulation time. Default 0.
    pub latency_s: f64,
}

impl ChannelParams {
    /// The thesis's channel: every message reaches every UAV at once.
    pub const PERFECT: ChannelParams = ChannelParams {
        drop_p: 0.0,
        range_m: f64::INFINITY,
        latency_s: 0.0,
    };

    /// Whether this is the perfect channel.
    pub fn is_perfect(&self) -> bool {
        *self == Self::PERFECT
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

#[cfg(test)]
mod tests {
    use super::*;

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
            drop_p: 0.0,
            range_m: 40.0,
            latency_s: 0.0,
        };
        assert_eq!(delivery_time(&p, &tx(0, 2)), None);
        let p = ChannelParams {
            drop_p: 0.0,
            range_m: 60.0,
            latency_s: 2.5,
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
