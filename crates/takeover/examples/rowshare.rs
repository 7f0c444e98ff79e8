//! Share of the κ (position) row in ΘᵀQΘ vs the λ row, for docs/controller.md section 6.
#![allow(clippy::unwrap_used)]
use takeover::model::{
    BeyondHorizon, VehicleParams, discretise, lateral_continuous, longitudinal_continuous, prediction,
};
fn main() {
    for (name, m, kappa, lambda) in [
        ("longitudinal", longitudinal_continuous(), 0.1, 100.0),
        ("lateral 20 m/s", lateral_continuous(&VehicleParams::default(), 20.0).unwrap(), 0.1, 2.0),
    ] {
        let d = discretise(&m, 0.01).unwrap();
        let p = prediction(&d, 10, 10, BeyondHorizon::Zero).unwrap();
        let (mut pos, mut vel) = (0.0, 0.0);
        for r in 0..p.theta1.nrows() {
            for c in 0..p.theta1.ncols() {
                let t = p.theta1[(r, c)];
                if r % 2 == 0 { pos += kappa * t * t } else { vel += lambda * t * t }
            }
        }
        println!(
            "{name}: trace share of kappa row = {:.3e} (kappa {kappa}, lambda {lambda}); unweighted ratio {:.3e}",
            pos / vel,
            pos / vel * lambda / kappa
        );
    }
}
