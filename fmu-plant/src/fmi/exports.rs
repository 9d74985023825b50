//! The FMI 2.0 common and Co-Simulation functions of the plant, exported with the C ABI: the
//! generic ones of `fmi2-slave` (pointer checks, instance registry, panic barrier) over
//! [`Instance`](super::instance::Instance).
#![allow(non_snake_case, clippy::missing_safety_doc)]

fmi2_slave::export_fmi2!(super::instance::Instance);
