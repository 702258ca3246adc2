//! Pixel conversion of camera formats to packed RGB8, written straight into
//! the destination (in the camera service: the slice loaned from shared memory).
//!
//! - **YUYV** (`V4L2_PIX_FMT_YUYV`, YUV 4:2:2: `Y0 U Y1 V` per two pixels)
//!   with ITU-R BT.601 limited-range coefficients (what UVC webcams send),
//!   integer arithmetic, no allocation.
//! - **MJPEG** (`V4L2_PIX_FMT_MJPEG`, one baseline JPEG per frame, Huffman
//!   tables often omitted — the standard ones are inserted then) through
//!   the pure-Rust `zune-jpeg`, decoding into the destination.
//!
//! # Examples
//!
//! ```
//! use sge_hal::camera::convert::{yuyv_to_rgb, yuv_to_rgb};
//!
//! // Two pixels, white then black: Y = 235 / 16, no colour (U = V = 128).
//! let yuyv = [235, 128, 16, 128];
//! let mut rgb = [0u8; 6];
//! yuyv_to_rgb(&yuyv, 2, 1, 4, &mut rgb, 6)?;
//! assert_eq!(rgb, [255, 255, 255, 0, 0, 0]);
//! assert_eq!(yuv_to_rgb(81, 90, 240), [255, 0, 0]); // BT.601 red
//! # Ok::<(), sge_hal::camera::convert::ConvertError>(())
//! ```

use thiserror::Error;

/// Why a frame could not be converted.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum ConvertError {
    /// The source buffer is shorter than the frame it should hold.
    #[error(
        "source frame of {got} bytes is too short: {needed} needed (wrong size or pixel format?)"
    )]
    SourceTooShort {
        /// Bytes the frame needs.
        needed: usize,
        /// Bytes given.
        got: usize,
    },
    /// The destination is shorter than `dst_stride × height` or its stride is
    /// less than `width × 3`.
    #[error("destination of {got} bytes (stride {stride}) cannot hold the frame: {needed} needed")]
    DestTooShort {
        /// Bytes needed.
        needed: usize,
        /// Bytes given.
        got: usize,
        /// The stride given.
        stride: usize,
    },
    /// The JPEG could not be decoded.
    #[error("MJPEG frame could not be decoded: {0}")]
    Jpeg(String),
    /// The JPEG's size is not the negotiated one.
    #[error("MJPEG frame is {got_w}×{got_h}, the device was set to {width}×{height}")]
    SizeMismatch {
        /// Expected width.
        width: u32,
        /// Expected height.
        height: u32,
        /// The JPEG's width.
        got_w: u32,
        /// The JPEG's height.
        got_h: u32,
    },
}

fn clamp(v: i32) -> u8 {
    v.clamp(0, 255) as u8
}

/// One pixel from Y, U (Cb), V (Cr), BT.601 limited range.
pub fn yuv_to_rgb(y: u8, u: u8, v: u8) -> [u8; 3] {
    let c = 298 * (i32::from(y) - 16);
    let d = i32::from(u) - 128;
    let e = i32::from(v) - 128;
    [
        clamp((c + 409 * e + 128) >> 8),
        clamp((c - 100 * d - 208 * e + 128) >> 8),
        clamp((c + 516 * d + 128) >> 8),
    ]
}

fn check_dst(dst: &[u8], width: u32, height: u32, dst_stride: usize) -> Result<(), ConvertError> {
    let row = width as usize * 3;
    let needed = dst_stride.saturating_mul(height as usize);
    if dst_stride < row || dst.len() < needed {
        return Err(ConvertError::DestTooShort {
            needed: needed.max(row * height as usize),
            got: dst.len(),
            stride: dst_stride,
        });
    }
    Ok(())
}

