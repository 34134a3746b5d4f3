//! The run folder keeps the training state exactly: each checkpoint is the live state at its
//! update (weights, Adam moments, observation and return normalisers, W, AOLS), its blob is the
//! live policy's blob, and `resume` trains on from that state, not from a fresh one.

use std::path::Path;

use mow_train::algo::ppo::{PpoConfig, TrainState, train};
use mow_train::env::Robot;
use mow_train::run;

/// 4 envs x 64 steps per update, a checkpoint after every update.
fn tiny(algo: &str, updates: u64) -> PpoConfig {
    let mut c = PpoConfig::defaults(Robot::shipped("humanoid").unwrap());
    c.algo = <mow_train::algo::config::Algo as clap::ValueEnum>::from_str(algo, false).unwrap();
    (c.num_envs, c.num_steps, c.num_minibatches, c.update_epochs) = (4, 64, 4, 2);
    (c.checkpoint_every, c.threads, c.seed) = (1, 2, 11);
    c.total_steps = updates * 256;
    c
}

/// Trains `state` on and returns it as it stood after update `at`.
fn state_after(mut state: TrainState, at: usize) -> TrainState {
    let mut seen = None;
    train(&mut state, |s, _| {
        if s.update == at {
            seen = Some(s.clone());
        }
        Ok(())
    })
    .unwrap();
    seen.expect("the run reaches that update")
}

fn blob(s: &TrainState) -> Vec<u8> {
    s.snapshot().export("test").unwrap()
}

#[test]
fn every_checkpoint_is_the_live_state_and_exports_the_live_blob() {
    for algo in ["ppo", "ppo-mw"] {
        let dir = tempfile::tempdir().unwrap();
        let first = TrainState::new(tiny(algo, 3)).unwrap();
        let mut checked = 0;
        let d: &Path = dir.path();
        run::start(d, tiny(algo, 3), &mut |live, _| {
            // run_loop saves the checkpoint before it reports the update.
            let ck = run::load_checkpoint(d).unwrap();
            assert_eq!(ck.update, live.update);
            assert!(ck == *live, "{algo}: the checkpoint of update {} is not the live state", live.update);
            assert_eq!(blob(&ck), blob(live), "{algo}: blob of update {}", live.update);
            checked += 1;
        })
        .unwrap();
        assert_eq!(checked, 3);
        // The state did move (so equality above is not that of two fresh states).
        let last = run::load_checkpoint(d).unwrap();
        assert_ne!(last.actor.params, first.actor.params);
        assert_ne!(last.obs_rms, first.obs_rms);
        assert_ne!(last.actor_opt, first.actor_opt);
        assert_ne!(blob(&last), blob(&first));
    }
}

#[test]
fn resume_trains_on_from_the_checkpointed_state() {
    for algo in ["ppo", "ppo-mw"] {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        // A 5-update run; keep its checkpoint of update 3 aside, as a kill after update 3 would.
        run::start(d, tiny(algo, 5), &mut |s, _| {
            if s.update == 3 {
                std::fs::copy(d.join(run::CHECKPOINT), d.join("at3.json")).unwrap();
            }
        })
        .unwrap();
        std::fs::copy(d.join("at3.json"), d.join(run::CHECKPOINT)).unwrap();
        let at3 = run::load_checkpoint(d).unwrap();
        assert_eq!(at3.update, 3);
        // `resume` through the run folder ...
        let mut resumed = None;
        run::resume(d, None, &mut |s, _| {
            if s.update == 4 {
                resumed = Some(s.clone());
            }
        })
        .unwrap();
        // ... equals training the checkpoint's state directly.
        let (mut got, mut want) = (resumed.unwrap(), state_after(at3.clone(), 4));
        (got.elapsed_s, want.elapsed_s) = (0.0, 0.0);
        assert!(got == want, "{algo}: update 4 after resume differs from update 4 trained from the checkpoint");
        // And a fresh state given the same update count would not have landed there.
        let mut fresh = TrainState::new(tiny(algo, 5)).unwrap();
        (fresh.update, fresh.global_step) = (3, 768);
        assert_ne!(state_after(fresh, 4).actor.params, got.actor.params);
        // The metrics file holds each update once.
        let lines = std::fs::read_to_string(d.join(run::METRICS)).unwrap();
        let updates: Vec<u64> = lines
            .lines()
            .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap()["update"].as_u64().unwrap())
            .collect();
        assert_eq!(updates, vec![1, 2, 3, 4, 5]);
    }
}
