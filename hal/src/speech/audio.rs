//! Audio for the Sphinx backend: 16 kHz mono 16-bit PCM from a WAV file, a
//! raw stream (stdin) or the default microphone (through `sox` or `arecord`).
//!
//! # Examples
//!
//! ```
//! use sge_hal::speech::audio::{read_wav, write_wav, SAMPLE_RATE};
//!
//! let samples: Vec<i16> = (0..1600).map(|i| ((i % 50) * 100) as i16).collect();
//! let path = std::env::temp_dir().join(format!("sge-audio-doc-{}.wav", std::process::id()));
//! write_wav(&path, &samples, SAMPLE_RATE)?;
//! assert_eq!(read_wav(&path)?, samples); // 16 kHz mono 16-bit: read directly
//! std::fs::remove_file(&path)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

/// The sample rate the acoustic model expects (Hz).
pub const SAMPLE_RATE: u32 = 16_000;

/// `sox` arguments that write the input as raw 16 kHz mono signed 16-bit
/// little-endian PCM to stdout.
const SOX_RAW_OUT: [&str; 11] = [
    "-t",
    "raw",
    "-r",
    "16000",
    "-b",
    "16",
    "-c",
    "1",
    "-e",
    "signed-integer",
    "-",
];

/// Why audio could not be read.
#[derive(Debug, thiserror::Error)]
pub enum AudioReadError {
    /// The file.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// Not a RIFF/WAVE file with a `fmt ` and a `data` chunk.
    #[error("{path} is not a WAV file ({why})")]
    NotWav {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        why: &'static str,
    },
    /// A WAV file in another format, and no `sox` to convert it.
    #[error(
        "{path} is {format}; the recognizer needs 16 kHz mono 16-bit PCM. Convert it with \
         `sox {path} -r 16000 -c 1 -b 16 out.wav`, or install sox (apt-get install sox) and \
         it is converted automatically"
    )]
    Format {
        /// The file.
        path: PathBuf,
        /// What it is, e.g. `22050 Hz, 1 channel(s), 16-bit, format tag 1`.
        format: String,
    },
    /// A WAV file without samples (a header only).
    #[error("{path} has no samples (a WAV header with an empty data chunk): nothing to recognize")]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// A WAV file sampled below the model's 16 kHz.
    #[error(
        "{path} is sampled at {rate} Hz; the acoustic model is 16 kHz wideband speech. \
         Upsampled narrowband (e.g. 8 kHz telephone) audio has nothing above {nyquist} Hz \
         and is not recognized reliably: record at 16 kHz or more \
         (e.g. `sox -d -r 16000 -c 1 -b 16 out.wav`)"
    )]
    Narrowband {
        /// The file.
        path: PathBuf,
        /// Its sample rate.
        rate: u32,
        /// Half its rate: the highest frequency it holds.
        nyquist: u32,
    },
    /// `sox` failed.
    #[error("sox could not convert {path}: {why}")]
    Sox {
        /// The file.
        path: PathBuf,
        /// Its stderr or the spawn error.
        why: String,
    },
}

/// The parsed `fmt ` chunk of a WAV file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct WavFormat {
    tag: u16,
    channels: u16,
    rate: u32,
    bits: u16,
}

impl WavFormat {
    fn is_model_format(&self) -> bool {
        self.tag == 1 && self.channels == 1 && self.rate == SAMPLE_RATE && self.bits == 16
    }
}

