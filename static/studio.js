// The studio page: the viser scene in a frame, and forms that call the HTTP API.
// The page shows the studio's shared selection (GET/PUT /api/selection) and hears of every change
// through server-sent events (/api/events), so it and the 3D panel always show the same state.
"use strict";

const $ = (id) => document.getElementById(id);
const state = {
  config: null, // GET /api/config
  selection: { recording_id: null, parameters: {}, result_id: null, version: -1 },
  recordings: [],
  blocked: null, // why the actions are disabled (e.g. a failed upload), or null
  errors: {}, // field key -> message
  history: [], // the selected recording's optimizations (GET .../history)
};

// The fields of the optimize form, in order; their defaults, units and ranges come from /api/config.
const FORM_KEYS = ["rho_min", "rho_max", "lambda", "constraint"];

// Download formats: a new format (e.g. MCAP) is one more entry.
const EXPORT_FORMATS = [
  { label: "trajectory CSV", file: "trajectory.csv", rate: true },
  { label: "trajectory MCAP (ROS 2)", file: "trajectory.mcap", rate: true },
  { label: "report JSON", file: "report.json", rate: false },
];

function status(text, isError = false) {
  const el = $("status");
  el.textContent = text;
  el.className = isError ? "error" : "";
}

async function api(path, options = {}) {
  const response = await fetch(path, options);
  const body = response.headers.get("content-type")?.includes("json") ? await response.json() : await response.text();
  if (!response.ok) {
    throw new Error(typeof body === "object" && body.detail ? body.detail : `HTTP ${response.status}`);
  }
  return body;
}

const enc = encodeURIComponent;
const recordingName = (id) => state.recordings.find((e) => e.id === id)?.name || id;

// ------------------------------------------------------------------ parameters

function spec(key) {
  return state.config.parameters.find((p) => p.key === key);
}

function display(p) {
  // How the page shows a parameter: its display unit and valid range in it, else SI.
  // min and max are the declaration's valid range; the slider's drawn range is only a hint.
  if (p.display) return { scale: p.display.scale, unit: p.display.unit, min: p.display.min, max: p.display.max };
  return { scale: 1, unit: p.unit, min: p.min, max: p.max };
}

function buildFields() {
  const box = $("parameter-fields");
  box.replaceChildren();
  for (const key of FORM_KEYS) {
    const p = spec(key);
    const label = document.createElement("label");
    label.title = p.help;
    let input;
    if (p.choices) {
      input = document.createElement("select");
      for (const choice of p.choices) input.append(new Option(choice, choice));
      label.append(`${key} `, input);
    } else {
      const d = display(p);
      input = document.createElement("input");
      input.type = "text";
      input.inputMode = "decimal";
      label.append(`${key}${d.unit ? ` [${d.unit}]` : ""} `, input);
      label.title = `${p.help}; ${d.min}-${d.max}${d.unit ? " " + d.unit : ""}; Enter or leaving the field applies it, ` +
        "the slider applies while you drag";
      label.append(buildSlider(key, p, input));
    }
    input.name = key;
    input.dataset.key = key;
    const error = document.createElement("span");
    error.className = "field-error";
    error.id = `error-${key}`;
    label.append(error);
    box.append(label);
    // A value applies on Enter or when the field loses focus, never on every keystroke; Enter does not
    // also submit the form (Optimize is its own action).
    input.addEventListener("change", () => applyField(key));
    input.addEventListener("keydown", (event) => {
      if (event.key === "Enter") { event.preventDefault(); applyField(key); }
    });
  }
  showParameters(Object.fromEntries(state.config.parameters.map((p) => [p.key, p.default])));
}

// ------------------------------------------------------------------ live sliders

// A slider beside each numeric field applies its value while it is dragged: at most one PUT is in
// flight and only the newest value waits behind it, so a fast drag never builds a backlog; the
// scene re-optimizes with each value it receives (the newest wins there too).
const live = { inFlight: false, pending: null, dragging: null };

function sliderScale(p) {
  // (to slider, from slider): linear in the display unit, or log10 for lambda (0 has no log: the floor)
  if (p.display) return { min: p.display.slider[0], max: p.display.slider[1], step: p.display.slider[2],
    to: (si) => si * p.display.scale, from: (v) => v / p.display.scale };
  const low = p.min > 0 ? Math.log10(p.min) : -12, high = p.max > 0 ? Math.log10(p.max) : 0;
  return { min: Math.max(low, -12), max: high, step: 0.1, to: (si) => (si > 0 ? Math.log10(si) : -12), from: (v) => 10 ** v };
}

