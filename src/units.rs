//! Quantities with units: `"5 deg"`, `"10 arcmin"`, `"1 cm"`, `"15 deg/h/g"` → SI.
//!
//! A unit expression is a product of atoms joined by `*` and `/` (left to right, so
//! `deg/h/g` is deg ÷ (h · g)), each atom with an optional integer power (`s^2`).
//! Dimensions are checked against the kind of quantity a key expects. The atom `g`
//! is a gram in a numerator and standard gravity in a denominator (`deg/h/g`).

use std::fmt;

/// Standard gravity, m/s².
pub const STANDARD_GRAVITY: f64 = 9.80665;

/// Twice the exponents of (mass, length, time, angle, cycles): a noise
/// density's √Hz is a half power.
type Dims = [i8; 5];

/// Limits on what a unit string may be: no quantity gyrotol takes needs more
/// than a handful of factors or a base-unit exponent beyond ±4, and the caps keep
/// the exponent arithmetic far from i8 overflow.
pub const MAX_TEXT_LEN: usize = 200;
pub const MAX_UNIT_FACTORS: usize = 8;
pub const MAX_EXPONENT: i8 = 8;

const MASS: Dims = [2, 0, 0, 0, 0];
const LENGTH: Dims = [0, 2, 0, 0, 0];
const TIME: Dims = [0, 0, 2, 0, 0];
const ANGLE: Dims = [0, 0, 0, 2, 0];
const NONE: Dims = [0, 0, 0, 0, 0];

/// What a key holds; decides the dimension a value must have and its SI form.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Angle,
    Length,
    AngularRate,
    Frequency,
    Time,
    Dimensionless,
    /// Drift per g: stored as rad/s of drift at 1 g.
    DriftPerG,
    /// Drift per g²: stored as rad/s of drift at 1 g².
    DriftPerG2,
    AngularMomentum,
    MomentOfInertia,
    Mass,
    /// Anisoelastic compliance η = 1/K_r − 1/K_z, m/N.
    Compliance,
    /// Loop gain K, s⁻¹.
    LoopGain,
    /// A rate noise's one-sided amplitude spectral density, rad/s/√Hz.
    RateDensity,
    /// An angle random walk, rad/√s (IEEE Std 952's N).
    AngleRandomWalk,
}

impl Kind {
    fn dims(self) -> Dims {
        match self {
            Kind::Angle => ANGLE,
            Kind::Length => LENGTH,
            Kind::AngularRate => [0, 0, -2, 2, 0],
            Kind::Frequency => [0, 0, -2, 0, 2],
            Kind::Time => TIME,
            Kind::Dimensionless => NONE,
            Kind::DriftPerG => [0, -2, 2, 2, 0],
            Kind::DriftPerG2 => [0, -4, 6, 2, 0],
            Kind::AngularMomentum => [2, 4, -2, 0, 0],
            Kind::MomentOfInertia => [2, 4, 0, 0, 0],
            Kind::Mass => MASS,
            Kind::Compliance => [-2, 0, 4, 0, 0],
            Kind::LoopGain => [0, 0, -2, 0, 0],
            Kind::RateDensity => [0, 0, -1, 2, -1],
            Kind::AngleRandomWalk => [0, 0, -1, 2, 0],
        }
    }

    /// Factor from the parsed SI-base value to the stored SI value.
    fn stored_factor(self) -> f64 {
        match self {
            Kind::DriftPerG => STANDARD_GRAVITY,
            Kind::DriftPerG2 => STANDARD_GRAVITY * STANDARD_GRAVITY,
            _ => 1.0,
        }
    }

