//! Output paths named on the command line (`--out`, `--features`, `--maps`), and what a failure
//! to write them means for the exit code.
//!
//! Every output is written atomically: a temporary file beside it, renamed over it when complete.
//! A rename replaces whatever is at the path, so before anything is read or computed:
//!
//! * a path that does not exist, or a regular file, is written (the file replaced whole);
//! * a symlink is followed: its target, when it is a regular file (or does not exist yet in a
//!   folder that does), is written in its own folder and the link is kept;
//! * anything else — a device (`/dev/full`, `/dev/null`), a FIFO, a socket, a folder, a symlink to
//!   one of those, a dangling symlink into a missing folder — is refused (exit 2, nothing
//!   written): renaming a regular file over it would silently turn it into one.
//!
//! A write that fails once the inputs were good (a full disk, a read-only folder) is a
//! [`WriteFailed`]: exit 1, as `run` gives for an instance that could not be stored; exit 2 stays
//! for invalid input.

use anyhow::Result;
use std::path::{Path, PathBuf};

/// An output that could not be written although the input was good; `main` exits 1 for it.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct WriteFailed(pub String);

/// `result`'s error as a [`WriteFailed`] (its message unchanged).
pub fn written<T, E: std::fmt::Display>(result: Result<T, E>) -> Result<T> {
    result.map_err(|e| anyhow::Error::new(WriteFailed(e.to_string())))
}

/// A figure's result: a failure to draw or write it is a [`WriteFailed`]; an unsupported file
/// name or a bad input stays invalid input.
pub fn figure_written(result: Result<(), mwm_pipe::report::FigureError>) -> Result<()> {
    match result {
        Err(e @ mwm_pipe::report::FigureError::Draw { .. }) => {
            Err(anyhow::Error::new(WriteFailed(e.to_string())))
        }
        r => Ok(r?),
    }
}

/// What kind of file system object `meta` describes, in words.
fn kind_of(meta: &std::fs::Metadata) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    let t = meta.file_type();
    if t.is_dir() {
        "a folder"
    } else if t.is_char_device() {
        "a character device"
    } else if t.is_block_device() {
        "a block device"
    } else if t.is_fifo() {
        "a FIFO"
    } else if t.is_socket() {
        "a socket"
    } else if t.is_symlink() {
        "a symlink"
    } else {
        "a regular file"
    }
}

/// Where the output file `flag path` is written: `path` itself, or the regular file a symlink
/// points to; an error (nothing written) when it is anything a rename would replace by a
/// regular file (see the module docs).
pub fn output_file(flag: &str, path: &Path) -> Result<PathBuf> {
    let refuse = |what: String| {
        anyhow::anyhow!(
            "{flag} {}: {what}; outputs are written as a new regular file renamed over the path, \
             which would replace it: name a regular file or a new path (nothing was written)",
            path.display()
        )
    };
    if path.as_os_str().is_empty() {
        anyhow::bail!("{flag}: the path is empty");
    }
    let link = match std::fs::symlink_metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(path.to_path_buf()),
        Err(e) => return Err(refuse(format!("cannot be examined ({e})"))),
        Ok(m) => m,
    };
    if link.file_type().is_file() {
        return Ok(path.to_path_buf());
    }
    if !link.file_type().is_symlink() {
        return Err(refuse(format!("is {}", kind_of(&link))));
    }
    match std::fs::metadata(path) {
        Ok(m) if m.file_type().is_file() => Ok(path.canonicalize()?),
        Ok(m) => Err(refuse(format!("is a symlink to {}", kind_of(&m)))),
        Err(_) => {
            // Dangling: write the file it names, if that file's folder exists.
            let target = std::fs::read_link(path)?;
            let target = match path.parent() {
                Some(dir) if target.is_relative() => dir.join(target),
                _ => target,
            };
            let folder = match target.parent() {
                Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
                _ => PathBuf::from("."),
            };
            match (folder.canonicalize(), target.file_name()) {
                (Ok(dir), Some(name)) if dir.is_dir() => Ok(dir.join(name)),
                _ => Err(refuse(format!(
                    "is a symlink to {}, whose folder does not exist",
                    target.display()
                ))),
            }
        }
    }
}