function buildSlider(key, p, field) {
  const scale = sliderScale(p);
  const slider = document.createElement("input");
  slider.type = "range";
  slider.className = "live-slider";
  slider.dataset.slider = key;
  Object.assign(slider, { min: scale.min, max: scale.max, step: scale.step });
  slider.setAttribute("aria-label", `${key} (applies while you drag)`);
  slider.addEventListener("pointerdown", () => { live.dragging = key; });
  slider.addEventListener("pointerup", () => { live.dragging = null; });
  slider.addEventListener("input", () => {
    const si = scale.from(Number(slider.value));
    field.value = String(+(p.display ? si * p.display.scale : si).toPrecision(4));
    sendLive(key);
  });
  return slider;
}

function showSlider(key, si) {
  const slider = document.querySelector(`[data-slider="${key}"]`);
  if (!slider || live.dragging === key) return; // never move a slider under the user's pointer
  const value = sliderScale(spec(key)).to(si);
  // The drawn range is a hint: it widens to show a valid value beyond it (as the 3D panel's slider does).
  if (value < +slider.min) slider.min = String(value);
  if (value > +slider.max) slider.max = String(value);
  slider.value = String(value);
}

async function sendLive(key) {
  const values = checkedParameters();
  if (!values) { status(state.errors[key] || Object.values(state.errors)[0], true); return; }
  applied[key] = document.querySelector(`[data-key="${key}"]`).value;
  live.pending = { [key]: values[key] };
  if (live.inFlight) return; // the newest value goes when the one in flight is answered
  live.inFlight = true;
  try {
    while (live.pending) {
      const parameters = live.pending;
      live.pending = null;
      try {
        await api("/api/selection", { method: "PUT", headers: { "Content-Type": "application/json" },
          body: JSON.stringify({ parameters }) });
        status(`${key} ${document.querySelector(`[data-key="${key}"]`).value}: optimizing ` +
          `${recordingName(state.selection.recording_id) || ""}`.trim());
      } catch (error) { $(`error-${key}`).textContent = error.message; status(error.message, true); }
    }
  } finally { live.inFlight = false; }
}

function numberText(value) {
  // As both faces write a parameter: 1e-5, not 0.00001; 5, not 5.000000
  const text = String(+value.toPrecision(6));
  return Math.abs(value) > 0 && Math.abs(value) < 1e-3 ? (+value.toPrecision(3)).toExponential() : text;
}

function fieldValue(key) {
  // The field's value in SI units, or throws an Error in the field's own unit.
  const p = spec(key);
  const input = document.querySelector(`[data-key="${key}"]`);
  if (p.choices) return input.value;
  const d = display(p);
  const text = input.value.trim();
  const number = Number(text);
  if (text === "" || !Number.isFinite(number)) throw new Error(`${key} must be a number, got "${text}"`);
  const refusal = displayRefusal(p, d, number);
  if (refusal) throw new Error(refusal);
  return number / d.scale;
}

function displayRefusal(p, d, number) {
  // The words of ParameterSpec.display_refusal on the server: the 3D panel refuses in the same words.
  const unit = d.unit ? ` ${d.unit}` : "";
  const low = d.min != null && (number < d.min || (p.min_exclusive && number <= d.min));
  if (!low && (d.max == null || number <= d.max)) return null;
  let valid;
  if (d.min != null && d.max != null) valid = `${p.min_exclusive ? "greater than" : "between"} ${d.min} and ${d.max}`;
  else if (d.min != null) valid = `${p.min_exclusive ? "greater than" : "at least"} ${d.min}`;
  else valid = `at most ${d.max}`;
  return `${p.key} must be ${valid}${unit}, got ${number}${unit}`;
}

