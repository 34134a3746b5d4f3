//! `mow-train export`: from run folders to one blob.
//!
//! One run without `--quantize` gives a version-1 blob (as always); int8 networks, several runs
//! or `--format-version 2` give a version-2 set (version 3 for preference-conditioned runs);
//! `--format-version 4` the same set with its tensors aligned and in the controllers' kernels'
//! order (`mow_core::blob::v4`). For a set of several policies, each policy's
//! objective vector is measured through its own blob exactly as `eval` measures it
//! (deterministic, `eval_episodes` episodes, reset seeds 1000...), so `Policy::select` chooses
//! by what the deployed policy (int8 or f32) really does.

use std::path::PathBuf;

use mow_core::blob::{FORMAT_VERSION, FORMAT_VERSION_2, FORMAT_VERSION_4};

use super::eval;
use super::policy::{ExportEntry, PolicySnapshot, export_set, to_v4};
use super::quantize::{self, ActionGap, QuantPolicy};

/// What `export` was asked for.
#[derive(Clone, Debug)]
pub struct ExportRequest {
    pub runs: Vec<PathBuf>,
    /// Store every network as int8.
    pub int8: bool,
    /// Closed-loop steps of the f32 policy the int8 scales are calibrated on.
    pub calibration_steps: usize,
    /// Held-out closed-loop steps on which the int8 actions are compared with the f32 ones
    /// (0: no comparison).
    pub check_steps: usize,
    /// Evaluation episodes per policy for its evaluated vector (`None`: 20 for a set of several
    /// policies, none for one).
    pub eval_episodes: Option<usize>,
    /// Worker threads of the evaluation.
    pub threads: usize,
    /// `None`: 1 when the blob can be v1, else 2.
    pub format_version: Option<u16>,
    /// Write the actor as an ONNX model instead of a blob (`--format onnx`).
    pub onnx: bool,
}

/// The int8 report of one policy.
#[derive(Clone, Debug)]
pub struct Int8Report {
    pub run: PathBuf,
    /// Bytes of the same policy exported as f32 (v1) and as int8 (a v2 set of one).
    pub f32_bytes: usize,
    pub int8_bytes: usize,
    pub calibration_observations: usize,
    pub gap: Option<ActionGap>,
}

/// The blob and what was measured on the way.
#[derive(Clone, Debug)]
pub struct Exported {
    pub bytes: Vec<u8>,
    /// Blob format version (0: an ONNX model, not a blob).
    pub version: u16,
    pub evaluated: Vec<Option<Vec<f32>>>,
    pub int8: Vec<Int8Report>,
}

/// Input errors (a bad request: exit 2) and failures on the way (exit 1).
#[derive(Debug)]
pub enum ExportError {
    Input(String),
    Failed(String),
}

fn failed<E: std::fmt::Display>(what: &str) -> impl Fn(E) -> ExportError + '_ {
    move |e| ExportError::Failed(format!("{what}: {e}"))
}

