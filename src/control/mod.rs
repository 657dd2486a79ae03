//! The constrained kinematic controller (Pereira & Adorno §IV; Marinho, Adorno, Harada & Mitsuishi 2019,
//! vector-field inequalities). No motion planner: every tick one quadratic program turns the current kinematics
//! and a [`Target`] into joint velocities.
//!
//! # The QP of one tick
//!
//! Over `x = [q̇; s]` (the arm's joint velocities and one slack `s ≥ 0`):
//!
//! ```text
//! min  Σ_k w_k² (J_k q̇ + η x̃_k)²  +  λ ‖q̇‖²  +  μ ‖q̇ − N k (q_pref − q)‖²  +  ρ s²
//! s.t. −J_d q̇ ≤ η_d (d − d_safe)          keep-out: table, walls, obstacle cylinders (d_safe per point)
//!       J_d q̇ − s ≤ η_d (0 − d)            keep-in: the four lateral planes of the target region
//!      −s ≤ 0
//!       q̇_i ≤ min(q̇_max,i, k (q_max,i − q_i))    joint speed limits, and position limits of the revolute joints
//!      −q̇_i ≤ min(q̇_max,i, k (q_i − q_min,i))    (a joint without limits has only q̇_max,i)
//! ```
//!
//! passed to Clarabel ([`qp`]) as `½ xᵀ P x + cᵀ x` with `P = 2 (Σ w_k² J_kᵀ J_k + (λ + μ) I) ⊕ 2ρ` and
//! `c = 2 η Σ w_k² x̃_k J_kᵀ − 2 μ N k (q_pref − q)` (the posture term below). With `η = task_gain` the task error
//! decays as `ẋ̃ = −η x̃`; with `η_d = constraint_gain` a distance may shrink at most as fast as `η_d (d − d_safe)`, so a constraint holds once it holds
//! and one violated at the start is driven back at rate `η_d` (keep `η_d · T < 1` for the control period `T`).
//!
//! **Task rows** (`J_t`, `J_ω`: translation and rotation Jacobians of the tool point; `a`, `b`: the tool's approach
//! and closing axes in the world):
//!
//! | row | error `x̃` | Jacobian | weight |
//! |---|---|---|---|
//! | height (the paper's task) | `t_z − h*`: signed distance to the horizontal plane through the target | `e_zᵀ J_t` | 1 |
//! | gripper down (3 rows) | `a + e_z` | `−[a]× J_ω` | `orientation_weight` (0.3) |
//! | yaw (grasp, carry, place) | `⟨b, e_z × c⟩`, zero when `b ∥ c` | `(b × (e_z × c))ᵀ J_ω` | `yaw_weight` (0.2) |
//!
//! With limits on the last arm joint (the one that turns the hand about the vertical; the Panda's q7, ±2.8973 rad),
//! the yaw row turns the hand to the farther of the two alignments when only that one lies within them
//! (`controller::far_alignment`: error the signed angle, row `e_zᵀ J_ω`); without, it stalled at the limit on the
//! Panda's way to the waiting area with the salad turned 0.26 rad (23 of 200 batch episodes of Task 1). A joint
//! without limits (the JACO's) always gets the row above.
//!
//! The region of interest enters only through its planes, as in the paper's relaxed task region: there is no
//! horizontal task error, the keep-in rows pull the tool inside. They are softened by the one slack (weight
//! `slack_weight`, 100) so that a blocked approach (an obstacle in the way, the speed limits) never makes the QP
//! infeasible; the safety rows stay hard.
//!
//! **The posture term** (`μ = posture_gain`, `k = posture_rate`, `q_pref = robot.preferred`, else the home pose).
//! A 7-joint arm such as the Panda has a 1-D set of joint velocities that leave the tool's whole pose unchanged (the
//! elbow's self-motion). Damping alone (`λ‖q̇‖²`) picks the smallest velocities and lets the elbow drift over an
//! episode toward a joint limit (q4 of the Panda, −0.0698 rad: the arm straight). The posture term is the QP form
//! of the null-space velocity `N k (q_pref − q)`, `N = I − J⁺J` the null-space projector of the tool's 6 × n
//! Jacobian (REFERENCE §7 writes it without `N`, `f −= μ k (q_pref − q)`): a soft pull toward the preferred
//! posture that moves no part of the tool's pose. Without `N` the pull also moved the tool across the table (its
//! horizontal position is no task row, only the region planes bound it) and held it a fraction of a millimetre
//! outside the region's soft planes, so that the Panda's first Enter phase never ended. Projecting only what a
//! tick's task fixes (letting the pull turn the hand about the vertical when there is no yaw target) kept q7 off its
//! limit, but the hand then turned as it rose from a cuboid just placed, and its pads knocked it 8–12 mm. The `μ I` part
//! damps like `λ`. The Panda's scene uses `μ = 0.005`, `k = 1/s` (REFERENCE §7: μ ≈ 1e-3 to 1e-2); it is off (`μ =
//! 0`, the default) for the 6-joint JACO, whose QP is then exactly as before.
//!
//! **Constraint rows.** Points: the tool point, the fingertips (the scene's `robot.fingertip_radius`), and the origins
//! of the links moved by the third arm joint onward (`robot.link_radius`). Each keeps `table_clearance` above the table
//! and `safe_distance` from the walls' facing planes ([`primitives::Plane`]); the tool and fingertips also stay
//! `safe_distance` outside each obstacle's vertical cylinder ([`primitives::Line`], squared distance) while below its
//! cutting plane, the row being absent above it. A held cuboid widens the tool's cylinders by its half diagonal. Rows
//! that no velocity within the speed limits could violate (`Σ |J_d,i| q̇_max,i ≤ η_d (d − d_safe)`) are left out: they
//! cannot change the solution, and the QP shrinks from up to ~58 rows to ~20–30 (the paper's runs: 15–34, 22 most
//! often). A joint's speed and position limits share one row each way (the tighter bound): the same feasible set as a
//! row for each.
//!
//! **Solving.** The controller keeps one [`qp::QpSolver`] for its episode: while the QP keeps its shape (the number
//! of rows) and its nonzeros fit the solver's sparsity pattern, a tick only overwrites the solver's values and
//! solves, with no new setup (KKT assembly, ordering, symbolic factorisation); a change of shape, which happens
//! when a keep-out row starts or stops being able to bind or a region comes or goes (every few tens of ticks),
//! builds a new solver. Keeping every row in the QP instead, so that its shape never changes, was measured slower:
//! the solver's work per iteration grows with its rows, bound or not (see [`qp`]).
//!
//! **Outcomes.** A solved QP gives the velocities; an infeasible or failed one (or any non-finite input) gives zero
//! velocities — a safe stop — and its status in the [`Tick`]. No NaN leaves the controller.
//!
//! [`skills`] turns plan actions into the sequence of targets (rise, via the transit point, enter, descend, close or
//! open the gripper).

pub mod controller;
pub mod primitives;
pub mod qp;
pub mod skills;

pub use controller::{Clearance, Controller, Obstacle, Problem, Target, Tick};
pub use qp::QpStatus;
