//! The exogenous signals of a lock-step batch: the disturbances of (92) per lane and the shared
//! references of (7), (89)–(91), tabulated once per thread for the batches of a campaign.

use std::cell::RefCell;
use std::rc::Rc;

use nalgebra::Vector3;
use quadctl_core::batch::MAX_LANES;
use quadctl_core::scalar::{Lane, c, gather};

use crate::disturbance::Signal;
use crate::lane_law::Elem;
use crate::reference::{
    AltitudeRef, AltitudeReference, AltitudeSample, AttitudeRef, AttitudeReference,
};
use crate::runner::Simulation;

/// The disturbances of (92) for all lanes, each lane's channel `offset + amplitude·sin(ωt + φ)`
/// (a zero channel has amplitude and offset 0: `0 + 0·sin = +0`, the scalar's 0), the scalar
/// [`crate::disturbance::Disturbances::at`]'s operations. A channel whose frequency and phase
/// are the same in every lane takes one `sin` for the batch (and channels that share them, one
/// between them); otherwise each lane evaluates its own.
#[derive(Clone, Copy)]
pub(super) struct LaneDisturbances<S> {
    /// `(ω, φ)` per channel (torque 1–3, force) and lane.
    pub(super) wave: [[(f64, f64); MAX_LANES]; 4],
    /// Whether the channel's `(ω, φ)` is the same in every lane.
    pub(super) shared: [bool; 4],
    pub(super) amplitude: [S; 4],
    pub(super) offset: [S; 4],
}

impl<S: Lane> LaneDisturbances<S> {
    pub(super) fn new(sims: &[Simulation]) -> Self {
        let mut wave = [[(0.0, 0.0); MAX_LANES]; 4];
        let mut amp = [[0.0; MAX_LANES]; 4];
        let mut off = [[0.0; MAX_LANES]; 4];
        for ch in 0..4 {
            // Padding lanes repeat the last run, as everywhere in the batch (a wave shared by
            // the runs stays shared, one `sin` for the batch, in a partial batch too).
            for l in 0..S::LANES {
                let s = &sims[l.min(sims.len() - 1)];
                if let Signal::Sinusoid {
                    amplitude,
                    freq_rad_s,
                    phase_rad,
                    offset,
                } = *s.disturbances.channels()[ch]
                {
                    wave[ch][l] = (freq_rad_s, phase_rad);
                    amp[ch][l] = amplitude;
                    off[ch][l] = offset;
                }
            }
        }
        let n = S::LANES;
        Self {
            wave,
            shared: core::array::from_fn(|ch| wave[ch][..n].iter().all(|w| *w == wave[ch][0])),
            amplitude: core::array::from_fn(|ch| gather(|l| c(amp[ch][l]))),
            offset: core::array::from_fn(|ch| gather(|l| c(off[ch][l]))),
        }
    }

    #[inline(always)]
    pub(super) fn at(&self, t: f64) -> (Vector3<S>, S) {
        self.at_known(t, None)
    }

    /// [`LaneDisturbances::at`] given `known = (wave, sin(ω t + φ))` of one wave (`sin` in `f64`, the
    /// value `at` computes): a shared channel of that wave takes it instead of a `sin`.
    #[inline(always)]
    pub(super) fn at_known(&self, t: f64, known: Option<((f64, f64), f64)>) -> (Vector3<S>, S) {
        let sin = |(f, p): (f64, f64)| -> Elem<S> { c((f * t + p).sin()) };
        let mut memo: Option<((f64, f64), S)> = known.map(|(w, s)| (w, S::splat(c::<Elem<S>>(s))));
        let mut v = [S::zero(); 4];
        for ch in 0..4 {
            let sn = if self.shared[ch] {
                let w = self.wave[ch][0];
                match memo {
                    Some((m, sn)) if m == w => sn,
                    _ => {
                        let sn = S::splat(sin(w));
                        memo = Some((w, sn));
                        sn
                    }
                }
            } else {
                gather(|l| sin(self.wave[ch][l]))
            };
            v[ch] = self.offset[ch] + self.amplitude[ch] * sn;
        }
        (Vector3::new(v[0], v[1], v[2]), v[3])
    }
}

/// The shared exogenous signals at one instant (the simulator's `f64`): `ω_d`, `ω̇_d` of (7), the
/// altitude reference and `sin(ω t + φ)` of the table's disturbance wave.
#[derive(Clone, Copy)]
pub(super) struct RefAt {
    pub(super) rates: (Vector3<f64>, Vector3<f64>),
    pub(super) alt: AltitudeSample,
    pub(super) sin: f64,
}

/// [`RefAt`] at every step `k·h` (`full[k]`, `k = 0..=n`) and half step `k·h + h/2` (`half[k]`,
/// `k < n`) of a horizon, the instants a lock-step run evaluates them at, by the same
/// expressions. Every batch of a campaign flies the same reference on the same grid, so the
/// table is computed once per thread and reused while the reference, step and horizon are the
/// same.
pub(super) struct RefTable {
    pub(super) key: (AttitudeRef, AltitudeRef, u64, u64),
    /// The disturbance wave `(ω, φ)` whose `sin` the table holds.
    pub(super) wave: (f64, f64),
    pub(super) full: Vec<RefAt>,
    pub(super) half: Vec<RefAt>,
}

/// The longest horizon (steps) a [`RefTable`] covers (about 16 MB); longer runs evaluate the
/// signals at each step.
const REF_TABLE_MAX_STEPS: u64 = 100_000;

thread_local! {
    static REF_TABLE: RefCell<Option<Rc<RefTable>>> = const { RefCell::new(None) };
}

/// This thread's [`RefTable`] for `s0`'s reference over `n` steps of `h` (built, replacing the
/// last one, when it is another), with the `sin` of the first wave shared by `dist`'s lanes.
pub(super) fn ref_table<S: Lane>(
    s0: &Simulation,
    n: u64,
    h: f64,
    dist: &LaneDisturbances<S>,
) -> Option<Rc<RefTable>> {
    // A run alone (width 1) evaluates the signals at each step: the table pays off only when
    // the batches of a campaign share it.
    if n > REF_TABLE_MAX_STEPS || S::LANES == 1 {
        return None;
    }
    let key = (s0.attitude_ref, s0.altitude_ref, h.to_bits(), n);
    REF_TABLE.with(|cell| {
        let mut cell = cell.borrow_mut();
        if let Some(t) = cell.as_ref().filter(|t| t.key == key) {
            return Some(t.clone());
        }
        let wave = (0..4)
            .find(|ch| dist.shared[*ch])
            .map_or((0.0, 0.0), |ch| dist.wave[ch][0]);
        let at = |t: f64| RefAt {
            rates: s0.attitude_ref.rates(t),
            alt: s0.altitude_ref.at(t),
            sin: (wave.0 * t + wave.1).sin(),
        };
        let full = (0..=n).map(|k| at(k as f64 * h)).collect();
        let half = (0..n)
            .map(|k| {
                let t = k as f64 * h;
                at(t + 0.5 * h)
            })
            .collect();
        let table = Rc::new(RefTable {
            key,
            wave,
            full,
            half,
        });
        *cell = Some(table.clone());
        Some(table)
    })
}
