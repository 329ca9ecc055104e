//! Opening the files a user names, safely: only regular files are read
//! (a FIFO would block forever, `/dev/zero` would never end), and a file
//! read whole must fit its kind's size cap. A symbolic link is followed to
//! what it names, and that is what must be a regular file.
//!
//! The caps (documented in `docs/architecture.md`, "Reading files"):
//! a machine 16 MiB, a project file or a ROS 2 parameters file 4 MiB, one
//! JSON Lines element 16 MiB.
//! Traces themselves have no cap: they are opened for random access and
//! never read whole by the commands and the server.
//!
//! Every error is an [`io::Error`] whose message says what was wrong in
//! words a user can act on, so that callers keep their own "cannot read …"
//! prefix.

use std::fs::{File, OpenOptions};
use std::io::{self, Read};
use std::os::unix::fs::{FileTypeExt, OpenOptionsExt};
use std::path::Path;

/// What a file read whole is, for its size cap and its name in errors.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// An `.rsm` file.
    Machine,
    /// A `srtr.toml`.
    Project,
    /// A rosbag2 folder's `metadata.yaml`.
    BagMetadata,
    /// A ROS 2 parameters file of `[deploy]`: the project file's cap.
    Parameters,
    /// A file of `[codegen]`, generated from a machine.
    Generated,
    /// A project's corrections file (`corrections = "…"`), read whole to
    /// edit it.
    Corrections,
}

impl Kind {
    /// The most bytes a file of this kind may hold.
    pub fn cap(self) -> u64 {
        match self {
            Kind::Machine => MACHINE_CAP,
            Kind::Project | Kind::BagMetadata | Kind::Parameters => PROJECT_CAP,
            Kind::Generated => GENERATED_CAP,
            Kind::Corrections => CORRECTIONS_CAP,
        }
    }

    fn noun(self) -> &'static str {
        match self {
            Kind::Machine => "a machine",
            Kind::Project => "a project file",
            Kind::BagMetadata => "a recording's metadata",
            Kind::Parameters => "a parameters file",
            Kind::Generated => "a generated file",
            Kind::Corrections => "a corrections file",
        }
    }
}

/// The largest corrections file read whole (to edit it): 256 MiB, some
/// two million corrections; the check streams any size.
pub const CORRECTIONS_CAP: u64 = 256 << 20;
/// The largest machine read: 16 MiB (a generated 10,000-line machine is
/// about 0.3 MiB).
pub const MACHINE_CAP: u64 = 16 << 20;
/// The largest generated file of `[codegen]` read: 64 MiB (the code of
/// the largest machine read).
pub const GENERATED_CAP: u64 = 64 << 20;
/// The largest `srtr.toml` read: 4 MiB.
pub const PROJECT_CAP: u64 = 4 << 20;
/// The longest line of a JSON Lines trace, one element: 16 MiB.
pub const TRACE_LINE_CAP: u64 = 16 << 20;

/// Opens `path` for reading if it is a regular file (after following
/// symbolic links); anything else is an error of kind
/// [`io::ErrorKind::InvalidInput`] naming what it is. The open itself does
/// not block on a FIFO.
#[allow(
    clippy::disallowed_methods,
    reason = "the one reader of a user's files"
)]
pub fn open_regular(path: &Path) -> io::Result<File> {
    let file = OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK)
        .open(path)
        .map_err(|error| match error.raw_os_error() {
            Some(libc::ELOOP) => {
                io::Error::new(io::ErrorKind::InvalidInput, describe_io_error(&error))
            }
            _ => error,
        })?;
    let file_type = file.metadata()?.file_type();
    if !file_type.is_file() {
        let what = if file_type.is_dir() {
            "a folder"
        } else if file_type.is_fifo() {
            "a FIFO (named pipe)"
        } else if file_type.is_socket() {
            "a socket"
        } else if file_type.is_char_device() {
            "a character device"
        } else if file_type.is_block_device() {
            "a block device"
        } else {
            "not a regular file"
        };
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("it is {what}, not a regular file"),
        ));
    }
    Ok(file)
}

/// What an I/O error means for a user: the system's words, except for a
/// symbolic link loop, which the system calls "too many levels".
pub fn describe_io_error(error: &io::Error) -> String {
    match error.raw_os_error() {
        Some(libc::ELOOP) => {
            "it is a symbolic link loop (or symbolic links nested too deep)".to_owned()
        }
        _ => error.to_string(),
    }
}

