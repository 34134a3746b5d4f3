//! Training progress on stderr, for `train`, `resume` and sweep cells: an indicatif bar on a
//! terminal, one plain line per update otherwise (logs, scripts, CI), with the same fields.

use crate::algo::ppo::{TrainState, UpdateMetrics};

/// The progress display (env steps, steps/s, return, every objective, KL, ETA). The return and
/// the objectives are the means over the episodes that ended during the update's rollout, so
/// of the exploring (stochastic) policy, not of the deterministic one `eval` measures.
pub struct Progress {
    bar: Option<indicatif::ProgressBar>,
    /// (name, short label) of the run's objectives, read from its robot at the first update.
    labels: Option<Vec<(&'static str, &'static str)>>,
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
        Progress { bar, labels: None }
    }

    /// ` | MEL 50 MER 270.1 ...`: each objective's mean over the episodes that ended, or `-`
    /// (nothing for a robot of one objective: the return says it).
    fn objectives(&mut self, s: &TrainState, m: &UpdateMetrics) -> String {
        let labels = self.labels.get_or_insert_with(|| {
            s.config.kind().map(|r| r.objectives().iter().map(|o| (o.name, o.label)).collect()).unwrap_or_default()
        });
        if labels.len() < 2 {
            return String::new();
        }
        " | ".to_string()
            + &labels
                .iter()
                .map(|(name, label)| match m.objectives.get(*name) {
                    Some(v) if m.episodes > 0 => format!("{label} {}", short(*v)),
                    _ => format!("{label} -"),
                })
                .collect::<Vec<_>>()
                .join(" ")
    }

    /// Reports one update (the `on_update` of [`crate::algo::ppo::train`]).
    pub fn update(&mut self, s: &TrainState, m: &UpdateMetrics) {
        let total = s.config.num_updates();
        let ret = m.episodic_return.map_or("-".to_string(), |r| format!("{r:.1}"));
        let objectives = self.objectives(s, m);
        match &self.bar {
            Some(bar) => {
                bar.set_length((total * s.config.batch_size()) as u64);
                bar.set_position(s.global_step);
                bar.set_message(format!(
                    "update {}/{} | {:.0} steps/s | stochastic policy: return {}{objectives} | kl {:.4} | ev {:.2}",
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
                    "update {}/{} | step {} | {:.0} steps/s | stochastic policy: return {}{objectives} | kl {:.4} | clip {:.3} | ev {:.2} | ETA {:.0} s",
                    s.update, total, s.global_step, m.sps, ret, m.approx_kl, m.clipfrac, m.explained_variance, left
                );
            }
        }
    }
}

/// Four significant digits, without an exponent for the magnitudes returns have.
fn short(v: f64) -> String {
    match v.abs() {
        a if a >= 1000.0 => format!("{v:.0}"),
        a if a >= 10.0 => format!("{v:.1}"),
        a if a >= 0.01 || a == 0.0 => format!("{v:.3}"),
        _ => format!("{v:.2e}"),
    }
}
