//! `hess sweep` end to end on a small grid (I_ex ∈ {1, 4, 8} A, 100 % noise, 2 seeds, 250 s):
//! shards merged give the single run's files byte for byte, 1 and 2 threads give the same
//! files, the R_s RMS error falls and the energy loss rises with I_ex, and merge refuses bad
//! partial sets. Needs the packaged plant FMU (`HESS_FMU`, built by the test command).

#[path = "fixtures/support.rs"]
mod support;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

const OUTPUTS: [&str; 7] = [
    "sweep.csv",
    "sweep_summary.csv",
    "sweep.json",
    "sweep.md",
    "sweep_tradeoff.png",
    "sweep_tradeoff_by_noise.png",
    "sweep_vs_i_ex.png",
];

fn hess(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hess"))
        .args(args)
        .output()
        .expect("hess runs")
}

fn hess_ok(args: &[&str]) -> Output {
    let out = hess(args);
    assert!(
        out.status.success(),
        "hess {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn hess_err(args: &[&str]) -> String {
    let out = hess(args);
    assert!(!out.status.success(), "hess {args:?} should fail");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().expect("UTF-8 path")
}

struct Fixture {
    _dir: tempfile::TempDir,
    config: PathBuf,
    one_thread: PathBuf,
    two_threads: PathBuf,
    parts: PathBuf,
    merged: PathBuf,
}

fn part(f: &Fixture, k: usize) -> PathBuf {
    f.parts.join(format!("sweep.part-{k}-of-2.json"))
}

/// The small grid, run whole on 1 and on 2 threads, and as two shards merged.
fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let fmu = support::plant_fmu();
        let dir = tempfile::tempdir().unwrap();
        let config = dir.path().join("small.toml");
        let base = concat!(env!("CARGO_MANIFEST_DIR"), "/../presets/paper.toml");
        std::fs::write(
            &config,
            format!(
                "base = {base:?}\ni_ex_a = [1.0, 4.0, 8.0]\nnoise_levels = [1.0]\nseeds = 2\n\
                 duration_s = 250.0\n"
            ),
        )
        .unwrap();
        let f = Fixture {
            one_thread: dir.path().join("one"),
            two_threads: dir.path().join("two"),
            parts: dir.path().join("parts"),
            merged: dir.path().join("merged"),
            config,
            _dir: dir,
        };
        let common = [
            "sweep",
            "--config",
            s(&f.config),
            "--fmu",
            s(&fmu),
            "--quiet",
        ];
        let run = |extra: &[&str]| hess_ok(&[&common[..], extra].concat());
        run(&["--threads", "1", "--out", s(&f.one_thread)]);
        run(&["--threads", "2", "--out", s(&f.two_threads)]);
        run(&["--threads", "1", "--shard", "1/2", "--out", s(&f.parts)]);
        run(&["--threads", "2", "--shard", "2/2", "--out", s(&f.parts)]);
        hess_ok(&[
            "sweep",
            "merge",
            s(&part(&f, 2)),
            s(&part(&f, 1)),
            "--out",
            s(&f.merged),
        ]);
        f
    })
}

