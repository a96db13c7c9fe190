//! The process's standard output and standard error, through bounded queues that a thread
//! of each stream drains, so that nothing on the station's path ever waits for a terminal.
//!
//! A terminal that stops reading (Ctrl-S, a stalled SSH session), a pipe nobody reads (a
//! wrapper, `| less` left on its first page) or a slow log sink blocks whoever writes to it.
//! Written from the station loop, that froze the setpoints until the firmware's watchdog cut
//! the motors (issue 31). Here the loop, the drone tasks and `tracing` only queue: a line
//! that does not fit (more than [`QUEUED_BYTES`] or [`QUEUED_LINES`] waiting) is dropped and
//! counted, and once the stream takes output again its writer prints how many were dropped
//! at the place they were lost. The live table is a slot, not a line: a newer table replaces
//! the queued one, so a terminal that comes back shows the fleet as it is, never a backlog.
//!
//! A broken pipe (`rpf sim | head -1`) ends that stream's writes: what follows is counted as
//! dropped, and the run, its summary files and its exit code go on as if it were read.
//!
//! Own code rather than `tracing-appender`'s lossy non-blocking writer: that one serves only
//! `tracing`, not the table (which must be replaced, never dropped, and redrawn below every
//! line), and drops silently; this one says where and how many.

use std::collections::VecDeque;
use std::io::{self, Write as _};
use std::sync::{Arc, Condvar, Mutex, MutexGuard, OnceLock};
use std::time::{Duration, Instant};

/// Most bytes of lines waiting on a stream; more are dropped and counted.
pub const QUEUED_BYTES: usize = 64 * 1024;
/// Most lines waiting on a stream.
pub const QUEUED_LINES: usize = 1024;

/// One of the process's two output streams.
#[derive(Clone)]
pub struct Stream {
    shared: Arc<Shared>,
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Which {
    Stdout,
    Stderr,
}

struct Shared {
    which: Which,
    state: Mutex<State>,
    /// The writer waits here for something to write.
    work: Condvar,
    /// [`Stream::flush`] waits here for the queue to empty.
    idle: Condvar,
}

#[derive(Default)]
struct State {
    items: VecDeque<Item>,
    bytes: usize,
    dropped: u64,
    writing: bool,
    /// The reader is gone (a broken pipe), or the writer could not start: nothing is written.
    broken: bool,
}

enum Item {
    Text(String),
    /// This many lines were dropped here.
    Dropped(u64),
    /// The live table to show below the lines (replaces any earlier one still queued).
    Table(String),
    /// Leave the table on screen as it is: later lines go below it.
    EndTable,
}

/// The process's standard output.
pub fn stdout() -> &'static Stream {
    static STDOUT: OnceLock<Stream> = OnceLock::new();
    STDOUT.get_or_init(|| Stream::start(Which::Stdout))
}

/// The process's standard error. When both streams are terminals (a shell's usual), it is
/// standard output's queue: one writer, so a log line goes above the live table like an
/// event does, instead of landing inside it.
pub fn stderr() -> &'static Stream {
    static STDERR: OnceLock<Stream> = OnceLock::new();
    STDERR.get_or_init(|| {
        use std::io::IsTerminal as _;
        if io::stdout().is_terminal() && io::stderr().is_terminal() {
            stdout().clone()
        } else {
            Stream::start(Which::Stderr)
        }
    })
}

/// Lines dropped on both streams so far.
pub fn dropped() -> u64 {
    let (out, err) = (stdout(), stderr());
    if Arc::ptr_eq(&out.shared, &err.shared) { out.dropped() } else { out.dropped() + err.dropped() }
}

/// Waits at most `within` for both streams to write what they hold; whether they did.
pub fn flush(within: Duration) -> bool {
    let deadline = Instant::now() + within;
    let out = stdout().flush_until(deadline);
    stderr().flush_until(deadline) && out
}

/// Queues a line (a newline is added) on standard output; never blocks.
#[macro_export]
macro_rules! outln {
    ($($arg:tt)*) => { $crate::terminal::stdout().line(format!($($arg)*)) };
}

/// Queues a line (a newline is added) on standard error; never blocks.
#[macro_export]
macro_rules! errln {
    ($($arg:tt)*) => { $crate::terminal::stderr().line(format!($($arg)*)) };
}

impl Stream {
    fn start(which: Which) -> Self {
        let shared = Arc::new(Shared {
            which,
            state: Mutex::new(State::default()),
            work: Condvar::new(),
            idle: Condvar::new(),
        });
        let name = if which == Which::Stdout { "stdout" } else { "stderr" };
        let writer = Arc::clone(&shared);
        if std::thread::Builder::new().name(format!("rpf-{name}")).spawn(move || writer.run()).is_err() {
            // No writer: every line is counted as dropped rather than waited on.
            shared.lock().broken = true;
        }
        Stream { shared }
    }

