//! The enrolment's steps: the tools, the base model, the files each tool
//! reads, and `bw`'s log.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use super::{io_err, sendump, source_name, EnrollError, EnrollRequest, Manifest, MANIFEST};
use crate::speech::audio;

/// The programs enrolment runs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Tools {
    /// SphinxTrain's `bw`.
    pub bw: PathBuf,
    /// SphinxTrain's `mllr_solve`.
    pub mllr_solve: PathBuf,
    /// SphinxTrain's `mllr_transform`.
    pub mllr_transform: PathBuf,
    /// `sphinx_fe` (sphinxbase-utils).
    pub sphinx_fe: PathBuf,
    /// `pocketsphinx_mdef_convert` (pocketsphinx).
    pub mdef_convert: PathBuf,
}

/// SphinxTrain's programs live outside `PATH`, in `/usr/lib/sphinxtrain`
/// (env `SGE_SPHINXTRAIN_DIR` overrides).
const SPHINXTRAIN_DIR: &str = "/usr/lib/sphinxtrain";

fn on_path(program: &str) -> Option<PathBuf> {
    std::env::var_os("PATH").and_then(|paths| {
        std::env::split_paths(&paths)
            .map(|d| d.join(program))
            .find(|p| p.is_file())
    })
}

/// Finds the programs enrolment needs.
///
/// # Errors
/// [`EnrollError::MissingTool`] with the package to install.
pub fn tools() -> Result<Tools, EnrollError> {
    let st = std::env::var_os("SGE_SPHINXTRAIN_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(SPHINXTRAIN_DIR));
    let in_st = |name: &str| {
        let p = st.join(name);
        if p.is_file() {
            Ok(p)
        } else {
            Err(EnrollError::MissingTool {
                program: p.display().to_string(),
                package: "sphinxtrain",
            })
        }
    };
    let in_path = |name: &str, package: &'static str| {
        on_path(name).ok_or_else(|| EnrollError::MissingTool {
            program: name.into(),
            package,
        })
    };
    Ok(Tools {
        bw: in_st("bw")?,
        mllr_solve: in_st("mllr_solve")?,
        mllr_transform: in_st("mllr_transform")?,
        sphinx_fe: in_path("sphinx_fe", "sphinxbase-utils")?,
        mdef_convert: in_path("pocketsphinx_mdef_convert", "pocketsphinx")?,
    })
}

/// The model being adapted.
#[derive(Debug)]
pub(super) struct BaseModel {
    dir: PathBuf,
    hmm: PathBuf,
    dict: PathBuf,
    /// `feat.params` as option → value.
    params: Vec<(String, String)>,
}

/// The files of the acoustic model folder, all copied into the adapted one
/// (`means` replaced).
const HMM_FILES: [&str; 7] = [
    "mdef",
    "means",
    "variances",
    "transition_matrices",
    "feat.params",
    "noisedict",
    "sendump",
];

impl BaseModel {
    pub(super) fn open(dir: &Path) -> Result<BaseModel, EnrollError> {
        let hmm = dir.join("en-us");
        let dict = dir.join("cmudict-en-us.dict");
        for f in HMM_FILES.iter().map(|f| hmm.join(f)).chain([dict.clone()]) {
            if !f.is_file() {
                return Err(EnrollError::BaseModel {
                    dir: dir.to_path_buf(),
                    missing: f,
                });
            }
        }
        let text = std::fs::read_to_string(hmm.join("feat.params")).map_err(io_err(&hmm))?;
        let params = text
            .lines()
            .filter_map(|l| {
                let (k, v) = l.trim().split_once(char::is_whitespace)?;
                Some((k.trim_start_matches('-').to_string(), v.trim().to_string()))
            })
            .collect();
        Ok(BaseModel {
            dir: dir.to_path_buf(),
            hmm,
            dict,
            params,
        })
    }

    /// A `feat.params` option's value.
    fn param(&self, key: &str) -> Option<&str> {
        self.params
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }
}

/// One sentence as `bw` aligned it (its `utt>` line).
#[derive(Debug, Clone, PartialEq)]
pub struct BwUtterance {
    /// The prompt's id.
    pub id: String,
    /// 10 ms frames.
    pub frames: u32,
    /// Log-likelihood per frame under the base model (`None`: not aligned).
    pub loglik_per_frame: Option<f64>,
}

