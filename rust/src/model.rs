//! The equations of motion for N modes, written once (docs/model §4–§6, §9.4–§9.6).
//!
//! [`Coefficients`] holds everything that depends on the kinematics (L, V, a) at one instant;
//! it is evaluated once per right-hand-side stage, in place. [`accelerations`] is the one place
//! where the equations of motion are written; the deterministic model, the stochastic drift, its
//! Gaussian expectation (in [`Dual`](crate::real::Dual) numbers, which give E\[c\] and B in one
//! pass) and the Monte Carlo integrator (in [`Lanes`](crate::real::Lanes)) all call it, and
//! differ only in how they supply the sway (v₀, v̇₀, v̈₀) and the stretching forces.
//!
//! Every kernel is generic over the arithmetic `T` and over the mode count as a constant `N`
//! (`N = 0`: the count is read at run time, for the rare N > [`MAX_FIXED_MODES`]).

// Index loops over small matrices read like the equations they implement.
#![allow(clippy::needless_range_loop)]

use crate::error::Result;
use crate::excitation::Sway;
use crate::galerkin::ModeSet;
use crate::params::{Formulation, Params};
use crate::real::Real;
use crate::travel::Kinematics;

/// Mode counts with their own compiled kernels (1..=8); larger counts run the same code with
/// the count read at run time.
pub const MAX_FIXED_MODES: usize = 8;

/// The mode count a kernel runs with: the constant `N`, or the coefficients' own for `N = 0`.
#[inline(always)]
pub fn mode_count<const N: usize>(c: &Coefficients) -> usize {
    if N > 0 {
        N
    } else {
        c.n
    }
}

/// What the equations of motion read at one instant, in one contiguous block (so that Monte
/// Carlo streams through a table of them): offsets in units of f64 for N modes,
///
/// ```text
/// [stiffness N², damping N², κ/L N², C N², U(L) N, s N, 1/m_r N, e⁰ N, e¹ N, e² N,
///  c_d V a′ N, then the scalars of `Scalar`]
/// ```
///
/// It is the only copy of these numbers: [`Coefficients::update`] writes them here directly.
#[derive(Debug, Clone, Copy)]
pub struct Packed<'a> {
    n: usize,
    v: &'a [f64],
}

/// The N × N matrices at the start of a [`Packed`] block, in order.
#[derive(Debug, Clone, Copy)]
#[repr(usize)]
enum Matrix {
    Stiffness,
    Damping,
    KappaOverL,
    C,
}

const N_MATRICES: usize = 4;

/// The length-N vectors after the matrices of a [`Packed`] block, in order.
#[derive(Debug, Clone, Copy)]
#[repr(usize)]
enum Vector {
    EndValues,
    StrainQv,
    InvModalMass,
    E0,
    E1,
    E2,
    TmdMovingQ,
}

const N_VECTORS: usize = 7;

/// The scalars at the end of a [`Packed`] block.
#[derive(Debug, Clone, Copy)]
#[repr(usize)]
enum Scalar {
    WSquared,
    InverseLength,
    Axial,
    TmdStiffness,
    TmdDamping,
    InvTmdMass,
    InvSuspendedMass,
    W,
    BendingAtCar,
    TmdMovingV0,
    Moving,
}

const N_SCALARS: usize = 11;

impl<'a> Packed<'a> {
    /// The block length for N modes.
    #[inline(always)]
    pub fn len(n: usize) -> usize {
        N_MATRICES * n * n + N_VECTORS * n + N_SCALARS
    }

    /// A view of a block (as written by [`Coefficients::update`]).
    #[inline(always)]
    pub fn new(n: usize, v: &'a [f64]) -> Self {
        Packed {
            n,
            v: &v[..Self::len(n)],
        }
    }