    /// Queues `line` (a newline is added unless it ends with one); dropped and counted
    /// when the queue is full. Never blocks on the stream.
    pub fn line(&self, mut line: String) {
        if !line.ends_with('\n') {
            line.push('\n');
        }
        self.text(line);
    }

    /// Queues `text` as it is (one or more whole lines).
    pub fn text(&self, text: String) {
        let mut s = self.shared.lock();
        let lines = u64::try_from(text.matches('\n').count().max(1)).unwrap_or(u64::MAX);
        if s.broken || s.bytes + text.len() > QUEUED_BYTES || s.items.len() >= QUEUED_LINES {
            s.dropped = s.dropped.saturating_add(lines);
            if s.broken {
                return;
            }
            match s.items.back_mut() {
                Some(Item::Dropped(n)) => *n = n.saturating_add(lines),
                _ => s.items.push_back(Item::Dropped(lines)),
            }
        } else {
            s.bytes += text.len();
            s.items.push_back(Item::Text(text));
        }
        drop(s);
        self.shared.work.notify_one();
    }

    /// Shows `table` below the lines, replacing the table shown before (a terminal only:
    /// the writer moves the cursor up over the old one). A table still queued is replaced.
    pub fn table(&self, table: String) {
        let mut s = self.shared.lock();
        if s.broken {
            return;
        }
        s.items.retain(|i| !matches!(i, Item::Table(_)));
        s.items.push_back(Item::Table(table));
        drop(s);
        self.shared.work.notify_one();
    }

    /// Leaves the table on screen: later lines go below it.
    pub fn end_table(&self) {
        self.shared.lock().items.push_back(Item::EndTable);
        self.shared.work.notify_one();
    }

    /// Lines dropped on this stream so far.
    pub fn dropped(&self) -> u64 {
        self.shared.lock().dropped
    }

    /// Waits until the writer has written everything queued, or `deadline`; whether it did.
    pub fn flush_until(&self, deadline: Instant) -> bool {
        let mut s = self.shared.lock();
        loop {
            if s.broken || (s.items.is_empty() && !s.writing) {
                return true;
            }
            let Some(left) = deadline.checked_duration_since(Instant::now()) else { return false };
            s = self.shared.idle.wait_timeout(s, left).unwrap_or_else(|p| p.into_inner()).0;
        }
    }

    /// A writer for `tracing-subscriber` (`with_writer(|| terminal::stderr().writer())`):
    /// each event's text becomes one queued line.
    pub fn writer(&self) -> LineWriter {
        LineWriter { stream: self.clone(), buf: Vec::new() }
    }
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// The writer thread: takes one item at a time and writes it with the queue unlocked.
    fn run(&self) {
        let mut screen = Screen::default();
        loop {
            let item = {
                let mut s = self.lock();
                loop {
                    if let Some(item) = s.items.pop_front() {
                        if let Item::Text(t) = &item {
                            s.bytes -= t.len();
                        }
                        s.writing = true;
                        break item;
                    }
                    s.writing = false;
                    self.idle.notify_all();
                    s = self.work.wait(s).unwrap_or_else(|p| p.into_inner());
                }
            };
            let bytes = screen.render(item, self.which);
            let failed = !bytes.is_empty() && self.write(&bytes).is_err();
            let mut s = self.lock();
            s.writing = false;
            if failed {
                s.dropped = s.dropped.saturating_add(1);
            }
            if s.broken {
                s.items.clear();
                s.bytes = 0;
            }
            if s.items.is_empty() {
                self.idle.notify_all();
            }
        }
    }

    fn write(&self, bytes: &[u8]) -> io::Result<()> {
        let result = match self.which {
            Which::Stdout => write_all(&mut io::stdout().lock(), bytes),
            Which::Stderr => write_all(&mut io::stderr().lock(), bytes),
        };
        if let Err(e) = &result
            && e.kind() == io::ErrorKind::BrokenPipe
        {
            self.lock().broken = true;
        }
        result
    }
}

/// `write_all` and a flush, waiting out a stream left non-blocking by whoever opened it.
fn write_all(w: &mut impl io::Write, mut bytes: &[u8]) -> io::Result<()> {
    while !bytes.is_empty() {
        match w.write(bytes) {
            Ok(0) => return Err(io::ErrorKind::WriteZero.into()),
            Ok(n) => bytes = &bytes[n..],
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) if e.kind() == io::ErrorKind::WouldBlock => std::thread::sleep(Duration::from_millis(5)),
            Err(e) => return Err(e),
        }
    }
    loop {
        match w.flush() {
            Err(e) if e.kind() == io::ErrorKind::WouldBlock => std::thread::sleep(Duration::from_millis(5)),
            other => return other,
        }
    }
}

/// What the writer last drew: the live table, which every line is printed above.
#[derive(Default)]
struct Screen {
    table: Option<String>,
    drawn: usize,
}

