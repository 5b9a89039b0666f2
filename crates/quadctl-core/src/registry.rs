//! The registry: every law quadctl flies, declared once. Each list of laws elsewhere (the
//! configuration's `kind`s, the engine's dispatch and compiled copies, the position loop around
//! each attitude law, Python's per-tick laws, the firmware's probes) is generated from
//! [`for_each_law!`](crate::for_each_law), so that a new law is its own file and one entry here.
//!
//! The law types the entries name are re-exported here, so that a generated list names them as
//! `quadctl_core::registry::<Law>`.

pub use crate::baseline::geometric::{GeometricParams, GeometricSo3};
pub use crate::baseline::pd::{PdFullState, PdParams};
pub use crate::baseline::px4::{Px4Cascade, Px4Params};
pub use crate::baseline::rise::{RiseFullState, RiseParams};
pub use crate::baseline::se3::{LeeSe3, Se3Params};
pub use crate::ofb::{Xian2015Ofb, Xian2015Params};

/// Calls the macro `cb` with every law, in table order (the order of `quadctl show
/// controllers`): `cb! { [args] [attitude laws] [full-pose laws] }`, where `args` are the tokens
/// given after `cb!` and each entry is a parenthesised tuple.
///
/// An attitude law (it tracks an attitude and an altitude; on a position trajectory it flies
/// inside the output-feedback position loop, `crate::position::PositionLoop`) is
/// `(Variant, "kind", class, Law, Params, PositionVariant, ConfigVariant, [placement], "summary")`:
///
/// - `Variant`: its name in the lists of laws (`AnyLaw::Variant`);
/// - `"kind"`: its `kind` in a scenario's `[controller]` table;
/// - `class`: what it measures and how its state is kept: `ofb` (the paper's output feedback:
///   attitude and altitude only), `stateless` (full state, no state of its own: its lane kernel
///   comes from `StatelessLaw`), `rise` (full state, integrals of its own);
/// - `Law`, `Params`: its validated law type and its params type (both generic over the scalar;
///   `Law::new(params)` validates);
/// - `PositionVariant`: the name of the position loop around it;
/// - `ConfigVariant`: its name in the configuration's list (kept as published);
/// - `[placement]`: the function of [`crate::baseline::placed`] that places its gains on a
///   vehicle's own m and J (`[]` for the paper's law, whose gains are the paper's);
/// - `"summary"`: a one-line description.
///
/// A full-pose law (position, velocity, attitude and body rate; it flies a position trajectory
/// only) is `(Variant, "kind", Law, Params, ConfigVariant, [placement], "summary")`.
///
/// ```
/// macro_rules! kinds {
///     ([] [$(($v:ident, $kind:literal, $($a:tt)*)),*] [$(($pv:ident, $pkind:literal, $($p:tt)*)),*]) => {
///         [$($kind,)* $($pkind),*]
///     };
/// }
/// let kinds: [&str; 6] = quadctl_core::for_each_law!(kinds!);
/// assert_eq!(kinds[0], "xian2015-ofb");
/// assert!(kinds.contains(&"geometric-so3"));
/// ```
#[macro_export]
macro_rules! for_each_law {
    ($cb:ident ! $($args:tt)*) => {
        $cb! {
            [$($args)*]
            [
                (Xian2015Ofb, "xian2015-ofb", ofb, Xian2015Ofb, Xian2015Params, PositionOfb,
                    Xian2015Ofb, [], "the paper's output-feedback controller"),
                (PdFullState, "pd-fullstate", stateless, PdFullState, PdParams, PositionPd,
                    PdFullState, [pd_for],
                    "quaternion PD with gyroscopic compensation (full state)"),
                (GeometricSo3, "geometric-so3", stateless, GeometricSo3, GeometricParams,
                    PositionGeometric, GeometricSo3, [geometric_for],
                    "Lee, Leok & McClamroch (2010) on SO(3) (full state)"),
                (RiseFullState, "rise-fullstate", rise, RiseFullState, RiseParams, PositionRise,
                    RiseFullstate, [rise_for], "continuous RISE (full state)")
            ]
            [
                (LeeSe3, "lee-se3", LeeSe3, Se3Params, LeeSe3, [se3_for],
                    "Lee, Leok & McClamroch (2010) on SE(3) (full pose)"),
                (Px4Cascade, "px4-cascade", Px4Cascade, Px4Params, Px4Cascade, [px4_for],
                    "PX4-style cascade with PX4's default gains (full pose)")
            ]
        }
    };
}

/// The position loop's [`AttitudeLaw`](crate::position::AttitudeLaw) of each full-state
/// attitude law of the registry (on a trajectory it flies inside the position loop).
macro_rules! full_state_in_position_loop {
    ([] [$(($v:ident, $kind:literal, $class:ident, $law:ident, $params:ident, $($rest:tt)*)),*]
        $pose:tt) => {
        $(full_state_in_position_loop!(@ $class, $law, $params);)*
    };
    (@ ofb, $law:ident, $params:ident) => {};
    (@ $class:ident, $law:ident, $params:ident) => {
        crate::position::full_state_attitude_law!($law, $params);
    };
}
crate::for_each_law!(full_state_in_position_loop!);

/// A params type of the registry: the law it makes, and the law's `kind`. A caller generic over
/// the params (the C API's constructors, a user's own table) builds any law through it.
pub trait LawParams<T: crate::Real>: Copy {
    /// The validated law.
    type Law: crate::Controller<T> + Copy;
    /// The law's `kind` (a scenario's `[controller] kind`).
    const KIND: &'static str;
    /// The law, its params validated once (`Law::new`; the error names the field).
    fn build(self) -> Result<Self::Law, crate::ParamError>;
}

/// [`LawParams`] of every law of the registry.
macro_rules! law_params {
    (
        []
        [$(($v:ident, $kind:literal, $class:ident, $law:ident, $params:ident, $($rest:tt)*)),*]
        [$(($fv:ident, $fkind:literal, $flaw:ident, $fparams:ident, $($frest:tt)*)),*]
    ) => {
        $(law_params!(@ $kind, $law, $params);)*
        $(law_params!(@ $fkind, $flaw, $fparams);)*
    };
    (@ $kind:literal, $law:ident, $params:ident) => {
        impl<T: crate::Real> LawParams<T> for $params<T> {
            type Law = $law<T>;
            const KIND: &'static str = $kind;
            fn build(self) -> Result<$law<T>, crate::ParamError> {
                $law::new(self)
            }
        }
    };
}
crate::for_each_law!(law_params!);
