// ehalab studio: the page. Forms are built from the scenario schema of the
// picked scenario's circuit (GET /api/scenario), every change re-runs the
// scenario (POST /api/run) and the
// uPlot charts and the metrics table are redrawn. Runs are debounced and
// superseded: the events of one task are coalesced, at most one run is in
// flight, and every change made meanwhile is sent as ONE request, with the
// latest values, when it returns (dragging never queues work).
"use strict";

const TOKEN = document.querySelector('meta[name="studio-token"]').content;
const CLIENT = Math.random().toString(36).slice(2, 12);
const PALETTE = ["#1f5fa8", "#e07b00", "#2a8a4a", "#6a3d9a", "#c0262d"];
const $ = (sel) => document.querySelector(sel);

// everything the page knows, on window for the browser tests
const S = window.studio = {
  meta: null, state: null, scenario: null, set: {}, seq: 0, inflight: false, dirty: false,
  pendingSince: null, last: null, pinned: null, band: null, latencies: [], timings: [], drawn: 0,
  errors: 0, error: null, charts: [], exports: {}, changes: 0,
};

// ---------------------------------------------------------------- server
async function post(url, body) {
  const r = await fetch(url, {
    method: "POST", body: JSON.stringify(body),
    headers: { "Content-Type": "application/json", "X-Studio-Token": TOKEN },
  });
  return r;
}

async function getJSON(url) {
  const r = await fetch(url);
  const j = await r.json();
  if (!r.ok) throw new Error(j.error || r.statusText);
  return j;
}

function controllers() {
  const a = $("#ctrl-a").value, b = $("#ctrl-b").value;
  return b && b !== a ? [a, b] : [a];
}

function request() {
  return { scenario: S.scenario, controllers: controllers(), set: { ...S.set },
           client: CLIENT, seq: ++S.seq };
}

// a column from the server: float64 little-endian in base64 (exact); NaN -> null (a gap)
function f64(b64) {
  const bin = atob(b64), u8 = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) u8[i] = bin.charCodeAt(i);
  return Array.from(new Float64Array(u8.buffer), (v) => (Number.isNaN(v) ? null : v));
}

function decode(obj) {
  for (const k of Object.keys(obj)) obj[k] = f64(obj[k]);
  return obj;
}

// ---------------------------------------------------------------- errors
function showError(msg, key) {
  S.error = { msg, key: key || null };
  S.errors++;
  const el = $("#error");
  el.textContent = msg;
  el.hidden = false;
  document.querySelectorAll(".field.bad").forEach((f) => f.classList.remove("bad"));
  if (key) {
    const f = document.querySelector(`.field[data-key="${CSS.escape(key)}"]`);
    if (f) f.classList.add("bad");
  }
}

function clearError() {
  S.error = null;
  $("#error").hidden = true;
  document.querySelectorAll(".field.bad").forEach((f) => f.classList.remove("bad"));
}

// ---------------------------------------------------------------- runs
let queued = false;

function changed() {
  S.changes++;
  if (S.pendingSince === null) S.pendingSince = performance.now();
  S.band = null;
  if (S.inflight) { S.dirty = true; return; }  // sent, with the latest values, when it returns
  if (!queued) {  // the changes of this event (task) go out together, at once
    queued = true;
    queueMicrotask(() => { queued = false; kick(); });
  }
}

// resolves just after the next frame is painted (uPlot draws in a microtask after setData)
const painted = () => new Promise((res) => requestAnimationFrame(() => setTimeout(res, 0)));

async function kick() {
  if (S.inflight) { S.dirty = true; return; }
  S.inflight = true;
  S.dirty = false;
  const since = S.pendingSince;
  S.pendingSince = null;
  const body = request();
  const t0 = performance.now();
  try {
    const r = await post("/api/run", body);
    const j = await r.json();
    const t1 = performance.now();
    if (!r.ok) {
      showError(j.error || r.statusText, j.key);
    } else if (!j.superseded) {
      clearError();
      for (const run of j.runs) decode(run.series);
      S.last = { request: body, ...j };
      const t2 = performance.now();
      updateFields(j, body.set);
      const t3 = performance.now();
      draw();
      const t4 = performance.now();
      await painted();
      const now = performance.now();
      if (since !== null) {
        S.latencies.push(now - since);
        S.timings.push({ total: now - since, wait: t0 - since, request: t1 - t0,
                         server: j.server_ms, decode: t2 - t1, fields: t3 - t2, draw: t4 - t3,
                         canvas: S.lastDraw - t4, paint: now - t4 });
      }
      S.drawn++;
      $("#status").textContent = `run + draw ${(now - t0).toFixed(0)} ms ` +
        `(server ${j.server_ms.toFixed(0)} ms)`;
    }
  } catch (e) {
    showError(`the run failed in the page: ${e} (is the studio server still running?)`);
  } finally {
    S.inflight = false;
    if (S.dirty || S.pendingSince !== null) kick();
  }
}

