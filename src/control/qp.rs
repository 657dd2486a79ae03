//! The quadratic program of one control tick, solved by Clarabel (the only file that imports it).
//!
//! `min ½ xᵀ P x + cᵀ x  subject to  A x ≤ b`, with `P` symmetric positive semi-definite, passed to Clarabel as
//! `A x + s = b, s ∈ ℝ₊ᵐ` (its nonnegative cone), `P` as its upper triangle. Dense inputs: the problem is small
//! (7 variables, ~25 rows once the rows no velocity can violate are left out: see `control`).
//!
//! [`QpSolver`] keeps one Clarabel solver across solves of problems of one shape (`n`, `m`). Its sparsity pattern
//! is the union of the entries that have been nonzero in `P`'s upper triangle and in `A` since it was built
//! (entries zero this time are passed as explicit zeros), so a problem that fits only overwrites the values
//! (`update_P`, `update_A`, `update_q`, `update_b`) and reuses the KKT assembly, the ordering and the symbolic
//! factorisation; presolve is off, as Clarabel allows updates only then. A new shape, a nonzero outside the
//! pattern, or a last solve that did not succeed makes it build a new solver. The updates keep the equilibration
//! computed at the build (Clarabel rescales new values with it); any positive scaling is valid, and the
//! controller's rows are of one scale. [`solve`] is the one-off form (a new solver each call). Both give the same
//! solution up to the solver's tolerance: the pattern is a storage choice, not part of the problem.
//!
//! Measured on the paper's runs (issue 30; instructions counted by callgrind, so the shared machine's noise does
//! not enter): a new solver per tick cost 1.07 M instructions a tick, the kept solver 0.52 M (7.9 and 7.7
//! iterations a tick). Keeping every row of the controller's QP (~60, those that cannot bind relaxed, so that the
//! shape never changes) took 9.6–9.8 iterations and about twice the time of a new solver per tick: the solver's
//! work per iteration grows with the rows, bound or not, while the count of the rows that can bind changes only
//! every few tens of ticks. A pattern of every entry (zeros included) instead of the nonzeros was slower again.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
};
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
    /// Clarabel's own measure of this solve's time: its setup when the solver was (re)built for this solve, the
    /// data updates otherwise, then the solve itself.
    pub solver_time_s: f64,
}

/// Options of [`solve`] and [`QpSolver`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QpOptions {
    /// Clarabel's feasibility and gap tolerances. Default 1e-6: at 1e-5 the paper runs end 1 mm from their
    /// goldens (the solutions steer the arm a little differently), at 1e-4 Task 2 is 7 mm off.
    pub tolerance: f64,
    /// Default 50.
    pub max_iterations: u32,
}

impl Default for QpOptions {
    fn default() -> Self {
        QpOptions { tolerance: 1e-6, max_iterations: 50 }
    }
}

impl QpOptions {
    fn settings(&self) -> DefaultSettings<f64> {
        DefaultSettingsBuilder::default()
            .verbose(false)
            .tol_feas(self.tolerance)
            .tol_gap_abs(self.tolerance)
            .tol_gap_rel(self.tolerance)
            .max_iter(self.max_iterations)
            // Data updates are refused once presolve has changed the problem; our bounds are finite, so it would
            // remove nothing anyway.
            .presolve_enable(false)
            // Iterative refinement of each KKT solve took a third of a solve's time here and changed nothing
            // measurable: the same iterations, the same runs (the statically regularised factorisation is
            // accurate enough for a problem this small and well scaled).
            .iterative_refinement_enable(false)
            .build()
            .expect("the settings above are valid")
    }
}

/// Solves `min ½ xᵀ P x + cᵀ x  s.t.  A x ≤ b` with a new solver.
pub fn solve(
    p: &DMatrix<f64>,
    c: &DVector<f64>,
    a: &DMatrix<f64>,
    b: &DVector<f64>,
    options: &QpOptions,
) -> QpSolution {
    QpSolver::new(*options).solve(p, c, a, b)
}

/// A Clarabel solver kept across solves of problems with the same dimensions (see the module docs).
#[derive(Default)]
pub struct QpSolver {
    options: QpOptions,
    kept: Option<Kept>,
    builds: u64,
}

impl std::fmt::Debug for QpSolver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("QpSolver")
            .field("options", &self.options)
            .field("kept", &self.kept.as_ref().map(|k| (k.n, k.m)))
            .field("builds", &self.builds)
            .finish()
    }
}

