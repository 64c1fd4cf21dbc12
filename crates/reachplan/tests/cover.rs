//! ④ Set cover: the same suite against every solver, hand-made instances with known optima,
//! OR-Library instances (when `../shared/data` is present) and property tests.

use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use reachplan::cover::exact::Exact;
use reachplan::cover::greedy::Greedy;
use reachplan::cover::lagrangian::Lagrangian;
use reachplan::cover::lp_rounding::LpRounding;
use reachplan::cover::{CoverProblem, CoverResult, CoverSolver, Limits, Status, orlib};

use crate::common::shared_or_skip;

/// Best-known weighted costs of the OR-Library instances (all proven optimal except NRE2 and
/// NRG/NRH, per `../shared/data/orlib-scp/README.md`), and the unicost medians used there.
const KNOWN: [(&str, f64, bool, f64); 65] = [
    ("scp41", 429.0, true, 38.0),
    ("scp42", 512.0, true, 37.0),
    ("scp43", 516.0, true, 38.0),
    ("scp44", 494.0, true, 38.0),
    ("scp45", 512.0, true, 38.0),
    ("scp46", 560.0, true, 37.0),
    ("scp47", 430.0, true, 38.0),
    ("scp48", 492.0, true, 37.0),
    ("scp49", 641.0, true, 38.0),
    ("scp410", 514.0, true, 38.0),
    ("scp51", 253.0, true, 34.0),
    ("scp52", 302.0, true, 34.0),
    ("scp53", 226.0, true, 34.0),
    ("scp54", 242.0, true, 34.0),
    ("scp55", 211.0, true, 34.0),
    ("scp56", 213.0, true, 34.0),
    ("scp57", 293.0, true, 34.0),
    ("scp58", 288.0, true, 34.0),
    ("scp59", 279.0, true, 35.0),
    ("scp510", 265.0, true, 34.0),
    ("scp61", 138.0, true, 21.0),
    ("scp62", 146.0, true, 20.0),
    ("scp63", 145.0, true, 21.0),
    ("scp64", 131.0, true, 20.0),
    ("scp65", 161.0, true, 21.0),
    ("scpa1", 253.0, true, 38.0),
    ("scpa2", 252.0, true, 38.0),
    ("scpa3", 232.0, true, 38.0),
    ("scpa4", 234.0, true, 37.0),
    ("scpa5", 236.0, true, 38.0),
    ("scpb1", 69.0, true, 22.0),
    ("scpb2", 76.0, true, 22.0),
    ("scpb3", 80.0, true, 22.0),
    ("scpb4", 79.0, true, 22.0),
    ("scpb5", 72.0, true, 22.0),
    ("scpc1", 227.0, true, 43.0),
    ("scpc2", 219.0, true, 43.0),
    ("scpc3", 243.0, true, 43.0),
    ("scpc4", 219.0, true, 43.0),
    ("scpc5", 215.0, true, 43.0),
    ("scpd1", 60.0, true, 24.0),
    ("scpd2", 66.0, true, 24.0),
    ("scpd3", 72.0, true, 24.0),
    ("scpd4", 62.0, true, 24.0),
    ("scpd5", 61.0, true, 24.0),
    ("scpnre1", 29.0, true, 16.0),
    ("scpnre2", 30.0, false, 16.0),
    ("scpnre3", 27.0, true, 16.0),
    ("scpnre4", 28.0, true, 16.0),
    ("scpnre5", 28.0, true, 16.0),
    ("scpnrf1", 14.0, true, 10.0),
    ("scpnrf2", 15.0, true, 10.0),
    ("scpnrf3", 14.0, true, 10.0),
    ("scpnrf4", 14.0, true, 10.0),
    ("scpnrf5", 13.0, true, 10.0),
    ("scpnrg1", 176.0, false, 61.0),
    ("scpnrg2", 154.0, false, 61.0),
    ("scpnrg3", 166.0, false, 61.0),
    ("scpnrg4", 168.0, false, 61.0),
    ("scpnrg5", 168.0, false, 61.0),
    ("scpnrh1", 63.0, false, 34.0),
    ("scpnrh2", 63.0, false, 34.0),
    ("scpnrh3", 59.0, false, 34.0),
    ("scpnrh4", 58.0, false, 34.0),
    ("scpnrh5", 55.0, false, 34.0),
];

