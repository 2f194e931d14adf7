//! The output files of one command, written as one commit.
//!
//! A command first [declares](Outputs::declare) every file it will write and
//! [records](Outputs::input) every file it reads. Declaring refuses, before any work is done:
//!
//! - a name whose extension says another format than the one written (`--out x.png`);
//! - an existing path that is not a regular file (directory, device, FIFO, socket) or a
//!   symbolic link to nothing, except the null device (`/dev/null`, or a link to it): an
//!   output there is written through the device, which discards it (no temporary, no
//!   rename, whatever its name), so that a run can be timed or an output dropped;
//! - a path that is, or links to, one of the inputs or another output: the same canonical
//!   path, or the same device and inode (hard links).
//!
//! When the results are ready, each output is [staged](Outputs::stage): written in full to
//! a temporary file and flushed to disk. On Linux the temporary has no name
//! (`O_TMPFILE`), so a process killed at any moment, even by `SIGKILL`, leaves nothing
//! behind; elsewhere it is a hidden file beside the target. Only when every output is
//! staged does [`Outputs::commit`] create the missing output directories, give the
//! temporaries their names and rename them over the targets, then sync the directories. A
//! failure before the commit, or dropping the [`Outputs`], removes every temporary and leaves
//! every previous output as it was; errors name the final path, never a temporary.
//!
//! [`install_signal_cleanup`] makes SIGINT, SIGTERM and SIGHUP end the process with exit
//! code 128 + the signal's number, after removing any named temporaries. The commit's
//! rename phase holds the same lock as the signal handler, so a signal that arrives during
//! it takes effect once every output is in place: a run leaves either all its outputs or
//! none of them.

use crate::util::error::FilmError;
pub use crate::util::error::WriteError;
use std::ffi::OsString;
use std::fs;
use std::io;
use std::os::unix::fs::{FileTypeExt, MetadataExt};
use std::path::{Component, Path, PathBuf};
pub use temp::install_signal_cleanup;
use temp::{
    commit_lock, create_dirs, create_temp, forget_named, name_temp, remove_created, remove_temp,
    test_delay, Temp,
};

mod temp;

/// What an output file holds; its name must say so.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Exr,
    Png,
    Json,
    Csv,
    Markdown,
    /// A `--save-vpls` file (any name that does not say another format).
    Vpl,
    /// A `prepare` file (any name that does not say another format).
    Prep,
}

impl Kind {
    /// The extensions a file of this kind must have; empty = any extension that is not
    /// another kind's (or an input format's).
    fn extensions(self) -> &'static [&'static str] {
        match self {
            Kind::Exr => &["exr"],
            Kind::Png => &["png"],
            Kind::Json => &["json"],
            Kind::Csv => &["csv"],
            Kind::Markdown => &["md"],
            Kind::Vpl | Kind::Prep => &[],
        }
    }

    fn label(self) -> &'static str {
        match self {
            Kind::Exr => "an OpenEXR image",
            Kind::Png => "a PNG image",
            Kind::Json => "a JSON file",
            Kind::Csv => "a CSV file",
            Kind::Markdown => "a Markdown report",
            Kind::Vpl => "a VPL file",
            Kind::Prep => "a preparation file",
        }
    }
}

/// Extensions that name a format of their own: an output of another kind must not carry them.
const FORMAT_EXTENSIONS: &[&str] = &[
    "exr", "png", "json", "csv", "md", "toml", "obj", "mtl", "ply", "pbrt", "xml", "jpg", "jpeg",
    "hdr", "pfm", "tga", "txt",
];

/// Who a file is: its canonical path and, when it exists, its device and inode.
#[derive(Clone, Debug)]
struct Identity {
    shown: PathBuf,
    canonical: PathBuf,
    inode: Option<(u64, u64)>,
}

impl Identity {
    fn same_file(&self, other: &Identity) -> bool {
        self.canonical == other.canonical
            || matches!((self.inode, other.inode), (Some(a), Some(b)) if a == b)
    }
}

#[derive(Debug)]
struct Declared {
    id: Identity,
    /// The nearest existing directory above the target (its parent when that exists).
    anchor: PathBuf,
    /// The target is the null device: written through, never replaced.
    discard: bool,
    /// The flag that named it (`--png`), or empty.
    role: &'static str,
}

struct Staged {
    output: usize,
    temp: Temp,
}

/// The inputs and outputs of one command; see the [module docs](self).
#[derive(Default)]
pub struct Outputs {
    inputs: Vec<Identity>,
    declared: Vec<Declared>,
    staged: Vec<Staged>,
    /// Declared outputs (indices) already written to the null device.
    discarded: Vec<usize>,
}

fn refuse(path: &Path, reason: impl Into<String>) -> FilmError {
    FilmError::invalid(path, reason)
}

