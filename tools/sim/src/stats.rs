//! Small statistics for comparing the SELF and GUIDE conditions (paper §5,
//! Table 2): sample summaries, Welch's unequal-variance t-test and the
//! Student t distribution function it needs.
//!
//! Everything is computed here, without a statistics dependency: the t
//! distribution function goes through the regularized incomplete beta
//! function (Lentz's continued fraction, as in Numerical Recipes' `betacf`)
//! and a Lanczos `ln Γ`.
//!
//! # Examples
//! ```
//! use sge_sim::stats::{student_t_cdf, summarize, welch_t};
//!
//! let s = summarize(&[1.0, 2.0, 3.0]);
//! assert_eq!((s.n, s.mean, s.sd), (3, 2.0, 1.0));
//!
//! assert!((student_t_cdf(0.0, 7.0) - 0.5).abs() < 1e-15);
//!
//! let self_ = [12.0, 9.0, 15.0, 7.0, 11.0];
//! let guide = [3.0, 5.0, 2.0, 4.0];
//! let test = welch_t(&self_, &guide).unwrap();
//! assert!(test.t > 0.0);
//! assert!(test.p_one_sided(true) < 0.05); // SELF greater, as expected
//! assert!(test.p_one_sided(false) > 0.95);
//! ```

use serde::{Deserialize, Serialize};

/// Sample size, mean and sample standard deviation of one sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Number of values.
    pub n: usize,
    /// Arithmetic mean; NaN for an empty sample.
    pub mean: f64,
    /// Sample standard deviation (divisor n − 1); 0 when n < 2.
    pub sd: f64,
}

/// Summarizes a sample: size, mean and sample standard deviation (n − 1).
///
/// An empty sample has mean NaN and sd 0; a single value has sd 0. NaN
/// inputs are not filtered: they propagate into the mean and the sd, so
/// callers filter them first if they mean "missing".
pub fn summarize(xs: &[f64]) -> Summary {
    let n = xs.len();
    if n == 0 {
        return Summary {
            n,
            mean: f64::NAN,
            sd: 0.0,
        };
    }
    let mean = xs.iter().sum::<f64>() / n as f64;
    let sd = if n < 2 {
        0.0
    } else {
        let ss: f64 = xs.iter().map(|x| (x - mean) * (x - mean)).sum();
        (ss / (n - 1) as f64).sqrt()
    };
    Summary { n, mean, sd }
}

/// The result of a two-sample t-test of sample `a` against sample `b`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WelchT {
    /// The t statistic, positive when `a`'s mean is the greater.
    pub t: f64,
    /// Degrees of freedom (Welch–Satterthwaite; may be fractional).
    pub df: f64,
    /// Two-sided p-value, P(|T| ≥ |t|).
    pub p_two_sided: f64,
}

impl WelchT {
    /// Builds the test result for a given statistic and degrees of freedom,
    /// e.g. to read a published "t(19) = 2.11".
    pub fn from_t_df(t: f64, df: f64) -> WelchT {
        let p_two_sided = if t.is_nan() {
            f64::NAN
        } else {
            (2.0 * student_t_cdf(-t.abs(), df)).min(1.0)
        };
        WelchT { t, df, p_two_sided }
    }

    /// One-sided p-value in the expected direction: the probability of a t
    /// at least this large in that direction under the null hypothesis.
    ///
    /// With `expect_a_greater` it is P(T ≥ t), otherwise P(T ≤ t); a t in
    /// the opposite direction gives a value above 0.5.
    pub fn p_one_sided(&self, expect_a_greater: bool) -> f64 {
        if expect_a_greater {
            student_t_cdf(-self.t, self.df)
        } else {
            student_t_cdf(self.t, self.df)
        }
    }
}