fn known(name: &str) -> (f64, bool) {
    let k = KNOWN.iter().find(|k| k.0 == name).unwrap();
    (k.1, k.2)
}

fn quick() -> Limits {
    Limits::default().with_time_limit_s(5.0).unwrap().with_seed(7)
}

/// Every solver, with short limits.
fn solvers() -> Vec<Box<dyn CoverSolver>> {
    solvers_with(quick())
}

fn solvers_with(limits: Limits) -> Vec<Box<dyn CoverSolver>> {
    vec![
        Box::new(Greedy),
        Box::new(LpRounding::new(limits)),
        Box::new(Lagrangian::new(limits).with_local_search_steps(20_000)),
        Box::new(Exact::new(limits)),
    ]
}

/// The checks every result must pass. `opt`: the known optimum, if any.
fn check(solver: &dyn CoverSolver, p: &CoverProblem, r: &CoverResult, opt: Option<f64>) {
    let name = solver.name();
    assert!(p.is_cover(&r.columns) || matches!(r.status, Status::Infeasible { .. }), "{name}: not a cover");
    assert!(r.columns.windows(2).all(|w| w[0] < w[1]), "{name}: columns not sorted/unique");
    assert!(r.columns.iter().all(|&j| j < p.n_cols()), "{name}: column out of range");
    assert!((p.cover_cost(&r.columns) - r.cost).abs() < 1e-9, "{name}: cost does not match its columns");
    assert!(r.lower_bound <= r.cost + 1e-9, "{name}: bound {} above cost {}", r.lower_bound, r.cost);
    assert!(r.gap >= 0.0 && r.gap <= 1.0, "{name}: gap {}", r.gap);
    if let Some(opt) = opt {
        assert!(r.lower_bound <= opt + 1e-6, "{name}: bound {} above the optimum {opt}", r.lower_bound);
        assert!(r.cost >= opt - 1e-6, "{name}: cost {} below the optimum {opt}", r.cost);
    }
    if r.status == Status::Optimal {
        assert!(r.cost - r.lower_bound < 1e-6, "{name}: optimal with a gap");
        if let Some(opt) = opt {
            assert!(
                (r.cost - opt).abs() < 1e-6,
                "{name}: claims optimal at {} but the optimum is {opt}",
                r.cost
            );
        }
    }
}

/// The optimum of a small problem by enumeration (`None` if infeasible).
fn brute_force(p: &CoverProblem) -> Option<f64> {
    let n = p.n_cols();
    assert!(n <= 16);
    let mut best: Option<f64> = None;
    for mask in 0u32..(1 << n) {
        let cols: Vec<usize> = (0..n).filter(|&j| mask >> j & 1 == 1).collect();
        if p.is_cover(&cols) {
            let c = p.cover_cost(&cols);
            if best.is_none_or(|b| c < b) {
                best = Some(c);
            }
        }
    }
    best
}

fn tiny_instances() -> Vec<(CoverProblem, f64)> {
    vec![
        // Greedy takes the big set first and pays 3; the optimum is the two halves.
        (
            CoverProblem::from_columns(
                6,
                &[vec![0, 1, 2], vec![3, 4, 5], vec![0, 1, 2, 3], vec![4], vec![5]],
                vec![1.0, 1.0, 1.0, 0.6, 0.6],
            )
            .unwrap(),
            2.0,
        ),
        // Unicost: a triangle's edges covering its three vertices need two sets.
        (CoverProblem::from_columns_unicost(3, &[vec![0, 1], vec![1, 2], vec![0, 2]]).unwrap(), 2.0),
        // Fractional costs and a zero-cost column.
        (
            CoverProblem::from_columns(
                4,
                &[vec![0, 1], vec![2], vec![3], vec![1, 2, 3]],
                vec![0.5, 0.0, 0.25, 2.0],
            )
            .unwrap(),
            0.75,
        ),
        // One row, many columns.
        (CoverProblem::from_columns(1, &[vec![0], vec![0], vec![0]], vec![3.0, 2.0, 5.0]).unwrap(), 2.0),
        // The LP optimum (1.5, all halves) is below the integer optimum 2.
        (CoverProblem::from_columns_unicost(3, &[vec![0, 1], vec![1, 2], vec![0, 2], vec![0]]).unwrap(), 2.0),
        // No rows.
        (CoverProblem::from_columns(0, &[Vec::<usize>::new(), Vec::new()], vec![1.0, 1.0]).unwrap(), 0.0),
    ]
}

