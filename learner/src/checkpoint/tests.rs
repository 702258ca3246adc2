//! Tests of the checkpoint: round trips, damage, and the format itself.

use super::*;
use crate::{ActionSpec, LearnerConfig, PerceptReading};

/// A lamp (toggled) and a door (opened/closed): a world with a few tasks.
pub(super) struct World {
    lamp: bool,
    door: bool,
}

impl World {
    fn readings(&self) -> [PerceptReading<'static>; 4] {
        [
            PerceptReading {
                source: "lamp",
                location_mm: Some([0.0, 0.0, 0.0]),
                percept: "state",
                value: if self.lamp { "on" } else { "off" },
                match_value: 1.0,
            },
            PerceptReading {
                source: "lamp",
                location_mm: Some([0.0, 0.0, 0.0]),
                percept: "type",
                value: "lamp",
                match_value: 1.0,
            },
            PerceptReading {
                source: "door",
                location_mm: Some([300.0, 0.0, 0.0]),
                percept: "state",
                value: if self.door { "open" } else { "closed" },
                match_value: 1.0,
            },
            PerceptReading {
                source: "door",
                location_mm: Some([300.0, 0.0, 0.0]),
                percept: "type",
                value: "door",
                match_value: 1.0,
            },
        ]
    }

    fn act(&mut self, action: usize) {
        match action {
            0 => self.lamp = !self.lamp,
            _ => self.door = !self.door,
        }
    }
}

fn actions() -> Vec<ActionSpec> {
    vec![
        ActionSpec::new("Toggle", Some("lamp")),
        ActionSpec::new("Swing", Some("door")),
    ]
}

pub(super) fn trained() -> (Learner, World, f64) {
    let mut leo = Learner::new(LearnerConfig::default(), actions(), 3).unwrap();
    let mut world = World {
        lamp: false,
        door: false,
    };
    let mut now = 0.0;
    for _ in 0..120 {
        leo.perceive(now, &world.readings());
        if let Some(d) = leo.advance(now) {
            world.act(d.action);
            now += 3.0;
            leo.perceive(now, &world.readings());
            leo.action_completed(now);
        }
        now += 1.0;
    }
    assert!(leo.tasks().len() >= 2, "{} tasks", leo.tasks().len());
    (leo, world, now)
}

/// A feature map as sorted `name=value` strings (independent of the
/// vocabulary's numbering).
fn names(leo: &Learner, m: &FeatureMap) -> Vec<String> {
    let v = leo.vocab();
    let mut out: Vec<String> = m
        .iter()
        .map(|&(k, x)| format!("{}={}", v.name(k), v.name(x)))
        .collect();
    out.sort();
    out
}

/// Everything of a task, independent of the vocabulary's numbering.
fn render(leo: &Learner, t: &Task) -> String {
    let mut goal: Vec<_> = t
        .goal
        .beliefs()
        .iter()
        .map(|b| (names(leo, &b.criteria), names(leo, &b.expectation)))
        .collect();
    goal.sort();
    // Pattern order is kept (row r of Q belongs to pattern r); the
    // beliefs inside one pattern are sorted by their rendering.
    let patterns: Vec<Vec<Vec<String>>> = t
        .initiation
        .iter()
        .map(|p| {
            let mut b: Vec<_> = p.beliefs().iter().map(|m| names(leo, m)).collect();
            b.sort();
            b
        })
        .collect();
    format!(
        "{} goal{:?} init{:?} q{:?} labels{:?} {}/{} conf {}",
        t.id.0,
        goal,
        patterns,
        t.q,
        t.labels,
        t.successes,
        t.attempts,
        t.confidence()
    )
}

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sge-ckpt-{}-{}", name, std::process::id()));
    fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn round_trip_restores_tasks_q_rows_labels_and_confidence() {
    let (mut leo, world, now) = trained();
    // A label and some statistics that must survive.
    let first = leo.tasks()[0].id;
    {
        let (_, tasks, _) = leo.checkpoint_parts();
        let t = tasks.get_mut(first).unwrap();
        t.labels.push("bright".into());
        t.attempts += 3;
        t.successes += 2;
    }
    let d = dir("round");
    let path = d.join("leo.ckpt");
    leo.export_tasks().save_atomic(&path).unwrap();
    assert!(fs::read_dir(&d).unwrap().count() == 1, "temp file left");

    // A fresh learner sees the world first (its vocabulary numbers
    // symbols in another order), then imports.
    let mut again = Learner::new(LearnerConfig::default(), actions(), 99).unwrap();
    let mut reversed = world.readings();
    reversed.reverse();
    again.perceive(0.0, &reversed);
    let n = again
        .import_tasks(TaskCheckpoint::load(&path).unwrap())
        .unwrap();
    assert_eq!(n, leo.tasks().len());
    again.perceive(now, &world.readings());
    leo.perceive(now, &world.readings());

    let a: Vec<String> = leo.tasks().iter().map(|t| render(&leo, t)).collect();
    let b: Vec<String> = again.tasks().iter().map(|t| render(&again, t)).collect();
    assert_eq!(a, b);
    // The caches were rebuilt: same relevance, goal truth and Q row in
    // the current state.
    for (ta, tb) in leo.tasks().iter().zip(again.tasks()) {
        let (sa, sb) = (leo.current_state(), again.current_state());
        assert_eq!(
            leo.task_set().q(ta.id, sa),
            again.task_set().q(tb.id, sb),
            "task {}",
            ta.id.0
        );
        assert_eq!(
            leo.task_set().goal_true(ta.id, sa),
            again.task_set().goal_true(tb.id, sb)
        );
        assert_eq!(ta.confidence(), tb.confidence());
    }
    assert_eq!(
        again.task_set().next_id(),
        leo.task_set().next_id(),
        "next task id restored"
    );
    // Importing again adds nothing: the goals are known.
    assert_eq!(
        again
            .import_tasks(TaskCheckpoint::load(&path).unwrap())
            .unwrap(),
        0
    );
    fs::remove_dir_all(&d).unwrap();
}

