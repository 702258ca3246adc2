#!/usr/bin/env bash
# MLLR speaker adaptation of PocketSphinx's en-us model from enrolment
# sentences synthesized by espeak-ng (measured in docs/speech.md, "Speaker adaptation").
#
# Usage: enroll.sh VOICE SPEED OUTDIR [N]
#   Synthesizes N (default 20) grammar sentences of the paper box with
#   espeak-ng (VOICE, SPEED wpm) at 16 kHz mono, extracts features with
#   sphinx_fe (the model's feat.params), collects counts with SphinxTrain's
#   bw and solves one global MLLR transform with mllr_solve. Writes
#     OUTDIR/mllr_matrix               (for pocketsphinx -mllr)
#     OUTDIR/model/en-us/means         (means transformed by mllr_transform)
#     OUTDIR/model/                    (a --model DIR for `sge speech eval`:
#                                       symlinks to Debian's model + those means)
#   The enrolment sentences are those of Grammar::sentences() with index
#   i % 8 == 2, so they are disjoint from `sge speech eval --stride 4`
#   (indices i % 4 == 0).
# Needs: apt-get install sphinxtrain pocketsphinx sphinxbase-utils espeak-ng sox
set -euo pipefail
VOICE=${1:?usage: enroll.sh VOICE SPEED OUTDIR [N]}
SPEED=${2:?usage: enroll.sh VOICE SPEED OUTDIR [N]}
OUT=${3:?usage: enroll.sh VOICE SPEED OUTDIR [N]}
N=${4:-20}
HERE=$(cd "$(dirname "$0")" && pwd)
MODEL=${SGE_SPHINX_MODEL:-/usr/share/pocketsphinx/model/en-us}
HMM=$MODEL/en-us
ST=/usr/lib/sphinxtrain
for t in "$ST/bw" "$ST/mllr_solve" "$ST/mllr_transform"; do
  [ -x "$t" ] || { echo "missing $t: apt-get install sphinxtrain" >&2; exit 1; }
done
for t in sphinx_fe pocketsphinx_mdef_convert espeak-ng sox python3; do
  command -v $t >/dev/null || { echo "missing $t (apt-get install sphinxbase-utils pocketsphinx espeak-ng sox)" >&2; exit 1; }
done
mkdir -p "$OUT"/wav "$OUT"/hmm "$OUT"/accum
OUT=$(cd "$OUT" && pwd)
cd "$OUT"

# 1. The enrolment sentences (the paper box's grammar, robot "Leo", in the
#    order of Grammar::sentences(), hal/src/speech/grammar/generate.rs).
python3 - "$N" > sentences.txt <<'PY'
import sys
n = int(sys.argv[1])
robot = "Leo"
actions = ["press the button", "move the slider left", "move the slider right",
           "move the switch left", "move the switch right"]
labels = [("open", "open", "open"), ("closed", "closed", "closed"),
          ("song", "a song", "play a song"), ("blue", "blue", "blue"),
          ("white", "white", "white"), ("green", "green", "green"),
          ("red", "red", "red"), ("yellow", "yellow", "yellow")]
s = [f"{robot}, try to {a}" for a in actions]
s += [f"Look {robot}, it's {p}" for _, p, _ in labels]
s += [f"{robot}, try to make it {g}" for _, _, g in labels]
s += [f"Good {robot}", "Good job", "Well done", "No", "Not quite"]
for _, _, g in labels:
    s += [f"{robot}, let's make it {g}", f"Now let's make it {g}"]
s += [f"{robot}, is it {p}?" for _, p, _ in labels]
for a, pa, _ in labels:
    for b, pb, _ in labels:
        if a != b:
            s += [f"Look {robot}, it's {pa}, and it's {pb}", f"Look {robot}, it's {pa} and {pb}"]
picked = [t for i, t in enumerate(s) if i % 8 == 2][:n]
for t in picked:
    print(t)
PY
echo "$(wc -l < sentences.txt) enrolment sentences ($VOICE, $SPEED wpm)"

