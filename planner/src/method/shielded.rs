//! Any method with the safety layer under it.

use crate::geometry::Vec2;
use crate::params::Params;
use crate::shield::{Shield, ShieldError, ShieldOptions};
use crate::situation::Situation;

use super::{Command, Info, Method};

/// Any method with the safety layer under it, for comparing methods with and without it.
#[derive(Clone, Debug)]
pub struct Shielded<M> {
    inner: M,
    shield: Shield,
}

impl<M: Method> Shielded<M> {
    /// `inner`, filtered.
    pub fn new(inner: M, options: ShieldOptions) -> Result<Self, ShieldError> {
        Ok(Shielded { inner, shield: Shield::new(options)? })
    }

    /// The method under the filter, to steer it (tests script it).
    pub fn inner_mut(&mut self) -> &mut M {
        &mut self.inner
    }
}

impl<M: Method> Method for Shielded<M> {
    fn plan(&mut self, params: &Params, s: &Situation<'_>) -> Command {
        let c = self.inner.plan(params, s);
        let velocity = self.shield.filter(params, s, c.velocity);
        let info = Info { shielded: self.shield.acted(), ..c.info };
        Command::flying(&s.me, velocity, info)
    }

    fn reserve(&mut self, robots: usize) {
        self.inner.reserve(robots);
    }

    fn way(&self, robot: usize) -> &[Vec2] {
        self.inner.way(robot)
    }
}
