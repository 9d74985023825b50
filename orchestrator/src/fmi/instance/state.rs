//! FMI 2.0 status queries (`fmi2Get*Status`, which FMI 3.0 replaced by `fmi3DoStep`'s
//! outputs) and FMU state snapshots (both versions; in FMI 3.0 only if the binary exports them).

use std::ffi::c_void;

use super::{FmuState, Instance, InstanceError, Op};
use crate::fmi::status::{Status, StatusKind};

impl Instance {
    pub fn get_status(&mut self, kind: StatusKind) -> Result<Status, InstanceError> {
        self.allowed(Op::Get, "fmi2GetStatus")?;
        let mut value = 0;
        let call = self.api().get_status(kind.raw(), &mut value);
        let call = self.available(call, "fmi2GetStatus")?;
        self.check(call)?;
        Status::from_raw(value).ok_or(InstanceError::InvalidStatus {
            function: "fmi2GetStatus",
            raw: value,
        })
    }

    /// E.g. [`StatusKind::LastSuccessfulTime`] after a discarded step.
    pub fn get_real_status(&mut self, kind: StatusKind) -> Result<f64, InstanceError> {
        self.allowed(Op::Get, "fmi2GetRealStatus")?;
        let mut value = 0.0;
        let call = self.api().get_real_status(kind.raw(), &mut value);
        let call = self.available(call, "fmi2GetRealStatus")?;
        self.check(call)?;
        Ok(value)
    }

    pub fn get_integer_status(&mut self, kind: StatusKind) -> Result<i32, InstanceError> {
        self.allowed(Op::Get, "fmi2GetIntegerStatus")?;
        let mut value = 0;
        let call = self.api().get_integer_status(kind.raw(), &mut value);
        let call = self.available(call, "fmi2GetIntegerStatus")?;
        self.check(call)?;
        Ok(value)
    }

    pub fn get_boolean_status(&mut self, kind: StatusKind) -> Result<bool, InstanceError> {
        self.allowed(Op::Get, "fmi2GetBooleanStatus")?;
        let mut value = false;
        let call = self.api().get_boolean_status(kind.raw(), &mut value);
        let call = self.available(call, "fmi2GetBooleanStatus")?;
        self.check(call)?;
        Ok(value)
    }

    pub fn get_string_status(&mut self, kind: StatusKind) -> Result<String, InstanceError> {
        self.allowed(Op::Get, "fmi2GetStringStatus")?;
        let mut value = String::new();
        let call = self.api().get_string_status(kind.raw(), &mut value);
        let call = self.available(call, "fmi2GetStringStatus")?;
        self.check(call)?;
        Ok(value)
    }

    /// Snapshot the instance (`GetFMUState` with a fresh state).
    pub fn get_fmu_state(&mut self) -> Result<FmuState, InstanceError> {
        self.allowed(Op::Other, "GetFMUState")?;
        let mut state: *mut c_void = std::ptr::null_mut();
        let call = self.api().get_fmu_state(&mut state);
        let call = self.available(call, "fmi3GetFMUState")?;
        self.check(call)?;
        self.live_states.push(state);
        Ok(FmuState { raw: state })
    }

    /// Overwrite `state` with the current instance state (reuses its memory).
    pub fn update_fmu_state(&mut self, state: &mut FmuState) -> Result<Status, InstanceError> {
        self.owned(state)?;
        let mut raw_state = state.raw;
        let call = self.api().get_fmu_state(&mut raw_state);
        let call = self.available(call, "fmi3GetFMUState")?;
        let status = self.check(call)?;
        if raw_state != state.raw {
            self.forget(state.raw);
            self.live_states.push(raw_state);
            state.raw = raw_state;
        }
        Ok(status)
    }

    pub fn set_fmu_state(&mut self, state: &FmuState) -> Result<Status, InstanceError> {
        self.owned(state)?;
        let call = self.api().set_fmu_state(state.raw);
        let call = self.available(call, "fmi3SetFMUState")?;
        self.check(call)
    }

    pub fn free_fmu_state(&mut self, state: FmuState) -> Result<Status, InstanceError> {
        self.owned(&state)?;
        let mut raw_state = state.raw;
        let call = self.api().free_fmu_state(&mut raw_state);
        let call = self.available(call, "fmi3FreeFMUState")?;
        self.forget(state.raw);
        self.check(call)
    }

    /// The state as bytes (valid in another process for a standard-clean FMU).
    pub fn serialize_fmu_state(&mut self, state: &FmuState) -> Result<Vec<u8>, InstanceError> {
        self.owned(state)?;
        let mut size = 0usize;
        let call = self.api().serialized_fmu_state_size(state.raw, &mut size);
        let call = self.available(call, "fmi3SerializedFMUStateSize")?;
        self.check(call)?;
        let mut bytes = vec![0u8; size];
        let call = self.api().serialize_fmu_state(state.raw, &mut bytes);
        let call = self.available(call, "fmi3SerializeFMUState")?;
        self.check(call)?;
        Ok(bytes)
    }

    pub fn deserialize_fmu_state(&mut self, bytes: &[u8]) -> Result<FmuState, InstanceError> {
        self.allowed(Op::Other, "DeserializeFMUState")?;
        let mut state: *mut c_void = std::ptr::null_mut();
        let call = self.api().deserialize_fmu_state(bytes, &mut state);
        let call = self.available(call, "fmi3DeserializeFMUState")?;
        self.check(call)?;
        self.live_states.push(state);
        Ok(FmuState { raw: state })
    }

    fn owned(&self, state: &FmuState) -> Result<(), InstanceError> {
        self.allowed(Op::Other, "FMU state")?;
        if self.live_states.contains(&state.raw) {
            Ok(())
        } else {
            Err(InstanceError::ForeignState)
        }
    }

    fn forget(&mut self, raw: *mut c_void) {
        self.live_states.retain(|&s| s != raw);
    }
}
