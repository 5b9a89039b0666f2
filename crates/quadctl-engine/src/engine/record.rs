//! Recorders: a decimating time-series recorder and full-rate statistics, both [`Observer`]s.

use crate::runner::{Observer, RunOutcome, StepView};

/// The memory limit of a run's recorded series: `QUADCTL_MAX_RECORD_MB` (MiB), default 4096
/// (the CLI's and the Python module's); the default also when the variable is not a whole
/// number ([`record_limit`] says so).
pub fn record_limit_bytes() -> u64 {
    record_limit().unwrap_or(4096 << 20)
}

/// [`record_limit_bytes`], or an error naming `QUADCTL_MAX_RECORD_MB` when it is set to
/// something other than a whole number of MiB.
pub fn record_limit() -> Result<u64, crate::ConfigError> {
    match std::env::var("QUADCTL_MAX_RECORD_MB") {
        Err(_) => Ok(4096 << 20),
        Ok(v) => v
            .trim()
            .parse::<u64>()
            .map(|mb| mb.saturating_mul(1 << 20))
            .map_err(|e| crate::ConfigError::Flag {
                flag: "QUADCTL_MAX_RECORD_MB (environment variable)",
                value: crate::text::quoted(&v),
                reason: match e.kind() {
                    std::num::IntErrorKind::PosOverflow => {
                        "is too large (at most 18446744073709551615 MiB)".into()
                    }
                    _ => "must be a whole number of MiB (the default is 4096)".into(),
                },
            }),
    }
}

/// Columns recorded at the recorder rate, SI units, angles in rad. The names are a contract with
/// users' scripts (`timeseries.csv`): add, don't rename.
pub const COLUMNS: &[&str] = &[
    "t",
    "q0",
    "q1",
    "q2",
    "q3",
    "qd0",
    "qd1",
    "qd2",
    "qd3",
    "e0",
    "ev1",
    "ev2",
    "ev3",
    "w1",
    "w2",
    "w3",
    "z",
    "z_d",
    "e_z",
    "tau1",
    "tau2",
    "tau3",
    "u",
    "f1",
    "f2",
    "f3",
    "f4",
    "nhat1",
    "nhat2",
    "nhat3",
    "roll",
    "pitch",
    "yaw",
    "zdot",
    "zdot_d",
    "wd1",
    "wd2",
    "wd3",
    "u_eq",
    "tilt",
    "ef1",
    "ef2",
    "ef3",
    "rf1",
    "rf2",
    "rf3",
    "efz",
    "rfz",
    "sgn1",
    "sgn2",
    "sgn3",
    "sgnz",
    "taud1",
    "taud2",
    "taud3",
    "dz",
    "f1_cmd",
    "f2_cmd",
    "f3_cmd",
    "f4_cmd",
    "saturated",
    "qm0",
    "qm1",
    "qm2",
    "qm3",
    "z_meas",
    "x",
    "y",
    "xdot",
    "ydot",
    "x_d",
    "y_d",
    "e_x",
    "e_y",
];

/// A columnar table of `f64` columns of equal length.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TimeSeries {
    /// Column names, one per column.
    pub names: Vec<String>,
    /// The columns, in the order of `names`, all of one length.
    pub cols: Vec<Vec<f64>>,
}

impl TimeSeries {
    /// An empty table with the columns `names`.
    pub fn with_columns(names: &[&str]) -> Self {
        Self {
            names: names.iter().map(|s| s.to_string()).collect(),
            cols: vec![Vec::new(); names.len()],
        }
    }

    /// Rows (the length of the first column; 0 without columns).
    pub fn len(&self) -> usize {
        self.cols.first().map_or(0, Vec::len)
    }

    /// No rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The column called `name`.
    pub fn col(&self, name: &str) -> Option<&[f64]> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| self.cols[i].as_slice())
    }

    /// The column called `name`; panics if the name is not a column (a programming error).
    pub fn get(&self, name: &str) -> &[f64] {
        self.col(name)
            .unwrap_or_else(|| panic!("no column `{name}`"))
    }

    /// Appends a column (same length as the others).
    pub fn push_column(&mut self, name: &str, data: Vec<f64>) {
        assert!(
            self.cols.is_empty() || data.len() == self.len(),
            "column `{name}` has the wrong length"
        );
        self.names.push(name.to_string());
        self.cols.push(data);
    }
}

/// The signals whose record-interval mean feeds the equivalent control: `tau1..3`, `u`,
/// `f1..f4` (the order of `quadctl_sim::analysis::LOWPASSED`).
pub const MEANED: usize = 8;

