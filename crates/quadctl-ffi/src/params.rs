//! The laws' parameters as C structs (one generic struct each, `_f32`/`_f64` in C), their
//! conversions to quadctl-core's params, and the documented defaults.

use quadctl_core::baseline::AltitudePd;
use quadctl_core::baseline::geometric::GeometricParams;
use quadctl_core::baseline::pd::PdParams;
use quadctl_core::baseline::rise::{RiseGains, RiseParams};
use quadctl_core::nalgebra::{SMatrix, SVector, Vector3};
use quadctl_core::ofb::{AttitudeFilterInit, Guards, NN_HIDDEN, NN_INPUTS, Xian2015Params};
use quadctl_core::{Real, Switching};

/// `sgn(s)` held over each tick, as in the paper ([`quadctl_switching::kind`]).
pub const QUADCTL_SWITCH_SIGN: u32 = 0;
/// The boundary layer `sat(s/φ)`.
pub const QUADCTL_SWITCH_SATURATION: u32 = 1;
/// `tanh(s/φ)`.
pub const QUADCTL_SWITCH_TANH: u32 = 2;
/// The attitude filter (29) starts at `p(0) = 0` (as printed).
pub const QUADCTL_FILTER_INIT_P_ZERO: u32 = 0;
/// The attitude filter (29) starts at `r_f(0) = 0` (no initial kick).
pub const QUADCTL_FILTER_INIT_RF_ZERO: u32 = 1;

/// The switching element of a sign-robust term of (39)/(79).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct quadctl_switching<T> {
    /// `QUADCTL_SWITCH_SIGN`, `QUADCTL_SWITCH_SATURATION` or `QUADCTL_SWITCH_TANH`.
    pub kind: u32,
    /// Width `φ` (units of the surface; positive) of the saturation and tanh kinds; ignored for
    /// the sign.
    pub phi: T,
}

/// Parameters of the paper's output-feedback law (39)/(79), fields as in quadctl-core's
/// `Xian2015Params` and the scenario TOML's `[controller]` table.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct quadctl_xian2015_params<T> {
    /// `K1` of (39) (N·m). Paper (93): 5.
    pub k1: [T; 3],
    /// `k2` of (29), (39). Paper: 20.
    pub k2: T,
    /// `k1z` of (79) (N). Paper: 3.
    pub k1z_n: T,
    /// `k2z` of (70), (79). Paper: 15.
    pub k2z: T,
    /// Diagonal of `T` of (38).
    pub nn_update_gain: [T; 10],
    /// `ε1` of (38).
    pub eps1: T,
    /// `ε2` of (39).
    pub eps2: T,
    /// `V̄` of (37), row i = NN input i (11 × 10).
    pub vbar: [[T; 10]; 11],
    /// The gravity feed-forward `m̂ g` of (79) (N); 0 in the paper.
    pub gravity_ff_n: T,
    /// `QUADCTL_FILTER_INIT_P_ZERO` or `QUADCTL_FILTER_INIT_RF_ZERO`.
    pub attitude_filter_init: u32,
    /// Nonzero: the NN feed-forward of (36)–(38) is on.
    pub nn_enabled: u8,
    /// The element of the attitude law's robust term.
    pub attitude_switch: quadctl_switching<T>,
    /// The element of the altitude law's robust term.
    pub altitude_switch: quadctl_switching<T>,
    /// Smallest `|e0|` accepted (the barrier of (29)/(39) is singular at e0 = 0). Default 1e-2.
    pub guard_e0_min: T,
    /// Smallest `cos θ cos φ` accepted by (67). Default 0.1.
    pub guard_tilt_min: T,
    /// Per-axis output scale `S` of the similarity rule (1 on the paper's vehicle).
    pub torque_scale: [T; 3],
    /// Altitude feedback scale `r` of the similarity rule (1 on the paper's vehicle).
    pub force_scale: T,
}

