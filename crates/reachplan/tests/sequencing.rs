//! ⑥ Sequencing a plan: visits reach their targets, tours are permutations, costs add up.

use reachplan::motion::trajectory::{DrillCycle, MotionParams};
use reachplan::plan::config::SequenceConfig;
use reachplan::plan::{Outcome, PlanConfig, Stage};
use reachplan::robot::presets;
use reachplan::sequence::base_motion::travel_time;
use reachplan::sequence::config_path::JointMetric;
use reachplan::sequence::plan::TargetTour;
use reachplan::task::{Task, scenarios};

use crate::common::{config_to, plan as run};

/// The sequencing tests stop after the sequence stage.
fn config() -> PlanConfig {
    config_to(Stage::Sequence)
}

/// The plan's visits put the tool tip at each target's pre-pose (its `standoff_m` before it).
pub(crate) fn check_sequence(task: &Task, o: &Outcome) {
    let standoff = o.plan.standoff_m;
    let robot = presets::preset("vs087-ridgeback-drill").unwrap();
    let p = &o.plan;
    let order = p.base_tour.as_ref().expect("a base tour");
    let mut sorted = order.clone();
    sorted.sort_unstable();
    assert_eq!(
        sorted,
        (0..p.clusters.len()).collect::<Vec<_>>(),
        "the base tour is a permutation of the clusters"
    );
    let visits = p.visits.as_ref().expect("visits");
    // Grouped by cluster in base-tour order; every planned target exactly once.
    let groups: Vec<usize> = visits.iter().map(|v| v.cluster).fold(Vec::new(), |mut g, c| {
        if g.last() != Some(&c) {
            g.push(c);
        }
        g
    });
    assert_eq!(&groups, order);
    let mut seen = vec![0; task.targets.len()];
    for v in visits {
        seen[v.target] += 1;
        assert!(p.clusters[v.cluster].targets.contains(&v.target));
        let target = &task.targets[v.target];
        let tool = robot.tool_pose(&p.clusters[v.cluster].base, &v.joints);
        let want = target.position - standoff * target.direction;
        assert!(
            (tool.translation - want).length() < 1e-4,
            "{}: tip off by {}",
            target.name,
            (tool.translation - want).length()
        );
        assert!(tool.z_axis().angle_between(target.direction) < 1e-3, "{}: direction off", target.name);
        assert!(robot.arm.within_limits(&v.joints));
    }
    for (t, n) in seen.iter().enumerate() {
        assert_eq!(*n, usize::from(!p.unreachable.contains(&t)), "target {t}");
    }
    // The configuration cost is the metric summed along home → visits → home per cluster:
    // reachplan's sequencing costs moves by their rest-to-rest time under the motion's limits
    // (the full ones here), Cluster-RTSP by RoboTSP's max-time.
    let m = p.metrics.sequence.as_ref().unwrap();
    let metric = match m.configuration_metric.as_ref().unwrap() {
        JointMetric::MaxTime { .. } => JointMetric::MaxTime { velocity: robot.arm.velocity_limits.unwrap() },
        JointMetric::RestToRest { .. } => JointMetric::RestToRest {
            velocity: robot.arm.velocity_limits.unwrap(),
            acceleration: robot.arm.acceleration_limits.unwrap(),
        },
        other => panic!("unexpected metric {other:?}"),
    };
    let mut cost = 0.0;
    for &c in order {
        let mut prev = robot.home.arm;
        for v in visits.iter().filter(|v| v.cluster == c) {
            cost += metric.cost(&prev, &v.joints);
            prev = v.joints;
        }
        cost += metric.cost(&prev, &robot.home.arm);
    }
    assert!((cost - m.configuration_cost).abs() < 1e-9, "{cost} vs {}", m.configuration_cost);
    // Base travel adds up along home → tour → home.
    let limits = robot.base.unwrap().limits;
    let mut prev = robot.home.base;
    let mut time = 0.0;
    for &c in order {
        time += travel_time(&prev, &p.clusters[c].base, &limits);
        prev = p.clusters[c].base;
    }
    time += travel_time(&prev, &robot.home.base, &limits);
    assert!((time - m.base_travel_s).abs() < 1e-9);
}

