//! Where the station loop's frames and ticks come from, and what time it is: the one thing
//! that differs between a flight (`rpf fly`, `rpf sim`) and a replay (`rpf replay`).
//!
//! A [`Timeline`] joins a pose source and a clock because in a replay they are one: the
//! recorded frames and ticks are the schedule the replay's clock follows. [`Wall`] reads a
//! clock (the system's or a dry run's world clock, sped up or not) and takes frames from a
//! NatNet client as they arrive, if there is one; [`Recorded`] plays a recording's frames
//! and ticks at their recorded station times, sped up or not. The loop itself
//! (`Station::fly`) is the same for both.

use std::collections::VecDeque;
use std::future::Future;
use std::pin::Pin;
use std::time::Duration;

use rpf_mocap::{Event, LiveClient, PoseFrame};
use rpf_station::duration::{MAX_SECONDS, bounded};
use tokio::time::{Instant, Interval, MissedTickBehavior, Sleep};

use rpf_record::{RecordedReport, RecordedTick};

use super::record::{RecordItem, RecordTx};

/// What a timeline says happens next.
pub(crate) enum Beat {
    /// A mocap frame, at its station time.
    Frame(f64, PoseFrame),
    /// A planner tick.
    Tick(f64),
    /// Something for the operator's log (Motive answered).
    Note(f64, String),
    /// The recording is over at this station time: whatever still flies lands.
    End(f64),
    /// An operator's command the recorded flight took at this station time.
    Command(f64, rpf_station::OperatorCommand),
    /// A drone's link report the recorded flight took at this station time.
    Report(f64, usize, rpf_station::LinkReport),
    /// Nothing for the flight (a NatNet message that is not a frame, a warning logged).
    Idle,
}

/// A pose source and a clock, as the station loop sees them.
pub(crate) trait Timeline {
    /// The station time now, s.
    fn now(&self) -> f64;

    /// The next beat. The loop drops this future when a link report or a signal comes
    /// first, so it must lose nothing when dropped before it completes.
    fn next(&mut self) -> impl Future<Output = Beat>;

    /// Whether the loop takes this timeline's beats before link reports and signals. A
    /// flight does (the path from a datagram to its CRTP packets is the station's
    /// tightest); a replay that falls behind its recording is always due, and would
    /// otherwise starve the drones' reports and the operator's Ctrl-C.
    const FIRST: bool;
}

/// How long Motive may take to answer the NatNet handshake before the operator is warned.
const MOTIVE_ANSWER: Duration = Duration::from_secs(5);

/// A flight's timeline: a clock that runs on its own, frames from Motive as they come (none
/// when the drones position themselves), and ticks every planner period.
pub(crate) struct Wall {
    clock: rpf_mocap::Clock,
    origin: Duration,
    speed: f64,
    client: Option<LiveClient>,
    ticks: Interval,
    handshake: Pin<Box<Sleep>>,
    waiting: bool,
    server: String,
    records: Option<RecordTx>,
}

impl Wall {
    /// Station time counts from `origin` (a receive time on `clock`), `speed` station
    /// seconds per second; every datagram the client reads is recorded to `records`.
    pub(crate) fn new(
        clock: rpf_mocap::Clock,
        origin: Duration,
        speed: f64,
        client: Option<LiveClient>,
        period: f64,
        records: Option<RecordTx>,
    ) -> Self {
        // A zero period would panic in tokio: at least a millisecond.
        let mut ticks = tokio::time::interval(bounded(period / speed, 1e-3, MAX_SECONDS));
        ticks.set_missed_tick_behavior(MissedTickBehavior::Skip);
        let server = client.as_ref().map(|c| c.session().config().server);
        let server = server.map_or_else(|| "-".to_owned(), |s| s.to_string());
        Self {
            clock,
            origin,
            speed,
            // Without Motive there is no handshake to wait for.
            waiting: client.is_some(),
            client,
            ticks,
            handshake: Box::pin(tokio::time::sleep(MOTIVE_ANSWER)),
            server,
            records,
        }
    }

