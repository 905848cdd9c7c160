"""The studio's web layer: a Starlette app serving the page (static files
shipped in the package) and a small JSON API over :mod:`ehalab.studio.api`.

Security (the server runs on localhost, where every web page the browser
opens could reach it):

- the ``Host`` header must name this server (DNS rebinding), unless it was
  opened to a network with ``--host``;
- every POST must carry the page's per-server token (``X-Studio-Token``, a
  custom header no cross-site form can send without a CORS preflight, which
  is never granted), an ``Origin`` equal to its own host when the browser sends
  one, and ``Content-Type: application/json``;
- bodies are capped (:class:`~ehalab.studio.api.Limits`), every value goes
  through the scenario schema, run length and concurrent runs are bounded,
  and every error is a one-line JSON message, never a traceback.
"""

from __future__ import annotations

import asyncio
import concurrent.futures as cf
import hmac
import json
import multiprocessing
import secrets
import threading
import time
from contextlib import asynccontextmanager
from importlib import resources
from typing import Any
from urllib.parse import urlsplit

from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import HTMLResponse, JSONResponse, Response
from starlette.routing import Mount, Route
from starlette.staticfiles import StaticFiles

from . import api

__all__ = ["create_app", "Studio"]

_LOOPBACK = ("127.0.0.1", "localhost", "::1", "[::1]")


class Studio:
    """The server's state: scenarios, limits, the token, the run slots, the
    latest request number per page (superseded requests are dropped) and the
    worker pool of the robustness view.

    Parameters
    ----------
    scenario : str, optional
        The scenario the page opens with.
    limits : api.Limits, optional
        Request bounds (default :class:`api.Limits`).
    allowed_hosts : tuple of str
        Host headers accepted (loopback by default; ``*`` any).
    workers : int, optional
        Processes of the robustness view's pool.
    """

    def __init__(self, scenario: str | None = None, limits: api.Limits | None = None,
                 allowed_hosts: tuple[str, ...] = _LOOPBACK, workers: int | None = None):
        self.catalogue = api.Catalogue(scenario)
        self.limits = limits or api.Limits()
        self.token = secrets.token_urlsafe(24)
        self.allowed_hosts = allowed_hosts
        self.slots = threading.BoundedSemaphore(self.limits.max_concurrent)
        self.latest: dict[str, int] = {}
        self._lock = threading.Lock()
        self.workers = workers
        self._pool: cf.Executor | None = None
        self.active = 0  #: requests at work now
        self.peak = 0    #: most at work at once (tests, benchmarks)

    def pool(self) -> cf.Executor:
        """The robustness view's process pool (started at the first use, kept)."""
        with self._lock:
            if self._pool is None:
                from ..studies import cpu_count

                n = self.workers or cpu_count()
                self._pool = cf.ProcessPoolExecutor(max_workers=n,
                                                    mp_context=multiprocessing.get_context("spawn"))
            return self._pool

    def close(self) -> None:
        """Stop the worker pool."""
        with self._lock:
            if self._pool is not None:
                self._pool.shutdown(wait=True, cancel_futures=True)
                self._pool = None

    def note(self, req: api.Request) -> None:
        """Remember the newest request number of a page.

        Parameters
        ----------
        req : api.Request
            The request.
        """
        if req.client:
            with self._lock:
                self.latest[req.client] = max(self.latest.get(req.client, -1), req.seq)

    def superseded(self, req: api.Request) -> bool:
        """Whether a newer request of the same page arrived meanwhile.

        Parameters
        ----------
        req : api.Request
            The request.
        """
        with self._lock:
            return bool(req.client) and self.latest.get(req.client, -1) > req.seq


def _error(msg: str, status: int = 400, key: str | None = None) -> JSONResponse:
    return JSONResponse({"error": msg, "key": key}, status_code=status)


def _host_ok(st: Studio, host: str) -> bool:
    if "*" in st.allowed_hosts:
        return True
    name = urlsplit(f"//{host}").hostname or ""
    return name in st.allowed_hosts or f"[{name}]" in st.allowed_hosts


def _check(st: Studio, request: Request) -> JSONResponse | None:
    """The Host / Origin / token / content-type checks (None when all pass)."""
    host = request.headers.get("host", "")
    if not _host_ok(st, host):
        return _error(f"host {host!r} is not this studio's (DNS rebinding?)", 403)
    if request.method != "POST":
        return None
    origin = request.headers.get("origin")
    if origin is not None and urlsplit(origin).netloc != host:
        return _error(f"origin {origin!r} is not this studio ({host}): cross-site requests "
                      "are refused", 403)
    if not hmac.compare_digest(request.headers.get("x-studio-token", ""), st.token):
        return _error("missing or wrong X-Studio-Token (reload the page)", 403)
    if request.headers.get("content-type", "").split(";")[0].strip() != "application/json":
        return _error("Content-Type must be application/json", 415)
    return None


async def _body(st: Studio, request: Request) -> Any:
    cl = request.headers.get("content-length")
    if cl is not None and (not cl.isdigit() or int(cl) > st.limits.max_body):
        raise api.StudioError(f"request body of {cl} bytes is above the limit "
                              f"{st.limits.max_body}", 413)
    data = bytearray()
    async for chunk in request.stream():
        data += chunk
        if len(data) > st.limits.max_body:
            raise api.StudioError(f"request body above the limit {st.limits.max_body} bytes", 413)
    try:
        return json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise api.StudioError(f"the request body is not JSON ({exc})") from None


