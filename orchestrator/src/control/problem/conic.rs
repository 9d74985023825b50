//! The conic program of one MPC step (FORMULATION.md): variable layout, scaling, and the data
//! `P, q, A, b` emitted in a fixed order so the sparsity pattern never changes between steps.
//!
//! Clarabel form: minimise `½ xᵀPx + qᵀx` subject to `s = b − Ax ∈ K`, with
//! `K = {0}^N × R₊^m × (SOC₃)^k` in this row order.

use clarabel::solver::SupportedConeT;

use super::sparse::Triplets;
use super::{StepData, cosines, sc_voltage_bounds, soc_b_bounds, v_ref};
use crate::control::params::{Injection, MpcParams};

/// Scales of the solver variables (solver value × scale = value in the unit named).
pub const S_IB: f64 = 100.0; // A
pub const S_IEX: f64 = 10.0; // A
pub const S_P: f64 = 100.0; // kW
pub const S_Z: f64 = 100.0; // z = v²/v_0² − 1 (dimensionless)
pub const S_W: f64 = 100.0; // w = v/v_0 − 1 (dimensionless)
pub const S_A: f64 = 100.0; // kW
pub const S_S: f64 = 100.0; // kW
/// Cost scale: the solver minimises J / J_S (J in W-equivalent cost units).
pub const J_S: f64 = 1000.0;

/// Index layout of the solver variables and the row counts of each cone block.
#[derive(Debug, Clone)]
pub struct Layout {
    pub n: usize,
    pub ib: usize,
    /// `(x_iex, x_u)` when I_ex is a decision (u ≥ 1/x_iex carries λ2/I_ex²).
    pub iex: Option<(usize, usize)>,
    pub p0: usize,
    pub z1: usize,
    pub w1: usize,
    pub l1: usize,
    pub a0: usize,
    pub s: usize,
    pub nvar: usize,
    pub n_eq: usize,
    pub n_nonneg: usize,
    pub n_soc: usize,
}

impl Layout {
    pub fn new(p: &MpcParams) -> Self {
        let n = p.horizon;
        let optimised = matches!(p.injection, Injection::Optimised { .. });
        let ib = 0;
        let iex = optimised.then_some((1, 2));
        let p0 = if optimised { 3 } else { 1 };
        let z1 = p0 + n;
        let w1 = z1 + n;
        let l1 = w1 + n;
        let a0 = l1 + (n - 1);
        let s = a0 + n;
        Self {
            n,
            ib,
            iex,
            p0,
            z1,
            w1,
            l1,
            a0,
            s,
            nvar: s + 1,
            n_eq: n,
            n_nonneg: 8 * n + 4 + if optimised { 2 } else { 0 },
            n_soc: n + (n - 1) + usize::from(optimised),
        }
    }

    pub fn rows(&self) -> usize {
        self.n_eq + self.n_nonneg + 3 * self.n_soc
    }

    pub fn cones(&self) -> Vec<SupportedConeT<f64>> {
        let mut c = vec![
            SupportedConeT::ZeroConeT(self.n_eq),
            SupportedConeT::NonnegativeConeT(self.n_nonneg),
        ];
        c.extend((0..self.n_soc).map(|_| SupportedConeT::SecondOrderConeT(3)));
        c
    }

    /// x_p index of step k (0..N−1).
    pub fn p(&self, k: usize) -> usize {
        self.p0 + k
    }
    /// x_z index of state k (1..=N).
    pub fn z(&self, k: usize) -> usize {
        self.z1 + k - 1
    }
    /// x_w index of state k (1..=N).
    pub fn w(&self, k: usize) -> usize {
        self.w1 + k - 1
    }
    /// x_ℓ index of step k (1..N−1).
    pub fn l(&self, k: usize) -> usize {
        self.l1 + k - 1
    }
    /// x_a index of step k (0..N−1).
    pub fn a(&self, k: usize) -> usize {
        self.a0 + k
    }
}