/// The `utt>` lines of a `bw` log: per utterance its frames and, when it
/// aligned, its log-likelihood per frame. An utterance `bw` could not align
/// has no likelihood on its line (or no line).
pub fn parse_bw_log(log: &str) -> Vec<BwUtterance> {
    log.lines()
        .filter_map(|l| {
            let rest = l.strip_prefix("utt>")?;
            let f: Vec<&str> = rest.split_whitespace().collect();
            // index id frames ... then, when aligned, three numbers in
            // scientific notation: the last two are the per-frame and the
            // total log-likelihood.
            let id = (*f.get(1)?).to_string();
            let frames = f.get(2)?.parse().ok()?;
            let sci: Vec<f64> = f
                .iter()
                .skip(3)
                .take_while(|w| **w != "utt")
                .filter(|w| w.contains('e'))
                .filter_map(|w| w.parse().ok())
                .collect();
            let loglik_per_frame = (sci.len() >= 2)
                .then(|| sci[sci.len() - 2])
                .filter(|v| v.is_finite());
            Some(BwUtterance {
                id,
                frames,
                loglik_per_frame,
            })
        })
        .collect()
}

fn last_lines(path: &Path, n: usize) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let lines: Vec<&str> = text.lines().collect();
    lines[lines.len().saturating_sub(n)..].join("\n")
}

/// Runs `program args…` in `cwd` with its output in `log`.
fn run_tool(program: &Path, args: &[String], cwd: &Path, log: &Path) -> Result<(), EnrollError> {
    let out = std::fs::File::create(log).map_err(io_err(log))?;
    let err = out.try_clone().map_err(io_err(log))?;
    let status = Command::new(program)
        .args(args)
        .current_dir(cwd)
        .stdin(Stdio::null())
        .stdout(out)
        .stderr(err)
        .status()
        .map_err(|e| EnrollError::Tool {
            program: program.display().to_string(),
            status: format!("cannot start: {e}"),
            log: log.to_path_buf(),
            tail: String::new(),
        })?;
    if status.success() {
        Ok(())
    } else {
        Err(EnrollError::Tool {
            program: program.display().to_string(),
            status: status.to_string(),
            log: log.to_path_buf(),
            tail: last_lines(log, 15),
        })
    }
}

