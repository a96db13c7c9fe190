//! The supervisor of a drone task: a task that panics (a bug here or in crazyflie-lib) is
//! the drone's fault, logged with its message and reported to the flight as a lost link
//! (docs/failsafes.md, "drone task panics").

use tokio::sync::mpsc;

use super::Report;

/// Waits for drone `index`'s task; if it panicked, logs the panic as that drone's fault and
/// reports it ([`Report::Panicked`]); the station takes that as a lost link (in the air:
/// `LinkLost`, the others fly on; on the ground: refused). The task's link was dropped
/// with it, so the drone hears no more setpoints: its firmware's watchdog takes over, as
/// for any lost link (docs/failsafes.md).
pub(super) async fn supervise(
    index: usize,
    name: String,
    task: tokio::task::JoinHandle<()>,
    reports: mpsc::UnboundedSender<(usize, Report)>,
) {
    let Err(error) = task.await else { return };
    if !error.is_panic() {
        // Cancelled: the runtime is shutting down.
        return;
    }
    let panic = error.into_panic();
    let message = panic
        .downcast_ref::<String>()
        .map(String::as_str)
        .or_else(|| panic.downcast_ref::<&str>().copied())
        .unwrap_or("(no message)");
    tracing::error!("{name}: drone task panicked: {message}; its link counts as lost");
    let _ = reports.send((index, Report::Panicked(message.to_owned())));
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drone::INJECTED_PANIC;

    #[tokio::test]
    async fn a_panicking_task_is_reported_as_a_lost_link() {
        let (tx, mut rx) = mpsc::unbounded_channel();
        let task = tokio::spawn(async { panic!("{INJECTED_PANIC}") });
        supervise(3, "cf4".into(), task, tx.clone()).await;
        assert_eq!(rx.try_recv(), Ok((3, Report::Panicked(INJECTED_PANIC.to_owned()))));
        // A panic without a message is caught too.
        let task = tokio::spawn(async { std::panic::panic_any(7_u32) });
        supervise(1, "cf2".into(), task, tx.clone()).await;
        assert_eq!(rx.try_recv(), Ok((1, Report::Panicked("(no message)".to_owned()))));
        // A task that ends, or is cancelled at shutdown, reports nothing.
        supervise(3, "cf4".into(), tokio::spawn(async {}), tx.clone()).await;
        let pending = tokio::spawn(std::future::pending::<()>());
        pending.abort();
        supervise(3, "cf4".into(), pending, tx).await;
        assert!(rx.try_recv().is_err());
    }
}
