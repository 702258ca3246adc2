//! The PocketSphinx calls the `pocketsphinx` crate does not wrap correctly
//! for the linked library. Debian ships PocketSphinx 5prealpha, whose
//! `ps_seg_iter` takes only the decoder (the crate's bindings declare the
//! 0.8 signature), and the crate's `SegIter` reads each segment after
//! advancing, i.e. after the last one was freed (a crash).
//!
//! The only unsafe code of `sge-hal` (feature `sphinx`).
#![allow(unsafe_code)]

use std::ffi::{c_char, c_int, c_void, CStr};

use pocketsphinx::PsDecoder;

use super::segments::Segment;

/// The C declarations.
mod sys {
    use std::ffi::{c_char, c_int, c_void};
    extern "C" {
        pub fn ps_seg_iter(ps: *mut c_void) -> *mut c_void;
        pub fn ps_seg_next(seg: *mut c_void) -> *mut c_void;
        pub fn ps_seg_word(seg: *mut c_void) -> *const c_char;
        pub fn ps_seg_frames(seg: *mut c_void, sf: *mut c_int, ef: *mut c_int);
        pub fn ps_seg_prob(
            seg: *mut c_void,
            ascr: *mut i32,
            lscr: *mut i32,
            lback: *mut i32,
        ) -> i32;
    }
}

// `PsDecoder` is a struct of one field, the `ps_decoder_t` pointer.
const _: () = assert!(std::mem::size_of::<PsDecoder>() == std::mem::size_of::<*mut c_void>());

/// The C decoder behind `d`.
fn raw_decoder(d: &PsDecoder) -> *mut c_void {
    // SAFETY: `PsDecoder`'s only field is the decoder pointer (the size is
    // asserted above); reading it copies the pointer, ownership stays in `d`.
    unsafe { std::ptr::read((d as *const PsDecoder).cast::<*mut c_void>()) }
}

/// The current search's best path after an utterance, word by word.
pub(super) fn best_path(d: &PsDecoder) -> Vec<Segment> {
    let raw = raw_decoder(d);
    let mut out = Vec::new();
    // SAFETY: `raw` is the live decoder, borrowed for the whole walk; the
    // iterator is walked to its end, where `ps_seg_next` frees it and
    // returns null; each word is copied out before advancing.
    unsafe {
        let mut seg = sys::ps_seg_iter(raw);
        while !seg.is_null() {
            let w: *const c_char = sys::ps_seg_word(seg);
            let word = if w.is_null() {
                String::new()
            } else {
                CStr::from_ptr(w).to_string_lossy().into_owned()
            };
            let (mut start, mut end): (c_int, c_int) = (0, 0);
            sys::ps_seg_frames(seg, &mut start, &mut end);
            let (mut ascr, mut lscr, mut lback) = (0i32, 0i32, 0i32);
            sys::ps_seg_prob(seg, &mut ascr, &mut lscr, &mut lback);
            out.push(Segment {
                word,
                start,
                end,
                ascr,
            });
            seg = sys::ps_seg_next(seg);
        }
    }
    out
}
