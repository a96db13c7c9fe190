//! Recorded against replayed events: did `rpf replay` decide what the flight decided, at the
//! same instants (every phase, failsafe, refusal and landing)?

use std::fmt;

use super::RecordedEvent;

/// How a replay's events compare with a recording's.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EventComparison {
    /// Events compared, in order, up to the first difference.
    pub compared: usize,
    /// Recorded events in all.
    pub recorded: usize,
    /// Replayed events in all.
    pub replayed: usize,
    /// The first pair that differs (one side `None` where a list ran out first).
    pub first_difference: Option<(Option<RecordedEvent>, Option<RecordedEvent>)>,
}

impl EventComparison {
    /// Whether the replay's events are the recording's, one for one.
    pub fn same(&self) -> bool {
        self.first_difference.is_none()
    }
}

/// The event as compared: its time, kind, drone and words, less who sent a command (a
/// replay takes the recorded commands from the recording, not from a client).
fn key(e: &RecordedEvent) -> (f64, &str, Option<&str>, &str) {
    let text = e.text.split_once(" (from ").map_or(e.text.as_str(), |(head, _)| head);
    (e.t, e.kind.as_str(), e.drone.as_deref(), text)
}

/// Walks `recorded` and `replayed` in order and names the first pair that differs in
/// time (beyond `tolerance_s`), kind, drone or text. Only the flight's own decisions are
/// compared: the drone links' narration (kind `link`) comes from whichever drones the
/// replay flies, and a live client's refused command (kind `refused`) is not an input the
/// recording keeps (it changed nothing).
pub fn compare_events(
    recorded: &[RecordedEvent],
    replayed: &[RecordedEvent],
    tolerance_s: f64,
) -> EventComparison {
    const NOT_DECISIONS: [&str; 2] = ["link", "refused"];
    let decisions = |list: &[RecordedEvent]| -> Vec<RecordedEvent> {
        list.iter().filter(|e| !NOT_DECISIONS.contains(&e.kind.as_str())).cloned().collect()
    };
    let (a, b) = (decisions(recorded), decisions(replayed));
    let mut out = EventComparison { recorded: a.len(), replayed: b.len(), ..EventComparison::default() };
    for i in 0..a.len().max(b.len()) {
        let (x, y) = (a.get(i), b.get(i));
        let same = match (x, y) {
            (Some(x), Some(y)) => {
                let ((tx, kx, dx, sx), (ty, ky, dy, sy)) = (key(x), key(y));
                (tx - ty).abs() <= tolerance_s && (kx, dx, sx) == (ky, dy, sy)
            }
            _ => false,
        };
        if !same {
            out.first_difference = Some((x.cloned(), y.cloned()));
            return out;
        }
        out.compared += 1;
    }
    out
}

impl fmt::Display for EventComparison {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let show = |e: &Option<RecordedEvent>| match e {
            Some(e) => format!("t = {:.2} s {} {:?}", e.t, e.kind, e.text),
            None => "nothing".to_owned(),
        };
        match &self.first_difference {
            None => write!(f, "{} events compared, all the same", self.compared),
            Some((recorded, replayed)) => write!(
                f,
                "{} events the same, then recorded {}, replayed {} ({} recorded, {} replayed in all)",
                self.compared,
                show(recorded),
                show(replayed),
                self.recorded,
                self.replayed
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn event(t: f64, kind: &str, text: &str) -> RecordedEvent {
        RecordedEvent { t, kind: kind.into(), drone: Some("cf1".into()), text: text.into() }
    }

    #[test]
    fn the_first_difference_is_named_and_link_narration_and_clients_are_not_compared() {
        let recorded = [
            event(1.0, "phase", "cf1: taking off"),
            event(1.0, "link", "cf1: connected"),
            event(2.0, "operator", "cf1: goal (1, 2) (from client 1 on 127.0.0.1:5000)"),
            event(3.0, "safety", "cf1 lands: battery critical"),
        ];
        let replayed = [
            event(1.0, "phase", "cf1: taking off"),
            event(2.0, "operator", "cf1: goal (1, 2)"),
            event(3.1, "safety", "cf1 lands: battery critical"),
        ];
        let c = compare_events(&recorded, &replayed, 1e-6);
        assert_eq!(c.compared, 2);
        assert!(!c.same());
        let text = c.to_string();
        assert!(text.contains("2 events the same, then recorded t = 3.00 s safety"), "{text}");
        assert!(compare_events(&recorded, &replayed[..2], 1e-6).to_string().contains("replayed nothing"));
        assert!(compare_events(&recorded, &recorded, 0.0).same());
    }
}
