//! Normal {mean, sd}, with the standard normal quantile (Wichura's AS 241,
//! PPND16, relative accuracy about 1e-16) and CDF (series and continued fraction).

use super::{finite, DistributionError};
use crate::sampling::unit_draw::UnitDraw;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Normal {
    mean: f64,
    sd: f64,
}

impl Normal {
    pub fn new(mean: f64, sd: f64) -> Result<Self, DistributionError> {
        let (mean, sd) = (finite("mean", mean)?, finite("sd", sd)?);
        if sd < 0.0 {
            return Err(DistributionError::Negative("sd"));
        }
        Ok(Normal { mean, sd })
    }

    /// 3σ = tol about a nominal value.
    pub fn tolerance(nominal: f64, tol: f64) -> Result<Self, DistributionError> {
        if tol < 0.0 {
            return Err(DistributionError::Negative("tol"));
        }
        Normal::new(nominal, tol / 3.0)
    }

    pub fn quantile(&self, u: &UnitDraw) -> f64 {
        self.mean + self.sd * standard_quantile(0.5 * u.centered, u.lower, u.upper)
    }

    pub fn mean(&self) -> f64 {
        self.mean
    }

    pub fn sd(&self) -> f64 {
        self.sd
    }

    pub fn scaled(&self, lambda: f64) -> Self {
        Normal {
            mean: self.mean,
            sd: self.sd * lambda,
        }
    }
}

/// Φ⁻¹(p) for a plain probability.
pub fn inverse_cdf(p: f64) -> f64 {
    standard_quantile(p - 0.5, p, 1.0 - p)
}

/// Φ⁻¹ from q = p − ½ (accurate near the centre), p and 1 − p (each accurate
/// when small): AS 241's central rational in q, its tail rationals in √(−ln p).
pub fn standard_quantile(q: f64, lower: f64, upper: f64) -> f64 {
    if q.abs() <= 0.425 {
        let r = 0.180625 - q * q;
        return q * rational(&CENTRAL_NUM, &CENTRAL_DEN, r);
    }
    let tail = if q < 0.0 { lower } else { upper };
    if tail <= 0.0 {
        return if q < 0.0 {
            f64::NEG_INFINITY
        } else {
            f64::INFINITY
        };
    }
    let r = (-tail.ln()).sqrt();
    let z = if r <= 5.0 {
        rational(&NEAR_NUM, &NEAR_DEN, r - 1.6)
    } else {
        rational(&FAR_NUM, &FAR_DEN, r - 5.0)
    };
    if q < 0.0 {
        -z
    } else {
        z
    }
}

fn rational(num: &[f64; 8], den: &[f64; 8], x: f64) -> f64 {
    let poly = |c: &[f64; 8]| c.iter().rev().fold(0.0, |acc, &k| acc * x + k);
    poly(num) / poly(den)
}