function checkedParameters() {
  const values = {};
  state.errors = {};
  for (const key of FORM_KEYS) {
    try { values[key] = fieldValue(key); } catch (error) { state.errors[key] = error.message; }
  }
  for (const [low, high] of [["rho_min", "rho_max"], ["rho_min_rot", "rho_max_rot"]]) {
    if (values[low] == null || values[high] == null || values[high] >= values[low]) continue;
    const d = display(spec(high));
    const shown = (si) => `${+(si * d.scale).toPrecision(12)} ${d.unit}`;
    state.errors[high] = `${high} (${shown(values[high])}) must not be smaller than ${low} (${shown(values[low])})`;
  }
  for (const key of FORM_KEYS) $(`error-${key}`).textContent = state.errors[key] || "";
  return Object.keys(state.errors).length ? null : values;
}

const applied = {}; // key -> the text last applied (Enter then blur applies once)

async function applyField(key) {
  const text = document.querySelector(`[data-key="${key}"]`).value;
  if (applied[key] === text) return;
  applied[key] = text;
  const values = checkedParameters();
  if (!values) { status(state.errors[key] || Object.values(state.errors)[0], true); return; }
  try {
    await api("/api/selection", {
      method: "PUT", headers: { "Content-Type": "application/json" }, body: JSON.stringify({ parameters: { [key]: values[key] } }),
    });
    const id = state.selection.recording_id;
    status(id ? `${key} set: the scene re-optimizes ${recordingName(id)}` : `${key} set for the next optimization`);
    if (values[key] !== undefined && !spec(key).choices) showSlider(key, values[key]);
  } catch (error) { $(`error-${key}`).textContent = error.message; status(error.message, true); }
}

function showParameters(parameters) {
  for (const key of FORM_KEYS) {
    if (!(key in parameters)) continue;
    const input = document.querySelector(`[data-key="${key}"]`);
    if (document.activeElement === input) continue; // never overwrite what the user is typing
    const p = spec(key);
    if (!p.choices) showSlider(key, parameters[key]);
    if (live.dragging === key) continue; // the field shows the value being dragged
    input.value = p.choices ? parameters[key] : numberText(parameters[key] * display(p).scale);
    applied[key] = input.value;
    $(`error-${key}`).textContent = "";
  }
}

// ------------------------------------------------------------------ selection

function applySelection(selection, fresh = false) {
  // Answers to PUT /api/selection and the server-sent events come on different connections, so an
  // answer can arrive after the event of a newer change (the scene has meanwhile shown its result):
  // the page keeps the newest selection by its version. A new event stream starts afresh (a
  // restarted studio counts its versions from 0 again).
  if (!fresh && selection.version < state.selection.version) { updateActions(); return; }
  // After a failed upload the actions stay disabled until a recording is chosen (here or in the scene).
  if (state.blocked && selection.recording_id !== state.selection.recording_id) state.blocked = null;
  state.selection = selection;
  for (const li of document.querySelectorAll("#recordings li")) {
    li.classList.toggle("selected", li.dataset.id === selection.recording_id);
  }
  showParameters(selection.parameters || {});
  updateActions();
  refreshHistory();
  refreshLimits();
}

function updateActions() {
  const id = state.selection.recording_id;
  const usable = id && !state.blocked;
  $("selected-name").textContent = id ? recordingName(id) : "(no recording selected)";
  $("optimize-button").disabled = !usable;
  $("optimize-button").textContent = usable ? `Optimize ${recordingName(id)}` : "Optimize";
  $("download-button").disabled = !usable || !state.selection.result_id;
  if (state.blocked) $("optimize-summary").textContent = state.blocked;
}

async function choose(id) {
  state.blocked = null;
  try {
    applySelection(await api("/api/selection", {
      method: "PUT", headers: { "Content-Type": "application/json" }, body: JSON.stringify({ recording_id: id }),
    }));
    status(`selected ${recordingName(id)}`);
    showReach(state.selection); // the scene may have shown its result (and named its reach) before this answer
  } catch (error) { status(error.message, true); }
}

async function refreshRecordings() {
  state.recordings = await api("/api/recordings");
  const list = $("recordings");
  list.replaceChildren();
  for (const entry of state.recordings) {
    const li = document.createElement("li");
    li.dataset.id = entry.id;
    li.title = `select ${entry.name}: the scene shows it`;
    const label = document.createElement("span");
    label.textContent = `${entry.name} (${entry.n_samples} samples, ${entry.duration_s.toFixed(1)} s)`;
    li.append(label);
    if (!entry.sample) {
      const remove = document.createElement("button");
      remove.textContent = "delete";
      remove.title = `delete ${entry.name} and its sEMG`;
      remove.addEventListener("click", async (event) => {
        event.stopPropagation();
        if (!confirm(`Delete ${entry.name}?`)) return;
        try { await api(`/api/recordings/${enc(entry.id)}`, { method: "DELETE" }); status(`deleted ${entry.name}`); }
        catch (error) { status(error.message, true); }
      });
      li.append(remove);
    }
    li.addEventListener("click", () => choose(entry.id));
    li.classList.toggle("selected", entry.id === state.selection.recording_id);
    list.append(li);
  }
  updateActions();
}

