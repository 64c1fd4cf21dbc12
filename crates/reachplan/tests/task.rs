//! Targets and scenes: the built-in scenarios against the paper's files, readers, STL.

use reachplan::glam::DVec3;
use reachplan::task::{Scene, scenarios, targets};

use crate::common::shared_or_skip;

fn compare_with_csv(task: &scenarios::Task, file: &str) {
    let Some(dir) = shared_or_skip(&format!("task::compare_with_csv({file})")) else { return };
    let path = dir.join("mobotscp-wing").join(file);
    let from_file = targets::load(&path).unwrap();
    assert_eq!(task.targets.len(), from_file.len());
    for (a, b) in task.targets.iter().zip(&from_file) {
        assert_eq!(a.name, b.name);
        assert!((a.position - b.position).length() < 1e-6, "{}: {} vs {}", a.name, a.position, b.position);
        // The CSV carries 6 decimals: its directions are unit to ~1e-6.
        assert!(a.direction.angle_between(b.direction) < 1e-6, "{}: direction off", a.name);
    }
}

#[test]
fn wing_matches_the_papers_targets() {
    let t = scenarios::wing();
    assert_eq!(t.targets.len(), 336);
    compare_with_csv(&t, "targets.csv");
}

#[test]
fn wing_one_side_matches_table_two() {
    let t = scenarios::wing_one_side();
    assert_eq!(t.targets.len(), 264);
    assert!(t.targets.iter().all(|x| x.azimuth().unwrap().abs() < 1e-12));
    compare_with_csv(&t, "targets_264_one_side.csv");
}

#[test]
fn wing_scene_matches_the_papers_scene_and_its_mesh_loads() {
    let Some(dir) = shared_or_skip("task::wing_scene") else { return };
    let s = Scene::load(&dir.join("mobotscp-wing/scene.json")).unwrap();
    let built_in = scenarios::wing_scene();
    assert_eq!(s.floor, built_in.floor);
    assert_eq!(s.obstacles, built_in.obstacles);
    assert!((s.base_home.unwrap().yaw - built_in.base_home.unwrap().yaw).abs() < 1e-6);
    for (a, b) in s.arm_home.unwrap().iter().zip(built_in.arm_home.unwrap()) {
        assert!((a - b).abs() < 1e-12);
    }
    // The README: placed by its transform the wing spans x ∈ [0, 0.30], y ∈ [−0.5, 0.5], z ∈ [0.75, 1.11].
    let mesh = &s.workpiece.unwrap().mesh;
    let (lo, hi) = mesh.bounds().unwrap();
    assert!((lo - DVec3::new(0.0, -0.5, 0.75)).abs().max_element() < 0.01, "min {lo}");
    assert!((hi - DVec3::new(0.30, 0.5, 1.11)).abs().max_element() < 0.01, "max {hi}");
    assert_eq!(mesh.triangles.len(), 334);
}

#[test]
fn panel_has_n_targets_in_the_papers_polar_band() {
    for n in [1, 11, 12, 1000, 12_345] {
        let t = scenarios::panel(n).unwrap();
        assert_eq!(t.targets.len(), n);
        for x in &t.targets {
            let polar = x.polar().to_degrees();
            assert!((110.0..=150.0).contains(&polar), "polar {polar}");
            assert!((x.direction.length() - 1.0).abs() < 1e-12);
            assert!(x.position.z > 0.75 && x.position.z < 1.25);
        }
        let (lo, hi) = (t.scene.floor.y_m[0], t.scene.floor.y_m[1]);
        assert!(t.targets.iter().all(|x| x.position.y > lo && x.position.y < hi));
    }
    assert!(scenarios::panel(0).is_err());
    assert!(
        scenarios::scenario("nope").unwrap_err().to_string().contains("known: wing, wing-one-side, panel")
    );
}

#[test]
fn the_annotated_run_configuration_is_the_defaults() {
    use reachplan::config::{RunConfig, TEMPLATE};
    let c = RunConfig::parse(TEMPLATE, "reachplan.toml", std::path::Path::new(".")).unwrap();
    assert_eq!(c.plan, reachplan::plan::PlanConfig::default(), "the template must state the defaults");
    assert_eq!(c.task().unwrap().targets.len(), 336);
    assert_eq!(c.robot().unwrap().name, "vs087-ridgeback-drill");
    let e = RunConfig::parse(
        &TEMPLATE.replace("seed = 0\nik_roll", "sead = 0\nik_roll"),
        "r.toml",
        std::path::Path::new("."),
    )
    .unwrap_err()
    .to_string();
    assert!(e.starts_with("r.toml:") && e.contains("sead"), "{e}");
}

#[test]
fn the_run_configurations_home_table_is_over_the_scenes_base_and_the_robots_arm() {
    use reachplan::config::{RunConfig, TEMPLATE};
    use reachplan::robot::HomeSource;
    let dir = std::path::Path::new(".");
    // The template's `[home]` keys are commented out: the wing scene's home (the robot's too).
    let c = RunConfig::parse(TEMPLATE, "r.toml", dir).unwrap();
    let task = c.task().unwrap();
    let r = c.robot_at_home(&task).unwrap();
    assert_eq!(r.home.base, task.scene.base_home.unwrap());
    assert_eq!(r.home_source.base, HomeSource::scene("built-in wing", "base_home"));
    // `base` given: over the scene's; the arm stays the robot's own (the scene's is the same
    // numbers: the wing scene is written for this robot).
    let text = TEMPLATE.replace("# base = [0.0, -2.0, 90.0]", "base = [0.5, -1.5, 45.0]");
    let c = RunConfig::parse(&text, "r.toml", dir).unwrap();
    let r = c.robot_at_home(&task).unwrap();
    assert_eq!(r.home.base, reachplan::robot::BasePose::new(0.5, -1.5, 45f64.to_radians()));
    assert_eq!(r.home_source.base, HomeSource::config("r.toml", "home.base"));
    assert_eq!(r.home.arm, task.scene.arm_home.unwrap());
    assert_eq!(r.home_source.arm, HomeSource::Robot);
    // An arm outside the limits is named at its key.
    let text = TEMPLATE.replace("# arm_deg = [0.0, -20.0, 130.0", "arm_deg = [0.0, -20.0, 170.0");
    let e = RunConfig::parse(&text, "r.toml", dir).unwrap().robot_at_home(&task).unwrap_err().to_string();
    assert!(e.starts_with("r.toml: field `home.arm_deg`: the home pose puts joint `joint_3`"), "{e}");
    let e = RunConfig::parse(
        &TEMPLATE.replace("# base = [0.0, -2.0, 90.0]", "base = [nan, 0, 0]"),
        "r.toml",
        dir,
    )
    .unwrap_err()
    .to_string();
    assert_eq!(e, "r.toml: field `home.base`: values must be finite");
}
