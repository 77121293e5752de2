// The labelling page's script, a file of its own: the server's Content-Security-Policy runs no inline script.
// Every name from a file (model, demo, folder, error) goes in as text (textContent), never as HTML.
"use strict";
const $ = (id) => document.getElementById(id);
const FILMSTRIP = 9;
let state = null, demo = null, curve = null, frame = 0;

async function api(path, body) {
  const options = body === undefined ? {} :
    {method: "POST", headers: {"Content-Type": "application/json"}, body: JSON.stringify(body)};
  const response = await fetch(path, options);
  const data = await response.json();
  if (!response.ok) throw new Error(data.error || response.statusText);
  return data;
}

function say(text, isError = false) {
  $("status").textContent = text;
  $("status").className = isError ? "error" : "";
}

function labelText(label) {
  if (!label.labelled) return "unlabelled";
  if (label.never) return "never succeeds";
  const end = label.success_ends_frame === null ? "" : ` until frame ${label.success_ends_frame}`;
  return `success from frame ${label.first_success_frame}${end}`;
}

// The list's short form of a label: "12–20" (success on frames 12 to 19), "12–" (to the last frame), "never".
function spanText(label) {
  if (label.never) return "never";
  return `${label.first_success_frame}–${label.success_ends_frame ?? ""}`;
}

function renderDemoList() {
  const list = $("demos");
  list.replaceChildren();
  for (const entry of state.demos) {
    const item = document.createElement("li");
    item.dataset.index = entry.index;
    item.className = demo && demo.index === entry.index ? "current" : "";
    const name = document.createElement("span");
    name.textContent = entry.name;
    const mark = document.createElement("span");
    mark.className = entry.labelled ? "mark" : "mark no";
    mark.textContent = entry.labelled ? "\u2713" : entry.labelled === null ? "?" : "\u2013";
    item.append(name, mark);
    if (entry.label && entry.label.labelled) {
      const span = document.createElement("span");
      span.className = "span";
      span.textContent = spanText(entry.label);
      item.append(span);
    }
    if (entry.doubt) {
      const doubt = document.createElement("span");
      doubt.className = "doubt";
      doubt.textContent = entry.doubt;
      item.append(doubt);
    }
    item.onclick = () => openDemo(entry.index);
    list.append(item);
  }
}

// The list's order is the page's (with a model: the ranking by doubt), so positions and demo indices differ.
const positionOf = (index) => state.demos.findIndex((entry) => entry.index === index);

function openNeighbour(step) {
  const neighbour = state.demos[positionOf(demo.index) + step];
  if (neighbour) openDemo(neighbour.index);
}

async function openDemo(index) {
  const entry = state.demos[positionOf(index)];
  if (!entry) return;
  say(`opening ${entry.name}\u2026`);
  demo = await api(`/api/demo/${index}`);
  curve = state.model ? await api(`/api/demo/${index}/curve`) : null;
  const label = demo.label;
  frame = label.first_success_frame ?? (curve && curve.suggestion !== null ? curve.suggestion : 0);
  $("scrubber").max = demo.frames - 1;
  $("demo-name").textContent = `${demo.name} (${positionOf(index) + 1} of ${state.demos.length})`;
  $("doubt").textContent = entry.doubt ? `the model's doubt: ${entry.doubt}` : "";
  $("read-only").textContent = demo.not_editable || "";
  document.body.dataset.demo = index;
  renderDemoList();
  showFrame(frame);
  say(curve && curve.suggestion !== null && !label.labelled
      ? `the model calls success from frame ${curve.suggestion}: press A to accept it, or find the frame yourself`
      : "");
}

function showFrame(target) {
  frame = Math.max(0, Math.min(demo.frames - 1, target));
  document.body.dataset.frame = frame;
  $("frame").src = `/api/demo/${demo.index}/frame/${frame}`;
  $("scrubber").value = frame;
  const time = demo.times[frame];
  const p = curve ? ` \u00b7 P(success) ${curve.probabilities[frame].toFixed(3)}` : "";
  $("position").textContent = `frame ${frame} of ${demo.frames - 1} \u00b7 ${time.toFixed(2)} s${p}`;
  $("label-text").textContent = labelText(demo.label);
  enableButtons();
  renderFilmstrip();
  drawCurve();
}

