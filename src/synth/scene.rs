//! The scene at a dangerous car-following braking onset, solved from drawn (v, 1/TTC, TM), and the small
//! distributions and curves the generator uses.
//!
//! With a_h = a_t = a (eq. 3, 7 m/s²), given the ego speed v, the signed inverse TTC `ittc` = (v − v_t)/D and
//! the time margin TM = (D + v_t²/2a − v²/2a)/v, the lead speed is v_t = v − ittc·D and D solves
//!
//! ```text
//! (ittc²/2a)·D² + (1 − v·ittc/a)·D − TM·v = 0
//! ```
//!
//! (take the smallest positive root). A draw without a positive root, with D below the minimum gap or with
//! v_t < 0 has no valid scene and is redrawn — this rejection reshapes the drawn marginals slightly (see
//! `docs/synth.md` and the percentile test in `synth::tests`).

use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// z of the 95 % point of the standard normal (Φ⁻¹(0.95)).
pub const Z95: f64 = 1.644_853_626_951_472_2;

/// A split (two-piece) normal: median `median`, left σ `sigma_lo`, right σ `sigma_hi`; half the mass each side.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SplitNormal {
    /// Median.
    pub median: f64,
    /// σ below the median.
    pub sigma_lo: f64,
    /// σ above the median.
    pub sigma_hi: f64,
}

impl SplitNormal {
    /// The split normal whose 5 %, 50 % and 95 % quantiles are `q05 ≤ q50 ≤ q95`.
    pub fn from_quantiles(q05: f64, q50: f64, q95: f64) -> Self {
        Self { median: q50, sigma_lo: (q50 - q05).max(0.0) / Z95, sigma_hi: (q95 - q50).max(0.0) / Z95 }
    }
    /// One draw.
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        let z: f64 = StandardNormal.sample(rng);
        if z < 0.0 { self.median + z * self.sigma_lo } else { self.median + z * self.sigma_hi }
    }
}

/// Distributions of the onset draw (SPEC / paper eq. 4 and eq. 6 defaults).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OnsetSettings {
    /// Ego speed at onset is uniform in [v_min, v_max] (m/s).
    pub v_min_mps: f64,
    /// See `v_min_mps`.
    pub v_max_mps: f64,
    /// Slope of 1/TTC on speed (eq. 4), s⁻¹ per m/s.
    pub ittc_slope: f64,
    /// 5 % point of the intercept c in 1/TTC = slope·v + c (eq. 4), s⁻¹.
    pub ittc_c_p5: f64,
    /// 50 % point of c.
    pub ittc_c_p50: f64,
    /// 95 % point of c.
    pub ittc_c_p95: f64,
    /// Paper's TM "5th percentile" (5 % of drivers have braked: the 95 % quantile of TM), s.
    pub tm_paper_p5: f64,
    /// Paper's TM 50th percentile (the median), s.
    pub tm_paper_p50: f64,
    /// Paper's TM "95th percentile" (the 5 % quantile of TM), s.
    pub tm_paper_p95: f64,
    /// a_h = a_t of eq. 3, m/s².
    pub a_tm_mps2: f64,
    /// A scene with a gap below this at onset is rejected, m.
    pub min_gap_m: f64,
}

impl Default for OnsetSettings {
    fn default() -> Self {
        Self {
            v_min_mps: 4.0,
            v_max_mps: 20.0,
            ittc_slope: -0.0717,
            ittc_c_p5: 0.49,
            ittc_c_p50: 1.18,
            ittc_c_p95: 1.73,
            tm_paper_p5: 1.4,
            tm_paper_p50: 0.5,
            tm_paper_p95: 0.0,
            a_tm_mps2: 7.0,
            min_gap_m: 2.0,
        }
    }
}

