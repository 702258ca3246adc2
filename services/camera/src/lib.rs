//! `sge-camera`: camera frames → `sge/camera/frame` (zero-copy from the
//! capture on) and LED detections → `sge/camera/detections`.
//!
//! With `--source sim` the frames come from the simulator's
//! `sge/sim/camera_raw`. For each raw frame the [`CameraPipeline`]:
//!
//! 1. validates its [`CameraFrameHeader`](sge_types::CameraFrameHeader)
//!    (RGB3, non-zero size, `stride ≥ width × 3`, at most
//!    `--max-frame-bytes`, payload at least `stride × height`) — a bad frame
//!    is counted and logged (at most once per second per kind), never
//!    forwarded;
//! 2. loans a slice of exactly `stride × height` bytes from the
//!    `sge/camera/frame` publisher and copies the pixels into it — **the one
//!    capture copy**, the role DMA plays for a real camera writing into a
//!    driver buffer;
//! 3. runs the LED detector ([`sge_hal::camera::LedDetector`]) on the pixels
//!    *in the loaned shared memory*;
//! 4. sends the loaned frame (subscribers map the same pages: no further
//!    copy), then the detections, both with the raw frame's `born_at_ns`.
//!
//! With `--source v4l` (cargo feature `v4l`; without it the option is a
//! clear error) frames come from a V4L2 device (`--device`, `--width`,
//! `--height`, `--pixel-format yuyv|mjpeg`): for each frame the pipeline
//! loans `width × height × 3` bytes, and the capture converts the driver's
//! buffer (YUYV or MJPEG, [`sge_hal::camera::convert`]) **into the loaned
//! slice** — the one write, as with the simulator's copy — then detects and
//! sends the same way. The V4L2 driver is `sge_hal::camera::v4l` (feature
//! `v4l`, forwarded to `sge-hal`); this crate is the configuration, the
//! ports and the loop.
//!
//! # Examples
//!
//! ```
//! use clap::Parser;
//! use sge_camera::{CameraArgs, CameraPipeline};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let t = sge_ipc::TestPrefix::new();
//! let node = sge_ipc::node("sge-camera-doc", t.config())?;
//! let args = CameraArgs::parse_from(["sge-camera", "--prefix", t.prefix().as_str()]);
//! let raw = sge_camera::open_raw_subscriber(&node)?;
//! let mut pipeline = CameraPipeline::new(&node, &args)?;
//! assert_eq!(pipeline.process_pending(&raw), 0); // nothing published yet
//! # Ok(())
//! # }
//! ```
#![deny(missing_docs)]
#![forbid(unsafe_code)]

use std::time::Duration;

use sge_hal::camera::{
    parse_region, BoxScene, LedDetector, LedDetectorConfig, PixelFormat, Region,
};
use sge_ipc::frame::{FrameInfo, ReceivedFrame};
use sge_ipc::{topic, FramePublisher, FrameSubscriber, Publisher, SetupError, Stop, WaitLoop};
use sge_types::camera::PIXEL_FORMAT_RGB3;
use sge_types::{CameraDetections, Detection, FixedStr};

/// Where frames come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Source {
    /// The simulator's `sge/sim/camera_raw`.
    Sim,
    /// A V4L2 device (cargo feature `v4l`).
    V4l,
}

/// Command-line arguments of `sge-camera`.
#[derive(Debug, Clone, clap::Parser)]
#[command(
    name = "sge-camera",
    about = "Camera frames -> sge/camera/frame + LED detections"
)]
pub struct CameraArgs {
    /// iceoryx2 prefix (default: env SGE_IOX2_PREFIX, else `sge_`).
    #[arg(long)]
    pub prefix: Option<String>,
    /// Frame source.
    #[arg(long, value_enum, default_value_t = Source::Sim)]
    pub source: Source,
    /// Expected frame width (sizes the shared memory; larger frames still
    /// work, the segment grows).
    #[arg(long, default_value_t = 320)]
    pub width: u32,
    /// Expected frame height.
    #[arg(long, default_value_t = 240)]
    pub height: u32,
    /// Frames larger than this are rejected (oversized).
    #[arg(long, default_value_t = 1920 * 1080 * 3)]
    pub max_frame_bytes: u64,
    /// LED region `x,y,w,h` in pixels; default: the simulator's layout for
    /// the frame size (`sge_hal::camera::BoxScene::for_size`).
    #[arg(long, value_parser = parse_region)]
    pub led_region: Option<Region>,
    /// Least fraction of the region in one colour to report the LED.
    #[arg(long, default_value_t = 0.3)]
    pub min_confidence: f32,
    /// `source_id` stamped into every sample header.
    #[arg(long, default_value_t = 0)]
    pub source_id: u32,
    /// V4L2 device (`--source v4l`).
    #[arg(long, default_value = "/dev/video0")]
    pub device: std::path::PathBuf,
    /// V4L2 pixel format (`--source v4l`).
    #[arg(long, value_enum, default_value_t = PixelFormat::Yuyv)]
    pub pixel_format: PixelFormat,
}

