//! The drone's log blocks as the station reads them: the telemetry block and the on-board
//! pose block, each checked against the drone's log TOC before it is made, every await
//! bounded and crazyflie-lib's panic on a short packet contained.

use std::time::Duration;

use crazyflie_lib::Value;
use crazyflie_lib::subsystems::log::{LogPeriod, LogStream};
use futures::FutureExt;

use super::{DroneLink, LinkError, panic_text};
use crate::telemetry::{BATTERY_VARIABLES, POSE_VARIABLES, PoseLogSample, TELEMETRY_VARIABLES, Telemetry};

impl DroneLink {
    /// Starts a telemetry log block (battery, power state, supervisor state, the position
    /// estimate and its Kalman variances) at `period` (10 ms to 2.55 s).
    ///
    /// Every variable must be in the drone's log TOC, or [`LinkError::MissingVariable`]
    /// names the first that is not, except the battery's (`pm.vbat`, `pm.state`): a drone
    /// without a `pm` group (the firmware run as a host process, CrazySim's 2024 build) has
    /// no battery to read, so its block goes without them and the stream says so
    /// ([`TelemetryStream::has_battery`]); its samples read NaN volts.
    pub async fn start_telemetry(&self, period: Duration) -> Result<TelemetryStream<'_>, LinkError> {
        let names = self.cf.log.names();
        let present = |v: &&str| names.iter().any(|n| n == v);
        let has_battery = BATTERY_VARIABLES.iter().all(present);
        let wanted: Vec<&str> = TELEMETRY_VARIABLES
            .iter()
            .copied()
            .filter(|v| has_battery || !BATTERY_VARIABLES.contains(v))
            .collect();
        if let Some(missing) = wanted.iter().find(|v| !present(v)) {
            return Err(LinkError::MissingVariable {
                uri: self.uri.clone(),
                block: "telemetry",
                variable: (*missing).to_owned(),
            });
        }
        let block = self.start_block(&wanted, period, &TELEMETRY_STEPS).await?;
        Ok(TelemetryStream { block, has_battery })
    }

    /// Starts the pose log block (`stateEstimate.x/y/z` and `.yaw`, floats: 16 bytes) at
    /// `period` (10 ms to 2.55 s): the drone's own position for a fleet positioned on board
    /// (Lighthouse, Loco, CrazySim), which the station plans on instead of Motive's.
    pub async fn start_pose_log(&self, period: Duration) -> Result<PoseStream<'_>, LinkError> {
        let names = self.cf.log.names();
        if let Some(missing) = POSE_VARIABLES.iter().find(|v| !names.iter().any(|n| n == *v)) {
            let (uri, variable) = (self.uri.clone(), (*missing).to_owned());
            return Err(LinkError::MissingVariable { uri, block: "pose", variable });
        }
        let block = self.start_block(&POSE_VARIABLES, period, &POSE_STEPS).await?;
        Ok(PoseStream { block })
    }

    async fn start_block(
        &self,
        variables: &[&str],
        period: Duration,
        steps: &'static LogSteps,
    ) -> Result<LogBlock<'_>, LinkError> {
        let mut block = self.bounded(steps.create, self.cf.log.create_block()).await?;
        for name in variables {
            self.bounded(steps.add, block.add_variable(name)).await?;
        }
        let period = LogPeriod::from_millis(period.as_millis().try_into().unwrap_or(u64::MAX))
            .map_err(self.lib(steps.period))?;
        let stream = self.bounded(steps.start, block.start(period)).await?;
        Ok(LogBlock { link: self, stream, what: steps.sample })
    }
}

/// What each step of starting and reading a log block is called in its errors.
struct LogSteps {
    create: &'static str,
    add: &'static str,
    period: &'static str,
    start: &'static str,
    sample: &'static str,
}

const TELEMETRY_STEPS: LogSteps = LogSteps {
    create: "create telemetry block",
    add: "add telemetry variable",
    period: "telemetry period",
    start: "start telemetry",
    sample: "telemetry sample",
};

const POSE_STEPS: LogSteps = LogSteps {
    create: "create pose log block",
    add: "add pose log variable",
    period: "pose log period",
    start: "start pose log",
    sample: "pose sample",
};

/// A started log block; dropping it deletes the block on the drone.
struct LogBlock<'a> {
    link: &'a DroneLink,
    stream: LogStream,
    what: &'static str,
}

impl LogBlock<'_> {
    /// The next sample, bounded by the request timeout: a log stream that stops (lost link)
    /// gives a timeout error instead of waiting forever.
    ///
    /// A log packet too short for the block panics inside crazyflie-lib 0.8.2's
    /// `LogStream::next` (docs/link.md, "Upstream bugs"); that panic is caught at this
    /// boundary and the sample is an error ([`LinkError::Malformed`]): the packet was already
    /// taken off the stream, which stays usable for the next one.
    async fn next(&self) -> Result<crazyflie_lib::subsystems::log::LogData, LinkError> {
        let what = self.what;
        let next = std::panic::AssertUnwindSafe(self.stream.next()).catch_unwind();
        match self.link.bounded(what, next.map(Ok)).await? {
            Ok(data) => data.map_err(self.link.lib(what)),
            Err(panic) => {
                let (uri, reason) = (self.link.uri.clone(), panic_text(&panic));
                Err(LinkError::Malformed { uri, what, reason })
            }
        }
    }
}

fn value_of(data: &crazyflie_lib::subsystems::log::LogData, name: &str) -> f64 {
    data.data.get(name).map(Value::to_f64_lossy).unwrap_or(f64::NAN)
}

/// Started telemetry; dropping it deletes the log block on the drone.
pub struct TelemetryStream<'a> {
    block: LogBlock<'a>,
    has_battery: bool,
}

impl TelemetryStream<'_> {
    /// Whether the drone logs its battery (`pm.vbat`, `pm.state`); without, every sample
    /// reads NaN volts and power state -1.
    pub fn has_battery(&self) -> bool {
        self.has_battery
    }

    /// The next sample ([`LogBlock::next`]'s bound and panic containment).
    pub async fn next(&self) -> Result<Telemetry, LinkError> {
        let data = self.block.next().await?;
        let value = |name: &str| value_of(&data, name);
        let mm = |name: &str| (value(name) / 1000.0) as f32;
        let var = |name: &str| value(name) as f32;
        Ok(Telemetry {
            timestamp_ms: data.timestamp,
            battery_v: value("pm.vbat") as f32,
            power_state: if self.has_battery { value("pm.state") as i8 } else { -1 },
            supervisor_bits: value("supervisor.info") as u16,
            estimate_m: [mm("stateEstimateZ.x"), mm("stateEstimateZ.y"), mm("stateEstimateZ.z")],
            position_variance_m2: [var("kalman.varPX"), var("kalman.varPY"), var("kalman.varPZ")],
        })
    }
}

/// A started pose log block; dropping it deletes the block on the drone.
pub struct PoseStream<'a> {
    block: LogBlock<'a>,
}

impl PoseStream<'_> {
    /// The next pose ([`LogBlock::next`]'s bound and panic containment).
    pub async fn next(&self) -> Result<PoseLogSample, LinkError> {
        let data = self.block.next().await?;
        let value = |name: &str| value_of(&data, name) as f32;
        Ok(PoseLogSample {
            timestamp_ms: data.timestamp,
            position_m: [value("stateEstimate.x"), value("stateEstimate.y"), value("stateEstimate.z")],
            yaw_rad: value("stateEstimate.yaw").to_radians(),
        })
    }
}
