"""The live view: a small HTTP server (stdlib ``http.server``) next to the gRPC one.

``GET /`` is a page with every session: its arms, beams and fruits in the x-z view (fruits
coloured by status), the Gantt chart of the stages so far, and picked/remaining counts. The
page refreshes its SVG every second from ``GET /fragment``; ``GET /api/sessions`` gives the
same as JSON, ``GET /api/timings`` the per-stage timestamps of every Next
(:data:`~harvestplan.service.server.MARKS`), ``GET /api/server`` the warm-up and the events queued now. With a token, every URL needs ``?token=...``. Drawn on the server (plain SVG),
so the page needs no script library and shows the same in any browser.

"Every session" is every session the server holds: each open one, and the latest
``Limits.max_sessions`` closed ones (``--max-sessions``). Older closed sessions are let go when
another one closes, so a server that runs for months keeps bounded memory; they, their marks
included, leave the page and all three JSON answers (their events stay in the journal). A
client that wants the marks of many short sessions reads ``/api/timings`` as they close (the load
benchmark reads it after every run).

With several workers (``serve --workers K``), worker 0's view also shows every other worker's
sessions: its ``/``, ``/fragment`` and ``/api/sessions`` add what the other workers' views
answer (``?local=1`` asks one view for its own sessions only); a worker that does not answer
within a second is shown as such, never waited for longer.
"""

from __future__ import annotations

import hmac
import html
import json
import os
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any
from urllib.error import URLError
from urllib.parse import parse_qs, quote, urlparse
from urllib.request import urlopen

import numpy as np

from harvestplan.service.server import MARKS, Hosted, PlannerService
from harvestplan.sim.state import invalid_status

STAGE_COLOURS = {"approach": "#4e79a7", "extend": "#76b7b2", "grasp": "#e15759", "retract": "#f28e2b",
                 "place": "#59a14f", "wait": "#bab0ac", "avoid": "#edc948"}
FRUIT_COLOURS = {"open": "#f28e2b", "in_flight": "#e15759", "picked": "#59a14f", "failed": "#b07aa1",
                 "invalid": "#9c9c9c"}
_PAGE = """<!doctype html><html><head><meta charset="utf-8"><title>harvestplan live view</title>
<style>body{{font-family:sans-serif;margin:1em}} .session{{border:1px solid #ccc;padding:.5em;margin:.5em 0}}
svg{{background:#fafafa;margin-right:1em;vertical-align:top}}</style></head><body><h1>harvestplan: live sessions</h1>
<div id="sessions">{body}</div>
<script>setInterval(async()=>{{try{{const r=await fetch('/fragment'+location.search);
if(r.ok)document.getElementById('sessions').innerHTML=await r.text();}}catch(e){{}}}},1000);</script>
</body></html>"""


def session_view(h: Hosted) -> dict[str, Any]:
    """A session's state for the view: fruits, arm positions now, Gantt segments so far, counts."""
    s = h.session
    sim = s.sim
    now = s.clock_s
    A = s.robot.num_arms
    st = sim.status
    fl = sim.in_flight
    fruits = []
    for i in range(sim.num_fruits):
        kind = ("in_flight" if fl[i] else "picked" if 1 <= st[i] <= A else "failed" if A < st[i] <= 2 * A
                else "invalid" if st[i] == invalid_status(s.robot.num_arms) else "open")
        fruits.append({"id": i, "x_m": float(sim.pos[i, 0]), "z_m": float(sim.pos[i, 2]), "status": kind})
    tr = sim.trace
    assert tr is not None  # a session's simulator records its trace (OnlineSession)
    arms = []
    for a in range(A):
        p = tr.ee_position(a, np.array([now]))[0]
        arms.append({"arm_id": a, "x_m": float(p[0]), "y_m": float(p[1]), "z_m": float(p[2])})
    segs = [{"arm_id": g.arm_id, "kind": g.kind, "start_s": g.start_s, "end_s": min(g.end_s, max(now, g.start_s)),
             "fruit_id": g.fruit_id} for g in tr.segments if g.start_s <= now]
    p50, p99 = _pcts(h.latencies_s[-1000:])
    handler = np.array(h.handler_s[-1000:]).reshape(-1, 2)
    (w50, w99), (c50, c99) = _pcts(handler[:, 0]), _pcts(handler[:, 1])
    return {"session_id": h.session_id, "planner": h.config["planner"], "last_seq": h.last_seq, "closed": h.closed,
            "now_s": now, "decision_ms_p50": p50, "decision_ms_p99": p99,
            "next_handler_ms_p50": w50, "next_handler_ms_p99": w99, "next_handler_cpu_ms_p50": c50,
            "next_handler_cpu_ms_p99": c99, "counts": s.counts(), "fruits": fruits, "arms": arms, "segments": segs}


