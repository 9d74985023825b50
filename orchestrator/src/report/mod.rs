//! Results: figures (PNG), spectra, and the Markdown report comparing our numbers with the paper's.

pub mod drift;
pub mod identification;
pub mod metrics;
pub mod plot;
pub mod reproduce;
pub mod scores;
pub mod seeds;
pub mod spectrum;
pub mod stats;
pub mod summary;