    fn at(&self, received: Duration) -> f64 {
        received.saturating_sub(self.origin).as_secs_f64() * self.speed
    }

    fn on_event(&mut self, event: Result<Event, rpf_mocap::MocapError>) -> Beat {
        match event {
            Ok(Event::Frame(frame)) => Beat::Frame(self.at(frame.received), frame),
            Ok(Event::Connected(info)) => {
                self.waiting = false;
                let v = info.protocol_version;
                let text = format!(
                    "motion capture: {} at {}, NatNet {}.{}",
                    info.application_name, self.server, v.major, v.minor
                );
                Beat::Note(self.now(), text)
            }
            Ok(_) => Beat::Idle,
            Err(e) => {
                tracing::warn!("motion capture: {e}");
                Beat::Idle
            }
        }
    }
}

impl Timeline for Wall {
    const FIRST: bool = true;

    fn now(&self) -> f64 {
        self.at(self.clock.now())
    }

    async fn next(&mut self) -> Beat {
        let Self { client, ticks, handshake, waiting, records, .. } = self;
        let mut tap = |received: Duration, bytes: &[u8]| {
            if let Some(r) = records.as_ref() {
                r.send(RecordItem::Datagram { received, bytes: bytes.to_vec() });
            }
        };
        let woke = tokio::select! {
            biased;
            event = async {
                match client.as_mut() {
                    Some(c) => c.next_event_tapped(&mut tap).await,
                    None => std::future::pending().await,
                }
            } => Woke::Event(event),
            _ = ticks.tick() => Woke::Tick,
            () = handshake.as_mut(), if *waiting => {
                *waiting = false; // warn once
                Woke::NoAnswer
            }
        };
        match woke {
            Woke::Event(event) => {
                let error = event.is_err();
                let beat = self.on_event(event);
                if error {
                    // A socket error repeats at once: give the other inputs their turn.
                    tokio::time::sleep(Duration::from_millis(10)).await;
                }
                beat
            }
            Woke::Tick => Beat::Tick(self.now()),
            Woke::NoAnswer => {
                tracing::warn!(
                    "motion capture: no answer from Motive at {} within {MOTIVE_ANSWER:?} (is Motive streaming, \
                     with this PC's address as a unicast client or the multicast interface right?); drones wait \
                     for their poses up to connect_timeout_s",
                    self.server
                );
                Beat::Idle
            }
        }
    }
}

/// What woke a [`Wall`] timeline.
enum Woke {
    Event(Result<Event, rpf_mocap::MocapError>),
    Tick,
    /// Motive has not answered the handshake within [`MOTIVE_ANSWER`].
    NoAnswer,
}

/// A replay's timeline: a recording's frames and ticks at their recorded station times,
/// `speed` times as fast as recorded; after the recorded ticks, one every planner period.
pub(crate) struct Recorded {
    frames: VecDeque<PoseFrame>,
    /// Station time of a recorded receive time: `(received − origin) · recorded_speed`.
    origin: Duration,
    recorded_speed: f64,
    ticks: std::iter::Peekable<std::vec::IntoIter<RecordedTick>>,
    /// Frames played so far, which a recorded tick's `frames_before` is counted against.
    played: u64,
    /// Ticks played so far.
    ticks_played: u64,
    /// The drones' recorded link reports, each given once the frames and ticks it came
    /// after have played.
    reports: VecDeque<RecordedReport>,
    period: f64,
    grid: f64,
    start_t: f64,
    speed: f64,
    real_start: Instant,
    ended: bool,
    /// The operator's recorded commands, each given before the first beat after it.
    commands: VecDeque<(f64, rpf_station::OperatorCommand)>,
}

