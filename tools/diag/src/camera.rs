//! `sge camera probe`: a camera's formats, one frame's LED detection and a
//! PNG snapshot (docs/ingest.md).
//!
//! ```text
//! sge camera probe [--source sim|v4l] [--device /dev/video0] [--width 320 --height 240]
//!                  [--pixel-format yuyv|mjpeg] [--led-region x,y,w,h] [--png snap.png] [--json]
//! ```
//!
//! `--source v4l` needs the tools built with `--features v4l`.
//!
//! # Examples
//!
//! ```
//! use sge_diag::camera::{probe, ProbeOptions, ProbeSource};
//!
//! let dir = std::env::temp_dir().join(format!("sge-probe-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir)?;
//! let png = dir.join("snap.png");
//! let report = probe(&ProbeOptions { png: Some(png.clone()), ..ProbeOptions::default() })?;
//! assert_eq!(report.source, "sim");
//! assert_eq!(report.led.as_ref().map(|l| l.colour.as_str()), Some("red"));
//! assert_eq!(&std::fs::read(&png)?[..8], b"\x89PNG\r\n\x1a\n");
//! # std::fs::remove_dir_all(&dir)?;
//! # let _ = ProbeSource::Sim;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::path::{Path, PathBuf};

use serde::Serialize;
use sge_hal::camera::{
    parse_region, BoxScene, FrameFormat, FrameSource, LedColour, LedDetector, LedDetectorConfig,
    PixelFormat, Region, SyntheticBoxCamera,
};

type Result<T, E = ProbeError> = std::result::Result<T, E>;

