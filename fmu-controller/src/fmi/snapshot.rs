//! The serialized FMU state: versioned, pointer-free bytes valid in another process.
//!
//! Layout v1: magic `HESSCTL\0` (8) | version u32 LE | interface hash (the GUID's 38 ASCII
//! bytes) | payload length u64 LE | payload: [`Core`] in CBOR (RFC 8949; every f64 bit-exact).
//! Untrusted bytes are refused when truncated, oversized, of another version or interface, or
//! when the decoded configuration or controller state does not validate.

use super::instance::{Core, State};
use super::variables::guid;

const MAGIC: &[u8; 8] = b"HESSCTL\0";
pub const VERSION: u32 = 1;
const HEADER: usize = 8 + 4 + 38 + 8;
/// Refuse payloads larger than this (a state is a few kB; the estimator's histories are bounded
/// by their windows).
const MAX_PAYLOAD: usize = 16 << 20;

impl fmi_slave::slave::Serialized for Core {
    fn encode(&self) -> Vec<u8> {
        encode(self)
    }

    fn decode(bytes: &[u8]) -> Result<Self, String> {
        decode(bytes)
    }
}

pub fn encode(core: &Core) -> Vec<u8> {
    let mut payload = Vec::with_capacity(4096);
    ciborium::into_writer(core, &mut payload).expect("writing to a Vec cannot fail");
    let mut w = Vec::with_capacity(HEADER + payload.len());
    w.extend_from_slice(MAGIC);
    w.extend_from_slice(&VERSION.to_le_bytes());
    w.extend_from_slice(guid().as_bytes());
    w.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    w.extend_from_slice(&payload);
    w
}

pub fn decode(bytes: &[u8]) -> Result<Core, String> {
    if bytes.len() < HEADER {
        return Err(format!(
            "{} bytes are too few for an FMU state ({HEADER}-byte header)",
            bytes.len()
        ));
    }
    if &bytes[..8] != MAGIC {
        return Err("not a HessController FMU state (magic bytes differ)".into());
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
    if version != VERSION {
        return Err(format!(
            "FMU state version {version}; this FMU reads version {VERSION}"
        ));
    }
    if &bytes[12..50] != guid().as_bytes() {
        return Err("FMU state of another interface (GUID differs)".into());
    }
    let len = u64::from_le_bytes(bytes[50..58].try_into().expect("8 bytes"));
    let rest = &bytes[HEADER..];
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