#[test]
fn every_solver_on_tiny_instances() {
    for (p, opt) in tiny_instances() {
        assert_eq!(brute_force(&p), Some(opt));
        for s in solvers() {
            let r = s.solve(&p);
            check(s.as_ref(), &p, &r, Some(opt));
            if s.name() == "exact" || s.name() == "lrg" {
                assert_eq!(r.cost, opt, "{}", s.name());
            }
        }
        let r = Exact::default().solve(&p);
        assert_eq!(r.status, Status::Optimal);
    }
}

#[test]
fn every_solver_names_the_uncoverable_rows() {
    // Rows 1 and 3 are in no set.
    let p = CoverProblem::from_columns(5, &[vec![0, 2], vec![2, 4], vec![4]], vec![1.0, 1.0, 1.0]).unwrap();
    assert_eq!(p.uncoverable_rows(), vec![1, 3]);
    for s in solvers() {
        let r = s.solve(&p);
        assert_eq!(r.status, Status::Infeasible { rows: vec![1, 3] }, "{}", s.name());
        assert_eq!(p.uncovered_rows(&r.columns), vec![1, 3], "{}", s.name());
        check(s.as_ref(), &p, &r, None);
        assert_eq!(r.status.name(), "infeasible");
    }
}

#[test]
fn every_solver_is_deterministic_for_a_seed() {
    let p = random_problem(&mut ChaCha8Rng::seed_from_u64(3), 60, 300, 0.06, false);
    for s in solvers() {
        let a = s.solve(&p);
        let b = s.solve(&p);
        assert_eq!(a.columns, b.columns, "{}", s.name());
        assert_eq!(a.lower_bound, b.lower_bound, "{}", s.name());
        assert_eq!(a.iterations, b.iterations, "{}", s.name());
        check(s.as_ref(), &p, &a, None);
    }
}

#[test]
fn limits_stop_the_search_and_say_so() {
    let p = random_problem(&mut ChaCha8Rng::seed_from_u64(5), 80, 400, 0.05, true);
    let lim = Limits::default().with_iteration_limit(1).unwrap();
    let r = Exact::new(lim).solve(&p);
    check(&Exact::new(lim), &p, &r, None);
    assert!(matches!(r.status, Status::IterationLimit | Status::Optimal), "{:?}", r.status);
    let r = Lagrangian::new(lim).with_local_search_steps(0).solve(&p);
    assert!(matches!(r.status, Status::IterationLimit | Status::Optimal), "{:?}", r.status);
    let gap = Limits::default().with_relative_gap(0.5).unwrap();
    let r = Lagrangian::new(gap).solve(&p);
    assert!(matches!(r.status, Status::GapReached | Status::Optimal), "{:?}", r.status);
    assert!(r.gap <= 0.5);
    let r = Exact::new(gap).solve(&p);
    assert!(matches!(r.status, Status::GapReached | Status::Optimal), "{:?}", r.status);
    assert!(r.gap <= 0.5);
    check(&Exact::new(gap), &p, &r, None);
}

/// A random coverable problem: each column covers each row with probability `density`, and each
/// row gets at least one column.
fn random_problem(rng: &mut ChaCha8Rng, m: usize, n: usize, density: f64, unicost: bool) -> CoverProblem {
    let mut cols: Vec<Vec<usize>> =
        (0..n).map(|_| (0..m).filter(|_| rng.random_bool(density)).collect()).collect();
    for i in 0..m {
        if !cols.iter().any(|c| c.contains(&i)) {
            let j = rng.random_range(0..n);
            cols[j].push(i);
        }
    }
    let costs = (0..n).map(|_| if unicost { 1.0 } else { rng.random_range(1..=100) as f64 }).collect();
    CoverProblem::from_columns(m, &cols, costs).unwrap()
}

