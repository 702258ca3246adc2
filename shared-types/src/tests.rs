//! Layout tests: every field's offset, every type's size, alignment and type
//! name, no implicit padding, and `docs/topics.md` equal to all of it.
//!
//! The tables below are the documented layout. Each entry is checked against
//! `offset_of!`/`size_of` here, and against the field tables, size lines, enum
//! tables and topic summary of `docs/topics.md`.

use crate::services::TOPICS;
use crate::*;
use core::mem::offset_of;
use std::collections::BTreeMap;
use std::string::{String, ToString};
use std::vec::Vec;
use std::{format, vec};

/// The documented layout of one field.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Field {
    name: String,
    c_type: String,
    offset: usize,
    size: usize,
}

/// The documented layout of one type.
#[derive(Debug)]
struct Layout {
    type_name: &'static str,
    size: usize,
    align: usize,
    fields: Vec<Field>,
}

fn field_size<T, F>(_: fn(&T) -> &F) -> usize {
    size_of::<F>()
}

/// `layout!(T, size N, align A, { field: "C type" @ offset, ... })` checks
/// the type name, size, alignment and every listed offset, and returns the
/// layout for the padding and document checks.
macro_rules! layout {
    ($t:ty, size $size:literal, align $align:literal,
     { $($f:ident : $c:literal @ $off:literal),+ $(,)? }) => {{
        // SAFETY: reading the name has no preconditions.
        let type_name = unsafe { <$t as ZeroCopySend>::type_name() };
        assert_eq!(type_name, concat!("sge::", stringify!($t)));
        assert_eq!(size_of::<$t>(), $size, concat!("size_of ", stringify!($t)));
        assert_eq!(align_of::<$t>(), $align, concat!("align_of ", stringify!($t)));
        let fields = vec![$(
            {
                assert_eq!(
                    offset_of!($t, $f), $off,
                    concat!("offset_of ", stringify!($t), ".", stringify!($f))
                );
                Field {
                    name: stringify!($f).to_string(),
                    c_type: $c.to_string(),
                    offset: $off,
                    size: field_size(|x: &$t| &x.$f),
                }
            }
        ),+];
        Layout { type_name, size: $size, align: $align, fields }
    }};
}

/// Every documented layout: the three tables below, in order.
fn layouts() -> Vec<Layout> {
    let mut all = sample_and_sensor_layouts();
    all.extend(belief_motor_and_face_layouts());
    all.extend(learner_and_core_layouts());
    all
}

/// The sample header and the layouts of the sensor topics (mocap, speech, camera).
fn sample_and_sensor_layouts() -> Vec<Layout> {
    vec![
        layout!(SampleHeader, size 32, align 8, {
            sequence: "uint64_t" @ 0,
            born_at_ns: "uint64_t" @ 8,
            published_at_ns: "uint64_t" @ 16,
            source_id: "uint32_t" @ 24,
            run_id: "uint32_t" @ 28,
        }),
        layout!(MocapFrame, size 3592, align 8, {
            frame_number: "uint32_t" @ 0,
            body_count: "uint32_t" @ 4,
            bodies: "RigidBody[32]" @ 8,
        }),
        layout!(RigidBody, size 112, align 8, {
            name: "char[24]" @ 0,
            translation_mm: "double[3]" @ 24,
            rotation_quat: "double[4]" @ 48,
            euler_xyz_rad: "double[3]" @ 80,
            valid: "uint8_t" @ 104,
            _pad: "uint8_t[7]" @ 105,
        }),
        layout!(Utterance, size 264, align 8, {
            spoken_at_ns: "uint64_t" @ 0,
            confidence: "float" @ 8,
            act: "ScaffoldAct" @ 12,
            text: "char[128]" @ 136,
        }),
        layout!(ScaffoldAct, size 124, align 1, {
            kind: "uint8_t" @ 0,
            label_count: "uint8_t" @ 1,
            _pad: "uint8_t[2]" @ 2,
            action: "char[32]" @ 4,
            labels: "char[4][16]" @ 36,
            point_target: "char[24]" @ 100,
        }),
        layout!(CameraFrameHeader, size 56, align 8, {
            header: "SampleHeader" @ 0,
            width: "uint32_t" @ 32,
            height: "uint32_t" @ 36,
            stride: "uint32_t" @ 40,
            pixel_format: "uint32_t" @ 44,
            frame_number: "uint64_t" @ 48,
        }),
        layout!(CameraDetections, size 1040, align 8, {
            frame_number: "uint64_t" @ 0,
            count: "uint32_t" @ 8,
            _pad: "uint32_t" @ 12,
            detections: "Detection[16]" @ 16,
        }),
        layout!(Detection, size 64, align 4, {
            label: "char[16]" @ 0,
            class_value: "char[16]" @ 16,
            confidence: "float" @ 32,
            bbox: "uint32_t[4]" @ 36,
            position_mm: "float[3]" @ 52,
        }),
    ]
}

