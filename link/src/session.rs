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
//!   landing ([`LinkSession::hand_over`], a bench run); after a landing or a hand-over no
//!   setpoint goes out until the next take-off, since one would take the commander back
//!   from the high-level landing.
//! - **Keepalive.** With [`LinkConfig::keepalive`] set, an emergency-stop keepalive goes
//!   out at that period from the first command on; once started the firmware stops the
//!   drone if keepalives stop for 1 s, so a dead station grounds its drones.
//! - **Lost, then unreachable.** Nothing heard (telemetry or another log sample,
//!   [`LinkSession::heard`]) for [`LinkConfig::lost_after`] raises [`SessionEvent::Lost`]
//!   once, until a sample returns: the link is silent, but the firmware can still be
//!   caught. It levels out 500 ms after the last streamed setpoint it received and cuts the
//!   motors only at [`LinkConfig::watchdog_shutdown`] (2 s); a drone on the high-level
//!   commander never times out. [`SessionEvent::Unreachable`] says when that window has
//!   passed: the silence outlasted the watchdog counted from the last setpoint that could
//!   have reached the drone (the last one sent before the silence was declared) or from the
//!   last sample, whichever is later. Until then the station keeps trying.
//! - **Recovery.** When a sample returns after a silence ([`SessionEvent::Found`]) and the
//!   session had handed the drone over to a high-level landing, the landing is sent again
//!   (after a notify-setpoint-stop) unless the sample shows the high-level commander
//!   active: the first one may have been lost in the silence (UDP does not retransmit), and
//!   a drone still on the streamed commander would otherwise lock at its watchdog.

use std::collections::VecDeque;
use std::time::Duration;

use crate::codec::{CrtpSetpoint, supervisor_bits};
use crate::stop::{StopConfig, StopConfirmation, StopMeans, StopOutcome};
use crate::telemetry::Telemetry;

/// Settings of a session.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkConfig {
    /// Emergency-stop keepalive period; `None` leaves the firmware's watchdog off.
    /// Keep it well under the firmware's 1000 ms (e.g. 250 ms) so one or two lost packets
    /// do not stop the drone.
    pub keepalive: Option<Duration>,
    /// Telemetry silence after which the drone counts as lost.
    pub lost_after: Duration,
    /// `pm.vbat` under which [`SessionEvent::LowBattery`] is raised, V.
    pub low_battery_v: f32,
    /// The firmware's setpoint watchdog: a setpoint this old cuts the motors and locks the
    /// drone (`COMMANDER_WDT_TIMEOUT_SHUTDOWN`, 2000 ms in every release since 2023.06). A
    /// silent drone is [`SessionEvent::Unreachable`] this long after the last setpoint that
    /// could have reached it.
    pub watchdog_shutdown: Duration,
}

/// The firmware's `COMMANDER_WDT_TIMEOUT_SHUTDOWN` (`supervisor.c`).
pub const WATCHDOG_SHUTDOWN: Duration = Duration::from_millis(2000);

impl Default for LinkConfig {
    fn default() -> Self {
        Self {
            keepalive: None,
            lost_after: Duration::from_secs(1),
            low_battery_v: 3.2,
            watchdog_shutdown: WATCHDOG_SHUTDOWN,
        }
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
    /// An emergency stop by this means: the first of the drone's, or the next while the
    /// drone has not confirmed the last ([`crate::stop`]).
    Stop(StopMeans),
}

/// Something the station should know about the drone.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SessionEvent {
    /// No telemetry for `lost_after`; raised once per silence. The drone may still be
    /// caught: see [`SessionEvent::Unreachable`].
    Lost {
        /// When the last telemetry arrived.
        last_heard: Duration,
    },
    /// Still silent past the firmware's setpoint watchdog, counted from the last setpoint
    /// that could have reached the drone: if nothing got through it has cut its motors and
    /// locked; if the landing got through it lands on its own. Either way the station can
    /// no longer catch it. Raised once per silence, after [`SessionEvent::Lost`].
    Unreachable {
        /// When the last telemetry arrived.
        last_heard: Duration,
    },
    /// Telemetry came back after [`SessionEvent::Lost`] (or even after
    /// [`SessionEvent::Unreachable`]).
    Found,
    /// The supervisor reports the drone locked (e-stop or setpoint watchdog): reboot needed.
    Locked,
    /// Battery under the threshold or `pm.state` low power; raised once.
    LowBattery {
        /// `pm.vbat`, V.
        battery_v: f32,
    },
    /// What the drone said of an emergency stop ([`crate::stop`]).
    Stop(StopOutcome),
}

