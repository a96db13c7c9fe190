//! `rpf mocap serve`'s flags, beside the [`MotiveConfig`] and scene they fill: how the
//! simulated Motive streams, what it streams and how badly.

use std::net::Ipv4Addr;
use std::time::Duration;

use rpf_mocap::natnet::Version;
use rpf_mocap::{DEFAULT_DATA_PORT, DEFAULT_MULTICAST_GROUP, Mode, UpAxis};

use super::spec::{self, BodySpecError, OcclusionSpecError};
use super::{Impairments, MotiveConfig, SceneBody};

/// How the simulated Motive streams, and its bodies given on the command line.
#[derive(Debug, Clone, clap::Args)]
pub struct MotiveFlags {
    /// Frames per second (100–360).
    #[arg(long, default_value_t = 120.0)]
    pub rate: f64,
    /// Transmission type.
    #[arg(long, value_enum, default_value_t = Mode::Multicast)]
    pub mode: Mode,
    /// NatNet bitstream version.
    #[arg(long, default_value = "4.1", value_parser = ["3.0", "4.1"])]
    natnet: String,
    /// Multicast data port announced and streamed to.
    #[arg(long, default_value_t = DEFAULT_DATA_PORT)]
    pub data_port: u16,
    /// Multicast group.
    #[arg(long, default_value_t = DEFAULT_MULTICAST_GROUP)]
    pub group: Ipv4Addr,
    /// A rigid body, `NAME=X,Y,Z` in metres (Z-up); repeat for more. Streaming IDs are 1, 2, …
    /// in order. Default: one body `cf1` at 0,0,0.
    #[arg(long = "body", value_name = "NAME=X,Y,Z")]
    pub bodies: Vec<String>,
    /// Up Axis of the stream.
    #[arg(long, value_enum, default_value_t = UpAxis::Z)]
    pub up: UpAxis,
    /// Gaussian position noise, standard deviation in metres (0 to 1).
    #[arg(long, default_value_t = 0.0, value_parser = rpf_flags::f32_in(0.0, 1.0))]
    pub noise: f32,
    /// Probability that a frame is not sent.
    #[arg(long, default_value_t = 0.0, value_parser = rpf_flags::probability())]
    pub loss: f64,
    /// Mid-exposure → transmit latency in milliseconds (0 to 1000).
    #[arg(long, default_value_t = 5.0, value_parser = rpf_flags::f64_in(0.0, 1000.0))]
    latency_ms: f64,
    /// Hide a body, `NAME=FROM-UNTIL` in seconds since start; repeatable.
    #[arg(long = "occlude", value_name = "NAME=FROM-UNTIL")]
    pub occlusions: Vec<String>,
    /// Seed of the noise and loss.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

impl MotiveFlags {
    /// The NatNet version `--natnet` names.
    pub fn version(&self) -> Version {
        if self.natnet == "3.0" { Version::new(3, 0, 0, 0) } else { Version::V4_1 }
    }

    /// The `--body` bodies, with streaming IDs 1, 2, … in order.
    pub fn bodies(&self) -> Result<Vec<SceneBody>, BodySpecError> {
        (1..).zip(&self.bodies).map(|(id, b)| spec::body(b, id)).collect()
    }

    /// The server's settings for a scene of `bodies`, which the occlusions name. The rate
    /// is checked when the server starts ([`MotiveConfig`]'s own bounds).
    pub fn config(&self, bodies: &[SceneBody]) -> Result<MotiveConfig, OcclusionSpecError> {
        let occlusions =
            self.occlusions.iter().map(|o| spec::occlusion(o, bodies)).collect::<Result<_, _>>()?;
        let mut config = MotiveConfig::new(self.version(), self.rate, self.mode);
        config.data_port = self.data_port;
        config.multicast_group = self.group;
        config.up_axis = self.up;
        config.impairments = Impairments {
            position_noise: self.noise,
            occlusions,
            loss: self.loss,
            // Bounded by clap to a second.
            latency: Duration::try_from_secs_f64(self.latency_ms / 1e3).unwrap_or(Duration::from_secs(1)),
            seed: self.seed,
        };
        Ok(config)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(args: &[&str]) -> Result<MotiveFlags, clap::Error> {
        rpf_flags::parse(args)
    }

    #[test]
    fn the_flags_fill_the_config_and_the_scene() {
        let f = parse(&[
            "--natnet",
            "3.0",
            "--mode",
            "unicast",
            "--up",
            "y",
            "--body",
            "a=1,2,0",
            "--body",
            "b=0,0,0",
            "--occlude",
            "b=1-2",
            "--latency-ms",
            "20",
            "--loss",
            "0.5",
        ])
        .unwrap();
        let bodies = f.bodies().unwrap();
        assert_eq!(bodies.iter().map(|b| (b.id, b.name.as_str())).collect::<Vec<_>>(), [(1, "a"), (2, "b")]);
        let c = f.config(&bodies).unwrap();
        assert_eq!((c.version, c.mode, c.up_axis), (Version::new(3, 0, 0, 0), Mode::Unicast, UpAxis::Y));
        assert_eq!(c.impairments.latency, Duration::from_millis(20));
        assert_eq!(c.impairments.loss, 0.5);
        assert_eq!(c.impairments.occlusions.len(), 1);
        assert_eq!(c.impairments.occlusions[0].id, 2);
    }

    #[test]
    fn bad_values_are_refused() {
        let f = parse(&["--occlude", "nobody=1-2"]).unwrap();
        assert!(f.config(&[]).is_err());
        assert!(parse(&["--body", "a=1,2"]).unwrap().bodies().is_err());
        for bad in [&["--latency-ms", "1e9"][..], &["--loss", "2"], &["--natnet", "2.0"], &["--noise", "-1"]]
        {
            assert_eq!(parse(bad).unwrap_err().exit_code(), 2, "{bad:?}");
        }
    }
}
