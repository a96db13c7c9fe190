//! The flags that say how to reach a NatNet server (`rpf mocap listen` and `record`),
//! beside the [`ClientConfig`] they fill; each is named after Motive's own setting.

use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::time::Duration;

use crate::{ClientConfig, DEFAULT_COMMAND_PORT, DEFAULT_DATA_PORT, DEFAULT_MULTICAST_GROUP, Mode, UpAxis};

/// How to reach the NatNet server.
#[derive(Debug, Clone, clap::Args)]
pub struct ClientFlags {
    /// Motive's address: IP, or IP:PORT for a command port other than 1510.
    #[arg(long, value_name = "ADDR")]
    pub server: String,
    /// Local interface IP to join the multicast group on and send from (default: any).
    #[arg(long, value_name = "ADDR")]
    pub local: Option<IpAddr>,
    /// Motive's Transmission Type.
    #[arg(long, value_enum, default_value_t = Mode::Multicast)]
    pub mode: Mode,
    /// Multicast data port (Motive's Data Port).
    #[arg(long, default_value_t = DEFAULT_DATA_PORT)]
    pub data_port: u16,
    /// Multicast group (Motive's Multicast Interface).
    #[arg(long, default_value_t = DEFAULT_MULTICAST_GROUP)]
    pub group: Ipv4Addr,
    /// The stream's Up Axis; poses are printed and recorded Z-up either way.
    #[arg(long, value_enum, default_value_t = UpAxis::Z)]
    pub up: UpAxis,
    /// Seconds to wait for the server's answer, and then for each frame (at most an hour).
    #[arg(long, default_value_t = 5.0, value_parser = rpf_flags::f64_above(0.0, 3600.0))]
    timeout: f64,
}

/// `--server` is neither an IP nor IP:PORT.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("--server {0}: not an IP or IP:PORT")]
pub struct ServerAddrError(pub String);

impl ClientFlags {
    /// The client's settings; a bare IP gets Motive's command port, 1510.
    pub fn config(&self) -> Result<ClientConfig, ServerAddrError> {
        let server = match self.server.parse::<SocketAddr>() {
            Ok(a) => a,
            Err(_) => SocketAddr::new(
                self.server.parse().map_err(|_| ServerAddrError(self.server.clone()))?,
                DEFAULT_COMMAND_PORT,
            ),
        };
        let mut config = ClientConfig::new(server, self.mode);
        if let Some(local) = self.local {
            config.local = local;
        }
        config.data_port = self.data_port;
        config.multicast_group = self.group;
        config.session.up_axis = self.up;
        Ok(config)
    }

    /// How long to wait for the server's answer, and then for each frame: `--timeout`, which
    /// clap has bounded to an hour.
    pub fn wait(&self) -> Duration {
        Duration::try_from_secs_f64(self.timeout).unwrap_or(Duration::from_secs(3600))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(args: &[&str]) -> Result<ClientFlags, clap::Error> {
        rpf_flags::parse(args)
    }

    #[test]
    fn a_bare_ip_gets_motives_command_port_and_the_flags_fill_the_config() {
        let f = parse(&["--server", "10.0.0.5", "--mode", "unicast", "--up", "y", "--data-port", "1600"])
            .unwrap();
        let c = f.config().unwrap();
        assert_eq!(c.session.server, "10.0.0.5:1510".parse().unwrap());
        assert_eq!((c.session.mode, c.session.up_axis, c.data_port), (Mode::Unicast, UpAxis::Y, 1600));
        assert_eq!(f.wait(), Duration::from_secs(5));
        let f = parse(&["--server", "10.0.0.5:1999", "--timeout", "0.5"]).unwrap();
        assert_eq!(f.config().unwrap().session.server.port(), 1999);
        assert_eq!(f.wait(), Duration::from_millis(500));
    }

    #[test]
    fn bad_values_are_refused_naming_the_flag() {
        let f = parse(&["--server", "motive.local"]).unwrap();
        assert_eq!(f.config().unwrap_err().to_string(), "--server motive.local: not an IP or IP:PORT");
        for bad in [
            &["--server", "1.2.3.4", "--mode", "broadcast"][..],
            &["--server", "1.2.3.4", "--timeout", "1e9"],
        ] {
            assert_eq!(parse(bad).unwrap_err().exit_code(), 2, "{bad:?}");
        }
    }
}