fn write(path: &Path, text: &str) -> Result<(), EnrollError> {
    std::fs::write(path, text).map_err(io_err(path))
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

/// The steps of [`super::enroll`] after the audio is in hand.
pub(super) fn run(
    tools: &Tools,
    base: &BaseModel,
    request: &EnrollRequest,
    audio_in: &[Vec<i16>],
) -> Result<(Manifest, Vec<BwUtterance>), EnrollError> {
    let (out, work) = make_work_folders(request)?;
    let out = &out;

    // Audio, control file and transcripts.
    let prompts = write_prompts(&work, request, audio_in)?;

    // 1. Features, with the model's front end.
    extract_features(tools, base, &work)?;

    // 2. An s3 model bw reads: text mdef, mixture_weights, the rest as is.
    let s3 = work.join("s3");
    make_s3_model(tools, base, &work, &s3)?;

    // The dictionary of the prompts' words (bw loads it whole).
    write_dictionary(base, &prompts.words, &work)?;

    // 3. Baum-Welch counts, one pass, the model unchanged.
    let (utterances, base_loglik_per_frame) = count_alignments(tools, base, request, &work)?;

    // 4. One global MLLR transform and the means it gives, into a whole
    //    model folder (copies: the folder stands alone, e.g. for deployment).
    solve_mllr(tools, &work, &s3)?;
    let hmm_out = copy_base_model(base, out)?;
    let manifest = Manifest {
        base_model: base.dir.canonicalize().unwrap_or_else(|_| base.dir.clone()),
        source: source_name(&request.source),
        sentences: request.prompts.len(),
        aligned: request.prompts.len(),
        audio_s: prompts.audio_s,
        base_loglik_per_frame,
        rejection: Some(request.rejection),
        prompts: request.prompts.clone(),
    };
    write_manifest(&manifest, out)?;
    // The means last: a folder with them is a finished model.
    transform_means(tools, base, &hmm_out, &work)?;
    Ok((manifest, utterances))
}

/// Makes the adapted model folder and its work folder (`enroll/` with
/// `wav/`, `s3/`, `accum/`); returns both, absolute.
fn make_work_folders(request: &EnrollRequest) -> Result<(PathBuf, PathBuf), EnrollError> {
    std::fs::create_dir_all(&request.out).map_err(io_err(&request.out))?;
    // Absolute: the tools run in the work folder.
    let out = request.out.canonicalize().map_err(io_err(&request.out))?;
    let work = out.join("enroll");
    for d in [work.join("wav"), work.join("s3"), work.join("accum")] {
        std::fs::create_dir_all(&d).map_err(io_err(&d))?;
    }
    Ok((out, work))
}

/// What the prompts' files hold: their words and their length.
struct PromptFiles {
    /// The transcripts' words (silences left out).
    words: BTreeSet<String>,
    /// Seconds of audio.
    audio_s: f64,
}

/// Writes each prompt's WAV, the control file and the transcripts.
fn write_prompts(
    work: &Path,
    request: &EnrollRequest,
    audio_in: &[Vec<i16>],
) -> Result<PromptFiles, EnrollError> {
    let (mut fileids, mut transcription) = (String::new(), String::new());
    let mut words = BTreeSet::new();
    let mut audio_s = 0.0;
    for (p, samples) in request.prompts.iter().zip(audio_in) {
        let wav = work.join("wav").join(format!("{}.wav", p.id));
        audio::write_wav(&wav, samples, audio::SAMPLE_RATE).map_err(io_err(&wav))?;
        audio_s += samples.len() as f64 / f64::from(audio::SAMPLE_RATE);
        let t = p.transcript();
        words.extend(t.split(' ').filter(|w| *w != "<sil>").map(str::to_string));
        fileids.push_str(&format!("wav/{}\n", p.id));
        transcription.push_str(&format!("<s> {t} </s> ({})\n", p.id));
    }
    write(&work.join("enroll.fileids"), &fileids)?;
    write(&work.join("enroll.transcription"), &transcription)?;
    Ok(PromptFiles { words, audio_s })
}

/// Step 1: the prompts' features (`sphinx_fe`), with the model's front end.
fn extract_features(tools: &Tools, base: &BaseModel, work: &Path) -> Result<(), EnrollError> {
    let mut fe: Vec<String> = Vec::new();
    for key in ["lowerf", "upperf", "nfilt", "transform", "lifter"] {
        if let Some(v) = base.param(key) {
            fe.extend([format!("-{key}"), v.to_string()]);
        }
    }
    fe.extend(
        [
            "-samprate",
            "16000",
            "-c",
            "enroll.fileids",
            "-di",
            ".",
            "-do",
            ".",
            "-ei",
            "wav",
            "-eo",
            "mfc",
            "-mswav",
            "yes",
        ]
        .map(String::from),
    );
    run_tool(&tools.sphinx_fe, &fe, work, &work.join("sphinx_fe.log"))
}

/// Step 2: the s3 model `bw` reads, in `s3`: a text mdef, the mixture
/// weights from `sendump`, the other files as they are.
fn make_s3_model(
    tools: &Tools,
    base: &BaseModel,
    work: &Path,
    s3: &Path,
) -> Result<(), EnrollError> {
    run_tool(
        &tools.mdef_convert,
        &[
            "-text".into(),
            s(&base.hmm.join("mdef")),
            s(&s3.join("mdef.txt")),
        ],
        work,
        &work.join("mdef_convert.log"),
    )?;
    sendump::convert(&base.hmm.join("sendump"), &s3.join("mixture_weights"))?;
    for f in ["means", "variances", "transition_matrices", "noisedict"] {
        let to = s3.join(f);
        std::fs::copy(base.hmm.join(f), &to).map_err(io_err(&to))?;
    }
    Ok(())
}

/// Writes the dictionary of the prompts' words (`bw` loads it whole);
/// fails naming the words the base dictionary lacks.
fn write_dictionary(
    base: &BaseModel,
    words: &BTreeSet<String>,
    work: &Path,
) -> Result<(), EnrollError> {
    let (lines, missing) =
        crate::speech::model::dictionary_entries(&base.dict, words).map_err(io_err(&base.dict))?;
    if !missing.is_empty() {
        return Err(EnrollError::Words {
            dict: base.dict.clone(),
            words: missing,
        });
    }
    let dict: String = lines.iter().map(|l| format!("{l}\n")).collect();
    write(&work.join("enroll.dict"), &dict)
}

/// `bw`'s arguments: the work folder's files, and the model's features
/// (`feat.params`, else the defaults).
fn bw_args(base: &BaseModel) -> Vec<String> {
    let mut bw: Vec<String> = [
        "-hmmdir",
        "s3",
        "-moddeffn",
        "s3/mdef.txt",
        "-ts2cbfn",
        ".ptm.",
        "-dictfn",
        "enroll.dict",
        "-fdictfn",
        "s3/noisedict",
        "-ctlfn",
        "enroll.fileids",
        "-lsnfn",
        "enroll.transcription",
        "-cepdir",
        ".",
        "-cepext",
        "mfc",
        "-abeam",
        "1e-200",
        "-bbeam",
        "1e-200",
        "-accumdir",
        "accum",
    ]
    .map(String::from)
    .to_vec();
    for (key, default) in [
        ("feat", "1s_c_d_dd"),
        ("svspec", "0-12/13-25/26-38"),
        ("cmn", "batch"),
        ("agc", "none"),
    ] {
        bw.extend([
            format!("-{key}"),
            base.param(key).unwrap_or(default).to_string(),
        ]);
    }
    bw
}

/// Step 3: one pass of Baum-Welch counts (`bw`), the model unchanged;
/// returns its utterances and the base model's log-likelihood per frame.
/// Fails naming the prompts `bw` did not align.
fn count_alignments(
    tools: &Tools,
    base: &BaseModel,
    request: &EnrollRequest,
    work: &Path,
) -> Result<(Vec<BwUtterance>, f64), EnrollError> {
    let bw_log = work.join("bw.log");
    let bw = bw_args(base);
    run_tool(&tools.bw, &bw, work, &bw_log)?;
    let log = std::fs::read_to_string(&bw_log).map_err(io_err(&bw_log))?;
    let utterances = parse_bw_log(&log);
    let not_aligned: Vec<String> = request
        .prompts
        .iter()
        .filter(|p| {
            !utterances
                .iter()
                .any(|u| u.id == p.id && u.loglik_per_frame.is_some())
        })
        .map(|p| p.id.clone())
        .collect();
    if !not_aligned.is_empty() {
        return Err(EnrollError::NotAligned { ids: not_aligned });
    }
    let frames: f64 = utterances.iter().map(|u| f64::from(u.frames)).sum();
    let base_loglik_per_frame = utterances
        .iter()
        .filter_map(|u| u.loglik_per_frame.map(|l| l * f64::from(u.frames)))
        .sum::<f64>()
        / frames.max(1.0);
    Ok((utterances, base_loglik_per_frame))
}

/// Step 4: one global MLLR transform (`mllr_solve`) from the counts.
fn solve_mllr(tools: &Tools, work: &Path, s3: &Path) -> Result<(), EnrollError> {
    run_tool(
        &tools.mllr_solve,
        &[
            "-meanfn".into(),
            s(&s3.join("means")),
            "-varfn".into(),
            s(&s3.join("variances")),
            "-outmllrfn".into(),
            "mllr_matrix".into(),
            "-accumdir".into(),
            "accum".into(),
        ],
        work,
        &work.join("mllr_solve.log"),
    )
}

/// Copies the base model's files but its means, and its dictionary, into
/// the adapted model folder; returns its acoustic model folder.
fn copy_base_model(base: &BaseModel, out: &Path) -> Result<PathBuf, EnrollError> {
    let hmm_out = out.join("en-us");
    std::fs::create_dir_all(&hmm_out).map_err(io_err(&hmm_out))?;
    for f in HMM_FILES.iter().filter(|f| **f != "means") {
        let to = hmm_out.join(f);
        std::fs::copy(base.hmm.join(f), &to).map_err(io_err(&to))?;
    }
    let dict_out = out.join("cmudict-en-us.dict");
    std::fs::copy(&base.dict, &dict_out).map_err(io_err(&dict_out))?;
    Ok(hmm_out)
}

/// Writes the manifest ([`MANIFEST`]) into the adapted model folder.
fn write_manifest(manifest: &Manifest, out: &Path) -> Result<(), EnrollError> {
    let manifest_text = toml::to_string(manifest).map_err(|e| EnrollError::Io {
        path: out.join(MANIFEST),
        source: std::io::Error::other(e),
    })?;
    write(&out.join(MANIFEST), &manifest_text)
}

/// The adapted means (`mllr_transform`), written last: a folder with them
/// is a finished model.
fn transform_means(
    tools: &Tools,
    base: &BaseModel,
    hmm_out: &Path,
    work: &Path,
) -> Result<(), EnrollError> {
    run_tool(
        &tools.mllr_transform,
        &[
            "-inmeanfn".into(),
            s(&base.hmm.join("means")),
            "-outmeanfn".into(),
            s(&hmm_out.join("means")),
            "-mllrmat".into(),
            "mllr_matrix".into(),
        ],
        work,
        &work.join("mllr_transform.log"),
    )
}
