//! The win64 binaries of both FMUs, run the way a Windows user runs them: a Windows build of the
//! importer (`hess.exe`, `cargo xtask windows-importer`) loads `binaries/win64/*.dll` under Wine
//! and simulates, against the Linux importer over `binaries/linux64` (both print floats
//! round-trip exactly, so equal text is equal bits). Most values are equal bit for bit; those
//! that go through the C library's `exp`/`log` (msvcrt vs glibc) may differ in the last bits,
//! within [`PLANT_RELATIVE`] for the plant and [`SYSTEM_RELATIVE`] for the closed loop, and each
//! run prints how many values are bit-identical and which columns are not:
//! - the plant FMU with the inputs of the fmpy cross-check (`orchestrator/tests/fmi_compare.rs`:
//!   both currents with jumps, seed 7; a battery-current step and ramp);
//! - the FMI 3.0 plant archive (`binaries/x86_64-windows` through the `fmi3*` functions) with
//!   both currents;
//! - `HessSystem.ssp` (the controller FMU's win64 binary driving the plant's) across the SIC
//!   switch, as `ssp_fmpy.rs` runs it; the controller's wall-clock column is not compared.
//!
//! Needs `wine` (Debian's wine64; `HESS_WINE` to use another), the packaged FMUs and `hess.exe`
//! (`HESS_WINDOWS_HESS`); each missing piece fails with the fix. The Wine prefix lives in
//! `target/wine` (made once with `wineboot --init`; `HESS_WINEPREFIX` to put it elsewhere).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;

use e2e::input_table::{write_both_currents, write_input};
use orchestrator::fmi::input::InputTable;
use orchestrator::fmi::simulate::{SimulationOptions, simulate_file};
use orchestrator::fmi::ssp::simulate_ssp;

/// The wall-clock column of the controller: differs between any two runs.
const WALL_CLOCK: &[&str] = &["controller.solve_time"];
/// The win64 DLLs take `exp` and `log` from msvcrt.dll (Wine's own under Wine), the linux64
/// binaries from glibc's libm: the two round a few arguments differently in the last bit. The
/// plant integrates each step in closed form, so its outputs stay that close to Linux's
/// (measured over the three inputs: `v_c_cell`, `v_cell`, `v_cell_true`, `e_loss` differ in some
/// rows, at most 1.3e-16 relative to max(|x|, 1), 1-2 ulp but where `v_c_cell` crosses zero;
/// every other output bit for bit).
const PLANT_RELATIVE: f64 = 1e-15;
/// In the closed loop the controller's estimators and MPC feed those last bits back, and they
/// grow (measured: about 2e-14 relative over 1200 s); the bound of the fmpy comparison.
const SYSTEM_RELATIVE: f64 = 1e-9;

fn windows_hess() -> PathBuf {
    let path = std::env::var_os("HESS_WINDOWS_HESS")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            e2e::workspace_root().join("target/platforms/x86_64-win7-windows-gnu/release/hess.exe")
        });
    assert!(
        path.is_file(),
        "{} is missing: run `cargo xtask windows-importer` (tools/test.sh does it) or set \
         HESS_WINDOWS_HESS",
        path.display()
    );
    path
}

fn wine_program() -> PathBuf {
    std::env::var_os("HESS_WINE")
        .map(PathBuf::from)
        .unwrap_or_else(|| "wine".into())
}

/// `wine` with the test prefix; the prefix is made on first use.
fn wine() -> Command {
    static PREFIX: OnceLock<Result<PathBuf, String>> = OnceLock::new();
    let prefix = PREFIX.get_or_init(|| {
        let prefix = std::env::var_os("HESS_WINEPREFIX")
            .map(PathBuf::from)
            .unwrap_or_else(|| e2e::workspace_root().join("target/wine"));
        if !prefix.join("system.reg").is_file() {
            std::fs::create_dir_all(&prefix).map_err(|e| format!("{}: {e}", prefix.display()))?;
            let mut boot = bare_wine(&prefix);
            // Files, not pipes: wineserver outlives wineboot and would hold a pipe open.
            let status = boot
                .args(["wineboot", "--init"])
                .stdin(Stdio::null())
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .status()
                .map_err(|e| {
                    format!(
                        "cannot run {} ({e}): install Wine (tools/setup.sh installs Debian's \
                         wine64) or set HESS_WINE",
                        wine_program().display()
                    )
                })?;
            // The registry is written when wineserver exits: wait for it.
            let _ = Command::new("wineserver")
                .arg("-w")
                .env("WINEPREFIX", &prefix)
                .stdin(Stdio::null())
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .status();
            if !status.success() || !prefix.join("system.reg").is_file() {
                return Err(format!(
                    "wineboot --init failed ({status}) for the prefix {}",
                    prefix.display()
                ));
            }
        }
        Ok(prefix)
    });
    match prefix {
        Ok(prefix) => bare_wine(prefix),
        Err(e) => panic!("{e}"),
    }
}

