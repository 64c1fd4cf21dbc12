//! The URDF reader on robot descriptions written here the way ROS-Industrial support packages
//! and franka_description write them: `base_link`…`tool0`, `package://` collision meshes in binary
//! and ASCII STL, fixed joints with zero axes, mimic gripper joints, a 7-axis Panda-like arm.

use reachplan::glam::{DQuat, DVec3};
use reachplan::robot::Iso3;
use reachplan::robot::description::RobotFile;
use reachplan::robot::urdf::{UrdfGeometry, UrdfModel, UrdfOptions};
use reachplan::task::TriMesh;
use std::f64::consts::FRAC_PI_2;
use std::path::{Path, PathBuf};

/// A fresh, empty temporary folder for one test, removed when the test ends.
fn tmp(name: &str) -> Tmp {
    let d = std::env::temp_dir().join(format!("reachplan-urdf-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    Tmp(d)
}

/// A temporary folder, removed (with what it holds) when dropped.
struct Tmp(PathBuf);

impl std::ops::Deref for Tmp {
    type Target = PathBuf;
    fn deref(&self) -> &PathBuf {
        &self.0
    }
}

impl Drop for Tmp {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn write(path: &Path, bytes: &[u8]) {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, bytes).unwrap();
}

/// The 8 corners and 12 triangles of the box `[lo, hi]`.
fn box_triangles(lo: DVec3, hi: DVec3) -> (Vec<DVec3>, Vec<[DVec3; 3]>) {
    let c = |i: usize| {
        DVec3::new(
            if i & 1 == 0 { lo.x } else { hi.x },
            if i & 2 == 0 { lo.y } else { hi.y },
            if i & 4 == 0 { lo.z } else { hi.z },
        )
    };
    let corners: Vec<DVec3> = (0..8).map(c).collect();
    let faces = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
    let tris =
        faces.iter().flat_map(|f| [[c(f[0]), c(f[1]), c(f[2])], [c(f[0]), c(f[2]), c(f[3])]]).collect();
    (corners, tris)
}

fn ascii_stl(tris: &[[DVec3; 3]]) -> String {
    let mut s = "solid link\n".to_string();
    for t in tris {
        s += "  facet normal 0 0 0\n    outer loop\n";
        for v in t {
            s += &format!("      vertex {} {} {}\n", v.x, v.y, v.z);
        }
        s += "    endloop\n  endfacet\n";
    }
    s + "endsolid link\n"
}

/// link_1's collision mesh in millimetres (scaled by 0.001 in the URDF), binary STL.
fn link1_mm() -> (Vec<DVec3>, Vec<[DVec3; 3]>) {
    box_triangles(DVec3::new(-50.0, -40.0, 0.0), DVec3::new(60.0, 40.0, 300.0))
}

/// link_2's collision mesh in metres, ASCII STL.
fn link2_m() -> (Vec<DVec3>, Vec<[DVec3; 3]>) {
    box_triangles(DVec3::new(-0.05, -0.06, -0.25), DVec3::new(0.05, 0.06, 0.25))
}

const LINK1_MESH: &str = "package://my_robot_support/meshes/collision/link_1.stl";
const LINK2_MESH: &str = "../meshes/collision/link_2.stl";

/// A ROS-Industrial style 6-axis arm with a two-finger gripper and a camera on the base.
fn my_robot_urdf(link2_mesh: &str) -> String {
    format!(
        r#"<?xml version="1.0"?>
<robot name="my_robot">
  <link name="base_link">
    <collision>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><box size="0.3 0.3 0.2"/></geometry>
    </collision>
  </link>
  <link name="base"/>
  <link name="camera">
    <collision><geometry><box size="0.05 0.1 0.05"/></geometry></collision>
  </link>
  <link name="link_1">
    <collision>
      <origin xyz="0 0 0" rpy="0 0 1.5707963267948966"/>
      <geometry><mesh filename="{LINK1_MESH}" scale="0.001 0.001 0.001"/></geometry>
    </collision>
  </link>
  <link name="link_2">
    <collision>
      <origin xyz="0 0 0.25"/>
      <geometry><mesh filename="{link2_mesh}"/></geometry>
    </collision>
  </link>
  <link name="link_3">
    <collision>
      <origin xyz="0.2 0 0.05" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.05" length="0.4"/></geometry>
    </collision>
  </link>
  <link name="link_4">
    <collision><geometry><sphere radius="0.06"/></geometry></collision>
  </link>
  <link name="link_5"/>
  <link name="link_6"/>
  <link name="flange"/>
  <link name="tool0">
    <collision>
      <origin xyz="0 0 0.05"/>
      <geometry><sphere radius="0.02"/></geometry>
    </collision>
  </link>
  <link name="gripper_finger_left">
    <collision><origin xyz="0 0.01 0.03"/><geometry><box size="0.01 0.02 0.06"/></geometry></collision>
  </link>
  <link name="gripper_finger_right">
    <collision><origin xyz="0 -0.01 0.03"/><geometry><box size="0.01 0.02 0.06"/></geometry></collision>
  </link>
  <joint name="base_link-base" type="fixed">
    <parent link="base_link"/>
    <child link="base"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 0"/>
  </joint>
  <joint name="camera_joint" type="fixed">
    <parent link="base_link"/>
    <child link="camera"/>
    <origin xyz="0.2 0 0.3" rpy="0 0 0"/>
  </joint>
  <joint name="joint_1" type="revolute">
    <parent link="base_link"/>
    <child link="link_1"/>
    <origin xyz="0 0 0.4" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="0" velocity="2.0"/>
  </joint>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="0.1 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="0" velocity="2.0"/>
  </joint>
  <joint name="joint_3" type="revolute">
    <parent link="link_2"/>
    <child link="link_3"/>
    <origin xyz="0 0 0.5" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2" upper="2.5" effort="0" velocity="2.5"/>
  </joint>
  <joint name="joint_4" type="revolute">
    <parent link="link_3"/>
    <child link="link_4"/>
    <origin xyz="0.4 0 0.05" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3" upper="3" effort="0" velocity="3.0"/>
  </joint>
  <joint name="joint_5" type="revolute">
    <parent link="link_4"/>
    <child link="link_5"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="0" velocity="3.0"/>
  </joint>
  <joint name="joint_6" type="revolute">
    <parent link="link_5"/>
    <child link="link_6"/>
    <origin xyz="0.08 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-6" upper="6" effort="0" velocity="4.0"/>
  </joint>
  <joint name="joint_6-flange" type="fixed">
    <parent link="link_6"/>
    <child link="flange"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 0"/>
  </joint>
  <joint name="flange-tool0" type="fixed">
    <parent link="flange"/>
    <child link="tool0"/>
    <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
    <axis xyz="0 0 0"/>
  </joint>
  <joint name="gripper_finger_left_joint" type="prismatic">
    <parent link="tool0"/>
    <child link="gripper_finger_left"/>
    <origin xyz="0 0 0.02"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="10" velocity="0.1"/>
  </joint>
  <joint name="gripper_finger_right_joint" type="prismatic">
    <parent link="tool0"/>
    <child link="gripper_finger_right"/>
    <origin xyz="0 0 0.02"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.04" effort="10" velocity="0.1"/>
    <mimic joint="gripper_finger_left_joint" multiplier="1" offset="0.001"/>
  </joint>
</robot>
"#
    )
}

/// `ws/src/<folder>/` laid out as the ROS package `my_robot_support` (package.xml, urdf/,
/// meshes/collision/ with a binary and an ASCII STL); returns the URDF's path.
fn ros_package(root: &Path, folder: &str, urdf: &str) -> PathBuf {
    let pkg = root.join("ws/src").join(folder);
    write(
        &pkg.join("package.xml"),
        b"<?xml version=\"1.0\"?>\n<package format=\"2\">\n  <name>my_robot_support</name>\n  <version>0.1.0</version>\n</package>\n",
    );
    let mesh1 = TriMesh::from_triangles(&link1_mm().1);
    write(&pkg.join("meshes/collision/link_1.stl"), &reachplan::task::stl::to_binary_stl(&mesh1));
    write(&pkg.join("meshes/collision/link_2.stl"), ascii_stl(&link2_m().1).as_bytes());
    let path = pkg.join("urdf/my_robot.urdf");
    write(&path, urdf.as_bytes());
    path
}

/// Options that do not look at the machine's ROS_PACKAGE_PATH (the tests must not depend on it).
fn options() -> UrdfOptions {
    UrdfOptions { ros_package_path: false, ..UrdfOptions::default() }
}

fn xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Iso3 {
    Iso3::from_xyz_rpy(xyz, rpy)
}

fn rot(axis: DVec3, q: f64) -> Iso3 {
    Iso3::from_rotation(DQuat::from_axis_angle(axis, q))
}

fn close(a: &Iso3, b: &Iso3, what: &str) {
    let (dp, dr) = a.distance(b);
    assert!(dp < 1e-9 && dr < 1e-9, "{what}: {a:?} vs {b:?} ({dp:.1e} m, {dr:.1e} rad)");
}

/// The 1-based line of the first occurrence of `needle`.
fn line_of(text: &str, needle: &str) -> usize {
    text[..text.find(needle).unwrap()].matches('\n').count() + 1
}

/// Every point of `got` is one of `expected` and every expected one is hit (1e-9 m).
fn same_points(got: &[DVec3], expected: &[DVec3], what: &str) {
    assert_eq!(got.len(), expected.len(), "{what}: {got:?}");
    for e in expected {
        assert!(got.iter().any(|g| (*g - *e).length() < 1e-9), "{what}: {e} is not among {got:?}");
    }
}

#[test]
fn a_ros_industrial_package_reads_with_its_collision_shapes_in_place() {
    let d = tmp("ros-i");
    let path = ros_package(&d, "my_robot_support", &my_robot_urdf(LINK2_MESH));
    let m = UrdfModel::load(&path, &options()).unwrap();
    assert_eq!(m.name, "my_robot");
    let c = &m.chain;
    assert_eq!((c.root_link.as_str(), c.tip_link.as_str()), ("base_link", "tool0"));
    let names: Vec<&str> = c.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["joint_1", "joint_2", "joint_3", "joint_4", "joint_5", "joint_6"]);
    assert_eq!(c.joints[2].velocity, Some(2.5));
    assert!(
        m.notes.iter().any(|n| n.contains("tip link `tool0`") && n.contains("tool0, flange")),
        "{:?}",
        m.notes
    );

    // Hand-computed frames at a known configuration.
    let q = [0.3, -0.4, 0.5, 0.7, -0.6, 0.9];
    let f1 = xyz_rpy([0.0, 0.0, 0.4], [0.0; 3]) * rot(DVec3::Z, q[0]);
    let f2 = f1 * xyz_rpy([0.1, 0.0, 0.0], [0.0; 3]) * rot(DVec3::Y, q[1]);
    let f3 = f2 * xyz_rpy([0.0, 0.0, 0.5], [0.0; 3]) * rot(-DVec3::Y, q[2]);
    let f4 = f3 * xyz_rpy([0.4, 0.0, 0.05], [0.0; 3]) * rot(DVec3::X, q[3]);
    let f5 = f4 * rot(DVec3::Y, q[4]);
    let f6 = f5 * xyz_rpy([0.08, 0.0, 0.0], [0.0; 3]) * rot(DVec3::X, q[5]);
    let tool0 = f6 * xyz_rpy([0.0; 3], [0.0, FRAC_PI_2, 0.0]);
    close(&c.fk(&reachplan::robot::Joints::from(q)), &tool0, "tool0");
    let frames = c.link_frames(&reachplan::robot::Joints::from(q));
    let world = |frame: usize, origin: &Iso3| if frame == 0 { *origin } else { frames[frame - 1] * *origin };

    let by_link = |l: &str| m.collisions.iter().find(|c| c.link == l).unwrap_or_else(|| panic!("no {l}"));
    let links: Vec<&str> = m.collisions.iter().map(|c| c.link.as_str()).collect();
    assert_eq!(
        links,
        [
            "base_link",
            "camera",
            "link_1",
            "link_2",
            "link_3",
            "link_4",
            "tool0",
            "gripper_finger_left",
            "gripper_finger_right"
        ]
    );
    // Static shapes: frame 0.
    let b = by_link("base_link");
    assert_eq!(b.frame, 0);
    assert_eq!(b.geometry, UrdfGeometry::Box { size: DVec3::new(0.3, 0.3, 0.2) });
    close(&b.origin, &xyz_rpy([0.0, 0.0, 0.1], [0.0; 3]), "base box");
    let cam = by_link("camera");
    assert_eq!(cam.frame, 0);
    close(&cam.origin, &xyz_rpy([0.2, 0.0, 0.3], [0.0; 3]), "camera");
    // link_1's binary STL in mm, scaled and turned by its origin.
    let l1 = by_link("link_1");
    assert_eq!(l1.frame, 1);
    let UrdfGeometry::Mesh { file, hull, .. } = &l1.geometry else { panic!("{:?}", l1.geometry) };
    assert!(file.ends_with("meshes/collision/link_1.stl"), "{}", file.display());
    same_points(hull, &link1_mm().0.iter().map(|p| *p * 0.001).collect::<Vec<_>>(), "link_1 hull");
    let expected: Vec<DVec3> = link1_mm()
        .0
        .iter()
        .map(|p| (f1 * xyz_rpy([0.0; 3], [0.0, 0.0, FRAC_PI_2])).transform_point(*p * 0.001))
        .collect();
    let got: Vec<DVec3> = hull.iter().map(|p| world(l1.frame, &l1.origin).transform_point(*p)).collect();
    same_points(&got, &expected, "link_1 in the world");
    // link_2's ASCII STL through a relative path.
    let l2 = by_link("link_2");
    assert_eq!(l2.frame, 2);
    let UrdfGeometry::Mesh { hull, .. } = &l2.geometry else { panic!("{:?}", l2.geometry) };
    let expected: Vec<DVec3> =
        link2_m().0.iter().map(|p| (f2 * xyz_rpy([0.0, 0.0, 0.25], [0.0; 3])).transform_point(*p)).collect();
    let got: Vec<DVec3> = hull.iter().map(|p| world(l2.frame, &l2.origin).transform_point(*p)).collect();
    same_points(&got, &expected, "link_2 in the world");
    // The cylinder, the sphere, and tool0's sphere through two fixed joints onto joint 6's frame.
    let l3 = by_link("link_3");
    assert_eq!((l3.frame, &l3.geometry), (3, &UrdfGeometry::Cylinder { radius: 0.05, length: 0.4 }));
    close(&world(3, &l3.origin), &(f3 * xyz_rpy([0.2, 0.0, 0.05], [0.0, FRAC_PI_2, 0.0])), "cylinder");
    let l4 = by_link("link_4");
    assert_eq!((l4.frame, &l4.geometry), (4, &UrdfGeometry::Sphere { radius: 0.06 }));
    close(&world(4, &l4.origin), &f4, "link_4 sphere");
    let t = by_link("tool0");
    assert_eq!(t.frame, 6);
    close(&world(6, &t.origin), &(tool0 * xyz_rpy([0.0, 0.0, 0.05], [0.0; 3])), "tool0 sphere");
    // The gripper: the left finger at its zero, the right one at its mimic value 1·0 + 0.001.
    let fl = by_link("gripper_finger_left");
    assert_eq!(fl.frame, 6);
    close(&world(6, &fl.origin), &(tool0 * xyz_rpy([0.0, 0.01, 0.05], [0.0; 3])), "left finger");
    let fr = by_link("gripper_finger_right");
    close(&world(6, &fr.origin), &(tool0 * xyz_rpy([0.0, -0.001 - 0.01, 0.05], [0.0; 3])), "right finger");
    assert!(
        m.notes.iter().any(|n| n.contains("gripper_finger_right_joint") && n.contains("mimics")),
        "{:?}",
        m.notes
    );
    // The links' own frames agree with the shapes'.
    let link = |l: &str| m.links.iter().find(|k| k.name == l).unwrap();
    assert_eq!(link("flange").frame, 6);
    close(&link("tool0").pose, &xyz_rpy([0.0; 3], [0.0, FRAC_PI_2, 0.0]), "tool0 link");
    assert_eq!(link("base").frame, 0);

    // A lock on an off-chain joint places the gripper there, and its mimic follows.
    let mut o = options();
    o.lock_joints.insert("gripper_finger_left_joint".into(), 0.02);
    let m = UrdfModel::load(&path, &o).unwrap();
    assert_eq!(m.chain, *c, "an off-chain lock changed the chain");
    let fr = m.collisions.iter().find(|c| c.link == "gripper_finger_right").unwrap();
    close(
        &world(6, &fr.origin),
        &(tool0 * xyz_rpy([0.0, -0.021 - 0.01, 0.05], [0.0; 3])),
        "right finger locked",
    );
}

#[test]
fn the_kinematic_wrappers_ignore_collisions_and_agree_with_the_model() {
    let d = tmp("wrappers");
    let path = ros_package(&d, "my_robot_support", &my_robot_urdf("no_such_mesh.stl"));
    // The wrapper reads no meshes, so a missing one does not matter to it ...
    let chain = reachplan::robot::SerialChain::from_urdf_file(&path, None).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    assert_eq!(chain, reachplan::robot::SerialChain::from_urdf_str(&text, "x.urdf", None).unwrap());
    // ... and the model does.
    let e = UrdfModel::load(&path, &options()).unwrap_err().to_string();
    assert!(e.contains("link `link_2`") && e.contains("no_such_mesh.stl") && e.contains("not a file"), "{e}");
    let path = ros_package(&d, "my_robot_support", &my_robot_urdf(LINK2_MESH));
    assert_eq!(UrdfModel::load(&path, &options()).unwrap().chain, chain);
}

#[test]
fn packages_are_found_by_name_through_the_search_path() {
    let d = tmp("packages");
    // The package in a folder that is not named after it: found through its package.xml from
    // the URDF's own folders.
    let inside = ros_package(&d, "checkout", &my_robot_urdf(LINK2_MESH));
    assert_eq!(UrdfModel::load(&inside, &options()).unwrap().collisions.len(), 9);
    // A URDF elsewhere finds it only through the package path, three folders down.
    let abs2 = d.join("ws/src/checkout/meshes/collision/link_2.stl");
    let text = my_robot_urdf(&format!("file://{}", abs2.display()));
    let outside = d.join("elsewhere/robot.urdf");
    write(&outside, text.as_bytes());
    let e = UrdfModel::load(&outside, &options()).unwrap_err().to_string();
    let line = line_of(&text, LINK1_MESH);
    assert!(e.starts_with(&format!("{}:{line}: field `mesh.filename`", outside.display())), "{e}");
    assert!(e.contains("cannot find the package `my_robot_support`") && e.contains("searched"), "{e}");
    let mut o = options();
    o.package_path = vec![d.join("empty")];
    let e = UrdfModel::load(&outside, &o).unwrap_err().to_string();
    assert!(
        e.contains(&format!("`{}`", d.join("empty").display())) && e.contains("folders above the URDF"),
        "{e}"
    );
    o.package_path.push(d.join("ws"));
    let m = UrdfModel::load(&outside, &o).unwrap();
    let UrdfGeometry::Mesh { file, .. } = &m.collisions[2].geometry else { panic!() };
    assert_eq!(file, &d.join("ws/src/checkout/meshes/collision/link_1.stl"));
    let UrdfGeometry::Mesh { file, .. } = &m.collisions[3].geometry else { panic!() };
    assert_eq!(file, &abs2);
    // A package path entry that is the package itself.
    o.package_path = vec![d.join("ws/src/checkout")];
    assert!(UrdfModel::load(&outside, &o).is_ok());
}

#[test]
fn a_mesh_format_other_than_stl_is_an_error_saying_to_convert_it() {
    let d = tmp("dae");
    let text = my_robot_urdf("../meshes/collision/link_2.dae");
    let path = ros_package(&d, "my_robot_support", &text);
    let e = UrdfModel::load(&path, &options()).unwrap_err().to_string();
    let line = line_of(&text, "link_2.dae");
    assert!(
        e.starts_with(&format!("{}:{line}: field `mesh.filename`: link `link_2`", path.display())),
        "{e}"
    );
    assert!(e.contains("COLLADA (.dae)") && e.contains("convert it to STL"), "{e}");
    // A damaged STL names the STL, the link and the URDF line.
    let text = my_robot_urdf(LINK2_MESH);
    let path = ros_package(&d, "my_robot_support", &text);
    let stl = d.join("ws/src/my_robot_support/meshes/collision/link_2.stl");
    write(&stl, b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0\n");
    let e = UrdfModel::load(&path, &options()).unwrap_err().to_string();
    let line = line_of(&text, LINK2_MESH);
    assert!(e.contains("meshes/collision/link_2.stl:4: a vertex needs three finite coordinates"), "{e}");
    assert!(e.ends_with(&format!("(the collision mesh of link `link_2`, {}:{line})", path.display())), "{e}");
}

#[test]
fn a_zero_axis_is_accepted_on_fixed_joints_only() {
    let text = my_robot_urdf(LINK2_MESH);
    // The fixture's fixed joints have zero axes and read.
    assert!(reachplan::robot::SerialChain::from_urdf_str(&text, "r.urdf", None).is_ok());
    let bad = text.replacen("<axis xyz=\"0 1 0\"/>", "<axis xyz=\"0 0 0\"/>", 1);
    let e = reachplan::robot::SerialChain::from_urdf_str(&bad, "r.urdf", None).unwrap_err().to_string();
    let line = line_of(&bad, "<joint name=\"joint_2\"") + 4;
    assert_eq!(e, format!("r.urdf:{line}: field `axis`: revolute joint `joint_2` has a zero axis"));
}

#[test]
fn a_missing_velocity_names_the_joint_where_motion_is_timed_unless_the_caller_gives_velocities() {
    let text = my_robot_urdf(LINK2_MESH).replace("effort=\"0\" velocity=\"2.5\"", "effort=\"0\"");
    let d = tmp("velocity");
    let path = ros_package(&d, "my_robot_support", &text);
    let e = UrdfModel::load(&path, &options()).unwrap_err().to_string();
    let line = line_of(&text, "<limit lower=\"-2\" upper=\"2.5\"");
    assert!(
        e.starts_with(&format!("{}:{line}: field `limit.velocity`: joint `joint_3`", path.display())),
        "{e}"
    );
    assert!(e.contains("arm.velocity_limits_deg_s"), "{e}");
    let o = UrdfOptions { velocity_required: false, ..options() };
    assert_eq!(UrdfModel::load(&path, &o).unwrap().chain.joints[2].velocity, None);
    // Through a robot file the arm builds without them (IK, the database and the placement use
    // none); what times motion asks, naming the joint and the keys that give them. The
    // velocities given there fill the gap; acceleration limits only the file can give.
    let toml = "name = \"r\"\n[arm]\nurdf = \"ws/src/my_robot_support/urdf/my_robot.urdf\"\n";
    let build = |extra: &str| {
        let t = format!("{toml}{extra}");
        RobotFile::parse(&t, "r.toml").unwrap().build("r.toml", &d)
    };
    let bare = build("").unwrap();
    assert_eq!((bare.arm.velocity_limits, bare.arm.acceleration_limits), (None, None));
    let e = bare.arm.rates("motion").unwrap_err().to_string();
    assert!(
        e.starts_with(
            "robot `r` has no velocity limits (no velocity in the <limit> of `joint_3`), which motion needs"
        ) && e.contains("`arm.velocity_limits_deg_s`"),
        "{e}"
    );
    let vel = "velocity_limits_deg_s = [100, 100, 100, 100, 100, 100]\n";
    let e = build(vel).unwrap().arm.rates("motion").unwrap_err().to_string();
    assert!(
        e.starts_with("robot `r` has no acceleration limits (a URDF has none")
            && e.contains("`--acceleration-limits-deg-s2`, or `arm.acceleration_limits_deg_s2`"),
        "{e}"
    );
    let robot =
        build(&format!("{vel}acceleration_limits_deg_s2 = [300, 300, 300, 300, 300, 600]\n")).unwrap();
    let (v, a) = robot.arm.rates("motion").unwrap();
    assert_eq!(a[5], 600f64.to_radians());
    assert_eq!(v[2], 100f64.to_radians());
    // The whole model, with collisions, through the robot file's options.
    let f = RobotFile::parse(&format!("{toml}{vel}"), "r.toml").unwrap();
    let m = f.urdf_model("r.toml", &d, true).unwrap().unwrap();
    assert_eq!(m.collisions.len(), 9);
}

#[test]
fn a_mimic_joint_on_the_chain_is_refused_naming_it() {
    let text = my_robot_urdf(LINK2_MESH).replace(
        "<limit lower=\"-2\" upper=\"2.5\" effort=\"0\" velocity=\"2.5\"/>",
        "<limit lower=\"-2\" upper=\"2.5\" effort=\"0\" velocity=\"2.5\"/>\n    <mimic joint=\"joint_2\" multiplier=\"-1\"/>",
    );
    let e = reachplan::robot::SerialChain::from_urdf_str(&text, "r.urdf", None).unwrap_err().to_string();
    let line = line_of(&text, "<mimic joint=\"joint_2\"");
    assert!(
        e.starts_with(&format!(
            "r.urdf:{line}: field `mimic`: joint `joint_3` on the arm's chain mimics `joint_2`"
        )),
        "{e}"
    );
}

#[test]
fn xacro_files_are_refused_with_the_command_that_expands_them() {
    let d = tmp("xacro");
    let text = "<?xml version=\"1.0\"?>\n<robot name=\"r\" xmlns:xacro=\"http://www.ros.org/wiki/xacro\">\n  \
                <xacro:include filename=\"$(find my_robot_support)/urdf/macro.xacro\"/>\n</robot>\n";
    let path = d.join("robot.urdf.xacro");
    write(&path, text.as_bytes());
    let e = UrdfModel::load(&path, &options()).unwrap_err().to_string();
    assert!(e.contains("xacro file") && e.contains("`xacro robot.urdf.xacro > robot.urdf`"), "{e}");
    assert!(e.contains("ros2 run xacro xacro robot.urdf.xacro > robot.urdf"), "{e}");
    // The same text under a .urdf name: found by its content, at its line.
    let e = reachplan::robot::SerialChain::from_urdf_str(text, "robot.urdf", None).unwrap_err().to_string();
    assert!(e.starts_with("robot.urdf:3: this is a xacro file"), "{e}");
    // A `${…}` with the namespace declared, and no xacro element.
    let subst = "<robot name=\"r\" xmlns:xacro=\"http://www.ros.org/wiki/xacro\">\n<link name=\"${prefix}base\"/>\n</robot>\n";
    let e = reachplan::robot::SerialChain::from_urdf_str(subst, "r.urdf", None).unwrap_err().to_string();
    assert!(e.starts_with("r.urdf:2: this is a xacro file"), "{e}");
    // xacro's output keeps the namespace declaration: that alone is a URDF.
    let expanded = my_robot_urdf(LINK2_MESH).replace(
        "<robot name=\"my_robot\">",
        "<robot name=\"my_robot\" xmlns:xacro=\"http://www.ros.org/wiki/xacro\">",
    );
    assert!(expanded.contains("xmlns:xacro"));
    reachplan::robot::SerialChain::from_urdf_str(&expanded, "my_robot.urdf", None).unwrap();
    let e = reachplan::robot::SerialChain::from_urdf_str(
        &text.replace(" xmlns:xacro=\"http://www.ros.org/wiki/xacro\"", ""),
        "robot.urdf",
        None,
    )
    .unwrap_err()
    .to_string();
    assert!(e.starts_with("robot.urdf:3: this is a xacro file"), "{e}");
}

/// A Panda-like 7-axis arm (franka_description's kinematics) with a hand and mimic fingers.
pub fn panda_urdf() -> String {
    let joint = |i: usize, xyz: &str, rpy: &str, lo: f64, hi: f64| {
        format!(
            "  <joint name=\"panda_joint{i}\" type=\"revolute\">\n    <origin rpy=\"{rpy}\" xyz=\"{xyz}\"/>\n    \
             <parent link=\"panda_link{}\"/>\n    <child link=\"panda_link{i}\"/>\n    <axis xyz=\"0 0 1\"/>\n    \
             <limit effort=\"87\" lower=\"{lo}\" upper=\"{hi}\" velocity=\"2.175\"/>\n  </joint>\n",
            i - 1
        )
    };
    let mut s = "<?xml version=\"1.0\"?>\n<robot name=\"panda\">\n".to_string();
    for i in 0..=8 {
        s += &format!("  <link name=\"panda_link{i}\"/>\n");
    }
    s += "  <link name=\"panda_hand\">\n    <collision><geometry><box size=\"0.05 0.2 0.06\"/></geometry></collision>\n  </link>\n";
    s += "  <link name=\"panda_leftfinger\"/>\n  <link name=\"panda_rightfinger\"/>\n";
    s += &joint(1, "0 0 0.333", "0 0 0", -2.8973, 2.8973);
    s += &joint(2, "0 0 0", "-1.5707963267948966 0 0", -1.7628, 1.7628);
    s += &joint(3, "0 -0.316 0", "1.5707963267948966 0 0", -2.8973, 2.8973);
    s += &joint(4, "0.0825 0 0", "1.5707963267948966 0 0", -3.0718, -0.0698);
    s += &joint(5, "-0.0825 0.384 0", "-1.5707963267948966 0 0", -2.8973, 2.8973);
    s += &joint(6, "0 0 0", "1.5707963267948966 0 0", -0.0175, 3.7525);
    s += &joint(7, "0.088 0 0", "1.5707963267948966 0 0", -2.8973, 2.8973);
    s += "  <joint name=\"panda_joint8\" type=\"fixed\">\n    <origin rpy=\"0 0 0\" xyz=\"0 0 0.107\"/>\n    \
          <parent link=\"panda_link7\"/>\n    <child link=\"panda_link8\"/>\n    <axis xyz=\"0 0 0\"/>\n  </joint>\n";
    s += "  <joint name=\"panda_hand_joint\" type=\"fixed\">\n    <parent link=\"panda_link8\"/>\n    \
          <child link=\"panda_hand\"/>\n    <origin rpy=\"0 0 -0.7853981633974483\" xyz=\"0 0 0\"/>\n  </joint>\n";
    for (side, axis, mimic) in
        [("left", "0 1 0", ""), ("right", "0 -1 0", "<mimic joint=\"panda_finger_joint1\"/>")]
    {
        let n = if side == "left" { 1 } else { 2 };
        s += &format!(
            "  <joint name=\"panda_finger_joint{n}\" type=\"prismatic\">\n    <parent link=\"panda_hand\"/>\n    \
             <child link=\"panda_{side}finger\"/>\n    <origin rpy=\"0 0 0\" xyz=\"0 0 0.0584\"/>\n    \
             <axis xyz=\"{axis}\"/>\n    <limit effort=\"20\" lower=\"0.0\" upper=\"0.04\" velocity=\"0.2\"/>\n    \
             {mimic}\n  </joint>\n"
        );
    }
    s + "</robot>\n"
}

/// The Panda's hand frame by hand, seven joints.
fn panda_fk(q: [f64; 7]) -> Iso3 {
    let o = [
        ([0.0, 0.0, 0.333], [0.0; 3]),
        ([0.0; 3], [-FRAC_PI_2, 0.0, 0.0]),
        ([0.0, -0.316, 0.0], [FRAC_PI_2, 0.0, 0.0]),
        ([0.0825, 0.0, 0.0], [FRAC_PI_2, 0.0, 0.0]),
        ([-0.0825, 0.384, 0.0], [-FRAC_PI_2, 0.0, 0.0]),
        ([0.0; 3], [FRAC_PI_2, 0.0, 0.0]),
        ([0.088, 0.0, 0.0], [FRAC_PI_2, 0.0, 0.0]),
    ];
    let mut t = Iso3::IDENTITY;
    for (i, (xyz, rpy)) in o.iter().enumerate() {
        t = t * xyz_rpy(*xyz, *rpy) * rot(DVec3::Z, q[i]);
    }
    t * xyz_rpy([0.0, 0.0, 0.107], [0.0; 3]) * xyz_rpy([0.0; 3], [0.0, 0.0, -std::f64::consts::FRAC_PI_4])
}

#[test]
fn a_seven_axis_arm_is_read_whole_or_locked_and_has_the_seven_joint_kinematics() {
    let text = panda_urdf();
    // Whole: seven joints, the hand frame as composed by hand.
    let m = UrdfModel::parse(&text, "panda.urdf", None, &options()).unwrap();
    assert_eq!(m.chain.dof(), 7);
    for q in [[0.1, -0.2, 0.3, -1.5, 0.4, 1.2, -0.7], [1.0, 1.0, -0.4, -2.0, -1.0, 2.0, 2.5]] {
        close(&m.chain.fk(&reachplan::robot::Joints::from(q)), &panda_fk(q), &format!("{q:?}"));
        let hand = &m.collisions[0];
        assert_eq!((hand.link.as_str(), hand.frame), ("panda_hand", 7));
        close(
            &(m.chain.link_frames(&reachplan::robot::Joints::from(q))[6] * hand.origin),
            &panda_fk(q),
            "hand box",
        );
    }
    // Eight movable joints (the flange joint made revolute) need a lock, and the error says so.
    let eight = text.replace(
        "<joint name=\"panda_joint8\" type=\"fixed\">",
        "<joint name=\"panda_joint8\" type=\"revolute\"><limit lower=\"-1\" upper=\"1\" velocity=\"1\" effort=\"1\"/>",
    )
    .replacen("<axis xyz=\"0 0 0\"/>", "<axis xyz=\"0 0 1\"/>", 1);
    let e = UrdfModel::parse(&eight, "panda.urdf", None, &options()).unwrap_err().to_string();
    assert!(
        e.starts_with(
            "panda.urdf: the chain from `panda_link0` to `panda_hand` has 8 independent revolute joints \
             (`panda_joint1`, `panda_joint2`, `panda_joint3`, `panda_joint4`, `panda_joint5`, `panda_joint6`, \
             `panda_joint7`, `panda_joint8`)"
        ),
        "{e}"
    );
    assert!(
        e.contains("arm.lock_joints_deg = {") && e.contains("degrees") && e.contains("lock 1 of them"),
        "{e}"
    );
    let mut o = options();
    o.lock_joints.insert("panda_joint3".into(), 0.3);
    let m = UrdfModel::parse(&text, "panda.urdf", None, &o).unwrap();
    let names: Vec<&str> = m.chain.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(
        names,
        ["panda_joint1", "panda_joint2", "panda_joint4", "panda_joint5", "panda_joint6", "panda_joint7"]
    );
    assert_eq!(m.chain.tip_link, "panda_hand");
    assert_eq!(m.locked, vec![("panda_joint3".to_string(), 0.3)]);
    assert!(m.notes.iter().any(|n| n.contains("tip link `panda_hand`")), "{:?}", m.notes);
    assert!(m.notes.iter().any(|n| n.contains("`panda_joint3` locked")), "{:?}", m.notes);
    assert_eq!(m.chain.joints[2].limits, [-3.0718, -0.0698]);
    for q in
        [[0.1, -0.2, -1.5, 0.4, 1.2, -0.7], [0.0, 0.0, -0.5, 0.0, 0.5, 0.0], [1.0, 1.0, -2.0, -1.0, 2.0, 2.5]]
    {
        let full = panda_fk([q[0], q[1], 0.3, q[2], q[3], q[4], q[5]]);
        close(&m.chain.fk(&reachplan::robot::Joints::from(q)), &full, &format!("{q:?}"));
        // The hand's box moves with joint 7's frame (link 7 → link 8 → hand, fixed).
        let hand = &m.collisions[0];
        assert_eq!((hand.link.as_str(), hand.frame), ("panda_hand", 6));
        close(&(m.chain.link_frames(&reachplan::robot::Joints::from(q))[5] * hand.origin), &full, "hand box");
    }
    // A lock outside the joint's range, and one on a joint that does not exist.
    o.lock_joints.insert("panda_joint4".into(), 0.0);
    let e = UrdfModel::parse(&text, "panda.urdf", None, &o).unwrap_err().to_string();
    assert!(
        e.contains("field `lock_joints`: joint `panda_joint4`: the lock value 0 is outside its limits"),
        "{e}"
    );
    let mut o = options();
    o.lock_joints.insert("panda_joint9".into(), 0.0);
    let e = UrdfModel::parse(&text, "panda.urdf", None, &o).unwrap_err().to_string();
    assert!(e.contains("no joint named `panda_joint9` to lock"), "{e}");
    // Locking the mimic finger is refused: its master is the one to lock.
    let mut o = options();
    o.lock_joints.insert("panda_joint3".into(), 0.3);
    o.lock_joints.insert("panda_finger_joint2".into(), 0.01);
    let e = UrdfModel::parse(&text, "panda.urdf", None, &o).unwrap_err().to_string();
    assert!(e.contains("mimics `panda_finger_joint1`: lock `panda_finger_joint1` instead"), "{e}");
}

#[test]
fn a_robot_file_locks_a_seven_axis_arm_in_degrees() {
    let d = tmp("panda-file");
    write(&d.join("panda.urdf"), panda_urdf().as_bytes());
    let base = "name = \"panda\"\n[arm]\nurdf = \"panda.urdf\"\nacceleration_limits_deg_s2 = [300, 300, 300, 300, 300, 300]\n";
    // Six accelerations for seven joints: the count is the error.
    let e = RobotFile::parse(base, "p.toml").unwrap().build("p.toml", &d).unwrap_err().to_string();
    assert_eq!(
        e,
        "p.toml: field `arm.acceleration_limits_deg_s2`: gives 6 values; the arm has 7 joints (give one per \
         joint, or one for all)"
    );
    // One value for all: the whole arm, its redundancy resolved as the note says.
    let whole = base.replace("[300, 300, 300, 300, 300, 300]", "[300]");
    let home = "[home]\narm_deg = [0, 0, 0, -90, 0, 90, 45]\n";
    let (robot, notes) =
        RobotFile::parse(&format!("{whole}{home}"), "p.toml").unwrap().build_noted("p.toml", &d).unwrap();
    assert_eq!((robot.arm.dof(), robot.arm.ik.kind(), robot.home.arm.len()), (7, "redundant", 7));
    assert!(
        notes.iter().any(|n| n.contains("joint `panda_joint7` held at 12 values 27.7° apart")),
        "{notes:?}"
    );
    let held = format!("{whole}redundant_joint = \"panda_joint1\"\nredundant_step_deg = 60\n");
    let with_home = |extra: &str| format!("{held}{extra}{home}");
    // Joint 1 held leaves no closed form (the Panda's wrist is offset): the 1-D search (joints 1
    // and 2 of the six meet), and said so.
    let (robot, notes) =
        RobotFile::parse(&with_home(""), "p.toml").unwrap().build_noted("p.toml", &d).unwrap();
    assert_eq!(robot.arm.ik.kind(), "redundant");
    assert!(
        notes
            .iter()
            .any(|n| n
                .contains("joint `panda_joint1` held at 6 values 55.3° apart, the other six by `search` IK")),
        "{notes:?}"
    );
    let e = RobotFile::parse(&with_home("ik = \"spherical\"\n"), "p.toml")
        .unwrap()
        .build("p.toml", &d)
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("p.toml: field `arm.redundant_joint`: joint `panda_joint1` held at"), "{e}");
    let text = format!(
        "{base}lock_joints_deg = {{ panda_joint3 = 30.0 }}\n[home]\narm_deg = [0, 0, -90, 0, 90, 0]\n"
    );
    let robot = RobotFile::parse(&text, "p.toml").unwrap().build("p.toml", &d).unwrap();
    let q = [0.1, -0.2, -1.5, 0.4, 1.2, -0.7];
    close(
        &robot.arm.fk(&reachplan::robot::Joints::from(q)),
        &panda_fk([q[0], q[1], 30f64.to_radians(), q[2], q[3], q[4], q[5]]),
        "robot file",
    );
    // The key belongs to URDF arms only.
    let e = RobotFile::parse(
        "name = \"x\"\n[arm]\npreset = \"vs087\"\nlock_joints_deg = { j = 0.0 }\n",
        "x.toml",
    )
    .unwrap()
    .build("x.toml", &d)
    .unwrap_err()
    .to_string();
    assert_eq!(e, "x.toml: field `arm.lock_joints_deg`: only for an arm given by `urdf`");
}

/// The glue: a robot file naming the URDF gets the URDF's collision shapes (a capsule only for
/// the frame without any, said once), and the collision model uses them: a known configuration
/// hits an obstacle placed on link_4's sphere, the same arm turned away does not, and the
/// contact is named by the URDF's link.
#[test]
fn a_robot_file_on_a_urdf_collides_with_the_urdfs_own_shapes() {
    use reachplan::motion::collision::{CollisionModel, CollisionParams};
    use reachplan::robot::BasePose;
    use reachplan::task::{BoxObstacle, FloorRegion, Scene};
    let d = tmp("glue");
    let urdf = ros_package(&d, "my_robot_support", &my_robot_urdf(LINK2_MESH));
    let dir = urdf.parent().unwrap();
    let toml = "name = \"mine\"\n[arm]\nurdf = \"my_robot.urdf\"\nacceleration_limits_deg_s2 = [300, 300, 300, 300, 300, 300]\n";
    let file = RobotFile::parse(toml, "robot.toml").unwrap();
    let (robot, notes) = file.build_noted("robot.toml", dir).unwrap();
    let model = UrdfModel::load(&urdf, &options()).unwrap();
    assert_eq!(robot.geometry.links.len(), model.collisions.len(), "every <collision> becomes a shape");
    let stand_ins: Vec<&String> = notes.iter().filter(|n| n.contains("capsule")).collect();
    assert_eq!(stand_ins.len(), 1, "{notes:?}");
    assert!(stand_ins[0].contains("`link_5`"), "{notes:?}");
    assert!(notes.iter().any(|n| n.contains("tip link `tool0`")), "{notes:?}");

    // link_4's sphere (r = 0.06) sits at (0.5, 0, 0.95) at q = 0, at the end of link_3's
    // cylinder (r = 0.05, along x); link_5's stand-in capsule (r ≈ 0.048) starts there too. A
    // small box beside it at y = 0.057 touches the sphere only.
    let post = BoxObstacle {
        name: "post".into(),
        min: DVec3::new(0.49, 0.057, 0.94),
        max: DVec3::new(0.51, 0.1, 0.96),
        yaw: 0.0,
    };
    let scene = Scene {
        floor: FloorRegion { x_m: [-1.0, 1.0], y_m: [-1.0, 1.0], grid_m: 0.1 },
        obstacles: vec![post],
        keep_out: Vec::new(),
        workpiece: None,
        base_home: None,
        arm_home: None,
    };
    let m =
        CollisionModel::new(&robot, &scene, CollisionParams { margin_m: 0.0, ..CollisionParams::default() })
            .unwrap();
    let at = BasePose::default();
    let hit = m
        .collides(&at, &reachplan::robot::Joints::from([0.0; 6]))
        .expect("link_4's sphere reaches into the post");
    assert!(m.describe(&hit).contains("link_4") && m.describe(&hit).contains("post"), "{}", m.describe(&hit));
    assert!(
        m.collides(&at, &reachplan::robot::Joints::from([FRAC_PI_2, 0.0, 0.0, 0.0, 0.0, 0.0])).is_none(),
        "turned away, nothing touches"
    );
}

/// `--drill`'s shapes (the robot-file form of a spindle and bit) for the paper's tool and bit are
/// the paper's drill: the same kinds, ends, radii and poses (to rounding: the file form goes
/// through roll-pitch-yaw). For a tilted tool the spindle and bit follow its axis and the
/// bracket still ends on it (the paper's drill, made for a tool along the flange's z, would
/// put its foot beside the axis).
#[test]
fn a_drill_spec_with_the_papers_bit_is_the_papers_drill() {
    use reachplan::robot::description::{ArmSpec, DrillSpec, GeometrySpec, HomeSpec};
    use reachplan::robot::{ShapeKind, XyzRpy, presets};
    for tool in [
        Iso3::from_translation(DVec3::new(-0.08485, 0.08485, 0.15155)),
        Iso3 { rotation: DQuat::from_rotation_y(0.3), translation: DVec3::new(0.05, -0.02, 0.2) },
    ] {
        let specs = DrillSpec::with_paper_spindle(0.05, 0.005).tool_shapes(&tool).unwrap();
        let file = RobotFile {
            name: "drill".into(),
            arm: ArmSpec { preset: Some("vs087".into()), ..ArmSpec::default() },
            mount: XyzRpy::default(),
            tool: XyzRpy::from(tool),
            base: None,
            home: HomeSpec::default(),
            geometry: GeometrySpec { tool: Some(specs), ..GeometrySpec::default() },
        };
        let robot = file.build("drill.toml", Path::new(".")).unwrap();
        let paper = presets::paper_drill(&robot.tool);
        assert_eq!(robot.geometry.tool.len(), paper.len());
        let axis = robot.tool.rotation * DVec3::Z;
        let on_axis = |p: DVec3| (p - robot.tool.translation).cross(axis).length();
        for (a, b) in robot.geometry.tool.iter().zip(&paper) {
            assert_eq!(a.frame, b.frame, "{}", a.name);
            if let (true, ShapeKind::Capsule { b: foot, .. }) = (a.name == "drill bracket", &a.kind) {
                assert!(on_axis(*foot) < 1e-12, "the bracket ends {} m off the axis", on_axis(*foot));
                if axis != DVec3::Z {
                    continue;
                }
            }
            let (dp, dr) = a.pose.distance(&b.pose);
            assert!(dp < 1e-12 && dr < 1e-12, "{}: {dp} {dr}", a.name);
            match (&a.kind, &b.kind) {
                (
                    ShapeKind::Capsule { a: a0, b: a1, radius_m: ra },
                    ShapeKind::Capsule { a: b0, b: b1, radius_m: rb },
                ) => {
                    assert!(a0.distance(*b0) < 1e-12 && a1.distance(*b1) < 1e-12 && ra == rb, "{}", a.name)
                }
                (
                    ShapeKind::Cylinder { radius_m: ra, half_length_m: ha },
                    ShapeKind::Cylinder { radius_m: rb, half_length_m: hb },
                ) => {
                    assert!(ra == rb && (ha - hb).abs() < 1e-15, "{}", a.name)
                }
                other => panic!("{}: kinds differ: {other:?}", a.name),
            }
        }
    }
    // A bit that is no length is named.
    let e = DrillSpec::with_paper_spindle(0.0, 0.005).tool_shapes(&Iso3::IDENTITY).unwrap_err();
    assert_eq!(e, "the bit length must be a positive length in m, got 0");
}