/// Builds the blob `req` asks for. `load` reads a run's policy (`run::load_checkpoint` and its
/// snapshot, as `export --run` does): the caller owns how runs are stored, so this module
/// stands below the run folder's.
pub fn export(
    req: &ExportRequest,
    load: &dyn Fn(&std::path::Path) -> Result<PolicySnapshot, String>,
    project_version: &str,
) -> Result<Exported, ExportError> {
    if req.runs.is_empty() {
        return Err(ExportError::Input("export needs at least one --run".into()));
    }
    let most = mow_core::blob::v2::MAX_POLICIES;
    if req.runs.len() > most {
        return Err(ExportError::Input(format!(
            "{} --run given; a set blob holds at most {most} policies",
            req.runs.len()
        )));
    }
    if req.onnx {
        if req.runs.len() > 1 || req.int8 || req.format_version.is_some() {
            return Err(ExportError::Input(
                "--format onnx writes one f32 policy: one --run, no --quantize, no --format-version".into(),
            ));
        }
        let snap = load(&req.runs[0]).map_err(|e| ExportError::Input(format!("{}: {e}", req.runs[0].display())))?;
        let bytes = super::onnx::actor_onnx(&snap, project_version);
        return Ok(Exported { bytes, version: 0, evaluated: vec![None], int8: Vec::new() });
    }
    let needs_v2 = req.int8 || req.runs.len() > 1;
    let version = match req.format_version {
        Some(FORMAT_VERSION) if needs_v2 => {
            return Err(ExportError::Input(
                "--format-version 1 holds one f32 policy; int8 networks and several --run need version 2".into(),
            ));
        }
        Some(v) => v,
        None if needs_v2 => FORMAT_VERSION_2,
        None => FORMAT_VERSION,
    };
    let snapshots: Vec<PolicySnapshot> = req
        .runs
        .iter()
        .map(|r| load(r).map_err(|e| ExportError::Input(format!("{}: {e}", r.display()))))
        .collect::<Result<_, _>>()?;
    let conditioned = snapshots.iter().any(|s| s.preference_dim > 0);
    if req.format_version == Some(3) && !conditioned {
        return Err(ExportError::Input(
            "--format-version 3 holds preference-conditioned policies (--algo ppo-pref); name 1, 2 or 4".into(),
        ));
    }
    if req.format_version.is_some_and(|v| v < 3) && conditioned {
        return Err(ExportError::Input(
            "a preference-conditioned run (--algo ppo-pref) is exported as format version 3 (leave --format-version \
             out) or 4"
                .into(),
        ));
    }
    if version == FORMAT_VERSION {
        let bytes = snapshots[0].export(project_version).map_err(failed("export failed"))?;
        return Ok(Exported { bytes, version, evaluated: vec![None], int8: Vec::new() });
    }
    let mut quants: Vec<Option<QuantPolicy>> = Vec::new();
    let mut reports = Vec::new();
    for (snap, run) in snapshots.iter().zip(&req.runs) {
        if !req.int8 {
            quants.push(None);
            continue;
        }
        let f32_blob = snap.export(project_version).map_err(failed("export failed"))?;
        let raw = quantize::closed_loop_observations(&f32_blob, req.calibration_steps, quantize::CALIBRATION_SEED)
            .map_err(failed("calibration"))?;
        // The networks' inputs: the normalised observation, then the preference acted on.
        let calib: Vec<Vec<f32>> = raw
            .iter()
            .map(|(o, pref)| {
                let mut x = snap.normalised(o);
                x.truncate(o.len());
                x.extend_from_slice(pref);
                x
            })
            .collect();
        let q = quantize::quantize_policy(snap, &calib).map_err(ExportError::Input)?;
        let one = [ExportEntry { snapshot: snap, quant: Some(&q), evaluated: None }];
        let int8_blob = export_set(&one, project_version).map_err(failed("export failed"))?;
        let gap = if req.check_steps > 0 {
            let held_out = quantize::closed_loop_observations(&f32_blob, req.check_steps, quantize::CHECK_SEED)
                .map_err(failed("held-out observations"))?;
            Some(quantize::compare_actions(&f32_blob, &int8_blob, &held_out).map_err(failed("int8 check"))?)
        } else {
            None
        };
        reports.push(Int8Report {
            run: run.clone(),
            f32_bytes: f32_blob.len(),
            int8_bytes: int8_blob.len(),
            calibration_observations: calib.len(),
            gap,
        });
        quants.push(Some(q));
    }
    let episodes =
        req.eval_episodes.unwrap_or(if snapshots.len() > 1 { crate::env::rollout::EVAL_EPISODES as usize } else { 0 });
    if snapshots.len() > 1 && episodes == 0 {
        return Err(ExportError::Input(
            "a set of several policies needs each one's evaluated vector: --eval-episodes must be >= 1".into(),
        ));
    }
    let mut evaluated = Vec::new();
    for (snap, q) in snapshots.iter().zip(&quants) {
        if episodes == 0 {
            evaluated.push(None);
            continue;
        }
        let one = [ExportEntry { snapshot: snap, quant: q.as_ref(), evaluated: None }];
        let blob = export_set(&one, project_version).map_err(failed("export failed"))?;
        let summary = eval::eval_blob(&blob, episodes, crate::env::rollout::EVAL_SEED, req.threads)
            .map_err(failed("evaluation"))?;
        evaluated.push(Some(summary.objectives().iter().map(|(_, m)| m.mean as f32).collect()));
    }
    let entries: Vec<ExportEntry> = snapshots
        .iter()
        .zip(&quants)
        .zip(&evaluated)
        .map(|((snapshot, q), e)| ExportEntry { snapshot, quant: q.as_ref(), evaluated: e.clone() })
        .collect();
    let bytes = export_set(&entries, project_version).map_err(|e| match e {
        mow_core::blob::BlobError::BadValue { .. } => ExportError::Input(format!("cannot make one set: {e}")),
        other => ExportError::Failed(format!("export failed: {other}")),
    })?;
    let bytes = if version == FORMAT_VERSION_4 { to_v4(&bytes).map_err(failed("export failed"))? } else { bytes };
    Ok(Exported { bytes, version, evaluated, int8: reports })
}
