//! One control tick: task rows and constraint rows from the robot's kinematics, then the QP (see the module docs of
//! [`super`] for the math).

use nalgebra::{DMatrix, DVector, Matrix3xX, Matrix6xX, Point3, RowDVector, Unit, Vector3};

use super::primitives::{Line, Plane};
use super::qp::{QpOptions, QpSolver, QpStatus};
use crate::robot::{self, Arm, JointId, KinematicsData, LinkId, RobotModel};
use crate::scene::{ControllerParams, ObjectId, Scene};

/// A vertical cylinder to stay out of while below its top (a non-manipulated object, Pereira & Adorno §IV).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Obstacle {
    /// Axis position `[x, y]`.
    pub centre: [f64; 2],
    /// Radius of the keep-out cylinder (the controller adds `safe_distance` and the point's own radius).
    pub radius: f64,
    /// Height of the cutting plane: the cylinder acts only below it.
    pub top: f64,
    /// The cuboid it keeps the arm from, for reports; `None` for a cylinder that stands for no object.
    pub object: Option<ObjectId>,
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
    /// The limited joint that is that near its limit; `None` when no arm joint has limits.
    pub nearest_limit: Option<JointId>,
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

/// The controller: immutable geometry of the scene and the robot, plus reusable buffers and the QP solver kept
/// across ticks.
#[derive(Clone, Debug)]
pub struct Controller<'a> {
    model: &'a RobotModel,
    arm: &'a Arm,
    gains: ControllerParams,
    table: Plane,
    walls: Vec<Plane>,
    points: Vec<ControlPoint>,
    /// Maximum speed of each arm joint, in [`Arm::joints`] order.
    speed_limits: Vec<f64>,
    /// The posture term's preferred position of each arm joint, in [`Arm::joints`] order (`robot.preferred`).
    preferred: Vec<f64>,
    qp: QpSolver,
    buffers: Buffers,
}

/// What a tick writes, kept across ticks: the QP's matrices are allocated again only when its shape changes.
#[derive(Clone, Debug)]
struct Buffers {
    problem: Problem,
    /// The 6 × n Jacobian of the point being looked at, and its translation and rotation rows.
    jacobian: Matrix6xX<f64>,
    jt: Matrix3xX<f64>,
    jr: Matrix3xX<f64>,
    /// The tool's translation Jacobian, kept for the rows after the safety rows.
    tool_jt: Matrix3xX<f64>,
    /// The task rows (at most five), as `(weight, Jacobian row, error)`.
    task: Vec<TaskRow>,
    /// The keep-out rows that could bind this tick: `n` coefficients each (over q̇), and their bounds.
    keep_out: Vec<f64>,
    keep_out_bounds: Vec<f64>,
}

/// Copies the position of `link`'s origin and its translation and rotation Jacobians for `joints` into `buffers`.
fn link_jacobian(
    model: &RobotModel,
    joints: &[JointId],
    data: &KinematicsData,
    link: LinkId,
    buffers: &mut Buffers,
) -> Point3<f64> {
    let point = Point3::from(data.world_from_link(link).translation.vector);
    robot::jacobian_into(model, data, link, &point, joints, &mut buffers.jacobian);
    buffers.jt.copy_from(&buffers.jacobian.fixed_rows::<3>(0));
    buffers.jr.copy_from(&buffers.jacobian.fixed_rows::<3>(3));
    point
}

/// The yaw row drives the closing axis to the nearer of its two alignments with the wanted direction (`b ∥ c`,
/// either sign). When the arm's last joint turns the hand about the vertical and has limits (the Panda's q7,
/// ±2.8973 rad), the nearer one may lie past them: the row then stalls at the limit, and so does every phase that
/// waits for it. Returns the signed angle (rad, about the world's z) to the farther alignment when only that one
/// is within the joint's limits (less 0.1 rad), else `None` (the usual row; always for a joint without limits).
/// `along` and `across` are the closing axis's components along `c` and along `e_z × c`.
fn far_alignment(model: &RobotModel, arm: &Arm, data: &KinematicsData, along: f64, across: f64) -> Option<f64> {
    use std::f64::consts::{FRAC_PI_2, PI};
    let last = model.joint(*arm.joints.last()?);
    let (lower, upper) = last.limits()?;
    let q = data.q()[last.coordinate?];
    // How much the tool's yaw turns per radian of the joint.
    let turn = (data.world_from_link(last.child).rotation * last.axis.into_inner()).z;
    if turn.abs() < 0.5 {
        return None;
    }
    let theta = across.atan2(along);
    let near = if theta > FRAC_PI_2 {
        theta - PI
    } else if theta <= -FRAC_PI_2 {
        theta + PI
    } else {
        theta
    };
    let within = |angle: f64| (lower + 0.1..=upper - 0.1).contains(&(q - angle / turn));
    if within(near) {
        return None;
    }
    let far = if near > 0.0 { near - PI } else { near + PI };
    within(far).then_some(far)
}

