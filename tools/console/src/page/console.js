// sge console: the teacher's page. Plain JavaScript, no build step.
// State arrives over server-sent events (/api/events); the teacher's acts go
// out as small JSON POSTs (/api/say, /api/feedback, /api/point, /api/audio).
"use strict";

const NS = "http://www.w3.org/2000/svg";
let info = null;           // /api/box
let lastCue = null;        // {cue, target_object, duration_ms}
let expressionTimer = null;
let activeCompletion = -1;

const $ = (id) => document.getElementById(id);

function el(name, attrs, text) {
  const e = name.startsWith("svg:") ? document.createElementNS(NS, name.slice(4)) : document.createElement(name);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
  if (text !== undefined) e.textContent = text;
  return e;
}

async function post(path, body, contentType) {
  $("say-error").textContent = "";
  try {
    const r = await fetch(path, {
      method: "POST",
      headers: { "Content-Type": contentType || "application/json" },
      body: contentType ? body : JSON.stringify(body),
    });
    const j = await r.json().catch(() => ({}));
    if (!r.ok) $("say-error").textContent = j.error || ("HTTP " + r.status);
    return r.ok;
  } catch (e) {
    $("say-error").textContent = "the console is not reachable: " + e;
    return false;
  }
}

function say(text) { return post("/api/say", { text }); }

// ---------------------------------------------------------------- the face
// SGE-SPEC R8 / Table 1: gaze (where Leo looks), expressions (2–3 s, then
// neutral) and head gestures (nod, shake).
const EXPRESSIONS = {
  neutral:   { brows: ["M55 68 Q72 60 88 68", "M112 68 Q128 60 145 68"], mouth: "M75 140 Q100 150 125 140", ears: "" },
  happy:     { brows: ["M55 64 Q72 54 88 64", "M112 64 Q128 54 145 64"], mouth: "M70 132 Q100 175 130 132", ears: "ears-up" },
  sad:       { brows: ["M55 62 Q72 68 88 74", "M112 74 Q128 68 145 62"], mouth: "M75 150 Q100 132 125 150", ears: "ears-down" },
  surprise:  { brows: ["M55 56 Q72 42 88 56", "M112 56 Q128 42 145 56"], mouth: "M88 140 Q100 175 112 140 Q100 125 88 140", ears: "ears-up" },
  concentration: { brows: ["M55 74 Q72 70 88 78", "M112 78 Q128 70 145 74"], mouth: "M80 142 L120 142", ears: "ears-down" },
  confusion: { brows: ["M55 60 Q72 50 88 64", "M112 74 Q128 70 145 72"], mouth: "M75 145 Q88 135 100 145 Q112 155 125 145", ears: "" },
};
const CUE_EXPRESSION = {
  Happy: "happy", NodHappy: "happy", Sad: "sad", Surprise: "surprise",
  Concentration: "concentration", Confusion: "confusion",
};
const CUE_WORDS = {
  LookAtObject: "looks at", GazeFollowHuman: "follows you with its eyes", LookToHuman: "looks to you",
  GlanceToHuman: "glances at you", EyeContact: "makes eye contact: ready", Nod: "nods", Shake: "shakes its head",
  NodHappy: "nods, happy", Confusion: "is confused", Surprise: "is surprised", Concentration: "concentrates",
  Happy: "is happy", Sad: "is sad", Blink: "blinks", GazeShift: "shifts its gaze", BodyMotion: "moves",
};

function setExpression(name) {
  const x = EXPRESSIONS[name] || EXPRESSIONS.neutral;
  $("brow-left").setAttribute("d", x.brows[0]);
  $("brow-right").setAttribute("d", x.brows[1]);
  $("mouth").setAttribute("d", x.mouth);
  $("face").setAttribute("class", x.ears);
  $("face").dataset.expression = name;
}

function lookAt(dx, dy) {
  for (const [id, cx] of [["pupil-left", 72], ["pupil-right", 128]]) {
    $(id).setAttribute("cx", cx + dx);
    $(id).setAttribute("cy", 90 + dy);
  }
}

