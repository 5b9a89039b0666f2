//! Lane plumbing derived from a struct's field list: a params type (or any struct generic over
//! its scalar `T`) declared through the crate's `lane_struct!` (`params;`) gets `cast` (another
//! precision), `gather` (one lane per run) and `lane` (one lane back), built field by field from
//! the [`CastField`] and [`GatherField`] of each field's type, so no law writes them out.
//!
//! A field is a scalar `T`, a matrix or vector of `T`, another such struct, a [`Switching`]
//! (its kind shared, its width `φ` per lane), or a setting shared by every lane (`bool`,
//! an initialisation choice: a batch takes lane 0's, after `Batched::differ` checked they agree).
//!
//! A law's state, held terms and diagnostics are declared as `signal;` or `state;` instead: `map`,
//! `zip_map` and `PerLane` from the [`MapField`] of each field, and for a state its `OdeState`
//! and `LaneState`.

use nalgebra::SMatrix;

use crate::scalar::{Lane, Real, c, gather, lane, to_f64};
use crate::switching::Switching;

/// A field of a struct over the scalar `T` in another precision.
pub trait CastField<T: Real>: Copy {
    /// The same field over `U`.
    type At<U: Real>: Copy;
    /// The field over `U`, each scalar rounded to nearest.
    fn cast_field<U: Real>(&self) -> Self::At<U>;
}

/// A field of a struct over the scalar `T`, gathered into lanes of `S` from one value per lane.
pub trait GatherField<T: Real>: Copy {
    /// The same field over the lanes `S`.
    type At<S: Lane<Element = T>>: Copy;
    /// Lane `l` is `f(l)`, for `l` in `0..S::LANES` (a setting shared by every lane is `f(0)`'s).
    fn gather_field<S: Lane<Element = T>>(f: impl Fn(usize) -> Self) -> Self::At<S>;
    /// Lane `l` of `x` (the inverse of [`gather_field`](Self::gather_field)).
    fn lane_field<S: Lane<Element = T>>(x: &Self::At<S>, l: usize) -> Self;
}

impl<T: Real> CastField<T> for T {
    type At<U: Real> = U;
    #[inline]
    fn cast_field<U: Real>(&self) -> U {
        c(to_f64(*self))
    }
}

impl<T: Real> GatherField<T> for T {
    type At<S: Lane<Element = T>> = S;
    #[inline]
    fn gather_field<S: Lane<Element = T>>(f: impl Fn(usize) -> T) -> S {
        gather::<S>(f)
    }
    #[inline]
    fn lane_field<S: Lane<Element = T>>(x: &S, l: usize) -> T {
        lane(*x, l)
    }
}

impl<T: Real, const R: usize, const C: usize> CastField<T> for SMatrix<T, R, C> {
    type At<U: Real> = SMatrix<U, R, C>;
    #[inline]
    fn cast_field<U: Real>(&self) -> SMatrix<U, R, C> {
        self.map(|x| c(to_f64(x)))
    }
}

impl<T: Real, const R: usize, const C: usize> GatherField<T> for SMatrix<T, R, C> {
    type At<S: Lane<Element = T>> = SMatrix<S, R, C>;
    #[inline]
    fn gather_field<S: Lane<Element = T>>(f: impl Fn(usize) -> Self) -> SMatrix<S, R, C> {
        SMatrix::from_fn(|i, j| gather::<S>(|l| f(l)[(i, j)]))
    }
    #[inline]
    fn lane_field<S: Lane<Element = T>>(x: &SMatrix<S, R, C>, l: usize) -> Self {
        x.map(|v| lane(v, l))
    }
}

/// The kind is shared by a batch ([`Switching::same_kind`]), the width `φ` per lane.
impl<T: Real> CastField<T> for Switching<T> {
    type At<U: Real> = Switching<U>;
    #[inline]
    fn cast_field<U: Real>(&self) -> Switching<U> {
        self.map_phi(|x| c(to_f64(x)))
    }
}

impl<T: Real> GatherField<T> for Switching<T> {
    type At<S: Lane<Element = T>> = Switching<S>;
    #[inline]
    fn gather_field<S: Lane<Element = T>>(f: impl Fn(usize) -> Self) -> Switching<S> {
        f(0).map_phi(|_| gather::<S>(|l| f(l).phi_or_one()))
    }
    #[inline]
    fn lane_field<S: Lane<Element = T>>(x: &Switching<S>, l: usize) -> Self {
        x.map_phi(|p| lane(p, l))
    }
}