const hasStart = (label) => label.labelled && !label.never;

function enableButtons() {
  const locked = Boolean(demo.not_editable), suggested = Boolean(curve && curve.suggestion !== null);
  for (const id of ["mark-success", "mark-never", "clear-label"]) $(id).disabled = locked;
  $("accept-suggestion").disabled = locked || !suggested;
  $("mark-end").disabled = locked || !hasStart(demo.label);
  $("clear-end").disabled = locked || demo.label.success_ends_frame === null;
}

function isSuccess(index) {
  const label = demo.label;
  const end = label.success_ends_frame ?? demo.frames;
  return hasStart(label) && index >= label.first_success_frame && index < end;
}

function renderFilmstrip() {
  const strip = $("filmstrip");
  strip.replaceChildren();
  const start = Math.max(0, Math.min(frame - Math.floor(FILMSTRIP / 2), demo.frames - FILMSTRIP));
  for (let index = start; index < Math.min(demo.frames, start + FILMSTRIP); index++) {
    const figure = document.createElement("figure");
    figure.className = (index === frame ? "current " : "") + (isSuccess(index) ? "success" : "");
    const image = document.createElement("img");
    image.src = `/api/demo/${demo.index}/frame/${index}?thumbnail=1`;
    image.alt = `frame ${index}`;
    const caption = document.createElement("figcaption");
    caption.textContent = index;
    figure.append(image, caption);
    figure.onclick = () => showFrame(index);
    strip.append(figure);
  }
}

function legendItem(className, text) {
  const item = document.createElement("span");
  item.className = className;
  item.textContent = text;
  return item;
}

function drawCurve() {
  const canvas = $("curve"), context = canvas.getContext("2d");
  const width = canvas.width, height = canvas.height, pad = 6;
  const x = (index) => pad + (width - 2 * pad) * (demo.frames > 1 ? index / (demo.frames - 1) : 0);
  const y = (p) => height - pad - (height - 2 * pad) * p;
  context.clearRect(0, 0, width, height);
  const label = demo.label;
  if (hasStart(label)) {
    const end = label.success_ends_frame === null ? width : x(label.success_ends_frame);
    context.fillStyle = "rgba(18, 161, 80, 0.15)";
    context.fillRect(x(label.first_success_frame), 0, end - x(label.first_success_frame), height);
  }
  const legend = [];
  if (curve) {
    context.strokeStyle = getComputedStyle(document.body).getPropertyValue("--threshold");
    context.setLineDash([6, 4]);
    context.beginPath(); context.moveTo(0, y(curve.threshold)); context.lineTo(width, y(curve.threshold)); context.stroke();
    context.setLineDash([]);
    context.strokeStyle = getComputedStyle(document.body).getPropertyValue("--model");
    context.lineWidth = 2;
    context.beginPath();
    curve.probabilities.forEach((p, index) => index ? context.lineTo(x(index), y(p)) : context.moveTo(x(index), y(p)));
    context.stroke();
    context.lineWidth = 1;
    if (curve.suggestion !== null) {
      context.fillStyle = getComputedStyle(document.body).getPropertyValue("--suggest");
      context.fillRect(x(curve.suggestion) - 2, 0, 4, height);
    }
    legend.push(legendItem("model", `\u2501 ${state.model.name}: P(success)`),
                legendItem("threshold", `\u2505 threshold ${curve.threshold.toFixed(3)}`),
                legendItem("suggestion", "\u2503 model's first success frame"));
  }
  legend.push(legendItem("success", "\u2588 your label: success"));
  $("legend").replaceChildren(...legend);
  context.fillStyle = "#1d2330";
  context.fillRect(x(frame) - 1, 0, 2, height);
  canvas.dataset.drawn = curve ? "curve" : "labels";
}