#[test]
fn the_wing_sequence_reaches_every_target() {
    let task = scenarios::wing();
    let o = run(&task, &config());
    check_sequence(&task, &o);
    // Moves cost what the motion stage will take for them.
    let m = o.plan.metrics.sequence.as_ref().unwrap();
    assert!(matches!(m.configuration_metric, Some(JointMetric::RestToRest { .. })), "{m:?}");
}

#[test]
fn finer_rolls_around_the_chosen_ones_shorten_the_configuration_path_and_still_reach_every_target() {
    let task = scenarios::wing_one_side();
    // The refinement's own effect: the configuration path before the configuration-space
    // search (which, after it, takes some of the same gain either way).
    let with = |r: u32| {
        let c = config();
        let sequence = SequenceConfig { roll_refine: r, config_search_per_target: 0, ..c.sequence };
        run(&task, &PlanConfig { sequence, ..c })
    };
    let [off, on] = [1, 3].map(with);
    check_sequence(&task, &on);
    let m = |o: &Outcome| o.plan.metrics.sequence.clone().unwrap();
    let (a, b) = (m(&off), m(&on));
    // The first path is in the refined graph: the second costs no more, here clearly less.
    assert!(
        b.configuration_cost < a.configuration_cost - 1.0,
        "{} s → {} s",
        a.configuration_cost,
        b.configuration_cost
    );
    assert!(b.configurations > a.configurations, "{} → {}", a.configurations, b.configurations);
    // The clusters are the same; only the configurations change.
    assert_eq!(off.plan.clusters, on.plan.clusters);
    assert_ne!(off.plan.visits, on.plan.visits);
}

#[test]
fn the_global_target_tour_and_a_standoff_also_reach_every_target() {
    let task = scenarios::wing();
    let o = run(
        &task,
        &PlanConfig {
            sequence: SequenceConfig { target_tour: TargetTour::Global, ..SequenceConfig::default() },
            ..config()
        },
    );
    check_sequence(&task, &o);
    assert_eq!(o.plan.standoff_m, 0.04);
    // The tips on the holes (the paper's plans).
    let c = config();
    let o = run(
        &task,
        &PlanConfig {
            standoff_m: 0.0,
            motion: MotionParams { drill_cycle: DrillCycle::Off, ..c.motion },
            ..c
        },
    );
    check_sequence(&task, &o);
}

#[test]
fn the_base_tour_is_the_fastest_order() {
    // Few clusters: compare with every permutation.
    let task = scenarios::wing();
    let o = run(&task, &config());
    let robot = presets::preset("vs087-ridgeback-drill").unwrap();
    let limits = robot.base.unwrap().limits;
    let p = &o.plan;
    let n = p.clusters.len();
    assert!(n <= 7);
    let tour_time = |order: &[usize]| {
        let mut prev = robot.home.base;
        let mut t = 0.0;
        for &c in order {
            t += travel_time(&prev, &p.clusters[c].base, &limits);
            prev = p.clusters[c].base;
        }
        t + travel_time(&prev, &robot.home.base, &limits)
    };
    let mut best = f64::INFINITY;
    let mut perm: Vec<usize> = (0..n).collect();
    permute(&mut perm, 0, &mut |o| best = best.min(tour_time(o)));
    assert!((tour_time(p.base_tour.as_ref().unwrap()) - best).abs() < 1e-9);
}

fn permute(v: &mut Vec<usize>, k: usize, f: &mut impl FnMut(&[usize])) {
    if k == v.len() {
        f(v);
        return;
    }
    for i in k..v.len() {
        v.swap(k, i);
        permute(v, k + 1, f);
        v.swap(k, i);
    }
}

#[test]
fn the_cluster_stage_alone_has_no_sequence() {
    let task = scenarios::wing_one_side();
    let o = run(&task, &PlanConfig { stage: Stage::Cluster, ..config() });
    assert!(o.plan.base_tour.is_none() && o.plan.visits.is_none() && o.plan.metrics.sequence.is_none());
    let json = o.plan.to_json();
    assert!(!json.contains("\"visits\"") && !json.contains("base_tour"));
}

