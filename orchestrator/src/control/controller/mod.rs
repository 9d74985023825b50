//! The controller: [`Mpc`] tries the solvers in order (`mpc.rs`) and answers with a bounded
//! command whatever they do, by a fallback when none returns a usable plan (`fallback.rs`).
//!
//! May use: `control::solvers`, `control::problem`, `control::params` and the interface types of
//! `control`. Nothing below it uses it.

mod fallback;
mod mpc;

pub use mpc::{Mpc, MpcMemory};
