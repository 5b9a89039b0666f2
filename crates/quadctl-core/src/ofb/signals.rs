//! The paper's law's signals: the input (measurement and reference, no velocity), the state of
//! the filters (29)/(70), `ξ2` and `Ŵ`, the held sign terms of a sampled tick, the diagnostics
//! and the input-only terms a tick prepares once.

use nalgebra::{ComplexField, SMatrix, SVector, Vector3};

use super::nn::Weights;
use super::{Guards, NN_HIDDEN, OutputMeasurement};
use crate::error::{ControlError, Term};
use crate::measurement::{Measurement, Sensed};
use crate::ode::OdeState;
use crate::quat::Quat;
use crate::scalar::{Lane, lane, v3};

crate::fields::lane_struct! {
    signal;
    /// The reference the controller tracks: `q_d` of (7) and its rates, `z_d` of (90).
    #[derive(Clone, Copy, Debug, PartialEq)]
    pub struct TrackingReference<T> {
        /// Desired attitude `q_d` of (7) (unit, scalar first).
        pub q_d: Quat<T>,
        /// Desired body rate `ω_d` of (7), in the desired frame (rad/s); an NN input of (37).
        pub omega_d_rad_s: Vector3<T>,
        /// Its derivative `ω̇_d` (rad/s²); an NN input of (37).
        pub omega_d_dot_rad_s2: Vector3<T>,
        /// Desired altitude `z_d` of (90) (m, up).
        pub z_d_m: T,
    }
}

/// The controller's input: measurement and reference, nothing else.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OfbInput<T> {
    /// Attitude and altitude measured.
    pub meas: OutputMeasurement<T>,
    /// The reference tracked.
    pub reference: TrackingReference<T>,
}

impl<T: nalgebra::Scalar + Copy> OfbInput<T> {
    /// The input from the canonical measurement: `q` and the altitude only.
    #[inline(always)]
    pub fn new(m: &Measurement<T>, reference: TrackingReference<T>) -> Self {
        OfbInput {
            meas: OutputMeasurement::sensed(m),
            reference,
        }
    }
}

/// Dynamic state of the controller. `W` is how it holds `Ŵ`: the matrix, or over a sampled
/// tick [`super::nn::TickWeights`] (see [`super::nn::Weights`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OfbState<T, W = SMatrix<T, NN_HIDDEN, 3>> {
    /// `e_f` of (29).
    pub e_f: Vector3<T>,
    /// `p` of (29).
    pub p: Vector3<T>,
    /// `ξ2` of (38)/R7.
    pub xi2: Vector3<T>,
    /// `Ŵ` of (37), 10×3.
    pub w_hat: W,
    /// `e_fz` of (70).
    pub e_fz: T,
    /// `p_z` of (70).
    pub p_z: T,
}

impl<S: Lane, W: Weights<S>> OdeState<S> for OfbState<S, W> {
    #[inline(always)]
    fn add_scaled(&self, k: S, d: &Self) -> Self {
        let mut o = *self;
        o.set_scaled(self, k, d);
        o
    }

    /// In place, field by field: `self ← x + d·k` (a lane batch's state is over 1 KB).
    #[inline(always)]
    fn set_scaled(&mut self, x: &Self, k: S, d: &Self) {
        #[inline(always)]
        fn lin<S: Lane>(o: &mut [S], x: &[S], d: &[S], k: S) {
            for ((o, x), d) in o.iter_mut().zip(x).zip(d) {
                *o = *x + *d * k;
            }
        }
        lin(
            self.e_f.as_mut_slice(),
            x.e_f.as_slice(),
            d.e_f.as_slice(),
            k,
        );
        lin(self.p.as_mut_slice(), x.p.as_slice(), d.p.as_slice(), k);
        lin(
            self.xi2.as_mut_slice(),
            x.xi2.as_slice(),
            d.xi2.as_slice(),
            k,
        );
        self.w_hat.set_scaled(&x.w_hat, k, &d.w_hat);
        self.e_fz = x.e_fz + d.e_fz * k;
        self.p_z = x.p_z + d.p_z * k;
    }

    /// In place: `self ← self + d·k`.
    #[inline(always)]
    fn axpy(&mut self, k: S, d: &Self) {
        #[inline(always)]
        fn acc<S: Lane>(o: &mut [S], d: &[S], k: S) {
            for (o, d) in o.iter_mut().zip(d) {
                *o += *d * k;
            }
        }
        acc(self.e_f.as_mut_slice(), d.e_f.as_slice(), k);
        acc(self.p.as_mut_slice(), d.p.as_slice(), k);
        acc(self.xi2.as_mut_slice(), d.xi2.as_slice(), k);
        self.w_hat.axpy(k, &d.w_hat);
        self.e_fz += d.e_fz * k;
        self.p_z += d.p_z * k;
    }
}

impl<S: Lane, W: Weights<S>> OfbState<S, W> {
    /// The sum of all components: finite when every component is (a NaN or infinity anywhere
    /// makes it non-finite; so does a sum beyond ~1e308, which is no valid state either). One
    /// pass of additions instead of 41 tests.
    #[inline(always)]
    pub(super) fn finiteness_sum(&self, basis: &W::Basis) -> S {
        let sum = |v: &[S]| v.iter().fold(S::zero(), |a, b| a + *b);
        sum(self.e_f.as_slice())
            + sum(self.p.as_slice())
            + sum(self.xi2.as_slice())
            + self.w_hat.finiteness_sum(basis)
            + self.e_fz
            + self.p_z
    }
}