/// The baselines' altitude loop: `u = (m̂(g + z̈_d) + k_p e_z + k_d ė_z)/(cosθ cosφ)`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct quadctl_altitude_pd<T> {
    /// `k_p` (N/m).
    pub kp_n_per_m: T,
    /// `k_d` (N·s/m).
    pub kd_n_s_per_m: T,
    /// `m̂` (kg).
    pub mass_estimate_kg: T,
    /// Nominal g (m/s²).
    pub gravity_m_s2: T,
}

/// Parameters of the PD baseline `τ = −K_p e_v − K_d ω̃ + ω × Ĵω`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct quadctl_pd_params<T> {
    /// `K_p` (N·m).
    pub kp_nm: [T; 3],
    /// `K_d` (N·m·s/rad).
    pub kd_nm_s: [T; 3],
    /// `Ĵ` (kg·m²).
    pub inertia_estimate_kg_m2: [T; 3],
    /// The altitude loop.
    pub altitude: quadctl_altitude_pd<T>,
    /// Smallest `cos θ cos φ` accepted by (67).
    pub guard_tilt_min: T,
}

/// Parameters of Lee et al.'s SO(3) baseline (same fields as the PD's, Lee's gains).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct quadctl_so3_params<T> {
    /// `k_R` (N·m).
    pub k_r_nm: [T; 3],
    /// `k_Ω` (N·m·s/rad).
    pub k_omega_nm_s: [T; 3],
    /// `Ĵ` (kg·m²).
    pub inertia_estimate_kg_m2: [T; 3],
    /// The altitude loop.
    pub altitude: quadctl_altitude_pd<T>,
    /// Smallest `cos θ cos φ` accepted by (67).
    pub guard_tilt_min: T,
}

/// Gains of one RISE loop.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct quadctl_rise_gains<T> {
    /// `k_s`.
    pub ks: T,
    /// `α1` (1/s).
    pub alpha1: T,
    /// `α2` (1/s).
    pub alpha2: T,
    /// `β`.
    pub beta: T,
}

/// Parameters of the RISE baseline.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct quadctl_rise_params<T> {
    /// The attitude loop (on `e_v`).
    pub attitude: quadctl_rise_gains<T>,
    /// The altitude loop (on `e_z`).
    pub altitude: quadctl_rise_gains<T>,
    /// `m̂` (kg).
    pub mass_estimate_kg: T,
    /// Nominal g (m/s²).
    pub gravity_m_s2: T,
    /// Smallest `|e0|` accepted (`B_ev` of (14) is singular at e0 = 0).
    pub guard_e0_min: T,
    /// Smallest `cos θ cos φ` accepted by (67).
    pub guard_tilt_min: T,
    /// Per-axis output scale `S` of the similarity rule.
    pub torque_scale: [T; 3],
    /// Altitude feedback scale `r`.
    pub force_scale: T,
}

fn v3<T: Real>(a: [T; 3]) -> Vector3<T> {
    Vector3::new(a[0], a[1], a[2])
}

fn a3<T: Real>(v: &Vector3<T>) -> [T; 3] {
    [v.x, v.y, v.z]
}

/// A field of a C struct that names no variant.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct BadEnum(pub &'static str);

impl<T: Real> quadctl_switching<T> {
    fn to_core(self, field: &'static str) -> Result<Switching<T>, BadEnum> {
        match self.kind {
            QUADCTL_SWITCH_SIGN => Ok(Switching::Sign),
            QUADCTL_SWITCH_SATURATION => Ok(Switching::Saturation { phi: self.phi }),
            QUADCTL_SWITCH_TANH => Ok(Switching::Tanh { phi: self.phi }),
            _ => Err(BadEnum(field)),
        }
    }

    fn from_core(s: &Switching<T>) -> Self {
        match *s {
            Switching::Sign => Self {
                kind: QUADCTL_SWITCH_SIGN,
                phi: T::zero(),
            },
            Switching::Saturation { phi } => Self {
                kind: QUADCTL_SWITCH_SATURATION,
                phi,
            },
            Switching::Tanh { phi } => Self {
                kind: QUADCTL_SWITCH_TANH,
                phi,
            },
        }
    }
}

