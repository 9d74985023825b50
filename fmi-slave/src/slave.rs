//! What a model implements to be exported as an FMI 2.0 and FMI 3.0 Co-Simulation slave
//! ([`Slave`]), and the FMU states it hands out ([`FmuStates`]). The C ABIs over it are in
//! [`crate::c_abi`]; a model crate implements [`Slave`] on its instance type and calls
//! [`crate::export_fmi2!`] and [`crate::export_fmi3!`] once.

use std::collections::HashSet;
use std::marker::PhantomData;

use crate::logger::{Category, Logger};
use crate::protocol::{Call, GETTERS, RESET_OR_FREE, SETTERS, Standard, State, Status};

/// One instance of a model behind the FMI 2.0 and FMI 3.0 CS calls, in plain Rust types. The provided
/// methods are the protocol's (logging an error enters `Error`, a call in a state that does
/// not allow it is refused); the required ones are the model's.
pub trait Slave: Sized {
    /// Everything an FMU state (`fmi2GetFMUstate`) captures, and its bytes.
    type Snapshot: Clone + Serialized;

    /// The GUID of the model description `fmi2Instantiate` must be given (FMI 3.0: the
    /// `instantiationToken`).
    fn guid() -> &'static str;
    /// Whether `vr` is an Integer code that FMI 3.0 declares as an `Enumeration` (accessed with
    /// `fmi3GetInt64`/`fmi3SetInt64`); by default the model has none.
    fn is_enumeration(_vr: u32) -> bool {
        false
    }
    /// A new instance in `Instantiated` with default parameters, logging through `protocol`.
    fn new(protocol: Protocol<Self::Snapshot>) -> Self;
    fn protocol(&self) -> &Protocol<Self::Snapshot>;
    fn protocol_mut(&mut self) -> &mut Protocol<Self::Snapshot>;
    /// The state of the CS state machine (part of the snapshot).
    fn mode(&self) -> State;
    fn set_mode(&mut self, mode: State);

    /// `fmi2SetupExperiment` with a finite start time: start the model's clock there.
    fn start_at(&mut self, start_time: f64) -> Result<(), String>;
    /// `fmi2ExitInitializationMode`: make the model ready to step from its parameters; `Ok`
    /// with what the log line should say of it (may be empty).
    fn initialize(&mut self) -> Result<String, String> {
        Ok(String::new())
    }
    /// `fmi2Reset`: back to the defaults, as after `fmi2Instantiate` (the mode included).
    fn reset_to_defaults(&mut self);
    fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> Status;
    fn get_integer(&mut self, vrs: &[u32], out: &mut [i32]) -> Status;
    fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Status;
    fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Status;
    /// `fmi2GetBoolean` (values as `fmi2Boolean`); by default the model has no Boolean variables.
    fn get_boolean(&mut self, vrs: &[u32], _out: &mut [i32]) -> Status {
        self.no_variables_of(GETTERS, vrs, "Boolean")
    }
    fn set_boolean(&mut self, vrs: &[u32], _values: &[i32]) -> Status {
        self.no_variables_of(SETTERS, vrs, "Boolean")
    }
    /// The model's clock: where the next communication step must start.
    fn time(&self) -> f64;
    /// One communication step from `current` (the model's [`Slave::time`]) by `h` (finite and
    /// positive, ending at a finite time), in `StepComplete`: what [`Slave::do_step`] runs once
    /// the call is legal.
    fn step(&mut self, current: f64, h: f64) -> Status;
    /// `fmi2LastSuccessfulTime`.
    fn last_successful_time(&self) -> f64;
    /// `fmi2Terminated`: whether the slave asks the master to end the simulation.
    fn wants_to_terminate(&self) -> bool;
    /// A copy of everything for `fmi2GetFMUstate`.
    fn snapshot(&self) -> Self::Snapshot;
    /// `fmi2SetFMUstate`: refused (nothing changes) when the state does not fit.
    fn restore(&mut self, snapshot: &Self::Snapshot) -> Result<(), String>;

    /// `fmi2SetupExperiment`, or the start time of `fmi3EnterInitializationMode`.
    fn setup_experiment(&mut self, start_time: f64) -> Status {
        if let Some(s) = self.check_mode(&[State::Instantiated]) {
            return s;
        }
        if !start_time.is_finite() {
            return self.error(format!("startTime {start_time} is not finite"));
        }
        match self.start_at(start_time) {
            Ok(()) => {
                self.event(format!("startTime = {start_time}"));
                Status::Ok
            }
            Err(e) => self.error(e),
        }
    }

