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
        pub fn ps_nbest(ps: *mut c_void) -> *mut c_void;
        pub fn ps_nbest_next(nbest: *mut c_void) -> *mut c_void;
        pub fn ps_nbest_hyp(nbest: *mut c_void, score: *mut i32) -> *const c_char;
        pub fn ps_nbest_seg(nbest: *mut c_void) -> *mut c_void;
        pub fn ps_nbest_free(nbest: *mut c_void);
        pub fn ps_get_logmath(ps: *mut c_void) -> *mut c_void;
        pub fn logmath_exp(lmath: *mut c_void, logb_p: c_int) -> f64;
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

/// Walks a segment iterator to its end (where `ps_seg_next` frees it),
/// copying each word out, with its posterior converted by `lmath`.
///
/// # Safety
/// `seg` is null or a live segment iterator of a live decoder whose log
/// math is `lmath`; the iterator is consumed.
unsafe fn walk(mut seg: *mut c_void, lmath: *mut c_void) -> Vec<Segment> {
    let mut out = Vec::new();
    // SAFETY: as the caller promises (above).
    unsafe {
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
            let post = sys::ps_seg_prob(seg, &mut ascr, &mut lscr, &mut lback);
            let posterior = if lmath.is_null() {
                1.0
            } else {
                sys::logmath_exp(lmath, post).clamp(0.0, 1.0)
            };
            out.push(Segment {
                word,
                start,
                end,
                ascr,
                posterior,
            });
            seg = sys::ps_seg_next(seg);
        }
    }
    out
}

/// The current search's best path after an utterance, word by word, with
/// each word's lattice posterior (`ps_seg_prob`; the decoder computes it
/// with `-bestpath yes`, its default).
pub(super) fn best_path(d: &PsDecoder) -> Vec<Segment> {
    let raw = raw_decoder(d);
    // SAFETY: `raw` is the live decoder, borrowed for the whole walk; the
    // log math is the decoder's own (valid while it lives); `walk` consumes
    // the iterator.
    unsafe {
        let lmath = sys::ps_get_logmath(raw);
        walk(sys::ps_seg_iter(raw), lmath)
    }
}

/// One hypothesis of an n-best list.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Alternative {
    /// Its words (PocketSphinx's hypothesis string).
    pub(super) words: String,
    /// Its path score.
    pub(super) score: i32,
    /// Its word segments.
    pub(super) path: Vec<Segment>,
}

/// Up to `n` hypotheses of the current search's lattice, best first
/// (PocketSphinx's A* over the lattice, `ps_nbest`). The same words may
/// come more than once (another segmentation).
pub(super) fn nbest(d: &PsDecoder, n: usize) -> Vec<Alternative> {
    let raw = raw_decoder(d);
    let mut out = Vec::new();
    // SAFETY: `raw` is the live decoder; the n-best iterator is advanced
    // until it returns null (freed by `ps_nbest_next`) or freed with
    // `ps_nbest_free` when we stop early; each hypothesis and segmentation
    // is copied out before advancing; a segment iterator is consumed by
    // `walk`.
    unsafe {
        let mut it = sys::ps_nbest(raw);
        while !it.is_null() {
            if out.len() >= n {
                sys::ps_nbest_free(it);
                break;
            }
            let mut score = 0i32;
            let h = sys::ps_nbest_hyp(it, &mut score);
            if !h.is_null() {
                let words = CStr::from_ptr(h).to_string_lossy().into_owned();
                let seg = sys::ps_nbest_seg(it);
                out.push(Alternative {
                    words,
                    score,
                    path: walk(seg, std::ptr::null_mut()),
                });
            }
            it = sys::ps_nbest_next(it);
        }
    }
    out
}
