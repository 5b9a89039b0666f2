//! The controller handle, the I/O structs, the status codes, and every function of the API
//! written once, generic over the precision ([`Precision`]); `crate::exports` exports each twice
//! by hand (`_f32`, `_f64`): cbindgen reads the source, not macro expansions.

use core::ffi::c_char;
use core::fmt::{self, Write};

use quadctl_core::baseline::{FullReference, FullStateInput};
use quadctl_core::measurement::Measurement;
use quadctl_core::nalgebra::{SMatrix, Vector3};
use quadctl_core::ofb::{OfbInput, XIAN2015_VBAR, XIAN2015_VBAR_F32, Xian2015Params};
use quadctl_core::registry::LawParams;
use quadctl_core::scalar::c;
use quadctl_core::{Command, ControlError, ParamError, Quat, Real, Sampled, Term};

use crate::params::quadctl_xian2015_params;

/// 64-bit words of a [`quadctl_controller_f32`] (1 KiB).
pub const QUADCTL_CONTROLLER_F32_WORDS: usize = 128;
/// 64-bit words of a [`quadctl_controller_f64`] (2 KiB).
pub const QUADCTL_CONTROLLER_F64_WORDS: usize = 256;

/// Storage for one `float` controller, owned by the caller (static, stack or a struct member;
/// 8-byte aligned by its type). Opaque: only `quadctl_*_f32` functions read or write it.
#[repr(C)]
pub struct quadctl_controller_f32 {
    /// The controller's bytes.
    pub opaque: [u64; QUADCTL_CONTROLLER_F32_WORDS],
}

/// Storage for one `double` controller (see [`quadctl_controller_f32`]).
#[repr(C)]
pub struct quadctl_controller_f64 {
    /// The controller's bytes.
    pub opaque: [u64; QUADCTL_CONTROLLER_F64_WORDS],
}

/// What every law measures: attitude and altitude.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct quadctl_output<T> {
    /// Measured attitude, unit quaternion, scalar first; `R(q)` of (3) maps world to body.
    pub q: [T; 4],
    /// Measured altitude (m, up).
    pub z_m: T,
}

/// The rates only the full-state baselines measure (the output-feedback law takes none).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct quadctl_rates<T> {
    /// Body angular rate ω (rad/s, body axes).
    pub omega_rad_s: [T; 3],
    /// Vertical speed ż (m/s, up).
    pub zdot_m_s: T,
}

/// The reference: desired attitude and its rates, desired altitude and its derivatives.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct quadctl_reference<T> {
    /// Desired attitude `q_d` (unit, scalar first).
    pub q_d: [T; 4],
    /// `ω_d` (rad/s, desired body frame).
    pub omega_d_rad_s: [T; 3],
    /// `ω̇_d` (rad/s²).
    pub omega_d_dot_rad_s2: [T; 3],
    /// `z_d` (m).
    pub z_d_m: T,
    /// `ż_d` (m/s); read by the full-state baselines, not by the output-feedback law's (79).
    pub zdot_d_m_s: T,
    /// `z̈_d` (m/s²); read by the full-state baselines.
    pub zddot_d_m_s2: T,
}

/// The command to hold until the next tick.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct quadctl_command<T> {
    /// Collective thrust along body z (N).
    pub thrust_n: T,
    /// Body torque (N·m, body axes).
    pub torque_nm: [T; 3],
}

/// The result of a call. `QUADCTL_OK` is 0; every other value is an error, and
/// `quadctl_error_message_*` gives its numbers. 32 bits wide whatever the compiler's enum size
/// (`-fshort-enums`).
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum quadctl_status {
    /// Success.
    QUADCTL_OK = 0,
    /// A required pointer is NULL.
    QUADCTL_ERR_NULL = 1,
    /// The controller was not initialised, or its initialisation failed.
    QUADCTL_ERR_NOT_INITIALISED = 2,
    /// A parameter is invalid (the message names the field).
    QUADCTL_ERR_PARAM = 3,
    /// Rates given to the output-feedback law, which measures no velocity.
    QUADCTL_ERR_RATES_GIVEN = 4,
    /// A full-state law was given no rates.
    QUADCTL_ERR_RATES_MISSING = 5,
    /// The period `dt_s` is not positive and finite.
    QUADCTL_ERR_DT = 6,
    /// A quaternion is not of unit norm (`|‖q‖² − 1| > 1e-5`).
    QUADCTL_ERR_NOT_UNIT = 7,
    /// A measurement or reference value is NaN or infinite.
    QUADCTL_ERR_INPUT_NON_FINITE = 8,
    /// `|e0|` fell below the guard: attitude error near 180°, where the law is singular.
    QUADCTL_ERR_ATTITUDE_BARRIER = 9,
    /// `cos θ cos φ` fell below the guard: the thrust of (67) is unbounded.
    QUADCTL_ERR_TILT = 10,
    /// The law's state or command became non-finite.
    QUADCTL_ERR_NON_FINITE = 11,
    /// Another guard of the law (not raised by the laws of this API).
    QUADCTL_ERR_GUARD = 12,
}

