//! Does one robot gain by dodging less than the policy says? Flies a policy in an arena,
//! 40 layouts, with robot 0's λ (or, with `--all`, every robot's) multiplied by a factor,
//! and prints what the training reward pays robot 0 and the others (docs/training.md,
//! finding 17).
//!
//! `cargo run --release -p rpf-train --example lone_deviator -- POLICY ARENA FACTOR [--all]`

use std::error::Error;
use std::path::Path;

use rpf_kinematic::Scenario;
use rpf_planner::PolicyKind;
use rpf_policy::load_policy;
use rpf_train::env::TrainEnv;
use rpf_train::{TrainConfig, TrainMethod};

const LAYOUTS: u64 = 40;

fn main() -> Result<(), Box<dyn Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [policy, arena, factor, rest @ ..] = args.as_slice() else {
        return Err("usage: lone_deviator POLICY ARENA FACTOR [--all]".into());
    };
    let all = rest.iter().any(|a| a == "--all");
    let factor: f32 = factor.parse().map_err(|e| format!("FACTOR {factor:?}: {e}"))?;
    let policy = load_policy(Path::new(policy))?;
    if policy.weights.kind != PolicyKind::Gains {
        return Err(format!("{}: not an RPF (gains) policy", policy.path.display()).into());
    }
    let scenario = Scenario::load(arena)?;
    let reward = TrainConfig::paper(TrainMethod::Rpf).reward();
    let (mut own, mut own_turns, mut others, mut others_turns, mut contacts) = (0.0, 0.0, 0.0, 0.0, 0);
    for seed in 0..LAYOUTS {
        let layout = scenario.layout(seed)?;
        let mut env = TrainEnv::new(&layout, scenario.dt, PolicyKind::Gains, reward, scenario.max_steps);
        let n = env.len();
        let share = 1.0 / n.saturating_sub(1).max(1) as f64;
        for _ in 0..scenario.max_steps {
            let mut commands = vec![None; n];
            for (i, c) in commands.iter_mut().enumerate() {
                if env.is_active(i) {
                    let (obs, nearest) = env.observe(i);
                    let mut gains = PolicyKind::Gains.squash(&policy.fast.forward_raw(&obs));
                    if i == 0 || all {
                        gains[1] *= factor;
                    }
                    *c = Some(env.command(i, nearest.as_ref(), &gains));
                }
            }
            for (i, o) in env.step(&commands).into_iter().enumerate() {
                let Some(o) = o else { continue };
                if i == 0 {
                    own += f64::from(o.reward);
                    own_turns += f64::from(o.terms.turn);
                } else {
                    others += f64::from(o.reward) * share;
                    others_turns += f64::from(o.terms.turn) * share;
                }
                contacts += usize::from(o.hit_robot);
            }
            if env.finished() {
                break;
            }
        }
    }
    let k = LAYOUTS as f64;
    let who = if all { "every robot" } else { "robot 0" };
    println!(
        "{arena}, λ × {factor} for {who}: robot 0 earns {:.1} (turns {:.1}), each other robot {:.1} (turns {:.1}); {contacts} robot contacts in {LAYOUTS} runs",
        own / k,
        own_turns / k,
        others / k,
        others_turns / k
    );
    Ok(())
}
