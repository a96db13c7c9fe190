//! The per-drone decisions between the station's commands and the link, sans-IO: the
//! firmware's hand-over rule, the emergency-stop keepalive, and noticing a silent drone.
//!
//! Feed it with `handle_command(now, …)`, `handle_telemetry(now, …)` and
//! `handle_timeout(now)`; drain `poll_action()` (what to send, in order, each a
//! [`crate::DroneLink`] call via [`crate::DroneLink::apply`]) and `poll_event()`; sleep
//! until `poll_timeout()`. `now` is any monotonic time the caller keeps.
//!
//! - **Hand-over.** After streamed setpoints, a high-level command must follow a
//!   notify-setpoint-stop or the firmware ignores it and the setpoint watchdog locks the
//!   drone (`docs/link.md`). The session inserts the notify-stop itself (the station's
//!   mission only asks to land), or sends it when the station hands control back without a
//!   landing ([`Session::hand_over`], a bench run); after a landing or a hand-over no
//!   setpoint goes out until the next take-off, since one would take the commander back
//!   from the high-level landing.
//! - **Keepalive.** With [`SessionConfig::keepalive`] set, an emergency-stop keepalive goes
//!   out at that period from the first command on; once started the firmware stops the
//!   drone if keepalives stop for 1 s, so a dead station grounds its drones.
//! - **Lost.** Nothing heard (telemetry or another log sample, [`Session::heard`]) for
//!   [`SessionConfig::lost_after`] raises [`SessionEvent::Lost`] once, until a sample
//!   returns.

use std::collections::VecDeque;
use std::time::Duration;

use crate::codec::{CrtpSetpoint, supervisor_bits};
use crate::telemetry::Telemetry;

/// Settings of a session.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SessionConfig {
    /// Emergency-stop keepalive period; `None` leaves the firmware's watchdog off.
    /// Keep it well under the firmware's 1000 ms (e.g. 250 ms) so one or two lost packets
    /// do not stop the drone.
    pub keepalive: Option<Duration>,
    /// Telemetry silence after which the drone counts as lost.
    pub lost_after: Duration,
    /// `pm.vbat` under which [`SessionEvent::LowBattery`] is raised, V.
    pub low_battery_v: f32,
}

impl Default for SessionConfig {
    fn default() -> Self {
        Self { keepalive: None, lost_after: Duration::from_secs(1), low_battery_v: 3.2 }
    }
}

/// A command from the station.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DroneCommand {
    /// Stream a setpoint.
    Setpoint(CrtpSetpoint),
    /// High-level take-off to an absolute height.
    TakeOff {
        /// Height, m.
        height_m: f32,
        /// Duration.
        duration: Duration,
    },
    /// High-level landing to an absolute height.
    Land {
        /// Height, m.
        height_m: f32,
        /// Duration.
        duration: Duration,
    },
    /// High-level go-to.
    GoTo {
        /// Target, m.
        position_m: [f32; 3],
        /// Yaw, rad.
        yaw_rad: f32,
        /// Duration.
        duration: Duration,
    },
    /// Arm or disarm.
    Arm(bool),
    /// Emergency stop.
    EmergencyStop,
}

/// One thing to send, in order.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SessionAction {
    /// A station command, as given.
    Command(DroneCommand),
    /// Notify-setpoint-stop, inserted before a high-level command that follows streaming.
    NotifySetpointStop,
    /// An emergency-stop keepalive.
    Keepalive,
}

/// Something the station should know about the drone.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SessionEvent {
    /// No telemetry for `lost_after`; raised once per silence.
    Lost {
        /// When the last telemetry arrived.
        last_heard: Duration,
    },
    /// Telemetry came back after [`SessionEvent::Lost`].
    Found,
    /// The supervisor reports the drone locked (e-stop or setpoint watchdog): reboot needed.
    Locked,
    /// Battery under the threshold or `pm.state` low power; raised once.
    LowBattery {
        /// `pm.vbat`, V.
        battery_v: f32,
    },
}

/// The sans-IO state of one drone's link.
#[derive(Clone, Debug)]
pub struct Session {
    config: SessionConfig,
    streaming: bool,
    /// Control was handed back to the high-level commander; setpoints are dropped until a
    /// take-off.
    handed_over: bool,
    actions: VecDeque<SessionAction>,
    events: VecDeque<SessionEvent>,
    next_keepalive: Option<Duration>,
    last_heard: Option<Duration>,
    lost: bool,
    locked: bool,
    low_battery: bool,
}

impl Session {
    /// A session that has sent nothing yet; the lost timer starts at `now`.
    pub fn new(config: SessionConfig, now: Duration) -> Self {
        Self {
            config,
            streaming: false,
            handed_over: false,
            actions: VecDeque::new(),
            events: VecDeque::new(),
            next_keepalive: None,
            last_heard: Some(now),
            lost: false,
            locked: false,
            low_battery: false,
        }
    }