function objectInfo(name) {
  return info ? info.objects.find((o) => o.name === name) : undefined;
}

function showCue(c) {
  if (!c || !c.cue) return;
  lastCue = c;
  const cue = c.cue;
  $("cue").textContent = cue;
  $("cue").dataset.cue = cue;
  const target = c.target_object || "";
  $("gaze").dataset.target = target;
  $("gaze").textContent = (CUE_WORDS[cue] || cue) + (target ? " the " + target : "");
  // Gaze: at an object (left/right by its x position), else at the teacher.
  if (cue === "LookAtObject" && objectInfo(target)) {
    const x = objectInfo(target).location_mm[0];
    lookAt(Math.max(-7, Math.min(7, x / 30)), 3);
  } else if (["EyeContact", "LookToHuman", "GlanceToHuman", "GazeFollowHuman", "Nod", "Shake", "NodHappy"].includes(cue)) {
    lookAt(0, 0);
  } else if (cue === "GazeShift") {
    lookAt((Math.random() - 0.5) * 10, (Math.random() - 0.5) * 4);
  }
  if (cue === "Blink") {
    for (const id of ["pupil-left", "pupil-right"]) $(id).setAttribute("r", 1);
    setTimeout(() => { for (const id of ["pupil-left", "pupil-right"]) $(id).setAttribute("r", 6); }, 150);
  }
  const head = $("head");
  if (cue === "Nod" || cue === "NodHappy" || cue === "Shake") {
    head.classList.remove("nod", "shake");
    void head.getBoundingClientRect(); // restart the animation
    head.classList.add(cue === "Shake" ? "shake" : "nod");
  }
  if (CUE_EXPRESSION[cue]) {
    setExpression(CUE_EXPRESSION[cue]);
    clearTimeout(expressionTimer);
    expressionTimer = setTimeout(() => setExpression("neutral"), c.duration_ms > 0 ? c.duration_ms : 2500);
  }
  drawBelief(window.lastBelief);
}

// ------------------------------------------------------------- the box
const SCALE = 1.0; // mm → SVG units (the box frame is ±250 mm)
function cssColour(v) {
  const ok = ["red", "blue", "green", "yellow", "white", "orange", "purple", "black"];
  return ok.includes(v) ? v : null;
}

function matchObject(percepts) {
  if (!info) return null;
  return info.objects.find((o) => o.constants.length > 0 && o.constants.every(([k, v]) => percepts[k] === v)) || null;
}

function drawBelief(b) {
  window.lastBelief = b;
  const svg = $("belief");
  svg.replaceChildren();
  if (!b || !b.beliefs) {
    svg.append(el("svg:text", { x: -240, y: 0 }, "no belief state yet (is the core running?)"));
    return;
  }
  const gazed = lastCue && lastCue.cue === "LookAtObject" ? lastCue.target_object : "";
  let spare = 0;
  for (const belief of b.beliefs) {
    const p = belief.percepts || {};
    const o = matchObject(p);
    let x, y;
    if (o) { x = o.location_mm[0] * SCALE; y = -o.location_mm[1] * SCALE * 0.6; }
    else { x = -230 + spare * 90; y = 95; spare += 1; }
    const name = o ? o.name : (p.type || ("#" + belief.belief_id));
    const g = el("svg:g", { class: "obj" + (name === gazed ? " gazed" : "") + (belief.stale ? " stale" : ""),
      "data-object": name, transform: `translate(${x},${y})` });
    const state = Object.entries(p).filter(([k]) => !(o && o.constants.some(([ck]) => ck === k)) && k !== "location");
    const fill = cssColour(p.color) || (p.state === "open" ? "#cfe" : "#eef");
    g.append(el("svg:rect", { x: -42, y: -28, width: 84, height: 56, rx: 8, fill }));
    g.append(el("svg:text", { x: -36, y: -10 }, name));
    state.slice(0, 2).forEach(([k, v], i) => g.append(el("svg:text", { x: -36, y: 8 + i * 15 }, `${k}=${v}`)));
    if (o) {
      g.addEventListener("click", () => pointAt(o.name));
      g.append(el("svg:title", {}, "point at the " + o.name));
    }
    svg.append(g);
  }
}

