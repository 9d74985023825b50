//! hess-sic orchestrator: loads any FMI 2.0 Co-Simulation FMU and runs closed loops of the
//! HESS plant with MPC− / MPC+ and the sequential estimator (or the multi-scale EKF baseline).
//!
//! | module | what it is |
//! |---|---|
//! | [`fmi`] | general FMI 2.0 CS importer: archive, model description, library, instance |
//! | [`control`] | MPC− (eq. 8) and MPC+ (eq. 11) posed as conic programs, solved by Clarabel |
//! | [`estimation`] | high-pass filters, the sequential EKFs, the multi-scale and joint EKFs, the information bound, replays |
//! | [`report`] | figures, spectra and the Markdown report |
//! | [`runner`] | the closed loop over the plant FMU (MPC + estimator + supervisor) |
//! | [`scenario`] | drive cycles and the vehicle model that turn them into power demand |
//! | [`sweep`] | the trade-off study over I_ex, noise and seeds, sharded and merged |
//! | [`identify`] | `hess identify`: estimators replayed on a recorded cell log |
//! | [`tune`] | `hess tune`: one tuning procedure for every estimator |
//! | [`cli`] | the `hess` command line |

pub mod cli;
pub mod control;
pub mod estimation;
pub mod fmi;
pub mod identify;
pub mod report;
pub mod runner;
pub mod scenario;
pub mod sweep;
pub mod tune;

/// The randomized unit tests' seeds (fixed, printed, `HESS_TEST_SEED` overrides).
#[cfg(test)]
#[path = "../../tests/src/seed.rs"]
pub(crate) mod test_seed;
