use super::*;
use rpf_planner::PolicyWeights;

fn planner(method: &str) -> Planner {
    let text = crate::testkit::edit("method = \"apf\"", &format!("method = \"{method}\""));
    crate::check_str(&text, "t.toml").fleet.unwrap().planner
}

fn policy(kind: rpf_planner::PolicyKind) -> Option<Arc<FastPolicy>> {
    let mut w = PolicyWeights::random(kind, 0);
    w.log_std = Some([-1.5; 2]);
    Some(Arc::new(FastPolicy::new(&w)))
}

#[test]
fn the_configured_method_needs_the_right_policy() {
    use rpf_planner::PolicyKind::{Gains, Turn};
    assert!(method_with_policy(&planner("apf"), None).is_ok());
    assert!(method_with_policy(&planner("orca"), policy(Gains)).is_ok());
    assert!(method_with_policy(&planner("rpf"), policy(Gains)).is_ok());
    assert!(method_with_policy(&planner("ppo"), policy(Turn)).is_ok());
    let e = method_with_policy(&planner("rpf"), None).err().unwrap();
    assert_eq!(e.to_string(), "method rpf needs a trained policy and none was given");
    let e = method_with_policy(&planner("ppo"), policy(Gains)).err().unwrap();
    assert_eq!(
        e.to_string(),
        "the shipped policy ppo.onnx: the ppo method needs a `turn` policy, got a `gains` one"
    );
}

#[test]
fn sampled_gains_need_a_policy_that_records_its_noise() {
    let p = planner("rpf");
    assert!(matches!(p.gains, crate::Gains::Sampled { .. }), "sampled is the default");
    let bare = Some(Arc::new(FastPolicy::new(&PolicyWeights::random(rpf_planner::PolicyKind::Gains, 0))));
    let e = method_with_policy(&p, bare.clone()).err().unwrap();
    assert!(matches!(e, MethodError::Sampling { source: SamplingError::NoNoise, .. }), "{e:?}");
    let msg = e.to_string();
    assert!(msg.contains("rpf.onnx") && msg.contains("gains = \"mean\""), "{msg}");
    let mean = Planner { gains: crate::Gains::Mean, ..p };
    assert!(method_with_policy(&mean, bare).is_ok());
}

/// The method of `p` flying its policy, loaded as the binary loads it (a file that cannot
/// be loaded is rpf-policy's error, tested there).
fn configured(p: &Planner) -> Result<Box<dyn Method + Send>, MethodError> {
    method_with_policy(p, rpf_policy::policy_for(p.method, &p.policy).expect("the policy loads"))
}

#[test]
fn the_default_policy_is_the_shipped_one_loaded_and_checked() {
    for (method, kind) in [("rpf", rpf_planner::PolicyKind::Gains), ("ppo", rpf_planner::PolicyKind::Turn)] {
        let p = planner(method);
        assert_eq!(p.policy, PolicySource::Shipped(rpf_planner::Shipped::of_kind(kind)));
        assert!(configured(&p).is_ok(), "{method} flies its shipped policy");
    }
    // The shipped policy of the other kind is refused like a file, naming it.
    let p = Planner { policy: PolicySource::Shipped(rpf_planner::Shipped::Ppo), ..planner("rpf") };
    let e = configured(&p).err().unwrap();
    assert!(e.to_string().starts_with("the shipped policy ppo.onnx: "), "{e}");
}