/// Parses a WAV file's bytes: its format and its `data` chunk.
fn parse_wav(bytes: &[u8]) -> Result<(WavFormat, &[u8]), &'static str> {
    if bytes.len() < 12 || &bytes[0..4] != b"RIFF" || &bytes[8..12] != b"WAVE" {
        return Err("no RIFF/WAVE header");
    }
    let mut at = 12;
    let mut format = None;
    while at + 8 <= bytes.len() {
        let id = &bytes[at..at + 4];
        let len = u32::from_le_bytes([bytes[at + 4], bytes[at + 5], bytes[at + 6], bytes[at + 7]])
            as usize;
        let body_start = at + 8;
        // Streams written to a pipe (espeak-ng --stdout, sox) put 0 or
        // 0xFFFFFFFF as the data length: take the rest of the file.
        let body_end = body_start.saturating_add(len).min(bytes.len());
        let body = &bytes[body_start..body_end];
        match id {
            b"fmt " => {
                if body.len() < 16 {
                    return Err("short fmt chunk");
                }
                format = Some(WavFormat {
                    tag: u16::from_le_bytes([body[0], body[1]]),
                    channels: u16::from_le_bytes([body[2], body[3]]),
                    rate: u32::from_le_bytes([body[4], body[5], body[6], body[7]]),
                    bits: u16::from_le_bytes([body[14], body[15]]),
                });
            }
            b"data" => {
                let f = format.ok_or("data chunk before the fmt chunk")?;
                let data = if len == 0 || len == u32::MAX as usize {
                    &bytes[body_start..]
                } else {
                    body
                };
                return Ok((f, data));
            }
            _ => {}
        }
        at = body_end + (len & 1);
    }
    Err("no data chunk")
}

/// Little-endian 16-bit samples of raw PCM bytes (an odd last byte is dropped).
pub fn samples_from_le_bytes(bytes: &[u8]) -> Vec<i16> {
    bytes
        .chunks_exact(2)
        .map(|c| i16::from_le_bytes([c[0], c[1]]))
        .collect()
}

/// Whether `program` can be started (it is on `PATH`).
pub fn have_program(program: &str) -> bool {
    Command::new(program)
        .arg("--version")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok()
}

/// Converts any audio file `sox` reads to 16 kHz mono 16-bit samples.
///
/// # Errors
/// [`AudioReadError::Sox`] when `sox` is missing or fails.
pub fn convert_with_sox(path: &Path) -> Result<Vec<i16>, AudioReadError> {
    // `-R`: sox's repeatable random numbers. sox dithers when it resamples
    // or cuts the sample size, with fresh random numbers each run unless
    // `-R`; so the same file always gives the same samples. The dither
    // stays: without it espeak-ng's digital silence gives the recognizer
    // zero-energy frames (54 % right acts instead of 94 %, docs/speech.md).
    let out = Command::new("sox")
        .arg("-R")
        .arg(path)
        .args(SOX_RAW_OUT)
        .stdin(Stdio::null())
        .output()
        .map_err(|e| AudioReadError::Sox {
            path: path.to_path_buf(),
            why: format!("cannot start sox ({e}); apt-get install sox"),
        })?;
    if !out.status.success() {
        return Err(AudioReadError::Sox {
            path: path.to_path_buf(),
            why: String::from_utf8_lossy(&out.stderr).trim().to_string(),
        });
    }
    Ok(samples_from_le_bytes(&out.stdout))
}

