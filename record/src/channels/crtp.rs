//! `/crtp/<name>`: every CRTP packet the station sent to a drone (or, `radio<N>`, broadcast
//! on a radio), header byte first, as sent; no schema. The channel's metadata names the drone.

use super::ChannelDef;

/// The CRTP packets sent, one channel per drone or radio, added at its first packet.
pub const CHANNEL: ChannelDef = ChannelDef { per_name: true, ..ChannelDef::raw("/crtp/", "crtp") };

/// The channel metadata key that holds the drone's name.
pub(crate) const DRONE_KEY: &str = "drone";

/// The name on the channel of radio `radio`'s broadcasts (`[[radio]]` order).
pub(crate) fn radio_name(radio: usize) -> String {
    format!("radio{radio}")
}

/// The topic of `name`'s packets.
pub(crate) fn topic(name: &str) -> String {
    format!("{}{name}", CHANNEL.topic)
}
