//! `sge-speech`: text → R9 grammar → `sge/speech/utterance` (see the library docs).

use clap::Parser;
use sge_speech::SpeechArgs;

fn main() -> anyhow::Result<()> {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .with_writer(std::io::stderr)
        .init();
    let args = SpeechArgs::parse();
    sge_speech::run(&args, &|| false)?;
    Ok(())
}
