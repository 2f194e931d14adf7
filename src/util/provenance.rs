//! Where a render came from: the program (version and build commit), the command line,
//! the machine and threads, when it ran, its peak memory and a SHA-256 of every input, so
//! that `sha256sum` confirms the files a result was made from.

use crate::util::error::{Error, Result};
use serde::Serialize;
use sha2::{Digest, Sha256};
use std::ffi::OsStr;
use std::io::Read;
use std::os::unix::ffi::OsStrExt;
use std::path::{Path, PathBuf};
use std::time::SystemTime;

/// The EXR attribute holding the [`inputs_json`] of a render's inputs.
pub const INPUTS_KEY: &str = "manylight.inputs";

/// The version of the stats JSON's layout; raised when a key changes meaning or goes.
pub const SCHEMA_VERSION: u32 = 2;

/// `s` as text without loss: valid UTF-8 is kept as it is except that a backslash is
/// doubled, and each byte that is not part of valid UTF-8 becomes `\xHH` (upper-case
/// hex). Decoding `\\` and `\xHH` gives the original bytes back, so a file name that is
/// not UTF-8 (`sc\xFFene.toml`) can be recorded in JSON and EXR attributes, which hold
/// only UTF-8 text.
pub fn escape_os(s: &OsStr) -> String {
    let mut out = String::with_capacity(s.len());
    for chunk in s.as_bytes().utf8_chunks() {
        for c in chunk.valid().chars() {
            if c == '\\' {
                out.push_str("\\\\");
            } else {
                out.push(c);
            }
        }
        for b in chunk.invalid() {
            out.push_str(&format!("\\x{b:02X}"));
        }
    }
    out
}

/// [`escape_os`] of a path.
pub fn escape_path(p: &Path) -> String {
    escape_os(p.as_os_str())
}

fn serialize_path<S: serde::Serializer>(p: &Path, s: S) -> std::result::Result<S::Ok, S::Error> {
    s.serialize_str(&escape_path(p))
}

/// One input file and its digest.
#[derive(Clone, Debug, Serialize)]
pub struct InputHash {
    /// Serialized through [`escape_os`], so that any file name can be recorded.
    #[serde(serialize_with = "serialize_path")]
    pub path: PathBuf,
    pub bytes: u64,
    /// Lower-case hex, as `sha256sum` prints it.
    pub sha256: String,
}

/// The provenance block of the stats JSON.
#[derive(Clone, Debug, Serialize)]
pub struct Provenance {
    pub version: &'static str,
    /// The git commit the binary was built from (`-modified` when the tree had changes).
    pub commit: &'static str,
    /// The arguments, each through [`escape_os`].
    pub command_line: Vec<String>,
    pub host: String,
    pub threads: usize,
    /// UTC, RFC 3339.
    pub start: String,
    pub end: String,
    /// Peak resident set size (Linux `VmHWM`), when known.
    pub peak_memory_bytes: Option<u64>,
    pub inputs: Vec<InputHash>,
}

/// The SHA-256 of the file at `path` and its length, read in 1 MiB pieces; a missing or
/// non-regular file (a FIFO would block) is refused as every input is
/// ([`crate::util::input::open`]).
pub fn hash_file(path: &Path) -> Result<InputHash> {
    let io = |e: std::io::Error| Error::Io {
        path: path.to_path_buf(),
        source: e,
    };
    let (f, len) = crate::util::input::open(path)?;
    let mut f = f.take(len);
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 20];
    let mut bytes = 0u64;
    loop {
        let n = f.read(&mut buf).map_err(io)?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
        bytes += n as u64;
    }
    let sha256 = h.finalize().iter().map(|b| format!("{b:02x}")).collect();
    Ok(InputHash {
        path: path.to_path_buf(),
        bytes,
        sha256,
    })
}

/// `t` as an RFC 3339 UTC timestamp with seconds (`2026-12-17T02:49:34Z`).
pub fn rfc3339(t: SystemTime) -> String {
    let secs = t
        .duration_since(SystemTime::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs()) as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Civil date from days since 1970-01-01 (H. Hinnant's days-from-civil inverse).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

/// This machine's host name (`/proc/sys/kernel/hostname`, else `HOSTNAME`), or `unknown`.
pub fn host() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "unknown".into())
}

/// The digests of `inputs` (a duplicate path once).
pub fn hash_inputs(inputs: &[&Path]) -> Result<Vec<InputHash>> {
    let mut hashed: Vec<InputHash> = Vec::new();
    for p in inputs {
        if !hashed.iter().any(|h| h.path == *p) {
            hashed.push(hash_file(p)?);
        }
    }
    Ok(hashed)
}

/// The JSON list `[{"path": …, "sha256": …}]` of `inputs` (the EXR attribute
/// `manylight.inputs` and the input list of a preparation).
pub fn inputs_json(inputs: &[InputHash]) -> String {
    let list: Vec<serde_json::Value> = inputs
        .iter()
        .map(|i| serde_json::json!({ "path": escape_path(&i.path), "sha256": i.sha256 }))
        .collect();
    serde_json::Value::from(list).to_string()
}

/// The `(path, sha256)` pairs of an [`inputs_json`] text; `None` when it is not one.
pub fn parse_inputs_json(text: &str) -> Option<Vec<(String, String)>> {
    let list: Vec<serde_json::Value> = serde_json::from_str(text).ok()?;
    list.iter()
        .map(|v| {
            Some((
                v["path"].as_str()?.to_string(),
                v["sha256"].as_str()?.to_string(),
            ))
        })
        .collect()
}

