//! Atomic output: every file is written to a temporary sibling and renamed
//! into place, so a reader (or an interrupted run) sees either the previous
//! complete file or the new complete file, never half of one. The one
//! exception is a log of many small results ([`RecordLog`], a sweep's
//! samples): appended line by line, synced once per batch, read back
//! without a record cut by a kill ([`read_records`]).

//!
//! The temporary files being written are registered while they exist, so an
//! interrupt handler can remove them ([`remove_temporaries`]) before the
//! process exits: an interrupted job leaves only complete files.

use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The temporary files being written right now, and whether the process
/// is exiting (then no new temporary file is created).
static TEMPORARIES: Mutex<(Vec<PathBuf>, bool)> = Mutex::new((Vec::new(), false));

/// Creates the temporary file `tmp` and registers it, under the lock that
/// [`remove_temporaries`] takes: a file is either created and registered
/// before the clean-up (and removed by it) or not created at all.
fn create_registered(tmp: &Path) -> io::Result<fs::File> {
    let mut t = TEMPORARIES.lock().unwrap_or_else(|e| e.into_inner());
    if t.1 {
        return Err(io::Error::new(io::ErrorKind::Interrupted, "the process is exiting"));
    }
    let f = fs::File::create(tmp)?;
    t.0.push(tmp.to_path_buf());
    Ok(f)
}

fn unregister(tmp: &Path) {
    let mut t = TEMPORARIES.lock().unwrap_or_else(|e| e.into_inner());
    t.0.retain(|p| p != tmp);
}

/// Removes every temporary file still being written and refuses new ones
/// from then on (for an interrupt handler about to exit the process).
/// Returns how many it removed.
pub fn remove_temporaries() -> usize {
    let mut t = TEMPORARIES.lock().unwrap_or_else(|e| e.into_inner());
    t.1 = true;
    let n = t.0.iter().filter(|p| fs::remove_file(p).is_ok()).count();
    t.0.clear();
    n
}

/// A temporary file that other code writes (a PNG encoder): created empty
/// and registered, so that the interrupt clean-up removes it too, and
/// unregistered when dropped (after the caller renamed or removed it).
#[derive(Debug)]
pub struct Temporary(PathBuf);

impl Temporary {
    /// Creates and registers `path`.
    pub fn create(path: &Path) -> io::Result<Self> {
        create_registered(path)?;
        Ok(Self(path.to_path_buf()))
    }
}

impl Drop for Temporary {
    fn drop(&mut self) {
        unregister(&self.0);
    }
}

/// A file being written atomically: bytes go to a registered temporary
/// sibling ([`remove_temporaries`] removes it on an interrupt), which
/// [`AtomicFile::commit`] syncs and renames into place. Dropped without a
/// commit, the temporary is removed and `path` is untouched.
#[derive(Debug)]
pub struct AtomicFile {
    file: Option<fs::File>,
    tmp: PathBuf,
    path: PathBuf,
}

impl AtomicFile {
    /// Starts writing `path` (its folder must exist).
    pub fn create(path: &Path) -> io::Result<Self> {
        let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        let name = path.file_name().ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "no file name"))?;
        let tmp = dir.join(format!(".{}.tmp-{}", name.to_string_lossy(), std::process::id()));
        let f = create_registered(&tmp)?;
        Ok(Self { file: Some(f), tmp, path: path.to_path_buf() })
    }

    /// The temporary file, to write into.
    pub fn file(&mut self) -> &mut fs::File {
        self.file.as_mut().expect("an uncommitted file")
    }

    /// Syncs the temporary file to disk and renames it to the path.
    pub fn commit(mut self) -> io::Result<()> {
        let f = self.file.take().expect("an uncommitted file");
        let result = f.sync_all().and_then(|()| {
            drop(f);
            fs::rename(&self.tmp, &self.path)
        });
        if result.is_err() {
            let _ = fs::remove_file(&self.tmp);
        }
        unregister(&self.tmp);
        result
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.file.take().is_some() {
            let _ = fs::remove_file(&self.tmp);
            unregister(&self.tmp);
        }
    }
}

/// Writes `path` atomically with the bytes `write` produces.
pub fn write_atomic<F>(path: &Path, write: F) -> io::Result<()>
where
    F: FnOnce(&mut dyn Write) -> io::Result<()>,
{
    let mut file = AtomicFile::create(path)?;
    let mut w = io::BufWriter::new(file.file());
    write(&mut w)?;
    w.flush()?;
    drop(w);
    file.commit()
}