// ---------------------------------------------------------------- forms
function fmt(v) {
  if (Array.isArray(v)) return v.map(fmt).join(", ");
  if (typeof v !== "number") return String(v);
  if (Number.isInteger(v) && Math.abs(v) < 1e15) return String(v);
  return String(Number(v.toPrecision(6)));
}

const NUMBER = /^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$/;
function toPos(sl, v) {
  if (!sl.log) return 1000 * (v - sl.lo) / (sl.hi - sl.lo);
  if (sl.lo > 0) return 1000 * Math.log(v / sl.lo) / Math.log(sl.hi / sl.lo);
  return 1000 * (1 - Math.log(v / sl.hi) / Math.log(sl.lo / sl.hi));
}

function fromPos(sl, p) {
  const u = p / 1000;
  let v;
  if (!sl.log) v = sl.lo + u * (sl.hi - sl.lo);
  else if (sl.lo > 0) v = sl.lo * Math.pow(sl.hi / sl.lo, u);
  else v = sl.hi * Math.pow(sl.lo / sl.hi, 1 - u);
  return Number(v.toPrecision(4));
}

function groupShown(g, ctrls) {
  if (g.startsWith("controller.")) return ctrls.includes(g.slice(11));
  if (g === "command") return ctrls.includes("openloop");
  return true;
}

function groupRank(g) {
  if (g.startsWith("controller.")) return controllers().indexOf(g.slice(11)) / 2;
  if (["reference", "load", "command"].includes(g)) return 1;
  if (g.startsWith("plant.")) return 2;
  return 3;
}

const OPEN = (g) => groupRank(g) <= 1 || ["plant.load", "plant.pump", "plant.fluid"].includes(g);

// ---------------------------------------------------------------- units
// the page shows every value in its key's display unit (mm, bar, rpm, L/min, GPa...):
// value_si / factor; a plain number typed there is sent as "NUMBER UNIT" (the schema
// converts it as ehalab run --set does), any quantity string as typed
const disp = (k, v) => (typeof v === "number" && k.factor !== 1 ? v / k.factor : v);

function dispText(k, v) {
  if (Array.isArray(v)) return v.map((x) => dispText(k, x)).join(", ");
  return fmt(disp(k, v));
}

function withUnit(k, s) {
  s = s.trim();
  if (!NUMBER.test(s)) return s;          // a quantity string: as typed ("3 bar", "0.3 MPa")
  return k.factor === 1 ? Number(s) : `${s} ${k.dunit}`;
}

function parseTyped(k, text) {
  text = text.trim();
  if (k.kind === "list") return text === "" ? [] : text.split(",").map((e) => withUnit(k, e));
  if (k.kind === "str") return text;
  return withUnit(k, text);
}

function dispSlider(k, sl) {
  if (!sl || k.factor === 1) return sl;
  return { lo: sl.lo / k.factor, hi: sl.hi / k.factor, log: sl.log };
}

function tooltip(k) {
  const u = k.dlabel ? ` [${k.dlabel}]` : "";
  const rng = k.choices.length ? `one of ${k.choices.join(" | ")}`
    : k.lo !== null && k.lo !== undefined ? `range ${dispText(k, k.lo)} ... ${dispText(k, k.hi)}${u}` : "";
  const si = k.unit && k.dunit !== k.unit ? `\nSI unit: ${k.unit} (any unit is accepted: type "3 bar")` : "";
  return `${k.key}${u}\n${k.doc}${rng ? "\n" + rng : ""}${si}`;
}

