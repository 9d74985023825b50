//! The serialized FMU state: a versioned, pointer-free little-endian byte layout of every value
//! in [`Core`], valid in another process. Untrusted bytes are checked field by field; anything
//! truncated, oversized, of another version or another interface, or physically impossible is
//! refused.
//!
//! Layout v1: magic `HESSFMU\0` (8) | version u32 | interface hash (the GUID's 38 ASCII bytes) |
//! mode u8 | 5 + 6 + 6 + 1 + 3 + 3 + 1 = 25 parameter f64 | seed i32 | 2 drift f64 |
//! time, soc_b, v_c_b, soc_cell, v_c_cell, v_sc f64 | rng 4 × u64 | noise f64 | 4 meters f64 |
//! 2 inputs f64 | start time, last successful time f64 | wants_to_terminate u8.

use crate::physics::{
    EcmParams, EcmState, EnergyMeters, NoiseRng, OcvCurve, Plant, PlantParams, ScParams,
};

use fmi_slave::slave::{Serialized, StateHeader};

use super::instance::{Core, State};
use super::variables::guid;

const VERSION: u32 = 1;

impl Serialized for Core {
    fn header() -> StateHeader {
        StateHeader {
            magic: b"HESSFMU\0",
            version: VERSION,
            guid: guid(),
            model: "HessPlant",
        }
    }

    fn write_payload(&self, w: &mut Vec<u8>) {
        write(self, w)
    }

    fn read_payload(payload: &[u8]) -> Result<Self, String> {
        read(payload)
    }

    /// The layout has a fixed length: a buffer of any other is refused before a byte is read.
    fn decode(bytes: &[u8]) -> Result<Self, String> {
        if bytes.len() != encoded_len() {
            return Err(format!(
                "buffer of {} bytes, expected {} (layout version {VERSION})",
                bytes.len(),
                encoded_len()
            ));
        }
        read(Self::header().check(bytes)?)
    }
}

fn write(core: &Core, w: &mut Vec<u8>) {
    w.push(mode_code(core.mode));
    let p = core.plant.params();
    let mut f = |x: f64| w.extend_from_slice(&x.to_le_bytes());
    for x in [p.ocv.k0, p.ocv.k1, p.ocv.k2, p.ocv.k3, p.ocv.k4] {
        f(x);
    }
    for e in [&p.pack, &p.cell] {
        for x in [e.r_s, e.r_t, e.tau, e.q_ah, e.eta, e.n_series] {
            f(x);
        }
    }
    for x in [
        p.cell_current_scale,
        p.sc.c,
        p.sc.r,
        p.sc.v_max,
        p.soc_b_start,
        p.soc_cell_start,
        p.soc_sc_start,
        p.v_cell_noise_std,
    ] {
        f(x);
    }
    w.extend_from_slice(&p.seed.to_le_bytes());
    let pl = &core.plant;
    let m = &pl.meters;
    let mut tail = Vec::with_capacity(256);
    let mut g = |x: f64| tail.extend_from_slice(&x.to_le_bytes());
    for x in [
        p.resistance_growth_per_hour,
        p.capacity_fade_per_hour,
        pl.time,
        pl.pack.soc,
        pl.pack.v_c,
        pl.cell.soc,
        pl.cell.v_c,
        pl.v_sc,
    ] {
        g(x);
    }
    for s in pl.rng.s {
        tail.extend_from_slice(&s.to_le_bytes());
    }
    let mut g = |x: f64| tail.extend_from_slice(&x.to_le_bytes());
    for x in [
        pl.noise,
        m.battery_internal,
        m.sc_internal,
        m.delivered,
        m.loss,
        core.inputs[0],
        core.inputs[1],
        core.start_time,
        core.last_successful_time,
    ] {
        g(x);
    }
    tail.push(core.wants_to_terminate as u8);
    w.extend_from_slice(&tail);
}

/// Expected length of a v1 buffer.
pub fn encoded_len() -> usize {
    8 + 4 + guid().len() + 1 + 25 * 8 + 4 + 8 * 8 + 4 * 8 + 9 * 8 + 1
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], String> {
        let end = self
            .at
            .checked_add(n)
            .filter(|&e| e <= self.bytes.len())
            .ok_or("truncated buffer")?;
        let s = &self.bytes[self.at..end];
        self.at = end;
        Ok(s)
    }
    fn f64(&mut self) -> Result<f64, String> {
        let x = f64::from_le_bytes(self.take(8)?.try_into().map_err(|_| "truncated")?);
        if x.is_finite() {
            Ok(x)
        } else {
            Err(format!("non-finite value at byte {}", self.at - 8))
        }
    }
    fn u64(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(
            self.take(8)?.try_into().map_err(|_| "truncated")?,
        ))
    }
}