    /// `fmi2DoStep` / `fmi3DoStep`: the model's [`Slave::step`] if the call is legal.
    fn do_step(&mut self, current: f64, h: f64) -> Status {
        if let Some(s) = self.check_mode(&[State::StepComplete]) {
            return s;
        }
        if !(h.is_finite() && h > 0.0) {
            return self.error(format!("communicationStepSize {h} must be finite and > 0"));
        }
        let t = self.time();
        if !current.is_finite() || (current - t).abs() > 1e-9 * t.abs().max(1.0) {
            return self.error(format!(
                "currentCommunicationPoint {current} does not match the FMU's time {t}"
            ));
        }
        if !(current + h).is_finite() {
            // Otherwise the clock would become inf: NaN outputs and no next step.
            return self.error(format!(
                "a step of {h} s from t = {current} ends beyond the largest representable time"
            ));
        }
        self.step(current, h)
    }

    fn enter_initialization_mode(&mut self) -> Status {
        self.transition(&[State::Instantiated], State::InitializationMode)
    }

    fn exit_initialization_mode(&mut self) -> Status {
        if let Some(s) = self.check_mode(&[State::InitializationMode]) {
            return s;
        }
        match self.initialize() {
            Ok(what) => {
                self.set_mode(State::StepComplete);
                self.event(what);
                Status::Ok
            }
            Err(e) => self.error(e),
        }
    }

    fn terminate(&mut self) -> Status {
        self.transition(&[State::StepComplete, State::StepFailed], State::Terminated)
    }

    fn reset(&mut self) -> Status {
        if let Some(s) = self.check_mode(RESET_OR_FREE) {
            return s;
        }
        self.reset_to_defaults();
        self.event("back to Instantiated with default parameters");
        Status::Ok
    }

    /// A call that only moves the state machine from one of `from` to `to`.
    fn transition(&mut self, from: &[State], to: State) -> Status {
        if let Some(s) = self.check_mode(from) {
            return s;
        }
        self.set_mode(to);
        self.event("");
        Status::Ok
    }

    /// Fail (and enter `Error`, as an `fmi2Error`/`fmi3Error` return means) with a log line
    /// that names the function being called.
    fn error(&mut self, message: impl std::fmt::Display) -> Status {
        self.log(Category::Error, message);
        if self.mode() != State::Fatal {
            self.set_mode(State::Error);
        }
        Status::Error
    }

    /// A log line `"<function>: <message>"` (just the function for an empty message).
    fn log(&self, category: Category, message: impl std::fmt::Display) {
        let function = self.protocol().function;
        let message = message.to_string();
        let line = if message.is_empty() {
            function.to_string()
        } else {
            format!("{function}: {message}")
        };
        self.protocol().logger.log(category, &line);
    }

    fn event(&self, message: impl std::fmt::Display) {
        self.log(Category::Events, message);
    }

    /// The name, in this instance's standard, of another call that a message refers to.
    fn call_name(&self, call: Call) -> &'static str {
        call.name(self.protocol().standard)
    }

    /// Check the call sequence; an illegal call logs and returns `Some(Error)`.
    fn check_mode(&mut self, allowed: &[State]) -> Option<Status> {
        if allowed.contains(&self.mode()) {
            None
        } else {
            let mode = self.mode();
            Some(self.error(format!("illegal call in state {mode:?}")))
        }
    }

    /// A getter or setter of a type the model has no variables of: any value reference is
    /// unknown (an empty call is fine).
    fn no_variables_of(&mut self, allowed: &[State], vrs: &[u32], type_name: &str) -> Status {
        if let Some(s) = self.check_mode(allowed) {
            return s;
        }
        match vrs.first() {
            None => Status::Ok,
            Some(vr) => self.error(format!(
                "unknown value reference {vr} (this FMU has no {type_name} variables)"
            )),
        }
    }
}

/// What an instance keeps for the protocol besides its model: the standard it was instantiated
/// by, the importer's logger, the FMU states it handed out, and the C function being called
/// (set by the C ABI on entry, so every log line names it in the importer's standard).
pub struct Protocol<T> {
    pub standard: Standard,
    pub logger: Logger,
    pub states: FmuStates<T>,
    pub function: &'static str,
}

impl<T> Protocol<T> {
    pub fn new(standard: Standard, logger: Logger) -> Self {
        Self {
            standard,
            logger,
            states: FmuStates::default(),
            function: "",
        }
    }
}

/// An FMU state's bytes (`fmi2SerializeFMUstate`, `fmi3SerializeFMUState`): the model's
/// [`StateHeader`], then its payload.
pub trait Serialized: Sized {
    fn header() -> StateHeader;
    /// The bytes after the header.
    fn write_payload(&self, w: &mut Vec<u8>);
    /// The state from the bytes after a valid header; refuses anything else, saying why.
    fn read_payload(payload: &[u8]) -> Result<Self, String>;

    fn encode(&self) -> Vec<u8> {
        let mut w = Vec::with_capacity(StateHeader::LEN + 512);
        Self::header().write(&mut w);
        self.write_payload(&mut w);
        w
    }

    /// Refuses bytes that are not a serialized state of this model, saying why.
    fn decode(bytes: &[u8]) -> Result<Self, String> {
        Self::read_payload(Self::header().check(bytes)?)
    }
}

