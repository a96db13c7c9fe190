//! Which stock firmware the simulated Crazyflie runs: the release decides the CRTP protocol
//! version it reports, whether it has the supervisor port, which log groups exist, what
//! `supervisor.info` can say and a few supervisor rules that changed between releases.
//!
//! Facts and where they come from (bitcraze/crazyflie-firmware; docs/simulators.md has the
//! table and what could not be checked):
//! - protocol versions: `CRTP_PROTOCOL_VERSION` (`src/modules/interface/crtp.h`) of each
//!   release, as firmware.md lists them;
//! - the supervisor port (9, `crtp_supervisor.c`) exists from protocol 12; before it, arming
//!   is platform port 13 channel 0 (`platformservice.c`, `platformCommandProcess`, command
//!   `armSystem`, since protocol 6) and the emergency stop is localization port 6 channel 1
//!   types 3/4 (`crtp_localization_service.c`), both still accepted later;
//! - the high-level bits 0x100–0x400 of `supervisor.info` come with PR #1487 (June 2025,
//!   `updateLogData` reading `crtpCommanderHighLevelGetPlannerState`): 2025.09 on;
//! - the landing timeout (PR #1349, Feb 2024: `Landed` waits `LANDING_TIMEOUT_MS` before
//!   `Reset`) is in 2024.10 on; before it `Landed` resets at once;
//! - a disarm in flight resets instead of free-falling into `Locked` from PR #1426 (Oct
//!   2024, "Disarming improvements"): 2025.02 on, with the pre-flight timeout
//!   (`supervisorIsPreflightTimeout`);
//! - the arming Kconfig `MOTORS_REQUIRE_ARMING` (`AUTO_ARMING` in `supervisor.c`) is off on a
//!   Crazyflie 2.1 and on in the 2.1 Brushless and Bolt configurations.

use std::fmt;
use std::str::FromStr;

/// A firmware release the simulated Crazyflie can run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum FirmwareRelease {
    /// 2023.11, CRTP protocol 7.
    R2023_11,
    /// 2024.10, protocol 8.
    R2024_10,
    /// 2025.02, protocol 9.
    R2025_02,
    /// 2025.09, protocol 10.
    R2025_09,
    /// 2025.12.1, protocol 10.
    R2025_12_1,
    /// 2026.04, protocol 12: the supervisor port.
    R2026_04,
    /// 2026.08, protocol 12 (the default).
    #[default]
    R2026_08,
    /// The firmware built for the host as CrazySim's 2024 `sitl-release` fork runs it:
    /// protocol 7 and no `pm` log group (firmware.md, "Seen with the firmware run as a host
    /// process").
    CrazySimSitl,
}

impl FirmwareRelease {
    /// Every release, oldest first, the SITL build last.
    pub const ALL: [FirmwareRelease; 8] = [
        FirmwareRelease::R2023_11,
        FirmwareRelease::R2024_10,
        FirmwareRelease::R2025_02,
        FirmwareRelease::R2025_09,
        FirmwareRelease::R2025_12_1,
        FirmwareRelease::R2026_04,
        FirmwareRelease::R2026_08,
        FirmwareRelease::CrazySimSitl,
    ];

    /// The name `--firmware` takes.
    pub fn name(self) -> &'static str {
        match self {
            FirmwareRelease::R2023_11 => "2023.11",
            FirmwareRelease::R2024_10 => "2024.10",
            FirmwareRelease::R2025_02 => "2025.02",
            FirmwareRelease::R2025_09 => "2025.09",
            FirmwareRelease::R2025_12_1 => "2025.12.1",
            FirmwareRelease::R2026_04 => "2026.04",
            FirmwareRelease::R2026_08 => "2026.08",
            FirmwareRelease::CrazySimSitl => "crazysim",
        }
    }

    /// The release tag the firmware answers a version request with (`V_STAG`,
    /// `versionCommandProcess`). The SITL build's tag is the release its fork was cut from,
    /// assumed 2024.2 (it reports protocol 7, as 2024.2 does; not verified).
    pub fn tag(self) -> &'static str {
        match self {
            FirmwareRelease::CrazySimSitl => "2024.2",
            other => other.name(),
        }
    }

    /// `CRTP_PROTOCOL_VERSION` (`crtp.h`), the answer to a protocol-version request.
    pub fn protocol_version(self) -> u8 {
        match self {
            FirmwareRelease::R2023_11 | FirmwareRelease::CrazySimSitl => 7,
            FirmwareRelease::R2024_10 => 8,
            FirmwareRelease::R2025_02 => 9,
            FirmwareRelease::R2025_09 | FirmwareRelease::R2025_12_1 => 10,
            FirmwareRelease::R2026_04 | FirmwareRelease::R2026_08 => 12,
        }
    }

    /// Whether CRTP port 9 (`CRTP_PORT_SUPERVISOR`) is served; before protocol 12 nothing
    /// listens there and its packets are dropped unanswered.
    pub fn has_supervisor_port(self) -> bool {
        self.protocol_version() >= 12
    }

    /// Whether the `pm` log group (`pm.vbat`, `pm.state`) exists: in every stock build, not
    /// in CrazySim's SITL, which has no power-management driver.
    pub fn has_pm_log(self) -> bool {
        self != FirmwareRelease::CrazySimSitl
    }

    /// Whether `supervisor.info` carries the high-level commander's bits 0x100–0x400
    /// (PR #1487, in 2025.09 on).
    pub fn has_high_level_info(self) -> bool {
        matches!(
            self,
            FirmwareRelease::R2025_09
                | FirmwareRelease::R2025_12_1
                | FirmwareRelease::R2026_04
                | FirmwareRelease::R2026_08
        )
    }

    /// The supervisor's rules of this release.
    pub fn supervisor_rules(self) -> SupervisorRules {
        let since_2024_10 = !matches!(self, FirmwareRelease::R2023_11);
        let since_2025_02 = !matches!(
            self,
            FirmwareRelease::R2023_11 | FirmwareRelease::R2024_10 | FirmwareRelease::CrazySimSitl
        );
        SupervisorRules {
            landing_timeout: since_2024_10,
            disarm_resets: since_2025_02,
            preflight_timeout: since_2025_02,
        }
    }

    /// Every name `--firmware` takes, for messages.
    pub fn names() -> String {
        let mut names: Vec<String> = Self::ALL.iter().map(|r| r.name().to_owned()).collect();
        names.push(format!("each with {ARMING_SUFFIX}"));
        names.join(", ")
    }
}

