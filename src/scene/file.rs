//! The serde mirror of a scene file. Field docs say units and defaults; [`super::Scene::from_file`] validates.

use std::path::PathBuf;

use serde::{Deserialize, Deserializer};

/// A fixed-length array of numbers that refuses any other length (TOML would drop extra values silently).
fn exactly<'de, D: Deserializer<'de>, const N: usize>(deserializer: D) -> Result<[f64; N], D::Error> {
    let values = Vec::<f64>::deserialize(deserializer)?;
    let count = values.len();
    values.try_into().map_err(|_| serde::de::Error::custom(format!("expected {N} numbers, found {count}")))
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    pub name: Option<String>,
    pub table: TableFile,
    #[serde(default, rename = "wall")]
    pub walls: Vec<WallFile>,
    pub robot: RobotFile,
    #[serde(rename = "region")]
    pub regions: Vec<RegionFile>,
    #[serde(default, rename = "object")]
    pub objects: Vec<ObjectFile>,
    #[serde(default)]
    pub planner: PlannerParams,
    #[serde(default)]
    pub controller: ControllerParams,
    #[serde(default)]
    pub simulation: SimulationParams,
    /// `None` when the file has no `[randomize]` table (a batch then uses the defaults; `run --seed` refuses it).
    #[serde(default)]
    pub randomize: Option<RandomizeParams>,
}

/// The table: a box whose top face is at `top_height`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TableFile {
    /// Height of the top face above the floor (m).
    pub top_height: f64,
    /// Centre of the top face, `[x, y]` (m).
    #[serde(deserialize_with = "exactly")]
    pub centre: [f64; 2],
    /// `[x, y]` extent of the top (m).
    #[serde(deserialize_with = "exactly")]
    pub size: [f64; 2],
    /// Thickness of the top (m). Default 0.04.
    #[serde(default = "default_table_thickness")]
    pub thickness: f64,
}

fn default_table_thickness() -> f64 {
    0.04
}

/// A wall: an axis-aligned box (the controller keeps the arm on the robot's side of its facing plane).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallFile {
    pub name: String,
    /// Centre `[x, y, z]` (m).
    #[serde(deserialize_with = "exactly")]
    pub centre: [f64; 3],
    /// Extent `[x, y, z]` (m).
    #[serde(deserialize_with = "exactly")]
    pub size: [f64; 3],
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotFile {
    /// The robot's URDF: `builtin:NAME` for a URDF built into ltl-twin (`builtin:jaco`, the Kinova JACO of
    /// `assets/jaco/`; `builtin:panda`, the Franka Emika Panda of `assets/panda/`), or a path to a file. A relative path is read from the scene file's folder (not from the
    /// current folder); an absolute one as it is.
    pub urdf: PathBuf,
    /// Base position `[x, y]` on the table top (m).
    #[serde(deserialize_with = "exactly")]
    pub base: [f64; 2],
    /// Base rotation about z (rad). Default 0.
    #[serde(default)]
    pub yaw: f64,
    /// Home joint configuration (rad), one value per arm joint.
    pub home: Vec<f64>,
    /// The posture the controller's posture term pulls the arm toward (rad), one value per arm joint (only with
    /// `controller.posture_gain` > 0). Default: `home`.
    #[serde(default)]
    pub preferred: Option<Vec<f64>>,
    /// Horizontal distance from the base within which the tool can work on the table (m).
    pub reach: f64,
    /// Horizontal distance from the base inside which the arm cannot work (its own body) (m). Default 0.15.
    #[serde(default = "default_min_reach")]
    pub min_reach: f64,
    /// The URDF link that is the tool centre point.
    pub tool_frame: String,
    /// Radius of the spheres the controller keeps around the origins of the wrist and forearm links (m).
    pub link_radius: f64,
    /// Radius of the sphere the controller keeps around each fingertip (m).
    pub fingertip_radius: f64,
    /// The hand: its fingers, their open and closed positions, the tool frame's axes.
    pub gripper: GripperFile,
}