def _pcts(values_s: list[float] | np.ndarray) -> tuple[float, float]:
    """p50 and p99 in milliseconds (0 when empty)."""
    a = np.asarray(values_s, dtype=np.float64) * 1e3
    return (float(np.percentile(a, 50)), float(np.percentile(a, 99))) if a.size else (0.0, 0.0)


def _xz_svg(v: dict[str, Any], bounds: np.ndarray, num_groups: int, arm_group: list[int]) -> str:
    (x0, x1), (z0, z1) = (bounds[0, 0] - 0.1, bounds[0, 1] + 0.1), (bounds[2, 0] - 0.1, bounds[2, 1] + 0.1)
    W, H = 300, 420

    def px(x: float) -> float:
        return (x - x0) / (x1 - x0) * W

    def pz(z: float) -> float:
        return H - (z - z0) / (z1 - z0) * H

    out = [f'<svg class="xz" width="{W}" height="{H}" viewBox="0 0 {W} {H}"><title>x-z view</title>']
    for f in v["fruits"]:
        out.append(f'<circle class="fruit {f["status"]}" data-fruit="{f["id"]}" cx="{px(f["x_m"]):.1f}" '
                   f'cy="{pz(f["z_m"]):.1f}" r="5" fill="{FRUIT_COLOURS[f["status"]]}"/>')
    for g in range(num_groups):
        zs = [a["z_m"] for a in v["arms"] if arm_group[a["arm_id"]] == g]
        out.append(f'<line class="beam" x1="0" x2="{W}" y1="{pz(zs[0]):.1f}" y2="{pz(zs[0]):.1f}" stroke="#555"/>')
    for a in v["arms"]:
        out.append(f'<rect class="arm" data-arm="{a["arm_id"]}" x="{px(a["x_m"]) - 7:.1f}" y="{pz(a["z_m"]) - 7:.1f}" '
                   f'width="14" height="14" fill="none" stroke="#000" stroke-width="2"/>'
                   f'<text x="{px(a["x_m"]) + 9:.1f}" y="{pz(a["z_m"]) - 9:.1f}" font-size="10">Arm-{a["arm_id"] + 1}</text>')
    out.append("</svg>")
    return "".join(out)


def _gantt_svg(v: dict[str, Any], num_arms: int) -> str:
    W, row = 520, 28
    span = max(1.0, v["now_s"], max((s["end_s"] for s in v["segments"]), default=0.0))
    out = [f'<svg class="gantt" width="{W + 60}" height="{row * num_arms + 20}"><title>Gantt chart</title>']
    for a in range(num_arms):
        out.append(f'<text x="0" y="{a * row + 18}" font-size="11">Arm-{a + 1}</text>')
    for s in v["segments"]:
        x = 60 + s["start_s"] / span * W
        w = max(0.5, (s["end_s"] - s["start_s"]) / span * W)
        out.append(f'<rect class="seg {s["kind"]}" x="{x:.1f}" y="{s["arm_id"] * row + 4}" width="{w:.1f}" '
                   f'height="{row - 8}" fill="{STAGE_COLOURS.get(s["kind"], "#999")}"/>')
    out.append(f'<text x="60" y="{row * num_arms + 16}" font-size="10">0 s .. {span:.1f} s</text></svg>')
    return "".join(out)


def render_sessions(service: PlannerService) -> str:
    """The HTML fragment of every session."""
    parts = []
    for h in list(service.hosted.values()):
        with h.lock:
            v = session_view(h)
            rb = h.session.robot
            bounds = rb.workspace_bounds()
        c = v["counts"]
        parts.append(
            f'<div class="session" id="session-{html.escape(v["session_id"])}" data-picked="{c["picked"]}" '
            f'data-remaining="{c["remaining"]}" data-fruits="{c["fruits"]}"><h2>{html.escape(v["session_id"])} '
            f'({html.escape(v["planner"])}{", closed" if v["closed"] else ""})</h2>'
            f'<p class="counts">t = {v["now_s"]:.1f} s: picked {c["picked"]} / {c["fruits"]}, remaining '
            f'{c["remaining"]}, failed attempts {c["failed_attempts"]}, events {v["last_seq"]}, decision '
            f'p50 {v["decision_ms_p50"]:.2f} ms / p99 {v["decision_ms_p99"]:.2f} ms</p>'
            + _xz_svg(v, bounds, rb.num_groups, [int(g) for g in rb.arm_group]) + _gantt_svg(v, rb.num_arms) + "</div>")
    return "".join(parts) or "<p>no sessions yet</p>"