fn read(payload: &[u8]) -> Result<Core, String> {
    let mut r = Reader {
        bytes: payload,
        at: 0,
    };
    let mode = mode_from(r.take(1)?[0])?;
    let ocv = OcvCurve {
        k0: r.f64()?,
        k1: r.f64()?,
        k2: r.f64()?,
        k3: r.f64()?,
        k4: r.f64()?,
    };
    let mut ecm = || -> Result<EcmParams, String> {
        Ok(EcmParams {
            r_s: r.f64()?,
            r_t: r.f64()?,
            tau: r.f64()?,
            q_ah: r.f64()?,
            eta: r.f64()?,
            n_series: r.f64()?,
        })
    };
    let (pack, cell) = (ecm()?, ecm()?);
    let cell_current_scale = r.f64()?;
    let sc = ScParams {
        c: r.f64()?,
        r: r.f64()?,
        v_max: r.f64()?,
    };
    let (soc_b_start, soc_cell_start, soc_sc_start, v_cell_noise_std) =
        (r.f64()?, r.f64()?, r.f64()?, r.f64()?);
    let seed = i32::from_le_bytes(r.take(4)?.try_into().map_err(|_| "truncated")?);
    let (resistance_growth_per_hour, capacity_fade_per_hour) = (r.f64()?, r.f64()?);
    let params = PlantParams {
        ocv,
        pack,
        cell,
        cell_current_scale,
        sc,
        soc_b_start,
        soc_cell_start,
        soc_sc_start,
        v_cell_noise_std,
        seed,
        resistance_growth_per_hour,
        capacity_fade_per_hour,
    };
    params
        .validate()
        .map_err(|e| format!("FMU state holds an invalid parameter: {e}"))?;
    if let Some(message) = super::variables::out_of_range(&params) {
        return Err(format!(
            "FMU state holds a parameter out of range: {message}"
        ));
    }
    let time = r.f64()?;
    let pack_state = EcmState {
        soc: r.f64()?,
        v_c: r.f64()?,
    };
    let cell_state = EcmState {
        soc: r.f64()?,
        v_c: r.f64()?,
    };
    let v_sc = r.f64()?;
    let rng = NoiseRng {
        s: [r.u64()?, r.u64()?, r.u64()?, r.u64()?],
    };
    let noise = r.f64()?;
    let meters = EnergyMeters {
        battery_internal: r.f64()?,
        sc_internal: r.f64()?,
        delivered: r.f64()?,
        loss: r.f64()?,
    };
    let inputs = [r.f64()?, r.f64()?];
    let (start_time, last_successful_time) = (r.f64()?, r.f64()?);
    let wants_to_terminate = match r.take(1)?[0] {
        0 => false,
        1 => true,
        b => return Err(format!("invalid flag byte {b}")),
    };
    for (name, soc) in [("soc_b", pack_state.soc), ("soc_cell", cell_state.soc)] {
        if !(soc > 0.0 && soc < 1.0) {
            return Err(format!("FMU state has {name} = {soc}, outside (0, 1)"));
        }
    }
    if !(0.0..=sc.v_max).contains(&v_sc) {
        return Err(format!(
            "FMU state has v_sc = {v_sc}, outside [0, v_sc_max]"
        ));
    }
    if rng.s == [0; 4] {
        return Err("FMU state has an all-zero noise generator state".into());
    }
    let plant = Plant {
        params,
        time,
        pack: pack_state,
        cell: cell_state,
        v_sc,
        rng,
        noise,
        meters,
    };
    Ok(Core {
        mode,
        plant,
        inputs,
        start_time,
        last_successful_time,
        wants_to_terminate,
    })
}

fn mode_code(m: State) -> u8 {
    match m {
        State::Instantiated => 0,
        State::InitializationMode => 1,
        State::StepComplete => 2,
        State::StepFailed => 3,
        State::Terminated => 4,
        State::Error => 5,
        State::Fatal => 6,
    }
}

fn mode_from(b: u8) -> Result<State, String> {
    Ok(match b {
        0 => State::Instantiated,
        1 => State::InitializationMode,
        2 => State::StepComplete,
        3 => State::StepFailed,
        4 => State::Terminated,
        5 => State::Error,
        b => return Err(format!("invalid state-machine code {b}")),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_is_exact_and_length_matches() {
        let mut core = Core::new();
        core.plant.step(50.0, -20.0, 3.0).unwrap();
        core.inputs = [50.0, -20.0];
        core.mode = State::StepComplete;
        let bytes = core.encode();
        assert_eq!(bytes.len(), encoded_len());
        assert_eq!(Core::decode(&bytes).unwrap(), core);
    }

    #[test]
    fn corrupted_buffers_are_refused() {
        let bytes = Core::new().encode();
        assert!(
            Core::decode(&bytes[..bytes.len() - 1])
                .unwrap_err()
                .contains("expected")
        );
        let mut longer = bytes.clone();
        longer.push(0);
        assert!(Core::decode(&longer).is_err());
        let mut v2 = bytes.clone();
        v2[8] = 2;
        assert!(Core::decode(&v2).unwrap_err().contains("version 2"));
        let mut nan = bytes.clone();
        let at = 8 + 4 + guid().len() + 1;
        nan[at..at + 8].copy_from_slice(&f64::NAN.to_le_bytes());
        assert!(Core::decode(&nan).unwrap_err().contains("non-finite"));
        assert!(Core::decode(&[]).is_err());
    }
}