/// Reads a WAV file as 16 kHz mono 16-bit samples. A file in another format
/// (rate, channels, sample size) is converted by `sox` when it is installed,
/// else it is an [`AudioReadError::Format`] saying how to convert it.
///
/// # Errors
/// [`AudioReadError`].
pub fn read_wav(path: &Path) -> Result<Vec<i16>, AudioReadError> {
    let bytes = std::fs::read(path).map_err(|source| AudioReadError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let (format, data) = parse_wav(&bytes).map_err(|why| AudioReadError::NotWav {
        path: path.to_path_buf(),
        why,
    })?;
    if data.len() < 2 {
        return Err(AudioReadError::Empty {
            path: path.to_path_buf(),
        });
    }
    if format.rate < SAMPLE_RATE {
        return Err(AudioReadError::Narrowband {
            path: path.to_path_buf(),
            rate: format.rate,
            nyquist: format.rate / 2,
        });
    }
    if format.is_model_format() {
        return Ok(samples_from_le_bytes(data));
    }
    if have_program("sox") {
        return convert_with_sox(path);
    }
    Err(AudioReadError::Format {
        path: path.to_path_buf(),
        format: format!(
            "{} Hz, {} channel(s), {}-bit, format tag {}",
            format.rate, format.channels, format.bits, format.tag
        ),
    })
}

/// Writes 16-bit mono samples as a WAV file.
///
/// # Errors
/// The file's I/O error.
pub fn write_wav(path: &Path, samples: &[i16], rate: u32) -> std::io::Result<()> {
    let data_len = u32::try_from(samples.len() * 2).map_err(std::io::Error::other)?;
    let mut out = Vec::with_capacity(44 + samples.len() * 2);
    out.extend_from_slice(b"RIFF");
    out.extend_from_slice(&(36 + data_len).to_le_bytes());
    out.extend_from_slice(b"WAVEfmt ");
    out.extend_from_slice(&16u32.to_le_bytes());
    out.extend_from_slice(&1u16.to_le_bytes()); // PCM
    out.extend_from_slice(&1u16.to_le_bytes()); // mono
    out.extend_from_slice(&rate.to_le_bytes());
    out.extend_from_slice(&(rate * 2).to_le_bytes());
    out.extend_from_slice(&2u16.to_le_bytes());
    out.extend_from_slice(&16u16.to_le_bytes());
    out.extend_from_slice(b"data");
    out.extend_from_slice(&data_len.to_le_bytes());
    for s in samples {
        out.extend_from_slice(&s.to_le_bytes());
    }
    let mut f = std::fs::File::create(path)?;
    f.write_all(&out)
}

/// Where the Sphinx backend's audio comes from (`--audio`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum AudioSource {
    /// A WAV file (`--audio FILE.wav`), segmented into utterances.
    File(PathBuf),
    /// Raw 16 kHz mono signed 16-bit little-endian PCM on stdin (`--audio -`).
    Stdin,
    /// The default microphone (`--audio mic`): `sox -d …` if installed,
    /// else `arecord -q -f S16_LE -r 16000 -c 1 -t raw`.
    Microphone,
    /// Raw 16 kHz mono s16le PCM from the clients of a Unix socket
    /// (`--audio unix:PATH`), one connection after another: push-to-talk
    /// from `sge console`. A live source that never ends; the socket file
    /// is created at open and removed at drop.
    Socket(PathBuf),
}

impl std::str::FromStr for AudioSource {
    type Err = std::convert::Infallible;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Ok(match s {
            "-" | "stdin" => AudioSource::Stdin,
            "mic" => AudioSource::Microphone,
            s if s.starts_with("unix:") => AudioSource::Socket(PathBuf::from(&s["unix:".len()..])),
            path => AudioSource::File(PathBuf::from(path)),
        })
    }
}

/// Why an audio stream could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum AudioOpenError {
    /// The file.
    #[error(transparent)]
    Read(#[from] AudioReadError),
    /// No recorder for the microphone.
    #[error(
        "cannot record from the microphone: neither `sox -d` nor `arecord` could be started \
         (apt-get install sox, or alsa-utils): {0}"
    )]
    Recorder(std::io::Error),
    /// The recorders started but gave no audio: no device, or it failed.
    #[error("cannot record from the microphone (no audio device, or it failed): {0}")]
    Device(String),
    /// The audio socket could not be created.
    #[error("cannot listen for audio on the Unix socket {path}: {source}")]
    Socket {
        /// The socket's path.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
}

/// Reads the clients of a Unix socket one after another, as one stream.
struct SocketReader {
    listener: std::os::unix::net::UnixListener,
    client: Option<std::os::unix::net::UnixStream>,
}

impl Read for SocketReader {
    fn read(&mut self, out: &mut [u8]) -> std::io::Result<usize> {
        loop {
            let client = match &mut self.client {
                Some(c) => c,
                None => self.client.insert(self.listener.accept()?.0),
            };
            match client.read(out) {
                // A client that ends or breaks: wait for the next one.
                Ok(0) | Err(_) => self.client = None,
                Ok(n) => return Ok(n),
            }
        }
    }
}

/// How long [`AudioStream::open`] waits for the microphone's first samples.
pub const MIC_START_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(5);

/// Reads a child's stdout on a thread into a channel, so the first bytes
/// can be awaited with a deadline.
struct ChannelReader {
    rx: std::sync::mpsc::Receiver<std::io::Result<Vec<u8>>>,
    buf: Vec<u8>,
    at: usize,
}