/// Welch's unequal-variance t-test of `a` against `b`, with the
/// Welch–Satterthwaite degrees of freedom.
///
/// Returns `None` when either sample has fewer than 2 values. When both
/// samples have zero variance the statistic is degenerate: equal means give
/// t = 0 and p = 1, different means give t = ±∞ and p = 0; df is then
/// n_a + n_b − 2. NaN values propagate into a NaN result.
pub fn welch_t(a: &[f64], b: &[f64]) -> Option<WelchT> {
    if a.len() < 2 || b.len() < 2 {
        return None;
    }
    let sa = summarize(a);
    let sb = summarize(b);
    let va = sa.sd * sa.sd / sa.n as f64;
    let vb = sb.sd * sb.sd / sb.n as f64;
    let diff = sa.mean - sb.mean;
    if va + vb == 0.0 {
        let df = (sa.n + sb.n - 2) as f64;
        return Some(if diff == 0.0 {
            WelchT {
                t: 0.0,
                df,
                p_two_sided: 1.0,
            }
        } else {
            WelchT {
                t: f64::INFINITY.copysign(diff),
                df,
                p_two_sided: 0.0,
            }
        });
    }
    let t = diff / (va + vb).sqrt();
    let df = (va + vb).powi(2) / (va * va / (sa.n - 1) as f64 + vb * vb / (sb.n - 1) as f64);
    Some(WelchT::from_t_df(t, df))
}

/// Cohen's d of two samples with its approximate 95 % confidence interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EffectSize {
    /// `(mean_a − mean_b) / s_pooled`, `s_pooled² = ((n_a−1)s_a² + (n_b−1)s_b²) / (n_a+n_b−2)`.
    pub d: f64,
    /// Lower end of the 95 % interval, `d − 1.96·se`.
    pub lo: f64,
    /// Upper end, `d + 1.96·se`, with `se = sqrt((n_a+n_b)/(n_a·n_b) + d²/(2(n_a+n_b)))`
    /// (Hedges and Olkin's large-sample standard error).
    pub hi: f64,
}

impl EffectSize {
    /// The interval of a d from samples of sizes `na` and `nb`.
    pub fn with_interval(d: f64, na: usize, nb: usize) -> EffectSize {
        let (a, b) = (na as f64, nb as f64);
        let se = ((a + b) / (a * b) + d * d / (2.0 * (a + b))).sqrt();
        EffectSize {
            d,
            lo: d - 1.96 * se,
            hi: d + 1.96 * se,
        }
    }

    /// The same effect with its sign flipped (to state it in a given direction).
    pub fn flipped(self) -> EffectSize {
        EffectSize {
            d: -self.d,
            lo: -self.hi,
            hi: -self.lo,
        }
    }
}

/// Cohen's d of `a` against `b` (positive when `a`'s mean is the greater)
/// with its 95 % interval; `None` when a sample has fewer than 2 values or
/// both have zero variance.
pub fn cohen_d(a: &[f64], b: &[f64]) -> Option<EffectSize> {
    if a.len() < 2 || b.len() < 2 {
        return None;
    }
    let (sa, sb) = (summarize(a), summarize(b));
    let (na, nb) = (sa.n as f64, sb.n as f64);
    let pooled =
        (((na - 1.0) * sa.sd * sa.sd + (nb - 1.0) * sb.sd * sb.sd) / (na + nb - 2.0)).sqrt();
    if pooled == 0.0 || !pooled.is_finite() {
        return None;
    }
    Some(EffectSize::with_interval(
        (sa.mean - sb.mean) / pooled,
        sa.n,
        sb.n,
    ))
}

/// Above this many degrees of freedom the t distribution is replaced by the
/// standard normal (the difference is of order 1/df).
const NORMAL_DF: f64 = 1e7;

/// Cumulative distribution function of Student's t with `df` degrees of
/// freedom, P(T ≤ t).
///
/// `t = ±∞` gives 1 or 0; `df = +∞` (or beyond 10⁷) gives the standard
/// normal. A NaN `t`, or a `df` that is NaN or not positive, gives NaN.
pub fn student_t_cdf(t: f64, df: f64) -> f64 {
    if t.is_nan() || df.is_nan() || df <= 0.0 {
        return f64::NAN;
    }
    if t == f64::INFINITY {
        return 1.0;
    }
    if t == f64::NEG_INFINITY {
        return 0.0;
    }
    if t == 0.0 {
        return 0.5;
    }
    if df > NORMAL_DF {
        return normal_cdf(t);
    }
    // P(|T| ≥ |t|) = I_x(df/2, 1/2) with x = df / (df + t²).
    let t2 = t * t;
    let x = df / (df + t2);
    let one_minus_x = t2 / (df + t2);
    let tail = 0.5 * inc_beta(0.5 * df, 0.5, x, one_minus_x);
    if t > 0.0 {
        1.0 - tail
    } else {
        tail
    }
}

