//! ⑥ TSP engine on seeded random instances (uniform points in a square). Gap-to-optimum figures
//! on TSPLIB with anchors: `reachplan bench tsp DIR`.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use reachplan::sequence::tsp::{
    Euclidean, HeldKarp, IteratedLocalSearch, LocalSearch, NearestNeighbour, TourProblem, TourSolver,
};

fn main() {
    divan::main();
}

fn fixture(n: usize) -> TourProblem<Euclidean<2>> {
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let pts = (0..n).map(|_| [rng.random_range(0.0..1000.0), rng.random_range(0.0..1000.0)]).collect();
    TourProblem::closed(Euclidean::new(pts))
}

#[divan::bench(args = [100, 1000])]
fn nearest_neighbour(bencher: divan::Bencher, n: usize) {
    let p = fixture(n);
    bencher.bench(|| NearestNeighbour.solve(divan::black_box(&p)).unwrap());
}

#[divan::bench(args = [100, 1000, 10000])]
fn two_opt(bencher: divan::Bencher, n: usize) {
    let p = fixture(n);
    bencher.bench(|| LocalSearch::two_opt().solve(divan::black_box(&p)).unwrap());
}

#[divan::bench(args = [100, 1000, 10000])]
fn or_opt(bencher: divan::Bencher, n: usize) {
    let p = fixture(n);
    bencher.bench(|| LocalSearch::or_opt().solve(divan::black_box(&p)).unwrap());
}

/// 10 000 kicks (reproducible: no time limit reached).
#[divan::bench(args = [100, 1000], sample_count = 10)]
fn ils_10k_kicks(bencher: divan::Bencher, n: usize) {
    let p = fixture(n);
    let s = IteratedLocalSearch::default().with_iterations(10_000);
    bencher.bench(|| s.solve(divan::black_box(&p)).unwrap());
}

#[divan::bench(args = [8, 12])]
fn held_karp(bencher: divan::Bencher, n: usize) {
    let p = fixture(n);
    bencher.bench(|| HeldKarp.solve(divan::black_box(&p)).unwrap());
}