    /// Units a user can write for this kind, for error messages.
    pub fn accepted(self) -> &'static str {
        match self {
            Kind::Angle => "rad, mrad, urad, deg, arcmin, arcsec",
            Kind::Length => "m, cm, mm, um, nm",
            Kind::AngularRate => "rad/s, deg/s, deg/h",
            Kind::Frequency => "Hz, kHz, mHz",
            Kind::Time => "s, ms, us, ns, min, h",
            Kind::Dimensionless => "a plain number, %, ppm",
            Kind::DriftPerG => "deg/h/g, deg/s/g, rad/s/g",
            Kind::DriftPerG2 => "deg/h/g^2, rad/s/g^2",
            Kind::AngularMomentum => "N*m*s, cN*cm*s, g*cm^2/s",
            Kind::MomentOfInertia => "kg*m^2, g*cm^2, cN*cm*s^2",
            Kind::Mass => "kg, g",
            Kind::Compliance => "m/N, um/N",
            Kind::LoopGain => "1/s",
            Kind::RateDensity => "deg/s/sqrt(Hz), deg/h/sqrt(Hz), rad/s/sqrt(Hz)",
            Kind::AngleRandomWalk => "deg/sqrt(h), deg/sqrt(s), rad/sqrt(s)",
        }
    }

    /// The SI unit a stored value is in, for output columns and messages.
    pub fn si_unit(self) -> &'static str {
        match self {
            Kind::Angle => "rad",
            Kind::Length => "m",
            Kind::AngularRate => "rad/s",
            Kind::Frequency => "Hz",
            Kind::Time => "s",
            Kind::Dimensionless => "1",
            Kind::DriftPerG => "rad/s/g",
            Kind::DriftPerG2 => "rad/s/g^2",
            Kind::AngularMomentum => "N*m*s",
            Kind::MomentOfInertia => "kg*m^2",
            Kind::Mass => "kg",
            Kind::Compliance => "m/N",
            Kind::LoopGain => "1/s",
            Kind::RateDensity => "rad/s/sqrt(Hz)",
            Kind::AngleRandomWalk => "rad/sqrt(s)",
        }
    }
}

/// A parsed quantity: its SI value and the number and unit as written.
#[derive(Debug, Clone, PartialEq)]
pub struct Quantity {
    pub si: f64,
    pub number: f64,
    pub unit: String,
}

/// A number as messages and labels print it: plain for everyday magnitudes
/// (1e-3 to 1e6), scientific beyond (`{}` of an f64 would print 1e-300 as 300
/// digits). The one formatter for every number gyrotol echoes back to the user.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Compact(pub f64);

impl fmt::Display for Compact {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let x = self.0;
        if x == 0.0 || !x.is_finite() || (1e-3..1e6).contains(&x.abs()) {
            write!(f, "{x}")
        } else {
            write!(f, "{x:e}")
        }
    }
}

/// `x` rounded to `digits` significant digits (zero, NaN and ∞ as they are).
fn significant(x: f64, digits: usize) -> f64 {
    if x.is_finite() && x != 0.0 {
        format!("{x:.*e}", digits - 1).parse().unwrap_or(x)
    } else {
        x
    }
}

/// `x` to 12 significant digits: a value derived from an input through unit
/// conversions, without their float noise (0.25 °/s back from rad/s reads
/// 0.25, not 0.25000000000000006), for files.
pub fn without_noise(x: f64) -> f64 {
    significant(x, 12)
}

/// A derived value for people: `Compact` of `x` rounded to 6 significant
/// digits, so that 3 °/h through a unit conversion reads 3, not 3.0000000000000004.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rounded(pub f64);

impl fmt::Display for Rounded {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        Compact(significant(self.0, 6)).fmt(f)
    }
}

// Numbers as a person writes them: no float noise (16.9, not
// 16.900000000000002), no exponent where plain digits read well (0.1, not
// 1e-1), a chosen number of significant figures where precision would be false.

/// `v [lo, hi]` to at least `digits` significant figures, and more where
/// fewer would print two different values alike or a value short of 1 as 1
/// (a probability of 0.999996 is not certain): `1 [0.999996, 1]`, not `1 [1, 1]`.
pub fn interval(v: f64, lo: f64, hi: f64, digits: usize) -> String {
    let values = [v, lo, hi];
    let mut d = digits.clamp(1, 17);
    let texts = loop {
        let texts = values.map(|x| sig(x, d));
        let alike =
            (0..3).any(|i| (i + 1..3).any(|j| values[i] != values[j] && texts[i] == texts[j]));
        let rounded_up = values.iter().zip(&texts).any(|(&x, t)| x < 1.0 && t == "1");
        if d >= 17 || !(alike || rounded_up) {
            break texts;
        }
        d += 1;
    };
    format!("{} [{}, {}]", texts[0], texts[1], texts[2])
}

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

