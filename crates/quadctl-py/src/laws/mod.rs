//! The control laws per tick, for someone else's simulator: `quadctl.Xian2015Ofb` and the
//! baselines as [`Sampled`] laws (evaluate at the tick, hold, advance the state by one RK4 step of
//! the period), f64 or f32.
//!
//! Each law takes exactly the input its Rust type declares: the paper's output-feedback law a
//! measurement of `q` and `z` only, so a velocity key is refused by name.

use nalgebra::Vector3;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use quadctl_core::baseline::BaselineDiag;
use quadctl_core::baseline::px4::Px4Diag;
use quadctl_core::baseline::rise::RiseState;
use quadctl_core::baseline::se3::Se3Diag;
use quadctl_core::controller::Controller;
use quadctl_core::ode::Stateless;
use quadctl_core::ofb::{OfbDiag, OfbState};
use quadctl_core::position::{OfbPositionState, PositionLoop, PositionLoopDiag, PositionLoopState};
use quadctl_core::scalar::to_f64;
use quadctl_core::{ControlError, Quat, Real, Sampled};
use quadctl_sim::law::AnyLaw;
use quadctl_sim::{Scenario, compare};

use crate::convert::{config_error, error, to_toml};

mod input;

use input::{Fields, PyInput, input_error};

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Law>()?;
    m.add_function(wrap_pyfunction!(laws, m)?)
}

/// A guard of the law stopped the tick: `GuardError` with `.guard` its name (the `guard`
/// column of a run's summary).
fn guard_error(e: ControlError) -> PyErr {
    let name = quadctl_sim::error::control_guard_name(&e);
    let err = error("GuardError", format!("controller: {e}"));
    Python::attach(|py| {
        let _ = err.value(py).setattr("guard", name);
    });
    err
}

