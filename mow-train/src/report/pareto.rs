//! The Pareto yardstick: dominance, the undominated set, exact hypervolume and expected utility
//! of a set of objective vectors (docs/RESULTS.md reports every method with it; the `pareto`
//! command is its CLI).
//!
//! Every objective is maximised (mow's costs are already negated). Contract:
//! - `p` dominates `q` when `p >= q` in every coordinate and `p > q` in one. Equal points do not
//!   dominate each other, so [`undominated`] keeps every copy. This is Pareto dominance, not the
//!   convex-coverage sense of `ols.rs`, which also drops points no linear weight prefers.
//! - [`hypervolume`] is the exact Lebesgue measure of the union of the boxes `[reference, p]`
//!   over the points strictly beyond the reference in every coordinate (the others add
//!   nothing). It uses WFG (While, Bradstreet and Barone 2012: the sum of each point's exclusive
//!   contribution against the points after it, each through the hypervolume of the "limit set")
//!   with a 2-D sweep as the base case. Its cost grows exponentially with the objectives, so
//!   [`hypervolume_within`] counts its work: `pareto` computes exactly up to [`EXACT_HV_BUDGET`]
//!   (200 mutually undominated points in 8 objectives fit) and past it reports a seeded Monte
//!   Carlo estimate with its standard error, saying so (`hypervolume_method`).
//! - [`eum`] (Zintgraf et al. 2015, as MORL-Baselines computes it): the mean over the utility
//!   weights `w` of `max_p w . p`.
//! - [`ParetoInput::parse`] refuses ragged rows, wrong lengths, non-finite numbers and text that
//!   is not the documented JSON with a one-line [`ParetoError`]; the functions themselves expect
//!   valid input (finite, equal lengths).

use std::cmp::Ordering;

/// A malformed `pareto` input, one line each.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParetoError {
    #[error(
        "not the pareto input JSON ({0}); expected {{\"points\": [[...]], \"reference\": [...], \"utility_weights\": [[...]]}}"
    )]
    Json(String),
    #[error("reference is empty: it needs one value per objective")]
    EmptyReference,
    #[error("{what} {row} has {got} values, the reference has {want}")]
    WrongLength { what: &'static str, row: usize, got: usize, want: usize },
    #[error("{what} has a non-finite value")]
    NonFinite { what: String },
    #[error("utility_weights need at least one point")]
    NoPoints,
    #[error("utility weight {row} has a negative entry: weights are preferences, each >= 0")]
    NegativeWeight { row: usize },
    #[error("{0} points, more than the {MAX_POINTS} `pareto` compares (every pair is checked for dominance)")]
    TooMany(usize),
    #[error(
        "the hypervolume would overflow a 64-bit float (the box from the reference to the points' best values \
         exceeds 1.8e308); rescale the objectives"
    )]
    Overflow,
}

/// The `pareto` command's input (`{"points", "reference", "utility_weights"?}`), validated.
#[derive(Debug, Clone, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParetoInput {
    pub points: Vec<Vec<f64>>,
    pub reference: Vec<f64>,
    #[serde(default)]
    pub utility_weights: Option<Vec<Vec<f64>>>,
}

/// The `pareto` command's output.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ParetoReport {
    /// Indices of the undominated points, ascending.
    pub undominated: Vec<usize>,
    pub hypervolume: f64,
    /// `exact` (WFG), or `monte-carlo` when the exact computation needed more than
    /// [`EXACT_HV_BUDGET`] (many objectives and points): then `hypervolume` is an estimate over
    /// `hypervolume_samples` points with standard error `hypervolume_stderr`.
    pub hypervolume_method: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hypervolume_samples: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hypervolume_stderr: Option<f64>,
    /// Expected utility over `utility_weights`; `None` when none were given.
    pub eum: Option<f64>,
}