/// Why the camera service could not start or stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum CameraError {
    /// `--source v4l` in a build without it.
    #[error("--source v4l: this sge-camera was built without the v4l feature; rebuild with `cargo build -p sge-camera --features v4l` (needs libclang: apt-get install libclang-dev) or use --source sim")]
    V4lNotBuilt,
    /// The V4L2 device could not be opened.
    #[error("camera device: {0}")]
    Device(String),
    /// The prefix, the node, a port or the WaitSet.
    #[error(transparent)]
    Setup(#[from] SetupError),
}
sge_ipc::setup_error_conversions!(CameraError);

/// What the pipeline did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CameraCounters {
    /// Raw frames received.
    pub received: u64,
    /// Frames forwarded on `sge/camera/frame`.
    pub forwarded: u64,
    /// Detection samples published.
    pub detection_samples: u64,
    /// Frames in which the LED was found.
    pub leds_found: u64,
    /// Rejected: not RGB3, zero size, stride too small, or a payload shorter
    /// than the header says.
    pub malformed: u64,
    /// Rejected: more than `--max-frame-bytes`.
    pub oversized: u64,
    /// The LED region does not fit the frame.
    pub detect_errors: u64,
    /// Loan, receive or publish failures.
    pub ipc_errors: u64,
}

const KIND_MALFORMED: usize = 0;
const KIND_OVERSIZED: usize = 1;
const KIND_DETECT: usize = 2;
const KIND_IPC: usize = 3;

/// The camera's data path: raw frame → loaned frame → detector → frame and
/// detections publishers. The raw subscriber is separate
/// ([`open_raw_subscriber`]) so that a WaitSet can hold its listener while
/// the pipeline runs.
pub struct CameraPipeline {
    frames: FramePublisher,
    detections: Publisher<CameraDetections>,
    detector: Option<((u32, u32), LedDetector)>,
    region: Option<Region>,
    min_confidence: f32,
    max_frame_bytes: u64,
    counters: CameraCounters,
    last_log: [u64; 4],
}

impl CameraPipeline {
    /// Opens the ports on `node`.
    ///
    /// # Errors
    /// The port that failed.
    pub fn new(node: &sge_ipc::IpcNode, args: &CameraArgs) -> Result<Self, CameraError> {
        let initial = args.width as usize * args.height as usize * 3;
        Ok(Self {
            frames: FramePublisher::create(node, &topic::CAMERA_FRAME, initial, args.source_id)?,
            detections: Publisher::create(node, &topic::CAMERA_DETECTIONS, args.source_id)?,
            detector: None,
            region: args.led_region,
            min_confidence: args.min_confidence,
            max_frame_bytes: args.max_frame_bytes,
            counters: CameraCounters::default(),
            last_log: [0; 4],
        })
    }

    /// The counters.
    pub fn counters(&self) -> CameraCounters {
        self.counters
    }

    fn warn_limited(&mut self, kind: usize, msg: &str, detail: &dyn std::fmt::Display) {
        let now = sge_ipc::now_ns();
        if self.last_log[kind] == 0 || now.saturating_sub(self.last_log[kind]) >= 1_000_000_000 {
            self.last_log[kind] = now;
            tracing::warn!(counters = ?self.counters, "{msg}: {detail} (logged at most once per second)");
        }
    }

