//! ⑦ A tool against an arm link read from a mesh: the pair is tested on the mesh's triangles
//! where the link's hull is too coarse to say anything (`PairRule::CheckedOnMesh`).

use std::sync::Arc;

use reachplan::glam::{DQuat, DVec3};
use reachplan::motion::collision::{Body, CollisionModel, CollisionParams, PairRule};
use reachplan::robot::geometry::{FLANGE, MeshRef, Shape, ShapeKind};
use reachplan::robot::{BasePose, Home, Iso3, Joints, Robot, RobotGeometry};

use crate::collision::{box_scene, simple_arm};

/// The triangles of a square tube along z: inner half-width `inner`, outer `outer`, half-length
/// `half`, centred on the origin, open at both ends.
fn tube(inner: f64, outer: f64, half: f64) -> Vec<[DVec3; 3]> {
    let mut tris = Vec::new();
    let mut quad = |a: DVec3, b: DVec3, c: DVec3, d: DVec3| {
        tris.push([a, b, c]);
        tris.push([a, c, d]);
    };
    for k in 0..4 {
        let turn = DQuat::from_rotation_z(k as f64 * std::f64::consts::FRAC_PI_2);
        let p = |x: f64, y: f64, z: f64| turn * DVec3::new(x, y, z);
        for (r, s) in [(outer, 1.0), (inner, -1.0)] {
            // One side wall of the tube at x = r (outer facing out, inner facing in).
            let (a, b) = (p(r, -r, -half), p(r, r, -half));
            let (c, d) = (p(r, r, half), p(r, -r, half));
            if s > 0.0 { quad(a, b, c, d) } else { quad(a, d, c, b) }
        }
        // The ring at each end between the two walls.
        for z in [-half, half] {
            quad(p(inner, -inner, z), p(outer, -outer, z), p(outer, outer, z), p(inner, inner, z));
        }
    }
    tris
}

/// The simple arm with its forearm (frame 3) a square tube read "from a mesh" around the tool's
/// probe at the zero configuration: a 2 cm ball on the flange sits in the tube's hollow, 3 cm
/// from its inner walls.
fn tube_robot() -> Robot {
    let arm = simple_arm();
    let zero = Joints::zeros(6);
    let frames = arm.chain.link_frames(&zero);
    let probe_at = DVec3::new(0.0, 0.0, 0.05);
    // The probe's centre in frame 3 (link_frames[2]) at zero.
    let centre = frames[2].inverse().transform_point(frames.tip().transform_point(probe_at));
    let triangles: Vec<[DVec3; 3]> = tube(0.05, 0.08, 0.1).iter().map(|t| t.map(|p| p + centre)).collect();
    let mut points: Vec<DVec3> = triangles.iter().flatten().copied().collect();
    points.sort_by(|a, b| a.to_array().partial_cmp(&b.to_array()).unwrap());
    points.dedup();
    let mesh = MeshRef {
        filename: "tube.stl".into(),
        file: "tube.stl".into(),
        scale: DVec3::ONE,
        triangles: Arc::new(triangles),
    };
    let links = vec![Shape {
        name: "forearm_link".into(),
        frame: 3,
        pose: Iso3::IDENTITY,
        kind: ShapeKind::ConvexHull { points, mesh: Some(mesh) },
    }];
    let tool = vec![Shape {
        name: "probe".into(),
        frame: FLANGE,
        pose: Iso3::from_translation(probe_at),
        kind: ShapeKind::Sphere { radius_m: 0.02 },
    }];
    let names = ["base", "l1", "l2", "forearm_link", "l4", "l5", "l6"].map(String::from).to_vec();
    let (geometry, _) = RobotGeometry::from_shapes(names, links, tool, [0.02; 6]).unwrap();
    Robot {
        name: "tube".into(),
        arm,
        mount: Iso3::IDENTITY,
        tool: Iso3::from_translation(probe_at),
        base: None,
        home: Home { base: BasePose::default(), arm: zero },
        home_source: Default::default(),
        geometry,
    }
}

/// The probe in the tube's hollow: its hull holds the probe (the pair would be left out as
/// touching at zero), the mesh keeps it 3 cm away — checked on the mesh, free at zero with
/// that clearance, and a contact where the wrist swings the probe into the tube's wall.
#[test]
fn a_tool_in_a_hollow_of_a_link_mesh_is_checked_on_the_mesh() {
    let robot = tube_robot();
    let model = CollisionModel::new(&robot, &box_scene(vec![]), CollisionParams::default()).unwrap();
    let pair = model
        .self_pair_matrix()
        .iter()
        .find(|p| p.a == Body::Shape(0) && p.b == Body::Tool(0))
        .expect("the forearm and the probe are a pair");
    assert!(pair.touching_at_zero, "the hull holds the probe at zero: {pair:?}");
    assert_eq!(pair.rule, PairRule::CheckedOnMesh, "{pair:?}");
    assert!(model.self_pairs().contains(&(Body::Shape(0), Body::Tool(0))));
    let base = BasePose::default();
    let zero = Joints::zeros(6);
    let c = model.collides(&base, &zero);
    assert_eq!(c, None, "{:?}", c.map(|c| model.describe(&c)));
    let d = model.clearance(&base, &zero, None).self_m;
    assert!((d - 0.03).abs() < 1e-9, "the probe 3 cm from the tube's inner wall, measured {d}");
    // Joint 5 swings the probe sideways out of the hollow: it meets the wall.
    let hit = (1..=60).map(|k| k as f64 * 1f64.to_radians()).find_map(|q5| {
        let q = Joints::from([0.0, 0.0, 0.0, 0.0, q5, 0.0]);
        model.collides(&base, &q).map(|c| (q5, c))
    });
    let (q5, c) = hit.expect("the wrist swings the probe into the tube");
    assert_eq!(model.describe(&c), "forearm_link ↔ probe", "at q5 = {:.0}°", q5.to_degrees());
}
