//! ③ ⑤ Bigraph and clusters: every plan checked against its own promises.

use reachplan::bigraph::{BigraphMode, Unreachable};
use reachplan::cluster::{best_window, circular_range};
use reachplan::cover::SolverKind;
use reachplan::glam::DVec3;
use reachplan::motion::trajectory::{DrillCycle, MotionParams};
use reachplan::plan::config::{BigraphConfig, ClusterConfig};
use reachplan::plan::{self, CoverPlacement, Outcome, PlanConfig, Stage};
use reachplan::reach::RobotFrame;
use reachplan::robot::wrap_angle;
use reachplan::task::{Target, Task, scenarios};

use crate::common::{ROLL_30, config_to, drill_robot as robot, plan as run};

/// Every test here stops after the cluster stage, with the tool tips on the holes (standoff 0:
/// the paper's placement problem; the default 0.04 m pre-pose standoff moves the tips off the
/// surface, and the wing then needs a fifth base pose for 2 holes).
fn config() -> PlanConfig {
    let c = config_to(Stage::Cluster);
    PlanConfig { standoff_m: 0.0, motion: MotionParams { drill_cycle: DrillCycle::Off, ..c.motion }, ..c }
}

/// Everything a plan promises, checked independently of how it was made.
fn check_plan(task: &Task, o: &Outcome) {
    let robot = robot();
    let frame = RobotFrame::of(&robot).unwrap();
    let p = &o.plan;
    let mut seen = vec![0usize; task.targets.len()];
    for c in &p.clusters {
        for &t in &c.targets {
            seen[t] += 1;
        }
    }
    for (t, n) in seen.iter().enumerate() {
        let expected = usize::from(!p.unreachable.contains(&t));
        assert_eq!(*n, expected, "target {t} is in {n} clusters");
    }
    let width = p.regions[0].azimuth_width;
    let base = robot.base.unwrap();
    for (k, c) in p.clusters.iter().enumerate() {
        // The base pose puts joint 1's axis on the floor point.
        let j1 = (c.base.iso() * frame.in_base()).translation;
        assert!((j1 - DVec3::new(c.floor_point[0], c.floor_point[1], 0.0)).length() < 1e-9);
        assert!(
            task.scene.footprint_collision(&base.footprint.corners(&c.base), base.height_m).is_none(),
            "cluster {k} collides"
        );
        for &t in &c.targets {
            let target = &task.targets[t];
            if let Some(az) = target.azimuth() {
                assert!(
                    wrap_angle(az - c.base.yaw).abs() <= 0.5 * width + 1e-9,
                    "cluster {k}: target {t} outside the azimuth reach"
                );
            }
            let configs = robot.ik_target(&c.base, target.position, target.direction, ROLL_30);
            assert!(
                !configs.is_empty(),
                "cluster {k}: target {} has no IK solution from its base",
                target.name
            );
            for q in &configs {
                let tool = robot.tool_pose(&c.base, &q.joints);
                assert!((tool.translation - target.position).length() < 1e-9);
                assert!(robot.arm.within_limits(&q.joints));
            }
        }
    }
    let bound = p.cover.lower_bound.expect("a cover certifies a lower bound");
    assert!(bound <= p.cover.cost + 1e-9);
    // The bound is on the grid's columns: the refinement may empty clusters beyond it.
    assert!(bound <= (p.clusters.len() + p.metrics.refined_away) as f64 + 1e-9);
}

#[test]
fn the_wing_task_needs_no_more_base_poses_than_the_paper() {
    let task = scenarios::wing();
    let o = run(&task, &config());
    check_plan(&task, &o);
    assert!(o.plan.unreachable.is_empty());
    // The paper reports 4 base poses for this task (LRg, 0.10 m grid, 0.05 m voxels).
    assert!(o.plan.clusters.len() <= 4, "{} clusters", o.plan.clusters.len());
}

#[test]
fn the_one_sided_task_needs_no_more_base_poses_than_the_paper() {
    let task = scenarios::wing_one_side();
    let o = run(&task, &config());
    check_plan(&task, &o);
    // The paper's Table II: 2 base poses.
    assert!(o.plan.clusters.len() <= 2, "{} clusters", o.plan.clusters.len());
}

