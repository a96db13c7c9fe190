//! The log subsystem of the simulated firmware (`log.c`): block control with the
//! firmware's errnos, and the samples of each started block at its period.

use std::time::Duration;

use rpf_link::codec::{Downlink, LogControl, LogVariable};

use super::super::SimCrazyflie;
use super::super::toc::{LogSource, log_value_bytes};
use super::{
    E2BIG, EEXIST, EINVAL, ENOENT, ENOMEM, LOG_DATA_BYTES, LogBlock, MAX_LOG_BLOCKS, MAX_LOG_VARIABLES,
    SimFirmware, ignore,
};

impl SimFirmware {
    pub(super) fn log_control(&mut self, now: Duration, control: LogControl) {
        let (command, block, error) = match control {
            LogControl::Reset => {
                self.blocks.clear();
                (0x05, 0, 0)
            }
            LogControl::CreateBlock { block, variables } => {
                let error = if self.blocks.contains_key(&block) {
                    EEXIST
                } else if self.log_memory_full || self.blocks.len() >= MAX_LOG_BLOCKS {
                    ENOMEM
                } else {
                    self.blocks.insert(
                        block,
                        LogBlock { variables: Vec::new(), period: Duration::ZERO, next_due: None },
                    );
                    self.append(block, &variables)
                };
                (0x06, block, error)
            }
            LogControl::AppendBlock { block, variables } => (0x07, block, self.append(block, &variables)),
            LogControl::DeleteBlock { block } => {
                (0x02, block, if self.blocks.remove(&block).is_some() { 0 } else { ENOENT })
            }
            LogControl::StartBlock { block, period_10ms } => {
                let error = match self.blocks.get_mut(&block) {
                    None => ENOENT,
                    Some(_) if period_10ms == 0 => EINVAL,
                    Some(b) => {
                        b.period = Duration::from_millis(10 * u64::from(period_10ms));
                        b.next_due = Some(now);
                        0
                    }
                };
                (0x03, block, error)
            }
            LogControl::StopBlock { block } => {
                let error = match self.blocks.get_mut(&block) {
                    None => ENOENT,
                    Some(b) => {
                        b.next_due = None;
                        0
                    }
                };
                (0x04, block, error)
            }
            other => return ignore(&other),
        };
        self.send(Downlink::LogControlAck { command, block, error });
    }

    fn append(&mut self, block: u8, variables: &[LogVariable]) -> u8 {
        let total: usize = self.blocks.values().map(|b| b.variables.len()).sum();
        let Some(b) = self.blocks.get_mut(&block) else { return ENOENT };
        if total + variables.len() > MAX_LOG_VARIABLES {
            return ENOMEM;
        }
        let mut bytes: usize = b.variables.iter().map(|v| log_size(v.log_type)).sum();
        for v in variables {
            match self.log_toc.get(usize::from(v.id)) {
                None => return ENOENT,
                Some(&(_, ty, _)) if v.log_type & 0x0F != ty => return EINVAL,
                Some(_) => {}
            }
            bytes += log_size(v.log_type);
            if bytes > LOG_DATA_BYTES || log_value_bytes(fetch_type(v.log_type), 0.0).is_none() {
                return E2BIG;
            }
        }
        b.variables.extend_from_slice(variables);
        0
    }

    pub(super) fn emit_log_sample(&mut self, id: u8, at: Duration) {
        let Some(block) = self.blocks.get_mut(&id) else { return };
        block.next_due = Some(at.saturating_add(block.period));
        let mut values = heapless::Vec::<u8, 26>::new();
        for v in &block.variables {
            let Some(&(_, _, source)) = self.log_toc.get(usize::from(v.id)) else { continue };
            let value = log_source_value(&self.drone, source);
            if let Some(bytes) = log_value_bytes(fetch_type(v.log_type), value) {
                // `append` kept the block within 26 bytes.
                let _ = values.extend_from_slice(&bytes);
            }
        }
        let timestamp_ms = (at.as_millis() & 0x00FF_FFFF) as u32;
        self.send(Downlink::LogData { block: id, timestamp_ms, values });
    }
}

/// The type a log variable is sent as: the requested fetch type (high nibble) or its own.
fn fetch_type(log_type: u8) -> u8 {
    match log_type >> 4 {
        0 => log_type & 0x0F,
        fetch => fetch,
    }
}

fn log_size(log_type: u8) -> usize {
    match fetch_type(log_type) {
        1 | 4 => 1,
        2 | 5 | 8 => 2,
        _ => 4,
    }
}

fn log_source_value(drone: &SimCrazyflie, source: LogSource) -> f64 {
    match source {
        LogSource::BatteryVoltage => drone.battery_voltage(),
        LogSource::PowerState => f64::from(drone.power_state() as i8),
        LogSource::SupervisorInfo => f64::from(drone.supervisor_bits()),
        LogSource::Estimate(axis) => drone.estimate()[axis.min(2)],
        LogSource::EstimateYawDeg => drone.yaw().to_degrees(),
        LogSource::EstimateMm(axis) => (drone.estimate()[axis.min(2)] * 1000.0).round(),
        LogSource::PositionVariance(axis) => drone.position_variance_m2()[axis.min(2)],
    }
}