fn bare_wine(prefix: &Path) -> Command {
    let mut cmd = Command::new(wine_program());
    cmd.env("WINEPREFIX", prefix)
        .env("WINEDEBUG", "-all")
        // No Mono or Gecko installer dialog: the tests need neither.
        .env("WINEDLLOVERRIDES", "mscoree,mshtml=")
        .env_remove("DISPLAY");
    cmd
}

/// `hess.exe ARGS` under Wine; panics with its output unless it succeeds.
fn run_windows_hess(args: &[&std::ffi::OsStr]) {
    let exe = windows_hess();
    let dir = tempfile::tempdir().expect("temp dir");
    let (out, err) = (dir.path().join("stdout"), dir.path().join("stderr"));
    let status = wine()
        .arg(&exe)
        .args(args)
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(&out).unwrap())
        .stderr(std::fs::File::create(&err).unwrap())
        .status()
        .unwrap_or_else(|e| {
            panic!(
                "cannot run {} ({e}): install Wine (tools/setup.sh) or set HESS_WINE",
                wine_program().display()
            )
        });
    let text = |p: &Path| std::fs::read_to_string(p).unwrap_or_default();
    assert!(
        status.success(),
        "wine {} {:?} failed ({status}):\n{}{}",
        exe.display(),
        args,
        text(&out),
        text(&err)
    );
}

/// Cells of a result CSV, by column.
fn columns(csv: &str) -> (Vec<String>, Vec<Vec<String>>) {
    let mut lines = csv.lines();
    let header: Vec<String> = lines
        .next()
        .unwrap_or("")
        .split(',')
        .map(|h| h.trim_matches('"').to_string())
        .collect();
    let mut cols = vec![Vec::new(); header.len()];
    for line in lines {
        for (col, cell) in cols.iter_mut().zip(line.split(',')) {
            col.push(cell.to_string());
        }
    }
    (header, cols)
}

/// How close the Windows run must be to the Linux run.
#[derive(Clone, Copy, Debug)]
enum Tolerance {
    /// At most this many units in the last place (0: bit for bit).
    Ulps(u64),
    /// |a - b| <= this * max(|a|, 1) (`tools/ssp_compare.py`'s rule against fmpy).
    Relative(f64),
}

/// Units in the last place between two finite doubles (u64::MAX across a sign change).
fn ulps(a: f64, b: f64) -> u64 {
    if a == b {
        return 0;
    }
    if a.is_sign_negative() != b.is_sign_negative() {
        return u64::MAX;
    }
    a.abs().to_bits().abs_diff(b.abs().to_bits())
}

