//! One run of `rpf` on a scenario and seed, every robot's position, way and decision every
//! few seconds: `cargo run --release -p rpf-eval --example trace -- SCENARIO SEED
//! [EVERY_S]`. For looking into a failed run of a suite.

use std::sync::Arc;

use rpf_kinematic::run_episode;
use rpf_kinematic::scenario::Source;
use rpf_planner::{
    Command, Gains, Method, Params, PolicyKind, Rpf, RpfOptions, RpfPaper, Shipped, Situation,
};
use rpf_policy::Load;

/// `rpf`, printing what each robot decides every `every` ticks.
struct Logged {
    rpf: Rpf,
    every: usize,
    tick: usize,
    /// The last robot planned: a robot of no higher index begins the next tick.
    last: Option<usize>,
}

impl Method for Logged {
    fn plan(&mut self, params: &Params, s: &Situation<'_>) -> Command {
        if self.last.is_some_and(|l| s.robot <= l) {
            self.tick += 1;
        }
        self.last = Some(s.robot);
        let c = self.rpf.plan(params, s);
        if self.tick.is_multiple_of(self.every) {
            let way: Vec<String> =
                self.rpf.way(s.robot).iter().map(|p| format!("({:.2},{:.2})", p.x, p.y)).collect();
            // Robots within 0.5 m, where a stall usually is.
            let near: Vec<String> = s
                .others
                .iter()
                .filter(|o| (o.position - s.me.position).norm() < 0.5)
                .map(|o| format!("({:.3},{:.3})", o.position.x, o.position.y))
                .collect();
            println!(
                "{:6.1} s robot {:2} at ({:.3},{:.3}) v ({:.2},{:.2}) detour {} shielded {} way {} near {}",
                self.tick as f64 * 0.1,
                s.robot,
                s.me.position.x,
                s.me.position.y,
                c.velocity.x,
                c.velocity.y,
                c.info.detour,
                c.info.shielded,
                way.join(" "),
                near.join(" ")
            );
        }
        c
    }

    fn reserve(&mut self, robots: usize) {
        self.rpf.reserve(robots);
    }

    fn way(&self, robot: usize) -> &[rpf_planner::Vec2] {
        self.rpf.way(robot)
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let name = args.next().ok_or("usage: trace SCENARIO SEED [EVERY_S]")?;
    let seed: u64 = args.next().ok_or("a seed")?.parse()?;
    let every_s: f64 = args.next().map_or(Ok(5.0), |s| s.parse())?;
    let scenario = Source::resolve(&name)?.instance(seed)?;
    let policy = Arc::new(Shipped::of_kind(PolicyKind::Gains).load()?.fast);
    let sampling = Gains::default().with_seed(seed).sampling(&policy, scenario.dt)?;
    let rpf =
        Rpf::new(RpfPaper::with_sampling(policy, sampling)?, RpfOptions::default().with_step(scenario.dt))?;
    let every = ((every_s / scenario.dt).round() as usize).max(1);
    let mut method = Logged { rpf, every, tick: 0, last: None };
    let episode = run_episode(&scenario, seed, &mut method, false)?;
    println!("{name} seed {seed}: {:?}", episode.metrics);
    Ok(())
}
