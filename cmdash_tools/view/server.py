"""`cmdash view`'s server: a local HTTP server with the static page and a small JSON API over a log.

Routes (all GET):
    /                    the viewer page (static/index.html); /static/<file> its script and style
    /api/meta            {"frames": n, "times": [s, ...], "topics": {topic: schema}, "log": {...},
                          "field": <calib_data/field_2005.json>, "live": bool, "done": bool}
    /api/frame/<k>       {"index": k, "t": s, "messages": {topic: message}}: frame k's messages
                         exactly as the log holds them (decoded JSON), read through the MCAP index
    /api/events          live only: a text/event-stream, one `frame` event per frame as it is logged
                         (the same {"index", "t", "messages"} object), then `done`

A source is a `LogSource` (a finished .mcap file, read by time index) or a `LiveSource` (frames
held in memory as the logger sends them, the way a robot on the wireless would stream them).
"""

from __future__ import annotations

import json
import queue
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from pathlib import Path
from urllib.parse import unquote, urlparse

from ..io.mcaplog import LogReader, encode  # the log's own JSON encoder: a live frame may hold NumPy values

STATIC_TYPES = {".html": "text/html; charset=utf-8", ".js": "text/javascript; charset=utf-8",
                ".css": "text/css; charset=utf-8", ".png": "image/png"}


def _field() -> dict:
    from ..paths import CALIB_DATA

    return json.loads((CALIB_DATA / "field_2005.json").read_text())


class LogSource:
    """A finished log, frames read on demand through the MCAP chunk index."""

    live = False

    def __init__(self, path: str | Path):
        self.reader = LogReader(path)

    def meta(self) -> dict:
        r = self.reader
        return {"frames": len(r), "times": [t / 1e9 for t in r.times], "topics": r.topics, "log": r.meta,
                "field": _field(), "live": False, "done": True, "source": str(r.path)}

    def frame(self, k: int) -> dict:
        return {"index": k, "t": self.reader.times[k] / 1e9, "messages": self.reader.frame(k)}

    def close(self) -> None:
        self.reader.close()


class LiveSource:
    """Frames as a logger produces them: `start(meta, schemas)`, then `(k, t_ns, messages)` per frame
    (this object is the logger's sink), then `finish()`. Keeps the last `keep` frames in memory."""

    live = True

    def __init__(self, keep: int = 3000):
        self.keep = keep
        self._frames: dict[int, dict] = {}
        self._times: list[float] = []
        self._meta: dict = {}
        self._topics: dict = {}
        self._lock = threading.Lock()
        self._listeners: list[queue.Queue] = []
        self.done = False

    def start(self, meta: dict, schemas: dict) -> None:
        with self._lock:
            self._meta = meta
            self._schemas = schemas

    def __call__(self, k: int, t_ns: int, messages: dict) -> None:
        ev = {"index": k, "t": t_ns / 1e9, "messages": messages}
        with self._lock:
            self._frames[k] = ev
            self._times.append(t_ns / 1e9)
            for topic in messages:
                self._topics.setdefault(topic, self._schemas[topic][0])
            self._frames.pop(k - self.keep, None)
            listeners = list(self._listeners)
        for q in listeners:
            q.put(("frame", ev))

    def finish(self) -> None:
        with self._lock:
            self.done = True
            listeners = list(self._listeners)
        for q in listeners:
            q.put(("done", {"frames": len(self._times)}))

    def meta(self) -> dict:
        with self._lock:
            return {"frames": len(self._times), "times": list(self._times), "topics": dict(self._topics),
                    "log": self._meta, "field": _field(), "live": True, "done": self.done, "source": "live",
                    "first_kept": max(0, len(self._times) - self.keep)}

    def frame(self, k: int) -> dict:
        with self._lock:
            if k not in self._frames:
                raise IndexError(f"frame {k} is not (or no longer) held by the live stream")
            return self._frames[k]

    def listen(self) -> queue.Queue:
        q: queue.Queue = queue.Queue()
        with self._lock:
            self._listeners.append(q)
            if self.done:
                q.put(("done", {"frames": len(self._times)}))
        return q

    def unlisten(self, q) -> None:
        with self._lock:
            if q in self._listeners:
                self._listeners.remove(q)

    def close(self) -> None:
        pass


def _static(name: str) -> bytes | None:
    if "/" in name or name.startswith("."):
        return None
    f = resources.files("cmdash_tools.view") / "static" / name
    return f.read_bytes() if f.is_file() else None


class Handler(BaseHTTPRequestHandler):
    source = None  # set per server
    protocol_version = "HTTP/1.1"

    def log_message(self, fmt, *args):  # requests are not logged: stdout/stderr belong to the command
        pass

    def _send(self, code: int, body: bytes, ctype: str) -> None:
        self.send_response(code)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        self.wfile.write(body)

    def _json(self, obj, code: int = 200) -> None:
        self._send(code, encode(obj), "application/json")

    def do_GET(self):  # noqa: N802 (http.server's name)
        path = unquote(urlparse(self.path).path)
        src = self.server.source
        try:
            if path in ("/", "/index.html"):
                return self._send(200, _static("index.html"), STATIC_TYPES[".html"])
            if path.startswith("/static/"):
                name = path[len("/static/"):]
                body = _static(name)
                if body is None:
                    return self._json({"error": f"no such file {name}"}, 404)
                return self._send(200, body, STATIC_TYPES.get(Path(name).suffix, "application/octet-stream"))
            if path == "/api/meta":
                return self._json(src.meta())
            if path.startswith("/api/frame/"):
                try:
                    k = int(path[len("/api/frame/"):])
                    return self._json(src.frame(k))
                except (ValueError, IndexError) as e:
                    return self._json({"error": str(e)}, 404)
            if path == "/api/events" and src.live:
                return self._events(src)
            return self._json({"error": f"no such resource {path}"}, 404)
        except (BrokenPipeError, ConnectionResetError):
            return None

    def _events(self, src: LiveSource) -> None:
        self.send_response(200)
        self.send_header("Content-Type", "text/event-stream")
        self.send_header("Cache-Control", "no-store")
        self.send_header("Connection", "close")
        self.end_headers()
        self.close_connection = True
        q = src.listen()
        try:
            while True:
                try:
                    kind, data = q.get(timeout=15)
                except queue.Empty:
                    self.wfile.write(b": keep-alive\n\n")
                    self.wfile.flush()
                    continue
                self.wfile.write(b"event: " + kind.encode() + b"\ndata: " + encode(data) + b"\n\n")
                self.wfile.flush()
                if kind == "done":
                    return
        except (BrokenPipeError, ConnectionResetError):
            return
        finally:
            src.unlisten(q)


class ViewServer:
    """The viewer's HTTP server on 127.0.0.1:port (0 = any free port), in a background thread."""

    def __init__(self, source, port: int = 0, host: str = "127.0.0.1"):
        self.source = source
        self.httpd = ThreadingHTTPServer((host, port), Handler)
        self.httpd.daemon_threads = True
        self.httpd.source = source
        self.thread = threading.Thread(target=self.httpd.serve_forever, name="cmdash-view", daemon=True)

    @property
    def url(self) -> str:
        host, port = self.httpd.server_address[:2]
        return f"http://{host}:{port}/"

    def start(self) -> "ViewServer":
        self.thread.start()
        return self

    def stop(self) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()
        self.source.close()

    def __enter__(self):
        return self.start()

    def __exit__(self, *a):
        self.stop()