/// Conic data of one step; the triplet order (hence the pattern) depends only on the layout.
#[derive(Debug, Default, Clone)]
pub struct ProblemData {
    pub p: Triplets,
    pub q: Vec<f64>,
    pub a: Triplets,
    pub b: Vec<f64>,
    /// Constant part of J/J_S not represented in the solver (fixed-I_ex battery loss).
    pub constant: f64,
}

/// Row cursor over the three blocks (equalities, nonnegative rows, cones) and the A, b it writes.
struct Rows<'o> {
    a: &'o mut Triplets,
    b: &'o mut [f64],
    eq: usize,
    nn: usize,
    soc: usize,
}

impl<'o> Rows<'o> {
    fn new(lay: &Layout, a: &'o mut Triplets, b: &'o mut [f64]) -> Self {
        Self {
            a,
            b,
            eq: 0,
            nn: lay.n_eq,
            soc: lay.n_eq + lay.n_nonneg,
        }
    }
    fn next_eq(&mut self) -> usize {
        self.eq += 1;
        self.eq - 1
    }
    fn next_nn(&mut self) -> usize {
        self.nn += 1;
        self.nn - 1
    }
    fn next_soc(&mut self) -> usize {
        self.soc += 1;
        self.soc - 1
    }
    fn entry(&mut self, row: usize, col: usize, value: f64) {
        self.a.push(row, col, value);
    }
    fn rhs(&mut self, row: usize, value: f64) {
        self.b[row] = value;
    }
    /// Every block filled exactly to the layout's row counts.
    fn finish(&self, lay: &Layout) {
        debug_assert_eq!(self.eq, lay.n_eq);
        debug_assert_eq!(self.nn, lay.n_eq + lay.n_nonneg);
        debug_assert_eq!(self.soc, lay.rows());
    }
}

/// Emit P, q, A, b for `d` into `out` (cleared first), piece by piece in FORMULATION.md's order;
/// the triplet order, hence the pattern, depends only on the layout.
pub fn assemble(lay: &Layout, prm: &MpcParams, d: &StepData, out: &mut ProblemData) {
    let step = Step::new(lay, prm, d);
    out.p.clear();
    out.a.clear();
    out.q.clear();
    out.q.resize(lay.nvar, 0.0);
    out.b.clear();
    out.b.resize(lay.rows(), 0.0);
    out.constant = step.objective(&mut out.p, &mut out.q);

    let mut r = Rows::new(lay, &mut out.a, &mut out.b);
    step.sc_energy(&mut r);
    step.power_balance(&mut r);
    step.sc_band(&mut r);
    step.sc_current(&mut r);
    step.battery_current(&mut r);
    step.battery_soc(&mut r);
    step.i_ex_box(&mut r);
    step.voltage_cones(&mut r);
    step.loss_cones(&mut r);
    step.injection_cone(&mut r);
    r.finish(lay);
}

/// One step's data with what every piece derives from it.
struct Step<'a> {
    lay: &'a Layout,
    prm: &'a MpcParams,
    d: &'a StepData,
    /// Cosines c_k of the injection, k = 0..N−1.
    c: Vec<f64>,
    /// I_ex (A) when it is data (fixed injection); 0 when it is a decision or absent.
    i_fixed: f64,
}

impl<'a> Step<'a> {
    fn new(lay: &'a Layout, prm: &'a MpcParams, d: &'a StepData) -> Self {
        let i_fixed = match prm.injection {
            Injection::None | Injection::Optimised { .. } => 0.0,
            Injection::Fixed { i_ex, .. } => i_ex,
        };
        Self {
            lay,
            prm,
            d,
            c: cosines(prm, d.t),
            i_fixed,
        }
    }

