//! Output that is not read never reaches the flight (issue 31): a terminal stopped with
//! Ctrl-S, a 4 KB pipe nobody reads, a pipe closed after one line (`| head -1`). The
//! station's output is queued and dropped (counted) when full; the drones fly on, Ctrl-C is
//! taken at once, and the summary files are written.

use std::fs::File;
use std::io::{Read, Write};
use std::os::fd::OwnedFd;
use std::path::Path;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use rustix::pty::{OpenptFlags, grantpt, openpt, ptsname, unlockpt};

use crate::station::{every_drone_home, summary};

const CTRL_S: u8 = 0x13;
const CTRL_Q: u8 = 0x11;

fn fleet() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fleet.toml").display().to_string()
}

/// `rpf sim` of the default fleet in `dir`, its summary in `dir/summary.json`, its plot in
/// `dir/plot.svg`, with `extra` arguments.
fn sim(dir: &Path, extra: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_rpf"));
    c.current_dir(dir).args(["sim", &fleet(), "--no-record", "--no-live", "--time-limit", "90"]);
    c.arg("--summary").arg(dir.join("summary.json")).arg("--plot").arg(dir.join("plot.svg"));
    c.args(extra);
    c
}

/// A pseudo-terminal: the master side (the terminal emulator's) and the slave's path.
fn pty() -> (File, std::path::PathBuf) {
    let master: OwnedFd = openpt(OpenptFlags::RDWR | OpenptFlags::NOCTTY).expect("a pty");
    grantpt(&master).unwrap();
    unlockpt(&master).unwrap();
    let name = ptsname(&master, Vec::new()).unwrap();
    let path = std::path::PathBuf::from(name.into_string().unwrap());
    (File::from(master), path)
}

/// What the terminal shows, read on a thread that can be paused: `pause` true stops reading.
struct Screen {
    text: std::sync::Arc<std::sync::Mutex<String>>,
    pause: std::sync::Arc<std::sync::atomic::AtomicBool>,
}

impl Screen {
    fn read(mut master: File) -> Self {
        let text = std::sync::Arc::new(std::sync::Mutex::new(String::new()));
        let pause = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let (t, p) = (text.clone(), pause.clone());
        std::thread::spawn(move || {
            let mut buf = [0u8; 4096];
            loop {
                if p.load(std::sync::atomic::Ordering::Relaxed) {
                    std::thread::sleep(Duration::from_millis(20));
                    continue;
                }
                // EIO once the last slave descriptor closes.
                match master.read(&mut buf) {
                    Ok(0) | Err(_) => return,
                    Ok(n) => t.lock().unwrap().push_str(&String::from_utf8_lossy(&buf[..n])),
                }
            }
        });
        Screen { text, pause }
    }

