//! Linear support over the weight simplex: the pieces of (approximate) optimistic linear
//! support that PPO_MW uses to find marginal weights (ALGORITHM.md section 4; Roijers' OLS).
//!
//! For a set S of value vectors in R^I and weights w on the simplex
//! `{w : w_i >= 0, sum_i w_i = 1}`:
//! - `V*_S(w) = max_{v in S} w.v` ([`scalarised_max`]), a convex piecewise-linear function;
//! - the **undominated set**: the vectors of S that are strictly best for some weight, i.e. that
//!   own a full-dimensional piece of `V*_S` ([`undominated`]); duplicates and vectors that only
//!   tie are dropped;
//! - the **corner weights**: the vertices of the graph of `V*_S`, where I of its pieces or
//!   simplex faces meet ([`corner_weights`]); they include the simplex's own vertices e_i;
//! - the **optimistic bound** `V_US(c) = max c.v subject to w'.v <= u' + eps` for every visited
//!   pair (w', u'), a linear programme in I free variables ([`optimistic_value_with`]): by the
//!   dense simplex of [`crate::algo::simplex`] on its dual ([`LpSolver::Simplex`], the
//!   default of new runs), or by `clarabel`, a maintained pure-Rust interior-point solver
//!   ([`LpSolver::Clarabel`], runs and checkpoints written before the choice existed); `None`
//!   when it is unbounded;
//! - `Delta(c) = V_US(c) - V*_S(c)`, the most a new policy could improve on S at c.
//!
//! With `eps = 0` this is exact OLS (the CCS variant of the paper); with `eps > 0`, AOLS.
//! Complexity: corner enumeration tries every set of I active constraints among the
//! undominated vectors and the simplex faces, `C(|U| + I, I)` small linear solves; fine for
//! I <= 6 and a few dozen undominated vectors, which is what training keeps. Training's AOLS
//! step keeps the solved systems between updates ([`CornerCache`]) and solves only the
//! `C(|U| + I - 1, I - 1)` that hold the new vector, with the same corners bit for bit.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

/// Numerical tolerance of every comparison here.
pub const TOL: f64 = 1e-9;

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum OlsError {
    #[error("no value vectors given")]
    Empty,
    #[error("value vector {index} has {got} entries, the first has {expected}")]
    Ragged { index: usize, expected: usize, got: usize },
    #[error("objective count {0} is outside 1..=8")]
    Dims(usize),
    #[error("{what} contains a non-finite number")]
    NonFinite { what: &'static str },
    #[error("visited weight {index} is not on the simplex (entries >= 0 summing to 1)")]
    NotOnSimplex { index: usize },
    #[error("eps must be finite and >= 0, got {0}")]
    Eps(f64),
    #[error("the linear programme solver failed: {0}")]
    Solver(String),
}

pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// `V*_S(w)` and the index of a maximiser (the first, on ties).
pub fn scalarised_max(values: &[Vec<f64>], w: &[f64]) -> (f64, usize) {
    let mut best = (f64::NEG_INFINITY, 0);
    for (i, v) in values.iter().enumerate() {
        let s = dot(w, v);
        if s > best.0 + TOL * (1.0 + s.abs()) {
            best = (s, i);
        }
    }
    best
}

fn check_values(values: &[Vec<f64>]) -> Result<usize, OlsError> {
    let first = values.first().ok_or(OlsError::Empty)?;
    let d = first.len();
    if !(1..=8).contains(&d) {
        return Err(OlsError::Dims(d));
    }
    for (index, v) in values.iter().enumerate() {
        if v.len() != d {
            return Err(OlsError::Ragged { index, expected: d, got: v.len() });
        }
        if v.iter().any(|x| !x.is_finite()) {
            return Err(OlsError::NonFinite { what: "values" });
        }
    }
    Ok(d)
}

/// Outcome of [`lp_min`].
enum Lp {
    Optimal(f64),
    Unbounded,
}

/// `min q.x` over free `x` subject to `rows_eq x = rhs_eq` and `rows_le x <= rhs_le`, with
/// clarabel. Infeasibility and numerical failure are errors (neither can happen for the LPs of
/// this module, whose feasible sets are never empty).
fn lp_min(q: &[f64], eq: &[(Vec<f64>, f64)], le: &[(Vec<f64>, f64)]) -> Result<Lp, OlsError> {
    let n = q.len();
    let rows: Vec<Vec<f64>> = eq.iter().chain(le).map(|(r, _)| r.clone()).collect();
    let b: Vec<f64> = eq.iter().chain(le).map(|(_, x)| *x).collect();
    let a = CscMatrix::from(&rows);
    let p = CscMatrix::<f64>::zeros((n, n));
    let mut cones = Vec::new();
    if !eq.is_empty() {
        cones.push(SupportedConeT::ZeroConeT(eq.len()));
    }
    if !le.is_empty() {
        cones.push(SupportedConeT::NonnegativeConeT(le.len()));
    }
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-10)
        .tol_gap_rel(1e-10)
        .tol_feas(1e-10)
        .build()
        .map_err(|e| OlsError::Solver(format!("{e:?}")))?;
    let mut solver =
        DefaultSolver::new(&p, q, &a, &b, &cones, settings).map_err(|e| OlsError::Solver(format!("{e:?}")))?;
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => Ok(Lp::Optimal(solver.solution.obj_val)),
        SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => Ok(Lp::Unbounded),
        other => Err(OlsError::Solver(format!("clarabel stopped with status {other:?}"))),
    }
}

/// The largest margin `delta` by which `values[k]` beats every other vector at some weight:
/// `max delta s.t. w.(v_k - v_j) >= delta for all j != k, w on the simplex`.
fn best_margin(values: &[Vec<f64>], k: usize) -> Result<f64, OlsError> {
    let d = values[k].len();
    // Variables (w_1..w_d, delta); minimise -delta, with objective i read in units of
    // `unit[i]` and the margin scaled back by `big`.
    let solve = |unit: &[f64], big: f64| {
        let mut q = vec![0.0; d + 1];
        q[d] = -1.0;
        let eq = vec![([vec![1.0; d], vec![0.0]].concat(), 1.0)];
        let mut le = Vec::new();
        for i in 0..d {
            let mut r = vec![0.0; d + 1];
            r[i] = -1.0;
            le.push((r, 0.0));
        }
        for (j, u) in values.iter().enumerate() {
            if j != k {
                let mut r: Vec<f64> = (0..d).map(|i| (u[i] - values[k][i]) / unit[i]).collect();
                r.push(1.0);
                le.push((r, 0.0));
            }
        }
        match lp_min(&q, &eq, &le)? {
            Lp::Optimal(obj) => Ok(-obj * big),
            Lp::Unbounded => {
                Err(OlsError::Solver("the margin LP came out unbounded (it is bounded on the simplex)".into()))
            }
        }
    };
    match solve(&vec![1.0; d], 1.0) {
        // The solver gives up when the objectives' scales lie many orders apart (1e9 against
        // 0.01): solved again with each objective divided by its largest magnitude. Which
        // vectors are strictly best for some weight does not change under a positive scaling
        // of each objective (it maps the simplex onto itself); the margin, now relative to
        // each objective's scale, is multiplied by the largest magnitude of all, so that
        // [`undominated`]'s threshold `1e-7 * scale` reads it as a relative margin of 1e-7.
        Err(OlsError::Solver(_)) => {
            let magnitude = |i: usize| values.iter().fold(0.0f64, |m, v| m.max(v[i].abs()));
            let unit: Vec<f64> = (0..d).map(magnitude).map(|m| if m > 0.0 { m } else { 1.0 }).collect();
            solve(&unit, values.iter().flatten().fold(1.0f64, |m, x| m.max(x.abs())))
        }
        other => other,
    }
}

/// Indices of the undominated vectors of `values`: each is strictly the best for some weight
/// (by more than 1e-7 times the values' scale). Of exact duplicates only the first is kept.
pub fn undominated(values: &[Vec<f64>]) -> Result<Vec<usize>, OlsError> {
    check_values(values)?;
    let scale = values.iter().flatten().fold(1.0f64, |m, x| m.max(x.abs()));
    // Drop duplicates first (they would tie with each other everywhere).
    let mut uniq: Vec<usize> = Vec::new();
    for (i, v) in values.iter().enumerate() {
        if !uniq.iter().any(|&j| values[j].iter().zip(v).all(|(a, b)| (a - b).abs() <= TOL * scale)) {
            uniq.push(i);
        }
    }
    if uniq.len() == 1 {
        return Ok(uniq);
    }
    let cand: Vec<Vec<f64>> = uniq.iter().map(|&i| values[i].clone()).collect();
    let mut keep = Vec::new();
    for (k, &i) in uniq.iter().enumerate() {
        // The interior-point solution is accurate to about 1e-9; a margin must clear 1e-7.
        if best_margin(&cand, k)? > 1e-7 * scale {
            keep.push(i);
        }
    }
    Ok(keep)
}

/// Solves the square system `a x = b` of fixed size `$n`; `Err(smallest pivot)` when it is
/// (numerically) singular. LU with partial pivoting, singularity judged by the smallest pivot relative to the
/// largest entry (an SVD would be more exact and about ten times slower; this runs C(|S| + I, I)
/// times).
macro_rules! solve_fixed {
    ($a:expr, $b:expr, $n:literal) => {{
        let a: nalgebra::SMatrix<f64, $n, $n> = $a;
        let scale = a.amax().max(1e-300);
        let lu = a.lu();
        let u = lu.u();
        let min_pivot = (0..$n).map(|i| u[(i, i)].abs()).fold(f64::INFINITY, f64::min);
        if min_pivot <= 1e-10 * scale {
            Err(min_pivot)
        } else {
            lu.solve(&$b).filter(|x| x.iter().all(|v| v.is_finite())).ok_or(0.0)
        }
    }};
}

/// Calls `f` with every `k`-subset of `0..n`, in lexicographic order.
fn for_each_subset(n: usize, k: usize, f: &mut impl FnMut(&[usize])) {
    let mut idx: Vec<usize> = (0..k).collect();
    if k > n {
        return;
    }
    loop {
        f(&idx);
        let mut i = k;
        loop {
            if i == 0 {
                return;
            }
            i -= 1;
            if idx[i] != i + n - k {
                break;
            }
            if i == 0 {
                return;
            }
        }
        idx[i] += 1;
        for j in i + 1..k {
            idx[j] = idx[j - 1] + 1;
        }
    }
}

/// The corner weights of `V*_S` for the vectors `values` (pass the undominated set): every
/// vertex `(w, y)` of `{(w, y) : w on the simplex, y >= w.v for all v}`, as weights `w`, in a
/// deterministic order (by the enumeration), without duplicates.
///
/// The enumeration solves one small system per `I`-subset of the `|S| + I` planes (C(37, 5) =
/// 435,897 for a full S of 32 on Humanoid). Called from a worker thread (training), the
/// subsets are split by their first plane over the pool; each part keeps its order, the parts
/// are joined in order and only then deduplicated, so the corners, their order and their bits
/// do not depend on the thread count. [`corner_weights_cached`] gives the same corners while
/// solving only the subsets that hold a vector new since its last call.
pub fn corner_weights(values: &[Vec<f64>]) -> Result<Vec<Vec<f64>>, OlsError> {
    corner_weights_cached(values, &mut CornerCache::default())
}

