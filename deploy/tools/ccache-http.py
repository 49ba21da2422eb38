#!/usr/bin/env python3
"""A ccache remote storage over HTTP, for the image build.

    deploy/tools/ccache-http.py DIR PORT

Serves GET, HEAD, PUT and DELETE of files under DIR on 127.0.0.1:PORT, the
protocol of ccache's http remote storage. deploy/container-test.sh runs it
while `docker build --network host` compiles with
CCACHE_REMOTE_STORAGE=http://127.0.0.1:PORT/, so the compiler cache of the
image's build stage outlives the build (the legacy builder has no cache
mounts). Stops on SIGTERM.
"""
import http.server
import os
import signal
import sys
import tempfile

root = os.path.abspath(sys.argv[1])
port = int(sys.argv[2])


class Handler(http.server.BaseHTTPRequestHandler):
    protocol_version = "HTTP/1.1"

    def log_message(self, *args):
        pass

    def path_of(self):
        rel = self.path.split("?", 1)[0].lstrip("/")
        parts = [p for p in rel.split("/") if p]
        if not parts or any(p in (".", "..") for p in parts):
            return None
        return os.path.join(root, *parts)

    def reply(self, code, body=b""):
        self.send_response(code)
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        if body and self.command != "HEAD":
            self.wfile.write(body)

    def do_GET(self):
        path = self.path_of()
        try:
            with open(path, "rb") as f:
                self.reply(200, f.read())
        except (OSError, TypeError):
            self.reply(404)

    def do_HEAD(self):
        path = self.path_of()
        if path and os.path.isfile(path):
            self.send_response(200)
            self.send_header("Content-Length", str(os.path.getsize(path)))
            self.end_headers()
        else:
            self.reply(404)

    def do_PUT(self):
        path = self.path_of()
        length = int(self.headers.get("Content-Length", "0"))
        body = self.rfile.read(length)
        if path is None:
            self.reply(400)
            return
        os.makedirs(os.path.dirname(path), exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=os.path.dirname(path))
        with os.fdopen(fd, "wb") as f:
            f.write(body)
        os.replace(tmp, path)
        self.reply(201)

    def do_DELETE(self):
        path = self.path_of()
        try:
            os.remove(path)
            self.reply(204)
        except (OSError, TypeError):
            self.reply(404)


os.makedirs(root, exist_ok=True)
server = http.server.ThreadingHTTPServer(("127.0.0.1", port), Handler)
signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
try:
    server.serve_forever()
finally:
    server.server_close()