/// A law's state as a dict of named values (`Ŵ` as a 10×3 nested list).
trait StateDict {
    fn fill(&self, d: &Bound<'_, PyDict>) -> PyResult<()>;
}

fn v3<T: Real>(v: &Vector3<T>) -> [f64; 3] {
    [to_f64(v.x), to_f64(v.y), to_f64(v.z)]
}

impl<T: Real> StateDict for OfbState<T> {
    fn fill(&self, d: &Bound<'_, PyDict>) -> PyResult<()> {
        d.set_item("e_f", v3(&self.e_f))?;
        d.set_item("p", v3(&self.p))?;
        d.set_item("xi2", v3(&self.xi2))?;
        let w: Vec<[f64; 3]> = (0..self.w_hat.nrows())
            .map(|i| {
                [
                    to_f64(self.w_hat[(i, 0)]),
                    to_f64(self.w_hat[(i, 1)]),
                    to_f64(self.w_hat[(i, 2)]),
                ]
            })
            .collect();
        d.set_item("w_hat", w)?;
        d.set_item("e_fz", to_f64(self.e_fz))?;
        d.set_item("p_z", to_f64(self.p_z))
    }
}

impl<T: Real> StateDict for RiseState<T> {
    fn fill(&self, d: &Bound<'_, PyDict>) -> PyResult<()> {
        d.set_item("nu", v3(&self.nu))?;
        d.set_item("nu_z", to_f64(self.nu_z))?;
        d.set_item("e2_0", v3(&self.e2_0))?;
        d.set_item("e2z_0", to_f64(self.e2z_0))
    }
}

impl StateDict for Stateless {
    fn fill(&self, _: &Bound<'_, PyDict>) -> PyResult<()> {
        Ok(())
    }
}

/// The PX4 cascade's velocity integral (m/s²).
impl<T: Real> StateDict for Vector3<T> {
    fn fill(&self, d: &Bound<'_, PyDict>) -> PyResult<()> {
        d.set_item("velocity_integral", v3(self))
    }
}

impl<T: Real, A: StateDict> StateDict for PositionLoopState<T, A> {
    fn fill(&self, d: &Bound<'_, PyDict>) -> PyResult<()> {
        let OfbPositionState {
            e_f,
            p_f,
            f_c,
            f_c_dot,
        } = &self.position;
        let pos = PyDict::new(d.py());
        pos.set_item("e_f", v3(e_f))?;
        pos.set_item("p_f", v3(p_f))?;
        pos.set_item("f_c", v3(f_c))?;
        pos.set_item("f_c_dot", v3(f_c_dot))?;
        d.set_item("position", pos)?;
        let att = PyDict::new(d.py());
        self.attitude.fill(&att)?;
        d.set_item("attitude", att)
    }
}

/// The attitude a position law asked for at its last evaluation (`None` for an attitude law,
/// whose `q_d` is an input).
trait Target {
    fn target(&self) -> Option<[f64; 4]> {
        None
    }
}

fn quat4<T: Real>(q: &Quat<T>) -> [f64; 4] {
    [to_f64(q.w), to_f64(q.v.x), to_f64(q.v.y), to_f64(q.v.z)]
}

impl<T: Real> Target for OfbDiag<T> {}
impl<T: Real> Target for BaselineDiag<T> {}
impl<T: Real, D> Target for PositionLoopDiag<T, D> {
    fn target(&self) -> Option<[f64; 4]> {
        Some(quat4(&self.target.q_d))
    }
}
impl<T: Real> Target for Se3Diag<T> {
    fn target(&self) -> Option<[f64; 4]> {
        Some(quat4(&self.target.q_d))
    }
}
impl<T: Real> Target for Px4Diag<T> {
    fn target(&self) -> Option<[f64; 4]> {
        Some(quat4(&self.target.q_d))
    }
}

/// One tick of a sampled law.
fn tick<T: Real, C: Controller<T>>(
    law: &mut Sampled<T, C>,
    name: &str,
    meas: &Bound<'_, PyAny>,
    reference: &Bound<'_, PyAny>,
    dt: T,
) -> PyResult<(f64, [f64; 3], Option<[f64; 4]>)>
where
    C::Input: PyInput<T>,
    C::Diag: Target,
{
    let m = Fields::new(
        meas,
        "measurement",
        <C::Input as PyInput<T>>::MEAS,
        name,
        <C::Input as PyInput<T>>::OUTPUT_ONLY,
    )?;
    let r = Fields::new(
        reference,
        "reference",
        <C::Input as PyInput<T>>::REF,
        name,
        false,
    )?;
    let input = <C::Input as PyInput<T>>::parse(&m, &r)?;
    let t = law.step(&input, dt).map_err(guard_error)?;
    Ok((
        to_f64(t.command.thrust_n),
        v3(&t.command.torque_nm),
        t.diag.target(),
    ))
}

/// The laws a [`Law`] can hold, from the registry (`quadctl_core::for_each_law!`): each attitude
/// law, the position loop around each and the full-pose laws, in f64 or f32, as in the engine.
macro_rules! py_laws {
    (
        [$d:tt]
        [$(($v:ident, $kind:literal, $class:ident, $law:ident, $params:ident, $pv:ident,
            $cv:ident, [$($place:ident)?], $sum:literal)),*]
        [$(($fv:ident, $fkind:literal, $flaw:ident, $fparams:ident, $fcv:ident,
            [$fplace:ident], $fsum:literal)),*]
    ) => {
        /// A law in precision `T`: an attitude law, the position loop around one, a full-pose
        /// law.
        #[allow(clippy::large_enum_variant)]
        enum Laws<T: Real> {
            $($v(Sampled<T, quadctl_core::registry::$law<T>>),)*
            $($pv(Sampled<T, PositionLoop<T, quadctl_core::registry::$law<T>>>),)*
            $($fv(Sampled<T, quadctl_core::registry::$flaw<T>>),)*
        }

        // Inline, not boxed: a law is ~1.5 KB of plain data, stepped in place without an
        // allocation.
        #[allow(clippy::large_enum_variant)]
        enum Inner {
            F64(Laws<f64>),
            F32(Laws<f32>),
        }

        /// `$body` applied to the sampled law `$s` of every variant, with `$t` the variant's
        /// scalar.
        macro_rules! each {
            ($d inner:expr, $d s:ident, $d t:ident => $d body:expr) => {
                match $d inner {
                    Inner::F64(a) => match a {
                        $(Laws::$v($d s) => {
                            type $d t = f64;
                            $d body
                        })*
                        $(Laws::$pv($d s) => {
                            type $d t = f64;
                            $d body
                        })*
                        $(Laws::$fv($d s) => {
                            type $d t = f64;
                            $d body
                        })*
                    },
                    Inner::F32(a) => match a {
                        $(Laws::$v($d s) => {
                            type $d t = f32;
                            $d body
                        })*
                        $(Laws::$pv($d s) => {
                            type $d t = f32;
                            $d body
                        })*
                        $(Laws::$fv($d s) => {
                            type $d t = f32;
                            $d body
                        })*
                    },
                }
            };
        }

        impl Inner {
            /// `law` in `precision` (`f32`: its gains rounded and validated again, as the
            /// engine's `--precision f32` does).
            fn new(precision: &str, law: AnyLaw) -> PyResult<Self> {
                let cast = |e: quadctl_core::ParamError| config_error(e.to_string());
                Ok(match (precision, law) {
                    ("f64", law) => Inner::F64(match law {
                        $(AnyLaw::$v(l) => Laws::$v(Sampled::new(l)),)*
                        $(AnyLaw::$pv(l) => Laws::$pv(Sampled::new(l)),)*
                        $(AnyLaw::$fv(l) => Laws::$fv(Sampled::new(l)),)*
                    }),
                    ("f32", law) => Inner::F32(match law {
                        $(AnyLaw::$v(l) => Laws::$v(Sampled::new(
                            quadctl_core::registry::$law::new(l.params().cast()).map_err(cast)?,
                        )),)*
                        $(AnyLaw::$pv(l) => Laws::$pv(Sampled::new(
                            PositionLoop::new(
                                l.position().cast(),
                                quadctl_core::registry::$law::new(l.attitude().params().cast())
                                    .map_err(cast)?,
                            )
                            .map_err(cast)?,
                        )),)*
                        $(AnyLaw::$fv(l) => Laws::$fv(Sampled::new(
                            quadctl_core::registry::$flaw::new(l.params().cast()).map_err(cast)?,
                        )),)*
                    }),
                    (p, _) => {
                        return Err(config_error(format!(
                            "precision = `{p}`: expected \"f64\" or \"f32\""
                        )));
                    }
                })
            }

            fn is_position_loop(&self) -> bool {
                matches!(
                    self,
                    $(Inner::F64(Laws::$pv(_)) | Inner::F32(Laws::$pv(_)))|*
                )
            }
        }

        /// The laws of the registry as Python's classes are made from them (`quadctl.Law`'s
        /// subclasses): each one's class name, `kind`, summary and the keys of its input (alone,
        /// and in the position loop).
        fn entries() -> Vec<Entry> {
            vec![
                $(Entry {
                    name: stringify!($v),
                    kind: $kind,
                    summary: $sum,
                    keys: keys::<quadctl_core::registry::$law<f64>>(),
                    position_keys: Some(keys::<PositionLoop<f64, quadctl_core::registry::$law<f64>>>()),
                },)*
                $(Entry {
                    name: stringify!($fv),
                    kind: $fkind,
                    summary: $fsum,
                    keys: keys::<quadctl_core::registry::$flaw<f64>>(),
                    position_keys: None,
                },)*
            ]
        }
    };
}

/// A law of the registry, for Python.
struct Entry {
    name: &'static str,
    kind: &'static str,
    summary: &'static str,
    keys: Keys,
    /// In the position loop (`None`: a full-pose law, which flies only a trajectory).
    position_keys: Option<Keys>,
}

/// The measurement and the reference keys of a law's input.
type Keys = (&'static [&'static str], &'static [&'static str]);

