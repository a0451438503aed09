//! Reading and writing the files a run depends on, bounded and whole.
//!
//! Every file LISE reads goes through [`read_file`]: it must be a regular
//! file (a FIFO would block the read forever, a device such as `/dev/zero`
//! would never end) no longer than the limit its kind has, checked before a
//! byte is read. Every file it writes goes through [`write_atomically`]:
//! a reader, or a run resumed after a kill, sees the old file or the new
//! one, never a torn one, and a symbolic link keeps pointing at the file it
//! named, now updated.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Largest photo file read (JPEG or PNG). A 20 MP phone JPEG is 5–15 MB;
/// an 80 MP 8-bit PNG, the largest accepted image, stays under it.
pub const MAX_PHOTO_FILE_BYTES: u64 = 256 << 20;
/// Largest model or checkpoint file read. The largest network LISE trains
/// (MobileNetV2 ×1.4) stores in about 25 MB; its optimiser state doubles that.
pub const MAX_MODEL_FILE_BYTES: u64 = 128 << 20;
/// Largest CSV, manifest or settings file read: a million-photo labels file
/// is about 200 MB.
pub const MAX_TEXT_FILE_BYTES: u64 = 512 << 20;

/// The whole content of the regular file at `path` (symbolic links
/// followed), refused without reading when it is no regular file or longer
/// than `max_bytes`. The error says which, in words a user can act on; the
/// caller names the file.
pub fn read_file(path: &Path, max_bytes: u64) -> std::io::Result<Vec<u8>> {
    let len = check_regular_file(path, max_bytes)?;
    let file = std::fs::File::open(path)?;
    let mut bytes = Vec::with_capacity(len as usize);
    // A file that grows while it is read stops at the limit all the same.
    file.take(max_bytes + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > max_bytes {
        return Err(too_large(bytes.len() as u64, max_bytes));
    }
    Ok(bytes)
}

/// The file's length when it is a regular file within `max_bytes`; an
/// error naming what it is otherwise. Reads nothing and opens nothing, so a
/// FIFO cannot block it.
pub fn check_regular_file(path: &Path, max_bytes: u64) -> std::io::Result<u64> {
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("{}, not a regular file", kind_of(&meta.file_type())),
        ));
    }
    if meta.len() > max_bytes {
        return Err(too_large(meta.len(), max_bytes));
    }
    Ok(meta.len())
}

fn too_large(len: u64, max: u64) -> std::io::Error {
    std::io::Error::new(
        std::io::ErrorKind::InvalidInput,
        format!("{} long, more than the {} this kind of file may be", human_bytes(len), human_bytes(max)),
    )
}

/// "4.0 GB", "12 MB", "512 bytes".
pub fn human_bytes(n: u64) -> String {
    if n < 10_000 {
        format!("{n} bytes")
    } else if n < 1_000_000 {
        format!("{:.0} kB", n as f64 / 1e3)
    } else if n < 1_000_000_000 {
        format!("{:.0} MB", n as f64 / 1e6)
    } else {
        format!("{:.1} GB", n as f64 / 1e9)
    }
}

/// What a file that is not a regular one is, for an error message.
pub fn kind_of(file_type: &std::fs::FileType) -> &'static str {
    if file_type.is_dir() {
        return "a directory";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if file_type.is_fifo() {
            return "a FIFO (named pipe)";
        }
        if file_type.is_socket() {
            return "a socket";
        }
        if file_type.is_block_device() || file_type.is_char_device() {
            return "a device";
        }
    }
    if file_type.is_file() { "a regular file" } else { "a special file" }
}