    /// The station asks for `command` at `now`. A landing hands the commander over (see
    /// [`Session::hand_over`]): a setpoint after it, and before the next take-off, is
    /// dropped and sends nothing, since it would override the high-level landing.
    pub fn handle_command(&mut self, now: Duration, command: DroneCommand) {
        match command {
            DroneCommand::Setpoint(_) if self.handed_over => return,
            DroneCommand::TakeOff { .. } => self.handed_over = false,
            DroneCommand::Land { .. } => self.handed_over = true,
            _ => {}
        }
        let high_level = matches!(
            command,
            DroneCommand::TakeOff { .. } | DroneCommand::Land { .. } | DroneCommand::GoTo { .. }
        );
        if high_level && self.streaming {
            self.actions.push_back(SessionAction::NotifySetpointStop);
            self.streaming = false;
        }
        if matches!(command, DroneCommand::Setpoint(_)) {
            self.streaming = true;
        }
        self.actions.push_back(SessionAction::Command(command));
        if let Some(period) = self.config.keepalive
            && self.next_keepalive.is_none()
        {
            self.actions.push_back(SessionAction::Keepalive);
            self.next_keepalive = Some(now.saturating_add(period));
        }
    }

    /// The station hands control back to the high-level commander (before a landing): a
    /// notify-setpoint-stop goes out, and no setpoint after it until the next take-off.
    pub fn hand_over(&mut self) {
        self.actions.push_back(SessionAction::NotifySetpointStop);
        self.streaming = false;
        self.handed_over = true;
    }

    /// Whether setpoints are dropped (after a hand-over, before the next take-off).
    pub fn handed_over(&self) -> bool {
        self.handed_over
    }

    /// A log sample other than telemetry (the on-board pose) arrived at `now`: the drone is
    /// heard.
    pub fn heard(&mut self, now: Duration) {
        self.last_heard = Some(now);
        if self.lost {
            self.lost = false;
            self.events.push_back(SessionEvent::Found);
        }
    }

    /// A telemetry sample arrived at `now`.
    pub fn handle_telemetry(&mut self, now: Duration, sample: &Telemetry) {
        self.heard(now);
        let locked = sample.supervisor_bits & supervisor_bits::IS_LOCKED != 0;
        if locked && !self.locked {
            self.events.push_back(SessionEvent::Locked);
        }
        self.locked = locked;
        let low = sample.battery_v < self.config.low_battery_v || sample.power_state == 3;
        if low && !self.low_battery {
            self.events.push_back(SessionEvent::LowBattery { battery_v: sample.battery_v });
        }
        self.low_battery = low;
    }

    /// Time passed: keepalives fall due, silence becomes loss.
    pub fn handle_timeout(&mut self, now: Duration) {
        if let (Some(period), Some(due)) = (self.config.keepalive, self.next_keepalive)
            && now >= due
        {
            self.actions.push_back(SessionAction::Keepalive);
            // From now, not from `due`: after a stall, one keepalive, not a burst.
            self.next_keepalive = Some(now.saturating_add(period));
        }
        if let Some(last) = self.last_heard
            && !self.lost
            && now.saturating_sub(last) > self.config.lost_after
        {
            self.lost = true;
            self.events.push_back(SessionEvent::Lost { last_heard: last });
        }
    }

    /// The next thing to send.
    pub fn poll_action(&mut self) -> Option<SessionAction> {
        self.actions.pop_front()
    }

    /// The next event for the station.
    pub fn poll_event(&mut self) -> Option<SessionEvent> {
        self.events.pop_front()
    }

