//! Reading the files a user names on the command line or in a fleet file (the fleet file,
//! policies, scenarios, recordings): only regular files, and no more than a bound.
//!
//! `std::fs::read` of `/dev/zero` reads until memory runs out, and opening a FIFO for
//! reading blocks until someone writes to it: `rpf check /dev/zero` or a recording path that
//! is a named pipe would hang or exhaust the station before it could say what is wrong. So
//! the path is looked at first (without opening it), refused unless it is a regular file,
//! opened, looked at again through the open handle (it may have been swapped in between),
//! and read through [`std::io::Read::take`] so a file that grows while it is read stops at
//! the bound too.
//!
//! The errors are `std::io::Error`s, so every crate's existing "path: reason" error carries
//! them unchanged: `fleet.toml: a character device, not a regular file`.
#![forbid(unsafe_code)]

use std::fs::{File, Metadata};
use std::io::{self, Read};
use std::path::Path;

/// Opens `path` for reading if it is a regular file (a symbolic link is followed); its size
/// when opened.
pub fn open_regular(path: &Path) -> io::Result<(File, u64)> {
    // `metadata` does not open the file: a FIFO is refused here, before `open` could block.
    regular(&std::fs::metadata(path)?)?;
    let file = File::open(path)?;
    let meta = file.metadata()?;
    regular(&meta)?;
    Ok((file, meta.len()))
}

/// The whole of the regular file at `path`, refused if it holds more than `limit` bytes;
/// `what` names the kind of file in that error ("a fleet file").
pub fn read(path: &Path, limit: u64, what: &str) -> io::Result<Vec<u8>> {
    let (file, size) = open_regular(path)?;
    if size > limit {
        return Err(too_large(size, limit, what));
    }
    let mut bytes = Vec::with_capacity(usize::try_from(size).unwrap_or(0));
    file.take(limit.saturating_add(1)).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(too_large(bytes.len() as u64, limit, what));
    }
    Ok(bytes)
}

/// [`read`] as UTF-8 text.
pub fn read_to_string(path: &Path, limit: u64, what: &str) -> io::Result<String> {
    String::from_utf8(read(path, limit, what)?)
        .map_err(|_| io::Error::new(io::ErrorKind::InvalidData, "stream did not contain valid UTF-8"))
}

/// One mebibyte, for writing limits.
pub const MIB: u64 = 1024 * 1024;

fn regular(meta: &Metadata) -> io::Result<()> {
    if meta.is_file() {
        return Ok(());
    }
    Err(io::Error::new(io::ErrorKind::InvalidInput, format!("{}, not a regular file", kind(meta))))
}

fn kind(meta: &Metadata) -> &'static str {
    let t = meta.file_type();
    if t.is_dir() {
        return "a directory";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "a FIFO (named pipe)";
        }
        if t.is_char_device() {
            return "a character device";
        }
        if t.is_block_device() {
            return "a block device";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    "not a file"
}

fn too_large(size: u64, limit: u64, what: &str) -> io::Error {
    let bytes = |b: u64| {
        if b < MIB { format!("{b} bytes") } else { format!("{:.1} MiB", b as f64 / MIB as f64) }
    };
    io::Error::new(
        io::ErrorKind::InvalidData,
        format!("{}, more than {what} may hold ({})", bytes(size), bytes(limit)),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_regular_file_is_read_whole_up_to_its_bound() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f.toml");
        std::fs::write(&path, "x = 1\n").unwrap();
        assert_eq!(read_to_string(&path, 6, "a fleet file").unwrap(), "x = 1\n");
        let e = read(&path, 5, "a fleet file").unwrap_err();
        assert_eq!(e.to_string(), "6 bytes, more than a fleet file may hold (5 bytes)");
        std::fs::write(&path, vec![b'a'; 3 * MIB as usize]).unwrap();
        let e = read(&path, MIB, "a fleet file").unwrap_err();
        assert_eq!(e.to_string(), "3.0 MiB, more than a fleet file may hold (1.0 MiB)");
        std::fs::write(&path, [0xff, 0xfe]).unwrap();
        assert_eq!(read_to_string(&path, MIB, "x").unwrap_err().kind(), io::ErrorKind::InvalidData);
        let e = read(dir.path(), MIB, "x").unwrap_err();
        assert_eq!(e.to_string(), "a directory, not a regular file");
        assert_eq!(read(&dir.path().join("absent"), MIB, "x").unwrap_err().kind(), io::ErrorKind::NotFound);
    }

    #[cfg(unix)]
    #[test]
    fn devices_and_fifos_are_refused_without_blocking() {
        for (path, what) in [("/dev/zero", "a character device"), ("/dev/null", "a character device")] {
            if Path::new(path).exists() {
                let e = read(Path::new(path), MIB, "x").unwrap_err();
                assert_eq!(e.to_string(), format!("{what}, not a regular file"), "{path}");
            }
        }
        // A FIFO nobody writes to: opening it would block for ever.
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("pipe");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        if made.is_ok_and(|s| s.success()) {
            let e = open_regular(&fifo).unwrap_err();
            assert_eq!(e.to_string(), "a FIFO (named pipe), not a regular file");
        }
    }
}