    #[inline(always)]
    fn matrix(&self, k: Matrix, n: usize) -> &'a [f64] {
        let k = k as usize;
        &self.v[k * n * n..(k + 1) * n * n]
    }
    #[inline(always)]
    fn vector(&self, k: Vector, n: usize) -> &'a [f64] {
        let o = N_MATRICES * n * n + k as usize * n;
        &self.v[o..o + n]
    }
    #[inline(always)]
    fn scalar(&self, s: Scalar, n: usize) -> f64 {
        self.v[N_MATRICES * n * n + N_VECTORS * n + s as usize]
    }

    /// k_r δ_rn + K_rn (+ K^mov_rn and (1 − s) k a_r a_n of `"consistent"`), row-major [N/m].
    pub fn stiffness(&self) -> &'a [f64] {
        self.matrix(Matrix::Stiffness, self.n)
    }
    /// c̃_r δ_rn (+ the gyroscopic G_rn of `"consistent"`), row-major [N s/m].
    pub fn damping(&self) -> &'a [f64] {
        self.matrix(Matrix::Damping, self.n)
    }
    /// κ_rn / L, row-major [1/m²].
    pub fn kappa_over_l(&self) -> &'a [f64] {
        self.matrix(Matrix::KappaOverL, self.n)
    }
    /// w² [1/m²].
    pub fn w_squared(&self) -> f64 {
        self.scalar(Scalar::WSquared, self.n)
    }
    /// EA \[N\].
    pub fn axial_stiffness_n(&self) -> f64 {
        self.scalar(Scalar::Axial, self.n)
    }
}

/// The mode count of a [`Packed`] kernel: the constant `N`, or the block's own for `N = 0`.
#[inline(always)]
fn packed_modes<const N: usize>(c: &Packed<'_>) -> usize {
    if N > 0 {
        N
    } else {
        c.n
    }
}

