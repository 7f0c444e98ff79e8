//! The label rule on a braking series (docs/events.md §6), shared by the world builder (`world.rs`: a segment
//! whose labels miss is redrawn) and the truth (`truth.rs`): braking phases of the pedal, and the label of an
//! event window from the strongest phase overlapping it.

use super::settings::SynthSettings;
use crate::events::Label;

/// A run of steps with the pedal on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BrakePhase {
    /// First step with the pedal on (the rising edge).
    pub k_start: usize,
    /// Last step with the pedal on.
    pub k_end: usize,
    /// Largest deceleration (positive), m/s².
    pub peak_decel: f64,
}

/// Braking phases of a pedal series.
pub fn brake_phases(a: &[f64], pedal: &[bool]) -> Vec<BrakePhase> {
    let mut out = vec![];
    let mut cur: Option<BrakePhase> = None;
    for (k, (&p, &ak)) in pedal.iter().zip(a).enumerate() {
        match (&mut cur, p) {
            (None, true) => cur = Some(BrakePhase { k_start: k, k_end: k, peak_decel: -ak }),
            (Some(ph), true) => {
                ph.k_end = k;
                ph.peak_decel = ph.peak_decel.max(-ak);
            }
            (Some(ph), false) => {
                out.push(*ph);
                cur = None;
            }
            (None, false) => {}
        }
    }
    out.extend(cur);
    out
}

/// Label of the event covering steps `[k_s, k_e]`, and its strongest overlapping braking phase.
pub fn label_window(
    phases: &[BrakePhase],
    adas: &[bool],
    k_s: usize,
    k_e: usize,
    s: &SynthSettings,
) -> (Label, Option<BrakePhase>) {
    let over: Vec<&BrakePhase> = phases.iter().filter(|p| p.k_start <= k_e && p.k_end >= k_s).collect();
    let strongest = over.iter().copied().copied().max_by(|a, b| a.peak_decel.total_cmp(&b.peak_decel));
    let peak = strongest.map_or(0.0, |p| p.peak_decel);
    let adas_on = adas.get(k_s..=k_e.min(adas.len().saturating_sub(1))).is_some_and(|w| w.iter().any(|&x| x));
    let label = if peak >= s.dangerous_decel_g * s.g_mps2 {
        Label::Dangerous
    } else if peak <= s.normal_max_decel_g * s.g_mps2 && !adas_on {
        Label::Normal
    } else {
        Label::Ambiguous
    };
    (label, strongest)
}