impl Screen {
    /// The bytes that show `item`: the table cleared, the line, the table drawn again.
    fn render(&mut self, item: Item, which: Which) -> Vec<u8> {
        let mut out = String::new();
        let line = match item {
            Item::Text(t) => Some(t),
            Item::Dropped(n) => Some(format!(
                "rpf: {n} line{} of output dropped here: {} was not taking them (the flight went on)\n",
                if n == 1 { "" } else { "s" },
                if which == Which::Stdout { "standard output" } else { "standard error" }
            )),
            Item::Table(t) => {
                self.clear(&mut out);
                self.drawn = t.matches('\n').count();
                out.push_str(&t);
                self.table = Some(t);
                None
            }
            Item::EndTable => {
                self.table = None;
                self.drawn = 0;
                None
            }
        };
        if let Some(line) = line {
            self.clear(&mut out);
            out.push_str(&line);
            if let Some(t) = &self.table {
                out.push_str(t);
                self.drawn = t.matches('\n').count();
            }
        }
        out.into_bytes()
    }

    /// Moves the cursor to the table's first line and clears to the end of the screen.
    fn clear(&mut self, out: &mut String) {
        if self.drawn > 0 {
            out.push_str(&format!("\x1b[{}A\r\x1b[J", self.drawn));
            self.drawn = 0;
        }
    }
}

/// An [`io::Write`] that queues what it was given as one line when dropped or flushed.
pub struct LineWriter {
    stream: Stream,
    buf: Vec<u8>,
}

impl io::Write for LineWriter {
    fn write(&mut self, bytes: &[u8]) -> io::Result<usize> {
        self.buf.extend_from_slice(bytes);
        Ok(bytes.len())
    }

    fn flush(&mut self) -> io::Result<()> {
        if !self.buf.is_empty() {
            let text = String::from_utf8_lossy(&std::mem::take(&mut self.buf)).into_owned();
            self.stream.text(text);
        }
        Ok(())
    }
}

impl Drop for LineWriter {
    fn drop(&mut self) {
        let _ = self.flush();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn text(items: &VecDeque<Item>) -> Vec<String> {
        items
            .iter()
            .map(|i| match i {
                Item::Text(t) => t.trim_end().to_owned(),
                Item::Dropped(n) => format!("dropped {n}"),
                Item::Table(t) => format!("table {}", t.trim_end()),
                Item::EndTable => "end".into(),
            })
            .collect()
    }

    /// A stream whose writer never runs: what a stopped terminal looks like from the queue.
    fn stalled() -> Stream {
        let shared = Arc::new(Shared {
            which: Which::Stdout,
            state: Mutex::new(State::default()),
            work: Condvar::new(),
            idle: Condvar::new(),
        });
        Stream { shared }
    }

    #[test]
    fn a_stream_nobody_writes_drops_and_counts_past_its_bound_and_never_blocks() {
        let s = stalled();
        let line = "x".repeat(99);
        let fit = QUEUED_BYTES / 100;
        for _ in 0..fit + 50 {
            s.line(line.clone());
        }
        assert_eq!(s.dropped(), 50);
        let state = s.shared.lock();
        assert_eq!(state.items.len(), fit + 1);
        assert_eq!(text(&state.items).last().unwrap(), "dropped 50");
        assert!(state.bytes <= QUEUED_BYTES);
        drop(state);
        // The flush waits no longer than asked.
        assert!(!s.flush_until(Instant::now() + Duration::from_millis(20)));
    }

    #[test]
    fn a_newer_table_replaces_the_queued_one_and_lines_keep_their_order() {
        let s = stalled();
        s.line("a".into());
        s.table("t1\n".into());
        s.line("b".into());
        s.table("t2\n".into());
        assert_eq!(text(&s.shared.lock().items), ["a", "b", "table t2"]);
    }

    #[test]
    fn lines_go_above_the_table_which_is_drawn_again_below_them() {
        let mut screen = Screen::default();
        let out = |b: Vec<u8>| String::from_utf8(b).unwrap();
        assert_eq!(out(screen.render(Item::Text("one\n".into()), Which::Stdout)), "one\n");
        assert_eq!(out(screen.render(Item::Table("T\nT\n".into()), Which::Stdout)), "T\nT\n");
        let dropped = out(screen.render(Item::Dropped(3), Which::Stdout));
        assert!(
            dropped.contains("3 lines of output dropped here") && dropped.ends_with("\nT\nT\n"),
            "{dropped}"
        );
        let again = out(screen.render(Item::Text("two\n".into()), Which::Stdout));
        assert_eq!(again, "\x1b[2A\r\x1b[Jtwo\nT\nT\n");
        assert_eq!(out(screen.render(Item::EndTable, Which::Stdout)), "");
        assert_eq!(out(screen.render(Item::Text("three\n".into()), Which::Stdout)), "three\n");
    }

    #[test]
    fn a_line_writer_queues_one_line_per_event() {
        let s = stalled();
        {
            let mut w = s.writer();
            write!(w, "part ").unwrap();
            writeln!(w, "whole").unwrap();
        }
        assert_eq!(text(&s.shared.lock().items), ["part whole"]);
    }
}