impl Clone for QpSolver {
    /// A clone starts without a solver (Clarabel's is not `Clone`); its first solve builds one.
    fn clone(&self) -> Self {
        QpSolver { options: self.options, kept: None, builds: 0 }
    }
}

/// The solver and the pattern it was built with.
struct Kept {
    solver: DefaultSolver<f64>,
    n: usize,
    m: usize,
    /// Per entry of `P` (column-major, `n × n`): in the pattern. Only the upper triangle is ever set.
    p_mask: Vec<bool>,
    /// Per entry of `A` (column-major, `m × n`): in the pattern.
    a_mask: Vec<bool>,
    /// Column-major indices of the pattern's entries, in Clarabel's (CSC) order.
    p_entries: Vec<usize>,
    a_entries: Vec<usize>,
    /// The values of this solve, in pattern order.
    p_values: Vec<f64>,
    a_values: Vec<f64>,
    q_values: Vec<f64>,
    b_values: Vec<f64>,
}

/// Whether entry `k` (column-major) of an `n × n` matrix lies in its upper triangle.
fn upper(k: usize, n: usize) -> bool {
    k % n <= k / n
}

/// The CSC matrix of the entries of `m` (`rows × cols`) that `mask` keeps, zeros included; fills `entries`.
fn csc(m: &[f64], rows: usize, cols: usize, mask: &[bool], entries: &mut Vec<usize>) -> CscMatrix<f64> {
    entries.clear();
    let mut colptr = Vec::with_capacity(cols + 1);
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    colptr.push(0);
    for j in 0..cols {
        for i in 0..rows {
            let k = j * rows + i;
            if mask[k] {
                entries.push(k);
                rowval.push(i);
                nzval.push(m[k]);
            }
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(rows, cols, colptr, rowval, nzval)
}

impl QpSolver {
    pub fn new(options: QpOptions) -> QpSolver {
        QpSolver { options, kept: None, builds: 0 }
    }

    pub fn options(&self) -> QpOptions {
        self.options
    }

    /// How many Clarabel solvers this one has built.
    pub fn builds(&self) -> u64 {
        self.builds
    }

    /// Solves `min ½ xᵀ P x + cᵀ x  s.t.  A x ≤ b`, updating the kept solver when the problem fits its pattern.
    pub fn solve(&mut self, p: &DMatrix<f64>, c: &DVector<f64>, a: &DMatrix<f64>, b: &DVector<f64>) -> QpSolution {
        let failed = QpSolution { x: None, status: QpStatus::Failed, iterations: 0, solver_time_s: 0.0 };
        let finite = |values: &[f64]| values.iter().all(|v| v.is_finite());
        if !finite(p.as_slice()) || !finite(c.as_slice()) || !finite(a.as_slice()) || !finite(b.as_slice()) {
            return failed;
        }
        let (n, m) = (c.len(), b.len());
        if p.shape() != (n, n) || a.shape() != (m, n) {
            return failed;
        }
        let fits = self.kept.as_ref().is_some_and(|k| {
            let outside = |values: &[f64], mask: &[bool]| values.iter().zip(mask).any(|(&v, &kept)| v != 0.0 && !kept);
            k.n == n
                && k.m == m
                && !p.as_slice().iter().enumerate().any(|(i, &v)| v != 0.0 && upper(i, n) && !k.p_mask[i])
                && !outside(a.as_slice(), &k.a_mask)
        });
        if fits {
            let kept = self.kept.as_mut().expect("fits");
            let timers = kept.solver.timers.as_mut().expect("Clarabel keeps its timers between solves");
            // Clarabel's solve time is the sum of its top-level timers, and a solve resets only its own: clear the
            // setup of the build and the post-processing of the last solve, and time the updates.
            timers.reset_timer("setup");
            timers.reset_timer("post-process");
            timers.reset_timer("update");
            timers.start_as_current("update");
            let updated = kept.update(p, c, a, b);
            kept.solver.timers.as_mut().expect("put back").stop_current();
            if updated.is_err() {
                self.kept = None;
                return failed;
            }
        } else {
            // Same shape: the pattern grows by the new nonzeros. New shape: the nonzeros of this problem.
            let (p_mask, a_mask) = match self.kept.take() {
                Some(k) if k.n == n && k.m == m => (k.p_mask, k.a_mask),
                _ => (vec![false; n * n], vec![false; m * n]),
            };
            let p_mask = p_mask
                .iter()
                .zip(p.as_slice())
                .enumerate()
                .map(|(i, (&kept, &v))| upper(i, n) && (kept || v != 0.0))
                .collect::<Vec<_>>();
            let a_mask = a_mask.iter().zip(a.as_slice()).map(|(&kept, &v)| kept || v != 0.0).collect();
            let Some(kept) = Kept::build(p, c, a, b, p_mask, a_mask, self.options.settings()) else {
                return failed;
            };
            self.kept = Some(kept);
            self.builds += 1;
        }
        let kept = self.kept.as_mut().expect("kept or built above");
        kept.solver.solve();
        let solution = &kept.solver.solution;
        let status = match solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => QpStatus::Solved,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => QpStatus::Infeasible,
            _ => QpStatus::Failed,
        };
        let x = (status == QpStatus::Solved && finite(&solution.x)).then(|| DVector::from_column_slice(&solution.x));
        let status = if status == QpStatus::Solved && x.is_none() { QpStatus::Failed } else { status };
        let result = QpSolution { x, status, iterations: solution.iterations, solver_time_s: solution.solve_time };
        if status != QpStatus::Solved {
            // Cheap insurance: whatever a failed or infeasible solve left in the solver is not carried into the
            // next one.
            self.kept = None;
        }
        result
    }
}

impl Kept {
    fn build(
        p: &DMatrix<f64>,
        c: &DVector<f64>,
        a: &DMatrix<f64>,
        b: &DVector<f64>,
        p_mask: Vec<bool>,
        a_mask: Vec<bool>,
        settings: DefaultSettings<f64>,
    ) -> Option<Kept> {
        let (n, m) = (c.len(), b.len());
        let (mut p_entries, mut a_entries) = (Vec::new(), Vec::new());
        let p_csc = csc(p.as_slice(), n, n, &p_mask, &mut p_entries);
        let a_csc = csc(a.as_slice(), m, n, &a_mask, &mut a_entries);
        let cones = [NonnegativeConeT(m)];
        let solver = DefaultSolver::new(&p_csc, c.as_slice(), &a_csc, b.as_slice(), &cones, settings).ok()?;
        let (p_values, a_values) = (p_csc.nzval, a_csc.nzval);
        let (q_values, b_values) = (c.as_slice().to_vec(), b.as_slice().to_vec());
        Some(Kept { solver, n, m, p_mask, a_mask, p_entries, a_entries, p_values, a_values, q_values, b_values })
    }

    fn update(
        &mut self,
        p: &DMatrix<f64>,
        c: &DVector<f64>,
        a: &DMatrix<f64>,
        b: &DVector<f64>,
    ) -> Result<(), clarabel::solver::DataUpdateError> {
        for (value, &k) in self.p_values.iter_mut().zip(&self.p_entries) {
            *value = p.as_slice()[k];
        }
        for (value, &k) in self.a_values.iter_mut().zip(&self.a_entries) {
            *value = a.as_slice()[k];
        }
        self.q_values.copy_from_slice(c.as_slice());
        self.b_values.copy_from_slice(b.as_slice());
        self.solver.update_P(&self.p_values)?;
        self.solver.update_A(&self.a_values)?;
        self.solver.update_q(&self.q_values)?;
        self.solver.update_b(&self.b_values)
    }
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

    /// A problem of the controller's shape (`n` variables, `m` rows), its values varying with `k`: `P` dense and
    /// positive definite, `A` with zeros where `k` says (a row that does not involve every variable), `b > 0` so
    /// that `x = 0` is feasible and some rows bind.
    fn problem(n: usize, m: usize, k: usize) -> (DMatrix<f64>, DVector<f64>, DMatrix<f64>, DVector<f64>) {
        let wave = |i: usize, j: usize| ((i * 31 + j * 17 + k * 7) as f64 * 0.37).sin();
        let root = DMatrix::from_fn(n, n, |i, j| wave(i, j) + if i == j { 1.5 } else { 0.0 });
        let p = root.transpose() * &root + DMatrix::identity(n, n) * 0.1;
        let c = DVector::from_fn(n, |i, _| 3.0 * wave(i, 99));
        let a = DMatrix::from_fn(m, n, |i, j| if (i + j + k).is_multiple_of(5) { 0.0 } else { wave(i + 50, j) });
        let b = DVector::from_fn(m, |i, _| 0.05 + 0.5 * wave(i, 7).abs());
        (p, c, a, b)
    }

    /// Both solved, with solutions within `tolerance` of each other (relative to the larger entry, at least 1).
    fn assert_same(kept: &QpSolution, fresh: &QpSolution, tolerance: f64, what: &str) {
        assert_eq!((kept.status, fresh.status), (QpStatus::Solved, QpStatus::Solved), "{what}");
        let (x, y) = (kept.x.as_ref().unwrap(), fresh.x.as_ref().unwrap());
        assert!((x - y).amax() <= tolerance * y.amax().max(1.0), "{what}: {x} vs {y}");
    }

    /// Two solves that both met a 1e-6 tolerance differ here by up to 4e-5 (an interior-point solution is exact only
    /// in the limit; the kept solver also keeps the first problem's equilibration); at 1e-10, by 4e-9.
    #[test]
    fn a_kept_solver_gives_the_solutions_of_a_new_solver_over_a_sequence_of_problems_of_one_shape() {
        let (n, m) = (7, 20);
        let tight = QpOptions { tolerance: 1e-10, ..QpOptions::default() };
        for (options, tolerance) in [(QpOptions::default(), 1e-4), (tight, 1e-7)] {
            let mut kept = QpSolver::new(options);
            let mut binding = 0;
            for k in 0..40 {
                let (p, c, a, b) = problem(n, m, k);
                let fresh = solve(&p, &c, &a, &b, &options);
                let x = kept.solve(&p, &c, &a, &b);
                assert_same(&x, &fresh, tolerance, &format!("problem {k} at {}", options.tolerance));
                let x = x.x.unwrap();
                binding += (&a * &x - &b).iter().filter(|&&r| r > -1e-6).count();
            }
            assert!(binding >= 40, "the sequence binds constraints ({binding} rows over 40 problems)");
            // The zeros of `A` move with `k`: the pattern grows to every entry within a few problems (here 2 builds),
            // then stays.
            assert!(kept.builds() <= 5, "{} builds", kept.builds());
        }
    }

    #[test]
    fn a_change_of_dimensions_builds_a_new_solver_that_solves_the_new_problem() {
        let mut kept = QpSolver::new(QpOptions::default());
        for (k, (n, m)) in [(7, 20), (7, 20), (7, 23), (7, 23), (7, 18), (4, 18), (7, 20)].into_iter().enumerate() {
            let (p, c, a, b) = problem(n, m, 3);
            let fresh = solve(&p, &c, &a, &b, &QpOptions::default());
            assert_same(&kept.solve(&p, &c, &a, &b), &fresh, 1e-4, &format!("problem {k}: {n} × {m}"));
        }
        assert_eq!(kept.builds(), 5, "one build per shape met, none for a repeated shape");
    }

    #[test]
    fn a_kept_solver_reports_non_finite_and_infeasible_problems_and_then_solves_the_next() {
        let (n, m) = (7, 20);
        let mut kept = QpSolver::new(QpOptions::default());
        let (p, c, a, b) = problem(n, m, 0);
        assert_eq!(kept.solve(&p, &c, &a, &b).status, QpStatus::Solved);
        let mut nan = c.clone();
        nan[2] = f64::NAN;
        assert_eq!(kept.solve(&p, &nan, &a, &b).status, QpStatus::Failed);
        // x₀ ≤ −1 and −x₀ ≤ −1 (x₀ ≥ 1) in the first two rows.
        let (mut contradiction, mut bounds) = (a.clone(), b.clone());
        contradiction.row_mut(0).fill(0.0);
        contradiction.row_mut(1).fill(0.0);
        (contradiction[(0, 0)], contradiction[(1, 0)], bounds[0], bounds[1]) = (1.0, -1.0, -1.0, -1.0);
        let infeasible = kept.solve(&p, &c, &contradiction, &bounds);
        assert_eq!(infeasible.status, QpStatus::Infeasible);
        assert!(infeasible.x.is_none());
        let (p, c, a, b) = problem(n, m, 1);
        let fresh = solve(&p, &c, &a, &b, &QpOptions::default());
        assert_same(&kept.solve(&p, &c, &a, &b), &fresh, 1e-4, "after them");
    }
}
