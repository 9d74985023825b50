//! The serialized FMU state: versioned, pointer-free bytes valid in another process.
//!
//! Layout v1: magic `HESSCTL\0` (8) | version u32 LE | interface hash (the GUID's 38 ASCII
//! bytes) | payload length u64 LE | payload: [`Core`] in CBOR (RFC 8949; every f64 bit-exact).
//! Untrusted bytes are refused when truncated, oversized, of another version or interface, or
//! when the decoded configuration or controller state does not validate.

use fmi_slave::slave::{Serialized, StateHeader};

use super::instance::{Core, State};
use super::variables::guid;

pub const VERSION: u32 = 1;
/// The header and the payload's length.
const HEADER: usize = StateHeader::LEN + 8;
/// Refuse payloads larger than this (a state is a few kB; the estimator's histories are bounded
/// by their windows).
const MAX_PAYLOAD: usize = 16 << 20;

impl Serialized for Core {
    fn header() -> StateHeader {
        StateHeader {
            magic: b"HESSCTL\0",
            version: VERSION,
            guid: guid(),
            model: "HessController",
        }
    }

    /// The CBOR of `Core` behind its length.
    fn write_payload(&self, w: &mut Vec<u8>) {
        let mut cbor = Vec::with_capacity(4096);
        ciborium::into_writer(self, &mut cbor).expect("writing to a Vec cannot fail");
        w.extend_from_slice(&(cbor.len() as u64).to_le_bytes());
        w.extend_from_slice(&cbor);
    }

    fn read_payload(payload: &[u8]) -> Result<Self, String> {
        read(payload)
    }
}

fn read(payload: &[u8]) -> Result<Core, String> {
    let Some((len, rest)) = payload.split_first_chunk::<8>() else {
        return Err(format!(
            "{} bytes are too few for an FMU state ({HEADER}-byte header)",
            StateHeader::LEN + payload.len()
        ));
    };
    let len = u64::from_le_bytes(*len);
    if len > MAX_PAYLOAD as u64 || len != rest.len() as u64 {
        return Err(format!(
            "payload length {len} does not match the {} bytes that follow",
            rest.len()
        ));
    }
    let core: Core = ciborium::from_reader(rest).map_err(|e| format!("FMU state payload: {e}"))?;
    if core.mode == State::Fatal {
        return Err("FMU state in state Fatal".into());
    }
    for (name, x) in [
        ("start time", core.start_time),
        ("time", core.time),
        ("last successful time", core.last_successful_time),
    ] {
        if !x.is_finite() {
            return Err(format!("FMU state's {name} {x} is not finite"));
        }
    }
    core.config
        .validate()
        .map_err(|e| format!("FMU state's configuration: {e}"))?;
    match (core.mode, core.unit.is_some()) {
        (State::Instantiated | State::InitializationMode, true) => {
            return Err(format!(
                "FMU state holds a controller in state {:?}",
                core.mode
            ));
        }
        (State::StepComplete | State::StepFailed | State::Terminated, false) => {
            return Err(format!(
                "FMU state in state {:?} holds no controller",
                core.mode
            ));
        }
        _ => {}
    }
    Ok(core)
}