/// Every column of the Windows run against the Linux run, cell for cell (the CSVs print floats
/// round-trip, so equal text is equal bits), but for `skip`; panics naming each column beyond
/// `tolerance`; returns a summary with the count of bit-identical values and, per column that
/// is not bit-identical, how many rows differ and by how much.
fn assert_same(linux: &Path, windows: &Path, skip: &[&str], tolerance: Tolerance) -> String {
    let read =
        |p: &Path| std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    let (lh, lc) = columns(&read(linux));
    let (wh, wc) = columns(&read(windows));
    assert_eq!(lh, wh, "the two runs have different columns");
    let rows = lc.first().map_or(0, Vec::len);
    assert!(rows > 1, "{}: no rows", linux.display());
    let (mut compared, mut identical) = (0usize, 0usize);
    let (mut beyond, mut differ) = (Vec::new(), Vec::new());
    for (j, name) in lh.iter().enumerate() {
        if skip.contains(&name.as_str()) {
            continue;
        }
        assert_eq!(lc[j].len(), wc[j].len(), "{name}: row counts differ");
        let (mut count, mut worst_ulps, mut worst_rel, mut first) = (0, 0u64, 0.0f64, None);
        for i in 0..rows {
            compared += 1;
            if lc[j][i] == wc[j][i] {
                identical += 1;
                continue;
            }
            let parse = |c: &str| c.parse::<f64>().unwrap_or(f64::NAN);
            let (a, b) = (parse(&lc[j][i]), parse(&wc[j][i]));
            count += 1;
            first.get_or_insert(i);
            worst_ulps = worst_ulps.max(if a.is_finite() && b.is_finite() {
                ulps(a, b)
            } else {
                u64::MAX
            });
            let rel = (a - b).abs() / a.abs().max(1.0);
            worst_rel = worst_rel.max(if rel.is_nan() { f64::INFINITY } else { rel });
        }
        let Some(i) = first else { continue };
        let line = format!(
            "{name}: {count} of {rows} rows differ (at most {worst_ulps} ulp, {worst_rel:.1e} \
             relative; first row {i}: linux {} vs windows {})",
            lc[j][i], wc[j][i]
        );
        let ok = match tolerance {
            Tolerance::Ulps(n) => worst_ulps <= n,
            Tolerance::Relative(r) => worst_rel <= r,
        };
        if ok { &mut differ } else { &mut beyond }.push(line);
    }
    assert!(
        beyond.is_empty(),
        "the win64 binaries under Wine are further than {tolerance:?} from the linux64 \
         results:\n  {}",
        beyond.join("\n  ")
    );
    let mut summary = format!(
        "{rows} rows x {} columns: {identical} of {compared} values bit-identical{}",
        compared / rows,
        if skip.is_empty() {
            String::new()
        } else {
            format!(" ({skip:?} not compared)")
        }
    );
    for d in differ {
        summary.push_str(&format!("\n  within {tolerance:?}: {d}"));
    }
    summary
}

/// The plant FMU simulated by the Linux importer and by `hess.exe` under Wine.
fn compare_plant(input: &Path, stop: f64, interval: f64, start: &[(&str, &str)]) {
    compare_plant_fmu(&e2e::plant_fmu(), input, stop, interval, start);
}

fn compare_plant_fmu(fmu: &Path, input: &Path, stop: f64, interval: f64, start: &[(&str, &str)]) {
    let dir = input.parent().unwrap();
    let stem = input.file_stem().unwrap().to_string_lossy();
    let linux = dir.join(format!("{stem}.linux.csv"));
    let windows = dir.join(format!("{stem}.windows.csv"));
    let options = SimulationOptions {
        start_time: None,
        stop_time: Some(stop),
        output_interval: Some(interval),
        start_values: start
            .iter()
            .map(|(n, v)| (n.to_string(), v.to_string()))
            .collect(),
        input: Some(InputTable::read_csv(input).expect("read the input")),
        output_names: None,
    };
    let result = simulate_file(fmu, &options).expect("simulate on Linux");
    assert!(result.error.is_none(), "{:?}", result.error);
    result
        .write_csv_file(&linux)
        .expect("write the Linux result");
    let (stop, interval) = (stop.to_string(), interval.to_string());
    let mut args: Vec<std::ffi::OsString> = vec![
        "simulate".into(),
        fmu.into(),
        "--input".into(),
        input.into(),
        "--stop-time".into(),
        stop.into(),
        "--output-interval".into(),
        interval.into(),
        "--output".into(),
        windows.clone().into(),
    ];
    for (n, v) in start {
        args.push("--start".into());
        args.push(format!("{n}={v}").into());
    }
    let args: Vec<&std::ffi::OsStr> = args.iter().map(|a| a.as_os_str()).collect();
    run_windows_hess(&args);
    println!(
        "{stem}: {}",
        assert_same(&linux, &windows, &[], Tolerance::Relative(PLANT_RELATIVE))
    );
}