/// The FMU states an instance handed out (`Box<T>` behind each `fmi2FMUstate`), owned here and
/// dropped with the instance, so nothing leaks if the importer forgets `fmi2FreeFMUstate`. A
/// pointer is used only once it is found here.
pub struct FmuStates<T> {
    live: HashSet<usize>,
    _owns: PhantomData<Box<T>>,
}

impl<T> Default for FmuStates<T> {
    fn default() -> Self {
        Self {
            live: HashSet::new(),
            _owns: PhantomData,
        }
    }
}

// A pointer argument is dereferenced only once it is found among the Boxes `insert` made: any
// other pointer, NULL or dangling, is refused without being read, so these are safe to call.
#[allow(clippy::not_unsafe_ptr_arg_deref)]
impl<T> FmuStates<T> {
    /// Keep `state`; its address is the `fmi2FMUstate` handed out.
    pub fn insert(&mut self, state: T) -> *mut T {
        let ptr = Box::into_raw(Box::new(state));
        self.live.insert(ptr as usize);
        ptr
    }

    pub fn owns(&self, ptr: *const T) -> bool {
        !ptr.is_null() && self.live.contains(&(ptr as usize))
    }

    pub fn get(&self, ptr: *const T) -> Option<&T> {
        // SAFETY: an address in `live` is a Box<T> made by `insert` and not yet removed.
        self.owns(ptr).then(|| unsafe { &*ptr })
    }

    pub fn get_mut(&mut self, ptr: *mut T) -> Option<&mut T> {
        // SAFETY: as in `get`; `&mut self` makes the borrow unique.
        self.owns(ptr).then(|| unsafe { &mut *ptr })
    }

    /// Give a state back; `None` if it is not one of ours.
    pub fn remove(&mut self, ptr: *mut T) -> Option<T> {
        // SAFETY: it was registered by `insert` and is now unregistered, so freed once.
        self.live
            .remove(&(ptr as usize))
            .then(|| *unsafe { Box::from_raw(ptr) })
    }
}

impl<T> Drop for FmuStates<T> {
    fn drop(&mut self) {
        for &ptr in &self.live {
            // SAFETY: every address in `live` is a live Box<T> made by `insert`.
            drop(unsafe { Box::from_raw(ptr as *mut T) });
        }
    }
}

/// The header every serialized FMU state of this project starts with — magic (8 bytes), layout
/// version (u32, little-endian), the GUID's 38 ASCII bytes — so a state of another FMU, layout
/// or interface is refused before its payload is read.
pub struct StateHeader {
    pub magic: &'static [u8; 8],
    pub version: u32,
    pub guid: &'static str,
    /// The model's name, for the messages.
    pub model: &'static str,
}

impl StateHeader {
    /// Bytes of the header (the GUID is `{8-4-4-4-12}`: 38 bytes).
    pub const LEN: usize = 8 + 4 + 38;

    pub fn write(&self, w: &mut Vec<u8>) {
        w.extend_from_slice(self.magic);
        w.extend_from_slice(&self.version.to_le_bytes());
        w.extend_from_slice(self.guid.as_bytes());
    }

    /// The bytes after a valid header; a short buffer or any other header is refused, saying why.
    pub fn check<'a>(&self, bytes: &'a [u8]) -> Result<&'a [u8], String> {
        if bytes.len() < Self::LEN {
            return Err(format!(
                "{} bytes are too few for an FMU state ({}-byte header)",
                bytes.len(),
                Self::LEN
            ));
        }
        let model = self.model;
        if &bytes[..8] != self.magic {
            return Err(format!("not a {model} FMU state (magic bytes differ)"));
        }
        let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
        if version != self.version {
            return Err(format!(
                "FMU state layout version {version}; this FMU reads version {}",
                self.version
            ));
        }
        if &bytes[12..Self::LEN] != self.guid.as_bytes() {
            return Err(format!(
                "FMU state of another {model} interface (GUID differs)"
            ));
        }
        Ok(&bytes[Self::LEN..])
    }
}

/// The accessors of [`Slave`] for an instance with the fields `protocol` (a [`Protocol`]) and
/// `core` (its snapshot, with `mode` and `last_successful_time`): expand inside the
/// `impl Slave for …` block.
#[macro_export]
macro_rules! slave_accessors {
    ($snapshot:ty) => {
        fn protocol(&self) -> &$crate::slave::Protocol<$snapshot> {
            &self.protocol
        }
        fn protocol_mut(&mut self) -> &mut $crate::slave::Protocol<$snapshot> {
            &mut self.protocol
        }
        fn mode(&self) -> $crate::protocol::State {
            self.core.mode
        }
        fn set_mode(&mut self, mode: $crate::protocol::State) {
            self.core.mode = mode;
        }
        fn last_successful_time(&self) -> f64 {
            self.core.last_successful_time
        }
    };
}