/// A [`Packed`] block split into its parts, to be written.
struct PackedMut<'a> {
    matrices: [&'a mut [f64]; N_MATRICES],
    vectors: [&'a mut [f64]; N_VECTORS],
    scalars: &'a mut [f64],
}

impl<'a> PackedMut<'a> {
    #[inline(always)]
    fn split(n: usize, v: &'a mut [f64]) -> Self {
        let (mut matrix_part, scalars) = v.split_at_mut(N_MATRICES * n * n + N_VECTORS * n);
        let matrices = std::array::from_fn(|_| {
            let (m, rest) = std::mem::take(&mut matrix_part).split_at_mut(n * n);
            matrix_part = rest;
            m
        });
        let vectors = std::array::from_fn(|_| {
            let (x, rest) = std::mem::take(&mut matrix_part).split_at_mut(n);
            matrix_part = rest;
            x
        });
        PackedMut {
            matrices,
            vectors,
            scalars,
        }
    }
}

/// The coefficients of the N-mode equations at one instant (docs/model §9.4–§9.5): the modes
/// with their integrals, and what the equations of motion read, stored once as a [`Packed`]
/// block.
#[derive(Debug, Clone, Default)]
pub struct Coefficients {
    /// Number of modes N.
    pub n: usize,
    /// The modes and their integrals.
    pub modes: ModeSet,
    /// Whether the moving-cable terms are in (`"consistent"`), among them the TMD force's part
    /// c_d V (Σ a_n′ q_n + W_L′ v₀).
    pub moving: bool,
    /// The numbers the equations of motion read ([`Packed`]).
    packed: Vec<f64>,
}

impl Coefficients {
    /// The coefficients at the kinematics `kin`, roots searched cold.
    pub fn at(p: &Params, kin: Kinematics) -> Result<Self> {
        let mut c = Coefficients::default();
        c.update::<0>(p, kin, |_| None)?;
        Ok(c)
    }

    /// Recomputes the coefficients for `kin` in place (`guess(i)`: a start for root i, λL;
    /// `N`: `p.mode_count` as a constant, or 0 to read it from `p`).
    #[inline(always)]
    pub fn update<const N: usize>(
        &mut self,
        p: &Params,
        kin: Kinematics,
        guess: impl Fn(usize) -> Option<f64>,
    ) -> Result<()> {
        self.modes.update::<N>(p, kin, guess)?;
        let n = if N > 0 { N } else { self.modes.n };
        if self.n != n || self.packed.len() != Packed::len(n) {
            self.n = n;
            self.packed = vec![0.0; Packed::len(n)];
        }
        self.moving = p.formulation == Formulation::Consistent;
        let ms = &self.modes;
        let l = kin.length_m;
        let PackedMut {
            matrices: [stiffness, damping, kappa_over_l, c_matrix],
            vectors: [end_values, strain_qv, inv_modal_mass, e0, e1, e2, tmd_moving_q],
            scalars,
        } = PackedMut::split(n, &mut self.packed);
        let nn = n * n;
        let (geometric, kappa, c) = (&ms.geometric_stiffness[..nn], &ms.kappa[..nn], &ms.c[..nn]);
        let inv_l = 1.0 / l;
        for k in 0..nn {
            stiffness[k] = geometric[k];
            kappa_over_l[k] = kappa[k] / l;
            damping[k] = 0.0;
        }
        c_matrix.copy_from_slice(c);
        // One loop over the modes (not five copies of N numbers: for small N those are calls).
        for (r, m) in ms.modal[..n].iter().enumerate() {
            // k_r + K_rr, as in the single-mode model.
            stiffness[r * n + r] = m.modal_stiffness_n_per_m + geometric[r * n + r];
            damping[r * n + r] = m.modal_damping_n_s_per_m;
            inv_modal_mass[r] = 1.0 / m.modal_mass_kg;
            end_values[r] = m.end_value;
            strain_qv[r] = m.strain_qv;
            e0[r] = m.excitation[0];
            e1[r] = m.excitation[1];
            e2[r] = m.excitation[2];
        }
        tmd_moving_q.fill(0.0);
        let mut tmd_moving_v0 = 0.0;
        if self.moving {
            tmd_moving_v0 = add_moving_terms(
                p,
                kin,
                ms,
                MovingTargets {
                    stiffness,
                    damping,
                    e0,
                    e1,
                    tmd_moving_q,
                },
            );
        }
        // (An array, so that the eleven stores need no index checks.)
        let scalars: &mut [f64; N_SCALARS] = scalars
            .try_into()
            .expect("the block ends in N_SCALARS scalars");
        let mut set = |s: Scalar, value: f64| scalars[s as usize] = value;
        set(Scalar::WSquared, ms.w_per_m * ms.w_per_m);
        set(Scalar::InverseLength, inv_l);
        set(Scalar::Axial, p.axial_stiffness_n());
        set(Scalar::TmdStiffness, p.tmd_stiffness_n_per_m);
        set(Scalar::TmdDamping, p.tmd_damping_n_s_per_m);
        set(Scalar::InvTmdMass, 1.0 / p.tmd_mass_kg);
        set(Scalar::InvSuspendedMass, 1.0 / p.suspended_mass_kg());
        set(Scalar::W, ms.w_per_m);
        set(Scalar::BendingAtCar, ms.bending_at_car);
        set(Scalar::TmdMovingV0, tmd_moving_v0);
        set(Scalar::Moving, if self.moving { 1.0 } else { 0.0 });
        Ok(())
    }

    /// The numbers the equations of motion read, as one block.
    #[inline(always)]
    pub fn packed(&self) -> Packed<'_> {
        Packed::new(self.n, &self.packed)
    }

    /// The raw [`Packed`] block (to copy into a table).
    pub fn packed_values(&self) -> &[f64] {
        &self.packed
    }

    /// The kinematics these coefficients are for.
    #[inline(always)]
    pub fn kinematics(&self) -> Kinematics {
        self.modes.kinematics
    }
}