fn keys<C: Controller<f64>>() -> Keys
where
    C::Input: PyInput<f64>,
{
    (
        <C::Input as PyInput<f64>>::MEAS,
        <C::Input as PyInput<f64>>::REF,
    )
}

/// `_native.laws()`: the registry's laws, one dict each (`name`, `kind`, `summary`,
/// `measurement_keys`, `reference_keys`, `position_loop`: the keys inside the position loop, or
/// `None` for a full-pose law).
#[pyfunction]
fn laws(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyDict>>> {
    let keys = |k: &Keys| -> PyResult<Bound<'_, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("measurement_keys", k.0.to_vec())?;
        d.set_item("reference_keys", k.1.to_vec())?;
        Ok(d)
    };
    entries()
        .iter()
        .map(|e| {
            let d = keys(&e.keys)?;
            d.set_item("name", e.name)?;
            d.set_item("kind", e.kind)?;
            d.set_item("summary", e.summary)?;
            d.set_item(
                "position_loop",
                e.position_keys.as_ref().map(keys).transpose()?,
            )?;
            Ok(d)
        })
        .collect()
}
quadctl_core::for_each_law!(py_laws! $);

/// One control law stepped per tick (the Python classes `quadctl.Xian2015Ofb`, … wrap it).
#[pyclass(module = "quadctl._native")]
pub struct Law {
    inner: Inner,
    /// The controller kind (`xian2015-ofb`, …).
    kind: String,
    precision: &'static str,
    /// The scenario the law was built from, with its gains, as TOML.
    resolved: String,
    ticks: u64,
    /// The attitude target of the last tick (position laws).
    target: Option<[f64; 4]>,
}