impl Recorded {
    /// `ticks` are the recorded tick times (empty for a capture that holds none: the replay
    /// ticks every `period` from the first frame); `origin` is the recording's station
    /// clock origin, or else the first frame's receive time.
    #[cfg(test)]
    pub(crate) fn new(
        frames: VecDeque<PoseFrame>,
        origin: Option<Duration>,
        recorded_speed: f64,
        ticks: Vec<RecordedTick>,
        period: f64,
        speed: f64,
    ) -> Self {
        Self::with_reports(frames, origin, recorded_speed, ticks, Vec::new(), period, speed)
    }

    /// As [`Self::new`], with the recorded flight's link reports, in the order it took them:
    /// the replay gives each to the flight in the same place among the frames and ticks, and
    /// starts where the recorded flight did (its first tick), not at the first frame, since
    /// it has every input from there on.
    pub(crate) fn with_reports(
        frames: VecDeque<PoseFrame>,
        origin: Option<Duration>,
        recorded_speed: f64,
        ticks: Vec<RecordedTick>,
        reports: Vec<RecordedReport>,
        period: f64,
        speed: f64,
    ) -> Self {
        let origin = origin.or_else(|| frames.front().map(|f| f.received)).unwrap_or_default();
        let first_frame_t =
            frames.front().map(|f| f.received.saturating_sub(origin).as_secs_f64() * recorded_speed);
        let start_t = match (first_frame_t, reports.is_empty()) {
            (Some(f), true) => f,
            (None, true) => 0.0,
            (f, false) => {
                let firsts = [f, ticks.first().map(|k| k.t), reports.first().map(|r| r.t)];
                firsts.into_iter().flatten().fold(f64::INFINITY, f64::min)
            }
        };
        let ticks: Vec<RecordedTick> = ticks.into_iter().filter(|k| k.t >= start_t).collect();
        Self {
            frames,
            origin,
            recorded_speed,
            ticks: ticks.into_iter().peekable(),
            played: 0,
            ticks_played: 0,
            reports: reports.into(),
            period,
            grid: start_t,
            start_t,
            speed,
            real_start: Instant::now(),
            ended: false,
            commands: VecDeque::new(),
        }
    }

    /// The recorded flight's operator commands, at their station times, in order: the
    /// replay gives each to the flight between the same two beats as the flight took it.
    pub(crate) fn with_commands(mut self, commands: Vec<(f64, rpf_station::OperatorCommand)>) -> Self {
        self.commands = commands.into();
        self
    }

    /// Whether the replay plays recorded link reports (a recording that holds them).
    pub(crate) fn plays_reports(&self) -> bool {
        !self.reports.is_empty()
    }

    /// The recording's station clock origin (UNIX epoch).
    pub(crate) fn origin(&self) -> Duration {
        self.origin
    }

    /// The station time the replay starts at: its first frame's.
    pub(crate) fn start_t(&self) -> f64 {
        self.start_t
    }

    /// The instant station time `t` is due: never before the start, never more than a day
    /// on (recorded times come from the file), and never an overflow.
    fn due(&self, t: f64) -> Instant {
        self.real_start + bounded((t - self.start_t) / self.speed, 0.0, MAX_SECONDS)
    }
}

impl Timeline for Recorded {
    const FIRST: bool = false;

    fn now(&self) -> f64 {
        self.start_t + self.real_start.elapsed().as_secs_f64() * self.speed
    }