/// Standard normal distribution function, Φ(z) = erfc(−z/√2)/2.
fn normal_cdf(z: f64) -> f64 {
    0.5 * erfc(-z / std::f64::consts::SQRT_2)
}

/// Complementary error function via the regularized upper incomplete gamma
/// function: erfc(x) = Q(1/2, x²) for x ≥ 0.
fn erfc(x: f64) -> f64 {
    if x < 0.0 {
        2.0 - erfc(-x)
    } else {
        gamma_q(0.5, x * x)
    }
}

/// Regularized upper incomplete gamma Q(a, x) (Numerical Recipes `gammq`).
fn gamma_q(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 1.0;
    }
    let ln_prefix = -x + a * x.ln() - ln_gamma(a);
    if x < a + 1.0 {
        // Series for P(a, x).
        let mut ap = a;
        let mut del = 1.0 / a;
        let mut sum = del;
        for _ in 0..MAX_ITER {
            ap += 1.0;
            del *= x / ap;
            sum += del;
            if del.abs() < sum.abs() * EPS {
                break;
            }
        }
        1.0 - sum * ln_prefix.exp()
    } else {
        // Continued fraction for Q(a, x), modified Lentz.
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / TINY;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..MAX_ITER {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < TINY {
                d = TINY;
            }
            c = b + an / c;
            if c.abs() < TINY {
                c = TINY;
            }
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < EPS {
                break;
            }
        }
        ln_prefix.exp() * h
    }
}

/// Iteration cap of the series and continued fractions; the beta fraction
/// needs of order √max(a, b) terms, i.e. a few thousand at df = 10⁷.
const MAX_ITER: usize = 100_000;
/// Relative convergence criterion.
const EPS: f64 = 1e-15;
/// Guard against division by zero in Lentz's method.
const TINY: f64 = 1e-300;

/// Regularized incomplete beta I_x(a, b), given both `x` and `1 − x` (the
/// caller computes `1 − x` without cancellation).
fn inc_beta(a: f64, b: f64, x: f64, one_minus_x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if one_minus_x <= 0.0 {
        return 1.0;
    }
    let ln_front = ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * one_minus_x.ln();
    let front = ln_front.exp();
    if x < (a + 1.0) / (a + b + 2.0) {
        front * beta_cf(a, b, x) / a
    } else {
        1.0 - front * beta_cf(b, a, one_minus_x) / b
    }
}

/// Continued fraction of the incomplete beta function by the modified
/// Lentz method (Numerical Recipes `betacf`).
fn beta_cf(a: f64, b: f64, x: f64) -> f64 {
    let qab = a + b;
    let qap = a + 1.0;
    let qam = a - 1.0;
    let mut c = 1.0;
    let mut d = 1.0 - qab * x / qap;
    if d.abs() < TINY {
        d = TINY;
    }
    d = 1.0 / d;
    let mut h = d;
    for m in 1..MAX_ITER {
        let m = m as f64;
        let m2 = 2.0 * m;
        // Even step.
        let aa = m * (b - m) * x / ((qam + m2) * (a + m2));
        d = 1.0 + aa * d;
        if d.abs() < TINY {
            d = TINY;
        }
        c = 1.0 + aa / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        h *= d * c;
        // Odd step.
        let aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
        d = 1.0 + aa * d;
        if d.abs() < TINY {
            d = TINY;
        }
        c = 1.0 + aa / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        let del = d * c;
        h *= del;
        if (del - 1.0).abs() < EPS {
            break;
        }
    }
    h
}

/// Lanczos coefficients for g = 7, n = 9 (relative error ≈ 1e-15).
const LANCZOS: [f64; 9] = [
    0.999_999_999_999_809_9,
    676.520_368_121_885_1,
    -1_259.139_216_722_402_8,
    771.323_428_777_653_1,
    -176.615_029_162_140_6,
    12.507_343_278_686_905,
    -0.138_571_095_265_720_12,
    9.984_369_578_019_572e-6,
    1.505_632_735_149_311_6e-7,
];