    fn wait_for(&self, what: &str, within: Duration) {
        let deadline = Instant::now() + within;
        while Instant::now() < deadline {
            if self.text.lock().unwrap().contains(what) {
                return;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        panic!("the terminal never showed {what:?}:\n{}", self.text.lock().unwrap());
    }
}

fn wait(child: &mut Child, within: Duration) -> ExitStatus {
    let deadline = Instant::now() + within;
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return status;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("rpf did not exit within {within:?}");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// `rpf sim` on a terminal (stdout and stderr both, as in a shell): the table and the log.
fn on_a_terminal(dir: &Path, extra: &[&str]) -> (Child, File) {
    run_on_a_terminal(sim(dir, extra))
}

/// `command` on a new terminal; the terminal's master side.
fn run_on_a_terminal(mut command: Command) -> (Child, File) {
    let (master, slave) = pty();
    let out = File::options().read(true).write(true).open(&slave).unwrap();
    let err = out.try_clone().unwrap();
    let child = command.stdin(Stdio::null()).stdout(out).stderr(err).spawn().unwrap();
    (child, master)
}

/// Ctrl-S for 10 s in the middle of the flight: the station draws nothing meanwhile, and
/// the drones neither notice nor fall; after Ctrl-Q the terminal shows the fleet as it is.
#[test]
#[ignore = "flies the default fleet with a 10 s freeze: CI's ignored step"]
fn a_terminal_stopped_with_ctrl_s_for_10_s_stalls_no_drone() {
    let dir = tempfile::tempdir().unwrap();
    let (child, master) = on_a_terminal(dir.path(), &[]);
    ten_seconds_of_ctrl_s(dir.path(), child, master);
}

/// The same over UDP: `rpf fly` of the drones `rpf sim --serve` serves, in real time.
#[test]
#[ignore = "real time, a 10 s freeze: CI's ignored step"]
fn a_terminal_stopped_with_ctrl_s_for_10_s_during_a_flight_over_udp_stalls_no_drone() {
    let dir = tempfile::tempdir().unwrap();
    let served = crate::fly_udp::serve(dir.path());
    let fleet = crate::fly_udp::fleet_at(dir.path(), &served, &crate::fly_udp::default_fleet());
    let mut fly = Command::new(env!("CARGO_BIN_EXE_rpf"));
    fly.current_dir(dir.path()).arg("fly").arg(&fleet).args([
        "--no-record",
        "--no-live",
        "--time-limit",
        "90",
    ]);
    fly.arg("--summary").arg(dir.path().join("summary.json")).arg("--plot").arg(dir.path().join("plot.svg"));
    let (child, master) = run_on_a_terminal(fly);
    ten_seconds_of_ctrl_s(dir.path(), child, master);
    drop(served);
}

/// Waits for the takeoff on `master`, stops the terminal for 10 s, and requires a flight
/// as if nothing had happened.
fn ten_seconds_of_ctrl_s(dir: &Path, mut child: Child, master: File) {
    let mut keys = master.try_clone().unwrap();
    let screen = Screen::read(master);
    screen.wait_for("take off", Duration::from_secs(60));
    keys.write_all(&[CTRL_S]).unwrap();
    std::thread::sleep(Duration::from_secs(10));
    keys.write_all(&[CTRL_Q]).unwrap();
    let status = wait(&mut child, Duration::from_secs(90));
    let s = summary(&dir.join("summary.json"));
    assert_eq!(status.code(), Some(0), "{s:#}\n{}", screen.text.lock().unwrap());
    every_drone_home(&s);
    assert_eq!(s["station"]["late_ticks"], 0, "{s:#}");
}

/// Ctrl-S, then Ctrl-C while the terminal is still stopped: the fleet lands at once and rpf
/// exits 130 without the terminal ever reading again.
#[test]
fn ctrl_c_while_the_terminal_is_stopped_lands_the_fleet_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let (mut child, master) = on_a_terminal(dir.path(), &["--speed", "2"]);
    let mut keys = master.try_clone().unwrap();
    let screen = Screen::read(master);
    screen.wait_for("flying", Duration::from_secs(60));
    keys.write_all(&[CTRL_S]).unwrap();
    screen.pause.store(true, std::sync::atomic::Ordering::Relaxed);
    std::thread::sleep(Duration::from_secs(1));
    let stopped = Instant::now();
    assert!(Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap().success());
    let status = wait(&mut child, Duration::from_secs(40));
    let s = summary(&dir.path().join("summary.json"));
    assert_eq!(status.code(), Some(130), "{s:#}");
    assert_eq!(s["landed"], 6, "{s:#}");
    // The landing took its few seconds, not the freeze's: nothing waited for the terminal.
    assert!(stopped.elapsed() < Duration::from_secs(30), "{:?}", stopped.elapsed());
}

/// A 4 KB pipe that is never read holds stdout and stderr (`rpf sim 2>&1 | a-wrapper`
/// that never reads): rpf's writers block on it from the pre-flight checks on, and the
/// flight is the same; rpf still exits, 3 s after landing at most.
#[test]
fn a_pipe_nobody_reads_changes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let (mut reader, writer) = std::io::pipe().unwrap();
    rustix::pipe::fcntl_setpipe_size(&writer, 4096).unwrap();
    let err = writer.try_clone().unwrap();
    let mut child = sim(dir.path(), &["--speed", "2"]).stdout(writer).stderr(err).spawn().unwrap();
    let status = wait(&mut child, Duration::from_secs(120));
    let s = summary(&dir.path().join("summary.json"));
    assert_eq!(status.code(), Some(0), "{s:#}");
    every_drone_home(&s);
    assert!(dir.path().join("plot.svg").is_file());
    // The pipe took its 4 KB of the first log lines and nothing after: the writers were
    // blocked for the whole flight, and the summary, printed last, never got in.
    let mut held = Vec::new();
    reader.read_to_end(&mut held).unwrap();
    let held = String::from_utf8_lossy(&held);
    assert!(!held.is_empty() && held.len() <= 4096, "{held}");
    assert!(!held.contains("flight of"), "{held}");
}

/// `rpf sim --summary s.json | head -1`: the pipe closes after the first line; no panic,
/// the summary and the plot are written, the exit code is the flight's.
#[test]
fn a_pipe_closed_after_one_line_costs_neither_the_files_nor_the_exit_code() {
    let dir = tempfile::tempdir().unwrap();
    let mut child =
        sim(dir.path(), &["--speed", "4"]).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    let mut out = child.stdout.take().unwrap();
    let mut first = Vec::new();
    let mut byte = [0u8; 1];
    while out.read(&mut byte).unwrap() == 1 && byte[0] != b'\n' {
        first.push(byte[0]);
    }
    drop(out);
    let mut err = String::new();
    child.stderr.take().unwrap().read_to_string(&mut err).unwrap();
    let status = wait(&mut child, Duration::from_secs(120));
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(status.code(), Some(0), "{err}");
    every_drone_home(&summary(&dir.path().join("summary.json")));
    assert!(dir.path().join("plot.svg").is_file());
    assert!(String::from_utf8_lossy(&first).starts_with("flight of"), "{first:?}");
}