let historyRequests = 0; // only the newest refresh draws: their answers may come back out of order
let historyBusy = null; // the refresh in flight; a burst of events while it runs asks for one more, not one each

function refreshHistory() {
  if (historyBusy) { historyBusy.again = true; return historyBusy.done; }
  const busy = { again: false };
  historyBusy = busy;
  busy.done = loadHistory().finally(() => {
    historyBusy = null;
    if (busy.again) refreshHistory();
  });
  return busy.done;
}

async function loadHistory() {
  const request = ++historyRequests;
  const id = state.selection.recording_id;
  const body = document.querySelector("#history tbody");
  if (!id) { body.replaceChildren(); $("optimize-summary").textContent = state.blocked || ""; return; }
  let rows = [];
  try { rows = await api(`/api/recordings/${enc(id)}/history`); } catch (error) { rows = []; }
  if (request !== historyRequests) return;
  state.history = rows;
  body.replaceChildren();
  rows.forEach((row, k) => {
    const tr = document.createElement("tr");
    const shown = row.result_id === state.selection.result_id;
    tr.classList.toggle("shown", shown);
    const cells = [k + 1, `${+(row.rho_min * 1e3).toPrecision(4)}-${+(row.rho_max * 1e3).toPrecision(4)}`,
      row.lambda.toExponential(0), row.constraint, row.n_control_points, row.max_violation_ratio.toFixed(3)];
    for (const text of cells) { const td = document.createElement("td"); td.textContent = text; tr.append(td); }
    const td = document.createElement("td");
    const button = document.createElement("button");
    button.textContent = shown ? "shown" : "show";
    button.disabled = shown;
    button.title = "show this optimization in the scene and restore its values";
    button.addEventListener("click", () => api("/api/selection", {
      method: "PUT", headers: { "Content-Type": "application/json" },
      body: JSON.stringify({ result_id: row.result_id, parameters: { rho_min: row.rho_min, rho_max: row.rho_max, lambda: row.lambda, constraint: row.constraint } }),
    }).then(applySelection).catch((error) => status(error.message, true)));
    td.append(button);
    tr.append(td);
    body.append(tr);
  });
  const current = rows.find((r) => r.result_id === state.selection.result_id);
  if (!state.blocked) {
    $("optimize-summary").textContent = current
      ? `${recordingName(id)} (${current.result_id}): N + 1 = ${current.n_control_points}, worst deviation / rho = ` +
        `${current.max_violation_ratio.toFixed(4)} (1 = at the tolerance), J2 = ${current.J2.toPrecision(3)} m^2, ` +
        `solved in ${(current.compute_seconds * 1000).toFixed(0)} ms`
      : `${recordingName(id)}: not optimized yet`;
  }
}

// ------------------------------------------------------------------ actions

$("optimize-form").addEventListener("submit", async (event) => {
  event.preventDefault();
  const id = state.selection.recording_id;
  if (!id || state.blocked) { status(state.blocked || "select a recording first", true); return; }
  const parameters = checkedParameters();
  if (!parameters) { status(Object.values(state.errors)[0], true); return; }
  const shown = state.history.find((row) => row.result_id === state.selection.result_id);
  if (shown && FORM_KEYS.every((key) => (key === "constraint" ? shown[key] === parameters[key]
    : Math.abs(shown[key] - parameters[key]) <= 1e-12 * Math.max(1, Math.abs(parameters[key]))))) {
    status(`${recordingName(id)}: already optimized with these values (${shown.result_id})`);
    return; // the same optimization is not run again, and adds no History row
  }
  status(`optimizing ${recordingName(id)}...`);
  try {
    const report = await api(`/api/recordings/${enc(id)}/optimize`, {
      method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(parameters),
    });
    applySelection(await api("/api/selection", {
      method: "PUT", headers: { "Content-Type": "application/json" },
      body: JSON.stringify({ recording_id: id, parameters, result_id: report.result_id }),
    }));
    status(`${recordingName(id)}: optimized (${report.result_id})`);
  } catch (error) { status(`${recordingName(id)}: ${error.message}`, true); }
});