/// Writes `bytes` to a temporary sibling file of a name no other writer
/// uses, flushes it to disk, renames it over `path` and flushes the folder,
/// so that the rename itself survives a power cut. When `path` is a
/// symbolic link, the file it points to is the one replaced.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let target = resolve_links(path)?;
    let tmp = unique_sibling(&target);
    let result = (|| {
        {
            let mut file = std::fs::File::create(&tmp)?;
            file.write_all(bytes)?;
            file.sync_all()?;
        }
        std::fs::rename(&tmp, &target)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result?;
    sync_folder(&target);
    Ok(())
}

/// Checks, before any work is done, that `path` can later be written as a
/// file: its folder exists and it is not a folder itself.
pub fn check_writable_file(path: &Path) -> std::io::Result<()> {
    let target = resolve_links(path)?;
    if target.is_dir() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "is a directory; give the name of a file to write",
        ));
    }
    let folder = folder_of(&target);
    match std::fs::metadata(folder) {
        Ok(m) if m.is_dir() => Ok(()),
        Ok(_) => Err(std::io::Error::new(std::io::ErrorKind::InvalidInput, "its folder is not a directory")),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Err(std::io::Error::new(
            std::io::ErrorKind::NotFound,
            format!("its folder {} does not exist", folder.display()),
        )),
        Err(e) => Err(e),
    }
}

/// The file that writing to `path` should replace: the end of its chain of
/// symbolic links (a dangling link's target, too), or `path` itself.
fn resolve_links(path: &Path) -> std::io::Result<PathBuf> {
    let mut current = path.to_path_buf();
    for _ in 0..40 {
        match std::fs::symlink_metadata(&current) {
            Ok(m) if m.file_type().is_symlink() => {
                let link = std::fs::read_link(&current)?;
                current = if link.is_absolute() { link } else { folder_of(&current).join(link) };
            }
            _ => return Ok(current),
        }
    }
    Err(std::io::Error::new(std::io::ErrorKind::InvalidInput, "symbolic links loop"))
}

