//! One step of the non-cooperative MPC (section 4): costs of eq. 17 with q_i = diag(κ_i, λ_i) repeated over the
//! horizon, R_i = r_i·I, the Nash equilibrium of eq. 25 with F_i of eq. 28, and the first inputs of eq. 27.
//!
//! [`NashMpc`] is axis-agnostic (lateral or longitudinal model). Its gains are reused while (κ₁, κ₂, λ₁, λ₂)
//! and the model do not change; when the weights change they are looked up in a bounded table keyed by the exact
//! bits of the weights ([`crate::gain_cache`], `MpcSettings::gain_cache_entries` slots) and solved only on a
//! miss. A hit returns the numbers the solver produced for those same bits, so no output depends on the table's
//! state (tested bit for bit). Every buffer is allocated in [`NashMpc::new`]; [`NashMpc::step`] allocates
//! nothing, with or without a hit or a recomputation.
//!
//! The axis controllers a vehicle team calls — risk → κ → gains → (u_D, u_A) → actuator limits — are
//! [`crate::longitudinal::LongitudinalController`] and [`crate::lateral::LateralController`]. This module holds
//! what they share: settings, the privilege source, the reference blending of docs/controller.md, the output.
//!
//! Submodules: [`settings`] (settings, errors, actuator limits), [`reference`] (player 2's target blend and the
//! privilege-share filter), [`source`] (the κ source and the step output); this file holds the MPC itself.

pub mod reference;
pub mod settings;
pub mod source;

pub use reference::{Blender, ReferenceMode, RowBlend, ShareFilter};
pub use settings::{
    ActuatorLimits, ControllerError, DEFAULT_GAIN_CACHE_ENTRIES, MAX_GAIN_CACHE_ENTRIES, MpcSettings, SettingsError,
};
pub use source::{PrivilegeSource, StepOutput};

use crate::gain_cache::{GainCache, GainCacheStats};
use crate::model::{DiscreteModel, Prediction, prediction};
use crate::nash::NashSolver;
use nalgebra::DMatrix;

/// First inputs of both players from one MPC step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MpcOutput {
    /// u_D(k).
    pub u_d: f64,
    /// u_A(k).
    pub u_a: f64,
    /// Condition number of I − L for the gains in use.
    pub condition: f64,
    /// Whether the gains were solved this step (false when reused or found in the gain table).
    pub recomputed: bool,
}

/// Two-player MPC over one model with cached Nash gains.
#[derive(Debug, Clone)]
pub struct NashMpc {
    settings: MpcSettings,
    model: DiscreteModel,
    pred: Prediction,
    solver: NashSolver,
    q1: Vec<f64>,
    q2: Vec<f64>,
    /// Bits of the weights whose gains are in `rows` (None: look up / solve at the next step).
    key: Option<[u64; 4]>,
    /// First-input rows of K in use (2 × 2nz) and the condition number of their I − L.
    rows: DMatrix<f64>,
    condition: f64,
    cache: GainCache,
    t1: Vec<f64>,
    t2: Vec<f64>,
    free: Vec<f64>,
    /// Ξ summed over the horizon blocks per disturbance channel (nz × w): D holds w constant, so ΞD = Ξ̄ w.
    xi_held: DMatrix<f64>,
}

