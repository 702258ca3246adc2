//! `sge-speech`: text → R9 grammar → `sge/speech/utterance` (see the library docs).

#![forbid(unsafe_code)]

use clap::Parser;
use sge_speech::SpeechArgs;

fn main() -> std::process::ExitCode {
    sge_ipc::init_tracing("sge-speech");
    sge_ipc::exit_code("sge-speech", try_main())
}

fn try_main() -> anyhow::Result<()> {
    let args = SpeechArgs::parse();
    sge_speech::run(&args, &sge_ipc::Stop::new())?;
    Ok(())
}