/// AS 241 (PPND16) coefficients, ascending powers, as published.
#[allow(clippy::excessive_precision)]
pub const CENTRAL_NUM: [f64; 8] = [
    3.387_132_872_796_366_608,
    1.331_416_678_917_843_774_5e2,
    1.971_590_950_306_551_442_7e3,
    1.373_169_376_550_946_112_5e4,
    4.592_195_393_154_987_145_7e4,
    6.726_577_092_700_870_085_3e4,
    3.343_057_558_358_812_810_5e4,
    2.509_080_928_730_122_672_7e3,
];
#[allow(clippy::excessive_precision)]
pub const CENTRAL_DEN: [f64; 8] = [
    1.0,
    4.231_333_070_160_091_125_2e1,
    6.871_870_074_920_579_083e2,
    5.394_196_021_424_751_107_7e3,
    2.121_379_430_158_659_586_7e4,
    3.930_789_580_009_271_061e4,
    2.872_908_573_572_194_267_4e4,
    5.226_495_278_852_854_561e3,
];
#[allow(clippy::excessive_precision)]
pub const NEAR_NUM: [f64; 8] = [
    1.423_437_110_749_683_577_34,
    4.630_337_846_156_545_295_9,
    5.769_497_221_460_691_405_5,
    3.647_848_324_763_204_605_04,
    1.270_458_252_452_368_382_58,
    2.417_807_251_774_506_117_7e-1,
    2.272_384_498_926_918_458_33e-2,
    7.745_450_142_783_414_076_4e-4,
];
#[allow(clippy::excessive_precision)]
pub const NEAR_DEN: [f64; 8] = [
    1.0,
    2.053_191_626_637_758_821_87,
    1.676_384_830_183_803_849_4,
    6.897_673_349_851_000_045_5e-1,
    1.481_039_764_274_800_745_9e-1,
    1.519_866_656_361_645_719_66e-2,
    5.475_938_084_995_344_946e-4,
    1.050_750_071_644_416_843_24e-9,
];
#[allow(clippy::excessive_precision)]
pub const FAR_NUM: [f64; 8] = [
    6.657_904_643_501_103_777_2,
    5.463_784_911_164_114_369_9,
    1.784_826_539_917_291_335_8,
    2.965_605_718_285_048_912_3e-1,
    2.653_218_952_657_612_309_3e-2,
    1.242_660_947_388_078_438_6e-3,
    2.711_555_568_743_487_578_15e-5,
    2.010_334_399_292_288_132_65e-7,
];
#[allow(clippy::excessive_precision)]
pub const FAR_DEN: [f64; 8] = [
    1.0,
    5.998_322_065_558_879_376_9e-1,
    1.369_298_809_227_358_053_1e-1,
    1.487_536_129_085_061_485_25e-2,
    7.868_691_311_456_132_591e-4,
    1.846_318_317_510_054_681_8e-5,
    1.421_511_758_316_445_888_7e-7,
    2.044_263_103_389_939_785_64e-15,
];

/// Φ(x), the standard normal CDF, accurate in the lower tail.
pub fn cdf(x: f64) -> f64 {
    0.5 * erfc(-x / std::f64::consts::SQRT_2)
}

/// 1 − Φ(x), accurate in the upper tail.
pub fn survival(x: f64) -> f64 {
    0.5 * erfc(x / std::f64::consts::SQRT_2)
}

/// erfc(x): 1 − erf by its all-positive series for x < 1, the continued
/// fraction (modified Lentz) for x ≥ 1, and 2 − erfc(−x) for x < 0.
pub fn erfc(x: f64) -> f64 {
    if x < 0.0 {
        return 2.0 - erfc(-x);
    }
    if x < 1.0 {
        // erf x = 2/√π e^{−x²} Σ 2ⁿ x^{2n+1} / (1·3·…·(2n+1))
        let mut term = x;
        let mut sum = x;
        let x2 = x * x;
        let mut n = 0.0;
        while term > 1e-17 * sum {
            n += 1.0;
            term *= 2.0 * x2 / (2.0 * n + 1.0);
            sum += term;
        }
        return 1.0 - std::f64::consts::FRAC_2_SQRT_PI * (-x2).exp() * sum;
    }
    if x > 27.3 {
        return 0.0;
    }
    // erfc x = e^{−x²}/√π · 1/(x + (1/2)/(x + 1/(x + (3/2)/(x + …))))
    let tiny = 1e-300;
    let mut f = x;
    let mut c = f;
    let mut d = 0.0;
    for n in 1..500 {
        let a = 0.5 * n as f64;
        d = x + a * d;
        if d.abs() < tiny {
            d = tiny;
        }
        c = x + a / c;
        if c.abs() < tiny {
            c = tiny;
        }
        d = 1.0 / d;
        let delta = c * d;
        f *= delta;
        if (delta - 1.0).abs() < 1e-16 {
            break;
        }
    }
    (-x * x).exp() / (std::f64::consts::PI.sqrt() * f)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_erfc_values() {
        for (x, e) in [
            (0.5, 0.479_500_122_186_953_5),
            (1.0, 0.157_299_207_050_285_13),
            (2.0, 0.004_677_734_981_047_266),
            (5.0, 1.537_459_794_428_034_8e-12),
        ] {
            assert!(((erfc(x) - e) / e).abs() < 1e-14, "erfc({x}) = {}", erfc(x));
        }
        assert!((cdf(-3.0) - 0.001_349_898_031_630_094_6).abs() < 1e-17);
    }

    #[test]
    fn refuses_negative_sd() {
        assert_eq!(
            Normal::new(0.0, -1.0),
            Err(DistributionError::Negative("sd"))
        );
        assert!(Normal::new(f64::NAN, 1.0).is_err());
    }
}