#[test]
fn plant_win64_under_wine_equals_linux64_with_both_currents() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("both.csv");
    write_both_currents(&csv);
    compare_plant(&csv, 45.0, 0.2, &[("seed", "7")]);
}

#[test]
fn fmi3_plant_x86_64_windows_under_wine_equals_x86_64_linux() {
    // The FMI 3.0 archive: hess.exe loads binaries/x86_64-windows through fmi3* functions.
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("both3.csv");
    write_both_currents(&csv);
    compare_plant_fmu(&e2e::plant_fmu3(), &csv, 45.0, 0.2, &[("seed", "7")]);
}

#[test]
fn plant_win64_under_wine_equals_linux64_with_battery_current_step_and_ramp() {
    let dir = tempfile::tempdir().unwrap();
    let (stop, amplitude) = (60.0, 80.0);
    let step = dir.path().join("step.csv");
    write_input(
        &step,
        &["time", "i_b"],
        &[
            &[0.0, 0.0],
            &[stop * 0.3, 0.0],
            &[stop * 0.3 + 1e-9, amplitude],
            &[stop, amplitude],
        ],
    );
    compare_plant(&step, stop, 0.1, &[]);
    let ramp = dir.path().join("ramp.csv");
    write_input(
        &ramp,
        &["time", "i_b"],
        &[
            &[0.0, -amplitude],
            &[stop * 0.7, amplitude],
            &[stop, 0.5 * amplitude],
        ],
    );
    compare_plant(&ramp, stop, 0.1, &[]);
}

#[test]
fn system_with_win64_controller_and_plant_under_wine_equals_linux64_across_the_sic_switch() {
    let ssp = e2e::system_ssp();
    let dir = tempfile::tempdir().unwrap();
    let (stop, step) = (1200.0, 0.2);
    let linux = dir.path().join("linux.csv");
    let windows = dir.path().join("windows.csv");
    let result = simulate_ssp(&ssp, 0.0, stop, step).expect("simulate the system on Linux");
    result.write_csv(&linux).expect("write the Linux result");
    let (stop, step) = (stop.to_string(), step.to_string());
    run_windows_hess(&[
        "simulate".as_ref(),
        ssp.as_os_str(),
        "--stop-time".as_ref(),
        stop.as_ref(),
        "--step-size".as_ref(),
        step.as_ref(),
        "--output".as_ref(),
        windows.as_os_str(),
    ]);
    println!(
        "HessSystem.ssp: {}",
        assert_same(
            &linux,
            &windows,
            WALL_CLOCK,
            Tolerance::Relative(SYSTEM_RELATIVE)
        )
    );
}

#[test]
fn the_comparison_sees_a_one_bit_difference() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a.csv");
    let b = dir.path().join("b.csv");
    let c = dir.path().join("c.csv");
    std::fs::write(&a, "\"time\",\"x\"\n0.0,0.1\n0.2,0.30000000000000004\n").unwrap();
    std::fs::write(&b, "\"time\",\"x\"\n0.0,0.1\n0.2,0.3\n").unwrap();
    std::fs::write(&c, "\"time\",\"x\"\n0.0,0.1\n0.2,0.31\n").unwrap();
    let exact = Tolerance::Ulps(0);
    assert!(assert_same(&a, &a, &[], exact).contains("4 of 4 values bit-identical"));
    let err = std::panic::catch_unwind(|| assert_same(&a, &b, &[], exact)).unwrap_err();
    let text = err.downcast_ref::<String>().cloned().unwrap_or_default();
    assert!(
        text.contains("x: 1 of 2 rows differ (at most 1 ulp"),
        "{text}"
    );
    assert!(assert_same(&a, &b, &[], Tolerance::Ulps(1)).contains("3 of 4 values"));
    assert!(assert_same(&a, &b, &["x"], exact).contains("not compared"));
    assert!(std::panic::catch_unwind(|| assert_same(&a, &c, &[], Tolerance::Ulps(4))).is_err());
    assert!(
        std::panic::catch_unwind(|| assert_same(&a, &c, &[], Tolerance::Relative(1e-9))).is_err()
    );
    assert_eq!(ulps(1.0, 1.0 + f64::EPSILON), 1);
    assert_eq!(ulps(-0.5, 0.5), u64::MAX);
}
