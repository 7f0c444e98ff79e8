//! Open-loop Nash equilibrium of the two-player MPC game (section 4.3, eqs. 19–28).
//!
//! Player i minimises V_i = ‖Z − T_i‖²_{Q_i} + ‖U_i‖²_{R_i} (eq. 17) with Z = Ψx + Θ₁U₁ + Θ₂U₂ + ΞD (eq. 11).
//! Its best response to the other player is U_i = F_i ε_i (eq. 22) with ε_i from eq. 19. F_i is computed as in
//! eq. 28 — the least-squares solution of [S_Q Θ_i; S_R] F = [S_Q; 0] on the square-root factors — with an
//! in-place Householder QR, never through the normal equations Θᵀ Q Θ + R. The equilibrium is eq. 25:
//! U* = [I − L]⁻¹ M e with M = diag(F₁, F₂), L = [[0, −F₁Θ₂], [−F₂Θ₁, 0]] and
//! e = [T₁ − Ψx − ΞD; T₂ − Ψx − ΞD]. I − L = [[I, F₁Θ₂], [F₂Θ₁, I]] is inverted through its Schur complement
//! S = I − F₂Θ₁F₁Θ₂ (det(I − L) = det S; LU with partial pivoting); its exact 1-norm condition number is
//! reported and a singular or too ill-conditioned I − L is an error (never NaN). Only the rows of K giving the
//! first input of each player (eq. 26) are formed per solve; [`NashSolver::full_gain`] gives all of K.
//!
//! Q_i is diagonal (q_i = diag(κ_i, λ_i) repeated over the horizon) and R_i = r_i·I, as in the paper.
//! [`NashSolver::solve`] allocates nothing: every buffer is sized at construction.
//! [`best_response`] iterates eq. 22 and exists only to validate the closed form.

use nalgebra::DMatrix;

/// Errors of the equilibrium computation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NashError {
    /// I − L(k) is singular or its condition number exceeds the limit: no unique equilibrium (Theorem 1).
    #[error("I - L is singular (1-norm condition number {condition:e} > limit {limit:e}): no unique Nash equilibrium")]
    Singular {
        /// 1-norm condition number (∞ when a pivot vanished).
        condition: f64,
        /// The configured limit.
        limit: f64,
    },
    /// The least-squares factor of player `player` is rank deficient (R_i must be positive definite).
    #[error("player {player}: [S_Q Θ; S_R] is rank deficient (r must be > 0)")]
    RankDeficient {
        /// 1 or 2.
        player: usize,
    },
    /// Weights must be finite, Q ≥ 0 and r > 0.
    #[error("invalid weight {name} = {value}")]
    Weight {
        /// Which weight.
        name: &'static str,
        /// Value.
        value: f64,
    },
    /// Dimensions do not match the solver.
    #[error("dimension mismatch: {0}")]
    Dimension(&'static str),
}

/// Preallocated workspace for eq. 25 / eq. 28.
#[derive(Debug, Clone)]
pub struct NashSolver {
    nz: usize,
    m1: usize,
    m2: usize,
    /// Limit on the 1-norm condition number of I − L above which it is reported singular.
    pub max_condition: f64,
    ls: LsWork,
    f1: DMatrix<f64>,
    f2: DMatrix<f64>,
    a12: DMatrix<f64>,
    b21: DMatrix<f64>,
    schur: DMatrix<f64>,
    piv: Vec<usize>,
    inv: DMatrix<f64>,
    rows: DMatrix<f64>,
    condition: f64,
}

/// Buffers of one least-squares solve (Householder QR, explicit thin Q).
#[derive(Debug, Clone)]
struct LsWork {
    a: Vec<f64>,
    v: Vec<f64>,
    beta: Vec<f64>,
    q: Vec<f64>,
    /// One dot product per column of a reflection's update (accumulated side by side).
    dots: Vec<f64>,
}

