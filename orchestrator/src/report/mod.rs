//! Results: figures (PNG), spectra, and the Markdown report comparing our numbers with the paper's.

pub mod plot;
pub mod spectrum;