/// Why `sge camera probe` failed.
#[derive(Debug, thiserror::Error)]
pub enum ProbeError {
    /// The frame source could not be opened.
    #[error(transparent)]
    Open(#[from] sge_hal::camera::FrameOpenError),
    /// No frame could be read.
    #[error(transparent)]
    Read(#[from] sge_hal::camera::FrameReadError),
    /// The V4L2 device could not be queried.
    #[error("{0}")]
    Device(String),
    /// This build has no V4L2.
    #[error(
        "--source v4l: sge was built without the v4l feature; rebuild with \
         `cargo build --release -p sge --features v4l` (needs libclang: apt-get install libclang-dev)"
    )]
    NoV4l,
    /// The LED detector's region is unusable.
    #[error(transparent)]
    Detect(#[from] sge_hal::camera::DetectError),
    /// The snapshot could not be written.
    #[error("cannot write the snapshot {path}: {reason}")]
    Png {
        /// The file.
        path: PathBuf,
        /// The I/O or encoder error.
        reason: PngError,
    },
    /// JSON output could not be made.
    #[error("cannot encode JSON: {0}")]
    Json(#[from] serde_json::Error),
}

/// Writing a PNG failed.
#[derive(Debug, thiserror::Error)]
pub enum PngError {
    /// The file.
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// The encoder.
    #[error(transparent)]
    Encode(#[from] png::EncodingError),
}

/// Where `probe` takes its frame from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Default)]
pub enum ProbeSource {
    /// The synthetic box camera (LED red).
    #[default]
    Sim,
    /// A V4L2 device (tools built with `--features v4l`).
    V4l,
}

/// `sge camera …`.
#[derive(Debug, clap::Args)]
pub struct CameraCli {
    /// The diagnostic.
    #[command(subcommand)]
    pub command: CameraCommand,
}

/// Camera diagnostics.
#[derive(Debug, clap::Subcommand)]
pub enum CameraCommand {
    /// Lists formats, captures one frame, detects the LED, writes a PNG.
    Probe {
        /// Frame source.
        #[arg(long, value_enum, default_value_t = ProbeSource::Sim)]
        source: ProbeSource,
        /// V4L2 device.
        #[arg(long, default_value = "/dev/video0")]
        device: PathBuf,
        /// Width asked for.
        #[arg(long, default_value_t = 320)]
        width: u32,
        /// Height asked for.
        #[arg(long, default_value_t = 240)]
        height: u32,
        /// V4L2 pixel format.
        #[arg(long, value_enum, default_value_t = PixelFormat::Yuyv)]
        pixel_format: PixelFormat,
        /// LED region `x,y,w,h` (default: the simulator's layout for the size).
        #[arg(long, value_parser = parse_region)]
        led_region: Option<Region>,
        /// Write the frame as a PNG here.
        #[arg(long)]
        png: Option<PathBuf>,
        /// Print the report as JSON.
        #[arg(long)]
        json: bool,
    },
}

/// What to probe.
#[derive(Debug, Clone)]
pub struct ProbeOptions {
    /// The source.
    pub source: ProbeSource,
    /// The V4L2 device.
    pub device: PathBuf,
    /// Width asked for.
    pub width: u32,
    /// Height asked for.
    pub height: u32,
    /// V4L2 pixel format.
    pub pixel_format: PixelFormat,
    /// LED region override.
    pub led_region: Option<Region>,
    /// PNG output.
    pub png: Option<PathBuf>,
}

impl Default for ProbeOptions {
    fn default() -> Self {
        Self {
            source: ProbeSource::Sim,
            device: PathBuf::from("/dev/video0"),
            width: 320,
            height: 240,
            pixel_format: PixelFormat::Yuyv,
            led_region: None,
            png: None,
        }
    }
}

/// A format the source offers.
#[derive(Debug, Clone, Serialize, PartialEq, Eq)]
pub struct FormatReport {
    /// FourCC.
    pub fourcc: String,
    /// Description.
    pub description: String,
    /// Frame sizes.
    pub sizes: Vec<(u32, u32)>,
}

/// The LED found.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct LedReport {
    /// Colour name.
    pub colour: String,
    /// Fraction of the region in that colour.
    pub confidence: f32,
    /// Region `[x, y, w, h]`.
    pub bbox: [u32; 4],
}

/// What [`probe`] found.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ProbeReport {
    /// `sim` or the device path.
    pub source: String,
    /// Card / driver, for a device.
    pub device_name: Option<String>,
    /// Formats offered.
    pub formats: Vec<FormatReport>,
    /// The captured frame's size.
    pub width: u32,
    /// Height.
    pub height: u32,
    /// The LED region looked at.
    pub led_region: [u32; 4],
    /// Per-colour scores in the region (white, red, yellow, green, blue).
    pub scores: Vec<(String, f32)>,
    /// The detection, if any colour reached the threshold.
    pub led: Option<LedReport>,
    /// Where the PNG went.
    pub png: Option<String>,
}

/// Writes packed RGB8 as a PNG (the pure-Rust `png` crate).
///
/// # Errors
/// File or encoder errors.
pub fn write_png(path: &Path, rgb: &[u8], width: u32, height: u32) -> Result<()> {
    write_png_file(path, rgb, width, height).map_err(|reason| ProbeError::Png {
        path: path.to_path_buf(),
        reason,
    })
}

fn write_png_file(path: &Path, rgb: &[u8], width: u32, height: u32) -> Result<(), PngError> {
    let f = std::fs::File::create(path)?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(f), width, height);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut w = enc.write_header()?;
    w.write_image_data(&rgb[..width as usize * height as usize * 3])?;
    w.finish()?;
    Ok(())
}

/// One captured frame and what the source said about itself.
struct Captured {
    source: String,
    device_name: Option<String>,
    formats: Vec<FormatReport>,
    format: FrameFormat,
    frame: Vec<u8>,
}

fn capture(opts: &ProbeOptions) -> Result<Captured> {
    match opts.source {
        ProbeSource::Sim => {
            let mut cam = SyntheticBoxCamera::new(opts.width, opts.height);
            cam.set_light(Some(LedColour::Red));
            let format = cam.open()?;
            let mut buf = vec![0u8; format.frame_len()];
            cam.read(&mut buf)?;
            let formats = vec![FormatReport {
                fourcc: "RGB3".into(),
                description: "synthetic puzzle box (RGB8)".into(),
                sizes: vec![(format.width, format.height)],
            }];
            Ok(Captured {
                source: "sim".into(),
                device_name: None,
                formats,
                format,
                frame: buf,
            })
        }
        ProbeSource::V4l => capture_v4l(opts),
    }
}