function filename(response, fallback) {
  const match = /filename="?([^";]+)"?/.exec(response.headers.get("content-disposition") || "");
  return match ? match[1] : fallback;
}

// ------------------------------------------------------------------ export: time law, limits, download

function exportChoice() {
  // The chosen time law and speed as query fields, or throws an Error saying what is valid.
  const law = $("export-law").value;
  const choice = { time_law: law };
  if (law === "constant-speed") {
    const text = $("export-speed").value.trim();
    const spec = state.config.export_parameters.find((p) => p.key === "speed" || p.name === "speed");
    const speed = text === "" ? spec.default : Number(text);
    if (!Number.isFinite(speed) || speed <= 0 || (spec.max != null && speed > spec.max)) {
      throw new Error(`the speed must be a number in (0, ${spec.max}] m/s, got ${text}`);
    }
    choice.speed = String(speed);
  }
  return choice;
}

function showLimits(report) {
  // The limit ratios of a timing: red above 1, with the limiting quantity and joint.
  const box = $("limits");
  box.replaceChildren();
  const ratios = report.limit_ratios || {};
  const table = document.createElement("table");
  for (const [key, value] of Object.entries(ratios)) {
    if (value == null) continue;
    const tr = document.createElement("tr");
    const name = document.createElement("td");
    name.textContent = key.replace("_", " ");
    const cell = document.createElement("td");
    cell.textContent = `${value.toFixed(2)}x`;
    if (value > 1) { cell.className = "over"; name.className = "over"; }
    tr.append(name, cell);
    table.append(tr);
  }
  const title = document.createElement("p");
  const limiting = report.limiting;
  title.textContent = `${report.time_law}, ${report.duration_s.toFixed(1)} s: ` + (limiting
    ? `${limiting.quantity.replace("_", " ")}${limiting.joint ? ` of joint ${limiting.joint}` : ""} is at ` +
      `${limiting.ratio.toFixed(2)}x its limit` : "no joints (out of reach)");
  if (limiting && limiting.ratio > 1) title.className = "error";
  box.append(title, table);
}

async function exportReport(id, result, choice) {
  const query = new URLSearchParams({ result, ...choice });
  const report = await api(`/api/recordings/${enc(id)}/report.json?${query}`);
  showLimits(report);
  return report;
}

let summaryTimer = null;
function refreshLimits() {
  // The summary shows the limit ratios of the chosen law for the shown result, once it stays shown.
  clearTimeout(summaryTimer);
  summaryTimer = setTimeout(async () => {
    const { recording_id: id, result_id: result } = state.selection;
    if (!id || !result) { $("limits").replaceChildren(); return; }
    let choice;
    try { choice = exportChoice(); } catch (error) { return; }
    try { await exportReport(id, result, choice); } catch (error) { $("limits").textContent = error.message; }
  }, 800);
}