/// A setting shared by every lane of a batch: the same in every precision, lane 0's in a batch
/// (invoked beside each such type).
macro_rules! shared_field {
    ($($t:ty),* $(,)?) => {$(
        impl<T: $crate::scalar::Real> $crate::fields::CastField<T> for $t {
            type At<U: $crate::scalar::Real> = $t;
            #[inline]
            fn cast_field<U: $crate::scalar::Real>(&self) -> $t {
                *self
            }
        }

        impl<T: $crate::scalar::Real> $crate::fields::GatherField<T> for $t {
            type At<S: $crate::scalar::Lane<Element = T>> = $t;
            #[inline]
            fn gather_field<S: $crate::scalar::Lane<Element = T>>(f: impl Fn(usize) -> $t) -> $t {
                f(0)
            }
            #[inline]
            fn lane_field<S: $crate::scalar::Lane<Element = T>>(x: &$t, _: usize) -> $t {
                *x
            }
        }
    )*};
}

shared_field!(bool);
pub(crate) use shared_field;

/// A field of a signal struct over the scalar `T` (a law's state, held terms, diagnostics),
/// mapped component by component: `f` of every component, or of the pairs of two values.
pub trait MapField<T: nalgebra::Scalar>: Copy {
    /// The same field over `U`.
    type At<U: nalgebra::Scalar>;
    /// `f` of every component.
    fn map_field<U: nalgebra::Scalar>(&self, f: &impl Fn(T) -> U) -> Self::At<U>;
    /// `f` of every pair of components of `self` and `o`.
    fn zip_field<U: nalgebra::Scalar>(&self, o: &Self, f: &impl Fn(T, T) -> U) -> Self::At<U>;
}

impl<T: nalgebra::Scalar + Copy> MapField<T> for T {
    type At<U: nalgebra::Scalar> = U;
    #[inline(always)]
    fn map_field<U: nalgebra::Scalar>(&self, f: &impl Fn(T) -> U) -> U {
        f(*self)
    }
    #[inline(always)]
    fn zip_field<U: nalgebra::Scalar>(&self, o: &T, f: &impl Fn(T, T) -> U) -> U {
        f(*self, *o)
    }
}

impl<T: nalgebra::Scalar + Copy, const R: usize, const C: usize> MapField<T> for SMatrix<T, R, C> {
    type At<U: nalgebra::Scalar> = SMatrix<U, R, C>;
    #[inline(always)]
    fn map_field<U: nalgebra::Scalar>(&self, f: &impl Fn(T) -> U) -> SMatrix<U, R, C> {
        self.map(f)
    }
    #[inline(always)]
    fn zip_field<U: nalgebra::Scalar>(&self, o: &Self, f: &impl Fn(T, T) -> U) -> SMatrix<U, R, C> {
        self.zip_map(o, f)
    }
}

impl<T: nalgebra::Scalar + Copy> MapField<T> for crate::quat::Quat<T> {
    type At<U: nalgebra::Scalar> = crate::quat::Quat<U>;
    #[inline(always)]
    fn map_field<U: nalgebra::Scalar>(&self, f: &impl Fn(T) -> U) -> crate::quat::Quat<U> {
        self.map(f)
    }
    #[inline(always)]
    fn zip_field<U: nalgebra::Scalar>(
        &self,
        o: &Self,
        f: &impl Fn(T, T) -> U,
    ) -> crate::quat::Quat<U> {
        crate::quat::Quat {
            w: f(self.w, o.w),
            v: self.v.zip_map(&o.v, f),
        }
    }
}