impl OnsetSettings {
    /// Distribution of the 1/TTC intercept c.
    pub fn ittc_intercept(&self) -> SplitNormal {
        SplitNormal::from_quantiles(self.ittc_c_p5, self.ittc_c_p50, self.ittc_c_p95)
    }
    /// Distribution of TM at onset (quantiles reversed: the paper's 95th percentile is the 5 % quantile).
    pub fn tm(&self) -> SplitNormal {
        SplitNormal::from_quantiles(self.tm_paper_p95, self.tm_paper_p50, self.tm_paper_p5)
    }
}

/// The scene at onset.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OnsetScene {
    /// Ego speed, m/s.
    pub v: f64,
    /// Lead speed, m/s.
    pub v_t: f64,
    /// Gap, m.
    pub gap: f64,
    /// 1/TTC, s⁻¹.
    pub ittc: f64,
    /// TM, s.
    pub tm: f64,
}

/// Solve the scene from (v, ittc, TM); `None` when it has no valid solution.
pub fn solve_scene(v: f64, ittc: f64, tm: f64, a: f64, min_gap: f64) -> Option<OnsetScene> {
    if !(v > 0.0 && a > 0.0 && ittc.is_finite() && tm.is_finite()) {
        return None;
    }
    let qa = ittc * ittc / (2.0 * a);
    let qb = 1.0 - v * ittc / a;
    let qc = -tm * v;
    let roots: Vec<f64> = if qa.abs() < 1e-12 {
        if qb.abs() < 1e-12 { vec![] } else { vec![-qc / qb] }
    } else {
        let disc = qb * qb - 4.0 * qa * qc;
        if disc < 0.0 {
            vec![]
        } else {
            let s = disc.sqrt();
            // Numerically stable pair of roots.
            let q = -0.5 * (qb + qb.signum() * s);
            let mut r = vec![q / qa];
            if q.abs() > 1e-15 {
                r.push(qc / q);
            }
            r
        }
    };
    let gap = roots.into_iter().filter(|d| d.is_finite() && *d > 0.0).fold(f64::INFINITY, f64::min);
    if !gap.is_finite() || gap < min_gap {
        return None;
    }
    let v_t = v - ittc * gap;
    if v_t < 0.0 {
        return None;
    }
    Some(OnsetScene { v, v_t, gap, ittc, tm })
}

/// Draw (v, ittc, TM) and solve; retried up to `max_tries` times. Returns the scene and the number of rejected
/// draws.
pub fn draw_scene<R: Rng + ?Sized>(s: &OnsetSettings, rng: &mut R, max_tries: usize) -> Option<(OnsetScene, usize)> {
    let c = s.ittc_intercept();
    let tm = s.tm();
    for tries in 0..max_tries {
        let v = rng.random_range(s.v_min_mps..=s.v_max_mps.max(s.v_min_mps));
        let ittc = s.ittc_slope * v + c.sample(rng);
        let tmv = tm.sample(rng);
        if let Some(sc) = solve_scene(v, ittc, tmv, s.a_tm_mps2, s.min_gap_m) {
            return Some((sc, tries));
        }
    }
    None
}

/// A quintic on [0, T] with given value, slope and curvature at both ends (minimum-jerk boundary problem).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quintic {
    c: [f64; 6],
    /// Duration.
    pub t_end: f64,
}

impl Quintic {
    /// p(0)=x0, p'(0)=v0, p''(0)=a0, p(T)=x1, p'(T)=v1, p''(T)=a1.
    pub fn new(x0: f64, v0: f64, a0: f64, x1: f64, v1: f64, a1: f64, t: f64) -> Self {
        let t = t.max(1e-6);
        let (t2, t3) = (t * t, t * t * t);
        let (t4, t5) = (t3 * t, t3 * t2);
        let c0 = x0;
        let c1 = v0;
        let c2 = a0 / 2.0;
        let h = x1 - (c0 + c1 * t + c2 * t2);
        let hv = v1 - (c1 + 2.0 * c2 * t);
        let ha = a1 - 2.0 * c2;
        let c3 = (10.0 * h - 4.0 * hv * t + 0.5 * ha * t2) / t3;
        let c4 = (-15.0 * h + 7.0 * hv * t - ha * t2) / t4;
        let c5 = (6.0 * h - 3.0 * hv * t + 0.5 * ha * t2) / t5;
        Self { c: [c0, c1, c2, c3, c4, c5], t_end: t }
    }
    /// Value, first and second derivative at `t` (clamped to [0, T]).
    pub fn eval(&self, t: f64) -> (f64, f64, f64) {
        let t = t.clamp(0.0, self.t_end);
        let c = &self.c;
        let p = c[0] + t * (c[1] + t * (c[2] + t * (c[3] + t * (c[4] + t * c[5]))));
        let d = c[1] + t * (2.0 * c[2] + t * (3.0 * c[3] + t * (4.0 * c[4] + t * 5.0 * c[5])));
        let dd = 2.0 * c[2] + t * (6.0 * c[3] + t * (12.0 * c[4] + t * 20.0 * c[5]));
        (p, d, dd)
    }
}