/// The parts of a [`Packed`] block the moving-cable terms add to.
struct MovingTargets<'a> {
    stiffness: &'a mut [f64],
    damping: &'a mut [f64],
    e0: &'a mut [f64],
    e1: &'a mut [f64],
    tmd_moving_q: &'a mut [f64],
}

/// Adds the terms of the moving cable (docs/model §10.2, §10.4), for the modes of the car at
/// rest, and returns the TMD force's part c_d V W_L′ in v₀ [N/m]:
///
/// ```text
/// G_rn = 2mV(W_rn + A_rn) + 2MV a_r a_n′,
/// K^mov_rn = mV²(Γ_rn + 2D_rn + B_rn) + m a A_rn + M a_r (V² a_n″ + a a_n′),
/// Q^mov_r = m I₂_r[2V w′ v̇₀ + (V²w″ + a w′)v₀] + 2mV² w′ I₁_r v₀
///           + M a_r[2V W_L′ v̇₀ + (V²W_L″ + a W_L′)v₀],
/// ```
///
/// the string stiffness s k_r⁰ δ_rn + (1 − s) k a_r a_n with s = (g − a)/g (the modal
/// stiffness k_r of the closed forms is already s k_r⁰), and the V(Σ a_n′ q_n + W_L′ v₀) part
/// of the car's velocity in the TMD force.
fn add_moving_terms(p: &Params, kin: Kinematics, ms: &ModeSet, t: MovingTargets<'_>) -> f64 {
    let n = ms.n;
    let mv = &ms.moving;
    let m = p.mass_per_length_kg_per_m();
    let car = p.car_mass_kg;
    let (v, a) = (kin.speed_m_per_s, kin.acceleration_m_per_s2);
    let coupling = a / p.gravity_m_per_s2 * p.guide_stiffness_n_per_m; // (1 − s) k
    for r in 0..n {
        let (ar, i1, i2) = (ms.modal[r].end_value, ms.modal[r].i1_m, ms.modal[r].i2_m2);
        for c in 0..n {
            let k = r * n + c;
            t.damping[k] +=
                2.0 * m * v * (ms.w[k] + mv.a[k]) + 2.0 * car * v * ar * mv.d_end_values[c];
            t.stiffness[k] += m * v * v * (ms.gamma[k] + 2.0 * mv.d[k] + mv.b[k])
                + m * a * mv.a[k]
                + car * ar * (v * v * mv.dd_end_values[c] + a * mv.d_end_values[c])
                + coupling * ar * ms.modal[c].end_value;
        }
        let q_v0 = m * i2 * (v * v * mv.ddw + a * mv.dw)
            + 2.0 * m * v * v * mv.dw * i1
            + car * ar * (v * v * mv.dd_bending + a * mv.d_bending);
        let q_v0_dot = 2.0 * m * v * mv.dw * i2 + 2.0 * car * v * ar * mv.d_bending;
        t.e0[r] -= q_v0;
        t.e1[r] -= q_v0_dot;
        t.tmd_moving_q[r] = p.tmd_damping_n_s_per_m * v * mv.d_end_values[r];
    }
    p.tmd_damping_n_s_per_m * v * mv.d_bending
}

