//! Objective metadata: which objectives an environment reports, in which order, which way is
//! better, and how an episode is summarised.
//!
//! The order here is the order of every reward vector the environments emit, of the critics,
//! and of W's rows and columns. It is data that travels in the policy blob, so a controller can
//! label its objective monitor without knowing the training environment.
//!
//! Naming follows the paper (PPO_MW, see `docs/`): MEL (episode length), MER (Gymnasium's
//! scalar reward), LVel (forward velocity of the centre of mass), QCtrl (negated control cost),
//! QIm (negated contact/impact cost), and for HumanoidStandup, Standup (height reward). Every
//! objective is maximised; costs are negated so that "larger is better" holds everywhere.

/// Which way an objective improves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Direction {
    /// Larger is better.
    Maximize,
    /// Smaller is better.
    Minimize,
}

/// How one episode of an objective's per-step rewards is summarised for reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum EpisodeMetric {
    /// The number of steps taken (the per-step reward is 1).
    Length,
    /// The sum of the per-step rewards (the episode return).
    Sum,
    /// The mean of the per-step rewards.
    MeanPerStep,
}

impl EpisodeMetric {
    /// Summarises an episode whose per-step rewards add up to `sum` over `len` steps.
    pub fn summarise(self, sum: f64, len: u32) -> f64 {
        match self {
            EpisodeMetric::Length => len as f64,
            EpisodeMetric::Sum => sum,
            EpisodeMetric::MeanPerStep => {
                if len == 0 {
                    0.0
                } else {
                    sum / len as f64
                }
            }
        }
    }
}

/// One objective of an environment's reward vector.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Objective {
    /// Short lower-case name used on the command line, in JSON keys and in the blob (`mer`).
    pub name: &'static str,
    /// The paper's label (`MER`).
    pub label: &'static str,
    /// Which way is better.
    pub direction: Direction,
    /// How an episode is summarised.
    pub metric: EpisodeMetric,
    /// One line on what the per-step reward is.
    pub description: &'static str,
}

const fn max(name: &'static str, label: &'static str, metric: EpisodeMetric, description: &'static str) -> Objective {
    Objective { name, label, direction: Direction::Maximize, metric, description }
}

/// The most objectives any environment or blob may carry.
pub const MAX_OBJECTIVES: usize = 8;

/// Humanoid-v5, the paper's five objectives (ALGORITHM.md section 1).
pub const HUMANOID: [Objective; 5] = [
    max("mel", "MEL", EpisodeMetric::Length, "1 for every step taken (the episode length)"),
    max("mer", "MER", EpisodeMetric::Sum, "Gymnasium Humanoid-v5 reward: healthy + forward - ctrl - contact"),
    max("lvel", "LVel", EpisodeMetric::MeanPerStep, "x velocity of the centre of mass, (x' - x) / dt"),
    max("qctrl", "QCtrl", EpisodeMetric::MeanPerStep, "-0.1 * sum(action^2), the negated control cost"),
    max("qim", "QIm", EpisodeMetric::MeanPerStep, "-min(5e-7 * sum(cfrc_ext^2), 10), the negated contact cost"),
];

/// HumanoidStandup-v5, the paper's three objectives.
pub const HUMANOID_STANDUP: [Objective; 3] = [
    max("standup", "Standup", EpisodeMetric::Sum, "z / opt.timestep, Gymnasium's uph_cost (height of the torso)"),
    max("qctrl", "QCtrl", EpisodeMetric::MeanPerStep, "-0.1 * sum(action^2), the negated control cost"),
    max("qim", "QIm", EpisodeMetric::MeanPerStep, "-min(0.5e-6 * sum(cfrc_ext^2), 10), the negated impact cost"),
];

/// mo-gymnasium 1.3.2 `mo-humanoid-v5`: its two-objective vector, as that package computes it
/// (float32; healthy reward and negated contact cost added to both components).
pub const MO_HUMANOID: [Objective; 2] = [
    max("velocity", "Vel", EpisodeMetric::Sum, "x_velocity + healthy - contact_cost (float32)"),
    max("energy", "Energy", EpisodeMetric::Sum, "-sum(action^2) + healthy - contact_cost (float32)"),
];

/// The index of the objective called `name` in `set`.
pub fn index_of(set: &[Objective], name: &str) -> Option<usize> {
    set.iter().position(|o| o.name == name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_lowercase() {
        for set in [&HUMANOID[..], &HUMANOID_STANDUP[..], &MO_HUMANOID[..]] {
            assert!(set.len() <= MAX_OBJECTIVES);
            for (i, a) in set.iter().enumerate() {
                assert!(a.name.bytes().all(|b| b.is_ascii_lowercase()), "{}", a.name);
                for b in &set[i + 1..] {
                    assert_ne!(a.name, b.name);
                }
            }
        }
        assert_eq!(index_of(&HUMANOID, "mer"), Some(1));
        assert_eq!(index_of(&HUMANOID_STANDUP, "mer"), None);
    }

    #[test]
    fn episode_metrics_summarise() {
        assert_eq!(EpisodeMetric::Length.summarise(17.0, 17), 17.0);
        assert_eq!(EpisodeMetric::Sum.summarise(10.0, 4), 10.0);
        assert_eq!(EpisodeMetric::MeanPerStep.summarise(10.0, 4), 2.5);
        assert_eq!(EpisodeMetric::MeanPerStep.summarise(0.0, 0), 0.0);
    }
}
