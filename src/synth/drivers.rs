//! Driver identity and per-driver onset effects of `synth --drivers N` (docs/synth.md, "Drivers").
//!
//! Trip `i` belongs to driver `i mod N` (ids `d01`…, zero-padded to the width of N, at least two digits). Each
//! driver has two latent normal scores η, ξ ~ N(0, 1), drawn in driver order from the seed's own stream
//! [`DRIVER_STREAM`] (never a trip's stream, so trips do not depend on `--jobs`, and the scores of driver `i`
//! depend only on the seed and `i`). A driver's dangerous car-following onsets are drawn from the population
//! ([`super::scene::ScenePopulation`]) re-weighted by the Gaussian-copula kernel of its scores: in the normal
//! score z_c = Φ⁻¹(F_c(c)) of the 1/TTC intercept, z_c = ρ_c·η + √(1 − ρ_c²)·ε (TM likewise with ρ_t, ξ, in
//! its score conditional on the population's (v, c) cell), so the driver's density is the population's times
//! a positive weight — every drawn scene is one of the population's reachable scenes — and averaged over the
//! scores the weight is 1 for every scene, so the drivers together draw the population itself (Table 1's
//! numbers). ρ_c is chosen so that the offsets u = E[c | η] − E[c] have SD exactly `sd_ittc` (ρ_t likewise for
//! the TM score's own part with `sd_tm`); by the law of total variance the mean within-driver variance is then
//! σ²_population − τ².

use super::scene::SplitNormal;
pub use super::scene::Tilt;
pub use super::settings::DriversSettings;
use super::settings::{OnsetSettings, SynthSettings};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use statrs::distribution::{Continuous, ContinuousCDF, Normal};

/// Stream of the seed's generator that draws the driver scores (trips use streams 0, 1, …).
pub const DRIVER_STREAM: u64 = u64::MAX;

/// Largest `--drivers`.
pub const MAX_DRIVERS: usize = 10_000;

/// A driver SD that does not fit inside the population's spread.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DriversError {
    /// τ ≥ the population SD (the within-driver SD √(σ² − τ²) would not exist).
    #[error(
        "{what} SD {value} must be a finite number >= 0 and below the population SD {population:.4} (the \
         within-driver SD is √(σ² − τ²))"
    )]
    SdTooLarge {
        /// Which SD (`1/TTC intercept` or `TM`).
        what: &'static str,
        /// The SD asked for.
        value: f64,
        /// The population SD it must fit inside.
        population: f64,
    },
}

/// SD of a split normal (half the mass each side of the median).
pub fn split_normal_sd(d: &SplitNormal) -> f64 {
    let (lo, hi) = (d.sigma_lo, d.sigma_hi);
    let var = (lo * lo + hi * hi) / 2.0 - (hi - lo).powi(2) / (2.0 * std::f64::consts::PI);
    var.max(0.0).sqrt()
}

/// The population SDs of the 1/TTC intercept c (s⁻¹) and of TM (s): the largest driver SDs (exclusive).
pub fn population_sds(onset: &OnsetSettings) -> (f64, f64) {
    (split_normal_sd(&onset.ittc_intercept()), split_normal_sd(&onset.tm()))
}

/// Mean of the split normal `d` of the normal score z ~ N(mu, s²) (`d` at z: median + σ(z)·z).
fn mean_at(d: &SplitNormal, mu: f64, s: f64) -> f64 {
    let n = Normal::standard();
    if s <= 0.0 {
        return d.at_z(mu);
    }
    let (p, f) = (n.cdf(mu / s), n.pdf(mu / s));
    let above = mu * p + s * f;
    let below = mu * (1.0 - p) - s * f;
    d.median + d.sigma_hi * above + d.sigma_lo * below
}

/// Quadrature nodes and weights of η ~ N(0, 1) (±8 in steps of 0.01).
fn eta_grid() -> impl Iterator<Item = (f64, f64)> {
    let n = Normal::standard();
    (-800..=800).map(move |k| {
        let e = f64::from(k) * 0.01;
        (e, n.pdf(e) * 0.01)
    })
}

