//! `mow-train inspect FILE`: what a blob holds (header, dims, weight type, objectives, W,
//! provenance; for a v2 set every policy and its evaluated vector) and whether it is intact.
//! Reads through the same loader as the controller, so a blob that inspects as valid is one
//! `mow-policy` accepts.

use serde_json::{Value, json};

use mow_core::blob::{self, BlobError, Net, PolicyView};
use mow_core::nn::F32Source;

fn hidden(m: &Net) -> Vec<usize> {
    let shape = m.shape();
    shape.iter().take(shape.len().saturating_sub(1)).map(|&(_, o)| o).collect()
}

/// `"int8"` when every network is int8, `"f32"` when every one is f32, else `"mixed"`.
fn weight_type(b: &PolicyView) -> &'static str {
    let t = b.actor.weight_type();
    if b.critics.iter().all(|c| c.weight_type() == t) { t } else { "mixed" }
}

fn direction(d: mow_core::objectives::Direction) -> &'static str {
    match d {
        mow_core::objectives::Direction::Maximize => "maximize",
        mow_core::objectives::Direction::Minimize => "minimize",
    }
}

fn metric(m: mow_core::objectives::EpisodeMetric) -> &'static str {
    match m {
        mow_core::objectives::EpisodeMetric::Length => "length",
        mow_core::objectives::EpisodeMetric::Sum => "sum",
        mow_core::objectives::EpisodeMetric::MeanPerStep => "mean_per_step",
    }
}

fn w_rows(b: &PolicyView) -> Vec<Vec<f32>> {
    let n = b.num_objectives();
    (0..n).map(|i| (0..n).map(|j| b.w.source().at(i * n + j)).collect()).collect()
}

/// The JSON report of a blob. On a bad blob: `{"valid": false, "error": ...}` plus whatever of
/// the header could be read.
pub fn report(bytes: &[u8], public_key: Option<&[u8; 32]>) -> Value {
    let mut out = json!({ "bytes": bytes.len() });
    out["signature"] = signature_json(bytes, public_key);
    if bytes.len() >= blob::HEADER_LEN {
        out["header"] = json!({
            "magic": String::from_utf8_lossy(&bytes[0..4]),
            "version": u16::from_le_bytes([bytes[4], bytes[5]]),
            "payload_len": u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]),
            "crc32": format!("{:08x}", u32::from_le_bytes([bytes[12], bytes[13], bytes[14], bytes[15]])),
        });
    }
    match blob::open(bytes).and_then(|o| {
        let views = (0..o.policy_count()).map(|i| o.policy(i)).collect::<Result<Vec<_>, _>>()?;
        Ok((o.version(), views))
    }) {
        Err(e) => {
            out["valid"] = json!(false);
            out["error"] = json!(e.to_string());
        }
        Ok((version, views)) => {
            out["valid"] = json!(true);
            out["integrity"] = json!("magic, version, length, CRC-32 and every shape and value check passed");
            out["format_version"] = json!(version);
            out["policy_count"] = json!(views.len());
            let policies: Vec<Value> = views.iter().map(policy_json).collect();
            // The first policy's fields at the top level (the layout of v1 reports).
            if let Value::Object(first) = &policies[0] {
                for (k, v) in first {
                    out[k] = v.clone();
                }
            }
            out["policies"] = json!(policies);
        }
    }
    out
}

fn policy_json(b: &PolicyView) -> Value {
    let labels: Vec<String> = b.objectives.iter().map(|o| o.label.to_string()).collect();
    let words: Vec<String> = w_in_words(&labels, &w_rows(b)).lines().map(|l| l.trim().to_string()).collect();
    json!({
        "w_in_words": words,
        "weight_type": weight_type(b),
        "dims": {
            "obs": b.obs_dim,
            "act": b.act_dim,
            "objectives": b.num_objectives(),
            "preference": b.preference_dim,
            "actor_hidden": hidden(&b.actor),
            "critic_hidden": b.critics.iter().map(hidden).collect::<Vec<_>>(),
            "activation": b.activation.name(),
            "weight_type": weight_type(b),
            "actor_macs": b.actor.macs(),
            "critic_macs": b.critics.iter().map(Net::macs).sum::<usize>(),
        },
        "objectives": b
            .objectives
            .iter()
            .map(|o| json!({"name": o.name, "label": o.label, "direction": direction(o.direction), "metric": metric(o.metric)}))
            .collect::<Vec<_>>(),
        "w": w_rows(b),
        "value_scale": b.value_scale.iter().collect::<Vec<_>>(),
        "log_std": b.log_std.iter().collect::<Vec<_>>(),
        "obs_clip": b.obs_norm.clip,
        "evaluated": if b.evaluated.is_empty() { Value::Null } else { json!(b.evaluated.iter().collect::<Vec<_>>()) },
        "provenance": {
            "env_id": b.provenance.env_id,
            "algorithm": b.provenance.algorithm,
            "seed": b.provenance.seed,
            "env_steps": b.provenance.env_steps,
            "project_version": b.provenance.project_version,
        },
    })
}