function field(k, value, slider) {
  const row = document.createElement("div");
  row.className = `field w-${k.widget}`;
  row.dataset.key = k.key;
  row.dataset.search = `${k.key} ${k.label} ${k.doc}`.toLowerCase();
  if (k.key in S.set) row.classList.add("changed");
  row.title = tooltip(k);
  const lab = document.createElement("label"), unit = document.createElement("span");
  const id = `f-${k.key}`;
  lab.htmlFor = id;
  lab.textContent = k.label;
  unit.className = "unit";
  unit.textContent = k.dlabel || "";
  row.appendChild(lab);
  const set = (v) => {
    S.set[k.key] = v;
    row.classList.add("changed");
    changed();
  };
  const ctl = document.createElement("span");
  ctl.className = "ctl";
  row.appendChild(ctl);
  if (k.widget === "menu") {
    const sel = document.createElement("select");
    sel.id = id;
    for (const c of k.choices) sel.add(new Option(c, c));
    sel.value = value;
    sel.addEventListener("change", () => set(sel.value));
    ctl.appendChild(sel);
    return row;
  }
  if (k.widget === "switch") {
    const sw = document.createElement("label"), box = document.createElement("input");
    sw.className = "switch";
    box.type = "checkbox";
    box.id = id;
    box.checked = value === 1;
    box.setAttribute("aria-label", k.key);
    box.addEventListener("change", () => set(box.checked ? 1 : 0));
    const knob = document.createElement("span");
    sw.append(box, knob);
    ctl.appendChild(sw);
    return row;
  }
  const text = document.createElement("input");
  text.type = k.widget === "stepper" ? "number" : "text";
  if (k.widget === "stepper") {
    text.step = 1;
    if (k.lo !== null) text.min = k.lo;
    if (k.hi !== null && k.hi < 1e15) text.max = k.hi;
  }
  text.id = id;
  text.value = dispText(k, value);
  text.setAttribute("aria-label", k.key);
  text.addEventListener("change", () => {
    text.dataset.sent = text.value;  // shown again in the display unit once it has run
    set(k.widget === "stepper" && NUMBER.test(text.value) ? Number(text.value)
      : parseTyped(k, text.value));
  });
  ctl.append(text, unit);
  if (k.widget === "number" && slider) {
    const r = document.createElement("input");
    r.type = "range"; r.min = 0; r.max = 1000; r.step = 1;
    r.setAttribute("aria-label", `${k.key} slider`);
    r.slider = dispSlider(k, slider);
    r.value = toPos(r.slider, disp(k, value));
    r.addEventListener("input", () => {
      const v = fromPos(r.slider, Number(r.value));
      text.value = fmt(v);
      set(k.factor === 1 ? v : `${v} ${k.dunit}`);
    });
    row.appendChild(r);
  } else {
    row.classList.add("wide");
  }
  return row;
}

function groupTitle(g, n) {
  const sum = document.createElement("summary"), t = document.createElement("span");
  const small = document.createElement("span");
  t.className = "gtitle";
  t.textContent = (S.state.titles && S.state.titles[g]) || g;
  small.className = "gkey";
  small.textContent = `${g} · ${n}`;
  sum.append(t, small);
  return sum;
}

function buildForms() {
  const root = $("#forms");
  const open = new Set([...root.querySelectorAll("details")].filter((d) => d.open)
    .map((d) => d.dataset.group));
  const had = root.childElementCount > 0;
  root.innerHTML = "";
  const ctrls = controllers();
  const groups = new Map();
  for (const k of S.meta.keys) {
    if (!groupShown(k.group, ctrls)) continue;
    if (!groups.has(k.group)) groups.set(k.group, []);
    groups.get(k.group).push(k);
  }
  const order = [...groups.keys()].sort((a, b) => groupRank(a) - groupRank(b));
  for (const g of order) {
    const det = document.createElement("details");
    det.dataset.group = g;
    det.open = had ? open.has(g) || g.startsWith("controller.") : OPEN(g);
    det.appendChild(groupTitle(g, groups.get(g).length));
    for (const k of groups.get(g)) {
      det.appendChild(field(k, S.state.values[k.key], S.state.sliders[k.key]));
    }
    root.appendChild(det);
  }
  filterForms();
}