/// A log of one-line records (JSON Lines) appended as results finish: the
/// one file of many small results (a sweep's samples), where a file per
/// result would cost an fsync each.
///
/// - Each record goes in with one `write_all` of the whole line, newline
///   included, under a lock, to a file opened `O_APPEND`: records never
///   interleave, and the file only ever grows by whole lines.
/// - `sync_data` runs once per batch: after [`SYNC_EVERY_RECORDS`] records,
///   or at the first append [`SYNC_EVERY`] after the last sync, and at
///   [`RecordLog::finish`].
/// - A process killed mid-write (`kill -9`, a power cut before the sync)
///   can leave at most a final line without its newline;
///   [`read_records`] ignores it and says so. An interrupt (SIGINT,
///   SIGTERM) lets the records under way finish, so every line is whole.
#[derive(Debug)]
pub struct RecordLog {
    state: Mutex<LogState>,
    path: PathBuf,
}

#[derive(Debug)]
struct LogState {
    file: fs::File,
    unsynced: usize,
    last_sync: std::time::Instant,
    line: Vec<u8>,
    /// A write failed (the disk full …): it may have left part of a line,
    /// so nothing more is appended after it.
    failed: bool,
}

/// Records per `sync_data` of a [`RecordLog`].
pub const SYNC_EVERY_RECORDS: usize = 64;

/// The longest a [`RecordLog`] leaves records unsynced while appending.
pub const SYNC_EVERY: std::time::Duration = std::time::Duration::from_secs(1);

impl LogState {
    /// Syncs the file and starts a new batch.
    fn sync(&mut self) -> io::Result<()> {
        self.file.sync_data()?;
        self.unsynced = 0;
        self.last_sync = std::time::Instant::now();
        Ok(())
    }
}

impl RecordLog {
    /// Creates `path` empty (replacing a file there), for appending.
    pub fn create(path: &Path) -> io::Result<Self> {
        match fs::remove_file(path) {
            Err(e) if e.kind() != io::ErrorKind::NotFound => return Err(e),
            _ => {}
        }
        Self::open(path, fs::OpenOptions::new().append(true).create_new(true))
    }

    /// Opens the existing log at `path` to append to it, first cutting off
    /// a final line without its newline (`cut`: its length in bytes, from
    /// [`read_records`]), so new records start on a line of their own.
    pub fn reopen(path: &Path, cut: usize) -> io::Result<Self> {
        if cut > 0 {
            let f = fs::OpenOptions::new().write(true).open(path)?;
            let len = f.metadata()?.len();
            f.set_len(len.saturating_sub(cut as u64))?;
            f.sync_data()?;
        }
        Self::open(path, fs::OpenOptions::new().append(true))
    }

