//! The solvers of one MPC step, each on one statement of `control::problem`:
//!
//! | file | what it is |
//! |---|---|
//! | `active_set.rs` | KKT solve of the smooth problem on a fixed active set, its optimality certificate |
//! | `search.rs` | the active-set path: which sets in which order, what it remembers between steps, the polish of interior points |
//! | `ipm.rs` | our primal-dual interior point on the smooth problem (N ≤ 100) |
//! | `clarabel.rs` | Clarabel on the conic problem, built once, its data updated in place |
//! | `dense.rs` | the small dense factorisations (Cholesky, LU in place) the first two use |
//!
//! May use: `control::problem`, `control::params` and the interface types of `control`
//! (statuses, `Reject`). Not the controller (`control::controller`), which calls these.

pub mod active_set;
pub mod clarabel;
pub mod dense;
pub mod ipm;
pub mod search;
