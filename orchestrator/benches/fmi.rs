//! Per-step overhead of the importer: `Instance::do_step` + reading all Real outputs, on the C
//! fixture FMU (built here with gcc) and on the plant FMU when it exists
//! (`target/fmu/HessPlant.fmu` or `HESS_FMU`). Run: `cargo bench -p orchestrator --bench fmi`.

use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::process::Command;

use criterion::{Criterion, criterion_group, criterion_main};
use orchestrator::fmi::{Fmu, Instance};

fn fixture_fmu(dir: &Path) -> PathBuf {
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
    let so = dir.join("cosim.so");
    let status = Command::new("gcc")
        .args(["-shared", "-fPIC", "-O2", "-I"])
        .arg(manifest.join("../fmi2-sys/include"))
        .arg(manifest.join("tests/fixtures/cosim.c"))
        .arg("-o")
        .arg(&so)
        .status()
        .expect("gcc");
    assert!(status.success());
    let xml = std::fs::read_to_string(manifest.join("tests/fixtures/cosim.xml"))
        .unwrap()
        .replace("@GUID@", "{8c4e810f-3df3-4a00-8276-176fa3c9f000}")
        .replace("@VARIABLE_STEP@", "true");
    let fmu = dir.join("cosim.fmu");
    let mut zip = zip::ZipWriter::new(std::fs::File::create(&fmu).unwrap());
    let options = zip::write::SimpleFileOptions::default();
    use std::io::Write;
    zip.start_file("modelDescription.xml", options).unwrap();
    zip.write_all(xml.as_bytes()).unwrap();
    zip.start_file("binaries/linux64/cosim.so", options)
        .unwrap();
    zip.write_all(&std::fs::read(&so).unwrap()).unwrap();
    zip.finish().unwrap();
    fmu
}

/// An initialised instance, the Real output value references, and one input's reference.
fn ready(fmu: &Fmu) -> (Instance, Vec<u32>, u32) {
    let model = fmu.model_description();
    let outputs: Vec<u32> = model
        .outputs()
        .filter(|v| v.value_type == orchestrator::fmi::ValueType::Real)
        .map(|v| v.value_reference)
        .collect();
    let input = model.inputs().next().expect("an input").value_reference;
    let mut instance = fmu.instantiate("bench").unwrap();
    instance.setup_experiment(None, 0.0, None).unwrap();
    instance.enter_initialization_mode().unwrap();
    instance.exit_initialization_mode().unwrap();
    (instance, outputs, input)
}

fn step_and_read(c: &mut Criterion, label: &str, fmu: &Fmu, h: f64) {
    let (mut instance, outputs, input) = ready(fmu);
    let mut values = vec![0.0; outputs.len()];
    let mut k: u64 = 0;
    c.bench_function(
        &format!(
            "{label}: set input + do_step + get {} outputs",
            outputs.len()
        ),
        |b| {
            b.iter(|| {
                let t = k as f64 * h;
                instance.set_real(&[input], &[black_box(1.0)]).unwrap();
                instance.do_step(t, h).unwrap();
                instance.get_real(&outputs, &mut values).unwrap();
                k += 1;
                black_box(&values);
            })
        },
    );
}

fn benches(c: &mut Criterion) {
    let dir = tempfile::tempdir().unwrap();
    let fixture = Fmu::open(fixture_fmu(dir.path())).unwrap();
    step_and_read(c, "C fixture", &fixture, 1e-3);
    let plant = std::env::var_os("HESS_FMU")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/fmu/HessPlant.fmu")
        });
    if plant.is_file() {
        let plant = Fmu::open(&plant).unwrap();
        step_and_read(c, "HessPlant", &plant, 1e-3);
    } else {
        eprintln!(
            "plant FMU {} not built: only the fixture is measured",
            plant.display()
        );
    }
}

criterion_group! {
    name = fmi;
    // No plots: the test machines have no fonts for the plotting backend.
    config = Criterion::default().without_plots();
    targets = benches
}
criterion_main!(fmi);