impl NashSolver {
    /// Workspace for N_p·p = `nz` outputs and `m1`, `m2` stacked inputs (N_u·l) of the two players.
    pub fn new(nz: usize, m1: usize, m2: usize, max_condition: f64) -> Self {
        let mm = m1.max(m2);
        let rows = nz + mm;
        let m = m1 + m2;
        Self {
            nz,
            m1,
            m2,
            max_condition,
            ls: LsWork {
                a: vec![0.0; rows * mm],
                v: vec![0.0; rows * mm],
                beta: vec![0.0; mm],
                q: vec![0.0; rows * mm],
                dots: vec![0.0; mm.max(nz)],
            },
            f1: DMatrix::zeros(m1, nz),
            f2: DMatrix::zeros(m2, nz),
            a12: DMatrix::zeros(m1, m2),
            b21: DMatrix::zeros(m2, m1),
            schur: DMatrix::zeros(m2, m2),
            piv: vec![0; m2],
            inv: DMatrix::zeros(m, m),
            rows: DMatrix::zeros(2, 2 * nz),
            condition: f64::NAN,
        }
    }

    /// The rows of K(k) = [I − L]⁻¹M (Theorem 1) that give the first input of each player (rows 0 and m1;
    /// eq. 26 with l = 1): a 2 × 2·nz matrix, valid after a successful solve.
    pub fn gain_rows(&self) -> &DMatrix<f64> {
        &self.rows
    }
    /// The whole K(k) = [I − L]⁻¹ M (m1 + m2 rows, 2·nz columns). Allocates; for validation.
    pub fn full_gain(&self) -> DMatrix<f64> {
        let (m1, m2, nz) = (self.m1, self.m2, self.nz);
        let mut k = DMatrix::zeros(m1 + m2, 2 * nz);
        k.view_mut((0, 0), (m1 + m2, nz)).copy_from(&(self.inv.columns(0, m1) * &self.f1));
        k.view_mut((0, nz), (m1 + m2, nz)).copy_from(&(self.inv.columns(m1, m2) * &self.f2));
        k
    }
    /// [I − L]⁻¹ from the last solve.
    pub fn inverse(&self) -> &DMatrix<f64> {
        &self.inv
    }
    /// F₁ of eq. 28.
    pub fn f1(&self) -> &DMatrix<f64> {
        &self.f1
    }
    /// F₂ of eq. 28.
    pub fn f2(&self) -> &DMatrix<f64> {
        &self.f2
    }
    /// 1-norm condition number of I − L from the last solve.
    pub fn condition(&self) -> f64 {
        self.condition
    }

    /// Computes F₁, F₂ (eq. 28), checks I − L, and forms the first-input rows of K (eqs. 25–26).
    /// `q1`, `q2` are the diagonals of Q₁, Q₂. Returns the 1-norm condition number of I − L.
    pub fn solve(
        &mut self,
        theta1: &DMatrix<f64>,
        theta2: &DMatrix<f64>,
        q1: &[f64],
        q2: &[f64],
        r1: f64,
        r2: f64,
    ) -> Result<f64, NashError> {
        let nz = self.nz;
        if theta1.shape() != (nz, self.m1) || theta2.shape() != (nz, self.m2) || q1.len() != nz || q2.len() != nz {
            return Err(NashError::Dimension("theta/q do not match the solver's nz, m1, m2"));
        }
        for (name, r) in [("r1", r1), ("r2", r2)] {
            if !(r.is_finite() && r > 0.0) {
                return Err(NashError::Weight { name, value: r });
            }
        }
        for (name, q) in [("q1", q1), ("q2", q2)] {
            if let Some(&v) = q.iter().find(|v| !(v.is_finite() && **v >= 0.0)) {
                return Err(NashError::Weight { name, value: v });
            }
        }
        least_squares_gain(theta1, q1, r1, &mut self.ls, &mut self.f1)
            .map_err(|()| NashError::RankDeficient { player: 1 })?;
        least_squares_gain(theta2, q2, r2, &mut self.ls, &mut self.f2)
            .map_err(|()| NashError::RankDeficient { player: 2 })?;
        self.form_equilibrium(theta1, theta2)
    }

