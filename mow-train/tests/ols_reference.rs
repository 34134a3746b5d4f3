//! Linear support against independent checks: dense sampling of the simplex for V*_S and the
//! undominated set, an LP over the epigraph with random objectives for the corner weights (its
//! optimal vertices must be exactly the corners), and brute-force vertex enumeration of the
//! optimistic polyhedron (with a cone-membership test for unboundedness) for V_US. Random and
//! degenerate value sets, I = 2..=5.

use microlp::{ComparisonOp, OptimizationDirection, Problem};
use mow_train::algo::ols::{
    LpSolver, Visited, corner_weights, dot, optimistic_value_with, scalarised_max, support, undominated,
};
use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng, rngs::StdRng};

fn simplex_point(rng: &mut StdRng, d: usize) -> Vec<f64> {
    let e: Vec<f64> = (0..d).map(|_| -rng.random_range(1e-12f64..1.0).ln()).collect();
    let s: f64 = e.iter().sum();
    e.into_iter().map(|x| x / s).collect()
}

fn random_set(rng: &mut StdRng, d: usize, n: usize) -> Vec<Vec<f64>> {
    (0..n).map(|_| (0..d).map(|_| rng.random_range(-1.0..1.0)).collect()).collect()
}

/// The vertex of the epigraph of V*_S minimising `y + dir.w` (an LP solved by microlp).
fn lp_vertex(values: &[Vec<f64>], dir: &[f64]) -> Vec<f64> {
    let d = dir.len();
    let mut p = Problem::new(OptimizationDirection::Minimize);
    let w: Vec<_> = dir.iter().map(|&c| p.add_var(c, (0.0, 1.0))).collect();
    let y = p.add_var(1.0, (f64::NEG_INFINITY, f64::INFINITY));
    p.add_constraint(w.iter().map(|&x| (x, 1.0)).collect::<Vec<_>>(), ComparisonOp::Eq, 1.0);
    for v in values {
        let mut row: Vec<_> = (0..d).map(|i| (w[i], v[i])).collect();
        row.push((y, -1.0));
        p.add_constraint(row, ComparisonOp::Le, 0.0);
    }
    let sol = p.solve().unwrap().into_solution().unwrap();
    w.iter().map(|&x| sol[x]).collect()
}

/// V_US by LP duality, enumerated by brute force: `V_US(c) = min sum_j lambda_j (u_j + eps)`
/// over `lambda >= 0` with `sum_j lambda_j w_j = c`; the minimum is attained at a basic
/// solution, supported on at most I linearly independent visited weights, so trying every
/// subset of at most I of them finds it. No feasible lambda means `c` is outside the cone of the
/// visited weights, and then the primal is unbounded (`None`).
///
/// For every direction of `cs` at once: each subset's decomposition serves them all (the
/// subsets are most of the suite's time at I = 5 with 30 visited weights).
fn brute_optimistic_all(cs: &[Vec<f64>], visited: &[Visited], eps: f64) -> Vec<Option<f64>> {
    let d = cs.first().map_or(0, |c| c.len());
    let m = visited.len();
    let rhs: Vec<DVector<f64>> = cs.iter().map(|c| DVector::from_column_slice(c)).collect();
    let mut best: Vec<Option<f64>> = vec![None; cs.len()];
    for k in 1..=d.min(m) {
        subsets(m, k, &mut |s| {
            let a = DMatrix::from_fn(d, k, |i, j| visited[s[j]].w[i]);
            let svd = a.clone().svd(true, true);
            if svd.singular_values.min() < 1e-10 {
                return; // dependent columns: a smaller subset covers it
            }
            for (b, best) in rhs.iter().zip(best.iter_mut()) {
                let Ok(lam) = svd.solve(b, 1e-12) else { continue };
                if (&a * &lam - b).norm() < 1e-9 && lam.iter().all(|&l| l >= -1e-12) {
                    let val: f64 = lam.iter().zip(s).map(|(l, &j)| l * (visited[j].u + eps)).sum();
                    *best = Some(best.map_or(val, |b: f64| b.min(val)));
                }
            }
        });
    }
    best
}