    /// P and q of J / J_S; returns the constant part. The SC states are normalised by the
    /// measured voltage v_0 (z = v²/v_0² − 1, w = v/v_0 − 1): they start at 0 and stay small
    /// over the horizon, which keeps the data well conditioned.
    fn objective(&self, pm: &mut Triplets, q: &mut [f64]) -> f64 {
        let (lay, prm, d) = (self.lay, self.prm, self.d);
        let n = lay.n;
        let v0 = d.v_sc;
        let vr = v_ref(prm);
        let sum_c: f64 = self.c.iter().sum();
        let sum_c2: f64 = self.c.iter().map(|x| x * x).sum();
        let mut constant = 0.0;
        let rs = d.r_s_hat;
        pm.push(lay.ib, lay.ib, 2.0 * rs * S_IB * S_IB * n as f64 / J_S);
        if let (Some((ie, u)), Injection::Optimised { lambda2, .. }) = (lay.iex, &prm.injection) {
            pm.push(lay.ib, ie, 2.0 * rs * S_IB * S_IEX * sum_c / J_S);
            pm.push(ie, ie, 2.0 * rs * S_IEX * S_IEX * sum_c2 / J_S);
            pm.push(u, u, 2.0 * n as f64 * lambda2 / (S_IEX * S_IEX * J_S));
        } else {
            let i_fixed = self.i_fixed;
            q[lay.ib] = 2.0 * rs * S_IB * i_fixed * sum_c / J_S;
            constant = rs * i_fixed * i_fixed * sum_c2 / J_S;
        }
        // SC loss at step 0: v_0 is data, so R_SC (1000 p_0 / v_0)² is a plain quadratic.
        pm.push(
            lay.p(0),
            lay.p(0),
            2.0 * prm.limits.r_sc * (1000.0 * S_P / d.v_sc).powi(2) / J_S,
        );
        for k in 1..n {
            q[lay.l(k)] = 1000.0 / J_S;
        }
        // λ1 (v − v_ref)² = λ1 (v_0² z − 2 v_ref v_0 w + (v_0 − v_ref)²) at w = √(1+z) − 1.
        for k in 1..=n {
            q[lay.z(k)] = prm.lambda1 * v0 * v0 / (S_Z * J_S);
            q[lay.w(k)] = -2.0 * prm.lambda1 * vr * v0 / (S_W * J_S);
        }
        constant += n as f64 * prm.lambda1 * (v0 - vr).powi(2) / J_S;
        q[lay.s] = prm.slack_weight_per_kw * S_S / J_S;
        constant
    }

    /// SC energy update E_{k+1} = E_k − T_s p_k, in x_z = S_Z (E/E_ref − 1).
    fn sc_energy(&self, r: &mut Rows) {
        let (lay, v0) = (self.lay, self.d.v_sc);
        let e0 = self.prm.limits.c_sc * v0 * v0 / 2000.0; // kJ
        let g = self.prm.ts * S_P * S_Z / e0;
        for k in 0..lay.n {
            let row = r.next_eq();
            r.entry(row, lay.z(k + 1), 1.0);
            r.entry(row, lay.p(k), g);
            if k > 0 {
                r.entry(row, lay.z(k), -1.0);
            }
        }
    }

    /// Power balance |m_k| ≤ a_k with m_k = P_d − P_b,k − p_k (rows in units of S_A kW), the
    /// ε-budget Σ a_k ≤ ε + s and s ≥ 0.
    fn power_balance(&self, r: &mut Rows) {
        let lay = self.lay;
        let kb = self.prm.limits.v_b / 1000.0 / S_A; // kW per A, per S_A
        for (k, &ck) in self.c.iter().enumerate() {
            let fixed = kb * self.i_fixed * ck;
            for sign in [1.0, -1.0] {
                // sign·m_k − a_k ≤ 0
                let row = r.next_nn();
                r.entry(row, lay.ib, -sign * kb * S_IB);
                if let Some((ie, _)) = lay.iex {
                    r.entry(row, ie, -sign * kb * S_IEX * ck);
                }
                r.entry(row, lay.p(k), -sign * S_P / S_A);
                r.entry(row, lay.a(k), -1.0);
                r.rhs(row, -sign * (self.d.p_demand_kw / S_A - fixed));
            }
        }
        let row = r.next_nn();
        for k in 0..lay.n {
            r.entry(row, lay.a(k), 1.0);
        }
        r.entry(row, lay.s, -S_S / S_A);
        r.rhs(row, self.prm.epsilon_kw / S_A);
        let row = r.next_nn();
        r.entry(row, lay.s, -1.0);
    }

