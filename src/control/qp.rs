//! The quadratic program of one control tick, solved by Clarabel (the only file that imports it).
//!
//! `min ½ xᵀ P x + cᵀ x  subject to  A x ≤ b`, with `P` symmetric positive semi-definite, passed to Clarabel as
//! `A x + s = b, s ∈ ℝ₊ᵐ` (its nonnegative cone), `P` as its upper triangle. Dense inputs, compressed each tick:
//! the problem is small (7 variables, ~23 rows once the rows no velocity can violate are left out: see `control`).

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus};
use nalgebra::{DMatrix, DVector};

/// How a solve ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum QpStatus {
    Solved,
    /// The constraints admit no solution this tick.
    Infeasible,
    /// The solver stopped without a usable answer (iterations, numerical trouble) or returned non-finite values.
    Failed,
}

/// The result of one solve: `x` only when solved and finite.
#[derive(Clone, Debug)]
pub struct QpSolution {
    pub x: Option<DVector<f64>>,
    pub status: QpStatus,
    pub iterations: u32,
    /// Clarabel's own measure of its solve time.
    pub solver_time_s: f64,
}

/// Options of [`solve`].
#[derive(Clone, Copy, Debug)]
pub struct QpOptions {
    /// Clarabel's feasibility and gap tolerances. Default 1e-6.
    pub tolerance: f64,
    /// Default 50.
    pub max_iterations: u32,
}

impl Default for QpOptions {
    fn default() -> Self {
        QpOptions { tolerance: 1e-6, max_iterations: 50 }
    }
}

/// Column-compressed copy of a dense matrix; `upper` keeps only the upper triangle (for `P`).
fn compress(m: &DMatrix<f64>, upper: bool) -> CscMatrix<f64> {
    let mut colptr = Vec::with_capacity(m.ncols() + 1);
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    colptr.push(0);
    for j in 0..m.ncols() {
        let rows = if upper { j + 1 } else { m.nrows() };
        for i in 0..rows {
            let v = m[(i, j)];
            if v != 0.0 {
                rowval.push(i);
                nzval.push(v);
            }
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(m.nrows(), m.ncols(), colptr, rowval, nzval)
}

/// Solves `min ½ xᵀ P x + cᵀ x  s.t.  A x ≤ b`.
pub fn solve(
    p: &DMatrix<f64>,
    c: &DVector<f64>,
    a: &DMatrix<f64>,
    b: &DVector<f64>,
    options: &QpOptions,
) -> QpSolution {
    let failed = QpSolution { x: None, status: QpStatus::Failed, iterations: 0, solver_time_s: 0.0 };
    let finite = |values: &[f64]| values.iter().all(|v| v.is_finite());
    if !finite(p.as_slice()) || !finite(c.as_slice()) || !finite(a.as_slice()) || !finite(b.as_slice()) {
        return failed;
    }
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_feas(options.tolerance)
        .tol_gap_abs(options.tolerance)
        .tol_gap_rel(options.tolerance)
        .max_iter(options.max_iterations)
        .build()
        .expect("the settings above are valid");
    let cones = [NonnegativeConeT(a.nrows())];
    let Ok(mut solver) =
        DefaultSolver::new(&compress(p, true), c.as_slice(), &compress(a, false), b.as_slice(), &cones, settings)
    else {
        return failed;
    };
    solver.solve();
    let solution = &solver.solution;
    let status = match solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => QpStatus::Solved,
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => QpStatus::Infeasible,
        _ => QpStatus::Failed,
    };
    let x = (status == QpStatus::Solved && finite(&solution.x)).then(|| DVector::from_column_slice(&solution.x));
    let status = if status == QpStatus::Solved && x.is_none() { QpStatus::Failed } else { status };
    QpSolution { x, status, iterations: solution.iterations, solver_time_s: solution.solve_time }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_box_constrained_quadratic_lands_on_its_bound() {
        // min (x − 2)² + (y + 1)²  s.t.  x ≤ 1, −y ≤ 0.5
        let p = DMatrix::from_diagonal(&DVector::from_vec(vec![2.0, 2.0]));
        let c = DVector::from_vec(vec![-4.0, 2.0]);
        let a = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -1.0]);
        let b = DVector::from_vec(vec![1.0, 0.5]);
        let s = solve(&p, &c, &a, &b, &QpOptions::default());
        assert_eq!(s.status, QpStatus::Solved);
        let x = s.x.unwrap();
        assert!((x[0] - 1.0).abs() < 1e-5 && (x[1] + 0.5).abs() < 1e-5, "{x}");
    }

    #[test]
    fn contradictory_constraints_are_reported_infeasible_without_a_solution() {
        let p = DMatrix::identity(1, 1);
        let c = DVector::zeros(1);
        let a = DMatrix::from_row_slice(2, 1, &[1.0, -1.0]);
        let b = DVector::from_vec(vec![-1.0, -1.0]); // x ≤ −1 and x ≥ 1
        let s = solve(&p, &c, &a, &b, &QpOptions::default());
        assert_eq!(s.status, QpStatus::Infeasible);
        assert!(s.x.is_none());
    }

    #[test]
    fn non_finite_input_fails_without_calling_the_solver() {
        let p = DMatrix::identity(1, 1);
        let s = solve(
            &p,
            &DVector::from_element(1, f64::NAN),
            &DMatrix::zeros(0, 1),
            &DVector::zeros(0),
            &QpOptions::default(),
        );
        assert_eq!(s.status, QpStatus::Failed);
    }
}
