//! One control tick: task rows and constraint rows from the robot's kinematics, then the QP (see the module docs of
//! [`super`] for the math).

use nalgebra::{DMatrix, DVector, Matrix3xX, Matrix6xX, Point3, RowDVector, Unit, Vector3};

use super::primitives::{Line, Plane};
use super::qp::{self, QpOptions, QpStatus};
use crate::robot::{self, Arm, JointId, JointKind, KinematicsData, LinkId, RobotModel};
use crate::scene::{ControllerParams, Scene};

/// A vertical cylinder to stay out of while below its top (a non-manipulated object, Pereira & Adorno §IV).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Obstacle {
    /// Axis position `[x, y]`.
    pub centre: [f64; 2],
    /// Radius of the keep-out cylinder (the controller adds `safe_distance` and the point's own radius).
    pub radius: f64,
    /// Height of the cutting plane: the cylinder acts only below it.
    pub top: f64,
}

/// What the controller drives toward this tick.
#[derive(Clone, Debug, PartialEq)]
pub struct Target {
    /// World height of the tool point to reach (the task plane through the region of interest).
    pub height: f64,
    /// The relaxed task region: keep the tool within `[min_x, min_y, max_x, max_y]`; `None` leaves it free.
    pub region: Option<[f64; 4]>,
    /// Horizontal direction the gripper's closing axis should lie along; `None` leaves the yaw free.
    pub closing_direction: Option<Vector3<f64>>,
    pub obstacles: Vec<Obstacle>,
    /// Half diagonal of a held cuboid: added to the tool point's obstacle radius, since the cuboid surrounds it (m).
    pub held_radius: f64,
    /// A height the tool point must stay above (a hard keep-out plane), e.g. while travelling at transit height.
    pub floor: Option<f64>,
}

/// The QP of one tick, over `x = [q̇; s]`.
#[derive(Clone, Debug)]
pub struct Problem {
    pub p: DMatrix<f64>,
    pub c: DVector<f64>,
    pub a: DMatrix<f64>,
    pub b: DVector<f64>,
}

/// What one tick did. Velocities are zero unless the QP was solved.
#[derive(Clone, Debug)]
pub struct Tick {
    /// Joint velocity commands for the arm joints, in [`Arm::joints`] order.
    pub velocities: Vec<f64>,
    pub status: QpStatus,
    /// Tool height minus target height (m).
    pub height_error: f64,
    /// Angle between the gripper's approach axis and straight down (rad).
    pub tilt: f64,
    /// Angle between the closing axis and the wanted closing direction, modulo π (rad); 0 without a yaw target.
    pub yaw_error: f64,
    /// Largest distance of the tool outside the region planes (m); ≤ 0 inside.
    pub region_excess: f64,
    /// Smallest clearance over the safety constraints (table, walls, active cylinders): the distance beyond each
    /// constraint's safe distance, negative when violated (m).
    pub min_clearance: f64,
    /// The safety constraint with the smallest clearance.
    pub tightest: Option<Clearance>,
    /// Smallest distance of a limited joint to its limit (rad).
    pub joint_limit_margin: f64,
    /// Constraint rows in the QP.
    pub rows: usize,
    pub iterations: u32,
    pub solver_time_s: f64,
}

/// A safety constraint of one robot point: what it keeps the point from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Clearance {
    Table {
        link: LinkId,
    },
    /// Index into the scene's walls.
    Wall {
        wall: usize,
        link: LinkId,
    },
    /// Index into the target's obstacles.
    Obstacle {
        obstacle: usize,
        link: LinkId,
    },
}

/// A point of the robot that the constraints keep away from things.
#[derive(Clone, Copy, Debug)]
struct ControlPoint {
    link: LinkId,
    radius: f64,
    /// The tool and fingertips also respect obstacle cylinders.
    near_objects: bool,
}

/// Errors of building a controller.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("the arm has {0} joints; the controller needs at least 3")]
    TooFewJoints(usize),
}

/// The controller: immutable geometry of the scene and the robot, plus reusable buffers.
#[derive(Clone, Debug)]
pub struct Controller<'a> {
    model: &'a RobotModel,
    arm: &'a Arm,
    gains: ControllerParams,
    table: Plane,
    walls: Vec<Plane>,
    points: Vec<ControlPoint>,
    pub qp_options: QpOptions,
    /// Maximum speed of each arm joint, in [`Arm::joints`] order.
    speed_limits: Vec<f64>,
    jacobian: Matrix6xX<f64>,
}