use quadctl_status::*;

/// What the last call on a controller refused, with its numbers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Problem {
    Null(&'static str),
    NotInitialised,
    Param(ParamError),
    BadEnum(&'static str),
    RatesGiven,
    RatesMissing,
    Dt(f64),
    NotUnit(&'static str, f64),
    Control(ControlError),
}

impl Problem {
    fn status(&self) -> quadctl_status {
        match self {
            Problem::Null(_) => QUADCTL_ERR_NULL,
            Problem::NotInitialised => QUADCTL_ERR_NOT_INITIALISED,
            Problem::Param(_) | Problem::BadEnum(_) => QUADCTL_ERR_PARAM,
            Problem::RatesGiven => QUADCTL_ERR_RATES_GIVEN,
            Problem::RatesMissing => QUADCTL_ERR_RATES_MISSING,
            Problem::Dt(_) => QUADCTL_ERR_DT,
            Problem::NotUnit(..) => QUADCTL_ERR_NOT_UNIT,
            Problem::Control(e) => match e {
                ControlError::AttitudeBarrier { .. } => QUADCTL_ERR_ATTITUDE_BARRIER,
                ControlError::TiltSingular { .. } => QUADCTL_ERR_TILT,
                ControlError::NonFinite {
                    term: Term::Measurement | Term::Reference,
                } => QUADCTL_ERR_INPUT_NON_FINITE,
                ControlError::NonFinite { .. } => QUADCTL_ERR_NON_FINITE,
                _ => QUADCTL_ERR_GUARD,
            },
        }
    }
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Problem::Null(what) => write!(f, "{what} is NULL"),
            Problem::NotInitialised => {
                f.write_str("controller not initialised (no quadctl_init_* call on it succeeded)")
            }
            Problem::Param(e) => write!(f, "invalid parameter: {e}"),
            Problem::BadEnum(field) => write!(f, "invalid parameter: {field} names no option"),
            Problem::RatesGiven => {
                f.write_str("the output-feedback law measures no velocity: pass NULL for the rates")
            }
            Problem::RatesMissing => {
                f.write_str("this full-state law needs the rates (NULL given)")
            }
            Problem::Dt(dt) => write!(f, "dt_s = {dt}: the period must be positive and finite"),
            Problem::NotUnit(which, n2) => {
                write!(f, "{which} is not a unit quaternion (|q|^2 = {n2:.7})")
            }
            Problem::Control(e) => e.fmt(f),
        }
    }
}

/// The laws of the C API: each attitude law of the registry (`quadctl_core::for_each_law!`),
/// and how a step reaches it.
macro_rules! c_laws {
    (
        []
        [$(($v:ident, $kind:literal, $class:ident, $law:ident, $($rest:tt)*)),*]
        $pose:tt
    ) => {
        #[derive(Clone, Copy)]
        pub(crate) enum Law<T: Real> {
            $($v(Sampled<T, quadctl_core::registry::$law<T>>),)*
        }

        $(
            impl<T: Real> From<Sampled<T, quadctl_core::registry::$law<T>>> for Law<T> {
                fn from(s: Sampled<T, quadctl_core::registry::$law<T>>) -> Self {
                    Law::$v(s)
                }
            }
        )*

        impl<T: Real> Law<T> {
            /// One tick: the output-feedback law from `ofb` (no rates), the others from
            /// `full`.
            fn step(
                &mut self,
                ofb: impl FnOnce() -> Result<OfbInput<T>, Problem>,
                full: impl FnOnce() -> Result<FullStateInput<T>, Problem>,
                dt_s: T,
            ) -> Result<Result<Command<T>, ControlError>, Problem> {
                Ok(match self {
                    $(Law::$v(s) => c_input!($class, s, ofb, full, dt_s),)*
                })
            }

            fn reset(&mut self) {
                match self {
                    $(Law::$v(s) => s.reset(),)*
                }
            }
        }
    };
}

