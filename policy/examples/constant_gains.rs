//! Writes a policy file whose gains are the same whatever the drone sees: RPF flown with it
//! is APF with soft wall-following, and where no obstacle is near, vanilla APF itself. With
//! a log σ it is the control of docs/rpf.md, "Sampled gains": the same draws, no learning.
//!
//! `cargo run --release -p rpf-policy --example constant_gains -- ETA LAMBDA OUT.onnx [LOG_STD]`

use std::error::Error;
use std::path::Path;

use rpf_planner::policy::{ETA_MAX, LAMBDA_MAX};
use rpf_planner::{PolicyKind, PolicyWeights};
use rpf_policy::save_policy;

fn main() -> Result<(), Box<dyn Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [eta, lambda, out, rest @ ..] = args.as_slice() else {
        return Err("usage: constant_gains ETA LAMBDA OUT.onnx [LOG_STD]".into());
    };
    let number = |name: &str, s: &str| s.parse::<f64>().map_err(|e| format!("{name} {s:?}: {e}"));
    let (eta, lambda) = (number("ETA", eta)?, number("LAMBDA", lambda)?);
    // The sigmoid's inverse: the raw output whose squashed value is the gain.
    let raw = |gain: f64, max: f64, name: &str| -> Result<f32, String> {
        let p = gain / max;
        if !(p > 0.0 && p < 1.0) {
            return Err(format!("{name} = {gain} must lie strictly between 0 and {max}"));
        }
        Ok((p / (1.0 - p)).ln() as f32)
    };
    let mut w = PolicyWeights::random(PolicyKind::Gains, 0);
    w.output.weight.iter_mut().for_each(|v| *v = 0.0);
    w.output.bias = vec![raw(eta, ETA_MAX, "ETA")?, raw(lambda, LAMBDA_MAX, "LAMBDA")?];
    if let Some(log_std) = rest.first() {
        let l = number("LOG_STD", log_std)? as f32;
        w.log_std = Some([l, l]);
    }
    save_policy(Path::new(out), &w)?;
    println!("wrote {out}: η = {eta}, λ = {lambda} everywhere");
    Ok(())
}
