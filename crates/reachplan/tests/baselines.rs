//! Table II's baselines: each plans both wing tasks into a valid plan (every target visited
//! once, reached by FK within its limits, collision-free, footprints clear), deterministically.

use reachplan::baselines::sphere;
use reachplan::compare::Method;
use reachplan::motion::collision::CollisionModel;
use reachplan::plan::{Outcome, PlanConfig, Stage};
use reachplan::robot::presets;
use reachplan::task::{Task, scenarios};

use crate::common::{cache_dir, config_to, plan_with};
use crate::sequencing::check_sequence;

fn baseline(task: &Task, method: Method, stage: Stage) -> Outcome {
    plan_with(task, &config_to(stage), method)
}

/// Every visit's configuration is collision-free and every base footprint clears the scene.
fn check_free(task: &Task, o: &Outcome) {
    let robot = presets::preset("vs087-ridgeback-drill").unwrap();
    let params = reachplan::motion::collision::CollisionParams {
        tip_exempt_m: reachplan::plan::BIT_LENGTH_M,
        ..PlanConfig::default().collision
    };
    let model = CollisionModel::new(&robot, &task.scene, params).unwrap();
    let base = robot.base.unwrap();
    for c in &o.plan.clusters {
        assert!(task.scene.footprint_collision(&base.footprint.corners(&c.base), base.height_m).is_none());
    }
    for v in o.plan.visits.as_ref().unwrap() {
        let at = o.plan.clusters[v.cluster].base;
        assert!(model.collides(&at, &v.joints).is_none(), "visit of target {} collides", v.target);
    }
}

#[test]
fn both_baselines_plan_both_wing_tasks_validly() {
    // The full wing has azimuths other than 0 (its tilted holes and its back side).
    for (task, method) in ["wing-one-side", "wing"].iter().flat_map(|t| {
        [Method::SphereClustering, Method::ClusterRtsp].map(|m| (scenarios::scenario(t).unwrap(), m))
    }) {
        let o = baseline(&task, method, Stage::Sequence);
        assert!(o.plan.unreachable.is_empty(), "{method:?} lost {:?}", o.plan.unreachable);
        check_sequence(&task, &o);
        check_free(&task, &o);
        let b = o.plan.metrics.method.as_ref().expect("the method's figures");
        assert_eq!(b.method, method.name());
        assert_eq!(o.plan.cover.solver, method.name());
        assert_eq!(o.plan.cover.lower_bound, None, "a baseline certifies no bound");
        // Clusters partition the targets.
        let mut all: Vec<usize> = o.plan.clusters.iter().flat_map(|c| c.targets.iter().copied()).collect();
        all.sort_unstable();
        assert_eq!(all, (0..task.targets.len()).collect::<Vec<_>>(), "{method:?} on {}", task.name);
    }
}

#[test]
fn cluster_rtsp_splits_its_configuration_clusters_into_base_poses() {
    let task = scenarios::scenario("wing-one-side").unwrap();
    let o = baseline(&task, Method::ClusterRtsp, Stage::Sequence);
    let figures = &o.plan.metrics.method.as_ref().unwrap().figures;
    let s: reachplan::baselines::cluster_rtsp::RtspStats =
        serde_json::from_value(figures["cluster_rtsp"].clone()).expect("Cluster-RTSP statistics");
    // X-means of the final clustering keeps between 3 and 40 clusters; each needs ≥ 1 base pose.
    assert!((3..=40).contains(&s.configuration_clusters), "{s:?}");
    assert!(o.plan.clusters.len() >= s.configuration_clusters);
    assert!(s.configurations >= task.targets.len() && s.selection_rounds >= 1);
    // Deterministic: the same seed gives the same plan.
    let again = baseline(&task, Method::ClusterRtsp, Stage::Sequence);
    assert_eq!(again.plan.to_json(), o.plan.to_json());
}

#[test]
fn the_sphere_is_inside_the_valid_voxels_and_as_large_as_they_allow() {
    let robot = presets::preset("vs087-ridgeback-drill").unwrap();
    let params = reachplan::reach::ReachParams::default();
    let cache = cache_dir();
    let (db, _) = reachplan::reach::file::load_or_build(&robot, &params, &cache, &|_, _| {}).unwrap();
    let ball = sphere::largest_ball(&db).expect("valid voxels");
    assert!(ball.radius_m > 0.1, "{ball:?}");
    let g = db.grid;
    let v = g.voxel_m;
    let mut blocked_just_outside = false;
    for k in 0..g.nz {
        for j in 0..g.ny {
            for i in 0..g.nx {
                let d = (g.center(i, j, k) - ball.centre).length();
                let valid = db.is_valid(g.index(i, j, k));
                if d <= ball.radius_m {
                    assert!(valid, "voxel ({i}, {j}, {k}) inside the ball is not valid");
                }
                blocked_just_outside |= !valid && d <= ball.radius_m + 1.5 * v;
            }
        }
    }
    // The ball is maximal up to the voxel size: an invalid voxel lies just beyond it (or the grid
    // ends there).
    let near_edge = [ball.centre.x, ball.centre.z].iter().any(|c| *c < ball.radius_m + 1.5 * v);
    assert!(blocked_just_outside || near_edge, "{ball:?}");
}

#[test]
fn a_baseline_plans_through_motion() {
    let task = scenarios::scenario("wing-one-side").unwrap();
    let o = baseline(&task, Method::SphereClustering, Stage::Motion);
    let m = o.plan.metrics.motion.as_ref().expect("motion");
    assert!(m.unplanned_moves.is_empty(), "{:?}", m.unplanned_moves);
    assert!(m.motion_time_s > 0.0);
}