/// The time in [0, T] at which a monotone quintic reaches `target` (bisection); `None` if it does not.
pub fn quintic_crossing(q: &Quintic, target: f64) -> Option<f64> {
    let f = |t: f64| q.eval(t).0 - target;
    let (mut lo, mut hi) = (0.0, q.t_end);
    let (flo, fhi) = (f(lo), f(hi));
    if flo == 0.0 {
        return Some(lo);
    }
    if flo.signum() == fhi.signum() {
        return None;
    }
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if f(mid).signum() == flo.signum() {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(0.5 * (lo + hi))
}

#[cfg(test)]
#[allow(clippy::expect_used)] // tests may use expect (TEAM.md)
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn solved_scene_reproduces_ittc_and_tm() {
        // Example from the notes file: v = 5, ittc = 0.82, TM = 0.5 (hand check D ≈ 4.09 m).
        let s = solve_scene(5.0, 0.82, 0.5, 7.0, 2.0).expect("valid scene");
        assert!((s.gap - 4.09).abs() < 0.01, "{s:?}");
        assert!(((s.v - s.v_t) / s.gap - 0.82).abs() < 1e-12);
        let tm = (s.gap + s.v_t * s.v_t / 14.0 - s.v * s.v / 14.0) / s.v;
        assert!((tm - 0.5).abs() < 1e-12);
        // Opening scene (negative 1/TTC) is valid when TM > 0.
        let o = solve_scene(20.0, -0.3, 0.5, 7.0, 2.0).expect("valid opening scene");
        assert!(o.v_t > 20.0);
        // TM ≤ 0 with opening has no positive root.
        assert!(solve_scene(20.0, -0.3, -0.2, 7.0, 2.0).is_none());
    }

    #[test]
    fn split_normal_quantiles() {
        let d = SplitNormal::from_quantiles(0.49, 1.18, 1.73);
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut x: Vec<f64> = (0..40_000).map(|_| d.sample(&mut rng)).collect();
        x.sort_by(f64::total_cmp);
        let q = |p: f64| x[(p * (x.len() - 1) as f64) as usize];
        assert!((q(0.05) - 0.49).abs() < 0.02 && (q(0.5) - 1.18).abs() < 0.02 && (q(0.95) - 1.73).abs() < 0.02);
    }

    #[test]
    fn quintic_meets_boundary_conditions() {
        let q = Quintic::new(30.0, 0.0, 0.0, 8.0, -3.0, -4.0, 5.0);
        let (p0, d0, a0) = q.eval(0.0);
        let (p1, d1, a1) = q.eval(5.0);
        assert!((p0 - 30.0).abs() < 1e-9 && d0.abs() < 1e-9 && a0.abs() < 1e-9);
        assert!((p1 - 8.0).abs() < 1e-9 && (d1 + 3.0).abs() < 1e-9 && (a1 + 4.0).abs() < 1e-9);
        let lat = Quintic::new(3.5, 0.0, 0.0, 0.0, 0.0, 0.0, 4.0);
        let t = quintic_crossing(&lat, 2.6).expect("crosses");
        assert!((lat.eval(t).0 - 2.6).abs() < 1e-9);
    }
}