#[test]
fn every_solver_and_both_bigraph_modes_give_valid_plans() {
    let task = scenarios::wing();
    for solver in [SolverKind::Greedy, SolverKind::Lpr, SolverKind::Lrg, SolverKind::Exact] {
        for mode in [BigraphMode::Geometric, BigraphMode::Exact] {
            let o = run(
                &task,
                &PlanConfig {
                    cluster: ClusterConfig { solver, ..ClusterConfig::default() },
                    bigraph: BigraphConfig { mode, grid_m: None },
                    // Without a localisation tolerance the post-check repairs only what IK
                    // cannot reach (with one it also moves targets to robust clusters).
                    base_tolerance: reachplan::robot::BaseTolerance::ZERO,
                    ..config()
                },
            );
            check_plan(&task, &o);
            if mode == BigraphMode::Exact {
                // Exact edges are IK-verified: the post-check has nothing to repair.
                assert_eq!(o.plan.metrics.ik_repairs, 0, "{solver}");
            }
            if o.plan.metrics.ik_repairs == 0 {
                // With azimuth-window columns the cover is the clustering, less the clusters the
                // refinement emptied.
                let m = &o.plan.metrics;
                assert_eq!(o.plan.cover.cost, (m.clusters + m.refined_away) as f64, "{solver} {mode:?}");
            }
        }
    }
    let o = run(
        &task,
        &PlanConfig {
            cluster: ClusterConfig {
                method: reachplan::cluster::ClusterMethod::CoverThenSplit,
                ..ClusterConfig::default()
            },
            ..config()
        },
    );
    check_plan(&task, &o);
}

#[test]
fn the_exact_bigraph_contains_the_geometric_one() {
    let task = scenarios::wing();
    let geometric = BigraphConfig { mode: BigraphMode::Geometric, grid_m: None };
    let geo = run(&task, &PlanConfig { bigraph: geometric, ..config() }).bigraph;
    let exact = run(
        &task,
        &PlanConfig { bigraph: BigraphConfig { mode: BigraphMode::Exact, grid_m: None }, ..config() },
    )
    .bigraph;
    assert!(exact.edges() > geo.edges());
    for t in 0..task.targets.len() {
        let e = exact.target_points.row(t);
        for f in geo.target_points.row(t) {
            assert!(
                e.contains(f),
                "target {t}: geometric edge to floor point {f} missing from the exact bigraph"
            );
        }
    }
}

#[test]
fn plans_are_deterministic() {
    let task = scenarios::wing();
    let a = run(&task, &config()).plan.to_json();
    let b = run(&task, &config()).plan.to_json();
    assert_eq!(a, b);
}

#[test]
fn unreachable_targets_are_listed_and_refused_unless_allowed() {
    let mut task = scenarios::wing();
    task.targets.push(Target {
        name: "far".into(),
        position: DVec3::new(5.0, 5.0, 0.9),
        direction: task.targets[0].direction,
    });
    task.targets.push(Target { name: "up".into(), position: DVec3::new(0.1, 0.0, 0.9), direction: DVec3::Z });
    let err = plan::run(&robot(), &task, &config(), &CoverPlacement, &|_, _, _| {}).unwrap_err();
    let reachplan::Error::UnreachableTargets { total, targets, .. } = &err else {
        panic!("not a reach error: {err}")
    };
    assert_eq!(*total, 338);
    assert_eq!(targets.iter().map(|t| t.target).collect::<Vec<_>>(), vec![336, 337]);
    let e = err.to_string();
    assert!(
        e.contains("2 of 338 targets cannot be reached")
            && e.contains("far (no free floor point")
            && e.contains("up (polar angle 0.0°"),
        "{e}"
    );
    let o = run(&task, &PlanConfig { allow_unreachable: true, ..config() });
    assert_eq!(o.plan.unreachable, vec![336, 337]);
    assert_eq!(o.plan.unreachable_reasons[0].why, Unreachable::NoFloorPoint);
    check_plan(&task, &o);
}

