//! Times the parts of one AOLS recompute on the AOLS state of a PPO_MW checkpoint (S, the
//! visited weights, eps), one thread:
//! `cargo run --release -p mow-train --example aols_time -- RUN/checkpoint.json`.
//! Late in a 1M-step Humanoid run the optimistic bounds dominate (one LP per corner with one
//! constraint per visited weight; docs/RESULTS.md, "Training speed").
//!
//! `aols_time CHECKPOINT --sizes 250,500,1000 [--window 50]` instead times one AOLS step with
//! the checkpoint's S and Q against the size of its history: for each size, the newest that
//! many visited weights (older ones from `ols::synthetic_history` when the checkpoint has fewer),
//! unbounded and with a window of `--window` updates, by each LP solver (clarabel, the simplex),
//! and whether both give the same Q (docs/RESULTS.md, "Bounded AOLS").
//!
//! `aols_time CHECKPOINT --check` solves every corner's bound by the simplex, by microlp on the
//! same LP and by clarabel, and prints how far they differ (with `--sizes N`, on a history of N
//! visited weights built as below).
use mow_train::algo::ols::{self, Aols, LpSolver, Visited};
use std::time::Instant;

fn main() {
    let Some(path) = std::env::args().nth(1) else {
        eprintln!("usage: aols_time CHECKPOINT.json");
        std::process::exit(2);
    };
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        eprintln!("{path}: {e}");
        std::process::exit(1)
    });
    let ck: serde_json::Value = serde_json::from_str(&text).expect("checkpoint JSON");
    let aols: Aols = serde_json::from_value(ck["aols"].clone()).expect("a checkpoint of ppo-mw or ppo-ccs");
    let args: Vec<String> = std::env::args().collect();
    let flag = |name: &str| args.iter().position(|a| a == name).and_then(|i| args.get(i + 1)).cloned();
    if args.iter().any(|a| a == "--check") {
        // With --sizes N: on the newest N visited weights (older ones synthetic, as below).
        let mut a = aols.clone();
        if let Some(n) = flag("--sizes").and_then(|x| x.split(',').next().and_then(|n| n.parse::<usize>().ok())) {
            let missing = n.saturating_sub(a.visited.len());
            let (mut all, _) = ols::synthetic_history(a.objectives, missing.div_ceil(a.objectives), 0.2, 0, 1.0, 7);
            all.extend(a.visited.iter().cloned());
            a.visited = all[all.len() - n.min(all.len())..].to_vec();
        }
        check_solvers(&a);
        return;
    }
    if let Some(sizes) = flag("--sizes") {
        let sizes: Vec<usize> = sizes.split(',').map(|x| x.parse().expect("--sizes: integers")).collect();
        let window: usize = flag("--window").map_or(50, |x| x.parse().expect("--window: an integer"));
        by_history_size(&ck, &aols, &sizes, window);
        return;
    }
    println!("|S| {}, visited weights {}, Q {}", aols.values.len(), aols.visited.len(), aols.queue.len());
    let t = Instant::now();
    let corners = ols::corner_weights(&aols.values).expect("corners");
    println!("corner_weights: {} corners in {:.3} s", corners.len(), t.elapsed().as_secs_f64());
    let visited: Vec<Visited> =
        aols.visited.iter().map(|w| Visited { w: w.clone(), u: ols::scalarised_max(&aols.values, w).0 }).collect();
    let t = Instant::now();
    let bounded =
        corners.iter().filter(|w| matches!(ols::optimistic_value(w, &visited, aols.eps), Ok(Some(_)))).count();
    println!("optimistic_value x {} (clarabel): {:.3} s ({bounded} bounded)", corners.len(), t.elapsed().as_secs_f64());
    let t = Instant::now();
    let bounded = corners
        .iter()
        .filter(|w| matches!(ols::optimistic_value_with(w, &visited, aols.eps, LpSolver::Simplex), Ok(Some(_))))
        .count();
    println!("optimistic_value x {} (simplex): {:.3} s ({bounded} bounded)", corners.len(), t.elapsed().as_secs_f64());
    let t = Instant::now();
    let u = ols::undominated(&aols.values).expect("undominated");
    println!("undominated: {} of {} in {:.3} s", u.len(), aols.values.len(), t.elapsed().as_secs_f64());
    // One whole AOLS step (S's last vector again, W's rows as the weights trained on), on
    // this thread and then inside a pool of two workers (as training runs it): the same Q.
    let k = aols.objectives;
    let w: Vec<f64> = serde_json::from_value(ck["w"].clone()).expect("W");
    let rows: Vec<Vec<f64>> = w.chunks(k).map(|r| r.to_vec()).collect();
    let v = aols.values.last().expect("S is not empty").clone();
    let step = || {
        let mut a = aols.clone();
        let t = Instant::now();
        a.add_policy(v.clone(), &rows).expect("AOLS step");
        (t.elapsed().as_secs_f64(), a.queue)
    };
    let (t1, q1) = step();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().expect("pool");
    let (t2, q2) = pool.install(step);
    println!("add_policy: {t1:.3} s on one thread, {t2:.3} s on two; the same Q: {}", q1 == q2);
    // The step after it, as training takes it: the corner cache is warm (built by the step
    // before) and S gains one new vector (the last one 0.1% better, so it also drops the old
    // one), so only the subsets with the new vector are solved. Against a state with an empty
    // cache (a clone), the same Q.
    let better: Vec<f64> = v.iter().map(|x| x + 1e-3 * x.abs()).collect();
    let warm = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool");
        pool.install(|| {
            let mut a = aols.clone();
            a.add_policy(v.clone(), &rows).expect("AOLS step");
            let mut cold = a.clone();
            let t = Instant::now();
            a.add_policy(better.clone(), &rows).expect("AOLS step");
            let warm_s = t.elapsed().as_secs_f64();
            let t = Instant::now();
            cold.add_policy(better.clone(), &rows).expect("AOLS step");
            let cold_s = t.elapsed().as_secs_f64();
            (warm_s, cold_s, a.corner_cache.last_solved, cold.corner_cache.last_solved, a.queue == cold.queue)
        })
    };
    for threads in [1, 2] {
        let (w, c, ws, cs, same) = warm(threads);
        println!(
            "next step, {threads} thread(s): {w:.3} s with the warm corner cache ({ws} systems solved), {c:.3} s rebuilding it ({cs}); the same Q: {same}"
        );
    }
}

