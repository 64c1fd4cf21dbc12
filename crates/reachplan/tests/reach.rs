//! ② Reachability: the database, the fitted region, its validation by IK, the file format.

use reachplan::glam::DVec3;
use reachplan::reach::{ReachDatabase, ReachParams, RegionParams, file, region};
use reachplan::robot::{Robot, presets};
use std::sync::OnceLock;

fn robot() -> Robot {
    presets::preset("vs087-ridgeback-drill").unwrap()
}

/// The default database (0.05 m), built once for all tests.
fn db() -> &'static ReachDatabase {
    static DB: OnceLock<ReachDatabase> = OnceLock::new();
    DB.get_or_init(|| ReachDatabase::build(&robot(), &ReachParams::default(), &|_, _| {}).unwrap())
}

#[test]
fn robot_frame_of_the_papers_robot() {
    let f = db().frame;
    assert!((f.origin_in_base_m[0] - 0.2115).abs() < 1e-12 && f.origin_in_base_m[1].abs() < 1e-12);
    assert!(f.yaw_in_base.abs() < 1e-12);
    // Joint 2: 0.03 m ahead of joint 1, 0.32 + 0.395 m above the floor.
    assert!((f.j2_m[0] - 0.03).abs() < 1e-12 && (f.j2_m[1] - 0.715).abs() < 1e-12);
    assert!((f.j1_limit.to_degrees() - 161.5).abs() < 1e-3);
    assert!((db().azimuth_width().to_degrees() - 143.0).abs() < 1e-3);
    // A floor point and yaw give back a base pose whose robot frame sits there.
    let pose = f.base_pose_for([1.0, -0.5], 0.7);
    let origin = pose.iso() * f.in_base();
    assert!((origin.translation - DVec3::new(1.0, -0.5, 0.0)).length() < 1e-12);
    assert!((origin.rpy()[2] - 0.7).abs() < 1e-12);
}

#[test]
fn the_region_is_reachable_by_ik_at_random_points_and_angles() {
    let robot = robot();
    let db = db();
    let r = region::fit(db, &RegionParams::default()).unwrap();
    assert!(r.r_min < r.r_max && r.volume() > 0.1, "{r:?}");
    let tried = 2000;
    let reached = region::validate(&robot, db, &r, tried, 3).unwrap();
    let rate = reached as f64 / tried as f64;
    assert!(rate >= 0.98, "only {reached}/{tried} random points of the region reached");
    // Negative control: a region 0.1 m too large must fail the same check.
    let too_big = region::ReachRegion { r_max: r.r_max + 0.1, ..r };
    let reached = region::validate(&robot, db, &too_big, tried, 3).unwrap();
    assert!(
        (reached as f64) < 0.98 * tried as f64,
        "the validation cannot tell a too-large region: {reached}/{tried}"
    );
}

