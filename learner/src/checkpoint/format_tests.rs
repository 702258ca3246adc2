//! The checksum and the version 1 fallback of the checkpoint format.

use super::tests::trained;
use super::*;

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

#[test]
fn version_1_files_without_a_checksum_still_load() {
    let (leo, _, _) = trained();
    let ckpt = leo.export_tasks();
    let payload = bincode::serde::encode_to_vec(&ckpt, bincode_config()).unwrap();
    let mut v1 = CHECKPOINT_MAGIC.to_vec();
    v1.extend_from_slice(&1u32.to_le_bytes());
    v1.extend_from_slice(&payload);
    let back = TaskCheckpoint::from_bytes(&v1).unwrap();
    assert_eq!(back.tasks.len(), ckpt.tasks.len());
}
