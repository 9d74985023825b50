//! Partial results (one shard's rows) and their merge. A partial file is JSON: the plan (grid
//! and what the report needs), the configuration hash, the shard, and the rows.
//!
//! The rows are kept as CSV text inside the JSON: CSV numbers are written in Rust's shortest
//! round-trip form and read back with Rust's exact parser, and NaN (R_t of an MPC+ run) survives,
//! whereas JSON has no NaN and serde_json's default float parser may be one ULP off. A single
//! run goes through the same serialise → parse → merge path as shards, so the two give the same
//! bytes by construction, not by luck.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::grid::{Grid, Shard};
use super::row::RunRow;

pub const FORMAT: &str = "hess-sweep-partial/1";

/// What every shard of one sweep shares; equal plans have equal hashes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    pub name: String,
    pub grid: Grid,
    pub i_ex_a: Vec<f64>,
    pub noise_levels: Vec<f64>,
    pub seeds: Vec<i32>,
    pub nominal_noise_std_v: f64,
    pub baseline: bool,
    pub feed_back_r_s: bool,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Partial {
    pub format: String,
    /// FNV-1a 64 of the resolved configuration (the FMU's path left out, its bytes put in: shards
    /// may run from different checkouts, but must run the same plant).
    pub config_hash: String,
    pub shard: Shard,
    pub plan: Plan,
    /// The resolved base experiment, for the record.
    pub base_config_toml: String,
    pub rows_csv: String,
}

/// FNV-1a, 64 bit: a stable hash with no dependency (not for security: it names a config).
pub fn fnv1a64(chunks: &[&[u8]]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for chunk in chunks {
        for &b in *chunk {
            h ^= b as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    h
}

pub fn rows_to_csv(rows: &[RunRow]) -> Result<String, String> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(r)
            .map_err(|e| format!("row {}: {e}", r.index))?;
    }
    let bytes = w.into_inner().map_err(|e| e.to_string())?;
    String::from_utf8(bytes).map_err(|e| e.to_string())
}

pub fn rows_from_csv(source: &str, text: &str) -> Result<Vec<RunRow>, String> {
    let mut r = csv::Reader::from_reader(text.as_bytes());
    r.deserialize()
        .enumerate()
        .map(|(k, row)| row.map_err(|e| format!("{source}: rows_csv record {}: {e}", k + 1)))
        .collect()
}

impl Partial {
    pub fn to_json(&self) -> Result<String, String> {
        serde_json::to_string_pretty(self).map_err(|e| e.to_string())
    }

    pub fn from_json(source: &str, text: &str) -> Result<Self, String> {
        let p: Partial = serde_json::from_str(text)
            .map_err(|e| format!("{source}: not a sweep partial result file: {e}"))?;
        if p.format != FORMAT {
            return Err(format!(
                "{source}: format {:?}, expected {FORMAT:?}",
                p.format
            ));
        }
        Ok(p)
    }

    pub fn read(path: &Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        Self::from_json(&path.display().to_string(), &text)
    }

    /// File name of a shard's partial result.
    pub fn file_name(shard: Shard) -> String {
        format!("sweep.part-{}-of-{}.json", shard.number, shard.count)
    }
}

/// The merged sweep: the plan and every run's row, in grid order.
#[derive(Debug, Clone)]
pub struct Merged {
    pub plan: Plan,
    pub config_hash: String,
    pub base_config_toml: String,
    pub rows: Vec<RunRow>,
}

/// Combine partial results into the whole grid. Refused: different configurations, a run given
/// twice, a run missing, a row that does not match its grid point.
pub fn merge(parts: &[(PathBuf, Partial)]) -> Result<Merged, String> {
    let Some((first_path, first)) = parts.first() else {
        return Err("no partial result files given".into());
    };
    let mut owner: BTreeMap<usize, (&Path, RunRow)> = BTreeMap::new();
    for (path, p) in parts {
        if p.config_hash != first.config_hash || p.plan != first.plan {
            return Err(format!(
                "{} has config {} but {} has config {}: they are shards of different sweeps",
                path.display(),
                p.config_hash,
                first_path.display(),
                first.config_hash
            ));
        }
        for row in rows_from_csv(&path.display().to_string(), &p.rows_csv)? {
            check_row(path, &first.plan.grid, &row)?;
            if let Some((other, _)) = owner.get(&row.index) {
                return Err(format!(
                    "run {} is in both {} and {}: overlapping shards",
                    row.index,
                    other.display(),
                    path.display()
                ));
            }
            owner.insert(row.index, (path.as_path(), row));
        }
    }
    let runs = &first.plan.grid.runs;
    let missing: Vec<String> = runs
        .iter()
        .filter(|r| !owner.contains_key(&r.index))
        .map(|r| {
            format!(
                "#{} ({:?}, I_ex {} A, noise {}, seed {})",
                r.index, r.kind, r.i_ex_a, r.noise_level, r.seed
            )
        })
        .collect();
    if !missing.is_empty() {
        let shown: Vec<&str> = missing.iter().take(10).map(String::as_str).collect();
        return Err(format!(
            "{} of {} runs missing (a shard not given?): {}{}",
            missing.len(),
            runs.len(),
            shown.join(", "),
            if missing.len() > 10 { ", …" } else { "" }
        ));
    }
    Ok(Merged {
        plan: first.plan.clone(),
        config_hash: first.config_hash.clone(),
        base_config_toml: first.base_config_toml.clone(),
        rows: owner.into_values().map(|(_, r)| r).collect(),
    })
}

fn check_row(path: &Path, grid: &Grid, row: &RunRow) -> Result<(), String> {
    let Some(g) = grid.runs.get(row.index) else {
        return Err(format!(
            "{}: run {} is outside the grid of {} runs",
            path.display(),
            row.index,
            grid.runs.len()
        ));
    };
    if g.kind != row.kind
        || g.seed != row.seed
        || g.noise_level != row.noise_level
        || g.i_ex_a != row.i_ex_a
    {
        return Err(format!(
            "{}: run {} does not match its grid point ({:?}, I_ex {} A, noise {}, seed {})",
            path.display(),
            row.index,
            g.kind,
            g.i_ex_a,
            g.noise_level,
            g.seed
        ));
    }
    Ok(())
}