/// Random small panel tasks (a random subset of the built-in panel's targets), each set-cover
/// solver by name, both target tours, with and without a standoff, random seeds: through the
/// Sequence stage, every visit's joints put the tool on its target by FK, every planned target
/// is visited once, and the costs add up (see `check_sequence`).
mod random_panels {
    use proptest::prelude::*;
    use reachplan::choice::Choice;
    use reachplan::cover::SolverKind;
    use reachplan::motion::trajectory::DrillCycle;
    use reachplan::motion::trajectory::MotionParams;
    use reachplan::plan::config::{ClusterConfig, SequenceConfig};
    use reachplan::plan::{PlanConfig, Stage};
    use reachplan::sequence::plan::TargetTour;
    use reachplan::task::{Task, scenarios};

    use super::{check_sequence, config, run};

    const PANEL: usize = 48;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(32))]

        #[test]
        fn every_visit_reaches_its_target_by_fk(
            picked in prop::sample::subsequence((0..PANEL).collect::<Vec<_>>(), 4..=24),
            solver in prop::sample::select(<SolverKind as Choice>::ALL.to_vec()),
            global in any::<bool>(),
            standoff in prop::sample::select(vec![0.0, 0.03]),
            seed in any::<u64>(),
        ) {
            let panel = scenarios::panel(PANEL).unwrap();
            let task = Task {
                name: format!("panel subset of {}", picked.len()),
                targets: picked.iter().map(|&i| panel.targets[i].clone()).collect(),
                scene: panel.scene.clone(),
            };
            let cfg = PlanConfig {
                stage: Stage::Sequence,
                cluster: ClusterConfig { solver, ..ClusterConfig::default() },
                sequence: SequenceConfig {
                    target_tour: if global { TargetTour::Global } else { TargetTour::PerCluster },
                    ..SequenceConfig::default()
                },
                standoff_m: standoff,
                motion: MotionParams { drill_cycle: if standoff > 0.0 { DrillCycle::Drill } else { DrillCycle::Off }, ..MotionParams::default() },
                seed,
                ..config()
            };
            let o = run(&task, &cfg);
            prop_assert!(o.plan.unreachable.is_empty(), "unreachable panel targets: {:?}", o.plan.unreachable);
            prop_assert_eq!(o.plan.visits.as_ref().map(Vec::len), Some(task.targets.len()));
            prop_assert!(o.plan.trajectory.is_none(), "the Sequence stage plans no trajectory");
            prop_assert_eq!(o.plan.standoff_m, standoff);
            check_sequence(&task, &o);
        }
    }
}

/// The configuration-space search (#36) starts from the task-space tour's configuration path:
/// the sequence it gives never costs more, here clearly less, still reaches every target from
/// the same clusters, and the lower bound in the metrics is below both costs.
#[test]
fn the_configuration_space_search_never_costs_more_than_its_seed_and_stays_above_the_bound() {
    let task = scenarios::wing_one_side();
    let with = |n: u64| {
        let c = config();
        run(
            &task,
            &PlanConfig { sequence: SequenceConfig { config_search_per_target: n, ..c.sequence }, ..c },
        )
    };
    let [seed, searched] = [0, 3].map(with);
    check_sequence(&task, &searched);
    let m = |o: &Outcome| o.plan.metrics.sequence.clone().unwrap();
    let (a, b) = (m(&seed), m(&searched));
    assert!(
        b.configuration_cost < a.configuration_cost - 0.5,
        "{} s → {} s",
        a.configuration_cost,
        b.configuration_cost
    );
    assert_eq!(seed.plan.clusters, searched.plan.clusters);
    let bound = b.configuration_lower_bound.unwrap();
    assert_eq!(a.configuration_lower_bound, Some(bound), "the bound depends on the layers only");
    assert!(
        bound > 0.5 * b.configuration_cost && bound <= b.configuration_cost,
        "{bound} vs {}",
        b.configuration_cost
    );
}