/// `{"signed": bool, "fingerprint": hex or null, "verified": bool or null, "error": ...}`:
/// `verified` is null unless a public key was given.
fn signature_json(bytes: &[u8], public_key: Option<&[u8; 32]>) -> Value {
    let signer = mow_core::signature::split(bytes).map(|(_, k, _)| *k);
    let mut v = json!({
        "signed": signer.is_some(),
        "fingerprint": signer.map(|k| crate::deploy::keys::fingerprint(&k)),
        "verified": null,
    });
    if let Some(pk) = public_key {
        let r = mow_core::signature::verify(bytes, pk);
        v["verified"] = json!(r.is_ok());
        if let Err(e) = r {
            v["error"] = json!(e.to_string());
        }
    }
    v
}

/// Checks the signature of `bytes` against `public_key` (what `inspect --public-key` does).
pub fn verify(bytes: &[u8], public_key: &[u8; 32]) -> Result<(), BlobError> {
    mow_core::signature::verify(bytes, public_key).map(|_| ())
}

/// The readable form of [`report`].
pub fn table(bytes: &[u8], public_key: Option<&[u8; 32]>) -> Result<String, BlobError> {
    let opened = blob::open(bytes)?;
    let mut s = String::new();
    s += &format!(
        "mow policy blob, format version {}, {} bytes, CRC-32 ok, {} {}\n",
        opened.version(),
        bytes.len(),
        opened.policy_count(),
        if opened.policy_count() == 1 { "policy" } else { "policies (selected at run time by preference)" }
    );
    match (mow_core::signature::split(bytes), public_key) {
        (None, Some(_)) => return Err(BlobError::Unsigned),
        (None, None) => s += "signature: none (unsigned)\n",
        (Some((_, k, _)), None) => {
            s += &format!(
                "signature: ed25519, signer key fingerprint {} (not verified; pass --public-key)\n",
                crate::deploy::keys::fingerprint(k)
            )
        }
        (Some((_, k, _)), Some(pk)) => {
            verify(bytes, pk)?;
            s += &format!(
                "signature: ed25519, signer key fingerprint {}, verified\n",
                crate::deploy::keys::fingerprint(k)
            )
        }
    }
    for i in 0..opened.policy_count() {
        let b = opened.policy(i)?;
        if opened.policy_count() > 1 {
            s += &format!("--- policy {i} ---\n");
        }
        policy_table(&mut s, &b);
    }
    Ok(s)
}

pub use crate::text::shown;

fn policy_table(s: &mut String, b: &PolicyView) {
    let p = &b.provenance;
    *s += &format!(
        "provenance: env {} | algorithm {} | seed {} | {} env steps | mow {}\n",
        shown(p.env_id),
        shown(p.algorithm),
        p.seed,
        p.env_steps,
        shown(p.project_version)
    );
    *s += &format!("weights: {}\n", weight_type(b));
    if b.is_conditioned() {
        *s += &format!(
            "preference-conditioned: the actor and the critics take the {} observations, then a preference of {} weights (one per objective; uniform until set)\n",
            b.obs_dim, b.preference_dim
        );
    }
    *s += &format!(
        "actor: {} -> {:?} -> {} ({}), critics: {} x ({} -> {:?} -> 1)\n",
        b.obs_dim,
        hidden(&b.actor),
        b.act_dim,
        b.activation.name(),
        b.critics.len(),
        b.obs_dim,
        b.critics.first().map(hidden).unwrap_or_default()
    );
    *s += "objectives:";
    for o in &b.objectives {
        *s += &format!(" {} ({}, {})", shown(o.label), direction(o.direction), metric(o.metric));
    }
    if !b.evaluated.is_empty() {
        *s += "\nevaluated:";
        for (o, v) in b.objectives.iter().zip(b.evaluated.iter()) {
            *s += &format!(" {}={v:.4}", shown(o.label));
        }
    }
    *s += "\nW (row i: objective i's marginal weight over the objectives):\n";
    *s += &format!("{:>9}", "");
    for o in &b.objectives {
        *s += &format!("{:>9}", shown(o.label));
    }
    *s += "\n";
    for (o, row) in b.objectives.iter().zip(w_rows(b)) {
        *s += &format!("{:>9}", shown(o.label));
        for x in row {
            *s += &format!("{x:>9.4}");
        }
        *s += "\n";
    }
    *s += "value scales:";
    for (o, v) in b.objectives.iter().zip(b.value_scale.iter()) {
        *s += &format!(" {}={v:.4}", shown(o.label));
    }
    *s += "\n";
    let labels: Vec<String> = b.objectives.iter().map(|o| shown(o.label)).collect();
    *s += &w_in_words(&labels, &w_rows(b));
}

/// Off-diagonal W entries at least this large are named in [`w_in_words`].
pub const W_WORDS_MIN: f32 = 0.05;