fn small_problem() -> impl Strategy<Value = CoverProblem> {
    (1usize..9, 1usize..13, any::<u64>(), any::<bool>()).prop_map(|(m, n, seed, unicost)| {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        random_problem(&mut rng, m, n, 0.3, unicost)
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn random_instances_give_valid_covers_and_exact_is_never_beaten(p in small_problem()) {
        let opt = brute_force(&p).unwrap();
        let exact = Exact::new(quick()).solve(&p);
        check(&Exact::new(quick()), &p, &exact, Some(opt));
        prop_assert_eq!(exact.status, Status::Optimal);
        prop_assert!((exact.cost - opt).abs() < 1e-9);
        for s in solvers() {
            let r = s.solve(&p);
            check(s.as_ref(), &p, &r, Some(opt));
            prop_assert!(r.cost >= exact.cost - 1e-9);
        }
    }

    /// Larger random instances than the brute force can check, through `SolverKind` as the
    /// plan calls the solvers: every row is covered by a chosen column, the cost is the chosen
    /// columns' and the bound is below it.
    #[test]
    fn every_named_solver_covers_every_row(
        m in 10usize..60,
        n in 10usize..120,
        density in 0.03f64..0.3,
        seed in any::<u64>(),
        unicost in any::<bool>(),
    ) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let p = random_problem(&mut rng, m, n, density, unicost);
        for name in <reachplan::cover::SolverKind as reachplan::choice::Choice>::ALL {
            let s = name.solver(quick().with_time_limit_s(2.0).unwrap());
            let r = s.solve(&p);
            prop_assert!(!matches!(r.status, Status::Infeasible { .. }), "{}: a coverable problem is infeasible", name);
            for i in 0..m {
                prop_assert!(
                    p.row(i).iter().any(|&j| r.columns.binary_search(&(j as usize)).is_ok()),
                    "{}: row {} is not covered", name, i
                );
            }
            check(s.as_ref(), &p, &r, None);
        }
    }

    #[test]
    fn builders_agree(p in small_problem()) {
        let cols: Vec<Vec<usize>> = (0..p.n_cols()).map(|j| p.column(j).iter().map(|&i| i as usize).collect()).collect();
        let rows: Vec<Vec<usize>> = (0..p.n_rows()).map(|i| p.row(i).iter().map(|&j| j as usize).collect()).collect();
        let a = CoverProblem::from_columns(p.n_rows(), &cols, p.costs().to_vec()).unwrap();
        let b = CoverProblem::from_rows(&rows, p.costs().to_vec()).unwrap();
        prop_assert_eq!(&a, &p);
        prop_assert_eq!(&b, &p);
    }
}

fn orlib(dir: &std::path::Path, name: &str) -> CoverProblem {
    orlib::read_scp(&dir.join(format!("orlib-scp/{name}.txt"))).unwrap()
}

#[test]
fn orlib_reader_counts_match_the_published_nonzeros() {
    let Some(dir) = shared_or_skip("cover::orlib_reader_counts_match_the_published_nonzeros") else { return };
    for (name, m, n, nnz) in [
        ("scp41", 200, 1000, 4009),
        ("scpa1", 300, 3000, 18091),
        ("scpd1", 400, 4000, 80143),
        ("scpnre1", 500, 5000, 249448),
    ] {
        let p = orlib(&dir, name);
        assert_eq!((p.n_rows(), p.n_cols(), p.nnz()), (m, n, nnz), "{name}");
        assert!(p.uncoverable_rows().is_empty());
        assert!(p.has_integral_costs());
    }
}

#[test]
fn exact_proves_every_scp4_instance_optimal() {
    let Some(dir) = shared_or_skip("cover::exact_proves_every_scp4_instance_optimal") else { return };
    for k in 1..=10 {
        let name = format!("scp4{k}");
        let p = orlib(&dir, &name);
        let (best, _) = known(&name);
        let s = Exact::new(Limits::default().with_time_limit_s(60.0).unwrap());
        let r = s.solve(&p);
        check(&s, &p, &r, Some(best));
        assert_eq!(r.status, Status::Optimal, "{name}");
        assert_eq!(r.cost, best, "{name}");
    }
}

#[test]
fn every_solver_on_orlib_instances() {
    let Some(dir) = shared_or_skip("cover::every_solver_on_orlib_instances") else { return };
    for name in ["scp41", "scp61", "scpa1"] {
        let p = orlib(&dir, name);
        let (best, proven) = known(name);
        let opt = proven.then_some(best);
        for s in solvers() {
            let r = s.solve(&p);
            check(s.as_ref(), &p, &r, opt);
            assert!(r.cost <= 1.25 * best, "{name} {}: {}", s.name(), r.cost);
        }
        // Unit costs: no proven optimum, but the bound must stay below the best known cover.
        let u = p.with_unit_costs();
        let unicost_best = KNOWN.iter().find(|k| k.0 == name).unwrap().3;
        for s in solvers_with(Limits::default().with_time_limit_s(0.5).unwrap()) {
            let r = s.solve(&u);
            check(s.as_ref(), &u, &r, None);
            assert!(r.lower_bound <= unicost_best, "{name} {}: bound {}", s.name(), r.lower_bound);
        }
    }
}

#[test]
fn lrg_is_deterministic_on_an_orlib_instance() {
    let Some(dir) = shared_or_skip("cover::lrg_is_deterministic_on_an_orlib_instance") else { return };
    let p = orlib(&dir, "scp51");
    let s = Lagrangian::new(Limits::default().with_time_limit_s(30.0).unwrap().with_seed(11));
    let a = s.solve(&p);
    let b = s.solve(&p);
    assert_eq!(a, CoverResult { time_s: a.time_s, ..b });
}

#[test]
fn the_unit_cost_lagrangian_bound_reaches_the_lp_bound_on_scpnrg1() {
    let Some(dir) = shared_or_skip("cover::the_unit_cost_lagrangian_bound_reaches_the_lp_bound_on_scpnrg1")
    else {
        return;
    };
    // The root phase prices every column for unit costs; with each row's 10 cheapest columns as
    // a core the bound stalled at 30. The LP optimum is 36.15 (#19), 37 rounded up; the
    // iteration limit ends the run, not the clock.
    let p = orlib(&dir, "scpnrg1").with_unit_costs();
    let limits = Limits::default().with_time_limit_s(120.0).unwrap().with_iteration_limit(1500).unwrap();
    let r = Lagrangian::new(limits).with_local_search_steps(0).solve(&p);
    assert!(p.is_cover(&r.columns));
    assert!(r.lower_bound >= 37.0, "bound {} below the rounded LP bound 37", r.lower_bound);
    assert!(r.lower_bound <= 60.0, "bound {} above the best known cover 60", r.lower_bound);
}

#[test]
fn the_weighted_lagrangian_bound_reaches_the_lp_bound_on_scpnrf1() {
    let Some(dir) = shared_or_skip("cover::the_weighted_lagrangian_bound_reaches_the_lp_bound_on_scpnrf1")
    else {
        return;
    };
    // The root phase prices a core for weighted costs, which held the bound at 7; the bound
    // phase after the search prices every column. The LP optimum is 8.80, 9 rounded up. The run
    // completes its schedule (about 1.5 s here), so the clock does not end it.
    let p = orlib(&dir, "scpnrf1");
    let r = Lagrangian::new(Limits::default().with_time_limit_s(120.0).unwrap()).solve(&p);
    assert!(p.is_cover(&r.columns));
    assert!(r.lower_bound >= 9.0, "bound {} below the rounded LP bound 9", r.lower_bound);
    assert!(r.cost <= 14.0, "cover {} worse than the best known 14", r.cost);
}

#[test]
fn the_lp_optima_fixture_covers_orlib_and_bounds_lrg_from_above() {
    // Every instance has both variants, and the weighted scp41's LP is integral (429).
    let rows: Vec<&str> = orlib::LP_OPTIMA.lines().skip(1).collect();
    assert_eq!(rows.len(), 130, "65 instances × 2 variants");
    assert_eq!(orlib::lp_optimum("scp41", false), Some(429.0));
    assert!(orlib::lp_optimum("scpnrg1", true).is_some_and(|v| (v - 36.15).abs() < 0.01));
    let Some(dir) = shared_or_skip("cover::the_lp_optima_fixture_covers_orlib_and_bounds_lrg_from_above")
    else {
        return;
    };
    // A Lagrangian bound never exceeds the LP optimum (rounded up for integral costs), and the
    // LP never exceeds a cover.
    for name in ["scp41", "scp48", "scpa1"] {
        for unit in [false, true] {
            let p = orlib(&dir, name);
            let p = if unit { p.with_unit_costs() } else { p };
            let lp = orlib::lp_optimum(name, unit).unwrap();
            let r = Lagrangian::new(Limits::default().with_iteration_limit(3000).unwrap()).solve(&p);
            assert!(
                r.lower_bound <= (lp - 1e-6).ceil(),
                "{name} {unit}: bound {} above the LP {lp}",
                r.lower_bound
            );
            assert!(lp <= r.cost + 1e-9, "{name} {unit}: LP {lp} above the cover {}", r.cost);
        }
    }
}