#[test]
fn the_bigraph_enumeration_matches_a_brute_force_scan() {
    let task = scenarios::wing();
    let geometric = BigraphConfig { mode: BigraphMode::Geometric, grid_m: None };
    let o = run(&task, &PlanConfig { bigraph: geometric, ..config() });
    let bg = &o.bigraph;
    let r = &o.plan.regions[0];
    for (t, target) in task.targets.iter().enumerate() {
        let phi = target.azimuth().unwrap();
        let u = DVec3::new(phi.cos(), phi.sin(), 0.0);
        let (inner, outer) = r.annulus_at(target.position.z).unwrap();
        let brute: Vec<u32> = (0..bg.floor.points.len() as u32)
            .filter(|&f| {
                let p = bg.floor.points[f as usize];
                let d = target.position - DVec3::new(p[0], p[1], target.position.z);
                let rho = (d - u * r.x_s).length();
                d.dot(u) >= r.x_min - 1e-9 && rho >= inner - 1e-9 && rho <= outer + 1e-9
            })
            .collect();
        assert_eq!(bg.target_points.row(t), brute.as_slice(), "target {t}");
    }
}

#[test]
fn circular_ranges_straddle_the_half_turn() {
    let deg = |v: &[f64]| v.iter().map(|d: &f64| d.to_radians()).collect::<Vec<_>>();
    let (start, width) = circular_range(&deg(&[170.0, -170.0, 175.0]));
    assert!((width.to_degrees() - 20.0).abs() < 1e-9);
    assert!((start.to_degrees() - 170.0).abs() < 1e-9);
    let (_, width) = circular_range(&deg(&[10.0, -10.0]));
    assert!((width.to_degrees() - 20.0).abs() < 1e-9);
    let (start, members) = best_window(&deg(&[0.0, 5.0, 90.0, 178.0, -178.0, -175.0]), 10f64.to_radians());
    assert_eq!(members.len(), 3);
    assert!((start.to_degrees() - 178.0).abs() < 1e-9);
}

#[test]
fn a_finer_grid_never_needs_more_clusters_than_the_lower_bound_allows() {
    let task = scenarios::wing();
    let o = run(
        &task,
        &PlanConfig { bigraph: BigraphConfig { grid_m: Some(0.05), ..BigraphConfig::default() }, ..config() },
    );
    check_plan(&task, &o);
}

#[test]
fn a_placement_method_of_the_users_own_is_what_the_pipeline_plans_with() {
    use reachplan::plan::{Placement, PlacementMethod};
    /// Every reachable target at its own cover cluster's base, but one cluster per target: a
    /// placement the pipeline must take as it is.
    struct OnePerTarget;
    impl PlacementMethod for OnePerTarget {
        fn name(&self) -> &'static str {
            "one-per-target"
        }
        fn place(
            &self,
            inputs: &reachplan::PlacementInputs,
            config: &PlanConfig,
        ) -> reachplan::Result<Placement> {
            let mut p = CoverPlacement.place(inputs, config)?;
            p.clusters.clusters = p
                .clusters
                .clusters
                .iter()
                .flat_map(|c| c.targets.iter().map(|&t| reachplan::Cluster { targets: vec![t], ..c.clone() }))
                .collect();
            Ok(p)
        }
    }
    let task = scenarios::wing_one_side();
    let o = plan::run(&robot(), &task, &config(), &OnePerTarget, &|_, _, _| {}).unwrap();
    assert_eq!(o.plan.clusters.len(), task.targets.len());
    check_plan(&task, &o);
}

/// The base's localisation error (#17): what the plan reports as robust is robust when sampled
/// densely, and a plan made without a tolerance is caught fragile.
mod robustness {
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use reachplan::bigraph::BigraphMode;
    use reachplan::motion::collision::CollisionModel;
    use reachplan::plan::config::BigraphConfig;
    use reachplan::plan::{PlanConfig, Stage};
    use reachplan::robot::{BasePose, BaseTolerance};
    use reachplan::task::{Task, scenarios};

    use crate::common::{ROLL_30, config_to, drill_robot, plan};