/// The gripper, as data: what the simulator and the controller need to know of the hand (`[robot.gripper]`).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GripperFile {
    /// The tool frame's axis that points from the palm past the fingertips (the approach), `[x, y, z]`.
    #[serde(deserialize_with = "exactly")]
    pub approach_axis: [f64; 3],
    /// The tool frame's axis along which the fingers close, `[x, y, z]`, perpendicular to the approach. Fingers
    /// whose base lies on its positive side face those on its negative side.
    #[serde(deserialize_with = "exactly")]
    pub closing_axis: [f64; 3],
    /// Open position of each finger joint, from the palm outward (rad).
    pub open: Vec<f64>,
    /// Closed position of each finger joint, from the palm outward (rad): where closing stops when nothing is
    /// touched.
    pub closed: Vec<f64>,
    /// Closing and opening speed of every finger joint (rad/s), at most each joint's URDF velocity limit.
    pub speed: f64,
    #[serde(rename = "finger")]
    pub fingers: Vec<FingerFile>,
}

/// One finger (`[[robot.gripper.finger]]`).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FingerFile {
    /// The finger's URDF joints, from the palm outward; every one moves.
    pub joints: Vec<String>,
    /// The URDF link at the fingertip.
    pub tip: String,
}

fn default_min_reach() -> f64 {
    0.15
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegionFile {
    pub name: String,
    pub label: String,
    /// Centre `[x, y]` on the table top (m).
    #[serde(deserialize_with = "exactly")]
    pub centre: [f64; 2],
    /// Footprint `[x, y]` (m), axis aligned.
    #[serde(deserialize_with = "exactly")]
    pub size: [f64; 2],
    /// `"#rrggbb"`.
    pub colour: String,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectFile {
    pub name: String,
    /// Cuboid extent `[x, y, z]` (m), axis aligned with its region at the start.
    #[serde(deserialize_with = "exactly")]
    pub size: [f64; 3],
    /// kg.
    pub mass: f64,
    /// `"#rrggbb"`.
    pub colour: String,
    /// The region it starts in.
    pub start: String,
    /// Coulomb friction coefficient. Default 0.8.
    #[serde(default = "default_friction")]
    pub friction: f64,
}

fn default_friction() -> f64 {
    0.8
}

/// Edge costs of the manipulation abstraction.
#[derive(Clone, Debug, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlannerParams {
    /// The point the end effector passes through between two locations (`loc_inter`): world `[x, y]` and the
    /// height above the table top (m). Default `[0.3, 0.0, 0.35]`.
    #[serde(deserialize_with = "exactly")]
    pub transit: [f64; 3],
    /// Cost of a grasp, in metres of travel. Default 0.05.
    pub grasp_cost: f64,
    /// Cost of a place, in metres of travel. Default 0.05.
    pub place_cost: f64,
}

impl Default for PlannerParams {
    fn default() -> Self {
        PlannerParams { transit: [0.3, 0.0, 0.35], grasp_cost: 0.05, place_cost: 0.05 }
    }
}

/// Controller gains and tolerances (used by the `control` module; its docs give the QP they enter).
#[derive(Clone, Debug, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerParams {
    /// Task convergence gain η (1/s): the task error decays as `e^{-η t}`. Default 4.
    pub task_gain: f64,
    /// Damping λ on joint velocities. Default 0.01.
    pub damping: f64,
    /// Vector-field inequality gain η_d (1/s). Keep `η_d · control_period < 1`. Default 2.
    pub constraint_gain: f64,
    /// Clearance kept from walls and around obstacle cylinders (m). Default 0.02.
    pub safe_distance: f64,
    /// Clearance of the tool and fingertips above the table top (m). Default 0.005.
    pub table_clearance: f64,
    /// Gain of the joint-limit inequalities (1/s). Default 1.
    pub joint_limit_gain: f64,
    /// Weight of the gripper-down orientation rows relative to the height row (m/rad). Default 0.3.
    pub orientation_weight: f64,
    /// Weight of the gripper-yaw row. Default 0.2.
    pub yaw_weight: f64,
    /// Weight of the slack that softens the region planes while the tool is outside them. Default 100.
    pub slack_weight: f64,
    /// A target height counts as reached within this distance (m). Default 0.002.
    pub position_tolerance: f64,
    /// Gripper-down counts as reached within this angle (rad). Default 3°.
    pub orientation_tolerance: f64,
    /// The arm is at rest below this joint speed (rad/s, largest joint). Default 0.02.
    pub rest_speed: f64,
    /// Weight μ of the posture term `μ ‖q̇ − N k (q_pref − q)‖²` (N the projector on the tool Jacobian's null
    /// space, src/control/mod.rs), which keeps a redundant arm's self-motion (a 7-joint
    /// arm's elbow) near `robot.preferred`. Default 0: off, the QP exactly as without it.
    pub posture_gain: f64,
    /// Rate k of the posture term (1/s): how fast the null-space motion pulls toward the preferred posture.
    /// Default 1.
    pub posture_rate: f64,
}

