"""The page: plain HTML + JS, no external assets. It polls ``/api/state`` and posts answers.

Element ids a scripted person (the browser test) relies on: ``#phase``, ``#question`` (with
``data-index``), ``#left`` / ``#right`` (with ``data-f``: the exact objective vector as JSON),
the buttons ``#left-better``, ``#indifferent``, ``#right-better``, ``#final`` and ``#close``.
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
</style></head><body>
<h1>Which policy do you prefer?</h1>
<div id="status"><span id="phase">loading…</span> · queries <span id="queries">0</span> of
<span id="budget">?</span> · env steps <span id="steps">0</span> · <span id="message"></span></div>
<div id="question" data-index="">
 <div class="cards">
  <div class="card" id="left" data-f=""><h2>Left</h2><div class="video" id="left-video"></div>
   <div id="left-values"></div></div>
  <div class="card" id="right" data-f=""><h2>Right</h2><div class="video" id="right-video"></div>
   <div id="right-values"></div></div>
  <div class="card"><h2>Current EP</h2><svg id="ep" width="300" height="240"></svg>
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
function plot(ep, pair){
  const svg = $("ep"); svg.textContent = "";
  if (!ep.length) return;
  const pts = ep.concat(pair || []);
  const xs = pts.map(p => p[0]), ys = pts.map(p => p[1]);
  const x0 = Math.min(...xs), x1 = Math.max(...xs), y0 = Math.min(...ys), y1 = Math.max(...ys);
  const sx = v => 20 + 260 * (x1 > x0 ? (v - x0) / (x1 - x0) : .5);
  const sy = v => 220 - 200 * (y1 > y0 ? (v - y0) / (y1 - y0) : .5);
  const dot = (p, r, c) => {const e = document.createElementNS("http://www.w3.org/2000/svg", "circle");
    e.setAttribute("cx", sx(p[0])); e.setAttribute("cy", sy(p[1])); e.setAttribute("r", r);
    e.setAttribute("fill", c); svg.appendChild(e);};
  ep.forEach(p => dot(p, 3, "#888"));
  if (pair){dot(pair[0], 7, "#1f77b4"); dot(pair[1], 7, "#ff7f0e");}
  const names = (info && info.objectives) || ["f1", "f2"];
  $("ep-note").textContent = "x: " + names[0] + " " + fmt(x0) + " to " + fmt(x1) + ", y: " +
    names[1] + " " + fmt(y0) + " to " + fmt(y1) +
    (names.length > 2 ? " (first two of " + names.length + " objectives)" : "") +
    "; blue = left, orange = right";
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
