//! `sge-speech`: text → R9 grammar → `sge/speech/utterance` (see the library docs).

#![forbid(unsafe_code)]

use clap::Parser;
use sge_speech::SpeechArgs;

fn main() -> anyhow::Result<()> {
    sge_ipc::init_tracing("sge-speech");
    let args = SpeechArgs::parse();
    sge_speech::run(&args, &sge_ipc::Stop::new())?;
    Ok(())
}