impl Packed<'_> {
    /// The axial strain e = u_M/L + ½[qᵀ(κ/L)q + 2 v₀ sᵀq + w² v₀²] (docs/model §9.5) [–].
    #[inline(always)]
    pub fn strain<T: Real, const N: usize>(&self, q: &[T], u_m: T, v0: T) -> T {
        let n = packed_modes::<N>(self);
        let (q, kl, s) = (
            &q[..n],
            self.matrix(Matrix::KappaOverL, n),
            self.vector(Vector::StrainQv, n),
        );
        let mut quad = T::splat(0.0);
        for i in 0..n {
            for j in 0..n {
                quad += q[i] * q[j] * kl[i * n + j];
            }
        }
        let mut cross = T::splat(0.0);
        for i in 0..n {
            cross += q[i] * v0 * (2.0 * s[i]);
        }
        u_m * self.scalar(Scalar::InverseLength, n)
            + (quad + cross + v0 * v0 * self.scalar(Scalar::WSquared, n)) * 0.5
    }

    /// (G z)_r = Σ_n C_rn q_n − w U_r(L) v₀, what EA e multiplies in mode r's equation.
    #[inline(always)]
    pub fn strain_projection<T: Real, const N: usize>(&self, q: &[T], v0: T, r: usize) -> T {
        let n = packed_modes::<N>(self);
        let (q, c) = (&q[..n], self.matrix(Matrix::C, n));
        let row = &c[r * n..(r + 1) * n];
        let mut acc = q[0] * row[0];
        for j in 1..n {
            acc += q[j] * row[j];
        }
        acc - v0 * (self.scalar(Scalar::W, n) * self.vector(Vector::EndValues, n)[r])
    }
}

/// The accelerations of the mechanical state x = [q₁..q_N, q̇₁..q̇_N, z_d, ż_d, u_M, u̇_M]
/// (docs/model §9.4, §10.2), handed to `store(i, value)` for i = 0..N (q̈_r), N (z̈_d), N + 1
/// (ü_M):
///
/// ```text
/// m_r q̈_r = −Σ_n (c̃_r δ_rn + G_rn) q̇_n − Σ_n (k_r δ_rn + K_rn + K^mov_rn) q_n + U_r(L) F_d
///           + EA e (G z)_r + e⁰_r v₀ + e¹_r v̇₀ + e²_r v̈₀,
/// F_d = k_d (z_d − Σ U_n q_n) + c_d (ż_d − Σ U_n q̇_n − V(Σ a_n′ q_n + W_L′ v₀)),
/// m_d z̈_d = −F_d + k_d W_L v₀ + c_d W_L v̇₀,      (M + m_d) ü_M = −EA e
/// ```
///
/// (G, K^mov, Q^mov in e⁰, e¹ and the V(…) term only for `"consistent"`). `modal(r)` \[N\] is the
/// stretching force on mode r and `axial` \[N\] EA e (or their Gaussian expectations).
#[inline(always)]
pub fn accelerations<T: Real, const N: usize>(
    c: Packed<'_>,
    x: &[T],
    sway: Sway<T>,
    modal: impl Fn(usize) -> T,
    axial: T,
    mut store: impl FnMut(usize, T),
) {
    let n = packed_modes::<N>(&c);
    // Slices of their exact lengths, so that with a compile-time N the bounds checks vanish.
    let x = &x[..2 * n + 4];
    let (stiffness, damping) = (c.matrix(Matrix::Stiffness, n), c.matrix(Matrix::Damping, n));
    let (u, inv_mass) = (
        c.vector(Vector::EndValues, n),
        c.vector(Vector::InvModalMass, n),
    );
    let (e0, e1, e2) = (
        c.vector(Vector::E0, n),
        c.vector(Vector::E1, n),
        c.vector(Vector::E2, n),
    );
    let k_d = c.scalar(Scalar::TmdStiffness, n);
    let c_d = c.scalar(Scalar::TmdDamping, n);
    let (z_d, z_d_dot) = (x[2 * n], x[2 * n + 1]);
    let mut v_bar = x[0] * u[0];
    let mut v_bar_dot = x[n] * u[0];
    for i in 1..n {
        v_bar += x[i] * u[i];
        v_bar_dot += x[n + i] * u[i];
    }
    let mut tmd_force = (z_d - v_bar) * k_d + (z_d_dot - v_bar_dot) * c_d;
    if c.scalar(Scalar::Moving, n) != 0.0 {
        // The car's velocity has the part V(Σ a_n′ q_n + W_L′ v₀) (docs/model §10.2).
        let tq = c.vector(Vector::TmdMovingQ, n);
        let mut moving = sway.v0 * c.scalar(Scalar::TmdMovingV0, n);
        for i in 0..n {
            moving += x[i] * tq[i];
        }
        tmd_force = tmd_force - moving;
    }
    for r in 0..n {
        let mut force = tmd_force * u[r];
        let (d_row, k_row) = (&damping[r * n..(r + 1) * n], &stiffness[r * n..(r + 1) * n]);
        for j in 0..n {
            force = force - x[n + j] * d_row[j];
        }
        for j in 0..n {
            force = force - x[j] * k_row[j];
        }
        store(
            r,
            (force + modal(r) + sway.v0 * e0[r] + sway.v0_dot * e1[r] + sway.v0_ddot * e2[r])
                * inv_mass[r],
        );
    }
    let bending = c.scalar(Scalar::BendingAtCar, n);
    store(
        n,
        (sway.v0 * (k_d * bending) + sway.v0_dot * (c_d * bending) - tmd_force)
            * c.scalar(Scalar::InvTmdMass, n),
    );
    store(n + 1, -(axial * c.scalar(Scalar::InvSuspendedMass, n)));
}