impl NashMpc {
    /// Builds the prediction matrices and allocates every buffer. The model must have one input per player
    /// and two outputs (position-like row weighted by κ, velocity/yaw row weighted by λ), as eqs. 12 and 14.
    pub fn new(model: DiscreteModel, settings: MpcSettings) -> Result<Self, ControllerError> {
        if model.l() != 1 || model.p() != 2 {
            return Err(ControllerError::Setting {
                name: "model",
                value: model.p() as f64,
                why: "needs one input per player and two outputs",
            });
        }
        for (name, v) in [("mpc.r1", settings.r1), ("mpc.r2", settings.r2), ("mpc.dt", settings.dt)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(ControllerError::Setting { name, value: v, why: "must be finite and > 0" });
            }
        }
        if settings.gain_cache_entries > MAX_GAIN_CACHE_ENTRIES {
            return Err(ControllerError::Setting {
                name: "mpc.gain_cache_entries",
                value: settings.gain_cache_entries as f64,
                why: "at most 1048576 (2^20) slots",
            });
        }
        let pred = prediction(&model, settings.np, settings.nu, settings.beyond_horizon)?;
        let xi_held = held_disturbance(&pred.xi, model.w());
        let nz = settings.np * model.p();
        let m = settings.nu * model.l();
        Ok(Self {
            settings,
            model,
            pred,
            solver: NashSolver::new(nz, m, m, settings.max_condition),
            q1: vec![0.0; nz],
            q2: vec![0.0; nz],
            key: None,
            rows: DMatrix::zeros(2, 2 * nz),
            condition: f64::NAN,
            cache: GainCache::new(settings.gain_cache_entries, 4 * nz),
            t1: vec![0.0; nz],
            t2: vec![0.0; nz],
            free: vec![0.0; nz],
            xi_held,
        })
    }

    /// Replaces the model (e.g. the lateral model at a new speed); the gain table is cleared and the gains are
    /// recomputed at the next step. This allocates (prediction matrices); the step path does not.
    pub fn set_model(&mut self, model: DiscreteModel) -> Result<(), ControllerError> {
        if model.n() != self.model.n() || model.p() != 2 || model.l() != 1 || model.w() != self.model.w() {
            return Err(ControllerError::Setting { name: "model", value: model.n() as f64, why: "shape changed" });
        }
        self.pred = prediction(&model, self.settings.np, self.settings.nu, self.settings.beyond_horizon)?;
        self.xi_held = held_disturbance(&self.pred.xi, model.w());
        self.model = model;
        self.key = None;
        self.cache.clear();
        Ok(())
    }

    /// The discrete model in use.
    pub fn model(&self) -> &DiscreteModel {
        &self.model
    }
    /// The prediction matrices of eq. 11.
    pub fn prediction(&self) -> &Prediction {
        &self.pred
    }
    /// Settings.
    pub fn settings(&self) -> &MpcSettings {
        &self.settings
    }
    /// The first-input rows of K(k) (eq. 26) in use — those of the weights of the last successful step (zeros
    /// before the first one), whether solved or found in the gain table.
    pub fn gain_rows(&self) -> &DMatrix<f64> {
        &self.rows
    }
    /// 1-norm condition number of I − L for the gains in use (NaN before the first step).
    pub fn condition(&self) -> f64 {
        self.condition
    }
    /// The Nash solver (F₁, F₂, [I − L]⁻¹, condition number) as left by the last *recomputation*. After a step
    /// whose gains came from the table (`recomputed == false`) it still describes the weights solved last, which
    /// may differ from the gains in use; [`NashMpc::gain_rows`] and [`NashMpc::condition`] are always current.
    pub fn solver(&self) -> &NashSolver {
        &self.solver
    }
    /// Hit / miss / eviction counters of the gain table (cumulative since construction).
    pub fn gain_cache_stats(&self) -> GainCacheStats {
        self.cache.stats()
    }
    /// Solves the Nash gains of every κ the online privilege machine can produce (its lattice, 601 values for
    /// the paper's durations at T = 0.01 s; [`crate::privilege`]) at weights λ and stores them in the gain table,
    /// so that no later step solves (bounded step time; clones start with a full table). Returns how many were
    /// solved (0 for a scripted κ or durations without a lattice). ≈ 24 µs each in release.
    pub fn prefill_lattice(
        &mut self,
        privilege: &PrivilegeSource,
        lambda: (f64, f64),
    ) -> Result<usize, ControllerError> {
        let kappas = privilege.lattice_kappas(self.settings.dt);
        self.prefill(kappas.map(|k| (k, lambda)))
    }

    /// Solves and stores the gains of every weight set in `weights` not yet in the table (e.g. every κ of the
    /// privilege lattice, so that no step of a later ramp has to solve: bounded step time, and clones of this
    /// controller start with a full table). Returns how many were solved. The gains in use are unchanged;
    /// the solver is left at the last weights solved. Hit/miss counters are not touched. Stops at the first
    /// weight set without a unique equilibrium.
    pub fn prefill(
        &mut self,
        weights: impl IntoIterator<Item = ((f64, f64), (f64, f64))>,
    ) -> Result<usize, ControllerError> {
        let mut solved = 0;
        for (kappa, lambda) in weights {
            let key = GainCache::key(kappa, lambda);
            if self.cache.capacity() == 0 || self.cache.contains(&key) {
                continue;
            }
            self.solve_for(kappa, lambda)?;
            self.cache.insert(&key, self.solver.gain_rows().as_slice(), self.solver.condition());
            solved += 1;
        }
        Ok(solved)
    }
    /// Q₁, Q₂ = diag(κ_i, λ_i) over the horizon, then eq. 28 + eq. 25 into the solver.
    fn solve_for(&mut self, kappa: (f64, f64), lambda: (f64, f64)) -> Result<(), ControllerError> {
        let p = self.model.p();
        for j in 0..self.settings.np {
            self.q1[j * p] = kappa.0;
            self.q1[j * p + 1] = lambda.0;
            self.q2[j * p] = kappa.1;
            self.q2[j * p + 1] = lambda.1;
        }
        self.solver.solve(
            &self.pred.theta1,
            &self.pred.theta2,
            &self.q1,
            &self.q2,
            self.settings.r1,
            self.settings.r2,
        )?;
        Ok(())
    }
    /// Empties the gain table (the gains in use are kept). Not needed when only the weights change; the model
    /// changing through [`NashMpc::set_model`] clears it.
    pub fn clear_gain_cache(&mut self) {
        self.cache.clear();
    }

    /// T₁ and T₂ (N_p·p each, stacked z(k+1)…z(k+N_p)) to fill before [`NashMpc::step`].
    pub fn targets_mut(&mut self) -> (&mut [f64], &mut [f64]) {
        (&mut self.t1, &mut self.t2)
    }

    /// Forgets which gains are in use: the next step looks its weights up in the gain table (solving on a miss)
    /// even if they equal the last ones. The table itself is kept; see [`NashMpc::clear_gain_cache`].
    pub fn invalidate(&mut self) {
        self.key = None;
    }

    /// One step: state `x`, measured disturbance `w` (held over the horizon), weights; targets from
    /// [`NashMpc::targets_mut`]. Returns the first inputs of U₁*, U₂* (eqs. 25–27).
    pub fn step(
        &mut self,
        x: &[f64],
        w: &[f64],
        kappa: (f64, f64),
        lambda: (f64, f64),
    ) -> Result<MpcOutput, ControllerError> {
        let (n, nw) = (self.model.n(), self.model.w());
        if x.len() != n || w.len() != nw {
            return Err(ControllerError::Setting { name: "state length", value: x.len() as f64, why: "model size" });
        }
        if !(all_finite(x) && all_finite(w)) {
            let v = x.iter().chain(w).find(|v| !v.is_finite()).map_or(f64::NAN, |v| *v);
            return Err(ControllerError::Input { name: "state", value: v });
        }
        if !(all_finite(&self.t1) && all_finite(&self.t2)) {
            let v = self.t1.iter().chain(&self.t2).find(|v| !v.is_finite()).map_or(f64::NAN, |v| *v);
            return Err(ControllerError::Input { name: "target trajectory", value: v });
        }
        let key = GainCache::key(kappa, lambda);
        let mut recomputed = false;
        if self.key != Some(key) {
            self.key = None;
            if let Some((rows, condition)) = self.cache.get(&key) {
                self.rows.as_mut_slice().copy_from_slice(rows);
                self.condition = condition;
            } else {
                self.solve_for(kappa, lambda)?;
                self.rows.copy_from(self.solver.gain_rows());
                self.condition = self.solver.condition();
                self.cache.insert(&key, self.rows.as_slice(), self.condition);
                recomputed = true;
            }
            self.key = Some(key);
        }
        // Free response Ψx + ΞD with D = [w, …, w], column by column (per row the same sums in the same order
        // as Σ_c Ψ[r, c] x_c + Σ_c Ξ̄[r, c] w_c, so bit-identical; column-major slices, no bounds checks inside).
        let nz = self.free.len();
        self.free.fill(0.0);
        for (col, xc) in self.pred.psi.as_slice().chunks_exact(nz).zip(x) {
            for (f, a) in self.free.iter_mut().zip(col) {
                *f += a * xc;
            }
        }
        for (col, wc) in self.xi_held.as_slice().chunks_exact(nz).zip(w) {
            for (f, a) in self.free.iter_mut().zip(col) {
                *f += a * wc;
            }
        }
        // u = K rows · [T₁ − free; T₂ − free]; K is 2 × 2nz column-major: (0, c) at 2c, (1, c) at 2c + 1.
        let (k1, k2) = self.rows.as_slice().split_at(2 * nz);
        let (mut u_d, mut u_a) = (0.0, 0.0);
        for ((((t1, t2), f), g1), g2) in
            self.t1.iter().zip(&self.t2).zip(&self.free).zip(k1.chunks_exact(2)).zip(k2.chunks_exact(2))
        {
            let e1 = t1 - f;
            let e2 = t2 - f;
            u_d += g1[0] * e1 + g2[0] * e2;
            u_a += g1[1] * e1 + g2[1] * e2;
        }
        Ok(MpcOutput { u_d, u_a, condition: self.condition, recomputed })
    }
}