fn subsets(n: usize, k: usize, f: &mut impl FnMut(&[usize])) {
    fn rec(start: usize, n: usize, k: usize, cur: &mut Vec<usize>, f: &mut impl FnMut(&[usize])) {
        if cur.len() == k {
            f(cur);
            return;
        }
        for i in start..n {
            cur.push(i);
            rec(i + 1, n, k, cur, f);
            cur.pop();
        }
    }
    rec(0, n, k, &mut Vec::new(), f);
}

fn check_set(values: &[Vec<f64>], rng: &mut StdRng, label: &str) {
    let d = values[0].len();
    let und = undominated(values).unwrap();
    let u: Vec<Vec<f64>> = und.iter().map(|&i| values[i].clone()).collect();
    // 1. Dense sampling: whoever is strictly best somewhere is undominated (identical vectors
    //    count as one).
    let mut distinct: Vec<Vec<f64>> = Vec::new();
    for v in values {
        if !distinct.contains(v) {
            distinct.push(v.clone());
        }
    }
    for _ in 0..3_000 {
        let w = simplex_point(rng, d);
        let mut s: Vec<(f64, usize)> = distinct.iter().enumerate().map(|(i, v)| (dot(&w, v), i)).collect();
        s.sort_by(|a, b| b.0.partial_cmp(&a.0).unwrap());
        let (v_star, _) = scalarised_max(&u, &w);
        assert!((v_star - s[0].0).abs() < 1e-12, "{label}: V*_S over the undominated set equals V*_S over S");
        if s.len() == 1 || s[0].0 - s[1].0 > 1e-7 {
            assert!(
                u.contains(&distinct[s[0].1]),
                "{label}: {:?} is strictly best at {w:?} but was pruned",
                distinct[s[0].1]
            );
        }
    }
    // 2. Corner weights = the vertices an LP finds for random objectives.
    let corners = corner_weights(&u).unwrap();
    let mut found: Vec<Vec<f64>> = Vec::new();
    for _ in 0..300 {
        let dir: Vec<f64> = (0..d).map(|_| rng.random_range(-3.0..3.0)).collect();
        let w = lp_vertex(&u, &dir);
        assert!(
            corners.iter().any(|c| c.iter().zip(&w).all(|(a, b)| (a - b).abs() < 1e-6)),
            "{label}: the LP found vertex {w:?}, not among the corners {corners:?}"
        );
        if !found.iter().any(|f| f.iter().zip(&w).all(|(a, b)| (a - b).abs() < 1e-6)) {
            found.push(w);
        }
    }
    assert!(found.len() >= d, "{label}: the LP found at least the extreme corners");
    // Every corner is a vertex by definition: on the simplex, on the upper surface, and with
    // I + 1 linearly independent active constraints (sum w = 1, the planes y = w.v that are
    // tight, the faces w_i = 0).
    for c in &corners {
        assert!(c.iter().all(|&x| x >= 0.0) && (c.iter().sum::<f64>() - 1.0).abs() < 1e-9);
        let y = scalarised_max(&u, c).0;
        let mut rows: Vec<Vec<f64>> = vec![[vec![1.0; d], vec![0.0]].concat()];
        for v in &u {
            if (dot(c, v) - y).abs() < 1e-9 {
                rows.push([v.clone(), vec![-1.0]].concat());
            }
        }
        for i in 0..d {
            if c[i].abs() < 1e-12 {
                let mut r = vec![0.0; d + 1];
                r[i] = 1.0;
                rows.push(r);
            }
        }
        let a = DMatrix::from_fn(rows.len(), d + 1, |r, j| rows[r][j]);
        assert_eq!(a.rank(1e-9), d + 1, "{label}: corner {c:?} is not a vertex");
    }
    for e in 0..d {
        assert!(corners.iter().any(|c| (c[e] - 1.0).abs() < 1e-12), "{label}: e_{e} is a corner");
    }
    // Every undominated vector owns a full-dimensional cell: at the centroid of the corners
    // where it is best, it beats every other vector strictly.
    for v in &u {
        let own: Vec<&Vec<f64>> =
            corners.iter().filter(|c| (dot(c, v) - scalarised_max(&u, c).0).abs() < 1e-9).collect();
        assert!(own.len() >= d, "{label}: {v:?} is best at only {} corners", own.len());
        let centre: Vec<f64> = (0..d).map(|i| own.iter().map(|c| c[i]).sum::<f64>() / own.len() as f64).collect();
        let others = u.iter().filter(|o| *o != v).map(|o| dot(&centre, o)).fold(f64::NEG_INFINITY, f64::max);
        assert!(dot(&centre, v) > others + 1e-12, "{label}: {v:?} does not win at the centre of its cell");
    }
    // 3. V_US against brute force, for visited weights drawn from the corners, values from S.
    for eps in [0.0, 0.05] {
        let k = rng.random_range(0..=corners.len());
        let visited: Vec<Visited> =
            corners.iter().take(k).map(|w| Visited { w: w.clone(), u: scalarised_max(&u, w).0 }).collect();
        let sup = support(values, &visited, eps).unwrap();
        assert_eq!(sup.undominated, und);
        // The corners and a random non-corner direction; brute force once for all of them.
        let directions: Vec<Vec<f64>> =
            sup.corners.iter().map(|c| c.w.clone()).chain([simplex_point(rng, d)]).collect();
        let wants = brute_optimistic_all(&directions, &visited, eps);
        for (c, &want) in sup.corners.iter().zip(&wants) {
            match (c.optimistic, want) {
                (None, None) => assert!(c.delta.is_infinite()),
                (Some(g), Some(w)) => {
                    assert!((g - w).abs() < 1e-6, "{label}: V_US({:?}) = {g}, brute force {w}", c.w);
                    assert!((c.delta - (g - c.value)).abs() < 1e-12);
                    assert!(c.delta >= -1e-6, "an optimistic bound over visited values is never below V*_S");
                }
                (g, w) => panic!("{label}: V_US({:?}): LP {g:?}, brute force {w:?}", c.w),
            }
        }
        // Every direction with both solvers.
        for (c, &want) in directions.iter().zip(&wants) {
            for solver in [LpSolver::Clarabel, LpSolver::Simplex] {
                match (optimistic_value_with(c, &visited, eps, solver).unwrap(), want) {
                    (None, None) => {}
                    (Some(g), Some(w)) => {
                        assert!((g - w).abs() < 1e-6, "{label} {solver:?}: V_US({c:?}) = {g}, brute force {w}")
                    }
                    other => panic!("{label} {solver:?}: V_US({c:?}): {other:?}"),
                }
            }
        }
    }
}

