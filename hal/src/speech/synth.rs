//! The mock teacher's voice: text → `espeak-ng` → `sox` → 16 kHz mono 16-bit
//! samples, to feed the Sphinx backend (its stdin, or a recognizer in-process).
//!
//! # Examples
//!
//! ```no_run
//! use sge_hal::speech::synth::{say, Voice};
//!
//! // Needs espeak-ng and sox (apt-get install espeak-ng sox).
//! let samples = say("Leo, try to press the button", &Voice::default())?;
//! assert!(samples.len() > 16_000 / 2); // more than half a second at 16 kHz
//! # Ok::<(), sge_hal::speech::synth::SynthError>(())
//! ```

use std::path::PathBuf;
use std::process::{Command, Stdio};

use super::audio;

/// An espeak-ng voice and speed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Voice {
    /// `espeak-ng -v`, e.g. `en-us`, `en`.
    pub name: String,
    /// `espeak-ng -s`: words per minute.
    pub speed: u32,
}

impl Default for Voice {
    fn default() -> Self {
        Voice {
            name: "en-us".into(),
            speed: 160,
        }
    }
}

/// Why text could not be synthesized.
#[derive(Debug, thiserror::Error)]
pub enum SynthError {
    /// espeak-ng is missing or failed.
    #[error("espeak-ng failed: {0} (apt-get install espeak-ng)")]
    Espeak(String),
    /// The conversion to 16 kHz mono.
    #[error(transparent)]
    Convert(#[from] audio::AudioReadError),
    /// A temporary file.
    #[error("temporary file: {0}")]
    Io(#[from] std::io::Error),
}

/// Whether `espeak-ng` and `sox` are installed (what [`say`] needs).
pub fn available() -> Result<(), String> {
    let missing: Vec<&str> = ["espeak-ng", "sox"]
        .into_iter()
        .filter(|p| !audio::have_program(p))
        .collect();
    if missing.is_empty() {
        Ok(())
    } else {
        Err(format!(
            "{} not installed (apt-get install espeak-ng sox)",
            missing.join(" and ")
        ))
    }
}

/// Speaks `text` with `voice` into 16 kHz mono 16-bit samples:
/// `espeak-ng -w TMP.wav -v V -s S TEXT`, then `sox TMP.wav -r 16000 -c 1 …`.
///
/// # Errors
/// [`SynthError`].
pub fn say(text: &str, voice: &Voice) -> Result<Vec<i16>, SynthError> {
    static COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tmp: PathBuf = std::env::temp_dir().join(format!("sge-say-{}-{n}.wav", std::process::id()));
    let out = Command::new("espeak-ng")
        .arg("-w")
        .arg(&tmp)
        .args([
            "-v",
            &voice.name,
            "-s",
            &voice.speed.to_string(),
            "--",
            text,
        ])
        .stdin(Stdio::null())
        .output()
        .map_err(|e| SynthError::Espeak(format!("cannot start espeak-ng: {e}")))?;
    let result = if out.status.success() {
        audio::convert_with_sox(&tmp).map_err(SynthError::from)
    } else {
        Err(SynthError::Espeak(
            String::from_utf8_lossy(&out.stderr).trim().to_string(),
        ))
    };
    let _ = std::fs::remove_file(&tmp);
    result
}

/// A noise sox generates (`sox -n … synth`), for testing that noise is
/// never an act and for mixing speech at a signal-to-noise ratio.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Noise {
    /// `synth whitenoise`: flat spectrum.
    White,
    /// `synth pinknoise`: −3 dB per octave.
    Pink,
    /// Room tone: `synth brownnoise` low-passed at 400 Hz (ventilation rumble).
    Room,
}

impl Noise {
    /// Its name (`white`, `pink`, `room`).
    pub fn name(self) -> &'static str {
        match self {
            Noise::White => "white",
            Noise::Pink => "pink",
            Noise::Room => "room",
        }
    }
}

impl std::str::FromStr for Noise {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "white" => Ok(Noise::White),
            "pink" => Ok(Noise::Pink),
            "room" => Ok(Noise::Room),
            _ => Err(format!("{s:?} is not a noise (white, pink, room)")),
        }
    }
}