impl ParetoInput {
    /// Parses and validates the JSON text.
    pub fn parse(text: &str) -> Result<ParetoInput, ParetoError> {
        let inp: ParetoInput = serde_json::from_str(text).map_err(|e| ParetoError::Json(e.to_string()))?;
        let m = inp.reference.len();
        if inp.points.len() > MAX_POINTS {
            return Err(ParetoError::TooMany(inp.points.len()));
        }
        if m == 0 {
            return Err(ParetoError::EmptyReference);
        }
        if inp.reference.iter().any(|x| !x.is_finite()) {
            return Err(ParetoError::NonFinite { what: "reference".into() });
        }
        let rows = [("point", Some(&inp.points)), ("utility weight", inp.utility_weights.as_ref())];
        for (what, set) in rows {
            for (row, p) in set.into_iter().flatten().enumerate() {
                if p.len() != m {
                    return Err(ParetoError::WrongLength { what, row, got: p.len(), want: m });
                }
                if p.iter().any(|x| !x.is_finite()) {
                    return Err(ParetoError::NonFinite { what: format!("{what} {row}") });
                }
            }
        }
        if inp.utility_weights.as_ref().is_some_and(|w| !w.is_empty()) && inp.points.is_empty() {
            return Err(ParetoError::NoPoints);
        }
        if let Some(row) = inp.utility_weights.iter().flatten().position(|w| w.iter().any(|&x| x < 0.0)) {
            return Err(ParetoError::NegativeWeight { row });
        }
        // The hypervolume is at most the box from the reference to the best value of each
        // objective: when that box's volume is not a finite f64, neither is the hypervolume.
        let bound: f64 =
            (0..m).map(|i| inp.points.iter().map(|p| p[i] - inp.reference[i]).fold(0.0f64, f64::max)).product();
        if !bound.is_finite() {
            return Err(ParetoError::Overflow);
        }
        Ok(inp)
    }

    /// Undominated set, hypervolume and EUM of the input.
    pub fn report(&self) -> ParetoReport {
        let work = (self.points.len() * self.reference.len()).max(1) as u64;
        self.report_within(EXACT_HV_BUDGET, (4_000_000_000 / work).clamp(10_000, HV_SAMPLES))
    }

    /// [`Self::report`] with the exact hypervolume's budget and the estimate's samples given.
    pub fn report_within(&self, budget: u64, samples: u64) -> ParetoReport {
        let (hypervolume, method, n, stderr) = match hypervolume_within(&self.points, &self.reference, budget) {
            Some(hv) => (hv, "exact", None, None),
            None => {
                let (hv, se) = hypervolume_estimate(&self.points, &self.reference, samples);
                (hv, "monte-carlo", Some(samples), Some(se))
            }
        };
        ParetoReport {
            undominated: undominated(&self.points),
            hypervolume,
            hypervolume_method: method,
            hypervolume_samples: n,
            hypervolume_stderr: stderr,
            eum: self.utility_weights.as_ref().map(|w| eum(&self.points, w)),
        }
    }
}

/// Whether `p` dominates `q`: at least as good in every objective and better in one.
pub fn dominates(p: &[f64], q: &[f64]) -> bool {
    let mut better = false;
    for (a, b) in p.iter().zip(q) {
        if a < b {
            return false;
        }
        better |= a > b;
    }
    better
}

/// Indices (ascending) of the points no other point dominates; equal points are all kept.
pub fn undominated(points: &[Vec<f64>]) -> Vec<usize> {
    (0..points.len()).filter(|&i| !points.iter().any(|q| dominates(q, &points[i]))).collect()
}

/// Expected utility: the mean over `weights` of the best `w . p` over `points`.
pub fn eum(points: &[Vec<f64>], weights: &[Vec<f64>]) -> f64 {
    if weights.is_empty() {
        return f64::NAN;
    }
    let best = |w: &Vec<f64>| {
        points.iter().map(|p| p.iter().zip(w).map(|(a, b)| a * b).sum::<f64>()).fold(f64::NEG_INFINITY, f64::max)
    };
    weights.iter().map(best).sum::<f64>() / weights.len() as f64
}

/// The exact hypervolume of `points` above `reference` (module doc).
pub fn hypervolume(points: &[Vec<f64>], reference: &[f64]) -> f64 {
    hypervolume_within(points, reference, u64::MAX).expect("an unbounded budget never runs out")
}

/// The points undominated in their first `d` coordinates, one copy of each, in lexicographic
/// order from coordinate `d - 1` down, largest first.
fn nondominated(mut pts: Vec<Vec<f64>>, d: usize) -> Vec<Vec<f64>> {
    // In this order a point can only be weakly dominated by an earlier one, and equal points
    // are neighbours.
    pts.sort_by(|a, b| {
        (0..d)
            .rev()
            .map(|k| b[k].partial_cmp(&a[k]).unwrap_or(Ordering::Equal))
            .find(|o| o.is_ne())
            .unwrap_or(Ordering::Equal)
    });
    let mut keep: Vec<Vec<f64>> = Vec::with_capacity(pts.len());
    for p in pts {
        if !keep.iter().any(|q| q[..d].iter().zip(&p[..d]).all(|(a, b)| a >= b)) {
            keep.push(p);
        }
    }
    keep
}

