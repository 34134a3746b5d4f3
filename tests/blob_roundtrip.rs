//! Trainer -> blob -> controller: the actions, critic values and Y = W V that `mow-policy`
//! computes from an exported blob equal the trainer-side evaluation bit for bit, on
//! observations from the real environment.

use mow_policy::{EvalError, Policy};
use mow_train::deploy::policy::PolicySnapshot;
use mow_train::env::Robot;

type Humanoid<'a> = Policy<'a, 348, 17, 64, 8>;

fn observations(kind: Robot, n: usize) -> Vec<Vec<f32>> {
    mow_tests::observations(kind, n, 11)
}

#[test]
fn blob_evaluation_equals_trainer_evaluation_bit_for_bit() {
    for kind in [
        Robot::shipped("humanoid").unwrap(),
        Robot::shipped("humanoid-standup").unwrap(),
        Robot::shipped("mo-humanoid").unwrap(),
    ] {
        let mut snap = PolicySnapshot::random(kind, 42);
        // A non-trivial W, so Y = W V mixes objectives.
        let n = snap.num_objectives();
        for i in 0..n {
            for j in 0..n {
                snap.w[i * n + j] = if i == j { 0.5 } else { 0.5 / (n - 1) as f32 };
            }
        }
        let bytes = snap.export("test").unwrap();
        let mut p = Humanoid::from_blob(&bytes).unwrap();
        assert_eq!(p.num_objectives(), n);
        assert_eq!(p.objectives()[0].name, kind.objectives()[0].name);
        let (mut a, mut v, mut y) = ([0.0f32; 17], [0.0f32; 8], [0.0f32; 8]);
        let mut clipped = 0;
        for obs in observations(kind, 300) {
            p.act(&obs, &mut a).unwrap();
            let want = snap.act(&obs);
            assert_eq!(a.map(f32::to_bits).to_vec(), want.iter().map(|x| x.to_bits()).collect::<Vec<_>>());
            clipped += a.iter().filter(|x| x.abs() == 0.4).count();
            p.monitor(&obs, &mut v[..n], &mut y[..n]).unwrap();
            let (wv, wy) = (snap.values(&obs), snap.monitor(&obs));
            assert_eq!(
                v[..n].iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                wv.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
            );
            assert_eq!(
                y[..n].iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                wy.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
            );
        }
        assert!(clipped > 0, "some actions hit the bounds, so clipping was compared too");
    }
}

#[test]
fn non_finite_observations_are_refused_not_propagated() {
    let bytes = PolicySnapshot::random(Robot::shipped("humanoid").unwrap(), 1).export("test").unwrap();
    let mut p = Humanoid::from_blob(&bytes).unwrap();
    let mut obs = observations(Robot::shipped("humanoid").unwrap(), 1).remove(0);
    obs[300] = f32::NAN;
    let mut a = [7.0f32; 17];
    assert_eq!(p.act(&obs, &mut a), Err(EvalError::NonFiniteObservation { index: 300 }));
    assert_eq!(a, [7.0; 17], "the action buffer is untouched");
}

#[test]
fn the_runtime_fits_in_a_few_kib_of_ram() {
    let size = std::mem::size_of::<Humanoid<'static>>();
    // Scratch: 348 + 2 x 64 + 8 floats and 348 + 2 x 64 int8 values; the observation and a
    // preference as i16 pairs for the Cortex-M4F's int8 kernel (2 x 348 i16, 1,392 bytes); the
    // evaluated vectors of up to 16 policies (16 x 8 floats); the rest is the decoded layer
    // descriptors of the running policy (room for int8 layers and 8 critics; slices are 16
    // bytes on this 64-bit host, 8 on a 32-bit controller).
    assert!(size < 11 * 1024, "{size} bytes");
}

#[test]
fn a_blob_of_other_dimensions_is_refused_at_load() {
    let bytes = PolicySnapshot::random(Robot::shipped("humanoid").unwrap(), 1).export("test").unwrap();
    let e = Policy::<'_, 348, 17, 32, 8>::from_blob(&bytes).err().unwrap();
    assert!(e.to_string().contains("capacity"), "{e}");
    let e = Policy::<'_, 300, 17, 64, 8>::from_blob(&bytes).err().unwrap();
    assert!(e.to_string().contains("obs_dim"), "{e}");
}