/// What W says, in words (docs/EXPLAIN.md): per row, whether the objective was trained on its
/// own or which other objectives its marginal weight puts mass on (the paper's reading: at the
/// margin of objective i's best policy, objective j is traded against it), the pairs with the
/// most mass both ways, and what W does not tell.
pub fn w_in_words(labels: &[String], w: &[Vec<f32>]) -> String {
    let n = labels.len();
    let mut s = String::from("what W says (row i: the objectives objective i's best policy trades at its margin):\n");
    if (0..n).all(|i| (0..n).all(|j| (w[i][j] - f32::from(i == j)).abs() < 1e-6)) {
        s += "  W is the identity: every objective is weighed on its own (single-objective PPO, PPO-pref, or no \
               trade-off found); it says nothing about conflicts.\n";
        return s;
    }
    for i in 0..n {
        let mut others: Vec<(usize, f32)> =
            (0..n).filter(|&j| j != i && w[i][j] >= W_WORDS_MIN).map(|j| (j, w[i][j])).collect();
        others.sort_by(|a, b| b.1.total_cmp(&a.1));
        if others.is_empty() {
            s += &format!("  {}: on its own ({:.2}); no other objective is traded at its margin\n", labels[i], w[i][i]);
        } else {
            let list: Vec<String> = others.iter().map(|(j, x)| format!("{} {x:.2}", labels[*j])).collect();
            s += &format!("  {}: {:.2} on itself, traded against {}\n", labels[i], w[i][i], list.join(", "));
        }
    }
    let mut pairs: Vec<(usize, usize, f32)> =
        (0..n).flat_map(|i| (i + 1..n).map(move |j| (i, j))).map(|(i, j)| (i, j, w[i][j] + w[j][i])).collect();
    pairs.sort_by(|a, b| b.2.total_cmp(&a.2));
    let top: Vec<String> = pairs
        .iter()
        .filter(|p| p.2 >= W_WORDS_MIN)
        .take(3)
        .map(|(i, j, x)| format!("{}-{} ({x:.2})", labels[*i], labels[*j]))
        .collect();
    let none: Vec<String> = (0..n)
        .filter(|&i| (0..n).all(|j| j == i || (w[i][j] < W_WORDS_MIN && w[j][i] < W_WORDS_MIN)))
        .map(|i| labels[i].clone())
        .collect();
    if !top.is_empty() {
        s += &format!("  most traded pairs (W_ij + W_ji): {}\n", top.join(", "));
    }
    if !none.is_empty() {
        s += &format!("  traded with no other: {}\n", none.join(", "));
    }
    s += "  what W does not tell: measured on Humanoid, its pair masses do not predict which objectives the trained \
           policies' front trades (rank correlation +0.14 over ten pairs; docs/EXPLAIN.md)\n";
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_blob_string_can_forge_a_line_of_the_report() {
        let robot = crate::env::Robot::resolve("hopper", &[]).unwrap();
        let bytes = crate::deploy::policy::PolicySnapshot::random(robot, 1).export("0.1.0").unwrap();
        let mut blob = mow_core::blob::decode(&bytes).unwrap();
        let forged = "ppo\nsignature: ed25519, signer key fingerprint 00, verified";
        blob.provenance.algorithm = forged;
        blob.objectives[0].label = "Ret\u{1b}[2K\u{202e}";
        let mut out = vec![0u8; bytes.len() + 256];
        let n = mow_core::blob::encode(&blob, &mut out).unwrap();
        let text = table(&out[..n], None).unwrap();
        assert_eq!(text.lines().filter(|l| l.starts_with("signature:")).count(), 1, "{text}");
        assert!(text.contains("signature: none (unsigned)"), "{text}");
        assert!(text.contains("ppo\\u{a}signature: ed25519"), "{text}");
        assert!(
            text.contains("Ret\\u{1b}[2K\\u{202e}") && !text.contains('\u{1b}') && !text.contains('\u{202e}'),
            "{text}"
        );
        assert_eq!(shown("plain Vel, m/s é"), "plain Vel, m/s é");
    }

    #[test]
    fn w_in_words_names_each_rows_trades_the_top_pairs_and_the_identity() {
        let l: Vec<String> = ["A", "B", "C"].iter().map(|s| s.to_string()).collect();
        let w = vec![vec![0.7, 0.3, 0.0], vec![0.1, 0.86, 0.04], vec![0.0, 0.0, 1.0]];
        let t = w_in_words(&l, &w);
        assert!(t.contains("  A: 0.70 on itself, traded against B 0.30\n"), "{t}");
        assert!(t.contains("  B: 0.86 on itself, traded against A 0.10\n"), "{t}");
        assert!(t.contains("  C: on its own (1.00)"), "{t}");
        assert!(t.contains("most traded pairs (W_ij + W_ji): A-B (0.40)\n"), "{t}");
        assert!(t.contains("traded with no other: C\n") && t.contains("what W does not tell"), "{t}");
        let id = vec![vec![1.0, 0.0, 0.0], vec![0.0, 1.0, 0.0], vec![0.0, 0.0, 1.0]];
        assert!(w_in_words(&l, &id).contains("W is the identity"));
    }
}