// the search box: only the keys whose name, label or description contain every word;
// their groups opened (and given back their own state when the box is cleared)
function filterForms() {
  const q = $("#search").value.trim().toLowerCase();
  const words = q.split(/\s+/).filter((w) => w);
  let shown = 0;
  for (const det of document.querySelectorAll("#forms details")) {
    let hits = 0;
    for (const row of det.querySelectorAll(".field")) {
      const ok = words.every((w) => row.dataset.search.includes(w));
      row.hidden = !ok;
      hits += ok;
    }
    shown += hits;
    det.hidden = hits === 0;
    if (words.length) {
      if (det.dataset.wasOpen === undefined) det.dataset.wasOpen = det.open ? "1" : "";
      det.open = hits > 0;
    } else if (det.dataset.wasOpen !== undefined) {
      det.open = det.dataset.wasOpen === "1";
      delete det.dataset.wasOpen;
    }
  }
  $("#search-count").textContent = words.length ? `${shown} keys` : "";
}

// a click on a component of the circuit drawing opens its parameters
function openComponent(name) {
  const groups = (S.state.comp_groups || {})[name] || [];
  S.opened = { component: name, groups };
  document.querySelectorAll("#drawing g.comp.picked").forEach((g) => g.classList.remove("picked"));
  const g = document.querySelector(`#drawing g.comp[data-component="${CSS.escape(name)}"]`);
  if (g) g.classList.add("picked");
  if (!groups.length) {
    $("#drawing-note").textContent = `${name}: no parameters of its own (it uses the shared ones)`;
    return;
  }
  $("#search").value = "";
  filterForms();
  let first = null;
  for (const grp of groups) {
    const det = document.querySelector(`#forms details[data-group="${CSS.escape(grp)}"]`);
    if (!det) continue;
    det.open = true;
    det.classList.add("flash");
    setTimeout(() => det.classList.remove("flash"), 1500);
    first = first || det;
  }
  if (first) {  // scroll the key panel only (not the page)
    const aside = first.closest("aside"), bar = aside.querySelector(".search");
    aside.scrollTop += first.getBoundingClientRect().top - aside.getBoundingClientRect().top
      - bar.offsetHeight;
  }
  $("#drawing-note").textContent = `${name}: ${groups.join(", ")}`;
}

function drawCircuit() {
  const box = $("#drawing");
  if (!S.state.drawing) {
    box.innerHTML = "";
    $("#drawing-note").textContent = S.state.drawing_note || "";
    return;
  }
  box.innerHTML = S.state.drawing;  // SVG made by ehalab from the circuit (no script in it)
  $("#drawing-note").textContent = "click a component to open its parameters";
  for (const g of box.querySelectorAll("g.comp")) {
    g.addEventListener("click", () => openComponent(g.dataset.component));
  }
}

// show what the schema made of the inputs (SI), except where the user is typing or dragging
// and where a newer value than the one this run had (`sent`) is already pending
function updateFields(j, sent) {
  S.state.values = j.values;
  for (const row of document.querySelectorAll(".field")) {
    const key = row.dataset.key;
    let v = j.values[key];
    if (key in S.set && S.set[key] !== sent[key]) continue;
    const text = row.querySelector("input[type=text], input[type=number]");
    const sel = row.querySelector("select");
    const r = row.querySelector("input[type=range]");
    const typing = text && document.activeElement === text && text.value !== text.dataset.sent;
    if (text && !r && j.sliders[key] && !typing) {
      // a value typed where there was no scale (0 on a wide range): now it has a slider
      row.replaceWith(field(S.meta.keys.find((k) => k.key === key), v, j.sliders[key]));
      continue;
    }
    // write only what differs: every DOM write costs layout at the next frame
    if (sel && document.activeElement !== sel && sel.value !== v) sel.value = v;
    const k = S.meta.keys.find((q) => q.key === key);
    const box = row.querySelector("input[type=checkbox]");
    if (box && document.activeElement !== box && box.checked !== (v === 1)) box.checked = v === 1;
    const editing = document.activeElement === text && text.value !== text.dataset.sent;
    if (text && !editing && text.value !== dispText(k, v)) {
      text.value = dispText(k, v);
      text.dataset.sent = text.value;
    }
    if (r && document.activeElement !== r && typeof v === "number") {
      const sl = dispSlider(k, j.sliders[key]);
      v = disp(k, v);
      if (sl && (v < r.slider.lo || v > r.slider.hi)) r.slider = sl;
      const p = toPos(r.slider, v);  // a value outside the window (0 on a log one) pins an end
      const pos = String(Number.isNaN(p) ? 0 : Math.round(Math.min(1000, Math.max(0, p))));
      if (r.value !== pos) r.value = pos;
    }
  }
}