/// Checks the output folder `flag path`: it may not exist yet (it is created) or be a folder
/// (or a symlink to one); anything else is refused before any work.
pub fn output_folder(flag: &str, path: &Path) -> Result<()> {
    if path.as_os_str().is_empty() {
        anyhow::bail!("{flag}: the path is empty");
    }
    match std::fs::metadata(path) {
        Ok(m) if !m.is_dir() => anyhow::bail!(
            "{flag} {}: is {}, not a folder: nothing was written",
            path.display(),
            kind_of(&m)
        ),
        _ => Ok(()),
    }
}

/// How a path resolves for comparison: canonical if it exists, else its canonical folder plus its
/// name (an output usually does not exist yet), else as given.
fn resolved(path: &Path) -> PathBuf {
    if let Ok(p) = path.canonicalize() {
        return p;
    }
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    match (parent.canonicalize(), path.file_name()) {
        (Ok(dir), Some(name)) => dir.join(name),
        _ => path.to_path_buf(),
    }
}

/// Whether `a` and `b` are one existing file: same device and inode, so a symlink, a `..` detour
/// or a hard link to the input all count.
fn same_file(a: &Path, b: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
        _ => false,
    }
}

/// Refuses, before anything is read or written, an output (`(flag, path)`) that is one of the
/// inputs or another output, or that a rename would replace by a regular file (a device, a FIFO,
/// a folder: [`output_file`]). The tools write by renaming a finished file over the target, so
/// `--out` naming the input would replace the data being analysed with its analysis and exit 0.
pub fn refuse_overwrites(inputs: &[(&str, &Path)], outputs: &[(&str, &Path)]) -> Result<()> {
    for (k, &(flag, out)) in outputs.iter().enumerate() {
        output_file(flag, out)?;
        if let Some((in_flag, input)) = inputs.iter().find(|(_, i)| same_file(out, i)) {
            anyhow::bail!(
                "{flag} {} is the input {in_flag} {} (both are {}): refusing to overwrite an \
                 input; nothing was written",
                out.display(),
                input.display(),
                resolved(input).display()
            );
        }
        let out_at = resolved(out);
        if let Some((other_flag, other)) = outputs[..k]
            .iter()
            .find(|(_, o)| same_file(out, o) || resolved(o) == out_at)
        {
            anyhow::bail!(
                "{flag} {} and {other_flag} {} are the same file ({}): one would overwrite the \
                 other; nothing was written",
                out.display(),
                other.display(),
                out_at.display()
            );
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_new_paths_regular_files_and_links_to_them_are_written() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let file = d.join("file");
        std::fs::write(&file, b"x").unwrap();
        assert_eq!(output_file("--out", &file).unwrap(), file);
        let new = d.join("new");
        assert_eq!(output_file("--out", &new).unwrap(), new);
        let link = d.join("link");
        std::os::unix::fs::symlink(&file, &link).unwrap();
        assert_eq!(
            output_file("--out", &link).unwrap(),
            file.canonicalize().unwrap()
        );
        let dangling = d.join("dangling");
        std::os::unix::fs::symlink("later", &dangling).unwrap();
        assert_eq!(
            output_file("--out", &dangling).unwrap(),
            d.canonicalize().unwrap().join("later")
        );
        let nowhere = d.join("nowhere");
        std::os::unix::fs::symlink("missing/x", &nowhere).unwrap();
        let e = output_file("--out", &nowhere).unwrap_err().to_string();
        assert!(e.contains("whose folder does not exist"), "{e}");
        let e = output_file("--out", d).unwrap_err().to_string();
        assert!(
            e.contains("is a folder") && e.contains("nothing was written"),
            "{e}"
        );
        let e = output_file("--out", Path::new("/dev/null"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("is a character device"), "{e}");
        assert!(output_folder("--out", d).is_ok());
        assert!(output_folder("--out", &new).is_ok());
        let e = output_folder("--out", &file).unwrap_err().to_string();
        assert!(e.contains("is a regular file, not a folder"), "{e}");
    }
}