def _serve(st: Studio, work, body: Any, robust: bool):
    """In a worker thread: validate ``body``, then ``work(st, request)`` within one of
    the run slots (waiting at most 2 s for one); a request superseded by a newer one
    of the same page is dropped."""
    req = api.parse_request(body, st.catalogue, st.limits, robust)
    st.note(req)
    if st.superseded(req):
        return {"seq": req.seq, "superseded": True}
    if not st.slots.acquire(timeout=2.0):
        raise api.StudioError(f"busy: {st.limits.max_concurrent} runs in progress already (the "
                              "limit of concurrent runs); try again", 429)
    with st._lock:
        st.active += 1
        st.peak = max(st.peak, st.active)
    try:
        if st.superseded(req):
            return {"seq": req.seq, "superseded": True}
        return work(st, req)
    finally:
        with st._lock:
            st.active -= 1
        st.slots.release()


def _endpoint(work, robust: bool = False):
    """A POST route: checks, then (in a thread) parse and ``work(studio, request)``,
    then turn what it returns (dict, or (bytes, media type, file name)) into a
    response; every failure is one JSON line."""

    async def handler(request: Request) -> Response:
        st: Studio = request.app.state.studio
        bad = _check(st, request)
        if bad is not None:
            return bad
        t0 = time.perf_counter()
        try:
            out = await asyncio.to_thread(_serve, st, work, await _body(st, request), robust)
        except api.StudioError as exc:
            return _error(str(exc), exc.status, exc.key)
        except Exception as exc:  # never a traceback in the page
            return _error(f"internal error: {type(exc).__name__}: {exc}", 500)
        if isinstance(out, dict):
            out["server_ms"] = 1e3 * (time.perf_counter() - t0)
            return JSONResponse(out)
        data, media, name = out
        return Response(data, media_type=media,
                        headers={"Content-Disposition": f'attachment; filename="{name}"'})

    return handler


def _stem(req: api.Request) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in req.scenario.name) \
        + f"-{req.controllers[0]}"


_EXPORTS = {
    "toml": lambda st, r: (api.scenario_toml(r).encode(), "application/toml", f"{_stem(r)}.toml"),
    "csv": lambda st, r: (api.run_file(r, "csv"), "text/csv", f"{_stem(r)}.csv"),
    "parquet": lambda st, r: (api.run_file(r, "parquet"), "application/vnd.apache.parquet",
                              f"{_stem(r)}.parquet"),
    "png": lambda st, r: (api.figure_file(r, "png", st.pool()), "image/png", f"{_stem(r)}.png"),
    "svg": lambda st, r: (api.figure_file(r, "svg", st.pool()), "image/svg+xml",
                          f"{_stem(r)}.svg"),
    "energy": lambda st, r: (api.energy_file(r), "image/png", f"{_stem(r)}-energy.png"),
}


def _static(name: str) -> bytes:
    return (resources.files("ehalab.studio") / "static" / name).read_bytes()


async def _index(request: Request) -> Response:
    st: Studio = request.app.state.studio
    bad = _check(st, request)
    if bad is not None:
        return bad
    html = _static("index.html").decode().replace("{{TOKEN}}", st.token)
    return HTMLResponse(html, headers={"Cache-Control": "no-store",
                                       "Content-Security-Policy": "default-src 'self'; "
                                       "img-src 'self' data: blob:; style-src 'self' 'unsafe-inline'",
                                       "X-Frame-Options": "DENY"})


async def _meta(request: Request) -> Response:
    st: Studio = request.app.state.studio
    bad = _check(st, request)
    if bad is not None:
        return bad
    from ..paper.plots import COLORS

    return JSONResponse({"controllers": api.form_schema()["controllers"],
                         "scenarios": st.catalogue.labels(), "circuits": st.catalogue.circuits(),
                         "first": st.catalogue.first, "colors": COLORS,
                         "metric_units": api.metric_units(),
                         "limits": st.limits.__dict__})


async def _scenario(request: Request) -> Response:
    st: Studio = request.app.state.studio
    bad = _check(st, request)
    if bad is not None:
        return bad
    q = request.query_params
    body = {"scenario": q.get("name", st.catalogue.first)}
    if "circuit" in q:  # the scenario on another circuit
        body["set"] = {"circuit": q["circuit"]}
    try:
        sc = api.parse_request(body, st.catalogue, st.limits).scenario
    except api.StudioError as exc:
        return _error(str(exc), exc.status, exc.key)
    keys = api.form_schema(sc)["keys"]
    return JSONResponse({**api.scenario_state(sc), "dists": api.default_dists(sc),
                         "keys": keys, **api.page_view(sc, keys)})


def create_app(studio: Studio) -> Starlette:
    """The Starlette application serving ``studio``.

    Parameters
    ----------
    studio : Studio
        The server's state.
    """

    @asynccontextmanager
    async def lifespan(app):
        yield
        studio.close()

    routes = [
        Route("/", _index),
        Route("/api/meta", _meta),
        Route("/api/scenario", _scenario),
        Route("/api/run", _endpoint(lambda st, r: api.run_payload(r)), methods=["POST"]),
        Route("/api/robustness", _endpoint(lambda st, r: api.robustness_payload(r, st.pool()),
                                           robust=True), methods=["POST"]),
        *[Route(f"/api/export/{fmt}", _endpoint(fn), methods=["POST"])
          for fmt, fn in _EXPORTS.items()],
        Mount("/static", StaticFiles(packages=[("ehalab.studio", "static")])),
    ]
    app = Starlette(routes=routes, lifespan=lifespan)
    app.state.studio = studio
    return app
