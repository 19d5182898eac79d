//! The wake-up cost of the machine at hand, measured once per process: how long a thread asleep
//! takes to answer another's wake-up (seen by the waker polling), after a pause long enough for
//! an idle processor to halt. The multi-process engine's spins are set from it
//! ([`super::IpcOptions::new`]), not from a table measured on another machine: a hand-over that
//! comes within the spin costs no wake-up, one that comes later costs the wake-up the spin was
//! sized by.

use std::sync::Arc;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

/// Wake-ups timed (the median is taken).
const SAMPLES: usize = 9;
/// Pause before each wake-up: both threads asleep, their processors idle.
const PAUSE: Duration = Duration::from_micros(500);
/// Longest one wake-up may take before the measurement gives up on it (a loaded machine): the
/// measurement then counts it at this bound.
const WAKE_UP_BOUND: Duration = Duration::from_millis(20);

/// What [`wake_up_cost`] gives when no thread can be started: the median measured on the
/// 2-vCPU AMD EPYC machine, 2026-12-23.
const FALLBACK: Duration = Duration::from_micros(27);

/// The median wake-up cost of this machine, measured at the first call (about 5 ms) and kept
/// for the life of the process (a sweep's experiments share it).
pub fn wake_up_cost() -> Duration {
    static MEASURED: OnceLock<Duration> = OnceLock::new();
    *MEASURED.get_or_init(|| {
        let measured = measure(SAMPLES, PAUSE).unwrap_or(FALLBACK);
        tracing::debug!(
            wake_up_us = measured.as_secs_f64() * 1e6,
            "wake-up cost measured"
        );
        measured
    })
}

/// The median of `samples` wake-ups of a helper thread asleep, from this thread's unpark to its
/// answer, each after `pause` of sleep; `None` when the helper cannot be started.
fn measure(samples: usize, pause: Duration) -> Option<Duration> {
    const IDLE: u32 = 0;
    const PING: u32 = 1;
    const PONG: u32 = 2;
    const STOP: u32 = 3;
    let state = Arc::new(AtomicU32::new(IDLE));
    let helper = {
        let state = Arc::clone(&state);
        std::thread::Builder::new()
            .name("arson-wake-up".into())
            .spawn(move || {
                loop {
                    // Parked until woken (a spurious return finds no ping and parks again).
                    std::thread::park();
                    match state.compare_exchange(PING, PONG, Ordering::AcqRel, Ordering::Acquire) {
                        Ok(_) => {}
                        Err(STOP) => return,
                        Err(_) => {}
                    }
                }
            })
            .ok()?
    };
    let mut times = Vec::with_capacity(samples);
    for _ in 0..samples {
        std::thread::sleep(pause);
        let start = Instant::now();
        state.store(PING, Ordering::Release);
        helper.thread().unpark();
        // This thread polls, so its processor stays busy and the helper is woken on another,
        // idle one: the wake-up of a process asleep on a core of its own.
        while state.load(Ordering::Acquire) != PONG && start.elapsed() < WAKE_UP_BOUND {
            std::hint::spin_loop();
        }
        times.push(start.elapsed().min(WAKE_UP_BOUND));
        state.store(IDLE, Ordering::Release);
    }
    state.store(STOP, Ordering::Release);
    helper.thread().unpark();
    // Bounded: the helper returns at its next wake-up, which this one is.
    let _ = helper.join();
    times.sort_unstable();
    times.get(times.len() / 2).copied()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_wake_up_is_measured_and_bounded() {
        let t = measure(5, Duration::from_micros(200)).unwrap_or_else(|| panic!("no helper"));
        assert!(t > Duration::ZERO && t <= WAKE_UP_BOUND, "{t:?}");
        // Kept: the second call measures nothing again.
        assert_eq!(wake_up_cost(), wake_up_cost());
    }
}