# 2. Synthesis (as sge_hal::speech::synth::say: espeak-ng, then sox to
#    16 kHz mono 16-bit), the control and transcription files.
: > enroll.fileids; : > enroll.transcription
i=0
while IFS= read -r text; do
  id=$(printf 'enroll%02d' "$i")
  espeak-ng -v "$VOICE" -s "$SPEED" -w wav/$id.raw.wav -- "$text"
  sox wav/$id.raw.wav -r 16000 -c 1 -b 16 -e signed-integer wav/$id.wav
  rm -f wav/$id.raw.wav
  # A comma is a pause in espeak-ng: an explicit silence for the alignment.
  words=$(printf '%s' "$text" | tr 'A-Z' 'a-z' | sed 's/,/ <sil>/g' | tr -d '?.!')
  echo "wav/$id" >> enroll.fileids
  echo "<s> $words </s> ($id)" >> enroll.transcription
  i=$((i + 1))
done < sentences.txt

# 3. Features: the front end of feat.params (sphinx_fe ignores the rest).
grep -E '^-(lowerf|upperf|nfilt|transform|lifter) ' "$HMM/feat.params" > fe.params
sphinx_fe -argfile fe.params -samprate 16000 -c enroll.fileids \
  -di . -do . -ei wav -eo mfc -mswav yes > fe.log 2>&1

# 4. An s3 model bw can read: text mdef, mixture_weights from sendump.
[ -s hmm/mdef.txt ] || pocketsphinx_mdef_convert -text "$HMM/mdef" hmm/mdef.txt > mdef.log 2>&1
[ -s hmm/mixture_weights ] || python3 "$HERE/sendump.py" "$HMM/sendump" hmm/mixture_weights 2> sendump.log
for f in means variances transition_matrices feat.params noisedict; do
  ln -sf "$HMM/$f" hmm/$f
done
# A dictionary of the transcripts' words only (bw loads it whole).
tr ' ' '\n' < enroll.transcription | grep -vE '^(<s>|</s>|<sil>|\(.*\))$' | sort -u > words.txt
awk 'NR==FNR { w[$1] = 1; next } ($1 in w)' words.txt "$MODEL/cmudict-en-us.dict" > enroll.dict
missing=$(awk 'NR==FNR { d[$1] = 1; next } !($1 in d)' enroll.dict words.txt)
[ -z "$missing" ] || { echo "words not in the dictionary: $missing" >&2; exit 1; }

feat=$(sed -n 's/^-feat //p' "$HMM/feat.params")
svspec=$(sed -n 's/^-svspec //p' "$HMM/feat.params")
cmn=$(sed -n 's/^-cmn //p' "$HMM/feat.params")
agc=$(sed -n 's/^-agc //p' "$HMM/feat.params")

# 5. Counts (Baum-Welch, one pass, the model unchanged).
"$ST/bw" -hmmdir hmm -moddeffn hmm/mdef.txt -ts2cbfn .ptm. \
  -feat "$feat" -svspec "$svspec" -cmn "$cmn" -agc "$agc" \
  -dictfn enroll.dict -fdictfn hmm/noisedict \
  -ctlfn enroll.fileids -lsnfn enroll.transcription -cepdir . -cepext mfc \
  -abeam 1e-200 -bbeam 1e-200 -accumdir accum > bw.log 2>&1 || { tail -20 bw.log >&2; exit 1; }
grep -E 'overall>|WARN|ERROR' bw.log | tail -5 || true

# 6. One global MLLR transform, and the means it gives.
"$ST/mllr_solve" -meanfn hmm/means -varfn hmm/variances \
  -outmllrfn mllr_matrix -accumdir accum > mllr_solve.log 2>&1 || { tail -20 mllr_solve.log >&2; exit 1; }
mkdir -p model/en-us
for f in mdef variances transition_matrices feat.params noisedict sendump README; do
  ln -sf "$HMM/$f" model/en-us/$f
done
ln -sf "$MODEL/cmudict-en-us.dict" model/cmudict-en-us.dict
"$ST/mllr_transform" -inmeanfn "$HMM/means" -outmeanfn model/en-us/means \
  -mllrmat mllr_matrix > mllr_transform.log 2>&1 || { tail -20 mllr_transform.log >&2; exit 1; }
echo "wrote $OUT/mllr_matrix and $OUT/model (sge speech eval --model $OUT/model)"