    async fn next(&mut self) -> Beat {
        let frame_t = self
            .frames
            .front()
            .map(|f| f.received.saturating_sub(self.origin).as_secs_f64() * self.recorded_speed);
        if let Some(&r) = self.reports.front()
            && self.played >= r.frames_before
            && self.ticks_played >= r.ticks_before
        {
            tokio::time::sleep_until(self.due(r.t)).await;
            self.reports.pop_front();
            return Beat::Report(r.t, r.drone, r.report);
        }
        let tick = self.ticks.peek().copied();
        let tick_t = tick.map_or(self.grid, |k| k.t);
        // The recording is over when its frames are, and the reports that came after them.
        if frame_t.is_none() && self.reports.is_empty() && !self.ended {
            self.ended = true;
            return Beat::End(tick_t);
        }
        // A frame at a tick's instant goes first unless the flight had handled fewer frames
        // than that when it ticked (simulated time puts the two on one instant often).
        let frame_first = |f: f64| {
            f < tick_t || (f == tick_t && tick.and_then(|k| k.frames_before).is_none_or(|n| self.played < n))
        };
        let (t, is_frame) = match frame_t {
            Some(f) if frame_first(f) => (f, true),
            _ => (tick_t, false),
        };
        // The flight took it after every beat up to its time, before any later one.
        if let Some(&(c, command)) = self.commands.front()
            && c < t
        {
            tokio::time::sleep_until(self.due(c)).await;
            self.commands.pop_front();
            return Beat::Command(c, command);
        }
        // Nothing changes before the sleep ends: dropped while asleep, the beat is kept.
        tokio::time::sleep_until(self.due(t)).await;
        if is_frame {
            match self.frames.pop_front() {
                Some(frame) => {
                    self.played += 1;
                    Beat::Frame(t, frame)
                }
                None => Beat::Idle,
            }
        } else {
            if self.ticks.peek().is_some_and(|k| k.t == t) {
                self.ticks.next();
            }
            self.ticks_played += 1;
            self.grid = t + self.period;
            Beat::Tick(t)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame_at(received: Duration) -> PoseFrame {
        PoseFrame {
            frame_number: 0,
            timestamp: 0.0,
            mid_exposure: None,
            server_latency: None,
            received,
            models_changed: false,
            bodies: Vec::new(),
        }
    }

    fn frame(received_ms: u64) -> PoseFrame {
        frame_at(Duration::from_millis(received_ms))
    }

    fn ticks(times: &[f64]) -> Vec<RecordedTick> {
        times.iter().map(|&t| RecordedTick { t, frames_before: None }).collect()
    }

    #[tokio::test(start_paused = true)]
    async fn a_frame_and_a_tick_on_one_instant_play_in_the_recorded_order() {
        // Frames at 0, 100 and 200 ms; ticks at 100 ms (after one frame: before the frame
        // of its instant) and 200 ms (after three: after it).
        let frames = [1_000, 1_100, 1_200].map(frame).into();
        let origin = Some(Duration::from_millis(1_000));
        let recorded = vec![
            RecordedTick { t: 0.1, frames_before: Some(1) },
            RecordedTick { t: 0.2, frames_before: Some(3) },
        ];
        let mut timeline = Recorded::new(frames, origin, 1.0, recorded, 0.1, 1.0);
        let got = beats(&mut timeline, 4).await;
        assert_eq!(got, ["frame 0.00", "tick 0.10", "frame 0.10", "frame 0.20"]);
    }

    #[tokio::test(start_paused = true)]
    async fn a_recorded_report_plays_after_the_frames_and_ticks_it_came_after() {
        let frames = [1_000, 1_100, 1_200].map(frame).into();
        let origin = Some(Duration::from_millis(1_000));
        let recorded = vec![
            RecordedTick { t: 0.1, frames_before: Some(1) },
            RecordedTick { t: 0.2, frames_before: Some(3) },
        ];
        let report = |t, frames_before, ticks_before, drone| RecordedReport {
            t,
            frames_before,
            ticks_before,
            drone,
            report: rpf_station::LinkReport::Quality(0.5),
        };
        // One after the first tick at 0.1 s (before the frame of that instant), one after
        // the second frame, one after the last tick: past the frames, the recording goes on.
        let reports = vec![report(0.1, 1, 1, 0), report(0.15, 2, 1, 1), report(0.2, 3, 2, 2)];
        let mut timeline = Recorded::with_reports(frames, origin, 1.0, recorded, reports, 0.1, 1.0);
        let got = beats(&mut timeline, 8).await;
        let want = [
            "frame 0.00",
            "tick 0.10",
            "report 0.10 0",
            "frame 0.10",
            "report 0.15 1",
            "frame 0.20",
            "tick 0.20",
            "report 0.20 2",
        ];
        assert_eq!(got, want);
        assert_eq!(beats(&mut timeline, 1).await, ["end 0.30"]);
    }

    async fn beats(timeline: &mut Recorded, n: usize) -> Vec<String> {
        let mut out = Vec::new();
        for _ in 0..n {
            out.push(match timeline.next().await {
                Beat::Frame(t, _) => format!("frame {t:.2}"),
                Beat::Tick(t) => format!("tick {t:.2}"),
                Beat::End(t) => format!("end {t:.2}"),
                Beat::Command(t, _) => format!("command {t:.2}"),
                Beat::Report(t, drone, _) => format!("report {t:.2} {drone}"),
                Beat::Note(..) | Beat::Idle => "other".into(),
            });
        }
        out
    }

    #[tokio::test(start_paused = true)]
    async fn a_recording_plays_frames_before_the_tick_they_precede_then_ticks_on_the_grid() {
        let frames = [1_000, 1_050, 1_100].map(frame).into();
        let origin = Some(Duration::from_millis(1_000));
        let mut timeline = Recorded::new(frames, origin, 1.0, ticks(&[0.0, 0.1]), 0.1, 1.0);
        let start = Instant::now();
        let got = beats(&mut timeline, 7).await;
        // The recording ends with its last frame: the flight is told before the next tick.
        let want =
            ["frame 0.00", "tick 0.00", "frame 0.05", "frame 0.10", "end 0.10", "tick 0.10", "tick 0.20"];
        assert_eq!(got, want);
        assert_eq!(start.elapsed(), Duration::from_millis(200));
    }

    #[tokio::test(start_paused = true)]
    async fn a_recorded_command_comes_between_the_beats_it_came_between() {
        let frames = [1_000, 1_050, 1_100].map(frame).into();
        let origin = Some(Duration::from_millis(1_000));
        let commands = vec![
            (0.07, rpf_station::OperatorCommand::HoldAll),
            (0.1, rpf_station::OperatorCommand::ResumeAll),
        ];
        let mut timeline =
            Recorded::new(frames, origin, 1.0, ticks(&[0.0, 0.1]), 0.1, 1.0).with_commands(commands);
        let got = beats(&mut timeline, 7).await;
        // The second, at a tick's own time, came after that tick (a due beat goes first).
        let want =
            ["frame 0.00", "tick 0.00", "frame 0.05", "command 0.07", "frame 0.10", "end 0.10", "tick 0.10"];
        assert_eq!(got, want);
        assert_eq!(beats(&mut timeline, 1).await, ["command 0.10"]);
    }

    #[tokio::test(start_paused = true)]
    async fn a_corrupt_receive_time_is_waited_for_a_day_at_most() {
        let frames = [frame(0), frame_at(Duration::MAX)].into();
        let mut timeline = Recorded::new(frames, None, 1.0, Vec::new(), 1e300, 1e-300);
        let start = Instant::now();
        let _ = beats(&mut timeline, 3).await;
        assert_eq!(start.elapsed(), Duration::from_secs_f64(MAX_SECONDS));
    }

    #[tokio::test(start_paused = true)]
    async fn a_beat_dropped_while_it_waits_is_not_lost() {
        let frames = [frame(0), frame(500)].into();
        let mut timeline = Recorded::new(frames, None, 1.0, ticks(&[1.0]), 0.1, 1.0);
        assert_eq!(beats(&mut timeline, 1).await, ["frame 0.00"]);
        let cut = tokio::time::timeout(Duration::from_millis(100), timeline.next()).await;
        assert!(cut.is_err(), "the second frame is due at 0.5 s");
        assert_eq!(beats(&mut timeline, 3).await, ["frame 0.50", "end 1.00", "tick 1.00"]);
    }
}
