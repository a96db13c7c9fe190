//! The simulated drone's log and param tables of contents: a small, realistic subset of the
//! firmware's, enough for the station (battery, supervisor state, estimate) and for the
//! params labs set before flying with mocap.

/// Log TOC type bytes (`logGetType`): storage type of each variable.
pub mod log_type {
    /// uint8_t
    pub const U8: u8 = 1;
    /// uint16_t
    pub const U16: u8 = 2;
    /// uint32_t
    pub const U32: u8 = 3;
    /// int8_t
    pub const I8: u8 = 4;
    /// int16_t
    pub const I16: u8 = 5;
    /// int32_t
    pub const I32: u8 = 6;
    /// float
    pub const F32: u8 = 7;
}

/// Param TOC type bytes (low nibble; bit 6 marks read-only).
pub mod param_type {
    /// uint8_t
    pub const U8: u8 = 0x08;
    /// uint16_t
    pub const U16: u8 = 0x09;
    /// float
    pub const F32: u8 = 0x06;
    /// Read-only flag.
    pub const READ_ONLY: u8 = 0x40;
}

/// What a log variable reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LogSource {
    /// `pm.vbat`, V.
    BatteryVoltage,
    /// `pm.state` (0 battery … 3 low power, 4 shutdown).
    PowerState,
    /// `supervisor.info`: the supervisor bitfield.
    SupervisorInfo,
    /// `stateEstimate.x`/`y`/`z`, m (axis 0..2).
    Estimate(usize),
    /// `stateEstimate.yaw`, degrees.
    EstimateYawDeg,
    /// `stateEstimateZ.x`/`y`/`z`: the estimate in millimetres, int16 (axis 0..2).
    EstimateMm(usize),
    /// `kalman.varPX`/`varPY`/`varPZ`, m² (axis 0..2).
    PositionVariance(usize),
}

/// The log TOC: name, type, source, in TOC-index order.
pub const LOG_TOC: &[(&str, u8, LogSource)] = &[
    ("pm.vbat", log_type::F32, LogSource::BatteryVoltage),
    ("pm.state", log_type::I8, LogSource::PowerState),
    ("supervisor.info", log_type::U16, LogSource::SupervisorInfo),
    ("stateEstimate.x", log_type::F32, LogSource::Estimate(0)),
    ("stateEstimate.y", log_type::F32, LogSource::Estimate(1)),
    ("stateEstimate.z", log_type::F32, LogSource::Estimate(2)),
    ("stateEstimate.yaw", log_type::F32, LogSource::EstimateYawDeg),
    ("stateEstimateZ.x", log_type::I16, LogSource::EstimateMm(0)),
    ("stateEstimateZ.y", log_type::I16, LogSource::EstimateMm(1)),
    ("stateEstimateZ.z", log_type::I16, LogSource::EstimateMm(2)),
    ("kalman.varPX", log_type::F32, LogSource::PositionVariance(0)),
    ("kalman.varPY", log_type::F32, LogSource::PositionVariance(1)),
    ("kalman.varPZ", log_type::F32, LogSource::PositionVariance(2)),
];

/// The log TOC of `release`: [`LOG_TOC`] less the groups the release has no driver for
/// (the `pm` group on CrazySim's SITL build, firmware.md).
pub fn log_toc(release: super::FirmwareRelease) -> Vec<(&'static str, u8, LogSource)> {
    LOG_TOC.iter().copied().filter(|(name, ..)| release.has_pm_log() || !name.starts_with("pm.")).collect()
}

/// The param TOC: name, type byte, default value, in TOC-index order.
pub const PARAM_TOC: &[(&str, u8, f64)] = &[
    ("stabilizer.estimator", param_type::U8, 2.0),
    ("stabilizer.controller", param_type::U8, 1.0),
    ("stabilizer.stop", param_type::U8, 0.0),
    ("kalman.resetEstimation", param_type::U8, 0.0),
    ("locSrv.extPosStdDev", param_type::F32, 0.01),
    ("locSrv.extQuatStdDev", param_type::F32, 4.5e-3),
    ("hlCommander.groupmask", param_type::U8, 0.0),
    ("commander.enHighLevel", param_type::U8, 1.0),
    ("deck.bcLighthouse4", param_type::U8 | param_type::READ_ONLY, 0.0),
];