function drawWorld(frame, sound) {
  const svg = $("world");
  svg.replaceChildren();
  const bodies = frame && frame.bodies ? frame.bodies : [];
  if (bodies.length === 0) svg.append(el("svg:text", { x: -240, y: 0 }, "no motion-capture frame yet"));
  for (const body of bodies) {
    const [tx, ty, tz] = body.translation_mm;
    const rx = body.euler_xyz_rad ? body.euler_xyz_rad[0] : 0;
    const g = el("svg:g", { class: "obj", "data-body": body.name, transform: `translate(${tx},${-ty * 0.6})` });
    g.append(el("svg:rect", { x: -30, y: -18, width: 60, height: 36, rx: 4,
      fill: body.valid ? (rx > 0.5 ? "#cfe" : "#eee") : "#fcc" }));
    g.append(el("svg:text", { x: -26, y: -2 }, body.name + (body.valid ? "" : " ?")));
    g.append(el("svg:text", { x: -26, y: 13 }, `x ${tx.toFixed(0)} z ${tz.toFixed(0)}`));
    svg.append(g);
  }
  if (sound) {
    svg.append(el("svg:text", { x: 120, y: 105 }, sound.playing ? "♪ playing" : `silent (${sound.level_db.toFixed(0)} dB)`));
  }
}
let world = null, sound = null;

// ------------------------------------------------------- learner, tasks
function showLearner(e, tasks) {
  if (!e) return;
  $("novelty").value = e.novelty; $("novelty-v").textContent = (+e.novelty).toFixed(2);
  $("mastery").value = e.mastery; $("mastery-v").textContent = (+e.mastery).toFixed(2);
  if (e.behavior && e.behavior !== "None") $("behavior").textContent = e.behavior;
  if (e.kind === "ActionCompleted" && e.action) $("last-action").textContent = e.action;
  if (tasks) showTasks(tasks);
}

function showTasks(tasks) {
  const ol = $("tasks");
  ol.replaceChildren();
  for (const t of tasks) {
    const labels = t.labels.length ? " “" + t.labels.join("”, “") + "”" : "";
    const tries = t.attempts ? ` ${t.successes}/${t.attempts} attempts` : "";
    ol.append(el("li", { "data-task": t.id }, `#${t.id}${labels}${tries}`));
  }
}

// ------------------------------------------------------------ transcript
function transcriptLine(entry) {
  const p = entry.payload || {};
  if (entry.who === "teacher") {
    return el("li", { class: "teacher", "data-who": "teacher" }, "You: " + p.text);
  }
  const act = p.act || {};
  let heard;
  switch (act.kind) {
    case "DidNotParse": heard = "did not parse"; break;
    case "ActionSuggestion": heard = "suggestion " + act.action; break;
    case "TaskLabel": heard = "label " + (act.labels || []).join(", "); break;
    case "TaskTest": heard = "test " + (act.labels || []).join(", "); break;
    case "PositiveFeedback": heard = "positive feedback"; break;
    case "NegativeFeedback": heard = "negative feedback"; break;
    case "Point": heard = "pointing at " + act.point_target; break;
    default: heard = act.kind || "?";
  }
  const li = el("li", { class: "robot" + (act.kind === "DidNotParse" ? " dnp" : ""), "data-who": "robot", "data-kind": act.kind || "" },
    `Leo heard “${p.text}” → ${heard}`);
  return li;
}

function addTranscript(entry) {
  const ol = $("transcript");
  ol.prepend(transcriptLine(entry));
  while (ol.children.length > 200) ol.lastChild.remove();
}