    /// I − L = [[I, A], [B, I]] with A = F₁Θ₂, B = F₂Θ₁; its inverse by the Schur complement S = I − BA:
    /// [[I + A S⁻¹B, −A S⁻¹], [−S⁻¹B, S⁻¹]]. det(I − L) = det S, so S singular ⇔ I − L singular.
    fn form_equilibrium(&mut self, theta1: &DMatrix<f64>, theta2: &DMatrix<f64>) -> Result<f64, NashError> {
        let (m1, m2, nz) = (self.m1, self.m2, self.nz);
        let limit = self.max_condition;
        matmul(&self.f1, theta2, &mut self.a12);
        matmul(&self.f2, theta1, &mut self.b21);
        // S = I − B A.
        matmul(&self.b21, &self.a12, &mut self.schur);
        for v in self.schur.iter_mut() {
            *v = -*v;
        }
        for i in 0..m2 {
            self.schur[(i, i)] += 1.0;
        }
        if !lu_in_place(&mut self.schur, &mut self.piv) {
            self.condition = f64::INFINITY;
            return Err(NashError::Singular { condition: f64::INFINITY, limit });
        }
        // S⁻¹ into the bottom-right block of inv: the m2 solves S x = e_c side by side.
        let m = m1 + m2;
        {
            let right = &mut self.inv.as_mut_slice()[m1 * m..];
            for (c, col) in right.chunks_exact_mut(m).enumerate() {
                let x = &mut col[m1..];
                x.fill(0.0);
                x[c] = 1.0;
                for (k, &p) in self.piv.iter().enumerate() {
                    x.swap(k, p);
                }
            }
            lu_solve_columns(&self.schur, right, m, m1);
        }
        // X21 = −S⁻¹B, X12 = −A S⁻¹, X11 = I − A X21, column by column on column-major slices. Each element
        // is the same sum in the same order (k ascending, from 0 or from δ_rc) as the textbook triple loop.
        let (a12, b21) = (self.a12.as_slice(), self.b21.as_slice());
        let (left, right) = self.inv.as_mut_slice().split_at_mut(m1 * m);
        for (c, col) in left.chunks_exact_mut(m).enumerate() {
            let x21 = &mut col[m1..];
            x21.fill(0.0);
            for (k, sk) in right.chunks_exact(m).enumerate() {
                let bkc = b21[k + c * m2];
                for (x, s) in x21.iter_mut().zip(&sk[m1..]) {
                    *x += s * bkc;
                }
            }
            for x in x21.iter_mut() {
                *x = -*x;
            }
        }
        for col in right.chunks_exact_mut(m) {
            let (x12, sinv) = col.split_at_mut(m1);
            x12.fill(0.0);
            for (ak, skc) in a12.chunks_exact(m1).zip(sinv.iter()) {
                for (x, a) in x12.iter_mut().zip(ak) {
                    *x += a * skc;
                }
            }
            for x in x12.iter_mut() {
                *x = -*x;
            }
        }
        for (c, col) in left.chunks_exact_mut(m).enumerate() {
            let (x11, x21) = col.split_at_mut(m1);
            x11.fill(0.0);
            x11[c] = 1.0;
            for (ak, xkc) in a12.chunks_exact(m1).zip(x21.iter()) {
                for (x, a) in x11.iter_mut().zip(ak) {
                    *x -= a * xkc;
                }
            }
        }
        // ‖I − L‖₁ · ‖(I − L)⁻¹‖₁.
        let mut norm = 0.0f64;
        for c in 0..m1 {
            norm = norm.max(1.0 + (0..m2).map(|r| self.b21[(r, c)].abs()).sum::<f64>());
        }
        for c in 0..m2 {
            norm = norm.max(1.0 + (0..m1).map(|r| self.a12[(r, c)].abs()).sum::<f64>());
        }
        let cond = norm * one_norm(&self.inv);
        self.condition = cond;
        if !(cond.is_finite() && cond <= limit) {
            return Err(NashError::Singular { condition: cond, limit });
        }
        // First-input rows of K = inv · diag(F₁, F₂): row r of inv times the columns of F₁ and F₂, each dot
        // product summed in index order.
        for (out_row, r) in [(0usize, 0usize), (1, m1)] {
            for c in 0..nz {
                let f1c = &self.f1.as_slice()[c * m1..(c + 1) * m1];
                let f2c = &self.f2.as_slice()[c * m2..(c + 1) * m2];
                let inv = self.inv.as_slice();
                let mut s1 = 0.0;
                for (j, f) in f1c.iter().enumerate() {
                    s1 += inv[r + j * m] * f;
                }
                let mut s2 = 0.0;
                for (j, f) in f2c.iter().enumerate() {
                    s2 += inv[r + (m1 + j) * m] * f;
                }
                self.rows[(out_row, c)] = s1;
                self.rows[(out_row, nz + c)] = s2;
            }
        }
        Ok(cond)
    }
}

