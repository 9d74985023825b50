//! Result tables in fmpy's CSV format (`fmpy.util.write_csv`): a header of double-quoted names,
//! then one line per sample with `str()` of each NumPy value. For float64 that is Python's
//! `repr`: the shortest text that reads back to the same bits, so a Rust/fmpy comparison at
//! 1e-12 compares the numbers themselves, not their printing.

use std::fmt::Write as _;

/// Python's `format(x, '.16g')`, which `fmpy.util.write_csv` uses for array cells: 16
/// significant digits (correctly rounded), trailing zeros dropped, scientific notation when
/// the decimal exponent is < -4 or >= 16 (`1e-05`, `1.5e+16`), `0`, `-0`, `inf`, `nan`.
pub fn push_g16(out: &mut String, x: f64) {
    if push_special(out, x, ["0", "-0"]) {
        return;
    }
    // `{:.15e}`: 16 significant digits, correctly rounded, as "d.ddddddddddddddde<exp>".
    let text = format!("{x:.15e}");
    let (negative, text) = match text.strip_prefix('-') {
        Some(t) => (true, t),
        None => (false, text.as_str()),
    };
    let (mantissa, exponent) = text.split_once('e').expect("{:e} has an exponent");
    let exponent: i32 = exponent.parse().expect("{:e}'s exponent is an integer");
    let digits: String = mantissa.chars().filter(char::is_ascii_digit).collect();
    let digits = digits.trim_end_matches('0');
    let digits = if digits.is_empty() { "0" } else { digits };
    if negative {
        out.push('-');
    }
    if (-4..16).contains(&exponent) {
        if exponent < 0 {
            out.push_str("0.");
            out.extend(std::iter::repeat_n('0', (-exponent - 1) as usize));
            out.push_str(digits);
        } else {
            let int_len = exponent as usize + 1;
            if digits.len() <= int_len {
                out.push_str(digits);
                out.extend(std::iter::repeat_n('0', int_len - digits.len()));
            } else {
                out.push_str(&digits[..int_len]);
                out.push('.');
                out.push_str(&digits[int_len..]);
            }
        }
        return;
    }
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
}

/// Python's `repr(float)`: shortest round-trip digits; scientific notation when the decimal
/// exponent is < -4 or >= 16 (`1e-05`, `1e+16`), otherwise positional with at least one
/// fractional digit (`1.0`, `0.0001`).
pub fn python_float(x: f64) -> String {
    let mut out = String::new();
    push_python_float(&mut out, x);
    out
}

/// [`python_float`] appended to `out`, with no allocation of its own: the CSV writers call it
/// for every number (it was 87 % of `hess simulate`'s instructions as `format!` + collects).
pub fn push_python_float(out: &mut String, x: f64) {
    if push_special(out, x, ["0.0", "-0.0"]) {
        return;
    }
    // ryu's shortest round-trip digits (the same digits as Python's repr), in its own layout
    // ("1.2345e-7", "123.45", "1e16"): read back as the digits and the decimal exponent of the
    // first one, then laid out as Python does.
    let mut buffer = ryu::Buffer::new();
    let text = buffer.format_finite(x);
    let (negative, text) = match text.strip_prefix('-') {
        Some(t) => (true, t),
        None => (false, text),
    };
    let (mantissa, e10) = match text.split_once('e') {
        Some((m, e)) => (m, e.parse::<i32>().expect("ryu's exponent is an integer")),
        None => (text, 0),
    };
    let (int, frac) = mantissa.split_once('.').unwrap_or((mantissa, ""));
    let mut digits = [0u8; 40];
    let mut n = 0;
    for b in int.bytes().chain(frac.bytes()) {
        digits[n] = b;
        n += 1;
    }
    let mut exponent = int.len() as i32 - 1 + e10;
    let mut start = 0;
    while digits[start] == b'0' {
        start += 1;
        exponent -= 1;
    }
    let mut end = n;
    while end > start + 1 && digits[end - 1] == b'0' {
        end -= 1;
    }
    let digits = std::str::from_utf8(&digits[start..end]).expect("ASCII digits");
    if negative {
        out.push('-');
    }
    if !(-4..16).contains(&exponent) {
        out.push_str(&digits[..1]);
        if digits.len() > 1 {
            out.push('.');
            out.push_str(&digits[1..]);
        }
        out.push('e');
        out.push(if exponent < 0 { '-' } else { '+' });
        let e = exponent.unsigned_abs();
        if e < 10 {
            out.push('0');
        }
        let _ = write!(out, "{e}");
        return;
    }
    // Positional: the decimal point goes after `exponent + 1` digits.
    let point = exponent + 1;
    if point <= 0 {
        out.push_str("0.");
        out.extend(std::iter::repeat_n('0', (-point) as usize));
        out.push_str(digits);
    } else if point as usize >= digits.len() {
        out.push_str(digits);
        out.extend(std::iter::repeat_n('0', point as usize - digits.len()));
        out.push_str(".0");
    } else {
        out.push_str(&digits[..point as usize]);
        out.push('.');
        out.push_str(&digits[point as usize..]);
    }
}

/// `"name"` as fmpy writes header cells (no escaping: fmpy does none either).
pub fn quoted(name: &str) -> String {
    format!("\"{name}\"")
}