/// The layouts of the belief state, the motor command and status, and the face cue.
fn belief_motor_and_face_layouts() -> Vec<Layout> {
    vec![
        layout!(BeliefState, size 8464, align 8, {
            state_id: "uint64_t" @ 0,
            belief_count: "uint32_t" @ 8,
            _pad: "uint32_t" @ 12,
            beliefs: "BeliefSnapshot[16]" @ 16,
        }),
        layout!(BeliefSnapshot, size 528, align 4, {
            belief_id: "uint32_t" @ 0,
            percept_count: "uint32_t" @ 4,
            stale: "uint8_t" @ 8,
            _pad: "uint8_t[7]" @ 9,
            percepts: "PerceptValue[16]" @ 16,
        }),
        layout!(PerceptValue, size 32, align 1, {
            name: "char[16]" @ 0,
            value: "char[16]" @ 16,
        }),
        layout!(MotorCommand, size 88, align 8, {
            command_seq: "uint64_t" @ 0,
            issued_at_ns: "uint64_t" @ 8,
            deadline_ns: "uint64_t" @ 16,
            duration_ns: "uint64_t" @ 24,
            action: "char[32]" @ 32,
            target_object: "char[24]" @ 64,
        }),
        layout!(MotorStatus, size 64, align 8, {
            command_seq: "uint64_t" @ 0,
            started_at_ns: "uint64_t" @ 8,
            finished_at_ns: "uint64_t" @ 16,
            state: "uint8_t" @ 24,
            reject_reason: "uint8_t" @ 25,
            _pad: "uint8_t[2]" @ 26,
            command_run_id: "uint32_t" @ 28,
            action: "char[32]" @ 32,
        }),
        layout!(FaceCue, size 40, align 8, {
            emitted_at_ns: "uint64_t" @ 0,
            duration_ms: "uint32_t" @ 8,
            cue: "uint8_t" @ 12,
            _pad: "uint8_t[3]" @ 13,
            target_object: "char[24]" @ 16,
        }),
    ]
}