/// The sequence's full check (in a plan, the drilling line from each chosen configuration,
/// planned and checked for collisions): a chosen configuration it refuses is replaced by
/// another of its layer, every visit ends on one the check passed, the refusals are counted,
/// and a target with every configuration refused is an error naming it.
#[test]
fn a_configuration_the_full_check_refuses_is_replaced_and_a_target_with_none_left_is_named() {
    use reachplan::error::Error;
    use reachplan::robot::{BasePose, Joints};
    use reachplan::sequence::plan::{SequenceParams, sequence};
    use std::collections::HashSet;
    use std::sync::Mutex;

    let task = scenarios::wing_one_side();
    let config = config();
    let o = run(&task, &config);
    let robot = presets::preset("vs087-ridgeback-drill").unwrap();
    let tips = reachplan::plan::tool_tips(&task.targets, o.plan.standoff_m);
    let s = &config.sequence;
    let params = SequenceParams {
        target_tour: s.target_tour,
        h_scale: s.h_scale,
        roll_step: config.roll_step().unwrap(),
        roll_refine: s.roll_refine as usize,
        metric: JointMetric::RestToRest {
            velocity: robot.arm.velocity_limits.unwrap(),
            acceleration: robot.arm.acceleration_limits.unwrap(),
        },
        seed: config.seed,
        tour_kicks_per_node: s.tour_kicks_per_node,
        config_search_per_target: s.config_search_per_target,
    };
    let clusters = &o.plan.clusters;
    let key = |t: usize, q: &Joints| (t, q.iter().map(|v| v.to_bits()).collect::<Vec<_>>());
    let accept = |_: &BasePose, _: usize, _: &Joints| true;
    let pass = |_: &BasePose, _: usize, _: &Joints| Ok(());
    let (first, _) = sequence(&robot, &task.targets, &tips, clusters, &params, (&accept, &pass)).unwrap();
    assert_eq!(first.metrics.refused_configurations, 0);
    // Refuse what the first sequence chose for every third target; remember what passed.
    let refused: HashSet<_> = first.visits.iter().step_by(3).map(|v| key(v.target, &v.joints)).collect();
    let passed = Mutex::new(HashSet::new());
    let check = |_: &BasePose, t: usize, q: &Joints| {
        if refused.contains(&key(t, q)) {
            return Err(format!("refused by the test at target {t}"));
        }
        passed.lock().unwrap().insert(key(t, q));
        Ok(())
    };
    let (second, _) = sequence(&robot, &task.targets, &tips, clusters, &params, (&accept, &check)).unwrap();
    let passed = passed.into_inner().unwrap();
    assert_eq!(second.visits.len(), first.visits.len());
    for v in &second.visits {
        let k = key(v.target, &v.joints);
        assert!(
            !refused.contains(&k) && passed.contains(&k),
            "target {}: an unchecked configuration",
            v.target
        );
        let target = &task.targets[v.target];
        let tool = robot.tool_pose(&clusters[v.cluster].base, &v.joints);
        assert!((tool.translation - tips[v.target]).length() < 1e-4, "{}: tip off", target.name);
        assert!(tool.z_axis().angle_between(target.direction) < 1e-3, "{}: direction off", target.name);
    }
    let n = refused.len();
    assert!(
        second.metrics.refused_configurations >= n,
        "{} refusals counted, {n} made",
        second.metrics.refused_configurations
    );
    // Every configuration of one target refused: an error naming it and the reason.
    let victim = first.visits[0].target;
    let none =
        |_: &BasePose, t: usize, _: &Joints| if t == victim { Err("no line".to_string()) } else { Ok(()) };
    match sequence(&robot, &task.targets, &tips, clusters, &params, (&accept, &none)) {
        Err(Error::NoCheckedConfiguration { target, why }) => {
            assert_eq!(target, task.targets[victim].name);
            assert_eq!(why, "no line");
        }
        other => panic!("expected the target named, got {:?}", other.map(|_| ())),
    }
}
