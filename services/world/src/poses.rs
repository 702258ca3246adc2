//! What the simulated Vicon sees: one rigid body per moving part of the box,
//! its pose a function of the box state (documented in docs/runtime.md,
//! "World emissions").
//!
//! # Examples
//!
//! ```
//! use sge_hal::puzzle_box::BoxSpec;
//! use sge_world::poses::{body_models, body_pose};
//!
//! let spec = BoxSpec::paper();
//! let bodies = body_models(&spec);
//! let names: Vec<_> = bodies.iter().map(|b| b.name.as_str()).collect();
//! assert_eq!(names, ["button", "lid", "slider", "switch"]);
//!
//! // The slider starts right: its knob is 30 mm right of its home.
//! let slider = &bodies[2];
//! let (t, r) = body_pose(&spec, slider, &spec.initial_state(), false);
//! assert_eq!(t, [30.0, 0.0, 30.0]);
//! assert_eq!(r, [0.0; 3]);
//! ```
//!
//! **Rules** (generic over box files; the paper box's result is stated in
//! docs/runtime.md):
//!
//! - A *moving part* is an object that some action acts on, or whose state
//!   percept reports a variable with the value `open`. Bodies come in the
//!   box's object order (sorted by name), named exactly as the objects.
//! - Home pose: the object's `location_mm` (box frame), no rotation.
//! - For each state percept of the object, the variable's current value
//!   moves the body: `left` → x −30 mm, `right` → x +30 mm; `open` →
//!   rotation X +1.2 rad; `closed` / `shut` → no change; any other value of
//!   index *i* in the variable's list → rotation Z + 0.5·*i* rad.
//! - An object without state percepts (the button) is *pressed* while an
//!   action on it executes: z −10 mm.

use sge_hal::puzzle_box::{BoxSpec, BoxState, PerceptSource};

/// Knob offset of a left/right part, mm.
pub const KNOB_OFFSET_MM: f64 = 30.0;
/// Rotation about X of an open lid or drawer, rad.
pub const OPEN_ROTATION_RAD: f64 = 1.2;
/// Depth of a pressed button, mm.
pub const PRESS_DEPTH_MM: f64 = 10.0;
/// Rotation about Z per value index of other variables, rad.
pub const OTHER_VALUE_ROTATION_RAD: f64 = 0.5;

/// One tracked rigid body.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyModel {
    /// The object's name (the Vicon object name).
    pub name: String,
    /// The object's index in [`BoxSpec::objects`].
    pub object: usize,
    /// Home position, mm.
    pub home_mm: [f64; 3],
    /// The variables its state percepts report.
    pub variables: Vec<usize>,
}

impl BodyModel {
    /// `true` for a part without state (moves only while pressed).
    pub fn is_pressable(&self) -> bool {
        self.variables.is_empty()
    }
}

/// The moving parts of `spec` (see the module docs).
pub fn body_models(spec: &BoxSpec) -> Vec<BodyModel> {
    spec.objects()
        .iter()
        .enumerate()
        .filter_map(|(i, o)| {
            let variables: Vec<usize> = o
                .percepts
                .iter()
                .filter_map(|p| match p.source {
                    PerceptSource::Variable(v) => Some(v),
                    PerceptSource::Constant(_) => None,
                })
                .collect();
            let acted_on = spec.actions().iter().any(|a| a.object == o.name);
            let opens = variables
                .iter()
                .any(|&v| spec.variables()[v].values.iter().any(|x| x == "open"));
            (acted_on || opens).then(|| BodyModel {
                name: o.name.clone(),
                object: i,
                home_mm: o.location_mm,
                variables,
            })
        })
        .collect()
}

/// The pose of `body` in `state`: (translation mm, Euler XYZ rad).
/// `pressed` = an action on this body is executing.
pub fn body_pose(
    spec: &BoxSpec,
    body: &BodyModel,
    state: &BoxState,
    pressed: bool,
) -> ([f64; 3], [f64; 3]) {
    let mut t = body.home_mm;
    let mut r = [0.0f64; 3];
    for &v in &body.variables {
        let Some(index) = state.get(v) else { continue };
        match spec.value_at(state, v) {
            Some("left") => t[0] -= KNOB_OFFSET_MM,
            Some("right") => t[0] += KNOB_OFFSET_MM,
            Some("open") => r[0] += OPEN_ROTATION_RAD,
            Some("closed") | Some("shut") | None => {}
            Some(_) => r[2] += OTHER_VALUE_ROTATION_RAD * f64::from(index),
        }
    }
    if pressed && body.is_pressable() {
        t[2] -= PRESS_DEPTH_MM;
    }
    (t, r)
}
