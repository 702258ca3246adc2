//! # sge-rig
//!
//! The test rig of the runtime, for benchmarks and fault injection:
//!
//! - [`bench`]: `sge bench`, latency, memory and CPU of the runtime, each
//!   next to raw iceoryx2 measured in the same run;
//! - [`chaos`]: `sge chaos`, seeded faults injected into a running GUIDE
//!   graph, and the checks that nothing was lost;
//! - [`mock`]: `sge mock`, small publishers with one misbehaviour each.
//!
//! # Examples
//!
//! ```
//! use sge_rig::chaos::{parse_faults, FaultKind};
//! assert_eq!(parse_faults("kill,stop").unwrap(), [FaultKind::Kill, FaultKind::Stop]);
//! ```

// The benchmarks' processes are signalled and measured through libc; every
// use is marked `#[allow(unsafe_code)]`.
#![deny(unsafe_code)]

pub mod bench;
pub mod chaos;
pub mod error;
pub mod mock;