/// ln Γ(x) for x > 0 by the Lanczos approximation (reflection below 1/2).
fn ln_gamma(x: f64) -> f64 {
    if x < 0.5 {
        // Γ(x) Γ(1 − x) = π / sin(πx); only reached for x in (0, 1/2).
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut sum = LANCZOS[0];
    for (i, c) in LANCZOS.iter().enumerate().skip(1) {
        sum += c / (x + i as f64);
    }
    let t = x + 7.5;
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + sum.ln()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// |got − want| ≤ tol · |want| (relative), with an absolute floor for 0.
    fn close(got: f64, want: f64, tol: f64) -> bool {
        (got - want).abs() <= tol * want.abs().max(1e-300)
    }

    #[test]
    fn summarize_basic_and_degenerate() {
        let s = summarize(&[0.5, 1.0, 1.0, 0.0, 1.5, 1.0]);
        assert_eq!(s.n, 6);
        // numpy: mean 0.8333333333333334, std(ddof=1) 0.5163977794943222
        assert!(close(s.mean, 0.833_333_333_333_333_4, 1e-12));
        assert!(close(s.sd, 0.516_397_779_494_322_2, 1e-12));
        let one = summarize(&[4.0]);
        assert_eq!((one.n, one.mean, one.sd), (1, 4.0, 0.0));
        let empty = summarize(&[]);
        assert_eq!(empty.n, 0);
        assert!(empty.mean.is_nan());
        assert_eq!(empty.sd, 0.0);
        assert!(summarize(&[1.0, f64::NAN]).mean.is_nan());
    }

    #[test]
    fn ln_gamma_known_values() {
        assert!(ln_gamma(1.0).abs() < 1e-14);
        assert!(ln_gamma(2.0).abs() < 1e-14);
        assert!(close(
            ln_gamma(0.5),
            std::f64::consts::PI.sqrt().ln(),
            1e-13
        ));
        // ln(10!) = ln Γ(11) = 15.104412573075516
        assert!(close(ln_gamma(11.0), 15.104_412_573_075_516, 1e-13));
        // ln Γ(0.1) = 2.252712651734206
        assert!(close(ln_gamma(0.1), 2.252_712_651_734_206, 1e-13));
    }

    #[test]
    fn t_cdf_known_values() {
        // References: scipy.stats.t.cdf (scipy 1.x).
        assert!(close(
            student_t_cdf(2.0, 10.0),
            0.963_305_982_614_629_9,
            1e-9
        ));
        assert!(close(
            student_t_cdf(-3.5, 2.5),
            0.026_172_773_480_160_172,
            1e-9
        ));
        assert!(close(student_t_cdf(0.3, 7.3), 0.613_729_731_910_145, 1e-9));
        assert!(close(
            student_t_cdf(5.0, 30.0),
            0.999_988_351_657_266_5,
            1e-9
        ));
        assert!(close(
            student_t_cdf(-40.0, 3.0),
            1.719_034_039_457_925_3e-5,
            1e-8
        ));
        // Cauchy: F(-1) = 1/4 exactly.
        assert!(close(student_t_cdf(-1.0, 1.0), 0.25, 1e-14));
        assert!(close(student_t_cdf(1.0, 1.0), 0.75, 1e-14));
    }

    #[test]
    fn t_cdf_symmetry_center_and_infinities() {
        for df in [0.5, 1.0, 3.0, 19.0, 1e3, 1e8, f64::INFINITY] {
            assert_eq!(student_t_cdf(0.0, df), 0.5);
            assert_eq!(student_t_cdf(f64::INFINITY, df), 1.0);
            assert_eq!(student_t_cdf(f64::NEG_INFINITY, df), 0.0);
            for t in [0.1, 1.3, 4.0] {
                let s = student_t_cdf(t, df) + student_t_cdf(-t, df);
                assert!((s - 1.0).abs() < 1e-12, "df {df} t {t}: {s}");
            }
        }
        assert!(student_t_cdf(f64::NAN, 3.0).is_nan());
        assert!(student_t_cdf(1.0, 0.0).is_nan());
        assert!(student_t_cdf(1.0, -2.0).is_nan());
        assert!(student_t_cdf(1.0, f64::NAN).is_nan());
    }

    #[test]
    fn t_cdf_large_df_is_normal() {
        // scipy.stats.t.cdf(1.96, 1e6) = 0.9750019662073651
        assert!(close(
            student_t_cdf(1.96, 1e6),
            0.975_001_966_207_365_1,
            1e-9
        ));
        // scipy.stats.t.cdf(-8.0, 1e6) = 6.227531716601252e-16
        assert!(close(
            student_t_cdf(-8.0, 1e6),
            6.227_531_716_601_252e-16,
            1e-6
        ));
        // scipy.stats.norm.cdf(1.96) = 0.9750021048517795
        assert!(close(
            student_t_cdf(1.96, f64::INFINITY),
            0.975_002_104_851_779_5,
            1e-12
        ));
        // scipy.stats.t.cdf(1.5, 1e9) = 0.9331927985732924
        assert!(close(
            student_t_cdf(1.5, 1e9),
            0.933_192_798_573_292_4,
            1e-9
        ));
        // Just below the switch to the normal: scipy.stats.t.cdf(1.96, 1e7)
        // = 0.9750020909873429; just above it the normal is off by ~1/df.
        assert!(close(
            student_t_cdf(1.96, NORMAL_DF),
            0.975_002_090_987_342_9,
            1e-9
        ));
        let above = student_t_cdf(1.96, NORMAL_DF * 1.0001);
        assert!((above - 0.975_002_090_987_342_9).abs() < 1e-7);
    }

    #[test]
    fn welch_matches_scipy() {
        // scipy.stats.ttest_ind(a, b, equal_var=False):
        //   statistic 7.526315789473684, pvalue 5.136851899497981e-06,
        //   df 12.636575196354116; alternative='greater': 2.5684259497489904e-06
        let a = [12.0, 9.0, 15.0, 7.0, 11.0, 14.0, 10.0, 13.0, 8.0, 16.0];
        let b = [3.0, 5.0, 2.0, 4.0, 6.0, 3.0, 2.0, 4.0, 3.0];
        let w = welch_t(&a, &b).unwrap();
        assert!(close(w.t, 7.526_315_789_473_684, 1e-6));
        assert!(close(w.df, 12.636_575_196_354_116, 1e-6));
        assert!(close(w.p_two_sided, 5.136_851_899_497_981e-6, 1e-6));
        assert!(close(w.p_one_sided(true), 2.568_425_949_748_990_4e-6, 1e-6));

        // Same call on a second pair:
        //   statistic -2.197722581230274, pvalue 0.052462963858297296,
        //   df 10.069905677851734; alternative='less': 0.026231481929148648
        let a = [0.5, 1.0, 1.0, 0.0, 1.5, 1.0];
        let b = [1.0, 2.0, 1.5, 1.0, 1.5, 2.0, 1.0];
        let w = welch_t(&a, &b).unwrap();
        assert!(close(w.t, -2.197_722_581_230_274, 1e-6));
        assert!(close(w.df, 10.069_905_677_851_734, 1e-6));
        assert!(close(w.p_two_sided, 0.052_462_963_858_297_296, 1e-6));
        assert!(close(w.p_one_sided(false), 0.026_231_481_929_148_648, 1e-6));
        assert!(close(
            w.p_one_sided(true),
            1.0 - 0.026_231_481_929_148_648,
            1e-6
        ));
        // Swapping the samples flips t only.
        let r = welch_t(&b, &a).unwrap();
        assert!(close(r.t, -w.t, 1e-12));
        assert!(close(r.df, w.df, 1e-12));
    }

    #[test]
    fn welch_df_formula() {
        // df = (va + vb)² / (va²/(na−1) + vb²/(nb−1)), va = s_a²/n_a.
        let a = [1.0, 4.0, 2.0, 8.0];
        let b = [3.0, 3.5, 2.5, 3.0, 3.2];
        let (sa, sb) = (summarize(&a), summarize(&b));
        let va = sa.sd.powi(2) / 4.0;
        let vb = sb.sd.powi(2) / 5.0;
        let df = (va + vb).powi(2) / (va * va / 3.0 + vb * vb / 4.0);
        let w = welch_t(&a, &b).unwrap();
        assert!(close(w.df, df, 1e-12));
        assert!(close(w.t, (sa.mean - sb.mean) / (va + vb).sqrt(), 1e-12));
        // Welch df lies between min(n)−1 and na+nb−2.
        assert!(w.df >= 3.0 && w.df <= 7.0);
    }

    #[test]
    fn welch_degenerate_cases() {
        assert!(welch_t(&[1.0], &[1.0, 2.0]).is_none());
        assert!(welch_t(&[1.0, 2.0], &[]).is_none());
        let same = welch_t(&[2.0, 2.0, 2.0], &[2.0, 2.0]).unwrap();
        assert_eq!((same.t, same.df, same.p_two_sided), (0.0, 3.0, 1.0));
        assert_eq!(same.p_one_sided(true), 0.5);
        let apart = welch_t(&[3.0, 3.0], &[1.0, 1.0, 1.0]).unwrap();
        assert_eq!(apart.t, f64::INFINITY);
        assert_eq!(apart.p_two_sided, 0.0);
        assert_eq!(apart.p_one_sided(true), 0.0);
        assert_eq!(apart.p_one_sided(false), 1.0);
        let below = welch_t(&[1.0, 1.0], &[3.0, 3.0]).unwrap();
        assert_eq!(below.t, f64::NEG_INFINITY);
        // One sample constant: df reduces to n_other − 1.
        let half = welch_t(&[5.0, 5.0, 5.0], &[1.0, 2.0, 3.0, 4.0]).unwrap();
        assert!(close(half.df, 3.0, 1e-12));
        // NaN propagates.
        let nan = welch_t(&[1.0, f64::NAN], &[1.0, 2.0]).unwrap();
        assert!(nan.t.is_nan() && nan.p_two_sided.is_nan());
    }

    #[test]
    fn cohen_d_matches_the_pooled_formula() {
        // a: mean 3, sd 1 (n 3); b: mean 1, sd 1 (n 3): d = 2.
        let e = cohen_d(&[2.0, 3.0, 4.0], &[0.0, 1.0, 2.0]).unwrap();
        assert!(close(e.d, 2.0, 1e-12));
        let se = (6.0_f64 / 9.0 + 4.0 / 12.0).sqrt();
        assert!(close(e.lo, 2.0 - 1.96 * se, 1e-12));
        assert!(close(e.hi, 2.0 + 1.96 * se, 1e-12));
        let f = e.flipped();
        assert!(close(f.d, -2.0, 1e-12) && close(f.hi, -e.lo, 1e-12));
        assert!(cohen_d(&[1.0], &[1.0, 2.0]).is_none());
        assert!(cohen_d(&[1.0, 1.0], &[1.0, 1.0]).is_none());
        // Equal-n t and d: t = d / sqrt(2/n) for the pooled (Student) test.
        let (a, b) = ([5.0, 7.0, 6.0, 9.0], [4.0, 3.0, 5.0, 4.5]);
        let d = cohen_d(&a, &b).unwrap().d;
        let w = welch_t(&a, &b).unwrap();
        assert!(close(w.t, d / (2.0_f64 / 4.0).sqrt(), 1e-12));
    }

    #[test]
    fn paper_table2_first_row_is_significant() {
        // Table 2: actions to the first goal, t(19) = 2.11, p < .05, SELF > GUIDE.
        // scipy.stats.t.sf(2.11, 19) = 0.024173220351939313
        let w = WelchT::from_t_df(2.11, 19.0);
        let p = w.p_one_sided(true);
        assert!(close(p, 0.024_173_220_351_939_313, 1e-6));
        assert!(p < 0.05);
        assert!(close(w.p_two_sided, 2.0 * 0.024_173_220_351_939_313, 1e-6));
        // The other rows, each in the paper's direction (scipy t.sf / t.cdf):
        let rows = [
            (7.18, true, 4.017_058_228_960_726_6e-7),
            (-2.58, false, 0.009_175_517_627_451_554),
            (-1.83, false, 0.041_492_561_167_286_03),
            (-2.88, false, 0.004_795_354_164_548_874),
            (2.19, true, 0.020_601_399_675_941_986),
        ];
        for (t, a_greater, want) in rows {
            let p = WelchT::from_t_df(t, 19.0).p_one_sided(a_greater);
            assert!(close(p, want, 1e-6), "t {t}: {p} vs {want}");
        }
    }
}