/// The first difference between two input lists, as words: which input differs or is read
/// by one and not the other, `in_a` and `in_b` saying whose list is whose ("by p0.exr",
/// "when prepared"). Inputs are matched by path; when the lists hold the same digests in
/// the same order they agree whatever the paths (the same files named from another
/// directory). `None` when they agree.
pub fn inputs_differ(
    a: &[(String, String)],
    b: &[(String, String)],
    in_a: &str,
    in_b: &str,
) -> Option<String> {
    let digests = |l: &[(String, String)]| l.iter().map(|(_, d)| d.clone()).collect::<Vec<_>>();
    if digests(a) == digests(b) {
        return None;
    }
    let short = |d: &str| d.get(..12).unwrap_or(d).to_string();
    let find =
        |l: &[(String, String)], p: &str| l.iter().find(|(q, _)| q == p).map(|(_, d)| d.clone());
    for (p, da) in a {
        match find(b, p) {
            Some(db) if &db != da => {
                return Some(format!(
                    "input {p} differs (sha256 {}… {in_a}, {}… {in_b})",
                    short(da),
                    short(&db)
                ))
            }
            Some(_) => {}
            None => return Some(format!("input {p} is read {in_a} but not {in_b}")),
        }
    }
    if let Some((p, _)) = b.iter().find(|(p, _)| find(a, p).is_none()) {
        return Some(format!("input {p} is read {in_b} but not {in_a}"));
    }
    // The same paths with the same digests in another order.
    Some("the inputs were read in another order".into())
}

impl Provenance {
    /// The provenance of a run that started at `start` and read the files `hashed`
    /// ([`hash_inputs`], taken when they were read).
    pub fn new(start: SystemTime, hashed: Vec<InputHash>) -> Provenance {
        Provenance {
            version: env!("CARGO_PKG_VERSION"),
            commit: env!("MANYLIGHT_COMMIT"),
            command_line: std::env::args_os().map(|a| escape_os(&a)).collect(),
            host: host(),
            threads: rayon::current_num_threads(),
            start: rfc3339(start),
            end: rfc3339(SystemTime::now()),
            peak_memory_bytes: crate::util::memory::peak_rss(),
            inputs: hashed,
        }
    }

    /// The EXR attributes: `manylight.version`, `.commit`, `.host`, `.start`, `.end` and
    /// `manylight.inputs` (a JSON list of `{path, sha256}`).
    pub fn exr_metadata(&self) -> Vec<(String, String)> {
        vec![
            ("manylight.version".into(), self.version.into()),
            ("manylight.commit".into(), self.commit.into()),
            ("manylight.host".into(), self.host.clone()),
            ("manylight.start".into(), self.start.clone()),
            ("manylight.end".into(), self.end.clone()),
            (INPUTS_KEY.into(), inputs_json(&self.inputs)),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn rfc3339_by_hand() {
        let at = |s: u64| rfc3339(SystemTime::UNIX_EPOCH + Duration::from_secs(s));
        assert_eq!(at(0), "1970-01-01T00:00:00Z");
        // 2000-02-29 12:34:56 UTC (a leap day), and 2026-12-17 02:49:34 UTC.
        assert_eq!(at(951_827_696), "2000-02-29T12:34:56Z");
        assert_eq!(at(1_797_475_774), "2026-12-17T02:49:34Z");
    }

    #[test]
    fn escaped_names_keep_every_byte() {
        let raw: &[u8] = b"a\\b\xffc\xe2\x82\xac.toml";
        let e = escape_os(OsStr::from_bytes(raw));
        assert_eq!(e, "a\\\\b\\xFFc\u{20ac}.toml");
        // Decoding gives the bytes back.
        let mut back = Vec::new();
        let mut rest = e.as_bytes();
        while let Some((&b, tail)) = rest.split_first() {
            match (b, tail) {
                (b'\\', [b'\\', t @ ..]) => {
                    back.push(b'\\');
                    rest = t;
                }
                (b'\\', [b'x', h, l, t @ ..]) => {
                    let hex = std::str::from_utf8(&[*h, *l]).expect("hex").to_string();
                    back.push(u8::from_str_radix(&hex, 16).expect("hex"));
                    rest = t;
                }
                _ => {
                    back.push(b);
                    rest = tail;
                }
            }
        }
        assert_eq!(back, raw);
        assert_eq!(
            escape_os(OsStr::new("plain/scene.toml")),
            "plain/scene.toml"
        );
    }

    #[test]
    fn input_lists_are_matched_by_path() {
        let l = |v: &[(&str, &str)]| -> Vec<(String, String)> {
            v.iter()
                .map(|(p, d)| (p.to_string(), d.to_string()))
                .collect()
        };
        let a = l(&[("s.pbrt", "1"), ("box.ply", "2")]);
        // One more input in the middle names that input, not the one after it.
        let b = l(&[("s.pbrt", "1"), ("extra.inc", "9"), ("box.ply", "2")]);
        let why = inputs_differ(&a, &b, "by a", "by b").expect("differ");
        assert_eq!(why, "input extra.inc is read by b but not by a");
        let c = l(&[("s.pbrt", "1"), ("box.ply", "3")]);
        let why = inputs_differ(&a, &c, "by a", "by c").expect("differ");
        assert!(why.starts_with("input box.ply differs"), "{why}");
        // The same files named from elsewhere agree.
        let d = l(&[("/abs/s.pbrt", "1"), ("/abs/box.ply", "2")]);
        assert_eq!(inputs_differ(&a, &d, "by a", "by d"), None);
    }

    #[test]
    fn sha256_of_known_text() {
        let dir = std::env::temp_dir().join(format!("manylight-sha-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let p = dir.join("abc.txt");
        std::fs::write(&p, "abc").expect("write");
        let h = hash_file(&p).expect("hash");
        // FIPS 180-2, appendix B.1.
        assert_eq!(
            h.sha256,
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
        assert_eq!(h.bytes, 3);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
