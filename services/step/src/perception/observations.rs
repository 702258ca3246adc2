//! The latest observation of each source (mocap, camera detections, the
//! sound level), copied out of shared memory with its arrival and birth
//! times, and which of them are fresh enough to use.

use sge_types::{CameraDetections, MocapFrame, SoundLevel};

/// The latest observation of each source, copied out of shared memory (no
/// heap allocation), with arrival and birth times.
#[derive(Debug, Clone, Default)]
pub struct Observations {
    pub(super) mocap: Option<Stamped<MocapFrame>>,
    pub(super) detections: Option<Stamped<CameraDetections>>,
    pub(super) sound: Option<Stamped<SoundLevel>>,
}

#[derive(Debug, Clone)]
pub(super) struct Stamped<T> {
    value: T,
    arrived_ns: u64,
    born_ns: u64,
}

fn store<T: Copy>(slot: &mut Option<Stamped<T>>, value: &T, arrived_ns: u64, born_ns: u64) {
    match slot {
        Some(s) => {
            s.value = *value;
            s.arrived_ns = arrived_ns;
            s.born_ns = born_ns;
        }
        None => {
            *slot = Some(Stamped {
                value: *value,
                arrived_ns,
                born_ns,
            })
        }
    }
}

impl Observations {
    /// Keeps `frame` as the latest mocap frame.
    pub fn set_mocap(&mut self, frame: &MocapFrame, arrived_ns: u64, born_ns: u64) {
        store(&mut self.mocap, frame, arrived_ns, born_ns);
    }

    /// Keeps `detections` as the latest camera detections.
    pub fn set_detections(&mut self, d: &CameraDetections, arrived_ns: u64, born_ns: u64) {
        store(&mut self.detections, d, arrived_ns, born_ns);
    }

    /// Keeps `sound` as the latest sound level.
    pub fn set_sound(&mut self, sound: &SoundLevel, arrived_ns: u64, born_ns: u64) {
        store(&mut self.sound, sound, arrived_ns, born_ns);
    }

    /// The newest `born_at_ns` of the observations held.
    pub fn newest_born_ns(&self) -> u64 {
        let m = self.mocap.as_ref().map_or(0, |s| s.born_ns);
        let d = self.detections.as_ref().map_or(0, |s| s.born_ns);
        let s = self.sound.as_ref().map_or(0, |s| s.born_ns);
        m.max(d).max(s)
    }
}

pub(super) fn fresh<T>(s: &Option<Stamped<T>>, now_ns: u64, hold_ns: u64) -> Option<&T> {
    s.as_ref()
        .filter(|s| now_ns.saturating_sub(s.arrived_ns) <= hold_ns)
        .map(|s| &s.value)
}
