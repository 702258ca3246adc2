//! PocketSphinx's `sendump` (8-bit quantized mixture weights of a
//! semi-continuous or phonetically-tied model) → a Sphinx-III binary
//! `mixture_weights` file, which SphinxTrain's `bw` and `mllr_solve` need
//! and Debian's `pocketsphinx-en-us` does not ship.
//!
//! The format (PocketSphinx `ptm_mgau.c`, `read_sendump`):
//!
//! ```text
//! u32 len, title (NUL-terminated)
//! { u32 len, header line }*, u32 0     "feature_count 3", "mixw_shift 10", …
//! u32 n_density, u32 n_senone          (when cluster_count is 0)
//! for each stream f, for each density d: n_senone bytes v,
//!     weight = 1.0001 ^ -(v << mixw_shift)
//! ```
//!
//! The output is the `s3` 3-d array `[n_senone][n_stream][n_density]` of
//! `f32` with its header, byte-order word and checksum-free footer, as
//! SphinxTrain's `s3io` writes it.

use std::path::{Path, PathBuf};

/// Why a `sendump` could not be converted.
#[derive(Debug, thiserror::Error)]
pub enum SendumpError {
    /// The file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// The file is not a sendump this converter understands.
    #[error("{path} is not a usable sendump: {why}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        why: String,
    },
}

/// The weights of a sendump, in s3 order `[senone][stream][density]`.
#[derive(Debug, Clone, PartialEq)]
pub struct MixtureWeights {
    /// Senones (tied states).
    pub n_senone: u32,
    /// Feature streams.
    pub n_stream: u32,
    /// Gaussian densities per codebook.
    pub n_density: u32,
    /// `n_senone × n_stream × n_density` weights.
    pub weights: Vec<f32>,
}

struct Reader<'a> {
    data: &'a [u8],
    pos: usize,
    big_endian: bool,
}

impl Reader<'_> {
    fn u32(&mut self) -> Result<u32, String> {
        let b: [u8; 4] = self
            .data
            .get(self.pos..self.pos + 4)
            .and_then(|s| s.try_into().ok())
            .ok_or_else(|| format!("truncated at byte {}", self.pos))?;
        self.pos += 4;
        Ok(if self.big_endian {
            u32::from_be_bytes(b)
        } else {
            u32::from_le_bytes(b)
        })
    }

    /// A length-prefixed string; `None` for the zero length that ends the header.
    fn string(&mut self) -> Result<Option<String>, String> {
        let n = self.u32()? as usize;
        if n == 0 {
            return Ok(None);
        }
        let bytes = self
            .data
            .get(self.pos..self.pos + n)
            .ok_or_else(|| format!("string of {n} bytes truncated at byte {}", self.pos))?;
        self.pos += n;
        let text: String = bytes
            .iter()
            .take_while(|&&b| b != 0)
            .map(|&b| char::from(b))
            .collect();
        Ok(Some(text))
    }
}

/// Parses a sendump's bytes.
///
/// # Errors
/// A message: truncated, clustered or non-8-bit weights, a size that does
/// not match the header.
pub fn parse(data: &[u8]) -> Result<MixtureWeights, String> {
    let mut r = Reader {
        data,
        pos: 0,
        big_endian: false,
    };
    // The title's length tells the byte order: a sane length is small.
    let first = data
        .get(0..4)
        .ok_or("shorter than 4 bytes")?
        .try_into()
        .map_err(|_| "shorter than 4 bytes")?;
    if u32::from_le_bytes(first) > 65_536 {
        r.big_endian = true;
        if u32::from_be_bytes(first) > 65_536 {
            return Err("the title length is not plausible in either byte order".into());
        }
    }
    r.string()?.ok_or("no title")?;
    let (mut n_stream, mut shift, mut clusters, mut bits) = (0u32, 10u32, 0u32, 8u32);
    while let Some(line) = r.string()? {
        let mut parts = line.split_whitespace();
        let (Some(key), Some(value), None) = (parts.next(), parts.next(), parts.next()) else {
            continue;
        };
        let Ok(value) = value.parse::<u32>() else {
            continue;
        };
        match key {
            "feature_count" => n_stream = value,
            "mixw_shift" => shift = value,
            "cluster_count" => clusters = value,
            "cluster_bits" => bits = value,
            _ => {}
        }
    }
    if clusters != 0 {
        return Err(format!(
            "clustered weights (cluster_count {clusters}) are not supported"
        ));
    }
    if bits != 8 {
        return Err(format!(
            "only 8-bit weights are supported (cluster_bits {bits})"
        ));
    }
    if n_stream == 0 || shift > 24 {
        return Err(format!("feature_count {n_stream}, mixw_shift {shift}"));
    }
    let n_density = r.u32()?;
    let n_senone = r.u32()?;
    let need = u64::from(n_stream) * u64::from(n_density) * u64::from(n_senone);
    let left = (data.len() - r.pos) as u64;
    if need != left || need == 0 {
        return Err(format!(
            "{n_stream} streams × {n_density} densities × {n_senone} senones need {need} bytes of weights, \
             the file has {left}"
        ));
    }
    let table: Vec<f32> = (0..256u32)
        .map(|v| 1.0001f64.powf(-f64::from(v << shift)) as f32)
        .collect();
    let (ns, nf, nd) = (n_senone as usize, n_stream as usize, n_density as usize);
    let mut weights = vec![0f32; ns * nf * nd];
    let body = &data[r.pos..];
    for f in 0..nf {
        for d in 0..nd {
            let row = &body[(f * nd + d) * ns..(f * nd + d + 1) * ns];
            for (s, &v) in row.iter().enumerate() {
                weights[(s * nf + f) * nd + d] = table[usize::from(v)];
            }
        }
    }
    Ok(MixtureWeights {
        n_senone,
        n_stream,
        n_density,
        weights,
    })
}

