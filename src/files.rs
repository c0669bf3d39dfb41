//! The one reader of the files a user names (configs, train files, scenarios and their
//! reference CSVs): the core's only I/O, so that every face refuses the same things the same
//! way. A path must name a regular file (a FIFO, a device such as `/dev/zero` or
//! `/dev/stdin`, a directory or a socket is refused before anything is read, and the file is
//! opened without blocking, so one swapped in after the check cannot hang the reader either),
//! at most `max` bytes are read, and the text must be UTF-8.

use std::io::Read;
use std::path::Path;

use crate::ConfigError;

/// Most bytes of a config, train or scenario file (a config is a few hundred bytes, a large
/// train some hundred kB; this bounds a mistaken `/dev/zero` and, with
/// [`MAX_TOML_TOKENS`], the memory of the parse).
pub const MAX_CONFIG_BYTES: u64 = 16 << 20;

/// Most structural tokens (`,`, `=`, `[`, `{`) a TOML document may hold, counted before it is
/// parsed: an upper bound of its values, so that the parse's memory (about 200 bytes per value)
/// stays under some 200 MB whatever the file's size. The largest train the schema allows
/// (1024 meshes, 1024 shafts, 256 bodies, 1e4 schedule points) needs some 60 000.
pub const MAX_TOML_TOKENS: usize = 1_000_000;

/// Why a file cannot be read, naming it.
fn bad(path: &Path, message: String) -> ConfigError {
    ConfigError::Parse {
        origin: path.display().to_string(),
        message,
    }
}

/// The text of the regular file at `path`, at most `max` bytes.
pub fn read_text(path: &Path, max: u64) -> Result<String, ConfigError> {
    let meta = std::fs::metadata(path).map_err(|e| bad(path, format!("cannot read it: {e}")))?;
    if !meta.is_file() {
        return Err(bad(path, not_regular(&meta)));
    }
    let mut opts = std::fs::OpenOptions::new();
    opts.read(true);
    #[cfg(unix)]
    std::os::unix::fs::OpenOptionsExt::custom_flags(&mut opts, libc::O_NONBLOCK);
    let f = opts
        .open(path)
        .map_err(|e| bad(path, format!("cannot read it: {e}")))?;
    let meta = f
        .metadata()
        .map_err(|e| bad(path, format!("cannot read it: {e}")))?;
    if !meta.is_file() {
        return Err(bad(path, not_regular(&meta)));
    }
    let mut bytes = Vec::new();
    f.take(max + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| bad(path, format!("cannot read it: {e}")))?;
    if bytes.len() as u64 > max {
        return Err(bad(
            path,
            format!("larger than {}, the most it may be", fmt_bytes(max)),
        ));
    }
    String::from_utf8(bytes).map_err(|e| bad(path, format!("not UTF-8 text: {e}")))
}

/// The text of a config, train or scenario file: [`read_text`] with [`MAX_CONFIG_BYTES`].
pub fn read_config(path: &Path) -> Result<String, ConfigError> {
    read_text(path, MAX_CONFIG_BYTES)
}

fn not_regular(meta: &std::fs::Metadata) -> String {
    let ft = meta.file_type();
    let what = if ft.is_dir() {
        "a directory"
    } else {
        #[cfg(unix)]
        {
            use std::os::unix::fs::FileTypeExt;
            if ft.is_fifo() {
                "a FIFO"
            } else if ft.is_char_device() || ft.is_block_device() {
                "a device"
            } else if ft.is_socket() {
                "a socket"
            } else {
                "not a regular file"
            }
        }
        #[cfg(not(unix))]
        {
            "not a regular file"
        }
    };
    format!("{what}: only regular files are read")
}

fn fmt_bytes(n: u64) -> String {
    if n >= 1 << 20 && n % (1 << 20) == 0 {
        format!("{} MiB", n >> 20)
    } else {
        format!("{n} bytes")
    }
}

/// Refuses a TOML text with more than [`MAX_TOML_TOKENS`] structural tokens before it is
/// parsed (see there); `origin` names it.
pub fn check_toml_budget(text: &str, origin: &str) -> Result<(), ConfigError> {
    let n = text
        .bytes()
        .filter(|b| matches!(b, b',' | b'=' | b'[' | b'{'))
        .count();
    if n > MAX_TOML_TOKENS {
        return Err(ConfigError::Parse {
            origin: origin.chars().take(200).collect(),
            message: format!(
                "{n} separators (',', '=', '[', '{{'), at most {MAX_TOML_TOKENS}: more values \
                 than any config, train or scenario holds"
            ),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A FIFO, a device, a directory and an oversized file are refused, naming the file and
    /// what it is, without blocking; a regular file is read.
    #[test]
    fn only_regular_files_within_the_cap() {
        let d = std::env::temp_dir().join(format!("gearphase-files-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let fifo = d.join("fifo.toml");
        let _ = std::fs::remove_file(&fifo);
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        if made.is_ok_and(|s| s.success()) {
            let e = read_config(&fifo).unwrap_err().to_string();
            assert!(e.contains("fifo.toml") && e.contains("a FIFO"), "{e}");
        }
        let e = read_config(Path::new("/dev/zero")).unwrap_err().to_string();
        assert!(e.contains("a device: only regular files are read"), "{e}");
        let e = read_config(&d).unwrap_err().to_string();
        assert!(e.contains("a directory"), "{e}");
        let big = d.join("big.toml");
        std::fs::write(&big, vec![b' '; 1025]).unwrap();
        let e = read_text(&big, 1024).unwrap_err().to_string();
        assert!(e.contains("larger than 1024 bytes"), "{e}");
        std::fs::write(&big, "x = 1\n").unwrap();
        assert_eq!(read_config(&big).unwrap(), "x = 1\n");
        let _ = std::fs::remove_dir_all(&d);
    }

    /// The budget counts separators: at the bound a text passes, one past it is refused.
    #[test]
    fn toml_budget() {
        let ok = format!("x = [{}]", "0,".repeat(MAX_TOML_TOKENS - 2));
        assert!(check_toml_budget(&ok, "a.toml").is_ok());
        let over = format!("x = [{}]", "0,".repeat(MAX_TOML_TOKENS - 1));
        let e = check_toml_budget(&over, "a.toml").unwrap_err().to_string();
        assert!(e.contains("a.toml") && e.contains("at most 1000000"), "{e}");
    }
}
