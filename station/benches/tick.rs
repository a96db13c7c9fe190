//! One station planner tick (snapshot, planner, setpoints, safety filter, mission
//! hand-offs) at 10 and 50 drones in flight, per method. Figures in docs/station.md.

#[path = "../tests/support/mod.rs"]
mod support;

use std::hint::black_box;
use std::sync::Arc;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use rpf_planner::{FastPolicy, MethodName, PolicyKind, PolicyWeights};
use rpf_station::method_with_policy;
use support::{LoopHarness, ring};

/// `n` drones on a ring whose spacing stays about 0.5 m, each bound for its antipode, two
/// seconds into the flight: every drone is planned and most see each other within d_r.
fn flight(n: usize, method: MethodName) -> LoopHarness<Box<dyn rpf_planner::Method + Send>> {
    let mut fleet = ring(n, (n as f64 * 0.08).max(2.0));
    fleet.planner.method = method;
    let kind = match method {
        MethodName::Rpf => Some(PolicyKind::Gains),
        MethodName::Ppo => Some(PolicyKind::Turn),
        _ => None,
    };
    // With its training noise, so RPF flies the default, sampled gains.
    let policy = kind.map(|k| {
        let mut w = PolicyWeights::random(k, 1);
        w.log_std = Some([-1.5; 2]);
        Arc::new(FastPolicy::new(&w))
    });
    let planner = method_with_policy(&fleet.planner, policy).expect("a method for the ring");
    let mut f = LoopHarness::new(fleet, planner);
    f.take_off();
    f.run_until(2.0, |_| false);
    f
}

fn tick(c: &mut Criterion) {
    let mut group = c.benchmark_group("tick");
    for method in [MethodName::Rpf, MethodName::Apf, MethodName::Orca] {
        for n in [10, 50] {
            let mut f = flight(n, method);
            group.bench_with_input(BenchmarkId::new(method.as_str(), n), &n, |b, _| {
                b.iter(|| {
                    f.tick();
                    black_box(f.planning.actions());
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, tick);
criterion_main!(benches);
