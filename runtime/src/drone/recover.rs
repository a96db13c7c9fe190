//! A drone task's side of a silent link: what the operator is told, and opening the link
//! again when the old one died, for as long as the firmware can still be caught.
//!
//! The rules of the silence are rpf-link's [`LinkSession`]: it raises `Lost` after
//! `link_lost_s`, `Unreachable` once the firmware's 2 s setpoint watchdog has passed since
//! the last setpoint that could have reached the drone, and sends the landing again when
//! the drone is heard. The flight lands the drone on `LinkSilent` and ends its mission on
//! `LinkLost` (docs/failsafes.md, "Link silent in flight"). Here: the reports to the
//! flight, the notes to the operator (what the drone itself says when it is heard again:
//! "locked" or "motors off" only from its own `supervisor.info`), and the reconnection.

use std::time::Duration;

use rpf_link::session::{DroneCommand, LinkSession, SessionEvent};
use rpf_link::{DroneLink, Telemetry};
use rpf_station::{LinkCommand, LinkReport, MissionCommand, MissionInput};
use tokio::time::Instant;

use super::{Connector, Task};

/// Pause between two attempts to open a link again, so a connector that fails at once
/// does not spin.
const RETRY: Duration = Duration::from_millis(100);

/// What the task remembers of the current silence.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Silence {
    /// When the last sample before the silence came (the session's clock).
    since: Option<Duration>,
    /// The session said the drone is out of reach; the flight was told it is lost.
    gave_up: bool,
    /// The operator was told the drone reports itself locked.
    told_locked: bool,
}

impl Task {
    /// Hands the session's events to the flight and the operator.
    pub(super) fn session_events(&mut self, session: &mut LinkSession, now: Duration) {
        while let Some(event) = session.poll_event() {
            match event {
                SessionEvent::Lost { last_heard } => {
                    self.silence.since = Some(last_heard);
                    if self.silence.gave_up {
                        continue;
                    }
                    let left = session.reachable_until().unwrap_or(now).saturating_sub(now);
                    self.report(LinkReport::Input(MissionInput::LinkSilent));
                    self.note(
                        true,
                        format!(
                            "link silent for {:.2} s: landing it if it flies; trying for {:.2} s more, until \
                             its firmware's setpoint watchdog (2 s after the last setpoint it got) is past",
                            secs(now.saturating_sub(last_heard)),
                            secs(left)
                        ),
                    );
                }
                SessionEvent::Unreachable { last_heard } => self.give_up(now, last_heard),
                SessionEvent::Found => self.report(LinkReport::Input(MissionInput::LinkFound)),
                // Its supervisor's own word (the flight ends a mission in the air on it).
                SessionEvent::Locked if !self.silence.told_locked => {
                    self.silence.told_locked = true;
                    self.note(true, "it reports itself locked: its motors are off until a reboot".to_owned());
                }
                SessionEvent::Stop(outcome) => self.report(LinkReport::Stop(stop_report(outcome))),
                // Battery and lock are the flight's to judge, from the status samples; the
                // others are not the silence's.
                _ => {}
            }
        }
    }

    /// The silence outlasted the firmware's watchdog: the flight is told the drone is lost.
    fn give_up(&mut self, now: Duration, last_heard: Duration) {
        if self.silence.gave_up {
            return;
        }
        self.silence.gave_up = true;
        self.report(LinkReport::Input(MissionInput::LinkLost));
        self.note(
            true,
            format!(
                "link lost: nothing heard for {:.2} s, past the firmware's setpoint watchdog; the station \
                 can no longer reach it (it lands on its own if the landing got through, else its motors \
                 are off); still listening",
                secs(now.saturating_sub(last_heard))
            ),
        );
    }

    /// A telemetry sample came: the first after a silence tells the operator what the
    /// drone itself reports.
    pub(super) fn heard_again(&mut self, now: Duration, sample: &Telemetry) {
        let Some(since) = self.silence.since.take() else { return };
        let s = sample.supervisor();
        let state = if s.locked {
            "it reports itself locked: its motors are off until a reboot"
        } else if s.flying && s.high_level_active {
            "it is flying its landing on board"
        } else if s.flying {
            "it is still on streamed setpoints (levelled out): the landing is sent again"
        } else {
            "it reports itself not flying"
        };
        let after = secs(now.saturating_sub(since));
        let late = if self.silence.gave_up { " (after the station gave up on it)" } else { "" };
        self.silence.told_locked |= s.locked;
        self.note(s.locked, format!("link back after {after:.2} s{late}: {state}"));
    }

    /// The link died during a flight: opens it again until the firmware is out of reach
    /// (the session's window), keeping the commands that come meanwhile. `None` when the
    /// window passed, the station ended, or the drone was given up already.
    pub(super) async fn reopen(
        &mut self,
        connect: &mut Connector,
        session: &mut LinkSession,
        start: Instant,
        pending: &mut Vec<LinkCommand>,
    ) -> Option<DroneLink> {
        let now = self.clock(start);
        session.link_down();
        self.session_events(session, now);
        if self.silence.gave_up {
            return None;
        }
        let until = session.reachable_until()?;
        // The firmware may still be caught at `until` itself; tries and waits end just past
        // it, or a wait that ends at `until` would find it not yet past and try again at once
        // (for ever, on a dry run's paused clock).
        let past = self.instant(start, until.saturating_add(rpf_link::session::JUST_PAST));
        loop {
            let now = self.clock(start);
            if now > until {
                self.give_up(now, self.silence.since.unwrap_or_default());
                return None;
            }
            let attempt = tokio::time::timeout_at(past, connect());
            let opened = tokio::select! {
                biased;
                opened = attempt => opened,
                command = self.commands.recv() => match command {
                    // Nothing can be sent; the session keeps what matters (a landing).
                    Some(c) => {
                        keep(session, now, c, pending);
                        continue;
                    }
                    None => return None,
                },
            };
            match opened {
                Ok(Ok(link)) => {
                    self.note(false, format!("{}: link opened again", link.uri()));
                    session.reconnected();
                    return Some(link);
                }
                Ok(Err(e)) => {
                    tracing::debug!("{}: reconnecting: {e}", self.config.name);
                    let retry = Instant::now() + RETRY;
                    tokio::time::sleep_until(retry.min(past)).await;
                }
                Err(_) => {}
            }
        }
    }
}

/// A command that came while no link was open: a landing latches in the session (sent on
/// the new link by [`LinkSession::reconnected`]); the others wait for the link.
fn keep(session: &mut LinkSession, now: Duration, command: LinkCommand, pending: &mut Vec<LinkCommand>) {
    if let LinkCommand::Mission(MissionCommand::Land { duration }) = command {
        session.handle_command(now, DroneCommand::Land { height_m: 0.0, duration });
        while session.poll_action().is_some() {}
    } else {
        pending.push(command);
    }
}

fn secs(d: Duration) -> f64 {
    d.as_secs_f64()
}

/// rpf-link's word on a stop, as the flight takes it.
fn stop_report(outcome: rpf_link::StopOutcome) -> rpf_station::StopReport {
    match outcome {
        rpf_link::StopOutcome::Confirmed { means, after, locked } => {
            rpf_station::StopReport::Confirmed { means: means.label(), after_s: after.as_secs_f64(), locked }
        }
        rpf_link::StopOutcome::Unconfirmed { supervisor_bits } => {
            rpf_station::StopReport::Unconfirmed { supervisor_bits }
        }
    }
}
