//! ④ Set cover on a seeded random 200 × 2000 instance (2 % density, costs 1–100, like OR-Library
//! set 5). Whole-benchmark figures with anchors: `reachplan bench cover DIR`.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use reachplan::cover::exact::Exact;
use reachplan::cover::greedy::Greedy;
use reachplan::cover::lagrangian::Lagrangian;
use reachplan::cover::lp_rounding::LpRounding;
use reachplan::cover::{CoverProblem, CoverSolver, Limits};

fn main() {
    divan::main();
}

fn fixture(unicost: bool) -> CoverProblem {
    let (m, n) = (200, 2000);
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let mut cols: Vec<Vec<usize>> =
        (0..n).map(|_| (0..m).filter(|_| rng.random_bool(0.02)).collect()).collect();
    for i in 0..m {
        let j = rng.random_range(0..n);
        cols[j].push(i);
    }
    let costs = (0..n).map(|_| if unicost { 1.0 } else { rng.random_range(1..=100) as f64 }).collect();
    CoverProblem::from_columns(m, &cols, costs).unwrap()
}

fn limits() -> Limits {
    Limits::default().with_time_limit_s(30.0).unwrap()
}

#[divan::bench]
fn read_scp(bencher: divan::Bencher) {
    let p = fixture(false);
    let mut text = format!("{} {}\n", p.n_rows(), p.n_cols());
    for c in p.costs() {
        text.push_str(&format!("{c} "));
    }
    for i in 0..p.n_rows() {
        text.push_str(&format!("\n{}", p.row(i).len()));
        for j in p.row(i) {
            text.push_str(&format!(" {}", j + 1));
        }
    }
    bencher.bench(|| reachplan::cover::orlib::parse_scp(divan::black_box(&text), "bench").unwrap());
}

#[divan::bench(args = [false, true])]
fn greedy(bencher: divan::Bencher, unicost: bool) {
    let p = fixture(unicost);
    bencher.bench(|| Greedy.solve(divan::black_box(&p)));
}

#[divan::bench(args = [false, true])]
fn lpr(bencher: divan::Bencher, unicost: bool) {
    let p = fixture(unicost);
    bencher.bench(|| LpRounding::new(limits()).solve(divan::black_box(&p)));
}

#[divan::bench(args = [false, true], sample_count = 5)]
fn lrg(bencher: divan::Bencher, unicost: bool) {
    let p = fixture(unicost);
    bencher.bench(|| Lagrangian::new(limits()).solve(divan::black_box(&p)));
}

#[divan::bench(sample_count = 5)]
fn exact(bencher: divan::Bencher) {
    let p = fixture(false);
    bencher.bench(|| Exact::new(limits()).solve(divan::black_box(&p)));
}
