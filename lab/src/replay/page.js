// ARSOn replay: plays one traced run. Everything it shows is rebuilt from the events in the
// page's data block; nothing is fetched. State can be set from the address's fragment:
// #t=0.5 (fraction of the run), view=shared|uav3, msgs=evidence|plan|all|none, trail=1|0.1|0.02.
"use strict";

(function () {
  const started = performance.now();
  const errorBox = document.getElementById("error");
  function fail(message) {
    errorBox.hidden = false;
    errorBox.textContent = "replay failed: " + message;
    document.body.dataset.error = message;
    console.error("arson-replay error: " + message);
  }
  window.addEventListener("error", (e) => fail(e.message || String(e)));

  const D = JSON.parse(document.getElementById("data").textContent);
  const [A, B] = D.grid;
  const M = D.agents;
  const dec = D.decisions;
  const msg = D.messages;
  const duration = Math.max(D.duration_s, 1e-9);

  // ---- colours -------------------------------------------------------------------------------
  // Each UAV's colour as the page's data gives it: plot-run's for the same run.
  function uavColour(u, alpha) {
    const c = D.uav_colours[u] || [0, 0, 0];
    return "rgba(" + c[0] + "," + c[1] + "," + c[2] + "," + (alpha === undefined ? 1 : alpha) + ")";
  }
  // The belief on a log scale, white at the prior: blue below it (searched and not seen),
  // yellow to dark red above it (seen).
  const logPrior = Math.log10(D.model.prior);
  const logLow = logPrior - 3;
  const below = [[255, 255, 255], [198, 219, 239], [107, 174, 214], [33, 113, 181], [8, 48, 107]];
  const above = [[255, 255, 255], [254, 217, 118], [253, 141, 60], [227, 26, 28], [128, 0, 38]];
  function ramp(stops, f) {
    const x = Math.min(Math.max(f, 0), 1) * (stops.length - 1);
    const i = Math.min(Math.floor(x), stops.length - 2);
    const w = x - i;
    const c = stops[i].map((v, k) => Math.round(v + (stops[i + 1][k] - v) * w));
    return "rgb(" + c[0] + "," + c[1] + "," + c[2] + ")";
  }
  function beliefColour(p) {
    const l = p > 0 ? Math.log10(p) : -Infinity;
    if (l >= logPrior) {
      return ramp(above, logPrior >= 0 ? 1 : (l - logPrior) / -logPrior);
    }
    return ramp(below, (logPrior - l) / (logPrior - logLow));
  }

  // ---- the model -----------------------------------------------------------------------------
  const m = D.model;
  const logit = (p) => Math.log(p / (1 - p));
  const llrPos = Math.log(m.p_tp / m.p_fp);
  const llrNeg = Math.log((1 - m.p_tp) / (1 - m.p_fp));
  // As the agents' SensorModel::posterior_from, with cell c's prior (a prior map's, if any).
  function posterior(nPos, nNeg, c) {
    const prior = m.priors ? m.priors[c] : m.prior;
    if (!(prior > 0)) return 0;
    if (m.p_fp === 0 && nPos > 0) return 1;
    if (m.p_tp === 1 && nNeg > 0) return 0;
    let x = logit(prior);
    if (nPos > 0) x += nPos * llrPos;
    if (nNeg > 0) x += nNeg * llrNeg;
    return x >= 0 ? 1 / (1 + Math.exp(-x)) : Math.exp(x) / (1 + Math.exp(x));
  }

  // ---- indices -------------------------------------------------------------------------------
  const byUav = Array.from({ length: M }, () => []);
  for (let i = 0; i < dec.t_s.length; i++) byUav[dec.uav[i]].push(i);
  const fires = new Set(D.fires);
  const confirmedAt = dec.confirmed.map(([row, cell]) => ({ t: dec.t_s[row], uav: dec.uav[row], cell }));
  const events = D.lost.map(([t, u]) => ({ t, u, kind: "lost" }))
    .concat(D.restarted.map(([t, u]) => ({ t, u, kind: "restarted" })))
    .sort((x, y) => x.t - y.t);
  const decisionTimes = Array.from(new Set(dec.t_s)).sort((x, y) => x - y);

  function lastAtOrBefore(rows, t) {
    let lo = 0, hi = rows.length - 1, best = -1;
    while (lo <= hi) {
      const mid = (lo + hi) >> 1;
      if (dec.t_s[rows[mid]] <= t) { best = mid; lo = mid + 1; } else { hi = mid - 1; }
    }
    return best;
  }
  function centre(cell) {
    return [cell % A + 0.5, Math.floor(cell / A) + 0.5];
  }
  // Where UAV u is at t: on the line between its decisions' cells.
  function position(u, t) {
    const rows = byUav[u];
    const k = lastAtOrBefore(rows, t);
    if (k < 0) return rows.length ? centre(dec.cell[rows[0]]) : [0.5, 0.5];
    const here = centre(dec.cell[rows[k]]);
    if (k + 1 >= rows.length) return here;
    const t0 = dec.t_s[rows[k]], t1 = dec.t_s[rows[k + 1]];
    if (isDown(u, t) || t1 <= t0) return here;
    const there = centre(dec.cell[rows[k + 1]]);
    const w = Math.min(Math.max((t - t0) / (t1 - t0), 0), 1);
    return [here[0] + (there[0] - here[0]) * w, here[1] + (there[1] - here[1]) * w];
  }
  function isDown(u, t) {
    let down = false;
    for (const e of events) {
      if (e.t > t) break;
      if (e.u === u) down = e.kind === "lost";
    }
    return down;
  }

  // The samples held at t: every one (shared) or those UAV `who` took or was delivered.
  function belief(t, who) {
    const pos = new Uint32Array(A * B);
    const neg = new Uint32Array(A * B);
    for (let i = 0; i < dec.t_s.length && dec.t_s[i] <= t; i++) {
      if (dec.sample[i] < 0 || (who >= 0 && dec.uav[i] !== who)) continue;
      (dec.sample[i] === 1 ? pos : neg)[dec.cell[i]]++;
    }
    if (who >= 0) {
      for (let i = 0; i < msg.t_s.length && msg.t_s[i] <= t; i++) {
        if (msg.kind[i] !== 0) continue;
        const k = msg.to[i].indexOf(who);
        if (k < 0) continue;
        const due = msg.due_s[i].length ? msg.due_s[i][k] : msg.sent_s[i];
        if (due > t) continue;
        (msg.positive[i] === 1 ? pos : neg)[msg.cell[i]]++;
      }
    }
    const p = new Float64Array(A * B);
    for (let c = 0; c < A * B; c++) p[c] = posterior(pos[c], neg[c], c);
    return p;
  }

  // ---- drawing -------------------------------------------------------------------------------
  const map = document.getElementById("map");
  const ctx = map.getContext("2d");
  const pad = { left: 44, bottom: 36, top: 10, right: 10 };
  const cellPx = Math.max(2, Math.min(60, Math.floor(760 / Math.max(A, B))));
  map.width = pad.left + A * cellPx + pad.right;
  map.height = pad.top + B * cellPx + pad.bottom;
  const X = (x) => pad.left + x * cellPx;
  const Y = (y) => pad.top + (B - y) * cellPx;

  function ticks(n) {
    const step = [1, 2, 5, 10, 20, 25, 50, 100, 200, 500].find((s) => n / s <= 10) || Math.ceil(n / 10);
    const out = [1];
    for (let v = step; v <= n; v += step) if (v >= 1 + 0.75 * step) out.push(v);
    return out;
  }
  function drawAxes() {
    ctx.fillStyle = "#222";
    ctx.font = "12px system-ui, sans-serif";
    ctx.textAlign = "center";
    ctx.textBaseline = "top";
    for (const a of ticks(A)) ctx.fillText(String(a), X(a - 0.5), Y(0) + 4);
    ctx.fillText("a (cell column)", X(A / 2), Y(0) + 19);
    ctx.textAlign = "right";
    ctx.textBaseline = "middle";
    for (const b of ticks(B)) ctx.fillText(String(b), X(0) - 5, Y(b - 0.5));
    ctx.save();
    ctx.translate(11, Y(B / 2));
    ctx.rotate(-Math.PI / 2);
    ctx.textAlign = "center";
    ctx.fillText("b (cell row)", 0, 0);
    ctx.restore();
  }
  function cross(x, y, r, colour, width) {
    ctx.strokeStyle = colour;
    ctx.lineWidth = width;
    ctx.beginPath();
    ctx.moveTo(x - r, y - r); ctx.lineTo(x + r, y + r);
    ctx.moveTo(x - r, y + r); ctx.lineTo(x + r, y - r);
    ctx.stroke();
  }
  const mark = Math.max(3, cellPx * 0.32);

  function draw(t, who, msgs, trail) {
    ctx.clearRect(0, 0, map.width, map.height);
    ctx.fillStyle = "#fff";
    ctx.fillRect(0, 0, map.width, map.height);
    const p = belief(t, who);
    for (let c = 0; c < A * B; c++) {
      ctx.fillStyle = beliefColour(p[c]);
      const [x, y] = [c % A, Math.floor(c / A)];
      ctx.fillRect(X(x), Y(y + 1), cellPx, cellPx);
    }
    if (cellPx >= 8) {
      ctx.strokeStyle = "rgba(0,0,0,0.08)";
      ctx.lineWidth = 1;
      ctx.beginPath();
      for (let a = 0; a <= A; a++) { ctx.moveTo(X(a), Y(0)); ctx.lineTo(X(a), Y(B)); }
      for (let b = 0; b <= B; b++) { ctx.moveTo(X(0), Y(b)); ctx.lineTo(X(A), Y(b)); }
      ctx.stroke();
    }
    ctx.strokeStyle = "#888";
    ctx.lineWidth = 1;
    ctx.strokeRect(X(0), Y(B), A * cellPx, B * cellPx);
    // Fires: black squares.
    ctx.strokeStyle = "#000";
    ctx.lineWidth = Math.max(2, cellPx * 0.12);
    for (const c of fires) {
      const [x, y] = [c % A, Math.floor(c / A)];
      ctx.strokeRect(X(x) + 1.5, Y(y + 1) + 1.5, cellPx - 3, cellPx - 3);
    }
    // Paths so far.
    const from = trail >= 1 ? -Infinity : t - trail * duration;
    const here = [];
    for (let u = 0; u < M; u++) {
      const rows = byUav[u];
      const now = position(u, t);
      here.push(now);
      ctx.strokeStyle = uavColour(u, 0.85);
      ctx.lineWidth = M > 16 ? 1.2 : 2;
      ctx.beginPath();
      let started = false;
      for (const r of rows) {
        if (dec.t_s[r] > t) break;
        if (dec.t_s[r] < from) continue;
        const [x, y] = centre(dec.cell[r]);
        if (!started) { ctx.moveTo(X(x), Y(y)); started = true; } else { ctx.lineTo(X(x), Y(y)); }
      }
      if (started) { ctx.lineTo(X(now[0]), Y(now[1])); ctx.stroke(); }
    }
    // Messages on their way (and, for a moment after, those just delivered or dropped).
    if (msgs !== "none") {
      const linger = duration / 100;
      ctx.lineWidth = 1;
      for (let i = 0; i < msg.t_s.length && msg.t_s[i] <= t; i++) {
        if ((msgs === "evidence" && msg.kind[i] !== 0) || (msgs === "plan" && msg.kind[i] !== 1)) continue;
        if (msg.t_s[i] + linger < t && !msg.due_s[i].some((d) => d > t)) continue;
        const s = here[msg.uav[i]];
        ctx.setLineDash([]);
        ctx.strokeStyle = uavColour(msg.uav[i], 0.45);
        ctx.beginPath();
        msg.to[i].forEach((r, k) => {
          const due = msg.due_s[i].length ? msg.due_s[i][k] : msg.sent_s[i];
          if (Math.max(due, msg.t_s[i] + linger) < t) return;
          ctx.moveTo(X(s[0]), Y(s[1]));
          ctx.lineTo(X(here[r][0]), Y(here[r][1]));
        });
        ctx.stroke();
        if (msg.t_s[i] + linger >= t && msg.dropped[i].length) {
          ctx.setLineDash([4, 3]);
          ctx.strokeStyle = "rgba(200,0,0,0.75)";
          ctx.beginPath();
          for (const r of msg.dropped[i]) {
            ctx.moveTo(X(s[0]), Y(s[1]));
            ctx.lineTo(X(here[r][0]), Y(here[r][1]));
          }
          ctx.stroke();
        }
      }
      ctx.setLineDash([]);
    }
    // Confirmations: green discs on fires, magenta crosses elsewhere.
    for (const c of confirmedAt) {
      if (c.t > t) continue;
      const [x, y] = centre(c.cell);
      if (fires.has(c.cell)) {
        ctx.fillStyle = "#1a9641";
        ctx.strokeStyle = "#000";
        ctx.lineWidth = 1.5;
        ctx.beginPath();
        ctx.arc(X(x), Y(y), mark, 0, 2 * Math.PI);
        ctx.fill();
        ctx.stroke();
      } else {
        cross(X(x), Y(y), mark, "#c51b7d", 3);
      }
    }
    // The UAVs: a disc each (grey cross when lost), a ring where one was restarted.
    for (const e of events) {
      if (e.t > t || e.kind !== "restarted") continue;
      const [x, y] = position(e.u, e.t);
      ctx.strokeStyle = uavColour(e.u);
      ctx.lineWidth = 2;
      ctx.beginPath();
      ctx.arc(X(x), Y(y), mark + 3, 0, 2 * Math.PI);
      ctx.stroke();
    }
    for (let u = 0; u < M; u++) {
      const [x, y] = here[u];
      if (isDown(u, t)) {
        cross(X(x), Y(y), mark + 1, "#555", 3);
        continue;
      }
      ctx.fillStyle = uavColour(u);
      ctx.strokeStyle = "#fff";
      ctx.lineWidth = 1.5;
      ctx.beginPath();
      ctx.arc(X(x), Y(y), Math.max(3, mark * 0.8), 0, 2 * Math.PI);
      ctx.fill();
      ctx.stroke();
      if (M <= 16 && cellPx >= 14) {
        ctx.fillStyle = "#fff";
        ctx.font = "bold " + Math.round(mark) + "px system-ui, sans-serif";
        ctx.textAlign = "center";
        ctx.textBaseline = "middle";
        ctx.fillText(String(u), X(x), Y(y) + 0.5);
      }
    }
    drawAxes();
    counts(t);
  }

  // ---- the side panel ------------------------------------------------------------------------
  function drawColourbar() {
    const bar = document.getElementById("colourbar");
    const c = bar.getContext("2d");
    const [x0, x1, y0, h] = [10, 250, 6, 18];
    for (let x = x0; x < x1; x++) {
      const l = logLow + ((x - x0) / (x1 - x0)) * -logLow;
      c.fillStyle = beliefColour(Math.pow(10, l));
      c.fillRect(x, y0, 1, h);
    }
    c.strokeStyle = "#888";
    c.strokeRect(x0 + 0.5, y0 + 0.5, x1 - x0, h);
    c.fillStyle = "#222";
    c.font = "11px system-ui, sans-serif";
    c.textAlign = "center";
    c.textBaseline = "top";
    const at = (l) => x0 + ((l - logLow) / -logLow) * (x1 - x0);
    for (let l = Math.ceil(logLow); l <= 0; l++) {
      if (Math.abs(at(l) - at(logPrior)) < 16) continue;
      c.fillRect(at(l), y0 + h, 1, 4);
      c.fillText(l === 0 ? "1" : "1e" + l, at(l), y0 + h + 6);
    }
    c.fillRect(at(logPrior), y0 - 4, 1.5, h + 8);
    c.fillText("prior " + D.model.prior.toPrecision(2), at(logPrior), y0 + h + 20);
  }
  function drawLegend() {
    const lg = document.getElementById("legend");
    const c = lg.getContext("2d");
    c.font = "12px system-ui, sans-serif";
    c.textBaseline = "middle";
    const rows = [
      ["fire", (x, y) => { c.strokeStyle = "#000"; c.lineWidth = 2.5; c.strokeRect(x - 7, y - 7, 14, 14); }],
      ["fire confirmed (found)", (x, y) => { c.fillStyle = "#1a9641"; c.strokeStyle = "#000"; c.lineWidth = 1.5; c.beginPath(); c.arc(x, y, 6, 0, 7); c.fill(); c.stroke(); }],
      ["false confirmation", (x, y) => { c.strokeStyle = "#c51b7d"; c.lineWidth = 3; c.beginPath(); c.moveTo(x - 6, y - 6); c.lineTo(x + 6, y + 6); c.moveTo(x - 6, y + 6); c.lineTo(x + 6, y - 6); c.stroke(); }],
      ["UAV now, and its path", (x, y) => { c.strokeStyle = uavColour(0); c.lineWidth = 2; c.beginPath(); c.moveTo(x - 14, y + 4); c.lineTo(x, y); c.stroke(); c.fillStyle = uavColour(0); c.beginPath(); c.arc(x, y, 5, 0, 7); c.fill(); }],
      ["UAV lost", (x, y) => { c.strokeStyle = "#555"; c.lineWidth = 3; c.beginPath(); c.moveTo(x - 6, y - 6); c.lineTo(x + 6, y + 6); c.moveTo(x - 6, y + 6); c.lineTo(x + 6, y - 6); c.stroke(); }],
      ["UAV restarted here", (x, y) => { c.strokeStyle = uavColour(0); c.lineWidth = 2; c.beginPath(); c.arc(x, y, 7, 0, 7); c.stroke(); }],
      ["message delivered", (x, y) => { c.setLineDash([]); c.strokeStyle = uavColour(0, 0.6); c.lineWidth = 1.5; c.beginPath(); c.moveTo(x - 14, y); c.lineTo(x + 8, y); c.stroke(); }],
      ["message dropped", (x, y) => { c.setLineDash([4, 3]); c.strokeStyle = "rgba(200,0,0,0.8)"; c.lineWidth = 1.5; c.beginPath(); c.moveTo(x - 14, y); c.lineTo(x + 8, y); c.stroke(); c.setLineDash([]); }],
    ];
    rows.forEach(([label, icon], i) => {
      const y = 12 + i * 23;
      icon(22, y);
      c.fillStyle = "#222";
      c.fillText(label, 42, y);
    });
  }
  const countsTable = document.getElementById("counts");
  function counts(t) {
    let decisions = 0, found = new Set(), falses = 0;
    for (let i = 0; i < dec.t_s.length && dec.t_s[i] <= t; i++) decisions++;
    for (const c of confirmedAt) {
      if (c.t > t) continue;
      if (fires.has(c.cell)) found.add(c.cell); else falses++;
    }
    let sent = 0, delivered = 0, dropped = 0;
    for (let i = 0; i < msg.t_s.length && msg.t_s[i] <= t; i++) {
      sent += msg.to[i].length + msg.dropped[i].length;
      dropped += msg.dropped[i].length;
      msg.to[i].forEach((_, k) => {
        const due = msg.due_s[i].length ? msg.due_s[i][k] : msg.sent_s[i];
        if (due <= t) delivered++;
      });
    }
    let lost = 0;
    for (let u = 0; u < M; u++) if (isDown(u, t)) lost++;
    const rows = [
      ["decisions", decisions],
      ["fires found", found.size + " of " + fires.size],
      ["false confirmations", falses],
      ["messages sent (per receiver)", sent],
      ["delivered", delivered],
      ["dropped", dropped],
      ["UAVs down now", lost + " of " + M],
    ];
    countsTable.replaceChildren(...rows.map(([k, v]) => {
      const tr = document.createElement("tr");
      const a = document.createElement("td");
      const b = document.createElement("td");
      a.textContent = k;
      b.textContent = String(v);
      tr.append(a, b);
      return tr;
    }));
  }
  function timeText(t) {
    const unit = duration >= 2 * 3600 ? ["h", 3600] : duration >= 120 ? ["min", 60] : ["s", 1];
    const digits = unit[0] === "s" ? 1 : 2;
    const s = Math.round(t);
    const hms = Math.floor(s / 3600) + ":" + String(Math.floor(s / 60) % 60).padStart(2, "0") + ":" + String(s % 60).padStart(2, "0");
    return (t / unit[1]).toFixed(digits) + " " + unit[0] + " (" + hms + ")";
  }

  // ---- controls ------------------------------------------------------------------------------
  const slider = document.getElementById("slider");
  const clock = document.getElementById("clock");
  const play = document.getElementById("play");
  const speed = document.getElementById("speed");
  const view = document.getElementById("view");
  const msgsSel = document.getElementById("msgs");
  const trailSel = document.getElementById("trail");
  view.add(new Option("shared (every sample)", "shared"));
  for (let u = 0; u < M; u++) view.add(new Option("UAV " + u + "'s", "uav" + u));

  let t = 0;
  function render() {
    const who = view.value === "shared" ? -1 : Number(view.value.slice(3));
    draw(t, who, msgsSel.value, Number(trailSel.value));
    clock.value = timeText(t) + " of " + timeText(duration);
    slider.value = String(Math.round((t / duration) * 1000));
  }
  slider.addEventListener("input", () => { t = (Number(slider.value) / 1000) * duration; render(); });
  for (const el of [view, msgsSel, trailSel]) el.addEventListener("change", render);
  let playing = false, last = 0;
  function frame(now) {
    if (!playing) return;
    const dt = (now - last) / 1000;
    last = now;
    t = Math.min(duration, t + (dt * duration * Number(speed.value)) / 30);
    render();
    if (t >= duration) { setPlaying(false); return; }
    requestAnimationFrame(frame);
  }
  function setPlaying(on) {
    playing = on;
    play.innerHTML = on ? "&#10074;&#10074;" : "&#9654;";
    if (on) {
      if (t >= duration) t = 0;
      last = performance.now();
      requestAnimationFrame(frame);
    }
  }
  play.addEventListener("click", () => setPlaying(!playing));
  function step(dir) {
    if (dir > 0) t = decisionTimes.find((x) => x > t + 1e-9) ?? duration;
    else t = [...decisionTimes].reverse().find((x) => x < t - 1e-9) ?? 0;
    render();
  }
  document.addEventListener("keydown", (e) => {
    if (e.target && e.target.tagName === "SELECT") return;
    if (e.key === " ") { e.preventDefault(); setPlaying(!playing); }
    if (e.key === "ArrowRight") { e.preventDefault(); step(1); }
    if (e.key === "ArrowLeft") { e.preventDefault(); step(-1); }
  });

  // ---- start ---------------------------------------------------------------------------------
  document.getElementById("title").textContent = D.title;
  const end = D.end
    ? (D.end.censored ? "censored at the time limit, " : D.end.found ? "every fire found at " : "ended at ") +
      timeText(D.end.search_time_s) + ", " + D.end.errors + " false confirmation(s)"
    : "the trace stops before this run's end" + (D.cut_line ? " (its last line was cut)" : "");
  document.getElementById("outcome").textContent =
    "run " + D.run + " (seed " + D.seed + "), " + M + " UAV(s) on " + A + " x " + B + " cells, P_TP = " +
    m.p_tp + ", P_FP = " + m.p_fp + ": " + end + ".";
  const hash = new URLSearchParams(location.hash.slice(1));
  if (hash.has("t")) t = Math.min(Math.max(Number(hash.get("t")) || 0, 0), 1) * duration;
  if (hash.has("view") && [...view.options].some((o) => o.value === hash.get("view"))) view.value = hash.get("view");
  if (hash.has("msgs")) msgsSel.value = hash.get("msgs");
  if (hash.has("trail")) trailSel.value = hash.get("trail");
  drawColourbar();
  drawLegend();
  render();
  document.body.dataset.ready = "1";
  console.log("arson-replay: ready in " + Math.round(performance.now() - started) + " ms after the script began, " +
    Math.round(performance.now()) + " ms after navigation (" + dec.t_s.length + " decisions, " + msg.t_s.length + " messages)");
  if (hash.get("play") === "1") setPlaying(true);
})();
