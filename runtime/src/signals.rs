//! The process's signals as the station's: every signal that ends rpf lands the fleet first.

use tokio::sync::mpsc;

use crate::{Signal, StopSignal};

/// Ctrl-C, SIGTERM, SIGHUP and SIGQUIT as [`Signal::Stop`]s, for as long as the run lasts:
/// each lands the fleet before rpf exits (a second is the emergency stop), where their
/// default would kill rpf with the drones in the air. Installed before anything connects;
/// needs a tokio runtime.
pub fn stop_signals() -> mpsc::UnboundedReceiver<Signal> {
    let (tx, rx) = mpsc::unbounded_channel();
    #[cfg(unix)]
    {
        use tokio::signal::unix::{SignalKind, signal};
        let kinds = [
            (SignalKind::interrupt(), StopSignal::Interrupt),
            (SignalKind::terminate(), StopSignal::Terminate),
            (SignalKind::hangup(), StopSignal::Hangup),
            (SignalKind::quit(), StopSignal::Quit),
        ];
        for (kind, stop) in kinds {
            // Registered here, not in the task: a signal from now on is caught.
            let mut stream = match signal(kind) {
                Ok(s) => s,
                Err(e) => {
                    crate::errln!("warning: cannot catch {stop}: {e}");
                    continue;
                }
            };
            let tx = tx.clone();
            tokio::spawn(async move {
                while stream.recv().await.is_some() {
                    if tx.send(Signal::Stop(stop)).is_err() {
                        return;
                    }
                }
            });
        }
    }
    #[cfg(not(unix))]
    tokio::spawn(async move {
        while tokio::signal::ctrl_c().await.is_ok() {
            if tx.send(Signal::Stop(StopSignal::Interrupt)).is_err() {
                return;
            }
        }
    });
    rx
}