/// The label of the p-quantile: "p99.73" for 0.9973.
pub fn percentile(p: f64) -> String {
    format!("p{}", sig(100.0 * p, 4))
}

/// "1 value", "3 values".
pub fn count(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

/// `Compact(x).to_string()`.
/// A duration in seconds for people: seconds, minutes or hours.
pub fn duration(seconds: f64) -> String {
    if seconds < 120.0 {
        format!("{} s", sig(seconds, 3))
    } else if seconds < 7200.0 {
        format!("{} min", sig(seconds / 60.0, 3))
    } else {
        format!("{} h", sig(seconds / 3600.0, 3))
    }
}

pub fn compact(x: f64) -> String {
    Compact(x).to_string()
}

/// A value as written, compacted where it is a plain number printed in full
/// (`100000000000000000000`, `0.000…01`): other text is kept as it is.
pub fn compact_text(text: &str) -> String {
    match text.trim().parse::<f64>() {
        Ok(x) if text.len() > 24 && !text.contains(['e', 'E']) => compact(x),
        _ => text.to_string(),
    }
}

/// Why a quantity was refused; the caller adds the file and key.
#[derive(Debug, Clone, PartialEq)]
pub struct UnitError {
    pub reason: String,
    pub accepted: &'static str,
}

impl fmt::Display for UnitError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} (accepted units: {})", self.reason, self.accepted)
    }
}

/// k where `x` is the float 10^k (the unit factors are written as literals).
fn power_of_ten(x: f64) -> Option<i32> {
    let k = x.log10().round() as i32;
    (x > 0.0 && format!("1e{k}").parse::<f64>() == Ok(x)).then_some(k)
}

/// The number `digits` (as `number_prefix_len` takes it) times 10^k, parsed
/// as one decimal, so correctly rounded.
fn shifted(digits: &str, k: i32) -> Option<f64> {
    let (mantissa, exponent) = match digits.find(['e', 'E']) {
        Some(at) => (&digits[..at], digits[at + 1..].parse::<i32>().ok()?),
        None => (digits, 0),
    };
    format!("{mantissa}e{}", exponent.checked_add(k)?)
        .parse()
        .ok()
}

/// Parse `text` as a quantity of `kind`.
pub fn parse(text: &str, kind: Kind) -> Result<Quantity, UnitError> {
    let fail = |reason: String| UnitError {
        reason,
        accepted: kind.accepted(),
    };
    if text.chars().count() > MAX_TEXT_LEN {
        return Err(fail(format!(
            "the quantity is {} characters long; at most {MAX_TEXT_LEN} are accepted",
            text.chars().count()
        )));
    }
    let trimmed = text.trim();
    let split = number_prefix_len(trimmed);
    if split == 0 {
        return Err(fail(format!("`{text}` does not start with a number")));
    }
    let number: f64 = trimmed[..split]
        .parse()
        .map_err(|_| fail(format!("`{}` is not a number", &trimmed[..split])))?;
    if !number.is_finite() {
        return Err(fail(format!("`{text}` is not a finite number")));
    }
    let unit: String = trimmed[split..]
        .chars()
        .filter(|c| !c.is_whitespace())
        .map(|c| if c == '·' || c == '⋅' { '*' } else { c })
        .collect();
    if unit.is_empty() {
        if kind.dims() == NONE || number == 0.0 {
            return Ok(Quantity {
                si: number,
                number,
                unit,
            });
        }
        return Err(fail(format!("`{text}` needs a unit")));
    }
    let (factor, dims) = parse_unit(&unit).map_err(|reason| fail(format!("`{text}`: {reason}")))?;
    if dims != kind.dims() {
        return Err(fail(format!(
            "`{text}`: unit `{unit}` has the wrong dimension here"
        )));
    }
    let scale = factor * kind.stored_factor();
    // A unit that is a power of ten (kHz, mm, %) gives the decimal written,
    // its exponent shifted: "2.01 kHz" is 2010 (2.01 × 1000 is
    // 2009.9999999999998), "99.73 %" 0.9973, "3 nm" 3e-9, at every magnitude
    // and number of digits, so that a band edge and a grid point written
    // alike in any such unit are one float.
    let si = match power_of_ten(scale) {
        Some(k) => shifted(&trimmed[..split], k).unwrap_or(number * scale),
        None => number * scale,
    };
    if !si.is_finite() {
        return Err(fail(format!("`{text}` overflows a 64-bit float")));
    }
    Ok(Quantity { si, number, unit })
}