/// Centred means of the full-rate signals over each record interval, one row per record.
///
/// Row `j` (recorded at step `j·e`) is the mean over `[j·e − e/2, j·e + e/2]` steps, each step's
/// sample standing for the `h` around it (so for even `e` the two end samples weigh ½): a
/// zero-phase box-car of exactly one record interval. Its first zero is at the record rate, so a
/// signal that switches at the step rate does not alias onto the low frequencies when the
/// equivalent control is low-passed from the decimated record. The first and
/// last rows are means over the part of their window inside the run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct IntervalMeans {
    /// One column per signal (`tau1..3` in N·m, `u` and `f1..f4` in N), one row per record row.
    pub cols: [Vec<f64>; MEANED],
}

/// `tau1..3, u, f1..f4` of a step, in the order of [`IntervalMeans::cols`].
#[inline]
fn controls(v: &StepView<'_>) -> [f64; MEANED] {
    let (t, f) = (&v.command.torque_nm, &v.rotor_n);
    [t.x, t.y, t.z, v.command.thrust_n, f[0], f[1], f[2], f[3]]
}

/// Running sums of the bucket being filled and the next one.
#[derive(Clone, Copy, Debug, Default)]
struct MeanAcc {
    cur: [f64; MEANED],
    cur_w: f64,
    next: [f64; MEANED],
    next_w: f64,
}

/// One recorded row, in the order of [`COLUMNS`].
type Row = [f64; COLUMNS.len()];

/// Appends `rows` to the columns of `series` (one `extend` per column).
fn append_rows(series: &mut TimeSeries, rows: &[Row]) {
    for (c, col) in series.cols.iter_mut().enumerate() {
        col.extend(rows.iter().map(|r| r[c]));
    }
}

/// Rows a [`Recorder`] gathers before it moves them into its columns.
const BLOCK: usize = 64;

/// Records [`COLUMNS`] every `every` steps and at the final time of the horizon (when it is not
/// a multiple of `every`), and the record-interval means of the controls. An off-grid final row's
/// mean is the mean over the part of the run after the last grid row's window (its own sample
/// when nothing else is left).
pub struct Recorder {
    every: u64,
    /// The step of the horizon (from `on_start`), recorded even off the grid.
    final_k: Option<u64>,
    /// The controls of the last step seen, for an off-grid final row.
    last_controls: [f64; MEANED],
    /// The record so far, one row per recorded step ([`COLUMNS`]), up to the rows in `block`.
    series: TimeSeries,
    /// The newest rows, moved into `series` column by column when [`BLOCK`] of them are full
    /// (one bounds check per column per block, not per value; memory one block over the record).
    block: Vec<Row>,
    means: IntervalMeans,
    acc: MeanAcc,
}

impl Recorder {
    /// Records one sample every `every ≥ 1` steps.
    pub fn new(every: u64, capacity: usize) -> Self {
        let mut series = TimeSeries::with_columns(COLUMNS);
        for c in &mut series.cols {
            c.reserve(capacity);
        }
        let mut means = IntervalMeans::default();
        for c in &mut means.cols {
            c.reserve(capacity);
        }
        Self {
            every: every.max(1),
            final_k: None,
            last_controls: [0.0; MEANED],
            series,
            block: Vec::with_capacity(BLOCK),
            means,
            acc: MeanAcc::default(),
        }
    }

    /// This recorder with the horizon's step `final_k` set as `on_start` sets it (for tests of
    /// [`Observer::reads_details_in`] without a run).
    #[doc(hidden)]
    pub fn with_final_step(mut self, final_k: Option<u64>) -> Self {
        self.final_k = final_k;
        self
    }

    /// Whether step `k` is a recorded row: on the grid, or the final step of the horizon.
    #[inline]
    fn is_row(&self, k: u64) -> bool {
        k.is_multiple_of(self.every) || self.final_k == Some(k)
    }

    /// Rows recorded (in the columns and the block).
    #[inline]
    fn rows(&self) -> usize {
        self.series.len() + self.block.len()
    }

    /// Moves the rows of `block` into the columns.
    fn flush(&mut self) {
        append_rows(&mut self.series, &self.block);
        self.block.clear();
    }

    /// A copy of the record so far, every row recorded included (after the run,
    /// [`Recorder::into_parts`] moves it out instead).
    pub fn series(&self) -> TimeSeries {
        let mut s = self.series.clone();
        append_rows(&mut s, &self.block);
        s
    }

    /// The record and the record-interval means of the controls. After the run, whose
    /// [`Observer::on_finish`] closed the last interval over the part of it that the run reached.
    pub fn into_parts(mut self) -> (TimeSeries, IntervalMeans) {
        self.flush();
        (self.series, self.means)
    }