/// Ξ̄ with Ξ̄[r, c] = Σ_j Ξ[r, j·w + c].
fn held_disturbance(xi: &DMatrix<f64>, w: usize) -> DMatrix<f64> {
    let mut out = DMatrix::zeros(xi.nrows(), w);
    for c in 0..xi.ncols() {
        for r in 0..xi.nrows() {
            out[(r, c % w)] += xi[(r, c)];
        }
    }
    out
}

/// Whether every value is finite (no early exit, so the loop vectorises; the error path finds the value).
fn all_finite(v: &[f64]) -> bool {
    v.iter().fold(true, |ok, x| ok & x.is_finite())
}

/// Checks that a measured input is finite.
pub(crate) fn finite(name: &'static str, value: f64) -> Result<f64, ControllerError> {
    if value.is_finite() { Ok(value) } else { Err(ControllerError::Input { name, value }) }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::model::{discretise, longitudinal_continuous};
    use crate::nash::{Game, best_response};
    use crate::risk::Level;

    #[test]
    fn step_matches_validation_solver_and_caches() {
        let d = discretise(&longitudinal_continuous(), 0.01).unwrap();
        let mut mpc = NashMpc::new(d, MpcSettings::default()).unwrap();
        let nz = 20;
        {
            let (t1, t2) = mpc.targets_mut();
            for j in 0..10 {
                t1[2 * j] = 10.0;
                t1[2 * j + 1] = 8.0;
                t2[2 * j] = 12.0;
                t2[2 * j + 1] = 5.0;
            }
        }
        let x = [10.0, 8.0];
        let out = mpc.step(&x, &[5.0], (0.05, 0.05), (100.0, 100.0)).unwrap();
        assert!(out.recomputed && out.condition.is_finite());
        let again = mpc.step(&x, &[5.0], (0.05, 0.05), (100.0, 100.0)).unwrap();
        assert!(!again.recomputed);
        assert_eq!(out.u_d, again.u_d);
        // Same game through the iterative best response.
        let pr = mpc.prediction().clone();
        let free = &pr.psi * DMatrix::from_column_slice(2, 1, &x) + &pr.xi * DMatrix::from_element(10, 1, 5.0);
        let t1 = DMatrix::from_fn(nz, 1, |r, _| if r % 2 == 0 { 10.0 } else { 8.0 });
        let t2 = DMatrix::from_fn(nz, 1, |r, _| if r % 2 == 0 { 12.0 } else { 5.0 });
        let q = |k: f64| (0..nz).map(|r| if r % 2 == 0 { k } else { 100.0 }).collect::<Vec<_>>();
        let g = Game {
            theta1: pr.theta1.clone(),
            theta2: pr.theta2.clone(),
            q1: q(0.05),
            q2: q(0.05),
            r1: 1.0,
            r2: 1.0,
            e1: &t1 - &free,
            e2: &t2 - &free,
        };
        let (b1, b2, conv) = best_response(&g, 1e-15, 100_000).unwrap();
        assert!(conv);
        assert!(
            (b1[0] - out.u_d).abs() < 1e-9 && (b2[0] - out.u_a).abs() < 1e-9,
            "{} {} {} {}",
            b1[0],
            out.u_d,
            b2[0],
            out.u_a
        );
    }

    #[test]
    fn authority_consistent_blend() {
        let m = ReferenceMode::AuthorityConsistent;
        // λ₁ = λ₂: at σ = 1 the system asks for 2·t_A − t_D so the mean is t_A.
        assert_eq!(m.blend(8.0, 5.0, 1.0, (100.0, 100.0), false), 2.0);
        assert_eq!(m.blend(8.0, 5.0, 0.0, (100.0, 100.0), false), 8.0);
        assert_eq!(m.blend(8.0, 5.0, 0.3, (100.0, 100.0), true), 5.0);
        assert_eq!(ReferenceMode::Gated.blend(8.0, 5.0, 0.5, (1.0, 1.0), false), 6.5);
        assert_eq!(ReferenceMode::Literal.blend(8.0, 5.0, 0.0, (1.0, 1.0), false), 5.0);
    }

    #[test]
    fn share_filter_is_smooth_and_settles() {
        let mut f = ShareFilter::new(0.15, 0.01);
        let mut prev = 0.0;
        let mut prev_rate = 0.0;
        for k in 0..300 {
            let v = f.step(if k > 10 { 1.0 } else { 0.0 });
            let rate = v - prev;
            assert!(rate >= 0.0 && v <= 1.0);
            // the rate itself changes gradually (no step in the derivative larger than α²)
            assert!((rate - prev_rate).abs() <= 0.0045, "{k}: {rate} {prev_rate}");
            prev = v;
            prev_rate = rate;
        }
        assert!((prev - 1.0).abs() < 1e-6);
        let mut pass = ShareFilter::new(0.0, 0.01);
        assert_eq!(pass.step(0.3), 0.3);
    }

    /// A κ ramp down at the RL2 rate and back at the Mode 2 rate (eqs. 9–10 at Λ = 0.1), twice, with a state and
    /// targets that move every step. Returns every step's (u_D, u_A, condition, recomputed) and the final stats.
    fn ramp_twice(entries: usize) -> (Vec<(u64, u64, u64, bool)>, GainCacheStats) {
        let d = discretise(&longitudinal_continuous(), 0.01).unwrap();
        let mut mpc = NashMpc::new(d, MpcSettings { gain_cache_entries: entries, ..MpcSettings::default() }).unwrap();
        let mut out = Vec::new();
        for _ in 0..2 {
            let mut m = crate::privilege::PrivilegeMachine::new(&crate::Calibration::paper(), 0.0);
            for k in 0..800 {
                let rl = if k < 120 { Level::L2 } else { Level::L0 };
                let kappa = m.step(rl, false, 0.01);
                let x = [10.0 - 0.01 * f64::from(k), 8.0 + (0.05 * f64::from(k)).sin()];
                {
                    let (t1, t2) = mpc.targets_mut();
                    for j in 0..10 {
                        t1[2 * j] = x[0] + 0.1 * j as f64;
                        t1[2 * j + 1] = 8.0;
                        t2[2 * j] = x[0];
                        t2[2 * j + 1] = 5.0 + 0.01 * f64::from(k);
                    }
                }
                let o = mpc.step(&x, &[5.0], kappa, (100.0, 100.0)).unwrap();
                assert_eq!(o.condition.to_bits(), mpc.condition().to_bits());
                out.push((o.u_d.to_bits(), o.u_a.to_bits(), o.condition.to_bits(), o.recomputed));
            }
        }
        (out, mpc.gain_cache_stats())
    }

    #[test]
    fn gain_table_leaves_outputs_bit_identical_and_hits() {
        let (plain, s0) = ramp_twice(0);
        let (cached, s1) = ramp_twice(MpcSettings::default().gain_cache_entries);
        assert_eq!(plain.len(), cached.len());
        for (k, (a, b)) in plain.iter().zip(&cached).enumerate() {
            assert_eq!((a.0, a.1, a.2), (b.0, b.1, b.2), "step {k}: outputs differ with the gain table");
        }
        // Without the table both passes solve on every κ change; with it only the first pass does.
        let solves = |v: &[(u64, u64, u64, bool)]| v.iter().filter(|o| o.3).count();
        let (first, second) = cached.split_at(800);
        assert_eq!(solves(second), 0, "second pass must find every κ in the table");
        // The first pass already finds a few: κ returns to exactly Λ (the snap of eq. 10).
        assert!(solves(first) <= solves(&plain[..800]));
        assert_eq!(solves(&plain[800..]), solves(&plain[..800]));
        assert!(solves(first) > 500, "the ramps change κ on most steps: {}", solves(first));
        assert_eq!(s0.hits, 0);
        assert_eq!(s1.misses as usize, solves(first));
        assert!(s1.hits as usize >= solves(first) - 1, "{s1:?}");
        assert_eq!(s1.evictions, 0);
    }

    #[test]
    fn gain_rows_and_condition_follow_the_weights_in_use() {
        let d = discretise(&longitudinal_continuous(), 0.01).unwrap();
        let mut mpc = NashMpc::new(d.clone(), MpcSettings::default()).unwrap();
        let mut fresh =
            NashMpc::new(d.clone(), MpcSettings { gain_cache_entries: 0, ..MpcSettings::default() }).unwrap();
        let (x, w, lam) = ([10.0, 8.0], [5.0], (100.0, 100.0));
        mpc.step(&x, &w, (0.1, 0.0), lam).unwrap();
        mpc.step(&x, &w, (0.03, 0.07), lam).unwrap();
        // Back to (0.1, 0): a hit; the solver still holds the (0.03, 0.07) solve, gain_rows() the hit.
        let hit = mpc.step(&x, &w, (0.1, 0.0), lam).unwrap();
        assert!(!hit.recomputed);
        fresh.step(&x, &w, (0.1, 0.0), lam).unwrap();
        assert_eq!(mpc.gain_rows().as_slice(), fresh.gain_rows().as_slice());
        assert_eq!(mpc.condition().to_bits(), fresh.condition().to_bits());
        assert_ne!(mpc.solver().gain_rows().as_slice(), mpc.gain_rows().as_slice());
        // A new model clears the table: the same weights are solved again.
        mpc.set_model(d).unwrap();
        assert!(mpc.step(&x, &w, (0.1, 0.0), lam).unwrap().recomputed);
        assert_eq!(mpc.gain_cache_stats().entries, 1);
        // invalidate() keeps the table: the next step is a lookup, not a solve.
        mpc.invalidate();
        assert!(!mpc.step(&x, &w, (0.1, 0.0), lam).unwrap().recomputed);
        assert_eq!(mpc.gain_cache_stats().hits, 2);
    }

    #[test]
    fn settings_files_without_the_gain_table_field_still_parse() {
        let s: crate::LongitudinalSettings = toml::from_str("lambda = [100.0, 100.0]\n[mpc]\nnp = 10\n").unwrap();
        assert_eq!(s.mpc.gain_cache_entries, DEFAULT_GAIN_CACHE_ENTRIES);
        let s: MpcSettings = toml::from_str("gain_cache_entries = 0").unwrap();
        assert_eq!(s, MpcSettings { gain_cache_entries: 0, ..MpcSettings::default() });
    }

    #[test]
    fn oversized_gain_table_is_a_setting_error() {
        let d = discretise(&longitudinal_continuous(), 0.01).unwrap();
        let s = MpcSettings { gain_cache_entries: MAX_GAIN_CACHE_ENTRIES + 1, ..MpcSettings::default() };
        assert!(matches!(NashMpc::new(d, s), Err(ControllerError::Setting { name: "mpc.gain_cache_entries", .. })));
    }

    #[test]
    fn rejects_nan_state() {
        let d = discretise(&longitudinal_continuous(), 0.01).unwrap();
        let mut mpc = NashMpc::new(d, MpcSettings::default()).unwrap();
        assert!(matches!(
            mpc.step(&[f64::NAN, 1.0], &[1.0], (0.1, 0.0), (1.0, 1.0)),
            Err(ControllerError::Input { .. })
        ));
    }
}
