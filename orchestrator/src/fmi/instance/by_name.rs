//! Values by variable name: look the value reference up once, check the type, call the
//! value-reference API of [`Instance`].

use super::{Instance, InstanceError, Value};
use crate::fmi::model_description::{ScalarVariable, Storage, ValueType};
use crate::fmi::status::Status;

impl Instance {
    /// The variable called `name`.
    pub fn variable(&self, name: &str) -> Result<&ScalarVariable, InstanceError> {
        self.model
            .variable(name)
            .ok_or_else(|| InstanceError::UnknownVariable(name.to_owned()))
    }

    /// Value reference of `name`, checking that its values travel as `expected`'s do: Real and
    /// Float64 are one, Integer and Int32 are one, an Enumeration is an Integer in FMI 2.0 and
    /// an Int64 in FMI 3.0 (so FMI 2.0 code asking for `Real`/`Integer` runs FMI 3.0 FMUs).
    pub fn value_reference(&self, name: &str, expected: ValueType) -> Result<u32, InstanceError> {
        let v = self.variable(name)?;
        let wanted = match expected {
            ValueType::Real | ValueType::Float64 => Storage::Float64,
            ValueType::Integer | ValueType::Int32 => Storage::Int32,
            ValueType::Int64 => Storage::Int64,
            ValueType::Boolean => Storage::Boolean,
            ValueType::String => Storage::String,
            _ => Storage::Unsupported,
        };
        let actual = self.model.storage(v);
        if actual != wanted || actual == Storage::Unsupported {
            return Err(InstanceError::WrongType {
                name: name.to_owned(),
                actual: v.value_type,
                expected: expected.as_str(),
            });
        }
        Ok(v.value_reference)
    }

    fn references(&self, names: &[&str], t: ValueType) -> Result<Vec<u32>, InstanceError> {
        names.iter().map(|n| self.value_reference(n, t)).collect()
    }

    pub fn set_real_by_name(
        &mut self,
        names: &[&str],
        values: &[f64],
    ) -> Result<Status, InstanceError> {
        let vrs = self.references(names, ValueType::Real)?;
        self.set_real(&vrs, values)
    }

    pub fn get_real_by_name(&mut self, names: &[&str]) -> Result<Vec<f64>, InstanceError> {
        let vrs = self.references(names, ValueType::Real)?;
        let mut out = vec![0.0; vrs.len()];
        self.get_real(&vrs, &mut out)?;
        Ok(out)
    }

    pub fn set_integer_by_name(
        &mut self,
        names: &[&str],
        values: &[i32],
    ) -> Result<Status, InstanceError> {
        let vrs = self.references(names, ValueType::Integer)?;
        self.set_integer(&vrs, values)
    }

    pub fn get_integer_by_name(&mut self, names: &[&str]) -> Result<Vec<i32>, InstanceError> {
        let vrs = self.references(names, ValueType::Integer)?;
        let mut out = vec![0; vrs.len()];
        self.get_integer(&vrs, &mut out)?;
        Ok(out)
    }

    pub fn set_boolean_by_name(
        &mut self,
        names: &[&str],
        values: &[bool],
    ) -> Result<Status, InstanceError> {
        let vrs = self.references(names, ValueType::Boolean)?;
        self.set_boolean(&vrs, values)
    }

    pub fn get_boolean_by_name(&mut self, names: &[&str]) -> Result<Vec<bool>, InstanceError> {
        let vrs = self.references(names, ValueType::Boolean)?;
        let mut out = vec![false; vrs.len()];
        self.get_boolean(&vrs, &mut out)?;
        Ok(out)
    }

    pub fn set_string_by_name(
        &mut self,
        names: &[&str],
        values: &[&str],
    ) -> Result<Status, InstanceError> {
        let vrs = self.references(names, ValueType::String)?;
        self.set_string(&vrs, values)
    }

    pub fn get_string_by_name(&mut self, names: &[&str]) -> Result<Vec<String>, InstanceError> {
        let vrs = self.references(names, ValueType::String)?;
        self.get_string(&vrs)
    }

    pub fn set_int64_by_name(
        &mut self,
        names: &[&str],
        values: &[i64],
    ) -> Result<Status, InstanceError> {
        let vrs = self.references(names, ValueType::Int64)?;
        self.set_int64(&vrs, values)
    }

    pub fn get_int64_by_name(&mut self, names: &[&str]) -> Result<Vec<i64>, InstanceError> {
        let vrs = self.references(names, ValueType::Int64)?;
        let mut out = vec![0; vrs.len()];
        self.get_int64(&vrs, &mut out)?;
        Ok(out)
    }

    /// Set one variable of any type by name.
    pub fn set_value(&mut self, name: &str, value: &Value) -> Result<Status, InstanceError> {
        match value {
            Value::Real(x) => self.set_real_by_name(&[name], &[*x]),
            Value::Integer(x) => self.set_integer_by_name(&[name], &[*x]),
            Value::Int64(x) => self.set_int64_by_name(&[name], &[*x]),
            Value::Boolean(x) => self.set_boolean_by_name(&[name], &[*x]),
            Value::String(x) => self.set_string_by_name(&[name], &[x.as_str()]),
        }
    }
}
