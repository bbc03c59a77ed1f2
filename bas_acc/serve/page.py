"""The web page at ``/``: the token's jobs, their status and progress, a run's results.

One HTML page with a little JavaScript that reads the same JSON routes as any
client. The token is entered once (the form, or ``/?token=`` for scripts) and
kept in an HttpOnly, SameSite=Strict cookie; ``/logout`` forgets it. ``/#run=ID``
opens a run's summary, verdict and plot.
"""

from __future__ import annotations

__all__ = ["COOKIE", "LOGIN_PAGE", "JOBS_PAGE"]

COOKIE = "bas_acc_token"

_STYLE = """
body { font-family: system-ui, sans-serif; margin: 2em; max-width: 70em; color: #222; }
table { border-collapse: collapse; width: 100%; margin-bottom: 1.5em; }
th, td { text-align: left; padding: 0.3em 0.6em; border-bottom: 1px solid #ddd; }
.bar { width: 8em; height: 0.8em; background: #eee; display: inline-block; }
.bar > span { display: block; height: 100%; background: #3a7; }
.failed, .cancelled { color: #b33; } .done { color: #272; }
pre { background: #f6f6f6; padding: 0.8em; overflow: auto; max-height: 20em; }
img { max-width: 100%; }
"""

LOGIN_PAGE = f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>bas_acc: sign in</title>
<style>{_STYLE}</style></head><body>
<h1>bas_acc</h1>
<p>Enter your API token (<code>bas-acc token create --name YOU</code> on the server).</p>
<form method="post" action="/login">
<input id="token" name="token" type="password" size="50" autocomplete="off" autofocus>
<button id="sign-in" type="submit">Sign in</button></form>
__MESSAGE__
</body></html>
"""

JOBS_PAGE = f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>bas_acc: jobs</title>
<style>{_STYLE}</style></head><body>
<h1>bas_acc jobs</h1>
<p><a href="/docs">API</a> · <a href="/logout">sign out</a></p>
<h2>Runs</h2>
<table id="runs"><thead><tr><th>id</th><th>status</th><th>progress</th><th>submitted</th>
<th>results</th></tr></thead><tbody></tbody></table>
<h2>Batches</h2>
<table id="batches"><thead><tr><th>id</th><th>status</th><th>progress</th><th>runs</th>
<th>table</th></tr></thead><tbody></tbody></table>
<div id="detail"></div>
<script>
"use strict";
const esc = (s) => String(s ?? "").replace(/[&<>"']/g,
  (c) => ({{"&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;"}})[c]);
const bar = (p) => `<span class="bar"><span style="width:${{(100 * p).toFixed(0)}}%">` +
  `</span></span> ${{(100 * p).toFixed(0)}}%`;
const status = (j) => `<span class="${{esc(j.status)}}">${{esc(j.status)}}</span>` +
  (j.reason ? ` <small>${{esc(j.reason)}}</small>` : "");
async function getJSON(path) {{
  const r = await fetch(path, {{credentials: "same-origin"}});
  if (r.status === 401) {{ location.href = "/"; throw new Error("signed out"); }}
  return r.json();
}}
async function showRun(id) {{
  const [s, c] = await Promise.all([getJSON(`/runs/${{id}}/summary`),
                                    getJSON(`/runs/${{id}}/check`)]);
  const keys = ["duration_s", "end_reason", "min_h_m", "min_time_headway_s", "collisions",
                "max_abs_accel_g", "min_ttc_s"];
  document.getElementById("detail").innerHTML =
    `<h2>Run ${{esc(id)}}</h2><p id="verdict">verdict: <b>${{esc(c.verdict)}}</b> ` +
    `${{esc(c.unjudgeable_reasons.join("; "))}}</p>` +
    `<table id="summary">${{keys.map((k) => `<tr><th>${{k}}</th>` +
    `<td>${{esc(JSON.stringify(s[k]))}}</td></tr>`).join("")}}<tr><th>violations</th>` +
    `<td>${{esc(JSON.stringify(s.violations))}}</td></tr></table>` +
    `<p><a href="/runs/${{id}}/log">log (MCAP)</a> · ` +
    `<a href="/runs/${{id}}/check?junit=1">JUnit</a> · <a href="/runs/${{id}}/summary">summary` +
    ` (JSON)</a></p><img id="plot" alt="plot of run ${{esc(id)}}" ` +
    `onload="this.dataset.width = this.naturalWidth" src="/runs/${{id}}/plot">`;
}}
async function refresh() {{
  const [runs, batches] = await Promise.all([getJSON("/runs"), getJSON("/batches")]);
  document.querySelector("#runs tbody").innerHTML = runs.runs.slice().reverse().map((j) =>
    `<tr data-id="${{esc(j.id)}}"><td>${{esc(j.id)}}</td><td>${{status(j)}}</td>` +
    `<td>${{bar(j.progress)}}</td><td>${{esc(j.created_at)}}</td><td>` +
    (j.status === "done" ? `<a href="#" onclick="showRun('${{esc(j.id)}}'); return false">` +
     `summary, plot, verdict</a> · <a href="/runs/${{esc(j.id)}}/log">log</a>` : "") +
    `</td></tr>`).join("");
  document.querySelector("#batches tbody").innerHTML = batches.batches.slice().reverse()
    .map((j) => `<tr data-id="${{esc(j.id)}}"><td>${{esc(j.id)}}</td><td>${{status(j)}}</td>` +
    `<td>${{bar(j.progress)}}</td><td>${{esc(j.counts ? JSON.stringify(j.counts) : "")}}</td><td>` +
    (j.status === "done" ? `<a href="/batches/${{esc(j.id)}}/table?format=csv">csv</a> · ` +
     `<a href="/batches/${{esc(j.id)}}/table?format=parquet">parquet</a>` : "") +
    `</td></tr>`).join("");
}}
refresh();
setInterval(refresh, 2000);
const linked = location.hash.match(/^#run=([0-9a-f]{{16}})$/);  // /#run=ID opens a run
if (linked) showRun(linked[1]);
</script></body></html>
"""