/// Bytes of one value of a log type; `None` for types the simulator does not serve.
pub fn log_value_bytes(log_type: u8, value: f64) -> Option<heapless::Vec<u8, 8>> {
    let bytes: &[u8] = match log_type {
        log_type::U8 => &(value.clamp(0.0, 255.0) as u8).to_le_bytes(),
        log_type::U16 => &(value.clamp(0.0, 65535.0) as u16).to_le_bytes(),
        log_type::U32 => &(value.max(0.0) as u32).to_le_bytes(),
        log_type::I8 => &(value.clamp(-128.0, 127.0) as i8).to_le_bytes(),
        log_type::I16 => &(value.clamp(-32768.0, 32767.0) as i16).to_le_bytes(),
        log_type::I32 => &(value as i32).to_le_bytes(),
        log_type::F32 => &(value as f32).to_le_bytes(),
        _ => return None,
    };
    heapless::Vec::from_slice(bytes).ok()
}

/// Bytes of a param value of `param_type` (read-only flag ignored).
pub fn param_value_bytes(param_type: u8, value: f64) -> heapless::Vec<u8, 8> {
    let bytes: &[u8] = match param_type & 0x0F {
        param_type::U8 => &(value.clamp(0.0, 255.0) as u8).to_le_bytes(),
        param_type::U16 => &(value.clamp(0.0, 65535.0) as u16).to_le_bytes(),
        _ => &(value as f32).to_le_bytes(),
    };
    heapless::Vec::from_slice(bytes).unwrap_or_default()
}

/// Size in bytes of a param type's values.
pub fn param_size(param_type: u8) -> usize {
    match param_type & 0x0F {
        param_type::U8 => 1,
        param_type::U16 => 2,
        _ => 4,
    }
}

/// A param value back from its bytes.
pub fn param_value(param_type: u8, bytes: &[u8]) -> Option<f64> {
    Some(match param_type & 0x0F {
        param_type::U8 => f64::from(*bytes.first()?),
        param_type::U16 => f64::from(u16::from_le_bytes(bytes.try_into().ok()?)),
        _ => f64::from(f32::from_le_bytes(bytes.try_into().ok()?)),
    })
}

/// A stable identifier for a TOC (FNV-1a over names and types), sent where the firmware
/// sends the TOC's CRC32: TOC caches key on it, so it changes whenever the table does.
pub fn toc_id<'a>(entries: impl Iterator<Item = (&'a str, u8)>) -> u32 {
    let mut hash: u32 = 0x811C_9DC5;
    for (name, ty) in entries {
        for b in name.bytes().chain([0, ty]) {
            hash = (hash ^ u32::from(b)).wrapping_mul(0x0100_0193);
        }
    }
    hash
}

#[cfg(test)]
mod tests {
    use super::*;
    use rpf_link::codec::TocItemName;

    #[test]
    fn every_name_fits_a_toc_item_packet() {
        for name in LOG_TOC.iter().map(|e| e.0).chain(PARAM_TOC.iter().map(|e| e.0)) {
            assert!(TocItemName::parse(name).is_some(), "{name}");
        }
    }

    #[test]
    fn values_round_trip_through_their_bytes() {
        for &(_, ty, default) in PARAM_TOC {
            let bytes = param_value_bytes(ty, default);
            assert_eq!(bytes.len(), param_size(ty));
            let back = param_value(ty, &bytes).expect("right size");
            assert!((back - default).abs() < 1e-6);
        }
        assert_eq!(log_value_bytes(log_type::I8, -3.0).as_deref(), Some(&[0xFD][..]));
        assert_eq!(log_value_bytes(8, 1.0), None);
    }

    #[test]
    fn the_sitl_build_has_no_pm_group() {
        use super::super::FirmwareRelease;
        let sitl = log_toc(FirmwareRelease::CrazySimSitl);
        assert!(sitl.iter().all(|(name, ..)| !name.starts_with("pm.")));
        assert!(sitl.iter().any(|(name, ..)| *name == "supervisor.info"));
        assert_eq!(log_toc(FirmwareRelease::R2023_11).len(), LOG_TOC.len());
    }

    #[test]
    fn the_toc_id_changes_with_the_table() {
        let a = toc_id(LOG_TOC.iter().map(|e| (e.0, e.1)));
        let b = toc_id(LOG_TOC.iter().skip(1).map(|e| (e.0, e.1)));
        assert_ne!(a, b);
    }
}