/// A step of an attitude law, from its class's input.
macro_rules! c_input {
    (ofb, $s:ident, $ofb:ident, $full:ident, $dt:ident) => {
        $s.step(&$ofb()?, $dt).map(|t| t.command)
    };
    ($class:ident, $s:ident, $ofb:ident, $full:ident, $dt:ident) => {
        $s.step(&$full()?, $dt).map(|t| t.command)
    };
}

quadctl_core::for_each_law!(c_laws!);

/// What a controller block holds. `magic` first (repr(C)): a block no init has written is
/// refused, not read as a controller.
#[repr(C)]
pub(crate) struct Inner<T: Real> {
    magic: u64,
    law: Option<Law<T>>,
    last: Option<Problem>,
}

/// The two precisions: their storage type and the tag that marks an initialised block.
pub(crate) trait Precision: Real {
    type Block;
    const MAGIC: u64;
    fn vbar() -> [[Self; 10]; 11];
    fn widen(self) -> f64;
}

impl Precision for f32 {
    type Block = quadctl_controller_f32;
    const MAGIC: u64 = u64::from_le_bytes(*b"qctl-f32");
    fn vbar() -> [[f32; 10]; 11] {
        XIAN2015_VBAR_F32
    }
    fn widen(self) -> f64 {
        self.to_f64_exact()
    }
}

impl Precision for f64 {
    type Block = quadctl_controller_f64;
    const MAGIC: u64 = u64::from_le_bytes(*b"qctl-f64");
    fn vbar() -> [[f64; 10]; 11] {
        XIAN2015_VBAR
    }
    fn widen(self) -> f64 {
        self
    }
}

// The blocks hold the largest law of their precision and are aligned for it.
const _: () = {
    use core::mem::{align_of, size_of};
    assert!(size_of::<Inner<f32>>() <= size_of::<quadctl_controller_f32>());
    assert!(size_of::<Inner<f64>>() <= size_of::<quadctl_controller_f64>());
    assert!(align_of::<Inner<f32>>() <= align_of::<quadctl_controller_f32>());
    assert!(align_of::<Inner<f64>>() <= align_of::<quadctl_controller_f64>());
};

/// Writes a controller (or a failed one, holding the reason) into `block`.
///
/// # Safety
/// `block` is NULL or valid for writes of a `T::Block`.
pub(crate) unsafe fn init<T: Precision>(
    block: *mut T::Block,
    make: impl FnOnce() -> Result<Law<T>, Problem>,
) -> quadctl_status {
    if block.is_null() {
        return QUADCTL_ERR_NULL;
    }
    let (law, last) = match make() {
        Ok(l) => (Some(l), None),
        Err(p) => (None, Some(p)),
    };
    let status = last.map_or(QUADCTL_OK, |p| p.status());
    // SAFETY: the caller's block is valid for writes, large and aligned enough (asserted).
    unsafe {
        block.cast::<Inner<T>>().write(Inner {
            magic: T::MAGIC,
            law,
            last,
        })
    };
    status
}

/// The controller an init wrote into `block`: a pointer to it, or why there is none (NULL, or
/// a block without an init's tag). The one check of every call on a block.
///
/// # Safety
/// `block` is NULL or valid for reads of a `T::Block`.
pub(crate) unsafe fn lookup<T: Precision>(
    block: *const T::Block,
) -> Result<*mut Inner<T>, Problem> {
    if block.is_null() {
        return Err(Problem::Null("controller"));
    }
    // SAFETY: valid for reads; the tag is the block's first word (Inner is repr(C)).
    let magic = unsafe { block.cast::<u64>().read() };
    // A block with the tag was written by `init` as an `Inner<T>`.
    match magic == T::MAGIC {
        true => Ok(block.cast::<Inner<T>>().cast_mut()),
        false => Err(Problem::NotInitialised),
    }
}

