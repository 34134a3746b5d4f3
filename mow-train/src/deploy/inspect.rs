//! `mow-train inspect FILE`: what a blob holds (header, dims, objectives, W, provenance) and
//! whether it is intact. Reads through the same loader as the controller, so a blob that
//! inspects as valid is one `mow-policy` accepts.

use serde_json::{Value, json};

use mow_core::blob::{self, BlobError, Mlp, PolicyBlob};
use mow_core::nn::F32Source;

fn hidden(m: &Mlp) -> Vec<u16> {
    let n = m.layers.len();
    m.layers.iter().take(n.saturating_sub(1)).map(|l| l.outputs).collect()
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

fn w_rows(b: &PolicyBlob) -> Vec<Vec<f32>> {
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
    match blob::decode(bytes) {
        Err(e) => {
            out["valid"] = json!(false);
            out["error"] = json!(e.to_string());
        }
        Ok(b) => {
            out["valid"] = json!(true);
            out["integrity"] = json!("magic, version, length, CRC-32 and every shape and value check passed");
            out["dims"] = json!({
                "obs": b.obs_dim,
                "act": b.act_dim,
                "objectives": b.num_objectives(),
                "actor_hidden": hidden(&b.actor),
                "critic_hidden": b.critics.iter().map(hidden).collect::<Vec<_>>(),
                "activation": b.activation.name(),
                "actor_macs": b.actor.macs(),
                "critic_macs": b.critics.iter().map(Mlp::macs).sum::<usize>(),
            });
            out["objectives"] = b
                .objectives
                .iter()
                .map(|o| json!({"name": o.name, "label": o.label, "direction": direction(o.direction), "metric": metric(o.metric)}))
                .collect();
            out["w"] = json!(w_rows(&b));
            out["value_scale"] = json!(b.value_scale.iter().collect::<Vec<_>>());
            out["log_std"] = json!(b.log_std.iter().collect::<Vec<_>>());
            out["obs_clip"] = json!(b.obs_norm.clip);
            out["provenance"] = json!({
                "env_id": b.provenance.env_id,
                "algorithm": b.provenance.algorithm,
                "seed": b.provenance.seed,
                "env_steps": b.provenance.env_steps,
                "project_version": b.provenance.project_version,
            });
        }
    }
    out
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
    let b = blob::decode(bytes)?;
    let mut s = String::new();
    s += &format!("mow policy blob, format version {}, {} bytes, CRC-32 ok\n", blob::FORMAT_VERSION, bytes.len());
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
    let p = &b.provenance;
    s += &format!(
        "provenance: env {} | algorithm {} | seed {} | {} env steps | mow {}\n",
        p.env_id, p.algorithm, p.seed, p.env_steps, p.project_version
    );
    s += &format!(
        "actor: {} -> {:?} -> {} ({}), critics: {} x ({} -> {:?} -> 1)\n",
        b.obs_dim,
        hidden(&b.actor),
        b.act_dim,
        b.activation.name(),
        b.critics.len(),
        b.obs_dim,
        b.critics.first().map(hidden).unwrap_or_default()
    );
    s += "objectives:";
    for o in &b.objectives {
        s += &format!(" {} ({}, {})", o.label, direction(o.direction), metric(o.metric));
    }
    s += "\nW (row i: objective i's marginal weight over the objectives):\n";
    s += &format!("{:>9}", "");
    for o in &b.objectives {
        s += &format!("{:>9}", o.label);
    }
    s += "\n";
    for (o, row) in b.objectives.iter().zip(w_rows(&b)) {
        s += &format!("{:>9}", o.label);
        for x in row {
            s += &format!("{x:>9.4}");
        }
        s += "\n";
    }
    s += "value scales:";
    for (o, v) in b.objectives.iter().zip(b.value_scale.iter()) {
        s += &format!(" {}={v:.4}", o.label);
    }
    s += "\n";
    Ok(s)
}
