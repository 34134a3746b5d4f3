//! Training progress on stderr, for `train`, `resume` and sweep cells: an indicatif bar on a
//! terminal, one plain line per update otherwise (logs, scripts, CI), with the same fields.

use crate::algo::ppo::{TrainState, UpdateMetrics};

/// The progress display (env steps, steps/s, return, KL, ETA).
pub struct Progress {
    bar: Option<indicatif::ProgressBar>,
}

impl Progress {
    #[allow(clippy::new_without_default)]
    pub fn new() -> Progress {
        use std::io::IsTerminal;
        let bar = std::io::stderr().is_terminal().then(|| {
            let bar = indicatif::ProgressBar::new(0);
            let style =
                indicatif::ProgressStyle::with_template("{bar:30.cyan/blue} {pos}/{len} env steps | {msg} | ETA {eta}")
                    .expect("a valid template");
            bar.set_style(style);
            bar
        });
        Progress { bar }
    }

    /// Reports one update (the `on_update` of [`crate::algo::ppo::train`]).
    pub fn update(&mut self, s: &TrainState, m: &UpdateMetrics) {
        let total = s.config.num_updates();
        let ret = m.episodic_return.map_or("-".to_string(), |r| format!("{r:.1}"));
        match &self.bar {
            Some(bar) => {
                bar.set_length((total * s.config.batch_size()) as u64);
                bar.set_position(s.global_step);
                bar.set_message(format!(
                    "update {}/{} | {:.0} steps/s | return {} | kl {:.4} | ev {:.2}",
                    s.update, total, m.sps, ret, m.approx_kl, m.explained_variance
                ));
                if s.update >= total {
                    bar.finish_and_clear();
                    self.bar = None;
                    self.update(s, m); // the last update stays on screen as a plain line
                }
            }
            None => {
                let left = (total - s.update) as f64 * (s.elapsed_s / s.update.max(1) as f64);
                eprintln!(
                    "update {}/{} | step {} | {:.0} steps/s | return {} | kl {:.4} | clip {:.3} | ev {:.2} | ETA {:.0} s",
                    s.update, total, s.global_step, m.sps, ret, m.approx_kl, m.clipfrac, m.explained_variance, left
                );
            }
        }
    }
}