    fn close_bucket(&mut self) {
        let a = &mut self.acc;
        let w = if a.cur_w > 0.0 { a.cur_w } else { f64::NAN };
        for (col, s) in self.means.cols.iter_mut().zip(a.cur) {
            col.push(s / w);
        }
        a.cur = a.next;
        a.cur_w = a.next_w;
        a.next = [0.0; MEANED];
        a.next_w = 0.0;
    }

    /// Adds step `k`'s controls to the one or two buckets whose windows it overlaps.
    #[inline]
    fn accumulate(&mut self, v: &StepView<'_>) {
        let e = self.every;
        let r = v.k % e;
        if r == 0 && self.rows() > 0 {
            // A new row starts at this step: the previous row's window is complete.
            self.close_bucket();
        }
        let x = controls(v);
        // Weight of this step in bucket ⌊k/e⌋: the overlap of [r − ½, r + ½] with [−e/2, e/2].
        let wa = (0.5 * e as f64 - r as f64 + 0.5).clamp(0.0, 1.0);
        let a = &mut self.acc;
        if wa > 0.0 {
            for (s, xi) in a.cur.iter_mut().zip(x) {
                *s += wa * xi;
            }
            a.cur_w += wa;
        }
        if wa < 1.0 {
            let wb = 1.0 - wa;
            for (s, xi) in a.next.iter_mut().zip(x) {
                *s += wb * xi;
            }
            a.next_w += wb;
        }
    }
}

impl Observer for Recorder {
    fn on_start(&mut self, s: &crate::runner::StartView<'_>) {
        self.final_k = Some(s.steps);
    }

    #[inline]
    fn on_step(&mut self, v: &StepView<'_>) {
        self.accumulate(v);
        if self.is_row(v.k) {
            if !v.k.is_multiple_of(self.every) {
                // The off-grid final row: its mean may be its own sample (`on_finish`).
                self.last_controls = controls(v);
            }
            self.record(v);
        }
    }

    /// The recorded columns hold no law state (its outputs are in the diagnostics).
    fn reads_law_state(&self, _: u64) -> bool {
        false
    }

    /// The details (input, diagnostics, disturbance) at the recorded steps only; the record
    /// intervals' means read the controls.
    fn reads_details(&self, k: u64) -> bool {
        self.is_row(k)
    }

    /// A recorded step in `ks`: the first multiple of `every` from its start, or the final row.
    fn reads_details_in(&self, ks: core::ops::Range<u64>) -> bool {
        ks.start.div_ceil(self.every).saturating_mul(self.every) < ks.end
            || self.final_k.is_some_and(|f| ks.contains(&f))
    }

    /// Closes the last record interval over the part of it that the run reached (and the
    /// off-grid final row's).
    fn on_finish(&mut self, _: &RunOutcome) {
        let rows = self.rows();
        if self.means.cols[0].len() < rows {
            self.close_bucket();
        }
        if self.means.cols[0].len() < rows {
            if self.acc.cur_w == 0.0 {
                self.acc.cur = self.last_controls;
                self.acc.cur_w = 1.0;
            }
            self.close_bucket();
        }
    }
}

impl Recorder {
    /// The slow path, kept out of line so that the runner's step loop stays small.
    #[inline(never)]
    fn record(&mut self, v: &StepView<'_>) {
        let p = &v.state.plant;
        let d = v.diag;
        let eul = p.q.euler();
        // A position trajectory: its z_d and ż_d, and the flat map's q_d and ω_d (the
        // target handed to the attitude law); x_d, y_d are NaN without one.
        let (qd, wd) = match &d.pose {
            Some(ps) => (ps.q_d, ps.omega_d_rad_s),
            None => (v.state.q_d, *v.omega_d_rad_s),
        };
        let (z_d, zdot_d, x_d, y_d) = match v.position_ref {
            Some(f) => (f.p_m.z, f.v_m_s.z, f.p_m.x, f.p_m.y),
            None => (
                v.altitude_ref.z_m,
                v.altitude_ref.zdot_m_s,
                f64::NAN,
                f64::NAN,
            ),
        };
        let m = &v.input.meas;
        let c = controls(v);
        // The array type ties the row to COLUMNS at compile time.
        let row: Row = [
            v.t_s,
            p.q.w,
            p.q.v.x,
            p.q.v.y,
            p.q.v.z,
            qd.w,
            qd.v.x,
            qd.v.y,
            qd.v.z,
            d.e_q.w,
            d.e_q.v.x,
            d.e_q.v.y,
            d.e_q.v.z,
            p.omega_rad_s.x,
            p.omega_rad_s.y,
            p.omega_rad_s.z,
            p.z_m,
            z_d,
            d.e_z_m,
            c[0],
            c[1],
            c[2],
            c[3],
            c[4],
            c[5],
            c[6],
            c[7],
            d.n_hat.x,
            d.n_hat.y,
            d.n_hat.z,
            eul.roll_rad,
            eul.pitch_rad,
            eul.yaw_rad,
            p.zdot_m_s,
            zdot_d,
            wd.x,
            wd.y,
            wd.z,
            d.u_eq_n,
            d.tilt,
            d.e_f.x,
            d.e_f.y,
            d.e_f.z,
            d.r_f.x,
            d.r_f.y,
            d.r_f.z,
            d.e_fz,
            d.r_fz,
            v.hold[0],
            v.hold[1],
            v.hold[2],
            v.hold[3],
            v.disturbance.torque_nm.x,
            v.disturbance.torque_nm.y,
            v.disturbance.torque_nm.z,
            v.disturbance.force_z_n,
            v.rotor_cmd_n[0],
            v.rotor_cmd_n[1],
            v.rotor_cmd_n[2],
            v.rotor_cmd_n[3],
            f64::from(u8::from(v.saturated)),
            m.q.w,
            m.q.v.x,
            m.q.v.y,
            m.q.v.z,
            m.z_m,
            p.xy_m[0],
            p.xy_m[1],
            p.xy_dot_m_s[0],
            p.xy_dot_m_s[1],
            x_d,
            y_d,
            x_d - p.xy_m[0],
            y_d - p.xy_m[1],
        ];
        self.block.push(row);
        if self.block.len() == BLOCK {
            self.flush();
        }
    }
}

