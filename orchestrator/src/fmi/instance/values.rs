//! Values by value reference: the same calls for both versions (`set_real` is `fmi2SetReal` or
//! `fmi3SetFloat64`, `set_integer` is `fmi2SetInteger` or `fmi3SetInt32`), with lengths
//! checked before the FMU sees a buffer.

use super::{Instance, InstanceError, Op, c_string, same_len};
use crate::fmi::status::Status;

impl Instance {
    pub fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<Status, InstanceError> {
        same_len("GetReal/GetFloat64", vrs.len(), out.len())?;
        self.allowed(Op::Get, "GetFloat64")?;
        let call = self.api().get_float64(vrs, out);
        self.check(call)
    }

    pub fn get_integer(&mut self, vrs: &[u32], out: &mut [i32]) -> Result<Status, InstanceError> {
        same_len("GetInteger/GetInt32", vrs.len(), out.len())?;
        self.allowed(Op::Get, "GetInt32")?;
        let call = self.api().get_int32(vrs, out);
        self.check(call)
    }

    /// `fmi3GetInt64` (FMI 3.0 only; also reads FMI 3.0 Enumerations).
    pub fn get_int64(&mut self, vrs: &[u32], out: &mut [i64]) -> Result<Status, InstanceError> {
        same_len("fmi3GetInt64", vrs.len(), out.len())?;
        self.allowed(Op::Get, "fmi3GetInt64")?;
        let call = self.api().get_int64(vrs, out);
        let call = self.available(call, "fmi3GetInt64")?;
        self.check(call)
    }

    pub fn get_boolean(&mut self, vrs: &[u32], out: &mut [bool]) -> Result<Status, InstanceError> {
        same_len("GetBoolean", vrs.len(), out.len())?;
        self.allowed(Op::Get, "GetBoolean")?;
        let call = self.api().get_boolean(vrs, out);
        self.check(call)
    }

    /// Strings are copied at once: the FMU's pointers are valid only until its next call.
    pub fn get_string(&mut self, vrs: &[u32]) -> Result<Vec<String>, InstanceError> {
        self.allowed(Op::Get, "GetString")?;
        let mut out = Vec::new();
        let call = self.api().get_string(vrs, &mut out);
        self.check(call)?;
        Ok(out)
    }

    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Result<Status, InstanceError> {
        same_len("SetReal/SetFloat64", vrs.len(), values.len())?;
        self.allowed(Op::Set, "SetFloat64")?;
        let call = self.api().set_float64(vrs, values);
        self.check(call)
    }

    pub fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Result<Status, InstanceError> {
        same_len("SetInteger/SetInt32", vrs.len(), values.len())?;
        self.allowed(Op::Set, "SetInt32")?;
        let call = self.api().set_int32(vrs, values);
        self.check(call)
    }

    /// `fmi3SetInt64` (FMI 3.0 only; also writes FMI 3.0 Enumerations).
    pub fn set_int64(&mut self, vrs: &[u32], values: &[i64]) -> Result<Status, InstanceError> {
        same_len("fmi3SetInt64", vrs.len(), values.len())?;
        self.allowed(Op::Set, "fmi3SetInt64")?;
        let call = self.api().set_int64(vrs, values);
        let call = self.available(call, "fmi3SetInt64")?;
        self.check(call)
    }

    pub fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> Result<Status, InstanceError> {
        same_len("SetBoolean", vrs.len(), values.len())?;
        self.allowed(Op::Set, "SetBoolean")?;
        let call = self.api().set_boolean(vrs, values);
        self.check(call)
    }

    pub fn set_string(&mut self, vrs: &[u32], values: &[&str]) -> Result<Status, InstanceError> {
        same_len("SetString", vrs.len(), values.len())?;
        self.allowed(Op::Set, "SetString")?;
        let owned = values
            .iter()
            .map(|s| c_string(s))
            .collect::<Result<Vec<_>, _>>()?;
        let call = self.api().set_string(vrs, &owned);
        self.check(call)
    }
}
