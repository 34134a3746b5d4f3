//! A dense revised two-phase simplex for the one LP shape AOLS solves many times per update: the dual
//! of the optimistic bound,
//!
//! ```text
//! V_US(c) = max c.v  s.t.  w_j.v <= b_j  (v free)   =   min b.lambda  s.t.  sum_j lambda_j w_j = c,  lambda >= 0
//! ```
//!
//! with I rows (the objectives, at most 8) and one column per visited weight. A general solver
//! (clarabel, an interior-point method; kept as `--aols-solver clarabel` and for old runs) pays
//! for its generality on every call: building a sparse KKT system and factorising it for an LP
//! of 5 rows. Here each pivot costs `O(I m)` (pricing the columns) plus an I x I factorisation.
//!
//! Contract: [`min_cover`] returns `Ok(Some(value))` with the optimum, `Ok(None)` when no
//! `lambda >= 0` meets the equalities (then the primal is unbounded: `c` is outside the cone of
//! the visited weights), and `Err` only if an input is not finite, its iteration cap is reached
//! or its final basis fails the certificate below, never a panic. The dual is never unbounded for the LPs of AOLS: every visited `w_j`
//! is on the simplex, so `v = -t (1, ..., 1)` is primal feasible for large `t`, and by weak
//! duality `b.lambda >= c.v` bounds every feasible `lambda` below; should it happen on other
//! inputs, it is reported as an error.
//!
//! The simplex is the revised one: each pivot factorises its basis afresh from the original
//! columns (an I x I LU), so no rounding is carried from pivot to pivot, and the final basis is
//! accepted only with its certificate (the basic solution feasible, every column priced at or
//! below its cost, both recomputed from the original data).
//!
//! Pivoting follows Dantzig's rule (the most negative reduced cost enters); after `2 I`
//! degenerate pivots in a row, Bland's rule (the lowest-index improving column enters, ties in
//! the ratio test go to the lowest-index basic column), which cannot cycle, until a pivot makes
//! progress. The corner weights AOLS asks about often lie on faces of the simplex (`c_i = 0`),
//! so degenerate pivots are common.

use nalgebra::{DMatrix, DVector};

/// A basis' LU factorisation.
type Lu = nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>;

/// Why [`min_cover`] gave no answer.
#[derive(Debug, PartialEq)]
pub enum SimplexError {
    /// An input entry is NaN or infinite.
    NonFinite,
    /// A column's length differs from the target's.
    Ragged,
    /// The iteration cap was reached (numerical trouble; the pivoting rule does not cycle).
    IterationCap,
    /// The minimum is unbounded below (impossible for AOLS's LPs; see the module doc).
    Unbounded,
    /// A basis turned out singular, or the final basis failed its optimality certificate
    /// (primal and dual feasibility recomputed from the original data).
    Uncertified,
}

impl core::fmt::Display for SimplexError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            SimplexError::NonFinite => "an LP input is not finite",
            SimplexError::Ragged => "an LP column has the wrong length",
            SimplexError::IterationCap => "the simplex reached its iteration cap",
            SimplexError::Unbounded => "the LP is unbounded below",
            SimplexError::Uncertified => "the simplex's basis failed its optimality check",
        })
    }
}

/// Phase-1 infeasibility above this (the target's entries sum to about 1) means no cover.
const FEASIBILITY_TOL: f64 = 1e-9;
/// Smallest entry of the entering column (in the basis' coordinates) accepted as a pivot.
const PIVOT_TOL: f64 = 1e-9;

/// `min sum_j costs[j] lambda_j` over `lambda >= 0` with `sum_j lambda_j columns[j] = target`;
/// `None` if infeasible. See the module doc.
pub fn min_cover(columns: &[&[f64]], costs: &[f64], target: &[f64]) -> Result<Option<f64>, SimplexError> {
    let d = target.len();
    let m = columns.len();
    if columns.iter().any(|c| c.len() != d) || costs.len() != m {
        return Err(SimplexError::Ragged);
    }
    let finite = |xs: &[f64]| xs.iter().all(|x| x.is_finite());
    if !finite(target) || !finite(costs) || !columns.iter().all(|c| finite(c)) {
        return Err(SimplexError::NonFinite);
    }
    let lp = Problem::new(columns, target);
    let mut basis: Vec<usize> = (m..m + d).collect();
    // Phase 1: minimise the sum of the artificial variables (columns m..m+d).
    let phase1 = |j: usize| if j >= m { 1.0 } else { 0.0 };
    lp.optimise(&mut basis, &phase1, m + d, 1e-12)?;
    let x = lp.solve_basis(&basis, lp.target.as_slice())?;
    let infeasibility: f64 = (0..d).filter(|&r| basis[r] >= m).map(|r| x[r].max(0.0)).sum();
    if infeasibility > FEASIBILITY_TOL {
        return Ok(None);
    }
    lp.drive_out_artificials(&mut basis)?;
    // Phase 2: the real costs over the original columns only (an artificial left in the basis
    // sits on a redundant row at value 0 and never leaves it).
    let scale = costs.iter().fold(1.0f64, |s, c| s.max(c.abs()));
    let phase2 = |j: usize| if j < m { costs[j] } else { 0.0 };
    let tol = 1e-10 * scale;
    lp.optimise(&mut basis, &phase2, m, tol)?;
    // The certificate, from the original columns: the basic solution is feasible (lambda >= 0)
    // and no column prices below its cost (the prices are then a feasible primal v).
    let x = lp.solve_basis(&basis, lp.target.as_slice())?;
    let (prices, _) = lp.prices(&basis, &phase2)?;
    let feasible = x.iter().all(|&v| v >= -FEASIBILITY_TOL);
    let optimal = (0..m).all(|j| phase2(j) - lp.dot_column(&prices, j) >= -10.0 * tol);
    if !(feasible && optimal) {
        return Err(SimplexError::Uncertified);
    }
    Ok(Some((0..d).map(|r| phase2(basis[r]) * x[r].max(0.0)).sum()))
}