/// The layouts of the learner event, the heartbeat, sound, text and the core's step records.
fn learner_and_core_layouts() -> Vec<Layout> {
    vec![
        layout!(LearnerEvent, size 88, align 8, {
            at_ns: "uint64_t" @ 0,
            task_id: "uint32_t" @ 8,
            merged_from: "uint32_t[2]" @ 12,
            novelty: "float" @ 20,
            mastery: "float" @ 24,
            confidence: "float" @ 28,
            task_count: "uint32_t" @ 32,
            kind: "uint8_t" @ 36,
            behavior: "uint8_t" @ 37,
            success: "uint8_t" @ 38,
            _pad: "uint8_t" @ 39,
            label: "char[16]" @ 40,
            action: "char[32]" @ 56,
        }),
        layout!(Heartbeat, size 16, align 8, {
            at_ns: "uint64_t" @ 0,
            sequence: "uint64_t" @ 8,
        }),
        layout!(SoundLevel, size 16, align 8, {
            level_db: "float" @ 0,
            playing: "uint8_t" @ 4,
            _pad: "uint8_t[3]" @ 5,
            at_ns: "uint64_t" @ 8,
        }),
        layout!(TextLine, size 136, align 8, {
            text: "char[128]" @ 0,
            spoken_at_ns: "uint64_t" @ 128,
        }),
        layout!(ConsumedInput, size 24, align 8, {
            last_sequence: "uint64_t" @ 0,
            last_published_at_ns: "uint64_t" @ 8,
            count: "uint32_t" @ 16,
            _pad: "uint32_t" @ 20,
        }),
        layout!(CoreStep, size 184, align 8, {
            step: "uint64_t" @ 0,
            now_ns: "uint64_t" @ 8,
            start_ns: "uint64_t" @ 16,
            seed: "uint64_t" @ 24,
            config_digest: "uint64_t" @ 32,
            tasks_digest: "uint64_t" @ 40,
            inputs: "ConsumedInput[5]" @ 48,
            task_count: "uint32_t" @ 168,
            restored_tasks: "uint32_t" @ 172,
            send_failures: "uint8_t" @ 176,
            _pad: "uint8_t[7]" @ 177,
        }),
        layout!(TaskSummary, size 256, align 8, {
            step: "uint64_t" @ 0,
            digest: "uint64_t" @ 8,
            q_sum: "double" @ 16,
            q_max: "double" @ 24,
            created_at_s: "double" @ 32,
            task_id: "uint32_t" @ 40,
            attempts: "uint32_t" @ 44,
            successes: "uint32_t" @ 48,
            patterns: "uint32_t" @ 52,
            q_entries: "uint32_t" @ 56,
            label_count: "uint8_t" @ 60,
            removed: "uint8_t" @ 61,
            goal_truncated: "uint8_t" @ 62,
            _pad: "uint8_t" @ 63,
            labels: "char[4][16]" @ 64,
            goal: "char[128]" @ 128,
        }),
    ]
}

/// `(name, [(value, variant name)])` of a wire enum, from its `ALL`.
macro_rules! enum_rows {
    ($e:ident) => {
        (
            stringify!($e),
            $e::ALL
                .iter()
                .map(|v| (v.as_u8(), v.name()))
                .collect::<Vec<_>>(),
        )
    };
}

/// Every wire enum: name and (value, variant name) rows.
fn enums() -> Vec<(&'static str, Vec<(u8, &'static str)>)> {
    vec![
        enum_rows!(ScaffoldKind),
        enum_rows!(MotorState),
        enum_rows!(RejectReason),
        enum_rows!(TransparencyCue),
        enum_rows!(LearnerEventKind),
        enum_rows!(LearnerBehavior),
    ]
}

#[test]
fn offsets_sizes_alignments_and_type_names() {
    // The asserts are inside `layout!`.
    assert_eq!(layouts().len(), 21);
}

#[test]
fn no_implicit_padding() {
    for l in layouts() {
        let sum: usize = l.fields.iter().map(|f| f.size).sum();
        assert_eq!(
            sum, l.size,
            "{}: field sizes do not add up to the size",
            l.type_name
        );
        // Contiguous: each field starts where the previous ended, the last
        // ends at the size (so no field is missing from the table either).
        let mut end = 0;
        for f in &l.fields {
            assert_eq!(f.offset, end, "{}: gap before {}", l.type_name, f.name);
            end = f.offset + f.size;
        }
        assert_eq!(end, l.size, "{}: trailing padding", l.type_name);
    }
}

