"""The page: plain HTML + JS, no external assets. It polls ``/api/state`` and posts answers.

Element ids a scripted person (the browser test) relies on: ``#phase``, ``#question`` (with
``data-index``), ``#left`` / ``#right`` (with ``data-f``: the exact objective vector as JSON),
the buttons ``#left-better``, ``#indifferent``, ``#right-better``, ``#final`` and ``#close``;
``#done`` (shown when the run is over: no more questions, where the results were saved) and the
EP chart ``#ep`` with its axis titles ``#ep-xlabel`` / ``#ep-ylabel`` (objective name and unit,
from the state's ``info.axes``).
"""

__all__ = ["PAGE"]

PAGE = r"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>PBMORL: which policy do you prefer?</title>
<style>
body{font-family:sans-serif;margin:1.2em;max-width:1100px;color:#222}
.cards{display:flex;gap:1.5em;flex-wrap:wrap}.card{border:2px solid #ccc;padding:.6em;border-radius:6px}
#left{border-color:#1f77b4}#right{border-color:#ff7f0e}
.video{width:240px;height:180px;background:#eee;display:flex;align-items:center;
justify-content:center;text-align:center;font-size:.8em}
button{font-size:1.1em;margin:.4em;padding:.4em .9em}table{border-collapse:collapse}
td,th{padding:.15em .6em;border-bottom:1px solid #ddd;text-align:right}
#final .final-policy{display:inline-block;vertical-align:top;margin:.3em}
#ep-note{max-width:300px;font-size:.8em}
#status{background:#f4f4f4;padding:.4em;border-radius:4px}
#done{background:#e6f4e6;border:2px solid #2a2;padding:.6em;border-radius:6px;margin:.6em 0}
#done code{word-break:break-all}
#ep text{font-size:11px;fill:#333}
</style></head><body>
<h1 id="title">Which policy do you prefer?</h1>
<div id="status"><span id="phase">loading…</span> · queries <span id="queries">0</span> of
<span id="budget">?</span> · env steps <span id="steps">0</span> · <span id="message"></span></div>
<div id="done" hidden></div>
<div id="question" data-index="">
 <div class="cards">
  <div class="card" id="left" data-f=""><h2>Left</h2><div class="video" id="left-video"></div>
   <div id="left-values"></div></div>
  <div class="card" id="right" data-f=""><h2>Right</h2><div class="video" id="right-video"></div>
   <div id="right-values"></div></div>
  <div class="card"><h2 id="ep-title">Current EP</h2><svg id="ep" width="340" height="280"></svg>
   <div id="ep-note"></div></div>
 </div>
 <div id="buttons"><button id="left-better" disabled>Left is better</button>
 <button id="indifferent" disabled>Indifferent</button>
 <button id="right-better" disabled>Right is better</button></div>
</div>
<h3>What the model believes (top policies by the preference model)</h3><table id="top"></table>
<div id="final"></div>
<p><button id="close">Close session</button> (rerun the command to resume)</p>
<script>
"use strict";
const token = new URLSearchParams(location.search).get("token") || "";
const q = (p) => p + (p.includes("?") ? "&" : "?") + "token=" + encodeURIComponent(token);
const $ = (id) => document.getElementById(id);
let shown = null, sending = false, info = null;
function fmt(v){return Number(v).toPrecision(4)}
function units(){return (info && info.units) || []}
function values(F){
  const names = (info && info.objectives) || F.map((_, i) => "f" + (i + 1));
  return F.map((v, i) => names[i] + " = " + fmt(v) + (units()[i] ? " " + units()[i] : "")).join("<br>");
}
function measured(m){  // the Go2's evaluation measures, where the task has them
  if (!m) return "";
  return "<br><small>speed " + fmt(m.speed) + " m/s, torque " + fmt(m.torque) +
    " N·m, survived " + Math.round(100 * m.survived) + "%</small>";
}
function setVideo(el, side){
  el.textContent = "";
  if (side.video){const img = document.createElement("img"); img.src = q("/files/" + side.video);
    img.width = 240; img.height = 180; img.alt = "rollout video"; el.appendChild(img);}
  else el.textContent = side.note || "no video";
}
const SVG = "http://www.w3.org/2000/svg";
function axes(){  // the axis titles: objective names with their units
  if (info && info.axes) return info.axes;
  const names = (info && info.objectives) || ["f1", "f2"];
  return names.map((n, i) => (n + " " + (units()[i] || "")).trim());
}
function tick(v){return String(Number(Number(v).toPrecision(3)))}
function el(svg, tag, attrs, text){
  const e = document.createElementNS(SVG, tag);
  for (const k in attrs) e.setAttribute(k, attrs[k]);
  if (text !== undefined) e.textContent = text;
  svg.appendChild(e); return e;
}
function range(vs){
  let lo = Math.min(...vs), hi = Math.max(...vs);
  if (hi === lo){const d = Math.abs(lo) * 0.05 || 1; lo -= d; hi += d;}
  const pad = 0.05 * (hi - lo); return [lo - pad, hi + pad];
}
function plot(ep, pair){
  const svg = $("ep"); svg.textContent = "";
  if (!ep.length){$("ep-note").textContent = "no EP policies yet"; return;}
  const L = 62, R = 330, T = 10, B = 228;  // the plot area inside the 340x280 chart
  const pts = ep.concat(pair || []);
  const [x0, x1] = range(pts.map(p => p[0])), [y0, y1] = range(pts.map(p => p[1]));
  const sx = v => L + (R - L) * (v - x0) / (x1 - x0);
  const sy = v => B - (B - T) * (v - y0) / (y1 - y0);
  el(svg, "line", {x1: L, y1: B, x2: R, y2: B, stroke: "#333"});  // x axis
  el(svg, "line", {x1: L, y1: B, x2: L, y2: T, stroke: "#333"});  // y axis
  for (const f of [0, 0.5, 1]){
    const xv = x0 + f * (x1 - x0), yv = y0 + f * (y1 - y0);
    el(svg, "line", {x1: sx(xv), y1: B, x2: sx(xv), y2: B + 4, stroke: "#333"});
    el(svg, "text", {x: sx(xv), y: B + 16, "text-anchor": f ? (f < 1 ? "middle" : "end") : "start",
      class: "tick-x"}, tick(xv));
    el(svg, "line", {x1: L - 4, y1: sy(yv), x2: L, y2: sy(yv), stroke: "#333"});
    el(svg, "text", {x: L - 6, y: sy(yv) + 4, "text-anchor": "end", class: "tick-y"}, tick(yv));
  }
  const ax = axes();
  el(svg, "text", {id: "ep-xlabel", x: (L + R) / 2, y: 268, "text-anchor": "middle"}, ax[0]);
  el(svg, "text", {id: "ep-ylabel", x: 0, y: 0, "text-anchor": "middle",
    transform: "translate(12," + (T + B) / 2 + ") rotate(-90)"}, ax[1]);
  const dot = (p, r, c) => el(svg, "circle", {cx: sx(p[0]), cy: sy(p[1]), r: r, fill: c});
  ep.forEach(p => dot(p, 3, "#888"));
  if (pair){dot(pair[0], 7, "#1f77b4"); dot(pair[1], 7, "#ff7f0e");}
  $("ep-note").textContent = "grey: the EP's policies" + (pair ? "; blue = left, orange = right" : "") +
    (ax.length > 2 ? " (the first two of " + ax.length + " objectives)" : "");
}
function finished(s){  // the run is over: say so, and where the results are
  const d = s.done, box = $("done");
  $("title").textContent = "The run is over"; document.title = "PBMORL: the run is over";
  $("ep-title").textContent = "Final EP";
  box.hidden = false;
  const key = JSON.stringify(d || null); if (box.dataset.key === key) return; box.dataset.key = key;
  const p = (t) => {const e = document.createElement("p"); e.textContent = t; box.appendChild(e); return e;};
  const code = (e, t) => {const c = document.createElement("code"); c.textContent = t; e.appendChild(c);};
  box.textContent = "";
  const h = document.createElement("h2"); h.textContent = "The run is over: no more questions."; box.appendChild(h);
  if (!d){p("Training has ended and no more questions will be asked."); return;}
  p("Training has ended after " + d.answers + " answers; no more questions will be asked. " +
    "The EP has " + d.ep + " policies.");
  code(p("The result (the EP and every answer) was saved in "), d.result);
  code(p("The preferred policies (policy files and videos, listed below) are in "), d.final);
  p("You can close this page. \"Close session\" stops the server; running the same command " +
    "again shows this page again without training.");
}
function render(s){
  info = s.info;
  $("budget").textContent = s.info.n_queries; $("queries").textContent = s.queries_used;
  $("steps").textContent = s.env_steps; $("message").textContent = s.message || "";
  let phase = s.phase;
  if (phase === "catching_up") phase = "catching up: " + s.catching_up + " recorded answers (replaying the training)";
  if (phase === "question") phase = "question " + (s.question.index + 1);
  $("phase").textContent = phase; $("phase").dataset.phase = s.phase;
  const qn = s.phase === "question" ? s.question : null;
  ["left-better", "indifferent", "right-better"].forEach(id => $(id).disabled = !qn || sending);
  if (qn && (!shown || shown.index !== qn.index)){
    shown = qn; $("question").dataset.index = qn.index;
    for (const side of ["left", "right"]){
      $(side).dataset.f = JSON.stringify(qn[side].F);
      $(side + "-values").innerHTML = values(qn[side].F) + measured(qn[side].measures);
      setVideo($(side + "-video"), qn[side]);
    }
  }
  if (!qn) $("question").dataset.index = "";
  for (const id of ["left", "right", "buttons"])  // at the end: the EP and the final list
    $(id).style.display = s.phase === "finished" ? "none" : "";
  plot(s.ep, qn ? [qn.left.F, qn.right.F] : null);
  if (s.phase === "finished") finished(s);
  const top = $("top"); top.textContent = "";
  if (s.top.length){
    const h = top.insertRow(); h.innerHTML = "<th>rank</th><th>objectives</th><th>utility mean</th><th>sd</th>";
    s.top.forEach((t, i) => {const r = top.insertRow(); r.insertCell().textContent = i + 1;
      r.insertCell().innerHTML = values(t.F); r.insertCell().textContent = fmt(t.mean);
      r.insertCell().textContent = fmt(Math.sqrt(Math.max(t.var, 0)));});
  } else top.innerHTML = "<tr><td>no preference model yet</td></tr>";
  if (s.final && !$("final").dataset.done){
    const f = $("final"); f.dataset.done = "1";
    f.innerHTML = "<h2>Preferred policies</h2>";
    s.final.forEach((p, i) => {const d = document.createElement("div"); d.className = "card final-policy";
      d.innerHTML = "<h3>#" + (i + 1) + "</h3><div class='video'></div><div>" + values(p.F) + "</div>";
      setVideo(d.querySelector(".video"), p);
      const a = document.createElement("a"); a.href = q("/files/" + p.policy); a.textContent = "download policy (.npz)";
      a.setAttribute("download", ""); d.appendChild(a); f.appendChild(d);});
  }
}
async function poll(){
  try {const r = await fetch(q("/api/state"), {cache: "no-store"});
    if (r.ok) render(await r.json()); else $("message").textContent = "server: " + r.status;}
  catch (e) {$("message").textContent = "server unreachable (restart it to resume)";}
  setTimeout(poll, 400);
}
async function answer(a){
  if (!shown || sending) return;
  sending = true; const index = shown.index;
  ["left-better", "indifferent", "right-better"].forEach(id => $(id).disabled = true);
  try {const r = await fetch(q("/api/answer"), {method: "POST", headers: {"Content-Type": "application/json"},
      body: JSON.stringify({query: index, answer: a})});
    const body = await r.json(); $("message").textContent = body.error || ("recorded: " + body.recorded);}
  catch (e) {$("message").textContent = "the answer was not sent (server unreachable); answer again";}
  finally {sending = false;}
}
$("left-better").onclick = () => answer("left");
$("right-better").onclick = () => answer("right");
$("indifferent").onclick = () => answer("indifferent");
$("close").onclick = async () => {await fetch(q("/api/stop"), {method: "POST", body: ""});};
poll();
</script></body></html>
"""  # noqa: E501
