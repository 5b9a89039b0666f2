//! Gains of the baselines: one documented rule, pole placement on the linearised error
//! dynamics of a vehicle's own m and J (the `*_for` functions; the plain ones are the paper's
//! vehicle, J = diag(1.25, 1.25, 2.5) kg·m², m = 2 kg), never tuned on the comparison cases:
//! critically damped (ζ = 1), attitude ω_n = 10 rad/s (ten times the reference's 1 rad/s, half
//! the OFB filter's k2 = 20), altitude ω_n = 5 rad/s.

use crate::baseline::AltitudePd;
use crate::baseline::geometric::GeometricParams;
use crate::baseline::pd::PdParams;
use crate::baseline::px4::Px4Params;
use crate::baseline::rise::{RiseGains, RiseParams};
use crate::baseline::se3::Se3Params;
use crate::defaults::{DEFAULT_E0_MIN, DEFAULT_TILT_MIN, NOMINAL_G_M_S2};
use crate::scalar::{Real, c};
use nalgebra::Vector3;

type AltitudePdConfig = AltitudePd<f64>;
type PdConfig = PdParams<f64>;
type GeometricConfig = GeometricParams<f64>;
type Se3Config = Se3Params<f64>;
type Px4Config = Px4Params<f64>;
type RiseConfig = RiseParams<f64>;

/// The paper's vehicle inertia `diag(J)` (kg·m²), (86).
pub const INERTIA_KG_M2: [f64; 3] = [1.25, 1.25, 2.5];
/// The paper's vehicle mass (kg), (86).
pub const MASS_KG: f64 = 2.0;
const WN_ATT: f64 = 10.0;
const WN_ALT: f64 = 5.0;

/// `m z̈ = k_p e + k_d ė`: `k_p = m ω_n²`, `k_d = 2 m ω_n`.
pub fn altitude_for<T: Real>(m: T) -> AltitudePd<T> {
    let wn = c::<T>(WN_ALT);
    AltitudePd {
        kp_n_per_m: m * wn * wn,
        kd_n_s_per_m: c::<T>(2.0) * m * wn,
        mass_estimate_kg: m,
        gravity_m_s2: c(NOMINAL_G_M_S2),
    }
}

/// [`altitude_for`] the paper's vehicle.
pub fn altitude() -> AltitudePdConfig {
    altitude_for(MASS_KG)
}

/// `e_v ≈ θ/2`: `J θ̈ = −(K_p/2)θ − K_d θ̇` ⇒ `K_p = 2Jω_n²`, `K_d = 2Jω_n`.
pub fn pd_for<T: Real>(m: T, j: [T; 3]) -> PdParams<T> {
    let (two, wn) = (c::<T>(2.0), c::<T>(WN_ATT));
    PdParams {
        kp_nm: Vector3::from(j.map(|j| two * j * wn * wn)),
        kd_nm_s: Vector3::from(j.map(|j| two * j * wn)),
        inertia_estimate_kg_m2: Vector3::from(j),
        altitude: altitude_for(m),
        guard_tilt_min: c(DEFAULT_TILT_MIN),
    }
}

/// [`pd_for`] the paper's vehicle.
pub fn pd() -> PdConfig {
    pd_for(MASS_KG, INERTIA_KG_M2)
}

/// `e_R ≈ θ`: `J θ̈ = −k_R θ − k_Ω θ̇` ⇒ `k_R = Jω_n²`, `k_Ω = 2Jω_n`.
pub fn geometric_for<T: Real>(m: T, j: [T; 3]) -> GeometricParams<T> {
    let (two, wn) = (c::<T>(2.0), c::<T>(WN_ATT));
    GeometricParams {
        k_r_nm: Vector3::from(j.map(|j| j * wn * wn)),
        k_omega_nm_s: Vector3::from(j.map(|j| two * j * wn)),
        inertia_estimate_kg_m2: Vector3::from(j),
        altitude: altitude_for(m),
        guard_tilt_min: c(DEFAULT_TILT_MIN),
    }
}