// ---------------------------------------------------------------- charts
function columnOf(run, col) {
  const s = run.series;
  if (col === "e") return s.x_ref.map((r, i) => r - s.x[i]);
  return s[col];
}

function lines() {
  // what is drawn: [label, run, colour, dash]
  const out = S.last.runs.map((run, i) => [run.controller, run,
    S.meta.colors[run.controller] || PALETTE[i], null]);
  if (S.pinned) out.push([S.pinned.label, S.pinned.run, "#888", [6, 4]]);
  return out;
}

function panelData(panel) {
  const tables = [], series = [{ label: "t [s]" }], bands = [];
  const add = (t, cols, specs) => { tables.push([t, ...cols]); series.push(...specs); };
  lines().forEach(([label, run, color, dash], i) => {
    const cols = [], specs = [], refs = panel.cols.filter(([c]) => c === "x_ref").length;
    panel.cols.forEach(([col, scale, clabel, axis], j) => {
      if (!(col in run.series) && col !== "e") return;
      if (col === "x_ref" && i > 0) return;
      const y = columnOf(run, col).map((v) => (v === null ? null : v * scale));
      cols.push(y);
      const ref = col === "x_ref";
      specs.push({
        label: ref ? clabel : `${clabel} (${label})`,
        stroke: ref ? "#222" : color, width: ref ? 1 : axis ? 1 : 1.5,
        // a panel's second curve of one run (p2, command u) dotted
        dash: ref ? [5, 3] : dash || (j > refs && !axis ? [2, 2] : undefined),
        scale: axis ? "y2" : "y", spanGaps: true, alpha: axis ? 0.6 : 1,
      });
    });
    add(run.series.t, cols, specs);
  });
  // the Monte Carlo band of x, and of e = x_ref - x (the same reference in every draw)
  const onX = panel.cols.some(([c]) => c === "x"), onE = panel.cols.some(([c]) => c === "e");
  if (S.band && (onX || onE)) {
    const b = S.band.band, k = series.length, r = S.last.runs[0].series.x_ref;
    const scaled = (q) => b[q].map((v, i) => 1e3 * (onX ? v : r[i] - v));
    add(S.band.t, (onX ? ["min", "p5", "p95", "max"] : ["max", "p95", "p5", "min"]).map(scaled),
      ["min", "5 %", "95 %", "max"].map((q) => ({
        label: `MC ${q} (${S.band.controller})`, stroke: "rgba(31,95,168,0.35)", width: 0.5,
        scale: "y", spanGaps: true, mc: q })));
    bands.push({ series: [k + 3, k], fill: "rgba(31,95,168,0.08)" },
               { series: [k + 2, k + 1], fill: "rgba(31,95,168,0.18)" });
  }
  const data = tables.length === 1 ? tables[0] : uPlot.join(tables);
  return { data, series, bands };
}

function chartSize() {
  const w = $("#charts").clientWidth;
  const cols = Math.max(1, Math.floor(w / 440));
  return { width: Math.floor(w / cols) - 10, height: 230 };
}

function draw() {
  if (!S.last) return;  // nothing ran yet (the first run failed: its message is shown)
  drawMetrics();
  const root = $("#charts");
  const size = chartSize();
  S.state.panels.forEach((panel, i) => {
    const { data, series, bands } = panelData(panel);
    const sig = series.map((s) => s.label).join("|") + bands.length;
    let c = S.charts[i];
    if (c && c.sig === sig) {
      c.plot.setData(data);
      return;
    }
    if (c) c.plot.destroy();
    let div = root.children[i];
    if (!div) { div = document.createElement("div"); div.className = "chart"; root.appendChild(div); }
    const axes = [{ label: "t [s]" }, { label: panel.y, scale: "y" }];
    if (panel.y2) axes.push({ label: panel.y2, scale: "y2", side: 1, grid: { show: false } });
    const opts = {
      title: panel.title, ...size, series, bands, axes,
      scales: { x: { time: false } }, cursor: { sync: { key: "studio" } },
      hooks: { draw: [() => { S.lastDraw = performance.now(); }] },
      legend: { live: false },
    };
    const plot = new uPlot(opts, data, div);
    // one legend entry for the band: "MC min / 5 % / 95 % / max (ctrl), N draws"
    const mc = new Map(series.filter((s) => s.mc).map((s) => [s.label, s.mc]));
    for (const row of plot.root.querySelectorAll(".u-legend .u-series")) {
      const lab = row.querySelector(".u-label"), q = lab && mc.get(lab.textContent);
      if (!q) continue;
      if (q !== "min") row.style.display = "none";
      else lab.textContent = `MC min / 5 % / 95 % / max (${S.band.controller}, ${S.band.ok} draws)`;
    }
    S.charts[i] = { sig, plot };
  });
}

