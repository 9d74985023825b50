//! Input tables of the importer cross-checks (fmpy's CSV format), shared by the orchestrator's
//! tests (`fmi_compare.rs`, through `fixtures/support.rs`) and `e2e`'s Wine tests, which run the
//! win64 plant with the same inputs. One file for both crates, included with `#[path]` as
//! `seed.rs` is.
#![allow(dead_code)] // each including crate uses some of these

use std::path::Path;

/// Both currents of the plant with jumps (repeated time stamps) at 10 s and 12.345 s:
/// `time, i_b, i_sc`.
pub const BOTH_CURRENTS_HEADER: [&str; 3] = ["time", "i_b", "i_sc"];
pub const BOTH_CURRENTS: [[f64; 3]; 7] = [
    [0.0, 20.0, -30.0],
    [10.0, 20.0, -30.0],
    [10.0, -50.0, 60.0],
    [12.345, -50.0, 60.0],
    [12.345, 10.0, 10.0],
    [25.0, 120.0, 0.0],
    [40.0, 0.0, -100.0],
];

/// Write an input CSV (fmpy's format: quoted header, plain numbers).
pub fn write_input(path: &Path, header: &[&str], rows: &[&[f64]]) {
    let mut text = header
        .iter()
        .map(|h| format!("\"{h}\""))
        .collect::<Vec<_>>()
        .join(",");
    text.push('\n');
    for row in rows {
        let cells: Vec<String> = row.iter().map(|x| format!("{x:?}")).collect();
        text.push_str(&cells.join(","));
        text.push('\n');
    }
    std::fs::write(path, text).unwrap();
}

/// [`BOTH_CURRENTS`] written to `path`.
pub fn write_both_currents(path: &Path) {
    let rows: Vec<&[f64]> = BOTH_CURRENTS.iter().map(|r| r.as_slice()).collect();
    write_input(path, &BOTH_CURRENTS_HEADER, &rows);
}