/// Lexically resolves `.` and `..` in `rest` on top of `base`.
fn join_normalised(base: PathBuf, rest: &[OsString]) -> PathBuf {
    let mut p = base;
    for c in rest {
        match Path::new(c).components().next() {
            Some(Component::ParentDir) => {
                p.pop();
            }
            Some(Component::CurDir) | None => {}
            _ => p.push(c),
        }
    }
    p
}

fn describe(ft: fs::FileType) -> &'static str {
    if ft.is_dir() {
        "a directory"
    } else if ft.is_char_device() {
        "a character device"
    } else if ft.is_block_device() {
        "a block device"
    } else if ft.is_fifo() {
        "a FIFO"
    } else if ft.is_socket() {
        "a socket"
    } else {
        "not a regular file"
    }
}

/// Refuses an existing output `path` that is not a regular file.
fn require_regular(path: &Path, meta: &fs::Metadata) -> Result<(), FilmError> {
    if meta.is_file() {
        return Ok(());
    }
    Err(refuse(
        path,
        format!(
            "output path is {}; only regular files are replaced",
            describe(meta.file_type())
        ),
    ))
}

/// Whether `meta` (of a followed path) is the null device, Linux's character device 1:3.
fn is_null_device(meta: &fs::Metadata) -> bool {
    let dev = meta.rdev();
    meta.file_type().is_char_device() && rustix::fs::major(dev) == 1 && rustix::fs::minor(dev) == 3
}

/// Whether `path` names the null device (following symbolic links): an output there is
/// discarded ([module docs](self)).
pub fn is_discard(path: &Path) -> bool {
    fs::metadata(path).is_ok_and(|m| is_null_device(&m))
}

fn identity_of_existing(path: &Path) -> Option<Identity> {
    let meta = fs::metadata(path).ok()?;
    Some(Identity {
        shown: path.to_path_buf(),
        canonical: fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf()),
        inode: Some((meta.dev(), meta.ino())),
    })
}

impl Outputs {
    pub fn new() -> Self {
        Self::default()
    }

    /// Records a file the command reads. Refused when it is one of the declared outputs.
    /// A path that does not exist is ignored (its reader reports it).
    pub fn input(&mut self, path: &Path) -> Result<(), FilmError> {
        let Some(id) = identity_of_existing(path) else {
            return Ok(());
        };
        if let Some(d) = self.declared.iter().find(|d| d.id.same_file(&id)) {
            return Err(clash_with_input(&d.id.shown, path));
        }
        self.inputs.push(id);
        Ok(())
    }