/// Size in bytes of a documented C type: `uint8_t`, …, `double`, `char`, one
/// of our struct names, each optionally followed by `[n]` dimensions.
fn c_type_size(c_type: &str, struct_sizes: &BTreeMap<String, usize>) -> usize {
    let (base, dims) = c_type.split_once('[').unwrap_or((c_type, ""));
    let base_size = match base {
        "uint8_t" | "char" => 1,
        "uint32_t" | "float" => 4,
        "uint64_t" | "double" => 8,
        name => *struct_sizes
            .get(&format!("sge::{name}"))
            .unwrap_or_else(|| panic!("unknown C type {c_type}")),
    };
    let dims: usize = dims
        .split(['[', ']'])
        .filter(|d| !d.is_empty())
        .map(|d| d.parse::<usize>().unwrap())
        .product();
    base_size * dims
}

#[test]
fn c_types_have_the_field_sizes() {
    let layouts = layouts();
    let sizes: BTreeMap<String, usize> = layouts
        .iter()
        .map(|l| (l.type_name.to_string(), l.size))
        .collect();
    for l in &layouts {
        for f in &l.fields {
            assert_eq!(
                c_type_size(&f.c_type, &sizes),
                f.size,
                "{}.{}: C type {}",
                l.type_name,
                f.name,
                f.c_type
            );
        }
    }
}

#[test]
fn default_is_empty_and_empty_holds_no_entries() {
    assert_eq!(SampleHeader::default(), SampleHeader::EMPTY);
    assert_eq!(RigidBody::default(), RigidBody::EMPTY);
    assert_eq!(ScaffoldAct::default(), ScaffoldAct::EMPTY);
    assert_eq!(CameraFrameHeader::default(), CameraFrameHeader::EMPTY);
    assert_eq!(PerceptValue::default(), PerceptValue::EMPTY);
    assert_eq!(BeliefSnapshot::default(), BeliefSnapshot::EMPTY);
    assert_eq!(BeliefState::default(), BeliefState::EMPTY);
    assert_eq!(MotorCommand::default(), MotorCommand::EMPTY);
    assert_eq!(MotorStatus::default(), MotorStatus::EMPTY);
    assert_eq!(FaceCue::default(), FaceCue::EMPTY);
    assert_eq!(Heartbeat::default(), Heartbeat::EMPTY);
    assert_eq!(MocapFrame::default(), MocapFrame::EMPTY);
    assert_eq!(Utterance::default(), Utterance::EMPTY);
    assert_eq!(LearnerEvent::default(), LearnerEvent::EMPTY);
    assert_eq!(SoundLevel::default(), SoundLevel::EMPTY);
    assert_eq!(TextLine::default(), TextLine::EMPTY);
    assert_eq!(ConsumedInput::default(), ConsumedInput::EMPTY);
    assert_eq!(CoreStep::default(), CoreStep::EMPTY);
    assert_eq!(TaskSummary::default(), TaskSummary::EMPTY);
    // NaN positions: compare the rest.
    let d = Detection::default();
    assert!(!d.has_position() && d.label.is_empty() && d.bbox == [0; 4]);
    assert_eq!(CameraDetections::default().frame_number, 0);

    assert_eq!(MocapFrame::EMPTY.bodies().len(), 0);
    assert_eq!(BeliefState::EMPTY.beliefs().len(), 0);
    assert_eq!(BeliefSnapshot::EMPTY.percepts().len(), 0);
    assert_eq!(CameraDetections::EMPTY.detections().len(), 0);
    assert_eq!(ScaffoldAct::EMPTY.labels().len(), 0);
}