/// The simplex on the LPs of a long run: up to 300 visited weights (random points and the
/// simplex's faces, some repeated), values of HumanoidStandup's scale (1e5) and Humanoid's
/// (1e3), bounds at corners that lie on faces (degenerate) and inside, with and without the
/// extreme weights among the visited. Up to 20 visited weights
/// the brute force is the reference; above, clarabel. (At 1e5 clarabel reports some unbounded
/// bounds as finite, e.g. one visited weight and a corner outside its ray: the brute force
/// and the simplex say unbounded; those cases are counted and printed.)
#[test]
fn the_simplex_agrees_with_brute_force_and_clarabel_on_large_and_degenerate_bounds() {
    let mut rng = StdRng::seed_from_u64(21);
    let (mut bounded, mut unbounded, mut clarabel_wrong) = (0, 0, 0);
    for case in 0..60 {
        let d = [2, 3, 5][case % 3];
        let scale = [1.0, 1e3, 1e5][case / 3 % 3];
        let m = [1, 4, 20, 100, 300][case / 9 % 5];
        let values: Vec<Vec<f64>> =
            random_set(&mut rng, d, 12).into_iter().map(|v| v.iter().map(|x| x * scale).collect()).collect();
        // In two cases of three the extreme weights are visited, as AOLS visits them first (the
        // cone of the visited weights is then the whole simplex and every bound is finite).
        let mut ws: Vec<Vec<f64>> = Vec::new();
        if case % 3 != 0 && m >= d {
            ws.extend((0..d).map(|i| (0..d).map(|j| if i == j { 1.0 } else { 0.0 }).collect()));
        }
        while ws.len() < m {
            let mut w = simplex_point(&mut rng, d);
            // A third of the weights on a face of the simplex (some entries exactly 0).
            if rng.random_bool(1.0 / 3.0) {
                let zero = rng.random_range(0..d);
                w[zero] = 0.0;
                let s: f64 = w.iter().sum();
                w.iter_mut().for_each(|x| *x /= s);
            }
            if rng.random_bool(0.1) && !ws.is_empty() {
                w = ws[rng.random_range(0..ws.len())].clone();
            }
            ws.push(w);
        }
        let visited: Vec<Visited> =
            ws.iter().map(|w| Visited { w: w.clone(), u: scalarised_max(&values, w).0 }).collect();
        let eps = 1e-3 * scale;
        let mut directions = corner_weights(&values).unwrap();
        directions.push(simplex_point(&mut rng, d));
        let brute = if m <= 20 { brute_optimistic_all(&directions, &visited, eps) } else { Vec::new() };
        for (n, c) in directions.iter().enumerate() {
            let got = optimistic_value_with(c, &visited, eps, LpSolver::Simplex).unwrap();
            let clarabel = optimistic_value_with(c, &visited, eps, LpSolver::Clarabel).unwrap();
            let want = if m <= 20 { brute[n] } else { clarabel };
            match (got, want) {
                (Some(g), Some(w)) => {
                    bounded += 1;
                    assert!(
                        (g - w).abs() <= 1e-7 * w.abs().max(scale),
                        "case {case}: V_US({c:?}) = {g}, reference {w}"
                    );
                }
                (None, None) => unbounded += 1,
                other => panic!("case {case} (I={d}, m={m}): V_US({c:?}): simplex vs reference {other:?}"),
            }
            if clarabel.is_some() != got.is_some() {
                clarabel_wrong += 1;
                println!(
                    "case {case} (I={d}, m={m}, scale {scale}): clarabel {clarabel:?}, simplex and brute force {got:?}"
                );
            }
        }
    }
    println!("{bounded} bounded, {unbounded} unbounded, clarabel wrong on {clarabel_wrong}");
    assert!(bounded > 500 && unbounded > 10, "both outcomes exercised: {bounded} bounded, {unbounded} unbounded");
}

