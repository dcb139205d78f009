//! Progress on long runs: a bar with strain, ETA and sphere-steps per second on a terminal,
//! nothing otherwise.
use crate::observe_shear::Row;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;

pub struct Progress {
    bar: Option<ProgressBar>,
}

const SCALE: f64 = 1000.0;

impl Progress {
    pub fn new(quiet: bool, total_strain: f64) -> Self {
        if quiet || !std::io::stderr().is_terminal() {
            return Self { bar: None };
        }
        let bar = ProgressBar::with_draw_target(Some((total_strain * SCALE) as u64), ProgressDrawTarget::stderr());
        bar.set_style(ProgressStyle::with_template("{prefix} [{bar:30}] {msg} ETA {eta}").expect("valid template").progress_chars("=> "));
        bar.set_prefix("preparing");
        Some(bar).map(|bar| Self { bar: Some(bar) }).unwrap()
    }

    pub fn prep(&self, t: f64, t_max: f64) {
        if let Some(b) = &self.bar {
            b.set_message(format!("compaction {:.0}% of the time allowed", 100.0 * t / t_max));
        }
    }

    pub fn shear(&self, strain: f64, row: &Row, spheres: usize, steps: u64, wall_s: f64) {
        if let Some(b) = &self.bar {
            b.set_prefix("shearing");
            b.set_position((strain * SCALE) as u64);
            let rate = spheres as f64 * steps as f64 / wall_s.max(1e-9);
            b.set_message(format!("strain {strain:.2}, zeta {:.3}, alpha {:.1} deg, {:.2e} sphere-steps/s", row.zeta, row.alpha_deg, rate));
        }
    }

    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}