/// The s3 binary file of `w` (SphinxTrain `s3io_write` of a 3-d float array).
pub fn s3_bytes(w: &MixtureWeights) -> Vec<u8> {
    let mut head = b"s3\nversion 1.0\n".to_vec();
    let tail = b"endhdr\n";
    // The data starts 4-byte aligned: pad the header with spaces.
    while !(head.len() + tail.len()).is_multiple_of(4) {
        head.push(b' ');
    }
    let mut out = head;
    out.extend_from_slice(tail);
    out.extend_from_slice(&0x1122_3344u32.to_le_bytes());
    let total = u32::try_from(w.weights.len()).unwrap_or(u32::MAX);
    for v in [w.n_senone, w.n_stream, w.n_density, total] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    for v in &w.weights {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

/// Converts the sendump at `from` into a `mixture_weights` file at `to`.
///
/// # Errors
/// [`SendumpError`].
pub fn convert(from: &Path, to: &Path) -> Result<MixtureWeights, SendumpError> {
    let data = std::fs::read(from).map_err(|source| SendumpError::Io {
        path: from.to_path_buf(),
        source,
    })?;
    let w = parse(&data).map_err(|why| SendumpError::Format {
        path: from.to_path_buf(),
        why,
    })?;
    std::fs::write(to, s3_bytes(&w)).map_err(|source| SendumpError::Io {
        path: to.to_path_buf(),
        source,
    })?;
    Ok(w)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn string(out: &mut Vec<u8>, s: &str) {
        let mut b = s.as_bytes().to_vec();
        b.push(0);
        out.extend_from_slice(&(b.len() as u32).to_le_bytes());
        out.extend_from_slice(&b);
    }

    /// 2 streams × 3 densities × 4 senones, value = stream*100 + density*10 + senone.
    fn tiny(shift: u32) -> Vec<u8> {
        let mut out = Vec::new();
        string(&mut out, "test sendump");
        string(&mut out, "feature_count 2");
        string(&mut out, &format!("mixw_shift {shift}"));
        string(&mut out, "cluster_count 0");
        out.extend_from_slice(&0u32.to_le_bytes());
        out.extend_from_slice(&3u32.to_le_bytes());
        out.extend_from_slice(&4u32.to_le_bytes());
        for f in 0..2u8 {
            for d in 0..3u8 {
                for s in 0..4u8 {
                    out.push(f * 100 + d * 10 + s);
                }
            }
        }
        out
    }

    #[test]
    fn weights_are_transposed_and_dequantized() {
        let w = parse(&tiny(10)).unwrap();
        assert_eq!((w.n_senone, w.n_stream, w.n_density), (4, 2, 3));
        let at = |s: usize, f: usize, d: usize| w.weights[(s * 2 + f) * 3 + d];
        // Value 0 is weight 1; value v is 1.0001^-(v·1024).
        assert_eq!(at(0, 0, 0), 1.0);
        let v = 100 + 2 * 10 + 3; // stream 1, density 2, senone 3
        let want = 1.0001f64.powf(-f64::from(v << 10)) as f32;
        assert_eq!(at(3, 1, 2), want);
        assert!(at(3, 1, 2) < at(3, 0, 2));
    }

    #[test]
    fn the_s3_file_has_its_header_and_sizes() {
        let w = parse(&tiny(10)).unwrap();
        let bytes = s3_bytes(&w);
        let end = bytes.windows(7).position(|x| x == b"endhdr\n").unwrap() + 7;
        assert!(bytes.starts_with(b"s3\nversion 1.0\n"));
        assert!(end.is_multiple_of(4), "data aligned");
        let word =
            |i: usize| u32::from_le_bytes(bytes[end + 4 * i..end + 4 * i + 4].try_into().unwrap());
        assert_eq!(word(0), 0x1122_3344);
        assert_eq!((word(1), word(2), word(3), word(4)), (4, 2, 3, 24));
        assert_eq!(bytes.len(), end + 20 + 24 * 4);
    }

    #[test]
    fn damaged_files_are_refused_with_the_reason() {
        let good = tiny(10);
        let short = &good[..good.len() - 1];
        assert!(
            parse(short).unwrap_err().contains("need 24 bytes"),
            "{}",
            parse(short).unwrap_err()
        );
        assert!(parse(&good[..2]).is_err());
        assert!(parse(&[]).is_err());
        let mut clustered = Vec::new();
        string(&mut clustered, "t");
        string(&mut clustered, "cluster_count 16");
        clustered.extend_from_slice(&0u32.to_le_bytes());
        assert!(parse(&clustered).unwrap_err().contains("clustered"));
        let junk = vec![0xffu8; 64];
        assert!(parse(&junk).is_err());
    }

    #[test]
    fn debians_model_converts_whole() {
        let path = Path::new("/usr/share/pocketsphinx/model/en-us/en-us/sendump");
        let Ok(data) = std::fs::read(path) else {
            eprintln!("skipped: {} not installed", path.display());
            return;
        };
        let w = parse(&data).unwrap();
        assert_eq!((w.n_stream, w.n_density), (3, 128));
        assert!(w.n_senone > 1000);
        assert!(w
            .weights
            .iter()
            .all(|v| v.is_finite() && *v > 0.0 && *v <= 1.0));
    }
}
