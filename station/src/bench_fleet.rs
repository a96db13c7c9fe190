//! The fleets of the latency bench (`rpf sim --bench`): a fleet file's settings flown by
//! `n` drones on a ring, ten per radio, so the bench measures the station at fleet sizes
//! the lab does not have, with the planner, safety and mocap settings the file gives.
//!
//! Every drone copies the file's first drone and every radio its first radio; only names,
//! URIs, radios, starts and goals differ. Radio `r` is dongle `r` on channel `10 r`, so a
//! ring needs a Crazyradio channel (at most 125) for every ten drones: beyond 130 drones the
//! URIs are refused ([`BenchFleetError::Uri`]) rather than wrapped onto used channels.

use rpf_fleet::{DroneUri, Fleet, RadioUri, RigidBody, UriError};
use rpf_planner::Vec2;

/// Drones per radio in a bench fleet.
pub const DRONES_PER_RADIO: usize = 10;

/// Why a bench fleet could not be built from a fleet file.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum BenchFleetError {
    /// The file has no drone to copy: the fleet file is at fault.
    #[error("the fleet file has no [[drone]] to copy for the bench")]
    NoDrone,
    /// The file has no radio to copy: the fleet file is at fault.
    #[error("the fleet file has no [[radio]]")]
    NoRadio,
    /// A radio's dongle index or channel (`10 × radio`) does not fit in a byte.
    #[error("bench radio {radio}: dongle {radio} or channel {} does not fit in a byte", 10 * radio)]
    Radio {
        /// The radio's index.
        radio: usize,
    },
    /// A drone's URI is not one the station takes (its channel above 125, with more than
    /// 130 drones).
    #[error("bench URI: {0}")]
    Uri(UriError),
}

/// `fleet` with its drones, radios and arena replaced by `n` drones on a ring, ten per
/// radio, each flying to the opposite point; the arena is the ring's square with 1.5 m to
/// spare and no obstacles, and no radio broadcasts poses (each drone gets its own).
pub fn ring(fleet: &Fleet, n: usize) -> Result<Fleet, BenchFleetError> {
    let mut f = fleet.clone();
    let template = f.drones.first().cloned().ok_or(BenchFleetError::NoDrone)?;
    let radio = f.radios.first().cloned().ok_or(BenchFleetError::NoRadio)?;
    // 0.6 m of circumference per drone, and never a ring smaller than 1.5 m across.
    let radius = (n as f64 * 0.6 / std::f64::consts::TAU).max(1.5);
    let half = radius + 1.5;
    f.arena.min = Vec2::new(-half, -half);
    f.arena.max = Vec2::new(half, half);
    f.arena.obstacles.clear();
    let rate_hz = f.mocap.rate_hz;
    f.radios = (0..n.div_ceil(DRONES_PER_RADIO))
        .map(|r| {
            let mut radio = radio.clone();
            let byte = |v: usize| u8::try_from(v).map_err(|_| BenchFleetError::Radio { radio: r });
            radio.dongle = byte(r)?;
            radio.channel = byte(10 * r)?;
            radio.pose_broadcast = false;
            radio.pose_rate_hz = radio.pose_rate_hz.min(rate_hz);
            Ok(radio)
        })
        .collect::<Result<_, _>>()?;
    f.drones = (0..n)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / n as f64;
            let start = Vec2::new(radius * a.cos(), radius * a.sin());
            let name = format!("cf{k}");
            let r = k / DRONES_PER_RADIO;
            let uri: RadioUri = format!("radio://{r}/{}/2M/E7E7E7E7{:02X}", 10 * r, k % 256)
                .parse()
                .map_err(BenchFleetError::Uri)?;
            Ok(rpf_fleet::Drone {
                name: name.clone(),
                rigid_body: RigidBody::Name(name),
                uri: DroneUri::Radio(uri),
                radio: Some(r),
                start,
                legs: vec![-start],
                enabled: true,
                ..template.clone()
            })
        })
        .collect::<Result<_, _>>()?;
    Ok(f)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit::BASE;

    fn base() -> Fleet {
        crate::check_str(BASE, "t.toml").fleet.unwrap()
    }

    #[test]
    fn a_ring_has_ten_drones_per_radio_flying_across() {
        let f = ring(&base(), 25).unwrap();
        assert_eq!(f.drones.len(), 25);
        let radios: Vec<_> = f.radios.iter().map(|r| (r.dongle, r.channel, r.pose_broadcast)).collect();
        assert_eq!(radios, [(0, 0, false), (1, 10, false), (2, 20, false)]);
        let d = &f.drones[12];
        assert_eq!((d.name.as_str(), d.radio), ("cf12", Some(1)));
        assert_eq!(d.uri.to_string(), "radio://1/10/2M/E7E7E7E70C");
        assert_eq!(d.legs, vec![-d.start]);
        assert!((d.start.norm() - 2.387).abs() < 1e-3, "{}", d.start.norm());
        assert!(f.arena.obstacles.is_empty() && f.arena.max.x > d.start.norm());
        assert_eq!(ring(&base(), 1).unwrap().drones[0].start, Vec2::new(1.5, 0.0));
    }

    #[test]
    fn a_file_without_a_drone_or_a_radio_has_nothing_to_copy() {
        let mut f = base();
        f.drones.clear();
        assert_eq!(
            ring(&f, 10).unwrap_err().to_string(),
            "the fleet file has no [[drone]] to copy for the bench"
        );
        let mut f = base();
        f.radios.clear();
        assert_eq!(ring(&f, 10).unwrap_err(), BenchFleetError::NoRadio);
    }

    #[test]
    fn channels_beyond_the_radio_s_and_beyond_a_byte_are_errors_not_wraps() {
        assert!(ring(&base(), 130).is_ok());
        let e = ring(&base(), 131).unwrap_err();
        assert_eq!(e.to_string(), "bench URI: channel `130` is not a number from 0 to 125");
        // Radio 26's channel, 260, overflowed the old `as u8` (a panic in a debug build).
        let e = ring(&base(), 261).unwrap_err();
        assert_eq!(e, BenchFleetError::Radio { radio: 26 });
        assert_eq!(e.to_string(), "bench radio 26: dongle 26 or channel 260 does not fit in a byte");
        assert!(matches!(ring(&base(), 1000), Err(BenchFleetError::Radio { radio: 26 })));
    }
}