/// out = a · b (no allocation; shapes must match).
fn matmul(a: &DMatrix<f64>, b: &DMatrix<f64>, out: &mut DMatrix<f64>) {
    let (n, k) = a.shape();
    let m = b.ncols();
    let (a, b) = (a.as_slice(), b.as_slice());
    let o = out.as_mut_slice();
    for c in 0..m {
        let oc = &mut o[c * n..(c + 1) * n];
        oc.fill(0.0);
        for j in 0..k {
            let bj = b[j + c * k];
            if bj != 0.0 {
                let aj = &a[j * n..(j + 1) * n];
                for (x, y) in oc.iter_mut().zip(aj) {
                    *x += bj * y;
                }
            }
        }
    }
}

/// F = [S_Q Θ; √r I]⁺ [S_Q; 0] (eq. 28). Householder QR A = Q₁R, A⁺ = R⁻¹Q₁ᵀ, so F = R⁻¹ (Q₁ᵀ[S_Q; 0]) =
/// R⁻¹ Q₁,topᵀ S_Q with Q₁ accumulated explicitly — a least-squares solve on the square-root factors, never
/// ΘᵀQΘ + R. A and Q₁ are kept row-major so that a reflection updates all columns of a row side by side (the
/// sums per column are still formed one row after the other, see [`reflect`]); no allocation. Err when R is
/// numerically singular.
fn least_squares_gain(theta: &DMatrix<f64>, q: &[f64], r: f64, w: &mut LsWork, f: &mut DMatrix<f64>) -> Result<(), ()> {
    let (nz, m) = theta.shape();
    let rows = nz + m;
    let sr = r.sqrt();
    let th = theta.as_slice();
    let (a, v, beta, qm) = (&mut w.a[..rows * m], &mut w.v[..rows * m], &mut w.beta[..m], &mut w.q[..rows * m]);
    let dots = &mut w.dots[..];
    // A = [S_Q Θ; √r I], row-major: A[i, c] = a[i·m + c]; √q_i once per row (kept in `dots` for F below).
    for (s, qi) in dots[..nz].iter_mut().zip(q) {
        *s = qi.sqrt();
    }
    for (i, row) in a.chunks_exact_mut(m).enumerate() {
        for (c, x) in row.iter_mut().enumerate() {
            *x = if i < nz {
                dots[i] * th[i + c * nz]
            } else if i - nz == c {
                sr
            } else {
                0.0
            };
        }
    }
    let scale = a.iter().fold(0.0f64, |s, x| s.max(x.abs()));
    for j in 0..m {
        let norm = (j..rows).map(|i| a[i * m + j]).map(|x| x * x).sum::<f64>().sqrt();
        if norm.is_nan() || norm <= f64::EPSILON * scale * rows as f64 {
            return Err(());
        }
        let ajj = a[j * m + j];
        let alpha = if ajj >= 0.0 { -norm } else { norm };
        let vj = &mut v[j * rows..(j + 1) * rows];
        vj[..j].fill(0.0);
        for (i, x) in vj.iter_mut().enumerate().skip(j) {
            *x = a[i * m + j];
        }
        vj[j] -= alpha;
        let vtv: f64 = vj[j..].iter().map(|x| x * x).sum();
        beta[j] = if vtv > 0.0 { 2.0 / vtv } else { 0.0 };
        reflect(vj, beta[j], j, a, m, dots);
    }
    // Q₁ = H₀ … H_{m−1} [I_m; 0], accumulated backwards (row-major, rows × m).
    qm.fill(0.0);
    for c in 0..m {
        qm[c * m + c] = 1.0;
    }
    for j in (0..m).rev() {
        reflect(&v[j * rows..(j + 1) * rows], beta[j], j, qm, m, dots);
    }
    // F[:, c] = R⁻¹ (√q_c · Q₁[c, :]ᵀ): back substitution for all nz columns side by side (row i of every
    // column, then row i − 1, …), each column's operations in the textbook order.
    let fs = f.as_mut_slice();
    let sq = &mut dots[..nz];
    for (s, qc) in sq.iter_mut().zip(q) {
        *s = qc.sqrt();
    }
    for i in (0..m).rev() {
        let ri = &a[i * m..(i + 1) * m];
        let d = ri[i];
        for (c, fc) in fs.chunks_exact_mut(m).enumerate() {
            let mut s = sq[c] * qm[c * m + i];
            for (rik, fk) in ri[i + 1..].iter().zip(&fc[i + 1..]) {
                s -= rik * fk;
            }
            fc[i] = s / d;
        }
    }
    Ok(())
}