fn assert_same_files(a: &Path, b: &Path, names: &[&str]) {
    for name in names {
        let (x, y) = (
            std::fs::read(a.join(name)).unwrap(),
            std::fs::read(b.join(name)).unwrap(),
        );
        assert!(
            x == y,
            "{name} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
}

#[test]
fn merged_shards_equal_the_single_run_byte_for_byte() {
    let f = fixture();
    assert_same_files(&f.one_thread, &f.merged, &OUTPUTS);
    // The shards really split the grid.
    let rows = |k| {
        let text = std::fs::read_to_string(part(f, k)).unwrap();
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        v["rows_csv"].as_str().unwrap().lines().count() - 1
    };
    assert_eq!((rows(1), rows(2)), (4, 4));
}

#[test]
fn one_and_two_threads_give_identical_files() {
    let f = fixture();
    assert_same_files(
        &f.one_thread,
        &f.two_threads,
        &[&OUTPUTS[..], &["sweep.part-1-of-1.json"]].concat(),
    );
}

#[derive(serde::Deserialize)]
struct SummaryRow {
    kind: String,
    i_ex_a: f64,
    runs: usize,
    failed: usize,
    r_s_rms_mohm_mean: f64,
    loss_kj_mean: f64,
}

#[test]
fn error_falls_and_loss_rises_with_the_amplitude() {
    let f = fixture();
    let mut r = csv::Reader::from_path(f.one_thread.join("sweep_summary.csv")).unwrap();
    let rows: Vec<SummaryRow> = r.deserialize().map(Result::unwrap).collect();
    assert!(rows.iter().all(|p| p.runs == 2 && p.failed == 0));
    let minus = rows.iter().find(|p| p.kind == "mpc_minus").unwrap();
    let plus: Vec<&SummaryRow> = rows.iter().filter(|p| p.kind == "mpc_plus").collect();
    assert_eq!(
        plus.iter().map(|p| p.i_ex_a).collect::<Vec<_>>(),
        [1.0, 4.0, 8.0]
    );
    for w in plus.windows(2) {
        assert!(
            w[1].r_s_rms_mohm_mean < w[0].r_s_rms_mohm_mean,
            "R_s RMS error should fall: {} A {} mΩ → {} A {} mΩ",
            w[0].i_ex_a,
            w[0].r_s_rms_mohm_mean,
            w[1].i_ex_a,
            w[1].r_s_rms_mohm_mean
        );
        assert!(
            w[1].loss_kj_mean > w[0].loss_kj_mean,
            "loss should rise: {} A {} kJ → {} A {} kJ",
            w[0].i_ex_a,
            w[0].loss_kj_mean,
            w[1].i_ex_a,
            w[1].loss_kj_mean
        );
    }
    // Even 1 A identifies R_s better than MPC− with the multi-scale EKF (the paper's point).
    assert!(plus[0].r_s_rms_mohm_mean < minus.r_s_rms_mohm_mean);
    let md = std::fs::read_to_string(f.one_thread.join("sweep.md")).unwrap();
    assert!(
        md.contains("### Knee") && md.contains("MPC− (multi-scale EKF)"),
        "{md}"
    );
    // Every cell is a number or says why there is none (MPC−'s 0.5 Hz line is not measured).
    assert!(!md.contains("NaN") && !md.contains("inf"), "{md}");
}

#[test]
fn merge_refuses_missing_duplicate_and_foreign_parts() {
    let f = fixture();
    let out = f.merged.with_file_name("refused");
    let (p1, p2) = (part(f, 1), part(f, 2));
    let e = hess_err(&["sweep", "merge", s(&p1), "--out", s(&out)]);
    assert!(e.contains("4 of 8 runs missing"), "{e}");
    let e = hess_err(&["sweep", "merge", s(&p1), s(&p2), s(&p1), "--out", s(&out)]);
    assert!(e.contains("is in both"), "{e}");
    // A shard of another sweep (here: the hash of another configuration).
    let text = std::fs::read_to_string(&p2).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let hash = v["config_hash"].as_str().unwrap();
    let foreign = f.parts.join("foreign.json");
    std::fs::write(&foreign, text.replace(hash, "fnv1a64:0000000000000000")).unwrap();
    let e = hess_err(&["sweep", "merge", s(&p1), s(&foreign), "--out", s(&out)]);
    assert!(e.contains("different sweeps"), "{e}");
    let e = hess_err(&["sweep", "merge", s(&f.config), "--out", s(&out)]);
    assert!(e.contains("not a sweep partial result file"), "{e}");
    assert!(!out.join("sweep.csv").exists());
}

#[test]
fn bad_input_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("bad.toml");
    std::fs::write(&config, "i_ex_a = [2.0, 1.0]\n").unwrap();
    let e = hess_err(&["sweep", "--config", s(&config), "--quiet"]);
    assert!(e.contains("i_ex_a[1]") && e.contains("bad.toml"), "{e}");
    std::fs::write(&config, "i_ex_a = [1.0]\n").unwrap();
    let e = hess_err(&[
        "sweep",
        "--config",
        s(&config),
        "--fmu",
        "/nonexistent/HessPlant.fmu",
    ]);
    assert!(e.contains("cargo xtask package-fmu"), "{e}");
    let e = hess_err(&["sweep", "--config", s(&config), "--shard", "3/2"]);
    assert!(e.contains("--shard"), "{e}");
    let e = hess_err(&["sweep", "--config", s(&config), "--threads", "0"]);
    assert!(e.contains("--threads"), "{e}");
}

/// `presets/sweep-standstill.toml` on a smaller grid: with the injection the only excitation,
/// the spread of the final R_s estimate across seeds is noise-limited and falls as σ/I_ex (from
/// 2 to 8 A, a quarter; the test allows up to 0.45), and so does the second half's RMS error.
#[test]
fn at_standstill_the_noise_limited_error_falls_as_one_over_i_ex() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let preset = std::fs::read_to_string(format!("{root}/presets/sweep-standstill.toml")).unwrap();
    let text = preset
        .replace(
            "i_ex_a = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0]",
            "i_ex_a = [0.0, 2.0, 8.0]",
        )
        .replace("noise_levels = [0.5, 1.0, 2.0]", "noise_levels = [1.0]")
        .replace("seeds = 10", "seeds = 6\nduration_s = 300.0")
        .replace(
            "\"data/demand/standstill.csv\"",
            &format!("{:?}", format!("{root}/data/demand/standstill.csv")),
        );
    assert!(text.contains("i_ex_a = [0.0, 2.0, 8.0]") && text.contains("seeds = 6"));
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("standstill.toml");
    std::fs::write(&config, text).unwrap();
    let out = dir.path().join("out");
    let fmu = support::plant_fmu();
    hess_ok(&[
        "sweep",
        "--config",
        s(&config),
        "--fmu",
        s(&fmu),
        "--quiet",
        "--out",
        s(&out),
    ]);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("sweep.json")).unwrap()).unwrap();
    let points = json["summary"]["points"].as_array().expect("points");
    let at = |i_ex: f64, key: &str, field: &str| {
        points
            .iter()
            .find(|p| p["i_ex_a"].as_f64() == Some(i_ex))
            .and_then(|p| p[key][field].as_f64())
            .unwrap_or_else(|| panic!("{key}.{field} at {i_ex} A"))
    };
    let spread = at(8.0, "r_s_final_error_mohm", "std") / at(2.0, "r_s_final_error_mohm", "std");
    let second_half =
        at(8.0, "r_s_rms_second_half_mohm", "mean") / at(2.0, "r_s_rms_second_half_mohm", "mean");
    println!("8 A / 2 A: final-error spread × {spread:.3}, second-half RMS × {second_half:.3}");
    assert!(spread < 0.45, "spread ratio {spread}");
    assert!(second_half < 0.45, "second-half ratio {second_half}");
    // I_ex = 0 is the energy reference on equal terms: reported, not a point of the curve.
    let extra_8 = at(8.0, "loss_kj", "mean") - at(0.0, "loss_kj", "mean");
    assert!(extra_8 > 0.0, "the injection costs energy: {extra_8} kJ");
    let md = std::fs::read_to_string(out.join("sweep.md")).unwrap();
    let line = md
        .lines()
        .find(|l| l.starts_with("Energy on equal terms"))
        .expect("the equal-terms line");
    assert!(line.contains("8 A +") && !line.contains("0 A"), "{line}");
    assert!(
        md.contains("I_ex = 0 A (no injection: the energy reference)"),
        "{md}"
    );
}