    /// Captures one frame from `source` **into a slice loaned from
    /// `sge/camera/frame`** (the source converts straight into shared
    /// memory), runs the detector on it and sends frame and detections.
    /// `format` is what `source.open()` returned. `Ok(true)` if forwarded.
    ///
    /// # Errors
    /// The source's read error (the loan is returned unsent).
    pub fn capture(
        &mut self,
        source: &mut dyn sge_hal::camera::FrameSource,
        format: sge_hal::camera::FrameFormat,
    ) -> Result<bool, sge_hal::camera::FrameReadError> {
        let len = format.frame_len();
        if len as u64 > self.max_frame_bytes {
            self.counters.oversized += 1;
            let d = format!("{len} bytes > --max-frame-bytes {}", self.max_frame_bytes);
            self.warn_limited(KIND_OVERSIZED, "oversized capture format", &d);
            return Ok(false);
        }
        let loan = match self.frames.loan(len) {
            Ok(l) => l,
            Err(e) => {
                self.counters.ipc_errors += 1;
                self.warn_limited(KIND_IPC, "cannot loan a frame", &format!("{e:?}"));
                return Ok(false);
            }
        };
        // Initialise the loaned bytes (a memset, no copy), then the source
        // writes the pixels in place.
        let mut sample = loan.write_from_fn(|_| 0);
        let info = source.read(sample.payload_mut())?;
        let born = sge_ipc::now_ns();
        self.counters.received += 1;
        let (width, height, stride) = (format.width, format.height, format.stride());
        let mut detections = CameraDetections::new(info.frame_number);
        match self.detect(sample.payload(), width, height, stride) {
            Ok(Some(d)) => {
                self.counters.leds_found += 1;
                let _ = detections.try_push(d);
            }
            Ok(None) => {}
            Err(e) => {
                self.counters.detect_errors += 1;
                self.warn_limited(KIND_DETECT, "LED detection failed", &e);
            }
        }
        let frame_info = FrameInfo {
            width,
            height,
            stride: stride as u32,
            pixel_format: PIXEL_FORMAT_RGB3,
            frame_number: info.frame_number,
        };
        if let Err(e) = self.frames.send(sample, frame_info, born) {
            self.counters.ipc_errors += 1;
            self.warn_limited(KIND_IPC, "cannot send a frame", &e);
            return Ok(false);
        }
        self.counters.forwarded += 1;
        match self.detections.send_copy(detections, born) {
            Ok(_) => self.counters.detection_samples += 1,
            Err(e) => {
                self.counters.ipc_errors += 1;
                self.warn_limited(KIND_IPC, "cannot send detections", &e);
            }
        }
        Ok(true)
    }

    /// Processes every raw frame available on `raw` now; returns how many
    /// were forwarded.
    pub fn process_pending(&mut self, raw: &FrameSubscriber) -> usize {
        raw.clear_events();
        let mut forwarded = 0;
        loop {
            let frame = match raw.receive() {
                Ok(Some(f)) => f,
                Ok(None) => break,
                Err(e) => {
                    self.counters.ipc_errors += 1;
                    self.warn_limited(KIND_IPC, "cannot receive a raw frame", &format!("{e:?}"));
                    break;
                }
            };
            self.counters.received += 1;
            if self.process(&frame) {
                forwarded += 1;
            }
        }
        forwarded
    }

    /// Validates, copies into a loaned slice, detects, sends. `true` if the
    /// frame was forwarded.
    fn process(&mut self, raw: &ReceivedFrame) -> bool {
        let h = *raw.user_header();
        let len = h.frame_len();
        let min_stride = u64::from(h.width) * 3;
        if h.pixel_format != PIXEL_FORMAT_RGB3
            || h.width == 0
            || h.height == 0
            || u64::from(h.stride) < min_stride
            || (raw.payload().len() as u64) < len
        {
            self.counters.malformed += 1;
            let d = format!(
                "{}×{} stride {} format {:#x}, payload {} bytes",
                h.width,
                h.height,
                h.stride,
                h.pixel_format,
                raw.payload().len()
            );
            self.warn_limited(KIND_MALFORMED, "malformed raw frame dropped", &d);
            return false;
        }
        if len > self.max_frame_bytes {
            self.counters.oversized += 1;
            let d = format!("{len} bytes > --max-frame-bytes {}", self.max_frame_bytes);
            self.warn_limited(KIND_OVERSIZED, "oversized raw frame dropped", &d);
            return false;
        }
        // `len ≤ max_frame_bytes` and ≤ the payload length: fits in usize.
        let len = len as usize;
        let loan = match self.frames.loan(len) {
            Ok(l) => l,
            Err(e) => {
                self.counters.ipc_errors += 1;
                self.warn_limited(KIND_IPC, "cannot loan a frame", &format!("{e:?}"));
                return false;
            }
        };
        // The one capture copy, into shared memory.
        let sample = loan.write_from_slice(&raw.payload()[..len]);
        let mut detections = CameraDetections::new(h.frame_number);
        match self.detect(sample.payload(), h.width, h.height, h.stride as usize) {
            Ok(Some(d)) => {
                self.counters.leds_found += 1;
                let _ = detections.try_push(d);
            }
            Ok(None) => {}
            Err(e) => {
                self.counters.detect_errors += 1;
                self.warn_limited(KIND_DETECT, "LED detection failed", &e);
            }
        }
        let info = FrameInfo {
            width: h.width,
            height: h.height,
            stride: h.stride,
            pixel_format: h.pixel_format,
            frame_number: h.frame_number,
        };
        let born = h.header.born_at_ns;
        if let Err(e) = self.frames.send(sample, info, born) {
            self.counters.ipc_errors += 1;
            self.warn_limited(KIND_IPC, "cannot send a frame", &e);
            return false;
        }
        self.counters.forwarded += 1;
        match self.detections.send_copy(detections, born) {
            Ok(_) => self.counters.detection_samples += 1,
            Err(e) => {
                self.counters.ipc_errors += 1;
                self.warn_limited(KIND_IPC, "cannot send detections", &e);
            }
        }
        true
    }