/// The bytes of the regular file at `path`, at most `kind`'s cap.
pub fn read_bytes(path: &Path, kind: Kind) -> io::Result<Vec<u8>> {
    let file = open_regular(path)?;
    let cap = kind.cap();
    let mut bytes = Vec::new();
    // Read one byte past the cap rather than trust the size the file
    // reports: it may grow while it is read.
    file.take(cap + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > cap {
        return Err(too_large(kind.noun(), cap));
    }
    Ok(bytes)
}

/// The text of the regular file at `path`, at most `kind`'s cap; text that
/// is not UTF-8, or that holds a NUL byte (binary data, or a file such as
/// `/proc/self/environ` that no machine, project or parameters file is),
/// is an error of kind [`io::ErrorKind::InvalidData`] naming the offset of
/// the first such byte, so that nothing quotes it.
pub fn read_text(path: &Path, kind: Kind) -> io::Result<String> {
    let text = String::from_utf8(read_bytes(path, kind)?).map_err(|error| {
        io::Error::new(
            io::ErrorKind::InvalidData,
            format!(
                "it is not UTF-8 text (invalid byte at offset {})",
                error.utf8_error().valid_up_to()
            ),
        )
    })?;
    match text.find('\0') {
        Some(offset) => Err(io::Error::new(
            io::ErrorKind::InvalidData,
            format!("it is not text (a NUL byte at offset {offset})"),
        )),
        None => Ok(text),
    }
}

/// The error for a file or line over its cap.
pub fn too_large(noun: &str, cap: u64) -> io::Error {
    io::Error::new(
        io::ErrorKind::InvalidData,
        format!("it is larger than the {} MiB {noun} may be", cap >> 20),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn binary_text_is_refused_without_its_content() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let file = dir.path().join("environ");
        std::fs::write(&file, "HOME=/root\0TOKEN=secret\0").expect("writes");
        let error = read_text(&file, Kind::Machine).expect_err("a NUL byte");
        assert_eq!(
            error.to_string(),
            "it is not text (a NUL byte at offset 10)"
        );
    }

    #[test]
    fn regular_files_read_and_nothing_else_does() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let file = dir.path().join("m.rsm");
        std::fs::write(&file, "machine M {}").expect("writes");
        assert_eq!(
            read_text(&file, Kind::Machine).expect("reads"),
            "machine M {}"
        );
        let link = dir.path().join("link.rsm");
        std::os::unix::fs::symlink(&file, &link).expect("links");
        assert_eq!(
            read_text(&link, Kind::Machine).expect("reads through the link"),
            "machine M {}"
        );

        let message = |path: &Path| {
            let error = read_text(path, Kind::Machine).expect_err("refused");
            assert_eq!(error.kind(), io::ErrorKind::InvalidInput, "{error}");
            error.to_string()
        };
        assert_eq!(
            message(Path::new("/dev/zero")),
            "it is a character device, not a regular file"
        );
        let zero = dir.path().join("zero.rsm");
        std::os::unix::fs::symlink("/dev/zero", &zero).expect("links");
        assert_eq!(
            message(&zero),
            "it is a character device, not a regular file"
        );
        assert_eq!(message(dir.path()), "it is a folder, not a regular file");
        let fifo = dir.path().join("fifo.rsm");
        let status = std::process::Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .expect("mkfifo runs");
        assert!(status.success());
        assert_eq!(
            message(&fifo),
            "it is a FIFO (named pipe), not a regular file"
        );
    }

    #[test]
    fn a_file_over_its_cap_is_refused() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let file = dir.path().join("srtr.toml");
        std::fs::write(&file, vec![b'#'; PROJECT_CAP as usize + 1]).expect("writes");
        let error = read_text(&file, Kind::Project).expect_err("too large");
        assert_eq!(
            error.to_string(),
            "it is larger than the 4 MiB a project file may be"
        );
        std::fs::write(&file, vec![b'#'; PROJECT_CAP as usize]).expect("writes");
        assert_eq!(
            read_text(&file, Kind::Project).expect("at the cap").len() as u64,
            PROJECT_CAP
        );
        std::fs::write(&file, b"a = \xff").expect("writes");
        assert_eq!(
            read_text(&file, Kind::Project)
                .expect_err("not UTF-8")
                .to_string(),
            "it is not UTF-8 text (invalid byte at offset 4)"
        );
    }

    // That every other file of core opens a user's file through this module is
    // not a test here: clippy's `disallowed-methods` (core/clippy.toml) fails
    // the build on `File::open`, `fs::read`, `OpenOptions::open` and the rest
    // anywhere else in the library.
}