    /// When `handle_timeout` next has work.
    pub fn poll_timeout(&self) -> Option<Duration> {
        let lost_at =
            if self.lost { None } else { self.last_heard.map(|t| t.saturating_add(self.config.lost_after)) };
        [self.next_keepalive, lost_at].into_iter().flatten().min()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ms(t: u64) -> Duration {
        Duration::from_millis(t)
    }

    fn drain(s: &mut Session) -> Vec<SessionAction> {
        std::iter::from_fn(|| s.poll_action()).collect()
    }

    fn sample(battery_v: f32, bits: u16) -> Telemetry {
        Telemetry {
            timestamp_ms: 0,
            battery_v,
            power_state: 0,
            supervisor_bits: bits,
            estimate_m: [0.0; 3],
            position_variance_m2: [0.0; 3],
        }
    }

    const HOLD: CrtpSetpoint = CrtpSetpoint::Position { position_m: [0.0, 0.0, 1.0], yaw_deg: 0.0 };
    const LAND: DroneCommand = DroneCommand::Land { height_m: 0.0, duration: Duration::from_secs(2) };

    #[test]
    fn a_land_after_streaming_is_preceded_by_notify_stop_once() {
        let mut s = Session::new(SessionConfig::default(), ms(0));
        s.handle_command(ms(0), DroneCommand::TakeOff { height_m: 1.0, duration: Duration::from_secs(2) });
        assert_eq!(drain(&mut s).len(), 1, "no notify-stop before anything was streamed");
        s.handle_command(ms(100), DroneCommand::Setpoint(HOLD));
        s.handle_command(ms(200), DroneCommand::Setpoint(HOLD));
        s.handle_command(ms(300), LAND);
        let actions = drain(&mut s);
        assert_eq!(actions[2..], [SessionAction::NotifySetpointStop, SessionAction::Command(LAND)]);
        s.handle_command(ms(400), LAND);
        assert_eq!(drain(&mut s), [SessionAction::Command(LAND)]);
        // A setpoint that was already on its way when the landing went out is dropped.
        s.handle_command(ms(450), DroneCommand::Setpoint(HOLD));
        assert!(drain(&mut s).is_empty(), "a setpoint after the landing would override it");
    }

    #[test]
    fn after_a_hand_over_no_setpoint_goes_out_until_the_next_take_off() {
        let mut s = Session::new(SessionConfig::default(), ms(0));
        s.handle_command(ms(0), DroneCommand::Setpoint(HOLD));
        s.hand_over();
        s.handle_command(ms(100), LAND);
        assert_eq!(
            drain(&mut s),
            [
                SessionAction::Command(DroneCommand::Setpoint(HOLD)),
                SessionAction::NotifySetpointStop,
                SessionAction::Command(LAND)
            ],
            "one notify-stop: the land after the hand-over needs no second"
        );
        assert!(s.handed_over());
        s.handle_command(ms(200), DroneCommand::Setpoint(HOLD));
        assert!(drain(&mut s).is_empty(), "a late setpoint would take the commander back from the landing");
        let takeoff = DroneCommand::TakeOff { height_m: 1.0, duration: Duration::from_secs(2) };
        s.handle_command(ms(300), takeoff);
        s.handle_command(ms(400), DroneCommand::Setpoint(HOLD));
        assert_eq!(
            drain(&mut s),
            [SessionAction::Command(takeoff), SessionAction::Command(DroneCommand::Setpoint(HOLD))]
        );
        // Any sample counts as heard for the silence timer.
        let mut s = Session::new(SessionConfig::default(), ms(0));
        s.heard(ms(900));
        s.handle_timeout(ms(1500));
        assert_eq!(s.poll_event(), None);
        s.handle_timeout(ms(1901));
        assert_eq!(s.poll_event(), Some(SessionEvent::Lost { last_heard: ms(900) }));
    }

    #[test]
    fn keepalives_start_with_the_first_command_and_keep_their_period() {
        let config = SessionConfig { keepalive: Some(ms(250)), ..Default::default() };
        let mut s = Session::new(config, ms(0));
        s.handle_timeout(ms(1000));
        assert!(!drain(&mut s).contains(&SessionAction::Keepalive), "off until the first command");
        s.handle_command(ms(1000), DroneCommand::Arm(true));
        assert_eq!(
            drain(&mut s),
            [SessionAction::Command(DroneCommand::Arm(true)), SessionAction::Keepalive]
        );
        s.handle_telemetry(ms(1000), &sample(4.0, 0));
        assert_eq!(s.poll_timeout(), Some(ms(1250)), "the keepalive, before the lost timer at 2 s");
        s.handle_timeout(ms(1249));
        assert!(drain(&mut s).is_empty());
        s.handle_timeout(ms(1250));
        assert_eq!(drain(&mut s), [SessionAction::Keepalive]);
        s.handle_timeout(ms(3000));
        assert_eq!(drain(&mut s), [SessionAction::Keepalive], "one after a stall, not a burst");
    }

    /// A caller's clock near its end (a fuzzed or corrupt time) saturates: no overflow panic.
    #[test]
    fn times_near_the_end_of_time_saturate() {
        let config = SessionConfig { keepalive: Some(ms(250)), ..Default::default() };
        let end = Duration::MAX - ms(1);
        let mut s = Session::new(config, end);
        s.handle_command(end, DroneCommand::Arm(true));
        s.handle_telemetry(end, &sample(4.0, 0));
        assert_eq!(s.poll_timeout(), Some(Duration::MAX));
        s.handle_timeout(Duration::MAX);
        assert!(drain(&mut s).contains(&SessionAction::Keepalive));
    }

    #[test]
    fn silence_is_reported_once_and_recovery_too() {
        let mut s = Session::new(SessionConfig::default(), ms(0));
        s.handle_telemetry(ms(100), &sample(4.0, 0));
        s.handle_timeout(ms(1100));
        assert_eq!(s.poll_event(), None, "exactly the limit is not lost yet");
        s.handle_timeout(ms(1101));
        assert_eq!(s.poll_event(), Some(SessionEvent::Lost { last_heard: ms(100) }));
        s.handle_timeout(ms(5000));
        assert_eq!(s.poll_event(), None);
        s.handle_telemetry(ms(5000), &sample(4.0, 0));
        assert_eq!(s.poll_event(), Some(SessionEvent::Found));
    }

    #[test]
    fn locked_and_low_battery_are_raised_once() {
        let mut s = Session::new(SessionConfig::default(), ms(0));
        s.handle_telemetry(ms(0), &sample(3.1, supervisor_bits::IS_LOCKED));
        s.handle_telemetry(ms(10), &sample(3.0, supervisor_bits::IS_LOCKED));
        let events: Vec<_> = std::iter::from_fn(|| s.poll_event()).collect();
        assert_eq!(events, [SessionEvent::Locked, SessionEvent::LowBattery { battery_v: 3.1 }]);
    }
}