/// The solved systems of [`corner_weights`]' enumeration, kept between AOLS steps.
///
/// A subset's system holds only its own planes (the vectors' entries and the faces' indices),
/// so its solution is the same, bit for bit, whenever the subset comes round again; only the
/// test against the upper surface (every vector of S, and a tolerance scaled by S's largest
/// entry) depends on the rest of S. The cache keeps, for every subset whose system is regular
/// with `w >= -TOL` (the test that needs no other vector), its solution `(w, y)`, keyed by
/// the ids of its planes and in the enumeration's order. When S gains one vector (at the end,
/// as [`Aols::add_policy`] appends) and loses any, only the subsets with the new vector are
/// solved (C(36, 4) = 58,905 of the 435,897 above), merged in order with the kept ones; every
/// kept one is tested against the current S as the full enumeration tests it. Anything else (a
/// first call, more than one new vector, another objective count) rebuilds it from scratch.
/// So the output is the full enumeration's, bit for bit (tested along walks with pruning and
/// the cap). A cache is never serialised, and a clone starts empty: a resumed or copied state
/// rebuilds it at its first step.
#[derive(Default)]
pub struct CornerCache {
    /// The vectors the entries were solved with, in S's order, with their ids (increasing).
    known: Vec<(u32, Vec<f64>)>,
    next_id: u32,
    /// Objective count the entries have.
    d: usize,
    /// Entry k's plane ids, `keys[k * d..(k + 1) * d]` (ascending; face i is `FACE + i`, above
    /// every vector's id), in lexicographic order; its solution `xs[k * (d + 1)..]` (w, then y).
    keys: Vec<u32>,
    xs: Vec<f64>,
    /// Entry k's last vector found above its point (an id; [`NO_WITNESS`] for none yet).
    witness: Vec<u32>,
    /// Systems the last call solved and kept (all of them on a rebuild).
    pub last_solved: usize,
    /// Whether the last call rebuilt the cache from scratch.
    pub last_rebuilt: bool,
}

impl Clone for CornerCache {
    fn clone(&self) -> Self {
        CornerCache::default()
    }
}

impl std::fmt::Debug for CornerCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let entries = self.keys.len().checked_div(self.d).unwrap_or(0);
        write!(f, "CornerCache {{ {} vectors, {entries} solved systems }}", self.known.len())
    }
}

/// A cache holds nothing of a state's meaning: two AOLS states are equal whatever their caches.
impl PartialEq for CornerCache {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// The id of face 0 (`w_0 = 0`) in [`CornerCache`]'s keys; faces 0..8 sit above every vector.
const FACE: u32 = u32::MAX - 8;

/// No vector has been found above an entry's point yet.
const NO_WITNESS: u32 = u32::MAX;

/// One part of an enumeration: plane-id keys (stride d) and solutions (stride d + 1).
type Solved = (Vec<u32>, Vec<f64>);

/// [`corner_weights`] with a [`CornerCache`] carried from the caller's previous call.
pub fn corner_weights_cached(values: &[Vec<f64>], cache: &mut CornerCache) -> Result<Vec<Vec<f64>>, OlsError> {
    let d = check_values(values)?;
    let m = values.len();
    let scale = values.iter().flatten().fold(1.0f64, |s, x| s.max(x.abs()));
    let n = m + d;
    // Match S against the vectors the cache knows, in order and bit for bit; a vector after the
    // first unknown one counts as new too.
    let bits_eq = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits());
    let mut ids = Vec::with_capacity(m);
    let mut fresh = 0usize;
    if cache.d == d && cache.next_id < FACE - 1_000_000 {
        let mut k = 0;
        for v in values {
            let found = if fresh == 0 { cache.known[k..].iter().position(|(_, u)| bits_eq(u, v)) } else { None };
            match found {
                Some(p) => {
                    ids.push(cache.known[k + p].0);
                    k += p + 1;
                }
                None => {
                    ids.push(cache.next_id + fresh as u32);
                    fresh += 1;
                }
            }
        }
    }
    let incremental = ids.len() == m && fresh <= 1 && !cache.known.is_empty();
    if !incremental {
        *cache = CornerCache { d, next_id: m as u32, ..CornerCache::default() };
        ids = (0..m as u32).collect();
    } else {
        cache.next_id += fresh as u32;
    }
    let id_of = |plane: usize| if plane < m { ids[plane] } else { FACE + (plane - m) as u32 };
    // The subsets (plane indices, ascending) whose first plane is `first` and, with `must`, that
    // hold plane `must` too, in lexicographic order; their regular solutions with `w >= -TOL`.
    let part = |first: usize, must: Option<usize>| -> Solved {
        let (mut keys, mut xs) = (Vec::new(), Vec::new());
        let mut active = vec![first; d];
        let mut try_subset = |active: &[usize]| {
            if let Some(x) = corner_system(values, active) {
                keys.extend(active.iter().map(|&a| id_of(a)));
                xs.extend_from_slice(&x);
            }
        };
        match must {
            // Every subset after `first` (with `must`, `first` is that plane).
            _ if must.is_none_or(|p| p == first) => for_each_subset(n - first - 1, d - 1, &mut |rest| {
                for (a, &r) in active[1..].iter_mut().zip(rest) {
                    *a = first + 1 + r;
                }
                try_subset(&active);
            }),
            // `p` among the rest: choose d - 2 of the planes after `first` other than `p`
            // and put `p` in its place (which keeps the lexicographic order).
            Some(p) if p > first && d >= 2 => for_each_subset(n - first - 2, d - 2, &mut |rest| {
                let (mut k, mut placed) = (1, false);
                for &r in rest {
                    let q = first + 1 + r;
                    let q = if q >= p { q + 1 } else { q };
                    if !placed && q > p {
                        active[k] = p;
                        (k, placed) = (k + 1, true);
                    }
                    active[k] = q;
                    k += 1;
                }
                if !placed {
                    active[k] = p;
                }
                try_subset(&active);
            }),
            _ => {}
        }
        (keys, xs)
    };
    let must = (incremental && fresh == 1).then_some(m - 1);
    let firsts: Vec<usize> = match must {
        Some(p) => (0..=p.min(n.saturating_sub(d))).collect(),
        None if incremental => Vec::new(),
        None => (0..(n + 1).saturating_sub(d)).collect(),
    };
    let parts: Vec<Solved> = if rayon::current_thread_index().is_some() {
        use rayon::prelude::*;
        firsts.into_par_iter().map(|f| part(f, must)).collect()
    } else {
        firsts.into_iter().map(|f| part(f, must)).collect()
    };
    let (mut new_keys, mut new_xs) = (Vec::new(), Vec::new());
    for (k, x) in parts {
        new_keys.extend(k);
        new_xs.extend(x);
    }
    cache.last_solved = new_keys.len() / d;
    cache.last_rebuilt = !incremental;
    if incremental {
        // Drop the entries of vectors S no longer holds, then merge in the new ones in order.
        let alive = |id: u32| id >= FACE || ids.binary_search(&id).is_ok();
        let (old_keys, old_xs) = (std::mem::take(&mut cache.keys), std::mem::take(&mut cache.xs));
        let old_witness = std::mem::take(&mut cache.witness);
        let (mut keys, mut xs) = (Vec::with_capacity(old_keys.len() + new_keys.len()), Vec::new());
        let mut witness = Vec::with_capacity(old_witness.len() + new_keys.len() / d);
        let (mut i, mut j) = (0, 0);
        let (no, nn) = (old_keys.len() / d, new_keys.len() / d);
        while i < no || j < nn {
            let ko = (i < no).then(|| &old_keys[i * d..(i + 1) * d]);
            let kn = (j < nn).then(|| &new_keys[j * d..(j + 1) * d]);
            let take_old = match (ko, kn) {
                (Some(a), Some(b)) => a < b,
                (Some(_), None) => true,
                _ => false,
            };
            if take_old {
                if old_keys[i * d..(i + 1) * d].iter().all(|&id| alive(id)) {
                    keys.extend_from_slice(&old_keys[i * d..(i + 1) * d]);
                    xs.extend_from_slice(&old_xs[i * (d + 1)..(i + 1) * (d + 1)]);
                    witness.push(old_witness.get(i).copied().unwrap_or(NO_WITNESS));
                }
                i += 1;
            } else {
                keys.extend_from_slice(&new_keys[j * d..(j + 1) * d]);
                xs.extend_from_slice(&new_xs[j * (d + 1)..(j + 1) * (d + 1)]);
                witness.push(NO_WITNESS);
                j += 1;
            }
        }
        cache.keys = keys;
        cache.xs = xs;
        cache.witness = witness;
    } else {
        cache.keys = new_keys;
        cache.xs = new_xs;
        cache.witness = Vec::new();
    }
    cache.known = ids.iter().copied().zip(values.iter().cloned()).collect();
    // Test every kept solution against the current S, in order (in chunks over the pool).
    // Test every kept solution against the current S, in order (in chunks over the pool). Each
    // entry remembers the vector that last put its point below the surface and tries it first:
    // the same test, usually settled by one product.
    let (xs, witness) = (&cache.xs, &mut cache.witness);
    witness.resize(xs.len() / (d + 1), NO_WITNESS);
    let test = |first: usize, wit: &mut [u32]| -> Vec<Vec<f64>> {
        let mut found = Vec::new();
        for (k, wk) in (first..).zip(wit.iter_mut()) {
            let x = &xs[k * (d + 1)..(k + 1) * (d + 1)];
            let (w, y) = (&x[..d], x[d]);
            let above = |v: &Vec<f64>| dot(w, v) > y + 1e-9 * scale;
            if ids.binary_search(wk).is_ok_and(|i| above(&values[i])) {
                continue;
            }
            match values.iter().position(above) {
                Some(i) => *wk = ids[i],
                None => found.push(snapped(w)),
            }
        }
        found
    };
    const CHUNK: usize = 8192;
    let found: Vec<Vec<Vec<f64>>> = if rayon::current_thread_index().is_some() {
        use rayon::prelude::*;
        witness.par_chunks_mut(CHUNK).enumerate().map(|(c, wit)| test(c * CHUNK, wit)).collect()
    } else {
        vec![test(0, witness)]
    };
    let mut out: Vec<Vec<f64>> = Vec::new();
    for w in found.into_iter().flatten() {
        if !out.iter().any(|o| o.iter().zip(&w).all(|(p, q)| (p - q).abs() <= 1e-9)) {
            out.push(w);
        }
    }
    Ok(out)
}