function metricText(v) {
  if (v === null || v === undefined) return "–";
  return Number.isInteger(v) && Math.abs(v) < 1e9 ? String(v) : Number(v).toPrecision(4);
}

function drawMetrics() {
  const cols = lines().map(([label, run]) => [label, run.metrics]);
  const names = [];
  for (const [, m] of cols) for (const k of Object.keys(m)) if (!names.includes(k)) names.push(k);
  const mc = S.band ? S.band.metrics : null;
  const head = ["metric", ...cols.map(([l]) => l)];
  if (mc) head.push(`MC mean (${S.band.controller})`, "MC 95 %");
  const md = S.state.metric_display || {};
  const rows = names.map((n) => {
    const d = md[n] || { label: `${n}${S.meta.metric_units[n] ? ` [${S.meta.metric_units[n]}]` : ""}`,
                         scale: 1 };
    const sc = (v) => (v === null || v === undefined ? v : v * d.scale);
    const cells = [d.label, ...cols.map(([, m]) => metricText(sc(m[n])))];
    if (mc) cells.push(metricText(sc(mc[n] && mc[n].mean)), metricText(sc(mc[n] && mc[n].p95)));
    return cells;
  });
  const table = $("#metrics"), shape = head.join("|") + "#" + names.join("|");
  if (table.dataset.shape === shape) {  // same rows and columns: update the cells' text only
    [...table.tBodies[0].rows].forEach((tr, i) => rows[i].forEach((c, j) => {
      if (tr.cells[j].textContent !== c) tr.cells[j].textContent = c;
    }));
    return;
  }
  table.dataset.shape = shape;
  const tr = document.createElement("tr");
  for (const h of head) { const th = document.createElement("th"); th.textContent = h; tr.appendChild(th); }
  table.tHead.replaceChildren(tr);
  table.tBodies[0].replaceChildren(...rows.map((cells, i) => {
    const row = document.createElement("tr");
    row.dataset.metric = names[i];
    for (const c of cells) { const td = document.createElement("td"); td.textContent = c; row.appendChild(td); }
    return row;
  }));
}

// ---------------------------------------------------------------- actions
async function loadScenario(name) {
  S.scenario = name;
  S.state = await getJSON(`/api/scenario?name=${encodeURIComponent(name)}`);
  S.meta.keys = S.state.keys;
  S.set = {};
  S.band = null;
  $("#description").textContent = S.state.description;
  $("#circuit").value = S.state.circuit;
  $("#ctrl-a").value = S.state.default_controller;
  const other = S.state.compare.find((c) => c !== S.state.default_controller);
  $("#ctrl-b").value = "";
  $("#mc-dists").value = S.state.dists.join("\n");
  $("#forms").innerHTML = "";
  buildForms();
  drawCircuit();
  if (other) $("#ctrl-b").title = `the scenario compares with ${other}`;
  changed();
}

// the same scenario on another circuit: its keys (forms rebuilt), the changes that still apply
async function loadCircuit(circuit) {
  let st;
  try {
    st = await getJSON(`/api/scenario?name=${encodeURIComponent(S.scenario)}` +
                       `&circuit=${encodeURIComponent(circuit)}`);
  } catch (e) {
    showError(String(e.message || e), "circuit");
    $("#circuit").value = S.state.circuit;
    return;
  }
  const keys = new Set(st.keys.map((k) => k.key));
  S.set = Object.fromEntries(Object.entries(S.set).filter(([k]) => keys.has(k)));
  S.set.circuit = circuit;
  S.state = st;
  S.meta.keys = st.keys;
  $("#mc-dists").value = st.dists.join("\n");
  $("#forms").innerHTML = "";
  buildForms();
  drawCircuit();
  changed();
}

