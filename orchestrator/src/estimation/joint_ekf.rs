//! A textbook joint EKF: one filter over `x = [z, v_C, R_s, R_t, τ, 1/Q]` on the unfiltered cell
//! current and voltage, the states and the parameters estimated together (the parameters as
//! random walks), on the model of [`super::cell_model`].
//!
//! It is the baseline a reviewer tries first (Plett, "Extended Kalman filtering for battery
//! management systems of LiPB-based HEV battery packs", J. Power Sources 134 (2004), part 3), with
//! the guards the other filters have:
//! - the measurement update is iterated (Gauss–Newton with backtracking, as in step 3): at the
//!   paper's initial guess (50 % for a 90 % cell) one linearised step overshoots;
//! - Joseph form, the SoC clamped into `(0, 1)` and the parameters into their bounds after every
//!   update;
//! - parameter updates gated on excitation: while the windowed RMS current is below the gate,
//!   only `[z, v_C]` are updated (the parameters' gain is zero; their covariance still takes the
//!   Joseph update with that gain, which is valid for any gain).
//!
//! The measurement variance is `r_scale σ²` (default 100 σ²): the sensor noise widened to cover
//! the model error (the OCV curve, the single RC pair), which dominates a 1 mV sensor.

use nalgebra::{SMatrix, SVector};

use super::cell_model::{CellModel, CellParams};
use super::config::{EstimatorConfig, JointConfig, ParameterBounds};
use super::gate::ExcitationGate;
use super::linalg::{covariance_ok, iterated_update, joseph};
use super::ocv::OcvModel;
use super::{Estimates, EstimationError, Estimator, EstimatorStep, Measurement, checked_dt};

type V6 = SVector<f64, 6>;
type M6 = SMatrix<f64, 6, 6>;
type V2 = SVector<f64, 2>;
type M2 = SMatrix<f64, 2, 2>;

const Z: usize = 0;
const VC: usize = 1;
const RS: usize = 2;
const RT: usize = 3;
const TAU: usize = 4;
const IQ: usize = 5;

#[derive(Debug, Clone, PartialEq)]
pub struct JointEkf {
    model: CellModel,
    bounds: ParameterBounds,
    gate: ExcitationGate,
    /// Measurement-noise variance (V²).
    r: f64,
    iterations: usize,
    /// Random-walk intensities, per √s.
    q: V6,
    /// The drift the filter expects: widens the parameters' walks at their current values.
    drift: super::config::DriftConfig,
    x: V6,
    p: M6,
    i_prev: f64,
    held_before: bool,
    t_prev: Option<f64>,
    innovation: f64,
    innovation_var: f64,
    excited: bool,
}

impl JointConfig {
    fn std0(&self) -> V6 {
        V6::from([
            self.soc_std0,
            self.v_c_std0_v,
            self.r_s_std0_ohm,
            self.r_t_std0_ohm,
            self.tau_std0_s,
            self.inv_q_std0_per_ah,
        ])
    }

    fn random_walks(&self) -> V6 {
        V6::from([
            self.soc_rw,
            self.v_c_rw_v,
            self.r_s_rw_ohm,
            self.r_t_rw_ohm,
            self.tau_rw_s,
            self.inv_q_rw_per_ah,
        ])
    }
}

impl JointEkf {
    pub fn new(cfg: &EstimatorConfig) -> Result<Self, EstimationError> {
        cfg.validate()?;
        let (j, g) = (&cfg.joint, &cfg.initial);
        Ok(Self {
            model: CellModel {
                ocv: cfg.model.ocv,
                eta: cfg.model.eta,
            },
            bounds: cfg.bounds,
            gate: ExcitationGate::new(cfg.gating),
            r: j.r_scale * cfg.model.v_noise_std_v.powi(2),
            iterations: j.iterations,
            q: j.random_walks(),
            drift: cfg.drift,
            x: V6::from([
                g.soc,
                g.v_c_v,
                g.r_s_ohm,
                g.r_t_ohm,
                g.tau_s,
                g.inv_q_per_ah,
            ]),
            p: M6::from_diagonal(&j.std0().component_mul(&j.std0())),
            i_prev: 0.0,
            held_before: cfg.model.current_held_before,
            t_prev: None,
            innovation: 0.0,
            innovation_var: 0.0,
            excited: false,
        })
    }

    fn params(x: &V6) -> CellParams {
        CellParams {
            r_s: x[RS],
            r_t: x[RT],
            tau: x[TAU],
            inv_q: x[IQ],
        }
    }

    /// The SoC clamped into `(0, 1)`, the parameters into their bounds.
    fn project(&self, mut x: V6) -> V6 {
        let b = &self.bounds;
        x[Z] = OcvModel::clamp_soc(x[Z]);
        x[RS] = x[RS].clamp(b.r_min_ohm, b.r_max_ohm);
        x[RT] = x[RT].clamp(b.r_min_ohm, b.r_max_ohm);
        x[TAU] = x[TAU].clamp(b.tau_min_s, b.tau_max_s);
        x[IQ] = x[IQ].clamp(b.inv_q_min_per_ah, b.inv_q_max_per_ah);
        x
    }

