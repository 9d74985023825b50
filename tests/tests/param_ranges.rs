//! The parameter ranges: one table (`fmu-plant/src/fmi/variables.rs`) declares them in
//! `modelDescription.xml` and is what `fmi2SetReal` enforces. Checked here: every start value lies
//! in its range, the generated XML declares exactly the table's bounds, and at each finite bound
//! the FMU accepts the bound itself and refuses the next double outside it, with a log line naming
//! the parameter. (`tools/fmu_checks.py ranges` checks the same through fmpy's reading of the
//! packaged FMU.)

use std::ffi::CString;

use e2e::{callbacks, messages};
use fmi2_sys::*;
use hess_plant::fmi::exports::*;
use hess_plant::fmi::model_description::model_description_xml;
use hess_plant::fmi::variables::{Access, VARIABLES, Variable, guid};
use hess_plant::physics::PlantParams;

const OK: fmi2Status = fmi2Status_fmi2OK;
const ERROR: fmi2Status = fmi2Status_fmi2Error;

/// (variable, min, max) of every Real parameter.
fn real_parameters() -> Vec<(&'static Variable, f64, f64)> {
    VARIABLES
        .iter()
        .filter_map(|v| match v.access {
            Access::RealParameter { min, max, .. } => Some((v, min, max)),
            _ => None,
        })
        .collect()
}

/// The attributes of the `<Real .../>` element of variable `name` in the generated XML.
fn declared(xml: &str, name: &str) -> (Option<f64>, Option<f64>, f64) {
    let at = xml
        .find(&format!("<ScalarVariable name=\"{name}\""))
        .unwrap_or_else(|| panic!("{name} is not in modelDescription.xml"));
    let real = &xml[at..];
    let real = &real[real.find("<Real").expect("a Real element")..];
    let real = &real[..real.find("/>").expect("a closed Real element")];
    let attr = |key: &str| {
        real.find(&format!(" {key}=\"")).map(|i| {
            let v = &real[i + key.len() + 3..];
            let v = &v[..v.find('"').unwrap()];
            v.parse::<f64>()
                .unwrap_or_else(|e| panic!("{name} {key}={v:?}: {e}"))
        })
    };
    (
        attr("min"),
        attr("max"),
        attr("start").expect("a start value"),
    )
}

#[test]
fn every_start_value_lies_in_its_declared_range() {
    let defaults = PlantParams::default();
    let xml = model_description_xml();
    let mut unbounded = Vec::new();
    for (v, min, max) in real_parameters() {
        let Access::RealParameter { get, .. } = v.access else {
            unreachable!()
        };
        let start = get(&defaults);
        assert!(min <= max, "{}: min {min} > max {max}", v.name);
        assert!(
            (min..=max).contains(&start),
            "{}: start {start} outside [{min}, {max}]",
            v.name
        );
        let (dmin, dmax, dstart) = declared(&xml, v.name);
        assert_eq!(dstart.to_bits(), start.to_bits(), "{}: start", v.name);
        assert_eq!(
            dmin,
            min.is_finite().then_some(min),
            "{}: declared min",
            v.name
        );
        assert_eq!(
            dmax,
            max.is_finite().then_some(max),
            "{}: declared max",
            v.name
        );
        if !min.is_finite() || !max.is_finite() {
            unbounded.push(v.name);
        }
    }
    // Only the OCV coefficients are unbounded (the physics asks them to be finite, nothing more).
    assert_eq!(unbounded, ["K0", "K1", "K2", "K3", "K4"]);
    // The committed file is the generated one (the test command also runs the drift check).
    let committed = std::fs::read_to_string(
        e2e::workspace_root().join("modelDescription/modelDescription.xml"),
    )
    .expect("modelDescription/modelDescription.xml");
    assert!(
        committed == xml,
        "modelDescription.xml is stale: run `cargo xtask model-description`"
    );
}

struct Fmu {
    c: fmi2Component,
    env: usize,
    _cb: Box<fmi2CallbackFunctions>,
}

impl Fmu {
    fn new(env: usize) -> Self {
        let cb = Box::new(callbacks(env));
        let name = CString::new(format!("ranges{env}")).unwrap();
        let guid = CString::new(guid()).unwrap();
        let c = unsafe {
            fmi2Instantiate(
                name.as_ptr(),
                fmi2Type_fmi2CoSimulation,
                guid.as_ptr(),
                c"file:///tmp".as_ptr(),
                &*cb,
                0,
                0,
            )
        };
        assert!(!c.is_null(), "fmi2Instantiate");
        Self { c, env, _cb: cb }
    }

    /// An instance in initialization mode: parameters can still be set, and values read back.
    fn in_initialization_mode(env: usize) -> Self {
        let fmu = Self::new(env);
        unsafe {
            assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0), OK);
            assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
        }
        fmu
    }

    fn set(&self, vr: u32, x: f64) -> fmi2Status {
        unsafe { fmi2SetReal(self.c, &vr, 1, &x) }
    }

    fn get(&self, vr: u32) -> f64 {
        let mut x = f64::NAN;
        assert_eq!(unsafe { fmi2GetReal(self.c, &vr, 1, &mut x) }, OK);
        x
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        unsafe { fmi2FreeInstance(self.c) };
    }
}

#[test]
fn fmi2_set_real_accepts_exactly_the_declared_range() {
    let mut env = 7_000;
    let mut edges = 0;
    for (v, min, max) in real_parameters() {
        for (bound, outside) in [(min, min.next_down()), (max, max.next_up())] {
            if !bound.is_finite() {
                continue;
            }
            // The bound itself: accepted, read back, and usable (the instance initialises and steps).
            env += 1;
            let fmu = Fmu::in_initialization_mode(env);
            assert_eq!(fmu.set(v.vr, bound), OK, "{} = {bound} (its bound)", v.name);
            assert_eq!(fmu.get(v.vr).to_bits(), bound.to_bits(), "{}", v.name);
            unsafe {
                assert_eq!(fmi2ExitInitializationMode(fmu.c), OK, "{}", v.name);
                let st = fmi2DoStep(fmu.c, 0.0, 1.0, 1);
                assert!(st == OK, "{} = {bound}: first step returned {st}", v.name);
            }
            // The next double outside: refused, nothing changed, and the log says why.
            env += 1;
            let fmu = Fmu::in_initialization_mode(env);
            let before = fmu.get(v.vr);
            assert_eq!(
                fmu.set(v.vr, outside),
                ERROR,
                "{} = {outside} (just outside [{min}, {max}])",
                v.name
            );
            assert_eq!(fmu.get(v.vr).to_bits(), before.to_bits(), "{}", v.name);
            let log = messages(fmu.env);
            let line = log.last().expect("a log line for the refusal");
            assert!(
                line.status == ERROR
                    && line.message.contains(v.name)
                    && line.message.contains("outside its range"),
                "{}: {:?}",
                v.name,
                line.message
            );
            edges += 1;
        }
    }
    println!("{edges} finite bounds: each accepted, the next double outside refused");
    assert_eq!(edges, 2 * (real_parameters().len() - 5));
}
