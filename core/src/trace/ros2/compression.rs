//! rosbag2's compression (`ros2 bag record --compression-mode
//! message|file --compression-format zstd`).
//!
//! Message mode: each message's data is one zstd frame, decompressed when
//! the message is read ([`MessageDecompressor`]), at most
//! [`MESSAGE_CAP`] bytes, so that random access holds and a zstd bomb
//! costs no more than one large message.
//!
//! File mode: a storage file is one zstd stream (`run_0.mcap.zstd`),
//! which has no random access. It is decompressed once into a cache
//! folder ([`decompressed`]), named by the file's path, size and
//! modification time, and reused while those stay the same; later opens
//! read the cached file as an uncompressed recording.

use std::io::{self, Read};
use std::path::{Path, PathBuf};

use super::super::TraceError;
use super::super::mcap_file::error_at;

/// zstd's frame magic number, as the first bytes of a frame.
pub(super) const ZSTD_MAGIC: [u8; 4] = [0x28, 0xb5, 0x2f, 0xfd];

/// The most bytes one message decompresses to: 256 MiB, the largest
/// message read from a `.db3`.
pub(super) const MESSAGE_CAP: usize = 256 << 20;

/// The most bytes one file-compressed storage file decompresses to into
/// the cache: 1024 times its size (zstd makes a recording of CDR
/// messages a few times smaller, not a thousand), at least 1 GiB and at
/// most 64 GiB, so that a zstd bomb fills neither the disk nor the time.
pub(super) fn file_cap(compressed: u64) -> u64 {
    compressed.saturating_mul(1024).clamp(1 << 30, 64 << 30)
}

/// Whether `bytes` start as a zstd frame does.
pub(super) fn is_zstd(bytes: &[u8]) -> bool {
    bytes.starts_with(&ZSTD_MAGIC)
}

/// The decompressed data of one message, `limit` bytes at most, in `out`.
/// The decoder's output grows as the data does, so a frame that claims a
/// huge size costs nothing until it produces it.
pub(super) fn decompress_message(
    data: &[u8],
    limit: usize,
    out: &mut Vec<u8>,
) -> Result<(), String> {
    out.clear();
    let decoder = zstd::stream::read::Decoder::with_buffer(data)
        .map_err(|e| format!("its zstd frame cannot be decompressed: {e}"))?;
    decoder
        .take(limit as u64 + 1)
        .read_to_end(out)
        .map_err(|e| format!("its zstd frame cannot be decompressed: {e}"))?;
    if out.len() > limit {
        out.clear();
        out.shrink_to(1 << 20);
        return Err(format!(
            "it decompresses to more than {} MiB, the most srtr reads in one message",
            limit >> 20
        ));
    }
    Ok(())
}

/// The name of a storage file once decompressed: without `.zstd`.
pub(super) fn inner_name(file: &Path) -> Option<String> {
    let name = file.file_name()?.to_str()?;
    let cut = name.len().checked_sub(".zstd".len())?;
    (name.is_char_boundary(cut) && name[cut..].eq_ignore_ascii_case(".zstd"))
        .then(|| name[..cut].to_owned())
}

/// The decompressed copy of the file-compressed storage file `file` in
/// `cache`, made now unless an earlier open made it from the same file
/// (same path, size and modification time). `None` for `cache` is an
/// error: there is nowhere to put it.
pub(super) fn decompressed(file: &Path, cache: Option<&Path>) -> Result<PathBuf, TraceError> {
    decompressed_within(file, cache, file_cap)
}

