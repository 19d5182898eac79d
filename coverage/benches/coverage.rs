//! Benchmarks of deterministic coverage (issue 7): building and certifying a plan for
//! N = 10^6 points and M = 100 UAVs, per method, and the sampling check of the area; and (issue
//! 19) planning and certifying a field with a lake.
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

/// A 2 km x 1.5 km field with a 600 m x 400 m lake: the area planner's workload (issue 19).
fn field_with_lake() -> arson_coverage::area::Area {
    use geo::{LineString, MultiPolygon, Polygon};
    let outer: LineString<f64> = vec![
        (0.0, 0.0),
        (2000.0, 0.0),
        (2000.0, 1500.0),
        (0.0, 1500.0),
        (0.0, 0.0),
    ]
    .into();
    let lake: LineString<f64> = vec![
        (700.0, 550.0),
        (1300.0, 550.0),
        (1300.0, 950.0),
        (700.0, 950.0),
        (700.0, 550.0),
    ]
    .into();
    arson_coverage::area::Area::new(MultiPolygon(vec![Polygon::new(outer, vec![lake])]))
        .unwrap_or_else(|e| panic!("{e}"))
}

/// Laying the observation points over the field (r = 20 m: about 2700 points).
#[divan::bench(sample_count = 5)]
fn area_points_r20(bencher: Bencher) {
    let area = field_with_lake();
    bencher
        .bench(|| arson_coverage::area::points::observation_points(black_box(&area), 20.0).len());
}

/// Planning 4 UAVs over the field (points, routing around the lake) and certifying the plan.
#[divan::bench(args = ["boxes", "baseline"], sample_count = 5)]
fn area_plan_and_certify_r20_4_uavs(bencher: Bencher, method: &str) {
    let area = field_with_lake();
    let method = Method::from_name(method).unwrap_or(Method::Boxes);
    bencher.bench(|| {
        let p = arson_coverage::area::plan::plan_area(black_box(&area), 20.0, None, 4, method)
            .unwrap_or_else(|e| panic!("{e}"));
        let c = p.certificate(&area);
        assert!(c.verdict.valid);
        c.verdict.makespan_m
    });
}