/// Length of the leading decimal number (sign, digits, point, exponent).
fn number_prefix_len(s: &str) -> usize {
    let b = s.as_bytes();
    let mut i = 0;
    if i < b.len() && (b[i] == b'+' || b[i] == b'-') {
        i += 1;
    }
    let mantissa_start = i;
    while i < b.len() && (b[i].is_ascii_digit() || b[i] == b'.') {
        i += 1;
    }
    if i == mantissa_start {
        return 0;
    }
    // An exponent only if digits follow, so that "5e" is not eaten from "5em".
    if i < b.len() && (b[i] == b'e' || b[i] == b'E') {
        let mut j = i + 1;
        if j < b.len() && (b[j] == b'+' || b[j] == b'-') {
            j += 1;
        }
        let digits = j;
        while j < b.len() && b[j].is_ascii_digit() {
            j += 1;
        }
        if j > digits {
            i = j;
        }
    }
    i
}

fn parse_unit(unit: &str) -> Result<(f64, Dims), String> {
    let mut factor = 1.0;
    let mut dims = NONE;
    let mut in_denominator = false;
    let mut rest = unit;
    // A leading "/" as in "/s" means "1/s".
    if let Some(r) = rest.strip_prefix('/') {
        in_denominator = true;
        rest = r;
    }
    let mut factors = 0;
    loop {
        factors += 1;
        if factors > MAX_UNIT_FACTORS {
            return Err(format!(
                "unit `{unit}` has more than {MAX_UNIT_FACTORS} factors"
            ));
        }
        let end = rest.find(['*', '/']).unwrap_or(rest.len());
        let token = &rest[..end];
        if token.is_empty() {
            return Err(format!("empty factor in unit `{unit}`"));
        }
        let (name, power) = split_power(token)?;
        let (atom_factor, atom_dims) = match root_of(name) {
            // √ of one atom: half its powers (Dims are doubled, so even ones halve).
            Some(inner) => {
                let (f, d) =
                    atom(inner, in_denominator).ok_or_else(|| format!("unknown unit `{inner}`"))?;
                (f.sqrt(), d.map(|e| e / 2))
            }
            None => atom(name, in_denominator).ok_or_else(|| format!("unknown unit `{name}`"))?,
        };
        let signed = if in_denominator { -power } else { power };
        factor *= atom_factor.powi(signed);
        for (d, a) in dims.iter_mut().zip(atom_dims) {
            // |power| ≤ 4 and |a| ≤ 2: the product fits; the sum is capped below.
            *d = d
                .checked_add(a * signed as i8)
                .filter(|e| e.abs() <= 2 * MAX_EXPONENT)
                .ok_or_else(|| {
                    format!("unit `{unit}` has a base-unit exponent beyond ±{MAX_EXPONENT}")
                })?;
        }
        if end == rest.len() {
            break;
        }
        in_denominator = &rest[end..end + 1] == "/";
        rest = &rest[end + 1..];
    }
    Ok((factor, dims))
}

/// The atom under a square root: `sqrt(Hz)`, `√Hz` or `rtHz`.
fn root_of(name: &str) -> Option<&str> {
    name.strip_prefix("sqrt(")
        .and_then(|r| r.strip_suffix(')'))
        .or_else(|| name.strip_prefix('√'))
        .or_else(|| name.strip_prefix("rt"))
}

