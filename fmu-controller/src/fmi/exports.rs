//! The FMI 2.0 and FMI 3.0 functions of the controller, exported with the C ABI: the generic ones of
//! `fmi-slave` (pointer checks, instance registry, panic barrier) over
//! [`Instance`](super::instance::Instance). One library serves both standards (the names
//! differ), so the FMI 2.0 and FMI 3.0 archives carry the same binary.

fmi_slave::export_fmi2!(super::instance::Instance);
fmi_slave::export_fmi3!(super::instance::Instance);