/// The sans-IO state of one drone's link.
#[derive(Clone, Debug)]
pub struct LinkSession {
    config: LinkConfig,
    streaming: bool,
    /// Control was handed back to the high-level commander; setpoints are dropped until a
    /// take-off.
    handed_over: bool,
    actions: VecDeque<SessionAction>,
    events: VecDeque<SessionEvent>,
    next_keepalive: Option<Duration>,
    last_heard: Option<Duration>,
    lost: bool,
    /// [`SessionEvent::Unreachable`] was raised for this silence.
    unreachable: bool,
    /// When the last streamed setpoint that could have reached the drone went out: the last
    /// one sent before the link was declared silent.
    fed_at: Option<Duration>,
    /// The landing the session handed the drone over to, sent again on recovery.
    landing: Option<DroneCommand>,
    locked: bool,
    low_battery: bool,
    /// The emergency stop, from its first request to the drone's word.
    stop: Option<StopConfirmation>,
    stop_config: StopConfig,
}

impl LinkSession {
    /// A session that has sent nothing yet; the lost timer starts at `now`.
    pub fn new(config: LinkConfig, now: Duration) -> Self {
        Self {
            config,
            streaming: false,
            handed_over: false,
            actions: VecDeque::new(),
            events: VecDeque::new(),
            next_keepalive: None,
            last_heard: Some(now),
            lost: false,
            unreachable: false,
            fed_at: None,
            landing: None,
            locked: false,
            low_battery: false,
            stop: None,
            stop_config: StopConfig::default(),
        }
    }

    /// The station asks for `command` at `now`. A landing hands the commander over (see
    /// [`LinkSession::hand_over`]): a setpoint after it, and before the next take-off, is
    /// dropped and sends nothing, since it would override the high-level landing.
    pub fn handle_command(&mut self, now: Duration, command: DroneCommand) {
        if command == DroneCommand::EmergencyStop {
            // Once asked, the stop is the session's until the drone confirms it.
            if self.stop.is_none() {
                self.stop = Some(StopConfirmation::new(self.stop_config, now));
                self.drain_stop();
            }
            return;
        }
        match command {
            DroneCommand::Setpoint(_) if self.handed_over => return,
            DroneCommand::Setpoint(_) if !self.lost => self.fed_at = Some(now),
            DroneCommand::TakeOff { .. } => {
                self.handed_over = false;
                self.landing = None;
            }
            DroneCommand::Land { .. } => {
                self.handed_over = true;
                self.landing = Some(command);
            }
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
            self.unreachable = false;
            self.events.push_back(SessionEvent::Found);
        }
    }

    /// The link was opened again (the old one died during a silence): the landing the
    /// drone was handed over to goes out again at once, after a notify-setpoint-stop, since
    /// the firmware may still be on the streamed commander and nothing tells yet whether
    /// the first one arrived. A landing it already flies is planned again from where it is.
    pub fn reconnected(&mut self) {
        if let Some(land) = self.landing {
            self.actions.push_back(SessionAction::NotifySetpointStop);
            self.actions.push_back(SessionAction::Command(land));
        }
    }

    /// The link object died (crazyflie-link's timeout, a USB error): the drone is
    /// silent from here if it was not already ([`SessionEvent::Lost`] is raised now), and
    /// [`LinkSession::reachable_until`] bounds the station's attempts to open a new one.
    pub fn link_down(&mut self) {
        if !self.lost {
            self.lost = true;
            let last_heard = self.last_heard.unwrap_or_default();
            self.events.push_back(SessionEvent::Lost { last_heard });
        }
    }

    /// Whether the link is silent now (after [`SessionEvent::Lost`], before a sample).
    pub fn silent(&self) -> bool {
        self.lost
    }

