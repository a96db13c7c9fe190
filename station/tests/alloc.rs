//! Proof that the station's planner tick allocates nothing once built, with the RPF, APF
//! and PPO methods, through takeoff, flight, arrival, events and a failsafe landing.
//!
//! As planner/tests/alloc.rs: the counting global allocator of `rpf_testkit::alloc` wraps
//! the system one and counts every allocation and reallocation per thread, so other tests
//! running on other threads do not disturb the count.

mod support;

use std::sync::Arc;

use rpf_planner::{FastPolicy, Method, MethodName, PolicyKind, PolicyWeights};
use rpf_station::{Action, Phase, method_with_policy};
use rpf_testkit::alloc::{Counting, allocations_in};
use support::{LoopHarness, six};

#[global_allocator]
static GLOBAL: Counting = Counting;

const TICKS: usize = 300;

/// What the measured ticks went through.
#[derive(Debug, Default)]
struct Seen {
    flown: usize,
    arrived: bool,
    events: usize,
    landed: bool,
}

/// Six drones flown for [`TICKS`] ticks from the construction of the tick on, counting the
/// allocations of the planner ticks only (the simulated world around them allocates
/// freely): takeoff, flight, arrival for some, a low battery on every drone from tick 100
/// (an event per drone per tick), and drone 5's turning critical at tick 200 (a landing
/// through its mission).
fn tick_allocations<M: Method>(method: M) -> (usize, Seen) {
    let mut f = LoopHarness::new(six("apf"), method);
    let mut seen = Seen::default();
    let mut allocations = 0;
    for k in 0..TICKS {
        if k == 100 {
            f.batteries.iter_mut().for_each(|b| *b = Some(3.75));
        }
        if k == 200 {
            f.batteries[5] = Some(3.6);
        }
        f.before_tick();
        allocations += allocations_in(|| f.tick()).0;
        seen.events += f.planning.events().len();
        for a in f.planning.actions() {
            seen.flown += usize::from(matches!(a, Action::Fly(_)));
            seen.landed |= matches!(a, Action::Land(_));
        }
        seen.arrived |= f.missions.iter().any(|m| m.phase() == Phase::Holding);
        f.after_tick();
    }
    (allocations, seen)
}

fn method(name: MethodName, kind: Option<PolicyKind>) -> Box<dyn Method + Send> {
    let mut planner = six("apf").planner;
    planner.method = name;
    // With its training noise, so RPF flies the default, sampled gains.
    let policy = kind.map(|k| {
        let mut w = PolicyWeights::random(k, 5);
        w.log_std = Some([-1.5; 2]);
        Arc::new(FastPolicy::new(&w))
    });
    method_with_policy(&planner, policy).unwrap()
}

fn assert_allocation_free(name: MethodName, kind: Option<PolicyKind>) {
    let (n, seen) = tick_allocations(method(name, kind));
    assert_eq!(n, 0, "{n} allocations in {TICKS} {name} ticks: {seen:?}");
    assert!(seen.flown > TICKS && seen.events >= 6 * 100 && seen.landed, "{name}: {seen:?}");
    // A random turn policy wanders; the field methods bring some drone home in 30 s.
    assert!(seen.arrived || name == MethodName::Ppo, "{name}: no drone arrived: {seen:?}");
}

#[test]
fn rpf_ticks_allocate_nothing() {
    assert_allocation_free(MethodName::Rpf, Some(PolicyKind::Gains));
}

#[test]
fn apf_ticks_allocate_nothing() {
    assert_allocation_free(MethodName::Apf, None);
}

#[test]
fn ppo_ticks_allocate_nothing() {
    assert_allocation_free(MethodName::Ppo, Some(PolicyKind::Turn));
}

/// ORCA (a baseline) allocates inside `dodgy_2d`: the same harness sees it, so the zeros
/// above are not an artefact of the measurement.
#[test]
fn orca_ticks_do_allocate() {
    let (n, seen) = tick_allocations(method(MethodName::Orca, None));
    assert!(n >= TICKS, "{n} allocations in {TICKS} ORCA ticks: {seen:?}");
}