/// Hypervolume above the origin, in the first `d` coordinates, of points that are undominated
/// there and sorted by `nondominated(_, d)` (so coordinate `d - 1` decreases along the list).
///
/// WFG's slicing: adding the points in that order, point i's new volume is its last coordinate
/// times its exclusive (d-1)-dimensional contribution against the points before it (every one
/// of them reaches at least as far in coordinate d - 1). That contribution is its own box minus
/// the hypervolume of the limit set (the earlier points clipped to its box).
///
/// `budget` counts the coordinates of the limit sets built; when it runs out the computation
/// stops with `None` (WFG's cost grows exponentially with the objectives: 400 points in 12 took
/// minutes).
fn wfg(pts: Vec<Vec<f64>>, d: usize, budget: &mut u64) -> Option<f64> {
    Some(match (pts.len(), d) {
        (0, _) => 0.0,
        (1, _) => pts[0][..d].iter().product(),
        (_, 1) => pts.iter().map(|p| p[0]).fold(0.0, f64::max),
        (_, 2) => {
            // Coordinate 1 decreases and, the points being undominated, coordinate 0 increases.
            let mut prev = 0.0;
            let mut hv = 0.0;
            for p in &pts {
                hv += (p[0] - prev) * p[1];
                prev = p[0];
            }
            hv
        }
        _ => {
            let e = d - 1;
            let mut hv = 0.0;
            for i in 0..pts.len() {
                let p = &pts[i];
                let inclusive: f64 = p[..e].iter().product();
                *budget = budget.checked_sub((i * e) as u64 + 1)?;
                let limit: Vec<Vec<f64>> =
                    pts[..i].iter().map(|q| q[..e].iter().zip(&p[..e]).map(|(a, b)| a.min(*b)).collect()).collect();
                let covered = if limit.is_empty() { 0.0 } else { wfg(nondominated(limit, e), e, budget)? };
                hv += p[e] * (inclusive - covered);
            }
            hv
        }
    })
}

/// The work [`hypervolume_within`] allows `pareto` before it estimates instead: 4e8 coordinates
/// of limit sets, a few seconds on this machine. Every front mow's tables report (up to 100
/// points in 5 objectives) stays far below it.
pub const EXACT_HV_BUDGET: u64 = 400_000_000;

/// The samples of [`hypervolume_estimate`] in `pareto`: 1,000,000 (a standard error of at most
/// 0.05% of the enclosing box), fewer when points times objectives times samples would pass
/// 4e9 comparisons (20,000 points in 12 objectives: 16,666 samples), never below 10,000.
pub const HV_SAMPLES: u64 = 1_000_000;

/// The most points `pareto` takes: 20,000 (its dominance check compares every pair).
pub const MAX_POINTS: usize = 20_000;

/// The exact hypervolume, or `None` when it needs more than `budget` units of work.
pub fn hypervolume_within(points: &[Vec<f64>], reference: &[f64], mut budget: u64) -> Option<f64> {
    let m = reference.len();
    let shifted = shifted_beyond(points, reference);
    if m == 0 || shifted.is_empty() {
        return Some(0.0);
    }
    wfg(nondominated(shifted, m), m, &mut budget)
}

/// A Monte Carlo estimate of the hypervolume and its standard error: the share of `samples`
/// uniform points of the box from the reference to the points' best values that some point
/// dominates, times the box's volume. Deterministic (a fixed seed), so the same input prints the
/// same number.
pub fn hypervolume_estimate(points: &[Vec<f64>], reference: &[f64], samples: u64) -> (f64, f64) {
    use rand::{Rng, SeedableRng};
    let m = reference.len();
    let shifted = shifted_beyond(points, reference);
    if m == 0 || shifted.is_empty() || samples == 0 {
        return (0.0, 0.0);
    }
    let front = nondominated(shifted, m);
    let upper: Vec<f64> = (0..m).map(|k| front.iter().map(|p| p[k]).fold(0.0, f64::max)).collect();
    let volume: f64 = upper.iter().product();
    let mut rng = rand::rngs::StdRng::seed_from_u64(0x6d6f77);
    let mut x = vec![0.0; m];
    let mut hits = 0u64;
    for _ in 0..samples {
        for (v, u) in x.iter_mut().zip(&upper) {
            *v = rng.random::<f64>() * u;
        }
        hits += u64::from(front.iter().any(|p| p.iter().zip(&x).all(|(a, b)| a >= b)));
    }
    let share = hits as f64 / samples as f64;
    (volume * share, volume * (share * (1.0 - share) / samples as f64).sqrt())
}