impl<T: Real> quadctl_xian2015_params<T> {
    pub(crate) fn to_core(self) -> Result<Xian2015Params<T>, BadEnum> {
        Ok(Xian2015Params {
            k1: v3(self.k1),
            k2: self.k2,
            k1z_n: self.k1z_n,
            k2z: self.k2z,
            nn_update_gain: SVector::<T, NN_HIDDEN>::from(self.nn_update_gain),
            eps1: self.eps1,
            eps2: self.eps2,
            vbar: SMatrix::<T, NN_INPUTS, NN_HIDDEN>::from_fn(|i, k| self.vbar[i][k]),
            gravity_ff_n: self.gravity_ff_n,
            attitude_filter_init: match self.attitude_filter_init {
                QUADCTL_FILTER_INIT_P_ZERO => AttitudeFilterInit::PZero,
                QUADCTL_FILTER_INIT_RF_ZERO => AttitudeFilterInit::RfZero,
                _ => return Err(BadEnum("attitude_filter_init")),
            },
            nn_enabled: self.nn_enabled != 0,
            attitude_switch: self.attitude_switch.to_core("attitude_switch.kind")?,
            altitude_switch: self.altitude_switch.to_core("altitude_switch.kind")?,
            guards: Guards {
                e0_min: self.guard_e0_min,
                tilt_min: self.guard_tilt_min,
            },
            torque_scale: v3(self.torque_scale),
            force_scale: self.force_scale,
        })
    }

    pub(crate) fn from_core(p: &Xian2015Params<T>) -> Self {
        Self {
            k1: a3(&p.k1),
            k2: p.k2,
            k1z_n: p.k1z_n,
            k2z: p.k2z,
            nn_update_gain: core::array::from_fn(|i| p.nn_update_gain[i]),
            eps1: p.eps1,
            eps2: p.eps2,
            vbar: core::array::from_fn(|i| core::array::from_fn(|k| p.vbar[(i, k)])),
            gravity_ff_n: p.gravity_ff_n,
            attitude_filter_init: match p.attitude_filter_init {
                AttitudeFilterInit::PZero => QUADCTL_FILTER_INIT_P_ZERO,
                AttitudeFilterInit::RfZero => QUADCTL_FILTER_INIT_RF_ZERO,
            },
            nn_enabled: u8::from(p.nn_enabled),
            attitude_switch: quadctl_switching::from_core(&p.attitude_switch),
            altitude_switch: quadctl_switching::from_core(&p.altitude_switch),
            guard_e0_min: p.guards.e0_min,
            guard_tilt_min: p.guards.tilt_min,
            torque_scale: a3(&p.torque_scale),
            force_scale: p.force_scale,
        }
    }
}

impl<T: Real> quadctl_altitude_pd<T> {
    fn to_core(self) -> AltitudePd<T> {
        AltitudePd {
            kp_n_per_m: self.kp_n_per_m,
            kd_n_s_per_m: self.kd_n_s_per_m,
            mass_estimate_kg: self.mass_estimate_kg,
            gravity_m_s2: self.gravity_m_s2,
        }
    }

    fn from_core(a: &AltitudePd<T>) -> Self {
        Self {
            kp_n_per_m: a.kp_n_per_m,
            kd_n_s_per_m: a.kd_n_s_per_m,
            mass_estimate_kg: a.mass_estimate_kg,
            gravity_m_s2: a.gravity_m_s2,
        }
    }
}

impl<T: Real> quadctl_pd_params<T> {
    pub(crate) fn to_core(self) -> PdParams<T> {
        PdParams {
            kp_nm: v3(self.kp_nm),
            kd_nm_s: v3(self.kd_nm_s),
            inertia_estimate_kg_m2: v3(self.inertia_estimate_kg_m2),
            altitude: self.altitude.to_core(),
            guard_tilt_min: self.guard_tilt_min,
        }
    }