fn folder_of(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// `<name>.<pid>-<n>.partial` beside `path`: two processes, or two threads,
/// writing the same file never share a temporary file.
fn unique_sibling(path: &Path) -> PathBuf {
    static NEXT: AtomicU64 = AtomicU64::new(0);
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(format!(".{}-{}.partial", std::process::id(), NEXT.fetch_add(1, Ordering::Relaxed)));
    path.with_file_name(name)
}

fn sync_folder(path: &Path) {
    // Where folders cannot be opened (Windows), the rename is as durable as
    // the system makes it; nothing more can be done.
    if let Ok(dir) = std::fs::File::open(folder_of(path)) {
        let _ = dir.sync_all();
    }
}

/// The SHA-256 of `bytes` in lowercase hex, as model files and checkpoints
/// record their weights' checksum.
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

/// A folder held by one process: `<folder>/<name>` locked (an advisory lock
/// the system drops when the process ends, however it ends) and holding the
/// holder's process id. A lock file left by a killed process is therefore
/// free and taken over; one held by a live process is refused with its id.
#[derive(Debug)]
pub struct FolderLock {
    _file: std::fs::File,
}

impl FolderLock {
    /// Takes the lock, creating the folder if needed; fails at once (never
    /// waits) when another process holds it.
    pub fn acquire(folder: &Path, name: &str) -> std::io::Result<FolderLock> {
        std::fs::create_dir_all(folder)?;
        let path = folder.join(name);
        let mut file = std::fs::OpenOptions::new().read(true).write(true).create(true).truncate(false).open(&path)?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let mut holder = String::new();
                let _ = file.read_to_string(&mut holder);
                let holder = holder.trim();
                let who = if holder.is_empty() { "another process".to_string() } else { format!("process {holder}") };
                return Err(std::io::Error::new(
                    std::io::ErrorKind::WouldBlock,
                    format!("in use by {who} (its lock is {}); wait for it to finish, or stop it", path.display()),
                ));
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(e),
        }
        file.set_len(0)?;
        file.write_all(std::process::id().to_string().as_bytes())?;
        file.sync_all()?;
        Ok(FolderLock { _file: file })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_the_file_and_leaves_no_partial_behind() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("state.json");
        write_atomically(&path, b"one").unwrap();
        write_atomically(&path, b"two").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"two");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[cfg(unix)]
    #[test]
    fn a_symbolic_link_keeps_pointing_at_its_updated_target() {
        let dir = tempfile::tempdir().unwrap();
        let real = dir.path().join("models/real.lise");
        std::fs::create_dir(real.parent().unwrap()).unwrap();
        std::fs::write(&real, b"old").unwrap();
        let link = dir.path().join("model.lise");
        std::os::unix::fs::symlink("models/real.lise", &link).unwrap();
        write_atomically(&link, b"new").unwrap();
        assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
        assert_eq!(std::fs::read(&real).unwrap(), b"new");
    }

    #[test]
    fn writers_of_the_same_file_use_their_own_temporary_files() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("run.json");
        std::thread::scope(|s| {
            for i in 0..8u8 {
                let path = &path;
                s.spawn(move || {
                    for _ in 0..20 {
                        write_atomically(path, &[i; 4096]).unwrap();
                    }
                });
            }
        });
        let bytes = std::fs::read(&path).unwrap();
        assert!(bytes.iter().all(|&b| b == bytes[0]), "a torn file: two writers mixed");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn reads_regular_files_within_the_limit_only() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.bin");
        std::fs::write(&path, [7u8; 100]).unwrap();
        assert_eq!(read_file(&path, 100).unwrap().len(), 100);
        let err = read_file(&path, 99).unwrap_err();
        assert!(err.to_string().contains("more than the 99 bytes"), "{err}");
        let err = read_file(dir.path(), 1 << 20).unwrap_err();
        assert!(err.to_string().contains("a directory, not a regular file"), "{err}");
    }

    #[cfg(unix)]
    #[test]
    fn a_fifo_or_a_device_is_refused_without_blocking() {
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("photo.jpg");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status().unwrap();
        assert!(made.success());
        // Opening a FIFO for reading blocks until a writer comes: this must not open it.
        let err = read_file(&fifo, 1 << 20).unwrap_err();
        assert!(err.to_string().contains("a FIFO (named pipe), not a regular file"), "{err}");
        let err = read_file(Path::new("/dev/zero"), 1 << 20).unwrap_err();
        assert!(err.to_string().contains("a device, not a regular file"), "{err}");
    }

    #[test]
    fn a_file_to_write_needs_an_existing_folder_and_must_not_be_one() {
        let dir = tempfile::tempdir().unwrap();
        assert!(check_writable_file(&dir.path().join("labels.csv")).is_ok());
        let err = check_writable_file(&dir.path().join("missing/labels.csv")).unwrap_err();
        assert!(err.to_string().contains("does not exist"), "{err}");
        let err = check_writable_file(dir.path()).unwrap_err();
        assert!(err.to_string().contains("is a directory"), "{err}");
    }

    #[test]
    fn a_held_folder_is_refused_with_its_holder_and_free_again_once_dropped() {
        let dir = tempfile::tempdir().unwrap();
        let first = FolderLock::acquire(dir.path(), "run.lock").unwrap();
        // A second open file description conflicts as a second process would.
        let err = FolderLock::acquire(dir.path(), "run.lock").unwrap_err();
        assert!(err.to_string().contains(&format!("in use by process {}", std::process::id())), "{err}");
        drop(first);
        // The file stays behind, as a killed process leaves it: it is free.
        assert!(dir.path().join("run.lock").exists());
        FolderLock::acquire(dir.path(), "run.lock").unwrap();
    }

    #[test]
    fn checksums_are_sha256() {
        assert_eq!(sha256_hex(b"abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
    }

    #[test]
    fn sizes_read_as_people_write_them() {
        assert_eq!(human_bytes(512), "512 bytes");
        assert_eq!(human_bytes(12_000_000), "12 MB");
        assert_eq!(human_bytes(4_294_967_296), "4.3 GB");
    }
}