/// The points strictly beyond the reference in every coordinate, shifted so the reference is 0.
fn shifted_beyond(points: &[Vec<f64>], reference: &[f64]) -> Vec<Vec<f64>> {
    let m = reference.len();
    points
        .iter()
        .filter(|p| p.len() == m && p.iter().zip(reference).all(|(a, r)| a > r))
        .map(|p| p.iter().zip(reference).map(|(a, r)| a - r).collect())
        .collect()
}

impl ParetoReport {
    /// `pareto`'s plain-text report of `input` (what the CLI prints without `--json`).
    pub fn text(&self, input: &ParetoInput) -> String {
        let eum = match self.eum {
            Some(e) => {
                format!("expected utility over {} weights: {e}", input.utility_weights.as_ref().map_or(0, |w| w.len()))
            }
            None => "expected utility: - (no utility_weights)".into(),
        };
        let how = match (self.hypervolume_samples, self.hypervolume_stderr) {
            (Some(n), Some(se)) => format!(
                " (a Monte Carlo estimate over {n} samples, standard error {se:.3e}: the exact computation needs \
                 more than {EXACT_HV_BUDGET} steps at {} points in {} objectives)",
                input.points.len(),
                input.reference.len()
            ),
            _ => String::new(),
        };
        format!(
            "{} points, {} objectives\nundominated: {:?}\nhypervolume above {:?}: {}{how}\n{eum}\n",
            input.points.len(),
            input.reference.len(),
            self.undominated,
            input.reference,
            self.hypervolume
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// Independent: inclusion-exclusion over every non-empty subset of the points beyond the
    /// reference (2^n terms).
    fn hv_inclusion_exclusion(points: &[Vec<f64>], r: &[f64]) -> f64 {
        let pts: Vec<&Vec<f64>> = points.iter().filter(|p| p.iter().zip(r).all(|(a, b)| a > b)).collect();
        let n = pts.len();
        let mut hv = 0.0;
        for mask in 1u32..(1 << n) {
            let sign = if mask.count_ones() % 2 == 1 { 1.0 } else { -1.0 };
            let vol: f64 = (0..r.len())
                .map(|k| (0..n).filter(|i| mask >> i & 1 == 1).map(|i| pts[i][k]).fold(f64::INFINITY, f64::min) - r[k])
                .product();
            hv += sign * vol;
        }
        hv
    }

    /// Independent: every cell of the grid of all coordinates, counted when some box covers it.
    fn hv_grid(points: &[Vec<f64>], r: &[f64]) -> f64 {
        let m = r.len();
        let axes: Vec<Vec<f64>> = (0..m)
            .map(|k| {
                let mut a: Vec<f64> = points.iter().map(|p| p[k]).filter(|&x| x > r[k]).collect();
                a.push(r[k]);
                a.sort_by(|x, y| x.partial_cmp(y).unwrap());
                a.dedup();
                a
            })
            .collect();
        let mut idx = vec![0usize; m];
        let mut hv = 0.0;
        'cells: loop {
            if idx.iter().zip(&axes).all(|(&i, a)| i + 1 < a.len()) {
                let hi: Vec<f64> = idx.iter().zip(&axes).map(|(&i, a)| a[i + 1]).collect();
                if points.iter().any(|p| p.iter().zip(&hi).all(|(a, b)| a >= b)) {
                    hv += idx.iter().zip(&axes).map(|(&i, a)| a[i + 1] - a[i]).product::<f64>();
                }
            }
            for k in 0..m {
                idx[k] += 1;
                if idx[k] + 1 < axes[k].len() {
                    continue 'cells;
                }
                idx[k] = 0;
            }
            break;
        }
        hv
    }

    /// Generated cases: integer-valued coordinates in a small range (many ties and equal
    /// points), some behind the reference.
    fn case(rng: &mut rand::rngs::StdRng, n: usize, m: usize) -> (Vec<Vec<f64>>, Vec<f64>) {
        let pts = (0..n).map(|_| (0..m).map(|_| rng.random_range(-2..6) as f64 * 0.5).collect()).collect();
        (pts, vec![0.0; m])
    }

    #[test]
    fn hypervolume_equals_inclusion_exclusion_and_the_grid_on_generated_cases() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(10);
        for m in 2..=5 {
            for n in [1, 2, 3, 5, 8, 11] {
                for _ in 0..6 {
                    let (pts, r) = case(&mut rng, n, m);
                    let hv = hypervolume(&pts, &r);
                    let ie = hv_inclusion_exclusion(&pts, &r);
                    let grid = hv_grid(&pts, &r);
                    assert!((hv - ie).abs() <= 1e-9 * ie.abs().max(1.0), "m {m} n {n}: wfg {hv} vs i-e {ie}: {pts:?}");
                    assert!((hv - grid).abs() <= 1e-9 * grid.abs().max(1.0), "m {m} n {n}: wfg {hv} vs grid {grid}");
                }
            }
        }
    }