fn decompressed_within(
    file: &Path,
    cache: Option<&Path>,
    cap: fn(u64) -> u64,
) -> Result<PathBuf, TraceError> {
    let fail = |what: String| error_at(file, what);
    let Some(cache) = cache else {
        return Err(fail(
            "it is file-compressed (zstd) and must be decompressed once, but there is no cache \
             folder to put it in; set XDG_CACHE_HOME or HOME"
                .to_owned(),
        ));
    };
    let inner = inner_name(file).unwrap_or_else(|| "storage".to_owned());
    let source = crate::source_file::open_regular(file).map_err(|e| {
        fail(format!(
            "cannot read the recording: {}",
            crate::source_file::describe_io_error(&e)
        ))
    })?;
    let metadata = source
        .metadata()
        .map_err(|e| fail(format!("cannot read the recording: {e}")))?;
    let modified = metadata
        .modified()
        .ok()
        .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
        .map_or(0, |d| d.as_nanos());
    let resolved = std::fs::canonicalize(file).unwrap_or_else(|_| file.to_owned());
    // The copy's name: the file's, then which file (its path) and which
    // version of it (size and modification time), so that a new version
    // replaces the copy of the old one.
    let mut which = Fnv::default();
    {
        use std::os::unix::ffi::OsStrExt;
        which.write(resolved.as_os_str().as_bytes());
    }
    let mut version = Fnv::default();
    version.write(&metadata.len().to_le_bytes());
    version.write(&modified.to_le_bytes());
    let (stem, extension) = match inner.rsplit_once('.') {
        Some((stem, extension)) => (stem, format!(".{extension}")),
        None => (inner.as_str(), String::new()),
    };
    let prefix = format!("{stem}-{:016x}-", which.0);
    let target = cache.join(format!("{prefix}{:016x}{extension}", version.0));
    if std::fs::metadata(&target).is_ok_and(|m| m.is_file()) {
        return Ok(target);
    }
    make_folder(cache).map_err(|e| {
        fail(format!(
            "cannot make the cache folder {} to decompress it into: {e}",
            cache.display()
        ))
    })?;
    let limit = cap(metadata.len());
    let not_zstd = |e: &dyn std::fmt::Display| {
        fail(format!(
            "it is not a whole zstd stream (cannot decompress it: {e}); a file-compressed \
             recording's storage files are zstd streams"
        ))
    };
    let mut decoder = zstd::stream::read::Decoder::new(source).map_err(|e| not_zstd(&e))?;
    // What went wrong while filling the copy, when it was not writing it.
    enum Broken {
        Stream(io::Error),
        TooLarge,
    }
    let mut broken: Option<Broken> = None;
    let written = crate::edit::write_atomic_from(&target, &mut |out| {
        let mut buffer = vec![0u8; 1 << 20];
        let mut total = 0u64;
        loop {
            let n = match decoder.read(&mut buffer) {
                Ok(0) => return Ok(()),
                Ok(n) => n,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                Err(e) => {
                    broken = Some(Broken::Stream(e));
                    return Err(io::Error::other("the stream"));
                }
            };
            total += n as u64;
            if total > limit {
                broken = Some(Broken::TooLarge);
                return Err(io::Error::other("the size"));
            }
            io::Write::write_all(out, &buffer[..n])?;
        }
    });
    match (written, broken) {
        (Ok(()), _) => {
            remove_older_copies(cache, &prefix, &target);
            Ok(target)
        }
        (Err(_), Some(Broken::Stream(e))) => Err(not_zstd(&e)),
        (Err(_), Some(Broken::TooLarge)) => Err(fail(format!(
            "it decompresses to more than {} MiB (1024 times its size, at least 1 GiB), the most \
             srtr decompresses into its cache {}",
            limit >> 20,
            cache.display()
        ))),
        (Err(e), None) => Err(fail(format!(
            "cannot decompress it into {}: {e}",
            target.display()
        ))),
    }
}

/// Removes the copies in `cache` named `prefix…` but `current`: those of
/// older versions of the same file. Best effort: another srtr may be
/// reading one (it keeps its open file), and what cannot be removed stays.
#[allow(
    clippy::disallowed_methods,
    reason = "the cache of decompressed recordings keeps one copy per file"
)]
fn remove_older_copies(cache: &Path, prefix: &str, current: &Path) {
    let Ok(entries) = std::fs::read_dir(cache) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        let older = entry
            .file_name()
            .to_str()
            .is_some_and(|name| name.starts_with(prefix));
        if older && path != current {
            let _ = std::fs::remove_file(path);
        }
    }
}

/// Makes the cache folder and its parents.
#[allow(
    clippy::disallowed_methods,
    reason = "the cache of decompressed recordings is srtr's own folder"
)]
fn make_folder(folder: &Path) -> io::Result<()> {
    std::fs::create_dir_all(folder)
}

/// FNV-1a, 64 bits: stable across builds, unlike std's hasher, so that a
/// new srtr finds the cache an older one made.
struct Fnv(u64);