pub(crate) fn quat<T: Precision>(q: &[T; 4], which: &'static str) -> Result<Quat<T>, Problem> {
    let finite = q.iter().all(|x| x.is_finite());
    let q = Quat::new(q[0], q[1], q[2], q[3]);
    let n2 = q.w * q.w + q.v.norm_squared();
    // Finite components off the unit sphere (an overflowing |q|² is ∞, off too); a NaN or ∞ is the
    // law's to report, as a non-finite measurement or reference.
    if finite && (n2 - T::one()).abs() > c::<T>(1e-5) {
        return Err(Problem::NotUnit(which, n2.widen()));
    }
    Ok(q)
}

pub(crate) fn v3<T: Real>(a: &[T; 3]) -> Vector3<T> {
    Vector3::new(a[0], a[1], a[2])
}

/// # Safety
/// Each pointer is NULL or valid for the reads/writes of its type; `block` as in [`lookup`],
/// and not aliased during the call.
pub(crate) unsafe fn step<T: Precision>(
    block: *mut T::Block,
    y: *const quadctl_output<T>,
    rates: *const quadctl_rates<T>,
    reference: *const quadctl_reference<T>,
    dt_s: T,
    out: *mut quadctl_command<T>,
) -> quadctl_status {
    // SAFETY: the caller's contract: readable, and exclusive during the call.
    let ctl = match unsafe { lookup::<T>(block) } {
        Ok(p) => unsafe { &mut *p },
        Err(e) => return e.status(),
    };
    let Some(law) = ctl.law.as_mut() else {
        // A failed init: its reason stays the block's last error.
        return QUADCTL_ERR_NOT_INITIALISED;
    };
    // SAFETY: the caller's contract (NULL or valid).
    let (y, rates, r) = unsafe { (y.as_ref(), rates.as_ref(), reference.as_ref()) };
    let result = (|| {
        let y = y.ok_or(Problem::Null("y"))?;
        let r = r.ok_or(Problem::Null("reference"))?;
        if out.is_null() {
            return Err(Problem::Null("out"));
        }
        if !(dt_s > T::zero() && dt_s.is_finite()) {
            return Err(Problem::Dt(dt_s.widen()));
        }
        let q = quat(&y.q, "q")?;
        let q_d = quat(&r.q_d, "q_d")?;
        // The canonical measurement (`quadctl_core::measurement`): `q` and `z` from `y`, ω and
        // `ż` from `rates` when given; the horizontal position and velocity, which no law of the
        // C API reads, NaN.
        let measured = |w: Option<&quadctl_rates<T>>| {
            let nan: T = c(f64::NAN);
            Measurement::attitude_altitude(
                q,
                w.map_or(Vector3::repeat(nan), |w| v3(&w.omega_rad_s)),
                y.z_m,
                w.map_or(nan, |w| w.zdot_m_s),
            )
        };
        let reference = FullReference {
            q_d,
            omega_d_rad_s: v3(&r.omega_d_rad_s),
            omega_d_dot_rad_s2: v3(&r.omega_d_dot_rad_s2),
            z_d_m: r.z_d_m,
            zdot_d_m_s: r.zdot_d_m_s,
            zddot_d_m_s2: r.zddot_d_m_s2,
        };
        let full = |rates: Option<&quadctl_rates<T>>| {
            let w = rates.ok_or(Problem::RatesMissing)?;
            Ok(FullStateInput::new(&measured(Some(w)), reference))
        };
        let ofb = || {
            if rates.is_some() {
                return Err(Problem::RatesGiven);
            }
            Ok(OfbInput::new(&measured(None), reference.tracking()))
        };
        law.step(ofb, || full(rates), dt_s)?
            .map_err(Problem::Control)
    })();
    match result {
        Ok(cmd) => {
            // SAFETY: `out` checked non-NULL; valid for writes by the caller's contract.
            unsafe {
                out.write(quadctl_command {
                    thrust_n: cmd.thrust_n,
                    torque_nm: [cmd.torque_nm.x, cmd.torque_nm.y, cmd.torque_nm.z],
                })
            };
            ctl.last = None;
            QUADCTL_OK
        }
        Err(p) => {
            ctl.last = Some(p);
            p.status()
        }
    }
}