#[test]
fn bounded_arrays_reject_the_entry_past_capacity() {
    let mut frame = MocapFrame::EMPTY;
    for _ in 0..mocap::MAX_BODIES {
        frame.try_push(RigidBody::EMPTY).unwrap();
    }
    assert_eq!(
        frame.try_push(RigidBody::EMPTY),
        Err(CapacityExceeded { capacity: 32 })
    );
    assert_eq!(frame.body_count, 32);

    let mut dets = CameraDetections::EMPTY;
    for _ in 0..camera::MAX_DETECTIONS {
        dets.try_push(Detection::EMPTY).unwrap();
    }
    assert!(dets.try_push(Detection::EMPTY).is_err());

    let mut belief = BeliefSnapshot::EMPTY;
    for _ in 0..belief::MAX_PERCEPTS {
        belief.try_push(PerceptValue::EMPTY).unwrap();
    }
    assert!(belief.try_push(PerceptValue::EMPTY).is_err());

    let mut state = BeliefState::EMPTY;
    for _ in 0..belief::MAX_BELIEFS {
        state.try_push(BeliefSnapshot::EMPTY).unwrap();
    }
    assert!(state.try_push(BeliefSnapshot::EMPTY).is_err());

    // Garbage counts from another process: clamped, and no push past the end.
    state.belief_count = u32::MAX;
    assert_eq!(state.beliefs().len(), 16);
    assert!(state.try_push(BeliefSnapshot::EMPTY).is_err());
    dets.count = 17;
    assert_eq!(dets.detections().len(), 16);
    belief.percept_count = 1000;
    assert_eq!(belief.percepts().len(), 16);
}

// ---------------------------------------------------------------------------
// docs/topics.md
// ---------------------------------------------------------------------------

