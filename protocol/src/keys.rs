//! Keyed derivation of every random number of a run.
//!
//! ARSOn draws no randomness from a shared sequential generator. Every random quantity is a pure
//! function of the run seed and a key that names what it is for, so that adding a draw in one
//! place never shifts the draws in another, and so that two engines (or two thread counts) cannot
//! disagree. The mixing function is SplitMix64's finaliser, applied once per key word.

/// What a derived value is used for. The discriminant is part of the key: never renumber.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u64)]
pub enum Purpose {
    /// The seed of run `i` of an experiment, from the experiment seed.
    RunSeed = 1,
    /// The fire cells of a run.
    Fires = 2,
    /// The uniform draw for the k-th sample of a cell (common random numbers).
    Sensor = 3,
    /// The random-walk policy of one UAV.
    RandomPolicy = 4,
    /// The particle swarm of one UAV's planned policy.
    Pso = 5,
    /// The channel's drop decisions.
    Channel = 6,
    /// Fault schedules drawn from the run seed.
    Faults = 7,
}

const GOLDEN_GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

/// SplitMix64's output function: a bijective avalanche mix of one 64-bit word.
#[inline]
pub const fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A 64-bit value that depends on `seed`, `purpose` and every word of `words`, in order.
#[inline]
pub fn derive(seed: u64, purpose: Purpose, words: &[u64]) -> u64 {
    let mut h = mix64(seed.wrapping_add(GOLDEN_GAMMA));
    h = mix64(h ^ (purpose as u64).wrapping_mul(GOLDEN_GAMMA));
    for &w in words {
        h = mix64(h.wrapping_add(GOLDEN_GAMMA) ^ mix64(w.wrapping_add(GOLDEN_GAMMA)));
    }
    h
}

/// Maps 64 random bits to a uniform `f64` in `[0, 1)` (53-bit resolution).
#[inline]
pub fn unit_f64(bits: u64) -> f64 {
    (bits >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// The seed of run `run` of an experiment seeded with `experiment_seed`.
#[inline]
pub fn run_seed(experiment_seed: u64, run: u64) -> u64 {
    derive(experiment_seed, Purpose::RunSeed, &[run])
}

/// The uniform draw in `[0, 1)` for the `k`-th sample (0-based) ever taken of `cell` in a run.
#[inline]
pub fn sensor_uniform(run_seed: u64, cell: u32, k: u64) -> f64 {
    unit_f64(derive(run_seed, Purpose::Sensor, &[u64::from(cell), k]))
}

/// The seed of one UAV's stream for `purpose` in a run.
#[inline]
pub fn agent_stream_seed(run_seed: u64, uav_id: u32, purpose: Purpose) -> u64 {
    derive(run_seed, purpose, &[u64::from(uav_id)])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derive_depends_on_every_input() {
        let base = derive(7, Purpose::Sensor, &[1, 2]);
        assert_ne!(base, derive(8, Purpose::Sensor, &[1, 2]));
        assert_ne!(base, derive(7, Purpose::Fires, &[1, 2]));
        assert_ne!(base, derive(7, Purpose::Sensor, &[2, 1]));
        assert_ne!(base, derive(7, Purpose::Sensor, &[1, 2, 0]));
        assert_eq!(base, derive(7, Purpose::Sensor, &[1, 2]));
    }

    #[test]
    fn unit_f64_is_in_range_and_roughly_uniform() {
        let n = 100_000u64;
        let mut sum = 0.0;
        for k in 0..n {
            let u = sensor_uniform(42, 3, k);
            assert!((0.0..1.0).contains(&u));
            sum += u;
        }
        let mean = sum / n as f64;
        // Standard error of the mean of U(0,1) over 1e5 draws is 0.0009.
        assert!((mean - 0.5).abs() < 0.005, "mean {mean}");
        assert_eq!(unit_f64(u64::MAX), 1.0 - 2f64.powi(-53));
        assert_eq!(unit_f64(0), 0.0);
    }

    #[test]
    fn run_seeds_differ_between_runs() {
        let seeds: std::collections::BTreeSet<u64> = (0..1000).map(|i| run_seed(1, i)).collect();
        assert_eq!(seeds.len(), 1000);
    }
}
