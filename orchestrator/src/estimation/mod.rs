//! Battery state and parameter estimation: high-pass filters, the sequential EKFs, the multi-scale EKF.