#[test]
fn q_columns_follow_action_names() {
    let (leo, _, _) = trained();
    let ckpt = leo.export_tasks();
    let swapped = vec![
        ActionSpec::new("Swing", Some("door")),
        ActionSpec::new("Toggle", Some("lamp")),
        ActionSpec::new("Wave", None),
    ];
    let mut other = Learner::new(LearnerConfig::default(), swapped, 1).unwrap();
    other.import_tasks(ckpt.clone()).unwrap();
    let q0 = &ckpt.tasks[0].q;
    let q1 = &other.tasks()[0].q;
    assert_eq!(q1.len(), q0.len() / 2 * 3);
    assert_eq!(q1[0], q0[1]);
    assert_eq!(q1[1], q0[0]);
    assert_eq!(q1[2], other.config().initial_q);
}

#[test]
fn bad_magic_is_refused() {
    let (leo, _, _) = trained();
    let mut bytes = leo.export_tasks().to_bytes().unwrap();
    bytes[0] = b'X';
    assert!(matches!(
        TaskCheckpoint::from_bytes(&bytes),
        Err(CheckpointLoadError::BadMagic)
    ));
    assert!(matches!(
        TaskCheckpoint::from_bytes(b"SGE"),
        Err(CheckpointLoadError::BadMagic)
    ));
    let d = dir("magic");
    let p = d.join("x.ckpt");
    fs::write(&p, b"hello world, not a checkpoint").unwrap();
    assert!(matches!(
        TaskCheckpoint::load(&p),
        Err(CheckpointLoadError::BadMagic)
    ));
    assert!(matches!(
        TaskCheckpoint::load(&d.join("missing")),
        Err(CheckpointLoadError::Io { .. })
    ));
    fs::remove_dir_all(&d).unwrap();
}

#[test]
fn wrong_version_is_refused() {
    let (leo, _, _) = trained();
    let mut bytes = leo.export_tasks().to_bytes().unwrap();
    bytes[8..12].copy_from_slice(&7u32.to_le_bytes());
    assert!(matches!(
        TaskCheckpoint::from_bytes(&bytes),
        Err(CheckpointLoadError::UnsupportedVersion { found: 7 })
    ));
}

#[test]
fn truncated_file_is_a_decode_error_at_every_length() {
    let (leo, _, _) = trained();
    let bytes = leo.export_tasks().to_bytes().unwrap();
    assert!(TaskCheckpoint::from_bytes(&bytes).is_ok());
    for len in CHECKPOINT_MAGIC.len()..bytes.len() {
        match TaskCheckpoint::from_bytes(&bytes[..len]) {
            Err(CheckpointLoadError::Decode(_)) => {}
            other => panic!("length {len}: {other:?}"),
        }
    }
    let mut long = bytes.clone();
    long.push(0);
    assert!(matches!(
        TaskCheckpoint::from_bytes(&long),
        Err(CheckpointLoadError::Invalid(_))
    ));
}

#[test]
fn inconsistent_checkpoints_change_nothing() {
    let (leo, _, _) = trained();
    let mut ckpt = leo.export_tasks();
    ckpt.vocabulary.truncate(1);
    let mut fresh = Learner::new(LearnerConfig::default(), actions(), 1).unwrap();
    assert!(matches!(
        fresh.import_tasks(ckpt),
        Err(CheckpointLoadError::Invalid(_))
    ));
    assert!(fresh.tasks().is_empty());
    let mut ckpt = leo.export_tasks();
    ckpt.tasks[0].q.pop();
    assert!(matches!(
        fresh.import_tasks(ckpt),
        Err(CheckpointLoadError::Invalid(_))
    ));
    assert!(fresh.tasks().is_empty());
}

// The checksum and the version 1 fallback of the checkpoint format.