    /// SC SoC band on the predicted states, as bounds on z.
    fn sc_band(&self, r: &mut Rows) {
        let v0 = self.d.v_sc;
        let (v_lo, v_hi) = sc_voltage_bounds(self.prm, v0);
        let z_of = |v: f64| S_Z * (v * v / (v0 * v0) - 1.0);
        for k in 1..=self.lay.n {
            let row = r.next_nn();
            r.entry(row, self.lay.z(k), 1.0);
            r.rhs(row, z_of(v_hi));
            let row = r.next_nn();
            r.entry(row, self.lay.z(k), -1.0);
            r.rhs(row, -z_of(v_lo));
        }
    }

    /// SC current bounds: i_min v_k ≤ 1000 p_k ≤ i_max v_k; v_0 is data, v_k ≥ v_0 (1 + w_k).
    fn sc_current(&self, r: &mut Rows) {
        let (lay, l, v0) = (self.lay, &self.prm.limits, self.d.v_sc);
        let row = r.next_nn();
        r.entry(row, lay.p(0), 1.0);
        r.rhs(row, l.i_sc_max * v0 / (1000.0 * S_P));
        let row = r.next_nn();
        r.entry(row, lay.p(0), -1.0);
        r.rhs(row, -l.i_sc_min * v0 / (1000.0 * S_P));
        for k in 1..lay.n {
            let row = r.next_nn();
            r.entry(row, lay.p(k), 1.0);
            r.entry(row, lay.w(k), -l.i_sc_max * v0 / (1000.0 * S_P * S_W));
            r.rhs(row, l.i_sc_max * v0 / (1000.0 * S_P));
            let row = r.next_nn();
            r.entry(row, lay.p(k), -1.0);
            r.entry(row, lay.w(k), l.i_sc_min * v0 / (1000.0 * S_P * S_W));
            r.rhs(row, -l.i_sc_min * v0 / (1000.0 * S_P));
        }
    }

    /// Battery current i_b + I_ex c_k ∈ [i_b,min, i_b,max] ∀k ⇔ two rows at c_max, c_min
    /// (I_ex ≥ 0).
    fn battery_current(&self, r: &mut Rows) {
        let (lay, l) = (self.lay, &self.prm.limits);
        let (c_max, c_min) = self
            .c
            .iter()
            .fold((f64::MIN, f64::MAX), |(hi, lo), &x| (hi.max(x), lo.min(x)));
        let row = r.next_nn();
        r.entry(row, lay.ib, 1.0);
        if let Some((ie, _)) = lay.iex {
            r.entry(row, ie, S_IEX / S_IB * c_max);
        }
        r.rhs(row, (l.i_b_max - self.i_fixed * c_max) / S_IB);
        let row = r.next_nn();
        r.entry(row, lay.ib, -1.0);
        if let Some((ie, _)) = lay.iex {
            r.entry(row, ie, -S_IEX / S_IB * c_min);
        }
        r.rhs(row, -(l.i_b_min - self.i_fixed * c_min) / S_IB);
    }

