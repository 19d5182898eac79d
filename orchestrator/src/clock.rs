//! Exact travel time (MODEL section 2).
//!
//! A UAV's clock is the sum of its legs: straight moves of integer cell offsets `(dx, dy)`, which
//! take `d_cell sqrt(dx^2 + dy^2) / v`, and loiter circles, which take `d_circle / v`. Summing
//! such floats one by one would make the result depend on the order of the legs, so two UAVs that
//! flew the same legs in another order (or `(2, 2)` against twice `(1, 1)`) could get arrival
//! times one ulp apart, and the tie rule (by UAV id) would be decided by rounding. A
//! [`TravelLedger`] instead keeps the exact sum in canonical form, `sum_s c_s sqrt(s)` over
//! square-free `s` with integer coefficients `c_s`, plus the number of loiters, and evaluates it
//! the same way every time. Equal exact times give equal floats.

/// `n = k^2 s` with `s` square-free: returns `(k, s)`.
pub fn square_free_split(mut n: u64) -> (u64, u64) {
    let mut k = 1u64;
    while n.is_multiple_of(4) {
        n /= 4;
        k *= 2;
    }
    // Odd factors only from here (a square of an even number has left with the 4s).
    let mut p = 3u64;
    while p * p <= n {
        while n.is_multiple_of(p * p) {
            n /= p * p;
            k *= p;
        }
        p += 2;
    }
    (k, n)
}

/// The legs a UAV has flown, in canonical exact form.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct TravelLedger {
    /// The coefficient of `sqrt(s)`, in units of `d_cell`, per square-free `s`, by ascending
    /// `s`, none zero. A sorted vector rather than a map: the walk of every evaluation reads
    /// it in one pass (issue 34: the map's nodes were a tenth of a vector env's step).
    radicals: Vec<Radical>,
    /// Number of loiter circles.
    loiters: u64,
}

/// One square-free part of a ledger: `c sqrt(s)`, with the product kept so that an evaluation
/// sums without a square root per part (issue 34). The product is a function of `(s, c)`, so
/// two ledgers are equal when their parts are.
#[derive(Debug, Clone, Copy)]
struct Radical {
    s: u64,
    c: u64,
    /// `c as f64 * (s as f64).sqrt()`, the very float the sum adds.
    term: f64,
}

impl Radical {
    fn new(s: u64, c: u64) -> Self {
        Self {
            s,
            c,
            term: c as f64 * (s as f64).sqrt(),
        }
    }
}

impl PartialEq for Radical {
    fn eq(&self, other: &Self) -> bool {
        (self.s, self.c) == (other.s, other.c)
    }
}

impl Eq for Radical {}

/// Speeds and lengths the ledger converts with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kinematics {
    /// Cell width `d_cell`, metres.
    pub cell_m: f64,
    /// Loiter circle length `d_circle`, metres.
    pub circle_m: f64,
    /// Speed `v`, metres per second.
    pub speed_mps: f64,
}

impl TravelLedger {
    /// Adds a straight move by the cell offset `(dx, dy)`, or a loiter when it is `(0, 0)`.
    pub fn add_leg(&mut self, dx: u32, dy: u32) {
        let n = u64::from(dx) * u64::from(dx) + u64::from(dy) * u64::from(dy);
        if n == 0 {
            self.loiters += 1;
        } else {
            let (k, s) = square_free_split(n);
            match self.radicals.binary_search_by_key(&s, |r| r.s) {
                Ok(i) => {
                    let r = &mut self.radicals[i];
                    *r = Radical::new(s, r.c + k);
                }
                Err(i) => self.radicals.insert(i, Radical::new(s, k)),
            }
        }
    }

    /// Takes back a leg added by [`TravelLedger::add_leg`] (the one still in flight when a run
    /// ends). Does nothing if no such leg was added.
    pub fn remove_leg(&mut self, dx: u32, dy: u32) {
        let n = u64::from(dx) * u64::from(dx) + u64::from(dy) * u64::from(dy);
        if n == 0 {
            self.loiters = self.loiters.saturating_sub(1);
            return;
        }
        let (k, s) = square_free_split(n);
        if let Ok(i) = self.radicals.binary_search_by_key(&s, |r| r.s) {
            let c = self.radicals[i].c.saturating_sub(k);
            if c == 0 {
                self.radicals.remove(i);
            } else {
                self.radicals[i] = Radical::new(s, c);
            }
        }
    }

    /// Total distance flown, metres (loiter circles included).
    pub fn distance_m(&self, kin: &Kinematics) -> f64 {
        let mut rational = 0.0;
        let mut irrational = 0.0;
        for r in &self.radicals {
            if r.s == 1 {
                rational = r.c as f64;
            } else {
                irrational += r.term;
            }
        }
        (rational * kin.cell_m + self.loiters as f64 * kin.circle_m) + irrational * kin.cell_m
    }