    /// Records every path of `paths` as an input.
    pub fn inputs<'a>(
        &mut self,
        paths: impl IntoIterator<Item = &'a Path>,
    ) -> Result<(), FilmError> {
        paths.into_iter().try_for_each(|p| self.input(p))
    }

    /// Declares an output of `kind` at `path`; see the [module docs](self) for what is refused.
    /// Creates nothing.
    pub fn declare(&mut self, path: &Path, kind: Kind) -> Result<(), FilmError> {
        self.declare_as(path, kind, "")
    }

    /// [`Outputs::declare`] for the output the flag `role` (`--stats`) names, so that a
    /// clash with another output says which two flags name one file.
    pub fn declare_as(
        &mut self,
        path: &Path,
        kind: Kind,
        role: &'static str,
    ) -> Result<(), FilmError> {
        if is_discard(path) {
            self.declared.push(Declared {
                id: Identity {
                    shown: path.to_path_buf(),
                    canonical: PathBuf::from("/dev/null"),
                    inode: None,
                },
                anchor: PathBuf::from("/dev"),
                discard: true,
                role,
            });
            return Ok(());
        }
        let name = path
            .file_name()
            .ok_or_else(|| refuse(path, "output path has no file name"))?;
        let (id, anchor) = match fs::symlink_metadata(path) {
            Ok(_) => {
                let meta = fs::metadata(path).map_err(|_| {
                    refuse(
                        path,
                        "output path is a symbolic link to nothing; remove it first",
                    )
                })?;
                require_regular(path, &meta)?;
                let canonical = fs::canonicalize(path)
                    .map_err(|e| FilmError::io(path, "resolve output path", e))?;
                let anchor = canonical
                    .parent()
                    .map_or_else(|| PathBuf::from("/"), Path::to_path_buf);
                (
                    Identity {
                        shown: path.to_path_buf(),
                        canonical,
                        inode: Some((meta.dev(), meta.ino())),
                    },
                    anchor,
                )
            }
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::NotFound | io::ErrorKind::NotADirectory
                ) =>
            {
                // Walk up to the nearest existing ancestor; it must be a directory.
                let mut rest = vec![name.to_os_string()];
                let mut dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
                loop {
                    let probe = if dir.as_os_str().is_empty() {
                        Path::new(".")
                    } else {
                        dir.as_path()
                    };
                    match fs::metadata(probe) {
                        Ok(m) if m.is_dir() => break,
                        Ok(_) => {
                            return Err(refuse(
                                probe,
                                format!(
                                    "is not a directory, so {} cannot be written",
                                    path.display()
                                ),
                            ))
                        }
                        Err(_) if fs::symlink_metadata(probe).is_ok() => {
                            return Err(refuse(probe, "is a symbolic link to nothing"))
                        }
                        Err(_) => match dir.components().next_back() {
                            Some(c) => {
                                rest.push(c.as_os_str().to_os_string());
                                dir.pop();
                            }
                            None => break,
                        },
                    }
                }
                let base = if dir.as_os_str().is_empty() {
                    PathBuf::from(".")
                } else {
                    dir
                };
                let anchor = fs::canonicalize(&base)
                    .map_err(|e| FilmError::io(&base, "resolve output directory", e))?;
                rest.reverse();
                let mut canonical = join_normalised(anchor.clone(), &rest);
                let mut inode = None;
                let mut anchor = anchor;
                // `missing/../file` names an existing file once `..` is resolved.
                if let Ok(meta) = fs::metadata(&canonical) {
                    require_regular(path, &meta)?;
                    inode = Some((meta.dev(), meta.ino()));
                    canonical = fs::canonicalize(&canonical).unwrap_or(canonical);
                    anchor = canonical.parent().map_or(anchor, Path::to_path_buf);
                }
                (
                    Identity {
                        shown: path.to_path_buf(),
                        canonical,
                        inode,
                    },
                    anchor,
                )
            }
            Err(e) => return Err(FilmError::io(path, "inspect output path", e)),
        };

        // The name is checked after the path, so that a directory is called one.
        let ext = Path::new(name)
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase());
        let wanted = kind.extensions();
        match (&ext, wanted.is_empty()) {
            (Some(e), false) if wanted.contains(&e.as_str()) => {}
            (_, false) => {
                return Err(refuse(
                    path,
                    format!(
                        "the output is {} and its name must end in .{}",
                        kind.label(),
                        wanted[0]
                    ),
                ))
            }
            (Some(e), true) if FORMAT_EXTENSIONS.contains(&e.as_str()) => {
                return Err(refuse(
                    path,
                    format!(
                        "the output is {} but its name says .{e}; choose another name",
                        kind.label()
                    ),
                ))
            }
            _ => {}
        }

        if let Some(i) = self.inputs.iter().find(|i| i.same_file(&id)) {
            return Err(clash_with_input(path, &i.shown));
        }
        if let Some(d) = self
            .declared
            .iter()
            .find(|d| !d.discard && d.id.same_file(&id))
        {
            let named = |role: &str, p: &Path| {
                if role.is_empty() {
                    format!("{}", p.display())
                } else {
                    format!("{role} {}", p.display())
                }
            };
            let this = if role.is_empty() {
                "this output".to_string()
            } else {
                role.to_string()
            };
            return Err(refuse(
                path,
                format!(
                    "{this} is the same file as another output of this run, {}",
                    named(d.role, &d.id.shown)
                ),
            ));
        }
        // The directory must accept a new file now, not after the work is done.
        let (probe, named) = create_temp(&anchor)
            .map_err(|e| FilmError::io(path, "write in the output directory of", e))?;
        remove_temp(Temp { file: probe, named });
        self.declared.push(Declared {
            id,
            anchor,
            discard: false,
            role,
        });
        Ok(())
    }

    /// Writes the declared output `path` in full to a temporary file through `write` and
    /// flushes it to disk. Nothing is visible at `path` until [`Outputs::commit`].
    pub fn stage(
        &mut self,
        path: &Path,
        write: impl FnOnce(&mut io::BufWriter<&mut fs::File>) -> Result<(), WriteError>,
    ) -> Result<(), FilmError> {
        // The same device may be named by several outputs: the first not yet written.
        let named = |i: &usize| self.declared[*i].id.shown == path;
        let output = (0..self.declared.len())
            .filter(named)
            .find(|&i| !self.written(i))
            .or_else(|| (0..self.declared.len()).find(named))
            .ok_or_else(|| refuse(path, "internal: output written without being declared"))?;
        if self.written(output) {
            return Err(refuse(path, "internal: output written twice"));
        }
        let d = &self.declared[output];
        if d.discard {
            // Written through (so that encoding costs what it would), never created or renamed.
            let mut file = fs::OpenOptions::new()
                .write(true)
                .open(path)
                .map_err(|e| FilmError::io(path, "open", e))?;
            let mut w = io::BufWriter::new(&mut file);
            write(&mut w)
                .and_then(|()| io::Write::flush(&mut w).map_err(WriteError::from))
                .map_err(|e| FilmError::Write {
                    path: path.to_path_buf(),
                    source: e,
                })?;
            self.discarded.push(output);
            return Ok(());
        }
        let (file, named) = create_temp(&d.anchor)
            .map_err(|e| FilmError::io(path, "create a temporary file for", e))?;
        // Owned by `self.staged` from here on, so that a failure leaves nothing behind.
        self.staged.push(Staged {
            output,
            temp: Temp { file, named },
        });
        let Some(staged) = self.staged.last_mut() else {
            return Err(refuse(path, "internal: staging"));
        };
        let file = &mut staged.temp.file;
        let result = {
            let mut w = io::BufWriter::new(&mut *file);
            write(&mut w).and_then(|()| io::Write::flush(&mut w).map_err(WriteError::from))
        };
        if let Err(e) = result {
            self.discard_last();
            return Err(FilmError::Write {
                path: path.to_path_buf(),
                source: e,
            });
        }
        if let Err(e) = file.sync_all() {
            self.discard_last();
            return Err(FilmError::io(path, "flush to disk", e));
        }
        test_delay(path);
        Ok(())
    }

    fn written(&self, output: usize) -> bool {
        self.discarded.contains(&output) || self.staged.iter().any(|s| s.output == output)
    }

    fn discard_last(&mut self) {
        if let Some(s) = self.staged.pop() {
            remove_temp(s.temp);
        }
    }

    /// Names every staged temporary and renames it over its target; see the
    /// [module docs](self). Every declared output must have been staged.
    pub fn commit(mut self) -> Result<(), FilmError> {
        if let Some(d) = (0..self.declared.len())
            .find(|&i| !self.written(i))
            .map(|i| &self.declared[i])
        {
            return Err(refuse(
                &d.id.shown,
                "internal: declared output was not written",
            ));
        }
        let guard = commit_lock();
        let staged = std::mem::take(&mut self.staged);
        let mut created: Vec<PathBuf> = Vec::new();
        let mut named: Vec<(usize, PathBuf)> = Vec::new();
        let mut failure = None;
        for s in staged {
            let d = &self.declared[s.output];
            let target = &d.id.canonical;
            let dir = target.parent().unwrap_or(Path::new("/")).to_path_buf();
            if let Err(e) = create_dirs(&dir, &mut created) {
                failure = Some(FilmError::io(
                    &d.id.shown,
                    "create the output directory of",
                    e,
                ));
                remove_temp(s.temp);
                continue;
            }
            if failure.is_some() {
                remove_temp(s.temp);
                continue;
            }
            match name_temp(s.temp, &dir) {
                Ok(p) => named.push((s.output, p)),
                Err(e) => failure = Some(FilmError::io(&d.id.shown, "write", e)),
            }
        }
        if let Some(e) = failure {
            for (_, p) in named {
                let _ = fs::remove_file(&p);
                forget_named(&p);
            }
            remove_created(&created);
            drop(guard);
            return Err(e);
        }
        let mut dirs: Vec<PathBuf> = Vec::new();
        for (i, (output, tmp)) in named.iter().enumerate() {
            let d = &self.declared[*output];
            if let Err(e) = fs::rename(tmp, &d.id.canonical) {
                for (_, rest) in &named[i..] {
                    let _ = fs::remove_file(rest);
                    forget_named(rest);
                }
                drop(guard);
                return Err(FilmError::io(
                    &d.id.shown,
                    "rename the finished file onto",
                    e,
                ));
            }
            forget_named(tmp);
            let dir =
                d.id.canonical
                    .parent()
                    .unwrap_or(Path::new("/"))
                    .to_path_buf();
            if !dirs.contains(&dir) {
                dirs.push(dir);
            }
        }
        let made_in = created.iter().filter_map(|c| c.parent());
        for dir in dirs.iter().map(PathBuf::as_path).chain(made_in) {
            if let Ok(f) = fs::File::open(dir) {
                let _ = f.sync_all();
            }
        }
        drop(guard);
        Ok(())
    }
}

impl Drop for Outputs {
    fn drop(&mut self) {
        for s in self.staged.drain(..) {
            remove_temp(s.temp);
        }
    }
}

fn clash_with_input(output: &Path, input: &Path) -> FilmError {
    refuse(
        output,
        format!(
            "is the same file as the input {}; writing it would destroy the input",
            input.display()
        ),
    )
}

/// Declares, stages and commits one output: the single-file form of [`Outputs`].
pub fn write_one(
    path: &Path,
    kind: Kind,
    write: impl FnOnce(&mut io::BufWriter<&mut fs::File>) -> Result<(), WriteError>,
) -> Result<(), FilmError> {
    let mut out = Outputs::new();
    out.declare(path, kind)?;
    out.stage(path, write)?;
    out.commit()
}

#[cfg(test)]
mod tests;
