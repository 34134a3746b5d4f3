// Shared by the targets: the host's policy dimensions and f32s read from fuzz bytes.
pub type P<'a> = mow_policy::Policy<'a, 348, 17, 1024, 8>;

/// The f32s of `bytes`, 4 at a time (every bit pattern: NaN, infinities, subnormals).
pub fn floats(bytes: &[u8]) -> impl Iterator<Item = f32> + '_ {
    bytes.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
}

/// Runs every entry point of a decoded policy on observations and preferences from `rest`;
/// the contract is that none of them panics (errors are fine).
pub fn exercise(p: &mut P<'_>, rest: &[u8]) {
    let (n, m, k) = (p.obs_dim(), p.act_dim(), p.num_objectives());
    let mut obs = [0.0f32; 348];
    let mut action = [0.0f32; 17];
    let (mut v, mut y) = ([0.0f32; 8], [0.0f32; 8]);
    let mut src = floats(rest).chain(core::iter::repeat(0.5));
    for round in 0..4 {
        for o in obs.iter_mut().take(n) {
            *o = src.next().unwrap_or(0.0);
        }
        let _ = p.act(&obs[..n], &mut action[..m]);
        let _ = p.value_last_obs(round % k.max(1));
        let _ = p.monitor_last_obs(&mut v[..k], &mut y[..k]);
        let _ = p.values(&obs[..n], &mut v[..k]);
        let _ = p.value(round, &obs[..n]);
        let pref: Vec<f32> = (0..k).map(|_| src.next().unwrap_or(0.0)).collect();
        let _ = p.mix(&pref, &mut y[..k]);
        let _ = p.select(&pref);
        let _ = p.set_preference(&pref);
        let _ = p.select_index(round);
        let _ = p.evaluated(round);
        let _ = p.w(round, k.saturating_sub(1));
        let _ = p.value_scale(round);
        // Wrong lengths too.
        let _ = p.act(&obs[..n.saturating_sub(1)], &mut action[..m]);
        let _ = p.monitor(&obs[..n], &mut v[..k], &mut y[..k.saturating_sub(1)]);
    }
}
