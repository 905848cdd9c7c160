"""ehalab studio: tune a controller live in the browser.

``ehalab studio [SCENARIO] [--port N] [--no-browser] [--host H]`` serves a page
(Starlette + uvicorn, uPlot shipped in the package, no network needed) where
every controller gain and plant key is a slider or number field built from
the scenario schema; every change re-simulates the scenario and redraws the
plots and the metrics. See ``docs/studio.md``.

May import: every layer below it (``ehalab.studies``, ``ehalab.paper``, ``ehalab.sim``,
``ehalab.model`` ...), never ``ehalab.cli``.
"""

from __future__ import annotations

import socket
import sys
import threading
import time
import webbrowser
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["serve", "background", "create_app", "Studio", "Limits", "allowed_hosts"]

try:
    import starlette  # noqa: F401
    import tomli_w  # noqa: F401
    import uvicorn  # noqa: F401  (studio_mod.uvicorn: tests patch its Server)
except ImportError as exc:  # one line naming the extra
    raise ImportError(f"ehalab studio needs {exc.name}: pip install \"ehalab[studio]\"") from None

from .api import Limits  # noqa: E402
from .server import Studio, allowed_hosts, create_app, guarded_server  # noqa: E402


def _bind(host: str, port: int) -> socket.socket:
    fam = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(fam, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as exc:
        sock.close()
        raise ValueError(f"--host {host} --port {port}: cannot listen there ({exc.strerror}); "
                         "pick another port (--port 0: any free one)") from None
    sock.listen(64)
    return sock


def _is_loopback(host: str) -> bool:
    import ipaddress

    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def serve(scenario: str | None = None, host: str = "127.0.0.1", port: int = 8765,
          open_browser: bool = True, limits: Limits | None = None) -> None:
    """Run the studio until interrupted (Ctrl+C).

    Parameters
    ----------
    scenario : str, optional
        Bundled scenario name or TOML path shown first (default: ``case3-sine``).
    host : str
        Interface to listen on. Anything but loopback opens the studio to the network
        (a warning is printed: the page has no login).
    port : int
        TCP port (0: any free port).
    open_browser : bool
        Open the page in the default browser.
    limits : Limits, optional
        Request, run-length and concurrency bounds.
    """
    allowed = allowed_hosts(host)
    studio = Studio(scenario, limits, allowed_hosts=allowed)
    sock = _bind(host, port)
    port = sock.getsockname()[1]
    shown = "127.0.0.1" if host in ("0.0.0.0", "::") else host
    url = f"http://{'[' + shown + ']' if ':' in shown else shown}:{port}/"
    if not _is_loopback(host):
        print(f"ehalab studio: WARNING: listening on {host}:{port}, open to the network: "
              "anyone who can connect to this address can run simulations here (the page has "
              f"no login; the Host names accepted are {', '.join(allowed)}). Use the default "
              "127.0.0.1 unless you mean it.", file=sys.stderr)
    print(f"ehalab studio: {url}  (Ctrl+C to stop)", flush=True)
    server = guarded_server(create_app(studio), studio)
    if open_browser:
        threading.Timer(0.5, webbrowser.open, args=(url,)).start()
    try:
        server.run(sockets=[sock])
    except KeyboardInterrupt:  # Ctrl+C: uvicorn has shut down cleanly, then re-raised it
        pass
    finally:
        sock.close()
        studio.close()
    print("ehalab studio: stopped", flush=True)



@contextmanager
def background(scenario: str | None = None, limits: Limits | None = None,
               workers: int | None = None) -> Iterator[tuple[Studio, str]]:
    """A studio on 127.0.0.1 (a free port) in a background thread, for notebooks,
    tests and benchmarks; stopped when the block ends.

    Parameters
    ----------
    scenario, limits
        As :func:`serve`.
    workers : int, optional
        Worker processes of the robustness view (default: all cores).

    Yields
    ------
    (Studio, str)
        The server's state and its URL (``http://127.0.0.1:PORT``).
    """
    studio = Studio(scenario, limits, workers=workers)
    sock = _bind("127.0.0.1", 0)
    server = guarded_server(create_app(studio), studio)
    th = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    th.start()
    try:
        deadline = time.monotonic() + 30
        while not server.started:
            if not th.is_alive() or time.monotonic() > deadline:
                raise RuntimeError("the studio server did not start")
            time.sleep(0.02)
        yield studio, f"http://127.0.0.1:{sock.getsockname()[1]}"
    finally:
        server.should_exit = True
        th.join(timeout=30)
        sock.close()
        studio.close()