impl Law {
    fn name(&self) -> String {
        let pos = if self.is_position_loop() {
            " (in the position loop)"
        } else {
            ""
        };
        format!("{}{pos}", self.kind)
    }

    fn is_position_loop(&self) -> bool {
        self.inner.is_position_loop()
    }

    fn keys(&self) -> (&'static [&'static str], &'static [&'static str]) {
        fn k<T: Real, C: Controller<T>>(
            _: &Sampled<T, C>,
        ) -> (&'static [&'static str], &'static [&'static str])
        where
            C::Input: PyInput<T>,
        {
            (
                <C::Input as PyInput<T>>::MEAS,
                <C::Input as PyInput<T>>::REF,
            )
        }
        each!(&self.inner, s, _T => k(s))
    }
}

#[pymethods]
impl Law {
    /// `Law(controller, scenario, set=None, params=None, vehicle=None,
    /// vehicle_scaling="similar", precision="f64")`: controller `controller` (a `quadctl compare`
    /// name) with the gains it flies in `scenario` on `vehicle`, `params` over them; inside the output-feedback position loop when the
    /// scenario's reference is a position trajectory.
    #[new]
    #[pyo3(signature = (controller, scenario, set=None, params=None, vehicle=None, vehicle_scaling="similar", precision="f64"))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        controller: &str,
        scenario: &Bound<'_, PyAny>,
        set: Option<&Bound<'_, PyAny>>,
        params: Option<&Bound<'_, PyDict>>,
        vehicle: Option<&Bound<'_, PyAny>>,
        vehicle_scaling: &str,
        precision: &str,
    ) -> PyResult<Self> {
        let base = crate::convert::scenario(scenario, set, vehicle, vehicle_scaling)?;
        let sc = if base.controller.law.kind() == controller {
            base
        } else {
            compare::with_controller(&base, controller).map_err(config_error)?
        };
        // `params`: keys of the controller's own table, over the gains it was given above.
        let sc = match params.filter(|p| !p.is_empty()) {
            None => sc,
            Some(p) => {
                let mut set = Vec::new();
                for (k, v) in p.iter() {
                    let k: String = k
                        .extract()
                        .map_err(|_| config_error("params: keys must be str"))?;
                    let key = format!("controller.{k}");
                    set.push(format!("{key}={}", to_toml(&v, &key)?));
                }
                let sc = Scenario::from_toml_with(&sc.to_toml(), &set).map_err(config_error)?;
                sc.validate().map_err(config_error)?;
                sc
            }
        };
        let law = sc.law().map_err(config_error)?;
        let inner = Inner::new(precision, law)?;
        let resolved = sc.to_toml();
        Ok(Law {
            inner,
            kind: sc.controller.law.kind().to_string(),
            precision: if precision == "f32" { "f32" } else { "f64" },
            resolved,
            ticks: 0,
            target: None,
        })
    }

    /// One tick of period `dt` (s): the command `(thrust, torque)` to hold until the next tick
    /// (N, and N·m in the body frame as a numpy array of 3), evaluated from the law's state and
    /// this input; the state then advances over `dt`. The first tick initialises the state from
    /// its input. On an error (`InputError`, `GuardError`) the state is left as it was.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        measurement: &Bound<'py, PyAny>,
        reference: &Bound<'py, PyAny>,
        dt: f64,
    ) -> PyResult<(f64, Bound<'py, PyArray1<f64>>)> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(input_error(format!(
                "dt = {dt}: the tick period must be positive and finite (s)"
            )));
        }
        let name = self.name();
        let (u, tau, target) = each!(&mut self.inner, s, T => tick::<T, _>(s, &name, measurement, reference, dt as T))?;
        self.ticks += 1;
        self.target = target;
        Ok((u, PyArray1::from_slice(py, &tau)))
    }

    /// Forgets the state: the next tick re-initialises it from its input.
    fn reset(&mut self) {
        each!(&mut self.inner, s, _T => s.reset());
        self.ticks = 0;
        self.target = None;
    }

    /// The law's state after the last tick as a dict of named values (`None` before the first
    /// tick; empty for a stateless law).
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        fn st<'py, T: Real, C: Controller<T>>(
            py: Python<'py>,
            s: &Sampled<T, C>,
        ) -> PyResult<Option<Bound<'py, PyDict>>>
        where
            C::State: StateDict,
        {
            let Some(x) = s.state() else {
                return Ok(None);
            };
            let d = PyDict::new(py);
            x.fill(&d)?;
            Ok(Some(d))
        }
        each!(&self.inner, s, _T => st(py, s))
    }

    /// The controller kind (`xian2015-ofb`, `pd-fullstate`, …).
    #[getter]
    fn kind(&self) -> &str {
        &self.kind
    }

    /// `"f64"` or `"f32"`.
    #[getter]
    fn precision(&self) -> &str {
        self.precision
    }

    /// Whether the law flies inside the output-feedback position loop.
    #[getter]
    fn position_loop(&self) -> bool {
        self.is_position_loop()
    }

    /// The keys of the measurement dict `step` takes.
    #[getter]
    fn measurement_keys(&self) -> Vec<&'static str> {
        self.keys().0.to_vec()
    }

    /// The keys of the reference dict `step` takes.
    #[getter]
    fn reference_keys(&self) -> Vec<&'static str> {
        self.keys().1.to_vec()
    }

    /// The scenario the law's gains come from, as TOML (its `[controller]` table is the law).
    #[getter]
    fn resolved(&self) -> &str {
        &self.resolved
    }

    /// The attitude `q_d` (scalar first, world → body) a position law asked for at the last
    /// tick; `None` for an attitude law (its `q_d` is an input) or before the first tick.
    #[getter]
    fn target_q(&self) -> Option<[f64; 4]> {
        self.target
    }

    /// Ticks since construction or the last `reset`.
    #[getter]
    fn ticks(&self) -> u64 {
        self.ticks
    }

    fn __repr__(&self) -> String {
        format!(
            "<quadctl law {} {} after {} ticks>",
            self.name(),
            self.precision,
            self.ticks
        )
    }
}