impl ChannelReader {
    fn spawn(mut from: impl Read + Send + 'static) -> std::io::Result<ChannelReader> {
        let (tx, rx) = std::sync::mpsc::sync_channel(64);
        std::thread::Builder::new()
            .name("sge-audio-reader".into())
            .spawn(move || loop {
                let mut buf = vec![0u8; 4096];
                match from.read(&mut buf) {
                    Ok(0) => return,
                    Ok(n) => {
                        buf.truncate(n);
                        if tx.send(Ok(buf)).is_err() {
                            return;
                        }
                    }
                    Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                    Err(e) => {
                        let _ = tx.send(Err(e));
                        return;
                    }
                }
            })?;
        Ok(ChannelReader {
            rx,
            buf: Vec::new(),
            at: 0,
        })
    }

    /// Waits up to `timeout` for the first bytes: `Ok(true)` when they came,
    /// `Ok(false)` at the end of the stream (the recorder exited).
    fn wait_first(&mut self, timeout: std::time::Duration) -> Result<bool, String> {
        match self.rx.recv_timeout(timeout) {
            Ok(Ok(b)) => {
                self.buf = b;
                self.at = 0;
                Ok(true)
            }
            Ok(Err(e)) => Err(e.to_string()),
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => Ok(false),
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                Err(format!("no audio within {} s", timeout.as_secs_f64()))
            }
        }
    }
}

impl Read for ChannelReader {
    fn read(&mut self, out: &mut [u8]) -> std::io::Result<usize> {
        if self.at >= self.buf.len() {
            match self.rx.recv() {
                Ok(Ok(b)) => {
                    self.buf = b;
                    self.at = 0;
                }
                Ok(Err(e)) => return Err(e),
                Err(_) => return Ok(0),
            }
        }
        let n = out.len().min(self.buf.len() - self.at);
        out[..n].copy_from_slice(&self.buf[self.at..self.at + n]);
        self.at += n;
        Ok(n)
    }
}

/// Starts `program args…` as the recorder and waits for its first samples;
/// its stderr is the cause when it gives none.
fn start_recorder(program: &str, args: &[&str]) -> Result<(Child, ChannelReader), String> {
    let mut child = Command::new(program)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| format!("`{program}` could not be started: {e}"))?;
    let out = child.stdout.take().ok_or("the recorder has no stdout")?;
    let mut reader = ChannelReader::spawn(out).map_err(|e| e.to_string())?;
    let first = reader.wait_first(MIC_START_TIMEOUT);
    if first == Ok(true) {
        // Its later messages go nowhere (the pipe is closed with it).
        return Ok((child, reader));
    }
    let _ = child.kill();
    let status = child.wait().map(|s| s.to_string()).unwrap_or_default();
    let mut stderr = String::new();
    if let Some(mut e) = child.stderr.take() {
        let _ = e.read_to_string(&mut stderr);
    }
    let cause = match first {
        Err(e) => e,
        _ => format!("it exited ({status}) without audio"),
    };
    Err(format!("`{program}`: {cause}: {}", stderr.trim()))
}

/// An open audio stream: chunks of samples until the end.
pub struct AudioStream {
    reader: Box<dyn Read + Send>,
    child: Option<Child>,
    carry: Option<u8>,
    /// The socket file of [`AudioSource::Socket`], removed at drop.
    socket: Option<PathBuf>,
}

