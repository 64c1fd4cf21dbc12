//! The verifier's own kinematics: a URDF serial chain read with `roxmltree`, forward kinematics
//! with `glam`, and the whole robot (base pose → mount → chain → tool) as the plan file gives it.
//!
//! Nothing here calls reachplan's robot module: the chain is read from URDF text and the frames
//! from the plan's JSON.

use reachplan::glam::{DAffine3, DMat3, DQuat, DVec3};
use serde_json::Value;

/// A rigid transform from URDF `xyz` and `rpy` (`R = Rz(yaw)·Ry(pitch)·Rx(roll)`, URDF's
/// fixed-axis roll–pitch–yaw).
pub fn xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> DAffine3 {
    let r = DMat3::from_rotation_z(rpy[2]) * DMat3::from_rotation_y(rpy[1]) * DMat3::from_rotation_x(rpy[0]);
    DAffine3::from_mat3_translation(r, DVec3::from_array(xyz))
}

/// One movable joint of the chain.
#[derive(Debug, Clone)]
pub struct ChainJoint {
    /// URDF joint name.
    pub name: String,
    /// Parent frame → joint frame at q = 0, with the fixed joints before it folded in.
    pub origin: DAffine3,
    /// Unit axis in the joint frame.
    pub axis: DVec3,
    /// `[lower, upper]`, rad (infinite for a continuous joint).
    pub limits: [f64; 2],
}

/// A serial chain of revolute joints from the root link to a tip link.
#[derive(Debug, Clone)]
pub struct Chain {
    /// Movable joints from the root.
    pub joints: Vec<ChainJoint>,
    /// Last joint frame → tip link (the fixed joints after the last movable one).
    pub tip: DAffine3,
}

pub fn child_el<'a, 'i>(n: roxmltree::Node<'a, 'i>, tag: &str) -> Option<roxmltree::Node<'a, 'i>> {
    n.children().find(|c| c.has_tag_name(tag))
}

pub fn triple(s: Option<&str>, default: [f64; 3]) -> Result<[f64; 3], String> {
    let Some(s) = s else { return Ok(default) };
    let v: Vec<f64> =
        s.split_whitespace().map(str::parse).collect::<Result<_, _>>().map_err(|e| format!("`{s}`: {e}"))?;
    <[f64; 3]>::try_from(v).map_err(|_| format!("`{s}` is not three numbers"))
}

impl Chain {
    /// Reads the chain that ends at link `tip` (or at the URDF's only leaf link) from URDF text.
    /// Revolute and continuous joints move; fixed joints fold into the next frame; any other
    /// joint type on the path is an error.
    pub fn from_urdf(text: &str, tip: Option<&str>) -> Result<Self, String> {
        Self::between(text, None, tip)
    }

    /// [`Chain::from_urdf`] from link `root` (the URDF's root when `None`) to link `tip`.
    pub fn between(text: &str, root: Option<&str>, tip: Option<&str>) -> Result<Self, String> {
        let doc = roxmltree::Document::parse(text).map_err(|e| e.to_string())?;
        struct J<'a> {
            name: &'a str,
            kind: &'a str,
            parent: &'a str,
            child: &'a str,
            origin: DAffine3,
            axis: DVec3,
            limits: [f64; 2],
        }
        let robot = doc.root_element();
        let mut joints = Vec::new();
        for j in robot.children().filter(|n| n.has_tag_name("joint")) {
            let name = j.attribute("name").unwrap_or("");
            let link = |tag: &str| {
                child_el(j, tag)
                    .and_then(|e| e.attribute("link"))
                    .ok_or(format!("joint `{name}` has no {tag}"))
            };
            let origin = match child_el(j, "origin") {
                Some(o) => {
                    xyz_rpy(triple(o.attribute("xyz"), [0.0; 3])?, triple(o.attribute("rpy"), [0.0; 3])?)
                }
                None => DAffine3::IDENTITY,
            };
            let axis = DVec3::from_array(triple(
                child_el(j, "axis").and_then(|a| a.attribute("xyz")),
                [1.0, 0.0, 0.0],
            )?);
            let kind = j.attribute("type").unwrap_or("");
            let limits = match (kind, child_el(j, "limit")) {
                ("continuous", _) => [f64::NEG_INFINITY, f64::INFINITY],
                (_, Some(l)) => {
                    let f = |k: &str| {
                        l.attribute(k).map_or(Ok(0.0), |v| {
                            v.parse::<f64>().map_err(|e| format!("joint `{name}` {k}: {e}"))
                        })
                    };
                    [f("lower")?, f("upper")?]
                }
                _ => [0.0, 0.0],
            };
            joints.push(J {
                name,
                kind,
                parent: link("parent")?,
                child: link("child")?,
                origin,
                axis,
                limits,
            });
        }
        let tip = match tip {
            Some(t) => t.to_string(),
            None => {
                let leaves: Vec<&str> = joints
                    .iter()
                    .map(|j| j.child)
                    .filter(|c| !joints.iter().any(|j| j.parent == *c))
                    .collect();
                match leaves[..] {
                    [one] => one.to_string(),
                    _ => return Err(format!("no single leaf link: {leaves:?}")),
                }
            }
        };
        // Walk from the tip up to the root, then fold from the root down.
        let mut path = Vec::new();
        let mut link = tip.as_str();
        while let Some(j) = joints.iter().find(|j| j.child == link && Some(link) != root) {
            if path.len() > joints.len() {
                return Err("the joints form a loop".into());
            }
            path.push(j);
            link = j.parent;
        }
        if path.is_empty() {
            return Err(format!("no joint leads to link `{tip}`"));
        }
        if let Some(r) = root.filter(|r| *r != link) {
            return Err(format!("link `{tip}` is not below link `{r}`"));
        }
        let mut out = Chain { joints: Vec::new(), tip: DAffine3::IDENTITY };
        let mut pending = DAffine3::IDENTITY;
        for j in path.into_iter().rev() {
            match j.kind {
                "fixed" => pending *= j.origin,
                "revolute" | "continuous" => {
                    if j.axis.length() < 1e-12 {
                        return Err(format!("joint `{}` has a zero axis", j.name));
                    }
                    out.joints.push(ChainJoint {
                        name: j.name.to_string(),
                        origin: pending * j.origin,
                        axis: j.axis.normalize(),
                        limits: j.limits,
                    });
                    pending = DAffine3::IDENTITY;
                }
                other => return Err(format!("joint `{}` of type `{other}` is not supported", j.name)),
            }
        }
        out.tip = pending;
        Ok(out)
    }

    /// The tip link's frame in the root link's frame for joint values `q` (one per joint).
    pub fn fk(&self, q: &[f64]) -> DAffine3 {
        assert_eq!(q.len(), self.joints.len(), "one value per joint");
        let mut t = DAffine3::IDENTITY;
        for (j, &qi) in self.joints.iter().zip(q) {
            t = t * j.origin * DAffine3::from_quat(DQuat::from_axis_angle(j.axis, qi));
        }
        t * self.tip
    }
}

