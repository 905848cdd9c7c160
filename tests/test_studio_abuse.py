"""The studio under abuse (issue 23, items 7, 8, 15, 17 and the studio's 500s of
19): each test failed on main e13505e. Timing bounds here are hang bounds (a
run of ~5 s must stop within ~2 s of its cause), not speed claims."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time

import pytest

pytest.importorskip("starlette")
pytest.importorskip("uvicorn")
pytest.importorskip("httpx")

import httpx  # noqa: E402
from starlette.testclient import TestClient  # noqa: E402

from conftest import subprocess_env  # noqa: E402
from ehalab.studio import Limits, Studio, allowed_hosts, background, create_app  # noqa: E402

#: a run of 1.9e6 rk4 steps (within the default step budget): about 7 s on one core
LONG = {"sim.solver": "rk4", "sim.step": "1e-6 s", "sim.duration": "1.9 s"}


def _post(url, token, body, timeout=30.0):
    return httpx.post(f"{url}/api/run", json=body, headers={"X-Studio-Token": token},
                      timeout=timeout)


def _raw_post(port: int, token: str, body: dict) -> socket.socket:
    """A POST sent on a raw socket (the test closes it to play a client gone away)."""
    data = json.dumps(body).encode()
    s = socket.create_connection(("127.0.0.1", port))
    s.sendall(b"POST /api/run HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
              + f"X-Studio-Token: {token}\r\nContent-Length: {len(data)}\r\n\r\n".encode() + data)
    return s


def _wait(cond, timeout: float) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(0.05)
    return cond()


# ---------------------------------------------------------------------------
# 7. a run's cost and wall-clock time are bounded; a client gone stops its run
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("extra, key", [
    ({"sim.solver": "rk4", "sim.step": "1e-9 s", "sim.max_steps": 10**12}, "sim.max_steps"),
    ({"sim.solver": "rk4", "sim.step": "1e-9 s"}, "sim.step"),
])
def test_costly_run_refused_before_it_starts(extra, key):
    with background() as (st, url):
        t0 = time.monotonic()
        r = _post(url, st.token, {"scenario": "case3-sine", "set": extra}, timeout=10)
        assert r.status_code == 400 and r.json()["key"] == key, r.text
        assert "limit" in r.json()["error"] and time.monotonic() - t0 < 5


def test_wall_clock_limit_stops_a_run():
    with background(limits=Limits(max_seconds=1.0)) as (st, url):
        t0 = time.monotonic()
        r = _post(url, st.token, {"scenario": "case3-sine", "set": LONG})
        assert r.status_code == 422 and "1 s of wall time" in r.json()["error"], r.text
        assert time.monotonic() - t0 < 5  # the run alone takes ~7 s
        assert _wait(lambda: st.active == 0, 2)


def test_run_of_a_client_gone_is_stopped():
    with background() as (st, url):
        port = int(url.rsplit(":", 1)[1])
        s = _raw_post(port, st.token, {"scenario": "case3-sine", "set": LONG})
        assert _wait(lambda: st.active == 1, 5)
        s.close()
        t0 = time.monotonic()
        assert _wait(lambda: st.active == 0, 4), "the run went on without its client"
        assert time.monotonic() - t0 < 4  # the run alone had ~6 s to go


_SERVE = """
import sys
from ehalab.studio import serve
serve("case3-sine", port=0, open_browser=False)
"""


def _children(pid: int) -> list[int]:
    try:
        with open(f"/proc/{pid}/task/{pid}/children") as f:
            return [int(x) for x in f.read().split()]
    except OSError:
        return []


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_first_signal_stops_the_server_with_a_run_in_flight(sig):
    p = subprocess.Popen([sys.executable, "-c", _SERVE], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, env=subprocess_env())
    try:
        line = p.stdout.readline()
        url = line.split()[2].rstrip("/")
        html = httpx.get(url + "/", timeout=10).text
        token = html.split('name="studio-token" content="')[1].split('"')[0]
        port = int(url.rsplit(":", 1)[1])
        s = _raw_post(port, token, {"scenario": "case3-sine", "set": LONG})
        time.sleep(1.0)  # the run is under way
        t0 = time.monotonic()
        p.send_signal(sig)
        p.wait(timeout=10)
        took = time.monotonic() - t0
        print(f"stopped {took:.2f} s after the signal")
        assert took < 4  # the run alone had ~6 s to go
        s.close()
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()


# ---------------------------------------------------------------------------
# 8. slow clients cannot starve it
# ---------------------------------------------------------------------------
def test_slow_clients_are_dropped_and_others_served():
    lim = Limits(header_timeout=1.0, max_connections=32)
    with background(limits=lim) as (st, url):
        port = int(url.rsplit(":", 1)[1])
        assert httpx.get(url + "/api/meta", timeout=60).status_code == 200  # warm caches
        slow = []
        for _ in range(70):
            try:
                c = socket.create_connection(("127.0.0.1", port), timeout=5)
                c.sendall(b"POST /api/run HTTP/1.1\r\nHost: 127.0.0.1\r\n")
                slow.append(c)
            except OSError:
                pass
        stop = threading.Event()

        def trickle():  # one more header line every 0.3 s, never the end of the headers
            while not stop.is_set():
                for c in slow:
                    try:
                        c.sendall(b"X-Slow: 1\r\n")
                    except OSError:
                        pass
                time.sleep(0.3)

        th = threading.Thread(target=trickle, daemon=True)
        th.start()
        try:
            time.sleep(1.5)  # past the header timeout
            r = httpx.get(url + "/api/meta", timeout=15)
            assert r.status_code == 200
            closed = 0
            for c in slow:
                c.settimeout(0.5)
                try:
                    closed += c.recv(1) == b""
                except OSError:
                    closed += 1
            assert closed == len(slow)
        finally:
            stop.set()
            th.join()
            for c in slow:
                c.close()


def test_slow_body_times_out():
    with background(limits=Limits(body_timeout=1.0)) as (st, url):
        port = int(url.rsplit(":", 1)[1])
        c = socket.create_connection(("127.0.0.1", port), timeout=10)
        c.sendall(b"POST /api/run HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json"
                  + f"\r\nX-Studio-Token: {st.token}\r\nContent-Length: 100\r\n\r\n{{".encode())
        t0 = time.monotonic()
        reply = b""
        while b"took longer" not in reply:  # the status line and the body may come apart
            chunk = c.recv(4096)
            if not chunk:
                break
            reply += chunk
        reply = reply.decode()
        assert " 408 " in reply.split("\r\n")[0] and "took longer than 1 s" in reply
        assert time.monotonic() - t0 < 10  # a hang bound on a loaded machine
        c.close()


# ---------------------------------------------------------------------------
# 15. the Host check holds for any --host
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("host", ["127.0.0.2", "0.0.0.0", "192.0.2.7"])
def test_host_allow_list_for_any_bind_address(host):
    names = allowed_hosts(host)
    assert "*" not in names and "127.0.0.1" in names and "localhost" in names
    if host != "0.0.0.0":
        assert host in names
    app = create_app(Studio(allowed_hosts=names))
    with TestClient(app) as c:
        assert c.get("/api/meta", headers={"Host": "rebind.attacker.example"}).status_code == 403
        assert c.get("/api/meta", headers={"Host": "127.0.0.1:8765"}).status_code == 200
        if host != "0.0.0.0":
            assert c.get("/api/meta", headers={"Host": f"{host}:8765"}).status_code == 200


def test_loopback_bind_is_not_reported_as_open_to_the_network(monkeypatch, capsys):
    import ehalab.studio as studio_mod

    monkeypatch.setattr(studio_mod, "_bind", lambda h, p: socket.socket())
    monkeypatch.setattr(studio_mod.uvicorn.Server, "run", lambda self, sockets=None: None)
    studio_mod.serve(host="127.0.0.2", port=0, open_browser=False)
    assert "WARNING" not in capsys.readouterr().err


# ---------------------------------------------------------------------------
# 17. the robustness pool heals when a worker dies
# ---------------------------------------------------------------------------
ROBUST = {"scenario": "case1-step-100kg", "set": {"sim.duration": "0.2 s"},
          "dists": ["plant.load.mass=uniform(90kg,110kg)"], "runs": 4}


def test_pool_heals_after_a_worker_dies():
    with background(workers=1) as (st, url):
        h = {"X-Studio-Token": st.token}
        r = httpx.post(f"{url}/api/robustness", json=ROBUST, headers=h, timeout=60)
        assert r.status_code == 200, r.text
        for pid in list(st.pool()._processes):
            os.kill(pid, signal.SIGKILL)
        time.sleep(0.5)
        codes = [httpx.post(f"{url}/api/robustness", json=ROBUST, headers=h,
                            timeout=60).status_code for _ in range(3)]
        assert 500 not in codes and codes[-1] == 200, codes


def test_pool_workers_die_with_the_server():
    code = ("import time\nfrom ehalab.studio import Studio\nst = Studio(workers=1)\n"
            "st.pool().submit(int, 1).result()\nprint('ready', flush=True)\ntime.sleep(60)\n")
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True,
                         env=subprocess_env())
    try:
        assert p.stdout.readline().strip() == "ready"
        kids = _children(p.pid)
        workers = [k for k in kids if b"spawn_main" in _cmdline(k) and
                   b"resource_tracker" not in _cmdline(k)]
        assert workers, kids
        p.kill()
        p.wait()
        assert _wait(lambda: not any(_alive(k) for k in workers), 5), "orphaned workers"
    finally:
        if p.poll() is None:
            p.kill()


def _cmdline(pid: int) -> bytes:
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            return f.read()
    except OSError:
        return b""


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(") ")[1][0] != "Z"
    except OSError:
        return False


# ---------------------------------------------------------------------------
# 19. deeply nested JSON and huge integers are 400s, not 500s
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("body", [
    b"[" * 100_000 + b"]" * 100_000,
    b'{"scenario": "case3-sine", "seq": ' + b"9" * 5000 + b"}",
    b'{"set": {"plant.load.mass": ' + b"9" * 5000 + b"}}",
    b'{"set": {"plant.load.mass": 1' + b"0" * 400 + b"}}",
    b'{"seq": ' + b"[" * 40 + b"]" * 40 + b"}",
])
def test_hostile_json_is_a_400(body):
    st = Studio(limits=Limits(max_body=1 << 20))
    with TestClient(create_app(st), base_url="http://127.0.0.1") as c:
        r = c.post("/api/run", content=body, headers={"X-Studio-Token": st.token,
                                                      "Content-Type": "application/json"})
        assert r.status_code == 400, (r.status_code, r.text[:300])
        assert "error" in r.json()


def test_wall_clock_limit_stops_a_robustness_study():
    body = {**ROBUST, "set": {"sim.duration": "2 s"}, "runs": 200}
    with background(limits=Limits(max_seconds=1.0), workers=1) as (st, url):
        t0 = time.monotonic()
        r = httpx.post(f"{url}/api/robustness", json=body, headers={"X-Studio-Token": st.token},
                       timeout=60)
        assert r.status_code == 422 and "wall time" in r.json()["error"], r.text
        assert time.monotonic() - t0 < 8  # the pool's start-up, then at most one batch