impl AudioStream {
    /// Opens `source`.
    ///
    /// # Errors
    /// [`AudioOpenError`].
    pub fn open(source: &AudioSource) -> Result<AudioStream, AudioOpenError> {
        match source {
            AudioSource::File(p) => {
                let samples = read_wav(p)?;
                let bytes: Vec<u8> = samples.iter().flat_map(|s| s.to_le_bytes()).collect();
                Ok(AudioStream {
                    reader: Box::new(std::io::Cursor::new(bytes)),
                    child: None,
                    carry: None,
                    socket: None,
                })
            }
            AudioSource::Stdin => Ok(AudioStream {
                reader: Box::new(std::io::stdin()),
                child: None,
                carry: None,
                socket: None,
            }),
            AudioSource::Microphone => {
                let mut sox_args = vec!["-q", "-d"];
                sox_args.extend(SOX_RAW_OUT);
                let arecord = ["-q", "-f", "S16_LE", "-r", "16000", "-c", "1", "-t", "raw"];
                let (child, reader) = match start_recorder("sox", &sox_args) {
                    Ok(r) => r,
                    Err(sox) => match start_recorder("arecord", &arecord) {
                        Ok(r) => r,
                        Err(arecord) => {
                            let both = format!("{sox}; {arecord}");
                            return Err(if !have_program("sox") && !have_program("arecord") {
                                AudioOpenError::Recorder(std::io::Error::other(both))
                            } else {
                                AudioOpenError::Device(both)
                            });
                        }
                    },
                };
                Ok(AudioStream {
                    reader: Box::new(reader),
                    child: Some(child),
                    carry: None,
                    socket: None,
                })
            }
            AudioSource::Socket(path) => {
                use std::os::unix::fs::FileTypeExt;
                let err = |source| AudioOpenError::Socket {
                    path: path.clone(),
                    source,
                };
                // A socket file left by a killed process; never another file.
                if std::fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_socket()) {
                    std::fs::remove_file(path).map_err(err)?;
                }
                let listener = std::os::unix::net::UnixListener::bind(path).map_err(err)?;
                // Only this user may connect (a connect needs write access),
                // whatever the umask: the audio becomes the robot's hearing.
                {
                    use std::os::unix::fs::PermissionsExt;
                    std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o600))
                        .map_err(err)?;
                }
                Ok(AudioStream {
                    reader: Box::new(SocketReader {
                        listener,
                        client: None,
                    }),
                    child: None,
                    carry: None,
                    socket: Some(path.clone()),
                })
            }
        }
    }

    /// Whether the stream is a live device (its end is a failure, not the
    /// end of a recording).
    pub fn is_live(&self) -> bool {
        self.child.is_some() || self.socket.is_some()
    }

    /// Reads the next chunk of samples into `out` (cleared first); `false`
    /// at the end of the stream.
    ///
    /// # Errors
    /// The stream's I/O error.
    pub fn next_chunk(&mut self, out: &mut Vec<i16>) -> std::io::Result<bool> {
        out.clear();
        let mut buf = [0u8; 4096];
        let n = loop {
            match self.reader.read(&mut buf) {
                Ok(n) => break n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(e),
            }
        };
        if n == 0 {
            return Ok(false);
        }
        let mut bytes: Vec<u8> = Vec::with_capacity(n + 1);
        bytes.extend(self.carry.take());
        bytes.extend_from_slice(&buf[..n]);
        if bytes.len() % 2 == 1 {
            self.carry = bytes.pop();
        }
        out.extend(samples_from_le_bytes(&bytes));
        Ok(true)
    }
}