    /// Battery SoC over the horizon: T_s Σ_{j<k} (i_b + I_ex c_j) / (3600 Q_b) within the band.
    /// The margins are capped where the row is redundant anyway (|Σ_{j<k} i_j| ≤ k·max|i|), so
    /// b stays well scaled.
    fn battery_soc(&self, r: &mut Rows) {
        let (lay, l, d) = (self.lay, &self.prm.limits, self.d);
        let n = lay.n;
        let (soc_lo, soc_hi) = soc_b_bounds(self.prm, d.soc_b);
        let per = 3600.0 * l.q_b_ah / (self.prm.ts * S_IB);
        let cap = 2.0 * n as f64 * l.i_b_max.max(-l.i_b_min) / S_IB + 1.0;
        let mut partial = 0.0;
        for k in 1..=n {
            partial += self.c[k - 1];
            let fixed = self.i_fixed * partial / S_IB;
            let row = r.next_nn();
            r.entry(row, lay.ib, k as f64);
            if let Some((ie, _)) = lay.iex {
                r.entry(row, ie, S_IEX / S_IB * partial);
            }
            r.rhs(row, ((d.soc_b - soc_lo) * per).min(cap) - fixed);
            let row = r.next_nn();
            r.entry(row, lay.ib, -(k as f64));
            if let Some((ie, _)) = lay.iex {
                r.entry(row, ie, -S_IEX / S_IB * partial);
            }
            r.rhs(row, ((soc_hi - d.soc_b) * per).min(cap) + fixed);
        }
    }

    /// I_ex ∈ [I_ex,min, I_ex,max] when it is a decision.
    fn i_ex_box(&self, r: &mut Rows) {
        if let (
            Some((ie, _)),
            Injection::Optimised {
                i_ex_min, i_ex_max, ..
            },
        ) = (self.lay.iex, &self.prm.injection)
        {
            let row = r.next_nn();
            r.entry(row, ie, 1.0);
            r.rhs(row, i_ex_max / S_IEX);
            let row = r.next_nn();
            r.entry(row, ie, -1.0);
            r.rhs(row, -i_ex_min / S_IEX);
        }
    }

    /// Voltage: (1 + w_k)² ≤ 1 + z_k  ⇔  ‖(1 + w, z/2)‖ ≤ 1 + z/2.
    fn voltage_cones(&self, r: &mut Rows) {
        let lay = self.lay;
        for k in 1..=lay.n {
            let r0 = r.next_soc();
            r.entry(r0, lay.z(k), -0.5 / S_Z);
            r.rhs(r0, 1.0);
            let r1 = r.next_soc();
            r.entry(r1, lay.z(k), -0.5 / S_Z);
            let r2 = r.next_soc();
            r.entry(r2, lay.w(k), -1.0 / S_W);
            r.rhs(r2, 1.0);
        }
    }

    /// SC loss at k ≥ 1: ℓ_k (1 + z_k) ≥ β p_k² (ℓ in kW), a rotated cone.
    fn loss_cones(&self, r: &mut Rows) {
        let (lay, v0) = (self.lay, self.d.v_sc);
        let beta = self.prm.limits.r_sc * 1000.0 * S_P * S_P / (v0 * v0);
        for k in 1..lay.n {
            let r0 = r.next_soc();
            r.entry(r0, lay.l(k), -0.5);
            r.entry(r0, lay.z(k), -0.5 / S_Z);
            r.rhs(r0, 0.5);
            let r1 = r.next_soc();
            r.entry(r1, lay.l(k), -0.5);
            r.entry(r1, lay.z(k), 0.5 / S_Z);
            r.rhs(r1, -0.5);
            let r2 = r.next_soc();
            r.entry(r2, lay.p(k), -beta.sqrt());
        }
    }

    /// λ2 / I_ex²: u · x_iex ≥ 1 and the cost carries u² (so u = 1/x_iex at the optimum).
    fn injection_cone(&self, r: &mut Rows) {
        if let Some((ie, u)) = self.lay.iex {
            let r0 = r.next_soc();
            r.entry(r0, u, -0.5);
            r.entry(r0, ie, -0.5);
            let r1 = r.next_soc();
            r.entry(r1, u, -0.5);
            r.entry(r1, ie, 0.5);
            let r2 = r.next_soc();
            r.rhs(r2, 1.0);
        }
    }
}