async function mark(body, text) {
  if (demo.not_editable) { say(demo.not_editable, true); return; }
  const marked = demo;  // the user may have moved on to the next demo before the answer comes
  try {
    const answer = await api(`/api/demo/${marked.index}/label`, body);
    marked.label = answer.label;
    state.demos = answer.demos;
    renderDemoList();
    if (demo === marked) showFrame(frame);
    say(`saved: ${marked.name} ${text}`);
  } catch (error) {
    say(`not saved: ${error.message}`, true);
  }
}

// A new start keeps the end already marked when it still comes after it.
const markSuccess = () => {
  const end = demo.label.success_ends_frame;
  const kept = hasStart(demo.label) && end !== null && end > frame ? end : null;
  mark({first_success_frame: frame, success_ends_frame: kept}, labelText({labelled: true, never: false,
       first_success_frame: frame, success_ends_frame: kept}));
};
const endSuccess = (end) => {
  if (!hasStart(demo.label)) { say("mark where success starts first (S), then where it ends (E)", true); return; }
  const label = {labelled: true, never: false, first_success_frame: demo.label.first_success_frame,
                 success_ends_frame: end};
  mark({first_success_frame: label.first_success_frame, success_ends_frame: end}, labelText(label));
};
const markEnd = () => endSuccess(frame);
const clearEnd = () => endSuccess(null);
const markNever = () => mark({never: true}, "never succeeds");
const clearLabel = () => mark({first_success_frame: null}, "unlabelled");
const acceptSuggestion = () => {
  if (!curve || curve.suggestion === null) return;
  showFrame(curve.suggestion);
  markSuccess();
};

$("previous-frame").onclick = () => showFrame(frame - 1);
$("next-frame").onclick = () => showFrame(frame + 1);
$("previous-demo").onclick = () => openNeighbour(-1);
$("next-demo").onclick = () => openNeighbour(1);
$("mark-success").onclick = markSuccess;
$("mark-never").onclick = markNever;
$("clear-label").onclick = clearLabel;
$("mark-end").onclick = markEnd;
$("clear-end").onclick = clearEnd;
$("accept-suggestion").onclick = acceptSuggestion;
$("scrubber").oninput = (event) => showFrame(Number(event.target.value));
$("curve").onclick = (event) => {
  const box = event.target.getBoundingClientRect();
  showFrame(Math.round((event.clientX - box.left) / box.width * (demo.frames - 1)));
};
$("jump").onkeydown = (event) => {
  if (event.key === "Enter") { showFrame(Number(event.target.value)); event.target.blur(); event.preventDefault(); }
  event.stopPropagation();
};

document.addEventListener("keydown", (event) => {
  if (!demo || event.target.tagName === "INPUT" && event.target.type !== "range" || event.ctrlKey || event.metaKey) return;
  const step = event.shiftKey ? 10 : 1;
  const actions = {
    ArrowLeft: () => showFrame(frame - step), ArrowRight: () => showFrame(frame + step),
    Home: () => showFrame(0), End: () => showFrame(demo.frames - 1),
    s: markSuccess, e: markEnd, l: clearEnd, n: markNever, a: acceptSuggestion, Backspace: clearLabel,
    "]": () => openNeighbour(1), Enter: () => openNeighbour(1), "[": () => openNeighbour(-1),
    g: () => $("jump").focus(),
  };
  const action = actions[event.key.length === 1 ? event.key.toLowerCase() : event.key];
  if (action) { event.preventDefault(); action(); }
});

(async () => {
  try {
    state = await api("/api/state");
    $("folder").textContent = `${state.folder} (${state.format})`;
    $("model-name").textContent = state.model ? `model: ${state.model.name}` : "";
    if (state.read_only) $("read-only").textContent = state.read_only;
    const first = state.demos.find((entry) => entry.editable && entry.labelled === false);
    await openDemo((first || state.demos[0]).index);
    document.body.dataset.ready = "1";
  } catch (error) {
    say(`cannot load the demos: ${error.message}`, true);
  }
})();