    pub(crate) fn from_core(p: &PdParams<T>) -> Self {
        Self {
            kp_nm: a3(&p.kp_nm),
            kd_nm_s: a3(&p.kd_nm_s),
            inertia_estimate_kg_m2: a3(&p.inertia_estimate_kg_m2),
            altitude: quadctl_altitude_pd::from_core(&p.altitude),
            guard_tilt_min: p.guard_tilt_min,
        }
    }
}

impl<T: Real> quadctl_so3_params<T> {
    pub(crate) fn to_core(self) -> GeometricParams<T> {
        GeometricParams {
            k_r_nm: v3(self.k_r_nm),
            k_omega_nm_s: v3(self.k_omega_nm_s),
            inertia_estimate_kg_m2: v3(self.inertia_estimate_kg_m2),
            altitude: self.altitude.to_core(),
            guard_tilt_min: self.guard_tilt_min,
        }
    }

    pub(crate) fn from_core(p: &GeometricParams<T>) -> Self {
        Self {
            k_r_nm: a3(&p.k_r_nm),
            k_omega_nm_s: a3(&p.k_omega_nm_s),
            inertia_estimate_kg_m2: a3(&p.inertia_estimate_kg_m2),
            altitude: quadctl_altitude_pd::from_core(&p.altitude),
            guard_tilt_min: p.guard_tilt_min,
        }
    }
}

impl<T: Real> quadctl_rise_gains<T> {
    fn to_core(self) -> RiseGains<T> {
        RiseGains {
            ks: self.ks,
            alpha1: self.alpha1,
            alpha2: self.alpha2,
            beta: self.beta,
        }
    }

    fn from_core(g: &RiseGains<T>) -> Self {
        Self {
            ks: g.ks,
            alpha1: g.alpha1,
            alpha2: g.alpha2,
            beta: g.beta,
        }
    }
}

impl<T: Real> quadctl_rise_params<T> {
    pub(crate) fn to_core(self) -> RiseParams<T> {
        RiseParams {
            attitude: self.attitude.to_core(),
            altitude: self.altitude.to_core(),
            mass_estimate_kg: self.mass_estimate_kg,
            gravity_m_s2: self.gravity_m_s2,
            guard_e0_min: self.guard_e0_min,
            guard_tilt_min: self.guard_tilt_min,
            torque_scale: v3(self.torque_scale),
            force_scale: self.force_scale,
        }
    }

    pub(crate) fn from_core(p: &RiseParams<T>) -> Self {
        Self {
            attitude: quadctl_rise_gains::from_core(&p.attitude),
            altitude: quadctl_rise_gains::from_core(&p.altitude),
            mass_estimate_kg: p.mass_estimate_kg,
            gravity_m_s2: p.gravity_m_s2,
            guard_e0_min: p.guard_e0_min,
            guard_tilt_min: p.guard_tilt_min,
            torque_scale: a3(&p.torque_scale),
            force_scale: p.force_scale,
        }
    }
}

/// Each C params struct stands for its core params type (`crate::api::make` builds the law).
macro_rules! c_params {
    ($($c:ident => $core:ident $([$bad:ident])?),* $(,)?) => {$(
        impl<T: Real> crate::api::CParams<T> for $c<T> {
            type Core = $core<T>;
            fn core(&self) -> Result<$core<T>, crate::api::Problem> {
                c_params!(@ self $($bad)?)
            }
        }
    )*};
    (@ $s:ident $bad:ident) => {
        $s.to_core().map_err(|$bad(f)| crate::api::Problem::BadEnum(f))
    };
    (@ $s:ident) => {
        Ok($s.to_core())
    };
}
c_params!(
    quadctl_xian2015_params => Xian2015Params [BadEnum],
    quadctl_pd_params => PdParams,
    quadctl_so3_params => GeometricParams,
    quadctl_rise_params => RiseParams,
);
