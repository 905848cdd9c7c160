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
  through the scenario schema, run length, integration steps and concurrent
  runs are bounded, and every error is a one-line JSON message, never a
  traceback.

Under abuse (docs/reliability.md): each request's work has a wall-clock limit
(``Limits.max_seconds``) and stops when its client goes away or the server
shuts down (a cancellation check between chunks of the C loop and in a
study's result loop); a client must send its headers and its body within
``header_timeout`` / ``body_timeout`` seconds; at most ``max_connections`` are
open; the robustness pool is rebuilt when one of its workers dies, and its
workers die with the server.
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

__all__ = ["create_app", "Studio", "allowed_hosts", "guarded_server"]

_LOOPBACK = ("127.0.0.1", "localhost", "::1", "[::1]")


def allowed_hosts(host: str) -> tuple[str, ...]:
    """The ``Host`` names a studio bound to ``host`` accepts: loopback, the bound
    address, and for a wildcard address (``0.0.0.0``, ``::``) this machine's
    names and addresses. Never any name: a DNS-rebinding page names its own
    host, which is in no such list, whatever address the studio listens on.

    Parameters
    ----------
    host : str
        The address given to ``--host``.
    """
    import socket

    names = list(_LOOPBACK)
    bare = host.strip("[]")
    names += [bare, f"[{bare}]"] if ":" in bare else [bare]
    if bare in ("0.0.0.0", "::", ""):
        fqdn, node = socket.getfqdn(), socket.gethostname()
        names += [fqdn, node]
        try:
            names += sorted({ai[4][0] for ai in socket.getaddrinfo(node, None)})
        except OSError:  # pragma: no cover - no resolver
            pass
    return tuple(dict.fromkeys(n.lower() for n in names if n and n not in ("0.0.0.0", "::")))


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
        #: set when the server shuts down: every request's work stops at its next check
        self.closing = threading.Event()

    def pool(self) -> cf.Executor:
        """The robustness view's process pool (started at the first use, kept; a
        pool one of whose workers died is replaced by a new one)."""
        with self._lock:
            if self._pool is not None and getattr(self._pool, "_broken", False):
                self._pool.shutdown(wait=False, cancel_futures=True)
                self._pool = None
            if self._pool is None:
                import os

                from ..studies import cpu_count, quiet_worker

                n = self.workers or cpu_count()
                # workers ignore Ctrl-C and die with the server (PR_SET_PDEATHSIG on Linux)
                self._pool = cf.ProcessPoolExecutor(
                    max_workers=n, mp_context=multiprocessing.get_context("spawn"),
                    initializer=quiet_worker, initargs=(os.getpid(),))
            return self._pool

    def drop_pool(self, pool: cf.Executor) -> None:
        """Forget ``pool`` (broken): the next request starts a new one.

        Parameters
        ----------
        pool : Executor
            The pool a request found broken.
        """
        with self._lock:
            if self._pool is pool:
                self._pool = None
        pool.shutdown(wait=False, cancel_futures=True)

    def cancel_all(self) -> None:
        """Stop every request's work at its next check (server shutdown)."""
        self.closing.set()

    def close(self) -> None:
        """Stop every request's work and the worker pool."""
        self.closing.set()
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
    if "*" in st.allowed_hosts:  # only when a caller asks for it explicitly
        return True
    try:
        name = (urlsplit(f"//{host}").hostname or "").lower()
    except ValueError:
        return False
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
        raise api.StudioError(f"request body of {cl[:40]} bytes is above the limit "
                              f"{st.limits.max_body}", 413)
    data = bytearray()

    async def read() -> None:
        async for chunk in request.stream():
            data.extend(chunk)
            if len(data) > st.limits.max_body:
                raise api.StudioError(f"request body above the limit {st.limits.max_body} "
                                      "bytes", 413)

    try:
        await asyncio.wait_for(read(), st.limits.body_timeout)
    except asyncio.TimeoutError:
        raise api.StudioError(f"the request body took longer than {st.limits.body_timeout:g} s "
                              f"to arrive ({len(data)} bytes received)", 408) from None
    return _json(bytes(data))


#: deepest nesting of arrays / objects in a request body (a request is 3 deep)
_MAX_DEPTH = 32


def _json(data: bytes) -> Any:
    """The decoded body; nesting deeper than :data:`_MAX_DEPTH` (Python's parser
    would recurse until RecursionError) and integers of more than 4300 digits
    (Python refuses to convert them) are 400s, like any other non-JSON body."""
    depth = deepest = 0
    in_str = esc = False
    for b in data:  # brackets outside strings, counted before the parser recurses
        if in_str:
            esc, in_str = (False, True) if esc else (b == 92, b != 34)
        elif b == 34:
            in_str = True
        elif b in (91, 123):
            depth += 1
            deepest = max(deepest, depth)
            if deepest > _MAX_DEPTH:
                raise api.StudioError(f"the request body nests arrays/objects more than "
                                      f"{_MAX_DEPTH} deep")
        elif b in (93, 125):
            depth -= 1
    try:
        return json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise api.StudioError(f"the request body is not JSON ({str(exc)[:200]})") from None


def _canceller(st: Studio, gone: threading.Event):
    """The check a request's work calls between units: it raises once the request
    is past ``max_seconds`` of wall time, its client went away or the server
    shuts down."""
    deadline = time.monotonic() + st.limits.max_seconds

    def check() -> None:
        if st.closing.is_set():
            raise api.StudioError("the studio is shutting down", 503)
        if gone.is_set():
            raise api.StudioError("the client went away: run stopped", 499)
        if time.monotonic() > deadline:
            raise api.StudioError(f"the request took longer than the studio's limit of "
                                  f"{st.limits.max_seconds:g} s of wall time and was stopped: "
                                  "shorten sim.duration, use fewer runs or a coarser "
                                  "sim.step/sim.rtol, or ehalab run / montecarlo", 422)

    return check


def _serve(st: Studio, work, body: Any, robust: bool, gone: threading.Event | None = None):
    """In a worker thread: validate ``body``, then ``work(st, request)`` within one of
    the run slots (waiting at most 2 s for one), under the request's cancellation
    check; a request superseded by a newer one of the same page is dropped."""
    from .._cancel import scope

    req = api.parse_request(body, st.catalogue, st.limits, robust)
    req.cancel = _canceller(st, gone or threading.Event())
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
        with scope(req.cancel):
            return work(st, req)
    except cf.BrokenExecutor as exc:  # a robustness worker died: a new pool next time
        if st._pool is not None:
            st.drop_pool(st._pool)
        raise api.StudioError(f"a worker process of the robustness pool died ({exc}); the "
                              "pool was restarted: try again", 503) from None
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
        gone = threading.Event()
        try:
            body = await _body(st, request)
            job = asyncio.ensure_future(asyncio.to_thread(_serve, st, work, body, robust, gone))
            while not job.done():  # a client that went away stops its run
                await asyncio.wait([job], timeout=0.25)
                if not job.done() and await request.is_disconnected():
                    gone.set()
            out = job.result()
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


def _guarded_protocol(limits: api.Limits):
    """uvicorn's h11 protocol with a deadline for each request's headers: a client
    that has not sent a request's complete headers within ``header_timeout``
    seconds of connecting (or of the previous response) is disconnected, so slow
    clients cannot hold every connection (slowloris)."""
    from uvicorn.protocols.http.h11_impl import H11Protocol

    class Guarded(H11Protocol):
        _header_timer = None
        _seen = None

        def _arm(self) -> None:
            self._disarm()
            self._seen = self.cycle
            self._header_timer = self.loop.call_later(limits.header_timeout, self._too_slow)

        def _disarm(self) -> None:
            if self._header_timer is not None:
                self._header_timer.cancel()
                self._header_timer = None

        def _too_slow(self) -> None:
            self._header_timer = None
            if self.cycle is self._seen and not self.transport.is_closing():
                self.transport.close()  # no complete request headers in time

        def connection_made(self, transport) -> None:  # type: ignore[override]
            super().connection_made(transport)
            self._arm()

        def handle_events(self) -> None:
            super().handle_events()
            if self.cycle is not self._seen:  # a request's headers arrived
                self._disarm()
                self._seen = self.cycle

        def on_response_complete(self) -> None:
            super().on_response_complete()
            if not self.transport.is_closing():
                self._arm()

        def connection_lost(self, exc) -> None:
            self._disarm()
            super().connection_lost(exc)

    return Guarded


def guarded_server(app, studio: Studio):
    """A uvicorn server for ``app`` with the studio's connection limits and header
    timeout, whose first SIGINT / SIGTERM stops every request's work at once
    (then the graceful shutdown takes at most 2 s).

    Parameters
    ----------
    app : Starlette
        From :func:`create_app`.
    studio : Studio
        Its state (limits; cancelled on shutdown).
    """
    import uvicorn

    class Server(uvicorn.Server):
        def handle_exit(self, sig, frame) -> None:
            studio.cancel_all()
            super().handle_exit(sig, frame)

    lim = studio.limits
    config = uvicorn.Config(app, log_level="warning", http=_guarded_protocol(lim),
                            limit_concurrency=lim.max_connections, timeout_keep_alive=30,
                            timeout_graceful_shutdown=2)
    return Server(config)
