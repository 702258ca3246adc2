//! Synthetic frames of the puzzle box: a table, the box body, and the LED as
//! a coloured disc inside a configured square region.

use thiserror::Error;

use super::types::{LedColour, Region};
use super::BYTES_PER_PIXEL;

/// Why a frame could not be rendered.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum RenderError {
    /// The output buffer is shorter than `width × height × 3`.
    #[error("frame buffer of {got} bytes is too small for the scene: {needed} needed")]
    BufferTooSmall {
        /// Bytes needed.
        needed: usize,
        /// Bytes given.
        got: usize,
    },
}

/// Table and box body colour: dark and unsaturated, so that no LED colour
/// threshold matches them.
const TABLE: [u8; 3] = [52, 56, 60];
const BODY: [u8; 3] = [112, 106, 100];
/// The panel around the LED, and the LED when off.
const PANEL: [u8; 3] = [38, 38, 40];
const LED_OFF: [u8; 3] = [60, 60, 58];

/// Where things are in a synthetic frame.
///
/// **Layout** ([`BoxScene::for_size`]): the box body covers the middle of
/// the frame (x from 15 % to 85 % of the width, y from 30 % to 90 % of the
/// height); the LED region is a square of side `max(4, min(w, h) / 6)`
/// pixels centred at (70 % w, 45 % h), filled with the dark panel colour,
/// and the LED is the disc inscribed in it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct BoxScene {
    /// Frame width in pixels.
    pub width: u32,
    /// Frame height in pixels.
    pub height: u32,
    /// The box body.
    pub body: Region,
    /// The LED region (the disc is inscribed in it).
    pub led: Region,
}

impl BoxScene {
    /// The default layout for a frame of `width × height` pixels.
    pub fn for_size(width: u32, height: u32) -> Self {
        let side = (width.min(height) / 6).max(4).min(width).min(height);
        let cx = width as u64 * 70 / 100;
        let cy = height as u64 * 45 / 100;
        let x = (cx.saturating_sub(u64::from(side) / 2) as u32).min(width - side.min(width));
        let y = (cy.saturating_sub(u64::from(side) / 2) as u32).min(height - side.min(height));
        let bx = (width as u64 * 15 / 100) as u32;
        let by = (height as u64 * 30 / 100) as u32;
        Self {
            width,
            height,
            body: Region {
                x: bx,
                y: by,
                w: (width as u64 * 70 / 100) as u32,
                h: (height as u64 * 60 / 100) as u32,
            },
            led: Region {
                x,
                y,
                w: side,
                h: side,
            },
        }
    }

    /// The LED region (configure the detector with it).
    pub fn led_region(&self) -> Region {
        self.led
    }

    /// Bytes of one frame.
    pub fn frame_len(&self) -> usize {
        self.width as usize * self.height as usize * BYTES_PER_PIXEL
    }

    /// The colour of pixel (x, y) with the LED showing `light`.
    pub fn pixel(&self, x: u32, y: u32, light: Option<LedColour>) -> [u8; 3] {
        if self.led.contains(x, y) {
            // Disc inscribed in the region, tested at pixel centres (×2 to
            // stay in integers).
            let dx = 2 * i64::from(x - self.led.x) + 1 - i64::from(self.led.w);
            let dy = 2 * i64::from(y - self.led.y) + 1 - i64::from(self.led.h);
            let r = i64::from(self.led.w.min(self.led.h));
            if dx * dx + dy * dy <= r * r {
                return light.map_or(LED_OFF, LedColour::rgb);
            }
            return PANEL;
        }
        if self.body.contains(x, y) {
            BODY
        } else {
            TABLE
        }
    }
}

/// Renders one RGB8 frame of the puzzle box with the default layout
/// ([`BoxScene::for_size`]) into `out` (`width × height × 3` bytes at least;
/// bytes after the frame are left alone). `None` draws the LED off.
///
/// # Errors
/// [`RenderError::BufferTooSmall`].
pub fn render_box_frame(
    width: u32,
    height: u32,
    light_colour: Option<LedColour>,
    out: &mut [u8],
) -> Result<(), RenderError> {
    render_scene(&BoxScene::for_size(width, height), light_colour, out)
}

/// Renders `scene` into `out` (see [`render_box_frame`]). Row by row: the
/// rows above and below the LED region are filled by runs, so rendering
/// costs about one write per byte.
///
/// # Errors
/// [`RenderError::BufferTooSmall`].
pub fn render_scene(
    scene: &BoxScene,
    light: Option<LedColour>,
    out: &mut [u8],
) -> Result<(), RenderError> {
    let needed = scene.frame_len();
    let got = out.len();
    let Some(out) = out.get_mut(..needed) else {
        return Err(RenderError::BufferTooSmall { needed, got });
    };
    let stride = scene.width as usize * BYTES_PER_PIXEL;
    if stride == 0 {
        return Ok(());
    }
    for (y, row) in out.chunks_exact_mut(stride).enumerate() {
        let y = y as u32;
        let in_led_rows = y >= scene.led.y && y - scene.led.y < scene.led.h;
        let in_body_rows = y >= scene.body.y && y - scene.body.y < scene.body.h;
        if !in_led_rows {
            let (b0, b1) = if in_body_rows {
                (
                    scene.body.x.min(scene.width),
                    scene.body.x.saturating_add(scene.body.w).min(scene.width),
                )
            } else {
                (0, 0)
            };
            for (x, px) in row.chunks_exact_mut(BYTES_PER_PIXEL).enumerate() {
                let x = x as u32;
                px.copy_from_slice(if x >= b0 && x < b1 { &BODY } else { &TABLE });
            }
        } else {
            for (x, px) in row.chunks_exact_mut(BYTES_PER_PIXEL).enumerate() {
                px.copy_from_slice(&scene.pixel(x as u32, y, light));
            }
        }
    }
    Ok(())
}