/// Converts a YUYV frame (`src_stride` bytes per row, at least
/// `⌈width/2⌉ × 4`) into RGB8 rows of `dst_stride` bytes. An odd last
/// pixel takes the first luma of its pair. No allocation.
///
/// # Errors
/// [`ConvertError::SourceTooShort`], [`ConvertError::DestTooShort`].
pub fn yuyv_to_rgb(
    src: &[u8],
    width: u32,
    height: u32,
    src_stride: usize,
    dst: &mut [u8],
    dst_stride: usize,
) -> Result<(), ConvertError> {
    let (w, h) = (width as usize, height as usize);
    let src_row = w.div_ceil(2) * 4;
    let needed = if h == 0 {
        0
    } else {
        src_stride.max(src_row) * (h - 1) + src_row
    };
    if src_stride < src_row || src.len() < needed {
        return Err(ConvertError::SourceTooShort {
            needed,
            got: src.len(),
        });
    }
    check_dst(dst, width, height, dst_stride)?;
    for row in 0..h {
        let s = &src[row * src_stride..row * src_stride + src_row];
        let d = &mut dst[row * dst_stride..row * dst_stride + w * 3];
        for (pair, q) in s.chunks_exact(4).enumerate() {
            let (y0, u, y1, v) = (q[0], q[1], q[2], q[3]);
            let x = pair * 2;
            d[x * 3..x * 3 + 3].copy_from_slice(&yuv_to_rgb(y0, u, v));
            if x + 1 < w {
                d[x * 3 + 3..x * 3 + 6].copy_from_slice(&yuv_to_rgb(y1, u, v));
            }
        }
    }
    Ok(())
}

/// The standard Huffman tables (ITU-T T.81 Annex K.3) as one DHT segment,
/// for MJPEG frames that leave them out (as UVC webcams do).
const STANDARD_DHT: &[u8] = &[
    0xFF, 0xC4, 0x01, 0xA2, // DHT, length 418
    0x00, // DC, luminance
    0, 1, 5, 1, 1, 1, 1, 1, 1, 0, 0, 0, 0, 0, 0, 0, //
    0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11,   //
    0x10, // AC, luminance
    0, 2, 1, 3, 3, 2, 4, 3, 5, 5, 4, 4, 0, 0, 1, 0x7d, //
    0x01, 0x02, 0x03, 0x00, 0x04, 0x11, 0x05, 0x12, 0x21, 0x31, 0x41, 0x06, 0x13, 0x51, 0x61, 0x07,
    0x22, 0x71, 0x14, 0x32, 0x81, 0x91, 0xa1, 0x08, 0x23, 0x42, 0xb1, 0xc1, 0x15, 0x52, 0xd1, 0xf0,
    0x24, 0x33, 0x62, 0x72, 0x82, 0x09, 0x0a, 0x16, 0x17, 0x18, 0x19, 0x1a, 0x25, 0x26, 0x27, 0x28,
    0x29, 0x2a, 0x34, 0x35, 0x36, 0x37, 0x38, 0x39, 0x3a, 0x43, 0x44, 0x45, 0x46, 0x47, 0x48, 0x49,
    0x4a, 0x53, 0x54, 0x55, 0x56, 0x57, 0x58, 0x59, 0x5a, 0x63, 0x64, 0x65, 0x66, 0x67, 0x68, 0x69,
    0x6a, 0x73, 0x74, 0x75, 0x76, 0x77, 0x78, 0x79, 0x7a, 0x83, 0x84, 0x85, 0x86, 0x87, 0x88, 0x89,
    0x8a, 0x92, 0x93, 0x94, 0x95, 0x96, 0x97, 0x98, 0x99, 0x9a, 0xa2, 0xa3, 0xa4, 0xa5, 0xa6, 0xa7,
    0xa8, 0xa9, 0xaa, 0xb2, 0xb3, 0xb4, 0xb5, 0xb6, 0xb7, 0xb8, 0xb9, 0xba, 0xc2, 0xc3, 0xc4, 0xc5,
    0xc6, 0xc7, 0xc8, 0xc9, 0xca, 0xd2, 0xd3, 0xd4, 0xd5, 0xd6, 0xd7, 0xd8, 0xd9, 0xda, 0xe1, 0xe2,
    0xe3, 0xe4, 0xe5, 0xe6, 0xe7, 0xe8, 0xe9, 0xea, 0xf1, 0xf2, 0xf3, 0xf4, 0xf5, 0xf6, 0xf7, 0xf8,
    0xf9, 0xfa, //
    0x01, // DC, chrominance
    0, 3, 1, 1, 1, 1, 1, 1, 1, 1, 1, 0, 0, 0, 0, 0, //
    0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11,   //
    0x11, // AC, chrominance
    0, 2, 1, 2, 4, 4, 3, 4, 7, 5, 4, 4, 0, 1, 2, 0x77, //
    0x00, 0x01, 0x02, 0x03, 0x11, 0x04, 0x05, 0x21, 0x31, 0x06, 0x12, 0x41, 0x51, 0x07, 0x61, 0x71,
    0x13, 0x22, 0x32, 0x81, 0x08, 0x14, 0x42, 0x91, 0xa1, 0xb1, 0xc1, 0x09, 0x23, 0x33, 0x52, 0xf0,
    0x15, 0x62, 0x72, 0xd1, 0x0a, 0x16, 0x24, 0x34, 0xe1, 0x25, 0xf1, 0x17, 0x18, 0x19, 0x1a, 0x26,
    0x27, 0x28, 0x29, 0x2a, 0x35, 0x36, 0x37, 0x38, 0x39, 0x3a, 0x43, 0x44, 0x45, 0x46, 0x47, 0x48,
    0x49, 0x4a, 0x53, 0x54, 0x55, 0x56, 0x57, 0x58, 0x59, 0x5a, 0x63, 0x64, 0x65, 0x66, 0x67, 0x68,
    0x69, 0x6a, 0x73, 0x74, 0x75, 0x76, 0x77, 0x78, 0x79, 0x7a, 0x82, 0x83, 0x84, 0x85, 0x86, 0x87,
    0x88, 0x89, 0x8a, 0x92, 0x93, 0x94, 0x95, 0x96, 0x97, 0x98, 0x99, 0x9a, 0xa2, 0xa3, 0xa4, 0xa5,
    0xa6, 0xa7, 0xa8, 0xa9, 0xaa, 0xb2, 0xb3, 0xb4, 0xb5, 0xb6, 0xb7, 0xb8, 0xb9, 0xba, 0xc2, 0xc3,
    0xc4, 0xc5, 0xc6, 0xc7, 0xc8, 0xc9, 0xca, 0xd2, 0xd3, 0xd4, 0xd5, 0xd6, 0xd7, 0xd8, 0xd9, 0xda,
    0xe2, 0xe3, 0xe4, 0xe5, 0xe6, 0xe7, 0xe8, 0xe9, 0xea, 0xf2, 0xf3, 0xf4, 0xf5, 0xf6, 0xf7, 0xf8,
    0xf9, 0xfa,
];

