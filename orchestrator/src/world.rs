//! The fire world and the sensor (MODEL section 1 and 3).
//!
//! The fires of a run are a pure function of the run seed, the same for every policy and
//! transport. The sensor uses common random numbers: the uniform draw behind the k-th sample of a
//! cell is a pure function of `(run seed, cell, k)`, whichever UAV takes it.

use arson_protocol::keys::{Purpose, derive, sensor_uniform};
use rand::SeedableRng;
use rand::seq::index::sample;
use rand_chacha::ChaCha8Rng;

/// The hidden state of one run: where the fires are.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct World {
    /// Fire cells, ascending linear indices.
    fires: Vec<u32>,
    is_fire: Vec<bool>,
}

impl World {
    /// Draws `n_fires` distinct fire cells among `cells`, uniformly, from `run_seed`.
    ///
    /// `n_fires` must be at most `cells` (the configuration guarantees it).
    pub fn draw(run_seed: u64, cells: usize, n_fires: usize) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(derive(run_seed, Purpose::Fires, &[]));
        let mut fires: Vec<u32> = sample(&mut rng, cells, n_fires.min(cells))
            .into_iter()
            .map(|i| i as u32)
            .collect();
        fires.sort_unstable();
        Self::with_fires(cells, fires)
    }

    /// Draws `n_fires` distinct fire cells, cell `c` with probability proportional to
    /// `weights[c]` among the cells not drawn yet (successive draws without replacement), from
    /// `run_seed`: a fire map (`arson run --fire-map`, or the prior map). A cell of weight 0 is
    /// never drawn; `n_fires` must be at most the cells of positive weight (the configuration
    /// guarantees it), and beyond them no more are drawn.
    pub fn draw_weighted(run_seed: u64, weights: &[f64], n_fires: usize) -> Self {
        use rand::Rng as _;
        let mut rng = ChaCha8Rng::seed_from_u64(derive(run_seed, Purpose::Fires, &[]));
        let mut left: Vec<f64> = weights.iter().map(|w| w.max(0.0)).collect();
        let mut fires = Vec::with_capacity(n_fires);
        for _ in 0..n_fires {
            let total: f64 = left.iter().sum();
            if total.is_nan() || total <= 0.0 {
                break;
            }
            let u = rng.random::<f64>() * total;
            // The first cell whose running sum passes u; rounding can leave u at the very end,
            // which goes to the last cell of positive weight.
            let mut acc = 0.0;
            let mut pick = None;
            for (c, &w) in left.iter().enumerate() {
                if w > 0.0 {
                    acc += w;
                    pick = Some(c);
                    if u < acc {
                        break;
                    }
                }
            }
            let Some(c) = pick else { break };
            left[c] = 0.0;
            fires.push(c as u32);
        }
        Self::with_fires(weights.len(), fires)
    }

    /// A world with the given fire cells (each below `cells`).
    pub fn with_fires(cells: usize, mut fires: Vec<u32>) -> Self {
        fires.sort_unstable();
        fires.dedup();
        let mut is_fire = vec![false; cells];
        for &f in &fires {
            is_fire[f as usize] = true;
        }
        Self { fires, is_fire }
    }

    /// The fire cells, ascending.
    pub fn fires(&self) -> &[u32] {
        &self.fires
    }

    /// Whether `cell` holds a fire.
    pub fn is_fire(&self, cell: u32) -> bool {
        self.is_fire[cell as usize]
    }
}

/// The sensor of one run: counts the samples of every cell to key the common random numbers.
#[derive(Debug, Clone)]
pub struct Sensor {
    run_seed: u64,
    p_tp: f64,
    p_fp: f64,
    taken: Vec<u64>,
    total: u64,
}

impl Sensor {
    /// A sensor with rates `p_tp`, `p_fp` over `cells` cells.
    pub fn new(run_seed: u64, p_tp: f64, p_fp: f64, cells: usize) -> Self {
        Self {
            run_seed,
            p_tp,
            p_fp,
            taken: vec![0; cells],
            total: 0,
        }
    }