/// Applies the Householder reflection I − β v vᵀ (v zero above row `j`) to columns `j..m` of the row-major
/// `rows × m` matrix `a`: y ← y − (β Σ_{i≥j} v_i y_i) v for every column y. The dot products of all columns are
/// accumulated side by side, one row after the other, each in ascending i from −0.0 exactly as `Iterator::sum`
/// does it, so the result is bit-identical to one `sum()` per column, while the columns' sums run in parallel.
fn reflect(v: &[f64], beta: f64, j: usize, a: &mut [f64], m: usize, dots: &mut [f64]) {
    let dots = &mut dots[j..m];
    dots.fill(-0.0);
    for (vi, row) in v.iter().zip(a.chunks_exact(m)).skip(j) {
        for (d, x) in dots.iter_mut().zip(&row[j..]) {
            *d += vi * x;
        }
    }
    for d in dots.iter_mut() {
        *d *= beta;
    }
    for (vi, row) in v.iter().zip(a.chunks_exact_mut(m)).skip(j) {
        for (y, s) in row[j..].iter_mut().zip(dots.iter()) {
            *y -= s * vi;
        }
    }
}

fn one_norm(a: &DMatrix<f64>) -> f64 {
    (0..a.ncols()).map(|c| a.column(c).iter().map(|x| x.abs()).sum::<f64>()).fold(0.0, f64::max)
}

/// LU with partial pivoting in place; false when a pivot is (numerically) zero.
fn lu_in_place(a: &mut DMatrix<f64>, piv: &mut [usize]) -> bool {
    let n = a.nrows();
    let scale = a.iter().fold(0.0f64, |s, x| s.max(x.abs()));
    for k in 0..n {
        let mut p = k;
        for i in (k + 1)..n {
            if a[(i, k)].abs() > a[(p, k)].abs() {
                p = i;
            }
        }
        piv[k] = p;
        if a[(p, k)].is_nan() || a[(p, k)].abs() <= 64.0 * f64::EPSILON * scale {
            return false;
        }
        if p != k {
            a.swap_rows(k, p);
        }
        let d = a[(k, k)];
        for i in (k + 1)..n {
            a[(i, k)] /= d;
            let lik = a[(i, k)];
            for j in (k + 1)..n {
                a[(i, j)] -= lik * a[(k, j)];
            }
        }
    }
    true
}

/// [`lu_solve`] for several already permuted right-hand sides at once: column c is `cols[c·stride + off ..][..n]`.
/// Row i of every column, then row i + 1, …; each column's operations are those of [`lu_solve`], in its order.
fn lu_solve_columns(lu: &DMatrix<f64>, cols: &mut [f64], stride: usize, off: usize) {
    let n = lu.nrows();
    let a = lu.as_slice();
    for i in 0..n {
        for col in cols.chunks_exact_mut(stride) {
            let x = &mut col[off..off + n];
            let mut s = x[i];
            for (j, xj) in x[..i].iter().enumerate() {
                s -= a[i + j * n] * xj;
            }
            x[i] = s;
        }
    }
    for i in (0..n).rev() {
        let d = a[i + i * n];
        for col in cols.chunks_exact_mut(stride) {
            let x = &mut col[off..off + n];
            let mut s = x[i];
            for (j, xj) in x.iter().enumerate().skip(i + 1) {
                s -= a[i + j * n] * xj;
            }
            x[i] = s / d;
        }
    }
}