/// A task row: its weight, its Jacobian row over q̇ and its error.
type TaskRow = (f64, RowDVector<f64>, f64);

/// The tool this tick, as [`Controller::problem`]'s task rows found it (its translation Jacobian is in
/// [`Buffers::tool_jt`]).
struct ToolState {
    point: Point3<f64>,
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
        let n = arm.joints.len();
        let buffers = Buffers {
            problem: Problem {
                p: DMatrix::zeros(n + 1, n + 1),
                c: DVector::zeros(n + 1),
                a: DMatrix::zeros(0, n + 1),
                b: DVector::zeros(0),
            },
            jacobian: Matrix6xX::zeros(n),
            jt: Matrix3xX::zeros(n),
            jr: Matrix3xX::zeros(n),
            tool_jt: Matrix3xX::zeros(n),
            task: (0..5).map(|_| (0.0, RowDVector::zeros(n), 0.0)).collect(),
            keep_out: Vec::new(),
            keep_out_bounds: Vec::new(),
        };
        Ok(Controller {
            model,
            arm,
            gains: scene.controller.clone(),
            table,
            walls,
            points,
            speed_limits: arm.joints.iter().map(|&j| model.joint(j).max_velocity).collect(),
            preferred: scene.robot.preferred.clone(),
            qp: QpSolver::new(QpOptions::default()),
            buffers,
        })
    }

    /// The options of the controller's QP solver.
    pub fn qp_options(&self) -> QpOptions {
        self.qp.options()
    }

    /// How many Clarabel solvers the controller has built so far (one per change of the QP's shape or pattern).
    pub fn qp_builds(&self) -> u64 {
        self.qp.builds()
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
    /// [`Controller::problem`], solved by the solver kept across ticks. On any failure the velocities are zero (a
    /// safe stop) and the status says why.
    pub fn step(&mut self, data: &KinematicsData, target: &Target) -> Tick {
        let mut tick = self.build(data, target);
        let Problem { p, c, a, b } = &self.buffers.problem;
        let solution = self.qp.solve(p, c, a, b);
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
    /// solution (velocities zero, status [`QpStatus::Failed`] until solved). A copy of what [`Controller::step`]
    /// solves, for tests and benches.
    pub fn problem(&mut self, data: &KinematicsData, target: &Target) -> (Problem, Tick) {
        let tick = self.build(data, target);
        (self.buffers.problem.clone(), tick)
    }

    /// Writes the QP of one tick into the buffers; returns the [`Tick`] without its solution.
    ///
    /// Rows of `A`, in this order: the keep-out rows that could bind this tick, the four region sides (with a
    /// region), the slack's sign, and one upper and one lower bound per joint. Their number changes when a
    /// keep-out row starts or stops being able to bind or a region comes or goes (every few tens of ticks); the QP
    /// solver then builds a new solver for the new shape.
    fn build(&mut self, data: &KinematicsData, target: &Target) -> Tick {
        let n = self.arm.joints.len();
        let (count, tool) = self.task_rows(data, target);
        self.objective(count);
        self.posture(data);

        // ---- Constraint rows A x ≤ b. ----
        self.buffers.keep_out.clear();
        self.buffers.keep_out_bounds.clear();
        let (min_clearance, tightest) = self.safety_rows(data, target);
        if let Some(floor) = target.floor {
            let plane = Plane::through(&Point3::new(0.0, 0.0, floor), Vector3::z_axis());
            let d = plane.signed_distance(&tool.point);
            let jd = plane.distance_jacobian(&self.buffers.tool_jt);
            self.keep_out(&jd, d, 0.0);
        }
        let keep_out_rows = self.buffers.keep_out_bounds.len();
        let region_rows = if target.region.is_some() { 4 } else { 0 };
        let m = keep_out_rows + region_rows + 1 + 2 * n;
        let Buffers { problem, keep_out, keep_out_bounds, .. } = &mut self.buffers;
        if problem.a.nrows() == m {
            problem.a.fill(0.0);
        } else {
            problem.a = DMatrix::zeros(m, n + 1);
            problem.b = DVector::zeros(m);
        }
        for (k, (row, &bound)) in keep_out.chunks_exact(n).zip(keep_out_bounds.iter()).enumerate() {
            for (i, &v) in row.iter().enumerate() {
                problem.a[(k, i)] = v;
            }
            problem.b[k] = bound;
        }
        let mut next = keep_out_rows;
        let region_excess = self.region_rows(target, &tool, next);
        next += region_rows;
        let problem = &mut self.buffers.problem;
        problem.a[(next, n)] = -1.0;
        problem.b[next] = 0.0;
        next += 1;
        let (joint_limit_margin, nearest_limit) = self.joint_rows(data, next);

        Tick {
            velocities: vec![0.0; n],
            status: QpStatus::Failed,
            height_error: tool.point.z - target.height,
            tilt: (-tool.approach.z).clamp(-1.0, 1.0).acos(),
            yaw_error: tool.yaw_error,
            region_excess,
            min_clearance,
            tightest,
            joint_limit_margin,
            nearest_limit,
            rows: m,
            iterations: 0,
            solver_time_s: 0.0,
        }
    }

    /// The task rows (height, gripper down, optional yaw) into the task buffers, as `(weight, Jacobian row,
    /// error)`; returns how many there are and what the constraint rows and the [`Tick`] reuse of the tool.
    fn task_rows(&mut self, data: &KinematicsData, target: &Target) -> (usize, ToolState) {
        let g = &self.gains;
        let buffers = &mut self.buffers;
        let tool = link_jacobian(self.model, &self.arm.joints, data, self.arm.tool, buffers);
        buffers.tool_jt.copy_from(&buffers.jt);
        let rotation = data.world_from_link(self.arm.tool).rotation;
        let approach = rotation * self.arm.gripper.approach.into_inner();
        let closing = rotation * self.arm.gripper.closing.into_inner();
        let task = &mut buffers.task;
        task[0].0 = 1.0;
        task[0].1.copy_from(&buffers.jt.row(2));
        task[0].2 = tool.z - target.height;
        let tilt_jacobian = -approach.cross_matrix() * &buffers.jr;
        let tilt_error = approach + Vector3::z();
        for i in 0..3 {
            task[1 + i].0 = g.orientation_weight;
            task[1 + i].1.copy_from(&tilt_jacobian.row(i));
            task[1 + i].2 = tilt_error[i];
        }
        let mut count = 4;
        let mut yaw_error = 0.0;
        if let Some(c) = target.closing_direction {
            let perpendicular = Vector3::z().cross(&c).normalize();
            let e = closing.dot(&perpendicular);
            task[4].0 = g.yaw_weight;
            match far_alignment(self.model, self.arm, data, closing.dot(&c), e) {
                // Turn the other way, to the alignment the last joint reaches: the angle as the error, ω_z its rate.
                Some(angle) => {
                    task[4].1.copy_from(&buffers.jr.row(2));
                    task[4].2 = angle;
                }
                None => {
                    task[4].1.gemm_tr(1.0, &closing.cross(&perpendicular), &buffers.jr, 0.0);
                    task[4].2 = e;
                }
            }
            count = 5;
            let horizontal = Vector3::new(closing.x, closing.y, 0.0);
            let angle = horizontal.angle(&c);
            yaw_error = angle.min(std::f64::consts::PI - angle);
        }
        (count, ToolState { point: tool, approach, yaw_error })
    }

    /// The objective over `x = [q̇; s]` from the first `count` task rows: P = 2 (Jᵀ W² J + λ I) for q̇, 2ρ for the
    /// slack; c = 2 η Jᵀ W² e.
    fn objective(&mut self, count: usize) {
        let n = self.arm.joints.len();
        let g = &self.gains;
        let Problem { p, c, .. } = &mut self.buffers.problem;
        p.fill(0.0);
        c.fill(0.0);
        for (w, row, e) in &self.buffers.task[..count] {
            let w2 = w * w;
            p.view_mut((0, 0), (n, n)).gemm_tr(2.0 * w2, row, row, 1.0);
            c.rows_mut(0, n).axpy(2.0 * w2 * g.task_gain * e, &row.transpose(), 1.0);
        }
        for i in 0..n {
            p[(i, i)] += 2.0 * g.damping;
        }
        p[(n, n)] = 2.0 * g.slack_weight;
    }

    /// The posture term `μ ‖q̇ − N k (q_pref − q)‖²` added to the objective: P += 2μ I, c −= 2μ N k (q_pref − q)
    /// over q̇ (μ = `posture_gain`, k = `posture_rate`), with `N = I − J⁺J` the null-space projector of the tool's
    /// 6 × n Jacobian `J` (still in the buffers from the task rows; `J⁺ = Jᵀ (J Jᵀ + 1e-6 I)⁻¹`). Nothing at all is
    /// added with μ = 0, so an arm without the term solves exactly the QP it solved before it existed. A continuous
    /// joint's error is wrapped into [−π, π].
    fn posture(&mut self, data: &KinematicsData) {
        let (mu, k) = (self.gains.posture_gain, self.gains.posture_rate);
        if mu == 0.0 {
            return;
        }
        let n = self.arm.joints.len();
        let mut pull = DVector::zeros(n);
        for (i, &j) in self.arm.joints.iter().enumerate() {
            let joint = self.model.joint(j);
            let q = data.q()[joint.coordinate.expect("arm joints move")];
            let mut error = self.preferred[i] - q;
            if joint.limits().is_none() {
                error = (error + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
            }
            pull[i] = k * error;
        }
        let a = &self.buffers.jacobian;
        let gram = a * a.transpose() + nalgebra::Matrix6::identity() * 1e-6;
        let Some(inverse) = gram.try_inverse() else { return };
        // N pull = pull − J⁺ (J pull).
        let pull = &pull - a.transpose() * (inverse * (a * &pull));
        let Problem { p, c, .. } = &mut self.buffers.problem;
        for i in 0..n {
            p[(i, i)] += 2.0 * mu;
            c[i] -= 2.0 * mu * pull[i];
        }
    }

    /// Keep-out: −J_d q̇ ≤ η_d (d − d_safe) into the keep-out buffers; returns the clearance d − d_safe. A row
    /// that no joint velocity within the speed limits can violate is left out: it changes nothing.
    fn keep_out(&mut self, jd: &RowDVector<f64>, d: f64, safe: f64) -> f64 {
        let bound = self.gains.constraint_gain * (d - safe);
        let reachable: f64 = jd.iter().zip(&self.speed_limits).map(|(j, v)| j.abs() * v).sum();
        if reachable > bound {
            self.buffers.keep_out.extend(jd.iter().map(|j| -j));
            self.buffers.keep_out_bounds.push(bound);
        }
        d - safe
    }

    /// The safety rows of every control point (table, walls, and the obstacle cylinders below their tops for the
    /// tool and fingertips) into the keep-out buffers; returns the smallest clearance and whose it is.
    fn safety_rows(&mut self, data: &KinematicsData, target: &Target) -> (f64, Option<Clearance>) {
        let mut min_clearance = f64::INFINITY;
        let mut tightest = None;
        let mut note = |clearance: f64, what: Clearance| {
            if clearance < min_clearance {
                min_clearance = clearance;
                tightest = Some(what);
            }
        };
        for p in 0..self.points.len() {
            let point = self.points[p];
            let t = link_jacobian(self.model, &self.arm.joints, data, point.link, &mut self.buffers);
            let g = &self.gains;
            let table_safe = g.table_clearance + point.radius;
            let wall_safe = g.safe_distance + point.radius;
            let (table_jd, table_d) = (self.table.distance_jacobian(&self.buffers.jt), self.table.signed_distance(&t));
            let clearance = self.keep_out(&table_jd, table_d, table_safe);
            note(clearance, Clearance::Table { link: point.link });
            for w in 0..self.walls.len() {
                let wall = self.walls[w];
                let jd = wall.distance_jacobian(&self.buffers.jt);
                let clearance = self.keep_out(&jd, wall.signed_distance(&t), wall_safe);
                note(clearance, Clearance::Wall { wall: w, link: point.link });
            }
            if point.near_objects {
                for (k, o) in target.obstacles.iter().enumerate() {
                    if t.z >= o.top {
                        continue;
                    }
                    let axis = Line { point: Point3::new(o.centre[0], o.centre[1], 0.0), direction: Vector3::z_axis() };
                    let own = if point.link == self.arm.tool { target.held_radius } else { point.radius };
                    let radius = o.radius + self.gains.safe_distance + own;
                    let squared = axis.squared_distance(&t);
                    let jd = axis.squared_distance_jacobian(&t, &self.buffers.jt);
                    self.keep_out(&jd, squared, radius * radius);
                    note(squared.sqrt() - radius, Clearance::Obstacle { obstacle: k, link: point.link });
                }
            }
        }
        (min_clearance, tightest)
    }

    /// The soft region rows (one per side of the target's region, relaxed by the slack) into rows `first..first
    /// + 4` (none without a region); returns the largest distance of the tool outside them (0 without a region).
    fn region_rows(&mut self, target: &Target, tool: &ToolState, first: usize) -> f64 {
        let n = self.arm.joints.len();
        let eta_d = self.gains.constraint_gain;
        let Some([x0, y0, x1, y1]) = target.region else {
            return 0.0;
        };
        let Buffers { problem, tool_jt, .. } = &mut self.buffers;
        let mut region_excess = f64::NEG_INFINITY;
        let sides = [(-Vector3::x(), -x0), (-Vector3::y(), -y0), (Vector3::x(), x1), (Vector3::y(), y1)];
        for (k, (normal, offset)) in sides.into_iter().enumerate() {
            let plane = Plane { normal: Unit::new_unchecked(normal), offset };
            let d = plane.signed_distance(&tool.point);
            region_excess = region_excess.max(d);
            let jd = plane.distance_jacobian(tool_jt);
            let row = first + k;
            for (i, &v) in jd.iter().enumerate() {
                problem.a[(row, i)] = v;
            }
            problem.a[(row, n)] = -1.0;
            problem.b[row] = -eta_d * d;
        }
        region_excess
    }

    /// One upper and one lower bound per arm joint into rows `first..first + 2n`: its speed limit, and for a
    /// limited joint the tighter of that and `joint_limit_gain` times its distance to the limit it moves toward
    /// (one row for both: the same feasible set as a row each). Returns the smallest distance of a limited joint
    /// to its limit, and that joint.
    fn joint_rows(&mut self, data: &KinematicsData, first: usize) -> (f64, Option<JointId>) {
        let g = &self.gains;
        let problem = &mut self.buffers.problem;
        let (mut joint_limit_margin, mut nearest_limit) = (f64::INFINITY, None);
        for (i, &j) in self.arm.joints.iter().enumerate() {
            let joint = self.model.joint(j);
            let q = data.q()[joint.coordinate.expect("arm joints move")];
            // The tighter bound; a NaN limit stays NaN (`f64::min` would drop it), so the QP refuses it.
            let tighter = |speed: f64, limit: f64| if limit >= speed { speed } else { limit };
            let (mut up, mut down) = (joint.max_velocity, joint.max_velocity);
            if let Some((lower, upper)) = joint.limits() {
                up = tighter(up, g.joint_limit_gain * (upper - q));
                down = tighter(down, g.joint_limit_gain * (q - lower));
                let margin = (upper - q).min(q - lower);
                if margin < joint_limit_margin {
                    (joint_limit_margin, nearest_limit) = (margin, Some(j));
                }
            }
            let row = first + 2 * i;
            problem.a[(row, i)] = 1.0;
            problem.b[row] = up;
            problem.a[(row + 1, i)] = -1.0;
            problem.b[row + 1] = down;
        }
        (joint_limit_margin, nearest_limit)
    }
}
