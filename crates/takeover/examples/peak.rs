use takeover::sim::{KappaMode, Scenario, SimSettings, run};
use takeover::Calibration;
fn main() {
    let cal = Calibration::paper();
    for smooth in [0.15, 0.3, 0.5] {
        let mut s = SimSettings::default();
        s.lateral.share_smoothing_s = smooth;
        for name in ["lane-change-1", "lane-change-2"] {
            let tr = run(&Scenario::paper(name).unwrap(), KappaMode::Scripted, &cal, &s).unwrap();
            let p = tr.samples.iter().max_by(|a, b| a.delta.abs().total_cmp(&b.delta.abs())).unwrap();
            let pre = tr.samples.iter().filter(|x| x.t < 3.0).map(|x| x.delta.abs()).fold(0.0, f64::max);
            let last = tr.samples.last().unwrap();
            println!("smooth {smooth} {name}: peak δ {:.4} at t={:.2} (δd {:.4} δa {:.4}) pre-handover max {:.4} final dy {:.4}", p.delta, p.t, p.delta_d, p.delta_a, pre, last.dy);
        }
    }
}