impl fmt::Display for FirmwareRelease {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Supervisor rules that changed between releases (`supervisor_state_machine.c`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SupervisorRules {
    /// `Landed` waits `LANDING_TIMEOUT_MS` (or a disarm) before `Reset`; without it the
    /// supervisor resets the moment it sees the drone landed.
    pub landing_timeout: bool,
    /// A disarm in flight moves to `Reset` (motors off where the drone is); without it the
    /// disarm is read as an emergency and the drone free-falls into `Locked`.
    pub disarm_resets: bool,
    /// `ReadyToFly` gives up its arming after `PREFLIGHT_TIMEOUT_MS` without a take-off.
    pub preflight_timeout: bool,
}

/// Whether the build arms itself (Kconfig `MOTORS_REQUIRE_ARMING`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum Arming {
    /// `AUTO_ARMING`: the Crazyflie 2.1 default; the supervisor arms itself whenever its
    /// pre-flight checks pass.
    #[default]
    Auto,
    /// The 2.1 Brushless and Bolt configurations: a client must arm the drone.
    Required,
}

/// The suffix of a `--firmware` name for an arming-required build.
pub const ARMING_SUFFIX: &str = "-brushless";

/// One firmware build: a release and its arming configuration. Parsed from `--firmware`
/// names such as `2026.08`, `2025.02-brushless` or `crazysim`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct FirmwareBuild {
    /// The release.
    pub release: FirmwareRelease,
    /// Its arming configuration.
    pub arming: Arming,
}

impl FirmwareBuild {
    /// A Crazyflie 2.1 (auto-arming) build of `release`.
    pub fn new(release: FirmwareRelease) -> Self {
        Self { release, arming: Arming::Auto }
    }

    /// The same release built to require arming (2.1 Brushless, Bolt).
    pub fn arming_required(self) -> Self {
        Self { arming: Arming::Required, ..self }
    }
}

impl fmt::Display for FirmwareBuild {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.arming {
            Arming::Auto => write!(f, "{}", self.release),
            Arming::Required => write!(f, "{}{ARMING_SUFFIX}", self.release),
        }
    }
}

/// A `--firmware` name that names no known build.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown firmware {given:?}: the known ones are {}", FirmwareRelease::names())]
pub struct UnknownFirmware {
    /// The name as given.
    pub given: String,
}

impl FromStr for FirmwareBuild {
    type Err = UnknownFirmware;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let name = s.trim();
        let (release, arming) = match name.strip_suffix(ARMING_SUFFIX) {
            Some(release) => (release, Arming::Required),
            None => (name, Arming::Auto),
        };
        FirmwareRelease::ALL
            .iter()
            .find(|r| r.name().eq_ignore_ascii_case(release))
            .map(|&release| FirmwareBuild { release, arming })
            .ok_or_else(|| UnknownFirmware { given: s.to_owned() })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn releases_report_the_protocol_firmware_md_lists() {
        let versions: Vec<_> =
            FirmwareRelease::ALL.iter().map(|r| (r.name(), r.protocol_version())).collect();
        assert_eq!(
            versions,
            [
                ("2023.11", 7),
                ("2024.10", 8),
                ("2025.02", 9),
                ("2025.09", 10),
                ("2025.12.1", 10),
                ("2026.04", 12),
                ("2026.08", 12),
                ("crazysim", 7),
            ]
        );
        let with_port_9: Vec<_> =
            FirmwareRelease::ALL.iter().filter(|r| r.has_supervisor_port()).map(|r| r.name()).collect();
        assert_eq!(with_port_9, ["2026.04", "2026.08"]);
        assert!(!FirmwareRelease::CrazySimSitl.has_pm_log());
        assert!(FirmwareRelease::ALL[..7].iter().all(|r| r.has_pm_log()));
    }

    #[test]
    fn names_parse_with_their_arming_and_unknown_ones_list_the_known() {
        assert_eq!("2026.08".parse(), Ok(FirmwareBuild::default()));
        assert_eq!(
            "2025.02-brushless".parse(),
            Ok(FirmwareBuild { release: FirmwareRelease::R2025_02, arming: Arming::Required })
        );
        assert_eq!("CrazySim".parse::<FirmwareBuild>().map(|b| b.release), Ok(FirmwareRelease::CrazySimSitl));
        let error = "2024.02".parse::<FirmwareBuild>().unwrap_err().to_string();
        assert_eq!(
            error,
            "unknown firmware \"2024.02\": the known ones are 2023.11, 2024.10, 2025.02, 2025.09, \
             2025.12.1, 2026.04, 2026.08, crazysim, each with -brushless"
        );
        for build in FirmwareRelease::ALL.map(FirmwareBuild::new) {
            assert_eq!(build.to_string().parse(), Ok(build));
            assert_eq!(build.arming_required().to_string().parse(), Ok(build.arming_required()));
        }
    }
}