/// The robot as a plan file describes it: its chain (from the plan's URDF), the arm's mount on
/// the base and the tool on the arm's tip.
#[derive(Debug, Clone)]
pub struct PlanRobot {
    /// The arm.
    pub chain: Chain,
    /// Arm root in the base frame (`plan.robot.mount`).
    pub mount: DAffine3,
    /// Tool tip frame in the arm's tip frame (`plan.robot.tool`); its z is the tool axis.
    pub tool: DAffine3,
}

/// `{xyz, rpy}` of the plan file (either may be absent: zeros).
pub fn frame_of(v: &Value) -> Result<DAffine3, String> {
    let arr = |k: &str| -> Result<[f64; 3], String> {
        match v.get(k) {
            None | Some(Value::Null) => Ok([0.0; 3]),
            Some(a) => {
                let a = numbers(a).ok_or(format!("`{k}` is not a list of numbers: {a}"))?;
                <[f64; 3]>::try_from(a).map_err(|_| format!("`{k}` is not three numbers"))
            }
        }
    };
    Ok(xyz_rpy(arr("xyz")?, arr("rpy")?))
}

/// A JSON list of numbers.
pub fn numbers(v: &Value) -> Option<Vec<f64>> {
    v.as_array()?.iter().map(Value::as_f64).collect()
}

impl PlanRobot {
    /// The robot of `plan` (its `robot.mount` and `robot.tool`) with the arm read from `urdf`, the
    /// text of the file `plan.robot.urdf` names: the chain from `robot.frames.root` to
    /// `robot.frames.tip` (plans before the frames: from the URDF's root to its only leaf link).
    pub fn from_plan(plan: &Value, urdf: &str) -> Result<Self, String> {
        let r = &plan["robot"];
        let frame = |k: &str| r["frames"][k].as_str();
        Ok(Self {
            chain: Chain::between(urdf, frame("root"), frame("tip"))?,
            mount: frame_of(&r["mount"])?,
            tool: frame_of(&r["tool"])?,
        })
    }

    /// The tool frame in the world for base pose `[x, y, yaw]` (translate (x, y, 0), turn yaw
    /// about z) and joints `q`.
    pub fn tool_frame(&self, base: [f64; 3], q: &[f64]) -> DAffine3 {
        let b = DAffine3::from_mat3_translation(
            DMat3::from_rotation_z(base[2]),
            DVec3::new(base[0], base[1], 0.0),
        );
        b * self.mount * self.chain.fk(q) * self.tool
    }

    /// The tool tip and the tool axis (the tool frame's unit z) in the world.
    pub fn tip_and_axis(&self, base: [f64; 3], q: &[f64]) -> (DVec3, DVec3) {
        let t = self.tool_frame(base, q);
        (t.translation, t.matrix3.z_axis.normalize())
    }
}
