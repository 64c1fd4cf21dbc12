//! ⑥ Sequencing: the same suite against every tour solver, open paths with fixed ends over
//! every metric, property tests, and TSPLIB instances (when `../shared/data` is present).

use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use reachplan::sequence::tsp::{
    Ends, Euclidean, FnMetric, HeldKarp, IteratedLocalSearch, LocalSearch, Matrix, Metric, Moves,
    NearestNeighbour, Termination, TourProblem, TourResult, TourSolver,
};
use reachplan::sequence::tsplib;

use crate::common::shared_or_skip;

/// Every solver behind one type, so that one suite runs against each.
#[derive(Debug, Clone, Copy)]
enum Any {
    Nn,
    Two,
    Or,
    Ils,
    Hk,
}

const ALL: [Any; 5] = [Any::Nn, Any::Two, Any::Or, Any::Ils, Any::Hk];

fn ils() -> IteratedLocalSearch {
    IteratedLocalSearch::default().with_iterations(300).with_seed(7).with_time_limit_s(60.0).unwrap()
}

impl TourSolver for Any {
    fn name(&self) -> &'static str {
        match self {
            Any::Nn => NearestNeighbour.name(),
            Any::Two => LocalSearch::two_opt().name(),
            Any::Or => LocalSearch::or_opt().name(),
            Any::Ils => ils().name(),
            Any::Hk => HeldKarp.name(),
        }
    }
    fn solve<M: Metric>(&self, p: &TourProblem<M>) -> reachplan::Result<TourResult> {
        match self {
            Any::Nn => NearestNeighbour.solve(p),
            Any::Two => LocalSearch::two_opt().solve(p),
            Any::Or => LocalSearch::or_opt().solve(p),
            Any::Ils => ils().solve(p),
            Any::Hk => HeldKarp.solve(p),
        }
    }
}

fn points(n: usize, seed: u64) -> Vec<[f64; 2]> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n).map(|_| [rng.random_range(0.0..100.0), rng.random_range(0.0..100.0)]).collect()
}

/// Every kind of route for `n` nodes.
fn all_ends(n: usize) -> Vec<Ends> {
    let mut v = vec![Ends::Closed, Ends::Open { start: None, end: None }];
    if n >= 1 {
        v.push(Ends::Open { start: Some(n / 2), end: None });
        v.push(Ends::Open { start: None, end: Some(n - 1) });
    }
    if n >= 2 {
        v.push(Ends::Open { start: Some(n - 1), end: Some(0) });
    }
    v
}

fn problem<M: Metric>(m: M, ends: Ends) -> TourProblem<M> {
    match ends {
        Ends::Closed => TourProblem::closed(m),
        Ends::Open { start, end } => TourProblem::open(m, start, end).unwrap(),
    }
}

/// The checks every result must pass.
fn check<M: Metric>(s: &Any, p: &TourProblem<M>, r: &TourResult) {
    let name = s.name();
    p.check_tour(&r.tour).unwrap_or_else(|e| panic!("{name} on {:?}: {e}", p.ends()));
    let len = p.tour_length(&r.tour);
    assert!((len - r.length).abs() <= 1e-9 * len.max(1.0), "{name}: length {} vs {len}", r.length);
    assert!(r.time_s >= 0.0);
    if p.ends() == Ends::Closed && !r.tour.is_empty() {
        assert_eq!(r.tour[0], 0, "{name}: a closed tour starts at node 0");
    }
    if p.len() > 2 {
        let want = match s {
            Any::Nn => Termination::Constructed,
            Any::Two | Any::Or => Termination::LocalOptimum,
            Any::Ils => Termination::IterationLimit,
            Any::Hk => Termination::Optimal,
        };
        assert_eq!(r.termination, want, "{name}");
    }
}

/// The optimum by enumeration of every route.
fn brute_force<M: Metric>(p: &TourProblem<M>) -> f64 {
    fn rec<M: Metric>(p: &TourProblem<M>, t: &mut Vec<usize>, used: &mut [bool], best: &mut f64) {
        if t.len() == used.len() {
            if p.check_tour(t).is_ok() {
                *best = best.min(p.tour_length(t));
            }
            return;
        }
        for v in 0..used.len() {
            if !used[v] {
                used[v] = true;
                t.push(v);
                rec(p, t, used, best);
                t.pop();
                used[v] = false;
            }
        }
    }
    let mut best = f64::INFINITY;
    rec(p, &mut Vec::new(), &mut vec![false; p.len()], &mut best);
    if p.is_empty() { 0.0 } else { best }
}

