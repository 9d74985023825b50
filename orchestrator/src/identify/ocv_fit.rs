//! A user's OCV table (`soc,ocv_v`) as the estimators' OCV curve: the coefficients `K0..K4` of
//! the paper's form (eq. 3, sign-corrected), `v_OC(z) = K0 − K1/z − K2 z − K3 ln z + K4 ln(1 − z)`,
//! fitted by linear least squares (the form is linear in `K`). The fit's largest residual is
//! reported; a table the form cannot follow is refused rather than silently smoothed.

use std::path::Path;

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use crate::estimation::OcvModel;

/// Largest residual accepted (V): above it the paper's curve form does not describe the cell.
pub const MAX_RESIDUAL_V: f64 = 0.02;

#[derive(Debug, Clone, Copy, Serialize)]
pub struct OcvFit {
    #[serde(skip)]
    pub model: OcvModel,
    pub points: usize,
    /// Largest `|v_OC(z) − table|` over the table (V).
    pub max_residual_v: f64,
    pub rms_residual_v: f64,
}

fn regressors(z: f64) -> [f64; 5] {
    [1.0, -1.0 / z, -z, -z.ln(), (1.0 - z).ln()]
}

/// Fit the table `(z, v)` (z strictly inside (0, 1)).
pub fn fit(table: &[(f64, f64)]) -> Result<OcvFit, String> {
    if table.len() < 5 {
        return Err(format!(
            "an OCV table needs at least 5 points for K0..K4, it has {}",
            table.len()
        ));
    }
    let a = DMatrix::from_fn(table.len(), 5, |r, c| regressors(table[r].0)[c]);
    let b = DVector::from_iterator(table.len(), table.iter().map(|p| p.1));
    let k = a
        .clone()
        .svd(true, true)
        .solve(&b, 1e-12)
        .map_err(|e| format!("OCV fit failed: {e}"))?;
    let model = OcvModel {
        k0: k[0],
        k1: k[1],
        k2: k[2],
        k3: k[3],
        k4: k[4],
    };
    let res: Vec<f64> = table.iter().map(|&(z, v)| model.v_oc(z) - v).collect();
    let max_residual_v = res.iter().fold(0.0f64, |m, r| m.max(r.abs()));
    let rms_residual_v = (res.iter().map(|r| r * r).sum::<f64>() / res.len() as f64).sqrt();
    if max_residual_v.is_nan() || max_residual_v > MAX_RESIDUAL_V {
        return Err(format!(
            "the OCV table does not follow the paper's curve form (largest residual {:.1} mV > \
             {:.0} mV); give K0..K4 in [estimator.model.ocv] instead",
            1e3 * max_residual_v,
            1e3 * MAX_RESIDUAL_V
        ));
    }
    Ok(OcvFit {
        model,
        points: table.len(),
        max_residual_v,
        rms_residual_v,
    })
}

/// Read a `soc,ocv_v` CSV (SoC as a fraction strictly inside (0, 1)) and fit it.
pub fn read(path: &Path) -> Result<OcvFit, String> {
    let at = |e: String| format!("{}: {e}", path.display());
    let (mut rdr, headers) = super::open_csv(path)?;
    let col = |name: &str| {
        headers.iter().position(|h| h == name).ok_or_else(|| {
            at(format!(
                "missing column `{name}` (an OCV table has `soc,ocv_v`); the file has: {}",
                headers.join(", ")
            ))
        })
    };
    let (c_z, c_v) = (col("soc")?, col("ocv_v")?);
    let mut table = Vec::new();
    for (k, rec) in rdr.records().enumerate() {
        let line = k + 2;
        let rec = rec.map_err(|e| at(format!("line {line}: {e}")))?;
        let num = |c: usize| -> Result<f64, String> {
            let f = rec.get(c).unwrap_or("");
            f.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    at(format!(
                        "line {line}, column `{}`: `{f}` is not a finite number",
                        headers[c]
                    ))
                })
        };
        let (z, v) = (num(c_z)?, num(c_v)?);
        if !(z > 0.0 && z < 1.0) {
            return Err(at(format!(
                "line {line}, column `soc`: {z} is not strictly between 0 and 1 (a fraction, not %)"
            )));
        }
        table.push((z, v));
    }
    fit(&table).map_err(at)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_table_of_the_papers_curve_gives_its_coefficients_back() {
        let truth = OcvModel::default();
        let table: Vec<(f64, f64)> = (1..20)
            .map(|k| {
                let z = k as f64 / 20.0;
                (z, truth.v_oc(z))
            })
            .collect();
        let f = fit(&table).unwrap();
        assert!(f.max_residual_v < 1e-9, "{}", f.max_residual_v);
        assert!((f.model.k3 - truth.k3).abs() < 1e-6);
    }

    #[test]
    fn a_table_the_form_cannot_follow_is_refused() {
        // A step in the middle (a phase change the curve form has no term for).
        let table: Vec<(f64, f64)> = (1..20)
            .map(|k| {
                let z = k as f64 / 20.0;
                (z, if z < 0.5 { 3.3 } else { 3.9 })
            })
            .collect();
        let e = fit(&table).unwrap_err();
        assert!(e.contains("largest residual"), "{e}");
        assert!(fit(&table[..4]).unwrap_err().contains("at least 5"));
    }
}
