//! The recorder's columns against a second record of the same run: an observer that copies, at
//! the recorder's rows (every `every`-th step and the final step), a few values straight from
//! the step's view. The recorder gathers its rows in blocks before it moves them into its
//! columns; a run of several blocks and a partial one, with an off-grid final row, must come
//! out row for row and column for column as shown.

use quadctl_sim::presets;
use quadctl_sim::record::{Recorder, TimeSeries};
use quadctl_sim::runner::{Observer, StartView, StepView};

/// At the rows of a recorder with decimation `every`: `t`, `z`, `e0`, `tau1`, `f4_cmd`, `sgnz`,
/// `qm3`, `ydot`, from the view.
struct Rows {
    every: u64,
    last: u64,
    rows: Vec<[f64; 8]>,
}

impl Observer for Rows {
    fn on_start(&mut self, s: &StartView<'_>) {
        self.last = s.steps;
    }
    fn on_step(&mut self, v: &StepView<'_>) {
        if v.k.is_multiple_of(self.every) || v.k == self.last {
            let p = &v.state.plant;
            self.rows.push([
                v.t_s,
                p.z_m,
                v.diag.e_q.w,
                v.command.torque_nm.x,
                v.rotor_cmd_n[3],
                v.hold[3],
                v.input.meas.q.v.z,
                p.xy_dot_m_s[1],
            ]);
        }
    }
}

const NAMES: [&str; 8] = ["t", "z", "e0", "tau1", "f4_cmd", "sgnz", "qm3", "ydot"];

fn bits(series: &TimeSeries, name: &str) -> Vec<u64> {
    series.get(name).iter().map(|x| x.to_bits()).collect()
}

#[test]
fn the_recorder_holds_each_row_it_was_shown_across_its_blocks() {
    // 1 kHz plant, 100 Hz record, 3.006 s: 301 grid rows (four blocks of 64 and a partial
    // one) and an off-grid final row at step 3006.
    let sets: Vec<String> = [
        "controller.mode=\"sampled\"",
        "controller.rate_hz=250",
        "sim.step_s=1e-3",
        "sim.record_rate_hz=100",
        "sim.t_final_s=3.006",
        "sensors.attitude_noise_deg=0.2",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let sc = presets::load("xian2015", &sets).unwrap();
    let sim = sc.build().unwrap();
    let every = sc.record_every();
    assert_eq!(every, 10);
    let n = sim.step_count();
    assert!(
        !n.is_multiple_of(every),
        "the final row is off the grid ({n} steps)"
    );
    let mut obs = (
        Recorder::new(every, 8),
        Rows {
            every,
            last: 0,
            rows: Vec::new(),
        },
    );
    let outcome = sim.run(&mut obs);
    assert!(outcome.error.is_none(), "{outcome:?}");
    let (series, means) = obs.0.into_parts();
    let want = &obs.1.rows;
    assert_eq!(want.len() as u64, n / every + 2);
    assert!(want.len() > 4 * 64 && !want.len().is_multiple_of(64));
    assert_eq!(series.len(), want.len());
    assert_eq!(means.cols[0].len(), want.len());
    for (c, name) in NAMES.iter().enumerate() {
        let col: Vec<u64> = want.iter().map(|r| r[c].to_bits()).collect();
        assert_eq!(bits(&series, name), col, "column {name}");
    }
    // Every column has every row (none lost or duplicated at a block's end).
    assert!(series.cols.iter().all(|c| c.len() == want.len()));
}