    fn detect(
        &mut self,
        pixels: &[u8],
        width: u32,
        height: u32,
        stride: usize,
    ) -> Result<Option<Detection>, sge_hal::camera::DetectError> {
        let rebuild = !matches!(&self.detector, Some((size, _)) if *size == (width, height));
        if rebuild {
            let region = self
                .region
                .unwrap_or_else(|| BoxScene::for_size(width, height).led_region());
            let mut cfg = LedDetectorConfig::for_region(region);
            cfg.min_confidence = self.min_confidence;
            self.detector = Some(((width, height), LedDetector::new(cfg)?));
            tracing::debug!(width, height, ?region, "LED detector configured");
        }
        let Some((_, detector)) = &self.detector else {
            return Ok(None);
        };
        Ok(detector
            .detect(pixels, width, height, stride)?
            .map(|led| Detection {
                label: FixedStr::new("led").unwrap_or_default(),
                class_value: FixedStr::new(led.colour.name()).unwrap_or_default(),
                confidence: led.confidence,
                bbox: led.bbox,
                position_mm: [f32::NAN; 3],
            }))
    }
}

/// The subscriber of the simulator's raw frames, `sge/sim/camera_raw`.
///
/// # Errors
/// The port that failed.
pub fn open_raw_subscriber(node: &sge_ipc::IpcNode) -> Result<FrameSubscriber, CameraError> {
    Ok(FrameSubscriber::create(node, &topic::SIM_CAMERA_RAW)?)
}

/// Runs `sge-camera` until SIGINT/SIGTERM or `stop`: node `sge-camera`,
/// a [`WaitLoop`] on the raw frames' listener (100 ms timeout to check
/// `stop`).
///
/// # Errors
/// [`CameraError`].
pub fn run(args: &CameraArgs, stop: &Stop) -> Result<CameraCounters, CameraError> {
    if args.source == Source::V4l {
        return run_v4l(args, stop);
    }
    let (prefix, node) = sge_ipc::open_node("sge-camera", args.prefix.as_deref())?;
    let raw = open_raw_subscriber(&node)?;
    let mut pipeline = CameraPipeline::new(&node, args)?;
    tracing::info!(prefix = %prefix, "camera ready (source: sim)");
    let mut next_report = sge_ipc::now_ns() + 5_000_000_000;
    WaitLoop::new()
        .listener(raw.listener())
        .timeout(Duration::from_millis(100))
        .run(stop, |_| {
            // Drain whether or not the event fired (a frame whose
            // notification was missed is still picked up).
            pipeline.process_pending(&raw);
            let now = sge_ipc::now_ns();
            if now >= next_report {
                next_report = now + 5_000_000_000;
                tracing::debug!(counters = ?pipeline.counters(), "camera");
            }
        })?;
    let counters = pipeline.counters();
    tracing::info!(?counters, "camera stopped");
    Ok(counters)
}

/// `--source v4l` without the feature.
#[cfg(not(feature = "v4l"))]
fn run_v4l(_args: &CameraArgs, _stop: &Stop) -> Result<CameraCounters, CameraError> {
    Err(CameraError::V4lNotBuilt)
}

/// `--source v4l`: node `sge-camera`, capture in a loop (the device's
/// dequeue blocks until the next frame, at most 2 s), until SIGINT/SIGTERM
/// or `stop`.
#[cfg(feature = "v4l")]
fn run_v4l(args: &CameraArgs, stop: &Stop) -> Result<CameraCounters, CameraError> {
    use sge_hal::camera::FrameSource;
    let (prefix, node) = sge_ipc::open_node("sge-camera", args.prefix.as_deref())?;
    let mut camera = sge_hal::camera::v4l::V4lCamera::new(
        &args.device,
        args.width,
        args.height,
        args.pixel_format,
    );
    let format = camera
        .open()
        .map_err(|e| CameraError::Device(e.to_string()))?;
    let mut pipeline = CameraPipeline::new(&node, args)?;
    tracing::info!(prefix = %prefix, device = %args.device.display(), ?format, "camera ready (source: v4l)");
    let mut read_errors = 0u64;
    // Also checks iceoryx2's SIGINT/SIGTERM (once per frame or 2 s timeout).
    while !stop.should_stop() {
        if let Err(e) = pipeline.capture(&mut camera, format) {
            read_errors += 1;
            pipeline.warn_limited(KIND_IPC, "V4L2 capture failed", &e);
            if read_errors > 10 && pipeline.counters.forwarded == 0 {
                return Err(CameraError::Device(format!(
                    "{}: no frame after {read_errors} tries: {e}",
                    args.device.display()
                )));
            }
        }
    }
    camera.close();
    let counters = pipeline.counters();
    tracing::info!(?counters, read_errors, "camera stopped");
    Ok(counters)
}
