//! Clarabel on the conic statement (`problem::conic`): the solver is built once with nominal
//! data, and each step overwrites its data with `update_P/q/A/b` (the sparsity pattern and the
//! cones never change, FORMULATION.md). Its solution is handed back in the smooth statement's
//! variables, for the polish.

use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus};

use crate::control::params::MpcParams;
use crate::control::problem::StepData;
use crate::control::problem::conic::{self, Layout, ProblemData, S_IB, S_IEX, S_P, S_S};
use crate::control::problem::smooth::Nlp;
use crate::control::problem::sparse::Pattern;
use crate::control::{ControlError, SolveStatus};

/// One Clarabel solver and the storage its data is written into.
pub struct Clarabel {
    layout: Layout,
    p_pattern: Pattern,
    a_pattern: Pattern,
    data: ProblemData,
    p_nz: Vec<f64>,
    a_nz: Vec<f64>,
    solver: DefaultSolver<f64>,
}

fn settings(prm: &MpcParams) -> DefaultSettings<f64> {
    let s = &prm.solver;
    DefaultSettings {
        verbose: false,
        // Presolve would drop rows and forbid the data updates.
        presolve_enable: false,
        input_sparse_dropzeros: false,
        tol_gap_abs: s.tol_gap_abs,
        tol_gap_rel: s.tol_gap_rel,
        tol_feas: s.tol_feas,
        max_iter: s.max_iter,
        equilibrate_enable: s.equilibrate,
        iterative_refinement_enable: s.iterative_refinement,
        ..DefaultSettings::default()
    }
}

fn map_status(s: SolverStatus) -> SolveStatus {
    match s {
        SolverStatus::Solved => SolveStatus::Solved,
        SolverStatus::AlmostSolved => SolveStatus::AlmostSolved,
        SolverStatus::MaxIterations => SolveStatus::MaxIterations,
        SolverStatus::MaxTime => SolveStatus::MaxTime,
        SolverStatus::PrimalInfeasible
        | SolverStatus::DualInfeasible
        | SolverStatus::AlmostPrimalInfeasible
        | SolverStatus::AlmostDualInfeasible => SolveStatus::Infeasible,
        SolverStatus::NumericalError => SolveStatus::NumericalError,
        SolverStatus::InsufficientProgress => SolveStatus::InsufficientProgress,
        SolverStatus::Unsolved | SolverStatus::CallbackTerminated => SolveStatus::Other,
    }
}

impl Clarabel {
    /// Build the solver once, on the problem of `params` at its nominal state.
    pub fn new(params: &MpcParams) -> Result<Self, ControlError> {
        let layout = Layout::new(params);
        let mut data = ProblemData::default();
        conic::assemble(&layout, params, &StepData::nominal(params), &mut data);
        let n = layout.nvar;
        let p_pattern = Pattern::new(n, n, &data.p.entries);
        let a_pattern = Pattern::new(layout.rows(), n, &data.a.entries);
        let p = p_pattern.matrix(&data.p.values);
        let a = a_pattern.matrix(&data.a.values);
        let solver =
            DefaultSolver::new(&p, &data.q, &a, &data.b, &layout.cones(), settings(params))
                .map_err(|e| ControlError::Setup(e.to_string()))?;
        Ok(Self {
            p_nz: p.nzval,
            a_nz: a.nzval,
            layout,
            p_pattern,
            a_pattern,
            data,
            solver,
        })
    }

    /// Apply changed solver settings of `params` (the iteration limit, in tests).
    pub fn update_settings(&mut self, params: &MpcParams) -> Result<(), ControlError> {
        self.solver
            .update_settings(settings(params))
            .map_err(|e| ControlError::Setup(e.to_string()))
    }

    /// Solve the step `d`: its status and interior-point iterations (`Other`, 0 when the data
    /// update was refused).
    pub fn solve(&mut self, params: &MpcParams, d: &StepData) -> (SolveStatus, u32) {
        conic::assemble(&self.layout, params, d, &mut self.data);
        self.p_pattern.scatter(&self.data.p.values, &mut self.p_nz);
        self.a_pattern.scatter(&self.data.a.values, &mut self.a_nz);
        let updated = self
            .solver
            .update_P(&self.p_nz)
            .and_then(|()| self.solver.update_q(&self.data.q))
            .and_then(|()| self.solver.update_A(&self.a_nz))
            .and_then(|()| self.solver.update_b(&self.data.b));
        if updated.is_err() {
            return (SolveStatus::Other, 0);
        }
        self.solver.solve();
        let sol = &self.solver.solution;
        (map_status(sol.status), sol.iterations)
    }

    /// The last solution's x in the smooth problem's variables; None if not finite or outside
    /// the smooth problem's domain.
    pub fn solution(&self, nlp: &Nlp) -> Option<Vec<f64>> {
        let x = &self.solver.solution.x;
        if x.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let lay = &self.layout;
        let mut y = vec![0.0; nlp.dim];
        y[0] = S_IB * x[lay.ib];
        if let (Some(j), Some((ie, _))) = (nlp.iex, lay.iex) {
            y[j] = S_IEX * x[ie];
        }
        for k in 0..lay.n {
            y[nlp.p0 + k] = S_P * x[lay.p(k)];
        }
        y[nlp.s] = (S_S * x[lay.s]).max(0.0);
        nlp.in_domain(&y).then_some(y)
    }

    /// The last solution's slacks and duals of the nonnegative block, in the rows' order (the
    /// order the polish reads).
    pub fn nonnegative_block(&self) -> (&[f64], &[f64]) {
        let sol = &self.solver.solution;
        let nn = self.layout.n_eq..self.layout.n_eq + self.layout.n_nonneg;
        (&sol.s[nn.clone()], &sol.z[nn])
    }
}
