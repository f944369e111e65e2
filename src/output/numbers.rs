//! Numbers as a person writes them: no float noise (16.9, not
//! 16.900000000000002), no exponent where plain digits read well (0.1, not
//! 1e-1), and a chosen number of significant figures where precision would be
//! false.

/// `v` to `digits` significant figures, trailing zeros dropped: plain digits
/// from 1e-4 to 1e6, scientific (`2.5e-7`) outside.
pub fn sig(v: f64, digits: usize) -> String {
    if !v.is_finite() {
        return if v.is_nan() {
            "NaN".into()
        } else if v > 0.0 {
            "inf".into()
        } else {
            "-inf".into()
        };
    }
    if v == 0.0 {
        return "0".into();
    }
    let digits = digits.clamp(1, 17);
    let a = v.abs();
    if !(1e-4..1e6).contains(&a) {
        let s = format!("{:.*e}", digits - 1, v);
        let (mantissa, exponent) = s.split_once('e').expect("`{:e}` writes an exponent");
        return format!("{}e{exponent}", trim_zeros(mantissa));
    }
    // Rounded to `digits` first: 99.96 to three figures is 100, not 100.0.
    let rounded: f64 = format!("{:.*e}", digits - 1, v)
        .parse()
        .expect("`{:e}` output parses");
    let magnitude = rounded.abs().log10().floor() as i32;
    let decimals = (digits as i32 - 1 - magnitude).max(0) as usize;
    let s = format!("{rounded:.decimals$}");
    let s = trim_zeros(&s);
    if s == "-0" {
        "0".into()
    } else {
        s
    }
}

/// `v` with as many figures as it needs and no more (up to 10): what a person
/// types for a grid frequency or a study value.
pub fn plain(v: f64) -> String {
    sig(v, 10)
}

fn trim_zeros(s: &str) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s.to_string()
    }
}

/// "1 value", "3 values".
pub fn count(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_read_as_written() {
        assert_eq!(plain(16.900000000000002), "16.9");
        assert_eq!(plain(0.1), "0.1");
        assert_eq!(plain(0.0), "0");
        assert_eq!(plain(-0.0), "0");
        assert_eq!(plain(100.0), "100");
        assert_eq!(plain(2.5e-7), "2.5e-7");
        assert_eq!(plain(1.5e9), "1.5e9");
        assert_eq!(sig(1820.023, 3), "1820");
        assert_eq!(sig(0.012345, 3), "0.0123");
        assert_eq!(sig(99.96, 3), "100");
        assert_eq!(sig(-0.00049999, 2), "-0.0005");
        assert_eq!(sig(5.6e-6, 2), "5.6e-6");
        assert_eq!(sig(f64::NAN, 3), "NaN");
        assert_eq!(count(1, "value", "values"), "1 value");
        assert_eq!(count(2, "value", "values"), "2 values");
    }
}