fn split_power(token: &str) -> Result<(&str, i32), String> {
    if let Some((name, p)) = token.split_once('^') {
        let power: i32 = p
            .parse()
            .map_err(|_| format!("bad power `{p}` in `{token}`"))?;
        if !(-4..=4).contains(&power) || power == 0 {
            return Err(format!("power `{p}` out of range in `{token}`"));
        }
        return Ok((name, power));
    }
    // "s2", "g2": a trailing digit is a power, but "1" alone is the number one.
    let bytes = token.as_bytes();
    if bytes.len() > 1 && bytes[bytes.len() - 1].is_ascii_digit() && token != "1" {
        let digit = (bytes[bytes.len() - 1] - b'0') as i32;
        if (2..=4).contains(&digit) {
            return Ok((&token[..token.len() - 1], digit));
        }
    }
    Ok((token, 1))
}

fn atom(name: &str, in_denominator: bool) -> Option<(f64, Dims)> {
    use std::f64::consts::PI;
    let deg = PI / 180.0;
    let newton = [2, 2, -4, 0, 0];
    Some(match name {
        "1" => (1.0, NONE),
        "%" => (1e-2, NONE),
        "ppm" => (1e-6, NONE),
        "kg" => (1.0, MASS),
        // Gravity in a denominator ("deg/h/g"), a gram in a numerator ("30 g").
        "g" if in_denominator => (STANDARD_GRAVITY, [0, 2, -4, 0, 0]),
        "g" => (1e-3, MASS),
        "km" => (1e3, LENGTH),
        "m" => (1.0, LENGTH),
        "cm" => (1e-2, LENGTH),
        "mm" => (1e-3, LENGTH),
        "um" | "µm" | "μm" => (1e-6, LENGTH),
        "nm" => (1e-9, LENGTH),
        "s" => (1.0, TIME),
        "ms" => (1e-3, TIME),
        "us" | "µs" | "μs" => (1e-6, TIME),
        "ns" => (1e-9, TIME),
        "min" => (60.0, TIME),
        "h" | "hr" => (3600.0, TIME),
        "N" => (1.0, newton),
        "cN" => (1e-2, newton),
        "mN" => (1e-3, newton),
        "rad" => (1.0, ANGLE),
        "mrad" => (1e-3, ANGLE),
        "urad" | "µrad" | "μrad" => (1e-6, ANGLE),
        "deg" | "°" => (deg, ANGLE),
        "arcmin" | "′" | "'" => (deg / 60.0, ANGLE),
        "arcsec" | "″" | "\"" => (deg / 3600.0, ANGLE),
        "Hz" => (1.0, [0, 0, -2, 0, 2]),
        "kHz" => (1e3, [0, 0, -2, 0, 2]),
        "mHz" => (1e-3, [0, 0, -2, 0, 2]),
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_derived_value_loses_its_conversion_noise_only() {
        // 3 °/s through ÷ 50 °/s × 50 °/s, and 0.25 °/s through rad/s.
        assert_eq!(without_noise(3.0000000000000004), 3.0);
        assert_eq!(without_noise(0.25f64.to_radians().to_degrees()), 0.25);
        // Twelve significant digits stay; zero, NaN and ∞ pass through.
        assert_eq!(without_noise(0.123456789012), 0.123456789012);
        assert_eq!(without_noise(-1.5e-300), -1.5e-300);
        assert_eq!(without_noise(0.0), 0.0);
        assert!(without_noise(f64::NAN).is_nan());
        assert_eq!(without_noise(f64::INFINITY), f64::INFINITY);
    }

    #[test]
    fn an_interval_shows_the_digits_it_needs() {
        assert_eq!(interval(1.0, 0.9999962, 1.0, 5), "1 [0.999996, 1]");
        assert_eq!(
            interval(0.93985, 0.93939, 0.94032, 5),
            "0.93985 [0.93939, 0.94032]"
        );
        // Two figures would print 0.12 [0.12, 0.12].
        assert_eq!(
            interval(0.119648, 0.119018, 0.12028, 2),
            "0.1196 [0.119, 0.1203]"
        );
        assert_eq!(interval(0.5, 0.5, 0.5, 3), "0.5 [0.5, 0.5]");
    }

    #[test]
    fn numbers_are_echoed_compactly() {
        assert_eq!(compact(1e-300), "1e-300");
        assert_eq!(compact(1e20), "1e20");
        assert_eq!(compact(0.05), "0.05");
        assert_eq!(compact(-5.0), "-5");
        assert_eq!(compact(0.0), "0");
        assert_eq!(compact_text(&format!("{}", 1e-100)), "1e-100");
        assert_eq!(compact_text("123456789012345"), "123456789012345");
        assert_eq!(compact_text("\"5 deg\""), "\"5 deg\"");
    }

    fn si(text: &str, kind: Kind) -> f64 {
        parse(text, kind).unwrap().si
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * b.abs().max(1e-300)
    }

    /// A power-of-ten unit gives the f64 nearest the decimal written (the
    /// literal's float); other units keep the product.
    #[test]
    fn decimal_units_give_the_decimal_written() {
        assert_eq!(si("2.01 kHz", Kind::Frequency), 2010.0);
        assert_eq!(si("1.3 mHz", Kind::Frequency), 0.0013);
        assert_eq!(si("0.37 um", Kind::Length), 3.7e-7);
        assert_eq!(si("5 nm", Kind::Length), 5e-9);
        assert_eq!(si("99.73 %", Kind::Dimensionless), 0.9973);
        assert_eq!(si("9.973e1 %", Kind::Dimensionless), 0.9973);
        assert_eq!(si("0.1 Hz", Kind::Frequency), 0.1);
        let arcmin = std::f64::consts::PI / 180.0 / 60.0;
        assert_eq!(si("10 arcmin", Kind::Angle), 10.0 * arcmin);
        assert_eq!(si("3 nm", Kind::Length), 3e-9);
        assert_eq!(si("-2.5E1 mm", Kind::Length), -0.025);
        assert_eq!(
            si("2.0100000000000002 kHz", Kind::Frequency),
            2010.0000000000002
        );
        assert_eq!(
            si("99.99999999999999 %", Kind::Dimensionless),
            0.9999999999999999
        );
        for k in -30..=30 {
            assert_eq!(
                power_of_ten(format!("1e{k}").parse().unwrap()),
                Some(k),
                "10^{k}"
            );
        }
        assert_eq!(power_of_ten(std::f64::consts::PI / 180.0), None);
    }

    #[test]
    fn angles() {
        let deg = std::f64::consts::PI / 180.0;
        assert!(close(si("5 deg", Kind::Angle), 5.0 * deg));
        assert!(close(si("5deg", Kind::Angle), 5.0 * deg));
        assert!(close(si("10 arcmin", Kind::Angle), 10.0 * deg / 60.0));
        assert!(close(si("10′", Kind::Angle), 10.0 * deg / 60.0));
        assert!(close(si("30 arcsec", Kind::Angle), 30.0 * deg / 3600.0));
        assert!(close(si("2 mrad", Kind::Angle), 2e-3));
        assert!(close(si("-1.5e-3 rad", Kind::Angle), -1.5e-3));
    }

    #[test]
    fn lengths_and_rates() {
        assert!(close(si("1 cm", Kind::Length), 0.01));
        assert!(close(si("10 mm", Kind::Length), 0.01));
        assert!(close(si("0.37 um", Kind::Length), 0.37e-6));
        assert!(close(
            si("50 deg/s", Kind::AngularRate),
            50.0f64.to_radians()
        ));
        assert!(close(si("55.2 Hz", Kind::Frequency), 55.2));
        assert!(close(si("1 ms", Kind::Time), 1e-3));
        assert!(close(si("219 1/s", Kind::LoopGain), 219.0));
        assert!(close(si("219 /s", Kind::LoopGain), 219.0));
    }

    #[test]
    fn drift_sensitivities_are_rad_per_s_at_one_g() {
        let deg_h = std::f64::consts::PI / 180.0 / 3600.0;
        assert!(close(si("15 deg/h/g", Kind::DriftPerG), 15.0 * deg_h));
        assert!(close(si("2 deg/h/g^2", Kind::DriftPerG2), 2.0 * deg_h));
        assert!(close(si("2 °/h/g2", Kind::DriftPerG2), 2.0 * deg_h));
    }

    #[test]
    fn gyro_constants() {
        assert!(close(si("15 cN*cm*s", Kind::AngularMomentum), 1.5e-3));
        assert!(close(si("0.014 cN*cm*s^2", Kind::MomentOfInertia), 1.4e-6));
        assert!(close(si("30 g", Kind::Mass), 0.03));
        assert!(close(si("1 um/N", Kind::Compliance), 1e-6));
    }

    #[test]
    fn refusals_name_accepted_units() {
        let e = parse("5 m", Kind::Angle).unwrap_err();
        assert!(e.to_string().contains("wrong dimension"), "{e}");
        assert!(e.to_string().contains("arcmin"), "{e}");
        let e = parse("5 furlong", Kind::Length).unwrap_err();
        assert!(e.to_string().contains("unknown unit `furlong`"), "{e}");
        assert!(parse("5", Kind::Angle).is_err());
        assert!(parse("deg", Kind::Angle).is_err());
        assert!(parse("0", Kind::Angle).is_ok());
        assert!(close(si("0.1 %", Kind::Dimensionless), 1e-3));
        assert!(parse("219 Hz", Kind::LoopGain).is_err());
    }

    #[test]
    fn absurd_units_are_refused_not_wrapped() {
        // 64 factors of s^4 wrapped the i8 time exponent to 0 (256 ≡ 0).
        let long = format!("5 {}", ["s^4"; 64].join("*"));
        let e = parse(&long, Kind::Dimensionless).unwrap_err();
        assert!(e.to_string().contains("at most 200"), "{e}");
        let many = format!("5 {}", ["s"; 9].join("*"));
        let e = parse(&many, Kind::Dimensionless).unwrap_err();
        assert!(e.to_string().contains("more than 8 factors"), "{e}");
        let e = parse("5 s^4*s^4*s^4/m", Kind::Dimensionless).unwrap_err();
        assert!(e.to_string().contains("exponent beyond ±8"), "{e}");
        let e = parse("1e300 km*km", Kind::Length).unwrap_err();
        assert!(e.to_string().contains("wrong dimension"), "{e}");
        let e = parse("1e306 km", Kind::Length).unwrap_err();
        assert!(e.to_string().contains("overflows"), "{e}");
        // Eight factors and exponent 8 are still fine.
        assert!(close(si("1 s^4*s^4/s^4/s^4", Kind::Dimensionless), 1.0));
    }

    #[test]
    fn noise_densities_take_a_square_root() {
        let deg = std::f64::consts::PI / 180.0;
        assert!(close(
            si("0.005 deg/s/sqrt(Hz)", Kind::RateDensity),
            0.005 * deg
        ));
        assert!(close(si("0.005 deg/s/√Hz", Kind::RateDensity), 0.005 * deg));
        assert!(close(
            si("18 deg/h/rtHz", Kind::RateDensity),
            18.0 * deg / 3600.0
        ));
        // deg/√h: deg ÷ √3600 s.
        assert!(close(
            si("0.1 deg/sqrt(h)", Kind::AngleRandomWalk),
            0.1 * deg / 60.0
        ));
        assert!(close(si("2 rad/sqrt(s)", Kind::AngleRandomWalk), 2.0));
        // A density is per √Hz, an angle random walk per √time: not the same key.
        let e = parse("0.1 deg/sqrt(h)", Kind::RateDensity).unwrap_err();
        assert!(e.to_string().contains("wrong dimension"), "{e}");
        let e = parse("0.005 deg/s", Kind::RateDensity).unwrap_err();
        assert!(e.to_string().contains("wrong dimension"), "{e}");
        assert!(parse("1 deg/sqrt(furlong)", Kind::AngleRandomWalk).is_err());
    }
}

#[cfg(test)]
mod number_tests {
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
        assert_eq!(duration(42.0), "42 s");
        assert_eq!(duration(150.0), "2.5 min");
        assert_eq!(duration(9000.0), "2.5 h");
    }
}