    #[test]
    fn hypervolume_on_real_valued_points_and_a_shifted_reference() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        for m in 2..=5 {
            for _ in 0..10 {
                let r: Vec<f64> = (0..m).map(|_| rng.random_range(-3.0..-1.0)).collect();
                let pts: Vec<Vec<f64>> =
                    (0..9).map(|_| (0..m).map(|_| rng.random_range(-3.5..2.0)).collect()).collect();
                let (hv, ie) = (hypervolume(&pts, &r), hv_inclusion_exclusion(&pts, &r));
                assert!((hv - ie).abs() <= 1e-9 * ie.abs().max(1.0), "{hv} vs {ie}");
            }
        }
    }

    #[test]
    fn hypervolume_known_values() {
        // One box; two boxes overlapping in a unit square; a point on the reference adds nothing.
        assert_eq!(hypervolume(&[vec![2.0, 3.0]], &[0.0, 0.0]), 6.0);
        assert_eq!(hypervolume(&[vec![2.0, 1.0], vec![1.0, 2.0]], &[0.0, 0.0]), 3.0);
        assert_eq!(hypervolume(&[vec![2.0, 1.0], vec![5.0, 0.0]], &[0.0, 0.0]), 2.0);
        assert_eq!(hypervolume(&[vec![1.0, 1.0, 1.0], vec![1.0, 1.0, 1.0]], &[0.0, 0.0, 0.0]), 1.0);
        assert_eq!(hypervolume(&[], &[0.0, 0.0]), 0.0);
    }

    #[test]
    fn dominance_keeps_equal_points_and_drops_weakly_worse_ones() {
        let pts = vec![vec![1.0, 2.0], vec![1.0, 2.0], vec![1.0, 1.0], vec![2.0, 0.0], vec![0.0, 3.0], vec![0.0, 2.0]];
        // [1,1] is dominated by [1,2] (equal in one, better in the other); [0,2] by [1,2].
        assert_eq!(undominated(&pts), vec![0, 1, 3, 4]);
        assert!(dominates(&[1.0, 2.0], &[1.0, 1.0]));
        assert!(!dominates(&[1.0, 2.0], &[1.0, 2.0]));
        assert!(!dominates(&[2.0, 0.0], &[0.0, 3.0]));
    }

    #[test]
    fn undominated_equals_a_pairwise_check_written_apart() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(12);
        for m in 2..=5 {
            let (pts, _) = case(&mut rng, 30, m);
            let want: Vec<usize> = (0..pts.len())
                .filter(|&i| {
                    !(0..pts.len())
                        .any(|j| (0..m).all(|k| pts[j][k] >= pts[i][k]) && (0..m).any(|k| pts[j][k] > pts[i][k]))
                })
                .collect();
            assert_eq!(undominated(&pts), want);
        }
    }

    #[test]
    fn eum_is_the_mean_best_weighted_sum() {
        let pts = vec![vec![1.0, 0.0], vec![0.0, 1.0], vec![0.4, 0.4]];
        let w = vec![vec![1.0, 0.0], vec![0.5, 0.5], vec![0.0, 1.0]];
        assert!((eum(&pts, &w) - (1.0 + 0.5 + 1.0) / 3.0).abs() < 1e-12);
    }

    #[test]
    fn two_hundred_points_in_eight_objectives_are_exact_within_the_budget() {
        // Points on the positive unit sphere: all mutually undominated, the hard case for WFG.
        let mut rng = rand::rngs::StdRng::seed_from_u64(13);
        let pts: Vec<Vec<f64>> = (0..200)
            .map(|_| {
                let v: Vec<f64> = (0..8).map(|_| rng.random_range(0.01..1.0f64)).collect();
                let n = v.iter().map(|x| x * x).sum::<f64>().sqrt();
                v.into_iter().map(|x| x / n).collect()
            })
            .collect();
        assert_eq!(undominated(&pts).len(), 200);
        // Counted work, not time: the exact computation fits `pareto`'s budget.
        let hv = hypervolume_within(&pts, &[0.0; 8], EXACT_HV_BUDGET).expect("within the budget");
        assert!(hv > 0.0 && hv < 1.0, "{hv}");
        // The estimate agrees within four of its standard errors.
        let (est, se) = hypervolume_estimate(&pts, &[0.0; 8], 200_000);
        assert!((est - hv).abs() < 4.0 * se, "exact {hv}, estimate {est} +- {se}");
    }

    #[test]
    fn past_its_budget_the_report_estimates_and_says_so() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(14);
        for m in [3, 5] {
            let pts: Vec<Vec<f64>> = (0..11).map(|_| (0..m).map(|_| rng.random_range(0.1..1.0)).collect()).collect();
            let r = vec![0.0; m];
            let inp = ParetoInput { points: pts.clone(), reference: r.clone(), utility_weights: None };
            let exact = inp.report();
            assert_eq!((exact.hypervolume_method, exact.hypervolume), ("exact", hypervolume(&pts, &r)));
            let est = inp.report_within(10, 100_000);
            assert_eq!(est.hypervolume_method, "monte-carlo");
            let se = est.hypervolume_stderr.unwrap();
            assert!(se > 0.0 && (est.hypervolume - exact.hypervolume).abs() < 4.0 * se, "{exact:?} {est:?}");
            assert_eq!(est.undominated, exact.undominated);
            assert!(est.text(&inp).contains("Monte Carlo estimate over 100000 samples"));
        }
        let many = format!("{{\"points\": [{}], \"reference\": [0]}}", vec!["[1]"; MAX_POINTS + 1].join(","));
        assert_eq!(ParetoInput::parse(&many).unwrap_err(), ParetoError::TooMany(MAX_POINTS + 1));
    }

    #[test]
    fn malformed_input_is_refused_with_one_line() {
        let bad = [
            ("not json", "not the pareto input JSON"),
            (r#"{"points": [[1, 2], [1]], "reference": [0, 0]}"#, "point 1 has 1 values, the reference has 2"),
            (r#"{"points": [[1, 2]], "reference": []}"#, "reference is empty"),
            (r#"{"points": [[1, 2]], "reference": [0, 0], "utility_weights": [[1, 0, 0]]}"#, "utility weight 0 has 3"),
            (r#"{"points": [[1, 1e999]], "reference": [0, 0]}"#, "not the pareto input JSON"),
            (r#"{"points": [], "reference": [0, 0], "utility_weights": [[1, 0]]}"#, "at least one point"),
            (r#"{"points": [[1, 2]]}"#, "missing field `reference`"),
            (
                r#"{"points": [[1, 2]], "reference": [0, 0], "utility_weights": [[0.5, 0.5], [1.5, -0.5]]}"#,
                "utility weight 1 has a negative",
            ),
            (r#"{"points": [[1e300, 1e300]], "reference": [0, 0]}"#, "would overflow"),
            (r#"{"points": [[1.7e308, 1]], "reference": [-1.7e308, 0]}"#, "would overflow"),
        ];
        for (text, want) in bad {
            let e = ParetoInput::parse(text).unwrap_err().to_string();
            assert!(e.contains(want), "{text}: {e}");
            assert!(!e.contains('\n'), "{e}");
        }
        let ok = ParetoInput::parse(r#"{"points": [[1, 2], [2, 1]], "reference": [0, 0]}"#).unwrap();
        assert_eq!(
            ok.report(),
            ParetoReport {
                undominated: vec![0, 1],
                hypervolume: 3.0,
                hypervolume_method: "exact",
                hypervolume_samples: None,
                hypervolume_stderr: None,
                eum: None
            }
        );
    }
}
