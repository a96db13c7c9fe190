//! `rpf sim --serve`'s flags for how the served drones answer, beside the
//! [`ServeConfig`] they fill: each one a behaviour of a real server (the firmware's,
//! CrazySim's plugin's) that a client must cope with.

use super::ServeConfig;
use super::loss::{LoseFirst, UnknownRequestKind};

/// How the served drones answer (each only with `--serve`, an argument of the command
/// these are flattened into).
#[derive(Debug, Clone, clap::Args)]
pub struct ServeFlags {
    /// With --serve: answer no null packet, as the bare firmware (and CrazySim's 2024
    /// plugin) do. By default the server answers a lone 0xFF probe itself, as CrazySim's
    /// current plugin does, so that stock cflib's scan_interfaces() finds the drones.
    #[arg(long, requires = "serve")]
    pub silent_nulls: bool,
    /// With --serve: CrazySim's 2024 handshake: a client is relayed only after it sends a
    /// lone 0xF3, and a lone 0xF4 disconnects it.
    #[arg(long, requires = "serve")]
    pub crazysim_handshake: bool,
    /// With --serve: lose the first request of each of these kinds, as a full receive queue
    /// loses one (comma-separated: link-source, protocol, firmware-version, toc-info,
    /// toc-item, mem, log-reset, log-create, log-start, param-read, param-write,
    /// high-level, arm; or all).
    #[arg(long, value_name = "KINDS", requires = "serve", value_parser = lose_first)]
    pub lose_first: Option<LoseFirst>,
}

impl ServeFlags {
    /// The server's settings, the others at their defaults.
    pub fn config(&self) -> ServeConfig {
        ServeConfig {
            answer_null_probes: !self.silent_nulls,
            crazysim_handshake: self.crazysim_handshake,
            lose_first: self.lose_first.clone().unwrap_or_default(),
            ..ServeConfig::default()
        }
    }
}

/// `--lose-first KINDS`.
fn lose_first(text: &str) -> Result<LoseFirst, String> {
    text.parse().map_err(|e: UnknownRequestKind| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::{Arg, ArgAction, Command};

    /// Within a command that has the `--serve` these flags require.
    fn parse(args: &[&str]) -> Result<ServeFlags, clap::Error> {
        let serve = Arg::new("serve").long("serve").action(ArgAction::SetTrue);
        rpf_flags::parse_in(Command::new("sim").arg(serve), args)
    }

    #[test]
    fn the_flags_fill_the_config_and_need_serve() {
        assert_eq!(parse(&[]).unwrap().config(), ServeConfig::default());
        let c = parse(&["--serve", "--silent-nulls", "--crazysim-handshake", "--lose-first", "all"])
            .unwrap()
            .config();
        assert!(!c.answer_null_probes && c.crazysim_handshake);
        assert_ne!(c.lose_first, LoseFirst::default());
        assert!(parse(&["--silent-nulls"]).is_err(), "only with --serve");
        assert!(parse(&["--serve", "--lose-first", "nothing-known"]).is_err());
    }
}
