//! MPC− (paper eq. 8) and MPC+ (eq. 11) solved with Clarabel.