impl Default for Fnv {
    fn default() -> Fnv {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv {
    fn write(&mut self, bytes: &[u8]) {
        for &byte in bytes {
            self.0 ^= u64::from(byte);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_message_decompresses_within_its_limit() {
        let data = vec![7u8; 10_000];
        let frame = zstd::bulk::compress(&data, 3).expect("compresses");
        assert!(is_zstd(&frame));
        let mut out = Vec::new();
        decompress_message(&frame, 10_000, &mut out).expect("decompresses");
        assert_eq!(out, data);
        let error = decompress_message(&frame, 9_999, &mut out).expect_err("over");
        assert_eq!(
            error,
            "it decompresses to more than 0 MiB, the most srtr reads in one message"
        );
        assert!(out.is_empty());
        let error =
            decompress_message(&frame[..frame.len() / 2], 10_000, &mut out).expect_err("truncated");
        assert!(
            error.starts_with("its zstd frame cannot be decompressed"),
            "{error}"
        );
    }

    #[test]
    fn the_inner_name() {
        assert_eq!(
            inner_name(Path::new("b/run_0.mcap.zstd")).as_deref(),
            Some("run_0.mcap")
        );
        assert_eq!(
            inner_name(Path::new("run_0.DB3.ZSTD")).as_deref(),
            Some("run_0.DB3")
        );
        assert_eq!(inner_name(Path::new("run_0.mcap")), None);
    }

    #[test]
    fn a_file_is_decompressed_once_and_again_when_it_changes() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        let file = dir.path().join("run_0.mcap.zstd");
        std::fs::write(
            &file,
            zstd::encode_all(&b"first"[..], 3).expect("compresses"),
        )
        .expect("writes");
        let cache = dir.path().join("cache/srtr");
        let made = decompressed(&file, Some(&cache)).expect("decompresses");
        assert_eq!(std::fs::read(&made).expect("reads"), b"first");
        assert!(made.starts_with(&cache));
        assert_eq!(made.extension().and_then(|e| e.to_str()), Some("mcap"));
        // Reused: the copy is not made again (a changed copy stays).
        std::fs::write(&made, b"kept").expect("writes");
        assert_eq!(decompressed(&file, Some(&cache)).expect("reuses"), made);
        assert_eq!(std::fs::read(&made).expect("reads"), b"kept");
        // A changed file is a new copy.
        std::fs::write(
            &file,
            zstd::encode_all(&b"second!"[..], 3).expect("compresses"),
        )
        .expect("writes");
        let again = decompressed(&file, Some(&cache)).expect("decompresses");
        assert_ne!(again, made);
        assert_eq!(std::fs::read(&again).expect("reads"), b"second!");
        assert!(!made.exists(), "the copy of the old version is removed");
        // Another file of the same name keeps its own copy.
        let other = dir.path().join("other");
        std::fs::create_dir_all(&other).expect("mkdir");
        std::fs::copy(&file, other.join("run_0.mcap.zstd")).expect("copies");
        let its = decompressed(&other.join("run_0.mcap.zstd"), Some(&cache)).expect("decompresses");
        assert_ne!(its, again);
        assert!(again.exists() && its.exists());

        let error = decompressed_within(&file, Some(&dir.path().join("small")), |_| 3)
            .expect_err("over the limit");
        assert!(
            error
                .message
                .starts_with("it decompresses to more than 0 MiB"),
            "{error}"
        );
        assert_eq!(
            std::fs::read_dir(dir.path().join("small"))
                .expect("made")
                .count(),
            0,
            "nothing is left of a copy over the limit"
        );
        let whole = zstd::encode_all(&[5u8; 100_000][..], 3).expect("compresses");
        std::fs::write(&file, &whole[..whole.len() / 2]).expect("writes");
        let error = decompressed(&file, Some(&cache)).expect_err("truncated");
        assert!(
            error.message.starts_with("it is not a whole zstd stream"),
            "{error}"
        );
        assert_eq!(file_cap(10), 1 << 30);
        assert_eq!(file_cap(10 << 20), 10 << 30);
        assert_eq!(file_cap(1 << 40), 64 << 30);
        std::fs::write(&file, b"not zstd").expect("writes");
        let error = decompressed(&file, Some(&cache)).expect_err("not zstd");
        assert!(
            error.message.starts_with("it is not a whole zstd stream"),
            "{error}"
        );
        let error = decompressed(&file, None).expect_err("no cache");
        assert!(error.message.contains("no cache folder"), "{error}");
    }
}