    /// Per target, how many of `samples` random poses inside the tolerance box around its base
    /// pose reach it with a collision-free configuration, the footprint (grown by the base
    /// margin, as the planner sees it) clear: `(target, poses that fail)` for each that fails any.
    fn sampled_failures(
        task: &Task,
        o: &reachplan::plan::Outcome,
        c: &PlanConfig,
        tol_of: impl Fn(usize) -> BaseTolerance,
        samples: usize,
    ) -> Vec<(usize, usize)> {
        let robot = drill_robot();
        let model = CollisionModel::new(&robot, &task.scene, c.collision).unwrap();
        let base = robot.base.unwrap();
        let footprint = base.footprint.grown(c.collision.base_margin_m);
        let mut rng = ChaCha8Rng::seed_from_u64(17);
        let mut out = Vec::new();
        for (k, cl) in o.plan.clusters.iter().enumerate() {
            let tol = tol_of(k);
            for &t in &cl.targets {
                let target = &task.targets[t];
                let tip = target.position - c.standoff_m * target.direction;
                let fails = (0..samples)
                    .filter(|_| {
                        let p = BasePose::new(
                            cl.base.x + rng.random_range(-tol.xy_m..=tol.xy_m),
                            cl.base.y + rng.random_range(-tol.xy_m..=tol.xy_m),
                            cl.base.yaw + rng.random_range(-tol.yaw_deg..=tol.yaw_deg).to_radians(),
                        );
                        let clear =
                            task.scene.footprint_collision(&footprint.corners(&p), base.height_m).is_none();
                        !(clear
                            && robot.reaches_with(&p, tip, target.direction, ROLL_30, |q| {
                                model.collides(&p, q).is_none()
                            }))
                    })
                    .count();
                if fails > 0 {
                    out.push((t, fails));
                }
            }
        }
        out
    }

    #[test]
    fn every_target_reported_robust_is_reached_from_64_random_poses_in_the_box() {
        for task in [scenarios::wing(), scenarios::wing_one_side()] {
            let c = config_to(Stage::Cluster);
            let o = plan(&task, &c);
            let r = &o.plan.metrics.robustness;
            assert_eq!(r.tolerance, BaseTolerance::default());
            let fragile: Vec<usize> = r.per_base.iter().flat_map(|b| b.fragile_targets.clone()).collect();
            assert_eq!(r.robust_targets + fragile.len(), r.targets);
            let failures: Vec<(usize, usize)> = sampled_failures(&task, &o, &c, |_| r.tolerance, 64)
                .into_iter()
                .filter(|(t, _)| !fragile.contains(t))
                .collect();
            assert!(
                failures.is_empty(),
                "{}: targets reported robust fail at sampled poses: {failures:?}",
                task.name
            );
            // The one-sided wing is robust throughout, on 1 base pose: the cover's 2 on the
            // grid, one emptied into the other moved off it.
            if task.name.contains("one") {
                assert_eq!((o.plan.clusters.len(), r.robust_targets), (1, 264), "{}", r.summary());
                assert_eq!((o.plan.cover.cost, o.plan.metrics.refined_away), (2.0, 1));
            }
        }
    }

    #[test]
    fn the_default_cover_asks_each_base_pose_for_robust_reach() {
        // The wing: without the tolerance the exact bigraph's 3 base poses leave targets fragile;
        // with it, the cover picks 3 that reach all 336 robustly, and proves 3 the fewest.
        let task = scenarios::wing();
        let c = config_to(Stage::Cluster);
        let o = plan(&task, &c);
        let r = &o.plan.metrics.robustness;
        assert_eq!((o.plan.clusters.len(), r.robust_targets, r.targets), (3, 336, 336), "{}", r.summary());
        assert_eq!(o.plan.cover.lower_bound, Some(3.0));
        assert_eq!(o.plan.metrics.ik_repairs, 0, "the post-check found nothing to move");
        let plain = plan(&task, &PlanConfig { base_tolerance: BaseTolerance::ZERO, ..c.clone() });
        let p = &plain.plan.metrics.robustness;
        assert!(p.robust_targets < p.targets, "{}", p.summary());
        assert!(!sampled_failures(&task, &plain, &c, |_| BaseTolerance::default(), 64).is_empty());
    }