/// [`geometric_for`] the paper's vehicle.
pub fn geometric() -> GeometricConfig {
    geometric_for(MASS_KG, INERTIA_KG_M2)
}

/// SE(3): position poles at 2 rad/s (critically damped, `k_x = mω²`, `k_v = 2mω`), attitude
/// at 8 rad/s (`k_R = Jω²`, `k_Ω = 2Jω`): a position loop four times slower than its
/// attitude loop ([`Se3Params::pole_placement`]).
pub fn se3_for(m: f64, j: [f64; 3]) -> Se3Config {
    Se3Params::pole_placement(m, Vector3::from(j), 2.0, 8.0)
}

/// [`se3_for`] the paper's vehicle.
pub fn se3() -> Se3Config {
    se3_for(MASS_KG, INERTIA_KG_M2)
}

/// PX4's default multicopter gains ([`Px4Params::px4_defaults`]: per-unit-mass and
/// per-unit-inertia gains, with the vehicle's m and J as its estimates).
pub fn px4_for(m: f64, j: [f64; 3]) -> Px4Config {
    Px4Params::px4_defaults(m, Vector3::from(j))
}

/// [`px4_for`] the paper's vehicle.
pub fn px4() -> Px4Config {
    px4_for(MASS_KG, INERTIA_KG_M2)
}

/// On the paper's vehicle, without the integral, `τ ≈ −(k_s+1)(θ̇ + α1 θ)` ⇒
/// `k_s + 1 = 2Jω_n`, `α1 = Jω_n²/(k_s+1)` (J of the roll/pitch axes; one scalar gain for
/// all three). `α2 = α1`; `β` above the bound of the disturbance terms and their derivative:
/// ½|τ_d| + ½|τ̇_d| = 0.2 N·m → 0.5; altitude |d_z| + |ḋ_z| = 8 N → 10. The law's `k_s + 1`
/// has a unit term (on a 30 g vehicle `2Jω_n − 1 < 0`), so on another vehicle the same
/// poles are kept by the output scales `S = J/J_paper`, `r = m/m_paper` of the similarity
/// rule (`docs/vehicles.md`), with `m̂ = m`.
pub fn rise_for<T: Real>(m: T, j: [T; 3]) -> RiseParams<T> {
    // The gains are the paper's vehicle's (f64 constants), the scales the vehicle's own.
    let jp = INERTIA_KG_M2;
    let ks = 2.0 * jp[0] * WN_ATT - 1.0;
    let a1 = jp[0] * WN_ATT * WN_ATT / (ks + 1.0);
    let ksz = 2.0 * MASS_KG * WN_ALT - 1.0;
    let a1z = MASS_KG * WN_ALT * WN_ALT / (ksz + 1.0);
    RiseParams {
        attitude: RiseGains {
            ks: c(ks),
            alpha1: c(a1),
            alpha2: c(a1),
            beta: c(0.5),
        },
        altitude: RiseGains {
            ks: c(ksz),
            alpha1: c(a1z),
            alpha2: c(a1z),
            beta: c(10.0),
        },
        mass_estimate_kg: m,
        gravity_m_s2: c(NOMINAL_G_M_S2),
        guard_e0_min: c(DEFAULT_E0_MIN),
        guard_tilt_min: c(DEFAULT_TILT_MIN),
        // Written out: a run-time index into the f64 table would convert in software on
        // an MCU without a double FPU.
        torque_scale: Vector3::new(
            j[0] / c::<T>(jp[0]),
            j[1] / c::<T>(jp[1]),
            j[2] / c::<T>(jp[2]),
        ),
        force_scale: m / c::<T>(MASS_KG),
    }
}

/// [`rise_for`] the paper's vehicle.
pub fn rise() -> RiseConfig {
    rise_for(MASS_KG, INERTIA_KG_M2)
}
