//! The station's start: the [`Flight`] built with what only the runtime knows (which radios
//! it broadcasts on, the time limit, whether it replays), then the tasks around it.

use rpf_link::radio::PoseBroadcaster;
use rpf_station::{Flight, Planning, Via};

use crate::drone::Connector;
use crate::output::Output;
use crate::record::RecordTx;
use crate::spawn::{spawn_drones, spawn_radios};
use crate::timeline::Recorded;
use crate::{Options, Station, link_reports, pacing, tick_watch};

impl Station {
    /// Starts the drone and radio tasks. A replay (`recorded`) starts at its recording's
    /// first frame, skips the pre-flight gates and keeps its setpoints for the comparison.
    pub(crate) fn start(
        options: &Options,
        planning: Planning,
        recorded: Option<&Recorded>,
        connectors: Vec<Option<Connector>>,
        broadcasters: Vec<Option<PoseBroadcaster>>,
        records: Option<RecordTx>,
    ) -> Self {
        let fleet = &options.fleet;
        let names: Vec<String> = fleet.drones.iter().map(|d| d.name.clone()).collect();
        let start_t = recorded.map_or(0.0, Recorded::start_t);
        // Only a replay compares its setpoints with the recording's; a flight need not keep
        // them. A replay's Motive is a recording: its drones' pre-flight gates passed in the
        // recorded flight, and here would compare a drone with poses of the past
        // (Mission::skip_preflight).
        let keep_setpoints = recorded.is_some();
        // A replay of a recording with the drones' reports runs the gates again on them.
        let plays_reports = recorded.is_some_and(Recorded::plays_reports);
        let broadcasting: Vec<bool> = broadcasters.iter().map(Option::is_some).collect();
        let flight = Flight::new(fleet, planning, start_t)
            .with_time_limit(options.time_limit)
            .with_broadcasts(|r| broadcasting.get(r).copied().unwrap_or(false));
        let flight = if keep_setpoints && !plays_reports { flight.without_preflight() } else { flight };
        let mut joins = Vec::new();
        let radios = spawn_radios(fleet.radios.len(), broadcasters, records.as_ref(), &mut joins);
        let (reports_tx, reports) = tokio::sync::mpsc::unbounded_channel();
        let unicast: Vec<bool> =
            (0..fleet.drones.len()).map(|i| flight.forwards_via(i) == Some(Via::Unicast)).collect();
        let drones = spawn_drones(options, connectors, &unicast, &reports_tx, records.as_ref(), &mut joins);
        Station {
            flight,
            names: names.clone(),
            drones,
            radios,
            ids: fleet.drones.iter().map(|d| d.uri.radio_id().unwrap_or(0)).collect(),
            joins,
            reports,
            records,
            output: Output::new(options.status, names),
            recorder: None,
            record_error: None,
            ticks: tick_watch::TickWatch::new(1.0 / fleet.planner.rate_hz),
            stalls: options.stalls.clone(),
            period: 1.0 / fleet.planner.rate_hz,
            speed: options.speed,
            setpoints: Vec::new(),
            events: Vec::new(),
            keep_setpoints,
            panic_tasks: options.panic_tasks.clone(),
            onboard: fleet.mocap.onboard().then(|| (options.clock.clone(), 0)),
            bodies: link_reports::recorded_bodies(fleet),
            live: None,
            client: None,
            clock: options.clock.clone(),
            pacer: options.simulated.map(pacing::Pacer::new),
            frames: 0,
            received: std::time::Duration::ZERO,
            ticks_run: 0,
            plays_reports,
        }
    }
}