async function download(choice, confirmed = false) {
  const { recording_id: id, result_id: result } = state.selection;
  const format = EXPORT_FORMATS[$("export-format").selectedIndex];
  const rate = $("export-rate").value.trim();
  const message = $("download-message");
  $("over-limits").hidden = true;
  const asRecorded = rate === "" || Number(rate) === 0; // as in the 3D panel: 0 (or blank) keeps the timing's samples
  if (format.rate && !asRecorded && !(Number(rate) > 0 && Number(rate) <= (state.config.max_rate_hz || 2000))) {
    message.textContent = `the rate must be a finite number in (0, ${state.config.max_rate_hz || 2000}] Hz ` +
      `(0 or blank: the demonstration's own times), got ${rate}`;
    message.className = "error";
    return;
  }
  message.textContent = `preparing ${format.label} of ${recordingName(id)} (${choice.time_law})...`;
  message.className = "";
  try {
    const report = await exportReport(id, result, choice);
    if (report.limits_exceeded?.length && !confirmed) { // ask inside the page before it goes
      $("over-limits-text").textContent = `The ${choice.time_law} timing exceeds the Panda's limits ` +
        `(${report.limits_exceeded.join(", ").replaceAll("_", " ")}): a real Panda would stop with a reflex.`;
      $("over-limits").hidden = false;
      message.textContent = "";
      pending.choice = choice;
      return;
    }
    const query = new URLSearchParams({ result, ...choice });
    if (format.rate && !asRecorded) query.set("rate", rate);
    const response = await fetch(`/api/recordings/${enc(id)}/${format.file}?${query}`);
    if (!response.ok) {
      const body = response.headers.get("content-type")?.includes("json") ? await response.json() : {};
      throw new Error(body.detail || `HTTP ${response.status}`);
    }
    const blob = await response.blob();
    const link = document.createElement("a");
    link.href = URL.createObjectURL(blob);
    link.download = filename(response, `${id}_${result}_${format.file}`);
    document.body.append(link);
    link.click();
    link.remove();
    setTimeout(() => URL.revokeObjectURL(link.href), 10_000);
    const unreachable = response.headers.get("x-first-unreachable");
    const over = response.headers.get("x-limits-exceeded");
    const collision = response.headers.get("x-collision");
    message.textContent = `downloaded ${link.download}` + (over ? `; over the Panda's limits (${over})` : "; within the Panda's limits") +
      (unreachable ? `; out of the Panda's reach from ${unreachable}` : "") + (collision ? `; ${collisionText(collision)}` : "");
    message.className = over || unreachable || collision ? "error" : "";
  } catch (error) {
    message.textContent = `not downloaded: ${error.message}`;
    message.className = "error";
    status(`${recordingName(id)}: download refused: ${error.message}`, true);
  }
}

function collisionText(header) {
  // X-Collision: "index=K; t=T; pair=A,B" -> words (the pair as the report names it)
  const fields = Object.fromEntries(header.split(";").map((part) => part.trim().split("=")));
  return `the Panda collides at t = ${fields.t} s (${(fields.pair || "").split(",").join(" with ")}): move the path`;
}

const pending = { choice: null };

$("download-button").addEventListener("click", () => {
  let choice;
  try { choice = exportChoice(); } catch (error) {
    $("download-message").textContent = error.message;
    $("download-message").className = "error";
    return;
  }
  download(choice);
});
$("download-anyway").addEventListener("click", () => pending.choice && download(pending.choice, true));
$("download-scaled").addEventListener("click", () => { $("export-law").value = "scaled"; showSpeed(); download({ time_law: "scaled" }); });

function showSpeed() {
  $("export-speed-label").hidden = $("export-law").value !== "constant-speed";
}
$("export-law").addEventListener("change", () => { showSpeed(); refreshLimits(); });
$("export-speed").addEventListener("change", refreshLimits);

$("upload-form").addEventListener("submit", async (event) => {
  event.preventDefault();
  const form = new FormData(event.target);
  if (!form.get("semg")?.size) form.delete("semg");
  try {
    const entry = await api("/api/recordings", { method: "POST", body: form });
    event.target.reset(); // uploaded: the files and the name go (a failed upload keeps them to fix)
    state.blocked = null;
    await refreshRecordings();
    await choose(entry.id);
    status(`uploaded ${entry.name}` + (entry.stiffness_source === "uniform" ? " (no stiffness column: uniform stiffness)" : ""));
    showReach(state.selection);
  } catch (error) {
    // Never let the actions fall back silently on the recording selected before.
    state.blocked = `upload failed: ${error.message}. Select a recording to continue.`;
    updateActions();
    status(`upload failed: ${error.message}`, true);
  }
});

function plotCalibration(body) {
  const canvas = $("calibration-plot");
  const ctx = canvas.getContext("2d");
  const { t, sum } = body.envelope;
  ctx.clearRect(0, 0, canvas.width, canvas.height);
  const tMax = t[t.length - 1] || 1;
  const yMax = Math.max(...sum) || 1;
  const x = (v) => (v / tMax) * (canvas.width - 10) + 5;
  const y = (v) => canvas.height - 5 - (v / yMax) * (canvas.height - 10);
  ctx.fillStyle = "rgba(64, 120, 255, 0.18)";
  for (const [a, b] of body.windows) ctx.fillRect(x(a), 0, x(b) - x(a), canvas.height);
  ctx.strokeStyle = "#1d2330";
  ctx.beginPath();
  t.forEach((tv, i) => (i ? ctx.lineTo(x(tv), y(sum[i])) : ctx.moveTo(x(tv), y(sum[i]))));
  ctx.stroke();
  ctx.strokeStyle = "#d33";
  ctx.beginPath();
  ctx.moveTo(0, y(body.e_max));
  ctx.lineTo(canvas.width, y(body.e_max));
  ctx.stroke();
}