/// NumPy `str()` of a bool.
pub fn python_bool(b: bool) -> &'static str {
    if b { "True" } else { "False" }
}

/// NaN, ±inf and ±0 as Python writes them (`zeros`: the texts of +0 and -0 in the format);
/// `false` for any other number, which is left to the caller.
fn push_special(out: &mut String, x: f64, zeros: [&str; 2]) -> bool {
    let text = if x.is_nan() {
        "nan"
    } else if x.is_infinite() {
        if x > 0.0 { "inf" } else { "-inf" }
    } else if x == 0.0 {
        zeros[usize::from(x.is_sign_negative())]
    } else {
        return false;
    };
    out.push_str(text);
    true
}

#[cfg(test)]
mod tests {
    use super::{push_g16, python_float};

    #[test]
    fn g16_matches_pythons_format() {
        // Printed by Python: format(x, '.16g').
        let cases: [(f64, &str); 10] = [
            (0.1 + 0.2, "0.3"),
            (1e-5, "1e-05"),
            (123456789012345678.0, "1.234567890123457e+17"),
            (-2.5e-300, "-2.5e-300"),
            (1.0 / 3.0, "0.3333333333333333"),
            (100.0, "100"),
            (1e16, "1e+16"),
            (0.0001, "0.0001"),
            (-0.0, "-0"),
            (0.07699999999999999, "0.07699999999999999"),
        ];
        for (x, expected) in cases {
            let mut out = String::new();
            push_g16(&mut out, x);
            assert_eq!(out, expected, "{x:?}");
        }
    }

    /// The layout from Rust's own shortest `{:e}` (the implementation before the ryu one): the
    /// oracle for the layout. Its digits differ from Python's on exact ties of the last digit
    /// (`-1739813212532971.25`: Python and ryu write `.2`, round half to even; `{:e}` wrote
    /// `.3`), so there only the last digit may differ, and it must be the even one.
    fn python_float_by_fmt(x: f64) -> String {
        let sci = format!("{x:e}");
        let (mantissa, exponent) = sci.split_once('e').unwrap();
        let exponent: i32 = exponent.parse().unwrap();
        let (sign, mantissa) = match mantissa.strip_prefix('-') {
            Some(m) => ("-", m),
            None => ("", mantissa),
        };
        let digits: String = mantissa.chars().filter(|c| *c != '.').collect();
        let mut out = String::from(sign);
        if x != 0.0 && !(-4..16).contains(&exponent) {
            out.push_str(&digits[..1]);
            if digits.len() > 1 {
                out.push('.');
                out.push_str(&digits[1..]);
            }
            out.push_str(&format!(
                "e{}{:02}",
                if exponent < 0 { '-' } else { '+' },
                exponent.abs()
            ));
            return out;
        }
        let point = exponent + 1;
        if point <= 0 {
            out.push_str("0.");
            out.push_str(&"0".repeat((-point) as usize));
            out.push_str(&digits);
        } else if point as usize >= digits.len() {
            out.push_str(&digits);
            out.push_str(&"0".repeat(point as usize - digits.len()));
            out.push_str(".0");
        } else {
            out.push_str(&digits[..point as usize]);
            out.push('.');
            out.push_str(&digits[point as usize..]);
        }
        out
    }

    fn check(x: f64, ties: &mut usize) {
        let (fast, by_fmt) = (python_float(x), python_float_by_fmt(x));
        assert_eq!(
            fast.parse::<f64>().unwrap().to_bits(),
            x.to_bits(),
            "{fast}"
        );
        if fast != by_fmt {
            let (a, b) = (fast.as_bytes(), by_fmt.as_bytes());
            let k = a.iter().zip(b).position(|(p, q)| p != q).unwrap();
            assert!(a.len() == b.len() && k + 1 == a.len(), "{fast} vs {by_fmt}");
            assert!(
                (a[k] - b'0').is_multiple_of(2),
                "a tie goes to the even digit: {fast} vs {by_fmt}"
            );
            *ties += 1;
        }
    }

    /// Random bit patterns (every exponent) and values near the layout's boundaries.
    #[test]
    fn the_fast_layout_equals_the_fmt_one_bit_pattern_by_pattern() {
        let seed = crate::test_seed::test_seed(
            "the_fast_layout_equals_the_fmt_one_bit_pattern_by_pattern",
            17,
        );
        let mut rng = crate::test_seed::Rng(seed);
        let (mut checked, mut ties) = (0, 0);
        for _ in 0..200_000 {
            let x = f64::from_bits(rng.next_u64());
            if x.is_finite() {
                check(x, &mut ties);
                checked += 1;
            }
        }
        for e in -330..330 {
            for m in [
                1.0,
                1.5,
                9.999999999999999,
                2.2250738585072014,
                4.940656458412465,
            ] {
                let x = m * 10f64.powi(e);
                if x.is_finite() && x != 0.0 {
                    check(x, &mut ties);
                    check(-x, &mut ties);
                    checked += 2;
                }
            }
        }
        println!("{checked} numbers laid out alike, {ties} ties of the last digit");
    }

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
            // An exact tie of the last digit: the double is …971.25.
            (-1739813212532971.2, "-1739813212532971.2"),
        ];
        for (x, expected) in cases {
            assert_eq!(python_float(x), expected, "{x:e}");
        }
    }
}