/// One solve L U x = P b in place (the reference for [`lu_solve_columns`]).
#[cfg(test)]
fn lu_solve(lu: &DMatrix<f64>, piv: &[usize], x: &mut [f64]) {
    let n = lu.nrows();
    for (k, &p) in piv.iter().enumerate().take(n) {
        x.swap(k, p);
    }
    // Same operations in the same order as x[i] -= L[i, j]·x[j] (j ascending), in a register.
    let a = lu.as_slice();
    for i in 0..n {
        let mut s = x[i];
        for (j, xj) in x[..i].iter().enumerate() {
            s -= a[i + j * n] * xj;
        }
        x[i] = s;
    }
    for i in (0..n).rev() {
        let mut s = x[i];
        for (j, xj) in x.iter().enumerate().skip(i + 1) {
            s -= a[i + j * n] * xj;
        }
        x[i] = s / a[i + i * n];
    }
}

/// Cost V_i of eq. 17 for stacked outputs Z, target T_i, diagonal Q_i, input U_i and r_i.
pub fn cost(z: &DMatrix<f64>, t: &DMatrix<f64>, q: &[f64], u: &DMatrix<f64>, r: f64) -> f64 {
    let track: f64 = (0..z.nrows()).map(|i| q[i] * (z[i] - t[i]).powi(2)).sum();
    track + r * u.iter().map(|x| x * x).sum::<f64>()
}

/// A game instance for validation: Θ₁, Θ₂, Q-diagonals, r's, and the free response e_i = T_i − Ψx − ΞD.
#[derive(Debug, Clone)]
pub struct Game {
    /// Θ₁.
    pub theta1: DMatrix<f64>,
    /// Θ₂.
    pub theta2: DMatrix<f64>,
    /// diag(Q₁).
    pub q1: Vec<f64>,
    /// diag(Q₂).
    pub q2: Vec<f64>,
    /// r₁.
    pub r1: f64,
    /// r₂.
    pub r2: f64,
    /// T₁ − Ψx − ΞD.
    pub e1: DMatrix<f64>,
    /// T₂ − Ψx − ΞD.
    pub e2: DMatrix<f64>,
}

impl Game {
    /// V_i at (U₁, U₂), with Z − T_i = Θ₁U₁ + Θ₂U₂ − e_i.
    pub fn cost(&self, player: usize, u1: &DMatrix<f64>, u2: &DMatrix<f64>) -> f64 {
        let z = &self.theta1 * u1 + &self.theta2 * u2;
        if player == 1 { cost(&z, &self.e1, &self.q1, u1, self.r1) } else { cost(&z, &self.e2, &self.q2, u2, self.r2) }
    }
}