    fn open(path: &Path, options: &fs::OpenOptions) -> io::Result<Self> {
        let file = options.open(path)?;
        let state = LogState {
            file,
            unsynced: 0,
            last_sync: std::time::Instant::now(),
            line: Vec::with_capacity(1024),
            failed: false,
        };
        Ok(Self { state: Mutex::new(state), path: path.to_path_buf() })
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Appends one record (`record` must hold no newline: compact JSON
    /// never does) with its newline, in one write; syncs when a batch is
    /// full. After a failed write nothing more is appended (the failure
    /// may have left part of a line, which must stay the last one).
    pub fn append(&self, record: &[u8]) -> io::Result<()> {
        if record.contains(&b'\n') {
            return Err(io::Error::new(io::ErrorKind::InvalidInput, "a record must be one line"));
        }
        let mut st = self.state.lock().unwrap_or_else(|e| e.into_inner());
        let LogState { file, unsynced, last_sync, line, failed } = &mut *st;
        if *failed {
            return Err(io::Error::other("an earlier write to this file failed"));
        }
        line.clear();
        line.extend_from_slice(record);
        line.push(b'\n');
        if let Err(e) = file.write_all(line) {
            *failed = true;
            return Err(e);
        }
        *unsynced += 1;
        if *unsynced >= SYNC_EVERY_RECORDS || last_sync.elapsed() >= SYNC_EVERY {
            st.sync()?;
        }
        Ok(())
    }

    /// Syncs the records not yet synced.
    pub fn sync(&self) -> io::Result<()> {
        let mut st = self.state.lock().unwrap_or_else(|e| e.into_inner());
        if st.unsynced > 0 {
            st.sync()?;
        }
        Ok(())
    }

    /// Syncs the last batch and closes the file.
    pub fn finish(self) -> io::Result<()> {
        self.sync()
    }
}

/// The records of a [`RecordLog`] file: its complete lines, and the length
/// in bytes of a final line without its newline (a record cut by a kill),
/// which is not among them.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Records {
    /// The complete lines, without their newlines.
    pub lines: Vec<String>,
    /// Bytes of an incomplete final line (0: none).
    pub cut: usize,
}

/// Reads a [`RecordLog`] file (at most `max` bytes): its complete lines; a
/// final line without its newline is left out and counted in
/// [`Records::cut`]. A complete line that is not UTF-8 is an error.
pub fn read_records(path: &Path, max: u64) -> io::Result<Records> {
    let bytes = crate::read_limited(path, max)?;
    let end = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    let text = std::str::from_utf8(&bytes[..end]).map_err(|e| {
        let line = bytes[..e.valid_up_to()].iter().filter(|&&b| b == b'\n').count() + 1;
        io::Error::new(io::ErrorKind::InvalidData, format!("line {line} is not UTF-8 text"))
    })?;
    Ok(Records { lines: text.lines().map(str::to_string).collect(), cut: bytes.len() - end })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_write_replaces_the_file_and_leaves_no_temporary() {
        let dir = std::env::temp_dir().join(format!("neuroctl-io-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let p = dir.join("a.txt");
        write_atomic(&p, |w| w.write_all(b"one")).unwrap();
        write_atomic(&p, |w| w.write_all(b"two")).unwrap();
        assert_eq!(fs::read_to_string(&p).unwrap(), "two");
        // A failing writer keeps the old file and removes its temporary.
        let r = write_atomic(&p, |_| Err(io::Error::other("boom")));
        assert!(r.is_err());
        assert_eq!(fs::read_to_string(&p).unwrap(), "two");
        assert_eq!(fs::read_dir(&dir).unwrap().count(), 1);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_record_log_holds_whole_lines_and_its_reader_drops_a_cut_last_line() {
        let dir = std::env::temp_dir().join(format!("neuroctl-io-log-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        let p = dir.join("log.jsonl");
        let log = RecordLog::create(&p).unwrap();
        // More than one batch, from several threads.
        std::thread::scope(|s| {
            for t in 0..4 {
                let log = &log;
                s.spawn(move || {
                    for i in 0..50 {
                        log.append(format!("{{\"t\":{t},\"i\":{i}}}").as_bytes()).unwrap();
                    }
                });
            }
        });
        assert!(log.append(b"two\nlines").is_err(), "a record with a newline is refused");
        log.finish().unwrap();
        let r = read_records(&p, 1 << 20).unwrap();
        assert_eq!((r.lines.len(), r.cut), (200, 0));
        for t in 0..4 {
            let mine: Vec<&String> = r.lines.iter().filter(|l| l.starts_with(&format!("{{\"t\":{t},"))).collect();
            let want: Vec<String> = (0..50).map(|i| format!("{{\"t\":{t},\"i\":{i}}}")).collect();
            assert_eq!(mine, want.iter().collect::<Vec<_>>(), "thread {t}'s records, whole and in order");
        }
        // A record cut by a kill: ignored by the reader, cut off by a reopen.
        let mut f = fs::OpenOptions::new().append(true).open(&p).unwrap();
        let cut = b"{\"t\":9,\"i\"";
        f.write_all(cut).unwrap();
        drop(f);
        let r = read_records(&p, 1 << 20).unwrap();
        assert_eq!((r.lines.len(), r.cut), (200, cut.len()));
        let log = RecordLog::reopen(&p, r.cut).unwrap();
        log.append(b"{\"t\":9}").unwrap();
        log.finish().unwrap();
        let r = read_records(&p, 1 << 20).unwrap();
        assert_eq!((r.lines.len(), r.cut), (201, 0));
        assert_eq!(r.lines[200], "{\"t\":9}");
        // `create` starts over.
        RecordLog::create(&p).unwrap().finish().unwrap();
        assert_eq!(read_records(&p, 1 << 20).unwrap(), Records { lines: vec![], cut: 0 });
        fs::remove_dir_all(&dir).unwrap();
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn a_record_log_appends_nothing_after_a_failed_write() {
        // /dev/full refuses every write (ENOSPC).
        let log = RecordLog::reopen(Path::new("/dev/full"), 0).unwrap();
        let first = log.append(b"{}").unwrap_err();
        assert_eq!(first.raw_os_error(), Some(28), "{first}");
        let then = log.append(b"{}").unwrap_err().to_string();
        assert!(then.contains("an earlier write"), "{then}");
    }
}