def _from_peers(peers: list[str], path: str, token: str | None) -> list[tuple[str, str | None]]:
    """``(url, body or None when it did not answer)`` of ``path?local=1`` on every other worker's view."""
    out = []
    for base in peers:
        url = f"{base}{path}?local=1" + (f"&token={quote(token)}" if token else "")
        try:
            with urlopen(url, timeout=1.0) as r:  # noqa: S310 - our own workers' http:// views
                out.append((base, r.read().decode()))
        except (URLError, OSError):
            out.append((base, None))
    return out


def _fragment(service: PlannerService, peers: list[str], token: str | None) -> str:
    own = render_sessions(service)
    if not peers:
        return own
    parts = [f'<div class="worker" data-worker="0">{own}</div>']
    for k, (base, body) in enumerate(_from_peers(peers, "/fragment", token), start=1):
        parts.append(f'<div class="worker" data-worker="{k}">' + (body if body is not None else
                     f'<p class="down">worker {k} ({html.escape(base)}) does not answer</p>') + "</div>")
    return "".join(parts)


def _session_views(service: PlannerService, peers: list[str], token: str | None) -> list[dict[str, Any]]:
    views = []
    for h in list(service.hosted.values()):
        with h.lock:
            views.append(session_view(h))
    for _, body in _from_peers(peers, "/api/sessions", token):
        views.extend(json.loads(body) if body is not None else [])
    return views


def make_handler(service: PlannerService, token: str | None,
                 peers: list[str] | None = None) -> type[BaseHTTPRequestHandler]:
    """The request handler class bound to a service (``peers``: the other workers' view URLs, worker 0 only)."""
    all_peers = list(peers or [])

    class Handler(BaseHTTPRequestHandler):
        def log_message(self, format: str, *args: Any) -> None:  # noqa: A002 - the stdlib's name
            return

        def do_GET(self) -> None:  # noqa: N802 - the stdlib's name
            url = urlparse(self.path)
            query = parse_qs(url.query)
            given = query.get("token", [""])[0]
            if token and not hmac.compare_digest(given.encode(), token.encode()):
                return self._send(403, "text/plain", "forbidden: add ?token=...")
            peers = [] if query.get("local") else all_peers
            if url.path == "/":
                return self._send(200, "text/html", _PAGE.format(body=_fragment(service, peers, token)))
            if url.path == "/fragment":
                return self._send(200, "text/html", _fragment(service, peers, token))
            if url.path == "/api/sessions":
                return self._send(200, "application/json", json.dumps(_session_views(service, peers, token)))
            if url.path == "/api/timings":  # every session's Next marks (server.MARKS), for profiles
                marks = {h.session_id: {"fields": MARKS, "marks": list(h.next_marks)}
                         for h in list(service.hosted.values())}
                return self._send(200, "application/json", json.dumps(marks))
            if url.path == "/api/server":  # the warm-up (planner -> seconds; done) and the events queued now
                return self._send(200, "application/json", json.dumps(
                    {"warmed_s": service.warmed, "warm_done": service.warm_done.is_set(),
                     "queued_events": service.queued_events, "pid": os.getpid()}))
            return self._send(404, "text/plain", "not found")

        def _send(self, code: int, ctype: str, body: str) -> None:
            data = body.encode()
            self.send_response(code)
            self.send_header("Content-Type", f"{ctype}; charset=utf-8")
            self.send_header("Content-Length", str(len(data)))
            self.end_headers()
            self.wfile.write(data)

    return Handler


def start_view(service: PlannerService, host: str, port: int, token: str | None,
               peers: list[str] | None = None) -> ThreadingHTTPServer:
    """Serve the live view in a daemon thread; returns the server (``server_address`` has the port).

    Args:
        peers: The other workers' view URLs (``http://host:port``), shown on this one's page too.
    """
    httpd = ThreadingHTTPServer((host, port), make_handler(service, token, peers))
    httpd.daemon_threads = True
    threading.Thread(target=httpd.serve_forever, name="harvestplan-view", daemon=True).start()
    return httpd