/// A link origin's position and its translation and rotation Jacobians for `joints`, computed in `buffer`.
fn link_jacobian(
    model: &RobotModel,
    joints: &[JointId],
    data: &KinematicsData,
    link: LinkId,
    buffer: &mut Matrix6xX<f64>,
) -> (Point3<f64>, Matrix3xX<f64>, Matrix3xX<f64>) {
    let point = Point3::from(data.world_from_link(link).translation.vector);
    robot::jacobian_into(model, data, link, &point, joints, buffer);
    (point, buffer.fixed_rows::<3>(0).into_owned(), buffer.fixed_rows::<3>(3).into_owned())
}

/// A task row: its weight, its Jacobian row over q̇ and its error.
type TaskRow = (f64, RowDVector<f64>, f64);

/// A constraint row over `[q̇; s]` and its bound.
type ConstraintRow = (RowDVector<f64>, f64);

/// The tool this tick, as [`Controller::problem`]'s task rows found it.
struct ToolState {
    point: Point3<f64>,
    /// The translation Jacobian of the tool point.
    jt: Matrix3xX<f64>,
    /// The gripper's approach axis (world).
    approach: Vector3<f64>,
    yaw_error: f64,
}

impl<'a> Controller<'a> {
    pub fn new(model: &'a RobotModel, arm: &'a Arm, scene: &Scene) -> Result<Controller<'a>, Error> {
        if arm.joints.len() < 3 {
            return Err(Error::TooFewJoints(arm.joints.len()));
        }
        let top = scene.table.top_height;
        let table = Plane::through(&Point3::new(0.0, 0.0, top), Vector3::z_axis());
        let base = scene.robot.base;
        let walls = scene
            .walls
            .iter()
            .map(|w| {
                // The face whose outside holds the robot base.
                let gap = |i: usize| {
                    let (lo, hi) = (w.centre[i] - w.size[i] / 2.0, w.centre[i] + w.size[i] / 2.0);
                    if base[i] < lo { (lo - base[i], lo, -1.0) } else { (base[i] - hi, hi, 1.0) }
                };
                let axis = (0..3).max_by(|&a, &b| gap(a).0.total_cmp(&gap(b).0)).expect("three axes");
                let (_, face, sign) = gap(axis);
                let mut normal = Vector3::zeros();
                normal[axis] = sign;
                let mut point = Point3::origin();
                point[axis] = face;
                Plane::through(&point, Unit::new_unchecked(normal))
            })
            .collect();
        let mut points = vec![ControlPoint { link: arm.tool, radius: 0.0, near_objects: true }];
        points.extend(arm.fingertips().map(|link| ControlPoint {
            link,
            radius: scene.robot.fingertip_radius,
            near_objects: true,
        }));
        points.extend(arm.joints[2..].iter().map(|&j| ControlPoint {
            link: model.joint(j).child,
            radius: scene.robot.link_radius,
            near_objects: false,
        }));
        Ok(Controller {
            model,
            arm,
            gains: scene.controller.clone(),
            table,
            walls,
            points,
            qp_options: QpOptions::default(),
            speed_limits: arm.joints.iter().map(|&j| model.joint(j).max_velocity).collect(),
            jacobian: Matrix6xX::zeros(arm.joints.len()),
        })
    }

    /// How far below the tool point the hand reaches: the lowest fingertip, its radius included (m).
    pub fn hand_depth(&self, data: &KinematicsData) -> f64 {
        let tool = data.world_from_link(self.arm.tool).translation.vector.z;
        self.points
            .iter()
            .filter(|p| p.near_objects)
            .map(|p| tool - (data.world_from_link(p.link).translation.vector.z - p.radius))
            .fold(0.0, f64::max)
    }

    /// One tick at the configuration `data` holds (run [`robot::forward_kinematics`] first): the QP of
    /// [`Controller::problem`], solved. On any failure the velocities are zero (a safe stop) and the status says why.
    pub fn step(&mut self, data: &KinematicsData, target: &Target) -> Tick {
        let (problem, mut tick) = self.problem(data, target);
        let solution = qp::solve(&problem.p, &problem.c, &problem.a, &problem.b, &self.qp_options);
        let n = self.arm.joints.len();
        if let Some(x) = &solution.x {
            tick.velocities.copy_from_slice(&x.as_slice()[..n]);
        }
        tick.status = solution.status;
        tick.iterations = solution.iterations;
        tick.solver_time_s = solution.solver_time_s;
        tick
    }

    /// The QP of one tick (`min ½ xᵀ P x + cᵀ x, A x ≤ b` over `x = [q̇; s]`) and everything of the [`Tick`] but the
    /// solution (velocities zero, status [`QpStatus::Failed`] until solved).
    pub fn problem(&mut self, data: &KinematicsData, target: &Target) -> (Problem, Tick) {
        let n = self.arm.joints.len();
        let mut task_j: Vec<TaskRow> = Vec::with_capacity(5);
        let tool = self.task_rows(data, target, &mut task_j);
        let (p, c) = self.objective(&task_j);

        // ---- Constraint rows A x ≤ b. ----
        // Each row is over `[q̇; s]`, with its bound.
        let mut rows: Vec<ConstraintRow> = Vec::new();
        let (min_clearance, tightest) = self.safety_rows(data, target, &mut rows);
        if let Some(floor) = target.floor {
            let plane = Plane::through(&Point3::new(0.0, 0.0, floor), Vector3::z_axis());
            let d = plane.signed_distance(&tool.point);
            self.keep_out(&mut rows, plane.distance_jacobian(&tool.jt), d, 0.0);
        }
        let region_excess = self.region_rows(target, &tool, &mut rows);
        let mut slack = RowDVector::zeros(n + 1);
        slack[n] = -1.0;
        rows.push((slack, 0.0));
        let joint_limit_margin = self.joint_rows(data, &mut rows);
        let m = rows.len();
        let mut a = DMatrix::zeros(m, n + 1);
        let mut b = DVector::zeros(m);
        for (k, (row, bound)) in rows.iter().enumerate() {
            a.row_mut(k).copy_from(row);
            b[k] = *bound;
        }

        let tick = Tick {
            velocities: vec![0.0; n],
            status: QpStatus::Failed,
            height_error: tool.point.z - target.height,
            tilt: (-tool.approach.z).clamp(-1.0, 1.0).acos(),
            yaw_error: tool.yaw_error,
            region_excess,
            min_clearance,
            tightest,
            joint_limit_margin,
            rows: m,
            iterations: 0,
            solver_time_s: 0.0,
        };
        (Problem { p, c, a, b }, tick)
    }

    /// The task rows (height, gripper down, optional yaw) into `task_j`, as `(weight, Jacobian row, error)`; returns
    /// what the constraint rows and the [`Tick`] reuse of the tool.
    fn task_rows(&mut self, data: &KinematicsData, target: &Target, task_j: &mut Vec<TaskRow>) -> ToolState {
        let g = &self.gains;
        let (tool, tool_jt, tool_jr) =
            link_jacobian(self.model, &self.arm.joints, data, self.arm.tool, &mut self.jacobian);
        let rotation = data.world_from_link(self.arm.tool).rotation;
        let approach = rotation * self.arm.gripper.approach.into_inner();
        let closing = rotation * self.arm.gripper.closing.into_inner();
        task_j.push((1.0, tool_jt.row(2).into_owned(), tool.z - target.height));
        let tilt_jacobian = -approach.cross_matrix() * &tool_jr;
        let tilt_error = approach + Vector3::z();
        for i in 0..3 {
            task_j.push((g.orientation_weight, tilt_jacobian.row(i).into_owned(), tilt_error[i]));
        }
        let mut yaw_error = 0.0;
        if let Some(c) = target.closing_direction {
            let perpendicular = Vector3::z().cross(&c).normalize();
            let e = closing.dot(&perpendicular);
            task_j.push((g.yaw_weight, (closing.cross(&perpendicular)).transpose() * &tool_jr, e));
            let horizontal = Vector3::new(closing.x, closing.y, 0.0);
            let angle = horizontal.angle(&c);
            yaw_error = angle.min(std::f64::consts::PI - angle);
        }
        ToolState { point: tool, jt: tool_jt, approach, yaw_error }
    }

    /// The objective over `x = [q̇; s]`: P = 2 (Jᵀ W² J + λ I) for q̇, 2ρ for the slack; c = 2 η Jᵀ W² e.
    fn objective(&self, task_j: &[TaskRow]) -> (DMatrix<f64>, DVector<f64>) {
        let n = self.arm.joints.len();
        let g = &self.gains;
        let mut p = DMatrix::zeros(n + 1, n + 1);
        let mut c = DVector::zeros(n + 1);
        for (w, row, e) in task_j {
            let w2 = w * w;
            p.view_mut((0, 0), (n, n)).gemm_tr(2.0 * w2, &row.clone(), &row.clone(), 1.0);
            c.rows_mut(0, n).axpy(2.0 * w2 * g.task_gain * e, &row.transpose(), 1.0);
        }
        for i in 0..n {
            p[(i, i)] += 2.0 * g.damping;
        }
        p[(n, n)] = 2.0 * g.slack_weight;
        (p, c)
    }

    /// Keep-out: −J_d q̇ ≤ η_d (d − d_safe) into `rows`; returns the clearance d − d_safe. A row that no joint
    /// velocity within the speed limits can violate is left out: it changes nothing.
    fn keep_out(&self, rows: &mut Vec<ConstraintRow>, jd: RowDVector<f64>, d: f64, safe: f64) -> f64 {
        let n = self.arm.joints.len();
        let bound = self.gains.constraint_gain * (d - safe);
        let reachable: f64 = jd.iter().zip(&self.speed_limits).map(|(j, v)| j.abs() * v).sum();
        if reachable > bound {
            let mut row = RowDVector::zeros(n + 1);
            row.columns_mut(0, n).copy_from(&(-jd));
            rows.push((row, bound));
        }
        d - safe
    }

    /// The safety rows of every control point (table, walls, and the obstacle cylinders below their tops for the
    /// tool and fingertips) into `rows`; returns the smallest clearance and whose it is.
    fn safety_rows(
        &mut self,
        data: &KinematicsData,
        target: &Target,
        rows: &mut Vec<ConstraintRow>,
    ) -> (f64, Option<Clearance>) {
        let mut min_clearance = f64::INFINITY;
        let mut tightest = None;
        let mut note = |clearance: f64, what: Clearance| {
            if clearance < min_clearance {
                min_clearance = clearance;
                tightest = Some(what);
            }
        };
        for point in &self.points {
            let (t, jt, _) = link_jacobian(self.model, &self.arm.joints, data, point.link, &mut self.jacobian);
            let g = &self.gains;
            let table_safe = g.table_clearance + point.radius;
            let clearance =
                self.keep_out(rows, self.table.distance_jacobian(&jt), self.table.signed_distance(&t), table_safe);
            note(clearance, Clearance::Table { link: point.link });
            for (w, wall) in self.walls.iter().enumerate() {
                let safe = g.safe_distance + point.radius;
                let clearance = self.keep_out(rows, wall.distance_jacobian(&jt), wall.signed_distance(&t), safe);
                note(clearance, Clearance::Wall { wall: w, link: point.link });
            }
            if point.near_objects {
                for (k, o) in target.obstacles.iter().enumerate() {
                    if t.z >= o.top {
                        continue;
                    }
                    let axis = Line { point: Point3::new(o.centre[0], o.centre[1], 0.0), direction: Vector3::z_axis() };
                    let own = if point.link == self.arm.tool { target.held_radius } else { point.radius };
                    let radius = o.radius + g.safe_distance + own;
                    let squared = axis.squared_distance(&t);
                    self.keep_out(rows, axis.squared_distance_jacobian(&t, &jt), squared, radius * radius);
                    note(squared.sqrt() - radius, Clearance::Obstacle { obstacle: k, link: point.link });
                }
            }
        }
        (min_clearance, tightest)
    }

    /// The soft region rows (one per side of the target's region, relaxed by the slack) into `rows`; returns the
    /// largest distance of the tool outside them (0 without a region).
    fn region_rows(&self, target: &Target, tool: &ToolState, rows: &mut Vec<ConstraintRow>) -> f64 {
        let n = self.arm.joints.len();
        let eta_d = self.gains.constraint_gain;
        let mut region_excess = f64::NEG_INFINITY;
        if let Some([x0, y0, x1, y1]) = target.region {
            let sides = [(-Vector3::x(), -x0), (-Vector3::y(), -y0), (Vector3::x(), x1), (Vector3::y(), y1)];
            for (normal, offset) in sides {
                let plane = Plane { normal: Unit::new_unchecked(normal), offset };
                let d = plane.signed_distance(&tool.point);
                region_excess = region_excess.max(d);
                let mut row = RowDVector::zeros(n + 1);
                row.columns_mut(0, n).copy_from(&plane.distance_jacobian(&tool.jt));
                row[n] = -1.0;
                rows.push((row, -eta_d * d));
            }
        } else {
            region_excess = 0.0;
        }
        region_excess
    }

    /// The speed-limit rows of every arm joint and the joint-limit rows of the limited ones into `rows`; returns
    /// the smallest distance of a limited joint to its limit.
    fn joint_rows(&self, data: &KinematicsData, rows: &mut Vec<ConstraintRow>) -> f64 {
        let n = self.arm.joints.len();
        let g = &self.gains;
        let mut joint_limit_margin = f64::INFINITY;
        for (i, &j) in self.arm.joints.iter().enumerate() {
            let joint = self.model.joint(j);
            let q = data.q()[joint.coordinate.expect("arm joints move")];
            let unit = |sign: f64| {
                let mut row = RowDVector::zeros(n + 1);
                row[i] = sign;
                row
            };
            rows.push((unit(1.0), joint.max_velocity));
            rows.push((unit(-1.0), joint.max_velocity));
            if let JointKind::Revolute { lower, upper } = joint.kind {
                rows.push((unit(1.0), g.joint_limit_gain * (upper - q)));
                rows.push((unit(-1.0), g.joint_limit_gain * (q - lower)));
                joint_limit_margin = joint_limit_margin.min(upper - q).min(q - lower);
            }
        }
        joint_limit_margin
    }
}