// ----------------------------------------------------------- the events
function apply(e) {
  switch (e.type) {
    case "snapshot":
      drawBelief(e.belief);
      world = e.world; sound = e.sound; drawWorld(world, sound);
      showCue(e.cue);
      showLearner(e.drives, e.tasks);
      if (e.command && e.command.action) $("last-action").textContent = e.command.action;
      $("transcript").replaceChildren();
      for (const t of e.transcript || []) addTranscript(t);
      if (e.graph) { graph = e.graph; showLink(); }
      break;
    case "graph": graph = { connected: e.connected, why: e.why }; showLink(); break;
    case "belief": drawBelief(e.payload); break;
    case "world": world = e.payload; drawWorld(world, sound); break;
    case "sound": sound = e.payload; drawWorld(world, sound); break;
    case "cue": showCue(e.payload); break;
    case "learner": showLearner(e.payload, e.tasks); break;
    case "command": $("last-action").textContent = e.payload.action + " (acting)"; break;
    case "transcript": addTranscript(e); break;
    case "problem": $("say-error").textContent = `a bad sample on ${e.topic}: ${e.problems.join("; ")}`; break;
    default: break;
  }
}

// The status in the header: "live" only while the event stream is open AND
// the graph hears the page; "not connected" (with the reason as a tooltip)
// while nothing of the graph reads what the teacher sends.
let streamOpen = false;
let graph = { connected: null, why: "" };

function showLink() {
  const link = $("link");
  if (!streamOpen) {
    link.dataset.state = "lost"; link.textContent = "reconnecting…"; link.title = "";
  } else if (graph.connected === false) {
    link.dataset.state = "disconnected"; link.textContent = "not connected"; link.title = graph.why;
  } else if (graph.connected === true) {
    link.dataset.state = "live"; link.textContent = "live"; link.title = "";
  } else {
    link.dataset.state = "connecting"; link.textContent = "connecting…"; link.title = "";
  }
}

function connect() {
  const es = new EventSource("/api/events");
  es.onopen = () => { streamOpen = true; showLink(); };
  es.onerror = () => { streamOpen = false; showLink(); };
  es.onmessage = (m) => { try { apply(JSON.parse(m.data)); } catch (err) { console.error(err); } };
}

// ---------------------------------------------- the sentence box, suggestions
function completions(text) {
  const q = text.trim().toLowerCase();
  if (!info || q.length === 0) return [];
  const words = q.split(/\s+/);
  return info.sentences.filter((s) => {
    const t = s.text.toLowerCase();
    return t.startsWith(q) || words.every((w) => t.includes(w));
  }).slice(0, 8);
}

function showCompletions() {
  const ul = $("completions");
  ul.replaceChildren();
  activeCompletion = -1;
  for (const s of completions($("say-input").value)) {
    const li = el("li", { "data-text": s.text }, s.text);
    li.addEventListener("mousedown", (ev) => { ev.preventDefault(); $("say-input").value = s.text; ul.replaceChildren(); });
    ul.append(li);
  }
}

function pointAt(object) { return post("/api/point", { object }); }

async function setup() {
  const r = await fetch("/api/box");
  if (r.status === 401) {
    $("link").dataset.state = "disconnected";
    $("link").textContent = "no token";
    $("say-error").textContent = "This page needs the console's token: open the URL with ?token= " +
      "that sge console printed when it started (a new token every run).";
    return;
  }
  info = await r.json();
  $("robot-name").textContent = info.robot;
  $("box-name").textContent = "box: " + info.name;
  $("good-job").textContent = info.positive;
  $("no").textContent = info.negative;
  const groups = {};
  for (const s of info.sentences) (groups[s.kind] = groups[s.kind] || []).push(s);
  const names = { action_suggestion: "Try an action", task_label: "Name what happened", task_test: "Ask for a goal",
    feedback: "Feedback", pre_label: "Announce a goal", query: "Ask" };
  for (const kind of ["action_suggestion", "task_label", "task_test", "pre_label", "query"]) {
    if (!groups[kind]) continue;
    $("suggestions").append(el("p", { class: "kind" }, names[kind] || kind));
    // Multi-label sentences make the list long: one-label sentences only.
    for (const s of groups[kind].filter((s) => !/ and /.test(s.text))) {
      const b = el("button", { class: "suggestion", "data-text": s.text, "data-kind": kind, "data-action": s.action }, s.text);
      b.addEventListener("click", () => say(s.text));
      $("suggestions").append(b);
    }
  }
  $("suggestions").append(el("p", { class: "kind" }, "Point at"));
  for (const o of info.objects) {
    const b = el("button", { class: "suggestion point", "data-object": o.name }, o.name);
    b.addEventListener("click", () => pointAt(o.name));
    $("suggestions").append(b);
  }
  $("good-job").addEventListener("click", () => post("/api/feedback", { kind: "positive" }));
  $("no").addEventListener("click", () => post("/api/feedback", { kind: "negative" }));
  const input = $("say-input");
  input.addEventListener("input", showCompletions);
  input.addEventListener("keydown", (ev) => {
    const items = [...$("completions").children];
    if (ev.key === "ArrowDown" || ev.key === "ArrowUp") {
      ev.preventDefault();
      if (items.length === 0) return;
      activeCompletion = (activeCompletion + (ev.key === "ArrowDown" ? 1 : items.length - 1)) % items.length;
      items.forEach((li, i) => li.classList.toggle("active", i === activeCompletion));
    } else if (ev.key === "Tab" && items.length > 0) {
      ev.preventDefault();
      input.value = items[Math.max(0, activeCompletion)].dataset.text;
      $("completions").replaceChildren();
    } else if (ev.key === "Enter" && activeCompletion >= 0 && items[activeCompletion]) {
      input.value = items[activeCompletion].dataset.text;
    }
  });
  $("say-form").addEventListener("submit", async (ev) => {
    ev.preventDefault();
    $("completions").replaceChildren();
    if (await say(input.value)) input.value = "";
  });
  if (info.audio) setupTalk();
  connect();
}