#[test]
fn every_voxel_touching_the_region_is_valid() {
    let db = db();
    let r = region::fit(db, &RegionParams::default()).unwrap();
    let g = &db.grid;
    let h = r.margin_m;
    // Sample points of every voxel cube (centre and corners); any point inside the region must
    // belong to a valid voxel.
    for k in 0..g.nz {
        for j in 0..g.ny {
            for i in 0..g.nx {
                let c = g.center(i, j, k);
                for corner in 0..9 {
                    let off = if corner == 8 {
                        DVec3::ZERO
                    } else {
                        let s = |b: usize| if corner >> b & 1 == 1 { 0.4999 } else { -0.4999 };
                        DVec3::new(s(0), s(1), s(2)) * g.voxel_m
                    };
                    if r.contains(c + off) {
                        assert!(
                            db.is_valid(g.index(i, j, k)),
                            "voxel {c} touches the region but is invalid (margin {h})"
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn the_build_is_deterministic_and_survives_a_save_load_round_trip() {
    let a = db();
    let b = ReachDatabase::build(&robot(), &ReachParams::default(), &|_, _| {}).unwrap();
    assert_eq!(a, &b);
    let bytes = a.to_bytes();
    assert_eq!(bytes, b.to_bytes());
    let back = ReachDatabase::from_bytes(&bytes, "db").unwrap();
    assert_eq!(&back, a);
}

#[test]
fn damaged_files_are_errors_not_panics() {
    let bytes = db().to_bytes();
    let err = |b: &[u8]| ReachDatabase::from_bytes(b, "db.rpdb").unwrap_err().to_string();
    assert!(err(&bytes[..bytes.len() / 2]).contains("checksum"));
    assert!(err(&bytes[..10]).contains("truncated"));
    assert!(err(b"hello world, not a database").contains("bad magic"));
    let mut flipped = bytes.clone();
    flipped[bytes.len() / 3] ^= 0x40;
    assert!(err(&flipped).contains("checksum"));
    // Every truncation point is an error, none panics.
    for cut in (0..bytes.len()).step_by(997) {
        assert!(ReachDatabase::from_bytes(&bytes[..cut], "db").is_err());
    }
}

#[test]
fn a_database_for_another_robot_or_parameters_is_refused_by_field() {
    let db = db();
    let robot = robot();
    db.check_compatible(&robot, &ReachParams::default(), "db").unwrap();
    let e = db
        .check_compatible(&robot, &ReachParams { j1_res_deg: 80.0, ..ReachParams::default() }, "db")
        .unwrap_err();
    assert!(e.to_string().contains("j1_res_deg (file 90, asked 80)"), "{e}");
    let mut other = robot.clone();
    other.tool = reachplan::robot::Iso3::from_translation(DVec3::new(0.0, 0.0, 0.2));
    let e = db.check_compatible(&other, &ReachParams::default(), "db").unwrap_err().to_string();
    assert!(e.contains("tool (file") && !e.contains("kinematics"), "{e}");
    let arm_only = presets::preset("vs087").unwrap();
    let e = db.check_compatible(&arm_only, &ReachParams::default(), "db").unwrap_err().to_string();
    assert!(e.contains("joint_limits") && e.contains("mount"), "{e}");
}

#[test]
fn the_cache_builds_once_then_hits_and_repairs_a_damaged_entry() {
    let dir = std::env::temp_dir().join(format!("reachplan-cache-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let robot = robot();
    let params = ReachParams { voxel_m: 0.10, ..ReachParams::default() };
    let (a, o1) = file::load_or_build(&robot, &params, &dir, &|_, _| {}).unwrap();
    let (b, o2) = file::load_or_build(&robot, &params, &dir, &|_, _| {}).unwrap();
    assert_eq!((o1, o2), (file::CacheOutcome::Built, file::CacheOutcome::Hit));
    assert_eq!(a, b);
    let path = file::cache_path(&dir, &a.fingerprint);
    std::fs::write(&path, b"damaged").unwrap();
    let (c, o3) = file::load_or_build(&robot, &params, &dir, &|_, _| {}).unwrap();
    assert_eq!(o3, file::CacheOutcome::Built);
    assert_eq!(a, c);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn wide_polar_ranges_split_into_bands() {
    let p = ReachParams { polar_deg: [90.0, 180.0], ..ReachParams::default() };
    let bands = p.bands(40.0);
    assert_eq!(bands.len(), 3);
    assert_eq!(bands[0].polar_deg, [90.0, 120.0]);
    assert_eq!(bands[2].polar_deg, [150.0, 180.0]);
    // A width the plan refuses still gives a bounded list (it asked for 10¹¹ bands before).
    assert_eq!(p.bands(1e-300).len(), 90);
    assert_eq!(p.bands(f64::NAN).len(), 90);
    let wide = ReachParams { polar_deg: [0.0, 180.0], ..ReachParams::default() };
    assert_eq!(wide.bands(0.5).len(), 180);
    for w in [1e-300, 0.5, f64::NAN, f64::INFINITY] {
        let mut c = reachplan::plan::PlanConfig::default();
        c.region.band_width_deg = w;
        let e = c.validate().unwrap_err().to_string();
        assert!(e.contains("band_width_deg"), "{w}: {e}");
    }
    assert!(reachplan::plan::PlanConfig::default().validate().is_ok());
}

#[test]
fn invalid_parameters_are_refused() {
    for p in [
        ReachParams { voxel_m: 0.0, ..ReachParams::default() },
        ReachParams { polar_deg: [150.0, 110.0], ..ReachParams::default() },
        ReachParams { samples: 0, ..ReachParams::default() },
        ReachParams { roll_step_deg: -1.0, ..ReachParams::default() },
        ReachParams { j1_res_deg: f64::NAN, ..ReachParams::default() },
    ] {
        assert!(ReachDatabase::build(&robot(), &p, &|_, _| {}).is_err(), "{p:?}");
    }
}

#[test]
fn the_plot_draws_both_views_and_the_region() {
    let db = db();
    let r = region::fit(db, &RegionParams::default()).unwrap();
    let svg = reachplan::reach::plot::svg(db, Some(&r), None);
    assert!(svg.starts_with("<svg") && svg.contains("side view") && svg.contains("top view"));
    assert!(svg.matches("<rect").count() > 1000, "voxels drawn");
    assert!(svg.contains("<polyline"), "region outline drawn");
}