impl<S: Lane> OfbState<S> {
    /// All components zero.
    pub fn zeros() -> Self {
        Self {
            e_f: Vector3::zeros(),
            p: Vector3::zeros(),
            xi2: Vector3::zeros(),
            w_hat: SMatrix::zeros(),
            e_fz: S::zero(),
            p_z: S::zero(),
        }
    }

    /// Lane `l` as a scalar state.
    #[inline(always)]
    pub fn lane(&self, l: usize) -> OfbState<S::Element> {
        self.map(|x| lane(x, l))
    }

    /// `f` of every component (one lane, or a change of precision).
    #[inline(always)]
    pub fn map<U: nalgebra::Scalar + Copy>(&self, f: impl Fn(S) -> U) -> OfbState<U> {
        // Written out (not `zip_map(self, …)`): a lane batch reads a lane of its state per tick.
        let mut w = [[f(self.w_hat[(0, 0)]); NN_HIDDEN]; 3];
        for (j, col) in w.iter_mut().enumerate() {
            for (i, v) in col.iter_mut().enumerate() {
                *v = f(self.w_hat[(i, j)]);
            }
        }
        OfbState {
            e_f: v3(|i| f(self.e_f[i])),
            p: v3(|i| f(self.p[i])),
            xi2: v3(|i| f(self.xi2[i])),
            w_hat: SMatrix::from_data(nalgebra::ArrayStorage(w)),
            e_fz: f(self.e_fz),
            p_z: f(self.p_z),
        }
    }

    /// `f` of every pair of components of `self` and `o`.
    #[inline(always)]
    pub fn zip_map<U: nalgebra::Scalar>(&self, o: &Self, f: impl Fn(S, S) -> U) -> OfbState<U> {
        let v = |a: &Vector3<S>, b: &Vector3<S>| v3(|i| f(a[i], b[i]));
        OfbState {
            e_f: v(&self.e_f, &o.e_f),
            p: v(&self.p, &o.p),
            xi2: v(&self.xi2, &o.xi2),
            w_hat: SMatrix::from_fn(|i, j| f(self.w_hat[(i, j)], o.w_hat[(i, j)])),
            e_fz: f(self.e_fz, o.e_fz),
            p_z: f(self.p_z, o.p_z),
        }
    }
}

crate::fields::lane_struct! {
    signal;
    /// The discontinuous terms held over one integration step: `sgn(e_v + e_f)` of (39) and
    /// `sgn(e_z + e_fz)` of (79). With a continuous [`Switching`](crate::Switching) the law uses
    /// the stage's own surface value instead; the held signs still count switchings.
    #[derive(Clone, Copy, Debug, PartialEq)]
    pub struct SwitchHold<T> {
        /// `sgn(e_v + e_f)` of (39), per axis.
        pub attitude: Vector3<T>,
        /// `sgn(e_z + e_fz)` of (79).
        pub altitude: T,
    }
}

crate::fields::lane_struct! {
    signal;
    /// Intermediate signals of one evaluation.
    #[derive(Clone, Copy, Debug, PartialEq)]
    pub struct OfbDiag<T> {
        /// `e_q` of (8).
        pub e_q: Quat<T>,
        /// `e_z = z_d − z` of (69) (m).
        pub e_z_m: T,
        /// `r_f = p − (k2+1) e_v` of (29).
        pub r_f: Vector3<T>,
        /// `r_fz = p_z − (k2z+1) e_z` of (70).
        pub r_fz: T,
        /// NN output `n̂` of (37).
        pub n_hat: Vector3<T>,
        /// `τ_eq` of (39).
        pub tau_eq: Vector3<T>,
        /// `u_eq` of (79) (N), feed-forward included.
        pub u_eq_n: T,
        /// `cos θ cos φ` of (67).
        pub tilt: T,
    }
}

/// The terms of one evaluation that depend on the input alone (error quaternion, barrier, NN
/// hidden layer, altitude error, tilt factor): computed once per tick when the input is held.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OfbPrepared<T> {
    pub(super) e_q: Quat<T>,
    pub(super) barrier: Vector3<T>,
    pub(super) sigma: SVector<T, NN_HIDDEN>,
    /// `T σ` of (38), the same at every stage of a tick.
    pub(super) t_sigma: SVector<T, NN_HIDDEN>,
    pub(super) e_z: T,
    pub(super) tilt: T,
    /// The sums whose finiteness the input guards test (measurement, reference).
    pub(super) sums: (T, T),
    /// All input guards pass.
    pub(super) ok: bool,
}

impl<S: Lane> OfbPrepared<S> {
    /// The first failed input guard of lane `l`, in the order the checks are stated:
    /// measurement finite, reference finite, the barrier guard on `e0`, the tilt guard.
    pub fn lane_error(&self, g: &Guards<S>, l: usize) -> Option<ControlError> {
        let g = g.lane(l);
        let nonfinite = |term| Err(ControlError::NonFinite { term });
        let r = if !lane(self.sums.0, l).is_finite() {
            nonfinite(Term::Measurement)
        } else if !lane(self.sums.1, l).is_finite() {
            nonfinite(Term::Reference)
        } else {
            g.check_e0(lane(self.e_q.w, l))
                .and_then(|()| g.check_tilt(lane(self.tilt, l)))
        };
        r.err()
    }

    /// `e_q` of (8).
    #[inline]
    pub fn e_q(&self) -> &Quat<S> {
        &self.e_q
    }

    /// `e_z` of (69) (m).
    #[inline]
    pub fn e_z_m(&self) -> S {
        self.e_z
    }

    /// `cos θ cos φ` of (67).
    #[inline]
    pub fn tilt(&self) -> S {
        self.tilt
    }
}