    /// Takes the next sample of `cell`: positive with probability `P_TP` on a fire, `P_FP` else.
    pub fn sample(&mut self, world: &World, cell: u32) -> bool {
        let k = &mut self.taken[cell as usize];
        let u = sensor_uniform(self.run_seed, cell, *k);
        *k += 1;
        self.total += 1;
        u < if world.is_fire(cell) {
            self.p_tp
        } else {
            self.p_fp
        }
    }

    /// Samples taken so far in the run.
    pub fn total(&self) -> u64 {
        self.total
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fires_are_a_pure_function_of_the_seed_and_uniform() {
        assert_eq!(World::draw(5, 100, 3), World::draw(5, 100, 3));
        let mut hits = [0u32; 10];
        for seed in 0..10_000 {
            let w = World::draw(seed, 10, 1);
            assert_eq!(w.fires().len(), 1);
            hits[w.fires()[0] as usize] += 1;
        }
        // Each cell expects 1000 (sd 30).
        assert!(hits.iter().all(|&h| (850..1150).contains(&h)), "{hits:?}");
        let w = World::draw(1, 20, 20);
        assert_eq!(w.fires(), (0..20).collect::<Vec<_>>());
    }

    #[test]
    fn weighted_fires_follow_their_map_and_never_fall_where_it_is_zero() {
        // Weights 0, 1, 2, 3, 4 (sum 10): one fire lands in cell c with probability c / 10.
        let weights = [0.0, 0.1, 0.2, 0.3, 0.4];
        assert_eq!(
            World::draw_weighted(7, &weights, 2),
            World::draw_weighted(7, &weights, 2)
        );
        let mut hits = [0u32; 5];
        for seed in 0..20_000 {
            let w = World::draw_weighted(seed, &weights, 1);
            hits[w.fires()[0] as usize] += 1;
        }
        assert_eq!(hits[0], 0, "a zero-weight cell drawn");
        for (c, &h) in hits.iter().enumerate().skip(1) {
            // Expected 2000 c (sd at most 70).
            let expected = 2000.0 * c as f64;
            assert!(
                (f64::from(h) - expected).abs() < 300.0,
                "cell {c}: {hits:?}"
            );
        }
        // Four fires among four cells of positive weight: all of them, the zero cell never.
        let w = World::draw_weighted(3, &weights, 4);
        assert_eq!(w.fires(), [1, 2, 3, 4]);
        assert_eq!(World::draw_weighted(3, &weights, 9).fires(), [1, 2, 3, 4]);
    }

    #[test]
    fn common_random_numbers_do_not_depend_on_other_cells() {
        let world = World::with_fires(4, vec![2]);
        let mut a = Sensor::new(9, 0.7, 0.2, 4);
        let mut b = Sensor::new(9, 0.7, 0.2, 4);
        let a_samples: Vec<bool> = (0..50).map(|_| a.sample(&world, 2)).collect();
        let b_samples: Vec<bool> = (0..50)
            .map(|_| {
                b.sample(&world, 1);
                b.sample(&world, 2)
            })
            .collect();
        assert_eq!(a_samples, b_samples);
        assert_eq!(b.total(), 100);
    }

    #[test]
    fn rates_are_respected() {
        let world = World::with_fires(2, vec![0]);
        let mut s = Sensor::new(3, 0.75, 0.1, 2);
        let n = 40_000;
        let tp = (0..n).filter(|_| s.sample(&world, 0)).count() as f64 / n as f64;
        let fp = (0..n).filter(|_| s.sample(&world, 1)).count() as f64 / n as f64;
        assert!((tp - 0.75).abs() < 0.01, "{tp}");
        assert!((fp - 0.1).abs() < 0.006, "{fp}");
        let mut perfect = Sensor::new(3, 1.0, 0.0, 2);
        assert!((0..1000).all(|_| perfect.sample(&world, 0)));
        assert!((0..1000).all(|_| !perfect.sample(&world, 1)));
    }
}