/// docs/topics.md, read when the tests run (not embedded: the docs are
/// above every crate).
fn topics_md() -> String {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/topics.md");
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[derive(Debug, Default)]
struct DocType {
    size_align: Option<(usize, usize)>,
    fields: Vec<Field>,
}

#[derive(Debug, Default)]
struct Doc {
    types: BTreeMap<String, DocType>,
    enums: BTreeMap<String, Vec<(u8, String)>>,
    /// service, payload type name, user header type name, payload size,
    /// payload align.
    topics: Vec<(String, String, String, usize, usize)>,
}

enum Section {
    Other,
    Type(String),
    Enum(String),
    Topics,
}

fn cells(line: &str) -> Vec<String> {
    line.trim()
        .trim_matches('|')
        .split('|')
        .map(|c| c.trim().trim_matches('`').to_string())
        .collect()
}

fn parse_usize(s: &str, line: &str) -> usize {
    s.parse()
        .unwrap_or_else(|_| panic!("docs/topics.md: not a number {s:?} in line {line:?}"))
}

/// Parses `### \`sge::T\`` sections (a `size N, align A` line and a field
/// table), `### enum \`E\`` sections (value table) and the `## Topic summary`
/// table. Everything else is prose.
fn parse_doc(md: &str) -> Doc {
    let mut doc = Doc::default();
    let mut section = Section::Other;
    for line in md.lines() {
        let t = line.trim();
        if t.starts_with('#') {
            let title = t.trim_start_matches('#').trim();
            section = if let Some(rest) = title.strip_prefix("`sge::") {
                let name = format!("sge::{}", rest.split('`').next().unwrap_or(""));
                assert!(
                    doc.types.insert(name.clone(), DocType::default()).is_none(),
                    "docs/topics.md: {name} documented twice"
                );
                Section::Type(name)
            } else if let Some(rest) = title.strip_prefix("enum `") {
                let name = rest.split('`').next().unwrap_or("").to_string();
                assert!(
                    doc.enums.insert(name.clone(), Vec::new()).is_none(),
                    "docs/topics.md: enum {name} documented twice"
                );
                Section::Enum(name)
            } else if title == "Topic summary" {
                Section::Topics
            } else {
                Section::Other
            };
            continue;
        }
        match &section {
            Section::Other => {}
            Section::Type(name) => {
                let ty = doc.types.get_mut(name).unwrap();
                if let Some(rest) = t.strip_prefix("size ") {
                    // "size N, align A"
                    let (size, align) = rest
                        .split_once(", align ")
                        .unwrap_or_else(|| panic!("docs/topics.md: bad size line {t:?}"));
                    assert!(ty.size_align.is_none(), "{name}: two size lines");
                    ty.size_align = Some((parse_usize(size, t), parse_usize(align.trim(), t)));
                } else if t.starts_with("| `") {
                    let c = cells(t);
                    assert!(c.len() >= 5, "docs/topics.md: short row {t:?}");
                    ty.fields.push(Field {
                        name: c[0].clone(),
                        c_type: c[1].clone(),
                        offset: parse_usize(&c[2], t),
                        size: parse_usize(&c[3], t),
                    });
                }
            }
            Section::Enum(name) => {
                if t.starts_with('|') {
                    let c = cells(t);
                    if let Ok(v) = c[0].parse::<u8>() {
                        doc.enums.get_mut(name).unwrap().push((v, c[1].clone()));
                    }
                }
            }
            Section::Topics => {
                if t.starts_with("| `sge/") {
                    let c = cells(t);
                    assert!(c.len() >= 5, "docs/topics.md: short row {t:?}");
                    doc.topics.push((
                        c[0].clone(),
                        c[1].clone(),
                        c[2].clone(),
                        parse_usize(&c[3], t),
                        parse_usize(&c[4], t),
                    ));
                }
            }
        }
    }
    doc
}

#[test]
fn doc_sizes_and_field_tables_match_the_code() {
    let doc = parse_doc(&topics_md());
    let layouts = layouts();
    for l in &layouts {
        let d = doc
            .types
            .get(l.type_name)
            .unwrap_or_else(|| panic!("docs/topics.md lacks a section for {}", l.type_name));
        assert_eq!(
            d.size_align,
            Some((l.size, l.align)),
            "docs/topics.md: size/align line of {}",
            l.type_name
        );
        assert_eq!(
            d.fields, l.fields,
            "docs/topics.md: field table of {}",
            l.type_name
        );
    }
    for name in doc.types.keys() {
        assert!(
            layouts.iter().any(|l| l.type_name == name),
            "docs/topics.md documents {name}, which the code does not have"
        );
    }
}

#[test]
fn doc_enum_tables_match_the_code() {
    let doc = parse_doc(&topics_md());
    let code = enums();
    for (name, rows) in &code {
        let d = doc
            .enums
            .get(*name)
            .unwrap_or_else(|| panic!("docs/topics.md lacks the table of enum {name}"));
        let d: Vec<(u8, &str)> = d.iter().map(|(v, n)| (*v, n.as_str())).collect();
        assert_eq!(&d, rows, "docs/topics.md: table of enum {name}");
    }
    assert_eq!(
        doc.enums.len(),
        code.len(),
        "docs/topics.md: unknown enum table"
    );
}

#[test]
fn doc_topic_summary_matches_the_table() {
    let doc = parse_doc(&topics_md());
    let code: Vec<(String, String, String, usize, usize)> = TOPICS
        .iter()
        .map(|t| {
            (
                t.service.to_string(),
                t.payload.type_name.to_string(),
                t.user_header.type_name.to_string(),
                t.payload.size,
                t.payload.align,
            )
        })
        .collect();
    assert_eq!(doc.topics, code, "docs/topics.md: topic summary");
}

#[test]
fn doc_parser_sees_drift() {
    let good = "### `sge::Heartbeat`\n\nsize 16, align 8\n\n\
                | field | C type | offset | size | meaning |\n|---|---|---:|---:|---|\n\
                | `at_ns` | `uint64_t` | 0 | 8 | time |\n";
    let doc = parse_doc(good);
    let hb = &doc.types["sge::Heartbeat"];
    assert_eq!(hb.size_align, Some((16, 8)));
    assert_eq!(hb.fields.len(), 1);
    assert_eq!(hb.fields[0].offset, 0);
    let bad = good.replace("size 16", "size 24");
    assert_eq!(
        parse_doc(&bad).types["sge::Heartbeat"].size_align,
        Some((24, 8))
    );
}