    #[test]
    fn the_refinement_never_loses_a_target_nor_its_robust_reach() {
        // With the refinement off, the one-sided wing keeps the cover's 2 base poses; with it,
        // the same targets on 1, every one still robust.
        let task = scenarios::wing_one_side();
        let on = config_to(Stage::Cluster);
        let mut off = on.clone();
        off.cluster.refine = false;
        let (a, b) = (plan(&task, &off), plan(&task, &on));
        assert_eq!((a.plan.clusters.len(), b.plan.clusters.len()), (2, 1));
        let targets = |o: &reachplan::plan::Outcome| {
            let mut t: Vec<usize> = o.plan.clusters.iter().flat_map(|c| c.targets.clone()).collect();
            t.sort_unstable();
            t
        };
        assert_eq!(targets(&a), targets(&b));
        let (ra, rb) = (&a.plan.metrics.robustness, &b.plan.metrics.robustness);
        assert_eq!((ra.robust_targets, rb.robust_targets), (264, 264));
        // Off the grid: joint 1's axis is on no floor point.
        let g = task.scene.floor.grid_m;
        let [x, y] = b.plan.clusters[0].floor_point;
        let off_grid = |v: f64, o: f64| ((v - o) / g - ((v - o) / g).round()).abs() > 1e-6;
        assert!(off_grid(x, task.scene.floor.x_m[0]) || off_grid(y, task.scene.floor.y_m[0]), "{x}, {y}");
    }

    #[test]
    fn moving_the_poses_for_margin_widens_what_they_survive_and_loses_no_target() {
        // The wing's 3 poses survive the tolerance itself (±2 cm, ±1°) as the cover picks them;
        // moved for margin, each survives at least that and the three together more, the same
        // targets each, and what each is said to survive holds at 64 random poses per target.
        let task = scenarios::wing();
        let c = config_to(Stage::Cluster);
        let mut m = c.clone();
        m.cluster.maximise_margin = true;
        let (a, b) = (plan(&task, &c), plan(&task, &m));
        let targets = |o: &reachplan::plan::Outcome| {
            o.plan.clusters.iter().map(|c| c.targets.clone()).collect::<Vec<_>>()
        };
        assert_eq!(targets(&a), targets(&b));
        assert_eq!((a.plan.metrics.moved_for_margin, b.plan.metrics.moved_for_margin), (0, 3));
        let survives = |o: &reachplan::plan::Outcome| -> Vec<BaseTolerance> {
            let per_base = &o.plan.metrics.robustness.per_base;
            (0..o.plan.clusters.len())
                .map(|k| per_base.iter().find(|r| r.cluster == k).unwrap().survives)
                .collect()
        };
        let (sa, sb) = (survives(&a), survives(&b));
        for (k, (x, y)) in sa.iter().zip(&sb).enumerate() {
            assert!(
                y.xy_m >= x.xy_m - 1e-12 && y.xy_m >= BaseTolerance::default().xy_m,
                "pose {k}: {x:?} → {y:?}"
            );
        }
        let total = |s: &[BaseTolerance]| s.iter().map(|t| t.xy_m).sum::<f64>();
        assert!(total(&sb) > total(&sa) + 0.01, "{sa:?} → {sb:?}");
        assert_eq!(b.plan.metrics.robustness.robust_targets, 336);
        let failures = sampled_failures(&task, &b, &m, |k| sb[k], 64);
        assert!(
            failures.is_empty(),
            "targets fail inside the box each pose is said to survive: {failures:?}"
        );
    }

    #[test]
    fn a_plan_made_without_a_tolerance_on_the_exact_bigraph_is_caught_fragile() {
        // The negative control: 3 base poses on the exact bigraph at 0.05 m, the first 5 cm
        // nearer the table than the geometric plan's, with no tolerance.
        let task = scenarios::wing();
        let c = PlanConfig {
            base_tolerance: BaseTolerance::ZERO,
            bigraph: BigraphConfig { mode: BigraphMode::Exact, grid_m: Some(0.05) },
            ..config_to(Stage::Cluster)
        };
        let o = plan(&task, &c);
        assert_eq!(o.plan.clusters.len(), 3);
        let r = &o.plan.metrics.robustness;
        assert!(r.robust_targets < r.targets, "{}", r.summary());
        let failures = sampled_failures(&task, &o, &c, |_| BaseTolerance::default(), 64);
        assert!(failures.len() > 100, "only {} targets fail at sampled poses", failures.len());
    }
}