/// The offset of the start-of-scan marker if the JPEG has no DHT segment
/// before it (so the standard tables must be inserted there).
fn sos_without_dht(jpeg: &[u8]) -> Option<usize> {
    if jpeg.get(..2) != Some(&[0xFF, 0xD8]) {
        return None;
    }
    let mut i = 2;
    while let Some(&[0xFF, marker, hi, lo]) = jpeg.get(i..i + 4) {
        match marker {
            0xC4 => return None,
            0xDA => return Some(i),
            _ => i += 2 + usize::from(u16::from_be_bytes([hi, lo])),
        }
    }
    None
}

/// Buffers [`mjpeg_to_rgb`] reuses from frame to frame (they grow once).
#[derive(Debug, Default, Clone)]
pub struct MjpegScratch {
    /// Decoded rows when the destination stride is wider than `width × 3`.
    pub rows: Vec<u8>,
    /// The frame with the standard Huffman tables inserted, when it has none.
    pub jpeg: Vec<u8>,
}

/// Decodes one MJPEG frame into RGB8 rows of `dst_stride` bytes. With
/// `dst_stride == width × 3` the decoder writes straight into `dst`; a
/// wider stride decodes into `scratch.rows` and copies the rows. A frame
/// without Huffman tables gets the standard ones (copied with them into
/// `scratch.jpeg`).
///
/// # Errors
/// [`ConvertError::Jpeg`], [`ConvertError::SizeMismatch`],
/// [`ConvertError::DestTooShort`].
pub fn mjpeg_to_rgb(
    src: &[u8],
    width: u32,
    height: u32,
    dst: &mut [u8],
    dst_stride: usize,
    scratch: &mut MjpegScratch,
) -> Result<(), ConvertError> {
    use zune_jpeg::zune_core::colorspace::ColorSpace;
    use zune_jpeg::zune_core::options::DecoderOptions;

    check_dst(dst, width, height, dst_stride)?;
    let src = match sos_without_dht(src) {
        Some(sos) => {
            scratch.jpeg.clear();
            scratch.jpeg.extend_from_slice(&src[..sos]);
            scratch.jpeg.extend_from_slice(STANDARD_DHT);
            scratch.jpeg.extend_from_slice(&src[sos..]);
            &scratch.jpeg[..]
        }
        None => src,
    };
    let options = DecoderOptions::default().jpeg_set_out_colorspace(ColorSpace::RGB);
    let mut decoder = zune_jpeg::JpegDecoder::new_with_options(src, options);
    decoder
        .decode_headers()
        .map_err(|e| ConvertError::Jpeg(format!("{e:?}")))?;
    let (got_w, got_h) = decoder
        .dimensions()
        .map(|(w, h)| (w as u32, h as u32))
        .unwrap_or((0, 0));
    if (got_w, got_h) != (width, height) {
        return Err(ConvertError::SizeMismatch {
            width,
            height,
            got_w,
            got_h,
        });
    }
    let row = width as usize * 3;
    let len = row * height as usize;
    if dst_stride == row {
        decoder
            .decode_into(&mut dst[..len])
            .map_err(|e| ConvertError::Jpeg(format!("{e:?}")))?;
    } else {
        scratch.rows.resize(len, 0);
        decoder
            .decode_into(&mut scratch.rows)
            .map_err(|e| ConvertError::Jpeg(format!("{e:?}")))?;
        for (r, s) in scratch.rows.chunks_exact(row).enumerate() {
            dst[r * dst_stride..r * dst_stride + row].copy_from_slice(s);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// RGB → YUV (BT.601 limited range), the inverse used to build test frames.
    fn rgb_to_yuv([r, g, b]: [u8; 3]) -> (u8, u8, u8) {
        let (r, g, b) = (f64::from(r), f64::from(g), f64::from(b));
        let y = 16.0 + (65.481 * r + 128.553 * g + 24.966 * b) / 255.0;
        let u = 128.0 + (-37.797 * r - 74.203 * g + 112.0 * b) / 255.0;
        let v = 128.0 + (112.0 * r - 93.786 * g - 18.214 * b) / 255.0;
        (y.round() as u8, u.round() as u8, v.round() as u8)
    }

    #[test]
    fn yuyv_primaries_and_greys_convert_within_two_levels() {
        for rgb in [
            [255, 0, 0],
            [0, 255, 0],
            [0, 0, 255],
            [255, 255, 0],
            [128, 128, 128],
            [0, 0, 0],
            [255, 255, 255],
            [40, 200, 90],
        ] {
            let (y, u, v) = rgb_to_yuv(rgb);
            let got = yuv_to_rgb(y, u, v);
            for c in 0..3 {
                assert!(
                    (i32::from(got[c]) - i32::from(rgb[c])).abs() <= 2,
                    "{rgb:?} -> {y},{u},{v} -> {got:?}"
                );
            }
        }
    }

    #[test]
    fn yuyv_frame_with_padding_and_odd_width() {
        // 3×2 frame: rows of 2 pairs (8 bytes) + 4 bytes of padding.
        let (w, h, stride) = (3u32, 2u32, 12usize);
        let mut src = vec![0xEEu8; stride * 2];
        for row in 0..2 {
            let s = &mut src[row * stride..];
            s[..8].copy_from_slice(&[235, 128, 16, 128, 81, 90, 81, 240]);
        }
        let mut dst = vec![7u8; 10 * 2]; // stride 10 ≥ 9
        yuyv_to_rgb(&src, w, h, stride, &mut dst, 10).unwrap();
        for row in 0..2 {
            let d = &dst[row * 10..row * 10 + 9];
            assert_eq!(&d[..3], &[255, 255, 255]);
            assert_eq!(&d[3..6], &[0, 0, 0]);
            assert_eq!(yuv_to_rgb(81, 90, 240), [d[6], d[7], d[8]]);
            assert_eq!(dst[row * 10 + 9], 7, "padding untouched");
        }
        assert!(matches!(
            yuyv_to_rgb(&src[..10], w, h, stride, &mut dst, 10),
            Err(ConvertError::SourceTooShort { .. })
        ));
        assert!(matches!(
            yuyv_to_rgb(&src, w, h, stride, &mut dst[..5], 10),
            Err(ConvertError::DestTooShort { .. })
        ));
        assert!(matches!(
            yuyv_to_rgb(&src, w, h, 4, &mut dst, 10),
            Err(ConvertError::SourceTooShort { .. })
        ));
    }

    /// A synthetic frame: the simulator's box scene with a red LED.
    fn scene(w: u32, h: u32) -> Vec<u8> {
        use crate::camera::{render_scene, BoxScene, LedColour};
        let mut rgb = vec![0u8; (w * h * 3) as usize];
        render_scene(&BoxScene::for_size(w, h), Some(LedColour::Red), &mut rgb).unwrap();
        rgb
    }

    fn encode_jpeg(rgb: &[u8], w: u32, h: u32) -> Vec<u8> {
        let mut out = Vec::new();
        jpeg_encoder::Encoder::new(&mut out, 95)
            .encode(rgb, w as u16, h as u16, jpeg_encoder::ColorType::Rgb)
            .unwrap();
        out
    }

    #[test]
    fn mjpeg_decodes_into_the_destination_and_the_led_is_found() {
        use crate::camera::{BoxScene, LedColour, LedDetector, LedDetectorConfig};
        let (w, h) = (320u32, 240u32);
        let rgb = scene(w, h);
        let jpeg = encode_jpeg(&rgb, w, h);
        let mut dst = vec![0u8; rgb.len()];
        let mut scratch = MjpegScratch::default();
        mjpeg_to_rgb(&jpeg, w, h, &mut dst, w as usize * 3, &mut scratch).unwrap();
        assert!(
            scratch.rows.is_empty() && scratch.jpeg.is_empty(),
            "decoded in place"
        );
        let mean_err: f64 = rgb
            .iter()
            .zip(&dst)
            .map(|(a, b)| (f64::from(*a) - f64::from(*b)).abs())
            .sum::<f64>()
            / rgb.len() as f64;
        assert!(mean_err < 4.0, "mean error {mean_err}");
        let det = LedDetector::new(LedDetectorConfig::for_region(
            BoxScene::for_size(w, h).led_region(),
        ))
        .unwrap();
        let led = det.detect(&dst, w, h, w as usize * 3).unwrap().unwrap();
        assert_eq!(led.colour, LedColour::Red);
        assert!(led.confidence > 0.6, "{led:?}");
        // A wider stride goes through the scratch buffer.
        let stride = w as usize * 3 + 8;
        let mut wide = vec![0u8; stride * h as usize];
        mjpeg_to_rgb(&jpeg, w, h, &mut wide, stride, &mut scratch).unwrap();
        assert_eq!(
            &wide[stride..stride + 30],
            &dst[w as usize * 3..w as usize * 3 + 30]
        );
    }

    /// Removes every DHT (Huffman table) segment, as many UVC webcams send MJPEG.
    fn strip_huffman_tables(jpeg: &[u8]) -> Vec<u8> {
        let mut out = jpeg[..2].to_vec();
        let mut i = 2;
        while i + 4 <= jpeg.len() && jpeg[i] == 0xFF {
            let marker = jpeg[i + 1];
            let len = usize::from(u16::from_be_bytes([jpeg[i + 2], jpeg[i + 3]]));
            if marker == 0xDA {
                out.extend_from_slice(&jpeg[i..]); // start of scan: the rest as is
                return out;
            }
            if marker != 0xC4 {
                out.extend_from_slice(&jpeg[i..i + 2 + len]);
            }
            i += 2 + len;
        }
        out
    }

    #[test]
    fn mjpeg_without_huffman_tables_uses_the_standard_ones() {
        let (w, h) = (64u32, 48u32);
        let rgb = scene(w, h);
        let jpeg = encode_jpeg(&rgb, w, h);
        let bare = strip_huffman_tables(&jpeg);
        assert!(bare.len() < jpeg.len(), "DHT removed");
        let mut a = vec![0u8; rgb.len()];
        let mut b = vec![0u8; rgb.len()];
        let mut scratch = MjpegScratch::default();
        mjpeg_to_rgb(&jpeg, w, h, &mut a, w as usize * 3, &mut scratch).unwrap();
        mjpeg_to_rgb(&bare, w, h, &mut b, w as usize * 3, &mut scratch).unwrap();
        assert_eq!(a, b);
    }

    #[test]
    fn bad_mjpeg_is_an_error_not_a_panic() {
        let (w, h) = (32u32, 16u32);
        let jpeg = encode_jpeg(&scene(w, h), w, h);
        let mut dst = vec![0u8; (w * h * 3) as usize];
        let mut scratch = MjpegScratch::default();
        assert!(matches!(
            mjpeg_to_rgb(
                &jpeg,
                64,
                16,
                &mut vec![0u8; 64 * 16 * 3],
                64 * 3,
                &mut scratch
            ),
            Err(ConvertError::SizeMismatch { got_w: 32, .. })
        ));
        assert!(matches!(
            mjpeg_to_rgb(b"not a jpeg", w, h, &mut dst, w as usize * 3, &mut scratch),
            Err(ConvertError::Jpeg(_))
        ));
        for cut in [2, 20, jpeg.len() / 2] {
            let _ = mjpeg_to_rgb(&jpeg[..cut], w, h, &mut dst, w as usize * 3, &mut scratch);
        }
    }
}
