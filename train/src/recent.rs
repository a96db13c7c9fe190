//! The figures of the last few episodes, for a progress display: one episode's return and
//! success swing with its arena and its noise, so a run is followed by their recent means.

use std::collections::VecDeque;

use crate::EpisodeLog;

/// The episodes [`Recent`] keeps by default, as the training curve's window.
pub const RECENT_EPISODES: usize = 20;

/// The means of the last [`Recent::capacity`] episodes pushed.
#[derive(Clone, Debug)]
pub struct Recent {
    capacity: usize,
    /// (return per robot, success, collisions with robots and obstacles), oldest first.
    window: VecDeque<(f32, bool, usize)>,
}

/// The means over a [`Recent`] window.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RecentMeans {
    /// Mean return per robot.
    pub return_mean: f32,
    /// Share of the episodes that succeeded, 0 to 1.
    pub success_rate: f32,
    /// Mean collisions per episode, with robots and obstacles.
    pub collisions: f32,
}

impl Default for Recent {
    fn default() -> Self {
        Recent::new(RECENT_EPISODES)
    }
}

impl Recent {
    /// An empty window of `capacity` episodes (at least one).
    pub fn new(capacity: usize) -> Self {
        let capacity = capacity.max(1);
        // Grown as episodes come: a capacity from a caller is not an allocation to make up front.
        Recent { capacity, window: VecDeque::new() }
    }

    /// The episodes the window holds at most.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Adds `log`, dropping the oldest episode beyond the capacity, and returns the means.
    pub fn push(&mut self, log: &EpisodeLog) -> RecentMeans {
        self.window.push_back((log.return_mean, log.success, log.collisions_robot + log.collisions_obstacle));
        if self.window.len() > self.capacity {
            self.window.pop_front();
        }
        let n = self.window.len() as f32;
        RecentMeans {
            return_mean: self.window.iter().map(|e| e.0).sum::<f32>() / n,
            success_rate: self.window.iter().filter(|e| e.1).count() as f32 / n,
            collisions: self.window.iter().map(|e| e.2 as f32).sum::<f32>() / n,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_means_are_over_the_last_episodes_only() {
        let mut recent = Recent::new(2);
        let mut log = crate::log_file::tests::entry(0);
        log.return_mean = 4.0;
        assert_eq!(recent.push(&log), RecentMeans { return_mean: 4.0, success_rate: 1.0, collisions: 1.0 });
        log.return_mean = 2.0;
        log.success = false;
        log.collisions_robot = 2;
        assert_eq!(recent.push(&log), RecentMeans { return_mean: 3.0, success_rate: 0.5, collisions: 2.0 });
        log.return_mean = 0.0;
        assert_eq!(recent.push(&log), RecentMeans { return_mean: 1.0, success_rate: 0.0, collisions: 3.0 });
        assert_eq!((Recent::default().capacity(), Recent::new(0).capacity()), (20, 1));
    }
}
