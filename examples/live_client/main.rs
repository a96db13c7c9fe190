//! Flies a sequence through rpf's live view from a script: once the fleet flies, hold it,
//! pull every drone's goal halfway to the arena's centre, and resume; the fleet then lands
//! by itself. Against a dry run:
//!
//! ```sh
//! cargo run --release -- sim          # in one terminal: serves ws://127.0.0.1:8765
//! cargo run --example live_client     # in another (or pass the address: ws://HOST:PORT)
//! ```
//!
//! `client.rs` is the Foxglove WebSocket protocol as rpf's live view speaks it (docs/live.md).

// The end-to-end tests use all of the client; this sequence only part of it.
#[allow(dead_code)]
mod client;

use std::time::Duration;

fn main() -> std::process::ExitCode {
    let url = std::env::args().nth(1).unwrap_or_else(|| "ws://127.0.0.1:8765".to_owned());
    let run = || -> Result<(), String> {
        let mut c = client::Client::connect(&url)?;
        println!("connected to {url}; waiting for the fleet to fly");
        for answer in client::shrink_formation(&mut c, Duration::from_secs(120))? {
            println!("{answer}");
        }
        c.until(Duration::from_secs(300), |c| c.closed);
        println!("the flight is over");
        Ok(())
    };
    match run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
