//! The types both halves of the camera module use: the LED's colours
//! ([`LedColour`]) and a pixel rectangle ([`Region`]). The renderer
//! (`render`) and the detector (`detect`) both depend on this module and
//! not on each other.

/// The colours of the paper box's LED (SGE-SPEC R10.1), named as the box
/// file's `light` values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum LedColour {
    /// White.
    White,
    /// Red.
    Red,
    /// Yellow.
    Yellow,
    /// Green.
    Green,
    /// Blue.
    Blue,
}

impl LedColour {
    /// Every colour, in the box's cycle order.
    pub const ALL: [LedColour; 5] = [
        LedColour::White,
        LedColour::Red,
        LedColour::Yellow,
        LedColour::Green,
        LedColour::Blue,
    ];

    /// The lower-case name (`"blue"`), as in the box file and in
    /// `sge::Detection::class_value`.
    pub fn name(self) -> &'static str {
        match self {
            LedColour::White => "white",
            LedColour::Red => "red",
            LedColour::Yellow => "yellow",
            LedColour::Green => "green",
            LedColour::Blue => "blue",
        }
    }

    /// The colour named `name` (lower case), if it is one.
    pub fn from_name(name: &str) -> Option<LedColour> {
        Self::ALL.into_iter().find(|c| c.name() == name)
    }

    /// The RGB the renderer draws the lit LED with.
    pub fn rgb(self) -> [u8; 3] {
        match self {
            LedColour::White => [250, 250, 245],
            LedColour::Red => [230, 30, 30],
            LedColour::Yellow => [240, 220, 40],
            LedColour::Green => [40, 200, 60],
            LedColour::Blue => [40, 80, 230],
        }
    }

    /// Index in [`LedColour::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }
}

/// A rectangle of pixels: top-left `(x, y)`, `w × h`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Region {
    /// Left column.
    pub x: u32,
    /// Top row.
    pub y: u32,
    /// Width in pixels.
    pub w: u32,
    /// Height in pixels.
    pub h: u32,
}

impl Region {
    /// `true` if pixel `(px, py)` is inside.
    pub fn contains(&self, px: u32, py: u32) -> bool {
        px >= self.x && px - self.x < self.w && py >= self.y && py - self.y < self.h
    }

    /// Number of pixels.
    pub fn area(&self) -> u64 {
        u64::from(self.w) * u64::from(self.h)
    }

    /// `true` if the region lies inside a `width × height` frame.
    pub fn fits(&self, width: u32, height: u32) -> bool {
        u64::from(self.x) + u64::from(self.w) <= u64::from(width)
            && u64::from(self.y) + u64::from(self.h) <= u64::from(height)
    }

    /// `[x, y, w, h]`, as in `sge::Detection::bbox`.
    pub fn as_bbox(&self) -> [u32; 4] {
        [self.x, self.y, self.w, self.h]
    }
}
