//! Validation: the noise-free policy of a checkpoint, the one `policy.onnx` exports,
//! flown on fixed layouts of every arena, and the score that picks `best.onnx`.

use rpf_kinematic::Scenario;
use rpf_planner::Command;
use serde::{Deserialize, Serialize};

use crate::config::TrainConfig;
use crate::env::TrainEnv;
use crate::episode::episode_rng;
use crate::error::TrainError;
use crate::learner::Learner;

/// The noise-free policy of one checkpoint on the validation episodes: fixed layouts of
/// every arena, drawn from a stream of their own, the same at every checkpoint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Validation {
    /// Episodes of training done.
    pub episodes: usize,
    /// Undiscounted return per robot, averaged over robots and episodes.
    pub return_mean: f32,
    /// Validation episodes in which every robot arrived and none collided.
    pub successes: usize,
    /// Validation episodes flown.
    pub runs: usize,
    /// Collisions (robot–robot and robot–obstacle) over all of them.
    pub collisions: usize,
    /// This checkpoint is the best validated so far (see [`Validation::score`]) and is
    /// `best.onnx`.
    pub best: bool,
}

impl Validation {
    /// What ranks checkpoints: solved episodes first, the return only among equals.
    ///
    /// The return alone can rank a policy that orbits its goal above one that arrives:
    /// R_p pays about 1 per step near the goal (docs/training.md, finding 13).
    pub fn score(&self) -> Score {
        Score { successes: self.successes, return_mean: self.return_mean }
    }
}

/// A checkpoint's rank by validation: [`Validation::score`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Score {
    /// Validation episodes solved.
    pub successes: usize,
    /// Return per robot.
    pub return_mean: f32,
}

impl Score {
    /// Solves more episodes, or as many with a higher return.
    pub fn beats(&self, other: &Score) -> bool {
        (self.successes, self.return_mean) > (other.successes, other.return_mean)
    }
}

/// Salt of the validation layouts' stream, apart from every training episode's.
const VALIDATION_STREAM: u64 = 0x5641_4C49_4441_5445;

/// Flies `config.validation_episodes` episodes per arena with the noise-free policy, the
/// one `policy.onnx` exports; it does not touch the learner or the training streams, so
/// validating changes nothing about the policy trained.
pub(crate) fn validate(
    learner: &Learner,
    config: &TrainConfig,
    arenas: &[Scenario],
    episodes: usize,
) -> Result<Validation, TrainError> {
    let kind = config.method.kind();
    let (mut total, mut robots_runs, mut successes, mut runs, mut collisions) = (0.0f64, 0usize, 0, 0, 0);
    for (a, scenario) in arenas.iter().enumerate() {
        for k in 0..config.validation_episodes {
            let mut rng = episode_rng(config.seed ^ VALIDATION_STREAM, a * 1000 + k);
            let layout = scenario.layout(rand::Rng::random(&mut rng))?;
            let mut env = TrainEnv::new(&layout, scenario.dt, kind, config.reward(), config.steps);
            let n = env.len();
            let (mut arrived, mut hits) = (0usize, 0usize);
            for _ in 0..config.steps {
                let mut commands: Vec<Option<Command>> = vec![None; n];
                for (i, c) in commands.iter_mut().enumerate() {
                    if env.is_active(i) {
                        let (obs, nearest) = env.observe(i);
                        let mu = learner.fast.forward_raw(&obs);
                        *c = Some(env.command(i, nearest.as_ref(), &kind.squash(&mu)));
                    }
                }
                for o in env.step(&commands).into_iter().flatten() {
                    total += f64::from(o.reward);
                    arrived += usize::from(o.arrived);
                    hits += usize::from(o.hit_robot) + usize::from(o.hit_obstacle);
                }
                if env.finished() {
                    break;
                }
            }
            robots_runs += n;
            runs += 1;
            successes += usize::from(arrived == n && hits == 0);
            collisions += hits;
        }
    }
    Ok(Validation {
        episodes,
        return_mean: (total / robots_runs.max(1) as f64) as f32,
        successes,
        runs,
        collisions,
        best: false,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checkpoints_rank_by_episodes_solved_then_return() {
        let score = |successes, return_mean| Score { successes, return_mean };
        // The shipped PPO run's validation at episodes 950 and 900 (finding 13): the higher
        // return solves far fewer episodes.
        assert!(score(33, 743.4).beats(&score(12, 762.5)));
        assert!(!score(12, 762.5).beats(&score(33, 743.4)));
        assert!(score(50, 746.7).beats(&score(50, 720.2)));
        assert!(!score(50, 720.2).beats(&score(50, 720.2)), "a tie keeps the earlier checkpoint");
    }
}
