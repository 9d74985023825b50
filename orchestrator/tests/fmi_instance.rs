//! The safe instance API on the C fixture: by-name access, stepping, FMU state round trips,
//! status queries, log collection, cleanup order.

#[path = "fixtures/support.rs"]
mod support;

use orchestrator::fmi::{Fmu, StatusKind, ValueType};
use support::*;

#[test]
fn closed_loop_style_use_and_fmu_state_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = Fmu::open(build_fixture_fmu(dir.path(), "api", &Variant::default())).unwrap();
    let mut instance = fmu.instantiate("api").unwrap();
    // Resolve value references once by name, then use them per step.
    let u = instance.value_reference("u", ValueType::Real).unwrap();
    let x = instance.value_reference("x", ValueType::Real).unwrap();
    let steps = instance
        .value_reference("steps", ValueType::Integer)
        .unwrap();
    assert!(instance.value_reference("steps", ValueType::Real).is_err());
    assert_eq!(
        instance
            .value_reference("nope", ValueType::Real)
            .unwrap_err()
            .to_string(),
        "the FMU has no variable named \"nope\""
    );
    instance.set_real_by_name(&["gain"], &[3.0]).unwrap();
    instance.setup_experiment(None, 0.0, Some(1.0)).unwrap();
    instance.enter_initialization_mode().unwrap();
    instance.exit_initialization_mode().unwrap();

    let h = 0.25;
    for k in 0..2 {
        instance.set_real(&[u], &[2.0]).unwrap();
        instance.do_step(k as f64 * h, h).unwrap();
    }
    let state = instance.get_fmu_state().unwrap();
    let bytes = instance.serialize_fmu_state(&state).unwrap();
    let mut out = [0.0];
    instance.get_real(&[x], &mut out).unwrap();
    assert_eq!(out[0], 1.0);
    instance.do_step(0.5, h).unwrap();
    instance.set_fmu_state(&state).unwrap();
    instance.get_real(&[x], &mut out).unwrap();
    assert_eq!(out[0], 1.0, "state restored");
    let restored = instance.deserialize_fmu_state(&bytes).unwrap();
    instance.set_fmu_state(&restored).unwrap();
    let mut n = [0];
    instance.get_integer(&[steps], &mut n).unwrap();
    assert_eq!(n[0], 2);
    instance.free_fmu_state(state).unwrap();
    assert_eq!(
        instance
            .get_real_status(StatusKind::LastSuccessfulTime)
            .unwrap(),
        0.5
    );
    assert_eq!(instance.get_boolean_by_name(&["pos"]).unwrap(), vec![true]);
    assert_eq!(
        instance.get_real_by_name(&["y"]).unwrap(),
        vec![3.0 * 2.0 + 0.25]
    );
    // The FMU's OK-level log line was collected for this instance.
    assert!(
        instance
            .log_messages()
            .iter()
            .any(|m| m.message == "instantiated")
    );
    // `restored` is still live: Drop frees it, terminates and frees the instance, and the
    // FMU object may go first (the instance keeps the library and files alive).
    drop(fmu);
    instance.do_step(0.5, h).unwrap();
}

#[test]
fn reset_returns_to_instantiated() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = Fmu::open(build_fixture_fmu(dir.path(), "reset", &Variant::default())).unwrap();
    let mut instance = fmu.instantiate("reset").unwrap();
    instance.setup_experiment(None, 0.0, None).unwrap();
    instance.enter_initialization_mode().unwrap();
    instance.exit_initialization_mode().unwrap();
    instance.set_real_by_name(&["u"], &[1.0]).unwrap();
    instance.do_step(0.0, 1.0).unwrap();
    instance.reset().unwrap();
    assert_eq!(instance.get_real_by_name(&["x"]).unwrap(), vec![0.0]);
    // Two instances of one FMU side by side.
    let mut other = fmu.instantiate("other").unwrap();
    other.set_real_by_name(&["u"], &[5.0]).unwrap();
    assert_eq!(other.get_real_by_name(&["u"]).unwrap(), vec![5.0]);
    assert_eq!(instance.get_real_by_name(&["u"]).unwrap(), vec![0.0]);
}