impl Drop for AudioStream {
    fn drop(&mut self) {
        if let Some(c) = &mut self.child {
            let _ = c.kill();
            let _ = c.wait();
        }
        if let Some(p) = &self.socket {
            let _ = std::fs::remove_file(p);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_socket_source_reads_its_clients_one_after_another() {
        let dir = std::env::temp_dir().join(format!("sge-audio-sock-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("a.sock");
        let source: AudioSource = format!("unix:{}", path.display()).parse().unwrap();
        assert_eq!(source, AudioSource::Socket(path.clone()));
        let mut stream = AudioStream::open(&source).unwrap();
        assert!(stream.is_live());
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(&path).unwrap().permissions().mode();
            assert_eq!(mode & 0o777, 0o600, "only the owner may connect");
        }
        // Two clients; the second's first byte completes nothing of the first.
        for samples in [[1i16, -2, 3], [400, 500, -600]] {
            let mut c = std::os::unix::net::UnixStream::connect(&path).unwrap();
            let bytes: Vec<u8> = samples.iter().flat_map(|s| s.to_le_bytes()).collect();
            c.write_all(&bytes).unwrap();
            drop(c);
            let mut got = Vec::new();
            let mut chunk = Vec::new();
            while got.len() < samples.len() {
                assert!(stream.next_chunk(&mut chunk).unwrap());
                got.extend_from_slice(&chunk);
            }
            assert_eq!(got, samples);
        }
        // A second open of the same path replaces a leftover socket file.
        drop(stream);
        assert!(!path.exists(), "the socket file is removed at drop");
        let _ = std::os::unix::net::UnixListener::bind(&path).unwrap();
        let again = AudioStream::open(&source).unwrap();
        drop(again);
        // Never a file that is not a socket.
        std::fs::write(&path, b"data").unwrap();
        assert!(matches!(
            AudioStream::open(&source),
            Err(AudioOpenError::Socket { .. })
        ));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn wav_round_trip_and_format_detection() {
        let dir = std::env::temp_dir();
        let p = dir.join(format!("sge-audio-test-{}.wav", std::process::id()));
        let samples: Vec<i16> = (-500..500).collect();
        write_wav(&p, &samples, SAMPLE_RATE).unwrap();
        assert_eq!(read_wav(&p).unwrap(), samples);
        let bytes = std::fs::read(&p).unwrap();
        let (f, data) = parse_wav(&bytes).unwrap();
        assert!(f.is_model_format());
        assert_eq!(data.len(), 2000);
        write_wav(&p, &samples, 8000).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        assert!(!parse_wav(&bytes).unwrap().0.is_model_format());
        std::fs::remove_file(&p).unwrap();
        assert!(parse_wav(b"RIFF\0\0\0\0WAVX").is_err());
        assert!(parse_wav(b"").is_err());
    }

    #[test]
    fn header_only_and_narrowband_wavs_are_clear_errors() {
        let p = std::env::temp_dir().join(format!("sge-audio-empty-{}.wav", std::process::id()));
        write_wav(&p, &[], SAMPLE_RATE).unwrap();
        let e = read_wav(&p).unwrap_err();
        assert!(matches!(e, AudioReadError::Empty { .. }), "{e}");
        assert!(e.to_string().contains("no samples"), "{e}");
        write_wav(&p, &[0; 800], 8000).unwrap();
        let e = read_wav(&p).unwrap_err();
        assert!(
            e.to_string().contains("8000 Hz") && e.to_string().contains("4000 Hz"),
            "{e}"
        );
        std::fs::remove_file(&p).unwrap();
    }

    #[test]
    fn a_recorder_that_gives_no_audio_is_an_error_naming_the_cause() {
        // `sh -c` as a stand-in recorder: it fails like `sox -d` without a
        // device (a message on stderr, no samples).
        let e = start_recorder("sh", &["-c", "echo 'no default audio device' >&2; exit 2"])
            .map(|_| ())
            .unwrap_err();
        assert!(
            e.contains("no default audio device") && e.contains("exit"),
            "{e}"
        );
        let e = start_recorder("/nonexistent/recorder", &[])
            .map(|_| ())
            .unwrap_err();
        assert!(e.contains("could not be started"), "{e}");
        let (mut child, mut reader) = start_recorder("sh", &["-c", "printf 'ab'"]).unwrap();
        let mut got = Vec::new();
        reader.read_to_end(&mut got).unwrap();
        assert_eq!(got, b"ab");
        let _ = child.wait();
    }

    #[test]
    fn odd_bytes_are_carried_between_chunks() {
        let bytes = vec![1u8, 0, 2];
        let mut s = AudioStream {
            reader: Box::new(std::io::Cursor::new(bytes)),
            child: None,
            carry: None,
            socket: None,
        };
        let mut out = Vec::new();
        assert!(s.next_chunk(&mut out).unwrap());
        assert_eq!(out, vec![1]);
        assert_eq!(s.carry, Some(2));
        assert!(!s.next_chunk(&mut out).unwrap());
    }

    #[test]
    fn audio_source_names() {
        assert_eq!("-".parse::<AudioSource>().unwrap(), AudioSource::Stdin);
        assert_eq!(
            "mic".parse::<AudioSource>().unwrap(),
            AudioSource::Microphone
        );
        assert_eq!(
            "a.wav".parse::<AudioSource>().unwrap(),
            AudioSource::File("a.wav".into())
        );
    }
}
