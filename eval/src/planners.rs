//! The methods an evaluation runs, the policies they need, and how the report describes
//! them.

use std::sync::Arc;

use rpf_planner::{
    Apf, FastPolicy, Gains, Method, MethodBuilder, MethodName, OrcaOptions, PolicyKind, PolicySource,
    RpfOptions, SamplingError, ShieldOptions, Shielded, Shipped,
};
use rpf_policy::{Load, PolicyError};

use crate::{EvalError, Settings};

/// The methods to run and the policies they need, loaded once before the first run.
pub(crate) struct Planners {
    pub(crate) methods: Vec<MethodName>,
    rpf: Option<(PolicySource, Arc<FastPolicy>)>,
    ppo: Option<(PolicySource, Arc<FastPolicy>)>,
    /// How RPF reads its gains; each run seeds its draws with the run's seed.
    gains: Gains,
    /// The safety layer under every method.
    shield: bool,
}

impl Planners {
    /// The settings' methods (all five when none is named), sorted and without repeats,
    /// with their policies loaded and checked.
    pub(crate) fn resolve(settings: &Settings) -> Result<Self, EvalError> {
        let mut methods =
            if settings.methods.is_empty() { MethodName::ALL.to_vec() } else { settings.methods.clone() };
        methods.sort();
        methods.dedup();
        let mut planners = Planners {
            methods: Vec::new(),
            rpf: None,
            ppo: None,
            gains: settings.gains,
            shield: settings.shield,
        };
        for m in methods {
            let (given, kind) = match m {
                MethodName::Rpf | MethodName::RpfPaper => (&settings.policy, PolicyKind::Gains),
                MethodName::Ppo => (&settings.ppo_policy, PolicyKind::Turn),
                MethodName::Apf | MethodName::Orca => {
                    planners.methods.push(m);
                    continue;
                }
            };
            let slot = if m == MethodName::Ppo { &mut planners.ppo } else { &mut planners.rpf };
            // rpf and rpf-paper share one policy: load it once.
            if slot.is_none() {
                let source =
                    given.clone().map_or(PolicySource::Shipped(Shipped::of_kind(kind)), PolicySource::File);
                let policy = open_policy(&source, kind)?;
                let sampled = matches!(settings.gains, Gains::Sampled { .. });
                if m != MethodName::Ppo && sampled && policy.log_std().is_none() {
                    // Refused here, before any run, rather than in the first one.
                    return Err(EvalError::NoNoise { policy: source, source: SamplingError::NoNoise });
                }
                *slot = Some((source, policy));
            }
            planners.methods.push(m);
        }
        if planners.methods.is_empty() {
            return Err(EvalError::NoMethod);
        }
        Ok(planners)
    }

    /// The planner of one run: `seed` also seeds RPF's sampled gains, for a scenario that
    /// ticks every `tick_s`. Eval flies every method with its defaults (the kinematic
    /// world follows a command at once, so `rpf` keeps the shield's default margins).
    pub(crate) fn build(
        &self,
        method: MethodName,
        seed: u64,
        tick_s: f64,
    ) -> Result<Box<dyn Method>, EvalError> {
        let policy = match method {
            MethodName::Rpf | MethodName::RpfPaper => self.rpf.as_ref(),
            MethodName::Ppo => self.ppo.as_ref(),
            MethodName::Apf | MethodName::Orca => None,
        };
        let mut builder = MethodBuilder::new(method, tick_s);
        builder.gains(self.gains.with_seed(seed));
        let planner: Box<dyn Method> = builder
            .build(policy.map(|(_, p)| p.clone()))
            .map_err(|source| EvalError::Build { method, seed, source })?;
        // `rpf` has the safety layer already: a second one over it would change its runs.
        Ok(if self.shield && method != MethodName::Rpf {
            Box::new(
                Shielded::new(planner, ShieldOptions::default().with_step(tick_s))
                    .map_err(EvalError::Shield)?,
            )
        } else {
            planner
        })
    }