#[test]
fn every_solver_on_small_instances_and_every_kind_of_route() {
    for n in [0, 1, 2, 3, 4, 5, 7, 9, 12] {
        let pts = Euclidean::new(points(n, n as u64));
        for ends in all_ends(n) {
            let p = problem(&pts, ends);
            let opt = HeldKarp.solve(&p).unwrap();
            if n <= 7 {
                let bf = brute_force(&p);
                assert!((opt.length - bf).abs() < 1e-9, "n {n} {ends:?}: Held–Karp {} vs {bf}", opt.length);
            }
            for s in ALL {
                let r = s.solve(&p).unwrap();
                check(&s, &p, &r);
                assert!(r.length >= opt.length - 1e-9, "{} beat Held–Karp on n {n} {ends:?}", s.name());
            }
        }
    }
}

#[test]
fn open_path_with_fixed_ends_over_a_callback() {
    // Points on a line, path from x = 9 to x = 4: down to 0, then back up to 4.
    let x: [f64; 10] = [0.0, 5.0, 1.0, 9.0, 3.0, 7.0, 2.0, 4.0, 8.0, 6.0];
    let m = FnMetric::new(x.len(), |i, j| (x[i] - x[j]).abs());
    let p = TourProblem::open(m, Some(3), Some(7)).unwrap();
    for s in [Any::Or, Any::Ils, Any::Hk] {
        let r = s.solve(&p).unwrap();
        check(&s, &p, &r);
        assert_eq!(r.length, 13.0, "{}", s.name());
    }
    // Only the start fixed: the path runs monotonically from 0.
    let m = FnMetric::new(x.len(), |i, j| (x[i] - x[j]).abs());
    let p = TourProblem::open(m, Some(0), None).unwrap();
    let r = Any::Ils.solve(&p).unwrap();
    assert_eq!((r.length, r.tour[0], r.tour[9]), (9.0, 0, 3));
    // Only the end fixed.
    let m = FnMetric::new(x.len(), |i, j| (x[i] - x[j]).abs());
    let p = TourProblem::open(m, None, Some(0)).unwrap();
    let r = Any::Or.solve(&p).unwrap();
    assert_eq!((r.length, r.tour[0], r.tour[9]), (9.0, 3, 0));
}

#[test]
fn matrix_and_3d_metrics() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let p3: Vec<[f64; 3]> = (0..60).map(|_| [rng.random(), rng.random(), rng.random()]).collect();
    let e3 = Euclidean::new(p3);
    let mat = Matrix::from_metric(&e3);
    for ends in all_ends(60) {
        let a = ils().solve(&problem(&e3, ends)).unwrap();
        let b = ils().solve(&problem(&mat, ends)).unwrap();
        assert_eq!(a.tour, b.tour, "{ends:?}: the same metric as points or as a matrix");
        check(&Any::Ils, &problem(&mat, ends), &b);
    }
    let rows = vec![vec![0.0, 1.0, 2.0], vec![1.0, 0.0, 1.5], vec![2.0, 1.5, 0.0]];
    let m = Matrix::from_rows(&rows).unwrap();
    assert_eq!(HeldKarp.solve(&TourProblem::closed(&m)).unwrap().length, 4.5);
}

#[test]
fn same_seed_same_tour_and_the_chain_of_solvers() {
    let pts = Euclidean::new(points(300, 11));
    for ends in all_ends(300) {
        let p = problem(&pts, ends);
        let s = IteratedLocalSearch::default().with_iterations(3000).with_seed(3);
        let (a, b) = (s.solve(&p).unwrap(), s.solve(&p).unwrap());
        assert_eq!(a.tour, b.tour);
        assert_eq!(a.iterations, 3000);
        let two = LocalSearch::two_opt().solve(&p).unwrap();
        let or = LocalSearch::or_opt().solve(&p).unwrap();
        let nn = NearestNeighbour.solve(&p).unwrap();
        assert!(nn.length >= two.length && two.length >= or.length && or.length >= a.length - 1e-9);
        assert!(a.length < or.length, "{ends:?}: 3000 kicks improve nothing");
    }
}