function showCalibration(body) {
  $("calibration-summary").textContent =
    `e_max = ${body.e_max.toPrecision(4)} from ${body.windows.length} contractions` +
    (body.warnings?.length ? ` (${body.warnings.join("; ")})` : "");
  plotCalibration(body);
}

$("calibration-form").addEventListener("submit", async (event) => {
  event.preventDefault();
  try {
    showCalibration(await api("/api/calibration", { method: "POST", body: new FormData(event.target) }));
    status("calibrated");
  } catch (error) { status(error.message, true); }
});

// ------------------------------------------------------------------ events and start

async function showReach(selection) {
  // The scene counts the samples beyond the Panda's reach: both faces say so at upload and after each optimization.
  let scene;
  try { scene = await api("/api/scene"); } catch (error) { return; }
  if (!selection.result_id || scene.result_id !== selection.result_id) return;
  if (!(scene.out_of_reach || scene.optimized_out_of_reach)) return;
  const optimized = scene.optimized_out_of_reach ? `, ${scene.optimized_out_of_reach} optimized samples` : "";
  status(`${recordingName(selection.recording_id)}: ${scene.out_of_reach} samples out of the Panda's reach${optimized}`, true);
}

function listen() {
  const events = new EventSource("/api/events");
  const data = (event) => JSON.parse(event.data);
  let opened = false; // the first event of each connection is the studio's current selection
  events.addEventListener("selection", (event) => {
    const selection = data(event);
    applySelection(selection, opened);
    opened = false;
    if (selection.source === "gui" && selection.result_id) showReach(selection);
  });
  for (const name of ["recording", "deleted"]) {
    events.addEventListener(name, () => refreshRecordings().catch((error) => status(error.message, true)));
  }
  events.addEventListener("optimized", (event) => { if (data(event).recording_id === state.selection.recording_id) refreshHistory(); });
  events.addEventListener("calibration", () => api("/api/calibration").then(showCalibration).catch(() => {}));
  events.onopen = () => { opened = true; document.body.classList.remove("offline"); };
  events.onerror = () => document.body.classList.add("offline"); // EventSource reconnects by itself
}

function marked(text) {
  // The guide's marks (**bold**, *italic*) as HTML, everything else as text.
  const escaped = text.replace(/[&<>"']/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;" })[c]);
  return escaped.replace(/\*\*(.+?)\*\*/g, "<b>$1</b>").replace(/\*(.+?)\*/g, "<i>$1</i>");
}

function buildGuide(guide) {
  $("guide-title").textContent = guide.title;
  $("guide-steps").replaceChildren(...guide.steps.map(([title, text]) => {
    const li = document.createElement("li");
    li.innerHTML = `<b>${marked(title)}</b> ${marked(text)}`;
    return li;
  }));
  $("guide-closing").innerHTML = marked(guide.closing);
}

$("help-button").addEventListener("click", () => $("guide").showModal());
$("guide-close").addEventListener("click", () => localStorage.setItem("teaching-studio-guide-seen", "1"));

(async () => {
  try {
    state.config = await api("/api/config");
    if (state.config.viser_url) $("viser").src = state.config.viser_url;
    buildGuide(state.config.guide);
    for (const format of EXPORT_FORMATS) $("export-format").append(new Option(format.label, format.file));
    for (const law of state.config.time_laws) $("export-law").append(new Option(law, law));
    $("export-law").value = state.config.export_parameters.find((p) => p.name === "time_law")?.default || "scaled";
    showSpeed();
    buildFields();
    await refreshRecordings();
    applySelection(await api("/api/selection"));
    listen();
    try { showCalibration(await api("/api/calibration")); } catch (error) { /* no calibration yet */ }
    if (!localStorage.getItem("teaching-studio-guide-seen")) $("guide").showModal();
    status("ready");
  } catch (error) { status(error.message, true); }
})();
