//! The scene of `rpf mocap serve` from its flags: `--body NAME=X,Y,Z` and
//! `--occlude NAME=FROM-UNTIL`, parsed into the [`SceneBody`]s and [`Occlusion`]s the
//! simulated Motive streams.
//!
//! Beside the simulated Motive so that a spec's form changes with what it configures. A
//! refusal is a typed error whose message names the flag and the spec as typed, so the
//! binary only reports it as a usage error.

use std::time::Duration;

use super::{Occlusion, SceneBody};
use crate::range;

/// A `--body` spec that is not `NAME=X,Y,Z`: no name, not three numbers, or one not finite.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("--body {spec}: expected NAME=X,Y,Z (metres)")]
pub struct BodySpecError {
    /// The spec as typed.
    pub spec: String,
}

/// An `--occlude` spec that could not be used.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("--occlude {spec}: {problem}")]
pub struct OcclusionSpecError {
    /// The spec as typed.
    pub spec: String,
    /// What is wrong with it.
    pub problem: OcclusionProblem,
}

/// What is wrong with an `--occlude` spec.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum OcclusionProblem {
    /// No `=`.
    #[error("expected NAME=FROM-UNTIL")]
    Form,
    /// No body of the scene has that name.
    #[error("no --body of that name")]
    UnknownBody,
    /// No `-` between the times.
    #[error("expected FROM-UNTIL in seconds")]
    Window,
    /// A time is not seconds from 0 to a day.
    #[error("FROM and UNTIL must be seconds from 0 to a day (86400)")]
    Seconds,
}

/// `--body NAME=X,Y,Z`: a body named NAME with streaming ID `id`, at (X, Y, Z) metres, Z-up.
pub fn body(spec: &str, id: i32) -> Result<SceneBody, BodySpecError> {
    let bad = || BodySpecError { spec: spec.to_owned() };
    let (name, xyz) = spec.split_once('=').ok_or_else(bad)?;
    let v: Vec<f32> =
        xyz.split(',').map(|c| c.trim().parse()).collect::<Result<_, _>>().map_err(|_| bad())?;
    let [x, y, z] = v[..] else { return Err(bad()) };
    if name.is_empty() || ![x, y, z].iter().all(|c| c.is_finite()) {
        return Err(bad());
    }
    Ok(SceneBody::at(id, name, [x, y, z]))
}

/// `--occlude NAME=FROM-UNTIL`: the body of `bodies` named NAME is hidden from FROM until
/// UNTIL seconds after the start (each from 0 to a day, so the `Duration` cannot overflow).
pub fn occlusion(spec: &str, bodies: &[SceneBody]) -> Result<Occlusion, OcclusionSpecError> {
    let bad = |problem| OcclusionSpecError { spec: spec.to_owned(), problem };
    let (name, window) = spec.split_once('=').ok_or_else(|| bad(OcclusionProblem::Form))?;
    let body = bodies.iter().find(|b| b.name == name).ok_or_else(|| bad(OcclusionProblem::UnknownBody))?;
    let (from, until) = window.split_once('-').ok_or_else(|| bad(OcclusionProblem::Window))?;
    let secs = |s: &str| range::seconds(s).ok().map(Duration::from_secs_f64);
    let (Some(from), Some(until)) = (secs(from), secs(until)) else {
        return Err(bad(OcclusionProblem::Seconds));
    };
    Ok(Occlusion { id: body.id, from, until })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_body_is_a_name_and_three_finite_metres() {
        let b = body("cf1=0.5, -0.25,1", 3).unwrap();
        assert_eq!((b.id, b.name.as_str(), b.position), (3, "cf1", [0.5, -0.25, 1.0]));
        for bad in ["cf1", "cf1=1,2", "=1,2,3", "cf1=1,2,x", "cf1=1,2,3,4", "cf1=1e39,0,0", "cf1=NaN,0,0"] {
            assert_eq!(
                body(bad, 1).unwrap_err().to_string(),
                format!("--body {bad}: expected NAME=X,Y,Z (metres)")
            );
        }
    }

    #[test]
    fn an_occlusion_names_a_body_and_a_window_of_seconds() {
        let bodies = [SceneBody::at(1, "cf1", [0.0; 3]), SceneBody::at(2, "cf2", [0.0; 3])];
        let o = occlusion("cf2=0-0.25", &bodies).unwrap();
        assert_eq!((o.id, o.from, o.until), (2, Duration::ZERO, Duration::from_millis(250)));
        let message = |spec: &str| occlusion(spec, &bodies).unwrap_err().to_string();
        assert_eq!(message("cf2"), "--occlude cf2: expected NAME=FROM-UNTIL");
        assert_eq!(message("cf9=0-1"), "--occlude cf9=0-1: no --body of that name");
        assert_eq!(message("cf1=5"), "--occlude cf1=5: expected FROM-UNTIL in seconds");
        for bad in ["cf1=0-1e300", "cf1=x-1", "cf1=0-86401", "cf1=0-inf"] {
            assert_eq!(
                message(bad),
                format!("--occlude {bad}: FROM and UNTIL must be seconds from 0 to a day (86400)")
            );
        }
    }
}