/// `seconds` of `kind` noise at `gain` (sox `vol`, 1 = full scale), 16 kHz
/// mono, from sox.
///
/// # Errors
/// [`SynthError::Convert`] when sox is missing or fails.
pub fn noise(kind: Noise, seconds: f64, gain: f64) -> Result<Vec<i16>, SynthError> {
    // `-R`: sox's repeatable random numbers, so the same call gives the
    // same samples (an evaluation replays exactly).
    let mut args: Vec<String> = [
        "-R",
        "-n",
        "-r",
        "16000",
        "-c",
        "1",
        "-b",
        "16",
        "-e",
        "signed-integer",
    ]
    .map(String::from)
    .to_vec();
    args.extend(["-t", "raw", "-", "synth", &format!("{seconds:.3}")].map(String::from));
    match kind {
        Noise::White => args.push("whitenoise".into()),
        Noise::Pink => args.push("pinknoise".into()),
        Noise::Room => args.extend(["brownnoise", "lowpass", "400"].map(String::from)),
    }
    args.extend(["vol".to_string(), format!("{gain}")]);
    let out = Command::new("sox")
        .args(&args)
        .stdin(Stdio::null())
        .output()
        .map_err(|e| audio::AudioReadError::Sox {
            path: PathBuf::from("(sox synth)"),
            why: format!("cannot start sox ({e}); apt-get install sox"),
        })?;
    if !out.status.success() {
        return Err(audio::AudioReadError::Sox {
            path: PathBuf::from("(sox synth)"),
            why: String::from_utf8_lossy(&out.stderr).trim().to_string(),
        }
        .into());
    }
    Ok(audio::samples_from_le_bytes(&out.stdout))
}

/// Noise mixed into speech at a signal-to-noise ratio.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mix {
    /// The noise.
    pub noise: Noise,
    /// Speech power (over its loud frames, [`speech_power`]) over the
    /// noise's, dB.
    pub snr_db: f64,
}

/// The speech power of `s` over its frames within 40 dB of the loudest
/// (espeak-ng's leading and trailing silence left out).
pub fn speech_power(s: &[i16]) -> f64 {
    let frames: Vec<f64> = s
        .chunks(160)
        .map(|c| c.iter().map(|&x| f64::from(x).powi(2)).sum::<f64>() / c.len() as f64)
        .collect();
    let max = frames.iter().copied().fold(0.0, f64::max);
    let loud: Vec<f64> = frames.into_iter().filter(|&p| p > max * 1e-4).collect();
    loud.iter().sum::<f64>() / loud.len().max(1) as f64
}

/// A loop over a noise recording, mixed into speech at an SNR.
#[derive(Debug, Clone)]
pub struct NoiseTape {
    samples: Vec<i16>,
    /// [`speech_power`] of `samples`.
    power: f64,
    at: usize,
}

impl NoiseTape {
    /// A tape of `samples`, played from the start and looped.
    pub fn new(samples: Vec<i16>) -> NoiseTape {
        NoiseTape {
            power: speech_power(&samples),
            samples,
            at: 0,
        }
    }

    /// Adds the tape's next `out.len()` samples to `out`, scaled so that
    /// `speech` is `snr_db` above them.
    pub fn mix_into(&mut self, out: &mut [f64], speech: &[i16], snr_db: f64) {
        if self.samples.is_empty() {
            return;
        }
        let gain = (speech_power(speech) / self.power.max(1e-9) / 10f64.powf(snr_db / 10.0)).sqrt();
        for o in out.iter_mut() {
            *o += f64::from(self.samples[self.at]) * gain;
            self.at = (self.at + 1) % self.samples.len();
        }
    }
}

/// Mixed audio back to 16-bit samples, clipped at full scale.
pub fn to_samples(mixed: &[f64]) -> Vec<i16> {
    mixed
        .iter()
        .map(|&x| x.clamp(-32768.0, 32767.0) as i16)
        .collect()
}

/// `speeches` each with `mix` noise over it, for enrolment in the noise of
/// use (`sge speech eval --enroll --enroll-snr`). The noise is the second
/// half of a 60 s sox recording, which an evaluation's 30 s tape (the
/// same sox call, shorter) never plays.
///
/// # Errors
/// sox missing or failing.
pub fn with_noise(speeches: &[Vec<i16>], mix: Mix) -> Result<Vec<Vec<i16>>, SynthError> {
    let mut long = noise(mix.noise, 60.0, 1.0)?;
    let mut tape = NoiseTape::new(long.split_off(long.len() / 2));
    Ok(speeches
        .iter()
        .map(|speech| {
            let mut out: Vec<f64> = speech.iter().map(|&x| f64::from(x)).collect();
            tape.mix_into(&mut out, speech, mix.snr_db);
            to_samples(&out)
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn speech_power_ignores_silence() {
        let mut s = vec![0i16; 16_000];
        s.extend(std::iter::repeat_n(1000i16, 1600));
        assert!((speech_power(&s) - 1e6).abs() < 1.0);
    }

    #[test]
    fn the_tape_loops_and_is_scaled_to_the_snr() {
        let mut tape = NoiseTape::new(vec![100, -100, 100, -100]);
        let speech = vec![1000i16; 160];
        let mut out = vec![0.0; 6];
        // Speech power 1e6, noise power 1e4: 20 dB apart; at 20 dB, gain 1.
        tape.mix_into(&mut out, &speech, 20.0);
        assert_eq!(out, [100.0, -100.0, 100.0, -100.0, 100.0, -100.0]);
        let mut out = vec![0.0; 2];
        tape.mix_into(&mut out, &speech, 40.0);
        assert!(
            (out[0] - 10.0).abs() < 1e-9 && (out[1] + 10.0).abs() < 1e-9,
            "{out:?}"
        );
    }
}