impl Default for ControllerParams {
    fn default() -> Self {
        ControllerParams {
            task_gain: 4.0,
            damping: 0.01,
            constraint_gain: 2.0,
            safe_distance: 0.02,
            table_clearance: 0.005,
            joint_limit_gain: 1.0,
            orientation_weight: 0.3,
            yaw_weight: 0.2,
            slack_weight: 100.0,
            position_tolerance: 0.002,
            orientation_tolerance: 3f64.to_radians(),
            rest_speed: 0.02,
            posture_gain: 0.0,
            posture_rate: 1.0,
        }
    }
}

/// Simulation timing (used by the `sim` and `episode` modules).
#[derive(Clone, Debug, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimulationParams {
    /// Physics step (s). Default 0.008, one step per control period (ARCHITECTURE.md, decisions).
    pub physics_step: f64,
    /// Control period (s), a multiple of the physics step. Default 0.008.
    pub control_period: f64,
}

impl Default for SimulationParams {
    fn default() -> Self {
        SimulationParams { physics_step: 0.008, control_period: 0.008 }
    }
}

/// How `ltl-twin batch` varies each episode (drawn from the episode's seed; `run` uses the scene as written, or
/// with `--seed S` the draw of seed S).
#[derive(Clone, Debug, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RandomizeParams {
    /// Largest offset of each cuboid's start from its region's centre, per axis (m), drawn uniformly and narrowed
    /// so that the whole footprint (at its drawn yaw) stays inside the region. Default 0.02.
    pub start_offset: f64,
    /// Largest start yaw either way (rad), drawn uniformly. Default 0.26 (about 15°).
    pub start_yaw: f64,
    /// Range `[low, high]` of the factor on each cuboid's mass, drawn uniformly. Default `[0.8, 1.2]`.
    #[serde(deserialize_with = "exactly")]
    pub mass_scale: [f64; 2],
    /// Range `[low, high]` of the factor on each cuboid's friction, drawn uniformly. Default `[0.8, 1.2]`.
    #[serde(deserialize_with = "exactly")]
    pub friction_scale: [f64; 2],
    /// Probability that, as an action starts (from the second on), a person moves a random cuboid that is not in
    /// the gripper to a random free region it fits, as `run --move` does. Default 0.
    pub interference_rate: f64,
}

impl Default for RandomizeParams {
    fn default() -> Self {
        RandomizeParams {
            start_offset: 0.02,
            start_yaw: 0.26,
            mass_scale: [0.8, 1.2],
            friction_scale: [0.8, 1.2],
            interference_rate: 0.0,
        }
    }
}

impl RandomizeParams {
    /// Every value finite and in range; `Err((key, why))` names the key (without the `randomize.` prefix).
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        let nonnegative = |key, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err((key, format!("must be a finite number ≥ 0, not {v}")))
            }
        };
        nonnegative("start_offset", self.start_offset)?;
        nonnegative("start_yaw", self.start_yaw)?;
        if self.start_offset > 1.0 {
            return Err(("start_offset", format!("must be at most 1 m, not {}", self.start_offset)));
        }
        if self.start_yaw > std::f64::consts::PI {
            return Err(("start_yaw", format!("must be at most π rad, not {}", self.start_yaw)));
        }
        for (key, [low, high]) in [("mass_scale", self.mass_scale), ("friction_scale", self.friction_scale)] {
            if !(low.is_finite() && high.is_finite() && low >= 0.01 && low <= high && high <= 100.0) {
                return Err((key, format!("must be [low, high] with 0.01 ≤ low ≤ high ≤ 100, not [{low}, {high}]")));
            }
        }
        if !(0.0..=1.0).contains(&self.interference_rate) {
            return Err((
                "interference_rate",
                format!("must be a probability in [0, 1], not {}", self.interference_rate),
            ));
        }
        Ok(())
    }
}
