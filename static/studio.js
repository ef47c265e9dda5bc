// The studio page: the viser scene in a frame, and forms that call the HTTP API.
"use strict";

const state = { selected: null };
const $ = (id) => document.getElementById(id);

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

function select(id) {
  state.selected = id;
  for (const li of document.querySelectorAll("#recordings li")) {
    li.classList.toggle("selected", li.dataset.id === id);
  }
  $("download-csv").href = `/api/recordings/${encodeURIComponent(id)}/trajectory.csv`;
  $("download-report").href = `/api/recordings/${encodeURIComponent(id)}/report.json`;
}

async function refreshRecordings() {
  const entries = await api("/api/recordings");
  const list = $("recordings");
  list.replaceChildren();
  for (const entry of entries) {
    const li = document.createElement("li");
    li.dataset.id = entry.id;
    const label = document.createElement("span");
    label.textContent = `${entry.name} (${entry.n_samples} samples, ${entry.duration_s.toFixed(1)} s)`;
    const remove = document.createElement("button");
    remove.textContent = "delete";
    remove.title = `delete ${entry.name}`;
    remove.addEventListener("click", async (event) => {
      event.stopPropagation();
      if (!confirm(`Delete ${entry.name}?`)) return;
      try { await api(`/api/recordings/${encodeURIComponent(entry.id)}`, { method: "DELETE" }); await refreshRecordings(); }
      catch (error) { status(error.message, true); }
    });
    li.append(label, remove);
    li.addEventListener("click", () => select(entry.id));
    list.append(li);
  }
  if (entries.length && !entries.some((e) => e.id === state.selected)) select(entries[0].id);
}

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

$("upload-form").addEventListener("submit", async (event) => {
  event.preventDefault();
  const form = new FormData(event.target);
  if (!form.get("semg")?.size) form.delete("semg");
  try {
    const entry = await api("/api/recordings", { method: "POST", body: form });
    await refreshRecordings();
    select(entry.id);
    status(`uploaded ${entry.name}`);
  } catch (error) { status(error.message, true); }
});

$("calibration-form").addEventListener("submit", async (event) => {
  event.preventDefault();
  try {
    const body = await api("/api/calibration", { method: "POST", body: new FormData(event.target) });
    $("calibration-summary").textContent =
      `e_max = ${body.e_max.toPrecision(4)} from ${body.windows.length} contractions` +
      (body.warnings.length ? ` (${body.warnings.join("; ")})` : "");
    plotCalibration(body);
    status("calibrated");
  } catch (error) { status(error.message, true); }
});

$("optimize-form").addEventListener("submit", async (event) => {
  event.preventDefault();
  if (!state.selected) { status("select a recording first", true); return; }
  const form = new FormData(event.target);
  const payload = {
    rho_min: Number(form.get("rho_min")) / 1000,
    rho_max: Number(form.get("rho_max")) / 1000,
    lambda: Number(form.get("lambda")),
    constraint: form.get("constraint"),
  };
  status("optimizing...");
  try {
    const report = await api(`/api/recordings/${encodeURIComponent(state.selected)}/optimize`, {
      method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(payload),
    });
    $("optimize-summary").textContent =
      `N + 1 = ${report.n_control_points}, max deviation/rho = ${report.max_violation_ratio.toFixed(6)}, ` +
      `search ${(report.search_seconds * 1000).toFixed(0)} ms, solve ${(report.solve_seconds * 1000).toFixed(0)} ms`;
    const rate = form.get("rate");
    const base = `/api/recordings/${encodeURIComponent(state.selected)}/trajectory.csv`;
    $("download-csv").href = rate ? `${base}?rate=${encodeURIComponent(rate)}` : base;
    status("optimized");
  } catch (error) { status(error.message, true); }
});

(async () => {
  try {
    const config = await api("/api/config");
    const url = config.viser_url || "";
    if (url) $("viser").src = url;
    await refreshRecordings();
    try { plotCalibration(await api("/api/calibration")); } catch (error) { /* no calibration yet */ }
    status("ready");
  } catch (error) { status(error.message, true); }
})();