/// The time derivative of the mechanical state (2N + 4) for given sway and stretching forces.
#[inline(always)]
pub fn mechanical_rhs<T: Real, const N: usize>(
    c: Packed<'_>,
    x: &[T],
    sway: Sway<T>,
    modal: impl Fn(usize) -> T,
    axial: T,
    dx: &mut [T],
) {
    let n = packed_modes::<N>(&c);
    dx[..n].copy_from_slice(&x[n..2 * n]);
    dx[2 * n] = x[2 * n + 1];
    dx[2 * n + 2] = x[2 * n + 3];
    accelerations::<T, N>(
        c,
        x,
        sway,
        modal,
        axial,
        #[inline(always)]
        |i, v| {
            // q̈_r → n + r, z̈_d → 2n + 1, ü_M → 2n + 3.
            let k = if i < n { n + i } else { 2 * i + 1 };
            dx[k] = v;
        },
    );
}

/// The mechanical right-hand side with the stretching forces of the state itself.
#[inline(always)]
pub fn mechanical_rhs_nonlinear<T: Real, const N: usize>(
    c: Packed<'_>,
    x: &[T],
    sway: Sway<T>,
    dx: &mut [T],
) {
    let n = packed_modes::<N>(&c);
    let q = &x[..n];
    let axial = c.strain::<T, N>(q, x[2 * n + 2], sway.v0) * c.scalar(Scalar::Axial, n);
    mechanical_rhs::<T, N>(
        c,
        x,
        sway,
        #[inline(always)]
        |r| axial * c.strain_projection::<T, N>(q, sway.v0, r),
        axial,
        dx,
    );
}

/// Evaluates [`Coefficients`] along a run. Consecutive right-hand-side stages are at nearby
/// lengths, so each root search starts from the root extrapolated (quadratically in L) from the
/// last three evaluations, and repeated kinematics (the last two Dormand–Prince stages share
/// t + h) return the last coefficients. One per integration (the ODE systems' workspace); the
/// result does not depend on the history beyond the last bit of the roots.
#[derive(Debug, Default, Clone)]
pub struct CoefficientHistory {
    /// The last coefficients (valid once `count` > 0).
    last: Coefficients,
    /// Up to three lengths with the roots λL of every mode there, newest last.
    lengths: [f64; 3],
    roots: Vec<[f64; 3]>,
    /// How many of `lengths` are set.
    count: usize,
}

impl CoefficientHistory {
    /// `f` applied to the coefficients at `kin`, without copying them out (`N`: the mode count
    /// as a constant, or 0, as in [`Coefficients::update`]).
    #[inline]
    pub fn with<const N: usize, R>(
        &mut self,
        p: &Params,
        kin: Kinematics,
        f: impl FnOnce(&Coefficients) -> R,
    ) -> Result<R> {
        if self.count == 0 || self.last.kinematics() != kin {
            self.evaluate::<N>(p, kin)?;
        }
        Ok(f(&self.last))
    }

