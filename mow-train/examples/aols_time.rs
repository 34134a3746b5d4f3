//! Times the parts of one AOLS recompute on the AOLS state of a PPO_MW checkpoint (S, the
//! visited weights, eps), one thread:
//! `cargo run --release -p mow-train --example aols_time -- RUN/checkpoint.json`.
//! Late in a 1M-step Humanoid run the optimistic bounds dominate (one LP per corner with one
//! constraint per visited weight; docs/RESULTS.md, "Training speed").
use mow_train::algo::ols::{self, Aols, Visited};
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
    println!("|S| {}, visited weights {}, Q {}", aols.values.len(), aols.visited.len(), aols.queue.len());
    let t = Instant::now();
    let corners = ols::corner_weights(&aols.values).expect("corners");
    println!("corner_weights: {} corners in {:.3} s", corners.len(), t.elapsed().as_secs_f64());
    let visited: Vec<Visited> =
        aols.visited.iter().map(|w| Visited { w: w.clone(), u: ols::scalarised_max(&aols.values, w).0 }).collect();
    let t = Instant::now();
    let bounded =
        corners.iter().filter(|w| matches!(ols::optimistic_value(w, &visited, aols.eps), Ok(Some(_)))).count();
    println!("optimistic_value x {}: {:.3} s ({bounded} bounded)", corners.len(), t.elapsed().as_secs_f64());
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
}
