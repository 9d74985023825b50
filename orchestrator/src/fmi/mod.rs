//! General FMI 2.0 Co-Simulation importer (independent of the plant's code).
