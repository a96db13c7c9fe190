//! The training run: episodes in turn ([`crate::episode`]), a checkpoint every
//! `checkpoint_every` of them ([`crate::checkpoints`]), each validated
//! ([`crate::validation`]), and what the caller is told as it goes.

use std::path::{Path, PathBuf};
use std::time::Instant;

use rpf_kinematic::Scenario;

use crate::config::{ConfigError, TrainConfig};
use crate::episode::{EpisodeLog, run_episode};
use crate::error::TrainError;
use crate::learner::Learner;
use crate::validation::{Score, Validation, validate};

/// What training reports while it runs.
#[derive(Debug)]
pub enum TrainEvent<'a> {
    /// An episode ended.
    Episode(&'a EpisodeLog),
    /// A checkpoint was written.
    Checkpoint {
        /// Episodes done.
        episodes: usize,
        /// The ONNX policy written with it.
        policy: &'a Path,
    },
    /// The policy of a checkpoint was validated.
    Validation(&'a Validation),
}

/// Where training ended.
#[derive(Debug)]
pub struct TrainOutcome {
    /// The exported actor.
    pub policy: PathBuf,
    /// The last checkpoint.
    pub checkpoint: PathBuf,
    /// Every episode of this run.
    pub log: Vec<EpisodeLog>,
    /// The checkpoint policy that validated best (`best.onnx`), if validated.
    pub best: Option<PathBuf>,
    /// Every validation of this run.
    pub validations: Vec<Validation>,
}

/// Trains per `config`, writing checkpoints and `policy.onnx` into `out`; `resume` starts
/// from a checkpoint (`checkpoint.safetensors` with its `checkpoint.json`).
///
/// Settings that [`TrainConfig::validate`] refuses are refused before anything is
/// written. The same settings and seed give the same policy: every episode draws from a
/// stream of its own, so a resumed run draws what an uninterrupted one would (it is close
/// to, not bit-identical with, one: the optimiser's moments are not in the checkpoint).
pub fn train(
    config: &TrainConfig,
    out: &Path,
    resume: Option<&Path>,
    on_event: &mut dyn FnMut(TrainEvent<'_>),
) -> Result<TrainOutcome, TrainError> {
    config.validate()?;
    std::fs::create_dir_all(out).map_err(|source| TrainError::Io { path: out.to_owned(), source })?;
    let mut learner = Learner::new(config)?;
    let (first, best_score) = match resume {
        Some(ckpt) => learner.load(ckpt)?,
        None => (0, None),
    };
    let best = out.join("best.onnx");
    let have_best = best_score.is_some() && best.exists();
    let mut run =
        Run { out, best, have_best, best_score, log: Vec::new(), validations: Vec::new(), paths: None };
    let arenas = arenas(config)?;
    let started = Instant::now();
    for episode in first..config.episodes {
        let lr = config.lr * config.lr_decay.powi(episode as i32);
        learner.set_learning_rate(lr);
        let scenario = &arenas[episode % arenas.len()];
        learner.schedule_noise(episode)?;
        let entry = run_episode(&mut learner, config, scenario, episode, lr, started)?;
        on_event(TrainEvent::Episode(&entry));
        run.log.push(entry);
        let done = episode + 1;
        if done % config.checkpoint_every.max(1) == 0 || done == config.episodes {
            run.checkpoint(&learner, config, &arenas, done, on_event)?;
        }
    }
    let (checkpoint, policy) = match run.paths {
        Some(p) => p,
        None => learner.save(out, first, run.best_score)?,
    };
    Ok(TrainOutcome {
        policy,
        checkpoint,
        log: run.log,
        best: run.have_best.then_some(run.best),
        validations: run.validations,
    })
}

/// What a run has written and learnt about its checkpoints so far.
struct Run<'a> {
    /// The output directory.
    out: &'a Path,
    /// `best.onnx` in it.
    best: PathBuf,
    /// `best.onnx` is this run's or the resumed run's best.
    have_best: bool,
    /// The best validation score so far, the resumed run's included.
    best_score: Option<Score>,
    log: Vec<EpisodeLog>,
    validations: Vec<Validation>,
    /// The last checkpoint and policy written.
    paths: Option<(PathBuf, PathBuf)>,
}

impl Run<'_> {
    /// Validates the learner (if asked), writes the checkpoint after `done` episodes, and
    /// copies its policy to `best.onnx` if it validated best.
    fn checkpoint(
        &mut self,
        learner: &Learner,
        config: &TrainConfig,
        arenas: &[Scenario],
        done: usize,
        on_event: &mut dyn FnMut(TrainEvent<'_>),
    ) -> Result<(), TrainError> {
        let mut validation = None;
        if config.validation_episodes > 0 {
            let mut v = validate(learner, config, arenas, done)?;
            v.best = self.best_score.is_none_or(|b| v.score().beats(&b));
            if v.best {
                self.best_score = Some(v.score());
            }
            validation = Some(v);
        }
        let (ckpt, policy) = learner.save(self.out, done, self.best_score)?;
        on_event(TrainEvent::Checkpoint { episodes: done, policy: &policy });
        if let Some(v) = validation {
            if v.best {
                std::fs::copy(&policy, &self.best)
                    .map_err(|source| TrainError::Io { path: self.best.clone(), source })?;
                self.have_best = true;
            }
            on_event(TrainEvent::Validation(&v));
            self.validations.push(v);
        }
        self.paths = Some((ckpt, policy));
        Ok(())
    }
}

/// The arenas of `config`, loaded, with obstacles resized where asked.
pub fn arenas(config: &TrainConfig) -> Result<Vec<Scenario>, TrainError> {
    let mut out = Vec::with_capacity(config.arenas.len());
    for name in &config.arenas {
        let mut s = Scenario::load(name)?;
        if let Some(r) = config.obstacle_radius {
            for o in &mut s.obstacles {
                if let rpf_kinematic::scenario::ObstacleSpec::Circle { radius, .. } = o {
                    *radius = r;
                }
            }
        }
        out.push(s);
    }
    if out.is_empty() {
        return Err(ConfigError::NoArena.into());
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::TrainMethod;

    #[test]
    fn vanilla_ppo_trains_among_small_obstacles() {
        let a = arenas(&TrainConfig::paper(TrainMethod::Ppo)).unwrap();
        assert_eq!(a[0].name, "arena-dense-6");
        assert!(a[0].obstacles.iter().all(
            |o| matches!(o, rpf_kinematic::scenario::ObstacleSpec::Circle { radius, .. } if *radius == 0.1)
        ));
        let r = arenas(&TrainConfig::paper(TrainMethod::Rpf)).unwrap();
        assert!(r[0].obstacles.iter().all(
            |o| matches!(o, rpf_kinematic::scenario::ObstacleSpec::Circle { radius, .. } if *radius == 0.5)
        ));
    }
}
