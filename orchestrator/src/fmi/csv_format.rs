//! Result tables in fmpy's CSV format (`fmpy.util.write_csv`): a header of double-quoted names,
//! then one line per sample with `str()` of each NumPy value. For float64 that is Python's
//! `repr`: the shortest text that reads back to the same bits, so a Rust/fmpy comparison at
//! 1e-12 compares the numbers themselves, not their printing.

use std::fmt::Write as _;

/// Python's `repr(float)`: shortest round-trip digits; scientific notation when the decimal
/// exponent is < -4 or >= 16 (`1e-05`, `1e+16`), otherwise positional with at least one
/// fractional digit (`1.0`, `0.0001`).
pub fn python_float(x: f64) -> String {
    if x.is_nan() {
        return "nan".into();
    }
    if x.is_infinite() {
        return if x > 0.0 { "inf".into() } else { "-inf".into() };
    }
    // Rust's `{:e}` is also shortest round-trip: "-1.2345e-7", "1e16", "0e0".
    let sci = format!("{x:e}");
    let (mantissa, exponent) = sci.split_once('e').expect("`{:e}` always has an exponent");
    let exponent: i32 = exponent.parse().expect("integer exponent");
    let (sign, mantissa) = match mantissa.strip_prefix('-') {
        Some(m) => ("-", m),
        None => ("", mantissa),
    };
    let digits: String = mantissa.chars().filter(|c| *c != '.').collect();
    if x != 0.0 && !(-4..16).contains(&exponent) {
        let mut out = String::from(sign);
        out.push_str(&digits[..1]);
        if digits.len() > 1 {
            out.push('.');
            out.push_str(&digits[1..]);
        }
        let _ = write!(
            out,
            "e{}{:02}",
            if exponent < 0 { '-' } else { '+' },
            exponent.abs()
        );
        return out;
    }
    // Positional: the decimal point goes after `exponent + 1` digits.
    let point = exponent + 1;
    let mut out = String::from(sign);
    if point <= 0 {
        out.push_str("0.");
        out.extend(std::iter::repeat_n('0', (-point) as usize));
        out.push_str(&digits);
    } else if point as usize >= digits.len() {
        out.push_str(&digits);
        out.extend(std::iter::repeat_n('0', point as usize - digits.len()));
        out.push_str(".0");
    } else {
        out.push_str(&digits[..point as usize]);
        out.push('.');
        out.push_str(&digits[point as usize..]);
    }
    out
}

/// `"name"` as fmpy writes header cells (no escaping: fmpy does none either).
pub fn quoted(name: &str) -> String {
    format!("\"{name}\"")
}

/// NumPy `str()` of a bool.
pub fn python_bool(b: bool) -> &'static str {
    if b { "True" } else { "False" }
}

#[cfg(test)]
mod tests {
    use super::python_float;

    #[test]
    fn matches_python_repr() {
        // Expected strings printed by CPython 3.11 / NumPy 2.4 `str(np.float64(x))`.
        let cases = [
            (1e16, "1e+16"),
            (1e15, "1000000000000000.0"),
            (0.0001, "0.0001"),
            (1e-5, "1e-05"),
            (1.5e-5, "1.5e-05"),
            (-0.0, "-0.0"),
            (0.0, "0.0"),
            (0.1, "0.1"),
            (1.0 / 3.0, "0.3333333333333333"),
            (123456789012345678.0, "1.2345678901234568e+17"),
            (2.5, "2.5"),
            (-12.0, "-12.0"),
            (f64::INFINITY, "inf"),
            (f64::NAN, "nan"),
            (1e22, "1e+22"),
            (5e-324, "5e-324"),
            (1e-300, "1e-300"),
            (0.000123, "0.000123"),
        ];
        for (x, expected) in cases {
            assert_eq!(python_float(x), expected, "{x:e}");
        }
    }
}
