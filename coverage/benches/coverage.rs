//! Benchmarks of deterministic coverage (issue 7): building and certifying a plan for
//! N = 10^6 points and M = 100 UAVs, per method, and the sampling check of the area.
//!
//! Run with `cargo bench -p arson-coverage --bench coverage`.

use arson_coverage::hex::HexGrid;
use arson_coverage::{Method, plan};
use divan::{Bencher, black_box};

fn main() {
    divan::main();
}

const MILLION: HexGrid = HexGrid {
    a: 1000,
    b: 1000,
    r_m: 1.0,
};

/// Build the 100 paths over 10^6 points, convert them to metres and run the validator.
#[divan::bench(args = ["boxes", "flower", "lanes"], sample_count = 5)]
fn plan_and_certify_1e6_points_100_uavs(bencher: Bencher, method: &str) {
    let method = Method::from_name(method).unwrap_or(Method::Boxes);
    bencher.bench(|| {
        let c = plan(black_box(MILLION), 100, method)
            .unwrap_or_else(|e| panic!("{e}"))
            .certificate();
        assert!(c.valid);
        c.edges_total
    });
}

/// The single-UAV Hamiltonian cycle over 10^6 points, certified.
#[divan::bench(sample_count = 5)]
fn hamiltonian_1e6_points(bencher: Bencher) {
    bencher.bench(|| {
        plan(black_box(MILLION), 1, Method::Hamiltonian)
            .unwrap_or_else(|e| panic!("{e}"))
            .certificate()
            .edges_total
    });
}

/// The coverage check of the area of 10^6 points with 3000 x 3000 samples.
#[divan::bench(sample_count = 5)]
fn coverage_check_9e6_samples(bencher: Bencher) {
    let (lx, ly) = MILLION.covered_m();
    bencher.bench(|| black_box(MILLION).coverage_check(lx, ly, 3000).uncovered);
}
