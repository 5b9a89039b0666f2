//! How the engine shows a full-pose law: its diagnostics, held terms and state as an
//! observer's view has them (the attitude law's inside the position loop included).

use super::*;

/// An attitude law inside the position loop, as the engine shows it.
pub(crate) trait PoseAttitude<T: Real>: AttitudeLaw<T> + Copy + 'static {
    /// `e_q`, `cos θ cos φ`, `n̂` and `r_f` of its diagnostics.
    fn view(d: &Self::Diag) -> (Quat<f64>, f64, Vector3<f64>, Vector3<f64>);
}

impl<T: Real> PoseAttitude<T> for Xian2015Ofb<T> {
    fn view(d: &OfbDiag<T>) -> (Quat<f64>, f64, Vector3<f64>, Vector3<f64>) {
        let v = |x: &Vector3<T>| x.map(to_f64);
        (d.e_q.map(to_f64), to_f64(d.tilt), v(&d.n_hat), v(&d.r_f))
    }
}

/// [`PoseAttitude`] of a full-state attitude law (its diagnostics are `BaselineDiag`).
macro_rules! full_state_pose_attitude {
    ($($law:ident)::+) => {
        impl<T: Real> PoseAttitude<T> for $($law)::+<T> {
            fn view(d: &BaselineDiag<T>) -> (Quat<f64>, f64, Vector3<f64>, Vector3<f64>) {
                (
                    d.e_q.map(to_f64),
                    to_f64(d.tilt),
                    Vector3::zeros(),
                    Vector3::zeros(),
                )
            }
        }
    };
}
pub(crate) use full_state_pose_attitude;
full_state_pose_attitude!(RiseFullState);

/// A full-pose law's scalar controller as the engine shows it.
pub(crate) trait PoseController<T: Real>: Controller<T> + Copy + 'static {
    /// The diagnostics as an observer's view shows them.
    fn view(d: &Self::Diag) -> CommonDiag;
    /// The state as a view shows it.
    fn any_state(x: &Self::State) -> AnyState;
}

pub(super) fn pose_common(
    e_q: Quat<f64>,
    tilt: f64,
    n_hat: Vector3<f64>,
    r_f: Vector3<f64>,
    pose: PoseDiag,
) -> CommonDiag {
    CommonDiag {
        e_q,
        e_z_m: pose.e_m.z,
        n_hat,
        u_eq_n: pose.force_n.z,
        tilt,
        e_f: Vector3::zeros(),
        r_f,
        e_fz: 0.0,
        r_fz: 0.0,
        pose: Some(pose),
    }
}

impl<T: Real, A: PoseAttitude<T>> PoseController<T> for PositionLoop<T, A> {
    fn view(d: &Self::Diag) -> CommonDiag {
        let (e_q, tilt, n_hat, r_f) = A::view(&d.attitude);
        pose_common(
            e_q,
            tilt,
            n_hat,
            r_f,
            PoseDiag::new(&d.target, &d.force_n, &d.e_m),
        )
    }
    fn any_state(x: &Self::State) -> AnyState {
        AnyState::Position(x.position.map(to_f64))
    }
}

impl<T: Real> PoseController<T> for LeeSe3<T> {
    fn view(d: &Se3Diag<T>) -> CommonDiag {
        let pose = PoseDiag::new(&d.target, &d.force_n, &d.e_m);
        let (e_q, tilt) = (d.e_q.map(to_f64), to_f64(d.tilt));
        pose_common(e_q, tilt, Vector3::zeros(), Vector3::zeros(), pose)
    }
    fn any_state(_: &Stateless) -> AnyState {
        AnyState::Stateless
    }
}

impl<T: Real> PoseController<T> for Px4Cascade<T> {
    fn view(d: &Px4Diag<T>) -> CommonDiag {
        let pose = PoseDiag::new(&d.target, &d.force_n, &d.e_m);
        let (e_q, tilt) = (d.e_q.map(to_f64), to_f64(d.tilt));
        pose_common(e_q, tilt, Vector3::zeros(), Vector3::zeros(), pose)
    }
    fn any_state(x: &Vector3<T>) -> AnyState {
        AnyState::Px4(x.map(to_f64))
    }
}

/// A full-pose kernel's held terms as a view shows them (attitude axes 1–3, altitude).
pub(crate) trait PoseHoldView {
    fn view(&self) -> [f64; 4];
}

impl<T: Real, H: AttitudeHoldView> PoseHoldView for (Vector3<T>, H) {
    fn view(&self) -> [f64; 4] {
        let a = self.1.view();
        [a[0], a[1], a[2], to_f64(self.0.z)]
    }
}

/// The held terms of the SE(3) law (none) and of the cascade (its integration flags, not shown).
impl PoseHoldView for () {
    fn view(&self) -> [f64; 4] {
        [0.0; 4]
    }
}

impl<T: Real> PoseHoldView for Vector3<T> {
    fn view(&self) -> [f64; 4] {
        [0.0; 4]
    }
}

/// An attitude law's held terms (one lane) as a view shows them.
pub(crate) trait AttitudeHoldView {
    fn view(&self) -> [f64; 3];
}

impl AttitudeHoldView for () {
    fn view(&self) -> [f64; 3] {
        [0.0; 3]
    }
}

impl<T: Real> AttitudeHoldView for SwitchHold<T> {
    fn view(&self) -> [f64; 3] {
        self.attitude.map(to_f64).into()
    }
}

impl<T: Real> AttitudeHoldView for RiseHold<T> {
    fn view(&self) -> [f64; 3] {
        self.attitude.map(to_f64).into()
    }
}
