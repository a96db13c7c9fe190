//! Frame gaps, rate and latency of a stream of [`PoseFrame`]s.

use crate::PoseFrame;

/// Running statistics over the frames of one stream. Feed every frame to [`Self::observe`].
///
/// Two latencies are kept apart because only one can be measured without clock sync:
/// - *server latency*: Motive's own, mid-exposure → transmit, on the server's clock (exact);
/// - *receive delay*: how much later than its transmit time a frame arrived, **relative to
///   the quickest frame seen so far** (local receive time − server transmit time, minus the
///   minimum of that difference). The constant network delay cancels out; what is left is
///   jitter and queueing, which is what delays a pose beyond Motive's figure.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FrameStats {
    /// Frames observed.
    pub frames: u64,
    /// Frames missing between observed ones (sum of frame-number jumps beyond 1).
    pub gap_frames: u64,
    /// Times the frame number went backwards or repeated (Motive restarted, or reordering).
    /// A [`crate::NatNetSession`] drops duplicate and older frames before they get here, so there
    /// this counts its resyncs on a restarted numbering.
    pub out_of_order: u64,
    /// Largest single gap, in frames.
    pub max_gap: u64,
    first: Option<Seen>,
    last: Option<Seen>,
    server_latency: Mean,
    min_offset: Option<f64>,
    receive_delay: Mean,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Seen {
    frame: i32,
    received: f64,
}

#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Mean {
    n: u64,
    sum: f64,
    max: f64,
}

impl Mean {
    fn add(&mut self, v: f64) {
        self.n += 1;
        self.sum += v;
        self.max = self.max.max(v);
    }

    fn mean(&self) -> Option<f64> {
        (self.n > 0).then(|| self.sum / self.n as f64)
    }
}

impl FrameStats {
    /// Adds one frame.
    pub fn observe(&mut self, frame: &PoseFrame) {
        let now = Seen { frame: frame.frame_number, received: frame.received.as_secs_f64() };
        if let Some(last) = self.last {
            let delta = i64::from(now.frame) - i64::from(last.frame);
            if delta <= 0 {
                self.out_of_order += 1;
            } else if delta > 1 {
                let gap = (delta - 1) as u64;
                self.gap_frames += gap;
                self.max_gap = self.max_gap.max(gap);
            }
        }
        self.first.get_or_insert(now);
        self.last = Some(now);
        self.frames += 1;
        if let (Some(lat), Some(mid)) = (frame.server_latency, frame.mid_exposure) {
            self.server_latency.add(lat);
            let offset = now.received - (mid + lat);
            let min = self.min_offset.map_or(offset, |m| m.min(offset));
            self.min_offset = Some(min);
            self.receive_delay.add(offset - min);
        }
    }

    /// Frames per second by receive time over the whole stream, `None` before two frames.
    pub fn receive_rate(&self) -> Option<f64> {
        let (first, last) = (self.first?, self.last?);
        let span = last.received - first.received;
        (self.frames > 1 && span > 0.0).then(|| (self.frames - 1) as f64 / span)
    }

    /// Fraction of frames lost, judged by frame numbers.
    pub fn loss_ratio(&self) -> f64 {
        let expected = self.frames + self.gap_frames;
        if expected == 0 { 0.0 } else { self.gap_frames as f64 / expected as f64 }
    }

    /// Mean and maximum server latency (mid-exposure → transmit), seconds.
    pub fn server_latency(&self) -> Option<(f64, f64)> {
        Some((self.server_latency.mean()?, self.server_latency.max))
    }

    /// Mean and maximum receive delay beyond the quickest frame, seconds (see the type docs).
    pub fn receive_delay(&self) -> Option<(f64, f64)> {
        Some((self.receive_delay.mean()?, self.receive_delay.max))
    }
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use super::*;

    fn frame(n: i32, received_s: f64, mid_s: f64) -> PoseFrame {
        PoseFrame {
            frame_number: n,
            timestamp: mid_s,
            mid_exposure: Some(mid_s),
            server_latency: Some(0.005),
            received: Duration::from_secs_f64(received_s),
            models_changed: false,
            bodies: Vec::new(),
        }
    }

    #[test]
    fn gaps_rate_and_latency() {
        let mut s = FrameStats::default();
        // 100 Hz; frames 3 and 4 lost; frame 5 arrives 2 ms later than the others.
        for (n, extra) in [(1, 0.0), (2, 0.0), (5, 0.002), (6, 0.0)] {
            let mid = f64::from(n) * 0.01;
            s.observe(&frame(n, 1000.0 + mid + 0.005 + 0.001 + extra, mid));
        }
        assert_eq!((s.frames, s.gap_frames, s.max_gap, s.out_of_order), (4, 2, 2, 0));
        assert!((s.loss_ratio() - 2.0 / 6.0).abs() < 1e-12);
        let rate = s.receive_rate().unwrap();
        assert!((rate - 3.0 / 0.05).abs() < 1e-6, "{rate}");
        let (mean, max) = s.server_latency().unwrap();
        assert!((mean - 0.005).abs() < 1e-12 && (max - 0.005).abs() < 1e-12);
        let (mean, max) = s.receive_delay().unwrap();
        assert!((max - 0.002).abs() < 1e-9 && (mean - 0.0005).abs() < 1e-9, "{mean} {max}");
        s.observe(&frame(6, 1001.0, 0.06));
        assert_eq!(s.out_of_order, 1);
    }
}