#[test]
fn ils_joins_tight_clusters_as_the_tour_of_their_centres() {
    // 14 places, 40 points within 0.01 of each: every node's 10 nearest are its own place. A
    // tour entering each place once is within 14 · (40 · 0.02 + 0.02) of the Held–Karp tour of
    // the centres; one that splits a place pays a trip between places (more than 10 here).
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let places: Vec<[f64; 2]> =
        (0..14).map(|_| [rng.random_range(0.0..1000.0), rng.random_range(0.0..1000.0)]).collect();
    let r = 0.01;
    let all: Vec<[f64; 2]> = places
        .iter()
        .flat_map(|&c| {
            (0..40)
                .map(|_| [c[0] + rng.random_range(-r..r), c[1] + rng.random_range(-r..r)])
                .collect::<Vec<_>>()
        })
        .collect();
    let centres = Euclidean::new(places);
    let optimum = HeldKarp.solve(&TourProblem::closed(&centres)).unwrap().length;
    let pts = Euclidean::new(all);
    let ils = IteratedLocalSearch::default().with_iterations(2000).with_seed(1);
    let got = ils.solve(&TourProblem::closed(&pts)).unwrap().length;
    let slack = 14.0 * (40.0 * 2.0 * r + 2.0 * r) * std::f64::consts::SQRT_2;
    assert!((got - optimum).abs() <= slack, "ILS {got} against the centres' optimum {optimum} ± {slack}");
}

#[test]
fn bad_input_is_an_error() {
    let pts = Euclidean::new(points(20, 1));
    let e = |r: reachplan::Result<TourResult>| r.unwrap_err().to_string();
    assert!(TourProblem::open(&pts, Some(20), None).unwrap_err().to_string().contains("start"));
    assert!(TourProblem::open(&pts, Some(3), Some(3)).unwrap_err().to_string().contains("equals the start"));
    assert!(e(HeldKarp.solve(&TourProblem::closed(&pts))).contains("at most 16"));
    let p = TourProblem::open(&pts, Some(2), None).unwrap();
    let mut t: Vec<usize> = (0..20).collect();
    assert!(e(LocalSearch::two_opt().improve(&p, &t)).contains("must start at node 2"));
    t.swap(0, 2);
    t[5] = 6;
    assert!(e(LocalSearch::or_opt().improve(&p, &t)).contains("visited twice"));
    assert!(e(LocalSearch::two_opt().improve(&p, &t[..5])).contains("5 nodes"));
    assert!(Matrix::new(2, vec![0.0, 1.0, 2.0, 0.0]).is_err());
    assert!(Matrix::new(2, vec![0.0, -1.0, -1.0, 0.0]).is_err());
    assert!(Matrix::new(3, vec![0.0; 4]).is_err());
    assert!(IteratedLocalSearch::default().with_time_limit_s(0.0).is_err());
    assert!(LocalSearch::two_opt().with_neighbours(0).is_err());
}

#[test]
fn local_search_names_and_move_sets() {
    let names: Vec<&str> = ALL.iter().map(|s| s.name()).collect();
    assert_eq!(names, ["nn", "2opt", "oropt", "ils", "held_karp"]);
    assert_eq!(LocalSearch::new(Moves::TwoOpt), LocalSearch::two_opt());
    assert_eq!(LocalSearch::new(Moves::TwoOptOrOpt), LocalSearch::or_opt());
    assert_eq!(LocalSearch::or_opt().with_neighbours(5).unwrap().moves(), Moves::TwoOptOrOpt);
    assert_eq!(Moves::TwoOpt.name(), LocalSearch::two_opt().name());
}