/// One AOLS step (S's last vector again, W's rows as the weights trained on) on the checkpoint's
/// S with the newest `n` visited weights, for each `n`, unbounded and bounded; median of 5.
fn by_history_size(ck: &serde_json::Value, aols: &Aols, sizes: &[usize], window: usize) {
    let k = aols.objectives;
    let w: Vec<f64> = serde_json::from_value(ck["w"].clone()).expect("W");
    let rows: Vec<Vec<f64>> = w.chunks(k).map(|r| r.to_vec()).collect();
    let v = aols.values.last().expect("S is not empty").clone();
    let most = sizes.iter().copied().max().unwrap_or(0);
    // Older history than the checkpoint has: a synthetic walk of W's rows, put before it.
    let missing = most.saturating_sub(aols.visited.len());
    let (mut all, _) = ols::synthetic_history(k, missing.div_ceil(k), 0.2, 0, 1.0, 7);
    all.extend(aols.visited.iter().cloned());
    println!(
        "|S| {}, checkpoint visited {}, window {window} updates ({} weights)",
        aols.values.len(),
        aols.visited.len(),
        window * k
    );
    println!(
        "| visited weights | of them synthetic | Q unbounded | unbounded s (clarabel) | unbounded s (simplex) | Q bounded | bounded s (clarabel) | bounded s (simplex) | bounded LP rows | same Q | pinned s (simplex) | pinned LP rows | finite bounds in Q: bounded, pinned |"
    );
    println!("|---:|---:|---:|---:|---:|---:|---:|---:|---:|:---:|---:|---:|---:|");
    for &n in sizes {
        let mut base = aols.clone();
        base.visited = all[all.len() - n.min(all.len())..].to_vec();
        // Pinned: the extreme weights, visited first by every run, kept beyond the window.
        let extremes: Vec<Vec<f64>> =
            (0..k).map(|i| (0..k).map(|j| if i == j { 1.0 } else { 0.0 }).collect()).collect();
        let time_with = |max_visited: usize, solver: LpSolver, pin: bool| {
            let mut ts = Vec::new();
            let mut last = base.clone();
            for _ in 0..5 {
                let mut a = base.clone();
                (a.max_visited, a.solver, a.pin_extremes) = (max_visited, solver, pin);
                if pin {
                    a.visited.retain(|w| !extremes.contains(w));
                    a.visited.splice(0..0, extremes.iter().cloned());
                }
                let t = Instant::now();
                a.add_policy(v.clone(), &rows).expect("AOLS step");
                ts.push(t.elapsed().as_secs_f64());
                last = a;
            }
            ts.sort_by(f64::total_cmp);
            (ts[2], last)
        };
        let time = |max_visited: usize, solver: LpSolver| time_with(max_visited, solver, false);
        let (tu, u) = time(0, LpSolver::Clarabel);
        let (tus, us) = time(0, LpSolver::Simplex);
        let (tb, b) = time(window * k, LpSolver::Clarabel);
        let (tbs, bs) = time(window * k, LpSolver::Simplex);
        let (tps, ps) = time_with(window * k, LpSolver::Simplex, true);
        // The same candidates (weights) in Q, and each Delta within 1e-6 relative.
        let same = |x: &Aols, y: &Aols| {
            x.queue.len() == y.queue.len()
                && x.queue.iter().zip(&y.queue).all(|(p, q)| {
                    p.w == q.w && (p.delta == q.delta || (p.delta - q.delta).abs() <= 1e-6 * p.delta.abs().max(1.0))
                })
        };
        println!(
            "| {n} | {} | {} | {tu:.4} | {tus:.4} | {} | {tb:.4} | {tbs:.4} | {} | {} | {tps:.4} | {} | {}, {} of {} |",
            n.saturating_sub(aols.visited.len()),
            u.queue.len(),
            b.queue.len(),
            b.visited.len(),
            if same(&u, &us) && same(&b, &bs) { "yes" } else { "no" },
            ps.visited.len(),
            bs.queue.iter().filter(|c| c.delta.is_finite()).count(),
            ps.queue.iter().filter(|c| c.delta.is_finite()).count(),
            ps.queue.len()
        );
    }
}