    /// A telemetry sample arrived at `now`. The first one after a silence re-sends the
    /// landing the drone was handed over to, unless it shows the high-level commander
    /// flying it (or the drone no longer flying).
    pub fn handle_telemetry(&mut self, now: Duration, sample: &Telemetry) {
        if let Some(stop) = &mut self.stop {
            stop.handle_telemetry(now, sample);
        }
        self.drain_stop();
        let recovered = self.lost;
        self.heard(now);
        let bits = sample.supervisor_bits;
        let on_its_own =
            bits & supervisor_bits::HL_CONTROL_ACTIVE != 0 || bits & supervisor_bits::IS_FLYING == 0;
        if recovered
            && let Some(land) = self.landing
            && !on_its_own
        {
            self.actions.push_back(SessionAction::NotifySetpointStop);
            self.actions.push_back(SessionAction::Command(land));
        }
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

    /// The stop means of the drone's release ([`crate::stop::StopMeans::of`]), known once
    /// it is connected; before, the supervisor port's order is assumed.
    pub fn set_stop_means(&mut self, means: &'static [StopMeans]) {
        self.stop_config.means = means;
    }

    /// Queues what the stop confirmation has due: the next means, and its outcome.
    fn drain_stop(&mut self) {
        let Some(stop) = &mut self.stop else { return };
        while let Some(means) = stop.poll_send() {
            self.actions.push_back(SessionAction::Stop(means));
        }
        while let Some(outcome) = stop.poll_outcome() {
            self.events.push_back(SessionEvent::Stop(outcome));
        }
    }

    /// Time passed: keepalives fall due, silence becomes loss.
    pub fn handle_timeout(&mut self, now: Duration) {
        if let Some(stop) = &mut self.stop {
            stop.handle_timeout(now);
        }
        self.drain_stop();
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
        if let (Some(last), Some(until)) = (self.last_heard, self.reachable_until())
            && self.lost
            && !self.unreachable
            && now > until
        {
            self.unreachable = true;
            self.events.push_back(SessionEvent::Unreachable { last_heard: last });
        }
    }

    /// While silent: until when the firmware could still be caught, the setpoint watchdog's
    /// shutdown counted from the last setpoint that could have reached it or from the last
    /// sample, whichever is later. `None` when not silent.
    pub fn reachable_until(&self) -> Option<Duration> {
        if !self.lost {
            return None;
        }
        let from = self.fed_at.max(self.last_heard)?;
        Some(from.saturating_add(self.config.watchdog_shutdown))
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
        // Just past the silence `handle_timeout` judges lost (more than `lost_after`): a
        // deadline at the window's end itself would be due and change nothing, and a task
        // woken for it would wake again at once (for ever, on a dry run's paused clock).
        let lost_at = if self.lost {
            None
        } else {
            self.last_heard.map(|t| t.saturating_add(self.config.lost_after).saturating_add(JUST_PAST))
        };
        // Just past the window: `handle_timeout` raises it once `now` exceeds it.
        let unreachable_at =
            if self.unreachable { None } else { self.reachable_until().map(|t| t.saturating_add(JUST_PAST)) };
        let stop_at = self.stop.as_ref().and_then(StopConfirmation::poll_timeout);
        [self.next_keepalive, lost_at, unreachable_at, stop_at].into_iter().flatten().min()
    }
}

/// How far past a window's end a deadline lies: windows here are closed (a drone silent for
/// exactly `lost_after` is not lost yet), so a deadline at the end itself would be due and
/// change nothing.
pub const JUST_PAST: Duration = Duration::from_millis(1);
#[cfg(test)]
mod silence_tests;
#[cfg(test)]
mod tests {
    use super::*;

    pub(super) fn ms(t: u64) -> Duration {
        Duration::from_millis(t)
    }

    pub(super) fn drain(s: &mut LinkSession) -> Vec<SessionAction> {
        std::iter::from_fn(|| s.poll_action()).collect()
    }

    pub(super) fn sample(battery_v: f32, bits: u16) -> Telemetry {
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
        let mut s = LinkSession::new(LinkConfig::default(), ms(0));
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
        let mut s = LinkSession::new(LinkConfig::default(), ms(0));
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
        let mut s = LinkSession::new(LinkConfig::default(), ms(0));
        s.heard(ms(900));
        s.handle_timeout(ms(1500));
        assert_eq!(s.poll_event(), None);
        s.handle_timeout(ms(1901));
        assert_eq!(s.poll_event(), Some(SessionEvent::Lost { last_heard: ms(900) }));
    }

    #[test]
    fn keepalives_start_with_the_first_command_and_keep_their_period() {
        let config = LinkConfig { keepalive: Some(ms(250)), ..Default::default() };
        let mut s = LinkSession::new(config, ms(0));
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
        let config = LinkConfig { keepalive: Some(ms(250)), ..Default::default() };
        let end = Duration::MAX - ms(1);
        let mut s = LinkSession::new(config, end);
        s.handle_command(end, DroneCommand::Arm(true));
        s.handle_telemetry(end, &sample(4.0, 0));
        assert_eq!(s.poll_timeout(), Some(Duration::MAX));
        s.handle_timeout(Duration::MAX);
        assert!(drain(&mut s).contains(&SessionAction::Keepalive));
    }

    #[test]
    fn silence_is_reported_once_and_recovery_too() {
        let mut s = LinkSession::new(LinkConfig::default(), ms(0));
        s.handle_telemetry(ms(100), &sample(4.0, 0));
        s.handle_timeout(ms(1100));
        assert_eq!(s.poll_event(), None, "exactly the limit is not lost yet");
        s.handle_timeout(ms(1101));
        assert_eq!(s.poll_event(), Some(SessionEvent::Lost { last_heard: ms(100) }));
        s.handle_timeout(ms(5000));
        assert_eq!(s.poll_event(), Some(SessionEvent::Unreachable { last_heard: ms(100) }));
        s.handle_timeout(ms(5000));
        assert_eq!(s.poll_event(), None);
        s.handle_telemetry(ms(5000), &sample(4.0, 0));
        assert_eq!(s.poll_event(), Some(SessionEvent::Found));
    }

    #[test]
    fn locked_and_low_battery_are_raised_once() {
        let mut s = LinkSession::new(LinkConfig::default(), ms(0));
        s.handle_telemetry(ms(0), &sample(3.1, supervisor_bits::IS_LOCKED));
        s.handle_telemetry(ms(10), &sample(3.0, supervisor_bits::IS_LOCKED));
        let events: Vec<_> = std::iter::from_fn(|| s.poll_event()).collect();
        assert_eq!(events, [SessionEvent::Locked, SessionEvent::LowBattery { battery_v: 3.1 }]);
    }
}