/// The solution `(w, y)` of the system where the planes `active` (ascending; indices below
/// `values.len()` are value planes `w.v - y = 0`, the others the faces `w_i = 0`) meet on
/// `sum w = 1`, when it is regular, has a value plane and `w >= -TOL`: a candidate vertex of
/// [`corner_weights`]' polyhedron, before the test against the other planes.
fn corner_system(values: &[Vec<f64>], active: &[usize]) -> Option<Vec<f64>> {
    let (m, d) = (values.len(), active.len());
    if !active.iter().any(|&a| a < m) {
        return None; // y would be undetermined
    }
    // Unknowns (w_1..w_d, y). Rows: sum w = 1, then the d active planes. The system is solved
    // in a matrix of its fixed size on the stack (up to 8 objectives): a heap matrix's
    // allocations were a large part of the enumeration's time.
    let fill = |a: &mut dyn FnMut(usize, usize, f64)| {
        for i in 0..d {
            a(0, i, 1.0);
        }
        for (r, &c) in active.iter().enumerate() {
            if c < m {
                for (i, &v) in values[c].iter().enumerate() {
                    a(r + 1, i, v);
                }
                a(r + 1, d, -1.0);
            } else {
                a(r + 1, c - m, 1.0);
            }
        }
    };
    macro_rules! fixed {
        ($($n:literal)*) => {
            match d + 1 {
                $($n => {
                    let mut a = nalgebra::SMatrix::<f64, $n, $n>::zeros();
                    fill(&mut |r, c, v| a[(r, c)] = v);
                    let mut b = nalgebra::SVector::<f64, $n>::zeros();
                    b[0] = 1.0;
                    match solve_fixed!(a, b, $n) {
                        Ok(x) => x.as_slice().to_vec(),
                        Err(pivot) => {
                            // Judged singular. With values far above 1 the y column (-1) can
                            // be what makes the smallest pivot small (1e-5 at values of 1e5,
                            // at the singularity test's bound): solved again for y in units of
                            // the largest entry, which a truly singular system stays. A pivot
                            // below the bound the test has for entries of 1 (the y column's)
                            // is rounding: no second solve (most singular subsets, on the
                            // enumeration's hot path).
                            let big = a.amax();
                            if big <= 1.0 || pivot <= 1e-10 {
                                return None;
                            }
                            for r in 1..=d {
                                a[(r, d)] *= big;
                            }
                            let mut x = solve_fixed!(a, b, $n).ok()?;
                            x[d] *= big;
                            x.as_slice().to_vec()
                        }
                    }
                })*
                // check_values bounds the objective count to 8.
                _ => return None,
            }
        };
    }
    let x = fixed!(2 3 4 5 6 7 8 9);
    if x[..d].iter().any(|&wi| wi < -1e-9) { None } else { Some(x) }
}

/// A corner `w` of [`corner_system`] that passed the test against S (no value plane above it),
/// snapped to the simplex: round-off leaves entries like 1e-17 where a face is active.
fn snapped(w: &[f64]) -> Vec<f64> {
    let mut w: Vec<f64> = w.iter().map(|&x| if x < 1e-12 { 0.0 } else { x }).collect();
    let s: f64 = w.iter().sum();
    w.iter_mut().for_each(|x| *x /= s);
    w
}

/// A visited weight with the scalarised value it was solved to (`u = w.v` of that policy, or
/// `V*_S(w)` recomputed from the current S).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Visited {
    pub w: Vec<f64>,
    pub u: f64,
}

/// The solver of the optimistic bounds (`--aols-solver`). Both solve the same LP to about
/// 1e-10; their last digits differ, so a run keeps the one it was started with (a config or
/// checkpoint without the field is `Clarabel`, which every run before the choice used:
/// [`LpSolver::legacy`]). `#[default]` is the trainer's default.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum LpSolver {
    /// clarabel's interior-point method on the primal.
    Clarabel,
    /// mow's own dense two-phase simplex (algo/simplex.rs) on the dual (Bland's rule),
    /// falling back to clarabel if it ever reaches its iteration cap.
    #[default]
    Simplex,
}

impl LpSolver {
    /// What a config or AOLS state written before the choice existed used: clarabel. Not the
    /// default, which is `Simplex` (`PpoConfig::defaults`).
    pub fn legacy() -> LpSolver {
        LpSolver::Clarabel
    }
}

/// [`optimistic_value`] by the chosen solver.
pub fn optimistic_value_with(
    c: &[f64],
    visited: &[Visited],
    eps: f64,
    solver: LpSolver,
) -> Result<Option<f64>, OlsError> {
    if solver == LpSolver::Clarabel || visited.is_empty() {
        return optimistic_value(c, visited, eps);
    }
    let clean = lp_weights(visited);
    let columns: Vec<&[f64]> = clean.iter().map(Vec::as_slice).collect();
    let costs: Vec<f64> = visited.iter().map(|v| v.u + eps).collect();
    match crate::algo::simplex::min_cover(&columns, &costs, c) {
        Ok(bound) => Ok(bound),
        Err(crate::algo::simplex::SimplexError::NonFinite) => {
            Err(OlsError::NonFinite { what: "an optimistic bound's input" })
        }
        Err(_) => primal_by_microlp(c, &columns, &costs),
    }
}

/// The visited weights as the simplex's LP reads them: entries within [`TOL`] of 0 are 0.
///
/// Why: W's rows decay geometrically under beta < 1 (entries of 1e-25 after a few hundred
/// updates), and at a corner on a face of the simplex (`c_i = 0`) the LP's value jumps with
/// such entries: a column with `w_i = 1e-25` may not be used at all in exact arithmetic (every
/// `lambda_j w_ij` must vanish), while a perturbation of 1e-25 makes it usable. The bound is
/// then whatever rounding decides (clarabel and microlp were seen to give 0.37 and 9.8 for one
/// corner of a 1M-step run). Treating such entries as 0, as every other comparison of this
/// module does, makes the LP well posed; a weight counts as on the face when it is within TOL.
pub fn lp_weights(visited: &[Visited]) -> Vec<Vec<f64>> {
    visited.iter().map(|v| v.w.iter().map(|&x| if x.abs() < TOL { 0.0 } else { x }).collect()).collect()
}

/// The optimistic bound of [`optimistic_value_with`]'s simplex LP (weights read by
/// [`lp_weights`]) by microlp instead, on the primal: the simplex's fallback, and an
/// independent check of it (`examples/aols_time --check`).
pub fn optimistic_value_microlp(c: &[f64], visited: &[Visited], eps: f64) -> Result<Option<f64>, OlsError> {
    let clean = lp_weights(visited);
    let columns: Vec<&[f64]> = clean.iter().map(Vec::as_slice).collect();
    let costs: Vec<f64> = visited.iter().map(|v| v.u + eps).collect();
    primal_by_microlp(c, &columns, &costs)
}

/// The primal `max c.v s.t. w_j.v <= b_j` by microlp, a maintained pure-Rust simplex.
fn primal_by_microlp(c: &[f64], columns: &[&[f64]], costs: &[f64]) -> Result<Option<f64>, OlsError> {
    use microlp::{ComparisonOp, Error, OptimizationDirection, Problem};
    let mut p = Problem::new(OptimizationDirection::Maximize);
    let v: Vec<microlp::Variable> = c.iter().map(|&ci| p.add_var(ci, (f64::NEG_INFINITY, f64::INFINITY))).collect();
    for (w, &b) in columns.iter().zip(costs) {
        let row: Vec<(microlp::Variable, f64)> = v.iter().copied().zip(w.iter().copied()).collect();
        p.add_constraint(&row[..], ComparisonOp::Le, b);
    }
    match p.solve() {
        Ok(outcome) => match outcome.into_solution() {
            Ok(solution) => Ok(Some(solution.objective())),
            Err(e) => Err(OlsError::Solver(format!("microlp: {e:?}"))),
        },
        Err(Error::Unbounded) => Ok(None),
        Err(e) => Err(OlsError::Solver(format!("microlp: {e}"))),
    }
}

/// `V_US(c) = max c.v s.t. w'.v <= u' + eps` over the visited pairs, by clarabel; `None` if
/// unbounded (always so with no visited pair).
pub fn optimistic_value(c: &[f64], visited: &[Visited], eps: f64) -> Result<Option<f64>, OlsError> {
    if visited.is_empty() {
        return Ok(None);
    }
    let q: Vec<f64> = c.iter().map(|x| -x).collect();
    // The bound is linear in the right-hand sides. When the solver gives up (its absolute
    // tolerances are too tight for values of 1e5, HumanoidStandup's height reward), it is solved
    // again with them scaled to about 1 and the optimum scaled back.
    let solve = |scale: f64| {
        let le: Vec<(Vec<f64>, f64)> = visited.iter().map(|v| (v.w.clone(), (v.u + eps) / scale)).collect();
        lp_min(&q, &[], &le).map(|lp| match lp {
            Lp::Optimal(obj) => Some(-obj * scale),
            Lp::Unbounded => None,
        })
    };
    match solve(1.0) {
        Err(OlsError::Solver(_)) => solve(visited.iter().fold(1.0f64, |m, v| m.max((v.u + eps).abs()))),
        other => other,
    }
}

/// One corner weight with its scalarised value, optimistic bound and maximal improvement.
#[derive(Clone, Debug, PartialEq)]
pub struct Corner {
    pub w: Vec<f64>,
    /// `V*_S(w)`.
    pub value: f64,
    /// `V_US(w)`; `None` when unbounded.
    pub optimistic: Option<f64>,
    /// `V_US(w) - V*_S(w)`; infinite when unbounded.
    pub delta: f64,
}

/// The linear support of a value set: its undominated vectors and every corner weight.
#[derive(Clone, Debug, PartialEq)]
pub struct Support {
    pub undominated: Vec<usize>,
    pub corners: Vec<Corner>,
}

impl Support {
    /// `Delta_r = max_c Delta(c) / |V_US(c)|` over corners with a finite bound (the paper's
    /// maximal relative improvement; the absolute value keeps it meaningful for negative
    /// values); infinite if some corner is unbounded.
    pub fn delta_r(&self) -> f64 {
        self.corners
            .iter()
            .map(|c| match c.optimistic {
                None => f64::INFINITY,
                Some(o) => c.delta / o.abs().max(1e-8),
            })
            .fold(f64::NEG_INFINITY, f64::max)
    }
}

/// Undominated set, corner weights, `V*_S`, `V_US` and `Delta` in one call.
pub fn support(values: &[Vec<f64>], visited: &[Visited], eps: f64) -> Result<Support, OlsError> {
    let d = check_values(values)?;
    if !(eps.is_finite() && eps >= 0.0) {
        return Err(OlsError::Eps(eps));
    }
    for (index, v) in visited.iter().enumerate() {
        if v.w.len() != d || v.w.iter().any(|&x| x < -TOL) || (v.w.iter().sum::<f64>() - 1.0).abs() > 1e-6 {
            return Err(OlsError::NotOnSimplex { index });
        }
        if !v.u.is_finite() || v.w.iter().any(|x| !x.is_finite()) {
            return Err(OlsError::NonFinite { what: "visited" });
        }
    }
    let undominated = undominated(values)?;
    let u: Vec<Vec<f64>> = undominated.iter().map(|&i| values[i].clone()).collect();
    let mut corners = Vec::new();
    for w in corner_weights(&u)? {
        let (value, _) = scalarised_max(&u, &w);
        // clarabel gives up on some nearly unbounded bounds (a visited weight within 1e-6 of
        // the simplex but not on it, almost parallel to the corner); the simplex decides them.
        let optimistic = match optimistic_value(&w, visited, eps) {
            Err(OlsError::Solver(_)) => optimistic_value_with(&w, visited, eps, LpSolver::Simplex)?,
            other => other?,
        };
        let delta = optimistic.map_or(f64::INFINITY, |o| o - value);
        corners.push(Corner { w, value, optimistic, delta });
    }
    Ok(Support { undominated, corners })
}