// --------------------------------------------------------- push-to-talk
// Hold the button: the microphone is recorded, resampled to 16 kHz mono
// 16-bit, and sent to the recognizer when the button is released.
function setupTalk() {
  const b = $("talk");
  b.disabled = false;
  b.title = "hold and speak; release to send";
  let rec = null;
  const MAX_SECONDS = 15;
  async function start() {
    if (rec) return;
    try {
      const stream = await navigator.mediaDevices.getUserMedia({ audio: { channelCount: 1 } });
      const ctx = new AudioContext();
      const src = ctx.createMediaStreamSource(stream);
      const proc = ctx.createScriptProcessor(4096, 1, 1);
      const chunks = [];
      proc.onaudioprocess = (ev) => chunks.push(new Float32Array(ev.inputBuffer.getChannelData(0)));
      src.connect(proc); proc.connect(ctx.destination);
      rec = { stream, ctx, proc, chunks, timer: setTimeout(stop, MAX_SECONDS * 1000) };
      b.classList.add("recording"); b.textContent = "Listening… (release to send)";
    } catch (e) {
      $("say-error").textContent = "no microphone: " + e;
    }
  }
  async function stop() {
    if (!rec) return;
    const r = rec; rec = null;
    clearTimeout(r.timer);
    r.proc.disconnect(); r.stream.getTracks().forEach((t) => t.stop());
    const rate = r.ctx.sampleRate;
    await r.ctx.close();
    b.classList.remove("recording"); b.textContent = "Hold to talk";
    const n = r.chunks.reduce((a, c) => a + c.length, 0);
    const all = new Float32Array(n);
    let off = 0;
    for (const c of r.chunks) { all.set(c, off); off += c.length; }
    const outLen = Math.min(Math.floor(n * 16000 / rate), MAX_SECONDS * 16000);
    const pcm = new Int16Array(outLen);
    for (let i = 0; i < outLen; i++) {
      const x = i * rate / 16000, j = Math.floor(x), f = x - j;
      const v = (all[j] || 0) * (1 - f) + (all[j + 1] || 0) * f;
      pcm[i] = Math.max(-32768, Math.min(32767, Math.round(v * 32767)));
    }
    if (outLen > 0) await post("/api/audio", pcm.buffer, "application/octet-stream");
  }
  b.addEventListener("mousedown", start);
  b.addEventListener("touchstart", (e) => { e.preventDefault(); start(); });
  for (const ev of ["mouseup", "mouseleave", "touchend"]) b.addEventListener(ev, stop);
}

setup().catch((e) => { $("say-error").textContent = "cannot load the box: " + e; });
