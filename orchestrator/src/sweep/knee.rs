//! The knee of a trade-off curve: both axes scaled to [0, 1] over the curve, the knee is the
//! interior point farthest from the chord joining the two end points (for a convex decreasing
//! curve this is the maximum of Kneedle's difference curve up to the rotation of the axes).
//! Scaling first makes the answer independent of the units (kJ against mΩ).

/// Index of the knee of `points` (in curve order), or `None` when there is no interior point,
/// an axis has no spread, or a value is not finite.
pub fn chord_knee(points: &[(f64, f64)]) -> Option<usize> {
    if points.len() < 3 || points.iter().any(|(x, y)| !x.is_finite() || !y.is_finite()) {
        return None;
    }
    let span = |f: fn(&(f64, f64)) -> f64| {
        let lo = points.iter().map(f).fold(f64::INFINITY, f64::min);
        let hi = points.iter().map(f).fold(f64::NEG_INFINITY, f64::max);
        (lo, hi - lo)
    };
    let ((x0, dx), (y0, dy)) = (span(|p| p.0), span(|p| p.1));
    if dx <= 0.0 || dy <= 0.0 {
        return None;
    }
    let scaled: Vec<(f64, f64)> = points
        .iter()
        .map(|(x, y)| ((x - x0) / dx, (y - y0) / dy))
        .collect();
    let (a, b) = (scaled[0], scaled[scaled.len() - 1]);
    let (cx, cy) = (b.0 - a.0, b.1 - a.1);
    let chord = cx.hypot(cy);
    if chord == 0.0 {
        return None;
    }
    // Distance from the chord; the first of equal distances wins (a fixed tie rule).
    let mut best: Option<(usize, f64)> = None;
    for (k, p) in scaled.iter().enumerate().take(scaled.len() - 1).skip(1) {
        let d = (cx * (p.1 - a.1) - cy * (p.0 - a.0)).abs() / chord;
        if best.is_none_or(|(_, bd)| d > bd) {
            best = Some((k, d));
        }
    }
    best.map(|(k, _)| k)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_knee_of_a_hyperbola_is_where_it_bends() {
        // y = 1/x on x = 1..8 (error against cost): the bend is near x = 3 after scaling.
        let p: Vec<(f64, f64)> = (1..=8).map(|x| (x as f64, 1.0 / x as f64)).collect();
        assert_eq!(chord_knee(&p), Some(2));
        // Units do not matter.
        let q: Vec<(f64, f64)> = p.iter().map(|(x, y)| (1e3 * x, 1e-3 * y)).collect();
        assert_eq!(chord_knee(&q), Some(2));
    }

    #[test]
    fn degenerate_curves_have_no_knee() {
        assert_eq!(chord_knee(&[(0.0, 1.0), (1.0, 0.0)]), None);
        assert_eq!(chord_knee(&[(0.0, 1.0), (1.0, 1.0), (2.0, 1.0)]), None);
        assert_eq!(chord_knee(&[(0.0, 1.0), (f64::NAN, 0.5), (2.0, 0.0)]), None);
    }
}