    /// The coefficients at `kin` (`N` as for [`CoefficientHistory::with`]).
    #[inline]
    pub fn at<const N: usize>(&mut self, p: &Params, kin: Kinematics) -> Result<&Coefficients> {
        if self.count == 0 || self.last.kinematics() != kin {
            self.evaluate::<N>(p, kin)?;
        }
        Ok(&self.last)
    }

    #[inline(never)]
    fn evaluate<const N: usize>(&mut self, p: &Params, kin: Kinematics) -> Result<()> {
        let l = kin.length_m;
        let (lengths, roots, count) = (self.lengths, &self.roots, self.count);
        let guess = |i: usize| -> Option<f64> {
            let [z0, z1, z2] = *roots.get(i)?;
            let [l0, l1, l2] = lengths;
            match count {
                0 => None,
                1 => Some(z2),
                2 => Some(z2 + (z2 - z1) / (l2 - l1) * (l - l2)),
                _ => {
                    // Newton's divided differences through the last three points.
                    let d21 = (z2 - z1) / (l2 - l1);
                    let d10 = (z1 - z0) / (l1 - l0);
                    let d210 = (d21 - d10) / (l2 - l0);
                    let z = z2 + (l - l2) * (d21 + d210 * (l - l1));
                    Some(if z.is_finite() { z } else { z2 })
                }
            }
        };
        self.last.update::<N>(p, kin, guess)?;
        self.record::<N>();
        Ok(())
    }

    /// Adds the roots of `last` to the history (lengths kept distinct: the divided differences
    /// divide by their differences).
    #[inline(always)]
    fn record<const N: usize>(&mut self) {
        let l = self.last.kinematics().length_m;
        if self.lengths[3 - self.count..].contains(&l) {
            return;
        }
        let n = if N > 0 { N } else { self.last.n };
        if self.roots.len() != n {
            self.roots = vec![[0.0; 3]; n];
            self.count = 0;
        }
        let [_, l1, l2] = self.lengths;
        self.lengths = [l1, l2, l];
        for (r, root) in self.roots[..n].iter_mut().zip(&self.last.modes.roots[..n]) {
            let [_, z1, z2] = *r;
            *r = [z1, z2, root.eigenvalue_per_m * l];
        }
        self.count = (self.count + 1).min(3);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
    }

    fn kin(l: f64) -> Kinematics {
        Kinematics {
            length_m: l,
            speed_m_per_s: 2.5,
            acceleration_m_per_s2: 0.0,
        }
    }