/// A candidate corner weight in the priority queue Q.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Candidate {
    pub w: Vec<f64>,
    /// `Delta(w)`; infinite when the optimistic bound is unbounded (written as `"inf"` in JSON,
    /// which has no infinity).
    #[serde(with = "inf_f64")]
    pub delta: f64,
    /// `V_US(w)`, when bounded (cached for Delta_r).
    #[serde(default)]
    pub optimistic: Option<f64>,
}

/// Serialises an f64 that may be infinite: finite values as numbers, infinities as the strings
/// `"inf"` / `"-inf"`.
mod inf_f64 {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
        if x.is_finite() {
            s.serialize_f64(*x)
        } else if *x > 0.0 {
            s.serialize_str("inf")
        } else {
            s.serialize_str("-inf")
        }
    }

    #[derive(Deserialize)]
    #[serde(untagged)]
    enum NumOrStr {
        Num(f64),
        Str(String),
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        match NumOrStr::deserialize(d)? {
            NumOrStr::Num(x) => Ok(x),
            NumOrStr::Str(s) if s == "inf" => Ok(f64::INFINITY),
            NumOrStr::Str(s) if s == "-inf" => Ok(f64::NEG_INFINITY),
            NumOrStr::Str(s) => Err(serde::de::Error::custom(format!("'{s}' is not a number"))),
        }
    }
}

/// The AOLS state PPO_MW keeps across updates (ALGORITHM.md section 4): the partial
/// undominated set S (bounded, oldest dropped first), the visited weights (their `u` is
/// recomputed from the current S as `V*_S(w)`, as MORL-Baselines' linear support does), and
/// the queue Q of corner weights whose maximal improvement exceeds `eps`. With `exact` set it is
/// plain OLS for PPO_CCS: `eps = 0` and no optimistic bound (every unvisited corner of the CCS
/// is a candidate).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Aols {
    pub objectives: usize,
    pub eps: f64,
    pub max_values: usize,
    pub exact: bool,
    /// S, oldest first.
    pub values: Vec<Vec<f64>>,
    pub visited: Vec<Vec<f64>>,
    pub queue: Vec<Candidate>,
    /// Linear programmes the solver gave up on (numerically) since the start: a corner whose
    /// bound failed is left out of Q for that update; a failed pruning keeps S unpruned.
    #[serde(default)]
    pub lp_failures: u64,
    /// Pick each cell's marginal weight by the largest own weight `w_i` (PPO_CCS's rule) even
    /// when the queue is AOLS's (`--marginal-rule own-weight`); false (and in states written
    /// before the field): PPO_MW's largest Delta.
    #[serde(default)]
    pub own_weight_rule: bool,
    /// With PPO_MW's Delta rule: only candidates whose own weight `w_i` is at least this floor
    /// compete on Delta; when none in the cell reaches it, the largest `w_i` is taken
    /// (`--marginal-floor`). 0 (the default, and in states written before the field) is the
    /// paper's rule, as every candidate of cell `D_i` has `w_i >= 1/I`; 1 is the own-weight
    /// rule once the extreme weights are visited.
    #[serde(default)]
    pub own_weight_floor: f64,
    /// Most visited weights kept (the newest; 0, and in states written before the field: all
    /// since the start, the paper's unbounded AOLS). Each optimistic bound is an LP with one
    /// constraint per visited weight, so this bounds the cost of an AOLS step (`--aols-window`;
    /// docs/TRAINING.md). What is kept is used exactly as before: a window, not an
    /// approximation of the dropped constraints.
    #[serde(default)]
    pub max_visited: usize,
    /// The optimistic bounds' solver (`Clarabel` in states written before the field).
    #[serde(default = "LpSolver::legacy")]
    pub solver: LpSolver,
    /// With `max_visited`: the extreme weights e_1..e_I, the first weights every PPO_MW run
    /// visits (W starts as the identity), stay visited beyond the window and do not count
    /// towards it (`--aols-pin-extremes`; false in states written before the field). Without
    /// them the window soon holds no weight near a vertex of the simplex, most corners fall
    /// outside the cone of the visited weights, and their bounds are infinite: Delta then ties
    /// at infinity and the earlier candidate of Q wins, whatever the values (measured on a 3M-step
    /// run's checkpoint: 1 corner of 167 with a finite bound; docs/TRAINING.md, "Bounded AOLS").
    #[serde(default)]
    pub pin_extremes: bool,
    /// The corner enumeration's solved systems from the previous step ([`CornerCache`]).
    #[serde(skip)]
    pub corner_cache: CornerCache,
}

impl Aols {
    /// Q starts with the extreme weights e_1..e_I at priority infinity.
    pub fn new(objectives: usize, eps: f64, max_values: usize, exact: bool) -> Aols {
        let queue = (0..objectives)
            .map(|i| Candidate {
                w: (0..objectives).map(|j| if i == j { 1.0 } else { 0.0 }).collect(),
                delta: f64::INFINITY,
                optimistic: None,
            })
            .collect();
        Aols {
            objectives,
            eps,
            max_values: max_values.max(1),
            exact,
            values: Vec::new(),
            visited: Vec::new(),
            queue,
            lp_failures: 0,
            own_weight_rule: exact,
            own_weight_floor: 0.0,
            max_visited: 0,
            solver: LpSolver::Clarabel,
            pin_extremes: false,
            corner_cache: CornerCache::default(),
        }
    }

    fn is_visited(&self, w: &[f64]) -> bool {
        self.visited.iter().any(|v| v.iter().zip(w).all(|(a, b)| (a - b).abs() <= 1e-9))
    }

    /// Records the value vector `v` of the current policy, which was trained on `weights` (the
    /// rows of W): adds those weights to the visited set (dropping the oldest beyond
    /// `max_visited` when it is not 0), `v` to S (then prunes S to its undominated vectors,
    /// dropping the oldest beyond `max_values`), and recomputes Q.
    pub fn add_policy(&mut self, v: Vec<f64>, weights: &[Vec<f64>]) -> Result<(), OlsError> {
        if v.len() != self.objectives || v.iter().any(|x| !x.is_finite()) {
            return Err(OlsError::NonFinite { what: "policy value vector" });
        }
        for w in weights {
            if !self.is_visited(w) {
                self.visited.push(w.clone());
            }
        }
        let is_extreme =
            |w: &[f64]| w.iter().filter(|&&x| x == 1.0).count() == 1 && w.iter().all(|&x| x == 0.0 || x == 1.0);
        let pinned = if self.pin_extremes { self.visited.iter().filter(|w| is_extreme(w)).count() } else { 0 };
        if self.max_visited > 0 && self.visited.len() > self.max_visited + pinned {
            let mut excess = self.visited.len() - self.max_visited - pinned;
            let pin = self.pin_extremes;
            // The oldest go first; pinned extremes are skipped.
            self.visited.retain(|w| {
                if excess > 0 && !(pin && is_extreme(w)) {
                    excess -= 1;
                    false
                } else {
                    true
                }
            });
        }
        self.values.push(v);
        match undominated(&self.values) {
            Ok(keep) => self.values = keep.into_iter().map(|i| self.values[i].clone()).collect(),
            Err(OlsError::Solver(_)) => self.lp_failures += 1,
            Err(e) => return Err(e),
        }
        while self.values.len() > self.max_values {
            self.values.remove(0);
        }
        self.recompute()
    }

    fn recompute(&mut self) -> Result<(), OlsError> {
        let visited: Vec<Visited> =
            self.visited.iter().map(|w| Visited { w: w.clone(), u: scalarised_max(&self.values, w).0 }).collect();
        let corners: Vec<Vec<f64>> = corner_weights_cached(&self.values, &mut self.corner_cache)?
            .into_iter()
            .filter(|w| !self.is_visited(w))
            .collect();
        // One LP per corner, independent of each other: spread over the worker threads when
        // the caller is one of them (training), collected in corner order, so the numbers do
        // not depend on the thread count.
        let bound = |w: &Vec<f64>| {
            if self.exact { Ok(None) } else { optimistic_value_with(w, &visited, self.eps, self.solver) }
        };
        let bounds: Vec<Result<Option<f64>, OlsError>> = if rayon::current_thread_index().is_some() {
            use rayon::prelude::*;
            corners.par_iter().map(bound).collect()
        } else {
            corners.iter().map(bound).collect()
        };
        let mut queue = Vec::new();
        for (w, o) in corners.into_iter().zip(bounds) {
            let (delta, optimistic) = if self.exact {
                (f64::INFINITY, None)
            } else {
                let value = scalarised_max(&self.values, &w).0;
                let o = match o {
                    Ok(o) => o,
                    Err(OlsError::Solver(_)) => {
                        self.lp_failures += 1;
                        continue;
                    }
                    Err(e) => return Err(e),
                };
                (o.map_or(f64::INFINITY, |o| o - value), o)
            };
            if delta > self.eps {
                queue.push(Candidate { w, delta, optimistic });
            }
        }
        self.queue = queue;
        Ok(())
    }

    /// Objective `i`'s marginal weight: the candidate with the largest Delta inside its cell
    /// `D_i = {w : w_i >= w_j for all j}` (PPO_MW), or with the largest `w_i` there (PPO_CCS,
    /// and PPO_MW with `own_weight_rule`); with `own_weight_floor` the largest Delta among the
    /// cell's candidates with `w_i >= floor`, else the largest `w_i`. `None` if Q has no
    /// candidate in the cell. Ties go to the earlier candidate of Q.
    pub fn marginal_weight(&self, i: usize) -> Option<Vec<f64>> {
        let in_cell = |w: &[f64]| w.iter().all(|&x| w[i] >= x - 1e-12);
        let first_max = |score: &dyn Fn(&Candidate) -> f64, floor: f64| {
            self.queue.iter().filter(|c| in_cell(&c.w) && c.w[i] >= floor - 1e-12).fold(
                None::<&Candidate>,
                |best, c| match best {
                    Some(b) if score(b) >= score(c) => Some(b),
                    _ => Some(c),
                },
            )
        };
        let own = |c: &Candidate| c.w[i];
        let best = if self.exact || self.own_weight_rule {
            first_max(&own, f64::NEG_INFINITY)
        } else {
            first_max(&|c: &Candidate| c.delta, self.own_weight_floor).or_else(|| first_max(&own, f64::NEG_INFINITY))
        };
        best.map(|c| c.w.clone())
    }

