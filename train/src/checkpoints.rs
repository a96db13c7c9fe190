//! Checkpoints: what a run writes every `checkpoint_every` episodes so that it can be
//! resumed (`checkpoint.safetensors` with `checkpoint.json`) and flown (`policy.onnx`).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use candle_core::{DType, Tensor};
use rpf_planner::policy::MAX_ACTION_DIM;
use rpf_policy::save_policy;
use serde::{Deserialize, Serialize};

use crate::config::TrainConfig;
use crate::error::TrainError;
use crate::learner::Learner;
use crate::validation::Score;

/// `checkpoint.json`.
#[derive(Serialize, Deserialize)]
struct CheckpointMeta {
    config: TrainConfig,
    episodes_done: usize,
    /// The best validation return so far (kept for checkpoints written before
    /// `best_score`), so a resumed run keeps `best.onnx` honest.
    #[serde(default)]
    best_validation: Option<f32>,
    /// The best validation score so far.
    #[serde(default)]
    best_score: Option<Score>,
}

impl Learner {
    /// Writes `checkpoint.safetensors` (actor, critic, noise), `checkpoint.json` (the
    /// settings, episodes done, the best validation score so far) and `policy.onnx` into
    /// `dir`; returns the checkpoint's and the policy's paths.
    pub(crate) fn save(
        &self,
        dir: &Path,
        episodes_done: usize,
        best: Option<Score>,
    ) -> Result<(PathBuf, PathBuf), TrainError> {
        let mut tensors: HashMap<String, Tensor> = self.actor.named("actor");
        tensors.extend(self.critic.named("critic"));
        tensors.insert("log_std".into(), self.log_std.as_tensor().clone());
        let ckpt = dir.join("checkpoint.safetensors");
        candle_core::safetensors::save(&tensors, &ckpt)?;
        let meta = CheckpointMeta {
            config: self.config.clone(),
            episodes_done,
            best_validation: best.map(|b| b.return_mean),
            best_score: best,
        };
        let meta_path = dir.join("checkpoint.json");
        let text = serde_json::to_string_pretty(&meta)
            .map_err(|e| TrainError::Checkpoint { path: meta_path.clone(), reason: e.to_string() })?;
        std::fs::write(&meta_path, text)
            .map_err(|source| TrainError::Io { path: meta_path.clone(), source })?;
        let policy = dir.join("policy.onnx");
        let mut weights = self.actor.weights()?;
        // The noise the policy trains with goes into the file, for sampled flight.
        let mut log_std = [0.0; MAX_ACTION_DIM];
        for (slot, v) in log_std.iter_mut().zip(self.log_std()?) {
            *slot = v;
        }
        weights.log_std = Some(log_std);
        save_policy(&policy, &weights)?;
        Ok((ckpt, policy))
    }

    /// Loads a checkpoint written by [`Learner::save`] of the same method; returns the
    /// episodes it had done and its best validation score.
    pub(crate) fn load(&mut self, ckpt: &Path) -> Result<(usize, Option<Score>), TrainError> {
        let meta_path = ckpt.with_extension("json");
        let text = rpf_files::read_to_string(&meta_path, 16 * rpf_files::MIB, "a checkpoint's metadata")
            .map_err(|source| TrainError::Io { path: meta_path.clone(), source })?;
        let meta: CheckpointMeta = serde_json::from_str(&text)
            .map_err(|e| TrainError::Checkpoint { path: meta_path.clone(), reason: e.to_string() })?;
        if meta.config.method != self.config.method {
            return Err(TrainError::Checkpoint {
                path: meta_path,
                reason: format!(
                    "a checkpoint of method {:?}, but training {:?}",
                    meta.config.method, self.config.method
                ),
            });
        }
        // candle maps the file: a device or a FIFO is refused before it is opened.
        rpf_files::open_regular(ckpt).map_err(|source| TrainError::Io { path: ckpt.to_owned(), source })?;
        let tensors = candle_core::safetensors::load(ckpt, &self.dev)
            .map_err(|e| TrainError::Checkpoint { path: ckpt.to_owned(), reason: e.to_string() })?;
        let bad =
            |e: candle_core::Error| TrainError::Checkpoint { path: ckpt.to_owned(), reason: e.to_string() };
        self.actor.load("actor", &tensors).map_err(bad)?;
        self.critic.load("critic", &tensors).map_err(bad)?;
        let ls = tensors
            .get("log_std")
            .ok_or_else(|| TrainError::Checkpoint { path: ckpt.to_owned(), reason: "no log_std".into() })?;
        self.log_std.set(&ls.to_dtype(DType::F32)?).map_err(bad)?;
        self.refresh()?;
        // An older checkpoint knows only the best return: any checkpoint that solves a
        // validation episode outranks it.
        let best = meta.best_score.or(meta.best_validation.map(|r| Score { successes: 0, return_mean: r }));
        Ok((meta.episodes_done, best))
    }
}