    #[test]
    fn history_along_a_run_equals_cold_evaluations() {
        // Lengths as the stepper visits them: forward in stages, a repeated stage length, a
        // rejected step going back, and jumps; every value must equal the cold evaluation.
        for n in [1, 3] {
            let p = Params {
                mode_count: n,
                ..Params::paper()
            };
            let mut history = CoefficientHistory::default();
            let mut lengths = Vec::new();
            let mut l = 100.0;
            for step in 0..200 {
                let h = if step % 17 == 5 { 2.0 } else { 0.05 };
                for c in [0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0] {
                    lengths.push(l + c * h);
                }
                if step % 17 != 5 {
                    l += h;
                }
            }
            lengths.extend([150.0, 120.0, 120.0, 180.0]);
            for &l in &lengths {
                let warm = history.at::<0>(&p, kin(l)).unwrap().clone();
                let cold = Coefficients::at(&p, kin(l)).unwrap();
                for i in 0..n {
                    let (zw, zc) = (
                        warm.modes.roots[i].eigenvalue_per_m,
                        cold.modes.roots[i].eigenvalue_per_m,
                    );
                    // Both are roots to round-off (the last iterate may differ by an ulp or two).
                    assert!(rel(zw, zc) <= 2e-15, "L = {l}: {zw} vs {zc}");
                }
                // U_r(L) = sin z_r is O(1) but may be near a zero of sin (z_r ≈ rπ), where
                // an ulp of z is many ulps of U: compared absolutely.
                let (uw, uc) = (
                    warm.modes.modal[n - 1].end_value,
                    cold.modes.modal[n - 1].end_value,
                );
                assert!((uw - uc).abs() <= 2e-14, "L = {l}: U {uw} vs {uc}");
                for (w, c) in [
                    (
                        warm.modes.modal[0].modal_mass_kg,
                        cold.modes.modal[0].modal_mass_kg,
                    ),
                    (warm.packed().stiffness()[0], cold.packed().stiffness()[0]),
                    (warm.modes.c[0], cold.modes.c[0]),
                    (
                        warm.modes.modal[0].excitation[2],
                        cold.modes.modal[0].excitation[2],
                    ),
                    (
                        warm.packed().kappa_over_l()[n * n - 1],
                        cold.packed().kappa_over_l()[n * n - 1],
                    ),
                ] {
                    assert!(rel(w, c) <= 1e-14, "L = {l}: {w} vs {c}");
                }
            }
        }
    }

    #[test]
    fn one_mode_equations_are_the_printed_single_mode_ones() {
        // docs/model §4 written out by hand for N = 1, against the generic kernel.
        let p = Params::paper();
        let c = Coefficients::at(&p, kin(120.0)).unwrap();
        let m = crate::modes::modal_properties(&p, 120.0, 1).unwrap();
        let x = [0.03, -0.01, 0.1, 0.05, -1e-3, 2e-3];
        let sway = Sway {
            v0: 0.02,
            v0_dot: -0.01,
            v0_ddot: 0.004,
        };
        let (q, qd, z, zd, u) = (x[0], x[1], x[2], x[3], x[4]);
        let (ul, w) = (m.end_value, m.w_per_m);
        let eps = u / 120.0
            + 0.5
                * (m.kappa_per_m / 120.0 * q * q
                    + 2.0 * m.strain_qv * q * sway.v0
                    + w * w * sway.v0 * sway.v0);
        let ea = p.axial_stiffness_n();
        let fd = p.tmd_stiffness_n_per_m * (z - ul * q) + p.tmd_damping_n_s_per_m * (zd - ul * qd);
        let [e0, e1, e2] = m.excitation;
        let q_dd = (-m.modal_damping_n_s_per_m * qd
            - (m.modal_stiffness_n_per_m + m.geometric_stiffness_n_per_m) * q
            + ul * fd
            + ea * eps * (m.c_per_m * q - w * ul * sway.v0)
            + e0 * sway.v0
            + e1 * sway.v0_dot
            + e2 * sway.v0_ddot)
            / m.modal_mass_kg;
        let z_dd = (-fd
            + p.tmd_stiffness_n_per_m * m.bending_at_car * sway.v0
            + p.tmd_damping_n_s_per_m * m.bending_at_car * sway.v0_dot)
            / p.tmd_mass_kg;
        let u_dd = -ea * eps / p.suspended_mass_kg();
        let mut dx = [0.0; 6];
        mechanical_rhs_nonlinear::<f64, 1>(c.packed(), &x, sway, &mut dx);
        let want = [qd, q_dd, zd, z_dd, x[5], u_dd];
        for i in 0..6 {
            assert!(rel(dx[i], want[i]) < 1e-12, "{i}: {} vs {}", dx[i], want[i]);
        }
        // The run-time count gives the same numbers.
        let mut dy = [0.0; 6];
        mechanical_rhs_nonlinear::<f64, 0>(c.packed(), &x, sway, &mut dy);
        assert_eq!(dx, dy);
    }
}