/// SD over η of the driver means E[d | η] for copula correlation `rho`.
fn offset_sd(d: &SplitNormal, rho: f64) -> f64 {
    let s = (1.0 - rho * rho).max(0.0).sqrt();
    let (mut w0, mut m1, mut m2) = (0.0, 0.0, 0.0);
    for (e, w) in eta_grid() {
        let m = mean_at(d, rho * e, s);
        w0 += w;
        m1 += w * m;
        m2 += w * m * m;
    }
    let mean = m1 / w0;
    (m2 / w0 - mean * mean).max(0.0).sqrt()
}

/// The copula correlation ρ ∈ [0, 1) whose driver offsets have SD `sd` (bisection), or the error.
pub fn rho_for_sd(d: &SplitNormal, sd: f64, what: &'static str) -> Result<f64, DriversError> {
    let population = split_normal_sd(d);
    if !(sd.is_finite() && sd >= 0.0 && sd < population) {
        return Err(DriversError::SdTooLarge { what, value: sd, population });
    }
    if sd == 0.0 {
        return Ok(0.0);
    }
    let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if offset_sd(d, mid) < sd {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(0.5 * (lo + hi))
}

/// One driver: id, latent scores, tilt and its true offsets.
#[derive(Debug, Clone, PartialEq)]
pub struct Driver {
    /// Pseudonym, `d01`….
    pub id: String,
    /// Tilt of its onset draw.
    pub tilt: Tilt,
    /// True offset of its 1/TTC intercept: E[c | driver] − E[c], s⁻¹.
    pub ittc_offset: f64,
    /// True offset of its TM at onset: E[TM | driver] − E[TM], s. TM is tilted conditionally on the (v, c)
    /// cell, so this is the shift of its own score ξ plus the part its c shift carries along (in the reachable
    /// population TM depends on c), computed from the driver's cells.
    pub tm_offset: f64,
}

/// Id of driver `i` of `n`: `d` and i + 1 zero-padded to the width of n (at least two digits).
pub fn driver_id(i: usize, n: usize) -> String {
    let width = n.to_string().len().max(2);
    format!("d{:0width$}", i + 1)
}

/// Driver (0-based) of trip `index` with `n` drivers: `index mod n`.
pub fn driver_of_trip(index: usize, n: usize) -> usize {
    index % n.max(1)
}

/// Whether the SDs of `d` fit inside the population's ([`DriversError`] names the SD and its bound).
pub fn check(d: &DriversSettings, onset: &OnsetSettings) -> Result<(), DriversError> {
    rho_for_sd(&onset.ittc_intercept(), d.sd_ittc, "1/TTC intercept")?;
    rho_for_sd(&onset.tm(), d.sd_tm, "TM")?;
    Ok(())
}

/// ρ for `sd`, with an SD that [`check`] refuses taken as 0 (NaN, negative) or just below the bound (too large).
fn rho_clamped(d: &SplitNormal, sd: f64) -> f64 {
    let sd = if sd.is_finite() && sd > 0.0 { sd.min(0.999 * split_normal_sd(d)) } else { 0.0 };
    rho_for_sd(d, sd, "").unwrap_or(0.0)
}

/// The tilts of drivers 0..`n` (capped at the count) from the scores of `seed`'s driver stream.
fn tilts(s: &SynthSettings, seed: u64, n: usize) -> Vec<Tilt> {
    let (d, onset) = (&s.drivers, &s.onset);
    let (rho_c, rho_t) = (rho_clamped(&onset.ittc_intercept(), d.sd_ittc), rho_clamped(&onset.tm(), d.sd_tm));
    let (s_c, s_t) = ((1.0 - rho_c * rho_c).sqrt(), (1.0 - rho_t * rho_t).sqrt());
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(DRIVER_STREAM);
    (0..n.min(d.count))
        .map(|_| {
            let eta: f64 = StandardNormal.sample(&mut rng);
            let xi: f64 = StandardNormal.sample(&mut rng);
            Tilt { mu_c: rho_c * eta, s_c, mu_t: rho_t * xi, s_t }
        })
        .collect()
}

/// Driver `i` with tilt `tilt` and its true offsets.
fn make(s: &SynthSettings, i: usize, tilt: Tilt) -> Driver {
    let onset = &s.onset;
    let (cd, td) = (onset.ittc_intercept(), onset.tm());
    let ittc_offset = mean_at(&cd, tilt.mu_c, tilt.s_c) - mean_at(&cd, 0.0, 1.0);
    // TM: its own score's shift plus what its c shift carries along (TM depends on c in the reachable
    // population); without a population (no reachable scene) the score's own part.
    let tm_offset = if tilt.is_none() {
        0.0
    } else if let Some(p) = super::scene::population(onset, &super::world::scene_domain(s)) {
        p.driver_shifts(&tilt).1
    } else {
        mean_at(&td, tilt.mu_t, tilt.s_t) - mean_at(&td, 0.0, 1.0)
    };
    Driver { id: driver_id(i, s.drivers.count), tilt, ittc_offset, tm_offset }
}

/// The drivers of `s.drivers` with scores from `seed` (empty when the count is 0). SDs are expected to pass
/// [`check`]; one that does not is clamped (see `rho_clamped`). The 1/TTC offset is exact in η (SD `sd_ittc`);
/// the TM offset is the driver's whole expected TM shift, from its cells (see [`Driver::tm_offset`]).
pub fn drivers(s: &SynthSettings, seed: u64) -> Vec<Driver> {
    tilts(s, seed, s.drivers.count).into_iter().enumerate().map(|(i, t)| make(s, i, t)).collect()
}

/// Driver `i` of [`drivers`] alone (`None` when `i` ≥ the count).
pub fn driver(s: &SynthSettings, seed: u64, i: usize) -> Option<Driver> {
    tilts(s, seed, i + 1).get(i).map(|&t| make(s, i, t))
}

#[cfg(test)]
#[allow(clippy::expect_used)] // tests may use expect (workspace lints warn on it elsewhere)
mod tests {
    use super::*;

    #[test]
    fn ids_are_zero_padded_to_the_width_of_n() {
        assert_eq!(driver_id(0, 5), "d01");
        assert_eq!(driver_id(39, 40), "d40");
        assert_eq!(driver_id(6, 100), "d007");
        assert_eq!(driver_of_trip(41, 40), 1);
    }

    #[test]
    fn offsets_have_the_asked_sd_and_too_large_sds_are_refused() {
        let o = OnsetSettings::default();
        let (sc, st) = population_sds(&o);
        // Split normals of the defaults: σ_lo/σ_hi = 0.69/1.645, 0.55/1.645 (c) and 0.5/1.645, 0.9/1.645 (TM).
        assert!((sc - 0.3778).abs() < 1e-3 && (st - 0.4319).abs() < 1e-3, "{sc} {st}");
        let cd = o.ittc_intercept();
        let rho = rho_for_sd(&cd, 0.2, "1/TTC intercept").expect("fits");
        assert!((offset_sd(&cd, rho) - 0.2).abs() < 1e-9, "rho {rho}");
        assert!(rho_for_sd(&cd, sc, "1/TTC intercept").is_err());
        let e = rho_for_sd(&cd, 0.5, "1/TTC intercept").expect_err("too large");
        assert!(e.to_string().contains("0.5") && e.to_string().contains("0.377"), "{e}");
        // Driver scores depend on the seed and the driver index only (not on N).
        let s = |n| super::super::SynthSettings {
            drivers: DriversSettings { count: n, sd_ittc: 0.2, sd_tm: 0.1 },
            ..Default::default()
        };
        let (a, b) = (drivers(&s(3), 9), drivers(&s(5), 9));
        assert_eq!(a[2].tilt, b[2].tilt);
        assert_eq!(driver(&s(5), 9, 2).as_ref(), Some(&b[2]));
        assert_eq!(driver(&s(3), 9, 3), None);
        assert_ne!(a[0].tilt, drivers(&s(3), 10)[0].tilt);
        assert!(check(&s(3).drivers, &o).is_ok());
        let e = check(&DriversSettings { count: 3, sd_ittc: 0.0, sd_tm: 0.45 }, &o).expect_err("TM too large");
        assert!(e.to_string().starts_with("TM SD 0.45"), "{e}");
        // Driver means E[c | η] of the split normal, checked against the closed form at ρ = 0 (the mean).
        let mean = cd.median + (cd.sigma_hi - cd.sigma_lo) / (2.0 * std::f64::consts::PI).sqrt();
        assert!((mean_at(&cd, 0.0, 1.0) - mean).abs() < 1e-12);
    }
}