fn small_problem() -> impl Strategy<Value = (Vec<[f64; 2]>, Ends)> {
    (4usize..=10, any::<u64>(), 0usize..5).prop_map(|(n, seed, kind)| {
        let pts: Vec<[f64; 2]> = {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            // Integer grid points: ties and collinear triples included.
            (0..n).map(|_| [rng.random_range(0..8) as f64, rng.random_range(0..8) as f64]).collect()
        };
        let ends = all_ends(n)[kind];
        (pts, ends)
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn tours_are_permutations_and_held_karp_is_never_beaten((pts, ends) in small_problem()) {
        let m = Euclidean::new(pts);
        let p = problem(&m, ends);
        let opt = HeldKarp.solve(&p).unwrap();
        for s in ALL {
            let r = s.solve(&p).unwrap();
            check(&s, &p, &r);
            prop_assert!(r.length >= opt.length - 1e-9);
        }
    }

    #[test]
    fn local_search_never_lengthens((pts, ends) in small_problem(), shuffle in any::<u64>()) {
        let m = Euclidean::new(pts);
        let p = problem(&m, ends);
        let mut t: Vec<usize> = (0..p.len()).collect();
        let mut rng = ChaCha8Rng::seed_from_u64(shuffle);
        for k in (1..t.len()).rev() {
            t.swap(k, rng.random_range(0..=k));
        }
        // Put the fixed ends in place.
        if let Ends::Open { start, end } = ends {
            if let Some(s) = start {
                let at = t.iter().position(|&v| v == s).unwrap();
                t.swap(0, at);
            }
            if let Some(e) = end {
                let at = t.iter().position(|&v| v == e).unwrap();
                let last = t.len() - 1;
                t.swap(last, at);
            }
        }
        let before = p.tour_length(&t);
        for r in [LocalSearch::two_opt().improve(&p, &t).unwrap(), LocalSearch::or_opt().improve(&p, &t).unwrap()] {
            p.check_tour(&r.tour).unwrap();
            prop_assert!(r.length <= before + 1e-9);
        }
    }

    /// ILS keeps its best tour: with any number of kicks it is never longer than with none (its
    /// starting local optimum), and the kicks leave a valid tour.
    #[test]
    fn ils_never_lengthens_its_starting_tour(n in 8usize..80, seed in any::<u64>(), kind in 0usize..5, kicks in 1u64..400) {
        let m = Euclidean::new(points(n, seed));
        let p = problem(&m, all_ends(n)[kind]);
        let start = IteratedLocalSearch::default().with_iterations(0).with_seed(seed).solve(&p).unwrap();
        let r = IteratedLocalSearch::default().with_iterations(kicks).with_seed(seed).solve(&p).unwrap();
        p.check_tour(&start.tour).unwrap();
        p.check_tour(&r.tour).unwrap();
        prop_assert!((p.tour_length(&r.tour) - r.length).abs() < 1e-9);
        prop_assert!(r.length <= start.length + 1e-9, "{} kicks: {} > {}", kicks, r.length, start.length);
    }

    #[test]
    fn ils_is_never_longer_than_its_start(n in 20usize..120, seed in any::<u64>(), kind in 0usize..5) {
        let m = Euclidean::new(points(n, seed));
        let p = problem(&m, all_ends(n)[kind]);
        let two = LocalSearch::two_opt().solve(&p).unwrap();
        let or = LocalSearch::or_opt().solve(&p).unwrap();
        let r = IteratedLocalSearch::default().with_iterations(200).with_seed(seed).solve(&p).unwrap();
        p.check_tour(&r.tour).unwrap();
        prop_assert!(or.length <= two.length + 1e-9);
        prop_assert!(r.length <= or.length + 1e-9);
    }
}

/// TSPLIB instances with `.opt.tour` files.
const WITH_OPT_TOUR: [&str; 9] =
    ["eil51", "berlin52", "eil76", "kroA100", "kroC100", "ch150", "a280", "pcb442", "pr1002"];

#[test]
fn tsplib_optimal_tours_have_the_published_lengths() {
    let Some(dir) = shared_or_skip("tsplib_optimal_tours_have_the_published_lengths") else {
        return;
    };
    for name in WITH_OPT_TOUR {
        let inst = tsplib::read(&dir.join(format!("tsplib/{name}.tsp"))).unwrap();
        let tour = tsplib::read_tour(&dir.join(format!("tsplib/{name}.opt.tour"))).unwrap();
        assert_eq!(tour.len(), inst.coords.len(), "{name}");
        assert_eq!(Some(inst.tour_length(&tour)), tsplib::known_optimum(name), "{name}");
        let p = TourProblem::closed(&inst);
        p.check_tour(&tour).unwrap();
        assert_eq!(p.tour_length(&tour), inst.tour_length(&tour));
    }
}

#[test]
fn tsplib_tours_are_valid_and_never_below_the_optimum() {
    let Some(dir) = shared_or_skip("tsplib_tours_are_valid_and_never_below_the_optimum") else {
        return;
    };
    // The shared folder holds 15 of the instances whose optima the library lists.
    let here: Vec<(&str, u64)> = tsplib::KNOWN_OPTIMA
        .iter()
        .copied()
        .filter(|(name, _)| dir.join(format!("tsplib/{name}.tsp")).exists())
        .collect();
    assert_eq!(here.len(), 15, "TSPLIB files with a listed optimum in the shared folder");
    for (name, opt) in here {
        let inst = tsplib::read(&dir.join(format!("tsplib/{name}.tsp"))).unwrap();
        let p = TourProblem::closed(&inst);
        let s = IteratedLocalSearch::default().with_iterations(2000).with_seed(1);
        let r = s.solve(&p).unwrap();
        p.check_tour(&r.tour).unwrap();
        assert!(r.length >= opt as f64, "{name}: {} below the optimum {opt}", r.length);
        assert_eq!(r.length, r.length.round(), "{name}: TSPLIB lengths are integers");
        // A loose quality check (the benchmark measures the real figures).
        assert!(r.length <= 1.08 * opt as f64, "{name}: {} is more than 8 % above {opt}", r.length);
    }
}