/// Statistics that need every step, not a decimated record: chattering (total variation of τ and
/// u, switching of the held `sgn` terms) inside a time window, and infeasibility counts.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FullRateStats {
    /// The window `[start, end]` (s) of the windowed statistics.
    pub window_s: (f64, f64),
    /// The integration step `h` (s).
    pub step_s: f64,
    /// Σ|Δτ_i| over consecutive steps inside the window (N·m), per axis.
    pub tv_tau: [f64; 3],
    /// Σ|Δu| over consecutive steps inside the window (N).
    pub tv_u: f64,
    /// Sign changes of `sgn(e_v + e_f)` per axis and of `sgn(e_z + e_fz)` inside the window.
    pub switches: [u64; 4],
    /// Steps inside the window.
    pub window_steps: u64,
    /// Steps (whole run) with any rotor thrust < 0.
    pub steps_negative_thrust: u64,
    /// Steps (whole run) with z < 0.
    pub steps_below_ground: u64,
    /// Steps (whole run) in which the actuator model saturated the command.
    pub steps_saturated: u64,
    /// First time (s) a held sign term differed from its value at the previous step: until
    /// then the raw control is smooth (`None`: it never switched).
    pub first_switch_s: Option<f64>,
    prev_hold: Option<[f64; 4]>,
    prev: Option<([f64; 3], f64, [f64; 4])>,
}

impl FullRateStats {
    /// Statistics over the window `window_s` (s) of a run with step `step_s` (s).
    pub fn new(window_s: (f64, f64), step_s: f64) -> Self {
        Self {
            window_s,
            step_s,
            ..Default::default()
        }
    }
}

impl Observer for FullRateStats {
    fn reads_law_state(&self, _: u64) -> bool {
        false
    }
    /// The statistics read the controls, held terms, rotor thrusts and altitude only.
    fn reads_details(&self, _: u64) -> bool {
        false
    }
    fn reads_details_in(&self, _: core::ops::Range<u64>) -> bool {
        false
    }

    fn on_step(&mut self, v: &StepView<'_>) {
        if v.rotor_n.iter().any(|f| *f < 0.0) {
            self.steps_negative_thrust += 1;
        }
        if v.saturated {
            self.steps_saturated += 1;
        }
        if v.state.plant.z_m < 0.0 {
            self.steps_below_ground += 1;
        }
        let tau = [
            v.command.torque_nm.x,
            v.command.torque_nm.y,
            v.command.torque_nm.z,
        ];
        let u = v.command.thrust_n;
        let sg = [v.hold[0], v.hold[1], v.hold[2], v.hold[3]];
        if self.first_switch_s.is_none() {
            if self.prev_hold.is_some_and(|p| p != sg) {
                self.first_switch_s = Some(v.t_s);
            }
            self.prev_hold = Some(sg);
        }
        let inside = v.t_s >= self.window_s.0 && v.t_s <= self.window_s.1;
        if inside {
            if let Some((pt, pu, ps)) = self.prev {
                self.window_steps += 1;
                for i in 0..3 {
                    self.tv_tau[i] += (tau[i] - pt[i]).abs();
                }
                self.tv_u += (u - pu).abs();
                for i in 0..4 {
                    if sg[i] != ps[i] {
                        self.switches[i] += 1;
                    }
                }
            }
            self.prev = Some((tau, u, sg));
        } else {
            self.prev = None;
        }
    }
}