    /// `Delta_r = max_c Delta(c) / |V_US(c)|` over Q (0 when Q is empty; infinite while some
    /// bound is unbounded).
    pub fn delta_r(&self) -> f64 {
        self.queue
            .iter()
            .map(|c| match c.optimistic {
                Some(o) if c.delta.is_finite() => c.delta / o.abs().max(1e-8),
                _ => f64::INFINITY,
            })
            .fold(0.0, f64::max)
    }
}

/// A synthetic AOLS history of `updates` past updates, for timing AOLS at a length no run has
/// reached yet (`bench-train --aols-history`, the `aols_time` example): returns the visited
/// weights in the order a run adds them (I per update, the rows of W) and a set S of value
/// vectors. The rows follow PPO_MW's W step from the identity, `W_i <- (1 - beta) W_i + beta
/// m_i`, with each marginal weight `m_i` drawn in its cell `D_i` (own weight largest), so that
/// consecutive rows are as close as a run's are; S is `values` mutually undominated vectors on
/// a concave front (a sphere's positive orthant, radius `scale`). Deterministic in `seed`.
pub fn synthetic_history(
    objectives: usize,
    updates: usize,
    beta: f64,
    values: usize,
    scale: f64,
    seed: u64,
) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    use rand::{Rng, SeedableRng};
    let k = objectives.max(1);
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let mut w: Vec<Vec<f64>> = (0..k).map(|i| (0..k).map(|j| if i == j { 1.0 } else { 0.0 }).collect()).collect();
    let mut visited = Vec::with_capacity(updates * k);
    for _ in 0..updates {
        for (i, row) in w.iter_mut().enumerate() {
            // A point of D_i: uniform on the simplex (normalised exponentials), then its
            // largest entry swapped into place i.
            let mut m: Vec<f64> = (0..k).map(|_| -(1.0 - rng.random::<f64>()).ln()).collect();
            let s: f64 = m.iter().sum();
            m.iter_mut().for_each(|x| *x /= s);
            let top = (0..k).fold(0, |b, j| if m[j] > m[b] { j } else { b });
            m.swap(i, top);
            update_row(row, &m, beta);
            visited.push(row.clone());
        }
    }
    let s = (0..values)
        .map(|_| {
            let d: Vec<f64> = (0..k).map(|_| 0.05 + rng.random::<f64>()).collect();
            let n = d.iter().map(|x| x * x).sum::<f64>().sqrt();
            d.into_iter().map(|x| scale * x / n).collect()
        })
        .collect();
    (visited, s)
}

/// `W_i <- (1 - beta) W_i + beta m_i`: a convex combination of points of the simplex, so W
/// stays row-stochastic.
pub fn update_row(row: &mut [f64], marginal: &[f64], beta: f64) {
    for (r, m) in row.iter_mut().zip(marginal) {
        *r = (1.0 - beta) * *r + beta * m;
    }
    let s: f64 = row.iter().sum();
    row.iter_mut().for_each(|r| *r /= s);
}