/// `--check`: every corner's optimistic bound by the simplex, by microlp on the same LP, and by
/// clarabel on the raw weights; the largest relative differences and the outcomes that differ.
fn check_solvers(aols: &Aols) {
    let corners = ols::corner_weights(&aols.values).expect("corners");
    let visited: Vec<Visited> =
        aols.visited.iter().map(|w| Visited { w: w.clone(), u: ols::scalarised_max(&aols.values, w).0 }).collect();
    let cleaned: Vec<Visited> =
        ols::lp_weights(&visited).into_iter().zip(&visited).map(|(w, v)| Visited { w, u: v.u }).collect();
    let mut clean_clar = (0.0f64, 0usize);
    let rel = |a: f64, b: f64| (a - b).abs() / a.abs().max(b.abs()).max(1.0);
    let (mut micro, mut clar) = ((0.0f64, 0usize, 0usize), (0.0f64, 0usize, 0usize));
    let mut bounded = 0;
    for w in &corners {
        let s = ols::optimistic_value_with(w, &visited, aols.eps, LpSolver::Simplex);
        let m = ols::optimistic_value_microlp(w, &visited, aols.eps);
        let c = ols::optimistic_value(w, &visited, aols.eps);
        match (&s, &m) {
            (Ok(Some(a)), Ok(Some(b))) => micro.0 = micro.0.max(rel(*a, *b)),
            (Ok(None), Ok(None)) => {}
            (_, Err(_)) => micro.2 += 1,
            _ => micro.1 += 1,
        }
        match (&s, &c) {
            (Ok(Some(a)), Ok(Some(b))) => {
                clar.0 = clar.0.max(rel(*a, *b));
                clar.2 += (rel(*a, *b) > 0.01) as usize;
            }
            (Ok(None), Ok(None)) => {}
            _ => clar.1 += 1,
        }
        match (&s, ols::optimistic_value(w, &cleaned, aols.eps)) {
            (Ok(Some(a)), Ok(Some(b))) => clean_clar.0 = clean_clar.0.max(rel(*a, b)),
            (Ok(None), Ok(None)) => {}
            _ => clean_clar.1 += 1,
        }
        bounded += matches!(s, Ok(Some(_))) as usize;
    }
    println!(
        "|S| {}, visited {}, corners {} ({bounded} bounded by the simplex); simplex vs microlp: max rel diff {:.1e}, other outcome {}, microlp failed {}; simplex vs clarabel (raw weights): max rel diff {:.1e}, more than 1% apart {}, other outcome {}; simplex vs clarabel (the simplex's weights): max rel diff {:.1e}, other outcome {}",
        aols.values.len(),
        visited.len(),
        corners.len(),
        micro.0,
        micro.1,
        micro.2,
        clar.0,
        clar.2,
        clar.1,
        clean_clar.0,
        clean_clar.1
    );
}