    /// Time update over `dt` with the current `u` held.
    fn predict(&self, x: &V6, p: &M6, u: f64, dt: f64) -> (V6, M6) {
        let s = self.model.step(x[Z], x[VC], u, dt, &Self::params(x));
        let mut f = M6::identity();
        f[(Z, IQ)] = s.dz_dinv_q;
        f[(VC, VC)] = s.e;
        f[(VC, RT)] = s.dvc_dr_t;
        f[(VC, TAU)] = s.dvc_dtau;
        let mut x = *x;
        x[Z] = s.z;
        x[VC] = s.v_c;
        let d = &self.drift;
        let mut q = self.q;
        q[RS] = q[RS].max(d.random_walk(x[RS], d.r_growth_per_hour));
        q[RT] = q[RT].max(d.random_walk(x[RT], d.r_growth_per_hour));
        q[IQ] = q[IQ].max(d.random_walk(x[IQ], d.q_fade_per_hour));
        let p = f * p * f.transpose() + M6::from_diagonal(&q.component_mul(&q)) * dt;
        (x, p)
    }

    /// Measurement update with `y` at current `i`: iterated over all of `x` when `excited`, over
    /// `[z, v_C]` alone (the parameters' gain zero) when not. Returns the posterior, the gain and
    /// the Jacobian at the final iterate.
    fn correct(&self, x: &V6, p: &M6, y: f64, i: f64, excited: bool) -> (V6, V6, V6) {
        let h_of = |x: &V6| {
            let (v, dv_dz) = self.model.voltage(x[Z], x[VC], i, x[RS]);
            let mut h = V6::zeros();
            h[Z] = dv_dz;
            h[VC] = -1.0;
            h[RS] = -i;
            (v, h)
        };
        if excited {
            return iterated_update(x, p, y, self.r, self.iterations, |x| self.project(x), h_of);
        }
        let x2 = V2::new(x[Z], x[VC]);
        let p2 = M2::new(p[(Z, Z)], p[(Z, VC)], p[(VC, Z)], p[(VC, VC)]);
        let h2_of = |s: &V2| {
            let (v, h) = h_of(&V6::from([s[0], s[1], x[RS], x[RT], x[TAU], x[IQ]]));
            (v, V2::new(h[Z], h[VC]))
        };
        let project2 = |s: V2| V2::new(OcvModel::clamp_soc(s[0]), s[1]);
        let (s, k2, _) = iterated_update(&x2, &p2, y, self.r, self.iterations, project2, h2_of);
        let mut post = *x;
        post[Z] = s[0];
        post[VC] = s[1];
        let mut k = V6::zeros();
        k[Z] = k2[0];
        k[VC] = k2[1];
        (post, k, h_of(&post).1)
    }
}

impl Estimator for JointEkf {
    fn update(&mut self, m: &Measurement) -> Result<(), EstimationError> {
        let dt = checked_dt(m, self.t_prev)?;
        let mut gate = self.gate;
        let (mut x, mut p, mut excited) = (self.x, self.p, self.excited);
        if let Some(dt) = dt {
            let held = if self.held_before {
                m.i_cell
            } else {
                self.i_prev
            };
            excited = gate.push(held, dt);
            (x, p) = self.predict(&x, &p, held, dt);
        }
        let (y_hat, h_prior) = {
            let (v, dv_dz) = self.model.voltage(x[Z], x[VC], m.i_cell, x[RS]);
            (v, V6::from([dv_dz, -1.0, -m.i_cell, 0.0, 0.0, 0.0]))
        };
        let innovation = m.v_cell - y_hat;
        let s = (h_prior.transpose() * p * h_prior)[(0, 0)] + self.r;
        // Parameters learn only from excited samples (never at the first, which has no history).
        let learn = excited && dt.is_some();
        let (x_post, k, h) = self.correct(&x, &p, m.v_cell, m.i_cell, learn);
        let x = self.project(x_post);
        let p = joseph(&p, &h, &k, self.r);
        if !(s.is_finite() && s > 0.0 && x.iter().all(|v| v.is_finite()) && covariance_ok(&p)) {
            return Err(EstimationError::Numerical {
                filter: "joint EKF",
                what: "non-finite state or covariance",
            });
        }
        self.gate = gate;
        self.excited = excited;
        self.x = x;
        self.p = p;
        self.innovation = innovation;
        self.innovation_var = s;
        self.i_prev = m.i_cell;
        self.t_prev = Some(m.t);
        Ok(())
    }