    /// Time flown, seconds.
    pub fn time_s(&self, kin: &Kinematics) -> f64 {
        self.distance_m(kin) / kin.speed_mps
    }

    /// Forgets every leg.
    pub fn clear(&mut self) {
        self.radicals.clear();
        self.loiters = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const KIN: Kinematics = Kinematics {
        cell_m: 100.0,
        circle_m: 100.0,
        speed_mps: 22.0,
    };

    #[test]
    fn square_free_parts() {
        assert_eq!(square_free_split(1), (1, 1));
        assert_eq!(square_free_split(8), (2, 2));
        assert_eq!(square_free_split(72), (6, 2));
        assert_eq!(square_free_split(13), (1, 13));
        assert_eq!(square_free_split(4 * 9 * 5), (6, 5));
        // Against the definition, for every n up to 20 000 (an odd-only trial division that
        // skipped a factor would leave a square in s).
        for n in 1..=20_000u64 {
            let (k, s) = square_free_split(n);
            assert_eq!(k * k * s, n, "{n}");
            assert!(
                (2..=s).all(|p| p * p > s || !s.is_multiple_of(p * p)),
                "{n}: {s}"
            );
        }
    }

    #[test]
    fn equal_exact_times_are_equal_floats_whatever_the_order() {
        let mut a = TravelLedger::default();
        let mut b = TravelLedger::default();
        // a: (1,1), (1,2), (2,2), (0,1), loiter; b: loiter, (0,1), (1,2), (1,1) x3.
        for (dx, dy) in [(1, 1), (1, 2), (2, 2), (0, 1), (0, 0)] {
            a.add_leg(dx, dy);
        }
        for (dx, dy) in [(0, 0), (0, 1), (1, 2), (1, 1), (1, 1), (1, 1)] {
            b.add_leg(dx, dy);
        }
        assert_eq!(a, b);
        assert_eq!(a.time_s(&KIN), b.time_s(&KIN));
        let exact = (100.0 * (3.0 * 2f64.sqrt() + 5f64.sqrt() + 1.0) + 100.0) / 22.0;
        assert!((a.time_s(&KIN) - exact).abs() < 1e-12);
    }

    #[test]
    fn loiter_and_unit_move_share_the_rational_part() {
        let mut a = TravelLedger::default();
        a.add_leg(0, 0);
        a.add_leg(1, 0);
        let mut b = TravelLedger::default();
        b.add_leg(2, 0);
        assert_eq!(a.time_s(&KIN), b.time_s(&KIN));
        assert_eq!(a.distance_m(&KIN), 200.0);
        a.remove_leg(1, 0);
        a.remove_leg(0, 0);
        assert_eq!(a, TravelLedger::default());
    }
}

#[cfg(test)]
mod properties {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The time of a set of legs does not depend on the order they were flown in.
        #[test]
        fn time_is_independent_of_leg_order(legs in prop::collection::vec((0u32..30, 0u32..30), 0..60), seed in any::<u64>()) {
            let kin = Kinematics { cell_m: 73.0, circle_m: 41.0, speed_mps: 17.0 };
            let mut forward = TravelLedger::default();
            for &(dx, dy) in &legs {
                forward.add_leg(dx, dy);
            }
            let mut shuffled = legs.clone();
            // A seeded Fisher-Yates shuffle.
            let mut state = seed;
            for i in (1..shuffled.len()).rev() {
                state = arson_protocol::keys::mix64(state);
                shuffled.swap(i, (state % (i as u64 + 1)) as usize);
            }
            let mut backward = TravelLedger::default();
            for &(dx, dy) in &shuffled {
                backward.add_leg(dx, dy);
            }
            prop_assert_eq!(forward.time_s(&kin), backward.time_s(&kin));
            // The same float, bit for bit, as the map the ledger was before issue 34 (a
            // change of representation must not move any recorded time).
            let mut map = std::collections::BTreeMap::<u64, u64>::new();
            let mut loiters = 0u64;
            for &(dx, dy) in &legs {
                let n = u64::from(dx * dx + dy * dy);
                if n == 0 {
                    loiters += 1;
                } else {
                    let (k, s) = square_free_split(n);
                    *map.entry(s).or_insert(0) += k;
                }
            }
            let (mut rational, mut irrational) = (0.0, 0.0);
            for (&s, &c) in &map {
                if s == 1 { rational = c as f64 } else { irrational += c as f64 * (s as f64).sqrt() }
            }
            let by_map = ((rational * 73.0 + loiters as f64 * 41.0) + irrational * 73.0) / 17.0;
            prop_assert_eq!(forward.time_s(&kin).to_bits(), by_map.to_bits());
            let naive: f64 = legs.iter().map(|&(dx, dy)| {
                if dx == 0 && dy == 0 { 41.0 } else { f64::from(dx * dx + dy * dy).sqrt() * 73.0 }
            }).sum::<f64>() / 17.0;
            prop_assert!((forward.time_s(&kin) - naive).abs() <= 1e-9 * naive.max(1.0));
        }
    }
}