/// `mow-train ccs`: the linear support of `{"values": [[...]], "visited": [{"w": [...], "u": x}],
/// "eps": e}` (visited and eps optional) as JSON: the undominated indices, every corner weight
/// with its value, optimistic bound and Delta (null when unbounded), and Delta_r.
pub fn support_json(input: &str) -> Result<serde_json::Value, String> {
    #[derive(serde::Deserialize)]
    struct In {
        values: Vec<Vec<f64>>,
        #[serde(default)]
        visited: Vec<Visited>,
        #[serde(default)]
        eps: f64,
    }
    let inp: In = serde_json::from_str(input).map_err(|e| {
        format!("{e}; expected {{\"values\": [[...]], \"visited\": [{{\"w\": [...], \"u\": x}}], \"eps\": e}}")
    })?;
    let sup = support(&inp.values, &inp.visited, inp.eps).map_err(|e| e.to_string())?;
    let num = |x: f64| serde_json::Number::from_f64(x).map_or(serde_json::Value::Null, serde_json::Value::Number);
    let corners: Vec<serde_json::Value> = sup
        .corners
        .iter()
        .map(|c| {
            serde_json::json!({
                "w": c.w,
                "value": c.value,
                "optimistic": c.optimistic,
                "delta": num(c.delta),
                "unbounded": c.optimistic.is_none(),
            })
        })
        .collect();
    Ok(serde_json::json!({
        "objectives": inp.values[0].len(),
        "eps": inp.eps,
        "undominated": sup.undominated,
        "corners": corners,
        "delta_r": num(sup.delta_r()),
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_objectives_by_hand() {
        // S = {(1, 0), (0, 1), (0.6, 0.6)}: V* = max(w1, w2, 0.6); corners at e1, e2,
        // (0.6, 0.4) and (0.4, 0.6).
        let s = vec![vec![1.0, 0.0], vec![0.0, 1.0], vec![0.6, 0.6]];
        assert_eq!(undominated(&s).unwrap(), vec![0, 1, 2]);
        let mut c = corner_weights(&s).unwrap();
        c.sort_by(|a, b| a[0].partial_cmp(&b[0]).unwrap());
        let want = [[0.0, 1.0], [0.4, 0.6], [0.6, 0.4], [1.0, 0.0]];
        assert_eq!(c.len(), 4);
        for (got, want) in c.iter().zip(want) {
            assert!((got[0] - want[0]).abs() < 1e-9 && (got[1] - want[1]).abs() < 1e-9, "{got:?}");
        }
        // (0.5, 0.5) only ties with the extremes at one weight: it is not undominated.
        let t = vec![vec![1.0, 0.0], vec![0.0, 1.0], vec![0.5, 0.5], vec![1.0, 0.0]];
        assert_eq!(undominated(&t).unwrap(), vec![0, 1]);
    }

    #[test]
    fn a_visited_weight_within_tol_of_a_face_counts_as_on_it() {
        // c on the face w_0 = 0. The visited (1e-25, 0.5, 0.5) is usable at c only when its
        // first entry counts as 0 (otherwise lambda must vanish on it); the simplex reads it so,
        // and then equals the bound with the entry exactly 0.
        let at = |w0: f64| {
            let vis = vec![
                Visited { w: vec![1.0, 0.0, 0.0], u: 1.0 },
                Visited { w: vec![0.0, 1.0, 0.0], u: 2.0 },
                Visited { w: vec![0.0, 0.0, 1.0], u: 2.0 },
                Visited { w: vec![w0, 0.5, 0.5 - w0], u: 1.0 },
            ];
            optimistic_value_with(&[0.0, 0.5, 0.5], &vis, 0.0, LpSolver::Simplex).unwrap().unwrap()
        };
        assert!((at(0.0) - 1.0).abs() < 1e-12);
        assert!((at(1e-25) - at(0.0)).abs() < 1e-12);
        assert!(
            (optimistic_value_microlp(&[0.0, 0.5, 0.5], &[Visited { w: vec![0.0, 0.5, 0.5], u: 1.0 }], 0.0).unwrap())
                .is_some_and(|v| (v - 1.0).abs() < 1e-9)
        );
    }

    #[test]
    fn optimistic_bound_by_hand() {
        // Visited e1 with u = 1 and e2 with u = 1: V_US(c) = c1 + c2 = 1 on the simplex.
        let vis = vec![Visited { w: vec![1.0, 0.0], u: 1.0 }, Visited { w: vec![0.0, 1.0], u: 1.0 }];
        let o = optimistic_value(&[0.5, 0.5], &vis, 0.0).unwrap().unwrap();
        assert!((o - 1.0).abs() < 1e-9);
        assert!((optimistic_value(&[0.5, 0.5], &vis, 0.1).unwrap().unwrap() - 1.1).abs() < 1e-9);
        // Only e1 visited: the bound in direction (0.5, 0.5) is unbounded.
        assert_eq!(optimistic_value(&[0.5, 0.5], &vis[..1], 0.0).unwrap(), None);
        assert_eq!(optimistic_value(&[1.0, 0.0], &vis[..1], 0.0).unwrap(), Some(1.0));
    }

    /// A walk of 3-objective policies (value vectors and the W rows they were trained on, the
    /// rows drifting every step as W's do): every queue Q it leaves, and every visited set.
    fn walk(steps: usize, max_visited: usize) -> (Vec<Vec<Candidate>>, Vec<Vec<Vec<f64>>>) {
        let mut a = Aols::new(3, 1e-3, 32, false);
        a.max_visited = max_visited;
        let (mut queues, mut visited) = (Vec::new(), Vec::new());
        for t in 0..steps {
            let x = t as f64;
            let v = vec![(x * 0.7).sin() * 10.0 + x, (x * 1.3).cos() * 5.0 - x * 0.5, -(x * 0.4).sin().abs()];
            let rows: Vec<Vec<f64>> = (0..3)
                .map(|i| {
                    let mut r = [0.1 + 0.05 * ((x + i as f64) * 0.9).sin().abs(); 3];
                    r[i] += 0.8;
                    let s: f64 = r.iter().sum();
                    r.iter().map(|y| y / s).collect()
                })
                .collect();
            a.add_policy(v, &rows).unwrap();
            queues.push(a.queue.clone());
            visited.push(a.visited.clone());
        }
        (queues, visited)
    }

    /// The corners' bounds are solved on the worker threads inside a pool: the same Q, bit for
    /// bit, as on one thread, over a walk of 3-objective policies.
    #[test]
    fn aols_gives_the_same_queue_on_one_thread_and_in_a_pool() {
        let serial = walk(12, 0).0;
        let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        let pooled = pool.install(|| walk(12, 0).0);
        assert!(serial.iter().map(|q| q.len()).sum::<usize>() > 12, "the walk should keep corners in Q");
        assert_eq!(serial, pooled);
    }

    /// The corner cache gives the full enumeration's corners bit for bit along walks where S
    /// gains a vector each step and loses some by dominance and by its cap, on one thread and
    /// in a pool; after the first step it solves only the subsets with the new vector.
    #[test]
    fn the_corner_cache_gives_the_full_enumerations_corners_bit_for_bit() {
        let bits =
            |c: &[Vec<f64>]| c.iter().map(|w| w.iter().map(|x| x.to_bits()).collect::<Vec<_>>()).collect::<Vec<_>>();
        let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        for (d, steps, cap) in [(2, 40, 4), (3, 60, 6), (5, 40, 12)] {
            let mut seed = 0x9e37_79b9_7f4a_7c15u64 ^ d as u64;
            let mut uniform = move || {
                seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                (seed >> 11) as f64 / (1u64 << 53) as f64
            };
            let mut a = Aols::new(d, 0.01, cap, false);
            let rows: Vec<Vec<f64>> =
                (0..d).map(|i| (0..d).map(|j| if i == j { 1.0 } else { 0.0 }).collect()).collect();
            let (mut serial, mut pooled) = (CornerCache::default(), CornerCache::default());
            let (mut incremental, mut dominated, mut capped) = (0, 0, 0);
            for step in 0..steps {
                // A front that moves out as training improves, with noise: some new vectors
                // dominate old ones, most extend S until the cap drops the oldest.
                let radius = 10.0 + step as f64 * 0.05 + uniform() + if step % 10 == 9 { 4.0 } else { 0.0 };
                let dir: Vec<f64> = (0..d).map(|_| 0.05 + uniform()).collect();
                let norm = dir.iter().map(|x| x * x).sum::<f64>().sqrt();
                let v: Vec<f64> = dir.iter().map(|x| radius * x / norm - 2.0).collect();
                let before = a.values.len();
                a.add_policy(v, &rows).unwrap();
                if a.values.len() < (before + 1).min(cap) {
                    dominated += 1;
                }
                if before == cap {
                    capped += 1;
                }
                let full = corner_weights(&a.values).unwrap();
                let got = corner_weights_cached(&a.values, &mut serial).unwrap();
                assert_eq!(bits(&got), bits(&full), "d {d} step {step}");
                let got = pool.install(|| corner_weights_cached(&a.values, &mut pooled).unwrap());
                assert_eq!(bits(&got), bits(&full), "d {d} step {step}, in a pool");
                if step > 0 && !serial.last_rebuilt {
                    incremental += 1;
                    let mut fresh = CornerCache::default();
                    corner_weights_cached(&a.values, &mut fresh).unwrap();
                    assert!(serial.last_solved < fresh.last_solved, "d {d} step {step}: solved only the new subsets");
                }
                // The state's own cache gives the queue a fresh state (an empty cache) gives.
                let mut fresh = a.clone();
                fresh.recompute().unwrap();
                assert_eq!(fresh.queue, a.queue, "d {d} step {step}");
            }
            assert!(incremental >= steps * 2 / 3, "d {d}: {incremental} incremental steps of {steps}");
            assert!(dominated > 0 && capped > 0, "d {d}: the walk prunes ({dominated}) and caps ({capped})");
        }
    }

    #[test]
    fn the_corners_of_a_full_s_are_the_same_in_a_pool_bit_for_bit() {
        // 32 mutually undominated vectors on a sphere's positive orthant in 5-D (a late run's
        // S), a fixed pattern instead of a generator.
        let values: Vec<Vec<f64>> = (0..32)
            .map(|i| {
                let x: Vec<f64> = (0..5).map(|j| 0.1 + ((i * 7 + j * 13 + i * j) % 17) as f64).collect();
                let n = x.iter().map(|v| v * v).sum::<f64>().sqrt();
                x.iter().map(|v| 100.0 * v / n).collect()
            })
            .collect();
        let serial = corner_weights(&values).unwrap();
        let pool = rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap();
        let pooled = pool.install(|| corner_weights(&values).unwrap());
        assert!(serial.len() > 50, "{}", serial.len());
        let bits =
            |c: &[Vec<f64>]| c.iter().map(|w| w.iter().map(|x| x.to_bits()).collect::<Vec<_>>()).collect::<Vec<_>>();
        assert_eq!(bits(&serial), bits(&pooled));
    }

    /// `max_visited` bounds the LPs: every optimistic bound has one row per visited weight, and
    /// with the window the count stops growing at the window while the unbounded one grows with
    /// every step; the kept weights are the newest, in order. A window larger than the walk
    /// leaves every queue equal, bit for bit, to the unbounded AOLS's.
    #[test]
    fn the_visited_window_bounds_the_lp_size_and_is_exact_when_larger_than_the_run() {
        let steps = 30;
        let (q_all, v_all) = walk(steps, 0);
        let (q_big, _) = walk(steps, 10_000);
        assert_eq!(q_all, q_big, "a window larger than the run changes nothing");
        let (q_win, v_win) = walk(steps, 9);
        let rows_all: Vec<usize> = v_all.iter().map(Vec::len).collect();
        let rows_win: Vec<usize> = v_win.iter().map(Vec::len).collect();
        assert!(rows_all[steps - 1] > 2 * rows_all[9], "unbounded grows: {rows_all:?}");
        assert!(rows_win.iter().all(|&n| n <= 9), "{rows_win:?}");
        assert!(rows_win[5..].iter().all(|&n| n == 9), "the window fills and stays full: {rows_win:?}");
        for (w, a) in v_win.iter().zip(&v_all) {
            assert_eq!(w[..], a[a.len() - w.len()..], "the newest weights are kept");
        }
        assert_eq!(q_win[..2], q_all[..2], "equal while the window is not full");
        assert_ne!(q_win, q_all, "a full window gives other bounds");
        // States written before the field read as unbounded.
        let mut v = serde_json::to_value(Aols::new(2, 0.0, 8, false)).unwrap();
        v.as_object_mut().unwrap().remove("max_visited");
        assert_eq!(serde_json::from_value::<Aols>(v).unwrap().max_visited, 0);
    }

    #[test]
    fn pinned_extremes_stay_beyond_the_window_and_keep_every_bound_finite() {
        let mut a = Aols::new(3, 1e-3, 32, false);
        (a.max_visited, a.pin_extremes) = (6, true);
        let e: Vec<Vec<f64>> = (0..3).map(|i| (0..3).map(|j| if i == j { 1.0 } else { 0.0 }).collect()).collect();
        a.add_policy(vec![1.0, 0.0, 0.0], &e).unwrap();
        let mut unpinned = a.clone();
        unpinned.pin_extremes = false;
        for t in 0..10 {
            let x = t as f64;
            let rows: Vec<Vec<f64>> = (0..3)
                .map(|i| {
                    let mut r = [0.2 + 0.01 * x; 3];
                    r[i] += 0.3;
                    let s: f64 = r.iter().sum();
                    r.iter().map(|y| y / s).collect()
                })
                .collect();
            let v = vec![(x * 0.7).sin() + x, (x * 1.3).cos() - x * 0.5, 0.3 * x];
            a.add_policy(v.clone(), &rows).unwrap();
            unpinned.add_policy(v, &rows).unwrap();
        }
        assert_eq!(a.visited.len(), 6 + 3, "the window's 6 and the 3 pinned extremes");
        assert_eq!(a.visited[..3], e[..], "the extremes are kept, oldest first");
        assert_eq!(unpinned.visited.len(), 6);
        assert!(!unpinned.visited.iter().any(|w| e.contains(w)), "unpinned, the extremes leave the window");
        assert!(
            a.queue.iter().all(|c| c.delta.is_finite()),
            "every corner is in the cone of the visited: finite Delta"
        );
        assert!(unpinned.queue.iter().any(|c| c.delta.is_infinite()), "without the extremes some bound is infinite");
        // States written before the field do not pin.
        let mut v = serde_json::to_value(&a).unwrap();
        v.as_object_mut().unwrap().remove("pin_extremes");
        assert!(!serde_json::from_value::<Aols>(v).unwrap().pin_extremes);
    }

    #[test]
    fn the_own_weight_rule_picks_the_largest_own_weight_in_the_cell() {
        let mut a = Aols::new(2, 0.0, 32, false);
        a.queue = vec![
            Candidate { w: vec![0.6, 0.4], delta: 5.0, optimistic: Some(6.0) },
            Candidate { w: vec![0.9, 0.1], delta: 1.0, optimistic: Some(2.0) },
            Candidate { w: vec![0.2, 0.8], delta: 3.0, optimistic: Some(4.0) },
        ];
        // Delta_r: the largest Delta / |V_US| over Q, 5 / 6.
        assert!((a.delta_r() - 5.0 / 6.0).abs() < 1e-15, "{}", a.delta_r());
        // PPO_MW's rule: the largest Delta in each cell.
        assert_eq!(a.marginal_weight(0), Some(vec![0.6, 0.4]));
        assert_eq!(a.marginal_weight(1), Some(vec![0.2, 0.8]));
        a.own_weight_rule = true;
        assert_eq!(a.marginal_weight(0), Some(vec![0.9, 0.1]));
        assert_eq!(a.marginal_weight(1), Some(vec![0.2, 0.8]));
        // States written before the field read as PPO_MW's rule.
        let mut v = serde_json::to_value(&a).unwrap();
        v.as_object_mut().unwrap().remove("own_weight_rule");
        assert!(!serde_json::from_value::<Aols>(v).unwrap().own_weight_rule);
    }

    #[test]
    fn the_own_weight_floor_lets_only_candidates_above_it_compete_on_delta() {
        let mut a = Aols::new(3, 0.0, 32, false);
        a.queue = vec![
            Candidate { w: vec![0.5, 0.3, 0.2], delta: 9.0, optimistic: Some(10.0) },
            Candidate { w: vec![0.8, 0.1, 0.1], delta: 2.0, optimistic: Some(3.0) },
            Candidate { w: vec![0.95, 0.05, 0.0], delta: 1.0, optimistic: Some(2.0) },
            Candidate { w: vec![0.7, 0.3, 0.0], delta: 4.0, optimistic: Some(5.0) },
            Candidate { w: vec![0.1, 0.2, 0.7], delta: 3.0, optimistic: Some(4.0) },
        ];
        // Floor 0 is the paper's rule: the largest Delta of the cell, whatever its w_0.
        assert_eq!(a.marginal_weight(0), Some(vec![0.5, 0.3, 0.2]));
        // Floor 0.6: 0.5 is out; of 0.8 (Delta 2), 0.95 (1) and 0.7 (4) the largest Delta.
        a.own_weight_floor = 0.6;
        assert_eq!(a.marginal_weight(0), Some(vec![0.7, 0.3, 0.0]));
        a.own_weight_floor = 0.75;
        assert_eq!(a.marginal_weight(0), Some(vec![0.8, 0.1, 0.1]));
        // Nobody of cell 0 reaches 0.99: the largest own weight; cell 2's only candidate
        // (w_2 = 0.7) is below the floor too and is still taken; cell 1 is empty.
        a.own_weight_floor = 0.99;
        assert_eq!(a.marginal_weight(0), Some(vec![0.95, 0.05, 0.0]));
        assert_eq!(a.marginal_weight(2), Some(vec![0.1, 0.2, 0.7]));
        assert_eq!(a.marginal_weight(1), None);
        // States written before the field read as the paper's rule.
        let mut v = serde_json::to_value(&a).unwrap();
        v.as_object_mut().unwrap().remove("own_weight_floor");
        assert_eq!(serde_json::from_value::<Aols>(v).unwrap().own_weight_floor, 0.0);
    }

    #[test]
    fn aols_walks_the_two_objective_example() {
        let mut a = Aols::new(2, 1e-6, 32, false);
        // Before any policy: the extremes, at priority infinity, one in each cell.
        assert_eq!(a.marginal_weight(0), Some(vec![1.0, 0.0]));
        assert_eq!(a.marginal_weight(1), Some(vec![0.0, 1.0]));
        // A policy trained on e1 reaches (1, 0): e2 stays a candidate (unbounded there).
        a.add_policy(vec![1.0, 0.0], &[vec![1.0, 0.0]]).unwrap();
        assert_eq!(a.marginal_weight(0), None);
        assert_eq!(a.marginal_weight(1), Some(vec![0.0, 1.0]));
        assert!(a.delta_r().is_infinite());
        // One trained on e2 reaches (0, 1): the new corner (0.5, 0.5) has V* = 0.5, V_US = 1.
        a.add_policy(vec![0.0, 1.0], &[vec![0.0, 1.0]]).unwrap();
        assert_eq!(a.queue.len(), 1);
        assert!((a.queue[0].delta - 0.5).abs() < 1e-6);
        let m = a.marginal_weight(0).unwrap();
        assert!((m[0] - 0.5).abs() < 1e-9 && (m[1] - 0.5).abs() < 1e-9);
        assert!((a.delta_r() - 0.5).abs() < 1e-6);
        // A dominated vector changes nothing; the compromise (0.6, 0.6) closes the gap at 0.5
        // down to the two new corners.
        a.add_policy(vec![0.2, 0.2], &[]).unwrap();
        assert_eq!(a.values.len(), 2);
        a.add_policy(vec![0.6, 0.6], &[vec![0.5, 0.5]]).unwrap();
        assert_eq!(a.values.len(), 3);
        assert_eq!(a.queue.len(), 2);
        let mut row = vec![1.0, 0.0];
        update_row(&mut row, &a.marginal_weight(0).unwrap(), 0.5);
        assert!((row.iter().sum::<f64>() - 1.0).abs() < 1e-12 && row[1] > 0.0);
    }

    #[test]
    fn subsets_are_all_enumerated() {
        let mut n = 0;
        for_each_subset(7, 3, &mut |s| {
            assert!(s.windows(2).all(|w| w[0] < w[1]));
            n += 1;
        });
        assert_eq!(n, 35);
        let mut m = 0;
        for_each_subset(3, 3, &mut |_| m += 1);
        assert_eq!(m, 1);
    }

    /// Bad input to every entry point is a typed error, named by what is wrong.
    #[test]
    fn bad_value_sets_and_visited_weights_are_typed_errors() {
        assert_eq!(undominated(&[]), Err(OlsError::Empty));
        assert_eq!(corner_weights(&[vec![]]), Err(OlsError::Dims(0)));
        assert_eq!(corner_weights(&[vec![1.0; 9]]), Err(OlsError::Dims(9)));
        assert_eq!(undominated(&[vec![1.0, 2.0], vec![1.0]]), Err(OlsError::Ragged { index: 1, expected: 2, got: 1 }));
        assert_eq!(undominated(&[vec![1.0, f64::NAN]]), Err(OlsError::NonFinite { what: "values" }));
        let s = vec![vec![1.0, 0.0], vec![0.0, 1.0]];
        let vis = |w: Vec<f64>, u: f64| vec![Visited { w, u }];
        assert_eq!(support(&s, &[], -0.1), Err(OlsError::Eps(-0.1)));
        assert!(matches!(support(&s, &[], f64::INFINITY), Err(OlsError::Eps(_))));
        assert_eq!(support(&s, &vis(vec![0.5, 0.6], 1.0), 0.0), Err(OlsError::NotOnSimplex { index: 0 }));
        assert_eq!(support(&s, &vis(vec![1.5, -0.5], 1.0), 0.0), Err(OlsError::NotOnSimplex { index: 0 }));
        assert_eq!(support(&s, &vis(vec![1.0], 1.0), 0.0), Err(OlsError::NotOnSimplex { index: 0 }));
        assert_eq!(support(&s, &vis(vec![1.0, 0.0], f64::NAN), 0.0), Err(OlsError::NonFinite { what: "visited" }));
        // A weight within 1e-6 of the simplex is on it.
        // A weight within 1e-6 of the simplex is on it. Alone, it leaves the bound at the
        // corner (0.5, 0.5) nearly unbounded, where clarabel gives up: the simplex decides it.
        let near = vis(vec![0.5, 0.5 + 1e-8], 1.0);
        assert!(matches!(optimistic_value(&[0.5, 0.5], &near, 0.0), Err(OlsError::Solver(_))));
        let sup = support(&s, &near, 0.0).unwrap();
        assert_eq!(sup.corners.len(), 3);
        assert!(sup.corners.iter().filter(|c| c.w != [0.5, 0.5]).all(|c| c.optimistic.is_none()), "{sup:?}");
        let mut a = Aols::new(2, 0.0, 8, false);
        assert_eq!(a.add_policy(vec![1.0], &[]), Err(OlsError::NonFinite { what: "policy value vector" }));
        assert_eq!(
            a.add_policy(vec![1.0, f64::INFINITY], &[]),
            Err(OlsError::NonFinite { what: "policy value vector" })
        );
        assert!(a.values.is_empty() && a.visited.is_empty(), "a refused policy changes nothing");
        assert_eq!(OlsError::Dims(9).to_string(), "objective count 9 is outside 1..=8");
    }

    /// `support` on the two-objective example with e1 and e2 visited at u = 1: the corners,
    /// their values, bounds and Delta by hand, Delta_r, and the same as `ccs`'s JSON.
    #[test]
    fn the_support_of_the_two_objective_example_by_hand() {
        let s = vec![vec![1.0, 0.0], vec![0.0, 1.0], vec![0.6, 0.6]];
        let vis = vec![Visited { w: vec![1.0, 0.0], u: 1.0 }, Visited { w: vec![0.0, 1.0], u: 1.0 }];
        let sup = support(&s, &vis, 0.0).unwrap();
        assert_eq!(sup.undominated, vec![0, 1, 2]);
        let mut c = sup.corners.clone();
        c.sort_by(|a, b| a.w[0].partial_cmp(&b.w[0]).unwrap());
        // At (0.4, 0.6): V* = max(0.4, 0.6, 0.6) = 0.6 and V_US = 0.4 + 0.6 = 1, Delta 0.4.
        let want = [([0.0, 1.0], 1.0), ([0.4, 0.6], 0.6), ([0.6, 0.4], 0.6), ([1.0, 0.0], 1.0)];
        assert_eq!(c.len(), 4);
        for (got, (w, value)) in c.iter().zip(want) {
            assert!((got.w[0] - w[0]).abs() < 1e-9 && (got.w[1] - w[1]).abs() < 1e-9, "{got:?}");
            assert!((got.value - value).abs() < 1e-9, "{got:?}");
            let o = got.optimistic.unwrap();
            assert!((o - 1.0).abs() < 1e-7 && (got.delta - (1.0 - value)).abs() < 1e-7, "{got:?}");
        }
        assert!((sup.delta_r() - 0.4).abs() < 1e-7, "{}", sup.delta_r());
        // Only e1 visited: the bound at e2 and at the inner corners is unbounded.
        let open = support(&s, &vis[..1], 0.0).unwrap();
        assert!(open.delta_r().is_infinite());
        assert_eq!(open.corners.iter().filter(|c| c.optimistic.is_none()).count(), 3);
        // Support::delta_r divides by |V_US|: with negative values too.
        let neg = Support {
            undominated: vec![0],
            corners: vec![Corner { w: vec![1.0], value: -3.0, optimistic: Some(-2.0), delta: 1.0 }],
        };
        assert_eq!(neg.delta_r(), 0.5);
        // `mow-train ccs` prints the same support.
        let j = support_json(
            r#"{"values": [[1, 0], [0, 1], [0.6, 0.6]], "visited": [{"w": [1, 0], "u": 1}, {"w": [0, 1], "u": 1}]}"#,
        )
        .unwrap();
        assert_eq!(j["objectives"], 2);
        assert_eq!(j["eps"], 0.0);
        assert_eq!(j["undominated"], serde_json::json!([0, 1, 2]));
        assert_eq!(j["corners"].as_array().unwrap().len(), 4);
        assert!((j["delta_r"].as_f64().unwrap() - 0.4).abs() < 1e-7);
        assert!(j["corners"].as_array().unwrap().iter().all(|c| c["unbounded"] == false));
        let j = support_json(r#"{"values": [[1, 0], [0, 1]]}"#).unwrap();
        assert_eq!(j["delta_r"], serde_json::Value::Null, "unbounded without visited weights");
        assert!(j["corners"].as_array().unwrap().iter().all(|c| c["unbounded"] == true && c["delta"].is_null()));
        assert!(support_json("{").unwrap_err().contains("expected {\"values\""));
        assert_eq!(support_json(r#"{"values": []}"#).unwrap_err(), "no value vectors given");
    }

    /// The bounds by microlp (the simplex's fallback and check) equal clarabel's, at values
    /// other than 1.
    #[test]
    fn microlp_and_clarabel_give_the_same_bounds() {
        let vis = vec![
            Visited { w: vec![1.0, 0.0, 0.0], u: 3.0 },
            Visited { w: vec![0.0, 1.0, 0.0], u: -2.0 },
            Visited { w: vec![0.0, 0.0, 1.0], u: 5.0 },
            Visited { w: vec![0.2, 0.5, 0.3], u: 0.5 },
        ];
        for c in [[0.3, 0.3, 0.4], [0.6, 0.2, 0.2], [0.0, 0.5, 0.5]] {
            let a = optimistic_value(&c, &vis, 0.25).unwrap().unwrap();
            let b = optimistic_value_microlp(&c, &vis, 0.25).unwrap().unwrap();
            let s = optimistic_value_with(&c, &vis, 0.25, LpSolver::Simplex).unwrap().unwrap();
            assert!((a - b).abs() < 1e-6 && (a - s).abs() < 1e-6, "{c:?}: {a} {b} {s}");
            // The chosen solver is the one that runs: clarabel's bits, not the simplex's.
            let chosen = optimistic_value_with(&c, &vis, 0.25, LpSolver::Clarabel).unwrap().unwrap();
            assert_eq!(chosen.to_bits(), a.to_bits(), "{c:?}");
            assert_ne!(a.to_bits(), s.to_bits(), "{c:?}: the two solvers' last digits differ");
            assert!(a.abs() > 0.1 && (a - 1.0).abs() > 0.1, "{c:?}: {a}");
        }
        // Outside the cone of the visited weights: unbounded for all three.
        let e1 = &vis[..1];
        assert_eq!(optimistic_value_microlp(&[0.5, 0.5, 0.0], e1, 0.0).unwrap(), None);
        assert_eq!(optimistic_value_with(&[0.5, 0.5, 0.0], e1, 0.0, LpSolver::Simplex).unwrap(), None);
        assert_eq!(optimistic_value_with(&[0.5, 0.5, 0.0], &[], 0.0, LpSolver::Simplex).unwrap(), None);
        // lp_weights zeroes only entries within TOL of 0.
        let w = lp_weights(&[Visited { w: vec![1e-12, 0.3, 1e-8], u: 0.0 }]);
        assert_eq!(w, vec![vec![0.0, 0.3, 1e-8]]);
    }

    /// Infinite Delta is written as "inf" (JSON has no infinity) and read back; a checkpoint
    /// with another string is refused.
    #[test]
    fn candidates_write_infinite_delta_as_a_string_and_read_it_back() {
        for (delta, text) in [(f64::INFINITY, "\"inf\""), (f64::NEG_INFINITY, "\"-inf\""), (2.5, "2.5")] {
            let c = Candidate { w: vec![0.5, 0.5], delta, optimistic: None };
            let j = serde_json::to_string(&c).unwrap();
            assert!(j.contains(&format!("\"delta\":{text}")), "{j}");
            assert_eq!(serde_json::from_str::<Candidate>(&j).unwrap(), c);
        }
        let bad = r#"{"w": [1.0], "delta": "infinity"}"#;
        assert!(serde_json::from_str::<Candidate>(bad).unwrap_err().to_string().contains("'infinity' is not a number"));
    }

    /// The cache holds nothing of a state's meaning: a clone starts empty, two states with
    /// different caches are equal, and its Debug line counts what it holds.
    #[test]
    fn the_corner_cache_is_not_part_of_a_states_meaning() {
        let mut a = Aols::new(2, 1e-6, 32, false);
        a.add_policy(vec![1.0, 0.0], &[vec![1.0, 0.0]]).unwrap();
        a.add_policy(vec![0.0, 1.0], &[vec![0.0, 1.0]]).unwrap();
        assert_eq!(format!("{:?}", a.corner_cache), "CornerCache { 2 vectors, 5 solved systems }");
        let b = a.clone();
        assert_eq!(format!("{:?}", b.corner_cache), "CornerCache { 0 vectors, 0 solved systems }");
        assert_eq!(a, b, "equal whatever their caches");
        let mut c = b.clone();
        c.recompute().unwrap();
        assert_eq!(c.queue, a.queue);
        assert!(c.corner_cache.last_rebuilt && c.corner_cache.last_solved == 5);
        // Visited weights match within 1e-9.
        assert!(a.is_visited(&[1.0, 1e-10]) && !a.is_visited(&[0.5, 0.5]));
    }

    /// The synthetic history of `bench-train --aols-history`: I rows per update, each a row of
    /// W under the W step from the identity (on the simplex, its own entry largest), S of
    /// mutually undominated vectors of norm `scale`, the same for the same seed.
    #[test]
    fn the_synthetic_history_follows_the_w_step_and_gives_an_undominated_s() {
        let (visited, s) = synthetic_history(3, 4, 0.2, 5, 100.0, 7);
        assert_eq!((visited.len(), s.len()), (12, 5));
        for (t, row) in visited.iter().enumerate() {
            let i = t % 3;
            assert!((row.iter().sum::<f64>() - 1.0).abs() < 1e-12 && row.iter().all(|&x| x > 0.0), "{row:?}");
            assert!(row.iter().all(|&x| x <= row[i]), "row {i} keeps its own entry largest: {row:?}");
        }
        // The first rows are (1 - beta) e_i + beta m_i with m_i in D_i: own entry >= 0.8 + 0.2 / 3.
        for (i, row) in visited[..3].iter().enumerate() {
            assert!(row[i] >= 0.8 + 0.2 / 3.0 - 1e-12 && row[i] < 1.0, "{row:?}");
        }
        // Each row moves by beta from the previous update's.
        for t in 3..12 {
            let step: f64 = visited[t].iter().zip(&visited[t - 3]).map(|(a, b)| (a - b).abs()).sum();
            assert!(step > 0.0 && step <= 2.0 * 0.2 + 1e-12, "{step}");
        }
        for v in &s {
            let n = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            assert!((n - 100.0).abs() < 1e-9 && v.iter().all(|&x| x > 0.0), "{v:?}");
        }
        assert_eq!(undominated(&s).unwrap(), vec![0, 1, 2, 3, 4]);
        assert_eq!(synthetic_history(3, 4, 0.2, 5, 100.0, 7), (visited.clone(), s.clone()));
        assert_ne!(synthetic_history(3, 4, 0.2, 5, 100.0, 8).0, visited);
    }

    /// The W step by hand: `(1 - beta) row + beta m`, renormalised.
    #[test]
    fn update_row_by_hand() {
        let mut row = vec![0.5, 0.3, 0.2];
        update_row(&mut row, &[0.0, 0.0, 1.0], 0.25);
        let want = [0.375, 0.225, 0.4];
        assert!(row.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-15), "{row:?}");
        // Off the simplex by rounding: the sum is put back to 1.
        let mut row = vec![2.0, 2.0];
        update_row(&mut row, &[2.0, 6.0], 0.5);
        assert!((row[0] - 1.0 / 3.0).abs() < 1e-15 && (row[1] - 2.0 / 3.0).abs() < 1e-15, "{row:?}");
    }

    /// Ties within the tolerance go to the first vector, at every scale of the values.
    #[test]
    fn scalarised_max_gives_ties_within_the_tolerance_to_the_first() {
        for big in [1.0, 1e3, 1e6] {
            let s = vec![vec![big, 0.0], vec![big * (1.0 + 1e-11), 0.0], vec![0.0, big]];
            assert_eq!(scalarised_max(&s, &[1.0, 0.0]), (big, 0), "at {big}");
            assert_eq!(scalarised_max(&s, &[0.0, 1.0]), (big, 2), "at {big}");
            let clear = vec![vec![big, 0.0], vec![big * 1.001, 0.0]];
            assert_eq!(scalarised_max(&clear, &[1.0, 0.0]).1, 1, "at {big}");
        }
    }

    /// Objectives whose scales lie eleven orders apart: clarabel gives up on the margin LP of
    /// vector 2, and the retry with each objective in its own units keeps it, as the same
    /// values at 1e3 do (a retry with the differences divided by the largest value, as before,
    /// read them below the solver's tolerance and gave a negative margin). Vectors 1 and 3 win
    /// only by 0.05 and 0.005 in the small objectives, below `undominated`'s threshold of 1e-7
    /// of the largest value at 1e9: they count as ties there, as the threshold intends.
    #[test]
    fn the_undominated_set_survives_objectives_on_very_different_scales() {
        let set = |big: f64| {
            vec![
                vec![1.2 * big, -0.1, -0.2],
                vec![1.0 * big, -0.05, -0.1],
                vec![0.9 * big, -0.01, -0.3],
                vec![1.1 * big, -0.07, -0.15],
            ]
        };
        assert_eq!(undominated(&set(1e3)).unwrap(), vec![0, 1, 2, 3]);
        let m = best_margin(&set(1e9), 2).unwrap();
        assert!(m > 1e-7 * 1.2e9, "{m}");
        assert_eq!(undominated(&set(1e9)).unwrap(), vec![0, 2]);
        // A dominated vector stays out.
        let mut s = set(1e9);
        s.push(vec![0.8e9, -0.2, -0.4]);
        assert_eq!(undominated(&s).unwrap(), vec![0, 2]);
    }

    /// The cache rebuilds wherever it cannot follow S (another objective count, ids near the
    /// faces' range) and follows it through one objective and through duplicates (left in S
    /// when a pruning LP fails): every call gives the full enumeration's corners bit for bit.
    #[test]
    fn the_corner_cache_rebuilds_where_it_cannot_follow_and_follows_the_edge_cases() {
        let bits =
            |c: &[Vec<f64>]| c.iter().map(|w| w.iter().map(|x| x.to_bits()).collect::<Vec<_>>()).collect::<Vec<_>>();
        let check = |cache: &mut CornerCache, values: &[Vec<f64>]| {
            let got = corner_weights_cached(values, cache).unwrap();
            assert_eq!(bits(&got), bits(&corner_weights(values).unwrap()), "{values:?}");
        };
        // Two objectives, then three with the same cache: a rebuild.
        let mut cache = CornerCache::default();
        let two = vec![vec![1.0, 0.0], vec![0.0, 1.0]];
        check(&mut cache, &two);
        let three = vec![vec![1.0, 0.0, 0.0], vec![0.0, 1.0, 0.0], vec![0.0, 0.0, 1.0], vec![0.5, 0.5, 0.5]];
        check(&mut cache, &three[..3]);
        assert!(cache.last_rebuilt);
        check(&mut cache, &three);
        assert!(!cache.last_rebuilt, "one new vector: incremental");
        // Ids about to reach the faces' range: a rebuild, which starts the ids again.
        cache.next_id = FACE - 1_000_000;
        check(&mut cache, &[three.clone(), vec![vec![0.6, 0.6, 0.1]]].concat());
        assert!(cache.last_rebuilt && cache.next_id == 5);
        // One objective: the new vector's subsets hold no face beside it.
        let mut one = CornerCache::default();
        check(&mut one, &[vec![1.0]]);
        check(&mut one, &[vec![1.0], vec![2.0]]);
        assert!(!one.last_rebuilt);
        check(&mut one, &[vec![2.0], vec![3.0]]);
        // Duplicates: each copy is matched to its own known vector.
        let mut dup = CornerCache::default();
        let a = vec![vec![1.0, 0.0], vec![1.0, 0.0], vec![0.0, 1.0]];
        check(&mut dup, &a[..2]);
        check(&mut dup, &a);
        assert!(!dup.last_rebuilt);
        check(&mut dup, &[a.clone(), vec![vec![0.6, 0.6]]].concat());
        assert!(!dup.last_rebuilt);
    }

    /// A vertex where more planes meet than the objective count: (0.5, 0.5) only ties with the
    /// extremes, so three planes meet at the corner (0.5, 0.5) and several subsets solve to
    /// it. It is kept once (the rounding of one subset's solution must not put a plane above
    /// it, at any scale), and corners on a face have their entry snapped to exactly 0.
    #[test]
    fn a_corner_where_more_planes_meet_is_kept_once_at_every_scale() {
        for big in [1.0, 1e5, 1e8] {
            let s = vec![vec![big, 0.0], vec![0.0, big], vec![0.5 * big, 0.5 * big]];
            let mut c = corner_weights(&s).unwrap();
            c.sort_by(|a, b| a[0].partial_cmp(&b[0]).unwrap());
            assert_eq!(c.len(), 3, "at {big}: {c:?}");
            assert_eq!((c[0][0], c[2][1]), (0.0, 0.0), "at {big}: {c:?}");
            assert!((c[1][0] - 0.5).abs() < 1e-12, "at {big}: {c:?}");
            let t = vec![vec![big, 0.0, 0.0], vec![0.0, big, 0.0], vec![0.0, 0.0, big], vec![big / 3.0; 3]];
            let c = corner_weights(&t).unwrap();
            // The centre, where all four planes meet, the edges' midpoints and the vertices.
            assert_eq!(c.len(), 7, "at {big}: {c:?}");
            assert!(c.iter().flatten().all(|&x| x == 0.0 || x > 1e-6), "at {big}: {c:?}");
        }
    }

    /// A bound clarabel gives up on (a visited weight just off the simplex, alone) is counted
    /// in `lp_failures` and its corner left out of Q; the step goes on.
    #[test]
    fn a_bound_the_solver_gives_up_on_is_counted_and_left_out() {
        let mut a = Aols::new(2, 0.0, 8, false);
        a.add_policy(vec![1.0, 0.0], &[vec![0.5, 0.5 + 1e-8]]).unwrap();
        assert_eq!(a.lp_failures, 0);
        // S = {e1, e2}: the corner (0.5, 0.5) is 1e-8 from the visited weight, not on it.
        a.add_policy(vec![0.0, 1.0], &[]).unwrap();
        assert_eq!(a.lp_failures, 1);
        assert!(a.queue.iter().all(|c| c.w != [0.5, 0.5]), "{:?}", a.queue);
        a.add_policy(vec![0.2, 0.2], &[]).unwrap();
        assert_eq!(a.lp_failures, 2, "counted again at the next step");
    }
}