/// Iterated best responses (eq. 22, Gauss–Seidel) for validation only. Returns the last iterate and whether
/// the step fell below `tol` within `max_iter` iterations. Allocates freely.
pub fn best_response(g: &Game, tol: f64, max_iter: usize) -> Result<(DMatrix<f64>, DMatrix<f64>, bool), NashError> {
    let nz = g.theta1.nrows();
    let (m1, m2) = (g.theta1.ncols(), g.theta2.ncols());
    let mut s = NashSolver::new(nz, m1, m2, f64::INFINITY);
    // F_i only (the equilibrium check is not needed here).
    least_squares_gain(&g.theta1, &g.q1, g.r1, &mut s.ls, &mut s.f1)
        .map_err(|()| NashError::RankDeficient { player: 1 })?;
    least_squares_gain(&g.theta2, &g.q2, g.r2, &mut s.ls, &mut s.f2)
        .map_err(|()| NashError::RankDeficient { player: 2 })?;
    let mut u1 = DMatrix::zeros(m1, 1);
    let mut u2 = DMatrix::zeros(m2, 1);
    for _ in 0..max_iter {
        let n1 = &s.f1 * (&g.e1 - &g.theta2 * &u2);
        let n2 = &s.f2 * (&g.e2 - &g.theta1 * &n1);
        let step = (&n1 - &u1).amax().max((&n2 - &u2).amax());
        u1 = n1;
        u2 = n2;
        if step < tol {
            return Ok((u1, u2, true));
        }
    }
    Ok((u1, u2, false))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn side_by_side_lu_solves_equal_single_solves_bit_for_bit() {
        let n = 7;
        let mut a =
            DMatrix::from_fn(n, n, |i, j| ((i * 7 + j * 3) % 11) as f64 / 3.0 - 1.5 + if i == j { 0.2 } else { 0.0 });
        let mut piv = vec![0; n];
        assert!(lu_in_place(&mut a, &mut piv));
        // Three right-hand sides in a strided buffer (stride 10, offset 2), permuted as lu_solve does.
        let rhs = |c: usize| (0..n).map(|i| ((i + 2 * c) % 5) as f64 - 1.7).collect::<Vec<_>>();
        let mut buf = vec![0.0; 30];
        for c in 0..3 {
            let mut x = rhs(c);
            for (k, &p) in piv.iter().enumerate() {
                x.swap(k, p);
            }
            buf[c * 10 + 2..c * 10 + 2 + n].copy_from_slice(&x);
        }
        lu_solve_columns(&a, &mut buf, 10, 2);
        for c in 0..3 {
            let mut x = rhs(c);
            lu_solve(&a, &piv, &mut x);
            let got: Vec<u64> = buf[c * 10 + 2..c * 10 + 2 + n].iter().map(|v| v.to_bits()).collect();
            assert_eq!(got, x.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), "column {c}");
        }
    }

    fn closed_form(g: &Game) -> Result<(DMatrix<f64>, DMatrix<f64>, f64), NashError> {
        let nz = g.theta1.nrows();
        let (m1, m2) = (g.theta1.ncols(), g.theta2.ncols());
        let mut s = NashSolver::new(nz, m1, m2, 1e12);
        let cond = s.solve(&g.theta1, &g.theta2, &g.q1, &g.q2, g.r1, g.r2)?;
        let mut e = DMatrix::zeros(2 * nz, 1);
        e.view_mut((0, 0), (nz, 1)).copy_from(&g.e1);
        e.view_mut((nz, 0), (nz, 1)).copy_from(&g.e2);
        let k = s.full_gain();
        // The first-input rows the controller uses are rows 0 and m1 of the full K.
        assert!((s.gain_rows().row(0) - k.row(0)).amax() < 1e-12 && (s.gain_rows().row(1) - k.row(m1)).amax() < 1e-12);
        let u = k * e;
        Ok((u.rows(0, m1).into_owned(), u.rows(m1, m2).into_owned(), cond))
    }

    fn game_strategy() -> impl Strategy<Value = Game> {
        (2usize..7, 1usize..4, 1usize..4).prop_flat_map(|(nz, m1, m2)| {
            (
                proptest::collection::vec(-1.0f64..1.0, nz * m1),
                proptest::collection::vec(-1.0f64..1.0, nz * m2),
                proptest::collection::vec(0.0f64..2.0, nz),
                proptest::collection::vec(0.0f64..2.0, nz),
                0.2f64..3.0,
                0.2f64..3.0,
                proptest::collection::vec(-2.0f64..2.0, nz),
                proptest::collection::vec(-2.0f64..2.0, nz),
            )
                .prop_map(move |(t1, t2, q1, q2, r1, r2, e1, e2)| Game {
                    theta1: DMatrix::from_vec(nz, m1, t1),
                    theta2: DMatrix::from_vec(nz, m2, t2),
                    q1,
                    q2,
                    r1,
                    r2,
                    e1: DMatrix::from_vec(nz, 1, e1),
                    e2: DMatrix::from_vec(nz, 1, e2),
                })
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]

        /// Eq. 25 equals the fixed point of iterated best responses (eq. 22) on every game where the
        /// iteration converges (well-posed: spectral radius of L below 1).
        #[test]
        fn closed_form_equals_best_response(g in game_strategy()) {
            let (u1, u2, _) = closed_form(&g).unwrap();
            let (b1, b2, converged) = best_response(&g, 1e-14, 20_000).unwrap();
            prop_assume!(converged);
            prop_assert!((&u1 - &b1).amax() < 1e-9, "{u1} vs {b1}");
            prop_assert!((&u2 - &b2).amax() < 1e-9, "{u2} vs {b2}");
        }

        /// No player lowers its own cost by a unilateral change of its input sequence.
        #[test]
        fn no_profitable_unilateral_deviation(g in game_strategy(), seed in proptest::collection::vec(-1.0f64..1.0, 8), scale in 1e-4f64..1.0) {
            let (u1, u2, _) = closed_form(&g).unwrap();
            let v1 = g.cost(1, &u1, &u2);
            let v2 = g.cost(2, &u1, &u2);
            let d1 = DMatrix::from_fn(u1.nrows(), 1, |i, _| scale * seed[i % 8]);
            let d2 = DMatrix::from_fn(u2.nrows(), 1, |i, _| scale * seed[(i + 3) % 8]);
            prop_assert!(g.cost(1, &(&u1 + &d1), &u2) >= v1 - 1e-12 * (1.0 + v1));
            prop_assert!(g.cost(2, &u1, &(&u2 + &d2)) >= v2 - 1e-12 * (1.0 + v2));
        }
    }

    #[test]
    fn normal_equations_agree_on_a_well_conditioned_case() {
        // F = (ΘᵀQΘ + R)⁻¹ΘᵀQ (eq. 22) must equal the square-root least squares (eq. 28).
        let theta = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.5, 1.0, 0.2, 0.3]);
        let q = [1.0, 0.5, 2.0];
        let mut s = NashSolver::new(3, 2, 2, 1e12);
        s.solve(&theta, &theta, &q, &q, 1.0, 1.0).unwrap();
        let qm = DMatrix::from_diagonal(&nalgebra::DVector::from_row_slice(&q));
        let normal = (theta.transpose() * &qm * &theta + DMatrix::identity(2, 2)).try_inverse().unwrap()
            * theta.transpose()
            * &qm;
        assert!((s.f1() - normal).amax() < 1e-13);
    }

    #[test]
    fn singular_i_minus_l_is_reported() {
        // Scalar inputs, two outputs: Θ₁ = [1, 1]ᵀ, Θ₂ = [4, 1]ᵀ, Q₁ = diag(1, 0), Q₂ = diag(0, 1), r = 1:
        // det P = (1 + 1)(1 + 1) − (Θ₁ᵀQ₁Θ₂)(Θ₂ᵀQ₂Θ₁) = 4 − 4·1 = 0.
        let t1 = DMatrix::from_column_slice(2, 1, &[1.0, 1.0]);
        let t2 = DMatrix::from_column_slice(2, 1, &[4.0, 1.0]);
        let mut s = NashSolver::new(2, 1, 1, 1e12);
        let err = s.solve(&t1, &t2, &[1.0, 0.0], &[0.0, 1.0], 1.0, 1.0).unwrap_err();
        assert!(matches!(err, NashError::Singular { .. }), "{err}");
        assert!(!s.gain_rows().iter().any(|v| v.is_nan()));
        // A nearby regular game is solved and reports a large but finite condition number.
        let t2 = DMatrix::from_column_slice(2, 1, &[3.9, 1.0]);
        let cond = s.solve(&t1, &t2, &[1.0, 0.0], &[0.0, 1.0], 1.0, 1.0).unwrap();
        assert!(cond.is_finite() && cond > 10.0, "{cond}");
    }

    #[test]
    fn rejects_bad_weights() {
        let t = DMatrix::from_column_slice(2, 1, &[1.0, 1.0]);
        let mut s = NashSolver::new(2, 1, 1, 1e12);
        assert!(matches!(s.solve(&t, &t, &[1.0, 1.0], &[1.0, 1.0], 0.0, 1.0), Err(NashError::Weight { .. })));
        assert!(matches!(s.solve(&t, &t, &[f64::NAN, 1.0], &[1.0, 1.0], 1.0, 1.0), Err(NashError::Weight { .. })));
    }
}
