//! The signals that end a session, as the flight takes them ([`super::Flight::handle_signal`]):
//! the first lands every drone, the next (of any kind) is the emergency stop.

/// A signal that ends the session; each lands the fleet first.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopSignal {
    /// SIGINT: Ctrl-C.
    Interrupt,
    /// SIGTERM: `kill`, a service manager stopping it.
    Terminate,
    /// SIGHUP: the terminal closed, the SSH session was lost.
    Hangup,
    /// SIGQUIT: Ctrl-\.
    Quit,
}

impl StopSignal {
    /// The signal's number on Linux and the BSDs; the exit code is 128 plus it.
    pub fn number(self) -> u8 {
        match self {
            StopSignal::Hangup => 1,
            StopSignal::Interrupt => 2,
            StopSignal::Quit => 3,
            StopSignal::Terminate => 15,
        }
    }
}

impl std::fmt::Display for StopSignal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            StopSignal::Interrupt => "SIGINT",
            StopSignal::Terminate => "SIGTERM",
            StopSignal::Hangup => "SIGHUP",
            StopSignal::Quit => "SIGQUIT",
        })
    }
}