async function exportAs(fmt) {
  const body = request();
  if ((fmt === "png" || fmt === "svg") && S.pinned) body.pin = S.pinned.request;
  if ((fmt === "png" || fmt === "svg") && S.band) {  // the server runs the same study again
    for (const k of ["dists", "runs", "seed"]) body[k] = S.band.request[k];
  }
  const r = await post(`/api/export/${fmt}`, body);
  if (!r.ok) {
    const j = await r.json();
    showError(j.error || r.statusText, j.key);
    return;
  }
  const blob = await r.blob();
  const name = (r.headers.get("content-disposition") || "").match(/filename="([^"]+)"/);
  S.exports[fmt] = { name: name ? name[1] : `studio.${fmt}`, size: blob.size,
                     text: fmt === "toml" || fmt === "csv" || fmt === "svg" ? await blob.text() : null };
  const a = document.createElement("a");
  a.href = URL.createObjectURL(blob);
  if (fmt === "energy") {  // shown on the page as well as saved
    $("#energy-img").src = URL.createObjectURL(blob);
    $("#energy").hidden = false;
  }
  a.download = S.exports[fmt].name;
  document.body.appendChild(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(a.href), 1000);
}

async function robustness() {
  const body = request();
  body.controllers = [body.controllers[0]];
  body.dists = $("#mc-dists").value.split("\n").map((s) => s.trim()).filter((s) => s);
  body.runs = Number($("#mc-runs").value);
  body.seed = Number($("#mc-seed").value);
  const changes = S.changes;
  $("#mc-status").textContent = `running ${body.runs} draws...`;
  $("#mc-run").disabled = true;
  try {
    const r = await post("/api/robustness", body);
    const j = await r.json();
    if (!r.ok) {
      showError(j.error || r.statusText, j.key);
      $("#mc-status").textContent = "failed";
      return;
    }
    if (j.superseded) return;
    if (S.changes !== changes) {  // the gains moved meanwhile: this band is not theirs
      $("#mc-status").textContent = "values changed during the study: run it again";
      return;
    }
    clearError();
    j.request = body;
    j.t = f64(j.t);
    decode(j.band);
    S.band = j;
    draw();
    const fails = j.failed.length ? `; ${j.runs - j.ok} failed: ${j.failed[0]}` : "";
    $("#mc-status").textContent = `${j.ok} of ${j.runs} runs in ${j.elapsed.toFixed(2)} s${fails}`;
  } finally {
    $("#mc-run").disabled = false;
  }
}

async function main() {
  S.meta = await getJSON("/api/meta");
  for (const n of S.meta.scenarios) $("#scenario").add(new Option(n, n));
  for (const c of S.meta.circuits) $("#circuit").add(new Option(c, c));
  $("#circuit").addEventListener("change", () => loadCircuit($("#circuit").value));
  $("#ctrl-b").add(new Option("(none)", ""));
  for (const c of S.meta.controllers) {
    $("#ctrl-a").add(new Option(c, c));
    $("#ctrl-b").add(new Option(c, c));
  }
  $("#scenario").addEventListener("change", () => loadScenario($("#scenario").value));
  for (const id of ["#ctrl-a", "#ctrl-b"]) {
    $(id).addEventListener("change", () => { buildForms(); changed(); });
  }
  $("#pin").addEventListener("click", () => {
    if (!S.last) return;
    S.pinned = { request: { ...S.last.request, controllers: [S.last.runs[0].controller] },
                 run: S.last.runs[0], label: `pinned ${S.last.runs[0].controller}` };
    $("#unpin").disabled = false;
    draw();
  });
  $("#unpin").addEventListener("click", () => { S.pinned = null; $("#unpin").disabled = true; draw(); });
  $("#reset").addEventListener("click", () => loadScenario(S.scenario));
  for (const b of document.querySelectorAll("[data-export]")) {
    b.addEventListener("click", () => exportAs(b.dataset.export));
  }
  $("#mc-run").addEventListener("click", robustness);
  $("#search").addEventListener("input", filterForms);
  window.addEventListener("resize", () => {
    const size = chartSize();
    for (const c of S.charts) if (c) c.plot.setSize(size);
  });
  $("#scenario").value = S.meta.first;
  await loadScenario(S.meta.first);
}

main().catch((e) => showError(`the studio could not start: ${e}`));