#[test]
fn a_flipped_bit_anywhere_in_the_body_is_refused() {
    let (leo, _, _) = trained();
    let bytes = leo.export_tasks().to_bytes().unwrap();
    let body = 24; // magic, version, length, crc32c
    let mut silent = Vec::new();
    for i in body * 8..bytes.len() * 8 {
        let mut b = bytes.clone();
        b[i / 8] ^= 1 << (i % 8);
        match TaskCheckpoint::from_bytes(&b) {
            Err(CheckpointLoadError::Checksum { .. }) => {}
            other => silent.push((i, other.map(|c| c.tasks.len()))),
        }
    }
    assert!(
        silent.is_empty(),
        "{} flips not refused: {:?}",
        silent.len(),
        &silent[..silent.len().min(3)]
    );
    // A flip in the stored checksum is refused too.
    let mut b = bytes.clone();
    b[20] ^= 0x10;
    assert!(matches!(
        TaskCheckpoint::from_bytes(&b),
        Err(CheckpointLoadError::Checksum { .. })
    ));
}

/// The body of a version 1 or 2 file: the checkpoint without its context.
#[derive(serde::Serialize)]
struct OldBody<'a> {
    vocabulary: &'a Vec<String>,
    actions: &'a Vec<String>,
    tasks: &'a Vec<Task>,
    next_task_id: u32,
}

fn old_body(ckpt: &TaskCheckpoint) -> Vec<u8> {
    let old = OldBody {
        vocabulary: &ckpt.vocabulary,
        actions: &ckpt.actions,
        tasks: &ckpt.tasks,
        next_task_id: ckpt.next_task_id,
    };
    bincode::serde::encode_to_vec(&old, bincode_config()).unwrap()
}

#[test]
fn version_1_files_without_a_checksum_still_load() {
    let (leo, _, _) = trained();
    let ckpt = leo.export_tasks();
    let payload = old_body(&ckpt);
    let mut v1 = CHECKPOINT_MAGIC.to_vec();
    v1.extend_from_slice(&1u32.to_le_bytes());
    v1.extend_from_slice(&payload);
    let back = TaskCheckpoint::from_bytes(&v1).unwrap();
    assert_eq!(back.tasks.len(), ckpt.tasks.len());
    assert_eq!(back.context, CheckpointContext::default());
}

#[test]
fn version_2_files_load_without_a_context() {
    let (leo, _, _) = trained();
    let ckpt = leo.export_tasks();
    let payload = old_body(&ckpt);
    let mut v2 = CHECKPOINT_MAGIC.to_vec();
    v2.extend_from_slice(&2u32.to_le_bytes());
    v2.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    v2.extend_from_slice(&crc32c::crc32c(&payload).to_le_bytes());
    v2.extend_from_slice(&payload);
    let back = TaskCheckpoint::from_bytes(&v2).unwrap();
    assert_eq!(back.tasks.len(), ckpt.tasks.len());
    // Nothing recorded: only the actions are checked.
    assert!(back
        .check_context(
            &back.actions.clone(),
            &CheckpointContext {
                domain: "anything".into(),
                percepts: vec!["x".into()],
                config_digest: "0".into(),
            }
        )
        .is_ok());
}

/// A checkpoint of another box or configuration is refused, naming what
/// differs; the same context passes, through a file round trip.
#[test]
fn a_checkpoint_of_another_box_or_configuration_is_refused() {
    let (leo, _, _) = trained();
    let mut ckpt = leo.export_tasks();
    assert_eq!(ckpt.context.config_digest, leo.config().digest());
    ckpt.context.domain = "paper".into();
    ckpt.context.percepts = vec!["color".into(), "state".into()];
    let ckpt = TaskCheckpoint::from_bytes(&ckpt.to_bytes().unwrap()).unwrap();
    let actions = ckpt.actions.clone();
    let same = ckpt.context.clone();
    assert!(ckpt.check_context(&actions, &same).is_ok());
    let what = |r: Result<(), CheckpointLoadError>| match r {
        Err(CheckpointLoadError::OtherContext { what, .. }) => what,
        other => panic!("{other:?}"),
    };
    let other_box = CheckpointContext {
        domain: "lever".into(),
        ..same.clone()
    };
    assert_eq!(what(ckpt.check_context(&actions, &other_box)), "box");
    let e = ckpt
        .check_context(&actions, &other_box)
        .unwrap_err()
        .to_string();
    assert!(e.contains("\"paper\"") && e.contains("\"lever\""), "{e}");
    assert_eq!(
        what(ckpt.check_context(&["Pull".to_string()], &same)),
        "box's actions"
    );
    let other_percepts = CheckpointContext {
        percepts: vec!["color".into()],
        ..same.clone()
    };
    assert_eq!(
        what(ckpt.check_context(&actions, &other_percepts)),
        "box's percepts"
    );
    let mut config = leo.config().clone();
    config.initial_q += 1.0;
    let other_config = CheckpointContext {
        config_digest: config.digest(),
        ..same
    };
    assert_eq!(
        what(ckpt.check_context(&actions, &other_config)),
        "learner configuration"
    );
}