/// Declares a struct generic over its scalar `T` (attributes and field docs as written) and
/// derives its lane plumbing from its field list, by its kind:
///
/// - `params;` (a law's parameters, a kernel): its [`CastField`] and [`GatherField`] and, from
///   them, `cast::<U>()` (another precision, rounded to nearest: validate the result),
///   `gather(&[…])` (lane `l` is `p[l]`; a shorter slice repeats its last entry),
///   `gather_with(f)` (lane `l` is `f(l)`) and `lane(l)` (one lane back);
/// - `signal;` (held terms, diagnostics, references): its [`MapField`] and, from it, `map` (`f`
///   of every component: one lane, a change of precision), `zip_map` and its
///   [`PerLane`](crate::lane_values::PerLane) (lane `l` is `map(|x| lane(x, l))`);
/// - `state;` (a law's state): a signal's, and its [`OdeState`](crate::ode::OdeState)
///   (`x + d·k` per component) and [`LaneState`](crate::lane_values::LaneState) (`select` per
///   component, `splat` by `map`).
macro_rules! lane_struct {
    (
        $kind:ident;
        $(#[$m:meta])*
        pub struct $name:ident<T> {
            $(
                $(#[$fm:meta])*
                pub $f:ident: $ty:ty
            ),* $(,)?
        }
    ) => {
        $(#[$m])*
        pub struct $name<T> {
            $(
                $(#[$fm])*
                pub $f: $ty,
            )*
        }

        $crate::fields::lane_struct!(@$kind $name { $($f: $ty),* });
    };
    (@params $name:ident { $($f:ident: $ty:ty),* }) => {
        impl<T: $crate::scalar::Real> $crate::fields::CastField<T> for $name<T> {
            type At<U: $crate::scalar::Real> = $name<U>;
            #[inline]
            fn cast_field<U: $crate::scalar::Real>(&self) -> $name<U> {
                $name {
                    $($f: <$ty as $crate::fields::CastField<T>>::cast_field::<U>(&self.$f),)*
                }
            }
        }

        impl<T: $crate::scalar::Real> $crate::fields::GatherField<T> for $name<T> {
            type At<S: $crate::scalar::Lane<Element = T>> = $name<S>;
            #[inline]
            fn gather_field<S: $crate::scalar::Lane<Element = T>>(
                f: impl Fn(usize) -> Self,
            ) -> $name<S> {
                $name {
                    $($f: <$ty as $crate::fields::GatherField<T>>::gather_field::<S>(|l| f(l).$f),)*
                }
            }
            #[inline]
            fn lane_field<S: $crate::scalar::Lane<Element = T>>(x: &$name<S>, l: usize) -> Self {
                $name {
                    $($f: <$ty as $crate::fields::GatherField<T>>::lane_field::<S>(&x.$f, l),)*
                }
            }
        }

        impl<T: $crate::scalar::Real> $name<T> {
            /// The same values in another precision (rounded to nearest; validate the result).
            pub fn cast<U: $crate::scalar::Real>(&self) -> $name<U> {
                <Self as $crate::fields::CastField<T>>::cast_field::<U>(self)
            }
        }

        impl<S: $crate::scalar::Lane> $name<S> {
            /// One lane per run: lane `l` is `p[l]` (a shorter slice repeats its last entry).
            pub fn gather(p: &[$name<S::Element>]) -> Self {
                Self::gather_with(|l| p[l.min(p.len() - 1)])
            }

            /// One lane per run: lane `l` is `f(l)`, for `l` in `0..LANES`.
            pub fn gather_with(f: impl Fn(usize) -> $name<S::Element>) -> Self {
                <$name<S::Element> as $crate::fields::GatherField<S::Element>>::gather_field::<S>(f)
            }

            /// Lane `l` (the run it was gathered from).
            pub fn lane(&self, l: usize) -> $name<S::Element> {
                <$name<S::Element> as $crate::fields::GatherField<S::Element>>::lane_field::<S>(self, l)
            }
        }
    };
    (@signal $name:ident { $($f:ident: $ty:ty),* }) => {
        impl<T: nalgebra::Scalar + Copy> $crate::fields::MapField<T> for $name<T> {
            type At<U: nalgebra::Scalar> = $name<U>;
            #[inline(always)]
            fn map_field<U: nalgebra::Scalar>(&self, f: &impl Fn(T) -> U) -> $name<U> {
                $name {
                    $($f: <$ty as $crate::fields::MapField<T>>::map_field(&self.$f, f),)*
                }
            }
            #[inline(always)]
            fn zip_field<U: nalgebra::Scalar>(
                &self,
                o: &Self,
                f: &impl Fn(T, T) -> U,
            ) -> $name<U> {
                $name {
                    $($f: <$ty as $crate::fields::MapField<T>>::zip_field(&self.$f, &o.$f, f),)*
                }
            }
        }

        impl<T: nalgebra::Scalar + Copy> $name<T> {
            /// `f` of every component (one lane, or a change of precision).
            #[inline(always)]
            pub fn map<U: nalgebra::Scalar>(&self, f: impl Fn(T) -> U) -> $name<U> {
                $crate::fields::MapField::map_field(self, &f)
            }

            /// `f` of every pair of components of `self` and `o`.
            #[inline(always)]
            pub fn zip_map<U: nalgebra::Scalar>(&self, o: &Self, f: impl Fn(T, T) -> U) -> $name<U> {
                $crate::fields::MapField::zip_field(self, o, &f)
            }
        }

        impl<S: $crate::scalar::Lane> $crate::lane_values::PerLane<S> for $name<S> {
            type Scalar = $name<S::Element>;
            #[inline(always)]
            fn lane(&self, l: usize) -> Self::Scalar {
                self.map(|x| $crate::scalar::lane(x, l))
            }
        }
    };
    (@state $name:ident { $($f:ident: $ty:ty),* }) => {
        $crate::fields::lane_struct!(@signal $name { $($f: $ty),* });

        impl<S: $crate::scalar::Lane> $crate::ode::OdeState<S> for $name<S> {
            #[inline(always)]
            fn add_scaled(&self, k: S, d: &Self) -> Self {
                self.zip_map(d, |a, b| a + b * k)
            }
        }

        impl<S: $crate::scalar::Lane> $crate::lane_values::LaneState<S> for $name<S> {
            #[inline(always)]
            fn select(&self, m: $crate::scalar::Mask<S>, other: &Self) -> Self {
                self.zip_map(other, |a, b| a.select(m, b))
            }
            fn splat(x: &$name<S::Element>) -> Self {
                x.map(S::splat)
            }
        }
    };
}
pub(crate) use lane_struct;