    fn estimates(&self) -> Estimates {
        let inv_q = self.x[IQ];
        Estimates {
            t: self.t_prev.unwrap_or(f64::NAN),
            step: EstimatorStep::Joint,
            r_s_hat: self.x[RS],
            r_t_hat: self.x[RT],
            tau_hat: self.x[TAU],
            soc_hat: self.x[Z],
            q_hat_ah: 1.0 / inv_q,
            v_c_hat: self.x[VC],
            var_r_s: self.p[(RS, RS)],
            var_r_t: self.p[(RT, RT)],
            var_tau: self.p[(TAU, TAU)],
            var_soc: self.p[(Z, Z)],
            var_q_ah: self.p[(IQ, IQ)] / inv_q.powi(4),
            var_v_c: self.p[(VC, VC)],
            voltage_error_v: self.innovation,
            voltage_error_var_v2: self.innovation_var,
            excited: self.excited,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Simulates the model itself (no model error) with a rich current and 1 mV noise (fixed
    /// seed, printed): the filter must find every parameter (observed at the default seed:
    /// R_s −0.03 %, R_t −0.8 %, τ −1.8 %, Q −1.0 %, SoC −0.02 %).
    #[test]
    fn the_joint_ekf_identifies_its_own_model() {
        let seed = crate::test_seed::test_seed("the_joint_ekf_identifies_its_own_model", 0x5EED);
        let model = CellModel {
            ocv: OcvModel::default(),
            eta: 0.98,
        };
        let truth = CellParams {
            r_s: 0.1,
            r_t: 0.02,
            tau: 20.0,
            inv_q: 1.0 / 2.4,
        };
        let mut cfg = EstimatorConfig::default();
        cfg.joint.r_scale = 1.0;
        // From the paper's parameter guesses but the true SoC: from 50 % the filter still gets
        // R_s, but R_t, τ and Q end 8 / 20 / 9 % off here (the joint EKF's known linearisation
        // bias, Ljung 1979: its gain ignores its dependence on the parameters).
        cfg.initial.soc = 0.9;
        let mut ekf = JointEkf::new(&cfg).unwrap();
        let (mut z, mut v_c) = (0.9, 0.0);
        let mut rng = hess_plant::physics::NoiseRng::new(seed);
        let dt = 1.0;
        let mut u = 0.0;
        for k in 0..4000 {
            let t = k as f64 * dt;
            if k > 0 {
                let s = model.step(z, v_c, u, dt, &truth);
                (z, v_c) = (s.z, s.v_c);
            }
            // The cell current of the next step: a square wave with a 0.05 Hz tone on top.
            u = 1.5 * (2.0 * std::f64::consts::PI * 0.05 * t).cos()
                + if (k / 100) % 2 == 0 { 2.0 } else { -1.0 };
            let v = model.voltage(z, v_c, u, truth.r_s).0 + 1e-3 * rng.standard_normal();
            ekf.update(&Measurement {
                t,
                i_cell: u,
                v_cell: v,
            })
            .unwrap();
        }
        let e = ekf.estimates();
        println!("{e:?}, true SoC {z}");
        let rel = |est: f64, tr: f64| (est - tr).abs() / tr;
        assert!(rel(e.r_s_hat, truth.r_s) < 0.01, "R_s {}", e.r_s_hat);
        assert!(rel(e.r_t_hat, truth.r_t) < 0.05, "R_t {}", e.r_t_hat);
        assert!(rel(e.tau_hat, truth.tau) < 0.1, "tau {}", e.tau_hat);
        assert!(rel(e.q_hat_ah, 2.4) < 0.05, "Q {}", e.q_hat_ah);
        assert!((e.soc_hat - z).abs() < 0.005, "SoC {} vs {z}", e.soc_hat);
    }

    #[test]
    fn parameters_stay_put_without_excitation() {
        let cfg = EstimatorConfig::default();
        let mut ekf = JointEkf::new(&cfg).unwrap();
        for k in 0..200 {
            ekf.update(&Measurement {
                t: k as f64,
                i_cell: 0.0,
                v_cell: 4.05,
            })
            .unwrap();
        }
        let e = ekf.estimates();
        let g = cfg.initial;
        assert_eq!(
            (e.r_s_hat, e.r_t_hat, e.tau_hat),
            (g.r_s_ohm, g.r_t_ohm, g.tau_s)
        );
        assert!(!e.excited);
        // The SoC moved towards the OCV's answer for 4.05 V.
        assert!(e.soc_hat > 0.6, "SoC {}", e.soc_hat);
    }

    #[test]
    fn a_bad_measurement_changes_nothing() {
        let mut ekf = JointEkf::new(&EstimatorConfig::default()).unwrap();
        let before = ekf.clone();
        let bad = Measurement {
            t: 0.0,
            i_cell: f64::NAN,
            v_cell: 4.0,
        };
        assert!(ekf.update(&bad).is_err());
        assert_eq!(ekf, before);
    }
}