    /// One line per method on how it was configured, for the report.
    pub(crate) fn describe(&self) -> Vec<String> {
        self.methods
            .iter()
            .map(|m| match m {
                MethodName::Apf => {
                    let apf = Apf::default();
                    format!("apf: vanilla APF, η = {}, λ = {}, no wall-following", apf.eta, apf.lambda)
                }
                MethodName::Orca => {
                    let o = OrcaOptions::default();
                    format!(
                        "orca: dodgy_2d ORCA, time horizon {} s, obstacle horizon {} s, neighbours within \
                         d_r, circles as circumscribed {}-gons",
                        o.time_horizon, o.obstacle_time_horizon, o.circle_sides
                    )
                }
                MethodName::Rpf | MethodName::RpfPaper => self.describe_rpf(*m),
                MethodName::Ppo => {
                    format!("ppo: {}", self.ppo.as_ref().map_or("policy ?".into(), |p| describe_policy(&p.0)))
                }
            })
            .chain(self.shield.then(|| {
                let o = ShieldOptions::default();
                format!(
                    "--shield: every method above runs over the safety layer (margins {} m / {} m, γ = {})",
                    o.robot_margin_m, o.obstacle_margin_m, o.closing_rate
                )
            }))
            .collect()
    }

    /// The line of `rpf` or `rpf-paper`: the policy, its gains, and `rpf`'s additions.
    fn describe_rpf(&self, m: MethodName) -> String {
        let (path, policy) = match &self.rpf {
            Some((source, policy)) => (describe_policy(source), policy.log_std()),
            None => ("policy ?".into(), None),
        };
        let gains = match (self.gains, policy) {
            (Gains::Sampled { correlation_s, .. }, Some(log_std)) => format!(
                "gains sampled from its Gaussian (σ = {:.3}, {:.3} on the raw outputs), correlated over {} s",
                log_std[0].exp(),
                log_std[1].exp(),
                correlation_s
            ),
            _ => "gains its mean".to_owned(),
        };
        if m == MethodName::Rpf {
            let o = RpfOptions::default();
            format!(
                "rpf: {path}, {gains}; goal relief within {} m, detour of {:.0}° after {} s without {} m of \
                 progress, rules for passages under {} m (keeping right on meeting a robot; in single file \
                 giving way, both walls repelling), guidance {} (ways {} m clear beyond the obstacle margin), \
                 one direction at a time through passages up to {} m wider than single file, queued by \
                 arrival at the mouth {}, inner goals first where goals are packed {}, safety layer \
                 (margins {} m / {} m, γ = {})",
                o.goal_relief_m,
                o.detour_rad.to_degrees(),
                o.stall_s,
                o.progress_m,
                o.passage_m,
                if o.guidance { "on" } else { "off" },
                o.guidance_clearance_m,
                o.one_way_m,
                if o.traffic { "(on)" } else { "(off)" },
                if o.arrival_order { "(on)" } else { "(off)" },
                o.shield.robot_margin_m,
                o.shield.obstacle_margin_m,
                o.shield.closing_rate
            )
        } else {
            format!("rpf-paper: {path}, {gains}")
        }
    }
}

/// How the report names a policy: "policy FILE", or "the shipped policy rpf.onnx".
fn describe_policy(source: &PolicySource) -> String {
    match source {
        PolicySource::Shipped(s) => s.to_string(),
        PolicySource::File(path) => format!("policy {}", path.display()),
    }
}

/// The policy `source` names, refused unless of `kind`.
fn open_policy(source: &PolicySource, kind: PolicyKind) -> Result<Arc<FastPolicy>, EvalError> {
    let loaded = source.load()?;
    if loaded.weights.kind != kind {
        return Err(PolicyError::WrongKind {
            path: loaded.path.clone(),
            expected: kind.name(),
            found: loaded.weights.kind.name(),
        }
        .into());
    }
    Ok(Arc::new(loaded.fast))
}