/// The LP's data with each row of negative target negated (so that the artificial basis
/// starts feasible): columns `0..m` are the given ones, `m..m + d` the artificial units.
struct Problem<'a> {
    columns: &'a [&'a [f64]],
    sign: Vec<f64>,
    target: DVector<f64>,
}

impl<'a> Problem<'a> {
    fn new(columns: &'a [&'a [f64]], target: &[f64]) -> Problem<'a> {
        let sign: Vec<f64> = target.iter().map(|&t| if t < 0.0 { -1.0 } else { 1.0 }).collect();
        let target = DVector::from_iterator(target.len(), target.iter().zip(&sign).map(|(t, s)| t * s));
        Problem { columns, sign, target }
    }

    fn d(&self) -> usize {
        self.sign.len()
    }

    fn entry(&self, r: usize, j: usize) -> f64 {
        let m = self.columns.len();
        if j < m {
            self.sign[r] * self.columns[j][r]
        } else if j - m == r {
            1.0
        } else {
            0.0
        }
    }

    fn dot_column(&self, y: &DVector<f64>, j: usize) -> f64 {
        (0..self.d()).map(|r| y[r] * self.entry(r, j)).sum()
    }

    fn basis_matrix(&self, basis: &[usize]) -> DMatrix<f64> {
        DMatrix::from_fn(self.d(), self.d(), |r, k| self.entry(r, basis[k]))
    }

    /// `B^-1 rhs`, factorised afresh from the original columns (no error carried between
    /// pivots; with I <= 8 rows the factorisation costs less than pricing the columns).
    fn solve_basis(&self, basis: &[usize], rhs: &[f64]) -> Result<DVector<f64>, SimplexError> {
        let lu = self.basis_matrix(basis).lu();
        lu.solve(&DVector::from_column_slice(rhs)).ok_or(SimplexError::Uncertified)
    }

    /// The simplex multipliers `y` (`B^T y = c_B`) and the basis' LU.
    fn prices(&self, basis: &[usize], cost: &dyn Fn(usize) -> f64) -> Result<(DVector<f64>, Lu), SimplexError> {
        let b = self.basis_matrix(basis);
        let cb = DVector::from_iterator(self.d(), basis.iter().map(|&j| cost(j)));
        let y = b.transpose().lu().solve(&cb).ok_or(SimplexError::Uncertified)?;
        Ok((y, b.lu()))
    }

    /// Minimises `cost` over the columns `0..allowed` (basic columns beyond stay where they are).
    fn optimise(
        &self,
        basis: &mut [usize],
        cost: &dyn Fn(usize) -> f64,
        allowed: usize,
        tol: f64,
    ) -> Result<(), SimplexError> {
        let d = self.d();
        let cap = 50 * (self.columns.len() + 2 * d);
        // Dantzig's rule (the most negative reduced cost enters) takes far fewer pivots than
        // Bland's on thousands of columns but can cycle on degenerate pivots; after `2 d`
        // degenerate pivots in a row Bland's rule takes over until a pivot makes progress. A
        // run of Bland pivots cannot cycle, and each progressing pivot lowers the objective, so
        // no vertex comes back: the solve ends.
        let (mut bland, mut degenerate) = (false, 0);
        for _ in 0..cap {
            let (y, lu) = self.prices(basis, cost)?;
            let reduced = |j: usize| cost(j) - self.dot_column(&y, j);
            let entering = if bland {
                (0..allowed).find(|&j| !basis.contains(&j) && reduced(j) < -tol)
            } else {
                let mut best: Option<(usize, f64)> = None;
                for j in (0..allowed).filter(|j| !basis.contains(j)) {
                    let r = reduced(j);
                    if r < -tol && best.is_none_or(|(_, b)| r < b) {
                        best = Some((j, r));
                    }
                }
                best.map(|(j, _)| j)
            };
            let Some(j) = entering else { return Ok(()) };
            let x = lu.solve(&self.target).ok_or(SimplexError::Uncertified)?;
            let alpha = lu
                .solve(&DVector::from_iterator(d, (0..d).map(|r| self.entry(r, j))))
                .ok_or(SimplexError::Uncertified)?;
            let mut leave: Option<(usize, f64)> = None;
            for r in 0..d {
                if alpha[r] > PIVOT_TOL {
                    let ratio = x[r].max(0.0) / alpha[r];
                    let better = match leave {
                        None => true,
                        Some((l, best)) => {
                            ratio < best * (1.0 - 1e-12) || (ratio <= best * (1.0 + 1e-12) && basis[r] < basis[l])
                        }
                    };
                    if better {
                        leave = Some((r, ratio));
                    }
                }
            }
            let Some((r, step)) = leave else { return Err(SimplexError::Unbounded) };
            degenerate = if step <= 1e-14 { degenerate + 1 } else { 0 };
            bland = degenerate > 2 * d;
            basis[r] = j;
        }
        Err(SimplexError::IterationCap)
    }

    /// After phase 1, swaps each artificial still basic (at value 0) for an original column
    /// with a usable entry in its row; a row with none is redundant and keeps its artificial.
    fn drive_out_artificials(&self, basis: &mut [usize]) -> Result<(), SimplexError> {
        let (d, m) = (self.d(), self.columns.len());
        for r in 0..d {
            if basis[r] < m {
                continue;
            }
            for j in 0..m {
                if basis.contains(&j) {
                    continue;
                }
                let col: Vec<f64> = (0..d).map(|k| self.entry(k, j)).collect();
                let alpha = self.solve_basis(basis, &col)?;
                if alpha[r].abs() > 1e-7 {
                    basis[r] = j;
                    break;
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cover_by_hand() {
        // c = (0.5, 0.5) from e1 (cost 1) and e2 (cost 3): 0.5 + 1.5 = 2; or from (0.5, 0.5)
        // itself at cost 1.5, the cheaper.
        let cols: [&[f64]; 3] = [&[1.0, 0.0], &[0.0, 1.0], &[0.5, 0.5]];
        assert!((min_cover(&cols, &[1.0, 3.0, 1.5], &[0.5, 0.5]).unwrap().unwrap() - 1.5).abs() < 1e-12);
        assert!((min_cover(&cols, &[1.0, 3.0, 2.5], &[0.5, 0.5]).unwrap().unwrap() - 2.0).abs() < 1e-12);
        // Outside the cone of e1 alone: no cover.
        assert_eq!(min_cover(&cols[..1], &[1.0], &[0.5, 0.5]).unwrap(), None);
        // On a face: c = e1, degenerate in its second row.
        assert!((min_cover(&cols, &[1.0, 3.0, 0.1], &[1.0, 0.0]).unwrap().unwrap() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn the_answer_is_certified_on_a_badly_scaled_lp() {
        // Columns spanning 8 orders of magnitude, a target on a face: the fresh factorisation
        // and the certificate keep the optimum exact (by hand: only the columns with a zero
        // first entry may be used, e2 at cost 2 and (0, 0.5, 0.5) at cost 1).
        let cols: [&[f64]; 4] = [&[1e-8, 0.5, 0.5 - 1e-8], &[0.0, 1.0, 0.0], &[0.0, 0.5, 0.5], &[0.0, 0.0, 1.0]];
        let costs = [-100.0, 2.0, 1.0, 3.0];
        let got = min_cover(&cols, &costs, &[0.0, 0.5, 0.5]).unwrap().unwrap();
        assert!((got - 1.0).abs() < 1e-9, "{got}");
    }

    #[test]
    fn bad_inputs_are_errors_not_panics() {
        let cols: [&[f64]; 1] = [&[1.0, f64::NAN]];
        assert_eq!(min_cover(&cols, &[1.0], &[1.0, 0.0]), Err(SimplexError::NonFinite));
        let cols: [&[f64]; 1] = [&[1.0]];
        assert_eq!(min_cover(&cols, &[1.0], &[1.0, 0.0]), Err(SimplexError::Ragged));
        assert_eq!(min_cover(&cols, &[], &[1.0]), Err(SimplexError::Ragged));
        // A negative column makes the minimum unbounded: reported, not looped on.
        let cols: [&[f64]; 2] = [&[1.0], &[-1.0]];
        assert_eq!(min_cover(&cols, &[1.0, -2.0], &[1.0]), Err(SimplexError::Unbounded));
        // No columns at all: infeasible for a non-zero target.
        assert_eq!(min_cover(&[], &[], &[1.0]).unwrap(), None);
    }
}
