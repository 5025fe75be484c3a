"""The live view, loaded in a real headless browser (Debian's chromium)."""

from __future__ import annotations

import re
import shutil
import subprocess
import urllib.request

import numpy as np
import pytest

from harvestplan.online.robot import _Robot
from harvestplan.scene.generators import uniform_scene
from harvestplan.service.client import ServiceClient
from harvestplan.service.web import start_view

from .conftest import TOKEN

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def _dom(url: str) -> str:
    if CHROMIUM is None:
        pytest.skip("chromium not found (apt-get install -y chromium); .ci/run installs it")
    out = subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--virtual-time-budget=2500",
                          "--dump-dom", url], capture_output=True, text=True, timeout=90)
    assert out.returncode == 0, out.stderr[-2000:]
    return out.stdout


def test_live_view_shows_each_session(served, paper):
    """The page shows every session's fruits, arms, Gantt bars and counts, as the sessions hold them."""
    view = start_view(served.service, "127.0.0.1", 0, TOKEN)
    try:
        scene = uniform_scene(paper, 12, np.random.default_rng(9))
        c = ServiceClient(served.address, "viewed", token=TOKEN)
        c.create()
        rb = _Robot(c, paper, scene, 0.0)
        for _ in range(10):  # part of a run: some picked, some remaining
            g, t = rb.sim.deciding_group, rb.sim.now_s
            rb.events_until(t)
            rb.execute(g, c.next(g, t))
        rb.events_until(rb.sim.now_s)
        port = view.server_address[1]
        with pytest.raises(urllib.error.HTTPError):
            urllib.request.urlopen(f"http://127.0.0.1:{port}/")  # no token: forbidden
        html = _dom(f"http://127.0.0.1:{port}/?token={TOKEN}")
    finally:
        view.shutdown()
    counts = served.service.hosted["viewed"].session.counts()
    m = re.search(r'<div class="session" id="session-viewed" data-picked="(\d+)" data-remaining="(\d+)" '
                  r'data-fruits="(\d+)">(.*?)</div>', html, re.S)
    assert m, html[:2000]
    picked, remaining, fruits, body = int(m[1]), int(m[2]), int(m[3]), m[4]
    assert (picked, remaining, fruits) == (counts["picked"], counts["remaining"], 12) and 0 < picked < 12
    assert f"picked {picked} / 12, remaining {remaining}" in body
    assert len(re.findall(r'<circle class="fruit picked"', body)) == picked
    assert len(re.findall(r'<circle class="fruit ', body)) == 12
    assert len(re.findall(r'<rect class="arm"', body)) == paper.num_arms
    assert len(re.findall(r'<rect class="seg grasp"', body)) >= picked


def test_timings_mark_every_next_in_order(served, paper):
    """``/api/timings`` has one mark per Next of a session, its seq and stage times in order."""
    import json

    from harvestplan.online.robot import play
    from harvestplan.service.server import MARKS

    view = start_view(served.service, "127.0.0.1", 0, TOKEN)
    try:
        c = ServiceClient(served.address, "timed", token=TOKEN)
        c.create()
        run = play(c, paper, uniform_scene(paper, 8, np.random.default_rng(2)))
        url = f"http://127.0.0.1:{view.server_address[1]}/api/timings?token={TOKEN}"
        with urllib.request.urlopen(url, timeout=30) as r:  # noqa: S310 - loopback
            got = json.loads(r.read())["timed"]
    finally:
        view.shutdown()
    assert tuple(got["fields"]) == MARKS
    marks = np.array(got["marks"])
    assert len(marks) == len(run.assignments)
    assert np.all(np.diff(marks[:, 0]) > 0) and marks[-1, 0] <= c.seq
    assert np.all(np.diff(marks[:, 1:5], axis=1) >= 0) and np.all(marks[:, 5] >= 0)


def test_server_status_reports_the_warm_up(served):
    """``/api/server`` says the warm-up is over (none was asked for), with no event queued and this process's id."""
    import json
    import os

    view = start_view(served.service, "127.0.0.1", 0, TOKEN)
    try:
        url = f"http://127.0.0.1:{view.server_address[1]}/api/server?token={TOKEN}"
        with urllib.request.urlopen(url, timeout=30) as r:  # noqa: S310 - loopback
            got = json.loads(r.read())
    finally:
        view.shutdown()
    assert got == {"warmed_s": {}, "warm_done": True, "queued_events": 0, "pid": os.getpid()}


def test_closed_sessions_beyond_max_sessions_leave_the_view(tmp_path, paper, server_kind):
    """Open sessions and the latest ``max_sessions`` closed ones are in ``/api/timings``; older closed ones are let go."""
    import json

    from harvestplan.online.robot import play
    from harvestplan.service.server import Limits

    from .conftest import Served

    s = Served(tmp_path / "held.sqlite", limits=Limits(max_sessions=2), server=server_kind)
    view = start_view(s.service, "127.0.0.1", 0, TOKEN)
    try:
        for k in range(4):
            c = ServiceClient(s.address, f"done-{k}", token=TOKEN)
            c.create()
            play(c, paper, uniform_scene(paper, 3, np.random.default_rng(k)))
            c.close()
        still = ServiceClient(s.address, "open", token=TOKEN)
        still.create()
        still.next(0, 0.0)
        url = f"http://127.0.0.1:{view.server_address[1]}/api/timings?token={TOKEN}"
        with urllib.request.urlopen(url, timeout=30) as r:  # noqa: S310 - loopback
            held = json.loads(r.read())
    finally:
        view.shutdown()
        s.stop()
    assert sorted(held) == ["done-2", "done-3", "open"]
    assert len(held["open"]["marks"]) == 1 and all(held[k]["marks"] for k in ("done-2", "done-3"))