#[test]
fn random_value_sets_agree_with_independent_checks() {
    let mut rng = StdRng::seed_from_u64(2026);
    for d in 2..=5 {
        for n in [1, 2, 3, 5, 8] {
            let set = random_set(&mut rng, d, n);
            check_set(&set, &mut rng, &format!("I={d} |S|={n}"));
        }
    }
}

#[test]
fn degenerate_value_sets_agree_with_independent_checks() {
    let mut rng = StdRng::seed_from_u64(7);
    let cases: Vec<(&str, Vec<Vec<f64>>)> = vec![
        ("single vector, I=2", vec![vec![0.3, -0.2]]),
        ("single vector, I=5", vec![vec![0.1, 0.2, 0.3, 0.4, 0.5]]),
        ("duplicates", vec![vec![1.0, 0.0], vec![0.0, 1.0], vec![1.0, 0.0], vec![0.0, 1.0]]),
        (
            "a dominated vector",
            vec![vec![1.0, 0.0, 0.0], vec![0.0, 1.0, 0.0], vec![0.0, 0.0, 1.0], vec![0.2, 0.2, 0.2]],
        ),
        ("ties at one weight", vec![vec![1.0, 0.0], vec![0.0, 1.0], vec![0.5, 0.5]]),
        ("one vector dominates all", vec![vec![2.0, 2.0, 2.0], vec![1.0, 0.0, 1.0], vec![0.0, 1.0, 1.5]]),
        (
            "I=5 identity plus a compromise",
            (0..5).map(|i| (0..5).map(|j| if i == j { 1.0 } else { 0.0 }).collect()).chain([vec![0.3; 5]]).collect(),
        ),
    ];
    for (label, set) in cases {
        check_set(&set, &mut rng, label);
    }
    // Expected sizes, by hand.
    assert_eq!(undominated(&[vec![1.0, 0.0], vec![0.0, 1.0], vec![1.0, 0.0]]).unwrap(), vec![0, 1]);
    assert_eq!(undominated(&[vec![2.0, 2.0, 2.0], vec![1.0, 0.0, 1.0]]).unwrap(), vec![0]);
    assert_eq!(corner_weights(&[vec![0.3, -0.2]]).unwrap().len(), 2);
    let five: Vec<Vec<f64>> = (0..5).map(|i| (0..5).map(|j| if i == j { 1.0 } else { 0.0 }).collect()).collect();
    // The identity's V*_S = max_i w_i has its 5 extremes and one corner per subset of 2..=5
    // objectives (the equal-weight points): 5 + 10 + 10 + 5 + 1 = 31.
    assert_eq!(corner_weights(&five).unwrap().len(), 31);
}