#[cfg(not(feature = "v4l"))]
fn capture_v4l(_opts: &ProbeOptions) -> Result<Captured> {
    Err(ProbeError::NoV4l)
}

#[cfg(feature = "v4l")]
fn capture_v4l(opts: &ProbeOptions) -> Result<Captured> {
    use sge_hal::camera::v4l::{probe as probe_device, V4lCamera};
    let info = probe_device(&opts.device).map_err(ProbeError::Device)?;
    let formats = info
        .formats
        .iter()
        .map(|f| FormatReport {
            fourcc: f.fourcc.clone(),
            description: f.description.clone(),
            sizes: f.sizes.clone(),
        })
        .collect();
    let mut cam = V4lCamera::new(&opts.device, opts.width, opts.height, opts.pixel_format);
    let format = cam.open()?;
    let mut buf = vec![0u8; format.frame_len()];
    cam.read(&mut buf)?;
    cam.close();
    Ok(Captured {
        source: opts.device.display().to_string(),
        device_name: Some(format!("{} ({})", info.card, info.driver)),
        formats,
        format,
        frame: buf,
    })
}

/// Captures one frame, detects the LED, optionally writes the PNG.
///
/// # Errors
/// The source, the detector's configuration, the PNG file.
pub fn probe(opts: &ProbeOptions) -> Result<ProbeReport> {
    let Captured {
        source,
        device_name,
        formats,
        format,
        frame,
    } = capture(opts)?;
    let region = opts
        .led_region
        .unwrap_or_else(|| BoxScene::for_size(format.width, format.height).led_region());
    let detector = LedDetector::new(LedDetectorConfig::for_region(region))?;
    let stride = format.stride();
    let scores = detector.scores(&frame, format.width, format.height, stride)?;
    let led = detector
        .detect(&frame, format.width, format.height, stride)?
        .map(|d| LedReport {
            colour: d.colour.name().to_string(),
            confidence: d.confidence,
            bbox: d.bbox,
        });
    if let Some(p) = &opts.png {
        write_png(p, &frame, format.width, format.height)?;
    }
    Ok(ProbeReport {
        source,
        device_name,
        formats,
        width: format.width,
        height: format.height,
        led_region: region.as_bbox(),
        scores: LedColour::ALL
            .iter()
            .zip(scores)
            .map(|(c, s)| (c.name().to_string(), s))
            .collect(),
        led,
        png: opts.png.as_ref().map(|p| p.display().to_string()),
    })
}

/// The report as text.
pub fn render_text(r: &ProbeReport) -> String {
    let mut out = format!("source {}", r.source);
    if let Some(d) = &r.device_name {
        out += &format!(": {d}");
    }
    out += "\nformats:\n";
    for f in &r.formats {
        let sizes: Vec<String> = f.sizes.iter().map(|(w, h)| format!("{w}×{h}")).collect();
        out += &format!("  {} ({}): {}\n", f.fourcc, f.description, sizes.join(" "));
    }
    out += &format!(
        "frame {}×{}; LED region {:?}\nscores:",
        r.width, r.height, r.led_region
    );
    for (c, s) in &r.scores {
        out += &format!(" {c}={s:.2}");
    }
    out += "\n";
    match &r.led {
        Some(l) => out += &format!("LED: {} (confidence {:.2})\n", l.colour, l.confidence),
        None => out += "LED: none (no colour reaches 0.3 in the region; try --led-region)\n",
    }
    if let Some(p) = &r.png {
        out += &format!("snapshot: {p}\n");
    }
    out
}

/// Runs `sge camera …`.
///
/// # Errors
/// See [`probe`].
pub fn command(cli: &CameraCli) -> Result<()> {
    match &cli.command {
        CameraCommand::Probe {
            source,
            device,
            width,
            height,
            pixel_format,
            led_region,
            png,
            json,
        } => {
            let report = probe(&ProbeOptions {
                source: *source,
                device: device.clone(),
                width: *width,
                height: *height,
                pixel_format: *pixel_format,
                led_region: *led_region,
                png: png.clone(),
            })?;
            if *json {
                println!("{}", serde_json::to_string_pretty(&report)?);
            } else {
                print!("{}", render_text(&report));
            }
        }
    }
    Ok(())
}
