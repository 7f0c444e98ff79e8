//! The report stage: figures (plotters, SVG + PNG) and one self-contained `report.html`.
//!
//! - [`plots`]: the paper's figures from plain data — Fig. 6 (1/TTC at onset vs speed, eq. 4 lines),
//!   Fig. 7 (TM at onset vs speed, eq. 6 thresholds), Fig. 9–12 (example event time series), Fig. 13 (ROC),
//!   Fig. 16 (cut-in lateral section at onset).
//! - [`driver_plots`]: the per-driver forest plot of `calibrate --by driver`.
//! - [`sim_plots`]: `ndrisk simulate` figures in the style of Figs. 18, 19, 21, 22.
//! - [`html`]: the report page (inline CSS, inline SVG / base64 PNG, no external requests).
//!
//! Both are pure: data structs in, files (or a string) out; the `run` command gathers the data.

pub mod alarm_plots;
pub mod driver_plots;
pub mod html;
pub mod plots;
pub mod replay_plots;
pub mod run;
pub mod series_plot;
pub mod sim_plots;
