use quadctl_sim::{analysis, presets, record::{FullRateStats, Recorder}};
fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let sc = presets::load(&args[0], &args[1..]).unwrap();
    let sim = sc.build().unwrap();
    let mut obs = (Recorder::new(sc.record_every(), 20001), FullRateStats::new((10.0, 20.0), sc.sim.step_s));
    let out = sim.run(&mut obs);
    let (mut rec, _stats) = obs;
    analysis::add_lowpassed(&mut rec.series, 1000.0, 5.0);
    eprintln!("{out:?}");
    let ts = &rec.series;
    let names = ["t","e0","ev1","z","z_d","e_z","tau1","tau1_lp","u","u_lp","f1_lp","nhat1","sgn1","sgnz","u_eq","tilt","w1"];
    println!("{}", names.join(","));
    for i in (0..ts.len()).step_by(100) {
        println!("{}", names.iter().map(|n| format!("{:.4}", ts.get(n)[i])).collect::<Vec<_>>().join(","));
    }
}