/// # Safety
/// As [`lookup`], and the block not aliased during the call.
pub(crate) unsafe fn reset<T: Precision>(block: *mut T::Block) -> quadctl_status {
    // SAFETY: the caller's contract: readable, and exclusive during the call.
    match unsafe { lookup::<T>(block) } {
        Err(e) => e.status(),
        Ok(p) => {
            // SAFETY: as above.
            let ctl = unsafe { &mut *p };
            match ctl.law.as_mut() {
                Some(l) => l.reset(),
                // A failed init: its reason stays the block's last error.
                None => return QUADCTL_ERR_NOT_INITIALISED,
            }
            ctl.last = None;
            QUADCTL_OK
        }
    }
}

/// Writes as much of a message as fits, NUL-terminated; counts all of it. Writes through the
/// raw pointer: the caller's buffer may be uninitialised memory.
pub(crate) struct CBuf {
    buf: *mut u8,
    cap: usize,
    len: usize,
}

impl Write for CBuf {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        for &b in s.as_bytes() {
            if self.len + 1 < self.cap {
                // SAFETY: len + 1 < cap: inside the caller's `cap` bytes.
                unsafe { self.buf.add(self.len).write(b) };
            }
            self.len += 1;
        }
        Ok(())
    }
}

/// # Safety
/// `block` is NULL or valid for reads of a `T::Block`; `buf` is NULL or valid for `len` bytes.
pub(crate) unsafe fn message<T: Precision>(
    block: *const T::Block,
    buf: *mut c_char,
    len: usize,
) -> usize {
    // SAFETY: the caller's contract; the block is only read.
    let ctl = unsafe { lookup::<T>(block) }.map(|p| unsafe { &*p });
    let cap = if buf.is_null() { 0 } else { len };
    let mut w = CBuf {
        buf: buf.cast::<u8>(),
        cap,
        len: 0,
    };
    let _ = match ctl {
        Err(e) => write!(w, "{e}"),
        Ok(Inner { last: None, .. }) => w.write_str("no error"),
        Ok(Inner { last: Some(p), .. }) => write!(w, "{p}"),
    };
    let n = w.len;
    if cap > 0 {
        // SAFETY: n.min(cap - 1) < cap.
        unsafe { w.buf.add(n.min(cap - 1)).write(0) };
    }
    n
}

/// The law of C params `p` (NULL refused): its core params validated by the law's constructor.
pub(crate) fn make<T: Precision, P: CParams<T>>(p: Option<&P>) -> Result<Law<T>, Problem>
where
    Law<T>: From<Sampled<T, <P::Core as LawParams<T>>::Law>>,
{
    let p = p.ok_or(Problem::Null("params"))?;
    let law = p.core()?.build().map_err(Problem::Param)?;
    Ok(Law::from(Sampled::new(law)))
}

/// A C params struct: the core params type it stands for.
pub(crate) trait CParams<T: Real> {
    /// The core params type.
    type Core: LawParams<T>;
    /// The core params (an enum field naming no option refused).
    fn core(&self) -> Result<Self::Core, Problem>;
}

pub(crate) fn paper<T: Precision>() -> quadctl_xian2015_params<T> {
    let vbar = T::vbar();
    quadctl_xian2015_params::from_core(&Xian2015Params::paper(SMatrix::from_fn(|i, k| vbar[i][k])))
}

/// Writes `value` through `out` if it is not NULL.
///
/// # Safety
/// `out` is NULL or valid for writes.
pub(crate) unsafe fn put<V>(out: *mut V, value: impl FnOnce() -> V) -> quadctl_status {
    if out.is_null() {
        return QUADCTL_ERR_NULL;
    }
    // SAFETY: non-NULL and valid for writes by the caller's contract.
    unsafe { out.write(value()) };
    QUADCTL_OK
}

/// # Safety
/// `inertia_kg_m2` is NULL or valid for reads of 3 values.
pub(crate) unsafe fn placement<T: Precision, V>(
    mass_kg: T,
    inertia_kg_m2: *const T,
    out: *mut V,
    f: impl FnOnce(T, [T; 3]) -> V,
) -> quadctl_status {
    if inertia_kg_m2.is_null() {
        return QUADCTL_ERR_NULL;
    }
    // SAFETY: non-NULL, and 3 readable values by the caller's contract.
    let j = unsafe { [0, 1, 2].map(|i| inertia_kg_m2.add(i).read()) };
    // SAFETY: the caller's contract.
    unsafe { put(out, || f(mass_kg, j)) }
}
